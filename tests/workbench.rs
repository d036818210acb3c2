//! The workbench driven by egui_kittest on a wgpu device (lavapipe on CI):
//! snapshots of the whole window including the paint callback's pixels, the
//! callback against the offscreen renderer, controls, failed loads and
//! shader reloads. Regenerate snapshots with `UPDATE_SNAPSHOTS=1`.

use std::sync::Arc;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use volwb::app::view::ViewResources;
use volwb::app::{AppOptions, WorkbenchApp, workbench_default_params};
use volwb::metrics::psnr_rgb;
use volwb::params::{RenderParams, Stage};
use volwb::render::OffscreenRenderer;
use volwb::render::raymarch::SHADER_SOURCE;
use volwb::volume::load;
use volwb::volume::mips::MipChain;

const VOLUME: &str = "builtin:house64";

fn wgpu_setup() -> egui_wgpu::WgpuSetup {
    let mut setup = egui_kittest::wgpu::default_wgpu_setup();
    if let egui_wgpu::WgpuSetup::CreateNew(create) = &mut setup {
        // Timestamps and the adapter's limits, as the app asks for them.
        create.device_descriptor = Arc::new(|adapter| volwb::render::context::device_descriptor(adapter));
    }
    setup
}

fn harness(params: RenderParams) -> Harness<'static, WorkbenchApp> {
    harness_sized(params, egui::vec2(1024.0, 720.0))
}

fn harness_sized(params: RenderParams, size: egui::Vec2) -> Harness<'static, WorkbenchApp> {
    let options = AppOptions {
        volume: VOLUME.to_owned(),
        params,
        load_synchronously: true,
        hot_reload: false,
        stable_readouts: true,
        persist_recent: false,
    };
    let mut harness = Harness::builder()
        .with_size(size)
        .wgpu_setup(wgpu_setup())
        .build_eframe(move |cc| WorkbenchApp::new(cc, options));
    harness.run();
    harness
}

fn params(stage: Stage) -> RenderParams {
    RenderParams { stage, shadow_mip: 2, ..workbench_default_params() }
}

fn frames_rendered(harness: &Harness<'_, WorkbenchApp>) -> u64 {
    // The harness's render state is the app's; read it through the frame.
    harness.state().frames_rendered_probe.load(std::sync::atomic::Ordering::Relaxed)
}

#[test]
fn snapshots_of_each_stage() {
    let mut results = Vec::new();
    for stage in Stage::ALL {
        let mut harness = harness(params(stage));
        assert!(harness.state().volume.is_some(), "volume loaded");
        harness.step();
        results.push(harness.try_snapshot(format!("workbench_stage{}_{}", stage.number(), stage.name())));
    }
    for r in results {
        r.unwrap();
    }
}

#[test]
fn snapshot_of_the_whole_panel() {
    // Tall enough that every section of the side panel shows.
    let mut harness = harness_sized(params(Stage::Shadows), egui::vec2(900.0, 1000.0));
    harness.step();
    harness.snapshot("workbench_panel_layout");
}

#[test]
fn view_pixels_match_the_offscreen_renderer() {
    let p = params(Stage::Shadows);
    let mut harness = harness(p.clone());
    harness.step();
    let screen = harness.render().expect("render");
    let app = harness.state();
    let rect = app.view_rect.expect("view drawn");
    let [w, h] = app.view_size;
    let ppp = 1.0; // the harness renders at 1 pixel per point
    let (x0, y0) = ((rect.min.x * ppp).round() as u32, (rect.min.y * ppp).round() as u32);
    let view = image::imageops::crop_imm(&screen, x0, y0, w, h).to_image();

    let volume = load::load(VOLUME).unwrap();
    let mips = MipChain::build(&volume);
    let mut offscreen = OffscreenRenderer::new_headless().unwrap();
    offscreen.set_volume(&volume, &mips).unwrap();
    let expected = offscreen.render(&p, w, h).unwrap();
    let psnr = psnr_rgb(&view, &expected);
    eprintln!("workbench view vs offscreen: {psnr:.1} dB ({w}x{h})");
    assert!(psnr >= 40.0, "view differs from the offscreen render: {psnr:.1} dB");
}

#[test]
fn controls_change_the_parameters() {
    let mut harness = harness(params(Stage::Shadows));
    harness.get_by_label("4 Front-to-back compositing").click();
    harness.run();
    assert_eq!(harness.state().params.stage, Stage::Composite);

    harness.key_press(egui::Key::Num2);
    harness.run();
    assert_eq!(harness.state().params.stage, Stage::Texture);

    let light_before = harness.state().params.light_dir;
    harness.key_press(egui::Key::Space);
    harness.run_steps(3);
    assert!(harness.state().light_animation.is_some(), "Space starts the light animation");
    harness.run_steps(3);
    assert_ne!(harness.state().params.light_dir, light_before, "the animated light moves");
    harness.key_press(egui::Key::Space);
    harness.run_steps(2);
    assert!(harness.state().light_animation.is_none());
    harness.run();

    let yaw_before = harness.state().params.camera.yaw_deg;
    let center = harness.state().view_rect.unwrap().center();
    harness.drag_at(center);
    harness.hover_at(center + egui::vec2(60.0, 0.0));
    harness.drop_at(center + egui::vec2(60.0, 0.0));
    harness.run();
    assert_ne!(harness.state().params.camera.yaw_deg, yaw_before, "dragging orbits the camera");

    harness.get_by_label("Reset view").scroll_to_me();
    harness.run();
    harness.get_by_label("Reset view").click();
    harness.run();
    assert_eq!(harness.state().params.camera, volwb::params::Camera::default());
}

#[test]
fn idle_frames_do_not_render_again() {
    // kittest runs the paint callback when it renders a pass.
    let mut harness = harness(params(Stage::Composite));
    harness.step();
    harness.render().unwrap();
    let before = frames_rendered(&harness);
    assert!(before >= 1, "the first frame renders");
    for _ in 0..2 {
        harness.step();
        harness.render().unwrap();
    }
    assert_eq!(frames_rendered(&harness), before, "an unchanged view is not raymarched again");
    harness.state_mut().params.steps = 32;
    harness.step();
    harness.render().unwrap();
    assert_eq!(frames_rendered(&harness), before + 1, "a parameter change renders once");
}

#[test]
fn failed_load_keeps_the_previous_volume() {
    let mut harness = harness(params(Stage::Composite));
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.raw");
    std::fs::write(&bad, [1u8, 2, 3]).unwrap();
    harness.state_mut().open_volume(bad.display().to_string());
    for _ in 0..200 {
        harness.step();
        if harness.state().loader.in_progress().is_none() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    harness.run();
    let app = harness.state();
    let error = app.load_error.as_deref().expect("an error is shown");
    assert!(error.contains("broken.raw"), "{error}");
    assert_eq!(app.volume.as_ref().unwrap().source, VOLUME, "previous volume kept");
    let _ = harness.get_by_label_contains("Load failed");
}

#[test]
fn broken_shader_keeps_the_last_good_pipeline() {
    let mut harness = harness(params(Stage::Composite));
    harness.step();
    let before = harness.render().unwrap();
    let broken = SHADER_SOURCE.replace("let dt = tmax - tmin;", "let dt = tmax - ;");
    let err = harness.state_mut().reload_shader_source(&broken).unwrap_err();
    assert!(err.contains("raymarch.wgsl"), "{err}");
    harness.run();
    assert!(harness.state().shader_error.is_some());
    let _ = harness.get_by_label_contains("the last good shader keeps drawing");
    harness.state_mut().params.steps = 48;
    harness.step();
    let after = harness.render().unwrap();
    assert_ne!(before, after, "still rendering with the last good pipeline");
    // A good shader clears the error.
    harness.state_mut().reload_shader_source(SHADER_SOURCE).unwrap();
    assert!(harness.state().shader_error.is_none());
    let _ = ViewResources::has_timestamps;
}
