// Draws a view's offscreen raymarch image into the egui viewport rect.
// Fed by src/app/view.rs (`BlitPipeline`); image_quad.wgsl is prepended.

@group(0) @binding(0) var image: texture_2d<f32>;
@group(0) @binding(1) var image_sampler: sampler;

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4f {
    return display_output(textureSampleLevel(image, image_sampler, in.uv, 0.0).rgb);
}
