// Lighting: Blinn-Phong from the gradient, the shadow rays of stage 5 and
// the fast mode's light volume lookup.

#include "classify.wgsl"

// Blinn-Phong (SPEC §7) of rgb at p seen along d.
fn lit(rgb: vec3f, p: vec3f, d: vec3f) -> vec3f {
    // The gradient is read the way that is faster on lavapipe (README,
    // Performance): from 32 texel loads for RGBA8 volumes (B2 shaded
    // composite 2.2x unshaded, against 2.75x with the sampler), through six
    // filtered reads for the single-channel 16-bit scalar textures, whose
    // filtered reads cost less than their loads (phantom256 2.9x against
    // 4.1x). Either way naive and faithful read the same.
    if !SCALAR {
        return blinn_phong(rgb, gradient_at(trilinear_coordinate(p)), d);
    }
    return blinn_phong(rgb, gradient_sampled(p), d);
}

// The central-difference gradient of f on level 0 at p, one voxel apart per
// axis, in world units, from six filtered reads.
fn gradient_sampled(p: vec3f) -> vec3f {
    let h = (u.box_max - u.box_min) / u.volume_dims;
    let gx = f_order(sample_level0(p + vec3f(h.x, 0.0, 0.0))) - f_order(sample_level0(p - vec3f(h.x, 0.0, 0.0)));
    let gy = f_order(sample_level0(p + vec3f(0.0, h.y, 0.0))) - f_order(sample_level0(p - vec3f(0.0, h.y, 0.0)));
    let gz = f_order(sample_level0(p + vec3f(0.0, 0.0, h.z))) - f_order(sample_level0(p - vec3f(0.0, 0.0, h.z)));
    return vec3f(gx, gy, gz) / (2.0 * h);
}

// f_order of level 0's texel (x, y, z), indices already clamped.
fn f_at(x: i32, y: i32, z: i32) -> f32 {
    return f_order(textureLoad(volume_level0, level0_index(vec3i(x, y, z)), 0));
}

// The central-difference gradient of f_order on level 0 at x (a
// trilinear_coordinate), one voxel apart per axis, in world units. One voxel
// apart, f(x + e) - f(x - e) is the trilinear blend, with x's weights, of the
// texels' differences v(i + e) - v(i - e) over the corners i of x's cell: 32
// loads (the cell and the squares beyond its six faces) with the indices
// clamped to the volume as the sampler's clamp to edge does, instead of six
// filtered reads of 8 texels each, and exact in f32 like the CPU reference,
// where the sampler rounds its weights.
fn gradient_at(x: vec3f) -> vec3f {
    let corner = floor(x);
    let t = x - corner;
    let i = vec3i(corner);
    let last = vec3i(u.volume_dims) - 1;
    // Per axis the indices i - 1, i, i + 1, i + 2, clamped.
    let m = clamp(i - 1, vec3i(0), last);
    let a = clamp(i, vec3i(0), last);
    let b = clamp(i + 1, vec3i(0), last);
    let p = clamp(i + 2, vec3i(0), last);
    // The cell's corners, ordered (y0 z0, y1 z0, y0 z1, y1 z1) at x0 and x1.
    let x0 = vec4f(f_at(a.x, a.y, a.z), f_at(a.x, b.y, a.z), f_at(a.x, a.y, b.z), f_at(a.x, b.y, b.z));
    let x1 = vec4f(f_at(b.x, a.y, a.z), f_at(b.x, b.y, a.z), f_at(b.x, a.y, b.z), f_at(b.x, b.y, b.z));
    // Along x, per (y, z) corner: v(+1) - v(-1) at the cell's two x, blended by t.x.
    let xm = vec4f(f_at(m.x, a.y, a.z), f_at(m.x, b.y, a.z), f_at(m.x, a.y, b.z), f_at(m.x, b.y, b.z));
    let xp = vec4f(f_at(p.x, a.y, a.z), f_at(p.x, b.y, a.z), f_at(p.x, a.y, b.z), f_at(p.x, b.y, b.z));
    let dx = mix(x1 - xm, xp - x0, t.x);
    // Along y, per (x, z) corner ordered (x0 z0, x1 z0, x0 z1, x1 z1).
    let y0 = vec4f(x0.x, x1.x, x0.z, x1.z);
    let y1 = vec4f(x0.y, x1.y, x0.w, x1.w);
    let ym = vec4f(f_at(a.x, m.y, a.z), f_at(b.x, m.y, a.z), f_at(a.x, m.y, b.z), f_at(b.x, m.y, b.z));
    let yp = vec4f(f_at(a.x, p.y, a.z), f_at(b.x, p.y, a.z), f_at(a.x, p.y, b.z), f_at(b.x, p.y, b.z));
    let dy = mix(y1 - ym, yp - y0, t.y);
    // Along z, per (x, y) corner ordered (x0 y0, x1 y0, x0 y1, x1 y1).
    let z0 = vec4f(x0.x, x1.x, x0.y, x1.y);
    let z1 = vec4f(x0.z, x1.z, x0.w, x1.w);
    let zm = vec4f(f_at(a.x, a.y, m.z), f_at(b.x, a.y, m.z), f_at(a.x, b.y, m.z), f_at(b.x, b.y, m.z));
    let zp = vec4f(f_at(a.x, a.y, p.z), f_at(b.x, a.y, p.z), f_at(a.x, b.y, p.z), f_at(b.x, b.y, p.z));
    let dz = mix(z1 - zm, zp - z0, t.z);
    let differences = vec3f(bilerp(dx, t.y, t.z), bilerp(dy, t.x, t.z), bilerp(dz, t.x, t.y));
    return differences / (2.0 * (u.box_max - u.box_min) / u.volume_dims);
}

// Blinn-Phong from the gradient g: the normal -g / |g| facing the viewer;
// unlit where g is zero.
fn blinn_phong(rgb: vec3f, g: vec3f, d: vec3f) -> vec3f {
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
    // SPEC §8: the shadow ray ends where it leaves the kept region.
    let t = intersect_kept(p, u.light_dir);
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
        sum += classify(sample_level(q, u.shadow_mip)).a * label_factor(q);
    }
    return sum * u.density * s / count;
}

// Illumination exp(-shadow_i): the shadow ray, or the light volume in fast mode.
fn illumination(p: vec3f) -> f32 {
    if MODE == MODE_FAST {
        let root = textureSampleLevel(light_volume, volume_sampler, texcoord_from_world(p), 0.0).r;
        return root * root;
    }
    return exp(-shadow_depth(p));
}
