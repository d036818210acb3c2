//! The JSON records of `volwb bench --json` and `volwb converge --json`, one
//! per line. Keys are serialised in field order (flattened [`FrameKeys`]
//! first); `tests/cli.rs` holds the order.

use crate::params::RenderParams;
use crate::render::OffscreenRenderer;
use crate::render::context::backend_name;

use super::converge::Sweep;
use super::summary::Summary;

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
    /// The case's `--vary` assignments (`density=4`); left out without
    /// `--vary`, so the default lines keep SPEC §5's keys.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub varied: Vec<String>,
}

/// One line of `volwb converge --json`: one value of a sweep. `steps`,
/// `shadow_steps` and `shadow_mip` are those this row was rendered with.
#[derive(Debug, serde::Serialize)]
pub struct ConvergeRecord {
    #[serde(flatten)]
    pub frame: FrameKeys,
    pub param: &'static str,
    pub value: u32,
    /// SPEC §9 `classification` of this row ("post", "preintegrated").
    pub classification: &'static str,
    /// The swept value whose image is the reference; null against a many-step render.
    pub reference_value: Option<u32>,
    /// The steps of the many-step reference (post, no jitter); null against a swept value.
    pub reference_steps: Option<u32>,
    /// PSNR over RGB against the reference (100 for the reference itself).
    pub psnr_db: f64,
    /// Median GPU pass time (times K for accumulate); `None` (null) without timestamp queries.
    pub gpu_ms: Option<f64>,
    /// Median wall time per frame, encoding to GPU completion (times K for accumulate).
    pub wall_ms: f64,
    /// Timed frames per value.
    pub frames: u32,
}

impl ConvergeRecord {
    /// The records of `sweep`, one per point, swept from `base` at `size` with
    /// `frames` timed frames per value.
    pub fn of_sweep(
        renderer: &OffscreenRenderer,
        volume: &str,
        size: (u32, u32),
        base: &RenderParams,
        sweep: &Sweep,
        frames: u32,
    ) -> Vec<ConvergeRecord> {
        sweep
            .points
            .iter()
            .map(|point| {
                let mut params = base.clone();
                sweep.param.set(&mut params, point.value);
                ConvergeRecord {
                    frame: FrameKeys::new(renderer, volume, size, &params),
                    param: sweep.param.name(),
                    value: point.value,
                    classification: params.classification.name(),
                    reference_value: sweep.reference.value(),
                    reference_steps: sweep.reference.steps(),
                    psnr_db: point.psnr_db,
                    gpu_ms: point.gpu_ms,
                    wall_ms: point.wall_ms,
                    frames,
                }
            })
            .collect()
    }
}
