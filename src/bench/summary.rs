//! Summaries of frame times: median and 95th percentile.

use crate::render::offscreen::FrameTiming;

/// Median and 95th percentile of a sample.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    pub median: f64,
    pub p95: f64,
}

impl Summary {
    /// `None` for no values; otherwise the values at the nearest ranks of 0.5 and 0.95.
    pub fn of(values: &[f64]) -> Option<Summary> {
        if values.is_empty() {
            return None;
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let at = |q: f64| sorted[((q * (sorted.len() - 1) as f64).round() as usize).min(sorted.len() - 1)];
        Some(Summary { median: at(0.5), p95: at(0.95) })
    }
}

/// Times of a series of frames: GPU pass times (only from frames that had
/// timestamps) and wall times, in ms.
#[derive(Clone, Debug, Default)]
pub struct FrameSamples {
    pub gpu_ms: Vec<f64>,
    pub wall_ms: Vec<f64>,
}

impl FrameSamples {
    pub fn push(&mut self, t: FrameTiming) {
        self.wall_ms.push(t.cpu_ms);
        self.gpu_ms.extend(t.gpu_ms);
    }

    /// `None` when no frame had a GPU time.
    pub fn gpu_summary(&self) -> Option<Summary> {
        Summary::of(&self.gpu_ms)
    }

    /// `None` when no frame was pushed.
    pub fn wall_summary(&self) -> Option<Summary> {
        Summary::of(&self.wall_ms)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_p95_use_the_nearest_rank() {
        assert_eq!(Summary::of(&[]), None);
        assert_eq!(Summary::of(&[3.0]), Some(Summary { median: 3.0, p95: 3.0 }));
        let values: Vec<f64> = (1..=21).rev().map(f64::from).collect();
        assert_eq!(Summary::of(&values), Some(Summary { median: 11.0, p95: 20.0 }));
        assert_eq!(Summary::of(&[4.0, 1.0]), Some(Summary { median: 4.0, p95: 4.0 }), "0.5 rounds up to the second");
    }

    #[test]
    fn samples_keep_gpu_times_only_where_there_were_some() {
        let mut s = FrameSamples::default();
        assert_eq!((s.gpu_summary(), s.wall_summary()), (None, None));
        s.push(FrameTiming { gpu_ms: None, cpu_ms: 2.0, light_volume_gpu_ms: None });
        s.push(FrameTiming { gpu_ms: Some(1.0), cpu_ms: 4.0, light_volume_gpu_ms: None });
        assert_eq!(s.gpu_ms, [1.0]);
        assert_eq!(s.wall_summary().map(|w| w.median), Some(4.0));
    }
}
