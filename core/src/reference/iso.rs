//! The isosurface (SPEC §7): the first sample with `f >= iso_value`, the hit
//! refined by 8 bisection steps, lit with Blinn-Phong, opaque.

use glam::DVec3;

use super::{SampleStep, Scene};
use crate::volume::VoxelData;

/// Bisection steps of SPEC §7.
pub const BISECTION_STEPS: u32 = 8;

/// Where an iso ray hits, for the inspector.
#[derive(Clone, Debug, PartialEq)]
pub struct IsoHit {
    /// Index of the first sample at or above the iso value.
    pub sample: u32,
    /// The bisection's intervals `[lo, hi]` in t, one per step (empty when the
    /// first sample already hits).
    pub bisection: Vec<[f64; 2]>,
    /// The hit's t and world position.
    pub t: f64,
    pub pos: DVec3,
    /// The lighting normal there (`None`: zero gradient, unlit).
    pub normal: Option<DVec3>,
    /// The unlit colour and the lit one (linear, before clamping).
    pub rgb: DVec3,
    pub lit: DVec3,
}

impl Scene<'_> {
    /// The iso hit of a ray on `[tmin, tmax]`, `None` when no sample reaches
    /// the iso value; `visit` sees every sample up to the hit.
    pub fn iso_hit(&self, o: DVec3, d: DVec3, tmin: f64, tmax: f64, offset: f64, visit: &mut impl FnMut(&SampleStep)) -> Option<IsoHit> {
        let dt = tmax - tmin;
        let iso = self.iso_value;
        let mut previous_t = None;
        for i in 0..self.params.steps {
            let step = self.sample_step(o, d, tmin, dt, offset, i);
            visit(&step);
            if step.value >= iso && self.is_candidate(step.pos) {
                let mut bisection = Vec::new();
                let t = match previous_t {
                    None => step.t,
                    Some(t_prev) => {
                        let (mut lo, mut hi) = (t_prev, step.t);
                        for _ in 0..BISECTION_STEPS {
                            let mid = 0.5 * (lo + hi);
                            if self.f_at(o + mid * d) >= iso {
                                hi = mid;
                            } else {
                                lo = mid;
                            }
                            bisection.push([lo, hi]);
                        }
                        0.5 * (lo + hi)
                    }
                };
                let pos = o + t * d;
                let mut rgb = match self.classifier {
                    super::classify::Classifier::Rgba => self.rgba_at(pos).truncate(),
                    super::classify::Classifier::Scalar { .. } => self.classifier.rgb_of_value(iso),
                };
                // SPEC §8: the label at the hit colours it.
                if let Some(table) = &self.label_table {
                    rgb = table.apply(self.label_at(pos), rgb, 1.0).0;
                }
                let normal = self.normal(pos, d);
                let lit = match normal {
                    None => rgb,
                    Some(n) => self.blinn_phong(rgb, n, d),
                };
                return Some(IsoHit { sample: i, bisection, t, pos, normal, rgb, lit });
            }
            previous_t = Some(step.t);
        }
        None
    }

    /// The display-space colour of an iso ray.
    pub(super) fn iso(&self, o: DVec3, d: DVec3, tmin: f64, tmax: f64, offset: f64, visit: &mut impl FnMut(&SampleStep)) -> DVec3 {
        self.iso_display(self.iso_hit(o, d, tmin, tmax, offset, visit).as_ref())
    }

    /// The display-space colour of an iso ray's hit (the background without one).
    pub fn iso_display(&self, hit: Option<&IsoHit>) -> DVec3 {
        match hit {
            None => self.params.background.as_dvec3(),
            Some(hit) => hit.lit.clamp(DVec3::ZERO, DVec3::ONE).powf(1.0 / self.params.gamma as f64),
        }
    }
}

/// Which side of the data a volume holds (SPEC §7: `f` is the data value, or
/// the alpha of an RGBA volume) `iso_value` lies on, if outside it: every ray
/// then answers alike, so the CLI and the workbench warn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IsoOutside {
    /// Every sample reaches the value: each ray hits at its first sample.
    Below,
    /// No sample reaches it: the background.
    Above,
}

impl IsoOutside {
    /// What the image shows.
    pub fn shows(self) -> &'static str {
        match self {
            IsoOutside::Below => "every ray hits at its first sample, so the image shows the box's entry face",
            IsoOutside::Above => "no sample reaches it, so the image shows no surface",
        }
    }
}

/// Where `iso_value` lies against the data: `None` within it.
pub fn iso_outside_data(data: &VoxelData, iso_value: f32) -> Option<IsoOutside> {
    let [lo, hi] = match data {
        VoxelData::Rgba8(_) => [0.0, 1.0],
        VoxelData::Scalar(s) => s.range,
    };
    if iso_value < lo {
        Some(IsoOutside::Below)
    } else if iso_value > hi {
        Some(IsoOutside::Above)
    } else {
        None
    }
}
