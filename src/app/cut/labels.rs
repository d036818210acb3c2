//! SPEC §8 label volumes in the workbench: read off the UI thread (with the
//! volume when a preset names both, else on their own), checked against the
//! volume with [`LabelVolume::new`], and attached to the volume on the GPU.
//! A failed load says why in one line and keeps what was there; a preset
//! whose label volume fails changes nothing.

use std::sync::Arc;

use crate::app::background::{BackgroundTask, TaskError};
use crate::app::presets::PendingPreset;
use crate::app::{CpuVolume, WorkbenchApp};
use crate::cut::labels::LabelVolume;
use crate::render::RenderError;
use crate::volume::Volume;
use crate::volume::labels::LabelReadError;

/// Why a label volume was not attached (each message on one line).
#[derive(Debug, thiserror::Error)]
pub enum LabelLoadError {
    /// The file did not read, or does not fit the volume (dims, values).
    #[error("{}", one_line(&.0.to_string()))]
    Read(#[from] LabelReadError),
    #[error("{spec}: the volume changed while it was read")]
    VolumeChanged { spec: String },
    #[error(transparent)]
    Task(#[from] TaskError),
    #[error(transparent)]
    Upload(#[from] SwapError),
}

/// Why the volume on the GPU was not replaced (another frame, other labels).
#[derive(Debug, thiserror::Error)]
pub enum SwapError {
    #[error("no volume")]
    NoVolume,
    #[error("no wgpu device")]
    NoDevice,
    #[error("the view resources are missing")]
    NoViewResources,
    #[error(transparent)]
    Upload(#[from] RenderError),
}

/// Reads `spec` and checks it against `volume` (same dims, whole numbers >= 0).
pub fn load_labels(spec: &str, volume: &Volume) -> Result<LabelVolume, LabelLoadError> {
    Ok(LabelVolume::read(spec, volume)?)
}

/// `text` on one line (a loader's error may hold a file's own line breaks).
pub fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// A label volume being read for the volume on the GPU.
struct LabelTask {
    job: LabelJob,
    task: BackgroundTask<Result<LabelVolume, LabelLoadError>>,
}

/// What a label read is for.
struct LabelJob {
    spec: String,
    /// The preset that applies once it arrived (its volume is the current one).
    preset: Option<PendingPreset>,
    /// What `label_volume` says of it once attached (without a preset).
    param: Option<String>,
    /// The volume it was started for: a label volume for another one is dropped.
    generation: u64,
}

/// What the "Cut and labels" section shows of the label volume.
#[derive(Default)]
pub struct LabelsState {
    /// The label volume attached to the volume on the GPU, as it was opened
    /// (resolved against the preset's folder).
    pub spec: Option<String>,
    /// The last label load's error (one line; what was there stays).
    pub error: Option<String>,
    /// The `label_volume` parameter that names the attached label volume: a
    /// change to the parameter (undo, redo) reads the one it names.
    pub param: Option<String>,
    /// The typed path of *Open labels...*.
    pub path_text: String,
    task: Option<LabelTask>,
}

impl LabelsState {
    /// The label volume being read, if any.
    pub fn loading(&self) -> Option<&str> {
        self.task.as_ref().map(|t| t.job.spec.as_str())
    }
}

impl WorkbenchApp {
    /// The label volume attached to the volume on the GPU.
    pub fn label_volume(&self) -> Option<&Arc<LabelVolume>> {
        self.volumes.cpu.as_ref()?.volume.labels.as_ref()
    }

    /// Starts reading the label volume `spec` for the current volume; it
    /// replaces the current labels once it arrived and matched.
    pub fn open_labels(&mut self, spec: impl Into<String>) {
        let spec = spec.into();
        self.start_labels(spec.clone(), None, Some(spec));
    }

    /// Reads `spec` in the background (on this thread when the app loads
    /// synchronously); `preset` applies once it arrived.
    pub(in crate::app) fn start_labels(&mut self, spec: String, preset: Option<PendingPreset>, param: Option<String>) {
        self.labels.error = None;
        let Some(cpu) = self.volumes.cpu.clone() else {
            self.labels.error = Some(format!("{spec}: open a volume first"));
            return;
        };
        let generation = cpu.generation;
        let worker_spec = spec.clone();
        let task = BackgroundTask::spawn("labels", move || load_labels(&worker_spec, &cpu.volume));
        self.labels.task = Some(LabelTask { job: LabelJob { spec, preset, param, generation }, task });
        if self.load_synchronously
            && let Some(t) = self.labels.task.take()
        {
            let outcome = t.task.wait();
            self.finish_labels(t.job, outcome);
        }
    }

    /// A `label_volume` changed by undo or redo: read what it names now (or
    /// take the labels away); when that fails the parameter goes back.
    fn follow_label_parameter(&mut self) {
        if self.labels.task.is_some() || self.params.label_volume == self.labels.param || self.volumes.cpu.is_none() {
            return;
        }
        match self.params.label_volume.clone() {
            None => self.clear_labels(),
            Some(v) => {
                let base = self.presets.loaded.as_ref().map(|l| l.path.clone());
                let spec = crate::files::resolve_relative(&v, base.as_deref());
                self.start_labels(spec, None, Some(v));
            }
        }
    }

    /// Called each frame: attaches a label volume that arrived.
    pub(in crate::app) fn poll_labels(&mut self, ctx: &egui::Context) {
        self.follow_label_parameter();
        let Some(t) = &self.labels.task else { return };
        let Some(outcome) = t.task.poll() else {
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
            return;
        };
        let t = self.labels.task.take().expect("polled above");
        self.finish_labels(t.job, outcome);
    }

    fn finish_labels(&mut self, job: LabelJob, outcome: Result<Result<LabelVolume, LabelLoadError>, TaskError>) {
        let LabelJob { spec, preset, param, generation } = job;
        let current = self.volumes.cpu.as_ref().map(|c| c.generation);
        let result = outcome.map_err(LabelLoadError::from).and_then(|r| r).and_then(|labels| {
            if current == Some(generation) { Ok(labels) } else { Err(LabelLoadError::VolumeChanged { spec: spec.clone() }) }
        });
        match result {
            Ok(labels) => match self.attach_labels(Some(Arc::new(labels))) {
                Ok(()) => {
                    self.labels.spec = Some(spec);
                    match preset {
                        Some(p) => {
                            self.cut.reveal = true;
                            self.labels.param = p.params.label_volume.clone();
                            self.apply_preset(&p.path, p.params);
                        }
                        None => {
                            self.labels.param = param.clone();
                            self.params.label_volume = param;
                        }
                    }
                }
                Err(e) => self.label_load_failed(&spec, preset, e.into()),
            },
            Err(e) => self.label_load_failed(&spec, preset, e),
        }
    }

    fn label_load_failed(&mut self, spec: &str, preset: Option<PendingPreset>, error: LabelLoadError) {
        let error = error.to_string();
        let error = if error.contains(spec) { error } else { format!("{spec}: {error}") };
        if let Some(p) = preset {
            self.presets.error = Some(format!("Not loaded, nothing changed: {}: its label volume did not load: {error}", p.path.display()));
        }
        self.labels.error = Some(error);
        // A parameter that named it goes back to what is shown.
        self.params.label_volume = self.labels.param.clone();
    }

    /// *Clear labels*: the volume without its label volume.
    pub fn clear_labels(&mut self) {
        self.labels.task = None;
        self.labels.error = None;
        if self.label_volume().is_some()
            && let Err(e) = self.attach_labels(None)
        {
            self.labels.error = Some(e.to_string());
            return;
        }
        self.labels.spec = None;
        self.labels.param = None;
        self.params.label_volume = None;
    }

    /// Uploads the current volume again with `labels` (its mips and skipping
    /// data as they are: neither depends on the labels).
    pub(in crate::app) fn attach_labels(&mut self, labels: Option<Arc<LabelVolume>>) -> Result<(), SwapError> {
        let Some(cpu) = self.volumes.cpu.clone() else { return Err(SwapError::NoVolume) };
        let mut volume = cpu.volume.clone();
        volume.labels = labels;
        self.replace_cpu_volume(CpuVolume { volume, mips: cpu.mips.clone(), skip: cpu.skip.clone(), frame: cpu.frame, generation: 0 })
    }

    /// Uploads `next` in place of the current volume (same source, another
    /// frame or label volume); on error the current one stays.
    pub(in crate::app) fn replace_cpu_volume(&mut self, mut next: CpuVolume) -> Result<(), SwapError> {
        let Some(rs) = self.render_state.clone() else { return Err(SwapError::NoDevice) };
        let uploaded = {
            let mut renderer = rs.renderer.write();
            let Some(resources) = renderer.callback_resources.get_mut::<crate::app::view::ViewResources>() else {
                return Err(SwapError::NoViewResources);
            };
            resources.set_volume(&rs.device, &rs.queue, &next.volume, &next.mips, next.skip.clone())
        };
        uploaded?;
        next.generation = self.volumes.cpu.as_ref().map_or(1, |v| v.generation + 1);
        self.volumes.cpu = Some(Arc::new(next));
        Ok(())
    }
}
