//! The joint histogram behind the TF editor (as ParaView's 2D transfer
//! function editor shows it): voxels counted by data value (x, the editor's
//! axis) and gradient magnitude (y). Materials are the bright blobs along
//! the bottom, where the gradient is small; each boundary between two of
//! them is an arch from one blob to the other, whose top marks the value at
//! the boundary's middle. An opacity peak under an arch's foot shows that
//! boundary, and SPEC §8's gradient-opacity curve keeps or drops what lies
//! high on the arches.
//!
//! The gradient is the central difference of [`super::gradient`] in data
//! units per voxel, so the histogram depends on the volume alone (not on the
//! TF range, which a drag changes every frame); y runs from 0 to the 99.5th
//! percentile of the magnitude, so that a few sharp edges do not flatten
//! everything else against the bottom.

use rayon::prelude::*;

use super::gradient::{gradient_length, sample_stride};
use crate::volume::Volume;

/// Bins along the data value (x).
pub const VALUE_BINS: usize = 256;
/// Bins along the gradient magnitude (y).
pub const GRADIENT_BINS: usize = 96;
/// The share of voxels below the top of the y axis.
const TOP_PERCENTILE: f64 = 0.995;

/// Counts of (value, gradient magnitude) over a scalar volume.
#[derive(Clone, Debug, PartialEq)]
pub struct JointHistogram {
    /// Data values at the left and right edges.
    pub value_range: [f32; 2],
    /// The gradient magnitude at the top, data units per voxel (> 0).
    pub gradient_top: f32,
    pub value_bins: usize,
    pub gradient_bins: usize,
    /// Row-major from the bottom: `counts[g * value_bins + v]`; magnitudes
    /// above `gradient_top` count in the top row.
    pub counts: Vec<u32>,
}

impl JointHistogram {
    /// The histogram of a scalar volume over `value_range` (`None` for an
    /// RGBA volume or an empty range), from every `stride`-th voxel per axis,
    /// as [`super::gradient::gradient_histogram`] reads it ([`sample_stride`]).
    pub fn of_volume(volume: &Volume, value_range: [f32; 2], value_bins: usize, gradient_bins: usize) -> Option<Self> {
        let data = volume.scalar_data()?;
        let [lo, hi] = value_range;
        if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) || value_bins == 0 || gradient_bins == 0 {
            return None;
        }
        let dims = volume.dims;
        let stride = sample_stride(volume.voxel_count());
        let pairs: Vec<(f32, f32)> = (0..dims[2])
            .into_par_iter()
            .step_by(stride)
            .flat_map_iter(|z| {
                let values = data.values.as_ref();
                (0..dims[1]).step_by(stride).flat_map(move |y| {
                    (0..dims[0]).step_by(stride).map(move |x| {
                        let v = values.get(x as usize + dims[0] as usize * (y as usize + dims[1] as usize * z as usize));
                        (v, gradient_length(values, dims, [x, y, z]))
                    })
                })
            })
            .collect();
        let mut lengths: Vec<f32> = pairs.iter().map(|p| p.1).collect();
        let k = ((lengths.len() as f64 * TOP_PERCENTILE) as usize).min(lengths.len().saturating_sub(1));
        let top = if lengths.is_empty() { 0.0 } else { *lengths.select_nth_unstable_by(k, f32::total_cmp).1 };
        // A flat volume (or one whose edges are all rarer than the percentile) still gets an axis.
        let gradient_top = if top > 0.0 { top } else { lengths.iter().copied().fold(0.0, f32::max).max(f32::MIN_POSITIVE) };
        let mut counts = vec![0u32; value_bins * gradient_bins];
        let value_scale = value_bins as f32 / (hi - lo);
        let gradient_scale = gradient_bins as f32 / gradient_top;
        for (v, g) in pairs {
            if !(lo..=hi).contains(&v) {
                continue;
            }
            let column = (((v - lo) * value_scale) as usize).min(value_bins - 1);
            let row = ((g * gradient_scale) as usize).min(gradient_bins - 1);
            counts[row * value_bins + column] += 1;
        }
        Some(Self { value_range, gradient_top, value_bins, gradient_bins, counts })
    }

    /// An RGBA image of the counts (log scale), top row first as egui wants
    /// it: `color` with an alpha that grows with the count.
    pub fn image(&self, color: egui::Color32) -> egui::ColorImage {
        let top = self.counts.iter().copied().max().unwrap_or(0) as f32;
        let scale = if top > 0.0 { 1.0 / top.ln_1p() } else { 0.0 };
        let mut pixels = Vec::with_capacity(self.counts.len());
        for row in (0..self.gradient_bins).rev() {
            for &c in &self.counts[row * self.value_bins..(row + 1) * self.value_bins] {
                let level = (c as f32).ln_1p() * scale;
                let alpha = if c == 0 { 0 } else { (40.0 + 215.0 * level.powf(0.8)).round() as u8 };
                pixels.push(egui::Color32::from_rgba_unmultiplied(color.r(), color.g(), color.b(), alpha));
            }
        }
        egui::ColorImage::new([self.value_bins, self.gradient_bins], pixels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two materials, 100 below x = 16 and 900 from it on: flat inside each,
    /// one sharp boundary between them.
    fn two_materials() -> Volume {
        let n = 32u32;
        let values = (0..n * n * n).map(|i| if i % n < 16 { 100.0 } else { 900.0 }).collect();
        Volume::scalar([n, n, n], values, "test:two materials")
    }

    #[test]
    fn materials_sit_at_the_bottom_and_their_boundary_rises_between_them() {
        let h = JointHistogram::of_volume(&two_materials(), [0.0, 1000.0], 10, 8).unwrap();
        let at = |v: usize, g: usize| h.counts[g * 10 + v];
        // Away from the boundary the gradient is 0: the two materials' bins.
        assert!(at(1, 0) > 0 && at(9, 0) > 0);
        // On either side of it the central difference is (900 - 100) / 2 = 400.
        assert_eq!(h.gradient_top, 400.0);
        assert!(at(1, 7) > 0 && at(9, 7) > 0, "{:?}", h.counts);
        // Nothing in between: the data holds no values there.
        assert!((2..9).all(|v| (0..8).all(|g| at(v, g) == 0)));
        assert_eq!(h.counts.iter().map(|&c| c as usize).sum::<usize>(), 32 * 32 * 32);
        let image = h.image(egui::Color32::WHITE);
        assert_eq!(image.size, [10, 8]);
        // The top row of the image is the top of the axis.
        assert!(image.pixels[1].a() > 0 && image.pixels[7 * 10 + 1].a() > 0 && image.pixels[7 * 10 + 5].a() == 0);
    }

    #[test]
    fn values_outside_the_range_and_rgba_volumes_are_left_out() {
        let h = JointHistogram::of_volume(&two_materials(), [0.0, 500.0], 5, 4).unwrap();
        assert_eq!(h.counts.iter().map(|&c| c as usize).sum::<usize>(), 16 * 32 * 32);
        assert!(JointHistogram::of_volume(&two_materials(), [5.0, 5.0], 5, 4).is_none());
        let rgba = Volume::new([2, 2, 2], vec![[0u8; 4]; 8], "test:rgba");
        assert!(JointHistogram::of_volume(&rgba, [0.0, 1.0], 5, 4).is_none());
    }
}
