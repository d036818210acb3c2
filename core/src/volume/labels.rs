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

impl CellLabels {
    /// Per entry of [`CellLabels::labels`] (cell `c`, label `l`): `[min, max]`
    /// of the data values that a primary sample inside cell `c` whose nearest
    /// texel holds `l` can read, from the label volume's `label_values` and the
    /// volume's level-0 `data` (both `dims`, x fastest); cells of `cell` voxels
    /// a side (the ones [`CellLabels::build`] made).
    ///
    /// Such a sample at voxel coordinate `x` (texel centres at `i + 0.5`) has
    /// its nearest texel `i = floor(x)` inside the cell, and its trilinear
    /// read takes texels `i - 1, i` (for `x < i + 0.5`) or `i, i + 1` per axis,
    /// clamped to the volume as clamp-to-edge reads: a convex combination of
    /// the 3^3 texels around `i`. So the range is that of the texels within one
    /// voxel (per axis, clamped) of the cell's voxels of label `l`, and a
    /// sample of label `l` in the cell lies in it.
    ///
    /// `cell_ranges` are the ranges of the cells dilated by one voxel
    /// ([`crate::volume::f_ranges::RangeGrid`] of level 0 at `cell`): the
    /// range of a cell that holds one label, worked out per voxel only in
    /// the cells with more.
    pub fn value_ranges<'a>(
        &self,
        label_values: &[u32],
        data: impl Into<super::ValuesRef<'a>>,
        dims: [u32; 3],
        cell: u32,
        cell_ranges: &[[f32; 2]],
    ) -> Vec<[f32; 2]> {
        let data = data.into();
        use rayon::prelude::*;
        assert_eq!(self.dims, dims.map(|n| n.div_ceil(cell)), "cells of {cell} voxels of a {dims:?} volume");
        assert_eq!(cell_ranges.len() + 1, self.offsets.len(), "one range per cell");
        let [gx, gy, gz] = self.dims;
        let [nx, ny, _] = dims.map(|n| n as usize);
        const EMPTY: [f32; 2] = [f32::INFINITY, f32::NEG_INFINITY];
        let join = |a: [f32; 2], b: [f32; 2]| [a[0].min(b[0]), a[1].max(b[1])];
        let side = cell as usize;
        let layers: Vec<Vec<[f32; 2]>> = (0..gz)
            .into_par_iter()
            .map(|cz| {
                let first = (gx * gy * cz) as usize;
                let base = self.offsets[first] as usize;
                let mut out = vec![EMPTY; self.offsets[first + (gx * gy) as usize] as usize - base];
                // Per voxel of a cell: the range of its 3^3 texels, reduced
                // separably over x, then y, then z in the cell's dilated box.
                let dilated = side + 2;
                let mut along_x = vec![EMPTY; side * dilated * dilated];
                let mut along_y = vec![EMPTY; side * side * dilated];
                for cy in 0..gy {
                    for cx in 0..gx {
                        let i = (cx + gx * (cy + gy * cz)) as usize;
                        let (lo, hi) = (self.offsets[i] as usize, self.offsets[i + 1] as usize);
                        if hi - lo == 1 {
                            out[lo - base] = cell_ranges[i];
                            continue;
                        }
                        let c = [cx, cy, cz];
                        // The cell's voxels [v0, v1) and the texels they reach [d0, d1).
                        let v0 = c.map(|c| (c * cell) as usize);
                        let v1: [usize; 3] = std::array::from_fn(|a| ((c[a] + 1) * cell).min(dims[a]) as usize);
                        let d0 = v0.map(|v| v.saturating_sub(1));
                        let d1: [usize; 3] = std::array::from_fn(|a| (v1[a] + 1).min(dims[a] as usize));
                        let reach = |a: usize, v: usize| v.saturating_sub(1).max(d0[a])..(v + 2).min(d1[a]);
                        let [sx, sy, sz] = [v1[0] - v0[0], v1[1] - v0[1], v1[2] - v0[2]];
                        let [ey, ez] = [d1[1] - d0[1], d1[2] - d0[2]];
                        for z in 0..ez {
                            for y in 0..ey {
                                let row = nx * ((d0[1] + y) + ny * (d0[2] + z));
                                for x in 0..sx {
                                    let span = reach(0, v0[0] + x);
                                    let r = data.slice(row + span.start..row + span.end).iter().fold(EMPTY, |a, v| join(a, [v, v]));
                                    along_x[x + side * (y + dilated * z)] = r;
                                }
                            }
                        }
                        for z in 0..ez {
                            for y in 0..sy {
                                for x in 0..sx {
                                    let r =
                                        reach(1, v0[1] + y).fold(EMPTY, |r, yy| join(r, along_x[x + side * ((yy - d0[1]) + dilated * z)]));
                                    along_y[x + side * (y + side * z)] = r;
                                }
                            }
                        }
                        let found = &self.labels[lo..hi];
                        let ranges = &mut out[lo - base..hi - base];
                        for z in 0..sz {
                            for y in 0..sy {
                                let row = nx * ((v0[1] + y) + ny * (v0[2] + z));
                                for x in 0..sx {
                                    let l = label_values[row + v0[0] + x];
                                    let k = found.iter().position(|&f| f == l).expect("the cell lists every label in it");
                                    ranges[k] =
                                        reach(2, v0[2] + z).fold(ranges[k], |r, zz| join(r, along_y[x + side * (y + side * (zz - d0[2]))]));
                                }
                            }
                        }
                    }
                }
                out
            })
            .collect();
        layers.concat()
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
        for (i, v) in data.values.iter().enumerate() {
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

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::volume::mips::level0;
    use crate::volume::sampling::sample_value;

    fn noise(i: u32, m: u32) -> u32 {
        (i.wrapping_mul(2654435761) >> 13) % m
    }

    /// A volume of noise with blobs of labels, its label volume and the cells' ranges.
    fn labelled(dims: [u32; 3]) -> (Volume, LabelVolume, Vec<[f32; 2]>) {
        let n = dims.iter().product::<u32>();
        let volume = Volume::scalar(dims, (0..n).map(|i| noise(i, 1000) as f32 - 200.0).collect(), "noise");
        // Blobs of 4^3 voxels, two to a cell along x: some cells hold one label.
        let blob = |i: u32| {
            let (x, y, z) = ((i % dims[0] + 2) / 4, i / dims[0] % dims[1] / 4, i / (dims[0] * dims[1]) / 4);
            noise(x + 97 * y + 9973 * z, 5) as usize
        };
        let labels = (0..n).map(|i| [0, 0, 1, 2, 7][blob(i)] as f32).collect();
        let labels = LabelVolume::new(&Volume::scalar(dims, labels, "seg"), &volume).unwrap();
        let cells = crate::volume::f_ranges::RangeGrid::build(level0(&volume), LabelVolume::CELL);
        let ranges =
            labels.cells.value_ranges(&labels.values, &volume.scalar_data().unwrap().values, dims, LabelVolume::CELL, &cells.ranges);
        (volume, labels, ranges)
    }

    #[test]
    fn label_ranges_are_those_of_each_labels_texels_and_their_neighbours() {
        let dims = [13, 9, 10];
        let (volume, labels, ranges) = labelled(dims);
        let values = &volume.scalar_data().unwrap().values;
        let cell = LabelVolume::CELL;
        let cells = &labels.cells;
        assert_eq!(ranges.len(), cells.labels.len());
        let index = |x: u32, y: u32, z: u32| (x + dims[0] * (y + dims[1] * z)) as usize;
        for cz in 0..cells.dims[2] {
            for cy in 0..cells.dims[1] {
                for cx in 0..cells.dims[0] {
                    let i = (cx + cells.dims[0] * (cy + cells.dims[1] * cz)) as usize;
                    let entries = cells.offsets[i] as usize..cells.offsets[i + 1] as usize;
                    for (&label, &range) in cells.labels[entries.clone()].iter().zip(&ranges[entries]) {
                        let mut expected = [f32::INFINITY, f32::NEG_INFINITY];
                        let c = [cx, cy, cz];
                        let span = |a: usize| c[a] * cell..((c[a] + 1) * cell).min(dims[a]);
                        let near = |a: usize, v: u32| v.saturating_sub(1)..=(v + 1).min(dims[a] - 1);
                        for z in span(2) {
                            for y in span(1) {
                                for x in span(0) {
                                    if labels.values[index(x, y, z)] != label {
                                        continue;
                                    }
                                    for zz in near(2, z) {
                                        for yy in near(1, y) {
                                            for xx in near(0, x) {
                                                let v = values.get(index(xx, yy, zz));
                                                expected = [expected[0].min(v), expected[1].max(v)];
                                            }
                                        }
                                    }
                                }
                            }
                        }
                        assert_eq!(range, expected, "cell {c:?} label {label}");
                    }
                }
            }
        }
    }

    /// Every trilinear sample lies in the range of its cell and its nearest
    /// texel's label: what makes the label-aware occupancy lossless.
    #[test]
    fn every_sample_lies_in_its_cells_range_for_its_label() {
        let dims = [17, 11, 14];
        let (volume, labels, ranges) = labelled(dims);
        let level = level0(&volume);
        let cells = &labels.cells;
        let n = DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64);
        for k in 0..40_000 {
            let t = k as f64 / 40_000.0;
            // Some points outside [0, 1] too: sample and label both clamp.
            let uvw = DVec3::new((t * 7.13).fract(), (t * 3.71).fract(), (t * 5.37).fract()) * 1.02 - 0.01;
            let v = sample_value(level, uvw) as f32;
            let l = labels.at(uvw);
            let c: [u32; 3] = std::array::from_fn(|a| ((uvw[a] * n[a]).floor().clamp(0.0, n[a] - 1.0) as u32) / LabelVolume::CELL);
            let i = (c[0] + cells.dims[0] * (c[1] + cells.dims[1] * c[2])) as usize;
            let e =
                (cells.offsets[i] as usize..cells.offsets[i + 1] as usize).find(|&e| cells.labels[e] == l).expect("the label is listed");
            let [lo, hi] = ranges[e];
            assert!(v >= lo - 1e-3 && v <= hi + 1e-3, "{uvw:?} label {l}: {v} outside [{lo}, {hi}]");
        }
    }
}
