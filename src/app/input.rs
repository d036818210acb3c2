//! Camera and keyboard controls of the view: orbit by dragging, pan with the
//! right or middle button, zoom with the wheel, double-click to reset; keys
//! W/S dolly, A/D orbit, Q/E tilt, arrows pan (over a slice view they
//! step its slice instead), Space toggles the animated
//! light, 1-5 pick the stage, C toggles compare mode, I the ray inspector,
//! Escape unpins the inspected ray, Ctrl+Z / Ctrl+Shift+Z
//! (or Ctrl+Y) undo and redo.

use crate::camera::CameraFrame;
use crate::params::{Camera, Stage, limits};

use crate::app::WorkbenchApp;
use crate::app::action::Action;

/// Degrees of orbit per dragged point.
const ORBIT_DEG_PER_POINT: f32 = 0.4;
/// Keyboard orbit speed while a key is held, degrees per second.
const KEY_ORBIT_DEG_PER_S: f32 = 45.0;
/// What one tap of an orbit or tilt key turns, degrees (a tap may last less than a frame).
const KEY_TAP_DEG: f32 = 5.0;

fn clamp_camera(camera: &mut Camera) {
    camera.pitch_deg = camera.pitch_deg.clamp(*limits::PITCH_DEG.start(), *limits::PITCH_DEG.end());
    camera.distance = camera.distance.clamp(0.05, 100.0);
    camera.yaw_deg = (camera.yaw_deg + 180.0).rem_euclid(360.0) - 180.0;
}

/// Moves the orbit target in the view plane by a fraction of the distance.
fn pan(camera: &mut Camera, right_amount: f32, up_amount: f32) {
    let frame = CameraFrame::new(camera, 1, 1);
    let offset = frame.right.as_vec3() * right_amount + frame.up.as_vec3() * up_amount;
    camera.target += offset * camera.distance;
}

pub fn camera_from_pointer(camera: &mut Camera, response: &egui::Response, ui: &egui::Ui) {
    let delta = response.drag_delta();
    if response.dragged_by(egui::PointerButton::Primary) {
        camera.yaw_deg -= delta.x * ORBIT_DEG_PER_POINT;
        camera.pitch_deg += delta.y * ORBIT_DEG_PER_POINT;
    }
    if response.dragged_by(egui::PointerButton::Secondary) || response.dragged_by(egui::PointerButton::Middle) {
        let height = response.rect.height().max(1.0);
        pan(camera, -delta.x / height, delta.y / height);
    }
    // Only wheel events that arrive over the view: egui's smoothed scroll
    // goes on after a scroll over the side panel ends over the view.
    if response.hovered() {
        let scroll: f32 = ui.input(|i| {
            i.events
                .iter()
                .filter_map(|e| match e {
                    egui::Event::MouseWheel { unit: egui::MouseWheelUnit::Point, delta, .. } => Some(delta.y),
                    egui::Event::MouseWheel { unit: egui::MouseWheelUnit::Line, delta, .. } => Some(delta.y * 50.0),
                    egui::Event::MouseWheel { unit: egui::MouseWheelUnit::Page, delta, .. } => Some(delta.y * 500.0),
                    _ => None,
                })
                .sum()
        });
        if scroll != 0.0 {
            camera.distance *= (-scroll * 0.002).exp();
        }
    }
    if response.double_clicked() {
        *camera = Camera::default();
    }
    clamp_camera(camera);
}

/// Whether this frame's input holds a click followed by key presses or text:
/// a slow frame gathers what a user clicks and types at once, and the click
/// may give a number box the focus, which egui decides only while it draws
/// the panels, after the view keys are read. Such keys are not shortcuts
/// (typing 128 into a box used to switch to stage 8).
fn click_then_keys(input: &egui::InputState) -> bool {
    let click = input.events.iter().position(|e| matches!(e, egui::Event::PointerButton { pressed: true, .. }));
    click.is_some_and(|at| input.events[at..].iter().any(|e| matches!(e, egui::Event::Key { pressed: true, .. } | egui::Event::Text(_))))
}

/// Applies the view keys; returns whether a camera key is held (the view is
/// being moved).
///
/// This one takes the whole app, unlike the panels: the keys are app-level
/// input that no panel owns, read once before the panels draw, and they reach
/// across features (undo, compare, the inspector, the stage, the camera, the
/// light, playback), so lending each part would lend the app. Undo and redo
/// still go through [`WorkbenchApp::apply`].
pub fn keyboard(app: &mut WorkbenchApp, ctx: &egui::Context) -> bool {
    if ctx.egui_wants_keyboard_input() || ctx.input(click_then_keys) {
        return false;
    }
    // Redo first: Ctrl+Z would also match Ctrl+Shift+Z.
    let redo = egui::KeyboardShortcut::new(egui::Modifiers::COMMAND | egui::Modifiers::SHIFT, egui::Key::Z);
    let redo_y = egui::KeyboardShortcut::new(egui::Modifiers::COMMAND, egui::Key::Y);
    let undo = egui::KeyboardShortcut::new(egui::Modifiers::COMMAND, egui::Key::Z);
    if ctx.input_mut(|i| i.consume_shortcut(&redo) || i.consume_shortcut(&redo_y)) {
        app.apply(Action::Redo);
    } else if ctx.input_mut(|i| i.consume_shortcut(&undo)) {
        app.apply(Action::Undo);
    }
    if ctx.input(|i| i.key_pressed(egui::Key::C) && i.modifiers.is_none()) {
        app.compare.enabled = !app.compare.enabled;
    }
    if ctx.input(|i| i.key_pressed(egui::Key::I) && i.modifiers.is_none()) {
        app.inspector.open = !app.inspector.open;
    }
    if ctx.input(|i| i.key_pressed(egui::Key::Escape)) && app.inspector.pin.is_some() {
        app.inspector.unpin();
    }
    let (dt, keys) = ctx.input(|i| (i.stable_dt.min(0.1), i.keys_down.clone()));
    // A fresh press (not the key repeat) turns a fixed step, so a tap does something.
    let tapped = |key: egui::Key| {
        ctx.input(|i| i.events.iter().any(|e| matches!(e, egui::Event::Key { key: k, pressed: true, repeat: false, modifiers, .. } if *k == key && modifiers.is_none())))
    };
    let camera = &mut app.params.camera;
    for (key, yaw, pitch) in [(egui::Key::A, -1.0, 0.0), (egui::Key::D, 1.0, 0.0), (egui::Key::Q, 0.0, -1.0), (egui::Key::E, 0.0, 1.0)] {
        if tapped(key) {
            camera.yaw_deg += yaw * KEY_TAP_DEG;
            camera.pitch_deg += pitch * KEY_TAP_DEG;
        }
    }
    let mut moving = false;
    let down = |k: egui::Key| keys.contains(&k);
    let orbit = KEY_ORBIT_DEG_PER_S * dt;
    if down(egui::Key::W) {
        camera.distance *= (-dt).exp();
        moving = true;
    }
    if down(egui::Key::S) {
        camera.distance *= dt.exp();
        moving = true;
    }
    if down(egui::Key::A) {
        camera.yaw_deg -= orbit;
        moving = true;
    }
    if down(egui::Key::D) {
        camera.yaw_deg += orbit;
        moving = true;
    }
    if down(egui::Key::Q) {
        camera.pitch_deg -= orbit;
        moving = true;
    }
    if down(egui::Key::E) {
        camera.pitch_deg += orbit;
        moving = true;
    }
    let pan_step = 0.5 * dt;
    // Over a slice view the arrows step its slice and move its crosshair
    // (`slices::slice_pane` reads them); the rest of the window keeps the pan.
    let arrows_pan = !app.slices.pointer_over_slice(ctx);
    for (key, right, up) in [
        (egui::Key::ArrowLeft, -pan_step, 0.0),
        (egui::Key::ArrowRight, pan_step, 0.0),
        (egui::Key::ArrowUp, 0.0, pan_step),
        (egui::Key::ArrowDown, 0.0, -pan_step),
    ] {
        if arrows_pan && down(key) {
            pan(camera, right, up);
            moving = true;
        }
    }
    clamp_camera(camera);
    if moving {
        ctx.request_repaint();
    }
    let held = moving;
    if ctx.input(|i| i.key_pressed(egui::Key::Space)) {
        app.viewport.light_animation = match app.viewport.light_animation {
            Some(_) => None,
            None => Some(app.now()),
        };
    }
    let stage_keys = [
        egui::Key::Num1,
        egui::Key::Num2,
        egui::Key::Num3,
        egui::Key::Num4,
        egui::Key::Num5,
        egui::Key::Num6,
        egui::Key::Num7,
        egui::Key::Num8,
    ];
    for (key, stage) in stage_keys.into_iter().zip(Stage::ALL) {
        if ctx.input(|i| i.key_pressed(key)) {
            app.params.stage = stage;
        }
    }
    held
}
