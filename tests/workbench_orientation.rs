//! The slice views in patient axes (issue 25) driven by egui_kittest on a wgpu device (lavapipe
//! on CI): a volume whose file gives its orientation names its views Axial / Coronal / Sagittal
//! by the patient's planes, in that order, with the patient direction at each image edge, and
//! the Volume section shows its orientation code; an oblique one keeps the volume's names with the
//! nearest letters; one without an orientation is shown as before. The edge letters are painted,
//! so they are read from the state the views keep (`ShownSlice::labels`), which
//! `slices::layout::edge_letters` fills and its unit tests check.

#[path = "common/harness.rs"]
mod common_harness;

use common_harness::{harness_with, test_options};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use volwb::app::slices::layout::{EdgeLetters, ViewLabels};
use volwb::app::{AppOptions, WorkbenchApp, workbench_default_params};
use volwb::params::{RenderParams, Stage};
use volwb::volume::slices::Axis;

fn slices_harness(volume: &str) -> Harness<'static, WorkbenchApp> {
    let params = RenderParams { stage: Stage::Composite, shadow_mip: 1, ..workbench_default_params() };
    let mut harness = harness_with(AppOptions { volume: volume.to_owned(), ..test_options(params) }, egui::vec2(1280.0, 800.0));
    harness.get_by_label("Volume slices").click();
    harness.run();
    assert!(harness.state().slices.open, "the toolbar turns the slice layout on");
    harness
}

fn labels(harness: &Harness<'_, WorkbenchApp>, axis: Axis) -> ViewLabels {
    harness.state().slices.shown(axis).and_then(|s| s.labels.cloned()).expect("the view is drawn")
}

/// The views from top to bottom, by where their images are.
fn order(harness: &Harness<'_, WorkbenchApp>) -> Vec<Axis> {
    let mut axes = Axis::ALL.to_vec();
    let top = |a: &Axis| harness.state().slices.shown(*a).and_then(|s| s.rect).expect("drawn").min.y;
    axes.sort_by(|a, b| top(a).total_cmp(&top(b)));
    axes
}

fn letters(left: char, right: char, top: char, bottom: char) -> Option<EdgeLetters> {
    Some(EdgeLetters { left, right, top, bottom })
}

#[test]
fn a_nifti_volume_names_its_views_and_edges_by_the_patient() {
    // anatomical.nii: nibabel's aff2axcodes says LAS (x to the left, y anterior, z superior).
    let harness = slices_harness("data/scalar/anatomical.nii");
    let _ = harness.get_by_label("Orientation LAS");
    assert_eq!(order(&harness), [Axis::Z, Axis::Y, Axis::X]);
    // 33 x 41 x 25 voxels: the crosshair starts at (16, 20, 12).
    let _ = harness.get_by_label("Axial (z): 12 / 24");
    let _ = harness.get_by_label("Coronal (y): 20 / 40");
    let _ = harness.get_by_label("Sagittal (x): 16 / 32");
    // Axial: x across (+x left, on the right), y drawn up (+y anterior at the top).
    assert_eq!(labels(&harness, Axis::Z).letters, letters('R', 'L', 'A', 'P'));
    // Coronal: x across, z drawn down (superior at the bottom).
    assert_eq!(labels(&harness, Axis::Y).letters, letters('R', 'L', 'I', 'S'));
    // Sagittal: z across (superior on the right), y up.
    assert_eq!(labels(&harness, Axis::X).letters, letters('I', 'S', 'A', 'P'));
    assert!(labels(&harness, Axis::Z).hover.contains("LAS"));
}

#[test]
fn a_sagittal_acquisition_shows_the_axial_view_first() {
    // A NRRD in LPS whose voxel x runs posterior, y inferior, z to the right (DICOM's usual
    // sagittal): the axial plane is across y, the coronal across x, the sagittal across z.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sagittal.nrrd");
    let mut bytes = b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 6 5 4\nspace: left-posterior-superior\nspace directions: (0,1,0) (0,0,-1) (-1,0,0)\nencoding: raw\n\n".to_vec();
    bytes.extend((0..6 * 5 * 4).map(|v| v as u8));
    std::fs::write(&path, bytes).unwrap();
    let harness = slices_harness(&path.display().to_string());
    let _ = harness.get_by_label("Orientation PIR");
    assert_eq!(order(&harness), [Axis::Y, Axis::X, Axis::Z], "axial, coronal, sagittal from the top");
    assert_eq!(labels(&harness, Axis::Y).title, "Axial (y)");
    assert_eq!(labels(&harness, Axis::X).title, "Coronal (x)");
    assert_eq!(labels(&harness, Axis::Z).title, "Sagittal (z)");
    let _ = harness.get_by_label("Sagittal (z): 2 / 3");
    // The z view: z (to the right) across, y (inferior) drawn up.
    assert_eq!(labels(&harness, Axis::Z).letters, letters('A', 'P', 'I', 'S'));
}

#[test]
fn an_oblique_volume_keeps_the_volume_axes_with_the_nearest_letters() {
    // nibabel's test.mgz: Mdc rows (1,2,3), (2,3,1), (3,1,2), "SAR", every axis oblique.
    let harness = slices_harness("data/scalar/test.mgz");
    let _ = harness.get_by_label("Orientation SAR (oblique)");
    assert_eq!(order(&harness), [Axis::Z, Axis::Y, Axis::X]);
    let axial = labels(&harness, Axis::Z);
    assert_eq!(axial.title, "Axial");
    assert!(axial.hover.contains("Oblique"), "{}", axial.hover);
    let _ = harness.get_by_label("Axial z = 2 / 4");
    // x points (nearest) superior, y anterior: the axial image's right edge is S, its top A.
    assert_eq!(axial.letters, letters('I', 'S', 'A', 'P'));
}

#[test]
fn a_volume_without_an_orientation_is_shown_as_before() {
    let harness = slices_harness("builtin:house64");
    assert!(harness.query_by_label_contains("Orientation").is_none());
    let _ = harness.get_by_label("Axial z = 32 / 63");
    for axis in Axis::ALL {
        let l = labels(&harness, axis);
        assert_eq!(l.letters, None, "{axis:?}");
        assert!(l.hover.contains("no patient orientation"), "{}", l.hover);
    }
}
