//! How the workbench starts from the command line: `volwb [VOLUME]
//! [--preset P] [--compare L] [--compare-preset P]...`. A `.toml` given as
//! the volume is opened as a preset (with its volume), as a dropped one is.

use std::path::Path;

use crate::cli::Cli;

use super::compare::{Layout, MAX_VIEWS, Overrides};
use super::{AppOptions, presets};

/// The options `cli` asks for, or the one-line error to exit with (code 2).
pub fn options_from_cli(cli: &Cli) -> Result<AppOptions, String> {
    let mut options = AppOptions::default();
    let mut volume = cli.volume.clone();
    let mut preset_path = cli.preset.clone();
    if let Some(v) = volume.as_deref()
        && presets::is_preset_file(Path::new(v))
    {
        if preset_path.is_some() {
            return Err(format!("{v} is a preset, not a volume: give one preset with --preset, and a volume file or builtin:house<N>"));
        }
        preset_path = Some(v.into());
        volume = None;
    }
    if let Some(path) = &preset_path {
        let params = crate::preset::load(path).map_err(|e| e.to_string())?;
        if let Some(v) = &params.volume {
            options.volume = crate::cli::resolve_relative(v, Some(path));
        }
        options.params = params;
        options.preset_path = Some(path.clone());
    }
    if let Some(v) = volume {
        options.volume = v;
    }
    for path in cli.compare_presets.iter().take(MAX_VIEWS - 1) {
        let p = crate::preset::load(path).map_err(|e| e.to_string())?;
        options.view_overrides.push(Overrides::from_difference(&options.params, &p));
    }
    let default_layout = (!options.view_overrides.is_empty()).then(|| (options.view_overrides.len() + 1).to_string());
    if let Some(name) = cli.compare.as_ref().or(default_layout.as_ref()) {
        match Layout::from_name(name) {
            Some(layout) => options.compare = Some(layout),
            None => return Err(format!("--compare {name}: expected one of 2, 3, 4, grid, split, diff")),
        }
    }
    Ok(options)
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[test]
    fn a_toml_volume_opens_as_a_preset() {
        let preset = concat!(env!("CARGO_MANIFEST_DIR"), "/presets/5-shadows.toml");
        let options = options_from_cli(&Cli::parse_from(["volwb", preset])).unwrap();
        assert_eq!(options.preset_path.as_deref(), Some(Path::new(preset)));
        assert_eq!(options.params.stage, crate::params::Stage::Shadows);
        let err = options_from_cli(&Cli::parse_from(["volwb", "--preset", preset, preset])).unwrap_err();
        assert!(err.contains("is a preset") && err.contains("--preset"), "{err}");
        let options = options_from_cli(&Cli::parse_from(["volwb", "builtin:house64"])).unwrap();
        assert_eq!((options.volume.as_str(), options.preset_path), ("builtin:house64", None));
    }
}
