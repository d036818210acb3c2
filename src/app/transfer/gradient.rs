//! SPEC §8 gradient opacity in the TF section: a second curve, `factor(g)`,
//! edited as the opacity curve is (drag a point, double-click to add one,
//! right-click to remove one, click to select and type its numbers), over a
//! histogram of the volume's gradient magnitude `g`.
//!
//! `g` is SPEC §8's: `|(D_x, D_y, D_z)| / (hi - lo)` clamped to [0, 1], with
//! `D_x = (v(p + h e_x) - v(p - h e_x)) / 2` one voxel either side. At a voxel
//! centre the trilinear reads one voxel away are the neighbouring voxels
//! (clamped at the edges), so the histogram takes central differences of the
//! voxel values, computed on the CPU once per volume and TF range, on a
//! subsampled grid of at most about a million voxels.

use std::sync::Arc;

use egui::{Color32, Pos2, Rect, Sense, Shape, Stroke, pos2, vec2};

use crate::params::Transfer;
use crate::volume::{ValuesRef, Volume};

/// Bins of the gradient-magnitude histogram over g in [0, 1].
pub const GRADIENT_BINS: usize = 128;
/// Voxels the histogram reads at most (a coarser grid above it).
pub const MAX_GRADIENT_SAMPLES: usize = 1 << 20;
/// The curve a checkbox turns on: factor 1 everywhere (no change until edited).
pub const DEFAULT_CURVE: [[f32; 2]; 2] = [[0.0, 1.0], [1.0, 1.0]];
const HIT_RADIUS: f32 = 7.0;
const PLOT_HEIGHT: f32 = 80.0;
const Y_AXIS_WIDTH: f32 = 26.0;

/// SPEC §8's `g` at voxel (x, y, z) for a TF range of width `span`.
pub fn gradient_magnitude<'a>(values: impl Into<ValuesRef<'a>>, dims: [u32; 3], voxel: [u32; 3], span: f32) -> f32 {
    (gradient_length(values, dims, voxel) / span).clamp(0.0, 1.0)
}

/// `|(D_x, D_y, D_z)|` at voxel (x, y, z), data units per voxel (SPEC §8's
/// central differences, clamped at the edges).
pub fn gradient_length<'a>(values: impl Into<ValuesRef<'a>>, dims: [u32; 3], [x, y, z]: [u32; 3]) -> f32 {
    let [nx, ny, nz] = dims;
    let values = values.into();
    let at = |x: u32, y: u32, z: u32| values.get(x as usize + nx as usize * (y as usize + ny as usize * z as usize));
    let d = |lo: f32, hi: f32| 0.5 * (hi - lo);
    let dx = d(at(x.saturating_sub(1), y, z), at((x + 1).min(nx - 1), y, z));
    let dy = d(at(x, y.saturating_sub(1), z), at(x, (y + 1).min(ny - 1), z));
    let dz = d(at(x, y, z.saturating_sub(1)), at(x, y, (z + 1).min(nz - 1)));
    (dx * dx + dy * dy + dz * dz).sqrt()
}

/// Every how many voxels per axis the gradient histograms read a volume of
/// `voxels` voxels: at most about [`MAX_GRADIENT_SAMPLES`] in all.
pub fn sample_stride(voxels: usize) -> usize {
    crate::volume::grid_stride(voxels, MAX_GRADIENT_SAMPLES)
}

/// Counts of `g` in [`GRADIENT_BINS`] bins over [0, 1] for a scalar volume
/// and TF range (`None` for RGBA); every `stride`-th voxel per axis, the
/// stride chosen so that at most about [`MAX_GRADIENT_SAMPLES`] are read.
pub fn gradient_histogram(volume: &Volume, range: [f32; 2]) -> Option<Vec<u32>> {
    use rayon::prelude::*;
    let data = volume.scalar_data()?;
    let dims = volume.dims;
    let span = range[1] - range[0];
    if span <= 0.0 {
        return None;
    }
    let total = volume.voxel_count();
    let stride = sample_stride(total) as u32;
    let zs: Vec<u32> = (0..dims[2]).step_by(stride as usize).collect();
    let bins = zs
        .par_iter()
        .fold(
            || vec![0u32; GRADIENT_BINS],
            |mut bins, &z| {
                for y in (0..dims[1]).step_by(stride as usize) {
                    for x in (0..dims[0]).step_by(stride as usize) {
                        let g = gradient_magnitude(&data.values, dims, [x, y, z], span);
                        bins[((g * GRADIENT_BINS as f32) as usize).min(GRADIENT_BINS - 1)] += 1;
                    }
                }
                bins
            },
        )
        .reduce(
            || vec![0u32; GRADIENT_BINS],
            |mut a, b| {
                a.iter_mut().zip(&b).for_each(|(a, b)| *a += b);
                a
            },
        );
    Some(bins)
}

/// The editor's state: the selected point, the drag, and the histogram of
/// the volume and range it was made for.
#[derive(Default)]
pub struct GradientEditor {
    pub selected: Option<usize>,
    drag: Option<usize>,
    /// Where the plot was drawn last frame (tests point at it).
    pub plot: Option<Rect>,
    histogram: Option<(HistogramKey, Arc<Vec<u32>>)>,
}

/// What a gradient histogram was computed for: the volume's generation and the TF range's bits.
type HistogramKey = (u64, [u32; 2]);

impl GradientEditor {
    /// The histogram of `g` for volume `generation` and TF `range`, computed once for each.
    pub fn histogram_for(&mut self, generation: u64, volume: &Volume, range: [f32; 2]) -> Option<Arc<Vec<u32>>> {
        let key = (generation, range.map(f32::to_bits));
        if let Some((k, h)) = &self.histogram
            && *k == key
        {
            return Some(h.clone());
        }
        let h = Arc::new(gradient_histogram(volume, range)?);
        self.histogram = Some((key, h.clone()));
        Some(h)
    }

    /// The checkbox, and with it on the curve over `histogram`.
    pub fn show(&mut self, ui: &mut egui::Ui, t: &mut Transfer, histogram: &[u32]) {
        let mut on = t.gradient_opacity.is_some();
        let hover = "SPEC §8: each sample's opacity times factor(g), g the gradient magnitude over the TF range";
        if ui.checkbox(&mut on, "Gradient opacity").on_hover_text(hover).changed() {
            t.gradient_opacity = on.then(|| DEFAULT_CURVE.to_vec());
            self.selected = None;
            self.drag = None;
        }
        let Some(points) = t.gradient_opacity.as_mut() else {
            self.plot = None;
            return;
        };
        self.graph(ui, points, histogram);
        if let Some(i) = self.selected.filter(|&i| i < points.len()) {
            ui.horizontal(|ui| {
                ui.label(format!("point {}/{}", i + 1, points.len()));
                let lo = if i == 0 { 0.0 } else { points[i - 1][0] + 1e-4 };
                let hi = if i + 1 == points.len() { 1.0 } else { points[i + 1][0] - 1e-4 };
                ui.label("g");
                ui.add(egui::DragValue::new(&mut points[i][0]).range(lo..=hi).speed(0.002).max_decimals(3))
                    .accessible_name("Gradient point g");
                ui.label("factor");
                ui.add(egui::DragValue::new(&mut points[i][1]).range(0.0..=1.0).speed(0.005).max_decimals(3))
                    .accessible_name("Gradient point factor");
                if ui.add_enabled(points.len() > 1, egui::Button::new("Remove")).clicked() {
                    points.remove(i);
                    self.selected = None;
                }
            });
        } else {
            ui.label(egui::RichText::new("Double-click: add a point; right-click: remove one").weak());
        }
    }

    fn graph(&mut self, ui: &mut egui::Ui, points: &mut Vec<[f32; 2]>, histogram: &[u32]) {
        let width = ui.available_width().clamp(180.0, 420.0);
        let (rect, response) = ui.allocate_exact_size(vec2(width, PLOT_HEIGHT + 16.0), Sense::click_and_drag());
        let plot =
            Rect::from_min_max(pos2(rect.left() + Y_AXIS_WIDTH, rect.top() + 4.0), pos2(rect.right() - 8.0, rect.top() + PLOT_HEIGHT));
        self.plot = Some(plot);
        let to_screen = |p: [f32; 2]| pos2(plot.left() + p[0] * plot.width(), plot.bottom() - p[1] * plot.height());
        let from_screen =
            |s: Pos2| [((s.x - plot.left()) / plot.width()).clamp(0.0, 1.0), ((plot.bottom() - s.y) / plot.height()).clamp(0.0, 1.0)];
        let hit = |points: &[[f32; 2]], s: Pos2| {
            points
                .iter()
                .enumerate()
                .map(|(i, &p)| (i, to_screen(p).distance(s)))
                .filter(|&(_, d)| d < HIT_RADIUS)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(i, _)| i)
        };
        if self.drag.is_some_and(|i| i >= points.len()) {
            self.drag = None;
        }
        if response.drag_started()
            && let Some(origin) = ui.input(|i| i.pointer.press_origin())
        {
            self.drag = hit(points, origin);
            if self.drag.is_some() {
                self.selected = self.drag;
            }
        }
        if let (Some(i), true, Some(p)) = (self.drag, response.dragged(), response.interact_pointer_pos()) {
            let [g, f] = from_screen(p);
            let lo = if i == 0 { 0.0 } else { points[i - 1][0] + 1e-4 };
            let hi = if i + 1 == points.len() { 1.0 } else { points[i + 1][0] - 1e-4 };
            points[i] = [g.clamp(lo, hi.max(lo)), f];
        }
        if response.drag_stopped() {
            self.drag = None;
        }
        if let Some(p) = response.interact_pointer_pos() {
            let at = hit(points, p);
            if response.double_clicked() && at.is_none() && plot.contains(p) && points.len() < Transfer::MAX_POINTS {
                let q = from_screen(p);
                let i = points.partition_point(|r| r[0] < q[0]);
                if points.iter().all(|r| (r[0] - q[0]).abs() > 1e-4) {
                    points.insert(i, q);
                    self.selected = Some(i);
                }
            } else if response.secondary_clicked() {
                if let Some(i) = at.filter(|_| points.len() > 1) {
                    points.remove(i);
                    self.selected = None;
                }
            } else if response.clicked() {
                self.selected = at;
            }
        }
        self.paint(ui, rect, plot, points, histogram, &to_screen);
    }

    fn paint(&self, ui: &egui::Ui, rect: Rect, plot: Rect, points: &[[f32; 2]], histogram: &[u32], to_screen: &dyn Fn([f32; 2]) -> Pos2) {
        let painter = ui.painter_at(rect);
        let visuals = ui.visuals();
        painter.rect_filled(plot, 0.0, visuals.extreme_bg_color);
        // Log counts: most voxels of a scan sit at small g.
        let logs: Vec<f32> = histogram.iter().map(|&c| (c as f32).ln_1p()).collect();
        let top = logs.iter().copied().fold(0.0f32, f32::max);
        if top > 0.0 {
            let bar = if visuals.dark_mode { Color32::from_gray(95) } else { Color32::from_gray(185) };
            let w = plot.width() / logs.len() as f32;
            for (i, &c) in logs.iter().enumerate().filter(|(_, c)| **c > 0.0) {
                let x0 = plot.left() + i as f32 * w;
                let y = plot.bottom() - c / top * plot.height();
                painter.rect_filled(Rect::from_min_max(pos2(x0, y), pos2(x0 + w.max(1.0), plot.bottom())), 0.0, bar);
            }
        }
        let grid = visuals.widgets.noninteractive.bg_stroke.color;
        let small = egui::FontId::proportional(10.0);
        for k in 0..=4 {
            let x = plot.left() + k as f32 / 4.0 * plot.width();
            painter.line_segment([pos2(x, plot.top()), pos2(x, plot.bottom())], Stroke::new(0.5, grid));
            painter.text(
                pos2(x, plot.bottom() + 2.0),
                egui::Align2::CENTER_TOP,
                format!("{}", k as f32 / 4.0),
                small.clone(),
                visuals.weak_text_color(),
            );
        }
        for (v, align) in [(0.0, egui::Align2::RIGHT_BOTTOM), (1.0, egui::Align2::RIGHT_TOP)] {
            painter.text(pos2(plot.left() - 3.0, to_screen([0.0, v]).y), align, format!("{v}"), small.clone(), visuals.weak_text_color());
        }
        let accent = visuals.selection.stroke.color;
        let mut line = vec![pos2(plot.left(), to_screen(points[0]).y)];
        line.extend(points.iter().map(|&p| to_screen(p)));
        line.push(pos2(plot.right(), to_screen(points[points.len() - 1]).y));
        painter.add(Shape::line(line, Stroke::new(1.5, visuals.text_color())));
        for (i, &p) in points.iter().enumerate() {
            let selected = self.selected == Some(i);
            let fill = if selected { accent } else { visuals.text_color() };
            painter.circle(to_screen(p), if selected { 5.0 } else { 4.0 }, fill, Stroke::new(1.0, Color32::BLACK));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn g_is_half_the_central_difference_over_the_range() {
        // A ramp along x of 10 per voxel over a range of 100: D_x = 10, g = 0.1.
        let dims = [4, 2, 2];
        let values: Vec<f32> = (0..16).map(|i| 10.0 * (i % 4) as f32).collect();
        assert!((gradient_magnitude(&values, dims, [1, 0, 0], 100.0) - 0.1).abs() < 1e-6);
        // At the edge one side is clamped: half of one step.
        assert!((gradient_magnitude(&values, dims, [0, 1, 1], 100.0) - 0.05).abs() < 1e-6);
        assert_eq!(gradient_magnitude(&values, dims, [1, 0, 0], 1.0), 1.0, "clamped to 1");
        let volume = Volume::scalar(dims, values, "ramp");
        let h = gradient_histogram(&volume, [0.0, 100.0]).unwrap();
        assert_eq!(h.iter().sum::<u32>(), 16);
        assert_eq!(h[(0.1 * GRADIENT_BINS as f32) as usize], 8, "the inner voxels");
    }

    #[test]
    fn large_volumes_are_subsampled() {
        let volume = Volume::scalar([128, 128, 128], vec![0.0; 128 * 128 * 128], "flat");
        let h = gradient_histogram(&volume, [0.0, 1.0]).unwrap();
        assert_eq!(h.iter().map(|&c| c as usize).sum::<usize>(), 64 * 64 * 64);
        assert_eq!(h[0], 64 * 64 * 64);
    }
}
