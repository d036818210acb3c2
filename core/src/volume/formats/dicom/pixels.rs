//! Pixel data: the planes of a file (frames of a multi-frame file placed by their
//! positions or grid offsets), the decoders (RLE here, the rest through
//! dicom-pixeldata), and the values of one plane after its rescale.

use super::*;

/// RLE expands at most 64 times: a replicate run is 2 bytes for up to 128 (PS3.5 §G.3.1).
pub(super) const RLE_MAX_RATIO: u64 = 64;

/// One slice of the volume: a single-frame file, or a frame of a multi-frame file.
#[derive(Clone, Copy, Debug)]
pub(super) struct Plane<'a> {
    pub(super) slice: &'a Slice,
    pub(super) frame: u32,
    pub(super) position: Option<[f64; 3]>,
    pub(super) slope: f64,
    pub(super) intercept: f64,
}

impl Plane<'_> {
    /// How messages name it: the file, and the frame (from 1) of a multi-frame file.
    pub(super) fn label(&self) -> String {
        if self.slice.frames > 1 { format!("{} frame {}", name(&self.slice.path), self.frame + 1) } else { name(&self.slice.path) }
    }
}

/// The planes of the multi-frame file `s`, placed by its per-frame positions or grid frame
/// offsets (`None` positions: neither), with their rescale; notes say how.
pub(super) fn frames_of<'a>(s: &'a Slice, notes: &mut Vec<String>) -> Result<Vec<Plane<'a>>, FormatError> {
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
pub(super) fn rle_frame(fragment: &[u8], pixels: usize, cell: usize) -> Result<Vec<u8>, String> {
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
pub(super) enum Decoded {
    Pixels(DecodedPixelData<'static>),
    /// RLE decoded here: little-endian cells of all frames.
    Cells(Vec<u8>),
    /// BitsAllocated 1: the packed bits of all frames, one after another.
    Bits(Vec<u8>),
    /// JPEG, JPEG-LS or JPEG 2000 multi-frame: each frame decoded on its own (in parallel).
    Frames(Vec<DecodedPixelData<'static>>),
}

/// Bytes the pixels of every frame of `s` take natively, one sample a pixel
/// (BitsAllocated 1: packed bits).
fn native_bytes(s: &Slice) -> u64 {
    let cells = s.rows as u64 * s.columns as u64 * s.frames as u64;
    if s.bits == 1 { cells.div_ceil(8) } else { cells * (s.bits as u64 / 8) }
}

/// Bytes of a single-sample native PixelData past its pixels (and the byte
/// that pads them to an even length): the padding [`decode`] ignores.
pub(super) fn excess_bytes(s: &Slice) -> u64 {
    if s.samples != 1 || s.bits == 1 {
        return 0;
    }
    s.pixel_data_len.unwrap_or(0).saturating_sub(native_bytes(s).next_multiple_of(2))
}

/// An error and its sources, one after another ("Could not decode pixel data: ...: why").
pub(super) fn causes(e: &dyn std::error::Error) -> String {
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
pub(super) fn decode(s: &Slice, codec: Codec) -> Result<Decoded, FormatError> {
    let cells = s.rows as u64 * s.columns as u64 * s.frames as u64;
    let expected = native_bytes(s);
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
    if codec == Codec::Jpeg && is_dct(s) && s.bits_stored > 8 {
        // 12-bit DCT: libjpeg-turbo, one frame per fragment (or a single frame in its fragments).
        let e = obj.element(PIXEL_DATA).map_err(|e| header_err(&s.path, format!("no PixelData: {e}")))?;
        let fragments = e.fragments().ok_or_else(|| header_err(&s.path, "JPEG PixelData that is not encapsulated"))?;
        let frames: Vec<std::borrow::Cow<[u8]>> = if fragments.len() == s.frames as usize {
            fragments.iter().map(|f| std::borrow::Cow::Borrowed(&f[..])).collect()
        } else if s.frames == 1 {
            vec![std::borrow::Cow::Owned(fragments.concat())]
        } else {
            return Err(header_err(&s.path, format!("{} JPEG fragments for {} frames", fragments.len(), s.frames)));
        };
        use rayon::prelude::*;
        let decoded: Vec<Vec<u16>> = frames
            .par_iter()
            .enumerate()
            .map(|(k, f)| decode_jpeg12(f, s.columns, s.rows).map_err(|e| header_err(&s.path, format!("frame {}: {e}", k + 1))))
            .collect::<Result<_, _>>()?;
        return Ok(Decoded::Cells(decoded.iter().flatten().flat_map(|v| v.to_le_bytes()).collect()));
    }
    if codec == Codec::JpegLs {
        // CharLS allocates what the stream's own header says: check it against Rows/Columns first.
        let e = obj.element(PIXEL_DATA).map_err(|e| header_err(&s.path, format!("no PixelData: {e}")))?;
        let fragments = e.fragments().ok_or_else(|| header_err(&s.path, "JPEG-LS PixelData that is not encapsulated"))?;
        check_jls_frames(s, fragments)?;
    }
    let decode_err = |e: dicom_pixeldata::Error| {
        header_err(&s.path, format!("cannot decode the pixel data ({}): {}", syntax_name(&s.transfer_syntax), causes(&e)))
    };
    if s.frames > 1 && matches!(codec, Codec::Jpeg | Codec::Jpeg2000 | Codec::JpegLs) {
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
    // Native pixel data longer than its pixels (padding after them, as pydicom and GDCM read
    // it: the first bytes are the pixels; a note says how many were ignored).
    let padded = s.samples == 1 && matches!(codec, Codec::Native | Codec::Deflate) && px.data().len() as u64 > expected;
    if !fits(px.data().len() as u64) && !padded {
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
pub(super) fn plane_values(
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

/// The padding voxels of `values` (the planes' values, `per_slice` each, in order): those equal
/// to their file's PixelPaddingValue, or between it and PixelPaddingRangeLimit, both rescaled
/// as the pixels are. Their count and the range of the other values (`None`: every voxel is
/// padding); `None` when no file has a PixelPaddingValue.
pub(super) fn padding_of(planes: &[Plane], values: &[f32], per_slice: usize) -> Option<(u64, Option<[f32; 2]>)> {
    use rayon::prelude::*;
    if planes.iter().all(|p| p.slice.padding.is_none()) {
        return None;
    }
    let empty = (0u64, f32::INFINITY, f32::NEG_INFINITY);
    let (count, lo, hi) = values
        .par_chunks(per_slice.max(1))
        .zip(planes.par_iter())
        .map(|(plane, p)| {
            // The same f64 arithmetic as plane_values, so a padding cell's value equals these.
            let value = |v: i64| (v as f64 * p.slope + p.intercept) as f32;
            let range = p.slice.padding.map(|(v, limit)| {
                let (a, b) = (value(v), value(limit.unwrap_or(v)));
                [a.min(b), a.max(b)]
            });
            plane.iter().fold(empty, |(n, lo, hi), &v| match range {
                Some([a, b]) if a <= v && v <= b => (n + 1, lo, hi),
                _ => (n, lo.min(v), hi.max(v)),
            })
        })
        .reduce(|| empty, |a, b| (a.0 + b.0, a.1.min(b.1), a.2.max(b.2)));
    Some((count, (lo <= hi).then_some([lo, hi])))
}
