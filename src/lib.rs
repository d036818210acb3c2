//! volwb: a GPU volume-raymarching tuning workbench.
//!
//! The renderers (WGSL in `shaders/raymarch.wgsl`, the CPU [`reference`]) follow
//! `SPEC.md`; [`params::RenderParams`] is the one parameter model behind presets,
//! the CLI and the workbench.

pub mod accumulate;
pub mod app;
pub mod atomic_file;
pub mod bench;
pub mod camera;
pub mod cli;
pub mod cut;
pub mod files;
pub mod first_image;
pub mod inspect;
pub mod metrics;
pub mod params;
pub mod preintegration;
pub mod preset;
pub mod progress_bar;
pub mod reference;
pub mod registry;
pub mod render;
pub mod text;
pub mod volume;

/// The sweep's first home: `volwb::converge` is [`bench::converge`].
pub use bench::converge;
