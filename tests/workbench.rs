//! The workbench driven by egui_kittest on a wgpu device (lavapipe on CI):
//! snapshots of the whole window including the paint callback's pixels, the
//! callback against the offscreen renderer, controls, failed loads and
//! shader reloads. Regenerate snapshots with `UPDATE_SNAPSHOTS=1`.

use std::sync::Arc;

#[path = "common/harness.rs"]
mod common_harness;

use common_harness::{VOLUME, harness_with, step_until, test_options, wgpu_setup};
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT as _, Queryable};
use volwb::app::view::{Tiling, ViewResources};
use volwb::app::{AppOptions, WorkbenchApp, workbench_default_params};
use volwb::metrics::psnr_rgb;
use volwb::params::{RenderParams, Stage};
use volwb::render::OffscreenRenderer;
use volwb::render::raymarch::SHADER_SOURCE;
use volwb::volume::load;
use volwb::volume::mips::MipChain;

fn harness(params: RenderParams) -> Harness<'static, WorkbenchApp> {
    harness_sized(params, egui::vec2(1024.0, 720.0))
}

fn harness_sized(params: RenderParams, size: egui::Vec2) -> Harness<'static, WorkbenchApp> {
    harness_with(test_options(params), size)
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
        assert!(harness.state().volumes.info.is_some(), "volume loaded");
        harness.step();
        results.push(harness.try_snapshot(format!("workbench_stage{}_{}", stage.number(), stage.name())));
    }
    for r in results {
        r.unwrap();
    }
}

#[test]
fn snapshot_of_the_whole_panel() {
    // Tall enough that every section of the side panel shows; stage 4 keeps
    // the tall view cheap on a software adapter while other tests run.
    let mut harness = harness_sized(params(Stage::Composite), egui::vec2(900.0, 1300.0));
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
    let rect = app.viewport.rect.expect("view drawn");
    let [w, h] = app.viewport.size;
    let ppp = 1.0; // the harness renders at 1 pixel per point
    let (x0, y0) = ((rect.min.x * ppp).round() as u32, (rect.min.y * ppp).round() as u32);
    let view = image::imageops::crop_imm(&screen, x0, y0, w, h).to_image();

    let volume = load::load(VOLUME).unwrap();
    let mips = MipChain::build(&volume);
    let mut offscreen = OffscreenRenderer::new_headless().unwrap();
    offscreen.set_volume(&volume, &mips).unwrap();
    assert_eq!(app.params, p, "the view renders the parameters it was given");
    let expected = offscreen.render(&app.params, w, h).unwrap();
    // The same pass on the same kind of device: the blit only copies its bytes.
    let diff = volwb::metrics::max_abs_diff_rgb(&view, &expected);
    assert_eq!(diff, 0, "the view differs from the offscreen render ({w}x{h}): {:.1} dB", psnr_rgb(&view, &expected));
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

    // A click and digits gathered in one frame (typed while a frame was
    // slow) are for what was clicked, not the stage keys.
    // (kittest runs a frame per queued event, so the frame's input is filled by hand.)
    let pos = harness.get_all_by_label("Steps N").last().expect("the steps box").rect().center();
    let none = egui::Modifiers::NONE;
    let button = |pressed| egui::Event::PointerButton { pos, button: egui::PointerButton::Primary, pressed, modifiers: none };
    let key = |key| egui::Event::Key { key, physical_key: None, pressed: true, repeat: false, modifiers: none };
    harness.input_mut().events.extend([
        egui::Event::PointerMoved(pos),
        button(true),
        button(false),
        key(egui::Key::Num1),
        key(egui::Key::Num8),
    ]);
    harness.run();
    assert_eq!(harness.state().params.stage, Stage::Texture, "digits typed after a click are not stage keys");
    // Enter leaves the box the click opened.
    harness.key_press(egui::Key::Enter);
    harness.run();

    let light_before = harness.state().params.light_dir;
    harness.key_press(egui::Key::Space);
    harness.run_steps(3);
    assert!(harness.state().viewport.light_animation.is_some(), "Space starts the light animation");
    harness.run_steps(3);
    assert_ne!(harness.state().params.light_dir, light_before, "the animated light moves");
    harness.key_press(egui::Key::Space);
    harness.run_steps(2);
    assert!(harness.state().viewport.light_animation.is_none());
    harness.run();

    let yaw_before = harness.state().params.camera.yaw_deg;
    let center = harness.state().viewport.rect.unwrap().center();
    harness.drag_at(center);
    harness.hover_at(center + egui::vec2(60.0, 0.0));
    harness.drop_at(center + egui::vec2(60.0, 0.0));
    harness.run();
    assert_ne!(harness.state().params.camera.yaw_deg, yaw_before, "dragging orbits the camera");

    harness.get_by_label("Camera").scroll_to_me();
    harness.run();
    harness.get_by_label("Camera").click();
    harness.run();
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

/// The GPU memory readout is read once a second, and the volume is uploaded
/// by the paint callback after the UI pass of the first frame read it. An app
/// that then goes idle must still come back for a reading that counts the
/// volume (it once showed 0.5 MiB for `builtin:house128` until the next input).
#[test]
fn the_memory_readout_counts_the_volume_once_the_app_is_idle() {
    let mut harness = harness(params(Stage::Composite));
    harness.set_render_every_step(true);
    harness.run();
    // What the event loop does with no input: wait for the repaint the app
    // asked for, if any, and draw a frame.
    for _ in 0..6 {
        let delay = harness.output().viewport_output[&egui::ViewportId::ROOT].repaint_delay;
        if delay > std::time::Duration::from_secs(5) {
            break;
        }
        std::thread::sleep(delay);
        harness.step();
    }
    let app = harness.state();
    let held = app.gpu_memory().expect("lavapipe gives an allocator report").allocated;
    let (_, shown) = app.timing.memory.expect("a reading");
    let volume_bytes = 64 * 64 * 64 * 4;
    assert!(held >= volume_bytes, "the device holds the volume: {held} bytes");
    assert!(shown.allocated.abs_diff(held) < 64 * 1024, "the readout shows {} bytes, the device holds {held}", shown.allocated);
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
        if harness.state().volumes.loader.in_progress().is_none() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    harness.run();
    let app = harness.state();
    let error = app.volumes.load_error.as_deref().expect("an error is shown");
    assert!(error.contains("broken.raw"), "{error}");
    assert_eq!(app.volumes.info.as_ref().unwrap().source, VOLUME, "previous volume kept");
    let _ = harness.get_by_label_contains("Load failed");
}

#[test]
fn broken_shader_keeps_the_last_good_pipeline() {
    let mut harness = harness(params(Stage::Composite));
    harness.step();
    let before = harness.render().unwrap();
    let line = "let dt = ray.tmax - ray.tmin;";
    assert!(SHADER_SOURCE.contains(line), "the test breaks this line of the shader: {line}");
    let broken = SHADER_SOURCE.replace(line, "let dt = ray.tmax - ;");
    let err = harness.state_mut().reload_shader_source(&broken).unwrap_err().to_string();
    assert!(err.contains("raymarch.wgsl"), "{err}");
    harness.run();
    assert!(harness.state().shader.error.is_some());
    harness.get_by_label("Shader").scroll_to_me();
    harness.run();
    harness.get_by_label("Shader").click();
    harness.run();
    let _ = harness.get_by_label_contains("the last good shader keeps drawing");
    harness.state_mut().params.steps = 48;
    harness.step();
    let after = harness.render().unwrap();
    assert_ne!(before, after, "still rendering with the last good pipeline");
    // A good shader clears the error.
    harness.state_mut().reload_shader_source(SHADER_SOURCE).unwrap();
    assert!(harness.state().shader.error.is_none());
    let _ = ViewResources::has_timestamps;
}

// ---------------------------------------------------------------------------
// Presets, undo, compare, export.

use std::path::{Path, PathBuf};

use volwb::app::compare::{Layout, Overrides};
use volwb::app::export::ExportTarget;
use volwb::metrics::IDENTICAL_PSNR_DB;

/// A file dropped on the window, as eframe hands it over.
#[derive(Debug)]
struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

fn drop_file(harness: &mut Harness<'_, WorkbenchApp>, path: &Path) {
    harness.input_mut().dropped_files.push(Arc::new(Dropped(path.to_path_buf())));
    harness.step();
}

fn project_preset(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("presets").join(name)
}

/// `volwb render` (the CLI binary) of a preset at `w` x `h`.
fn cli_render(preset: &Path, volume: Option<&str>, w: u32, h: u32, dir: &Path) -> image::RgbaImage {
    let out = dir.join(format!("{}-{w}x{h}.png", preset.file_stem().unwrap().to_string_lossy()));
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_volwb"));
    cmd.args(["render", "--preset"]).arg(preset).args(["--size", &format!("{w}x{h}"), "--out"]).arg(&out);
    if let Some(v) = volume {
        cmd.args(["--volume", v]);
    }
    let result = cmd.output().expect("run volwb render");
    assert!(result.status.success(), "volwb render failed: {}", String::from_utf8_lossy(&result.stderr));
    image::open(&out).unwrap().to_rgba8()
}

/// Waits for background volume loads the app started.
fn wait_for_loads(harness: &mut Harness<'_, WorkbenchApp>) {
    for _ in 0..500 {
        harness.step();
        if harness.state().volumes.loader.in_progress().is_none() && harness.state().presets.pending.is_none() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    harness.run();
}

#[test]
fn preset_saved_from_the_app_renders_the_same_with_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let options = AppOptions { user_preset_dir: Some(dir.path().join("presets")), ..test_options(params(Stage::Composite)) };
    let mut harness = harness_with(options, egui::vec2(1024.0, 720.0));
    {
        let app = harness.state_mut();
        app.params.steps = 48;
        app.params.density = 9.5;
        app.params.camera.yaw_deg = 30.0;
        app.params.camera.pitch_deg = 15.0;
        app.params.light_dir = glam::Vec3::new(0.2, 1.0, 0.4);
        app.presets.save_name = "round trip".to_owned();
    }
    harness.run();
    harness.get_by_label("Save to user presets").click();
    harness.run();
    assert!(!dir.path().join("presets/round trip.toml").exists(), "it asks for a description first");
    harness.get_by_label("Describe it").click();
    harness.run();
    harness.event(egui::Event::Text("a round trip".to_owned()));
    harness.run();
    harness.get_by_label("Save with this description").click();
    harness.run();
    assert_eq!(harness.state().params.description.as_deref(), Some("a round trip"));
    let file = dir.path().join("presets/round trip.toml");
    assert!(file.is_file(), "saved: {:?}", harness.state().presets.error);
    let saved = harness.state().params.clone();
    assert_eq!(saved.volume.as_deref(), Some(VOLUME), "the preset names the volume");
    assert_eq!(volwb::preset::load(&file).unwrap(), saved, "the file holds the app's parameters");
    assert!(!harness.state().preset_dirty());

    // Change something, see the marker, then load the preset back by clicking it.
    harness.state_mut().params.steps = 7;
    harness.run();
    assert!(harness.state().preset_dirty());
    let _ = harness.get_by_label_contains("modified");
    harness.get_by_label("round trip").scroll_to_me();
    harness.run();
    harness.get_by_label("round trip").click();
    harness.run();
    assert_eq!(harness.state().params, saved, "loading restores every parameter");
    assert!(!harness.state().preset_dirty());

    // The CLI renders the saved preset exactly as the app exports its view.
    let (w, h) = (160, 120);
    let exported = harness.state().export_image(ExportTarget::View(0), w, h).unwrap();
    let cli = cli_render(&file, None, w, h, dir.path());
    let psnr = psnr_rgb(&exported, &cli);
    eprintln!("app export vs volwb render --preset: {psnr:.1} dB");
    assert!(psnr >= 60.0, "the CLI render of the saved preset differs: {psnr:.1} dB");
}

#[test]
fn invalid_preset_changes_nothing_and_names_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = harness(params(Stage::Composite));
    harness.state_mut().params.steps = 33;
    harness.run();
    let before = harness.state().params.clone();

    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "stage = \"box\"\ndensity = 3.0\nsteps = 0\n").unwrap();
    drop_file(&mut harness, &bad);
    harness.run();
    let app = harness.state();
    assert_eq!(app.params, before, "nothing is half-applied");
    let error = app.presets.error.clone().expect("an error is shown");
    assert!(error.contains("bad.toml") && error.contains("steps"), "{error}");
    assert!(app.presets.loaded.is_none());
    let _ = harness.get_by_label_contains("steps = 0 is out of range");

    // A valid preset whose volume does not load changes nothing either.
    let missing = dir.path().join("missing-volume.toml");
    std::fs::write(&missing, "stage = \"box\"\nvolume = \"no-such.raw\"\n").unwrap();
    drop_file(&mut harness, &missing);
    wait_for_loads(&mut harness);
    let app = harness.state();
    assert_eq!(app.params, before);
    assert_eq!(app.volumes.info.as_ref().unwrap().source, VOLUME);
    let error = app.presets.error.clone().expect("an error is shown");
    assert!(error.contains("no-such.raw"), "{error}");

    // And a good one applies, volume included.
    let good = dir.path().join("good.toml");
    std::fs::write(&good, "stage = \"box\"\nvolume = \"builtin:house32\"\ndescription = \"a test\"\n").unwrap();
    drop_file(&mut harness, &good);
    wait_for_loads(&mut harness);
    let app = harness.state();
    assert_eq!(app.params.stage, Stage::Box);
    assert_eq!(app.volumes.spec.as_deref(), Some("builtin:house32"));
    assert!(app.presets.error.is_none());
    assert_eq!(app.params.description.as_deref(), Some("a test"));
}

#[test]
fn undo_and_redo_parameter_changes() {
    let mut harness = harness(params(Stage::Shadows));
    let start = harness.state().params.clone();
    // A slider drag is one undo step, however many frames it takes.
    harness.get_by_label("Light").scroll_to_me();
    harness.run();
    let slider = harness
        .query_all_by_label("Steps N")
        .find(|n| n.accesskit_node().role() == egui::accesskit::Role::Slider)
        .expect("the steps slider")
        .rect();
    harness.drag_at(slider.left_center() + egui::vec2(10.0, 0.0));
    for dx in [30.0, 50.0, 70.0] {
        harness.hover_at(slider.left_center() + egui::vec2(dx, 0.0));
        harness.run();
    }
    harness.drop_at(slider.left_center() + egui::vec2(70.0, 0.0));
    harness.run();
    let dragged = harness.state().params.clone();
    assert_ne!(dragged.steps, start.steps, "the drag moved the slider");
    harness.get_by_label("1 Ray-box intersection").scroll_to_me();
    harness.run();
    harness.get_by_label("1 Ray-box intersection").click();
    harness.run();
    assert_eq!(harness.state().params.stage, Stage::Box);
    assert_eq!(harness.state().history.undo_len(), 2);

    // A clamp notice speaks of a typed value: undo takes it away.
    harness.state_mut().clamp_notice = Some("Steps N: 99999 is out of range".to_owned());
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    harness.run();
    assert_eq!(harness.state().params, dragged);
    assert_eq!(harness.state().clamp_notice, None);
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    harness.run();
    assert_eq!(harness.state().params, start, "the whole drag is undone at once");
    harness.key_press_modifiers(egui::Modifiers::COMMAND | egui::Modifiers::SHIFT, egui::Key::Z);
    harness.run();
    assert_eq!(harness.state().params, dragged);
}

fn compare_harness(layout: Layout, size: egui::Vec2) -> Harness<'static, WorkbenchApp> {
    let options = AppOptions { compare: Some(layout), ..test_options(params(Stage::Shadows)) };
    let mut harness = harness_with(options, size);
    {
        let views = &mut harness.state_mut().compare.settings.views;
        views[0].overrides.stage = Some(Stage::Composite);
        views[1].overrides.stage = Some(Stage::Shadows);
    }
    harness.run();
    harness
}

#[test]
fn snapshot_of_two_views_stage4_vs_stage5() {
    let mut harness = compare_harness(Layout::Row(2), egui::vec2(1280.0, 720.0));
    harness.step();
    assert_eq!(harness.state().compare.drawn.len(), 2);
    harness.snapshot("compare_stage4_vs_stage5");
}

#[test]
fn snapshot_of_the_split_view_and_its_divider() {
    let mut harness = compare_harness(Layout::Split, egui::vec2(1280.0, 720.0));
    let rect = harness.state().compare.drawn[0].rect;
    // Drag the divider from the middle to 40 %.
    let from = rect.center();
    let to = egui::pos2(rect.min.x + 0.4 * rect.width(), rect.center().y);
    let camera = harness.state().params.camera.clone();
    harness.drag_at(from);
    harness.hover_at(to);
    harness.run();
    // The divider changes no parameter: the views keep their full quality.
    assert!(!harness.state().viewport.interacting, "dragging the divider draws no preview");
    harness.drop_at(to);
    harness.run();
    let split = harness.state().compare.split;
    assert!((split - 0.4).abs() < 0.01, "divider at {split}");
    assert_eq!(harness.state().params.camera, camera, "dragging the divider does not orbit");
    harness.step();
    harness.snapshot("compare_split");
}

/// Issue 25: at a 30 % split (and at 70 %) neither caption is cut by the
/// divider: both lie over the whole view, B under A when they do not fit
/// side by side (the snapshot, checked by eye, shows both whole).
#[test]
fn snapshot_of_the_split_view_at_30_percent_keeps_both_captions_whole() {
    let mut harness = compare_harness(Layout::Split, egui::vec2(1280.0, 800.0));
    harness.state_mut().compare.split = 0.3;
    harness.run();
    harness.step();
    harness.snapshot("compare_split_30");
}

#[test]
fn unlinked_cameras_orbit_only_the_dragged_view() {
    let mut harness = compare_harness(Layout::Row(2), egui::vec2(1024.0, 600.0));
    harness.get_by_label("Link cameras").click();
    harness.run();
    assert!(!harness.state().compare.settings.linked_camera);
    let b = harness.state().compare.drawn[1].rect.center();
    harness.drag_at(b);
    harness.hover_at(b + egui::vec2(50.0, 0.0));
    harness.run();
    harness.drop_at(b + egui::vec2(50.0, 0.0));
    harness.run();
    let app = harness.state();
    let views = &app.compare.settings.views;
    assert_ne!(views[1].camera, app.params.camera, "view B orbited");
    assert_eq!(views[0].camera, app.params.camera, "view A kept its camera");
}

#[test]
fn unlinked_cameras_in_the_difference_view_move_only_the_dragged_one() {
    let mut harness = compare_harness(Layout::Difference, egui::vec2(1024.0, 600.0));
    harness.get_by_label("Link cameras").click();
    harness.run();
    let drag = |harness: &mut Harness<'_, WorkbenchApp>, modifiers: egui::Modifiers| {
        let at = harness.state().compare.drawn[0].rect.center();
        harness.event(egui::Event::ModifiersChanged(modifiers));
        harness.drag_at(at);
        harness.hover_at(at + egui::vec2(40.0, 10.0));
        harness.run();
        harness.drop_at(at + egui::vec2(40.0, 10.0));
        harness.run();
        harness.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    };
    let cameras = |harness: &Harness<'_, WorkbenchApp>| harness.state().compare.settings.views.clone().map(|v| v.camera);
    let before = cameras(&harness);
    drag(&mut harness, egui::Modifiers::NONE);
    let after_a = cameras(&harness);
    assert_ne!(after_a[0], before[0], "a drag orbits A");
    assert_eq!(after_a[1], before[1], "and leaves B");
    drag(&mut harness, egui::Modifiers::ALT);
    let after_b = cameras(&harness);
    assert_eq!(after_b[0], after_a[0], "Alt + drag leaves A");
    assert_ne!(after_b[1], after_a[1], "and orbits B");
}

#[test]
fn difference_view_psnr_matches_the_cli_renders() {
    let dir = tempfile::tempdir().unwrap();
    let a = project_preset("4-composite.toml");
    let b = project_preset("5-shadows.toml");
    let options = AppOptions { compare: Some(Layout::Difference), ..test_options(params(Stage::Shadows)) };
    let mut harness = harness_with(options, egui::vec2(900.0, 600.0));
    harness.state_mut().load_preset(&a);
    let shared = harness.state().params.clone();
    let preset_b = volwb::preset::load(&b).unwrap();
    harness.state_mut().compare.settings.views[1].overrides = Overrides::from_difference(&shared, &preset_b);
    harness.set_render_every_step(true);
    let mut result = None;
    for _ in 0..50 {
        harness.step();
        let app = harness.state();
        if let (Some(p), Some(drawn)) = (app.compare.psnr, app.compare.drawn.first())
            && p.current
            && p.size == drawn.size
        {
            result = Some(p);
            break;
        }
    }
    let psnr = result.expect("the difference view measured a PSNR");
    let [w, h] = psnr.size;
    let cli_a = cli_render(&a, Some(VOLUME), w, h, dir.path());
    let cli_b = cli_render(&b, Some(VOLUME), w, h, dir.path());
    let expected = psnr_rgb(&cli_a, &cli_b);
    eprintln!("difference view PSNR {:.3} dB, CLI renders {expected:.3} dB ({w}x{h})", psnr.db);
    assert!(expected < IDENTICAL_PSNR_DB, "stage 4 and 5 differ");
    assert!((psnr.db - expected).abs() <= 0.1, "app {:.3} dB vs CLI {expected:.3} dB", psnr.db);
    let _ = harness.get_by_label_contains("PSNR A vs B");
    // The gain starts fitted to this difference, not at a fixed x8.
    harness.step();
    assert_eq!(harness.state().compare.diff_gain, volwb::metrics::fitted_gain(&cli_a, &cli_b));
    assert!(harness.state().compare.diff_gain_auto);

    // The exported difference is that of the two renders.
    let exported = harness.state().export_image(ExportTarget::Layout, w, h).unwrap();
    assert_eq!(exported, volwb::metrics::difference_image(&cli_a, &cli_b, harness.state().compare.diff_gain));
}

#[test]
fn layout_export_tiles_the_views() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = compare_harness(Layout::Row(2), egui::vec2(1024.0, 600.0));
    let path = dir.path().join("layout.png");
    {
        let app = harness.state_mut();
        app.export.target = ExportTarget::Layout;
        (app.export.width, app.export.height) = (200, 90);
        app.export.path = path.display().to_string();
    }
    harness.run();
    harness.get_by_label("Export PNG").scroll_to_me();
    harness.run();
    harness.get_by_label("Export PNG").click();
    harness.run();
    harness.get_by_label("Export").scroll_to_me();
    harness.run();
    harness.get_by_label("Export").click();
    harness.step();
    assert!(step_until(&mut harness, 400, |app| app.export.writing.is_none()), "the PNG was written");
    assert!(matches!(harness.state().export.status, Some(Ok(_))), "{:?}", harness.state().export.status);
    let image = image::open(&path).unwrap().to_rgba8();
    assert_eq!(image.dimensions(), (200, 90));
    let left = harness.state().render_view_image(0, 100, 90).unwrap();
    let right = harness.state().render_view_image(1, 100, 90).unwrap();
    assert_eq!(image::imageops::crop_imm(&image, 0, 0, 100, 90).to_image(), left);
    assert_eq!(image::imageops::crop_imm(&image, 100, 0, 100, 90).to_image(), right);
    assert_ne!(left, right, "stage 4 and stage 5 views");
}

#[test]
fn dragging_previews_at_lower_cost_and_refines_after() {
    let mut harness = harness(params(Stage::Composite));
    harness.set_render_every_step(true);
    // A target no frame meets: the drag goes down to the controller's floors
    // once the still frame's GPU time is in.
    harness.state_mut().viewport.quality.target_ms = 1.0;
    assert!(step_until(&mut harness, 200, |app| app.timing.last_gpu[0].is_some()), "the still frame is timed");
    let full = harness.state().viewport.size;
    let center = harness.state().viewport.rect.unwrap().center();
    harness.drag_at(center);
    harness.hover_at(center + egui::vec2(30.0, 0.0));
    harness.step();
    harness.hover_at(center + egui::vec2(40.0, 5.0));
    harness.step();
    let app = harness.state();
    assert!(app.viewport.interacting, "a drag on the view is an interaction");
    // The controller's scale: the view's width in points scaled, rounded
    // once (so within a pixel of the full-quality size scaled).
    let quality = app.interaction_quality();
    assert!(quality.scale < 1.0 && quality.steps < app.params.steps, "{quality:?}");
    for axis in 0..2 {
        let scaled = (full[axis] as f32 * app.effective_render_scale()).round() as u32;
        assert!(app.viewport.size[axis].abs_diff(scaled) <= 1, "{:?} is not {scaled} of {full:?}", app.viewport.size);
    }
    assert_eq!(app.preview(app.params.clone()).steps, quality.steps);
    harness.drop_at(center + egui::vec2(40.0, 5.0));
    harness.run();
    assert!(!harness.state().viewport.interacting);
    assert_eq!(harness.state().viewport.size, full, "full quality once the drag ends");
}

// ---- Ray inspector (the slice views are in tests/workbench_slices.rs) ----

use volwb::inspect::{self, pixel_at};
use volwb::reference::Scene;

/// Opens the inspector, then clicks at `uv` (fraction of `rect`).
fn click_view(harness: &mut Harness<'_, WorkbenchApp>, rect: egui::Rect, uv: egui::Vec2) {
    let pos = rect.min + uv * rect.size();
    harness.drag_at(pos);
    harness.run();
    harness.drop_at(pos);
    harness.run();
}

/// Ctrl+click at `uv` of `rect`: pins a ray even while the inspector is closed.
fn ctrl_click_view(harness: &mut Harness<'_, WorkbenchApp>, rect: egui::Rect, uv: egui::Vec2) {
    let pos = rect.min + uv * rect.size();
    let ctrl = egui::Modifiers::COMMAND;
    harness.event(egui::Event::ModifiersChanged(ctrl));
    harness.event(egui::Event::PointerMoved(pos));
    for pressed in [true, false] {
        harness.event(egui::Event::PointerButton { pos, button: egui::PointerButton::Primary, pressed, modifiers: ctrl });
    }
    harness.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    harness.run();
}

/// Two clicks at `pos` a frame apart: a double-click.
fn double_click(harness: &mut Harness<'_, WorkbenchApp>, pos: egui::Pos2) {
    // Half a second of frames first, so an earlier click does not make it a triple-click.
    for _ in 0..30 {
        harness.step();
    }
    harness.hover_at(pos);
    harness.step();
    for pressed in [true, false, true, false] {
        harness.event(egui::Event::PointerButton { pos, button: egui::PointerButton::Primary, pressed, modifiers: egui::Modifiers::NONE });
        harness.step();
    }
    harness.run();
}

#[test]
fn a_click_pins_only_while_the_inspector_is_open() {
    let mut harness = harness_sized(params(Stage::Composite), egui::vec2(1280.0, 720.0));
    let wide = harness.state().viewport.rect.unwrap();
    let camera = harness.state().params.camera.clone();
    // Closed inspector: a click does nothing to it, nor to the view's size or camera.
    click_view(&mut harness, wide, egui::vec2(0.4, 0.5));
    let app = harness.state();
    assert!(!app.inspector.open && app.inspector.pin.is_none(), "a plain click does not open the inspector");
    assert_eq!(app.viewport.rect, Some(wide));
    assert_eq!(app.params.camera, camera, "a click does not orbit");

    harness.key_press(egui::Key::I);
    harness.run();
    assert!(harness.state().inspector.open);
    let narrow = harness.state().viewport.rect.unwrap();

    // Open: a click pins; Close takes the pin and its overlay away.
    click_view(&mut harness, narrow, egui::vec2(0.45, 0.6));
    assert!(harness.state().inspector.pin.is_some(), "an open inspector pins the clicked ray");
    assert_eq!(harness.state().inspector.traces().len(), 1);
    harness.get_by_label("Close").click();
    harness.run();
    let app = harness.state();
    assert!(!app.inspector.open && app.inspector.pin.is_none() && app.inspector.traces().is_empty(), "closing clears the pin");
    assert_eq!(app.viewport.rect, Some(wide));

    // Ctrl+click pins and opens it.
    ctrl_click_view(&mut harness, wide, egui::vec2(0.45, 0.6));
    let app = harness.state();
    assert!(app.inspector.open && app.inspector.pin.is_some(), "Ctrl+click opens the inspector on the clicked ray");
}

#[test]
fn a_double_click_only_resets_the_camera() {
    // Frames 1/60 s apart (the harness's default 0.25 s puts the two clicks
    // further apart than egui's double-click window).
    let options = test_options(params(Stage::Composite));
    let mut harness = Harness::builder()
        .with_size(egui::vec2(1280.0, 720.0))
        .with_step_dt(1.0 / 60.0)
        .wgpu_setup(wgpu_setup())
        .build_eframe(move |cc| WorkbenchApp::new(cc, options));
    harness.run();
    let wide = harness.state().viewport.rect.unwrap();
    // A double-click only resets the camera, closed or open.
    harness.state_mut().params.camera.yaw_deg = 40.0;
    double_click(&mut harness, wide.center());
    let app = harness.state();
    assert_eq!(app.params.camera, volwb::params::Camera::default(), "double-click resets the view");
    assert!(!app.inspector.open && app.inspector.pin.is_none());
    harness.key_press(egui::Key::I);
    harness.run();
    assert!(harness.state().inspector.open);
    let narrow = harness.state().viewport.rect.unwrap();
    harness.state_mut().params.camera.yaw_deg = 40.0;
    double_click(&mut harness, narrow.center());
    let app = harness.state();
    assert_eq!(app.params.camera, volwb::params::Camera::default());
    assert!(app.inspector.pin.is_none(), "the double-click's first click pinned nothing in the end");
}

fn inspector_harness(stage: Stage) -> Harness<'static, WorkbenchApp> {
    let mut harness = harness_sized(params(stage), egui::vec2(1280.0, 720.0));
    harness.state_mut().inspector.open = true;
    harness.run();
    harness
}

#[test]
fn inspector_pins_the_clicked_pixel_and_agrees_with_the_gpu_view() {
    let mut harness = inspector_harness(Stage::Shadows);
    let rect = harness.state().viewport.rect.unwrap();
    let camera = harness.state().params.camera.clone();
    click_view(&mut harness, rect, egui::vec2(0.45, 0.6));
    harness.step();
    let app = harness.state();
    assert_eq!(app.params.camera, camera, "a click pins, it does not orbit");
    let traces = app.inspector.traces();
    assert_eq!(traces.len(), 1);
    let t = &traces[0].trace;
    let size = app.viewport.size;
    assert_eq!(t.size, size);
    // The pinned pixel is the one under the pointer.
    let uv = glam::DVec2::new(0.45, 0.6);
    assert_eq!(t.pixel, pixel_at(uv, size));
    assert!(t.hit.is_some() && t.samples.len() == app.params.steps as usize);
    // The same trace from scratch on the volume the app loaded.
    let volume = load::load(VOLUME).unwrap();
    let mips = MipChain::build(&volume);
    let scene = Scene::new(&volume, &mips, &app.params, size[0], size[1]);
    assert_eq!(&inspect::trace_pixel(&scene, t.pixel[0], t.pixel[1]), t);
    // The light ray shown is that of the strongest sample, and matches its illumination.
    let light = traces[0].light.as_ref().expect("stage 5 shows a light ray");
    let strongest = t.strongest_sample().unwrap();
    assert_eq!(traces[0].light_sample, Some(strongest));
    assert!((light.illumination - t.samples[strongest].illumination).abs() < 1e-12);
    // The GPU's pixel under the pin is the CPU reference's (within f32 rounding).
    let gpu = app.render_view_image(0, size[0], size[1]).unwrap();
    let g = gpu.get_pixel(t.pixel[0], t.pixel[1]).0;
    for c in 0..3 {
        assert!((g[c] as i32 - t.pixel_bytes[c] as i32).abs() <= 2, "GPU {g:?} vs inspector {:?}", t.pixel_bytes);
    }
    let _ = harness.get_by_label_contains("99 % opaque at");
    harness.snapshot("inspector_stage5");

    harness.key_press(egui::Key::Escape);
    harness.run();
    assert!(harness.state().inspector.pin.is_none() && harness.state().inspector.traces().is_empty());
}

#[test]
fn inspector_shows_what_mip_and_iso_chose_and_no_composite_contributions() {
    for stage in [Stage::Mip, Stage::Iso, Stage::Composite] {
        let mut harness = inspector_harness(stage);
        let rect = harness.state().viewport.rect.unwrap();
        // The middle of the house.
        click_view(&mut harness, rect, egui::vec2(0.5, 0.5));
        harness.step();
        let t = harness.state().inspector.traces()[0].trace.clone();
        let has = |text: &str| harness.query_by_label_contains(text).is_some();
        assert!(has("sample colour rgb"), "{stage:?}: the samples' colours");
        assert!(!has("x illumination"), "{stage:?}: illumination is stage 5's");
        assert_eq!(has("contribution to the pixel"), stage == Stage::Composite, "{stage:?}: only compositing adds samples up");
        match stage {
            Stage::Mip => {
                let i = t.chosen.expect("MIP chose a sample");
                let _ = harness.get_by_label_contains(&format!("chosen: sample {i} (the first with the largest f"));
            }
            Stage::Iso => {
                let hit = t.iso.as_ref().expect("the ray meets the house's surface");
                assert!(hit.sample > 0, "the box's entry is outside the house");
                let _ = harness.get_by_label_contains(&format!("bracket: sample {} (f", hit.sample - 1));
                assert_eq!(hit.bisection.len(), 8, "SPEC §7: eight bisection steps");
                for k in 1..=8 {
                    let _ = harness.get_by_label(&format!("step {k}"));
                }
                let _ = harness.get_by_label_contains(&format!("hit t {:.5}", hit.t));
                let _ = harness.get_by_label_contains("normal (");
            }
            _ => assert!(t.chosen.is_none() && t.iso.is_none()),
        }
        assert!(!has("n . L (shading)"), "{stage:?} unshaded: no n . L");
    }
    // Shading: n . L per sample, in the plot's legend.
    let mut harness = inspector_harness(Stage::Composite);
    harness.state_mut().params.shading = true;
    harness.run();
    let rect = harness.state().viewport.rect.unwrap();
    click_view(&mut harness, rect, egui::vec2(0.5, 0.5));
    harness.step();
    let t = harness.state().inspector.traces()[0].trace.clone();
    let bad: Vec<_> =
        t.samples.iter().filter(|s| !s.n_dot_l.is_some_and(|v| v.abs() <= 1.0 + 1e-9)).map(|s| (s.index, s.n_dot_l)).collect();
    assert!(bad.is_empty(), "n . L of every sample, within [-1, 1]: {bad:?}");
    assert!(t.samples.iter().any(|s| s.n_dot_l.is_some_and(|v| v != 0.0)), "some sample is lit from an angle");
    let _ = harness.get_by_label_contains("n . L (shading)");
}

#[test]
fn inspector_in_compare_mode_traces_the_same_pixel_in_every_view() {
    let options = AppOptions { compare: Some(Layout::Row(2)), ..test_options(params(Stage::Shadows)) };
    let mut harness = harness_with(options, egui::vec2(1280.0, 720.0));
    harness.state_mut().compare.settings.views[0].overrides.stage = Some(Stage::Composite);
    harness.state_mut().inspector.open = true;
    harness.run();
    let b = harness.state().compare.drawn[1].rect;
    click_view(&mut harness, b, egui::vec2(0.5, 0.62));
    harness.step();
    let app = harness.state();
    assert_eq!(app.inspector.pinned_view, 1);
    let traces = app.inspector.traces();
    assert_eq!(traces.iter().map(|t| t.view).collect::<Vec<_>>(), [0, 1]);
    let (a, b) = (&traces[0], &traces[1]);
    assert_eq!(a.trace.pixel, b.trace.pixel, "the same pixel in both views");
    assert_eq!((a.params.stage, b.params.stage), (Stage::Composite, Stage::Shadows));
    // Same camera and steps: the same samples; only stage 5 darkens them.
    assert_eq!(a.trace.samples.len(), b.trace.samples.len());
    for (sa, sb) in a.trace.samples.iter().zip(&b.trace.samples) {
        assert_eq!((sa.t, sa.rgba, sa.opacity), (sb.t, sb.rgba, sb.opacity));
        assert_eq!(sa.illumination, 1.0);
        assert!(sb.illumination <= 1.0);
    }
    assert!(b.trace.samples.iter().any(|s| s.illumination < 0.99), "the pinned ray is shadowed somewhere");
    assert!(a.light.is_none() && b.light.is_some());
    let _ = harness.get_by_label_contains("Views: A solid, B dashed");
}

#[test]
fn convergence_sweep_runs_in_the_background_and_matches_the_library() {
    use volwb::converge::{SweepParam, run_sweep};
    let mut harness = harness(params(Stage::Composite));
    {
        let c = &mut harness.state_mut().convergence;
        c.open = true;
        c.values = Some(vec![8, 16, 32, 64]);
        c.frames = 1;
        c.scale = 0.5;
    }
    harness.run();
    harness.get_by_label("Run").click();
    harness.run();
    assert!(harness.state().convergence.running.is_some() || !harness.state().convergence.results.is_empty());
    for _ in 0..600 {
        if harness.state().convergence.running.is_none() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
        harness.step();
    }
    harness.run();
    let app = harness.state();
    assert!(app.convergence.running.is_none(), "the sweep finished");
    assert_eq!(app.convergence.error, None);
    let result = &app.convergence.results[0];
    let values: Vec<u32> = result.sweep.points.iter().map(|p| p.value).collect();
    assert_eq!(values, [8, 16, 32, 64]);
    assert_eq!(result.sweep.reference, volwb::converge::SweepReference::Value(64));
    assert_eq!(result.size, app.viewport.size.map(|v| (v as f32 * 0.5).round() as u32));

    // The same sweep, headless, gives the same PSNRs.
    let volume = load::load(VOLUME).unwrap();
    let mips = MipChain::build(&volume);
    let mut offscreen = OffscreenRenderer::new_headless().unwrap();
    offscreen.set_volume(&volume, &mips).unwrap();
    let [w, h] = result.size;
    let direct = run_sweep(&mut offscreen, &app.params, w, h, SweepParam::Steps, &[8, 16, 32, 64], 1, &mut |_, _| true).unwrap();
    for (a, b) in result.sweep.points.iter().zip(&direct.points) {
        assert!((a.psnr_db - b.psnr_db).abs() < 0.01, "N {}: app {:.3} dB, library {:.3} dB", a.value, a.psnr_db, b.psnr_db);
    }
    assert!(result.sweep.points[0].psnr_db < result.sweep.points[2].psnr_db);

    // "Use" applies the cheapest value that is good enough.
    let suggestion = app.convergence.suggestion(&result.sweep).expect("some N reaches 40 dB");
    harness.get_by_label(&format!("Use {suggestion}")).click();
    harness.run();
    assert_eq!(harness.state().params.steps, suggestion);
}

#[test]
fn pin_stays_on_its_scene_point_when_the_inspector_narrows_the_view() {
    let mut harness = harness_sized(params(Stage::Composite), egui::vec2(1280.0, 720.0));
    assert!(!harness.state().inspector.open);
    let wide = harness.state().viewport.rect.unwrap();
    let uv = egui::vec2(0.42, 0.6);
    ctrl_click_view(&mut harness, wide, uv);
    harness.run();
    let app = harness.state();
    assert!(app.inspector.open, "Ctrl+click opens the inspector");
    let narrow = app.viewport.rect.unwrap();
    assert!(narrow.width() < wide.width() - 100.0, "the panel took room from the view");
    let pin = app.inspector.pin.unwrap();
    assert!((pin.x - uv.x as f64).abs() > 0.02, "the pin moved with the scene");
    let anchor = app.inspector.anchor_point().expect("the pin is anchored to a scene point");
    let t = &app.inspector.traces()[0].trace;
    assert_eq!(t.size, app.viewport.size);
    // The new pixel's ray passes within a pixel of the anchored point.
    let to_anchor = (anchor - t.origin).normalize();
    let pixel_angle = (90f64.to_radians() / t.size[1] as f64) * 1.5;
    assert!(to_anchor.angle_between(t.dir) < pixel_angle, "ray misses the anchor by {} rad", to_anchor.angle_between(t.dir));
}

#[test]
fn convergence_sweep_can_be_cancelled_and_keeps_the_previous_results() {
    let mut harness = harness(params(Stage::Composite));
    {
        let c = &mut harness.state_mut().convergence;
        c.open = true;
        c.values = Some(vec![8, 16]);
        c.frames = 1;
        c.scale = 0.25;
    }
    harness.run();
    // A first sweep runs to the end: the results to keep.
    harness.get_by_label("Run").click();
    harness.run();
    assert!(step_until(&mut harness, 12000, |app| app.convergence.running.is_none()), "the first sweep finished");
    let first = harness.state().convergence.results.clone();
    assert_eq!(first[0].sweep.points.iter().map(|p| p.value).collect::<Vec<_>>(), [8, 16]);

    // The second sweep holds in its progress report after the reference and
    // the first value's image, until the test has clicked Cancel: no timing.
    let (release, held) = std::sync::mpsc::channel::<()>();
    let (reached, at_hold) = std::sync::mpsc::channel::<usize>();
    let held = std::sync::Mutex::new(held);
    harness.state_mut().convergence.progress_hook = Some(Arc::new(move |done, _total| {
        if done == 2 {
            let _ = reached.send(done);
            let _ = held.lock().unwrap().recv();
        }
    }));
    harness.state_mut().convergence.values = Some(vec![8, 32]);
    harness.run();
    harness.get_by_label("Run").click();
    harness.run();
    assert_eq!(at_hold.recv_timeout(std::time::Duration::from_secs(300)), Ok(2), "the sweep reached the hold");
    assert!(harness.state().convergence.running.is_some(), "held, so still running");
    harness.get_by_label("Cancel").click();
    harness.run();
    release.send(()).unwrap();
    // The next report sees the cancel: the thread ends with it.
    assert!(step_until(&mut harness, 12000, |app| app.convergence.running.is_none()), "the cancelled sweep ended");
    let c = &harness.state().convergence;
    assert_eq!(c.error.as_deref(), Some("cancelled"));
    let kept: Vec<Vec<u32>> = c.results.iter().map(|r| r.sweep.points.iter().map(|p| p.value).collect()).collect();
    assert_eq!(kept, [vec![8, 16]], "the previous results stay");
    assert_eq!(c.results[0].sweep, first[0].sweep);
    let _ = harness.get_by_label("cancelled");
}

// ---- Issue 15: what a first-time user trips over ----

#[test]
fn progressive_frames_equal_one_pass_and_a_change_restarts_them() {
    let options = AppOptions { tiling: Tiling::Bands(5), ..test_options(params(Stage::Shadows)) };
    let mut harness = harness_with(options, egui::vec2(900.0, 600.0));
    harness.set_render_every_step(true);
    assert!(step_until(&mut harness, 20, |app| app.timing.view_progress[0].is_none()), "the first frame finishes");
    let before = frames_rendered(&harness);

    harness.state_mut().params.steps = 96;
    harness.step();
    harness.step();
    let progress = harness.state().timing.view_progress[0];
    assert!(matches!(progress, Some((done, 5)) if done < 5), "the frame comes in bands: {progress:?}");
    let _ = harness.get_by_label_contains("rendering in bands");
    // A change cancels the frame in progress and starts the new one.
    harness.state_mut().params.density = 12.0;
    harness.step();
    harness.step();
    assert!(
        matches!(harness.state().timing.view_progress[0], Some((1 | 2, 5))),
        "restarted: {:?}",
        harness.state().timing.view_progress[0]
    );
    assert!(step_until(&mut harness, 20, |app| app.timing.view_progress[0].is_none()), "the banded frame finishes");
    let app = harness.state();
    let [w, h] = app.viewport.size;
    let banded = app.read_view_image(0).unwrap();
    let one_pass = app.render_view_image(0, w, h).unwrap();
    assert_eq!(banded.dimensions(), (w, h));
    assert!(banded == one_pass, "the bands make the image of one pass ({:.1} dB)", psnr_rgb(&banded, &one_pass));
    assert!(frames_rendered(&harness) > before + 5, "five bands for the new frame, at least one for the cancelled one");
}

#[test]
fn a_banded_frame_finishes_on_its_own_at_the_size_it_began() {
    // The readouts a user sees (the Timing panel at its real height), and
    // no input at all while the bands come in: the app alone asks for the
    // frames that draw them.
    let options = AppOptions { stable_readouts: false, tiling: Tiling::Bands(5), ..test_options(params(Stage::Composite)) };
    let mut harness = harness_with(options, egui::vec2(1024.0, 720.0));
    harness.set_render_every_step(true);
    assert!(step_until(&mut harness, 40, |app| app.timing.view_progress[0].is_none() && app.timing.last_gpu[0].is_some()));
    harness.run();
    let size = harness.state().viewport.size;
    let before = frames_rendered(&harness);
    harness.state_mut().params.density = 12.0;
    harness.run();
    let app = harness.state();
    assert_eq!(app.timing.view_progress[0], None, "every band was drawn without input");
    assert_eq!(app.viewport.size, size, "the view kept its size while the bands came in");
    assert_eq!(frames_rendered(&harness), before + 5, "five bands, none of them drawn twice");
    let [w, h] = size;
    let banded = app.read_view_image(0).unwrap();
    let one_pass = app.render_view_image(0, w, h).unwrap();
    assert!(banded == one_pass, "the view shows the finished frame ({:.1} dB)", psnr_rgb(&banded, &one_pass));
}

#[test]
fn a_frame_at_a_new_size_comes_in_over_the_last_image_stretched() {
    let options = AppOptions { tiling: Tiling::Bands(5), ..test_options(params(Stage::Composite)) };
    let mut harness = harness_with(options, egui::vec2(1024.0, 720.0));
    let before = harness.state().read_view_image(0).unwrap();
    harness.set_size(egui::vec2(900.0, 640.0));
    // One UI frame: the first band of the frame at the new size.
    harness.step();
    let app = harness.state();
    assert!(matches!(app.timing.view_progress[0], None | Some((1, 5))), "{:?}", app.timing.view_progress[0]);
    let shown = app.read_shown_image(0).unwrap();
    let [w, h] = app.viewport.size;
    assert_ne!((w, h), before.dimensions(), "the view changed size");
    assert_eq!(shown.dimensions(), (w, h));
    // Below the first band: the previous image stretched (within its
    // resampling), not black.
    let stretched = image::imageops::resize(&before, w, h, image::imageops::FilterType::Triangle);
    let rows = |img: &image::RgbaImage| image::imageops::crop_imm(img, 0, h / 2, w, h / 2).to_image();
    let db = psnr_rgb(&rows(&shown), &rows(&stretched));
    assert!(db >= 25.0, "the lower half shows the last image ({db:.1} dB against it stretched)");
    assert!(harness.state().read_view_image(0).is_err(), "the frame at the new size is not finished yet");
    harness.run();
    let app = harness.state();
    let finished = app.read_view_image(0).unwrap();
    assert!(finished == app.render_view_image(0, w, h).unwrap(), "then the bands make the image of one pass");
}

#[test]
fn a_typed_value_applies_on_enter_and_says_when_clamped() {
    let mut harness = harness(params(Stage::Composite));
    harness.set_render_every_step(true);
    harness.run();
    let steps = harness.state().params.steps;
    let rendered = frames_rendered(&harness);
    harness
        .query_all_by_label("Steps N")
        .find(|n| n.accesskit_node().role() == egui::accesskit::Role::SpinButton)
        .expect("the steps number box")
        .click();
    harness.run();
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    harness.run();
    for text in ["9", "9", "9", "9", "9"] {
        harness.event(egui::Event::Text(text.to_owned()));
        harness.run();
    }
    assert_eq!(harness.state().params.steps, steps, "nothing applies while typing");
    assert_eq!(frames_rendered(&harness), rendered, "no frame is rendered per keystroke");
    harness.key_press(egui::Key::Enter);
    harness.run();
    let max = *volwb::params::limits::STEPS.end();
    assert_eq!(harness.state().params.steps, max, "applied on Enter, clamped to the range");
    let _ = harness.get_by_label_contains(&format!("99999 is out of range (1..{max}); clamped to {max}"));
    assert_eq!(frames_rendered(&harness), rendered + 1, "one frame for the applied value");
}

#[test]
fn timing_shows_the_latest_full_quality_frame_and_previews_apart() {
    let options = AppOptions { stable_readouts: false, ..test_options(params(Stage::Composite)) };
    let mut harness = harness_with(options, egui::vec2(1024.0, 720.0));
    harness.set_render_every_step(true);
    // A target no frame meets, so the drag surely draws at a lower quality.
    harness.state_mut().viewport.quality.target_ms = 1.0;
    let center = harness.state().viewport.rect.unwrap().center();
    harness.drag_at(center);
    for dx in [10.0, 20.0, 30.0] {
        harness.hover_at(center + egui::vec2(dx, 0.0));
        harness.step();
    }
    assert!(harness.state().viewport.interacting);
    harness.drop_at(center + egui::vec2(30.0, 0.0));
    let full_size = {
        harness.step();
        harness.state().viewport.size
    };
    let arrived = step_until(&mut harness, 200, |app| {
        app.timing.last_preview_gpu[0].is_some() && app.timing.last_gpu[0].is_some_and(|t| t.size == full_size) && !app.viewport.interacting
    });
    assert!(arrived, "both times arrive");
    harness.run();
    let app = harness.state();
    let (full, preview) = (app.timing.last_gpu[0].unwrap(), app.timing.last_preview_gpu[0].unwrap());
    assert!(!full.preview && preview.preview);
    assert_ne!(preview.size, full.size, "the preview is at a lower scale");
    let headline = format!(
        "GPU raymarch, view, full quality at {}x{}: {}",
        full.size[0],
        full.size[1],
        volwb::app::view::timing::frame_time_text(Some(full), None, true)
    );
    let _ = harness.get_by_label(&headline);
    let _ = harness.get_by_label(&format!("Drag preview (interaction quality): {:.2} ms", preview.ms));
}

#[test]
fn compare_captions_and_headline_name_their_view() {
    let options = AppOptions { stable_readouts: false, compare: Some(Layout::Grid), ..test_options(params(Stage::Composite)) };
    let mut harness = harness_with(options, egui::vec2(1280.0, 720.0));
    harness.set_render_every_step(true);
    assert!(step_until(&mut harness, 200, |app| app.timing.last_gpu.iter().all(Option::is_some)), "every view is timed");
    harness.run();
    let app = harness.state();
    for (i, name) in ["A", "B", "C", "D"].into_iter().enumerate() {
        let t = app.timing.last_gpu[i].unwrap();
        let _ = harness.get_by_label_contains(&format!("GPU raymarch, view {name}, full quality at {}x{}", t.size[0], t.size[1]));
    }
}

#[test]
fn a_failed_start_up_load_falls_back_and_wraps_its_error() {
    let dir = tempfile::tempdir().unwrap();
    let long = dir.path().join(format!("{}/a-volume-with-a-rather-long-name-that-does-not-exist.raw", "nested-folder-name".repeat(6)));
    let options = AppOptions { volume: long.display().to_string(), ..test_options(params(Stage::Composite)) };
    let mut harness = harness_with(options, egui::vec2(1024.0, 720.0));
    harness.step();
    let app = harness.state();
    assert_eq!(
        app.volumes.info.as_ref().map(|v| v.source.as_str()),
        Some(volwb::app::DEFAULT_VOLUME),
        "the default volume instead of a dark view"
    );
    let error = app.volumes.load_error.clone().expect("the error stays shown");
    assert!(error.contains("a-volume-with-a-rather-long-name") && error.contains("instead"), "{error}");
    let view = app.viewport.rect.unwrap();
    let plate = harness.get_by_label_contains("Could not open: ");
    let r = plate.rect();
    assert!(view.contains_rect(r), "the error {r:?} lies inside the view {view:?}");
    assert!(r.height() > 3.0 * 14.0, "the message wraps onto several lines: {r:?}");
    // Issue 25: the message can be dismissed; the fallback volume stays.
    harness.get_by_label("Dismiss").click();
    harness.run();
    assert!(harness.state().volumes.load_error.is_none());
    assert!(harness.query_by_label_contains("Could not open: ").is_none(), "the error plate is gone");
    assert_eq!(harness.state().volumes.info.as_ref().map(|v| v.source.as_str()), Some(volwb::app::DEFAULT_VOLUME));
}

/// Issue 25: every start-up failure of a file the command line names (here a
/// preset that does not parse) opens the window as a failed volume load does:
/// the default volume, and the error over the view until dismissed.
#[test]
fn a_bad_preset_at_start_up_opens_the_window_with_its_error() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "density = -3").unwrap();
    let cli = volwb::app::start::StartArgs { preset: Some(bad), ..Default::default() };
    let from_cli = volwb::app::start::options_from_cli(cli).expect("the window opens");
    let options = AppOptions { volume: from_cli.volume, start_error: from_cli.start_error, ..test_options(params(Stage::Composite)) };
    let mut harness = harness_with(options, egui::vec2(1024.0, 720.0));
    harness.step();
    assert_eq!(harness.state().volumes.info.as_ref().map(|v| v.source.as_str()), Some(volwb::app::DEFAULT_VOLUME));
    let text = harness.state().volumes.load_error.clone().expect("the error is shown");
    assert!(text.contains("bad.toml") && text.contains("density") && text.contains("instead"), "{text}");
    let _ = harness.get_by_label_contains("Could not open: ");
    harness.get_by_label("Dismiss").click();
    harness.run();
    assert!(harness.query_by_label_contains("Could not open: ").is_none(), "the error plate is gone");
}

/// Issue 27: `volwb VOLUME --preset P` where P names another volume shows
/// P's parameters on VOLUME, and that is the preset as loaded: not "modified".
#[test]
fn a_preset_on_the_volume_given_beside_it_is_not_modified() {
    use clap::Parser;
    let preset = project_preset("ct-bone.toml");
    let zarr = "data/zarr/headsq-v04.ome.zarr";
    let cli = volwb::cli::Cli::parse_from([
        std::ffi::OsStr::new("volwb"),
        std::ffi::OsStr::new(zarr),
        std::ffi::OsStr::new("--preset"),
        preset.as_os_str(),
    ]);
    let from_cli = volwb::app::start::options_from_cli(&cli).unwrap();
    assert_eq!(from_cli.volume, zarr, "the volume given wins over the preset's");
    let options =
        AppOptions { volume: from_cli.volume.clone(), preset_path: from_cli.preset_path.clone(), ..test_options(from_cli.params) };
    let harness = harness_with(options, egui::vec2(1024.0, 720.0));
    let app = harness.state();
    assert_eq!(app.volumes.spec.as_deref(), Some(zarr));
    assert_eq!(app.volumes.load_error, None);
    assert!(!app.preset_dirty(), "the preset as loaded, on the volume asked for");
    let _ = harness.get_by_label("Loaded: ct-bone");
    assert!(harness.query_by_label_contains("modified").is_none());
}

#[test]
fn a_toml_argument_opens_as_a_preset_with_its_volume() {
    use clap::Parser;
    let preset = project_preset("5-shadows.toml");
    let cli = volwb::cli::Cli::parse_from([std::ffi::OsStr::new("volwb"), preset.as_os_str()]);
    let from_cli = volwb::app::start::options_from_cli(&cli).unwrap();
    let options = AppOptions { volume: VOLUME.to_owned(), ..test_options(from_cli.params.clone()) };
    let options = AppOptions { preset_path: from_cli.preset_path.clone(), ..options };
    let harness = harness_with(options, egui::vec2(1024.0, 720.0));
    let app = harness.state();
    assert_eq!(app.presets.loaded.as_ref().map(|l| l.path.clone()), Some(preset.clone()), "the preset is the loaded one");
    assert_eq!(app.params, volwb::preset::load(&preset).unwrap());
    assert!(!app.preset_dirty());
    let _ = harness.get_by_label("Loaded: 5-shadows");

    // With --preset too, the error says what to do.
    let cli = volwb::cli::Cli::parse_from([
        std::ffi::OsStr::new("volwb"),
        std::ffi::OsStr::new("--preset"),
        preset.as_os_str(),
        preset.as_os_str(),
    ]);
    let err = volwb::app::start::options_from_cli(&cli).unwrap_err().to_string();
    assert!(err.contains("--preset"), "{err}");
    // And a .toml handed to the volume loader says it is a preset.
    let loaded = volwb::app::volumes::loader::load_now(&preset.display().to_string());
    let err = loaded.result.err().expect("not a volume").to_string();
    assert!(err.contains("is a preset") && err.contains("--preset"), "{err}");
}

#[test]
fn the_panel_warns_when_shadows_read_a_level_coarser_than_8_cubed() {
    let coarse = RenderParams { shadow_mip: 4, ..params(Stage::Shadows) };
    let shadowed = harness(coarse);
    // house64, level 4: 4^3.
    let _ = shadowed.get_by_label("level 4 is 4 x 4 x 4");
    let _ = shadowed.get_by_label_contains("Coarse shadows: level 4 has only 4 texels a side");
    let fine = harness_sized(params(Stage::Shadows), egui::vec2(1024.0, 720.0));
    assert!(fine.query_by_label_contains("Coarse shadows").is_none(), "level 2 (16^3) is fine");
    // Stage 4 reads no shadow level: the same coarse level says nothing.
    let unshadowed = harness(RenderParams { shadow_mip: 4, ..params(Stage::Composite) });
    let _ = unshadowed.get_by_label("level 4 is 4 x 4 x 4");
    assert!(unshadowed.query_by_label_contains("Coarse shadows").is_none(), "no shadow rays at stage 4");
    // Level 0 cannot be lowered: a thin volume's level 0 gets no advice.
    assert!(volwb::app::panels::shadow_level_warning(0, [16, 16, 5]).is_none());
    assert!(volwb::app::panels::shadow_level_warning(1, [8, 8, 2]).is_some());
}

#[test]
fn the_side_panel_fits_1280x800_with_its_sections_and_stays_put_with_compare() {
    let mut harness = harness_sized(params(Stage::Composite), egui::vec2(1280.0, 800.0));
    harness.step();
    let header = |h: &Harness<'_, WorkbenchApp>, title: &str| {
        h.query_all_by_label(title)
            .map(|n| n.rect())
            .min_by(|a, b| a.min.x.total_cmp(&b.min.x))
            .unwrap_or_else(|| panic!("no section {title}"))
    };
    let before: Vec<egui::Rect> = volwb::app::panels::SECTIONS.iter().map(|t| header(&harness, t)).collect();
    for (title, r) in volwb::app::panels::SECTIONS.iter().zip(&before) {
        assert!(r.max.y <= 800.0, "section {title} is on screen without scrolling: {r:?}");
    }
    harness.snapshot("workbench_panel_1280x800");
    // Compare on: nothing above its section moves.
    harness.key_press(egui::Key::C);
    harness.run();
    assert!(harness.state().compare.enabled);
    let after: Vec<egui::Rect> = volwb::app::panels::SECTIONS.iter().map(|t| header(&harness, t)).collect();
    assert_eq!(before, after, "the panel does not jump");
    // A section opened stays open.
    harness.get_by_label("Light").click();
    harness.run();
    let _ = harness.get_by_label_contains("towards the light");
    harness.key_press(egui::Key::C);
    harness.run();
    let _ = harness.get_by_label_contains("towards the light");
}

#[test]
fn the_path_field_completes_folders_and_opens_what_is_typed() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("volumes")).unwrap();
    let file = dir.path().join("volumes/house64");
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join("data/house64"), &file).unwrap();
    std::fs::write(dir.path().join("notes.txt"), b"").unwrap();
    let mut harness = harness(params(Stage::Composite));
    // A click on Open... without a desktop dialog says why (this machine has no D-Bus session).
    if volwb::app::volumes::path_field::no_dialog_reason().is_some() {
        harness.get_by_label("Open...").click();
        harness.run();
        let _ = harness.get_by_label_contains("No desktop file dialog");
    }
    harness.get_by_label("Path").click();
    harness.run();
    harness.event(egui::Event::Text(format!("{}/vo", dir.path().display())));
    harness.run();
    assert!(harness.query_by_label("notes.txt").is_none(), "only what matches the typed name");
    harness.get_by_label("volumes/").click();
    harness.run();
    assert_eq!(harness.state().volumes.path_field.text, format!("{}/volumes/", dir.path().display()));
    harness.get_by_label("house64").click();
    wait_for_loads(&mut harness);
    let app = harness.state();
    assert_eq!(app.volumes.spec.as_deref(), Some(file.display().to_string().as_str()), "the clicked file is opened");
    assert_eq!(app.volumes.load_error, None);

    // Typing a path and pressing Enter opens it.
    harness.get_by_label("Path").click();
    harness.run();
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    harness.event(egui::Event::Text("builtin:house32".to_owned()));
    harness.run();
    harness.key_press(egui::Key::Enter);
    wait_for_loads(&mut harness);
    assert_eq!(harness.state().volumes.spec.as_deref(), Some("builtin:house32"));
    // And the recent list has both.
    assert_eq!(harness.state().volumes.recent.entries[..2], ["builtin:house32".to_owned(), file.display().to_string()]);
}

/// A scalar CT in the workbench: the TF section with its editor over the
/// histogram, stages 4 and 5 through the TF, and the view's pixels equal to
/// the offscreen renderer's for the same parameters (same pass, same bytes).
#[test]
fn a_ct_renders_through_its_tf_at_stages_4_and_5_with_the_editor() {
    let preset = volwb::preset::load(&project_preset("ct-bone.toml")).unwrap();
    let volume_spec = data_file("scalar/headsq/quarter.nhdr");
    let mut results = Vec::new();
    for stage in [Stage::Composite, Stage::Shadows] {
        // Fewer samples than the preset: a software adapter renders the tall
        // view while other tests run, inside the harness's wait.
        let p = RenderParams { stage, volume: None, steps: 64, shadow_steps: 4, ..preset.clone() };
        let options = AppOptions { volume: volume_spec.clone(), ..test_options(p.clone()) };
        // Tall enough for the TF section under the others.
        let mut harness = harness_with(options, egui::vec2(760.0, 1150.0));
        harness.step();
        let _ = harness.get_by_label("Transfer function");
        let _ = harness.get_by_label_contains("window (left/right) and level (up/down)");
        let screen = harness.render().expect("render");
        let app = harness.state();
        let rect = app.viewport.rect.expect("view drawn");
        let [w, h] = app.viewport.size;
        let view = image::imageops::crop_imm(&screen, rect.min.x.round() as u32, rect.min.y.round() as u32, w, h).to_image();
        let volume = load::load(&volume_spec).unwrap();
        let mips = MipChain::build(&volume);
        let mut offscreen = OffscreenRenderer::new_headless().unwrap();
        offscreen.set_volume(&volume, &mips).unwrap();
        let expected = offscreen.render(&app.params, w, h).unwrap();
        assert_eq!(volwb::metrics::max_abs_diff_rgb(&view, &expected), 0, "{}: the view is the offscreen pass", stage.name());
        results.push(harness.try_snapshot(format!("workbench_ct_{}", stage.name())));
    }
    for r in results {
        r.unwrap();
    }
}

/// A TF edit re-renders the view (one frame), and undo brings the TF back.
#[test]
fn a_tf_edit_re_renders_and_undoes_in_one_step() {
    let preset = volwb::preset::load(&project_preset("ct-bone.toml")).unwrap();
    let options = AppOptions { volume: data_file("scalar/headsq/quarter.nhdr"), ..test_options(RenderParams { volume: None, ..preset }) };
    let mut harness = harness_with(options, egui::vec2(1100.0, 900.0));
    harness.step();
    harness.render().unwrap();
    let before = frames_rendered(&harness);
    assert!(before >= 1, "the first frame renders");
    let original = harness.state().params.transfer.clone();
    harness.state_mut().params.transfer.range = Some([1300.0, 2000.0]);
    harness.step();
    harness.render().unwrap();
    assert_eq!(frames_rendered(&harness), before + 1, "one new frame for the edit");
    for _ in 0..3 {
        harness.step();
    }
    harness.state_mut().undo();
    harness.step();
    assert_eq!(harness.state().params.transfer, original);
}

/// The Surface and lighting section: iso value, shading and the lighting
/// coefficients, with the iso stage drawn behind it.
#[test]
fn snapshot_of_the_lighting_panel_at_the_iso_stage() {
    let mut harness = harness_sized(RenderParams { iso_value: Some(0.4), ..params(Stage::Iso) }, egui::vec2(1024.0, 900.0));
    harness.get_by_label("Surface and lighting").click();
    harness.run();
    assert!(harness.query_all_by_label("Shininess").count() >= 1);
    let _ = harness.get_by_label("Shade composite and shadows");
    assert!(harness.query_by_label_contains("outside the data").is_none(), "0.4 is a valid alpha");
    harness.state_mut().params.iso_value = Some(3.0);
    harness.run();
    let _ = harness.get_by_label_contains("iso value 3 is outside the data");
    harness.state_mut().params.iso_value = Some(0.4);
    harness.run();
    harness.snapshot("workbench_lighting_panel_iso");
}

/// A file of `data/`, relative to the crate (tests run there), so snapshots
/// show the same path on every machine.
fn data_file(name: &str) -> String {
    format!("data/{name}")
}

/// The iso stage on a CT: the iso value is marked on the TF histogram (snapshot).
#[test]
fn the_iso_value_is_marked_on_the_tf_histogram() {
    let preset = volwb::preset::load(&project_preset("8-iso.toml")).unwrap();
    let options =
        AppOptions { volume: data_file("scalar/headsq/quarter.nhdr"), ..test_options(RenderParams { volume: None, steps: 96, ..preset }) };
    let mut harness = harness_with(options, egui::vec2(760.0, 1000.0));
    harness.step();
    let _ = harness.get_by_label("Transfer function");
    assert_eq!(harness.state().params.effective_iso_value(Some([0.0, 3926.0])), 1500.0);
    harness.snapshot("workbench_ct_iso_marker");
}

/// The course's stage 5 preset picks its shadow level from the volume's size
/// (`shadow_mip_auto`): 16^3 of house64, so no coarse-shadow warning.
#[test]
fn the_stage_5_preset_reads_a_16_cubed_level_of_house64() {
    let preset = volwb::preset::load(&project_preset("5-shadows.toml")).unwrap();
    assert!(preset.shadow_mip_auto);
    let harness = harness(preset);
    let _ = harness.get_by_label("level 2 is 16 x 16 x 16");
    assert!(harness.query_by_label_contains("Coarse shadows").is_none());
}

/// Every registry row with a generic control has one in its section, and
/// every overridable row one per compare view.
#[test]
fn the_panel_has_a_control_for_every_registry_row() {
    use volwb::registry::{Control, PARAMS, Section};
    let mut harness = harness_sized(params(Stage::Composite), egui::vec2(1024.0, 1800.0));
    for title in ["Surface and lighting", "Acceleration"] {
        harness.get_by_label(title).scroll_to_me();
        harness.run();
        harness.get_by_label(title).click();
        harness.run();
    }
    for row in PARAMS.iter().filter(|r| r.is_generic() && r.section != Section::None && r.control != Control::Custom) {
        assert!(harness.query_all_by_label(row.label).count() >= 1, "no control labelled {:?} for {}", row.label, row.key);
    }
    harness.state_mut().compare.enabled = true;
    harness.run();
    harness.get_by_label("Compare views").scroll_to_me();
    harness.run();
    harness.get_by_label("Compare views").click();
    harness.run();
    for row in volwb::registry::compare_rows() {
        assert!(harness.query_all_by_label(row.label).count() >= 3, "no override of {} in views A and B", row.key);
    }
}

/// The Acceleration section: the render scale, then the registry's
/// acceleration keys (jitter and its seed, early termination and its
/// threshold, skipping, macrocell size, light-volume size).
#[test]
fn snapshot_of_the_acceleration_panel() {
    let accel = volwb::params::Accel { jitter: true, ..Default::default() };
    let mut harness = harness_sized(RenderParams { accel, ..params(Stage::Composite) }, egui::vec2(1024.0, 1000.0));
    harness.get_by_label("Acceleration").click();
    harness.run();
    let _ = harness.get_by_label("Jitter seed");
    let _ = harness.get_by_label("Macrocell size");
    harness.snapshot("workbench_acceleration_panel");
}

// ---- SPEC §8 in the workbench: crop box, clip planes, labels ----

use volwb::cut::{ClipPlane, Crop};

const HEADSQ: &str = "data/scalar/headsq/quarter.nhdr";
const HEADSQ_LABELS: &str = "data/scalar/headsq_labels.nii.gz";

/// headsq with its label volume, `params` on top.
fn labels_harness(params: RenderParams) -> Harness<'static, WorkbenchApp> {
    let params = RenderParams { label_volume: Some(HEADSQ_LABELS.to_owned()), ..params };
    let mut harness = harness_with(AppOptions { volume: HEADSQ.to_owned(), ..test_options(params) }, egui::vec2(1024.0, 720.0));
    assert!(harness.state().label_volume().is_some(), "labels attached: {:?}", harness.state().labels.error);
    harness.run();
    harness
}

/// Collapses the sections above "Cut and labels" (which a label volume opened).
fn open_cut_section(harness: &mut Harness<'_, WorkbenchApp>) {
    for title in ["Presets", "Volume", "Stage", "Raymarch", "Transfer function"] {
        let header = harness.query_all_by_label(title).min_by(|a, b| a.rect().min.x.total_cmp(&b.rect().min.x));
        if let Some(header) = header {
            header.click();
            harness.run();
        }
    }
    let _ = harness.get_by_label("Crop box");
}

/// The view's pixels as the harness renders them.
fn view_pixels(harness: &mut Harness<'_, WorkbenchApp>) -> image::RgbaImage {
    harness.step();
    let screen = harness.render().expect("render");
    let rect = harness.state().viewport.rect.expect("view drawn");
    let [w, h] = harness.state().viewport.size;
    image::imageops::crop_imm(&screen, rect.min.x.round() as u32, rect.min.y.round() as u32, w, h).to_image()
}

fn cut_params() -> RenderParams {
    RenderParams {
        crop: Crop { min: glam::Vec3::new(0.1, 0.0, 0.0), max: glam::Vec3::new(0.9, 1.0, 0.8) },
        clip: vec![ClipPlane { normal: glam::Vec3::new(0.0, 0.0, 1.0), offset: 0.2 }],
        labels: volwb::cut::Labels {
            names: vec![(1, "skin".to_owned()), (3, "brain".to_owned())],
            hidden: vec![12],
            opacity: vec![(2, 0.5)],
            ..Default::default()
        },
        ..params(Stage::Composite)
    }
}

#[test]
fn snapshot_of_the_cut_and_labels_section() {
    let mut harness = labels_harness(cut_params());
    open_cut_section(&mut harness);
    let _ = harness.get_by_label("Crop x min");
    let _ = harness.get_by_label("Plane 1 offset");
    let labels = harness.state().label_volume().unwrap().clone();
    for &(l, _) in labels.counts.iter().filter(|(l, _)| *l >= 1) {
        let _ = harness.get_by_label(&format!("Show label {l}"));
    }
    harness.remove_cursor();
    harness.run();
    harness.snapshot("workbench_cut_and_labels");
}

/// Presses at `from`, moves to `to` in `steps` frames, releases (Shift held when `shift`).
fn drag_with(harness: &mut Harness<'_, WorkbenchApp>, from: egui::Pos2, to: egui::Pos2, steps: usize, shift: bool) {
    let modifiers = if shift { egui::Modifiers::SHIFT } else { egui::Modifiers::NONE };
    harness.event(egui::Event::ModifiersChanged(modifiers));
    harness.hover_at(from);
    harness.step();
    harness.event(egui::Event::PointerButton { pos: from, button: egui::PointerButton::Primary, pressed: true, modifiers });
    harness.step();
    for k in 1..=steps {
        harness.event(egui::Event::PointerMoved(from + (to - from) * (k as f32 / steps as f32)));
        harness.step();
    }
    harness.event(egui::Event::PointerButton { pos: to, button: egui::PointerButton::Primary, pressed: false, modifiers });
    harness.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    harness.run();
}

#[test]
fn dragging_a_crop_handle_moves_its_face_and_not_the_camera() {
    // house64 from the front: +x is to the right on screen.
    let start = Crop { min: glam::Vec3::ZERO, max: glam::Vec3::new(1.0, 1.0, 0.9) };
    let mut harness = harness(RenderParams { crop: start, ..params(Stage::Composite) });
    harness.step();
    assert!(harness.state().cut.crop_enabled, "a preset's crop box turns the toggle on");
    let camera = harness.state().params.camera.clone();
    let handle = harness.state().crop_handle_pos(0, true).expect("the +x face's handle is in the view");
    // The box spans 2 world units; at distance 3 with a 90 degree field of
    // view the face centre moves by about a third of the view's half height per unit.
    drag_with(&mut harness, handle, handle - egui::vec2(60.0, 0.0), 6, false);
    let app = harness.state();
    assert_eq!(app.params.camera, camera, "the handle's drag does not orbit the camera");
    let max_x = app.params.crop.max.x;
    assert!(max_x < 0.95 && max_x > 0.5, "the +x face moved left: {max_x}");
    assert_eq!((app.params.crop.min, app.params.crop.max.y, app.params.crop.max.z), (start.min, 1.0, 0.9), "only that face moved");
    assert_eq!(app.cut.crop_box, app.params.crop);
    // Far to the right: clamped to the volume.
    let handle = app.crop_handle_pos(0, true).unwrap();
    drag_with(&mut harness, handle, handle + egui::vec2(200.0, 0.0), 4, false);
    assert_eq!(harness.state().params.crop.max.x, 1.0, "clamped to the volume");
    // Shift snaps to whole voxels (64 across).
    let handle = harness.state().crop_handle_pos(0, false).unwrap();
    drag_with(&mut harness, handle, handle + egui::vec2(37.0, 0.0), 3, true);
    let min_x = harness.state().params.crop.min.x;
    assert!(min_x > 0.0 && ((min_x * 64.0) - (min_x * 64.0).round()).abs() < 1e-4, "snapped: {min_x}");
    // One undo step per drag.
    harness.state_mut().undo();
    assert_eq!(harness.state().params.crop.min.x, 0.0);
}

#[test]
fn hiding_a_label_changes_the_parameters_and_the_view() {
    let mut harness = labels_harness(params(Stage::Composite));
    open_cut_section(&mut harness);
    let before = view_pixels(&mut harness);
    let labels = harness.state().label_volume().unwrap().clone();
    let (largest, _) = *labels.counts.iter().filter(|(l, _)| *l >= 1).max_by_key(|(_, n)| *n).expect("labels present");
    harness.get_by_label(&format!("Show label {largest}")).click();
    harness.run();
    assert_eq!(harness.state().params.labels.hidden, vec![largest]);
    let after = view_pixels(&mut harness);
    let diff = volwb::metrics::max_abs_diff_rgb(&before, &after);
    assert!(diff > 0, "hiding label {largest} re-renders the view");
    // Undo shows it again, and the view with it.
    harness.state_mut().undo();
    assert!(harness.state().params.labels.hidden.is_empty());
    let again = view_pixels(&mut harness);
    assert_eq!(volwb::metrics::max_abs_diff_rgb(&before, &again), 0);
}

#[test]
fn a_label_volume_of_the_wrong_size_says_so_and_keeps_the_labels() {
    let mut harness = labels_harness(params(Stage::Composite));
    let wrong = "data/scalar/BallBinary30x30x30_gz.nrrd";
    harness.state_mut().open_labels(wrong);
    harness.run();
    let app = harness.state();
    let error = app.labels.error.as_deref().expect("an error");
    assert!(!error.contains('\n'), "one line: {error}");
    assert!(error.contains(wrong) && error.contains("quarter.nhdr") && error.contains("[30, 30, 30]"), "{error}");
    assert_eq!(app.label_volume().unwrap().source, HEADSQ_LABELS, "the previous labels stay");
    assert_eq!(app.params.label_volume.as_deref(), Some(HEADSQ_LABELS));
    open_cut_section(&mut harness);
    let _ = harness.get_by_label_contains("[30, 30, 30]");

    // A preset naming it changes nothing either.
    let dir = tempfile::tempdir().unwrap();
    let preset = dir.path().join("wrong-labels.toml");
    let abs = |p: &str| std::path::absolute(p).unwrap().display().to_string();
    std::fs::write(&preset, format!("volume = {:?}\nlabel_volume = {:?}\ndensity = 3.0\n", abs(HEADSQ), abs(wrong))).unwrap();
    let density = harness.state().params.density;
    harness.state_mut().load_preset(&preset);
    wait_for_loads(&mut harness);
    let app = harness.state();
    assert!(app.presets.error.as_deref().is_some_and(|e| e.contains("Not loaded, nothing changed") && e.contains("[30, 30, 30]")));
    assert_eq!(app.params.density, density);
    assert_eq!(app.label_volume().unwrap().source, HEADSQ_LABELS);

    // Clear labels, then a preset with the right ones attaches them.
    harness.state_mut().clear_labels();
    assert!(harness.state().label_volume().is_none() && harness.state().params.label_volume.is_none());
    std::fs::write(&preset, format!("volume = {:?}\nlabel_volume = {:?}\ndensity = 3.0\n", abs(HEADSQ), abs(HEADSQ_LABELS))).unwrap();
    harness.state_mut().load_preset(&preset);
    wait_for_loads(&mut harness);
    let app = harness.state();
    assert_eq!(app.presets.error, None);
    assert_eq!(app.params.density, 3.0);
    assert!(app.label_volume().is_some());
    assert!(!app.preset_dirty(), "the preset as loaded");
}

// ---- SPEC §8 gradient opacity in the TF section ----

#[test]
fn gradient_opacity_adds_a_curve_over_the_gradient_histogram() {
    let mut harness =
        harness_with(AppOptions { volume: HEADSQ.to_owned(), ..test_options(params(Stage::Composite)) }, egui::vec2(1024.0, 720.0));
    harness.run();
    for title in ["Presets", "Volume", "Stage", "Raymarch"] {
        let header = harness.query_all_by_label(title).min_by(|a, b| a.rect().min.x.total_cmp(&b.rect().min.x)).unwrap();
        header.click();
        harness.run();
    }
    let before = view_pixels(&mut harness);
    harness.get_by_label("Gradient opacity").click();
    harness.run();
    let curve = harness.state().params.transfer.gradient_opacity.clone();
    assert_eq!(curve, Some(volwb::app::transfer::gradient::DEFAULT_CURVE.to_vec()));
    assert!(harness.state().preset_dirty() || harness.state().presets.loaded.is_none());
    let flat = view_pixels(&mut harness);
    assert!(volwb::metrics::psnr_rgb(&before, &flat) >= IDENTICAL_PSNR_DB, "a factor of 1 changes nothing");
    // Drag the first point (g = 0) from factor 1 down to 0: flat regions fade.
    let plot = harness.state().transfer_ui.gradient.plot.expect("the curve is drawn");
    drag_with(&mut harness, plot.left_top(), plot.left_bottom() + egui::vec2(0.0, 10.0), 4, false);
    let curve = harness.state().params.transfer.gradient_opacity.clone().unwrap();
    assert_eq!(curve.len(), 2);
    assert_eq!(curve[0], [0.0, 0.0], "the point went to factor 0 and stays at g = 0");
    let faded = view_pixels(&mut harness);
    assert!(volwb::metrics::max_abs_diff_rgb(&flat, &faded) > 0, "the view re-renders with the curve");
    // A double-click adds a point, a right-click removes it.
    let at = plot.left_top() + egui::vec2(0.5 * plot.width(), 0.3 * plot.height());
    // Both clicks in one frame: the harness's frames are a quarter second apart.
    harness.hover_at(at);
    harness.step();
    let button =
        |pressed| egui::Event::PointerButton { pos: at, button: egui::PointerButton::Primary, pressed, modifiers: egui::Modifiers::NONE };
    harness.input_mut().events.extend([button(true), button(false), button(true), button(false)]);
    harness.run();
    assert_eq!(harness.state().params.transfer.gradient_opacity.as_ref().unwrap().len(), 3);
    harness.remove_cursor();
    harness.step();
    harness.snapshot("workbench_gradient_opacity");
    harness.hover_at(at);
    harness.step();
    for pressed in [true, false] {
        harness.event(egui::Event::PointerButton {
            pos: at,
            button: egui::PointerButton::Secondary,
            pressed,
            modifiers: egui::Modifiers::NONE,
        });
        harness.step();
    }
    harness.run();
    assert_eq!(harness.state().params.transfer.gradient_opacity.as_ref().unwrap().len(), 2);
}

// ---- SPEC §8 time: a 4D volume's frames ----

/// Four frames of 32^3: a ball of 100 in 0 that moves along x, frame by frame.
fn moving_ball() -> volwb::volume::Volume {
    let n = 32usize;
    let frames = (0..4)
        .map(|k| {
            let cx = 8.0 + 5.0 * k as f32;
            (0..n * n * n)
                .map(|i| {
                    let (x, y, z) = ((i % n) as f32, ((i / n) % n) as f32, (i / (n * n)) as f32);
                    if (x - cx).powi(2) + (y - 16.0).powi(2) + (z - 16.0).powi(2) < 36.0 { 100.0 } else { 0.0 }
                })
                .collect()
        })
        .collect();
    volwb::volume::Volume::series([32; 3], frames, "moving-ball")
}

#[test]
fn a_4d_volume_steps_and_plays_its_frames() {
    // The loaders open a 4D file's first volume for now: the series is made here.
    let mut harness = harness(params(Stage::Composite));
    let prepared = volwb::volume::prepared::PreparedVolume::new(moving_ball());
    harness.state_mut().finish_load(volwb::app::volumes::loader::Loaded { spec: "moving-ball".into(), result: Ok(prepared), seconds: 0.0 });
    harness.run();
    assert_eq!(harness.state().time_frames(), Some((0, 4)));
    let _ = harness.get_by_label("Frame");
    let _ = harness.get_by_label_contains("time = 0 (frames 0-3)");
    let first = view_pixels(&mut harness);
    harness.key_press(egui::Key::CloseBracket);
    harness.run();
    assert_eq!(harness.state().params.time, 1);
    assert_eq!(harness.state().time_frames(), Some((1, 4)), "the frame is uploaded");
    let _ = harness.get_by_label_contains("time = 1 (frames 0-3)");
    let second = view_pixels(&mut harness);
    assert!(volwb::metrics::max_abs_diff_rgb(&first, &second) > 0, "another frame, another image");
    // The shown frame's data is that frame's, over the range of all frames.
    let cpu = harness.state().volumes.cpu.clone().unwrap();
    let series = cpu.volume.frames.clone().unwrap();
    assert_eq!(cpu.volume.scalar_data().unwrap().values, series.frames[1]);
    assert_eq!(cpu.volume.data_range(), Some(series.range));
    harness.key_press(egui::Key::OpenBracket);
    harness.key_press(egui::Key::OpenBracket);
    harness.run();
    assert_eq!(harness.state().params.time, 3, "[ from frame 0 wraps to the last");
    // Play: one frame per step at 4 fps (the harness's frames are a quarter second apart).
    harness.state_mut().time.fps = 4.0;
    harness.get_by_label("Play").click();
    let mut seen = Vec::new();
    for _ in 0..12 {
        harness.step();
        seen.push(harness.state().params.time);
    }
    harness.get_by_label("Pause").click();
    harness.run();
    assert!(seen.contains(&0) && seen.contains(&1) && seen.contains(&2), "it loops through the frames: {seen:?}");
    // A whole playback is one undo step.
    harness.state_mut().undo();
    assert_eq!(harness.state().params.time, 3, "undo goes back to before the playback");
    harness.remove_cursor();
    harness.run();
    harness.snapshot("workbench_time_bar");
}

#[test]
fn dragging_a_plane_handle_moves_it_along_its_normal() {
    // The plane x = 0 seen edge-on from the front: its handle drags along +x (to the right).
    let plane = ClipPlane { normal: glam::Vec3::new(2.0, 0.0, 0.0), offset: 0.0 };
    let mut harness = harness(RenderParams { clip: vec![plane], ..params(Stage::Composite) });
    harness.step();
    let camera = harness.state().params.camera.clone();
    let handle = harness.state().handle_pos(volwb::app::cut::overlay::Handle::Plane(0)).expect("the plane's handle is in the view");
    let rect = harness.state().viewport.rect.unwrap();
    assert!((handle - rect.center()).length() < 2.0, "at the middle of the box: {handle:?} {:?}", rect.center());
    drag_with(&mut harness, handle, handle + egui::vec2(40.0, 0.0), 4, false);
    let app = harness.state();
    assert_eq!(app.params.camera, camera, "the camera stays");
    let moved = app.params.clip[0];
    assert_eq!(moved.normal, plane.normal);
    assert!(moved.offset > 0.1 && moved.offset < 0.6, "moved along +x: {}", moved.offset);
    assert_eq!(app.cut.planes[0].plane, moved, "the list holds the moved plane");
    // Disabling it keeps it in the list, not in the parameters; enabling brings it back.
    harness.state_mut().cut.planes[0].enabled = false;
    let cut = harness.state().cut.clone();
    cut.apply_planes(&mut harness.state_mut().params);
    harness.run();
    assert!(harness.state().params.clip.is_empty());
    assert_eq!(harness.state().cut.planes.len(), 1);
    harness.state_mut().undo();
    harness.run();
    assert_eq!(harness.state().params.clip, vec![moved]);
    assert!(harness.state().cut.planes[0].enabled, "undo enables it again");
}

#[test]
fn a_preset_saved_with_labels_and_cuts_reopens_as_it_was() {
    let mut harness = labels_harness(cut_params());
    harness.state_mut().params.labels.hidden = vec![2];
    harness.run();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.toml");
    harness.state_mut().save_preset(&path).unwrap();
    assert!(!harness.state().preset_dirty(), "saved: not modified");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.contains("label_volume = ") && text.contains("[crop]") && text.contains("[[clip]]") && text.contains("hidden = [2]"),
        "{text}"
    );
    let saved = harness.state().params.clone();
    // Change everything, then load the file again: the labels come back with it.
    harness.state_mut().clear_labels();
    harness.state_mut().params.crop = Crop::default();
    harness.state_mut().params.clip.clear();
    harness.run();
    harness.state_mut().load_preset(&path);
    wait_for_loads(&mut harness);
    let app = harness.state();
    assert_eq!(app.presets.error, None);
    assert!(app.label_volume().is_some());
    assert_eq!((app.params.crop, &app.params.clip, &app.params.labels), (saved.crop, &saved.clip, &saved.labels));
    assert!(!app.preset_dirty());
    // Editing a label's opacity marks it modified.
    harness.state_mut().params.labels.opacity = vec![(1, 0.5)];
    harness.run();
    assert!(harness.state().preset_dirty());
}

#[test]
fn a_time_past_a_3d_volumes_frame_shows_it_with_a_warning() {
    let harness = harness(RenderParams { time: 3, ..params(Stage::Composite) });
    let _ = harness.get_by_label_contains("time = 3 is past the last frame of builtin:house64 (1 frames): showing frame 0");
    assert_eq!(harness.state().time_frames(), None, "no time bar for a 3D volume");
}

/// Issue 25: a scalar scan opened without a preset starts from parameters
/// fitted to its data (a TF over its values, a dark background, composite
/// with shading, a camera that frames it), which undo takes back; with
/// `fit_new_volumes` off (a preset, a test) the parameters stay.
#[test]
fn a_scan_opened_without_a_preset_starts_from_a_fitted_first_image() {
    let mr = concat!(env!("CARGO_MANIFEST_DIR"), "/data/scalar/HeadMRVolume.mhd");
    let start = params(Stage::Shadows);
    let options = AppOptions { volume: mr.to_owned(), fit_new_volumes: true, ..test_options(start.clone()) };
    let mut harness = harness_with(options, egui::vec2(1024.0, 720.0));
    harness.step();
    let fitted = harness.state().params.clone();
    let volume = load::load(mr).unwrap();
    assert_eq!(fitted, volwb::first_image::starting_params(&volume, &start, harness.state().viewport.aspect));
    assert_eq!((fitted.stage, fitted.shading), (Stage::Composite, true));
    assert!(fitted.transfer.range.is_some() && fitted.background.max_element() < 0.2);
    harness.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    harness.run();
    assert_eq!(harness.state().params, start, "undo goes back to what was there");
    let kept = harness_with(AppOptions { volume: mr.to_owned(), ..test_options(start.clone()) }, egui::vec2(1024.0, 720.0));
    assert_eq!(kept.state().params, start);
}

/// Issue 25: the side panel keeps its width whatever it shows: a view's
/// own TF in the compare overrides (its lo and hi once pushed a third grid
/// column past the panel's edge and widened it for good), a clamp notice,
/// compare on and off.
#[test]
fn the_side_panel_keeps_its_width_across_compare_overrides_and_messages() {
    // Tall enough that the compare section's grids show below the other sections.
    let mut harness = harness_sized(params(Stage::Composite), egui::vec2(1280.0, 2000.0));
    harness.step();
    let left = |h: &Harness<'static, WorkbenchApp>| h.state().viewport.rect.expect("the view is drawn").min.x;
    let start = left(&harness);
    harness.state_mut().compare.enabled = true;
    harness.run();
    // Open the compare section and give view B its own TF, as "From preset..." does.
    harness.get_by_label("Compare views").click();
    harness.run();
    let tf = harness.state().params.transfer.clone();
    harness.state_mut().compare.settings.views[1].overrides.transfer = Some(volwb::params::Transfer { range: Some([0.2, 0.7]), ..tf });
    harness.run();
    assert!(harness.query_by_label_contains("View B: ").is_some(), "view B's overrides show");
    assert_eq!(left(&harness), start, "view B's own TF widened the side panel");
    harness.state_mut().clamp_notice = Some("steps = 99999 is past the largest, 8192: clamped to 8192 so that a frame ends".repeat(3));
    harness.run();
    assert_eq!(left(&harness), start, "a long notice widened the side panel");
    harness.state_mut().compare.enabled = false;
    harness.run();
    assert_eq!(left(&harness), start, "compare off left the side panel wider");
}

/// Issue 25: a scalar volume at start-up as `volwb data/scalar/HeadMRVolume.mhd`
/// opens it (no preset: the first image fitted to the data and to the view),
/// at 1280x800. The snapshot was checked by eye: the head fills the view,
/// centred, with the TF editor over its histogram in the side panel.
#[test]
fn snapshot_of_a_scalar_volume_at_start_up_1280x800() {
    // Relative (tests run in the package's folder), so the path shown is the same in any checkout.
    let mr = "data/scalar/HeadMRVolume.mhd";
    let args = volwb::app::start::StartArgs { volume: Some(mr.to_owned()), ..Default::default() };
    let from_cli = volwb::app::start::options_from_cli(args).unwrap();
    assert!(from_cli.fit_new_volumes && from_cli.start_error.is_none());
    let base = test_options(from_cli.params.clone());
    let options = AppOptions { volume: from_cli.volume, fit_new_volumes: true, ..base };
    let mut harness = harness_with(options, egui::vec2(1280.0, 800.0));
    harness.step();
    assert_eq!(harness.state().volumes.info.as_ref().map(|v| v.source.as_str()), Some(mr));
    assert_eq!(harness.state().params.stage, Stage::Composite, "the first image's stage, not the default's");
    harness.snapshot("scalar_start_up_1280x800");
}

/// Issue 25: compare with a TF per view at 1280x800: the headsq CT through
/// ct-bone in A and ct-soft-tissue's overrides in B, each caption whole.
#[test]
fn snapshot_of_compare_with_per_view_tfs_1280x800() {
    let bone = volwb::preset::load(&project_preset("ct-bone.toml")).unwrap();
    let soft = volwb::preset::load(&project_preset("ct-soft-tissue.toml")).unwrap();
    let head = "data/scalar/headsq/quarter.nhdr";
    let options = AppOptions { volume: head.to_owned(), compare: Some(volwb::app::compare::Layout::Row(2)), ..test_options(bone.clone()) };
    let mut harness = harness_with(options, egui::vec2(1280.0, 800.0));
    harness.state_mut().compare.settings.views[1].overrides = volwb::app::compare::Overrides::from_difference(&bone, &soft);
    harness.run();
    harness.step();
    assert!(harness.state().compare.settings.views[1].overrides.transfer.is_some(), "B has its own TF");
    assert_eq!(harness.state().compare.drawn.len(), 2);
    harness.snapshot("compare_per_view_tf_1280x800");
}
