//! Label volumes (SPEC §8): an integer per voxel, read by nearest texel, and
//! the per-label opacity factor and colour a frame classifies with.

use glam::DVec3;

use super::Labels;
use crate::volume::{Volume, VoxelData};

/// The largest label value volwb holds (the GPU's label table has one entry
/// per value up to the largest present: 16 MiB at this bound).
pub const MAX_LABEL: u32 = (1 << 20) - 1;

/// Tableau-10, the default label colours (SPEC §8): label `l >= 1` takes
/// `PALETTE[(l - 1) % 10]`, each byte / 255 as a linear value.
pub const PALETTE: [[u8; 3]; 10] = [
    [0x1f, 0x77, 0xb4],
    [0xff, 0x7f, 0x0e],
    [0x2c, 0xa0, 0x2c],
    [0xd6, 0x27, 0x28],
    [0x94, 0x67, 0xbd],
    [0x8c, 0x56, 0x4b],
    [0xe3, 0x77, 0xc2],
    [0x7f, 0x7f, 0x7f],
    [0xbc, 0xbd, 0x22],
    [0x17, 0xbe, 0xcf],
];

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
    fn build(dims: [u32; 3], values: &[u32], cell: u32) -> Self {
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

    /// Per cell: whether some label in it has `k_l > 0` under `table`.
    pub fn visible(&self, table: &LabelTable) -> Vec<bool> {
        self.offsets.windows(2).map(|w| self.labels[w[0] as usize..w[1] as usize].iter().any(|&l| table.factor(l) > 0.0)).collect()
    }
}

impl LabelVolume {
    /// The labels of `labels` for `volume`: the same dims, whole numbers >= 0.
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
    pub const CELL: u32 = crate::volume::macrocells::CELL_SIZES[0];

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

/// Per label value `0..=max`: the opacity factor `k_l` and the colour.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelTable {
    pub factor: Vec<f32>,
    pub color: Vec<[f32; 3]>,
    pub mix: f32,
}

impl LabelTable {
    /// The table of `labels` for label values up to `max_label`.
    pub fn new(labels: &Labels, max_label: u32) -> Self {
        let n = max_label as usize + 1;
        let mut factor = vec![1.0; n];
        let color =
            (0..n as u32).map(|l| labels.colors.iter().find(|(k, _)| *k == l).map_or_else(|| palette_color(l), |&(_, c)| c)).collect();
        for &(l, k) in &labels.opacity {
            if let Some(f) = factor.get_mut(l as usize) {
                *f = k;
            }
        }
        for &l in &labels.hidden {
            if let Some(f) = factor.get_mut(l as usize) {
                *f = 0.0;
            }
        }
        factor[0] = if labels.only { 0.0 } else { 1.0 };
        Self { factor, color, mix: labels.mix }
    }

    /// `k_l` (1 for a value past the table, which no label volume holds).
    pub fn factor(&self, l: u32) -> f32 {
        self.factor.get(l as usize).copied().unwrap_or(1.0)
    }

    /// Label `l`'s effect on a straight `(rgb, A)`: `A <- k_l A`, and for
    /// `l >= 1` `rgb <- (1 - mix) rgb + mix colour_l` (SPEC §8), in f64.
    pub fn apply(&self, l: u32, rgb: DVec3, a: f64) -> (DVec3, f64) {
        let a = self.factor(l) as f64 * a;
        if l == 0 {
            return (rgb, a);
        }
        let mix = self.mix as f64;
        let colour = DVec3::from_array(self.color[l as usize].map(f64::from));
        ((1.0 - mix) * rgb + mix * colour, a)
    }
}

/// Label `l`'s default colour (label 0 has none: black).
pub fn palette_color(l: u32) -> [f32; 3] {
    if l == 0 {
        return [0.0; 3];
    }
    PALETTE[((l - 1) % 10) as usize].map(|b| b as f32 / 255.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_follows_spec() {
        let labels =
            Labels { mix: 0.5, hidden: vec![2], colors: vec![(3, [1.0, 0.0, 0.0])], opacity: vec![(1, 0.25)], ..Labels::default() };
        let t = LabelTable::new(&labels, 12);
        assert_eq!(t.factor(0), 1.0);
        assert_eq!(t.factor(1), 0.25);
        assert_eq!(t.factor(2), 0.0);
        assert_eq!(t.color[3], [1.0, 0.0, 0.0]);
        assert_eq!(t.color[12], palette_color(2));
        assert_eq!(palette_color(11), palette_color(1));
        assert_eq!(palette_color(1), [0x1f as f32 / 255.0, 0x77 as f32 / 255.0, 0xb4 as f32 / 255.0]);
        let (rgb, a) = t.apply(3, DVec3::ONE, 0.8);
        assert_eq!(a, 0.8);
        assert_eq!(rgb, DVec3::new(1.0, 0.5, 0.5));
        assert_eq!(t.apply(0, DVec3::splat(0.3), 0.5), (DVec3::splat(0.3), 0.5));
        let only = LabelTable::new(&Labels { only: true, ..Labels::default() }, 0);
        assert_eq!(only.factor(0), 0.0);
    }

    #[test]
    fn labels_must_match_and_be_whole() {
        let volume = Volume::scalar([2, 1, 1], vec![0.0, 5.0], "ct.nii");
        let ok = LabelVolume::new(&Volume::scalar([2, 1, 1], vec![0.0, 3.0], "seg.nii"), &volume).unwrap();
        assert_eq!(ok.counts, vec![(0, 1), (3, 1)]);
        assert_eq!(ok.max_label(), 3);
        assert_eq!(ok.at(DVec3::new(0.75, 0.5, 0.5)), 3);
        assert_eq!(ok.at(DVec3::new(1.5, -1.0, 0.5)), 3);
        assert_eq!((ok.cells.dims, ok.cells.labels.clone()), ([1, 1, 1], vec![0, 3]));
        let table = LabelTable::new(&Labels { only: true, hidden: vec![3], ..Labels::default() }, 3);
        assert_eq!(ok.cells.visible(&table), vec![false]);
        assert_eq!(ok.cells.visible(&LabelTable::new(&Labels { only: true, ..Labels::default() }, 3)), vec![true]);
        let e = LabelVolume::new(&Volume::scalar([1, 2, 1], vec![0.0, 3.0], "seg.nii"), &volume).unwrap_err().to_string();
        assert!(e.contains("seg.nii") && e.contains("[1, 2, 1]") && e.contains("[2, 1, 1]") && e.contains("ct.nii"), "{e}");
        let e = LabelVolume::new(&Volume::scalar([2, 1, 1], vec![0.0, -1.0], "seg.nii"), &volume).unwrap_err().to_string();
        assert!(e.contains("(1, 0, 0)") && e.contains("-1"), "{e}");
        let e = LabelVolume::new(&Volume::scalar([2, 1, 1], vec![0.5, 1.0], "seg.nii"), &volume).unwrap_err().to_string();
        assert!(e.contains("0.5"), "{e}");
    }
}
