//! One frame of the workbench ([`eframe::App::ui`]): the device check, the
//! background work that arrived, the keyboard, the panels around the central
//! view and the windows over it, then the frame's undo step.

use crate::app::compare;
use crate::app::view::ViewResources;
use crate::app::viewport::animated_light;
use crate::app::{WorkbenchApp, convergence, gallery, input, inspect, panels, slices, time};

impl WorkbenchApp {
    /// The inspector's pinned ray of the single view inside the box (entry,
    /// exit), for the slice views.
    fn inspector_ray(&self) -> Option<(glam::DVec3, glam::DVec3)> {
        let trace = &self.inspector.trace_of(0).filter(|_| self.inspector.open && self.inspector.pin.is_some())?.trace;
        let hit = trace.hit?;
        Some((trace.at(hit.tmin), trace.at(hit.tmax)))
    }

    fn poll_background_work(&mut self, ctx: &egui::Context) {
        if let Some(loaded) = self.volumes.loader.poll() {
            self.finish_load(loaded);
        }
        self.poll_labels(ctx);
        self.check_preset_on_disk(ctx);
        let now = self.now();
        self.sample_gpu_memory(ctx, now);
        // A load wakes the UI when something arrives (`loader::Waker`);
        // this only moves its progress readout on.
        if self.volumes.loader.in_progress().is_some() {
            ctx.request_repaint_after(std::time::Duration::from_millis(250));
        }
        if self.export.poll() {
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }
        match self.shader.watcher.poll() {
            Some(Ok(source)) => {
                let _ = self.reload_shader_source(&source);
            }
            Some(Err(e)) => self.shader.error = Some(e.to_string()),
            None => {}
        }
        if self.shader.watcher.enabled {
            ctx.request_repaint_after(std::time::Duration::from_millis(500));
        }
        let Some(rs) = &self.render_state else { return };
        let mut renderer = rs.renderer.write();
        if let Some(resources) = renderer.callback_resources.get_mut::<ViewResources>() {
            for t in resources.take_gpu_times() {
                self.viewport.observe_frame_time(&t);
                match (t.preview, self.timing.gpu.get_mut(t.view)) {
                    (false, Some(history)) => history.push(now, t.ms),
                    (true, _) if t.view == 0 => self.timing.preview.push(now, t.ms),
                    _ => {}
                }
                let slot = if t.preview { &mut self.timing.last_preview_gpu } else { &mut self.timing.last_gpu };
                if let Some(last) = slot.get_mut(t.view) {
                    *last = Some(t);
                }
            }
            // The frames that draw the rest of a progressive frame are asked
            // for where its views are laid out (`repaint_until_shown`).
            for (i, p) in self.timing.view_progress.iter_mut().enumerate() {
                *p = resources.progress(i);
            }
            if resources.timing_pending() {
                ctx.request_repaint_after(std::time::Duration::from_millis(30));
            }
        }
        if let Some(diff) = renderer.callback_resources.get_mut::<compare::difference::DifferenceResources>() {
            diff.poll(&rs.device);
            self.compare.psnr = diff.psnr();
            if let Some(p) = self.compare.psnr.filter(|p| p.current && self.compare.diff_gain_auto) {
                self.compare.diff_gain = p.fitted_gain;
            }
            if self.compare.enabled && self.compare.layout == compare::Layout::Difference && diff.pending() {
                ctx.request_repaint_after(std::time::Duration::from_millis(30));
            }
        }
    }
}

impl eframe::App for WorkbenchApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.frame_counter += 1;
        if self.frame_counter <= 3 {
            crate::app::start::mark(&format!("UI frame {} begins", self.frame_counter));
        }
        if let Some(cpu) = frame.info().cpu_usage {
            self.timing.cpu.push(self.now(), cpu as f64 * 1e3);
        }
        if self.notice_device_loss(&ctx) {
            // Nothing is painted on a lost device (egui-wgpu would panic):
            // empty frames while the window closes and `run` opens a new one.
            return;
        }
        self.poll_background_work(&ctx);
        self.handle_dropped_files(&ctx);
        self.follow_time(&ctx);
        let key_moving = input::keyboard(self, &ctx);
        if ctx.dragged_id().is_none() {
            self.viewport.drag_start = None;
        } else if self.viewport.drag_start.is_none() {
            self.viewport.drag_start = Some(self.undo_state());
        }
        // A drag joins in the view, once this frame's panels have changed what they change.
        self.viewport.interacting = self.viewport.interaction_preview && key_moving;
        if let Some(start) = self.viewport.light_animation {
            self.params.light_dir = animated_light(self.now() - start);
            ctx.request_repaint();
        }

        compare::reference::update(&mut self.compare, &self.params, self.volumes.cpu.as_ref(), self.render_state.as_ref(), &ctx);
        egui::Panel::top("toolbar").show(ui, |ui| {
            let windows = compare::panel::OpenWindows {
                inspector: self.inspector.open,
                slices: self.slices.open,
                convergence: self.convergence.open,
            };
            let action = compare::panel::toolbar(&mut self.compare, &self.params.camera, windows, ui);
            self.apply_some(action);
        });
        egui::Panel::left("controls").resizable(true).default_size(SIDE_PANEL_WIDTH).show(ui, |ui| {
            within_room(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| panels::controls(self, ui));
            });
        });
        egui::Panel::bottom("timing").resizable(false).show(ui, |ui| {
            let shown = self.timing_shown();
            panels::timing(&mut self.timing, &shown, ui);
        });
        if let Some(frames) = self.time_frames() {
            egui::Panel::bottom("time").resizable(false).show(ui, |ui| {
                let volume = self.volumes.cpu.as_deref().map(|c| &c.volume);
                let picked = time::bar(&mut self.time, frames, self.params.time, volume, ui);
                self.apply_some(picked);
            });
        }
        if self.inspector.open {
            egui::Panel::right("inspector").resizable(true).default_size(440.0).show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| inspect::panel::panel(&mut self.inspector, self.volumes.level_count(), ui));
            });
        }
        // Closing the inspector (button, toolbar or I) takes its pin and overlay away.
        if !self.inspector.open && self.inspector.pin.is_some() {
            self.inspector.unpin();
        }
        if self.slices.open {
            let sources = slices::SliceSources {
                volume: self.volumes.cpu.as_deref(),
                params: &self.params,
                compare: &self.compare,
                crop_enabled: self.cut.crop_enabled,
                inspector_ray: self.inspector_ray().filter(|_| !self.compare.enabled),
            };
            egui::Panel::right("slices").resizable(true).default_size(300.0).show(ui, |ui| slices::panel(&mut self.slices, &sources, ui));
        }
        egui::CentralPanel::default_margins().show(ui, |ui| self.viewport(ui));
        if self.convergence.open || self.convergence.running.is_some() {
            let can_run = self.volumes.cpu.is_some() && self.render_state.is_some();
            let level_count = self.level_count();
            let cx = convergence::ConvergenceContext { params: &mut self.params, level_count, can_run };
            let action = convergence::window(&mut self.convergence, cx, &ctx);
            self.apply_some(action);
        }
        if self.gallery.open {
            let action = gallery::window(&mut self.gallery, &self.presets, self.volumes.cpu.as_ref(), self.render_state.as_ref(), &ctx);
            self.apply_some(action);
        }

        // A run of changes while something is held is one undo step.
        let interacting =
            self.viewport.light_animation.is_some() || self.time.playing || ctx.input(|i| i.pointer.any_down() || !i.keys_down.is_empty());
        let state = self.undo_state();
        self.history.observe(&state, interacting);
        self.share_session();
    }
}

/// The side panel's starting width (points): its sections' widest rows (the
/// stage list's two columns, the TF editor) at the default font. The user
/// drags it wider or narrower; nothing in it changes it.
pub const SIDE_PANEL_WIDTH: f32 = 462.0;

/// Lays `add` out in exactly the room `ui` has left, clipped to it: content
/// wider than the room (a row of a compare view's overrides, a long message)
/// is cut at the edge instead of widening the panel, whose width is the
/// user's to drag (issue 25). A child `Ui` that is not a scope does not grow
/// its parent; the parent takes the room itself.
fn within_room(ui: &mut egui::Ui, add: impl FnOnce(&mut egui::Ui)) {
    let room = ui.available_rect_before_wrap();
    let mut child = ui.new_child(egui::UiBuilder::new().max_rect(room).layout(*ui.layout()));
    child.shrink_clip_rect(room);
    add(&mut child);
    ui.advance_cursor_after_rect(room);
}
