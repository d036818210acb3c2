//! The CPU-built grids the faithful and fast modes skip with: level 0's
//! macrocell grids (every size in [`CELL_SIZES`]) and each level's light-reach
//! occupancy. Built once per volume, off the UI thread in the workbench.

use std::time::Instant;

use super::Volume;
use super::light_reach::ReachOccupancy;
use super::macrocells::{CELL_SIZES, MacrocellGrid};
use super::mips::MipChain;

#[derive(Clone)]
pub struct SkipGrids {
    /// Level 0's macrocell grids, one per size in [`CELL_SIZES`].
    pub macrocells: Vec<MacrocellGrid>,
    /// The light-reach occupancy of every level, level 0 first.
    pub shadow: Vec<ReachOccupancy>,
    /// CPU time the build took.
    pub build_ms: f64,
}

impl SkipGrids {
    pub fn build(volume: &Volume, mips: &MipChain) -> Self {
        let start = Instant::now();
        let macrocells = MacrocellGrid::build_all(mips.level(volume, 0));
        debug_assert_eq!(macrocells.len(), CELL_SIZES.len());
        let extent = 2.0 * volume.box_half_extent();
        let shadow = (0..mips.level_count()).map(|k| ReachOccupancy::build(mips.level(volume, k), volume.dims, extent)).collect();
        Self { macrocells, shadow, build_ms: start.elapsed().as_secs_f64() * 1e3 }
    }
}
