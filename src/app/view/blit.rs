//! The blit that draws a view's offscreen image into egui's target.

use egui_wgpu::wgpu;

use crate::render::fullscreen::{begin_pass, fragment_texture_entry, image_pipeline};

const BLIT_SHADER: &str = concat!(include_str!("../../../shaders/image_quad.wgsl"), include_str!("../../../shaders/blit.wgsl"));

/// Draws an offscreen image into the egui target.
pub(super) struct BlitPipeline {
    pub(super) pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
}

impl BlitPipeline {
    pub(super) fn new(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> Self {
        let entries = [
            fragment_texture_entry(0),
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                count: None,
            },
        ];
        let (layout, pipeline) = image_pipeline(device, "blit", BLIT_SHADER, &entries, target_format);
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("blit"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Self { pipeline, layout, sampler }
    }

    /// The bindings that draw `image`.
    pub(super) fn bind_group(&self, device: &wgpu::Device, image: &wgpu::TextureView) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("blit"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(image) },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&self.sampler) },
            ],
        })
    }

    /// Records a pass drawing `image` stretched over all of `target`.
    pub(super) fn draw_into(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        image: &wgpu::TextureView,
        target: &wgpu::TextureView,
    ) {
        let bind_group = self.bind_group(device, image);
        let mut pass = begin_pass(encoder, "blit", target, None);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}
