// Lighting: Blinn-Phong from the gradient, the shadow rays of stage 5 and
// the fast mode's light volume lookup.

#include "classify.wgsl"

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
        let root = textureSampleLevel(light_volume, volume_sampler, texcoord_from_world(p), 0.0).r;
        return root * root;
    }
    return exp(-shadow_depth(p));
}
