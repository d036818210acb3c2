//! The transfer function editor widget (SPEC §6): the histogram of the data
//! values behind the opacity curve, a colour bar of `rgb(x)` below it with
//! its stops, the range in data units and the colour map menu
//! ([`super::colormap`]).
//!
//! The plot's x axis is in data units and spans the data range and the TF
//! range together, so the histogram always shows all the data and the range
//! handles show where the TF sits in it. Every edit goes through
//! [`super::edits`], which keeps the [`Transfer`] valid ([`is_valid`]);
//! [`TransferResponse`] tells the caller when a drag starts and stops, so
//! one drag can be one undo step.

use egui::ecolor::{Hsva, HsvaGamma, gamma_u8_from_linear_f32};
use egui::{Align2, Color32, FontId, Mesh, Pos2, Rect, Sense, Shape, Stroke, StrokeKind, Vec2, pos2, vec2};
use glam::Vec3;

use crate::app::transfer::colormap::Colormap;
use crate::app::transfer::edits::{
    Handle, add_color_stop, add_opacity_point, apply_colormap, clamp_between, colormap_of, data_span, is_valid, min_width, set_range,
};
use crate::app::transfer::joint::JointHistogram;
use crate::params::Transfer;
use crate::volume::histogram::Histogram;

mod paint;

/// Size of the graph (histogram, curve, colour bar and axis), points.
pub const GRAPH_SIZE: Vec2 = vec2(260.0, 140.0);
/// Radius of an opacity point, points.
const POINT_RADIUS: f32 = 4.0;
/// How far from a handle a press still picks it, points.
const HIT_RADIUS: f32 = 7.0;
/// Height of a colour stop's marker under the bar, points.
const MARKER_HEIGHT: f32 = 7.0;
/// Width of the y axis labels left of the plot, points.
const Y_AXIS_WIDTH: f32 = 24.0;
/// Height of the range handles' tabs at the top of the plot, points.
const TAB_HEIGHT: f32 = 9.0;

/// What an edit did, for undo and the preset's dirty mark.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TransferResponse {
    /// The transfer function differs from the one passed in.
    pub changed: bool,
    /// A drag of a point, stop, range handle or value began this frame.
    pub drag_started: bool,
    /// That drag ended this frame.
    pub drag_stopped: bool,
}

/// Where the graph was drawn, and how data values map onto it (for tests and
/// callers that want to point at things).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EditorGeometry {
    /// The histogram and opacity curve: alpha 0 at the bottom, 1 at the top.
    pub plot: Rect,
    /// The colour bar under the plot; the stops' markers hang below it.
    pub bar: Rect,
    /// Data values at the left and right edges.
    pub domain: [f32; 2],
    /// The TF range (data values at x = 0 and 1).
    pub range: [f32; 2],
}

impl EditorGeometry {
    /// Screen x of a data value.
    pub fn screen_x(&self, v: f32) -> f32 {
        let [d0, d1] = self.domain;
        self.plot.left() + (v - d0) / (d1 - d0) * self.plot.width()
    }

    /// The data value at screen x.
    pub fn value_at(&self, sx: f32) -> f32 {
        let [d0, d1] = self.domain;
        d0 + (sx - self.plot.left()) / self.plot.width() * (d1 - d0)
    }

    /// The data value at TF position x.
    pub fn value_of(&self, x: f32) -> f32 {
        self.range[0] + x * (self.range[1] - self.range[0])
    }

    /// TF position of screen x, not clamped.
    pub fn tf_x_at(&self, sx: f32) -> f32 {
        (self.value_at(sx) - self.range[0]) / (self.range[1] - self.range[0])
    }

    /// Screen y of an alpha.
    pub fn screen_y(&self, alpha: f32) -> f32 {
        self.plot.bottom() - alpha * self.plot.height()
    }

    /// The alpha at screen y, clamped to [0, 1].
    pub fn alpha_at(&self, sy: f32) -> f32 {
        ((self.plot.bottom() - sy) / self.plot.height()).clamp(0.0, 1.0)
    }

    /// Where an opacity point `[x, alpha]` is drawn.
    pub fn opacity_pos(&self, p: [f32; 2]) -> Pos2 {
        pos2(self.screen_x(self.value_of(p[0])), self.screen_y(p[1]))
    }

    /// The middle of the colour bar at TF position x (where a stop is picked).
    pub fn stop_pos(&self, x: f32) -> Pos2 {
        pos2(self.screen_x(self.value_of(x)), self.bar.center().y)
    }

    /// The middle of a range handle's tab.
    pub fn range_handle_pos(&self, hi: bool) -> Pos2 {
        pos2(self.screen_x(self.range[usize::from(hi)]), self.plot.top() + 0.5 * TAB_HEIGHT)
    }

    /// What a press at `p` picks: a colour stop on or under the bar, else an
    /// opacity point, else a range handle's tab.
    pub fn hit(&self, t: &Transfer, p: Pos2) -> Option<Handle> {
        let stops = Rect::from_min_max(
            pos2(self.bar.left() - HIT_RADIUS, self.bar.top()),
            pos2(self.bar.right() + HIT_RADIUS, self.bar.bottom() + MARKER_HEIGHT + 4.0),
        );
        if stops.contains(p) {
            return nearest(t.color.iter().map(|c| (self.stop_pos(c[0]).x - p.x).abs())).map(Handle::Color);
        }
        if !self.plot.expand(HIT_RADIUS).contains(p) {
            return None;
        }
        if let Some(i) = nearest(t.opacity.iter().map(|&q| self.opacity_pos(q).distance(p))) {
            return Some(Handle::Opacity(i));
        }
        if p.y <= self.plot.top() + TAB_HEIGHT + 2.0 {
            let dlo = (self.screen_x(self.range[0]) - p.x).abs();
            let dhi = (self.screen_x(self.range[1]) - p.x).abs();
            if dlo.min(dhi) < HIT_RADIUS {
                // On top of each other: the side the press is on.
                return Some(if dhi < dlo || (dhi == dlo && p.x > self.screen_x(self.range[1])) {
                    Handle::RangeHi
                } else {
                    Handle::RangeLo
                });
            }
        }
        None
    }
}

/// The index of the smallest distance below [`HIT_RADIUS`].
fn nearest(distances: impl Iterator<Item = f32>) -> Option<usize> {
    distances.enumerate().filter(|&(_, d)| d < HIT_RADIUS).min_by(|a, b| a.1.total_cmp(&b.1)).map(|(i, _)| i)
}

#[derive(Clone, Copy, Debug)]
struct Drag {
    handle: Handle,
    /// The plot's domain when the drag began, kept while it lasts so the axis
    /// does not move under the pointer when a range handle leaves the data range.
    domain: [f32; 2],
}

/// The editor's own state; the [`Transfer`] it edits belongs to the caller.
#[derive(Clone, Debug, Default)]
pub struct TransferEditor {
    /// The picked opacity point or colour stop (never a range handle).
    pub selected: Option<Handle>,
    /// Histogram counts on a log scale.
    pub log_scale: bool,
    /// Behind the curve: the joint histogram of value and gradient magnitude
    /// ([`JointHistogram`]) instead of the histogram of values.
    pub joint_view: bool,
    /// The joint histogram the caller passed ([`Self::set_joint`]) and its texture.
    joint: Option<(std::sync::Arc<JointHistogram>, Option<JointTexture>)>,
    drag: Option<Drag>,
    /// The colour picker's HSVA for the selected stop, kept so that hue and
    /// saturation survive black and grey.
    picker: Option<(usize, Hsva)>,
    geometry: Option<EditorGeometry>,
}

/// The joint histogram's texture (freed with it).
#[derive(Clone)]
struct JointTexture(egui::TextureHandle);

impl std::fmt::Debug for JointTexture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("JointTexture").field(&self.0.id()).finish()
    }
}

impl TransferEditor {
    /// Where the graph was drawn last frame.
    pub fn geometry(&self) -> Option<EditorGeometry> {
        self.geometry
    }

    /// Whether a point, stop or range handle is being dragged.
    pub fn dragging(&self) -> bool {
        self.drag.is_some()
    }

    /// The joint histogram to draw while [`Self::joint_view`] is on (its
    /// texture is made once for each histogram).
    pub fn set_joint(&mut self, joint: Option<std::sync::Arc<JointHistogram>>) {
        self.joint = match (self.joint.take(), joint) {
            (Some((old, texture)), Some(new)) if std::sync::Arc::ptr_eq(&old, &new) => Some((old, texture)),
            (_, new) => new.map(|h| (h, None)),
        };
    }

    /// Whether the graph shows the joint histogram (on, and one was passed).
    pub fn shows_joint(&self) -> bool {
        self.joint_view && self.joint.is_some()
    }

    /// The editor for `transfer` of a volume whose values span `data_range`,
    /// with `histogram` (of those values) behind the curve.
    pub fn show(&mut self, ui: &mut egui::Ui, transfer: &mut Transfer, data_range: [f32; 2], histogram: &Histogram) -> TransferResponse {
        let before = transfer.clone();
        let mut out = TransferResponse::default();
        self.clamp_selection(transfer);
        ui.vertical(|ui| {
            ui.horizontal(|ui| {
                let id = ui.scope_id().with("transfer colour map");
                // What the stops hold now (a preset's own colours are "custom").
                let shown = colormap_of(transfer);
                let text = shown.map_or("custom", Colormap::name);
                egui::ComboBox::new(id, "colour map").selected_text(text).width(90.0).show_ui(ui, |ui| {
                    for map in Colormap::ALL {
                        // Picking the current map again re-spreads it over the opacity window.
                        if ui.selectable_label(Some(map) == shown, map.name()).clicked() {
                            apply_colormap(transfer, map);
                            self.picker = None;
                            if matches!(self.selected, Some(Handle::Color(_))) {
                                self.selected = None;
                            }
                        }
                    }
                });
                ui.checkbox(&mut self.log_scale, "log").on_hover_text("Histogram counts on a log scale");
                ui.checkbox(&mut self.joint_view, "joint").on_hover_text(
                    "The joint histogram behind the curve: voxels by value (x) and gradient magnitude (y, up to its 99.5th percentile). \
                     Materials are blobs at the bottom; the boundary between two is an arch joining them",
                );
            });
            if self.joint_view {
                self.prepare_joint_texture(ui);
            }
            self.graph(ui, transfer, data_range, histogram, &mut out);
            self.range_row(ui, transfer, data_range, histogram, &mut out);
            self.selection_rows(ui, transfer, data_range, &mut out);
        });
        out.changed = *transfer != before;
        debug_assert!(!is_valid(&before) || is_valid(transfer), "the editor broke the transfer function: {transfer:?}");
        out
    }

    fn prepare_joint_texture(&mut self, ui: &egui::Ui) {
        if let Some((histogram, texture @ None)) = &mut self.joint {
            let color = if ui.visuals().dark_mode { Color32::from_rgb(150, 200, 255) } else { Color32::from_rgb(20, 60, 140) };
            *texture = Some(JointTexture(ui.ctx().load_texture("joint histogram", histogram.image(color), egui::TextureOptions::NEAREST)));
        }
    }

    fn clamp_selection(&mut self, t: &Transfer) {
        self.selected = match self.selected {
            Some(Handle::Opacity(i)) if i < t.opacity.len() => self.selected,
            Some(Handle::Color(i)) if i < t.color.len() => self.selected,
            _ => None,
        };
        if self.drag.is_some_and(|d| match d.handle {
            Handle::Opacity(i) => i >= t.opacity.len(),
            Handle::Color(i) => i >= t.color.len(),
            _ => false,
        }) {
            self.drag = None;
        }
    }

    fn select(&mut self, handle: Option<Handle>, t: &Transfer) {
        match handle {
            Some(Handle::RangeLo | Handle::RangeHi) => {}
            Some(Handle::Color(i)) => {
                self.selected = handle;
                self.picker = Some((i, Hsva::from_rgb(stop_rgb(&t.color[i]))));
            }
            _ => self.selected = handle,
        }
    }

    /// The graph: interaction first, so it draws this frame's transfer function.
    fn graph(&mut self, ui: &mut egui::Ui, t: &mut Transfer, data_range: [f32; 2], histogram: &Histogram, out: &mut TransferResponse) {
        let width = ui.available_width().clamp(180.0, 1.5 * GRAPH_SIZE.x);
        let (rect, response) = ui.allocate_exact_size(vec2(width, GRAPH_SIZE.y), Sense::click_and_drag());
        let plot = Rect::from_min_max(pos2(rect.left() + Y_AXIS_WIDTH, rect.top() + 5.0), pos2(rect.right() - 8.0, rect.top() + 96.0));
        let bar = Rect::from_min_max(pos2(plot.left(), plot.bottom() + 3.0), pos2(plot.right(), plot.bottom() + 17.0));
        let range = t.effective_range(data_range);
        let domain = match self.drag {
            Some(d) => d.domain,
            None => plot_domain(data_range, range),
        };
        let mut geo = EditorGeometry { plot, bar, domain, range };

        // Input.
        let pointer = response.interact_pointer_pos();
        if response.drag_started()
            && let Some(origin) = ui.input(|i| i.pointer.press_origin())
            && let Some(handle) = geo.hit(t, origin)
        {
            self.drag = Some(Drag { handle, domain });
            self.select(Some(handle), t);
            out.drag_started = true;
        }
        if let Some(drag) = self.drag
            && response.dragged()
            && let Some(p) = pointer
        {
            drag_handle(t, &geo, data_range, drag.handle, p);
        }
        if response.drag_stopped() && self.drag.take().is_some() {
            out.drag_stopped = true;
        }
        if let Some(p) = pointer {
            let hit = geo.hit(t, p);
            if response.double_clicked() {
                let on_bar = Rect::from_min_max(bar.left_top(), pos2(bar.right(), bar.bottom() + MARKER_HEIGHT + 3.0)).contains(p);
                let added = match hit {
                    None if plot.contains(p) => add_opacity_point(t, geo.tf_x_at(p.x), geo.alpha_at(p.y)),
                    None if on_bar => add_color_stop(t, geo.tf_x_at(p.x)),
                    _ => None,
                };
                if added.is_some() {
                    self.select(added, t);
                }
            } else if response.secondary_clicked() {
                if let Some(h) = hit {
                    self.remove(t, h);
                }
            } else if response.clicked() {
                self.select(hit, t);
                if hit.is_none() {
                    self.picker = None;
                }
            }
        }
        geo.range = t.effective_range(data_range);
        self.geometry = Some(geo);
        self.paint(ui, rect, &geo, t, histogram, response.hover_pos());
    }

    fn remove(&mut self, t: &mut Transfer, h: Handle) {
        let (removed, len) = match h {
            Handle::Opacity(i) if t.opacity.len() > 1 => {
                t.opacity.remove(i);
                (i, t.opacity.len())
            }
            Handle::Color(i) if t.color.len() > 1 => {
                t.color.remove(i);
                (i, t.color.len())
            }
            _ => return,
        };
        let shift = |j: usize| {
            if j > removed {
                Some(j - 1)
            } else if j == removed {
                None
            } else {
                Some(j)
            }
        };
        self.selected = match (self.selected, h) {
            (Some(Handle::Opacity(j)), Handle::Opacity(_)) => shift(j).map(Handle::Opacity),
            (Some(Handle::Color(j)), Handle::Color(_)) => shift(j).map(Handle::Color),
            (s, _) => s,
        };
        if let (Some((j, hsva)), Handle::Color(_)) = (self.picker, h) {
            self.picker = shift(j).map(|j| (j, hsva));
        }
        debug_assert!(len >= 1);
    }

    fn range_row(&mut self, ui: &mut egui::Ui, t: &mut Transfer, data_range: [f32; 2], histogram: &Histogram, out: &mut TransferResponse) {
        let [mut lo, mut hi] = t.effective_range(data_range);
        let span = data_span(data_range);
        let speed = f64::from(span) / 500.0;
        let decimals = value_decimals(data_range);
        ui.horizontal(|ui| {
            ui.label("range");
            let r = ui.add(egui::DragValue::new(&mut lo).speed(speed).max_decimals(decimals)).accessible_name("range low");
            note_drag(&r, out);
            if r.changed() {
                let minw = min_width(data_range);
                set_range(t, lo.min(hi - minw), hi, data_range);
            }
            let r = ui.add(egui::DragValue::new(&mut hi).speed(speed).max_decimals(decimals)).accessible_name("range high");
            note_drag(&r, out);
            if r.changed() {
                let [lo, _] = t.effective_range(data_range);
                set_range(t, lo, hi.max(lo + min_width(data_range)), data_range);
            }
        });
        ui.horizontal(|ui| {
            if ui.button("Fit to data").on_hover_text("Range = the data's min and max").clicked() {
                let [lo, hi] = Transfer::default().effective_range(data_range);
                set_range(t, lo, hi, data_range);
            }
            if ui.button("Clip 1-99 %").on_hover_text("Range = the 1st and 99th percentiles of the histogram").clicked() {
                set_range(t, histogram.percentile(1.0), histogram.percentile(99.0), data_range);
            }
        });
    }

    fn selection_rows(&mut self, ui: &mut egui::Ui, t: &mut Transfer, data_range: [f32; 2], out: &mut TransferResponse) {
        let range = t.effective_range(data_range);
        let decimals = value_decimals(data_range);
        let speed = f64::from(range[1] - range[0]) / 500.0;
        match self.selected {
            Some(Handle::Opacity(i)) => {
                ui.horizontal(|ui| {
                    ui.label(format!("point {}/{}", i + 1, t.opacity.len()));
                    let xs: Vec<f32> = t.opacity.iter().map(|p| p[0]).collect();
                    if let Some(x) = position_field(ui, "point value", &xs, i, range, (speed, decimals), out) {
                        t.opacity[i][0] = x;
                    }
                    ui.label("α");
                    let r = ui
                        .add(egui::DragValue::new(&mut t.opacity[i][1]).range(0.0..=1.0).speed(0.005).max_decimals(3))
                        .accessible_name("point alpha");
                    note_drag(&r, out);
                });
            }
            Some(Handle::Color(i)) => {
                ui.horizontal(|ui| {
                    ui.label(format!("stop {}/{}", i + 1, t.color.len()));
                    let xs: Vec<f32> = t.color.iter().map(|p| p[0]).collect();
                    if let Some(x) = position_field(ui, "stop value", &xs, i, range, (speed, decimals), out) {
                        t.color[i][0] = x;
                    }
                });
                let rgb = stop_rgb(&t.color[i]);
                let mut hsva = match self.picker {
                    // The cached HSVA unless the stop changed colour elsewhere.
                    Some((j, h)) if j == i && close(h.to_rgb(), rgb) => h,
                    _ => Hsva::from_rgb(rgb),
                };
                if color_sliders(ui, &mut hsva, out) {
                    let [r, g, b] = hsva.to_rgb().map(|c| c.clamp(0.0, 1.0));
                    t.color[i][1..].copy_from_slice(&[r, g, b]);
                }
                self.picker = Some((i, hsva));
            }
            _ => {
                ui.label(egui::RichText::new("Click a point or stop to edit it; double-click adds, right-click removes").weak().small());
            }
        }
    }
}

/// The colour picker of a stop: a swatch with its sRGB hex code, and hue,
/// saturation and value sliders (value gamma-encoded, so its steps look even).
/// egui's own 2D picker has a copy button whose glyph the default fonts lack.
fn color_sliders(ui: &mut egui::Ui, hsva: &mut Hsva, out: &mut TransferResponse) -> bool {
    let mut hsvg = HsvaGamma::from(*hsva);
    let mut changed = false;
    ui.horizontal(|ui| {
        let [r, g, b] = hsva.to_rgb().map(gamma_u8_from_linear_f32);
        egui::color_picker::show_color(ui, Color32::from_rgb(r, g, b), vec2(36.0, 16.0));
        ui.monospace(format!("#{r:02x}{g:02x}{b:02x}")).on_hover_text("sRGB; the stop holds linear light");
    });
    for (name, value) in [("hue", &mut hsvg.h), ("saturation", &mut hsvg.s), ("value", &mut hsvg.v)] {
        let r = ui.add(egui::Slider::new(value, 0.0..=1.0).max_decimals(3).text(name)).accessible_name(format!("colour {name}"));
        note_drag(&r, out);
        changed |= r.changed();
    }
    if changed {
        *hsva = Hsva::from(hsvg);
    }
    changed
}

fn note_drag(r: &egui::Response, out: &mut TransferResponse) {
    out.drag_started |= r.drag_started();
    out.drag_stopped |= r.drag_stopped();
}

fn close(a: [f32; 3], b: [f32; 3]) -> bool {
    a.iter().zip(&b).all(|(a, b)| (a - b).abs() < 1e-4)
}

fn stop_rgb(c: &[f32; 4]) -> [f32; 3] {
    [c[1], c[2], c[3]]
}

/// Linear-light rgb to display bytes (gamma 2.2).
fn display_rgb(rgb: Vec3) -> [u8; 3] {
    rgb.to_array().map(|c| (c.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8)
}

/// The plot's x extent: the data range and the TF range together.
fn plot_domain(data_range: [f32; 2], range: [f32; 2]) -> [f32; 2] {
    let lo = data_range[0].min(range[0]);
    let hi = data_range[1].max(range[1]);
    if hi > lo { [lo, hi] } else { [lo, lo + 1.0] }
}

/// Decimals worth showing for values of this data range.
fn value_decimals(data_range: [f32; 2]) -> usize {
    (3.0 - data_span(data_range).log10().floor()).clamp(0.0, 6.0) as usize
}

/// `v` with the decimals worth showing for data spanning `domain`.
pub(crate) fn format_value(v: f32, domain: [f32; 2]) -> String {
    format!("{v:.*}", value_decimals(domain))
}

/// About `max` round tick values (1, 2 or 5 times a power of ten) in `domain`, with their labels.
fn nice_ticks(domain: [f32; 2], max: usize) -> Vec<(f32, String)> {
    let (lo, hi) = (f64::from(domain[0]), f64::from(domain[1]));
    let raw = (hi - lo) / max.max(1) as f64;
    if !(raw > 0.0 && raw.is_finite()) {
        return Vec::new();
    }
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let step = mag
        * if norm < 1.5 {
            1.0
        } else if norm < 3.0 {
            2.0
        } else if norm < 7.0 {
            5.0
        } else {
            10.0
        };
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let first = (lo / step).ceil() as i64;
    let last = (hi / step + 1e-6).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            let label = format!("{:.*}", decimals, if v == 0.0 { 0.0 } else { v });
            (v as f32, label)
        })
        .collect()
}

/// The typed data value of handle `i` of a curve whose positions are `xs`
/// (0..1 over `range`), named `name` for screen readers: the new position,
/// kept between its neighbours, when it was edited.
fn position_field(
    ui: &mut egui::Ui,
    name: &str,
    xs: &[f32],
    i: usize,
    range: [f32; 2],
    (speed, decimals): (f64, usize),
    out: &mut TransferResponse,
) -> Option<f32> {
    let mut v = range[0] + xs[i] * (range[1] - range[0]);
    let r = ui.add(egui::DragValue::new(&mut v).speed(speed).max_decimals(decimals)).accessible_name(name);
    note_drag(&r, out);
    r.changed().then(|| clamp_between(xs, i, (v - range[0]) / (range[1] - range[0])))
}

fn drag_handle(t: &mut Transfer, geo: &EditorGeometry, data_range: [f32; 2], handle: Handle, p: Pos2) {
    match handle {
        Handle::Opacity(i) => {
            let xs: Vec<f32> = t.opacity.iter().map(|q| q[0]).collect();
            t.opacity[i] = [clamp_between(&xs, i, geo.tf_x_at(p.x)), geo.alpha_at(p.y)];
        }
        Handle::Color(i) => {
            let xs: Vec<f32> = t.color.iter().map(|q| q[0]).collect();
            t.color[i][0] = clamp_between(&xs, i, geo.tf_x_at(p.x));
        }
        Handle::RangeLo | Handle::RangeHi => {
            let v = geo.value_at(p.x.clamp(geo.plot.left(), geo.plot.right()));
            let [lo, hi] = geo.range;
            let minw = min_width(data_range);
            if handle == Handle::RangeLo {
                set_range(t, v.min(hi - minw), hi, data_range)
            } else {
                set_range(t, lo, v.max(lo + minw), data_range)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_ticks_are_round_and_inside() {
        let t = nice_ticks([-1024.0, 3071.0], 4);
        let labels: Vec<&str> = t.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, ["-1000", "0", "1000", "2000", "3000"]);
        let t = nice_ticks([0.0, 1.0], 4);
        assert_eq!(t.first().unwrap().1, "0.0");
        assert_eq!(t.last().unwrap().1, "1.0");
        assert!(nice_ticks([1.0, 1.0], 4).is_empty());
    }
}
