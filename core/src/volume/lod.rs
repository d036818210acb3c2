//! SPEC §9 `lod = "auto"`: a frame drawn from the mip level whose voxel
//! covers about one pixel, instead of level 0.
//!
//! The level is one per frame, chosen where the camera looks: at the box's
//! centre, a pixel spans `2 tan(fov / 2) d / height` world units (`d` the
//! eye's distance to the centre), and level `L` has voxels `2^L` times
//! level 0's largest side. `L = floor(log2(pixel / voxel))`, clamped to the
//! chain: the coarsest level whose voxel is at most a pixel (between half
//! a pixel and one), so `auto` never blurs past the image's own grid. The
//! frame then renders level `L` as a volume of its own ([`level_volume`]):
//! its texels, in the same world box, classified by the
//! full volume's value range, so a TF over the data's range means the same
//! thing at every level. Every renderer (GPU, CPU reference, streamed) draws
//! that volume by SPEC §1-8, so an `auto` image is reproducible anywhere.
//! The workbench's coarse preview of a large load is such a level volume too.

use glam::Vec3;

use super::mips::{LevelRef, MipChain, Texels};
use super::stream::{COARSE_BASE, StreamedVolume};
use super::{ScalarData, ScalarValues, Volume};
use crate::camera::Camera;

/// The level `lod = "auto"` draws a volume of `dims` voxels of `spacing` at
/// with `camera`, for an image `height` pixels tall; `level_count` levels.
pub fn auto_level(camera: &Camera, dims: [u32; 3], spacing: Vec3, height: u32, level_count: u32) -> u32 {
    let half = super::box_half_extent(dims, spacing);
    let voxel = (0..3).map(|a| 2.0 * half[a] as f64 / dims[a] as f64).fold(0.0, f64::max);
    let eye_to_centre = crate::camera::CameraFrame::new(camera, 1, height.max(1)).eye.length();
    let tan_half_fov = (0.5 * (camera.fov_y_deg as f64).to_radians()).tan();
    let pixel = 2.0 * tan_half_fov * eye_to_centre / height.max(1) as f64;
    // A ratio of exactly 2^L (tan 45 degrees rounds below 1) is level L.
    let level = ((pixel / voxel).log2() + 1e-9).floor();
    if level.is_nan() || level <= 0.0 { 0 } else { (level as u32).min(level_count.saturating_sub(1)) }
}

/// Per-axis spacing that gives `level_dims` voxels the world box of `dims`
/// voxels of `spacing` (a level's dims are `n >> L`, which drops the odd
/// voxel of an axis: its voxels grow a little so the box stays the same).
pub fn level_spacing(dims: [u32; 3], spacing: Vec3, level_dims: [u32; 3]) -> Vec3 {
    Vec3::new(
        spacing.x * dims[0] as f32 / level_dims[0] as f32,
        spacing.y * dims[1] as f32 / level_dims[1] as f32,
        spacing.z * dims[2] as f32 / level_dims[2] as f32,
    )
}

/// Level `level` of `volume` as a volume of its own: its texels, the world
/// box of `volume`, and for a scalar volume the data range of `volume` (its
/// means span less: the TF's default range must not move). Level 0 is a
/// clone. The label volume and the other frames of a 4D volume are not
/// carried (callers keep level 0 for those).
pub fn level_volume(volume: &Volume, mips: &MipChain, level: u32) -> Volume {
    if level == 0 {
        return volume.clone();
    }
    let texels = mips.level(volume, level);
    let mut out = from_level(&volume.source, texels, volume.data_range());
    out.spacing = level_spacing(volume.dims, volume.spacing, texels.dims);
    out.notes = volume.notes.clone();
    out.display = volume.display;
    out.orientation = volume.orientation;
    out
}

/// Level `level` of a streamed volume as a volume of its own, as
/// [`level_volume`] makes it; `None` for a level finer than those it holds
/// whole ([`COARSE_BASE`] and on).
pub fn streamed_level_volume(streamed: &StreamedVolume, level: u32) -> Option<Volume> {
    let texels = streamed.coarse.get(level.checked_sub(COARSE_BASE)? as usize)?.as_ref();
    let mut out = from_level(&streamed.source, texels, Some(streamed.range));
    out.spacing = level_spacing(streamed.dims, streamed.spacing, texels.dims);
    Some(out)
}

/// A volume of `level`'s texels named `source` (spacing 1), with the
/// data range `range` for scalar texels.
fn from_level(source: &str, level: LevelRef<'_>, range: Option<[f32; 2]>) -> Volume {
    let source = source.to_owned();
    match level.texels {
        Texels::Rgba8(voxels) => Volume::new(level.dims, voxels.to_vec(), source),
        Texels::Scalar(values) => match range {
            // f32, as a level's means are (not whole, so no 16-bit codes),
            // over the whole volume's range.
            Some(range) => {
                let data = ScalarData { values: ScalarValues::F32(values.to_vec()), range, fits_16_bits: false };
                Volume::from_scalar_data(level.dims, data, source)
            }
            None => Volume::scalar(level.dims, values.to_vec(), source),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_level_is_where_a_voxel_covers_about_a_pixel() {
        let camera = Camera::default(); // distance 3, fov 90: a pixel spans 6 / height at the centre
        let dims = [512, 512, 512]; // voxels of 2 / 512
        let levels = 10;
        // 6 / h over 2 / 512 = 1536 / h: h = 1536 -> 1 (level 0), 768 -> 2 (1), 384 -> 4 (2).
        assert_eq!(auto_level(&camera, dims, Vec3::ONE, 1536, levels), 0);
        assert_eq!(auto_level(&camera, dims, Vec3::ONE, 768, levels), 1);
        assert_eq!(auto_level(&camera, dims, Vec3::ONE, 384, levels), 2);
        assert_eq!(auto_level(&camera, dims, Vec3::ONE, 512, levels), 1, "3 voxels a pixel: level 1's are 2, level 2's would be 4");
        assert_eq!(auto_level(&camera, dims, Vec3::ONE, 4096, levels), 0, "voxels bigger than pixels read level 0");
        assert_eq!(auto_level(&camera, dims, Vec3::ONE, 1, levels), levels - 1, "clamped to the chain");
        // Thick slices: the largest side counts (1 / 32 here), since every
        // level halves every axis and z would go coarser still.
        assert_eq!(auto_level(&camera, [512, 512, 64], Vec3::new(1.0, 1.0, 8.0), 384, levels), 0);
        assert_eq!(auto_level(&camera, [512, 512, 64], Vec3::new(1.0, 1.0, 8.0), 96, levels), 1);
    }

    #[test]
    fn a_level_volume_keeps_the_box_and_the_data_range() {
        let dims = [9, 8, 7];
        let values: Vec<f32> = (0..9 * 8 * 7).map(|i| (i % 13) as f32 * 10.0 - 20.0).collect();
        let mut volume = Volume::scalar(dims, values, "v");
        volume.spacing = Vec3::new(1.0, 2.0, 0.5);
        let mips = MipChain::build(&volume);
        let level = level_volume(&volume, &mips, 1);
        assert_eq!(level.dims, [4, 4, 3]);
        assert!((level.box_half_extent() - volume.box_half_extent()).abs().max_element() < 1e-6);
        assert_eq!(level.data_range(), volume.data_range());
        let level_mips = MipChain::build(&level);
        assert_eq!(level_mips.level(&level, 0).values(), mips.level(&volume, 1).values());
        assert!(level_volume(&volume, &mips, 0) == volume);
    }
}
