// Lossless skipping: the macrocell walk, the occupied span, the next sample
// outside empty cells, the leap over a cell, and the termination test.

#include "prelude.wgsl"

fn macrocell_of(voxel: vec3f) -> vec3i {
    return clamp(vec3i(floor(voxel / u.cell_size)), vec3i(0), vec3i(u.grid_dims) - 1);
}

const DISTANCE_MASK: u32 = 0xffu;
const SUB_BOX_SHIFT: u32 = 8u;
const SUB_BOX_STEPS: f32 = 8.0;

fn cell_occupied(cell: vec3i) -> bool {
    return (textureLoad(macrocells, cell, 0).r & DISTANCE_MASK) == 0u;
}

// Voxel coordinates (level 0, texel units) of a world point.
fn voxel_from_world(p: vec3f) -> vec3f {
    return texcoord_from_world(p) * u.volume_dims;
}

// Leaps through the macrocells from `start` along `dir` (unit length in world
// space) for at most `length` and returns the distance at which the ray first
// enters the sub-box of an occupied cell (0 if `start` is in one), or -1 when
// it meets none. Each step jumps to where the ray leaves the cube of cells
// around the current one that the empty distance guarantees empty (far from
// anything that is a few steps for the whole ray: on a software rasteriser the
// walk's cost is its longest lane), or past an occupied cell whose sub-box the
// ray misses.
fn first_occupied(start: vec3f, dir: vec3f, length: f32) -> f32 {
    // The walk runs in macrocell units: cell c spans [c, c + 1) on each axis.
    let cell_per_world = u.volume_dims / ((u.box_max - u.box_min) * u.cell_size);
    let origin = (start - u.box_min) * cell_per_world; // at distance 0
    let cdir = dir * cell_per_world;
    let inv = safe_inverse(cdir);
    // The corner of a cell the ray leaves it through: +1 where it moves up an
    // axis (or not at all, as safe_inverse takes that sign), 0 where down.
    let ahead = select(vec3f(1.0), vec3f(0.0), cdir < vec3f(0.0));
    let outward = 2.0 * ahead - 1.0;
    let grid_max = vec3i(u.grid_dims) - 1;
    // Past a cube's face by a ten-thousandth of a voxel, so the next lookup is
    // in the next cell; far less than the slack fs_main widens the span by.
    let nudge = 1e-4 / (u.cell_size * max(max(abs(cdir.x), abs(cdir.y)), abs(cdir.z)));
    var t = 0.0;
    for (var k = 0u; k < 512u; k++) {
        let cell = clamp(vec3i(floor(origin + t * cdir)), vec3i(0), grid_max);
        let corner = vec3f(cell);
        let word = textureLoad(macrocells, cell, 0).r;
        let distance = word & DISTANCE_MASK;
        if distance == 0u {
            let fields = vec3u(word >> SUB_BOX_SHIFT, word >> (SUB_BOX_SHIFT + 4u), word >> (SUB_BOX_SHIFT + 8u));
            let box_lo = corner + vec3f(fields & vec3u(15u)) * (1.0 / SUB_BOX_STEPS);
            let box_hi = corner + vec3f((fields >> vec3u(12u)) & vec3u(15u)) * (1.0 / SUB_BOX_STEPS);
            let ta = (box_lo - origin) * inv;
            let tb = (box_hi - origin) * inv;
            let t_in = max(max(max(min(ta.x, tb.x), min(ta.y, tb.y)), min(ta.z, tb.z)), t);
            let t_out = min(min(max(ta.x, tb.x), max(ta.y, tb.y)), max(ta.z, tb.z));
            // The tolerance keeps a ray that grazes the box counted as inside.
            if t_in <= t_out + 4.0 * nudge {
                return t_in;
            }
        }
        // Leave the cube of cells within distance - 1 (an occupied cell whose
        // sub-box the ray misses: the cell itself).
        let r = f32(max(distance, 1u) - 1u);
        let t_far = (corner + ahead + r * outward - origin) * inv;
        t = max(min(min(t_far.x, t_far.y), t_far.z), t) + max(nudge, t * 1e-6);
        if t >= length {
            return -1.0;
        }
    }
    // Out of steps (not expected): march from here, which is always safe.
    return t;
}

// The span [t_first, t_last] of the ray inside [tmin, tmax] from entering its
// first occupied sub-box to leaving its last one (t_first > t_last when it
// meets none): one walk from each end, each stopping at the first sub-box.
fn occupied_span(o: vec3f, d: vec3f, tmin: f32, tmax: f32) -> vec2f {
    let length = tmax - tmin;
    let from_front = first_occupied(o + tmin * d, d, length);
    if from_front < 0.0 {
        return vec2f(1.0, 0.0);
    }
    let from_back = first_occupied(o + tmax * d, -d, length - from_front);
    // The back walk stops at the latest where the front one did (a sub-box
    // entry may land a rounding error beyond it, or the walk find nothing).
    return vec2f(tmin + from_front, tmax - clamp(from_back, 0.0, length - from_front));
}

// The index of the first sample past the empty macrocell `cell` that sample i
// (at `p`) lies in: every sample before it is in the same empty cell, so
// leaping over them adds exactly nothing.
fn leap_past_cell(o: vec3f, d: vec3f, cell: vec3i, tmin: f32, seg: f32, offset: f32, i: u32) -> u32 {
    return leap_past_cells(o, d, cell, u.cell_size, tmin, seg, offset, i);
}

// leap_past_cell for a cell of `size` voxels per edge (cell c spans voxels
// [c size, (c + 1) size), cut at the volume's far faces).
fn leap_past_cells(o: vec3f, d: vec3f, cell: vec3i, size: f32, tmin: f32, seg: f32, offset: f32, i: u32) -> u32 {
    let world_per_voxel = (u.box_max - u.box_min) / u.volume_dims;
    let cell_min = u.box_min + vec3f(cell) * size * world_per_voxel;
    let cell_max = min(cell_min + size * world_per_voxel, u.box_max);
    let inv = safe_inverse(d);
    let t_far = max((cell_min - o) * inv, (cell_max - o) * inv);
    let t_exit = min(min(t_far.x, t_far.y), t_far.z);
    let next = ceil((t_exit - tmin) / seg - offset);
    return max(u32(max(next, 0.0)), i + 1u);
}

// Sample i, or with cell skipping the first sample at or after i that is not
// inside an empty macrocell (leaping a whole cell per lookup); `end` if none.
fn next_sample(o: vec3f, d: vec3f, tmin: f32, dt: f32, seg: f32, offset: f32, i: u32, end: u32) -> u32 {
    var k = i;
    if !SKIP_CELLS {
        return k;
    }
    while k < end {
        let p = o + (tmin + seg * (f32(k) + offset)) * d;
        let cell = macrocell_of(voxel_from_world(p));
        if cell_occupied(cell) {
            return k;
        }
        k = leap_past_cell(o, d, cell, tmin, seg, offset, k);
    }
    return end;
}

// With pre-integration (SPEC §9): the first sample at or after i whose
// segment can add something; `end` if none. A segment whose two ends lie in
// one box of empty macrocells adds exactly nothing: its ends' values lie in
// the union of those cells' value ranges (neighbouring cells share texels,
// so the union is one interval), where the TF's alpha and the running
// integral's entries are 0 and flat (scalar_skip's test), and the segment
// takes the values between its ends. The box is the cube of cells that the
// front end's empty distance guarantees empty; the segments whose back end
// also lies in it are leapt over at once. After a leap the last segment
// leapt over is returned instead (it lies in the box too, so it adds
// nothing): classify_step reads its back end, the front end of the first
// segment that can add something, and classifies it as transparent.
fn next_segment(ray: PixelRay, seg: f32, i: u32, end: u32) -> u32 {
    var k = i;
    if !SKIP_CELLS {
        return k;
    }
    let world_per_voxel = (u.box_max - u.box_min) / u.volume_dims;
    let world_per_cell = u.cell_size * world_per_voxel;
    let inv = safe_inverse(ray.d);
    while k < end {
        let front = ray.o + segment_end_t(ray, seg, k) * ray.d;
        let cell = macrocell_of(voxel_from_world(front));
        let distance = textureLoad(macrocells, cell, 0).r & DISTANCE_MASK;
        if distance == 0u {
            return last_leapt(i, k);
        }
        let r = f32(distance - 1u);
        let cube_min = u.box_min + (vec3f(cell) - r) * world_per_cell;
        let cube_max = u.box_min + (vec3f(cell) + r + 1.0) * world_per_cell;
        let t_far = max((cube_min - ray.o) * inv, (cube_max - ray.o) * inv);
        let t_exit = min(min(t_far.x, t_far.y), t_far.z);
        // The last segment end j at or before t_exit (all of them once the
        // cube holds the rest of the ray): segments k..j-1 lie in the cube.
        var j = end;
        if t_exit < ray.tmax {
            j = min(u32(max(floor((t_exit - ray.tmin) / seg - ray.offset + 0.5), 0.0)), end);
        }
        if j <= k {
            return last_leapt(i, k);
        }
        k = j;
    }
    return end;
}

// next_segment's answer when the walk from i stopped at k: k itself, or,
// when it leapt, the segment before k (in the last box leapt through).
fn last_leapt(i: u32, k: u32) -> u32 {
    return select(k, k - 1u, k > i);
}

// The samples [first, end) of a ray that can read a non-zero voxel (all of
// them without range skipping): skipping the others adds exactly nothing.
fn sample_range(ray: PixelRay, seg: f32) -> vec2u {
    var first = 0u;
    var end = u.steps;
    if SKIP_RANGE {
        let count = f32(u.steps);
        let span = occupied_span(ray.o, ray.d, ray.tmin, ray.tmax);
        if span.x > span.y {
            end = 0u;
        } else {
            // Sample k lies at tmin + seg (k + offset): take those within the
            // span widened by a slack (a fiftieth of a voxel and of a sample
            // step) that covers rounding in the walk and in the sampler's
            // fixed-point coordinates.
            let world_per_voxel = (u.box_max - u.box_min) / u.volume_dims;
            let slack = 0.02 * (max(max(world_per_voxel.x, world_per_voxel.y), world_per_voxel.z) + seg);
            // A pre-integrated sample reaches half a step to either side
            // (segment_end_t): take those whose segment meets the span.
            let reach = select(0.0, 0.5, PREINTEGRATED);
            first = u32(clamp(ceil((span.x - slack - ray.tmin) / seg - ray.offset - reach), 0.0, count));
            end = u32(clamp(floor((span.y + slack - ray.tmin) / seg - ray.offset + reach) + 1.0, 0.0, count));
        }
    }
    return vec2u(first, end);
}

// Whether the rest of a ray can no longer change the pixel: the lossless test
// (whatever the rest adds lies in [0, (1 - result.a) lit_max] per channel,
// lit_max bounding a sample's rgb, which shading can brighten past 1; once
// both ends of that interval give the same display byte, the pixel is
// decided), or the early termination option's threshold.
fn decided(result: vec4f) -> bool {
    if MODE == MODE_NAIVE {
        return false;
    }
    let rest = 1.0 - result.a;
    return (EARLY_TERMINATION && result.a >= u.termination_threshold)
        || (rest < 0.01 && same_display_byte(result.rgb, result.rgb + rest * u.lit_max));
}
