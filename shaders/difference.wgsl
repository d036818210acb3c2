// The compare mode's difference view: min(1, |A - B| * gain) per RGB channel
// of two views' offscreen images (display-space bytes), drawn into the egui
// viewport rect. Fed by src/app/difference.rs; the export does the same on the
// CPU (`compare::difference_image`).

// As in blit.wgsl: on an sRGB target, decode so the bytes arrive unchanged.
override decode_srgb: bool = false;

struct DifferenceUniforms {
    gain: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

@group(0) @binding(0) var image_a: texture_2d<f32>;
@group(0) @binding(1) var image_b: texture_2d<f32>;
@group(0) @binding(2) var<uniform> u: DifferenceUniforms;

struct VertexOut {
    @builtin(position) position: vec4f,
    @location(0) uv: vec2f,
}

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOut {
    let corner = vec2f(f32((index << 1u) & 2u), f32(index & 2u));
    var out: VertexOut;
    out.position = vec4f(corner * 2.0 - 1.0, 0.0, 1.0);
    out.uv = vec2f(corner.x, 1.0 - corner.y);
    return out;
}

fn linear_from_srgb(c: vec3f) -> vec3f {
    let low = c / 12.92;
    let high = pow((c + 0.055) / 1.055, vec3f(2.4));
    return select(high, low, c <= vec3f(0.04045));
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4f {
    // Nearest texel of each image (both have the same size), so the shown
    // difference is that of the very bytes the PSNR is computed from.
    let size = vec2f(textureDimensions(image_a));
    let texel = vec2i(clamp(in.uv * size, vec2f(0.0), size - 1.0));
    let a = textureLoad(image_a, texel, 0).rgb;
    let b = textureLoad(image_b, texel, 0).rgb;
    let d = min(abs(a - b) * u.gain, vec3f(1.0));
    if decode_srgb {
        return vec4f(linear_from_srgb(d), 1.0);
    }
    return vec4f(d, 1.0);
}
