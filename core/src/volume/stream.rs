//! Volumes read a run of z planes at a time, never whole (issue 28): what the
//! renderer needs of a scalar volume that does not fit `ram_budget_mb`
//! (SPEC §9), built in two streaming passes over its level 0, with no full
//! copy in RAM.
//!
//! - Pass 1: the data range and whether it fits 16 bits (the texture's
//!   encoding needs both before anything is encoded).
//! - Pass 2, per run of planes (a multiple of 4, with one plane of its
//!   neighbours on either side): levels 1 and 2 of SPEC's mip chain (2x2x2
//!   means, as [`super::mips`]; level 1 is dropped once level 2 has its
//!   planes), and the skipping data's cell ranges of levels 0 and 1, each
//!   cell's range merged over the runs its texels span.
//!
//! Levels 2 and on stay in RAM (1/64 of level 0 and less) with their cell
//! ranges; level 0 is read again, a slab at a time, while frames are drawn
//! (`src/render/slab_texture.rs`). The result equals what
//! [`super::prepared::PreparedVolume`] builds from the whole volume.

use std::path::Path;

use glam::Vec3;
use rayon::prelude::*;

use super::ValuesRef;
use super::f_ranges::RangeGrid;
use super::formats::omezarr::OmeZarr;
use super::formats::{FormatError, LoadLimits, ScalarType, check_dims, read_nan_as_zero, refuse_infinite, sanitize_spacing};
use super::light_reach::ReachOccupancy;
use super::macrocells::{CELL_SIZES, MacrocellGrid};
use super::mips::{LevelRef, MipLevel, Texels, downsample_scalar, level_count};
use super::prepared::{SkipData, SkipKind};
use super::scalar_skip::{CellRanges, ScalarRanges};

pub mod mapped;

/// The first level kept whole: levels 0 and 1 are streamed.
pub const COARSE_BASE: u32 = 2;

/// Planes of level 0 a pass-2 run is a multiple of (two levels of halving).
const RUN_ALIGN: u32 = 4;

/// Level 0 of a scalar volume, read a run of z planes at a time.
pub trait PlaneSource: Send + Sync {
    /// Voxels per axis.
    fn dims(&self) -> [u32; 3];
    /// World size of a voxel per axis.
    fn spacing(&self) -> Vec3;
    /// Where it comes from (messages).
    fn name(&self) -> &str;
    fn stored_type(&self) -> ScalarType;
    /// The data values of planes `[z0, z1)`, x fastest.
    fn read_planes(&self, z0: u32, z1: u32) -> Result<Vec<f32>, FormatError>;
}

/// What a streamed store may hold: its runs are read within these limits,
/// the whole may be far larger than an in-core load's.
pub const STREAM_LIMITS: LoadLimits = LoadLimits { max_voxels: 1 << 40, max_dim: 1 << 20 };

/// One frame and channel of an OME-Zarr store's level 0.
pub struct ZarrPlanes {
    store: OmeZarr,
    frame: u32,
    channel: u32,
    dims: [u32; 3],
    spacing: Vec3,
    /// One-line facts for the user (a spacing that was not usable).
    pub notes: Vec<String>,
}

impl ZarrPlanes {
    /// Level 0 of `store` (opened within [`STREAM_LIMITS`]); `time` past the
    /// last frame takes the last.
    pub fn new(store: OmeZarr, channel: Option<u32>, time: u32) -> Result<Self, FormatError> {
        let channel = store.channel_index(channel)?;
        let level = &store.levels()[0];
        let dims = check_dims(std::path::Path::new(store.location()), level.dims, &STREAM_LIMITS)?;
        let mut notes = Vec::new();
        let spacing = sanitize_spacing(level.spacing, store.location(), &mut notes);
        let frame = time.min(store.frames().saturating_sub(1));
        Ok(Self { store, frame, channel, dims, spacing: Vec3::from(spacing), notes })
    }
}

impl PlaneSource for ZarrPlanes {
    fn dims(&self) -> [u32; 3] {
        self.dims
    }
    fn spacing(&self) -> Vec3 {
        self.spacing
    }
    fn name(&self) -> &str {
        self.store.location()
    }
    fn stored_type(&self) -> ScalarType {
        self.store.stored_type()
    }
    fn read_planes(&self, z0: u32, z1: u32) -> Result<Vec<f32>, FormatError> {
        let [nx, ny, _] = self.dims;
        let mut values = self.store.read_box(0, self.frame, self.channel, [0, 0, z0 as u64], [nx as u64, ny as u64, z1 as u64])?;
        // The in-core load's rules (formats::decode_values, omezarr::load).
        refuse_infinite(Path::new(self.store.location()), &values, [nx, ny, z1 - z0])
            .map_err(|e| e.in_whole_volume(self.dims, self.frame, z0))?;
        read_nan_as_zero(&mut values);
        Ok(values)
    }
}

/// What the renderer needs of a streamed scalar volume.
pub struct StreamedVolume {
    pub dims: [u32; 3],
    pub spacing: Vec3,
    pub source: String,
    /// The data values' range.
    pub range: [f32; 2],
    /// Whether every value is whole and the range spans at most 65535.
    pub fits_16_bits: bool,
    /// Levels [`COARSE_BASE`] and on, coarsest last.
    pub coarse: Vec<MipLevel>,
    /// All levels, 0 included.
    pub level_count: u32,
    pub skip: SkipData,
    /// Planes read per run of the passes (what RAM the build held).
    pub run_planes: u32,
}

impl StreamedVolume {
    /// Half extents of the world box (SPEC §1), as [`super::Volume::box_half_extent`].
    pub fn box_half_extent(&self) -> Vec3 {
        super::box_half_extent(self.dims, self.spacing)
    }

    /// The streaming build of `source` holding at most about `ram_bytes` of
    /// planes at a time (at least 4 planes).
    pub fn build(source: &dyn PlaneSource, ram_bytes: u64) -> Result<Self, FormatError> {
        let start = std::time::Instant::now();
        let dims = source.dims();
        let [nx, ny, nz] = dims;
        let levels = level_count(dims);
        assert!(levels > COARSE_BASE, "streaming is for volumes with at least {} levels", COARSE_BASE + 1);
        let plane_bytes = nx as u64 * ny as u64 * 4;
        // The run, its f32 copy in the reader and the halo: three runs' worth.
        let run_planes = ((ram_bytes / (3 * plane_bytes)) as u32 / RUN_ALIGN * RUN_ALIGN).clamp(RUN_ALIGN, nz.next_multiple_of(RUN_ALIGN));
        let runs: Vec<(u32, u32)> = (0..nz.div_ceil(run_planes)).map(|k| (k * run_planes, ((k + 1) * run_planes).min(nz))).collect();

        // Pass 1: the range.
        let (mut lo, mut hi, mut whole) = (f32::INFINITY, f32::NEG_INFINITY, true);
        super::progress::begin("streaming: the data range", nz as u64);
        for &(z0, z1) in &runs {
            let values = source.read_planes(z0, z1)?;
            super::progress::advance((z1 - z0) as u64);
            let (l, h, w) = values
                .par_iter()
                .fold(|| (f32::INFINITY, f32::NEG_INFINITY, true), |(l, h, w), &v| (l.min(v), h.max(v), w && v.fract() == 0.0))
                .reduce(|| (f32::INFINITY, f32::NEG_INFINITY, true), |a, b| (a.0.min(b.0), a.1.max(b.1), a.2 && b.2));
            (lo, hi, whole) = (lo.min(l), hi.max(h), whole && w);
        }
        let fits_16_bits = super::fits_16_bits([lo, hi], whole);

        // Pass 2: levels 1 and 2, and the cell ranges of levels 0 and 1.
        let dims1 = dims.map(|n| (n / 2).max(1));
        let dims2 = dims1.map(|n| (n / 2).max(1));
        let half_extent = super::box_half_extent(dims, source.spacing());
        let (reach_dims, reach_cell_world) = ReachOccupancy::geometry(dims, 2.0 * half_extent);
        let macro_dims = dims.map(|n| n.div_ceil(CELL_SIZES[0]));
        let mut macro_ranges = MergedRanges::new(macro_dims);
        let mut reach0 = MergedRanges::new(reach_dims);
        let mut reach1 = MergedRanges::new(reach_dims);
        let mut level2 = Vec::with_capacity(dims2.iter().map(|&d| d as usize).product());
        super::progress::begin("streaming: levels and skip data", nz as u64);
        for &(z0, z1) in &runs {
            super::progress::advance((z1 - z0) as u64);
            // One plane of each neighbour for the dilated macrocell spans.
            let (h0, h1) = (z0.saturating_sub(1), (z1 + 1).min(nz));
            let values = source.read_planes(h0, h1)?;
            let with_halo = Planes { dims: [nx, ny, h1 - h0], z0: h0, values: ValuesRef::F32(&values) };
            macro_ranges.merge(&with_halo, MacrocellGrid::dilated_span(CELL_SIZES[0], dims));
            let run = with_halo.sub(z0, z1);
            reach0.merge(&run, ReachOccupancy::texel_span(reach_dims, dims));
            let one = downsample_scalar(run.level());
            let one = Planes { dims: one.dims, z0: z0 / 2, values: one.as_ref().values() };
            reach1.merge(&one, ReachOccupancy::texel_span(reach_dims, dims1));
            level2.extend(downsample_scalar(one.level()).as_ref().values().iter());
        }
        // A run whose last level-1 plane had no partner leaves level 2 one
        // plane short only where the chain itself would (n / 2 planes).
        level2.truncate(dims2.iter().map(|&d| d as usize).product());
        let mut coarse = vec![MipLevel { dims: dims2, texels: super::mips::LevelTexels::Scalar(level2) }];
        while (coarse.len() as u32) + COARSE_BASE < levels {
            let next = downsample_scalar(coarse.last().expect("level 2").as_ref());
            coarse.push(next);
        }
        let first = RangeGrid { cell: CELL_SIZES[0], dims: macro_dims, ranges: macro_ranges.ranges.into() };
        let mut reach = vec![reach0.into_cells(), reach1.into_cells()];
        for level in &coarse {
            let r = level.as_ref();
            let span = ReachOccupancy::texel_span(reach_dims, r.dims);
            let ranges = super::f_ranges::value_cell_ranges(r.dims, reach_dims, span, r.values());
            reach.push(CellRanges { dims: reach_dims, ranges: ranges.into() });
        }
        let macrocells = CellRanges { dims: first.dims, ranges: first.ranges.clone() };
        let ranges = ScalarRanges { level0_dims: dims, macrocells, reach, reach_cell_world };
        let skip =
            SkipData { kind: SkipKind::Scalar(ranges), f_ranges: RangeGrid::chain(first), build_ms: start.elapsed().as_secs_f64() * 1e3 };
        Ok(Self {
            dims,
            spacing: source.spacing(),
            source: source.name().to_owned(),
            range: [lo, hi],
            fits_16_bits,
            coarse,
            level_count: levels,
            skip,
            run_planes,
        })
    }
}

/// A run of z planes `[z0, z0 + dims[2])` of a level.
struct Planes<'a> {
    dims: [u32; 3],
    z0: u32,
    values: ValuesRef<'a>,
}

impl<'a> Planes<'a> {
    /// Planes `[z0, z1)` of this run.
    fn sub(&self, z0: u32, z1: u32) -> Planes<'a> {
        let plane = self.dims[0] as usize * self.dims[1] as usize;
        let from = (z0 - self.z0) as usize * plane;
        Planes { dims: [self.dims[0], self.dims[1], z1 - z0], z0, values: self.values.slice(from..from + (z1 - z0) as usize * plane) }
    }

    fn level(&self) -> LevelRef<'a> {
        LevelRef { dims: self.dims, texels: Texels::Scalar(self.values) }
    }
}

/// Per cell of a grid, `[min, max]` over the texels of its span seen so far.
struct MergedRanges {
    dims: [u32; 3],
    ranges: Vec<[f32; 2]>,
}

impl MergedRanges {
    fn new(dims: [u32; 3]) -> Self {
        Self { dims, ranges: vec![[f32::INFINITY, f32::NEG_INFINITY]; dims.iter().map(|&d| d as usize).product()] }
    }

    /// Merges the texels of `run` into every cell whose span (inclusive,
    /// `span(axis, cell)` in the level's texels) meets it.
    fn merge(&mut self, run: &Planes<'_>, span: impl Fn(usize, u32) -> (u32, u32) + Sync) {
        let [gx, gy, _] = self.dims;
        let [nx, ny, nz] = run.dims;
        let (r0, r1) = (run.z0, run.z0 + nz - 1);
        self.ranges.par_chunks_mut(gx as usize * gy as usize).enumerate().for_each(|(cz, row)| {
            let (s0, s1) = span(2, cz as u32);
            let (z0, z1) = (s0.max(r0), s1.min(r1));
            if z0 > z1 {
                return;
            }
            for cy in 0..gy {
                let (y0, y1) = span(1, cy);
                for cx in 0..gx {
                    let (x0, x1) = span(0, cx);
                    let cell = &mut row[(cx + gx * cy) as usize];
                    for z in z0..=z1 {
                        for y in y0..=y1 {
                            let at = (x0 + nx * (y + ny * (z - r0))) as usize;
                            for v in run.values.slice(at..at + (x1 - x0) as usize + 1).iter() {
                                cell[0] = cell[0].min(v);
                                cell[1] = cell[1].max(v);
                            }
                        }
                    }
                }
            }
        });
    }

    fn into_cells(self) -> CellRanges {
        CellRanges { dims: self.dims, ranges: self.ranges.into() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::Volume;
    use crate::volume::mips::MipChain;
    use crate::volume::prepared::PreparedVolume;

    /// A volume in RAM as a plane source.
    struct InRam(Volume);

    impl PlaneSource for InRam {
        fn dims(&self) -> [u32; 3] {
            self.0.dims
        }
        fn spacing(&self) -> Vec3 {
            self.0.spacing
        }
        fn name(&self) -> &str {
            &self.0.source
        }
        fn stored_type(&self) -> ScalarType {
            ScalarType::F32
        }
        fn read_planes(&self, z0: u32, z1: u32) -> Result<Vec<f32>, FormatError> {
            let plane = (self.0.dims[0] * self.0.dims[1]) as usize;
            Ok(crate::volume::mips::level0(&self.0).values().slice(z0 as usize * plane..z1 as usize * plane).to_vec())
        }
    }

    fn scalar_ranges(skip: &SkipData) -> &ScalarRanges {
        match &skip.kind {
            SkipKind::Scalar(r) => r,
            SkipKind::Rgba(_) => panic!("scalar"),
        }
    }

    #[test]
    fn the_streamed_build_equals_the_whole_one_for_any_run() {
        for dims in [[23, 17, 37], [16, 16, 16], [9, 30, 13]] {
            let n = dims.iter().product::<u32>();
            let values = (0..n).map(|i| ((i.wrapping_mul(2654435761) >> 20) % 900) as f32 - 100.0).collect();
            let volume = Volume::scalar(dims, values, "pattern");
            let whole = PreparedVolume::new(volume.clone());
            let mips = MipChain::build(&volume);
            for run_bytes in [1, 3 * 4 * (dims[0] * dims[1]) as u64 * 8, u64::MAX / 4] {
                let streamed = StreamedVolume::build(&InRam(volume.clone()), run_bytes).unwrap();
                assert_eq!(streamed.range, volume.data_range().unwrap(), "{dims:?}");
                assert_eq!(streamed.level_count, mips.level_count());
                for (k, level) in streamed.coarse.iter().enumerate() {
                    let want = mips.level(&volume, COARSE_BASE + k as u32);
                    assert_eq!(level.dims, want.dims);
                    assert_eq!(level.as_ref().values(), want.values(), "{dims:?} level {} run {run_bytes}", COARSE_BASE + k as u32);
                }
                assert_eq!(streamed.skip.f_ranges, whole.skip.f_ranges, "{dims:?} run {run_bytes}");
                assert_eq!(scalar_ranges(&streamed.skip), scalar_ranges(&whole.skip), "{dims:?} run {run_bytes}");
            }
        }
    }
}
