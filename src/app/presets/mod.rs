//! Presets in the workbench: the list (the project's `presets/` folder and the
//! user's `~/.config/volwb/presets`), all-or-nothing loading (an invalid preset
//! changes nothing and its error names the key; a preset's volume is loaded
//! before any of its parameters apply), atomic saving with the current volume,
//! and the dirty marker.
//!
//! The Presets section is [`panel`], and a preset changed on disk by another
//! program [`watch`].

pub mod panel;
pub mod watch;

use std::path::{Path, PathBuf};

use crate::params::{RenderParams, Transfer};
use crate::preset;

use crate::app::WorkbenchApp;
use crate::app::presets::watch::{ChangedOnDisk, DiskStamp, PresetWatch};

/// A preset file in the list.
#[derive(Clone, Debug)]
pub struct PresetEntry {
    pub path: PathBuf,
    /// The file name without `.toml`.
    pub name: String,
    pub description: Option<String>,
    /// Why the file does not load, when it does not.
    pub error: Option<String>,
    /// From the user's folder (else the project's).
    pub user: bool,
    /// Whether it sets its own transfer function (SPEC §6 `[transfer]`),
    /// which only a scalar volume uses ([`crate::app::gallery`] sorts by it).
    pub sets_transfer: bool,
}

/// The preset the current parameters came from (or were last saved to).
#[derive(Clone, Debug)]
pub struct LoadedPreset {
    pub path: PathBuf,
    pub params: RenderParams,
    /// Its volume, resolved against the preset's folder.
    pub volume: Option<String>,
    /// The file as it was when loaded or saved (a change by another program
    /// is offered for reload, [`crate::app::presets::watch`]).
    pub disk: Option<DiskStamp>,
}

impl LoadedPreset {
    pub fn new(path: &Path, params: RenderParams) -> Self {
        let volume = params.volume.as_ref().map(|v| crate::files::resolve_relative(v, Some(path)));
        Self { path: path.to_path_buf(), params, volume, disk: DiskStamp::of(path) }
    }
}

/// A valid preset whose volume is still loading; it applies when the volume arrives.
#[derive(Clone, Debug)]
pub struct PendingPreset {
    pub path: PathBuf,
    pub params: RenderParams,
    pub volume: String,
}

pub struct PresetState {
    pub project_dir: Option<PathBuf>,
    pub user_dir: Option<PathBuf>,
    pub entries: Vec<PresetEntry>,
    pub loaded: Option<LoadedPreset>,
    pub pending: Option<PendingPreset>,
    /// The last load or save error (one line, naming the file and key).
    pub error: Option<String>,
    /// The last save's confirmation.
    pub status: Option<String>,
    /// Name for "Save to user presets".
    pub save_name: String,
    /// The description being asked for before "Save to user presets" (the
    /// loaded preset's would describe something else).
    pub asking_description: Option<String>,
    /// A change to the loaded preset's file by another program, offered for reload.
    pub changed_on_disk: Option<ChangedOnDisk>,
    /// A Save that would overwrite such a change waits for this answer.
    pub confirm_overwrite: Option<PathBuf>,
    pub watch: PresetWatch,
}

/// The project's `presets/` folder: beside the sources this binary was built
/// from, else in the current folder.
pub fn project_preset_dir() -> Option<PathBuf> {
    let built = Path::new(env!("CARGO_MANIFEST_DIR")).join("presets");
    if built.is_dir() {
        return Some(built);
    }
    let here = std::env::current_dir().ok()?.join("presets");
    here.is_dir().then_some(here)
}

/// `~/.config/volwb/presets` (or under `$XDG_CONFIG_HOME`).
pub fn user_preset_dir() -> Option<PathBuf> {
    crate::app::config::config_dir().map(|d| d.join("presets"))
}

/// The `.toml` files of `dir`, by name.
fn scan_dir(dir: &Path, user: bool) -> Vec<PresetEntry> {
    let Ok(read) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut paths: Vec<PathBuf> = read.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| is_preset_file(p)).collect();
    paths.sort();
    paths
        .into_iter()
        .map(|path| {
            let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let (description, error, sets_transfer) = match preset::load(&path) {
                Ok(p) => (p.description, None, p.transfer != Transfer::default()),
                Err(e) => (None, Some(e.to_string()), false),
            };
            PresetEntry { path, name, description, error, user, sets_transfer }
        })
        .collect()
}

/// Whether `path` names a preset (`.toml`).
pub fn is_preset_file(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("toml"))
}

/// A file name for a preset called `name`: letters, digits, `-`, `_`, `.`
/// and spaces kept, anything else (`/` included) becomes `-`.
pub fn file_name_for(name: &str) -> Option<String> {
    let name = name.trim().trim_end_matches(".toml");
    let clean: String = name.chars().map(|c| if c.is_alphanumeric() || "-_. ".contains(c) { c } else { '-' }).collect();
    let clean = clean.trim_matches(['.', ' ']).to_owned();
    (!clean.is_empty()).then(|| format!("{clean}.toml"))
}

/// How a preset at `preset_path` names the volume `spec`: built-ins as they
/// are, a file inside the preset's folder relative to it, else absolute.
pub fn volume_for_preset(spec: &str, preset_path: &Path) -> String {
    if spec.starts_with("builtin:") {
        return spec.to_owned();
    }
    let volume = std::path::absolute(spec).unwrap_or_else(|_| PathBuf::from(spec));
    let dir = preset_path.parent().map(|d| std::path::absolute(d).unwrap_or_else(|_| d.to_path_buf()));
    match dir.as_deref().and_then(|d| volume.strip_prefix(d).ok()) {
        Some(relative) if !relative.as_os_str().is_empty() => relative.display().to_string(),
        _ => volume.display().to_string(),
    }
}

/// Whether two volume specs name the same file (one may be relative to the
/// current folder and the other absolute, as a saved preset writes it).
pub(in crate::app) fn same_file(a: &str, b: &str) -> bool {
    a == b || std::path::absolute(a).ok().zip(std::path::absolute(b).ok()).is_some_and(|(a, b)| a == b)
}

/// Whether two parameter sets give the same preset, the volume aside.
fn same_preset(a: &RenderParams, b: &RenderParams) -> bool {
    RenderParams { volume: None, ..a.clone() } == RenderParams { volume: None, ..b.clone() }
}

impl PresetState {
    pub fn new(user_dir: Option<PathBuf>) -> Self {
        let mut state = Self {
            project_dir: project_preset_dir(),
            user_dir,
            entries: Vec::new(),
            loaded: None,
            pending: None,
            error: None,
            status: None,
            asking_description: None,
            save_name: "my-preset".to_owned(),
            changed_on_disk: None,
            confirm_overwrite: None,
            watch: PresetWatch::default(),
        };
        state.rescan();
        state
    }

    /// Re-reads both folders.
    pub fn rescan(&mut self) {
        self.entries.clear();
        if let Some(dir) = &self.project_dir {
            self.entries.extend(scan_dir(dir, false));
        }
        if let Some(dir) = &self.user_dir {
            let project = self.project_dir.as_ref().and_then(|d| d.canonicalize().ok());
            if dir.canonicalize().ok().is_none_or(|d| Some(d) != project) {
                self.entries.extend(scan_dir(dir, true));
            }
        }
    }
}

/// Why a preset was not saved.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    /// Another program changed the loaded preset's file since it was loaded;
    /// the user is asked before it is overwritten.
    #[error("{} was changed on disk since it was loaded; reload it, or overwrite it", .0.display())]
    ChangedOnDisk(PathBuf),
    /// The parameters do not make a valid preset, or the file could not be written.
    #[error(transparent)]
    Preset(#[from] preset::PresetError),
    #[error("no user preset folder (HOME is not set)")]
    NoUserDir,
    #[error("give the preset a name")]
    NoName,
}

impl WorkbenchApp {
    /// Loads a preset file: all or nothing. An invalid file only shows its
    /// error; a preset naming another volume applies once that volume loaded.
    pub fn load_preset(&mut self, path: &Path) {
        self.presets.status = None;
        let params = match preset::load(path) {
            Ok(p) => p,
            Err(e) => {
                self.presets.error = Some(format!("Not loaded, nothing changed: {e}"));
                return;
            }
        };
        let volume = params.volume.as_ref().map(|v| crate::files::resolve_relative(v, Some(path)));
        // SPEC §8: its label volume is read with its volume, or alone when
        // the volume is the one shown; the preset applies once both arrived.
        let labels = params.label_volume.as_ref().map(|l| crate::files::resolve_relative(l, Some(path)));
        match volume {
            Some(v) if self.volumes.spec.as_deref() != Some(v.as_str()) => {
                self.presets.error = None;
                self.presets.pending = Some(PendingPreset { path: path.to_path_buf(), params, volume: v.clone() });
                self.open_volume_with_labels(v, labels);
            }
            _ => match labels {
                Some(l) if self.labels.spec.as_ref() != Some(&l) || self.label_volume().is_none() => {
                    self.presets.error = None;
                    let volume = self.volumes.spec.clone().unwrap_or_default();
                    self.start_labels(l, Some(PendingPreset { path: path.to_path_buf(), params, volume }), None);
                }
                Some(_) => {
                    // The same label volume: only the path's spelling may differ.
                    self.labels.param = params.label_volume.clone();
                    self.apply_preset(path, params);
                }
                None => {
                    if self.label_volume().is_some() {
                        self.clear_labels();
                    }
                    self.apply_preset(path, params);
                }
            },
        }
    }

    /// Applies a preset to the volume shown (the gallery's click): its
    /// parameters replace the current ones, but its own volume and label
    /// volume are not opened. All or nothing, one undo step, as [`Self::load_preset`].
    pub fn apply_preset_on_current_volume(&mut self, path: &Path) {
        self.presets.status = None;
        match preset::load(path) {
            Ok(params) => {
                let on_this_volume =
                    RenderParams { volume: self.params.volume.clone(), label_volume: self.params.label_volume.clone(), ..params };
                self.apply_preset(path, on_this_volume);
                // Its volume is not the one shown: the dirty marker compares the parameters only.
                if let Some(loaded) = &mut self.presets.loaded {
                    loaded.volume = None;
                }
            }
            Err(e) => self.presets.error = Some(format!("Not loaded, nothing changed: {e}")),
        }
    }

    /// Makes a loaded preset current.
    pub(in crate::app) fn apply_preset(&mut self, path: &Path, params: RenderParams) {
        self.params = params.clone();
        self.viewport.light_animation = None;
        self.presets.loaded = Some(LoadedPreset::new(path, params));
        self.presets.changed_on_disk = None;
        self.presets.pending = None;
        self.presets.error = None;
    }

    /// After a volume load: applies the preset that waited for it, or drops it
    /// (with the load error) when the volume failed.
    pub(in crate::app) fn finish_pending_preset(&mut self, spec: &str, error: Option<&str>) {
        let Some(pending) = self.presets.pending.take_if(|p| p.volume == spec) else { return };
        match error {
            None => self.apply_preset(&pending.path, pending.params),
            Some(e) => {
                self.presets.error = Some(format!("Not loaded, nothing changed: {}: its volume did not load: {e}", pending.path.display()));
            }
        }
    }

    /// The parameters as a preset saved at `path` writes them: with the current volume.
    pub fn preset_to_save(&self, path: &Path) -> RenderParams {
        let mut p = self.params.clone();
        p.volume = self.volumes.spec.as_deref().map(|spec| volume_for_preset(spec, path));
        p.label_volume = self.labels.spec.as_deref().map(|spec| volume_for_preset(spec, path));
        p
    }

    /// Saves the current parameters to `path` (atomically); the preset
    /// becomes the loaded one. When `path` is the loaded preset's file and
    /// another program changed it since, nothing is written: the user is
    /// asked first ([`Self::overwrite_preset`]).
    pub fn save_preset(&mut self, path: &Path) -> Result<(), SaveError> {
        if self.preset_changed_since_loaded(path) {
            let e = SaveError::ChangedOnDisk(path.to_path_buf());
            self.presets.error = Some(format!("Not saved: {e}"));
            self.presets.status = None;
            self.presets.confirm_overwrite = Some(path.to_path_buf());
            return Err(e);
        }
        self.overwrite_preset(path)
    }

    /// Saves to `path` whatever is on disk there now.
    pub fn overwrite_preset(&mut self, path: &Path) -> Result<(), SaveError> {
        self.presets.confirm_overwrite = None;
        let params = self.preset_to_save(path);
        let result = preset::from_toml_str(&preset::to_toml_string(&params), Some(path))
            .and_then(|_| {
                if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|source| preset::PresetError::Io {
                        path: dir.to_path_buf(),
                        action: "write",
                        source,
                    })?;
                }
                self.presets.watch.writing(path, || preset::save(path, &params))
            })
            .map_err(SaveError::from);
        match &result {
            Ok(()) => {
                self.params.volume = params.volume.clone();
                self.params.label_volume = params.label_volume.clone();
                self.labels.param = params.label_volume.clone();
                self.presets.loaded = Some(LoadedPreset::new(path, params));
                self.presets.changed_on_disk = None;
                self.presets.error = None;
                self.presets.status = Some(format!("saved {}", path.display()));
                self.presets.rescan();
            }
            Err(e) => {
                self.presets.error = Some(format!("Not saved: {e}"));
                self.presets.status = None;
            }
        }
        result
    }

    /// Where "Save to user presets" writes the preset named `save_name`.
    pub fn user_preset_path(&self) -> Result<PathBuf, SaveError> {
        let dir = self.presets.user_dir.clone().ok_or(SaveError::NoUserDir)?;
        let file = file_name_for(&self.presets.save_name).ok_or(SaveError::NoName)?;
        Ok(dir.join(file))
    }

    /// Whether the parameters (or the volume) differ from the loaded preset.
    pub fn preset_dirty(&self) -> bool {
        let Some(loaded) = &self.presets.loaded else { return false };
        let volume_differs = loaded.volume.as_ref().is_some_and(|v| !self.volumes.spec.as_deref().is_some_and(|spec| same_file(spec, v)));
        volume_differs || !same_preset(&self.params, &loaded.params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_become_safe_file_names() {
        assert_eq!(file_name_for("fast preview").as_deref(), Some("fast preview.toml"));
        assert_eq!(file_name_for("a/b.toml").as_deref(), Some("a-b.toml"));
        assert_eq!(file_name_for("../x").as_deref(), Some("-x.toml"));
        assert_eq!(file_name_for("  "), None);
    }

    #[test]
    fn volumes_are_relative_inside_the_preset_folder() {
        let dir = tempfile::tempdir().unwrap();
        let preset = dir.path().join("p.toml");
        assert_eq!(volume_for_preset("builtin:house64", &preset), "builtin:house64");
        let inside = dir.path().join("data/house64");
        assert_eq!(volume_for_preset(&inside.display().to_string(), &preset), Path::new("data/house64").display().to_string());
        let outside = volume_for_preset("/elsewhere/v.raw", &preset);
        assert_eq!(outside, "/elsewhere/v.raw");
        assert_eq!(crate::files::resolve_relative("data/house64", Some(&preset)), inside.display().to_string());
    }

    #[test]
    fn project_presets_are_listed_with_descriptions() {
        let state = PresetState::new(None);
        let names: Vec<_> = state.entries.iter().map(|e| e.name.as_str()).collect();
        for name in ["1-box", "5-shadows", "fast-preview", "high-quality"] {
            assert!(names.contains(&name), "{names:?}");
        }
        assert!(state.entries.iter().all(|e| e.error.is_none()), "every project preset loads");
        let fast = state.entries.iter().find(|e| e.name == "fast-preview").unwrap();
        assert!(fast.description.is_some());
    }
}
