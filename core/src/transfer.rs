//! The transfer function of a scalar volume (SPEC §6): its points, its range,
//! and its piecewise-linear lookups.

use glam::Vec3;

/// The transfer function of a scalar volume (SPEC §6): data values to RGBA.
#[derive(Clone, Debug, PartialEq)]
pub struct Transfer {
    /// Data values at TF positions 0 and 1 (`lo < hi`); `None`: the volume's min and max.
    pub range: Option<[f32; 2]>,
    /// `[x, alpha]` points, x strictly increasing, 1..=256 of them.
    pub opacity: Vec<[f32; 2]>,
    /// `[x, r, g, b]` points (linear light), x strictly increasing, 1..=256 of them.
    pub color: Vec<[f32; 4]>,
    /// SPEC §8 `gradient_opacity`: `[g, factor]` points (the rules of
    /// `opacity`); `None`: factor 1 everywhere, and no gradient is read.
    pub gradient_opacity: Option<Vec<[f32; 2]>>,
}

impl Default for Transfer {
    fn default() -> Self {
        Self {
            range: None,
            opacity: vec![[0.0, 0.0], [1.0, 1.0]],
            color: vec![[0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0]],
            gradient_opacity: None,
        }
    }
}

impl Transfer {
    /// Most points a list may have.
    pub const MAX_POINTS: usize = 256;

    /// The range used for a volume whose data values span `data_range` (SPEC §6:
    /// the volume's min and max by default, `[min, min + 1]` for a flat volume).
    pub fn effective_range(&self, data_range: [f32; 2]) -> [f32; 2] {
        match self.range {
            Some(r) => r,
            None if data_range[1] > data_range[0] => data_range,
            // Above 2^24, min + 1 rounds back to min in f32: the next float up
            // keeps lo < hi, so the flat volume sits at x = 0 as SPEC says.
            None => [data_range[0], (data_range[0] + 1.0).max(data_range[0].next_up())],
        }
    }

    /// TF position x of a data value for `range`.
    #[inline]
    pub fn position(range: [f32; 2], v: f32) -> f32 {
        ((v - range[0]) / (range[1] - range[0])).clamp(0.0, 1.0)
    }

    /// `A(x)`: linear between neighbouring points, the end values beyond them.
    pub fn alpha_at(&self, x: f32) -> f32 {
        piecewise(&self.opacity, x, |p| p[0], |p| [p[1]])[0]
    }

    /// The gradient-opacity factor at `g` (SPEC §8), 1 without the curve.
    pub fn gradient_factor_at(&self, g: f32) -> f32 {
        self.gradient_opacity.as_ref().map_or(1.0, |points| piecewise(points, g, |p| p[0], |p| [p[1]])[0])
    }

    /// `rgb(x)`, linear light.
    pub fn rgb_at(&self, x: f32) -> Vec3 {
        Vec3::from_array(piecewise(&self.color, x, |p| p[0], |p| [p[1], p[2], p[3]]))
    }
}

/// A piecewise-linear function of points sorted by x, held constant beyond the ends.
fn piecewise<P, const K: usize>(points: &[P], x: f32, xof: impl Fn(&P) -> f32, yof: impl Fn(&P) -> [f32; K]) -> [f32; K] {
    let first = &points[0];
    if x <= xof(first) {
        return yof(first);
    }
    for pair in points.windows(2) {
        let (x0, x1) = (xof(&pair[0]), xof(&pair[1]));
        if x <= x1 {
            let t = (x - x0) / (x1 - x0);
            let (y0, y1) = (yof(&pair[0]), yof(&pair[1]));
            return std::array::from_fn(|i| y0[i] + t * (y1[i] - y0[i]));
        }
    }
    yof(points.last().expect("at least one point"))
}
