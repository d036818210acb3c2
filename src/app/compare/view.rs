//! The central panel in compare mode: each view's paint callback in its cell
//! (side by side, 2x2), the A/B split (both views rendered at the full
//! viewport size, each drawn clipped to its side of a draggable divider) or the
//! difference view; camera input per view; captions with per-view GPU time.

use egui::{Align2, Color32, FontId, Rect};

use crate::app::compare::difference::DifferenceCallback;
use crate::app::compare::{CELL_GAP, DrawnView, Layout, VIEW_NAMES};
use crate::app::{WorkbenchApp, input};

/// Width of the split view's divider grip, points.
const DIVIDER_GRIP: f32 = 12.0;

impl WorkbenchApp {
    /// Orbit/pan/zoom from `response` on the camera of view `index` (the
    /// shared one while linked).
    fn camera_input(&mut self, index: usize, response: &egui::Response, ui: &egui::Ui) {
        if self.compare.settings.linked_camera {
            input::camera_from_pointer(&mut self.params.camera, response, ui);
        } else {
            input::camera_from_pointer(&mut self.compare.settings.views[index].camera, response, ui);
        }
    }

    /// "A  stage 4 composite, N 32  1.23 ms" for a view's caption.
    fn caption(&self, index: usize) -> String {
        let o = &self.compare.settings.views[index].overrides;
        let time = if self.stable_readouts {
            "-- ms".to_owned()
        } else {
            crate::app::view::timing::frame_time_text(
                self.timing.last_gpu[index],
                self.timing.view_progress[index],
                self.timing.has_timestamps,
            )
        };
        format!("{}  {}  {time}{}", VIEW_NAMES[index], o.summary(), self.compare.reference.caption(index))
    }

    pub(in crate::app) fn compare_viewport(&mut self, ui: &mut egui::Ui, rect: Rect) {
        let ppp = ui.ctx().pixels_per_point();
        let frame = self.frame_counter;
        self.compare.drawn.clear();
        let layout = self.compare.layout;
        match layout {
            Layout::Row(_) | Layout::Grid => {
                let mut inspected = Vec::new();
                for (i, cell) in layout.cells(rect, CELL_GAP) {
                    let response = ui.interact(cell, ui.scope_id().with(("compare view", i)), egui::Sense::click_and_drag());
                    self.camera_input(i, &response, ui);
                    self.inspect_input(i, &response, cell, ui);
                    inspected.push((i, self.compare.settings.view_params(&self.params, i), self.full_image_size(cell, ppp)));
                    let size = self.image_size(cell, ppp);
                    let callback = self.view_callback(ui.ctx(), i, self.compare.settings.view_params(&self.params, i), size);
                    ui.painter().add(egui_wgpu::Callback::new_paint_callback(cell, callback));
                    self.compare.drawn.push(DrawnView { view: i, rect: cell, size });
                    caption(ui, cell, Align2::LEFT_TOP, &self.caption(i));
                }
                self.update_inspector(ui.ctx(), &inspected);
                for d in &self.compare.drawn {
                    self.inspector.draw_overlay(&ui.painter().with_clip_rect(d.rect.intersect(ui.clip_rect())), d.view, d.rect);
                }
            }
            Layout::Split => {
                let response = ui.interact(rect, ui.scope_id().with("split view"), egui::Sense::click_and_drag());
                let divider_x = rect.min.x + self.compare.split.clamp(0.0, 1.0) * rect.width();
                let grip = Rect::from_center_size(egui::pos2(divider_x, rect.center().y), egui::vec2(DIVIDER_GRIP, rect.height()));
                let divider = ui
                    .interact(grip, ui.scope_id().with("split divider"), egui::Sense::drag())
                    .on_hover_cursor(egui::CursorIcon::ResizeHorizontal)
                    .accessible_name("A/B divider");
                if divider.dragged()
                    && let Some(pos) = divider.interact_pointer_pos()
                {
                    self.compare.split = ((pos.x - rect.min.x) / rect.width()).clamp(0.0, 1.0);
                }
                // Unlinked: the drag moves the camera of the side it started on.
                let origin = ui.input(|i| i.pointer.press_origin()).unwrap_or(rect.center());
                let side = if origin.x < divider_x { 0 } else { 1 };
                self.camera_input(side, &response, ui);
                let pointer_side = match response.hover_pos() {
                    Some(p) if p.x >= divider_x => 1,
                    _ => 0,
                };
                self.inspect_input(pointer_side, &response, rect, ui);
                let divider_x = rect.min.x + self.compare.split * rect.width();
                let size = self.image_size(rect, ppp);
                let halves = [
                    Rect::from_min_max(rect.min, egui::pos2(divider_x, rect.max.y)),
                    Rect::from_min_max(egui::pos2(divider_x, rect.min.y), rect.max),
                ];
                for (i, half) in halves.into_iter().enumerate() {
                    let callback = self.view_callback(ui.ctx(), i, self.compare.settings.view_params(&self.params, i), size);
                    ui.painter()
                        .with_clip_rect(half.intersect(ui.clip_rect()))
                        .add(egui_wgpu::Callback::new_paint_callback(rect, callback));
                    self.compare.drawn.push(DrawnView { view: i, rect, size });
                }
                // Dark edge and light core, visible on any background.
                let core = if divider.hovered() || divider.dragged() { Color32::WHITE } else { Color32::from_gray(220) };
                let knob = egui::pos2(divider_x, rect.center().y);
                ui.painter().vline(divider_x, rect.y_range(), egui::Stroke::new(4.0, Color32::from_black_alpha(200)));
                ui.painter().vline(divider_x, rect.y_range(), egui::Stroke::new(2.0, core));
                ui.painter().circle(knob, 7.0, core, egui::Stroke::new(2.0, Color32::from_black_alpha(200)));
                let inspected: Vec<_> =
                    (0..2).map(|i| (i, self.compare.settings.view_params(&self.params, i), self.full_image_size(rect, ppp))).collect();
                self.update_inspector(ui.ctx(), &inspected);
                for (i, half) in halves.into_iter().enumerate() {
                    self.inspector.draw_overlay(&ui.painter().with_clip_rect(half.intersect(ui.clip_rect())), i, rect);
                }
                split_captions(ui, rect, &self.caption(0), &self.caption(1));
            }
            Layout::Difference => {
                let response = ui.interact(rect, ui.scope_id().with("difference view"), egui::Sense::click_and_drag());
                // Unlinked: a drag moves A's camera, Alt + drag B's, never both.
                let view = if !self.compare.settings.linked_camera && ui.input(|i| i.modifiers.alt) { 1 } else { 0 };
                self.camera_input(view, &response, ui);
                self.inspect_input(0, &response, rect, ui);
                let inspected: Vec<_> =
                    (0..2).map(|i| (i, self.compare.settings.view_params(&self.params, i), self.full_image_size(rect, ppp))).collect();
                self.update_inspector(ui.ctx(), &inspected);
                let size = self.image_size(rect, ppp);
                let (params_a, params_b) =
                    (self.compare.settings.view_params(&self.params, 0), self.compare.settings.view_params(&self.params, 1));
                self.repaint_until_shown(ui.ctx(), &[(0, &params_a), (1, &params_b)], size);
                let callback = DifferenceCallback {
                    a: 0,
                    b: 1,
                    params_a,
                    params_b,
                    size,
                    gain: self.compare.diff_gain,
                    frame,
                    tiling: self.view_tiling(),
                };
                ui.painter().add(egui_wgpu::Callback::new_paint_callback(rect, callback));
                self.inspector.draw_overlay(&ui.painter().with_clip_rect(rect.intersect(ui.clip_rect())), 0, rect);
                self.compare.drawn.push(DrawnView { view: 0, rect, size });
                self.compare.drawn.push(DrawnView { view: 1, rect, size });
                let psnr = match self.compare.psnr {
                    Some(p) if p.size == size => format!("PSNR {:.2} dB{}", p.db, if p.current { "" } else { " (updating)" }),
                    _ => "PSNR ...".to_owned(),
                };
                let moves = if self.compare.settings.linked_camera { "" } else { "   (drag: camera A, Alt + drag: camera B)" };
                let text = format!("|A - B| x {:.0}   {psnr}{moves}\n{}\n{}", self.compare.diff_gain, self.caption(0), self.caption(1));
                caption(ui, rect, Align2::LEFT_TOP, &text);
            }
        }
    }
}

/// Space between a caption's text and its plate's edge, points.
const CAPTION_MARGIN: egui::Vec2 = egui::vec2(6.0, 4.0);

/// Text on a dark plate in a corner of `rect`, wrapped at its width (a
/// narrow view's caption goes on over more lines rather than being cut).
fn caption(ui: &egui::Ui, rect: Rect, align: Align2, text: &str) {
    let painter = ui.painter().with_clip_rect(rect.intersect(ui.clip_rect()));
    let inner = rect.shrink2(CAPTION_MARGIN * 2.0);
    let anchor = align.pos_in_rect(&inner);
    let galley = painter.layout(text.to_owned(), FontId::monospace(12.0), Color32::WHITE, inner.width().max(1.0));
    plate(&painter, align.anchor_size(anchor, galley.size()), galley);
}

/// The split view's captions over the whole view, not each in its half, so
/// the divider never cuts one however far it is dragged: A at the top left,
/// B at the top right, or under A when the two do not fit side by side (each
/// wraps at the view's width).
fn split_captions(ui: &egui::Ui, rect: Rect, a: &str, b: &str) {
    let painter = ui.painter().with_clip_rect(rect.intersect(ui.clip_rect()));
    let inner = rect.shrink2(CAPTION_MARGIN * 2.0);
    let layout = |text: &str| painter.layout(text.to_owned(), FontId::monospace(12.0), Color32::WHITE, inner.width());
    let (galley_a, galley_b) = (layout(a), layout(b));
    let a_rect = Align2::LEFT_TOP.anchor_size(inner.left_top(), galley_a.size());
    let side_by_side = galley_a.size().x + galley_b.size().x + 4.0 * CAPTION_MARGIN.x <= inner.width();
    let b_anchor = if side_by_side { inner.right_top() } else { egui::pos2(inner.right(), a_rect.bottom() + 3.0 * CAPTION_MARGIN.y) };
    let b_rect = Align2::RIGHT_TOP.anchor_size(b_anchor, galley_b.size());
    plate(&painter, a_rect, galley_a);
    plate(&painter, b_rect, galley_b);
}

/// `galley` at `text_rect` on a dark plate.
fn plate(painter: &egui::Painter, text_rect: Rect, galley: std::sync::Arc<egui::Galley>) {
    painter.rect_filled(text_rect.expand2(CAPTION_MARGIN), 3.0, Color32::from_black_alpha(160));
    painter.galley(text_rect.min, galley, Color32::WHITE);
}
