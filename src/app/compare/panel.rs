//! Compare controls: the toolbar (the windows, compare on/off, layout,
//! linked camera, split position, difference gain) and, in the side panel,
//! the "post vs pre-integrated" preset, the reference measurement and each
//! view's overrides of the shared parameters.
//!
//! Each edits the [`CompareState`] it is lent (history follows it) and
//! returns what it cannot do itself as [`Action`]s: opening a window,
//! overrides read from a preset file.

use egui::RichText;

use crate::metrics::MAX_DIFF_GAIN;
use crate::params::{RenderParams, Stage};
use crate::registry::{self, Control, Value};

use crate::app::action::{Action, Window};
use crate::app::compare::{CompareState, Layout, Overrides, VIEW_NAMES};
use crate::app::controls::value_control;
use crate::app::presets::PresetEntry;
use crate::app::volumes::VolumeState;
use crate::params::Camera;

/// Which windows are open now (the toolbar's toggles).
#[derive(Clone, Copy, Debug, Default)]
pub struct OpenWindows {
    pub inspector: bool,
    pub slices: bool,
    pub convergence: bool,
}

/// The strip above the view.
///
/// `camera` is the shared camera (linking the cameras starts from it); a
/// window toggled open or closed is the returned action.
pub fn toolbar(compare: &mut CompareState, camera: &Camera, windows: OpenWindows, ui: &mut egui::Ui) -> Option<Action> {
    let mut action = None;
    ui.horizontal(|ui| {
        let mut toggle = |ui: &mut egui::Ui, window: Window, open: bool, text: &str, hover: &str| {
            let mut on = open;
            if ui.toggle_value(&mut on, text).on_hover_text(hover).changed() {
                action = Some(Action::ShowWindow(window, on));
            }
        };
        toggle(ui, Window::Inspector, windows.inspector, "Ray inspector (I)", "Click a pixel to pin its ray; Shift follows the pointer");
        toggle(
            ui,
            Window::Slices,
            windows.slices,
            "Volume slices",
            "The 3D view with axial, coronal and sagittal slices sharing a crosshair, at any mip level",
        );
        toggle(
            ui,
            Window::Convergence,
            windows.convergence,
            "Step convergence",
            "PSNR and GPU time against steps, shadow steps, shadow mip or accumulated frames",
        );
        ui.separator();
        ui.checkbox(&mut compare.enabled, "Compare (C)");
        ui.add_enabled_ui(compare.enabled, |ui| {
            let label = ui.label("Layout");
            egui::ComboBox::from_id_salt("compare layout")
                .selected_text(compare.layout.title())
                .show_ui(ui, |ui| {
                    for layout in Layout::ALL {
                        ui.selectable_value(&mut compare.layout, layout, layout.title());
                    }
                })
                .response
                .labelled_by(label.id);
            let mut linked = compare.settings.linked_camera;
            if ui.checkbox(&mut linked, "Link cameras").on_hover_text("Unlinked, dragging in a view orbits that view's camera").changed() {
                compare.settings.set_linked(linked, camera);
            }
            match compare.layout {
                Layout::Split => {
                    let label = ui.label("Divider");
                    ui.add(egui::Slider::new(&mut compare.split, 0.0..=1.0).custom_formatter(|v, _| format!("{:.0} %", v * 100.0)))
                        .labelled_by(label.id);
                }
                Layout::Difference => {
                    let label = ui.label("Gain");
                    if ui
                        .add(egui::Slider::new(&mut compare.diff_gain, 1.0..=MAX_DIFF_GAIN).logarithmic(true).prefix("x "))
                        .labelled_by(label.id)
                        .changed()
                    {
                        compare.diff_gain_auto = false;
                    }
                    ui.checkbox(&mut compare.diff_gain_auto, "fit")
                        .on_hover_text("Fit the gain to the difference: its 99th percentile at 3/4 of full scale");
                    // With compare off there are no views to compare: no stale figure.
                    let psnr = match compare.psnr.filter(|_| compare.enabled) {
                        Some(p) => format!("PSNR A vs B: {:.2} dB", p.db),
                        None if compare.enabled => "PSNR A vs B: ...".to_owned(),
                        None => "PSNR A vs B: --".to_owned(),
                    };
                    ui.label(RichText::new(psnr).monospace());
                }
                _ => {}
            }
        });
    });
    action
}

/// The one-click "post vs pre-integrated" comparison (compare on or off).
pub fn post_vs_preintegrated_button(compare: &mut CompareState, ui: &mut egui::Ui) {
    if ui
        .button("Post vs pre-integrated")
        .on_hover_text("A post-classified, B the same pre-integrated, as the difference view, each against a many-step reference")
        .clicked()
    {
        compare.post_vs_preintegrated();
    }
}

/// What the "Compare views" section reads besides the [`CompareState`] it edits.
pub struct ViewsContext<'a> {
    /// The shared parameters the overrides start from.
    pub params: &'a RenderParams,
    /// The notice that a typed value was clamped.
    pub clamp_notice: &'a mut Option<String>,
    /// The volume's mip levels and data range.
    pub volumes: &'a VolumeState,
    /// The presets a view's overrides can come from.
    pub presets: &'a [PresetEntry],
}

/// The side panel's per-view overrides (shown while compare is on); a view's
/// overrides taken from a preset file is the returned action.
pub fn views_section(compare: &mut CompareState, cx: ViewsContext, ui: &mut egui::Ui) -> Option<Action> {
    reference_section(compare, ui);
    ui.label(RichText::new("Each view renders the shared parameters with its own overrides").weak());
    let level_count = cx.volumes.level_count();
    let data_range = cx.volumes.cpu.as_ref().and_then(|v| v.volume.data_range());
    let count = compare.layout.view_count();
    let presets: Vec<_> = cx.presets.iter().filter(|e| e.error.is_none()).map(|e| (e.name.clone(), e.path.clone())).collect();
    let mut action = None;
    for (i, name) in VIEW_NAMES.iter().copied().enumerate().take(count) {
        let shared = cx.params;
        let notice = &mut *cx.clamp_notice;
        let overrides = &mut compare.settings.views[i].overrides;
        egui::CollapsingHeader::new(format!("View {name}: {}", overrides.summary()))
            .id_salt(("compare view settings", i))
            .default_open(i < 2)
            .show(ui, |ui| {
                override_grid(ui, name, overrides, shared, level_count, data_range, notice);
                ui.horizontal(|ui| {
                    if ui.button("Clear").on_hover_text("Use the shared parameters").clicked() {
                        *overrides = Overrides::default();
                    }
                    egui::ComboBox::from_id_salt(("view from preset", i))
                        .selected_text("From preset...")
                        .show_ui(ui, |ui| {
                            for (preset_name, path) in &presets {
                                if ui.selectable_label(false, preset_name).clicked() {
                                    action = Some(Action::OverridesFromPreset { view: i, path: path.clone() });
                                }
                            }
                        })
                        .response
                        .accessible_name(format!("View {name} overrides from a preset"))
                        .on_hover_text("Override the stage and every overridable key with a preset's");
                });
            });
    }
    action
}

/// The reference option: each view's PSNR against a many-step render of view A.
fn reference_section(compare: &mut CompareState, ui: &mut egui::Ui) {
    post_vs_preintegrated_button(compare, ui);
    let state = &mut compare.reference;
    ui.horizontal(|ui| {
        ui.checkbox(&mut state.enabled, "Against a reference").on_hover_text(
            "Each view's PSNR against view A rendered with many steps, post-classified, without jitter (rendered again when A changes)",
        );
        ui.add_enabled_ui(state.enabled, |ui| {
            let label = ui.label("Reference steps");
            ui.add(egui::DragValue::new(&mut state.steps).range(crate::limits::STEPS)).labelled_by(label.id);
        });
    });
    if !state.enabled {
        return;
    }
    let text = match state.latest() {
        Some((m, current)) => {
            let [w, h] = m.key.size;
            format!("{}{} ({w} x {h})", m.summary(), if current { "" } else { ", updating" })
        }
        None if state.error.is_none() => "measuring against the reference...".to_owned(),
        None => String::new(),
    };
    if !text.is_empty() {
        ui.label(RichText::new(text).monospace());
    }
    if let Some(e) = &state.error {
        ui.colored_label(ui.visuals().error_fg_color, format!("reference: {e}"));
    }
    ui.separator();
}

/// One checkbox per overridable key; its value widget is live while checked
/// and shows the shared value (where a new override starts) while not.
#[allow(clippy::too_many_arguments)]
fn override_grid(
    ui: &mut egui::Ui,
    view: &str,
    o: &mut Overrides,
    shared: &RenderParams,
    level_count: u32,
    data_range: Option<[f32; 2]>,
    notice: &mut Option<String>,
) {
    egui::Grid::new(("overrides", view)).num_columns(2).show(ui, |ui| {
        override_row(ui, "Stage", &mut o.stage, shared.stage, |ui, v| {
            egui::ComboBox::from_id_salt(("override stage", view))
                .selected_text(format!("{} {}", v.number(), v.name()))
                .show_ui(ui, |ui| {
                    for s in Stage::ALL {
                        ui.selectable_value(v, s, format!("{} {}", s.number(), s.name()));
                    }
                })
                .response
                .accessible_name(format!("View {view} stage"));
        });
        for row in registry::compare_rows() {
            // A mip level shows the level actually used.
            let shared_value = match row.control {
                Control::MipLevel => Some(Value::Int(shared.effective_shadow_mip(level_count))),
                _ => row.get(shared),
            };
            let Some(shared_value) = shared_value else { continue };
            let mut value = o.values.get(row.key).copied();
            let name = format!("View {view} {}", row.name().replace('_', " "));
            override_row(ui, row.label, &mut value, shared_value, |ui, v| value_control(ui, row, v, &name, None, level_count, notice));
            match value {
                Some(v) => o.values.insert(row.key, v),
                None => o.values.remove(row.key),
            };
        }
        override_row(ui, "Iso value", &mut o.iso_value, shared.effective_iso_value(data_range), |ui, v| {
            ui.add(egui::DragValue::new(v).speed(0.01 * data_range.map_or(1.0, |r| (r[1] - r[0]).max(1.0))))
                .accessible_name(format!("View {view} iso value"));
        });
        if let Some(range) = data_range {
            // The view's own TF: its range here (window/level against the
            // shared TF); a preset's whole TF comes with "From preset".
            override_row(ui, "Transfer function", &mut o.transfer, shared.transfer.clone(), |ui, t| {
                let [mut lo, mut hi] = t.effective_range(range);
                let speed = 0.002 * (range[1] - range[0]).max(1.0);
                let a = ui.add(egui::DragValue::new(&mut lo).speed(speed).prefix("lo ")).accessible_name(format!("View {view} TF low"));
                let b = ui.add(egui::DragValue::new(&mut hi).speed(speed).prefix("hi ")).accessible_name(format!("View {view} TF high"));
                if (a.changed() || b.changed()) && lo < hi {
                    t.range = Some([lo, hi]);
                }
            });
        }
    });
}

fn override_row<T: Clone>(ui: &mut egui::Ui, name: &str, value: &mut Option<T>, default: T, widget: impl FnOnce(&mut egui::Ui, &mut T)) {
    let mut on = value.is_some();
    if ui.checkbox(&mut on, name).changed() {
        *value = on.then(|| default.clone());
    }
    // In a grid each widget is a cell of its own: the value's widgets (the
    // TF's lo and hi) share the second column in one horizontal row, as they
    // do while disabled. Two cells pushed hi into a third column past the
    // side panel's edge, and the panel widened to hold it (issue 25).
    match value {
        Some(v) => {
            ui.horizontal(|ui| widget(ui, v));
        }
        None => {
            let mut shown = default;
            ui.add_enabled_ui(false, |ui| widget(ui, &mut shown));
        }
    }
    ui.end_row();
}
