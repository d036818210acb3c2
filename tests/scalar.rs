//! Scalar volumes with transfer functions (SPEC §6) on the GPU: against the
//! CPU reference, faithful against naive for many TFs (the skipping grids
//! follow the TF), and TF edits on a loaded volume.

mod common;

use common::{data, render_gpu, scalar_volume};
use volwb::metrics::{max_abs_diff_rgb, psnr_rgb};
use volwb::params::{Mode, RenderParams, Skipping, Stage, Transfer};
use volwb::reference;
use volwb::volume::mips::MipChain;
use volwb::volume::{ScalarData, ScalarValues, Volume, VoxelData, load};

/// SPEC §6: a GPU may normalise values to 16 bits and use a TF table, within 40 dB.
const MIN_PSNR_DB: f64 = 40.0;
const W: u32 = 80;
const H: u32 = 64;

/// TFs that exercise the skipping: a ramp, a narrow spike, a window much
/// narrower than the data, one that hides the top of the range, a constant.
fn transfers() -> Vec<(&'static str, Transfer)> {
    vec![
        ("ramp", Transfer::default()),
        (
            "spike",
            Transfer {
                range: Some([-1000.0, 3000.0]),
                opacity: vec![[0.0, 0.0], [0.49, 0.0], [0.5, 0.8], [0.51, 0.0]],
                color: vec![[0.0, 1.0, 0.5, 0.2]],
                gradient_opacity: None,
            },
        ),
        (
            "window",
            Transfer {
                range: Some([900.0, 1100.0]),
                opacity: vec![[0.0, 0.0], [0.5, 0.6], [1.0, 0.1]],
                color: vec![[0.0, 0.2, 0.3, 1.0], [1.0, 1.0, 0.9, 0.3]],
                gradient_opacity: None,
            },
        ),
        ("top hidden", Transfer { range: None, opacity: vec![[0.0, 0.0], [0.3, 0.5], [0.6, 0.0]], ..Transfer::default() }),
        (
            "constant",
            Transfer { range: Some([0.0, 1.0]), opacity: vec![[0.5, 0.05]], color: vec![[0.0, 0.9, 0.9, 0.9]], ..Transfer::default() },
        ),
    ]
}

fn base(stage: Stage) -> RenderParams {
    let mut p = RenderParams { stage, shadow_mip: 1, steps: 96, density: 30.0, ..RenderParams::default() };
    p.camera.yaw_deg = 35.0;
    p.camera.pitch_deg = 20.0;
    p
}

#[test]
fn gpu_matches_the_reference_for_every_stage_and_tf() {
    let volume = scalar_volume([24, 18, 30], 3);
    let mips = MipChain::build(&volume);
    for (name, transfer) in transfers() {
        for stage in Stage::ALL {
            let p = RenderParams { transfer: transfer.clone(), iso_value: Some(1200.0), ..base(stage) };
            let gpu = render_gpu(&volume, &mips, &p, W, H);
            let cpu = reference::render(&volume, &mips, &p, W, H);
            let psnr = psnr_rgb(&gpu, &cpu);
            // The isosurface flips whole pixels where a ray grazes it (see tests/conformance/README.md).
            let bar = if stage == Stage::Iso { 30.0 } else { MIN_PSNR_DB };
            assert!(psnr >= bar, "{name} {}: GPU vs reference {psnr:.1} dB", stage.name());
        }
    }
}

#[test]
fn shading_matches_the_reference() {
    let volume = scalar_volume([24, 18, 30], 4);
    let mips = MipChain::build(&volume);
    let (_, transfer) = &transfers()[2];
    for stage in [Stage::Composite, Stage::Shadows] {
        let p = RenderParams { transfer: transfer.clone(), shading: true, ..base(stage) };
        let psnr = psnr_rgb(&render_gpu(&volume, &mips, &p, W, H), &reference::render(&volume, &mips, &p, W, H));
        assert!(psnr >= MIN_PSNR_DB, "{}: {psnr:.1} dB", stage.name());
    }
}

/// The skipping grids of a scalar volume follow the TF: faithful stays
/// bit-identical to naive for every TF, skipping variant and cell size,
/// shaded or not, on one loaded volume whose TF changes between frames.
#[test]
fn faithful_is_identical_to_naive_for_any_tf() {
    let volumes = [scalar_volume([24, 18, 30], 5), load::load_file(&data("scalar/stent_64x64x128_uint8.raw")).unwrap()];
    for volume in &volumes {
        let mips = MipChain::build(volume);
        let mut gpu = common::gpu();
        gpu.set_volume(volume, &mips).unwrap();
        for (name, transfer) in transfers() {
            for stage in [Stage::Average, Stage::Composite, Stage::Shadows, Stage::Mip, Stage::Minip, Stage::Iso] {
                for (skipping, cell, shading) in [(Skipping::Range, 4, false), (Skipping::Both, 8, true), (Skipping::Cells, 16, false)] {
                    let mut p = RenderParams { transfer: transfer.clone(), shading, iso_value: Some(150.0), ..base(stage) };
                    p.accel.skipping = skipping;
                    p.accel.macrocell_size = cell;
                    let naive = gpu.render(&RenderParams { mode: Mode::Naive, ..p.clone() }, W, H).unwrap();
                    let faithful = gpu.render(&RenderParams { mode: Mode::Faithful, ..p.clone() }, W, H).unwrap();
                    let max = max_abs_diff_rgb(&naive, &faithful);
                    assert_eq!(
                        max,
                        0,
                        "{} {name} {} {skipping:?}/{cell} shading {shading}: faithful differs from naive",
                        volume.source,
                        stage.name()
                    );
                }
            }
        }
    }
}

/// Lighting that brightens a sample past 1 (ambient + diffuse + specular = 4):
/// the lossless termination bounds what the rest of a ray can add by that
/// brightness, so faithful stays identical to naive.
#[test]
fn faithful_is_identical_to_naive_with_bright_lighting() {
    let volume = scalar_volume([24, 18, 30], 7);
    let mips = MipChain::build(&volume);
    let mut gpu = common::gpu();
    gpu.set_volume(&volume, &mips).unwrap();
    let transfer = Transfer { range: Some([900.0, 1100.0]), opacity: vec![[0.0, 0.0], [0.3, 0.9], [1.0, 1.0]], ..Transfer::default() };
    for stage in [Stage::Composite, Stage::Shadows] {
        for density in [30.0, 200.0] {
            let mut p = RenderParams { transfer: transfer.clone(), shading: true, density, ..base(stage) };
            p.lighting.ambient = 0.5;
            p.lighting.diffuse = 1.5;
            p.lighting.specular = 2.0;
            p.lighting.shininess = 4.0;
            let naive = gpu.render(&RenderParams { mode: Mode::Naive, ..p.clone() }, W, H).unwrap();
            let faithful = gpu.render(&RenderParams { mode: Mode::Faithful, ..p.clone() }, W, H).unwrap();
            assert_eq!(max_abs_diff_rgb(&naive, &faithful), 0, "{} density {density}: faithful differs from naive", stage.name());
        }
    }
}

/// A TF edit on a loaded volume gives the image a fresh upload gives (no
/// stale table, grids, light reach or light volume).
#[test]
fn tf_edits_rebuild_everything_that_follows_the_tf() {
    let volume = scalar_volume([24, 18, 30], 6);
    let mips = MipChain::build(&volume);
    let all = transfers();
    for mode in [Mode::Faithful, Mode::Fast] {
        let mut gpu = common::gpu();
        gpu.set_volume(&volume, &mips).unwrap();
        for (name, transfer) in &all {
            let p = RenderParams { transfer: transfer.clone(), mode, ..base(Stage::Shadows) };
            let edited = gpu.render(&p, W, H).unwrap();
            gpu.set_volume(&volume, &mips).unwrap();
            let fresh = gpu.render(&p, W, H).unwrap();
            assert_eq!(max_abs_diff_rgb(&edited, &fresh), 0, "{name} {}: a TF edit left something stale", mode.name());
            assert!(gpu.transfer_build_ms().is_some());
        }
    }
}

/// The fast mode's light volume follows the TF and stays close to naive.
#[test]
fn fast_mode_stays_close_to_naive() {
    let volume = scalar_volume([32, 32, 32], 8);
    let mips = MipChain::build(&volume);
    let mut gpu = common::gpu();
    gpu.set_volume(&volume, &mips).unwrap();
    for (name, transfer) in transfers().into_iter().take(3) {
        let p = RenderParams { transfer, ..base(Stage::Shadows) };
        let naive = gpu.render(&RenderParams { mode: Mode::Naive, ..p.clone() }, W, H).unwrap();
        let fast = gpu.render(&RenderParams { mode: Mode::Fast, ..p }, W, H).unwrap();
        let psnr = psnr_rgb(&naive, &fast);
        assert!(psnr >= 45.0, "{name}: fast vs naive {psnr:.1} dB");
    }
}

/// The default TF range is the volume's min and max (SPEC §6); a flat volume gets [min, min + 1],
/// so all of it is at x = 0. With a TF that is opaque there the flat volume shows, on the GPU as
/// on the CPU, with the colour SPEC §3 gives a uniform medium.
#[test]
fn default_range_and_flat_volumes() {
    let flat = Volume::scalar([4, 4, 4], vec![7.0; 64], "flat");
    let mips = MipChain::build(&flat);
    let transfer = Transfer {
        range: None,
        opacity: vec![[0.0, 0.05], [1.0, 1.0]],
        color: vec![[0.0, 0.9, 0.3, 0.1], [1.0, 1.0, 1.0, 1.0]],
        ..Transfer::default()
    };
    assert_eq!(transfer.effective_range([7.0, 7.0]), [7.0, 8.0]);
    let p = RenderParams { stage: Stage::Composite, transfer, ..RenderParams::default() };
    let (gpu, cpu) = (render_gpu(&flat, &mips, &p, 16, 16), reference::render(&flat, &mips, &p, 16, 16));
    let psnr = psnr_rgb(&gpu, &cpu);
    assert!(psnr >= MIN_PSNR_DB, "flat volume: {psnr:.1} dB");
    assert!(max_abs_diff_rgb(&gpu, &cpu) <= 2, "flat volume: GPU against CPU");
    // Pixel (8, 8) by hand: the camera at (0, 0, 3), 90 degrees, so the ray is
    // (1/16, -1/16, -1) normalised and crosses z = 1 to z = -1: dt = 2 |(1/16, -1/16, -1)|.
    // A uniform medium of A = 0.05 and rgb (0.9, 0.3, 0.1): alpha = 1 - exp(-C A dt), over the
    // background in linear light, then gamma.
    let dt = 2.0 * (1.0f64 + 2.0 / 256.0).sqrt();
    let alpha = 1.0 - (-(p.density as f64) * 0.05 * dt).exp();
    let gamma = p.gamma as f64;
    let expected: Vec<u8> = [0.9, 0.3, 0.1]
        .iter()
        .zip(p.background.to_array())
        .map(|(&c, bg)| ((c * alpha + (1.0 - alpha) * (bg as f64).powf(gamma)).powf(1.0 / gamma) * 255.0).round() as u8)
        .collect();
    let bg: Vec<u8> = p.background.to_array().iter().map(|&c| (c as f64 * 255.0).round() as u8).collect();
    assert!(expected.iter().zip(&bg).any(|(e, b)| e.abs_diff(*b) > 40), "the flat volume is visible: {expected:?} against {bg:?}");
    for (name, image) in [("GPU", &gpu), ("CPU", &cpu)] {
        let centre = &image.get_pixel(8, 8).0[..3];
        assert!(centre.iter().zip(&expected).all(|(a, b)| a.abs_diff(*b) <= 1), "{name} pixel (8, 8): {centre:?} against {expected:?}");
        // The corner ray passes beside the box: the background, exactly.
        assert_eq!(&image.get_pixel(0, 0).0[..3], &bg[..], "{name} corner");
    }
}

/// SPEC §6's 40 dB where 16 bits over the data's range would not do: data
/// of 1000 to 1050 with outliers at +-1e6, seen through a TF window of that
/// 50 (16 bits over the range would leave it 2 steps: 37 dB), and data near 1e6
/// whose range is 2 (the TF position must not be taken from a data value
/// rebuilt in f32 there, whose step is 1/16). Float data is held as `R32Float`.
#[test]
fn narrow_windows_of_wide_or_far_off_data_match_the_reference() {
    let blobs = scalar_volume([20, 16, 24], 5);
    let values = &blobs.scalar_data().unwrap().values;
    let [lo, hi] = blobs.data_range().unwrap();
    let mut wide: Vec<f32> = values.iter().map(|v| 1000.0 + 50.0 * (v - lo) / (hi - lo)).collect();
    wide[0] = -1.0e6;
    *wide.last_mut().unwrap() = 1.0e6;
    let far: Vec<f32> = values.iter().map(|v| (1.0e6 + v as f64 * 5e-4) as f32).collect();
    let window = Transfer { range: Some([1000.0, 1050.0]), color: vec![[0.0, 1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 1.0]], ..Transfer::default() };
    let cases = [("wide", wide, window.clone(), 1030.0), ("far", far, Transfer::default(), 1.0e6 + 0.5)];
    for (name, values, transfer, iso) in cases {
        let volume = Volume::scalar(blobs.dims, values, name);
        assert!(!volume.scalar_data().unwrap().fits_16_bits, "{name}");
        let mips = MipChain::build(&volume);
        for stage in [Stage::Average, Stage::Composite, Stage::Mip, Stage::Iso] {
            let p = RenderParams { transfer: transfer.clone(), iso_value: Some(iso), ..base(stage) };
            let psnr = psnr_rgb(&render_gpu(&volume, &mips, &p, W, H), &reference::render(&volume, &mips, &p, W, H));
            eprintln!("{name} {}: {psnr:.1} dB", stage.name());
            let bar = if stage == Stage::Iso { 30.0 } else { MIN_PSNR_DB };
            assert!(psnr >= bar, "{name} {}: GPU vs reference {psnr:.1} dB", stage.name());
        }
    }
}

#[test]
fn whole_numbers_within_65535_fit_16_bits_and_others_do_not() {
    let fits = |values: Vec<f32>| Volume::scalar([values.len() as u32, 1, 1], values, "v").scalar_data().unwrap().fits_16_bits;
    assert!(fits(vec![-1024.0, 3071.0, 0.0]));
    assert!(fits(vec![0.0, 65535.0]));
    assert!(!fits(vec![0.0, 65536.0]), "a range above 65535");
    assert!(!fits(vec![0.0, 0.5]), "a fraction");
}

/// Issue 28: a volume held as u16 codes renders, on the GPU and in the CPU reference, byte for
/// byte as the same volume held as f32 (the upload encodes codes to the same R16 texels).
#[test]
fn codes_render_as_the_f32_form_does() {
    let compact = scalar_volume([24, 20, 28], 11);
    let values = compact.scalar_data().unwrap().values.to_vec();
    assert!(compact.scalar_data().unwrap().values.is_compact());
    let mut plain = compact.clone();
    plain.data = VoxelData::Scalar(ScalarData::as_given(ScalarValues::F32(values)));
    assert!(!plain.scalar_data().unwrap().values.is_compact());
    let (mc, mp) = (MipChain::build(&compact), MipChain::build(&plain));
    for stage in [Stage::Composite, Stage::Shadows, Stage::Mip, Stage::Iso] {
        let p = base(stage);
        let (a, b) = (render_gpu(&compact, &mc, &p, W, H), render_gpu(&plain, &mp, &p, W, H));
        assert!(a.as_raw() == b.as_raw(), "{stage:?}: the GPU images differ");
        let (a, b) = (reference::render(&compact, &mc, &p, W, H), reference::render(&plain, &mp, &p, W, H));
        assert!(a.as_raw() == b.as_raw(), "{stage:?}: the reference images differ");
    }
}
