//! `volwb render`, `volwb bench` (SPEC §5) and `volwb converge`. Bad input is a [`CliError`]
//! whose one-line message names the file or key; `main` maps it to exit code 2.

use std::path::{Path, PathBuf};

use clap::{Args, Parser, Subcommand};
use image::RgbaImage;

use crate::converge::{self, Sweep, SweepError, SweepParam};
use crate::metrics::psnr_rgb;
use crate::params::{Mode, RenderParams, Skipping, Stage};
use crate::preset::{self, PresetError};
use crate::reference;
use crate::render::context::backend_name;
use crate::render::offscreen::FrameTiming;
use crate::render::{OffscreenRenderer, RenderError};
use crate::volume::load::VolumeError;
use crate::volume::mips::MipChain;
use crate::volume::{Volume, load};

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
    /// Scale the volume up K times by nearest neighbour before rendering.
    #[arg(long, value_name = "K")]
    pub upsample: Option<u32>,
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
    /// Print one JSON object per case and line instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct ConvergeArgs {
    #[command(flatten)]
    pub frame: FrameArgs,
    /// The parameter to sweep: steps, shadow_steps or shadow_mip.
    #[arg(long)]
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
    #[error("--frames {0}: must be at least 1")]
    BadFrames(u32),
    #[error("--values {0}: expected integers separated by commas, e.g. 8,16,32")]
    BadValues(String),
    #[error("{path}: could not write the image: {message}")]
    WriteImage { path: PathBuf, message: String },
}

impl CliError {
    /// 2 for bad input (SPEC §5), 1 when the machine could not do the work.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Render(e) | CliError::Sweep(SweepError::Render(e)) if is_machine_failure(e) => 1,
            CliError::WriteImage { .. } => 1,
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
    pub upsample: u32,
    pub width: u32,
    pub height: u32,
}

impl FrameArgs {
    pub fn resolve(&self) -> Result<ResolvedFrame, CliError> {
        let (width, height) = parse_size(&self.size)?;
        let mut params = match &self.preset {
            Some(path) => preset::load(path)?,
            None => RenderParams::default(),
        };
        if let Some(stage) = &self.stage {
            preset::apply_set(&mut params, &format!("stage={stage}"))
                .map_err(|source| CliError::Override { flag: format!("--stage {stage}"), source: Box::new(source) })?;
        }
        for assignment in &self.set {
            preset::apply_set(&mut params, assignment)
                .map_err(|source| CliError::Override { flag: format!("--set {assignment}"), source: Box::new(source) })?;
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
        Ok(ResolvedFrame { params, volume_spec, upsample, width, height })
    }
}

impl ResolvedFrame {
    /// The volume as reports name it: the spec, plus ` xK` when upsampled.
    pub fn volume_name(&self) -> String {
        if self.upsample > 1 { format!("{} x{}", self.volume_spec, self.upsample) } else { self.volume_spec.clone() }
    }
}

/// A preset's `volume` is relative to the preset file; built-ins stay as they are.
pub fn resolve_relative(volume: &str, preset_path: Option<&Path>) -> String {
    if volume.starts_with("builtin:") || Path::new(volume).is_absolute() {
        return volume.to_owned();
    }
    match preset_path.and_then(Path::parent) {
        Some(dir) => dir.join(volume).display().to_string(),
        None => volume.to_owned(),
    }
}

/// Loads the volume and builds its mip chain; warns when `shadow_mip` is clamped.
pub fn load_volume(spec: &str, upsample: u32, params: &RenderParams) -> Result<(Volume, MipChain), CliError> {
    let mut volume = load::load(spec)?;
    if upsample > 1 {
        volume = volume.upsample_nearest(upsample);
    }
    let mips = MipChain::build(&volume);
    let last = mips.level_count() - 1;
    if params.shadow_mip > last {
        eprintln!("warning: shadow_mip = {} clamped to {last}, the last mip level of {spec}", params.shadow_mip);
    }
    for note in &volume.notes {
        eprintln!("note: {spec}: {note}");
    }
    if params.stage == crate::params::Stage::Iso {
        let iso = params.effective_iso_value(volume.data_range());
        if !crate::reference::iso::iso_value_in_range(&volume.data, iso) {
            let range = volume.data_range().unwrap_or([0.0, 1.0]);
            eprintln!("warning: iso_value = {iso} is outside the data of {spec} ({} to {}): the image shows no surface", range[0], range[1]);
        }
    }
    Ok((volume, mips))
}

pub fn run_render(args: &RenderArgs) -> Result<(), CliError> {
    let frame = args.frame.resolve()?;
    let (volume, mips) = load_volume(&frame.volume_spec, frame.upsample, &frame.params)?;
    let (image, renderer_name) = if args.cpu {
        (reference::render(&volume, &mips, &frame.params, frame.width, frame.height), "the CPU reference".to_owned())
    } else {
        let mut renderer = OffscreenRenderer::new_headless()?;
        renderer.set_volume(&volume, &mips)?;
        (renderer.render(&frame.params, frame.width, frame.height)?, renderer.ctx.adapter_label())
    };
    write_png_atomically(&args.out, &image)?;
    println!("wrote {} ({}x{}, stage {}, {})", args.out.display(), frame.width, frame.height, frame.params.stage.name(), renderer_name);
    Ok(())
}

/// Writes a PNG through a temporary file in the same folder, so a failure
/// never leaves a partial file behind.
pub fn write_png_atomically(path: &Path, image: &RgbaImage) -> Result<(), CliError> {
    crate::atomic_file::write_atomically(path, |w| {
        let encoder = image::codecs::png::PngEncoder::new(w);
        image::ImageEncoder::write_image(encoder, image.as_raw(), image.width(), image.height(), image::ExtendedColorType::Rgba8)
            .map_err(std::io::Error::other)
    })
    .map_err(|e| CliError::WriteImage { path: path.to_owned(), message: e.to_string() })
}

/// Median and 95th percentile of a sample.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Summary {
    pub median: f64,
    pub p95: f64,
}

impl Summary {
    pub fn of(values: &[f64]) -> Option<Summary> {
        if values.is_empty() {
            return None;
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let at = |q: f64| sorted[((q * (sorted.len() - 1) as f64).round() as usize).min(sorted.len() - 1)];
        Some(Summary { median: at(0.5), p95: at(0.95) })
    }
}

/// Times of a series of frames: GPU pass times (only from frames that had
/// timestamps) and wall times, in ms.
#[derive(Clone, Debug, Default)]
pub struct FrameSamples {
    pub gpu_ms: Vec<f64>,
    pub wall_ms: Vec<f64>,
}

impl FrameSamples {
    pub fn push(&mut self, t: FrameTiming) {
        self.wall_ms.push(t.cpu_ms);
        self.gpu_ms.extend(t.gpu_ms);
    }

    /// `None` when no frame had a GPU time.
    pub fn gpu_summary(&self) -> Option<Summary> {
        Summary::of(&self.gpu_ms)
    }

    /// `None` when no frame was pushed.
    pub fn wall_summary(&self) -> Option<Summary> {
        Summary::of(&self.wall_ms)
    }
}

/// The keys that say which frame a JSON line of `bench` or `converge` is about
/// (SPEC §5): the machine, the volume, the size and the parameters that set the cost.
#[derive(Debug, serde::Serialize)]
pub struct FrameKeys {
    pub adapter: String,
    pub backend: String,
    pub volume: String,
    pub size: [u32; 2],
    pub stage: String,
    pub mode: String,
    pub steps: u32,
    pub shadow_steps: u32,
    /// The level actually used (clamped to the volume's last level).
    pub shadow_mip: u32,
}

impl FrameKeys {
    pub fn new(renderer: &OffscreenRenderer, volume: &str, size: (u32, u32), params: &RenderParams) -> Self {
        let info = &renderer.ctx.adapter_info;
        Self {
            adapter: info.name.clone(),
            backend: backend_name(info.backend).to_owned(),
            volume: volume.to_owned(),
            size: [size.0, size.1],
            stage: params.stage.name().to_owned(),
            mode: params.mode.name().to_owned(),
            steps: params.steps,
            shadow_steps: params.shadow_steps,
            shadow_mip: params.effective_shadow_mip(renderer.level_count().unwrap_or(1)),
        }
    }
}

/// One line of `volwb bench --json` (SPEC §5, plus the project's keys).
#[derive(Debug, serde::Serialize)]
pub struct BenchRecord {
    #[serde(flatten)]
    pub frame: FrameKeys,
    pub density: f32,
    pub frames: u32,
    pub gpu_ms: Option<Summary>,
    pub cpu_ms: Summary,
    pub psnr_vs_naive_db: Option<f64>,
    /// Bit-identical to the naive image (`psnr_vs_naive_db` then reads 100).
    pub identical_to_naive: Option<bool>,
    pub skipping: String,
    pub macrocell_size: u32,
    pub light_volume_size: Option<u32>,
    pub early_termination: Option<f32>,
    pub jitter: bool,
    /// CPU time of the macrocell grids (all sizes) for this volume.
    pub grid_build_ms: f64,
    /// Light-volume rebuild (fast mode, stage 5): GPU time and wall time.
    pub light_build_gpu_ms: Option<Summary>,
    pub light_build_wall_ms: Option<Summary>,
    /// CPU ms to rebuild the light reach (stage 5, faithful and fast), paid
    /// whenever the light or the shadow mip changes.
    pub light_reach_build_ms: Option<f64>,
    /// Volume texture upload including the macrocell grids.
    pub upload_ms: f64,
}

fn parse_list<T>(names: &[String], key: &str, parse: impl Fn(&str) -> Option<T>, allowed: &str) -> Result<Vec<T>, CliError> {
    names
        .iter()
        .map(|n| {
            parse(n.trim()).ok_or_else(|| CliError::BadListItem { key: key.to_owned(), value: n.clone(), allowed: allowed.to_owned() })
        })
        .collect()
}

/// `list` or, when it is empty, the one default.
fn or_default<T: Clone>(list: Vec<T>, default: T) -> Vec<T> {
    if list.is_empty() { vec![default] } else { list }
}

/// One case of `volwb bench`: its parameters and image size.
type BenchCase = (RenderParams, (u32, u32));

/// Every combination of the bench's lists, each validated as a preset.
fn bench_cases(args: &BenchArgs, base: &RenderParams, default_size: (u32, u32)) -> Result<Vec<BenchCase>, CliError> {
    let stages = or_default(parse_list(&args.stages, "--stages", Stage::from_name, "box, texture, average, composite, shadows")?, base.stage);
    let modes = or_default(parse_list(&args.modes, "--modes", Mode::from_name, "naive, faithful, fast")?, base.mode);
    let skipping = or_default(parse_list(&args.skipping, "--skipping", Skipping::from_name, "off, range, cells, both")?, base.accel.skipping);
    let steps_list = or_default(args.steps_list.clone(), base.steps);
    let cells = or_default(args.cells.clone(), base.accel.macrocell_size);
    let light_sizes = or_default(args.light_sizes.clone(), base.accel.light_volume_size);
    let sizes = if args.sizes.is_empty() { vec![default_size] } else { args.sizes.iter().map(|s| parse_size(s)).collect::<Result<_, _>>()? };
    let mut cases = Vec::new();
    for &size in &sizes {
        for &stage in &stages {
            for &steps in &steps_list {
                for &mode in &modes {
                    // Variants of the accelerations only matter where they are used.
                    let skip_variants: &[Skipping] = if mode == Mode::Naive { &skipping[..1] } else { &skipping };
                    for &skip in skip_variants {
                        let cell_variants: &[u32] = if mode == Mode::Naive || skip == Skipping::Off { &cells[..1] } else { &cells };
                        for &cell in cell_variants {
                            let light_variants: &[u32] =
                                if mode == Mode::Fast && stage == Stage::Shadows { &light_sizes } else { &light_sizes[..1] };
                            for &light in light_variants {
                                let mut params = base.clone();
                                params.stage = stage;
                                params.steps = steps;
                                params.mode = mode;
                                params.accel.skipping = skip;
                                params.accel.macrocell_size = cell;
                                params.accel.light_volume_size = light;
                                // Re-validate through the preset rules (ranges, cell sizes).
                                preset::from_toml_str(&preset::to_toml_string(&params), None)?;
                                cases.push((params, size));
                            }
                        }
                    }
                }
            }
        }
    }
    Ok(cases)
}

/// Times every case: warm-up frames for each, then `frames` rounds of one
/// frame per case in turn, so a machine whose speed drifts (a shared or
/// throttled CPU running a software GPU) slows every case alike and their
/// ratios stay meaningful. A fast-mode case whose light-volume size differs
/// from the last one rendered first gets an untimed frame that rebuilds it.
fn time_interleaved(renderer: &mut OffscreenRenderer, cases: &[BenchCase], warmup: u32, frames: u32) -> Result<Vec<FrameSamples>, CliError> {
    for (params, (w, h)) in cases {
        for _ in 0..warmup {
            renderer.render_timed(params, *w, *h)?;
        }
    }
    let mut samples: Vec<FrameSamples> = cases.iter().map(|_| FrameSamples::default()).collect();
    let mut light_size = None;
    for _ in 0..frames {
        for ((params, (w, h)), out) in cases.iter().zip(&mut samples) {
            if params.mode == Mode::Fast && params.stage == Stage::Shadows {
                if light_size != Some(params.accel.light_volume_size) {
                    renderer.render_timed(params, *w, *h)?;
                }
                light_size = Some(params.accel.light_volume_size);
            }
            out.push(renderer.render_timed(params, *w, *h)?);
        }
    }
    Ok(samples)
}

pub fn run_bench(args: &BenchArgs) -> Result<(), CliError> {
    if args.frames == 0 {
        return Err(CliError::BadFrames(0));
    }
    let frame = args.frame.resolve()?;
    let cases = bench_cases(args, &frame.params, (frame.width, frame.height))?;

    let (volume, mips) = load_volume(&frame.volume_spec, frame.upsample, &frame.params)?;
    let volume_name = frame.volume_name();
    let mut renderer = OffscreenRenderer::new_headless()?;
    let upload_start = std::time::Instant::now();
    renderer.set_volume(&volume, &mips)?;
    let upload_ms = upload_start.elapsed().as_secs_f64() * 1e3;
    let grid_build_ms = renderer.macrocell_build_ms().unwrap_or(0.0);
    let info = renderer.ctx.adapter_info.clone();
    if !renderer.has_timestamps() && !args.json {
        eprintln!("note: {} has no timestamp queries; gpu_ms is not available, cpu_ms is wall time", info.name);
    }
    if !args.json {
        println!("adapter: {} ({})   volume: {}   upload {upload_ms:.0} ms (macrocell grids {grid_build_ms:.1} ms)", info.name, backend_name(info.backend), volume_name);
        println!(
            "{:<9} {:>9} {:<10} {:<8} {:>4} {:>5} {:>6} {:>5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10}",
            "size", "stage", "mode", "skip", "cell", "light", "steps", "S/M", "gpu med", "gpu p95", "wall med", "light ms", "reach ms", "psnr dB"
        );
    }
    let frame_samples = time_interleaved(&mut renderer, &cases, args.warmup, args.frames)?;
    for ((params, (w, h)), frames) in cases.iter().zip(frame_samples) {
        let (w, h) = (*w, *h);
        let uses_light = params.mode == Mode::Fast && params.stage == Stage::Shadows;
        let mut light = FrameSamples::default();
        if uses_light {
            // Frames of other cases may have left a light volume of another size.
            renderer.render_timed(params, w, h)?;
            for _ in 0..args.frames.min(10) {
                light.push(renderer.time_light_volume_build(params)?);
            }
        }
        let (psnr_vs_naive_db, identical_to_naive) = if params.mode == Mode::Naive {
            (None, None)
        } else {
            let naive = RenderParams { mode: Mode::Naive, ..params.clone() };
            let (a, b) = (renderer.render(params, w, h)?, renderer.render(&naive, w, h)?);
            (Some(psnr_rgb(&a, &b)), Some(a == b))
        };
        let record = BenchRecord {
            frame: FrameKeys::new(&renderer, &volume_name, (w, h), params),
            density: params.density,
            frames: args.frames,
            gpu_ms: frames.gpu_summary(),
            cpu_ms: frames.wall_summary().expect("at least one frame"),
            psnr_vs_naive_db,
            identical_to_naive,
            skipping: params.accel.skipping.name().to_owned(),
            macrocell_size: params.accel.macrocell_size,
            light_volume_size: uses_light.then_some(params.accel.light_volume_size),
            early_termination: params.accel.early_termination.then_some(params.accel.termination_threshold),
            jitter: params.accel.jitter,
            grid_build_ms,
            light_build_gpu_ms: light.gpu_summary(),
            light_build_wall_ms: light.wall_summary(),
            light_reach_build_ms: renderer.time_light_reach_build(params)?,
            upload_ms,
        };
        if args.json {
            println!("{}", serde_json::to_string(&record).expect("record serialises"));
        } else {
            let ms = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.2}"));
            let psnr = match (record.psnr_vs_naive_db, record.identical_to_naive) {
                (None, _) => "-".to_owned(),
                (_, Some(true)) => "identical".to_owned(),
                (Some(p), _) => format!("{p:.1}"),
            };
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
        }
    }
    Ok(())
}

/// One line of `volwb converge --json`: one value of a sweep. `steps`,
/// `shadow_steps` and `shadow_mip` are those this row was rendered with.
#[derive(Debug, serde::Serialize)]
pub struct ConvergeRecord {
    #[serde(flatten)]
    pub frame: FrameKeys,
    pub param: &'static str,
    pub value: u32,
    pub reference_value: u32,
    /// PSNR over RGB against the reference value's image (100 for the reference itself).
    pub psnr_db: f64,
    /// Median GPU pass time; `None` (null) without timestamp queries.
    pub gpu_ms: Option<f64>,
    /// Median wall time per frame, encoding to GPU completion.
    pub wall_ms: f64,
    /// Timed frames per value.
    pub frames: u32,
}

/// `--param`, checked before anything is loaded.
fn parse_sweep_param(name: &str) -> Result<SweepParam, CliError> {
    SweepParam::from_name(name.trim()).ok_or_else(|| CliError::BadListItem {
        key: "--param".to_owned(),
        value: name.to_owned(),
        allowed: SweepParam::ALL.map(SweepParam::name).join(", "),
    })
}

/// `--values` as integers (their ranges are checked by [`converge::sweep_values`]).
fn parse_values(items: &[String]) -> Result<Vec<u32>, CliError> {
    items.iter().map(|v| v.trim().parse().map_err(|_| CliError::BadValues(v.clone()))).collect()
}

/// Warns when mip levels past the volume's last level were asked for (they are clamped).
fn warn_clamped_mips(param: SweepParam, values: &[u32], level_count: u32, volume: &str) {
    let last = level_count.saturating_sub(1);
    if let Some(&v) = values.iter().filter(|&&v| v > last).min().filter(|_| param == SweepParam::ShadowMip) {
        eprintln!("warning: shadow_mip {v} and above clamped to {last}, the last mip level of {volume}");
    }
}

/// The JSON lines of a sweep, one per point.
fn converge_records(renderer: &OffscreenRenderer, frame: &ResolvedFrame, sweep: &Sweep, frames: u32) -> Vec<ConvergeRecord> {
    let volume = frame.volume_name();
    sweep
        .points
        .iter()
        .map(|point| {
            let mut params = frame.params.clone();
            sweep.param.set(&mut params, point.value);
            ConvergeRecord {
                frame: FrameKeys::new(renderer, &volume, (frame.width, frame.height), &params),
                param: sweep.param.name(),
                value: point.value,
                reference_value: sweep.reference_value,
                psnr_db: point.psnr_db,
                gpu_ms: point.gpu_ms,
                wall_ms: point.wall_ms,
                frames,
            }
        })
        .collect()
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
    let (volume, mips) = load_volume(&frame.volume_spec, frame.upsample, &frame.params)?;
    // Bad values fail here, before a GPU is opened; run_sweep checks them again.
    let values = converge::sweep_values(param, frame.params.stage, &asked, mips.level_count())?;
    warn_clamped_mips(param, &asked, mips.level_count(), &frame.volume_name());

    let mut renderer = OffscreenRenderer::new_headless()?;
    renderer.set_volume(&volume, &mips)?;
    let sweep = converge::run_sweep(&mut renderer, &frame.params, frame.width, frame.height, param, &values, args.frames, &mut |_, _| true)?;
    let records = converge_records(&renderer, &frame, &sweep, args.frames);
    if args.json {
        for record in &records {
            println!("{}", serde_json::to_string(record).expect("record serialises"));
        }
    } else {
        print_converge_table(&renderer, &frame, &records);
    }
    Ok(())
}
