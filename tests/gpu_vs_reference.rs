//! The wgpu renderer against the CPU reference: every stage, several volumes,
//! cameras inside and outside the box, non-cubic boxes. PSNR >= 40 dB each.

mod common;

use common::{data, random_volume, render_gpu};
use volwb::metrics::psnr_rgb;
use volwb::params::{RenderParams, Stage};
use volwb::reference;
use volwb::volume::mips::MipChain;
use volwb::volume::{Volume, load};

const MIN_PSNR_DB: f64 = 40.0;
/// Non-square on purpose.
const W: u32 = 96;
const H: u32 = 64;

fn check(name: &str, volume: &Volume, params: &RenderParams) -> f64 {
    let mips = MipChain::build(volume);
    let gpu = render_gpu(volume, &mips, params, W, H);
    let cpu = reference::render(volume, &mips, params, W, H);
    let psnr = psnr_rgb(&gpu, &cpu);
    eprintln!("{name} {}: GPU vs reference {psnr:.1} dB", params.stage.name());
    assert!(psnr >= MIN_PSNR_DB, "{name} {}: {psnr:.1} dB < {MIN_PSNR_DB} dB", params.stage.name());
    psnr
}

fn every_stage(name: &str, volume: &Volume, base: RenderParams) {
    for stage in Stage::ALL {
        check(name, volume, &RenderParams { stage, ..base.clone() });
    }
}

/// Presets for small volumes lower the shadow mip (SPEC §4).
fn small_volume_params() -> RenderParams {
    RenderParams { shadow_mip: 2, ..RenderParams::default() }
}

#[test]
fn builtin_house_every_stage() {
    let volume = load::load("builtin:house64").unwrap();
    every_stage("builtin:house64", &volume, small_volume_params());
}

#[test]
fn random_volume_every_stage() {
    let volume = random_volume([20, 14, 26], 7);
    let params = RenderParams {
        camera: volwb::params::Camera { yaw_deg: 30.0, pitch_deg: 20.0, ..Default::default() },
        shadow_mip: 1,
        ..RenderParams::default()
    };
    every_stage("random", &volume, params);
}

#[test]
fn course_house64_every_stage() {
    let volume = load::load_file(&data("house64")).unwrap();
    every_stage("house64", &volume, small_volume_params());
}

#[test]
fn camera_inside_the_box() {
    let volume = load::load_file(&data("house64")).unwrap();
    let camera = volwb::params::Camera { yaw_deg: 150.0, pitch_deg: -15.0, distance: 0.5, ..Default::default() };
    for stage in [Stage::Box, Stage::Composite, Stage::Shadows] {
        check("house64 inside", &volume, &RenderParams { stage, camera: camera.clone(), ..small_volume_params() });
    }
}

#[test]
fn non_cubic_box_and_spacing() {
    let volume = load::load_file(&data("house64_z32_64x64x32_rgba8.raw")).unwrap();
    assert_eq!(volume.box_half_extent(), glam::Vec3::new(1.0, 1.0, 0.5));
    let camera = volwb::params::Camera { yaw_deg: -30.0, pitch_deg: 35.0, ..Default::default() };
    every_stage("house64z32", &volume, RenderParams { camera, shadow_mip: 1, ..RenderParams::default() });

    // Anisotropic spacing stretches the box the same way on both renderers.
    let mut stretched = random_volume([16, 16, 16], 3);
    stretched.spacing = glam::Vec3::new(1.0, 2.0, 0.5);
    assert_eq!(stretched.box_half_extent(), glam::Vec3::new(0.5, 1.0, 0.25));
    check("random stretched", &stretched, &RenderParams { stage: Stage::Shadows, shadow_mip: 1, ..RenderParams::default() });
}

#[test]
fn reference_differs_between_stages() {
    // Guards against a comparison that passes because everything is background.
    let volume = load::load_file(&data("house64")).unwrap();
    let mips = MipChain::build(&volume);
    let images: Vec<_> =
        Stage::ALL.iter().map(|&stage| reference::render(&volume, &mips, &RenderParams { stage, ..small_volume_params() }, W, H)).collect();
    for i in 0..images.len() {
        for j in i + 1..images.len() {
            assert!(psnr_rgb(&images[i], &images[j]) < 35.0, "stages {i} and {j} render alike");
        }
    }
}

#[test]
fn volume_larger_than_the_device_limit_is_refused() {
    let ctx = volwb::render::GpuContext::new_headless_with(|d| d.required_limits.max_texture_dimension_3d = 32).unwrap();
    let mut renderer = volwb::render::OffscreenRenderer::new(ctx).unwrap();
    let small = random_volume([8, 8, 8], 1);
    renderer.set_volume(&small, &MipChain::build(&small)).unwrap();
    let big = random_volume([40, 8, 8], 2);
    let err = renderer.set_volume(&big, &MipChain::build(&big)).unwrap_err().to_string();
    assert!(err.contains("random[40, 8, 8]") && err.contains("32 per axis"), "{err}");
    // The previous volume is still there and renders.
    let image = renderer.render(&RenderParams { stage: Stage::Box, ..RenderParams::default() }, 8, 8).unwrap();
    assert_eq!(image.dimensions(), (8, 8));
}

/// The faithful mode's skipping and termination must not change the picture:
/// bit-identical to the naive GPU image (SPEC allows 60 dB; volwb promises
/// identical), for every skipping variant and cell size.
#[test]
fn faithful_is_identical_to_naive() {
    use volwb::params::{Mode, Skipping};
    let volumes = [load::load("builtin:house48").unwrap(), random_volume([20, 14, 26], 5), load::load_file(&data("house64")).unwrap()];
    for volume in &volumes {
        let mips = MipChain::build(volume);
        let mut gpu = common::gpu();
        gpu.set_volume(volume, &mips).unwrap();
        for stage in [Stage::Average, Stage::Composite, Stage::Shadows, Stage::Mip, Stage::Minip, Stage::Iso] {
            for (skipping, cell) in [(Skipping::Range, 8), (Skipping::Cells, 4), (Skipping::Both, 16), (Skipping::Range, 32)] {
                for jitter in [false, true] {
                    let mut p = RenderParams { stage, shadow_mip: 2, shading: cell == 16, iso_value: Some(0.3), ..RenderParams::default() };
                    p.camera.yaw_deg = 25.0;
                    p.camera.pitch_deg = 15.0;
                    p.accel.skipping = skipping;
                    p.accel.macrocell_size = cell;
                    p.accel.jitter = jitter;
                    let naive = gpu.render(&RenderParams { mode: Mode::Naive, ..p.clone() }, W, H).unwrap();
                    let faithful = gpu.render(&RenderParams { mode: Mode::Faithful, ..p.clone() }, W, H).unwrap();
                    let psnr = psnr_rgb(&naive, &faithful);
                    let max = volwb::metrics::max_abs_diff_rgb(&naive, &faithful);
                    assert!(
                        max == 0,
                        "{} {} {skipping:?}/{cell} jitter {jitter}: faithful differs from naive ({psnr:.1} dB, max {max})",
                        volume.source,
                        stage.name()
                    );
                }
            }
        }
    }
}

/// The lossless termination stops a ray only once every value the rest of it
/// could add rounds to the same byte, with a margin for float rounding: without
/// the margin this view from inside the house had one pixel a byte off.
#[test]
fn termination_keeps_a_view_from_inside_identical() {
    use volwb::params::{Mode, Skipping};
    let volume = load::load("builtin:house128").unwrap();
    let mips = MipChain::build(&volume);
    let mut gpu = common::gpu();
    gpu.set_volume(&volume, &mips).unwrap();
    let mut p = RenderParams { stage: Stage::Composite, steps: 300, ..RenderParams::default() };
    p.camera.yaw_deg = 72.95;
    p.camera.pitch_deg = -0.62;
    p.camera.distance = 0.5;
    p.accel.skipping = Skipping::Range;
    p.accel.macrocell_size = 8;
    let naive = gpu.render(&RenderParams { mode: Mode::Naive, ..p.clone() }, 160, 120).unwrap();
    let faithful = gpu.render(&RenderParams { mode: Mode::Faithful, ..p }, 160, 120).unwrap();
    assert_eq!(volwb::metrics::max_abs_diff_rgb(&naive, &faithful), 0, "faithful differs from naive");
}

/// Stage 5 past llvmpipe's loop budget (steps x (1 + shadow steps) > 65535)
/// runs as several passes: it still matches the reference, and faithful still
/// equals naive. In one pass lavapipe stopped the loops early and most pixels
/// showed the background.
#[test]
fn split_stage5_matches_the_reference() {
    use volwb::params::Mode;
    use volwb::render::segments::SegmentPlan;
    let volume = load::load("builtin:house24").unwrap();
    let mut p = RenderParams { stage: Stage::Shadows, steps: 700, shadow_steps: 120, shadow_mip: 1, ..RenderParams::default() };
    p.camera.yaw_deg = 30.0;
    p.camera.pitch_deg = 20.0;
    let plan = SegmentPlan::of(&p).expect("this frame is past the loop budget");
    assert!(plan.passes >= 2, "{plan:?}");
    for mode in [Mode::Naive, Mode::Faithful] {
        check(&format!("house24 split {}", mode.name()), &volume, &RenderParams { mode, ..p.clone() });
    }
    let mips = MipChain::build(&volume);
    let mut gpu = common::gpu();
    gpu.set_volume(&volume, &mips).unwrap();
    let naive = gpu.render(&RenderParams { mode: Mode::Naive, ..p.clone() }, W, H).unwrap();
    let faithful = gpu.render(&RenderParams { mode: Mode::Faithful, ..p }, W, H).unwrap();
    assert_eq!(volwb::metrics::max_abs_diff_rgb(&naive, &faithful), 0, "faithful differs from naive");
}

/// Jitter moves the samples the same way on both renderers.
#[test]
fn jittered_samples_match_the_reference() {
    let volume = load::load_file(&data("house64")).unwrap();
    let mut p = RenderParams { shadow_mip: 2, ..RenderParams::default() };
    p.accel.jitter = true;
    p.accel.jitter_seed = 7;
    for stage in [Stage::Average, Stage::Composite, Stage::Shadows] {
        check("house64 jitter", &volume, &RenderParams { stage, ..p.clone() });
    }
    // And it does change the picture.
    let mips = MipChain::build(&volume);
    let plain = reference::render(&volume, &mips, &RenderParams { stage: Stage::Composite, ..small_volume_params() }, W, H);
    let jittered = reference::render(&volume, &mips, &RenderParams { stage: Stage::Composite, ..p.clone() }, W, H);
    assert_ne!(plain, jittered);
}

/// The fast mode's light volume approximates the shadow rays; its PSNR against
/// naive is what the README states (>= 50 dB at the default 64^3 here).
#[test]
fn fast_mode_stays_close_to_naive() {
    use volwb::params::Mode;
    for volume in [load::load("builtin:house64").unwrap(), load::load_file(&data("house64")).unwrap()] {
        let mips = MipChain::build(&volume);
        let mut gpu = common::gpu();
        gpu.set_volume(&volume, &mips).unwrap();
        let p = RenderParams { stage: Stage::Shadows, shadow_mip: 2, ..RenderParams::default() };
        let naive = gpu.render(&RenderParams { mode: Mode::Naive, ..p.clone() }, W, H).unwrap();
        let fast = gpu.render(&RenderParams { mode: Mode::Fast, ..p.clone() }, W, H).unwrap();
        let psnr = psnr_rgb(&naive, &fast);
        eprintln!("{} fast vs naive: {psnr:.1} dB", volume.source);
        assert!((50.0..100.0).contains(&psnr), "{}: fast vs naive {psnr:.1} dB", volume.source);
        // Moving the light rebuilds the light volume.
        let moved = RenderParams { light_dir: glam::Vec3::new(-0.5, 0.8, 0.3), ..p.clone() };
        let naive_moved = gpu.render(&RenderParams { mode: Mode::Naive, ..moved.clone() }, W, H).unwrap();
        let fast_moved = gpu.render(&RenderParams { mode: Mode::Fast, ..moved }, W, H).unwrap();
        assert!(psnr_rgb(&naive_moved, &fast_moved) >= 50.0, "stale light volume after the light moved");
    }
}

/// The light reach clips shadow rays where they can only read 0: stage 5 stays
/// bit-identical to naive for lights along an axis, on a diagonal and from
/// below, on every shadow mip level.
#[test]
fn light_reach_keeps_stage5_identical_to_naive() {
    use volwb::params::Mode;
    let volumes = [load::load("builtin:house48").unwrap(), random_volume([20, 14, 26], 9)];
    for volume in &volumes {
        let mips = MipChain::build(volume);
        let mut gpu = common::gpu();
        gpu.set_volume(volume, &mips).unwrap();
        for light in [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.7, 0.7, 0.1], [-0.3, -0.8, 0.5]] {
            for shadow_mip in 0..mips.level_count().min(5) {
                let p = RenderParams {
                    stage: Stage::Shadows,
                    shadow_mip,
                    shadow_steps: 24,
                    light_dir: glam::Vec3::from(light),
                    ..RenderParams::default()
                };
                let naive = gpu.render(&RenderParams { mode: Mode::Naive, ..p.clone() }, W, H).unwrap();
                let faithful = gpu.render(&RenderParams { mode: Mode::Faithful, ..p.clone() }, W, H).unwrap();
                assert!(naive == faithful, "{} light {light:?} mip {shadow_mip}: {:.1} dB", volume.source, psnr_rgb(&naive, &faithful));
            }
        }
    }
}

/// The isosurface at iso values a sampler's rounding reaches: alphas of 254
/// and 255 at random, iso 1.0 and 0.999 (lavapipe's sampler returns an RGBA8
/// blend of them as 1, which once put a surface at 43 % of the pixels where
/// SPEC has none). The search checks such samples exactly.
#[test]
fn isosurface_near_an_rgba_volumes_top_alpha_matches_the_reference() {
    let mut next = common::splitmix64(1);
    let dims = [9, 7, 11];
    let voxels = (0..dims.iter().product::<u32>()).map(|_| [200, 120, 60, if next() % 5 < 3 { 255 } else { 254 }]).collect();
    let volume = Volume::new(dims, voxels, "alphas 254 and 255");
    let mips = MipChain::build(&volume);
    for iso in [1.0, 0.999, 0.9985] {
        let p = RenderParams { stage: Stage::Iso, iso_value: Some(iso), steps: 24, ..small_volume_params() };
        let gpu = render_gpu(&volume, &mips, &p, W, H);
        let cpu = reference::render(&volume, &mips, &p, W, H);
        let within = gpu.pixels().zip(cpu.pixels()).filter(|(a, b)| (0..3).all(|c| a[c].abs_diff(b[c]) <= 8)).count();
        let share = within as f64 / (W * H) as f64;
        let psnr = psnr_rgb(&gpu, &cpu);
        eprintln!("iso {iso}: {psnr:.1} dB, {:.1} % within 8", share * 100.0);
        assert!(psnr >= 30.0 && share >= 0.99, "iso {iso}: {psnr:.1} dB, {:.1} % of pixels within 8 levels", share * 100.0);
    }
}
