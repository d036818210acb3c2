//! Classification (SPEC §6): what a trilinear sample of a level means as
//! straight RGBA, and the value `f` the stages of SPEC §7 look at.

use glam::{DVec3, DVec4};

use crate::params::Transfer;
pub use crate::volume::sampling::{RawSample, f_of, sample_raw};

/// How samples of a volume become `(rgb, A)`.
#[derive(Clone, Copy)]
pub enum Classifier<'a> {
    /// An RGBA volume: the sample is the colour; `f` is its alpha.
    Rgba,
    /// A scalar volume: the TF maps the data value; `f` is the data value.
    Scalar { transfer: &'a Transfer, range: [f64; 2] },
}

impl<'a> Classifier<'a> {
    /// The classifier of a volume whose data values span `data_range`
    /// (`None` for RGBA), with the TF of the frame.
    pub fn new(transfer: &'a Transfer, data_range: Option<[f32; 2]>) -> Self {
        match data_range {
            None => Classifier::Rgba,
            Some(r) => {
                let [lo, hi] = transfer.effective_range(r);
                Classifier::Scalar { transfer, range: [lo as f64, hi as f64] }
            }
        }
    }

    /// The TF position of a data value (`None` for RGBA).
    pub fn position(&self, v: f64) -> Option<f64> {
        match *self {
            Classifier::Rgba => None,
            Classifier::Scalar { range: [lo, hi], .. } => Some(((v - lo) / (hi - lo)).clamp(0.0, 1.0)),
        }
    }

    /// `(rgb, A)` of a sample.
    pub fn rgba(&self, s: RawSample) -> DVec4 {
        match (*self, s) {
            (_, RawSample::Rgba(c)) => c,
            (Classifier::Scalar { transfer, .. }, RawSample::Value(v)) => {
                let x = self.position(v).expect("scalar") as f32;
                transfer.rgb_at(x).as_dvec3().extend(transfer.alpha_at(x) as f64)
            }
            (Classifier::Rgba, RawSample::Value(_)) => unreachable!("a data value of an RGBA volume"),
        }
    }

    /// The TF colour at the data value `v` (the iso surface's colour).
    pub fn rgb_of_value(&self, v: f64) -> DVec3 {
        self.rgba(RawSample::Value(v)).truncate()
    }
}
