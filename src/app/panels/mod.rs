//! The side panel: every SPEC §3 parameter, grouped, with units and ranges,
//! plus timing and shader status. The sections of a feature are its folder's
//! (the Volume section is [`crate::app::volumes::panel`], the Presets section
//! [`crate::app::presets::panel`]); the registry rows' widgets are
//! [`crate::app::controls`].

use egui::RichText;
use glam::Vec3;

use crate::params::{Camera, RenderParams, Stage, limits};
use crate::reference::iso::iso_outside_data;
use crate::registry::{self, Control, Param, Section, Value};

use crate::app::WorkbenchApp;
use crate::app::action::Action;
use crate::app::compare::panel::ViewsContext;
use crate::app::controls::{section_grid_rows, value_control};
use crate::app::hot_reload::ShaderState;
use crate::app::presets::panel::PresetShown;
use crate::app::view::timing::{HISTORY_SECONDS, TimingState};
use crate::app::viewport::{ViewportState, animated_light};
use crate::app::volumes::VolumeState;
use crate::app::volumes::panel::VolumeSection;

/// The side panel's sections, in a fixed order: each collapses (egui keeps
/// the state), and compare's views section is always last, so turning compare
/// on or off moves nothing above it.
///
/// This is the one place that takes the whole app: it lends each section
/// the parts it edits and applies the [`Action`]s it returns, right after
/// it (so the sections below see the result). It does nothing else.
pub fn controls(app: &mut WorkbenchApp, ui: &mut egui::Ui) {
    // Every frame draws this panel: the start-up load's frame times.
    app.note_load_frame();
    // No heading: the window's title names the app, and the row lets every
    // section's header fit a 1280x800 window.
    section(ui, "Presets", true, |ui| {
        // The banner's answer first: the marker shows the state it leaves.
        let answer = crate::app::presets::watch::banner(&app.presets, ui);
        app.apply_some(answer);
        let shown = PresetShown { dirty: app.preset_dirty(), can_undo: app.history.can_undo(), can_redo: app.history.can_redo() };
        let actions = crate::app::presets::panel::section(&mut app.presets, &mut app.params, shown, ui);
        app.apply_all(actions);
    });
    section(ui, "Volume", true, |ui| {
        let WorkbenchApp { volumes, stable_readouts, params, .. } = app;
        let lent = VolumeSection { volumes, stable_readouts: *stable_readouts, params };
        let actions = crate::app::volumes::panel::section(lent, ui);
        app.apply_all(actions);
    });
    section(ui, "Stage", true, |ui| stage_section(&mut app.param_edit(), ui));
    section(ui, "Raymarch", true, |ui| raymarch_section(&mut app.param_edit(), ui));
    if app.volumes.cpu.as_ref().is_some_and(|v| v.volume.is_scalar()) {
        section(ui, "Transfer function", true, |ui| {
            crate::app::transfer::section(&mut app.transfer_ui, &mut app.params, app.volumes.cpu.as_deref(), ui)
        });
    }
    section(ui, "Surface and lighting", false, |ui| surface_section(&mut app.param_edit(), ui));
    section(ui, "Acceleration", false, |ui| {
        let WorkbenchApp { params, clamp_notice, volumes, viewport, .. } = app;
        acceleration_section(&mut ParamEdit { params, clamp_notice, volumes }, viewport, ui);
    });
    let now = app.now();
    section(ui, "Light", false, |ui| light_section(&mut app.params.light_dir, &mut app.viewport, now, ui));
    section(ui, "Camera", false, |ui| camera_section(&mut app.params.camera, ui));
    // A label volume that just arrived with a preset opens the section.
    let reveal = std::mem::take(&mut app.cut.reveal);
    section_opened(ui, "Cut and labels", false, reveal, |ui| {
        let WorkbenchApp { params, cut, labels, volumes, .. } = app;
        let action = crate::app::cut::section(params, cut, labels, volumes.cpu.as_deref(), ui);
        app.apply_some(action);
    });
    section(ui, "Export PNG", false, |ui| {
        if crate::app::export::section(&mut app.export, &app.compare, app.viewport.size, ui) {
            app.apply(Action::ExportPng);
        }
    });
    section(ui, "Shader", false, |ui| shader_section(&mut app.shader, ui));
    section(ui, "Compare views", false, |ui| {
        if app.compare.enabled {
            let WorkbenchApp { compare, params, clamp_notice, volumes, presets, .. } = app;
            let cx = ViewsContext { params, clamp_notice, volumes, presets: &presets.entries };
            let action = crate::app::compare::panel::views_section(compare, cx, ui);
            app.apply_some(action);
        } else {
            ui.label(RichText::new("Compare is off: C or the toolbar turns it on").weak());
            crate::app::compare::panel::post_vs_preintegrated_button(&mut app.compare, ui);
        }
    });
}

/// The titles of the side panel's sections, top to bottom.
/// (The "Transfer function" section, after Raymarch, shows only for a scalar volume.)
pub const SECTIONS: [&str; 12] = [
    "Presets",
    "Volume",
    "Stage",
    "Raymarch",
    "Surface and lighting",
    "Acceleration",
    "Light",
    "Camera",
    "Cut and labels",
    "Export PNG",
    "Shader",
    "Compare views",
];

/// What the parameter sections may touch: the parameters and the notice that
/// a typed value was clamped; the volume they only read (its mip levels and
/// their sizes, its data range).
pub struct ParamEdit<'a> {
    pub params: &'a mut RenderParams,
    pub clamp_notice: &'a mut Option<String>,
    pub volumes: &'a VolumeState,
}

fn section(ui: &mut egui::Ui, title: &str, open: bool, body: impl FnOnce(&mut egui::Ui)) {
    section_opened(ui, title, open, false, body);
}

/// [`section`], opened this frame when `reveal`.
fn section_opened(ui: &mut egui::Ui, title: &str, open: bool, reveal: bool, body: impl FnOnce(&mut egui::Ui)) {
    egui::CollapsingHeader::new(RichText::new(title).strong())
        .id_salt(("panel section", title))
        .default_open(open)
        .open(reveal.then_some(true))
        .show(ui, body);
}

fn stage_section(edit: &mut ParamEdit, ui: &mut egui::Ui) {
    // Two columns: the course's five, then the three beyond it.
    ui.columns(2, |columns| {
        for stage in Stage::ALL {
            let column = &mut columns[usize::from(!Stage::COURSE.contains(&stage))];
            column
                .radio_value(&mut edit.params.stage, stage, format!("{} {}", stage.number(), stage.title()))
                .on_hover_text(format!("key {}", stage.number()));
        }
    });
    let level_count = edit.volumes.level_count();
    for row in registry::section_rows(Section::Stage).filter(|r| r.control != Control::Custom) {
        ui.horizontal(|ui| {
            let label = ui.label(row.label).on_hover_text(row.doc);
            let Some(mut value) = row.get(edit.params) else { return };
            let before = value;
            value_control(ui, row, &mut value, row.label, Some(label.id), level_count, edit.clamp_notice);
            if !value.same(before) {
                row.set_by_hand(edit.params, value);
            }
        });
    }
}

fn raymarch_section(edit: &mut ParamEdit, ui: &mut egui::Ui) {
    let level_count = edit.volumes.level_count();
    let info = edit.volumes.info.as_ref();
    let dims_of = |level: u32| info.map(|v| v.level_dims[level as usize]);
    let p = &mut *edit.params;
    let notice = &mut *edit.clamp_notice;
    egui::Grid::new("raymarch").num_columns(2).show(ui, |ui| {
        section_grid_rows(ui, Section::Raymarch, p, level_count, notice, |ui, row, p, _notice| {
            if row.control != Control::MipLevel {
                return false;
            }
            shadow_mip_row(ui, row, p, level_count, dims_of);
            true
        });
        ui.label("Background");
        ui.horizontal(|ui| {
            let mut srgb = p.background.to_array().map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8);
            if ui.color_edit_button_srgb(&mut srgb).accessible_name("Background colour").changed() {
                p.background = Vec3::from_array(srgb.map(|c| c as f32 / 255.0));
            }
            for (c, name) in [
                (&mut p.background.x, "Background red"),
                (&mut p.background.y, "Background green"),
                (&mut p.background.z, "Background blue"),
            ] {
                ui.add(egui::DragValue::new(c).range(0.0..=1.0).speed(0.005).max_decimals(3)).accessible_name(name);
            }
        });
        ui.end_row();
    });
    // The log rails' clamp notice, under the section's grid, whose cells do
    // not wrap: here it wraps at the panel's width.
    if let Some(text) = notice.as_ref() {
        ui.add(egui::Label::new(egui::RichText::new(text).color(ui.visuals().warn_fg_color)).wrap());
    }
}

/// The shadow mip: a slider over the volume's levels with the size of the
/// level used, its `shadow_mip_auto` checkbox, and a warning for a coarse level.
fn shadow_mip_row(ui: &mut egui::Ui, row: &Param, p: &mut RenderParams, level_count: u32, dims_of: impl Fn(u32) -> Option<[u32; 3]>) {
    let label = ui.label(row.label).on_hover_text(row.doc);
    // The range follows the volume's mip count; a larger preset value is
    // clamped where it is used, not here, so it survives a volume switch.
    let last = level_count.saturating_sub(1);
    let mut level = p.effective_shadow_mip(level_count);
    // The level's size beside the slider (one row: the panel fits 1280x800).
    let dims = dims_of(level);
    let text = dims.map_or(String::new(), |d| format!("level {level} is {} x {} x {}", d[0], d[1], d[2]));
    ui.horizontal(|ui| {
        if ui.add(egui::Slider::new(&mut level, 0..=last).text(text)).labelled_by(label.id).changed() {
            row.set_by_hand(p, Value::Int(level));
        }
        if let Some(auto) = row.turns_off.and_then(registry::param) {
            ui.checkbox(&mut p.shadow_mip_auto, auto.label).on_hover_text(auto.doc);
        }
    });
    ui.end_row();
    // Only stage 5's shadow rays read the level: elsewhere the advice is noise.
    if p.stage == crate::params::Stage::Shadows
        && let Some(warning) = dims.and_then(|d| shadow_level_warning(level, d))
    {
        warning_row(ui, warning);
    }
}

/// A grid row under a slider row holding a warning, wrapped to the slider
/// row's width: a grid cell would otherwise widen the side panel, and with it
/// shrink (and restart) the view.
fn warning_row(ui: &mut egui::Ui, warning: String) {
    ui.label("");
    let text = egui::RichText::new(warning).color(ui.visuals().warn_fg_color);
    ui.scope(|ui| {
        ui.set_max_width(WARNING_WIDTH);
        ui.add(egui::Label::new(text).wrap());
    });
    ui.end_row();
}

/// How much of the view is rendered, and the cheap preview while dragging.
fn speed_rows(viewport: &mut ViewportState, ui: &mut egui::Ui) {
    let label = ui.label("Render scale");
    ui.add(egui::Slider::new(&mut viewport.render_scale, 0.25..=1.0).custom_formatter(|v, _| format!("{:.0} %", v * 100.0)))
        .labelled_by(label.id);
    ui.end_row();
    ui.label("");
    ui.checkbox(&mut viewport.interaction_preview, "Preview while dragging").on_hover_text(
        "While the camera, a slider, the TF or a crop handle moves: a lower render scale and fewer steps that hold the target frame time; full quality (and accumulation) once it stops",
    );
    ui.end_row();
    let label = ui.label("Target frame time");
    ui.add_enabled(
        viewport.interaction_preview,
        egui::Slider::new(&mut viewport.quality.target_ms, 5.0..=200.0).logarithmic(true).suffix(" ms").max_decimals(0),
    )
    .labelled_by(label.id)
    .on_hover_text("The GPU time a drag frame aims at (chosen from the measured times: about pixels x steps)");
    ui.end_row();
}

/// SPEC §7: the iso value, Blinn-Phong shading of composite and shadows, and
/// the `[lighting]` coefficients.
fn surface_section(edit: &mut ParamEdit, ui: &mut egui::Ui) {
    let volume = edit.volumes.cpu.as_ref();
    let data_range = volume.and_then(|v| v.volume.data_range());
    let p = &mut *edit.params;
    egui::Grid::new("surface").num_columns(2).show(ui, |ui| {
        let label = ui.label("Iso value").on_hover_text("stage 8: the first sample with f >= iso value (data units; RGBA: an alpha)");
        let (lo, hi) = match data_range {
            Some(r) => (r[0], r[1].max(r[0] + 1.0)),
            None => (0.0, 1.0),
        };
        let mut iso = p.effective_iso_value(data_range);
        let slider = ui.add(egui::Slider::new(&mut iso, lo..=hi).clamping(egui::SliderClamping::Never)).labelled_by(label.id);
        if slider.changed() {
            p.iso_value = Some(iso);
        }
        ui.end_row();
        if let Some(side) = volume.and_then(|v| iso_outside_data(&v.volume.data, iso)) {
            warning_row(ui, format!("iso value {iso} is outside the data ({lo} to {hi}): {}", side.shows()));
        }
        section_grid_rows(ui, Section::Surface, p, 0, &mut None, |_, _, _, _| false);
    });
}

/// The project's acceleration keys (README "Preset keys beyond SPEC"), the
/// render scale and the drag preview.
fn acceleration_section(edit: &mut ParamEdit, viewport: &mut ViewportState, ui: &mut egui::Ui) {
    egui::Grid::new("acceleration").num_columns(2).show(ui, |ui| {
        speed_rows(viewport, ui);
        let level_count = edit.volumes.level_count();
        section_grid_rows(ui, Section::Acceleration, edit.params, level_count, edit.clamp_notice, |_, _, _, _| false);
        // Issue 24: the view accumulates this many jittered frames while still.
        let label = ui.label("Accumulate");
        let p = &mut *edit.params;
        ui.add_enabled(p.accel.jitter, egui::Slider::new(&mut p.accumulate, 1..=1024).logarithmic(true))
            .labelled_by(label.id)
            .on_hover_text("With jitter: frames averaged in linear light while the view is still (`accumulate`), as volwb render");
        ui.end_row();
    });
}

/// Width a warning under a slider row wraps at (about the row's).
const WARNING_WIDTH: f32 = 300.0;

/// Fewer texels a side than this on the shadow level gets a warning.
pub const COARSEST_SHADOW_LEVEL: u32 = 8;

/// A warning when shadow rays read a level coarser than 8^3; none at level 0,
/// where the advice to lower the level cannot be followed (a 16x16x5 series).
pub fn shadow_level_warning(level: u32, dims: [u32; 3]) -> Option<String> {
    let smallest = dims.into_iter().min()?;
    (level > 0 && smallest < COARSEST_SHADOW_LEVEL).then(|| {
        format!(
            "Coarse shadows: level {level} has only {smallest} {texels} a side (under {n}^3); lower the shadow mip M",
            texels = if smallest == 1 { "texel" } else { "texels" },
            n = COARSEST_SHADOW_LEVEL
        )
    })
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

/// The light direction (`light_dir`) and its animation (the viewport's).
fn light_section(light_dir: &mut Vec3, viewport: &mut ViewportState, now: f64, ui: &mut egui::Ui) {
    let (mut yaw, mut pitch) = light_angles(*light_dir);
    let animating = viewport.light_animation.is_some();
    egui::Grid::new("light").num_columns(2).show(ui, |ui| {
        let label = ui.label("Yaw");
        let a = ui.add_enabled(!animating, egui::Slider::new(&mut yaw, -180.0..=180.0).suffix(" deg")).labelled_by(label.id);
        ui.end_row();
        let label = ui.label("Pitch");
        let b = ui.add_enabled(!animating, egui::Slider::new(&mut pitch, -90.0..=90.0).suffix(" deg")).labelled_by(label.id);
        ui.end_row();
        if a.changed() || b.changed() {
            *light_dir = light_from_angles(yaw, pitch);
        }
    });
    let d = *light_dir;
    ui.label(format!("towards the light: ({:.3}, {:.3}, {:.3})", d.x, d.y, d.z));
    let mut on = animating;
    if ui.checkbox(&mut on, "Animate (Space): normalize(cos t, 1, sin t)").changed() {
        viewport.light_animation = if on { Some(now) } else { None };
        if !on {
            *light_dir = animated_light(0.0).lerp(*light_dir, 1.0);
        }
    }
}

fn camera_section(c: &mut Camera, ui: &mut egui::Ui) {
    ui.label(
        RichText::new("Drag: orbit. Right/middle drag: pan. Wheel: zoom. Double-click: reset. W/S dolly, A/D orbit, Q/E tilt, arrows pan.")
            .weak(),
    );
    egui::Grid::new("camera").num_columns(2).show(ui, |ui| {
        let label = ui.label("Yaw");
        ui.add(egui::Slider::new(&mut c.yaw_deg, -180.0..=180.0).suffix(" deg")).labelled_by(label.id);
        ui.end_row();
        let label = ui.label("Pitch");
        ui.add(egui::Slider::new(&mut c.pitch_deg, limits::PITCH_DEG).suffix(" deg")).labelled_by(label.id);
        ui.end_row();
        let label = ui.label("Distance");
        ui.add(egui::Slider::new(&mut c.distance, 0.05..=20.0).logarithmic(true).custom_formatter(|v, _| format!("{v:.3}")))
            .labelled_by(label.id);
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

impl WorkbenchApp {
    /// What the Timing panel shows of the app ([`timing`]).
    pub fn timing_shown(&self) -> TimingShown {
        TimingShown {
            views: if self.compare.enabled { self.compare.layout.view_count() } else { 1 },
            compare: self.compare.enabled,
            stable: self.stable_readouts,
            memory: self.timing.memory.map(|(_, m)| m),
            now: self.now(),
            frame: self.time_frames(),
        }
    }
}

/// The timing strip under the view: readout on the left, plot on the right.
/// It only shows: it keeps its own [`TimingState`]'s readout height.
pub fn timing(t: &mut TimingState, shown: &TimingShown, ui: &mut egui::Ui) {
    let views = shown.views;
    // The panel never gets shorter while the views stay the same: a readout
    // line that comes and goes (a wrapped time, the drag preview's) would
    // resize the view above it, and a view of a new size renders its frame
    // again from scratch.
    ui.set_min_height(t.readout_floor(views));
    ui.horizontal(|ui| {
        ui.vertical(|ui| {
            ui.set_width(300.0);
            timing_readout(t, shown, ui);
        });
        timing_plot(t, shown, ui);
    });
    t.note_readout_height(views, ui.min_rect().height());
}

/// What the Timing panel reads besides its own [`TimingState`]: the views
/// shown, whether times are hidden (snapshots), the GPU memory, the clock.
pub struct TimingShown {
    views: usize,
    compare: bool,
    stable: bool,
    memory: Option<crate::app::view::timing::GpuMemory>,
    now: f64,
    /// SPEC §8: the frame shown of a 4D volume and the frames it has.
    frame: Option<(u32, u32)>,
}

impl TimingShown {
    fn name(&self, view: usize) -> &'static str {
        if self.compare { crate::app::compare::VIEW_NAMES[view] } else { "view" }
    }
}

fn timing_readout(t: &TimingState, shown: &TimingShown, ui: &mut egui::Ui) {
    match shown.frame {
        Some((k, n)) => ui.label(RichText::new(format!("Timing, time = {k} (frames 0-{})", n - 1)).strong()),
        None => ui.label(RichText::new("Timing").strong()),
    };
    if shown.stable {
        ui.label("Adapter: (hidden for snapshots)");
        ui.label("GPU raymarch: -- ms");
        return;
    }
    let memory = shown.memory.map_or(String::new(), |m| format!(", {:.1} MiB of GPU memory", m.allocated as f64 / 1048576.0));
    ui.label(format!("Adapter: {}{memory}", t.adapter_label))
        .on_hover_text("Memory: what wgpu's allocator holds for this app's buffers and textures");
    if !t.has_timestamps {
        ui.colored_label(ui.visuals().warn_fg_color, "This adapter has no timestamp queries: showing CPU frame time instead.");
        match t.cpu.last() {
            Some(ms) => ui.label(RichText::new(format!("CPU frame: {ms:.2} ms")).monospace().size(16.0)),
            None => ui.label("CPU frame: no frames yet"),
        };
        return;
    }
    for i in 0..shown.views {
        let name = if shown.compare { format!("view {}", shown.name(i)) } else { "view".to_owned() };
        let text = crate::app::view::timing::frame_time_text(t.last_gpu[i], None, true);
        let size = t.last_gpu[i].map_or(String::new(), |g| format!(" at {}x{}", g.size[0], g.size[1]));
        let headline = format!("GPU raymarch, {name}, full quality{size}: {text}");
        if i == 0 && !shown.compare {
            ui.label(RichText::new(headline).monospace().size(14.0));
        } else {
            ui.label(RichText::new(headline).monospace());
        }
        // Frames of a still view swing on a busy machine: the median says more.
        if let Some(s) = t.gpu[i].median_spread(shown.now) {
            let line = format!("median {:.2} ms over {} frames, 10-90 % {:.2}-{:.2} ms", s.median, s.count, s.p10, s.p90);
            if s.relative() > crate::app::view::timing::LARGE_SPREAD {
                ui.colored_label(ui.visuals().warn_fg_color, format!("{line}: a wide spread (a busy machine, or changing settings)"));
            } else {
                ui.label(line);
            }
        }
    }
    let previews: Vec<String> = (0..shown.views)
        .filter_map(|i| t.last_preview_gpu[i].map(|p| (i, p)))
        .map(|(i, p)| if shown.compare { format!("{} {:.2}", shown.name(i), p.ms) } else { format!("{:.2}", p.ms) })
        .collect();
    // Both lines are there from the first frame, so that the panel keeps its
    // height when they first get a value (the view above it would be resized).
    let previews = if previews.is_empty() { "--".to_owned() } else { previews.join(", ") };
    ui.label(format!("Drag preview (interaction quality): {previews} ms"))
        .on_hover_text("The frames drawn while dragging; not what the settings cost");
    match t.cpu.last() {
        Some(cpu) => ui.label(format!("CPU frame: {cpu:.2} ms")),
        None => ui.label("CPU frame: -- ms"),
    };
}

/// Grid lines and labels of the timing plot's ms axis at 1, 2 or 5 times a
/// power of ten, two to five of them over the range. egui_plot's default
/// steps are powers of ten, and it hides labels closer than 20 points: in a
/// plot 70 points high, a range of 0 to 840 ms had its 100 ms labels hidden
/// and no 1000 to show, so only "0" was labelled.
pub fn time_grid(input: egui_plot::GridInput) -> Vec<egui_plot::GridMark> {
    let (lo, hi) = input.bounds;
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return Vec::new();
    }
    let target = span / 3.0;
    let magnitude = 10f64.powf(target.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * magnitude).find(|&s| s >= target).unwrap_or(10.0 * magnitude);
    let (first, last) = ((lo / step).ceil() as i64, (hi / step).floor() as i64);
    (first..=last).map(|k| egui_plot::GridMark { value: k as f64 * step, step_size: step }).collect()
}

/// A mark of [`time_grid`] with the decimals its step needs (egui_plot's
/// default rounds the decimals of a 0.5 step to none and shows "0").
pub fn time_label(mark: egui_plot::GridMark) -> String {
    let decimals = (-mark.step_size.log10()).ceil().max(0.0) as usize;
    format!("{:.*}", decimals, mark.value)
}

fn timing_plot(t: &TimingState, shown: &TimingShown, ui: &mut egui::Ui) {
    let now = shown.now;
    // One full-quality series per view shown (the CPU frame time without timestamps).
    let series: Vec<(String, Vec<[f64; 2]>)> = if !t.has_timestamps {
        vec![("CPU frame".to_owned(), t.cpu.points(now))]
    } else if shown.compare {
        (0..shown.views).map(|v| (format!("{} full quality", shown.name(v)), t.gpu[v].points(now))).collect()
    } else {
        vec![("full quality".to_owned(), t.gpu[0].points(now))]
    };
    let series: Vec<_> = series.into_iter().map(|(what, points)| (what, if shown.stable { Vec::new() } else { points })).collect();
    let previews = if shown.stable || !t.has_timestamps { Vec::new() } else { t.preview.points(now) };
    // Room above the highest point, and a y range even with no points, so the axis always has labels.
    let top = series.iter().flat_map(|(_, points)| points).chain(&previews).map(|p| p[1]).fold(1.0, f64::max) * 1.15;
    egui_plot::Plot::new("timing plot")
        .height(110.0)
        .include_x(-HISTORY_SECONDS)
        .include_x(0.0)
        .include_y(0.0)
        .include_y(top)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .x_axis_label("s")
        .y_axis_label("ms")
        // Room for four digits, so the axis keeps its width as the times change.
        .y_axis_min_width(36.0)
        .y_grid_spacer(time_grid)
        .y_axis_formatter(|mark, _| time_label(mark))
        .legend(egui_plot::Legend::default().position(egui_plot::Corner::LeftTop))
        .show(ui, |plot| {
            // Markers too: an idle view renders rarely, and one sample makes no line.
            for (what, points) in series {
                plot.points(egui_plot::Points::new(what.as_str(), egui_plot::PlotPoints::from(points.clone())).radius(2.0));
                plot.line(egui_plot::Line::new(what, egui_plot::PlotPoints::from(points)));
            }
            if !previews.is_empty() {
                plot.points(egui_plot::Points::new("drag preview", egui_plot::PlotPoints::from(previews)).radius(2.0));
            }
        });
}

fn shader_section(shader: &mut ShaderState, ui: &mut egui::Ui) {
    ui.checkbox(&mut shader.watcher.enabled, "Hot reload the raymarch shader");
    // The checkout's files (compiled in), whatever folder the app runs from.
    let path = shader.watcher.path.display();
    let watched = if shader.watcher.path.is_file() {
        format!("watches {path} and its includes ({} files)", shader.watcher.file_count())
    } else {
        format!("{path} is not there: hot reload needs the source tree the app was built from")
    };
    ui.add(egui::Label::new(RichText::new(watched).small()).wrap());
    if shader.reloads > 0 {
        ui.label(format!("reloaded {} times", shader.reloads));
    }
    if let Some(error) = &shader.error {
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

#[cfg(test)]
mod tests {
    use super::{time_grid, time_label};

    fn marks(lo: f64, hi: f64) -> Vec<f64> {
        time_grid(egui_plot::GridInput { bounds: (lo, hi), base_step_size: 1.0 }).iter().map(|m| m.value).collect()
    }

    #[test]
    fn the_time_axis_gets_two_to_five_labels_at_1_2_5_steps() {
        assert_eq!(marks(0.0, 840.0), [0.0, 500.0]);
        assert_eq!(marks(0.0, 207.0), [0.0, 100.0, 200.0]);
        assert_eq!(marks(0.0, 80.5), [0.0, 50.0]);
        assert_eq!(marks(0.0, 1.15), [0.0, 0.5, 1.0]);
        assert_eq!(marks(-10.0, 4000.0), [0.0, 2000.0, 4000.0]);
        for hi in [1.0, 3.7, 12.0, 99.0, 150.0, 333.0, 999.0, 12345.0] {
            let n = marks(0.0, hi).len();
            assert!((2..=5).contains(&n), "0..{hi}: {n} marks");
        }
        assert!(marks(1.0, 1.0).is_empty());
        let label = |value, step_size| time_label(egui_plot::GridMark { value, step_size });
        assert_eq!([label(0.5, 0.5), label(1.0, 0.5), label(500.0, 500.0), label(0.05, 0.05)], ["0.5", "1.0", "500", "0.05"]);
    }
}
