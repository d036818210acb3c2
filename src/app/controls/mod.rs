//! The workbench's controls for registry rows ([`crate::registry`]): one
//! widget per row, chosen by its [`Control`] and bounded by its range, used by
//! the side panel's sections and by the compare views' overrides.
//!
//! The log-scale rail and the typed-value box they use are [`widgets`].

pub mod widgets;

use crate::params::RenderParams;
use crate::registry::{self, Control, Kind, Param, Section, Value};

use crate::app::controls::widgets::log_value;

/// Grid rows (label, control) for the generic rows of `section`, in registry
/// order. `custom(ui, row, p)` is asked first and draws the row itself when it
/// returns true (a control that needs more than the row, such as the shadow
/// mip's level sizes). A change goes through [`Param::set_by_hand`].
pub fn section_grid_rows(
    ui: &mut egui::Ui,
    section: Section,
    p: &mut RenderParams,
    level_count: u32,
    notice: &mut Option<String>,
    mut custom: impl FnMut(&mut egui::Ui, &'static Param, &mut RenderParams, &mut Option<String>) -> bool,
) {
    for row in registry::section_rows(section) {
        if custom(ui, row, p, notice) {
            continue;
        }
        labelled_control(ui, row, p, level_count, notice);
        ui.end_row();
    }
}

/// One row's label and control in two grid cells (a checkbox carries its own
/// label); its hover text is the row's doc.
pub fn labelled_control(ui: &mut egui::Ui, row: &'static Param, p: &mut RenderParams, level_count: u32, notice: &mut Option<String>) {
    let Some(mut value) = row.get(p) else { return };
    let enabled = row.enabled_by.and_then(registry::param).and_then(|r| r.get(p)).is_none_or(|v| v == Value::Bool(true));
    let before = value;
    if let (Control::Check, Value::Bool(on)) = (row.control, &mut value) {
        ui.label("");
        ui.add_enabled(enabled, egui::Checkbox::new(on, row.label)).on_hover_text(row.doc);
    } else {
        let label = ui.label(row.label).on_hover_text(row.doc);
        ui.add_enabled_ui(enabled, |ui| value_control(ui, row, &mut value, row.label, Some(label.id), level_count, notice));
    }
    if !value.same(before) {
        row.set_by_hand(p, value);
    }
}

/// The control of one value of `row`, labelled by `label` (else named `name`).
/// `level_count` bounds mip levels; `notice` reports clamped typed values.
pub fn value_control(
    ui: &mut egui::Ui,
    row: &Param,
    value: &mut Value,
    name: &str,
    label: Option<egui::Id>,
    level_count: u32,
    notice: &mut Option<String>,
) {
    let named = |response: egui::Response| match label {
        Some(id) => response.labelled_by(id),
        None => response.accessible_name(name),
    };
    match (row.control, value, row.kind) {
        (Control::Log { smallest, max }, Value::Int(n), Kind::Int { min, max: top, .. }) => {
            let top = max.map_or(top, |m| m as u32);
            log_value(ui, n, min..=top, smallest, name, label, notice);
        }
        (Control::Log { smallest, max }, Value::Float(x), Kind::Float { valid, .. }) => {
            let top = max.map_or(valid.max, |m| m as f32);
            log_value(ui, x, valid.min..=top, smallest, name, label, notice);
        }
        (Control::Slider { min, max, log }, Value::Int(n), _) => {
            named(ui.add(egui::Slider::new(n, min as u32..=max as u32).logarithmic(log).suffix(unit(row))));
        }
        (Control::Slider { min, max, log }, Value::Float(x), _) => {
            named(ui.add(egui::Slider::new(x, min as f32..=max as f32).logarithmic(log).suffix(unit(row))));
        }
        (Control::Drag, Value::Int(n), Kind::Int { min, max, .. }) => {
            named(ui.add(egui::DragValue::new(n).range(min..=max)));
        }
        (Control::Drag, Value::Float(x), Kind::Float { valid, .. }) => {
            named(ui.add(egui::DragValue::new(x).range(valid.min..=valid.max).speed(0.01)));
        }
        (Control::MipLevel, Value::Int(n), _) => {
            let last = level_count.saturating_sub(1);
            *n = (*n).min(last);
            named(ui.add(egui::Slider::new(n, 0..=last)));
        }
        (Control::Menu, Value::Choice(i), Kind::Choice { names, .. }) => {
            let response = egui::ComboBox::from_id_salt((row.key, name))
                .selected_text(names[*i])
                .show_ui(ui, |ui| {
                    for (j, n) in names.iter().enumerate() {
                        ui.selectable_value(i, j, *n);
                    }
                })
                .response;
            named(response);
        }
        (Control::Menu, Value::Int(n), Kind::Int { one_of, .. }) => {
            let text = |v: u32| if row.unit.is_empty() { v.to_string() } else { format!("{v} {}", row.unit) };
            let response = egui::ComboBox::from_id_salt((row.key, name))
                .selected_text(text(*n))
                .show_ui(ui, |ui| {
                    for &v in one_of {
                        ui.selectable_value(n, v, text(v));
                    }
                })
                .response;
            named(response);
        }
        (_, Value::Bool(on), _) => {
            named(ui.checkbox(on, ""));
        }
        (control, value, _) => {
            ui.label(format!("{}: no {control:?} control for {value:?}", row.key));
        }
    }
}

fn unit(row: &Param) -> String {
    if row.unit.is_empty() { String::new() } else { format!(" {}", row.unit) }
}
