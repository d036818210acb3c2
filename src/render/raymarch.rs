//! The raymarch pass: its pipeline (from `shaders/raymarch.wgsl`) and the
//! per-view uniform buffer + bind group.

use super::RenderError;
use super::gpu_data::RaymarchUniforms;
use super::volume_texture::VolumeTexture;

/// The shader as built into the binary.
pub const SHADER_SOURCE: &str = include_str!("../../shaders/raymarch.wgsl");
/// Where the shader lives in the source tree (hot reload, error messages).
pub const SHADER_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/raymarch.wgsl");

/// Checks WGSL with naga, the same front end wgpu uses, so a broken shader
/// gives a readable error instead of a device error.
pub fn validate_wgsl(source: &str, path: &str) -> Result<(), RenderError> {
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| RenderError::Shader { path: path.to_owned(), message: e.emit_to_string(source) })?;
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
        .validate(&module)
        .map_err(|e| RenderError::Shader { path: path.to_owned(), message: e.emit_to_string(source) })?;
    Ok(())
}

pub struct RaymarchPipeline {
    pub pipeline: wgpu::RenderPipeline,
    pub bind_group_layout: wgpu::BindGroupLayout,
    pub target_format: wgpu::TextureFormat,
}

impl RaymarchPipeline {
    /// Builds the pipeline from WGSL `source` (validated first) for targets of `target_format`.
    pub fn new(device: &wgpu::Device, source: &str, path: &str, target_format: wgpu::TextureFormat) -> Result<Self, RenderError> {
        validate_wgsl(source, path)?;
        // Anything naga let through but the backend refuses is caught here
        // instead of becoming an uncaptured device error.
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("raymarch"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("raymarch"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<RaymarchUniforms>() as u64),
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D3,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("raymarch"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("raymarch"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: target_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        if let Some(error) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Shader { path: path.to_owned(), message: error.to_string() });
        }
        Ok(Self { pipeline, bind_group_layout, target_format })
    }

    /// The built-in shader.
    pub fn builtin(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> Result<Self, RenderError> {
        Self::new(device, SHADER_SOURCE, SHADER_PATH, target_format)
    }
}

/// One view's uniforms and bindings (a compare layout has one per view).
pub struct RaymarchBindings {
    uniform_buffer: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

impl RaymarchBindings {
    pub fn new(device: &wgpu::Device, pipeline: &RaymarchPipeline, volume: &VolumeTexture) -> Self {
        let uniform_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("raymarch uniforms"),
            size: std::mem::size_of::<RaymarchUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("raymarch"),
            layout: &pipeline.bind_group_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: uniform_buffer.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&volume.view) },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&volume.sampler) },
            ],
        });
        Self { uniform_buffer, bind_group }
    }

    pub fn write(&self, queue: &wgpu::Queue, uniforms: &RaymarchUniforms) {
        queue.write_buffer(&self.uniform_buffer, 0, bytemuck::bytes_of(uniforms));
    }

    /// Records the full-screen draw into an open pass.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, pipeline: &RaymarchPipeline) {
        pass.set_pipeline(&pipeline.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}
