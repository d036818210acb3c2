//! Carries out the [`Action`]s the panels return, in one place: the one
//! module that reaches into every feature's state (see [`crate::app::action`]).

use crate::app::WorkbenchApp;
use crate::app::action::{Action, Window};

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
