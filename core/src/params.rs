//! Every parameter of a frame (SPEC §3, §4): the one model behind presets, the
//! CLI, the workbench and both renderers. Nothing else keeps its own copy.

use glam::Vec3;

pub use crate::camera::Camera;
use crate::cut::{ClipPlane, Crop, Labels};
pub use crate::limits;
pub use crate::transfer::Transfer;

/// The five course stages (SPEC §3) and the three beyond it (SPEC §7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    Box,
    Texture,
    Average,
    Composite,
    Shadows,
    /// Maximum intensity projection.
    Mip,
    /// Minimum intensity projection.
    Minip,
    /// First hit of `iso_value`, refined by bisection, Blinn-Phong lit.
    Iso,
}

impl Stage {
    pub const ALL: [Stage; 8] =
        [Stage::Box, Stage::Texture, Stage::Average, Stage::Composite, Stage::Shadows, Stage::Mip, Stage::Minip, Stage::Iso];
    /// The five stages of the course.
    pub const COURSE: [Stage; 5] = [Stage::Box, Stage::Texture, Stage::Average, Stage::Composite, Stage::Shadows];

    /// The preset/CLI names, in the order of [`Stage::ALL`].
    pub const NAMES: [&'static str; 8] = ["box", "texture", "average", "composite", "shadows", "mip", "minip", "iso"];

    /// The preset/CLI name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// 1-based stage number (1-5 the course, 6-8 SPEC §7; the workbench's keys).
    pub fn number(self) -> u32 {
        self as u32 + 1
    }

    pub fn from_name(name: &str) -> Option<Stage> {
        Stage::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The course's title for the stage, for the UI.
    pub fn title(self) -> &'static str {
        match self {
            Stage::Box => "Ray-box intersection",
            Stage::Texture => "3D texture lookup",
            Stage::Average => "Sum along the ray",
            Stage::Composite => "Front-to-back compositing",
            Stage::Shadows => "Shadow rays",
            Stage::Mip => "Maximum intensity projection",
            Stage::Minip => "Minimum intensity projection",
            Stage::Iso => "Isosurface",
        }
    }

    /// Whether the stage composites samples front to back (and so may be shaded, SPEC §7).
    pub fn composites(self) -> bool {
        matches!(self, Stage::Composite | Stage::Shadows)
    }

    /// Whether the stage lights its samples with Blinn-Phong for these params.
    pub fn lit(self, shading: bool) -> bool {
        self == Stage::Iso || (shading && self.composites())
    }
}

/// How the raymarch is allowed to compute the image (SPEC §4 `mode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mode {
    /// The literal loops of SPEC §3.
    Naive,
    /// The same image as naive; lossless skipping allowed.
    Faithful,
    /// Approximations with a stated PSNR against naive.
    Fast,
}

impl Mode {
    pub const ALL: [Mode; 3] = [Mode::Naive, Mode::Faithful, Mode::Fast];
    /// The preset names, in the order of [`Mode::ALL`].
    pub const NAMES: [&'static str; 3] = ["naive", "faithful", "fast"];

    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    pub fn from_name(name: &str) -> Option<Mode> {
        Mode::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// Empty-space skipping of the faithful and fast modes (lossless either way).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Skipping {
    /// March every sample.
    Off,
    /// Skip the empty stretch at both ends of the ray (a macrocell walk finds it).
    Range,
    /// Look up each sample's macrocell and skip samples in empty cells.
    Cells,
    /// Both: the range first, then per-sample lookups inside it.
    Both,
}

impl Skipping {
    pub const ALL: [Skipping; 4] = [Skipping::Off, Skipping::Range, Skipping::Cells, Skipping::Both];
    /// The preset names, in the order of [`Skipping::ALL`].
    pub const NAMES: [&'static str; 4] = ["off", "range", "cells", "both"];

    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    pub fn from_name(name: &str) -> Option<Skipping> {
        Skipping::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// SPEC §9 `classification`: how samples of stages 3-5 meet the TF.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Classification {
    /// The TF at each sample (SPEC §3-§8).
    #[default]
    Post,
    /// The TF's integral along the segment around each sample ([`crate::preintegration`]).
    Preintegrated,
}

impl Classification {
    pub const ALL: [Classification; 2] = [Classification::Post, Classification::Preintegrated];
    pub const NAMES: [&'static str; 2] = ["post", "preintegrated"];

    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

/// SPEC §9 `lod`: which level primary samples read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Lod {
    /// Level 0 everywhere (shadows level M), as SPEC §3.
    #[default]
    Exact,
    /// A level whose voxel covers about one pixel (not built yet: renders as `Exact`, with a warning).
    Auto,
}

impl Lod {
    pub const ALL: [Lod; 2] = [Lod::Exact, Lod::Auto];
    pub const NAMES: [&'static str; 2] = ["exact", "auto"];

    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

/// The project's acceleration keys (not in SPEC; documented in the README).
#[derive(Clone, Debug, PartialEq)]
pub struct Accel {
    /// Offset each ray's samples by a per-pixel hash in [0, 1) of a step instead
    /// of 0.5 (against wood-grain banding); any mode. `jitter` in presets.
    pub jitter: bool,
    /// Seed of the jitter hash, so pictures stay reproducible. `jitter_seed`.
    pub jitter_seed: u32,
    /// Stop a ray once its opacity reaches `termination_threshold` (approximate;
    /// faithful and fast modes). `early_termination`.
    pub early_termination: bool,
    /// `termination_threshold`, in (0, 1].
    pub termination_threshold: f32,
    /// `skipping`: empty-space skipping of faithful and fast.
    pub skipping: Skipping,
    /// `macrocell_size`: voxels per macrocell edge, one of 4, 8, 16, 32.
    pub macrocell_size: u32,
    /// `light_volume_size`: cells per axis of fast mode's light volume, 8..=512.
    pub light_volume_size: u32,
    /// Not a preset key: which frame of an accumulation this is. Frame k
    /// moves every pixel's jitter offset by `k` golden-ratio steps (mod 1), so
    /// the frames of one pixel spread evenly over its step (SPEC §9 `accumulate`).
    pub jitter_frame: u32,
}

impl Default for Accel {
    fn default() -> Self {
        Self {
            jitter: false,
            jitter_seed: 0,
            early_termination: false,
            termination_threshold: 0.99,
            skipping: Skipping::Range,
            macrocell_size: 4,
            light_volume_size: 64,
            jitter_frame: 0,
        }
    }
}

/// Blinn-Phong coefficients (SPEC §7 `[lighting]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Lighting {
    /// >= 0.
    pub ambient: f32,
    /// >= 0.
    pub diffuse: f32,
    /// >= 0.
    pub specular: f32,
    /// >= 1.
    pub shininess: f32,
}

impl Default for Lighting {
    fn default() -> Self {
        Self { ambient: 0.2, diffuse: 0.8, specular: 0.3, shininess: 32.0 }
    }
}

/// All parameters of one frame; also the preset model (SPEC §4).
#[derive(Clone, Debug, PartialEq)]
pub struct RenderParams {
    pub stage: Stage,
    pub mode: Mode,
    /// C, >= 0.
    pub density: f32,
    /// N, 1..=4096.
    pub steps: u32,
    /// S, 1..=1024.
    pub shadow_steps: u32,
    /// M; clamped to the volume's last mip level where it is used.
    pub shadow_mip: u32,
    /// Project key `shadow_mip_auto`: pick M from the volume's size instead
    /// (see [`RenderParams::effective_shadow_mip`]).
    pub shadow_mip_auto: bool,
    /// Towards the light, any non-zero length.
    pub light_dir: Vec3,
    /// > 0.
    pub gamma: f32,
    /// Display-space RGB, each in [0, 1].
    pub background: Vec3,
    pub camera: Camera,
    /// Optional volume: a path relative to the preset file, or `builtin:house<N>`.
    pub volume: Option<String>,
    /// Optional one-line description shown in the UI.
    pub description: Option<String>,
    /// Project keys: jitter, early termination, skipping, light volume.
    pub accel: Accel,
    /// SPEC §7: Blinn-Phong shading of composite and shadows.
    pub shading: bool,
    /// SPEC §7: the iso stage's value in data units (RGBA: alpha); `None`: the
    /// middle of the TF range (RGBA volumes: 0.5).
    pub iso_value: Option<f32>,
    /// SPEC §7 `[lighting]`.
    pub lighting: Lighting,
    /// SPEC §6 `[transfer]` (ignored for RGBA volumes).
    pub transfer: Transfer,
    /// SPEC §8 `time`: the frame of a 4D volume (past the last: the last).
    pub time: u32,
    /// SPEC §8 `label_volume`: a path relative to the preset file.
    pub label_volume: Option<String>,
    /// SPEC §8 `[crop]`.
    pub crop: Crop,
    /// SPEC §8 `[[clip]]`, at most [`crate::cut::MAX_CLIP_PLANES`].
    pub clip: Vec<ClipPlane>,
    /// SPEC §8 `[labels]`.
    pub labels: Labels,
    /// SPEC §9 `classification`.
    pub classification: Classification,
    /// SPEC §9 `accumulate`: frames the CLI averages in linear light, 1..=1024.
    pub accumulate: u32,
    /// SPEC §9 `lod`.
    pub lod: Lod,
    /// SPEC §9 `gpu_budget_mb`: GPU memory for volume data in MiB; 0 = no
    /// limit but the adapter's (the volume goes to the GPU whole when it can).
    pub gpu_budget_mb: u32,
    /// SPEC §9 `ram_budget_mb`: RAM for cached volume data in MiB; 0 = chosen from the machine.
    pub ram_budget_mb: u32,
}

impl Default for RenderParams {
    fn default() -> Self {
        Self {
            stage: Stage::Shadows,
            mode: Mode::Faithful,
            density: 16.0,
            steps: 64,
            shadow_steps: 16,
            shadow_mip: 4,
            shadow_mip_auto: false,
            light_dir: Vec3::new(0.70710677, 0.70710677, 0.0),
            gamma: 2.2,
            background: Vec3::new(0.8, 0.8, 1.0),
            camera: Camera::default(),
            volume: None,
            description: None,
            accel: Accel::default(),
            shading: false,
            iso_value: None,
            lighting: Lighting::default(),
            transfer: Transfer::default(),
            time: 0,
            label_volume: None,
            crop: Crop::default(),
            clip: Vec::new(),
            labels: Labels::default(),
            classification: Classification::Post,
            accumulate: 1,
            lod: Lod::Exact,
            gpu_budget_mb: 0,
            ram_budget_mb: 0,
        }
    }
}

impl RenderParams {
    /// Levels above the coarsest that `shadow_mip_auto` reads: 16 texels along
    /// the longest axis of a power-of-two volume (16^3 of the course's 256^3,
    /// as it intends), 16-31 otherwise.
    pub const AUTO_SHADOW_LEVELS_ABOVE_COARSEST: u32 = 4;

    /// The unit light direction the shaders and the reference use, normalized in
    /// f64 so that lengths past the f32 range still give a unit vector.
    pub fn unit_light_dir(&self) -> glam::Vec3 {
        self.light_dir.as_dvec3().normalize().as_vec3()
    }

    /// The shadow mip level actually used for a volume with `level_count`
    /// levels: `shadow_mip` clamped to the last level, or with
    /// `shadow_mip_auto` the level four above the coarsest (`level_count - 5`,
    /// at least 0).
    pub fn effective_shadow_mip(&self, level_count: u32) -> u32 {
        let last = level_count.saturating_sub(1);
        if self.shadow_mip_auto { last.saturating_sub(Self::AUTO_SHADOW_LEVELS_ABOVE_COARSEST) } else { self.shadow_mip.min(last) }
    }

    /// The iso stage's value for a volume (`data_range` is `None` for RGBA,
    /// whose f is alpha in [0, 1]).
    pub fn effective_iso_value(&self, data_range: Option<[f32; 2]>) -> f32 {
        match (self.iso_value, data_range) {
            (Some(v), _) => v,
            (None, None) => 0.5,
            (None, Some(r)) => {
                let [lo, hi] = self.transfer.effective_range(r);
                0.5 * (lo + hi)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flat_volume_sits_at_x_0_even_above_2_to_the_24() {
        let t = Transfer::default();
        for v in [3.5f32, 3e8, -2e9, 1e17] {
            let [lo, hi] = t.effective_range([v, v]);
            assert!(lo == v && hi > lo, "{v}: [{lo}, {hi}]");
            assert_eq!(Transfer::position([lo, hi], v), 0.0, "{v}");
        }
        assert_eq!(t.effective_range([3.5, 3.5]), [3.5, 4.5]);
    }

    #[test]
    fn auto_shadow_mip_reads_the_level_four_above_the_coarsest() {
        let auto = RenderParams { shadow_mip: 0, shadow_mip_auto: true, ..RenderParams::default() };
        // 256^3: 9 levels, level 4 is 16^3 (the course's choice); 64^3: level 2 is 16^3.
        assert_eq!(auto.effective_shadow_mip(9), 4);
        assert_eq!(auto.effective_shadow_mip(7), 2);
        assert_eq!(auto.effective_shadow_mip(3), 0, "small volumes read level 0");
        let fixed = RenderParams { shadow_mip: 6, ..RenderParams::default() };
        assert_eq!(fixed.effective_shadow_mip(9), 6);
        assert_eq!(fixed.effective_shadow_mip(5), 4, "clamped to the last level");
    }
}
