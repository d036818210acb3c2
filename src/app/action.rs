//! What the panels ask of the app. A panel draws from the state it is lent
//! (the parameters, its own state, a borrowed context) and returns the
//! [`Action`]s its widgets asked for instead of changing the app itself;
//! [`crate::app::WorkbenchApp::apply`] (in [`crate::app::apply`]) carries
//! every action out, in one place, right
//! after the panel that asked (so the rest of the frame sees the result, as
//! it did when the panel acted itself). The lenders are
//! [`crate::app::panels::controls`] (the side panel) and the frame
//! ([`crate::app::frame`]: the toolbar and the windows).
//!
//! An action needs no bookkeeping of its own: the undo step and the preset's
//! dirty marker follow from the state the frame ends with
//! ([`crate::app::history`], [`crate::app::WorkbenchApp::preset_dirty`]), and
//! egui draws again after the input that asked.
//!
//! This module holds only the vocabulary, so that every panel can name an
//! action without the actions' module depending on the panels.

use std::path::PathBuf;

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
