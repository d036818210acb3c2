//! The central view: how it renders (render scale, interaction preview,
//! bands) and where it was drawn ([`ViewportState`]), the image size and
//! preview parameters of each view this frame, its paint callback, the
//! pointer's camera and inspector input, and the plates drawn over it.

use egui::RichText;

use crate::app::history::UndoState;
use crate::app::view::interaction::{MIN_SCALE, Quality, QualityController};
use crate::app::view::{self, GpuTime, ViewCallback, ViewResources};
use crate::app::{WorkbenchApp, input, transfer, volumes};
use crate::params::RenderParams;

/// How the central view renders, and where it was drawn last frame.
pub struct ViewportState {
    /// When a frame is rendered in bands over several UI frames.
    pub tiling: view::Tiling,
    /// Share of the viewport's pixels rendered, 0.25..=1.
    pub render_scale: f32,
    /// While the camera or a control is being dragged, render at a lower
    /// scale and fewer steps that hold [`Self::quality`]'s target frame
    /// time, and refine once the interaction ends.
    pub interaction_preview: bool,
    /// The adaptive interaction quality (issue 24): its target frame time
    /// (the setting) and the cost share it chose from the measured times.
    pub quality: QualityController,
    /// Pixel-steps of all the views drawn last frame at full quality (for the controller).
    pub full_work: f64,
    /// Set for the frames of an interaction that changes what is drawn (a
    /// drag that changed a parameter, the camera dragged, a camera key held).
    pub interacting: bool,
    /// The parameters when the drag in progress began: a drag that has not
    /// changed them (the split divider, the difference gain, a slice
    /// window's controls) draws no preview.
    pub(in crate::app) drag_start: Option<UndoState>,
    /// Start of the light animation (app clock seconds) while it runs.
    pub light_animation: Option<f64>,
    /// Where the view was drawn last frame (points) and its image size (pixels).
    pub rect: Option<egui::Rect>,
    pub size: [u32; 2],
    /// Width / height of the 3D view last frame (in compare, of its first
    /// view), drawn or not: a volume opened without a preset is framed for
    /// it. Before the first frame, that of the 3D view in the default
    /// 1280 x 800 window (802 x 635 pixels).
    pub aspect: f32,
}

impl ViewportState {
    pub fn new(tiling: view::Tiling) -> Self {
        Self {
            tiling,
            render_scale: 1.0,
            interaction_preview: true,
            quality: QualityController::default(),
            full_work: 0.0,
            interacting: false,
            drag_start: None,
            light_animation: None,
            rect: None,
            size: [0, 0],
            aspect: 802.0 / 635.0,
        }
    }
}

impl ViewportState {
    /// A measured GPU time, for the interaction quality's controller.
    pub(in crate::app) fn observe_frame_time(&mut self, t: &GpuTime) {
        let work = t.size[0] as f64 * t.size[1] as f64 * t.steps as f64;
        self.quality.observe(t.ms, work, self.full_work, t.preview);
    }
}

/// Light animation of the course: `normalize(cos t, 1, sin t)`.
pub fn animated_light(t: f64) -> glam::Vec3 {
    glam::Vec3::new(t.cos() as f32, 1.0, t.sin() as f32).normalize()
}

impl WorkbenchApp {
    /// What a drag frame renders now (the controller's choice for the
    /// settings' steps and render scale).
    pub fn interaction_quality(&self) -> Quality {
        self.viewport.quality.quality(self.viewport.render_scale, self.params.steps)
    }

    /// Share of the view's pixels rendered this frame: the render scale,
    /// lowered by the interaction quality during a drag.
    /// While a coarse preview of level L shows, 1 / 2^L of the render scale
    /// per axis (at least [`MIN_SCALE`]): its voxels are 2^L times level 0's,
    /// so about one pixel a voxel, and the first image costs that much less.
    pub fn effective_render_scale(&self) -> f32 {
        let scale = if self.viewport.interacting {
            (self.viewport.render_scale * self.interaction_quality().scale).max(MIN_SCALE)
        } else {
            self.viewport.render_scale
        };
        match &self.volumes.preview {
            Some(shown) => (scale / (1u32 << shown.of.level.min(8)) as f32).max(MIN_SCALE).min(scale),
            None => scale,
        }
    }

    /// How a view's frame is split into bands: a coarse preview's, drawn
    /// at its own low scale, in one pass (its cost is not known yet, and
    /// bands would each wait for a UI frame).
    pub fn view_tiling(&self) -> view::Tiling {
        if self.volumes.preview.is_some() { view::Tiling::Off } else { self.viewport.tiling }
    }

    /// What a view renders this frame: `params`, or during an interaction a
    /// cheaper preview of them (the interaction quality's share of the steps
    /// and shadow steps).
    pub fn preview(&self, mut params: RenderParams) -> RenderParams {
        if self.viewport.interacting {
            let share = self.viewport.quality.quality(self.viewport.render_scale, params.steps).step_share;
            let scaled = |steps: u32, least: u32| ((steps as f64 * share).round() as u32).max(least).min(steps);
            params.steps = scaled(params.steps, interaction_min_steps());
            params.shadow_steps = scaled(params.shadow_steps, 4);
        }
        params
    }

    /// The paint callback of view `view` showing `params` (its preview during
    /// an interaction); asks for the frames it still needs
    /// ([`ViewResources::next_frame_wanted`]).
    pub(crate) fn view_callback(&self, ctx: &egui::Context, view: usize, params: RenderParams, size: [u32; 2]) -> ViewCallback {
        let params = self.preview(params);
        self.repaint_until_shown(ctx, &[(view, &params)], size);
        ViewCallback { view, params, size, frame: self.frame_counter, preview: self.viewport.interacting, tiling: self.view_tiling() }
    }

    /// Asks for the frames that `(view, params)` at `size` still need: the
    /// rest of their bands, and their GPU times.
    pub(crate) fn repaint_until_shown(&self, ctx: &egui::Context, views: &[(usize, &RenderParams)], size: [u32; 2]) {
        let Some(rs) = &self.render_state else { return };
        let renderer = rs.renderer.read();
        let Some(resources) = renderer.callback_resources.get::<ViewResources>() else { return };
        let soonest = views
            .iter()
            .filter_map(|&(view, params)| resources.next_frame_wanted(view, params, size, self.view_tiling(), self.viewport.interacting))
            .min();
        if let Some(delay) = soonest {
            ctx.request_repaint_after(delay);
        }
    }

    /// The reduced quality a drag is drawn at, for the view's plate:
    /// "interactive 50 % x 64 steps" (None at full quality).
    pub fn interaction_text(&self) -> Option<String> {
        if !self.viewport.interacting {
            return None;
        }
        let steps = self.preview(self.params.clone()).steps;
        let scale = self.effective_render_scale();
        Some(format!("interactive {:.0} % x {steps} steps", scale * 100.0))
    }

    /// Offscreen image size for a view drawn in `rect` this frame.
    pub(crate) fn image_size(&self, rect: egui::Rect, ppp: f32) -> [u32; 2] {
        scaled_size(rect, ppp, self.effective_render_scale())
    }

    /// The image size of a view in `rect` once refined (no interaction preview).
    pub(crate) fn full_image_size(&self, rect: egui::Rect, ppp: f32) -> [u32; 2] {
        scaled_size(rect, ppp, self.viewport.render_scale)
    }

    /// The central view: interaction, then the paint callback.
    pub(in crate::app) fn viewport(&mut self, ui: &mut egui::Ui) {
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
        let first_view =
            self.compare.drawn.first().filter(|_| self.compare.enabled).map(|d| egui::vec2(d.size[0] as f32, d.size[1] as f32));
        let shown = first_view.unwrap_or(rect.size());
        if shown.x > 0.0 && shown.y > 0.0 {
            self.viewport.aspect = shown.x / shown.y;
        }
        // The crop and plane handles sit over the view: a drag on one is theirs, not the camera's.
        let handle_busy = self.cut_handles_input(ui, rect);
        // Ctrl + right drag on a scalar volume: window/level of the TF range
        // (as Slicer's window/level drag), instead of panning.
        let data_range = self.volumes.cpu.as_ref().and_then(|v| v.volume.data_range());
        let window_level = ui.input(|i| i.modifiers.command) && response.dragged_by(egui::PointerButton::Secondary);
        if let (true, Some(range)) = (window_level, data_range) {
            transfer::edits::window_level_drag(&mut self.params.transfer, range, response.drag_delta(), rect.size());
        } else if !self.compare.enabled && !handle_busy {
            input::camera_from_pointer(&mut self.params.camera, &response, ui);
        }
        // After the side panels and the camera above: what this frame's drag
        // has changed so far decides the preview (the compare views' camera
        // drags below count from the next frame).
        self.viewport.interacting |= self.viewport.interaction_preview && self.drag_changed_something();
        if let Some(message) = &self.device.gpu_error {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                message,
                egui::FontId::proportional(14.0),
                ui.visuals().error_fg_color,
            );
            return;
        }
        if self.volumes.info.is_none() {
            if self.volumes.loader.in_progress().is_some() {
                ui.scope_builder(egui::UiBuilder::new().max_rect(rect.shrink(24.0)), |ui| {
                    volumes::panel::load_progress(&mut self.volumes, self.stable_readouts, ui)
                });
                return;
            }
            let text = self.volumes.load_error.as_ref().map_or_else(|| "No volume".to_owned(), |e| format!("Could not open: {e}"));
            ui.put(rect.shrink(24.0), egui::Label::new(egui::RichText::new(text).size(16.0)).wrap());
            return;
        }
        let ppp = ui.ctx().pixels_per_point();
        let size = self.image_size(rect, ppp);
        self.viewport.rect = Some(rect);
        let full = self.full_image_size(rect, ppp);
        let views = if self.compare.enabled { self.compare.layout.view_count() } else { 1 };
        self.viewport.full_work = views as f64 * full[0] as f64 * full[1] as f64 * self.params.steps as f64;
        if self.compare.enabled {
            self.compare_viewport(ui, rect);
            let drawn: Vec<_> = self.compare.drawn.iter().map(|d| (d.view, d.size)).collect();
            self.note_accumulation(&drawn);
            self.quality_plate(ui, rect);
            self.error_plate(ui, rect);
            return;
        }
        self.viewport.size = size;
        self.inspect_input(0, &response, rect, ui);
        let inspected = vec![(0, self.params.clone(), self.full_image_size(rect, ppp))];
        self.update_inspector(ui.ctx(), &inspected);
        let callback = self.view_callback(ui.ctx(), 0, self.params.clone(), size);
        ui.painter().add(egui_wgpu::Callback::new_paint_callback(rect, callback));
        self.draw_cut_overlay(ui, rect);
        self.draw_crosshair(ui, rect);
        self.inspector.draw_overlay(&ui.painter().with_clip_rect(rect), 0, rect);
        self.band_progress_plate(ui, rect);
        self.note_accumulation(&[(0, size)]);
        self.quality_plate(ui, rect);
        self.error_plate(ui, rect);
    }

    /// Where the accumulation of each drawn `(view, image size)` stands once
    /// this frame is painted, for the plate and the captions.
    fn note_accumulation(&mut self, drawn: &[(usize, [u32; 2])]) {
        let mut frames = [None; view::MAX_VIEWS];
        if let Some(rs) = &self.render_state {
            let renderer = rs.renderer.read();
            if let Some(resources) = renderer.callback_resources.get::<ViewResources>() {
                for &(index, size) in drawn {
                    let shared =
                        if self.compare.enabled { self.compare.settings.view_params(&self.params, index) } else { self.params.clone() };
                    let params = self.preview(shared);
                    if let Some(slot) = frames.get_mut(index) {
                        *slot = resources.accumulation_after_paint(index, &params, size, self.viewport.interacting);
                    }
                }
            }
        }
        self.timing.view_accumulation = frames;
    }

    /// At the bottom right of the view: "frame k of K" while (and once) it
    /// accumulates, or the reduced quality of a drag.
    fn quality_plate(&self, ui: &mut egui::Ui, rect: egui::Rect) {
        let views = if self.compare.enabled { self.compare.layout.view_count() } else { 1 };
        let text = self.interaction_text().or_else(|| {
            let frames: Vec<String> = (0..views)
                .filter_map(|i| self.timing.view_accumulation.get(i).copied().flatten().map(|a| (i, a)))
                .map(|(i, (k, n))| {
                    let name = if self.compare.enabled { format!("{} ", crate::app::compare::VIEW_NAMES[i]) } else { String::new() };
                    format!("{name}frame {k} of {n}")
                })
                .collect();
            (!frames.is_empty()).then(|| frames.join(", "))
        });
        let Some(text) = text else { return };
        let area = egui::Rect::from_min_max(egui::pos2(rect.min.x + 8.0, rect.max.y - 40.0), rect.max - egui::vec2(8.0, 8.0));
        let mut child = ui.new_child(egui::UiBuilder::new().max_rect(area).layout(egui::Layout::bottom_up(egui::Align::Max)));
        egui::Frame::popup(ui.style()).show(&mut child, |ui| ui.label(text));
    }

    /// While the view's frame comes in bands, their progress at the bottom of
    /// the view: over the image, so the panels keep their size (a view that
    /// changed size would start its frame again).
    fn band_progress_plate(&self, ui: &mut egui::Ui, rect: egui::Rect) {
        let Some((done, bands)) = self.timing.view_progress[0] else { return };
        let area = egui::Rect::from_min_max(egui::pos2(rect.min.x + 8.0, rect.max.y - 40.0), rect.max - egui::vec2(8.0, 8.0));
        let mut child = ui.new_child(egui::UiBuilder::new().max_rect(area).layout(egui::Layout::bottom_up(egui::Align::Min)));
        egui::Frame::popup(ui.style()).show(&mut child, |ui| {
            ui.horizontal(|ui| {
                ui.add(egui::ProgressBar::new(done as f32 / bands as f32).desired_width(120.0).text(format!("{done}/{bands}")));
                ui.label("rendering in bands (the next change restarts it)");
            });
        });
    }

    /// A failed load's error over the top of the view, wrapped to its width,
    /// or the notice that the device was recreated (until dismissed).
    fn error_plate(&mut self, ui: &mut egui::Ui, rect: egui::Rect) {
        if let Some(notice) = self.device.notice.clone() {
            let area = egui::Rect::from_min_max(rect.min + egui::vec2(8.0, 8.0), egui::pos2(rect.max.x - 8.0, rect.max.y - 8.0));
            let mut child = ui.new_child(egui::UiBuilder::new().max_rect(area).layout(egui::Layout::top_down(egui::Align::Min)));
            egui::Frame::popup(ui.style()).show(&mut child, |ui| {
                ui.horizontal_wrapped(|ui| {
                    ui.label(RichText::new(notice).color(ui.visuals().warn_fg_color));
                    if ui.button("OK").clicked() {
                        self.device.notice = None;
                    }
                });
            });
            return;
        }
        let Some(error) = &self.volumes.load_error else { return };
        let area = egui::Rect::from_min_max(rect.min + egui::vec2(8.0, 8.0), egui::pos2(rect.max.x - 8.0, rect.max.y - 8.0));
        let mut child = ui.new_child(egui::UiBuilder::new().max_rect(area).layout(egui::Layout::top_down(egui::Align::Min)));
        let mut dismissed = false;
        egui::Frame::popup(ui.style()).show(&mut child, |ui| {
            ui.add(egui::Label::new(egui::RichText::new(format!("Could not open: {error}")).color(ui.visuals().error_fg_color)).wrap());
            // The volume shown stays; the message goes (the Volume section's copy with it).
            dismissed = ui.button("Dismiss").on_hover_text("Hide this message; the volume shown stays").clicked();
        });
        if dismissed {
            self.volumes.load_error = None;
        }
    }

    /// While the inspector is open, a click in view `view` (drawn in `rect`)
    /// pins the ray under the pointer, and with Shift held the pin follows the
    /// pointer; Ctrl+click (Cmd on macOS) pins and opens the inspector. A
    /// double-click only resets the camera: it takes back its first click's pin.
    pub(crate) fn inspect_input(&mut self, view: usize, response: &egui::Response, rect: egui::Rect, ui: &egui::Ui) {
        if response.double_clicked() {
            if let Some(saved) = self.pin_before_click.take() {
                self.inspector.restore_pin(saved);
            }
            return;
        }
        let open = self.inspector.open;
        let pos = if response.clicked() {
            let pins = open || ui.input(|i| i.modifiers.command_only());
            self.pin_before_click = pins.then(|| self.inspector.pin_snapshot());
            response.interact_pointer_pos().filter(|_| pins)
        } else if open && ui.input(|i| i.modifiers.shift_only()) && !response.dragged() {
            response.hover_pos()
        } else {
            None
        };
        if let Some(pos) = pos {
            let uv = (pos - rect.min) / rect.size();
            self.inspector.pin_at(view, glam::DVec2::new(uv.x as f64, uv.y as f64));
        }
    }

    /// Retraces the pinned ray of each inspected view (index, full-quality
    /// parameters, image size) and asks for a frame to show new numbers.
    pub(crate) fn update_inspector(&mut self, ctx: &egui::Context, views: &[(usize, RenderParams, [u32; 2])]) {
        if self.inspector.update(self.volumes.cpu.as_deref(), views) {
            ctx.request_repaint();
        }
    }
}

/// Fewest steps a drag preview marches.
fn interaction_min_steps() -> u32 {
    crate::app::view::interaction::MIN_STEPS
}

fn scaled_size(rect: egui::Rect, ppp: f32, scale: f32) -> [u32; 2] {
    [((rect.width() * ppp * scale).round() as u32).max(1), ((rect.height() * ppp * scale).round() as u32).max(1)]
}
