//! The user's volwb config folder (`$XDG_CONFIG_HOME/volwb`, else
//! `~/.config/volwb`): the recent volumes, the user's presets and a session
//! saved after a lost device live there.

use std::path::{Path, PathBuf};

/// The user's volwb config folder, when one can be named.
pub fn config_dir() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".config")))?;
    Some(base.join("volwb"))
}
