//! `volwb`: the workbench with no subcommand, `render`, `bench` and `converge` otherwise.

use clap::Parser;
use volwb::cli::{Cli, Command, run_bench, run_converge, run_render};

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Some(Command::Render(args)) => run_render(args),
        Some(Command::Bench(args)) => run_bench(args),
        Some(Command::Converge(args)) => run_converge(args),
        None => {
            let mut options = volwb::app::AppOptions::default();
            if let Some(path) = &cli.preset {
                match volwb::preset::load(path) {
                    Ok(params) => {
                        if let Some(v) = &params.volume {
                            options.volume = volwb::cli::resolve_relative(v, Some(path));
                        }
                        options.params = params;
                        options.preset_path = Some(path.clone());
                    }
                    Err(err) => {
                        eprintln!("volwb: {err}");
                        std::process::exit(2);
                    }
                }
            }
            if let Some(volume) = &cli.volume {
                options.volume = volume.clone();
            }
            for path in cli.compare_presets.iter().take(volwb::app::compare::MAX_VIEWS - 1) {
                match volwb::preset::load(path) {
                    Ok(p) => options.view_overrides.push(volwb::app::compare::Overrides::from_difference(&options.params, &p)),
                    Err(err) => {
                        eprintln!("volwb: {err}");
                        std::process::exit(2);
                    }
                }
            }
            let default_layout = (!options.view_overrides.is_empty()).then(|| (options.view_overrides.len() + 1).to_string());
            if let Some(name) = cli.compare.as_ref().or(default_layout.as_ref()) {
                match volwb::app::compare::Layout::from_name(name) {
                    Some(layout) => options.compare = Some(layout),
                    None => {
                        eprintln!("volwb: --compare {name}: expected one of 2, 3, 4, grid, split, diff");
                        std::process::exit(2);
                    }
                }
            }
            if let Err(err) = volwb::app::run(options) {
                eprintln!("volwb: could not open the workbench window: {err}");
                std::process::exit(1);
            }
            return;
        }
    };
    if let Err(err) = result {
        eprintln!("volwb: {err}");
        std::process::exit(err.exit_code());
    }
}
