//! The compare views against a many-step reference (SPEC §9): view A's
//! parameters at [`ReferenceState::steps`] steps, post-classified, unjittered
//! ([`converge::reference_params`]), and each view's PSNR against it, so that
//! post and pre-integrated classification (or jitter, or fewer steps) are
//! judged by the same image. The images are rendered offscreen on a
//! background thread on the app's device, at view A's size capped to
//! [`MAX_SIDE`] pixels; the reference is kept and rendered again only when
//! its parameters, the size or the volume change.

use std::sync::Arc;

use image::RgbaImage;

use crate::accumulate::accumulate;
use crate::bench::converge::{self, ReferenceImage};
use crate::metrics::psnr_rgb;
use crate::params::RenderParams;
use crate::render::OffscreenRenderer;
use crate::render::context::GpuContext;

use crate::app::CpuVolume;
use crate::app::background::BackgroundTask;
use crate::app::compare::CompareState;

/// The longer side of the measured images, at most (a 2048-step reference
/// of a full-size view would take seconds on a software GPU).
pub const MAX_SIDE: u32 = 256;

/// What one measurement is of: when it changes, the views are measured again.
#[derive(Clone, Debug, PartialEq)]
pub struct MeasureKey {
    /// The volume's generation ([`CpuVolume::generation`]).
    pub volume: u64,
    pub size: [u32; 2],
    /// The reference's parameters ([`converge::reference_params`] of view A).
    pub reference: RenderParams,
    /// Each shown view's parameters, by view.
    pub views: Vec<(usize, RenderParams)>,
}

/// A finished measurement.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement {
    pub key: MeasureKey,
    pub steps: u32,
    /// Each view's PSNR against the reference, by view.
    pub psnr_db: Vec<(usize, f64)>,
}

impl Measurement {
    pub fn psnr(&self, view: usize) -> Option<f64> {
        self.psnr_db.iter().find(|(v, _)| *v == view).map(|&(_, db)| db)
    }

    /// "A 24.30 dB, B 26.10 dB vs 2048-step reference".
    pub fn summary(&self) -> String {
        let views: Vec<_> = self.psnr_db.iter().map(|&(v, db)| format!("{} {db:.2} dB", super::VIEW_NAMES[v])).collect();
        format!("{} vs {}-step reference", views.join(", "), self.steps)
    }
}

type Outcome = Result<(Measurement, Arc<(MeasureKey, ReferenceImage)>), crate::render::RenderError>;

/// The reference option of the compare panel.
pub struct ReferenceState {
    /// Measure the views against the reference.
    pub enabled: bool,
    /// Steps of the reference.
    pub steps: u32,
    pub result: Option<Measurement>,
    pub error: Option<String>,
    /// What the failed measurement was of: not retried until something changes.
    failed: Option<MeasureKey>,
    /// What the views shown now would be measured with ([`wanted_key`], set by [`update`]).
    pub shown: Option<MeasureKey>,
    running: Option<(MeasureKey, BackgroundTask<Outcome>)>,
    /// The last reference image and the key it was rendered for (only its
    /// volume, size and reference parameters count).
    cached: Option<Arc<(MeasureKey, ReferenceImage)>>,
}

impl Default for ReferenceState {
    fn default() -> Self {
        Self {
            enabled: false,
            steps: converge::REFERENCE_STEPS,
            result: None,
            error: None,
            failed: None,
            shown: None,
            running: None,
            cached: None,
        }
    }
}

impl ReferenceState {
    /// Whether a measurement is running.
    pub fn running(&self) -> bool {
        self.running.is_some()
    }

    /// The finished measurement of `key`, if the latest one is of it.
    pub fn current(&self, key: &MeasureKey) -> Option<&Measurement> {
        self.result.as_ref().filter(|m| &m.key == key)
    }

    /// The latest measurement and whether it is of the views shown now.
    pub fn latest(&self) -> Option<(&Measurement, bool)> {
        let m = self.result.as_ref()?;
        Some((m, self.shown.as_ref() == Some(&m.key)))
    }

    /// The PSNR of `view` against the reference, for its caption ("" when off).
    pub fn caption(&self, view: usize) -> String {
        if !self.enabled {
            return String::new();
        }
        match self.latest() {
            Some((m, current)) => m
                .psnr(view)
                .map_or(String::new(), |db| format!("  {db:.2} dB vs {}-step ref{}", m.steps, if current { "" } else { " (updating)" })),
            None => "  ... dB vs ref".to_owned(),
        }
    }

    /// Collects a finished measurement.
    fn poll(&mut self) {
        let Some((_, task)) = &self.running else { return };
        let Some(outcome) = task.poll() else { return };
        let (key, _) = self.running.take().expect("running");
        match outcome {
            Ok(Ok((measurement, reference))) => {
                self.result = Some(measurement);
                self.cached = Some(reference);
                self.error = None;
                self.failed = None;
            }
            Ok(Err(e)) => {
                self.error = Some(e.to_string());
                self.failed = Some(key);
            }
            Err(e) => {
                self.error = Some(e.to_string());
                self.failed = Some(key);
            }
        }
    }
}

/// `size` scaled to fit [`MAX_SIDE`], keeping its aspect.
pub fn measure_size([w, h]: [u32; 2]) -> [u32; 2] {
    let longest = w.max(h).max(1);
    if longest <= MAX_SIDE {
        return [w.max(1), h.max(1)];
    }
    let scale = |v: u32| ((v as u64 * MAX_SIDE as u64 + longest as u64 / 2) / longest as u64).max(1) as u32;
    [scale(w), scale(h)]
}

/// What the views shown now would be measured with; `None` while compare
/// is off, no volume is loaded or nothing was drawn yet.
pub fn wanted_key(compare: &CompareState, params: &RenderParams, volume: Option<&CpuVolume>) -> Option<MeasureKey> {
    if !compare.enabled {
        return None;
    }
    let volume = volume?;
    let size = compare.drawn.iter().find(|d| d.view == 0)?.size;
    let mut views: Vec<(usize, RenderParams)> = Vec::new();
    for d in &compare.drawn {
        if !views.iter().any(|(v, _)| *v == d.view) {
            views.push((d.view, compare.settings.view_params(params, d.view)));
        }
    }
    let reference = converge::reference_params(&views[0].1, compare.reference.steps);
    Some(MeasureKey { volume: volume.generation, size: measure_size(size), reference, views })
}

/// Once a frame, before the toolbar: collects a finished measurement and,
/// while the reference is on, starts one when what is shown differs from
/// what was measured (on `render_state`'s device, of `volume`).
pub fn update(
    compare: &mut CompareState,
    params: &RenderParams,
    volume: Option<&Arc<CpuVolume>>,
    render_state: Option<&egui_wgpu::RenderState>,
    ctx: &egui::Context,
) {
    compare.reference.poll();
    compare.reference.shown = if compare.reference.enabled { wanted_key(compare, params, volume.map(|v| &**v)) } else { None };
    if compare.reference.running() {
        ctx.request_repaint_after(std::time::Duration::from_millis(50));
        return;
    }
    if !compare.reference.enabled {
        return;
    }
    let (Some(key), Some(render_state), Some(volume)) = (compare.reference.shown.clone(), render_state, volume.cloned()) else {
        return;
    };
    let state = &mut compare.reference;
    if state.current(&key).is_some() || state.failed.as_ref() == Some(&key) {
        return;
    }
    let ctx_gpu = GpuContext::from_parts(render_state.device.clone(), render_state.queue.clone(), render_state.adapter.get_info());
    let cached = state.cached.clone().filter(|c| c.0.volume == key.volume && c.0.size == key.size && c.0.reference == key.reference);
    let steps = state.steps;
    let thread_key = key.clone();
    let task = BackgroundTask::spawn("reference", move || measure(ctx_gpu, &volume, thread_key, steps, cached));
    state.running = Some((key, task));
    ctx.request_repaint_after(std::time::Duration::from_millis(50));
}

/// The measurement thread: the reference (unless cached), then each view.
fn measure(ctx: GpuContext, volume: &CpuVolume, key: MeasureKey, steps: u32, cached: Option<Arc<(MeasureKey, ReferenceImage)>>) -> Outcome {
    let mut renderer = OffscreenRenderer::new(ctx)?;
    renderer.set_volume_with(&volume.volume, &volume.mips, volume.skip.clone())?;
    let [w, h] = key.size;
    let reference = match cached {
        Some(c) => c,
        None => {
            let image = renderer.render(&key.reference, w, h)?;
            Arc::new((key.clone(), ReferenceImage { steps, image }))
        }
    };
    let mut psnr_db = Vec::new();
    for (view, params) in &key.views {
        let image: RgbaImage = accumulate(params, |p| renderer.render(p, w, h))?;
        psnr_db.push((*view, psnr_rgb(&image, &reference.1.image)));
    }
    Ok((Measurement { key, steps, psnr_db }, reference))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measured_images_fit_the_cap_and_keep_their_aspect() {
        assert_eq!(measure_size([64, 48]), [64, 48]);
        assert_eq!(measure_size([1024, 512]), [256, 128]);
        assert_eq!(measure_size([300, 1200]), [64, 256]);
        assert_eq!(measure_size([0, 0]), [1, 1]);
    }
}
