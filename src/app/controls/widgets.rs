//! Parameter controls for expensive settings: a log-scale rail whose drag
//! moves the value by a fixed factor per point (a tenth of it with Shift), so
//! its sensitivity follows the range and not the panel's width, and a number
//! box that applies a typed value on Enter or when it loses focus (not on
//! every keystroke) and says when it was clamped.

use std::ops::RangeInclusive;

use egui::emath::Numeric;

/// Points of drag per decade of a log rail.
pub const POINTS_PER_DECADE: f64 = 80.0;
/// Shift divides the drag by this.
pub const FINE_DRAG: f64 = 10.0;

/// Where `value` lies on a log rail over `lo..=hi` (0..1); values at or
/// below `smallest` (the rail's smallest positive value) are at 0.
fn to_fraction(value: f64, lo: f64, hi: f64) -> f64 {
    if value <= lo { 0.0 } else { ((value.ln() - lo.ln()) / (hi.ln() - lo.ln())).clamp(0.0, 1.0) }
}

fn from_fraction(fraction: f64, lo: f64, hi: f64) -> f64 {
    (lo.ln() + fraction.clamp(0.0, 1.0) * (hi.ln() - lo.ln())).exp()
}

/// The fraction of the rail one point of drag moves (Shift: a tenth).
pub fn drag_fraction_per_point(lo: f64, hi: f64, fine: bool) -> f64 {
    let decades = (hi / lo).log10().max(0.1);
    let per_point = 1.0 / (POINTS_PER_DECADE * decades);
    if fine { per_point / FINE_DRAG } else { per_point }
}

/// A log-scale control for `value` in `range`: rail plus number box, both
/// labelled by `label` (else named `name`). A typed value outside the range is clamped and
/// `notice` says so; a change that needed no clamp clears it. `smallest` is
/// the rail's lowest positive value (the rail's left end when `range` starts at 0).
pub fn log_value<T: Numeric>(
    ui: &mut egui::Ui,
    value: &mut T,
    range: RangeInclusive<T>,
    smallest: f64,
    name: &str,
    label: Option<egui::Id>,
    notice: &mut Option<String>,
) -> egui::Response {
    let (min, max) = (range.start().to_f64(), range.end().to_f64());
    let lo = min.max(smallest);
    let round = |v: f64| if T::INTEGRAL { v.round() } else { v };
    ui.horizontal(|ui| {
        let width = (ui.available_width() - 70.0).clamp(60.0, 220.0);
        let height = ui.spacing().interact_size.y;
        let (rect, mut rail) = ui.allocate_exact_size(egui::vec2(width, height), egui::Sense::click_and_drag());
        let id = rail.id;
        let current = value.to_f64();
        let mut set = None;
        if rail.drag_started() {
            ui.data_mut(|d| d.insert_temp(id, to_fraction(current, lo, max)));
        }
        if rail.dragged() {
            let fine = ui.input(|i| i.modifiers.shift);
            let step = drag_fraction_per_point(lo, max, fine);
            let start = ui.data(|d| d.get_temp::<f64>(id)).unwrap_or_else(|| to_fraction(current, lo, max));
            let fraction = (start + rail.drag_delta().x as f64 * step).clamp(0.0, 1.0);
            ui.data_mut(|d| d.insert_temp(id, fraction));
            if rail.drag_delta().x != 0.0 {
                set = Some(if fraction <= 0.0 { min } else { from_fraction(fraction, lo, max) });
            }
        } else if rail.clicked()
            && let Some(pos) = rail.interact_pointer_pos()
        {
            let fraction = ((pos.x - rect.left()) / rect.width()) as f64;
            set = Some(if fraction <= 0.0 { min } else { from_fraction(fraction, lo, max) });
        }
        if let Some(v) = set {
            let v = round(v).clamp(min, max);
            if v != current {
                *value = T::from_f64(v);
                rail.mark_changed();
                *notice = None;
            }
        }
        paint_rail(ui, &rail, rect, to_fraction(value.to_f64(), lo, max));
        let shown = value.to_f64();
        rail.widget_info(|| egui::WidgetInfo::slider(ui.is_enabled(), shown, ""));
        let rail = label_or_name(rail, label, name).on_hover_text(format!(
            "{name}: drag for x{:.2} per 10 points, Shift for finer; click to jump",
            10f64.powf(10.0 / POINTS_PER_DECADE)
        ));

        let mut typed = value.to_f64();
        let speed = (typed.abs() * 0.01).max(if T::INTEGRAL { 0.1 } else { lo * 0.1 });
        let number =
            ui.add(egui::DragValue::new(&mut typed).update_while_editing(false).speed(speed).max_decimals(if T::INTEGRAL { 0 } else { 3 }));
        let number = label_or_name(number, label, name);
        if number.changed() {
            let clamped = round(typed).clamp(min, max);
            if clamped != round(typed) {
                *notice = Some(format!("{name}: {} is out of range ({}..{}); clamped to {}", fmt(typed), fmt(min), fmt(max), fmt(clamped)));
            } else {
                *notice = None;
            }
            *value = T::from_f64(clamped);
        }
        rail | number
    })
    .inner
}

fn label_or_name(response: egui::Response, label: Option<egui::Id>, name: &str) -> egui::Response {
    match label {
        Some(id) => response.labelled_by(id),
        None => response.accessible_name(name),
    }
}

fn fmt(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 { format!("{v:.0}") } else { format!("{v}") }
}

fn paint_rail(ui: &egui::Ui, response: &egui::Response, rect: egui::Rect, fraction: f64) {
    if !ui.is_rect_visible(rect) {
        return;
    }
    let visuals = ui.style().interact(response);
    let rail = egui::Rect::from_center_size(rect.center(), egui::vec2(rect.width() - 8.0, 4.0));
    ui.painter().rect_filled(rail, 2.0, ui.visuals().widgets.inactive.bg_fill);
    let x = rail.left() + fraction as f32 * rail.width();
    let filled = egui::Rect::from_min_max(rail.min, egui::pos2(x, rail.max.y));
    ui.painter().rect_filled(filled, 2.0, ui.visuals().selection.bg_fill);
    ui.painter().circle(egui::pos2(x, rect.center().y), rect.height() / 2.5, visuals.bg_fill, visuals.fg_stroke);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_rail_maps_both_ways_and_its_drag_fits_the_range() {
        let (lo, hi) = (1.0, 4096.0);
        for v in [1.0, 64.0, 1000.0, 4096.0] {
            assert!((from_fraction(to_fraction(v, lo, hi), lo, hi) - v).abs() < 1e-9);
        }
        // 30 points of drag move steps 64 by less than a factor of 3 (it was 64 -> 1000).
        let f = to_fraction(64.0, lo, hi) + 30.0 * drag_fraction_per_point(lo, hi, false);
        let after = from_fraction(f, lo, hi);
        assert!(after > 64.0 && after < 3.0 * 64.0, "{after}");
        // Density 16 over 47 points left: not down to 0.08.
        let (lo, hi) = (0.01, 200.0);
        let f = to_fraction(16.0, lo, hi) - 47.0 * drag_fraction_per_point(lo, hi, false);
        assert!(from_fraction(f, lo, hi) > 2.0);
        // Shift is ten times finer.
        assert_eq!(drag_fraction_per_point(lo, hi, true) * FINE_DRAG, drag_fraction_per_point(lo, hi, false));
    }
}
