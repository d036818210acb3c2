//! `volwb render` and `volwb bench` (SPEC §5). Bad input is a [`CliError`]
//! whose one-line message names the file or key; `main` maps it to exit code 2.

use std::path::{Path, PathBuf};

use clap::{Args, Parser, Subcommand};
use image::RgbaImage;

use crate::metrics::{IDENTICAL_PSNR_DB, psnr_rgb};
use crate::params::{Mode, RenderParams, Stage};
use crate::preset::{self, PresetError};
use crate::reference;
use crate::render::context::backend_name;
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
    /// Print one JSON object per case and line instead of a table.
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
    #[error("{flag}: {source}")]
    Override { flag: String, source: PresetError },
    #[error("--size {0}: expected WxH with each side in 1..=16384, e.g. 512x512")]
    BadSize(String),
    #[error("no volume: pass --volume or set `volume` in the preset")]
    NoVolume,
    #[error("{key} {value}: not one of {allowed}")]
    BadListItem { key: String, value: String, allowed: String },
    #[error("--frames {0}: must be at least 1")]
    BadFrames(u32),
    #[error("{path}: could not write the image: {message}")]
    WriteImage { path: PathBuf, message: String },
}

impl CliError {
    /// 2 for bad input (SPEC §5), 1 when the machine could not do the work.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Render(RenderError::NoAdapter(_) | RenderError::RequestDevice { .. } | RenderError::Gpu(_)) => 1,
            CliError::WriteImage { .. } => 1,
            _ => 2,
        }
    }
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
                .map_err(|source| CliError::Override { flag: format!("--stage {stage}"), source })?;
        }
        for assignment in &self.set {
            preset::apply_set(&mut params, assignment)
                .map_err(|source| CliError::Override { flag: format!("--set {assignment}"), source })?;
        }
        let volume_spec = match (&self.volume, &params.volume) {
            (Some(v), _) => v.clone(),
            (None, Some(v)) => resolve_relative(v, self.preset.as_deref()),
            (None, None) => return Err(CliError::NoVolume),
        };
        Ok(ResolvedFrame { params, volume_spec, width, height })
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
pub fn load_volume(spec: &str, params: &RenderParams) -> Result<(Volume, MipChain), CliError> {
    let volume = load::load(spec)?;
    let mips = MipChain::build(&volume);
    let last = mips.level_count() - 1;
    if params.shadow_mip > last {
        eprintln!("warning: shadow_mip = {} clamped to {last}, the last mip level of {spec}", params.shadow_mip);
    }
    Ok((volume, mips))
}

pub fn run_render(args: &RenderArgs) -> Result<(), CliError> {
    let frame = args.frame.resolve()?;
    let (volume, mips) = load_volume(&frame.volume_spec, &frame.params)?;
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

/// One line of `volwb bench --json` (SPEC §5).
#[derive(Debug, serde::Serialize)]
pub struct BenchRecord {
    pub adapter: String,
    pub backend: String,
    pub volume: String,
    pub size: [u32; 2],
    pub stage: String,
    pub mode: String,
    pub steps: u32,
    pub shadow_steps: u32,
    pub shadow_mip: u32,
    pub density: f32,
    pub frames: u32,
    pub gpu_ms: Option<Summary>,
    pub cpu_ms: Summary,
    pub psnr_vs_naive_db: Option<f64>,
    pub upload_ms: f64,
}

fn parse_list<T>(names: &[String], key: &str, parse: impl Fn(&str) -> Option<T>, allowed: &str) -> Result<Vec<T>, CliError> {
    names
        .iter()
        .map(|n| {
            parse(n.trim()).ok_or_else(|| {
                CliError::BadListItem { key: key.to_owned(), value: n.clone(), allowed: allowed.to_owned() }
            })
        })
        .collect()
}

pub fn run_bench(args: &BenchArgs) -> Result<(), CliError> {
    if args.frames == 0 {
        return Err(CliError::BadFrames(0));
    }
    let frame = args.frame.resolve()?;
    let stages = if args.stages.is_empty() {
        vec![frame.params.stage]
    } else {
        parse_list(&args.stages, "--stages", Stage::from_name, "box, texture, average, composite, shadows")?
    };
    let modes = if args.modes.is_empty() {
        vec![frame.params.mode]
    } else {
        parse_list(&args.modes, "--modes", Mode::from_name, "naive, faithful, fast")?
    };
    let steps_list = if args.steps_list.is_empty() { vec![frame.params.steps] } else { args.steps_list.clone() };
    let mut cases = Vec::new();
    for &stage in &stages {
        for &steps in &steps_list {
            for &mode in &modes {
                let mut params = frame.params.clone();
                params.stage = stage;
                params.steps = steps;
                params.mode = mode;
                // Re-validate through the preset rules (e.g. steps range).
                preset::from_toml_str(&preset::to_toml_string(&params), None)?;
                cases.push(params);
            }
        }
    }

    let (volume, mips) = load_volume(&frame.volume_spec, &frame.params)?;
    let mut renderer = OffscreenRenderer::new_headless()?;
    let upload_start = std::time::Instant::now();
    renderer.set_volume(&volume, &mips)?;
    let upload_ms = upload_start.elapsed().as_secs_f64() * 1e3;
    let info = renderer.ctx.adapter_info.clone();
    if !renderer.has_timestamps() && !args.json {
        eprintln!("note: {} has no timestamp queries; gpu_ms is not available, cpu_ms is wall time", info.name);
    }
    if !args.json {
        println!("adapter: {} ({})   volume: {}   size: {}x{}", info.name, backend_name(info.backend), frame.volume_spec, frame.width, frame.height);
        println!("{:<10} {:<9} {:>6} {:>6} {:>4} {:>10} {:>10} {:>10} {:>10} {:>9}", "stage", "mode", "steps", "shadow", "mip", "gpu med", "gpu p95", "wall med", "wall p95", "psnr dB");
    }
    for params in &cases {
        let (w, h) = (frame.width, frame.height);
        for _ in 0..args.warmup {
            renderer.render_timed(params, w, h)?;
        }
        let mut gpu = Vec::new();
        let mut cpu = Vec::new();
        for _ in 0..args.frames {
            let t = renderer.render_timed(params, w, h)?;
            cpu.push(t.cpu_ms);
            gpu.extend(t.gpu_ms);
        }
        let psnr_vs_naive_db = if params.mode == Mode::Naive {
            None
        } else {
            let naive = RenderParams { mode: Mode::Naive, ..params.clone() };
            Some(psnr_rgb(&renderer.render(params, w, h)?, &renderer.render(&naive, w, h)?))
        };
        let record = BenchRecord {
            adapter: info.name.clone(),
            backend: backend_name(info.backend).to_owned(),
            volume: frame.volume_spec.clone(),
            size: [w, h],
            stage: params.stage.name().to_owned(),
            mode: params.mode.name().to_owned(),
            steps: params.steps,
            shadow_steps: params.shadow_steps,
            shadow_mip: params.effective_shadow_mip(mips.level_count()),
            density: params.density,
            frames: args.frames,
            gpu_ms: Summary::of(&gpu),
            cpu_ms: Summary::of(&cpu).expect("at least one frame"),
            psnr_vs_naive_db,
            upload_ms,
        };
        if args.json {
            println!("{}", serde_json::to_string(&record).expect("record serialises"));
        } else {
            let ms = |v: Option<f64>| v.map_or("n/a".to_owned(), |v| format!("{v:.2}"));
            let psnr = match record.psnr_vs_naive_db {
                None => "-".to_owned(),
                Some(p) if p >= IDENTICAL_PSNR_DB => "identical".to_owned(),
                Some(p) => format!("{p:.1}"),
            };
            println!(
                "{:<10} {:<9} {:>6} {:>6} {:>4} {:>10} {:>10} {:>10} {:>10} {:>9}",
                record.stage,
                record.mode,
                record.steps,
                record.shadow_steps,
                record.shadow_mip,
                ms(record.gpu_ms.map(|s| s.median)),
                ms(record.gpu_ms.map(|s| s.p95)),
                ms(Some(record.cpu_ms.median)),
                ms(Some(record.cpu_ms.p95)),
                psnr
            );
        }
    }
    Ok(())
}
