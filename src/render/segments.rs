//! Stage 5 split into passes. A software rasteriser may stop a shader's loops
//! after a fixed number of iterations in all: llvmpipe (and so lavapipe) ends
//! every loop once an invocation has run [`LOOP_BUDGET`] iterations, and a
//! shadow ray per sample makes that `steps x (1 + shadow_steps)`, which SPEC's
//! ranges (4096 x 1024) exceed by far. Past the budget, the raymarch runs as
//! several passes of [`SegmentPlan::samples`] primary samples each, every pass
//! continuing the previous one's composite (kept in an RGBA32F target), so the
//! picture is the one a single pass would make on any driver.

use crate::params::{Mode, RenderParams, Stage};

/// llvmpipe's `LP_MAX_TGSI_LOOP_ITERATIONS`: loop iterations per invocation,
/// all loops together.
pub const LOOP_BUDGET: u32 = 65535;

/// Loop iterations a pass may spend besides its samples: the two macrocell
/// walks (at most 512 steps each) and the loop of termination chunks.
const PASS_OVERHEAD: u32 = 2 * 512 + 64;

/// How a frame's stage 5 is split.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SegmentPlan {
    /// Primary samples per pass.
    pub samples: u32,
    /// Passes (the last may hold fewer samples).
    pub passes: u32,
}

impl SegmentPlan {
    /// The split `params` need, or `None` when one pass stays within the
    /// budget (every stage but 5, the fast mode, and stage 5 with
    /// `steps x (shadow_steps + 3)` small enough).
    pub fn of(params: &RenderParams) -> Option<Self> {
        if params.stage != Stage::Shadows || params.mode == Mode::Fast {
            return None;
        }
        // Per sample: its shadow ray, the sample loop itself, and with cell
        // skipping up to one more leap; one more for the chunk loop's share.
        let per_sample = params.shadow_steps.saturating_add(3);
        let samples = ((LOOP_BUDGET - PASS_OVERHEAD) / per_sample).max(1);
        (params.steps > samples).then(|| Self { samples, passes: params.steps.div_ceil(samples) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_frames_need_no_split() {
        assert_eq!(SegmentPlan::of(&RenderParams::default()), None);
        let big = RenderParams { stage: Stage::Shadows, steps: 4096, shadow_steps: 1024, ..RenderParams::default() };
        assert_eq!(SegmentPlan::of(&RenderParams { mode: Mode::Fast, ..big.clone() }), None, "fast mode has no shadow rays");
        assert_eq!(SegmentPlan::of(&RenderParams { stage: Stage::Composite, ..big }), None);
    }

    #[test]
    fn every_pass_stays_within_the_budget_and_the_passes_cover_every_sample() {
        for (steps, shadow_steps) in [(4096, 1024), (4096, 1), (600, 120), (512, 128), (1, 1024), (4096, 16)] {
            let params = RenderParams { stage: Stage::Shadows, steps, shadow_steps, ..RenderParams::default() };
            let one_pass = steps * (shadow_steps + 3) + PASS_OVERHEAD;
            match SegmentPlan::of(&params) {
                None => assert!(one_pass <= LOOP_BUDGET, "{steps} x {shadow_steps} needs a split"),
                Some(plan) => {
                    assert!(plan.samples * (shadow_steps + 3) + PASS_OVERHEAD <= LOOP_BUDGET, "{plan:?}");
                    assert!(plan.samples * plan.passes >= steps && plan.samples * (plan.passes - 1) < steps, "{plan:?} for {steps}");
                }
            }
        }
    }
}
