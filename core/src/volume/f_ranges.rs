//! Per-macrocell ranges of `f`, the value the stages of SPEC §7 compare (the
//! data value of a scalar volume, the alpha of an RGBA one), for their
//! lossless skipping. Every trilinear sample inside a cell is a convex
//! combination of the texels of the cell dilated by one voxel, so it lies in
//! that box's `[min, max]`:
//!
//! - MIP skips a cell whose max cannot beat the running maximum (the first
//!   largest sample wins, so a sample equal to it does not either), MinIP one
//!   whose min cannot beat the running minimum;
//! - the isosurface skips a cell whose max is below the iso value.
//!
//! The ranges do not depend on the transfer function: built once per volume.
use super::ValuesRef;
use super::macrocells::{CELL_SIZES, MacrocellGrid, coarsen_cells, coarsening_chain};
use super::mips::{LevelRef, Texels};

/// `[min, max]` of f per cell of `cell^3` voxels (dilated by one voxel).
#[derive(Clone, Debug, PartialEq)]
pub struct RangeGrid {
    /// Voxels per cell edge.
    pub cell: u32,
    /// Cells per axis.
    pub dims: [u32; 3],
    /// Data values, or alphas in [0, 1]; x fastest.
    /// Shared: a scalar volume's finest grid is also its TF occupancy's input.
    pub ranges: std::sync::Arc<Vec<[f32; 2]>>,
}

impl RangeGrid {
    /// The grid of level 0 with `cell` voxels per edge.
    pub fn build(level: LevelRef<'_>, cell: u32) -> Self {
        let dims = level.dims.map(|n| n.div_ceil(cell));
        let span = MacrocellGrid::dilated_span(cell, level.dims);
        let ranges = match level.texels {
            // One loop per form (a match per value costs the 300 MB case a fifth).
            Texels::Scalar(values) => value_cell_ranges(level.dims, dims, span, values),
            // Alpha bytes ranged as bytes: `a / 255` keeps their order.
            Texels::Rgba8(voxels) => {
                cell_ranges(level.dims, dims, span, |i| voxels[i][3]).into_iter().map(|r| r.map(|a| a as f32 / 255.0)).collect()
            }
        };
        Self { cell, dims, ranges: ranges.into() }
    }

    /// The grid with twice the cell size: the dilated box of a cell of size 2s
    /// is the union of its children's, so its range is theirs combined.
    pub fn coarsen(&self) -> Self {
        let (dims, ranges) = coarsen_cells(
            self.dims,
            [f32::INFINITY, f32::NEG_INFINITY],
            |child| self.ranges[child],
            |r, c| [r[0].min(c[0]), r[1].max(c[1])],
        );
        Self { cell: self.cell * 2, dims, ranges: ranges.into() }
    }

    /// Grids for every size in [`CELL_SIZES`], the first built from `level`.
    pub fn build_all(level: LevelRef<'_>) -> Vec<Self> {
        Self::chain(Self::build(level, CELL_SIZES[0]))
    }

    /// `first` and its coarsenings, one per size in [`CELL_SIZES`].
    pub fn chain(first: Self) -> Vec<Self> {
        coarsening_chain(first, Self::coarsen)
    }
}

/// A value whose `[min, max]` per cell [`cell_ranges`] takes: data values as
/// f32, 16-bit codes and alpha bytes (an order-keeping map of the integers
/// gives the ranges of what they stand for, at a fraction of the cost).
pub trait RangeValue: Copy + Send + Sync {
    /// The range of no value.
    const EMPTY: [Self; 2];
    fn lo(self, other: Self) -> Self;
    fn hi(self, other: Self) -> Self;
}

impl RangeValue for f32 {
    const EMPTY: [f32; 2] = [f32::INFINITY, f32::NEG_INFINITY];
    #[inline]
    fn lo(self, other: Self) -> Self {
        self.min(other)
    }
    #[inline]
    fn hi(self, other: Self) -> Self {
        self.max(other)
    }
}

macro_rules! integer_range_value {
    ($t:ty) => {
        impl RangeValue for $t {
            const EMPTY: [$t; 2] = [<$t>::MAX, <$t>::MIN];
            #[inline]
            fn lo(self, other: Self) -> Self {
                Ord::min(self, other)
            }
            #[inline]
            fn hi(self, other: Self) -> Self {
                Ord::max(self, other)
            }
        }
    };
}
integer_range_value!(u8);
integer_range_value!(u16);

/// `[min, max]` of data values per cell ([`cell_ranges_of`]): codes are
/// ranged as integers, then mapped (`base + code` keeps their order, exactly).
pub fn value_cell_ranges(
    level_dims: [u32; 3],
    dims: [u32; 3],
    span: impl Fn(usize, u32) -> (u32, u32) + Sync,
    values: ValuesRef<'_>,
) -> Vec<[f32; 2]> {
    match values {
        ValuesRef::F32(v) => cell_ranges_of(level_dims, dims, span, v),
        ValuesRef::Codes { base, codes } => {
            use rayon::prelude::*;
            let ranges = cell_ranges_of(level_dims, dims, span, codes);
            ranges.par_iter().map(|&[lo, hi]| [base + lo as f32, base + hi as f32]).collect()
        }
    }
}

/// `[min, max]` of `values` (a level's texels) over each cell's texel box ([`cell_ranges`]).
pub fn cell_ranges_of<T: RangeValue>(
    level_dims: [u32; 3],
    dims: [u32; 3],
    span: impl Fn(usize, u32) -> (u32, u32) + Sync,
    values: &[T],
) -> Vec<[T; 2]> {
    reduce_cells(level_dims, dims, span, |first, last, r: &mut [T; 2]| {
        for &v in &values[first..=last] {
            r[0] = r[0].lo(v);
            r[1] = r[1].hi(v);
        }
    })
}

/// `[min, max]` of `value(texel index)` over each cell's texel box, `span(axis, c)`
/// giving the inclusive texel range of cell c along an axis; x fastest.
pub fn cell_ranges<T: RangeValue>(
    level_dims: [u32; 3],
    dims: [u32; 3],
    span: impl Fn(usize, u32) -> (u32, u32) + Sync,
    value: impl Fn(usize) -> T + Sync,
) -> Vec<[T; 2]> {
    reduce_cells(level_dims, dims, span, |first, last, r: &mut [T; 2]| {
        for i in first..=last {
            let v = value(i);
            r[0] = r[0].lo(v);
            r[1] = r[1].hi(v);
        }
    })
}

/// [`cell_ranges`] with `row(first, last, range)` merging texels `first..=last` (of one row) into
/// `range`.
fn reduce_cells<T: RangeValue>(
    level_dims: [u32; 3],
    dims: [u32; 3],
    span: impl Fn(usize, u32) -> (u32, u32) + Sync,
    row: impl Fn(usize, usize, &mut [T; 2]) + Sync,
) -> Vec<[T; 2]> {
    use rayon::prelude::*;
    let [nx, ny, _] = level_dims;
    let [gx, gy, gz] = dims;
    let x_spans: Vec<(u32, u32)> = (0..gx).map(|c| span(0, c)).collect();
    let y_spans: Vec<(u32, u32)> = (0..gy).map(|c| span(1, c)).collect();
    let mut out = vec![T::EMPTY; (gx * gy * gz) as usize];
    // Separably, per layer of cells (in parallel): each row of the layer's
    // planes reduced over every cell's x span, merged over the planes, then
    // over each cell's y span. The same ranges as box by box, with each
    // texel read about (x and z overlap) 2.25 times instead of 3.4 (cells of
    // 4 dilated by one texel).
    out.par_chunks_mut((gx * gy) as usize).enumerate().for_each(|(cz, layer)| {
        let (z0, z1) = span(2, cz as u32);
        let mut rows = vec![T::EMPTY; (gx * ny) as usize];
        for z in z0..=z1 {
            for y in 0..ny {
                let start = (nx * (y + ny * z)) as usize;
                let merged = &mut rows[(gx * y) as usize..(gx * (y + 1)) as usize];
                for (r, &(x0, x1)) in merged.iter_mut().zip(&x_spans) {
                    row(start + x0 as usize, start + x1 as usize, r);
                }
            }
        }
        for (cy, &(y0, y1)) in y_spans.iter().enumerate() {
            let cells = &mut layer[cy * gx as usize..(cy + 1) * gx as usize];
            cells.fill(T::EMPTY);
            for y in y0..=y1 {
                for (c, r) in cells.iter_mut().zip(&rows[(gx * y) as usize..(gx * (y + 1)) as usize]) {
                    c[0] = c[0].lo(r[0]);
                    c[1] = c[1].hi(r[1]);
                }
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::volume::Volume;
    use crate::volume::macrocells::map_cells;
    use crate::volume::mips::level0;
    use crate::volume::sampling::{f_of, sample_raw};

    fn check_bounds(volume: &Volume) {
        let level = level0(volume);
        for grid in RangeGrid::build_all(level) {
            let dims = volume.dims;
            for k in 0..5000 {
                let t = k as f64 / 5000.0;
                let uvw = DVec3::new((t * 7.13).fract(), (t * 3.71).fract(), (t * 5.37).fract());
                let f = f_of(sample_raw(level, uvw));
                let voxel = uvw * DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64);
                let c = [0, 1, 2].map(|a| ((voxel[a] / grid.cell as f64) as u32).min(grid.dims[a] - 1));
                let [lo, hi] = grid.ranges[(c[0] + grid.dims[0] * (c[1] + grid.dims[1] * c[2])) as usize];
                assert!(f >= lo as f64 - 1e-9 && f <= hi as f64 + 1e-9, "cell {} {c:?}: {f} outside [{lo}, {hi}]", grid.cell);
            }
        }
    }

    /// The separable reduction equals each cell's box read texel by texel,
    /// for block-aligned (macrocell) and world-sized (light reach) spans.
    #[test]
    fn separable_ranges_equal_each_cells_box() {
        let level_dims = [23, 17, 13];
        let values: Vec<f32> =
            (0..level_dims.iter().product::<u32>()).map(|i| ((i.wrapping_mul(2654435761) >> 18) % 997) as f32 - 400.0).collect();
        let block = (MacrocellGrid::dilated_span(4, level_dims), level_dims.map(|n| n.div_ceil(4)));
        let world = crate::volume::light_reach::ReachOccupancy::texel_span([7, 5, 4], level_dims);
        let check = |dims: [u32; 3], span: &(dyn Fn(usize, u32) -> (u32, u32) + Sync)| {
            let ranges = cell_ranges(level_dims, dims, span, |i| values[i]);
            let expected = map_cells(dims, [0f32; 2], span, |[(x0, x1), (y0, y1), (z0, z1)]| {
                let mut r = [f32::INFINITY, f32::NEG_INFINITY];
                for z in z0..=z1 {
                    for y in y0..=y1 {
                        for x in x0..=x1 {
                            let v = values[(x + level_dims[0] * (y + level_dims[1] * z)) as usize];
                            r = [r[0].min(v), r[1].max(v)];
                        }
                    }
                }
                r
            });
            assert_eq!(ranges, expected);
        };
        check(block.1, &block.0);
        check([7, 5, 4], &world);
    }

    #[test]
    fn every_sample_lies_in_its_cells_range() {
        let dims = [37, 20, 29];
        let values = (0..dims.iter().product::<u32>()).map(|i| ((i.wrapping_mul(2654435761) >> 20) % 1000) as f32 - 300.0).collect();
        check_bounds(&Volume::scalar(dims, values, "noise"));
        let voxels = (0..dims.iter().product::<u32>()).map(|i| [0, 0, 0, ((i.wrapping_mul(2654435761) >> 24) % 7 * 40) as u8]).collect();
        check_bounds(&Volume::new(dims, voxels, "alpha noise"));
    }
}
