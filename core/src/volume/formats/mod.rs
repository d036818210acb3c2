//! Scalar volume files (SPEC §6), read on the CPU into a [`ScalarField`].
//!
//! What each loader reads:
//! - [`nifti`]: NIfTI-1 and NIfTI-2 `.nii`, `.nii.gz`, `.hdr` + `.img` (or `.img.gz`), both byte
//!   orders, `scl_slope`/`scl_inter` (applied when the slope is neither 0 nor NaN), `pixdim[1..3]`
//!   as spacing; a 4D file opens all its frames. The NIfTI-1 header is parsed by the `nifti`
//!   crate, the NIfTI-2 header here; the data is read here, after the size checks.
//! - [`nrrd`]: `.nrrd` (attached) and `.nhdr` (detached) headers; `data file:` as one name, `LIST`
//!   or a `%d` pattern; `spacings` or the lengths of `space directions`; `raw` and `gzip`
//!   encodings; both endians; `byte skip` and `line skip`; dimension 3, or 4 (a leading axis of
//!   size 1 is dropped; else the fourth axis is time).
//! - [`metaimage`]: `.mha` (`ElementDataFile = LOCAL`) and `.mhd` + data file, `CompressedData`
//!   (zlib), `ElementSpacing` (else `ElementSize`), `ElementByteOrderMSB`/`BinaryDataByteOrderMSB`,
//!   `HeaderSize`; NDims 3 or 4 (time).
//! - [`mgh`]: FreeSurfer `.mgh`, `.mgz` (gzip), nframes as frames.
//! - [`dicom`]: a folder of single-frame DICOM slices or a DICOMDIR (a file named so, or a folder
//!   with one at its top), the largest series by SeriesInstanceUID,
//!   ordered along the slice normal, or one multi-frame file (frames placed by their per-frame
//!   positions, or RT dose grid offsets); RescaleSlope/Intercept (or DoseGridScaling) applied;
//!   uncompressed, deflated, RLE, JPEG and JPEG 2000 transfer syntaxes (others refused by name).
//! - [`omezarr`]: OME-Zarr 0.4 (Zarr v2) and 0.5 (Zarr v3) stores, a folder or an `http(s)://`
//!   URL: level 0 of the pyramid, all frames of a t axis, one channel of a c axis; its
//!   [`omezarr::OmeZarr`] reads boxes of any level.
//! - [`raw`]: `name_64x64x128_int16.raw` (little-endian; rgba8 names are left to `volume::load`).
//! - [`phantom`]: the generator `builtin:phantom<N>` (3D Shepp-Logan, Kak-Slaney variant).
//!
//! Project decisions:
//! - Values are held as `f32` after `raw * slope + intercept` (computed in `f64`): int32, uint32 and
//!   float64 values beyond 24 bits of mantissa are rounded to the nearest `f32`.
//! - A NaN or infinite value (in the file, or after the slope) is refused, naming the first voxel.
//! - A 4D file (SPEC §8 "Time") gives all its frames in one [`ScalarField`], frame 0 first, with
//!   [`ScalarField::frames`] counting them; the load limits count the voxels of all frames.
//! - Every size is checked before the data is read: the header's dims are checked against
//!   [`LoadLimits`], the expected byte count is computed with checked arithmetic and compared with
//!   the file's real size (a file shorter or longer than the header says is an error; MGH's
//!   optional footer may follow its data), and a
//!   compressed stream is read through `take(expected + 1)` and must decompress to exactly the
//!   expected size. A compressed file that could not decompress to the expected size (deflate
//!   expands at most ~1032 times) is refused before anything is decompressed.
//! - Every error is one line that starts with the file's path.
//! - Axes are taken as stored (first index x); orientation matrices are not applied (SPEC §6).
//!   They are read into [`FieldExtras::orientation`] (LPS) for the slice views' names only: NIfTI
//!   the sform (`sform_code > 0`), else the qform (`qform_code > 0`); NRRD `space` with `space
//!   directions`; MetaImage `TransformMatrix` (or `Orientation`, `Rotation`); DICOM
//!   ImageOrientationPatient with the slice order; MGH `Mdc` when `goodRASFlag` is 1.
//! - A spacing that is missing, zero, negative or not finite is taken as 1, with a note.

pub mod dicom;
pub mod dicom_lengths;
pub mod layout;
pub mod metaimage;
pub mod mgh;
pub mod nifti;
pub mod nrrd;
pub mod omezarr;
pub mod phantom;
pub mod raw;

use std::io::Read;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

/// The file's element type (SPEC §6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ScalarType {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    F32,
    F64,
}

impl ScalarType {
    /// Bytes of one element.
    pub fn size(self) -> usize {
        match self {
            ScalarType::U8 | ScalarType::I8 => 1,
            ScalarType::U16 | ScalarType::I16 => 2,
            ScalarType::U32 | ScalarType::I32 | ScalarType::F32 => 4,
            ScalarType::F64 => 8,
        }
    }

    /// The SPEC name (`uint8`, `int16`, `float32`, ...).
    pub fn name(self) -> &'static str {
        match self {
            ScalarType::U8 => "uint8",
            ScalarType::I8 => "int8",
            ScalarType::U16 => "uint16",
            ScalarType::I16 => "int16",
            ScalarType::U32 => "uint32",
            ScalarType::I32 => "int32",
            ScalarType::F32 => "float32",
            ScalarType::F64 => "float64",
        }
    }
}

impl std::fmt::Display for ScalarType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A scalar volume as read from a file: data values after slope/intercept, x fastest, then y, then z.
#[derive(Clone, Debug, PartialEq)]
pub struct ScalarField {
    pub dims: [u32; 3],
    /// World size of a voxel per axis (1 when the file gives none).
    pub spacing: [f32; 3],
    /// `v = raw * slope + intercept`, `len = dims[0] * dims[1] * dims[2] * frames`,
    /// `index = x + nx * (y + ny * (z + nz * frame))`: the frames of a 4D file one after another,
    /// frame 0 first.
    /// 8- and 16-bit integers whose slope and intercept keep them whole are
    /// read straight into u16 codes (issue 28: no f32 copy of the volume).
    pub values: crate::volume::ScalarValues,
    /// Volumes in `values` (SPEC §8 "Time"): 1 for a 3D file; a 4D file's frame count.
    pub frames: u32,
    pub stored_type: ScalarType,
    /// One-line facts for the UI ("4D file: 3 frames", "NIfTI scl_slope 2.5 applied", ...).
    pub notes: Vec<String>,
    /// What the file says beyond its values (DICOM: MONOCHROME1, padding, a colour image).
    pub extras: FieldExtras,
}

/// What a scalar file says beyond its values; most formats say nothing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FieldExtras {
    /// How the values are meant to be shown ([`crate::volume::Volume::display`]).
    pub display: crate::volume::DisplayHints,
    /// A colour image (DICOM RGB or YBR): its straight RGBA8 voxels, `dims` of them, and then
    /// [`ScalarField::values`] is empty. The volume opens as an RGBA volume.
    pub rgba: Option<Vec<crate::volume::Voxel>>,
    /// Where the voxel axes point in the patient, when the header says ([`crate::volume::orientation`]).
    pub orientation: Option<crate::volume::orientation::Orientation>,
    /// DICOM: every series of the folder, as the loader grouped them ([`dicom::SeriesInfo`]).
    pub dicom_series: Vec<dicom::SeriesInfo>,
}

impl ScalarField {
    /// The smallest and largest value (`(0, 0)` for no values, which a loader never returns).
    pub fn min_max(&self) -> (f32, f32) {
        let [lo, hi] = crate::volume::value_stats_of(self.values.as_ref()).range;
        (lo, hi)
    }
}

/// Limits a header's dims must keep before anything is allocated for them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoadLimits {
    /// Most voxels in a volume (default 1024^3).
    pub max_voxels: u64,
    /// Most voxels along one axis (default 4096).
    pub max_dim: u32,
}

impl Default for LoadLimits {
    fn default() -> Self {
        Self { max_voxels: 1024 * 1024 * 1024, max_dim: 4096 }
    }
}

/// Why a scalar file could not be read; every message is one line that starts with the file.
#[derive(thiserror::Error, Debug)]
pub enum FormatError {
    #[error("{}: {}", shown_path(path), one_line(&source.to_string()))]
    Io { path: PathBuf, source: std::io::Error },
    /// A header that is malformed, or that this loader does not support.
    #[error("{}: {msg}", shown_path(path))]
    Header { path: PathBuf, msg: String },
    #[error("{}: the header's dims {dims:?} are not valid: {why}", shown_path(path))]
    Dims { path: PathBuf, dims: [u64; 3], why: String },
    #[error("{}: {actual} bytes of data, but the header says {expected} bytes ({what})", shown_path(path))]
    Size { path: PathBuf, actual: u64, expected: u64, what: String },
    #[error("{}: {msg}", shown_path(path))]
    Compressed { path: PathBuf, msg: String },
    /// An error about a data file that a header names (the message of that error, then the header).
    #[error("{msg} (data file of {})", shown_path(header))]
    DataFile { msg: String, header: PathBuf },
    #[error("{}: voxel {index} (x {}, y {}, z {}{frame}) is {value}; infinite values are not accepted", shown_path(path), xyz[0], xyz[1], xyz[2])]
    Infinite { path: PathBuf, index: u64, xyz: [u64; 3], frame: String, value: f32 },
}

impl FormatError {
    /// An error of planes `[z0, ..)` of `frame` read on their own, as the
    /// whole volume's (`dims`): an infinite voxel's index and z counted from
    /// the volume's start, and its frame named as the in-core load names it.
    pub(crate) fn in_whole_volume(self, dims: [u32; 3], frame: u32, z0: u32) -> Self {
        match self {
            FormatError::Infinite { path, index, value, .. } => {
                let plane = dims[0] as u64 * dims[1] as u64;
                let before = (frame as u64 * dims[2] as u64 + z0 as u64) * plane;
                let (index, xyz, frame) = voxel_position((index + before) as usize, dims);
                FormatError::Infinite { path, index, xyz, frame, value }
            }
            other => other,
        }
    }
}

/// A path as error messages show it: control characters escaped (a data
/// file's name comes from the header's bytes, and a message stays one line),
/// and a name longer than 240 characters cut in the middle.
pub fn shown_path(path: &Path) -> String {
    let text = path.display().to_string();
    let escaped = crate::text::one_line(&text);
    let chars: Vec<char> = escaped.chars().collect();
    if chars.len() <= 240 {
        return escaped;
    }
    let (head, tail): (String, String) = (chars[..120].iter().collect(), chars[chars.len() - 100..].iter().collect());
    format!("{head}...({} characters)...{tail}", chars.len() - 220)
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

pub(crate) fn header_err(path: &Path, msg: impl Into<String>) -> FormatError {
    FormatError::Header { path: path.to_owned(), msg: one_line(&msg.into()) }
}

pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> FormatError + '_ {
    move |source| FormatError::Io { path: path.to_owned(), source }
}

/// Whether `path` is a scalar file these loaders read (by extension / name / directory-of-DICOM),
/// and if so load it. `builtin:phantom<N>` is generated. `None` for anything else (RGBA raw files,
/// course cubes, `builtin:house<N>`): those are `volume::load`'s.
pub fn load_scalar(path: &Path, limits: &LoadLimits) -> Option<Result<ScalarField, FormatError>> {
    load_scalar_channel(path, limits, None)
}

/// [`load_scalar`] with a channel of an OME-Zarr store's c axis (0 when `None`); a channel asked
/// of anything else is an error, before anything is read (so `Some` whenever `channel` is).
pub fn load_scalar_channel(path: &Path, limits: &LoadLimits, channel: Option<u32>) -> Option<Result<ScalarField, FormatError>> {
    let loaded = if omezarr::is_store(path) {
        Some(omezarr::load(path, limits, channel))
    } else if let Some(c) = channel {
        return Some(Err(header_err(path, format!("channel {c} asked for, but only OME-Zarr stores have channels"))));
    } else {
        load_scalar_file(path, limits)
    };
    loaded.map(|r| r.map(note_nan))
}

fn load_scalar_file(path: &Path, limits: &LoadLimits) -> Option<Result<ScalarField, FormatError>> {
    let text = path.to_string_lossy();
    if text.starts_with("builtin:phantom") {
        return Some(match phantom::parse_builtin_phantom(&text) {
            Some(n) => Ok(phantom::phantom(n)),
            None => Err(header_err(path, format!("not a built-in volume; use builtin:phantom<N> with N in 1..={}", phantom::MAX_N))),
        });
    }
    if text.starts_with("builtin:") {
        return None;
    }
    if path.is_dir() {
        // A folder of DICOM files, read through the DICOMDIR at its top when it holds one.
        return Some(dicom::load(path, limits));
    }
    if path.file_name().is_some_and(dicom::dicomdir::is_dicomdir_name) {
        // A DICOMDIR (any case) is DICOM whatever its bytes say: its errors are the DICOMDIR's.
        return Some(dicom::load_dicomdir(path, limits));
    }
    let name = path.file_name()?.to_string_lossy().to_ascii_lowercase();
    let result = match FileFormat::of(&name) {
        Some(FileFormat::Nifti) => nifti::load(path, limits),
        Some(FileFormat::Nrrd) => nrrd::load(path, limits),
        Some(FileFormat::MetaImage) => metaimage::load(path, limits),
        Some(FileFormat::Mgh) => mgh::load(path, limits),
        Some(FileFormat::Raw) => {
            let (dims, ty) = raw::dims_and_type_from_name(&name)?;
            raw::load(path, dims, ty, limits)
        }
        None if dicom::is_dicom_file(path) => dicom::load_series_of(path, limits),
        None => return None,
    };
    Some(result.map_err(|e| named_by(e, path)))
}

/// The file formats a file's name says (DICOM files and folders are told by
/// their contents).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileFormat {
    /// `.nii`, `.nii.gz`, `.hdr`, `.hdr.gz`.
    Nifti,
    /// `.nrrd`, `.nhdr`.
    Nrrd,
    /// `.mha`, `.mhd`.
    MetaImage,
    /// `.mgh`, `.mgz`, `.mgh.gz`.
    Mgh,
    /// `.raw` (dims and type in the name).
    Raw,
}

impl FileFormat {
    /// The format of a file named `lower_name` (lower-cased: case does not
    /// matter, `CT_64X64X32_INT16.RAW` too).
    pub fn of(lower_name: &str) -> Option<Self> {
        let ends = |s: &str| lower_name.ends_with(s);
        Some(if ends(".nii") || ends(".nii.gz") || ends(".hdr") || ends(".hdr.gz") {
            FileFormat::Nifti
        } else if ends(".nrrd") || ends(".nhdr") {
            FileFormat::Nrrd
        } else if ends(".mha") || ends(".mhd") {
            FileFormat::MetaImage
        } else if ends(".mgh") || ends(".mgz") || ends(".mgh.gz") {
            FileFormat::Mgh
        } else if ends(".raw") {
            FileFormat::Raw
        } else {
            return None;
        })
    }
}

/// An error about a detached data file (`.raw` of a `.mhd`, slices of a `.nhdr`, `.img` of a
/// `.hdr`) also names the header that was opened.
fn named_by(e: FormatError, header: &Path) -> FormatError {
    let shown = header.display().to_string();
    let msg = e.to_string();
    if msg.contains(&shown) {
        return e;
    }
    FormatError::DataFile { msg, header: header.to_owned() }
}

/// The header's dims checked: each >= 1 and <= `max_dim`, product <= `max_voxels`.
pub fn check_dims(path: &Path, dims: [u64; 3], limits: &LoadLimits) -> Result<[u32; 3], FormatError> {
    match dims_problem(dims, limits) {
        Some(why) => Err(FormatError::Dims { path: path.to_owned(), dims, why }),
        None => Ok(dims.map(|d| d as u32)),
    }
}

/// What is wrong with `dims` against `limits`, if anything.
pub fn dims_problem(dims: [u64; 3], limits: &LoadLimits) -> Option<String> {
    if dims.contains(&0) {
        return Some("each must be >= 1".into());
    }
    let count = dims.iter().fold(1u128, |a, &d| a.saturating_mul(d as u128));
    if dims.iter().any(|&d| d > limits.max_dim as u64) {
        return Some(format!("{count} voxels; each dim must be <= {} (the load limit max_dim)", limits.max_dim));
    }
    if count > limits.max_voxels as u128 {
        return Some(format!("{count} voxels; at most {} voxels are accepted (the load limit max_voxels)", limits.max_voxels));
    }
    None
}

/// The frame count of a 4D file checked: >= 1, and all frames together within `max_voxels`
/// (the spatial `dims` were checked by [`check_dims`]).
pub fn check_frames(path: &Path, dims: [u32; 3], frames: u64, limits: &LoadLimits) -> Result<u32, FormatError> {
    let voxels = dims.iter().fold(frames as u128, |a, &d| a.saturating_mul(d as u128));
    let why = if frames == 0 {
        "a frame count of 0 (expected 1 or more)".to_string()
    } else if voxels > limits.max_voxels as u128 || frames > u32::MAX as u64 {
        format!(
            "{frames} frames of {dims:?} are {voxels} voxels; at most {} voxels are accepted (the load limit max_voxels)",
            limits.max_voxels
        )
    } else {
        return Ok(frames as u32);
    };
    Err(header_err(path, why))
}

/// Voxels of `dims` (already checked) times the element size, checked.
pub(crate) fn byte_count(path: &Path, dims: [u32; 3], ty: ScalarType) -> Result<u64, FormatError> {
    dims.iter()
        .try_fold(ty.size() as u64, |a, &d| a.checked_mul(d as u64))
        .ok_or_else(|| header_err(path, format!("dims {dims:?} of {ty} overflow a 64-bit byte count")))
}

/// Elements a decoding or checking task works on at a time: large enough
/// that rayon's per-task cost vanishes, small enough to share two cores.
const VALUE_CHUNK: usize = 1 << 16;

/// Converts the raw bytes (a whole number of frames of `dims` elements of `ty`) to data values,
/// refusing NaN/inf.
pub(crate) fn decode_values(
    path: &Path,
    bytes: &[u8],
    dims: [u32; 3],
    ty: ScalarType,
    big_endian: bool,
    slope: f64,
    intercept: f64,
) -> Result<Vec<f32>, FormatError> {
    let size = ty.size();
    debug_assert!((bytes.len() as u64).is_multiple_of(dims.iter().map(|&d| d as u64).product::<u64>() * size as u64));
    let scale = (slope != 1.0 || intercept != 0.0).then_some((slope, intercept));
    let mut values = vec![0f32; bytes.len() / size];
    values
        .par_chunks_mut(VALUE_CHUNK)
        .zip(bytes.par_chunks(VALUE_CHUNK * size))
        .for_each(|(out, b)| decode_into(ty, b, big_endian, scale, out));
    // Integers convert to finite values; only floats, or a scale that overflows f32, can hold
    // inf (or NaN, which the load makes 0: read_nan_as_zero).
    if matches!(ty, ScalarType::F32 | ScalarType::F64) || scale.is_some() {
        refuse_infinite(path, &values, dims)?;
    }
    Ok(values)
}

/// [`decode_values`] for a whole volume: 8- and 16-bit integers with slope 1
/// and a whole intercept (NIfTI's common case; the other formats have
/// neither) as u16 codes over the smallest value, with no f32 copy of the
/// volume; other data as f32.
pub(crate) fn decode_scalar(
    path: &Path,
    bytes: &[u8],
    dims: [u32; 3],
    ty: ScalarType,
    big_endian: bool,
    slope: f64,
    intercept: f64,
) -> Result<crate::volume::ScalarValues, FormatError> {
    if let Some(codes) = (slope == 1.0 && intercept.fract() == 0.0).then(|| decode_codes(bytes, ty, big_endian, intercept)).flatten() {
        return Ok(crate::volume::ScalarValues::Codes(codes));
    }
    decode_values(path, bytes, dims, ty, big_endian, slope, intercept).map(crate::volume::ScalarValues::F32)
}

/// Elements of an 8- or 16-bit integer `ty` as codes over their smallest
/// value plus `intercept`, when every value `raw + intercept` is a whole
/// number an f32 holds exactly (|v| <= 2^24): then `base + code` is the f32
/// [`decode_into`] gives. `None` for other types or values.
fn decode_codes(bytes: &[u8], ty: ScalarType, big_endian: bool, intercept: f64) -> Option<crate::volume::Codes> {
    // One loop per type and byte order, its element conversion inlined (a
    // function pointer chosen at run time is called per element and does not
    // vectorise).
    macro_rules! typed {
        ($t:ty, $from:path) => {{
            const N: usize = std::mem::size_of::<$t>();
            let raw = |c: &[u8]| $from(c.try_into().expect("N bytes")) as i32;
            let (lo, hi) = bytes
                .par_chunks(VALUE_CHUNK * N)
                .map(|b| b.chunks_exact(N).fold((i32::MAX, i32::MIN), |(lo, hi), c| (lo.min(raw(c)), hi.max(raw(c)))))
                .reduce(|| (i32::MAX, i32::MIN), |a, b| (a.0.min(b.0), a.1.max(b.1)));
            if lo > hi || !whole_f32(lo, intercept) || !whole_f32(hi, intercept) {
                return None;
            }
            let mut codes = vec![0u16; bytes.len() / N];
            codes.par_chunks_mut(VALUE_CHUNK).zip(bytes.par_chunks(VALUE_CHUNK * N)).for_each(|(out, b)| {
                out.iter_mut().zip(b.chunks_exact(N)).for_each(|(o, c)| *o = (raw(c) - lo) as u16);
            });
            Some(crate::volume::Codes { base: (lo as f64 + intercept) as f32, codes })
        }};
    }
    match (ty, big_endian) {
        (ScalarType::U8, _) => typed!(u8, u8::from_le_bytes),
        (ScalarType::I8, _) => typed!(i8, i8::from_le_bytes),
        (ScalarType::U16, false) => typed!(u16, u16::from_le_bytes),
        (ScalarType::U16, true) => typed!(u16, u16::from_be_bytes),
        (ScalarType::I16, false) => typed!(i16, i16::from_le_bytes),
        (ScalarType::I16, true) => typed!(i16, i16::from_be_bytes),
        _ => None,
    }
}

/// Whether the value `raw + intercept` is a whole number an f32 holds exactly.
fn whole_f32(raw: i32, intercept: f64) -> bool {
    (raw as f64 + intercept).abs() <= (1u32 << 24) as f64
}

/// Bytes a reading task of [`load_plain`] reads at a time: a cancel is seen
/// within one, and its values are still in the cache for their range.
const READ_CHUNK: usize = 4 << 20;

/// The values of `len` bytes at `offset` of the uncompressed `data` file (sizes already checked),
/// decoded as [`decode_scalar`] does (`path` names the file in errors). 16-bit integers with
/// slope 1 and a whole intercept are read straight into the codes' buffer by all cores, each
/// chunk's range taken while it is in the cache, and turned into codes in place: one buffer, and
/// no copy of the bytes.
#[allow(clippy::too_many_arguments)]
pub(crate) fn load_plain(
    path: &Path,
    data: &Path,
    offset: u64,
    len: u64,
    dims: [u32; 3],
    ty: ScalarType,
    big_endian: bool,
    (slope, intercept): (f64, f64),
) -> Result<crate::volume::ScalarValues, FormatError> {
    if matches!(ty, ScalarType::U16 | ScalarType::I16) && slope == 1.0 && intercept.fract() == 0.0 {
        let mut elements = vec![0u16; (len / 2) as usize];
        let (lo, hi) = read_u16_range(data, offset, &mut elements, ty == ScalarType::I16, big_endian)?;
        if lo <= hi && whole_f32(lo, intercept) && whole_f32(hi, intercept) {
            codes_in_place(&mut elements, lo, big_endian);
            let base = (lo as f64 + intercept) as f32;
            return Ok(crate::volume::ScalarValues::Codes(crate::volume::Codes { base, codes: elements }));
        }
        // An intercept too large for f32 to hold the values exactly: f32 values, as decode_scalar.
        return decode_values(path, bytemuck::cast_slice(&elements), dims, ty, big_endian, slope, intercept)
            .map(crate::volume::ScalarValues::F32);
    }
    let mut bytes = Vec::with_capacity(len as usize);
    read_at(data, offset, len, &mut bytes)?;
    decode_scalar(path, &bytes, dims, ty, big_endian, slope, intercept)
}

/// Reads `out.len()` 16-bit elements at `offset` of `path` into `out` (as stored), in
/// [`READ_CHUNK`] pieces on all cores (counted into the load's progress, stopping when it is
/// cancelled), and returns the smallest and largest element as `signed` or unsigned integers in
/// the given byte order (`(i32::MAX, i32::MIN)` when empty).
#[cfg(unix)]
fn read_u16_range(path: &Path, offset: u64, out: &mut [u16], signed: bool, big_endian: bool) -> Result<(i32, i32), FormatError> {
    use std::os::unix::fs::FileExt;
    let file = std::fs::File::open(path).map_err(io_err(path))?;
    let progress = crate::volume::progress::current();
    let expected = 2 * out.len() as u64;
    let shrank = |e: std::io::Error| match e.kind() {
        std::io::ErrorKind::UnexpectedEof => FormatError::Size {
            path: path.to_owned(),
            actual: file.metadata().map_or(0, |m| m.len().saturating_sub(offset)),
            expected,
            what: "the file shrank while read".into(),
        },
        _ => io_err(path)(e),
    };
    out.par_chunks_mut(READ_CHUNK / 2)
        .enumerate()
        .map(|(k, chunk)| {
            if progress.as_ref().is_some_and(|p| p.is_cancelled()) {
                return Err(io_err(path)(std::io::Error::other(crate::volume::progress::CANCELLED)));
            }
            let bytes: &mut [u8] = bytemuck::cast_slice_mut(chunk);
            file.read_exact_at(bytes, offset + (k * READ_CHUNK) as u64).map_err(shrank)?;
            if let Some(p) = &progress {
                p.advance(bytes.len() as u64);
            }
            Ok(u16_range(chunk, signed, big_endian))
        })
        .try_reduce(|| (i32::MAX, i32::MIN), |a, b| Ok((a.0.min(b.0), a.1.max(b.1))))
}

#[cfg(not(unix))]
fn read_u16_range(path: &Path, offset: u64, out: &mut [u16], signed: bool, big_endian: bool) -> Result<(i32, i32), FormatError> {
    let mut bytes = Vec::with_capacity(2 * out.len());
    read_at(path, offset, 2 * out.len() as u64, &mut bytes)?;
    bytemuck::cast_slice_mut::<u16, u8>(out).copy_from_slice(&bytes);
    Ok(u16_range(out, signed, big_endian))
}

/// The smallest and largest of 16-bit elements as stored (`(i32::MAX, i32::MIN)` when empty).
fn u16_range(stored: &[u16], signed: bool, big_endian: bool) -> (i32, i32) {
    macro_rules! fold {
        ($value:expr) => {
            stored.iter().fold((i32::MAX, i32::MIN), |(lo, hi), &c| {
                let v = $value(c) as i32;
                (lo.min(v), hi.max(v))
            })
        };
    }
    // u16::from_le / from_be turn the element as stored into its value on any host.
    match (signed, big_endian) {
        (false, false) => fold!(u16::from_le),
        (false, true) => fold!(u16::from_be),
        (true, false) => fold!(|c| u16::from_le(c) as i16),
        (true, true) => fold!(|c| u16::from_be(c) as i16),
    }
}

/// Stored 16-bit elements turned into codes over `lo` (their smallest value, as [`u16_range`]
/// gives it), in place: `value - lo` in 16 bits is the value's bits minus `lo`'s, wrapping.
fn codes_in_place(stored: &mut [u16], lo: i32, big_endian: bool) {
    let lo = lo as u16;
    stored.par_chunks_mut(VALUE_CHUNK).for_each(|c| {
        if big_endian {
            c.iter_mut().for_each(|v| *v = u16::from_be(*v).wrapping_sub(lo));
        } else {
            c.iter_mut().for_each(|v| *v = u16::from_le(*v).wrapping_sub(lo));
        }
    });
}

/// Decodes `bytes` (elements of `ty`) into `out`, one loop per type and byte order, scaled by
/// `(slope, intercept)` in f64 when given.
fn decode_into(ty: ScalarType, bytes: &[u8], big_endian: bool, scale: Option<(f64, f64)>, out: &mut [f32]) {
    macro_rules! typed {
        ($t:ty) => {{
            const N: usize = std::mem::size_of::<$t>();
            // One loop per byte order: a function pointer chosen at run time is called per
            // element and does not vectorise.
            macro_rules! each {
                ($from:expr) => {{
                    let elements = bytes.chunks_exact(N).map(|c| $from(c.try_into().expect("N bytes")));
                    match scale {
                        // An integer converts to f32 directly as it would through f64 (exact in
                        // f64, then rounded once).
                        None => out.iter_mut().zip(elements).for_each(|(o, v)| *o = v as f32),
                        Some((slope, intercept)) => {
                            out.iter_mut().zip(elements).for_each(|(o, v)| *o = (v as f64 * slope + intercept) as f32)
                        }
                    }
                }};
            }
            if big_endian { each!(<$t>::from_be_bytes) } else { each!(<$t>::from_le_bytes) }
        }};
    }
    match ty {
        ScalarType::U8 => typed!(u8),
        ScalarType::I8 => typed!(i8),
        ScalarType::U16 => typed!(u16),
        ScalarType::I16 => typed!(i16),
        ScalarType::U32 => typed!(u32),
        ScalarType::I32 => typed!(i32),
        ScalarType::F32 => typed!(f32),
        ScalarType::F64 => typed!(f64),
    }
}

/// An error naming the first infinite value, if any (and its frame, past
/// the first). NaN passes: [`read_nan_as_zero`] makes it 0.
pub(crate) fn refuse_infinite(path: &Path, values: &[f32], dims: [u32; 3]) -> Result<(), FormatError> {
    let first_bad = values
        .par_chunks(VALUE_CHUNK)
        .position_first(|c| c.iter().any(|v| v.is_infinite()))
        .and_then(|chunk| values[chunk * VALUE_CHUNK..].iter().position(|v| v.is_infinite()).map(|i| chunk * VALUE_CHUNK + i));
    if let Some(i) = first_bad {
        let (index, xyz, frame) = voxel_position(i, dims);
        return Err(FormatError::Infinite { path: path.to_owned(), index, xyz, frame, value: values[i] });
    }
    Ok(())
}

/// Index `i` of a field's values as a message names it: the index, (x, y,
/// z) and ", frame k" past the first frame.
fn voxel_position(i: usize, dims: [u32; 3]) -> (u64, [u64; 3], String) {
    let (nx, ny, nz) = (dims[0] as u64, dims[1] as u64, dims[2] as u64);
    let index = i as u64;
    let xyz = [index % nx, (index / nx) % ny, (index / (nx * ny)) % nz];
    let frame = index / (nx * ny * nz);
    let frame = if frame > 0 { format!(", frame {frame}") } else { String::new() };
    (index, xyz, frame)
}

/// NaN voxels, which hold no value (nibabel's resampling leaves NaN
/// outside the field it resamples, SPM outside its mask): each is made 0,
/// as AFNI reads them and as resamplers fill where there is no data. The
/// count and the first one's position, for a note; `None` when there is
/// none.
pub(crate) fn read_nan_as_zero(values: &mut [f32]) -> Option<(u64, usize)> {
    let first = values.par_chunks(VALUE_CHUNK).position_first(|c| c.iter().any(|v| v.is_nan()))?;
    let first = first * VALUE_CHUNK + values[first * VALUE_CHUNK..].iter().position(|v| v.is_nan())?;
    let count = values[first..]
        .par_chunks_mut(VALUE_CHUNK)
        .map(|c| {
            let mut n = 0u64;
            for v in c.iter_mut().filter(|v| v.is_nan()) {
                *v = 0.0;
                n += 1;
            }
            n
        })
        .sum();
    Some((count, first))
}

/// [`read_nan_as_zero`] on a loaded field, with its note.
fn note_nan(mut field: ScalarField) -> ScalarField {
    let nan = field.values.f32_mut().and_then(|v| read_nan_as_zero(v));
    if let Some((count, first)) = nan {
        let (_, [x, y, z], frame) = voxel_position(first, field.dims);
        let voxels = if count == 1 { "voxel" } else { "voxels" };
        field.notes.push(format!("{count} NaN {voxels} (the first at x {x}, y {y}, z {z}{frame}) read as 0: NaN holds no value"));
    }
    field
}

/// Real size of a file, or an error naming it ("No such file" for a missing detached data file).
/// Only regular files: a folder, device or pipe (`/dev/zero`, `/dev/stdin`) named as a data
/// file would read forever or fail half-way.
pub(crate) fn file_len(path: &Path) -> Result<u64, FormatError> {
    let meta = std::fs::metadata(path).map_err(io_err(path))?;
    if !meta.is_file() {
        return Err(header_err(path, "is not a regular file (a folder, device or pipe); expected a data file"));
    }
    Ok(meta.len())
}

/// Deflate expands at most ~1032:1; a compressed file this much smaller than what it should
/// decompress to is refused before it is decompressed.
pub(crate) fn check_inflatable(path: &Path, compressed: u64, expected: u64) -> Result<(), FormatError> {
    if expected > compressed.saturating_mul(1100).saturating_add(4096) {
        return Err(FormatError::Compressed {
            path: path.to_owned(),
            msg: format!("{compressed} compressed bytes cannot hold the {expected} bytes the header says"),
        });
    }
    Ok(())
}

/// Reads exactly `expected` bytes from a decompressing reader, through `take(expected + 1)` so a
/// longer stream (a decompression bomb) stops there; a shorter, corrupt or longer stream is an
/// error naming `path`. With `more_allowed` the stream may go on after `expected` bytes (the
/// other volumes of a 4D file).
pub(crate) fn read_decompressed(
    path: &Path,
    what: &str,
    reader: impl Read,
    expected: u64,
    more_allowed: bool,
) -> Result<Vec<u8>, FormatError> {
    let limit = if more_allowed { expected } else { expected.saturating_add(1) };
    let mut out = Vec::new();
    let err = |msg: String| FormatError::Compressed { path: path.to_owned(), msg };
    crate::volume::progress::ProgressRead::new(reader)
        .take(limit)
        .read_to_end(&mut out)
        .map_err(|e| err(format!("corrupt {what} stream after {} bytes: {}", out.len(), one_line(&e.to_string()))))?;
    let got = out.len() as u64;
    if got < expected {
        return Err(err(format!("the {what} stream ends after {got} bytes; the header says {expected} bytes")));
    }
    if got > expected {
        return Err(err(format!("the {what} stream holds more than the {expected} bytes the header says")));
    }
    Ok(out)
}

/// Reads and drops the first `n` bytes of a decompressing `reader` (the
/// header or the frames before the values wanted); a stream that is corrupt
/// or ends first is an error naming `path`, `what` the stream is and `before`
/// what it ends ("vox_offset 352").
pub(crate) fn skip_decompressed(path: &Path, what: &str, reader: &mut impl Read, n: u64, before: &str) -> Result<(), FormatError> {
    let err = |msg: String| FormatError::Compressed { path: path.to_owned(), msg };
    let skipped = std::io::copy(&mut reader.take(n), &mut std::io::sink()).map_err(|e| err(format!("corrupt {what} stream: {e}")))?;
    if skipped != n {
        return Err(err(format!("the {what} stream ends at {skipped} bytes, before {before}")));
    }
    Ok(())
}

/// Reads `len` bytes at `offset` of `path` into a new buffer (sizes already checked).
pub(crate) fn read_at(path: &Path, offset: u64, len: u64, out: &mut Vec<u8>) -> Result<(), FormatError> {
    use std::io::{Seek, SeekFrom};
    let mut f = std::fs::File::open(path).map_err(io_err(path))?;
    f.seek(SeekFrom::Start(offset)).map_err(io_err(path))?;
    let start = out.len();
    let n = crate::volume::progress::ProgressRead::new(f).take(len).read_to_end(out).map_err(io_err(path))?;
    if (n as u64) != len {
        out.truncate(start);
        return Err(FormatError::Size {
            path: path.to_owned(),
            actual: n as u64,
            expected: len,
            what: "the file shrank while read".into(),
        });
    }
    Ok(())
}

/// A spacing value: positive and finite, else 1 with a note.
pub(crate) fn sanitize_spacing(raw: [f64; 3], source: &str, notes: &mut Vec<String>) -> [f32; 3] {
    let mut bad = Vec::new();
    let s = std::array::from_fn(|i| {
        let v = raw[i] as f32;
        if v.is_finite() && v > 0.0 {
            v
        } else {
            bad.push(format!("{}", raw[i]));
            1.0
        }
    });
    if !bad.is_empty() {
        notes.push(format!("{source} gives no usable spacing on some axes ({}): 1 used there", bad.join(", ")));
    }
    s
}

#[cfg(test)]
pub(crate) mod test_util {
    use std::io::Write;
    use std::path::PathBuf;

    /// Writes `bytes` to `name` in `dir` and returns its path.
    pub fn write_in(dir: &std::path::Path, name: &str, bytes: &[u8]) -> PathBuf {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }

    /// `bytes` as a gzip stream (NIfTI `.nii.gz`, NRRD `encoding: gzip`).
    pub fn gz(bytes: &[u8]) -> Vec<u8> {
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        e.write_all(bytes).unwrap();
        e.finish().unwrap()
    }

    /// `bytes` as a zlib stream (MetaImage `CompressedData`).
    pub fn zlib(bytes: &[u8]) -> Vec<u8> {
        let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        e.write_all(bytes).unwrap();
        e.finish().unwrap()
    }

    pub fn data(rel: &str) -> PathBuf {
        crate::repo_path("data").join(rel)
    }

    /// A type, its values' bytes little- and big-endian, and the `f32` each must load as.
    pub type IntegerCase = (super::ScalarType, Vec<u8>, Vec<u8>, Vec<f32>);

    /// Values of the 8- and 32-bit integer types as written to a file (little- and big-endian)
    /// and the `f32` each must load as, written out by hand: past 2^24 an int32 or uint32 rounds
    /// to the nearest `f32`, ties to even (2^24 + 1 -> 2^24, 2^24 + 3 -> 2^24 + 4).
    /// Eight values each, for dims 2 x 2 x 2.
    pub fn integer_cases() -> Vec<IntegerCase> {
        use super::ScalarType;
        let i8s = [-128i8, -1, 0, 1, 127, -100, 64, -2];
        let i32s = [i32::MIN, -16_777_217, 16_777_217, 16_777_218, 16_777_219, 123_456_789, i32::MAX, -5];
        let u32s = [0u32, u32::MAX, 16_777_217, 4_294_967_040, 4_294_967_167, 3_000_000_001, 7, 2_147_483_649];
        vec![
            (
                ScalarType::I8,
                i8s.iter().flat_map(|v| v.to_le_bytes()).collect(),
                i8s.iter().flat_map(|v| v.to_be_bytes()).collect(),
                vec![-128.0, -1.0, 0.0, 1.0, 127.0, -100.0, 64.0, -2.0],
            ),
            (
                ScalarType::I32,
                i32s.iter().flat_map(|v| v.to_le_bytes()).collect(),
                i32s.iter().flat_map(|v| v.to_be_bytes()).collect(),
                vec![-2147483648.0, -16777216.0, 16777216.0, 16777218.0, 16777220.0, 123456792.0, 2147483648.0, -5.0],
            ),
            (
                ScalarType::U32,
                u32s.iter().flat_map(|v| v.to_le_bytes()).collect(),
                u32s.iter().flat_map(|v| v.to_be_bytes()).collect(),
                vec![0.0, 4294967296.0, 16777216.0, 4294967040.0, 4294967040.0, 3000000000.0, 7.0, 2147483648.0],
            ),
        ]
    }

    /// The error message, checked to be one line that names `name`.
    pub fn err_names(r: Result<super::ScalarField, super::FormatError>, name: &str) -> String {
        let msg = match r {
            Ok(f) => panic!("expected an error naming {name}, got a volume {:?}", f.dims),
            Err(e) => e.to_string(),
        };
        assert!(msg.contains(name), "{msg}");
        assert!(!msg.contains('\n'), "{msg}");
        msg
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dims_are_checked_against_the_limits() {
        let p = Path::new("x.nrrd");
        let l = LoadLimits::default();
        assert_eq!(check_dims(p, [2, 3, 4], &l).unwrap(), [2, 3, 4]);
        assert!(check_dims(p, [0, 3, 4], &l).unwrap_err().to_string().contains("x.nrrd"));
        assert!(check_dims(p, [4097, 1, 1], &l).is_err());
        assert!(check_dims(p, [4096, 4096, 4096], &l).is_err());
        assert!(check_dims(p, [u64::MAX, u64::MAX, 2], &LoadLimits { max_voxels: u64::MAX, max_dim: u32::MAX }).is_err());
        assert_eq!(byte_count(p, [1024, 1024, 1024], ScalarType::F64).unwrap(), 8 << 30);
        // Frames count into max_voxels.
        assert_eq!(check_frames(p, [2, 3, 4], 5, &l).unwrap(), 5);
        assert!(check_frames(p, [2, 3, 4], 0, &l).unwrap_err().to_string().contains("x.nrrd: a frame count of 0"));
        let msg = check_frames(p, [1024, 1024, 512], 3, &l).unwrap_err().to_string();
        assert!(msg.contains("3 frames of [1024, 1024, 512] are 1610612736 voxels"), "{msg}");
        assert!(check_frames(p, [1, 1, 1], u64::MAX, &LoadLimits { max_voxels: u64::MAX, max_dim: 4096 }).is_err());
    }

    #[test]
    fn decode_both_byte_orders_and_refuse_inf() {
        let p = Path::new("v.raw");
        let le: Vec<u8> = [1i16, -2, 300].iter().flat_map(|v| v.to_le_bytes()).collect();
        let be: Vec<u8> = [1i16, -2, 300].iter().flat_map(|v| v.to_be_bytes()).collect();
        assert_eq!(decode_values(p, &le, [3, 1, 1], ScalarType::I16, false, 1.0, 0.0).unwrap(), [1.0, -2.0, 300.0]);
        assert_eq!(decode_values(p, &be, [3, 1, 1], ScalarType::I16, true, 2.0, 1.0).unwrap(), [3.0, -3.0, 601.0]);
        let f: Vec<u8> = [0.5f32, f32::NEG_INFINITY, 1.0, 2.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let msg = decode_values(p, &f, [2, 2, 1], ScalarType::F32, false, 1.0, 0.0).unwrap_err().to_string();
        assert!(msg.contains("v.raw") && msg.contains("voxel 1 (x 1, y 0, z 0)") && msg.contains("-inf"), "{msg}");
        // A slope that overflows f32 is refused too.
        let d: Vec<u8> = 1e300f64.to_le_bytes().to_vec();
        assert!(decode_values(p, &d, [1, 1, 1], ScalarType::F64, false, 1.0, 0.0).is_err());
    }

    /// 16-bit files read straight into codes ([`load_plain`]) give what decoding their bytes
    /// gives, over two read pieces (the second short), both byte orders, with an intercept
    /// and with one too large for codes; a file shorter than its header says is an error naming it.
    #[test]
    fn sixteen_bit_reads_equal_the_byte_decode() {
        let dir = tempfile::tempdir().unwrap();
        let n = READ_CHUNK + READ_CHUNK / 2 + 3;
        let raw: Vec<u16> = (0..n).map(|i| ((i as u64).wrapping_mul(2654435761) >> 9) as u16 % 40000).collect();
        let header = 352;
        for ty in [ScalarType::I16, ScalarType::U16] {
            for big_endian in [false, true] {
                let mut bytes = vec![7u8; header];
                bytes.extend(raw.iter().flat_map(|v| if big_endian { v.to_be_bytes() } else { v.to_le_bytes() }));
                let path = test_util::write_in(dir.path(), "v.nii", &bytes);
                for intercept in [0.0, -1024.0, 3e7] {
                    let (len, dims) = (2 * n as u64, [n as u32, 1, 1]);
                    let read = load_plain(&path, &path, header as u64, len, dims, ty, big_endian, (1.0, intercept)).unwrap();
                    let want = decode_scalar(&path, &bytes[header..], dims, ty, big_endian, 1.0, intercept).unwrap();
                    let case = format!("{ty} big-endian {big_endian} intercept {intercept}");
                    assert_eq!(read.as_ref().is_compact(), want.as_ref().is_compact(), "{case}");
                    assert_eq!(read.as_ref().is_compact(), intercept != 3e7, "{case}");
                    if let (crate::volume::ScalarValues::Codes(r), crate::volume::ScalarValues::Codes(w)) = (&read, &want) {
                        assert_eq!((r.base, &r.codes), (w.base, &w.codes), "{case}");
                    }
                    assert_eq!(read.as_ref().to_vec(), want.as_ref().to_vec(), "{case}");
                }
                let err = load_plain(&path, &path, header as u64 + 2, 2 * n as u64, [n as u32, 1, 1], ty, big_endian, (1.0, 0.0));
                let Err(e) = err else { panic!("a file shorter than the header says was read") };
                let msg = e.to_string();
                assert!(msg.contains("v.nii"), "{msg}");
            }
        }
    }

    #[test]
    fn not_ours_is_none() {
        let l = LoadLimits::default();
        assert!(load_scalar(Path::new("data/house64"), &l).is_none());
        assert!(load_scalar(Path::new("a_64x64x32_rgba8.raw"), &l).is_none());
        assert!(load_scalar(Path::new("builtin:house64"), &l).is_none());
        assert!(load_scalar(Path::new("picture.png"), &l).is_none());
        assert_eq!(load_scalar(Path::new("builtin:phantom8"), &l).unwrap().unwrap().dims, [8, 8, 8]);
        let msg = load_scalar(Path::new("builtin:phantom0"), &l).unwrap().unwrap_err().to_string();
        assert!(msg.contains("builtin:phantom0") && msg.contains("builtin:phantom<N>"), "{msg}");
    }
}
