//! volwb: a GPU volume-raymarching tuning workbench.
//!
//! The renderers (WGSL in `shaders/raymarch.wgsl`, the CPU [`reference`]) follow
//! `SPEC.md`; [`params::RenderParams`] is the one parameter model behind presets,
//! the CLI and the workbench.

// The GPU-free core, under the paths the rest of the crate has always used.
pub use volwb_core::{
    accumulate, atomic_file, blue_noise, camera, cut, files, first_image, inspect, limits, metrics, params, preintegration, preset,
    reference, registry, text, transfer, volume,
};

pub mod app;
pub mod bench;
pub mod cli;
pub mod progress_bar;
pub mod render;

/// The sweep's first home: `volwb::converge` is [`bench::converge`].
pub use bench::converge;
