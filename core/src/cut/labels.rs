//! What labels do (SPEC §8): the per-label opacity factor and colour a frame
//! classifies with. The label volumes themselves are [`crate::volume::labels`]
//! (re-exported here).

use glam::DVec3;

use super::Labels;
pub use crate::volume::labels::{CellLabels, LabelError, LabelVolume, MAX_LABEL};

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

impl CellLabels {
    /// Per cell: whether some label in it has `k_l > 0` under `table`.
    pub fn visible(&self, table: &LabelTable) -> Vec<bool> {
        self.offsets.windows(2).map(|w| self.labels[w[0] as usize..w[1] as usize].iter().any(|&l| table.factor(l) > 0.0)).collect()
    }

    /// Per cell: whether some label `l` in it has `k_l > 0` under `table`
    /// and can be seen there, `seen` holding per entry of
    /// [`CellLabels::labels`] whether the TF can give a sample of that label
    /// in that cell a non-zero alpha (its range of
    /// [`CellLabels::value_ranges`] meets the TF's opacity). A sample in a
    /// cell takes `k_l A` with `l` its nearest texel's label, one of the
    /// cell's: where each label is hidden or its samples transparent, every
    /// sample adds exactly nothing. What a label-table edit rebuilds: one
    /// pass over the entries.
    pub fn occupancy(&self, seen: &[bool], table: &LabelTable) -> Vec<bool> {
        use rayon::prelude::*;
        assert_eq!(seen.len(), self.labels.len(), "one flag per entry");
        self.offsets
            .par_windows(2)
            .map(|w| {
                let entries = w[0] as usize..w[1] as usize;
                self.labels[entries.clone()].iter().zip(&seen[entries]).any(|(&l, &s)| s && table.factor(l) > 0.0)
            })
            .collect()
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
    use crate::volume::Volume;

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

    /// The occupancy of a two-cell volume (cells of 4 along x) whose cell 0
    /// holds a bright voxel of label 1 and dark ones of labels 1 and 0, with
    /// label 1 hidden: `(label-blind, label-aware)` per cell.
    fn two_cells(bright_x: u32) -> (Vec<bool>, Vec<bool>) {
        use crate::transfer::Transfer;
        use crate::volume::f_ranges::RangeGrid;
        use crate::volume::macrocells::CELL_SIZES;
        use crate::volume::mips::MipChain;
        use crate::volume::scalar_skip::{ScalarRanges, TfLookup};
        let dims = [8, 4, 4];
        let n = 8 * 4 * 4;
        // Label 1 at x <= 1, 0 beyond; the data 2000 at x = bright_x, 0 elsewhere.
        let values = (0..n).map(|i| if i % 8 == bright_x { 2000.0 } else { 0.0 }).collect();
        let labels = (0..n).map(|i| if i % 8 <= 1 { 1.0 } else { 0.0 }).collect();
        let volume = Volume::scalar(dims, values, "ct");
        let labels = LabelVolume::new(&Volume::scalar(dims, labels, "seg"), &volume).unwrap();
        let mips = MipChain::build(&volume);
        let ranges = ScalarRanges::build(&volume, &mips, &RangeGrid::build(mips.level(&volume, 0), CELL_SIZES[0]));
        let tf = Transfer { range: Some([0.0, 2000.0]), opacity: vec![[0.0, 0.0], [0.2, 0.0], [1.0, 1.0]], ..Default::default() };
        let alpha: Vec<f32> = (0..1024).map(|i| tf.alpha_at(i as f32 / 1023.0)).collect();
        let occupancy = ranges.occupancy(&TfLookup { alpha: &alpha, range: [0.0, 2000.0], storage_step: 0.0 });
        assert_eq!(occupancy.macrocells, vec![true, false], "the TF alone sees the bright voxel's cell");
        let label_ranges = labels.cells.value_ranges(
            &labels.values,
            &volume.scalar_data().unwrap().values,
            dims,
            LabelVolume::CELL,
            &ranges.macrocells.ranges,
        );
        let table = LabelTable::new(&Labels { hidden: vec![1], ..Labels::default() }, 1);
        let and = |v: Vec<bool>| v.iter().zip(&occupancy.macrocells).map(|(a, b)| *a && *b).collect::<Vec<_>>();
        (and(labels.cells.visible(&table)), and(labels.cells.occupancy(&occupancy.visible_ranges(&label_ranges), &table)))
    }

    #[test]
    fn a_hidden_bright_voxel_empties_its_cell_unless_a_shown_one_reads_it() {
        // x = 0 bright and hidden, x = 1 dark and hidden, x = 2, 3 dark and
        // shown: no sample of label 0 reads the bright texel.
        assert_eq!(two_cells(0), (vec![true, false], vec![false, false]));
        // x = 1 bright and hidden beside x = 2 shown: a sample at x = 2.1
        // (voxel units) has its nearest texel 2, of label 0, and reads
        // texel 1 with weight 0.4, so the cell stays.
        assert_eq!(two_cells(1), (vec![true, false], vec![true, false]));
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
