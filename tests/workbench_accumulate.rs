//! Issue 24 in the workbench: a still view with `jitter` and `accumulate = K`
//! accumulates K frames by itself (its plate says "frame k of K"), and the
//! converged image is `volwb render`'s accumulated image; any change starts
//! again at frame 1; a drag draws at the interaction quality and the view
//! accumulates again once it ends. Compare views accumulate on their own.

#[path = "common/harness.rs"]
mod common_harness;

use common_harness::{VOLUME, step_until, test_options, wgpu_setup};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use volwb::app::{WorkbenchApp, workbench_default_params};
use volwb::metrics::{max_abs_diff_rgb, psnr_rgb};
use volwb::params::{RenderParams, Stage};
use volwb::render::OffscreenRenderer;
use volwb::volume::load;
use volwb::volume::mips::MipChain;

const FRAMES: u32 = 4;

fn jittered() -> RenderParams {
    let mut p = RenderParams { stage: Stage::Composite, shadow_mip: 2, accumulate: FRAMES, ..workbench_default_params() };
    p.accel.jitter = true;
    p.accel.jitter_seed = 7;
    p
}

/// The app with every step rendered: the views draw (and accumulate) in
/// their paint callbacks, and a run settles once the frames are in.
fn harness(params: RenderParams) -> Harness<'static, WorkbenchApp> {
    let options = test_options(params);
    let mut harness = Harness::builder()
        .with_size(egui::vec2(900.0, 640.0))
        .wgpu_setup(wgpu_setup())
        .with_max_steps(64)
        .build_eframe(move |cc| WorkbenchApp::new(cc, options));
    harness.set_render_every_step(true);
    harness.run();
    harness
}

fn frames_rendered(harness: &Harness<'_, WorkbenchApp>) -> u64 {
    harness.state().frames_rendered_probe.load(std::sync::atomic::Ordering::Relaxed)
}

/// Steps until view `view` has all its frames in.
fn converge(harness: &mut Harness<'_, WorkbenchApp>, view: usize) {
    let done = step_until(harness, 60, |app| app.timing.view_accumulation[view] == Some((FRAMES, FRAMES)));
    assert!(done, "view {view} did not converge: {:?}", harness.state().timing.view_accumulation[view]);
}

/// `volwb render`'s image of `params` at `size`: K frames averaged in linear light.
fn cli_image(params: &RenderParams, size: [u32; 2]) -> image::RgbaImage {
    let volume = load::load(VOLUME).unwrap();
    let mips = MipChain::build(&volume);
    let mut offscreen = OffscreenRenderer::new_headless().unwrap();
    offscreen.set_volume(&volume, &mips).unwrap();
    volwb::accumulate::accumulate(params, |p| offscreen.render(p, size[0], size[1])).unwrap()
}

#[test]
fn a_still_view_accumulates_to_the_cli_image_and_stops() {
    let p = jittered();
    let mut harness = harness(p.clone());
    converge(&mut harness, 0);
    harness.step();
    assert!(harness.query_by_label_contains(&format!("frame {FRAMES} of {FRAMES}")).is_some(), "the plate says the view converged");

    let size = harness.state().viewport.size;
    let view = harness.state().read_view_image(0).unwrap();
    let expected = cli_image(&p, size);
    let first = {
        let mut single = p.clone();
        single.accumulate = 1;
        cli_image(&single, size)
    };
    let (psnr, diff) = (psnr_rgb(&view, &expected), max_abs_diff_rgb(&view, &expected));
    // Bit for bit on lavapipe; a pow of another GPU may round a level apart.
    assert!(diff <= 1, "the view's mean is the CLI's to within rounding: {psnr:.1} dB, max {diff}");
    assert!(psnr_rgb(&view, &first) < psnr, "the mean is not the first frame alone");

    // The window shows the mean: the blit copies its bytes (above the plate
    // at the bottom of the view; the harness renders at 1 pixel per point).
    let screen = harness.render().expect("render");
    let rect = harness.state().viewport.rect.expect("view drawn");
    let (x0, y0) = (rect.min.x.round() as u32, rect.min.y.round() as u32);
    let top = size[1] - 48;
    let shown = image::imageops::crop_imm(&screen, x0, y0, size[0], top).to_image();
    let mean_top = image::imageops::crop_imm(&view, 0, 0, size[0], top).to_image();
    assert_eq!(max_abs_diff_rgb(&shown, &mean_top), 0, "the view shows the accumulated image");

    // Converged: no more frames and no more repaints asked for.
    let rendered = frames_rendered(&harness);
    harness.run();
    for _ in 0..5 {
        harness.step();
    }
    assert_eq!(frames_rendered(&harness), rendered, "a converged view renders nothing");
}

#[test]
fn a_change_starts_again_at_frame_one() {
    let mut harness = harness(jittered());
    converge(&mut harness, 0);
    harness.state_mut().params.steps += 16;
    harness.step();
    assert_eq!(harness.state().timing.view_accumulation[0], Some((1, FRAMES)), "a new parameter restarts the sum");
    harness.step();
    assert!(
        harness.query_by_label_contains(&format!("frame 1 of {FRAMES}")).is_some()
            || harness.query_by_label_contains("frame 2 of").is_some()
    );
    converge(&mut harness, 0);

    // Without jitter nothing accumulates (every frame would be the same).
    harness.state_mut().params.accel.jitter = false;
    harness.run();
    assert_eq!(harness.state().timing.view_accumulation[0], None);
    assert!(harness.query_by_label_contains("frame ").is_none());
}

#[test]
fn a_drag_draws_at_interaction_quality_then_accumulates() {
    let mut harness = harness(jittered());
    converge(&mut harness, 0);
    let full = harness.state().viewport.size;
    // A target no frame meets: the drag goes down to the least quality.
    harness.state_mut().viewport.quality.target_ms = 0.5;
    let center = harness.state().viewport.rect.unwrap().center();
    harness.drag_at(center);
    for dx in [10.0, 20.0, 30.0, 40.0] {
        harness.hover_at(center + egui::vec2(dx, 0.0));
        harness.step();
    }
    let app = harness.state();
    assert!(app.viewport.interacting);
    let quality = app.interaction_quality();
    assert!(quality.scale < 1.0 && quality.steps < app.params.steps, "{quality:?}");
    assert!(app.viewport.size[0] < full[0], "{:?} vs {full:?}", app.viewport.size);
    assert_eq!(app.timing.view_accumulation[0], None, "a drag does not accumulate");
    let text = app.interaction_text().unwrap();
    assert!(text.starts_with("interactive ") && text.ends_with(&format!("x {} steps", quality.steps)), "{text}");
    assert!(harness.query_by_label_contains("interactive ").is_some(), "the plate says the quality is reduced");
    harness.drop_at(center + egui::vec2(40.0, 0.0));
    harness.step();
    assert!(!harness.state().viewport.interacting);
    assert_eq!(harness.state().viewport.size, full, "full quality at once when the drag ends");
    converge(&mut harness, 0);
}

#[test]
fn compare_views_accumulate_on_their_own() {
    let mut harness = harness(jittered());
    harness.state_mut().compare.enabled = true;
    harness.run();
    converge(&mut harness, 0);
    converge(&mut harness, 1);
    // A change to B alone restarts B, not A.
    harness.state_mut().compare.settings.views[1].overrides.stage = Some(Stage::Shadows);
    harness.step();
    let app = harness.state();
    assert_eq!(app.timing.view_accumulation[0], Some((FRAMES, FRAMES)), "A keeps its sum");
    assert_eq!(app.timing.view_accumulation[1], Some((1, FRAMES)), "B starts again");
    converge(&mut harness, 1);
}
