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
//! or window beside it. A panel takes the parts of the state it reads and
//! returns what else it asks for as an [`action::Action`], which
//! [`WorkbenchApp::apply`] carries out in one place. This file holds the app's options and state
//! ([`WorkbenchApp`]); one frame of it is [`frame`], the central view
//! [`viewport`], opening volumes [`volumes::open`], undo [`history`]
//! and surviving a lost device [`device`].

pub mod action;
pub mod apply;
pub mod background;
pub mod compare;
pub mod config;
pub mod controls;
pub mod convergence;
pub mod cut;
pub mod device;
pub mod export;
pub mod frame;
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
pub mod viewport;
pub mod volumes;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use egui_wgpu::wgpu;

use crate::params::RenderParams;
use crate::render::context::backend_name;
use crate::render::raymarch::SHADER_PATH;
use device::{DeviceState, Resume};
use history::UndoState;
use hot_reload::{ShaderState, ShaderWatcher};
use view::ViewResources;
use view::timing::TimingState;
use viewport::ViewportState;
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
    /// A start-up failure of a file the command line named (a missing volume
    /// or label file, a bad preset, a series not there): shown over the view,
    /// as a volume that fails to load is, with the default volume opened.
    pub start_error: Option<String>,
    /// The load of `volume` started before the window opened
    /// ([`start::options_from_cli`]), which the app takes over.
    pub preload: volumes::loader::Preload,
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
            start_error: None,
            preload: Default::default(),
        }
    }
}

/// The SPEC defaults, with the shadow mip level the course uses for 128^3.
pub fn workbench_default_params() -> RenderParams {
    RenderParams { shadow_mip: 3, ..RenderParams::default() }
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
            let mut loaded = presets::LoadedPreset::new(path, options.params.clone());
            // A volume given beside the preset replaces the preset's own
            // (`volwb VOLUME --preset P`): the preset is loaded on that
            // volume, so the dirty marker compares the parameters only, as
            // for a preset applied from the gallery.
            if loaded.volume.as_deref().is_some_and(|v| !presets::same_file(&options.volume, v)) {
                loaded.volume = None;
            }
            presets.loaded = Some(loaded);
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
                crate::app::start::mark("the window's device is up");
                match ViewResources::new(&rs.device, rs.target_format) {
                    Ok(resources) => {
                        // The start-up volume is still loading: its pipeline
                        // compiles meanwhile. Its kind is not known before
                        // it is read; the built-in house is RGBA, and
                        // anything else is taken as scalar (a wrong guess
                        // costs one compile on a spare thread).
                        let scalar = !options.volume.starts_with("builtin:house");
                        resources.compile_ahead(&rs.device, &options.params, scalar);
                        app.timing.has_timestamps = resources.has_timestamps();
                        app.frames_rendered_probe = resources.frames_rendered_counter();
                        rs.renderer.write().callback_resources.insert(resources);
                    }
                    Err(e) => app.device.gpu_error = Some(e.to_string()),
                }
                // A file the command line named that failed: shown once the
                // default volume is up, as a failed load of it would be.
                if let Some(error) = &options.start_error {
                    let message = format!("{error}\nShowing {DEFAULT_VOLUME} instead.");
                    app.volumes.load_error = Some(message.clone());
                    app.volumes.fallback_error = Some(message);
                }
                // A preset's label volume (SPEC §8) comes with its volume.
                let labels =
                    options.params.label_volume.as_ref().map(|l| crate::files::resolve_relative(l, options.preset_path.as_deref()));
                crate::app::start::mark("the raymarch pipelines are built");
                app.start_first_load(rs, labels);
                app.volumes.loader.waker.set(&cc.egui_ctx);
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

    /// What the parameter sections of the side panel may touch ([`panels::ParamEdit`]).
    pub fn param_edit(&mut self) -> panels::ParamEdit<'_> {
        panels::ParamEdit { params: &mut self.params, clamp_notice: &mut self.clamp_notice, volumes: &self.volumes }
    }

    /// Number of mip levels of the current volume (1 before one is loaded).
    pub fn level_count(&self) -> u32 {
        self.volumes.level_count()
    }
}
