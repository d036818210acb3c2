// Sampling the volume and classifying samples: trilinear (the sampler, or
// exact in f32), the TF lookup, and f of SPEC §7.

#include "prelude.wgsl"

fn sample_level(p: vec3f, level: f32) -> vec4f {
    return textureSampleLevel(volume_texture, volume_sampler, texcoord_from_world(p), level);
}

// A primary sample, unclassified: trilinear on level 0 (RGBA, or a scalar
// volume's stored value in .r).
fn sample_primary(p: vec3f) -> vec4f {
    return textureSampleLevel(volume_level0, volume_sampler, texcoord_from_world(p), 0.0);
}

// A primary sample computed in f32 from the 8 texels with nested lerps
// a + t (b - a), as the CPU reference does, instead of the sampler's
// fixed-point weights: for MIP and MinIP, which pick one sample by comparing
// values, where a sampler's rounding changes which of equal samples wins (on
// lavapipe it cost 40 dB against 100 on house64-mip). Eight loads cost about
// four sampler reads there, so the isosurface, whose crossing moves only by
// the rounding, keeps the sampler.
fn sample_exact(p: vec3f) -> vec4f {
    let last = vec3i(u.volume_dims) - 1;
    let x = texcoord_from_world(p) * u.volume_dims - 0.5;
    let x0 = floor(x);
    let t = x - x0;
    let i0 = clamp(vec3i(x0), vec3i(0), last);
    let i1 = clamp(vec3i(x0) + 1, vec3i(0), last);
    let c00 = lerp4(textureLoad(volume_level0, vec3i(i0.x, i0.y, i0.z), 0), textureLoad(volume_level0, vec3i(i1.x, i0.y, i0.z), 0), t.x);
    let c10 = lerp4(textureLoad(volume_level0, vec3i(i0.x, i1.y, i0.z), 0), textureLoad(volume_level0, vec3i(i1.x, i1.y, i0.z), 0), t.x);
    let c01 = lerp4(textureLoad(volume_level0, vec3i(i0.x, i0.y, i1.z), 0), textureLoad(volume_level0, vec3i(i1.x, i0.y, i1.z), 0), t.x);
    let c11 = lerp4(textureLoad(volume_level0, vec3i(i0.x, i1.y, i1.z), 0), textureLoad(volume_level0, vec3i(i1.x, i1.y, i1.z), 0), t.x);
    return lerp4(lerp4(c00, c10, t.y), lerp4(c01, c11, t.y), t.z);
}

// a + t (b - a): exactly a (and b) when a == b, unlike mix().
fn lerp4(a: vec4f, b: vec4f, t: f32) -> vec4f {
    return a + t * (b - a);
}

// The TF at position x in [0, 1]: linear between the table's entries.
fn transfer(x: f32) -> vec4f {
    let last = u32(u.tf_last);
    let position = x * u.tf_last;
    let i = min(u32(position), last);
    let f = position - f32(i);
    let a = textureLoad(tf_table, vec2u(i, 0u), 0);
    let b = textureLoad(tf_table, vec2u(min(i + 1u, last), 0u), 0);
    return mix(a, b, f);
}

// The data value of a scalar sample (SPEC §6).
fn data_value(raw: vec4f) -> f32 {
    return u.data_lo + raw.r * u.data_scale;
}

// Straight (rgb, A) of a sample (SPEC §6: post-classification).
fn classify(raw: vec4f) -> vec4f {
    if !SCALAR {
        return raw;
    }
    return transfer(clamp((data_value(raw) - u.tf_lo) * u.tf_inv_width, 0.0, 1.0));
}

// f of SPEC §7, up to a positive scale and offset (what MIP, MinIP and the
// gradient compare): the stored value of a scalar volume, alpha of RGBA.
fn f_order(raw: vec4f) -> f32 {
    if SCALAR {
        return raw.r;
    }
    return raw.a;
}

// f of SPEC §7 in its own units: the data value, or alpha.
fn f_value(raw: vec4f) -> f32 {
    if SCALAR {
        return data_value(raw);
    }
    return raw.a;
}
