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
    // SPEC §8: samples whose label factor is 0 are no candidates; a ray
    // with none shows the background. Without labels every sample is one,
    // and the first is the best so far.
    var found = !LABELS;
    var best_p = sample_point(ray, seg, first);
    var best = sample_exact(best_p);
    var best_f = f_order(best);
    var i = first + 1u;
    if LABELS {
        i = first;
    }
    while i < end {
        if MODE != MODE_NAIVE && found {
            // Nothing beats the volume's extreme: stop.
            if (STAGE == STAGE_MIP && best_f >= u.f_hi) || (STAGE == STAGE_MINIP && best_f <= u.f_lo) {
                break;
            }
        }
        let p = sample_point(ray, seg, i);
        if MODE != MODE_NAIVE && found {
            let cell = macrocell_of(voxel_from_world(p));
            if cell_cannot_beat(cell, best_f) {
                i = leap_past_cell(ray.o, ray.d, cell, ray.tmin, seg, ray.offset, i);
                continue;
            }
        }
        let raw = sample_exact(p);
        let f = f_order(raw);
        let better = (STAGE == STAGE_MIP && f > best_f) || (STAGE == STAGE_MINIP && f < best_f);
        if (better || !found) && label_factor(p) != 0.0 {
            best = raw;
            best_f = f;
            best_p = p;
            found = true;
        }
        i++;
    }
    if !found {
        return vec4f(u.background, 1.0);
    }
    let c = classify_at(best_p, best);
    return display(vec4f(c.a * c.rgb, c.a));
}
