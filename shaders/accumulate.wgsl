// Progressive accumulation of a workbench view (SPEC §9 `accumulate`, as the
// CLI's core/src/accumulate.rs): frame k's display bytes are decoded with the
// preset's gamma, added to the view's running sum (linear light, f32), and
// the mean of the n frames so far is encoded again into the image shown.
// Fed by src/app/view/accumulate.rs (`AccumulatePipeline`).

// Keep in sync with `AccumulateUniforms` in src/app/view/accumulate.rs.
struct AccumulateUniforms {
    size: vec2u,
    // Frames in the sum once this one is added (1: the sum starts again).
    frames: u32,
    gamma: f32,
}

@group(0) @binding(0) var frame_image: texture_2d<f32>;
@group(0) @binding(1) var<storage, read_write> sum: array<vec4f>;
@group(0) @binding(2) var shown: texture_storage_2d<rgba8unorm, write>;
@group(0) @binding(3) var<uniform> u: AccumulateUniforms;

@compute @workgroup_size(8, 8)
fn cs_main(@builtin(global_invocation_id) id: vec3u) {
    if id.x >= u.size.x || id.y >= u.size.y {
        return;
    }
    let i = id.y * u.size.x + id.x;
    let bytes = textureLoad(frame_image, vec2i(id.xy), 0).rgb;
    // pow(0, g) is undefined in WGSL: 0 stays 0.
    let linear = select(pow(max(bytes, vec3f(1e-30)), vec3f(u.gamma)), vec3f(0.0), bytes <= vec3f(0.0));
    var total = linear;
    if u.frames > 1u {
        total += sum[i].rgb;
    }
    sum[i] = vec4f(total, 0.0);
    let mean = total / f32(u.frames);
    let encoded = select(pow(max(mean, vec3f(1e-30)), vec3f(1.0 / u.gamma)), vec3f(0.0), mean <= vec3f(0.0));
    // Rounded here, as the CLI rounds, so the store converts an exact k/255.
    let rounded = round(clamp(encoded, vec3f(0.0), vec3f(1.0)) * 255.0) / 255.0;
    textureStore(shown, id.xy, vec4f(rounded, 1.0));
}
