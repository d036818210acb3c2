//! GPU-side structs. Keep in sync with `shaders/raymarch.wgsl`; layouts are
//! asserted below and by the naga test in `tests/shader.rs`.

use glam::{Vec2, Vec3};

use crate::camera::CameraFrame;
use crate::params::{Mode, RenderParams, Skipping, Stage};
use super::segments::SegmentPlan;
use super::volume_texture::VolumeTexture;

/// `Uniforms` in raymarch.wgsl: every vec3 is followed by a 4-byte scalar so
/// the std140-like uniform layout needs no hidden padding.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct RaymarchUniforms {
    pub eye: Vec3,
    pub stage: u32,
    pub forward: Vec3,
    pub steps: u32,
    pub right: Vec3,
    pub shadow_steps: u32,
    pub up: Vec3,
    pub shadow_mip: f32,
    pub light_dir: Vec3,
    pub density: f32,
    pub box_min: Vec3,
    pub inv_gamma: f32,
    pub box_max: Vec3,
    pub tan_half_fov: f32,
    pub background: Vec3,
    pub aspect: f32,
    pub background_linear: Vec3,
    pub mode: u32,
    pub volume_dims: Vec3,
    pub flags: u32,
    pub grid_dims: Vec3,
    pub cell_size: f32,
    pub image_size: Vec2,
    pub pixel_offset: Vec2,
    pub termination_threshold: f32,
    pub jitter_seed: u32,
    pub light_volume_size: u32,
    /// Primary samples per pass of a split stage 5 ([`crate::render::segments`]).
    pub segment_samples: u32,
    /// World size of one cell of the light-reach grid of the shadow mip level.
    pub reach_cell: Vec3,
    pub _pad1: u32,
    /// Cells per axis of that grid.
    pub reach_dims: Vec3,
    pub _pad2: u32,
}

const _: () = assert!(std::mem::size_of::<RaymarchUniforms>() == 240);
const _: () = assert!(std::mem::offset_of!(RaymarchUniforms, image_size) == 176);

/// `flags` bits, as the shader names them.
pub mod flags {
    pub const JITTER: u32 = 1;
    pub const EARLY_TERMINATION: u32 = 2;
    pub const SKIP_RANGE: u32 = 4;
    pub const SKIP_CELLS: u32 = 8;
}

/// Shader index of a mode.
pub fn mode_index(mode: Mode) -> u32 {
    match mode {
        Mode::Naive => 0,
        Mode::Faithful => 1,
        Mode::Fast => 2,
    }
}

/// Stage index as the shader numbers them.
pub fn stage_index(stage: Stage) -> u32 {
    stage.number() - 1
}

impl RaymarchUniforms {
    /// Uniforms for a `width` x `height` image of `volume` with `params`.
    pub fn new(params: &RenderParams, volume: &VolumeTexture, width: u32, height: u32) -> Self {
        let frame = CameraFrame::new(&params.camera, width, height);
        let h = volume.half_extent;
        let gamma = params.gamma;
        let accel = &params.accel;
        let mut bits = 0;
        if accel.jitter {
            bits |= flags::JITTER;
        }
        if accel.early_termination {
            bits |= flags::EARLY_TERMINATION;
        }
        if matches!(accel.skipping, Skipping::Range | Skipping::Both) {
            bits |= flags::SKIP_RANGE;
        }
        if matches!(accel.skipping, Skipping::Cells | Skipping::Both) {
            bits |= flags::SKIP_CELLS;
        }
        let grid = volume.macrocells(accel.macrocell_size);
        let shadow_mip = params.effective_shadow_mip(volume.level_count);
        let reach_grid = &volume.shadow_grids[shadow_mip as usize];
        let dims_f32 = |d: [u32; 3]| Vec3::new(d[0] as f32, d[1] as f32, d[2] as f32);
        Self {
            eye: frame.eye.as_vec3(),
            stage: stage_index(params.stage),
            forward: frame.forward.as_vec3(),
            steps: params.steps,
            right: frame.right.as_vec3(),
            shadow_steps: params.shadow_steps,
            up: frame.up.as_vec3(),
            shadow_mip: shadow_mip as f32,
            light_dir: params.light_dir.normalize(),
            density: params.density,
            box_min: -h,
            inv_gamma: 1.0 / gamma,
            box_max: h,
            tan_half_fov: frame.tan_half_fov as f32,
            background: params.background,
            aspect: frame.aspect as f32,
            background_linear: params.background.powf(gamma),
            mode: mode_index(params.mode),
            volume_dims: dims_f32(volume.dims),
            flags: bits,
            grid_dims: dims_f32(grid.dims),
            cell_size: grid.cell as f32,
            image_size: Vec2::new(width as f32, height as f32),
            pixel_offset: Vec2::ZERO,
            termination_threshold: accel.termination_threshold,
            jitter_seed: accel.jitter_seed,
            light_volume_size: accel.light_volume_size,
            segment_samples: SegmentPlan::of(params).map_or(params.steps, |plan| plan.samples),
            reach_cell: reach_grid.cell_world,
            _pad1: 0,
            reach_dims: dims_f32(reach_grid.dims),
            _pad2: 0,
        }
    }
}
