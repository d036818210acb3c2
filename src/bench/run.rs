//! Running a bench: the volume upload, interleaved timing of the cases, and
//! each case's measurements beside its frame times (light-volume rebuilds,
//! the light reach, the image against naive's).

use std::time::Instant;

use crate::metrics::psnr_rgb;
use crate::params::{Mode, RenderParams};
use crate::render::{OffscreenRenderer, RenderError};
use crate::volume::Volume;
use crate::volume::mips::MipChain;

use super::cases::BenchCase;
use super::record::{BenchRecord, FrameKeys};
use super::summary::FrameSamples;

/// What uploading the volume cost.
#[derive(Clone, Copy, Debug)]
pub struct Upload {
    /// Volume texture upload including the macrocell grids, wall ms.
    pub upload_ms: f64,
    /// CPU ms of the macrocell grids (all sizes) within it.
    pub grid_build_ms: f64,
}

/// Uploads the volume to `renderer` and times it.
pub fn upload(renderer: &mut OffscreenRenderer, volume: &Volume, mips: &MipChain) -> Result<Upload, RenderError> {
    let start = Instant::now();
    renderer.set_volume(volume, mips)?;
    let upload_ms = start.elapsed().as_secs_f64() * 1e3;
    Ok(Upload { upload_ms, grid_build_ms: renderer.macrocell_build_ms().unwrap_or(0.0) })
}

/// Times every case: warm-up frames for each, then `frames` rounds of one
/// frame per case in turn, so a machine whose speed drifts (a shared or
/// throttled CPU running a software GPU) slows every case alike and their
/// ratios stay meaningful. A fast-mode case whose light-volume size differs
/// from the last one rendered first gets an untimed frame that rebuilds it.
pub fn time_interleaved(
    renderer: &mut OffscreenRenderer,
    cases: &[BenchCase],
    warmup: u32,
    frames: u32,
) -> Result<Vec<FrameSamples>, RenderError> {
    for case in cases {
        for _ in 0..warmup {
            renderer.render_timed(&case.params, case.size.0, case.size.1)?;
        }
    }
    let mut samples: Vec<FrameSamples> = cases.iter().map(|_| FrameSamples::default()).collect();
    let mut light_size = None;
    for _ in 0..frames {
        for (case, out) in cases.iter().zip(&mut samples) {
            let (params, (w, h)) = (&case.params, case.size);
            if case.uses_light_volume() {
                if light_size != Some(params.accel.light_volume_size) {
                    renderer.render_timed(params, w, h)?;
                }
                light_size = Some(params.accel.light_volume_size);
            }
            out.push(renderer.render_timed(params, w, h)?);
        }
    }
    Ok(samples)
}

/// An image against the naive mode's image of the same parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NaiveComparison {
    /// PSNR over RGB (100 when identical).
    pub psnr_db: f64,
    /// Bit-identical to the naive image.
    pub identical: bool,
}

/// Renders `params` and its naive twin and compares them; `None` for a naive case.
pub fn vs_naive(
    renderer: &mut OffscreenRenderer,
    params: &RenderParams,
    width: u32,
    height: u32,
) -> Result<Option<NaiveComparison>, RenderError> {
    if params.mode == Mode::Naive {
        return Ok(None);
    }
    let naive = RenderParams { mode: Mode::Naive, ..params.clone() };
    let (a, b) = (renderer.render(params, width, height)?, renderer.render(&naive, width, height)?);
    Ok(Some(NaiveComparison { psnr_db: psnr_rgb(&a, &b), identical: a == b }))
}

/// The record of one case: its frame times from [`time_interleaved`] (at
/// least one frame), then, measured now, the light-volume rebuild (up to 10
/// times, fast stage 5), the light reach and the image against naive.
pub fn measure_case(
    renderer: &mut OffscreenRenderer,
    case: &BenchCase,
    frames: &FrameSamples,
    frame_count: u32,
    volume_name: &str,
    upload: Upload,
) -> Result<BenchRecord, RenderError> {
    let (params, (w, h)) = (&case.params, case.size);
    let uses_light = case.uses_light_volume();
    let mut light = FrameSamples::default();
    if uses_light {
        // Frames of other cases may have left a light volume of another size.
        renderer.render_timed(params, w, h)?;
        for _ in 0..frame_count.min(10) {
            light.push(renderer.time_light_volume_build(params)?);
        }
    }
    let naive = vs_naive(renderer, params, w, h)?;
    Ok(BenchRecord {
        frame: FrameKeys::new(renderer, volume_name, (w, h), params),
        density: params.density,
        frames: frame_count,
        gpu_ms: frames.gpu_summary(),
        cpu_ms: frames.wall_summary().expect("at least one frame"),
        psnr_vs_naive_db: naive.map(|n| n.psnr_db),
        identical_to_naive: naive.map(|n| n.identical),
        skipping: params.accel.skipping.name().to_owned(),
        macrocell_size: params.accel.macrocell_size,
        light_volume_size: uses_light.then_some(params.accel.light_volume_size),
        early_termination: params.accel.early_termination.then_some(params.accel.termination_threshold),
        jitter: params.accel.jitter,
        grid_build_ms: upload.grid_build_ms,
        light_build_gpu_ms: light.gpu_summary(),
        light_build_wall_ms: light.wall_summary(),
        light_reach_build_ms: renderer.time_light_reach_build(params)?,
        upload_ms: upload.upload_ms,
        varied: case.varied.clone(),
    })
}
