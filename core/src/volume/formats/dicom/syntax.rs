//! The transfer syntaxes volwb reads, by UID and PS3.6 name, and the codec of each.

/// How the pixel data of a transfer syntax is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Codec {
    /// Uncompressed: read by `dicom-object`.
    Native,
    /// Deflated data set (`flate2`, through `dicom-object`'s `deflate` feature); the pixels are native.
    Deflate,
    /// RLE, decoded here ([`rle_frame`]: 8, 16 and 32 bits; the registry's decoder has no 32).
    Rle,
    /// `jpeg-decoder` (pure Rust); 12-bit DCT frames by libjpeg-turbo ([`super::jpeg12`]).
    Jpeg,
    /// OpenJPEG (C, compiled by `openjpeg-sys` with the `cc` crate).
    Jpeg2000,
    /// CharLS (C++, compiled by `charls-sys` with cmake), lossless and near-lossless.
    JpegLs,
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
    ("1.2.840.10008.1.2.4.80", "JPEG-LS Lossless Image Compression", Some(Codec::JpegLs)),
    ("1.2.840.10008.1.2.4.81", "JPEG-LS Lossy (Near-Lossless) Image Compression", Some(Codec::JpegLs)),
    ("1.2.840.10008.1.2.1.98", "Encapsulated Uncompressed Explicit VR Little Endian", None),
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

/// What the refusals say is read.
const EXPECTED: &str = "uncompressed, deflated, RLE, JPEG baseline/extended/lossless, JPEG-LS or JPEG 2000";

/// How the transfer syntax `uid` is read, or why it is refused (one line naming it and its UID).
pub fn codec_of(uid: &str) -> Result<Codec, String> {
    // A file without one in its meta group is read as explicit VR little endian, as the parser does.
    let uid = if uid.is_empty() { "1.2.840.10008.1.2.1" } else { uid };
    match TRANSFER_SYNTAXES.iter().find(|t| t.0 == uid) {
        Some((_, _, Some(codec))) => Ok(*codec),
        Some((_, name, None)) => Err(format!("transfer syntax {name} ({uid}) is not supported; expected {EXPECTED}")),
        None => Err(format!("transfer syntax {uid} is not one this loader knows; expected {EXPECTED}")),
    }
}

/// Whether `s` is in a DCT JPEG syntax (baseline or extended), whose 12-bit samples
/// jpeg-decoder does not read.
pub(super) fn is_dct(s: &super::Slice) -> bool {
    ["1.2.840.10008.1.2.4.50", "1.2.840.10008.1.2.4.51"].contains(&s.transfer_syntax.as_str())
}

/// The PS3.6 name of a transfer syntax (its UID when unknown).
pub(super) fn syntax_name(uid: &str) -> &str {
    TRANSFER_SYNTAXES.iter().find(|t| t.0 == uid).map_or(uid, |t| t.1)
}
