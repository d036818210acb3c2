// Shared by every raymarch module: the pipeline constants, the uniforms, the
// bindings, the ray through a pixel and the box it meets, and the conversion
// to display values. The uniform struct is generated from
// src/render/gpu_data.rs (`RaymarchUniforms`); the bindings' slots are named
// in src/render/raymarch/slots.rs (tests/shader.rs checks they agree).

// STAGE and MODE are pipeline constants: each (stage, mode) pair gets its own
// pipeline, so the naive baseline carries none of the skipping code and every
// variant compiles to just its own loop. STAGE_BOX ... STAGE_ISO and
// MODE_NAIVE, MODE_FAITHFUL, MODE_FAST are their values, numbered in Rust
// (src/render/gpu_data.rs: `stage_constant`, `mode_constant`).
#include "registry:stages"
// The skipping (project key `skipping`) picks SKIP_RANGE and SKIP_CELLS. The
// naive mode gets none of them.
override SKIP_RANGE: bool = false;
override SKIP_CELLS: bool = false;
// A scalar volume: samples are data values, classified by the TF table.
override SCALAR: bool = false;
// SPEC §8: a label volume (or labels.only) marks the samples: their factor
// and colour come from the label table (rows 2 and on of tf_table).
override LABELS: bool = false;
// SPEC §8: the gradient-opacity curve (row 1 of tf_table) scales A.
override GRADIENT_OPACITY: bool = false;
// SPEC §9: stages 3-5 classify each segment by the TF's integral along it.
override PREINTEGRATED: bool = false;
// Out-of-core (src/render/slabs.rs): level 0 (and the labels) are bound as one
// slab at a time, voxels [sub_origin, sub_origin + sub_dims) of the volume,
// and the coarser levels as their own texture (level k of the volume is its
// level k - 1); each pass marches the samples that lie in its slab.
override SUBVOLUME: bool = false;
// The preset keys that are switches of their own (core/src/registry/rows.rs,
// `Shader::Switch`: JITTER, EARLY_TERMINATION, SHADING, ...), as pipeline
// constants: a runtime flag inside the sample loop costs a software
// rasteriser more than the feature saves.
#include "registry:switches"

// `struct Uniforms`, one row of src/render/gpu_data.rs (`RaymarchUniforms`) a
// member: what src/render/ derives (camera, box, encodings, grids), then the
// preset keys the shader reads as they are (core/src/registry/rows.rs,
// `Shader::Uniform`), named after the key: steps (N), density (C), ...
#include "registry:uniforms"

// The bindings, one row of src/render/raymarch/slots.rs (`BINDINGS`) each:
// the bind group layouts are made from the same rows.
#include "registry:bindings"

// Same as camera::MIN_DIR_COMPONENT: keeps 1 / d finite in the slab test.
const MIN_DIR_COMPONENT: f32 = 1e-12;

fn safe_inverse(d: vec3f) -> vec3f {
    let sign = select(vec3f(MIN_DIR_COMPONENT), vec3f(-MIN_DIR_COMPONENT), d < vec3f(0.0));
    return 1.0 / select(d, sign, abs(d) < vec3f(MIN_DIR_COMPONENT));
}

// Slab test against the box [lo, hi]; returns (tmin, tmax) with tmin clamped
// to 0. A miss has tmax <= tmin.
fn intersect_aabb(o: vec3f, d: vec3f, lo: vec3f, hi: vec3f) -> vec2f {
    let inv_d = safe_inverse(d);
    let t1 = (lo - o) * inv_d;
    let t2 = (hi - o) * inv_d;
    let t_near = min(t1, t2);
    let t_far = max(t1, t2);
    let tmin = max(max(max(t_near.x, t_near.y), t_near.z), 0.0);
    let tmax = min(min(t_far.x, t_far.y), t_far.z);
    return vec2f(tmin, tmax);
}

// The volume's box.
fn intersect_box(o: vec3f, d: vec3f) -> vec2f {
    return intersect_aabb(o, d, u.box_min, u.box_max);
}

// SPEC §8: the ray's interval in the kept region, the crop box narrowed by
// each clip plane. A miss has tmax <= tmin.
fn intersect_kept(o: vec3f, d: vec3f) -> vec2f {
    var t = intersect_aabb(o, d, u.cut_min, u.cut_max);
    for (var k = 0u; k < u.clip_count; k++) {
        let plane = u.clip[k];
        let nd = dot(plane.xyz, d);
        let no = dot(plane.xyz, o);
        let at = (plane.w - no) / nd;
        if nd > 0.0 {
            t.y = min(t.y, at);
        } else if nd < 0.0 {
            t.x = max(t.x, at);
        } else if no > plane.w {
            t = vec2f(1.0, 0.0);
        }
    }
    return t;
}

fn texcoord_from_world(p: vec3f) -> vec3f {
    return (p - u.box_min) / (u.box_max - u.box_min);
}

// A volume texture coordinate in the bound level-0 texture: itself, or in
// SUBVOLUME mode the same point in the slab's own coordinates.
fn level0_coord(texcoord: vec3f) -> vec3f {
    if !SUBVOLUME {
        return texcoord;
    }
    return (texcoord * u.volume_dims - u.sub_origin) / u.sub_dims;
}

// Level-0 texel i of the volume (i already inside the volume) in the bound
// level-0 texture (SUBVOLUME: i lies in the slab or its apron).
fn level0_index(i: vec3i) -> vec3i {
    if !SUBVOLUME {
        return i;
    }
    return i - vec3i(u.sub_origin);
}

// Per-pixel sample offset in (0, 1): the blue-noise mask's value at the
// pixel, the tile shifted by the seed and the value moved on by this frame's
// golden-ratio step; or 0.5. Same as reference::jitter_offset (and its shift).
fn sample_offset(pixel: vec2u) -> f32 {
    if !JITTER {
        return 0.5;
    }
    let h = u.jitter_seed * 0x9E3779B9u;
    let tile = textureDimensions(blue_noise);
    let texel = (pixel + vec2u(h >> 26u, (h >> 20u) & 63u)) % tile;
    return fract(textureLoad(blue_noise, texel, 0).r + u.jitter_shift);
}

// The display value of a linear one, in bytes before rounding (the target
// stores it rounded to the nearest byte).
fn display_bytes(linear: vec3f) -> vec3f {
    return clamp(pow(max(linear, vec3f(1e-30)), vec3f(u.inv_gamma)), vec3f(0.0), vec3f(1.0)) * 255.0;
}

// Whether every linear value in [lo, hi] rounds to the same display byte, with
// a margin on both sides (1e-5 linear, a thousandth of a byte) for float
// rounding in the loop's remaining samples, in pow and in the conversion to
// the target's bytes.
fn same_display_byte(lo: vec3f, hi: vec3f) -> bool {
    let low = floor(display_bytes(lo - 1e-5) + (0.5 - 1e-3));
    let high = floor(display_bytes(hi + 1e-5) + (0.5 + 1e-3));
    return all(low == high);
}

// A pixel's primary ray (SPEC §2) clipped to the box: a miss has tmax <= tmin.
struct PixelRay {
    o: vec3f,
    d: vec3f,
    tmin: f32,
    tmax: f32,
    offset: f32, // the samples' offset within their step (jitter)
}

fn pixel_ray(frag_xy: vec2f) -> PixelRay {
    // frag_xy is the pixel centre (px + 0.5, py + 0.5).
    let pixel = frag_xy + u.pixel_offset;
    let sx = (2.0 * pixel.x / u.image_size.x - 1.0) * u.tan_half_fov * u.aspect;
    let sy = (1.0 - 2.0 * pixel.y / u.image_size.y) * u.tan_half_fov;
    let d = normalize(u.forward + sx * u.right + sy * u.up);
    let t = intersect_kept(u.eye, d);
    return PixelRay(u.eye, d, t.x, t.y, sample_offset(vec2u(pixel)));
}

// Sample i of a ray with steps of length seg (SPEC §3: at t = tmin + seg (i + offset)).
fn sample_point(ray: PixelRay, seg: f32, i: u32) -> vec3f {
    return ray.o + (ray.tmin + seg * (f32(i) + ray.offset)) * ray.d;
}

// Where pre-integrated segment j starts and segment j - 1 ends (SPEC §9,
// docs/SPEC.md): half a step before sample j, kept inside the ray's
// [tmin, tmax]. One formula for both, so that a segment's end is the same
// point whether it is read afresh or kept from the sample before.
fn segment_end_t(ray: PixelRay, seg: f32, j: u32) -> f32 {
    return clamp(ray.tmin + seg * (f32(j) + ray.offset - 0.5), ray.tmin, ray.tmax);
}

// The composite over the background, in display space (SPEC §3).
fn display(result: vec4f) -> vec4f {
    let linear = result.rgb + (1.0 - result.a) * u.background_linear;
    // max() keeps pow() away from 0, where some drivers return NaN.
    return vec4f(clamp(pow(max(linear, vec3f(1e-30)), vec3f(u.inv_gamma)), vec3f(0.0), vec3f(1.0)), 1.0);
}
