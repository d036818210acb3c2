//! A DICOM series: a folder of single-frame slices (`dicom-object` + `dicom-pixeldata`, the
//! uncompressed transfer syntaxes only: no JPEG, RLE or deflate codecs are compiled in).
//!
//! Every file of the folder (not its subfolders) is tried; files that are not DICOM are ignored,
//! but a folder with no DICOM file is an error. The files are grouped by SeriesInstanceUID; the
//! largest series is opened (ties: the smallest UID; a DICOM file given alone opens its own series
//! from its folder) and the others are named in the notes. The
//! slices are sorted by ImagePositionPatient projected on the slice normal
//! `cross(row direction, column direction)` of ImageOrientationPatient, ascending; every slice must
//! have the same size, orientation, pixel spacing and pixel format. Each slice's own
//! RescaleSlope/RescaleIntercept are applied (1 and 0 when absent). Spacing: x = PixelSpacing[1]
//! (the column spacing), y = PixelSpacing[0] (the row spacing), z = the mean distance between
//! consecutive slice positions; slices that coincide, or gaps that differ from the mean by more
//! than 3 %, are an error. A single slice takes SliceThickness (else 1) as its z spacing.
//! Pixel formats: BitsAllocated 8, 16 or 32 with PixelRepresentation 0 (unsigned) or 1 (signed),
//! one sample per pixel. A value is the BitsStored bits of its cell ending at HighBit (the top
//! one its sign when signed): bits outside them, such as overlays, are dropped. PixelData must
//! hold Rows x Columns cells (plus one byte of padding to an even length).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dicom_object::{DefaultDicomObject, OpenFileOptions, Tag};
use dicom_pixeldata::{ConvertOptions, ModalityLutOption, PixelDecoder};

use super::{
    FormatError, LoadLimits, ScalarField, ScalarType, check_dims, check_finite, dicom_lengths, header_err, io_err, sanitize_spacing,
};

const SERIES_INSTANCE_UID: Tag = Tag(0x0020, 0x000E);
const IMAGE_POSITION_PATIENT: Tag = Tag(0x0020, 0x0032);
const IMAGE_ORIENTATION_PATIENT: Tag = Tag(0x0020, 0x0037);
const SAMPLES_PER_PIXEL: Tag = Tag(0x0028, 0x0002);
const NUMBER_OF_FRAMES: Tag = Tag(0x0028, 0x0008);
const ROWS: Tag = Tag(0x0028, 0x0010);
const COLUMNS: Tag = Tag(0x0028, 0x0011);
const PIXEL_SPACING: Tag = Tag(0x0028, 0x0030);
const BITS_ALLOCATED: Tag = Tag(0x0028, 0x0100);
const PIXEL_REPRESENTATION: Tag = Tag(0x0028, 0x0103);
const RESCALE_INTERCEPT: Tag = Tag(0x0028, 0x1052);
const RESCALE_SLOPE: Tag = Tag(0x0028, 0x1053);
const SLICE_THICKNESS: Tag = Tag(0x0018, 0x0050);
const PIXEL_DATA: Tag = Tag(0x7FE0, 0x0010);

/// Most files of a folder that are tried.
const MAX_FILES: usize = 100_000;
/// Gaps between slices may differ from their mean by this fraction.
const GAP_TOLERANCE: f64 = 0.03;

/// What one slice's header says.
#[derive(Clone, Debug)]
struct Slice {
    path: PathBuf,
    series: String,
    position: Option<[f64; 3]>,
    orientation: Option<[f64; 6]>,
    rows: u32,
    columns: u32,
    pixel_spacing: Option<[f64; 2]>,
    bits: u16,
    signed: bool,
    samples: u16,
    frames: u32,
    slope: f64,
    intercept: f64,
    thickness: Option<f64>,
    /// The file as read (and length-checked) once: its header and its pixel
    /// data are both parsed from these bytes.
    bytes: FileBytes,
}

/// A file's bytes, shared between the copies of its [`Slice`].
#[derive(Clone)]
struct FileBytes(std::sync::Arc<Vec<u8>>);

impl std::fmt::Debug for FileBytes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} bytes", self.0.len())
    }
}

fn floats(obj: &DefaultDicomObject, tag: Tag) -> Option<Vec<f64>> {
    obj.element_opt(tag).ok().flatten()?.to_multi_float64().ok()
}

fn float(obj: &DefaultDicomObject, tag: Tag) -> Option<f64> {
    floats(obj, tag)?.first().copied()
}

fn int(obj: &DefaultDicomObject, tag: Tag) -> Option<i64> {
    obj.element_opt(tag).ok().flatten()?.to_int::<i64>().ok()
}

/// Largest slice file read; a bigger file in the folder is not one of its slices.
const MAX_SLICE_BYTES: u64 = 256 << 20;

/// The header of `path` (read up to the pixel data), `Ok(None)` when it is
/// not a DICOM image, and an error when it is one whose element lengths run
/// past its end ([`dicom_lengths`]: the parser would reserve them).
fn read_slice(path: &Path) -> Result<Option<Slice>, FormatError> {
    let size = std::fs::metadata(path).map_err(io_err(path))?.len();
    if size > MAX_SLICE_BYTES {
        return Ok(None);
    }
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    // The parser finds the magic code after a preamble or at the start; without it, it reads nothing.
    if bytes.get(128..132) == Some(b"DICM") || bytes.get(..4) == Some(b"DICM") {
        dicom_lengths::check(&bytes).map_err(|e| header_err(path, e))?;
    }
    Ok(read_header(path, FileBytes(std::sync::Arc::new(bytes))))
}

fn read_header(path: &Path, bytes: FileBytes) -> Option<Slice> {
    let obj = OpenFileOptions::new().read_until(PIXEL_DATA).from_reader(&bytes.0[..]).ok()?;
    let rows = int(&obj, ROWS)?;
    let columns = int(&obj, COLUMNS)?;
    let arr = |v: Vec<f64>| -> Option<Vec<f64>> { v.iter().all(|x| x.is_finite()).then_some(v) };
    Some(Slice {
        path: path.to_owned(),
        series: obj
            .element_opt(SERIES_INSTANCE_UID)
            .ok()
            .flatten()
            .and_then(|e| e.to_str().ok())
            .map(|s| s.trim().to_string())
            .unwrap_or_default(),
        position: floats(&obj, IMAGE_POSITION_PATIENT).and_then(arr).and_then(|v| v.try_into().ok()),
        orientation: floats(&obj, IMAGE_ORIENTATION_PATIENT).and_then(arr).and_then(|v| v.try_into().ok()),
        rows: u32::try_from(rows).ok()?,
        columns: u32::try_from(columns).ok()?,
        pixel_spacing: floats(&obj, PIXEL_SPACING).and_then(|v| v.try_into().ok()),
        bits: int(&obj, BITS_ALLOCATED).and_then(|b| u16::try_from(b).ok()).unwrap_or(0),
        signed: int(&obj, PIXEL_REPRESENTATION) == Some(1),
        samples: int(&obj, SAMPLES_PER_PIXEL).and_then(|s| u16::try_from(s).ok()).unwrap_or(1),
        frames: int(&obj, NUMBER_OF_FRAMES).and_then(|f| u32::try_from(f).ok()).unwrap_or(1),
        slope: float(&obj, RESCALE_SLOPE).unwrap_or(1.0),
        intercept: float(&obj, RESCALE_INTERCEPT).unwrap_or(0.0),
        thickness: float(&obj, SLICE_THICKNESS),
        bytes,
    })
}

/// Where a pixel's value lies in its cell (PS3.5 8.1.1): the `stored` bits
/// ending at `high_bit`, the highest of them the sign when signed. The bits
/// above and below (overlays, garbage) are not part of the value.
#[derive(Clone, Copy, Debug)]
struct StoredBits {
    allocated: u16,
    stored: u16,
    high_bit: u16,
    signed: bool,
}

impl StoredBits {
    fn of(path: &Path, allocated: u16, stored: u16, high_bit: u16, signed: bool) -> Result<Self, FormatError> {
        if stored == 0 || stored > allocated || high_bit >= allocated || high_bit + 1 < stored {
            return Err(header_err(
                path,
                format!(
                    "BitsStored {stored}, HighBit {high_bit} for BitsAllocated {allocated}; expected 1 <= BitsStored <= HighBit + 1 <= BitsAllocated"
                ),
            ));
        }
        Ok(Self { allocated, stored, high_bit, signed })
    }

    /// The value of a cell that the decoder read as `raw` (the cell's bits
    /// as an integer of `allocated` bits, signed or not).
    fn value(self, raw: f64) -> f64 {
        if self.stored == self.allocated {
            return raw;
        }
        let cell = (raw as i64) & ((1i64 << self.allocated) - 1);
        let shift = self.high_bit + 1 - self.stored;
        let bits = (cell >> shift) & ((1i64 << self.stored) - 1);
        let sign = 1i64 << (self.stored - 1);
        (if self.signed && bits & sign != 0 { bits - (sign << 1) } else { bits }) as f64
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn name(p: &Path) -> String {
    p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// Whether `path` is a DICOM Part 10 file (the magic `DICM` after the preamble).
pub fn is_dicom_file(path: &Path) -> bool {
    let mut head = [0u8; 132];
    std::fs::File::open(path).and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head)).is_ok() && &head[128..] == b"DICM"
}

/// Loads the series that the DICOM file `file` belongs to, from its folder
/// (as a viewer opens a series from one of its files).
pub fn load_series_of(file: &Path, limits: &LoadLimits) -> Result<ScalarField, FormatError> {
    let slice = read_slice(file)?.ok_or_else(|| header_err(file, "a DICOM file without an image (no Rows/Columns)"))?;
    let dir = file.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    load_series(dir, limits, Some(&slice.series))
}

/// Loads the largest DICOM series in the folder `dir`.
pub fn load(dir: &Path, limits: &LoadLimits) -> Result<ScalarField, FormatError> {
    load_series(dir, limits, None)
}

/// Loads the series `wanted` of the folder `dir`, or its largest.
fn load_series(dir: &Path, limits: &LoadLimits, wanted: Option<&str>) -> Result<ScalarField, FormatError> {
    let bad = |msg: String| header_err(dir, msg);
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io_err(dir))?
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .map(|e| e.path())
        .take(MAX_FILES + 1)
        .collect();
    if files.len() > MAX_FILES {
        return Err(bad(format!("more than {MAX_FILES} files; expected a folder of one DICOM series")));
    }
    files.sort();
    let slices: Vec<Slice> = {
        use rayon::prelude::*;
        // Read in parallel; the first error in file order is the one reported,
        // whichever thread met it first.
        let read: Vec<Result<Option<Slice>, FormatError>> = files.par_iter().map(|p| read_slice(p)).collect();
        read.into_iter().collect::<Result<Vec<_>, _>>()?.into_iter().flatten().collect()
    };
    if slices.is_empty() {
        return Err(bad(format!("no DICOM image among its {} files; expected a folder of DICOM slices", files.len())));
    }
    let mut series: BTreeMap<&str, Vec<&Slice>> = BTreeMap::new();
    for s in &slices {
        series.entry(&s.series).or_default().push(s);
    }
    let largest = || *series.iter().max_by(|a, b| a.1.len().cmp(&b.1.len()).then(b.0.cmp(a.0))).expect("not empty").0;
    let uid = wanted.and_then(|w| series.keys().copied().find(|u| *u == w)).unwrap_or_else(largest);
    let mut notes = Vec::new();
    let others: Vec<String> = series
        .iter()
        .filter(|(u, _)| **u != uid)
        .map(|(u, s)| format!("{} ({} files)", if u.is_empty() { "<no UID>" } else { u }, s.len()))
        .collect();
    if !others.is_empty() {
        notes.push(format!("{} other series in the folder: {}", others.len(), others.join(", ")));
    }
    let mut chosen: Vec<&Slice> = series.remove(uid).expect("chosen series");
    let first = chosen[0];
    for s in &chosen {
        let fail = |what: &str| header_err(&s.path, format!("{what} differs from {} in the same series", name(&first.path)));
        if (s.rows, s.columns) != (first.rows, first.columns) {
            return Err(fail("Rows/Columns"));
        }
        if (s.bits, s.signed, s.samples) != (first.bits, first.signed, first.samples) {
            return Err(fail("the pixel format"));
        }
        if s.samples != 1 || s.frames != 1 {
            return Err(header_err(
                &s.path,
                format!("{} samples per pixel, {} frames; expected single-frame greyscale slices", s.samples, s.frames),
            ));
        }
        let close = |a: &[f64], b: &[f64], tol: f64| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol);
        match (s.orientation, first.orientation) {
            (Some(a), Some(b)) if close(&a, &b, 1e-3) => {}
            (None, None) => {}
            _ => return Err(fail("ImageOrientationPatient")),
        }
        match (s.pixel_spacing, first.pixel_spacing) {
            (Some(a), Some(b)) if close(&a, &b, 1e-4 * a[0].abs().max(1.0)) => {}
            (None, None) => {}
            _ => return Err(fail("PixelSpacing")),
        }
    }
    let stored_type = match (first.bits, first.signed) {
        (8, false) => ScalarType::U8,
        (8, true) => ScalarType::I8,
        (16, false) => ScalarType::U16,
        (16, true) => ScalarType::I16,
        (32, false) => ScalarType::U32,
        (32, true) => ScalarType::I32,
        (b, _) => return Err(header_err(&first.path, format!("BitsAllocated {b}; expected 8, 16 or 32"))),
    };
    let dims = check_dims(dir, [first.columns as u64, first.rows as u64, chosen.len() as u64], limits)?;
    // Order along the slice normal.
    let z_spacing = if chosen.len() == 1 {
        first.thickness.unwrap_or(1.0)
    } else {
        let o = first.orientation.ok_or_else(|| header_err(&first.path, "no ImageOrientationPatient; cannot order the slices"))?;
        let normal = cross([o[0], o[1], o[2]], [o[3], o[4], o[5]]);
        let len = dot(normal, normal).sqrt();
        if len.is_nan() || len <= 0.5 {
            return Err(header_err(&first.path, format!("ImageOrientationPatient {o:?} has no slice normal (parallel row and column)")));
        }
        let mut keyed = Vec::with_capacity(chosen.len());
        for s in &chosen {
            let p = s.position.ok_or_else(|| header_err(&s.path, "no ImagePositionPatient; cannot order the slices"))?;
            keyed.push((dot(p, normal) / len, *s));
        }
        keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.path.cmp(&b.1.path)));
        let gaps: Vec<f64> = keyed.windows(2).map(|w| w[1].0 - w[0].0).collect();
        let mean = (keyed[keyed.len() - 1].0 - keyed[0].0) / gaps.len() as f64;
        for (k, &g) in gaps.iter().enumerate() {
            if g <= 1e-6 * mean.abs().max(1.0) {
                return Err(bad(format!(
                    "slices {} and {} are at the same position {:.4} along the normal",
                    name(&keyed[k].1.path),
                    name(&keyed[k + 1].1.path),
                    keyed[k].0
                )));
            }
        }
        for (k, &g) in gaps.iter().enumerate() {
            if (g - mean).abs() > GAP_TOLERANCE * mean {
                return Err(bad(format!(
                    "slices are not evenly spaced: {} to {} is {g:.4} mm, the mean gap is {mean:.4} mm (tolerance {} %)",
                    name(&keyed[k].1.path),
                    name(&keyed[k + 1].1.path),
                    GAP_TOLERANCE * 100.0
                )));
            }
        }
        chosen = keyed.into_iter().map(|(_, s)| s).collect();
        mean
    };
    let ps = first.pixel_spacing.map_or([1.0, 1.0], |p| [p[1], p[0]]);
    if first.pixel_spacing.is_none() {
        notes.push("no PixelSpacing: 1 used".into());
    }
    let spacing = sanitize_spacing([ps[0], ps[1], z_spacing], "the DICOM series", &mut notes);
    let per_slice = dims[0] as usize * dims[1] as usize;
    let mut values = Vec::with_capacity(per_slice * chosen.len());
    let options = ConvertOptions::new().with_modality_lut(ModalityLutOption::None);
    crate::volume::progress::begin("reading slices", chosen.len() as u64);
    for s in &chosen {
        crate::volume::progress::check().map_err(|e| header_err(&s.path, e.to_string()))?;
        crate::volume::progress::advance(1);
        let obj = OpenFileOptions::new()
            .from_reader(&s.bytes.0[..])
            .map_err(|e| header_err(&s.path, format!("cannot read the DICOM file: {e}")))?;
        let px = obj.decode_pixel_data().map_err(|e| header_err(&s.path, format!("cannot decode the pixel data: {e}")))?;
        if px.rows() != s.rows || px.columns() != s.columns || px.number_of_frames() != 1 {
            return Err(header_err(&s.path, "the pixel data does not match Rows/Columns"));
        }
        // PixelData is padded to an even length.
        let expected = per_slice as u64 * first.bits as u64 / 8;
        let actual = px.data().len() as u64;
        if actual != expected && actual != expected + (expected & 1) {
            return Err(FormatError::Size {
                path: s.path.clone(),
                actual,
                expected,
                what: format!("PixelData of {} x {} pixels of {stored_type}", s.columns, s.rows),
            });
        }
        let bits = StoredBits::of(&s.path, first.bits, px.bits_stored(), px.high_bit(), first.signed)?;
        let raw: Vec<f64> =
            px.to_vec_with_options(&options).map_err(|e| header_err(&s.path, format!("cannot convert the pixel data: {e}")))?;
        if raw.len() != per_slice {
            return Err(FormatError::Size {
                path: s.path.clone(),
                actual: raw.len() as u64 * first.bits as u64 / 8,
                expected: per_slice as u64 * first.bits as u64 / 8,
                what: format!("{} x {} pixels of {stored_type}", s.columns, s.rows),
            });
        }
        if !s.slope.is_finite() || !s.intercept.is_finite() {
            return Err(header_err(&s.path, format!("RescaleSlope {} / RescaleIntercept {} are not finite", s.slope, s.intercept)));
        }
        values.extend(raw.iter().map(|&r| (bits.value(r) * s.slope + s.intercept) as f32));
    }
    if chosen.iter().any(|s| s.slope != 1.0 || s.intercept != 0.0) {
        notes.push(format!("DICOM RescaleSlope {} and RescaleIntercept {} applied", first.slope, first.intercept));
    }
    check_finite(dir, &values, dims)?;
    notes.push(format!("DICOM series {uid}: {} slices", chosen.len()));
    Ok(ScalarField { dims, spacing, values, frames: 1, stored_type, notes })
}

#[cfg(test)]
mod tests {
    use super::super::load_scalar;
    use super::super::test_util::{data, err_names};
    use super::*;

    #[test]
    fn ct5n_out_of_order_files() {
        let f = load_scalar(&data("scalar/dicom-ct5n"), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!(f.dims, [16, 16, 5]);
        assert!((f.spacing[0] - 0.488281).abs() < 1e-6 && (f.spacing[1] - 0.488281).abs() < 1e-6, "{:?}", f.spacing);
        assert!((f.spacing[2] - 2.5).abs() < 1e-5, "{:?}", f.spacing);
        assert_eq!(f.stored_type, ScalarType::I16);
        // Independently (pydicom): raw 136..1109, intercept -1024. Slice order by z position:
        // 3353 (-1.2375), 3023, 2693, 2392, 2062 (8.7625); first pixels 991 and 974.
        assert_eq!(f.min_max(), (136.0 - 1024.0, 1109.0 - 1024.0));
        assert_eq!(f.values[0], 991.0 - 1024.0);
        assert_eq!(f.values[16 * 16 * 4], 974.0 - 1024.0);
        assert_eq!(f.values[16 * 16 * 4 + 16], 992.0 - 1024.0);
    }

    fn copy(dir: &Path, files: &[(&str, &str)]) {
        for (from, to) in files {
            std::fs::copy(data("scalar/dicom-ct5n").join(from), dir.join(to)).unwrap();
        }
    }

    #[test]
    fn other_files_and_series() {
        let dir = tempfile::tempdir().unwrap();
        let l = LoadLimits::default();
        copy(dir.path(), &[("2062", "a"), ("2392", "b"), ("2693", "c")]);
        std::fs::write(dir.path().join("README.txt"), "not DICOM").unwrap();
        // A second series of one slice: the same file with another SeriesInstanceUID.
        let mut other = std::fs::read(data("scalar/dicom-ct5n/3353")).unwrap();
        let uid = b"1194734704.16302.0.6";
        let at = other.windows(uid.len()).position(|w| w == uid).unwrap();
        other[at + uid.len() - 1] = b'9';
        std::fs::write(dir.path().join("z"), other).unwrap();
        let f = load_scalar(dir.path(), &l).unwrap().unwrap();
        assert_eq!(f.dims, [16, 16, 3]);
        assert_eq!(f.values[16 * 16 * 2], 974.0 - 1024.0);
        // One file opens its own series from its folder: the one-slice series, or the three.
        let lone = load_scalar(&dir.path().join("z"), &l).unwrap().unwrap();
        assert_eq!(lone.dims, [16, 16, 1]);
        assert_eq!(load_scalar(&dir.path().join("b"), &l).unwrap().unwrap().values, f.values);
        assert!(load_scalar(&dir.path().join("README.txt"), &l).is_none(), "not DICOM: not a scalar format");
        assert!(
            f.notes.iter().any(|n| n.starts_with("1 other series in the folder: ") && n.contains("16302.0.9 (1 files)")),
            "{:?}",
            f.notes
        );
    }

    /// The explicit-VR-little-endian element `(group, elem)` of `b`: where its
    /// value starts, and its length.
    fn element(b: &[u8], group: u16, elem: u16) -> (usize, usize) {
        let tag = [group.to_le_bytes(), elem.to_le_bytes()].concat();
        let at = b.windows(4).position(|w| w == tag).unwrap();
        if matches!(&b[at + 4..at + 6], b"OB" | b"OW") {
            (at + 12, u32::from_le_bytes(b[at + 8..at + 12].try_into().unwrap()) as usize)
        } else {
            (at + 8, u16::from_le_bytes(b[at + 6..at + 8].try_into().unwrap()) as usize)
        }
    }

    #[test]
    fn bits_outside_bits_stored_are_not_the_value() {
        // Both slices say 12 bits stored, high bit 11, signed (PixelRepresentation 1).
        let dir = tempfile::tempdir().unwrap();
        copy(dir.path(), &[("2062", "a"), ("2392", "b")]);
        for f in ["a", "b"] {
            let p = dir.path().join(f);
            let mut b = std::fs::read(&p).unwrap();
            let (at, _) = element(&b, 0x0028, 0x0101);
            b[at..at + 2].copy_from_slice(&12u16.to_le_bytes());
            let (at, _) = element(&b, 0x0028, 0x0102);
            b[at..at + 2].copy_from_slice(&11u16.to_le_bytes());
            if f == "b" {
                // 2392 is the first slice along the normal; its pixels lie in 0..4096.
                let (px, len) = element(&b, 0x7FE0, 0x0010);
                assert_eq!(len, 512);
                let first = u16::from_le_bytes([b[px], b[px + 1]]);
                assert!(first < 0x800, "{first}");
                // An overlay bit above the stored bits, and a 12-bit -1 that was not sign-extended.
                b[px..px + 2].copy_from_slice(&(0xF000u16 | first).to_le_bytes());
                b[px + 2..px + 4].copy_from_slice(&0x0FFFu16.to_le_bytes());
            }
            std::fs::write(&p, b).unwrap();
        }
        let f = load_scalar(dir.path(), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!(f.dims, [16, 16, 2]);
        let plain = load_scalar(&data("scalar/dicom-ct5n"), &LoadLimits::default()).unwrap().unwrap();
        // 2392 is slice 3 of the whole series.
        let of_2392 = &plain.values[3 * 16 * 16..4 * 16 * 16];
        assert_eq!(f.values[0], of_2392[0]);
        assert_eq!(f.values[1], -1.0 - 1024.0);
        assert_eq!(f.values[2..16 * 16], of_2392[2..], "the other pixels as stored");
        // A HighBit the stored bits do not fit under.
        let p = dir.path().join("a");
        let mut b = std::fs::read(&p).unwrap();
        let (at, _) = element(&b, 0x0028, 0x0102);
        b[at..at + 2].copy_from_slice(&16u16.to_le_bytes());
        std::fs::write(&p, b).unwrap();
        let msg = err_names(load_scalar(dir.path(), &LoadLimits::default()).unwrap(), "a");
        assert!(msg.contains("BitsStored 12, HighBit 16"), "{msg}");
    }

    #[test]
    fn pixel_data_shorter_than_rows_by_columns_says_what_was_expected() {
        let dir = tempfile::tempdir().unwrap();
        copy(dir.path(), &[("2062", "a"), ("2392", "b")]);
        let p = dir.path().join("b");
        let mut b = std::fs::read(&p).unwrap();
        let (px, len) = element(&b, 0x7FE0, 0x0010);
        assert_eq!(px + len, b.len(), "PixelData ends the file");
        b[px - 4..px].copy_from_slice(&502u32.to_le_bytes());
        b.truncate(px + 502);
        std::fs::write(&p, b).unwrap();
        let msg = err_names(load_scalar(dir.path(), &LoadLimits::default()).unwrap(), "b");
        assert!(msg.contains("502 bytes of data, but the header says 512"), "{msg}");
    }

    #[test]
    fn bad_series() {
        let l = LoadLimits::default();
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("notes.txt"), "nothing here").unwrap();
        let msg = err_names(load_scalar(dir.path(), &l).unwrap(), &dir.path().display().to_string());
        assert!(msg.contains("no DICOM"), "{msg}");
        // Irregular gaps: 8.76, 6.26, -1.24.
        let dir = tempfile::tempdir().unwrap();
        copy(dir.path(), &[("2062", "a"), ("2392", "b"), ("3353", "c")]);
        let msg = err_names(load_scalar(dir.path(), &l).unwrap(), &dir.path().display().to_string());
        assert!(msg.contains("not evenly spaced"), "{msg}");
        // Two slices at the same place.
        let dir = tempfile::tempdir().unwrap();
        copy(dir.path(), &[("2062", "a"), ("2062", "b"), ("2392", "c")]);
        let msg = err_names(load_scalar(dir.path(), &l).unwrap(), &dir.path().display().to_string());
        assert!(msg.contains("same position"), "{msg}");
        // A truncated slice is not a DICOM image any more, or fails to decode: never a panic.
        let dir = tempfile::tempdir().unwrap();
        copy(dir.path(), &[("2062", "a"), ("2392", "b")]);
        let b = std::fs::read(dir.path().join("b")).unwrap();
        std::fs::write(dir.path().join("b"), &b[..b.len() - 100]).unwrap();
        err_names(load_scalar(dir.path(), &l).unwrap(), &dir.path().join("b").display().to_string());
        // Limits apply to the series' dims.
        let dir = tempfile::tempdir().unwrap();
        copy(dir.path(), &[("2062", "a"), ("2392", "b")]);
        let tight = LoadLimits { max_voxels: 100, max_dim: 4096 };
        err_names(load_scalar(dir.path(), &tight).unwrap(), &dir.path().display().to_string());
    }
}
