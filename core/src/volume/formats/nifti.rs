//! NIfTI-1 and NIfTI-2: `.nii`, `.nii.gz`, `.hdr` + `.img` (or `.hdr.gz` / `.img.gz`), either
//! byte order.
//!
//! The 348-byte NIfTI-1 header is parsed by the `nifti` crate (which detects the byte order from
//! `dim[0]`); the 540-byte NIfTI-2 header (magic `n+2`/`ni2` then `\0\r\n\x1a\n`, int64 dims
//! and vox_offset, float64 pixdim and scl_slope/scl_inter) is parsed here, its byte order taken
//! from `sizeof_hdr`. The data is read here, because the crate's readers allocate the header's
//! full size before they know whether the file holds it. `scl_slope`/`scl_inter` are applied when
//! the slope is neither 0 nor NaN, `pixdim[1..3]` are the spacing. A 4D file (`dim[4] > 1`) opens
//! all its frames (SPEC §8 "Time"): `values` holds them one after another and
//! [`ScalarField::frames`] counts them; of a 5D..7D file the frames of its first volume beyond the
//! fourth dimension are opened, saying so in the notes.
//! The orientation (for display, issue 25) is the sform when `sform_code > 0`, else the qform
//! when `qform_code > 0`, else none; RAS, flipped to LPS.
//! Supported datatypes: uint8, int8, uint16, int16, uint32, int32, float32, float64.

use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use flate2::read::GzDecoder;

use crate::volume::orientation::Orientation;

use super::layout::{DataLayout, Stored};
use super::{
    FieldExtras, FormatError, LoadLimits, ScalarField, ScalarType, byte_count, check_dims, check_frames, check_inflatable, decode_scalar,
    file_len, header_err, io_err, load_plain, read_decompressed, sanitize_spacing,
};

const HEADER_LEN: usize = 348;
const HEADER2_LEN: usize = 540;

fn scalar_type(datatype: i16) -> Option<ScalarType> {
    Some(match datatype {
        2 => ScalarType::U8,
        4 => ScalarType::I16,
        8 => ScalarType::I32,
        16 => ScalarType::F32,
        64 => ScalarType::F64,
        256 => ScalarType::I8,
        512 => ScalarType::U16,
        768 => ScalarType::U32,
        _ => return None,
    })
}

/// A gzip stream: a `.gz` name (whose content must then be gzip), or a file
/// that starts with gzip's magic bytes (a gzipped file named `.nii`).
fn is_gz(path: &Path) -> bool {
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("gz")) {
        return true;
    }
    let mut magic = [0u8; 2];
    std::fs::File::open(path).and_then(|mut f| f.read_exact(&mut magic)).is_ok_and(|()| magic == [0x1f, 0x8b])
}

fn open(path: &Path) -> Result<Box<dyn Read>, FormatError> {
    let f = BufReader::new(std::fs::File::open(path).map_err(io_err(path))?);
    Ok(if is_gz(path) { Box::new(GzDecoder::new(f)) } else { Box::new(f) })
}

/// The `.img` beside a `.hdr` (`.img.gz` beside `.hdr.gz`, or when only that exists).
fn image_file(hdr: &Path) -> PathBuf {
    let name = hdr.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let lower = name.to_ascii_lowercase();
    let stem_len = if lower.ends_with(".hdr.gz") { name.len() - 7 } else { name.len().saturating_sub(4) };
    let stem = &name[..stem_len];
    let upper = name[stem_len..].starts_with(".HDR");
    let img = if upper { "IMG" } else { "img" };
    let plain = hdr.with_file_name(format!("{stem}.{img}"));
    let gz = hdr.with_file_name(format!("{stem}.{img}.gz"));
    if lower.ends_with(".gz") || (!plain.exists() && gz.exists()) { gz } else { plain }
}

/// What the loader needs of a NIfTI-1 or NIfTI-2 header, in the widths of NIfTI-2.
struct Header {
    version: u8,
    big_endian: bool,
    /// `ni1`/`ni2`: the data is in a separate `.img`.
    pair: bool,
    /// dim[0]: 1 to 7.
    ndim: usize,
    /// dim[1..=ndim] (1 beyond), each >= 1.
    dim: [i64; 8],
    datatype: i16,
    bitpix: i16,
    pixdim: [f64; 8],
    vox_offset: f64,
    slope: f64,
    inter: f64,
    qform_code: i32,
    sform_code: i32,
    /// quatern_b, c, d.
    quatern: [f64; 3],
    /// srow_x, srow_y, srow_z: the sform's rows (RAS).
    srow: [[f64; 4]; 3],
}

/// The NIfTI-1 header (`raw` holds its 348 bytes), parsed by the `nifti` crate.
fn header_1(path: &Path, raw: &[u8], stored_little: bool) -> Result<Header, FormatError> {
    let h = ::nifti::NiftiHeader::from_reader(raw)
        .map_err(|e| header_err(path, format!("not a NIfTI-1 file ({e}); expected the magic \"n+1\" or \"ni1\"")))?;
    let big_endian = h.endianness == ::nifti::Endianness::Big;
    // The nifti crate takes the byte order from dim[0]; sizeof_hdr says it too.
    // Where they disagree dim[0] is out of range, and is reported as stored.
    let dim0 = if stored_little { i16::from_le_bytes([raw[40], raw[41]]) } else { i16::from_be_bytes([raw[40], raw[41]]) };
    if !(1..=7).contains(&dim0) || big_endian == stored_little {
        return Err(header_err(path, format!("dim[0] is {dim0} (expected 1 to 7 dimensions)")));
    }
    Ok(Header {
        version: 1,
        big_endian,
        pair: &h.magic == b"ni1\0",
        ndim: dim0 as usize,
        // dim[] is int16 in NIfTI-1.
        dim: h.dim.map(|d| d as i16 as i64),
        datatype: h.datatype,
        bitpix: h.bitpix,
        pixdim: h.pixdim.map(|p| p as f64),
        vox_offset: h.vox_offset as f64,
        slope: h.scl_slope as f64,
        inter: h.scl_inter as f64,
        qform_code: h.qform_code as i32,
        sform_code: h.sform_code as i32,
        quatern: [h.quatern_b, h.quatern_c, h.quatern_d].map(f64::from),
        srow: [h.srow_x, h.srow_y, h.srow_z].map(|r| r.map(f64::from)),
    })
}

/// The NIfTI-2 header (`raw` holds its 540 bytes; `big_endian` from sizeof_hdr): int64 dims and
/// vox_offset, float64 pixdim and scl_slope/scl_inter.
fn header_2(path: &Path, raw: &[u8], big_endian: bool) -> Result<Header, FormatError> {
    let magic = &raw[4..12];
    let pair = match magic {
        b"n+2\0\r\n\x1a\n" => false,
        b"ni2\0\r\n\x1a\n" => true,
        _ => {
            return Err(header_err(
                path,
                format!(
                    "not a NIfTI-2 file: the magic is {:?}; expected \"n+2\" or \"ni2\" then \\0\\r\\n\\x1a\\n",
                    String::from_utf8_lossy(magic)
                ),
            ));
        }
    };
    let bytes8 = |at: usize| -> [u8; 8] { raw[at..at + 8].try_into().unwrap() };
    let i64_at = |at: usize| if big_endian { i64::from_be_bytes(bytes8(at)) } else { i64::from_le_bytes(bytes8(at)) };
    let f64_at = |at: usize| if big_endian { f64::from_be_bytes(bytes8(at)) } else { f64::from_le_bytes(bytes8(at)) };
    let i16_at = |at: usize| {
        let b = [raw[at], raw[at + 1]];
        if big_endian { i16::from_be_bytes(b) } else { i16::from_le_bytes(b) }
    };
    let i32_at = |at: usize| {
        let b: [u8; 4] = raw[at..at + 4].try_into().unwrap();
        if big_endian { i32::from_be_bytes(b) } else { i32::from_le_bytes(b) }
    };
    let dim: [i64; 8] = std::array::from_fn(|k| i64_at(16 + 8 * k));
    if !(1..=7).contains(&dim[0]) {
        return Err(header_err(path, format!("dim[0] is {} (expected 1 to 7 dimensions)", dim[0])));
    }
    Ok(Header {
        version: 2,
        big_endian,
        pair,
        ndim: dim[0] as usize,
        dim,
        datatype: i16_at(12),
        bitpix: i16_at(14),
        pixdim: std::array::from_fn(|k| f64_at(104 + 8 * k)),
        vox_offset: i64_at(168) as f64,
        slope: f64_at(176),
        inter: f64_at(184),
        qform_code: i32_at(344),
        sform_code: i32_at(348),
        quatern: [f64_at(352), f64_at(360), f64_at(368)],
        srow: std::array::from_fn(|r| std::array::from_fn(|c| f64_at(400 + 32 * r + 8 * c))),
    })
}

/// What the header says of a file's values, its sizes checked: shared by
/// [`load`] and [`layout`].
struct Plan {
    h: Header,
    dims: [u32; 3],
    frames: u32,
    /// Volumes beyond the fourth dimension (the first is read).
    volumes: u64,
    ty: ScalarType,
    /// Bytes of all frames of the first volume.
    expected: u64,
    offset: u64,
    data_path: PathBuf,
    gz: bool,
    /// The slope and intercept applied (1 and 0 when unscaled).
    scale: (f64, f64),
    spacing: [f32; 3],
    notes: Vec<String>,
}

/// The header of a NIfTI-1 or NIfTI-2 file parsed and checked against its
/// data file's size (an uncompressed one) or what it could inflate to.
fn plan(path: &Path, limits: &LoadLimits) -> Result<Plan, FormatError> {
    let mut raw = Vec::with_capacity(HEADER2_LEN);
    open(path)?
        .take(HEADER2_LEN as u64)
        .read_to_end(&mut raw)
        .map_err(|e| FormatError::Compressed { path: path.to_owned(), msg: format!("corrupt gzip stream in the header: {e}") })?;
    if raw.len() < 4 {
        return Err(header_err(path, format!("{} bytes is shorter than a NIfTI-1 header (348 bytes)", raw.len())));
    }
    let sizeof_hdr = [i32::from_le_bytes(raw[..4].try_into().unwrap()), i32::from_be_bytes(raw[..4].try_into().unwrap())];
    let h = if sizeof_hdr.contains(&540) {
        if raw.len() < HEADER2_LEN {
            return Err(header_err(path, format!("{} bytes is shorter than a NIfTI-2 header (540 bytes)", raw.len())));
        }
        header_2(path, &raw, sizeof_hdr[1] == 540)?
    } else if sizeof_hdr.contains(&348) {
        if raw.len() < HEADER_LEN {
            return Err(header_err(path, format!("{} bytes is shorter than a NIfTI-1 header (348 bytes)", raw.len())));
        }
        header_1(path, &raw[..HEADER_LEN], sizeof_hdr[0] == 348)?
    } else if raw.len() < HEADER_LEN {
        return Err(header_err(path, format!("{} bytes is shorter than a NIfTI-1 header (348 bytes)", raw.len())));
    } else {
        return Err(header_err(
            path,
            format!("not a NIfTI file: sizeof_hdr is {} (expected 348 for NIfTI-1 or 540 for NIfTI-2)", sizeof_hdr[0]),
        ));
    };
    let header_len = if h.version == 2 { HEADER2_LEN } else { HEADER_LEN };
    // NIfTI-1's float32 fields as stored (0.35245904, not 0.3524590432643890).
    let shown = |v: f64| if h.version == 1 { (v as f32).to_string() } else { v.to_string() };
    let (ndim, big_endian, pair) = (h.ndim, h.big_endian, h.pair);
    if let Some(k) = (1..=ndim).find(|&k| h.dim[k] < 1) {
        return Err(header_err(path, format!("dim[{k}] is {} (expected 1 or more)", h.dim[k])));
    }
    let dims3: [u64; 3] = std::array::from_fn(|i| if i < ndim { h.dim[i + 1] as u64 } else { 1 });
    let dims = check_dims(path, dims3, limits)?;
    // dim[4] is time: its frames are read; dim[5..7] (vectors, ...) are volumes of their own, of
    // which the first is opened.
    let frames = check_frames(path, dims, if ndim >= 4 { h.dim[4] as u64 } else { 1 }, limits)?;
    let mut volumes = 1u64;
    for &d in &h.dim[5..=ndim.max(4)] {
        volumes = volumes.saturating_mul(d as u64);
    }
    let ty = scalar_type(h.datatype).ok_or_else(|| {
        header_err(
            path,
            format!("datatype {} is not supported; expected uint8, int8, uint16, int16, uint32, int32, float32 or float64", h.datatype),
        )
    })?;
    if h.bitpix as i64 != 8 * ty.size() as i64 {
        return Err(header_err(path, format!("bitpix {} does not match datatype {} ({ty}, {} bits)", h.bitpix, h.datatype, 8 * ty.size())));
    }
    let expected = byte_count(path, dims, ty)?
        .checked_mul(frames as u64)
        .ok_or_else(|| header_err(path, "the header's dims overflow a 64-bit byte count"))?;
    crate::volume::progress::begin("reading", expected);
    let total = expected.checked_mul(volumes).ok_or_else(|| header_err(path, "the header's dims overflow a 64-bit byte count"))?;
    let vox = h.vox_offset;
    if !vox.is_finite() || vox < 0.0 || vox.fract() != 0.0 || (!pair && vox < header_len as f64) || vox > 1e12 {
        return Err(header_err(
            path,
            format!("vox_offset {vox} is not valid (expected a whole number >= {})", if pair { 0 } else { header_len }),
        ));
    }
    let offset = vox as u64;
    let (slope, inter) = (h.slope, h.inter);
    // A slope of 0 means unscaled data; so does NaN, as nibabel writes and reads it (its
    // example_nifti2.nii.gz has scl_slope NaN).
    let scaled = slope != 0.0 && !slope.is_nan();
    if slope.is_infinite() || (scaled && !inter.is_finite()) {
        return Err(header_err(path, format!("scl_slope {} / scl_inter {} are not finite", shown(slope), shown(inter))));
    }
    let shown_dims = &h.dim[1..=ndim];
    let data_path = if pair { image_file(path) } else { path.to_owned() };
    let gz = is_gz(&data_path);
    if gz {
        check_inflatable(&data_path, file_len(&data_path)?, offset.saturating_add(expected))?;
    } else {
        let actual = file_len(&data_path)?;
        let want = offset.checked_add(total).ok_or_else(|| header_err(path, "vox_offset + data size overflow"))?;
        if actual != want {
            return Err(FormatError::Size {
                path: data_path,
                actual: actual.saturating_sub(offset),
                expected: total,
                what: format!("dims {shown_dims:?} of {ty} after vox_offset {offset}"),
            });
        }
    }
    let mut notes = Vec::new();
    if h.version == 2 {
        notes.push("NIfTI-2".into());
    }
    if frames > 1 {
        notes.push(format!("4D file: {frames} frames"));
    }
    if volumes > 1 {
        notes.push(format!("{ndim}D file (dims {shown_dims:?}): opened volume 1 of {volumes} beyond the fourth dimension"));
    }
    let (s, i) = if scaled { (slope, inter) } else { (1.0, 0.0) };
    if (s, i) != (1.0, 0.0) {
        notes.push(format!("NIfTI scl_slope {} and scl_inter {} applied", shown(slope), shown(inter)));
    }
    if big_endian {
        notes.push(format!("big-endian NIfTI-{}", h.version));
    }
    let pix: [f64; 3] = std::array::from_fn(|k| if k < ndim { h.pixdim[k + 1] } else { 1.0 });
    let spacing = sanitize_spacing(pix, "pixdim", &mut notes);
    Ok(Plan { h, dims, frames, volumes, ty, expected, offset, data_path, gz, scale: (s, i), spacing, notes })
}

/// Where a NIfTI file's values lie (issue 28): the header parse of [`load`].
pub fn layout(path: &Path, limits: &LoadLimits) -> Result<DataLayout, FormatError> {
    let p = plan(path, limits)?;
    let stored = if p.gz {
        Stored::Deflated { file: p.data_path, offset: 0, skip: p.offset, zlib: false, ends: p.volumes == 1 }
    } else {
        Stored::Plain { file: p.data_path, offset: p.offset }
    };
    let (slope, inter) = p.scale;
    let (dims, frames, ty, big_endian, spacing, notes) = (p.dims, p.frames, p.ty, p.h.big_endian, p.spacing, p.notes);
    Ok(DataLayout { header: path.to_owned(), dims, frames, ty, big_endian, slope, inter, spacing, notes, stored })
}

/// Loads a NIfTI-1 or NIfTI-2 file (`.nii`, `.nii.gz`, `.hdr`, `.hdr.gz`).
pub fn load(path: &Path, limits: &LoadLimits) -> Result<ScalarField, FormatError> {
    let Plan { h, dims, frames, volumes, ty, expected, offset, data_path, gz, scale: (s, i), spacing, notes } = plan(path, limits)?;
    let values = if gz {
        let mut r = open(&data_path)?;
        super::skip_decompressed(&data_path, "gzip", &mut r, offset, &format!("vox_offset {offset}"))?;
        let bytes = read_decompressed(&data_path, "gzip", r, expected, volumes > 1)?;
        decode_scalar(path, &bytes, dims, ty, h.big_endian, s, i)?
    } else {
        load_plain(path, &data_path, offset, expected, dims, ty, h.big_endian, (s, i))?
    };
    let extras = FieldExtras { orientation: orientation(&h), ..FieldExtras::default() };
    Ok(ScalarField { dims, spacing, values, frames, stored_type: ty, notes, extras })
}

/// Where the voxel axes point (issue 25): the sform's 3x3 part when `sform_code > 0`, else the
/// qform's rotation (with `qfac = pixdim[0]`'s sign on k) when `qform_code > 0`, else none (method
/// 1, pixdim only, says nothing of the patient). NIfTI is RAS; the result is LPS.
fn orientation(h: &Header) -> Option<Orientation> {
    if h.sform_code > 0 {
        let rows = h.srow.map(|r| [r[0], r[1], r[2]]);
        return Orientation::from_ras_rows(rows);
    }
    if h.qform_code > 0 {
        return Orientation::from_ras_rows(quaternion_rotation(h.quatern, h.pixdim[0]));
    }
    None
}

/// The qform's rotation matrix (rows; columns are i, j, k) from quatern_b, c, d and qfac, as the
/// NIfTI-1 header's comments define it: `a = sqrt(1 - b² - c² - d²)` (0 when that is negative,
/// with b, c, d normalised), the k column negated when `qfac < 0`.
pub fn quaternion_rotation([b, c, d]: [f64; 3], qfac: f64) -> [[f64; 3]; 3] {
    let sum = b * b + c * c + d * d;
    let (a, b, c, d) = if sum > 1.0 {
        let n = sum.sqrt();
        (0.0, b / n, c / n, d / n)
    } else {
        ((1.0 - sum).sqrt(), b, c, d)
    };
    let k = if qfac < 0.0 { -1.0 } else { 1.0 };
    [
        [a * a + b * b - c * c - d * d, 2.0 * (b * c - a * d), k * 2.0 * (b * d + a * c)],
        [2.0 * (b * c + a * d), a * a + c * c - b * b - d * d, k * 2.0 * (c * d - a * b)],
        [2.0 * (b * d - a * c), 2.0 * (c * d + a * b), k * (a * a + d * d - c * c - b * b)],
    ]
}

#[cfg(test)]
mod tests;
