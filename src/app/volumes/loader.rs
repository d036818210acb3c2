//! Loads volumes off the UI thread: file or built-in, then the mip chain and
//! the skipping grids, so the UI thread only uploads. A load shows its stage
//! and progress, can be cancelled (the previous volume stays), and a panic in
//! it arrives as the load's error.

use std::sync::Arc;
use std::time::Instant;

use crate::app::background::{BackgroundTask, TaskError};
use crate::volume::labels::{LabelReadError, LabelVolume};
use crate::volume::load;
use crate::volume::load::VolumeError;
use crate::volume::prepared::PreparedVolume;
use crate::volume::progress::{self, LoadProgress};

/// Why a load gave no volume.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("{spec} is a preset, not a volume: start volwb with --preset {spec}, or drop it on the window")]
    IsPreset { spec: String },
    /// The file did not read (the loader's message names it).
    #[error(transparent)]
    Volume(#[from] VolumeError),
    /// Cancelled between reading and preparing.
    #[error("{0}")]
    Stopped(std::io::Error),
    /// The label volume loaded with it failed (on one line: a loader's
    /// message may hold a file's own line breaks).
    #[error("{}", crate::text::one_line(&.0.to_string()))]
    Labels(#[from] LabelReadError),
    /// The loader thread panicked or vanished.
    #[error("{spec}: {source}")]
    Task { spec: String, source: TaskError },
}

/// A finished load: the spec it was started with and the volume or the error.
pub struct Loaded {
    pub spec: String,
    /// The volume, or why there is none.
    pub result: Result<PreparedVolume, LoadError>,
    pub seconds: f64,
}

/// What a load runs: [`load_now`] (tests put a failing one in its place).
pub type LoadFn = fn(&str) -> Loaded;

struct Pending {
    spec: String,
    started: Instant,
    progress: Arc<LoadProgress>,
    task: BackgroundTask<Loaded>,
}

/// A load in progress, for the progress indicator.
pub struct LoadStatus<'a> {
    pub spec: &'a str,
    pub seconds: f64,
    /// What it does now ("reading", "building the mip chain", ...).
    pub stage: String,
    /// Share of the stage done, when known.
    pub fraction: Option<f32>,
}

pub struct VolumeLoader {
    pending: Option<Pending>,
    /// The function a load runs.
    pub load_fn: LoadFn,
}

impl Default for VolumeLoader {
    fn default() -> Self {
        Self { pending: None, load_fn: load_now }
    }
}

/// Loads `spec` and builds its mips and grids on the calling thread.
pub fn load_now(spec: &str) -> Loaded {
    let started = Instant::now();
    if crate::app::presets::is_preset_file(std::path::Path::new(spec)) {
        let error = LoadError::IsPreset { spec: spec.to_owned() };
        return Loaded { spec: spec.to_owned(), result: Err(error), seconds: 0.0 };
    }
    let result = load::load(spec).map_err(LoadError::Volume).and_then(|volume| {
        // A cancelled load stops here rather than build what nobody will see.
        progress::check().map_err(LoadError::Stopped)?;
        Ok(PreparedVolume::new(volume))
    });
    Loaded { spec: spec.to_owned(), result, seconds: started.elapsed().as_secs_f64() }
}

/// `loaded` with the label volume `labels` read and attached (SPEC §8); a
/// label volume that does not load or match fails the whole load.
pub fn with_labels(mut loaded: Loaded, labels: Option<&str>) -> Loaded {
    let (Some(spec), Ok(prepared)) = (labels, &mut loaded.result) else { return loaded };
    progress::begin("reading the label volume", 0);
    match LabelVolume::read(spec, &prepared.volume) {
        Ok(l) => prepared.volume.labels = Some(Arc::new(l)),
        Err(e) => loaded.result = Err(e.into()),
    }
    loaded
}

impl VolumeLoader {
    /// Starts loading `spec` on a worker thread; a load already running is
    /// cancelled (and its result dropped).
    pub fn start(&mut self, spec: String) {
        self.start_with_labels(spec, None);
    }

    /// [`Self::start`], then the label volume `labels` read and checked
    /// against the volume on the same worker ([`with_labels`]).
    pub fn start_with_labels(&mut self, spec: String, labels: Option<String>) {
        self.cancel();
        let progress = LoadProgress::new();
        let (worker_spec, worker_progress, load_fn) = (spec.clone(), progress.clone(), self.load_fn);
        let task = BackgroundTask::spawn("loader", move || {
            progress::run_with(worker_progress, || with_labels(load_fn(&worker_spec), labels.as_deref()))
        });
        self.pending = Some(Pending { spec, started: Instant::now(), progress, task });
    }

    /// Stops the running load: the previous volume stays, and the worker
    /// stops at its next check.
    pub fn cancel(&mut self) {
        if let Some(p) = self.pending.take() {
            p.progress.cancel();
        }
    }

    /// What is loading, for how long, and how far it is.
    pub fn in_progress(&self) -> Option<LoadStatus<'_>> {
        self.pending.as_ref().map(|p| LoadStatus {
            spec: p.spec.as_str(),
            seconds: p.started.elapsed().as_secs_f64(),
            stage: p.progress.stage(),
            fraction: p.progress.fraction(),
        })
    }

    /// The finished load, if any (a panic in it is its error).
    pub fn poll(&mut self) -> Option<Loaded> {
        let outcome = self.pending.as_ref()?.task.poll()?;
        let pending = self.pending.take()?;
        Some(Self::finished(pending.spec, outcome))
    }

    /// Blocks until the running load finishes (tests, start-up with `--wait`).
    pub fn wait(&mut self) -> Option<Loaded> {
        let pending = self.pending.take()?;
        Some(Self::finished(pending.spec, pending.task.wait()))
    }

    fn finished(spec: String, outcome: Result<Loaded, TaskError>) -> Loaded {
        outcome.unwrap_or_else(|source| Loaded { result: Err(LoadError::Task { spec: spec.clone(), source }), spec, seconds: 0.0 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panicking_load(_: &str) -> Loaded {
        panic!("a reader bug")
    }

    #[test]
    fn a_panicking_load_arrives_as_its_error() {
        let mut loader = VolumeLoader { load_fn: panicking_load, ..Default::default() };
        loader.start("data/house64".to_owned());
        let loaded = loader.wait().unwrap();
        assert_eq!(loaded.result.err().unwrap().to_string(), "data/house64: the loader thread panicked: a reader bug");
    }

    #[test]
    fn a_cancelled_load_is_dropped_and_its_worker_told_to_stop() {
        let mut loader = VolumeLoader::default();
        loader.start("builtin:phantom512".to_owned());
        let progress = loader.pending.as_ref().unwrap().progress.clone();
        let status = loader.in_progress().unwrap();
        assert_eq!(status.spec, "builtin:phantom512");
        loader.cancel();
        assert!(loader.in_progress().is_none() && loader.poll().is_none(), "nothing left to arrive");
        assert!(progress.is_cancelled());
    }

    #[test]
    fn a_load_reports_its_stages() {
        let progress = LoadProgress::new();
        let loaded = progress::run_with(progress.clone(), || load_now("builtin:house16"));
        assert!(loaded.result.is_ok());
        // The last stage of a load is the macrocell scan, after the mips.
        assert_eq!(progress.stage(), "scanning the macrocells");
        let cancelled = LoadProgress::new();
        cancelled.cancel();
        let loaded = progress::run_with(cancelled, || load_now("builtin:house16"));
        assert_eq!(loaded.result.err().unwrap().to_string(), progress::CANCELLED);
    }
}
