//! The procedural house scene, `builtin:house<N>`: a cube of `N^3` straight RGBA8
//! voxels (SPEC §1) with a house, a tree, chimney smoke and the ground, like the
//! course's `house64`.
//!
//! The scene is designed in normalised coordinates `p` in `[-1, 1]^3` (the world
//! box of a cube volume; voxel `i` has its centre at `(i + 0.5) / n * 2 - 1`), so it
//! is the same scene at every `N`; only walls and the tree trunk have a minimum
//! thickness in voxels (2 voxels for walls and roof, a 1-voxel radius for the
//! trunk) so they stay closed at small `N`. +y is up, the front of the house
//! faces +z (towards the default camera at `(0, 0, 3)`).
//!
//! Layout (normalised coordinates):
//!
//! | part | where | alpha |
//! |------|-------|-------|
//! | ground | `y < -0.75`, whole `x`/`z`; grass on top (0.05 deep, at least one voxel), soil below; a stone path in front of the door (`x` in `[-0.28, -0.12]`, `z > 0.35`) | 255 |
//! | house walls | `x` in `[-0.6, 0.2]`, `z` in `[-0.35, 0.35]`, `y` from `-0.75` to the eaves at `-0.15`; gables up to the ridge; walls `max(0.1, 4/N)` thick, the inside filled with a dim room colour (so the house is opaque even at low density) | 255 |
//! | roof | pitched 45°, `max(0.12, 4/N)` thick, ridge along `z` at `x = -0.2`, `y = 0.25`; overhang 0.08 (`x` in `[-0.68, 0.28]`, `z` in `[-0.43, 0.43]`) | 255 |
//! | door | front wall (`z` ≈ 0.35), `x` in `[-0.29, -0.11]`, `y` up to `-0.40` | 255 |
//! | windows | front: `x` in `[-0.52, -0.36]` and `[-0.04, 0.12]`, `y` in `[-0.58, -0.38]`, a round attic window at `(-0.2, 0.0)`; one in each side wall and the back wall | glass 90, frames 255 |
//! | chimney | `x` in `[0.0, 0.1]`, `z` in `[-0.22, -0.10]`, top at `y = 0.32` (on the +x roof slope) | 255 |
//! | smoke | from `(0.05, 0.32, -0.16)` rising to `y = 0.98`, drifting to `-x` (centre at `y = 0.65` ≈ `(-0.14, 0.65, -0.10)`, at the top ≈ `(-0.45, 0.98, -0.04)`), widening to radius ≈ 0.35 and fading out above `y` ≈ 0.7 | 1..=60 |
//! | tree | trunk at `(x, z) = (0.62, 0.05)` up to `y = 0.05`; foliage blobs around `(0.62, 0.05, 0.05)`, `x` ≈ `[0.32, 0.96]`, `y` ≈ `[-0.30, 0.47]`, `z` ≈ `[-0.24, 0.38]`; a few red apples | foliage 120..=200, trunk/apples 255 |
//!
//! Everything else is `[0, 0, 0, 0]`. With the default light (`+x +y`) the tree
//! shades the house's +x wall and the smoke casts a soft shadow down to the left.
//!
//! Generation is deterministic (integer-hash value noise; only IEEE basic float
//! operations and `sqrt`, no libm transcendentals, so it is the same on every
//! platform) and parallel over z slices: 256^3 takes about 0.15 s of wall time on
//! two idle cores in release (about 0.3 s of CPU time).

use rayon::prelude::*;

use super::{Volume, Voxel};

/// Largest `N` the generator is offered: 1024^3 RGBA8 is 4 GiB.
pub const MAX_BUILTIN_N: u32 = 1024;

/// `"builtin:house<N>"` with `N` a positive decimal integer (no sign, no leading
/// zeros) in `1..=MAX_BUILTIN_N` gives `Some(N)`; anything else gives `None`
/// (the caller reports the error).
pub fn parse_builtin(name: &str) -> Option<u32> {
    let digits = name.strip_prefix("builtin:house")?;
    if digits.is_empty() || digits.starts_with('0') || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let n: u32 = digits.parse().ok()?;
    (1..=MAX_BUILTIN_N).contains(&n).then_some(n)
}

/// The house scene at `n^3` voxels, with source `builtin:house{n}`.
///
/// # Panics
/// If `n == 0`.
pub fn house(n: u32) -> Volume {
    assert!(n >= 1, "builtin:house needs N >= 1");
    let nn = n as usize;
    let mut voxels: Vec<Voxel> = vec![[0; 4]; nn * nn * nn];
    let scene = Scene::new(n);
    super::progress::begin("generating", n as u64);
    let progress = super::progress::current();
    voxels.par_chunks_mut(nn * nn).enumerate().for_each(|(z, slice)| {
        // A cancelled load's result is dropped: the rest is not worth filling.
        if progress.as_ref().is_some_and(|p| p.is_cancelled()) {
            return;
        }
        scene.fill_slice(z, slice);
        if let Some(p) = &progress {
            p.advance(1);
        }
    });
    Volume::new([n, n, n], voxels, format!("builtin:house{n}"))
}

// ---------------------------------------------------------------------------
// Layout constants (normalised coordinates).

/// On a voxel boundary for every N that is a multiple of 8, so the ground is
/// exactly 1/8 of the volume there.
const GROUND_Y: f32 = -0.75;
const GRASS_DEPTH: f32 = 0.05;

const HX0: f32 = -0.6;
const HX1: f32 = 0.2;
const HZ0: f32 = -0.35;
const HZ1: f32 = 0.35;
const RIDGE_X: f32 = -0.2;
const RIDGE_Y: f32 = 0.25;
/// Slope of the roof: `(RIDGE_Y - eaves) / (RIDGE_X - HX0)` with eaves at -0.15.
const ROOF_K: f32 = 1.0;
const OVERHANG: f32 = 0.08;
/// Wall thickness (at least 2 voxels).
const WALL: f32 = 0.1;
/// Roof thickness, perpendicular to the slope (at least 2 voxels).
const ROOF_T: f32 = 0.12;
const BASE_H: f32 = 0.06;

const DOOR_X0: f32 = -0.29;
const DOOR_X1: f32 = -0.11;
const DOOR_Y1: f32 = -0.40;
const KNOB: [f32; 3] = [-0.145, -0.62, HZ1];
const KNOB_R: f32 = 0.025;

const WIN_Y0: f32 = -0.58;
const WIN_Y1: f32 = -0.38;
const FRAME_W: f32 = 0.02;
const SHUTTER_W: f32 = 0.05;
const FRONT_WINDOWS: [[f32; 2]; 2] = [[-0.52, -0.36], [-0.04, 0.12]];
const SIDE_WINDOW: [f32; 2] = [-0.1, 0.1];
const BACK_WINDOW: [f32; 2] = [-0.3, -0.1];
const ATTIC: [f32; 2] = [RIDGE_X, 0.0];
const ATTIC_R: f32 = 0.07;

const CH_X0: f32 = 0.0;
const CH_X1: f32 = 0.1;
const CH_Z0: f32 = -0.22;
const CH_Z1: f32 = -0.10;
const CH_TOP: f32 = 0.32;
const CH_CAP: f32 = 0.035;
const CH_CAP_OUT: f32 = 0.015;

const SMOKE_Y0: f32 = 0.30;
const SMOKE_Y1: f32 = 0.98;
const SMOKE_MAX_ALPHA: f32 = 60.0;
/// Noise can push smoke this far (as a fraction of the local radius) outside it.
const SMOKE_REACH: f32 = 1.45;

const TRUNK_XZ: [f32; 2] = [0.62, 0.05];
const TRUNK_TOP: f32 = 0.05;
const TRUNK_R: f32 = 0.045;
/// Foliage blobs: centre and radius.
const BLOBS: [([f32; 3], f32); 5] = [
    ([0.62, 0.05, 0.05], 0.26),
    ([0.52, -0.10, 0.15], 0.17),
    ([0.76, -0.08, -0.04], 0.17),
    ([0.63, 0.27, 0.02], 0.17),
    ([0.70, 0.10, 0.20], 0.15),
];
const FOLIAGE_REACH: f32 = 1.2;
const APPLES: [[f32; 3]; 6] =
    [[0.66, 0.07, 0.30], [0.50, -0.06, 0.29], [0.78, -0.10, 0.16], [0.60, 0.30, 0.17], [0.86, 0.06, 0.08], [0.43, 0.02, 0.17]];
const APPLE_R: f32 = 0.032;

// Colours (linear straight RGB bytes).
const PLASTER: [f32; 3] = [232.0, 218.0, 188.0];
const STONE: [f32; 3] = [125.0, 118.0, 110.0];
const ROOF: [f32; 3] = [160.0, 48.0, 32.0];
const WOOD: [f32; 3] = [92.0, 52.0, 28.0];
const FRAME: [f32; 3] = [245.0, 245.0, 238.0];
const SHUTTER: [f32; 3] = [50.0, 105.0, 70.0];
/// The inside of the house (seen through the windows).
const ROOM: [f32; 3] = [72.0, 54.0, 40.0];
const GLASS: [u8; 4] = [80, 130, 190, 90];
const BRASS: [f32; 3] = [225.0, 180.0, 60.0];
const BRICK: [f32; 3] = [150.0, 82.0, 62.0];
const CAP: [f32; 3] = [85.0, 80.0, 80.0];
const SOOT: [f32; 3] = [30.0, 26.0, 26.0];
const GRASS: [f32; 3] = [70.0, 140.0, 45.0];
const SOIL: [f32; 3] = [105.0, 72.0, 42.0];
const PATH: [f32; 3] = [175.0, 165.0, 145.0];
const BARK: [f32; 3] = [100.0, 64.0, 34.0];
const LEAF: [f32; 3] = [48.0, 128.0, 40.0];
const APPLE: [f32; 3] = [205.0, 30.0, 25.0];
const SMOKE: [f32; 3] = [150.0, 150.0, 158.0];

// ---------------------------------------------------------------------------
// Noise: integer hash value noise, deterministic everywhere.

#[inline]
fn hash3(x: i32, y: i32, z: i32, seed: u32) -> u32 {
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ (z as u32).wrapping_mul(0xcb1a_b31f)
        ^ seed.wrapping_mul(0x9e37_79b9);
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846c_a68b);
    h ^= h >> 16;
    h
}

#[inline]
fn unit(h: u32) -> f32 {
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

#[inline]
fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t
}

#[inline]
fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// `floor(x)` as an integer, without a libm call (baseline x86-64 has no SSE4.1 `roundps`).
#[inline]
fn floor_i(x: f32) -> i32 {
    let i = x as i32;
    i - (x < i as f32) as i32
}

/// `x - floor(x)`.
#[inline]
fn frac(x: f32) -> f32 {
    x - floor_i(x) as f32
}

/// Value noise in `[0, 1)` on the unit lattice.
#[inline]
fn value_noise(x: f32, y: f32, z: f32, seed: u32) -> f32 {
    let (ix, iy, iz) = (floor_i(x), floor_i(y), floor_i(z));
    let (tx, ty, tz) = (x - ix as f32, y - iy as f32, z - iz as f32);
    let (sx, sy, sz) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty), tz * tz * (3.0 - 2.0 * tz));
    let c = |dx: i32, dy: i32, dz: i32| unit(hash3(ix + dx, iy + dy, iz + dz, seed));
    let x00 = lerp(c(0, 0, 0), c(1, 0, 0), sx);
    let x10 = lerp(c(0, 1, 0), c(1, 1, 0), sx);
    let x01 = lerp(c(0, 0, 1), c(1, 0, 1), sx);
    let x11 = lerp(c(0, 1, 1), c(1, 1, 1), sx);
    lerp(lerp(x00, x10, sy), lerp(x01, x11, sy), sz)
}

/// Fractal sum of `octaves` value noises, normalised to `[0, 1)`.
fn fbm(x: f32, y: f32, z: f32, octaves: u32, seed: u32) -> f32 {
    let (mut sum, mut amp, mut norm, mut f) = (0.0, 1.0, 0.0, 1.0);
    for o in 0..octaves {
        // Offset each octave so lattice points do not line up.
        sum += amp * value_noise(x * f + 17.3 * o as f32, y * f - 9.1 * o as f32, z * f + 5.7 * o as f32, seed + o);
        norm += amp;
        amp *= 0.5;
        f *= 2.03;
    }
    sum / norm
}

#[inline]
fn opaque(c: [f32; 3], k: f32) -> Voxel {
    // Round half up by truncation (values are >= 0), no libm call.
    let b = |v: f32| ((v * k).clamp(0.0, 255.0) + 0.5) as u8;
    [b(c[0]), b(c[1]), b(c[2]), 255]
}

#[inline]
fn dist2(a: [f32; 3], b: [f32; 3]) -> f32 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

#[inline]
fn inside(v: f32, r: [f32; 2]) -> bool {
    v >= r[0] && v <= r[1]
}

// ---------------------------------------------------------------------------

/// Per-size parameters.
struct Scene {
    n: usize,
    /// Voxel size in normalised units.
    voxel: f32,
    /// Wall thickness.
    wall: f32,
    /// Vertical thickness of the roof slab.
    roof_v: f32,
    trunk_r: f32,
    /// Depth of the grass layer (at least one voxel).
    grass: f32,
    /// Bounding box of the foliage (with noise reach): min, max.
    foliage_min: [f32; 3],
    foliage_max: [f32; 3],
    /// `x` and `z` range of the whole tree (foliage and trunk).
    tree_x: [f32; 2],
    tree_z: [f32; 2],
}

/// What a row (fixed y, z) may hit.
struct Row {
    house: bool,
    tree: bool,
    smoke: Option<SmokeRow>,
}

struct SmokeRow {
    s: f32,
    cx: f32,
    cz: f32,
    r: f32,
}

impl Scene {
    fn new(n: u32) -> Self {
        let voxel = 2.0 / n as f32;
        let wall = WALL.max(2.0 * voxel);
        let roof_v = ROOF_T.max(2.0 * voxel) * (1.0 + ROOF_K * ROOF_K).sqrt();
        let mut foliage_min = [f32::MAX; 3];
        let mut foliage_max = [f32::MIN; 3];
        for (c, r) in BLOBS {
            for a in 0..3 {
                foliage_min[a] = foliage_min[a].min(c[a] - r * FOLIAGE_REACH);
                foliage_max[a] = foliage_max[a].max(c[a] + r * FOLIAGE_REACH);
            }
        }
        let trunk_r = TRUNK_R.max(voxel);
        let tree_x = [foliage_min[0].min(TRUNK_XZ[0] - trunk_r), foliage_max[0].max(TRUNK_XZ[0] + trunk_r)];
        let tree_z = [foliage_min[2].min(TRUNK_XZ[1] - trunk_r), foliage_max[2].max(TRUNK_XZ[1] + trunk_r)];
        Self { n: n as usize, voxel, wall, roof_v, trunk_r, grass: GRASS_DEPTH.max(voxel), foliage_min, foliage_max, tree_x, tree_z }
    }

    #[inline]
    fn coord(&self, i: usize) -> f32 {
        (i as f32 + 0.5) * self.voxel - 1.0
    }

    fn fill_slice(&self, z: usize, slice: &mut [Voxel]) {
        let n = self.n;
        let pz = self.coord(z);
        // Ground colour noise: a 2D field per column (shared by all ground rows of
        // the slice) plus a 1D field per row, so the ground needs no noise per voxel.
        let mut columns: Vec<f32> = Vec::new();
        for y in 0..n {
            let py = self.coord(y);
            let row = &mut slice[y * n..(y + 1) * n];
            if py < GROUND_Y {
                if columns.is_empty() {
                    columns = (0..n).map(|x| value_noise(self.coord(x) * 14.0, 0.37, pz * 14.0, 1)).collect();
                }
                let band = value_noise(0.61, py * 14.0, 0.23, 12);
                for (x, v) in row.iter_mut().enumerate() {
                    *v = self.ground(self.coord(x), py, pz, 0.7 * columns[x] + 0.3 * band);
                }
                continue;
            }
            let ctx = self.row(py, pz);
            if !ctx.house && !ctx.tree && ctx.smoke.is_none() {
                continue;
            }
            for (x, v) in row.iter_mut().enumerate() {
                *v = self.voxel_at(self.coord(x), py, pz, &ctx);
            }
        }
    }

    fn row(&self, py: f32, pz: f32) -> Row {
        let zo = OVERHANG + self.wall;
        let house = py <= CH_TOP + 0.01 && pz >= HZ0 - zo && pz <= HZ1 + zo;
        let tree = inside(pz, self.tree_z) && py <= self.foliage_max[1].max(TRUNK_TOP);
        let smoke = if (SMOKE_Y0..=SMOKE_Y1).contains(&py) {
            let s = (py - SMOKE_Y0) / (SMOKE_Y1 - SMOKE_Y0);
            let r = 0.05 + 0.3 * s;
            let cz = -0.16 + 0.12 * s;
            let cx = 0.05 - 0.5 * s * s.sqrt();
            ((pz - cz).abs() <= r * SMOKE_REACH).then_some(SmokeRow { s, cx, cz, r })
        } else {
            None
        };
        Row { house, tree, smoke }
    }

    #[inline]
    fn voxel_at(&self, px: f32, py: f32, pz: f32, row: &Row) -> Voxel {
        if row.house
            && px >= HX0 - OVERHANG - self.wall
            && px <= HX1 + OVERHANG + self.wall
            && let Some(v) = self.house(px, py, pz)
        {
            return v;
        }
        if row.tree
            && inside(px, self.tree_x)
            && let Some(v) = self.tree(px, py, pz)
        {
            return v;
        }
        if let Some(sr) = &row.smoke
            && (px - sr.cx).abs() <= sr.r * SMOKE_REACH
        {
            return self.smoke(px, py, pz, sr);
        }
        [0; 4]
    }

    /// A ground voxel; `nz` in `[0, 1)` is its colour noise.
    fn ground(&self, px: f32, py: f32, pz: f32, nz: f32) -> Voxel {
        if py >= GROUND_Y - self.grass {
            if inside(px, [-0.28, -0.12]) && pz >= HZ1 {
                // Stepping stones with grass in between.
                let st = value_noise(px * 16.0, 0.0, pz * 9.0, 2);
                return if st > 0.4 { opaque(PATH, 0.85 + 0.25 * nz) } else { opaque(GRASS, 0.8 + 0.3 * nz) };
            }
            return opaque(GRASS, 0.75 + 0.4 * nz);
        }
        opaque(SOIL, 0.8 + 0.35 * nz)
    }

    /// Roof surface height above `x`.
    #[inline]
    fn roof_y(px: f32) -> f32 {
        RIDGE_Y - ROOF_K * (px - RIDGE_X).abs()
    }

    fn house(&self, px: f32, py: f32, pz: f32) -> Option<Voxel> {
        let t = self.wall;
        let ry = Self::roof_y(px);

        // Chimney (on the +x slope), with a cap and a sooty opening.
        if inside(px, [CH_X0 - CH_CAP_OUT, CH_X1 + CH_CAP_OUT]) && inside(pz, [CH_Z0 - CH_CAP_OUT, CH_Z1 + CH_CAP_OUT]) && py <= CH_TOP {
            let in_body = inside(px, [CH_X0, CH_X1]) && inside(pz, [CH_Z0, CH_Z1]);
            if py >= CH_TOP - CH_CAP {
                let hole = inside(px, [CH_X0 + 0.025, CH_X1 - 0.025]) && inside(pz, [CH_Z0 + 0.025, CH_Z1 - 0.025]);
                return Some(if hole { opaque(SOOT, 1.0) } else { opaque(CAP, 1.0) });
            }
            if in_body && py >= ry - self.roof_v {
                let nz = value_noise(px * 30.0, py * 30.0, pz * 30.0, 3);
                // Brick courses: darker mortar lines every 0.05.
                let course = frac((py - GROUND_Y) / 0.05);
                let k = if course < 0.2 { 0.7 } else { 0.9 + 0.2 * nz };
                return Some(opaque(BRICK, k));
            }
        }

        // Door knob, sticking out of the front wall.
        if dist2([px, py, pz], KNOB) <= KNOB_R * KNOB_R {
            return Some(opaque(BRASS, 1.0));
        }

        // Roof slab with overhang.
        let dx = (px - RIDGE_X).abs();
        if dx <= (RIDGE_X - HX0) + OVERHANG && inside(pz, [HZ0 - OVERHANG, HZ1 + OVERHANG]) && py <= ry && py >= ry - self.roof_v {
            let nz = value_noise(px * 25.0, py * 25.0, pz * 25.0, 4);
            // Rows of tiles along the slope and a darker seam between them.
            let row = frac(dx / 0.1);
            let k = if row < 0.22 { 0.72 } else { 0.9 + 0.2 * nz };
            return Some(opaque(ROOF, k));
        }

        // Walls: a pentagonal prism under the roof, filled with the room.
        if !(inside(px, [HX0, HX1]) && inside(pz, [HZ0, HZ1]) && py >= GROUND_Y && py <= ry) {
            return None;
        }
        let interior = px > HX0 + t && px < HX1 - t && pz > HZ0 + t && pz < HZ1 - t && py < ry - self.roof_v;
        if interior {
            return Some(opaque(ROOM, 1.0));
        }
        Some(self.wall_voxel(px, py, pz))
    }

    fn wall_voxel(&self, px: f32, py: f32, pz: f32) -> Voxel {
        let t = self.wall;
        let front = pz >= HZ1 - t;
        let back = pz <= HZ0 + t;
        let right = px >= HX1 - t;
        let left = px <= HX0 + t;

        if front {
            if inside(px, [DOOR_X0, DOOR_X1]) && py <= DOOR_Y1 {
                // Planks with dark seams, and a frame.
                let edge = px - DOOR_X0 < 0.02 || DOOR_X1 - px < 0.02 || DOOR_Y1 - py < 0.02;
                let seam = frac((px - DOOR_X0) / 0.045) < 0.18;
                let nz = value_noise(px * 40.0, py * 6.0, pz * 40.0, 5);
                let k = if edge {
                    0.7
                } else if seam {
                    0.75
                } else {
                    0.9 + 0.25 * nz
                };
                return opaque(WOOD, k);
            }
            for w in FRONT_WINDOWS {
                if let Some(v) = window(px, py, w) {
                    return v;
                }
                // Shutters either side.
                if inside(py, [WIN_Y0, WIN_Y1]) && (inside(px, [w[0] - SHUTTER_W, w[0]]) || inside(px, [w[1], w[1] + SHUTTER_W])) {
                    let slat = frac((py - WIN_Y0) / 0.04) < 0.25;
                    return opaque(SHUTTER, if slat { 0.75 } else { 1.0 });
                }
            }
            let (ax, ay) = (px - ATTIC[0], py - ATTIC[1]);
            let dr = (ax * ax + ay * ay).sqrt();
            if dr <= ATTIC_R {
                let cross = (px - ATTIC[0]).abs() < FRAME_W * 0.5 || (py - ATTIC[1]).abs() < FRAME_W * 0.5;
                return if dr >= ATTIC_R - FRAME_W || cross { opaque(FRAME, 1.0) } else { GLASS };
            }
        }
        if back && let Some(v) = window(px, py, BACK_WINDOW) {
            return v;
        }
        if (right || left)
            && let Some(v) = window(pz, py, SIDE_WINDOW)
        {
            return v;
        }
        let nz = value_noise(px * 20.0, py * 20.0, pz * 20.0, 6);
        if py < GROUND_Y + BASE_H {
            return opaque(STONE, 0.85 + 0.3 * nz);
        }
        opaque(PLASTER, 0.93 + 0.1 * nz)
    }

    fn tree(&self, px: f32, py: f32, pz: f32) -> Option<Voxel> {
        let p = [px, py, pz];
        // Trunk.
        let tdx = px - TRUNK_XZ[0];
        let tdz = pz - TRUNK_XZ[1];
        if py <= TRUNK_TOP && tdx * tdx + tdz * tdz <= self.trunk_r * self.trunk_r {
            let nz = value_noise(px * 60.0, py * 8.0, pz * 60.0, 7);
            return Some(opaque(BARK, 0.75 + 0.4 * nz));
        }
        if !(0..3).all(|a| p[a] >= self.foliage_min[a] && p[a] <= self.foliage_max[a]) {
            return None;
        }
        for a in APPLES {
            if dist2(p, a) <= APPLE_R * APPLE_R {
                return Some(opaque(APPLE, 1.0));
            }
        }
        // Foliage: union of blobs with a noisy surface.
        let mut f = f32::MIN;
        for (c, r) in BLOBS {
            f = f.max(1.0 - dist2(p, c).sqrt() / r);
        }
        if f < -(FOLIAGE_REACH - 1.0) {
            return None;
        }
        let nz = fbm(px * 7.0, py * 7.0, pz * 7.0, 3, 8);
        let d = f + 0.4 * (nz - 0.5);
        if d <= 0.0 {
            return None;
        }
        // Denser where the foliage bulges out, thinner in the gaps.
        let a = (120.0 + 80.0 * smoothstep(0.3, 0.7, nz) + 0.5) as u8;
        // Lighter towards the top, darker clumps from the noise.
        let k = (0.75 + 0.35 * nz + 0.3 * (py - 0.05)).clamp(0.5, 1.4);
        let c = opaque(LEAF, k);
        Some([c[0], c[1], c[2], a])
    }

    fn smoke(&self, px: f32, py: f32, pz: f32, sr: &SmokeRow) -> Voxel {
        let dx = px - sr.cx;
        let dz = pz - sr.cz;
        let base = 1.0 - (dx * dx + dz * dz).sqrt() / sr.r;
        // Max outward reach of the noise term below is 0.45 of the radius.
        if base < 1.0 - SMOKE_REACH {
            return [0; 4];
        }
        // Billowing: the noise field rises with the plume.
        let nz = fbm(px * 5.0, py * 5.0 - 1.3, pz * 5.0, 4, 10);
        let d = smoothstep(0.0, 0.5, base + 0.9 * (nz - 0.5));
        let fade_in = 0.55 + 0.45 * smoothstep(0.0, 0.12, sr.s);
        let fade_out = 1.0 - smoothstep(0.6, 1.0, sr.s);
        let thin = 1.0 - 0.35 * sr.s;
        let a = (SMOKE_MAX_ALPHA * d * fade_in * fade_out * thin + 0.5) as u8;
        if a == 0 {
            return [0; 4];
        }
        let c = opaque(SMOKE, 0.7 + 0.4 * nz);
        [c[0], c[1], c[2], a]
    }
}

/// A framed window with a cross; `u` runs along the wall.
fn window(u: f32, py: f32, w: [f32; 2]) -> Option<Voxel> {
    if !(inside(u, w) && inside(py, [WIN_Y0, WIN_Y1])) {
        return None;
    }
    let border = u - w[0] < FRAME_W || w[1] - u < FRAME_W || py - WIN_Y0 < FRAME_W || WIN_Y1 - py < FRAME_W;
    let cross = (u - 0.5 * (w[0] + w[1])).abs() < FRAME_W * 0.5 || (py - 0.5 * (WIN_Y0 + WIN_Y1)).abs() < FRAME_W * 0.5;
    Some(if border || cross { opaque(FRAME, 1.0) } else { GLASS })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counts(v: &Volume) -> (usize, usize, usize) {
        let (mut empty, mut partial, mut full) = (0, 0, 0);
        for p in v.rgba().unwrap() {
            match p[3] {
                0 => empty += 1,
                255 => full += 1,
                _ => partial += 1,
            }
        }
        (empty, partial, full)
    }

    #[test]
    fn parse_builtin_cases() {
        assert_eq!(parse_builtin("builtin:house64"), Some(64));
        assert_eq!(parse_builtin("builtin:house1"), Some(1));
        assert_eq!(parse_builtin("builtin:house256"), Some(256));
        assert_eq!(parse_builtin("builtin:house1024"), Some(1024));
        for bad in [
            "builtin:house",
            "builtin:housex",
            "builtin:house0",
            "builtin:house064",
            "builtin:house+64",
            "builtin:house-1",
            "builtin:house64x",
            "builtin:house 64",
            "builtin:house1025",
            "builtin:house99999999999",
            "house64",
            "builtin:bunny64",
            "",
        ] {
            assert_eq!(parse_builtin(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn dims_source_and_determinism() {
        let a = house(24);
        let b = house(24);
        assert_eq!(a.dims, [24, 24, 24]);
        assert_eq!(a.source, "builtin:house24");
        assert_eq!(a.voxel_count(), 24 * 24 * 24);
        assert!(a == b);
    }

    #[test]
    fn tiny_sizes_do_not_panic() {
        for n in 1..=5 {
            let v = house(n);
            assert_eq!(v.dims, [n, n, n]);
            assert_eq!(v.voxel_count(), (n * n * n) as usize);
        }
    }

    #[test]
    fn has_empty_partial_and_opaque_voxels() {
        let v = house(32);
        let (empty, partial, full) = counts(&v);
        assert!(empty > 0 && partial > 0 && full > 0, "{empty} {partial} {full}");
        // Empty voxels are all zero.
        assert!(v.rgba().unwrap().iter().all(|p| p[3] != 0 || *p == [0; 4]));
        // Above the tree and the chimney there is only smoke: low alpha, 1..=60.
        let n = 32;
        let mut smoke = 0;
        for z in 0..n {
            for y in 0..n {
                let py = (y as f32 + 0.5) / n as f32 * 2.0 - 1.0;
                if py <= 0.5 {
                    continue;
                }
                for x in 0..n {
                    let a = v.get(x, y, z)[3];
                    assert!(a <= SMOKE_MAX_ALPHA as u8, "alpha {a} at {x} {y} {z}");
                    smoke += (a > 0) as usize;
                }
            }
        }
        assert!(smoke > 20, "smoke voxels: {smoke}");
    }

    #[test]
    fn front_has_door_and_glass() {
        let n = 64;
        let v = house(n);
        let idx = |p: f32| (((p + 1.0) * 0.5 * n as f32) as u32).min(n - 1);
        // Door centre, in the front wall.
        let d = v.get(idx(-0.2), idx(-0.6), idx(HZ1 - 0.02));
        assert_eq!(d[3], 255);
        assert!(d[0] < 130 && d[2] < 60, "door {d:?}");
        // Glass in the left front window's lower-left pane.
        let g = v.get(idx(-0.48), idx(-0.53), idx(HZ1 - 0.02));
        assert_eq!(g, GLASS);
        // The inside of the house is a dim, opaque room.
        assert_eq!(v.get(idx(-0.2), idx(-0.4), idx(0.0)), opaque(ROOM, 1.0));
        // Foliage is partially transparent.
        let f = v.get(idx(0.62), idx(0.15), idx(0.05));
        assert!(f[3] >= 120 && f[3] <= 200, "foliage {f:?}");
    }

    #[test]
    fn same_scene_across_sizes() {
        let fractions = |n: u32| {
            let v = house(n);
            let (e, p, f) = counts(&v);
            let t = (e + p + f) as f64;
            (p as f64 / t, f as f64 / t)
        };
        let (p32, f32_) = fractions(32);
        let (p64, f64_) = fractions(64);
        let (p128, f128) = fractions(128);
        assert!((f32_ / f64_ - 1.0).abs() < 0.15, "opaque {f32_} vs {f64_}");
        assert!((f64_ / f128 - 1.0).abs() < 0.05, "opaque {f64_} vs {f128}");
        assert!((p32 / p64 - 1.0).abs() < 0.2, "partial {p32} vs {p64}");
        assert!((p64 / p128 - 1.0).abs() < 0.1, "partial {p64} vs {p128}");
    }
}
