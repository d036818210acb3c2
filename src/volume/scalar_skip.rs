//! Lossless skipping for scalar volumes, whose occupancy follows the transfer
//! function (SPEC §6): built in two parts so that a TF edit costs little.
//!
//! - Once per volume ([`ScalarRanges::build`]): for every macrocell of level 0
//!   and every light-reach cell of each mip level, the smallest and largest
//!   data value among the texels a trilinear sample inside the cell can read.
//!   A trilinear sample is a convex combination of those texels, so every
//!   sample in the cell lies in that range.
//! - On each TF edit ([`ScalarRanges::grids`]): a cell is occupied when the
//!   GPU's TF table holds a non-zero alpha anywhere its range can reach. The
//!   table is read by linear interpolation between neighbouring entries, so
//!   the test covers the entries on both sides of the range, one more for
//!   rounding, and a margin for the 16-bit storage of the data values: a
//!   sample in an empty cell then reads alpha exactly 0, and skipping it
//!   leaves the image bit-identical.

use rayon::prelude::*;

use super::Volume;
use super::f_ranges::{RangeGrid, cell_ranges};
use super::light_reach::ReachOccupancy;
use super::macrocells::{CELL_SIZES, MacrocellGrid};
use super::mips::{LevelRef, MipChain};
use super::skip_grids::SkipGrids;

/// Per cell, `[min, max]` of the data values its samples can read.
#[derive(Clone, Debug, PartialEq)]
pub struct CellRanges {
    /// Cells per axis.
    pub dims: [u32; 3],
    /// x fastest.
    pub ranges: Vec<[f32; 2]>,
}

/// The value ranges of a scalar volume's skipping cells (built once).
#[derive(Clone, Debug, PartialEq)]
pub struct ScalarRanges {
    /// Level-0 dims.
    pub level0_dims: [u32; 3],
    /// Level 0's macrocells of [`CELL_SIZES`]`[0]` voxels.
    pub macrocells: CellRanges,
    /// Each level's light-reach cells, level 0 first.
    pub reach: Vec<CellRanges>,
    /// World size of a light-reach cell.
    pub reach_cell_world: glam::Vec3,
}

/// How the TF is looked up on the GPU, as the occupancy test needs it: the
/// table's alpha column and the mapping from a data value to a position.
#[derive(Clone, Copy)]
pub struct TfLookup<'a> {
    /// Alpha of each table entry; entry i sits at position i / (len - 1).
    pub alpha: &'a [f32],
    /// TF range `[lo, hi]` in data values.
    pub range: [f32; 2],
    /// Data units of one step of the stored (quantised) values: the GPU may
    /// read a value up to about this far from a texel's exact value.
    pub storage_step: f64,
}

/// For each entry, the nearest entry at or after it with non-zero alpha
/// (`len` if none): a range of entries holds a non-zero alpha iff
/// `next[lo] <= hi`, one lookup per cell.
fn next_nonzero(alpha: &[f32]) -> Vec<u32> {
    let mut next = vec![alpha.len() as u32; alpha.len() + 1];
    for i in (0..alpha.len()).rev() {
        next[i] = if alpha[i] > 0.0 { i as u32 } else { next[i + 1] };
    }
    next
}

impl TfLookup<'_> {
    /// Whether any sample with a data value in `[lo, hi]` can read a non-zero alpha.
    fn can_be_visible(&self, next: &[u32], [lo, hi]: [f32; 2]) -> bool {
        let last = (self.alpha.len() - 1) as f64;
        let [r0, r1] = [self.range[0] as f64, self.range[1] as f64];
        let width = r1 - r0;
        let margin = 2.0 * self.storage_step + 1e-6 * (r0.abs() + r1.abs() + width);
        let position = |v: f64| ((v - r0) / width).clamp(0.0, 1.0) * last;
        let first = (position(lo as f64 - margin).floor() - 1.0).max(0.0) as usize;
        let end = ((position(hi as f64 + margin).ceil() + 1.0).min(last)) as usize;
        next[first] as usize <= end
    }
}

impl ScalarRanges {
    /// The ranges of every cell of `volume` (a scalar volume) and its mips.
    ///
    /// `macrocells` are level 0's data-value ranges per macrocell of the
    /// smallest size, as [`RangeGrid::build`] makes them for the MIP, MinIP and
    /// iso skipping (the same cells: built once, used by both).
    pub fn build(volume: &Volume, mips: &MipChain, macrocells: &RangeGrid) -> Self {
        assert_eq!(macrocells.cell, CELL_SIZES[0], "level 0's ranges at the smallest macrocell size");
        assert_eq!(macrocells.dims, volume.dims.map(|n| n.div_ceil(CELL_SIZES[0])), "level 0's ranges of this volume");
        let macrocells = CellRanges { dims: macrocells.dims, ranges: macrocells.ranges.clone() };
        let extent = 2.0 * volume.box_half_extent();
        let (reach_dims, reach_cell_world) = ReachOccupancy::geometry(volume.dims, extent);
        let reach = (0..mips.level_count())
            .map(|k| {
                let level = mips.level(volume, k);
                CellRanges { dims: reach_dims, ranges: value_ranges(level, reach_dims, ReachOccupancy::texel_span(reach_dims, level.dims)) }
            })
            .collect();
        Self { level0_dims: volume.dims, macrocells, reach, reach_cell_world }
    }

    /// The skipping grids for one TF.
    pub fn grids(&self, tf: &TfLookup<'_>) -> SkipGrids {
        let start = std::time::Instant::now();
        let next = next_nonzero(tf.alpha);
        let occupancy = |c: &CellRanges| -> Vec<bool> { c.ranges.par_iter().map(|&r| tf.can_be_visible(&next, r)).collect() };
        let first = MacrocellGrid::from_occupancy(CELL_SIZES[0], self.level0_dims, self.macrocells.dims, &occupancy(&self.macrocells));
        let macrocells = MacrocellGrid::chain(first);
        let shadow =
            self.reach.iter().map(|c| ReachOccupancy { dims: c.dims, cell_world: self.reach_cell_world, occupied: occupancy(c) }).collect();
        SkipGrids { macrocells, shadow, build_ms: start.elapsed().as_secs_f64() * 1e3 }
    }
}

/// `[min, max]` of the data values of each cell's texel box (see [`cell_ranges`]).
fn value_ranges(level: LevelRef<'_>, dims: [u32; 3], span: impl Fn(usize, u32) -> (u32, u32) + Sync) -> Vec<[f32; 2]> {
    let values = level.values();
    cell_ranges(level.dims, dims, span, |i| values[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_nonzero_finds_the_first_visible_entry() {
        let next = next_nonzero(&[0.0, 0.0, 0.5, 0.0, 1.0, 0.0]);
        assert_eq!(next, vec![2, 2, 2, 4, 4, 6, 6]);
    }

    #[test]
    fn occupancy_covers_the_neighbouring_entries() {
        // 11 entries over [0, 10]: only entry 5 (value 5) is visible.
        let mut alpha = vec![0.0; 11];
        alpha[5] = 1.0;
        let tf = TfLookup { alpha: &alpha, range: [0.0, 10.0], storage_step: 0.0 };
        let next = next_nonzero(&alpha);
        assert!(tf.can_be_visible(&next, [5.0, 5.0]));
        // Values in (4, 6) read entry 5 through interpolation; one more entry for rounding.
        assert!(tf.can_be_visible(&next, [3.2, 3.4]));
        assert!(tf.can_be_visible(&next, [6.6, 7.0]));
        assert!(!tf.can_be_visible(&next, [0.0, 2.5]));
        assert!(!tf.can_be_visible(&next, [7.5, 10.0]));
        // Values beyond the range clamp to the end entries.
        assert!(!tf.can_be_visible(&next, [20.0, 30.0]));
        assert!(!tf.can_be_visible(&next, [-9.0, -1.0]));
    }

    #[test]
    fn empty_cells_hold_only_transparent_samples() {
        use crate::params::Transfer;
        use crate::reference::sample_value;
        // A ramp along x with a TF visible only in the middle of the range.
        let dims = [40, 12, 9];
        let values = (0..dims[0] * dims[1] * dims[2]).map(|i| ((i % dims[0]) as f32 * 7.0) % 200.0).collect();
        let volume = Volume::scalar(dims, values, "ramp");
        let mips = MipChain::build(&volume);
        let ranges = ScalarRanges::build(&volume, &mips, &RangeGrid::build(mips.level(&volume, 0), CELL_SIZES[0]));
        let tf =
            Transfer { range: Some([0.0, 200.0]), opacity: vec![[0.0, 0.0], [0.45, 0.0], [0.5, 1.0], [0.55, 0.0]], ..Default::default() };
        let alpha: Vec<f32> = (0..1024).map(|i| tf.alpha_at(i as f32 / 1023.0)).collect();
        let grids = ranges.grids(&TfLookup { alpha: &alpha, range: [0.0, 200.0], storage_step: 0.0 });
        let grid = &grids.macrocells[0];
        assert!(grid.empty_fraction() > 0.3 && grid.empty_fraction() < 1.0, "{}", grid.empty_fraction());
        let level = mips.level(&volume, 0);
        for k in 0..20_000 {
            let t = k as f64 / 20_000.0;
            let uvw = glam::DVec3::new((t * 7.13).fract(), (t * 3.71).fract(), (t * 5.37).fract());
            let v = sample_value(level, uvw);
            let voxel = uvw * glam::DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64);
            let c = [0, 1, 2].map(|a| ((voxel[a] / grid.cell as f64) as u32).min(grid.dims[a] - 1));
            if grid.get(c[0], c[1], c[2]) == 0 {
                let x = Transfer::position([0.0, 200.0], v as f32);
                assert_eq!(tf.alpha_at(x), 0.0, "value {v} in an empty cell {c:?} is visible");
            }
        }
    }
}
