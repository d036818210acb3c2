//! The side panel: every SPEC §3 parameter, grouped, with units and ranges,
//! plus volume picking, timing and shader status.

use egui::RichText;
use glam::Vec3;

use crate::params::{Camera, Mode, Stage, limits};

use super::timing::HISTORY_SECONDS;
use super::{BUILTIN_VOLUMES, WorkbenchApp, animated_light};

pub fn controls(app: &mut WorkbenchApp, ui: &mut egui::Ui) {
    ui.heading("volwb");
    super::preset_panel::section(app, ui);
    ui.separator();
    if app.compare.enabled {
        super::compare_panel::views_section(app, ui);
        ui.separator();
    }
    volume_section(app, ui);
    ui.separator();
    stage_section(app, ui);
    ui.separator();
    raymarch_section(app, ui);
    ui.separator();
    light_section(app, ui);
    ui.separator();
    camera_section(app, ui);
    ui.separator();
    super::export::section(app, ui);
    ui.separator();
    shader_section(app, ui);
}

fn volume_section(app: &mut WorkbenchApp, ui: &mut egui::Ui) {
    ui.label(RichText::new("Volume").strong());
    ui.horizontal(|ui| {
        if ui.button("Open...").on_hover_text("Open a raw volume file (or drop one on the window)").clicked()
            && let Some(path) = rfd::FileDialog::new().set_title("Open volume").pick_file() {
                app.open_volume(path.display().to_string());
            }
        egui::ComboBox::from_id_salt("builtin volumes")
            .selected_text("Built-in")
            .show_ui(ui, |ui| {
                for name in BUILTIN_VOLUMES {
                    if ui.selectable_label(false, name).clicked() {
                        app.open_volume(name);
                    }
                }
            })
            .response
            .accessible_name("Built-in volumes");
        if !app.recent.entries.is_empty() {
            let recent = app.recent.entries.clone();
            egui::ComboBox::from_id_salt("recent volumes")
                .selected_text("Recent")
                .show_ui(ui, |ui| {
                    for spec in recent {
                        if ui.selectable_label(false, &spec).clicked() {
                            app.open_volume(spec);
                        }
                    }
                })
                .response
                .accessible_name("Recent volumes");
        }
    });
    if let Some((spec, secs)) = app.loader.in_progress() {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label(format!("Loading {spec} ({secs:.1} s)"));
        });
    }
    if let Some(error) = &app.load_error {
        ui.colored_label(ui.visuals().error_fg_color, format!("Load failed: {error}"));
    }
    match &app.volume {
        Some(v) => {
            egui::Grid::new("volume info").num_columns(2).show(ui, |ui| {
                ui.label("File");
                ui.label(&v.source);
                ui.end_row();
                ui.label("Dims");
                ui.label(format!("{} x {} x {}", v.dims[0], v.dims[1], v.dims[2]));
                ui.end_row();
                ui.label("Size");
                ui.label(format!("{:.1} MiB (+{:.1} MiB mips)", v.bytes as f64 / 1048576.0, v.bytes as f64 / 7.0 / 1048576.0));
                ui.end_row();
                ui.label("Mip levels");
                ui.label(format!("{}", v.level_dims.len()));
                ui.end_row();
                ui.label("Loaded in");
                ui.label(if app.stable_readouts { "-- ms".to_owned() } else { format!("{:.0} ms", v.load_seconds * 1e3) });
                ui.end_row();
            });
        }
        None => {
            ui.label("No volume loaded");
        }
    }
}

fn stage_section(app: &mut WorkbenchApp, ui: &mut egui::Ui) {
    ui.label(RichText::new("Stage").strong());
    for stage in Stage::ALL {
        ui.radio_value(&mut app.params.stage, stage, format!("{} {}", stage.number(), stage.title()))
            .on_hover_text(format!("key {}", stage.number()));
    }
    ui.horizontal(|ui| {
        let label = ui.label("Mode");
        egui::ComboBox::from_id_salt("mode")
            .selected_text(app.params.mode.name())
            .show_ui(ui, |ui| {
                for mode in Mode::ALL {
                    ui.selectable_value(&mut app.params.mode, mode, mode.name());
                }
            })
            .response
            .labelled_by(label.id);
    });
}

fn raymarch_section(app: &mut WorkbenchApp, ui: &mut egui::Ui) {
    let level_count = app.level_count();
    let p = &mut app.params;
    ui.label(RichText::new("Raymarch").strong());
    egui::Grid::new("raymarch").num_columns(2).show(ui, |ui| {
        let label = ui.label("Density C").on_hover_text("a = 1 - exp(-C A dt / N); >= 0");
        ui.add(egui::Slider::new(&mut p.density, 0.0..=200.0).logarithmic(true).smallest_positive(0.01)).labelled_by(label.id);
        ui.end_row();
        let label = ui.label("Steps N");
        ui.add(egui::Slider::new(&mut p.steps, limits::STEPS).logarithmic(true)).labelled_by(label.id);
        ui.end_row();
        let label = ui.label("Shadow steps S");
        ui.add(egui::Slider::new(&mut p.shadow_steps, limits::SHADOW_STEPS).logarithmic(true)).labelled_by(label.id);
        ui.end_row();
        let label = ui.label("Shadow mip M");
        // The range follows the volume's mip count; a larger preset value is
        // clamped where it is used, not here, so it survives a volume switch.
        let last = level_count.saturating_sub(1);
        let mut level = p.effective_shadow_mip(level_count);
        if ui.add(egui::Slider::new(&mut level, 0..=last)).labelled_by(label.id).changed() {
            p.shadow_mip = level;
        }
        ui.end_row();
        if let Some(v) = &app.volume {
            ui.label("");
            let d = v.level_dims[level as usize];
            ui.label(format!("level {level} is {} x {} x {}", d[0], d[1], d[2]));
            ui.end_row();
        }
        let label = ui.label("Gamma");
        ui.add(egui::Slider::new(&mut p.gamma, 0.2..=4.0)).labelled_by(label.id);
        ui.end_row();
        ui.label("Background");
        ui.horizontal(|ui| {
            let mut srgb = p.background.to_array().map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8);
            if ui.color_edit_button_srgb(&mut srgb).accessible_name("Background colour").changed() {
                p.background = Vec3::from_array(srgb.map(|c| c as f32 / 255.0));
            }
            for (c, name) in [(&mut p.background.x, "Background red"), (&mut p.background.y, "Background green"), (&mut p.background.z, "Background blue")] {
                ui.add(egui::DragValue::new(c).range(0.0..=1.0).speed(0.005).max_decimals(3)).accessible_name(name);
            }
        });
        ui.end_row();
        let label = ui.label("Render scale");
        ui.add(egui::Slider::new(&mut app.render_scale, 0.25..=1.0).custom_formatter(|v, _| format!("{:.0} %", v * 100.0))).labelled_by(label.id);
        ui.end_row();
        ui.label("");
        ui.checkbox(&mut app.interaction_preview, "Preview while dragging")
            .on_hover_text("While the camera or a slider moves: half the render scale and half the steps; full quality once it stops");
        ui.end_row();
    });
}

/// Light direction as yaw/pitch degrees (yaw about +y from +z, pitch up).
pub fn light_angles(dir: Vec3) -> (f32, f32) {
    let d = dir.normalize_or(Vec3::Y);
    (d.x.atan2(d.z).to_degrees(), d.y.clamp(-1.0, 1.0).asin().to_degrees())
}

pub fn light_from_angles(yaw_deg: f32, pitch_deg: f32) -> Vec3 {
    let (yaw, pitch) = (yaw_deg.to_radians(), pitch_deg.to_radians());
    Vec3::new(pitch.cos() * yaw.sin(), pitch.sin(), pitch.cos() * yaw.cos())
}

fn light_section(app: &mut WorkbenchApp, ui: &mut egui::Ui) {
    ui.label(RichText::new("Light").strong());
    let (mut yaw, mut pitch) = light_angles(app.params.light_dir);
    let animating = app.light_animation.is_some();
    egui::Grid::new("light").num_columns(2).show(ui, |ui| {
        let label = ui.label("Yaw");
        let a = ui.add_enabled(!animating, egui::Slider::new(&mut yaw, -180.0..=180.0).suffix(" deg")).labelled_by(label.id);
        ui.end_row();
        let label = ui.label("Pitch");
        let b = ui.add_enabled(!animating, egui::Slider::new(&mut pitch, -90.0..=90.0).suffix(" deg")).labelled_by(label.id);
        ui.end_row();
        if a.changed() || b.changed() {
            app.params.light_dir = light_from_angles(yaw, pitch);
        }
    });
    let d = app.params.light_dir;
    ui.label(format!("towards the light: ({:.3}, {:.3}, {:.3})", d.x, d.y, d.z));
    let mut on = animating;
    if ui.checkbox(&mut on, "Animate (Space): normalize(cos t, 1, sin t)").changed() {
        app.light_animation = if on { Some(app.now()) } else { None };
        if !on {
            app.params.light_dir = animated_light(0.0).lerp(app.params.light_dir, 1.0);
        }
    }
}

fn camera_section(app: &mut WorkbenchApp, ui: &mut egui::Ui) {
    let c = &mut app.params.camera;
    ui.label(RichText::new("Camera").strong()).on_hover_text(
        "Drag: orbit. Right/middle drag: pan. Wheel: zoom. Double-click: reset.\nW/S dolly, A/D orbit, Q/E tilt, arrows pan.",
    );
    egui::Grid::new("camera").num_columns(2).show(ui, |ui| {
        let label = ui.label("Yaw");
        ui.add(egui::Slider::new(&mut c.yaw_deg, -180.0..=180.0).suffix(" deg")).labelled_by(label.id);
        ui.end_row();
        let label = ui.label("Pitch");
        ui.add(egui::Slider::new(&mut c.pitch_deg, limits::PITCH_DEG).suffix(" deg")).labelled_by(label.id);
        ui.end_row();
        let label = ui.label("Distance");
        ui.add(egui::Slider::new(&mut c.distance, 0.05..=20.0).logarithmic(true)).labelled_by(label.id);
        ui.end_row();
        let label = ui.label("Field of view");
        ui.add(egui::Slider::new(&mut c.fov_y_deg, 5.0..=170.0).suffix(" deg")).labelled_by(label.id);
        ui.end_row();
        ui.label("Target");
        ui.horizontal(|ui| {
            for (v, name) in [(&mut c.target.x, "Target x"), (&mut c.target.y, "Target y"), (&mut c.target.z, "Target z")] {
                ui.add(egui::DragValue::new(v).speed(0.01).max_decimals(3)).accessible_name(name);
            }
        });
        ui.end_row();
    });
    if ui.button("Reset view").clicked() {
        *c = Camera::default();
    }
}

/// The timing strip under the view: readout on the left, plot on the right.
pub fn timing(app: &mut WorkbenchApp, ui: &mut egui::Ui) {
    ui.horizontal(|ui| {
        ui.vertical(|ui| {
            ui.set_width(300.0);
            timing_readout(app, ui);
        });
        timing_plot(app, ui);
    });
}

fn timing_readout(app: &mut WorkbenchApp, ui: &mut egui::Ui) {
    ui.label(RichText::new("Timing").strong());
    if app.stable_readouts {
        ui.label("Adapter: (hidden for snapshots)");
        ui.label("GPU raymarch: -- ms");
        return;
    }
    ui.label(format!("Adapter: {}", app.adapter_label));
    let now = app.now();
    let (history, what) = if app.has_timestamps {
        (&app.gpu_history, "GPU raymarch")
    } else {
        ui.colored_label(ui.visuals().warn_fg_color, "This adapter has no timestamp queries: showing CPU frame time instead.");
        (&app.cpu_history, "CPU frame")
    };
    match history.window(now, 1.0) {
        Some(s) => {
            ui.label(RichText::new(format!("{what}: {:.2} ms", s.mean)).monospace().size(16.0));
            ui.label(format!("last second: min {:.2}  max {:.2} ms ({} frames)", s.min, s.max, s.count));
        }
        None => {
            ui.label(format!("{what}: no frames yet"));
        }
    }
    if app.has_timestamps
        && let Some(cpu) = app.cpu_history.last() {
            ui.label(format!("CPU frame: {cpu:.2} ms"));
        }
}

fn timing_plot(app: &mut WorkbenchApp, ui: &mut egui::Ui) {
    let (history, what) = if app.has_timestamps { (&app.gpu_history, "GPU raymarch") } else { (&app.cpu_history, "CPU frame") };
    let points = if app.stable_readouts { Vec::new() } else { history.points(app.now()) };
    egui_plot::Plot::new("timing plot")
        .height(110.0)
        .include_x(-HISTORY_SECONDS)
        .include_x(0.0)
        .include_y(0.0)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .x_axis_label("s")
        .y_axis_label("ms")
        .show(ui, |plot| {
            // Markers too: an idle view renders rarely, and one sample makes no line.
            plot.points(egui_plot::Points::new(what, egui_plot::PlotPoints::from(points.clone())).radius(2.0));
            plot.line(egui_plot::Line::new(what, egui_plot::PlotPoints::from(points)));
        });
}

fn shader_section(app: &mut WorkbenchApp, ui: &mut egui::Ui) {
    ui.label(RichText::new("Shader").strong());
    ui.checkbox(&mut app.shader.enabled, "Hot reload shaders/raymarch.wgsl");
    if app.shader_reloads > 0 {
        ui.label(format!("reloaded {} times", app.shader_reloads));
    }
    if let Some(error) = &app.shader_error {
        ui.colored_label(ui.visuals().error_fg_color, "Shader error (the last good shader keeps drawing):");
        ui.label(RichText::new(ascii_frames(error)).monospace().small());
    }
}

/// naga draws its diagnostics with box-drawing characters that egui's
/// built-in fonts lack; ASCII keeps them readable.
pub fn ascii_frames(text: &str) -> String {
    text.chars()
        .map(|c| match c {
            '\u{2500}'..='\u{257F}' => match c {
                '─' | '━' | '╌' | '┄' => '-',
                '│' | '┃' | '╎' | '┆' => '|',
                _ => '+',
            },
            c => c,
        })
        .collect()
}
