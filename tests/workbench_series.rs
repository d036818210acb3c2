//! The Volume section's DICOM series picker (issue 26) driven by egui_kittest on a wgpu device
//! (lavapipe on CI): a folder of three series opens its largest, the picker opens the one
//! clicked (by its first file), and a series that fails to load keeps the volume shown.

#[path = "common/harness.rs"]
mod common_harness;

use std::path::Path;

use common_harness::{harness_with, step_until, test_options};
use egui_kittest::kittest::Queryable;
use volwb::app::workbench_default_params;

fn two() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/dicom-tests/series/two")
}

#[test]
fn the_picker_opens_the_series_clicked_and_a_failed_one_keeps_the_volume() {
    // A copy, so that one of its files can be broken later.
    let dir = tempfile::tempdir().unwrap();
    for e in std::fs::read_dir(two()).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.path().join(p.file_name().unwrap())).unwrap();
    }
    let options = volwb::app::AppOptions { volume: dir.path().display().to_string(), ..test_options(workbench_default_params()) };
    let mut harness = harness_with(options, egui::vec2(1024.0, 720.0));
    let dims = |h: &egui_kittest::Harness<'_, volwb::app::WorkbenchApp>| h.state().volumes.info.as_ref().map(|i| i.dims);
    assert_eq!(dims(&harness), Some([8, 8, 4]), "the largest series opens");
    assert_eq!((harness.state().volumes.series.list.len(), harness.state().volumes.series.shown), (3, Some(2)));
    // The load, which lists the new volume's folder as it reads it
    // (a busy machine takes a while: step, never run(), until it is done).
    let idle = |app: &volwb::app::WorkbenchApp| app.volumes.loader.in_progress().is_none();
    harness.get_by_label("DICOM series").click();
    harness.run();
    harness.get_by_label("1: CT scout 8 x 8 x 2").click();
    harness.step();
    assert!(step_until(&mut harness, 400, idle), "the load finishes");
    harness.run();
    assert_eq!(dims(&harness), Some([8, 8, 2]));
    assert_eq!(harness.state().volumes.series.shown, Some(1));
    assert_eq!(harness.state().volumes.spec.as_deref(), Some(dir.path().join("b1.dcm").display().to_string().as_str()));
    // Series 3's one file is no image any more: its load fails, the scout stays.
    std::fs::write(dir.path().join("c1.dcm"), b"not DICOM").unwrap();
    harness.get_by_label("DICOM series").click();
    harness.run();
    harness.get_by_label("3: CT axial 4 x 4 x 1").click();
    harness.step();
    assert!(step_until(&mut harness, 400, idle), "the load finishes");
    harness.run();
    assert_eq!(dims(&harness), Some([8, 8, 2]), "the volume shown stays");
    let error = harness.state().volumes.load_error.clone().expect("the failure is shown");
    assert!(error.contains("c1.dcm"), "{error}");
    assert_eq!(harness.state().volumes.series.shown, Some(1));
}
