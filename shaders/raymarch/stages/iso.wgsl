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
    let dt = ray.tmax - ray.tmin;
    var hit = u.steps;
    var i = next_sample(ray.o, ray.d, ray.tmin, dt, seg, ray.offset, range.x, range.y);
    while i < range.y {
        if f_value(sample_primary(sample_point(ray, seg, i))) >= u.iso_value {
            hit = i;
            break;
        }
        i = next_sample(ray.o, ray.d, ray.tmin, dt, seg, ray.offset, i + 1u, range.y);
    }
    if hit == u.steps {
        return vec4f(u.background, 1.0);
    }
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
            if f_value_of_order(f_in_cell(cell, x)) >= u.iso_value {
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
        rgb = sample_primary(p).rgb;
    }
    let shaded = clamp(lit(rgb, p, ray.d), vec3f(0.0), vec3f(1.0));
    return vec4f(pow(max(shaded, vec3f(1e-30)), vec3f(u.inv_gamma)), 1.0);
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
