//! Step convergence in the workbench: renders the current view (every view in
//! compare mode) at each value of steps, shadow steps, shadow mip or
//! accumulated jittered frames on a
//! background thread with its own offscreen renderer on the app's device, with
//! progress and cancel, and plots PSNR against the most accurate value beside
//! the GPU time of each, so the cheapest good-enough value can be picked.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use egui::RichText;
use egui_plot::{Line, Plot, PlotPoints, Points, VLine};

use crate::bench::converge::{self, Sweep, SweepError, SweepParam};
use crate::params::RenderParams;
use crate::render::OffscreenRenderer;
use crate::render::context::GpuContext;

use crate::app::action::Action;
use crate::app::background::BackgroundTask;
use crate::app::compare::VIEW_NAMES;
use crate::app::{CpuVolume, WorkbenchApp};

/// Why a sweep stopped without its results.
#[derive(Debug, thiserror::Error)]
pub enum ConvergenceError {
    /// The sweep's offscreen renderer could not start or take the volume.
    #[error(transparent)]
    Setup(#[from] crate::render::RenderError),
    #[error("cancelled")]
    Cancelled,
    #[error(transparent)]
    Sweep(SweepError),
}

/// One view's finished sweep.
#[derive(Clone, Debug)]
pub struct ViewSweep {
    pub view: usize,
    /// The parameters swept from (the swept key varies around them).
    pub params: RenderParams,
    pub size: [u32; 2],
    pub sweep: Sweep,
}

/// A sweep running on its thread.
pub struct RunningSweep {
    cancel: Arc<AtomicBool>,
    /// Renders done and in all.
    progress: Arc<Mutex<(usize, usize)>>,
    task: BackgroundTask<Result<Vec<ViewSweep>, ConvergenceError>>,
}

impl RunningSweep {
    pub fn progress(&self) -> (usize, usize) {
        *self.progress.lock().unwrap()
    }
}

pub struct ConvergenceState {
    pub open: bool,
    pub param: SweepParam,
    /// Values to sweep; `None` takes [`SweepParam::default_values`].
    pub values: Option<Vec<u32>>,
    /// Timed frames per value.
    pub frames: u32,
    /// Render at this fraction of the view's image size (1 or 0.5).
    pub scale: f32,
    /// "Good enough": the cheapest value at or above this PSNR is suggested.
    pub target_db: f64,
    pub running: Option<RunningSweep>,
    pub results: Vec<ViewSweep>,
    pub error: Option<String>,
    /// Called on the sweep thread with `(done, total)` of each view's sweep at
    /// every progress report, before the cancel flag is read (tests hold the
    /// sweep at a known point with it).
    pub progress_hook: Option<ProgressHook>,
}

/// See [`ConvergenceState::progress_hook`].
pub type ProgressHook = Arc<dyn Fn(usize, usize) + Send + Sync>;

impl Default for ConvergenceState {
    fn default() -> Self {
        Self {
            open: false,
            param: SweepParam::Steps,
            values: None,
            frames: 2,
            scale: 1.0,
            target_db: 40.0,
            running: None,
            results: Vec::new(),
            error: None,
            progress_hook: None,
        }
    }
}

impl ConvergenceState {
    /// Collects a finished sweep; true while one is still running.
    pub fn poll(&mut self) -> bool {
        let Some(running) = &self.running else { return false };
        match running.task.poll() {
            None => return true,
            Some(Ok(Ok(results))) => {
                self.results = results;
                self.error = None;
            }
            // The sweep's error, or its thread's panic: shown in the window.
            Some(Ok(Err(e))) => self.error = Some(e.to_string()),
            Some(Err(e)) => self.error = Some(e.to_string()),
        }
        self.running = None;
        false
    }

    pub fn cancel(&self) {
        if let Some(r) = &self.running {
            r.cancel.store(true, Ordering::Relaxed);
        }
    }

    /// The cheapest swept value of `sweep` whose PSNR reaches the target.
    pub fn suggestion(&self, sweep: &Sweep) -> Option<u32> {
        sweep.points.iter().find(|p| p.psnr_db >= self.target_db).map(|p| p.value)
    }
}

/// Starts sweeping `views` (index, parameters, image size) on a thread.
pub fn start(
    state: &mut ConvergenceState,
    render_state: &egui_wgpu::RenderState,
    volume: Arc<CpuVolume>,
    views: Vec<(usize, RenderParams, [u32; 2])>,
) {
    let param = state.param;
    let level_count = volume.mips.level_count();
    let values = state.values.clone().unwrap_or_else(|| param.default_values(level_count));
    // Check every view before starting, so a bad setting fails at once.
    for (view, params, _) in &views {
        if let Err(e) = converge::sweep_values(param, params.stage, &values, level_count) {
            state.error = Some(format!("view {}: {e}", VIEW_NAMES[*view]));
            return;
        }
    }
    let ctx = GpuContext::from_parts(render_state.device.clone(), render_state.queue.clone(), render_state.adapter.get_info());
    let cancel = Arc::new(AtomicBool::new(false));
    let progress = Arc::new(Mutex::new((0, 0)));
    let frames = state.frames.max(1);
    let (thread_cancel, thread_progress) = (cancel.clone(), progress.clone());
    let hook = state.progress_hook.clone();
    let task = BackgroundTask::spawn("convergence", move || {
        run_sweeps(ctx, &volume, &views, param, &values, frames, &thread_cancel, &thread_progress, hook.as_deref())
    });
    state.error = None;
    state.running = Some(RunningSweep { cancel, progress, task });
}

#[allow(clippy::too_many_arguments)]
/// The sweep thread: every view in turn on its own offscreen renderer.
fn run_sweeps(
    ctx: GpuContext,
    volume: &CpuVolume,
    views: &[(usize, RenderParams, [u32; 2])],
    param: SweepParam,
    values: &[u32],
    frames: u32,
    cancel: &AtomicBool,
    progress: &Mutex<(usize, usize)>,
    hook: Option<&(dyn Fn(usize, usize) + Send + Sync)>,
) -> Result<Vec<ViewSweep>, ConvergenceError> {
    let mut renderer = OffscreenRenderer::new(ctx)?;
    renderer.set_volume_with(&volume.volume, &volume.mips, volume.skip.clone())?;
    let mut results = Vec::new();
    for (k, (view, params, size)) in views.iter().enumerate() {
        let mut report = |done: usize, total: usize| {
            // Views run one after another; progress counts over all of them.
            *progress.lock().unwrap() = (k * total + done, views.len() * total);
            if let Some(hook) = hook {
                hook(done, total);
            }
            !cancel.load(Ordering::Relaxed)
        };
        let sweep =
            converge::run_sweep(&mut renderer, params, size[0], size[1], param, values, frames, &mut report).map_err(|e| match e {
                SweepError::Cancelled => ConvergenceError::Cancelled,
                e => ConvergenceError::Sweep(e),
            })?;
        results.push(ViewSweep { view: *view, params: params.clone(), size: *size, sweep });
    }
    Ok(results)
}

/// The x coordinate of a swept value: log2 for step counts, the level for mips.
fn x_of(param: SweepParam, value: u32) -> f64 {
    if param.levels() { value as f64 } else { (value.max(1) as f64).log2() }
}

fn value_label(param: SweepParam, x: f64) -> String {
    if param.levels() { format!("{x:.0}") } else { format!("{:.0}", x.exp2()) }
}

/// What the window reads besides its [`ConvergenceState`]: the parameters
/// (*Use* sets the swept key in them), the volume's mip levels, and whether
/// a sweep can start (a volume and a device).
pub struct ConvergenceContext<'a> {
    pub params: &'a mut RenderParams,
    pub level_count: u32,
    pub can_run: bool,
}

/// The convergence window; *Run* is the returned action
/// ([`Action::RunConvergence`], which knows the views shown).
pub fn window(state: &mut ConvergenceState, cx: ConvergenceContext, ctx: &egui::Context) -> Option<Action> {
    if state.poll() {
        ctx.request_repaint_after(std::time::Duration::from_millis(100));
    }
    let mut open = state.open;
    let mut action = None;
    egui::Window::new("Step convergence")
        .open(&mut open)
        .default_pos(egui::pos2(360.0, 320.0))
        .default_width(460.0)
        .show(ctx, |ui| action = contents(state, cx, ui));
    state.open = open;
    action
}

impl WorkbenchApp {
    /// [`Action::RunConvergence`]: sweeps the views shown now.
    pub(in crate::app) fn run_convergence(&mut self) {
        let views = views_to_sweep(self);
        if let (Some(rs), Some(volume)) = (self.render_state.clone(), self.volumes.cpu.clone()) {
            start(&mut self.convergence, &rs, volume, views);
        }
    }
}

/// The views to sweep: the shown view, or every compare view, at full quality.
fn views_to_sweep(app: &WorkbenchApp) -> Vec<(usize, RenderParams, [u32; 2])> {
    let scale = app.convergence.scale;
    let scaled = |[w, h]: [u32; 2]| [((w as f32 * scale).round() as u32).max(1), ((h as f32 * scale).round() as u32).max(1)];
    if app.compare.enabled {
        let mut views: Vec<_> =
            app.compare.drawn.iter().map(|d| (d.view, app.compare.settings.view_params(&app.params, d.view), scaled(d.size))).collect();
        views.dedup_by_key(|v| v.0);
        views
    } else {
        vec![(0, app.params.clone(), scaled(app.viewport.size))]
    }
}

fn contents(state: &mut ConvergenceState, cx: ConvergenceContext, ui: &mut egui::Ui) -> Option<Action> {
    let running = state.running.is_some();
    ui.add_enabled_ui(!running, |ui| {
        ui.horizontal(|ui| {
            let label = ui.label("Sweep");
            let before = state.param;
            egui::ComboBox::from_id_salt("sweep param")
                .selected_text(state.param.title())
                .show_ui(ui, |ui| {
                    for p in SweepParam::all() {
                        ui.selectable_value(&mut state.param, p, p.title());
                    }
                })
                .response
                .labelled_by(label.id);
            if state.param != before {
                state.values = None;
            }
            let label = ui.label("Frames");
            ui.add(egui::DragValue::new(&mut state.frames).range(1..=20)).labelled_by(label.id);
            let label = ui.label("Size");
            egui::ComboBox::from_id_salt("sweep scale")
                .selected_text(if state.scale < 1.0 { "half view" } else { "view" })
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut state.scale, 1.0, "view");
                    ui.selectable_value(&mut state.scale, 0.5, "half view");
                })
                .response
                .labelled_by(label.id);
        });
    });
    let level_count = cx.level_count;
    let values = state.values.clone().unwrap_or_else(|| state.param.default_values(level_count));
    let reference = if state.param == SweepParam::Accumulate {
        "jitter on; the reference is a many-step render (post, no jitter)"
    } else {
        "the most accurate is the reference"
    };
    ui.label(RichText::new(format!("values {values:?}; {reference}")).small());
    let mut action = None;
    ui.horizontal(|ui| match &state.running {
        Some(r) => {
            let (done, total) = r.progress();
            let fraction = if total > 0 { done as f32 / total as f32 } else { 0.0 };
            ui.add(egui::ProgressBar::new(fraction).desired_width(260.0).text(format!("{done} / {total} renders")));
            if ui.button("Cancel").clicked() {
                state.cancel();
            }
        }
        None => {
            if ui.add_enabled(cx.can_run, egui::Button::new("Run")).on_hover_text("Render the view at each value (offscreen)").clicked() {
                action = Some(Action::RunConvergence);
            }
        }
    });
    if let Some(e) = &state.error {
        ui.colored_label(ui.visuals().error_fg_color, e);
    }
    if !state.results.is_empty() {
        results(state, cx.params, ui);
    }
    action
}

fn results(state: &mut ConvergenceState, params: &mut RenderParams, ui: &mut egui::Ui) {
    let results = state.results.clone();
    let param = results[0].sweep.param;
    let multi = results.len() > 1;
    let name = |r: &ViewSweep, what: &str| if multi { format!("{}: {what}", VIEW_NAMES[r.view]) } else { what.to_owned() };
    ui.horizontal(|ui| {
        let label = ui.label("Good enough at");
        ui.add(egui::DragValue::new(&mut state.target_db).range(20.0..=99.0).suffix(" dB")).labelled_by(label.id);
    });
    let current = param.get(params);
    let group = egui::Id::unique("convergence x axis");
    let formatter = move |mark: egui_plot::GridMark, _: &std::ops::RangeInclusive<f64>| value_label(param, mark.value);
    Plot::new("convergence psnr")
        .height(180.0)
        .link_axis(group, [true, false])
        .y_axis_label("PSNR dB")
        .x_axis_formatter(formatter)
        .x_grid_spacer(egui_plot::uniform_grid_spacer(|_| [1.0, 2.0, 4.0]))
        .y_grid_spacer(egui_plot::uniform_grid_spacer(|_| [10.0, 20.0, 40.0]))
        .allow_scroll(false)
        .legend(egui_plot::Legend::default().position(egui_plot::Corner::RightBottom))
        .show(ui, |plot| {
            for r in &results {
                let points: Vec<[f64; 2]> = r.sweep.points.iter().map(|p| [x_of(param, p.value), p.psnr_db]).collect();
                plot.line(Line::new(name(r, "PSNR"), PlotPoints::from(points.clone())));
                plot.points(Points::new(name(r, "PSNR"), PlotPoints::from(points)).radius(3.0));
            }
            plot.vline(VLine::new("current", x_of(param, current)).style(egui_plot::LineStyle::dotted_loose()));
        });
    // Room above the dearest point for the legend in the top corner.
    let dearest = results.iter().flat_map(|r| &r.sweep.points).map(|p| p.gpu_ms.unwrap_or(p.wall_ms)).fold(0.0, f64::max);
    Plot::new("convergence ms")
        .height(120.0)
        .link_axis(group, [true, false])
        .include_y(0.0)
        .include_y(dearest * 1.3)
        .y_axis_label("GPU ms")
        // 1-2-5 steps with the decimals they need (the default showed only "0").
        .y_grid_spacer(crate::app::panels::time_grid)
        .y_axis_formatter(|mark, _| crate::app::panels::time_label(mark))
        .x_axis_label(param.title())
        .x_axis_formatter(formatter)
        .x_grid_spacer(egui_plot::uniform_grid_spacer(|_| [1.0, 2.0, 4.0]))
        .allow_scroll(false)
        .legend(egui_plot::Legend::default().position(egui_plot::Corner::LeftTop))
        .show(ui, |plot| {
            for r in &results {
                let points: Vec<[f64; 2]> = r.sweep.points.iter().map(|p| [x_of(param, p.value), p.gpu_ms.unwrap_or(p.wall_ms)]).collect();
                plot.line(Line::new(name(r, "ms"), PlotPoints::from(points.clone())));
                plot.points(Points::new(name(r, "ms"), PlotPoints::from(points)).radius(3.0));
            }
        });
    for r in &results {
        ui.horizontal(|ui| {
            let prefix = if multi { format!("{}: ", VIEW_NAMES[r.view]) } else { String::new() };
            match state.suggestion(&r.sweep) {
                Some(v) => {
                    let ms = r.sweep.points.iter().find(|p| p.value == v).and_then(|p| p.gpu_ms.or(Some(p.wall_ms))).unwrap_or(0.0);
                    // The order of the values, not the measured times, which are
                    // noisy (a coarser mip level is not always faster on lavapipe).
                    let which = if param.levels() { "coarsest level" } else { "fewest" };
                    ui.label(format!("{prefix}{which} at >= {:.0} dB: {} = {v} ({ms:.2} ms)", state.target_db, param.name()));
                    if ui.button(format!("Use {v}")).clicked() {
                        param.set(params, v);
                    }
                }
                None => {
                    ui.label(format!("{prefix}no swept value reaches {:.0} dB", state.target_db));
                }
            }
        });
    }
    egui::CollapsingHeader::new("Table").show(ui, |ui| {
        egui::Grid::new("convergence table").striped(true).show(ui, |ui| {
            for h in ["view", param.name(), "PSNR dB", "GPU ms", "wall ms"] {
                ui.label(RichText::new(h).strong());
            }
            ui.end_row();
            for r in &results {
                for p in &r.sweep.points {
                    ui.label(VIEW_NAMES[r.view]);
                    ui.label(p.value.to_string());
                    ui.label(format!("{:.2}", p.psnr_db));
                    ui.label(p.gpu_ms.map_or("-".to_owned(), |ms| format!("{ms:.2}")));
                    ui.label(format!("{:.2}", p.wall_ms));
                    ui.end_row();
                }
            }
        });
    });
    let [w, h] = results[0].size;
    ui.label(RichText::new(format!("{w} x {h}, reference {}", results[0].sweep.reference.describe(param))).small());
}
