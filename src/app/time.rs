//! SPEC §8 time in the workbench: for a 4D volume, a bar under the view with
//! the frame slider, play/pause, frames per second and loop; `[` and `]`
//! step a frame. `params.time` is the frame, so a change is one undo step
//! (a whole playback is one) and marks the preset modified.
//!
//! A frame change prepares the new frame (its mip chain and skipping data)
//! on a worker thread and uploads it once ready; the frame shown stays until
//! then, and playback waits for each frame to be shown before the next.

use crate::app::action::Action;
use crate::app::background::{BackgroundTask, TaskError};
use crate::app::{CpuVolume, WorkbenchApp};
use crate::volume::Volume;
use crate::volume::prepared::PreparedVolume;

/// A frame being prepared: which, for which volume.
struct FrameTask {
    frame: u32,
    generation: u64,
    task: BackgroundTask<PreparedVolume>,
}

pub struct TimeState {
    pub playing: bool,
    /// Frames per second while playing.
    pub fps: f32,
    /// Playing past the last frame starts again (else it stops there).
    pub looping: bool,
    /// egui's clock (seconds) when the last frame was stepped to while playing.
    last_step: f64,
    pending: Option<FrameTask>,
    /// The last frame's preparation or upload error.
    pub error: Option<String>,
}

impl Default for TimeState {
    fn default() -> Self {
        Self { playing: false, fps: 5.0, looping: true, last_step: 0.0, pending: None, error: None }
    }
}

impl TimeState {
    /// The frame being prepared, if any.
    pub fn preparing(&self) -> Option<u32> {
        self.pending.as_ref().map(|p| p.frame)
    }
}

impl WorkbenchApp {
    /// `(frame shown, frames)` of a 4D volume, `None` for a 3D one.
    pub fn time_frames(&self) -> Option<(u32, u32)> {
        let cpu = self.volumes.cpu.as_ref()?;
        let n = cpu.volume.frame_count();
        (n > 1).then_some((cpu.frame, n))
    }

    /// Called each frame before the panels: the keys, playback, and the
    /// frame `params.time` picks prepared and uploaded when it is not shown.
    pub(in crate::app) fn follow_time(&mut self, ctx: &egui::Context) {
        let Some((_, frames)) = self.time_frames() else {
            self.time.playing = false;
            self.time.pending = None;
            return;
        };
        if !ctx.egui_wants_keyboard_input() {
            let (back, forward) = ctx.input(|i| (i.key_pressed(egui::Key::OpenBracket), i.key_pressed(egui::Key::CloseBracket)));
            let current = self.params.time.min(frames - 1);
            if back {
                self.params.time = if current == 0 { frames - 1 } else { current - 1 };
            }
            if forward {
                self.params.time = (current + 1) % frames;
            }
        }
        if self.time.playing {
            // egui's clock, not the wall's: playback follows the frames egui sees.
            let now = ctx.input(|i| i.time);
            let period = 1.0 / self.time.fps.max(0.1) as f64;
            let shown = self.time_frames().is_some_and(|(f, _)| f == self.params.time.min(frames - 1));
            if shown && self.time.pending.is_none() && now - self.time.last_step >= period {
                let next = self.params.time.min(frames - 1) + 1;
                if next < frames {
                    self.params.time = next;
                } else if self.time.looping {
                    self.params.time = 0;
                } else {
                    self.time.playing = false;
                }
                self.time.last_step = now;
            }
            ctx.request_repaint_after(std::time::Duration::from_secs_f64(period.min(0.05)));
        }
        self.poll_frame();
        self.start_frame_if_needed();
        if self.time.pending.is_some() {
            ctx.request_repaint_after(std::time::Duration::from_millis(15));
        }
    }

    /// Starts preparing the frame `params.time` picks, when it is neither
    /// shown nor being prepared.
    fn start_frame_if_needed(&mut self) {
        let Some(cpu) = self.volumes.cpu.clone() else { return };
        let want = cpu.volume.frame_of(self.params.time);
        if want == cpu.frame || self.time.pending.as_ref().is_some_and(|p| p.frame == want && p.generation == cpu.generation) {
            return;
        }
        if self.time.pending.is_some() {
            // One frame at a time: the one in flight finishes first.
            return;
        }
        let generation = cpu.generation;
        let task = BackgroundTask::spawn("frame", move || PreparedVolume::new(cpu.volume.clone().at_time(want)));
        self.time.pending = Some(FrameTask { frame: want, generation, task });
        if self.load_synchronously
            && let Some(p) = self.time.pending.take()
        {
            let outcome = p.task.wait();
            self.finish_frame(p.frame, p.generation, outcome);
        }
    }

    fn poll_frame(&mut self) {
        let Some(outcome) = self.time.pending.as_ref().and_then(|p| p.task.poll()) else { return };
        let p = self.time.pending.take().expect("polled above");
        self.finish_frame(p.frame, p.generation, outcome);
    }

    fn finish_frame(&mut self, frame: u32, generation: u64, outcome: Result<PreparedVolume, TaskError>) {
        // A volume loaded since (or labels attached since) is not this frame's.
        if self.volumes.cpu.as_ref().map(|c| c.generation) != Some(generation) {
            return;
        }
        let error = match outcome {
            Ok(PreparedVolume { volume, mips, skip }) => {
                self.replace_cpu_volume(CpuVolume { volume, mips, skip, frame, generation: 0 }).err().map(|e| e.to_string())
            }
            Err(e) => Some(e.to_string()),
        };
        self.time.error = error.map(|e| format!("frame {frame}: {e}"));
    }
}

/// The time bar under the view (4D volumes only), for `(shown, frames)` of
/// [`WorkbenchApp::time_frames`], the frame `time` that `params.time` asks
/// for, and the volume (its warning for a frame it lacks); the frame to go
/// to when one was picked. Playback's own settings change in `state`.
pub fn bar(
    state: &mut TimeState,
    (shown, frames): (u32, u32),
    mut time: u32,
    volume: Option<&Volume>,
    ui: &mut egui::Ui,
) -> Option<Action> {
    let mut action = None;
    ui.horizontal(|ui| {
        let play = if state.playing { "Pause" } else { "Play" };
        if ui.button(play).on_hover_text("Play the frames of the 4D volume").clicked() {
            state.playing = !state.playing;
            state.last_step = ui.input(|i| i.time);
            if state.playing && time >= frames - 1 && !state.looping {
                time = 0;
                action = Some(Action::SetFrame(time));
            }
        }
        let mut frame = time.min(frames - 1);
        let label = ui.label("Frame");
        let slider = egui::Slider::new(&mut frame, 0..=frames - 1).text(format!("of {frames}"));
        if ui.add(slider).labelled_by(label.id).on_hover_text("[ and ]: one frame back or on").changed() {
            time = frame;
            action = Some(Action::SetFrame(time));
        }
        let fps = ui.label("fps");
        ui.add(egui::DragValue::new(&mut state.fps).range(0.5..=60.0).speed(0.1).max_decimals(1)).labelled_by(fps.id);
        ui.checkbox(&mut state.looping, "Loop");
        if let Some(k) = state.preparing() {
            ui.spinner();
            ui.label(format!("preparing frame {k}"));
        } else if shown != time.min(frames - 1) {
            ui.spinner();
        }
        if let Some(w) = volume.and_then(|v| v.time_warning(time)) {
            ui.colored_label(ui.visuals().warn_fg_color, w);
        }
        if let Some(e) = &state.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
    });
    action
}
