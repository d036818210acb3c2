// Out-of-core rendering (src/render/slabs.rs): level 0 is cut along one
// axis into slabs that each fit the GPU budget, and a frame is one pass per
// slab (times the passes of a split stage 5), each continuing the previous
// one's result in an RGBA32F target. Pass k marches exactly the samples of
// SPEC §3 whose position along the axis lies in its slab: the first index
// past a slab plane comes from the same formula in both passes that share
// the plane, so every sample is taken once, in the order a single pass takes
// them (the passes run front to back along the axis for the rays they march;
// a pass marches only the rays whose direction has its sign). A sample near
// a plane reads texels up to the slab's apron, which holds the neighbours'
// voxels.
//
// Stages 3-5 carry their sum or composite from pass to pass. The stages that
// pick one sample carry what they found, marked in .a: PICK_DONE (the
// pixel's display rgb is ready), PICK_CANDIDATE (MIP and MinIP: the best f so
// far in .r and its sample index in .g), or 0 (nothing found yet); -1 is a
// ray that misses. Stage 2 takes the exit point in the slab that holds it,
// iso shades its first hit in the slab of the hit (the apron covers the
// bisection's step back), and MIP and MinIP search in one sweep and colour
// their winner in a second (SLAB_COLOUR), in the slab that holds it.

#include "course.wgsl"
#include "projection.wgsl"
#include "iso.wgsl"

const SLAB_FIRST_DRAW: u32 = 1u;
const SLAB_NO_LO: u32 = 2u;
const SLAB_NO_HI: u32 = 4u;
const SLAB_COLOUR: u32 = 8u;

const PICK_DONE: f32 = 2.0;
const PICK_CANDIDATE: f32 = 3.0;

// The first sample index whose position along slab_axis is past `plane` in
// the ray's direction (steps if none).
fn first_sample_past(ray: PixelRay, seg: f32, plane: f32) -> u32 {
    let a = u.slab_axis;
    let t = (plane - ray.o[a]) * safe_inverse(ray.d)[a];
    return u32(clamp(ceil((t - ray.tmin) / seg - ray.offset), 0.0, f32(u.steps)));
}

// The samples [first, end) of this pass's slab.
fn slab_samples(ray: PixelRay, seg: f32) -> vec2u {
    let along = ray.d[u.slab_axis] >= 0.0;
    // The plane a ray enters the slab by, and the one it leaves by.
    var enter = u.slab_lo;
    var leave = u.slab_hi;
    var open_enter = (u.slab_flags & SLAB_NO_LO) != 0u;
    var open_leave = (u.slab_flags & SLAB_NO_HI) != 0u;
    if !along {
        enter = u.slab_hi;
        leave = u.slab_lo;
        open_enter = (u.slab_flags & SLAB_NO_HI) != 0u;
        open_leave = (u.slab_flags & SLAB_NO_LO) != 0u;
    }
    var first = 0u;
    var end = u.steps;
    if !open_enter {
        first = first_sample_past(ray, seg, enter);
    }
    if !open_leave {
        end = first_sample_past(ray, seg, leave);
    }
    return vec2u(first, end);
}

fn slab_pass(position: vec2f, segment: u32) -> vec4f {
    let ray = pixel_ray(position);
    if ray.tmax <= ray.tmin {
        return vec4f(0.0, 0.0, 0.0, -1.0);
    }
    var start = vec4f(0.0);
    // The first slab's first draw (a split stage 5 draws one instance per
    // segment with the same uniforms) starts from nothing.
    if (u.slab_flags & SLAB_FIRST_DRAW) == 0u || segment > 0u {
        start = textureLoad(previous, vec2i(position), 0);
    }
    let along = ray.d[u.slab_axis] >= 0.0;
    if along != (u.slab_sign > 0.0) {
        return start;
    }
    let composites = STAGE == STAGE_COMPOSITE || STAGE == STAGE_SHADOWS;
    if composites && decided(start) {
        return start;
    }
    let seg = (ray.tmax - ray.tmin) / f32(u.steps);
    if !composites && STAGE != STAGE_AVERAGE {
        if start.a == PICK_DONE {
            return start;
        }
        return slab_pick(ray, seg, start);
    }
    let range = sample_range(ray, seg);
    let slab = slab_samples(ray, seg);
    let begin = segment * u.segment_samples;
    let first = max(max(range.x, slab.x), begin);
    let end = min(min(range.y, slab.y), begin + u.segment_samples);
    if first >= end {
        return start;
    }
    if STAGE == STAGE_AVERAGE {
        return vec4f(average_sum(ray, seg, vec2u(first, end), start.rgb), 0.0);
    }
    return composite(ray, seg, first, end, start);
}

// Whether world point p lies in this pass's slab along slab_axis.
fn in_slab(p: vec3f) -> bool {
    let z = p[u.slab_axis];
    return ((u.slab_flags & SLAB_NO_LO) != 0u || z >= u.slab_lo) && ((u.slab_flags & SLAB_NO_HI) != 0u || z < u.slab_hi);
}

// Stages 2, 6-8 in one slab (see the top of this file).
fn slab_pick(ray: PixelRay, seg: f32, start: vec4f) -> vec4f {
    if STAGE == STAGE_TEXTURE {
        if !in_slab(ray.o + ray.tmax * ray.d) {
            return start;
        }
        return vec4f(texture_stage(ray).rgb, PICK_DONE);
    }
    let slab = slab_samples(ray, seg);
    if STAGE == STAGE_ISO {
        let range = sample_range(ray, seg);
        let searched = vec2u(max(range.x, slab.x), min(range.y, slab.y));
        var hit = u.steps;
        if searched.x < searched.y {
            if SCALAR {
                hit = first_hit_sampled(ray, seg, searched);
            } else {
                hit = first_hit_checked(ray, seg, searched);
            }
        }
        if hit == u.steps {
            return start;
        }
        return vec4f(iso_shade(ray, seg, hit).rgb, PICK_DONE);
    }
    if (u.slab_flags & SLAB_COLOUR) != 0u {
        return colour_winner(ray, seg, start, slab);
    }
    return search_winner(ray, seg, start, slab);
}

// MIP and MinIP's second sweep: the winner's pixel, in the slab that holds it.
fn colour_winner(ray: PixelRay, seg: f32, start: vec4f, slab: vec2u) -> vec4f {
    let winner = u32(start.g);
    if start.a != PICK_CANDIDATE || winner < slab.x || winner >= slab.y {
        return start;
    }
    let p = sample_point(ray, seg, winner);
    let c = classify_at(p, sample_projection(p));
    return vec4f(display(vec4f(c.a * c.rgb, c.a)).rgb, PICK_DONE);
}

// MIP and MinIP's first sweep over this slab's samples (the search of
// `projection`, continued from the slab before).
fn search_winner(ray: PixelRay, seg: f32, start: vec4f, slab: vec2u) -> vec4f {
    var first = slab.x;
    var end = slab.y;
    if SKIP_RANGE {
        let range = sample_range(ray, seg);
        first = max(first, range.x);
        end = min(end, range.y);
    }
    let so_far = Winner(start.a == PICK_CANDIDATE, start.r, u32(start.g));
    let winner = search_winner_in(ray, seg, first, end, so_far);
    if !winner.found {
        return start;
    }
    return vec4f(winner.f, f32(winner.index), 0.0, PICK_CANDIDATE);
}
