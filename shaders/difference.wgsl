// The compare mode's difference view: min(1, |A - B| * gain) per RGB channel
// of two views' offscreen images (display-space bytes), drawn into the egui
// viewport rect. Fed by src/app/difference.rs; the export does the same on the
// CPU (`compare::difference_image`).

// image_quad.wgsl is prepended (full-screen triangle, sRGB decode).

struct DifferenceUniforms {
    gain: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

@group(0) @binding(0) var image_a: texture_2d<f32>;
@group(0) @binding(1) var image_b: texture_2d<f32>;
@group(0) @binding(2) var<uniform> u: DifferenceUniforms;

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4f {
    // Nearest texel of each image (both have the same size), so the shown
    // difference is that of the very bytes the PSNR is computed from.
    let size = vec2f(textureDimensions(image_a));
    let texel = vec2i(clamp(in.uv * size, vec2f(0.0), size - 1.0));
    let a = textureLoad(image_a, texel, 0).rgb;
    let b = textureLoad(image_b, texel, 0).rgb;
    return display_output(min(abs(a - b) * u.gain, vec3f(1.0)));
}
