//! Where the slice views go: their names and order, the size of each
//! slice's image with the voxel spacing's aspect, and the mapping between
//! a slice image on screen and the volume's texture coordinates. Geometry
//! only, so it is tested without a window.

use egui::{Pos2, Rect, Vec2};
use glam::DVec3;

use crate::volume::slices::Axis;

/// The slice views from top to bottom: axial, coronal, sagittal.
pub const VIEW_AXES: [Axis; 3] = [Axis::Z, Axis::Y, Axis::X];

/// The view's name for a slice along `axis` (the volume's axes, not the
/// patient's: an orientation read from the file is not applied yet).
pub fn view_name(axis: Axis) -> &'static str {
    match axis {
        Axis::Z => "Axial",
        Axis::Y => "Coronal",
        Axis::X => "Sagittal",
    }
}

/// Width and height in world units of a slice along `axis` of a volume with
/// `dims` voxels of `spacing`: what its image's aspect must be.
pub fn plane_extent(dims: [u32; 3], spacing: glam::Vec3, axis: Axis) -> Vec2 {
    let (col, row, _) = axis.plane();
    Vec2::new(dims[col] as f32 * spacing[col], dims[row] as f32 * spacing[row])
}

/// The largest rect of `extent`'s aspect inside `area`, centred in it.
pub fn fit(area: Rect, extent: Vec2) -> Rect {
    if extent.x <= 0.0 || extent.y <= 0.0 || area.width() <= 0.0 || area.height() <= 0.0 {
        return Rect::from_center_size(area.center(), Vec2::ZERO);
    }
    let scale = (area.width() / extent.x).min(area.height() / extent.y);
    Rect::from_center_size(area.center(), extent * scale)
}

/// Where `pos` is in `image` as fractions (column, row from the top),
/// clamped into the image.
pub fn uv_in(image: Rect, pos: Pos2) -> [f64; 2] {
    let uv = (pos - image.min) / image.size();
    [uv.x.clamp(0.0, 1.0) as f64, uv.y.clamp(0.0, 1.0) as f64]
}

/// Where texture coordinates `uvw` appear in an `axis` slice drawn in
/// `image` (their component along `axis` is dropped).
pub fn screen_of(image: Rect, axis: Axis, uvw: DVec3) -> Pos2 {
    let (col, row, up) = axis.plane();
    let v = if up { 1.0 - uvw[row] } else { uvw[row] };
    image.min + Vec2::new(uvw[col] as f32, v as f32) * image.size()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slice_keeps_the_aspect_of_its_voxels() {
        // 64 x 64 voxels of 1 x 2 mm: twice as tall as wide.
        let extent = plane_extent([64, 64, 10], glam::Vec3::new(1.0, 2.0, 3.0), Axis::Z);
        assert_eq!(extent, Vec2::new(64.0, 128.0));
        let rect = fit(Rect::from_min_size(Pos2::ZERO, Vec2::new(300.0, 200.0)), extent);
        assert_eq!(rect.size(), Vec2::new(100.0, 200.0));
        assert_eq!(rect.center(), Pos2::new(150.0, 100.0));
        // A sagittal slice has z across.
        assert_eq!(plane_extent([64, 64, 10], glam::Vec3::new(1.0, 2.0, 3.0), Axis::X), Vec2::new(30.0, 128.0));
        assert_eq!(fit(Rect::from_min_size(Pos2::ZERO, Vec2::ZERO), extent).size(), Vec2::ZERO);
    }

    #[test]
    fn screen_and_uv_agree() {
        let image = Rect::from_min_size(Pos2::new(10.0, 20.0), Vec2::new(100.0, 50.0));
        // Axial: x right, y up, so texture y = 1 is the top row.
        assert_eq!(screen_of(image, Axis::Z, DVec3::new(0.25, 1.0, 0.7)), Pos2::new(35.0, 20.0));
        // Coronal: x right, z down.
        assert_eq!(screen_of(image, Axis::Y, DVec3::new(1.0, 0.3, 0.2)), Pos2::new(110.0, 30.0));
        assert_eq!(uv_in(image, Pos2::new(60.0, 45.0)), [0.5, 0.5]);
        assert_eq!(uv_in(image, Pos2::new(0.0, 500.0)), [0.0, 1.0]);
    }
}
