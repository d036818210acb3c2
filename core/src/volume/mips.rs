//! The mip chain of SPEC §1, computed on the CPU so every renderer sees the
//! same coarse levels: level k has `max(1, n >> k)` texels per axis and texel i
//! is the rounded mean `(sum + 4) >> 3` of the 2x2x2 block at
//! `min(2i + d, n_{k-1} - 1)` of level k-1, on straight (not premultiplied)
//! bytes; for a scalar volume (SPEC §6) the mean of the block's data values in
//! floating point, not rounded.

use rayon::prelude::*;

use super::{ValuesRef, Volume, Voxel, VoxelData, voxel_count};

/// Number of levels of the full chain down to 1x1x1: `floor(log2(max dim)) + 1`.
pub fn level_count(dims: [u32; 3]) -> u32 {
    let max = dims.iter().copied().max().unwrap_or(1).max(1);
    32 - max.leading_zeros()
}

/// Dims of level `k` of a volume with level-0 dims `dims`.
pub fn level_dims(dims: [u32; 3], k: u32) -> [u32; 3] {
    dims.map(|n| (n >> k.min(31)).max(1))
}

/// One level's texels, borrowed.
#[derive(Clone, Copy)]
pub enum Texels<'a> {
    Rgba8(&'a [Voxel]),
    /// Data values: level 0 of most scalar volumes as u16 codes, coarser levels as f32.
    Scalar(ValuesRef<'a>),
}

/// One level, borrowed: level 0 is the volume itself.
#[derive(Clone, Copy)]
pub struct LevelRef<'a> {
    pub dims: [u32; 3],
    pub texels: Texels<'a>,
}

impl<'a> LevelRef<'a> {
    /// An RGBA level.
    pub fn rgba(dims: [u32; 3], voxels: &'a [Voxel]) -> Self {
        Self { dims, texels: Texels::Rgba8(voxels) }
    }

    #[inline]
    pub fn index(&self, x: u32, y: u32, z: u32) -> usize {
        x as usize + self.dims[0] as usize * (y as usize + self.dims[1] as usize * z as usize)
    }

    /// The RGBA texels; panics for a scalar level (callers that handle both
    /// match on [`Self::texels`]).
    #[inline]
    pub fn voxels(&self) -> &'a [Voxel] {
        match self.texels {
            Texels::Rgba8(v) => v,
            Texels::Scalar(_) => panic!("RGBA texels asked of a scalar level"),
        }
    }

    /// The data values; panics for an RGBA level.
    #[inline]
    pub fn values(&self) -> ValuesRef<'a> {
        match self.texels {
            Texels::Scalar(v) => v,
            Texels::Rgba8(_) => panic!("data values asked of an RGBA level"),
        }
    }

    /// The RGBA texel at (x, y, z) of an RGBA level.
    #[inline]
    pub fn get(&self, x: u32, y: u32, z: u32) -> Voxel {
        self.voxels()[self.index(x, y, z)]
    }

    /// The data value at (x, y, z) of a scalar level.
    #[inline]
    pub fn value(&self, x: u32, y: u32, z: u32) -> f32 {
        self.values().get(self.index(x, y, z))
    }
}

/// An owned coarse level's texels.
#[derive(Clone, Debug, PartialEq)]
pub enum LevelTexels {
    Rgba8(Vec<Voxel>),
    Scalar(Vec<f32>),
}

/// An owned coarse level (k >= 1).
#[derive(Clone, Debug, PartialEq)]
pub struct MipLevel {
    pub dims: [u32; 3],
    pub texels: LevelTexels,
}

impl MipLevel {
    pub fn as_ref(&self) -> LevelRef<'_> {
        let texels = match &self.texels {
            LevelTexels::Rgba8(v) => Texels::Rgba8(v),
            LevelTexels::Scalar(v) => Texels::Scalar(ValuesRef::F32(v)),
        };
        LevelRef { dims: self.dims, texels }
    }
}

/// Level 0 of a volume, borrowed.
pub fn level0(volume: &Volume) -> LevelRef<'_> {
    let texels = match &volume.data {
        VoxelData::Rgba8(v) => Texels::Rgba8(v),
        VoxelData::Scalar(s) => Texels::Scalar(s.values.as_ref()),
    };
    LevelRef { dims: volume.dims, texels }
}

/// Levels 1.. of a volume's chain (level 0 stays in the [`Volume`]).
#[derive(Clone, Debug, PartialEq)]
pub struct MipChain {
    coarser: Vec<MipLevel>,
}

impl MipChain {
    pub fn build(volume: &Volume) -> Self {
        let count = volume.mip_level_count();
        let mut coarser: Vec<MipLevel> = Vec::with_capacity(count.saturating_sub(1) as usize);
        for _ in 1..count {
            let finer = match coarser.last() {
                Some(level) => level.as_ref(),
                None => level0(volume),
            };
            let next = match finer.texels {
                Texels::Rgba8(_) => downsample(finer),
                Texels::Scalar(_) => downsample_scalar(finer),
            };
            coarser.push(next);
        }
        Self { coarser }
    }

    /// Total number of levels, level 0 included.
    pub fn level_count(&self) -> u32 {
        self.coarser.len() as u32 + 1
    }

    /// Level `k` (clamped to the last level).
    pub fn level<'a>(&'a self, volume: &'a Volume, k: u32) -> LevelRef<'a> {
        let k = k.min(self.coarser.len() as u32);
        if k == 0 { level0(volume) } else { self.coarser[k as usize - 1].as_ref() }
    }
}

/// The 2x2x2 blocks of `finer` (SPEC §1: texel i of the coarser level reads
/// `min(2i + d, n - 1)`, d in {0, 1}, per axis): for each coarser texel in
/// raster order (slices in parallel), `block(xs, ys, zs)` gives its value.
fn downsample_blocks<T: Copy + Default + Send>(
    finer_dims: [u32; 3],
    block: impl Fn([u32; 2], [u32; 2], [u32; 2]) -> T + Sync,
) -> ([u32; 3], Vec<T>) {
    let [fx, fy, fz] = finer_dims;
    let dims = [(fx / 2).max(1), (fy / 2).max(1), (fz / 2).max(1)];
    let [nx, ny, _] = dims;
    let mut texels = vec![T::default(); voxel_count(dims)];
    texels.par_chunks_mut(nx as usize * ny as usize).enumerate().for_each(|(z, slice)| {
        let z = z as u32;
        let zs = [(2 * z).min(fz - 1), (2 * z + 1).min(fz - 1)];
        for y in 0..ny {
            let ys = [(2 * y).min(fy - 1), (2 * y + 1).min(fy - 1)];
            for x in 0..nx {
                let xs = [(2 * x).min(fx - 1), (2 * x + 1).min(fx - 1)];
                slice[(x + nx * y) as usize] = block(xs, ys, zs);
            }
        }
    });
    (dims, texels)
}

/// The next coarser level of `finer` (SPEC §1): the rounded mean of each
/// block's straight bytes.
pub fn downsample(finer: LevelRef<'_>) -> MipLevel {
    let (dims, voxels) = downsample_blocks(finer.dims, |xs, ys, zs| {
        let mut sum = [0u32; 4];
        for &zz in &zs {
            for &yy in &ys {
                for &xx in &xs {
                    let v = finer.get(xx, yy, zz);
                    for c in 0..4 {
                        sum[c] += v[c] as u32;
                    }
                }
            }
        }
        sum.map(|s| ((s + 4) >> 3) as u8)
    });
    MipLevel { dims, texels: LevelTexels::Rgba8(voxels) }
}

/// The next coarser level of a scalar `finer` (SPEC §6): the mean of each
/// 2x2x2 block's data values, summed in f64 and not rounded.
pub fn downsample_scalar(finer: LevelRef<'_>) -> MipLevel {
    // One loop per form of the values (a match per value costs level 0 of a
    // large volume about a sixth of the chain's time).
    let (dims, values) = match finer.values() {
        ValuesRef::F32(v) => block_means(finer, |i| v[i]),
        ValuesRef::Codes { base, codes } => block_means(finer, |i| base + codes[i] as f32),
    };
    MipLevel { dims, texels: LevelTexels::Scalar(values) }
}

/// The mean of each 2x2x2 block of `finer`, whose value at index i is `value(i)`.
fn block_means(finer: LevelRef<'_>, value: impl Fn(usize) -> f32 + Sync) -> ([u32; 3], Vec<f32>) {
    downsample_blocks(finer.dims, |xs, ys, zs| {
        let mut sum = 0f64;
        for &zz in &zs {
            for &yy in &ys {
                for &xx in &xs {
                    sum += value(finer.index(xx, yy, zz)) as f64;
                }
            }
        }
        (sum / 8.0) as f32
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SPEC §1 written out directly and recursively, one texel at a time.
    fn direct_texel(volume: &Volume, k: u32, x: u32, y: u32, z: u32, c: usize) -> u32 {
        if k == 0 {
            return volume.get(x, y, z)[c] as u32;
        }
        let finer = level_dims(volume.dims, k - 1);
        let mut sum = 0;
        for d in 0..8u32 {
            let xs = (2 * x + (d & 1)).min(finer[0] - 1);
            let ys = (2 * y + ((d >> 1) & 1)).min(finer[1] - 1);
            let zs = (2 * z + ((d >> 2) & 1)).min(finer[2] - 1);
            sum += direct_texel(volume, k - 1, xs, ys, zs, c);
        }
        (sum + 4) >> 3
    }

    fn pattern_volume(dims: [u32; 3]) -> Volume {
        let voxels = (0..voxel_count(dims) as u32)
            .map(|i| {
                let h = i.wrapping_mul(2654435761);
                [(h >> 24) as u8, (h >> 16) as u8, (h >> 8) as u8, (i % 251) as u8]
            })
            .collect();
        Volume::new(dims, voxels, "pattern")
    }

    #[test]
    fn level_counts_and_dims() {
        assert_eq!(level_count([1, 1, 1]), 1);
        assert_eq!(level_count([64, 64, 64]), 7);
        assert_eq!(level_count([64, 64, 32]), 7);
        assert_eq!(level_count([5, 3, 7]), 3);
        assert_eq!(level_dims([64, 64, 32], 6), [1, 1, 1]);
        assert_eq!(level_dims([64, 64, 32], 5), [2, 2, 1]);
        assert_eq!(level_dims([5, 3, 7], 1), [2, 1, 3]);
    }

    #[test]
    fn chain_matches_direct_computation() {
        for dims in [[8, 8, 8], [5, 3, 7], [16, 4, 9], [1, 6, 2]] {
            let volume = pattern_volume(dims);
            let chain = MipChain::build(&volume);
            assert_eq!(chain.level_count(), level_count(dims));
            for k in 0..chain.level_count() {
                let level = chain.level(&volume, k);
                assert_eq!(level.dims, level_dims(dims, k), "dims of level {k} of {dims:?}");
                for z in 0..level.dims[2] {
                    for y in 0..level.dims[1] {
                        for x in 0..level.dims[0] {
                            let got = level.get(x, y, z);
                            for (c, &value) in got.iter().enumerate() {
                                assert_eq!(
                                    value as u32,
                                    direct_texel(&volume, k, x, y, z, c),
                                    "{dims:?} level {k} ({x},{y},{z}) channel {c}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn rounds_half_up_on_straight_bytes() {
        // 2x2x2 block: four 1s and four 0s -> (4 + 4) >> 3 = 1; alpha 0 does not darken rgb.
        let mut voxels = vec![[0u8, 0, 0, 0]; 8];
        for v in voxels.iter_mut().take(4) {
            *v = [1, 255, 3, 0];
        }
        let volume = Volume::new([2, 2, 2], voxels, "block");
        let chain = MipChain::build(&volume);
        assert_eq!(chain.level(&volume, 1).get(0, 0, 0), [1, 128, 2, 0]);
    }

    #[test]
    fn scalar_levels_are_unrounded_means() {
        // 3x2x2: level 1 is 1x1x1 and reads x in {0, 1} only (x = 2 is not read).
        let values = vec![1.0, 2.0, 100.0, 4.0, 5.0, 100.0, -1.0, 0.5, 100.0, 7.0, 3.0, 100.0];
        let volume = Volume::scalar([3, 2, 2], values, "block");
        let chain = MipChain::build(&volume);
        assert_eq!(chain.level_count(), 2);
        let mean = (1.0 + 2.0 + 4.0 + 5.0 - 1.0 + 0.5 + 7.0 + 3.0) / 8.0;
        assert_eq!(chain.level(&volume, 1).value(0, 0, 0), mean);
        assert_eq!(chain.level(&volume, 0).value(2, 1, 1), 100.0);
    }
}
