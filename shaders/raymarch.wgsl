// The raymarching stages of SPEC §3 and §7 in one shader, for RGBA volumes and
// scalar volumes classified by a transfer function (SPEC §6), with the
// lossless skipping of the faithful mode and the light volume of the fast mode.
// Fed by src/render/gpu_data.rs (`RaymarchUniforms`): keep the struct in sync.
//
// Entry points: vs_main + fs_main draw a frame; cs_light_volume fills the
// fast mode's light volume (illumination exp(-shadow) per cell).
//
// STAGE and MODE are pipeline constants: each (stage, mode) pair gets its own
// pipeline, so the naive baseline carries none of the skipping code and every
// variant compiles to just its own loop.
override STAGE: u32 = 4u;
override MODE: u32 = 1u;
// The acceleration switches (project preset keys) are pipeline constants too:
// a runtime flag inside the sample loop costs a software rasteriser more than
// the feature saves. The naive mode gets none of them (only JITTER).
override SKIP_RANGE: bool = false;
override SKIP_CELLS: bool = false;
override EARLY_TERMINATION: bool = false;
override JITTER: bool = false;
// A scalar volume: samples are data values, classified by the TF table.
override SCALAR: bool = false;
// Blinn-Phong shading of composite and shadows (SPEC §7 `shading`).
override SHADING: bool = false;

struct Uniforms {
    eye: vec3f,
    data_lo: f32,          // scalar: data value of a stored 0
    forward: vec3f,
    steps: u32,            // N
    right: vec3f,
    shadow_steps: u32,     // S
    up: vec3f,
    shadow_mip: f32,       // M, already clamped to the last level
    light_dir: vec3f,      // normalised, towards the light
    density: f32,          // C
    box_min: vec3f,
    inv_gamma: f32,
    box_max: vec3f,
    tan_half_fov: f32,
    background: vec3f,     // display space (stages 1-3, misses)
    aspect: f32,
    background_linear: vec3f, // background ^ gamma (stages 4-5)
    data_scale: f32,       // scalar: data units of a stored 1 above data_lo
    volume_dims: vec3f,    // level-0 voxels per axis
    tf_lo: f32,            // the TF range's low end (data units)
    grid_dims: vec3f,      // macrocells per axis
    cell_size: f32,        // voxels per macrocell edge
    image_size: vec2f,     // the full image in pixels
    pixel_offset: vec2f,   // where this target's pixel (0, 0) lies in the full image
    termination_threshold: f32,
    jitter_seed: u32,
    light_volume_size: u32,
    segment_samples: u32,  // samples per pass of a split stage 5 (src/render/segments.rs)
    reach_cell: vec3f,     // world size of one light-reach cell
    tf_inv_width: f32,     // 1 / (hi - lo) of the TF range
    reach_dims: vec3f,     // light-reach cells per axis
    iso_value: f32,        // iso stage: data units (RGBA: alpha)
    iso_color: vec3f,      // iso stage, scalar: the TF's rgb at iso_value
    ambient: f32,
    diffuse: f32,
    specular: f32,
    shininess: f32,
    tf_last: f32,          // TF table entries - 1
    f_lo: f32,             // smallest f_order of any sample (stored units, widened)
    f_hi: f32,             // largest
    _pad: vec2u,
}

@group(0) @binding(0) var<uniform> u: Uniforms;
@group(0) @binding(1) var volume_texture: texture_3d<f32>;
@group(0) @binding(2) var volume_sampler: sampler;
// Per macrocell (src/volume/macrocells.rs, gpu_cells): bits 0-7 the Chebyshev
// distance in cells to the nearest occupied one: 0 = occupied (some sample in
// it may be non-zero); d > 0 = every cell within d - 1 of it is empty. Bits
// 8-31 of an occupied cell: the box inside it where samples can be non-zero,
// six 4-bit fields (lo xyz, hi xyz) in eighths of the cell edge.
@group(0) @binding(3) var macrocells: texture_3d<u32>;
// Fast mode: illumination exp(-shadow) at light-volume cell centres (in .r).
@group(0) @binding(4) var light_volume: texture_3d<f32>;
// Level 0 alone: primary samples read this view (a software sampler skips
// mip selection on a one-level view).
@group(0) @binding(6) var volume_level0: texture_3d<f32>;
// Per cell of the shadow mip level: the distance along the light past which
// every shadow sample is transparent (src/volume/light_reach.rs).
@group(0) @binding(7) var light_reach: texture_3d<f32>;
// The TF table (scalar volumes): (rgb, A) at x = i / tf_last, read with
// textureLoad and interpolated linearly between neighbouring entries.
@group(0) @binding(8) var tf_table: texture_2d<f32>;
// Per macrocell (src/volume/f_ranges.rs): [min, max] of f_order over every
// sample the cell can hold, widened for rounding; MIP, MinIP and iso skip by it.
@group(0) @binding(9) var f_ranges: texture_3d<f32>;
// cs_light_volume writes the light volume here.
@group(0) @binding(5) var light_volume_out: texture_storage_3d<rgba8unorm, write>;
// A split stage 5 (fs_segment, fs_resolve): the composite so far, per pixel
// (alpha < 0 marks a ray that misses the box).
@group(1) @binding(0) var previous: texture_2d<f32>;

const STAGE_BOX: u32 = 0u;
const STAGE_TEXTURE: u32 = 1u;
const STAGE_AVERAGE: u32 = 2u;
const STAGE_COMPOSITE: u32 = 3u;
const STAGE_SHADOWS: u32 = 4u;
const STAGE_MIP: u32 = 5u;
const STAGE_MINIP: u32 = 6u;
const STAGE_ISO: u32 = 7u;

const MODE_NAIVE: u32 = 0u;
const MODE_FAST: u32 = 2u;

// Samples between two lossless termination tests.
const TERMINATION_CHUNK: u32 = 16u;

// Same as camera::MIN_DIR_COMPONENT: keeps 1 / d finite in the slab test.
const MIN_DIR_COMPONENT: f32 = 1e-12;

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

fn safe_inverse(d: vec3f) -> vec3f {
    let sign = select(vec3f(MIN_DIR_COMPONENT), vec3f(-MIN_DIR_COMPONENT), d < vec3f(0.0));
    return 1.0 / select(d, sign, abs(d) < vec3f(MIN_DIR_COMPONENT));
}

// Slab test; returns (tmin, tmax) with tmin clamped to 0. A miss has tmax <= tmin.
fn intersect_box(o: vec3f, d: vec3f) -> vec2f {
    let inv_d = safe_inverse(d);
    let t1 = (u.box_min - o) * inv_d;
    let t2 = (u.box_max - o) * inv_d;
    let t_near = min(t1, t2);
    let t_far = max(t1, t2);
    let tmin = max(max(max(t_near.x, t_near.y), t_near.z), 0.0);
    let tmax = min(min(t_far.x, t_far.y), t_far.z);
    return vec2f(tmin, tmax);
}

fn texcoord_from_world(p: vec3f) -> vec3f {
    return (p - u.box_min) / (u.box_max - u.box_min);
}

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

// Blinn-Phong (SPEC §7): the normal from the central-difference gradient of
// f on level 0, one voxel apart, facing the viewer; unlit where it is zero.
fn lit(rgb: vec3f, p: vec3f, d: vec3f) -> vec3f {
    let h = (u.box_max - u.box_min) / u.volume_dims;
    let gx = f_order(sample_primary(p + vec3f(h.x, 0.0, 0.0))) - f_order(sample_primary(p - vec3f(h.x, 0.0, 0.0)));
    let gy = f_order(sample_primary(p + vec3f(0.0, h.y, 0.0))) - f_order(sample_primary(p - vec3f(0.0, h.y, 0.0)));
    let gz = f_order(sample_primary(p + vec3f(0.0, 0.0, h.z))) - f_order(sample_primary(p - vec3f(0.0, 0.0, h.z)));
    let g = vec3f(gx, gy, gz) / (2.0 * h);
    let len = length(g);
    if len == 0.0 {
        return rgb;
    }
    var n = -g / len;
    if dot(n, d) > 0.0 {
        n = -n;
    }
    let to_eye = u.light_dir - d;
    let half_len = length(to_eye);
    var specular = 0.0;
    if half_len > 0.0 {
        specular = pow(max(dot(n, to_eye / half_len), 0.0), u.shininess);
    }
    return rgb * (u.ambient + u.diffuse * max(dot(n, u.light_dir), 0.0)) + vec3f(u.specular * specular);
}

// shadow_i of SPEC §3 stage 5: optical depth from p towards the light on mip M.
fn shadow_depth(p: vec3f) -> f32 {
    let t = intersect_box(p, u.light_dir);
    if t.y <= t.x {
        return 0.0;
    }
    let s = t.y;
    let count = f32(u.shadow_steps);
    // Lossless: samples past the light reach of p's cell each add exactly 0.
    // The loop's trip count is what a software rasteriser saves.
    var samples = u.shadow_steps;
    if MODE != MODE_NAIVE {
        let cell = clamp(vec3i(floor((p - u.box_min) / u.reach_cell)), vec3i(0), vec3i(u.reach_dims) - 1);
        let reach = textureLoad(light_reach, cell, 0).r;
        // u_j = s (j + 0.5) / S <= reach for j < reach S / s + 0.5; one more for rounding.
        samples = min(samples, u32(clamp(ceil(reach * count / s + 0.5), 0.0, count)) + 1u);
    }
    let step = s / count;
    var sum = 0.0;
    for (var j = 0u; j < samples; j++) {
        let q = p + (step * (f32(j) + 0.5)) * u.light_dir;
        sum += classify(sample_level(q, u.shadow_mip)).a;
    }
    return sum * u.density * s / count;
}

// Illumination exp(-shadow_i): the shadow ray, or the light volume in fast mode.
fn illumination(p: vec3f) -> f32 {
    if MODE == MODE_FAST {
        return textureSampleLevel(light_volume, volume_sampler, texcoord_from_world(p), 0.0).r;
    }
    return exp(-shadow_depth(p));
}

// Per-pixel sample offset in [0, 1) (PCG hash of pixel and seed), or 0.5.
// Same as reference::jitter_offset.
fn sample_offset(pixel: vec2u) -> f32 {
    if !JITTER {
        return 0.5;
    }
    var h = ((pixel.x * 0x9E3779B9u) ^ ((pixel.y + 0x7F4A7C15u) * 0x85EBCA6Bu)) ^ (u.jitter_seed * 0xC2B2AE35u);
    h = h * 747796405u + 2891336453u;
    h = ((h >> ((h >> 28u) + 4u)) ^ h) * 277803737u;
    h = (h >> 22u) ^ h;
    return f32(h >> 8u) * (1.0 / 16777216.0);
}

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
    let world_per_voxel = (u.box_max - u.box_min) / u.volume_dims;
    let cell_min = u.box_min + vec3f(cell) * u.cell_size * world_per_voxel;
    let cell_max = min(cell_min + u.cell_size * world_per_voxel, u.box_max);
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
    let t = intersect_box(u.eye, d);
    return PixelRay(u.eye, d, t.x, t.y, sample_offset(vec2u(pixel)));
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
            first = u32(clamp(ceil((span.x - slack - ray.tmin) / seg - ray.offset), 0.0, count));
            end = u32(clamp(floor((span.y + slack - ray.tmin) / seg - ray.offset) + 1.0, 0.0, count));
        }
    }
    return vec2u(first, end);
}

// Whether the rest of a ray can no longer change the pixel: the lossless test
// (whatever the rest adds lies in [0, 1 - result.a] per channel; once both
// ends of that interval give the same display byte, the pixel is decided),
// or the early termination option's threshold.
fn decided(result: vec4f) -> bool {
    if MODE == MODE_NAIVE {
        return false;
    }
    let rest = 1.0 - result.a;
    return (EARLY_TERMINATION && result.a >= u.termination_threshold) || (rest < 0.01 && same_display_byte(result.rgb, result.rgb + rest));
}

// Stages 4 and 5: samples [first, end) composited front to back onto `start`,
// in chunks of TERMINATION_CHUNK samples with the lossless termination test
// between chunks (a software rasteriser runs the body of an `if` on every lane
// under a mask, so a test inside the sample loop would cost its full price on
// every sample).
fn composite(ray: PixelRay, seg: f32, first: u32, end: u32, start: vec4f) -> vec4f {
    let naive = MODE == MODE_NAIVE;
    let dt = ray.tmax - ray.tmin;
    var result = start;
    var i = next_sample(ray.o, ray.d, ray.tmin, dt, seg, ray.offset, first, end);
    loop {
        let chunk_end = select(min(i + TERMINATION_CHUNK, end), end, naive);
        while i < chunk_end {
            let p = ray.o + (ray.tmin + seg * (f32(i) + ray.offset)) * ray.d;
            let c = classify(sample_primary(p));
            i = next_sample(ray.o, ray.d, ray.tmin, dt, seg, ray.offset, i + 1u, end);
            // A transparent sample adds exactly nothing: no gradient and no
            // shadow ray for it.
            if (STAGE == STAGE_SHADOWS || SHADING) && !naive && c.a == 0.0 {
                continue;
            }
            var rgb = c.rgb;
            if SHADING {
                rgb = lit(rgb, p, ray.d);
            }
            if STAGE == STAGE_SHADOWS {
                rgb *= illumination(p);
            }
            let a = 1.0 - exp(-u.density * c.a * seg);
            result += (1.0 - result.a) * vec4f(a * rgb, a);
            if EARLY_TERMINATION && result.a >= u.termination_threshold {
                i = end;
            }
        }
        if i >= end || decided(result) {
            break;
        }
    }
    return result;
}

// The composite over the background, in display space (SPEC §3).
fn display(result: vec4f) -> vec4f {
    let linear = result.rgb + (1.0 - result.a) * u.background_linear;
    // max() keeps pow() away from 0, where some drivers return NaN.
    return vec4f(clamp(pow(max(linear, vec3f(1e-30)), vec3f(u.inv_gamma)), vec3f(0.0), vec3f(1.0)), 1.0);
}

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
    var best = sample_exact(ray.o + (ray.tmin + seg * (f32(first) + ray.offset)) * ray.d);
    var best_f = f_order(best);
    var i = first + 1u;
    while i < end {
        if MODE != MODE_NAIVE {
            // Nothing beats the volume's extreme: stop.
            if (STAGE == STAGE_MIP && best_f >= u.f_hi) || (STAGE == STAGE_MINIP && best_f <= u.f_lo) {
                break;
            }
        }
        let p = ray.o + (ray.tmin + seg * (f32(i) + ray.offset)) * ray.d;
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

// The isosurface (SPEC §7): the first sample with f >= iso_value, refined by
// 8 bisection steps between it and the sample before, lit and opaque.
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
        if f_value(sample_primary(ray.o + (ray.tmin + seg * (f32(i) + ray.offset)) * ray.d)) >= u.iso_value {
            hit = i;
            break;
        }
        i = next_sample(ray.o, ray.d, ray.tmin, dt, seg, ray.offset, i + 1u, range.y);
    }
    if hit == u.steps {
        return vec4f(u.background, 1.0);
    }
    var t_hit = ray.tmin + seg * (f32(hit) + ray.offset);
    if hit > 0u {
        var lo = t_hit - seg;
        var hi = t_hit;
        for (var k = 0u; k < 8u; k++) {
            let mid = 0.5 * (lo + hi);
            if f_value(sample_primary(ray.o + mid * ray.d)) >= u.iso_value {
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

@fragment
fn fs_main(@builtin(position) frag_coord: vec4f) -> @location(0) vec4f {
    let ray = pixel_ray(frag_coord.xy);
    if ray.tmax <= ray.tmin {
        return vec4f(u.background, 1.0);
    }
    let dt = ray.tmax - ray.tmin;

    if STAGE == STAGE_BOX {
        return vec4f(vec3f(clamp(dt / 3.5, 0.0, 1.0)), 1.0);
    }
    if STAGE == STAGE_TEXTURE {
        return vec4f(clamp(classify(sample_primary(ray.o + ray.tmax * ray.d)).rgb, vec3f(0.0), vec3f(1.0)), 1.0);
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
        var sum = vec3f(0.0);
        var i = next_sample(ray.o, ray.d, ray.tmin, dt, seg, ray.offset, range.x, range.y);
        while i < range.y {
            let c = classify(sample_primary(ray.o + (ray.tmin + seg * (f32(i) + ray.offset)) * ray.d));
            sum += c.a * c.rgb * seg;
            i = next_sample(ray.o, ray.d, ray.tmin, dt, seg, ray.offset, i + 1u, range.y);
        }
        return vec4f(clamp(sum, vec3f(0.0), vec3f(1.0)), 1.0);
    }

    return display(composite(ray, seg, range.x, range.y, vec4f(0.0)));
}

// Stage 5 split into passes (src/render/segments.rs): a software rasteriser
// may stop a shader's loops after a fixed number of iterations in all
// (llvmpipe: 65535), which steps x (1 + shadow steps) can exceed. Pass k
// composites samples [k M, (k + 1) M) onto the previous pass's result, the same
// operations in the same order as one pass, into an RGBA32F target.
@fragment
fn fs_segment(v: SegmentVertex) -> @location(0) vec4f {
    let ray = pixel_ray(v.position.xy);
    if ray.tmax <= ray.tmin {
        return vec4f(0.0, 0.0, 0.0, -1.0);
    }
    var start = vec4f(0.0);
    if v.segment > 0u {
        start = textureLoad(previous, vec2i(v.position.xy), 0);
        if decided(start) {
            return start;
        }
    }
    let seg = (ray.tmax - ray.tmin) / f32(u.steps);
    let range = sample_range(ray, seg);
    let begin = v.segment * u.segment_samples;
    let first = max(range.x, begin);
    let end = min(range.y, begin + u.segment_samples);
    if first >= end {
        return start;
    }
    return composite(ray, seg, first, end, start);
}

// The last step of a split stage 5: the composite over the background.
@fragment
fn fs_resolve(@builtin(position) frag_coord: vec4f) -> @location(0) vec4f {
    let result = textureLoad(previous, vec2i(frag_coord.xy), 0);
    if result.a < 0.0 {
        return vec4f(u.background, 1.0);
    }
    return display(result);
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
    textureStore(light_volume_out, id, vec4f(exp(-shadow_depth(p)), 0.0, 0.0, 1.0));
}
