//! The GPU side of out-of-core rendering ([`super::slabs`]): one slab
//! texture for level 0 and one for the labels, rewritten for each pass from
//! the level's encoded texels, which stay on the CPU ([`Level0Texels`]).

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use super::slabs::{SlabLayout, SlabPass};
use super::texels::{PieceWriter, ScalarEncoding, planes_per_piece, texture_3d};
use crate::cut::labels::LabelVolume;
use crate::volume::formats::FormatError;
use crate::volume::stream::PlaneSource;

/// Where a slab's level-0 texels come from.
pub enum Level0Texels {
    /// All of them, encoded, in RAM.
    InRam(Vec<u8>),
    /// Read from the source when a slab needs them and encoded then; the
    /// slabs read last are kept while they fit the cache.
    Streamed { source: Arc<dyn PlaneSource>, encoding: ScalarEncoding, cache: Mutex<SlabCache> },
}

/// A slab's planes `(origin, held)` and their encoded texels.
type CachedSlab = ((u32, u32), Arc<Vec<u8>>);

/// The encoded slabs read last, newest first, within `budget` bytes.
pub struct SlabCache {
    slabs: VecDeque<CachedSlab>,
    budget: u64,
    /// Slabs found here, and slabs read from the source.
    pub hits: u64,
    pub misses: u64,
}

impl Level0Texels {
    /// Texels read from `source`, with a cache of `cache_bytes`.
    pub fn streamed(source: Arc<dyn PlaneSource>, encoding: ScalarEncoding, cache_bytes: u64) -> Self {
        let cache = SlabCache { slabs: VecDeque::new(), budget: cache_bytes, hits: 0, misses: 0 };
        Level0Texels::Streamed { source, encoding, cache: Mutex::new(cache) }
    }

    /// Planes `[origin, origin + held)`, encoded, handed to `put` a piece
    /// of at most `piece` planes at a time with the piece's first plane
    /// (from `origin`): a streamed slab is read, encoded and uploaded piece
    /// by piece, so that no more than a piece of it is in RAM as f32 (the
    /// whole slab is kept, encoded, only when the cache can hold it).
    fn each_piece(
        &self,
        (origin, held): (u32, u32),
        plane_bytes: usize,
        piece: u32,
        mut put: impl FnMut(u32, &[u8]),
    ) -> Result<(), FormatError> {
        let pieces = (0..held.div_ceil(piece)).map(|k| (k * piece, ((k + 1) * piece).min(held)));
        match self {
            Level0Texels::InRam(bytes) => {
                let slab = &bytes[origin as usize * plane_bytes..(origin + held) as usize * plane_bytes];
                for (a, b) in pieces {
                    put(a, &slab[a as usize * plane_bytes..b as usize * plane_bytes]);
                }
            }
            Level0Texels::Streamed { source, encoding, cache } => {
                let mut cache = cache.lock().unwrap_or_else(|p| p.into_inner());
                if let Some(at) = cache.slabs.iter().position(|(key, _)| *key == (origin, held)) {
                    cache.hits += 1;
                    let hit = cache.slabs.remove(at).expect("found");
                    for (a, b) in pieces {
                        put(a, &hit.1[a as usize * plane_bytes..b as usize * plane_bytes]);
                    }
                    cache.slabs.push_front(hit);
                    return Ok(());
                }
                cache.misses += 1;
                let slab_bytes = held as u64 * plane_bytes as u64;
                let keep = slab_bytes <= cache.budget;
                let mut whole = Vec::with_capacity(if keep { slab_bytes as usize } else { 0 });
                for (a, b) in pieces {
                    let encoded = encoding.encode(&source.read_planes(origin + a, origin + b)?);
                    put(a, &encoded);
                    if keep {
                        whole.extend_from_slice(&encoded);
                    }
                }
                if keep {
                    cache.slabs.push_front(((origin, held), Arc::new(whole)));
                    let (mut kept, budget) = (0, cache.budget);
                    cache.slabs.retain(|(_, b)| {
                        kept += b.len() as u64;
                        kept <= budget
                    });
                }
            }
        }
        Ok(())
    }
}

/// Level 0 held a slab at a time.
pub struct SlabStore {
    pub layout: SlabLayout,
    /// Level 0's texels as the texture stores them, x fastest.
    level0: Level0Texels,
    bytes_per_texel: u32,
    texture: wgpu::Texture,
    labels: Option<(Arc<LabelVolume>, wgpu::Texture)>,
    /// The planes `[origin, origin + held)` the textures hold now.
    resident: Mutex<Option<(u32, u32)>>,
    /// Bytes written to the slab textures so far (the memory panel and tests).
    uploaded: Mutex<u64>,
}

impl SlabStore {
    /// The slab textures for `layout` (views: level 0's, the labels' if any).
    pub fn new(
        device: &wgpu::Device,
        layout: SlabLayout,
        format: wgpu::TextureFormat,
        level0: Level0Texels,
        bytes_per_texel: u32,
        labels: Option<Arc<LabelVolume>>,
    ) -> (Self, wgpu::TextureView, Option<wgpu::TextureView>) {
        let [w, h, _] = layout.dims;
        let make = |label: &str, format| texture_3d(device, label, [w, h, layout.depth], format, 1);
        let texture = make("volume slab", format);
        let view = texture.create_view(&Default::default());
        let labels = labels.map(|l| (l, make("label slab", wgpu::TextureFormat::R32Uint)));
        let label_view = labels.as_ref().map(|(_, t)| t.create_view(&Default::default()));
        let store = Self { layout, level0, bytes_per_texel, texture, labels, resident: Mutex::new(None), uploaded: Mutex::new(0) };
        (store, view, label_view)
    }

    /// GPU bytes of the slab textures.
    pub fn texture_bytes(&self) -> u64 {
        let plane = self.layout.dims[0] as u64 * self.layout.dims[1] as u64;
        let label = if self.labels.is_some() { 4 } else { 0 };
        plane * self.layout.depth as u64 * (self.bytes_per_texel as u64 + label)
    }

    /// Bytes uploaded to the slab textures since the volume was loaded.
    pub fn uploaded_bytes(&self) -> u64 {
        *self.uploaded.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The slab cache's hits and misses (`None`: level 0 is in RAM).
    pub fn cache_counts(&self) -> Option<(u64, u64)> {
        match &self.level0 {
            Level0Texels::InRam(_) => None,
            Level0Texels::Streamed { cache, .. } => {
                let cache = cache.lock().unwrap_or_else(|p| p.into_inner());
                Some((cache.hits, cache.misses))
            }
        }
    }

    /// Makes the textures hold `pass`'s planes (nothing to do when they
    /// do), a piece at a time ([`PieceWriter`]): a piece's upload is
    /// waited for before the next is written, so its staging copy is gone by then.
    pub fn hold(&self, device: &wgpu::Device, queue: &wgpu::Queue, pass: &SlabPass) -> Result<(), FormatError> {
        let mut resident = self.resident.lock().unwrap_or_else(|p| p.into_inner());
        if *resident == Some((pass.origin, pass.held)) {
            return Ok(());
        }
        let [w, h, _] = self.layout.dims;
        let plane = w as usize * h as usize;
        let mut writer = PieceWriter::new(device, queue);
        let bpt = self.bytes_per_texel;
        let piece = planes_per_piece(plane as u64 * bpt as u64);
        let mut written = 0;
        self.level0.each_piece((pass.origin, pass.held), plane * bpt as usize, piece, |z, bytes| {
            writer.write(&self.texture, 0, [w, h], bpt, z, bytes);
            written += bytes.len() as u64;
        })?;
        if let Some((labels, texture)) = &self.labels {
            let span = pass.origin as usize * plane..(pass.origin + pass.held) as usize * plane;
            let values = bytemuck::cast_slice(&labels.values[span]);
            writer.write(texture, 0, [w, h], 4, 0, values);
            written += values.len() as u64;
        }
        *self.uploaded.lock().unwrap_or_else(|p| p.into_inner()) += written;
        *resident = Some((pass.origin, pass.held));
        Ok(())
    }
}
