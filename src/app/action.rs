//! What the panels ask of the app. A converted panel draws from the state it
//! is lent and returns the [`Action`] its widgets asked for instead of
//! changing the app itself; [`WorkbenchApp::apply`] carries every action out,
//! in one place, right after the panel that asked (so the rest of the frame
//! sees the result, as it did when the panel acted itself).
//!
//! An action needs no bookkeeping of its own: the undo step and the preset's
//! dirty marker follow from the state the frame ends with
//! ([`crate::app::history`], [`WorkbenchApp::preset_dirty`]), and egui draws
//! again after the input that asked.

use std::path::PathBuf;

use crate::app::WorkbenchApp;

/// A change a panel asks for.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Open a volume: a file, `builtin:house<N>`, or a `.toml` preset with its volume.
    OpenVolume(String),
    /// Load a preset file (all or nothing).
    LoadPreset(PathBuf),
    /// Load the loaded preset's file again after another program changed it.
    ReloadChangedPreset,
    /// Keep the parameters despite that change; a later Save asks first.
    KeepMyPreset,
    /// Save the preset to this file over what another program wrote there.
    OverwritePreset(PathBuf),
    /// Drop the overwrite question: nothing is saved.
    CancelOverwrite,
    /// Show frame `k` of a 4D volume (`params.time`).
    SetFrame(u32),
    /// Back to before the last parameter change.
    Undo,
    /// The change the last undo took back.
    Redo,
}

impl WorkbenchApp {
    /// Carries out `action`.
    pub fn apply(&mut self, action: Action) {
        match action {
            Action::OpenVolume(spec) => self.open_volume(spec),
            Action::LoadPreset(path) => self.load_preset(&path),
            Action::ReloadChangedPreset => self.reload_changed_preset(),
            Action::KeepMyPreset => self.keep_my_preset(),
            // A failure shows in the Presets section (`presets.error`).
            Action::OverwritePreset(path) => {
                let _ = self.overwrite_preset(&path);
            }
            Action::CancelOverwrite => self.presets.confirm_overwrite = None,
            Action::SetFrame(k) => self.params.time = k,
            Action::Undo => self.undo(),
            Action::Redo => self.redo(),
        }
    }

    /// Carries out the action a panel returned, if any.
    pub fn apply_some(&mut self, action: Option<Action>) {
        if let Some(action) = action {
            self.apply(action);
        }
    }
}
