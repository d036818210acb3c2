//! Issue 28: a volume that does not fit `ram_budget_mb` is read a run of
//! planes at a time (core/src/volume/stream.rs) and drawn in slabs read again for
//! each frame (src/render/slab_texture.rs), and the frame is the in-core
//! one: the same levels, skipping data and encoding, so the same bytes.

mod common;

use std::path::Path;
use std::process::Command;
use std::sync::Arc;

use common::{data, gpu, load_png};
use glam::Vec3;
use volwb::metrics::{max_abs_diff_rgb, psnr_rgb};
use volwb::params::RenderParams;
use volwb::preset;
use volwb::volume::Volume;
use volwb::volume::formats::{FormatError, ScalarType};
use volwb::volume::load::load;
use volwb::volume::mips::{MipChain, level0};
use volwb::volume::stream::{PlaneSource, StreamedVolume};

/// A volume in RAM served a run of planes at a time, counting the planes read.
struct Planes {
    volume: Volume,
    read: std::sync::atomic::AtomicU64,
}

impl PlaneSource for Planes {
    fn dims(&self) -> [u32; 3] {
        self.volume.dims
    }
    fn spacing(&self) -> Vec3 {
        self.volume.spacing
    }
    fn name(&self) -> &str {
        &self.volume.source
    }
    fn stored_type(&self) -> ScalarType {
        ScalarType::I16
    }
    fn read_planes(&self, z0: u32, z1: u32) -> Result<Vec<f32>, FormatError> {
        self.read.fetch_add((z1 - z0) as u64, std::sync::atomic::Ordering::Relaxed);
        let plane = (self.volume.dims[0] * self.volume.dims[1]) as usize;
        Ok(level0(&self.volume).values().slice(z0 as usize * plane..z1 as usize * plane).to_vec())
    }
}

fn ct_bone(sets: &[&str]) -> RenderParams {
    let mut params = preset::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/presets/ct-bone.toml"))).unwrap();
    for set in sets {
        preset::apply_set(&mut params, set).unwrap();
    }
    params
}

#[test]
fn a_streamed_volume_renders_the_in_core_frame_on_every_stage() {
    let volume = load(data("scalar/headsq/quarter.nhdr").to_str().unwrap()).unwrap().upsample_nearest(2);
    let source = Arc::new(Planes { volume: volume.clone(), read: Default::default() });
    let mips = MipChain::build(&volume);
    let mut gpu = gpu();
    let cases: &[&[&str]] = &[
        &[],
        &["stage=\"shadows\"", "shadow_mip=2"],
        &["stage=\"shadows\"", "mode=\"fast\"", "shadow_mip=3"],
        &["stage=\"mip\""],
        &["stage=\"iso\""],
        &["stage=\"average\"", "camera.distance=0.3"],
    ];
    for sets in cases {
        let params = ct_bone(sets);
        gpu.set_gpu_budget(0);
        gpu.set_volume(&volume, &mips).unwrap();
        let whole = gpu.render(&params, 96, 80).unwrap();
        // 2 MiB of GPU budget for 5.9 MiB of texels; runs of 8 planes.
        let streamed = StreamedVolume::build(source.as_ref(), 3 * 4 * 128 * 128 * 8).unwrap();
        assert_eq!(streamed.run_planes, 8);
        gpu.set_gpu_budget(2);
        gpu.set_streamed(streamed, source.clone(), 1 << 20).unwrap();
        let slabs = gpu.render(&params, 96, 80).unwrap();
        assert_eq!(max_abs_diff_rgb(&whole, &slabs), 0, "{sets:?}");
    }
    // Shadow rays from level 1 would need it whole: refused by name.
    let err = gpu.render(&ct_bone(&["stage=\"shadows\"", "shadow_mip=1"]), 96, 80).unwrap_err().to_string();
    assert!(err.contains("stage 5 with shadow_mip 1 (below 2)"), "{err}");
    let (hits, misses) = gpu.slab_cache_counts().unwrap();
    gpu.set_gpu_budget(0);
    assert!(misses >= 3 && hits + misses >= 6, "{hits} hits, {misses} reads");
}

fn volwb(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_volwb")).args(args).output().unwrap()
}

#[test]
fn the_cli_streams_an_ome_zarr_store_past_the_ram_budget() {
    let dir = tempfile::tempdir().unwrap();
    let store = data("zarr/headsq-v04.ome.zarr");
    let preset = concat!(env!("CARGO_MANIFEST_DIR"), "/presets/ct-bone.toml");
    let (whole, streamed) = (dir.path().join("whole.png"), dir.path().join("streamed.png"));
    let common = ["render", "--volume", store.to_str().unwrap(), "--preset", preset, "--size", "96x80"];
    let run = |out: &Path, sets: &[&str]| {
        let mut args: Vec<&str> = common.to_vec();
        args.extend(["--out", out.to_str().unwrap()]);
        for set in sets {
            args.extend(["--set", set]);
        }
        volwb(&args)
    };
    let out = run(&whole, &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // headsq's 64 x 64 x 93 values are 1.5 MiB as f32: past a 1 MiB budget.
    let out = run(&streamed, &["ram_budget_mb=1", "gpu_budget_mb=1"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("read a slab at a time (ram_budget_mb = 1)"), "{stderr}");
    assert_eq!(max_abs_diff_rgb(&load_png(&whole), &load_png(&streamed)), 0);
    // What needs the volume whole says so.
    let out = volwb(&[&common[..], &["--out", streamed.to_str().unwrap(), "--cpu", "--set", "ram_budget_mb=1"]].concat());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("within ram_budget_mb = 1, which the CPU reference (--cpu) does not work with yet"), "{stderr}");
}

/// SPEC §9 `lod = "auto"`: a small image of headsq (64 x 64 x 93) draws
/// level 2, whose voxel is at most a pixel, as a volume of its own: the
/// same image in core, on the CPU reference and from a streamed build's
/// coarse levels (in core there, without slabs), and not level 0's image.
#[test]
fn lod_auto_draws_one_coarse_level_in_core_streamed_and_on_the_cpu() {
    let dir = tempfile::tempdir().unwrap();
    let store = data("zarr/headsq-v04.ome.zarr");
    let preset = concat!(env!("CARGO_MANIFEST_DIR"), "/presets/ct-bone.toml");
    let run = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args =
            vec!["render", "--volume", store.to_str().unwrap(), "--preset", preset, "--size", "16x10", "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let output = volwb(&args);
        let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
        assert!(output.status.success(), "{stderr}");
        (load_png(&out), stderr)
    };
    let (exact, _) = run("exact.png", &[]);
    let (auto, stderr) = run("auto.png", &["--set", "lod=\"auto\""]);
    assert!(stderr.contains("lod = \"auto\": ") && stderr.contains("at level 2, [16, 16, 23] voxels, for a 16x10 image"), "{stderr}");
    let (cpu, _) = run("cpu.png", &["--set", "lod=\"auto\"", "--cpu"]);
    let (streamed, stderr) = run("streamed.png", &["--set", "lod=\"auto\"", "--set", "ram_budget_mb=1", "--set", "gpu_budget_mb=1"]);
    assert!(stderr.contains("read a slab at a time") && stderr.contains("at level 2"), "{stderr}");
    assert_eq!(max_abs_diff_rgb(&auto, &streamed), 0, "the streamed build's level 2 is the in-core chain's");
    assert!(psnr_rgb(&auto, &cpu) >= 40.0, "GPU against the CPU reference: {} dB", psnr_rgb(&auto, &cpu));
    assert!(max_abs_diff_rgb(&auto, &exact) > 0, "level 2 is not level 0");
}

// Files read a run of planes at a time (core/src/volume/stream/mapped.rs):
// through a memory map when uncompressed, decoded forward when compressed.

use std::io::Write;
use volwb::volume::formats::{LoadLimits, load_scalar};
use volwb::volume::stream::mapped::FilePlanes;

const DIMS: [u32; 3] = [24, 20, 18];

/// int16 values with a pattern, `frames` volumes of `DIMS`.
fn pattern(frames: u32) -> Vec<i16> {
    let n = DIMS.iter().product::<u32>() * frames;
    (0..n).map(|i| ((i.wrapping_mul(2654435761) >> 19) as i16) - 4000).collect()
}

fn bytes(values: &[i16], big: bool) -> Vec<u8> {
    values.iter().flat_map(|v| if big { v.to_be_bytes() } else { v.to_le_bytes() }).collect()
}

fn gz(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

fn zlib(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

/// A NIfTI-1 `.nii` of int16 `values` (`dims`, then frames), with
/// scl_slope/scl_inter and pixdim 0.5 1 2: header, 4 bytes of extension flag, data.
fn nifti1(dims: &[u32], values: &[i16], slope: f32, inter: f32) -> Vec<u8> {
    let mut h = vec![0u8; 352];
    let put = |h: &mut Vec<u8>, at: usize, b: &[u8]| h[at..at + b.len()].copy_from_slice(b);
    put(&mut h, 0, &348i32.to_le_bytes());
    put(&mut h, 40, &(dims.len() as i16).to_le_bytes());
    for (k, &d) in dims.iter().enumerate() {
        put(&mut h, 42 + 2 * k, &(d as i16).to_le_bytes());
    }
    put(&mut h, 70, &4i16.to_le_bytes());
    put(&mut h, 72, &16i16.to_le_bytes());
    for (k, p) in [1.0f32, 0.5, 1.0, 2.0].iter().enumerate() {
        put(&mut h, 76 + 4 * k, &p.to_le_bytes());
    }
    put(&mut h, 108, &352f32.to_le_bytes());
    put(&mut h, 112, &slope.to_le_bytes());
    put(&mut h, 116, &inter.to_le_bytes());
    put(&mut h, 344, b"n+1\0");
    h.extend(bytes(values, false));
    h
}

/// A NIfTI-2 `.nii` (540-byte header, vox_offset 544), big-endian, with a slope.
fn nifti2(values: &[i16]) -> Vec<u8> {
    let mut h = vec![0u8; 544];
    let put = |h: &mut Vec<u8>, at: usize, b: &[u8]| h[at..at + b.len()].copy_from_slice(b);
    put(&mut h, 0, &540i32.to_be_bytes());
    put(&mut h, 4, b"n+2\0\r\n\x1a\n");
    put(&mut h, 12, &4i16.to_be_bytes());
    put(&mut h, 14, &16i16.to_be_bytes());
    put(&mut h, 16, &3i64.to_be_bytes());
    for (k, &d) in DIMS.iter().enumerate() {
        put(&mut h, 24 + 8 * k, &(d as i64).to_be_bytes());
    }
    for k in 0..4 {
        put(&mut h, 104 + 8 * k, &1f64.to_be_bytes());
    }
    put(&mut h, 168, &544i64.to_be_bytes());
    put(&mut h, 176, &0.25f64.to_be_bytes());
    put(&mut h, 184, &7f64.to_be_bytes());
    h.extend(bytes(values, true));
    h
}

fn nrrd_header(encoding: &str, endian: &str, data_file: Option<&str>) -> String {
    let [x, y, z] = DIMS;
    let file = data_file.map_or(String::new(), |f| format!("data file: {f}\n"));
    format!("NRRD0004\ndimension: 3\ntype: short\nsizes: {x} {y} {z}\nspacings: 1 1.5 2\nendian: {endian}\nencoding: {encoding}\n{file}\n")
}

fn metaimage_header(compressed: bool, data_file: &str) -> String {
    let [x, y, z] = DIMS;
    let c = if compressed { "True" } else { "False" };
    format!(
        "ObjectType = Image\nNDims = 3\nDimSize = {x} {y} {z}\nElementType = MET_SHORT\nElementSpacing = 1 1 3\nCompressedData = {c}\nElementDataFile = {data_file}\n"
    )
}

/// Writes `name` in `dir` and returns its path.
fn write(dir: &Path, name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// Every run `[z0, z1)` of `source`'s planes, in orders up and down, equals
/// the in-core `values`.
fn assert_every_run(source: &FilePlanes, values: &[f32], what: &str) {
    let [nx, ny, nz] = source.dims();
    let plane = (nx * ny) as usize;
    let mut runs: Vec<(u32, u32)> = (0..nz).flat_map(|z0| (z0..=nz).map(move |z1| (z0, z1))).collect();
    runs.extend((0..nz).rev().map(|z| (z, z + 1)));
    for (z0, z1) in runs {
        let got = source.read_planes(z0, z1).unwrap();
        assert!(got == values[z0 as usize * plane..z1 as usize * plane], "{what}: planes {z0}..{z1}");
    }
}

#[test]
fn each_file_format_streams_the_in_core_values_for_any_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let one = pattern(1);
    let three = pattern(3);
    let (le, be) = (bytes(&one, false), bytes(&one, true));
    let nrrd = |encoding: &str, endian: &str, data: &[u8]| [nrrd_header(encoding, endian, None).as_bytes(), data].concat();
    let files = [
        (write(d, "a.nii", &nifti1(&DIMS, &one, 2.5, -100.0)), true, 0),
        (write(d, "a.nii.gz", &gz(&nifti1(&DIMS, &one, 2.5, -100.0))), false, 0),
        (write(d, "t.nii", &nifti1(&[24, 20, 18, 3], &three, 1.0, 0.0)), true, 1),
        (write(d, "t.nii.gz", &gz(&nifti1(&[24, 20, 18, 3], &three, 1.0, 0.0))), false, 7),
        (write(d, "two.nii", &nifti2(&one)), true, 0),
        (write(d, "big.nrrd", &nrrd("raw", "big", &be)), true, 0),
        (write(d, "z.nrrd", &nrrd("gzip", "little", &gz(&le))), false, 0),
        (write(d, "d.nhdr", nrrd_header("raw", "little", Some("d.raw")).as_bytes()), true, 0),
        (write(d, "r.mha", &[metaimage_header(false, "LOCAL").as_bytes(), &le].concat()), true, 0),
        (write(d, "c.mhd", metaimage_header(true, "c.zraw").as_bytes()), false, 0),
        (write(d, "v_24x20x18_int16.raw", &le), true, 0),
    ];
    write(d, "d.raw", &le);
    write(d, "c.zraw", &zlib(&le));
    for (path, mapped, time) in files {
        let what = path.file_name().unwrap().to_string_lossy().into_owned();
        let whole = load_scalar(&path, &LoadLimits::default()).unwrap().unwrap();
        let source = FilePlanes::open_path(&path, time).unwrap().unwrap();
        assert_eq!((source.dims(), source.is_mapped()), (DIMS, mapped), "{what}");
        assert_eq!(source.spacing(), Vec3::from(whole.spacing), "{what}");
        assert_eq!(source.stored_type(), whole.stored_type, "{what}");
        // A 4D file streams the frame `time` asks for (the last past the end).
        let frame = time.min(whole.frames - 1) as usize;
        let per_frame = DIMS.iter().product::<u32>() as usize;
        assert_every_run(&source, &whole.values.to_vec()[frame * per_frame..(frame + 1) * per_frame], &what);
    }
}

#[test]
fn a_truncated_nifti_is_one_line_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let full = nifti1(&DIMS, &pattern(1), 1.0, 0.0);
    let cut = &full[..full.len() - 100];
    let path = write(dir.path(), "cut.nii", cut);
    let msg = FilePlanes::open_path(&path, 0).unwrap().err().expect("refused at open").to_string();
    assert!(msg.contains("cut.nii: 17180 bytes of data, but the header says 17280 bytes") && !msg.contains('\n'), "{msg}");
    // Compressed, it is found short when the planes are read.
    let path = write(dir.path(), "cut.nii.gz", &gz(cut));
    let source = FilePlanes::open_path(&path, 0).unwrap().unwrap();
    source.read_planes(0, 10).unwrap();
    let msg = source.read_planes(10, 18).unwrap_err().to_string();
    assert!(msg.contains("cut.nii.gz: the gzip stream ends after 17180 bytes") && !msg.contains('\n'), "{msg}");
}

#[test]
fn the_cli_streams_nifti_files_past_the_ram_budget() {
    // headsq's 64 x 64 x 93 values (1.5 MiB as f32) as a NIfTI with a slope.
    let headsq = load(data("scalar/headsq/quarter.nhdr").to_str().unwrap()).unwrap();
    let values: Vec<i16> = level0(&headsq).values().iter().map(|v| v as i16).collect();
    let dir = tempfile::tempdir().unwrap();
    let nii = nifti1(&headsq.dims, &values, 1.0, -24.0);
    let preset = concat!(env!("CARGO_MANIFEST_DIR"), "/presets/ct-bone.toml");
    for name in ["headsq.nii", "headsq.nii.gz"] {
        let path = write(dir.path(), name, &if name.ends_with(".gz") { gz(&nii) } else { nii.clone() });
        let (whole, streamed) = (dir.path().join("whole.png"), dir.path().join("streamed.png"));
        let run = |out: &Path, sets: &[&str]| {
            let mut args = vec!["render", "--volume", path.to_str().unwrap(), "--preset", preset, "--size", "96x80"];
            args.extend(["--out", out.to_str().unwrap()]);
            for set in sets {
                args.extend(["--set", set]);
            }
            volwb(&args)
        };
        let out = run(&whole, &[]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let out = run(&streamed, &["ram_budget_mb=1", "gpu_budget_mb=1"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{stderr}");
        assert!(stderr.contains("read a slab at a time (ram_budget_mb = 1)"), "{stderr}");
        let how = if name.ends_with(".gz") { "a gzip stream decoded a run of planes at a time" } else { "read through a memory map" };
        assert!(stderr.contains(how), "{stderr}");
        assert_eq!(stderr.contains("its stream was decoded from the start"), name.ends_with(".gz"), "{stderr}");
        assert_eq!(std::fs::read(&whole).unwrap(), std::fs::read(&streamed).unwrap(), "{name}: the PNGs differ");
    }
    // An NRRD split over 93 slice files is refused by name.
    let out = dir.path().join("split.png");
    let out = volwb(&[
        "render",
        "--volume",
        data("scalar/headsq/quarter.nhdr").to_str().unwrap(),
        "--set",
        "ram_budget_mb=1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("an NRRD whose values are split over 93 data files does not work with yet"),
        "{stderr}"
    );
}

#[test]
fn bench_times_a_file_past_the_ram_budget_in_slabs() {
    // The stent's 64 x 64 x 128 values take 2 MiB as f32: past a 1 MiB budget.
    let stent = data("scalar/stent_64x64x128_uint8.raw");
    let preset = concat!(env!("CARGO_MANIFEST_DIR"), "/presets/ct-bone.toml");
    let args = ["bench", "--volume", stent.to_str().unwrap(), "--preset", preset, "--size", "48x40", "--frames", "1", "--warmup", "0"];
    let out = volwb(&[&args[..], &["--modes", "naive,faithful", "--set", "ram_budget_mb=1", "--set", "gpu_budget_mb=1"]].concat());
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("read a slab at a time (ram_budget_mb = 1)"), "{stderr}");
    let faithful = stdout.lines().find(|l| l.contains(" faithful ")).unwrap_or_else(|| panic!("no faithful row: {stdout}"));
    assert!(faithful.ends_with("identical"), "the slab frames of faithful are naive's: {faithful}");
}

#[test]
fn a_bad_value_in_a_streamed_frame_is_named_as_the_in_core_load_names_it() {
    // Two frames of 4 x 3 x 5; the slope makes one value of frame 1 overflow f32.
    let dims = [4u32, 3, 5, 2];
    let mut values = vec![0i16; 4 * 3 * 5 * 2];
    let (x, y, z) = (2usize, 1usize, 3usize);
    let bad = 60 + x + 4 * (y + 3 * z);
    values[bad] = 30000;
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "overflow.nii", &nifti1(&dims, &values, 1e35, 0.0));
    let whole = load(path.to_str().unwrap()).unwrap_err().to_string();
    assert!(whole.contains(&format!("voxel {bad} (x 2, y 1, z 3, frame 1) is inf")), "{whole}");
    let source = FilePlanes::open_path(&path, 1).unwrap().unwrap();
    let streamed = source.read_planes(2, 5).unwrap_err().to_string();
    assert_eq!(streamed, whole, "the streamed frame's error reads as the whole file's");
    // Frame 0 holds no bad value.
    FilePlanes::open_path(&path, 0).unwrap().unwrap().read_planes(0, 5).unwrap();
}
