//! Pre-integrated classification (SPEC §9 `classification = "preintegrated"`):
//! a segment between two samples, along which the data value is taken as
//! linear, is classified by the TF's integral over it instead of the TF at
//! one point (Engel, Kraus and Ertl 2001, without self-attenuation inside
//! the segment). With `x(t) = x_f + t (x_b - x_f)`, `t` in [0, 1]:
//!
//! - `A_seg = ∫ A(x(t)) dt`, and the segment's opacity is
//!   `1 - exp(-C A_seg L)` for a segment of length `L`, as a sample's is;
//! - `rgb_seg = ∫ rgb(x(t)) A(x(t)) dt / A_seg` (the opacity-weighted mean
//!   colour; black where `A_seg = 0`).
//!
//! Both come from running integrals `G(x) = ∫_0^x (rgb A, A)`: the TF is
//! piecewise linear, so `rgb A` is piecewise quadratic and Simpson's rule on
//! each piece is exact; beyond [0, 1], where the TF position clamps, the
//! integrand is the end value. The CPU reference evaluates this exactly in
//! f64; the GPU reads `G` from a row of its classification table
//! ([`running_table`], as wide as the TF's).

use crate::transfer::Transfer;

/// The running integrals of a TF: exact at any position.
#[derive(Clone, Debug, PartialEq)]
pub struct TfIntegral {
    /// Every breakpoint of the opacity and colour lists, with 0 and 1, ascending.
    breaks: Vec<f64>,
    /// `G` at each breakpoint: `(∫ r A, ∫ g A, ∫ b A, ∫ A)` from 0.
    running: Vec<[f64; 4]>,
    opacity: Vec<[f64; 2]>,
    color: Vec<[f64; 4]>,
}

/// A piecewise-linear function of points sorted by x, constant beyond the ends (f64).
fn piecewise<const K: usize>(points: &[[f64; K]], x: f64) -> [f64; K] {
    let first = points[0];
    if x <= first[0] {
        return first;
    }
    for pair in points.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if x <= b[0] {
            let t = (x - a[0]) / (b[0] - a[0]);
            return std::array::from_fn(|i| if i == 0 { x } else { a[i] + t * (b[i] - a[i]) });
        }
    }
    *points.last().expect("at least one point")
}

impl TfIntegral {
    pub fn new(transfer: &Transfer) -> Self {
        let opacity: Vec<[f64; 2]> = transfer.opacity.iter().map(|p| p.map(f64::from)).collect();
        let color: Vec<[f64; 4]> = transfer.color.iter().map(|p| p.map(f64::from)).collect();
        let mut breaks: Vec<f64> =
            opacity.iter().map(|p| p[0]).chain(color.iter().map(|p| p[0])).filter(|x| (0.0..=1.0).contains(x)).collect();
        breaks.extend([0.0, 1.0]);
        breaks.sort_by(f64::total_cmp);
        breaks.dedup();
        let mut this = Self { breaks, running: Vec::new(), opacity, color };
        let mut sum = [0.0; 4];
        let mut running = vec![sum];
        for w in this.breaks.windows(2) {
            let piece = this.piece(w[0], w[1]);
            sum = std::array::from_fn(|i| sum[i] + piece[i]);
            running.push(sum);
        }
        this.running = running;
        this
    }

    /// `(rgb A, A)` at position `x` (clamped to [0, 1]).
    pub fn integrand(&self, x: f64) -> [f64; 4] {
        let x = x.clamp(0.0, 1.0);
        let a = piecewise(&self.opacity, x)[1];
        let c = piecewise(&self.color, x);
        [c[1] * a, c[2] * a, c[3] * a, a]
    }

    /// `∫_a^b` of the integrand over one piece (no breakpoint inside): Simpson, exact.
    fn piece(&self, a: f64, b: f64) -> [f64; 4] {
        let (fa, fm, fb) = (self.integrand(a), self.integrand(0.5 * (a + b)), self.integrand(b));
        std::array::from_fn(|i| (b - a) / 6.0 * (fa[i] + 4.0 * fm[i] + fb[i]))
    }

    /// `G(x) = ∫_0^x` of the integrand, for any x (beyond [0, 1] the end values continue).
    pub fn running(&self, x: f64) -> [f64; 4] {
        if x <= 0.0 {
            let g = self.integrand(0.0);
            return g.map(|v| v * x);
        }
        if x >= 1.0 {
            let (end, g) = (*self.running.last().expect("two breaks"), self.integrand(1.0));
            return std::array::from_fn(|i| end[i] + g[i] * (x - 1.0));
        }
        let k = self.breaks.partition_point(|&b| b <= x) - 1;
        let (start, piece) = (self.running[k], self.piece(self.breaks[k], x));
        std::array::from_fn(|i| start[i] + piece[i])
    }

    /// `(∫ rgb A dt, ∫ A dt)` over the segment from TF position `front` to
    /// `back` (unclamped positions: the TF clamps them).
    pub fn segment(&self, front: f64, back: f64) -> [f64; 4] {
        let span = back - front;
        if span.abs() < 1e-12 {
            return self.integrand(front);
        }
        let (gf, gb) = (self.running(front), self.running(back));
        std::array::from_fn(|i| (gb[i] - gf[i]) / span)
    }
}

/// `G` at `x = i / (n - 1)`, `(∫ rgb A, ∫ A)` as f32 (the GPU's table row).
pub fn running_table(transfer: &Transfer, entries: u32) -> Vec<[f32; 4]> {
    let integral = TfIntegral::new(transfer);
    let last = (entries - 1) as f64;
    (0..entries).map(|i| integral.running(i as f64 / last).map(|v| v as f32)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn numeric(integral: &TfIntegral, front: f64, back: f64) -> [f64; 4] {
        let n = 200_000;
        let mut sum = [0.0; 4];
        for k in 0..n {
            let t = (k as f64 + 0.5) / n as f64;
            let g = integral.integrand(front + t * (back - front));
            for i in 0..4 {
                sum[i] += g[i] / n as f64;
            }
        }
        sum
    }

    #[test]
    fn segments_match_a_numeric_integral_to_1e_6() {
        let tf = Transfer {
            range: None,
            opacity: vec![[0.0, 0.0], [0.3, 0.0], [0.4, 0.9], [0.45, 0.1], [0.8, 0.6]],
            color: vec![[0.1, 0.2, 0.9, 0.4], [0.5, 1.0, 0.3, 0.0], [0.9, 0.5, 0.5, 1.0]],
            gradient_opacity: None,
        };
        let integral = TfIntegral::new(&tf);
        for (front, back) in [(0.0, 1.0), (0.35, 0.42), (0.42, 0.35), (-0.5, 0.5), (0.7, 1.6), (0.2, 0.2 + 1e-9), (-2.0, -1.0)] {
            let exact = integral.segment(front, back);
            let approx = numeric(&integral, front, back);
            for i in 0..4 {
                assert!((exact[i] - approx[i]).abs() < 1e-6, "{front}..{back}: {exact:?} vs {approx:?}");
            }
        }
        // A segment that does not move samples the TF there.
        assert_eq!(integral.segment(0.4, 0.4), integral.integrand(0.4));
        assert!((integral.integrand(0.4)[3] - 0.9).abs() < 1e-6);
    }
}
