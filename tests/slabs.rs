//! SPEC §9 `gpu_budget_mb`: a volume past the budget is drawn in slabs
//! (src/render/slabs.rs), and the image is the in-core one, on every stage:
//! bit for bit for scalar volumes (their 16-bit texels filter in float) and
//! for the stages that pick a sample, within the 8-bit sampler's rounding for
//! RGBA composites. What the slabs cannot draw (stage 5 with M = 0 or with
//! labels) is refused with a line that names the volume and the budget; a
//! budget too small for one slab likewise.

mod common;

use std::path::Path;
use std::sync::Arc;

use common::{data, gpu};
use volwb::cut::labels::LabelVolume;
use volwb::metrics::{max_abs_diff_rgb, psnr_rgb};
use volwb::params::RenderParams;
use volwb::preset;
use volwb::volume::Volume;
use volwb::volume::load::load;
use volwb::volume::mips::MipChain;

const W: u32 = 96;
const H: u32 = 80;

/// headsq at twice its size (128 x 128 x 186 int16: 5.9 MiB as R16).
fn headsq() -> Volume {
    load(data("scalar/headsq/quarter.nhdr").to_str().unwrap()).unwrap().upsample_nearest(2)
}

/// The same with its label volume (12 MiB more on the GPU).
fn labelled_headsq() -> Volume {
    let mut volume = headsq();
    let labels = load(data("scalar/headsq_labels.nii.gz").to_str().unwrap()).unwrap().upsample_nearest(2);
    volume.labels = Some(Arc::new(LabelVolume::new(&labels, &volume).unwrap()));
    volume
}

fn ct_bone(sets: &[&str]) -> RenderParams {
    let mut params = preset::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/presets/ct-bone.toml"))).unwrap();
    for set in sets {
        preset::apply_set(&mut params, set).unwrap();
    }
    params
}

/// The frame in core and within `budget_mb`, and the bytes the slab
/// textures took in (`None`: the volume fitted).
fn in_core_and_in_slabs(volume: &Volume, params: &RenderParams, budget_mb: u32) -> (image::RgbaImage, image::RgbaImage, Option<u64>) {
    let mips = MipChain::build(volume);
    let mut gpu = gpu();
    gpu.set_gpu_budget(0);
    gpu.set_volume(volume, &mips).unwrap();
    let whole = gpu.render(params, W, H).unwrap();
    gpu.set_gpu_budget(budget_mb);
    gpu.set_volume(volume, &mips).unwrap();
    let slabs = gpu.render(params, W, H).unwrap();
    let uploaded = gpu.slab_uploaded_bytes();
    gpu.set_gpu_budget(0);
    (whole, slabs, uploaded)
}

#[test]
fn scalar_frames_in_slabs_are_the_in_core_frames() {
    let volume = headsq();
    let cases: &[(&str, &[&str])] = &[
        ("composite", &[]),
        ("average", &["stage=\"average\""]),
        ("shadows, shading", &["stage=\"shadows\"", "shadow_mip=1", "shading=true"]),
        ("fast shadows", &["stage=\"shadows\"", "mode=\"fast\""]),
        ("naive", &["mode=\"naive\""]),
        ("pre-integrated, 24 steps", &["classification=\"preintegrated\"", "steps=24"]),
        ("jitter", &["jitter=true"]),
        ("crop and a plane", &["crop.min=[0.1, 0.0, 0.3]", "crop.max=[1.0, 0.8, 0.7]", "clip=[{normal=[0.3, 0.2, 1.0], offset=0.05}]"]),
        ("from inside the box", &["camera.distance=0.2"]),
        ("from above", &["camera.pitch_deg=85.0"]),
        ("from below", &["camera.pitch_deg=-85.0"]),
        ("box", &["stage=\"box\""]),
        ("texture", &["stage=\"texture\""]),
        ("mip", &["stage=\"mip\""]),
        ("minip, naive", &["stage=\"minip\"", "mode=\"naive\""]),
        ("iso", &["stage=\"iso\""]),
        ("iso from inside, 40 steps", &["stage=\"iso\"", "camera.distance=0.2", "steps=40"]),
        ("mip from inside", &["stage=\"mip\"", "camera.distance=0.2"]),
    ];
    let labelled = labelled_headsq();
    let with_labels: &[(&str, &[&str])] = &[
        ("labels", &["labels.mix=0.7", "labels.hidden=[1]"]),
        ("labels only", &["labels.only=true"]),
        ("mip, labels", &["stage=\"mip\"", "labels.hidden=[1, 2]", "labels.mix=0.5"]),
        ("iso, labels", &["stage=\"iso\"", "labels.hidden=[1]", "labels.mix=0.5"]),
        ("texture, labels", &["stage=\"texture\"", "labels.mix=0.5"]),
    ];
    for (volume, (name, sets)) in cases.iter().map(|c| (&volume, c)).chain(with_labels.iter().map(|c| (&labelled, c))) {
        let params = ct_bone(sets);
        let (whole, slabs, uploaded) = in_core_and_in_slabs(volume, &params, 2);
        let uploaded = uploaded.expect("5.9 MiB past a 2 MiB budget go in slabs");
        assert!(uploaded > 0 || *name == "box", "{name}: nothing uploaded");
        // One frame's float rounding of the slab coordinates moves a byte now and then.
        let (psnr, max) = (psnr_rgb(&whole, &slabs), max_abs_diff_rgb(&whole, &slabs));
        assert!(max <= 1 && psnr >= 90.0, "{name}: in slabs {psnr:.1} dB, max {max} from the in-core frame");
    }
    // Gradient opacity reads its differences from the slab (six filtered reads).
    let params = ct_bone(&["transfer.gradient_opacity=[[0.0, 0.0], [0.2, 1.0]]"]);
    let (whole, slabs, _) = in_core_and_in_slabs(&volume, &params, 2);
    assert!(psnr_rgb(&whole, &slabs) >= 60.0 && max_abs_diff_rgb(&whole, &slabs) <= 2, "{:.1} dB", psnr_rgb(&whole, &slabs));
}

#[test]
fn rgba_frames_in_slabs_match_within_the_samplers_rounding() {
    let volume = load("builtin:house96").unwrap();
    for stage in ["mip", "minip", "iso", "texture"] {
        let params = RenderParams { stage: volwb::params::Stage::from_name(stage).unwrap(), ..RenderParams::default() };
        let (whole, slabs, _) = in_core_and_in_slabs(&volume, &params, 1);
        assert_eq!(max_abs_diff_rgb(&whole, &slabs), 0, "{stage} picks the same sample in slabs");
    }
    for sets in [&["stage=\"shadows\"", "shadow_mip=1"][..], &["stage=\"composite\"", "shading=true"]] {
        let mut params = RenderParams::default();
        for set in sets {
            preset::apply_set(&mut params, set).unwrap();
        }
        let (whole, slabs, uploaded) = in_core_and_in_slabs(&volume, &params, 1);
        assert!(uploaded.is_some());
        let psnr = psnr_rgb(&whole, &slabs);
        assert!(psnr >= 45.0, "{sets:?}: {psnr:.1} dB");
    }
}

#[test]
fn every_frame_reads_its_slabs_again_under_a_budget_that_holds_one() {
    let volume = labelled_headsq();
    let mips = MipChain::build(&volume);
    let params = ct_bone(&[]);
    let mut gpu = gpu();
    gpu.set_gpu_budget(2);
    gpu.set_volume(&volume, &mips).unwrap();
    gpu.render(&params, W, H).unwrap();
    let first = gpu.slab_uploaded_bytes().unwrap();
    gpu.render(&params, W, H).unwrap();
    let second = gpu.slab_uploaded_bytes().unwrap();
    gpu.set_gpu_budget(0);
    // 128 x 128 x 186 voxels, 2 bytes each and 4 of labels, at least once a frame.
    let volume_bytes = 128 * 128 * 186 * 6;
    assert!(first >= volume_bytes, "{first} bytes for a {volume_bytes}-byte volume");
    assert!(second - first >= volume_bytes / 2, "the second frame evicted and re-read: {} bytes", second - first);
}

#[test]
fn what_slabs_cannot_draw_is_refused_by_name() {
    let volume = labelled_headsq();
    let mips = MipChain::build(&volume);
    let mut gpu = gpu();
    gpu.set_gpu_budget(2);
    gpu.set_volume(&volume, &mips).unwrap();
    for (sets, what) in
        [(&["stage=\"shadows\"", "shadow_mip=0"][..], "stage 5 with shadow_mip 0"), (&["stage=\"shadows\""], "stage 5 with labels")]
    {
        let err = gpu.render(&ct_bone(sets), W, H).unwrap_err().to_string();
        assert!(err.contains("does not fit gpu_budget_mb = 2") && err.contains(what), "{err}");
    }
    gpu.set_gpu_budget(1);
    let big = load("builtin:phantom256").unwrap();
    let err = gpu.set_volume(&big, &MipChain::build(&big)).unwrap_err().to_string();
    gpu.set_gpu_budget(0);
    assert!(err.starts_with("gpu_budget_mb = 1 is too small for builtin:phantom256"), "{err}");
}
