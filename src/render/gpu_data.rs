//! GPU-side structs. Keep in sync with `shaders/raymarch.wgsl`; layouts are
//! asserted below and by the naga test in `tests/shader.rs`.

use glam::{Vec2, Vec3};

use super::segments::SegmentPlan;
use super::volume_texture::VolumeTexture;
use crate::camera::CameraFrame;
use crate::params::{Mode, RenderParams, Stage, Transfer};
use crate::volume::light_reach::ReachOccupancy;

/// `Uniforms` in raymarch.wgsl: every vec3 is followed by a 4-byte scalar so
/// the std140-like uniform layout needs no hidden padding.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct RaymarchUniforms {
    pub eye: Vec3,
    /// A scalar volume's data value of a stored 0 ([`super::volume_texture::ScalarEncoding`]).
    pub data_lo: f32,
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
    /// Data units of a stored 1 above `data_lo`.
    pub data_scale: f32,
    pub volume_dims: Vec3,
    /// The TF range's low end (data value at TF position 0).
    pub tf_lo: f32,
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
    /// `1 / (hi - lo)` of the TF range.
    pub tf_inv_width: f32,
    /// Cells per axis of that grid.
    pub reach_dims: Vec3,
    /// The iso stage's value: data units, or an alpha for RGBA volumes.
    pub iso_value: f32,
    /// The iso surface's colour: the TF's rgb at the iso value (scalar volumes).
    pub iso_color: Vec3,
    pub ambient: f32,
    pub diffuse: f32,
    pub specular: f32,
    pub shininess: f32,
    /// Entries of the TF table minus one.
    pub tf_last: f32,
    /// The smallest and largest f_order any sample of the volume can read
    /// (stored units, widened for rounding): MIP and MinIP stop there.
    pub f_lo: f32,
    pub f_hi: f32,
    /// The brightest a composited sample's rgb can be: 1, or with shading
    /// `ambient + diffuse + specular` (Blinn-Phong of an rgb in [0, 1]); the
    /// lossless termination test bounds what the rest of a ray adds with it.
    pub lit_max: f32,
    pub _pad: u32,
}

const _: () = assert!(std::mem::size_of::<RaymarchUniforms>() == 288);
const _: () = assert!(std::mem::offset_of!(RaymarchUniforms, image_size) == 176);
const _: () = assert!(std::mem::offset_of!(RaymarchUniforms, iso_color) == 240);

/// Shader index of a mode.
pub fn mode_index(mode: Mode) -> u32 {
    match mode {
        Mode::Naive => 0,
        Mode::Faithful => 1,
        Mode::Fast => 2,
    }
}

/// Entries of the GPU's TF table (SPEC §6 asks for at least 1024).
pub const TF_TABLE_SIZE: u32 = 4096;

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
        let (grid_dims, cell) = volume.macrocell_geometry(accel.macrocell_size);
        let shadow_mip = params.effective_shadow_mip(volume.level_count);
        let (reach_dims, reach_cell) = ReachOccupancy::geometry(volume.dims, 2.0 * h);
        let dims_f32 = |d: [u32; 3]| Vec3::new(d[0] as f32, d[1] as f32, d[2] as f32);
        let (data_lo, data_scale) = volume.scalar_encoding().map_or((0.0, 1.0), |e| (e.lo, e.scale));
        let tf_range = volume.data_range.map_or([0.0, 1.0], |r| params.transfer.effective_range(r));
        let iso_value = params.effective_iso_value(volume.data_range);
        let iso_color = params.transfer.rgb_at(Transfer::position(tf_range, iso_value));
        let lighting = &params.lighting;
        Self {
            eye: frame.eye.as_vec3(),
            data_lo,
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
            data_scale,
            volume_dims: dims_f32(volume.dims),
            tf_lo: tf_range[0],
            grid_dims: dims_f32(grid_dims),
            cell_size: cell as f32,
            image_size: Vec2::new(width as f32, height as f32),
            pixel_offset: Vec2::ZERO,
            termination_threshold: accel.termination_threshold,
            jitter_seed: accel.jitter_seed,
            light_volume_size: accel.light_volume_size,
            segment_samples: SegmentPlan::of(params).map_or(params.steps, |plan| plan.samples),
            reach_cell,
            tf_inv_width: 1.0 / (tf_range[1] - tf_range[0]),
            reach_dims: dims_f32(reach_dims),
            iso_value,
            iso_color,
            ambient: lighting.ambient,
            diffuse: lighting.diffuse,
            specular: lighting.specular,
            shininess: lighting.shininess,
            tf_last: (TF_TABLE_SIZE - 1) as f32,
            f_lo: volume.f_extent[0],
            f_hi: volume.f_extent[1],
            lit_max: if params.shading { lighting.ambient + lighting.diffuse + lighting.specular } else { 1.0 },
            _pad: 0,
        }
    }
}
