//! What the Volume section owns: the volume on the GPU (as it was opened),
//! its CPU copy for the inspector, slices and background work, the load in
//! progress and the last load's error, the recent volumes and the typed path.
//! The app's loading logic ([`crate::app::WorkbenchApp::open_volume`],
//! [`crate::app::WorkbenchApp::finish_load`]) fills it.
//!
//! Loading off the UI thread is [`loader`], starting a load and showing it
//! [`open`], a large volume's coarse preview [`preview`], the recent list [`recent`], the typed path [`path_field`] and
//! the DICOM series picker [`series`].

pub mod loader;
pub mod open;
pub mod panel;
pub mod path_field;
pub mod preview;
pub mod recent;
pub mod series;

use std::sync::Arc;

use crate::app::volumes::loader::VolumeLoader;
use crate::app::volumes::path_field::PathField;
use crate::app::volumes::recent::RecentVolumes;

/// What is known about the volume on the GPU, for the volume panel.
#[derive(Clone, Debug)]
pub struct VolumeInfo {
    pub source: String,
    pub dims: [u32; 3],
    pub bytes: usize,
    pub level_dims: Vec<[u32; 3]>,
    pub load_seconds: f64,
}

impl VolumeInfo {
    /// What the Volume section shows of `volume`, loaded in `load_seconds`.
    pub fn of(volume: &crate::volume::Volume, mips: &crate::volume::mips::MipChain, load_seconds: f64) -> Self {
        Self {
            source: volume.source.clone(),
            dims: volume.dims,
            bytes: volume.size_bytes(),
            level_dims: (0..mips.level_count()).map(|k| mips.level(volume, k).dims).collect(),
            load_seconds,
        }
    }
}

/// The volume on the GPU, kept on the CPU too for the ray inspector and the
/// slice viewer; `generation` changes with every successful load.
pub struct CpuVolume {
    pub volume: crate::volume::Volume,
    pub mips: crate::volume::mips::MipChain,
    /// What the faithful modes skip with (kept so that attaching a label
    /// volume uploads again without building it again).
    pub skip: crate::volume::prepared::SkipData,
    /// SPEC §8: the frame of a 4D volume that `volume.data` holds (0 for 3D).
    pub frame: u32,
    pub generation: u64,
}

pub struct VolumeState {
    /// The spec of the volume on the GPU (as it was opened).
    pub spec: Option<String>,
    /// What is known about it.
    pub info: Option<VolumeInfo>,
    /// The same volume on the CPU (shared with background work).
    pub cpu: Option<Arc<CpuVolume>>,
    /// The last load's error (the volume before it stays).
    pub load_error: Option<String>,
    /// The error of a start-up load that fell back to
    /// [`crate::app::DEFAULT_VOLUME`]; it stays shown once the fallback arrives.
    pub(in crate::app) fallback_error: Option<String>,
    pub loader: VolumeLoader,
    pub recent: RecentVolumes,
    /// The typed path of the Volume section.
    pub path_field: PathField,
    /// The series of the shown DICOM volume's folder, for the picker.
    pub series: series::SeriesPicker,
    /// The coarse preview shown while a large volume loads (what `cpu`,
    /// `info` and the GPU hold then), with what it replaced.
    pub preview: Option<preview::PreviewShown>,
    /// When the start-up load's images were painted.
    pub first_images: preview::FirstImages,
}

impl VolumeState {
    /// The volume's mip levels (1 without a volume).
    pub fn level_count(&self) -> u32 {
        self.info.as_ref().map_or(1, |v| v.level_dims.len() as u32)
    }

    /// Nothing loaded yet; the recent list kept in the user's config folder
    /// when `persist_recent`.
    pub fn new(persist_recent: bool) -> Self {
        Self {
            spec: None,
            info: None,
            cpu: None,
            load_error: None,
            fallback_error: None,
            loader: VolumeLoader::default(),
            recent: if persist_recent { RecentVolumes::for_user() } else { RecentVolumes::in_memory() },
            path_field: PathField::default(),
            series: series::SeriesPicker::default(),
            preview: None,
            first_images: preview::FirstImages::default(),
        }
    }
}
