//! `volwb`: the workbench with no subcommand, `render`, `bench` and `converge` otherwise.

use volwb::cli::{Cli, Command, run_bench, run_converge, run_render};
use volwb::text::one_line;

fn main() {
    // Before any thread or wgpu call: Mesa wants a private XDG_RUNTIME_DIR.
    volwb::files::ensure_private_runtime_dir();
    let cli = Cli::parse_ordered();
    let result = match &cli.command {
        Some(Command::Render(args)) => run_render(args),
        Some(Command::Bench(args)) => run_bench(args),
        Some(Command::Converge(args)) => run_converge(args),
        None => {
            let options = match volwb::app::start::options_from_cli(&cli) {
                Ok(options) => options,
                Err(err) => {
                    eprintln!("volwb: {}", one_line(&err.to_string()));
                    std::process::exit(2);
                }
            };
            if !volwb::app::start::has_display() {
                eprintln!(
                    "volwb: no display to open the workbench on (DISPLAY, WAYLAND_DISPLAY and WAYLAND_SOCKET are unset): \
                     use xvfb-run -a volwb, or volwb render for one frame without a display"
                );
                std::process::exit(1);
            }
            if let Err(err) = volwb::app::device::run(options) {
                eprintln!("volwb: could not open the workbench window: {err}");
                std::process::exit(1);
            }
            return;
        }
    };
    if let Err(err) = result {
        // One line whatever a quoted key, value or path holds (SPEC §5).
        eprintln!("volwb: {}", one_line(&err.to_string()));
        std::process::exit(err.exit_code());
    }
}
