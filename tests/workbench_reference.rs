//! The compare view against a many-step reference: the "Post vs
//! pre-integrated" button makes B view A pre-integrated in the difference
//! view, and each view's PSNR against a 2048-step render of A shows in the
//! panel, the same figures the library gives.

#[path = "common/harness.rs"]
mod common_harness;

use common_harness::{harness_with, step_until, test_options};
use egui_kittest::kittest::Queryable;
use volwb::app::WorkbenchApp;
use volwb::app::compare::Layout;
use volwb::bench::converge::reference_params;
use volwb::metrics::psnr_rgb;
use volwb::params::{Classification, RenderParams, Stage};
use volwb::render::OffscreenRenderer;

/// A scalar volume (pre-integration needs a TF) and few steps, so the
/// classifications differ and the reference is quick on lavapipe.
const VOLUME: &str = "builtin:phantom32";

fn measured(app: &WorkbenchApp) -> bool {
    app.compare.reference.latest().is_some_and(|(_, current)| current) && !app.compare.reference.running()
}

#[test]
fn post_vs_preintegrated_shows_each_views_psnr_against_the_reference() {
    let params = RenderParams { stage: Stage::Composite, steps: 16, ..RenderParams::default() };
    let options = volwb::app::AppOptions { volume: VOLUME.to_owned(), ..test_options(params) };
    let mut harness = harness_with(options, egui::vec2(900.0, 560.0));

    // In the side panel's compare section, compare off as it starts.
    harness.get_by_label("Compare views").scroll_to_me();
    harness.run();
    harness.get_by_label("Compare views").click();
    harness.run();
    harness.get_by_label("Post vs pre-integrated").scroll_to_me();
    harness.run();
    harness.get_by_label("Post vs pre-integrated").click();
    harness.run();
    let app = harness.state();
    assert!(app.compare.enabled && app.compare.layout == Layout::Difference, "the difference view is on");
    let (a, b) = (app.compare.settings.view_params(&app.params, 0), app.compare.settings.view_params(&app.params, 1));
    assert_eq!((a.classification, b.classification), (Classification::Post, Classification::Preintegrated));
    assert_eq!(RenderParams { classification: Classification::Post, ..b.clone() }, a, "B is A but for the classification");
    assert!(app.compare.reference.enabled, "the reference comes on with it");

    assert!(step_until(&mut harness, 4000, measured), "the measurement finished: {:?}", harness.state().compare.reference.error);
    harness.run();
    let app = harness.state();
    let (m, _) = app.compare.reference.latest().unwrap();
    assert_eq!(m.steps, 2048);
    let (db_a, db_b) = (m.psnr(0).unwrap(), m.psnr(1).unwrap());
    eprintln!("16 steps vs 2048: post {db_a:.2} dB, pre-integrated {db_b:.2} dB at {:?}", m.key.size);
    assert!(db_a < 100.0 && db_b < 100.0 && db_a != db_b, "A {db_a} dB, B {db_b} dB");
    let text = format!("A {db_a:.2} dB, B {db_b:.2} dB vs 2048-step reference");
    harness.get_by_label_contains(&text);

    // The same figures from the library, headless.
    let size = m.key.size;
    let volume = volwb::volume::load::load(VOLUME).unwrap();
    let mips = volwb::volume::mips::MipChain::build(&volume);
    let mut offscreen = OffscreenRenderer::new_headless().unwrap();
    offscreen.set_volume(&volume, &mips).unwrap();
    let reference = offscreen.render(&reference_params(&a, 2048), size[0], size[1]).unwrap();
    for (params, db) in [(&a, db_a), (&b, db_b)] {
        let direct = psnr_rgb(&offscreen.render(params, size[0], size[1]).unwrap(), &reference);
        assert!((direct - db).abs() < 0.01, "{:?}: app {db:.3} dB, library {direct:.3} dB", params.classification);
    }

    // Other reference steps: measured again, against the new reference.
    harness.state_mut().compare.reference.steps = 256;
    assert!(step_until(&mut harness, 4000, |app| measured(app) && app.compare.reference.latest().unwrap().0.steps == 256));
    harness.run();
    harness.get_by_label_contains("vs 256-step reference");
}
