// The five raymarching stages of SPEC §3 in one fragment shader.
// Fed by src/render/gpu_data.rs (`RaymarchUniforms`): keep the struct in sync.

struct Uniforms {
    eye: vec3f,
    stage: u32,            // 0 box, 1 texture, 2 average, 3 composite, 4 shadows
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
    _pad0: f32,
    image_size: vec2f,     // the full image in pixels
    pixel_offset: vec2f,   // where this target's pixel (0, 0) lies in the full image
}

@group(0) @binding(0) var<uniform> u: Uniforms;
@group(0) @binding(1) var volume_texture: texture_3d<f32>;
@group(0) @binding(2) var volume_sampler: sampler;

const STAGE_BOX: u32 = 0u;
const STAGE_TEXTURE: u32 = 1u;
const STAGE_AVERAGE: u32 = 2u;
const STAGE_COMPOSITE: u32 = 3u;
const STAGE_SHADOWS: u32 = 4u;

// Same as camera::MIN_DIR_COMPONENT: keeps 1 / d finite in the slab test.
const MIN_DIR_COMPONENT: f32 = 1e-12;

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> @builtin(position) vec4f {
    // One triangle that covers the whole target.
    let corner = vec2f(f32((index << 1u) & 2u), f32(index & 2u));
    return vec4f(corner * 2.0 - 1.0, 0.0, 1.0);
}

// Slab test; returns (tmin, tmax) with tmin clamped to 0. A miss has tmax <= tmin.
fn intersect_box(o: vec3f, d: vec3f) -> vec2f {
    let safe_d = select(d, select(vec3f(MIN_DIR_COMPONENT), vec3f(-MIN_DIR_COMPONENT), d < vec3f(0.0)),
                        abs(d) < vec3f(MIN_DIR_COMPONENT));
    let inv_d = 1.0 / safe_d;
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

    if u.stage == STAGE_BOX {
        return vec4f(vec3f(clamp(dt / 3.5, 0.0, 1.0)), 1.0);
    }
    if u.stage == STAGE_TEXTURE {
        return vec4f(clamp(sample_level(o + tmax * d, 0.0).rgb, vec3f(0.0), vec3f(1.0)), 1.0);
    }

    let count = f32(u.steps);
    let seg = dt / count;
    if u.stage == STAGE_AVERAGE {
        var sum = vec3f(0.0);
        for (var i = 0u; i < u.steps; i++) {
            let c = sample_level(o + (tmin + dt * (f32(i) + 0.5) / count) * d, 0.0);
            sum += c.a * c.rgb * seg;
        }
        return vec4f(clamp(sum, vec3f(0.0), vec3f(1.0)), 1.0);
    }

    // Composite and shadows: front to back.
    var result = vec4f(0.0);
    for (var i = 0u; i < u.steps; i++) {
        let p = o + (tmin + dt * (f32(i) + 0.5) / count) * d;
        let c = sample_level(p, 0.0);
        var rgb = c.rgb;
        if u.stage == STAGE_SHADOWS {
            rgb *= exp(-shadow_depth(p));
        }
        let a = 1.0 - exp(-u.density * c.a * seg);
        result += (1.0 - result.a) * vec4f(a * rgb, a);
    }
    let linear = result.rgb + (1.0 - result.a) * u.background_linear;
    // max() keeps pow() away from 0, where some drivers return NaN.
    return vec4f(clamp(pow(max(linear, vec3f(1e-30)), vec3f(u.inv_gamma)), vec3f(0.0), vec3f(1.0)), 1.0);
}
