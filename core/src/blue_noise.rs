//! A tiled blue-noise mask for jittered sampling (SPEC §9 `jitter`), made here
//! by Ulichney's void-and-cluster method (1993), so that the CPU reference and
//! the shader read the very same values.
//!
//! The mask is a [`SIZE`] x [`SIZE`] tile of ranks `0..SIZE^2`, each once, laid
//! out so that every threshold of it is an even, clump-free set of pixels: its
//! power spectrum is low at low frequencies. A pixel's jitter offset is its
//! rank's centre, `(rank + 0.5) / SIZE^2`, which is exact as an f32, so the
//! texture the shader reads holds the same numbers as [`offset`] returns.
//!
//! The method, on the torus (the tile repeats):
//! 1. an initial pattern: a tenth of the pixels set by a fixed pseudo-random
//!    sequence, then, until it settles, the tightest cluster (the set pixel
//!    with the most Gaussian-filtered energy from the others) moves to the
//!    largest void (the unset pixel with the least);
//! 2. ranks below the initial count: remove the tightest cluster, one by one,
//!    giving each the count left;
//! 3. ranks from the initial count up: set the largest void, one by one.
//!
//! Ties go to the lowest index, so the mask is the same on every machine.

use std::sync::LazyLock;

/// The tile's side in pixels.
pub const SIZE: u32 = 64;
const N: usize = (SIZE * SIZE) as usize;
/// The filter's standard deviation in pixels (Ulichney's 1.5).
const SIGMA: f64 = 1.5;

/// The ranks, row by row (`y * SIZE + x`).
pub fn ranks() -> &'static [u16] {
    static RANKS: LazyLock<Vec<u16>> = LazyLock::new(void_and_cluster);
    &RANKS
}

/// The offsets `(rank + 0.5) / SIZE^2` as f32, row by row: the texture's texels.
pub fn offsets() -> &'static [f32] {
    static OFFSETS: LazyLock<Vec<f32>> = LazyLock::new(|| ranks().iter().map(|&r| rank_offset(r)).collect());
    &OFFSETS
}

fn rank_offset(rank: u16) -> f32 {
    (rank as f32 + 0.5) / N as f32
}

/// Where `seed` places the tile: a toroidal shift in pixels (`dx`, `dy`), so
/// that each seed gives another pattern of the same quality. The shader
/// computes the same integers.
pub fn seed_shift(seed: u32) -> (u32, u32) {
    let h = seed.wrapping_mul(0x9E37_79B9);
    (h >> 26, (h >> 20) & (SIZE - 1))
}

/// The jitter offset in (0, 1) of pixel (`px`, `py`) under `seed`.
pub fn offset(px: u32, py: u32, seed: u32) -> f32 {
    let (dx, dy) = seed_shift(seed);
    let x = px.wrapping_add(dx) % SIZE;
    let y = py.wrapping_add(dy) % SIZE;
    offsets()[(y * SIZE + x) as usize]
}

/// The Gaussian's weight between two pixels `d` apart on the torus, per offset.
fn kernel() -> Vec<f64> {
    let s = SIZE as i64;
    let mut k = vec![0.0; N];
    for dy in 0..s {
        for dx in 0..s {
            let wx = dx.min(s - dx) as f64;
            let wy = dy.min(s - dy) as f64;
            k[(dy * s + dx) as usize] = (-(wx * wx + wy * wy) / (2.0 * SIGMA * SIGMA)).exp();
        }
    }
    k
}

/// The energies of a binary pattern, kept up to date as pixels flip.
struct Field {
    kernel: Vec<f64>,
    set: Vec<bool>,
    energy: Vec<f64>,
}

impl Field {
    fn new() -> Self {
        Self { kernel: kernel(), set: vec![false; N], energy: vec![0.0; N] }
    }

    fn flip(&mut self, i: usize, on: bool) {
        debug_assert_ne!(self.set[i], on);
        self.set[i] = on;
        let s = SIZE as usize;
        let (ix, iy) = (i % s, i / s);
        let sign = if on { 1.0 } else { -1.0 };
        for y in 0..s {
            let ky = (y + s - iy) % s;
            for x in 0..s {
                let kx = (x + s - ix) % s;
                self.energy[y * s + x] += sign * self.kernel[ky * s + kx];
            }
        }
    }

    /// The set pixel with the most energy.
    fn tightest_cluster(&self) -> usize {
        let mut best = usize::MAX;
        for i in 0..N {
            if self.set[i] && (best == usize::MAX || self.energy[i] > self.energy[best]) {
                best = i;
            }
        }
        best
    }

    /// The unset pixel with the least energy.
    fn largest_void(&self) -> usize {
        let mut best = usize::MAX;
        for i in 0..N {
            if !self.set[i] && (best == usize::MAX || self.energy[i] < self.energy[best]) {
                best = i;
            }
        }
        best
    }
}

fn void_and_cluster() -> Vec<u16> {
    // Step 1: a tenth of the pixels from a fixed xorshift sequence.
    let initial = N / 10;
    let mut field = Field::new();
    let mut state = 0x2545_F491_u32;
    let mut count = 0;
    while count < initial {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        let i = state as usize % N;
        if !field.set[i] {
            field.flip(i, true);
            count += 1;
        }
    }
    // Settle: move the tightest cluster to the largest void until it would
    // go back where it came from. Each move lowers the total energy, so this
    // ends; the bound is a guard.
    for _ in 0..N * 4 {
        let cluster = field.tightest_cluster();
        field.flip(cluster, false);
        let void = field.largest_void();
        field.flip(void, true);
        if void == cluster {
            break;
        }
    }
    let settled = field.set.clone();
    let mut ranks = vec![0u16; N];
    // Step 2: ranks below the initial count, tightest clusters first out.
    let mut phase = Field::new();
    for i in (0..N).filter(|&i| settled[i]) {
        phase.flip(i, true);
    }
    for rank in (0..initial).rev() {
        let i = phase.tightest_cluster();
        phase.flip(i, false);
        ranks[i] = rank as u16;
    }
    // Step 3: ranks from the initial count up, largest voids first in.
    for rank in initial..N {
        let i = field.largest_void();
        field.flip(i, true);
        ranks[i] = rank as u16;
    }
    ranks
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_rank_appears_once() {
        let mut seen = vec![false; N];
        for &r in ranks() {
            assert!(!seen[r as usize], "rank {r} twice");
            seen[r as usize] = true;
        }
        assert!(offsets().iter().all(|&o| o > 0.0 && o < 1.0));
        // The f32 offsets are exact: rank + 0.5 over a power of two.
        assert!(offsets().iter().zip(ranks()).all(|(&o, &r)| (o as f64 * N as f64 - 0.5) == r as f64));
    }

    /// Power of the thresholded mask `rank < t` at radial frequency below
    /// `cutoff` (in cycles per tile), relative to its mean over all non-zero
    /// frequencies: about 1 for white noise, far less for blue noise.
    fn low_frequency_share(values: &[f64], cutoff: f64) -> f64 {
        let s = SIZE as usize;
        let mean = values.iter().sum::<f64>() / N as f64;
        let (mut low, mut low_n, mut all, mut all_n) = (0.0, 0, 0.0, 0);
        for v in 0..s {
            for u in 0..s {
                if u == 0 && v == 0 {
                    continue;
                }
                let (mut re, mut im) = (0.0, 0.0);
                for y in 0..s {
                    for x in 0..s {
                        let a = -2.0 * std::f64::consts::PI * ((u * x + v * y) as f64) / s as f64;
                        let f = values[y * s + x] - mean;
                        re += f * a.cos();
                        im += f * a.sin();
                    }
                }
                let p = re * re + im * im;
                let fu = u.min(s - u) as f64;
                let fv = v.min(s - v) as f64;
                all += p;
                all_n += 1;
                if (fu * fu + fv * fv).sqrt() < cutoff {
                    low += p;
                    low_n += 1;
                }
            }
        }
        (low / low_n as f64) / (all / all_n as f64)
    }

    #[test]
    fn its_thresholds_have_little_low_frequency_power() {
        // Half the pixels set: blue noise keeps the lowest frequencies nearly empty.
        let half: Vec<f64> = ranks().iter().map(|&r| if (r as usize) < N / 2 { 1.0 } else { 0.0 }).collect();
        let share = low_frequency_share(&half, SIZE as f64 / 8.0);
        assert!(share < 0.1, "low-frequency power {share} of the mean");
        // The same for a tenth, the sparse end.
        let tenth: Vec<f64> = ranks().iter().map(|&r| if (r as usize) < N / 10 { 1.0 } else { 0.0 }).collect();
        let share = low_frequency_share(&tenth, SIZE as f64 / 8.0);
        assert!(share < 0.25, "low-frequency power {share} of the mean");
        // White noise (a hash of the pixel) for scale: about 1.
        let white: Vec<f64> = (0..N as u32)
            .map(|i| {
                let h = (i ^ 0x9E37_79B9).wrapping_mul(0x85EB_CA6B);
                let h = (h ^ (h >> 13)).wrapping_mul(0xC2B2_AE35);
                if (h ^ (h >> 16)) & 1 == 0 { 1.0 } else { 0.0 }
            })
            .collect();
        let white_share = low_frequency_share(&white, SIZE as f64 / 8.0);
        eprintln!(
            "low-frequency power of half the mask: {:.3}; of white noise: {white_share:.3}",
            low_frequency_share(&half, SIZE as f64 / 8.0)
        );
        assert!(white_share > 0.5, "white noise {white_share}");
    }

    #[test]
    fn seeds_shift_the_tile() {
        assert_eq!(seed_shift(0), (0, 0));
        assert_eq!(offset(3, 5, 0), offsets()[(5 * SIZE + 3) as usize]);
        let (dx, dy) = seed_shift(7);
        assert!(dx < SIZE && dy < SIZE && (dx, dy) != (0, 0));
        assert_eq!(offset(0, 0, 7), offset(dx, dy, 0));
        // The tile repeats.
        assert_eq!(offset(1, 2, 9), offset(1 + SIZE, 2 + 3 * SIZE, 9));
    }
}
