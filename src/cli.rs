//! `volwb render`, `volwb bench` (SPEC §5) and `volwb converge`: the arguments,
//! the calls into the library ([`crate::bench`], [`crate::render`],
//! [`crate::reference`]) and what is printed. Bad input is a [`CliError`] whose
//! one-line message names the file or key; `main` maps it to exit code 2.

use std::path::PathBuf;
use std::sync::Arc;

use clap::{Args, Parser, Subcommand};

use crate::accumulate;
use crate::app::start::StartArgs;
use crate::bench::converge::{self, SweepError, SweepParam};
use crate::bench::{self, BenchCase, BenchRecord, CaseError, CaseLists, ConvergeRecord, VaryAxis};
use crate::cut::labels::{LabelError, LabelVolume};
use crate::files::{WriteImageError, resolve_relative, write_png_atomically};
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
    /// Sweep steps, shadow steps or shadow mip: PSNR against the most accurate value, and time.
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
    /// The parameter to sweep: steps, shadow_steps or shadow_mip.
    #[arg(long, default_value = "steps")]
    pub param: String,
    /// Values to render, comma separated (default: steps 8..1024, shadow_steps 1..256
    /// in powers of two, every mip level).
    #[arg(long, value_delimiter = ',')]
    pub values: Vec<String>,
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

/// A frame's inputs, resolved: parameters, volume and size.
pub struct ResolvedFrame {
    pub params: RenderParams,
    pub volume_spec: String,
    /// SPEC §8: the label volume, from `--labels` or the preset's `label_volume`.
    pub labels_spec: Option<String>,
    /// `--channel`: the channel of an OME-Zarr store's c axis.
    pub channel: Option<u32>,
    pub upsample: u32,
    pub width: u32,
    pub height: u32,
}

impl FrameArgs {
    /// Takes from the subcommand's matches where `--stage` stood among the
    /// `--set`s (SPEC §5: it is short for `--set stage=...`).
    pub fn order_from(&mut self, matches: &clap::ArgMatches) {
        if let Some(stage_at) = matches.index_of("stage") {
            self.sets_before_stage = matches.indices_of("set").map_or(0, |at| at.filter(|&i| i < stage_at).count());
        }
    }

    pub fn resolve(&self) -> Result<ResolvedFrame, CliError> {
        let (width, height) = parse_size(&self.size)?;
        let mut params = match &self.preset {
            Some(path) => preset::load(path)?,
            None => RenderParams::default(),
        };
        // A malformed assignment's error already quotes it.
        let failed = |flag: String, source: PresetError| match source {
            PresetError::BadAssignment { .. } => CliError::Preset(source),
            source => CliError::Override { flag, source: Box::new(source) },
        };
        let apply_stage = |params: &mut RenderParams| match &self.stage {
            Some(stage) => {
                preset::apply_set(params, &format!("stage={stage}")).map_err(|e| failed(format!("--stage {}", one_line(stage)), e))
            }
            None => Ok(()),
        };
        for (i, assignment) in self.set.iter().enumerate() {
            if i == self.sets_before_stage {
                apply_stage(&mut params)?;
            }
            preset::apply_set(&mut params, assignment).map_err(|e| failed(format!("--set {}", one_line(assignment)), e))?;
        }
        if self.sets_before_stage >= self.set.len() {
            apply_stage(&mut params)?;
        }
        let volume_spec = match (&self.volume, &params.volume) {
            (Some(v), _) => v.clone(),
            (None, Some(v)) => resolve_relative(v, self.preset.as_deref()),
            (None, None) => return Err(CliError::NoVolume),
        };
        let upsample = match self.upsample {
            None => 1,
            Some(k @ 1..=16) => k,
            Some(k) => return Err(CliError::BadUpsample(k)),
        };
        let labels_spec = match (&self.labels, &params.label_volume) {
            (Some(l), _) => Some(l.clone()),
            (None, Some(l)) => Some(resolve_relative(l, self.preset.as_deref())),
            (None, None) => None,
        };
        Ok(ResolvedFrame { params, volume_spec, labels_spec, channel: self.channel, upsample, width, height })
    }
}

impl ResolvedFrame {
    /// The volume as reports name it: the spec, plus ` xK` when upsampled.
    pub fn volume_name(&self) -> String {
        if self.upsample > 1 { format!("{} x{}", self.volume_spec, self.upsample) } else { self.volume_spec.clone() }
    }
}

/// Loads the volume and builds its mip chain, and warns about what the
/// frames to be rendered with `renders` will meet: a `shadow_mip` past the
/// last level (clamped), an iso value outside the data.
pub fn load_volume<'a>(frame: &ResolvedFrame, renders: impl IntoIterator<Item = &'a RenderParams>) -> Result<(Volume, MipChain), CliError> {
    let (volume, mips, messages) = load_volume_quietly(frame, renders)?;
    for message in messages {
        eprintln!("{message}");
    }
    Ok((volume, mips))
}

/// [`load_volume`] with its notes and warnings returned, not printed: a
/// caller that may still refuse the input prints them after its own checks,
/// so that an error stays one line.
fn load_volume_quietly<'a>(
    frame: &ResolvedFrame,
    renders: impl IntoIterator<Item = &'a RenderParams>,
) -> Result<(Volume, MipChain, Vec<String>), CliError> {
    let (spec, upsample) = (frame.volume_spec.as_str(), frame.upsample);
    let renders: Vec<&RenderParams> = renders.into_iter().collect();
    let mut messages = Vec::new();
    let mut volume = crate::progress_bar::with_progress(|| load::load_channel(spec, frame.channel))?;
    // SPEC §8: a 4D volume renders the frame `time` picks.
    if let Some(warning) = volume.time_warning(frame.params.time) {
        messages.push(format!("warning: {warning}"));
    }
    volume = volume.at_time(frame.params.time);
    let mut labels = frame.labels_spec.as_deref().map(load::load).transpose()?;
    if upsample > 1 {
        // Checked before the copy is allocated, as a file's header is.
        let dims = volume.dims.map(|n| n as u64 * upsample as u64);
        if let Some(why) = dims_problem(dims, &LoadLimits::default()) {
            return Err(CliError::UpsampleTooLarge { k: upsample, spec: spec.to_owned(), dims, why });
        }
        volume = volume.upsample_nearest(upsample);
        labels = labels.map(|l| l.upsample_nearest(upsample));
    }
    if let Some(labels) = labels {
        let labels = LabelVolume::new(&labels, &volume)?;
        messages.extend(label_warnings(&labels, renders.iter().copied()).into_iter().map(|w| format!("warning: {w}")));
        volume.labels = Some(std::sync::Arc::new(labels));
    }
    let mips = MipChain::build(&volume);
    messages.extend(volume.notes.iter().map(|note| format!("note: {spec}: {note}")));
    messages.extend(frame_warnings(spec, &volume, mips.level_count(), renders).into_iter().map(|w| format!("warning: {w}")));
    Ok((volume, mips, messages))
}

/// Labels a preset colours or weights that the label volume does not hold.
fn label_warnings<'a>(labels: &LabelVolume, renders: impl IntoIterator<Item = &'a RenderParams>) -> Vec<String> {
    let mut warnings = Vec::new();
    for params in renders {
        let l = &params.labels;
        let named = l.colors.iter().map(|(k, _)| ("labels.colors", *k)).chain(l.opacity.iter().map(|(k, _)| ("labels.opacity", *k)));
        for (key, label) in named.chain(l.hidden.iter().map(|&k| ("labels.hidden", k))) {
            let w = format!("{key} names label {label}, which {} does not hold", labels.source);
            if !labels.holds(label) && !warnings.contains(&w) {
                warnings.push(w);
            }
        }
    }
    warnings
}

/// The warnings of `load_volume`, each once: only for what a frame reads
/// (the shadow mip at stage 5 without `shadow_mip_auto`, the iso value at
/// stage 8).
fn frame_warnings<'a>(spec: &str, volume: &Volume, level_count: u32, renders: impl IntoIterator<Item = &'a RenderParams>) -> Vec<String> {
    let last = level_count - 1;
    let mut warnings = Vec::new();
    let mut add = |w: String| {
        if !warnings.contains(&w) {
            warnings.push(w);
        }
    };
    for params in renders {
        if params.stage == Stage::Shadows && !params.shadow_mip_auto && params.shadow_mip > last {
            add(format!("shadow_mip = {} clamped to {last}, the last mip level of {spec}", params.shadow_mip));
        }
        if params.lod == crate::params::Lod::Auto {
            add("lod = \"auto\" is not built yet: every sample reads level 0, as lod = \"exact\"".to_owned());
        }
        if params.ram_budget_mb != 0 {
            add(format!(
                "ram_budget_mb = {}: {spec} is read into RAM whole (OME-Zarr stores past the budget are streamed)",
                params.ram_budget_mb
            ));
        }
        if params.stage == Stage::Iso {
            let iso = params.effective_iso_value(volume.data_range());
            if let Some(side) = reference::iso::iso_outside_data(&volume.data, iso) {
                let range = volume.data_range().unwrap_or([0.0, 1.0]);
                add(format!("iso_value = {iso} is outside the data of {spec} ({} to {}): {}", range[0], range[1], side.shows()));
            }
        }
    }
    warnings
}

/// The folder `--out` writes into must exist, and `out` must not be a folder.
fn check_out_path(out: &std::path::Path) -> Result<(), CliError> {
    let bad = |why: String| Err(CliError::BadOut { path: out.to_owned(), why });
    if out.is_dir() {
        return bad("is a folder; expected a .png file name".into());
    }
    let folder = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    if !folder.is_dir() {
        return bad(format!("the folder {} does not exist", folder.display()));
    }
    Ok(())
}

/// `--frames A..B` (or `A`): the first and last frame, inclusive.
pub fn parse_frame_range(text: &str) -> Result<(u32, u32), CliError> {
    let bad = || CliError::BadFrameRange(text.to_owned());
    let number = |t: &str| t.trim().parse::<u32>().map_err(|_| bad());
    let (first, last) = match text.split_once("..") {
        Some((a, b)) => (number(a)?, number(b.strip_prefix('=').unwrap_or(b))?),
        None => (number(text)?, number(text)?),
    };
    if first > last {
        return Err(bad());
    }
    Ok((first, last))
}

/// `volwb render --frames A..B --out DIR`: one PNG per frame of a 4D volume.
fn run_render_frames(args: &RenderArgs, range: &str) -> Result<(), CliError> {
    let (first, last) = parse_frame_range(range)?;
    let dir = &args.out;
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::BadOut { path: dir.clone(), why: "is a file; --frames writes one PNG per frame into a folder".into() });
    }
    let parent = dir.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    if !parent.is_dir() {
        return Err(CliError::BadOut { path: dir.clone(), why: format!("the folder {} does not exist", parent.display()) });
    }
    let frame = args.frame.resolve()?;
    let (volume, _, messages) = load_volume_quietly(&frame, [&frame.params])?;
    let count = volume.frame_count();
    if last >= count {
        return Err(CliError::FramesPastEnd { range: range.to_owned(), volume: frame.volume_spec.clone(), count });
    }
    for message in messages {
        eprintln!("{message}");
    }
    std::fs::create_dir_all(dir).map_err(|e| CliError::BadOut { path: dir.clone(), why: e.to_string() })?;
    let mut renderer = if args.cpu { None } else { Some(OffscreenRenderer::new_headless()?) };
    for k in first..=last {
        let at = volume.clone().at_time(k);
        let mips = MipChain::build(&at);
        let params = RenderParams { time: k, ..frame.params.clone() };
        let image = match renderer.as_mut() {
            None => accumulate::accumulate(&params, |p| Ok::<_, CliError>(reference::render(&at, &mips, p, frame.width, frame.height)))?,
            Some(r) => {
                r.set_gpu_budget(params.gpu_budget_mb);
                r.set_volume(&at, &mips)?;
                accumulate::accumulate(&params, |p| r.render(p, frame.width, frame.height))?
            }
        };
        let path = dir.join(format!("frame_{k:04}.png"));
        write_png_atomically(&path, &image)?;
        println!("wrote {} (frame {k} of {count})", path.display());
    }
    Ok(())
}

pub fn run_render(args: &RenderArgs) -> Result<(), CliError> {
    if let Some(range) = &args.frames {
        return run_render_frames(args, range);
    }
    check_out_path(&args.out)?;
    let frame = args.frame.resolve()?;
    if let Some(source) = streamed_source(&frame)? {
        return run_render_streamed(args, &frame, source);
    }
    let (volume, mips) = load_volume(&frame, [&frame.params])?;
    // SPEC §9: `accumulate` frames averaged in linear light (one without jitter).
    let (image, renderer_name) = if args.cpu {
        let image =
            accumulate::accumulate(&frame.params, |p| Ok::<_, CliError>(reference::render(&volume, &mips, p, frame.width, frame.height)))?;
        (image, "the CPU reference".to_owned())
    } else {
        let mut renderer = OffscreenRenderer::new_headless()?;
        renderer.set_gpu_budget(frame.params.gpu_budget_mb);
        renderer.set_volume(&volume, &mips)?;
        let image = accumulate::accumulate(&frame.params, |p| renderer.render(p, frame.width, frame.height))?;
        (image, renderer.ctx.adapter_label())
    };
    write_png_atomically(&args.out, &image)?;
    println!("wrote {} ({}x{}, stage {}, {})", args.out.display(), frame.width, frame.height, frame.params.stage.name(), renderer_name);
    Ok(())
}

/// `frame`'s volume when it is read a slab at a time (issue 28): an
/// OME-Zarr store whose level 0, as the f32 values volwb holds, passes
/// `ram_budget_mb` (its metadata read once, here).
fn streamed_source(frame: &ResolvedFrame) -> Result<Option<ZarrPlanes>, CliError> {
    let budget = frame.params.ram_budget_mb as u64 * 1024 * 1024;
    if budget == 0 || !crate::volume::formats::omezarr::is_store(std::path::Path::new(&frame.volume_spec)) {
        return Ok(None);
    }
    match crate::volume::formats::omezarr::OmeZarr::open(&frame.volume_spec, &STREAM_LIMITS) {
        Ok(store) if store.levels()[0].dims.iter().product::<u64>() * 4 > budget => {
            Ok(Some(ZarrPlanes::new(store, frame.channel, frame.params.time)?))
        }
        // Within the budget it is read whole; a store that does not open
        // gets the in-core load's error, which names what is wrong.
        Ok(_) | Err(_) => Ok(None),
    }
}

/// `volwb render` of a streamed volume: built in two passes over its
/// planes (half the RAM budget for the passes' runs, half for the slabs
/// read last), drawn in slabs.
fn run_render_streamed(args: &RenderArgs, frame: &ResolvedFrame, source: ZarrPlanes) -> Result<(), CliError> {
    let params = &frame.params;
    let refuse =
        |what: &str| CliError::NotStreamable { volume: frame.volume_spec.clone(), budget_mb: params.ram_budget_mb, what: what.to_owned() };
    if args.cpu {
        return Err(refuse("the CPU reference (--cpu)"));
    }
    if frame.labels_spec.is_some() {
        return Err(refuse("a label volume"));
    }
    if frame.upsample > 1 {
        return Err(refuse("--upsample"));
    }
    let ram = params.ram_budget_mb as u64 * 1024 * 1024;
    let started = std::time::Instant::now();
    for note in &source.notes {
        eprintln!("note: {note}");
    }
    let source = Arc::new(source);
    let streamed = crate::progress_bar::with_progress(|| crate::volume::stream::StreamedVolume::build(source.as_ref(), ram / 2))?;
    eprintln!(
        "note: {}: {:?} voxels read a slab at a time (ram_budget_mb = {}): built in {:.1} s, {} planes a run",
        frame.volume_spec,
        streamed.dims,
        params.ram_budget_mb,
        started.elapsed().as_secs_f64(),
        streamed.run_planes
    );
    let mut renderer = OffscreenRenderer::new_headless()?;
    renderer.set_gpu_budget(params.gpu_budget_mb);
    renderer.set_streamed(streamed, source, ram / 2)?;
    let image = accumulate::accumulate(params, |p| renderer.render(p, frame.width, frame.height))?;
    write_png_atomically(&args.out, &image)?;
    println!(
        "wrote {} ({}x{}, stage {}, {}, {:.1} s)",
        args.out.display(),
        frame.width,
        frame.height,
        params.stage.name(),
        renderer.ctx.adapter_label(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn parse_list<T>(names: &[String], key: &str, parse: impl Fn(&str) -> Option<T>, allowed: &str) -> Result<Vec<T>, CliError> {
    names
        .iter()
        .map(|n| {
            parse(n.trim()).ok_or_else(|| CliError::BadListItem { key: key.to_owned(), value: n.clone(), allowed: allowed.to_owned() })
        })
        .collect()
}

/// The lists of `volwb bench`, parsed; the library expands them into cases.
fn case_lists(args: &BenchArgs) -> Result<CaseLists, CliError> {
    Ok(CaseLists {
        stages: parse_list(&args.stages, "--stages", Stage::from_name, &Stage::ALL.map(Stage::name).join(", "))?,
        steps: args.steps_list.clone(),
        modes: parse_list(&args.modes, "--modes", Mode::from_name, "naive, faithful, fast")?,
        skipping: parse_list(&args.skipping, "--skipping", Skipping::from_name, "off, range, cells, both")?,
        macrocell_sizes: args.cells.clone(),
        light_volume_sizes: args.light_sizes.clone(),
        sizes: args.sizes.iter().map(|s| parse_size(s)).collect::<Result<_, _>>()?,
        vary: args
            .vary
            .iter()
            .map(|v| {
                VaryAxis::parse(v).ok_or_else(|| CliError::BadListItem {
                    key: "--vary".to_owned(),
                    value: v.clone(),
                    allowed: "KEY=V1,V2,... with KEY a preset key".to_owned(),
                })
            })
            .collect::<Result<_, _>>()?,
    })
}

pub fn run_bench(args: &BenchArgs) -> Result<(), CliError> {
    if args.frames == 0 {
        return Err(CliError::BadFrames(0));
    }
    let frame = args.frame.resolve()?;
    let lists = case_lists(args)?;
    let cases = lists.cases(&frame.params, (frame.width, frame.height))?;

    let (volume, mips) = load_volume(&frame, cases.iter().map(|c| &c.params))?;
    if let (VoxelData::Rgba8(_), Some(axis)) =
        (&volume.data, lists.vary.iter().find(|a| a.values.len() > 1 && a.key.split('.').next() == Some("transfer")))
    {
        let why = format!("{} is an RGBA volume, which has no TF", frame.volume_spec);
        return Err(CaseError::ChangesNothing { key: axis.key.clone(), why }.into());
    }
    let volume_name = frame.volume_name();
    let mut renderer = OffscreenRenderer::new_headless()?;
    // SPEC §9: every case shares the upload, and so the preset's budget.
    renderer.set_gpu_budget(frame.params.gpu_budget_mb);
    let upload = bench::upload(&mut renderer, &volume, &mips)?;
    let info = renderer.ctx.adapter_info.clone();
    if !renderer.has_timestamps() && !args.json {
        eprintln!("note: {} has no timestamp queries; gpu_ms is not available, cpu_ms is wall time", info.name);
    }
    if !args.json {
        println!(
            "adapter: {} ({})   volume: {}   upload {:.0} ms (macrocell grids {:.1} ms)",
            info.name,
            backend_name(info.backend),
            volume_name,
            upload.upload_ms,
            upload.grid_build_ms
        );
        println!(
            "{:<9} {:>9} {:<10} {:<8} {:>4} {:>5} {:>6} {:>5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10}",
            "size",
            "stage",
            "mode",
            "skip",
            "cell",
            "light",
            "steps",
            "S/M",
            "gpu med",
            "gpu p95",
            "wall med",
            "light ms",
            "reach ms",
            "psnr dB"
        );
    }
    let frame_samples = bench::time_interleaved(&mut renderer, &cases, args.warmup, args.frames)?;
    for (case, frames) in cases.iter().zip(&frame_samples) {
        let record = bench::measure_case(&mut renderer, case, frames, args.frames, &volume_name, upload)?;
        if args.json {
            println!("{}", serde_json::to_string(&record).expect("record serialises"));
        } else {
            print_bench_row(case, &record);
        }
    }
    Ok(())
}

/// One row of the `volwb bench` table.
fn print_bench_row(case: &BenchCase, record: &BenchRecord) {
    let ms = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.2}"));
    let psnr = match (record.psnr_vs_naive_db, record.identical_to_naive) {
        (None, _) => "-".to_owned(),
        (_, Some(true)) => "identical".to_owned(),
        (Some(p), _) => format!("{p:.1}"),
    };
    let (params, (w, h)) = (&case.params, case.size);
    let skip = if params.mode == Mode::Naive { "-" } else { params.accel.skipping.name() };
    println!(
        "{:<9} {:>9} {:<10} {:<8} {:>4} {:>5} {:>6} {:>5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10}",
        format!("{w}x{h}"),
        record.frame.stage,
        record.frame.mode,
        skip,
        if params.mode == Mode::Naive { "-".to_owned() } else { record.macrocell_size.to_string() },
        record.light_volume_size.map_or("-".to_owned(), |s| s.to_string()),
        record.frame.steps,
        format!("{}/{}", record.frame.shadow_steps, record.frame.shadow_mip),
        ms(record.gpu_ms.map(|s| s.median)),
        ms(record.gpu_ms.map(|s| s.p95)),
        ms(Some(record.cpu_ms.median)),
        ms(record.light_build_wall_ms.map(|s| s.median)),
        ms(record.light_reach_build_ms),
        psnr
    );
    if !case.varied.is_empty() {
        println!("          {}", case.varied.join("  "));
    }
}

/// `--param`, checked before anything is loaded.
fn parse_sweep_param(name: &str) -> Result<SweepParam, CliError> {
    SweepParam::from_name(name.trim()).ok_or_else(|| CliError::BadListItem {
        key: "--param".to_owned(),
        value: name.to_owned(),
        allowed: SweepParam::all().into_iter().map(SweepParam::name).collect::<Vec<_>>().join(", "),
    })
}

/// `--values` as integers (their ranges are checked by [`converge::sweep_values`]).
fn parse_values(items: &[String]) -> Result<Vec<u32>, CliError> {
    items.iter().map(|v| v.trim().parse().map_err(|_| CliError::BadValues(v.clone()))).collect()
}

/// Warns when mip levels past the volume's last level were asked for (they are clamped).
fn warn_clamped_mips(param: SweepParam, values: &[u32], level_count: u32, volume: &str) {
    let last = level_count.saturating_sub(1);
    if let Some(&v) = values.iter().filter(|&&v| v > last).min().filter(|_| param.levels()) {
        eprintln!("warning: shadow_mip {v} and above clamped to {last}, the last mip level of {volume}");
    }
}

/// The readable form of `volwb converge`: a header line, then one row per value.
fn print_converge_table(renderer: &OffscreenRenderer, frame: &ResolvedFrame, records: &[ConvergeRecord]) {
    let info = &renderer.ctx.adapter_info;
    println!(
        "adapter: {} ({})   volume: {}   {}x{}   stage {}, mode {}",
        info.name,
        backend_name(info.backend),
        frame.volume_name(),
        frame.width,
        frame.height,
        frame.params.stage.name(),
        frame.params.mode.name()
    );
    if !renderer.has_timestamps() {
        eprintln!("note: {} has no timestamp queries; GPU ms is not available", info.name);
    }
    let Some(first) = records.first() else { return };
    println!("{:>12} {:>9} {:>9} {:>9}", first.param, "PSNR dB", "GPU ms", "wall ms");
    for r in records {
        let gpu = r.gpu_ms.map_or("-".to_owned(), |v| format!("{v:.2}"));
        let mark = if r.value == r.reference_value { "  reference" } else { "" };
        println!("{:>12} {:>9.2} {:>9} {:>9.2}{mark}", r.value, r.psnr_db, gpu, r.wall_ms);
    }
}

pub fn run_converge(args: &ConvergeArgs) -> Result<(), CliError> {
    if args.frames == 0 {
        return Err(CliError::BadFrames(0));
    }
    let param = parse_sweep_param(&args.param)?;
    let asked = parse_values(&args.values)?;
    let frame = args.frame.resolve()?;
    let (volume, mips) = load_volume(&frame, [&frame.params])?;
    // Bad values fail here, before a GPU is opened; run_sweep checks them again.
    let values = converge::sweep_values(param, frame.params.stage, &asked, mips.level_count())?;
    warn_clamped_mips(param, &asked, mips.level_count(), &frame.volume_name());

    let mut renderer = OffscreenRenderer::new_headless()?;
    renderer.set_gpu_budget(frame.params.gpu_budget_mb);
    renderer.set_volume(&volume, &mips)?;
    let sweep =
        converge::run_sweep(&mut renderer, &frame.params, frame.width, frame.height, param, &values, args.frames, &mut |_, _| true)?;
    let records =
        ConvergeRecord::of_sweep(&renderer, &frame.volume_name(), (frame.width, frame.height), &frame.params, &sweep, args.frames);
    if args.json {
        for record in &records {
            println!("{}", serde_json::to_string(record).expect("record serialises"));
        }
    } else {
        print_converge_table(&renderer, &frame, &records);
    }
    Ok(())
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
        }
    }
}
