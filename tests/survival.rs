//! A workbench that survives its failures (issue 14): a lost device is
//! recreated with the same session, a panic on the loader, convergence or
//! export thread is an error in the UI, a load shows progress and can be
//! cancelled, a preset changed on disk is offered for reload, and switching
//! volumes or compare layouts leaves GPU memory where it started.

#[path = "common/harness.rs"]
mod harness;

use egui_kittest::kittest::Queryable;
use harness::{VOLUME, harness_with, step_until, test_options};
use volwb::app::compare::Layout;
use volwb::app::workbench_default_params;
use volwb::params::{RenderParams, Stage};
use volwb::render::context::device_is_lost;

fn session_params() -> RenderParams {
    let mut p = RenderParams { stage: Stage::Shadows, density: 3.5, shadow_mip: 2, ..workbench_default_params() };
    p.camera.yaw_deg = 40.0;
    p
}

#[test]
fn a_lost_device_is_recreated_with_the_same_volume_and_parameters() {
    let size = egui::vec2(900.0, 600.0);
    let params = session_params();
    let mut harness = harness_with(test_options(params.clone()), size);
    {
        let app = harness.state_mut();
        app.compare.enabled = true;
        app.compare.layout = Layout::Row(2);
        app.compare.settings.views[1].overrides.stage = Some(Stage::Composite);
        app.compare.settings.linked_camera = false;
    }
    harness.run();
    let before = [0, 1].map(|v| harness.state().render_view_image(v, 48, 40).unwrap());
    let compare_before = harness.state().compare.settings.clone();

    // Force the loss, as a driver reset would.
    let device = harness.state().wgpu_device().unwrap().clone();
    let queue = harness.state().wgpu_queue().unwrap().clone();
    assert!(!device_is_lost(&device, &queue));
    device.destroy();
    assert!(device_is_lost(&device, &queue), "the probe run() uses after a panic sees it");
    let _ = device.poll(wgpu::PollType::wait_indefinitely());
    assert!(step_until(&mut harness, 20, |app| app.device.restart.is_some()), "the loss was noticed");
    let app = harness.state();
    assert!(app.device.gpu_error.as_deref().unwrap_or_default().contains("was lost"), "{:?}", app.device.gpu_error);
    let next = app.device.restart.clone().unwrap();
    assert_eq!(next.volume, VOLUME);
    assert_eq!(next.params, params);
    drop(harness);

    // What `run` does with it: a new app on a new device.
    let mut harness = harness_with(next, size);
    let app = harness.state();
    assert!(app.device.gpu_error.is_none(), "{:?}", app.device.gpu_error);
    assert_eq!(app.volumes.spec.as_deref(), Some(VOLUME));
    assert_eq!(app.params, params);
    assert_eq!(app.compare.settings, compare_before);
    assert!(app.compare.enabled && app.compare.layout == Layout::Row(2));
    assert!(app.device.notice.as_deref().unwrap().contains("was recreated"));
    let after = [0, 1].map(|v| harness.state().render_view_image(v, 48, 40).unwrap());
    assert_eq!(before, after, "the same pictures on the new device");
    harness.get_by_label("OK").click();
    harness.run();
    assert!(harness.state().device.notice.is_none());
}

fn panicking_load(_: &str) -> volwb::app::volumes::loader::Loaded {
    panic!("a reader bug")
}

#[test]
fn a_panic_on_the_loader_thread_is_an_error_and_the_volume_stays() {
    let mut harness = harness_with(test_options(session_params()), egui::vec2(900.0, 600.0));
    let generation = harness.state().volumes.cpu.as_ref().unwrap().generation;
    harness.state_mut().volumes.loader.load_fn = panicking_load;
    harness.state_mut().open_volume("builtin:house32");
    assert!(step_until(&mut harness, 400, |app| app.volumes.loader.in_progress().is_none()));
    harness.run();
    let app = harness.state();
    assert_eq!(app.volumes.load_error.as_deref(), Some("builtin:house32: the loader thread panicked: a reader bug"));
    assert_eq!(app.volumes.spec.as_deref(), Some(VOLUME));
    assert_eq!(app.volumes.cpu.as_ref().unwrap().generation, generation);
    assert!(harness.query_all_by_label_contains("the loader thread panicked").count() >= 1, "shown");
}

fn panicking_write(_: &std::path::Path, _: &image::RgbaImage) -> Result<(), volwb::files::WriteImageError> {
    panic!("the encoder ran out of luck")
}

#[test]
fn a_panic_on_the_export_thread_is_shown_in_the_export_section() {
    let dir = tempfile::tempdir().unwrap();
    let mut harness = harness_with(test_options(session_params()), egui::vec2(900.0, 600.0));
    {
        let app = harness.state_mut();
        app.export.write_png = panicking_write;
        (app.export.width, app.export.height) = (32, 24);
        app.export.path = dir.path().join("x.png").display().to_string();
        app.export_png();
    }
    assert!(step_until(&mut harness, 400, |app| app.export.writing.is_none()));
    let status = harness.state().export.status.as_ref().map(|s| s.as_ref().map(|_| ()).map_err(|e| e.to_string()));
    assert_eq!(status, Some(Err("the export thread panicked: the encoder ran out of luck".to_owned())));
    harness.get_by_label("Export PNG").scroll_to_me();
    harness.run();
    harness.get_by_label("Export PNG").click();
    harness.run();
    harness.get_by_label_contains("the export thread panicked");
    // The app goes on: the next export works.
    harness.state_mut().export.write_png = volwb::files::write_png_atomically;
    harness.state_mut().export_png();
    assert!(step_until(&mut harness, 400, |app| app.export.writing.is_none()));
    assert!(matches!(harness.state().export.status, Some(Ok(_))), "{:?}", harness.state().export.status);
    assert_eq!(image::open(dir.path().join("x.png")).unwrap().to_rgba8().dimensions(), (32, 24));
}

#[test]
fn a_panic_on_the_convergence_thread_is_shown_in_its_window() {
    let mut harness = harness_with(test_options(session_params()), egui::vec2(900.0, 600.0));
    {
        let app = harness.state_mut();
        app.convergence.open = true;
        app.convergence.values = Some(vec![8, 16]);
        app.convergence.frames = 1;
        app.convergence.progress_hook = Some(std::sync::Arc::new(|_, _| panic!("sweep bug")));
    }
    harness.run();
    harness.get_by_label("Run").click();
    harness.step();
    assert!(harness.state().convergence.running.is_some() || harness.state().convergence.error.is_some(), "started");
    assert!(step_until(&mut harness, 2000, |app| app.convergence.running.is_none()));
    harness.run();
    assert_eq!(harness.state().convergence.error.as_deref(), Some("the convergence thread panicked: sweep bug"));
    harness.get_by_label_contains("the convergence thread panicked");
}

#[test]
fn a_preset_changed_on_disk_is_offered_for_reload_and_never_silently_overwritten() {
    use volwb::preset;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mine.toml");
    let mine = RenderParams { volume: Some(VOLUME.to_owned()), ..session_params() };
    preset::save(&path, &mine).unwrap();
    let mut harness = harness_with(test_options(workbench_default_params()), egui::vec2(900.0, 700.0));
    harness.state_mut().presets.watch.interval = std::time::Duration::ZERO;
    harness.state_mut().load_preset(&path);
    harness.run();
    assert_eq!(harness.state().params, mine);

    // Another program rewrites the file: offered for reload, nothing changes yet.
    let theirs = RenderParams { density: 1.25, steps: 48, ..mine.clone() };
    preset::save(&path, &theirs).unwrap();
    assert!(step_until(&mut harness, 100, |app| app.presets.changed_on_disk.is_some()), "noticed");
    assert_eq!(harness.state().params, mine);
    harness.get_by_label("Reload from disk").scroll_to_me();
    harness.run();
    harness.get_by_label_contains("was changed on disk by another program");
    // A Save now would overwrite their change: it asks instead.
    harness.state_mut().params.shadow_steps = 7;
    assert!(harness.state_mut().save_preset(&path).is_err());
    assert_eq!(preset::load(&path).unwrap(), theirs, "not overwritten");
    harness.run();
    harness.get_by_label("Reload from disk").click();
    harness.run();
    assert_eq!(harness.state().params, theirs);
    assert!(!harness.state().preset_dirty() && harness.state().presets.changed_on_disk.is_none());

    // Changed again; "Keep mine" keeps the edits, and Save asks before it
    // overwrites, then "Overwrite it" writes them.
    harness.state_mut().params.density = 9.0;
    let third = RenderParams { gamma: 1.5, ..theirs.clone() };
    preset::save(&path, &third).unwrap();
    assert!(step_until(&mut harness, 100, |app| app.presets.changed_on_disk.is_some()), "noticed again");
    harness.run();
    harness.get_by_label("Keep mine").click();
    harness.run();
    assert!(harness.state().presets.changed_on_disk.is_none());
    assert!(!step_until(&mut harness, 5, |app| app.presets.changed_on_disk.is_some()), "offered once");
    harness.get_by_label("Save").click();
    harness.run();
    assert_eq!(preset::load(&path).unwrap(), third, "Save asked instead of writing");
    harness.get_by_label("Overwrite it").click();
    harness.run();
    let saved = preset::load(&path).unwrap();
    assert_eq!(saved.density, 9.0);
    assert!(!harness.state().preset_dirty());
    // Deleted on disk: said so; Save writes it again without asking.
    std::fs::remove_file(&path).unwrap();
    assert!(step_until(&mut harness, 100, |app| app.presets.changed_on_disk.is_some()));
    harness.run();
    harness.get_by_label_contains("was deleted on disk");
}

/// GPU memory in buffers and textures, once the device finished its work.
fn gpu_allocated(harness: &egui_kittest::Harness<'_, volwb::app::WorkbenchApp>) -> u64 {
    let app = harness.state();
    let _ = app.wgpu_device().unwrap().poll(wgpu::PollType::wait_indefinitely());
    app.gpu_memory().expect("the adapter gives an allocator report").allocated
}

fn assert_within_5_percent(what: &str, start: u64, end: u64) {
    let change = end as f64 / start as f64 - 1.0;
    eprintln!("{what}: {start} bytes at the start, {end} at the end ({:+.2} %)", change * 100.0);
    assert!(change.abs() <= 0.05, "{what}: GPU memory went from {start} to {end} bytes ({:+.1} %)", change * 100.0);
}

#[test]
fn a_hundred_volume_switches_leave_gpu_memory_where_it_started() {
    use volwb::app::volumes::loader::{Loaded, load_now};
    // RGBA 64^3, RGBA 256^3 and a scalar file: each kind and size of texture and grid.
    let specs = [VOLUME, "builtin:house256", "data/scalar/HeadMRVolume.mhd"];
    let prepared: Vec<_> = specs.iter().map(|s| load_now(s).result.unwrap()).collect();
    let params = RenderParams { steps: 32, shadow_steps: 4, ..session_params() };
    let mut harness = harness_with(test_options(params), egui::vec2(320.0, 240.0));
    let switch_to = |harness: &mut egui_kittest::Harness<'_, volwb::app::WorkbenchApp>, k: usize| {
        harness.state_mut().finish_load(Loaded { spec: specs[k].to_owned(), result: Ok(prepared[k].clone()), seconds: 0.0 });
        assert_eq!(harness.state().volumes.spec.as_deref(), Some(specs[k]));
        // A frame, as the app draws one after each load (its submit also ends
        // the upload's pending writes).
        harness.step();
        harness.render().unwrap();
    };
    // One round first: what stays for good (the scalar path's TF table) is made once.
    for k in [1, 2, 0] {
        switch_to(&mut harness, k);
    }
    let start = gpu_allocated(&harness);
    let generation = harness.state().volumes.cpu.as_ref().unwrap().generation;
    for i in 1..=100 {
        switch_to(&mut harness, i % 3);
    }
    // Back on the first volume.
    switch_to(&mut harness, 0);
    assert_eq!(harness.state().volumes.cpu.as_ref().unwrap().generation, generation + 101);
    assert_within_5_percent("101 volume switches", start, gpu_allocated(&harness));
}

#[test]
fn a_hundred_compare_layout_changes_leave_gpu_memory_where_they_started() {
    let params = RenderParams { steps: 32, shadow_steps: 4, ..session_params() };
    let mut harness = harness_with(test_options(params), egui::vec2(480.0, 320.0));
    let show = |harness: &mut egui_kittest::Harness<'_, volwb::app::WorkbenchApp>, layout: Option<Layout>| {
        let app = harness.state_mut();
        app.compare.enabled = layout.is_some();
        if let Some(l) = layout {
            app.compare.layout = l;
        }
        harness.step();
        harness.render().unwrap();
    };
    let layouts: Vec<Option<Layout>> = Layout::ALL.iter().copied().map(Some).chain([None]).collect();
    for &l in &layouts {
        show(&mut harness, l);
    }
    let start = gpu_allocated(&harness);
    for i in 0..100 {
        show(&mut harness, layouts[i % layouts.len()]);
    }
    show(&mut harness, *layouts.last().unwrap());
    assert_within_5_percent("100 compare layout changes", start, gpu_allocated(&harness));
}

#[test]
fn a_large_load_shows_its_progress_and_can_be_cancelled() {
    let mut harness = harness_with(test_options(session_params()), egui::vec2(900.0, 700.0));
    let generation = harness.state().volumes.cpu.as_ref().unwrap().generation;
    harness.state_mut().open_volume("builtin:phantom512");
    harness.step();
    let loading = harness.state().volumes.loader.in_progress().map(|s| s.spec.to_owned());
    assert_eq!(loading.as_deref(), Some("builtin:phantom512"));
    harness.step();
    harness.get_by_label_contains("Loading builtin:phantom512");
    harness.get_by_label("Cancel load").click();
    harness.step();
    harness.run();
    let app = harness.state();
    assert!(app.volumes.loader.in_progress().is_none(), "cancelled at once");
    assert_eq!(app.volumes.spec.as_deref(), Some(VOLUME), "the previous volume stays");
    assert_eq!(app.volumes.cpu.as_ref().unwrap().generation, generation);
    assert!(app.volumes.load_error.is_none(), "a cancel is not an error");
}
