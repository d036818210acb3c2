// The raymarching stages of SPEC §3 and §7, for RGBA volumes and scalar
// volumes classified by a transfer function (SPEC §6), with the lossless
// skipping of the faithful mode and the light volume of the fast mode. The
// entry points; the rest lives in raymarch/ and comes in by `#include`
// (src/render/shader_lib.rs: relative to this file, each file once).
//
// Entry points: vs_main + fs_main draw a frame; vs_segment + fs_segment and
// fs_resolve draw a split stage 5; cs_light_volume fills the fast mode's
// light volume (illumination exp(-shadow) per cell); cs_gradient_volume the
// gradient-opacity volume.

#include "raymarch/prelude.wgsl"
#include "raymarch/classify.wgsl"
#include "raymarch/skipping.wgsl"
#include "raymarch/lighting.wgsl"
#include "raymarch/stages/course.wgsl"
#include "raymarch/stages/projection.wgsl"
#include "raymarch/stages/iso.wgsl"
#include "raymarch/stages/slabs.wgsl"

// One triangle that covers the whole target.
fn full_screen_corner(index: u32) -> vec4f {
    let corner = vec2f(f32((index << 1u) & 2u), f32(index & 2u));
    return vec4f(corner * 2.0 - 1.0, 0.0, 1.0);
}

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> @builtin(position) vec4f {
    return full_screen_corner(index);
}

struct SegmentVertex {
    @builtin(position) position: vec4f,
    // Which pass of a split stage 5 this is (the draw's instance).
    @location(0) @interpolate(flat) segment: u32,
}

@vertex
fn vs_segment(@builtin(vertex_index) index: u32, @builtin(instance_index) instance: u32) -> SegmentVertex {
    return SegmentVertex(full_screen_corner(index), instance);
}

@fragment
fn fs_main(@builtin(position) frag_coord: vec4f) -> @location(0) vec4f {
    let ray = pixel_ray(frag_coord.xy);
    if ray.tmax <= ray.tmin {
        return vec4f(u.background, 1.0);
    }
    let dt = ray.tmax - ray.tmin;

    if STAGE == STAGE_BOX {
        return box_stage(dt);
    }
    if STAGE == STAGE_TEXTURE {
        return texture_stage(ray);
    }

    let seg = dt / f32(u.steps);
    if STAGE == STAGE_MIP || STAGE == STAGE_MINIP {
        return projection(ray, seg);
    }
    if STAGE == STAGE_ISO {
        return isosurface(ray, seg);
    }
    let range = sample_range(ray, seg);

    if STAGE == STAGE_AVERAGE {
        return average(ray, seg, range);
    }

    return display(composite(ray, seg, range.x, range.y, vec4f(0.0)));
}

// A pass of a split stage 5 (composite_segment in stages/course.wgsl), or
// of an out-of-core frame (slab_pass in stages/slabs.wgsl).
@fragment
fn fs_segment(v: SegmentVertex) -> @location(0) vec4f {
    if SUBVOLUME {
        return slab_pass(v.position.xy, v.segment);
    }
    return composite_segment(v.position.xy, v.segment);
}

// The last step of a split stage 5: the composite over the background.
@fragment
fn fs_resolve(@builtin(position) frag_coord: vec4f) -> @location(0) vec4f {
    return resolve_segments(frag_coord.xy);
}

// Fast mode: illumination at the centre of every light-volume cell, computed
// with the same shadow ray as stage 5.
@compute @workgroup_size(8, 8, 1)
fn cs_light_volume(@builtin(global_invocation_id) id: vec3u) {
    let size = u.light_volume_size;
    if any(id >= vec3u(size)) {
        return;
    }
    let uvw = (vec3f(id) + 0.5) / f32(size);
    let p = u.box_min + uvw * (u.box_max - u.box_min);
    // sqrt(exp(-shadow)): more of the 8 bits for the dark, which gamma brightens.
    textureStore(light_volume_out, id, vec4f(exp(-0.5 * shadow_depth(p)), 0.0, 0.0, 1.0));
}

// SPEC §8 gradient opacity: per texel of level 0, its stored value and half
// its central differences one texel apart on each axis, with the
// indices clamped to the volume as the sampler clamps (sample_with_gradient
// reads it; gradient_opacity_at mends the outer half texel).
@compute @workgroup_size(8, 8, 1)
fn cs_gradient_volume(@builtin(global_invocation_id) id: vec3u) {
    let n = vec3i(textureDimensions(volume_level0));
    let i = vec3i(id);
    if any(i >= n) {
        return;
    }
    let last = n - 1;
    let d = vec3f(
        textureLoad(volume_level0, min(i + STEP_X, last), 0).r - textureLoad(volume_level0, max(i - STEP_X, vec3i(0)), 0).r,
        textureLoad(volume_level0, min(i + STEP_Y, last), 0).r - textureLoad(volume_level0, max(i - STEP_Y, vec3i(0)), 0).r,
        textureLoad(volume_level0, min(i + STEP_Z, last), 0).r - textureLoad(volume_level0, max(i - STEP_Z, vec3i(0)), 0).r,
    );
    textureStore(gradient_out, id, vec4f(textureLoad(volume_level0, i, 0).r, 0.5 * d));
}
