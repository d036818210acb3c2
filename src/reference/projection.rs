//! Maximum and minimum intensity projection (SPEC §7).

use glam::DVec3;

use super::{SampleStep, Scene};
use crate::params::Stage;

impl Scene<'_> {
    /// MIP or MinIP of a ray on `[tmin, tmax]`: the first sample with the
    /// largest (smallest) `f` goes over the background, in display space.
    pub(super) fn projection(&self, o: DVec3, d: DVec3, tmin: f64, tmax: f64, offset: f64, visit: &mut impl FnMut(&SampleStep)) -> DVec3 {
        let largest = self.params.stage == Stage::Mip;
        let dt = tmax - tmin;
        let mut chosen: Option<SampleStep> = None;
        for i in 0..self.params.steps {
            let step = self.sample_step(o, d, tmin, dt, offset, i);
            let better = match &chosen {
                None => true,
                Some(c) => {
                    if largest {
                        step.value > c.value
                    } else {
                        step.value < c.value
                    }
                }
            };
            visit(&step);
            if better {
                chosen = Some(step);
            }
        }
        let k = chosen.expect("at least one sample (steps >= 1)");
        self.over_background(k.rgba.w * k.rgba.truncate(), k.rgba.w)
    }

    /// The index of the sample a MIP / MinIP ray picks, for the inspector.
    pub fn projection_choice(samples: &[SampleStep], largest: bool) -> Option<usize> {
        let mut best: Option<usize> = None;
        for (i, s) in samples.iter().enumerate() {
            let better = match best {
                None => true,
                Some(b) => {
                    if largest {
                        s.value > samples[b].value
                    } else {
                        s.value < samples[b].value
                    }
                }
            };
            if better {
                best = Some(i);
            }
        }
        best
    }
}
