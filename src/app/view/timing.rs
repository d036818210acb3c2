//! Rolling history of per-frame times for the timing readout and plot.

use std::collections::VecDeque;

use crate::app::view::{GpuTime, MAX_VIEWS};

/// What the Timing panel shows: each view's latest GPU times and history
/// (the plot), and the adapter.
pub struct TimingState {
    /// The latest full-quality frame's GPU time of each view (view 0 is also
    /// the single view): what the current settings cost.
    pub last_gpu: [Option<GpuTime>; MAX_VIEWS],
    /// The latest drag-preview frame's GPU time of each view.
    pub last_preview_gpu: [Option<GpuTime>; MAX_VIEWS],
    /// `(bands done, bands)` of each view's progressive frame in progress.
    pub view_progress: [Option<(u32, u32)>; MAX_VIEWS],
    /// `(frames in the sum, frames)` of each view's accumulation (issue 24).
    pub view_accumulation: [Option<(u32, u32)>; MAX_VIEWS],
    /// Full-quality GPU times of each view (the plot; in compare mode a series a view).
    pub gpu: [TimingHistory; MAX_VIEWS],
    /// Drag-preview GPU times of view 0 (the plot, apart).
    pub preview: TimingHistory,
    /// CPU frame times (adapters without timestamp queries).
    pub cpu: TimingHistory,
    pub adapter_label: String,
    pub has_timestamps: bool,
    /// GPU memory held, as last read (app clock seconds, bytes): the
    /// allocator report lists every allocation, so it is read once a second,
    /// not every frame.
    pub memory: Option<(f64, GpuMemory)>,
    /// The Timing panel's tallest content so far, for how many views.
    readout_height: (usize, f32),
}

impl Default for TimingState {
    fn default() -> Self {
        Self {
            last_gpu: Default::default(),
            last_preview_gpu: Default::default(),
            view_progress: Default::default(),
            view_accumulation: Default::default(),
            gpu: Default::default(),
            preview: TimingHistory::default(),
            cpu: TimingHistory::default(),
            adapter_label: "no wgpu device".to_owned(),
            has_timestamps: false,
            memory: None,
            readout_height: (0, 0.0),
        }
    }
}

impl TimingState {
    /// The least height of the Timing panel's content showing `views` views:
    /// the tallest it has been for them.
    pub fn readout_floor(&self, views: usize) -> f32 {
        if self.readout_height.0 == views { self.readout_height.1 } else { 0.0 }
    }

    /// Records the height the content took this frame.
    pub fn note_readout_height(&mut self, views: usize, height: f32) {
        let floor = self.readout_floor(views);
        self.readout_height = (views, floor.max(height));
    }
}

/// Samples over the last few seconds, keyed by the app clock (seconds).
#[derive(Default)]
pub struct TimingHistory {
    samples: VecDeque<(f64, f64)>,
}

/// Seconds of history kept for the plot.
pub const HISTORY_SECONDS: f64 = 10.0;

/// Mean, min and max of the samples in a window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowStats {
    pub mean: f64,
    pub min: f64,
    pub max: f64,
    pub count: usize,
}

impl TimingHistory {
    pub fn push(&mut self, now: f64, ms: f64) {
        self.samples.push_back((now, ms));
        while self.samples.front().is_some_and(|&(t, _)| t < now - HISTORY_SECONDS) {
            self.samples.pop_front();
        }
    }

    /// Stats over the last `seconds` before `now`; when nothing fell in that
    /// window (an idle app renders nothing), the most recent sample alone.
    pub fn window(&self, now: f64, seconds: f64) -> Option<WindowStats> {
        let recent: Vec<f64> = self.samples.iter().filter(|&&(t, _)| t >= now - seconds).map(|&(_, ms)| ms).collect();
        let values = if recent.is_empty() { self.samples.back().map(|&(_, ms)| vec![ms])? } else { recent };
        let count = values.len();
        Some(WindowStats {
            mean: values.iter().sum::<f64>() / count as f64,
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            count,
        })
    }

    /// Points (seconds relative to now, ms) of the last [`HISTORY_SECONDS`],
    /// for the plot (samples only expire on a push, and an idle app pushes none).
    pub fn points(&self, now: f64) -> Vec<[f64; 2]> {
        self.samples.iter().filter(|&&(t, _)| t >= now - HISTORY_SECONDS).map(|&(t, ms)| [t - now, ms]).collect()
    }

    pub fn last(&self) -> Option<f64> {
        self.samples.back().map(|&(_, ms)| ms)
    }

    /// The median and the 10th to 90th percentile spread of the samples of
    /// the last [`HISTORY_SECONDS`] (at least [`SPREAD_MIN_SAMPLES`] of them):
    /// on a busy machine single frames swing by 30-60 %, the median less.
    pub fn median_spread(&self, now: f64) -> Option<Spread> {
        let mut values: Vec<f64> = self.samples.iter().filter(|&&(t, _)| t >= now - HISTORY_SECONDS).map(|&(_, ms)| ms).collect();
        if values.len() < SPREAD_MIN_SAMPLES {
            return None;
        }
        values.sort_by(f64::total_cmp);
        let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
        Some(Spread { median: at(0.5), p10: at(0.1), p90: at(0.9), count: values.len() })
    }
}

/// Fewest samples a median and spread are shown for.
pub const SPREAD_MIN_SAMPLES: usize = 5;

/// Above this share of the median, the spread is worth a note.
pub const LARGE_SPREAD: f64 = 0.3;

/// [`TimingHistory::median_spread`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    pub median: f64,
    pub p10: f64,
    pub p90: f64,
    pub count: usize,
}

impl Spread {
    /// `(p90 - p10) / median`.
    pub fn relative(&self) -> f64 {
        if self.median > 0.0 { (self.p90 - self.p10) / self.median } else { 0.0 }
    }
}

/// Bytes of GPU memory: in buffers and textures, and held by the allocator's blocks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GpuMemory {
    pub allocated: u64,
    pub reserved: u64,
}

/// "215.31 ms" for a view's latest full-quality frame (with its bands and,
/// accumulating, "frame k of K"), or its progress while a progressive frame
/// comes in.
pub fn frame_time_text(last: Option<GpuTime>, progress: Option<(u32, u32)>, has_timestamps: bool) -> String {
    let time = match last {
        Some(t) if t.bands > 1 => format!("{:.2} ms ({} bands)", t.ms, t.bands),
        Some(t) => format!("{:.2} ms", t.ms),
        None if has_timestamps => "... ms".to_owned(),
        None => "no GPU timer".to_owned(),
    };
    // The frame of an accumulation that time is of.
    let time = match last.and_then(|t| t.frame) {
        Some((k, n)) => format!("{time}, frame {k} of {n}"),
        None => time,
    };
    match progress {
        Some((done, bands)) => format!("{time}, rendering {done}/{bands}"),
        None => time,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_and_expiry() {
        let mut h = TimingHistory::default();
        h.push(0.0, 10.0);
        h.push(5.0, 2.0);
        h.push(5.5, 4.0);
        let w = h.window(5.6, 1.0).unwrap();
        assert_eq!((w.mean, w.min, w.max, w.count), (3.0, 2.0, 4.0, 2));
        // Idle: the last sample stands.
        assert_eq!(h.window(60.0, 1.0).unwrap().mean, 4.0);
        assert_eq!(h.points(12.0), vec![[-7.0, 2.0], [-6.5, 4.0]], "the sample at 0 s is older than the plot");
        h.push(20.0, 1.0);
        assert_eq!(h.points(20.0), vec![[0.0, 1.0]]);
    }

    #[test]
    fn a_frame_of_an_accumulation_is_named() {
        let t = GpuTime { view: 0, ms: 12.5, preview: false, size: [8, 8], bands: 1, steps: 64, frame: Some((3, 16)) };
        assert_eq!(frame_time_text(Some(t), None, true), "12.50 ms, frame 3 of 16");
        let banded = GpuTime { bands: 2, frame: None, ..t };
        assert_eq!(frame_time_text(Some(banded), Some((1, 2)), true), "12.50 ms (2 bands), rendering 1/2");
    }

    #[test]
    fn median_and_spread_of_the_last_seconds() {
        let mut h = TimingHistory::default();
        for (k, ms) in [10.0, 11.0, 9.0, 30.0, 10.0, 10.5, 9.5, 10.0, 12.0, 8.0].into_iter().enumerate() {
            h.push(k as f64 * 0.1, ms);
        }
        let s = h.median_spread(1.0).unwrap();
        assert_eq!((s.median, s.p10, s.p90, s.count), (10.0, 9.0, 12.0, 10));
        assert!((s.relative() - 0.3).abs() < 1e-12);
        let mut few = TimingHistory::default();
        few.push(0.0, 5.0);
        assert!(few.median_spread(0.0).is_none());
    }
}
