//! The workbench: an eframe app whose central view is drawn by the raymarch
//! paint callback ([`view`]), with every SPEC §3 parameter live in a side
//! panel ([`panels`]), GPU timing from timestamp queries, volume loading off
//! the UI thread and shader hot reload; presets ([`presets`]) with undo
//! ([`history`]), compare layouts ([`compare`]) and PNG export ([`export`]).

pub mod compare;
pub mod compare_panel;
pub mod compare_view;
pub mod convergence;
pub mod difference;
pub mod export;
pub mod history;
pub mod hot_reload;
pub mod input;
pub mod inspector;
pub mod inspector_panel;
pub mod loader;
pub mod panels;
pub mod param_controls;
pub mod path_field;
pub mod preset_panel;
pub mod presets;
pub mod recent;
pub mod slice_viewer;
pub mod start;
pub mod timing;
pub mod transfer_editor;
pub mod transfer_panel;
pub mod view;
pub mod widgets;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use egui_wgpu::wgpu;

use crate::params::RenderParams;
use crate::render::context::{backend_name, device_descriptor};
use crate::render::raymarch::SHADER_PATH;
use crate::volume::prepared::PreparedVolume;
use hot_reload::ShaderWatcher;
use loader::{Loaded, VolumeLoader};
use timing::TimingHistory;
use view::{ViewCallback, ViewResources};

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
        }
    }
}

/// The SPEC defaults, with the shadow mip level the course uses for 128^3.
pub fn workbench_default_params() -> RenderParams {
    RenderParams { shadow_mip: 3, ..RenderParams::default() }
}

/// What is known about the volume on the GPU, for the volume panel.
#[derive(Clone, Debug)]
pub struct VolumeInfo {
    pub source: String,
    pub dims: [u32; 3],
    pub bytes: usize,
    pub level_dims: Vec<[u32; 3]>,
    pub load_seconds: f64,
}

/// The volume on the GPU, kept on the CPU too for the ray inspector and the
/// slice viewer; `generation` changes with every successful load.
pub struct CpuVolume {
    pub volume: crate::volume::Volume,
    pub mips: crate::volume::mips::MipChain,
    pub generation: u64,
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
    /// The spec of the volume on the GPU (as it was opened).
    pub volume_spec: Option<String>,
    pub presets: presets::PresetState,
    pub history: history::History<UndoState>,
    pub compare: compare::CompareState,
    pub export: export::ExportState,
    /// The latest full-quality frame's GPU time of each view (view 0 is also
    /// the single view): what the current settings cost.
    pub last_gpu: [Option<view::GpuTime>; compare::MAX_VIEWS],
    /// The latest drag-preview frame's GPU time of each view.
    pub last_preview_gpu: [Option<view::GpuTime>; compare::MAX_VIEWS],
    /// `(bands done, bands)` of each view's progressive frame in progress.
    pub view_progress: [Option<(u32, u32)>; compare::MAX_VIEWS],
    /// When a frame is rendered in bands over several UI frames.
    pub tiling: view::Tiling,
    pub volume: Option<VolumeInfo>,
    /// The same volume on the CPU (shared with background work).
    pub cpu_volume: Option<Arc<CpuVolume>>,
    pub inspector: inspector::InspectorState,
    pub slices: slice_viewer::SliceViewerState,
    pub convergence: convergence::ConvergenceState,
    pub load_error: Option<String>,
    /// The error of a start-up load that fell back to [`DEFAULT_VOLUME`]; it
    /// stays shown once the fallback arrives.
    fallback_error: Option<String>,
    load_synchronously: bool,
    pub loader: VolumeLoader,
    pub recent: recent::RecentVolumes,
    /// The typed path of the Volume section.
    pub path_field: path_field::PathField,
    /// Says that a typed value was clamped to its range.
    pub clamp_notice: Option<String>,
    /// The transfer-function editor (scalar volumes).
    pub transfer_ui: transfer_panel::TransferUi,
    /// Share of the viewport's pixels rendered, 0.25..=1.
    pub render_scale: f32,
    /// While the camera or a control is being dragged, render at half the scale
    /// with half the steps, and refine once the interaction ends.
    pub interaction_preview: bool,
    /// Set for the frames of an interaction (drag or held camera key).
    pub interacting: bool,
    /// Start of the light animation (app clock seconds) while it runs.
    pub light_animation: Option<f64>,
    /// Full-quality GPU times of view 0 (the plot).
    pub gpu_history: TimingHistory,
    /// Drag-preview GPU times of view 0 (the plot, apart).
    pub preview_history: TimingHistory,
    pub cpu_history: TimingHistory,
    pub shader: ShaderWatcher,
    pub shader_error: Option<String>,
    pub shader_reloads: u32,
    pub adapter_label: String,
    pub has_timestamps: bool,
    /// Set when GPU set-up failed: the app explains instead of drawing.
    pub gpu_error: Option<String>,
    pub device_lost: Arc<std::sync::Mutex<Option<String>>>,
    pub stable_readouts: bool,
    /// Raymarch passes recorded so far (shared with the view resources).
    pub frames_rendered_probe: Arc<std::sync::atomic::AtomicU64>,
    render_state: Option<egui_wgpu::RenderState>,
    /// Where the view was drawn last frame (points) and its image size (pixels).
    pub view_rect: Option<egui::Rect>,
    pub view_size: [u32; 2],
    /// The inspector's pin before the last click that pinned, so a
    /// double-click (whose first click pinned) can put it back.
    pin_before_click: Option<inspector::PinSnapshot>,
    frame_counter: u64,
    clock: Instant,
}

impl WorkbenchApp {
    pub fn new(cc: &eframe::CreationContext<'_>, options: AppOptions) -> Self {
        let mut presets = presets::PresetState::new(options.user_preset_dir.clone());
        if let Some(path) = &options.preset_path {
            let volume = options.params.volume.as_ref().map(|v| crate::files::resolve_relative(v, Some(path)));
            presets.loaded = Some(presets::LoadedPreset { path: path.clone(), params: options.params.clone(), volume });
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
            volume_spec: None,
            presets,
            history: history::History::new(UndoState { params: options.params.clone(), compare: compare.settings.clone() }),
            compare,
            export: export::ExportState::default(),
            last_gpu: Default::default(),
            last_preview_gpu: Default::default(),
            view_progress: Default::default(),
            tiling: options.tiling,
            volume: None,
            cpu_volume: None,
            inspector: inspector::InspectorState::default(),
            slices: slice_viewer::SliceViewerState::default(),
            convergence: convergence::ConvergenceState::default(),
            load_error: None,
            fallback_error: None,
            load_synchronously: options.load_synchronously,
            loader: VolumeLoader::default(),
            path_field: path_field::PathField::default(),
            recent: if options.persist_recent { recent::RecentVolumes::for_user() } else { recent::RecentVolumes::in_memory() },
            clamp_notice: None,
            transfer_ui: Default::default(),
            render_scale: 1.0,
            interaction_preview: true,
            interacting: false,
            light_animation: None,
            gpu_history: TimingHistory::default(),
            preview_history: TimingHistory::default(),
            cpu_history: TimingHistory::default(),
            shader: ShaderWatcher::new(SHADER_PATH, options.hot_reload),
            shader_error: None,
            shader_reloads: 0,
            adapter_label: "no wgpu device".to_owned(),
            has_timestamps: false,
            gpu_error: None,
            device_lost: Arc::default(),
            stable_readouts: options.stable_readouts,
            frames_rendered_probe: Arc::default(),
            render_state: cc.wgpu_render_state.clone(),
            view_rect: None,
            view_size: [0, 0],
            pin_before_click: None,
            frame_counter: 0,
            clock: Instant::now(),
        };
        match &cc.wgpu_render_state {
            Some(rs) => {
                let info = rs.adapter.get_info();
                app.adapter_label = format!("{} ({})", info.name, backend_name(info.backend));
                let lost = app.device_lost.clone();
                rs.device.set_device_lost_callback(move |reason, message| {
                    *lost.lock().unwrap() = Some(format!("{reason:?}: {message}"));
                });
                match ViewResources::new(&rs.device, rs.target_format) {
                    Ok(resources) => {
                        app.has_timestamps = resources.has_timestamps();
                        app.frames_rendered_probe = resources.frames_rendered_counter();
                        rs.renderer.write().callback_resources.insert(resources);
                    }
                    Err(e) => app.gpu_error = Some(e.to_string()),
                }
                if options.load_synchronously {
                    let loaded = loader::load_now(&options.volume);
                    app.finish_load(loaded);
                } else {
                    app.loader.start(options.volume.clone());
                }
            }
            None => app.gpu_error = Some("eframe started without a wgpu render state".to_owned()),
        }
        app
    }

    /// Seconds since the app started.
    pub fn now(&self) -> f64 {
        self.clock.elapsed().as_secs_f64()
    }

    /// Starts loading a volume in the background; the current one stays until
    /// it arrives. A `.toml` file is loaded as a preset (with its volume).
    pub fn open_volume(&mut self, spec: impl Into<String>) {
        let spec = spec.into();
        self.load_error = None;
        self.fallback_error = None;
        if presets::is_preset_file(std::path::Path::new(&spec)) && std::path::Path::new(&spec).is_file() {
            self.load_preset(std::path::Path::new(&spec));
            return;
        }
        self.loader.start(spec);
    }

    /// Uploads a finished load; a failure keeps the previous volume.
    pub fn finish_load(&mut self, loaded: Loaded) {
        let Some(rs) = self.render_state.clone() else { return };
        let PreparedVolume { volume, mips, skip } = match loaded.result {
            Ok(v) => v,
            Err(message) => {
                self.finish_pending_preset(&loaded.spec, Some(&message));
                if self.volume.is_none() && loaded.spec != DEFAULT_VOLUME {
                    // Nothing to keep showing: fall back to the default volume.
                    let error = format!("{message}\nShowing {DEFAULT_VOLUME} instead.");
                    self.load_error = Some(error.clone());
                    self.fallback_error = Some(error);
                    if self.load_synchronously {
                        self.finish_load(loader::load_now(DEFAULT_VOLUME));
                    } else {
                        self.loader.start(DEFAULT_VOLUME.to_owned());
                    }
                    return;
                }
                self.load_error = Some(message);
                return;
            }
        };
        let uploaded = {
            let mut renderer = rs.renderer.write();
            let Some(resources) = renderer.callback_resources.get_mut::<ViewResources>() else { return };
            resources.set_volume(&rs.device, &rs.queue, &volume, &mips, skip)
        };
        match uploaded {
            Ok(()) => {
                self.volume_spec = Some(loaded.spec.clone());
                self.volume = Some(VolumeInfo {
                    source: volume.source.clone(),
                    dims: volume.dims,
                    bytes: volume.size_bytes(),
                    level_dims: (0..mips.level_count()).map(|k| mips.level(&volume, k).dims).collect(),
                    load_seconds: loaded.seconds,
                });
                let generation = self.cpu_volume.as_ref().map_or(1, |v| v.generation + 1);
                self.cpu_volume = Some(Arc::new(CpuVolume { volume, mips, generation }));
                self.load_error = self.fallback_error.take();
                self.recent.add(&loaded.spec);
                self.finish_pending_preset(&loaded.spec, None);
            }
            Err(e) => {
                self.finish_pending_preset(&loaded.spec, Some(&e.to_string()));
                self.load_error = Some(e.to_string());
            }
        }
    }

    /// The state undo covers.
    pub fn undo_state(&self) -> UndoState {
        UndoState { params: self.params.clone(), compare: self.compare.settings.clone() }
    }

    fn restore(&mut self, state: UndoState) {
        self.params = state.params;
        self.compare.settings = state.compare;
        self.light_animation = None;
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
        if self.interacting { (self.render_scale * 0.5).max(0.125) } else { self.render_scale }
    }

    /// What a view renders this frame: `params`, or during an interaction a
    /// cheaper preview of them (half the steps and shadow steps).
    pub fn preview(&self, mut params: RenderParams) -> RenderParams {
        if self.interacting {
            params.steps = (params.steps / 2).max(8).min(params.steps);
            params.shadow_steps = (params.shadow_steps / 2).max(4).min(params.shadow_steps);
        }
        params
    }

    /// The paint callback of view `view` showing `params` (its preview during an interaction).
    pub(crate) fn view_callback(&self, view: usize, params: RenderParams, size: [u32; 2]) -> ViewCallback {
        ViewCallback { view, params: self.preview(params), size, frame: self.frame_counter, preview: self.interacting, tiling: self.tiling }
    }

    /// Offscreen image size for a view drawn in `rect` this frame.
    pub(crate) fn image_size(&self, rect: egui::Rect, ppp: f32) -> [u32; 2] {
        scaled_size(rect, ppp, self.effective_render_scale())
    }

    /// The image size of a view in `rect` once refined (no interaction preview).
    pub(crate) fn full_image_size(&self, rect: egui::Rect, ppp: f32) -> [u32; 2] {
        scaled_size(rect, ppp, self.render_scale)
    }

    /// Number of mip levels of the current volume (1 before one is loaded).
    pub fn level_count(&self) -> u32 {
        self.volume.as_ref().map_or(1, |v| v.level_dims.len() as u32)
    }

    /// Rebuilds the raymarch pipeline from `source` (joined WGSL: the hot
    /// reload's, or [`crate::render::raymarch::SHADER_SOURCE`]); on error the
    /// last good pipeline keeps drawing and the error is shown.
    pub fn reload_shader_source(&mut self, source: impl AsRef<str>) -> Result<(), String> {
        let source = source.as_ref();
        let Some(rs) = self.render_state.clone() else { return Err("no wgpu device".to_owned()) };
        let path = self.shader.path.display().to_string();
        let result = {
            let mut renderer = rs.renderer.write();
            match renderer.callback_resources.get_mut::<ViewResources>() {
                Some(resources) => resources.reload_shader(&rs.device, source, &path).map_err(|e| e.to_string()),
                None => Err("the view resources are missing".to_owned()),
            }
        };
        match &result {
            Ok(()) => {
                self.shader_error = None;
                self.shader_reloads += 1;
            }
            Err(e) => self.shader_error = Some(e.clone()),
        }
        result
    }

    fn poll_background_work(&mut self, ctx: &egui::Context) {
        if let Some(loaded) = self.loader.poll() {
            self.finish_load(loaded);
        }
        if self.loader.in_progress().is_some() {
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }
        match self.shader.poll() {
            Some(Ok(source)) => {
                let _ = self.reload_shader_source(&source);
            }
            Some(Err(e)) => self.shader_error = Some(e),
            None => {}
        }
        if self.shader.enabled {
            ctx.request_repaint_after(std::time::Duration::from_millis(500));
        }
        let Some(rs) = &self.render_state else { return };
        let now = self.now();
        let mut renderer = rs.renderer.write();
        if let Some(resources) = renderer.callback_resources.get_mut::<ViewResources>() {
            for t in resources.take_gpu_times() {
                if t.view == 0 {
                    let history = if t.preview { &mut self.preview_history } else { &mut self.gpu_history };
                    history.push(now, t.ms);
                }
                let slot = if t.preview { &mut self.last_preview_gpu } else { &mut self.last_gpu };
                if let Some(last) = slot.get_mut(t.view) {
                    *last = Some(t);
                }
            }
            let mut in_progress = false;
            for (i, p) in self.view_progress.iter_mut().enumerate() {
                *p = resources.progress(i);
                in_progress |= p.is_some();
            }
            // A progressive frame goes on in the next UI frames.
            if in_progress {
                ctx.request_repaint();
            }
            if resources.timing_pending() {
                ctx.request_repaint_after(std::time::Duration::from_millis(30));
            }
        }
        if let Some(diff) = renderer.callback_resources.get_mut::<difference::DifferenceResources>() {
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
        // Ctrl + right drag on a scalar volume: window/level of the TF range
        // (as Slicer's window/level drag), instead of panning.
        let data_range = self.cpu_volume.as_ref().and_then(|v| v.volume.data_range());
        let window_level = ui.input(|i| i.modifiers.command) && response.dragged_by(egui::PointerButton::Secondary);
        if let (true, Some(range)) = (window_level, data_range) {
            transfer_editor::window_level_drag(&mut self.params.transfer, range, response.drag_delta(), rect.size());
        } else if !self.compare.enabled {
            input::camera_from_pointer(&mut self.params.camera, &response, ui);
        }
        if let Some(message) = &self.gpu_error {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                message,
                egui::FontId::proportional(14.0),
                ui.visuals().error_fg_color,
            );
            return;
        }
        if self.volume.is_none() {
            let text = match self.loader.in_progress() {
                Some((spec, secs)) => format!("Loading {spec} ... {secs:.1} s"),
                None => self.load_error.as_ref().map_or_else(|| "No volume".to_owned(), |e| format!("Could not open: {e}")),
            };
            ui.put(rect.shrink(24.0), egui::Label::new(egui::RichText::new(text).size(16.0)).wrap());
            return;
        }
        let ppp = ui.ctx().pixels_per_point();
        let size = self.image_size(rect, ppp);
        self.view_rect = Some(rect);
        if self.compare.enabled {
            self.compare_viewport(ui, rect);
            self.error_plate(ui, rect);
            return;
        }
        self.view_size = size;
        self.inspect_input(0, &response, rect, ui);
        let inspected = vec![(0, self.params.clone(), self.full_image_size(rect, ppp))];
        self.update_inspector(ui.ctx(), &inspected);
        let callback = self.view_callback(0, self.params.clone(), size);
        ui.painter().add(egui_wgpu::Callback::new_paint_callback(rect, callback));
        self.inspector.draw_overlay(&ui.painter().with_clip_rect(rect), 0, rect);
        self.error_plate(ui, rect);
    }

    /// A failed load's error over the top of the view, wrapped to its width.
    fn error_plate(&self, ui: &mut egui::Ui, rect: egui::Rect) {
        let Some(error) = &self.load_error else { return };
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
        if self.inspector.update(self.cpu_volume.as_deref(), views) {
            ctx.request_repaint();
        }
    }
}

impl eframe::App for WorkbenchApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.frame_counter += 1;
        if let Some(cpu) = frame.info().cpu_usage {
            self.cpu_history.push(self.now(), cpu as f64 * 1e3);
        }
        if let Some(reason) = self.device_lost.lock().unwrap().clone() {
            self.gpu_error = Some(format!("The GPU device was lost ({reason}); restart volwb to recreate it."));
        }
        self.poll_background_work(&ctx);
        self.handle_dropped_files(&ctx);
        let key_moving = input::keyboard(self, &ctx);
        self.interacting = self.interaction_preview && (key_moving || ctx.dragged_id().is_some());
        if let Some(start) = self.light_animation {
            self.params.light_dir = animated_light(self.now() - start);
            ctx.request_repaint();
        }

        egui::Panel::top("toolbar").show(ui, |ui| compare_panel::toolbar(self, ui));
        egui::Panel::left("controls").resizable(true).default_size(330.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| panels::controls(self, ui));
        });
        egui::Panel::bottom("timing").resizable(false).show(ui, |ui| panels::timing(self, ui));
        if self.inspector.open {
            egui::Panel::right("inspector").resizable(true).default_size(440.0).show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| inspector_panel::panel(self, ui));
            });
        }
        // Closing the inspector (button, toolbar or I) takes its pin and overlay away.
        if !self.inspector.open && self.inspector.pin.is_some() {
            self.inspector.unpin();
        }
        egui::CentralPanel::default_margins().show(ui, |ui| self.viewport(ui));
        if self.slices.open {
            slice_viewer::window(self, &ctx);
        }
        if self.convergence.open || self.convergence.running.is_some() {
            convergence::window(self, &ctx);
        }

        // A run of changes while something is held is one undo step.
        let interacting = self.light_animation.is_some() || ctx.input(|i| i.pointer.any_down() || !i.keys_down.is_empty());
        let state = self.undo_state();
        self.history.observe(&state, interacting);
    }
}

fn scaled_size(rect: egui::Rect, ppp: f32, scale: f32) -> [u32; 2] {
    [((rect.width() * ppp * scale).round() as u32).max(1), ((rect.height() * ppp * scale).round() as u32).max(1)]
}

/// eframe's wgpu set-up with the renderer's device features (timestamps) and limits.
pub fn wgpu_configuration() -> egui_wgpu::WgpuConfiguration {
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup.device_descriptor = Arc::new(|adapter: &wgpu::Adapter| device_descriptor(adapter));
    egui_wgpu::WgpuConfiguration { wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(setup), ..Default::default() }
}

/// Opens the workbench window.
pub fn run(options: AppOptions) -> eframe::Result {
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_title("volwb").with_inner_size([1280.0, 800.0]).with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        wgpu_options: wgpu_configuration(),
        ..Default::default()
    };
    eframe::run_native("volwb", native, Box::new(move |cc| Ok(Box::new(WorkbenchApp::new(cc, options)))))
}
