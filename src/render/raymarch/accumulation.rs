//! A split stage 5's two composites so far, which its passes ping-pong between.

use super::pipeline::{ACCUMULATION_FORMAT, RaymarchPipeline};
use super::slots;

/// Two RGBA32F images a split stage 5 ping-pongs between: pass k reads one
/// (`reads[j]` binds `views[j]`) and writes the other.
pub(super) struct Accumulation {
    pub(super) size: [u32; 2],
    pub(super) views: [wgpu::TextureView; 2],
    pub(super) reads: [wgpu::BindGroup; 2],
}

impl Accumulation {
    pub(super) fn new(device: &wgpu::Device, pipeline: &RaymarchPipeline, size: [u32; 2]) -> Self {
        let make = |k: usize| {
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some(["raymarch accumulation 0", "raymarch accumulation 1"][k]),
                size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: ACCUMULATION_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            });
            texture.create_view(&Default::default())
        };
        let views = [make(0), make(1)];
        let read = |k: usize| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("raymarch accumulation"),
                layout: &pipeline.accumulation_layout,
                entries: &[wgpu::BindGroupEntry { binding: slots::PREVIOUS, resource: wgpu::BindingResource::TextureView(&views[k]) }],
            })
        };
        let reads = [read(0), read(1)];
        Self { size, views, reads }
    }
}
