//! Surviving a lost GPU device: the device's health ([`DeviceState`]), what
//! a recreated app goes on with ([`Resume`]), the slot [`run`] shares with
//! its app ([`SessionSlot`]), and [`run`] itself, which opens the same
//! session again on a new device; also the app's GPU memory readings
//! ([`GpuMemory`], kept with the timing).

use std::sync::Arc;

use egui_wgpu::wgpu;

use crate::app::view::timing::GpuMemory;
use crate::app::{AppOptions, WorkbenchApp, compare, config, presets};
use crate::render::context::device_descriptor;

/// What an app recreated after a lost device keeps beyond [`AppOptions`]'
/// volume and parameters: the compare views, the loaded preset (so the dirty
/// marker stays right) and the count of recreations so far.
#[derive(Clone, Debug)]
pub struct Resume {
    pub compare: compare::CompareSettings,
    pub compare_enabled: bool,
    pub layout: compare::Layout,
    pub loaded_preset: Option<presets::LoadedPreset>,
    /// Why the app was recreated, shown once it runs again.
    pub notice: String,
    pub recreations: u32,
}

/// After this many recreations of a lost device the app stops trying and
/// says so (a device that is lost again at once would loop for ever).
pub const MAX_DEVICE_RECREATIONS: u32 = 3;

/// The device's health, and what recreates it after a loss ([`run`]).
pub struct DeviceState {
    /// Set when GPU set-up failed or the device was lost: the app explains
    /// instead of drawing.
    pub gpu_error: Option<String>,
    /// The loss, as the device's callback (or the probe) reported it.
    pub lost: Arc<std::sync::Mutex<Option<String>>>,
    /// Asked before each frame whether the device is lost.
    probe: Option<crate::render::context::DeviceProbe>,
    /// Where [`run`] finds the session to open again after a lost device;
    /// `None` (tests) leaves it in `restart`.
    slot: Option<RestartSlot>,
    /// Set once the device was lost: the options that recreate this session.
    pub restart: Option<AppOptions>,
    /// Says that the device was lost and recreated (shown over the view).
    pub notice: Option<String>,
}

impl DeviceState {
    /// The health of a new app's `device` (`None`: eframe gave no wgpu state).
    pub fn new(device: Option<&wgpu::Device>) -> Self {
        Self {
            gpu_error: None,
            lost: Arc::default(),
            probe: device.map(crate::render::context::DeviceProbe::new),
            slot: None,
            restart: None,
            notice: None,
        }
    }

    /// Has `device` report its loss into [`Self::lost`], and keeps wgpu's
    /// errors from panicking once it is lost.
    pub fn watch(&self, device: &wgpu::Device) {
        let lost = self.lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            *lost.lock().unwrap_or_else(|e| e.into_inner()) = Some(format!("{reason:?}: {message}"));
        });
        // wgpu's default panics on an error nobody captured; a lost
        // device makes every call one, and the app recreates it instead.
        let lost = self.lost.clone();
        device.on_uncaptured_error(Arc::new(move |error| {
            let lost_already = lost.lock().unwrap_or_else(|e| e.into_inner()).is_some();
            if !lost_already {
                eprintln!("volwb: wgpu error: {error}");
            }
        }));
    }
}

/// What [`run`] shares with its app: the session as of the latest frame, and
/// whether the device was lost. egui-wgpu panics when it paints on a lost
/// device, often before the app sees the loss, so `run` takes the session
/// from here rather than from the app.
#[derive(Default)]
pub struct SessionSlot {
    /// The options that open the session again ([`WorkbenchApp::resume_options`]).
    pub session: Option<AppOptions>,
    /// The device's loss, as its callback reported it.
    pub device_lost: Option<Arc<std::sync::Mutex<Option<String>>>>,
    /// The app's device and queue (probed after a panic: a loss is often not
    /// reported yet).
    pub device: Option<(wgpu::Device, wgpu::Queue)>,
    /// Set by the app once it saw the loss and closed its window.
    pub restart: bool,
}

/// See [`WorkbenchApp::with_restart_slot`].
pub type RestartSlot = Arc<std::sync::Mutex<SessionSlot>>;

impl WorkbenchApp {
    /// Hands the options of the app that replaces this one to `slot` when the
    /// device is lost ([`run`] starts it).
    pub fn with_restart_slot(mut self, slot: RestartSlot) -> Self {
        {
            let mut shared = slot.lock().unwrap_or_else(|e| e.into_inner());
            shared.device_lost = Some(self.device.lost.clone());
            shared.device = self.render_state.as_ref().map(|rs| (rs.device.clone(), rs.queue.clone()));
        }
        self.device.slot = Some(slot);
        self
    }

    /// GPU memory the app's device holds now, from wgpu's allocator report
    /// (`None` where the backend gives none).
    pub fn gpu_memory(&self) -> Option<GpuMemory> {
        let report = self.wgpu_device()?.generate_allocator_report()?;
        Some(GpuMemory { allocated: report.total_allocated_bytes, reserved: report.total_reserved_bytes })
    }

    /// Options that start this session again: the same volume (or the one
    /// loading), parameters, compare views and loaded preset.
    pub fn resume_options(&self, notice: String) -> AppOptions {
        let recreations = self.options.resume.as_ref().map_or(0, |r| r.recreations) + 1;
        let volume = self.volumes.loader.in_progress().map(|l| l.spec.to_owned()).or_else(|| self.volumes.spec.clone());
        AppOptions {
            volume: volume.unwrap_or_else(|| self.options.volume.clone()),
            params: self.params.clone(),
            compare: None,
            view_overrides: Vec::new(),
            preset_path: None,
            // The same session goes on: its parameters are the user's now.
            fit_new_volumes: false,
            resume: Some(Resume {
                compare: self.compare.settings.clone(),
                compare_enabled: self.compare.enabled,
                layout: self.compare.layout,
                loaded_preset: self.presets.loaded.clone(),
                notice,
                recreations,
            }),
            ..self.options.clone()
        }
    }

    /// Asks before a frame whether the device was lost (its callback, or the
    /// probe), and on the first sign of it prepares the recreation
    /// ([`Self::device_was_lost`]). True while the window closes for [`run`]
    /// to open a new one: the frame must paint nothing.
    pub(in crate::app) fn notice_device_loss(&mut self, ctx: &egui::Context) -> bool {
        let lost_now = self.device.restart.is_none()
            && self.device.probe.as_ref().zip(self.wgpu_queue()).is_some_and(|(probe, queue)| probe.is_lost(queue));
        let mut lost = self.device.lost.lock().unwrap_or_else(|e| e.into_inner()).clone();
        if lost_now && lost.is_none() {
            lost = Some("the device stopped working".to_owned());
            // Also for `run`, which names the reason.
            self.device.lost.lock().unwrap_or_else(|e| e.into_inner()).clone_from(&lost);
        }
        if let (Some(reason), None) = (lost, &self.device.restart) {
            self.device_was_lost(ctx, &reason);
        }
        self.device.restart.is_some() && self.device.slot.is_some()
    }

    /// Leaves the session as of this frame in the slot [`run`] reads when
    /// the device is lost while a frame is drawn.
    pub(in crate::app) fn share_session(&self) {
        if let Some(slot) = &self.device.slot
            && self.device.restart.is_none()
        {
            let notice = "The GPU device was lost and was recreated; the volume and parameters were kept.".to_owned();
            slot.lock().unwrap_or_else(|e| e.into_inner()).session = Some(self.resume_options(notice));
        }
    }

    /// The device is gone: close this window so that [`run`] opens the same
    /// session on a new device, unless that already failed too often.
    fn device_was_lost(&mut self, ctx: &egui::Context, reason: &str) {
        let notice = format!("The GPU device was lost ({reason}) and was recreated; the volume and parameters were kept.");
        let next = self.resume_options(notice);
        let recreations = next.resume.as_ref().map_or(0, |r| r.recreations);
        self.device.gpu_error = Some(if recreations > MAX_DEVICE_RECREATIONS {
            format!("The GPU device was lost ({reason}) again after {MAX_DEVICE_RECREATIONS} recreations; restart volwb.")
        } else {
            format!("The GPU device was lost ({reason}); recreating it...")
        });
        if let Some(slot) = &self.device.slot {
            let mut slot = slot.lock().unwrap_or_else(|e| e.into_inner());
            slot.session = Some(next.clone());
            slot.restart = true;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        self.device.restart = Some(next);
    }

    /// Reads the GPU memory at most once a second. Uploads happen in the
    /// paint callback, after this UI pass, so a reading taken while the app
    /// was busy may be a frame old: the app comes back for one more reading a
    /// second after the last frame, and again while the reading still moves by
    /// more than the readout shows, then goes idle.
    pub(in crate::app) fn sample_gpu_memory(&mut self, ctx: &egui::Context, now: f64) {
        const PERIOD_S: f64 = 1.0;
        let last = self.timing.memory;
        match last {
            Some((at, _)) if now - at < PERIOD_S => {
                ctx.request_repaint_after(std::time::Duration::from_secs_f64(PERIOD_S - (now - at)));
            }
            _ => {
                let fresh = self.gpu_memory();
                self.timing.memory = fresh.map(|m| (now, m));
                // egui's own buffers move the figure by a few KiB a frame;
                // the readout shows tenths of a MiB.
                let moved = |a: GpuMemory, b: GpuMemory| a.allocated.abs_diff(b.allocated) >= 64 * 1024;
                if fresh.is_some_and(|f| last.is_none_or(|(_, l)| moved(f, l))) {
                    ctx.request_repaint_after(std::time::Duration::from_secs_f64(PERIOD_S));
                }
            }
        }
    }
}

/// eframe's wgpu set-up with the renderer's device features (timestamps) and limits.
pub fn wgpu_configuration() -> egui_wgpu::WgpuConfiguration {
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup.device_descriptor = Arc::new(|adapter: &wgpu::Adapter| device_descriptor(adapter));
    egui_wgpu::WgpuConfiguration { wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(setup), ..Default::default() }
}

/// Writes `session`'s volume and parameters as a preset in the user's config
/// folder, and says how to open it again.
fn save_recovered_session(session: Option<AppOptions>) {
    let Some(session) = session else { return };
    let Some(path) = config::config_dir().map(|d| d.join("recovered-session.toml")) else { return };
    let params = crate::params::RenderParams { volume: Some(presets::volume_for_preset(&session.volume, &path)), ..session.params };
    let saved = path.parent().map_or(Ok(()), std::fs::create_dir_all).map_err(|e| e.to_string());
    match saved.and_then(|()| crate::preset::save(&path, &params).map_err(|e| e.to_string())) {
        Ok(()) => eprintln!(
            "volwb: the GPU device was lost while a frame was drawn; the volume and parameters are in {0}: open them again with `volwb --preset {0}`",
            path.display()
        ),
        Err(e) => eprintln!("volwb: the GPU device was lost while a frame was drawn, and the session could not be saved: {e}"),
    }
}

/// Opens the workbench window. When its GPU device is lost, the window
/// closes (or egui-wgpu panics while painting on the lost device) and a new
/// one opens on a new device with the same session
/// ([`WorkbenchApp::resume_options`]); eframe runs each on the same event loop.
pub fn run(mut options: AppOptions) -> eframe::Result {
    loop {
        let slot = RestartSlot::default();
        let app_slot = slot.clone();
        let native = eframe::NativeOptions {
            viewport: egui::ViewportBuilder::default().with_title("volwb").with_inner_size([1280.0, 800.0]).with_drag_and_drop(true),
            renderer: eframe::Renderer::Wgpu,
            wgpu_options: wgpu_configuration(),
            run_and_return: true,
            ..Default::default()
        };
        let app_options = options.clone();
        crate::app::start::mark("opening the window");
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            eframe::run_native(
                "volwb",
                native,
                Box::new(move |cc| Ok(Box::new(WorkbenchApp::new(cc, app_options).with_restart_slot(app_slot)))),
            )
        }));
        let mut slot = slot.lock().unwrap_or_else(|e| e.into_inner());
        let mut lost = slot.device_lost.as_ref().and_then(|l| l.lock().unwrap_or_else(|e| e.into_inner()).clone());
        if let (None, Err(_), Some((device, queue))) = (&lost, &outcome, slot.device.take())
            && crate::render::context::device_is_lost(&device, &queue)
        {
            lost = Some("the device stopped working".to_owned());
        }
        let next = match outcome {
            Ok(result) => {
                result?;
                if !slot.restart {
                    return Ok(());
                }
                slot.session.take()
            }
            // A panic with the device lost is egui-wgpu painting on it (a loss
            // in the middle of a frame). winit cannot run its event loop again
            // after a panic went through it: keep the session in a preset.
            Err(_) if lost.is_some() => {
                save_recovered_session(slot.session.take());
                std::process::exit(1);
            }
            Err(panic) => std::panic::resume_unwind(panic),
        };
        let Some(mut next) = next else { return Ok(()) };
        let recreations = next.resume.as_ref().map_or(0, |r| r.recreations);
        if recreations > MAX_DEVICE_RECREATIONS {
            eprintln!("volwb: the GPU device was lost again after {MAX_DEVICE_RECREATIONS} recreations; giving up");
            return Ok(());
        }
        let reason = lost.unwrap_or_else(|| "unknown".to_owned());
        eprintln!("volwb: the GPU device was lost ({reason}); opening the session again on a new device");
        if let Some(resume) = &mut next.resume {
            resume.notice = format!("The GPU device was lost ({reason}) and was recreated; the volume and parameters were kept.");
        }
        options = next;
    }
}
