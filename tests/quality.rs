//! SPEC §9: pre-integrated classification and jittered accumulation. The GPU
//! matches the CPU reference (which integrates the TF exactly), faithful stays
//! bit-identical to naive, both come closer to a many-step reference than
//! post-classification at the same steps, accumulation converges with K, and
//! a TF edit rebuilds the integral table.

mod common;

use common::{render_gpu, scalar_volume};
use volwb::accumulate::accumulate;
use volwb::cut::Crop;
use volwb::metrics::psnr_rgb;
use volwb::params::{Accel, Camera, Classification, Mode, RenderParams, Skipping, Stage, Transfer};
use volwb::reference;
use volwb::volume::mips::MipChain;

const W: u32 = 72;
const H: u32 = 56;

/// A sharp TF (a narrow opacity peak), where post-classification aliases.
fn sharp(stage: Stage) -> RenderParams {
    RenderParams {
        stage,
        mode: Mode::Faithful,
        steps: 48,
        shadow_steps: 8,
        shadow_mip: 1,
        density: 60.0,
        camera: Camera { yaw_deg: 25.0, pitch_deg: 20.0, distance: 2.2, fov_y_deg: 60.0, ..Camera::default() },
        transfer: Transfer {
            range: Some([-1000.0, 3000.0]),
            opacity: vec![[0.0, 0.0], [0.55, 0.0], [0.56, 0.9], [0.57, 0.0]],
            color: vec![[0.0, 0.9, 0.4, 0.2], [0.56, 1.0, 0.9, 0.6], [1.0, 0.3, 0.5, 1.0]],
            gradient_opacity: None,
        },
        ..RenderParams::default()
    }
}

#[test]
fn preintegration_on_the_gpu_matches_the_reference_and_faithful_equals_naive() {
    let volume = scalar_volume([28, 24, 32], 5);
    let mips = MipChain::build(&volume);
    for (stage, shading) in
        [(Stage::Average, false), (Stage::Composite, false), (Stage::Composite, true), (Stage::Shadows, false), (Stage::Shadows, true)]
    {
        let params = RenderParams { shading, classification: Classification::Preintegrated, ..sharp(stage) };
        let faithful = render_gpu(&volume, &mips, &params, W, H);
        let naive = render_gpu(&volume, &mips, &RenderParams { mode: Mode::Naive, ..params.clone() }, W, H);
        assert!(faithful == naive, "{} shading {shading}: faithful differs from naive", stage.name());
        let cpu = reference::render(&volume, &mips, &params, W, H);
        let db = psnr_rgb(&faithful, &cpu);
        eprintln!("{:<10} shading {shading:<5}: pre-integrated GPU vs reference {db:.1} dB", stage.name());
        assert!(db >= 45.0, "{} shading {shading}: {db:.1} dB", stage.name());
        let post = reference::render(&volume, &mips, &RenderParams { classification: Classification::Post, ..params.clone() }, W, H);
        // Stage 3's emission sum is linear in A: the segments' means move it little.
        let bar = if stage == Stage::Average { 100.0 } else { 45.0 };
        assert!(psnr_rgb(&post, &cpu) < bar, "{}: pre-integration changed nothing", stage.name());
    }
}

#[test]
fn preintegrated_skipping_is_lossless_with_jitter_and_a_crop() {
    // Long segments (few steps) that reach past the crop box and across
    // empty cells: faithful's range and cell skipping (skipping.wgsl's
    // next_segment) leave every byte as naive's, and the segments stay
    // inside the ray's interval as the reference keeps them.
    let volume = scalar_volume([40, 36, 44], 11);
    let mips = MipChain::build(&volume);
    let crop = Crop { min: glam::Vec3::new(0.1, 0.2, 0.05), max: glam::Vec3::new(0.9, 0.85, 0.95) };
    // The sharp peak, and a ramp under which every occupied cell shows.
    let ramp = vec![[0.0, 0.0], [0.5, 0.0], [0.6, 0.5], [1.0, 0.8]];
    let cases = [(Stage::Composite, 12, false), (Stage::Composite, 40, false), (Stage::Average, 20, false), (Stage::Shadows, 16, false)];
    let ramps = [(Stage::Composite, 12, true), (Stage::Composite, 32, true), (Stage::Average, 20, true)];
    for (stage, steps, broad) in cases.into_iter().chain(ramps) {
        let mut base = RenderParams { steps, crop, classification: Classification::Preintegrated, ..sharp(stage) };
        if broad {
            base.transfer.opacity = ramp.clone();
            base.density = 8.0;
        }
        for (frame, jitter) in [(0, false), (3, true)] {
            let accel = Accel { jitter, jitter_frame: frame, ..Default::default() };
            let naive = render_gpu(&volume, &mips, &RenderParams { mode: Mode::Naive, accel: accel.clone(), ..base.clone() }, W, H);
            for (skipping, cell) in [(Skipping::Range, 4), (Skipping::Cells, 4), (Skipping::Both, 8), (Skipping::Both, 16)] {
                let accel = Accel { skipping, macrocell_size: cell, ..accel.clone() };
                let faithful = render_gpu(&volume, &mips, &RenderParams { accel, ..base.clone() }, W, H);
                assert!(
                    faithful == naive,
                    "{} {steps} steps, jitter {jitter}, {skipping:?} {cell}: faithful differs from naive",
                    stage.name()
                );
            }
            let cpu = reference::render(&volume, &mips, &RenderParams { accel, ..base.clone() }, W, H);
            let db = psnr_rgb(&naive, &cpu);
            assert!(db >= 45.0, "{} {steps} steps, jitter {jitter}: GPU vs reference {db:.1} dB", stage.name());
        }
    }
}

#[test]
fn preintegration_and_accumulation_come_closer_to_many_steps() {
    let volume = scalar_volume([28, 24, 32], 5);
    let mips = MipChain::build(&volume);
    let base = sharp(Stage::Composite);
    let reference = reference::render(&volume, &mips, &RenderParams { steps: 1536, ..base.clone() }, W, H);
    let post = psnr_rgb(&reference::render(&volume, &mips, &base, W, H), &reference);
    let pre_params = RenderParams { classification: Classification::Preintegrated, ..base.clone() };
    let pre = psnr_rgb(&reference::render(&volume, &mips, &pre_params, W, H), &reference);
    eprintln!("48 steps: post {post:.1} dB, pre-integrated {pre:.1} dB");
    assert!(pre > post + 3.0, "pre-integrated {pre:.1} dB, post {post:.1} dB");
    // Jittered accumulation converges as K grows.
    let mut last = 0.0;
    for k in [1, 4, 16] {
        let params = RenderParams { accumulate: k, accel: volwb::params::Accel { jitter: true, ..Default::default() }, ..base.clone() };
        let image = accumulate(&params, |p| Ok::<_, ()>(reference::render(&volume, &mips, p, W, H))).unwrap();
        let db = psnr_rgb(&image, &reference);
        eprintln!("jitter, accumulate {k:>2}: {db:.1} dB");
        assert!(db > last, "accumulate {k}: {db:.1} dB, not above {last:.1} dB");
        last = db;
    }
    assert!(last > post, "16 jittered frames {last:.1} dB against one unjittered {post:.1} dB");
}

#[test]
fn the_gpu_accumulates_as_the_reference_does_and_a_tf_edit_rebuilds_the_table() {
    let volume = scalar_volume([28, 24, 32], 5);
    let mips = MipChain::build(&volume);
    let params =
        RenderParams { accumulate: 8, accel: volwb::params::Accel { jitter: true, ..Default::default() }, ..sharp(Stage::Composite) };
    let gpu = accumulate(&params, |p| Ok::<_, ()>(render_gpu(&volume, &mips, p, W, H))).unwrap();
    let cpu = accumulate(&params, |p| Ok::<_, ()>(reference::render(&volume, &mips, p, W, H))).unwrap();
    let db = psnr_rgb(&gpu, &cpu);
    assert!(db >= 45.0, "accumulated GPU vs reference {db:.1} dB");
    // The same renderer, pre-integrated, before and after a TF edit.
    let pre = RenderParams { classification: Classification::Preintegrated, ..sharp(Stage::Composite) };
    let before = render_gpu(&volume, &mips, &pre, W, H);
    let mut edited = pre.clone();
    edited.transfer.opacity[2] = [0.56, 0.3];
    let after = render_gpu(&volume, &mips, &edited, W, H);
    assert!(psnr_rgb(&after, &reference::render(&volume, &mips, &edited, W, H)) >= 45.0);
    assert!(psnr_rgb(&before, &after) < 45.0, "the edit shows");
}

/// The blue-noise mask is made when a frame first asks for jitter: a
/// renderer that drew unjittered frames first draws the jittered one as a
/// fresh one does, as the reference does.
#[test]
fn jitter_after_unjittered_frames_reads_the_mask() {
    let volume = scalar_volume([28, 24, 32], 5);
    let mips = MipChain::build(&volume);
    let plain = sharp(Stage::Composite);
    let jittered = RenderParams { accel: volwb::params::Accel { jitter: true, jitter_seed: 7, ..Default::default() }, ..plain.clone() };
    let mut renderer = common::gpu();
    renderer.set_volume(&volume, &mips).expect("upload");
    let unjittered = renderer.render(&plain, W, H).expect("render");
    let after = renderer.render(&jittered, W, H).expect("render");
    drop(renderer); // it holds the tests' one GPU
    assert_eq!(after, render_gpu(&volume, &mips, &jittered, W, H), "as a fresh renderer draws it");
    assert!(psnr_rgb(&after, &reference::render(&volume, &mips, &jittered, W, H)) >= 45.0);
    assert!(after != unjittered, "the jitter shows");
}
