//! The crosshair the slice views share: one voxel of level 0 of the volume.
//! Each slice view shows the slice through it along its axis; a click in a
//! slice moves it within that slice's plane, a scroll moves it along the
//! axis. Here it is kept inside the volume, read out (index, data value,
//! label) and drawn in the 3D view as the three slice planes through it,
//! projected with the view's camera.

use egui::{Color32, Stroke};
use glam::{DVec3, Vec3};

use crate::cut::Labels;
use crate::volume::slices::Axis;
use crate::volume::{Volume, VoxelData};

use crate::app::WorkbenchApp;
use crate::app::cut::overlay::ViewProjection;
use crate::app::cut::world_box;
use crate::app::slices::layout::ViewMapping;

/// How far the crosshair's axis lines reach each way in the 3D view, as a
/// share of the box's largest half extent.
const CROSSHAIR_REACH: f64 = 0.18;

/// A voxel of level 0, each index below the volume's dims on its axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Crosshair {
    pub voxel: [u32; 3],
}

impl Crosshair {
    /// The voxel at the centre of a volume with `dims`.
    pub fn centre(dims: [u32; 3]) -> Self {
        Self { voxel: dims.map(|n| n / 2) }
    }

    /// The same voxel, each index clamped into `dims`.
    pub fn clamped(self, dims: [u32; 3]) -> Self {
        Self { voxel: std::array::from_fn(|a| self.voxel[a].min(dims[a].saturating_sub(1))) }
    }

    /// The slice index along `axis` on a level with `level_dims` of a
    /// volume with `dims` (the level's texel holding the voxel).
    pub fn index_on_level(&self, axis: Axis, dims: [u32; 3], level_dims: [u32; 3]) -> u32 {
        let a = axis.index();
        let index = self.voxel[a] as u64 * level_dims[a] as u64 / dims[a].max(1) as u64;
        (index as u32).min(level_dims[a].saturating_sub(1))
    }

    /// Moves the crosshair within the plane of a slice drawn with `mapping`
    /// to the voxel under the point at `uv` (fractions of the slice image:
    /// column, row from the top).
    pub fn set_in_plane(&mut self, mapping: &ViewMapping, dims: [u32; 3], uv: [f64; 2]) {
        let voxel = |f: f64, n: u32| ((f * n as f64).floor().max(0.0) as u32).min(n.saturating_sub(1));
        for (a, f) in mapping.texcoord_of(uv) {
            self.voxel[a] = voxel(f, dims[a]);
        }
    }

    /// Moves the crosshair `steps` voxels along `axis`, staying inside `dims`.
    pub fn step(&mut self, axis: Axis, steps: i64, dims: [u32; 3]) {
        let a = axis.index();
        self.voxel[a] = (self.voxel[a] as i64 + steps).clamp(0, dims[a].saturating_sub(1) as i64) as u32;
    }

    /// The voxel's centre in texture coordinates (0..1 on each axis).
    pub fn texcoord(&self, dims: [u32; 3]) -> DVec3 {
        DVec3::from_array(std::array::from_fn(|a| (self.voxel[a] as f64 + 0.5) / dims[a].max(1) as f64))
    }

    /// The voxel's centre in the world box `[-half, half]`.
    pub fn world(&self, dims: [u32; 3], half: Vec3) -> DVec3 {
        let (lo, hi) = world_box(half);
        lo + self.texcoord(dims) * (hi - lo)
    }
}

/// The colour of each slice view (and of its plane wherever it is drawn),
/// as 3D Slicer colours them: sagittal (x) yellow, coronal (y) green,
/// axial (z) red.
pub fn axis_colour(axis: Axis) -> Color32 {
    match axis {
        Axis::X => Color32::from_rgb(237, 213, 76),
        Axis::Y => Color32::from_rgb(110, 176, 75),
        Axis::Z => Color32::from_rgb(230, 90, 80),
    }
}

/// "voxel (12, 30, 5), value 113.0, label 2 skin": what the crosshair is on.
pub fn readout(volume: &Volume, labels: &Labels, crosshair: Crosshair) -> String {
    let [x, y, z] = crosshair.voxel;
    let value = match &volume.data {
        VoxelData::Scalar(s) => format!("value {}", s.values.get(volume.index(x, y, z))),
        VoxelData::Rgba8(_) => {
            let [r, g, b, a] = volume.get(x, y, z);
            format!("RGBA {r} {g} {b} {a}")
        }
    };
    let label = volume.labels.as_ref().map(|l| {
        let [nx, ny, _] = l.dims;
        let value = l.values[(x + nx * (y + ny * z)) as usize];
        match labels.names.iter().find(|(k, _)| *k == value) {
            Some((_, name)) => format!(", label {value} {name}"),
            None => format!(", label {value}"),
        }
    });
    format!("voxel ({x}, {y}, {z}), {value}{}", label.unwrap_or_default())
}

impl WorkbenchApp {
    /// The crosshair in the 3D view (drawn in `rect`): a short line through
    /// it along each axis, in the colour of the slice view it steps through
    /// (along z: the axial view's), and a ring at the voxel.
    pub(in crate::app) fn draw_crosshair(&self, ui: &egui::Ui, rect: egui::Rect) {
        let (Some(cpu), Some(crosshair)) = (self.volumes.cpu.as_ref(), self.slices.crosshair) else { return };
        if !self.slices.open || self.compare.enabled {
            return;
        }
        let dims = cpu.volume.dims;
        let half = cpu.volume.box_half_extent();
        let centre = crosshair.clamped(dims).world(dims, half);
        let projection = ViewProjection::new(&self.params, rect, ui.ctx().pixels_per_point());
        let painter = ui.painter().with_clip_rect(rect);
        let reach = CROSSHAIR_REACH * half.max_element() as f64;
        for axis in Axis::ALL {
            let along = DVec3::AXES[axis.index()] * reach;
            if let (Some(p), Some(q)) = (projection.point(centre - along), projection.point(centre + along)) {
                painter.line_segment([p, q], Stroke::new(3.5, Color32::from_black_alpha(160)));
                painter.line_segment([p, q], Stroke::new(2.0, axis_colour(axis)));
            }
        }
        if let Some(c) = projection.point(centre) {
            painter.circle_stroke(c, 4.0, Stroke::new(3.0, Color32::from_black_alpha(180)));
            painter.circle_stroke(c, 4.0, Stroke::new(1.5, Color32::WHITE));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_click_sets_the_two_in_plane_axes_and_keeps_the_third() {
        let dims = [64, 32, 16];
        let mut c = Crosshair::centre(dims);
        assert_eq!(c.voxel, [32, 16, 8]);
        // An axial (z) slice has x right and y up.
        c.set_in_plane(&ViewMapping::voxel_order(Axis::Z), dims, [0.25, 0.75]);
        assert_eq!(c.voxel, [16, 8, 8]);
        // A coronal (y) slice has x right and z down.
        c.set_in_plane(&ViewMapping::voxel_order(Axis::Y), dims, [1.0, 0.0]);
        assert_eq!(c.voxel, [63, 8, 0]);
        // A sagittal (x) slice has z right and y up.
        c.set_in_plane(&ViewMapping::voxel_order(Axis::X), dims, [0.5, 0.0]);
        assert_eq!(c.voxel, [63, 31, 8]);
        // The sagittal view of an LAS volume: y growing leftwards, z up.
        let las = ViewMapping { axis: Axis::X, across: 1, across_reversed: true, down: 2, down_reversed: true };
        c.set_in_plane(&las, dims, [0.0, 0.0]);
        assert_eq!(c.voxel, [63, 31, 15], "the top left corner is the last y and z");
        c.set_in_plane(&las, dims, [0.9, 0.9]);
        assert_eq!(c.voxel, [63, 3, 1]);
    }

    #[test]
    fn steps_stay_inside_the_volume() {
        let dims = [4, 4, 3];
        let mut c = Crosshair::centre(dims);
        c.step(Axis::Z, 5, dims);
        assert_eq!(c.voxel[2], 2);
        c.step(Axis::Z, -10, dims);
        assert_eq!(c.voxel[2], 0);
        assert_eq!(Crosshair { voxel: [9, 9, 9] }.clamped(dims).voxel, [3, 3, 2]);
    }

    #[test]
    fn a_coarser_level_shows_the_texel_holding_the_voxel() {
        let c = Crosshair { voxel: [63, 17, 0] };
        let (dims, level) = ([64, 64, 64], [16, 16, 16]);
        assert_eq!(c.index_on_level(Axis::X, dims, level), 15);
        assert_eq!(c.index_on_level(Axis::Y, dims, level), 4);
        assert_eq!(c.index_on_level(Axis::Z, dims, dims), 0);
        // Odd dims: level 1 of 5 voxels is 2 texels wide; the last voxel is in the last texel.
        assert_eq!(Crosshair { voxel: [4, 0, 0] }.index_on_level(Axis::X, [5, 1, 1], [2, 1, 1]), 1);
    }

    #[test]
    fn the_readout_names_the_value_and_position() {
        let volume = Volume::scalar([2, 2, 1], vec![0.0, 1.5, 2.0, 3.0], "tiny");
        let text = readout(&volume, &Labels::default(), Crosshair { voxel: [1, 0, 0] });
        assert_eq!(text, "voxel (1, 0, 0), value 1.5");
        let world = Crosshair { voxel: [1, 1, 0] }.world([2, 2, 1], Vec3::ONE);
        assert_eq!(world, DVec3::new(0.5, 0.5, 0.0));
    }
}
