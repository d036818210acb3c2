//! The ray inspector panel: the pinned ray's numbers (tmin, tmax, dt, the
//! pixel, where 99 % opacity is reached), a plot of A, a_i, the accumulated
//! alpha and the illumination along the ray, colour strips of each sample's
//! colour and contribution, and the light ray of one sample (stage 5). In
//! compare mode every view's ray is in the same plot, one line style per view.

use egui::{Color32, RichText, Sense};
use egui_plot::{Line, LineStyle, Plot, PlotPoints, VLine};
use glam::DVec3;

use crate::inspect::OPACITY_MARK;
use crate::params::Stage;
use crate::reference::SampleStep;

use crate::app::compare::VIEW_NAMES;
use crate::app::inspect::{InspectorState, PlotAxis, ViewTrace};

/// Colours of the plotted quantities.
const COLOUR_A: Color32 = Color32::from_rgb(170, 170, 170);
const COLOUR_OPACITY: Color32 = Color32::from_rgb(240, 140, 40);
const COLOUR_ACCUMULATED: Color32 = Color32::from_rgb(80, 170, 250);
const COLOUR_ILLUMINATION: Color32 = Color32::from_rgb(235, 215, 60);
const COLOUR_TF_X: Color32 = Color32::from_rgb(200, 110, 230);
const COLOUR_N_DOT_L: Color32 = Color32::from_rgb(90, 210, 120);
const COLOUR_CHOSEN: Color32 = Color32::from_rgb(250, 90, 90);
/// Height of one colour strip, points.
const STRIP_HEIGHT: f32 = 14.0;

/// Line style of view `index`, so views stay apart in one plot.
fn view_style(index: usize) -> LineStyle {
    match index {
        0 => LineStyle::Solid,
        1 => LineStyle::dashed_loose(),
        2 => LineStyle::dotted_dense(),
        _ => LineStyle::dashed_dense(),
    }
}

/// The inspector's panel: its own state, and the volume's mip levels to read.
pub fn panel(inspector: &mut InspectorState, level_count: u32, ui: &mut egui::Ui) {
    ui.horizontal(|ui| {
        ui.heading("Ray inspector");
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
            if ui.button("Close").clicked() {
                inspector.open = false;
            }
            if inspector.pin.is_some() && ui.button("Unpin").clicked() {
                inspector.unpin();
            }
        });
    });
    if inspector.pin.is_none() {
        ui.label("Click a pixel in the view to pin its ray; hold Shift to follow the pointer.");
        return;
    }
    let traces = inspector.traces().to_vec();
    let Some(first) = traces.first() else {
        ui.label("The pinned ray is traced once a volume is loaded.");
        return;
    };
    let multi = traces.len() > 1;
    let [px, py] = first.trace.pixel;
    let [w, h] = first.trace.size;
    ui.label(format!("Pixel ({px}, {py}) of {w} x {h}: the CPU reference renderer's exact values"));
    for t in &traces {
        let p = &t.params;
        let approximations = [
            (p.mode == crate::params::Mode::Fast && p.stage == Stage::Shadows, "the fast mode reads illumination from a light volume"),
            (p.mode != crate::params::Mode::Naive && p.accel.early_termination, "early termination stops rays the reference marches on"),
        ];
        for (_, what) in approximations.iter().filter(|(on, _)| *on) {
            ui.label(
                RichText::new(format!("{}{what}: the view may differ from these values by a little", view_prefix(t, multi)))
                    .small()
                    .italics(),
            );
        }
    }
    summary_grid(ui, &traces);
    ui.horizontal(|ui| {
        ui.label("x axis");
        ui.radio_value(&mut inspector.axis, PlotAxis::T, "t");
        ui.radio_value(&mut inspector.axis, PlotAxis::Index, "sample i");
    });
    if traces.iter().all(|t| t.trace.samples.is_empty()) {
        let why = if first.trace.hit.is_none() {
            "The ray misses the box: the pixel is the background."
        } else {
            "Stages 1 and 2 take no samples along the ray."
        };
        ui.label(why);
        return;
    }
    if let Some(i) = along_ray_plot(ui, &traces, inspector.axis, multi) {
        inspector.light_sample = Some(i);
    }
    for t in &traces {
        colour_strips(ui, t, multi);
    }
    if traces.iter().any(|t| t.params.stage == Stage::Shadows) {
        ui.separator();
        light_section(inspector, level_count, ui, &traces);
    }
    for t in &traces {
        projection_and_iso(ui, t, multi);
    }
}

/// MIP / MinIP: the chosen sample; iso: the bracketing samples, the
/// bisection's intervals, the hit and its normal (SPEC §7).
fn projection_and_iso(ui: &mut egui::Ui, t: &ViewTrace, multi: bool) {
    let prefix = view_prefix(t, multi);
    let samples = &t.trace.samples;
    if let Some(i) = t.trace.chosen {
        let s = &samples[i];
        let what = if t.params.stage == Stage::Mip { "largest" } else { "smallest" };
        ui.label(format!("{prefix}chosen: sample {i} (the first with the {what} f = {:.4}), t {:.4}, A {:.4}", s.value, s.t, s.rgba.w));
    }
    if t.params.stage == Stage::Iso && t.trace.hit.is_some() {
        ui.separator();
        match &t.trace.iso {
            None => {
                ui.label(format!("{prefix}no sample reaches the iso value: the pixel is the background"));
            }
            Some(hit) => {
                ui.label(RichText::new(format!("{prefix}isosurface")).strong());
                let i = hit.sample as usize;
                if i == 0 {
                    ui.label(format!("sample 0 already reaches the iso value (f = {:.4}): the hit is t_0", samples[0].value));
                } else {
                    ui.label(format!(
                        "bracket: sample {} (f {:.4}) and sample {i} (f {:.4})",
                        i - 1,
                        samples[i - 1].value,
                        samples[i].value
                    ));
                }
                egui::Grid::new(("iso bisection", t.view)).striped(true).show(ui, |ui| {
                    for (k, [lo, hi]) in hit.bisection.iter().enumerate() {
                        ui.label(format!("step {}", k + 1));
                        ui.label(RichText::new(format!("[{lo:.5}, {hi:.5}]")).monospace());
                        ui.end_row();
                    }
                });
                ui.label(format!("hit t {:.5} at ({:.3}, {:.3}, {:.3})", hit.t, hit.pos.x, hit.pos.y, hit.pos.z));
                match hit.normal {
                    Some(n) => ui.label(format!(
                        "normal ({:.3}, {:.3}, {:.3}); lit rgb ({:.3}, {:.3}, {:.3})",
                        n.x, n.y, n.z, hit.lit.x, hit.lit.y, hit.lit.z
                    )),
                    None => ui.label("zero gradient: unlit"),
                };
            }
        }
    }
}

fn view_prefix(t: &ViewTrace, multi: bool) -> String {
    if multi { format!("{}: ", VIEW_NAMES[t.view]) } else { String::new() }
}

/// The ray's numbers, one column per view.
fn summary_grid(ui: &mut egui::Ui, traces: &[ViewTrace]) {
    egui::Grid::new("inspector summary").num_columns(traces.len() + 1).striped(true).show(ui, |ui| {
        if traces.len() > 1 {
            ui.label("");
            for t in traces {
                ui.label(RichText::new(format!("{} {}", VIEW_NAMES[t.view], t.params.stage.name())).strong());
            }
            ui.end_row();
        }
        let row = |ui: &mut egui::Ui, name: &str, value: &dyn Fn(&ViewTrace) -> String| {
            ui.label(name);
            for t in traces {
                ui.label(RichText::new(value(t)).monospace());
            }
            ui.end_row();
        };
        let hit = |f: fn(&crate::inspect::RayHit, &ViewTrace) -> String| {
            move |t: &ViewTrace| t.trace.hit.as_ref().map_or("-".to_owned(), |h| f(h, t))
        };
        row(ui, "Ray", &|t| match (&t.trace.hit, t.trace.starts_inside) {
            (None, _) => "misses the box".to_owned(),
            (Some(_), true) => "starts inside".to_owned(),
            (Some(_), false) => "hits the box".to_owned(),
        });
        row(ui, "tmin", &hit(|h, _| format!("{:.4}", h.tmin)));
        row(ui, "tmax", &hit(|h, _| format!("{:.4}", h.tmax)));
        row(ui, "dt = tmax - tmin", &hit(|h, _| format!("{:.4}", h.length)));
        row(ui, "step dt / N", &hit(|h, t| format!("{:.5} (N {})", h.step, t.params.steps)));
        row(ui, "Final alpha", &|t| if composites(t) { format!("{:.4}", t.trace.final_alpha()) } else { "-".to_owned() });
        row(ui, "99 % opaque at", &|t| match t.trace.opacity_reached {
            Some(i) => format!("i {i}, t {:.4}", t.trace.samples[i].t),
            None if composites(t) && t.trace.hit.is_some() => "never".to_owned(),
            None => "-".to_owned(),
        });
        ui.label("Pixel");
        for t in traces {
            ui.horizontal(|ui| {
                let [r, g, b] = t.trace.pixel_bytes;
                let (rect, _) = ui.allocate_exact_size(egui::vec2(14.0, 14.0), Sense::hover());
                ui.painter().rect_filled(rect, 2.0, Color32::from_rgb(r, g, b));
                ui.label(RichText::new(format!("{r} {g} {b}")).monospace());
            });
        }
        ui.end_row();
    });
}

fn composites(t: &ViewTrace) -> bool {
    matches!(t.params.stage, Stage::Composite | Stage::Shadows)
}

fn x_of(s: &SampleStep, axis: PlotAxis) -> f64 {
    match axis {
        PlotAxis::T => s.t,
        PlotAxis::Index => s.index as f64,
    }
}

/// A, a_i, accumulated alpha and illumination along each ray; returns the
/// sample clicked on (of the first view with samples).
fn along_ray_plot(ui: &mut egui::Ui, traces: &[ViewTrace], axis: PlotAxis, multi: bool) -> Option<usize> {
    let mut clicked = None;
    key(ui, traces, multi);
    // The whole ray inside the box: tmin to tmax, or sample 0 to N - 1.
    let (lo, hi) =
        traces.iter().filter_map(|t| t.trace.hit.as_ref().map(|h| (t, h))).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (t, h)| {
            match axis {
                PlotAxis::T => (lo.min(h.tmin), hi.max(h.tmax)),
                PlotAxis::Index => (lo.min(0.0), hi.max(t.params.steps.saturating_sub(1) as f64)),
            }
        });
    let mut plot = Plot::new("inspector plot");
    if lo <= hi {
        plot = plot.include_x(lo).include_x(hi);
    }
    plot.height(220.0)
        .include_y(0.0)
        .include_y(1.0)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .x_axis_label(match axis {
            PlotAxis::T => "t",
            PlotAxis::Index => "sample i",
        })
        .show(ui, |plot| {
            for t in traces {
                let samples = &t.trace.samples;
                if samples.is_empty() {
                    continue;
                }
                let prefix = view_prefix(t, multi);
                let style = view_style(t.view);
                let series =
                    |f: &dyn Fn(&SampleStep) -> f64| PlotPoints::from(samples.iter().map(|s| [x_of(s, axis), f(s)]).collect::<Vec<_>>());
                plot.line(Line::new(format!("{prefix}A"), series(&|s| s.rgba.w)).color(COLOUR_A).style(style));
                if samples.iter().any(|s| s.tf_x.is_some()) {
                    plot.line(Line::new(format!("{prefix}x_i"), series(&|s| s.tf_x.unwrap_or(0.0))).color(COLOUR_TF_X).style(style));
                }
                if samples.iter().any(|s| s.n_dot_l.is_some()) {
                    plot.line(
                        Line::new(format!("{prefix}n . L"), series(&|s| s.n_dot_l.unwrap_or(0.0))).color(COLOUR_N_DOT_L).style(style),
                    );
                }
                if let Some(i) = t.trace.chosen {
                    plot.vline(
                        VLine::new(format!("{prefix}chosen sample"), x_of(&samples[i], axis))
                            .color(COLOUR_CHOSEN)
                            .style(LineStyle::dotted_loose()),
                    );
                }
                if let Some(hit) = &t.trace.iso {
                    let at = match axis {
                        PlotAxis::T => hit.t,
                        PlotAxis::Index => hit.sample as f64,
                    };
                    plot.vline(VLine::new(format!("{prefix}iso hit"), at).color(COLOUR_CHOSEN).style(LineStyle::dotted_loose()));
                }
                if composites(t) {
                    plot.line(Line::new(format!("{prefix}a_i"), series(&|s| s.opacity)).color(COLOUR_OPACITY).style(style));
                    plot.line(
                        Line::new(format!("{prefix}accumulated alpha"), series(&|s| s.accumulated_alpha))
                            .color(COLOUR_ACCUMULATED)
                            .style(style)
                            .width(2.0),
                    );
                }
                if t.params.stage == Stage::Shadows {
                    plot.line(
                        Line::new(format!("{prefix}illumination"), series(&|s| s.illumination)).color(COLOUR_ILLUMINATION).style(style),
                    );
                }
                if let Some(i) = t.trace.opacity_reached {
                    plot.vline(
                        VLine::new(format!("{prefix}{:.0} % opaque", OPACITY_MARK * 100.0), x_of(&samples[i], axis))
                            .color(COLOUR_ACCUMULATED)
                            .style(LineStyle::dotted_loose()),
                    );
                }
                if let Some(i) = t.light_sample {
                    plot.vline(
                        VLine::new(format!("{prefix}light ray sample"), x_of(&samples[i], axis))
                            .color(COLOUR_ILLUMINATION)
                            .style(LineStyle::dotted_loose()),
                    );
                }
            }
            if plot.response().clicked()
                && let Some(at) = plot.pointer_coordinate()
                && let Some(t) = traces.iter().find(|t| !t.trace.samples.is_empty())
            {
                clicked = t
                    .trace
                    .samples
                    .iter()
                    .enumerate()
                    .min_by(|a, b| (x_of(a.1, axis) - at.x).abs().total_cmp(&(x_of(b.1, axis) - at.x).abs()))
                    .map(|(i, _)| i);
            }
        });
    clicked
}

/// The plot's key above it (a legend inside would hide the curves): the
/// quantities in their colours and, in compare mode, each view's line style.
fn key(ui: &mut egui::Ui, traces: &[ViewTrace], multi: bool) {
    let any = |f: fn(&ViewTrace) -> bool| traces.iter().any(f);
    ui.horizontal_wrapped(|ui| {
        ui.spacing_mut().item_spacing.x = 10.0;
        let mut entry = |colour: Color32, text: &str| {
            ui.label(RichText::new(format!("\u{2014} {text}")).color(colour));
        };
        entry(COLOUR_A, "A (sampled alpha, through the TF)");
        if traces.iter().any(|t| t.trace.samples.iter().any(|s| s.tf_x.is_some())) {
            entry(COLOUR_TF_X, "x_i (TF position of v_i)");
        }
        if traces.iter().any(|t| t.trace.samples.iter().any(|s| s.n_dot_l.is_some())) {
            entry(COLOUR_N_DOT_L, "n . L (shading)");
        }
        if any(|t| t.trace.chosen.is_some()) {
            entry(COLOUR_CHOSEN, "\u{b7}\u{b7}\u{b7} chosen sample");
        }
        if any(|t| t.trace.iso.is_some()) {
            entry(COLOUR_CHOSEN, "\u{b7}\u{b7}\u{b7} iso hit");
        }
        if any(composites) {
            entry(COLOUR_OPACITY, "a_i (segment opacity)");
            entry(COLOUR_ACCUMULATED, "accumulated alpha");
        }
        if any(|t| t.params.stage == Stage::Shadows) {
            entry(COLOUR_ILLUMINATION, "illumination exp(-shadow)");
        }
        if any(|t| t.trace.opacity_reached.is_some()) {
            entry(COLOUR_ACCUMULATED, &format!("\u{b7}\u{b7}\u{b7} {:.0} % opaque", OPACITY_MARK * 100.0));
        }
        if any(|t| t.light_sample.is_some()) {
            entry(COLOUR_ILLUMINATION, "\u{b7}\u{b7}\u{b7} light ray sample");
        }
    });
    if multi {
        let styles = ["solid", "dashed", "dotted", "dense dashes"];
        let views: Vec<String> = traces.iter().map(|t| format!("{} {}", VIEW_NAMES[t.view], styles[t.view.min(3)])).collect();
        ui.label(format!("Views: {}", views.join(", ")));
    }
}

/// Linear colour to the display the pixel uses (gamma in stages 4-5).
fn display_colour(rgb: DVec3, gamma: f64) -> Color32 {
    let c = rgb.clamp(DVec3::ZERO, DVec3::ONE).powf(1.0 / gamma) * 255.0;
    Color32::from_rgb(c.x.round() as u8, c.y.round() as u8, c.z.round() as u8)
}

/// Two strips, one cell per sample: the sample's (shadowed) colour, and what it
/// adds to the pixel, scaled so the largest contribution is full brightness.
/// MIP, MinIP and iso add no sample to the pixel (they pick one, marked in the
/// plot above): their strip of colours alone.
fn colour_strips(ui: &mut egui::Ui, t: &ViewTrace, multi: bool) {
    let samples = &t.trace.samples;
    if samples.is_empty() {
        return;
    }
    let gamma = if composites(t) { t.params.gamma as f64 } else { 1.0 };
    let max = samples.iter().map(|s| s.contribution.max_element()).fold(0.0, f64::max);
    let scale = if max > 0.0 { 1.0 / max } else { 1.0 };
    let prefix = view_prefix(t, multi);
    // Illumination is stage 5's; elsewhere it is 1 and not worth naming.
    let what = if t.params.stage == Stage::Shadows { "sample colour rgb x illumination" } else { "sample colour rgb" };
    ui.label(format!("{prefix}{what}"));
    strip(ui, t, |s| display_colour(s.rgba.truncate() * s.illumination, gamma));
    if !matches!(t.params.stage, Stage::Average | Stage::Composite | Stage::Shadows) {
        return;
    }
    ui.label(format!("{prefix}contribution to the pixel (x {scale:.1})"));
    strip(ui, t, |s| display_colour(s.contribution * scale, gamma));
}

fn strip(ui: &mut egui::Ui, t: &ViewTrace, colour: impl Fn(&SampleStep) -> Color32) {
    let samples = &t.trace.samples;
    let (rect, response) = ui.allocate_exact_size(egui::vec2(ui.available_width(), STRIP_HEIGHT), Sense::hover());
    let painter = ui.painter_at(rect);
    let cell = rect.width() / samples.len() as f32;
    for (i, s) in samples.iter().enumerate() {
        let x0 = rect.min.x + i as f32 * cell;
        // Cells overlap by a fraction of a point so no seam shows between them.
        let r = egui::Rect::from_min_max(egui::pos2(x0, rect.min.y), egui::pos2(x0 + cell + 0.5, rect.max.y));
        painter.rect_filled(r, 0.0, colour(s));
    }
    painter.rect_stroke(rect, 0.0, egui::Stroke::new(1.0, Color32::from_gray(90)), egui::StrokeKind::Inside);
    if let Some(pos) = response.hover_pos() {
        let i = (((pos.x - rect.min.x) / cell) as usize).min(samples.len() - 1);
        let s = &samples[i];
        response.on_hover_ui_at_pointer(|ui| {
            ui.label(RichText::new(sample_text(s)).monospace());
        });
    }
}

fn sample_text(s: &SampleStep) -> String {
    format!(
        "sample {}  t {:.4}\nRGBA {:.3} {:.3} {:.3} {:.3}\na_i {:.4}  weight {:.4}\nillumination {:.4}\ncontribution {:.4} {:.4} {:.4}\naccumulated alpha {:.4}",
        s.index,
        s.t,
        s.rgba.x,
        s.rgba.y,
        s.rgba.z,
        s.rgba.w,
        s.opacity,
        s.weight,
        s.illumination,
        s.contribution.x,
        s.contribution.y,
        s.contribution.z,
        s.accumulated_alpha
    )
}

/// Stage 5: pick a sample and see its light ray (also drawn in the view).
fn light_section(inspector: &mut InspectorState, level_count: u32, ui: &mut egui::Ui, traces: &[ViewTrace]) {
    ui.label(RichText::new("Light ray").strong()).on_hover_text("Click the plot to pick the sample whose light ray is shown");
    let Some(t) = traces.iter().find(|t| t.params.stage == Stage::Shadows && !t.trace.samples.is_empty()) else {
        return;
    };
    let count = t.trace.samples.len();
    let mut index = t.light_sample.unwrap_or(0);
    ui.horizontal(|ui| {
        let label = ui.label("Sample");
        if ui.add(egui::Slider::new(&mut index, 0..=count - 1)).labelled_by(label.id).changed() {
            inspector.light_sample = Some(index);
        }
        if ui.button("Strongest").on_hover_text("The sample that adds most to the pixel").clicked() {
            inspector.light_sample = None;
        }
    });
    for t in traces.iter().filter(|t| t.params.stage == Stage::Shadows) {
        let (Some(i), Some(light)) = (t.light_sample, &t.light) else { continue };
        let s = &t.trace.samples[i];
        let peak = light.samples.iter().map(|l| l.alpha).fold(0.0, f64::max);
        ui.label(
            RichText::new(format!(
                "{}sample {i} at t {:.4}: light ray s {:.4}, S {} samples (mip {}), peak A {:.3}\nshadow {:.4}, illumination exp(-shadow) {:.4}",
                view_prefix(t, traces.len() > 1),
                s.t,
                light.length,
                light.samples.len(),
                t.params.effective_shadow_mip(level_count),
                peak,
                light.shadow,
                light.illumination
            ))
            .monospace(),
        );
    }
}
