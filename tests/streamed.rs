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
use volwb::metrics::max_abs_diff_rgb;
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
        Ok(level0(&self.volume).values()[z0 as usize * plane..z1 as usize * plane].to_vec())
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
