// Sampling the volume and classifying samples: trilinear (the sampler, or
// exact in f32), the TF lookup, and f of SPEC §7.

#include "prelude.wgsl"

fn sample_level(p: vec3f, level: f32) -> vec4f {
    if SUBVOLUME {
        // The coarse levels' texture starts at level coarse_base (SUBVOLUME
        // runs with M >= coarse_base).
        return textureSampleLevel(volume_texture, volume_sampler, texcoord_from_world(p), max(level - f32(u.coarse_base), 0.0));
    }
    return textureSampleLevel(volume_texture, volume_sampler, texcoord_from_world(p), level);
}

// A primary sample to classify (classify_at), unclassified: trilinear on
// level 0 (RGBA, or a scalar volume's stored value in .r). With gradient
// opacity (whole volumes), the gradient volume's sample instead: the same
// .r, and the half differences in .gba (sample_with_gradient). Reads that
// need the value alone take sample_level0, two bytes a texel instead of 16.
fn sample_primary(p: vec3f) -> vec4f {
    if GRADIENT_OPACITY && SCALAR && !SUBVOLUME {
        return sample_with_gradient(p);
    }
    return sample_level0(p);
}

// Level 0's filtered sample at p (of the slab, in slab passes): the value
// alone, for reads that need no differences (pre-integration's segment
// ends, which take the factors at the sample point instead).
fn sample_level0(p: vec3f) -> vec4f {
    return textureSampleLevel(volume_level0, volume_sampler, level0_coord(texcoord_from_world(p)), 0.0);
}

// SPEC §8, a whole scalar volume with gradient opacity: one filtered read of
// gradient_volume (cs_gradient_volume), level 0's dims and texels with the
// stored value in .r (level 0's sample bit for bit: the same texels and
// weights) and half the texels' central differences in .gba.
fn sample_with_gradient(p: vec3f) -> vec4f {
    return textureSampleLevel(gradient_volume, volume_sampler, texcoord_from_world(p), 0.0);
}

// A primary sample computed in f32 from the 8 texels with nested lerps
// a + t (b - a), as the CPU reference does, instead of the sampler's
// fixed-point weights: for an RGBA volume's MIP and MinIP, which pick one
// sample by comparing values, where a sampler's rounding changes which of
// equal samples wins (on lavapipe it cost 40 dB against 100 on house64-mip,
// sample_projection). Eight loads cost about
// four sampler reads there, so the isosurface, whose crossing moves only by
// the rounding, keeps the sampler.
fn sample_exact(p: vec3f) -> vec4f {
    let last = vec3i(u.volume_dims) - 1;
    let x = trilinear_coordinate(p);
    let x0 = floor(x);
    let t = x - x0;
    let i0 = level0_index(clamp(vec3i(x0), vec3i(0), last));
    let i1 = level0_index(clamp(vec3i(x0) + 1, vec3i(0), last));
    let c00 = lerp4(textureLoad(volume_level0, vec3i(i0.x, i0.y, i0.z), 0), textureLoad(volume_level0, vec3i(i1.x, i0.y, i0.z), 0), t.x);
    let c10 = lerp4(textureLoad(volume_level0, vec3i(i0.x, i1.y, i0.z), 0), textureLoad(volume_level0, vec3i(i1.x, i1.y, i0.z), 0), t.x);
    let c01 = lerp4(textureLoad(volume_level0, vec3i(i0.x, i0.y, i1.z), 0), textureLoad(volume_level0, vec3i(i1.x, i0.y, i1.z), 0), t.x);
    let c11 = lerp4(textureLoad(volume_level0, vec3i(i0.x, i1.y, i1.z), 0), textureLoad(volume_level0, vec3i(i1.x, i1.y, i1.z), 0), t.x);
    return lerp4(lerp4(c00, c10, t.y), lerp4(c01, c11, t.y), t.z);
}

// A sample of MIP and MinIP (SPEC §7), which pick one sample by comparing f:
// a scalar volume's with the sampler (one filtered read: MIP naive 2.3-3.5x
// faster than with sample_exact on lavapipe; lavapipe filters its texture in
// float and 16-bit values seldom tie, so no test's winner moved), an RGBA
// one's exact, where the sampler's 8-bit results tie often (docs/DECISIONS.md, "MIP and MinIP read their
// samples with an exact trilinear"). Naive and faithful read the same, so
// they stay identical.
fn sample_projection(p: vec3f) -> vec4f {
    if SCALAR {
        return sample_level0(p);
    }
    return sample_exact(p);
}

// Where p lies among level 0's texel centres: texel i's centre is at i, so
// the trilinear cell of p has its first corner at floor of this.
fn trilinear_coordinate(p: vec3f) -> vec3f {
    return texcoord_from_world(p) * u.volume_dims - 0.5;
}

// f_order of level 0's texel i, the index clamped to the volume as the
// sampler's clamp to edge does.
fn f_texel(i: vec3i) -> f32 {
    return f_order(textureLoad(volume_level0, level0_index(clamp(i, vec3i(0), vec3i(u.volume_dims) - 1)), 0));
}

// f_order at the 8 corners of one trilinear cell of level 0: f anywhere in
// the cell in f32 from one set of loads (the isosurface's bisection).
struct FCell {
    // The first corner, unclamped (trilinear_coordinate's floor).
    corner: vec3f,
    // f at x = corner.x, ordered (y0 z0, y1 z0, y0 z1, y1 z1); y1 = corner.y + 1.
    x0: vec4f,
    // The same at x = corner.x + 1.
    x1: vec4f,
}

fn f_cell(corner: vec3f) -> FCell {
    let i = vec3i(corner);
    return FCell(corner, f_texel_square(i, STEP_Y, STEP_Z), f_texel_square(i + STEP_X, STEP_Y, STEP_Z));
}

const STEP_X = vec3i(1, 0, 0);
const STEP_Y = vec3i(0, 1, 0);
const STEP_Z = vec3i(0, 0, 1);

// f_texel at the square i, i + s, i + t, i + s + t (s, t: unit steps on two axes).
fn f_texel_square(i: vec3i, s: vec3i, t: vec3i) -> vec4f {
    return vec4f(f_texel(i), f_texel(i + s), f_texel(i + t), f_texel(i + s + t));
}

// The trilinear f_order at x (a trilinear_coordinate inside the cell), with
// the nested lerps of the CPU reference: a cell whose texels all hold the
// iso value gives exactly it.
fn f_in_cell(cell: FCell, x: vec3f) -> f32 {
    let t = x - cell.corner;
    return bilerp(lerp4(cell.x0, cell.x1, t.x), t.y, t.z);
}

// Bilinear in a square ordered as FCell's: (s0 t0, s1 t0, s0 t1, s1 t1).
fn bilerp(q: vec4f, s: f32, t: f32) -> f32 {
    return lerp1(lerp1(q.x, q.y, s), lerp1(q.z, q.w, s), t);
}

fn lerp1(a: f32, b: f32, t: f32) -> f32 {
    return a + t * (b - a);
}

// a + t (b - a): exactly a (and b) when a == b, unlike mix().
fn lerp4(a: vec4f, b: vec4f, t: f32) -> vec4f {
    return a + t * (b - a);
}

// Row `row` of tf_table at position x in [0, 1]: linear between its entries.
fn table_row(row: u32, x: f32) -> vec4f {
    let at = row_position(x);
    let a = textureLoad(tf_table, vec2u(at.entry, row), 0);
    let b = textureLoad(tf_table, vec2u(min(at.entry + 1u, u32(u.tf_last)), row), 0);
    return mix(a, b, at.fraction);
}

// Where position x in [0, 1] falls in a row of tf_table: the entry at or
// before it and how far it lies towards the next.
struct RowPosition {
    entry: u32,
    fraction: f32,
}

fn row_position(x: f32) -> RowPosition {
    let position = x * u.tf_last;
    let entry = min(u32(position), u32(u.tf_last));
    return RowPosition(entry, position - f32(entry));
}

// The TF at position x in [0, 1].
fn transfer(x: f32) -> vec4f {
    return table_row(TF_ROW, x);
}

// Straight (rgb, A) of a sample (SPEC §6: post-classification). The TF
// position x = (v - lo) / (hi - lo) comes straight from the stored value,
// with coefficients made in f64 on the CPU: rebuilding v in f32 first would
// round a narrow window of data far from 0 away.
fn classify(raw: vec4f) -> vec4f {
    if !SCALAR {
        return raw;
    }
    return transfer(clamp(tf_position(raw.r), 0.0, 1.0));
}

// The TF position of a stored value, unclamped (classify clamps it;
// pre-integration reads G beyond [0, 1] by its end slopes).
fn tf_position(value: f32) -> f32 {
    return value * u.tf_x_scale + u.tf_x_offset;
}

// SPEC §8: the label of the level-0 texel nearest to p (the label texture
// is 1^3 without a label volume: label 0 everywhere).
fn label_at(p: vec3f) -> u32 {
    let n = vec3i(textureDimensions(labels));
    if SUBVOLUME {
        // The bound labels are the slab's (or a 1^3 zero without a label volume).
        let whole = vec3i(u.volume_dims);
        let i = clamp(vec3i(floor(texcoord_from_world(p) * u.volume_dims)), vec3i(0), whole - 1);
        return textureLoad(labels, clamp(level0_index(i), vec3i(0), n - 1), 0).r;
    }
    let i = clamp(vec3i(floor(texcoord_from_world(p) * vec3f(n))), vec3i(0), n - 1);
    return textureLoad(labels, i, 0).r;
}

// The rows of tf_table (src/render/raymarch/transfer.rs, classification_table): the
// TF, the gradient-opacity curve (.a), the TF's running integral
// G(x) = (∫ rgb A, ∫ A) from 0 (pre-integration), then the labels.
const TF_ROW: u32 = 0u;
const GRADIENT_OPACITY_ROW: u32 = 1u;
const INTEGRAL_ROW: u32 = 2u;
const LABEL_ROW: u32 = 3u;

// SPEC §8: label l's colour and factor k_l, from the rows of tf_table from LABEL_ROW on.
fn label_entry(l: u32) -> vec4f {
    let width = u32(u.tf_last) + 1u;
    return textureLoad(tf_table, vec2u(l % width, LABEL_ROW + l / width), 0);
}

// SPEC §8: k_l at p (1 without labels).
fn label_factor(p: vec3f) -> f32 {
    if !LABELS {
        return 1.0;
    }
    return label_entry(label_at(p)).a;
}

// SPEC §8: the label at p marks a classified sample: A <- k_l A and, for a
// label >= 1, rgb <- (1 - mix) rgb + mix colour.
fn apply_label(c: vec4f, p: vec3f) -> vec4f {
    let l = label_at(p);
    let entry = label_entry(l);
    var rgb = c.rgb;
    if l > 0u {
        rgb = (1.0 - u.label_mix) * rgb + u.label_mix * entry.rgb;
    }
    return vec4f(rgb, c.a * entry.a);
}

// SPEC §8: the gradient-opacity factor at p: g is half the one-voxel central
// difference of the data value over the TF range (stored units times
// tf_x_scale), clamped to [0, 1], looked up in row 1 of tf_table.
fn gradient_opacity_factor(p: vec3f) -> f32 {
    if SUBVOLUME {
        // No gradient volume of the whole: the same differences from six
        // filtered reads of the slab (equal up to the sampler's rounding).
        let h = (u.box_max - u.box_min) / u.volume_dims;
        return gradient_opacity_of(0.5 * vec3f(
            sample_level0(p + vec3f(h.x, 0.0, 0.0)).r - sample_level0(p - vec3f(h.x, 0.0, 0.0)).r,
            sample_level0(p + vec3f(0.0, h.y, 0.0)).r - sample_level0(p - vec3f(0.0, h.y, 0.0)).r,
            sample_level0(p + vec3f(0.0, 0.0, h.z)).r - sample_level0(p - vec3f(0.0, 0.0, h.z)).r,
        ));
    }
    return gradient_opacity_at(p, sample_with_gradient(p));
}

// The factor at p from its sample_with_gradient. One voxel apart,
// f(p + h e) - f(p - h e) is the trilinear blend, with p's weights, of the
// texels' own differences (indices clamped as the sampler clamps), except in
// the outer half texel of an axis, where the sampler's clamp holds the edge
// texel's difference d but the data's is (x + 1) d at texel coordinate
// x in [-0.5, 0) (and (n - x) d past n - 1): the component along that axis
// takes that factor, the other two are right as read.
fn gradient_opacity_at(p: vec3f, texel: vec4f) -> f32 {
    let n = u.volume_dims;
    let x = texcoord_from_world(p) * n - 0.5;
    let edge = clamp(min(x + 1.0, n - x), vec3f(0.0), vec3f(1.0));
    return gradient_opacity_of(texel.gba * edge);
}

// Row 1 of tf_table at g, linear between its entries as table_row reads a
// row, from one load: each texel holds its entry's factor in .a and the
// next entry's in .b (src/render/raymarch/transfer.rs, classification_table).
fn gradient_opacity_of(half_difference: vec3f) -> f32 {
    let at = row_position(clamp(length(half_difference) * abs(u.tf_x_scale), 0.0, 1.0));
    let entry = textureLoad(tf_table, vec2u(at.entry, GRADIENT_OPACITY_ROW), 0);
    return mix(entry.a, entry.b, at.fraction);
}

// A primary sample at p classified with SPEC §8's factors: the TF (or the
// RGBA colour), the gradient opacity, then the label. A transparent sample
// stays transparent whatever its factors, and what it adds is nothing
// whatever its rgb, so neither factor is read for it (the stages that show
// a transparent sample's rgb, stage 2, apply the label themselves). `raw`
// is sample_primary(p): with gradient opacity on a whole volume it holds
// the differences too, and no second read is needed.
fn classify_at(p: vec3f, raw: vec4f) -> vec4f {
    var c = classify(raw);
    if GRADIENT_OPACITY && SCALAR && !SUBVOLUME {
        if c.a > 0.0 {
            c.a *= gradient_opacity_at(p, raw);
        }
        return with_label(p, c);
    }
    return with_factors(p, c);
}

// SPEC §8's factors at p on a classified sample (see classify_at).
fn with_factors(p: vec3f, classified: vec4f) -> vec4f {
    var c = classified;
    if GRADIENT_OPACITY && SCALAR && c.a > 0.0 {
        c.a *= gradient_opacity_factor(p);
    }
    return with_label(p, c);
}

// The label's factor and colour (SPEC §8) on a visible sample.
fn with_label(p: vec3f, c: vec4f) -> vec4f {
    if LABELS && c.a > 0.0 {
        return apply_label(c, p);
    }
    return c;
}

// SPEC §9: G(x) of the TF at an unclamped position x: row INTEGRAL_ROW
// between its entries (by lerp4, so that equal entries give exactly their
// value and a segment over a flat stretch of G integrates to exactly 0), and
// beyond [0, 1] on at the slope of the end entry (the TF's end value,
// averaged over that entry). Branch-free: a software rasteriser runs both
// sides of a branch its lanes disagree on.
fn running_integral(x: f32) -> vec4f {
    let inside = clamp(x, 0.0, 1.0);
    let last = u32(u.tf_last);
    let position = inside * u.tf_last;
    let i = min(u32(position), last - 1u);
    let g_lo = textureLoad(tf_table, vec2u(i, INTEGRAL_ROW), 0);
    let g_hi = textureLoad(tf_table, vec2u(i + 1u, INTEGRAL_ROW), 0);
    return lerp4(g_lo, g_hi, position - f32(i)) + (g_hi - g_lo) * (u.tf_last * (x - inside));
}

// One end of a pre-integrated segment: its TF position and G there.
struct SegmentPoint {
    x: f32,
    integral: vec4f,
}

fn segment_point(value: f32) -> SegmentPoint {
    let x = tf_position(value);
    return SegmentPoint(x, running_integral(x));
}

// SPEC §9 pre-integration (core/src/preintegration.rs): the straight (rgb, A) of
// the segment whose stored values run linearly from `front` to `back`: A the
// mean of the TF's A along it, rgb the A-weighted mean colour. A segment
// within one table entry takes the TF at its middle. Both are computed and
// one is selected, for the same reason as in running_integral.
fn preintegrated(front: SegmentPoint, back: SegmentPoint) -> vec4f {
    let dx = back.x - front.x;
    let short = abs(dx) * u.tf_last < 1.0;
    let g = transfer(clamp(0.5 * (front.x + back.x), 0.0, 1.0));
    let dg = back.integral - front.integral;
    let a = select(dg.a / select(dx, 1.0, short), g.a, short);
    if a <= 0.0 {
        return vec4f(0.0);
    }
    // The A-weighted mean colour: the segment's length cancels.
    return vec4f(select(dg.rgb / dg.a, g.rgb, short), a);
}

// The back end of the last pre-integrated segment: the front end of sample
// `next`'s, read and looked up once for both.
struct SegmentEnd {
    next: u32,
    point: SegmentPoint,
}

// The segment end before stages 3-5's first classified sample i: with
// PREINTEGRATED, its front end, read once per ray outside the sample loop.
fn first_segment_end(ray: PixelRay, seg: f32, i: u32) -> SegmentEnd {
    if !(PREINTEGRATED && SCALAR) {
        return SegmentEnd(i, SegmentPoint(0.0, vec4f(0.0)));
    }
    return SegmentEnd(i, segment_point(sample_level0(ray.o + segment_end_t(ray, seg, i) * ray.d).r));
}

// The classified sample i of stages 3-5 at p (sample_point): post-classified
// (classify_at), or with PREINTEGRATED the segment between segment_end_t i
// and i + 1, whose front end is the back end of sample i - 1 (`ends`: the
// same point, so the same value and the same G). Each sample reads one
// value, its back end. Sample i - 1 was not classified only where
// next_segment leapt to i: then segment i lies in a box of empty cells and
// adds exactly nothing, and only its back end is read (reading its front
// end too, in a branch, would cost a second read on every sample: a software
// rasteriser runs a branch's body on every lane under a mask). SPEC §8's
// factors at p either way.
fn classify_step(ray: PixelRay, seg: f32, p: vec3f, i: u32, ends: ptr<function, SegmentEnd>) -> vec4f {
    if PREINTEGRATED && SCALAR {
        let front = (*ends).point;
        let leapt_to = (*ends).next != i;
        let back = segment_point(sample_level0(ray.o + segment_end_t(ray, seg, i + 1u) * ray.d).r);
        *ends = SegmentEnd(i + 1u, back);
        return with_factors(p, select(preintegrated(front, back), vec4f(0.0), leapt_to));
    }
    return classify_at(p, sample_primary(p));
}

// f of SPEC §7, up to a positive scale and offset (what MIP, MinIP and the
// gradient compare): the stored value of a scalar volume, alpha of RGBA.
fn f_order(raw: vec4f) -> f32 {
    if SCALAR {
        return raw.r;
    }
    return raw.a;
}

