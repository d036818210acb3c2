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
        let candidates: Vec<bool> = samples.iter().map(|s| self.is_candidate(s.pos)).collect();
        // SPEC §8: hidden labels are no candidates; with none left, the background.
        let Some(k) = Self::projection_choice_among(&samples, &candidates, self.params.stage == Stage::Mip) else {
            return self.params.background.as_dvec3();
        };
        let rgba = samples[k].rgba;
        self.over_background(rgba.w * rgba.truncate(), rgba.w)
    }

    /// The index of the sample a MIP / MinIP ray picks (the first with the
    /// largest, or smallest, `f`); `None` without samples.
    pub fn projection_choice(samples: &[SampleStep], largest: bool) -> Option<usize> {
        Self::projection_choice_among(samples, &vec![true; samples.len()], largest)
    }

    /// The same among the samples whose `candidate` is true.
    pub fn projection_choice_among(samples: &[SampleStep], candidate: &[bool], largest: bool) -> Option<usize> {
        let mut best: Option<usize> = None;
        for (i, s) in samples.iter().enumerate().filter(|&(i, _)| candidate[i]) {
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
