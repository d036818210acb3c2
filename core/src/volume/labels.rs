//! Label volumes (SPEC §8): one integer label per voxel, matched to a volume,
//! with the labels of each skipping cell. What a label does to a sample is
//! [`crate::cut::labels`].

use glam::DVec3;

use super::{Volume, VoxelData};

/// The largest label value volwb holds (the GPU's label table has one entry
/// per value up to the largest present: 16 MiB at this bound).
pub const MAX_LABEL: u32 = (1 << 20) - 1;

/// Why a volume is no label volume for another.
#[derive(thiserror::Error, Debug, PartialEq)]
pub enum LabelError {
    #[error("{labels}: label volume dims {found:?} differ from the volume's {expected:?} ({volume})")]
    Dims { labels: String, found: [u32; 3], volume: String, expected: [u32; 3] },
    #[error("{labels}: a label volume holds one integer per voxel, not RGBA colours")]
    Rgba { labels: String },
    #[error("{labels}: voxel ({x}, {y}, {z}) holds {value}; labels are whole numbers >= 0")]
    NotALabel { labels: String, x: u32, y: u32, z: u32, value: f32 },
    #[error("{labels}: voxel ({x}, {y}, {z}) holds label {value}; the largest label volwb holds is {MAX_LABEL}")]
    TooLarge { labels: String, x: u32, y: u32, z: u32, value: f32 },
}

/// Why a label file was not read as the label volume of a volume.
#[derive(thiserror::Error, Debug)]
pub enum LabelReadError {
    /// The file did not read (the loader's message names it).
    #[error(transparent)]
    Read(#[from] super::load::VolumeError),
    /// It read, but does not fit the volume (dims, values).
    #[error(transparent)]
    Mismatch(#[from] LabelError),
}

/// A label volume matched to a volume: one label per voxel, `index = x + nx * (y + ny * z)`.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelVolume {
    pub dims: [u32; 3],
    pub values: Vec<u32>,
    /// Where it came from (a path), for messages and the UI.
    pub source: String,
    /// Every label present (0 included when present) with its voxel count, ascending.
    pub counts: Vec<(u32, u64)>,
    /// The labels of each skipping cell ([`LabelVolume::CELL`] voxels a side).
    pub cells: CellLabels,
}

/// The labels each cell of `cell` voxels a side holds, x fastest: a sample
/// inside a cell reads the label of one of its voxels (nearest texel), so a
/// cell whose labels all have `k_l = 0` adds nothing to any stage.
#[derive(Clone, Debug, PartialEq)]
pub struct CellLabels {
    /// Cells per axis.
    pub dims: [u32; 3],
    /// Cell i's labels are `labels[offsets[i]..offsets[i + 1]]`, ascending.
    pub offsets: Vec<u32>,
    pub labels: Vec<u32>,
}

impl CellLabels {
    pub(crate) fn build(dims: [u32; 3], values: &[u32], cell: u32) -> Self {
        use rayon::prelude::*;
        let cells = dims.map(|n| n.div_ceil(cell));
        let [nx, ny, _] = dims.map(|n| n as usize);
        let per_cell: Vec<Vec<u32>> = (0..cells.iter().map(|&c| c as usize).product::<usize>())
            .into_par_iter()
            .map(|i| {
                let c = [i % cells[0] as usize, (i / cells[0] as usize) % cells[1] as usize, i / (cells[0] * cells[1]) as usize];
                let span = |a: usize| (c[a] * cell as usize)..((c[a] + 1) * cell as usize).min(dims[a] as usize);
                let mut found = Vec::new();
                for z in span(2) {
                    for y in span(1) {
                        for &l in &values[nx * (y + ny * z)..][span(0)] {
                            if !found.contains(&l) {
                                found.push(l);
                            }
                        }
                    }
                }
                found.sort_unstable();
                found
            })
            .collect();
        let mut offsets = Vec::with_capacity(per_cell.len() + 1);
        let mut labels = Vec::new();
        offsets.push(0);
        for found in per_cell {
            labels.extend(found);
            offsets.push(labels.len() as u32);
        }
        Self { dims: cells, offsets, labels }
    }
}

impl LabelVolume {
    /// The labels of `labels` for `volume`: the same dims, whole numbers >= 0.
    /// Reads `spec` with the volume loaders and matches it to `volume` ([`Self::new`]).
    pub fn read(spec: &str, volume: &Volume) -> Result<Self, LabelReadError> {
        let labels = super::load::load(spec)?;
        Ok(Self::new(&labels, volume)?)
    }

    pub fn new(labels: &Volume, volume: &Volume) -> Result<Self, LabelError> {
        let source = labels.source.clone();
        if labels.dims != volume.dims {
            return Err(LabelError::Dims { labels: source, found: labels.dims, volume: volume.source.clone(), expected: volume.dims });
        }
        let VoxelData::Scalar(data) = &labels.data else { return Err(LabelError::Rgba { labels: source }) };
        let [nx, ny, _] = labels.dims;
        let at = |i: usize| {
            let i = i as u32;
            (i % nx, (i / nx) % ny, i / (nx * ny))
        };
        let mut values = Vec::with_capacity(data.values.len());
        let mut counts = std::collections::BTreeMap::<u32, u64>::new();
        for (i, &v) in data.values.iter().enumerate() {
            if v < 0.0 || v.fract() != 0.0 {
                let (x, y, z) = at(i);
                return Err(LabelError::NotALabel { labels: source, x, y, z, value: v });
            }
            if v > MAX_LABEL as f32 {
                let (x, y, z) = at(i);
                return Err(LabelError::TooLarge { labels: source, x, y, z, value: v });
            }
            let l = v as u32;
            *counts.entry(l).or_default() += 1;
            values.push(l);
        }
        let cells = CellLabels::build(labels.dims, &values, Self::CELL);
        Ok(Self { dims: labels.dims, values, source, counts: counts.into_iter().collect(), cells })
    }

    /// Voxels a side of the cells [`LabelVolume::cells`] lists labels for:
    /// the smallest macrocells, which the skipping grids are built from.
    pub const CELL: u32 = super::macrocells::CELL_SIZES[0];

    /// The largest label present (0 for none).
    pub fn max_label(&self) -> u32 {
        self.counts.last().map_or(0, |&(l, _)| l)
    }

    /// Whether label `l` occurs.
    pub fn holds(&self, l: u32) -> bool {
        self.counts.binary_search_by_key(&l, |&(k, _)| k).is_ok()
    }

    /// The label of the nearest texel to texture coordinates `uvw`
    /// (`i = clamp(floor(u n), 0, n - 1)` per axis).
    pub fn at(&self, uvw: DVec3) -> u32 {
        let i: [usize; 3] = std::array::from_fn(|a| {
            let n = self.dims[a];
            (uvw[a] * n as f64).floor().clamp(0.0, (n - 1) as f64) as usize
        });
        let [nx, ny, _] = self.dims.map(|n| n as usize);
        self.values[i[0] + nx * (i[1] + ny * i[2])]
    }
}
