//! Step-convergence sweeps: render one view at several values of one
//! cost parameter (steps N, shadow steps S, shadow mip M or accumulated
//! jittered frames K), and report each image's PSNR against a reference
//! together with its GPU and wall time. `volwb converge` prints them; the
//! workbench plots them (it calls [`run_sweep`] from a background thread).
//!
//! The reference ([`SweepReference`]) is the sweep's most accurate value for
//! steps, shadow steps and the mip, or a many-step render ([`reference_params`]:
//! post-classified, unjittered, one frame) for accumulation, where the largest
//! K is no ground truth, and for a steps sweep when asked
//! ([`run_sweep_against`]), so that classifications can be judged by one
//! image (SPEC §9).

use std::ops::RangeInclusive;

use image::RgbaImage;

use super::summary::FrameSamples;
use crate::accumulate::accumulate;
use crate::metrics::psnr_rgb;
use crate::params::{Classification, RenderParams, Stage};
use crate::registry::{self, Kind, Param, SweepAxis, Value};
use crate::render::{OffscreenRenderer, RenderError};

/// The parameter a sweep varies: a registry row with a [`SweepAxis`]
/// (`steps`, `shadow_steps`, `shadow_mip`; see [`SweepParam::all`]).
#[derive(Clone, Copy, Debug)]
pub struct SweepParam(&'static Param);

impl PartialEq for SweepParam {
    fn eq(&self, other: &Self) -> bool {
        self.0.key == other.0.key
    }
}

impl Eq for SweepParam {}

#[allow(non_upper_case_globals)] // named like the variants they replace
impl SweepParam {
    /// N, samples along the view ray.
    pub const Steps: SweepParam = SweepParam(registry::row("steps"));
    /// S, samples along each shadow ray.
    pub const ShadowSteps: SweepParam = SweepParam(registry::row("shadow_steps"));
    /// M, the mip level the shadow rays read.
    pub const ShadowMip: SweepParam = SweepParam(registry::row("shadow_mip"));
    /// K, jittered frames averaged (SPEC §9 `accumulate`; jitter is forced on).
    pub const Accumulate: SweepParam = SweepParam(registry::row("accumulate"));

    /// Every sweepable key, in registry order.
    pub fn all() -> Vec<SweepParam> {
        registry::sweep_rows().map(SweepParam).collect()
    }

    /// The preset key (and `--param` name).
    pub fn name(self) -> &'static str {
        self.0.key
    }

    pub fn from_name(s: &str) -> Option<Self> {
        registry::param(s).filter(|row| row.sweep.is_some()).map(SweepParam)
    }

    /// The label the workbench uses for the parameter.
    pub fn title(self) -> &'static str {
        self.0.label
    }

    fn axis(self) -> SweepAxis {
        self.0.sweep.expect("a sweep parameter's row has a sweep axis")
    }

    /// Whether the values are mip levels (finest most accurate, clamped to the last level).
    pub fn levels(self) -> bool {
        self.axis().levels
    }

    /// The values swept when none are given: powers of two 8..=1024 for steps,
    /// 1..=256 for shadow steps, 1..=64 for accumulate, and every level
    /// `0..level_count` for the mip.
    pub fn default_values(self, level_count: u32) -> Vec<u32> {
        let axis = self.axis();
        if axis.levels { (0..level_count.max(1)).collect() } else { powers_of_two(axis.powers_of_two.0, axis.powers_of_two.1) }
    }

    /// The most accurate (and most expensive) of `values`, the sweep's
    /// reference: the largest step count, the finest mip level. 0 for no values.
    pub fn reference_value(self, values: &[u32]) -> u32 {
        let best = if self.levels() { values.iter().min() } else { values.iter().max() };
        best.copied().unwrap_or(0)
    }

    pub fn get(self, p: &RenderParams) -> u32 {
        match self.0.get(p) {
            Some(Value::Int(v)) => v,
            other => unreachable!("{} is not an integer: {other:?}", self.0.key),
        }
    }

    /// Sets the value as a user does: a swept shadow mip turns
    /// `shadow_mip_auto` off, or every point would render the same level; a
    /// swept accumulate turns `jitter` on, or every frame would be the same.
    pub fn set(self, p: &mut RenderParams, v: u32) {
        self.0.set_by_hand(p, Value::Int(v));
        if self == SweepParam::Accumulate {
            p.accel.jitter = true;
        }
    }

    /// Whether the sweep may be measured against a many-step reference
    /// (steps and accumulate; accumulate always is).
    pub fn takes_reference_steps(self) -> bool {
        self == SweepParam::Steps || self == SweepParam::Accumulate
    }

    /// Whether the parameter changes the image of `stage` (SPEC §3): N is used
    /// by the stages that march (average, composite, shadows), S and M only by shadows.
    pub fn affects(self, stage: Stage) -> bool {
        self.axis().stages.contains(&stage)
    }

    /// The values a preset accepts for the parameter (SPEC §4, `params::limits`).
    pub fn allowed(self) -> RangeInclusive<u32> {
        match self.0.kind {
            Kind::Int { min, max, .. } => min..=max,
            _ => unreachable!("{} is not an integer", self.0.key),
        }
    }

    /// Orders values from the cheapest to the most accurate (the reference last).
    fn cheapest_first(self, values: &mut [u32]) {
        if self.levels() { values.sort_unstable_by(|a, b| b.cmp(a)) } else { values.sort_unstable() }
    }

    /// The stages the parameter is used by, for error messages.
    fn used_by(self) -> String {
        let names: Vec<_> = self.axis().stages.iter().map(|s| s.name()).collect();
        match names.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
            _ => names.join(""),
        }
    }
}

/// The fewest steps [`default_reference_steps`] gives.
pub const REFERENCE_STEPS: u32 = 2048;

/// The steps of the many-step reference when none are asked for: 8 times the
/// preset's steps, at least [`REFERENCE_STEPS`], at most the largest allowed.
pub fn default_reference_steps(steps: u32) -> u32 {
    steps.saturating_mul(8).clamp(REFERENCE_STEPS, *crate::limits::STEPS.end())
}

/// The many-step reference of `base` (SPEC §9): `steps` steps,
/// post-classified, no jitter, one frame; everything else as `base`.
pub fn reference_params(base: &RenderParams, steps: u32) -> RenderParams {
    let mut p = base.clone();
    p.steps = steps;
    p.classification = Classification::Post;
    p.accel.jitter = false;
    p.accel.jitter_frame = 0;
    p.accumulate = 1;
    p
}

/// Checks `--reference-steps` for a sweep of `param`.
pub fn check_reference_steps(param: SweepParam, steps: u32) -> Result<(), SweepError> {
    if !param.takes_reference_steps() {
        return Err(SweepError::ReferenceNotApplicable { param: param.name() });
    }
    let allowed = crate::limits::STEPS;
    if !allowed.contains(&steps) {
        let allowed = format!("{}..={}", allowed.start(), allowed.end());
        return Err(SweepError::BadValue { key: "--reference-steps", value: steps, allowed });
    }
    Ok(())
}

/// Renders the many-step reference ([`reference_params`]).
pub fn render_reference(
    renderer: &mut OffscreenRenderer,
    base: &RenderParams,
    width: u32,
    height: u32,
    steps: u32,
) -> Result<ReferenceImage, RenderError> {
    let image = renderer.render(&reference_params(base, steps), width, height)?;
    Ok(ReferenceImage { steps, image })
}

/// A many-step reference image and its steps ([`render_reference`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceImage {
    pub steps: u32,
    pub image: RgbaImage,
}

/// What a sweep's PSNRs were measured against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SweepReference {
    /// The image of this value of the swept parameter, its most accurate.
    Value(u32),
    /// A many-step render of the base parameters ([`reference_params`]).
    Steps(u32),
}

impl SweepReference {
    /// The swept value that is the reference, if one is.
    pub fn value(self) -> Option<u32> {
        match self {
            SweepReference::Value(v) => Some(v),
            SweepReference::Steps(_) => None,
        }
    }

    /// The steps of a many-step reference.
    pub fn steps(self) -> Option<u32> {
        match self {
            SweepReference::Value(_) => None,
            SweepReference::Steps(n) => Some(n),
        }
    }

    /// "steps = 1024" or "2048 steps, post, no jitter".
    pub fn describe(self, param: SweepParam) -> String {
        match self {
            SweepReference::Value(v) => format!("{} = {v}", param.name()),
            SweepReference::Steps(n) => format!("{n} steps, post, no jitter"),
        }
    }
}

/// `from, 2 from, 4 from, ...` up to and including `to`.
fn powers_of_two(from: u32, to: u32) -> Vec<u32> {
    std::iter::successors(Some(from), |v| v.checked_mul(2)).take_while(|&v| v <= to).collect()
}

/// One value of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPoint {
    /// The parameter's value (for the mip: the level actually used).
    pub value: u32,
    /// PSNR over RGB against the reference image (`metrics::psnr_rgb`, 100 dB
    /// for an identical image, so the reference point reads 100).
    pub psnr_db: f64,
    /// Median GPU pass time over the timed frames; `None` without timestamp queries.
    pub gpu_ms: Option<f64>,
    /// Median wall time per timed frame, from encoding to GPU completion.
    pub wall_ms: f64,
}

/// The result of [`run_sweep`].
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    pub param: SweepParam,
    /// What the PSNRs are measured against.
    pub reference: SweepReference,
    /// One point per distinct value, cheapest first: ascending steps or shadow
    /// steps, descending mip level; the reference point is the last.
    pub points: Vec<SweepPoint>,
}

#[derive(thiserror::Error, Debug)]
pub enum SweepError {
    #[error("the sweep was cancelled")]
    Cancelled,
    #[error("{param} does not affect stage {stage}: it is used by {used_by} only")]
    NotApplicable { param: &'static str, stage: &'static str, used_by: String },
    #[error("{key} = {value} is out of range: allowed {allowed}")]
    BadValue { key: &'static str, value: u32, allowed: String },
    #[error(
        "--reference-steps: a {param} sweep is measured against its most accurate value; a many-step reference is for steps and accumulate"
    )]
    ReferenceNotApplicable { param: &'static str },
    #[error(
        "--classifications: classifications are compared against one many-step reference, which a {param} sweep does not take; sweep steps or accumulate"
    )]
    CompareNeedsReference { param: &'static str },
    #[error(transparent)]
    Render(#[from] RenderError),
}

/// Checks a sweep before anything is rendered and returns the values it will
/// render, deduplicated and cheapest first (see [`Sweep::points`]).
///
/// `values` empty means [`SweepParam::default_values`]. Every value must lie in
/// [`SweepParam::allowed`], else [`SweepError::BadValue`]; `param` must affect
/// `stage`, else [`SweepError::NotApplicable`]. Mip levels beyond the volume's
/// last level are clamped to it, as the renderers do (SPEC §4), and then
/// deduplicated, so each point is a level that is really rendered.
pub fn sweep_values(param: SweepParam, stage: Stage, values: &[u32], level_count: u32) -> Result<Vec<u32>, SweepError> {
    if !param.affects(stage) {
        return Err(SweepError::NotApplicable { param: param.name(), stage: stage.name(), used_by: param.used_by() });
    }
    let allowed = param.allowed();
    if let Some(&bad) = values.iter().find(|v| !allowed.contains(v)) {
        let allowed = format!("{}..={}", allowed.start(), allowed.end());
        return Err(SweepError::BadValue { key: param.name(), value: bad, allowed });
    }
    let mut values = if values.is_empty() { param.default_values(level_count) } else { values.to_vec() };
    if param.levels() {
        let last = level_count.saturating_sub(1);
        values.iter_mut().for_each(|v| *v = (*v).min(last));
    }
    param.cheapest_first(&mut values);
    values.dedup();
    Ok(values)
}

/// Counts renders for the progress callback; a `false` from it cancels.
struct Progress<'a> {
    done: usize,
    total: usize,
    report: &'a mut dyn FnMut(usize, usize) -> bool,
}

impl Progress<'_> {
    /// Reports `done` renders; the last report cannot cancel finished work.
    fn report(&mut self) -> Result<(), SweepError> {
        if (self.report)(self.done, self.total) || self.done == self.total { Ok(()) } else { Err(SweepError::Cancelled) }
    }

    fn tick(&mut self) -> Result<(), SweepError> {
        self.done += 1;
        self.report()
    }
}

/// Renders `base` at `width` x `height` with each of `values` of `param` and
/// measures each image against the sweep's default reference: the most
/// accurate value's image, or for accumulate a many-step render of
/// [`default_reference_steps`] (see [`run_sweep_against`]).
#[allow(clippy::too_many_arguments)] // the workbench's fixed signature
pub fn run_sweep(
    renderer: &mut OffscreenRenderer,
    base: &RenderParams,
    width: u32,
    height: u32,
    param: SweepParam,
    values: &[u32],
    frames: u32,
    progress: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<Sweep, SweepError> {
    run_sweep_against(renderer, base, width, height, param, values, frames, None, progress)
}

/// [`run_sweep`], measured against `reference` when one is given (a
/// [`render_reference`] image of the same size; it must be of `base`, and
/// only steps and accumulate sweeps take one, [`check_reference_steps`]).
///
/// The renderer must hold the volume already ([`OffscreenRenderer::set_volume`]).
/// Values are checked and ordered by [`sweep_values`] before anything is rendered.
/// A reference not given is rendered first; then, per value, one image for the
/// PSNR (which also warms up; for accumulate, the average of K jittered
/// frames, [`crate::accumulate`]) and `frames` timed frames (at least 1) whose
/// medians give `gpu_ms` and `wall_ms`, times the frames one image averages
/// (K for accumulate: its frames cost the same; the averaging on the CPU is
/// not counted).
///
/// `progress(done, total)` is called once before the first render and after
/// every image (`total = 1 + values * (1 + frames)`, without the 1 when the
/// reference is given); returning `false` stops the sweep with
/// [`SweepError::Cancelled`] (except on the final call).
#[allow(clippy::too_many_arguments)]
pub fn run_sweep_against(
    renderer: &mut OffscreenRenderer,
    base: &RenderParams,
    width: u32,
    height: u32,
    param: SweepParam,
    values: &[u32],
    frames: u32,
    reference: Option<&ReferenceImage>,
    progress: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<Sweep, SweepError> {
    let level_count = renderer.level_count().ok_or_else(|| RenderError::Gpu("no volume uploaded".into()))?;
    let values = sweep_values(param, base.stage, values, level_count)?;
    if let Some(r) = reference {
        check_reference_steps(param, r.steps)?;
    }
    let frames = frames.max(1);
    let own_reference = usize::from(reference.is_none());
    let mut progress = Progress { done: 0, total: own_reference + values.len() * (1 + frames as usize), report: progress };
    progress.report()?;

    let with = |v: u32| {
        let mut p = base.clone();
        param.set(&mut p, v);
        p
    };
    let rendered;
    let (reference, reference_image) = match reference {
        Some(r) => (SweepReference::Steps(r.steps), &r.image),
        None if param == SweepParam::Accumulate => {
            let steps = default_reference_steps(base.steps);
            rendered = render_reference(renderer, base, width, height, steps)?.image;
            progress.tick()?;
            (SweepReference::Steps(steps), &rendered)
        }
        None => {
            let value = param.reference_value(&values);
            rendered = renderer.render(&with(value), width, height)?;
            progress.tick()?;
            (SweepReference::Value(value), &rendered)
        }
    };

    let mut points = Vec::with_capacity(values.len());
    for &value in &values {
        let params = with(value);
        let image = accumulate(&params, |p| renderer.render(p, width, height))?;
        let psnr_db = psnr_rgb(&image, reference_image);
        progress.tick()?;
        let per_image = if params.accel.jitter { params.accumulate.max(1) } else { 1 } as f64;
        let mut samples = FrameSamples::default();
        for k in 0..frames {
            let mut frame = params.clone();
            frame.accel.jitter_frame = params.accel.jitter_frame.wrapping_add(k);
            samples.push(renderer.render_timed(&frame, width, height)?);
            progress.tick()?;
        }
        let wall_ms = samples.wall_summary().expect("at least one frame").median * per_image;
        let gpu_ms = samples.gpu_summary().map(|s| s.median * per_image);
        points.push(SweepPoint { value, psnr_db, gpu_ms, wall_ms });
    }
    Ok(Sweep { param, reference, points })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_are_preset_keys() {
        for p in SweepParam::all() {
            assert_eq!(SweepParam::from_name(p.name()), Some(p));
        }
        assert_eq!(
            SweepParam::all().into_iter().map(SweepParam::name).collect::<Vec<_>>(),
            ["steps", "shadow_steps", "shadow_mip", "accumulate"]
        );
        assert_eq!(
            SweepParam::all().into_iter().map(SweepParam::title).collect::<Vec<_>>(),
            ["Steps N", "Shadow steps S", "Shadow mip M", "Accumulate"]
        );
        assert_eq!([SweepParam::Steps, SweepParam::ShadowSteps, SweepParam::ShadowMip, SweepParam::Accumulate].to_vec(), SweepParam::all());
        assert_eq!(SweepParam::from_name("density"), None);
        assert_eq!(SweepParam::from_name("Steps"), None);
    }

    #[test]
    fn default_values() {
        assert_eq!(SweepParam::Steps.default_values(7), [8, 16, 32, 64, 128, 256, 512, 1024]);
        assert_eq!(SweepParam::ShadowSteps.default_values(7), [1, 2, 4, 8, 16, 32, 64, 128, 256]);
        assert_eq!(SweepParam::ShadowMip.default_values(7), [0, 1, 2, 3, 4, 5, 6]);
        assert_eq!(SweepParam::ShadowMip.default_values(1), [0]);
        assert_eq!(SweepParam::Accumulate.default_values(7), [1, 2, 4, 8, 16, 32, 64]);
        for p in SweepParam::all() {
            assert!(p.default_values(16).iter().all(|v| p.allowed().contains(v)), "{p:?}");
        }
    }

    #[test]
    fn reference_is_the_most_accurate_value() {
        assert_eq!(SweepParam::Steps.reference_value(&[64, 8, 1024, 32]), 1024);
        assert_eq!(SweepParam::ShadowSteps.reference_value(&[4, 16, 2]), 16);
        assert_eq!(SweepParam::ShadowMip.reference_value(&[3, 1, 5]), 1);
        assert_eq!(SweepParam::Steps.reference_value(&[]), 0);
    }

    #[test]
    fn affects_follows_the_stages() {
        let marching = [Stage::Average, Stage::Composite, Stage::Shadows, Stage::Mip, Stage::Minip, Stage::Iso];
        for stage in Stage::ALL {
            assert_eq!(SweepParam::Steps.affects(stage), marching.contains(&stage), "{stage:?}");
            assert_eq!(SweepParam::ShadowSteps.affects(stage), stage == Stage::Shadows, "{stage:?}");
            assert_eq!(SweepParam::ShadowMip.affects(stage), stage == Stage::Shadows, "{stage:?}");
            assert_eq!(SweepParam::Accumulate.affects(stage), marching.contains(&stage), "{stage:?}");
        }
    }

    #[test]
    fn get_and_set_touch_only_their_field() {
        for (i, p) in SweepParam::all().into_iter().enumerate() {
            let base = RenderParams::default();
            let mut changed = base.clone();
            p.set(&mut changed, 3 + i as u32);
            assert_eq!(p.get(&changed), 3 + i as u32);
            for other in SweepParam::all().into_iter().filter(|&o| o != p) {
                assert_eq!(other.get(&changed), other.get(&base), "{p:?} changed {other:?}");
            }
            p.set(&mut changed, p.get(&base));
            // Setting accumulate also turns jitter on (below).
            changed.accel.jitter = base.accel.jitter;
            assert_eq!(changed, base);
        }
        let p = RenderParams { steps: 100, shadow_steps: 20, shadow_mip: 2, accumulate: 4, ..RenderParams::default() };
        assert_eq!(SweepParam::all().into_iter().map(|s| s.get(&p)).collect::<Vec<_>>(), [100, 20, 2, 4]);
        // A swept accumulate is jittered, or its frames would be the same.
        let mut still = RenderParams::default();
        SweepParam::Accumulate.set(&mut still, 8);
        assert_eq!((still.accumulate, still.accel.jitter), (8, true));
        // A swept shadow mip is rendered: its auto switch goes off.
        let mut auto = RenderParams { shadow_mip_auto: true, ..RenderParams::default() };
        SweepParam::ShadowMip.set(&mut auto, 1);
        assert_eq!((auto.shadow_mip, auto.shadow_mip_auto, auto.effective_shadow_mip(7)), (1, false, 1));
    }

    #[test]
    fn sweep_values_checks_sorts_dedupes_and_clamps() {
        assert_eq!(sweep_values(SweepParam::Steps, Stage::Composite, &[64, 8, 64, 16], 7).unwrap(), [8, 16, 64]);
        assert_eq!(sweep_values(SweepParam::Steps, Stage::Average, &[], 7).unwrap(), SweepParam::Steps.default_values(7));
        // Mip: cheapest (coarsest) first, levels past the last clamped and merged.
        assert_eq!(sweep_values(SweepParam::ShadowMip, Stage::Shadows, &[0, 9, 2, 6, 12], 7).unwrap(), [6, 2, 0]);
        assert_eq!(sweep_values(SweepParam::ShadowMip, Stage::Shadows, &[], 3).unwrap(), [2, 1, 0]);

        let err = sweep_values(SweepParam::Steps, Stage::Composite, &[8, 0], 7).unwrap_err();
        assert!(matches!(err, SweepError::BadValue { key: "steps", value: 0, .. }), "{err:?}");
        assert_eq!(err.to_string(), "steps = 0 is out of range: allowed 1..=4096");
        let err = sweep_values(SweepParam::ShadowSteps, Stage::Shadows, &[2048], 7).unwrap_err();
        assert_eq!(err.to_string(), "shadow_steps = 2048 is out of range: allowed 1..=1024");
        let err = sweep_values(SweepParam::ShadowMip, Stage::Shadows, &[16], 7).unwrap_err();
        assert_eq!(err.to_string(), "shadow_mip = 16 is out of range: allowed 0..=15");

        let err = sweep_values(SweepParam::ShadowSteps, Stage::Composite, &[4], 7).unwrap_err();
        assert_eq!(err.to_string(), "shadow_steps does not affect stage composite: it is used by shadows only");
        let err = sweep_values(SweepParam::Steps, Stage::Box, &[], 7).unwrap_err();
        assert!(err.to_string().starts_with("steps does not affect stage box"), "{err}");
    }

    #[test]
    fn the_many_step_reference_is_post_unjittered_and_one_frame() {
        assert_eq!(default_reference_steps(64), 2048);
        assert_eq!(default_reference_steps(300), 2400);
        assert_eq!(default_reference_steps(4096), 4096);
        let base = RenderParams {
            steps: 32,
            classification: Classification::Preintegrated,
            accumulate: 16,
            accel: crate::params::Accel { jitter: true, jitter_frame: 5, ..Default::default() },
            density: 7.0,
            ..RenderParams::default()
        };
        let r = reference_params(&base, 2048);
        assert_eq!(
            (r.steps, r.classification, r.accel.jitter, r.accel.jitter_frame, r.accumulate),
            (2048, Classification::Post, false, 0, 1)
        );
        assert_eq!(r.density, 7.0, "the rest is the base's");

        check_reference_steps(SweepParam::Steps, 2048).unwrap();
        check_reference_steps(SweepParam::Accumulate, 1).unwrap();
        let err = check_reference_steps(SweepParam::Accumulate, 5000).unwrap_err();
        assert_eq!(err.to_string(), "--reference-steps = 5000 is out of range: allowed 1..=4096");
        let err = check_reference_steps(SweepParam::ShadowSteps, 2048).unwrap_err();
        assert!(err.to_string().starts_with("--reference-steps: a shadow_steps sweep"), "{err}");
        assert_eq!(SweepReference::Steps(2048).describe(SweepParam::Accumulate), "2048 steps, post, no jitter");
        assert_eq!(SweepReference::Value(1024).describe(SweepParam::Steps), "steps = 1024");
    }

    #[test]
    fn progress_cancels_except_on_the_final_report() {
        let mut calls = Vec::new();
        let mut stop_at_2 = |done: usize, total: usize| {
            calls.push((done, total));
            done < 2
        };
        let mut progress = Progress { done: 0, total: 3, report: &mut stop_at_2 };
        assert!(progress.report().is_ok());
        assert!(progress.tick().is_ok());
        assert!(matches!(progress.tick(), Err(SweepError::Cancelled)));
        assert!(progress.tick().is_ok(), "the last report cannot cancel");
        assert_eq!(calls, [(0, 3), (1, 3), (2, 3), (3, 3)]);
    }
}
