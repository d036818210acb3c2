//! JPEG-LS (ITU-T T.87) streams: the frame and scan headers, read before CharLS decodes a frame,
//! so a stream whose size disagrees with the DICOM header is refused before anything is
//! allocated for it, and a colour stream's interleave mode is known.

use super::*;

/// What the markers of a JPEG-LS stream say, up to its first scan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct JlsHeader {
    pub(super) width: u32,
    pub(super) height: u32,
    /// Sample precision P, 2 to 16 bits.
    pub(super) precision: u8,
    pub(super) components: u8,
    /// NEAR of the first scan: 0 is lossless, else each sample is within NEAR of the original.
    pub(super) near: u16,
    /// ILV of the first scan: 0 none (one scan per component), 1 line, 2 sample interleaved.
    pub(super) interleave: u8,
}

const SOI: u8 = 0xD8;
const SOF55: u8 = 0xF7;
const SOS: u8 = 0xDA;

/// The header of the JPEG-LS stream `data`: SOI, then marker segments (each with its length) up
/// to the first SOS, with a SOF55 frame header before it.
pub(super) fn jls_header(data: &[u8]) -> Result<JlsHeader, String> {
    if data.get(..2) != Some(&[0xFF, SOI]) {
        return Err("a JPEG-LS frame that does not start with an SOI marker".into());
    }
    let mut frame: Option<(u32, u32, u8, u8)> = None;
    let mut pos = 2;
    loop {
        let marker = match data.get(pos..pos + 2) {
            Some(&[0xFF, m]) if m != 0xFF && m != 0 => m,
            // Fill bytes before a marker (T.81 B.1.1.2).
            Some(&[0xFF, 0xFF]) => {
                pos += 1;
                continue;
            }
            Some(_) => return Err(format!("no JPEG-LS marker at byte {pos} of the frame")),
            None => return Err("the JPEG-LS frame ends before its first scan".into()),
        };
        let len = data.get(pos + 2..pos + 4).map(|b| u16::from_be_bytes([b[0], b[1]]) as usize);
        let seg = len
            .filter(|&l| l >= 2)
            .and_then(|l| data.get(pos + 4..pos + 2 + l))
            .ok_or_else(|| format!("JPEG-LS marker FF{marker:02X} at byte {pos}: its segment runs past the frame"))?;
        match marker {
            SOF55 => {
                let [p, y0, y1, x0, x1, nf, ..] = *seg else {
                    return Err("a JPEG-LS frame header (SOF55) shorter than 6 bytes".into());
                };
                if seg.len() != 6 + 3 * nf as usize {
                    return Err(format!("a JPEG-LS frame header of {} bytes for {nf} components", seg.len() + 2));
                }
                frame = Some((u16::from_be_bytes([x0, x1]) as u32, u16::from_be_bytes([y0, y1]) as u32, p, nf));
            }
            SOS => {
                let (width, height, precision, components) = frame.ok_or("a JPEG-LS scan (SOS) before its frame header (SOF55)")?;
                let ns = *seg.first().ok_or("an empty JPEG-LS scan header")? as usize;
                let rest = seg.get(1 + 2 * ns..).filter(|r| r.len() >= 3).ok_or("a JPEG-LS scan header shorter than its components")?;
                return Ok(JlsHeader { width, height, precision, components, near: rest[0] as u16, interleave: rest[1] });
            }
            // Other frame types in a JPEG-LS transfer syntax: the wrong codec.
            0xC0..=0xCF if ![0xC4, 0xC8, 0xCC].contains(&marker) => {
                return Err(format!("a JPEG frame header (FF{marker:02X}) in a JPEG-LS transfer syntax; expected SOF55 (FFF7)"));
            }
            _ => {}
        }
        pos += 2 + seg.len() + 2;
    }
}

/// Checks the JPEG-LS header `h` against what the DICOM header of `s` says the frame holds.
pub(super) fn check_jls(s: &Slice, h: &JlsHeader) -> Result<(), String> {
    if (h.width, h.height) != (s.columns, s.rows) {
        return Err(format!("the JPEG-LS frame is {} x {} pixels, but Columns/Rows say {} x {}", h.width, h.height, s.columns, s.rows));
    }
    if h.components as u16 != s.samples {
        return Err(format!("the JPEG-LS frame has {} components, but SamplesPerPixel is {}", h.components, s.samples));
    }
    let cell = if h.precision > 8 { 16 } else { 8 };
    if !(2..=16).contains(&h.precision) || cell != s.bits {
        return Err(format!(
            "the JPEG-LS frame has {}-bit samples, which do not fill BitsAllocated {} (expected {})",
            h.precision,
            s.bits,
            if s.bits == 8 { "2 to 8" } else { "9 to 16" }
        ));
    }
    if h.components > 1 && h.interleave > 2 {
        return Err(format!("JPEG-LS interleave mode {}; expected 0, 1 or 2", h.interleave));
    }
    Ok(())
}

/// The JPEG-LS headers of the frames of `s` (each fragment that starts a stream), checked
/// against its DICOM header: the first one's, and its largest NEAR.
pub(super) fn check_jls_frames(s: &Slice, fragments: &[Vec<u8>]) -> Result<JlsHeader, FormatError> {
    let mut first: Option<JlsHeader> = None;
    for (k, f) in fragments.iter().enumerate().filter(|(_, f)| f.starts_with(&[0xFF, SOI])) {
        let h = jls_header(f).and_then(|h| check_jls(s, &h).map(|()| h));
        let h = h.map_err(|e| header_err(&s.path, format!("fragment {}: {e}", k + 1)))?;
        match &mut first {
            Some(f) => f.near = f.near.max(h.near),
            None => first = Some(h),
        }
    }
    first.ok_or_else(|| header_err(&s.path, "no fragment of the JPEG-LS pixel data starts a JPEG-LS stream (SOI)"))
}
