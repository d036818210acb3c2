//! The preset gallery (issue 25) driven by egui_kittest on a wgpu device
//! (lavapipe on CI): it lists the presets that fit the volume, its thumbnails
//! come from the thumbnail thread and show the current volume, a click
//! applies a preset with undo, and the first frame shows placeholders.
//! Regenerate the snapshot with `UPDATE_SNAPSHOTS=1`.

#[path = "common/harness.rs"]
mod common_harness;

use std::path::{Path, PathBuf};

use common_harness::{VOLUME, harness_with, step_until, test_options};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use image::RgbaImage;
use volwb::app::gallery::Thumbnail;
use volwb::app::gallery::worker::{THUMBNAIL_SIZE, thumbnail_params};
use volwb::app::{AppOptions, WorkbenchApp, workbench_default_params};
use volwb::params::{RenderParams, Stage};
use volwb::render::OffscreenRenderer;
use volwb::volume::load;
use volwb::volume::mips::MipChain;

const SCALAR_VOLUME: &str = "data/scalar/HeadMRVolume.mhd";

fn preset(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("presets").join(format!("{name}.toml"))
}

/// Relative to the repository (cargo runs tests there): the snapshot shows no machine's folders.
fn scalar_volume() -> String {
    assert!(Path::new(SCALAR_VOLUME).is_file(), "tests run in the repository's root");
    SCALAR_VOLUME.to_owned()
}

fn options(volume: &str) -> AppOptions {
    let params = RenderParams { stage: Stage::Composite, shadow_mip: 2, ..workbench_default_params() };
    AppOptions { volume: volume.to_owned(), ..test_options(params) }
}

fn harness(volume: &str) -> Harness<'static, WorkbenchApp> {
    harness_with(options(volume), egui::vec2(1280.0, 800.0))
}

/// Clicks "Gallery..." in the Presets section: the window opens in that
/// frame, which queues the thumbnails (egui lays a new window out unseen in
/// its first frame, so its cards show from the next).
fn click_gallery(harness: &mut Harness<'_, WorkbenchApp>) {
    harness.get_by_label("Gallery...").click();
    harness.step();
    assert!(harness.state().gallery.open);
}

/// [`click_gallery`] and the frame after, where the cards show.
fn open_gallery(harness: &mut Harness<'_, WorkbenchApp>) {
    click_gallery(harness);
    harness.step();
}

/// Steps until every requested thumbnail has arrived.
fn wait_for_thumbnails(harness: &mut Harness<'_, WorkbenchApp>) {
    let done = step_until(harness, 4000, |app| app.gallery.cached() > 0 && app.gallery.rendering() == 0);
    assert!(done, "{} thumbnails still rendering", harness.state().gallery.rendering());
    harness.step();
}

fn thumbnail_image(app: &WorkbenchApp, name: &str) -> RgbaImage {
    thumbnail_at(app, &preset(name))
}

/// The finished thumbnail of the preset file at `path`.
fn thumbnail_at(app: &WorkbenchApp, path: &Path) -> RgbaImage {
    let volume = app.volumes.cpu.as_deref().expect("a volume");
    let name = path.display();
    match app.gallery.thumbnail(volume, path) {
        Some(Thumbnail::Ready { image, .. }) => image.clone(),
        Some(Thumbnail::Failed(e)) => panic!("{name}: no thumbnail: {e}"),
        Some(Thumbnail::Rendering) => panic!("{name}: still rendering"),
        None => panic!("{name}: not in the gallery"),
    }
}

fn card_top(harness: &Harness<'_, WorkbenchApp>, name: &str) -> f32 {
    harness.get_by_label(&format!("Apply preset {name}")).rect().min.y
}

#[test]
fn the_first_frame_queues_the_thumbnails_of_the_presets_that_fit() {
    let mut harness = harness(VOLUME);
    click_gallery(&mut harness);
    let app = harness.state();
    // The frame that opened the window only queued the renders.
    assert!(app.gallery.cached() > 0);
    assert_eq!(app.gallery.rendering(), app.gallery.cached(), "no thumbnail arrives in the frame that asked for it");
    harness.step();
    // house64 is RGBA: the stage presets, not the transfer-function ones.
    for name in ["1-box", "4-composite", "5-shadows", "fast-preview", "high-quality"] {
        let _ = harness.get_by_label(&format!("Apply preset {name}"));
    }
    for name in ["ct-bone", "ct-soft-tissue", "ct-lung", "mr-default", "mip"] {
        assert!(harness.query_by_label(&format!("Apply preset {name}")).is_none(), "{name} is for scalar volumes");
    }
    let _ = harness.get_by_label_contains("presets with a transfer function are left out");
}

#[test]
fn thumbnails_are_offscreen_renders_of_the_current_volume() {
    let mut harness = harness(VOLUME);
    open_gallery(&mut harness);
    wait_for_thumbnails(&mut harness);
    let house = thumbnail_image(harness.state(), "5-shadows");

    let volume = load::load(VOLUME).unwrap();
    let mips = MipChain::build(&volume);
    let mut offscreen = OffscreenRenderer::new_headless().unwrap();
    offscreen.set_volume(&volume, &mips).unwrap();
    let params = thumbnail_params(&volwb::preset::load(&preset("5-shadows")).unwrap());
    let [w, h] = THUMBNAIL_SIZE;
    let expected = offscreen.render(&params, w, h).unwrap();
    assert_eq!(volwb::metrics::max_abs_diff_rgb(&house, &expected), 0, "the thumbnail is the offscreen render of its preset");

    // Another volume: placeholders at once, then thumbnails of it.
    harness.state_mut().open_volume(scalar_volume());
    let spec = scalar_volume();
    assert!(step_until(&mut harness, 2000, |app| app.volumes.spec.as_deref() == Some(spec.as_str())), "the scalar volume loads");
    harness.step();
    assert!(harness.state().gallery.rendering() > 0, "a new volume renders its thumbnails again");
    wait_for_thumbnails(&mut harness);
    let head = thumbnail_image(harness.state(), "5-shadows");
    assert_ne!(head, house, "the thumbnail shows the volume");
    // A scalar volume: the transfer-function presets, first.
    let _ = thumbnail_image(harness.state(), "ct-bone");
    assert!(card_top(&harness, "ct-bone") < card_top(&harness, "1-box"), "transfer-function presets come first");
}

#[test]
fn a_click_applies_the_preset_to_the_volume_shown_and_undo_restores() {
    let mut harness = harness(VOLUME);
    let before = harness.state().params.clone();
    open_gallery(&mut harness);
    harness.get_by_label("Apply preset fast-preview").click();
    harness.step();
    harness.step();
    let app = harness.state();
    let loaded = volwb::preset::load(&preset("fast-preview")).unwrap();
    assert_eq!(app.params, RenderParams { volume: before.volume.clone(), ..loaded }, "the preset's parameters, on this volume");
    assert_eq!(app.volumes.spec.as_deref(), Some(VOLUME), "the volume stays");
    assert_eq!(app.presets.loaded.as_ref().map(|l| l.path.clone()), Some(preset("fast-preview")));
    assert!(!app.preset_dirty(), "just applied: not modified");
    let _ = harness.get_by_label("Loaded: fast-preview");

    harness.state_mut().undo();
    harness.step();
    assert_eq!(harness.state().params, before, "undo restores the parameters before the click");
}

#[test]
fn snapshot_of_the_gallery_on_a_scalar_volume() {
    let mut harness = harness(&scalar_volume());
    open_gallery(&mut harness);
    wait_for_thumbnails(&mut harness);
    harness.snapshot("gallery_1280x800");
}

#[test]
fn a_preset_saved_again_is_rendered_again_and_the_others_are_kept() {
    let user = tempfile::tempdir().unwrap();
    let mine = user.path().join("mine.toml");
    let composite = std::fs::read_to_string(preset("4-composite")).unwrap();
    let write = |background: &str, modified: std::time::SystemTime| {
        std::fs::write(&mine, composite.replace("background = [0.8, 0.8, 1.0]", background)).unwrap();
        std::fs::File::options().write(true).open(&mine).unwrap().set_modified(modified).unwrap();
    };
    let saved = std::time::SystemTime::now();
    write("background = [0.0, 0.0, 0.0]", saved);
    let options = AppOptions { user_preset_dir: Some(user.path().to_path_buf()), ..options(VOLUME) };
    let mut harness = harness_with(options, egui::vec2(1280.0, 800.0));
    open_gallery(&mut harness);
    let _ = harness.get_by_label("Apply preset mine");
    wait_for_thumbnails(&mut harness);
    let black = thumbnail_at(harness.state(), &mine);
    let shadows = thumbnail_image(harness.state(), "5-shadows");
    let cached = harness.state().gallery.cached();

    // Saved again (by another program) with another background.
    write("background = [1.0, 1.0, 1.0]", saved + std::time::Duration::from_secs(10));
    harness.step();
    let app = harness.state();
    let volume = app.volumes.cpu.as_deref().unwrap();
    assert!(matches!(app.gallery.thumbnail(volume, &mine), Some(Thumbnail::Rendering)), "the changed file renders again");
    assert_eq!(app.gallery.rendering(), 1, "only it");
    assert_eq!(app.gallery.cached(), cached, "the old image of it is dropped");
    assert_eq!(thumbnail_image(app, "5-shadows"), shadows, "the others are kept");
    wait_for_thumbnails(&mut harness);
    assert_ne!(thumbnail_at(harness.state(), &mine), black, "the new file's thumbnail");
}
