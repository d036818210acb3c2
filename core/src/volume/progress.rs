//! Progress and cancel of one volume load. The caller (the workbench's loader
//! thread) installs a [`LoadProgress`] for the duration of a load with
//! [`run_with`]; the readers report into whatever is installed on their
//! thread ([`begin`], [`advance`], [`check`], [`ProgressRead`]), and do
//! nothing when none is (the CLI, tests, the fuzz targets).
//!
//! A load has stages (reading the file, building the mip chain, scanning the
//! macrocells), each with a count of units done out of a total (bytes, slices;
//! 0 when unknown). Cancelling sets a flag the readers look at between chunks:
//! the read stops with an error, and the caller drops the result.

use std::cell::RefCell;
use std::io::Read;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// The state of one load, shared between its thread and the UI.
#[derive(Debug, Default)]
pub struct LoadProgress {
    stage: Mutex<String>,
    done: AtomicU64,
    total: AtomicU64,
    cancelled: AtomicBool,
}

/// What a cancelled load's reader returns.
pub const CANCELLED: &str = "the load was cancelled";

impl LoadProgress {
    pub fn new() -> Arc<Self> {
        Arc::new(Self::default())
    }

    /// The stage running now ("" before the first).
    pub fn stage(&self) -> String {
        self.stage.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// `(done, total)` units of the stage; total is 0 when not known.
    pub fn counts(&self) -> (u64, u64) {
        (self.done.load(Ordering::Relaxed), self.total.load(Ordering::Relaxed))
    }

    /// Share of the stage done, when its total is known.
    pub fn fraction(&self) -> Option<f32> {
        let (done, total) = self.counts();
        (total > 0).then(|| (done as f64 / total as f64).min(1.0) as f32)
    }

    /// Asks the load to stop at its next check.
    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }

    pub fn is_cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }

    fn begin(&self, stage: &str, total: u64) {
        *self.stage.lock().unwrap_or_else(|e| e.into_inner()) = stage.to_owned();
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }

    /// Counts `units` more done (from any thread).
    pub fn advance(&self, units: u64) {
        self.done.fetch_add(units, Ordering::Relaxed);
    }
}

thread_local! {
    static CURRENT: RefCell<Option<Arc<LoadProgress>>> = const { RefCell::new(None) };
}

/// Runs `f` with `progress` installed on this thread (removed again after,
/// also when `f` panics).
pub fn run_with<R>(progress: Arc<LoadProgress>, f: impl FnOnce() -> R) -> R {
    struct Restore(Option<Arc<LoadProgress>>);
    impl Drop for Restore {
        fn drop(&mut self) {
            CURRENT.with(|c| *c.borrow_mut() = self.0.take());
        }
    }
    let _restore = Restore(CURRENT.with(|c| c.borrow_mut().replace(progress)));
    f()
}

/// The progress installed on this thread, to hand to worker threads (rayon).
pub fn current() -> Option<Arc<LoadProgress>> {
    CURRENT.with(|c| c.borrow().clone())
}

/// Starts a stage of `total` units (0: unknown).
pub fn begin(stage: &str, total: u64) {
    if let Some(p) = current() {
        p.begin(stage, total);
    }
}

/// Counts `units` more done in the stage.
pub fn advance(units: u64) {
    if let Some(p) = current() {
        p.advance(units);
    }
}

/// `Err` when the installed load was cancelled.
pub fn check() -> std::io::Result<()> {
    match current() {
        Some(p) if p.is_cancelled() => Err(std::io::Error::other(CANCELLED)),
        _ => Ok(()),
    }
}

/// A reader that counts its bytes into the installed progress and stops with
/// an error once the load is cancelled.
pub struct ProgressRead<R> {
    inner: R,
    progress: Option<Arc<LoadProgress>>,
}

impl<R: Read> ProgressRead<R> {
    pub fn new(inner: R) -> Self {
        Self { inner, progress: current() }
    }
}

impl<R: Read> Read for ProgressRead<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let Some(progress) = &self.progress else { return self.inner.read(buf) };
        if progress.is_cancelled() {
            return Err(std::io::Error::other(CANCELLED));
        }
        // Chunks of at most 4 MiB, so a cancel is seen within one of them.
        let len = buf.len().min(4 << 20);
        let n = self.inner.read(&mut buf[..len])?;
        progress.advance(n as u64);
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readers_report_into_the_installed_progress_and_stop_when_cancelled() {
        let progress = LoadProgress::new();
        let data = vec![7u8; 10 << 20];
        let read = run_with(progress.clone(), || {
            begin("reading", data.len() as u64);
            let mut out = Vec::new();
            ProgressRead::new(&data[..]).read_to_end(&mut out).map(|_| out.len())
        });
        assert_eq!(read.unwrap(), data.len());
        assert_eq!(progress.stage(), "reading");
        assert_eq!(progress.fraction(), Some(1.0));
        // Removed after the run: nothing reports into it any more.
        advance(5);
        assert_eq!(progress.counts().0, data.len() as u64);
        assert!(current().is_none());

        progress.cancel();
        let err = run_with(progress.clone(), || {
            assert!(check().is_err());
            let mut out = Vec::new();
            ProgressRead::new(&data[..]).read_to_end(&mut out)
        });
        assert_eq!(err.unwrap_err().to_string(), CANCELLED);
    }

    #[test]
    fn without_an_installed_progress_nothing_is_counted_or_cancelled() {
        assert!(check().is_ok());
        let mut out = Vec::new();
        ProgressRead::new(&b"abc"[..]).read_to_end(&mut out).unwrap();
        assert_eq!(out, b"abc");
    }
}
