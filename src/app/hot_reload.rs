//! Watches the raymarch shader on disk, `shaders/raymarch.wgsl` and every file
//! it includes (by modification time, polled at most twice a second), so
//! shader edits show up while the app runs.

use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime};

use crate::app::view::ViewResources;
use crate::render::shader_lib;

/// What the Shader section shows: the watcher, the last reload's error (the
/// last good pipeline keeps drawing) and the count of good reloads.
pub struct ShaderState {
    pub watcher: ShaderWatcher,
    pub error: Option<String>,
    pub reloads: u32,
}

pub struct ShaderWatcher {
    /// The entry file; the files it includes are resolved beside it.
    pub path: PathBuf,
    pub enabled: bool,
    /// Every file of the shader (paths under the entry's folder) with the
    /// modification time last seen.
    files: Vec<(String, Option<SystemTime>)>,
    /// Why the last look could not join the shader: until it can, every look
    /// tries again (the fix may be a file not watched yet).
    broken: Option<String>,
    last_check: Option<Instant>,
}

impl ShaderWatcher {
    /// How many files the watched shader is made of (the entry and its includes).
    pub fn file_count(&self) -> usize {
        self.files.len()
    }

    pub fn new(path: impl Into<PathBuf>, enabled: bool) -> Self {
        let path = path.into();
        let mut this = Self { path, enabled, files: Vec::new(), broken: None, last_check: None };
        let entry = this.entry();
        // The files of the shader as it stands; a broken include watches the
        // entry until it resolves.
        let files = this.resolve().map_or_else(|_| vec![entry], |joined| joined.files);
        this.files = files.into_iter().map(|f| (f.clone(), this.modified(&f))).collect();
        this
    }

    fn dir(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new("."))
    }

    fn entry(&self) -> String {
        self.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
    }

    fn modified(&self, file: &str) -> Option<SystemTime> {
        std::fs::metadata(self.dir().join(file)).and_then(|m| m.modified()).ok()
    }

    fn resolve(&self) -> Result<shader_lib::Joined, shader_lib::IncludeError> {
        shader_lib::resolve_dir(self.dir(), &self.entry())
    }

    /// The files watched (paths under the entry's folder).
    pub fn files(&self) -> impl Iterator<Item = &str> {
        self.files.iter().map(|(f, _)| f.as_str())
    }

    /// The new joined source when a file of the shader changed since the last
    /// look, or why it could not be joined (a broken include).
    pub fn poll(&mut self) -> Option<Result<String, shader_lib::IncludeError>> {
        if !self.enabled || self.last_check.is_some_and(|t| t.elapsed().as_secs_f64() < 0.5) {
            return None;
        }
        self.last_check = Some(Instant::now());
        let seen: Vec<Option<SystemTime>> = self.files.iter().map(|(f, _)| self.modified(f)).collect();
        if self.broken.is_none() && self.files.iter().zip(&seen).all(|((_, before), now)| before == now) {
            return None;
        }
        for ((_, before), now) in self.files.iter_mut().zip(seen) {
            *before = now;
        }
        Some(match self.resolve() {
            Ok(joined) => {
                // Watch what the shader includes now (new files, dropped ones).
                let files: Vec<(String, Option<SystemTime>)> = joined.files.iter().map(|f| (f.clone(), self.modified(f))).collect();
                self.files = files;
                self.broken = None;
                Ok(joined.source)
            }
            Err(e) => {
                let message = e.to_string();
                if self.broken.as_ref() == Some(&message) {
                    return None;
                }
                self.broken = Some(message);
                Err(e)
            }
        })
    }
}

/// Why a shader reload kept the last good pipeline.
#[derive(thiserror::Error, Debug)]
pub enum ReloadError {
    #[error("no wgpu device")]
    NoDevice,
    #[error("the view resources are missing")]
    NoViewResources,
    /// The new source does not validate or build (naga's message, mapped to
    /// the shader file and line).
    #[error(transparent)]
    Shader(#[from] crate::render::RenderError),
}

impl crate::app::WorkbenchApp {
    /// Rebuilds the raymarch pipeline from `source` (joined WGSL: the hot
    /// reload's, or [`crate::render::raymarch::SHADER_SOURCE`]); on error the
    /// last good pipeline keeps drawing and the error is shown.
    pub fn reload_shader_source(&mut self, source: impl AsRef<str>) -> Result<(), ReloadError> {
        let source = source.as_ref();
        let Some(rs) = self.render_state.clone() else { return Err(ReloadError::NoDevice) };
        let path = self.shader.watcher.path.display().to_string();
        let result = {
            let mut renderer = rs.renderer.write();
            match renderer.callback_resources.get_mut::<ViewResources>() {
                Some(resources) => resources.reload_shader(&rs.device, source, &path).map_err(ReloadError::from),
                None => Err(ReloadError::NoViewResources),
            }
        };
        match &result {
            Ok(()) => {
                self.shader.error = None;
                self.shader.reloads += 1;
            }
            Err(e) => self.shader.error = Some(e.to_string()),
        }
        result
    }
}
