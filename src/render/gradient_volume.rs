//! The fast mode's gradient volume: per level-0 voxel, the direction of the
//! central-difference gradient of f (SPEC §7, one voxel apart: per axis
//! `(f[i + 1] - f[i - 1]) / 2 h`, the neighbours clamped to the volume), built
//! once per volume and view by `cs_gradient_volume` when lighting first needs
//! it, and read with one filtered sample in place of the gradient's six.
//!
//! SPEC's difference `f(x + h) - f(x - h)` of the trilinear f is exactly the
//! trilinear interpolation of these per-voxel differences (both samples have
//! the same weights); the volume holds their directions (only the direction
//! lights a sample) as 8-bit unorm, `128 + 127 n`, with alpha 1 where the
//! gradient is not zero, so a read among flat voxels stays unlit as SPEC
//! says. It differs from naive by blending unit directions instead of
//! gradients, by the 8 bits and at the outermost half voxel of the box: the
//! fast mode states its PSNR against naive (README, Performance). 8-bit unorm
//! is the format llvmpipe filters fastest: with `Rgba16Float` the one read
//! cost what the six samples do.

/// The gradient volume's format: filterable and writable as storage on every
/// adapter.
pub const GRADIENT_VOLUME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Workgroup size of `cs_gradient_volume` (x, y; z is 1).
pub const GRADIENT_WORKGROUP: [u32; 2] = [8, 8];

pub struct GradientVolume {
    pub view: wgpu::TextureView,
    /// Texels per axis (a 1^3 placeholder until a frame needs the volume).
    pub dims: [u32; 3],
}

impl GradientVolume {
    pub fn new(device: &wgpu::Device, dims: [u32; 3]) -> Self {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("gradient volume"),
            size: wgpu::Extent3d { width: dims[0], height: dims[1], depth_or_array_layers: dims[2] },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format: GRADIENT_VOLUME_FORMAT,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::STORAGE_BINDING,
            view_formats: &[],
        });
        Self { view: texture.create_view(&Default::default()), dims }
    }

    /// Workgroups of `cs_gradient_volume` that cover the volume.
    pub fn workgroups(&self) -> [u32; 3] {
        [self.dims[0].div_ceil(GRADIENT_WORKGROUP[0]), self.dims[1].div_ceil(GRADIENT_WORKGROUP[1]), self.dims[2]]
    }
}
