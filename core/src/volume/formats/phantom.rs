//! `builtin:phantom<N>`: the 3D Shepp-Logan head phantom, Kak-Slaney variant (Kak & Slaney,
//! *Principles of Computerized Tomographic Imaging*, 1988, table 3.2, p. 102): ten ellipsoids,
//! each adding its intensity to the points inside it.
//!
//! Sampled at voxel centres over `[-1, 1]^3` (`p = -1 + (i + 0.5) * 2 / N` per axis), with the
//! phantom's axes taken as the volume's (x, y, z as in the table; z is the head's long axis).
//! An ellipsoid with centre `c`, semi-axes `(a, b, c)` and angle `θ` (a rotation about z, counter
//! clockwise from +x) contains `p` when `x'^2/a^2 + y'^2/b^2 + z'^2/c^2 <= 1` with
//! `x' = dx cos θ + dy sin θ`, `y' = -dx sin θ + dy cos θ`, `z' = dz`, `d = p - c`.
//!
//! Stored as int16 in milli-units: the table's intensities times 1000 (skull 2000, brain
//! 2000 - 980 = 1020, the small ±20 and +10 structures stay integers), so the soft-tissue
//! differences of 1 to 2 % survive. Values are exact integers (summed as integers).
//!
//! The phantom is not mirror-symmetric about x = 0: ellipsoids c/d (the ventricles) differ in
//! size and angle, and g, h, i sit off the midline. The other five are symmetric.

use rayon::prelude::*;

use super::{ScalarField, ScalarType};

/// Largest N of `builtin:phantom<N>`.
pub const MAX_N: u32 = 1024;

/// One ellipsoid of the table: centre, semi-axes, angle about z (degrees), intensity (milli-units).
#[derive(Clone, Copy, Debug)]
pub struct Ellipsoid {
    pub centre: [f64; 3],
    pub semi_axes: [f64; 3],
    pub theta_deg: f64,
    pub milli: i16,
}

const fn e(centre: [f64; 3], semi_axes: [f64; 3], theta_deg: f64, milli: i16) -> Ellipsoid {
    Ellipsoid { centre, semi_axes, theta_deg, milli }
}

/// Kak & Slaney table 3.2 (intensities ×1000).
pub const KAK_SLANEY: [Ellipsoid; 10] = [
    e([0.0, 0.0, 0.0], [0.69, 0.92, 0.9], 0.0, 2000),
    e([0.0, 0.0, 0.0], [0.6624, 0.874, 0.88], 0.0, -980),
    e([-0.22, 0.0, -0.25], [0.41, 0.16, 0.21], 108.0, -20),
    e([0.22, 0.0, -0.25], [0.31, 0.11, 0.22], 72.0, -20),
    e([0.0, 0.35, -0.25], [0.21, 0.25, 0.5], 0.0, 20),
    e([0.0, 0.1, -0.25], [0.046, 0.046, 0.046], 0.0, 20),
    e([-0.08, -0.65, -0.25], [0.046, 0.023, 0.02], 0.0, 10),
    e([0.06, -0.65, -0.25], [0.046, 0.023, 0.02], 90.0, 10),
    e([0.06, -0.105, 0.625], [0.056, 0.04, 0.1], 90.0, 20),
    e([0.0, 0.1, 0.625], [0.056, 0.056, 0.1], 0.0, -20),
];

impl Ellipsoid {
    pub fn contains(&self, p: [f64; 3]) -> bool {
        let (s, c) = self.theta_deg.to_radians().sin_cos();
        let d = [p[0] - self.centre[0], p[1] - self.centre[1], p[2] - self.centre[2]];
        let x = d[0] * c + d[1] * s;
        let y = -d[0] * s + d[1] * c;
        let [a, b, cz] = self.semi_axes;
        (x / a).powi(2) + (y / b).powi(2) + (d[2] / cz).powi(2) <= 1.0
    }
}

/// The phantom's value (milli-units) at a point.
pub fn value_at(p: [f64; 3]) -> i16 {
    KAK_SLANEY.iter().filter(|e| e.contains(p)).map(|e| e.milli).sum()
}

/// `Some(N)` for `builtin:phantom<N>` with N in 1..=[`MAX_N`].
pub fn parse_builtin_phantom(spec: &str) -> Option<u32> {
    let digits = spec.strip_prefix("builtin:phantom")?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let n: u32 = digits.parse().ok()?;
    (1..=MAX_N).contains(&n).then_some(n)
}

/// The phantom at `n^3` (n in 1..=[`MAX_N`]; panics otherwise).
pub fn phantom(n: u32) -> ScalarField {
    assert!((1..=MAX_N).contains(&n), "phantom size {n} not in 1..={MAX_N}");
    let nu = n as usize;
    let coord = |i: usize| -1.0 + (i as f64 + 0.5) * 2.0 / n as f64;
    let mut values = vec![0f32; nu * nu * nu];
    crate::volume::progress::begin("generating", n as u64);
    let progress = crate::volume::progress::current();
    values.par_chunks_mut(nu * nu).enumerate().for_each(|(z, slice)| {
        // A cancelled load's result is dropped: the rest is not worth filling.
        if progress.as_ref().is_some_and(|p| p.is_cancelled()) {
            return;
        }
        if let Some(p) = &progress {
            p.advance(1);
        }
        let pz = coord(z);
        // Only the ellipsoids this slice cuts.
        let cut: Vec<&Ellipsoid> = KAK_SLANEY.iter().filter(|e| (pz - e.centre[2]).abs() <= e.semi_axes[2]).collect();
        for (y, row) in slice.chunks_mut(nu).enumerate() {
            let py = coord(y);
            for (x, v) in row.iter_mut().enumerate() {
                let p = [coord(x), py, pz];
                *v = cut.iter().filter(|e| e.contains(p)).map(|e| e.milli).sum::<i16>() as f32;
            }
        }
    });
    ScalarField {
        dims: [n; 3],
        spacing: [1.0; 3],
        values: values.into(),
        frames: 1,
        stored_type: ScalarType::I16,
        notes: vec!["3D Shepp-Logan phantom (Kak-Slaney), intensities x1000 as int16".into()],
        extras: Default::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse() {
        assert_eq!(parse_builtin_phantom("builtin:phantom64"), Some(64));
        assert_eq!(parse_builtin_phantom("builtin:phantom1024"), Some(1024));
        for bad in ["builtin:phantom", "builtin:phantom0", "builtin:phantom1025", "builtin:phantom+8", "builtin:phantom8x", "phantom8"] {
            assert_eq!(parse_builtin_phantom(bad), None, "{bad}");
        }
    }

    #[test]
    fn dims_centre_and_range() {
        let f = phantom(33);
        assert_eq!(f.dims, [33, 33, 33]);
        assert_eq!(f.values.len(), 33 * 33 * 33);
        assert_eq!(f.stored_type, ScalarType::I16);
        // Voxel 16 of 33 is at 0 on each axis: inside ellipsoids a and b only.
        let centre = f.values.get(16 + 33 * (16 + 33 * 16));
        let expected: i16 = KAK_SLANEY.iter().filter(|e| e.contains([0.0; 3])).map(|e| e.milli).sum();
        assert_eq!(expected, 2000 - 980);
        assert_eq!(centre, expected as f32);
        // Corners are outside the head; the skull shell is the maximum.
        assert_eq!(f.values.get(0), 0.0);
        let (lo, hi) = f.min_max();
        assert_eq!(hi, 2000.0);
        assert!(lo >= 0.0, "{lo}");
    }

    #[test]
    fn mirror_symmetric_about_x_0_outside_the_off_midline_ellipsoids() {
        let n = 48usize;
        let f = phantom(n as u32);
        let coord = |i: usize| -1.0 + (i as f64 + 0.5) * 2.0 / n as f64;
        let asymmetric = [2, 3, 6, 7, 8];
        let (mut same, mut differ) = (0, 0);
        for z in 0..n {
            for y in 0..n {
                for x in 0..n / 2 {
                    let a = f.values.get(x + n * (y + n * z));
                    let b = f.values.get((n - 1 - x) + n * (y + n * z));
                    let p = [coord(x), coord(y), coord(z)];
                    let q = [-p[0], p[1], p[2]];
                    let in_asym = asymmetric.iter().any(|&k| KAK_SLANEY[k].contains(p) || KAK_SLANEY[k].contains(q));
                    if in_asym {
                        differ += (a != b) as u32;
                    } else {
                        assert_eq!(a, b, "voxel ({x}, {y}, {z}) and its mirror");
                        same += 1;
                    }
                }
            }
        }
        assert!(same > 0 && differ > 0, "{same} {differ}");
    }

    #[test]
    fn known_intensities_at_known_voxels_of_phantom128() {
        // Voxel i of 128 is at -1 + (i + 0.5) / 64. Each expected value is summed by hand from
        // Kak & Slaney's table (milli-units), not through `contains`.
        let f = phantom(128);
        assert_eq!((f.dims, f.values.len()), ([128; 3], 128 * 128 * 128));
        let at = |x: usize, y: usize, z: usize| f.values.get(x + 128 * (y + 128 * z));
        // Near the centre (0.0078 on each axis): skull a (2000) + brain b (-980).
        assert_eq!(at(64, 64, 64), 1020.0);
        // x = 0.664: inside a (semi-axis 0.69), outside b (0.6624): the skull alone.
        assert_eq!(at(106, 64, 64), 2000.0);
        // x = 0.6953: outside a too.
        assert_eq!(at(108, 64, 64), 0.0);
        // z = 0.9922 on the axis: above a's semi-axis 0.9.
        assert_eq!(at(64, 64, 127), 0.0);
        // (0.0078, 0.1016, -0.2578): tumour f (+20, radius 0.046 about (0, 0.1, -0.25)) inside e (+20).
        assert_eq!(at(64, 70, 47), 1060.0);
        // (0.0078, 0.3516, -0.2578): the middle of e, away from f: 1020 + 20.
        assert_eq!(at(64, 86, 47), 1040.0);
        // (-0.2266, -0.0078, -0.2578): near the centre of ventricle c (-20).
        assert_eq!(at(49, 63, 47), 1000.0);
        // (0.2266, -0.0078, -0.2578): near the centre of ventricle d (-20).
        assert_eq!(at(78, 63, 47), 1000.0);
        // A corner, outside everything.
        assert_eq!(at(0, 0, 0), 0.0);
    }
}
