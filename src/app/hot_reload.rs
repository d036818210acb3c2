//! Watches `shaders/raymarch.wgsl` on disk (by modification time, polled at
//! most twice a second) so shader edits show up while the app runs.

use std::path::PathBuf;
use std::time::{Instant, SystemTime};

pub struct ShaderWatcher {
    pub path: PathBuf,
    pub enabled: bool,
    last_modified: Option<SystemTime>,
    last_check: Option<Instant>,
}

impl ShaderWatcher {
    pub fn new(path: impl Into<PathBuf>, enabled: bool) -> Self {
        let path = path.into();
        let last_modified = std::fs::metadata(&path).and_then(|m| m.modified()).ok();
        Self { path, enabled, last_modified, last_check: None }
    }

    /// The new source when the file changed since the last look.
    pub fn poll(&mut self) -> Option<Result<String, String>> {
        if !self.enabled || self.last_check.is_some_and(|t| t.elapsed().as_secs_f64() < 0.5) {
            return None;
        }
        self.last_check = Some(Instant::now());
        let modified = std::fs::metadata(&self.path).and_then(|m| m.modified()).ok()?;
        if self.last_modified == Some(modified) {
            return None;
        }
        self.last_modified = Some(modified);
        Some(std::fs::read_to_string(&self.path).map_err(|e| format!("{}: {e}", self.path.display())))
    }
}
