//! The ray inspector's state: the pinned pixel (as a fraction of the view, so
//! it stays on the same spot when the view is resized or the render scale
//! changes) and, for each view that shows it, the ray traced by the CPU
//! reference renderer ([`crate::inspect`]), recomputed only when the
//! parameters, the image size, the pixel or the volume change.
//!
//! Its panel is [`panel`].

pub mod panel;

use glam::{DVec2, DVec3};

use crate::inspect::{self, LightTrace, RayTrace};
use crate::params::{RenderParams, Stage};
use crate::reference::Scene;

use crate::app::CpuVolume;

/// What the plots' x axis shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlotAxis {
    /// The ray parameter t (world units from the eye).
    T,
    /// The sample index i.
    Index,
}

/// One view's traced ray.
#[derive(Clone, Debug)]
pub struct ViewTrace {
    pub view: usize,
    /// The parameters the ray was traced with (the view's full-quality ones).
    pub params: RenderParams,
    pub trace: RayTrace,
    /// The sample whose light ray is shown (stage 5), and that light ray.
    pub light_sample: Option<usize>,
    pub light: Option<LightTrace>,
    /// The light ray in view coordinates (fractions of the view): its start,
    /// its end and its S samples, where they are in front of the eye.
    pub light_in_view: Vec<DVec2>,
    key: TraceKey,
}

#[derive(Clone, Debug, PartialEq)]
struct TraceKey {
    params: RenderParams,
    size: [u32; 2],
    pin: [u32; 2],
    generation: u64,
    light_sample: Option<usize>,
}

#[derive(Clone, Debug)]
pub struct InspectorState {
    /// The inspector panel is shown.
    pub open: bool,
    /// The pinned point as a fraction (0..1) of the view it is in; every view
    /// of compare mode inspects the same point.
    pub pin: Option<DVec2>,
    /// The view the pin was last set in.
    pub pinned_view: usize,
    pub axis: PlotAxis,
    /// The sample whose light ray to show; `None` picks the sample that
    /// contributes most.
    pub light_sample: Option<usize>,
    traces: Vec<ViewTrace>,
    /// The scene point under the pin, so the pin stays on it when the view
    /// changes size (opening the panel narrows the view); taken from the first
    /// trace after pinning, dropped when the camera moves.
    anchor: Option<Anchor>,
    needs_anchor: bool,
}

/// The pin as it was before a click (see [`InspectorState::pin_snapshot`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinSnapshot {
    pin: Option<DVec2>,
    pinned_view: usize,
    open: bool,
}

#[derive(Clone, Debug)]
struct Anchor {
    point: DVec3,
    size: [u32; 2],
    camera: crate::params::Camera,
}

impl Default for InspectorState {
    fn default() -> Self {
        Self {
            open: false,
            pin: None,
            pinned_view: 0,
            axis: PlotAxis::T,
            light_sample: None,
            traces: Vec::new(),
            anchor: None,
            needs_anchor: false,
        }
    }
}

impl InspectorState {
    /// Pins the ray under `uv` (fraction of the view's rect) of `view`.
    pub fn pin_at(&mut self, view: usize, uv: DVec2) {
        self.pin = Some(uv.clamp(DVec2::ZERO, DVec2::splat(1.0 - 1e-9)));
        self.pinned_view = view;
        self.open = true;
        self.anchor = None;
        self.needs_anchor = true;
    }

    /// What a click can change: the pin, its view and whether the panel is
    /// open, so the first click of a double-click can be taken back.
    pub fn pin_snapshot(&self) -> PinSnapshot {
        PinSnapshot { pin: self.pin, pinned_view: self.pinned_view, open: self.open }
    }

    /// Puts back what [`Self::pin_snapshot`] saved.
    pub fn restore_pin(&mut self, saved: PinSnapshot) {
        if saved.pin == self.pin && saved.pinned_view == self.pinned_view {
            self.open = saved.open;
            return;
        }
        match saved.pin {
            Some(uv) => self.pin_at(saved.pinned_view, uv),
            None => self.unpin(),
        }
        self.open = saved.open;
    }

    pub fn unpin(&mut self) {
        self.pin = None;
        self.traces.clear();
        self.anchor = None;
    }

    /// Keeps the pin on its scene point when the pinned view changed size.
    fn follow_anchor(&mut self, volume: &CpuVolume, views: &[(usize, RenderParams, [u32; 2])]) {
        let Some((_, params, size)) = views.iter().find(|v| v.0 == self.pinned_view) else { return };
        let Some(anchor) = &mut self.anchor else { return };
        if anchor.camera != params.camera {
            self.anchor = None;
            return;
        }
        if anchor.size == *size {
            return;
        }
        let scene = Scene::new(&volume.volume, &volume.mips, params, size[0], size[1]);
        if let Some(uv) = inspect::project_to_view(&scene, anchor.point)
            && uv.cmpge(DVec2::ZERO).all()
            && uv.cmplt(DVec2::ONE).all()
        {
            self.pin = Some(uv);
        }
        anchor.size = *size;
    }

    /// The scene point a fresh pin is anchored to: the sample that adds most
    /// to the pixel, else the middle of the ray inside the box.
    fn take_anchor(&mut self) {
        let Some(t) = self.traces.iter().find(|t| t.view == self.pinned_view) else { return };
        let point = match (t.trace.strongest_sample(), &t.trace.hit) {
            (Some(i), _) => Some(t.trace.samples[i].pos),
            (None, Some(hit)) => Some(t.trace.at(0.5 * (hit.tmin + hit.tmax))),
            (None, None) => None,
        };
        self.anchor = point.map(|point| Anchor { point, size: t.trace.size, camera: t.params.camera.clone() });
        self.needs_anchor = false;
    }

    /// The traced rays, one per view that shows the pin.
    pub fn traces(&self) -> &[ViewTrace] {
        &self.traces
    }

    /// The scene point the pin stays on while the view changes size.
    pub fn anchor_point(&self) -> Option<DVec3> {
        self.anchor.as_ref().map(|a| a.point)
    }

    pub fn trace_of(&self, view: usize) -> Option<&ViewTrace> {
        self.traces.iter().find(|t| t.view == view)
    }

    /// Retraces the pin in each of `views` (view index, its parameters, its
    /// image size) where something changed; drops views no longer shown.
    /// Returns whether any trace changed.
    pub fn update(&mut self, volume: Option<&CpuVolume>, views: &[(usize, RenderParams, [u32; 2])]) -> bool {
        let (Some(volume), Some(_)) = (volume, self.pin) else {
            let changed = !self.traces.is_empty();
            self.traces.clear();
            return changed;
        };
        self.follow_anchor(volume, views);
        let Some(pin) = self.pin else { return false };
        let mut changed = false;
        let mut traces = Vec::with_capacity(views.len());
        for (view, params, size) in views {
            if size[0] == 0 || size[1] == 0 {
                continue;
            }
            let key = TraceKey {
                params: params.clone(),
                size: *size,
                pin: inspect::pixel_at(pin, *size),
                generation: volume.generation,
                light_sample: self.light_sample,
            };
            match self.traces.iter().position(|t| t.view == *view && t.key == key) {
                Some(i) => traces.push(self.traces.swap_remove(i)),
                None => {
                    traces.push(trace_view(volume, *view, key));
                    changed = true;
                }
            }
        }
        changed |= !self.traces.is_empty();
        traces.sort_by_key(|t| t.view);
        self.traces = traces;
        if self.needs_anchor {
            self.take_anchor();
        }
        changed
    }

    /// Draws the pinned pixel of `view` (drawn in `rect`) and, in stage 5, the
    /// light ray of the chosen sample.
    /// Nothing is drawn while the panel is closed.
    pub fn draw_overlay(&self, painter: &egui::Painter, view: usize, rect: egui::Rect) {
        let Some(pin) = self.pin.filter(|_| self.open) else { return };
        let to_screen = |uv: DVec2| rect.min + egui::vec2(uv.x as f32 * rect.width(), uv.y as f32 * rect.height());
        let trace = self.trace_of(view);
        let centre = match trace {
            Some(t) => (DVec2::from(t.trace.pixel.map(|v| v as f64)) + 0.5) / DVec2::from(t.trace.size.map(|v| v as f64)),
            None => pin,
        };
        if let Some(t) = trace
            && t.light_in_view.len() >= 2
        {
            let points: Vec<egui::Pos2> = t.light_in_view.iter().map(|&uv| to_screen(uv)).collect();
            let light = egui::Color32::from_rgb(235, 215, 60);
            painter.line_segment([points[0], points[points.len() - 1]], egui::Stroke::new(3.0, egui::Color32::from_black_alpha(160)));
            painter.line_segment([points[0], points[points.len() - 1]], egui::Stroke::new(1.5, light));
            for p in &points[1..points.len() - 1] {
                painter.circle_filled(*p, 2.0, light);
            }
            painter.circle_stroke(points[0], 4.0, egui::Stroke::new(1.5, light));
        }
        let c = to_screen(centre);
        let dark = egui::Stroke::new(3.0, egui::Color32::from_black_alpha(180));
        let bright = egui::Stroke::new(1.5, egui::Color32::WHITE);
        for stroke in [dark, bright] {
            painter.circle_stroke(c, 7.0, stroke);
            painter.line_segment([c - egui::vec2(12.0, 0.0), c - egui::vec2(3.0, 0.0)], stroke);
            painter.line_segment([c + egui::vec2(3.0, 0.0), c + egui::vec2(12.0, 0.0)], stroke);
            painter.line_segment([c - egui::vec2(0.0, 12.0), c - egui::vec2(0.0, 3.0)], stroke);
            painter.line_segment([c + egui::vec2(0.0, 3.0), c + egui::vec2(0.0, 12.0)], stroke);
        }
    }
}

fn trace_view(volume: &CpuVolume, view: usize, key: TraceKey) -> ViewTrace {
    let [w, h] = key.size;
    let scene = Scene::new(&volume.volume, &volume.mips, &key.params, w, h);
    let trace = inspect::trace_pixel(&scene, key.pin[0], key.pin[1]);
    let light_sample = match key.params.stage {
        Stage::Shadows => key.light_sample.filter(|&i| i < trace.samples.len()).or_else(|| trace.strongest_sample()),
        _ => None,
    };
    let light = light_sample.map(|i| inspect::trace_light(&scene, trace.samples[i].pos));
    let light_in_view = light
        .iter()
        .flat_map(|l| [l.from].into_iter().chain(l.samples.iter().map(|s| s.pos)).chain([l.to]))
        .filter_map(|q| inspect::project_to_view(&scene, q))
        .collect();
    ViewTrace { view, params: key.params.clone(), trace, light_sample, light, light_in_view, key }
}
