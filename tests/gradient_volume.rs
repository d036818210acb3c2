//! SPEC §8 gradient opacity reads one texture per primary sample: the
//! gradient volume holds level 0's stored value beside its half differences
//! (src/render/raymarch/textures.rs, `cs_gradient_volume`). Its value is
//! level 0's sample bit for bit, in 16-bit (`R16Unorm`) and float
//! (`R32Float`) level 0s alike, and the differences it holds, mended in the
//! outer half texel, keep sharp curves on the CPU reference.

mod common;

use common::{render_gpu, scalar_volume};
use volwb::metrics::psnr_rgb;
use volwb::params::{Camera, Mode, RenderParams, Stage, Transfer};
use volwb::reference;
use volwb::volume::Volume;
use volwb::volume::mips::MipChain;

const W: u32 = 72;
const H: u32 = 60;

/// `scalar_volume`'s whole values (a 16-bit level 0), and the same with a
/// fraction added (a float level 0).
fn volumes() -> [Volume; 2] {
    let whole = scalar_volume([22, 26, 18], 5);
    let values = &whole.scalar_data().expect("a scalar volume").values;
    let fractional = values.iter().enumerate().map(|(i, v)| v + 0.25 + (i % 7) as f32 * 0.1).collect();
    let dims = whole.dims;
    [whole, Volume::scalar(dims, fractional, "fractional")]
}

fn params(stage: Stage, gradient_opacity: Option<Vec<[f32; 2]>>) -> RenderParams {
    RenderParams {
        stage,
        steps: 80,
        shadow_steps: 8,
        shadow_mip: 1,
        density: 150.0,
        camera: Camera { yaw_deg: 40.0, pitch_deg: 20.0, distance: 2.1, fov_y_deg: 60.0, ..Camera::default() },
        iso_value: Some(800.0),
        transfer: Transfer {
            range: Some([-1000.0, 3000.0]),
            opacity: vec![[0.0, 0.0], [0.1, 0.0], [0.3, 0.6], [1.0, 0.9]],
            color: vec![[0.0, 0.8, 0.4, 0.3], [1.0, 1.0, 1.0, 0.9]],
            gradient_opacity,
        },
        ..RenderParams::default()
    }
}

#[test]
fn a_factor_of_one_gives_the_image_without_gradient_opacity_bit_for_bit() {
    // With gradient opacity every primary sample reads the gradient volume's
    // .r instead of level 0: a curve of factor 1 changes nothing only if that
    // value is level 0's sample exactly, on every stage that reads one.
    for volume in volumes() {
        let mips = MipChain::build(&volume);
        for stage in Stage::ALL {
            for shading in [false, true] {
                if shading && !stage.composites() {
                    continue;
                }
                for mode in [Mode::Naive, Mode::Faithful] {
                    let off = RenderParams { shading, mode, ..params(stage, None) };
                    let one = RenderParams {
                        transfer: Transfer { gradient_opacity: Some(vec![[0.0, 1.0], [1.0, 1.0]]), ..off.transfer.clone() },
                        ..off.clone()
                    };
                    let (a, b) = (render_gpu(&volume, &mips, &off, W, H), render_gpu(&volume, &mips, &one, W, H));
                    assert!(
                        a == b,
                        "{} {} shading {shading} {}: factor 1 differs from off ({:.1} dB)",
                        volume.source,
                        stage.name(),
                        mode.name(),
                        psnr_rgb(&a, &b)
                    );
                }
            }
        }
    }
}

#[test]
fn sharp_curves_match_the_reference_and_faithful_equals_naive() {
    // Steps of the factor where the visible samples' g lie, and a notch: the
    // differences must be right where the step falls, at the box's faces too
    // (the ramp along y has a difference there, which the outer half texel
    // scales down towards the face).
    let curves: [Vec<[f32; 2]>; 4] = [
        vec![[0.0, 0.0], [0.15, 0.0], [0.1501, 1.0]],
        vec![[0.0, 1.0], [0.05, 1.0], [0.0501, 0.0]],
        vec![[0.0, 1.0], [0.1, 1.0], [0.1001, 0.0]],
        vec![[0.0, 1.0], [0.1, 1.0], [0.1001, 0.0], [0.2, 0.0], [0.2001, 1.0]],
    ];
    for volume in volumes() {
        let mips = MipChain::build(&volume);
        for curve in &curves {
            for shading in [false, true] {
                let p = RenderParams { shading, ..params(Stage::Composite, Some(curve.clone())) };
                let naive = render_gpu(&volume, &mips, &RenderParams { mode: Mode::Naive, ..p.clone() }, W, H);
                let faithful = render_gpu(&volume, &mips, &RenderParams { mode: Mode::Faithful, ..p.clone() }, W, H);
                assert!(naive == faithful, "{} {curve:?}: faithful differs from naive", volume.source);
                let cpu = reference::render(&volume, &mips, &p, W, H);
                let db = psnr_rgb(&faithful, &cpu);
                eprintln!("{} {curve:?} shading {shading}: GPU vs reference {db:.1} dB", volume.source);
                // 51.6 dB and up on lavapipe; 37.9-51 dB without the outer half
                // texel's mend (SPEC's bar is 40).
                assert!(db >= 48.0, "{} {curve:?} shading {shading}: {db:.1} dB", volume.source);
                let without = render_gpu(
                    &volume,
                    &mips,
                    &RenderParams { transfer: Transfer { gradient_opacity: None, ..p.transfer.clone() }, ..p.clone() },
                    W,
                    H,
                );
                let changed = psnr_rgb(&without, &faithful);
                assert!(changed < 40.0, "{} {curve:?}: the curve changes the image", volume.source);
            }
        }
    }
}
