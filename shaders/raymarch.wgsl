// The five raymarching stages of SPEC §3 in one shader, with the lossless
// skipping of the faithful mode and the light volume of the fast mode.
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

struct Uniforms {
    eye: vec3f,
    stage: u32,            // 0 box .. 4 shadows (informational: STAGE decides)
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
    mode: u32,             // 0 naive, 1 faithful, 2 fast (informational: MODE decides)
    volume_dims: vec3f,    // level-0 voxels per axis
    flags: u32,            // FLAG_* below
    grid_dims: vec3f,      // macrocells per axis
    cell_size: f32,        // voxels per macrocell edge
    image_size: vec2f,     // the full image in pixels
    pixel_offset: vec2f,   // where this target's pixel (0, 0) lies in the full image
    termination_threshold: f32,
    jitter_seed: u32,
    light_volume_size: u32,
    _pad0: u32,
}

@group(0) @binding(0) var<uniform> u: Uniforms;
@group(0) @binding(1) var volume_texture: texture_3d<f32>;
@group(0) @binding(2) var volume_sampler: sampler;
// Max reachable alpha per macrocell (src/volume/macrocells.rs); 0 = empty.
@group(0) @binding(3) var macrocells: texture_3d<u32>;
// Fast mode: illumination exp(-shadow) at light-volume cell centres (in .r).
@group(0) @binding(4) var light_volume: texture_3d<f32>;
// Level 0 alone: primary samples read this view (a software sampler skips
// mip selection on a one-level view).
@group(0) @binding(6) var volume_level0: texture_3d<f32>;
// cs_light_volume writes the light volume here.
@group(0) @binding(5) var light_volume_out: texture_storage_3d<rgba16float, write>;

const STAGE_BOX: u32 = 0u;
const STAGE_TEXTURE: u32 = 1u;
const STAGE_AVERAGE: u32 = 2u;
const STAGE_COMPOSITE: u32 = 3u;
const STAGE_SHADOWS: u32 = 4u;

const MODE_NAIVE: u32 = 0u;
const MODE_FAST: u32 = 2u;

const FLAG_JITTER: u32 = 1u;
const FLAG_EARLY_TERMINATION: u32 = 2u;
const FLAG_SKIP_RANGE: u32 = 4u;
const FLAG_SKIP_CELLS: u32 = 8u;

// Same as camera::MIN_DIR_COMPONENT: keeps 1 / d finite in the slab test.
const MIN_DIR_COMPONENT: f32 = 1e-12;

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> @builtin(position) vec4f {
    // One triangle that covers the whole target.
    let corner = vec2f(f32((index << 1u) & 2u), f32(index & 2u));
    return vec4f(corner * 2.0 - 1.0, 0.0, 1.0);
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

// A primary sample: trilinear on level 0.
fn sample_primary(p: vec3f) -> vec4f {
    return textureSampleLevel(volume_level0, volume_sampler, texcoord_from_world(p), 0.0);
}

// shadow_i of SPEC §3 stage 5: optical depth from p towards the light on mip M.
fn shadow_depth(p: vec3f) -> f32 {
    let t = intersect_box(p, u.light_dir);
    if t.y <= t.x {
        return 0.0;
    }
    let s = t.y;
    let count = f32(u.shadow_steps);
    var sum = 0.0;
    for (var j = 0u; j < u.shadow_steps; j++) {
        let q = p + (s * (f32(j) + 0.5) / count) * u.light_dir;
        sum += sample_level(q, u.shadow_mip).a;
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
    if (u.flags & FLAG_JITTER) == 0u {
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

fn cell_occupied(cell: vec3i) -> bool {
    return textureLoad(macrocells, cell, 0).r != 0u;
}

// Voxel coordinates (level 0, texel units) of a world point.
fn voxel_from_world(p: vec3f) -> vec3f {
    return texcoord_from_world(p) * u.volume_dims;
}

// Walks the macrocells from `start` along `dir` (unit length in world space)
// for at most `length` and returns the distance at which the first occupied
// cell is entered (0 if `start` is in one), or -1 when all are empty.
fn first_occupied(start: vec3f, dir: vec3f, length: f32) -> f32 {
    let voxel_per_world = u.volume_dims / (u.box_max - u.box_min);
    let origin = (start - u.box_min) * voxel_per_world; // voxel coords at distance 0
    let vdir = dir * voxel_per_world;
    let inv = safe_inverse(vdir);
    let step = select(vec3i(-1), vec3i(1), vdir >= vec3f(0.0));
    let t_delta = abs(u.cell_size * inv);
    var cell = macrocell_of(origin);
    var t_next = (vec3f(cell + max(step, vec3i(0))) * u.cell_size - origin) * inv;
    let last_cell = vec3i(u.grid_dims) - 1;
    var t = 0.0;
    loop {
        if cell_occupied(cell) {
            return t;
        }
        t = min(min(t_next.x, t_next.y), t_next.z);
        if t >= length {
            return -1.0;
        }
        if t_next.x <= t_next.y && t_next.x <= t_next.z {
            cell.x += step.x;
            t_next.x += t_delta.x;
        } else if t_next.y <= t_next.z {
            cell.y += step.y;
            t_next.y += t_delta.y;
        } else {
            cell.z += step.z;
            t_next.z += t_delta.z;
        }
        if any(cell < vec3i(0)) || any(cell > last_cell) {
            return -1.0;
        }
    }
    return -1.0;
}

// The span [t_first, t_last] of the ray inside [tmin, tmax] from entering its
// first occupied macrocell to leaving its last one (t_first > t_last when all
// are empty): one walk from each end, each stopping at the first occupied cell.
fn occupied_span(o: vec3f, d: vec3f, tmin: f32, tmax: f32) -> vec2f {
    let length = tmax - tmin;
    let from_front = first_occupied(o + tmin * d, d, length);
    if from_front < 0.0 {
        return vec2f(1.0, 0.0);
    }
    let from_back = first_occupied(o + tmax * d, -d, length - from_front);
    return vec2f(tmin + from_front, tmax - max(from_back, 0.0));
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
fn next_sample(o: vec3f, d: vec3f, tmin: f32, dt: f32, seg: f32, offset: f32, i: u32, end: u32, skip_cells: bool) -> u32 {
    var k = i;
    if !skip_cells {
        return k;
    }
    let count = f32(u.steps);
    while k < end {
        let p = o + (tmin + dt * (f32(k) + offset) / count) * d;
        let cell = macrocell_of(voxel_from_world(p));
        if cell_occupied(cell) {
            return k;
        }
        k = leap_past_cell(o, d, cell, tmin, seg, offset, k);
    }
    return end;
}

// The byte the display conversion gives a linear value (what the target stores).
fn display_byte(linear: vec3f) -> vec3f {
    return floor(clamp(pow(max(linear, vec3f(1e-30)), vec3f(u.inv_gamma)), vec3f(0.0), vec3f(1.0)) * 255.0 + 0.5);
}

@fragment
fn fs_main(@builtin(position) frag_coord: vec4f) -> @location(0) vec4f {
    // frag_coord.xy is the pixel centre (px + 0.5, py + 0.5).
    let pixel = frag_coord.xy + u.pixel_offset;
    let sx = (2.0 * pixel.x / u.image_size.x - 1.0) * u.tan_half_fov * u.aspect;
    let sy = (1.0 - 2.0 * pixel.y / u.image_size.y) * u.tan_half_fov;
    let o = u.eye;
    let d = normalize(u.forward + sx * u.right + sy * u.up);

    let t = intersect_box(o, d);
    let tmin = t.x;
    let tmax = t.y;
    if tmax <= tmin {
        return vec4f(u.background, 1.0);
    }
    let dt = tmax - tmin;

    if STAGE == STAGE_BOX {
        return vec4f(vec3f(clamp(dt / 3.5, 0.0, 1.0)), 1.0);
    }
    if STAGE == STAGE_TEXTURE {
        return vec4f(clamp(sample_primary(o + tmax * d).rgb, vec3f(0.0), vec3f(1.0)), 1.0);
    }

    let count = f32(u.steps);
    let seg = dt / count;
    let offset = sample_offset(vec2u(pixel));
    let naive = MODE == MODE_NAIVE;
    let skip_cells = !naive && (u.flags & FLAG_SKIP_CELLS) != 0u;

    // Samples outside [first, end) lie in empty macrocells: skipping them adds
    // exactly nothing. One sample of margin on each side absorbs rounding.
    var first = 0u;
    var end = u.steps;
    if !naive && (u.flags & FLAG_SKIP_RANGE) != 0u {
        let span = occupied_span(o, d, tmin, tmax);
        if span.x > span.y {
            end = 0u;
        } else {
            first = u32(max(floor((span.x - tmin) / seg - offset) - 1.0, 0.0));
            end = u32(clamp(ceil((span.y - tmin) / seg - offset) + 2.0, 0.0, count));
        }
    }

    if STAGE == STAGE_AVERAGE {
        var sum = vec3f(0.0);
        var i = next_sample(o, d, tmin, dt, seg, offset, first, end, skip_cells);
        while i < end {
            let c = sample_primary(o + (tmin + dt * (f32(i) + offset) / count) * d);
            sum += c.a * c.rgb * seg;
            i = next_sample(o, d, tmin, dt, seg, offset, i + 1u, end, skip_cells);
        }
        return vec4f(clamp(sum, vec3f(0.0), vec3f(1.0)), 1.0);
    }

    // Composite and shadows: front to back.
    let early = !naive && (u.flags & FLAG_EARLY_TERMINATION) != 0u;
    var result = vec4f(0.0);
    var i = next_sample(o, d, tmin, dt, seg, offset, first, end, skip_cells);
    while i < end {
        let p = o + (tmin + dt * (f32(i) + offset) / count) * d;
        let c = sample_primary(p);
        i = next_sample(o, d, tmin, dt, seg, offset, i + 1u, end, skip_cells);
        // A transparent sample adds exactly nothing: no shadow ray for it.
        if !naive && c.a == 0.0 {
            continue;
        }
        var rgb = c.rgb;
        if STAGE == STAGE_SHADOWS {
            rgb *= illumination(p);
        }
        let a = 1.0 - exp(-u.density * c.a * seg);
        result += (1.0 - result.a) * vec4f(a * rgb, a);
        if early && result.a >= u.termination_threshold {
            break;
        }
        // Lossless termination: whatever the rest of the ray adds lies in
        // [0, 1 - result.a] per channel; once both ends of that interval give
        // the same display byte, the pixel is decided.
        let rest = 1.0 - result.a;
        if !naive && rest < 0.01 && all(display_byte(result.rgb) == display_byte(result.rgb + rest)) {
            break;
        }
    }
    let linear = result.rgb + (1.0 - result.a) * u.background_linear;
    // max() keeps pow() away from 0, where some drivers return NaN.
    return vec4f(clamp(pow(max(linear, vec3f(1e-30)), vec3f(u.inv_gamma)), vec3f(0.0), vec3f(1.0)), 1.0);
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
