//! A walk over a DICOM file's element lengths before `dicom-object` parses
//! it. The parser reserves each element's declared length before reading it,
//! so a 4 KB file that says an element holds 3 GB makes it ask for 3 GB. This
//! walk refuses any length that runs past its file, its sequence or its item,
//! so what the parser then reserves is bounded by the file's real size.
//!
//! It reads the structure only (tags, VRs, lengths; PS3.5 §7): the file meta
//! group in explicit VR little endian, then the data set in the transfer
//! syntax the meta group names. A deflated data set is inflated here, at most
//! [`MAX_INFLATED`] bytes, and its elements walked against the inflated size.
//! Encapsulated pixel data (PS3.5 §A.4: PixelData of undefined length) is a
//! sequence of fragments, each an item of defined length whose bytes are
//! compressed data, never elements: the first (the basic offset table, a
//! whole number of 4-byte offsets) and every fragment must fit the file, and a
//! sequence delimiter of length 0 ends them. What follows the top-level
//! PixelData is walked too: elements such as DataSetTrailingPadding are fine,
//! and bytes that do not read as elements are reported as trailing, for the
//! loader to drop with a note.

const ITEM: (u16, u16) = (0xFFFE, 0xE000);
const ITEM_END: (u16, u16) = (0xFFFE, 0xE00D);
const SEQUENCE_END: (u16, u16) = (0xFFFE, 0xE0DD);
const PIXEL_DATA: (u16, u16) = (0x7FE0, 0x0010);
const UNDEFINED: u32 = 0xFFFF_FFFF;
/// Deeper nesting than real files have; deeper is refused (no stack overflow).
const MAX_DEPTH: usize = 32;
/// The most a deflated data set may inflate to: the bound on a stored slice
/// file, so that no element of either may ask the parser for more.
pub const MAX_INFLATED: u64 = 256 << 20;

#[derive(Clone, Copy)]
struct Syntax {
    explicit: bool,
    big_endian: bool,
}

/// What the walk found besides the lengths being sound.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Walked {
    /// The transfer syntax UID of the file meta group ("" when it names none).
    pub transfer_syntax: String,
    /// Where the top-level PixelData ends (`None`: no pixel data, or a deflated data set).
    pub pixel_data_end: Option<usize>,
    /// Encapsulated pixel data: the number of fragments after the basic offset table, and their bytes.
    pub fragments: Option<(usize, u64)>,
    /// Bytes after the top-level PixelData that do not read as elements (0 when what follows
    /// it, such as DataSetTrailingPadding, is sound).
    pub trailing: usize,
    /// The length of a native (not encapsulated) top-level PixelData value.
    pub pixel_data_len: Option<u64>,
}

struct Walk<'a> {
    bytes: &'a [u8],
    pos: usize,
    found: Walked,
    /// Where the last complete top-level element ends.
    top_end: usize,
}

impl Walk<'_> {
    fn u16(&mut self, be: bool) -> Result<u16, String> {
        let b = self.take(2)?;
        Ok(if be { u16::from_be_bytes([b[0], b[1]]) } else { u16::from_le_bytes([b[0], b[1]]) })
    }

    fn u32(&mut self, be: bool) -> Result<u32, String> {
        let b = self.take(4)?;
        let a = [b[0], b[1], b[2], b[3]];
        Ok(if be { u32::from_be_bytes(a) } else { u32::from_le_bytes(a) })
    }

    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len()).ok_or("the file ends inside an element header")?;
        let out = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(out)
    }

    /// An error when the last header read ran past `end` (the reads check the file's end only):
    /// the walk would go on where the parser does not.
    fn within(&self, end: usize) -> Result<(), String> {
        if self.pos > end {
            return Err(format!("an item or delimiter header runs {} bytes past the end of its item or sequence", self.pos - end));
        }
        Ok(())
    }

    /// Skips `len` bytes of a value that must end by `end`.
    fn value(&mut self, tag: (u16, u16), len: u32, end: usize) -> Result<(), String> {
        // The header itself may have run past the end of its item (the reads check the file only).
        let Some(remaining) = end.checked_sub(self.pos) else {
            return Err(format!(
                "the header of element ({:04X},{:04X}) runs {} bytes past the end of its item",
                tag.0,
                tag.1,
                self.pos - end
            ));
        };
        if len as usize > remaining {
            return Err(format!("element ({:04X},{:04X}) says it holds {len} bytes, but only {remaining} bytes remain", tag.0, tag.1));
        }
        self.pos += len as usize;
        Ok(())
    }

    /// Elements up to `end`, or up to an item's end marker when `in_item`.
    fn elements(&mut self, syntax: Syntax, end: usize, in_item: bool, depth: usize) -> Result<(), String> {
        if depth > MAX_DEPTH {
            return Err(format!("sequences nested deeper than {MAX_DEPTH}"));
        }
        while self.pos < end {
            let tag = (self.u16(syntax.big_endian)?, self.u16(syntax.big_endian)?);
            if tag == ITEM_END {
                self.u32(syntax.big_endian)?;
                self.within(end)?;
                return if in_item { Ok(()) } else { Err("an item end outside an item".into()) };
            }
            let (vr, len) = if syntax.explicit && tag.0 != 0xFFFE {
                let vr = self.take(2)?;
                let vr = [vr[0], vr[1]];
                if has_long_length(&vr) {
                    self.take(2)?;
                    (Some(vr), self.u32(syntax.big_endian)?)
                } else {
                    (Some(vr), self.u16(syntax.big_endian)? as u32)
                }
            } else {
                (None, self.u32(syntax.big_endian)?)
            };
            if let Some(size) = vr.and_then(|v| value_size(&v)).filter(|&n| len != UNDEFINED && len % n != 0) {
                // dicom-parser reads whole values and would go on from the wrong byte.
                let vr = String::from_utf8_lossy(&vr.unwrap_or_default()).into_owned();
                return Err(format!(
                    "element ({:04X},{:04X}) of VR {vr} says it holds {len} bytes, not a whole number of {size}-byte values",
                    tag.0, tag.1
                ));
            }
            let top_pixel_data = tag == PIXEL_DATA && depth == 0 && !in_item;
            if len == UNDEFINED && tag == PIXEL_DATA {
                // Encapsulated pixel data (in an icon image sequence too): fragments.
                let fragments = self.fragments(syntax, end)?;
                if top_pixel_data {
                    self.found.fragments = Some(fragments);
                    self.found.pixel_data_end = Some(self.pos);
                    return Ok(());
                }
                continue;
            }
            if len == UNDEFINED {
                // A sequence or UN: items up to the sequence's end.
                self.items(syntax, end, None, depth)?;
                continue;
            }
            let value_end = self.pos.saturating_add(len as usize);
            let is_sequence = vr == Some(*b"SQ") || (vr.is_none() && tag != PIXEL_DATA && self.starts_an_item(syntax, len));
            if is_sequence && value_end <= end {
                self.items(syntax, value_end, Some(value_end), depth)?;
            } else {
                self.value(tag, len, end)?;
            }
            if top_pixel_data {
                self.found.pixel_data_end = Some(self.pos);
                self.found.pixel_data_len = Some(len as u64);
                return Ok(());
            }
            if depth == 0 && !in_item {
                self.top_end = self.pos;
            }
        }
        if in_item { Err("the file ends inside an item".into()) } else { Ok(()) }
    }

    /// The items of encapsulated pixel data up to its sequence delimiter: the basic offset
    /// table, then the fragments (their count and bytes). No item is read as elements.
    fn fragments(&mut self, syntax: Syntax, end: usize) -> Result<(usize, u64), String> {
        let (mut count, mut bytes, mut first) = (0usize, 0u64, true);
        loop {
            let tag = (self.u16(syntax.big_endian)?, self.u16(syntax.big_endian)?);
            let len = self.u32(syntax.big_endian)?;
            self.within(end)?;
            match tag {
                SEQUENCE_END if len == 0 => return Ok((count, bytes)),
                SEQUENCE_END => {
                    return Err(format!("the sequence delimiter of the encapsulated PixelData has length {len} (expected 0)"));
                }
                ITEM if len == UNDEFINED => return Err("a fragment of the encapsulated PixelData has an undefined length".into()),
                ITEM => {
                    let remaining =
                        end.checked_sub(self.pos).ok_or("a fragment header of the encapsulated PixelData runs past the end of its item")?;
                    if len as usize > remaining {
                        return Err(format!(
                            "a fragment of the encapsulated PixelData says it holds {len} bytes, but only {remaining} bytes remain"
                        ));
                    }
                    if first && !len.is_multiple_of(4) {
                        return Err(format!(
                            "the basic offset table of the encapsulated PixelData holds {len} bytes, not a whole number of 4-byte offsets"
                        ));
                    }
                    self.pos += len as usize;
                    if !first {
                        count += 1;
                        bytes += len as u64;
                    }
                    first = false;
                }
                _ => {
                    return Err(format!("({:04X},{:04X}) where a fragment of the encapsulated PixelData should be", tag.0, tag.1));
                }
            }
        }
    }

    /// Whether an implicit-VR value of `len` bytes starts with an item tag
    /// (a sequence; implicit VR does not say so).
    fn starts_an_item(&self, syntax: Syntax, len: u32) -> bool {
        let Some(b) = self.bytes.get(self.pos..self.pos + 4).filter(|_| len >= 8) else { return false };
        let read = |i: usize| if syntax.big_endian { u16::from_be_bytes([b[i], b[i + 1]]) } else { u16::from_le_bytes([b[i], b[i + 1]]) };
        (read(0), read(2)) == ITEM
    }

    /// The items of a sequence, up to `end` (a defined length) or to the
    /// sequence end marker.
    fn items(&mut self, syntax: Syntax, end: usize, defined_end: Option<usize>, depth: usize) -> Result<(), String> {
        loop {
            if defined_end == Some(self.pos) {
                return Ok(());
            }
            let tag = (self.u16(syntax.big_endian)?, self.u16(syntax.big_endian)?);
            let len = self.u32(syntax.big_endian)?;
            self.within(end)?;
            match tag {
                SEQUENCE_END => return Ok(()),
                ITEM if len == UNDEFINED => self.elements(syntax, end, true, depth + 1)?,
                ITEM => {
                    let item_end = self.pos.checked_add(len as usize).filter(|&e| e <= end).ok_or_else(|| {
                        format!("an item says it holds {len} bytes, but only {} bytes remain", end.saturating_sub(self.pos))
                    })?;
                    // Encapsulated pixel data fragments are not data sets: only their length matters.
                    if self.starts_a_data_set(item_end) {
                        self.elements(syntax, item_end, false, depth + 1)?;
                    }
                    self.pos = item_end;
                }
                _ => return Err(format!("({:04X},{:04X}) where a sequence item should be", tag.0, tag.1)),
            }
        }
    }

    /// Whether the bytes up to `end` read as elements (an item of a
    /// sequence) rather than a pixel fragment: a cheap look at the first tag's group.
    fn starts_a_data_set(&self, end: usize) -> bool {
        end.saturating_sub(self.pos) >= 8 && self.bytes[self.pos..self.pos + 2] != [0xFE, 0xFF]
    }
}

/// The size of one value of a binary VR.
fn value_size(vr: &[u8; 2]) -> Option<u32> {
    match vr {
        b"SS" | b"US" | b"OW" => Some(2),
        b"SL" | b"UL" | b"FL" | b"AT" | b"OF" | b"OL" => Some(4),
        b"FD" | b"OD" | b"SV" | b"UV" | b"OV" => Some(8),
        _ => None,
    }
}

/// Whether a VR's length takes 4 bytes after 2 reserved ones (PS3.5
/// §7.1.2): all but the 2-byte-length VRs, and so, as dicom-parser reads
/// them, every VR it does not know.
pub(crate) fn has_long_length(vr: &[u8]) -> bool {
    !matches!(
        vr,
        b"AE"
            | b"AS"
            | b"AT"
            | b"CS"
            | b"DA"
            | b"DS"
            | b"DT"
            | b"FL"
            | b"FD"
            | b"IS"
            | b"LO"
            | b"LT"
            | b"PN"
            | b"SH"
            | b"SL"
            | b"SS"
            | b"ST"
            | b"TM"
            | b"UI"
            | b"UL"
            | b"US"
    )
}

/// The raw deflate stream `bytes` inflated, or why not (corrupt, or past
/// [`MAX_INFLATED`]).
fn inflate(bytes: &[u8]) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let mut out = Vec::new();
    flate2::read::DeflateDecoder::new(bytes)
        .take(MAX_INFLATED + 1)
        .read_to_end(&mut out)
        .map_err(|e| format!("the deflated data set does not inflate: {e}"))?;
    if out.len() as u64 > MAX_INFLATED {
        return Err(format!("the deflated data set inflates past {} MiB", MAX_INFLATED >> 20));
    }
    Ok(out)
}

/// `Err` with why when an element, item or sequence of the DICOM file
/// `bytes` declares more bytes than it can hold; else what the walk found.
pub fn check(bytes: &[u8]) -> Result<Walked, String> {
    // After the preamble and magic code, or after the magic code alone (as dicom-object reads them).
    let start = if bytes.get(128..132) == Some(b"DICM") {
        132
    } else if bytes.get(..4) == Some(b"DICM") {
        4
    } else {
        0
    };
    let mut walk = Walk { bytes, pos: start, found: Walked::default(), top_end: start };
    // The file meta group: explicit VR little endian, group 0002.
    let mut transfer_syntax = String::new();
    while walk.bytes.get(walk.pos..walk.pos + 4).is_some_and(|t| t[..2] == [0x02, 0x00]) {
        let element = u16::from_le_bytes([walk.bytes[walk.pos + 2], walk.bytes[walk.pos + 3]]);
        walk.pos += 4;
        let vr = walk.take(2)?;
        let len = if has_long_length(vr) {
            walk.take(2)?;
            walk.u32(false)?
        } else {
            walk.u16(false)? as u32
        };
        let value_start = walk.pos;
        walk.value((0x0002, element), len, bytes.len())?;
        if element == 0x0010 {
            transfer_syntax = String::from_utf8_lossy(&bytes[value_start..walk.pos]).trim_end_matches(['\0', ' ']).to_owned();
        }
    }
    walk.found.transfer_syntax = transfer_syntax.clone();
    let syntax = match transfer_syntax.as_str() {
        "1.2.840.10008.1.2" => Syntax { explicit: false, big_endian: false },
        "1.2.840.10008.1.2.2" => Syntax { explicit: true, big_endian: true },
        // Deflated: the data set after the meta group is a raw deflate stream
        // of explicit VR little endian; walk what it inflates to.
        "1.2.840.10008.1.2.1.99" => {
            let inflated = inflate(&bytes[walk.pos..])?;
            let mut inner = Walk { bytes: &inflated, pos: 0, found: Walked::default(), top_end: 0 };
            let explicit = Syntax { explicit: true, big_endian: false };
            inner.elements(explicit, inflated.len(), false, 0).map_err(|e| format!("in the deflated data set: {e}"))?;
            // The parser reads on past the pixel data in the stream, and bytes
            // there cannot be dropped as a stored file's are: they must be sound.
            if let Some(end) = inner.found.pixel_data_end.filter(|&e| e < inflated.len()) {
                let mut rest = Walk { bytes: &inflated, pos: end, found: Walked::default(), top_end: end };
                rest.elements(explicit, inflated.len(), false, 0)
                    .map_err(|e| format!("in the deflated data set, after the pixel data: {e}"))?;
            }
            walk.found.fragments = inner.found.fragments;
            return Ok(walk.found);
        }
        // Explicit VR little endian, and every compressed syntax (whose data set is).
        _ => Syntax { explicit: true, big_endian: false },
    };
    if syntax.explicit && !syntax.big_endian && implicit_vr_at(bytes, walk.pos) {
        // Some writers put an implicit VR data set under an explicit syntax; pydicom guesses
        // so and reads on, but the parser reads it as its syntax says.
        return Err(format!(
            "its data set is in implicit VR, but its transfer syntax {} says explicit VR",
            crate::text::one_line(&transfer_syntax)
        ));
    }
    walk.elements(syntax, bytes.len(), false, 0)?;
    if let Some(end) = walk.found.pixel_data_end.filter(|&e| e < bytes.len()) {
        // What follows the pixel data: sound elements, or bytes the loader drops.
        let mut rest = Walk { bytes, pos: end, found: Walked::default(), top_end: end };
        if rest.elements(syntax, bytes.len(), false, 0).is_err() || rest.found.pixel_data_end.is_some() {
            // Sound elements (such as DataSetTrailingPadding) are kept; the rest is dropped.
            let kept = if rest.found.pixel_data_end.is_some() { end } else { rest.top_end };
            walk.found.trailing = bytes.len() - kept;
        }
    }
    Ok(walk.found)
}

/// Whether the element at `pos` (little endian) is written in implicit VR: where explicit VR
/// has its two VR letters, it holds a length's low bytes instead (a first element that is not
/// an item tag, whose "VR" is not two capital letters).
fn implicit_vr_at(bytes: &[u8], pos: usize) -> bool {
    match bytes.get(pos..pos + 6) {
        Some(e) => e[..2] != [0xFE, 0xFF] && !e[4..6].iter().all(u8::is_ascii_uppercase),
        None => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(name: &str) -> Vec<u8> {
        std::fs::read(crate::repo_path("data/scalar/dicom-ct5n").join(name)).unwrap()
    }

    /// The offset of the 2-byte length of the first top-level element of `vr`
    /// (explicit VR little endian), and its value length.
    fn find_short_element(b: &[u8], vr: [u8; 2]) -> Option<(usize, usize)> {
        let mut pos = 132;
        while pos + 8 <= b.len() {
            let this = [b[pos + 4], b[pos + 5]];
            let (len_at, len, header) = if has_long_length(&this) {
                (pos + 8, u32::from_le_bytes([b[pos + 8], b[pos + 9], b[pos + 10], b[pos + 11]]) as usize, 12)
            } else {
                (pos + 6, u16::from_le_bytes([b[pos + 6], b[pos + 7]]) as usize, 8)
            };
            if this == vr {
                return Some((len_at, len));
            }
            pos += header + len;
        }
        None
    }

    /// The offset of the first element after the file meta group.
    fn data_set_start(b: &[u8]) -> usize {
        let mut pos = 132;
        while b[pos..pos + 2] == [0x02, 0x00] {
            let long = has_long_length(&b[pos + 4..pos + 6]);
            pos += if long {
                12 + u32::from_le_bytes(b[pos + 8..pos + 12].try_into().unwrap()) as usize
            } else {
                8 + u16::from_le_bytes([b[pos + 6], b[pos + 7]]) as usize
            };
        }
        pos
    }

    #[test]
    fn an_implicit_data_set_under_an_explicit_syntax_is_named() {
        // The first element rewritten in implicit VR (its 4-byte length where VR and length were).
        let mut b = data("2062");
        let at = data_set_start(&b);
        assert!(!has_long_length(&b[at + 4..at + 6]));
        let len = u16::from_le_bytes([b[at + 6], b[at + 7]]) as u32;
        b[at + 4..at + 8].copy_from_slice(&len.to_le_bytes());
        let msg = check(&b).unwrap_err();
        assert_eq!(msg, "its data set is in implicit VR, but its transfer syntax 1.2.840.10008.1.2.1 says explicit VR");
    }

    #[test]
    fn the_sample_series_walks_cleanly() {
        for name in ["2062", "2392", "2693", "3023", "3353"] {
            let walked = check(&data(name)).unwrap();
            assert_eq!(walked.transfer_syntax, "1.2.840.10008.1.2.1", "{name}");
            assert_eq!((walked.pixel_data_end, walked.trailing), (Some(data(name).len()), 0), "{name}");
        }
    }

    fn test_file(name: &str) -> Vec<u8> {
        std::fs::read(crate::repo_path("data/dicom-tests").join(name)).unwrap()
    }

    /// Where the first item of the encapsulated PixelData starts (after its 12-byte header).
    fn first_item(b: &[u8]) -> usize {
        b.windows(4).rposition(|w| w == [0xE0, 0x7F, 0x10, 0x00]).unwrap() + 12
    }

    #[test]
    fn encapsulated_pixel_data_is_fragments_not_elements() {
        for (name, ts, fragments) in [
            ("MR_small_RLE.dcm", "1.2.840.10008.1.2.5", 1),
            ("693_J2KI.dcm", "1.2.840.10008.1.2.4.91", 1),
            ("JPGExtended.dcm", "1.2.840.10008.1.2.4.51", 1),
            ("rtdose_rle.dcm", "1.2.840.10008.1.2.5", 15),
        ] {
            let b = test_file(name);
            let walked = check(&b).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(walked.transfer_syntax, ts, "{name}");
            assert_eq!(walked.fragments.map(|f| f.0), Some(fragments), "{name}");
            assert_eq!(walked.trailing, 0, "{name}");
        }
        // MR_small_RLE.dcm: DataSetTrailingPadding (FFFC,FFFC) follows the pixel data.
        let b = test_file("MR_small_RLE.dcm");
        assert_eq!((check(&b).unwrap().pixel_data_end, b.len()), (Some(7652), 7790));
        let b = test_file("693_J2KI.dcm");
        let at = first_item(&b);
        // The basic offset table: an item tag, then its length (0 here).
        assert_eq!(&b[at..at + 4], &[0xFE, 0xFF, 0x00, 0xE0]);
        let bot = u32::from_le_bytes(b[at + 4..at + 8].try_into().unwrap()) as usize;
        let frag = at + 8 + bot;
        // A fragment longer than the file.
        let mut lie = b.clone();
        lie[frag + 4..frag + 8].copy_from_slice(&0x7000_0000u32.to_le_bytes());
        let msg = check(&lie).unwrap_err();
        assert!(msg.contains("a fragment of the encapsulated PixelData says it holds 1879048192 bytes"), "{msg}");
        // The delimiter cut off.
        let msg = check(&b[..b.len() - 8]).unwrap_err();
        assert!(msg.contains("ends inside an element header"), "{msg}");
        // Something else where a fragment should be.
        let mut lie = b.clone();
        let n = lie.len();
        lie[n - 8..n - 4].copy_from_slice(&[0x08, 0x00, 0x10, 0x00]);
        let msg = check(&lie).unwrap_err();
        assert!(msg.contains("(0008,0010) where a fragment of the encapsulated PixelData should be"), "{msg}");
        // An offset table of 6 bytes (a fragment follows right after it in this file).
        let mut lie = b.clone();
        lie[at + 4..at + 8].copy_from_slice(&6u32.to_le_bytes());
        let msg = check(&lie).unwrap_err();
        assert!(msg.contains("not a whole number of 4-byte offsets"), "{msg}");
        // Bytes after the pixel data that are no elements: reported, for the loader to drop.
        let mut more = b.clone();
        more.extend([0xAB; 37]);
        let walked = check(&more).unwrap();
        assert_eq!((walked.pixel_data_end, walked.trailing), (Some(b.len()), 37));
    }

    #[test]
    fn a_length_past_the_end_is_refused_wherever_it_is() {
        let bytes = data("2062");
        // Every 4-byte window set to a huge length: a lie is refused or the
        // walk still fits the file; it never reads or trusts past the end.
        let mut refused = 0;
        for at in (132..bytes.len() - 4).step_by(2) {
            let mut b = bytes.clone();
            b[at..at + 4].copy_from_slice(&0xC000_0000u32.to_le_bytes());
            if check(&b).is_err() {
                refused += 1;
            }
        }
        assert!(refused > 100, "{refused}");
        // An odd length of a 2-byte VR: the parser would read on from the wrong byte.
        let mut odd = bytes.clone();
        let (at, _) = find_short_element(&odd, *b"US").expect("a US element");
        odd[at..at + 2].copy_from_slice(&3u16.to_le_bytes());
        assert!(check(&odd).unwrap_err().contains("not a whole number of 2-byte values"));
        let mut truncated = bytes.clone();
        truncated.truncate(bytes.len() - 1);
        let msg = check(&truncated).unwrap_err();
        assert!(msg.contains("bytes remain"), "{msg}");
        // Without the preamble (the magic code first, as dicom-object also reads files).
        assert!(check(&bytes[128..]).is_ok());
        assert!(check(&truncated[128..]).unwrap_err().contains("bytes remain"));
    }
}
