//! SPEC §8 on every stage and mode: the faithful mode stays bit-identical to
//! naive with a crop box, clip planes, a label table and gradient opacity,
//! the GPU matches the CPU reference, and cutting changes the image where
//! it should (a hidden label, a plane that keeps nothing).

mod common;

use std::sync::Arc;

use common::{data, gpu, render_gpu, scalar_volume};
use glam::Vec3;
use volwb::cut::labels::LabelVolume;
use volwb::cut::{ClipPlane, Crop, Labels};
use volwb::metrics::psnr_rgb;
use volwb::params::{Camera, Classification, Mode, RenderParams, Skipping, Stage, Transfer};
use volwb::reference;
use volwb::volume::Volume;
use volwb::volume::mips::MipChain;

const W: u32 = 80;
const H: u32 = 64;

/// A scalar volume with four labels: octants of x and y, 0 where z is low.
fn labelled_volume() -> Volume {
    let dims = [24, 20, 28];
    let mut volume = scalar_volume(dims, 11);
    let mut values = Vec::new();
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let l = if z < 6 { 0 } else { 1 + (x * 2 / dims[0]) + 2 * (y * 2 / dims[1]) };
                values.push(l as f32);
            }
        }
    }
    let labels = Volume::scalar(dims, values, "labels");
    volume.labels = Some(Arc::new(LabelVolume::new(&labels, &volume).unwrap()));
    volume
}

fn cut_params(stage: Stage) -> RenderParams {
    RenderParams {
        stage,
        steps: 96,
        shadow_steps: 10,
        shadow_mip: 1,
        density: 60.0,
        camera: Camera { yaw_deg: 35.0, pitch_deg: 25.0, distance: 2.2, fov_y_deg: 60.0, ..Camera::default() },
        iso_value: Some(600.0),
        transfer: Transfer {
            range: Some([-1000.0, 3000.0]),
            opacity: vec![[0.0, 0.0], [0.25, 0.0], [0.5, 0.6], [1.0, 0.9]],
            color: vec![[0.0, 0.9, 0.5, 0.3], [1.0, 1.0, 1.0, 0.9]],
            gradient_opacity: Some(vec![[0.0, 0.1], [0.05, 1.0]]),
        },
        crop: Crop { min: Vec3::new(0.1, 0.0, 0.2), max: Vec3::new(0.95, 0.8, 1.0) },
        clip: vec![
            ClipPlane { normal: Vec3::new(1.0, 0.4, 0.2), offset: 0.3 },
            ClipPlane { normal: Vec3::new(0.0, -1.0, 1.0), offset: 0.6 },
        ],
        labels: Labels { mix: 0.6, hidden: vec![2], colors: vec![(3, [1.0, 0.1, 0.4])], opacity: vec![(4, 0.4)], ..Labels::default() },
        ..RenderParams::default()
    }
}

/// Share of pixels whose channels are all within 8 levels (the iso rule).
fn share_within_8(a: &image::RgbaImage, b: &image::RgbaImage) -> f64 {
    let close = a.pixels().zip(b.pixels()).filter(|(p, q)| (0..3).all(|c| p.0[c].abs_diff(q.0[c]) <= 8)).count();
    close as f64 / (a.width() * a.height()) as f64
}

#[test]
fn every_stage_faithful_equals_naive_and_the_gpu_matches_the_reference() {
    let volume = labelled_volume();
    let mips = MipChain::build(&volume);
    for stage in Stage::ALL {
        for shading in [false, true] {
            if shading && !stage.composites() {
                continue;
            }
            let params = RenderParams { shading, ..cut_params(stage) };
            let naive = render_gpu(&volume, &mips, &RenderParams { mode: Mode::Naive, ..params.clone() }, W, H);
            let faithful = render_gpu(&volume, &mips, &RenderParams { mode: Mode::Faithful, ..params.clone() }, W, H);
            assert!(
                naive == faithful,
                "{} shading {shading}: faithful differs from naive ({:.1} dB)",
                stage.name(),
                psnr_rgb(&naive, &faithful)
            );
            let cpu = reference::render(&volume, &mips, &params, W, H);
            if std::env::var_os("VOLWB_SAVE_CUT").is_some() {
                cpu.save(format!("/tmp/cut-{}-{shading}.png", stage.name())).unwrap();
            }
            let background = (params.background * 255.0).round();
            let shown = cpu.pixels().filter(|p| (0..3).any(|c| p.0[c] as f32 != background[c])).count();
            // MinIP picks the lowest values, which this TF leaves transparent.
            assert!(stage == Stage::Minip || shown > (W * H / 16) as usize, "{}: only {shown} pixels show the volume", stage.name());
            let db = psnr_rgb(&faithful, &cpu);
            eprintln!("{:<10} shading {shading:<5}: GPU vs reference {db:.1} dB", stage.name());
            if stage == Stage::Iso {
                assert!(db >= 30.0 && share_within_8(&faithful, &cpu) >= 0.99, "iso: {db:.1} dB");
            } else {
                assert!(db >= 45.0, "{} shading {shading}: {db:.1} dB", stage.name());
            }
        }
    }
}

#[test]
fn cutting_changes_what_it_should() {
    let volume = labelled_volume();
    let mips = MipChain::build(&volume);
    let base = RenderParams { labels: Labels::default(), clip: Vec::new(), crop: Crop::default(), ..cut_params(Stage::Composite) };
    let whole = reference::render(&volume, &mips, &base, W, H);
    // A plane that keeps nothing of the box shows the background alone.
    let nothing = RenderParams { clip: vec![ClipPlane { normal: Vec3::X, offset: -5.0 }], ..base.clone() };
    let empty = render_gpu(&volume, &mips, &nothing, W, H);
    let bg = (base.background * 255.0).round();
    assert!(empty.pixels().all(|p| (0..3).all(|c| p.0[c] as f32 == bg[c])), "a plane beyond the box keeps nothing");
    // Hiding every label (and label 0 with only) empties the image too.
    let hidden = RenderParams { labels: Labels { only: true, hidden: vec![1, 2, 3, 4], ..Labels::default() }, ..base.clone() };
    assert_eq!(render_gpu(&volume, &mips, &hidden, W, H), empty);
    assert_eq!(reference::render(&volume, &mips, &hidden, W, H), empty);
    // One hidden label changes the picture; the crop box does too.
    let one = RenderParams { labels: Labels { hidden: vec![3], ..Labels::default() }, ..base.clone() };
    assert!(psnr_rgb(&render_gpu(&volume, &mips, &one, W, H), &whole) < 40.0);
    let cropped = RenderParams { crop: Crop { min: Vec3::ZERO, max: Vec3::new(0.5, 1.0, 1.0) }, ..base.clone() };
    assert!(psnr_rgb(&render_gpu(&volume, &mips, &cropped, W, H), &whole) < 40.0);
    // A mix of 0 and factors of 1 leave the unlabelled image as it was.
    let unlabelled = Volume { labels: None, ..volume.clone() };
    let plain = reference::render(&unlabelled, &mips, &base, W, H);
    let neutral = RenderParams { labels: Labels { mix: 0.0, ..Labels::default() }, ..base.clone() };
    assert!(psnr_rgb(&render_gpu(&volume, &mips, &neutral, W, H), &plain) >= 45.0);
    assert!(psnr_rgb(&whole, &plain) < 40.0, "the default mix of 1 colours the labels");
}

#[test]
fn mip_without_candidates_is_the_background_and_hidden_labels_are_skipped() {
    let volume = labelled_volume();
    let mips = MipChain::build(&volume);
    let base = RenderParams { clip: Vec::new(), crop: Crop::default(), ..cut_params(Stage::Mip) };
    for mode in [Mode::Naive, Mode::Faithful] {
        let all_hidden =
            RenderParams { mode, labels: Labels { only: true, hidden: vec![1, 2, 3, 4], ..Labels::default() }, ..base.clone() };
        let gpu = render_gpu(&volume, &mips, &all_hidden, W, H);
        let bg = (base.background * 255.0).round();
        assert!(gpu.pixels().all(|p| (0..3).all(|c| p.0[c] as f32 == bg[c])), "{mode:?}: no candidate shows the background");
    }
}

/// headsq with its label volume (0 none; 1, 2 bone; 3 a ball; 12 a slab) and
/// the bone TF of `tests/conformance/cut`.
fn labelled_headsq() -> (Volume, RenderParams) {
    use volwb::volume::load::load_file;
    let mut volume = load_file(&data("scalar/headsq/quarter.nhdr")).unwrap();
    let labels = load_file(&data("scalar/headsq_labels.nii.gz")).unwrap();
    volume.labels = Some(Arc::new(LabelVolume::new(&labels, &volume).unwrap()));
    let params = RenderParams {
        stage: Stage::Composite,
        steps: 128,
        density: 40.0,
        shadow_steps: 8,
        camera: Camera { yaw_deg: 30.0, pitch_deg: 25.0, distance: 2.2, fov_y_deg: 60.0, ..Camera::default() },
        transfer: Transfer {
            range: Some([0.0, 3000.0]),
            opacity: vec![[0.0, 0.0], [0.3, 0.0], [0.4, 0.3], [0.55, 0.05], [0.7, 0.8], [1.0, 0.95]],
            color: vec![[0.0, 0.6, 0.2, 0.1], [0.35, 0.9, 0.5, 0.35], [0.6, 1.0, 0.95, 0.85], [1.0, 1.0, 1.0, 1.0]],
            gradient_opacity: None,
        },
        ..RenderParams::default()
    };
    (volume, params)
}

/// Hidden labels empty the cells where only their samples can be seen, and a
/// gradient-opacity curve of 0 below some g the cells flatter than that
/// (issue 23): faithful stays bit-identical to naive with either, with both
/// kinds of skipping, in each stage that composites, on one renderer whose
/// label table and curve change between frames.
#[test]
fn label_and_gradient_skipping_on_headsq_stays_bit_identical() {
    let (volume, base) = labelled_headsq();
    let mips = MipChain::build(&volume);
    let hidden = Labels { hidden: vec![1, 2, 3], ..Labels::default() };
    let gradient = Some(vec![[0.0, 0.0], [0.04, 0.0], [0.08, 1.0]]);
    let cases = [
        ("labels 1, 2, 3 hidden", hidden.clone(), None),
        ("labels 1, 2 hidden, only", Labels { only: true, hidden: vec![1, 2], ..Labels::default() }, None),
        ("gradient 0 below g = 0.04", Labels::default(), gradient.clone()),
        ("both", hidden, gradient),
    ];
    let mut gpu = gpu();
    gpu.set_volume(&volume, &mips).expect("upload");
    let shown = gpu.render(&base, W, H).expect("render");
    for (name, labels, gradient_opacity) in cases {
        for (stage, shading, classification) in [
            (Stage::Composite, false, Classification::Post),
            (Stage::Composite, true, Classification::Post),
            (Stage::Average, false, Classification::Post),
            (Stage::Shadows, false, Classification::Post),
            (Stage::Composite, false, Classification::Preintegrated),
        ] {
            let params = RenderParams {
                stage,
                shading,
                classification,
                labels: labels.clone(),
                transfer: Transfer { gradient_opacity: gradient_opacity.clone(), ..base.transfer.clone() },
                ..base.clone()
            };
            let naive = gpu.render(&RenderParams { mode: Mode::Naive, ..params.clone() }, W, H).expect("render");
            for skipping in [Skipping::Range, Skipping::Cells, Skipping::Both] {
                let mut faithful = RenderParams { mode: Mode::Faithful, ..params.clone() };
                faithful.accel.skipping = skipping;
                let image = gpu.render(&faithful, W, H).expect("render");
                assert!(
                    image == naive,
                    "{name}, {} shading {shading} {classification:?}, skipping {skipping:?}: faithful differs from naive ({:.1} dB)",
                    stage.name(),
                    psnr_rgb(&naive, &image)
                );
            }
            if stage == Stage::Composite && !shading && classification == Classification::Post {
                assert!(psnr_rgb(&naive, &shown) < 40.0, "{name}: the cut changes the picture");
            }
        }
    }
}

/// The label-aware ranges empty cells on headsq that the label-blind test
/// keeps: cells on a hidden bone's surface whose shown voxels sit within a
/// voxel of dark texels only.
#[test]
fn label_aware_ranges_empty_more_of_headsq_than_hidden_labels_alone() {
    use volwb::cut::labels::LabelTable;
    use volwb::volume::prepared::{SkipData, SkipKind};
    use volwb::volume::scalar_skip::{GradientLookup, TfLookup};
    let (volume, params) = labelled_headsq();
    let mips = MipChain::build(&volume);
    let skip = SkipData::build(&volume, &mips);
    let SkipKind::Scalar(ranges) = &skip.kind else { panic!("a scalar volume") };
    let tf = &params.transfer;
    let alpha: Vec<f32> = (0..1024).map(|i| tf.alpha_at(i as f32 / 1023.0)).collect();
    let occupancy = ranges.occupancy(&TfLookup { alpha: &alpha, range: [0.0, 3000.0], storage_step: 0.05 });
    let labels = volume.labels.as_deref().unwrap();
    let label_ranges = labels.cells.value_ranges(
        &labels.values,
        &volume.scalar_data().unwrap().values,
        labels.dims,
        LabelVolume::CELL,
        &ranges.macrocells.ranges,
    );
    let table = LabelTable::new(&Labels { hidden: vec![1, 2, 3], ..Labels::default() }, labels.max_label());
    let count = |cells: &[bool]| cells.iter().zip(&occupancy.macrocells).filter(|(a, b)| **a && **b).count();
    let blind = count(&labels.cells.visible(&table));
    let aware = count(&labels.cells.occupancy(&occupancy.visible_ranges(&label_ranges), &table));
    let all = count(&vec![true; occupancy.macrocells.len()]);
    eprintln!("headsq, labels 1, 2, 3 hidden: {all} cells the TF shows, {blind} with a shown label, {aware} label-aware");
    assert!(aware < blind && blind <= all, "{aware} {blind} {all}");
    // The curve of the GPU test above, 0 below g = 0.04, empties cells too.
    let curve = Transfer { gradient_opacity: Some(vec![[0.0, 0.0], [0.04, 0.0], [0.08, 1.0]]), ..tf.clone() };
    let factor: Vec<f32> = (0..1024).map(|i| curve.gradient_factor_at(i as f32 / 1023.0)).collect();
    let lookup = GradientLookup { factor: &factor, range: [0.0, 3000.0], storage_step: 0.05 };
    let flat = count(&ranges.gradient_empty(&lookup).iter().map(|e| !e).collect::<Vec<_>>());
    eprintln!("headsq, gradient opacity 0 below g = 0.04: {flat} of {all} cells stay");
    assert!(flat < all, "{flat} {all}");
}
