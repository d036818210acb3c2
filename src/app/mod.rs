//! The workbench: an eframe app whose central view is drawn by the raymarch
//! paint callback ([`view`]), with every SPEC §3 parameter live in a side
//! panel ([`panels`]), GPU timing from timestamp queries, volume loading off
//! the UI thread ([`volumes`]) and shader hot reload; presets ([`presets`])
//! with undo ([`history`]), compare layouts ([`compare`]) and PNG export
//! ([`export`]); SPEC §8's crop box, clip planes and label volumes ([`cut`]),
//! the transfer function and gradient opacity ([`transfer`]), 4D playback
//! ([`time`]), the ray inspector ([`inspect`]), slice views ([`slices`]) and
//! the preset gallery ([`gallery`]).
//!
//! Each feature is a folder: its state in the folder's `mod.rs`, its panel
//! or window beside it.

pub mod background;
pub mod compare;
pub mod convergence;
pub mod cut;
pub mod device;
pub mod export;
pub mod gallery;
pub mod history;
pub mod hot_reload;
pub mod input;
pub mod inspect;
pub mod panels;
pub mod presets;
pub mod slices;
pub mod start;
pub mod time;
pub mod transfer;
pub mod view;
pub mod volumes;

// Former paths that integration tests outside the workbench's own still use
// (tests/survival.rs, tests/transfer_editor.rs).
pub use transfer::editor as transfer_editor;
pub use volumes::loader;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use egui::RichText;
use egui_wgpu::wgpu;

use crate::params::RenderParams;
use crate::render::context::backend_name;
use crate::render::raymarch::SHADER_PATH;
use crate::volume::prepared::PreparedVolume;
use device::{DeviceState, Resume};
use hot_reload::{ShaderState, ShaderWatcher};
use view::timing::TimingState;
use view::{ViewCallback, ViewResources};
use volumes::loader::Loaded;
pub use volumes::{CpuVolume, VolumeInfo, VolumeState};

/// The built-in volumes offered in the volume list.
pub const BUILTIN_VOLUMES: [&str; 3] = ["builtin:house64", "builtin:house128", "builtin:house256"];
/// A frame predicted to take longer than this (GPU ms) is rendered in bands
/// over several UI frames, so the window never blocks on it.
pub const FRAME_BUDGET_MS: f64 = 100.0;
/// The volume opened when none is given.
pub const DEFAULT_VOLUME: &str = "builtin:house128";

/// How the app starts.
#[derive(Clone, Debug)]
pub struct AppOptions {
    /// The volume to open: a file or `builtin:house<N>`.
    pub volume: String,
    /// Starting parameters.
    pub params: RenderParams,
    /// Load on the UI thread before the first frame (tests, snapshots).
    pub load_synchronously: bool,
    /// Watch `shaders/raymarch.wgsl` for edits.
    pub hot_reload: bool,
    /// Hide readouts that differ from run to run (times, adapter name), for snapshots.
    pub stable_readouts: bool,
    /// Keep the recent-volumes list in the user's config folder.
    pub persist_recent: bool,
    /// The user's preset folder (default `~/.config/volwb/presets`).
    pub user_preset_dir: Option<PathBuf>,
    /// The preset file `params` came from (`--preset`), for the dirty marker.
    pub preset_path: Option<PathBuf>,
    /// Start in compare mode with this layout (`--compare`).
    pub compare: Option<compare::Layout>,
    /// Starting overrides of compare views B, C, D (`--compare-preset`).
    pub view_overrides: Vec<compare::Overrides>,
    /// When frames are rendered in bands (tests turn it off or force it).
    pub tiling: view::Tiling,
    /// The session a recreated app goes on with (after a lost device).
    pub resume: Option<Resume>,
    /// A scalar volume opened without a preset starts from parameters that
    /// fit its data ([`crate::first_image`]): set when the command line
    /// gives no preset; tests keep the parameters they give.
    pub fit_new_volumes: bool,
}

impl Default for AppOptions {
    fn default() -> Self {
        Self {
            volume: DEFAULT_VOLUME.to_owned(),
            params: workbench_default_params(),
            load_synchronously: false,
            hot_reload: cfg!(debug_assertions),
            stable_readouts: false,
            persist_recent: true,
            user_preset_dir: presets::user_preset_dir(),
            preset_path: None,
            compare: None,
            view_overrides: Vec::new(),
            tiling: view::Tiling::Budget(FRAME_BUDGET_MS),
            resume: None,
            fit_new_volumes: false,
        }
    }
}

/// The SPEC defaults, with the shadow mip level the course uses for 128^3.
pub fn workbench_default_params() -> RenderParams {
    RenderParams { shadow_mip: 3, ..RenderParams::default() }
}

/// How the central view renders, and where it was drawn last frame.
pub struct ViewportState {
    /// When a frame is rendered in bands over several UI frames.
    pub tiling: view::Tiling,
    /// Share of the viewport's pixels rendered, 0.25..=1.
    pub render_scale: f32,
    /// While the camera or a control is being dragged, render at half the scale
    /// with half the steps, and refine once the interaction ends.
    pub interaction_preview: bool,
    /// Set for the frames of an interaction that changes what is drawn (a
    /// drag that changed a parameter, the camera dragged, a camera key held).
    pub interacting: bool,
    /// The parameters when the drag in progress began: a drag that has not
    /// changed them (the split divider, the difference gain, a slice
    /// window's controls) draws no preview.
    drag_start: Option<UndoState>,
    /// Start of the light animation (app clock seconds) while it runs.
    pub light_animation: Option<f64>,
    /// Where the view was drawn last frame (points) and its image size (pixels).
    pub rect: Option<egui::Rect>,
    pub size: [u32; 2],
}

impl ViewportState {
    pub fn new(tiling: view::Tiling) -> Self {
        Self {
            tiling,
            render_scale: 1.0,
            interaction_preview: true,
            interacting: false,
            drag_start: None,
            light_animation: None,
            rect: None,
            size: [0, 0],
        }
    }
}

/// Light animation of the course: `normalize(cos t, 1, sin t)`.
pub fn animated_light(t: f64) -> glam::Vec3 {
    glam::Vec3::new(t.cos() as f32, 1.0, t.sin() as f32).normalize()
}

/// What undo restores: the shared parameters and the compare views' settings.
#[derive(Clone, Debug, PartialEq)]
pub struct UndoState {
    pub params: RenderParams,
    pub compare: compare::CompareSettings,
}

pub struct WorkbenchApp {
    pub params: RenderParams,
    /// The volume: on the GPU, on the CPU, loading (the Volume section's).
    pub volumes: VolumeState,
    pub presets: presets::PresetState,
    pub history: history::History<UndoState>,
    pub compare: compare::CompareState,
    pub export: export::ExportState,
    /// GPU times, their history and the adapter (the Timing panel's).
    pub timing: TimingState,
    /// How the central view renders: bands, scale, interaction preview,
    /// where it was drawn (the view's and the Speed rows').
    pub viewport: ViewportState,
    pub inspector: inspect::InspectorState,
    pub slices: slices::SliceViewerState,
    pub convergence: convergence::ConvergenceState,
    /// The preset gallery's window and thumbnails.
    pub gallery: gallery::GalleryState,
    load_synchronously: bool,
    /// Says that a typed value was clamped to its range.
    pub clamp_notice: Option<String>,
    /// The transfer-function editor (scalar volumes).
    pub transfer_ui: transfer::TransferUi,
    /// SPEC §8: the label volume attached to the volume, and its loading.
    pub labels: cut::labels::LabelsState,
    /// SPEC §8: the crop box and clip planes beyond the parameters (the box
    /// while it is off, disabled planes).
    pub cut: cut::CutUi,
    /// The view's crop or plane handle being dragged.
    pub cut_drag: Option<cut::overlay::HandleDrag>,
    /// SPEC §8: playback of a 4D volume's frames.
    pub time: time::TimeState,
    /// The shader's hot reload (the Shader section's).
    pub shader: ShaderState,
    /// The device's health: a set-up error, its loss and the recreation.
    pub device: DeviceState,
    pub stable_readouts: bool,
    /// Raymarch passes recorded so far (shared with the view resources).
    pub frames_rendered_probe: Arc<std::sync::atomic::AtomicU64>,
    render_state: Option<egui_wgpu::RenderState>,
    /// The inspector's pin before the last click that pinned, so a
    /// double-click (whose first click pinned) can put it back.
    pin_before_click: Option<inspect::PinSnapshot>,
    frame_counter: u64,
    clock: Instant,
    /// The options this app was started with (the base of [`Self::resume_options`]).
    options: AppOptions,
}

impl WorkbenchApp {
    pub fn new(cc: &eframe::CreationContext<'_>, options: AppOptions) -> Self {
        let mut presets = presets::PresetState::new(options.user_preset_dir.clone());
        if let Some(path) = &options.preset_path {
            presets.loaded = Some(presets::LoadedPreset::new(path, options.params.clone()));
        }
        let mut compare = compare::CompareState::default();
        if let Some(layout) = options.compare {
            compare.enabled = true;
            compare.layout = layout;
        }
        for (view, overrides) in compare.settings.views.iter_mut().skip(1).zip(&options.view_overrides) {
            view.overrides = overrides.clone();
        }
        let mut app = Self {
            params: options.params.clone(),
            presets,
            history: history::History::new(UndoState { params: options.params.clone(), compare: compare.settings.clone() }),
            compare,
            export: export::ExportState::default(),
            timing: TimingState::default(),
            viewport: ViewportState::new(options.tiling),
            inspector: inspect::InspectorState::default(),
            slices: slices::SliceViewerState::default(),
            convergence: convergence::ConvergenceState::default(),
            gallery: gallery::GalleryState::default(),
            load_synchronously: options.load_synchronously,
            volumes: VolumeState::new(options.persist_recent),
            clamp_notice: None,
            transfer_ui: Default::default(),
            labels: Default::default(),
            cut: Default::default(),
            cut_drag: None,
            time: Default::default(),
            shader: ShaderState { watcher: ShaderWatcher::new(SHADER_PATH, options.hot_reload), error: None, reloads: 0 },
            device: DeviceState::new(cc.wgpu_render_state.as_ref().map(|rs| &rs.device)),
            stable_readouts: options.stable_readouts,
            frames_rendered_probe: Arc::default(),
            render_state: cc.wgpu_render_state.clone(),
            pin_before_click: None,
            frame_counter: 0,
            clock: Instant::now(),
            options: options.clone(),
        };
        if let Some(resume) = &options.resume {
            app.compare.settings = resume.compare.clone();
            app.compare.enabled = resume.compare_enabled;
            app.compare.layout = resume.layout;
            app.presets.loaded = resume.loaded_preset.clone();
            app.history = history::History::new(app.undo_state());
            app.device.notice = Some(resume.notice.clone());
        }
        match &cc.wgpu_render_state {
            Some(rs) => {
                let info = rs.adapter.get_info();
                app.timing.adapter_label = format!("{} ({})", info.name, backend_name(info.backend));
                app.device.watch(&rs.device);
                match ViewResources::new(&rs.device, rs.target_format) {
                    Ok(resources) => {
                        app.timing.has_timestamps = resources.has_timestamps();
                        app.frames_rendered_probe = resources.frames_rendered_counter();
                        rs.renderer.write().callback_resources.insert(resources);
                    }
                    Err(e) => app.device.gpu_error = Some(e.to_string()),
                }
                // A preset's label volume (SPEC §8) comes with its volume.
                let labels =
                    options.params.label_volume.as_ref().map(|l| crate::files::resolve_relative(l, options.preset_path.as_deref()));
                if options.load_synchronously {
                    let loaded = volumes::loader::with_labels(volumes::loader::load_now(&options.volume), labels.as_deref());
                    app.finish_load(loaded);
                } else {
                    app.volumes.loader.start_with_labels(options.volume.clone(), labels);
                }
            }
            None => app.device.gpu_error = Some("eframe started without a wgpu render state".to_owned()),
        }
        app
    }

    /// The queue of [`Self::wgpu_device`].
    pub fn wgpu_queue(&self) -> Option<&wgpu::Queue> {
        self.render_state.as_ref().map(|rs| &rs.queue)
    }

    /// The wgpu device the app draws with (tests force a loss with `destroy`).
    pub fn wgpu_device(&self) -> Option<&wgpu::Device> {
        self.render_state.as_ref().map(|rs| &rs.device)
    }

    /// Seconds since the app started.
    pub fn now(&self) -> f64 {
        self.clock.elapsed().as_secs_f64()
    }

    /// Starts loading a volume in the background; the current one stays until
    /// it arrives. A `.toml` file is loaded as a preset (with its volume).
    pub fn open_volume(&mut self, spec: impl Into<String>) {
        let spec = spec.into();
        if presets::is_preset_file(std::path::Path::new(&spec)) && std::path::Path::new(&spec).is_file() {
            self.volumes.load_error = None;
            self.volumes.fallback_error = None;
            self.load_preset(std::path::Path::new(&spec));
            return;
        }
        self.open_volume_with_labels(spec, None);
    }

    /// Starts loading a volume with the label volume `labels` (SPEC §8),
    /// both checked before either replaces what is shown.
    pub fn open_volume_with_labels(&mut self, spec: String, labels: Option<String>) {
        self.volumes.load_error = None;
        self.volumes.fallback_error = None;
        self.volumes.loader.start_with_labels(spec, labels);
    }

    /// Uploads a finished load; a failure keeps the previous volume.
    pub fn finish_load(&mut self, loaded: Loaded) {
        let Some(rs) = self.render_state.clone() else { return };
        let PreparedVolume { volume, mips, skip } = match loaded.result {
            Ok(v) => v,
            Err(message) => {
                self.finish_pending_preset(&loaded.spec, Some(&message));
                if self.volumes.info.is_none() && loaded.spec != DEFAULT_VOLUME {
                    // Nothing to keep showing: fall back to the default volume.
                    let error = format!("{message}\nShowing {DEFAULT_VOLUME} instead.");
                    self.volumes.load_error = Some(error.clone());
                    self.volumes.fallback_error = Some(error);
                    if self.load_synchronously {
                        self.finish_load(volumes::loader::load_now(DEFAULT_VOLUME));
                    } else {
                        self.volumes.loader.start(DEFAULT_VOLUME.to_owned());
                    }
                    return;
                }
                self.volumes.load_error = Some(message);
                return;
            }
        };
        let uploaded = {
            let mut renderer = rs.renderer.write();
            let Some(resources) = renderer.callback_resources.get_mut::<ViewResources>() else { return };
            resources.set_volume(&rs.device, &rs.queue, &volume, &mips, skip.clone())
        };
        match uploaded {
            Ok(()) => {
                self.volumes.spec = Some(loaded.spec.clone());
                self.volumes.info = Some(VolumeInfo {
                    source: volume.source.clone(),
                    dims: volume.dims,
                    bytes: volume.size_bytes(),
                    level_dims: (0..mips.level_count()).map(|k| mips.level(&volume, k).dims).collect(),
                    load_seconds: loaded.seconds,
                });
                // A volume opened without a preset starts where its data
                // reads well (issue 25); a preset's volume keeps the preset's.
                let by_preset = self.presets.pending.as_ref().is_some_and(|p| p.volume == loaded.spec);
                if self.options.fit_new_volumes && !by_preset && volume.is_scalar() {
                    // The history sees the change on its next frame: undo goes back.
                    self.params = crate::first_image::starting_params(&volume, &self.params);
                }
                let generation = self.volumes.cpu.as_ref().map_or(1, |v| v.generation + 1);
                // The labels of the volume before are not this one's.
                self.labels.spec = volume.labels.as_ref().map(|l| l.source.clone());
                self.cut.reveal |= self.labels.spec.is_some();
                self.volumes.cpu = Some(Arc::new(CpuVolume { volume, mips, skip, frame: 0, generation }));
                self.volumes.load_error = self.volumes.fallback_error.take();
                self.volumes.recent.add(&loaded.spec);
                self.finish_pending_preset(&loaded.spec, None);
                // What `label_volume` says of the volume just shown (the
                // preset's or the start-up parameters' own path, or none).
                if self.labels.spec.is_none() {
                    self.params.label_volume = None;
                }
                self.labels.param = self.params.label_volume.clone();
            }
            Err(e) => {
                self.finish_pending_preset(&loaded.spec, Some(&e.to_string()));
                self.volumes.load_error = Some(e.to_string());
            }
        }
    }

    /// The inspector's pinned ray of the single view inside the box (entry,
    /// exit), for the slice views.
    fn inspector_ray(&self) -> Option<(glam::DVec3, glam::DVec3)> {
        let trace = &self.inspector.trace_of(0).filter(|_| self.inspector.open && self.inspector.pin.is_some())?.trace;
        let hit = trace.hit?;
        Some((trace.at(hit.tmin), trace.at(hit.tmax)))
    }

    /// The state undo covers.
    pub fn undo_state(&self) -> UndoState {
        UndoState { params: self.params.clone(), compare: self.compare.settings.clone() }
    }

    fn restore(&mut self, state: UndoState) {
        self.params = state.params;
        self.compare.settings = state.compare;
        self.viewport.light_animation = None;
        // It spoke of a value typed before; the restored one is in range.
        self.clamp_notice = None;
    }

    /// Whether the drag in progress has changed the parameters.
    fn drag_changed_something(&self) -> bool {
        self.viewport.drag_start.as_ref().is_some_and(|start| start.params != self.params || start.compare != self.compare.settings)
    }

    /// Ctrl+Z: back to before the last parameter change.
    pub fn undo(&mut self) {
        let current = self.undo_state();
        if let Some(state) = self.history.undo(&current) {
            self.restore(state);
        }
    }

    /// Ctrl+Shift+Z: the change the last undo took back.
    pub fn redo(&mut self) {
        let current = self.undo_state();
        if let Some(state) = self.history.redo(&current) {
            self.restore(state);
        }
    }

    /// Share of the view's pixels rendered this frame: the render scale, halved
    /// during an interaction preview.
    pub fn effective_render_scale(&self) -> f32 {
        if self.viewport.interacting { (self.viewport.render_scale * 0.5).max(0.125) } else { self.viewport.render_scale }
    }

    /// What a view renders this frame: `params`, or during an interaction a
    /// cheaper preview of them (half the steps and shadow steps).
    pub fn preview(&self, mut params: RenderParams) -> RenderParams {
        if self.viewport.interacting {
            params.steps = (params.steps / 2).max(8).min(params.steps);
            params.shadow_steps = (params.shadow_steps / 2).max(4).min(params.shadow_steps);
        }
        params
    }

    /// The paint callback of view `view` showing `params` (its preview during
    /// an interaction); asks for the frames it still needs
    /// ([`ViewResources::next_frame_wanted`]).
    pub(crate) fn view_callback(&self, ctx: &egui::Context, view: usize, params: RenderParams, size: [u32; 2]) -> ViewCallback {
        let params = self.preview(params);
        self.repaint_until_shown(ctx, &[(view, &params)], size);
        ViewCallback { view, params, size, frame: self.frame_counter, preview: self.viewport.interacting, tiling: self.viewport.tiling }
    }

    /// Asks for the frames that `(view, params)` at `size` still need: the
    /// rest of their bands, and their GPU times.
    pub(crate) fn repaint_until_shown(&self, ctx: &egui::Context, views: &[(usize, &RenderParams)], size: [u32; 2]) {
        let Some(rs) = &self.render_state else { return };
        let renderer = rs.renderer.read();
        let Some(resources) = renderer.callback_resources.get::<ViewResources>() else { return };
        let soonest = views
            .iter()
            .filter_map(|&(view, params)| resources.next_frame_wanted(view, params, size, self.viewport.tiling, self.viewport.interacting))
            .min();
        if let Some(delay) = soonest {
            ctx.request_repaint_after(delay);
        }
    }

    /// Offscreen image size for a view drawn in `rect` this frame.
    pub(crate) fn image_size(&self, rect: egui::Rect, ppp: f32) -> [u32; 2] {
        scaled_size(rect, ppp, self.effective_render_scale())
    }

    /// The image size of a view in `rect` once refined (no interaction preview).
    pub(crate) fn full_image_size(&self, rect: egui::Rect, ppp: f32) -> [u32; 2] {
        scaled_size(rect, ppp, self.viewport.render_scale)
    }

    /// Number of mip levels of the current volume (1 before one is loaded).
    /// What the parameter sections of the side panel may touch ([`panels::ParamEdit`]).
    pub fn param_edit(&mut self) -> panels::ParamEdit<'_> {
        panels::ParamEdit { params: &mut self.params, clamp_notice: &mut self.clamp_notice, volumes: &self.volumes }
    }

    pub fn level_count(&self) -> u32 {
        self.volumes.level_count()
    }

    /// Rebuilds the raymarch pipeline from `source` (joined WGSL: the hot
    /// reload's, or [`crate::render::raymarch::SHADER_SOURCE`]); on error the
    /// last good pipeline keeps drawing and the error is shown.
    pub fn reload_shader_source(&mut self, source: impl AsRef<str>) -> Result<(), String> {
        let source = source.as_ref();
        let Some(rs) = self.render_state.clone() else { return Err("no wgpu device".to_owned()) };
        let path = self.shader.watcher.path.display().to_string();
        let result = {
            let mut renderer = rs.renderer.write();
            match renderer.callback_resources.get_mut::<ViewResources>() {
                Some(resources) => resources.reload_shader(&rs.device, source, &path).map_err(|e| e.to_string()),
                None => Err("the view resources are missing".to_owned()),
            }
        };
        match &result {
            Ok(()) => {
                self.shader.error = None;
                self.shader.reloads += 1;
            }
            Err(e) => self.shader.error = Some(e.clone()),
        }
        result
    }

    fn poll_background_work(&mut self, ctx: &egui::Context) {
        if let Some(loaded) = self.volumes.loader.poll() {
            self.finish_load(loaded);
        }
        self.poll_labels(ctx);
        self.check_preset_on_disk(ctx);
        let now = self.now();
        self.sample_gpu_memory(ctx, now);
        if self.volumes.loader.in_progress().is_some() || self.export.poll() {
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }
        match self.shader.watcher.poll() {
            Some(Ok(source)) => {
                let _ = self.reload_shader_source(&source);
            }
            Some(Err(e)) => self.shader.error = Some(e),
            None => {}
        }
        if self.shader.watcher.enabled {
            ctx.request_repaint_after(std::time::Duration::from_millis(500));
        }
        let Some(rs) = &self.render_state else { return };
        let mut renderer = rs.renderer.write();
        if let Some(resources) = renderer.callback_resources.get_mut::<ViewResources>() {
            for t in resources.take_gpu_times() {
                match (t.preview, self.timing.gpu.get_mut(t.view)) {
                    (false, Some(history)) => history.push(now, t.ms),
                    (true, _) if t.view == 0 => self.timing.preview.push(now, t.ms),
                    _ => {}
                }
                let slot = if t.preview { &mut self.timing.last_preview_gpu } else { &mut self.timing.last_gpu };
                if let Some(last) = slot.get_mut(t.view) {
                    *last = Some(t);
                }
            }
            // The frames that draw the rest of a progressive frame are asked
            // for where its views are laid out (`repaint_until_shown`).
            for (i, p) in self.timing.view_progress.iter_mut().enumerate() {
                *p = resources.progress(i);
            }
            if resources.timing_pending() {
                ctx.request_repaint_after(std::time::Duration::from_millis(30));
            }
        }
        if let Some(diff) = renderer.callback_resources.get_mut::<compare::difference::DifferenceResources>() {
            diff.poll(&rs.device);
            self.compare.psnr = diff.psnr();
            if let Some(p) = self.compare.psnr.filter(|p| p.current && self.compare.diff_gain_auto) {
                self.compare.diff_gain = p.fitted_gain;
            }
            if self.compare.enabled && self.compare.layout == compare::Layout::Difference && diff.pending() {
                ctx.request_repaint_after(std::time::Duration::from_millis(30));
            }
        }
    }

    /// Files dropped on the window: the first `.toml` is loaded as a preset,
    /// the first other file is opened as a volume.
    fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        let paths: Vec<PathBuf> = dropped.iter().map(|f| f.path().to_path_buf()).filter(|p| !p.as_os_str().is_empty()).collect();
        if let Some(path) = paths.iter().find(|p| !presets::is_preset_file(p)) {
            self.open_volume(path.display().to_string());
        }
        if let Some(path) = paths.iter().find(|p| presets::is_preset_file(p)) {
            self.load_preset(path);
        }
    }

    /// The central view: interaction, then the paint callback.
    fn viewport(&mut self, ui: &mut egui::Ui) {
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
        // The crop and plane handles sit over the view: a drag on one is theirs, not the camera's.
        let handle_busy = self.cut_handles_input(ui, rect);
        // Ctrl + right drag on a scalar volume: window/level of the TF range
        // (as Slicer's window/level drag), instead of panning.
        let data_range = self.volumes.cpu.as_ref().and_then(|v| v.volume.data_range());
        let window_level = ui.input(|i| i.modifiers.command) && response.dragged_by(egui::PointerButton::Secondary);
        if let (true, Some(range)) = (window_level, data_range) {
            transfer::editor::window_level_drag(&mut self.params.transfer, range, response.drag_delta(), rect.size());
        } else if !self.compare.enabled && !handle_busy {
            input::camera_from_pointer(&mut self.params.camera, &response, ui);
        }
        // After the side panels and the camera above: what this frame's drag
        // has changed so far decides the preview (the compare views' camera
        // drags below count from the next frame).
        self.viewport.interacting |= self.viewport.interaction_preview && self.drag_changed_something();
        if let Some(message) = &self.device.gpu_error {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                message,
                egui::FontId::proportional(14.0),
                ui.visuals().error_fg_color,
            );
            return;
        }
        if self.volumes.info.is_none() {
            if self.volumes.loader.in_progress().is_some() {
                ui.scope_builder(egui::UiBuilder::new().max_rect(rect.shrink(24.0)), |ui| {
                    panels::load_progress(&mut self.volumes, self.stable_readouts, ui)
                });
                return;
            }
            let text = self.volumes.load_error.as_ref().map_or_else(|| "No volume".to_owned(), |e| format!("Could not open: {e}"));
            ui.put(rect.shrink(24.0), egui::Label::new(egui::RichText::new(text).size(16.0)).wrap());
            return;
        }
        let ppp = ui.ctx().pixels_per_point();
        let size = self.image_size(rect, ppp);
        self.viewport.rect = Some(rect);
        if self.compare.enabled {
            self.compare_viewport(ui, rect);
            self.error_plate(ui, rect);
            return;
        }
        self.viewport.size = size;
        self.inspect_input(0, &response, rect, ui);
        let inspected = vec![(0, self.params.clone(), self.full_image_size(rect, ppp))];
        self.update_inspector(ui.ctx(), &inspected);
        let callback = self.view_callback(ui.ctx(), 0, self.params.clone(), size);
        ui.painter().add(egui_wgpu::Callback::new_paint_callback(rect, callback));
        self.draw_cut_overlay(ui, rect);
        self.draw_crosshair(ui, rect);
        self.inspector.draw_overlay(&ui.painter().with_clip_rect(rect), 0, rect);
        self.band_progress_plate(ui, rect);
        self.error_plate(ui, rect);
    }

    /// While the view's frame comes in bands, their progress at the bottom of
    /// the view: over the image, so the panels keep their size (a view that
    /// changed size would start its frame again).
    fn band_progress_plate(&self, ui: &mut egui::Ui, rect: egui::Rect) {
        let Some((done, bands)) = self.timing.view_progress[0] else { return };
        let area = egui::Rect::from_min_max(egui::pos2(rect.min.x + 8.0, rect.max.y - 40.0), rect.max - egui::vec2(8.0, 8.0));
        let mut child = ui.new_child(egui::UiBuilder::new().max_rect(area).layout(egui::Layout::bottom_up(egui::Align::Min)));
        egui::Frame::popup(ui.style()).show(&mut child, |ui| {
            ui.horizontal(|ui| {
                ui.add(egui::ProgressBar::new(done as f32 / bands as f32).desired_width(120.0).text(format!("{done}/{bands}")));
                ui.label("rendering in bands (the next change restarts it)");
            });
        });
    }

    /// A failed load's error over the top of the view, wrapped to its width,
    /// or the notice that the device was recreated (until dismissed).
    fn error_plate(&mut self, ui: &mut egui::Ui, rect: egui::Rect) {
        if let Some(notice) = self.device.notice.clone() {
            let area = egui::Rect::from_min_max(rect.min + egui::vec2(8.0, 8.0), egui::pos2(rect.max.x - 8.0, rect.max.y - 8.0));
            let mut child = ui.new_child(egui::UiBuilder::new().max_rect(area).layout(egui::Layout::top_down(egui::Align::Min)));
            egui::Frame::popup(ui.style()).show(&mut child, |ui| {
                ui.horizontal_wrapped(|ui| {
                    ui.label(RichText::new(notice).color(ui.visuals().warn_fg_color));
                    if ui.button("OK").clicked() {
                        self.device.notice = None;
                    }
                });
            });
            return;
        }
        let Some(error) = &self.volumes.load_error else { return };
        let area = egui::Rect::from_min_max(rect.min + egui::vec2(8.0, 8.0), egui::pos2(rect.max.x - 8.0, rect.max.y - 8.0));
        let mut child = ui.new_child(egui::UiBuilder::new().max_rect(area).layout(egui::Layout::top_down(egui::Align::Min)));
        egui::Frame::popup(ui.style()).show(&mut child, |ui| {
            ui.add(egui::Label::new(egui::RichText::new(format!("Could not open: {error}")).color(ui.visuals().error_fg_color)).wrap());
        });
    }

    /// While the inspector is open, a click in view `view` (drawn in `rect`)
    /// pins the ray under the pointer, and with Shift held the pin follows the
    /// pointer; Ctrl+click (Cmd on macOS) pins and opens the inspector. A
    /// double-click only resets the camera: it takes back its first click's pin.
    pub(crate) fn inspect_input(&mut self, view: usize, response: &egui::Response, rect: egui::Rect, ui: &egui::Ui) {
        if response.double_clicked() {
            if let Some(saved) = self.pin_before_click.take() {
                self.inspector.restore_pin(saved);
            }
            return;
        }
        let open = self.inspector.open;
        let pos = if response.clicked() {
            let pins = open || ui.input(|i| i.modifiers.command_only());
            self.pin_before_click = pins.then(|| self.inspector.pin_snapshot());
            response.interact_pointer_pos().filter(|_| pins)
        } else if open && ui.input(|i| i.modifiers.shift_only()) && !response.dragged() {
            response.hover_pos()
        } else {
            None
        };
        if let Some(pos) = pos {
            let uv = (pos - rect.min) / rect.size();
            self.inspector.pin_at(view, glam::DVec2::new(uv.x as f64, uv.y as f64));
        }
    }

    /// Retraces the pinned ray of each inspected view (index, full-quality
    /// parameters, image size) and asks for a frame to show new numbers.
    pub(crate) fn update_inspector(&mut self, ctx: &egui::Context, views: &[(usize, RenderParams, [u32; 2])]) {
        if self.inspector.update(self.volumes.cpu.as_deref(), views) {
            ctx.request_repaint();
        }
    }
}

impl eframe::App for WorkbenchApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.frame_counter += 1;
        if let Some(cpu) = frame.info().cpu_usage {
            self.timing.cpu.push(self.now(), cpu as f64 * 1e3);
        }
        if self.notice_device_loss(&ctx) {
            // Nothing is painted on a lost device (egui-wgpu would panic):
            // empty frames while the window closes and `run` opens a new one.
            return;
        }
        self.poll_background_work(&ctx);
        self.handle_dropped_files(&ctx);
        self.follow_time(&ctx);
        let key_moving = input::keyboard(self, &ctx);
        if ctx.dragged_id().is_none() {
            self.viewport.drag_start = None;
        } else if self.viewport.drag_start.is_none() {
            self.viewport.drag_start = Some(self.undo_state());
        }
        // A drag joins in the view, once this frame's panels have changed what they change.
        self.viewport.interacting = self.viewport.interaction_preview && key_moving;
        if let Some(start) = self.viewport.light_animation {
            self.params.light_dir = animated_light(self.now() - start);
            ctx.request_repaint();
        }

        egui::Panel::top("toolbar").show(ui, |ui| compare::panel::toolbar(self, ui));
        egui::Panel::left("controls").resizable(true).default_size(330.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| panels::controls(self, ui));
        });
        egui::Panel::bottom("timing").resizable(false).show(ui, |ui| panels::timing(self, ui));
        if self.time_frames().is_some() {
            egui::Panel::bottom("time").resizable(false).show(ui, |ui| time::bar(self, ui));
        }
        if self.inspector.open {
            egui::Panel::right("inspector").resizable(true).default_size(440.0).show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| inspect::panel::panel(&mut self.inspector, self.volumes.level_count(), ui));
            });
        }
        // Closing the inspector (button, toolbar or I) takes its pin and overlay away.
        if !self.inspector.open && self.inspector.pin.is_some() {
            self.inspector.unpin();
        }
        if self.slices.open {
            let sources = slices::SliceSources {
                volume: self.volumes.cpu.as_deref(),
                params: &self.params,
                compare: &self.compare,
                crop_enabled: self.cut.crop_enabled,
                inspector_ray: self.inspector_ray().filter(|_| !self.compare.enabled),
            };
            egui::Panel::right("slices").resizable(true).default_size(300.0).show(ui, |ui| slices::panel(&mut self.slices, &sources, ui));
        }
        egui::CentralPanel::default_margins().show(ui, |ui| self.viewport(ui));
        if self.convergence.open || self.convergence.running.is_some() {
            convergence::window(self, &ctx);
        }
        if self.gallery.open {
            gallery::window(self, &ctx);
        }

        // A run of changes while something is held is one undo step.
        let interacting =
            self.viewport.light_animation.is_some() || self.time.playing || ctx.input(|i| i.pointer.any_down() || !i.keys_down.is_empty());
        let state = self.undo_state();
        self.history.observe(&state, interacting);
        self.share_session();
    }
}

fn scaled_size(rect: egui::Rect, ppp: f32, scale: f32) -> [u32; 2] {
    [((rect.width() * ppp * scale).round() as u32).max(1), ((rect.height() * ppp * scale).round() as u32).max(1)]
}
