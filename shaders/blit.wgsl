// Draws a view's offscreen raymarch image into the egui viewport rect.
// Fed by src/app/view.rs (`BlitPipeline`).

// The raymarch image holds display-space bytes. On an sRGB target the
// hardware encodes on write, so decode first to keep the bytes unchanged.
override decode_srgb: bool = false;

@group(0) @binding(0) var image: texture_2d<f32>;
@group(0) @binding(1) var image_sampler: sampler;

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
    let c = textureSampleLevel(image, image_sampler, in.uv, 0.0);
    if decode_srgb {
        return vec4f(linear_from_srgb(c.rgb), 1.0);
    }
    return vec4f(c.rgb, 1.0);
}
