//! One view's transfer function on the GPU: the classification table and,
//! for a scalar volume, the skipping grids that follow the TF.

use super::super::gpu_data;
use super::super::volume_texture::{MacrocellTexture, VolumeSkip, VolumeTexture, cell_index, upload_words};
use crate::cut::Labels;
use crate::cut::labels::LabelTable;
use crate::params::{Classification, RenderParams, Transfer};
use crate::volume::light_reach::ReachOccupancy;
use crate::volume::macrocells::CELL_SIZES;
use crate::volume::scalar_skip::{GradientLookup, TfLookup, TfOccupancy};

/// What a TF table and grids were built from.
#[derive(Clone, PartialEq)]
struct TransferKey {
    transfer: Transfer,
    range: [u32; 2],
}

/// One view's transfer function on the GPU: the table (`Rgba32Float`,
/// [`gpu_data::TF_TABLE_SIZE`] wide, the rows of [`classification_table`]) and, for a scalar volume, the skipping
/// grids that follow it ([`crate::volume::scalar_skip`]). A TF edit rebuilds
/// the table and the occupancy of the smallest macrocells; the macrocell grid
/// of a size and the light-reach occupancy of a level are derived (and kept)
/// when a frame first needs them. An RGBA volume gets a one-entry placeholder
/// table and uses the volume's own grids.
pub(super) struct TransferState {
    key: Option<TransferKey>,
    /// Bumped on every rebuild: the light volume and reach follow it.
    pub(super) generation: u64,
    /// The labels the table holds (`None`: no label rows).
    label_key: Option<LabelKey>,
    pub(super) view: wgpu::TextureView,
    /// Scalar volumes: this TF's occupancy of the volume's cells.
    occupancy: Option<TfOccupancy>,
    /// Scalar volumes with labels or gradient opacity, post-classified: the
    /// TF's occupancy less the cells where every label is hidden or its
    /// samples transparent, and those where the gradient-opacity factor is
    /// 0 (SPEC §8), which the macrocell grids follow ([`cut_occupancy`]).
    cut_occupancy: Option<TfOccupancy>,
    /// Per entry of the volume's label cells: whether this TF can show a
    /// sample of that label in that cell (its label-aware value range).
    label_seen: Option<Vec<bool>>,
    /// Per smallest macrocell: whether this TF's gradient-opacity factor is
    /// 0 across it (`None` without the curve).
    gradient_empty: Option<Vec<bool>>,
    /// The classification the cut occupancy was made for.
    classification: Option<Classification>,
    /// Scalar volumes: level 0's macrocell grids for this TF, per size in
    /// [`CELL_SIZES`], each made when first bound.
    pub(super) macrocell_grids: [Option<MacrocellTexture>; CELL_SIZES.len()],
    /// Scalar volumes: the light-reach occupancy of each level for this TF,
    /// each made when stage 5 first reads it.
    shadow_grids: Vec<Option<ReachOccupancy>>,
    /// CPU time of the last rebuild (the table, the occupancy and the grid of
    /// the size in use).
    build_ms: f64,
}

/// The TF table's texels: `(rgb(x), A(x))` at `x = i / (n - 1)`.
pub fn transfer_table(transfer: &Transfer, entries: u32) -> Vec<[f32; 4]> {
    let last = (entries - 1) as f32;
    (0..entries)
        .map(|i| {
            let x = i as f32 / last;
            let rgb = transfer.rgb_at(x);
            [rgb.x, rgb.y, rgb.z, transfer.alpha_at(x)]
        })
        .collect()
}

/// The classification table's texels, `entries` a row: row 0 the TF
/// ([`transfer_table`]; zeros for an RGBA volume), row 1 the gradient-opacity
/// factor in `.a` at `g = i / (n - 1)` (SPEC §8; 1 without the curve) and the
/// next entry's in `.b` (the last entry's own), so that the shader reads the
/// two it blends in one load, row 2
/// the TF's running integral for pre-integration (SPEC §9,
/// [`crate::preintegration::running_table`]), and with labels, rows 3 and on
/// label `l`'s (colour, `k_l`) at `l` (SPEC §8).
pub fn classification_table(transfer: Option<&Transfer>, labels: Option<&LabelTable>, entries: u32) -> (Vec<[f32; 4]>, u32) {
    let n = entries as usize;
    let mut texels = match transfer {
        Some(t) => transfer_table(t, entries),
        None => vec![[0.0; 4]; n],
    };
    let last = (entries - 1) as f32;
    let factors: Vec<f32> = (0..entries).map(|i| transfer.map_or(1.0, |t| t.gradient_factor_at(i as f32 / last))).collect();
    texels.extend((0..n).map(|i| [0.0, 0.0, factors[(i + 1).min(n - 1)], factors[i]]));
    match transfer {
        Some(t) => texels.extend(crate::preintegration::running_table(t, entries)),
        None => texels.extend(std::iter::repeat_n([0.0; 4], n)),
    }
    if let Some(table) = labels {
        let rows = table.factor.len().div_ceil(n);
        texels.extend((0..rows * n).map(|l| match table.factor.get(l) {
            Some(&k) => {
                let c = table.color[l];
                [c[0], c[1], c[2], k]
            }
            None => [0.0, 0.0, 0.0, 1.0],
        }));
    }
    let rows = (texels.len() / n) as u32;
    (texels, rows)
}

/// What decides the occupancy, per entry of the classification table: row
/// 0's alpha (the TF the shader reads), and 1 wherever row 2's running
/// integral is not flat on either side of the entry. A pre-integrated
/// segment reads the integral (SPEC §9), which grows wherever the TF's
/// opacity is not 0, even between two entries of alpha 0 (a peak narrower
/// than an entry); over flat entries its lookups give equal values and the
/// segment exactly nothing.
fn occupancy_alpha(texels: &[[f32; 4]], entries: usize) -> Vec<f32> {
    let integral = &texels[2 * entries..3 * entries];
    (0..entries)
        .map(|i| {
            let flat = (i == 0 || integral[i - 1] == integral[i]) && (i + 1 == entries || integral[i + 1] == integral[i]);
            if flat { texels[i][3] } else { texels[i][3].max(1.0) }
        })
        .collect()
}

fn create_table(device: &wgpu::Device, queue: &wgpu::Queue, texels: &[[f32; 4]], rows: u32) -> wgpu::TextureView {
    let size = wgpu::Extent3d { width: texels.len() as u32 / rows, height: rows, depth_or_array_layers: 1 };
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("transfer function"),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        texture.as_image_copy(),
        bytemuck::cast_slice(texels),
        wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(16 * size.width), rows_per_image: Some(rows) },
        size,
    );
    texture.create_view(&Default::default())
}

/// What the classification table was built from besides the TF: the labels
/// and the largest label value.
#[derive(Clone, PartialEq)]
struct LabelKey {
    labels: Labels,
    label_max: u32,
}

/// The primary rays' occupancy of the smallest macrocells under SPEC §8's
/// factors, `None` where it is the TF's: a cell stays occupied when some
/// label in it with `k_l > 0` has samples the TF can show (`seen`, per entry
/// of the cell labels; without it, some label with `k_l > 0`) and the
/// gradient-opacity factor is not 0 across it. Post-classified only: a
/// pre-integrated segment is leapt over when both its ends lie in one box of
/// empty cells (skipping.wgsl's `next_segment`), which holds for cells the TF
/// leaves empty, whose value ranges join, but not where one end lies in a
/// cell emptied by a factor at the segment's middle only.
fn cut_occupancy(
    tf: &TfOccupancy,
    classification: Classification,
    labels: Option<(&LabelTable, &crate::cut::labels::CellLabels)>,
    seen: Option<&[bool]>,
    gradient_empty: Option<&[bool]>,
) -> Option<TfOccupancy> {
    if classification != Classification::Post || (labels.is_none() && gradient_empty.is_none()) {
        return None;
    }
    let mut occupancy = tf.clone();
    if let Some((table, cells)) = labels {
        let visible = match seen {
            Some(seen) => cells.occupancy(seen, table),
            None => cells.visible(table),
        };
        for (occupied, visible) in occupancy.macrocells.iter_mut().zip(visible) {
            *occupied &= visible;
        }
    }
    for (occupied, &empty) in occupancy.macrocells.iter_mut().zip(gradient_empty.unwrap_or(&[])) {
        *occupied &= !empty;
    }
    Some(occupancy)
}

impl TransferState {
    pub(super) fn placeholder(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        let view = create_table(device, queue, &[[0.0; 4]], 1);
        Self {
            key: None,
            label_key: None,
            generation: 0,
            view,
            occupancy: None,
            cut_occupancy: None,
            label_seen: None,
            gradient_empty: None,
            classification: None,
            macrocell_grids: Default::default(),
            shadow_grids: Vec::new(),
            build_ms: 0.0,
        }
    }

    /// Rebuilds the table and the occupancy when the TF or its range changed,
    /// and makes the macrocell grid of `cell` voxels when it is missing;
    /// returns whether anything bound was replaced.
    pub(super) fn update(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        volume: &VolumeTexture,
        params: &RenderParams,
        cell: u32,
    ) -> bool {
        let start = std::time::Instant::now();
        let wants_labels = volume.label_max.is_some() || params.labels.only;
        let labels_changed = match (&self.label_key, wants_labels) {
            (None, false) => false,
            (Some(k), true) => k.label_max != volume.label_max.unwrap_or(0) || k.labels != params.labels,
            _ => true,
        };
        let scalar = match &volume.skip {
            VolumeSkip::Scalar { ranges, encoding } => Some((ranges, encoding)),
            VolumeSkip::Rgba { .. } => None,
        };
        let mut replaced = false;
        // Compared in place: this runs every frame, and the TF is cloned only
        // when it changed.
        let range = scalar.map(|_| params.transfer.effective_range(volume.data_range.expect("a scalar volume has a data range")));
        let tf_changed = range.is_some_and(|r| {
            let range_bits = r.map(f32::to_bits);
            self.key.as_ref().is_none_or(|k| k.range != range_bits || k.transfer != params.transfer)
        });
        let classification_changed = self.classification != Some(params.classification);
        if tf_changed || labels_changed || classification_changed {
            self.classification = Some(params.classification);
            if tf_changed {
                let range = range.expect("a scalar volume's TF changed");
                self.key = Some(TransferKey { transfer: params.transfer.clone(), range: range.map(f32::to_bits) });
                self.generation += 1;
            }
            self.label_key = wants_labels.then(|| LabelKey { labels: params.labels.clone(), label_max: volume.label_max.unwrap_or(0) });
            let label_table = self.label_key.as_ref().map(|k| LabelTable::new(&k.labels, k.label_max));
            let transfer = self.key.as_ref().map(|k| &k.transfer);
            let (texels, rows) = classification_table(transfer, label_table.as_ref(), gpu_data::TF_TABLE_SIZE);
            if let (true, Some((ranges, encoding)), Some(range)) = (tf_changed, scalar, range) {
                let alpha = occupancy_alpha(&texels, gpu_data::TF_TABLE_SIZE as usize);
                let storage_step = encoding.storage_step();
                let occupancy = ranges.occupancy(&TfLookup { alpha: &alpha, range, storage_step });
                self.label_seen = volume.label_ranges.as_ref().map(|r| occupancy.visible_ranges(r));
                self.gradient_empty = params.transfer.gradient_opacity.as_ref().map(|_| {
                    let n = gpu_data::TF_TABLE_SIZE as usize;
                    let factor: Vec<f32> = texels[n..2 * n].iter().map(|t| t[3]).collect();
                    ranges.gradient_empty(&GradientLookup { factor: &factor, range, storage_step })
                });
                self.occupancy = Some(occupancy);
                self.shadow_grids = vec![None; ranges.reach.len()];
            }
            if tf_changed || labels_changed {
                self.view = create_table(device, queue, &texels, rows);
            }
            self.cut_occupancy = self.occupancy.as_ref().and_then(|tf| {
                let labels = label_table.as_ref().zip(volume.label_cells.as_ref());
                cut_occupancy(tf, params.classification, labels, self.label_seen.as_deref(), self.gradient_empty.as_deref())
            });
            self.macrocell_grids = Default::default();
            if labels_changed {
                // The light volume's shadow samples read the label factors.
                self.generation += 1;
            }
            replaced = true;
        }
        if let Some((ranges, _)) = scalar {
            let index = cell_index(cell);
            if self.macrocell_grids[index].is_none() {
                let occupancy = self.cut_occupancy.as_ref().or(self.occupancy.as_ref()).expect("built above");
                let (dims, words) = occupancy.macrocell_words(ranges, CELL_SIZES[index]);
                self.macrocell_grids[index] = Some(upload_words(device, queue, dims, CELL_SIZES[index], &words));
                replaced = true;
            }
        }
        if replaced {
            self.build_ms = start.elapsed().as_secs_f64() * 1e3;
        }
        replaced
    }

    /// CPU time of the last rebuild; `None` while no TF was built (an RGBA volume).
    pub(super) fn build_ms(&self) -> Option<f64> {
        self.key.as_ref().map(|_| self.build_ms)
    }

    /// The light-reach occupancy of mip `level` for this TF (made on first use).
    pub(super) fn shadow_grid(&mut self, volume: &VolumeTexture, level: usize) -> &ReachOccupancy {
        let VolumeSkip::Scalar { ranges, .. } = &volume.skip else { unreachable!("only scalar volumes' grids follow a TF") };
        let occupancy = self.occupancy.as_ref().expect("TransferState::update first");
        self.shadow_grids[level].get_or_insert_with(|| occupancy.shadow(ranges, level))
    }
}
