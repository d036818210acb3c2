// Shared by blit.wgsl and difference.wgsl (prepended to each in
// src/app/view.rs and src/app/difference.rs): one full-screen triangle with
// image coordinates, and the sRGB decode of display-space bytes.

// The images hold display-space bytes. On an sRGB target the hardware encodes
// on write, so decode first to keep the bytes unchanged.
override decode_srgb: bool = false;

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

// A display-space colour as the target needs it, opaque.
fn display_output(c: vec3f) -> vec4f {
    if decode_srgb {
        return vec4f(linear_from_srgb(c), 1.0);
    }
    return vec4f(c, 1.0);
}
