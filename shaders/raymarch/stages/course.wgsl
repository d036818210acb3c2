// The stages of the course (SPEC §3): the box, a texture sample, the average
// and the composite (stages 4 and 5), with the passes of a split stage 5.

#include "../classify.wgsl"
#include "../skipping.wgsl"
#include "../lighting.wgsl"

// Samples between two lossless termination tests.
const TERMINATION_CHUNK: u32 = 16u;

// The next sample at or after i that stages 3-5 must classify: next_sample,
// or with pre-integration next_segment.
fn next_composited(ray: PixelRay, seg: f32, i: u32, end: u32) -> u32 {
    if PREINTEGRATED {
        return next_segment(ray, seg, i, end);
    }
    return next_sample(ray.o, ray.d, ray.tmin, ray.tmax - ray.tmin, seg, ray.offset, i, end);
}

// Stages 4 and 5: samples [first, end) composited front to back onto `start`,
// in chunks of TERMINATION_CHUNK samples with the lossless termination test
// between chunks (a software rasteriser runs the body of an `if` on every lane
// under a mask, so a test inside the sample loop would cost its full price on
// every sample).
fn composite(ray: PixelRay, seg: f32, first: u32, end: u32, start: vec4f) -> vec4f {
    let naive = MODE == MODE_NAIVE;
    var result = start;
    var i = next_composited(ray, seg, first, end);
    var ends = first_segment_end(ray, seg, i);
    loop {
        let chunk_end = select(min(i + TERMINATION_CHUNK, end), end, naive);
        while i < chunk_end {
            var p = sample_point(ray, seg, i);
            var c = classify_step(ray, seg, p, i, &ends);
            i = next_composited(ray, seg, i + 1u, end);
            // A transparent sample adds exactly nothing: no gradient and no
            // shadow ray for it. Each lane steps over its transparent samples
            // in a loop of its own, so that the lanes a software rasteriser
            // runs together reach the gradient or the shadow ray together,
            // instead of each paying for the others' (the body of an `if`
            // runs under a mask on every lane). The fast mode's light-volume
            // read is too cheap to be worth the extra loop (B2 stage 5 fast
            // 40-45 ms with it, 33-36 without).
            let costly = SHADING || (STAGE == STAGE_SHADOWS && MODE != MODE_FAST);
            if costly && !naive {
                while c.a == 0.0 && i < chunk_end {
                    p = sample_point(ray, seg, i);
                    c = classify_step(ray, seg, p, i, &ends);
                    i = next_composited(ray, seg, i + 1u, end);
                }
                if c.a == 0.0 {
                    continue;
                }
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

// Stage 1: the length of the ray inside the box.
fn box_stage(dt: f32) -> vec4f {
    return vec4f(vec3f(clamp(dt / 3.5, 0.0, 1.0)), 1.0);
}

// Stage 2: the sample where the ray leaves the box.
fn texture_stage(ray: PixelRay) -> vec4f {
    let exit = ray.o + ray.tmax * ray.d;
    var c = classify(sample_level0(exit));
    if LABELS {
        c = apply_label(c, exit);
    }
    return vec4f(clamp(c.rgb, vec3f(0.0), vec3f(1.0)), 1.0);
}

// Stage 3: the emission-only average of samples [range.x, range.y).
fn average(ray: PixelRay, seg: f32, range: vec2u) -> vec4f {
    return vec4f(clamp(average_sum(ray, seg, range, vec3f(0.0)), vec3f(0.0), vec3f(1.0)), 1.0);
}

// Stage 3's sum over samples [range.x, range.y), added to `start`.
fn average_sum(ray: PixelRay, seg: f32, range: vec2u, start: vec3f) -> vec3f {
    var sum = start;
    var i = next_composited(ray, seg, range.x, range.y);
    var ends = first_segment_end(ray, seg, i);
    while i < range.y {
        let p = sample_point(ray, seg, i);
        let c = classify_step(ray, seg, p, i, &ends);
        sum += c.a * c.rgb * seg;
        i = next_composited(ray, seg, i + 1u, range.y);
    }
    return sum;
}

// Stage 5 split into passes (src/render/segments.rs): a software rasteriser
// may stop a shader's loops after a fixed number of iterations in all
// (llvmpipe: 65535), which steps x (1 + shadow steps) can exceed. Pass k
// composites samples [k M, (k + 1) M) onto the previous pass's result, the same
// operations in the same order as one pass, into an RGBA32F target.
fn composite_segment(position: vec2f, segment: u32) -> vec4f {
    let ray = pixel_ray(position);
    if ray.tmax <= ray.tmin {
        return vec4f(0.0, 0.0, 0.0, -1.0);
    }
    var start = vec4f(0.0);
    if segment > 0u {
        start = textureLoad(previous, vec2i(position), 0);
        if decided(start) {
            return start;
        }
    }
    let seg = (ray.tmax - ray.tmin) / f32(u.steps);
    let range = sample_range(ray, seg);
    let begin = segment * u.segment_samples;
    let first = max(range.x, begin);
    let end = min(range.y, begin + u.segment_samples);
    if first >= end {
        return start;
    }
    return composite(ray, seg, first, end, start);
}

// The last step of a split stage 5: the composite over the background.
// The last step of slab passes too (stages/slabs.wgsl): stage 3's sum is
// clamped, the composite of stages 4 and 5 goes over the background.
fn resolve_segments(position: vec2f) -> vec4f {
    let result = textureLoad(previous, vec2i(position), 0);
    if result.a < 0.0 {
        return vec4f(u.background, 1.0);
    }
    if STAGE == STAGE_AVERAGE {
        return vec4f(clamp(result.rgb, vec3f(0.0), vec3f(1.0)), 1.0);
    }
    let composites = STAGE == STAGE_COMPOSITE || STAGE == STAGE_SHADOWS;
    if !composites {
        // A stage that picks one sample (slab passes, stages/slabs.wgsl):
        // .a is 2 once the pixel is known, else nothing was found.
        if result.a == 2.0 {
            return vec4f(result.rgb, 1.0);
        }
        return vec4f(u.background, 1.0);
    }
    return display(result);
}
