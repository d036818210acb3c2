use super::*;
use crate::volume::formats::test_util::{write_in, zlib};
use crate::volume::formats::{LoadLimits, load_scalar};

/// 7 x 5 x 9 int16 values with a pattern, little-endian bytes.
fn pattern() -> ([u32; 3], Vec<u8>) {
    let dims = [7, 5, 9];
    let n = dims.iter().product::<u32>();
    let bytes = (0..n).flat_map(|i| ((i.wrapping_mul(2654435761) >> 18) as i16 - 3000).to_le_bytes()).collect();
    (dims, bytes)
}

/// Runs in the orders the build and the slabs ask for them: up, up with a
/// one-plane halo, down, and a few odd ones.
fn runs(nz: u32) -> Vec<(u32, u32)> {
    let mut runs: Vec<(u32, u32)> = (0..nz).step_by(4).map(|z| (z, (z + 4).min(nz))).collect();
    runs.extend((0..nz).step_by(4).map(|z| (z.saturating_sub(1), (z + 5).min(nz))));
    runs.extend((0..nz).step_by(3).rev().map(|z| (z, (z + 3).min(nz))));
    runs.extend([(0, nz), (2, 2), (nz - 1, nz), (0, 1), (4, 7), (5, 6)]);
    runs
}

fn assert_runs_equal(source: &FilePlanes, whole: &[f32]) {
    let [nx, ny, nz] = source.dims();
    let plane = (nx * ny) as usize;
    for (z0, z1) in runs(nz) {
        let got = source.read_planes(z0, z1).unwrap();
        assert_eq!(got, whole[z0 as usize * plane..z1 as usize * plane], "planes {z0}..{z1}");
    }
}

#[test]
fn a_mapped_raw_file_gives_the_in_core_values_for_any_run() {
    let dir = tempfile::tempdir().unwrap();
    let (dims, bytes) = pattern();
    let path = write_in(dir.path(), "p_7x5x9_int16.raw", &bytes);
    let whole = load_scalar(&path, &LoadLimits::default()).unwrap().unwrap();
    let source = FilePlanes::open_path(&path, 0).unwrap().unwrap();
    assert!(source.is_mapped());
    assert_eq!((source.dims(), source.stored_type()), (dims, ScalarType::I16));
    assert_runs_equal(&source, &whole.values.to_vec());
    // Files these sources do not read.
    assert!(layout_of(Path::new("a_2x2x2_rgba8.raw")).is_none());
    assert!(layout_of(Path::new("a.mgz")).is_none());
}

#[test]
fn a_zlib_metaimage_restarts_its_decoder_only_for_runs_behind_it() {
    let dir = tempfile::tempdir().unwrap();
    let (dims, bytes) = pattern();
    let header = format!("ObjectType = Image\nNDims = 3\nDimSize = {} {} {}\nElementType = MET_SHORT\n", dims[0], dims[1], dims[2]);
    let mut file = format!("{header}CompressedData = True\nElementDataFile = LOCAL\n").into_bytes();
    file.extend(zlib(&bytes));
    let path = write_in(dir.path(), "z.mha", &file);
    let whole = load_scalar(&path, &LoadLimits::default()).unwrap().unwrap();
    let source = FilePlanes::open_path(&path, 0).unwrap().unwrap();
    assert!(!source.is_mapped());
    let plane = (dims[0] * dims[1]) as usize;
    // The build's two passes: runs upwards, then upwards with a one-plane halo: one start each.
    for (z0, z1) in [(0, 4), (4, 8), (8, 9)] {
        assert_eq!(source.read_planes(z0, z1).unwrap(), whole.values.to_vec()[z0 as usize * plane..z1 as usize * plane]);
    }
    for (z0, z1) in [(0, 5), (3, 9), (7, 9)] {
        assert_eq!(source.read_planes(z0, z1).unwrap(), whole.values.to_vec()[z0 as usize * plane..z1 as usize * plane]);
    }
    assert_eq!(source.decoder_starts(), 2);
    // The last four planes are kept; further down, a start for each run.
    source.read_planes(5, 9).unwrap();
    assert_eq!(source.decoder_starts(), 2);
    source.read_planes(1, 5).unwrap();
    source.read_planes(0, 1).unwrap();
    assert_eq!(source.decoder_starts(), 4);
    assert_runs_equal(&source, &whole.values.to_vec());
}

#[test]
fn a_short_or_long_stream_is_one_line_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let (dims, bytes) = pattern();
    let header = format!("ObjectType = Image\nNDims = 3\nDimSize = {} {} {}\nElementType = MET_SHORT\n", dims[0], dims[1], dims[2]);
    for (name, data, want) in [
        ("short.mha", &bytes[..bytes.len() - 70], "stream ends after 560 bytes of the values; the header says 630 bytes"),
        ("long.mha", &[&bytes[..], &[1, 2]].concat()[..], "stream holds more than the 630 bytes the header says"),
    ] {
        let mut file = format!("{header}CompressedData = True\nElementDataFile = LOCAL\n").into_bytes();
        file.extend(zlib(data));
        let path = write_in(dir.path(), name, &file);
        let source = FilePlanes::open_path(&path, 0).unwrap().unwrap();
        let msg = source.read_planes(0, dims[2]).unwrap_err().to_string();
        assert!(msg.contains(name) && msg.contains(want) && !msg.contains('\n'), "{msg}");
    }
    // A raw file one plane short is refused at open, by the header parse.
    let path = write_in(dir.path(), "cut_7x5x9_int16.raw", &bytes[..bytes.len() - 70]);
    let msg = FilePlanes::open_path(&path, 0).unwrap().err().unwrap().to_string();
    assert!(msg.contains("cut_7x5x9_int16.raw") && msg.contains("560 bytes of data, but the header says 630 bytes"), "{msg}");
}

#[test]
fn an_infinite_value_is_named_by_its_voxel_in_the_whole_volume() {
    let dir = tempfile::tempdir().unwrap();
    let mut values = [1.0f32; 2 * 2 * 4];
    values[13] = f32::NEG_INFINITY;
    let path = write_in(dir.path(), "n_2x2x4_f32.raw", &values.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<_>>());
    let in_core = load_scalar(&path, &LoadLimits::default()).unwrap().unwrap_err().to_string();
    let source = FilePlanes::open_path(&path, 0).unwrap().unwrap();
    assert_eq!(source.read_planes(2, 4).unwrap_err().to_string(), in_core);
    assert_eq!(source.read_planes(0, 2).unwrap(), vec![1.0; 8]);
}

#[test]
fn a_streamed_nan_reads_as_0_as_in_core() {
    let dir = tempfile::tempdir().unwrap();
    let mut values = [1.0f32; 2 * 2 * 4];
    values[13] = f32::NAN;
    let path = write_in(dir.path(), "n_2x2x4_f32.raw", &values.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<_>>());
    let in_core = load_scalar(&path, &LoadLimits::default()).unwrap().unwrap().values;
    assert_eq!(in_core.get(13), 0.0);
    let source = FilePlanes::open_path(&path, 0).unwrap().unwrap();
    let streamed = [source.read_planes(0, 2).unwrap(), source.read_planes(2, 4).unwrap()].concat();
    assert_eq!(streamed, in_core);
}
