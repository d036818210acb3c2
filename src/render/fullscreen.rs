//! The one shape of render pipeline volwb draws with: a single full-screen
//! triangle (no vertex buffers) and a fragment shader writing one colour
//! target without blending (`vs_main` and `fs_main` unless told otherwise). The raymarch variants, the blit and the
//! difference view differ only in module, layout, constants and format.

/// The entry points of a plain full-screen pipeline: `vs_main`, `fs_main`.
pub const MAIN_ENTRIES: [&str; 2] = ["vs_main", "fs_main"];

/// Builds the full-screen pipeline of `module` with pipeline constants
/// `constants` and entry points `[vertex, fragment]` (usually [`MAIN_ENTRIES`]).
pub fn fullscreen_pipeline(
    device: &wgpu::Device,
    label: &str,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    constants: &[(&str, f64)],
    target_format: wgpu::TextureFormat,
    [vertex_entry, fragment_entry]: [&str; 2],
) -> wgpu::RenderPipeline {
    let options = wgpu::PipelineCompilationOptions { constants, ..Default::default() };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
        vertex: wgpu::VertexState { module, entry_point: Some(vertex_entry), compilation_options: options.clone(), buffers: &[] },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(fragment_entry),
            compilation_options: options,
            targets: &[Some(wgpu::ColorTargetState { format: target_format, blend: None, write_mask: wgpu::ColorWrites::ALL })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// A render pass that clears `target` and stores what it draws.
pub fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    target: &wgpu::TextureView,
    timestamp_writes: Option<wgpu::RenderPassTimestampWrites<'_>>,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::BLACK), store: wgpu::StoreOp::Store },
        })],
        depth_stencil_attachment: None,
        timestamp_writes,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// A 2D float texture the fragment stage samples, at `binding`.
pub fn fragment_texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

/// The pipeline of a shader that draws images into a view's target (its
/// `source` starts with `shaders/image_quad.wgsl`), with the layout of its one
/// bind group of `entries`, and its `decode_srgb` constant set from
/// `target_format`: the blit and the difference view.
pub fn image_pipeline(
    device: &wgpu::Device,
    label: &str,
    source: &str,
    entries: &[wgpu::BindGroupLayoutEntry],
    target_format: wgpu::TextureFormat,
) -> (wgpu::BindGroupLayout, wgpu::RenderPipeline) {
    let module =
        device.create_shader_module(wgpu::ShaderModuleDescriptor { label: Some(label), source: wgpu::ShaderSource::Wgsl(source.into()) });
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(label), entries });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let constants = [("decode_srgb", if target_format.is_srgb() { 1.0 } else { 0.0 })];
    let pipeline = fullscreen_pipeline(device, label, &module, &pipeline_layout, &constants, target_format, MAIN_ENTRIES);
    (layout, pipeline)
}
