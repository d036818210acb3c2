//! Loads volumes off the UI thread: file or built-in, then the mip chain and
//! the skipping grids, so the UI thread only uploads.

use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::time::Instant;

use crate::volume::load;
use crate::volume::prepared::PreparedVolume;

/// A finished load: the spec it was started with and the volume or the error.
pub struct Loaded {
    pub spec: String,
    pub result: Result<PreparedVolume, String>,
    pub seconds: f64,
}

struct Pending {
    spec: String,
    started: Instant,
    receiver: Receiver<Loaded>,
}

#[derive(Default)]
pub struct VolumeLoader {
    pending: Option<Pending>,
}

/// Loads `spec` and builds its mips and grids on the calling thread.
pub fn load_now(spec: &str) -> Loaded {
    let started = Instant::now();
    if super::presets::is_preset_file(std::path::Path::new(spec)) {
        let error = format!("{spec} is a preset, not a volume: start volwb with --preset {spec}, or drop it on the window");
        return Loaded { spec: spec.to_owned(), result: Err(error), seconds: 0.0 };
    }
    let result = load::load(spec).map(PreparedVolume::new);
    Loaded { spec: spec.to_owned(), result: result.map_err(|e| e.to_string()), seconds: started.elapsed().as_secs_f64() }
}

impl VolumeLoader {
    /// Starts loading `spec` on a worker thread; a load already running is
    /// abandoned (its result is dropped when it arrives).
    pub fn start(&mut self, spec: String) {
        let (sender, receiver) = channel();
        let worker_spec = spec.clone();
        std::thread::spawn(move || {
            let _ = sender.send(load_now(&worker_spec));
        });
        self.pending = Some(Pending { spec, started: Instant::now(), receiver });
    }

    /// What is loading and for how long, for the progress indicator.
    pub fn in_progress(&self) -> Option<(&str, f64)> {
        self.pending.as_ref().map(|p| (p.spec.as_str(), p.started.elapsed().as_secs_f64()))
    }

    /// The finished load, if any.
    pub fn poll(&mut self) -> Option<Loaded> {
        let pending = self.pending.as_ref()?;
        match pending.receiver.try_recv() {
            Ok(loaded) => {
                self.pending = None;
                Some(loaded)
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                let spec = self.pending.take().map(|p| p.spec).unwrap_or_default();
                Some(Loaded { spec: spec.clone(), result: Err(format!("{spec}: the loader stopped unexpectedly")), seconds: 0.0 })
            }
        }
    }

    /// Blocks until the running load finishes (tests, start-up with `--wait`).
    pub fn wait(&mut self) -> Option<Loaded> {
        let pending = self.pending.take()?;
        pending.receiver.recv().ok()
    }
}
