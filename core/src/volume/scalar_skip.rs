//! Lossless skipping for scalar volumes, whose occupancy follows the transfer
//! function (SPEC §6): built in two parts so that a TF edit costs little.
//!
//! - Once per volume ([`ScalarRanges::build`]): for every macrocell of level 0
//!   and every light-reach cell of each mip level, the smallest and largest
//!   data value among the texels a trilinear sample inside the cell can read.
//!   A trilinear sample is a convex combination of those texels, so every
//!   sample in the cell lies in that range.
//! - On each TF edit ([`ScalarRanges::occupancy`]): a macrocell is occupied
//!   when the GPU's TF table holds a non-zero alpha anywhere its range can
//!   reach (one lookup in a table of the next non-zero entry, the
//!   max-opacity-over-range test). Only level 0's smallest macrocells are
//!   classified then; the grid of the cell size in use and the light-reach
//!   occupancy of the shadow mip in use are derived when a frame needs them
//!   ([`TfOccupancy`]). The
//!   table is read by linear interpolation between neighbouring entries, so
//!   the test covers the entries on both sides of the range, one more for
//!   rounding, and a margin for the 16-bit storage of the data values: a
//!   sample in an empty cell then reads alpha exactly 0, and skipping it
//!   leaves the image bit-identical.

use rayon::prelude::*;

use super::Volume;
use super::f_ranges::{RangeGrid, value_cell_ranges};
use super::light_reach::ReachOccupancy;
use super::macrocells::{CELL_SIZES, MacrocellGrid, occupancy_gpu_cells};
use super::mips::{LevelRef, MipChain};
use super::skip_grids::SkipGrids;

/// Per cell, `[min, max]` of the data values its samples can read.
#[derive(Clone, Debug, PartialEq)]
pub struct CellRanges {
    /// Cells per axis.
    pub dims: [u32; 3],
    /// x fastest.
    pub ranges: std::sync::Arc<Vec<[f32; 2]>>,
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

/// How the gradient-opacity curve is looked up on the GPU (row 1 of the
/// classification table, read linearly between entries at `g` in [0, 1]).
#[derive(Clone, Copy)]
pub struct GradientLookup<'a> {
    /// The factor of each entry; entry i sits at g = i / (len - 1).
    pub factor: &'a [f32],
    /// TF range `[lo, hi]` in data units: `g = |D| / (hi - lo)`.
    pub range: [f32; 2],
    /// Data units of one step of the stored values ([`TfLookup::storage_step`]).
    pub storage_step: f64,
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

/// The occupancy test of one TF, owned: [`TfLookup`] with its table of the
/// next non-zero entry.
#[derive(Clone, Debug)]
struct VisibilityTest {
    next: Vec<u32>,
    /// Entries - 1.
    last: f64,
    range: [f64; 2],
    margin: f64,
}

impl VisibilityTest {
    fn new(tf: &TfLookup<'_>) -> Self {
        let [r0, r1] = [tf.range[0] as f64, tf.range[1] as f64];
        let margin = 2.0 * tf.storage_step + 1e-6 * (r0.abs() + r1.abs() + (r1 - r0));
        Self { next: next_nonzero(tf.alpha), last: (tf.alpha.len() - 1) as f64, range: [r0, r1], margin }
    }

    /// Whether any sample with a data value in `[lo, hi]` can read a non-zero alpha.
    #[inline]
    fn can_be_visible(&self, [lo, hi]: [f32; 2]) -> bool {
        let [r0, r1] = self.range;
        let entries_per_unit = self.last / (r1 - r0);
        // In [0, last]: floor and ceil by integer conversion (a call to libm
        // each on a baseline x86-64 target, and this runs per cell).
        let position = |v: f64| ((v - r0) * entries_per_unit).clamp(0.0, self.last);
        let first = (position(lo as f64 - self.margin) as usize).saturating_sub(1);
        let high = position(hi as f64 + self.margin);
        let ceil = high as usize + usize::from((high as usize as f64) < high);
        let end = (ceil + 1).min(self.last as usize);
        self.next[first] as usize <= end
    }

    fn occupancy(&self, cells: &CellRanges) -> Vec<bool> {
        self.visible(&cells.ranges)
    }

    fn visible(&self, ranges: &[[f32; 2]]) -> Vec<bool> {
        let mut out = vec![false; ranges.len()];
        out.par_chunks_mut(4096).zip(ranges.par_chunks(4096)).for_each(|(o, r)| {
            for (o, &r) in o.iter_mut().zip(r) {
                *o = self.can_be_visible(r);
            }
        });
        out
    }
}

/// What one TF makes of a scalar volume's cells: the occupancy of level 0's
/// smallest macrocells, built on each TF edit, and on demand the macrocell
/// grid of any size and the light-reach occupancy of any level.
#[derive(Clone, Debug)]
pub struct TfOccupancy {
    test: VisibilityTest,
    /// Level 0's macrocells of [`CELL_SIZES`]`[0]` voxels; x fastest.
    pub macrocells: Vec<bool>,
}

impl TfOccupancy {
    /// The macrocell grid of `cell` voxels, as [`MacrocellGrid::build`]
    /// would make it from this TF's occupancy (tests, reports).
    pub fn macrocell_grid(&self, ranges: &ScalarRanges, cell: u32) -> MacrocellGrid {
        let first = MacrocellGrid::from_occupancy(CELL_SIZES[0], ranges.level0_dims, ranges.macrocells.dims, &self.macrocells);
        MacrocellGrid::chain(first).into_iter().find(|g| g.cell == cell).expect("a supported macrocell size")
    }

    /// The GPU words of the grid of `cell` voxels ([`MacrocellGrid::gpu_cells`])
    /// and its dims: what a TF edit uploads for the size in use.
    pub fn macrocell_words(&self, ranges: &ScalarRanges, cell: u32) -> ([u32; 3], Vec<u32>) {
        if cell == CELL_SIZES[0] {
            let dims = ranges.macrocells.dims;
            return (dims, occupancy_gpu_cells(cell, ranges.level0_dims, dims, &self.macrocells));
        }
        // A coarser cell's sub-box spans its occupied children only.
        let grid = self.macrocell_grid(ranges, cell);
        (grid.dims, grid.gpu_cells())
    }

    /// Per range (data values): whether a sample in it can read a non-zero
    /// alpha of this TF, the test the macrocells take (the label-aware
    /// ranges of [`super::labels::CellLabels::value_ranges`]).
    pub fn visible_ranges(&self, ranges: &[[f32; 2]]) -> Vec<bool> {
        self.test.visible(ranges)
    }

    /// The light-reach occupancy of mip `level` for this TF.
    pub fn shadow(&self, ranges: &ScalarRanges, level: usize) -> ReachOccupancy {
        let cells = &ranges.reach[level];
        ReachOccupancy { dims: cells.dims, cell_world: ranges.reach_cell_world, occupied: self.test.occupancy(cells) }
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
                CellRanges {
                    dims: reach_dims,
                    ranges: value_ranges(level, reach_dims, ReachOccupancy::texel_span(reach_dims, level.dims)).into(),
                }
            })
            .collect();
        Self { level0_dims: volume.dims, macrocells, reach, reach_cell_world }
    }

    /// Per macrocell of [`Self::macrocells`]: whether the gradient-opacity
    /// factor is 0 for every primary sample in it. A sample's half-difference
    /// vector is the trilinear (convex) blend of its texels' own (SPEC §8;
    /// clamp-to-edge at the faces), so each component is at most half the
    /// spread of the values within two voxels of the cell, which the value
    /// ranges of the cell and its 26 neighbours cover (a macrocell is at
    /// least 4 voxels a side, and each range already reaches one voxel out):
    /// `|D| <= sqrt(3) (hi - lo) / 2` and `g <= g_max`. The cell is empty when
    /// the curve, read linearly between entries as the shader does, is 0 on
    /// `[0, g_max]`. The bound needs no pass over the data (only the ranges
    /// every scalar volume has, streamed ones too) and is tight where the
    /// curve cuts: in flat regions. The margin covers the stored values'
    /// quantisation, the half floats of the GPU's half differences and the
    /// sampler's weights.
    pub fn gradient_empty(&self, lookup: &GradientLookup<'_>) -> Vec<bool> {
        let cells = &self.macrocells;
        let count = cells.ranges.len();
        let first_visible = next_nonzero(lookup.factor)[0] as usize;
        if first_visible == 0 {
            return vec![false; count];
        }
        let last = (lookup.factor.len() - 1) as f64;
        let span = (lookup.range[1] as f64 - lookup.range[0] as f64).abs();
        let margin = 4.0 * lookup.storage_step + 1e-6 * span;
        let [gx, gy, gz] = cells.dims.map(|n| n as i64);
        (0..count)
            .into_par_iter()
            .map(|i| {
                let c = [i as i64 % gx, (i as i64 / gx) % gy, i as i64 / (gx * gy)];
                let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
                for z in (c[2] - 1).max(0)..=(c[2] + 1).min(gz - 1) {
                    for y in (c[1] - 1).max(0)..=(c[1] + 1).min(gy - 1) {
                        for x in (c[0] - 1).max(0)..=(c[0] + 1).min(gx - 1) {
                            let [a, b] = cells.ranges[(x + gx * (y + gy * z)) as usize];
                            (lo, hi) = (lo.min(a), hi.max(b));
                        }
                    }
                }
                let d = 0.5 * 3f64.sqrt() * (hi as f64 - lo as f64);
                let g = ((d * (1.0 + 1e-3) + margin) / span).min(1.0);
                // Entries up to the one past ceil(g last) are read (one more
                // for rounding): all of them 0.
                let position = g * last;
                let end = (position as usize + usize::from((position as usize as f64) < position) + 1).min(last as usize);
                end < first_visible
            })
            .collect()
    }

    /// What a TF edit rebuilds: the occupancy of level 0's smallest macrocells.
    pub fn occupancy(&self, tf: &TfLookup<'_>) -> TfOccupancy {
        let test = VisibilityTest::new(tf);
        let macrocells = test.occupancy(&self.macrocells);
        TfOccupancy { test, macrocells }
    }

    /// Every skipping grid for one TF: the macrocells of every size and the
    /// light-reach occupancy of every level (tests; a frame builds only what
    /// it uses, [`TfOccupancy`]).
    pub fn grids(&self, tf: &TfLookup<'_>) -> SkipGrids {
        let start = std::time::Instant::now();
        let occupancy = self.occupancy(tf);
        let first = MacrocellGrid::from_occupancy(CELL_SIZES[0], self.level0_dims, self.macrocells.dims, &occupancy.macrocells);
        let macrocells = MacrocellGrid::chain(first);
        let shadow = (0..self.reach.len()).map(|level| occupancy.shadow(self, level)).collect();
        SkipGrids { macrocells, shadow, build_ms: start.elapsed().as_secs_f64() * 1e3 }
    }
}

/// `[min, max]` of the data values of each cell's texel box (see [`cell_ranges`]).
fn value_ranges(level: LevelRef<'_>, dims: [u32; 3], span: impl Fn(usize, u32) -> (u32, u32) + Sync) -> Vec<[f32; 2]> {
    value_cell_ranges(level.dims, dims, span, level.values())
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
        let tf = VisibilityTest::new(&TfLookup { alpha: &alpha, range: [0.0, 10.0], storage_step: 0.0 });
        assert!(tf.can_be_visible([5.0, 5.0]));
        // Values in (4, 6) read entry 5 through interpolation; one more entry for rounding.
        assert!(tf.can_be_visible([3.2, 3.4]));
        assert!(tf.can_be_visible([6.6, 7.0]));
        assert!(!tf.can_be_visible([0.0, 2.5]));
        assert!(!tf.can_be_visible([7.5, 10.0]));
        // Values beyond the range clamp to the end entries.
        assert!(!tf.can_be_visible([20.0, 30.0]));
        assert!(!tf.can_be_visible([-9.0, -1.0]));
    }

    #[test]
    fn empty_cells_hold_only_transparent_samples() {
        use crate::transfer::Transfer;
        use crate::volume::sampling::sample_value;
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

    /// Cells the gradient-opacity curve makes empty hold only samples of
    /// factor 0: a flat volume with a ramp and a step, and a curve 0 below g = 0.05.
    #[test]
    fn gradient_empty_cells_hold_only_samples_of_factor_zero() {
        use crate::transfer::Transfer;
        use crate::volume::sampling::sample_value;
        let dims = [36, 20, 24];
        // 0 for x < 12, a gentle ramp to x = 24 (1 a voxel: g = 0.001), then a step to 900.
        let values = (0..dims[0] * dims[1] * dims[2])
            .map(|i| match i % dims[0] {
                x if x < 12 => 0.0,
                x if x < 24 => (x - 12) as f32,
                _ => 900.0 + (i / dims[0] % 3) as f32,
            })
            .collect();
        let volume = Volume::scalar(dims, values, "steps");
        let mips = MipChain::build(&volume);
        let ranges = ScalarRanges::build(&volume, &mips, &RangeGrid::build(mips.level(&volume, 0), CELL_SIZES[0]));
        let tf = Transfer {
            range: Some([0.0, 1000.0]),
            gradient_opacity: Some(vec![[0.0, 0.0], [0.05, 0.0], [0.1, 1.0]]),
            ..Default::default()
        };
        let factor: Vec<f32> = (0..256).map(|i| tf.gradient_factor_at(i as f32 / 255.0)).collect();
        let empty = ranges.gradient_empty(&GradientLookup { factor: &factor, range: [0.0, 1000.0], storage_step: 0.02 });
        let cells = ranges.macrocells.dims;
        let at = |c: [u32; 3]| empty[(c[0] + cells[0] * (c[1] + cells[1] * c[2])) as usize];
        // The flat and ramp cells more than a cell from the step are empty, the step's are not.
        assert!(at([0, 2, 2]) && at([3, 2, 2]) && !at([4, 2, 2]) && !at([5, 2, 2]) && !at([6, 2, 2]), "{empty:?}");
        let level = mips.level(&volume, 0);
        let n = glam::DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64);
        for k in 0..20_000 {
            let t = k as f64 / 20_000.0;
            let uvw = glam::DVec3::new((t * 7.13).fract(), (t * 3.71).fract(), (t * 5.37).fract());
            let c: [u32; 3] = std::array::from_fn(|a| ((uvw[a] * n[a]) as u32 / CELL_SIZES[0]).min(cells[a] - 1));
            if at(c) {
                // SPEC §8's half differences of samples one voxel apart.
                let d = glam::DVec3::from_array(std::array::from_fn(|a| {
                    let mut h = glam::DVec3::ZERO;
                    h[a] = 1.0 / n[a];
                    0.5 * (sample_value(level, uvw + h) - sample_value(level, uvw - h))
                }));
                let g = (d.length() / 1000.0).clamp(0.0, 1.0) as f32;
                assert_eq!(tf.gradient_factor_at(g), 0.0, "g {g} in the empty cell {c:?}");
            }
        }
    }

    #[test]
    fn the_words_of_a_tf_edit_are_those_of_the_full_grids() {
        use crate::transfer::Transfer;
        let dims = [37, 21, 70];
        // A wrapped ramp: each TF below leaves some cells empty.
        let values = (0..dims[0] * dims[1] * dims[2])
            .map(|i: u32| {
                let (x, y, z) = (i % dims[0], (i / dims[0]) % dims[1], i / (dims[0] * dims[1]));
                ((x + 2 * y + 3 * z) as f32 * 1.3) % 300.0
            })
            .collect();
        let volume = Volume::scalar(dims, values, "wrapped ramp");
        let mips = MipChain::build(&volume);
        let ranges = ScalarRanges::build(&volume, &mips, &RangeGrid::build(mips.level(&volume, 0), CELL_SIZES[0]));
        for opacity in [vec![[0.0, 0.0], [0.9, 0.0], [0.95, 1.0]], vec![[0.0, 0.0], [0.5, 0.0], [0.52, 0.3], [0.54, 0.0]]] {
            let tf = Transfer { range: Some([0.0, 300.0]), opacity, ..Default::default() };
            let alpha: Vec<f32> = (0..1024).map(|i| tf.alpha_at(i as f32 / 1023.0)).collect();
            let lookup = TfLookup { alpha: &alpha, range: [0.0, 300.0], storage_step: 0.01 };
            let occupancy = ranges.occupancy(&lookup);
            let grids = ranges.grids(&lookup);
            assert!(grids.macrocells[0].empty_fraction() > 0.0 && grids.macrocells[0].empty_fraction() < 1.0);
            for grid in &grids.macrocells {
                assert_eq!(occupancy.macrocell_words(&ranges, grid.cell), (grid.dims, grid.gpu_cells()), "cell {}", grid.cell);
            }
            for (level, shadow) in grids.shadow.iter().enumerate() {
                assert_eq!(&occupancy.shadow(&ranges, level), shadow);
            }
        }
    }
}
