//! Progressive accumulation in the workbench (issue 24): while a view's
//! parameters, size and volume stay the same and the preset has `jitter` on
//! with `accumulate = K > 1`, the view renders frames k = 0..K-1 (each with
//! `jitter_frame` moved on by k, as `volwb render`) and averages them in
//! linear light on the GPU: `shaders/accumulate.wgsl` adds each finished
//! frame to an f32 running sum and encodes the mean into the image shown,
//! as `core/src/accumulate.rs` does on the CPU. Any change starts at k = 0;
//! after K frames the view stops asking for frames.

use egui_wgpu::wgpu;
use wgpu::util::DeviceExt as _;

use crate::params::RenderParams;

const SHADER: &str = include_str!("../../../shaders/accumulate.wgsl");

/// `AccumulateUniforms` in accumulate.wgsl (keep in sync).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
struct AccumulateUniforms {
    size: [u32; 2],
    frames: u32,
    gamma: f32,
}

const _: () = assert!(std::mem::size_of::<AccumulateUniforms>() == 16);

/// Frames a view of `params` accumulates: the preset's `accumulate` with
/// `jitter` on (without it every frame is the same), 1 during a drag preview.
pub fn frames_of(params: &RenderParams, preview: bool) -> u32 {
    if preview || !params.accel.jitter { 1 } else { params.accumulate.max(1) }
}

/// Bytes of the running sum of a view of `size` (an f32 RGBA a pixel).
pub fn sum_bytes(size: [u32; 2]) -> u64 {
    size[0] as u64 * size[1] as u64 * 16
}

/// The compute pipeline that adds a frame to a view's sum, made once.
pub(super) struct AccumulatePipeline {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
}

impl AccumulatePipeline {
    pub(super) fn new(device: &wgpu::Device) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("accumulate"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry { binding, visibility: wgpu::ShaderStages::COMPUTE, ty, count: None };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("accumulate"),
            entries: &[
                entry(
                    0,
                    wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                ),
                entry(
                    1,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: false },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                ),
                entry(
                    2,
                    wgpu::BindingType::StorageTexture {
                        access: wgpu::StorageTextureAccess::WriteOnly,
                        format: wgpu::TextureFormat::Rgba8Unorm,
                        view_dimension: wgpu::TextureViewDimension::D2,
                    },
                ),
                entry(
                    3,
                    wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: false, min_binding_size: None },
                ),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("accumulate"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("accumulate"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("cs_main"),
            compilation_options: Default::default(),
            cache: None,
        });
        Self { pipeline, layout }
    }
}

/// A view's running sum and the image of its mean, at the view's size.
pub(super) struct AccumTarget {
    /// Held for the bind group's sake.
    _sum: wgpu::Buffer,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    pub(super) texture: wgpu::Texture,
    pub(super) view: wgpu::TextureView,
    pub(super) blit_bind_group: wgpu::BindGroup,
    /// Unique per texture, from the view resources' ids.
    pub(super) texture_id: u64,
    size: [u32; 2],
}

impl AccumTarget {
    /// The sum and mean image of a view whose frames go to `frame_image`.
    pub(super) fn new(
        device: &wgpu::Device,
        pipeline: &AccumulatePipeline,
        frame_image: &wgpu::TextureView,
        size: [u32; 2],
        blit: impl FnOnce(&wgpu::TextureView) -> wgpu::BindGroup,
        texture_id: u64,
    ) -> Self {
        let sum = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("view accumulation sum"),
            size: sum_bytes(size),
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("view accumulation"),
            contents: bytemuck::bytes_of(&AccumulateUniforms { size, frames: 1, gamma: 1.0 }),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let usage = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::STORAGE_BINDING;
        let (texture, view) = crate::render::offscreen::create_image_texture(device, "view accumulated image", size[0], size[1], usage);
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("accumulate"),
            layout: &pipeline.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(frame_image) },
                wgpu::BindGroupEntry { binding: 1, resource: sum.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&view) },
                wgpu::BindGroupEntry { binding: 3, resource: uniforms.as_entire_binding() },
            ],
        });
        let blit_bind_group = blit(&view);
        Self { _sum: sum, uniforms, bind_group, texture, view, blit_bind_group, texture_id, size }
    }

    /// Records adding the finished frame to the sum, which then holds
    /// `frames` frames (1 starts it again), and encoding the mean.
    pub(super) fn record(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        pipeline: &AccumulatePipeline,
        frames: u32,
        gamma: f32,
    ) {
        let uniforms = AccumulateUniforms { size: self.size, frames, gamma };
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&uniforms));
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("accumulate"), timestamp_writes: None });
        pass.set_pipeline(&pipeline.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.dispatch_workgroups(self.size[0].div_ceil(8), self.size[1].div_ceil(8), 1);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn shader_validates() {
        crate::render::raymarch::validate_wgsl(super::SHADER, "shaders/accumulate.wgsl").unwrap();
    }

    #[test]
    fn frames_need_jitter_and_stillness() {
        let mut p = crate::params::RenderParams { accumulate: 4, ..Default::default() };
        assert_eq!(super::frames_of(&p, false), 1, "without jitter every frame is the same");
        p.accel.jitter = true;
        assert_eq!(super::frames_of(&p, false), 4);
        assert_eq!(super::frames_of(&p, true), 1, "a drag preview does not accumulate");
    }
}
