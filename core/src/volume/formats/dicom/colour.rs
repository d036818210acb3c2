//! Colour images (SamplesPerPixel 3): RGB, YBR_FULL and YBR_FULL_422 of 8 bits, and RGB of 16
//! or 32 bits (native or RLE, each sample scaled to 8 bits: [`narrow`]), either planar
//! configuration, as straight RGBA8 voxels whose alpha is their luminance.

use dicom_pixeldata::{PhotometricInterpretation, PlanarConfiguration};

use super::*;
use crate::volume::Voxel;

/// The photometric interpretations read for 3 samples per pixel of `bits` each, by codec: native
/// and RLE data are converted here; the JPEG and JPEG 2000 decoders give RGB. Samples wider than
/// 8 bits are read as RGB, native (little endian) or RLE.
pub(super) fn colour_supported(photometric: &str, codec: Codec, bits: u16, big_endian: bool) -> bool {
    if bits != 8 {
        return matches!(bits, 16 | 32)
            && photometric == "RGB"
            && (codec == Codec::Rle || (!big_endian && matches!(codec, Codec::Native | Codec::Deflate)));
    }
    match codec {
        Codec::Native | Codec::Deflate => ["RGB", "YBR_FULL", "YBR_FULL_422"].contains(&photometric),
        Codec::Rle => ["RGB", "YBR_FULL"].contains(&photometric),
        Codec::Jpeg | Codec::Jpeg2000 => {
            ["RGB", "YBR_FULL", "YBR_FULL_422", "YBR_ICT", "YBR_RCT", "YBR_PARTIAL_420"].contains(&photometric)
        }
        // JPEG-LS has no colour transform: the samples are what PhotometricInterpretation says.
        Codec::JpegLs => ["RGB", "YBR_FULL"].contains(&photometric),
    }
}

/// A voxel from its RGB: alpha is the luminance (Rec. 601 weights), so a black background is
/// transparent and bright colours are opaque.
pub(super) fn rgba(rgb: [u8; 3]) -> Voxel {
    let [r, g, b] = rgb.map(f32::from);
    let luma = (0.299 * r + 0.587 * g + 0.114 * b).round().clamp(0.0, 255.0) as u8;
    [rgb[0], rgb[1], rgb[2], luma]
}

/// RGB from YBR_FULL (PS3.3 C.7.6.3.1.2, full range, the JPEG/JFIF matrix).
pub(super) fn ybr_to_rgb([y, cb, cr]: [u8; 3]) -> [u8; 3] {
    let (y, cb, cr) = (y as f32, cb as f32 - 128.0, cr as f32 - 128.0);
    let c = |v: f32| v.round().clamp(0.0, 255.0) as u8;
    [c(y + 1.402 * cr), c(y - 0.344_136 * cb - 0.714_136 * cr), c(y + 1.772 * cb)]
}

/// A wide sample (`bytes`, little endian) in 8 bits: `round(v 255 / (2^BitsStored - 1))`, `v`
/// the sample's low BitsStored bits. Display takes 8 bits a channel, and RGBA8 volumes hold
/// nothing finer.
fn narrow(bytes: &[u8], bits_stored: u16) -> u8 {
    let raw = bytes.iter().rev().fold(0u64, |v, &b| (v << 8) | b as u64);
    let max = (1u64 << bits_stored.clamp(1, 32)) - 1;
    ((raw & max) as f64 * 255.0 / max as f64).round() as u8
}

/// The pixels of every frame of `s`, 3 bytes each, as RGB.
pub(super) fn decode_rgb(s: &Slice, codec: Codec) -> Result<Vec<u8>, FormatError> {
    let pixels = s.rows as usize * s.columns as usize;
    let frame_pixels = pixels * s.frames as usize;
    let obj: DefaultDicomObject =
        OpenFileOptions::new().from_reader(&s.bytes.0[..]).map_err(|e| header_err(&s.path, format!("cannot read the DICOM file: {e}")))?;
    let size_err = |actual: usize, expected: usize| FormatError::Size {
        path: s.path.clone(),
        actual: actual as u64,
        expected: expected as u64,
        what: format!("PixelData of {} x {} pixels x {} frames of {}-bit {}", s.columns, s.rows, s.frames, s.bits, s.photometric),
    };
    // Bytes a sample: 1, or 2 and 4 for wide RGB (native and RLE only: colour_supported).
    let width = (s.bits / 8).max(1) as usize;
    let ybr = s.photometric == "YBR_FULL";
    let mut rgb = match codec {
        Codec::Native | Codec::Deflate => {
            let e = obj.element(PIXEL_DATA).map_err(|e| header_err(&s.path, format!("no PixelData: {e}")))?;
            let bytes = e.to_bytes().map_err(|e| header_err(&s.path, format!("cannot read the PixelData: {e}")))?;
            if s.photometric == "YBR_FULL_422" {
                // Two pixels of a row share a Cb and a Cr: Y0 Y1 Cb Cr (PS3.3 C.7.6.3.1.2).
                if !s.columns.is_multiple_of(2) || s.planar != 0 {
                    return Err(header_err(
                        &s.path,
                        format!(
                            "YBR_FULL_422 with {} columns and PlanarConfiguration {}; expected an even number of columns and PlanarConfiguration 0",
                            s.columns, s.planar
                        ),
                    ));
                }
                let expected = frame_pixels * 2;
                let data = bytes.get(..expected).filter(|_| bytes.len() <= expected + 1).ok_or_else(|| size_err(bytes.len(), expected))?;
                let mut out = Vec::with_capacity(frame_pixels * 3);
                for q in data.chunks_exact(4) {
                    out.extend(ybr_to_rgb([q[0], q[2], q[3]]));
                    out.extend(ybr_to_rgb([q[1], q[2], q[3]]));
                }
                return Ok(out);
            }
            let expected = frame_pixels * 3 * width;
            let data = bytes.get(..expected).filter(|_| bytes.len() <= expected + 1).ok_or_else(|| size_err(bytes.len(), expected))?;
            if s.planar == 1 {
                // Each frame: its red plane, then green, then blue.
                let plane = pixels * width;
                let mut out = Vec::with_capacity(expected);
                for f in data.chunks_exact(plane * 3) {
                    let (r, gb) = f.split_at(plane);
                    let (g, b) = gb.split_at(plane);
                    for i in (0..plane).step_by(width) {
                        out.extend_from_slice(&r[i..i + width]);
                        out.extend_from_slice(&g[i..i + width]);
                        out.extend_from_slice(&b[i..i + width]);
                    }
                }
                out
            } else {
                data.to_vec()
            }
        }
        Codec::Rle => {
            let e = obj.element(PIXEL_DATA).map_err(|e| header_err(&s.path, format!("no PixelData: {e}")))?;
            let fragments = e.fragments().ok_or_else(|| header_err(&s.path, "RLE Lossless PixelData that is not encapsulated"))?;
            if fragments.len() != s.frames as usize {
                return Err(header_err(
                    &s.path,
                    format!("{} RLE fragments for {} frames (one fragment per frame)", fragments.len(), s.frames),
                ));
            }
            let compressed: u64 = fragments.iter().map(|f| f.len() as u64).sum();
            let cell = 3 * width;
            if (frame_pixels * cell) as u64 > compressed.saturating_mul(RLE_MAX_RATIO) {
                return Err(FormatError::Compressed {
                    path: s.path.clone(),
                    msg: format!(
                        "{compressed} bytes of RLE fragments cannot hold the {} bytes of {frame_pixels} RGB pixels",
                        frame_pixels * cell
                    ),
                });
            }
            let mut out = Vec::with_capacity(frame_pixels * cell);
            for (k, f) in fragments.iter().enumerate() {
                // Segments red (most significant byte first), green, blue; rle_frame puts segment
                // k in byte cell - 1 - k, so a cell holds blue, green, red, each little endian.
                let frame = rle_frame(f, pixels, cell).map_err(|e| header_err(&s.path, format!("frame {}: {e}", k + 1)))?;
                for p in frame.chunks_exact(cell) {
                    for sample in p.chunks_exact(width).rev() {
                        out.extend_from_slice(sample);
                    }
                }
            }
            out
        }
        Codec::Jpeg | Codec::Jpeg2000 | Codec::JpegLs => {
            // CharLS gives the samples in the stream's interleave: one plane per component for
            // ILV 0 (dicom-pixeldata says pixel first whatever it is).
            let jls_planes = match codec {
                Codec::JpegLs => {
                    let e = obj.element(PIXEL_DATA).map_err(|e| header_err(&s.path, format!("no PixelData: {e}")))?;
                    let fragments = e.fragments().ok_or_else(|| header_err(&s.path, "JPEG-LS PixelData that is not encapsulated"))?;
                    Some(check_jls_frames(s, fragments)?.interleave == 0)
                }
                _ => None,
            };
            let px = obj.decode_pixel_data().map_err(|e| {
                header_err(&s.path, format!("cannot decode the pixel data ({}): {}", syntax_name(&s.transfer_syntax), causes(&e)))
            })?;
            if px.rows() != s.rows || px.columns() != s.columns || px.number_of_frames() != s.frames || px.samples_per_pixel() != 3 {
                return Err(header_err(&s.path, "the decoded pixel data does not match Rows/Columns/NumberOfFrames/SamplesPerPixel"));
            }
            let expected = frame_pixels * 3;
            let data = px.data().get(..expected).ok_or_else(|| size_err(px.data().len(), expected))?;
            let planes = jls_planes.unwrap_or(matches!(px.planar_configuration(), PlanarConfiguration::PixelFirst));
            let mut out = data.to_vec();
            if planes {
                out.clear();
                for f in data.chunks_exact(pixels * 3) {
                    for i in 0..pixels {
                        out.extend([f[i], f[pixels + i], f[2 * pixels + i]]);
                    }
                }
            }
            // The JPEG and JPEG 2000 decoders give RGB; convert what one left as YBR_FULL, and
            // JPEG-LS's YBR_FULL samples.
            let left_ybr = match codec {
                Codec::JpegLs => ybr,
                _ => matches!(px.photometric_interpretation(), PhotometricInterpretation::YbrFull | PhotometricInterpretation::YbrFull422),
            };
            return Ok(if left_ybr { out.chunks_exact(3).flat_map(|p| ybr_to_rgb([p[0], p[1], p[2]])).collect() } else { out });
        }
    };
    if width > 1 {
        rgb = rgb.chunks_exact(width).map(|v| narrow(v, s.bits_stored)).collect();
    }
    if ybr {
        rgb.chunks_exact_mut(3).for_each(|p| {
            let c = ybr_to_rgb([p[0], p[1], p[2]]);
            p.copy_from_slice(&c);
        });
    }
    Ok(rgb)
}

/// The RGBA voxels of `planes` (`per_slice` each, in order): each file decoded once (a
/// multi-frame file's frames are its planes), in parallel.
pub(super) fn colour_planes(planes: &[Plane], first: &Slice, per_slice: usize) -> Result<Vec<Voxel>, FormatError> {
    use rayon::prelude::*;
    let codec = |s: &Slice| codec_of(&s.transfer_syntax).map_err(|e| header_err(&s.path, e));
    let whole = if first.frames > 1 { Some(decode_rgb(first, codec(first)?)?) } else { None };
    let mut out = vec![[0u8; 4]; per_slice * planes.len()];
    let progress = crate::volume::progress::current();
    let convert = |out: &mut [Voxel], p: &Plane| -> Result<(), FormatError> {
        let s = p.slice;
        crate::volume::progress::check().map_err(|e| header_err(&s.path, e.to_string()))?;
        let own;
        let rgb = match &whole {
            Some(rgb) => rgb,
            None => {
                own = decode_rgb(s, codec(s)?)?;
                &own
            }
        };
        let start = p.frame as usize * per_slice * 3;
        let frame = rgb.get(start..start + per_slice * 3).ok_or_else(|| header_err(&s.path, format!("no pixel data for {}", p.label())))?;
        for (o, c) in out.iter_mut().zip(frame.chunks_exact(3)) {
            *o = rgba([c[0], c[1], c[2]]);
        }
        crate::volume::progress::advance(1);
        Ok(())
    };
    out.par_chunks_mut(per_slice.max(1)).zip(planes.par_iter()).try_for_each(|(out, p)| match &progress {
        Some(pr) => crate::volume::progress::run_with(pr.clone(), || convert(out, p)),
        None => convert(out, p),
    })?;
    Ok(out)
}

/// PALETTE COLOR: the stored values of `planes` (`per_slice` each, in order) through each file's
/// lookup tables, as RGBA with the luminance as alpha (as RGB is).
pub(super) fn palette_voxels(planes: &[Plane], values: &[f32], per_slice: usize) -> Result<Vec<Voxel>, FormatError> {
    use rayon::prelude::*;
    let mut out = vec![[0u8; 4]; values.len()];
    out.par_chunks_mut(per_slice.max(1)).zip(values.par_chunks(per_slice.max(1))).zip(planes.par_iter()).try_for_each(
        |((out, values), p)| {
            let palette = match &p.slice.palette {
                Some(Ok(palette)) => palette,
                _ => return Err(header_err(&p.slice.path, "PALETTE COLOR without its lookup tables")),
            };
            for (o, &v) in out.iter_mut().zip(values) {
                *o = rgba(palette.colour(v as i64));
            }
            Ok(())
        },
    )?;
    Ok(out)
}
