//! Ranges shared by validation, the UI sliders and docs (the parameter
//! registry names them for each key).

pub const STEPS: std::ops::RangeInclusive<u32> = 1..=4096;
pub const SHADOW_STEPS: std::ops::RangeInclusive<u32> = 1..=1024;
pub const PITCH_DEG: std::ops::RangeInclusive<f32> = -89.0..=89.0;
/// Largest accepted `shadow_mip` (project bound: 16 levels is a 32768^3
/// volume; clamping to the volume's last level happens where it is used).
pub const SHADOW_MIP_MAX: u32 = 15;
/// Largest accepted `density` (project bound: keeps `C * A * s` finite in f32).
pub const DENSITY_MAX: f32 = 1e6;
/// Largest accepted `time` (project bound: far past any 4D file's frames).
pub const TIME_MAX: u32 = 1 << 20;
/// Largest accepted `gpu_budget_mb` and `ram_budget_mb` (project bound: 1 PiB).
pub const BUDGET_MB_MAX: u32 = 1 << 30;
/// Largest accepted `gamma` (project bound).
pub const GAMMA_MAX: f32 = 100.0;
/// Largest accepted lighting coefficient (project bound: keeps lit colours finite).
pub const LIGHTING_MAX: f32 = 1e3;
