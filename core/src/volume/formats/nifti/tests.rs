use super::super::load_scalar;
use super::super::test_util::{data, err_names, gz, integer_cases, write_in};
use super::*;

/// A 348-byte NIfTI-1 header with the fields these tests use.
#[allow(clippy::too_many_arguments)]
fn header(
    big: bool,
    dim: &[i16],
    datatype: i16,
    bitpix: i16,
    pixdim: [f32; 3],
    vox: f32,
    slope: f32,
    inter: f32,
    magic: &[u8; 4],
) -> Vec<u8> {
    let mut h = vec![0u8; HEADER_LEN];
    let put = |h: &mut Vec<u8>, at: usize, b: &[u8]| h[at..at + b.len()].copy_from_slice(b);
    let i32b = |v: i32| if big { v.to_be_bytes() } else { v.to_le_bytes() };
    let i16b = |v: i16| if big { v.to_be_bytes() } else { v.to_le_bytes() };
    let f32b = |v: f32| if big { v.to_be_bytes() } else { v.to_le_bytes() };
    put(&mut h, 0, &i32b(348));
    put(&mut h, 40, &i16b(dim.len() as i16));
    for (k, &d) in dim.iter().enumerate() {
        put(&mut h, 42 + 2 * k, &i16b(d));
    }
    put(&mut h, 70, &i16b(datatype));
    put(&mut h, 72, &i16b(bitpix));
    put(&mut h, 76, &f32b(1.0));
    for (k, &p) in pixdim.iter().enumerate() {
        put(&mut h, 80 + 4 * k, &f32b(p));
    }
    put(&mut h, 108, &f32b(vox));
    put(&mut h, 112, &f32b(slope));
    put(&mut h, 116, &f32b(inter));
    put(&mut h, 344, magic);
    h
}

fn nii(big: bool, dim: &[i16], values: &[i16], slope: f32, inter: f32) -> Vec<u8> {
    let mut f = header(big, dim, 4, 16, [0.5, 1.0, 2.0], 352.0, slope, inter, b"n+1\0");
    f.extend([0u8; 4]);
    for v in values {
        f.extend(if big { v.to_be_bytes() } else { v.to_le_bytes() });
    }
    f
}

/// Where each loaded file's voxel axes point, as nibabel's `aff2axcodes` says of its affine
/// (`python3 -c "import nibabel as n; print(n.aff2axcodes(n.load(F).affine))"`).
#[test]
fn orientation_codes_of_the_data_files() {
    for (file, code) in [
        ("scalar/anatomical.nii", "LAS"),          // qform and sform 2, x flipped
        ("scalar/someones_anatomy.nii.gz", "RAS"), // sform 4
        ("scalar/stent_pulse_4d.nii.gz", "RAS"),   // sform 2 only
        ("scalar/headsq_labels.nii.gz", "RAS"),    // sform 2 only
        ("scalar/example_nifti2.nii.gz", "LAS"),   // NIfTI-2, sform 1, tilted 9 degrees
    ] {
        let f = load_scalar(&data(file), &LoadLimits::default()).unwrap().unwrap();
        let o = f.extras.orientation.unwrap_or_else(|| panic!("{file}: no orientation"));
        assert_eq!((file, o.code().as_str(), o.is_oblique()), (file, code, false));
    }
}

/// A synthetic 2x2x2 header with a qform and/or an sform (NIfTI-1 offsets 252..328).
fn oriented(qform: Option<([f32; 3], f32)>, sform: Option<[[f32; 4]; 3]>) -> Vec<u8> {
    let mut f = header(false, &[2, 2, 2], 4, 16, [1.0, 1.0, 1.0], 352.0, 1.0, 0.0, b"n+1\0");
    let put = |f: &mut Vec<u8>, at: usize, b: &[u8]| f[at..at + b.len()].copy_from_slice(b);
    if let Some((q, qfac)) = qform {
        put(&mut f, 252, &1i16.to_le_bytes());
        put(&mut f, 76, &qfac.to_le_bytes());
        for (k, v) in q.iter().enumerate() {
            put(&mut f, 256 + 4 * k, &v.to_le_bytes());
        }
    }
    if let Some(rows) = sform {
        put(&mut f, 254, &2i16.to_le_bytes());
        for (r, row) in rows.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                put(&mut f, 280 + 16 * r + 4 * c, &v.to_le_bytes());
            }
        }
    }
    f.extend([0u8; 4]);
    f.extend([0u8; 16]);
    f
}

#[test]
fn qform_sform_and_neither() {
    let dir = tempfile::tempdir().unwrap();
    let open = |name: &str, bytes: Vec<u8>| {
        let p = write_in(dir.path(), name, &bytes);
        load_scalar(&p, &LoadLimits::default()).unwrap().unwrap().extras.orientation
    };
    // 90 degrees about z (quatern_d = sin 45): i to anterior, j to the left; nibabel: "ALS",
    // and with qfac = pixdim[0] = -1 k runs inferior: "ALI".
    let d = std::f32::consts::FRAC_1_SQRT_2;
    assert_eq!(open("q.nii", oriented(Some(([0.0, 0.0, d], 1.0)), None)).unwrap().code(), "ALS");
    assert_eq!(open("qfac.nii", oriented(Some(([0.0, 0.0, d], -1.0)), None)).unwrap().code(), "ALI");
    // The sform wins over the qform: 40 degrees about x (nibabel "RAS", oblique).
    let (c, s) = (40f32.to_radians().cos(), 40f32.to_radians().sin());
    let tilted = [[2.0, 0.0, 0.0, 0.0], [0.0, 2.0 * c, -2.0 * s, 0.0], [0.0, 2.0 * s, 2.0 * c, 0.0]];
    let o = open("s.nii", oriented(Some(([0.0, 0.0, d], 1.0)), Some(tilted))).unwrap();
    assert_eq!((o.code().as_str(), o.is_oblique()), ("RAS", true));
    // Method 1 (both codes 0): no orientation.
    assert_eq!(open("none.nii", oriented(None, None)), None);
}

#[test]
fn anatomical_big_endian() {
    let f = load_scalar(&data("scalar/anatomical.nii"), &LoadLimits::default()).unwrap().unwrap();
    assert_eq!(f.dims, [33, 41, 25]);
    assert_eq!(f.spacing, [2.0, 2.0, 2.0]);
    assert_eq!(f.stored_type, ScalarType::I16);
    // Independently: python struct.unpack('>h') over bytes 352.. gives -610 and 30393.
    assert_eq!(f.min_max(), (-610.0, 30393.0));
    assert!(f.notes.iter().any(|n| n.contains("big-endian")), "{:?}", f.notes);
}

#[test]
fn someones_anatomy_gz_with_slope() {
    let f = load_scalar(&data("scalar/someones_anatomy.nii.gz"), &LoadLimits::default()).unwrap().unwrap();
    assert_eq!(f.dims, [57, 67, 56]);
    assert_eq!(f.spacing, [2.75; 3]);
    assert_eq!(f.stored_type, ScalarType::U8);
    // Raw bytes 0..=255, scl_slope 0.35245904, scl_inter 6.6783638.
    let (lo, hi) = f.min_max();
    assert!((lo - 6.678364).abs() < 1e-4 && (hi - 96.55542).abs() < 1e-3, "{lo} {hi}");
    assert!(f.notes.iter().any(|n| n.contains("scl_slope")), "{:?}", f.notes);
}

#[test]
fn both_byte_orders_slope_and_4d() {
    let dir = tempfile::tempdir().unwrap();
    let l = LoadLimits::default();
    let vals: Vec<i16> = (0..24).map(|v| v * 100 - 1000).collect();
    for big in [false, true] {
        let p = dir.path().join(format!("t{big}.nii"));
        std::fs::write(&p, nii(big, &[2, 3, 4], &vals, 2.0, 1.0)).unwrap();
        let f = load_scalar(&p, &l).unwrap().unwrap();
        assert_eq!(f.dims, [2, 3, 4]);
        assert_eq!(f.spacing, [0.5, 1.0, 2.0]);
        assert_eq!(f.values.to_vec()[..3], [-1999.0, -1799.0, -1599.0]);
        assert_eq!(f.values.get(23), 2.0 * 1300.0 + 1.0);
        // slope 0: no scaling.
        std::fs::write(&p, nii(big, &[2, 3, 4], &vals, 0.0, 5.0)).unwrap();
        assert_eq!(load_scalar(&p, &l).unwrap().unwrap().values.get(0), -1000.0);
    }
    // 4D: two frames of 2x3x2, both opened, frame 0 first; plain and gzipped.
    for name in ["four.nii", "four.nii.gz"] {
        let p = dir.path().join(name);
        let bytes = nii(false, &[2, 3, 2, 2], &vals, 1.0, 0.0);
        std::fs::write(&p, if name.ends_with(".gz") { gz(&bytes) } else { bytes }).unwrap();
        let f = load_scalar(&p, &l).unwrap().unwrap();
        assert_eq!((f.dims, f.frames), ([2, 3, 2], 2));
        assert_eq!(f.values, vals.iter().map(|&v| v as f32).collect::<Vec<_>>());
        assert!(f.notes.iter().any(|n| n == "4D file: 2 frames"), "{:?}", f.notes);
    }
    // 5D (2 frames x 2 components): the frames of the first component.
    let vals48: Vec<i16> = (0..48).collect();
    let p = dir.path().join("five.nii");
    std::fs::write(&p, nii(false, &[2, 3, 2, 2, 2], &vals48, 1.0, 0.0)).unwrap();
    let f = load_scalar(&p, &l).unwrap().unwrap();
    assert_eq!((f.dims, f.frames, f.values.len()), ([2, 3, 2], 2, 24));
    assert_eq!(f.values.get(23), 23.0);
    assert!(f.notes.iter().any(|n| n.contains("opened volume 1 of 2 beyond the fourth")), "{:?}", f.notes);
    // A 4D dim[4] of 1 is a 3D volume.
    std::fs::write(&p, nii(false, &[2, 3, 4, 1], &vals, 1.0, 0.0)).unwrap();
    assert_eq!(load_scalar(&p, &l).unwrap().unwrap().frames, 1);
    // The limits count every frame: 12 voxels x 2 frames.
    std::fs::write(&p, nii(false, &[2, 3, 2, 2], &vals, 1.0, 0.0)).unwrap();
    let tight = LoadLimits { max_voxels: 20, max_dim: 4096 };
    let msg = err_names(load_scalar(&p, &tight).unwrap(), "five.nii");
    assert!(msg.contains("2 frames of [2, 3, 2] are 24 voxels"), "{msg}");
    // An infinite value in frame 1 names the frame.
    let mut f32s = [0.0f32; 24];
    f32s[12 + 3] = f32::INFINITY;
    let mut b = header(false, &[2, 3, 2, 2], 16, 32, [1.0; 3], 352.0, 1.0, 0.0, b"n+1\0");
    b.extend([0u8; 4]);
    b.extend(f32s.iter().flat_map(|v| v.to_le_bytes()));
    std::fs::write(&p, b).unwrap();
    let msg = err_names(load_scalar(&p, &l).unwrap(), "five.nii");
    assert!(msg.contains("voxel 15 (x 1, y 1, z 0, frame 1)"), "{msg}");
}

#[test]
fn stent_pulse_4d_all_frames() {
    let f = load_scalar(&data("scalar/stent_pulse_4d.nii.gz"), &LoadLimits::default()).unwrap().unwrap();
    assert_eq!((f.dims, f.frames, f.spacing, f.stored_type), ([64, 64, 128], 4, [1.0; 3], ScalarType::I16));
    let n = 64 * 64 * 128;
    assert_eq!(f.values.len(), 4 * n);
    // Independently (nibabel get_fdata): the sum of each frame, and voxels that change.
    let sums: Vec<f64> = f.values.to_vec().chunks(n).map(|c| c.iter().map(|&v| v as f64).sum()).collect();
    assert_eq!(sums, [2355044.0, 2437824.0, 2520604.0, 2603384.0]);
    assert_eq!(f.min_max(), (0.0, 347.0));
    let at = |i: usize| [0, 1, 2, 3].map(|t| f.values.get(t * n + i));
    assert_eq!(at(38 + 64 * (33 + 64 * 23)), [295.0, 235.0, 235.0, 235.0]);
    assert_eq!(at(30 + 64 * (34 + 64 * 95)), [227.0, 227.0, 227.0, 347.0]);
}

/// A NIfTI-2 file: the 540-byte header, 4 bytes of extension flag, then `values` (int16).
#[allow(clippy::too_many_arguments)]
fn nii2(big: bool, magic: &[u8; 8], dim: &[i64], pixdim: [f64; 3], vox: i64, slope: f64, inter: f64, values: &[i16]) -> Vec<u8> {
    let mut h = vec![0u8; HEADER2_LEN];
    let put = |h: &mut Vec<u8>, at: usize, b: &[u8]| h[at..at + b.len()].copy_from_slice(b);
    let e = |b: [u8; 8]| if big { b.iter().rev().copied().collect::<Vec<_>>() } else { b.to_vec() };
    put(&mut h, 0, &if big { 540i32.to_be_bytes() } else { 540i32.to_le_bytes() });
    put(&mut h, 4, magic);
    put(&mut h, 12, &if big { 4i16.to_be_bytes() } else { 4i16.to_le_bytes() });
    put(&mut h, 14, &if big { 16i16.to_be_bytes() } else { 16i16.to_le_bytes() });
    put(&mut h, 16, &e((dim.len() as i64).to_le_bytes()));
    for (k, &d) in dim.iter().enumerate() {
        put(&mut h, 24 + 8 * k, &e(d.to_le_bytes()));
    }
    put(&mut h, 104, &e(1f64.to_le_bytes()));
    for (k, &p) in pixdim.iter().enumerate() {
        put(&mut h, 112 + 8 * k, &e(p.to_le_bytes()));
    }
    put(&mut h, 168, &e(vox.to_le_bytes()));
    put(&mut h, 176, &e(slope.to_le_bytes()));
    put(&mut h, 184, &e(inter.to_le_bytes()));
    if magic.starts_with(b"n+2") {
        h.extend([0u8; 4]);
    }
    h.extend(values.iter().flat_map(|v| if big { v.to_be_bytes() } else { v.to_le_bytes() }));
    h
}

const N2: &[u8; 8] = b"n+2\0\r\n\x1a\n";

#[test]
fn nifti2_both_byte_orders_gz_pair_and_4d() {
    let dir = tempfile::tempdir().unwrap();
    let l = LoadLimits::default();
    let vals: Vec<i16> = (0..24).map(|v| v * 100 - 1000).collect();
    for big in [false, true] {
        // A float64 slope that float32 cannot hold exactly.
        let bytes = nii2(big, N2, &[2, 3, 4], [0.5, 1.25, 2.0], 544, 0.1, 1024.5, &vals);
        for name in ["t2.nii", "t2.nii.gz"] {
            let p = dir.path().join(name);
            std::fs::write(&p, if name.ends_with(".gz") { gz(&bytes) } else { bytes.clone() }).unwrap();
            let f = load_scalar(&p, &l).unwrap().unwrap();
            assert_eq!((f.dims, f.frames, f.spacing, f.stored_type), ([2, 3, 4], 1, [0.5, 1.25, 2.0], ScalarType::I16));
            let want: Vec<f32> = vals.iter().map(|&v| (v as f64 * 0.1 + 1024.5) as f32).collect();
            assert_eq!(f.values, want);
            assert!(f.notes.iter().any(|n| n == "NIfTI-2"), "{:?}", f.notes);
            assert!(f.notes.iter().any(|n| n == "NIfTI scl_slope 0.1 and scl_inter 1024.5 applied"), "{:?}", f.notes);
            assert_eq!(f.notes.iter().any(|n| n == "big-endian NIfTI-2"), big, "{:?}", f.notes);
        }
        // 4D: 2 frames of 2x3x2; slope NaN (unscaled, as nibabel writes it).
        let p = dir.path().join("t2_4d.nii");
        std::fs::write(&p, nii2(big, N2, &[2, 3, 2, 2], [1.0; 3], 544, f64::NAN, f64::NAN, &vals)).unwrap();
        let f = load_scalar(&p, &l).unwrap().unwrap();
        assert_eq!((f.dims, f.frames), ([2, 3, 2], 2));
        assert_eq!(f.values, vals.iter().map(|&v| v as f32).collect::<Vec<_>>());
        // .hdr + .img (magic ni2, vox_offset 0).
        let hdr = dir.path().join("pair2.hdr");
        let all = nii2(big, b"ni2\0\r\n\x1a\n", &[2, 3, 4], [1.0, 2.0, 3.0], 0, 0.0, 0.0, &vals);
        std::fs::write(&hdr, &all[..HEADER2_LEN]).unwrap();
        std::fs::write(dir.path().join("pair2.img"), &all[HEADER2_LEN..]).unwrap();
        let f = load_scalar(&hdr, &l).unwrap().unwrap();
        assert_eq!((f.dims, f.spacing), ([2, 3, 4], [1.0, 2.0, 3.0]));
        assert_eq!(f.values.get(23), 1300.0);
    }
}

#[test]
fn nifti2_bad_headers() {
    let dir = tempfile::tempdir().unwrap();
    let l = LoadLimits::default();
    let vals: Vec<i16> = (0..24).collect();
    let write = |name: &str, bytes: &[u8]| write_in(dir.path(), name, bytes);
    let good = nii2(false, N2, &[2, 3, 4], [1.0; 3], 544, 1.0, 0.0, &vals);
    assert!(load_scalar(&write("good.nii", &good), &l).unwrap().is_ok());
    let msg = err_names(load_scalar(&write("short2.nii", &good[..500]), &l).unwrap(), "short2.nii");
    assert!(msg.contains("shorter than a NIfTI-2 header (540 bytes)"), "{msg}");
    err_names(load_scalar(&write("trunc2.nii", &good[..good.len() - 2]), &l).unwrap(), "trunc2.nii");
    let msg = err_names(
        load_scalar(&write("magic2.nii", &nii2(false, b"n+1\0\0\0\0\0", &[2, 3, 4], [1.0; 3], 544, 1.0, 0.0, &vals)), &l).unwrap(),
        "magic2.nii",
    );
    assert!(msg.contains("not a NIfTI-2 file"), "{msg}");
    let msg = err_names(
        load_scalar(&write("dim0.nii", &nii2(false, N2, &[2, 3, 4, 1, 1, 1, 1, 1], [1.0; 3], 544, 1.0, 0.0, &vals)), &l).unwrap(),
        "dim0.nii",
    );
    assert!(msg.contains("dim[0] is 8 "), "{msg}");
    // int64 dims beyond any limit, negative, and a frame count that overflows.
    let msg = err_names(
        load_scalar(&write("huge2.nii", &nii2(false, N2, &[1 << 40, 3, 4], [1.0; 3], 544, 1.0, 0.0, &vals)), &l).unwrap(),
        "huge2.nii",
    );
    assert!(msg.contains("max_dim"), "{msg}");
    let msg =
        err_names(load_scalar(&write("neg2.nii", &nii2(false, N2, &[2, -3, 4], [1.0; 3], 544, 1.0, 0.0, &vals)), &l).unwrap(), "neg2.nii");
    assert!(msg.contains("dim[2] is -3 "), "{msg}");
    let msg = err_names(
        load_scalar(&write("t2.nii", &nii2(false, N2, &[2, 3, 4, i64::MAX], [1.0; 3], 544, 1.0, 0.0, &vals)), &l).unwrap(),
        "t2.nii",
    );
    assert!(msg.contains("max_voxels"), "{msg}");
    let vol6 = nii2(false, N2, &[2, 3, 4, 1, i64::MAX, i64::MAX], [1.0; 3], 544, 1.0, 0.0, &vals);
    err_names(load_scalar(&write("overflow2.nii", &vol6), &l).unwrap(), "overflow2.nii");
    // vox_offset inside the header; an infinite slope.
    let msg =
        err_names(load_scalar(&write("vox2.nii", &nii2(false, N2, &[2, 3, 4], [1.0; 3], 352, 1.0, 0.0, &vals)), &l).unwrap(), "vox2.nii");
    assert!(msg.contains("vox_offset 352 is not valid (expected a whole number >= 540)"), "{msg}");
    let msg = err_names(
        load_scalar(&write("inf2.nii", &nii2(false, N2, &[2, 3, 4], [1.0; 3], 544, f64::INFINITY, 0.0, &vals)), &l).unwrap(),
        "inf2.nii",
    );
    assert!(msg.contains("scl_slope inf"), "{msg}");
}

#[test]
fn nibabel_example_nifti2() {
    // nibabel's tests/data/example_nifti2.nii.gz: 32x20x12x2 int16, little-endian, an
    // extension (vox_offset 608), scl_slope NaN. Expected values from nibabel get_fdata().
    let f = load_scalar(&data("scalar/example_nifti2.nii.gz"), &LoadLimits::default()).unwrap().unwrap();
    assert_eq!((f.dims, f.frames, f.stored_type), ([32, 20, 12], 2, ScalarType::I16));
    // pixdim[3] is 2.19999909 as stored.
    assert_eq!(f.spacing, [2.0, 2.0, 2.199_999_1_f64 as f32]);
    assert_eq!(f.min_max(), (46.0, 757.0));
    assert_eq!(f.values.to_vec().iter().map(|&v| v as f64).sum::<f64>(), 6926802.0);
    let at = |x: usize, y: usize, z: usize, t: usize| f.values.get(x + 32 * (y + 20 * (z + 12 * t)));
    assert_eq!([at(0, 0, 0, 0), at(1, 0, 0, 0), at(31, 19, 11, 1), at(5, 6, 7, 1)], [424.0, 428.0, 457.0, 393.0]);
}

#[test]
fn a_gzipped_file_named_nii_opens() {
    let dir = tempfile::tempdir().unwrap();
    let vals: Vec<i16> = (0..24).collect();
    let plain = dir.path().join("plain.nii");
    std::fs::write(&plain, nii(false, &[2, 3, 4], &vals, 1.0, 0.0)).unwrap();
    let zipped = dir.path().join("zipped.nii");
    std::fs::write(&zipped, gz(&nii(false, &[2, 3, 4], &vals, 1.0, 0.0))).unwrap();
    let l = LoadLimits::default();
    assert_eq!(load_scalar(&zipped, &l).unwrap().unwrap().values, load_scalar(&plain, &l).unwrap().unwrap().values);
    // A .gz name must hold gzip.
    let misnamed = dir.path().join("plain.nii.gz");
    std::fs::copy(&plain, &misnamed).unwrap();
    let msg = err_names(load_scalar(&misnamed, &l).unwrap(), "plain.nii.gz");
    assert!(msg.contains("gzip"), "{msg}");
}

#[test]
fn hdr_img_pair() {
    let dir = tempfile::tempdir().unwrap();
    let hdr = dir.path().join("pair.hdr");
    let mut h = header(true, &[2, 2, 1], 16, 32, [1.0, 1.0, 3.0], 0.0, 0.0, 0.0, b"ni1\0");
    std::fs::write(&hdr, &h).unwrap();
    let vals = [0.25f32, -1.5, 3.0, 1e6];
    std::fs::write(dir.path().join("pair.img"), vals.iter().flat_map(|v| v.to_be_bytes()).collect::<Vec<_>>()).unwrap();
    let f = load_scalar(&hdr, &LoadLimits::default()).unwrap().unwrap();
    assert_eq!((f.dims, f.spacing, f.stored_type), ([2, 2, 1], [1.0, 1.0, 3.0], ScalarType::F32));
    assert_eq!(f.values, vals);
    // The .img missing.
    std::fs::remove_file(dir.path().join("pair.img")).unwrap();
    err_names(load_scalar(&hdr, &LoadLimits::default()).unwrap(), "pair.img");
    // An infinite value in the data names the voxel.
    let nan = [0.0f32, 0.0, f32::INFINITY, 0.0];
    std::fs::write(dir.path().join("pair.img"), nan.iter().flat_map(|v| v.to_be_bytes()).collect::<Vec<_>>()).unwrap();
    let msg = err_names(load_scalar(&hdr, &LoadLimits::default()).unwrap(), "pair.hdr");
    assert!(msg.contains("voxel 2 (x 0, y 1, z 0)"), "{msg}");
    // NIfTI-2 is a clear error.
    h[..4].copy_from_slice(&540i32.to_le_bytes());
    std::fs::write(&hdr, &h).unwrap();
    let msg = err_names(load_scalar(&hdr, &LoadLimits::default()).unwrap(), "pair.hdr");
    assert!(msg.contains("NIfTI-2"), "{msg}");
}

#[test]
fn bad_files() {
    let dir = tempfile::tempdir().unwrap();
    let l = LoadLimits::default();
    let vals: Vec<i16> = (0..24).collect();
    let good = nii(false, &[2, 3, 4], &vals, 1.0, 0.0);
    let write = |name: &str, bytes: &[u8]| write_in(dir.path(), name, bytes);
    // Shorter and longer than the header says.
    err_names(load_scalar(&write("short.nii", &good[..good.len() - 1]), &l).unwrap(), "short.nii");
    let mut long = good.clone();
    long.push(0);
    err_names(load_scalar(&write("long.nii", &long), &l).unwrap(), "long.nii");
    // A header that lies about dims (huge, overflowing) or type.
    let lie = nii(false, &[30000, 30000, 30000], &vals, 1.0, 0.0);
    err_names(load_scalar(&write("huge.nii", &lie), &l).unwrap(), "huge.nii");
    let lie = nii(false, &[2, 3, 4, 30000, 30000, 30000, 30000], &vals, 1.0, 0.0);
    err_names(load_scalar(&write("overflow.nii", &lie), &l).unwrap(), "overflow.nii");
    let mut lie = good.clone();
    lie[72..74].copy_from_slice(&32i16.to_le_bytes());
    let msg = err_names(load_scalar(&write("bitpix.nii", &lie), &l).unwrap(), "bitpix.nii");
    assert!(msg.contains("bitpix"), "{msg}");
    let mut lie = good.clone();
    lie[70..72].copy_from_slice(&1792i16.to_le_bytes());
    err_names(load_scalar(&write("complex.nii", &lie), &l).unwrap(), "complex.nii");
    // dim[0] out of range in either byte order, and a negative dim, reported as stored.
    for big in [false, true] {
        let mut lie = nii(big, &[2, 3, 4], &vals, 1.0, 0.0);
        lie[40..42].copy_from_slice(&if big { 9i16.to_be_bytes() } else { 9i16.to_le_bytes() });
        let msg = err_names(load_scalar(&write("dim0.nii", &lie), &l).unwrap(), "dim0.nii");
        assert!(msg.contains("dim[0] is 9 "), "{msg}");
        let mut lie = nii(big, &[2, 3, 4], &vals, 1.0, 0.0);
        lie[46..48].copy_from_slice(&if big { (-5i16).to_be_bytes() } else { (-5i16).to_le_bytes() });
        let msg = err_names(load_scalar(&write("negative.nii", &lie), &l).unwrap(), "negative.nii");
        assert!(msg.contains("dim[3] is -5 "), "{msg}");
    }
    // Not NIfTI at all, too short.
    err_names(load_scalar(&write("tiny.nii", b"hello"), &l).unwrap(), "tiny.nii");
    err_names(load_scalar(&write("junk.nii", &[7u8; 400]), &l).unwrap(), "junk.nii");
    // Truncated and corrupt gzip; a gzip that would have to inflate > 1000x.
    let z = gz(&good);
    err_names(load_scalar(&write("trunc.nii.gz", &z[..z.len() - 20]), &l).unwrap(), "trunc.nii.gz");
    let mut bad = z.clone();
    for b in &mut bad[30..40] {
        *b ^= 0x55;
    }
    err_names(load_scalar(&write("corrupt.nii.gz", &bad), &l).unwrap(), "corrupt.nii.gz");
    let bomb = gz(&nii(false, &[1000, 1000, 100], &[], 1.0, 0.0));
    err_names(load_scalar(&write("bomb.nii.gz", &bomb), &l).unwrap(), "bomb.nii.gz");
    // A gzip stream with more data than the header says.
    let mut more = good.clone();
    more.extend([0u8; 10]);
    err_names(load_scalar(&write("more.nii.gz", &gz(&more)), &l).unwrap(), "more.nii.gz");
    // Missing file.
    err_names(load_scalar(&dir.path().join("nope.nii"), &l).unwrap(), "nope.nii");
}

#[test]
fn int8_int32_and_uint32_values_both_byte_orders() {
    let dir = tempfile::tempdir().unwrap();
    for (ty, le, be, want) in integer_cases() {
        // NIfTI-1 datatype codes: DT_INT8 256, DT_INT32 8, DT_UINT32 768.
        let (code, bits) = match ty {
            ScalarType::I8 => (256, 8),
            ScalarType::I32 => (8, 32),
            ScalarType::U32 => (768, 32),
            _ => unreachable!(),
        };
        for (big, bytes) in [(false, &le), (true, &be)] {
            let p = dir.path().join(format!("{ty}{big}.nii"));
            let mut f = header(big, &[2, 2, 2], code, bits, [1.0; 3], 352.0, 0.0, 0.0, b"n+1\0");
            f.extend([0u8; 4]);
            f.extend(bytes);
            std::fs::write(&p, f).unwrap();
            let v = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
            assert_eq!((v.dims, v.stored_type), ([2, 2, 2], ty));
            assert_eq!(v.values, want, "{ty} big-endian {big}");
        }
    }
    // scl_slope on int32: raw * slope + inter in f64, then rounded once to f32.
    let (_, le, _, _) = &integer_cases()[1];
    let p = dir.path().join("scaled.nii");
    let mut f = header(false, &[2, 2, 2], 8, 32, [1.0; 3], 352.0, 0.5, -3.0, b"n+1\0");
    f.extend([0u8; 4]);
    f.extend(le);
    std::fs::write(&p, f).unwrap();
    let v = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
    // 16777219 * 0.5 - 3 = 8388606.5 (exact in f32); 123456789 * 0.5 - 3 = 61728391.5 -> 61728392.
    assert_eq!(v.values.get(4), 8388606.5);
    assert_eq!(v.values.get(5), 61728392.0);
    assert_eq!(v.values.get(7), -5.5);
}

/// A NIfTI-1 file of `dims` with `datatype`/`bitpix` and the given data bytes.
fn nii_typed(dims: &[i16], datatype: i16, bitpix: i16, data: &[u8], slope: f32, inter: f32) -> Vec<u8> {
    let mut f = header(false, dims, datatype, bitpix, [1.0; 3], 352.0, slope, inter, b"n+1\0");
    f.extend([0u8; 4]);
    f.extend_from_slice(data);
    f
}

/// Issue 28: 8- and 16-bit integers with slope 1 and a whole intercept load as u16 codes over
/// the smallest value, and each reads back as the value the f32 decode gives (base + code).
#[test]
fn small_integers_load_as_codes_that_read_back_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let i16s = [-32768i16, -1024, 0, 3071, 32767, -1, 1, 7];
    let u16s = [0u16, 65535, 1, 40000, 12, 65534, 300, 2];
    let i8s = [-128i8, -1, 0, 127, 5, -100, 64, -2];
    let u8s = [0u8, 255, 1, 128, 7, 254, 64, 3];
    let cases: [(i16, i16, Vec<u8>, Vec<f64>); 4] = [
        (4, 16, i16s.iter().flat_map(|v| v.to_le_bytes()).collect(), i16s.iter().map(|&v| v as f64).collect()),
        (512, 16, u16s.iter().flat_map(|v| v.to_le_bytes()).collect(), u16s.iter().map(|&v| v as f64).collect()),
        (256, 8, i8s.iter().map(|&v| v as u8).collect(), i8s.iter().map(|&v| v as f64).collect()),
        (2, 8, u8s.to_vec(), u8s.iter().map(|&v| v as f64).collect()),
    ];
    for (datatype, bitpix, bytes, raw) in cases {
        for inter in [0.0f32, -1024.0, 3.0] {
            let p = write_in(dir.path(), &format!("t{datatype}_{inter}.nii"), &nii_typed(&[2, 2, 2], datatype, bitpix, &bytes, 1.0, inter));
            let f = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
            let want: Vec<f32> = raw.iter().map(|&r| (r + inter as f64) as f32).collect();
            let crate::volume::ScalarValues::Codes(c) = &f.values else { panic!("type {datatype} intercept {inter}: not codes") };
            let lo = want.iter().copied().fold(f32::INFINITY, f32::min);
            assert_eq!(c.base, lo, "type {datatype} intercept {inter}");
            let back: Vec<f32> = c.codes.iter().map(|&code| c.base + code as f32).collect();
            assert_eq!(back, want, "type {datatype} intercept {inter}");
            assert_eq!(f.values, want, "type {datatype} intercept {inter}");
        }
    }
}

/// Issue 28: a slope other than 1 or a fractional intercept keeps the f32 form (the values
/// need not be whole, or span more than 65535).
#[test]
fn a_slope_or_a_fractional_intercept_stays_f32() {
    let dir = tempfile::tempdir().unwrap();
    let vals: Vec<i16> = (0..8).map(|v| v * 100 - 400).collect();
    for (slope, inter) in [(2.0f32, 0.0f32), (1.0, 0.5), (0.5, -3.0)] {
        let p = write_in(dir.path(), "s.nii", &nii(false, &[2, 2, 2], &vals, slope, inter));
        let f = load_scalar(&p, &LoadLimits::default()).unwrap().unwrap();
        assert!(!f.values.is_compact(), "slope {slope} intercept {inter}");
        let want: Vec<f32> = vals.iter().map(|&v| (v as f64 * slope as f64 + inter as f64) as f32).collect();
        assert_eq!(f.values, want, "slope {slope} intercept {inter}");
    }
    // Slope 1 with a whole intercept is compact.
    let p = write_in(dir.path(), "w.nii", &nii(false, &[2, 2, 2], &vals, 1.0, -1024.0));
    assert!(load_scalar(&p, &LoadLimits::default()).unwrap().unwrap().values.is_compact());
}
