//! One file's header: the tags read, the length-checked bytes, the stored-bits
//! rule, and the names of the non-image objects refused.

use super::*;

pub(super) const SERIES_INSTANCE_UID: Tag = Tag(0x0020, 0x000E);
pub(super) const SOP_CLASS_UID: Tag = Tag(0x0008, 0x0016);
pub(super) const IMAGE_POSITION_PATIENT: Tag = Tag(0x0020, 0x0032);
pub(super) const IMAGE_ORIENTATION_PATIENT: Tag = Tag(0x0020, 0x0037);
pub(super) const SAMPLES_PER_PIXEL: Tag = Tag(0x0028, 0x0002);
pub(super) const PHOTOMETRIC_INTERPRETATION: Tag = Tag(0x0028, 0x0004);
pub(super) const PLANAR_CONFIGURATION: Tag = Tag(0x0028, 0x0006);
pub(super) const NUMBER_OF_FRAMES: Tag = Tag(0x0028, 0x0008);
pub(super) const ROWS: Tag = Tag(0x0028, 0x0010);
pub(super) const COLUMNS: Tag = Tag(0x0028, 0x0011);
pub(super) const PIXEL_SPACING: Tag = Tag(0x0028, 0x0030);
pub(super) const BITS_ALLOCATED: Tag = Tag(0x0028, 0x0100);
pub(super) const BITS_STORED: Tag = Tag(0x0028, 0x0101);
pub(super) const HIGH_BIT: Tag = Tag(0x0028, 0x0102);
pub(super) const PIXEL_REPRESENTATION: Tag = Tag(0x0028, 0x0103);
pub(super) const PIXEL_PADDING_VALUE: Tag = Tag(0x0028, 0x0120);
pub(super) const PIXEL_PADDING_RANGE_LIMIT: Tag = Tag(0x0028, 0x0121);
pub(super) const RESCALE_INTERCEPT: Tag = Tag(0x0028, 0x1052);
pub(super) const RESCALE_SLOPE: Tag = Tag(0x0028, 0x1053);
pub(super) const SLICE_THICKNESS: Tag = Tag(0x0018, 0x0050);
pub(super) const SPACING_BETWEEN_SLICES: Tag = Tag(0x0018, 0x0088);
pub(super) const DOSE_UNITS: Tag = Tag(0x3004, 0x0002);
pub(super) const GRID_FRAME_OFFSET_VECTOR: Tag = Tag(0x3004, 0x000C);
pub(super) const DOSE_GRID_SCALING: Tag = Tag(0x3004, 0x000E);
pub(super) const SHARED_FUNCTIONAL_GROUPS: Tag = Tag(0x5200, 0x9229);
pub(super) const PER_FRAME_FUNCTIONAL_GROUPS: Tag = Tag(0x5200, 0x9230);
pub(super) const PLANE_POSITION_SEQUENCE: Tag = Tag(0x0020, 0x9113);
pub(super) const PLANE_ORIENTATION_SEQUENCE: Tag = Tag(0x0020, 0x9116);
pub(super) const PIXEL_MEASURES_SEQUENCE: Tag = Tag(0x0028, 0x9110);
pub(super) const PIXEL_VALUE_TRANSFORMATION_SEQUENCE: Tag = Tag(0x0028, 0x9145);
pub(super) const PIXEL_DATA: Tag = Tag(0x7FE0, 0x0010);
pub(super) const MODALITY: Tag = Tag(0x0008, 0x0060);
pub(super) const SERIES_DESCRIPTION: Tag = Tag(0x0008, 0x103E);
pub(super) const SERIES_NUMBER: Tag = Tag(0x0020, 0x0011);
/// Red, green, blue Palette Color Lookup Table Descriptor; the Data and the
/// Segmented Data are at the same offsets from theirs.
pub(super) const PALETTE_DESCRIPTORS: [Tag; 3] = [Tag(0x0028, 0x1101), Tag(0x0028, 0x1102), Tag(0x0028, 0x1103)];
pub(super) const PALETTE_DATA: [Tag; 3] = [Tag(0x0028, 0x1201), Tag(0x0028, 0x1202), Tag(0x0028, 0x1203)];
pub(super) const SEGMENTED_PALETTE_DATA: [Tag; 3] = [Tag(0x0028, 0x1221), Tag(0x0028, 0x1222), Tag(0x0028, 0x1223)];

/// What one file's header says.
#[derive(Clone, Debug)]
pub(super) struct Slice {
    pub(super) path: PathBuf,
    pub(super) series: String,
    /// Modality, SeriesDescription and SeriesNumber, for the list of series.
    pub(super) modality: String,
    pub(super) description: String,
    pub(super) series_number: Option<i64>,
    pub(super) transfer_syntax: String,
    pub(super) position: Option<[f64; 3]>,
    pub(super) orientation: Option<[f64; 6]>,
    pub(super) rows: u32,
    pub(super) columns: u32,
    pub(super) pixel_spacing: Option<[f64; 2]>,
    pub(super) bits: u16,
    pub(super) bits_stored: u16,
    pub(super) high_bit: u16,
    pub(super) signed: bool,
    pub(super) samples: u16,
    pub(super) photometric: String,
    /// PlanarConfiguration of a colour image (0: RGBRGB..., 1: RR..GG..BB..).
    pub(super) planar: u16,
    pub(super) frames: u32,
    pub(super) slope: f64,
    pub(super) intercept: f64,
    pub(super) thickness: Option<f64>,
    pub(super) spacing_between: Option<f64>,
    /// PixelPaddingValue and PixelPaddingRangeLimit, in stored units (signed when the pixels are).
    pub(super) padding: Option<(i64, Option<i64>)>,
    /// Per frame (enhanced multi-frame): the position and rescale of its functional groups.
    pub(super) frame_positions: Option<Vec<Option<[f64; 3]>>>,
    pub(super) frame_rescale: Vec<Option<(f64, f64)>>,
    /// RT dose: GridFrameOffsetVector, DoseGridScaling, DoseUnits.
    pub(super) grid_offsets: Option<Vec<f64>>,
    pub(super) dose_scaling: Option<f64>,
    pub(super) dose_units: Option<String>,
    /// Encapsulated pixel data: the bytes of its fragments.
    pub(super) fragment_bytes: Option<u64>,
    /// Bytes after the pixel data that were dropped.
    pub(super) trailing: usize,
    /// Native pixel data: the length of its PixelData value (a padded one is longer than the
    /// pixels it holds).
    pub(super) pixel_data_len: Option<u64>,
    /// PALETTE COLOR: the red, green and blue tables, or why they cannot be read.
    pub(super) palette: Option<Result<Palette, String>>,
    /// The file as read (and length-checked) once: its header and its pixel
    /// data are both parsed from these bytes.
    pub(super) bytes: FileBytes,
}

/// A file's bytes, shared between the copies of its [`Slice`].
#[derive(Clone)]
pub(super) struct FileBytes(pub(super) std::sync::Arc<Vec<u8>>);

impl std::fmt::Debug for FileBytes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} bytes", self.0.len())
    }
}

/// The bytes of an element stored with VR UN (some writers do so for known attributes), `None`
/// for another VR.
pub(super) fn un_bytes(obj: &InMemDicomObject, tag: Tag) -> Option<Option<Vec<u8>>> {
    let e = obj.element_opt(tag).ok().flatten()?;
    if e.vr().to_string() != "UN" {
        return Some(None);
    }
    Some(Some(e.to_bytes().ok()?.into_owned()))
}

/// UN bytes as the text of a string VR (DS, IS, CS, UI): printable ASCII, padding trimmed.
pub(super) fn un_text(bytes: &[u8]) -> Option<String> {
    let text = std::str::from_utf8(bytes).ok()?.trim_matches(['\0', ' ']);
    text.bytes().all(|b| (0x20..0x7F).contains(&b)).then(|| text.to_string())
}

pub(super) fn floats(obj: &InMemDicomObject, tag: Tag) -> Option<Vec<f64>> {
    if let Some(bytes) = un_bytes(obj, tag)? {
        return un_text(&bytes)?.split('\\').map(|t| t.trim().parse().ok()).collect();
    }
    obj.element_opt(tag).ok().flatten()?.to_multi_float64().ok()
}

pub(super) fn float(obj: &InMemDicomObject, tag: Tag) -> Option<f64> {
    floats(obj, tag)?.first().copied()
}

pub(super) fn int(obj: &InMemDicomObject, tag: Tag) -> Option<i64> {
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

pub(super) fn text(obj: &InMemDicomObject, tag: Tag) -> Option<String> {
    if let Some(bytes) = un_bytes(obj, tag)? {
        return un_text(&bytes);
    }
    Some(obj.element_opt(tag).ok().flatten()?.to_str().ok()?.trim().to_string())
}

/// The items of the sequence `tag`.
pub(super) fn items(obj: &InMemDicomObject, tag: Tag) -> &[InMemDicomObject] {
    obj.element_opt(tag).ok().flatten().and_then(|e| e.items()).unwrap_or(&[])
}

/// The first item of the sequence `inner` in the first item of `outer`.
pub(super) fn group(outer: Option<&InMemDicomObject>, inner: Tag) -> Option<&InMemDicomObject> {
    items(outer?, inner).first()
}

pub(super) fn finite<const N: usize>(v: Vec<f64>) -> Option<[f64; N]> {
    if v.iter().all(|x| x.is_finite()) { v.try_into().ok() } else { None }
}

/// Largest slice file read; a bigger file in the folder is not one of its slices.
pub(super) const MAX_SLICE_BYTES: u64 = 256 << 20;

/// The header of `path` (read up to the pixel data), `Ok(None)` when it is
/// not a DICOM image, and an error when it is one whose element lengths run
/// past its end ([`dicom_lengths`]: the parser would reserve them).
pub(super) fn read_slice(path: &Path) -> Result<Option<Slice>, FormatError> {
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

pub(super) fn read_header(path: &Path, bytes: FileBytes, walked: &dicom_lengths::Walked) -> Option<Slice> {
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
    let signed = int(&obj, PIXEL_REPRESENTATION) == Some(1);
    let bits = int(&obj, BITS_ALLOCATED).and_then(|b| u16::try_from(b).ok()).unwrap_or(0);
    // Writers store these as US (or UN) for signed pixels too: the cell's bits, read as signed.
    let stored = |v: i64| if signed && (2..=32).contains(&bits) && v >= 1 << (bits - 1) && v < 1 << bits { v - (1 << bits) } else { v };
    let padding = int(&obj, PIXEL_PADDING_VALUE).map(|v| (stored(v), int(&obj, PIXEL_PADDING_RANGE_LIMIT).map(stored)));
    Some(Slice {
        path: path.to_owned(),
        series: text(&obj, SERIES_INSTANCE_UID).unwrap_or_default(),
        modality: text(&obj, MODALITY).unwrap_or_default(),
        description: text(&obj, SERIES_DESCRIPTION).unwrap_or_default(),
        series_number: int(&obj, SERIES_NUMBER),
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
        bits,
        bits_stored: int(&obj, BITS_STORED).and_then(|b| u16::try_from(b).ok()).unwrap_or(0),
        high_bit: int(&obj, HIGH_BIT).and_then(|b| u16::try_from(b).ok()).unwrap_or(0),
        signed,
        samples: int(&obj, SAMPLES_PER_PIXEL).and_then(|s| u16::try_from(s).ok()).unwrap_or(1),
        photometric: text(&obj, PHOTOMETRIC_INTERPRETATION).unwrap_or_default().to_ascii_uppercase(),
        planar: int(&obj, PLANAR_CONFIGURATION).and_then(|p| u16::try_from(p).ok()).unwrap_or(0),
        frames: int(&obj, NUMBER_OF_FRAMES).and_then(|f| u32::try_from(f).ok()).unwrap_or(1),
        slope,
        intercept,
        thickness: float(&obj, SLICE_THICKNESS).or_else(|| in_groups(PIXEL_MEASURES_SEQUENCE, SLICE_THICKNESS)?.first().copied()),
        spacing_between: float(&obj, SPACING_BETWEEN_SLICES)
            .or_else(|| in_groups(PIXEL_MEASURES_SEQUENCE, SPACING_BETWEEN_SLICES)?.first().copied()),
        padding,
        frame_positions,
        frame_rescale: per_frame.iter().map(|f| rescale(Some(f))).collect(),
        grid_offsets: floats(&obj, GRID_FRAME_OFFSET_VECTOR),
        dose_scaling: float(&obj, DOSE_GRID_SCALING),
        dose_units: text(&obj, DOSE_UNITS),
        fragment_bytes: walked.fragments.map(|f| f.1),
        trailing: walked.trailing,
        pixel_data_len: walked.pixel_data_len,
        palette: photometric_is_palette(&obj).then(|| palette_of(&obj, signed, bits)),
        bytes,
    })
}

fn photometric_is_palette(obj: &InMemDicomObject) -> bool {
    text(obj, PHOTOMETRIC_INTERPRETATION).is_some_and(|p| p.eq_ignore_ascii_case("PALETTE COLOR"))
}

/// A PALETTE COLOR image's lookup tables (PS3.3 C.7.6.3.1.5 and .6): the stored value
/// `first` maps to entry 0; values below it take entry 0, values past the last entry the last.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Palette {
    pub(super) first: i64,
    /// Red, green and blue entries, as 8 bits (16-bit entries scaled by 255 / 65535).
    pub(super) rgb: [Vec<u8>; 3],
}

impl Palette {
    /// The colour of the stored value `v`.
    pub(super) fn colour(&self, v: i64) -> [u8; 3] {
        let n = self.rgb[0].len() as i64;
        let k = (v.saturating_sub(self.first)).clamp(0, n - 1) as usize;
        [self.rgb[0][k], self.rgb[1][k], self.rgb[2][k]]
    }
}

/// Reads the three tables: the descriptor's entry count (0 means 65536), first mapped value
/// (signed for signed pixels) and bits per entry; the data hold 1 or 2 bytes an entry (8-bit
/// entries packed, or each in a 16-bit word as some writers do), or segments that expand to the
/// table ([`expand_segmented`]).
pub(super) fn palette_of(obj: &InMemDicomObject, signed: bool, bits: u16) -> Result<Palette, String> {
    let mut first = None;
    let mut rgb: [Vec<u8>; 3] = Default::default();
    for (c, colour) in ["Red", "Green", "Blue"].iter().enumerate() {
        let (dt, data_tag, seg_tag) = (PALETTE_DESCRIPTORS[c], PALETTE_DATA[c], SEGMENTED_PALETTE_DATA[c]);
        let desc = ints(obj, dt)
            .filter(|d| d.len() == 3)
            .ok_or_else(|| format!("{colour}PaletteColorLookupTableDescriptor ({:04X},{:04X}) is missing or not 3 values", dt.0, dt.1))?;
        // The count and the bits are unsigned even when the VR is SS.
        let unsigned = |v: i64| if v < 0 { v + 65536 } else { v };
        let count = if desc[0] == 0 { 65536 } else { unsigned(desc[0]) as usize };
        // The first mapped value is US or SS: for signed pixels, its 16 bits read as signed.
        let f = if signed && (32768..65536).contains(&desc[1]) && bits <= 16 { desc[1] - 65536 } else { desc[1] };
        let nominal = unsigned(desc[2]);
        if *first.get_or_insert(f) != f {
            return Err(format!("{colour}PaletteColorLookupTableDescriptor's first mapped value {f} differs from the red table's"));
        }
        // 16-bit entries scale down to 8 bits; 8-bit entries kept in 16-bit words are as they are.
        let to_8 = |v: u16| if nominal == 16 { (v as f32 / 257.0).round() as u8 } else { v.min(255) as u8 };
        let Some(e) = obj.element_opt(data_tag).ok().flatten() else {
            let Some(seg) = obj.element_opt(seg_tag).ok().flatten() else {
                return Err(format!("no {colour}PaletteColorLookupTableData ({:04X},{:04X}) for PALETTE COLOR", data_tag.0, data_tag.1));
            };
            let name = format!("Segmented{colour}PaletteColorLookupTableData ({:04X},{:04X})", seg_tag.0, seg_tag.1);
            let bytes = seg.to_bytes().map_err(|e| format!("cannot read {name}: {e}"))?;
            // Items of the entries' size: bytes for 8-bit entries, little-endian words for 16-bit.
            let items: Vec<u16> = if nominal == 8 {
                bytes.iter().map(|&b| b as u16).collect()
            } else {
                bytes.chunks_exact(2).map(|w| u16::from_le_bytes([w[0], w[1]])).collect()
            };
            let table = expand_segmented(&items, nominal != 8, count).map_err(|e| format!("{name}: {e}"))?;
            rgb[c] = table.into_iter().map(to_8).collect();
            if rgb[c].len() != rgb[0].len() {
                return Err(format!("the {colour} palette has {} entries, the red one {}", rgb[c].len(), rgb[0].len()));
            }
            continue;
        };
        let bytes = e.to_bytes().map_err(|e| format!("cannot read {colour}PaletteColorLookupTableData: {e}"))?;
        // 1 or 2 bytes an entry (one padding byte of an odd count allowed).
        let per = if bytes.len() == count || bytes.len() == count + 1 {
            1
        } else if bytes.len() == 2 * count {
            2
        } else {
            return Err(format!(
                "{colour}PaletteColorLookupTableData ({:04X},{:04X}) holds {} bytes for {count} entries; expected {count} or {}",
                data_tag.0,
                data_tag.1,
                bytes.len(),
                2 * count
            ));
        };
        rgb[c] = if per == 1 {
            bytes[..count].to_vec()
        } else {
            bytes.chunks_exact(2).map(|w| to_8(u16::from_le_bytes([w[0], w[1]]))).collect()
        };
        if rgb[c].len() != rgb[0].len() {
            return Err(format!("the {colour} palette has {} entries, the red one {}", rgb[c].len(), rgb[0].len()));
        }
    }
    Ok(Palette { first: first.unwrap_or(0), rgb })
}

/// The integer values of a US/SS (or UN) multi-valued element.
fn ints(obj: &InMemDicomObject, tag: Tag) -> Option<Vec<i64>> {
    if let Some(b) = un_bytes(obj, tag)? {
        return (b.len() == 6).then(|| b.chunks_exact(2).map(|w| u16::from_le_bytes([w[0], w[1]]) as i64).collect());
    }
    obj.element_opt(tag).ok().flatten()?.to_multi_int::<i64>().ok()
}

/// Where a pixel's value lies in its cell (PS3.5 8.1.1): the `stored` bits
/// ending at `high_bit`, the highest of them the sign when signed. The bits
/// above and below (overlays, garbage) are not part of the value.
#[derive(Clone, Copy, Debug)]
pub(super) struct StoredBits {
    pub(super) allocated: u16,
    pub(super) stored: u16,
    pub(super) high_bit: u16,
    pub(super) signed: bool,
}

impl StoredBits {
    pub(super) fn of(path: &Path, allocated: u16, stored: u16, high_bit: u16, signed: bool) -> Result<Self, FormatError> {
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
    pub(super) fn value(self, raw: f64) -> f64 {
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

/// Non-image storage classes by SOP Class UID (DICOM PS3.4 Annex B), named
/// when a file or folder holds no image; a prefix ending in `.` covers a family.
pub(super) const NON_IMAGE_CLASSES: [(&str, &str); 14] = [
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
pub(super) fn object_kind(path: &Path) -> String {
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
