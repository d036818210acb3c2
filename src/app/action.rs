//! What the panels ask of the app. A panel draws from the state it is lent
//! (the parameters, its own state, a borrowed context) and returns the
//! [`Action`]s its widgets asked for instead of changing the app itself;
//! [`WorkbenchApp::apply`] carries every action out, in one place, right
//! after the panel that asked (so the rest of the frame sees the result, as
//! it did when the panel acted itself). The lenders are
//! [`crate::app::panels::controls`] (the side panel) and the frame
//! ([`crate::app::frame`]: the toolbar and the windows).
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
    /// Apply a preset's parameters to the volume shown (the gallery's click).
    ApplyPreset(PathBuf),
    /// Write the PNG the Export section describes (off the UI thread).
    ExportPng,
    /// Start a step-convergence sweep of the views shown.
    RunConvergence,
    /// Load the loaded preset's file again after another program changed it.
    ReloadChangedPreset,
    /// Keep the parameters despite that change; a later Save asks first.
    KeepMyPreset,
    /// Save the preset to this file over what another program wrote there.
    OverwritePreset(PathBuf),
    /// Save the preset to this file (a failure shows in the Presets section).
    SavePreset(PathBuf),
    /// Save the preset into the user's folder under the typed name.
    SaveToUserPresets,
    /// Drop the overwrite question: nothing is saved.
    CancelOverwrite,
    /// Show frame `k` of a 4D volume (`params.time`).
    SetFrame(u32),
    /// Back to before the last parameter change.
    Undo,
    /// The change the last undo took back.
    Redo,
    /// Read a label volume for the volume shown (SPEC §8).
    OpenLabels(String),
    /// Take the label volume away.
    ClearLabels,
    /// Open (`true`) or close a window or side view.
    ShowWindow(Window, bool),
    /// Compare view `view` overrides the shared parameters where the preset
    /// at `path` differs from them (an error shows in the Presets section).
    OverridesFromPreset { view: usize, path: PathBuf },
}

/// The windows and side views the toolbar opens.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Window {
    /// The ray inspector (I).
    Inspector,
    /// The slice views.
    Slices,
    /// Step convergence.
    Convergence,
    /// The preset gallery.
    Gallery,
}

impl WorkbenchApp {
    /// Carries out `action`.
    pub fn apply(&mut self, action: Action) {
        match action {
            Action::OpenVolume(spec) => self.open_volume(spec),
            Action::LoadPreset(path) => self.load_preset(&path),
            Action::ApplyPreset(path) => self.apply_preset_on_current_volume(&path),
            Action::RunConvergence => self.run_convergence(),
            Action::ExportPng => self.export_png(),
            Action::ReloadChangedPreset => self.reload_changed_preset(),
            Action::KeepMyPreset => self.keep_my_preset(),
            // A failure shows in the Presets section (`presets.error`).
            Action::OverwritePreset(path) => {
                let _ = self.overwrite_preset(&path);
            }
            Action::SavePreset(path) => {
                let _ = self.save_preset(&path);
            }
            Action::SaveToUserPresets => match self.user_preset_path() {
                Ok(path) => {
                    let _ = self.save_preset(&path);
                }
                Err(e) => self.presets.error = Some(e.to_string()),
            },
            Action::CancelOverwrite => self.presets.confirm_overwrite = None,
            Action::SetFrame(k) => self.params.time = k,
            Action::Undo => self.undo(),
            Action::Redo => self.redo(),
            Action::OpenLabels(spec) => self.open_labels(spec),
            Action::ClearLabels => self.clear_labels(),
            Action::ShowWindow(window, open) => match window {
                Window::Inspector => self.inspector.open = open,
                Window::Slices => self.slices.open = open,
                Window::Convergence => self.convergence.open = open,
                Window::Gallery => self.gallery.open = open,
            },
            Action::OverridesFromPreset { view, path } => match crate::preset::load(&path) {
                Ok(p) => self.compare.settings.views[view].overrides = crate::app::compare::Overrides::from_difference(&self.params, &p),
                Err(e) => self.presets.error = Some(format!("Not loaded, nothing changed: {e}")),
            },
        }
    }

    /// Carries out the action a panel returned, if any.
    pub fn apply_some(&mut self, action: Option<Action>) {
        if let Some(action) = action {
            self.apply(action);
        }
    }

    /// Carries out the actions a panel returned, in order.
    pub fn apply_all(&mut self, actions: impl IntoIterator<Item = Action>) {
        for action in actions {
            self.apply(action);
        }
    }
}
