//! A volume ready for the GPU: the volume, its mip chain and what the
//! faithful and fast modes skip with. One function builds it
//! ([`PreparedVolume::new`]), and the workbench's loader thread, the
//! offscreen renderer and the CLI all call it, so every renderer of a volume
//! sees the same levels and grids.

use std::time::Instant;

use super::Volume;
use super::f_ranges::RangeGrid;
use super::mips::MipChain;
use super::scalar_skip::ScalarRanges;
use super::skip_grids::SkipGrids;

/// What the faithful mode of the course's stages skips with.
#[derive(Clone)]
pub enum SkipKind {
    /// An RGBA volume's fixed grids.
    Rgba(SkipGrids),
    /// A scalar volume's per-cell value ranges; each transfer function turns
    /// them into grids ([`ScalarRanges::grids`]).
    Scalar(ScalarRanges),
}

/// The skipping data of a volume.
#[derive(Clone)]
pub struct SkipData {
    pub kind: SkipKind,
    /// The ranges of f per macrocell, one grid per cell size, for the
    /// stages of SPEC §7 ([`crate::volume::f_ranges`]).
    pub f_ranges: Vec<RangeGrid>,
    /// CPU time the build took.
    pub build_ms: f64,
}

impl SkipData {
    /// Builds what `volume` skips with (70-80 ms of CPU at 256^3: callers with
    /// a UI run it off the UI thread).
    pub fn build(volume: &Volume, mips: &MipChain) -> Self {
        let start = Instant::now();
        let f_ranges = RangeGrid::build_all(mips.level(volume, 0));
        let kind = if volume.is_scalar() {
            SkipKind::Scalar(ScalarRanges::build(volume, mips, &f_ranges[0]))
        } else {
            SkipKind::Rgba(SkipGrids::build(volume, mips))
        };
        Self { kind, f_ranges, build_ms: start.elapsed().as_secs_f64() * 1e3 }
    }
}

/// A volume with its mip chain and skipping data (a clone uploads again
/// without loading again: the leak tests switch volumes that way).
#[derive(Clone)]
pub struct PreparedVolume {
    pub volume: Volume,
    pub mips: MipChain,
    pub skip: SkipData,
}

impl PreparedVolume {
    pub fn new(volume: Volume) -> Self {
        super::progress::begin("building the mip chain", 0);
        let mips = MipChain::build(&volume);
        super::progress::begin("scanning the macrocells", 0);
        let skip = SkipData::build(&volume, &mips);
        Self { volume, mips, skip }
    }
}
