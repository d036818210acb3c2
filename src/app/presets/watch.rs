//! Notices when another program changes the loaded preset's file while it is
//! open: the workbench offers to reload it, and never overwrites it silently
//! (Save asks first). A watcher thread looks at the file (metadata only) twice
//! a second and wakes the UI only when it changed, so an idle window stays idle.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, SystemTime};

use crate::preset;

use crate::app::WorkbenchApp;
use crate::app::action::Action;
use crate::app::presets::PresetState;

/// What a file looked like on disk: enough to tell that it was rewritten.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DiskStamp {
    modified: Option<SystemTime>,
    len: u64,
    /// The file's inode where there is one: an atomic save (a new file renamed
    /// over the old) changes it even within one tick of a coarse clock.
    inode: u64,
}

impl DiskStamp {
    /// The file's stamp now; `None` when it is not there.
    pub fn of(path: &Path) -> Option<Self> {
        let meta = std::fs::metadata(path).ok()?;
        #[cfg(unix)]
        let inode = std::os::unix::fs::MetadataExt::ino(&meta);
        #[cfg(not(unix))]
        let inode = 0;
        Some(Self { modified: meta.modified().ok(), len: meta.len(), inode })
    }
}

/// How the loaded preset's file changed.
#[derive(Clone, Debug)]
pub enum DiskChange {
    /// Rewritten with other parameters.
    Rewritten,
    /// Rewritten, and no longer loads: why.
    Unloadable(String),
    Deleted,
}

/// A change to the loaded preset's file, waiting for the user's answer.
#[derive(Clone, Debug)]
pub struct ChangedOnDisk {
    pub path: PathBuf,
    pub change: DiskChange,
}

#[derive(Debug)]
pub struct PresetWatch {
    /// Time between looks at the file.
    pub interval: Duration,
    /// The stamp of a change already offered (answered or not), so it is
    /// offered once.
    offered: Option<Option<DiskStamp>>,
    watcher: Option<FileWatcher>,
}

impl Default for PresetWatch {
    fn default() -> Self {
        Self { interval: Duration::from_millis(500), offered: None, watcher: None }
    }
}

/// A thread that looks at one file every `interval` and, when its stamp
/// changes to one the app did not write itself, raises `changed` and asks
/// the UI for a frame. It ends when this is dropped.
#[derive(Debug)]
struct FileWatcher {
    path: PathBuf,
    changed: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    /// The stamp of the app's own last write ([`PresetWatch::writing`]),
    /// held while it writes so the thread never looks in between.
    own_write: Arc<Mutex<Option<DiskStamp>>>,
}

impl FileWatcher {
    fn spawn(path: PathBuf, seen: Option<DiskStamp>, interval: Duration, ctx: egui::Context) -> Self {
        let (changed, stop) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false)));
        let own_write = Arc::new(Mutex::new(seen));
        let (thread_path, thread_changed, thread_stop, thread_own) = (path.clone(), changed.clone(), stop.clone(), own_write.clone());
        let spawned = std::thread::Builder::new().name("preset watch".to_owned()).spawn(move || {
            let mut last = seen;
            while !thread_stop.load(Ordering::Relaxed) {
                std::thread::sleep(interval.max(Duration::from_millis(5)));
                let own = thread_own.lock().unwrap_or_else(PoisonError::into_inner);
                let now = DiskStamp::of(&thread_path);
                if now != last && now != *own {
                    thread_changed.store(true, Ordering::Relaxed);
                    ctx.request_repaint();
                }
                last = now;
            }
        });
        if spawned.is_err() {
            // No thread: the file is not watched, and nothing else changes.
            eprintln!("volwb: could not start the preset watch thread");
        }
        Self { path, changed, stop, own_write }
    }
}

impl PresetWatch {
    /// Runs `write`, the app's own write of `path`, so that the watcher of
    /// that file does not take it for another program's change (no wake-up
    /// and no second read of the file for it).
    pub fn writing<T>(&self, path: &Path, write: impl FnOnce() -> T) -> T {
        let Some(watcher) = self.watcher.as_ref().filter(|w| w.path == path) else {
            return write();
        };
        let mut own = watcher.own_write.lock().unwrap_or_else(PoisonError::into_inner);
        let result = write();
        *own = DiskStamp::of(path);
        result
    }
}

impl Drop for FileWatcher {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

impl WorkbenchApp {
    /// Keeps a watcher on the loaded preset's file; once it saw a change, a
    /// change by another program is offered for reload. True when one was found.
    pub fn check_preset_on_disk(&mut self, ctx: &egui::Context) -> bool {
        let Some(loaded) = &self.presets.loaded else {
            self.presets.watch.watcher = None;
            return false;
        };
        let watch = &mut self.presets.watch;
        if watch.watcher.as_ref().is_none_or(|w| w.path != loaded.path) {
            watch.watcher = Some(FileWatcher::spawn(loaded.path.clone(), loaded.disk, watch.interval, ctx.clone()));
        }
        if !watch.watcher.as_ref().is_some_and(|w| w.changed.swap(false, Ordering::Relaxed)) {
            return false;
        }
        let now = DiskStamp::of(&loaded.path);
        if now == loaded.disk || self.presets.watch.offered == Some(now) {
            return false;
        }
        let path = loaded.path.clone();
        let change = match now {
            None => DiskChange::Deleted,
            Some(_) => match preset::load(&path) {
                // Touched or rewritten with the same parameters: nothing to offer.
                Ok(params) if params == loaded.params => {
                    if let Some(loaded) = &mut self.presets.loaded {
                        loaded.disk = now;
                    }
                    return false;
                }
                Ok(_) => DiskChange::Rewritten,
                Err(e) => DiskChange::Unloadable(e.to_string()),
            },
        };
        self.presets.watch.offered = Some(now);
        self.presets.changed_on_disk = Some(ChangedOnDisk { path, change });
        true
    }

    /// Loads the changed file (as any preset load: all or nothing).
    pub fn reload_changed_preset(&mut self) {
        if let Some(changed) = self.presets.changed_on_disk.take() {
            self.presets.confirm_overwrite = None;
            self.load_preset(&changed.path);
        }
    }

    /// Keeps the parameters as they are; a later Save asks before it
    /// overwrites the changed file.
    pub fn keep_my_preset(&mut self) {
        self.presets.changed_on_disk = None;
    }

    /// Whether `path` is the loaded preset's file and another program changed
    /// it since it was loaded or saved.
    pub fn preset_changed_since_loaded(&self, path: &Path) -> bool {
        self.presets.loaded.as_ref().is_some_and(|l| l.path == path && DiskStamp::of(path) != l.disk)
    }
}

/// The banner over the Presets section while a change waits for an answer,
/// and the overwrite question of a Save that met one; the answer given.
pub fn banner(presets: &PresetState, ui: &mut egui::Ui) -> Option<Action> {
    let mut action = None;
    if let Some(changed) = &presets.changed_on_disk {
        let name = changed.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let warn = ui.visuals().warn_fg_color;
        egui::Frame::group(ui.style()).show(ui, |ui| {
            let (text, loads) = match &changed.change {
                DiskChange::Rewritten => (format!("{name} was changed on disk by another program."), true),
                DiskChange::Unloadable(e) => (format!("{name} was changed on disk and no longer loads: {e}"), false),
                DiskChange::Deleted => (format!("{name} was deleted on disk; Save writes it again."), false),
            };
            ui.add(egui::Label::new(egui::RichText::new(text).color(warn)).wrap());
            ui.horizontal(|ui| {
                if loads && ui.button("Reload from disk").on_hover_text("Load the file's new parameters").clicked() {
                    action = Some(Action::ReloadChangedPreset);
                }
                if ui.button("Keep mine").on_hover_text("Keep the parameters as they are; Save will ask before overwriting").clicked() {
                    action = Some(Action::KeepMyPreset);
                }
            });
        });
    }
    if let Some(path) = &presets.confirm_overwrite {
        ui.horizontal_wrapped(|ui| {
            ui.label(format!("{} changed on disk since it was loaded.", path.display()));
            if ui.button("Overwrite it").clicked() {
                action = Some(Action::OverwritePreset(path.clone()));
            }
            if ui.button("Don't save").clicked() {
                action = Some(Action::CancelOverwrite);
            }
        });
    }
    action
}
