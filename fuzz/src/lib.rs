//! volwb's readers for the fuzz targets, without its GPU and UI crates: the files are the
//! project's own (`params.rs`, `registry.rs`, `preset.rs`, `atomic_file.rs`, `volume/mod.rs`, `volume/load.rs`,
//! `volume/house.rs`, `volume/mips.rs`, `volume/macrocells.rs` and `volume/formats/` are symbolic
//! links into `../src`), so what is fuzzed is exactly what `volume::load::load_file`,
//! `preset::from_toml_str` and `preset::apply_set` run. The volume modules the readers do not
//! use (`f_ranges`, `histogram`, `light_reach`, `prepared`, `scalar_skip`, `skip_grids`, `slices`) are empty
//! here. Building all of volwb (wgpu, eframe, naga) with coverage instrumentation takes far longer
//! than the fuzzing itself on a small machine.
#![allow(dead_code, unused_imports, clippy::all)]

pub mod atomic_file;
pub mod params;
pub mod preset;
pub mod registry;
pub mod volume;
