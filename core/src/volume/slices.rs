//! Axis-aligned slices of any mip level as images, for the volume and mip
//! viewer: what the shadow ray of stage 5 actually reads at level M.
//!
//! Orientation: a z slice has x to the right and y up (as the course camera
//! sees the volume); an x slice has z to the right and y up; a y slice has x to
//! the right and z down (seen from above with the course camera behind).

use image::RgbaImage;

use super::mips::{LevelRef, MipChain, Texels, level_dims};
use super::{Volume, voxel_count};
use crate::transfer::Transfer;

/// The axis a slice is perpendicular to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub const ALL: [Axis; 3] = [Axis::X, Axis::Y, Axis::Z];

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn name(self) -> &'static str {
        ["x", "y", "z"][self.index()]
    }

    /// The volume axes along the image's columns and rows, and whether rows
    /// run against their axis (y is drawn up).
    pub fn plane(self) -> (usize, usize, bool) {
        match self {
            Axis::X => (2, 1, true),
            Axis::Y => (0, 2, false),
            Axis::Z => (0, 1, true),
        }
    }

    /// "x right, y up" style caption of the image axes.
    pub fn plane_caption(self) -> String {
        let (col, row, up) = self.plane();
        let names = ["x", "y", "z"];
        format!("{} right, {} {}", names[col], names[row], if up { "up" } else { "down" })
    }
}

/// What a slice image shows of each texel (a scalar texel through the TF,
/// or its TF position as windowed grey).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SliceChannel {
    /// Straight colour, alpha ignored.
    Rgb,
    /// Alpha as grey.
    Alpha,
    /// Colour times alpha: what the texel adds when composited over black.
    Premultiplied,
    /// A scalar volume's data value as grey over the TF range (window/level).
    Windowed,
}

impl SliceChannel {
    pub const ALL: [SliceChannel; 4] = [SliceChannel::Rgb, SliceChannel::Alpha, SliceChannel::Premultiplied, SliceChannel::Windowed];

    pub fn name(self) -> &'static str {
        match self {
            SliceChannel::Rgb => "RGB",
            SliceChannel::Alpha => "alpha",
            SliceChannel::Premultiplied => "premultiplied",
            SliceChannel::Windowed => "data, windowed grey",
        }
    }

    /// The displayed RGB of one texel.
    pub fn shade(self, texel: [u8; 4]) -> [u8; 3] {
        match self {
            SliceChannel::Rgb => [texel[0], texel[1], texel[2]],
            SliceChannel::Alpha => [texel[3]; 3],
            SliceChannel::Premultiplied => [0, 1, 2].map(|c| ((texel[c] as u32 * texel[3] as u32 + 127) / 255) as u8),
            // An RGBA texel has no data value: its alpha.
            SliceChannel::Windowed => [texel[3]; 3],
        }
    }
}

/// How a scalar texel is shown: through `transfer` over its effective `range`.
#[derive(Clone, Copy)]
pub struct ScalarView<'a> {
    pub transfer: &'a Transfer,
    pub range: [f32; 2],
}

/// The displayed RGB of texel (x, y, z) of `level`: an RGBA texel as
/// [`SliceChannel::shade`] shows it; a scalar one classified by the TF (its
/// straight rgb and alpha as bytes), or for [`SliceChannel::Windowed`] its TF
/// position as grey.
pub fn texel_rgb(level: LevelRef<'_>, x: u32, y: u32, z: u32, channel: SliceChannel, scalar: Option<ScalarView<'_>>) -> [u8; 3] {
    match (level.texels, scalar) {
        (Texels::Scalar(_), Some(view)) => {
            let position = Transfer::position(view.range, level.value(x, y, z));
            if channel == SliceChannel::Windowed {
                return [(position * 255.0).round() as u8; 3];
            }
            let rgb = view.transfer.rgb_at(position);
            let byte = |c: f32| (c.clamp(0.0, 1.0) * 255.0).round() as u8;
            channel.shade([byte(rgb.x), byte(rgb.y), byte(rgb.z), byte(view.transfer.alpha_at(position))])
        }
        (Texels::Scalar(_), None) => panic!("a scalar slice needs its transfer function"),
        (Texels::Rgba8(_), _) => channel.shade(level.get(x, y, z)),
    }
}

/// Width and height of a slice of a level with `dims`.
pub fn slice_size(dims: [u32; 3], axis: Axis) -> [u32; 2] {
    let (col, row, _) = axis.plane();
    [dims[col], dims[row]]
}

/// The texel at image pixel (col, row) of slice `index` along `axis`.
pub fn texel_at(dims: [u32; 3], axis: Axis, index: u32, col: u32, row: u32) -> [u32; 3] {
    let (c, r, up) = axis.plane();
    let mut texel = [0; 3];
    texel[axis.index()] = index;
    texel[c] = col;
    texel[r] = if up { dims[r] - 1 - row } else { row };
    texel
}

/// Slice `index` (clamped to the level) along `axis` of `level` as an opaque
/// image (`scalar`: how a scalar level's values are shown).
pub fn slice_image(level: LevelRef<'_>, axis: Axis, index: u32, channel: SliceChannel, scalar: Option<ScalarView<'_>>) -> RgbaImage {
    let index = index.min(level.dims[axis.index()] - 1);
    let [w, h] = slice_size(level.dims, axis);
    RgbaImage::from_fn(w, h, |col, row| {
        let [x, y, z] = texel_at(level.dims, axis, index, col, row);
        let [r, g, b] = texel_rgb(level, x, y, z, channel, scalar);
        image::Rgba([r, g, b, 255])
    })
}

/// One mip level's size, for the level table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LevelInfo {
    pub level: u32,
    pub dims: [u32; 3],
    /// RGBA8 bytes of the level.
    pub bytes: usize,
    /// How many level-0 voxels one texel of this level covers per axis.
    pub voxels_per_texel: u32,
}

/// Every level of the chain of `volume`, level 0 first.
pub fn level_table(volume: &Volume, mips: &MipChain) -> Vec<LevelInfo> {
    (0..mips.level_count())
        .map(|level| {
            let dims = level_dims(volume.dims, level);
            let texel_bytes = if volume.is_scalar() { 2 } else { 4 };
            LevelInfo { level, dims, bytes: voxel_count(dims) * texel_bytes, voxels_per_texel: 1 << level }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 8x4x6 volume whose every voxel encodes its coordinates.
    fn coded() -> Volume {
        let dims = [8, 4, 6];
        let mut voxels = Vec::new();
        for z in 0..6u8 {
            for y in 0..4u8 {
                for x in 0..8u8 {
                    voxels.push([x * 30, y * 60, z * 40, 10 + x + 8 * y + 32 * z]);
                }
            }
        }
        Volume::new(dims, voxels, "coded")
    }

    #[test]
    fn slices_read_the_level_in_the_documented_orientation() {
        let volume = coded();
        let mips = MipChain::build(&volume);
        let level = mips.level(&volume, 0);
        let z = slice_image(level, Axis::Z, 2, SliceChannel::Rgb, None);
        assert_eq!(z.dimensions(), (8, 4));
        // Top-left of a z slice is x = 0, y = top.
        assert_eq!(z.get_pixel(0, 0).0, [0, 180, 80, 255]);
        assert_eq!(z.get_pixel(7, 3).0, [210, 0, 80, 255]);
        let x = slice_image(level, Axis::X, 5, SliceChannel::Alpha, None);
        assert_eq!(x.dimensions(), (6, 4));
        let v = volume.get(5, 3, 4)[3];
        assert_eq!(x.get_pixel(4, 0).0, [v, v, v, 255]);
        let y = slice_image(level, Axis::Y, 1, SliceChannel::Rgb, None);
        assert_eq!(y.dimensions(), (8, 6));
        assert_eq!(y.get_pixel(3, 5).0, [90, 60, 200, 255]);
    }

    #[test]
    fn every_pixel_of_every_slice_of_every_level_is_its_mip_texel() {
        let volume = coded();
        let mips = MipChain::build(&volume);
        for k in 0..mips.level_count() {
            let level = mips.level(&volume, k);
            for axis in Axis::ALL {
                for index in 0..level.dims[axis.index()] {
                    for channel in SliceChannel::ALL {
                        let image = slice_image(level, axis, index, channel, None);
                        for (col, row, px) in image.enumerate_pixels() {
                            let [x, y, z] = texel_at(level.dims, axis, index, col, row);
                            assert_eq!(&px.0[..3], &channel.shade(level.get(x, y, z)), "level {k} {axis:?} {index} ({col}, {row})");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn premultiplied_rounds_to_nearest() {
        assert_eq!(SliceChannel::Premultiplied.shade([255, 128, 0, 128]), [128, 64, 0]);
        assert_eq!(SliceChannel::Premultiplied.shade([200, 100, 50, 255]), [200, 100, 50]);
        assert_eq!(SliceChannel::Premultiplied.shade([200, 100, 50, 0]), [0, 0, 0]);
    }

    #[test]
    fn level_table_lists_the_chain() {
        let volume = coded();
        let mips = MipChain::build(&volume);
        let table = level_table(&volume, &mips);
        assert_eq!(table.len(), 4);
        assert_eq!(table[0].dims, [8, 4, 6]);
        assert_eq!(table[0].bytes, 8 * 4 * 6 * 4);
        assert_eq!(table[1].dims, [4, 2, 3]);
        assert_eq!(table[3].dims, [1, 1, 1]);
        assert_eq!(table[3].bytes, 4);
        for (info, k) in table.iter().zip(0..) {
            assert_eq!(info.dims, mips.level(&volume, k).dims);
        }
    }
}
