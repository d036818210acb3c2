//! MetaImage (ITK's MetaIO): `.mha` (header and data in one file, `ElementDataFile = LOCAL`)
//! and `.mhd` with a separate data file.
//!
//! The header is `Key = Value` lines up to `ElementDataFile`, which must come last (keys are
//! matched case-insensitively). Read: `NDims` (3, or 4: the fourth axis, the slowest, is time and
//! all its frames are read, SPEC §8), `DimSize`, `ElementType` (MET_UCHAR, MET_CHAR,
//! MET_USHORT, MET_SHORT, MET_UINT, MET_INT, MET_FLOAT, MET_DOUBLE), `ElementSpacing` (else
//! `ElementSize`), `ElementByteOrderMSB` / `BinaryDataByteOrderMSB`, `CompressedData` (a zlib
//! stream), `HeaderSize` (bytes to skip in the data file; -1: the data is its last bytes, raw
//! only), `ElementNumberOfChannels` (must be 1), `CompressedDataSize` (more than the bytes
//! after the header is refused; less, which ITK reads, is opened with a note when the zlib stream
//! inflates to exactly the voxels). `ElementDataFile = LIST` and file patterns (a name with `%`) are refused
//! with a message; a name with spaces is one file, as in MetaIO. `TransformMatrix` (or
//! `Orientation`, `Rotation`) gives the orientation the slice views show (issue 25, LPS); without
//! one, `AnatomicalOrientation` (letters naming where each axis comes from, as ITK reads them).

use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use crate::volume::orientation::Orientation;

use super::layout::{DataLayout, Stored};
use super::{
    FieldExtras, FormatError, LoadLimits, ScalarField, ScalarType, byte_count, check_dims, check_frames, check_inflatable, decode_scalar,
    file_len, header_err, io_err, load_plain, read_decompressed, sanitize_spacing,
};

const MAX_HEADER: u64 = 1 << 20;

fn met_type(name: &str) -> Option<ScalarType> {
    Some(match name.to_ascii_uppercase().as_str() {
        "MET_UCHAR" => ScalarType::U8,
        "MET_CHAR" => ScalarType::I8,
        "MET_USHORT" => ScalarType::U16,
        "MET_SHORT" => ScalarType::I16,
        "MET_UINT" => ScalarType::U32,
        "MET_INT" => ScalarType::I32,
        "MET_FLOAT" => ScalarType::F32,
        "MET_DOUBLE" => ScalarType::F64,
        _ => return None,
    })
}

fn parse_bool(path: &Path, key: &str, v: &str) -> Result<bool, FormatError> {
    match v.to_ascii_lowercase().as_str() {
        "true" | "1" => Ok(true),
        "false" | "0" => Ok(false),
        _ => Err(header_err(path, format!("{key} = {v:?}; expected True or False"))),
    }
}

/// What a MetaImage header says, its sizes checked: shared by [`load`] and [`layout`].
struct Plan {
    dims: [u32; 3],
    frames: u32,
    ty: ScalarType,
    msb: bool,
    spacing: [f32; 3],
    notes: Vec<String>,
    /// From `TransformMatrix`, else `AnatomicalOrientation`.
    orientation: Option<Orientation>,
    expected: u64,
    data_path: PathBuf,
    /// Where the data (raw) or the zlib stream begins in `data_path`.
    start: u64,
    compressed: bool,
    /// The bytes from `start` to the end of `data_path`, and `CompressedDataSize`.
    stream: u64,
    compressed_size: Option<u64>,
}

/// Where a MetaImage file's values lie (issue 28): the header parse of [`load`].
pub fn layout(path: &Path, limits: &LoadLimits) -> Result<DataLayout, FormatError> {
    let p = plan(path, limits)?;
    let stored = if p.compressed {
        Stored::Deflated { file: p.data_path, offset: p.start, skip: 0, zlib: true, ends: true }
    } else {
        Stored::Plain { file: p.data_path, offset: p.start }
    };
    let (dims, frames, ty, big_endian, spacing, notes) = (p.dims, p.frames, p.ty, p.msb, p.spacing, p.notes);
    Ok(DataLayout { header: path.to_owned(), dims, frames, ty, big_endian, slope: 1.0, inter: 0.0, spacing, notes, stored })
}

/// Loads a `.mha` or `.mhd` file.
pub fn load(path: &Path, limits: &LoadLimits) -> Result<ScalarField, FormatError> {
    let Plan { dims, frames, ty, msb, spacing, mut notes, orientation, expected, data_path, start, compressed, stream, compressed_size } =
        plan(path, limits)?;
    let values = if compressed {
        let mut f = std::fs::File::open(&data_path).map_err(io_err(&data_path))?;
        f.seek(SeekFrom::Start(start)).map_err(io_err(&data_path))?;
        let bytes = read_decompressed(&data_path, "zlib", flate2::read::ZlibDecoder::new(BufReader::new(f)), expected, false)?;
        // Less (a real .mha that ITK reads has one a few KB off) is opened, with
        // a note, once the stream has inflated to exactly the voxels.
        if let Some(size) = compressed_size.filter(|&size| size < stream) {
            notes.push(format!(
                "CompressedDataSize {size} is less than the {stream} bytes after the header; the zlib stream inflates to exactly the {expected} bytes of the voxels: opened"
            ));
        }
        decode_scalar(path, &bytes, dims, ty, msb, 1.0, 0.0)?
    } else {
        load_plain(path, &data_path, start, expected, dims, ty, msb, (1.0, 0.0))?
    };
    Ok(ScalarField { dims, spacing, values, frames, stored_type: ty, notes, extras: FieldExtras { orientation, ..FieldExtras::default() } })
}

/// The header of a `.mha` or `.mhd` file parsed and checked against its data file.
fn plan(path: &Path, limits: &LoadLimits) -> Result<Plan, FormatError> {
    let mut head = Vec::new();
    std::fs::File::open(path).map_err(io_err(path))?.take(MAX_HEADER).read_to_end(&mut head).map_err(io_err(path))?;
    let bad = |msg: String| header_err(path, msg);
    let (mut ndims, mut dim_size, mut ty, mut spacing, mut size) = (None, None, None, None, None);
    let (mut msb, mut compressed, mut header_size, mut data_file, mut channels) = (false, false, 0i64, None, 1u64);
    let (mut compressed_size, mut transform, mut anatomical) = (None, None::<Vec<f64>>, None::<String>);
    let mut pos = 0usize;
    while pos < head.len() {
        let end = head[pos..].iter().position(|&b| b == b'\n').map_or(head.len(), |k| pos + k);
        let line = String::from_utf8_lossy(&head[pos..end]).trim().to_string();
        pos = (end + 1).min(head.len());
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let Some((key, value)) = line.split_once('=') else {
            return Err(bad(format!("header line {line:?} is not \"Key = Value\"")));
        };
        let (key, value) = (key.trim(), value.trim());
        let nums = || -> Result<Vec<f64>, FormatError> {
            value
                .split_whitespace()
                .map(|t| t.parse::<f64>().map_err(|_| header_err(path, format!("{key}: {t:?} is not a number"))))
                .collect()
        };
        let whole = |t: &str| t.parse::<u64>().map_err(|_| header_err(path, format!("{key}: {t:?} is not a whole number >= 0")));
        match key.to_ascii_lowercase().as_str() {
            "ndims" => ndims = Some(whole(value)?),
            "dimsize" => dim_size = Some(value.split_whitespace().map(whole).collect::<Result<Vec<_>, _>>()?),
            "elementtype" => {
                ty = Some(met_type(value).ok_or_else(|| {
                    bad(format!("ElementType {value:?} is not supported; expected MET_UCHAR, MET_CHAR, MET_USHORT, MET_SHORT, MET_UINT, MET_INT, MET_FLOAT or MET_DOUBLE"))
                })?)
            }
            "elementspacing" => spacing = Some(nums()?),
            "transformmatrix" | "orientation" | "rotation" => transform = Some(nums()?),
            "anatomicalorientation" => anatomical = Some(value.to_string()),
            "elementsize" => size = Some(nums()?),
            "elementbyteordermsb" | "binarydatabyteordermsb" => msb = parse_bool(path, key, value)?,
            "compresseddata" => compressed = parse_bool(path, key, value)?,
            "compresseddatasize" => compressed_size = Some(whole(value)?),
            "headersize" => header_size = value.parse::<i64>().ok().filter(|&h| h >= -1).ok_or_else(|| bad(format!("HeaderSize {value:?}; expected -1 or more")))?,
            "elementnumberofchannels" => channels = whole(value)?,
            "objecttype" if !value.eq_ignore_ascii_case("image") => return Err(bad(format!("ObjectType {value:?}; expected Image"))),
            "elementdatafile" => {
                data_file = Some(value.to_string());
                break;
            }
            _ => {}
        }
    }
    let data_offset = pos as u64;
    let data_file = data_file.ok_or_else(|| bad(format!("no ElementDataFile line within the first {MAX_HEADER} bytes")))?;
    let ndims = ndims.ok_or_else(|| bad("no NDims".into()))?;
    let dim_size = dim_size.ok_or_else(|| bad("no DimSize".into()))?;
    let ty = ty.ok_or_else(|| bad("no ElementType".into()))?;
    if !(ndims == 3 || ndims == 4) || dim_size.len() as u64 != ndims {
        return Err(bad(format!("NDims {ndims}, DimSize {dim_size:?}; expected a 3D image (or 4D: x y z, then time)")));
    }
    if channels != 1 {
        return Err(bad(format!("ElementNumberOfChannels {channels}; expected 1 (a scalar image)")));
    }
    let dims = check_dims(path, [dim_size[0], dim_size[1], dim_size[2]], limits)?;
    // NDims 4: the fourth axis, the slowest, is time (SPEC §8).
    let frames = check_frames(path, dims, dim_size.get(3).copied().unwrap_or(1), limits)?;
    let expected = byte_count(path, dims, ty)?
        .checked_mul(frames as u64)
        .ok_or_else(|| bad(format!("DimSize {dim_size:?} of {ty} overflows a 64-bit byte count")))?;
    crate::volume::progress::begin("reading", expected);
    let mut notes = Vec::new();
    if frames > 1 {
        notes.push(format!("4D MetaImage: {frames} frames"));
    }
    let raw_spacing = match (&spacing, &size) {
        (Some(s), _) | (None, Some(s)) if s.len() as u64 == ndims => [s[0], s[1], s[2]],
        (Some(s), _) | (None, Some(s)) => return Err(bad(format!("{} spacing values for NDims {ndims}", s.len()))),
        (None, None) => [1.0; 3],
    };
    let spacing = sanitize_spacing(raw_spacing, "the MetaImage header", &mut notes);
    let orientation = match (transform, anatomical) {
        (Some(m), _) => orientation(&m, ndims as usize),
        (None, Some(code)) => anatomical_orientation(&code, ndims as usize, &mut notes),
        (None, None) => None,
    };
    let (data_path, start): (PathBuf, u64) = if data_file.eq_ignore_ascii_case("LOCAL") {
        (path.to_owned(), data_offset)
    } else if data_file.split_whitespace().next().is_some_and(|w| w.eq_ignore_ascii_case("LIST")) || data_file.contains('%') {
        return Err(bad(format!(
            "ElementDataFile = {data_file}: lists and file patterns are not supported; expected LOCAL or one file name"
        )));
    } else {
        let p = Path::new(&data_file);
        (if p.is_absolute() { p.to_owned() } else { path.parent().unwrap_or(Path::new(".")).join(p) }, 0)
    };
    let len = file_len(&data_path)?;
    let (start, stream) = if compressed {
        if header_size == -1 {
            return Err(bad("HeaderSize -1 with CompressedData is not supported".into()));
        }
        let start = start.saturating_add(header_size as u64);
        let stream = len.saturating_sub(start);
        // More than the bytes after the header is refused: a reader that trusts it reads past the data.
        if let Some(size) = compressed_size.filter(|&size| size > stream) {
            return Err(FormatError::Size {
                path: data_path.clone(),
                actual: stream,
                expected: size,
                what: "CompressedDataSize of the zlib stream".into(),
            });
        }
        check_inflatable(&data_path, len.saturating_sub(start), expected)?;
        (start, stream)
    } else {
        let start = if header_size == -1 { len.saturating_sub(expected).max(start) } else { start.saturating_add(header_size as u64) };
        let actual = len.saturating_sub(start);
        if actual != expected {
            return Err(FormatError::Size { path: data_path.clone(), actual, expected, what: format!("DimSize {dim_size:?} of {ty}") });
        }
        (start, actual)
    };
    Ok(Plan { dims, frames, ty, msb, spacing, notes, orientation, expected, data_path, start, compressed, stream, compressed_size })
}

/// Where the voxel axes point (issue 25): ITK's `TransformMatrix` (alias `Orientation`,
/// `Rotation`) of an `ndims` image, in LPS, axis after axis: entries `n a .. n a + 2` are voxel
/// axis a's direction (as ITK's MetaImageIO sets its image direction). A 4D image's first three
/// axes are read. `AnatomicalOrientation` is read only without it ([`anatomical_orientation`]).
fn orientation(m: &[f64], ndims: usize) -> Option<Orientation> {
    if ndims < 3 || m.len() != ndims * ndims {
        return None;
    }
    Orientation::from_lps_columns(std::array::from_fn(|a| std::array::from_fn(|i| m[ndims * a + i])))
}

/// `AnatomicalOrientation` of an `ndims` image (issue 25), used when there is no
/// `TransformMatrix`: a letter for each axis naming where it comes from, as MetaIO's
/// `MET_ORIENTATION_RL` ("R": right to left) and ITK's MetaImageIO read it, so `RAI` is LPS
/// ([`Orientation::from_origin_letters`]). A 4D image's fourth letter (time, often `?`) is
/// ignored. A code that names no orientation leaves it unknown, with a note.
fn anatomical_orientation(code: &str, ndims: usize, notes: &mut Vec<String>) -> Option<Orientation> {
    let spatial: String = code.trim().chars().take(if ndims == 4 { 3 } else { usize::MAX }).collect();
    match Orientation::from_origin_letters(&spatial) {
        Ok(o) => Some(o),
        Err(e) => {
            notes.push(format!("AnatomicalOrientation {e}: orientation unknown"));
            None
        }
    }
}

#[cfg(test)]
mod tests {

    use super::super::load_scalar;
    use super::super::test_util::{data, err_names, integer_cases, write_in, zlib};
    use super::*;

    fn mha(fields: &str, data: &[u8]) -> Vec<u8> {
        let mut f = format!("ObjectType = Image\nNDims = 3\n{fields}ElementDataFile = LOCAL\n").into_bytes();
        f.extend(data);
        f
    }

    #[test]
    fn head_mr_volume() {
        let f = load_scalar(&data("scalar/HeadMRVolume.mhd"), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!(f.dims, [48, 62, 42]);
        assert_eq!(f.spacing, [4.0; 3]);
        assert_eq!(f.stored_type, ScalarType::U8);
        assert_eq!(f.min_max(), (0.0, 255.0));
    }

    #[test]
    fn orientation_from_transform_matrix() {
        assert_eq!(load_scalar(&data("scalar/HeadMRVolume.mhd"), &LoadLimits::default()).unwrap().unwrap().extras.orientation, None);
        let dir = tempfile::tempdir().unwrap();
        let open = |name: &str, fields: &str| {
            let p = write_in(dir.path(), name, &mha(&format!("DimSize = 1 1 1\nElementType = MET_UCHAR\n{fields}"), &[5]));
            load_scalar(&p, &LoadLimits::default()).unwrap().unwrap().extras.orientation.map(|o| o.code())
        };
        assert_eq!(open("id.mha", "TransformMatrix = 1 0 0 0 1 0 0 0 1\n").as_deref(), Some("LPS"));
        // A coronal image as ITK writes it: x to the left, y inferior, z anterior.
        assert_eq!(open("cor.mha", "TransformMatrix = 1 0 0 0 0 -1 0 -1 0\n").as_deref(), Some("LIA"));
        assert_eq!(open("rot.mha", "Rotation = -1 0 0 0 -1 0 0 0 1\n").as_deref(), Some("RAS"));
        assert_eq!(open("flat.mha", "TransformMatrix = 1 0 0 1 0 0 0 0 1\n"), None, "degenerate");
        assert_eq!(open("short.mha", "TransformMatrix = 1 0 0 0 1 0\n"), None);
    }

    #[test]
    fn orientation_from_anatomical_orientation_without_a_transform_matrix() {
        let dir = tempfile::tempdir().unwrap();
        let open = |name: &str, fields: &str| {
            let p = write_in(dir.path(), name, &mha(&format!("DimSize = 1 1 1\nElementType = MET_UCHAR\n{fields}"), &[5]));
            let f = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
            (f.extras.orientation.map(|o| o.code()), f.notes)
        };
        // The letters say where each axis comes from: RAI is x toward L, y toward P, z toward S.
        assert_eq!(open("rai.mha", "AnatomicalOrientation = RAI\n"), (Some("LPS".into()), vec![]));
        assert_eq!(open("lps.mha", "AnatomicalOrientation = LPS\n"), (Some("RAI".into()), vec![]));
        // A TransformMatrix wins over the letters.
        assert_eq!(open("both.mha", "TransformMatrix = -1 0 0 0 -1 0 0 0 1\nAnatomicalOrientation = RAI\n").0.as_deref(), Some("RAS"));
        // A bad code: a warning naming it, the orientation unknown, the file open.
        for (name, code) in [("bad.mha", "RXI"), ("twice.mha", "RLI"), ("unknown.mha", "???")] {
            let (o, notes) = open(name, &format!("AnatomicalOrientation = {code}\n"));
            assert_eq!(o, None, "{code}");
            assert!(notes.len() == 1 && notes[0].contains(code) && notes[0].contains("orientation unknown"), "{code}: {notes:?}");
        }
    }

    #[test]
    fn both_byte_orders_zlib_and_element_size() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        let vals = [1u16, 2, 65535, 256];
        for (msb, bytes) in [("False", vals.map(u16::to_le_bytes)), ("True", vals.map(u16::to_be_bytes))] {
            let p = dir.path().join(format!("t{msb}.mha"));
            let fields = format!("DimSize = 2 1 2\nElementType = MET_USHORT\nElementSize = 1 2 3\nBinaryDataByteOrderMSB = {msb}\n");
            std::fs::write(&p, mha(&fields, &bytes.concat())).unwrap();
            let f = load_scalar(&p, &l).unwrap().unwrap();
            assert_eq!((f.dims, f.spacing), ([2, 1, 2], [1.0, 2.0, 3.0]));
            assert_eq!(f.values, [1.0, 2.0, 65535.0, 256.0]);
            // The same, zlib-compressed, with ElementSpacing winning over ElementSize.
            let p = dir.path().join(format!("z{msb}.mha"));
            let fields = format!("{fields}ElementSpacing = 0.5 0.5 0.5\nCompressedData = True\n");
            std::fs::write(&p, mha(&fields, &zlib(&bytes.concat()))).unwrap();
            let f = load_scalar(&p, &l).unwrap().unwrap();
            assert_eq!((f.spacing, f.values.to_vec()), ([0.5; 3], vec![1.0, 2.0, 65535.0, 256.0]));
        }
        // A signed type, big-endian double.
        let p = dir.path().join("d.mha");
        let d: Vec<u8> = [-1.25f64, 3e300].iter().flat_map(|v| v.to_be_bytes()).collect();
        std::fs::write(&p, mha("DimSize = 1 1 2\nElementType = MET_DOUBLE\nElementByteOrderMSB = True\n", &d)).unwrap();
        // 3e300 does not fit f32: refused as infinite.
        let msg = err_names(load_scalar(&p, &l).unwrap(), "d.mha");
        assert!(msg.contains("voxel 1"), "{msg}");
    }

    fn mha4(fields: &str, data: &[u8]) -> Vec<u8> {
        let mut f = format!("ObjectType = Image\nNDims = 4\n{fields}ElementDataFile = LOCAL\n").into_bytes();
        f.extend(data);
        f
    }

    #[test]
    fn four_d_frames() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        let vals: Vec<u8> = (0..2 * 2 * 3).flat_map(|v: i16| (v * 10 - 50).to_le_bytes()).collect();
        let fields = "DimSize = 2 2 1 3\nElementType = MET_SHORT\nElementSpacing = 0.5 0.5 2 1\n";
        let p = dir.path().join("t.mha");
        std::fs::write(&p, mha4(fields, &vals)).unwrap();
        let f = load_scalar(&p, &l).unwrap().unwrap();
        assert_eq!((f.dims, f.frames, f.spacing), ([2, 2, 1], 3, [0.5, 0.5, 2.0]));
        assert_eq!(f.values, (0..12).map(|v| (v * 10 - 50) as f32).collect::<Vec<_>>());
        assert!(f.notes.iter().any(|n| n == "4D MetaImage: 3 frames"), "{:?}", f.notes);
        // zlib-compressed, the same values.
        let z = format!("{fields}CompressedData = True\n");
        std::fs::write(&p, mha4(&z, &zlib(&vals))).unwrap();
        assert_eq!(load_scalar(&p, &l).unwrap().unwrap().values, f.values);
        // A frame short; NDims 4 with three sizes; beyond the limits.
        std::fs::write(&p, mha4(fields, &vals[..16])).unwrap();
        let msg = err_names(load_scalar(&p, &l).unwrap(), "t.mha");
        assert!(msg.contains("16 bytes of data, but the header says 24 bytes (DimSize [2, 2, 1, 3] of int16)"), "{msg}");
        std::fs::write(&p, mha4("DimSize = 2 2 1\nElementType = MET_SHORT\n", &vals)).unwrap();
        let msg = err_names(load_scalar(&p, &l).unwrap(), "t.mha");
        assert!(msg.contains("expected a 3D image (or 4D"), "{msg}");
        std::fs::write(&p, mha4(fields, &vals)).unwrap();
        let msg = err_names(load_scalar(&p, &LoadLimits { max_voxels: 11, max_dim: 4096 }).unwrap(), "t.mha");
        assert!(msg.contains("3 frames of [2, 2, 1] are 12 voxels"), "{msg}");
    }

    #[test]
    fn bad_files() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        let write = |name: &str, bytes: &[u8]| write_in(dir.path(), name, bytes);
        let base = "DimSize = 2 2 2\nElementType = MET_SHORT\n";
        assert!(load_scalar(&write("ok.mha", &mha(base, &[0; 16])), &l).unwrap().is_ok());
        err_names(load_scalar(&write("short.mha", &mha(base, &[0; 15])), &l).unwrap(), "short.mha");
        err_names(load_scalar(&write("long.mha", &mha(base, &[0; 17])), &l).unwrap(), "long.mha");
        let huge = "DimSize = 99999999999999999999 2 2\nElementType = MET_SHORT\n";
        err_names(load_scalar(&write("huge.mha", &mha(huge, &[0; 16])), &l).unwrap(), "huge.mha");
        let big = "DimSize = 4096 4096 4096\nElementType = MET_SHORT\n";
        err_names(load_scalar(&write("big.mha", &mha(big, &[0; 16])), &l).unwrap(), "big.mha");
        let ty = "DimSize = 2 2 2\nElementType = MET_LONG_LONG\n";
        err_names(load_scalar(&write("type.mha", &mha(ty, &[0; 64])), &l).unwrap(), "type.mha");
        err_names(load_scalar(&write("nodata.mha", b"NDims = 3\nDimSize = 2 2 2\n"), &l).unwrap(), "nodata.mha");
        // zlib: truncated, corrupt, too long, bomb.
        let zb = format!("{base}CompressedData = True\n");
        let z = zlib(&[3u8; 16]);
        err_names(load_scalar(&write("trunc.mha", &mha(&zb, &z[..z.len() - 5])), &l).unwrap(), "trunc.mha");
        let mut c = z.clone();
        c[0] = 0x12;
        err_names(load_scalar(&write("corrupt.mha", &mha(&zb, &c)), &l).unwrap(), "corrupt.mha");
        err_names(load_scalar(&write("more.mha", &mha(&zb, &zlib(&[3u8; 64]))), &l).unwrap(), "more.mha");
        // CompressedDataSize must be the stream's length.
        let sized = |n: usize| format!("{zb}CompressedDataSize = {n}\n");
        assert!(load_scalar(&write("sized.mha", &mha(&sized(z.len()), &z)), &l).unwrap().is_ok());
        // More than the data: refused; less: opened with a note when the stream inflates exactly.
        let msg = err_names(load_scalar(&write("sizebig.mha", &mha(&sized(z.len() + 100), &z)), &l).unwrap(), "sizebig.mha");
        assert!(msg.contains(&format!("{} bytes of data, but the header says {}", z.len(), z.len() + 100)), "{msg}");
        let f = load_scalar(&write("sizesmall.mha", &mha(&sized(z.len() - 10), &z)), &l).unwrap().unwrap();
        assert_eq!(f.values, [3.0 * 256.0 + 3.0; 8]);
        let note = format!("CompressedDataSize {} is less than the {} bytes after the header", z.len() - 10, z.len());
        assert!(f.notes.iter().any(|n| n.starts_with(&note)), "{:?}", f.notes);
        // ... but a stream that inflates short is still refused, whatever CompressedDataSize says.
        let short = zlib(&[3u8; 15]);
        let msg = err_names(load_scalar(&write("sizeshort.mha", &mha(&sized(short.len() - 4), &short)), &l).unwrap(), "sizeshort.mha");
        assert!(msg.contains("the zlib stream ends after 15 bytes; the header says 16 bytes"), "{msg}");
        let bomb = "DimSize = 1024 1024 1024\nElementType = MET_SHORT\nCompressedData = True\n";
        err_names(load_scalar(&write("bomb.mha", &mha(bomb, &z)), &l).unwrap(), "bomb.mha");
        // A detached data file that is missing or the wrong size.
        let p = write("det.mhd", format!("NDims = 3\n{base}ElementDataFile = det.raw\n").as_bytes());
        err_names(load_scalar(&p, &l).unwrap(), "det.raw");
        write("det.raw", &[0; 10]);
        err_names(load_scalar(&p, &l).unwrap(), "det.raw");
        // A name with spaces is one file (MetaIO reads a list only after LIST, a pattern only with %).
        write("my data.raw", &[0; 16]);
        let p = write("spaced.mhd", format!("NDims = 3\n{base}ElementDataFile = my data.raw\n").as_bytes());
        assert!(load_scalar(&p, &l).unwrap().is_ok());
        let p = write("list.mhd", format!("NDims = 3\n{base}ElementDataFile = LIST 2D\n").as_bytes());
        let msg = err_names(load_scalar(&p, &l).unwrap(), "list.mhd");
        assert!(msg.contains("not supported"), "{msg}");
    }

    #[test]
    fn header_size_skips_bytes_or_takes_the_last_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        let vals: Vec<u8> = [-300i16, 7, 32767, -1, 0, 1234, -32768, 99].iter().flat_map(|v| v.to_le_bytes()).collect();
        let want = [-300.0, 7.0, 32767.0, -1.0, 0.0, 1234.0, -32768.0, 99.0];
        let base = "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_SHORT\n";
        let write = |name: &str, bytes: &[u8]| std::fs::write(dir.path().join(name), bytes).unwrap();
        // A positive HeaderSize: that many bytes of the detached file are skipped. The junk is
        // made of values a loader that reads from the wrong offset would return.
        let mut raw = vec![0x11u8; 7];
        raw.extend(&vals);
        write("skip.raw", &raw);
        write("skip.mhd", format!("{base}HeaderSize = 7\nElementDataFile = skip.raw\n").as_bytes());
        let f = load_scalar(&dir.path().join("skip.mhd"), &l).unwrap().unwrap();
        assert_eq!(f.values, want);
        // One byte more or less than HeaderSize + data is an error naming the data file.
        raw.push(0);
        write("skip.raw", &raw);
        let msg = err_names(load_scalar(&dir.path().join("skip.mhd"), &l).unwrap(), "skip.raw");
        assert!(msg.contains("17 bytes of data, but the header says 16 bytes"), "{msg}");
        write("skip.raw", &raw[..raw.len() - 2]);
        err_names(load_scalar(&dir.path().join("skip.mhd"), &l).unwrap(), "skip.raw");
        // HeaderSize = -1 (MetaIO): the data are the last bytes of the file, whatever precedes them.
        for junk in [0usize, 1, 13, 300] {
            let mut raw = vec![0x5Au8; junk];
            raw.extend(&vals);
            write("tail.raw", &raw);
            write("tail.mhd", format!("{base}HeaderSize = -1\nElementDataFile = tail.raw\n").as_bytes());
            let f = load_scalar(&dir.path().join("tail.mhd"), &l).unwrap().unwrap();
            assert_eq!(f.values, want, "{junk} bytes before the data");
            // The same in one .mha: the bytes between the header and the data are skipped.
            let mut mha = format!("{base}HeaderSize = -1\nElementDataFile = LOCAL\n").into_bytes();
            mha.extend(vec![0x5Au8; junk]);
            mha.extend(&vals);
            write("tail.mha", &mha);
            let f = load_scalar(&dir.path().join("tail.mha"), &l).unwrap().unwrap();
            assert_eq!(f.values, want, ".mha, {junk} bytes before the data");
        }
        // A file shorter than the data is an error, not a read before its start.
        write("tail.raw", &vals[..15]);
        let msg = err_names(load_scalar(&dir.path().join("tail.mhd"), &l).unwrap(), "tail.raw");
        assert!(msg.contains("15 bytes of data, but the header says 16 bytes"), "{msg}");
        let mut mha = format!("{base}HeaderSize = -1\nElementDataFile = LOCAL\n").into_bytes();
        mha.extend(&vals[..15]);
        write("short.mha", &mha);
        let msg = err_names(load_scalar(&dir.path().join("short.mha"), &l).unwrap(), "short.mha");
        assert!(msg.contains("15 bytes of data, but the header says 16 bytes"), "{msg}");
        // Below -1 is refused.
        write("bad.mhd", format!("{base}HeaderSize = -2\nElementDataFile = tail.raw\n").as_bytes());
        let msg = err_names(load_scalar(&dir.path().join("bad.mhd"), &l).unwrap(), "bad.mhd");
        assert!(msg.contains("HeaderSize \"-2\"; expected -1 or more"), "{msg}");
    }

    #[test]
    fn met_char_int_and_uint_values_both_byte_orders() {
        let dir = tempfile::tempdir().unwrap();
        for (ty, le, be, want) in integer_cases() {
            let met = match ty {
                ScalarType::I8 => "MET_CHAR",
                ScalarType::I32 => "MET_INT",
                ScalarType::U32 => "MET_UINT",
                _ => unreachable!(),
            };
            for (msb, bytes) in [("False", &le), ("True", &be)] {
                let p = dir.path().join(format!("{met}{msb}.mha"));
                std::fs::write(&p, mha(&format!("DimSize = 2 2 2\nElementType = {met}\nElementByteOrderMSB = {msb}\n"), bytes)).unwrap();
                let f = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
                assert_eq!((f.dims, f.stored_type), ([2, 2, 2], ty));
                assert_eq!(f.values, want, "{met} MSB {msb}");
            }
        }
    }
}
