//! Every parameter of a frame (SPEC §3, §4): the one model behind presets, the
//! CLI, the workbench and both renderers. Nothing else keeps its own copy.

use glam::Vec3;

/// The five course stages (SPEC §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    Box,
    Texture,
    Average,
    Composite,
    Shadows,
}

impl Stage {
    pub const ALL: [Stage; 5] = [Stage::Box, Stage::Texture, Stage::Average, Stage::Composite, Stage::Shadows];

    /// The preset/CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Box => "box",
            Stage::Texture => "texture",
            Stage::Average => "average",
            Stage::Composite => "composite",
            Stage::Shadows => "shadows",
        }
    }

    /// 1-based course stage number.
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
        }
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

    pub fn name(self) -> &'static str {
        match self {
            Mode::Naive => "naive",
            Mode::Faithful => "faithful",
            Mode::Fast => "fast",
        }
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

    pub fn name(self) -> &'static str {
        match self {
            Skipping::Off => "off",
            Skipping::Range => "range",
            Skipping::Cells => "cells",
            Skipping::Both => "both",
        }
    }

    pub fn from_name(name: &str) -> Option<Skipping> {
        Skipping::ALL.into_iter().find(|s| s.name() == name)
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
        }
    }
}

/// The orbit camera of SPEC §2.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub yaw_deg: f32,
    /// Clamped to [-89, 89] where it is used (SPEC §2), not rejected.
    pub pitch_deg: f32,
    /// > 0.
    pub distance: f32,
    /// In (0, 180).
    pub fov_y_deg: f32,
    pub target: Vec3,
}

impl Default for Camera {
    fn default() -> Self {
        Self { yaw_deg: 0.0, pitch_deg: 0.0, distance: 3.0, fov_y_deg: 90.0, target: Vec3::ZERO }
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
            light_dir: Vec3::new(0.70710677, 0.70710677, 0.0),
            gamma: 2.2,
            background: Vec3::new(0.8, 0.8, 1.0),
            camera: Camera::default(),
            volume: None,
            description: None,
            accel: Accel::default(),
        }
    }
}

/// Ranges shared by validation, the UI sliders and docs.
pub mod limits {
    pub const STEPS: std::ops::RangeInclusive<u32> = 1..=4096;
    pub const SHADOW_STEPS: std::ops::RangeInclusive<u32> = 1..=1024;
    pub const PITCH_DEG: std::ops::RangeInclusive<f32> = -89.0..=89.0;
}

impl RenderParams {
    /// The shadow mip level actually used for a volume with `level_count` levels.
    pub fn effective_shadow_mip(&self, level_count: u32) -> u32 {
        self.shadow_mip.min(level_count.saturating_sub(1))
    }
}
