//! Volumes larger than the GPU budget (SPEC §9 `gpu_budget_mb`). Level 0 (and
//! the label volume) are cut along z into slabs, each held with an apron of
//! its neighbours' voxels in one slab texture; the coarser levels, which the
//! shadow rays and the fast mode's light volume read, stay whole in a texture
//! of their own. A frame is one pass per slab (`stages/slabs.wgsl`): pass k
//! marches exactly the samples of SPEC §3 that lie in slab k, continuing the
//! previous pass's composite, so the converged image is the in-core one up
//! to the sampler's rounding of the slab's own texture coordinates.
//!
//! The passes run front to back along z for the rays they march: one sweep
//! when the eye is beyond the box on z (every ray that meets the box goes one
//! way), two when it is within the box's z range (up for the rays going up,
//! then down for the others). Slabs outside the crop box's z range are never
//! uploaded. Each pass is its own submission: the slab texture is rewritten
//! between passes (`queue.write_texture` lands before the next submission).
//!
//! What the passes render: every stage, every mode, shading, jitter, crop
//! and clip planes, labels and gradient opacity. Stages 3-5 carry their sum
//! or composite from pass to pass; stage 2, MIP, MinIP and iso what they
//! found (MIP and MinIP colour their winner in a second sweep,
//! [`colour_sweep`]); stage 1 reads no voxel and draws in one pass. Stage 5
//! with M = 0 (its shadow rays read level 0 everywhere) and with labels (the
//! shadow rays read the label at every point) need the whole level 0 and are
//! refused with a line that says so ([`SlabLimit`]).

use crate::params::{Classification, RenderParams, Stage};

/// The axis slabs are cut along: z, where a slab is one contiguous run of
/// the volume's x-fastest voxels.
pub const AXIS: usize = 2;

/// Voxels each slab holds beyond its own on both sides: a sample at the
/// slab's plane reads the texels of its trilinear cell (1 past the plane) and
/// its gradient's central differences one voxel further (2).
pub const APRON: u32 = 2;

/// Bits of [`SlabPass::flags`] (`slab_flags` in the shader).
pub const FIRST_DRAW: u32 = 1;
/// The slab starts at the volume's first voxel: no plane before it.
pub const NO_LO: u32 = 2;
/// The slab ends at the volume's last voxel: no plane after it.
pub const NO_HI: u32 = 4;
/// MIP and MinIP's second sweep: colour the winner in the slab that holds it.
pub const COLOUR: u32 = 8;

/// How level 0 is held on the GPU when it does not fit the budget.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SlabLayout {
    /// The volume's voxels per axis.
    pub dims: [u32; 3],
    /// Voxel planes the slab texture holds along [`AXIS`] (apron included).
    pub depth: u32,
    /// The budget it was made for (messages).
    pub budget_mb: u32,
    /// GPU bytes of one voxel of level 0 (its texel and its label).
    pub voxel_bytes: u64,
    /// GPU bytes of the coarser levels.
    pub coarse_bytes: u64,
}

/// Why a frame cannot be drawn in slabs.
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
pub enum SlabLimit {
    #[error(
        "gpu_budget_mb = {budget_mb} is too small for {volume}: its coarser levels take {coarse_mb:.1} MiB and one slab of {planes} voxel planes {slab_mb:.1} MiB more"
    )]
    BudgetTooSmall { volume: String, budget_mb: u32, coarse_mb: f64, planes: u32, slab_mb: f64 },
    #[error(
        "{volume} does not fit gpu_budget_mb = {budget_mb} ({needed_mb:.1} MiB), and {what} needs all of level 0 on the GPU; raise gpu_budget_mb or shadow_mip"
    )]
    NeedsWholeVolume { volume: String, budget_mb: u32, needed_mb: f64, what: NeedsLevel0 },
    #[error(
        "{volume}: the slabs' apron of {apron} voxel planes (pre-integration at {steps} steps) leaves no room in a slab of {depth}; raise gpu_budget_mb or steps"
    )]
    ApronTooWide { volume: String, apron: u32, steps: u32, depth: u32 },
}

const MIB: f64 = 1024.0 * 1024.0;

impl SlabLayout {
    /// The layout for `budget_bytes` (`None`: the whole volume fits it, or
    /// no budget was set). `voxel_bytes` is what one level-0 voxel takes on
    /// the GPU (its texel and its label), `coarse_bytes` the coarser levels.
    pub fn for_budget(
        volume: &str,
        dims: [u32; 3],
        voxel_bytes: u64,
        coarse_bytes: u64,
        budget_mb: u32,
    ) -> Result<Option<Self>, SlabLimit> {
        if budget_mb == 0 {
            return Ok(None);
        }
        let budget = budget_mb as u64 * 1024 * 1024;
        let plane_bytes = dims[0] as u64 * dims[1] as u64 * voxel_bytes;
        let whole = plane_bytes * dims[AXIS] as u64 + coarse_bytes;
        if whole <= budget {
            return Ok(None);
        }
        let planes = budget.saturating_sub(coarse_bytes) / plane_bytes;
        let least = 2 * APRON + 1;
        if planes < least as u64 {
            return Err(SlabLimit::BudgetTooSmall {
                volume: volume.to_owned(),
                budget_mb,
                coarse_mb: coarse_bytes as f64 / MIB,
                planes: least,
                slab_mb: (plane_bytes * least as u64) as f64 / MIB,
            });
        }
        Ok(Some(Self { dims, depth: planes as u32, budget_mb, voxel_bytes, coarse_bytes }))
    }

    /// MiB of GPU memory the whole volume would take (for messages).
    pub fn whole_mib(&self) -> f64 {
        (self.dims.iter().map(|&d| d as u64).product::<u64>() * self.voxel_bytes + self.coarse_bytes) as f64 / MIB
    }
}

/// What needs the whole of level 0 on the GPU, so the slab passes cannot draw it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum NeedsLevel0 {
    /// Shadow rays read a level the slabs hold only in part.
    #[error("stage 5 with shadow_mip {shadow_mip} (below {coarse_base})")]
    ShadowsBelowCoarse { shadow_mip: u32, coarse_base: u32 },
    /// Shadow rays read the labels everywhere.
    #[error("stage 5 with labels")]
    ShadowsWithLabels,
}

/// Refuses what the slab passes cannot draw (see the module docs).
/// `coarse_base` is the first level the GPU holds whole.
pub fn check_params(params: &RenderParams, has_labels: bool, shadow_mip: u32, coarse_base: u32) -> Result<(), NeedsLevel0> {
    match params.stage {
        Stage::Shadows if shadow_mip < coarse_base => Err(NeedsLevel0::ShadowsBelowCoarse { shadow_mip, coarse_base }),
        Stage::Shadows if has_labels || params.labels.only => Err(NeedsLevel0::ShadowsWithLabels),
        _ => Ok(()),
    }
}

/// Whether `stage` picks one sample per ray (stage 2, MIP, MinIP, iso)
/// instead of summing or compositing them.
pub fn picks_one_sample(stage: Stage) -> bool {
    matches!(stage, Stage::Texture | Stage::Mip | Stage::Minip | Stage::Iso)
}

/// MIP and MinIP's second sweep: `search`'s passes backwards (the last slab
/// is still held), each colouring the winners its slab holds.
pub fn colour_sweep(search: &[SlabPass]) -> Vec<SlabPass> {
    search.iter().rev().map(|p| SlabPass { flags: (p.flags & !FIRST_DRAW) | COLOUR, ..*p }).collect()
}

/// The apron a frame needs: [`APRON`], and with pre-integration the half
/// step a segment reaches beyond its sample (a step is at most the box's
/// diagonal over `steps`).
pub fn apron_for(params: &RenderParams, dims: [u32; 3], half_extent: glam::Vec3) -> u32 {
    // How far past its sample a read reaches, in steps: half of one for a
    // pre-integrated segment, a whole one for the isosurface's bisection
    // back to the sample before the hit.
    let reach = match params.stage {
        Stage::Iso => 1.0,
        Stage::Average | Stage::Composite | Stage::Shadows if params.classification == Classification::Preintegrated => 0.5,
        _ => return APRON,
    };
    let diagonal = 2.0 * half_extent.length() as f64;
    let voxel = 2.0 * half_extent[AXIS] as f64 / dims[AXIS] as f64;
    APRON + (reach * diagonal / params.steps as f64 / voxel).ceil() as u32
}

/// One pass of a frame: the slab of voxel planes `[lo, hi)` along [`AXIS`],
/// held as planes `[origin, origin + held)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlabPass {
    pub lo: u32,
    pub hi: u32,
    pub origin: u32,
    pub held: u32,
    /// +1: the pass marches the rays going up z (direction component >= 0), -1 the others.
    pub sign: f32,
    /// [`FIRST_DRAW`], [`NO_LO`], [`NO_HI`].
    pub flags: u32,
}

/// The passes of one frame, in order: slabs of `depth - 2 apron` planes that
/// meet the planes `[keep_lo, keep_hi)` (the crop box's), swept up z when
/// the eye is below the box's top (`eye_voxel` in voxel planes along z),
/// then down when it is above its bottom.
pub fn passes(layout: &SlabLayout, apron: u32, keep: [u32; 2], eye_voxel: f64) -> Result<Vec<SlabPass>, u32> {
    let n = layout.dims[AXIS];
    let core = layout.depth.checked_sub(2 * apron).filter(|&c| c >= 1).ok_or(apron)?;
    let slabs: Vec<(u32, u32)> =
        (0..n.div_ceil(core)).map(|k| (k * core, ((k + 1) * core).min(n))).filter(|&(lo, hi)| hi > keep[0] && lo < keep[1]).collect();
    let pass = |(lo, hi): (u32, u32), sign: f32| {
        // The last slab is held down to the texture's top plane, so the
        // sampler's clamp to edge there is the volume's (the planes past
        // `held` in other slabs are never read: the apron covers every read).
        let origin = lo.saturating_sub(apron).min(n.saturating_sub(layout.depth));
        let held = layout.depth.min(n - origin);
        let mut flags = 0;
        if lo == 0 {
            flags |= NO_LO;
        }
        if hi == n {
            flags |= NO_HI;
        }
        SlabPass { lo, hi, origin, held, sign, flags }
    };
    let mut out = Vec::new();
    if eye_voxel < n as f64 {
        out.extend(slabs.iter().map(|&s| pass(s, 1.0)));
    }
    if eye_voxel > 0.0 {
        out.extend(slabs.iter().rev().map(|&s| pass(s, -1.0)));
    }
    if let Some(first) = out.first_mut() {
        first.flags |= FIRST_DRAW;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DIMS: [u32; 3] = [64, 64, 100];

    #[test]
    fn a_volume_within_the_budget_or_without_one_is_whole() {
        assert_eq!(SlabLayout::for_budget("v", DIMS, 2, 0, 0), Ok(None));
        assert_eq!(SlabLayout::for_budget("v", DIMS, 2, 1 << 20, 2), Ok(None));
    }

    #[test]
    fn the_slab_texture_takes_what_the_coarse_levels_leave() {
        // 1 MiB budget, 0.25 MiB coarse: 0.75 MiB / 8 KiB a plane = 96 planes.
        let layout = SlabLayout::for_budget("v", DIMS, 2, 1 << 18, 1).unwrap().unwrap();
        assert_eq!(layout.depth, 96);
        let err = SlabLayout::for_budget("big.nii", [4096, 4096, 100], 2, 0, 1).unwrap_err().to_string();
        assert!(err.starts_with("gpu_budget_mb = 1 is too small for big.nii"), "{err}");
    }

    #[test]
    fn the_passes_cover_every_plane_once_per_sweep_in_order() {
        let layout = SlabLayout { dims: DIMS, depth: 24, budget_mb: 1, voxel_bytes: 2, coarse_bytes: 0 };
        for eye in [-5.0, 50.0, 150.0] {
            let passes = passes(&layout, APRON, [0, 100], eye).unwrap();
            let sweeps: Vec<Vec<&SlabPass>> = [1.0, -1.0].iter().map(|&s| passes.iter().filter(|p| p.sign == s).collect()).collect();
            assert_eq!(sweeps[0].is_empty(), eye >= 100.0);
            assert_eq!(sweeps[1].is_empty(), eye <= 0.0);
            for sweep in sweeps.iter().filter(|s| !s.is_empty()) {
                let mut covered: Vec<u32> = sweep.iter().flat_map(|p| p.lo..p.hi).collect();
                if sweep[0].sign < 0.0 {
                    assert!(sweep.windows(2).all(|w| w[0].lo > w[1].lo), "down the axis");
                    covered.sort();
                }
                assert_eq!(covered, (0..100).collect::<Vec<_>>());
                for p in sweep {
                    assert!(p.held <= layout.depth && p.origin + p.held <= 100);
                    assert!(p.origin + APRON.min(p.lo) <= p.lo && (p.hi + APRON).min(100) <= p.origin + p.held, "{p:?}");
                    assert!(p.hi < 100 || (p.held == layout.depth && p.origin + p.held == 100), "the last slab fills the texture: {p:?}");
                }
            }
            assert_eq!(passes.iter().filter(|p| p.flags & FIRST_DRAW != 0).count(), 1);
            assert!(passes[0].flags & FIRST_DRAW != 0);
        }
    }

    #[test]
    fn slabs_outside_the_crop_are_never_passes_and_a_wide_apron_is_refused() {
        let layout = SlabLayout { dims: DIMS, depth: 24, budget_mb: 1, voxel_bytes: 2, coarse_bytes: 0 };
        let passes_in = passes(&layout, APRON, [30, 50], -1.0).unwrap();
        assert!(passes_in.iter().all(|p| p.hi > 30 && p.lo < 50));
        assert_eq!(passes_in.len(), 2, "{passes_in:?}");
        assert_eq!(passes(&layout, 12, [0, 100], -1.0), Err(12));
    }
}
