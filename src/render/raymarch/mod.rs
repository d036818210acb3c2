//! The raymarch pass: its pipelines (from `shaders/raymarch.wgsl` and the
//! modules it includes under `shaders/raymarch/`, joined by
//! [`super::shader_lib`]: the frame and the fast mode's light-volume compute)
//! and the per-view uniforms, light volume and bind groups.
//!
//! `shader.rs` holds the source and its checks, [`slots`] the bindings'
//! table, `pipeline.rs` the pipelines and their cache, `bindings.rs` a view's
//! bind group and what it binds (`transfer.rs` the TF's table and grids,
//! `textures.rs` the light volume, light reach and gradient volume), and
//! `pass.rs` the recording of the draws.

mod accumulation;
mod bindings;
mod pass;
mod pipeline;
mod shader;
mod textures;
mod transfer;

/// The bindings' table, one level up so that the shader library can read it.
pub use super::slots;
pub use bindings::RaymarchBindings;
pub use pipeline::{RaymarchPipeline, VariantKey};
pub use shader::{BuiltinShader, SHADER_ENTRY, SHADER_PATH, SHADER_SOURCE, validate_raymarch_wgsl, validate_wgsl};
pub use transfer::{classification_table, transfer_table};
