//! Trilinear reads of one mip level (SPEC §1: texel centres at `(i + 0.5) / n`,
//! clamp to edge), in f64: what the CPU reference samples with, and what the
//! skipping grids' tests check their bounds against.

use glam::{DVec3, DVec4};

use super::mips::{LevelRef, Texels};

/// One trilinear sample of a level, before classification.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RawSample {
    /// Straight RGBA in [0, 1].
    Rgba(DVec4),
    /// A data value.
    Value(f64),
}

/// A trilinear read at `uvw` (texel centres at `(i + 0.5) / n`, clamp to
/// edge) of `K` channels, `texel(x, y, z)` giving a texel: nested lerps
/// `a + t (b - a)` along x, then y, then z, so a read between equal texels
/// gives exactly their value (MIP, MinIP and iso compare values exactly).
pub fn trilinear<const K: usize>(dims: [u32; 3], uvw: DVec3, texel: impl Fn(u32, u32, u32) -> [f64; K]) -> [f64; K] {
    let mut idx = [[0u32; 2]; 3];
    let mut frac = [0.0f64; 3];
    for axis in 0..3 {
        let n = dims[axis];
        let x = uvw[axis] * n as f64 - 0.5;
        let x0 = x.floor();
        frac[axis] = x - x0;
        let clamp = |i: f64| i.clamp(0.0, (n - 1) as f64) as u32;
        idx[axis] = [clamp(x0), clamp(x0 + 1.0)];
    }
    let lerp = |a: [f64; K], b: [f64; K], t: f64| std::array::from_fn(|c| a[c] + t * (b[c] - a[c]));
    let row = |y: u32, z: u32| lerp(texel(idx[0][0], y, z), texel(idx[0][1], y, z), frac[0]);
    let plane = |z: u32| lerp(row(idx[1][0], z), row(idx[1][1], z), frac[1]);
    lerp(plane(idx[2][0]), plane(idx[2][1]), frac[2])
}

/// Trilinear sample of a scalar level's data values at `uvw`.
pub fn sample_value(level: LevelRef<'_>, uvw: DVec3) -> f64 {
    trilinear(level.dims, uvw, |x, y, z| [level.value(x, y, z) as f64])[0]
}

/// Trilinear sample of one RGBA level at `uvw`, texel centres at `(i + 0.5) / n`,
/// clamp to edge; RGBA in [0, 1].
pub fn sample(level: LevelRef<'_>, uvw: DVec3) -> DVec4 {
    let c = trilinear(level.dims, uvw, |x, y, z| level.get(x, y, z).map(|b| b as f64));
    DVec4::from_array(c) / 255.0
}

/// `f` of SPEC §7: the data value, or the alpha of an RGBA sample.
pub fn f_of(s: RawSample) -> f64 {
    match s {
        RawSample::Rgba(c) => c.w,
        RawSample::Value(v) => v,
    }
}

/// Trilinear sample of one level at `uvw` (SPEC §1: texel centres at
/// `(i + 0.5) / n`, clamp to edge), of either kind.
pub fn sample_raw(level: LevelRef<'_>, uvw: DVec3) -> RawSample {
    match level.texels {
        Texels::Rgba8(_) => RawSample::Rgba(sample(level, uvw)),
        Texels::Scalar(_) => RawSample::Value(sample_value(level, uvw)),
    }
}
