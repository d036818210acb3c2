// The isosurface (SPEC §7): search, bisection, lighting.

#include "../classify.wgsl"
#include "../skipping.wgsl"
#include "../lighting.wgsl"

// The isosurface (SPEC §7): the first sample with f >= iso_value, refined by
// 8 bisection steps between it and the sample before, lit and opaque. The
// bisection evaluates f in f32 from the 8 texels of the cell its midpoint is
// in (reloaded only when the midpoint leaves it), instead of a filtered read
// per step (exact in f32 like the CPU reference).
// The search loop only finds the sample; the bisection and the lighting run
// after it, so a software rasteriser runs them once per group of lanes, not
// under a mask at every step where some lane hits.
fn isosurface(ray: PixelRay, seg: f32) -> vec4f {
    // Faithful: the macrocells bound for the iso stage are occupied where a
    // sample can reach the iso value (src/render/volume_texture.rs,
    // iso_grids), so the range and cell skipping leave out only samples
    // below it.
    let range = sample_range(ray, seg);
    var hit: u32;
    if SCALAR {
        hit = first_hit_sampled(ray, seg, range);
    } else {
        hit = first_hit_checked(ray, seg, range);
    }
    if hit == u.steps {
        return vec4f(u.background, 1.0);
    }
    return iso_shade(ray, seg, hit);
}

// The isosurface's pixel for the hit at sample `hit`: the crossing refined
// by bisection from the sample before, lit, in display space.
fn iso_shade(ray: PixelRay, seg: f32, hit: u32) -> vec4f {
    var t_hit = ray.tmin + seg * (f32(hit) + ray.offset);
    // No cell yet: a corner no point of the box has.
    var cell = FCell(vec3f(-2.0), vec4f(0.0), vec4f(0.0));
    if hit > 0u {
        var lo = t_hit - seg;
        var hi = t_hit;
        for (var k = 0u; k < 8u; k++) {
            let mid = 0.5 * (lo + hi);
            let x = trilinear_coordinate(ray.o + mid * ray.d);
            cell = cell_holding(cell, x);
            if f_in_cell(cell, x) >= u.iso_order {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        t_hit = 0.5 * (lo + hi);
    }
    let p = ray.o + t_hit * ray.d;
    var rgb = u.iso_color;
    if !SCALAR {
        rgb = sample_level0(p).rgb;
    }
    if LABELS {
        rgb = apply_label(vec4f(rgb, 1.0), p).rgb;
    }
    let shaded = clamp(lit(rgb, p, ray.d), vec3f(0.0), vec3f(1.0));
    return vec4f(pow(max(shaded, vec3f(1e-30)), vec3f(u.inv_gamma)), 1.0);
}

// The first sample in `range` whose sampled f reaches the iso value
// (u.steps: none). A scalar texture (R16Unorm, R32Float) is filtered in float
// on lavapipe, so this is SPEC's first hit (cranium-iso: 87 dB against the
// independent renderer); the check below costs a scalar volume 15-20 % of
// its frame there, for hits that would not move.
fn first_hit_sampled(ray: PixelRay, seg: f32, range: vec2u) -> u32 {
    let dt = ray.tmax - ray.tmin;
    var i = next_sample(ray.o, ray.d, ray.tmin, dt, seg, ray.offset, range.x, range.y);
    while i < range.y {
        let p = sample_point(ray, seg, i);
        if f_order(sample_level0(p)) >= u.iso_order && label_factor(p) != 0.0 {
            return i;
        }
        i = next_sample(ray.o, ray.d, ray.tmin, dt, seg, ray.offset, i + 1u, range.y);
    }
    return u.steps;
}

// The same with the sampler's error taken out (RGBA8: lavapipe's sampler
// returns 8-bit results, so a blend of alphas 254 and 255 reads 1): the
// sampled f errs by less than u.iso_margin, so below `candidate` a sample is
// no hit, at `sure` or above it is one, and in between the exact f of its
// cell decides.
fn first_hit_checked(ray: PixelRay, seg: f32, range: vec2u) -> u32 {
    let dt = ray.tmax - ray.tmin;
    let candidate = u.iso_order - u.iso_margin;
    let sure = u.iso_order + u.iso_margin;
    var i = next_sample(ray.o, ray.d, ray.tmin, dt, seg, ray.offset, range.x, range.y);
    while i < range.y {
        // Each lane reaches its own candidate before the lanes check theirs
        // together.
        var f = f_order(sample_level0(sample_point(ray, seg, i)));
        while f < candidate {
            i = next_sample(ray.o, ray.d, ray.tmin, dt, seg, ray.offset, i + 1u, range.y);
            if i >= range.y {
                return u.steps;
            }
            f = f_order(sample_level0(sample_point(ray, seg, i)));
        }
        var is_hit = f >= sure;
        if !is_hit {
            let x = trilinear_coordinate(sample_point(ray, seg, i));
            is_hit = f_in_cell(f_cell(floor(x)), x) >= u.iso_order;
        }
        if is_hit && label_factor(sample_point(ray, seg, i)) != 0.0 {
            return i;
        }
        i = next_sample(ray.o, ray.d, ray.tmin, dt, seg, ray.offset, i + 1u, range.y);
    }
    return u.steps;
}

// The trilinear cell that holds x: `cell` while x stays in it (the
// bisection's later steps rarely leave the cell of the step before), else
// the one loaded anew.
fn cell_holding(cell: FCell, x: vec3f) -> FCell {
    let corner = floor(x);
    if all(corner == cell.corner) {
        return cell;
    }
    return f_cell(corner);
}
