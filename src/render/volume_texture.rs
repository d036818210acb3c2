//! The volume as a 3D texture with the CPU-built mip chain of SPEC §1 / §6,
//! and its sampler (linear within a level, nearest between levels): RGBA
//! volumes as `Rgba8Unorm`; scalar volumes as one normalised channel (see
//! [`ScalarFormat`], in `texels.rs`), which the shader maps back to data values.

use std::borrow::Cow;
use std::sync::Arc;

use super::RenderError;
use super::slab_texture::{Level0Texels, SlabStore};
use super::slabs::SlabLayout;
use super::texels::{PieceWriter, planes_per_piece};
pub use super::texels::{SCALAR_FORMAT_VAR, ScalarEncoding, ScalarFormat, texture_3d};
use crate::cut::labels::{CellLabels, LabelVolume};
use crate::volume::Volume;
use crate::volume::f_ranges::RangeGrid;
use crate::volume::light_reach::ReachOccupancy;
use crate::volume::macrocells::{CELL_SIZES, MacrocellGrid};
use crate::volume::mips::{LevelRef, MipChain, Texels};
use crate::volume::prepared::{SkipData, SkipKind};
use crate::volume::scalar_skip::ScalarRanges;
use crate::volume::stream::{PlaneSource, StreamedVolume};

/// What the faithful and fast modes skip with: fixed grids for an RGBA
/// volume; for a scalar volume, the value ranges each view turns into grids
/// for its own transfer function ([`crate::render::raymarch::RaymarchBindings`]).
pub enum VolumeSkip {
    Rgba {
        /// Macrocell grids of level 0, one per size in [`CELL_SIZES`].
        macrocell_grids: Vec<MacrocellTexture>,
        /// Occupancy of every level for the shadow rays' reach
        /// ([`crate::volume::light_reach`]), level 0 first.
        shadow_grids: Vec<ReachOccupancy>,
    },
    Scalar {
        ranges: ScalarRanges,
        encoding: ScalarEncoding,
    },
}

/// One macrocell grid on the GPU (`R32Uint`, read with `textureLoad`): each
/// cell's distance to the nearest occupied cell
/// ([`MacrocellGrid::empty_distance`]), 0 where occupied, and an occupied
/// cell's sub-box ([`MacrocellGrid::gpu_cells`]).
pub struct MacrocellTexture {
    pub view: wgpu::TextureView,
    pub dims: [u32; 3],
    pub cell: u32,
}

pub struct VolumeTexture {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    /// Level 0 only, for primary samples.
    pub level0_view: wgpu::TextureView,
    pub sampler: wgpu::Sampler,
    pub dims: [u32; 3],
    pub level_count: u32,
    /// The volume's level that `texture`'s level 0 is: 0 in core, 1 for a
    /// volume in slabs, [`crate::volume::stream::COARSE_BASE`] for a streamed one.
    pub coarse_base: u32,
    /// Half extents of the world box (SPEC §1).
    pub half_extent: glam::Vec3,
    /// Where the volume came from, for messages.
    pub source: String,
    /// The skipping grids, or what each view builds them from.
    pub skip: VolumeSkip,
    /// The ranges of f per macrocell for the stages of SPEC §7, one per
    /// size in [`CELL_SIZES`] (`Rg32Float`: min, max in the stored units the
    /// shader's `f_order` compares, widened for rounding).
    pub f_range_grids: Vec<wgpu::TextureView>,
    /// `[min, max]` of every range in `f_range_grids` (stored units, widened).
    pub f_extent: [f32; 2],
    /// Level 0's ranges of f at the smallest cell size, on the CPU: the
    /// isosurface's occupancy for an iso value is derived from them.
    pub f_ranges: RangeGrid,
    /// CPU time spent building the skipping grids or ranges (once per volume).
    pub macrocell_build_ms: f64,
    /// The data-value range of a scalar volume.
    pub data_range: Option<[f32; 2]>,
    /// SPEC §8: the label of each voxel (`R32Uint`; a 1^3 zero without labels).
    pub labels_view: wgpu::TextureView,
    /// The largest label of the label volume, `None` without one.
    pub label_max: Option<u32>,
    /// The labels of each smallest macrocell (the label-aware skipping).
    pub label_cells: Option<CellLabels>,
    /// Scalar volumes with labels: per entry of `label_cells`, the data
    /// values a sample of that label in that cell can read
    /// ([`CellLabels::value_ranges`]), from the values uploaded.
    pub label_ranges: Option<Arc<Vec<[f32; 2]>>>,
    /// CPU time [`Self::label_ranges`] took.
    pub label_ranges_ms: Option<f64>,
    /// Out-of-core ([`super::slabs`]): level 0 and the labels a slab at a
    /// time; `texture` and `view` then hold levels 1 and on, and
    /// `level0_view` and `labels_view` the slab textures.
    pub slabs: Option<SlabStore>,
}

impl VolumeTexture {
    /// Uploads `volume`, all levels of `mips` and its skipping data (see
    /// [`crate::volume::prepared::PreparedVolume`]); refuses a volume larger
    /// than the device's `max_texture_dimension_3d`, or a scalar volume the
    /// device has no format for.
    pub fn upload(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        volume: &Volume,
        mips: &MipChain,
        skip: SkipData,
    ) -> Result<Self, RenderError> {
        Self::upload_within(device, queue, volume, mips, skip, 0)
    }

    /// [`Self::upload`] within SPEC §9's `gpu_budget_mb` (0: no budget): a
    /// volume past it keeps level 0 on the CPU and goes to the GPU a slab at
    /// a time ([`super::slabs`]).
    pub fn upload_within(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        volume: &Volume,
        mips: &MipChain,
        skip: SkipData,
        budget_mb: u32,
    ) -> Result<Self, RenderError> {
        let max = device.limits().max_texture_dimension_3d;
        if volume.dims.iter().any(|&d| d > max) {
            return Err(RenderError::VolumeTooLarge { volume: volume.source.clone(), dims: volume.dims, max });
        }
        let encoding = match volume.scalar_data() {
            Some(s) => Some(ScalarEncoding::new(ScalarFormat::for_device(device, &volume.source, s.fits_16_bits)?, s.range)),
            None => None,
        };
        let (format, bytes_per_texel) = match encoding {
            Some(e) => (e.format.texture_format(), e.format.bytes_per_texel()),
            None => (wgpu::TextureFormat::Rgba8Unorm, 4),
        };
        let level_count = mips.level_count();
        let levels: Vec<LevelRef<'_>> = (0..level_count).map(|k| mips.level(volume, k)).collect();
        let coarse_bytes = levels[1..].iter().map(|l| voxels_of(l.dims)).sum::<u64>() * bytes_per_texel as u64;
        let voxel_bytes = bytes_per_texel as u64 + if volume.labels.is_some() { 4 } else { 0 };
        let layout = SlabLayout::for_budget(&volume.source, volume.dims, voxel_bytes, coarse_bytes, budget_mb)?;
        // With slabs the volume texture holds the coarser levels alone.
        let coarse_base = u32::from(layout.is_some());
        let (texture, view) = upload_levels(device, queue, &volume.source, &levels[coarse_base as usize..], format, encoding)?;
        let (level0_view, labels_view, slabs) = match layout {
            None => {
                let level0_view = texture.create_view(&wgpu::TextureViewDescriptor {
                    label: Some("volume level 0"),
                    base_mip_level: 0,
                    mip_level_count: Some(1),
                    ..Default::default()
                });
                (level0_view, upload_labels(device, queue, volume.labels.as_deref()), None)
            }
            Some(layout) => {
                let level0 = Level0Texels::InRam(level_bytes(levels[0].texels, encoding).into_owned());
                let (store, view, label_view) = SlabStore::new(device, layout, format, level0, bytes_per_texel, volume.labels.clone());
                (view, label_view.unwrap_or_else(|| upload_labels(device, queue, None)), Some(store))
            }
        };
        let held = Held {
            texture,
            view,
            level0_view,
            labels_view,
            slabs,
            coarse_base,
            dims: volume.dims,
            level_count,
            half_extent: volume.box_half_extent(),
            source: volume.source.clone(),
            data_range: volume.data_range(),
        };
        let mut uploaded = Self::assemble(device, queue, held, skip, encoding, volume.labels.as_deref());
        if let (Some(labels), Some(data)) = (volume.labels.as_deref(), volume.scalar_data()) {
            let start = std::time::Instant::now();
            let ranges = labels.cells.value_ranges(&labels.values, &data.values, labels.dims, LabelVolume::CELL, &uploaded.f_ranges.ranges);
            uploaded.label_ranges = Some(Arc::new(ranges));
            uploaded.label_ranges_ms = Some(start.elapsed().as_secs_f64() * 1e3);
        }
        Ok(uploaded)
    }

    /// A volume too big for RAM ([`StreamedVolume`]) within `budget_mb` of
    /// GPU memory: its levels from [`crate::volume::stream::COARSE_BASE`] on
    /// stay whole, level 0 is read from `source` a slab at a time (the last
    /// slabs read kept within `cache_bytes` of RAM).
    pub fn upload_streamed(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        streamed: StreamedVolume,
        source: Arc<dyn PlaneSource>,
        budget_mb: u32,
        cache_bytes: u64,
    ) -> Result<Self, RenderError> {
        let max = device.limits().max_texture_dimension_3d;
        let [nx, ny, _] = streamed.dims;
        if nx > max || ny > max {
            return Err(RenderError::VolumeTooLarge { volume: streamed.source.clone(), dims: streamed.dims, max });
        }
        let encoding = ScalarEncoding::new(ScalarFormat::for_device(device, &streamed.source, streamed.fits_16_bits)?, streamed.range);
        let (format, bytes_per_texel) = (encoding.format.texture_format(), encoding.format.bytes_per_texel());
        let levels: Vec<LevelRef<'_>> = streamed.coarse.iter().map(|l| l.as_ref()).collect();
        let coarse_bytes = levels.iter().map(|l| voxels_of(l.dims)).sum::<u64>() * bytes_per_texel as u64;
        let layout =
            SlabLayout::for_budget(&streamed.source, streamed.dims, bytes_per_texel as u64, coarse_bytes, budget_mb.max(1))?.unwrap_or(
                SlabLayout { dims: streamed.dims, depth: streamed.dims[2], budget_mb, voxel_bytes: bytes_per_texel as u64, coarse_bytes },
            );
        let (texture, view) = upload_levels(device, queue, &streamed.source, &levels, format, Some(encoding))?;
        let level0 = Level0Texels::streamed(source, encoding, cache_bytes);
        let (slabs, level0_view, _) = SlabStore::new(device, layout, format, level0, bytes_per_texel, None);
        let held = Held {
            texture,
            view,
            level0_view,
            labels_view: upload_labels(device, queue, None),
            slabs: Some(slabs),
            coarse_base: crate::volume::stream::COARSE_BASE,
            dims: streamed.dims,
            level_count: streamed.level_count,
            half_extent: streamed.box_half_extent(),
            source: streamed.source.clone(),
            data_range: Some(streamed.range),
        };
        Ok(Self::assemble(device, queue, held, streamed.skip, Some(encoding), None))
    }

    /// The volume texture from what was uploaded of it and its skipping data.
    fn assemble(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        held: Held,
        skip: SkipData,
        encoding: Option<ScalarEncoding>,
        labels: Option<&LabelVolume>,
    ) -> Self {
        let f_range_grids = skip.f_ranges.iter().map(|g| upload_range_grid(device, queue, g, encoding)).collect();
        // The whole volume's range, from the coarsest grid's cells.
        let coarsest = skip.f_ranges.last().expect("one range grid per cell size");
        let whole = coarsest.ranges.iter().fold([f32::INFINITY, f32::NEG_INFINITY], |a, r| [a[0].min(r[0]), a[1].max(r[1])]);
        let f_extent = stored_range(whole, encoding);
        let f_ranges = skip.f_ranges.into_iter().next().expect("one range grid per cell size");
        let macrocell_build_ms = skip.build_ms;
        let skip = match (skip.kind, encoding) {
            (SkipKind::Rgba(grids), _) => VolumeSkip::Rgba {
                macrocell_grids: grids.macrocells.iter().map(|g| upload_grid(device, queue, g)).collect(),
                shadow_grids: grids.shadow,
            },
            (SkipKind::Scalar(ranges), Some(encoding)) => VolumeSkip::Scalar { ranges, encoding },
            (SkipKind::Scalar(_), None) => unreachable!("scalar skip data of an RGBA volume"),
        };
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("volume"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            // The course's LINEAR_MIPMAP_NEAREST / LINEAR, with min and mag in
            // their right places; explicit-level reads ignore both.
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Nearest,
            ..Default::default()
        });
        Self {
            texture: held.texture,
            view: held.view,
            level0_view: held.level0_view,
            sampler,
            dims: held.dims,
            level_count: held.level_count,
            coarse_base: held.coarse_base,
            half_extent: held.half_extent,
            source: held.source,
            skip,
            f_range_grids,
            f_extent,
            f_ranges,
            macrocell_build_ms,
            data_range: held.data_range,
            labels_view: held.labels_view,
            slabs: held.slabs,
            label_max: labels.map(|l| l.max_label()),
            label_cells: labels.map(|l| l.cells.clone()),
            label_ranges: None,
            label_ranges_ms: None,
        }
    }

    /// Macrocells per axis of the grid with `cell` voxels per edge (the
    /// nearest supported size), and that size.
    pub fn macrocell_geometry(&self, cell: u32) -> ([u32; 3], u32) {
        let cell = CELL_SIZES[cell_index(cell)];
        (self.dims.map(|n| n.div_ceil(cell)), cell)
    }

    /// The scalar encoding, `None` for an RGBA volume.
    pub fn scalar_encoding(&self) -> Option<ScalarEncoding> {
        match &self.skip {
            VolumeSkip::Scalar { encoding, .. } => Some(*encoding),
            VolumeSkip::Rgba { .. } => None,
        }
    }
}

/// What an upload put on the GPU, before the skipping data joins it.
struct Held {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    level0_view: wgpu::TextureView,
    labels_view: wgpu::TextureView,
    slabs: Option<SlabStore>,
    coarse_base: u32,
    dims: [u32; 3],
    level_count: u32,
    half_extent: glam::Vec3,
    source: String,
    data_range: Option<[f32; 2]>,
}

fn voxels_of(dims: [u32; 3]) -> u64 {
    dims.iter().map(|&d| d as u64).product()
}

/// One texture holding `levels` as its mip levels (the first is its level 0).
fn upload_levels(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    source: &str,
    levels: &[LevelRef<'_>],
    format: wgpu::TextureFormat,
    encoding: Option<ScalarEncoding>,
) -> Result<(wgpu::Texture, wgpu::TextureView), RenderError> {
    let bytes_per_texel = format.block_copy_size(None).expect("an uncompressed format");
    let [w, h, d] = levels[0].dims;
    // An allocation the device cannot make is this volume's error, not an
    // uncaptured device error.
    let scope = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let texture = texture_3d(device, "volume", [w, h, d], format, levels.len() as u32);
    if let Some(error) = pollster::block_on(scope.pop()) {
        return Err(RenderError::OutOfGpuMemory {
            volume: source.to_owned(),
            bytes: levels.iter().map(|l| voxels_of(l.dims)).sum::<u64>() * bytes_per_texel as u64,
            why: error.to_string().split_whitespace().collect::<Vec<_>>().join(" "),
        });
    }
    // Each level a piece of planes at a time, encoded per piece: the upload
    // holds one piece of encoded bytes and of staging memory, not a level's.
    let mut writer = PieceWriter::new(device, queue);
    let mut encoded = Vec::new();
    for (k, level) in levels.iter().enumerate() {
        let [w, h, d] = level.dims;
        let plane = w as usize * h as usize;
        let piece = planes_per_piece(plane as u64 * bytes_per_texel as u64);
        for z0 in (0..d).step_by(piece as usize) {
            let texels = plane * z0 as usize..plane * (z0 + piece).min(d) as usize;
            let bytes: &[u8] = match (level.texels, encoding) {
                (Texels::Rgba8(v), _) => bytemuck::cast_slice(&v[texels]),
                (Texels::Scalar(v), Some(e)) => {
                    e.encode_into(v.slice(texels), &mut encoded);
                    &encoded
                }
                (Texels::Scalar(_), None) => unreachable!("a scalar level of a volume without a data range"),
            };
            writer.write(&texture, k as u32, [w, h], bytes_per_texel, z0, bytes);
        }
    }
    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
    Ok((texture, view))
}

/// A level's texels as the texture's bytes.
fn level_bytes(texels: Texels<'_>, encoding: Option<ScalarEncoding>) -> Cow<'_, [u8]> {
    match (texels, encoding) {
        (Texels::Rgba8(v), _) => Cow::Borrowed(bytemuck::cast_slice(v)),
        (Texels::Scalar(v), Some(e)) => Cow::Owned(e.encode(v)),
        (Texels::Scalar(_), None) => unreachable!("a scalar level of a volume without a data range"),
    }
}

/// SPEC §8: a label volume as an `R32Uint` texture (read with textureLoad,
/// never filtered), or a 1^3 zero without one.
fn upload_labels(device: &wgpu::Device, queue: &wgpu::Queue, labels: Option<&LabelVolume>) -> wgpu::TextureView {
    let (dims, values): ([u32; 3], &[u32]) = match labels {
        Some(l) => (l.dims, &l.values),
        None => ([1, 1, 1], &[0]),
    };
    let size = wgpu::Extent3d { width: dims[0], height: dims[1], depth_or_array_layers: dims[2] };
    let texture = texture_3d(device, "labels", dims, wgpu::TextureFormat::R32Uint, 1);
    queue.write_texture(
        texture.as_image_copy(),
        bytemuck::cast_slice(values),
        wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(4 * dims[0]), rows_per_image: Some(dims[1]) },
        size,
    );
    texture.create_view(&Default::default())
}

impl VolumeTexture {
    /// The macrocell grids of the isosurface at `iso_value` (data units; RGBA:
    /// alpha): a cell is occupied when some sample in it can reach the iso
    /// value, its f range's max (plus the GPU's reading error) at or above it.
    pub fn iso_grids(&self, iso_value: f32) -> Vec<MacrocellGrid> {
        let r = &self.f_ranges;
        let margin = match self.scalar_encoding() {
            Some(e) => 2.0 * e.storage_step() + 1e-6 * (e.lo.abs() as f64 + e.scale as f64),
            None => 1e-6,
        };
        let occupied: Vec<bool> = r.ranges.iter().map(|&[_, hi]| hi as f64 + margin >= iso_value as f64).collect();
        MacrocellGrid::chain(MacrocellGrid::from_occupancy(r.cell, self.dims, r.dims, &occupied))
    }
}

/// Index into [`CELL_SIZES`] of the nearest supported size at or above `cell`.
pub fn cell_index(cell: u32) -> usize {
    CELL_SIZES.iter().position(|&c| c >= cell).unwrap_or(CELL_SIZES.len() - 1)
}

/// Uploads every macrocell grid (one per size in [`CELL_SIZES`]).
pub fn upload_grids(device: &wgpu::Device, queue: &wgpu::Queue, grids: &[MacrocellGrid]) -> Vec<MacrocellTexture> {
    grids.iter().map(|g| upload_grid(device, queue, g)).collect()
}

/// A range of f (data values, or alphas) in the units `f_order` compares:
/// stored values of a scalar volume (normalised and quantised as
/// [`ScalarEncoding`]), alphas of an RGBA one, widened so a sample's rounding
/// cannot leave it.
fn stored_range([a, b]: [f32; 2], encoding: Option<ScalarEncoding>) -> [f32; 2] {
    // Stored units: the quantised value as the texture holds it.
    let stored = |v: f32| match encoding {
        Some(e) => e.stored(v),
        None => (v as f64).clamp(0.0, 1.0),
    };
    // A cell whose texels are all equal reads exactly that value (the shader's
    // lerps of equal values are exact); otherwise a sample may round past
    // its texels' range by an ulp or so.
    let margin = 1e-6;
    let (lo, hi) = (stored(a), stored(b));
    // Stored values lie in [0, 1], and lerps between them stay there.
    if lo == hi { [lo as f32; 2] } else { [(lo - margin).max(0.0) as f32, (hi + margin).min(1.0) as f32] }
}

/// Fine cells per coarse cell edge in a range texture's second pair.
pub const COARSE_RANGE_FACTOR: u32 = 4;

/// A range grid on the GPU (`Rgba16Float`), each cell's range as
/// [`stored_range`] in `.rg` and the range of the coarse cell of
/// [`COARSE_RANGE_FACTOR`]^3 cells that holds it in `.ba`: one load gives
/// MIP and MinIP both levels, so a ray leaps a coarse cell that cannot beat
/// its best at once and looks at the fine cells only inside one that can.
/// Each range is rounded outwards to half floats ([`outward_f16`]): a
/// looser range only leaps less, never past a sample that could win, and
/// it halves the grid (a 1024^3 volume's 4-voxel cells: 134 MB, not 268).
fn upload_range_grid(device: &wgpu::Device, queue: &wgpu::Queue, grid: &RangeGrid, encoding: Option<ScalarEncoding>) -> wgpu::TextureView {
    // Coarsened from the grid itself, without a copy of it (a 1024^3 volume's
    // fine grid is 134 MB).
    let mut coarse = grid.coarsen();
    for _ in 1..COARSE_RANGE_FACTOR.trailing_zeros() {
        coarse = coarse.coarsen();
    }
    let [gx, gy, _] = grid.dims;
    let plane = gx as usize * gy as usize;
    let coarse_range = |x: u32, y: u32, z: u32| {
        let f = COARSE_RANGE_FACTOR;
        let i = (x / f + coarse.dims[0] * (y / f + coarse.dims[1] * (z / f))) as usize;
        stored_range(coarse.ranges[i], encoding)
    };
    upload_cells_with(device, queue, "f ranges", grid.dims, wgpu::TextureFormat::Rgba16Float, |z0, z1| {
        use rayon::prelude::*;
        // A plane of cells a task (a 300 MB volume has 2.4 M cells).
        let mut texels = vec![[0u16; 4]; (z1 - z0) as usize * plane];
        texels.par_chunks_mut(plane).enumerate().for_each(|(k, texels)| {
            let z = z0 + k as u32;
            for y in 0..gy {
                for x in 0..gx {
                    let fine = outward_f16(stored_range(grid.ranges[x as usize + plane * z as usize + gx as usize * y as usize], encoding));
                    let coarse = outward_f16(coarse_range(x, y, z));
                    texels[(x + gx * y) as usize] = [fine[0], fine[1], coarse[0], coarse[1]];
                }
            }
        });
        bytemuck::cast_slice(&texels).to_vec()
    })
}

/// The bits of the half floats nearest `[lo, hi]` that hold it: `lo`
/// rounded down, `hi` up (a range of stored values, in [0, 1]).
fn outward_f16([lo, hi]: [f32; 2]) -> [u16; 2] {
    use half::f16;
    let down = |v: f32| {
        let h = f16::from_f32(v);
        if h.to_f32() > v { f16::from_bits(h.to_bits() - 1) } else { h }
    };
    let up = |v: f32| {
        let h = f16::from_f32(v);
        if h.to_f32() < v { f16::from_bits(h.to_bits() + 1) } else { h }
    };
    // Stored values are >= 0, where the next half float up is one more in
    // its bits; a value rounded up past its own is > 0, so one less is too.
    debug_assert!(lo >= 0.0 && hi >= 0.0, "stored ranges lie in [0, 1]: {lo} {hi}");
    [down(lo).to_bits(), up(hi).to_bits()]
}

fn upload_grid(device: &wgpu::Device, queue: &wgpu::Queue, grid: &MacrocellGrid) -> MacrocellTexture {
    upload_words(device, queue, grid.dims, grid.cell, &grid.gpu_cells())
}

/// A macrocell grid of `dims` cells of `cell` voxels from its GPU words
/// ([`MacrocellGrid::gpu_cells`]).
pub fn upload_words(device: &wgpu::Device, queue: &wgpu::Queue, dims: [u32; 3], cell: u32, words: &[u32]) -> MacrocellTexture {
    let view = upload_cells(device, queue, "macrocells", dims, wgpu::TextureFormat::R32Uint, bytemuck::cast_slice(words));
    MacrocellTexture { view, dims, cell }
}

/// A 3D texture of one level holding `texels` (x fastest) of a grid of cells,
/// read with `textureLoad`.
fn upload_cells(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    label: &str,
    dims: [u32; 3],
    format: wgpu::TextureFormat,
    texels: &[u8],
) -> wgpu::TextureView {
    let plane_bytes = texels.len() / dims[2] as usize;
    upload_cells_with(device, queue, label, dims, format, |z0, z1| texels[z0 as usize * plane_bytes..z1 as usize * plane_bytes].to_vec())
}

/// Bytes of a grid an upload writes, submits and waits for at a time: a
/// large volume's finest grids take hundreds of MB, whose staging copy would
/// otherwise join the CPU copy all at once.
const GRID_PIECE_BYTES: usize = 32 << 20;

/// [`upload_cells`] with the texels of planes `[z0, z1)` made by `planes`,
/// a piece at a time.
fn upload_cells_with(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    label: &str,
    dims: [u32; 3],
    format: wgpu::TextureFormat,
    planes: impl Fn(u32, u32) -> Vec<u8>,
) -> wgpu::TextureView {
    let [w, h, d] = dims;
    let texture = texture_3d(device, label, dims, format, 1);
    let bytes_per_texel = format.block_copy_size(None).expect("an uncompressed colour format");
    let plane_bytes = (bytes_per_texel * w * h) as usize;
    let piece = (GRID_PIECE_BYTES / plane_bytes).max(1) as u32;
    let pieces = d.div_ceil(piece);
    for k in 0..pieces {
        let (z0, z1) = (k * piece, ((k + 1) * piece).min(d));
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: 0,
                origin: wgpu::Origin3d { x: 0, y: 0, z: z0 },
                aspect: wgpu::TextureAspect::All,
            },
            &planes(z0, z1),
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(bytes_per_texel * w), rows_per_image: Some(h) },
            wgpu::Extent3d { width: w, height: h, depth_or_array_layers: z1 - z0 },
        );
        if pieces > 1 {
            queue.submit([]);
            // A lost device shows in the frame's own submission.
            let _ = device.poll(wgpu::PollType::wait_indefinitely());
        }
    }
    texture.create_view(&Default::default())
}

#[cfg(test)]
mod tests {
    use super::outward_f16;
    use half::f16;

    #[test]
    fn half_float_ranges_hold_their_f32_range_within_an_ulp() {
        let values = [0.0f32, 1.0, 0.5, 1e-6, 0.1, 0.333_333_34, 0.999_999, 0.75 + 1e-5, 12_345.0 / 65_535.0];
        for &lo in &values {
            for &hi in values.iter().filter(|&&h| h >= lo) {
                let [l, h] = outward_f16([lo, hi]).map(|b| f16::from_bits(b).to_f32());
                assert!(l <= lo && h >= hi, "[{lo}, {hi}] -> [{l}, {h}]");
                // The nearest such half floats: one step in would leave the range.
                assert!(f16::from_bits(outward_f16([lo, hi])[0] + 1).to_f32() > lo, "{lo}");
                assert!(hi == 0.0 || f16::from_bits(outward_f16([lo, hi])[1] - 1).to_f32() < hi, "{hi}");
            }
        }
        // Exact values stay exact (a constant cell keeps its one value).
        assert_eq!(outward_f16([0.5, 0.5]), [f16::from_f32(0.5).to_bits(); 2]);
    }
}
