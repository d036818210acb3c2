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

use super::{
    FieldExtras, FormatError, LoadLimits, ScalarField, ScalarType, byte_count, check_dims, check_frames, check_inflatable, decode_values,
    file_len, header_err, io_err, read_at, read_decompressed, sanitize_spacing,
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

/// Loads a NIfTI-1 or NIfTI-2 file (`.nii`, `.nii.gz`, `.hdr`, `.hdr.gz`).
pub fn load(path: &Path, limits: &LoadLimits) -> Result<ScalarField, FormatError> {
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
    let bytes = if is_gz(&data_path) {
        check_inflatable(&data_path, file_len(&data_path)?, offset.saturating_add(expected))?;
        let mut r = open(&data_path)?;
        let skipped = std::io::copy(&mut (&mut r).take(offset), &mut std::io::sink())
            .map_err(|e| FormatError::Compressed { path: data_path.clone(), msg: format!("corrupt gzip stream: {e}") })?;
        if skipped != offset {
            return Err(FormatError::Compressed {
                path: data_path,
                msg: format!("the gzip stream ends at {skipped} bytes, before vox_offset {offset}"),
            });
        }
        read_decompressed(&data_path, "gzip", r, expected, volumes > 1)?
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
        let mut b = Vec::with_capacity(expected as usize);
        read_at(&data_path, offset, expected, &mut b)?;
        b
    };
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
    let values = decode_values(path, &bytes, dims, ty, big_endian, s, i)?;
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
mod tests {
    use super::super::load_scalar;
    use super::super::test_util::{data, err_names, gz, integer_cases, write_in};
    use super::*;

    /// A 348-byte NIfTI-1 header with the fields these tests use.
    #[allow(clippy::too_many_arguments)]
    fn header(
        big: bool,
        dim: &[i16],
        datatype: i16,
        bitpix: i16,
        pixdim: [f32; 3],
        vox: f32,
        slope: f32,
        inter: f32,
        magic: &[u8; 4],
    ) -> Vec<u8> {
        let mut h = vec![0u8; HEADER_LEN];
        let put = |h: &mut Vec<u8>, at: usize, b: &[u8]| h[at..at + b.len()].copy_from_slice(b);
        let i32b = |v: i32| if big { v.to_be_bytes() } else { v.to_le_bytes() };
        let i16b = |v: i16| if big { v.to_be_bytes() } else { v.to_le_bytes() };
        let f32b = |v: f32| if big { v.to_be_bytes() } else { v.to_le_bytes() };
        put(&mut h, 0, &i32b(348));
        put(&mut h, 40, &i16b(dim.len() as i16));
        for (k, &d) in dim.iter().enumerate() {
            put(&mut h, 42 + 2 * k, &i16b(d));
        }
        put(&mut h, 70, &i16b(datatype));
        put(&mut h, 72, &i16b(bitpix));
        put(&mut h, 76, &f32b(1.0));
        for (k, &p) in pixdim.iter().enumerate() {
            put(&mut h, 80 + 4 * k, &f32b(p));
        }
        put(&mut h, 108, &f32b(vox));
        put(&mut h, 112, &f32b(slope));
        put(&mut h, 116, &f32b(inter));
        put(&mut h, 344, magic);
        h
    }

    fn nii(big: bool, dim: &[i16], values: &[i16], slope: f32, inter: f32) -> Vec<u8> {
        let mut f = header(big, dim, 4, 16, [0.5, 1.0, 2.0], 352.0, slope, inter, b"n+1\0");
        f.extend([0u8; 4]);
        for v in values {
            f.extend(if big { v.to_be_bytes() } else { v.to_le_bytes() });
        }
        f
    }

    /// Where each loaded file's voxel axes point, as nibabel's `aff2axcodes` says of its affine
    /// (`python3 -c "import nibabel as n; print(n.aff2axcodes(n.load(F).affine))"`).
    #[test]
    fn orientation_codes_of_the_data_files() {
        for (file, code) in [
            ("scalar/anatomical.nii", "LAS"),          // qform and sform 2, x flipped
            ("scalar/someones_anatomy.nii.gz", "RAS"), // sform 4
            ("scalar/stent_pulse_4d.nii.gz", "RAS"),   // sform 2 only
            ("scalar/headsq_labels.nii.gz", "RAS"),    // sform 2 only
            ("scalar/example_nifti2.nii.gz", "LAS"),   // NIfTI-2, sform 1, tilted 9 degrees
        ] {
            let f = load_scalar(&data(file), &LoadLimits::default()).unwrap().unwrap();
            let o = f.extras.orientation.unwrap_or_else(|| panic!("{file}: no orientation"));
            assert_eq!((file, o.code().as_str(), o.is_oblique()), (file, code, false));
        }
    }

    /// A synthetic 2x2x2 header with a qform and/or an sform (NIfTI-1 offsets 252..328).
    fn oriented(qform: Option<([f32; 3], f32)>, sform: Option<[[f32; 4]; 3]>) -> Vec<u8> {
        let mut f = header(false, &[2, 2, 2], 4, 16, [1.0, 1.0, 1.0], 352.0, 1.0, 0.0, b"n+1\0");
        let put = |f: &mut Vec<u8>, at: usize, b: &[u8]| f[at..at + b.len()].copy_from_slice(b);
        if let Some((q, qfac)) = qform {
            put(&mut f, 252, &1i16.to_le_bytes());
            put(&mut f, 76, &qfac.to_le_bytes());
            for (k, v) in q.iter().enumerate() {
                put(&mut f, 256 + 4 * k, &v.to_le_bytes());
            }
        }
        if let Some(rows) = sform {
            put(&mut f, 254, &2i16.to_le_bytes());
            for (r, row) in rows.iter().enumerate() {
                for (c, v) in row.iter().enumerate() {
                    put(&mut f, 280 + 16 * r + 4 * c, &v.to_le_bytes());
                }
            }
        }
        f.extend([0u8; 4]);
        f.extend([0u8; 16]);
        f
    }

    #[test]
    fn qform_sform_and_neither() {
        let dir = tempfile::tempdir().unwrap();
        let open = |name: &str, bytes: Vec<u8>| {
            let p = write_in(dir.path(), name, &bytes);
            load_scalar(&p, &LoadLimits::default()).unwrap().unwrap().extras.orientation
        };
        // 90 degrees about z (quatern_d = sin 45): i to anterior, j to the left; nibabel: "ALS",
        // and with qfac = pixdim[0] = -1 k runs inferior: "ALI".
        let d = std::f32::consts::FRAC_1_SQRT_2;
        assert_eq!(open("q.nii", oriented(Some(([0.0, 0.0, d], 1.0)), None)).unwrap().code(), "ALS");
        assert_eq!(open("qfac.nii", oriented(Some(([0.0, 0.0, d], -1.0)), None)).unwrap().code(), "ALI");
        // The sform wins over the qform: 40 degrees about x (nibabel "RAS", oblique).
        let (c, s) = (40f32.to_radians().cos(), 40f32.to_radians().sin());
        let tilted = [[2.0, 0.0, 0.0, 0.0], [0.0, 2.0 * c, -2.0 * s, 0.0], [0.0, 2.0 * s, 2.0 * c, 0.0]];
        let o = open("s.nii", oriented(Some(([0.0, 0.0, d], 1.0)), Some(tilted))).unwrap();
        assert_eq!((o.code().as_str(), o.is_oblique()), ("RAS", true));
        // Method 1 (both codes 0): no orientation.
        assert_eq!(open("none.nii", oriented(None, None)), None);
    }

    #[test]
    fn anatomical_big_endian() {
        let f = load_scalar(&data("scalar/anatomical.nii"), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!(f.dims, [33, 41, 25]);
        assert_eq!(f.spacing, [2.0, 2.0, 2.0]);
        assert_eq!(f.stored_type, ScalarType::I16);
        // Independently: python struct.unpack('>h') over bytes 352.. gives -610 and 30393.
        assert_eq!(f.min_max(), (-610.0, 30393.0));
        assert!(f.notes.iter().any(|n| n.contains("big-endian")), "{:?}", f.notes);
    }

    #[test]
    fn someones_anatomy_gz_with_slope() {
        let f = load_scalar(&data("scalar/someones_anatomy.nii.gz"), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!(f.dims, [57, 67, 56]);
        assert_eq!(f.spacing, [2.75; 3]);
        assert_eq!(f.stored_type, ScalarType::U8);
        // Raw bytes 0..=255, scl_slope 0.35245904, scl_inter 6.6783638.
        let (lo, hi) = f.min_max();
        assert!((lo - 6.678364).abs() < 1e-4 && (hi - 96.55542).abs() < 1e-3, "{lo} {hi}");
        assert!(f.notes.iter().any(|n| n.contains("scl_slope")), "{:?}", f.notes);
    }

    #[test]
    fn both_byte_orders_slope_and_4d() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        let vals: Vec<i16> = (0..24).map(|v| v * 100 - 1000).collect();
        for big in [false, true] {
            let p = dir.path().join(format!("t{big}.nii"));
            std::fs::write(&p, nii(big, &[2, 3, 4], &vals, 2.0, 1.0)).unwrap();
            let f = load_scalar(&p, &l).unwrap().unwrap();
            assert_eq!(f.dims, [2, 3, 4]);
            assert_eq!(f.spacing, [0.5, 1.0, 2.0]);
            assert_eq!(f.values[..3], [-1999.0, -1799.0, -1599.0]);
            assert_eq!(f.values[23], 2.0 * 1300.0 + 1.0);
            // slope 0: no scaling.
            std::fs::write(&p, nii(big, &[2, 3, 4], &vals, 0.0, 5.0)).unwrap();
            assert_eq!(load_scalar(&p, &l).unwrap().unwrap().values[0], -1000.0);
        }
        // 4D: two frames of 2x3x2, both opened, frame 0 first; plain and gzipped.
        for name in ["four.nii", "four.nii.gz"] {
            let p = dir.path().join(name);
            let bytes = nii(false, &[2, 3, 2, 2], &vals, 1.0, 0.0);
            std::fs::write(&p, if name.ends_with(".gz") { gz(&bytes) } else { bytes }).unwrap();
            let f = load_scalar(&p, &l).unwrap().unwrap();
            assert_eq!((f.dims, f.frames), ([2, 3, 2], 2));
            assert_eq!(f.values, vals.iter().map(|&v| v as f32).collect::<Vec<_>>());
            assert!(f.notes.iter().any(|n| n == "4D file: 2 frames"), "{:?}", f.notes);
        }
        // 5D (2 frames x 2 components): the frames of the first component.
        let vals48: Vec<i16> = (0..48).collect();
        let p = dir.path().join("five.nii");
        std::fs::write(&p, nii(false, &[2, 3, 2, 2, 2], &vals48, 1.0, 0.0)).unwrap();
        let f = load_scalar(&p, &l).unwrap().unwrap();
        assert_eq!((f.dims, f.frames, f.values.len()), ([2, 3, 2], 2, 24));
        assert_eq!(f.values[23], 23.0);
        assert!(f.notes.iter().any(|n| n.contains("opened volume 1 of 2 beyond the fourth")), "{:?}", f.notes);
        // A 4D dim[4] of 1 is a 3D volume.
        std::fs::write(&p, nii(false, &[2, 3, 4, 1], &vals, 1.0, 0.0)).unwrap();
        assert_eq!(load_scalar(&p, &l).unwrap().unwrap().frames, 1);
        // The limits count every frame: 12 voxels x 2 frames.
        std::fs::write(&p, nii(false, &[2, 3, 2, 2], &vals, 1.0, 0.0)).unwrap();
        let tight = LoadLimits { max_voxels: 20, max_dim: 4096 };
        let msg = err_names(load_scalar(&p, &tight).unwrap(), "five.nii");
        assert!(msg.contains("2 frames of [2, 3, 2] are 24 voxels"), "{msg}");
        // A NaN in frame 1 names the frame.
        let mut f32s = [0.0f32; 24];
        f32s[12 + 3] = f32::NAN;
        let mut b = header(false, &[2, 3, 2, 2], 16, 32, [1.0; 3], 352.0, 1.0, 0.0, b"n+1\0");
        b.extend([0u8; 4]);
        b.extend(f32s.iter().flat_map(|v| v.to_le_bytes()));
        std::fs::write(&p, b).unwrap();
        let msg = err_names(load_scalar(&p, &l).unwrap(), "five.nii");
        assert!(msg.contains("voxel 15 (x 1, y 1, z 0, frame 1)"), "{msg}");
    }

    #[test]
    fn stent_pulse_4d_all_frames() {
        let f = load_scalar(&data("scalar/stent_pulse_4d.nii.gz"), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!((f.dims, f.frames, f.spacing, f.stored_type), ([64, 64, 128], 4, [1.0; 3], ScalarType::I16));
        let n = 64 * 64 * 128;
        assert_eq!(f.values.len(), 4 * n);
        // Independently (nibabel get_fdata): the sum of each frame, and voxels that change.
        let sums: Vec<f64> = f.values.chunks(n).map(|c| c.iter().map(|&v| v as f64).sum()).collect();
        assert_eq!(sums, [2355044.0, 2437824.0, 2520604.0, 2603384.0]);
        assert_eq!(f.min_max(), (0.0, 347.0));
        let at = |i: usize| [0, 1, 2, 3].map(|t| f.values[t * n + i]);
        assert_eq!(at(38 + 64 * (33 + 64 * 23)), [295.0, 235.0, 235.0, 235.0]);
        assert_eq!(at(30 + 64 * (34 + 64 * 95)), [227.0, 227.0, 227.0, 347.0]);
    }

    /// A NIfTI-2 file: the 540-byte header, 4 bytes of extension flag, then `values` (int16).
    #[allow(clippy::too_many_arguments)]
    fn nii2(big: bool, magic: &[u8; 8], dim: &[i64], pixdim: [f64; 3], vox: i64, slope: f64, inter: f64, values: &[i16]) -> Vec<u8> {
        let mut h = vec![0u8; HEADER2_LEN];
        let put = |h: &mut Vec<u8>, at: usize, b: &[u8]| h[at..at + b.len()].copy_from_slice(b);
        let e = |b: [u8; 8]| if big { b.iter().rev().copied().collect::<Vec<_>>() } else { b.to_vec() };
        put(&mut h, 0, &if big { 540i32.to_be_bytes() } else { 540i32.to_le_bytes() });
        put(&mut h, 4, magic);
        put(&mut h, 12, &if big { 4i16.to_be_bytes() } else { 4i16.to_le_bytes() });
        put(&mut h, 14, &if big { 16i16.to_be_bytes() } else { 16i16.to_le_bytes() });
        put(&mut h, 16, &e((dim.len() as i64).to_le_bytes()));
        for (k, &d) in dim.iter().enumerate() {
            put(&mut h, 24 + 8 * k, &e(d.to_le_bytes()));
        }
        put(&mut h, 104, &e(1f64.to_le_bytes()));
        for (k, &p) in pixdim.iter().enumerate() {
            put(&mut h, 112 + 8 * k, &e(p.to_le_bytes()));
        }
        put(&mut h, 168, &e(vox.to_le_bytes()));
        put(&mut h, 176, &e(slope.to_le_bytes()));
        put(&mut h, 184, &e(inter.to_le_bytes()));
        if magic.starts_with(b"n+2") {
            h.extend([0u8; 4]);
        }
        h.extend(values.iter().flat_map(|v| if big { v.to_be_bytes() } else { v.to_le_bytes() }));
        h
    }

    const N2: &[u8; 8] = b"n+2\0\r\n\x1a\n";

    #[test]
    fn nifti2_both_byte_orders_gz_pair_and_4d() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        let vals: Vec<i16> = (0..24).map(|v| v * 100 - 1000).collect();
        for big in [false, true] {
            // A float64 slope that float32 cannot hold exactly.
            let bytes = nii2(big, N2, &[2, 3, 4], [0.5, 1.25, 2.0], 544, 0.1, 1024.5, &vals);
            for name in ["t2.nii", "t2.nii.gz"] {
                let p = dir.path().join(name);
                std::fs::write(&p, if name.ends_with(".gz") { gz(&bytes) } else { bytes.clone() }).unwrap();
                let f = load_scalar(&p, &l).unwrap().unwrap();
                assert_eq!((f.dims, f.frames, f.spacing, f.stored_type), ([2, 3, 4], 1, [0.5, 1.25, 2.0], ScalarType::I16));
                let want: Vec<f32> = vals.iter().map(|&v| (v as f64 * 0.1 + 1024.5) as f32).collect();
                assert_eq!(f.values, want);
                assert!(f.notes.iter().any(|n| n == "NIfTI-2"), "{:?}", f.notes);
                assert!(f.notes.iter().any(|n| n == "NIfTI scl_slope 0.1 and scl_inter 1024.5 applied"), "{:?}", f.notes);
                assert_eq!(f.notes.iter().any(|n| n == "big-endian NIfTI-2"), big, "{:?}", f.notes);
            }
            // 4D: 2 frames of 2x3x2; slope NaN (unscaled, as nibabel writes it).
            let p = dir.path().join("t2_4d.nii");
            std::fs::write(&p, nii2(big, N2, &[2, 3, 2, 2], [1.0; 3], 544, f64::NAN, f64::NAN, &vals)).unwrap();
            let f = load_scalar(&p, &l).unwrap().unwrap();
            assert_eq!((f.dims, f.frames), ([2, 3, 2], 2));
            assert_eq!(f.values, vals.iter().map(|&v| v as f32).collect::<Vec<_>>());
            // .hdr + .img (magic ni2, vox_offset 0).
            let hdr = dir.path().join("pair2.hdr");
            let all = nii2(big, b"ni2\0\r\n\x1a\n", &[2, 3, 4], [1.0, 2.0, 3.0], 0, 0.0, 0.0, &vals);
            std::fs::write(&hdr, &all[..HEADER2_LEN]).unwrap();
            std::fs::write(dir.path().join("pair2.img"), &all[HEADER2_LEN..]).unwrap();
            let f = load_scalar(&hdr, &l).unwrap().unwrap();
            assert_eq!((f.dims, f.spacing), ([2, 3, 4], [1.0, 2.0, 3.0]));
            assert_eq!(f.values[23], 1300.0);
        }
    }

    #[test]
    fn nifti2_bad_headers() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        let vals: Vec<i16> = (0..24).collect();
        let write = |name: &str, bytes: &[u8]| write_in(dir.path(), name, bytes);
        let good = nii2(false, N2, &[2, 3, 4], [1.0; 3], 544, 1.0, 0.0, &vals);
        assert!(load_scalar(&write("good.nii", &good), &l).unwrap().is_ok());
        let msg = err_names(load_scalar(&write("short2.nii", &good[..500]), &l).unwrap(), "short2.nii");
        assert!(msg.contains("shorter than a NIfTI-2 header (540 bytes)"), "{msg}");
        err_names(load_scalar(&write("trunc2.nii", &good[..good.len() - 2]), &l).unwrap(), "trunc2.nii");
        let msg = err_names(
            load_scalar(&write("magic2.nii", &nii2(false, b"n+1\0\0\0\0\0", &[2, 3, 4], [1.0; 3], 544, 1.0, 0.0, &vals)), &l).unwrap(),
            "magic2.nii",
        );
        assert!(msg.contains("not a NIfTI-2 file"), "{msg}");
        let msg = err_names(
            load_scalar(&write("dim0.nii", &nii2(false, N2, &[2, 3, 4, 1, 1, 1, 1, 1], [1.0; 3], 544, 1.0, 0.0, &vals)), &l).unwrap(),
            "dim0.nii",
        );
        assert!(msg.contains("dim[0] is 8 "), "{msg}");
        // int64 dims beyond any limit, negative, and a frame count that overflows.
        let msg = err_names(
            load_scalar(&write("huge2.nii", &nii2(false, N2, &[1 << 40, 3, 4], [1.0; 3], 544, 1.0, 0.0, &vals)), &l).unwrap(),
            "huge2.nii",
        );
        assert!(msg.contains("max_dim"), "{msg}");
        let msg = err_names(
            load_scalar(&write("neg2.nii", &nii2(false, N2, &[2, -3, 4], [1.0; 3], 544, 1.0, 0.0, &vals)), &l).unwrap(),
            "neg2.nii",
        );
        assert!(msg.contains("dim[2] is -3 "), "{msg}");
        let msg = err_names(
            load_scalar(&write("t2.nii", &nii2(false, N2, &[2, 3, 4, i64::MAX], [1.0; 3], 544, 1.0, 0.0, &vals)), &l).unwrap(),
            "t2.nii",
        );
        assert!(msg.contains("max_voxels"), "{msg}");
        let vol6 = nii2(false, N2, &[2, 3, 4, 1, i64::MAX, i64::MAX], [1.0; 3], 544, 1.0, 0.0, &vals);
        err_names(load_scalar(&write("overflow2.nii", &vol6), &l).unwrap(), "overflow2.nii");
        // vox_offset inside the header; an infinite slope.
        let msg = err_names(
            load_scalar(&write("vox2.nii", &nii2(false, N2, &[2, 3, 4], [1.0; 3], 352, 1.0, 0.0, &vals)), &l).unwrap(),
            "vox2.nii",
        );
        assert!(msg.contains("vox_offset 352 is not valid (expected a whole number >= 540)"), "{msg}");
        let msg = err_names(
            load_scalar(&write("inf2.nii", &nii2(false, N2, &[2, 3, 4], [1.0; 3], 544, f64::INFINITY, 0.0, &vals)), &l).unwrap(),
            "inf2.nii",
        );
        assert!(msg.contains("scl_slope inf"), "{msg}");
    }

    #[test]
    fn nibabel_example_nifti2() {
        // nibabel's tests/data/example_nifti2.nii.gz: 32x20x12x2 int16, little-endian, an
        // extension (vox_offset 608), scl_slope NaN. Expected values from nibabel get_fdata().
        let f = load_scalar(&data("scalar/example_nifti2.nii.gz"), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!((f.dims, f.frames, f.stored_type), ([32, 20, 12], 2, ScalarType::I16));
        // pixdim[3] is 2.19999909 as stored.
        assert_eq!(f.spacing, [2.0, 2.0, 2.199_999_1_f64 as f32]);
        assert_eq!(f.min_max(), (46.0, 757.0));
        assert_eq!(f.values.iter().map(|&v| v as f64).sum::<f64>(), 6926802.0);
        let at = |x: usize, y: usize, z: usize, t: usize| f.values[x + 32 * (y + 20 * (z + 12 * t))];
        assert_eq!([at(0, 0, 0, 0), at(1, 0, 0, 0), at(31, 19, 11, 1), at(5, 6, 7, 1)], [424.0, 428.0, 457.0, 393.0]);
    }

    #[test]
    fn a_gzipped_file_named_nii_opens() {
        let dir = tempfile::tempdir().unwrap();
        let vals: Vec<i16> = (0..24).collect();
        let plain = dir.path().join("plain.nii");
        std::fs::write(&plain, nii(false, &[2, 3, 4], &vals, 1.0, 0.0)).unwrap();
        let zipped = dir.path().join("zipped.nii");
        std::fs::write(&zipped, gz(&nii(false, &[2, 3, 4], &vals, 1.0, 0.0))).unwrap();
        let l = LoadLimits::default();
        assert_eq!(load_scalar(&zipped, &l).unwrap().unwrap().values, load_scalar(&plain, &l).unwrap().unwrap().values);
        // A .gz name must hold gzip.
        let misnamed = dir.path().join("plain.nii.gz");
        std::fs::copy(&plain, &misnamed).unwrap();
        let msg = err_names(load_scalar(&misnamed, &l).unwrap(), "plain.nii.gz");
        assert!(msg.contains("gzip"), "{msg}");
    }

    #[test]
    fn hdr_img_pair() {
        let dir = tempfile::tempdir().unwrap();
        let hdr = dir.path().join("pair.hdr");
        let mut h = header(true, &[2, 2, 1], 16, 32, [1.0, 1.0, 3.0], 0.0, 0.0, 0.0, b"ni1\0");
        std::fs::write(&hdr, &h).unwrap();
        let vals = [0.25f32, -1.5, 3.0, 1e6];
        std::fs::write(dir.path().join("pair.img"), vals.iter().flat_map(|v| v.to_be_bytes()).collect::<Vec<_>>()).unwrap();
        let f = load_scalar(&hdr, &LoadLimits::default()).unwrap().unwrap();
        assert_eq!((f.dims, f.spacing, f.stored_type), ([2, 2, 1], [1.0, 1.0, 3.0], ScalarType::F32));
        assert_eq!(f.values, vals);
        // The .img missing.
        std::fs::remove_file(dir.path().join("pair.img")).unwrap();
        err_names(load_scalar(&hdr, &LoadLimits::default()).unwrap(), "pair.img");
        // A NaN in the data names the voxel.
        let nan = [0.0f32, 0.0, f32::NAN, 0.0];
        std::fs::write(dir.path().join("pair.img"), nan.iter().flat_map(|v| v.to_be_bytes()).collect::<Vec<_>>()).unwrap();
        let msg = err_names(load_scalar(&hdr, &LoadLimits::default()).unwrap(), "pair.hdr");
        assert!(msg.contains("voxel 2 (x 0, y 1, z 0)"), "{msg}");
        // NIfTI-2 is a clear error.
        h[..4].copy_from_slice(&540i32.to_le_bytes());
        std::fs::write(&hdr, &h).unwrap();
        let msg = err_names(load_scalar(&hdr, &LoadLimits::default()).unwrap(), "pair.hdr");
        assert!(msg.contains("NIfTI-2"), "{msg}");
    }

    #[test]
    fn bad_files() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        let vals: Vec<i16> = (0..24).collect();
        let good = nii(false, &[2, 3, 4], &vals, 1.0, 0.0);
        let write = |name: &str, bytes: &[u8]| write_in(dir.path(), name, bytes);
        // Shorter and longer than the header says.
        err_names(load_scalar(&write("short.nii", &good[..good.len() - 1]), &l).unwrap(), "short.nii");
        let mut long = good.clone();
        long.push(0);
        err_names(load_scalar(&write("long.nii", &long), &l).unwrap(), "long.nii");
        // A header that lies about dims (huge, overflowing) or type.
        let lie = nii(false, &[30000, 30000, 30000], &vals, 1.0, 0.0);
        err_names(load_scalar(&write("huge.nii", &lie), &l).unwrap(), "huge.nii");
        let lie = nii(false, &[2, 3, 4, 30000, 30000, 30000, 30000], &vals, 1.0, 0.0);
        err_names(load_scalar(&write("overflow.nii", &lie), &l).unwrap(), "overflow.nii");
        let mut lie = good.clone();
        lie[72..74].copy_from_slice(&32i16.to_le_bytes());
        let msg = err_names(load_scalar(&write("bitpix.nii", &lie), &l).unwrap(), "bitpix.nii");
        assert!(msg.contains("bitpix"), "{msg}");
        let mut lie = good.clone();
        lie[70..72].copy_from_slice(&1792i16.to_le_bytes());
        err_names(load_scalar(&write("complex.nii", &lie), &l).unwrap(), "complex.nii");
        // dim[0] out of range in either byte order, and a negative dim, reported as stored.
        for big in [false, true] {
            let mut lie = nii(big, &[2, 3, 4], &vals, 1.0, 0.0);
            lie[40..42].copy_from_slice(&if big { 9i16.to_be_bytes() } else { 9i16.to_le_bytes() });
            let msg = err_names(load_scalar(&write("dim0.nii", &lie), &l).unwrap(), "dim0.nii");
            assert!(msg.contains("dim[0] is 9 "), "{msg}");
            let mut lie = nii(big, &[2, 3, 4], &vals, 1.0, 0.0);
            lie[46..48].copy_from_slice(&if big { (-5i16).to_be_bytes() } else { (-5i16).to_le_bytes() });
            let msg = err_names(load_scalar(&write("negative.nii", &lie), &l).unwrap(), "negative.nii");
            assert!(msg.contains("dim[3] is -5 "), "{msg}");
        }
        // Not NIfTI at all, too short.
        err_names(load_scalar(&write("tiny.nii", b"hello"), &l).unwrap(), "tiny.nii");
        err_names(load_scalar(&write("junk.nii", &[7u8; 400]), &l).unwrap(), "junk.nii");
        // Truncated and corrupt gzip; a gzip that would have to inflate > 1000x.
        let z = gz(&good);
        err_names(load_scalar(&write("trunc.nii.gz", &z[..z.len() - 20]), &l).unwrap(), "trunc.nii.gz");
        let mut bad = z.clone();
        for b in &mut bad[30..40] {
            *b ^= 0x55;
        }
        err_names(load_scalar(&write("corrupt.nii.gz", &bad), &l).unwrap(), "corrupt.nii.gz");
        let bomb = gz(&nii(false, &[1000, 1000, 100], &[], 1.0, 0.0));
        err_names(load_scalar(&write("bomb.nii.gz", &bomb), &l).unwrap(), "bomb.nii.gz");
        // A gzip stream with more data than the header says.
        let mut more = good.clone();
        more.extend([0u8; 10]);
        err_names(load_scalar(&write("more.nii.gz", &gz(&more)), &l).unwrap(), "more.nii.gz");
        // Missing file.
        err_names(load_scalar(&dir.path().join("nope.nii"), &l).unwrap(), "nope.nii");
    }

    #[test]
    fn int8_int32_and_uint32_values_both_byte_orders() {
        let dir = tempfile::tempdir().unwrap();
        for (ty, le, be, want) in integer_cases() {
            // NIfTI-1 datatype codes: DT_INT8 256, DT_INT32 8, DT_UINT32 768.
            let (code, bits) = match ty {
                ScalarType::I8 => (256, 8),
                ScalarType::I32 => (8, 32),
                ScalarType::U32 => (768, 32),
                _ => unreachable!(),
            };
            for (big, bytes) in [(false, &le), (true, &be)] {
                let p = dir.path().join(format!("{ty}{big}.nii"));
                let mut f = header(big, &[2, 2, 2], code, bits, [1.0; 3], 352.0, 0.0, 0.0, b"n+1\0");
                f.extend([0u8; 4]);
                f.extend(bytes);
                std::fs::write(&p, f).unwrap();
                let v = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
                assert_eq!((v.dims, v.stored_type), ([2, 2, 2], ty));
                assert_eq!(v.values, want, "{ty} big-endian {big}");
            }
        }
        // scl_slope on int32: raw * slope + inter in f64, then rounded once to f32.
        let (_, le, _, _) = &integer_cases()[1];
        let p = dir.path().join("scaled.nii");
        let mut f = header(false, &[2, 2, 2], 8, 32, [1.0; 3], 352.0, 0.5, -3.0, b"n+1\0");
        f.extend([0u8; 4]);
        f.extend(le);
        std::fs::write(&p, f).unwrap();
        let v = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
        // 16777219 * 0.5 - 3 = 8388606.5 (exact in f32); 123456789 * 0.5 - 3 = 61728391.5 -> 61728392.
        assert_eq!(v.values[4], 8388606.5);
        assert_eq!(v.values[5], 61728392.0);
        assert_eq!(v.values[7], -5.5);
    }
}
