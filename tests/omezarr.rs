//! OME-Zarr stores (data/zarr, written by scripts/make-omezarr-data from headsq): they equal the
//! NRRD they came from, their pyramids and spacings, boxes of any level, time and channels, the
//! errors of a broken store, the same store over HTTP, and `volwb render` of one.

mod common;

use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;
use volwb::volume::formats::omezarr::{self, OmeZarr};
use volwb::volume::formats::{LoadLimits, ScalarField, ScalarType};
use volwb::volume::load;

/// The box of headsq the crop stores hold (x, y, z; the script cuts the same).
const CROP_MIN: [u64; 3] = [20, 20, 34];
const CROP_MAX: [u64; 3] = [44, 44, 58];
/// The box of headsq the t c z y x store holds.
const TCZYX_MIN: [u64; 3] = [28, 28, 44];
const TCZYX_MAX: [u64; 3] = [36, 36, 52];

fn zarr(name: &str) -> PathBuf {
    common::data(&format!("zarr/{name}"))
}

fn load_store(path: &Path) -> ScalarField {
    omezarr::load(path, &LoadLimits::default(), None).unwrap_or_else(|e| panic!("{e}"))
}

/// headsq from its NRRD header, the source of every store.
fn headsq() -> (Vec<f32>, [u32; 3]) {
    let volume = load::load(common::data("scalar/headsq/quarter.nhdr").to_str().unwrap()).unwrap();
    (volume.scalar_data().unwrap().values.to_vec(), volume.dims)
}

/// The box `min..max` of an x-fastest volume of `dims`.
fn cut(values: &[f32], dims: [u32; 3], min: [u64; 3], max: [u64; 3]) -> Vec<f32> {
    let (nx, ny) = (dims[0] as u64, dims[1] as u64);
    let mut out = Vec::new();
    for z in min[2]..max[2] {
        for y in min[1]..max[1] {
            let row = (nx * (y + ny * z)) as usize;
            out.extend_from_slice(&values[row + min[0] as usize..row + max[0] as usize]);
        }
    }
    out
}

fn one_line_naming(err: impl std::fmt::Display, parts: &[&str]) -> String {
    let msg = err.to_string();
    assert!(!msg.contains('\n'), "{msg}");
    for part in parts {
        assert!(msg.contains(part), "expected {part:?} in: {msg}");
    }
    msg
}

#[test]
fn v04_store_equals_the_nrrd_voxel_for_voxel() {
    let (values, dims) = headsq();
    let volume = load::load(zarr("headsq-v04.ome.zarr").to_str().unwrap()).unwrap();
    assert_eq!(volume.dims, dims);
    assert_eq!(volume.scalar_data().unwrap().values, values);
    assert_eq!(volume.spacing.to_array(), [3.2, 3.2, 1.5]);
    let field = load_store(&zarr("headsq-v04.ome.zarr"));
    assert_eq!((field.stored_type, field.frames), (ScalarType::I16, 1));
    assert!(field.notes[0].starts_with("OME-Zarr 0.4 (Zarr v2), 5 levels"), "{:?}", field.notes);
}

#[test]
fn v05_gzip_and_lz4_stores_equal_their_crop_of_the_nrrd() {
    let (values, dims) = headsq();
    let expected = cut(&values, dims, CROP_MIN, CROP_MAX);
    for name in ["crop-v05.ome.zarr", "crop-v04-gzip.ome.zarr", "crop-v04-lz4.ome.zarr"] {
        let field = load_store(&zarr(name));
        assert_eq!(field.dims, [24, 24, 24], "{name}");
        assert_eq!(field.values, expected, "{name}");
        assert_eq!(field.spacing, [3.2, 3.2, 1.5], "{name}");
    }
    assert!(load_store(&zarr("crop-v05.ome.zarr")).notes[0].starts_with("OME-Zarr 0.5 (Zarr v3)"));
}

#[test]
fn the_pyramid_halves_y_and_x_only() {
    let store = OmeZarr::open(zarr("headsq-v04.ome.zarr").to_str().unwrap(), &LoadLimits::default()).unwrap();
    let dims: Vec<[u64; 3]> = store.levels().iter().map(|l| l.dims).collect();
    assert_eq!(dims, [[64, 64, 93], [32, 32, 93], [16, 16, 93], [8, 8, 93], [4, 4, 93]]);
    let spacing: Vec<[f64; 3]> = store.levels().iter().map(|l| l.spacing).collect();
    assert_eq!(spacing[0], [3.2, 3.2, 1.5]);
    assert_eq!(spacing[1], [6.4, 6.4, 1.5]);
    assert_eq!(store.levels()[0].chunk, [32, 32, 32]);
    assert_eq!(store.levels()[4].path, "s4");
    assert_eq!((store.frames(), store.channels(), store.stored_type()), (1, 1, ScalarType::I16));
}

#[test]
fn a_box_equals_the_slice_of_the_full_load() {
    let location = zarr("headsq-v04.ome.zarr");
    let store = OmeZarr::open(location.to_str().unwrap(), &LoadLimits::default()).unwrap();
    let full = load_store(&location);
    // Crosses chunk borders on every axis (chunks are 32 voxels).
    let (min, max) = ([10, 20, 25], [50, 41, 70]);
    assert_eq!(store.read_box(0, 0, 0, min, max).unwrap(), cut(&full.values.to_vec(), full.dims, min, max));
    // A box of level 1 is the slice of level 1 read whole.
    let level1 = store.levels()[1].dims;
    let whole = store.read_box(1, 0, 0, [0; 3], level1).unwrap();
    let dims1 = level1.map(|d| d as u32);
    assert_eq!(store.read_box(1, 0, 0, [3, 30, 60], [29, 32, 93]).unwrap(), cut(&whole, dims1, [3, 30, 60], [29, 32, 93]));
    one_line_naming(store.read_box(0, 0, 0, [0; 3], [65, 1, 1]).unwrap_err(), &["headsq-v04.ome.zarr", "not inside level 0"]);
    one_line_naming(store.read_box(5, 0, 0, [0; 3], [1, 1, 1]).unwrap_err(), &["level 5", "5 levels"]);
    let small = LoadLimits { max_voxels: 1000, max_dim: 4096 };
    let limited = OmeZarr::open(location.to_str().unwrap(), &small).unwrap();
    one_line_naming(limited.read_box(0, 0, 0, [0; 3], [64, 64, 1]).unwrap_err(), &["max_voxels"]);
}

#[test]
fn time_gives_frames_and_a_channel_is_picked() {
    let (values, dims) = headsq();
    let crop = cut(&values, dims, TCZYX_MIN, TCZYX_MAX);
    let path = zarr("tczyx-v05.ome.zarr");
    let field = omezarr::load(&path, &LoadLimits::default(), Some(1)).unwrap();
    assert_eq!((field.dims, field.frames), ([8, 8, 8], 2));
    let expected: Vec<f32> = (0..2).flat_map(|t| crop.iter().map(move |v| v + 1000.0 + 100.0 * t as f32)).collect();
    assert_eq!(field.values, expected);
    assert!(field.notes.iter().any(|n| n == "channel 1 of 3"), "{:?}", field.notes);
    // Channel 0 by default; through volume::load the frames are a series.
    let volume = load::load(path.to_str().unwrap()).unwrap();
    assert_eq!(volume.frame_count(), 2);
    assert_eq!(volume.scalar_data().unwrap().values, crop);
    let at_2 = load::load_channel(path.to_str().unwrap(), Some(2)).unwrap();
    assert_eq!(at_2.scalar_data().unwrap().values.get(0), crop[0] + 2000.0);
    let msg = one_line_naming(
        omezarr::load(&path, &LoadLimits::default(), Some(3)).unwrap_err(),
        &["tczyx-v05.ome.zarr", "channel 3", "3 channel"],
    );
    assert!(msg.starts_with(path.to_str().unwrap()), "{msg}");
    // Frames count into the load limits.
    let small = LoadLimits { max_voxels: 1000, max_dim: 4096 };
    one_line_naming(omezarr::load(&path, &small, None).unwrap_err(), &["2 frames", "max_voxels"]);
    // Only a store has channels.
    let nrrd = common::data("scalar/headsq/quarter.nhdr");
    one_line_naming(load::load_channel(nrrd.to_str().unwrap(), Some(0)).unwrap_err(), &["quarter.nhdr", "only OME-Zarr"]);
}

/// A copy of the store `name` in a temporary folder, to break.
fn copy_of(name: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let to = dir.path().join(name);
    copy_tree(&zarr(name), &to);
    (dir, to)
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

/// Rewrites the JSON file `file` with `change`.
fn edit_json(file: &Path, change: impl FnOnce(&mut Value)) {
    let mut json: Value = serde_json::from_slice(&std::fs::read(file).unwrap()).unwrap();
    change(&mut json);
    std::fs::write(file, serde_json::to_vec(&json).unwrap()).unwrap();
}

fn load_err(path: &Path) -> String {
    match omezarr::load(path, &LoadLimits::default(), None) {
        Ok(f) => panic!("{} loaded ({:?}), expected an error", path.display(), f.dims),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_missing_chunk_is_the_fill_value() {
    let (_dir, store) = copy_of("crop-v04-lz4.ome.zarr");
    std::fs::remove_file(store.join("s0/0/0/0")).unwrap();
    let field = load_store(&store);
    let original = load_store(&zarr("crop-v04-lz4.ome.zarr"));
    // Chunk (z 0, y 0, x 0) is the 16^3 corner box; the fill value is 0.
    let corner = cut(&field.values.to_vec(), field.dims, [0; 3], [16; 3]);
    assert!(corner.iter().all(|&v| v == 0.0));
    assert_eq!(
        cut(&field.values.to_vec(), field.dims, [16, 0, 0], [24, 24, 24]),
        cut(&original.values.to_vec(), original.dims, [16, 0, 0], [24, 24, 24])
    );
}

#[test]
fn a_corrupt_chunk_names_its_key() {
    for (name, chunk) in
        [("crop-v04-lz4.ome.zarr", "s0/0/1/0"), ("crop-v05.ome.zarr", "s0/c/0/1/0"), ("crop-v04-gzip.ome.zarr", "s0/1/0/0")]
    {
        let (_dir, store) = copy_of(name);
        std::fs::write(store.join(chunk), b"these bytes are no compressed chunk").unwrap();
        let shown = format!("{}/{chunk}", store.display());
        let msg = one_line_naming(load_err(&store), &[&shown, "does not decode"]);
        assert!(msg.starts_with(&shown), "{msg}");
    }
}

#[test]
fn a_truncated_store_names_the_file() {
    let (_dir, store) = copy_of("crop-v04-gzip.ome.zarr");
    std::fs::remove_file(store.join("s1/.zarray")).unwrap();
    one_line_naming(load_err(&store), &["s1/.zarray", "missing", "level 1 (s1)"]);

    let (_dir, store) = copy_of("crop-v05.ome.zarr");
    std::fs::write(store.join("s0/zarr.json"), b"{\"shape\": [24, 24").unwrap();
    one_line_naming(load_err(&store), &["s0/zarr.json", "not valid JSON"]);
    std::fs::write(store.join("zarr.json"), b"").unwrap();
    let msg = one_line_naming(load_err(&store), &["crop-v05.ome.zarr/zarr.json", "not valid JSON"]);
    assert!(msg.starts_with(store.to_str().unwrap()), "{msg}");

    let (_dir, store) = copy_of("crop-v04-lz4.ome.zarr");
    std::fs::remove_file(store.join(".zattrs")).unwrap();
    one_line_naming(load_err(&store), &[".zattrs", "missing"]);
    // Without any metadata it is no store, and not a DICOM folder either.
    std::fs::remove_file(store.join(".zgroup")).unwrap();
    let msg = load::load(store.to_str().unwrap()).unwrap_err().to_string();
    one_line_naming(&msg, &["not a Zarr store"]);
}

#[test]
fn axes_scale_and_shape_that_disagree_name_the_key() {
    let (_dir, store) = copy_of("crop-v04-gzip.ome.zarr");
    let attrs = store.join(".zattrs");
    edit_json(&attrs, |j| j["multiscales"][0]["datasets"][1]["coordinateTransformations"][0]["scale"] = serde_json::json!([1.0, 2.0]));
    one_line_naming(load_err(&store), &[".zattrs", "multiscales[0].datasets[1].coordinateTransformations", "2 values", "3 axes"]);

    let (_dir, store) = copy_of("crop-v04-gzip.ome.zarr");
    edit_json(&store.join("s0/.zarray"), |j| j["shape"] = serde_json::json!([24, 24]));
    one_line_naming(load_err(&store), &["s0/.zarray", "shape [24, 24]"]);

    let (_dir, store) = copy_of("crop-v04-gzip.ome.zarr");
    edit_json(&store.join(".zattrs"), |j| j["multiscales"][0]["axes"] = serde_json::json!(["y", "x"]));
    one_line_naming(load_err(&store), &[".zattrs", "multiscales[0].axes are [y, x]", "2D"]);

    let (_dir, store) = copy_of("crop-v04-gzip.ome.zarr");
    edit_json(&store.join("s0/.zarray"), |j| j["compressor"] = serde_json::json!({"id": "lzma"}));
    one_line_naming(load_err(&store), &["s0/.zarray", "codec lzma of array s0"]);
    edit_json(&store.join("s0/.zarray"), |j| {
        j["compressor"] = Value::Null;
        j["dtype"] = serde_json::json!("<c8");
    });
    one_line_naming(load_err(&store), &["s0/.zarray", "data type <c8 of array s0"]);
}

/// `python3 -m http.server` serving data/zarr on a free port, killed on drop.
struct Server {
    child: Child,
    port: u16,
}

impl Server {
    fn start() -> Option<Server> {
        let port = TcpListener::bind("127.0.0.1:0").ok()?.local_addr().ok()?.port();
        let spawned = Command::new("python3")
            .args(["-m", "http.server", "--bind", "127.0.0.1", &port.to_string(), "--directory"])
            .arg(common::data("zarr"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn();
        let Ok(child) = spawned else {
            println!("skipped: python3 is not here to serve data/zarr over HTTP");
            return None;
        };
        let server = Server { child, port };
        let deadline = Instant::now() + Duration::from_secs(20);
        while TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(Instant::now() < deadline, "python3 -m http.server did not open port {port}");
            std::thread::sleep(Duration::from_millis(50));
        }
        Some(server)
    }

    fn url(&self, name: &str) -> String {
        format!("http://127.0.0.1:{}/{name}", self.port)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
fn a_store_over_http_equals_the_local_one() {
    let Some(server) = Server::start() else {
        return;
    };
    for (name, channel) in [("headsq-v04.ome.zarr", None), ("crop-v05.ome.zarr", None), ("tczyx-v05.ome.zarr", Some(1))] {
        let url = server.url(name);
        let remote = omezarr::load(Path::new(&url), &LoadLimits::default(), channel).unwrap_or_else(|e| panic!("{e}"));
        let local = omezarr::load(&zarr(name), &LoadLimits::default(), channel).unwrap();
        assert_eq!((remote.dims, remote.frames, remote.spacing), (local.dims, local.frames, local.spacing), "{name}");
        assert_eq!(remote.values, local.values, "{name}");
    }
    // The same dispatch as a path: volume::load takes the URL.
    let url = server.url("crop-v05.ome.zarr");
    assert_eq!(load::load(&url).unwrap().dims, [24, 24, 24]);
    let missing = server.url("nothing-here.ome.zarr");
    let msg = one_line_naming(load::load(&missing).unwrap_err(), &["not a Zarr store"]);
    assert!(msg.starts_with(&missing), "{msg}");
    // No server at all: one line naming the first file asked for.
    let port = server.port;
    drop(server);
    let gone = format!("http://127.0.0.1:{port}/crop-v05.ome.zarr");
    let msg = one_line_naming(load::load(&gone).unwrap_err(), &[&format!("{gone}/zarr.json: ")]);
    assert!(msg.starts_with(&gone) && msg.matches(&gone).count() == 1, "{msg}");
}

fn volwb(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_volwb")).args(args).output().expect("run volwb")
}

#[test]
fn volwb_renders_a_store_as_it_renders_the_nrrd() {
    let dir = tempfile::tempdir().unwrap();
    let preset = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/conformance/scalar/headsq-nrrd-detached-composite.toml");
    let render = |volume: &Path, out: &Path| {
        let args = ["render", "--volume", volume.to_str().unwrap(), "--preset", preset.to_str().unwrap(), "--size", "112x112"];
        let output = volwb(&[&args[..], &["--out", out.to_str().unwrap()]].concat());
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
        image::open(out).unwrap().to_rgba8()
    };
    let from_zarr = render(&zarr("headsq-v04.ome.zarr"), &dir.path().join("zarr.png"));
    let from_nrrd = render(&common::data("scalar/headsq/quarter.nhdr"), &dir.path().join("nrrd.png"));
    assert_eq!(from_zarr.dimensions(), (112, 112));
    assert!(from_zarr == from_nrrd, "the store and the NRRD render differently");
    if let Ok(keep) = std::env::var("VOLWB_KEEP_RENDER") {
        std::fs::copy(dir.path().join("zarr.png"), keep).unwrap();
    }
    // A channel past the count: one line naming the store, exit code 1, no PNG.
    let store = zarr("tczyx-v05.ome.zarr");
    let out = dir.path().join("none.png");
    let output =
        volwb(&["render", "--volume", store.to_str().unwrap(), "--channel", "7", "--size", "16x16", "--out", out.to_str().unwrap()]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("tczyx-v05.ome.zarr: channel 7 asked for") && stderr.trim().lines().count() == 1, "{stderr}");
    assert!(!out.exists());
}
