// MIP and MinIP (SPEC §7), skipping by the macrocells' f ranges.

#include "../classify.wgsl"
#include "../skipping.wgsl"

// Whether no sample in the macrocell of `p` can change a MIP (MinIP) whose
// best f so far is `best` (the first largest wins: an equal one does not).
fn cell_cannot_beat(cell: vec3i, best: f32) -> bool {
    let range = textureLoad(f_ranges, cell, 0).rg;
    if STAGE == STAGE_MIP {
        return range.y <= best;
    }
    return range.x >= best;
}

// MIP and MinIP (SPEC §7): the first sample with the largest (smallest) f
// goes over the background. Faithful: macrocells that cannot beat the best
// so far are leapt over whole (lossless: every sample in them has f no
// better than it).
fn projection(ray: PixelRay, seg: f32) -> vec4f {
    // RGBA MIP: a sample outside the occupied span has f = alpha = 0, which
    // can only win when every sample is 0, and then any winner shows the
    // background; so the span alone gives the same pixel (SKIP_RANGE is set
    // for RGBA MIP only).
    var first = 0u;
    var end = u.steps;
    if SKIP_RANGE {
        let range = sample_range(ray, seg);
        if range.x >= range.y {
            return vec4f(u.background, 1.0);
        }
        first = range.x;
        end = range.y;
    }
    var best = sample_exact(sample_point(ray, seg, first));
    var best_f = f_order(best);
    var i = first + 1u;
    while i < end {
        if MODE != MODE_NAIVE {
            // Nothing beats the volume's extreme: stop.
            if (STAGE == STAGE_MIP && best_f >= u.f_hi) || (STAGE == STAGE_MINIP && best_f <= u.f_lo) {
                break;
            }
        }
        let p = sample_point(ray, seg, i);
        if MODE != MODE_NAIVE {
            let cell = macrocell_of(voxel_from_world(p));
            if cell_cannot_beat(cell, best_f) {
                i = leap_past_cell(ray.o, ray.d, cell, ray.tmin, seg, ray.offset, i);
                continue;
            }
        }
        let raw = sample_exact(p);
        let f = f_order(raw);
        if (STAGE == STAGE_MIP && f > best_f) || (STAGE == STAGE_MINIP && f < best_f) {
            best = raw;
            best_f = f;
        }
        i++;
    }
    let c = classify(best);
    return display(vec4f(c.a * c.rgb, c.a));
}
