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
    /// Per cell, the box of the voxels with alpha > 0 among those its samples
    /// read (the cell dilated by one voxel); empty where `max_alpha` is 0.
    pub occupied: Vec<VoxelBox>,
}

/// An inclusive box of level-0 voxel indices; empty when `lo > hi` on an axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VoxelBox {
    pub lo: [u16; 3],
    pub hi: [u16; 3],
}

impl VoxelBox {
    pub const EMPTY: Self = Self { lo: [u16::MAX; 3], hi: [0; 3] };

    pub fn is_empty(&self) -> bool {
        (0..3).any(|a| self.lo[a] > self.hi[a])
    }

    fn include(&mut self, other: &Self) {
        for a in 0..3 {
            self.lo[a] = self.lo[a].min(other.lo[a]);
            self.hi[a] = self.hi[a].max(other.hi[a]);
        }
    }
}

/// Bits of a [`MacrocellGrid::gpu_cells`] word.
pub mod gpu_layout {
    /// Bits 0-7: the empty distance ([`super::MacrocellGrid::empty_distance`]).
    pub const DISTANCE_MASK: u32 = 0xff;
    /// Bits 8-31: the occupied sub-box, six 4-bit fields (lo x, y, z, then hi
    /// x, y, z) in eighths of the cell edge from the cell's low corner.
    pub const SUB_BOX_SHIFT: u32 = 8;
    /// Sub-box units per cell edge.
    pub const SUB_BOX_STEPS: u32 = 8;
}

impl MacrocellGrid {
    /// Builds the grid of `level` (level 0 for primary samples).
    pub fn build(level: LevelRef<'_>, cell: u32) -> Self {
        assert!(cell >= 1);
        let dims = level.dims.map(|n| n.div_ceil(cell));
        // Per-axis dilated voxel range of cell c: [c*cell - 1, (c+1)*cell] clamped.
        // Each cell scans its dilated box: about (1 + 2/cell)^3 passes over the
        // volume, less where a cell saturates at 255 early.
        let scans = scan_cells::<true>(level, dims, 255, Self::dilated_span(cell, level.dims));
        let max_alpha = scans.iter().map(|s| s.max_alpha).collect();
        let occupied = scans.iter().map(|s| s.occupied).collect();
        Self { cell, dims, max_alpha, occupied }
    }

    /// The inclusive voxel range along an axis that samples inside cell c can
    /// read: the cell dilated by one voxel, `[c cell - 1, (c + 1) cell]`, clamped.
    pub fn dilated_span(cell: u32, level_dims: [u32; 3]) -> impl Fn(usize, u32) -> (u32, u32) + Sync {
        move |axis, c| ((c * cell).saturating_sub(1), ((c + 1) * cell).min(level_dims[axis] - 1))
    }

    /// A grid from each cell's occupancy alone (scalar volumes, whose
    /// occupancy follows the transfer function): an occupied cell's sub-box
    /// is the whole cell.
    pub fn from_occupancy(cell: u32, level_dims: [u32; 3], dims: [u32; 3], occupied: &[bool]) -> Self {
        let mut boxes = Vec::with_capacity(occupied.len());
        for cz in 0..dims[2] {
            for cy in 0..dims[1] {
                for cx in 0..dims[0] {
                    let c = [cx, cy, cz];
                    boxes.push(if occupied[(cx + dims[0] * (cy + dims[1] * cz)) as usize] {
                        VoxelBox {
                            lo: [0, 1, 2].map(|a| (c[a] * cell) as u16),
                            hi: [0, 1, 2].map(|a| (((c[a] + 1) * cell).min(level_dims[a]) - 1) as u16),
                        }
                    } else {
                        VoxelBox::EMPTY
                    });
                }
            }
        }
        let max_alpha = occupied.iter().map(|&o| if o { 255 } else { 0 }).collect();
        Self { cell, dims, max_alpha, occupied: boxes }
    }

    /// The grid with twice the cell size. The dilated box of a cell of size 2s
    /// is exactly the union of its 2x2x2 children's dilated boxes, so this is
    /// the same grid [`Self::build`] makes with `2 * cell`, at a fraction of the cost.
    pub fn coarsen(&self) -> Self {
        let (dims, cells) = coarsen_cells(
            self.dims,
            (0u8, VoxelBox::EMPTY),
            |child| (self.max_alpha[child], self.occupied[child]),
            |(m, mut b), (cm, cb)| {
                b.include(&cb);
                (m.max(cm), b)
            },
        );
        let (max_alpha, occupied) = cells.into_iter().unzip();
        Self { cell: self.cell * 2, dims, max_alpha, occupied }
    }

    /// Grids for every size in [`CELL_SIZES`], built once at the smallest.
    pub fn build_all(level: LevelRef<'_>) -> Vec<Self> {
        Self::chain(Self::build(level, CELL_SIZES[0]))
    }

    /// `first` (of the smallest size) and its coarsenings: one grid per size
    /// in [`CELL_SIZES`].
    pub fn chain(first: Self) -> Vec<Self> {
        coarsening_chain(first, Self::coarsen)
    }

    #[inline]
    pub fn index(&self, cx: u32, cy: u32, cz: u32) -> usize {
        (cx + self.dims[0] * (cy + self.dims[1] * cz)) as usize
    }

    #[inline]
    pub fn get(&self, cx: u32, cy: u32, cz: u32) -> u8 {
        self.max_alpha[self.index(cx, cy, cz)]
    }

    /// The part of cell `(cx, cy, cz)` where a sample can read a voxel with
    /// alpha > 0, in level-0 voxel coordinates (texel centres at k + 0.5),
    /// rounded outwards to eighths of the cell edge as the GPU stores it:
    /// `(lo, hi)` in units of `cell / 8` from the cell's low corner. A sample
    /// at x reads voxel v with a non-zero weight only for x in (v - 0.5, v + 1.5),
    /// so every sample in the cell outside this box is exactly transparent.
    /// `None` for an empty cell.
    pub fn sub_box(&self, cx: u32, cy: u32, cz: u32) -> Option<([u32; 3], [u32; 3])> {
        let b = self.occupied[self.index(cx, cy, cz)];
        if b.is_empty() {
            return None;
        }
        let cell = [cx, cy, cz];
        let mut lo = [0; 3];
        let mut hi = [0; 3];
        for a in 0..3 {
            (lo[a], hi[a]) = sub_box_span(self.cell, cell[a], b.lo[a] as u32, b.hi[a] as u32);
        }
        Some((lo, hi))
    }

    /// The words of the GPU grid ([`gpu_layout`]): each cell's empty distance,
    /// and for an occupied cell its [`Self::sub_box`].
    pub fn gpu_cells(&self) -> Vec<u32> {
        let distance = self.empty_distance();
        let [gx, gy, gz] = self.dims;
        let mut out = Vec::with_capacity(distance.len());
        for cz in 0..gz {
            for cy in 0..gy {
                for cx in 0..gx {
                    let mut word = distance[self.index(cx, cy, cz)] as u32;
                    if let Some((lo, hi)) = self.sub_box(cx, cy, cz) {
                        for (k, v) in lo.iter().chain(&hi).enumerate() {
                            word |= v << (gpu_layout::SUB_BOX_SHIFT + 4 * k as u32);
                        }
                    }
                    out.push(word);
                }
            }
        }
        out
    }

    /// Per cell, the Chebyshev distance (in cells) to the nearest cell that
    /// is not empty, saturating at 255: 0 for an occupied cell, and every cell
    /// within distance `d - 1` of a cell with distance `d` is empty, so a ray
    /// may leap through that whole cube of cells at once ([`chebyshev_distance`]).
    pub fn empty_distance(&self) -> Vec<u8> {
        chebyshev_distance(self.dims, |i| self.max_alpha[i] > 0)
    }

    /// Share of cells that are empty, for reports.
    pub fn empty_fraction(&self) -> f64 {
        self.max_alpha.iter().filter(|&&a| a == 0).count() as f64 / self.max_alpha.len() as f64
    }
}

/// Along one axis, the part of cell `c` (of `cell` voxels) where a sample
/// can read a voxel of the inclusive range `[lo, hi]`, in eighths of the cell
/// edge from its low corner, rounded outwards ([`MacrocellGrid::sub_box`]).
fn sub_box_span(cell: u32, c: u32, lo: u32, hi: u32) -> (u32, u32) {
    let steps = gpu_layout::SUB_BOX_STEPS as i64;
    let size = cell as i64;
    // In half voxels from the cell's low corner.
    let origin = 2 * c as i64 * size;
    let lo_half = (2 * lo as i64 - 1 - origin).clamp(0, 2 * size);
    let hi_half = (2 * hi as i64 + 3 - origin).clamp(0, 2 * size);
    // Half voxels to eighths of the cell: * steps / (2 size), outwards.
    ((lo_half * steps).div_euclid(2 * size) as u32, ((hi_half * steps + 2 * size - 1).div_euclid(2 * size)) as u32)
}

/// The words [`MacrocellGrid::gpu_cells`] gives for
/// [`MacrocellGrid::from_occupancy`]`(cell, level_dims, dims, occupied)`,
/// without building the grid (what a scalar volume's TF edit uploads): an
/// occupied cell's sub-box is the whole cell, so its fields depend on the
/// cell's index per axis alone.
pub fn occupancy_gpu_cells(cell: u32, level_dims: [u32; 3], dims: [u32; 3], occupied: &[bool]) -> Vec<u32> {
    let distance = chebyshev_distance(dims, |i| occupied[i]);
    // Per axis and cell index, the whole cell's sub-box fields in place.
    let fields: [Vec<u32>; 3] = std::array::from_fn(|a| {
        (0..dims[a])
            .map(|c| {
                let (lo, hi) = sub_box_span(cell, c, c * cell, ((c + 1) * cell).min(level_dims[a]) - 1);
                (lo << (gpu_layout::SUB_BOX_SHIFT + 4 * a as u32)) | (hi << (gpu_layout::SUB_BOX_SHIFT + 4 * (a as u32 + 3)))
            })
            .collect()
    });
    let [gx, gy, _] = dims.map(|d| d as usize);
    let mut out = vec![0u32; distance.len()];
    out.par_chunks_mut(gx * gy).enumerate().for_each(|(cz, slab)| {
        for cy in 0..gy {
            let yz = fields[1][cy] | fields[2][cz];
            let base = gx * (cy + gy * cz);
            for (cx, word) in slab[gx * cy..][..gx].iter_mut().enumerate() {
                let i = base + cx;
                *word = distance[i] as u32 | if occupied[i] { fields[0][cx] | yz } else { 0 };
            }
        }
    });
    out
}

/// Per cell of a `dims` grid (x fastest), the Chebyshev (L-infinity) distance
/// in cells to the nearest cell for which `occupied(index)` holds, saturating
/// at 255 (also where no cell is occupied).
///
/// Exact, by dilation: the cells within distance r of an occupied cell are the
/// occupied set dilated r times by a 3x3x3 cube, and a cube dilation is three
/// passes of a 3-wide one along x, y and z. The grid is held as bit rows (64
/// cells a word), so one dilation costs three passes over `cells / 64` words,
/// and the distance of a cell is the round in which its bit first turns on.
pub fn chebyshev_distance(dims: [u32; 3], occupied: impl Fn(usize) -> bool) -> Vec<u8> {
    let [gx, gy, gz] = dims.map(|d| d as usize);
    let words = gx.div_ceil(64);
    let rows = gy * gz;
    let mut reached = vec![0u64; words * rows];
    let mut distance = vec![255u8; gx * rows];
    let mut count = 0;
    for row in 0..rows {
        for x in 0..gx {
            if occupied(x + gx * row) {
                reached[row * words + x / 64] |= 1 << (x % 64);
                distance[x + gx * row] = 0;
                count += 1;
            }
        }
    }
    // The bits of a row's last word that are cells.
    let tail = if gx % 64 == 0 { u64::MAX } else { (1u64 << (gx % 64)) - 1 };
    let mut grown = vec![0u64; reached.len()];
    let mut along = vec![0u64; reached.len()];
    let mut round = 1u8;
    while count > 0 && count < gx * rows && round < 255 {
        // Along x: each bit and its neighbours, carried across words.
        for (out, row) in along.chunks_exact_mut(words).zip(reached.chunks_exact(words)) {
            for w in 0..words {
                let below = if w > 0 { row[w - 1] >> 63 } else { 0 };
                let above = if w + 1 < words { row[w + 1] << 63 } else { 0 };
                out[w] = row[w] | (row[w] << 1) | below | (row[w] >> 1) | above;
            }
            out[words - 1] &= tail;
        }
        // Along y, within each z plane.
        let plane = words * gy;
        for z in 0..gz {
            for y in 0..gy {
                let at = |y: usize| z * plane + y * words;
                for w in 0..words {
                    let mut m = along[at(y) + w];
                    if y > 0 {
                        m |= along[at(y - 1) + w];
                    }
                    if y + 1 < gy {
                        m |= along[at(y + 1) + w];
                    }
                    grown[at(y) + w] = m;
                }
            }
        }
        // Along z, into `along`; then the cells that turned on this round.
        for z in 0..gz {
            for i in 0..plane {
                let mut m = grown[z * plane + i];
                if z > 0 {
                    m |= grown[(z - 1) * plane + i];
                }
                if z + 1 < gz {
                    m |= grown[(z + 1) * plane + i];
                }
                along[z * plane + i] = m;
            }
        }
        for (k, (&now, &before)) in along.iter().zip(&reached).enumerate() {
            let mut new = now & !before;
            let (row, w) = (k / words, k % words);
            while new != 0 {
                let bit = new.trailing_zeros() as usize;
                distance[gx * row + 64 * w + bit] = round;
                count += 1;
                new &= new - 1;
            }
        }
        std::mem::swap(&mut reached, &mut along);
        round += 1;
    }
    distance
}

/// A grid of cells with twice the edge of a `dims` grid's: each cell is its
/// (up to) 2x2x2 children, read by index with `child` and folded from `empty`
/// with `combine`. Returns the new dims and cells, x fastest.
pub fn coarsen_cells<T: Copy>(dims: [u32; 3], empty: T, child: impl Fn(usize) -> T, combine: impl Fn(T, T) -> T) -> ([u32; 3], Vec<T>) {
    let coarse = dims.map(|n| n.div_ceil(2));
    let mut cells = Vec::with_capacity(coarse.iter().map(|&d| d as usize).product());
    for cz in 0..coarse[2] {
        for cy in 0..coarse[1] {
            for cx in 0..coarse[0] {
                let mut acc = empty;
                for d in 0..8u32 {
                    let (x, y, z) = (2 * cx + (d & 1), 2 * cy + ((d >> 1) & 1), 2 * cz + (d >> 2));
                    if x < dims[0] && y < dims[1] && z < dims[2] {
                        acc = combine(acc, child((x + dims[0] * (y + dims[1] * z)) as usize));
                    }
                }
                cells.push(acc);
            }
        }
    }
    (coarse, cells)
}

/// `first` and `CELL_SIZES.len() - 1` coarsenings of it, each of the one
/// before: a grid per size in [`CELL_SIZES`].
pub fn coarsening_chain<T>(first: T, coarsen: impl Fn(&T) -> T) -> Vec<T> {
    let mut grids = vec![first];
    for _ in 1..CELL_SIZES.len() {
        let next = coarsen(grids.last().expect("one grid"));
        grids.push(next);
    }
    grids
}

/// For each cell of a `dims` grid over `level`, the largest alpha among the
/// texels of its box, `span(axis, c)` giving the inclusive texel range of cell
/// c along an axis. A cell's scan stops once it reaches `enough` (255 for the
/// exact max, 1 to learn only whether anything is there). x fastest.
pub fn max_alpha_per_cell(level: LevelRef<'_>, dims: [u32; 3], enough: u8, span: impl Fn(usize, u32) -> (u32, u32) + Sync) -> Vec<u8> {
    scan_cells::<false>(level, dims, enough, span).into_iter().map(|s| s.max_alpha).collect()
}

/// What one cell's scan found.
#[derive(Clone, Copy)]
pub struct CellScan {
    pub max_alpha: u8,
    /// The box of its texels with alpha > 0 (only with `BOUNDS`).
    pub occupied: VoxelBox,
}

/// [`max_alpha_per_cell`], and with `BOUNDS` each cell's box of texels with
/// alpha > 0 too (which reads every texel: no early stop).
pub fn scan_cells<const BOUNDS: bool>(
    level: LevelRef<'_>,
    dims: [u32; 3],
    enough: u8,
    span: impl Fn(usize, u32) -> (u32, u32) + Sync,
) -> Vec<CellScan> {
    let [nx, ny, _] = level.dims;
    let empty = CellScan { max_alpha: 0, occupied: VoxelBox::EMPTY };
    map_cells(dims, empty, span, |[(x0, x1), (y0, y1), (z0, z1)]| {
        let mut scan = empty;
        'scan: for z in z0..=z1 {
            for y in y0..=y1 {
                let row = (x0 + nx * (y + ny * z)) as usize;
                let texels = &level.voxels()[row..=row + (x1 - x0) as usize];
                if BOUNDS {
                    let Some(first) = texels.iter().position(|v| v[3] > 0) else { continue };
                    let last = texels.iter().rposition(|v| v[3] > 0).unwrap_or(first);
                    scan.max_alpha = scan.max_alpha.max(texels[first..=last].iter().map(|v| v[3]).max().unwrap_or(0));
                    let row_box = VoxelBox {
                        lo: [(x0 as usize + first) as u16, y as u16, z as u16],
                        hi: [(x0 as usize + last) as u16, y as u16, z as u16],
                    };
                    scan.occupied.include(&row_box);
                } else {
                    for v in texels {
                        scan.max_alpha = scan.max_alpha.max(v[3]);
                        if scan.max_alpha >= enough {
                            break 'scan;
                        }
                    }
                }
            }
        }
        scan
    })
}

/// For each cell of a `dims` grid, `cell` of its inclusive texel ranges
/// `[(x0, x1), (y0, y1), (z0, z1)]` (`span(axis, c)` gives them per axis);
/// slabs of z in parallel, x fastest.
pub fn map_cells<T: Copy + Send + Sync>(
    dims: [u32; 3],
    empty: T,
    span: impl Fn(usize, u32) -> (u32, u32) + Sync,
    cell: impl Fn([(u32, u32); 3]) -> T + Sync,
) -> Vec<T> {
    let [gx, gy, gz] = dims;
    let mut out = vec![empty; (gx * gy * gz) as usize];
    out.par_chunks_mut((gx * gy) as usize).enumerate().for_each(|(cz, slab)| {
        let z = span(2, cz as u32);
        for cy in 0..gy {
            let y = span(1, cy);
            for cx in 0..gx {
                slab[(cx + gx * cy) as usize] = cell([span(0, cx), y, z]);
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
    use crate::volume::sampling::sample;

    fn sparse_volume(dims: [u32; 3]) -> Volume {
        let mut v = Volume::new(dims, vec![[0; 4]; crate::volume::voxel_count(dims)], "sparse");
        let mut h = 12345u32;
        for _ in 0..6 {
            h = h.wrapping_mul(1664525).wrapping_add(1013904223);
            let (x, y, z) = (h % dims[0], (h >> 8) % dims[1], (h >> 16) % dims[2]);
            let i = v.index(x, y, z);
            v.rgba_mut().unwrap()[i] = [200, 100, 50, 1 + (h >> 24) as u8 % 254];
        }
        v
    }

    #[test]
    fn empty_cells_only_hold_zero_alpha_samples() {
        for (dims, cell) in [([37, 20, 29], 4), ([37, 20, 29], 8), ([64, 16, 16], 16), ([9, 33, 5], 8)] {
            let volume = sparse_volume(dims);
            let level = crate::volume::mips::level0(&volume);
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
                // Inside the volume, a sample that is not exactly transparent
                // lies in its cell's sub-box, as the GPU decodes it.
                let inside = (0..3).all(|axis| (0.0..=dims[axis] as f64).contains(&voxel[axis]));
                if sample(level, uvw).w > 0.0 && inside {
                    let (lo, hi) = grid.sub_box(c(0), c(1), c(2)).expect("an occupied cell has a sub-box");
                    for axis in 0..3 {
                        let corner = (c(axis) * cell) as f64;
                        let unit = cell as f64 / gpu_layout::SUB_BOX_STEPS as f64;
                        let (box_lo, box_hi) = (corner + lo[axis] as f64 * unit, corner + hi[axis] as f64 * unit);
                        assert!(
                            (box_lo..=box_hi).contains(&voxel[axis]),
                            "{dims:?}/{cell}: non-zero sample at voxel {voxel:?} outside its cell's sub-box on axis {axis}: {box_lo}..{box_hi}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn sub_boxes_are_tight_around_a_lone_voxel() {
        // One voxel at (9, 2, 5): samples reading it lie in (8.5, 10.5) x (1.5, 3.5) x (4.5, 6.5).
        let dims = [16, 8, 8];
        let mut volume = Volume::new(dims, vec![[0; 4]; crate::volume::voxel_count(dims)], "lone");
        let i = volume.index(9, 2, 5);
        volume.rgba_mut().unwrap()[i] = [255, 255, 255, 255];
        let grid = MacrocellGrid::build(crate::volume::mips::level0(&volume), 4);
        // Cell (2, 0, 1) holds x in [8, 12): the sub-box starts at 8.5 (in
        // half-voxel steps of 1/8 of the cell) and ends at 10.5.
        assert_eq!(grid.sub_box(2, 0, 1), Some(([1, 3, 1], [5, 7, 5])));
        // Cell (1, 0, 1), x in [4, 8), reads voxel x = 8 at most, and cell
        // (2, 0, 0), z in [0, 4), voxel z = 4 at most: both empty.
        assert_eq!(grid.sub_box(1, 0, 1), None);
        assert_eq!(grid.sub_box(2, 0, 0), None);
        // Cell (3, 0, 1), x in [12, 16), reads voxel x = 11 at least: empty.
        assert_eq!(grid.sub_box(3, 0, 1), None);
        let words = grid.gpu_cells();
        let word = words[grid.index(2, 0, 1)];
        assert_eq!(word & gpu_layout::DISTANCE_MASK, 0, "occupied");
        let fields: Vec<u32> = (0..6).map(|k| (word >> (gpu_layout::SUB_BOX_SHIFT + 4 * k)) & 15).collect();
        assert_eq!(fields, [1, 3, 1, 5, 7, 5]);
        assert_eq!(words[grid.index(0, 0, 1)], 2, "an empty cell holds its distance alone");
    }

    #[test]
    fn coarsening_equals_building_at_the_larger_size() {
        for dims in [[37, 20, 29], [64, 16, 16], [9, 33, 5], [1, 1, 1]] {
            let volume = sparse_volume(dims);
            let level = crate::volume::mips::level0(&volume);
            for (grid, &cell) in MacrocellGrid::build_all(level).iter().zip(&CELL_SIZES) {
                assert_eq!(grid, &MacrocellGrid::build(level, cell), "{dims:?} cell {cell}");
            }
        }
    }

    #[test]
    fn empty_distance_is_the_chebyshev_distance_to_the_nearest_occupied_cell() {
        for dims in [[37, 20, 29], [9, 33, 5], [64, 16, 16]] {
            let volume = sparse_volume(dims);
            let grid = MacrocellGrid::build(crate::volume::mips::level0(&volume), 4);
            let distance = grid.empty_distance();
            let [gx, gy, gz] = grid.dims;
            let occupied: Vec<[i32; 3]> = (0..gz)
                .flat_map(|z| (0..gy).flat_map(move |y| (0..gx).map(move |x| [x, y, z])))
                .filter(|&[x, y, z]| grid.get(x, y, z) > 0)
                .map(|c| c.map(|v| v as i32))
                .collect();
            assert!(!occupied.is_empty());
            for z in 0..gz {
                for y in 0..gy {
                    for x in 0..gx {
                        let c = [x as i32, y as i32, z as i32];
                        let direct = occupied.iter().map(|o| (0..3).map(|a| (o[a] - c[a]).abs()).max().unwrap()).min().unwrap();
                        assert_eq!(distance[(x + gx * (y + gy * z)) as usize] as i32, direct.min(255), "{dims:?} cell {c:?}");
                    }
                }
            }
        }
        let empty = Volume::new([8, 8, 8], vec![[9, 9, 9, 0]; 512], "empty");
        let grid = MacrocellGrid::build(crate::volume::mips::level0(&empty), 4);
        assert!(grid.empty_distance().iter().all(|&d| d == 255), "no occupied cell: as far as it gets");
    }

    #[test]
    fn full_and_empty_volumes() {
        let full = Volume::new([8, 8, 8], vec![[1, 2, 3, 255]; 512], "full");
        let grid = MacrocellGrid::build(crate::volume::mips::level0(&full), 4);
        assert!(grid.max_alpha.iter().all(|&a| a == 255));
        let empty = Volume::new([8, 8, 8], vec![[9, 9, 9, 0]; 512], "empty");
        let grid = MacrocellGrid::build(crate::volume::mips::level0(&empty), 4);
        assert_eq!(grid.empty_fraction(), 1.0);
    }

    #[test]
    fn chebyshev_distance_across_several_words_a_row() {
        for (dims, every) in [([131, 3, 4], 97), ([64, 2, 9], 31), ([200, 1, 1], 150), ([5, 70, 3], 400)] {
            let n = (dims[0] * dims[1] * dims[2]) as usize;
            let occupied: Vec<bool> = (0..n).map(|i| (i.wrapping_mul(2654435761) >> 7) % every == 0).collect();
            assert!(occupied.iter().any(|&o| o));
            let distance = chebyshev_distance(dims, |i| occupied[i]);
            let coords = |i: usize| [i % dims[0] as usize, (i / dims[0] as usize) % dims[1] as usize, i / (dims[0] * dims[1]) as usize];
            for (i, &d) in distance.iter().enumerate() {
                let c = coords(i);
                let direct =
                    (0..n).filter(|&j| occupied[j]).map(|j| (0..3).map(|a| c[a].abs_diff(coords(j)[a])).max().unwrap()).min().unwrap();
                assert_eq!(d as usize, direct.min(255), "{dims:?} cell {c:?}");
            }
        }
        assert!(chebyshev_distance([300, 1, 1], |i| i == 0)[299] == 255, "saturates");
    }
}
