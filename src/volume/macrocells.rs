//! The macrocell grid for lossless empty-space skipping: one byte per cell of
//! `cell^3` voxels holding the largest alpha any trilinear sample taken inside
//! the cell can read. A sample at a point inside cell c reads voxels at most one
//! voxel outside the cell, so each cell takes the max over its voxels dilated
//! by one voxel on every side (clamped to the volume, as clamp-to-edge reads).
//! A cell of 0 therefore guarantees that every sample in it has alpha exactly 0:
//! skipping those samples leaves the image bit-identical.

use rayon::prelude::*;

use super::mips::LevelRef;

/// Cell sizes the renderer supports (voxels per cell edge).
pub const CELL_SIZES: [u32; 4] = [4, 8, 16, 32];

#[derive(Clone, Debug, PartialEq)]
pub struct MacrocellGrid {
    /// Voxels per cell edge.
    pub cell: u32,
    /// Cells per axis: `ceil(level dims / cell)`.
    pub dims: [u32; 3],
    /// Max reachable alpha per cell, x fastest.
    pub max_alpha: Vec<u8>,
}

impl MacrocellGrid {
    /// Builds the grid of `level` (level 0 for primary samples).
    pub fn build(level: LevelRef<'_>, cell: u32) -> Self {
        assert!(cell >= 1);
        let [nx, ny, nz] = level.dims;
        let dims = level.dims.map(|n| n.div_ceil(cell));
        let [gx, gy, _] = dims;
        // Per-axis dilated voxel range of cell c: [c*cell - 1, (c+1)*cell] clamped.
        let span = |c: u32, n: u32| ((c * cell).saturating_sub(1), ((c + 1) * cell).min(n - 1));
        // Each cell scans its dilated box: about (1 + 2/cell)^3 passes over the
        // volume, less where a cell saturates at 255 early.
        let mut max_alpha = vec![0u8; (gx * gy * dims[2]) as usize];
        max_alpha.par_chunks_mut((gx * gy) as usize).enumerate().for_each(|(cz, slab)| {
            let (z0, z1) = span(cz as u32, nz);
            for cy in 0..gy {
                let (y0, y1) = span(cy, ny);
                for cx in 0..gx {
                    let (x0, x1) = span(cx, nx);
                    let mut m = 0u8;
                    'scan: for z in z0..=z1 {
                        for y in y0..=y1 {
                            let row = (x0 + nx * (y + ny * z)) as usize;
                            for v in &level.voxels[row..=row + (x1 - x0) as usize] {
                                m = m.max(v[3]);
                                if m == 255 {
                                    break 'scan;
                                }
                            }
                        }
                    }
                    slab[(cx + gx * cy) as usize] = m;
                }
            }
        });
        Self { cell, dims, max_alpha }
    }

    /// The grid with twice the cell size. The dilated box of a cell of size 2s
    /// is exactly the union of its 2x2x2 children's dilated boxes, so this is
    /// the same grid [`Self::build`] makes with `2 * cell`, at a fraction of the cost.
    pub fn coarsen(&self) -> Self {
        let dims = self.dims.map(|n| n.div_ceil(2));
        let mut max_alpha = vec![0u8; dims.iter().map(|&d| d as usize).product()];
        for cz in 0..dims[2] {
            for cy in 0..dims[1] {
                for cx in 0..dims[0] {
                    let mut m = 0;
                    for dz in 0..2 {
                        for dy in 0..2 {
                            for dx in 0..2 {
                                let (x, y, z) = (2 * cx + dx, 2 * cy + dy, 2 * cz + dz);
                                if x < self.dims[0] && y < self.dims[1] && z < self.dims[2] {
                                    m = m.max(self.get(x, y, z));
                                }
                            }
                        }
                    }
                    max_alpha[(cx + dims[0] * (cy + dims[1] * cz)) as usize] = m;
                }
            }
        }
        Self { cell: self.cell * 2, dims, max_alpha }
    }

    /// Grids for every size in [`CELL_SIZES`], built once at the smallest.
    pub fn build_all(level: LevelRef<'_>) -> Vec<Self> {
        let mut grids = vec![Self::build(level, CELL_SIZES[0])];
        for _ in 1..CELL_SIZES.len() {
            let next = grids.last().expect("one grid").coarsen();
            grids.push(next);
        }
        grids
    }

    #[inline]
    pub fn get(&self, cx: u32, cy: u32, cz: u32) -> u8 {
        self.max_alpha[(cx + self.dims[0] * (cy + self.dims[1] * cz)) as usize]
    }

    /// Share of cells that are empty, for reports.
    pub fn empty_fraction(&self) -> f64 {
        self.max_alpha.iter().filter(|&&a| a == 0).count() as f64 / self.max_alpha.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::reference::sample;
    use crate::volume::Volume;

    fn sparse_volume(dims: [u32; 3]) -> Volume {
        let mut v = Volume::new(dims, vec![[0; 4]; crate::volume::voxel_count(dims)], "sparse");
        let mut h = 12345u32;
        for _ in 0..6 {
            h = h.wrapping_mul(1664525).wrapping_add(1013904223);
            let (x, y, z) = (h % dims[0], (h >> 8) % dims[1], (h >> 16) % dims[2]);
            let i = v.index(x, y, z);
            v.voxels[i] = [200, 100, 50, 1 + (h >> 24) as u8 % 254];
        }
        v
    }

    #[test]
    fn empty_cells_only_hold_zero_alpha_samples() {
        for (dims, cell) in [([37, 20, 29], 4), ([37, 20, 29], 8), ([64, 16, 16], 16), ([9, 33, 5], 8)] {
            let volume = sparse_volume(dims);
            let level = LevelRef { dims: volume.dims, voxels: &volume.voxels };
            let grid = MacrocellGrid::build(level, cell);
            assert_eq!(grid.dims, dims.map(|n| n.div_ceil(cell)));
            assert!(grid.empty_fraction() > 0.2, "the test volume should have empty cells");
            // Sample densely (including outside the box: clamp to edge) and check
            // that every sample in an empty cell is exactly transparent, and that
            // the cell max bounds every sample in the cell.
            let steps = 4 * dims.iter().max().unwrap();
            for k in 0..steps * 7 {
                let t = k as f64 / (steps * 7) as f64;
                let uvw = DVec3::new((t * 7.13).fract(), (t * 3.71).fract(), (t * 5.37).fract()) * 1.04 - 0.02;
                let a = (sample(level, uvw).w * 255.0).round() as u8;
                let voxel = uvw * DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64);
                let c = |axis: usize| ((voxel[axis].max(0.0) as u32) / cell).min(grid.dims[axis] - 1);
                let m = grid.get(c(0), c(1), c(2));
                assert!(a <= m, "{dims:?}/{cell}: sample alpha {a} above cell max {m} at {uvw:?}");
            }
        }
    }

    #[test]
    fn coarsening_equals_building_at_the_larger_size() {
        for dims in [[37, 20, 29], [64, 16, 16], [9, 33, 5], [1, 1, 1]] {
            let volume = sparse_volume(dims);
            let level = LevelRef { dims: volume.dims, voxels: &volume.voxels };
            for (grid, &cell) in MacrocellGrid::build_all(level).iter().zip(&CELL_SIZES) {
                assert_eq!(grid, &MacrocellGrid::build(level, cell), "{dims:?} cell {cell}");
            }
        }
    }

    #[test]
    fn full_and_empty_volumes() {
        let full = Volume::new([8, 8, 8], vec![[1, 2, 3, 255]; 512], "full");
        let grid = MacrocellGrid::build(LevelRef { dims: full.dims, voxels: &full.voxels }, 4);
        assert!(grid.max_alpha.iter().all(|&a| a == 255));
        let empty = Volume::new([8, 8, 8], vec![[9, 9, 9, 0]; 512], "empty");
        let grid = MacrocellGrid::build(LevelRef { dims: empty.dims, voxels: &empty.voxels }, 4);
        assert_eq!(grid.empty_fraction(), 1.0);
    }
}
