//! The transfer function editor driven by egui_kittest: drags, double-clicks
//! and right-clicks on the graph, typed values, the range buttons and colour
//! maps, each checked against the Transfer it leaves (always valid, SPEC §6);
//! window/level; and a snapshot over a bimodal volume's histogram.
//! Regenerate the snapshot with `UPDATE_SNAPSHOTS=1 cargo test --test transfer_editor`.

use egui::{Event, Modifiers, PointerButton, Pos2, pos2, vec2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use std::sync::Arc;
use volwb::app::transfer::colormap::Colormap;

use volwb::app::transfer::editor::{TransferEditor, TransferResponse};
use volwb::app::transfer::edits::{COLORMAP_STOPS, Handle, apply_colormap, colormap_of, is_valid, opacity_window, window_level_drag};
use volwb::app::transfer::joint::{GRADIENT_BINS, JointHistogram, VALUE_BINS};
use volwb::params::Transfer;
use volwb::volume::Volume;
use volwb::volume::histogram::Histogram;

struct State {
    editor: TransferEditor,
    transfer: Transfer,
    data_range: [f32; 2],
    histogram: Histogram,
    /// The joint histogram the editor is given each frame (as the side panel does).
    joint: Option<Arc<JointHistogram>>,
    responses: Vec<TransferResponse>,
}

impl State {
    fn any(&self, f: impl Fn(&TransferResponse) -> bool) -> bool {
        self.responses.iter().any(f)
    }
}

/// A 48^3 volume of two materials: "tissue" about 300 outside a sphere and
/// "bone" about 800 inside it, with Gaussian noise from a fixed hash.
fn bimodal_volume() -> Volume {
    let n = 48u32;
    let mut values = Vec::with_capacity((n * n * n) as usize);
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let i = x + n * (y + n * z);
                let (u1, u2) = (hash01(2 * i), hash01(2 * i + 1));
                let noise = (-2.0 * u1.max(1e-7).ln()).sqrt() * (std::f32::consts::TAU * u2).cos();
                let c = |a: u32| (a as f32 + 0.5) / n as f32 - 0.5;
                let r = (c(x).powi(2) + c(y).powi(2) + c(z).powi(2)).sqrt();
                let v = if r < 0.3 { 800.0 + 60.0 * noise } else { 300.0 + 45.0 * noise };
                values.push(v.clamp(0.0, 1200.0));
            }
        }
    }
    Volume::scalar([n, n, n], values, "test:bimodal")
}

/// A fixed pseudo-random number in (0, 1) (PCG-style integer hash).
fn hash01(i: u32) -> f32 {
    let mut h = i.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    h = ((h >> ((h >> 28) + 4)) ^ h).wrapping_mul(277_803_737);
    h = (h >> 22) ^ h;
    (h >> 8) as f32 / (1u32 << 24) as f32
}

fn harness_with(transfer: Transfer) -> Harness<'static, State> {
    let volume = bimodal_volume();
    let data = volume.scalar_data().expect("scalar");
    let state = State {
        editor: TransferEditor::default(),
        transfer,
        data_range: data.range,
        histogram: Histogram::of_scalar(data, 256),
        joint: JointHistogram::of_volume(&volume, data.range, VALUE_BINS, GRADIENT_BINS).map(Arc::new),
        responses: Vec::new(),
    };
    // Mesa's software adapter wants a private runtime folder (else it complains on stderr).
    volwb::files::ensure_private_runtime_dir();
    let mut harness = Harness::builder().with_size(vec2(300.0, 300.0)).with_step_dt(1.0 / 60.0).build_ui_state(
        |ui, s: &mut State| {
            // The side panel's margin.
            egui::Frame::new().inner_margin(8.0).show(ui, |ui| {
                s.editor.set_joint(s.joint.clone());
                let r = s.editor.show(ui, &mut s.transfer, s.data_range, &s.histogram);
                s.responses.push(r);
            });
        },
        state,
    );
    harness.run();
    harness
}

/// Three opacity points (a ramp that peaks at 0.6) and three colour stops.
fn three_point_transfer() -> Transfer {
    Transfer {
        range: None,
        opacity: vec![[0.0, 0.0], [0.6, 0.8], [1.0, 0.3]],
        color: vec![[0.0, 0.1, 0.2, 0.8], [0.5, 0.9, 0.9, 0.9], [1.0, 0.8, 0.1, 0.05]],
        gradient_opacity: None,
    }
}

fn geometry(h: &Harness<'_, State>) -> volwb::app::transfer::editor::EditorGeometry {
    h.state().editor.geometry().expect("the graph was drawn")
}

fn press(h: &mut Harness<'_, State>, pos: Pos2, button: PointerButton, pressed: bool) {
    h.event(Event::PointerButton { pos, button, pressed, modifiers: Modifiers::NONE });
    h.step();
}

fn click_at(h: &mut Harness<'_, State>, pos: Pos2, button: PointerButton) {
    h.hover_at(pos);
    h.step();
    press(h, pos, button, true);
    press(h, pos, button, false);
}

fn double_click_at(h: &mut Harness<'_, State>, pos: Pos2) {
    click_at(h, pos, PointerButton::Primary);
    click_at(h, pos, PointerButton::Primary);
    h.run();
}

/// Press at `from`, move to `to` in steps, release there.
fn drag(h: &mut Harness<'_, State>, from: Pos2, to: Pos2) {
    h.hover_at(from);
    h.step();
    press(h, from, PointerButton::Primary, true);
    for k in 1..=5 {
        h.hover_at(from + (to - from) * (k as f32 / 5.0));
        h.step();
    }
    press(h, to, PointerButton::Primary, false);
    h.run();
}

fn assert_close(a: f32, b: f32, tol: f32, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tolerance {tol})");
}

#[test]
fn dragging_an_opacity_point_moves_it_within_its_neighbours() {
    let mut h = harness_with(three_point_transfer());
    let g = geometry(&h);
    let from = g.opacity_pos([0.6, 0.8]);
    let to = g.opacity_pos([0.4, 0.5]);
    drag(&mut h, from, to);
    let s = h.state();
    assert!(is_valid(&s.transfer), "{:?}", s.transfer);
    let p = s.transfer.opacity[1];
    // One pixel of the plot is about 1/236 of the domain in x and 1/91 in alpha.
    assert_close(p[0], 0.4, 0.01, "x");
    assert_close(p[1], 0.5, 0.02, "alpha");
    assert_eq!(s.transfer.opacity[0], [0.0, 0.0], "the neighbours stay");
    assert_eq!(s.transfer.opacity[2], [1.0, 0.3]);
    assert_eq!(s.responses.iter().filter(|r| r.drag_started).count(), 1, "one drag start");
    assert_eq!(s.responses.iter().filter(|r| r.drag_stopped).count(), 1, "one drag stop");
    assert!(s.any(|r| r.changed));
    assert_eq!(s.editor.selected, Some(Handle::Opacity(1)), "a dragged point is selected");
    assert!(!s.editor.dragging());

    // Past the left neighbour and above the top: held just right of it, alpha 1.
    let g = geometry(&h);
    let from = g.opacity_pos(h.state().transfer.opacity[1]);
    drag(&mut h, from, pos2(g.plot.left() - 40.0, g.plot.top() - 40.0));
    let t = &h.state().transfer;
    assert!(is_valid(t), "{t:?}");
    assert!(t.opacity[1][0] > t.opacity[0][0] && t.opacity[1][0] < 0.01, "{:?}", t.opacity);
    assert_eq!(t.opacity[1][1], 1.0);
}

#[test]
fn double_click_adds_a_point_and_right_click_removes_it() {
    let mut h = harness_with(three_point_transfer());
    let g = geometry(&h);
    let at = g.opacity_pos([0.3, 0.25]);
    double_click_at(&mut h, at);
    let t = h.state().transfer.clone();
    assert!(is_valid(&t), "{t:?}");
    assert_eq!(t.opacity.len(), 4, "{:?}", t.opacity);
    assert_close(t.opacity[1][0], 0.3, 0.01, "new x");
    assert_close(t.opacity[1][1], 0.25, 0.02, "new alpha");
    assert_eq!(h.state().editor.selected, Some(Handle::Opacity(1)));

    // Right-click the new point: gone, the others as they were.
    let at0 = geometry(&h).opacity_pos(t.opacity[1]);
    click_at(&mut h, at0, PointerButton::Secondary);
    h.run();
    assert_eq!(h.state().transfer.opacity, three_point_transfer().opacity);
    assert_eq!(h.state().editor.selected, None);

    // Never below one point.
    for _ in 0..4 {
        let p = h.state().transfer.opacity[0];
        let at0 = geometry(&h).opacity_pos(p);
        click_at(&mut h, at0, PointerButton::Secondary);
        h.run();
    }
    assert_eq!(h.state().transfer.opacity.len(), 1);
    assert!(is_valid(&h.state().transfer));
}

#[test]
fn colour_stops_add_move_remove_and_pick() {
    let mut h = harness_with(three_point_transfer());
    let g = geometry(&h);
    // Double-click on the bar between stops 0 and 1: a stop with the TF's colour there.
    let before = h.state().transfer.rgb_at(0.25);
    double_click_at(&mut h, g.stop_pos(0.25));
    let t = h.state().transfer.clone();
    assert!(is_valid(&t), "{t:?}");
    assert_eq!(t.color.len(), 4);
    assert_close(t.color[1][0], 0.25, 0.01, "new stop x");
    assert!((glam::Vec3::new(t.color[1][1], t.color[1][2], t.color[1][3]) - before).length() < 0.02, "{:?} vs {before}", t.color[1]);
    assert_eq!(h.state().editor.selected, Some(Handle::Color(1)));
    // Selected stop: the colour picker is open.
    assert!(h.query_by_label("stop value").is_some() && h.query_by_label("colour hue").is_some());

    // Drag it along x, past the right neighbour: held left of it.
    let from = geometry(&h).stop_pos(t.color[1][0]);
    let at1 = geometry(&h).stop_pos(0.9);
    drag(&mut h, from, at1);
    let t = h.state().transfer.clone();
    assert!(is_valid(&t), "{t:?}");
    assert!(t.color[1][0] < t.color[2][0] && t.color[1][0] > 0.49, "{:?}", t.color);
    assert_eq!(&t.color[2..], &three_point_transfer().color[1..], "the others stay");

    // Right-click removes it.
    let at0 = geometry(&h).stop_pos(t.color[1][0]);
    click_at(&mut h, at0, PointerButton::Secondary);
    h.run();
    assert_eq!(h.state().transfer.color, three_point_transfer().color);

    // A click selects the last stop and shows the picker for it.
    let at0 = geometry(&h).stop_pos(1.0);
    click_at(&mut h, at0, PointerButton::Primary);
    h.run();
    assert_eq!(h.state().editor.selected, Some(Handle::Color(2)));
    let _ = h.get_by_label("stop 3/3");
    let _ = h.get_by_label("#e7593f"); // (0.8, 0.1, 0.05) linear, in sRGB
    // Lower its saturation from the keyboard: greyer, still red-most, other stops untouched.
    h.get_by_label("colour saturation").focus();
    h.run();
    for _ in 0..20 {
        h.key_press(egui::Key::ArrowLeft);
    }
    h.run();
    let t = h.state().transfer.clone();
    assert!(is_valid(&t), "{t:?}");
    let [x, r, g, b] = t.color[2];
    assert_eq!(x, 1.0);
    assert!(r > g && g > b && g > 0.1, "{:?}", t.color[2]);
    assert_eq!(&t.color[..2], &three_point_transfer().color[..2]);
    assert!(h.state().any(|r| r.changed));
}

#[test]
fn typed_values_move_the_selected_point_in_data_units() {
    let mut t = three_point_transfer();
    t.range = Some([200.0, 1000.0]);
    let mut h = harness_with(t);
    let at0 = geometry(&h).opacity_pos([0.6, 0.8]);
    click_at(&mut h, at0, PointerButton::Primary);
    h.run();
    assert_eq!(h.state().editor.selected, Some(Handle::Opacity(1)));
    let _ = h.get_by_label("point 2/3");

    h.get_by_label("point alpha").click();
    h.run();
    h.get_by_label("point alpha").type_text("0.25");
    h.key_press(egui::Key::Enter);
    h.run();
    assert_eq!(h.state().transfer.opacity[1][1], 0.25);

    // x typed in data units: 400 is x = (400 - 200) / 800 = 0.25.
    h.get_by_label("point value").click();
    h.run();
    h.get_by_label("point value").type_text("400");
    h.key_press(egui::Key::Enter);
    h.run();
    assert_close(h.state().transfer.opacity[1][0], 0.25, 1e-6, "x of 400");
    // A value beyond the last point is held left of it.
    h.get_by_label("point value").click();
    h.run();
    h.get_by_label("point value").type_text("5000");
    h.key_press(egui::Key::Enter);
    h.run();
    let t = &h.state().transfer;
    assert!(is_valid(t), "{t:?}");
    assert!(t.opacity[1][0] < 1.0 && t.opacity[1][0] > 0.99, "{:?}", t.opacity);
}

#[test]
fn range_fields_and_buttons() {
    let mut h = harness_with(three_point_transfer());
    let data_range = h.state().data_range;
    let hist = h.state().histogram.clone();

    h.get_by_label("Clip 1-99 %").click();
    h.run();
    let [lo, hi] = h.state().transfer.range.expect("clipped");
    assert_eq!([lo, hi], [hist.percentile(1.0), hist.percentile(99.0)]);
    assert!(lo > data_range[0] && hi < data_range[1] && lo < hi, "{lo} {hi} in {data_range:?}");
    // The bimodal volume: the clip keeps both peaks (300 and 800).
    assert!(lo < 250.0 && hi > 850.0, "{lo} {hi}");

    h.get_by_label("Fit to data").click();
    h.run();
    assert_eq!(h.state().transfer.range, Some(data_range));

    // Typed range ends; a low end above the high one stays below it.
    h.get_by_label("range high").click();
    h.run();
    h.get_by_label("range high").type_text("900");
    h.key_press(egui::Key::Enter);
    h.run();
    assert_eq!(h.state().transfer.range, Some([data_range[0], 900.0]));
    h.get_by_label("range low").click();
    h.run();
    h.get_by_label("range low").type_text("950");
    h.key_press(egui::Key::Enter);
    h.run();
    let [lo, hi] = h.state().transfer.range.unwrap();
    assert!(lo < hi && hi == 900.0 && lo > 899.0, "{lo} {hi}");
    assert!(is_valid(&h.state().transfer));
}

#[test]
fn dragging_a_range_handle_moves_that_end() {
    let mut h = harness_with(three_point_transfer());
    let data_range = h.state().data_range;
    let g = geometry(&h);
    let from = g.range_handle_pos(false);
    let target = data_range[0] + 0.25 * (data_range[1] - data_range[0]);
    drag(&mut h, from, pos2(g.screen_x(target), from.y));
    let [lo, hi] = h.state().transfer.range.expect("a range");
    let per_pixel = (data_range[1] - data_range[0]) / g.plot.width();
    assert_close(lo, target, 2.0 * per_pixel, "low end");
    assert_eq!(hi, data_range[1]);
    assert!(h.state().any(|r| r.drag_started) && h.state().any(|r| r.drag_stopped));
    // The points keep their TF positions.
    assert_eq!(h.state().transfer.opacity, three_point_transfer().opacity);

    // The high end dragged past the low end stops just above it.
    let g = geometry(&h);
    drag(&mut h, g.range_handle_pos(true), pos2(g.plot.left() + 1.0, from.y));
    let [lo2, hi2] = h.state().transfer.range.unwrap();
    assert_eq!(lo2, lo);
    assert!(hi2 > lo2 && hi2 - lo2 < 1.0, "{lo2} {hi2}");
    assert!(is_valid(&h.state().transfer));
}

#[test]
fn choosing_a_colour_map_replaces_the_stops() {
    let mut t = three_point_transfer();
    // Opacity zero below 0.2 and above 0.8: the map spreads over [0.2, 0.8].
    t.opacity = vec![[0.0, 0.0], [0.2, 0.0], [0.5, 0.7], [0.8, 0.0], [1.0, 0.0]];
    let mut h = harness_with(t);
    h.get_by_label("colour map").click();
    h.run();
    h.get_by_label("magma").click();
    h.run();
    let s = h.state();
    assert_eq!(colormap_of(&s.transfer), Some(Colormap::Magma), "the box shows what the stops hold");
    let c = &s.transfer.color;
    assert!(is_valid(&s.transfer), "{c:?}");
    assert_eq!(c.len(), COLORMAP_STOPS);
    assert_close(c[0][0], 0.2, 1e-6, "first stop");
    assert_close(c[COLORMAP_STOPS - 1][0], 0.8, 1e-6, "last stop");
    // Magma runs from near black to a light yellow, in linear light.
    let first = Colormap::Magma.linear(0.0);
    assert_eq!(&c[0][1..], &first[..]);
    assert!(c[COLORMAP_STOPS - 1][1] > 0.9 && c[0][1] < 0.01, "{:?} .. {:?}", c[0], c[COLORMAP_STOPS - 1]);
    assert!(s.any(|r| r.changed));
}

#[test]
fn colour_maps_and_the_opacity_window() {
    let mut t = Transfer::default();
    // The default ramp is non-zero right after 0: the whole range.
    assert_eq!(opacity_window(&t), [0.0, 1.0]);
    t.opacity = vec![[0.0, 0.0], [0.0001, 0.0], [0.3, 0.0], [0.6, 1.0]];
    assert_eq!(opacity_window(&t), [0.3, 1.0]);
    t.opacity = vec![[0.5, 0.0]];
    assert_eq!(opacity_window(&t), [0.0, 1.0], "zero everywhere: everything");
    for map in Colormap::ALL {
        let mut t = three_point_transfer();
        apply_colormap(&mut t, map);
        assert!(is_valid(&t), "{}: {:?}", map.name(), t.color);
        assert_eq!(t.color.len(), COLORMAP_STOPS);
        assert_eq!(t.color[0][0], 0.0);
        assert_eq!(t.color[COLORMAP_STOPS - 1][0], 1.0);
        assert_ne!(t.color[0][1..], t.color[COLORMAP_STOPS - 1][1..], "{}", map.name());
    }
}

#[test]
fn window_level_follows_the_drag() {
    let data = [0.0, 1000.0];
    let view = vec2(500.0, 400.0);
    let mut t = Transfer { range: Some([400.0, 600.0]), ..Transfer::default() };
    // Right by a tenth of the view: the window grows by a tenth of the data range, same centre.
    window_level_drag(&mut t, data, vec2(50.0, 0.0), view);
    assert_eq!(t.range, Some([350.0, 650.0]));
    // Up by a quarter of the view: the level rises by a quarter of the data range.
    window_level_drag(&mut t, data, vec2(0.0, -100.0), view);
    assert_eq!(t.range, Some([600.0, 900.0]));
    // Down and left together.
    window_level_drag(&mut t, data, vec2(-25.0, 40.0), view);
    let [lo, hi] = t.range.unwrap();
    assert_close(hi - lo, 250.0, 1e-3, "window");
    assert_close(0.5 * (lo + hi), 650.0, 1e-3, "level");
    // Far left: the window never closes.
    window_level_drag(&mut t, data, vec2(-5000.0, 0.0), view);
    let [lo, hi] = t.range.unwrap();
    assert!(lo < hi && hi - lo <= 0.2, "{lo} {hi}");
    assert!(is_valid(&t));
    // No range yet: it starts from the data range; a flat volume from [v, v + 1].
    let mut t = Transfer::default();
    window_level_drag(&mut t, data, vec2(0.0, 0.0), view);
    assert_eq!(t.range, Some(data));
    let mut t = Transfer::default();
    window_level_drag(&mut t, [5.0, 5.0], vec2(500.0, 0.0), view);
    assert_eq!(t.range, Some([4.5, 6.5]));
    // A non-finite delta changes nothing.
    window_level_drag(&mut t, data, vec2(f32::NAN, 0.0), view);
    assert_eq!(t.range, Some([4.5, 6.5]));
}

#[test]
fn is_valid_checks_the_spec_rules() {
    assert!(is_valid(&Transfer::default()));
    let bad = [
        Transfer { range: Some([1.0, 1.0]), ..Transfer::default() },
        Transfer { range: Some([0.0, f32::INFINITY]), ..Transfer::default() },
        Transfer { opacity: vec![], ..Transfer::default() },
        Transfer { opacity: vec![[0.5, 0.0], [0.5, 1.0]], ..Transfer::default() },
        Transfer { opacity: vec![[0.0, 1.5]], ..Transfer::default() },
        Transfer { color: vec![[0.0, 0.0, f32::NAN, 0.0]], ..Transfer::default() },
        Transfer { color: (0..257).map(|i| [i as f32 / 257.0, 0.0, 0.0, 0.0]).collect(), ..Transfer::default() },
    ];
    for t in bad {
        assert!(!is_valid(&t), "{t:?}");
    }
}

#[test]
fn snapshot_over_a_bimodal_histogram() {
    let mut t = Transfer {
        range: Some([150.0, 1000.0]),
        opacity: vec![[0.0, 0.0], [0.12, 0.0], [0.25, 0.18], [0.45, 0.05], [0.62, 0.1], [0.78, 0.85], [1.0, 0.95]],
        color: Vec::new(),
        gradient_opacity: None,
    };
    apply_colormap(&mut t, Colormap::Inferno);
    let mut h = harness_with(t);
    h.state_mut().editor.log_scale = true;
    // Select a point, so the snapshot shows a selection and its fields.
    let at0 = geometry(&h).opacity_pos([0.78, 0.85]);
    click_at(&mut h, at0, PointerButton::Primary);
    h.remove_cursor();
    h.run();
    assert_eq!(h.state().editor.selected, Some(Handle::Opacity(5)));
    let _: Vec<_> = ["range", "Fit to data", "Clip 1-99 %", "point 6/7"].iter().map(|l| h.get_by_label(l)).collect();
    h.step();
    h.snapshot("transfer_editor");
}

/// The joint histogram of value and gradient magnitude behind the curve: the
/// checkbox turns it on, the two materials show as blobs at the bottom and
/// the sphere's boundary as an arch between them (the snapshot), and the
/// curve stays editable over it.
#[test]
fn the_joint_histogram_shows_behind_the_curve() {
    let mut h = harness_with(three_point_transfer());
    assert!(!h.state().editor.shows_joint());
    h.get_by_label("joint").click();
    h.run();
    assert!(h.state().editor.shows_joint());
    let joint = h.state().joint.clone().expect("a scalar volume");
    // Tissue (about 300) and bone (about 800) are flat: most voxels in the bottom rows.
    let bottom: u32 = joint.counts[..joint.value_bins * GRADIENT_BINS / 4].iter().sum();
    assert!(bottom as usize > 32 * 32 * 32, "{bottom}");
    let from = geometry(&h).opacity_pos([0.6, 0.8]);
    drag(&mut h, from, from + vec2(0.0, 20.0));
    assert!(h.state().transfer.opacity[1][1] < 0.8, "{:?}", h.state().transfer.opacity);
    h.remove_cursor();
    h.run();
    h.snapshot("transfer_editor_joint");
}

/// The colour map box names the map the stops hold, not the last one picked:
/// a preset's own colours read "custom" (it once read "grey" for ct-bone's).
#[test]
fn the_colour_map_shown_is_the_one_the_stops_hold() {
    assert_eq!(colormap_of(&Transfer::default()), Some(Colormap::Grey), "the default black-to-white ramp");
    let mut t = three_point_transfer();
    t.color = vec![[0.0, 0.9, 0.8, 0.6], [1.0, 1.0, 0.95, 0.9]];
    assert_eq!(colormap_of(&t), None, "bone colours");
    apply_colormap(&mut t, Colormap::Viridis);
    assert_eq!(colormap_of(&t), Some(Colormap::Viridis));
    // The opacity moves the window the map was spread over, not its colours.
    t.opacity = vec![[0.0, 0.0], [0.4, 0.0], [1.0, 0.8]];
    assert_eq!(colormap_of(&t), Some(Colormap::Viridis));
    t.color[3][1] += 0.1;
    assert_eq!(colormap_of(&t), None, "an edited stop");
    let bone = volwb::preset::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("presets/ct-bone.toml")).unwrap();
    assert_eq!(colormap_of(&bone.transfer), None, "ct-bone's own colours");
}
