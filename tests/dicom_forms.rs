//! Issue 26's DICOM pixel forms, opened as the workbench and the CLI open them
//! (`volume::load::load`): colour images as RGBA volumes, PixelPaddingValue kept
//! out of the default TF range, and MONOCHROME1's inverted starting ramp.

use std::path::{Path, PathBuf};

use volwb::first_image::starting_params;
use volwb::params::RenderParams;
use volwb::transfer::Transfer;
use volwb::volume::Volume;
use volwb::volume::load::load;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/dicom-tests").join(name)
}

/// `name` copied alone into a folder of its own (several test files share a series UID), with
/// `edit` applied to its bytes.
fn alone(name: &str, edit: impl FnOnce(&mut Vec<u8>)) -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(data(name)).unwrap();
    edit(&mut bytes);
    let to = dir.path().join(name);
    std::fs::write(&to, bytes).unwrap();
    (dir, to.display().to_string())
}

fn open(name: &str) -> Volume {
    let (_dir, p) = alone(name, |_| {});
    load(&p).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn colour_files_open_as_rgba_volumes_with_luminance_alpha() {
    // pydicom's colour bars: ten bands of ten rows; band 0 red, 2 green, 6 black, 9 white.
    let v = open("SC_rgb_rle.dcm");
    assert_eq!((v.kind_name(), v.dims), ("RGBA8", [100, 100, 1]));
    assert!(v.data_range().is_none());
    assert_eq!(v.get(50, 5, 0), [255, 0, 0, 76]);
    assert_eq!(v.get(50, 25, 0), [0, 255, 0, 150]);
    assert_eq!(v.get(50, 65, 0), [0, 0, 0, 0], "black is transparent");
    assert_eq!(v.get(50, 95, 0), [255, 255, 255, 255]);
    assert!(v.notes.iter().any(|n| n.contains("alpha = luminance")), "{:?}", v.notes);
    // YBR_FULL, converted back to the bars within rounding.
    let y = open("sc_ybr_full.dcm");
    for (row, want) in [(5, [255, 0, 0]), (25, [0, 255, 0]), (45, [0, 0, 255]), (75, [64, 64, 64])] {
        let got = y.get(50, row, 0);
        assert!((0..3).all(|c| got[c].abs_diff(want[c]) <= 2), "row {row}: {got:?}, expected {want:?}");
    }
    // An RGBA volume keeps the workbench's parameters.
    let base = RenderParams { steps: 91, ..RenderParams::default() };
    assert_eq!(starting_params(&v, &base, 1.6), base);
}

/// 16 and 32-bit RGB open as RGBA8, each sample `round(v 255 / (2^BitsStored - 1))`: pydicom's
/// 32-bit RLE colour bars, and a 16-bit image whose samples' two bytes differ
/// (`make_wide_rgb.py`), native with one plane a colour and RLE.
#[test]
fn wide_rgb_opens_scaled_to_8_bits() {
    let bars = open("SC_rgb_rle_32bit.dcm");
    assert_eq!((bars.kind_name(), bars.get(50, 5, 0), bars.get(50, 95, 0)), ("RGBA8", [255, 0, 0, 76], [255, 255, 255, 255]));
    assert_eq!(bars.get(50, 75, 0)[..3], [64, 64, 64]);
    let eight = |v: u32| (v as f64 * 255.0 / 65535.0).round() as u8;
    for name in ["rgb16_planar1.dcm", "rgb16_rle.dcm"] {
        let v = open(name);
        assert_eq!((v.kind_name(), v.dims), ("RGBA8", [24, 8, 1]), "{name}");
        for (x, y) in [(0, 0), (5, 3), (23, 7), (11, 4)] {
            let want = [eight(2731 * x + 1), eight(8191 * y + 2), eight(65535 - 2731 * x)];
            assert_eq!(v.get(x, y, 0)[..3], want, "{name} at ({x}, {y})");
        }
    }
}

#[test]
fn padding_stays_in_the_voxels_and_out_of_the_default_range() {
    let v = open("mr_small_padding.dcm");
    let s = v.scalar_data().unwrap();
    // Slope 2, intercept -10: padding -2000 is -4010; MR_small's other rows span 127..=2098.
    assert_eq!(s.range, [-4010.0, 4186.0], "the values, and so the texture, keep the padding");
    assert_eq!(s.values.iter().filter(|&x| x == -4010.0).count(), 512);
    assert_eq!(v.data_range(), Some([244.0, 4186.0]), "the TF's default range leaves it out");
    assert_eq!(Transfer::default().effective_range(v.data_range().unwrap()), [244.0, 4186.0]);
    assert!(v.notes.iter().any(|n| n.starts_with("PixelPaddingValue -2000: 512 voxels kept out of the default range")), "{:?}", v.notes);
    let start = starting_params(&v, &RenderParams::default(), 1.6).transfer.range.unwrap();
    assert!(start[0] >= 244.0 && start[1] <= 4186.0, "{start:?}");
}

#[test]
fn monochrome1_starts_inverted_in_the_workbench_not_in_the_cli() {
    let mono1 = |b: &mut Vec<u8>| {
        let at = b.windows(11).position(|w| w == b"MONOCHROME2").unwrap();
        b[at + 10] = b'1';
    };
    let (_dir, p) = alone("MR_small.dcm", mono1);
    let v = load(&p).unwrap();
    let plain = open("MR_small.dcm");
    assert!(v.display.inverted && !plain.display.inverted);
    assert!(v.scalar_data() == plain.scalar_data(), "the values are as stored");
    // The workbench's start: low values white and opaque, high values dark and clear.
    let t = starting_params(&v, &RenderParams::default(), 1.6).transfer;
    assert_eq!((t.alpha_at(0.0), t.alpha_at(1.0)), (1.0, 0.0));
    assert_eq!((t.rgb_at(0.0).x, t.rgb_at(1.0).x), (1.0, 0.0));
    let t2 = starting_params(&plain, &RenderParams::default(), 1.6).transfer;
    assert!(t2.alpha_at(0.0) < t2.alpha_at(1.0), "MONOCHROME2 is not inverted");
    // The CLI and a preset that leaves the TF out: SPEC's default grey ramp, not inverted.
    assert_eq!(RenderParams::default().transfer, Transfer::default());
    let preset = volwb::preset::from_toml_str("", None).unwrap();
    assert_eq!((preset.transfer.alpha_at(0.0), preset.transfer.alpha_at(1.0)), (0.0, 1.0));
}

#[test]
fn every_refused_form_is_one_line_naming_the_file_and_the_value() {
    // Wide colour samples open as RGB only: 16-bit YBR_FULL is refused.
    let ybr = |b: &mut Vec<u8>| {
        let tag = [0x28, 0x00, 0x04, 0x00, b'C', b'S', 4, 0, b'R', b'G', b'B', b' '];
        let at = b.windows(tag.len()).position(|w| w == tag).unwrap() + 8;
        b[at..at + 4].copy_from_slice(b"YBR ");
    };
    let (_dir, p) = alone("SC_rgb_rle_16bit.dcm", ybr);
    let msg = load(&p).map(|v| v.dims).unwrap_err().to_string();
    assert!(
        msg.contains("SC_rgb_rle_16bit.dcm")
            && msg.contains("BitsAllocated 16 with 3 samples per pixel (YBR, RLE Lossless)")
            && !msg.contains('\n'),
        "{msg}"
    );
    // A truncated colour image: the size, naming the file.
    let (_dir, p) = alone("sc_rgb_planar1.dcm", |b| b.truncate(b.len() - 3000));
    let msg = load(&p).map(|v| v.dims).unwrap_err().to_string();
    assert!(msg.contains("sc_rgb_planar1.dcm") && !msg.contains('\n'), "{msg}");
}

/// The last encodings and forms of issue 26, as the workbench and the CLI open them: JPEG-LS
/// (CharLS) is MR_small's voxels exactly, 12-bit JPEG extended (libjpeg-turbo) opens as u16
/// data, and a segmented palette opens as RGBA with pydicom's colours.
#[test]
fn jpeg_ls_12_bit_jpeg_and_segmented_palettes_open() {
    let plain = open("MR_small.dcm");
    let jls = open("MR_small_jpeg_ls_lossless.dcm");
    assert!(jls.scalar_data() == plain.scalar_data(), "JPEG-LS lossless: the same voxels");
    let near = open("mr_small_jpeg_ls_near3.dcm");
    let (a, b) = (near.scalar_data().unwrap(), plain.scalar_data().unwrap());
    assert!(a.values.iter().zip(b.values.iter()).all(|(x, y)| (x - y).abs() <= 3.0), "within NEAR 3");
    let ext = open("JPGExtended.dcm");
    assert_eq!((ext.dims, ext.data_range()), ([256, 1024, 1], Some([0.0, 264.0])));
    let pal = open("sc_palette_segmented8.dcm");
    assert_eq!((pal.kind_name(), pal.get(0, 0, 0), pal.get(3, 3, 0)), ("RGBA8", [10, 255, 3, 153], [200, 0, 210, 84]));
}

/// Issue 26's HTJ2K "where a maintained decoder exists": OpenJPEG's HT decoder (through
/// `dicom-pixeldata`'s openjpeg feature) gives MR_small's voxels exactly from a High-Throughput
/// JPEG 2000 Lossless file that OpenJPH encoded (`make_htj2k.py`).
#[test]
fn htj2k_lossless_is_the_voxels_exactly() {
    let ht = open("mr_small_htj2k.dcm");
    let plain = open("MR_small.dcm");
    assert_eq!(ht.dims, plain.dims);
    assert_eq!(ht.scalar_data().unwrap().values, plain.scalar_data().unwrap().values);
    assert!(ht.notes.iter().any(|n| n.contains("High-Throughput JPEG 2000") && n.contains("decoded")), "{:?}", ht.notes);
}

/// JPEG Extended (Process 2 & 4) at 8 bits (`make_jpeg_extended8.py`: a baseline stream marked
/// SOF1), through `jpeg-decoder`: pydicom's (libjpeg's) pixels within 1, IDCTs differing.
#[test]
fn jpeg_extended_8_bit_gives_pydicoms_pixels() {
    let v = open("mr_small_jpeg_extended8.dcm");
    let data = v.scalar_data().unwrap();
    assert_eq!(v.dims, [64, 64, 1]);
    for ((x, y), want) in [((0, 0), 94.0), ((10, 20), 12.0), ((32, 32), 6.0), ((63, 40), 12.0)] {
        let got = data.values.get(x + 64 * y);
        assert!((got - want).abs() <= 1.0, "({x}, {y}): {got}, pydicom {want}");
    }
    assert!(v.notes.iter().any(|n| n.contains("JPEG Extended") && n.contains("decoded")), "{:?}", v.notes);
}

/// JPEG Lossless, Process 14 with first-order prediction and with predictor 6, 16 bits of
/// signed pixels (`make_jpeg_lossless.py`, libjpeg-turbo's lossless encoder): MR_small's voxels
/// exactly, through `jpeg-decoder`.
#[test]
fn jpeg_lossless_process_14_is_the_voxels_exactly() {
    let plain = open("MR_small.dcm");
    for name in ["mr_small_jpeg_lossless_sv1.dcm", "mr_small_jpeg_lossless_p14.dcm"] {
        let lossless = open(name);
        assert_eq!(lossless.scalar_data().unwrap().values, plain.scalar_data().unwrap().values, "{name}");
    }
}

/// Issue 26: native PixelData longer than its pixels (pydicom's `MR_small_padded.dcm`) opens
/// with MR_small's voxels and a warning, as pydicom and GDCM read it.
#[test]
fn padded_pixel_data_opens_with_a_warning() {
    let padded = open("MR_small_padded.dcm");
    let plain = open("MR_small.dcm");
    assert_eq!(padded.dims, plain.dims);
    assert_eq!(padded.scalar_data().unwrap().values, plain.scalar_data().unwrap().values);
    assert!(padded.notes.iter().any(|n| n.contains("128 bytes more than its pixels")), "{:?}", padded.notes);
}

/// Issue 26: a file named on its own in a folder of unrelated test files (pydicom's folder holds
/// files that share a series UID and position, and broken ones) opens: the folder's files that
/// do not read are left out, and when its series does not assemble the file opens alone, each
/// with a warning. The folder itself, opened as a series, is still refused.
#[test]
fn a_file_among_unrelated_and_broken_files_opens_alone() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["MR_small.dcm", "MR_small_RLE.dcm"] {
        std::fs::copy(data(name), dir.path().join(name)).unwrap();
    }
    let mut cut = std::fs::read(data("MR_small.dcm")).unwrap();
    cut.truncate(cut.len() / 2);
    std::fs::write(dir.path().join("cut.dcm"), cut).unwrap();
    let file = dir.path().join("MR_small.dcm");
    let v = load(file.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(v.dims, [64, 64, 1]);
    assert_eq!(v.scalar_data().unwrap().values, open("MR_small.dcm").scalar_data().unwrap().values);
    assert!(v.notes.iter().any(|n| n.contains("opened alone") && n.contains("same position")), "{:?}", v.notes);
    let folder = load(dir.path().to_str().unwrap()).unwrap_err().to_string();
    assert!(folder.contains(&dir.path().display().to_string()) && !folder.contains('\n'), "the folder as a series is refused: {folder}");
    // The named file's own failure is the error.
    let err = load(dir.path().join("cut.dcm").to_str().unwrap()).unwrap_err().to_string();
    assert!(err.contains("cut.dcm") && !err.contains('\n'), "{err}");
}
