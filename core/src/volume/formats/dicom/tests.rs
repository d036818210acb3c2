//! The DICOM reader against the shipped series and the pydicom test files, and
//! against files made here with one thing wrong.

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
    assert_eq!(f.values.get(0), 991.0 - 1024.0);
    assert_eq!(f.values.get(16 * 16 * 4), 974.0 - 1024.0);
    assert_eq!(f.values.get(16 * 16 * 4 + 16), 992.0 - 1024.0);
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
    assert_eq!(f.values.get(16 * 16 * 2), 974.0 - 1024.0);
    // One file opens its own series from its folder: the one-slice series, or the three.
    let lone = load_scalar(&dir.path().join("z"), &l).unwrap().unwrap();
    assert_eq!(lone.dims, [16, 16, 1]);
    assert_eq!(load_scalar(&dir.path().join("b"), &l).unwrap().unwrap().values, f.values);
    assert!(load_scalar(&dir.path().join("README.txt"), &l).is_none(), "not DICOM: not a scalar format");
    assert!(
        f.notes.iter().any(|n| n.starts_with("1 other series in the folder (--series N or UID opens one): ")
            && n.contains("16 x 16 x 1 (1 file), UID 1.3.6.1.4.1.5962.1.1.0.0.0.1194734704.16302.0.9")),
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
    let of_2392 = &plain.values.to_vec()[3 * 16 * 16..4 * 16 * 16];
    assert_eq!(f.values.get(0), of_2392[0]);
    assert_eq!(f.values.get(1), -1.0 - 1024.0);
    assert_eq!(f.values.to_vec()[2..16 * 16], of_2392[2..], "the other pixels as stored");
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
    f.values.to_vec().iter().map(|&v| v as f64).sum()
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
        assert_eq!([f.values.get(0), f.values.get(1), f.values.get(4095)], [905.0, 1019.0, 862.0], "{name}");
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
        let got: f64 = f.values.to_vec()[k * plane..(k + 1) * plane].iter().map(|&v| v as f64).sum();
        assert_eq!(got, want, "frame {k}");
    }
    assert_eq!([f.values.get(0), f.values.get(plane), f.values.get(2 * plane)], [905.0, 1005.0, 1105.0]);
}

#[test]
fn deflated_jpeg_extended_and_jpeg2000_agree_with_pydicom() {
    let f = open("image_dfl.dcm");
    assert_eq!((f.dims, f.stored_type, f.spacing), ([512, 512, 1], ScalarType::U8, [1.0; 3]));
    assert_eq!((f.min_max(), sum(&f)), ((0.0, 255.0), 33322688.0));
    assert_eq!([f.values.get(0), f.values.get(1), f.values.get(512 * 512 - 1)], [213.0, 213.0, 188.0]);
    assert!(f.notes.iter().any(|n| n == "DICOM Deflated Explicit VR Little Endian: decoded"), "{:?}", f.notes);
    // JPEG baseline, made by data/dicom-tests/make_jpeg_baseline.py (lossy: pydicom's two
    // decoders differ too, the sum 200889 with pylibjpeg, 200740 with Pillow).
    let f = open("mr_small_jpeg_baseline.dcm");
    assert_eq!((f.dims, f.stored_type, f.spacing), ([64, 64, 1], ScalarType::U8, [0.3125, 0.3125, 0.8]));
    assert_eq!(f.min_max(), (0.0, 255.0));
    assert!((sum(&f) - 200889.0).abs() < 400.0, "{}", sum(&f));
    for (i, want) in [(0, 94.0), (1, 114.0), (4095, 93.0), (10 * 64 + 20, 21.0)] {
        assert!((f.values.get(i) - want).abs() <= 2.0, "voxel {i}: {} against {want}", f.values.get(i));
    }
    assert!(f.notes.iter().any(|n| n == "DICOM JPEG Baseline (Process 1): decoded"), "{:?}", f.notes);
    // JPEG extended with 12-bit samples, through libjpeg-turbo. pydicom (with pylibjpeg-libjpeg,
    // another IDCT) gives the same range and samples, the sum 3770427: the two differ by 1 in 3612
    // of the 262144 pixels (67 dB), none by more.
    let f = open("JPGExtended.dcm");
    assert_eq!((f.dims, f.stored_type, f.spacing), ([256, 1024, 1], ScalarType::U16, [2.26, 2.26, 1.0]));
    assert_eq!(f.min_max(), (0.0, 264.0));
    assert!((sum(&f) - 3770427.0).abs() <= 3612.0, "{}", sum(&f));
    let at = |i: usize| f.values.get(i);
    assert_eq!([at(0), at(1), at(1000), at(128 * 256 + 128), at(512 * 256 + 100), at(262143)], [1.0, 1.0, 1.0, 20.0, 25.0, 1.0]);
    // libjpeg-turbo 3.1's own output, so a change of decoder shows.
    assert_eq!(sum(&f), 3767007.0);
    assert!(f.notes.iter().any(|n| n == "DICOM JPEG Extended (Process 2 & 4): decoded"), "{:?}", f.notes);
    // A 12-bit frame header that disagrees with Rows: refused before libjpeg-turbo allocates.
    let (_dir, p) = alone("JPGExtended.dcm");
    let mut b = std::fs::read(&p).unwrap();
    let sof = b.windows(2).position(|w| w == [0xFF, 0xC1]).unwrap();
    assert_eq!(b[sof + 4], 12, "precision");
    b[sof + 5..sof + 7].copy_from_slice(&[0xFF, 0xFF]);
    std::fs::write(&p, b).unwrap();
    let msg = err_names(load_scalar(&p, &LoadLimits::default()).unwrap(), "JPGExtended.dcm");
    assert!(msg.contains("frame 1: "), "{msg}");
    // JPEG 2000 (lossy syntax), 14 bits stored, signed, RescaleIntercept -1024.
    let f = open("693_J2KI.dcm");
    assert_eq!((f.dims, f.stored_type), ([512, 512, 1], ScalarType::I16));
    assert_eq!((f.min_max(), sum(&f)), ((-2971.0 - 1024.0, 2836.0 - 1024.0), -2181784.0 - 1024.0 * 512.0 * 512.0));
    assert_eq!(f.values.get(0), -2016.0 - 1024.0);
}

/// JPEG-LS through CharLS: pydicom's lossless MR_small is MR_small's voxels exactly; the
/// near-lossless files made by data/dicom-tests/make_jpeg_ls.py (NEAR 3) are within 3 of them,
/// and pydicom's own near-lossless files (NEAR 2) give what pydicom (pyjpegls) decodes.
#[test]
fn jpeg_ls_lossless_is_exact_and_near_lossless_within_near() {
    let plain = open("MR_small.dcm");
    let f = open("MR_small_jpeg_ls_lossless.dcm");
    assert_eq!((f.dims, f.stored_type, f.spacing), (plain.dims, ScalarType::I16, plain.spacing));
    assert!(f.values == plain.values, "lossless: every voxel as MR_small's");
    assert!(f.notes.iter().any(|n| n == "DICOM JPEG-LS Lossless Image Compression: decoded"), "{:?}", f.notes);
    let near = open("mr_small_jpeg_ls_near3.dcm");
    assert_eq!((near.dims, near.stored_type), (plain.dims, ScalarType::I16));
    let worst = near.values.to_vec().iter().zip(&plain.values.to_vec()).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
    assert_eq!(worst, 3.0, "within NEAR 3, and lossy");
    // pydicom decodes the same file to these.
    assert_eq!(sum(&near), 2125343.0);
    assert_eq!([near.values.get(0), near.values.get(1), near.values.get(4095)], [903.0, 1022.0, 863.0]);
    assert!(near.notes.iter().any(|n| n == "DICOM JPEG-LS Lossy (Near-Lossless) Image Compression: decoded"), "{:?}", near.notes);
    for (name, dims, stored, max, total) in [
        ("JPEGLSNearLossless_08.dcm", [10, 45, 1], ScalarType::U8, 255.0, 25000.0),
        ("JPEGLSNearLossless_16.dcm", [10, 50, 1], ScalarType::U16, 65535.0, 6007250.0),
    ] {
        let f = open(name);
        assert_eq!((f.dims, f.stored_type, f.min_max(), sum(&f)), (dims, stored, (0.0, max), total), "{name}");
        assert_eq!((f.values.get(0), f.values.get(f.values.len() - 1)), (max, 0.0), "{name}");
    }
    // Colour: the bars as three scans, one per component (interleave mode 0), lossless.
    let (_d, p) = alone("sc_rgb_jls_planar.dcm");
    assert_bars(&load_scalar(&p, &LoadLimits::default()).unwrap().unwrap(), 0);
}

/// The JPEG-LS frame header is read before CharLS allocates what it says.
#[test]
fn jpeg_ls_frame_headers_that_disagree_with_the_dicom_header_are_refused() {
    let (_dir, p) = alone("MR_small_jpeg_ls_lossless.dcm");
    let good = std::fs::read(&p).unwrap();
    // SOF55: FF F7, length, P, Y (2 bytes), X (2 bytes), Nf.
    let sof = good.windows(2).position(|w| w == [0xFF, 0xF7]).unwrap();
    assert_eq!(good[sof + 4..sof + 10], [16, 0, 64, 0, 64, 1]);
    let cases: [(usize, &[u8], &str); 4] = [
        (5, &[0xFF, 0xFF], "the JPEG-LS frame is 64 x 65535 pixels, but Columns/Rows say 64 x 64"),
        (7, &[0x40, 0x00], "the JPEG-LS frame is 16384 x 64 pixels"),
        (4, &[8], "the JPEG-LS frame has 8-bit samples, which do not fill BitsAllocated 16 (expected 9 to 16)"),
        (2, &[0xFF, 0xF0], "its segment runs past the frame"),
    ];
    for (at, bytes, want) in cases {
        let mut b = good.clone();
        b[sof + at..sof + at + bytes.len()].copy_from_slice(bytes);
        std::fs::write(&p, b).unwrap();
        let msg = err_names(load_scalar(&p, &LoadLimits::default()).unwrap(), "MR_small_jpeg_ls_lossless.dcm");
        assert!(msg.contains(want) && msg.contains("fragment 1: "), "{msg}");
    }
    // Corrupt scan data: CharLS's error, in one line.
    let mut b = good.clone();
    let n = b.len();
    for x in &mut b[n - 3000..n - 2000] {
        *x ^= 0x5A;
    }
    std::fs::write(&p, b).unwrap();
    if let Err(e) = load_scalar(&p, &LoadLimits::default()).unwrap() {
        let msg = e.to_string();
        assert!(msg.contains("MR_small_jpeg_ls_lossless.dcm") && !msg.contains('\n'), "{msg}");
    }
    let stream = [0xFF, 0xD8, 0xFF, 0xDA, 0, 8, 1, 1, 0, 0, 0, 0];
    assert_eq!(jls_header(&stream).unwrap_err(), "a JPEG-LS scan (SOS) before its frame header (SOF55)");
    assert!(jls_header(&[0xFF, 0xD8, 0xFF, 0xC3, 0, 2]).unwrap_err().contains("a JPEG frame header (FFC3)"));
}

#[test]
fn unknown_and_unsupported_syntaxes_are_refused_by_name() {
    let (_dir, p) = alone("MR_small_jpeg_ls_lossless.dcm");
    // The file naming a syntax nobody knows (same length UID).
    let mut b = std::fs::read(&p).unwrap();
    let uid = b"1.2.840.10008.1.2.4.80";
    let at = b.windows(uid.len()).position(|w| w == uid).unwrap();
    b[at..at + uid.len()].copy_from_slice(b"1.2.840.10008.1.2.4.99");
    std::fs::write(&p, b).unwrap();
    let msg = err_names(load_scalar(&p, &LoadLimits::default()).unwrap(), "MR_small_jpeg_ls_lossless.dcm");
    assert!(msg.contains("transfer syntax 1.2.840.10008.1.2.4.99 is not one this loader knows"), "{msg}");
    assert_eq!(codec_of("1.2.840.10008.1.2.4.70"), Ok(Codec::Jpeg));
    assert_eq!(codec_of("1.2.840.10008.1.2.4.81"), Ok(Codec::JpegLs));
    assert!(
        codec_of("1.2.840.10008.1.2.4.110")
            .unwrap_err()
            .contains("transfer syntax JPEG XL Lossless (1.2.840.10008.1.2.4.110) is not supported")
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
            assert!((f.values.get(i) as f64 - raw * 1e-6).abs() < 1e-7, "{name} voxel {i}: {}", f.values.get(i));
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
        [f.values.get(0), f.values.get(n), f.values.get(2 * n)],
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
    assert_eq!(f.values.to_vec().iter().position(|&v| v == 1.0), Some(145 * 512 + 254));
    assert_eq!(f.values.to_vec().iter().rposition(|&v| v == 1.0), Some(366 * 512 + 155));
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
    assert!(f.extras.display.inverted && !plain.extras.display.inverted, "the volume says it is MONOCHROME1");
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
    // Irregular gaps (-1.24, 6.26, 8.76): opened 5 mm apart, with a warning.
    let dir = tempfile::tempdir().unwrap();
    copy(dir.path(), &[("2062", "a"), ("2392", "b"), ("3353", "c")]);
    let f = load_scalar(dir.path(), &l).unwrap().unwrap();
    assert!((f.spacing[2] - 5.0).abs() < 1e-4, "{:?}", f.spacing);
    let w = f.notes.iter().find(|n| n.starts_with("warning: ")).unwrap();
    assert!(w.contains(&dir.path().display().to_string()) && w.contains("slice(s) missing") && w.contains("7.5000 mm from c to b"), "{w}");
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
    let slices = [("c.dcm", 0.0, Some("2.5"), Some("-1024")), ("a.dcm", 2.5, Some("0.5"), Some("10")), ("b.dcm", 5.0, Some("1.25"), None)];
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
    assert_eq!(f.values.to_vec()[..6], [-199.7, 0.2, 0.3, 0.4, 40.3, 3277.0]);
    assert_eq!(f.values.to_vec()[6..], [0.0, -32775.0, 993.0, -4.0, -12.0, 5.0], "slope absent: 1");
    assert_eq!(f.spacing, [0.4, 0.7, 1.0]);
    // The same folder opened from one of its files: the same values.
    assert_eq!(load_scalar(&dir.path().join("s1"), &LoadLimits::default()).unwrap().unwrap().values, f.values);
}

#[test]
fn pixel_padding_is_kept_out_of_the_default_range_not_out_of_the_values() {
    // make_dicom_forms.py: MR_small with rows 0..8 set to -2000 (PixelPaddingValue, SS), slope 2,
    // intercept -10; MR_small's rows 8.. span 127..=2098.
    let f = open("mr_small_padding.dcm");
    assert_eq!(f.values.get(0), -2000.0 * 2.0 - 10.0, "the padding's value is kept");
    assert_eq!(f.values.to_vec().iter().filter(|&&v| v == -4010.0).count(), 512);
    assert_eq!(f.min_max(), (-4010.0, 2098.0 * 2.0 - 10.0));
    assert_eq!(f.extras.display.default_range, Some([127.0 * 2.0 - 10.0, 2098.0 * 2.0 - 10.0]));
    assert!(
        f.notes.iter().any(|n| n == "PixelPaddingValue -2000: 512 voxels kept out of the default range (values kept)"),
        "{:?}",
        f.notes
    );
    // A range to PixelPaddingRangeLimit, both stored as US for signed pixels (63536 is -2000):
    // rows 0..8 at -2000 and rows 8..16 at -1500 + column are padding.
    let r = open("mr_small_padding_range.dcm");
    assert_eq!(r.values.get(8 * 64 + 5), -1495.0);
    assert_eq!(r.extras.display.default_range, Some([127.0, 2098.0]));
    assert!(
        r.notes.iter().any(
            |n| n == "PixelPaddingValue -2000 to PixelPaddingRangeLimit -1000: 1024 voxels kept out of the default range (values kept)"
        ),
        "{:?}",
        r.notes
    );
    // Without padding: no hint.
    assert_eq!(open("MR_small.dcm").extras.display.default_range, None);
}

/// pydicom's colour bars (SC_rgb*.dcm, 100 x 100): ten bands of ten rows.
const BARS: [[u8; 3]; 10] = [
    [255, 0, 0],
    [255, 128, 128],
    [0, 255, 0],
    [128, 255, 128],
    [0, 0, 255],
    [128, 128, 255],
    [0, 0, 0],
    [64, 64, 64],
    [192, 192, 192],
    [255, 255, 255],
];

/// The bands of a colour bars volume, at column 50 of rows 5, 15, ..., 95, within `tol`.
fn assert_bars(f: &ScalarField, tol: u8) {
    let rgba = f.extras.rgba.as_ref().expect("an RGBA volume");
    assert_eq!((f.dims, rgba.len(), f.values.len()), ([100, 100, 1], 100 * 100, 0));
    for (k, want) in BARS.iter().enumerate() {
        let got = rgba[(10 * k + 5) * 100 + 50];
        assert!((0..3).all(|c| got[c].abs_diff(want[c]) <= tol), "band {k}: {got:?}, expected {want:?}");
        let luma = (0.299 * got[0] as f32 + 0.587 * got[1] as f32 + 0.114 * got[2] as f32).round() as u8;
        assert_eq!(got[3], luma, "alpha is the luminance");
    }
}

#[test]
fn rgb_and_ybr_open_as_rgba() {
    // RLE (one segment per sample), native planar 1, and YBR_FULL made from the same bars.
    for name in ["SC_rgb_rle.dcm", "sc_rgb_planar1.dcm"] {
        let f = open(name);
        assert_bars(&f, 0);
        assert!(f.notes.iter().any(|n| n == "DICOM RGB: RGBA8 volume, alpha = luminance (0.299 R + 0.587 G + 0.114 B)"), "{:?}", f.notes);
    }
    assert_eq!(open("SC_rgb_rle.dcm").extras.rgba.unwrap()[5 * 100][..], [255, 0, 0, 76]);
    assert_eq!(open("SC_rgb_rle.dcm").extras.rgba.unwrap()[65 * 100][..], [0, 0, 0, 0], "black is transparent");
    // YBR to RGB rounds: within 2 of the bars.
    assert_bars(&open("sc_ybr_full.dcm"), 2);
    // pydicom's own YBR_FULL_422 file stores the green band's blue a little off: pydicom reads
    // [0, 255, 5] there too.
    let ybr422 = open("SC_ybr_full_422_uncompressed.dcm");
    assert_bars(&ybr422, 5);
    assert_eq!(ybr422.extras.rgba.unwrap()[25 * 100 + 50][..3], [0, 255, 5]);
    // JPEG baseline of the bars in YBR_FULL (lossy): within 8 of them.
    assert_bars(&open("SC_rgb_jpeg_dcmtk.dcm"), 8);
    // 3 x 3 native RGB planar 0 (pydicom's pixel_array).
    let odd = open("SC_rgb_small_odd.dcm");
    assert_eq!(odd.dims, [3, 3, 1]);
    let rgba = odd.extras.rgba.unwrap();
    assert_eq!((&rgba[0][..3], &rgba[4][..3], &rgba[8][..3]), (&[166, 141, 52][..], &[63, 87, 176][..], &[158, 158, 158][..]));
    // Two RLE frames in one file: the second is the bars inverted (pydicom's pixel_array).
    let two = open("SC_rgb_rle_2frame.dcm");
    assert_eq!(two.dims, [100, 100, 2]);
    let px = two.extras.rgba.unwrap();
    let at = |z: usize, y: usize| px[z * 100 * 100 + y * 100 + 50];
    assert_eq!((at(0, 5), at(1, 5), at(1, 25), at(1, 95)), ([255, 0, 0, 76], [0, 255, 255, 179], [255, 0, 255, 105], [0, 0, 0, 0]));
    // The same in explicit VR big endian, PixelData as OW.
    assert_eq!(open("SC_rgb_small_odd_big_endian.dcm").extras.rgba.unwrap(), rgba);
}

#[test]
fn colour_forms_not_read_are_refused_in_one_line() {
    // (Wide YBR colour: tests/dicom_forms.rs, beside the wide RGB that opens.)
    let l = LoadLimits::default();
    // 4 samples per pixel (ARGB, retired), and YBR_PARTIAL_420 in native data.
    let (_d, p) = alone("SC_rgb_small_odd.dcm");
    let mut b = std::fs::read(&p).unwrap();
    let (at, _) = element(&b, 0x0028, 0x0002);
    b[at..at + 2].copy_from_slice(&4u16.to_le_bytes());
    std::fs::write(&p, &b).unwrap();
    let msg = err_names(load_scalar(&p, &l).unwrap(), "SC_rgb_small_odd.dcm");
    assert!(msg.contains("4 samples per pixel; expected 1 (greyscale) or 3"), "{msg}");
    let (_d, p) = alone("sc_ybr_full.dcm");
    let mut b = std::fs::read(&p).unwrap();
    let (at, len) = element(&b, 0x0028, 0x0004);
    assert_eq!(&b[at..at + len], b"YBR_FULL");
    b[at..at + len].copy_from_slice(b"YBR_ICT ");
    std::fs::write(&p, &b).unwrap();
    let msg = err_names(load_scalar(&p, &l).unwrap(), "sc_ybr_full.dcm");
    assert!(
        msg.contains("PhotometricInterpretation YBR_ICT with 3 samples per pixel in Explicit VR Little Endian is not supported"),
        "{msg}"
    );
}

fn series_dir(name: &str) -> PathBuf {
    data("dicom-tests/series").join(name)
}

#[test]
fn even_slices_give_no_warning_and_their_spacing() {
    let z = [0.0, 2.5, 5.0, 7.5];
    let at: Vec<[f64; 3]> = z.iter().map(|&z| [1.0, 2.0, z]).collect();
    let (mean, w) = geometry::spacing_and_warnings("d", &z, &at, [0.0, 0.0, 1.0], |k| k.to_string());
    assert_eq!((mean, w.len()), (2.5, 0), "{w:?}");
    // Rounding of the decimal strings (0.004 mm) is within the tolerance.
    let z = [0.0, 2.504, 5.0, 7.5];
    assert!(geometry::spacing_and_warnings("d", &z, &at, [0.0, 0.0, 1.0], |k| k.to_string()).1.is_empty());
    assert_eq!(geometry::tolerance(0.5), 0.01);
    assert_eq!(geometry::tolerance(5.0), 0.05);
}

#[test]
fn uneven_missing_and_tilted_series_open_with_warnings() {
    let l = LoadLimits::default();
    let warnings = |f: &ScalarField| f.notes.iter().filter(|n| n.starts_with("warning: ")).cloned().collect::<Vec<_>>();
    // z = 0, 1, 2.2, 3, 4: mean 1 mm, s3 0.2 mm off.
    let dir = series_dir("uneven");
    let f = load_scalar(&dir, &l).unwrap().unwrap();
    assert_eq!((f.dims, f.spacing), ([8, 8, 5], [0.75, 0.5, 1.0]));
    let w = warnings(&f);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains(&dir.display().to_string()), "{}", w[0]);
    assert!(w[0].contains("uneven slice spacing: gaps from 0.8000 mm (s3.dcm to s4.dcm) to 1.2000 mm (s2.dcm to s3.dcm)"), "{}", w[0]);
    assert!(
        w[0].contains("stacked 1.0000 mm apart (the mean spacing), s3.dcm is 0.2000 mm from its place (tolerance 0.0100 mm)"),
        "{}",
        w[0]
    );
    // The voxels keep their order: slice k holds 100 k + index.
    assert_eq!((f.values.get(0), f.values.get(64 * 2 + 9), f.values.get(64 * 4 + 63)), (0.0, 209.0, 463.0));
    // z = 0, 1, 2, 4, 5: one missing; 1.25 mm apart.
    let f = load_scalar(&series_dir("missing"), &l).unwrap().unwrap();
    assert_eq!(f.spacing[2], 1.25);
    let w = warnings(&f);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains(
            "about 1 slice(s) missing: 1 gap(s) wider than 1.5 times the usual 1.0000 mm, the widest 2.0000 mm from s3.dcm to s4.dcm"
        ),
        "{}",
        w[0]
    );
    // 2 mm along z, 2 tan(10 deg) along y each step.
    let f = load_scalar(&series_dir("tilted"), &l).unwrap().unwrap();
    assert_eq!((f.dims, f.spacing[2]), ([8, 8, 4], 2.0));
    let w = warnings(&f);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains(
            "tilted slices (gantry tilt?): the positions step 10.00 degrees off the slice normal, s4.dcm is 1.058 mm sideways of s1.dcm"
        ),
        "{}",
        w[0]
    );
    // An even series has none.
    let f = load_scalar(&data("scalar/dicom-ct5n"), &l).unwrap().unwrap();
    assert!(warnings(&f).is_empty(), "{:?}", f.notes);
}

#[test]
fn a_folder_of_several_series_lists_them_and_opens_the_largest() {
    let l = LoadLimits::default();
    let dir = series_dir("two");
    let listed = list_series(&dir).unwrap();
    let labels: Vec<String> = listed.iter().map(SeriesInfo::label).collect();
    let root = "1.2.826.0.1.3680043.8.498.7726.1";
    assert_eq!(
        labels,
        [
            format!("1: CT \"scout\" 8 x 8 x 2 (2 files), UID {root}.2"),
            format!("2: CT \"axial\" 8 x 8 x 4 (4 files), UID {root}.1"),
            format!("3: CT \"axial\" 4 x 4 x 1 (1 file), UID {root}.1"),
        ]
    );
    assert_eq!((&listed[0].first_file, listed[0].files.len()), (&dir.join("b1.dcm"), 2));
    assert_eq!(shown(&listed, &dir).unwrap().number, 2);
    assert_eq!(shown(&listed, &dir.join("c1.dcm")).unwrap().number, 3);
    // The largest opens, and the note names the others.
    let f = load_scalar(&dir, &l).unwrap().unwrap();
    assert_eq!(f.dims, [8, 8, 4]);
    let note = f.notes.iter().find(|n| n.contains("other series")).unwrap();
    assert!(note.starts_with("2 other series in the folder (--series N or UID opens one): 1: CT \"scout\""), "{note}");
    // By number, by UID, and a file opens its own series (the 4 x 4 one shares a UID).
    assert_eq!(pick(&listed, "1").unwrap().dims, [8, 8, 2]);
    assert_eq!(pick(&listed, &format!("{root}.2")).unwrap().number, 1);
    assert_eq!(load_scalar(&dir.join("c1.dcm"), &l).unwrap().unwrap().dims, [4, 4, 1]);
    assert_eq!(load_scalar(&dir.join("b2.dcm"), &l).unwrap().unwrap().dims, [8, 8, 2]);
    // A bad choice: one line listing what is there.
    for bad in ["4", "0", "1.2.3", &format!("{root}.1")] {
        let e = pick(&listed, bad).unwrap_err();
        assert!(e.starts_with(&format!("--series {bad}: ")) && e.contains("the folder holds 3 series: 1: CT") && !e.contains('\n'), "{e}");
    }
    assert!(pick(&listed, &format!("{root}.1")).unwrap_err().contains("that UID holds 2 series"));
    let e = choose_series(&dir, "9").unwrap_err().to_string();
    assert!(e.starts_with(&dir.display().to_string()) && e.contains("--series 9: no such series"), "{e}");
}

#[test]
fn palette_colour_through_its_tables() {
    // The colours pydicom's apply_color_lut gives (make_dicom_series.py prints them).
    let (_d, p) = alone("sc_palette.dcm");
    let f = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
    let px = f.extras.rgba.unwrap();
    let rgb = |i: usize| [px[i][0], px[i][1], px[i][2]];
    assert_eq!(
        [rgb(0), rgb(1), rgb(2), rgb(5), rgb(9), rgb(15)],
        [[0, 255, 0], [0, 255, 0], [0, 255, 0], [90, 165, 21], [210, 45, 49], [210, 45, 49]]
    );
    assert_eq!(px[5][3], rgba([90, 165, 21])[3], "alpha as RGB's: the luminance");
    assert!(f.notes.iter().any(|n| n.contains("PALETTE COLOR: RGBA8 volume through its 8-entry lookup tables")), "{:?}", f.notes);
    // 16-bit pixels and 16-bit entries, scaled to 8 bits (pydicom: 2570 / 257 = 10, ...).
    let (_d, p) = alone("sc_palette16.dcm");
    let px = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap().extras.rgba.unwrap();
    let rgb = |i: usize| [px[i][0], px[i][1], px[i][2]];
    assert_eq!([rgb(0), rgb(2), rgb(5), rgb(15)], [[0, 255, 128], [10, 245, 128], [40, 215, 128], [140, 115, 128]]);
}

/// Segmented tables (PS3.3 C.7.9.2) with discrete, linear and indirect segments, 16-bit and
/// 8-bit (data/dicom-tests/make_segmented_palette.py): the colours pydicom's apply_color_lut
/// gives, 16-bit entries scaled to 8 bits as unsegmented ones are.
#[test]
fn segmented_palettes_expand_as_pydicom_expands_them() {
    let wide: [[u16; 3]; 16] = [
        [0, 65535, 0],
        [9362, 61166, 4000],
        [18724, 56797, 8000],
        [28086, 52428, 12000],
        [37449, 48059, 16000],
        [46811, 43690, 20000],
        [56173, 39321, 24000],
        [65535, 34952, 28000],
        [0, 30583, 32000],
        [9362, 26214, 36000],
        [18724, 21845, 40000],
        [28086, 17476, 44000],
        [37449, 13107, 48000],
        [46811, 8738, 52000],
        [56173, 4369, 56000],
        [65535, 0, 60000],
    ];
    let narrow: [[u8; 3]; 16] = [
        [10, 255, 3],
        [20, 238, 3],
        [50, 221, 3],
        [80, 204, 3],
        [110, 187, 3],
        [140, 170, 3],
        [170, 153, 3],
        [200, 136, 3],
        [10, 119, 0],
        [20, 102, 30],
        [50, 85, 60],
        [80, 68, 90],
        [110, 51, 120],
        [140, 34, 150],
        [170, 17, 180],
        [200, 0, 210],
    ];
    let wide_8: Vec<[u8; 3]> = wide.iter().map(|c| c.map(|v| (v as f32 / 257.0).round() as u8)).collect();
    for (name, want) in [("sc_palette_segmented.dcm", wide_8), ("sc_palette_segmented8.dcm", narrow.to_vec())] {
        let (_d, p) = alone(name);
        let f = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap_or_else(|e| panic!("{name}: {e}"));
        let px = f.extras.rgba.unwrap();
        let got: Vec<[u8; 3]> = px.iter().map(|p| [p[0], p[1], p[2]]).collect();
        assert_eq!(got, want, "{name}");
        assert!(f.notes.iter().any(|n| n.contains("through its 16-entry lookup tables")), "{:?}", f.notes);
    }
}

/// A data set with the three palette descriptors (`count`, 0, 8), and their data or
/// segmented data, parsed as the reader parses a file.
fn palette_object(count: u16, data: Option<Vec<u8>>, segmented: bool) -> DefaultDicomObject {
    let mut out = no_image("1.2.840.10008.5.1.4.1.1.7");
    let desc: Vec<u8> = [count, 0, 8].iter().flat_map(|v| v.to_le_bytes()).collect();
    for k in 0..3u16 {
        put_element(&mut out, 0x0028, 0x1101 + k, b"US", &desc);
    }
    for k in 0..3u16 {
        if let Some(d) = &data {
            put_element(&mut out, 0x0028, 0x1201 + k, b"OW", d);
        }
    }
    for k in 0..3u16 {
        if segmented {
            put_element(&mut out, 0x0028, 0x1221 + k, b"OW", &[0; 8]);
        }
    }
    OpenFileOptions::new().from_reader(&out[..]).unwrap()
}

#[test]
fn palette_tables_count_zero_and_refusals() {
    // A count of 0 is 65536 entries.
    let table: Vec<u8> = (0..65536u32).map(|v| (v >> 8) as u8).collect();
    let p = palette_of(&palette_object(0, Some(table), false), false, 16).unwrap();
    assert_eq!((p.rgb[0].len(), p.colour(0x1234), p.colour(70000)), (65536, [0x12; 3], [0xFF; 3]));
    // Segmented tables that do not expand to the descriptor's count are refused by element.
    let e = palette_of(&palette_object(16, None, true), false, 8).unwrap_err();
    assert_eq!(e, "SegmentedRedPaletteColorLookupTableData (0028,1221): its segments expand to 0 entries; the descriptor says 16");
    let e = palette_of(&palette_object(16, Some(vec![0; 10]), false), false, 8).unwrap_err();
    assert!(e.contains("holds 10 bytes for 16 entries; expected 16 or 32"), "{e}");
    // First mapped value and clamping at both ends.
    let pal = Palette { first: -2, rgb: [vec![1, 2, 3], vec![4, 5, 6], vec![7, 8, 9]] };
    assert_eq!((pal.colour(-10), pal.colour(-1), pal.colour(99)), ([1, 4, 7], [2, 5, 8], [3, 6, 9]));
}

#[test]
fn a_note_names_ten_other_series_then_how_many_more() {
    // One UID, twelve image sizes: twelve series; 1 x 1 has two slices and opens.
    let dir = tempfile::tempdir().unwrap();
    for rows in 1..=12u16 {
        std::fs::write(dir.path().join(format!("r{rows:02}")), tiny_ct(rows, 1, 0.0, &vec![7; rows as usize], None, None)).unwrap();
    }
    std::fs::write(dir.path().join("r01b"), tiny_ct(1, 1, 5.0, &[7], None, None)).unwrap();
    let f = load_scalar(dir.path(), &LoadLimits::default()).unwrap().unwrap();
    assert_eq!(f.dims, [1, 1, 2]);
    let note = f.notes.iter().find(|n| n.contains("other series")).unwrap();
    assert!(note.starts_with("11 other series in the folder") && note.ends_with("; and 1 more"), "{note}");
    assert_eq!(note.matches("UID 1.2.826.0.1.3680043.99.2").count(), 10, "{note}");
}

/// Issue 25: x along the rows, y down the columns, z along row x column (the slice order). Every
/// shipped file is axial with ImageOrientationPatient (1,0,0, 0,1,0): "LPS" (pydicom reads the
/// same IOP); a secondary capture without IOP has no orientation.
#[test]
fn orientation_from_image_orientation_patient() {
    let code = |f: &ScalarField| f.extras.orientation.map(|o| o.code());
    let ct = load_scalar(&data("scalar/dicom-ct5n"), &LoadLimits::default()).unwrap().unwrap();
    assert_eq!(code(&ct).as_deref(), Some("LPS"));
    for name in ["MR_small.dcm", "enhanced_mr_3frames.dcm", "rtdose.dcm"] {
        assert_eq!(code(&open(name)).as_deref(), Some("LPS"), "{name}");
    }
    assert_eq!(code(&open("SC_rgb_small_odd.dcm")), None);
    // The tilted series keeps its IOP's axes (the tilt is a warning, the grid unsheared).
    let tilted = load_scalar(&series_dir("tilted"), &LoadLimits::default()).unwrap().unwrap();
    assert_eq!(code(&tilted).as_deref(), Some("LPS"));
}
