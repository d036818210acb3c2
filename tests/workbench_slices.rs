//! The linked slice views (issue 25; the toolbar's "Volume slices") driven by egui_kittest
//! on a wgpu device (lavapipe on CI): the crosshair that a click, a drag or
//! the wheel moves, the slices that follow it, their textures against
//! `volume::slices`' extraction, and a snapshot of the layout at 1280x800.
//! Regenerate the snapshots with `UPDATE_SNAPSHOTS=1`.

#[path = "common/harness.rs"]
mod common_harness;

use common_harness::{VOLUME, harness_with, test_options};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use volwb::app::{AppOptions, WorkbenchApp, workbench_default_params};
use volwb::params::{RenderParams, Stage};
use volwb::volume::load;
use volwb::volume::mips::MipChain;
use volwb::volume::slices::{self, Axis, SliceChannel};

const HEADSQ: &str = "data/scalar/headsq/quarter.nhdr";
const HEADSQ_LABELS: &str = "data/scalar/headsq_labels.nii.gz";

fn params() -> RenderParams {
    RenderParams { stage: Stage::Composite, shadow_mip: 2, ..workbench_default_params() }
}

/// The workbench at 1280x800 with `options`, the slice layout turned on
/// from the toolbar.
fn slices_harness(options: AppOptions) -> Harness<'static, WorkbenchApp> {
    let mut harness = harness_with(options, egui::vec2(1280.0, 800.0));
    harness.get_by_label("Volume slices").click();
    harness.run();
    assert!(harness.state().slices.open, "the toolbar turns the slice layout on");
    harness
}

/// Where fraction `uv` of the `axis` view's image is on screen.
fn point_in(harness: &Harness<'_, WorkbenchApp>, axis: Axis, uv: egui::Vec2) -> egui::Pos2 {
    let rect = harness.state().slices.shown(axis).and_then(|s| s.rect).expect("the slice is drawn");
    rect.min + uv * rect.size()
}

fn index_of(harness: &Harness<'_, WorkbenchApp>, axis: Axis) -> u32 {
    harness.state().slices.shown(axis).expect("the slice is drawn").index
}

fn crosshair(harness: &Harness<'_, WorkbenchApp>) -> [u32; 3] {
    harness.state().slices.crosshair.expect("a crosshair once the slices show").voxel
}

fn wheel(harness: &mut Harness<'_, WorkbenchApp>, pos: egui::Pos2, lines: f32) {
    harness.hover_at(pos);
    harness.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Line,
        delta: egui::vec2(0.0, lines),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Unknown,
        modifiers: egui::Modifiers::NONE,
    });
    // egui's smoothed scroll asks for frames a while after a wheel event.
    harness.run_steps(8);
}

#[test]
fn a_click_in_the_axial_slice_moves_the_crosshair_and_the_other_slices_follow() {
    let mut harness = slices_harness(test_options(params()));
    // house64 is 64^3: the crosshair starts at its centre.
    assert_eq!(crosshair(&harness), [32, 32, 32]);
    let pos = point_in(&harness, Axis::Z, egui::vec2(0.26, 0.74));
    harness.drag_at(pos);
    harness.run();
    harness.drop_at(pos);
    harness.run();
    // An axial slice has x right and y up: 0.26 across is x = 16, 0.74 down is y = 16.
    assert_eq!(crosshair(&harness), [16, 16, 32], "the click keeps the axial slice and moves x, y");
    assert_eq!(index_of(&harness, Axis::Z), 32);
    assert_eq!(index_of(&harness, Axis::Y), 16, "the coronal slice is the crosshair's y");
    assert_eq!(index_of(&harness, Axis::X), 16, "the sagittal slice is the crosshair's x");
    let _ = harness.get_by_label_contains("voxel (16, 16, 32), RGBA");

    // A drag in the coronal slice (x right, z down) moves x and z with the pointer.
    let from = point_in(&harness, Axis::Y, egui::vec2(0.5, 0.5));
    let to = point_in(&harness, Axis::Y, egui::vec2(0.8, 0.1));
    harness.drag_at(from);
    harness.run();
    for k in 1..=4 {
        harness.hover_at(from + (to - from) * (k as f32 / 4.0));
        harness.run();
    }
    harness.drop_at(to);
    harness.run();
    assert_eq!(crosshair(&harness), [51, 16, 6]);
    assert_eq!(index_of(&harness, Axis::Z), 6, "the axial slice followed the drag");
    assert_eq!(index_of(&harness, Axis::X), 51);
}

#[test]
fn the_wheel_steps_through_the_slice_under_the_pointer_within_its_bounds() {
    let mut harness = slices_harness(test_options(params()));
    let axial = point_in(&harness, Axis::Z, egui::vec2(0.5, 0.5));
    wheel(&mut harness, axial, 3.0);
    assert_eq!(crosshair(&harness), [32, 32, 35], "three notches up, three slices on");
    assert_eq!(index_of(&harness, Axis::Z), 35);
    wheel(&mut harness, axial, -100.0);
    assert_eq!(index_of(&harness, Axis::Z), 0, "stops at the first slice");
    wheel(&mut harness, axial, 500.0);
    assert_eq!(index_of(&harness, Axis::Z), 63, "stops at the last slice");
    // Over the sagittal slice the wheel moves x only.
    let sagittal = point_in(&harness, Axis::X, egui::vec2(0.5, 0.5));
    wheel(&mut harness, sagittal, -2.0);
    assert_eq!(crosshair(&harness), [30, 32, 63]);
    // Page Down over a slice is one slice back.
    harness.hover_at(sagittal);
    harness.key_press(egui::Key::PageDown);
    harness.run();
    assert_eq!(crosshair(&harness)[0], 29);
    // On level 2 (16^3) a notch is one texel: four voxels.
    harness.state_mut().slices.level = 2;
    harness.run();
    wheel(&mut harness, sagittal, 1.0);
    assert_eq!(crosshair(&harness)[0], 33);
    assert_eq!(index_of(&harness, Axis::X), 8);
}

#[test]
fn slice_textures_are_the_extraction_of_the_crosshairs_slices() {
    let mut harness = slices_harness(test_options(params()));
    let volume = load::load(VOLUME).unwrap();
    let mips = MipChain::build(&volume);
    let pos = point_in(&harness, Axis::Z, egui::vec2(0.3, 0.6));
    harness.drag_at(pos);
    harness.run();
    harness.drop_at(pos);
    harness.run();
    for level in [0, 2] {
        harness.state_mut().slices.level = level;
        harness.run();
        for axis in Axis::ALL {
            let app = harness.state();
            let shown = app.slices.shown(axis).unwrap();
            assert_eq!(shown.level, level);
            let expected = slices::slice_image(mips.level(&volume, level), axis, shown.index, SliceChannel::Rgb, None);
            assert!(*shown.pixels == expected, "{axis:?} slice {} of level {level} is the extracted one", shown.index);
        }
    }

    // A scalar volume: windowed grey over the TF range by default, and through the TF.
    let mut harness = slices_harness(AppOptions { volume: HEADSQ.to_owned(), ..test_options(params()) });
    let volume = load::load(HEADSQ).unwrap();
    let transfer = harness.state().params.transfer.clone();
    let range = transfer.effective_range(volume.data_range().unwrap());
    let view = Some(slices::ScalarView { transfer: &transfer, range });
    let level0 = volwb::volume::mips::level0(&volume);
    for channel in [SliceChannel::Windowed, SliceChannel::Rgb] {
        harness.state_mut().slices.channel = Some(channel);
        harness.run();
        for axis in Axis::ALL {
            let shown = harness.state().slices.shown(axis).unwrap();
            let expected = slices::slice_image(level0, axis, shown.index, channel, view);
            assert!(*shown.pixels == expected, "{axis:?} {channel:?}");
        }
    }
    // The slice keeps the voxels' aspect: headsq's are not cubes.
    let s = volume.spacing;
    let axial = harness.state().slices.shown(Axis::Z).unwrap().rect.unwrap();
    let expected = (volume.dims[0] as f32 * s.x) / (volume.dims[1] as f32 * s.y);
    assert!((axial.width() / axial.height() - expected).abs() < 0.02, "{axial:?} for {:?} x {s}", volume.dims);
    let sagittal = harness.state().slices.shown(Axis::X).unwrap().rect.unwrap();
    let expected = (volume.dims[2] as f32 * s.z) / (volume.dims[1] as f32 * s.y);
    assert!((sagittal.width() / sagittal.height() - expected).abs() < 0.02, "{sagittal:?}");
}

#[test]
fn the_slice_layout_shows_any_level_and_marks_the_shadow_mip() {
    let mut harness = slices_harness(test_options(params()));
    harness.state_mut().slices.level = 2;
    harness.run();
    // house64, level 2: 16^3; the crosshair's voxel 32 is texel 8.
    let _ = harness.get_by_label_contains("Axial z = 8 / 15 (level 2)");
    harness.get_by_label("Mip levels").click();
    harness.run();
    // The preset's shadow mip 2 is that level.
    let _ = harness.get_by_label("2 (shadow mip)");
    let _ = harness.get_by_label("16.0 KiB");
    // Turned off, the 3D view has the window again.
    harness.get_by_label("Volume slices").click();
    harness.run();
    assert!(!harness.state().slices.open);
    assert!(harness.query_by_label("Mip levels").is_none());
}

#[test]
fn snapshot_of_the_slice_layout() {
    // The headsq CT through the shipped soft-tissue preset, its label volume and a crop box.
    let preset = volwb::preset::load(std::path::Path::new("presets/ct-soft-tissue.toml")).unwrap();
    let crop = volwb::cut::Crop { min: glam::Vec3::new(0.0, 0.1, 0.0), max: glam::Vec3::new(0.85, 1.0, 0.9) };
    let params = RenderParams { label_volume: Some(HEADSQ_LABELS.to_owned()), crop, ..preset };
    let mut harness = slices_harness(AppOptions { volume: HEADSQ.to_owned(), ..test_options(params) });
    assert!(harness.state().label_volume().is_some(), "labels attached: {:?}", harness.state().labels.error);
    let pos = point_in(&harness, Axis::Z, egui::vec2(0.4, 0.45));
    harness.drag_at(pos);
    harness.run();
    harness.drop_at(pos);
    harness.run();
    harness.remove_cursor();
    harness.run();
    harness.step();
    harness.snapshot("slice_layout");
}

/// Pixels of the inspector ray's colour (120, 220, 255, give or take
/// anti-aliasing) inside `rect` of the rendered window.
fn ray_pixels(harness: &mut Harness<'_, WorkbenchApp>, rect: egui::Rect) -> usize {
    harness.step();
    let screen = harness.render().expect("render");
    let (x0, y0) = (rect.min.x.ceil() as u32, rect.min.y.ceil() as u32);
    let (x1, y1) = (rect.max.x.floor() as u32, rect.max.y.floor() as u32);
    (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let [r, g, b, _] = screen.get_pixel(x, y).0;
            r.abs_diff(120) < 30 && g.abs_diff(220) < 30 && b.abs_diff(255) < 30
        })
        .count()
}

#[test]
fn the_inspectors_pinned_ray_is_drawn_in_the_slices() {
    let mut harness = slices_harness(test_options(params()));
    // The crosshair's lines away from the view's centre, where the ray is.
    harness.state_mut().slices.crosshair = Some(volwb::app::slices::crosshair::Crosshair { voxel: [10, 10, 10] });
    let coronal = harness.state().slices.shown(Axis::Y).unwrap().rect.unwrap();
    let before = ray_pixels(&mut harness, coronal);
    harness.key_press(egui::Key::I);
    harness.run();
    let view = harness.state().viewport.rect.expect("the 3D view is drawn");
    let pos = view.center();
    harness.drag_at(pos);
    harness.run();
    harness.drop_at(pos);
    harness.run();
    assert!(harness.state().inspector.pin.is_some(), "the click pinned a ray");
    // The eye looks along -z at the house: in the coronal slice (x right, z
    // down) the ray is a line from the front face to the back.
    let coronal = harness.state().slices.shown(Axis::Y).unwrap().rect.unwrap();
    let after = ray_pixels(&mut harness, coronal);
    assert!(after > before + 20, "the ray shows in the coronal slice: {before} -> {after} pixels");
}
