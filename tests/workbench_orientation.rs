//! The slice views in patient axes (issue 25) driven by egui_kittest on a wgpu device (lavapipe
//! on CI): a volume whose file gives its orientation names its views Axial / Coronal / Sagittal
//! by the patient's planes, in that order, with the patient direction at each image edge, and
//! the Volume section shows its orientation code; an oblique one keeps the volume's names with the
//! nearest letters; one without an orientation is shown as before. The edge letters are painted,
//! so they are read from the state the views keep (`ShownSlice::labels`), which
//! `slices::layout::edge_letters` fills and its unit tests check. The images are drawn in the
//! radiological convention (`slices::layout::ViewMapping`): a click lands on the voxel under the
//! pointer in the flipped image, and the arrow keys over a slice step it.

#[path = "common/harness.rs"]
mod common_harness;

use common_harness::{harness_with, test_options};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use volwb::app::slices::layout::{EdgeLetters, ViewLabels};
use volwb::app::{AppOptions, WorkbenchApp, workbench_default_params};
use volwb::params::{RenderParams, Stage};
use volwb::volume::slices::{self, Axis, SliceChannel};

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
    // Drawn as radiologists read them. Axial: x across (+x left, on the right), y drawn up
    // (+y anterior at the top).
    assert_eq!(labels(&harness, Axis::Z).letters, letters('R', 'L', 'A', 'P'));
    // Coronal: x across, z drawn up (superior at the top).
    assert_eq!(labels(&harness, Axis::Y).letters, letters('R', 'L', 'S', 'I'));
    // Sagittal: y across, anterior on the left; z up.
    assert_eq!(labels(&harness, Axis::X).letters, letters('A', 'P', 'S', 'I'));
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
    // The z view as acquired: x (posterior) across to the right, y (inferior) down.
    assert_eq!(labels(&harness, Axis::Z).letters, letters('A', 'P', 'S', 'I'));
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

const ANATOMICAL: &str = "data/scalar/anatomical.nii";

fn crosshair(harness: &Harness<'_, WorkbenchApp>) -> [u32; 3] {
    harness.state().slices.crosshair.expect("a crosshair once the slices show").voxel
}

/// Where fraction `uv` of the `axis` view's image is on screen.
fn point_in(harness: &Harness<'_, WorkbenchApp>, axis: Axis, uv: egui::Vec2) -> egui::Pos2 {
    let rect = harness.state().slices.shown(axis).and_then(|s| s.rect).expect("the slice is drawn");
    rect.min + uv * rect.size()
}

#[test]
fn a_click_in_the_flipped_coronal_view_lands_on_the_voxel_under_the_pointer() {
    let mut harness = slices_harness(ANATOMICAL);
    assert_eq!(crosshair(&harness), [16, 20, 12]);
    // The coronal view of an LAS volume has x across and z drawn up (superior at the top):
    // 0.26 across is x = 8 of 33, 0.22 down is z = 25 - 1 - 5 = 19 of 25.
    let pos = point_in(&harness, Axis::Y, egui::vec2(0.26, 0.22));
    harness.drag_at(pos);
    harness.run();
    harness.drop_at(pos);
    harness.run();
    assert_eq!(crosshair(&harness), [8, 20, 19], "the click keeps the coronal slice and moves x and z");
    assert_eq!(harness.state().slices.shown(Axis::Z).unwrap().index, 19, "the axial slice followed");
    // The texture is the extracted slice (z down) turned upside down.
    let volume = volwb::volume::load::load(ANATOMICAL).unwrap();
    let transfer = harness.state().params.transfer.clone();
    let range = transfer.effective_range(volume.data_range().unwrap());
    let view = Some(slices::ScalarView { transfer: &transfer, range });
    let cut = slices::slice_image(volwb::volume::mips::level0(&volume), Axis::Y, 20, SliceChannel::Windowed, view);
    let shown = harness.state().slices.shown(Axis::Y).unwrap();
    assert!(*shown.pixels == image::imageops::flip_vertical(&cut), "the coronal image has superior at the top");
    // The pixel under the pointer is the crosshair's voxel.
    assert_eq!(shown.pixels.get_pixel(8, 5), cut.get_pixel(8, 19));
    // In the sagittal view (y across, anterior on the left; z up) the top left corner is the
    // last y (most anterior) and the last z (most superior).
    let corner = point_in(&harness, Axis::X, egui::vec2(0.01, 0.01));
    harness.drag_at(corner);
    harness.run();
    harness.drop_at(corner);
    harness.run();
    assert_eq!(crosshair(&harness), [8, 40, 24]);
}

#[test]
fn arrow_keys_over_a_slice_step_it_and_pan_the_3d_view_elsewhere() {
    let mut harness = slices_harness(ANATOMICAL);
    let camera = harness.state().params.camera.target;
    let press = |harness: &mut Harness<'_, WorkbenchApp>, key: egui::Key| {
        harness.key_down(key);
        harness.run_steps(2);
        harness.key_up(key);
        harness.run_steps(2);
    };
    // A click on the axial view's centre first (it keeps the crosshair): a click takes no
    // keyboard focus from the keys.
    let centre = point_in(&harness, Axis::Z, egui::vec2(0.5, 0.5));
    harness.drag_at(centre);
    harness.run();
    harness.drop_at(centre);
    harness.run();
    assert_eq!(crosshair(&harness), [16, 20, 12]);
    assert_eq!(harness.ctx.memory(|m| m.focused()), None, "the slice took no keyboard focus");
    // kittest's drop ends with the pointer gone: it comes back over the view.
    harness.hover_at(centre);
    harness.run();
    press(&mut harness, egui::Key::ArrowUp);
    assert_eq!(crosshair(&harness), [16, 20, 13], "Up over the axial view is the next slice");
    press(&mut harness, egui::Key::ArrowDown);
    press(&mut harness, egui::Key::ArrowDown);
    assert_eq!(crosshair(&harness), [16, 20, 11]);
    // Right moves the crosshair a voxel towards the image's right edge: +x in the axial view ...
    press(&mut harness, egui::Key::ArrowRight);
    assert_eq!(crosshair(&harness), [17, 20, 11]);
    // ... and posterior (-y of an LAS volume) in the sagittal one.
    harness.hover_at(point_in(&harness, Axis::X, egui::vec2(0.5, 0.5)));
    harness.run();
    press(&mut harness, egui::Key::ArrowRight);
    press(&mut harness, egui::Key::ArrowUp);
    assert_eq!(crosshair(&harness), [18, 19, 11]);
    assert_eq!(harness.state().params.camera.target, camera, "the 3D view did not pan");
    // Over the 3D view the arrows pan it and leave the slices alone.
    let view = harness.state().viewport.rect.expect("the 3D view is drawn");
    harness.hover_at(view.center());
    harness.run();
    press(&mut harness, egui::Key::ArrowLeft);
    assert_ne!(harness.state().params.camera.target, camera, "the arrow panned the 3D view");
    assert_eq!(crosshair(&harness), [18, 19, 11]);
}

#[test]
fn snapshot_of_the_slice_layout_of_an_oriented_scan() {
    // anatomical.nii (LAS) as a user opens it: without a preset, from its first image.
    let params = RenderParams { stage: Stage::Composite, ..workbench_default_params() };
    let options = AppOptions { volume: ANATOMICAL.to_owned(), fit_new_volumes: true, ..test_options(params) };
    let mut harness = harness_with(options, egui::vec2(1280.0, 800.0));
    harness.get_by_label("Volume slices").click();
    harness.run();
    harness.remove_cursor();
    harness.run();
    harness.step();
    harness.snapshot("slice_layout_oriented");
}
