//! The raymarch shader's binding slots, named after its WGSL globals
//! (`shaders/raymarch/prelude.wgsl`); tests/shader.rs checks them against the
//! shader's reflection.

/// The frame's (and the light volume's) bind group.
pub const GROUP_MAIN: u32 = 0;
/// A split stage 5's composite so far ([`PREVIOUS`]).
pub const GROUP_ACCUMULATION: u32 = 1;

/// `u`, the uniforms.
pub const UNIFORMS: u32 = 0;
pub const VOLUME_TEXTURE: u32 = 1;
pub const VOLUME_SAMPLER: u32 = 2;
pub const MACROCELLS: u32 = 3;
pub const LIGHT_VOLUME: u32 = 4;
/// `cs_light_volume`'s storage target.
pub const LIGHT_VOLUME_OUT: u32 = 5;
pub const VOLUME_LEVEL0: u32 = 6;
pub const LIGHT_REACH: u32 = 7;
pub const TF_TABLE: u32 = 8;
pub const F_RANGES: u32 = 9;
/// SPEC §8: the label volume.
pub const LABELS: u32 = 10;
/// `cs_gradient_volume`'s storage target.
pub const GRADIENT_OUT: u32 = 11;
/// SPEC §8: half the central differences per texel (gradient opacity).
pub const GRADIENT_VOLUME: u32 = 12;
/// In [`GROUP_ACCUMULATION`].
pub const PREVIOUS: u32 = 0;

/// (WGSL global, group, binding) of every binding of the shader.
pub const BY_GLOBAL: [(&str, u32, u32); 14] = [
    ("u", GROUP_MAIN, UNIFORMS),
    ("volume_texture", GROUP_MAIN, VOLUME_TEXTURE),
    ("volume_sampler", GROUP_MAIN, VOLUME_SAMPLER),
    ("macrocells", GROUP_MAIN, MACROCELLS),
    ("light_volume", GROUP_MAIN, LIGHT_VOLUME),
    ("light_volume_out", GROUP_MAIN, LIGHT_VOLUME_OUT),
    ("volume_level0", GROUP_MAIN, VOLUME_LEVEL0),
    ("light_reach", GROUP_MAIN, LIGHT_REACH),
    ("tf_table", GROUP_MAIN, TF_TABLE),
    ("f_ranges", GROUP_MAIN, F_RANGES),
    ("labels", GROUP_MAIN, LABELS),
    ("gradient_out", GROUP_MAIN, GRADIENT_OUT),
    ("gradient_volume", GROUP_MAIN, GRADIENT_VOLUME),
    ("previous", GROUP_ACCUMULATION, PREVIOUS),
];
