//! Adaptive interaction quality (issue 24): while the user drags, the view
//! holds a target frame time by lowering its render scale and its steps.
//!
//! The model is the simplest that fits a raymarcher: a frame's GPU time is
//! about `rate * pixels * steps`. Each measured frame gives a rate (ms per
//! pixel-step, smoothed); the cost share `q` of the full-quality frame that
//! lands on the target is `target / (rate * full work)`. Because that ideal
//! does not depend on the `q` the frame was measured at, measurements that
//! arrive a few frames late (timestamp queries do) cannot make it swing; a
//! fixed per-frame overhead only makes the rate rise as `q` falls, and the
//! fixed point of that loop is the target. A dead band keeps `q` (and with it
//! the image size, whose change costs a new texture) still once it is close.
//!
//! `q` is split evenly (in log) between pixels and steps: `q = p * f` with the
//! pixel share `p` and the step share `f` both `sqrt(q)`, within their floors.

/// Default target frame time while dragging, ms.
pub const DEFAULT_TARGET_MS: f64 = 33.0;
/// Smallest render scale the interaction goes down to (a share of the view's side).
pub const MIN_SCALE: f32 = 0.125;
/// Fewest steps a preview marches.
pub const MIN_STEPS: u32 = 8;
/// A new ideal within this factor of the current cost share keeps the current one.
const DEAD_BAND: f64 = 1.2;
/// Share of the way to the ideal taken per measurement (log space).
const GAIN: f64 = 0.6;
/// Weight of a new measurement in the smoothed rate.
const RATE_WEIGHT: f64 = 0.5;
/// Share of the target the controller aims at: the dead band then leaves a
/// frame between about 0.75 and 1.08 times the target, under it rather than over.
const AIM: f64 = 0.9;
/// The least cost share (a 1/8 scale and 8 of 1024 steps is about 1e-4).
const MIN_COST: f64 = 1e-4;

/// What a drag frame renders: a share of the settings' render scale and a step count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quality {
    /// Multiplies the render scale (0..=1).
    pub scale: f32,
    /// Steps per ray (at most the settings' steps).
    pub steps: u32,
    /// Multiplies the shadow steps the same way as the steps.
    pub step_share: f64,
}

/// The controller's state: the smoothed rate and the current cost share.
#[derive(Clone, Debug, PartialEq)]
pub struct QualityController {
    /// Target frame time, ms.
    pub target_ms: f64,
    /// Smoothed GPU ms per pixel-step of the frames measured.
    rate: Option<f64>,
    /// Share of the full-quality frame's work a drag frame does (0..=1].
    cost: f64,
}

impl Default for QualityController {
    fn default() -> Self {
        Self::new(DEFAULT_TARGET_MS)
    }
}

impl QualityController {
    pub fn new(target_ms: f64) -> Self {
        Self { target_ms, rate: None, cost: 1.0 }
    }

    /// The current cost share.
    pub fn cost(&self) -> f64 {
        self.cost
    }

    /// Takes a measured frame: `ms` for `work` pixel-steps, when a
    /// full-quality frame is `full_work` pixel-steps. `drag`: a frame of a
    /// drag, which moves the cost share by the damped step; a still frame
    /// sets it to the ideal, so a drag starts near its target.
    pub fn observe(&mut self, ms: f64, work: f64, full_work: f64, drag: bool) {
        if !(ms > 0.0 && work > 0.0 && full_work > 0.0 && self.target_ms > 0.0) {
            return;
        }
        let rate = ms / work;
        let rate = match self.rate {
            Some(r) => r * (1.0 - RATE_WEIGHT) + rate * RATE_WEIGHT,
            None => rate,
        };
        self.rate = Some(rate);
        let ideal = ideal_cost(rate, full_work, self.target_ms);
        self.cost = if drag { next_cost(self.cost, ideal) } else { ideal };
    }

    /// What a drag frame of a view whose settings march `full_steps` renders,
    /// when the render scale is `render_scale`.
    pub fn quality(&self, render_scale: f32, full_steps: u32) -> Quality {
        split(self.cost, render_scale, full_steps)
    }
}

/// The cost share that lands a little under `target_ms` ([`AIM`]) at `rate`
/// ms per pixel-step.
pub fn ideal_cost(rate: f64, full_work: f64, target_ms: f64) -> f64 {
    (AIM * target_ms / (rate * full_work)).clamp(MIN_COST, 1.0)
}

/// One controller step from `current` toward `ideal`: none inside the dead
/// band, else part of the way (in log space).
pub fn next_cost(current: f64, ideal: f64) -> f64 {
    let ratio = ideal / current;
    if ratio < DEAD_BAND && ratio > 1.0 / DEAD_BAND {
        return current;
    }
    (current * ratio.powf(GAIN)).clamp(MIN_COST, 1.0)
}

/// Splits cost share `cost` into a scale factor and steps: the step share
/// `sqrt(cost)` (at least [`MIN_STEPS`]), the pixels the rest (the scale at
/// least [`MIN_SCALE`] of the view).
pub fn split(cost: f64, render_scale: f32, full_steps: u32) -> Quality {
    let full_steps = full_steps.max(1);
    let min_step_share = (MIN_STEPS.min(full_steps) as f64 / full_steps as f64).min(1.0);
    let step_share = cost.sqrt().clamp(min_step_share, 1.0);
    let steps = ((full_steps as f64 * step_share).round() as u32).clamp(MIN_STEPS.min(full_steps), full_steps);
    let step_share = steps as f64 / full_steps as f64;
    let min_scale = (MIN_SCALE / render_scale.max(MIN_SCALE)) as f64;
    // Pixels go with the square of the scale. Rounded to 1/64, so that a
    // small change of cost does not make a new image size.
    let scale = (cost / step_share).sqrt().clamp(min_scale, 1.0);
    let scale = ((scale * 64.0).round() / 64.0).clamp(min_scale, 1.0) as f32;
    Quality { scale, steps, step_share }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame's GPU ms on a made-up device: a fixed overhead and a cost per
    /// pixel-step.
    fn device_ms(overhead: f64, rate: f64, work: f64) -> f64 {
        overhead + rate * work
    }

    /// Runs a drag of `frames` frames whose times arrive `latency` frames late
    /// and returns each frame's ms.
    fn drag(controller: &mut QualityController, frames: usize, latency: usize, overhead: f64, rate: f64) -> Vec<f64> {
        let (pixels, steps) = (1024.0 * 720.0, 256);
        let full_work = pixels * steps as f64;
        let mut in_flight = std::collections::VecDeque::new();
        let mut times = Vec::new();
        for _ in 0..frames {
            let q = controller.quality(1.0, steps);
            let work = pixels * (q.scale as f64).powi(2) * q.steps as f64;
            let ms = device_ms(overhead, rate, work);
            times.push(ms);
            in_flight.push_back((ms, work));
            if in_flight.len() > latency {
                let (ms, work) = in_flight.pop_front().unwrap();
                controller.observe(ms, work, full_work, true);
            }
        }
        times
    }

    #[test]
    fn converges_to_the_target_and_stays() {
        // A full frame of 400 ms (lavapipe-like), 2 ms overhead, times 3 frames late.
        let rate = 400.0 / (1024.0 * 720.0 * 256.0);
        let mut c = QualityController::new(33.0);
        let times = drag(&mut c, 60, 3, 2.0, rate);
        let settled = &times[20..];
        for &ms in settled {
            assert!((ms - 33.0).abs() < 33.0 * 0.25, "{ms:.1} ms is off the 33 ms target: {times:.1?}");
        }
        // Stable: once settled the quality (and so the image size) stays put.
        let first = settled[0];
        assert!(settled.iter().all(|&ms| ms == first), "the frame time still moves: {settled:.1?}");
    }

    #[test]
    fn does_not_oscillate_with_late_noisy_times() {
        let rate = 200.0 / (1024.0 * 720.0 * 256.0);
        let mut c = QualityController::new(33.0);
        let (pixels, steps) = (1024.0 * 720.0, 256u32);
        let full_work = pixels * steps as f64;
        let mut noise = 0x2545F4914F6CDD1Du64;
        let mut costs = Vec::new();
        let mut in_flight = std::collections::VecDeque::new();
        for _ in 0..200 {
            let q = c.quality(1.0, steps);
            let work = pixels * (q.scale as f64).powi(2) * q.steps as f64;
            noise ^= noise << 13;
            noise ^= noise >> 7;
            noise ^= noise << 17;
            let jitter = 1.0 + 0.1 * ((noise % 1000) as f64 / 500.0 - 1.0);
            in_flight.push_back((device_ms(1.0, rate, work) * jitter, work));
            if in_flight.len() > 4 {
                let (ms, work) = in_flight.pop_front().unwrap();
                c.observe(ms, work, full_work, true);
            }
            costs.push(c.cost());
        }
        // After the first frames, ±10 % noise moves the cost share seldom, and
        // never back and forth in a run.
        let changes = costs[30..].windows(2).filter(|w| w[0] != w[1]).count();
        assert!(changes <= 3, "{changes} changes of cost share in 170 frames");
        let ideal = ideal_cost(rate, full_work, 33.0);
        let last = *costs.last().unwrap();
        assert!(last / ideal < 1.3 && ideal / last < 1.3, "cost share {last} vs ideal {ideal}");
    }

    #[test]
    fn a_cheap_frame_stays_at_full_quality() {
        let rate = 10.0 / (1024.0 * 720.0 * 256.0);
        let mut c = QualityController::new(33.0);
        let times = drag(&mut c, 10, 2, 0.5, rate);
        assert!(times.iter().all(|&ms| ms == times[0]));
        assert_eq!(c.quality(1.0, 256), Quality { scale: 1.0, steps: 256, step_share: 1.0 });
    }

    #[test]
    fn a_still_frame_sets_the_ideal_at_once() {
        let mut c = QualityController::new(33.0);
        let full_work = 1024.0 * 720.0 * 256.0;
        // A full frame of 132 ms: a quarter of the work lands on 33 ms (aimed at 90 % of it).
        c.observe(132.0, full_work, full_work, false);
        assert!((c.cost() - 0.25 * AIM).abs() < 1e-12);
        // Off (no target): nothing moves.
        let mut off = QualityController::new(0.0);
        off.observe(132.0, full_work, full_work, false);
        assert_eq!(off.cost(), 1.0);
    }

    #[test]
    fn split_keeps_its_floors() {
        let q = split(1e-6, 1.0, 256);
        assert_eq!(q.steps, MIN_STEPS);
        assert_eq!(q.scale, MIN_SCALE);
        // At a render scale of 1/4 the scale factor bottoms out at 1/2.
        assert_eq!(split(1e-6, 0.25, 256).scale, 0.5);
        let q = split(0.25, 1.0, 256);
        assert_eq!((q.scale, q.steps), (0.703125, 128));
        // Fewer steps than the floor: all of them.
        assert_eq!(split(0.01, 1.0, 4).steps, 4);
    }
}
