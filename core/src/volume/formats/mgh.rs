//! FreeSurfer MGH (`.mgh`) and MGZ (`.mgz`, `.mgh.gz`: the same, gzipped), read by hand.
//!
//! The header is big-endian, 284 bytes: int32 version (1), width, height, depth, nframes, type
//! (0 uchar, 1 int32, 3 float32, 4 int16, 10 uint16), dof, then int16 goodRASflag and, used when
//! the flag is > 0, the spacing as 3 float32, then the direction cosines `Mdc` (RAS, read as the
//! orientation the slice views show, issue 25, not applied: SPEC §6 takes the axes as stored) and
//! the centre. The data follows at byte 284, big-endian, width
//! fastest, frames slowest; `nframes > 1` opens every frame (SPEC §8 "Time"). What follows the
//! data (the optional scan parameters TR, flip angle, TE, TI, FoV and the tags FreeSurfer and
//! nibabel append) is not read. A file shorter than the header says is an error.

use std::io::{BufReader, Read};
use std::path::Path;

use flate2::read::GzDecoder;

use crate::volume::orientation::Orientation;

use super::{
    FieldExtras, FormatError, LoadLimits, ScalarField, ScalarType, byte_count, check_dims, check_frames, check_inflatable, decode_scalar,
    file_len, header_err, io_err, load_plain, read_decompressed, sanitize_spacing,
};

/// Where the data starts.
pub const DATA_OFFSET: u64 = 284;

fn scalar_type(code: i32) -> Option<ScalarType> {
    Some(match code {
        0 => ScalarType::U8,
        1 => ScalarType::I32,
        3 => ScalarType::F32,
        4 => ScalarType::I16,
        10 => ScalarType::U16,
        _ => return None,
    })
}

/// Whether the file is gzipped: a `.mgz` or `.gz` name.
fn is_gz(path: &Path) -> bool {
    let name = path.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    name.ends_with(".mgz") || name.ends_with(".gz")
}

/// Loads a `.mgh`, `.mgz` or `.mgh.gz` file.
pub fn load(path: &Path, limits: &LoadLimits) -> Result<ScalarField, FormatError> {
    let gz = is_gz(path);
    let file = BufReader::new(std::fs::File::open(path).map_err(io_err(path))?);
    let mut reader: Box<dyn Read> = if gz { Box::new(GzDecoder::new(file)) } else { Box::new(file) };
    let mut head = Vec::with_capacity(DATA_OFFSET as usize);
    (&mut reader)
        .take(DATA_OFFSET)
        .read_to_end(&mut head)
        .map_err(|e| FormatError::Compressed { path: path.to_owned(), msg: format!("corrupt gzip stream in the header: {e}") })?;
    if head.len() < DATA_OFFSET as usize {
        return Err(header_err(path, format!("{} bytes is shorter than an MGH header ({DATA_OFFSET} bytes)", head.len())));
    }
    let int = |k: usize| i32::from_be_bytes(head[4 * k..4 * k + 4].try_into().unwrap());
    let float = |at: usize| f32::from_be_bytes(head[at..at + 4].try_into().unwrap());
    let version = int(0);
    if version != 1 {
        return Err(header_err(path, format!("not an MGH file: version {version} (expected 1)")));
    }
    let sizes = [int(1), int(2), int(3), int(4)];
    if let Some(k) = sizes.iter().position(|&s| s < 1) {
        let name = ["width", "height", "depth", "nframes"][k];
        return Err(header_err(path, format!("{name} is {} (expected 1 or more)", sizes[k])));
    }
    let dims = check_dims(path, [sizes[0] as u64, sizes[1] as u64, sizes[2] as u64], limits)?;
    let frames = check_frames(path, dims, sizes[3] as u64, limits)?;
    let code = int(5);
    let ty = scalar_type(code).ok_or_else(|| {
        header_err(path, format!("type {code} is not supported; expected 0 (uchar), 1 (int), 3 (float), 4 (short) or 10 (ushort)"))
    })?;
    let expected = byte_count(path, dims, ty)?
        .checked_mul(frames as u64)
        .ok_or_else(|| header_err(path, "the header's sizes overflow a 64-bit byte count"))?;
    crate::volume::progress::begin("reading", expected);
    let mut notes = Vec::new();
    let good_ras = i16::from_be_bytes([head[28], head[29]]);
    let spacing = if good_ras > 0 {
        sanitize_spacing(std::array::from_fn(|k| float(30 + 4 * k) as f64), "the MGH header", &mut notes)
    } else {
        notes.push("MGH goodRASflag is 0: no spacing in the header, 1 used".into());
        [1.0; 3]
    };
    let values = if gz {
        check_inflatable(path, file_len(path)?, DATA_OFFSET.saturating_add(expected))?;
        // The footer may follow the data in the same stream.
        decode_scalar(path, &read_decompressed(path, "gzip", reader, expected, true)?, dims, ty, true, 1.0, 0.0)?
    } else {
        let actual = file_len(path)?.saturating_sub(DATA_OFFSET);
        if actual < expected {
            let what = format!("{} x {} x {} x {frames} frames of {ty} after the {DATA_OFFSET}-byte header", dims[0], dims[1], dims[2]);
            return Err(FormatError::Size { path: path.to_owned(), actual, expected, what });
        }
        load_plain(path, path, DATA_OFFSET, expected, dims, ty, true, (1.0, 0.0))?
    };
    if frames > 1 {
        notes.push(format!("4D MGH: {frames} frames"));
    }
    // Mdc (bytes 42..78): x_r x_a x_s, y_r y_a y_s, z_r z_a z_s: each voxel axis's RAS direction.
    let orientation = (good_ras > 0)
        .then(|| Orientation::from_ras_columns(std::array::from_fn(|a| std::array::from_fn(|i| float(42 + 12 * a + 4 * i) as f64))))
        .flatten();
    Ok(ScalarField { dims, spacing, values, frames, stored_type: ty, notes, extras: FieldExtras { orientation, ..FieldExtras::default() } })
}

#[cfg(test)]
mod tests {
    use super::super::load_scalar;
    use super::super::test_util::{data, err_names, gz, write_in};
    use super::*;

    /// An MGH file: the header with these sizes, type and spacing, then `data` (big-endian bytes).
    fn mgh(sizes: [i32; 4], code: i32, spacing: Option<[f32; 3]>, data: &[u8]) -> Vec<u8> {
        let mut h = vec![0u8; DATA_OFFSET as usize];
        let mut put = |at: usize, b: &[u8]| h[at..at + b.len()].copy_from_slice(b);
        put(0, &1i32.to_be_bytes());
        for (k, s) in sizes.iter().enumerate() {
            put(4 + 4 * k, &s.to_be_bytes());
        }
        put(20, &code.to_be_bytes());
        if let Some(s) = spacing {
            put(28, &1i16.to_be_bytes());
            for (k, v) in s.iter().enumerate() {
                put(30 + 4 * k, &v.to_be_bytes());
            }
        }
        h.extend(data);
        h
    }

    #[test]
    fn orientation_from_mdc() {
        // nibabel aff2axcodes: short_5x4x3.mgh "RAS" (identity Mdc); test.mgz "SAR" (Mdc rows
        // (1,2,3), (2,3,1), (3,1,2): every axis more than 30 degrees off, so oblique).
        let short = load_scalar(&data("scalar/short_5x4x3.mgh"), &LoadLimits::default()).unwrap().unwrap().extras.orientation.unwrap();
        assert_eq!((short.code().as_str(), short.is_oblique()), ("RAS", false));
        let test = load_scalar(&data("scalar/test.mgz"), &LoadLimits::default()).unwrap().unwrap().extras.orientation.unwrap();
        assert_eq!((test.code().as_str(), test.is_oblique()), ("SAR", true));
        // goodRASflag 0: no orientation.
        let dir = tempfile::tempdir().unwrap();
        let p = write_in(dir.path(), "flat.mgh", &mgh([1, 1, 1, 1], 0, None, &[3]));
        assert_eq!(load_scalar(&p, &LoadLimits::default()).unwrap().unwrap().extras.orientation, None);
    }

    #[test]
    fn nibabel_mgz_two_frames_float() {
        // nibabel's tests/data/test.mgz: 3x4x5x2 float32, goodRASflag 1, a footer of tags after
        // the data. Expected values from nibabel get_fdata().
        let f = load_scalar(&data("scalar/test.mgz"), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!((f.dims, f.frames, f.spacing, f.stored_type), ([3, 4, 5], 2, [1.0; 3], ScalarType::F32));
        assert_eq!(f.values.len(), 120);
        let (lo, hi) = f.min_max();
        assert_eq!((lo, hi), (-2.4256153, 2.4723177));
        let sum: f64 = f.values.to_vec().iter().map(|&v| v as f64).sum();
        assert!((sum - -15.55657383496873).abs() < 1e-9, "{sum}");
        let at = |x: usize, y: usize, z: usize, t: usize| f.values.get(x + 3 * (y + 4 * (z + 5 * t)));
        assert_eq!(
            [at(0, 0, 0, 0), at(0, 0, 0, 1), at(1, 2, 3, 0), at(1, 2, 3, 1)],
            [1.2125552892684937f64 as f32, 0.9656998515129089f64 as f32, -0.30470070242881775f64 as f32, 0.0017987990286201239f64 as f32]
        );
        assert!(f.notes.iter().any(|n| n == "4D MGH: 2 frames"), "{:?}", f.notes);
    }

    #[test]
    fn nibabel_mgh_short_with_spacing() {
        // nibabel MGHImage(int16 5x4x3, affine diag(0.5, 1.5, 2)): v = 7 (x + 5 y + 20 z) - 100.
        let f = load_scalar(&data("scalar/short_5x4x3.mgh"), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!((f.dims, f.frames, f.spacing, f.stored_type), ([5, 4, 3], 1, [0.5, 1.5, 2.0], ScalarType::I16));
        let want: Vec<f32> = (0..60).map(|i| (7 * i - 100) as f32).collect();
        assert_eq!(f.values, want);
        assert_eq!(f.min_max(), (-100.0, 313.0));
    }

    #[test]
    fn built_here_types_gzip_and_trailing_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        let vals = [0u16, 1, 65535, 300];
        let be: Vec<u8> = vals.iter().flat_map(|v| v.to_be_bytes()).collect();
        let mut file = mgh([2, 1, 2, 1], 10, Some([0.25, 0.5, 4.0]), &be);
        file.extend([1u8; 20]);
        for name in ["u.mgh", "u.mgz", "u.mgh.gz"] {
            let p = dir.path().join(name);
            std::fs::write(&p, if name.ends_with(".mgh") { file.clone() } else { gz(&file) }).unwrap();
            let f = load_scalar(&p, &l).unwrap().unwrap();
            assert_eq!((f.dims, f.frames, f.spacing, f.stored_type), ([2, 1, 2], 1, [0.25, 0.5, 4.0], ScalarType::U16));
            assert_eq!(f.values, [0.0, 1.0, 65535.0, 300.0]);
        }
        // No goodRASflag: spacing 1, said in a note; uchar and int32 frames.
        let p = dir.path().join("flat.mgh");
        std::fs::write(&p, mgh([2, 1, 1, 3], 0, None, &[1, 2, 3, 4, 5, 6])).unwrap();
        let f = load_scalar(&p, &l).unwrap().unwrap();
        assert_eq!((f.dims, f.frames, f.spacing, &f.values.to_vec()[..]), ([2, 1, 1], 3, [1.0; 3], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0][..]));
        assert!(f.notes.iter().any(|n| n.contains("goodRASflag is 0")), "{:?}", f.notes);
        let ints: Vec<u8> = [-7i32, 1 << 20].iter().flat_map(|v| v.to_be_bytes()).collect();
        std::fs::write(&p, mgh([1, 1, 1, 2], 1, None, &ints)).unwrap();
        assert_eq!(load_scalar(&p, &l).unwrap().unwrap().values, [-7.0, 1048576.0]);
    }

    #[test]
    fn bad_files() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        let write = |name: &str, bytes: &[u8]| write_in(dir.path(), name, bytes);
        let good = mgh([2, 2, 2, 1], 4, Some([1.0; 3]), &[0; 16]);
        assert!(load_scalar(&write("ok.mgh", &good), &l).unwrap().is_ok());
        let msg = err_names(load_scalar(&write("short.mgh", &good[..good.len() - 1]), &l).unwrap(), "short.mgh");
        assert!(msg.contains("15 bytes of data, but the header says 16 bytes"), "{msg}");
        let msg = err_names(load_scalar(&write("tiny.mgh", &good[..100]), &l).unwrap(), "tiny.mgh");
        assert!(msg.contains("shorter than an MGH header"), "{msg}");
        let mut v2 = good.clone();
        v2[3] = 2;
        let msg = err_names(load_scalar(&write("v2.mgh", &v2), &l).unwrap(), "v2.mgh");
        assert!(msg.contains("version 2 (expected 1)"), "{msg}");
        let msg = err_names(load_scalar(&write("type.mgh", &mgh([2, 2, 2, 1], 2, None, &[0; 64])), &l).unwrap(), "type.mgh");
        assert!(msg.contains("type 2 is not supported"), "{msg}");
        let msg = err_names(load_scalar(&write("neg.mgh", &mgh([2, -2, 2, 1], 4, None, &[0; 16])), &l).unwrap(), "neg.mgh");
        assert!(msg.contains("height is -2"), "{msg}");
        let msg = err_names(load_scalar(&write("huge.mgh", &mgh([4096, 4096, 4096, 1], 4, None, &[0; 16])), &l).unwrap(), "huge.mgh");
        assert!(msg.contains("max_voxels"), "{msg}");
        let msg = err_names(load_scalar(&write("frames.mgh", &mgh([1024, 1024, 1024, 2], 0, None, &[0; 16])), &l).unwrap(), "frames.mgh");
        assert!(msg.contains("2 frames of [1024, 1024, 1024]"), "{msg}");
        // gzip: truncated, a bomb, not gzip at all.
        let z = gz(&good);
        err_names(load_scalar(&write("trunc.mgz", &z[..z.len() - 12]), &l).unwrap(), "trunc.mgz");
        err_names(load_scalar(&write("bomb.mgz", &gz(&mgh([1024, 1024, 512, 1], 0, None, &[]))), &l).unwrap(), "bomb.mgz");
        err_names(load_scalar(&write("plain.mgz", &good), &l).unwrap(), "plain.mgz");
        err_names(load_scalar(&dir.path().join("missing.mgz"), &l).unwrap(), "missing.mgz");
    }
}
