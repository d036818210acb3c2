//! Volumes on the CPU: RGBA8 voxels (SPEC §1) or scalar data values (SPEC §6),
//! with their dimensions and spacing.
//!
//! Data flows one way: a file or generator makes a [`Volume`], the mip chain is
//! built from it ([`mips`]), and the GPU texture is uploaded from that chain.

pub mod f_ranges;
pub mod formats;
pub mod histogram;
pub mod house;
pub mod labels;
pub mod light_reach;
pub mod load;
pub mod lod;
pub mod macrocells;
pub mod mips;
pub mod orientation;
pub mod prepared;
pub mod progress;
pub mod sampling;
pub mod scalar_skip;
pub mod skip_grids;
pub mod slices;
pub mod stream;
pub mod values;

pub use values::{Codes, ScalarValues, ValuesRef};

use glam::Vec3;

/// One RGBA8 voxel, straight (not premultiplied) colour, unorm.
pub type Voxel = [u8; 4];

/// The data values of a scalar volume (SPEC §6), after slope and intercept.
#[derive(Clone, PartialEq)]
pub struct ScalarData {
    /// One finite value a voxel, `index = x + nx * (y + ny * z)`: as u16
    /// codes when [`Self::fits_16_bits`] (issue 28), else as f32.
    pub values: ScalarValues,
    /// The smallest and largest value.
    pub range: [f32; 2],
    /// Whether every value is a whole number and the range spans at most
    /// 65535: 16 bits over the range then hold each value to within half a
    /// unit, 8-bit data to within 1/500 of one (most CT and MRI).
    pub fits_16_bits: bool,
}

impl ScalarData {
    /// Values with their range; every value must be finite (loaders make NaN
    /// 0 and refuse infinite values): panics on one.
    pub fn new(values: Vec<f32>) -> Self {
        Self::from_values(ScalarValues::F32(values))
    }

    /// [`Self::new`] from values in either form: f32 values that fit 16 bits
    /// are made codes (and their f32 form dropped).
    pub fn from_values(values: ScalarValues) -> Self {
        let data = Self::as_given(values);
        let ScalarData { values, range, fits_16_bits } = data;
        let values = match values {
            ScalarValues::F32(v) => ScalarValues::compact(v, range, fits_16_bits),
            codes => codes,
        };
        Self { values, range, fits_16_bits }
    }

    /// Values kept in the form given (tests compare the f32 form with the codes).
    pub fn as_given(values: ScalarValues) -> Self {
        let stats = value_stats_of(values.as_ref());
        assert!(stats.finite, "scalar volume with a non-finite value");
        let fits_16_bits = fits_16_bits(stats.range, stats.whole);
        Self { values, range: stats.range, fits_16_bits }
    }
}

/// What one pass over a volume's values finds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValueStats {
    /// The smallest and largest value ([0, 0] when empty).
    pub range: [f32; 2],
    /// Every value a whole number.
    pub whole: bool,
    /// Every value finite.
    pub finite: bool,
}

/// [`ValueStats`] of `values`, in one pass over 64 Ki-value chunks in
/// parallel (a rayon task per value costs more than the tests).
pub fn value_stats(values: &[f32]) -> ValueStats {
    value_stats_of(ValuesRef::F32(values))
}

/// [`value_stats`] of values in either form.
pub fn value_stats_of(values: ValuesRef<'_>) -> ValueStats {
    use rayon::prelude::*;
    if let ValuesRef::Codes { base, codes } = values {
        // Whole and finite by construction: only the range is left.
        let (lo, hi) = codes
            .par_chunks(1 << 16)
            .map(|c| c.iter().fold((u16::MAX, 0u16), |(lo, hi), &c| (lo.min(c), hi.max(c))))
            .reduce(|| (u16::MAX, 0), |a, b| (a.0.min(b.0), a.1.max(b.1)));
        let range = if codes.is_empty() { [0.0, 0.0] } else { [base + lo as f32, base + hi as f32] };
        return ValueStats { range, whole: base.fract() == 0.0, finite: base.is_finite() };
    }
    let (lo, hi, whole, finite) = values
        .par_chunks(1 << 16)
        .map(|c| {
            c.iter().fold((f32::INFINITY, f32::NEG_INFINITY, true, true), |(lo, hi, whole, finite), v| {
                (lo.min(v), hi.max(v), whole && v.fract() == 0.0, finite && v.is_finite())
            })
        })
        .reduce(|| (f32::INFINITY, f32::NEG_INFINITY, true, true), |a, b| (a.0.min(b.0), a.1.max(b.1), a.2 && b.2, a.3 && b.3));
    ValueStats { range: if lo <= hi { [lo, hi] } else { [0.0, 0.0] }, whole, finite }
}

/// Whether data values over `range`, all whole numbers when `whole`, fit a
/// 16-bit texture exactly ([`ScalarData::fits_16_bits`]).
pub fn fits_16_bits(range: [f32; 2], whole: bool) -> bool {
    whole && range[1] as f64 - range[0] as f64 <= 65535.0
}

/// Half extents of the world box of a volume of `dims` voxels of `spacing`
/// (SPEC §1: the longest side spans [-1, 1]).
pub fn box_half_extent(dims: [u32; 3], spacing: Vec3) -> Vec3 {
    let extent = Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32) * spacing;
    extent / extent.max_element()
}

/// Every how many voxels per axis a grid over `voxels` voxels reads so
/// that it reads at most about `most` of them.
pub fn grid_stride(voxels: usize, most: usize) -> usize {
    ((voxels as f64 / most.max(1) as f64).cbrt().ceil() as usize).max(1)
}

/// The smallest and largest of `values` ([0, 0] when empty).
pub fn values_range(values: &[f32]) -> [f32; 2] {
    value_stats(values).range
}

/// What a volume's voxels hold.
#[derive(Clone, PartialEq)]
pub enum VoxelData {
    /// Straight RGBA8 (SPEC §1).
    Rgba8(Vec<Voxel>),
    /// One data value a voxel, classified by the transfer function (SPEC §6).
    Scalar(ScalarData),
}

/// How a file says its values are meant to be shown (issue 26): where the workbench starts and
/// the range the TF defaults to. The voxels themselves are as the file stores them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DisplayHints {
    /// DICOM MONOCHROME1: high values are shown dark, so the workbench starts a scan opened
    /// without a preset with an inverted grey ramp ([`crate::first_image`]).
    pub inverted: bool,
    /// The range the TF defaults to when it is not the values' whole range: the range of the
    /// values that are not DICOM PixelPaddingValue. `None`: [`ScalarData::range`].
    pub default_range: Option<[f32; 2]>,
}

/// A volume, x fastest, then y (up), then z.
#[derive(Clone, PartialEq)]
pub struct Volume {
    /// Voxels per axis, each >= 1.
    pub dims: [u32; 3],
    /// Size of one voxel in world units before normalisation (1 by default).
    pub spacing: Vec3,
    /// `dims[0] * dims[1] * dims[2]` voxels, `index = x + nx * (y + ny * z)`.
    pub data: VoxelData,
    /// Where the volume came from (a path or `builtin:house64`), for messages and UI.
    pub source: String,
    /// One-line facts the loader wants the user to see (a 4D file's first
    /// volume, other DICOM series in the folder, ...).
    pub notes: Vec<String>,
    /// SPEC §8: the label volume that marks this one's voxels, when one is loaded.
    pub labels: Option<std::sync::Arc<labels::LabelVolume>>,
    /// SPEC §8: every frame of a 4D scalar volume (`data` holds the current one).
    pub frames: Option<std::sync::Arc<TimeFrames>>,
    /// How the file says its values are shown (default: as they are).
    pub display: DisplayHints,
    /// Where the voxel axes point in the patient (LPS), when the file says: for the slice views'
    /// names and edge letters only; rendering stays in voxel axes (issue 25).
    pub orientation: Option<orientation::Orientation>,
    /// The series of the DICOM folder it was read from, listed by the pass that read it (empty
    /// for other sources): the workbench's series picker shows them without reading the folder again.
    pub dicom_series: Vec<formats::dicom::SeriesInfo>,
}

/// The frames of a 4D scalar volume (SPEC §8 `time`): each frame's values,
/// and the range over all of them, which every frame's [`ScalarData`] takes so
/// that the TF's default range does not flicker.
#[derive(Clone, PartialEq)]
pub struct TimeFrames {
    pub frames: Vec<Vec<f32>>,
    pub range: [f32; 2],
    /// Whether every frame fits 16 bits over `range` (one encoding for all).
    pub fits_16_bits: bool,
}

impl TimeFrames {
    /// The frames (at least one, each of the same length, finite values).
    pub fn new(frames: Vec<Vec<f32>>) -> Self {
        let ranges: Vec<[f32; 2]> = frames.iter().map(|f| values_range(f)).collect();
        let range = ranges.iter().fold([f32::INFINITY, f32::NEG_INFINITY], |a, r| [a[0].min(r[0]), a[1].max(r[1])]);
        let fits_16_bits = fits_16_bits(range, frames.iter().all(|f| f.iter().all(|v| v.fract() == 0.0)));
        Self { frames, range, fits_16_bits }
    }

    /// Frame `k`'s data, with the range of all frames.
    pub fn data(&self, k: usize) -> ScalarData {
        let values = ScalarValues::compact(self.frames[k].clone(), self.range, self.fits_16_bits);
        ScalarData { values, range: self.range, fits_16_bits: self.fits_16_bits }
    }
}

impl std::fmt::Debug for Volume {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Volume")
            .field("dims", &self.dims)
            .field("spacing", &self.spacing)
            .field("kind", &self.kind_name())
            .field("source", &self.source)
            .finish_non_exhaustive()
    }
}

impl Volume {
    /// A volume from its voxels; panics if the voxel count does not match `dims`
    /// (loaders check sizes and return errors before they get here).
    pub fn new(dims: [u32; 3], voxels: Vec<Voxel>, source: impl Into<String>) -> Self {
        assert!(dims.iter().all(|&d| d >= 1), "volume dims must be >= 1: {dims:?}");
        assert_eq!(voxel_count(dims), voxels.len(), "voxel count does not match dims {dims:?}");
        Self {
            dims,
            spacing: Vec3::ONE,
            data: VoxelData::Rgba8(voxels),
            source: source.into(),
            notes: Vec::new(),
            labels: None,
            frames: None,
            display: DisplayHints::default(),
            orientation: None,
            dicom_series: Vec::new(),
        }
    }

    /// A scalar volume from its data values; panics if the count does not
    /// match `dims` or a value is not finite (loaders check both first).
    /// f32 values that fit 16 bits are kept as codes (issue 28).
    pub fn scalar(dims: [u32; 3], values: Vec<f32>, source: impl Into<String>) -> Self {
        Self::scalar_values(dims, ScalarValues::F32(values), source)
    }

    /// [`Self::scalar`] from values in either form.
    pub fn scalar_values(dims: [u32; 3], values: ScalarValues, source: impl Into<String>) -> Self {
        Self::from_scalar_data(dims, ScalarData::from_values(values), source)
    }

    /// [`Self::scalar`] from its [`ScalarData`] (in the form it holds).
    pub fn from_scalar_data(dims: [u32; 3], data: ScalarData, source: impl Into<String>) -> Self {
        assert!(dims.iter().all(|&d| d >= 1), "volume dims must be >= 1: {dims:?}");
        assert_eq!(voxel_count(dims), data.values.len(), "voxel count does not match dims {dims:?}");
        Self {
            dims,
            spacing: Vec3::ONE,
            data: VoxelData::Scalar(data),
            source: source.into(),
            notes: Vec::new(),
            labels: None,
            frames: None,
            display: DisplayHints::default(),
            orientation: None,
            dicom_series: Vec::new(),
        }
    }

    /// A 4D scalar volume of `dims` from its frames, showing frame 0; panics
    /// as [`Volume::scalar`] does on a wrong count or a non-finite value.
    pub fn series(dims: [u32; 3], mut frames: Vec<Vec<f32>>, source: impl Into<String>) -> Self {
        assert!(!frames.is_empty(), "a series has at least one frame");
        if frames.len() == 1 {
            return Self::scalar(dims, frames.pop().expect("one frame"), source);
        }
        assert!(dims.iter().all(|&d| d >= 1), "volume dims must be >= 1: {dims:?}");
        for f in &frames {
            assert_eq!(voxel_count(dims), f.len(), "voxel count does not match dims {dims:?}");
            assert!(value_stats(f).finite, "scalar volume with a non-finite value");
        }
        let series = TimeFrames::new(frames);
        Self {
            dims,
            spacing: Vec3::ONE,
            data: VoxelData::Scalar(series.data(0)),
            source: source.into(),
            notes: Vec::new(),
            labels: None,
            frames: Some(std::sync::Arc::new(series)),
            display: DisplayHints::default(),
            orientation: None,
            dicom_series: Vec::new(),
        }
    }

    /// Frames of the volume (1 for a 3D volume).
    pub fn frame_count(&self) -> u32 {
        self.frames.as_ref().map_or(1, |f| f.frames.len() as u32)
    }

    /// The frame `time` picks (SPEC §8: past the last, the last).
    pub fn frame_of(&self, time: u32) -> u32 {
        time.min(self.frame_count() - 1)
    }

    /// SPEC §8's warning for a `time` past the last frame.
    pub fn time_warning(&self, time: u32) -> Option<String> {
        (time >= self.frame_count()).then(|| {
            format!(
                "time = {time} is past the last frame of {} ({} frames): showing frame {}",
                self.source,
                self.frame_count(),
                self.frame_of(time)
            )
        })
    }

    /// The volume at frame `time` (the same volume for a 3D one).
    pub fn at_time(mut self, time: u32) -> Self {
        if let Some(series) = &self.frames {
            self.data = VoxelData::Scalar(series.data(self.frame_of(time) as usize));
        }
        self
    }

    /// The RGBA voxels, `None` for a scalar volume.
    pub fn rgba(&self) -> Option<&[Voxel]> {
        match &self.data {
            VoxelData::Rgba8(v) => Some(v),
            VoxelData::Scalar(_) => None,
        }
    }

    /// The RGBA voxels to change in place, `None` for a scalar volume.
    pub fn rgba_mut(&mut self) -> Option<&mut Vec<Voxel>> {
        match &mut self.data {
            VoxelData::Rgba8(v) => Some(v),
            VoxelData::Scalar(_) => None,
        }
    }

    /// The data values, `None` for an RGBA volume.
    pub fn scalar_data(&self) -> Option<&ScalarData> {
        match &self.data {
            VoxelData::Rgba8(_) => None,
            VoxelData::Scalar(s) => Some(s),
        }
    }

    pub fn is_scalar(&self) -> bool {
        matches!(self.data, VoxelData::Scalar(_))
    }

    /// The data-value range the TF defaults to for a scalar volume, `None` for RGBA: the values'
    /// range ([`ScalarData::range`]), or [`DisplayHints::default_range`] when the file keeps
    /// padding out of it.
    pub fn data_range(&self) -> Option<[f32; 2]> {
        self.scalar_data().map(|s| self.display.default_range.unwrap_or(s.range))
    }

    /// "RGBA8" or "scalar", for messages.
    pub fn kind_name(&self) -> &'static str {
        if self.is_scalar() { "scalar" } else { "RGBA8" }
    }

    #[inline]
    pub fn index(&self, x: u32, y: u32, z: u32) -> usize {
        x as usize + self.dims[0] as usize * (y as usize + self.dims[1] as usize * z as usize)
    }

    /// The RGBA voxel at (x, y, z); panics for a scalar volume.
    #[inline]
    pub fn get(&self, x: u32, y: u32, z: u32) -> Voxel {
        self.rgba().expect("Volume::get on a scalar volume")[self.index(x, y, z)]
    }

    /// Voxels of level 0.
    pub fn voxel_count(&self) -> usize {
        voxel_count(self.dims)
    }

    /// Bytes of level 0 on the GPU (RGBA8: 4 a voxel; scalar: 2, as R16Unorm).
    pub fn size_bytes(&self) -> usize {
        self.voxel_count() * if self.is_scalar() { 2 } else { 4 }
    }

    /// Half extents of the world box `[-h, h]`: `h = extent / max(extent)`, `extent = dims * spacing`.
    pub fn box_half_extent(&self) -> Vec3 {
        box_half_extent(self.dims, self.spacing)
    }

    /// The volume scaled up `k` times by nearest neighbour: voxel (x, y, z) of
    /// the result is voxel (x / k, y / k, z / k) of `self` (benchmark scenes).
    pub fn upsample_nearest(&self, k: u32) -> Volume {
        assert!(k >= 1);
        let dims = self.dims.map(|n| n * k);
        let mut indices = Vec::with_capacity(voxel_count(dims));
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    indices.push(self.index(x / k, y / k, z / k));
                }
            }
        }
        let source = format!("{} (x{k} nearest)", self.source);
        let mut v = match &self.data {
            VoxelData::Rgba8(voxels) => Volume::new(dims, indices.iter().map(|&i| voxels[i]).collect(), source),
            VoxelData::Scalar(s) => Volume::scalar(dims, indices.iter().map(|&i| s.values.get(i)).collect(), source),
        };
        v.spacing = self.spacing;
        v.notes = self.notes.clone();
        v.display = self.display;
        v.orientation = self.orientation;
        v.dicom_series = self.dicom_series.clone();
        v
    }

    /// Number of mip levels of the full chain down to 1x1x1.
    pub fn mip_level_count(&self) -> u32 {
        mips::level_count(self.dims)
    }
}

/// `nx * ny * nz` as usize.
pub fn voxel_count(dims: [u32; 3]) -> usize {
    dims.iter().map(|&d| d as usize).product()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_series_shows_one_frame_over_the_range_of_all() {
        let v = Volume::series([2, 1, 1], vec![vec![0.0, 1.0], vec![5.0, -3.0], vec![2.0, 2.0]], "4d.nii");
        assert_eq!(v.frame_count(), 3);
        assert_eq!(v.data_range(), Some([-3.0, 5.0]));
        assert_eq!(v.scalar_data().unwrap().values, vec![0.0, 1.0]);
        let second = v.clone().at_time(1);
        assert_eq!((second.scalar_data().unwrap().values.to_vec(), second.data_range()), (vec![5.0, -3.0], Some([-3.0, 5.0])));
        assert!(v.time_warning(2).is_none());
        let warning = v.time_warning(7).unwrap();
        assert!(warning.contains("time = 7") && warning.contains("4d.nii") && warning.contains("frame 2"), "{warning}");
        assert_eq!(v.clone().at_time(7).scalar_data().unwrap().values, vec![2.0, 2.0]);
        let flat = Volume::scalar([1, 1, 1], vec![4.0], "3d");
        assert_eq!((flat.frame_count(), flat.time_warning(0), flat.time_warning(1).is_some()), (1, None, true));
    }

    #[test]
    fn upsampling_repeats_voxels() {
        let v = Volume::new([2, 1, 1], vec![[1, 2, 3, 4], [5, 6, 7, 8]], "v");
        let u = v.upsample_nearest(3);
        assert_eq!(u.dims, [6, 3, 3]);
        assert_eq!(u.get(2, 2, 2), [1, 2, 3, 4]);
        assert_eq!(u.get(3, 0, 1), [5, 6, 7, 8]);
        assert_eq!(u.box_half_extent(), v.box_half_extent());
    }
}
