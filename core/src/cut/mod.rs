//! SPEC §8: cutting into a volume and marking its parts. The parameters
//! ([`Crop`], [`ClipPlane`], [`Labels`]) are preset keys; [`region`] turns the
//! crop box and clip planes into the ray intervals every renderer samples,
//! and [`labels`] holds a label volume and the per-label factors and colours.
//! GPU-free: the CPU reference, the CLI and the shader's uniforms all read it.

pub mod labels;
pub mod region;

use glam::Vec3;

/// Most clip planes a preset may hold (SPEC §8).
pub const MAX_CLIP_PLANES: usize = 6;

/// SPEC §8 `[crop]`: the kept box in texture coordinates, `0 <= min < max <= 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crop {
    pub min: Vec3,
    pub max: Vec3,
}

impl Default for Crop {
    fn default() -> Self {
        Self { min: Vec3::ZERO, max: Vec3::ONE }
    }
}

impl Crop {
    /// Whether the box keeps the whole volume.
    pub fn is_whole(&self) -> bool {
        *self == Self::default()
    }

    /// Why `min` and `max` are not a crop box, if they are not.
    pub fn problem(min: Vec3, max: Vec3) -> Option<&'static str> {
        let (lo, hi) = (min.to_array(), max.to_array());
        if lo.iter().chain(hi.iter()).any(|c| !(0.0..=1.0).contains(c)) {
            return Some("each component in [0, 1]");
        }
        if (0..3).any(|a| lo[a] >= hi[a]) {
            return Some("min < max on every axis");
        }
        None
    }
}

/// SPEC §8 `[[clip]]`: keeps the world points with `n . p <= offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipPlane {
    /// Any finite non-zero length; normalised in f64 where it is used.
    pub normal: Vec3,
    /// World units.
    pub offset: f32,
}

/// SPEC §8 `[labels]`: how a label volume marks the image.
#[derive(Clone, Debug, PartialEq)]
pub struct Labels {
    /// How much of a labelled sample's colour is the label's, in [0, 1].
    pub mix: f32,
    /// Label 0 (no label) is invisible.
    pub only: bool,
    /// Labels (>= 1) whose samples are invisible.
    pub hidden: Vec<u32>,
    /// `[label, r, g, b]` colours (linear) in place of the palette's.
    pub colors: Vec<(u32, [f32; 3])>,
    /// `[label, factor]`: a label's opacity factor (default 1).
    pub opacity: Vec<(u32, f32)>,
    /// `[label, name]` (beyond SPEC): names the workbench shows.
    pub names: Vec<(u32, String)>,
}

impl Default for Labels {
    fn default() -> Self {
        Self { mix: 1.0, only: false, hidden: Vec::new(), colors: Vec::new(), opacity: Vec::new(), names: Vec::new() }
    }
}
