//! The textures a view derives for stage 5 and gradient opacity: the light
//! volume (fast mode), the light reach and the gradient-opacity volume, with
//! what each was last built from; and the blue-noise mask that jitter reads.

use super::super::gpu_data::RaymarchUniforms;
use super::super::slots::{GRADIENT_VOLUME_FORMAT, LIGHT_VOLUME_FORMAT};
use super::super::texels::{storage_texture_3d, texture_3d};
use crate::params::RenderParams;

/// Workgroup size of `cs_light_volume` (x, y; z is 1): 8 wide so software
/// rasterisers fill their SIMD lanes along x.
pub(super) const LIGHT_WORKGROUP: [u32; 2] = [8, 8];

/// What the light volume was last built from; a change rebuilds it.
#[derive(Clone, Copy, PartialEq)]
pub(super) struct LightKey {
    /// Which TF the shadow samples were classified with ([`TransferState::generation`]).
    pub(super) transfer: u64,
    pub(super) density: u32,
    pub(super) light_dir: [u32; 3],
    pub(super) shadow_steps: u32,
    pub(super) shadow_mip: u32,
    pub(super) size: u32,
}

impl LightKey {
    pub(super) fn of(params: &RenderParams, uniforms: &RaymarchUniforms, transfer: u64) -> Self {
        Self {
            transfer,
            density: params.density.to_bits(),
            light_dir: uniforms.light_dir.to_array().map(f32::to_bits),
            shadow_steps: params.shadow_steps,
            shadow_mip: uniforms.shadow_mip.to_bits(),
            size: params.accel.light_volume_size,
        }
    }
}

pub(super) struct LightVolume {
    pub(super) view: wgpu::TextureView,
    pub(super) size: u32,
}

/// What the light reach was last built from.
#[derive(Clone, Copy, PartialEq)]
pub(super) struct ReachKey {
    pub(super) transfer: u64,
    pub(super) light_dir: [u32; 3],
    pub(super) shadow_mip: u32,
}

/// The light reach of the shadow mip level on the GPU (`R32Float`).
pub(super) struct ReachTexture {
    pub(super) texture: wgpu::Texture,
    pub(super) view: wgpu::TextureView,
    pub(super) dims: [u32; 3],
}

pub(super) fn create_reach_texture(device: &wgpu::Device, dims: [u32; 3]) -> ReachTexture {
    let texture = texture_3d(device, "light reach", dims, wgpu::TextureFormat::R32Float, 1);
    ReachTexture { view: texture.create_view(&Default::default()), texture, dims }
}

/// A gradient-opacity volume of `dims` texels (texture and view).
pub(super) fn create_gradient_volume(device: &wgpu::Device, dims: [u32; 3]) -> (wgpu::Texture, wgpu::TextureView) {
    let texture = storage_texture_3d(device, "gradient volume", dims, GRADIENT_VOLUME_FORMAT);
    let view = texture.create_view(&Default::default());
    (texture, view)
}

/// The 1^3 stand-in bound until gradient opacity is first asked for: a
/// format every adapter filters (`GRADIENT_VOLUME_FORMAT`'s `Rgba32Float`
/// needs `FLOAT32_FILTERABLE`), so frames without gradient opacity bind on
/// any adapter.
pub(super) fn gradient_placeholder(device: &wgpu::Device) -> wgpu::TextureView {
    texture_3d(device, "gradient volume placeholder", [1; 3], wgpu::TextureFormat::Rgba16Float, 1).create_view(&Default::default())
}

pub(super) fn create_light_volume(device: &wgpu::Device, size: u32) -> LightVolume {
    let texture = storage_texture_3d(device, "light volume", [size; 3], LIGHT_VOLUME_FORMAT);
    LightVolume { view: texture.create_view(&Default::default()), size }
}

/// The blue-noise mask ([`crate::blue_noise`]) as an R32Float texture of its
/// offsets: exact f32s, read with `textureLoad`, so each pixel's jitter offset
/// is the reference's bit for bit. `None`: a 1x1 placeholder, for frames
/// without jitter (the shader reads the mask only with `JITTER` on), so that
/// neither the mask's making (about 50 ms, once) nor its upload comes before
/// a frame that asks for it.
pub(super) fn create_blue_noise(device: &wgpu::Device, queue: &wgpu::Queue, mask: bool) -> wgpu::TextureView {
    let (size, texels) = if mask { (crate::blue_noise::SIZE, crate::blue_noise::offsets()) } else { (1, &[0.5f32][..]) };
    let extent = wgpu::Extent3d { width: size, height: size, depth_or_array_layers: 1 };
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("blue noise"),
        size: extent,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::R32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        wgpu::TexelCopyTextureInfo { texture: &texture, mip_level: 0, origin: wgpu::Origin3d::ZERO, aspect: wgpu::TextureAspect::All },
        bytemuck::cast_slice(texels),
        wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(4 * size), rows_per_image: Some(size) },
        extent,
    );
    texture.create_view(&wgpu::TextureViewDescriptor::default())
}
