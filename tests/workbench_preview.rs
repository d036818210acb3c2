//! A large volume's coarse preview and the upload off the UI thread (issue
//! 28), driven by egui_kittest on a wgpu device (lavapipe on CI): the
//! preview shows first, then the full volume, with the same parameters; a
//! full load that fails after the preview, or a cancelled one, brings the
//! volume before back (CPU and GPU); the loader thread hands over a ready
//! texture. The preview threshold is lowered for `builtin:phantom64`
//! (`VolumeLoader::preview_above`), and a gate holds each load after its
//! preview so that a test sees it.

#[path = "common/harness.rs"]
mod common_harness;

use common_harness::{VOLUME, harness_with, step_until, test_options};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use volwb::app::volumes::loader::{Gate, PreviewOf, VolumeLoader};
use volwb::app::{WorkbenchApp, workbench_default_params};

const BIG: &str = "builtin:phantom64";

/// The test app (house64 shown), fitting the volumes it opens as the
/// command line's app does, with a preview for anything over 64 Ki voxels
/// and its loads held after the preview by the gate returned.
fn app() -> (Harness<'static, WorkbenchApp>, Gate) {
    let options = volwb::app::AppOptions { fit_new_volumes: true, ..test_options(workbench_default_params()) };
    let mut harness = harness_with(options, egui::vec2(1024.0, 720.0));
    let gate = Gate::default();
    let loader = &mut harness.state_mut().volumes.loader;
    loader.preview_above = 1 << 16;
    loader.gate = Some(gate.clone());
    (harness, gate)
}

fn dims(harness: &Harness<'_, WorkbenchApp>) -> Option<[u32; 3]> {
    harness.state().volumes.info.as_ref().map(|i| i.dims)
}

fn idle(app: &WorkbenchApp) -> bool {
    app.volumes.loader.in_progress().is_none() && app.volumes.preview.is_none()
}

fn view(harness: &Harness<'_, WorkbenchApp>) -> image::RgbaImage {
    harness.state().render_view_image(0, 48, 40).unwrap()
}

#[test]
fn a_large_load_shows_its_preview_then_the_full_volume_with_the_same_parameters() {
    let (mut harness, gate) = app();
    let before = harness.state().params.clone();
    let undo_before = harness.state().history.undo_len();
    harness.state_mut().open_volume(BIG);
    assert!(step_until(&mut harness, 400, |app| app.volumes.preview.is_some()), "the preview arrives");
    harness.run_steps(4);
    let preview = harness.state().volumes.preview.as_ref().unwrap();
    assert_eq!(preview.of, PreviewOf { level: 1, full_dims: [64; 3] });
    assert_eq!(dims(&harness), Some([32; 3]), "the preview is what is shown");
    let _ = harness.get_by_label_contains("Coarse preview: level 1, 32 x 32 x 32");
    assert!(harness.state().volumes.loader.in_progress().is_some(), "the full volume still loads, and says so");
    let _ = harness.get_by_label_contains("Loading builtin:phantom64");
    // The preview's box is the full volume's (SPEC §1), and it is drawn.
    let cpu = harness.state().volumes.cpu.clone().unwrap();
    let full_box = volwb::volume::box_half_extent([64; 3], glam::Vec3::ONE);
    assert_eq!(cpu.volume.box_half_extent(), full_box);
    // Drawn at its own scale (level 1: half the pixels a side) in one pass.
    let app = harness.state();
    assert_eq!(app.effective_render_scale(), app.viewport.render_scale / 2.0);
    assert_eq!(app.view_tiling(), volwb::app::view::Tiling::Off);
    let coarse = view(&harness);
    let fitted = harness.state().params.clone();
    assert_ne!(fitted, before, "the phantom gets its starting parameters with the preview");

    gate.open();
    assert!(step_until(&mut harness, 400, idle), "the full volume lands");
    harness.run_steps(4);
    assert_eq!(dims(&harness), Some([64; 3]));
    let app = harness.state();
    assert_eq!((app.effective_render_scale(), app.view_tiling()), (app.viewport.render_scale, app.viewport.tiling));
    assert!(harness.query_all_by_label_contains("Coarse preview").next().is_none(), "the preview line goes");
    assert_eq!(harness.state().params, fitted, "nothing jumps when the full volume lands");
    // Computed from the full volume, not the preview.
    let full = volwb::volume::load::load(BIG).unwrap();
    assert_eq!(fitted, volwb::first_image::starting_params(&full, &before, harness.state().viewport.aspect));
    assert_ne!(view(&harness), coarse, "the full resolution is drawn");
    assert_eq!(harness.state().history.undo_len(), undo_before + 1, "one change for undo, not two");
    assert_eq!(harness.state().volumes.load_error, None);
}

#[test]
fn a_full_load_that_fails_after_its_preview_brings_the_volume_before_back() {
    let (mut harness, gate) = app();
    let (before, shown) = (harness.state().params.clone(), view(&harness));
    let generation = harness.state().volumes.cpu.as_ref().unwrap().generation;
    // The label volume is read after the preview: its failure fails the load.
    harness.state_mut().open_volume_with_labels(BIG.to_owned(), Some("no-such-labels.nii".to_owned()));
    assert!(step_until(&mut harness, 400, |app| app.volumes.preview.is_some()));
    harness.run_steps(4);
    assert_eq!(dims(&harness), Some([32; 3]));
    gate.open();
    assert!(step_until(&mut harness, 400, idle));
    harness.run_steps(4);
    let app = harness.state();
    let error = app.volumes.load_error.as_deref().expect("the error is shown");
    assert!(error.contains("no-such-labels.nii"), "{error}");
    assert_eq!((app.volumes.spec.as_deref(), dims(&harness)), (Some(VOLUME), Some([64; 3])));
    let cpu = app.volumes.cpu.as_ref().unwrap();
    assert!(!cpu.volume.is_scalar() && cpu.generation > generation + 1, "house64 back, under a new generation");
    assert_eq!(app.params, before, "the parameters before the preview's");
    assert_eq!(view(&harness), shown, "house64 back on the GPU");
    let _ = harness.get_by_label_contains("Load failed");
}

#[test]
fn a_cancelled_load_drops_its_preview_and_restores_the_volume_before() {
    let (mut harness, _gate) = app();
    let (before, shown) = (harness.state().params.clone(), view(&harness));
    harness.state_mut().open_volume(BIG);
    assert!(step_until(&mut harness, 400, |app| app.volumes.preview.is_some()));
    harness.run_steps(4);
    harness.get_by_label("Cancel load").click();
    assert!(step_until(&mut harness, 400, idle));
    harness.run_steps(4);
    let app = harness.state();
    assert_eq!((app.volumes.spec.as_deref(), dims(&harness)), (Some(VOLUME), Some([64; 3])));
    assert_eq!(app.volumes.load_error, None, "a cancel is no error");
    assert_eq!(app.params, before);
    assert_eq!(view(&harness), shown);
}

#[test]
fn the_loader_thread_uploads_and_the_ui_thread_swaps_the_texture_in() {
    let (mut harness, _) = app();
    let (device, queue) = (harness.state().wgpu_device().unwrap().clone(), harness.state().wgpu_queue().unwrap().clone());
    let mut loader = VolumeLoader::default();
    loader.provide_gpu(&device, &queue);
    loader.start(BIG.to_owned());
    // `wait` runs nothing on this thread: the texture was made on the loader's.
    let arrival = loader.wait().unwrap();
    let texture = arrival.texture.as_ref().expect("uploaded by the loader thread").as_ref().unwrap();
    assert_eq!(texture.dims, [64; 3]);
    harness.state_mut().finish_load(arrival);
    harness.run_steps(4);
    assert_eq!(dims(&harness), Some([64; 3]));
    assert!(harness.state().volumes.cpu.as_ref().unwrap().volume.is_scalar());
}
