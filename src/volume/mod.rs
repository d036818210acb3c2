//! Volumes on the CPU: RGBA8 voxels with their dimensions and spacing (SPEC §1).
//!
//! Data flows one way: a file or generator makes a [`Volume`], the mip chain is
//! built from it ([`mips`]), and the GPU texture is uploaded from that chain.

pub mod formats;
pub mod house;
pub mod light_reach;
pub mod load;
pub mod macrocells;
pub mod mips;
pub mod skip_grids;
pub mod slices;

use glam::Vec3;

/// One RGBA8 voxel, straight (not premultiplied) colour, unorm.
pub type Voxel = [u8; 4];

/// An RGBA8 volume, x fastest, then y (up), then z.
#[derive(Clone, PartialEq)]
pub struct Volume {
    /// Voxels per axis, each >= 1.
    pub dims: [u32; 3],
    /// Size of one voxel in world units before normalisation (1 by default).
    pub spacing: Vec3,
    /// `dims[0] * dims[1] * dims[2]` voxels, `index = x + nx * (y + ny * z)`.
    pub voxels: Vec<Voxel>,
    /// Where the volume came from (a path or `builtin:house64`), for messages and UI.
    pub source: String,
}

impl std::fmt::Debug for Volume {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Volume")
            .field("dims", &self.dims)
            .field("spacing", &self.spacing)
            .field("source", &self.source)
            .finish_non_exhaustive()
    }
}

impl Volume {
    /// A volume from its voxels; panics if the voxel count does not match `dims`
    /// (loaders check sizes and return errors before they get here).
    pub fn new(dims: [u32; 3], voxels: Vec<Voxel>, source: impl Into<String>) -> Self {
        assert!(dims.iter().all(|&d| d >= 1), "volume dims must be >= 1: {dims:?}");
        assert_eq!(voxel_count(dims), voxels.len(), "voxel count does not match dims {dims:?}");
        Self { dims, spacing: Vec3::ONE, voxels, source: source.into() }
    }

    #[inline]
    pub fn index(&self, x: u32, y: u32, z: u32) -> usize {
        x as usize + self.dims[0] as usize * (y as usize + self.dims[1] as usize * z as usize)
    }

    #[inline]
    pub fn get(&self, x: u32, y: u32, z: u32) -> Voxel {
        self.voxels[self.index(x, y, z)]
    }

    /// Bytes of level 0 (RGBA8).
    pub fn size_bytes(&self) -> usize {
        self.voxels.len() * 4
    }

    /// Half extents of the world box `[-h, h]`: `h = extent / max(extent)`, `extent = dims * spacing`.
    pub fn box_half_extent(&self) -> Vec3 {
        let extent = Vec3::new(self.dims[0] as f32, self.dims[1] as f32, self.dims[2] as f32) * self.spacing;
        extent / extent.max_element()
    }

    /// The volume scaled up `k` times by nearest neighbour: voxel (x, y, z) of
    /// the result is voxel (x / k, y / k, z / k) of `self` (benchmark scenes).
    pub fn upsample_nearest(&self, k: u32) -> Volume {
        assert!(k >= 1);
        let dims = self.dims.map(|n| n * k);
        let mut voxels = Vec::with_capacity(voxel_count(dims));
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    voxels.push(self.get(x / k, y / k, z / k));
                }
            }
        }
        let mut v = Volume::new(dims, voxels, format!("{} (x{k} nearest)", self.source));
        v.spacing = self.spacing;
        v
    }

    /// Number of mip levels of the full chain down to 1x1x1.
    pub fn mip_level_count(&self) -> u32 {
        mips::level_count(self.dims)
    }
}

/// `nx * ny * nz` as usize.
pub fn voxel_count(dims: [u32; 3]) -> usize {
    dims.iter().map(|&d| d as usize).product()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upsampling_repeats_voxels() {
        let v = Volume::new([2, 1, 1], vec![[1, 2, 3, 4], [5, 6, 7, 8]], "v");
        let u = v.upsample_nearest(3);
        assert_eq!(u.dims, [6, 3, 3]);
        assert_eq!(u.get(2, 2, 2), [1, 2, 3, 4]);
        assert_eq!(u.get(3, 0, 1), [5, 6, 7, 8]);
        assert_eq!(u.box_half_extent(), v.box_half_extent());
    }
}
