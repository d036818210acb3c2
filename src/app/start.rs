//! How the workbench starts from the command line: `volwb [VOLUME]
//! [--preset P] [--compare L] [--compare-preset P]...`. A `.toml` given as
//! the volume is opened as a preset (with its volume), as a dropped one is.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Instant;

use crate::files::resolve_relative;
use crate::text::one_line;

use crate::app::compare::{Layout, Overrides};
use crate::app::view::MAX_VIEWS;
use crate::app::volumes::loader::Preload;
use crate::app::{AppOptions, presets};

/// The workbench's command-line arguments. The CLI module parses them and
/// converts its `Cli` into these, so the app does not depend on it.
#[derive(Clone, Debug, Default)]
pub struct StartArgs {
    /// A volume file or builtin:house<N>, or a preset `.toml`.
    pub volume: Option<String>,
    pub preset: Option<PathBuf>,
    /// The compare layout's name (2, 3, 4, grid, split, diff).
    pub compare: Option<String>,
    /// Presets whose overrides views B, C, D take.
    pub compare_presets: Vec<PathBuf>,
    /// A label volume (SPEC §8), in place of the preset's `label_volume`.
    pub labels: Option<String>,
    /// `--series N|UID`: the series of a DICOM folder to open.
    pub series: Option<String>,
}

/// Why the workbench's arguments cannot start it as asked: each a one-line
/// message. A file the arguments name that is missing or bad opens the
/// window anyway, with the message over the view and the default volume
/// ([`StartError::opens_the_window`]), as a volume that fails to load does;
/// a malformed command line exits with code 2.
#[derive(thiserror::Error, Debug)]
pub enum StartError {
    #[error("{0} is a preset, not a volume: give one preset with --preset, and a volume file or builtin:house<N>")]
    TwoPresets(String),
    #[error(transparent)]
    Preset(#[from] crate::preset::PresetError),
    #[error("{}: no such file or folder{}", .0, subcommand_hint(.0))]
    NoVolume(String),
    #[error("--labels {0}: no such file or folder")]
    NoLabels(String),
    #[error("--compare {0}: expected one of 2, 3, 4, grid, split, diff")]
    BadLayout(String),
    /// `--series` names no series of the folder (the message lists them), or the volume is not DICOM.
    #[error(transparent)]
    Series(#[from] crate::volume::formats::FormatError),
}

/// For a missing volume named like a word (`volwb rendr`): the subcommands
/// it may have meant; nothing for a path.
fn subcommand_hint(volume: &str) -> &'static str {
    if volume.contains(['/', '\\', '.']) { "" } else { " (the subcommands are render, bench and converge)" }
}

impl StartError {
    /// Whether the window opens with this failure shown (a file's), rather
    /// than `main` exiting with it (a command line that means nothing).
    pub fn opens_the_window(&self) -> bool {
        matches!(self, Self::NoVolume(_) | Self::Preset(_) | Self::NoLabels(_) | Self::Series(_))
    }
}

/// The options the arguments ask for (a parsed `&Cli` converts into
/// [`StartArgs`]): with a file's failure in `start_error` and the default
/// volume, or the one-line error to exit with (code 2).
pub fn options_from_cli(args: impl Into<StartArgs>) -> Result<AppOptions, StartError> {
    process_clock();
    let mut options = match options_as_asked(args.into()) {
        Err(error) if error.opens_the_window() => {
            AppOptions { start_error: Some(one_line(&error.to_string())), fit_new_volumes: true, ..AppOptions::default() }
        }
        other => other?,
    };
    preload(&mut options);
    Ok(options)
}

/// Starts `options`' volume loading now, while the window and its device
/// start (issue 28): the app takes the load over ([`AppOptions::preload`]).
fn preload(options: &mut AppOptions) {
    let labels = options.params.label_volume.as_ref().map(|l| resolve_relative(l, options.preset_path.as_deref()));
    // As `WorkbenchApp::fit_for` asks of the first volume: the start-up
    // preset's keeps the preset's parameters.
    let fit = (options.fit_new_volumes && options.preset_path.is_none())
        .then(|| (options.params.clone(), crate::app::viewport::ViewportState::new(options.tiling).aspect));
    options.preload = Preload::start(&options.volume, labels, fit);
}

/// The clock of the process's start (first read when the command line is
/// parsed, a few ms after it starts): the start-up load's image times count from it.
pub fn process_clock() -> Instant {
    static START: OnceLock<Instant> = OnceLock::new();
    *START.get_or_init(Instant::now)
}

/// With `VOLWB_LOAD_TIMES` set, prints "volwb: 1.234 s  WHAT" on stderr:
/// when each step of the start-up happened, from [`process_clock`]
/// (docs/PERFORMANCE.md, "A first image while a large file loads").
pub fn mark(what: &str) {
    if load_times_on() {
        eprintln!("volwb: {:7.3} s  {what}", process_clock().elapsed().as_secs_f64());
    }
}

/// Whether `VOLWB_LOAD_TIMES` asks for the start-up's times (read once).
pub fn load_times_on() -> bool {
    static ON: OnceLock<bool> = OnceLock::new();
    *ON.get_or_init(|| std::env::var_os(crate::app::volumes::preview::LOAD_TIMES_VAR).is_some())
}

/// [`options_from_cli`] with every failure an error.
fn options_as_asked(args: StartArgs) -> Result<AppOptions, StartError> {
    let mut options = AppOptions::default();
    let mut volume = args.volume.clone();
    let mut preset_path = args.preset.clone();
    if let Some(v) = volume.as_deref()
        && presets::is_preset_file(Path::new(v))
    {
        if preset_path.is_some() {
            return Err(StartError::TwoPresets(v.to_owned()));
        }
        preset_path = Some(v.into());
        volume = None;
    }
    if let Some(path) = &preset_path {
        let params = crate::preset::load(path)?;
        if let Some(v) = &params.volume {
            options.volume = resolve_relative(v, Some(path));
        }
        options.params = params;
        options.preset_path = Some(path.clone());
    }
    if let Some(v) = volume {
        // A mistyped subcommand lands here too (`volwb rendr ...`).
        if !v.starts_with("builtin:") && !Path::new(&v).exists() {
            return Err(StartError::NoVolume(one_line(&v)));
        }
        options.volume = v;
    }
    if let Some(choice) = &args.series {
        // The series is opened by its first file, so the recent list and a reload keep it.
        let chosen = crate::volume::formats::dicom::choose_series(Path::new(&options.volume), choice)?;
        options.volume = chosen.first_file.display().to_string();
    }
    if let Some(labels) = &args.labels {
        let path = Path::new(labels);
        if !path.exists() {
            return Err(StartError::NoLabels(one_line(labels)));
        }
        // Absolute, so that a preset's folder does not move it.
        let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
        options.params.label_volume = Some(absolute.display().to_string());
    }
    // A volume opened without a preset starts from parameters fitted to it
    // (a scalar volume) or a camera that frames it (RGBA); the start-up
    // preset's own volume keeps the preset's (`volumes::open`).
    options.fit_new_volumes = true;
    for path in args.compare_presets.iter().take(MAX_VIEWS - 1) {
        let p = crate::preset::load(path)?;
        options.view_overrides.push(Overrides::from_difference(&options.params, &p));
    }
    let default_layout = (!options.view_overrides.is_empty()).then(|| (options.view_overrides.len() + 1).to_string());
    if let Some(name) = args.compare.as_ref().or(default_layout.as_ref()) {
        match Layout::from_name(name) {
            Some(layout) => options.compare = Some(layout),
            None => return Err(StartError::BadLayout(name.clone())),
        }
    }
    Ok(options)
}

/// Whether a window can be opened: on Linux and the BSDs, winit needs an X
/// display or a Wayland socket (elsewhere there always is one).
pub fn has_display() -> bool {
    if !cfg!(all(unix, not(target_os = "macos"))) {
        return true;
    }
    ["DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"].iter().any(|name| std::env::var_os(name).is_some_and(|v| !v.is_empty()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn volume(v: &str) -> StartArgs {
        StartArgs { volume: Some(v.to_owned()), ..StartArgs::default() }
    }

    #[test]
    fn a_toml_volume_opens_as_a_preset() {
        let preset = concat!(env!("CARGO_MANIFEST_DIR"), "/presets/5-shadows.toml");
        let options = options_from_cli(volume(preset)).unwrap();
        assert_eq!(options.preset_path.as_deref(), Some(Path::new(preset)));
        assert_eq!(options.params.stage, crate::params::Stage::Shadows);
        let err = options_from_cli(StartArgs { preset: Some(preset.into()), ..volume(preset) }).unwrap_err().to_string();
        assert!(err.contains("is a preset") && err.contains("--preset"), "{err}");
        let options = options_from_cli(volume("builtin:house64")).unwrap();
        assert_eq!((options.volume.as_str(), options.preset_path, options.fit_new_volumes), ("builtin:house64", None, true));
        let with_preset = options_from_cli(volume(preset)).unwrap();
        assert!(with_preset.fit_new_volumes && with_preset.preset_path.is_some(), "volumes opened later are fitted");
    }

    #[test]
    fn a_volume_that_is_not_there_opens_the_window_with_its_error() {
        // A mistyped subcommand lands here as a volume, and is named so.
        let options = options_from_cli(volume("rendr")).unwrap();
        let err = options.start_error.expect("the failure is shown");
        assert!(err.contains("rendr: no such file") && err.contains("render, bench and converge"), "{err}");
        assert_eq!(options.volume, crate::app::DEFAULT_VOLUME, "the default volume opens instead");
        // A preset that does not parse, likewise; two presets mean nothing and exit.
        let dir = tempfile::tempdir().unwrap();
        let bad = dir.path().join("bad.toml");
        std::fs::write(&bad, "steps = \"many\"").unwrap();
        let err = options_from_cli(StartArgs { preset: Some(bad.clone()), ..StartArgs::default() }).unwrap().start_error.unwrap();
        assert!(err.contains("bad.toml") && err.contains("steps"), "{err}");
        let two = StartArgs { preset: Some(bad.clone()), volume: Some(bad.display().to_string()), ..StartArgs::default() };
        assert!(matches!(options_from_cli(two), Err(StartError::TwoPresets(_))));
        let data = concat!(env!("CARGO_MANIFEST_DIR"), "/data/house64");
        assert_eq!(options_from_cli(volume(data)).unwrap().volume, data);
    }

    #[test]
    fn labels_from_the_command_line_win_over_the_preset() {
        let head = concat!(env!("CARGO_MANIFEST_DIR"), "/data/scalar/headsq/quarter.nhdr");
        let labels = concat!(env!("CARGO_MANIFEST_DIR"), "/data/scalar/headsq_labels.nii.gz");
        let options = options_from_cli(StartArgs { labels: Some(labels.into()), ..volume(head) }).unwrap();
        assert_eq!(options.params.label_volume.as_deref(), Some(labels));
        let options = options_from_cli(StartArgs { labels: Some("no-such-labels.nii".into()), ..volume(head) }).unwrap();
        let err = options.start_error.expect("the failure is shown");
        assert!(err.starts_with("--labels no-such-labels.nii: no such file"), "{err}");
    }
}
