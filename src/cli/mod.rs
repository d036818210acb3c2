//! `volwb render`, `volwb bench` (SPEC §5) and `volwb converge`: the arguments,
//! the calls into the library ([`crate::bench`], [`crate::render`],
//! [`crate::reference`]) and what is printed. Bad input is a [`CliError`] whose
//! one-line message names the file or key; `main` maps it to exit code 2.
//!
//! This file holds the arguments and the errors; `frame` the volume a command
//! renders, and `render_cmd`, `bench_cmd` and `converge_cmd` each command's run.

use std::path::PathBuf;
use std::sync::Arc;

use clap::{Args, Parser, Subcommand};

use crate::accumulate;
use crate::app::start::StartArgs;
use crate::bench::converge::{self, SweepError, SweepParam};
use crate::bench::{self, BenchCase, BenchRecord, CaseError, CaseLists, ConvergeRecord, VaryAxis};
use crate::cut::labels::{LabelError, LabelVolume};
use crate::files::{WriteImageError, resolve_relative, write_apng_atomically, write_png_atomically};
use crate::params::{Mode, RenderParams, Skipping, Stage};
use crate::preset::{self, PresetError};
use crate::reference;
use crate::render::context::backend_name;
use crate::render::{OffscreenRenderer, RenderError};
use crate::text::one_line;
use crate::volume::formats::{LoadLimits, dims_problem};
use crate::volume::load::VolumeError;
use crate::volume::mips::MipChain;
use crate::volume::stream::{STREAM_LIMITS, ZarrPlanes};
use crate::volume::{Volume, VoxelData, load};

mod bench_cmd;
mod converge_cmd;
mod frame;
mod render_cmd;

pub use bench_cmd::run_bench;
pub use converge_cmd::run_converge;
use frame::*;
pub use frame::{ResolvedFrame, load_volume};
pub use render_cmd::{parse_frame_range, run_render};

#[derive(Parser, Debug)]
#[command(name = "volwb", version, about = "GPU volume-raymarching tuning workbench")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Volume to open in the workbench (a file or builtin:house<N>).
    pub volume: Option<String>,
    /// Preset to start the workbench with.
    #[arg(long)]
    pub preset: Option<PathBuf>,
    /// Start the workbench in compare mode: 2, 3, 4 (side by side), grid, split or diff.
    #[arg(long, value_name = "LAYOUT", num_args = 0..=1, default_missing_value = "2")]
    pub compare: Option<String>,
    /// In compare mode, give views B, C, D the overrides of these presets (repeatable).
    #[arg(long = "compare-preset", value_name = "PRESET")]
    pub compare_presets: Vec<PathBuf>,
    /// A label volume (SPEC §8) for the workbench's volume; wins over the preset's `label_volume`.
    #[arg(long, value_name = "FILE")]
    pub labels: Option<String>,
    /// The series of a DICOM folder to open, by number (from 1) or SeriesInstanceUID.
    #[arg(long, value_name = "N|UID")]
    pub series: Option<String>,
}

impl Cli {
    /// Parses the process's arguments (exits on a usage error, as clap does),
    /// keeping the order of `--stage` among the `--set`s.
    pub fn parse_ordered() -> Cli {
        let matches = <Cli as clap::CommandFactory>::command().try_get_matches().unwrap_or_else(|e| exit_on_usage_error(e));
        let mut cli = <Cli as clap::FromArgMatches>::from_arg_matches(&matches).unwrap_or_else(|e| exit_on_usage_error(e));
        if let (Some(command), Some((_, sub))) = (&mut cli.command, matches.subcommand()) {
            command.frame_mut().order_from(sub);
        }
        cli
    }
}

/// Prints help or the version as clap does; a usage error as one line
/// (SPEC §5), exit code 2.
fn exit_on_usage_error(err: clap::Error) -> ! {
    use clap::error::ErrorKind;
    if matches!(err.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand) {
        err.exit();
    }
    eprintln!("volwb: {} (volwb --help lists the options)", usage_error_line(&err.render().to_string()));
    std::process::exit(2);
}

/// A clap error's text as one line: its message and the arguments it lists,
/// without the tips and the usage block that follow.
fn usage_error_line(text: &str) -> String {
    let lines: Vec<&str> =
        text.lines().take_while(|l| !l.starts_with("Usage:")).map(str::trim).filter(|l| !l.is_empty() && !l.starts_with("tip:")).collect();
    one_line(lines.join(" ").trim_start_matches("error: "))
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render one frame offscreen to a PNG.
    Render(RenderArgs),
    /// Time frames of one or more cases and print a table or JSON lines.
    Bench(BenchArgs),
    /// Sweep steps, shadow steps, shadow mip or accumulated frames: PSNR against a reference, and time.
    Converge(ConvergeArgs),
}

impl Command {
    fn frame_mut(&mut self) -> &mut FrameArgs {
        match self {
            Command::Render(args) => &mut args.frame,
            Command::Bench(args) => &mut args.frame,
            Command::Converge(args) => &mut args.frame,
        }
    }
}

/// What selects a frame: volume, preset, size and overrides.
#[derive(Args, Debug, Clone)]
pub struct FrameArgs {
    /// A volume file or builtin:house<N>; wins over the preset's `volume`.
    #[arg(long)]
    pub volume: Option<String>,
    /// A preset TOML file (SPEC §4); without one all SPEC defaults apply.
    #[arg(long)]
    pub preset: Option<PathBuf>,
    /// Image size WxH.
    #[arg(long, default_value = "512x512")]
    pub size: String,
    /// Override a preset key with a TOML value: `camera.yaw_deg=30`, `stage=shadows`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Short for `--set stage=...`.
    #[arg(long)]
    pub stage: Option<String>,
    /// How many `--set` come before `--stage` on the command line: the
    /// assignments apply in their order, so the later of the two wins
    /// ([`FrameArgs::order_from`]; 0, `--stage` first, when not known).
    #[arg(skip)]
    pub sets_before_stage: usize,
    /// Scale the volume up K times by nearest neighbour before rendering.
    #[arg(long, value_name = "K")]
    pub upsample: Option<u32>,
    /// A label volume (SPEC §8) of the volume's dims; wins over the preset's `label_volume`.
    #[arg(long, value_name = "FILE")]
    pub labels: Option<String>,
    /// The channel to read of an OME-Zarr store with a c axis (default 0).
    #[arg(long, value_name = "N")]
    pub channel: Option<u32>,
    /// The series of a DICOM folder to open, by its number (from 1, as the notes list them) or
    /// SeriesInstanceUID (default: the one with the most slices).
    #[arg(long, value_name = "N|UID")]
    pub series: Option<String>,
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub frame: FrameArgs,
    /// Output PNG (RGBA8, alpha 255).
    #[arg(long)]
    pub out: PathBuf,
    /// Render with the CPU reference renderer instead of the GPU.
    #[arg(long)]
    pub cpu: bool,
    /// SPEC §8: render frames A..B (inclusive, or one frame A) of a 4D volume,
    /// one PNG each (frame_0000.png, ...), into the folder `--out` names
    /// (made if missing); `time` is then each frame in turn.
    #[arg(long, value_name = "A..B")]
    pub frames: Option<String>,
    /// With --frames: also write the frames as one animated PNG (APNG, looping)
    #[arg(long, value_name = "FILE.png", requires = "frames")]
    pub animation: Option<PathBuf>,
    /// Frames per second of --animation
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u16).range(1..=100), requires = "animation")]
    pub fps: u16,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(flatten)]
    pub frame: FrameArgs,
    /// Timed frames per case.
    #[arg(long, default_value_t = 20)]
    pub frames: u32,
    /// Untimed frames before the timed ones.
    #[arg(long, default_value_t = 3)]
    pub warmup: u32,
    /// Stages to run, comma separated (default: the preset's).
    #[arg(long, value_delimiter = ',')]
    pub stages: Vec<String>,
    /// Step counts to run, comma separated (default: the preset's).
    #[arg(long = "steps-list", value_delimiter = ',')]
    pub steps_list: Vec<u32>,
    /// Modes to run, comma separated (default: the preset's).
    #[arg(long, value_delimiter = ',')]
    pub modes: Vec<String>,
    /// Empty-space skipping variants (off, range, cells, both; default: the preset's).
    #[arg(long, value_delimiter = ',')]
    pub skipping: Vec<String>,
    /// Macrocell sizes (4, 8, 16, 32; default: the preset's).
    #[arg(long, value_delimiter = ',')]
    pub cells: Vec<u32>,
    /// Light-volume sizes for the fast mode (default: the preset's).
    #[arg(long = "light-sizes", value_delimiter = ',')]
    pub light_sizes: Vec<u32>,
    /// Image sizes WxH, comma separated (default: --size).
    #[arg(long, value_delimiter = ',')]
    pub sizes: Vec<String>,
    /// Vary any other preset key: `--vary density=4,16,64` (repeatable; each
    /// value is applied as `--set KEY=VALUE`).
    #[arg(long, value_name = "KEY=V1,V2,...")]
    pub vary: Vec<String>,
    /// Print one JSON object per case and line instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct ConvergeArgs {
    #[command(flatten)]
    pub frame: FrameArgs,
    /// The parameter to sweep: steps, shadow_steps, shadow_mip or accumulate
    /// (K jittered frames averaged; jitter is turned on).
    #[arg(long, default_value = "steps")]
    pub param: String,
    /// Values to render, comma separated (default: steps 8..1024, shadow_steps 1..256,
    /// accumulate 1..64 in powers of two, every mip level).
    #[arg(long, value_delimiter = ',')]
    pub values: Vec<String>,
    /// Measure against a render with this many steps (post, no jitter, one
    /// frame) instead of the largest value; steps and accumulate sweeps only.
    /// Accumulate always is: default 8x the preset's steps, 2048..=4096.
    #[arg(long, value_name = "N")]
    pub reference_steps: Option<u32>,
    /// Run the sweep once per classification (post, preintegrated), comma
    /// separated, in one table; with two or more, every sweep is measured
    /// against the same many-step reference.
    #[arg(long, value_delimiter = ',', value_name = "LIST")]
    pub classifications: Vec<String>,
    /// Timed frames per value (after one untimed frame that gives the image).
    #[arg(long, default_value_t = 3)]
    pub frames: u32,
    /// Print one JSON object per value and line instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(thiserror::Error, Debug)]
pub enum CliError {
    #[error(transparent)]
    Preset(#[from] PresetError),
    #[error(transparent)]
    Cases(#[from] CaseError),
    #[error(transparent)]
    Volume(#[from] VolumeError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// `source` is boxed: a `PresetError` beside the flag would make every `CliError` large.
    #[error("{flag}: {source}")]
    Override { flag: String, source: Box<PresetError> },
    #[error("--size {0}: expected WxH with each side in 1..=16384, e.g. 512x512")]
    BadSize(String),
    #[error("no volume: pass --volume or set `volume` in the preset")]
    NoVolume,
    #[error("{key} {value}: not one of {allowed}")]
    BadListItem { key: String, value: String, allowed: String },
    #[error("--upsample {0}: must be in 1..=16")]
    BadUpsample(u32),
    #[error("--upsample {k}: {spec} would become {dims:?}: {why}")]
    UpsampleTooLarge { k: u32, spec: String, dims: [u64; 3], why: String },
    #[error("--frames {0}: must be at least 1")]
    BadFrames(u32),
    /// A volume streamed within `ram_budget_mb` with something that needs it whole.
    #[error("{volume}: read a slab at a time within ram_budget_mb = {budget_mb}, which {what} does not work with yet")]
    NotStreamable { volume: String, budget_mb: u32, what: String },
    #[error(transparent)]
    Format(#[from] crate::volume::formats::FormatError),
    #[error("--frames {0}: expected A..B (first and last frame, 0-based, A <= B) or one frame A")]
    BadFrameRange(String),
    #[error("--frames {range}: {volume} has {count} frames (0..={})", count - 1)]
    FramesPastEnd { range: String, volume: String, count: u32 },
    #[error("--values {0}: expected integers separated by commas, e.g. 8,16,32")]
    BadValues(String),
    /// `--out` names a place no file can be written: bad input, found before rendering.
    #[error("--out {}: {why}", path.display())]
    BadOut { path: std::path::PathBuf, why: String },
    /// `--animation` names no animated PNG that can be written: found before rendering.
    #[error("--animation {}: {why}", path.display())]
    BadAnimation { path: std::path::PathBuf, why: String },
    #[error(transparent)]
    WriteImage(#[from] WriteImageError),
    #[error(transparent)]
    Labels(#[from] LabelError),
}

impl CliError {
    /// 2 for bad input (SPEC §5), 1 when the machine could not do the work.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Render(e) | CliError::Sweep(SweepError::Render(e)) if is_machine_failure(e) => 1,
            CliError::WriteImage(_) => 1,
            _ => 2,
        }
    }
}

/// No GPU, or the device failed: not the user's input.
fn is_machine_failure(e: &RenderError) -> bool {
    matches!(e, RenderError::NoAdapter(_) | RenderError::RequestDevice { .. } | RenderError::Gpu(_))
}

/// Parses `WxH`.
pub fn parse_size(text: &str) -> Result<(u32, u32), CliError> {
    let bad = || CliError::BadSize(text.to_owned());
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if !(1..=16384).contains(&w) || !(1..=16384).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

/// The workbench's start-up arguments, as the app takes them.
impl From<&Cli> for StartArgs {
    fn from(cli: &Cli) -> Self {
        StartArgs {
            volume: cli.volume.clone(),
            preset: cli.preset.clone(),
            compare: cli.compare.clone(),
            compare_presets: cli.compare_presets.clone(),
            labels: cli.labels.clone(),
            series: cli.series.clone(),
        }
    }
}
