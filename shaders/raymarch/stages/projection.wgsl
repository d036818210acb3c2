// MIP and MinIP (SPEC §7), skipping by the macrocells' f ranges.

// COARSE_RANGE_FACTOR (fine cells per coarse cell edge in f_ranges' .ba) is
// generated from src/render/volume_texture.rs into registry:stages.

#include "../classify.wgsl"
#include "../skipping.wgsl"

// Whether no sample in a cell whose f range is `range` can change a MIP
// (MinIP) whose best f so far is `best` (the first largest wins: an equal
// one does not).
fn cannot_beat(range: vec2f, best: f32) -> bool {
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
    let winner = search_winner_in(ray, seg, first, end, Winner(false, 0.0, 0u));
    if !winner.found {
        return vec4f(u.background, 1.0);
    }
    let p = sample_point(ray, seg, winner.index);
    let c = classify_at(p, sample_projection(p));
    return display(vec4f(c.a * c.rgb, c.a));
}

// The best sample so far of a MIP or MinIP.
struct Winner {
    found: bool,
    f: f32,
    index: u32,
}

// Samples [first, end) searched after `winner`: the first sample with the
// largest (smallest) f that is a candidate (SPEC §8: samples whose label
// factor is 0 are none; a ray with none shows the background). Faithful:
// macrocells that cannot beat the best so far are leapt over whole, first
// the coarse cell of COARSE_RANGE_FACTOR^3 of them that holds the sample,
// else the sample's own cell, and the volume's extreme stops the search.
fn search_winner_in(ray: PixelRay, seg: f32, first: u32, end: u32, winner: Winner) -> Winner {
    var best = winner;
    var i = first;
    while i < end {
        if MODE != MODE_NAIVE && best.found {
            if (STAGE == STAGE_MIP && best.f >= u.f_hi) || (STAGE == STAGE_MINIP && best.f <= u.f_lo) {
                break;
            }
        }
        let p = sample_point(ray, seg, i);
        if MODE != MODE_NAIVE && best.found {
            // The fine cell's range in .rg, its coarse cell's in .ba.
            let cell = macrocell_of(voxel_from_world(p));
            let ranges = textureLoad(f_ranges, cell, 0);
            if cannot_beat(ranges.ba, best.f) {
                let coarse = cell / i32(COARSE_RANGE_FACTOR);
                i = leap_past_cells(ray.o, ray.d, coarse, u.cell_size * f32(COARSE_RANGE_FACTOR), ray.tmin, seg, ray.offset, i);
                continue;
            }
            if cannot_beat(ranges.rg, best.f) {
                i = leap_past_cell(ray.o, ray.d, cell, ray.tmin, seg, ray.offset, i);
                continue;
            }
        }
        let f = f_order(sample_projection(p));
        let better = (STAGE == STAGE_MIP && f > best.f) || (STAGE == STAGE_MINIP && f < best.f);
        if (better || !best.found) && label_factor(p) != 0.0 {
            best = Winner(true, f, i);
        }
        i++;
    }
    return best;
}
