//! How far a stage-5 shadow ray can still meet anything: for each cell of a
//! grid over the shadow mip level M, the distance along the light direction
//! past which every shadow ray that starts in the cell reads alpha exactly 0
//! on level M. The shadow loop stops there; the samples it leaves out would
//! each add exactly 0 to `shadow_i`, so the image is bit-identical (faithful).
//!
//! The grid partitions the world box into cells of about 8 level-0 voxels (at
//! most 32 per axis) whatever M is: finer than a texel of a coarse level, and
//! the finer the cells, the tighter the reach. A cell is occupied when any
//! level-M texel that a trilinear sample inside it can read has non-zero alpha.
//!
//! Why it is conservative: a shadow sample at `q = p + u L` with non-zero
//! alpha lies in an occupied cell. The same distance u
//! along the ray from the centre of p's cell lands within half a cell (per
//! axis) of q, so in a cell at most one away from q's: with the occupancy
//! dilated by one more cell, the walk from the centre meets an occupied cell
//! at u, and its exit distance bounds u.

use glam::{IVec3, Vec3};
use rayon::prelude::*;

use super::macrocells::max_alpha_per_cell;
use super::mips::LevelRef;

/// Level-0 voxels per reach cell edge (cells get larger past 32 per axis: the
/// reach is rebuilt on the CPU whenever the light moves, in about 3 ms at 32^3
/// cells and over ten times that at 64^3).
pub const CELL_VOXELS: u32 = 8;
const MAX_CELLS_PER_AXIS: u32 = 32;

/// Which cells of the world box can hold a non-zero shadow sample of one level.
#[derive(Clone, Debug, PartialEq)]
pub struct ReachOccupancy {
    /// Cells per axis.
    pub dims: [u32; 3],
    /// World size of one cell per axis.
    pub cell_world: Vec3,
    /// x fastest.
    pub occupied: Vec<bool>,
}

impl ReachOccupancy {
    /// The cells of a box of `extent` (world) over a volume of `level0_dims`,
    /// occupied where a trilinear read of `level` can be non-zero.
    pub fn build(level: LevelRef<'_>, level0_dims: [u32; 3], extent: Vec3) -> Self {
        let (dims, cell_world) = Self::geometry(level0_dims, extent);
        let occupied = max_alpha_per_cell(level, dims, 1, Self::texel_span(dims, level.dims)).into_iter().map(|a| a > 0).collect();
        Self { dims, cell_world, occupied }
    }

    /// Cells per axis and their world size for a volume of `level0_dims`
    /// filling a box of `extent`.
    pub fn geometry(level0_dims: [u32; 3], extent: Vec3) -> ([u32; 3], Vec3) {
        let cell = CELL_VOXELS.max(level0_dims.iter().max().copied().unwrap_or(1).div_ceil(MAX_CELLS_PER_AXIS));
        let dims = level0_dims.map(|n| n.div_ceil(cell).max(1));
        (dims, extent / Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32))
    }

    /// The inclusive texel range of a level of `level_dims` that a trilinear
    /// sample inside cell k of a `dims` grid (along one axis) can read: at
    /// texel coordinate x in [k n / g, (k + 1) n / g), floor(x - 0.5) and the
    /// one after, clamped to the level.
    pub fn texel_span(dims: [u32; 3], level_dims: [u32; 3]) -> impl Fn(usize, u32) -> (u32, u32) + Sync {
        move |axis: usize, k: u32| {
            let (g, n) = (dims[axis] as f64, level_dims[axis]);
            let lo = (k as f64 * n as f64 / g - 0.5).floor().max(0.0) as u32;
            let hi = (((k + 1) as f64 * n as f64 / g - 0.5).ceil().max(0.0) as u32).min(n - 1);
            (lo.min(n - 1), hi)
        }
    }

    #[inline]
    fn get(&self, x: u32, y: u32, z: u32) -> bool {
        self.occupied[(x + self.dims[0] * (y + self.dims[1] * z)) as usize]
    }
}

/// The reach of every cell of an occupancy grid, for one light direction.
#[derive(Clone, Debug, PartialEq)]
pub struct LightReach {
    /// Cells per axis (those of the macrocell grid).
    pub dims: [u32; 3],
    /// World size of one cell per axis.
    pub cell_world: Vec3,
    /// Distance from anywhere in the cell along the light beyond which shadow
    /// samples are all transparent; x fastest.
    pub reach: Vec<f32>,
}

impl LightReach {
    /// Reach of every cell of `grid` towards `light` (normalised here).
    pub fn build(grid: &ReachOccupancy, light: Vec3) -> Self {
        let cell_world = grid.cell_world;
        let dims = grid.dims;
        let occupied = dilated_occupancy(grid);
        let light = light.normalize();
        let cells = dims.iter().map(|&d| d as usize).product();
        let mut reach = vec![0f32; cells];
        let row = dims[0] as usize;
        reach.par_chunks_mut(row).enumerate().for_each(|(r, out)| {
            let cy = (r % dims[1] as usize) as i32;
            let cz = (r / dims[1] as usize) as i32;
            for (cx, value) in out.iter_mut().enumerate() {
                *value =
                    walk(&occupied, dims, IVec3::new(cx as i32, cy, cz), light / cell_world) * 1.0001 + 1e-4 * cell_world.max_element();
            }
        });
        Self { dims, cell_world, reach }
    }

    #[inline]
    pub fn get(&self, c: [u32; 3]) -> f32 {
        self.reach[(c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])) as usize]
    }
}

/// Occupancy over the grid padded by one cell on every side (index + 1),
/// dilated by one cell: true where the cell or a neighbour holds any alpha.
fn dilated_occupancy(grid: &ReachOccupancy) -> Vec<bool> {
    let [gx, gy, gz] = grid.dims.map(|d| d as i32);
    let (px, py, pz) = (gx + 2, gy + 2, gz + 2);
    let mut out = vec![false; (px * py * pz) as usize];
    for z in 0..gz {
        for y in 0..gy {
            for x in 0..gx {
                if !grid.get(x as u32, y as u32, z as u32) {
                    continue;
                }
                // Padded index of (x, y, z) is (x + 1, ...); mark it and its neighbours.
                for dz in 0..3 {
                    for dy in 0..3 {
                        for dx in 0..3 {
                            out[((x + dx) + px * ((y + dy) + py * (z + dz))) as usize] = true;
                        }
                    }
                }
            }
        }
    }
    out
}

/// Walks the padded, dilated occupancy from the centre of `start` along `dir`
/// (the light in cell units per world unit) and returns the world distance
/// at which the ray leaves the last occupied cell (0 if it meets none).
fn walk(occupied: &[bool], dims: [u32; 3], start: IVec3, dir: Vec3) -> f32 {
    let padded = IVec3::new(dims[0] as i32 + 2, dims[1] as i32 + 2, dims[2] as i32 + 2);
    let occupied_at = |c: IVec3| occupied[((c.x + 1) + padded.x * ((c.y + 1) + padded.y * (c.z + 1))) as usize];
    let step = IVec3::new(if dir.x >= 0.0 { 1 } else { -1 }, if dir.y >= 0.0 { 1 } else { -1 }, if dir.z >= 0.0 { 1 } else { -1 });
    // Distance (world) to cross one cell per axis, and to the first crossing from the centre.
    let t_delta = Vec3::new(1.0 / dir.x.abs(), 1.0 / dir.y.abs(), 1.0 / dir.z.abs());
    let mut t_next = 0.5 * t_delta;
    let mut cell = start;
    let lo = IVec3::splat(-1);
    let hi = IVec3::new(dims[0] as i32, dims[1] as i32, dims[2] as i32);
    let mut reach = 0.0;
    loop {
        let exit = t_next.min_element();
        if occupied_at(cell) {
            reach = exit;
        }
        if t_next.x <= t_next.y && t_next.x <= t_next.z {
            cell.x += step.x;
            t_next.x += t_delta.x;
        } else if t_next.y <= t_next.z {
            cell.y += step.y;
            t_next.y += t_delta.y;
        } else {
            cell.z += step.z;
            t_next.z += t_delta.z;
        }
        if cell.cmplt(lo).any() || cell.cmpgt(hi).any() || !exit.is_finite() {
            return reach;
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::camera::intersect_box;
    use crate::volume::Volume;
    use crate::volume::mips::MipChain;
    use crate::volume::sampling::sample;

    /// A 32^3 volume with a few small opaque blobs.
    fn blobs() -> Volume {
        let n = 32u32;
        let mut v = Volume::new([n; 3], vec![[0; 4]; (n * n * n) as usize], "blobs");
        for (cx, cy, cz) in [(6, 5, 9), (20, 24, 14), (27, 8, 26), (12, 18, 3)] {
            for z in cz..cz + 3 {
                for y in cy..cy + 2 {
                    for x in cx..cx + 3 {
                        let i = v.index(x, y, z);
                        v.rgba_mut().unwrap()[i] = [200, 150, 100, 180];
                    }
                }
            }
        }
        v
    }

    /// Every shadow sample past the reach of its start cell reads alpha 0, for
    /// many start points, light directions and levels.
    #[test]
    fn samples_beyond_the_reach_are_transparent() {
        let volume = blobs();
        let mips = MipChain::build(&volume);
        let h = volume.box_half_extent().as_dvec3();
        let (box_min, box_max) = (-h, h);
        let mut seed = 7u32;
        let mut next = || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            (seed >> 8) as f64 / 16_777_216.0
        };
        let mut checked = 0;
        for level in 0..5 {
            let lvl = mips.level(&volume, level);
            let grid = ReachOccupancy::build(lvl, volume.dims, (box_max - box_min).as_vec3());
            for _ in 0..6 {
                let light = DVec3::new(next() - 0.5, next() - 0.5, next() - 0.5).normalize();
                let reach = LightReach::build(&grid, light.as_vec3());
                for _ in 0..300 {
                    let p = box_min + DVec3::new(next(), next(), next()) * (box_max - box_min);
                    let Some((_, s)) = intersect_box(p, light, box_min, box_max) else { continue };
                    let cell = [0, 1, 2].map(|a| (((p[a] - box_min[a]) / reach.cell_world[a] as f64) as u32).min(reach.dims[a] - 1));
                    let r = reach.get(cell) as f64;
                    for j in 0..64 {
                        let u = s * (j as f64 + 0.5) / 64.0;
                        if u > r {
                            let q = p + u * light;
                            let a = sample(lvl, (q - box_min) / (box_max - box_min)).w;
                            assert_eq!(a, 0.0, "level {level}: alpha {a} at u {u} beyond reach {r}");
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert!(checked > 10_000, "the test reached beyond the reach often enough ({checked})");
    }

    #[test]
    fn reach_is_zero_in_empty_space_and_spans_an_occupied_path() {
        let volume = blobs();
        let mips = MipChain::build(&volume);
        let grid = ReachOccupancy::build(mips.level(&volume, 0), volume.dims, Vec3::splat(2.0));
        assert_eq!(grid.dims, [4, 4, 4]);
        let reach = LightReach::build(&grid, Vec3::Y);
        let empty = Volume::new([32; 3], vec![[0; 4]; 32 * 32 * 32], "empty");
        let none = LightReach::build(&ReachOccupancy::build(mips.level(&empty, 0), empty.dims, Vec3::splat(2.0)), Vec3::Y);
        assert!(none.reach.iter().all(|&r| r < 1e-3));
        // The blob at voxel (6, 5, 9) is in cell (0, 0, 1); from cell (0, 0, 1) upwards
        // the reach covers at least the cell itself.
        assert!(reach.get([0, 0, 1]) >= 0.25 * 0.5);
    }

    #[test]
    fn cells_are_eight_voxels_up_to_32_per_axis() {
        let extent = Vec3::splat(2.0);
        let small = Volume::new([40, 16, 8], vec![[0; 4]; 40 * 16 * 8], "small");
        let grid = ReachOccupancy::build(crate::volume::mips::level0(&small), small.dims, extent);
        assert_eq!(grid.dims, [5, 2, 1]);
        let big = [1024, 512, 256];
        let coarse = Volume::new([1, 1, 1], vec![[0, 0, 0, 255]], "one texel");
        let grid = ReachOccupancy::build(crate::volume::mips::level0(&coarse), big, extent);
        assert_eq!(grid.dims, [32, 16, 8]);
        assert!(grid.occupied.iter().all(|&o| o), "a one-texel level reads its texel everywhere");
    }
}
