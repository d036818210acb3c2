//! The histogram of a scalar volume's data values (SPEC §6): what the transfer
//! function editor draws behind the opacity curve, and where its 1-99 % clip
//! comes from.

use rayon::prelude::*;

use super::{ScalarData, ValuesRef, Volume};

/// Bins a histogram gets by default: one per 8-bit step of a byte volume.
pub const DEFAULT_BINS: usize = 256;

/// Counts of data values in equal bins over `range`.
#[derive(Clone, Debug, PartialEq)]
pub struct Histogram {
    /// Values per bin; bin `i` holds `[lo + i w, lo + (i + 1) w)`, the last one
    /// `hi` too (`w = (hi - lo) / bins`). At least one bin.
    pub bins: Vec<u32>,
    /// The data range the bins cover, `lo <= hi`; a flat volume (`lo == hi`)
    /// has all its values in bin 0.
    pub range: [f32; 2],
}

impl Histogram {
    /// The histogram of `values` over `range` in `bins` bins (at least 1); values
    /// outside the range go to the end bins, non-finite ones are not counted.
    pub fn new<'a>(values: impl Into<ValuesRef<'a>>, range: [f32; 2], bins: usize) -> Self {
        let values = values.into();
        let n = bins.max(1);
        let [lo, hi] = range;
        let scale = if hi > lo { n as f32 / (hi - lo) } else { 0.0 };
        let counts = values
            .par_chunks(1 << 16)
            .fold(
                || vec![0u32; n],
                |mut counts, chunk| {
                    chunk.iter().for_each(|v| {
                        if v.is_finite() {
                            // The float-to-int cast saturates: below lo is bin 0.
                            let i = (((v - lo) * scale) as usize).min(n - 1);
                            counts[i] += 1;
                        }
                    });
                    counts
                },
            )
            .reduce(
                || vec![0u32; n],
                |mut a, b| {
                    a.iter_mut().zip(&b).for_each(|(a, b)| *a += b);
                    a
                },
            );
        Self { bins: counts, range }
    }

    /// The histogram of a scalar volume's values over their range.
    pub fn of_scalar(data: &ScalarData, bins: usize) -> Self {
        Self::new(&data.values, data.range, bins)
    }

    /// The histogram of a volume's data values, `None` for an RGBA volume.
    pub fn of_volume(volume: &Volume, bins: usize) -> Option<Self> {
        volume.scalar_data().map(|d| Self::of_scalar(d, bins))
    }

    /// All values counted.
    pub fn total(&self) -> u64 {
        self.bins.iter().map(|&c| u64::from(c)).sum()
    }

    /// Width of one bin in data units (0 for a flat volume).
    pub fn bin_width(&self) -> f32 {
        (self.range[1] - self.range[0]) / self.bins.len() as f32
    }

    /// The data value below which `p` percent (0..=100) of the values lie,
    /// linear within the bin it falls in; `range[0]` for an empty histogram.
    pub fn percentile(&self, p: f32) -> f32 {
        let total = self.total();
        if total == 0 || self.range[1] <= self.range[0] {
            return self.range[0];
        }
        let target = f64::from(p.clamp(0.0, 100.0)) / 100.0 * total as f64;
        let width = f64::from(self.bin_width());
        let mut below = 0.0f64;
        for (i, &c) in self.bins.iter().enumerate() {
            let c = f64::from(c);
            if c > 0.0 && below + c >= target {
                let t = ((target - below) / c).clamp(0.0, 1.0);
                let v = f64::from(self.range[0]) + (i as f64 + t) * width;
                return (v as f32).clamp(self.range[0], self.range[1]);
            }
            below += c;
        }
        self.range[1]
    }

    /// `ln(1 + count)` per bin, for a log-scale display.
    pub fn log_counts(&self) -> Vec<f32> {
        self.bins.iter().map(|&c| (c as f32).ln_1p()).collect()
    }

    /// The largest count (0 when empty).
    pub fn max_count(&self) -> u32 {
        self.bins.iter().copied().max().unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_every_value_in_its_bin() {
        let values: Vec<f32> = (0..1000).map(|i| i as f32 / 10.0).collect(); // 0.0 ..= 99.9
        let h = Histogram::new(&values, [0.0, 100.0], 10);
        assert_eq!(h.bins, vec![100; 10]);
        assert_eq!(h.total(), 1000);
        assert_eq!(h.bin_width(), 10.0);
        // The top of the range goes in the last bin, outside values in the end bins.
        let h = Histogram::new(&[100.0, -5.0, 250.0, f32::NAN, 50.0], [0.0, 100.0], 4);
        assert_eq!(h.bins, vec![1, 0, 1, 2]);
    }

    #[test]
    fn many_chunks_add_up() {
        // More than one rayon chunk (1 << 16), with a known split.
        let values: Vec<f32> = (0..300_000).map(|i| if i % 3 == 0 { 1.0 } else { 0.0 }).collect();
        let h = Histogram::new(&values, [0.0, 1.0], 2);
        assert_eq!(h.bins, vec![200_000, 100_000]);
    }

    #[test]
    fn percentiles_of_a_uniform_ramp() {
        let values: Vec<f32> = (0..10_000).map(|i| i as f32 / 9_999.0 * 200.0).collect();
        let h = Histogram::new(&values, [0.0, 200.0], 256);
        assert!((h.percentile(1.0) - 2.0).abs() < 1.0, "{}", h.percentile(1.0));
        assert!((h.percentile(50.0) - 100.0).abs() < 1.0, "{}", h.percentile(50.0));
        assert!((h.percentile(99.0) - 198.0).abs() < 1.0, "{}", h.percentile(99.0));
        assert_eq!(h.percentile(0.0), 0.0);
        assert_eq!(h.percentile(100.0), 200.0);
        assert!(h.percentile(1.0) < h.percentile(99.0));
    }

    #[test]
    fn percentiles_skip_empty_bins_and_clip_outliers() {
        // 98 % of the values at 10, 1 % at 0 and 1 % at 1000: the 1-99 % clip
        // lands on the bulk, not the outliers.
        let mut values = vec![10.0f32; 9_800];
        values.extend(std::iter::repeat_n(0.0, 100));
        values.extend(std::iter::repeat_n(1000.0, 100));
        let data = ScalarData::new(values);
        let h = Histogram::of_scalar(&data, 256);
        assert_eq!(h.range, [0.0, 1000.0]);
        assert!(h.percentile(1.0) <= h.bin_width(), "{}", h.percentile(1.0));
        let p99 = h.percentile(99.0);
        assert!((7.0..=15.0).contains(&p99), "{p99}");
    }

    #[test]
    fn flat_and_empty_volumes() {
        let h = Histogram::new(&[5.0; 10], [5.0, 5.0], 256);
        assert_eq!(h.bins[0], 10);
        assert_eq!(h.percentile(99.0), 5.0);
        let h = Histogram::new(&[], [0.0, 1.0], 0);
        assert_eq!(h.bins, vec![0]);
        assert_eq!(h.percentile(50.0), 0.0);
        assert_eq!(h.max_count(), 0);
    }

    #[test]
    fn log_counts_are_ln_1p() {
        let h = Histogram { bins: vec![0, 1, 99], range: [0.0, 3.0] };
        let l = h.log_counts();
        assert_eq!(l[0], 0.0);
        assert!((l[1] - 2f32.ln()).abs() < 1e-6);
        assert!((l[2] - 100f32.ln()).abs() < 1e-5);
    }

    #[test]
    fn rgba_volumes_have_none() {
        let v = Volume::new([1, 1, 1], vec![[0, 0, 0, 0]], "test");
        assert!(Histogram::of_volume(&v, 16).is_none());
        let v = Volume::scalar([2, 1, 1], vec![0.0, 1.0], "test");
        assert_eq!(Histogram::of_volume(&v, 2).unwrap().bins, vec![1, 1]);
    }
}
