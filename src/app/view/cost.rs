//! The cost model that splits a view's frame into bands: the samples a
//! frame takes ([`frame_work`]) and the GPU time per sample measured for
//! each kind of frame ([`CostRates`], per [`CostClass`]), from which
//! [`super::ViewResources`] predicts a new frame's time.

use crate::params::RenderParams;

/// Frames whose samples cost alike: a sample of a shaded composite costs
/// several of an isosurface's, so each keeps its own rate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) struct CostClass {
    stage: crate::params::Stage,
    mode: crate::params::Mode,
    shading: bool,
}

impl CostClass {
    pub(super) fn of(params: &RenderParams) -> Self {
        Self { stage: params.stage, mode: params.mode, shading: params.shading }
    }
}

/// GPU ms per sample of recent frames of each [`CostClass`]: the estimate
/// that splits a frame into bands. Each rate remembers the context it was
/// measured in (the volume, the TF, the iso value, the skipping keys: what
/// decides how many samples the faithful and fast modes skip), since a TF
/// that turns a volume's empty space visible makes its samples many times
/// dearer.
#[derive(Default)]
pub(super) struct CostRates(std::collections::HashMap<CostClass, (f64, u64)>);

/// Bands of a frame nothing has been measured for yet (the first one).
pub(super) const UNMEASURED_BANDS: u32 = 8;

impl CostRates {
    /// A frame of `class` in `context` took `ms` for `work` samples: half its
    /// rate, half the class's earlier mean (in the same context).
    pub(super) fn record(&mut self, class: CostClass, context: u64, ms: f64, work: f64) {
        if work > 0.0 && ms > 0.0 {
            let rate = ms / work;
            let mean = self.0.get(&class).filter(|(_, c)| *c == context).map_or(rate, |(r, _)| 0.5 * (r + rate));
            self.0.insert(class, (mean, context));
        }
    }

    /// The rate of `class` in `context`. A class not seen yet, or seen in
    /// another context, takes the dearest rate seen: more bands than it
    /// needs rather than a frame that blocks the window. Drag previews take
    /// the class's rate whatever its context (a TF drag changes it every
    /// frame, and its previews are cheap).
    pub(super) fn rate(&self, class: CostClass, context: u64, preview: bool) -> Option<f64> {
        let dearest = || self.0.values().map(|(r, _)| *r).reduce(f64::max);
        match self.0.get(&class) {
            Some(&(rate, _)) if self.measured(class, context, preview) => Some(rate),
            _ => dearest(),
        }
    }

    /// Whether [`Self::rate`] is the class's own, not the dearest rate borrowed.
    pub(super) fn measured(&self, class: CostClass, context: u64, preview: bool) -> bool {
        self.0.get(&class).is_some_and(|&(_, c)| c == context || preview)
    }
}

/// Samples a frame of `params` at `size` takes, the unit of the cost estimate.
pub(super) fn frame_work(params: &RenderParams, size: [u32; 2]) -> f64 {
    let per_ray = match params.stage {
        crate::params::Stage::Shadows => params.steps as f64 * (1.0 + params.shadow_steps as f64),
        crate::params::Stage::Box | crate::params::Stage::Texture => 1.0,
        _ => params.steps as f64,
    };
    size[0] as f64 * size[1] as f64 * per_ray.max(1.0)
}

#[cfg(test)]
mod tests {
    use super::{CostClass, CostRates};
    use crate::params::{Mode, Stage};

    fn class(stage: Stage, shading: bool) -> CostClass {
        CostClass { stage, mode: Mode::Faithful, shading }
    }

    #[test]
    fn each_class_keeps_its_own_rate_and_an_unseen_one_takes_the_dearest() {
        let mut rates = CostRates::default();
        let rate = |rates: &CostRates, c| rates.rate(c, 7, false);
        assert_eq!(rate(&rates, class(Stage::Iso, false)), None, "nothing measured: no estimate");
        rates.record(class(Stage::Composite, true), 7, 300.0, 100.0);
        rates.record(class(Stage::Iso, false), 7, 50.0, 100.0);
        assert_eq!(rate(&rates, class(Stage::Composite, true)), Some(3.0));
        assert_eq!(rate(&rates, class(Stage::Iso, false)), Some(0.5), "the isosurface's cheaper samples are its own");
        assert_eq!(rate(&rates, class(Stage::Composite, false)), Some(3.0), "unshaded, not seen yet: the dearest rate");
        rates.record(class(Stage::Iso, false), 7, 150.0, 100.0);
        assert_eq!(rate(&rates, class(Stage::Iso, false)), Some(1.0), "half the new rate, half the earlier mean");
        rates.record(class(Stage::Iso, false), 7, 0.0, 100.0);
        rates.record(class(Stage::Iso, false), 7, 10.0, 0.0);
        assert_eq!(rate(&rates, class(Stage::Iso, false)), Some(1.0), "a frame without time or samples says nothing");
    }

    #[test]
    fn a_new_volume_or_tf_takes_the_dearest_rate_until_measured_except_in_previews() {
        let mut rates = CostRates::default();
        let composite = class(Stage::Composite, false);
        rates.record(class(Stage::Shadows, false), 1, 800.0, 100.0);
        rates.record(composite, 1, 10.0, 100.0);
        assert_eq!(rates.rate(composite, 1, false), Some(0.1));
        // Another context (a TF that makes the empty space visible): the dearest rate.
        assert_eq!(rates.rate(composite, 2, false), Some(8.0));
        assert_eq!(rates.rate(composite, 2, true), Some(0.1), "a drag preview keeps the class's rate");
        assert!(!rates.measured(composite, 2, false) && rates.measured(composite, 2, true) && rates.measured(composite, 1, false));
        // Measured there, its own rate, not averaged with the other context's.
        rates.record(composite, 2, 500.0, 100.0);
        assert_eq!(rates.rate(composite, 2, false), Some(5.0));
        assert!(rates.measured(composite, 2, false));
    }
}
