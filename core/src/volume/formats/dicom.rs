//! DICOM: a folder of single-frame slices of one series, or one multi-frame file
//! (`dicom-object` + `dicom-pixeldata` and the codecs of `dicom-transfer-syntax-registry`).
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
//!
//! A multi-frame file (NumberOfFrames > 1) is a volume of its own: its frames are the slices,
//! placed by the ImagePositionPatient of each frame's PlanePositionSequence in the
//! PerFrameFunctionalGroupsSequence (orientation, pixel spacing and rescale from the shared or
//! per-frame functional groups), or, for RT dose, by GridFrameOffsetVector along the normal from
//! ImagePositionPatient, with DoseGridScaling applied (a note says "values in Gy" when DoseUnits
//! is GY). A multi-frame file without either keeps its frames in stored order, spaced by
//! SpacingBetweenSlices (else SliceThickness, else 1), with a note.
//!
//! Transfer syntaxes ([`TRANSFER_SYNTAXES`]): implicit and explicit VR little endian, explicit VR
//! big endian, deflated explicit VR little endian, RLE lossless, JPEG baseline, extended and
//! lossless, JPEG 2000 (and HTJ2K, through the same OpenJPEG decoder). Any other is refused in
//! one line naming it and its UID before the pixel data is read (JPEG-LS: its decoder, CharLS,
//! needs cmake to build).
//!
//! Pixel formats: BitsAllocated 1 (packed bits, read as 0 and 1), 8, 16 or 32 with
//! PixelRepresentation 0 (unsigned) or 1 (signed), one sample per pixel. A value is the BitsStored
//! bits of its cell ending at HighBit (the top one its sign when signed): bits outside them, such as
//! overlays, are dropped. Native PixelData must hold Rows x Columns x frames cells (plus one byte
//! of padding to an even length); bytes after the pixel data that are not DICOM elements are
//! dropped with a note. MONOCHROME1 data is kept as stored (low values are what viewers show
//! bright), with a note.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use dicom_object::{DefaultDicomObject, InMemDicomObject, OpenFileOptions, Tag};
use dicom_pixeldata::{DecodedPixelData, PixelDecoder};

use super::{
    FormatError, LoadLimits, ScalarField, ScalarType, check_dims, check_finite, dicom_lengths, header_err, io_err, sanitize_spacing,
};

const SERIES_INSTANCE_UID: Tag = Tag(0x0020, 0x000E);
const SOP_CLASS_UID: Tag = Tag(0x0008, 0x0016);
const IMAGE_POSITION_PATIENT: Tag = Tag(0x0020, 0x0032);
const IMAGE_ORIENTATION_PATIENT: Tag = Tag(0x0020, 0x0037);
const SAMPLES_PER_PIXEL: Tag = Tag(0x0028, 0x0002);
const PHOTOMETRIC_INTERPRETATION: Tag = Tag(0x0028, 0x0004);
const NUMBER_OF_FRAMES: Tag = Tag(0x0028, 0x0008);
const ROWS: Tag = Tag(0x0028, 0x0010);
const COLUMNS: Tag = Tag(0x0028, 0x0011);
const PIXEL_SPACING: Tag = Tag(0x0028, 0x0030);
const BITS_ALLOCATED: Tag = Tag(0x0028, 0x0100);
const BITS_STORED: Tag = Tag(0x0028, 0x0101);
const HIGH_BIT: Tag = Tag(0x0028, 0x0102);
const PIXEL_REPRESENTATION: Tag = Tag(0x0028, 0x0103);
const RESCALE_INTERCEPT: Tag = Tag(0x0028, 0x1052);
const RESCALE_SLOPE: Tag = Tag(0x0028, 0x1053);
const SLICE_THICKNESS: Tag = Tag(0x0018, 0x0050);
const SPACING_BETWEEN_SLICES: Tag = Tag(0x0018, 0x0088);
const DOSE_UNITS: Tag = Tag(0x3004, 0x0002);
const GRID_FRAME_OFFSET_VECTOR: Tag = Tag(0x3004, 0x000C);
const DOSE_GRID_SCALING: Tag = Tag(0x3004, 0x000E);
const SHARED_FUNCTIONAL_GROUPS: Tag = Tag(0x5200, 0x9229);
const PER_FRAME_FUNCTIONAL_GROUPS: Tag = Tag(0x5200, 0x9230);
const PLANE_POSITION_SEQUENCE: Tag = Tag(0x0020, 0x9113);
const PLANE_ORIENTATION_SEQUENCE: Tag = Tag(0x0020, 0x9116);
const PIXEL_MEASURES_SEQUENCE: Tag = Tag(0x0028, 0x9110);
const PIXEL_VALUE_TRANSFORMATION_SEQUENCE: Tag = Tag(0x0028, 0x9145);
const PIXEL_DATA: Tag = Tag(0x7FE0, 0x0010);

/// Most files of a folder that are tried.
const MAX_FILES: usize = 100_000;
/// Gaps between slices may differ from their mean by this fraction.
const GAP_TOLERANCE: f64 = 0.03;
/// RLE expands at most 64 times: a replicate run is 2 bytes for up to 128 (PS3.5 §G.3.1).
const RLE_MAX_RATIO: u64 = 64;

/// How the pixel data of a transfer syntax is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Codec {
    /// Uncompressed: read by `dicom-object`.
    Native,
    /// Deflated data set (`flate2`, through `dicom-object`'s `deflate` feature); the pixels are native.
    Deflate,
    /// RLE, decoded here ([`rle_frame`]: 8, 16 and 32 bits; the registry's decoder has no 32).
    Rle,
    /// `jpeg-decoder` (pure Rust).
    Jpeg,
    /// OpenJPEG (C, compiled by `openjpeg-sys` with the `cc` crate).
    Jpeg2000,
}

/// Transfer syntaxes by UID (PS3.6 names) and how each is read; `None`: refused.
pub const TRANSFER_SYNTAXES: &[(&str, &str, Option<Codec>)] = &[
    ("1.2.840.10008.1.2", "Implicit VR Little Endian", Some(Codec::Native)),
    ("1.2.840.10008.1.2.1", "Explicit VR Little Endian", Some(Codec::Native)),
    ("1.2.840.10008.1.2.2", "Explicit VR Big Endian", Some(Codec::Native)),
    ("1.2.840.10008.1.2.1.99", "Deflated Explicit VR Little Endian", Some(Codec::Deflate)),
    ("1.2.840.10008.1.2.5", "RLE Lossless", Some(Codec::Rle)),
    ("1.2.840.10008.1.2.4.50", "JPEG Baseline (Process 1)", Some(Codec::Jpeg)),
    ("1.2.840.10008.1.2.4.51", "JPEG Extended (Process 2 & 4)", Some(Codec::Jpeg)),
    ("1.2.840.10008.1.2.4.57", "JPEG Lossless, Non-Hierarchical (Process 14)", Some(Codec::Jpeg)),
    (
        "1.2.840.10008.1.2.4.70",
        "JPEG Lossless, Non-Hierarchical, First-Order Prediction (Process 14 [Selection Value 1])",
        Some(Codec::Jpeg),
    ),
    ("1.2.840.10008.1.2.4.90", "JPEG 2000 Image Compression (Lossless Only)", Some(Codec::Jpeg2000)),
    ("1.2.840.10008.1.2.4.91", "JPEG 2000 Image Compression", Some(Codec::Jpeg2000)),
    ("1.2.840.10008.1.2.4.201", "High-Throughput JPEG 2000 Image Compression (Lossless Only)", Some(Codec::Jpeg2000)),
    ("1.2.840.10008.1.2.4.202", "High-Throughput JPEG 2000 with RPCL Options Image Compression (Lossless Only)", Some(Codec::Jpeg2000)),
    ("1.2.840.10008.1.2.4.203", "High-Throughput JPEG 2000 Image Compression", Some(Codec::Jpeg2000)),
    ("1.2.840.10008.1.2.1.98", "Encapsulated Uncompressed Explicit VR Little Endian", None),
    ("1.2.840.10008.1.2.4.80", "JPEG-LS Lossless Image Compression", None),
    ("1.2.840.10008.1.2.4.81", "JPEG-LS Lossy (Near-Lossless) Image Compression", None),
    ("1.2.840.10008.1.2.4.92", "JPEG 2000 Part 2 Multi-component Image Compression (Lossless Only)", None),
    ("1.2.840.10008.1.2.4.93", "JPEG 2000 Part 2 Multi-component Image Compression", None),
    ("1.2.840.10008.1.2.4.94", "JPIP Referenced", None),
    ("1.2.840.10008.1.2.4.95", "JPIP Referenced Deflate", None),
    ("1.2.840.10008.1.2.4.100", "MPEG2 Main Profile / Main Level", None),
    ("1.2.840.10008.1.2.4.101", "MPEG2 Main Profile / High Level", None),
    ("1.2.840.10008.1.2.4.102", "MPEG-4 AVC/H.264 High Profile / Level 4.1", None),
    ("1.2.840.10008.1.2.4.103", "MPEG-4 AVC/H.264 BD-compatible High Profile / Level 4.1", None),
    ("1.2.840.10008.1.2.4.107", "HEVC/H.265 Main Profile / Level 5.1", None),
    ("1.2.840.10008.1.2.4.108", "HEVC/H.265 Main 10 Profile / Level 5.1", None),
    ("1.2.840.10008.1.2.4.110", "JPEG XL Lossless", None),
    ("1.2.840.10008.1.2.4.111", "JPEG XL JPEG Recompression", None),
    ("1.2.840.10008.1.2.4.112", "JPEG XL", None),
    ("1.2.840.10008.1.2.8.1", "Deflated Image Frame Compression", None),
];

/// How the transfer syntax `uid` is read, or why it is refused (one line naming it and its UID).
pub fn codec_of(uid: &str) -> Result<Codec, String> {
    // A file without one in its meta group is read as explicit VR little endian, as the parser does.
    let uid = if uid.is_empty() { "1.2.840.10008.1.2.1" } else { uid };
    match TRANSFER_SYNTAXES.iter().find(|t| t.0 == uid) {
        Some((_, _, Some(codec))) => Ok(*codec),
        Some((_, name, None)) => {
            let why = if name.starts_with("JPEG-LS") { " (its decoder, CharLS, needs cmake to build)" } else { "" };
            Err(format!(
                "transfer syntax {name} ({uid}) is not supported{why}; expected uncompressed, deflated, RLE, JPEG baseline/extended/lossless or JPEG 2000"
            ))
        }
        None => Err(format!(
            "transfer syntax {uid} is not one this loader knows; expected uncompressed, deflated, RLE, JPEG baseline/extended/lossless or JPEG 2000"
        )),
    }
}

/// The PS3.6 name of a transfer syntax (its UID when unknown).
fn syntax_name(uid: &str) -> &str {
    TRANSFER_SYNTAXES.iter().find(|t| t.0 == uid).map_or(uid, |t| t.1)
}

/// What one file's header says.
#[derive(Clone, Debug)]
struct Slice {
    path: PathBuf,
    series: String,
    transfer_syntax: String,
    position: Option<[f64; 3]>,
    orientation: Option<[f64; 6]>,
    rows: u32,
    columns: u32,
    pixel_spacing: Option<[f64; 2]>,
    bits: u16,
    bits_stored: u16,
    high_bit: u16,
    signed: bool,
    samples: u16,
    photometric: String,
    frames: u32,
    slope: f64,
    intercept: f64,
    thickness: Option<f64>,
    spacing_between: Option<f64>,
    /// Per frame (enhanced multi-frame): the position and rescale of its functional groups.
    frame_positions: Option<Vec<Option<[f64; 3]>>>,
    frame_rescale: Vec<Option<(f64, f64)>>,
    /// RT dose: GridFrameOffsetVector, DoseGridScaling, DoseUnits.
    grid_offsets: Option<Vec<f64>>,
    dose_scaling: Option<f64>,
    dose_units: Option<String>,
    /// Encapsulated pixel data: the bytes of its fragments.
    fragment_bytes: Option<u64>,
    /// Bytes after the pixel data that were dropped.
    trailing: usize,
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

/// The bytes of an element stored with VR UN (some writers do so for known attributes), `None`
/// for another VR.
fn un_bytes(obj: &InMemDicomObject, tag: Tag) -> Option<Option<Vec<u8>>> {
    let e = obj.element_opt(tag).ok().flatten()?;
    if e.vr().to_string() != "UN" {
        return Some(None);
    }
    Some(Some(e.to_bytes().ok()?.into_owned()))
}

/// UN bytes as the text of a string VR (DS, IS, CS, UI): printable ASCII, padding trimmed.
fn un_text(bytes: &[u8]) -> Option<String> {
    let text = std::str::from_utf8(bytes).ok()?.trim_matches(['\0', ' ']);
    text.bytes().all(|b| (0x20..0x7F).contains(&b)).then(|| text.to_string())
}

fn floats(obj: &InMemDicomObject, tag: Tag) -> Option<Vec<f64>> {
    if let Some(bytes) = un_bytes(obj, tag)? {
        return un_text(&bytes)?.split('\\').map(|t| t.trim().parse().ok()).collect();
    }
    obj.element_opt(tag).ok().flatten()?.to_multi_float64().ok()
}

fn float(obj: &InMemDicomObject, tag: Tag) -> Option<f64> {
    floats(obj, tag)?.first().copied()
}

fn int(obj: &InMemDicomObject, tag: Tag) -> Option<i64> {
    if let Some(b) = un_bytes(obj, tag)? {
        // US (2 bytes), UL (4), or IS text.
        return match b.len() {
            2 => Some(u16::from_le_bytes([b[0], b[1]]) as i64),
            4 if un_text(&b).is_none_or(|t| t.parse::<i64>().is_err()) => Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as i64),
            _ => un_text(&b)?.split('\\').next()?.trim().parse().ok(),
        };
    }
    obj.element_opt(tag).ok().flatten()?.to_int::<i64>().ok()
}

fn text(obj: &InMemDicomObject, tag: Tag) -> Option<String> {
    if let Some(bytes) = un_bytes(obj, tag)? {
        return un_text(&bytes);
    }
    Some(obj.element_opt(tag).ok().flatten()?.to_str().ok()?.trim().to_string())
}

/// The items of the sequence `tag`.
fn items(obj: &InMemDicomObject, tag: Tag) -> &[InMemDicomObject] {
    obj.element_opt(tag).ok().flatten().and_then(|e| e.items()).unwrap_or(&[])
}

/// The first item of the sequence `inner` in the first item of `outer`.
fn group(outer: Option<&InMemDicomObject>, inner: Tag) -> Option<&InMemDicomObject> {
    items(outer?, inner).first()
}

fn finite<const N: usize>(v: Vec<f64>) -> Option<[f64; N]> {
    if v.iter().all(|x| x.is_finite()) { v.try_into().ok() } else { None }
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
    let mut bytes = std::fs::read(path).map_err(io_err(path))?;
    // The parser finds the magic code after a preamble or at the start; without it, it reads nothing.
    let mut walked = dicom_lengths::Walked::default();
    if bytes.get(128..132) == Some(b"DICM") || bytes.get(..4) == Some(b"DICM") {
        walked = dicom_lengths::check(&bytes).map_err(|e| header_err(path, e))?;
    }
    if walked.trailing > 0 {
        bytes.truncate(bytes.len() - walked.trailing);
    }
    let slice = read_header(path, FileBytes(std::sync::Arc::new(bytes)), &walked);
    if slice.is_none() && !walked.transfer_syntax.is_empty() {
        // The parser reads no data set of a transfer syntax it does not know.
        codec_of(&walked.transfer_syntax).map_err(|e| header_err(path, e))?;
    }
    Ok(slice)
}

fn read_header(path: &Path, bytes: FileBytes, walked: &dicom_lengths::Walked) -> Option<Slice> {
    let obj = OpenFileOptions::new().read_until(PIXEL_DATA).from_reader(&bytes.0[..]).ok()?;
    let rows = int(&obj, ROWS)?;
    let columns = int(&obj, COLUMNS)?;
    let shared = items(&obj, SHARED_FUNCTIONAL_GROUPS).first();
    let per_frame = items(&obj, PER_FRAME_FUNCTIONAL_GROUPS);
    // Enhanced multi-frame files keep these in functional groups: the shared ones, else the first frame's.
    let in_groups = |seq: Tag, tag: Tag| -> Option<Vec<f64>> {
        group(shared, seq).and_then(|g| floats(g, tag)).or_else(|| group(per_frame.first(), seq).and_then(|g| floats(g, tag)))
    };
    let rescale = |g: Option<&InMemDicomObject>| -> Option<(f64, f64)> {
        let t = group(g, PIXEL_VALUE_TRANSFORMATION_SEQUENCE)?;
        Some((float(t, RESCALE_SLOPE).unwrap_or(1.0), float(t, RESCALE_INTERCEPT).unwrap_or(0.0)))
    };
    let (slope, intercept) = match (float(&obj, RESCALE_SLOPE), float(&obj, RESCALE_INTERCEPT)) {
        (None, None) => rescale(shared).unwrap_or((1.0, 0.0)),
        (s, i) => (s.unwrap_or(1.0), i.unwrap_or(0.0)),
    };
    let frame_positions = (!per_frame.is_empty()).then(|| {
        per_frame
            .iter()
            .map(|f| group(Some(f), PLANE_POSITION_SEQUENCE).and_then(|g| floats(g, IMAGE_POSITION_PATIENT)).and_then(finite))
            .collect()
    });
    Some(Slice {
        path: path.to_owned(),
        series: text(&obj, SERIES_INSTANCE_UID).unwrap_or_default(),
        transfer_syntax: obj.meta().transfer_syntax().trim_end_matches(['\0', ' ']).to_string(),
        position: floats(&obj, IMAGE_POSITION_PATIENT).and_then(finite),
        orientation: floats(&obj, IMAGE_ORIENTATION_PATIENT)
            .or_else(|| in_groups(PLANE_ORIENTATION_SEQUENCE, IMAGE_ORIENTATION_PATIENT))
            .and_then(finite),
        rows: u32::try_from(rows).ok()?,
        columns: u32::try_from(columns).ok()?,
        pixel_spacing: floats(&obj, PIXEL_SPACING)
            .or_else(|| in_groups(PIXEL_MEASURES_SEQUENCE, PIXEL_SPACING))
            .and_then(|v| v.try_into().ok()),
        bits: int(&obj, BITS_ALLOCATED).and_then(|b| u16::try_from(b).ok()).unwrap_or(0),
        bits_stored: int(&obj, BITS_STORED).and_then(|b| u16::try_from(b).ok()).unwrap_or(0),
        high_bit: int(&obj, HIGH_BIT).and_then(|b| u16::try_from(b).ok()).unwrap_or(0),
        signed: int(&obj, PIXEL_REPRESENTATION) == Some(1),
        samples: int(&obj, SAMPLES_PER_PIXEL).and_then(|s| u16::try_from(s).ok()).unwrap_or(1),
        photometric: text(&obj, PHOTOMETRIC_INTERPRETATION).unwrap_or_default(),
        frames: int(&obj, NUMBER_OF_FRAMES).and_then(|f| u32::try_from(f).ok()).unwrap_or(1),
        slope,
        intercept,
        thickness: float(&obj, SLICE_THICKNESS).or_else(|| in_groups(PIXEL_MEASURES_SEQUENCE, SLICE_THICKNESS)?.first().copied()),
        spacing_between: float(&obj, SPACING_BETWEEN_SLICES)
            .or_else(|| in_groups(PIXEL_MEASURES_SEQUENCE, SPACING_BETWEEN_SLICES)?.first().copied()),
        frame_positions,
        frame_rescale: per_frame.iter().map(|f| rescale(Some(f))).collect(),
        grid_offsets: floats(&obj, GRID_FRAME_OFFSET_VECTOR),
        dose_scaling: float(&obj, DOSE_GRID_SCALING),
        dose_units: text(&obj, DOSE_UNITS),
        fragment_bytes: walked.fragments.map(|f| f.1),
        trailing: walked.trailing,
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

/// Non-image storage classes by SOP Class UID (DICOM PS3.4 Annex B), named
/// when a file or folder holds no image; a prefix ending in `.` covers a family.
const NON_IMAGE_CLASSES: [(&str, &str); 14] = [
    ("1.2.840.10008.5.1.4.1.1.88.", "structured report"),
    ("1.2.840.10008.5.1.4.1.1.481.3", "RT structure set"),
    ("1.2.840.10008.5.1.4.1.1.481.5", "RT plan"),
    ("1.2.840.10008.5.1.4.1.1.481.8", "RT ion plan"),
    ("1.2.840.10008.5.1.4.1.1.481.4", "RT beams treatment record"),
    ("1.2.840.10008.5.1.4.1.1.11.", "presentation state"),
    ("1.2.840.10008.5.1.4.1.1.104.1", "encapsulated PDF"),
    ("1.2.840.10008.5.1.4.1.1.104.2", "encapsulated CDA"),
    ("1.2.840.10008.5.1.4.1.1.66.1", "spatial registration"),
    ("1.2.840.10008.5.1.4.1.1.66.3", "deformable spatial registration"),
    ("1.2.840.10008.5.1.4.1.1.66", "raw data"),
    ("1.2.840.10008.5.1.4.1.1.9.", "waveform"),
    ("1.2.840.10008.1.3.10", "media storage directory (DICOMDIR)"),
    ("1.2.840.10008.5.1.4.1.1.104.", "encapsulated document"),
];

/// What a DICOM object without an image is, for messages: "structured report
/// (SOP class 1.2.840...)", or "object of SOP class X" for one not in the table.
fn object_kind(path: &Path) -> String {
    let uid = std::fs::read(path)
        .ok()
        .and_then(|bytes| OpenFileOptions::new().read_until(PIXEL_DATA).from_reader(&bytes[..]).ok())
        .and_then(|obj| {
            text(&obj, SOP_CLASS_UID).or_else(|| Some(obj.meta().media_storage_sop_class_uid().trim_end_matches(['\0', ' ']).to_owned()))
        })
        .filter(|u| !u.is_empty());
    let Some(uid) = uid else { return "object".to_owned() };
    let known = NON_IMAGE_CLASSES.iter().find(|(prefix, _)| if prefix.ends_with('.') { uid.starts_with(prefix) } else { uid == *prefix });
    match known {
        Some((_, what)) => format!("{what} (SOP class {uid})"),
        None => format!("object of SOP class {uid}"),
    }
}

/// Whether `path` is a DICOM Part 10 file (the magic `DICM` after the preamble).
pub fn is_dicom_file(path: &Path) -> bool {
    let mut head = [0u8; 132];
    std::fs::File::open(path).and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head)).is_ok() && &head[128..] == b"DICM"
}

/// Loads the series that the DICOM file `file` belongs to, from its folder
/// (as a viewer opens a series from one of its files).
pub fn load_series_of(file: &Path, limits: &LoadLimits) -> Result<ScalarField, FormatError> {
    let slice =
        read_slice(file)?.ok_or_else(|| header_err(file, format!("a DICOM {} without an image (no Rows/Columns)", object_kind(file))))?;
    let dir = file.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    load_series(dir, limits, Some(&slice.series))
}

/// Loads the largest DICOM series in the folder `dir`.
pub fn load(dir: &Path, limits: &LoadLimits) -> Result<ScalarField, FormatError> {
    load_series(dir, limits, None)
}

/// One slice of the volume: a single-frame file, or a frame of a multi-frame file.
#[derive(Clone, Copy, Debug)]
struct Plane<'a> {
    slice: &'a Slice,
    frame: u32,
    position: Option<[f64; 3]>,
    slope: f64,
    intercept: f64,
}

impl Plane<'_> {
    /// How messages name it: the file, and the frame (from 1) of a multi-frame file.
    fn label(&self) -> String {
        if self.slice.frames > 1 { format!("{} frame {}", name(&self.slice.path), self.frame + 1) } else { name(&self.slice.path) }
    }
}

/// The planes of the multi-frame file `s`, placed by its per-frame positions or grid frame
/// offsets (`None` positions: neither), with their rescale; notes say how.
fn frames_of<'a>(s: &'a Slice, notes: &mut Vec<String>) -> Result<Vec<Plane<'a>>, FormatError> {
    let n = s.frames as usize;
    let count_err = |what: &str, k: usize| header_err(&s.path, format!("{what} has {k} entries for NumberOfFrames {n}"));
    let positions: Vec<Option<[f64; 3]>> = if let Some(p) = s.frame_positions.as_ref().filter(|p| p.iter().any(Option::is_some)) {
        if p.len() != n {
            return Err(count_err("PerFrameFunctionalGroupsSequence", p.len()));
        }
        if let Some(k) = p.iter().position(Option::is_none) {
            return Err(header_err(&s.path, format!("frame {} has no PlanePositionSequence ImagePositionPatient", k + 1)));
        }
        notes.push(format!("multi-frame DICOM: {n} frames as slices, placed by their PlanePositionSequence"));
        p.clone()
    } else if let Some(off) = &s.grid_offsets {
        if off.len() != n {
            return Err(count_err("GridFrameOffsetVector", off.len()));
        }
        let ipp = s.position.ok_or_else(|| header_err(&s.path, "GridFrameOffsetVector without ImagePositionPatient"))?;
        let o = s.orientation.ok_or_else(|| header_err(&s.path, "GridFrameOffsetVector without ImageOrientationPatient"))?;
        let normal = cross([o[0], o[1], o[2]], [o[3], o[4], o[5]]);
        let len = dot(normal, normal).sqrt();
        if len.is_nan() || len <= 0.5 || off.iter().any(|v| !v.is_finite()) {
            return Err(header_err(&s.path, format!("ImageOrientationPatient {o:?} or GridFrameOffsetVector cannot place the frames")));
        }
        // Relative offsets start at 0; absolute ones at ImagePositionPatient's (PS3.3 C.8.8.3.2): both from the first.
        notes.push(format!("multi-frame DICOM: {n} frames as slices, placed by GridFrameOffsetVector"));
        off.iter().map(|&d| Some(std::array::from_fn(|i| ipp[i] + (d - off[0]) * normal[i] / len))).collect()
    } else {
        notes.push(format!("multi-frame DICOM: {n} frames as slices in stored order (no per-frame positions)"));
        vec![None; n]
    };
    let dose = s.dose_scaling.filter(|_| s.grid_offsets.is_some() || s.dose_units.is_some());
    if let Some(scaling) = dose {
        let units = s.dose_units.as_deref().unwrap_or("");
        notes.push(if units.eq_ignore_ascii_case("GY") {
            format!("RT dose: DoseGridScaling {scaling} applied; values in Gy")
        } else {
            format!("RT dose: DoseGridScaling {scaling} applied; DoseUnits {units:?}")
        });
    }
    Ok(positions
        .into_iter()
        .enumerate()
        .map(|(k, position)| {
            let (slope, intercept) = match dose {
                Some(scaling) => (scaling, 0.0),
                None => s.frame_rescale.get(k).copied().flatten().unwrap_or((s.slope, s.intercept)),
            };
            Plane { slice: s, frame: k as u32, position, slope, intercept }
        })
        .collect())
}

/// One RLE frame (PS3.5 Annex G): a 64-byte header (the number of segments, then 15 offsets),
/// one PackBits segment per byte of a cell, most significant first; the frame's cells as
/// little-endian bytes.
fn rle_frame(fragment: &[u8], pixels: usize, cell: usize) -> Result<Vec<u8>, String> {
    let word = |k: usize| fragment.get(4 * k..4 * k + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
    let segments = word(0).ok_or("an RLE fragment shorter than its 64-byte header")?;
    if segments != cell {
        return Err(format!("{segments} RLE segments for {cell}-byte cells (expected {cell})"));
    }
    let mut out = vec![0u8; pixels * cell];
    for k in 0..segments {
        let start = word(1 + k).unwrap_or(0);
        let end = if k + 1 < segments { word(2 + k).unwrap_or(0) } else { fragment.len() };
        let seg = fragment
            .get(start..end)
            .filter(|_| start >= 64)
            .ok_or_else(|| format!("RLE segment {k} at bytes {start}..{end} is outside its fragment of {} bytes", fragment.len()))?;
        // Segment k holds byte (cell - 1 - k) of each little-endian cell.
        let byte = cell - 1 - k;
        let (mut i, mut n) = (0usize, 0usize);
        while n < pixels && i < seg.len() {
            let h = seg[i] as i8;
            i += 1;
            if h >= 0 {
                let run = (h as usize + 1).min(pixels - n);
                let lit = seg.get(i..i + run).ok_or("an RLE literal run past its segment")?;
                for (j, &b) in lit.iter().enumerate() {
                    out[(n + j) * cell + byte] = b;
                }
                i += h as usize + 1;
                n += run;
            } else if h != -128 {
                let b = *seg.get(i).ok_or("an RLE replicate run past its segment")?;
                i += 1;
                let run = (1 - h as isize) as usize;
                for j in n..(n + run).min(pixels) {
                    out[j * cell + byte] = b;
                }
                n = (n + run).min(pixels);
            }
        }
        if n < pixels {
            return Err(format!("RLE segment {k} decodes to {n} of {pixels} bytes"));
        }
    }
    Ok(out)
}

/// A file's decoded pixel data, kept while its planes are read.
enum Decoded {
    Pixels(DecodedPixelData<'static>),
    /// RLE decoded here: little-endian cells of all frames.
    Cells(Vec<u8>),
    /// BitsAllocated 1: the packed bits of all frames, one after another.
    Bits(Vec<u8>),
    /// JPEG or JPEG 2000 multi-frame: each frame decoded on its own (in parallel).
    Frames(Vec<DecodedPixelData<'static>>),
}

/// An error and its sources, one after another ("Could not decode pixel data: ...: why").
fn causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let more = s.to_string();
        if !text.ends_with(&more) {
            text = format!("{text}: {more}");
        }
        source = s.source();
    }
    text
}

/// Decodes the pixel data of `s` (all frames), checking its size first.
fn decode(s: &Slice, codec: Codec) -> Result<Decoded, FormatError> {
    let cells = s.rows as u64 * s.columns as u64 * s.frames as u64;
    let expected = if s.bits == 1 { cells.div_ceil(8) } else { cells * (s.bits as u64 / 8) };
    if codec == Codec::Rle {
        let compressed = s.fragment_bytes.unwrap_or(0);
        if expected > compressed.saturating_mul(RLE_MAX_RATIO) {
            return Err(FormatError::Compressed {
                path: s.path.clone(),
                msg: format!("{compressed} bytes of RLE fragments cannot hold the {expected} bytes of {cells} pixels the header says"),
            });
        }
    }
    let obj: DefaultDicomObject =
        OpenFileOptions::new().from_reader(&s.bytes.0[..]).map_err(|e| header_err(&s.path, format!("cannot read the DICOM file: {e}")))?;
    let size_err = |actual: u64| FormatError::Size {
        path: s.path.clone(),
        actual,
        expected,
        what: format!("PixelData of {} x {} pixels x {} frames of {} bits", s.columns, s.rows, s.frames, s.bits),
    };
    // PixelData is padded to an even length.
    let fits = |actual: u64| actual == expected || actual == expected + (expected & 1);
    if s.bits == 1 {
        let px = obj.element(PIXEL_DATA).map_err(|e| header_err(&s.path, format!("no PixelData: {e}")))?;
        let bytes = px.to_bytes().map_err(|e| header_err(&s.path, format!("cannot read the packed PixelData: {e}")))?.into_owned();
        if !matches!(codec, Codec::Native | Codec::Deflate) {
            return Err(header_err(&s.path, "BitsAllocated 1 in a compressed transfer syntax is not supported"));
        }
        return if fits(bytes.len() as u64) { Ok(Decoded::Bits(bytes)) } else { Err(size_err(bytes.len() as u64)) };
    }
    if codec == Codec::Rle {
        let e = obj.element(PIXEL_DATA).map_err(|e| header_err(&s.path, format!("no PixelData: {e}")))?;
        let fragments = e.fragments().ok_or_else(|| header_err(&s.path, "RLE Lossless PixelData that is not encapsulated"))?;
        if fragments.len() != s.frames as usize {
            return Err(header_err(&s.path, format!("{} RLE fragments for {} frames (one fragment per frame)", fragments.len(), s.frames)));
        }
        let (pixels, cell) = (s.rows as usize * s.columns as usize, s.bits as usize / 8);
        // The frames decode in parallel and are joined in order.
        use rayon::prelude::*;
        let frames: Vec<Vec<u8>> = fragments
            .par_iter()
            .enumerate()
            .map(|(k, f)| rle_frame(f, pixels, cell).map_err(|e| header_err(&s.path, format!("frame {}: {e}", k + 1))))
            .collect::<Result<_, _>>()?;
        return Ok(Decoded::Cells(frames.concat()));
    }
    let decode_err = |e: dicom_pixeldata::Error| {
        header_err(&s.path, format!("cannot decode the pixel data ({}): {}", syntax_name(&s.transfer_syntax), causes(&e)))
    };
    if s.frames > 1 && matches!(codec, Codec::Jpeg | Codec::Jpeg2000) {
        // The compressed frames of a multi-frame file decode in parallel, kept in order.
        use rayon::prelude::*;
        let frames: Vec<DecodedPixelData<'static>> = (0..s.frames)
            .into_par_iter()
            .map(|k| {
                let px = obj.decode_pixel_data_frame(k).map_err(decode_err)?;
                if px.rows() != s.rows || px.columns() != s.columns {
                    return Err(header_err(&s.path, format!("frame {}: the pixel data does not match Rows/Columns", k + 1)));
                }
                // A short frame is refused when its plane is read (plane_values).
                Ok(px.to_owned())
            })
            .collect::<Result<_, _>>()?;
        return Ok(Decoded::Frames(frames));
    }
    let px = obj.decode_pixel_data().map_err(decode_err)?;
    if px.rows() != s.rows || px.columns() != s.columns || px.number_of_frames() != s.frames {
        return Err(header_err(&s.path, "the pixel data does not match Rows/Columns/NumberOfFrames"));
    }
    if !fits(px.data().len() as u64) {
        return Err(size_err(px.data().len() as u64));
    }
    let ow = obj.element(PIXEL_DATA).is_ok_and(|e| e.vr().to_string() == "OW");
    if s.transfer_syntax == "1.2.840.10008.1.2.2" && s.bits == 32 && ow {
        // Big endian OW: the parser gives each 16-bit word in little-endian order, so a 32-bit
        // cell comes as its high word, then its low word; put the low word first.
        let mut cells = px.data().to_vec();
        for c in cells.chunks_exact_mut(4) {
            c.rotate_left(2);
        }
        return Ok(Decoded::Cells(cells));
    }
    Ok(Decoded::Pixels(px.to_owned()))
}

/// Converts plane `p` of the decoded pixel data `px` into `out` (its `per_slice` values):
/// the stored bits, then the rescale.
fn plane_values(
    p: &Plane,
    px: &Decoded,
    first: &Slice,
    per_slice: usize,
    stored_type: ScalarType,
    out: &mut [f32],
) -> Result<(), FormatError> {
    let s = p.slice;
    let cell = first.bits as usize / 8;
    let (bits, data): (StoredBits, &[u8]) = match px {
        Decoded::Bits(bytes) => {
            let start = p.frame as usize * per_slice;
            for (o, i) in out.iter_mut().zip(start..start + per_slice) {
                *o = (((bytes[i / 8] >> (i % 8)) & 1) as f64 * p.slope + p.intercept) as f32;
            }
            return Ok(());
        }
        Decoded::Pixels(px) => (
            StoredBits::of(&s.path, first.bits, px.bits_stored(), px.high_bit(), first.signed)?,
            px.frame_data(p.frame).map_err(|e| header_err(&s.path, format!("no pixel data for {}: {e}", p.label())))?,
        ),
        Decoded::Frames(frames) => {
            let px = frames.get(p.frame as usize).ok_or_else(|| header_err(&s.path, format!("no pixel data for {}", p.label())))?;
            (
                StoredBits::of(&s.path, first.bits, px.bits_stored(), px.high_bit(), first.signed)?,
                px.frame_data(0).map_err(|e| header_err(&s.path, format!("no pixel data for {}: {e}", p.label())))?,
            )
        }
        Decoded::Cells(c) => (
            StoredBits::of(&s.path, first.bits, s.bits_stored, s.high_bit, first.signed)?,
            c.get(p.frame as usize * per_slice * cell..).unwrap_or_default(),
        ),
    };
    // The decoded cells, little-endian (as dicom-pixeldata and rle_frame give them).
    let Some(data) = data.get(..per_slice * cell) else {
        return Err(FormatError::Size {
            path: s.path.clone(),
            actual: data.len() as u64,
            expected: (per_slice * cell) as u64,
            what: format!("{} x {} pixels of {stored_type} in {}", s.columns, s.rows, p.label()),
        });
    };
    let signed = first.signed;
    for (o, c) in out.iter_mut().zip(data.chunks_exact(cell)) {
        let raw = match (c.len(), signed) {
            (1, false) => c[0] as f64,
            (1, true) => c[0] as i8 as f64,
            (2, false) => u16::from_le_bytes([c[0], c[1]]) as f64,
            (2, true) => i16::from_le_bytes([c[0], c[1]]) as f64,
            (_, false) => u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64,
            (_, true) => i32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64,
        };
        *o = (bits.value(raw) * p.slope + p.intercept) as f32;
    }
    Ok(())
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
        // Name what the folder holds instead, when it is DICOM (a report, a structure set, ...).
        let kinds: Vec<String> =
            files.iter().filter(|f| is_dicom_file(f)).map(|f| object_kind(f)).collect::<BTreeSet<_>>().into_iter().collect();
        let holds = if kinds.is_empty() { String::new() } else { format!(" (it holds {})", kinds.join(", ")) };
        return Err(bad(format!("no DICOM image among its {} files{holds}; expected a folder of DICOM slices", files.len())));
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
    let chosen: Vec<&Slice> = series.remove(uid).expect("chosen series");
    let first = chosen[0];
    let codec = codec_of(&first.transfer_syntax).map_err(|e| header_err(&first.path, e))?;
    for s in &chosen {
        let dct = ["1.2.840.10008.1.2.4.50", "1.2.840.10008.1.2.4.51"].contains(&s.transfer_syntax.as_str());
        if dct && s.bits_stored > 8 {
            return Err(header_err(
                &s.path,
                format!(
                    "transfer syntax {} ({}) with BitsStored {} is not supported: jpeg-decoder reads 8-bit DCT JPEG only (12-bit JPEG extended is not)",
                    syntax_name(&s.transfer_syntax),
                    s.transfer_syntax,
                    s.bits_stored
                ),
            ));
        }
        let fail = |what: &str| header_err(&s.path, format!("{what} differs from {} in the same series", name(&first.path)));
        if s.transfer_syntax != first.transfer_syntax {
            codec_of(&s.transfer_syntax).map_err(|e| header_err(&s.path, e))?;
        }
        if (s.rows, s.columns) != (first.rows, first.columns) {
            return Err(fail("Rows/Columns"));
        }
        if (s.bits, s.signed, s.samples) != (first.bits, first.signed, first.samples) {
            return Err(fail("the pixel format"));
        }
        if s.samples != 1 {
            return Err(header_err(&s.path, format!("{} samples per pixel; expected greyscale (1 sample per pixel)", s.samples)));
        }
        if s.frames == 0 || (s.frames > 1 && chosen.len() > 1) {
            return Err(header_err(
                &s.path,
                format!(
                    "NumberOfFrames {} in a series of {} files; expected one multi-frame file or single-frame slices",
                    s.frames,
                    chosen.len()
                ),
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
        (1, _) => ScalarType::U8,
        (8, false) => ScalarType::U8,
        (8, true) => ScalarType::I8,
        (16, false) => ScalarType::U16,
        (16, true) => ScalarType::I16,
        (32, false) => ScalarType::U32,
        (32, true) => ScalarType::I32,
        (b, _) => return Err(header_err(&first.path, format!("BitsAllocated {b}; expected 1, 8, 16 or 32"))),
    };
    let depth = if first.frames > 1 { first.frames as u64 } else { chosen.len() as u64 };
    let dims = check_dims(dir, [first.columns as u64, first.rows as u64, depth], limits)?;
    let multi_frame = first.frames > 1;
    let mut planes: Vec<Plane> = if multi_frame {
        frames_of(first, &mut notes)?
    } else {
        chosen.iter().map(|s| Plane { slice: s, frame: 0, position: s.position, slope: s.slope, intercept: s.intercept }).collect()
    };
    // Order along the slice normal.
    let z_spacing = if planes.len() == 1 {
        first.thickness.unwrap_or(1.0)
    } else if planes.iter().all(|p| p.position.is_none()) && multi_frame {
        first.spacing_between.or(first.thickness).unwrap_or(1.0)
    } else {
        let o = first.orientation.ok_or_else(|| header_err(&first.path, "no ImageOrientationPatient; cannot order the slices"))?;
        let normal = cross([o[0], o[1], o[2]], [o[3], o[4], o[5]]);
        let len = dot(normal, normal).sqrt();
        if len.is_nan() || len <= 0.5 {
            return Err(header_err(&first.path, format!("ImageOrientationPatient {o:?} has no slice normal (parallel row and column)")));
        }
        let mut keyed = Vec::with_capacity(planes.len());
        for p in &planes {
            let at = p.position.ok_or_else(|| header_err(&p.slice.path, "no ImagePositionPatient; cannot order the slices"))?;
            keyed.push((dot(at, normal) / len, *p));
        }
        keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.slice.path.cmp(&b.1.slice.path)).then(a.1.frame.cmp(&b.1.frame)));
        let gaps: Vec<f64> = keyed.windows(2).map(|w| w[1].0 - w[0].0).collect();
        let mean = (keyed[keyed.len() - 1].0 - keyed[0].0) / gaps.len() as f64;
        for (k, &g) in gaps.iter().enumerate() {
            if g <= 1e-6 * mean.abs().max(1.0) {
                return Err(bad(format!(
                    "slices {} and {} are at the same position {:.4} along the normal",
                    keyed[k].1.label(),
                    keyed[k + 1].1.label(),
                    keyed[k].0
                )));
            }
        }
        for (k, &g) in gaps.iter().enumerate() {
            if (g - mean).abs() > GAP_TOLERANCE * mean {
                return Err(bad(format!(
                    "slices are not evenly spaced: {} to {} is {g:.4} mm, the mean gap is {mean:.4} mm (tolerance {} %)",
                    keyed[k].1.label(),
                    keyed[k + 1].1.label(),
                    GAP_TOLERANCE * 100.0
                )));
            }
        }
        planes = keyed.into_iter().map(|(_, p)| p).collect();
        mean
    };
    let ps = first.pixel_spacing.map_or([1.0, 1.0], |p| [p[1], p[0]]);
    if first.pixel_spacing.is_none() {
        notes.push("no PixelSpacing: 1 used".into());
    }
    let spacing = sanitize_spacing([ps[0], ps[1], z_spacing], "the DICOM series", &mut notes);
    let per_slice = dims[0] as usize * dims[1] as usize;
    crate::volume::progress::begin("reading slices", planes.len() as u64);
    // Decoding and conversion run in parallel (rayon), each plane into its own place in `values`,
    // so the result keeps the order of `planes`. A folder's slices are decoded each on its own;
    // a multi-frame file is decoded once (its RLE frames in parallel), then its frames converted.
    let progress = crate::volume::progress::current();
    let whole =
        if multi_frame { Some(decode(first, codec_of(&first.transfer_syntax).map_err(|e| header_err(&first.path, e))?)?) } else { None };
    let mut values = vec![0f32; per_slice * planes.len()];
    {
        use rayon::prelude::*;
        let convert = |out: &mut [f32], p: &Plane| -> Result<(), FormatError> {
            let s = p.slice;
            crate::volume::progress::check().map_err(|e| header_err(&s.path, e.to_string()))?;
            if !p.slope.is_finite() || !p.intercept.is_finite() {
                return Err(header_err(&s.path, format!("RescaleSlope {} / RescaleIntercept {} are not finite", p.slope, p.intercept)));
            }
            let own;
            let px = match &whole {
                Some(px) => px,
                None => {
                    own = decode(s, codec_of(&s.transfer_syntax).map_err(|e| header_err(&s.path, e))?)?;
                    &own
                }
            };
            plane_values(p, px, first, per_slice, stored_type, out)?;
            crate::volume::progress::advance(1);
            Ok(())
        };
        values.par_chunks_mut(per_slice.max(1)).zip(planes.par_iter()).try_for_each(|(out, p)| match &progress {
            Some(pr) => crate::volume::progress::run_with(pr.clone(), || convert(out, p)),
            None => convert(out, p),
        })?;
    }
    drop(whole);
    if first.grid_offsets.is_none() && planes.iter().any(|p| p.slope != 1.0 || p.intercept != 0.0) {
        notes.push(format!("DICOM RescaleSlope {} and RescaleIntercept {} applied", planes[0].slope, planes[0].intercept));
    }
    check_finite(dir, &values, dims)?;
    if codec != Codec::Native {
        notes.push(format!("DICOM {}: decoded", syntax_name(&first.transfer_syntax)));
    }
    if first.bits == 1 {
        notes.push("BitsAllocated 1: packed bits read as 0 and 1".into());
    }
    if first.photometric.eq_ignore_ascii_case("MONOCHROME1") {
        notes.push("MONOCHROME1: values kept as stored (DICOM viewers show low values bright; a TF can invert)".into());
    }
    for s in chosen.iter().filter(|s| s.trailing > 0) {
        notes.push(format!("{}: {} bytes after the pixel data that are not DICOM elements were ignored", name(&s.path), s.trailing));
    }
    if multi_frame {
        notes.push(format!("DICOM multi-frame {}: {} frames", name(&first.path), planes.len()));
    } else {
        notes.push(format!("DICOM series {uid}: {} slices", planes.len()));
    }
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

    /// `name` of data/dicom-tests copied alone into a new folder (the files there share series UIDs).
    fn alone(name: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let to = dir.path().join(name);
        std::fs::copy(data("dicom-tests").join(name), &to).unwrap();
        (dir, to)
    }

    fn open(name: &str) -> ScalarField {
        let (_dir, p) = alone(name);
        load_scalar(&p, &LoadLimits::default()).unwrap().unwrap_or_else(|e| panic!("{name}: {e}"))
    }

    fn sum(f: &ScalarField) -> f64 {
        f.values.iter().map(|&v| v as f64).sum()
    }

    /// Expected values are pydicom's `pixel_array` (pydicom 3.0.2 with pylibjpeg for the JPEG and
    /// JPEG 2000 files), rescaled where the file says so.
    #[test]
    fn mr_small_native_rle_and_jpeg2000_lossless_agree_with_pydicom() {
        for name in ["MR_small.dcm", "MR_small_RLE.dcm", "MR_small_jp2klossless.dcm"] {
            let f = open(name);
            assert_eq!((f.dims, f.frames, f.stored_type), ([64, 64, 1], 1, ScalarType::I16), "{name}");
            assert_eq!(f.spacing, [0.3125, 0.3125, 0.8], "{name}");
            assert_eq!((f.min_max(), sum(&f)), ((127.0, 2145.0), 2125338.0), "{name}");
            assert_eq!([f.values[0], f.values[1], f.values[4095]], [905.0, 1019.0, 862.0], "{name}");
            let decoded = f.notes.iter().any(|n| n.ends_with(": decoded"));
            assert_eq!(decoded, name != "MR_small.dcm", "{name}: {:?}", f.notes);
        }
    }

    /// The frames of a multi-frame JPEG 2000 file decode in parallel and stay in stored order
    /// (data/dicom-tests/make_mr_j2k_3frames.py: frame k is MR_small + 100 k).
    #[test]
    fn multi_frame_jpeg2000_frames_keep_their_order() {
        let f = open("mr_small_j2k_3frames.dcm");
        assert_eq!((f.dims, f.stored_type), ([64, 64, 3], ScalarType::I16));
        let plane = 64 * 64;
        for (k, want) in [2125338.0, 2534938.0, 2944538.0].into_iter().enumerate() {
            let got: f64 = f.values[k * plane..(k + 1) * plane].iter().map(|&v| v as f64).sum();
            assert_eq!(got, want, "frame {k}");
        }
        assert_eq!([f.values[0], f.values[plane], f.values[2 * plane]], [905.0, 1005.0, 1105.0]);
    }

    #[test]
    fn deflated_jpeg_extended_and_jpeg2000_agree_with_pydicom() {
        let f = open("image_dfl.dcm");
        assert_eq!((f.dims, f.stored_type, f.spacing), ([512, 512, 1], ScalarType::U8, [1.0; 3]));
        assert_eq!((f.min_max(), sum(&f)), ((0.0, 255.0), 33322688.0));
        assert_eq!([f.values[0], f.values[1], f.values[512 * 512 - 1]], [213.0, 213.0, 188.0]);
        assert!(f.notes.iter().any(|n| n == "DICOM Deflated Explicit VR Little Endian: decoded"), "{:?}", f.notes);
        // JPEG baseline, made by data/dicom-tests/make_jpeg_baseline.py (lossy: pydicom's two
        // decoders differ too, the sum 200889 with pylibjpeg, 200740 with Pillow).
        let f = open("mr_small_jpeg_baseline.dcm");
        assert_eq!((f.dims, f.stored_type, f.spacing), ([64, 64, 1], ScalarType::U8, [0.3125, 0.3125, 0.8]));
        assert_eq!(f.min_max(), (0.0, 255.0));
        assert!((sum(&f) - 200889.0).abs() < 400.0, "{}", sum(&f));
        for (i, want) in [(0, 94.0), (1, 114.0), (4095, 93.0), (10 * 64 + 20, 21.0)] {
            assert!((f.values[i] - want).abs() <= 2.0, "voxel {i}: {} against {want}", f.values[i]);
        }
        assert!(f.notes.iter().any(|n| n == "DICOM JPEG Baseline (Process 1): decoded"), "{:?}", f.notes);
        // JPEG extended with 12-bit samples: jpeg-decoder has no 12-bit DCT; refused by name.
        let (_dir, p) = alone("JPGExtended.dcm");
        let msg = err_names(load_scalar(&p, &LoadLimits::default()).unwrap(), "JPGExtended.dcm");
        assert!(
            msg.contains("transfer syntax JPEG Extended (Process 2 & 4) (1.2.840.10008.1.2.4.51) with BitsStored 12 is not supported"),
            "{msg}"
        );
        // JPEG 2000 (lossy syntax), 14 bits stored, signed, RescaleIntercept -1024.
        let f = open("693_J2KI.dcm");
        assert_eq!((f.dims, f.stored_type), ([512, 512, 1], ScalarType::I16));
        assert_eq!((f.min_max(), sum(&f)), ((-2971.0 - 1024.0, 2836.0 - 1024.0), -2181784.0 - 1024.0 * 512.0 * 512.0));
        assert_eq!(f.values[0], -2016.0 - 1024.0);
    }

    #[test]
    fn jpeg_ls_and_unknown_syntaxes_are_refused_by_name() {
        let (_dir, p) = alone("MR_small_jpeg_ls_lossless.dcm");
        let msg = err_names(load_scalar(&p, &LoadLimits::default()).unwrap(), "MR_small_jpeg_ls_lossless.dcm");
        assert!(msg.contains("transfer syntax JPEG-LS Lossless Image Compression (1.2.840.10008.1.2.4.80) is not supported"), "{msg}");
        // The same file naming a syntax nobody knows (same length UID).
        let mut b = std::fs::read(&p).unwrap();
        let uid = b"1.2.840.10008.1.2.4.80";
        let at = b.windows(uid.len()).position(|w| w == uid).unwrap();
        b[at..at + uid.len()].copy_from_slice(b"1.2.840.10008.1.2.4.99");
        std::fs::write(&p, b).unwrap();
        let msg = err_names(load_scalar(&p, &LoadLimits::default()).unwrap(), "MR_small_jpeg_ls_lossless.dcm");
        assert!(msg.contains("transfer syntax 1.2.840.10008.1.2.4.99 is not one this loader knows"), "{msg}");
        assert_eq!(codec_of("1.2.840.10008.1.2.4.70"), Ok(Codec::Jpeg));
        assert!(
            codec_of("1.2.840.10008.1.2.4.81")
                .unwrap_err()
                .contains("JPEG-LS Lossy (Near-Lossless) Image Compression (1.2.840.10008.1.2.4.81)")
        );
    }

    #[test]
    fn rt_dose_frames_by_grid_offsets_with_dose_grid_scaling() {
        for name in ["rtdose.dcm", "rtdose_rle.dcm", "rtdose_expb.dcm"] {
            let f = open(name);
            assert_eq!((f.dims, f.frames, f.stored_type, f.spacing), ([10, 10, 15], 1, ScalarType::U32, [10.0, 10.0, 5.0]), "{name}");
            let (lo, hi) = f.min_max();
            assert!((lo - 0.795).abs() < 1e-6 && (hi - 1.254).abs() < 1e-6, "{name}: {lo} {hi}");
            assert!((sum(&f) - 1519.91).abs() < 1e-3, "{name}: {}", sum(&f));
            // pixel_array[frame, row, column] * 1e-6.
            for (i, raw) in [(0, 1249000.0), (1, 1249000.0), (10, 1192000.0), (100, 1248000.0), (1499, 799000.0), (735, 1073000.0)] {
                assert!((f.values[i] as f64 - raw * 1e-6).abs() < 1e-7, "{name} voxel {i}: {}", f.values[i]);
            }
            assert!(f.notes.iter().any(|n| n == "RT dose: DoseGridScaling 0.000001 applied; DoseUnits \"RELATIVE\""), "{:?}", f.notes);
            assert!(f.notes.iter().any(|n| n.contains("placed by GridFrameOffsetVector")), "{:?}", f.notes);
        }
        // DoseUnits GY.
        let (_dir, p) = alone("rtdose.dcm");
        let mut b = std::fs::read(&p).unwrap();
        let at = b.windows(8).position(|w| w == b"RELATIVE").unwrap();
        b[at..at + 8].copy_from_slice(b"GY      ");
        std::fs::write(&p, b).unwrap();
        let f = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
        assert!(f.notes.iter().any(|n| n.ends_with("applied; values in Gy")), "{:?}", f.notes);
    }

    #[test]
    fn enhanced_multi_frame_ordered_by_plane_positions() {
        // Made by data/dicom-tests/make_enhanced_mr.py: MR_small's pixels + 100 k in frame k, frames
        // at z = 2, 0, 1 slices, shared PixelSpacing 0.3125 \\ 0.625, SliceThickness 0.8, rescale 2, -10.
        let f = open("enhanced_mr_3frames.dcm");
        assert_eq!((f.dims, f.frames, f.stored_type), ([64, 64, 3], 1, ScalarType::I16));
        assert_eq!(f.spacing, [0.625, 0.3125, 0.8]);
        let n = 64 * 64;
        assert_eq!(
            [f.values[0], f.values[n], f.values[2 * n]],
            [(905.0 + 100.0) * 2.0 - 10.0, (905.0 + 200.0) * 2.0 - 10.0, 905.0 * 2.0 - 10.0]
        );
        assert_eq!(sum(&f), 15086748.0);
        assert!(f.notes.iter().any(|n| n.contains("3 frames as slices, placed by their PlanePositionSequence")), "{:?}", f.notes);
    }

    #[test]
    fn one_bit_segmentation() {
        // liver_1frame.dcm: a SEG of 512 x 512 packed bits; pydicom: 36233 ones, the first at row 145
        // column 254, the last at row 366 column 155.
        let f = open("liver_1frame.dcm");
        assert_eq!((f.dims, f.stored_type), ([512, 512, 1], ScalarType::U8));
        assert_eq!((f.min_max(), sum(&f)), ((0.0, 1.0), 36233.0));
        assert_eq!(f.values.iter().position(|&v| v == 1.0), Some(145 * 512 + 254));
        assert_eq!(f.values.iter().rposition(|&v| v == 1.0), Some(366 * 512 + 155));
        assert!((f.spacing[0] - 0.810547).abs() < 1e-6 && f.spacing[2] == 1.0, "{:?}", f.spacing);
        assert!(f.notes.iter().any(|n| n.starts_with("BitsAllocated 1")), "{:?}", f.notes);
    }

    #[test]
    fn monochrome1_and_trailing_bytes_are_notes() {
        let (_dir, p) = alone("MR_small.dcm");
        let plain = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
        let mut b = std::fs::read(&p).unwrap();
        let at = b.windows(11).position(|w| w == b"MONOCHROME2").unwrap();
        b[at + 10] = b'1';
        b.extend([0x5Au8; 37]);
        std::fs::write(&p, b).unwrap();
        let f = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
        assert_eq!(f.values, plain.values, "kept as stored");
        assert!(f.notes.iter().any(|n| n.starts_with("MONOCHROME1: values kept as stored")), "{:?}", f.notes);
        assert!(
            f.notes.iter().any(|n| n == "MR_small.dcm: 37 bytes after the pixel data that are not DICOM elements were ignored"),
            "{:?}",
            f.notes
        );
        // Without the garbage (only MR_small's own DataSetTrailingPadding after the pixel data): no such note.
        assert!(!plain.notes.iter().any(|n| n.contains("after the pixel data")), "{:?}", plain.notes);
    }

    #[test]
    fn bad_compressed_files() {
        let l = LoadLimits::default();
        // A JPEG 2000 fragment whose length runs past the file.
        let (_dir, p) = alone("693_J2KI.dcm");
        let mut b = std::fs::read(&p).unwrap();
        let at = b.windows(4).rposition(|w| w == [0xE0, 0x7F, 0x10, 0x00]).unwrap() + 12;
        b[at + 12..at + 16].copy_from_slice(&0x0100_0000u32.to_le_bytes());
        std::fs::write(&p, b).unwrap();
        let msg = err_names(load_scalar(&p, &l).unwrap(), "693_J2KI.dcm");
        assert!(msg.contains("a fragment of the encapsulated PixelData says it holds 16777216 bytes"), "{msg}");
        // Corrupt JPEG 2000 data: an error from the decoder, one line.
        let (_dir, p) = alone("MR_small_jp2klossless.dcm");
        let mut b = std::fs::read(&p).unwrap();
        let n = b.len();
        for x in &mut b[n - 2000..n - 1000] {
            *x ^= 0xA5;
        }
        std::fs::write(&p, b).unwrap();
        if let Err(e) = load_scalar(&p, &l).unwrap() {
            let msg = e.to_string();
            assert!(msg.contains("MR_small_jp2klossless.dcm") && !msg.contains('\n'), "{msg}");
        }
        // RLE fragments too small for the Rows the header says (10 -> 1000).
        let (_dir, p) = alone("rtdose_rle.dcm");
        let mut b = std::fs::read(&p).unwrap();
        let at = b.windows(8).position(|w| w == [0x28, 0x00, 0x10, 0x00, b'U', b'S', 2, 0]).unwrap() + 8;
        b[at..at + 2].copy_from_slice(&1000u16.to_le_bytes());
        std::fs::write(&p, b).unwrap();
        let msg = err_names(load_scalar(&p, &l).unwrap(), "rtdose_rle.dcm");
        assert!(msg.contains("bytes of RLE fragments cannot hold the 600000 bytes"), "{msg}");
        // A multi-frame file that is bigger than the limits.
        let tight = LoadLimits { max_voxels: 1000, max_dim: 4096 };
        let (_dir, p) = alone("rtdose.dcm");
        err_names(load_scalar(&p, &tight).unwrap(), "rtdose.dcm");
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

    /// One element of an explicit VR little endian data set, padded to even length.
    fn put_element(out: &mut Vec<u8>, group: u16, elem: u16, vr: &[u8; 2], value: &[u8]) {
        let mut value = value.to_vec();
        if value.len() % 2 == 1 {
            value.push(if vr == b"UI" || vr == b"OB" { 0 } else { b' ' });
        }
        out.extend(group.to_le_bytes());
        out.extend(elem.to_le_bytes());
        out.extend(vr);
        if matches!(vr, b"OB" | b"OW" | b"SQ" | b"UN" | b"UT") {
            out.extend([0, 0]);
            out.extend((value.len() as u32).to_le_bytes());
        } else {
            out.extend((value.len() as u16).to_le_bytes());
        }
        out.extend(value);
    }

    /// A DICOM Part 10 file of SOP class `class` with no image (a report, a plan).
    fn no_image(class: &str) -> Vec<u8> {
        let mut meta = Vec::new();
        put_element(&mut meta, 0x0002, 0x0001, b"OB", &[0, 1]);
        put_element(&mut meta, 0x0002, 0x0002, b"UI", class.as_bytes());
        put_element(&mut meta, 0x0002, 0x0003, b"UI", b"1.2.826.0.1.3680043.99.9");
        put_element(&mut meta, 0x0002, 0x0010, b"UI", b"1.2.840.10008.1.2.1");
        let mut out = vec![0u8; 128];
        out.extend(b"DICM");
        put_element(&mut out, 0x0002, 0x0000, b"UL", &(meta.len() as u32).to_le_bytes());
        out.extend(meta);
        put_element(&mut out, 0x0008, 0x0016, b"UI", class.as_bytes());
        put_element(&mut out, 0x0008, 0x0060, b"CS", b"SR");
        out
    }

    #[test]
    fn objects_without_an_image_are_refused_by_their_sop_class() {
        let dir = tempfile::tempdir().unwrap();
        let report = dir.path().join("report.dcm");
        std::fs::write(&report, no_image("1.2.840.10008.5.1.4.1.1.88.33")).unwrap();
        std::fs::write(dir.path().join("plan.dcm"), no_image("1.2.840.10008.5.1.4.1.1.481.5")).unwrap();
        let msg = load_series_of(&report, &LoadLimits::default()).unwrap_err().to_string();
        assert!(msg.contains("report.dcm") && msg.contains("structured report (SOP class 1.2.840.10008.5.1.4.1.1.88.33)"), "{msg}");
        let msg = load(dir.path(), &LoadLimits::default()).unwrap_err().to_string();
        assert!(msg.contains("no DICOM image among its 2 files") && msg.contains("RT plan") && msg.contains("structured report"), "{msg}");
        assert!(!msg.contains('\n'));
        std::fs::write(dir.path().join("odd.dcm"), no_image("1.2.3.4")).unwrap();
        let msg = load(dir.path(), &LoadLimits::default()).unwrap_err().to_string();
        assert!(msg.contains("object of SOP class 1.2.3.4"), "{msg}");
    }

    /// A minimal DICOM Part 10 file, explicit VR little endian, written here: one CT slice of
    /// `rows` x `columns` signed 16-bit pixels at `z` (axial: orientation 1\0\0\0\1\0), with the
    /// rescale given (`None`: the element is left out).
    fn tiny_ct(rows: u16, columns: u16, z: f64, pixels: &[i16], slope: Option<&str>, intercept: Option<&str>) -> Vec<u8> {
        let us = |v: u16| v.to_le_bytes().to_vec();
        let instance = format!("1.2.826.0.1.3680043.99.1.{}", (z * 10.0) as i64);
        let mut meta = Vec::new();
        put_element(&mut meta, 0x0002, 0x0001, b"OB", &[0, 1]);
        put_element(&mut meta, 0x0002, 0x0002, b"UI", b"1.2.840.10008.5.1.4.1.1.2");
        put_element(&mut meta, 0x0002, 0x0003, b"UI", instance.as_bytes());
        put_element(&mut meta, 0x0002, 0x0010, b"UI", b"1.2.840.10008.1.2.1");
        let mut out = vec![0u8; 128];
        out.extend(b"DICM");
        put_element(&mut out, 0x0002, 0x0000, b"UL", &(meta.len() as u32).to_le_bytes());
        out.extend(meta);
        put_element(&mut out, 0x0008, 0x0016, b"UI", b"1.2.840.10008.5.1.4.1.1.2");
        put_element(&mut out, 0x0008, 0x0018, b"UI", instance.as_bytes());
        put_element(&mut out, 0x0008, 0x0060, b"CS", b"CT");
        put_element(&mut out, 0x0020, 0x000E, b"UI", b"1.2.826.0.1.3680043.99.2");
        put_element(&mut out, 0x0020, 0x0032, b"DS", format!("-10\\20\\{z}").as_bytes());
        put_element(&mut out, 0x0020, 0x0037, b"DS", b"1\\0\\0\\0\\1\\0");
        put_element(&mut out, 0x0028, 0x0002, b"US", &us(1));
        put_element(&mut out, 0x0028, 0x0004, b"CS", b"MONOCHROME2");
        put_element(&mut out, 0x0028, 0x0010, b"US", &us(rows));
        put_element(&mut out, 0x0028, 0x0011, b"US", &us(columns));
        // Row spacing (y) 0.7, column spacing (x) 0.4.
        put_element(&mut out, 0x0028, 0x0030, b"DS", b"0.7\\0.4");
        put_element(&mut out, 0x0028, 0x0100, b"US", &us(16));
        put_element(&mut out, 0x0028, 0x0101, b"US", &us(16));
        put_element(&mut out, 0x0028, 0x0102, b"US", &us(15));
        put_element(&mut out, 0x0028, 0x0103, b"US", &us(1));
        if let Some(i) = intercept {
            put_element(&mut out, 0x0028, 0x1052, b"DS", i.as_bytes());
        }
        if let Some(s) = slope {
            put_element(&mut out, 0x0028, 0x1053, b"DS", s.as_bytes());
        }
        let px: Vec<u8> = pixels.iter().flat_map(|v| v.to_le_bytes()).collect();
        put_element(&mut out, 0x7FE0, 0x0010, b"OW", &px);
        out
    }

    #[test]
    fn rescale_slope_and_intercept_of_each_slice_apply_to_its_own_pixels() {
        let dir = tempfile::tempdir().unwrap();
        // 3 columns x 2 rows; the files' names are not in slice order, and each slice has its own
        // rescale: (2.5, -1024), (0.5, 10), slope 1.25 with no intercept (0).
        let raw: [[i16; 6]; 3] = [[-2000, -1, 0, 1, 400, 32767], [7, -32768, 1000, 3, -5, 12], [800, 801, -802, 0, 2, -3]];
        let slices =
            [("c.dcm", 0.0, Some("2.5"), Some("-1024")), ("a.dcm", 2.5, Some("0.5"), Some("10")), ("b.dcm", 5.0, Some("1.25"), None)];
        for ((name, z, slope, intercept), px) in slices.iter().zip(&raw) {
            std::fs::write(dir.path().join(name), tiny_ct(2, 3, *z, px, *slope, *intercept)).unwrap();
        }
        let f = load_scalar(dir.path(), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!((f.dims, f.frames, f.stored_type), ([3, 2, 3], 1, ScalarType::I16));
        assert_eq!(f.spacing, [0.4, 0.7, 2.5]);
        // By hand: z = 0 first (slope 2.5, intercept -1024), then z = 2.5, then z = 5.
        #[rustfmt::skip]
        let want = [
            -6024.0, -1026.5, -1024.0, -1021.5, -24.0, 80893.5,
            13.5, -16374.0, 510.0, 11.5, 7.5, 16.0,
            1000.0, 1001.25, -1002.5, 0.0, 2.5, -3.75,
        ];
        assert_eq!(f.values, want);
        // A slope that is not a binary fraction: raw * 0.1 + 0.3 in f64, rounded once to f32.
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("s0"), tiny_ct(2, 3, 0.0, &raw[0], Some("0.1"), Some("0.3"))).unwrap();
        std::fs::write(dir.path().join("s1"), tiny_ct(2, 3, 1.0, &raw[1], None, Some("-7"))).unwrap();
        let f = load_scalar(dir.path(), &LoadLimits::default()).unwrap().unwrap();
        assert_eq!(f.values[..6], [-199.7, 0.2, 0.3, 0.4, 40.3, 3277.0]);
        assert_eq!(f.values[6..], [0.0, -32775.0, 993.0, -4.0, -12.0, 5.0], "slope absent: 1");
        assert_eq!(f.spacing, [0.4, 0.7, 1.0]);
        // The same folder opened from one of its files: the same values.
        assert_eq!(load_scalar(&dir.path().join("s1"), &LoadLimits::default()).unwrap().unwrap().values, f.values);
    }
}
