//! What can go wrong with a preset or a `--set`, each as one line.

use super::*;

/// Everything that can go wrong with a preset or a `--set`. Every message is one
/// line naming the file (when there is one), the key and what is allowed.
#[derive(thiserror::Error, Debug)]
pub enum PresetError {
    #[error("{}: cannot {action} preset: {source}", path.display())]
    Io {
        path: PathBuf,
        /// "read" or "write".
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("{}invalid TOML{}: {message}", loc(path), position(*line, *column))]
    Parse {
        path: Option<PathBuf>,
        /// 1-based line and column (in characters) of the error, when known.
        line: Option<usize>,
        column: Option<usize>,
        message: String,
    },
    #[error("{}unknown key {key} (allowed: {allowed})", loc(path))]
    UnknownKey { path: Option<PathBuf>, key: String, allowed: String },
    #[error("{}{key} has the wrong type: expected {expected}, found {found}", loc(path))]
    WrongType { path: Option<PathBuf>, key: String, expected: String, found: String },
    #[error("{}{key} = {value} is out of range: allowed {allowed}", loc(path))]
    OutOfRange { path: Option<PathBuf>, key: String, value: String, allowed: String },
    #[error("{}{key} = {value} is not a finite number: NaN and infinities are not allowed (nor values beyond the f32 range)", loc(path))]
    NotFinite { path: Option<PathBuf>, key: String, value: String },
    #[error("{}version = {found} is not supported: allowed 1", loc(path))]
    BadVersion { path: Option<PathBuf>, found: String },
    #[error("--set {assignment}: {reason}")]
    BadAssignment { assignment: String, reason: String },
}

impl PresetError {
    /// The file the error is about, if any.
    pub fn path(&self) -> Option<&Path> {
        match self {
            PresetError::Io { path, .. } => Some(path),
            PresetError::Parse { path, .. }
            | PresetError::UnknownKey { path, .. }
            | PresetError::WrongType { path, .. }
            | PresetError::OutOfRange { path, .. }
            | PresetError::NotFinite { path, .. }
            | PresetError::BadVersion { path, .. } => path.as_deref(),
            PresetError::BadAssignment { .. } => None,
        }
    }

    /// The (dotted) key the error is about, if any.
    pub fn key(&self) -> Option<&str> {
        match self {
            PresetError::UnknownKey { key, .. }
            | PresetError::WrongType { key, .. }
            | PresetError::OutOfRange { key, .. }
            | PresetError::NotFinite { key, .. } => Some(key),
            PresetError::BadVersion { .. } => Some("version"),
            _ => None,
        }
    }
}

pub(super) fn loc(path: &Option<PathBuf>) -> String {
    match path {
        Some(p) => format!("{}: ", p.display()),
        None => String::new(),
    }
}

pub(super) fn position(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(" at line {l}, column {c}"),
        (Some(l), None) => format!(" at line {l}"),
        _ => String::new(),
    }
}
