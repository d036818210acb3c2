//! `volwb`: the workbench with no subcommand, `render` and `bench` otherwise.

use clap::Parser;
use volwb::cli::{Cli, Command, run_bench, run_render};

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Some(Command::Render(args)) => run_render(args),
        Some(Command::Bench(args)) => run_bench(args),
        None => {
            eprintln!("volwb: the workbench is not built yet; use `volwb render` or `volwb bench` (see --help)");
            std::process::exit(2);
        }
    };
    if let Err(err) = result {
        eprintln!("volwb: {err}");
        std::process::exit(err.exit_code());
    }
}
