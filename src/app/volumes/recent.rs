//! The recent-volumes list, kept between sessions in the user's config folder
//! (`$XDG_CONFIG_HOME/volwb/recent.txt`, else `~/.config/volwb/recent.txt`),
//! one volume a line, newest first.

use std::path::PathBuf;

use crate::app::config::config_dir;

const MAX_RECENT: usize = 8;

pub struct RecentVolumes {
    /// Where the list is saved; `None` keeps it in memory only (tests).
    file: Option<PathBuf>,
    pub entries: Vec<String>,
}

impl RecentVolumes {
    pub fn in_memory() -> Self {
        Self { file: None, entries: Vec::new() }
    }

    /// Reads the list from `file` (a missing or unreadable file is an empty list).
    pub fn from_file(file: PathBuf) -> Self {
        let entries = std::fs::read_to_string(&file)
            .map(|text| text.lines().map(str::trim).filter(|l| !l.is_empty()).map(str::to_owned).take(MAX_RECENT).collect())
            .unwrap_or_default();
        Self { file: Some(file), entries }
    }

    /// The list in the user's config folder.
    pub fn for_user() -> Self {
        match config_dir() {
            Some(dir) => Self::from_file(dir.join("recent.txt")),
            None => Self::in_memory(),
        }
    }

    /// Puts `spec` first and saves; a failed save only loses the history.
    pub fn add(&mut self, spec: &str) {
        self.entries.retain(|r| r != spec);
        self.entries.insert(0, spec.to_owned());
        self.entries.truncate(MAX_RECENT);
        if let Some(file) = &self.file {
            let text = self.entries.join("\n") + "\n";
            let saved = file
                .parent()
                .map_or(Ok(()), std::fs::create_dir_all)
                .and_then(|()| crate::atomic_file::write_atomically(file, |w| w.write_all(text.as_bytes())));
            if let Err(e) = saved {
                eprintln!("volwb: could not save the recent volumes to {}: {e}", file.display());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn newest_first_deduplicated_and_kept_between_sessions() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("sub/recent.txt");
        let mut recent = RecentVolumes::from_file(file.clone());
        assert!(recent.entries.is_empty());
        for spec in ["a", "b", "a", "c"] {
            recent.add(spec);
        }
        assert_eq!(recent.entries, ["c", "a", "b"]);
        for i in 0..20 {
            recent.add(&format!("v{i}"));
        }
        assert_eq!(recent.entries.len(), MAX_RECENT);
        let again = RecentVolumes::from_file(file);
        assert_eq!(again.entries, recent.entries);
    }
}
