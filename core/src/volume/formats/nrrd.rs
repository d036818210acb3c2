//! NRRD (teem's "nearly raw raster data"), with a hand-written header parser.
//!
//! Reads `.nrrd` (header and data in one file, the data after the first blank line) and `.nhdr`
//! (a detached header) with `data file:` as one name, `LIST` (the names on the following header
//! lines) or a pattern `name.%03d min max step` (`%d`, `%i`, `%u` with an optional zero-padded
//! width); each data file then holds an equal share of the bytes. Fields: `dimension` (3, or 4:
//! with a first axis of size 1 it is read as 3D, else the fourth axis, the slowest, is time and
//! all its frames are read, SPEC §8), `type` (all of NRRD's aliases of the SPEC types: `uchar`, `short`,
//! `signed short`, `int16`, `float`, `double`, ...), `sizes`, `spacings` or else the lengths of
//! `space directions` (`space` beside `spacings` is accepted, as VTK does, though the NRRD spec
//! and ITK do not), `endian` (little when missing, with a note), `encoding` (`raw`, `gzip`/`gz`),
//! `byte skip` (-1 with raw: the data is the file's last bytes) and `line skip`. Other fields
//! (`kinds`, `space origin`, `key:=value` pairs, comments) are ignored. `space` (LPS, RAS, LAS or
//! their long names) with `space directions` gives the orientation shown in the slice views
//! (issue 25); other spaces give none. `ascii`, `hex` and `bzip2`
//! encodings and 64-bit integer types are refused with a message saying so.

use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use crate::volume::orientation::Orientation;

use super::layout::{DataLayout, Stored};
use super::{
    FieldExtras, FormatError, LoadLimits, ScalarField, ScalarType, byte_count, check_dims, check_frames, check_inflatable, decode_scalar,
    file_len, header_err, io_err, read_at, read_decompressed, sanitize_spacing,
};

/// Most bytes of a header (a `LIST` of many slice names fits).
const MAX_HEADER: u64 = 16 << 20;
/// Most data files of a `LIST` or pattern.
const MAX_FILES: u64 = 1 << 20;

/// The SPEC type of an NRRD `type:` value.
pub fn type_from_nrrd(name: &str) -> Option<ScalarType> {
    let n = name.split_whitespace().collect::<Vec<_>>().join(" ").to_ascii_lowercase();
    Some(match n.as_str() {
        "signed char" | "int8" | "int8_t" => ScalarType::I8,
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => ScalarType::U8,
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => ScalarType::I16,
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => ScalarType::U16,
        "int" | "signed int" | "int32" | "int32_t" => ScalarType::I32,
        "uint" | "unsigned int" | "uint32" | "uint32_t" => ScalarType::U32,
        "float" => ScalarType::F32,
        "double" => ScalarType::F64,
        _ => return None,
    })
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Encoding {
    Raw,
    Gzip,
}

/// Expands a `%d`-style pattern (one conversion, optional `0` flag and width) for `i`.
fn format_pattern(fmt: &str, i: i64) -> Option<String> {
    let start = fmt.find('%')?;
    let rest = &fmt[start + 1..];
    let zero = rest.starts_with('0');
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    let width: usize = if digits.is_empty() { 0 } else { digits.parse().ok().filter(|&w| w <= 32)? };
    let after = &rest[digits.len()..];
    let conv = after.chars().next()?;
    if !matches!(conv, 'd' | 'i' | 'u') || after[1..].contains('%') {
        return None;
    }
    let num = if zero { format!("{i:0width$}") } else { format!("{i:width$}") };
    Some(format!("{}{num}{}", &fmt[..start], &after[1..]))
}

/// The vectors of `space directions` as written, each its components
/// (`None` for `none`); `None` when the text is not such a list.
fn direction_tuples(s: &str) -> Option<Vec<Option<Vec<f64>>>> {
    let mut out = Vec::new();
    let mut rest = s.trim();
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("none") {
            out.push(None);
            rest = r.trim_start();
        } else if rest.starts_with('(') {
            let end = rest.find(')')?;
            out.push(Some(rest[1..end].split(',').map(|c| c.trim().parse().ok()).collect::<Option<_>>()?));
            rest = rest[end + 1..].trim_start();
        } else {
            return None;
        }
    }
    Some(out)
}

/// Lengths of the vectors of `space directions` (`None` for `none`).
fn parse_directions(s: &str) -> Option<Vec<Option<f64>>> {
    Some(direction_tuples(s)?.into_iter().map(|v| v.map(|c| c.iter().map(|c| c * c).sum::<f64>().sqrt())).collect())
}

/// Skips `n` lines (through `\n`) without keeping them; returns the bytes skipped.
fn skip_lines(r: &mut impl BufRead, n: u64) -> std::io::Result<u64> {
    let mut skipped = 0u64;
    for _ in 0..n {
        loop {
            let buf = r.fill_buf()?;
            if buf.is_empty() {
                return Err(std::io::Error::new(std::io::ErrorKind::UnexpectedEof, "the file ends inside the lines to skip"));
            }
            if let Some(k) = buf.iter().position(|&b| b == b'\n') {
                r.consume(k + 1);
                skipped += k as u64 + 1;
                break;
            }
            let k = buf.len();
            r.consume(k);
            skipped += k as u64;
        }
    }
    Ok(skipped)
}

/// The header text and the offset of the byte after it (the attached data).
fn read_header(path: &Path) -> Result<(Vec<String>, u64), FormatError> {
    let f = std::fs::File::open(path).map_err(io_err(path))?;
    let mut bytes = Vec::new();
    f.take(MAX_HEADER + 1).read_to_end(&mut bytes).map_err(io_err(path))?;
    let mut lines = Vec::new();
    let mut pos = 0usize;
    while pos < bytes.len() {
        let end = bytes[pos..].iter().position(|&b| b == b'\n').map_or(bytes.len(), |k| pos + k);
        let line = String::from_utf8_lossy(&bytes[pos..end]).trim_end_matches('\r').to_string();
        pos = (end + 1).min(bytes.len());
        if line.is_empty() {
            return Ok((lines, pos as u64));
        }
        if pos as u64 > MAX_HEADER {
            break;
        }
        lines.push(line);
    }
    if bytes.len() as u64 > MAX_HEADER {
        return Err(header_err(path, format!("no blank line ends the NRRD header within {MAX_HEADER} bytes")));
    }
    Ok((lines, bytes.len() as u64))
}

/// What an NRRD header says, its sizes checked: shared by [`load`] and [`layout`].
struct Plan {
    dims: [u32; 3],
    frames: u32,
    ty: ScalarType,
    big_endian: bool,
    spacing: [f32; 3],
    notes: Vec<String>,
    encoding: Encoding,
    /// The data files and where each one's data begins (before `line skip`).
    sources: Vec<(PathBuf, u64)>,
    /// Raw: each data file and where its bytes begin (line and byte skips applied).
    spans: Vec<(PathBuf, u64)>,
    /// Bytes of each data file's share, and of all of them.
    share: u64,
    expected: u64,
    byte_skip: i64,
    line_skip: u64,
    space: Option<String>,
    direction_text: Option<String>,
    skip_axis: usize,
}

/// Opens `p` at byte `at` and skips `line_skip` lines: the reader and where it is.
fn open_at(p: &Path, at: u64, line_skip: u64) -> Result<(BufReader<std::fs::File>, u64), FormatError> {
    let mut f = std::fs::File::open(p).map_err(io_err(p))?;
    f.seek(SeekFrom::Start(at)).map_err(io_err(p))?;
    let mut r = BufReader::new(f);
    let skipped = skip_lines(&mut r, line_skip).map_err(io_err(p))?;
    Ok((r, at + skipped))
}

/// Where an NRRD file's values lie (issue 28): the header parse of [`load`].
pub fn layout(path: &Path, limits: &LoadLimits) -> Result<DataLayout, FormatError> {
    let p = plan(path, limits)?;
    let stored = if p.sources.len() > 1 {
        Stored::Split { files: p.sources.len() }
    } else {
        match p.encoding {
            Encoding::Raw => {
                let (file, offset) = p.spans.into_iter().next().expect("one data file");
                Stored::Plain { file, offset }
            }
            Encoding::Gzip => {
                let (file, at) = p.sources.into_iter().next().expect("one data file");
                let offset = open_at(&file, at, p.line_skip)?.1;
                Stored::Deflated { file, offset, skip: p.byte_skip as u64, zlib: false, ends: true }
            }
        }
    };
    let (dims, frames, ty, big_endian, spacing, notes) = (p.dims, p.frames, p.ty, p.big_endian, p.spacing, p.notes);
    Ok(DataLayout { header: path.to_owned(), dims, frames, ty, big_endian, slope: 1.0, inter: 0.0, spacing, notes, stored })
}

/// Loads a `.nrrd` or `.nhdr` file.
pub fn load(path: &Path, limits: &LoadLimits) -> Result<ScalarField, FormatError> {
    let Plan {
        dims,
        frames,
        ty,
        big_endian,
        spacing,
        notes,
        encoding,
        sources,
        spans,
        share,
        expected,
        byte_skip,
        line_skip,
        space,
        direction_text,
        skip_axis,
    } = plan(path, limits)?;
    let mut bytes = Vec::new();
    match encoding {
        Encoding::Raw => {
            bytes.reserve_exact(expected as usize);
            for (p, start) in spans {
                read_at(&p, start, share, &mut bytes)?;
            }
        }
        Encoding::Gzip => {
            for (p, at) in &sources {
                let (r, _) = open_at(p, *at, line_skip)?;
                let mut gz = flate2::bufread::GzDecoder::new(r);
                let skip = byte_skip as u64;
                let skipped = std::io::copy(&mut (&mut gz).take(skip), &mut std::io::sink())
                    .map_err(|e| FormatError::Compressed { path: p.clone(), msg: format!("corrupt gzip stream: {e}") })?;
                if skipped != skip {
                    return Err(FormatError::Compressed { path: p.clone(), msg: format!("the gzip stream ends before byte skip {skip}") });
                }
                bytes.extend(read_decompressed(p, "gzip", gz, share, false)?);
            }
        }
    }
    let values = decode_scalar(path, &bytes, dims, ty, big_endian, 1.0, 0.0)?;
    let orientation = space.as_deref().zip(direction_text.as_deref()).and_then(|(s, d)| orientation(s, d, skip_axis));
    let extras = FieldExtras { orientation, ..FieldExtras::default() };
    Ok(ScalarField { dims, spacing, values, frames, stored_type: ty, notes, extras })
}

/// The header of a `.nrrd` or `.nhdr` file parsed and checked (raw: against
/// each data file's size; gzip: against what the streams could inflate to).
fn plan(path: &Path, limits: &LoadLimits) -> Result<Plan, FormatError> {
    let (lines, data_offset) = read_header(path)?;
    let bad = |msg: String| header_err(path, msg);
    match lines.first() {
        Some(m) if m.starts_with("NRRD000") && m.len() == 8 => {}
        _ => return Err(bad("not a NRRD file: expected the magic NRRD0001..NRRD0005 on the first line".into())),
    }
    let (mut dimension, mut ty, mut sizes, mut spacings, mut directions) = (None, None, None, None, None);
    let (mut space, mut direction_text): (Option<String>, Option<String>) = (None, None);
    let (mut endian, mut encoding, mut data_file, mut byte_skip, mut line_skip) = (None, None, None, 0i64, 0u64);
    let mut list: Option<Vec<String>> = None;
    for line in &lines[1..] {
        if let Some(names) = &mut list {
            names.push(line.trim().to_string());
            continue;
        }
        if line.starts_with('#') {
            continue;
        }
        let Some((key, value)) = line.split_once(": ") else {
            if line.contains(":=") {
                continue;
            }
            return Err(bad(format!("header line {line:?} is not \"field: value\"")));
        };
        let value = value.trim();
        let nums = |what: &str| -> Result<Vec<f64>, FormatError> {
            value
                .split_whitespace()
                .map(|t| t.parse::<f64>().map_err(|_| header_err(path, format!("{what}: {t:?} is not a number"))))
                .collect()
        };
        match key.trim().to_ascii_lowercase().as_str() {
            "dimension" => dimension = Some(value.parse::<u32>().map_err(|_| bad(format!("dimension {value:?} is not a whole number")))?),
            "type" => ty = Some(type_from_nrrd(value).ok_or_else(|| bad(format!("type {value:?} is not supported; expected one of uchar, signed char, short, ushort, int, uint, float, double (or their aliases)")))?),
            "sizes" => {
                sizes = Some(value.split_whitespace().map(|t| t.parse::<u64>().map_err(|_| bad(format!("sizes: {t:?} is not a whole number")))).collect::<Result<Vec<_>, _>>()?)
            }
            "spacings" => spacings = Some(nums("spacings")?),
            "space" => space = Some(value.to_string()),
            "space directions" => directions = Some({
                direction_text = Some(value.to_string());
                parse_directions(value)
            }
            .ok_or_else(|| bad(format!("space directions {value:?} are not (x,y,z) vectors or none")))?),
            "endian" => {
                endian = Some(match value.to_ascii_lowercase().as_str() {
                    "little" => false,
                    "big" => true,
                    _ => return Err(bad(format!("endian {value:?}; expected little or big"))),
                })
            }
            "encoding" => {
                encoding = Some(match value.to_ascii_lowercase().as_str() {
                    "raw" => Encoding::Raw,
                    "gzip" | "gz" => Encoding::Gzip,
                    _ => return Err(bad(format!("encoding {value:?} is not supported; expected raw or gzip"))),
                })
            }
            "byte skip" => byte_skip = value.parse::<i64>().ok().filter(|&b| b >= -1).ok_or_else(|| bad(format!("byte skip {value:?}; expected -1 or more")))?,
            "line skip" => line_skip = value.parse::<u64>().map_err(|_| bad(format!("line skip {value:?}; expected 0 or more")))?,
            "data file" | "datafile" => {
                if value == "LIST" || value.starts_with("LIST ") {
                    list = Some(Vec::new());
                } else {
                    data_file = Some(value.to_string());
                }
            }
            _ => {}
        }
    }
    let dimension = dimension.ok_or_else(|| bad("no dimension field".into()))?;
    let ty = ty.ok_or_else(|| bad("no type field".into()))?;
    let sizes = sizes.ok_or_else(|| bad("no sizes field".into()))?;
    let encoding = encoding.ok_or_else(|| bad("no encoding field".into()))?;
    if sizes.len() != dimension as usize {
        return Err(bad(format!("sizes {sizes:?} do not match dimension {dimension}")));
    }
    let mut notes = Vec::new();
    // Dimension 4: a first axis of size 1 (one component) is dropped; else the fourth axis, the
    // slowest, is time (SPEC §8).
    let (skip_axis, frame_count) = match (dimension, sizes.first()) {
        (3, _) => (0, 1),
        (4, Some(1)) => {
            notes.push("4D NRRD with a first axis of size 1: read as 3D".to_string());
            (1, 1)
        }
        (4, _) => (0, sizes[3]),
        _ => return Err(bad(format!("dimension {dimension} with sizes {sizes:?}; expected 3 or 4 (x y z, then time)"))),
    };
    let dims = check_dims(path, [sizes[skip_axis], sizes[skip_axis + 1], sizes[skip_axis + 2]], limits)?;
    let frames = check_frames(path, dims, frame_count, limits)?;
    if frames > 1 {
        notes.push(format!("4D NRRD: {frames} frames"));
    }
    let expected = byte_count(path, dims, ty)?
        .checked_mul(frames as u64)
        .ok_or_else(|| bad(format!("sizes {sizes:?} of {ty} overflow a 64-bit byte count")))?;
    crate::volume::progress::begin("reading", expected);
    let raw_spacing: [f64; 3] = if let Some(s) = &spacings {
        if s.len() != dimension as usize {
            return Err(bad(format!("{} spacings for dimension {dimension}", s.len())));
        }
        std::array::from_fn(|i| s[skip_axis + i])
    } else if let Some(d) = &directions {
        if d.len() != dimension as usize {
            return Err(bad(format!("{} space directions for dimension {dimension}", d.len())));
        }
        std::array::from_fn(|i| d[skip_axis + i].unwrap_or(1.0))
    } else {
        [1.0; 3]
    };
    let spacing = sanitize_spacing(raw_spacing, "the NRRD header", &mut notes);
    let big_endian = match endian {
        Some(b) => b,
        None if ty.size() > 1 => {
            notes.push("no endian field: little-endian assumed".into());
            false
        }
        None => false,
    };
    if byte_skip == -1 && encoding != Encoding::Raw {
        return Err(bad("byte skip -1 needs encoding raw".into()));
    }
    // The data sources: (file, offset where its data begins).
    let dir = path.parent().unwrap_or(Path::new("."));
    let rel = |name: &str| -> PathBuf {
        let p = Path::new(name);
        if p.is_absolute() { p.to_owned() } else { dir.join(p) }
    };
    let sources: Vec<(PathBuf, u64)> = if let Some(names) = list {
        let names: Vec<&String> = names.iter().filter(|n| !n.is_empty()).collect();
        if names.is_empty() {
            return Err(bad("data file: LIST names no files".into()));
        }
        names.iter().map(|n| (rel(n), 0)).collect()
    } else if let Some(df) = data_file {
        let parts: Vec<&str> = df.split_whitespace().collect();
        if parts.len() >= 4 && parts[0].contains('%') {
            let num = |t: &str| t.parse::<i64>().map_err(|_| bad(format!("data file pattern {df:?}: {t:?} is not a whole number")));
            let (min, max, step) = (num(parts[1])?, num(parts[2])?, num(parts[3])?);
            if step == 0 || (max as i128 - min as i128).signum() * (step.signum() as i128) < 0 {
                return Err(bad(format!("data file pattern {df:?}: step {step} does not go from {min} to {max}")));
            }
            let count = (max as i128 - min as i128) / step as i128 + 1;
            // In i128: a count of 2^64 must not wrap to 0, nor `k * step` overflow.
            if count > MAX_FILES.min(dims.iter().map(|&d| d as u64).product::<u64>() * frames as u64) as i128 {
                return Err(bad(format!("data file pattern {df:?} names {count} files, more than the volume has voxels")));
            }
            (0..count)
                .map(|k| {
                    // min + k * step lies between min and max, so it fits an i64.
                    format_pattern(parts[0], (min as i128 + k * step as i128) as i64)
                        .map(|n| (rel(&n), 0))
                        .ok_or_else(|| bad(format!("data file pattern {:?} is not name%d or name%03d", parts[0])))
                })
                .collect::<Result<_, _>>()?
        } else {
            vec![(rel(&df), 0)]
        }
    } else {
        vec![(path.to_owned(), data_offset)]
    };
    if sources.len() as u64 > MAX_FILES {
        return Err(bad(format!("{} data files is too many", sources.len())));
    }
    let n = sources.len() as u64;
    if expected % n != 0 {
        return Err(bad(format!("{expected} bytes ({dims:?} of {ty}) cannot be shared equally among {n} data files")));
    }
    let share = expected / n;
    let what = |header: &Path| {
        let files = if n > 1 { format!(" over {n} files") } else { String::new() };
        let frames = if frames > 1 { format!(" x {frames} frames") } else { String::new() };
        format!("{dims:?}{frames} of {ty}{files}, header {}", header.display())
    };
    let mut spans = Vec::new();
    if encoding == Encoding::Raw {
        // Check every file's size before reading any.
        for (p, at) in &sources {
            let len = file_len(p)?;
            let start = if line_skip > 0 { open_at(p, *at, line_skip)?.1 } else { *at };
            let start = if byte_skip == -1 { len.saturating_sub(share).max(start) } else { start.saturating_add(byte_skip as u64) };
            let actual = len.saturating_sub(start);
            if actual != share {
                let e = FormatError::Size { path: p.clone(), actual, expected: share, what: what(path) };
                return Err(e);
            }
            spans.push((p.clone(), start));
        }
    } else {
        let mut compressed = 0u64;
        for (p, at) in &sources {
            compressed = compressed.saturating_add(file_len(p)?.saturating_sub(*at));
        }
        check_inflatable(&sources[0].0, compressed, expected)?;
    }
    Ok(Plan {
        dims,
        frames,
        ty,
        big_endian,
        spacing,
        notes,
        encoding,
        sources,
        spans,
        share,
        expected,
        byte_skip,
        line_skip,
        space,
        direction_text,
        skip_axis,
    })
}

/// Where the voxel axes point (issue 25): `space` names the patient frame of `space directions`
/// (`skip_axis`: a leading axis that is not x); `None` for a space without patient axes
/// (`scanner-xyz`, `3D-right-handed`), a `none` among x, y, z, or vectors that do not span space.
fn orientation(space: &str, directions: &str, skip_axis: usize) -> Option<Orientation> {
    // The sign that turns each component into LPS.
    let flip: [f64; 3] = match space.trim().to_ascii_lowercase().as_str() {
        "left-posterior-superior" | "lps" | "left-posterior-superior-time" | "lpst" => [1.0, 1.0, 1.0],
        "right-anterior-superior" | "ras" | "right-anterior-superior-time" | "rast" => [-1.0, -1.0, 1.0],
        "left-anterior-superior" | "las" | "left-anterior-superior-time" | "last" => [1.0, -1.0, 1.0],
        _ => return None,
    };
    let vectors = direction_vectors(directions)?;
    let axes = vectors.get(skip_axis..skip_axis + 3)?;
    let mut columns = [[0.0; 3]; 3];
    for (column, axis) in columns.iter_mut().zip(axes) {
        let v = (*axis)?;
        *column = std::array::from_fn(|i| v[i] * flip[i]);
    }
    Orientation::from_lps_columns(columns)
}

/// The vectors of `space directions` (`None` for `none`); each has 3 components (a `-time` space's
/// fourth, 0, is dropped); `None` when the text is not such a list.
fn direction_vectors(s: &str) -> Option<Vec<Option<[f64; 3]>>> {
    direction_tuples(s)?.into_iter().map(|v| v.map_or(Some(None), |c| (c.len() >= 3).then(|| Some([c[0], c[1], c[2]])))).collect()
}

#[cfg(test)]
mod tests {

    use super::super::load_scalar;
    use super::super::test_util::{data, err_names, gz, integer_cases, write_in};
    use super::*;

    #[test]
    fn headsq_detached_pattern_with_space_and_spacings() {
        let f = load_scalar(&data("scalar/headsq/quarter.nhdr"), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!(f.dims, [64, 64, 93]);
        assert_eq!(f.spacing, [3.2, 3.2, 1.5]);
        assert_eq!(f.stored_type, ScalarType::I16);
        // Independently: struct.unpack('<h') over quarter.1..93 concatenated.
        assert_eq!(f.min_max(), (0.0, 3926.0));
    }

    #[test]
    fn ball_gzip_attached_with_space_directions() {
        let f = load_scalar(&data("scalar/BallBinary30x30x30_gz.nrrd"), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!(f.dims, [30, 30, 30]);
        assert_eq!(f.spacing, [1.0; 3]);
        assert_eq!(f.stored_type, ScalarType::I16);
        // Independently: gzip.decompress of the data after the blank line, '<h'.
        assert_eq!(f.min_max(), (0.0, 257.0));
    }

    #[test]
    fn orientation_from_space_and_directions() {
        // pynrrd: the ball is "left-posterior-superior" with identity directions.
        let ball = load_scalar(&data("scalar/BallBinary30x30x30_gz.nrrd"), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!(ball.extras.orientation.map(|o| o.code()), Some("LPS".to_string()));
        // headsq says "3D-left-handed" with spacings: no patient axes.
        let headsq = load_scalar(&data("scalar/headsq/quarter.nhdr"), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!(headsq.extras.orientation, None);
        // A RAS space flips x and y; a leading component axis (none) is skipped.
        let ras = orientation("RAS", "none (-2,0,0) (0,0,3) (0,-1,0)", 1).unwrap();
        assert_eq!((ras.code().as_str(), ras.columns[0]), ("LSP", [1.0, 0.0, 0.0]));
        assert_eq!(orientation("left-anterior-superior", "(1,0,0) (0,1,0) (0,0,1)", 0).unwrap().code(), "LAS");
        assert_eq!(orientation("scanner-xyz", "(1,0,0) (0,1,0) (0,0,1)", 0), None);
        assert_eq!(orientation("LPS", "(1,0,0) none (0,0,1)", 0), None);
        // In a file: the orientation comes with the header.
        let dir = tempfile::tempdir().unwrap();
        let mut bytes = header("type: uchar\ndimension: 3\nsizes: 1 1 1\nspace: right-anterior-superior\nspace directions: (0,1,0) (1,0,0) (0,0,-1)\nencoding: raw\n").into_bytes();
        bytes.push(7);
        let f = load_scalar(&write_in(dir.path(), "ras.nrrd", &bytes), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!(f.extras.orientation.map(|o| o.code()), Some("ARI".to_string()));
    }

    #[test]
    fn pattern_names() {
        assert_eq!(format_pattern("quarter.%d", 7).unwrap(), "quarter.7");
        assert_eq!(format_pattern("s%03d.raw", 7).unwrap(), "s007.raw");
        assert_eq!(format_pattern("s%3i", 7).unwrap(), "s  7");
        assert_eq!(format_pattern("s%s", 7), None);
        assert_eq!(format_pattern("s%d%d", 7), None);
        assert_eq!(parse_directions("(1,0,0) (0, 2,0) none (0,0,3.5)").unwrap(), [Some(1.0), Some(2.0), None, Some(3.5)]);
        assert_eq!(type_from_nrrd("signed  short"), Some(ScalarType::I16));
        assert_eq!(type_from_nrrd("unsigned char"), Some(ScalarType::U8));
        assert_eq!(type_from_nrrd("longlong"), None);
    }

    fn header(fields: &str) -> String {
        format!("NRRD0004\n# test\n{fields}\n")
    }

    #[test]
    fn both_endians_attached_and_4d() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        let vals = [1i16, -2, 300, -32768];
        for (endian, bytes) in [("little", vals.map(i16::to_le_bytes)), ("big", vals.map(i16::to_be_bytes))] {
            let p = dir.path().join(format!("{endian}.nrrd"));
            let mut f =
                header(&format!("type: int16\ndimension: 3\nsizes: 2 2 1\nspacings: 0.5 0.25 2\nendian: {endian}\nencoding: raw\n"))
                    .into_bytes();
            f.extend(bytes.concat());
            std::fs::write(&p, f).unwrap();
            let v = load_scalar(&p, &l).unwrap().unwrap();
            assert_eq!((v.dims, v.spacing), ([2, 2, 1], [0.5, 0.25, 2.0]));
            assert_eq!(v.values, [1.0, -2.0, 300.0, -32768.0]);
        }
        // 4D with a leading axis of size 1, big-endian float, gzip, byte skip after decompression.
        let p = dir.path().join("four.nrrd");
        let mut f = header("type: float\ndimension: 4\nsizes: 1 3 1 1\nspace directions: none (2,0,0) (0,3,0) (0,0,4)\nendian: big\nencoding: gz\nbyte skip: 2\n").into_bytes();
        let mut payload = vec![9u8, 9];
        payload.extend([1.5f32, -0.5, 1e10].iter().flat_map(|v| v.to_be_bytes()));
        f.extend(gz(&payload));
        std::fs::write(&p, f).unwrap();
        let v = load_scalar(&p, &l).unwrap().unwrap();
        assert_eq!((v.dims, v.spacing, v.stored_type), ([3, 1, 1], [2.0, 3.0, 4.0], ScalarType::F32));
        assert_eq!(v.values, [1.5, -0.5, 1e10]);
        // 4D with time the fourth axis: 3 frames of 2x1x2, one detached file per frame (a pattern),
        // the time axis' spacing nan and its direction none.
        for t in 0..3i16 {
            let b: Vec<u8> = (0..4i16).flat_map(|v| (100 * t + v).to_le_bytes()).collect();
            std::fs::write(dir.path().join(format!("frame{t}.raw")), b).unwrap();
        }
        let p = dir.path().join("time.nhdr");
        let h = "type: short\ndimension: 4\nsizes: 2 1 2 3\nspacings: 0.5 1 2 nan\nkinds: domain domain domain time\nendian: little\nencoding: raw\ndata file: frame%d.raw 0 2 1\n";
        std::fs::write(&p, header(h)).unwrap();
        let v = load_scalar(&p, &l).unwrap().unwrap();
        assert_eq!((v.dims, v.frames, v.spacing), ([2, 1, 2], 3, [0.5, 1.0, 2.0]));
        assert_eq!(v.values, [0.0, 1.0, 2.0, 3.0, 100.0, 101.0, 102.0, 103.0, 200.0, 201.0, 202.0, 203.0]);
        assert!(v.notes.iter().any(|n| n == "4D NRRD: 3 frames"), "{:?}", v.notes);
        // The same attached and gzipped, with space directions; a fourth axis of size 1 is 3D.
        let all: Vec<u8> = (0..3i16).flat_map(|t| (0..4i16).flat_map(move |v| (100 * t + v).to_le_bytes())).collect();
        let p = dir.path().join("time.nrrd");
        let mut f = header(
            "type: short\ndimension: 4\nsizes: 2 1 2 3\nspace directions: (0.5,0,0) (0,1,0) (0,0,2) none\nendian: little\nencoding: gzip\n",
        )
        .into_bytes();
        f.extend(gz(&all));
        std::fs::write(&p, f).unwrap();
        let g = load_scalar(&p, &l).unwrap().unwrap();
        assert_eq!((g.dims, g.frames, g.spacing, &g.values), (v.dims, 3, v.spacing, &v.values));
        let mut f = header("type: short\ndimension: 4\nsizes: 2 1 2 1\nendian: little\nencoding: raw\n").into_bytes();
        f.extend(&all[..8]);
        std::fs::write(&p, f).unwrap();
        let g = load_scalar(&p, &l).unwrap().unwrap();
        assert_eq!((g.dims, g.frames, g.values.len()), ([2, 1, 2], 1, 4));
        // Short by a frame; more frames than the limits allow.
        let mut f = header("type: short\ndimension: 4\nsizes: 2 1 2 4\nendian: little\nencoding: raw\n").into_bytes();
        f.extend(&all);
        std::fs::write(&p, f).unwrap();
        let msg = err_names(load_scalar(&p, &l).unwrap(), "time.nrrd");
        assert!(msg.contains("24 bytes of data, but the header says 32 bytes ([2, 1, 2] x 4 frames of int16"), "{msg}");
        let msg = err_names(load_scalar(&p, &LoadLimits { max_voxels: 15, max_dim: 4096 }).unwrap(), "time.nrrd");
        assert!(msg.contains("4 frames of [2, 1, 2] are 16 voxels"), "{msg}");
    }

    #[test]
    fn detached_list_and_line_skip() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        std::fs::write(dir.path().join("a.raw"), b"skip me\n\x01\x02").unwrap();
        std::fs::write(dir.path().join("b.raw"), b"and me\n\x03\x04").unwrap();
        let p = dir.path().join("list.nhdr");
        std::fs::write(&p, header("type: uchar\ndimension: 3\nsizes: 2 1 2\nencoding: raw\nline skip: 1\ndata file: LIST\na.raw\nb.raw"))
            .unwrap();
        let v = load_scalar(&p, &l).unwrap().unwrap();
        assert_eq!(v.values, [1.0, 2.0, 3.0, 4.0]);
        // A detached single file with byte skip -1 (the last bytes).
        std::fs::write(dir.path().join("c.raw"), [7u8, 7, 7, 1, 2, 3, 4]).unwrap();
        let p = dir.path().join("single.nhdr");
        std::fs::write(&p, header("type: uint8\ndimension: 3\nsizes: 2 2 1\nencoding: raw\nbyte skip: -1\ndata file: c.raw")).unwrap();
        assert_eq!(load_scalar(&p, &l).unwrap().unwrap().values, [1.0, 2.0, 3.0, 4.0]);
        // A missing data file names it.
        std::fs::remove_file(dir.path().join("b.raw")).unwrap();
        err_names(load_scalar(&dir.path().join("list.nhdr"), &l).unwrap(), "b.raw");
    }

    #[test]
    fn bad_files() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        let write = |name: &str, bytes: &[u8]| write_in(dir.path(), name, bytes);
        let hdr = |fields: &str, data: &[u8]| {
            let mut f = header(fields).into_bytes();
            f.extend(data);
            f
        };
        let base = "type: short\ndimension: 3\nsizes: 2 2 2\nendian: little\nencoding: raw\n";
        assert!(load_scalar(&write("ok.nrrd", &hdr(base, &[0; 16])), &l).unwrap().is_ok());
        // Data shorter or longer than the header says.
        let msg = err_names(load_scalar(&write("short.nrrd", &hdr(base, &[0; 15])), &l).unwrap(), "short.nrrd");
        assert!(msg.contains("15 bytes") && msg.contains("16 bytes"), "{msg}");
        err_names(load_scalar(&write("long.nrrd", &hdr(base, &[0; 17])), &l).unwrap(), "long.nrrd");
        // Dims that overflow or exceed the limits; a wrong dimension; a bad type.
        let huge = "type: double\ndimension: 3\nsizes: 18446744073709551615 4 4\nendian: little\nencoding: raw\n";
        err_names(load_scalar(&write("huge.nrrd", &hdr(huge, &[0; 16])), &l).unwrap(), "huge.nrrd");
        let big = "type: double\ndimension: 3\nsizes: 4000 4000 4000\nendian: little\nencoding: raw\n";
        err_names(load_scalar(&write("big.nrrd", &hdr(big, &[0; 16])), &l).unwrap(), "big.nrrd");
        let two = "type: short\ndimension: 2\nsizes: 2 2\nendian: little\nencoding: raw\n";
        err_names(load_scalar(&write("two.nrrd", &hdr(two, &[0; 8])), &l).unwrap(), "two.nrrd");
        let ty = "type: complex\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n";
        err_names(load_scalar(&write("type.nrrd", &hdr(ty, &[0; 16])), &l).unwrap(), "type.nrrd");
        err_names(load_scalar(&write("magic.nrrd", b"NRRX0004\n\n"), &l).unwrap(), "magic.nrrd");
        err_names(load_scalar(&write("empty.nrrd", b""), &l).unwrap(), "empty.nrrd");
        // Truncated, corrupt, overlong gzip, and a gzip "bomb" header.
        let gzh = "type: short\ndimension: 3\nsizes: 2 2 2\nendian: little\nencoding: gzip\n";
        let z = gz(&[5u8; 16]);
        err_names(load_scalar(&write("trunc.nrrd", &hdr(gzh, &z[..z.len() - 6])), &l).unwrap(), "trunc.nrrd");
        let mut c = z.clone();
        c[12] ^= 0xff;
        c[13] ^= 0xff;
        err_names(load_scalar(&write("corrupt.nrrd", &hdr(gzh, &c)), &l).unwrap(), "corrupt.nrrd");
        err_names(load_scalar(&write("more.nrrd", &hdr(gzh, &gz(&[5u8; 40]))), &l).unwrap(), "more.nrrd");
        let bomb = "type: short\ndimension: 3\nsizes: 1024 1024 512\nendian: little\nencoding: gzip\n";
        err_names(load_scalar(&write("bomb.nrrd", &hdr(bomb, &z)), &l).unwrap(), "bomb.nrrd");
        // An infinite value in float data names the voxel; NaN holds no value and reads as 0.
        let fl = "type: float\ndimension: 3\nsizes: 1 1 3\nendian: little\nencoding: raw\n";
        let inf: Vec<u8> = [0.0f32, f32::INFINITY, 1.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let msg = err_names(load_scalar(&write("inf.nrrd", &hdr(fl, &inf)), &l).unwrap(), "inf.nrrd");
        assert!(msg.contains("voxel 1 (x 0, y 0, z 1) is inf"), "{msg}");
        let nan: Vec<u8> = [f32::NAN, 2.0, f32::NAN].iter().flat_map(|v| v.to_le_bytes()).collect();
        let f = load_scalar(&write("nan.nrrd", &hdr(fl, &nan)), &l).unwrap().unwrap();
        assert_eq!(f.values, [0.0, 2.0, 0.0]);
        assert!(f.notes.iter().any(|n| n == "2 NaN voxels (the first at x 0, y 0, z 0) read as 0: NaN holds no value"), "{:?}", f.notes);
        // A pattern that names far too many files, a missing detached file, a wrong split.
        let pat = format!("{base}data file: s%d.raw 1 1000000000 1\n");
        err_names(load_scalar(&write("pat.nhdr", header(&pat).as_bytes()), &l).unwrap(), "pat.nhdr");
        let miss = format!("{base}data file: gone.raw\n");
        err_names(load_scalar(&write("miss.nhdr", header(&miss).as_bytes()), &l).unwrap(), "gone.raw");
        let three = format!("{base}data file: s%d.raw 1 3 1\n");
        err_names(load_scalar(&write("three.nhdr", header(&three).as_bytes()), &l).unwrap(), "three.nhdr");
    }

    #[test]
    fn int8_int32_and_uint32_values_both_endians() {
        let dir = tempfile::tempdir().unwrap();
        for (ty, le, be, want) in integer_cases() {
            for (endian, bytes) in [("little", &le), ("big", &be)] {
                let p = dir.path().join(format!("{ty}{endian}.nrrd"));
                let mut f =
                    header(&format!("type: {}\ndimension: 3\nsizes: 2 2 2\nendian: {endian}\nencoding: raw\n", ty.name())).into_bytes();
                f.extend(bytes);
                std::fs::write(&p, f).unwrap();
                let v = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
                assert_eq!((v.dims, v.stored_type), ([2, 2, 2], ty));
                assert_eq!(v.values, want, "{ty} {endian}");
            }
        }
    }
}
