//! NIfTI-1: `.nii`, `.nii.gz`, `.hdr` + `.img` (or `.hdr.gz` / `.img.gz`), either byte order.
//!
//! The 348-byte header is parsed by the `nifti` crate (which detects the byte order from
//! `dim[0]`); the data is read here, because the crate's readers allocate the header's full
//! size before they know whether the file holds it. `scl_slope`/`scl_inter` are applied when the
//! slope is not 0, `pixdim[1..3]` are the spacing, and a 4D (or 5D..7D) file opens its first
//! volume, saying so in the notes. NIfTI-2 (`sizeof_hdr` 540) is refused with a clear message.
//! Supported datatypes: uint8, int8, uint16, int16, uint32, int32, float32, float64.

use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use flate2::read::GzDecoder;

use super::{
    FormatError, LoadLimits, ScalarField, ScalarType, byte_count, check_dims, check_inflatable, decode_values, file_len, header_err,
    io_err, read_at, read_decompressed, sanitize_spacing,
};

const HEADER_LEN: usize = 348;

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

/// Loads a NIfTI-1 file (`.nii`, `.nii.gz`, `.hdr`, `.hdr.gz`).
pub fn load(path: &Path, limits: &LoadLimits) -> Result<ScalarField, FormatError> {
    let mut raw = Vec::with_capacity(HEADER_LEN);
    open(path)?
        .take(HEADER_LEN as u64)
        .read_to_end(&mut raw)
        .map_err(|e| FormatError::Compressed { path: path.to_owned(), msg: format!("corrupt gzip stream in the header: {e}") })?;
    if raw.len() < HEADER_LEN {
        return Err(header_err(path, format!("{} bytes is shorter than a NIfTI-1 header (348 bytes)", raw.len())));
    }
    let sizeof_hdr = [i32::from_le_bytes(raw[..4].try_into().unwrap()), i32::from_be_bytes(raw[..4].try_into().unwrap())];
    if sizeof_hdr.contains(&540) {
        return Err(header_err(
            path,
            "NIfTI-2 (sizeof_hdr 540) is not supported; expected NIfTI-1 (sizeof_hdr 348); convert it to NIfTI-1",
        ));
    }
    if !sizeof_hdr.contains(&348) {
        return Err(header_err(path, format!("not a NIfTI-1 file: sizeof_hdr is {} (expected 348)", sizeof_hdr[0])));
    }
    let h = ::nifti::NiftiHeader::from_reader(&raw[..])
        .map_err(|e| header_err(path, format!("not a NIfTI-1 file ({e}); expected the magic \"n+1\" or \"ni1\"")))?;
    let big_endian = h.endianness == ::nifti::Endianness::Big;
    let pair = &h.magic == b"ni1\0";
    // The nifti crate takes the byte order from dim[0]; sizeof_hdr says it too.
    // Where they disagree dim[0] is out of range, and is reported as stored.
    let stored_little = sizeof_hdr[0] == 348;
    let dim0 = if stored_little { i16::from_le_bytes([raw[40], raw[41]]) } else { i16::from_be_bytes([raw[40], raw[41]]) };
    if !(1..=7).contains(&dim0) || big_endian == stored_little {
        return Err(header_err(path, format!("dim[0] is {dim0} (expected 1 to 7 dimensions)")));
    }
    let ndim = dim0 as usize;
    // dim[] is int16 in the format.
    if let Some(k) = (1..=ndim).find(|&k| (h.dim[k] as i16) < 1) {
        return Err(header_err(path, format!("dim[{k}] is {} (expected 1 or more)", h.dim[k] as i16)));
    }
    let dims3: [u64; 3] = std::array::from_fn(|i| if i < ndim { h.dim[i + 1] as u64 } else { 1 });
    let dims = check_dims(path, dims3, limits)?;
    let mut volumes = 1u64;
    for &d in &h.dim[4..=ndim.max(3)] {
        if d == 0 || d > i16::MAX as u16 {
            return Err(header_err(path, format!("dims {:?} beyond the third are not valid (each must be >= 1)", &h.dim[1..=ndim])));
        }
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
    let expected = byte_count(path, dims, ty)?;
    crate::volume::progress::begin("reading", expected);
    let total = expected.checked_mul(volumes).ok_or_else(|| header_err(path, "the header's dims overflow a 64-bit byte count"))?;
    let vox = h.vox_offset;
    if !vox.is_finite() || vox < 0.0 || vox.fract() != 0.0 || (!pair && vox < HEADER_LEN as f32) || vox > 1e12 {
        return Err(header_err(
            path,
            format!("vox_offset {vox} is not valid (expected a whole number >= {})", if pair { 0 } else { HEADER_LEN }),
        ));
    }
    let offset = vox as u64;
    let (slope, inter) = (h.scl_slope, h.scl_inter);
    if !slope.is_finite() || (slope != 0.0 && !inter.is_finite()) {
        return Err(header_err(path, format!("scl_slope {slope} / scl_inter {inter} are not finite")));
    }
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
                what: format!("dims {:?} of {ty} after vox_offset {offset}", &h.dim[1..=ndim]),
            });
        }
        let mut b = Vec::with_capacity(expected as usize);
        read_at(&data_path, offset, expected, &mut b)?;
        b
    };
    let mut notes = Vec::new();
    if volumes > 1 {
        notes.push(format!("{ndim}D file: opened volume 1 of {volumes}"));
    }
    let (s, i) = if slope != 0.0 { (slope as f64, inter as f64) } else { (1.0, 0.0) };
    if (s, i) != (1.0, 0.0) {
        notes.push(format!("NIfTI scl_slope {slope} and scl_inter {inter} applied"));
    }
    if big_endian {
        notes.push("big-endian NIfTI-1".into());
    }
    let pix: [f64; 3] = std::array::from_fn(|k| if k < ndim { h.pixdim[k + 1] as f64 } else { 1.0 });
    let spacing = sanitize_spacing(pix, "pixdim", &mut notes);
    let values = decode_values(path, &bytes, dims, ty, big_endian, s, i)?;
    Ok(ScalarField { dims, spacing, values, frames: 1, stored_type: ty, notes })
}

#[cfg(test)]
mod tests {
    use super::super::load_scalar;
    use super::super::test_util::{data, err_names, gz};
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
        // 4D: two volumes of 2x3x2, first one opened.
        let p = dir.path().join("four.nii.gz");
        std::fs::write(&p, gz(&nii(false, &[2, 3, 2, 2], &vals, 1.0, 0.0))).unwrap();
        let f = load_scalar(&p, &l).unwrap().unwrap();
        assert_eq!(f.dims, [2, 3, 2]);
        assert_eq!(f.values.len(), 12);
        assert_eq!(f.values[11], vals[11] as f32);
        assert!(f.notes.iter().any(|n| n == "4D file: opened volume 1 of 2"), "{:?}", f.notes);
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
        let write = |name: &str, bytes: &[u8]| {
            let p = dir.path().join(name);
            std::fs::write(&p, bytes).unwrap();
            p
        };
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
}
