//! volwb's GPU-free core: everything that one picture is made from, except the GPU.
//!
//! - [`volume`]: volumes, their file formats, the mip chain and the skipping grids;
//! - [`params`], [`registry`], [`preset`]: the one parameter model behind presets,
//!   the CLI and the workbench, the SPEC §9 key table, and the preset files;
//! - [`camera`], [`transfer`], [`cut`], [`preintegration`]: SPEC's camera, §6's
//!   transfer function, §8's kept region and labels, and the pre-integrated
//!   classification; [`limits`]: the ranges every key is checked against;
//! - [`reference`], [`accumulate`], [`inspect`]: the CPU reference renderer written
//!   from SPEC, frame accumulation, and the ray inspector's per-sample records;
//! - [`metrics`], [`first_image`]: image comparison and the workbench's starting
//!   parameters for a scan;
//! - [`blue_noise`]: the void-and-cluster mask that jittered samples read;
//! - [`atomic_file`], [`files`], [`text`]: saves that never leave half a file, the
//!   process's private folders, and one-line error text.
//!
//! The `volwb` crate (renderer, workbench, CLI) builds on it, and so does the fuzz
//! crate, without wgpu or egui.

pub mod accumulate;
pub mod atomic_file;
pub mod blue_noise;
pub mod camera;
pub mod cut;
pub mod files;
pub mod first_image;
pub mod inspect;
pub mod limits;
pub mod metrics;
pub mod params;
pub mod preintegration;
pub mod preset;
pub mod reference;
pub mod registry;
pub mod text;
pub mod transfer;
pub mod volume;

/// A file of the repository (`data/...`, `presets/...`), for the unit tests: the
/// workspace root is this crate's parent.
#[cfg(test)]
pub(crate) fn repo_path(rel: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("core/ has a parent").join(rel)
}
