//! Maximum and minimum intensity projection (SPEC §7).

use glam::DVec3;

use super::{SampleStep, Scene};
use crate::params::Stage;

impl Scene<'_> {
    /// MIP or MinIP of a ray on `[tmin, tmax]`: the first sample with the
    /// largest (smallest) `f` goes over the background, in display space.
    pub(super) fn projection(&self, o: DVec3, d: DVec3, tmin: f64, tmax: f64, offset: f64, visit: &mut impl FnMut(&SampleStep)) -> DVec3 {
        let dt = tmax - tmin;
        let samples: Vec<SampleStep> = (0..self.params.steps).map(|i| self.sample_step(o, d, tmin, dt, offset, i)).collect();
        samples.iter().for_each(&mut *visit);
        let k = Self::projection_choice(&samples, self.params.stage == Stage::Mip).expect("at least one sample (steps >= 1)");
        let rgba = samples[k].rgba;
        self.over_background(rgba.w * rgba.truncate(), rgba.w)
    }

    /// The index of the sample a MIP / MinIP ray picks (the first with the
    /// largest, or smallest, `f`); `None` without samples.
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
