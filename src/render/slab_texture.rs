//! The GPU side of out-of-core rendering ([`super::slabs`]): one slab
//! texture for level 0 and one for the labels, rewritten for each pass from
//! the level's encoded texels, which stay on the CPU.

use std::sync::{Arc, Mutex};

use super::slabs::{SlabLayout, SlabPass};
use crate::cut::labels::LabelVolume;

/// Level 0 held a slab at a time.
pub struct SlabStore {
    pub layout: SlabLayout,
    /// Level 0's texels as the texture stores them, x fastest.
    level0: Vec<u8>,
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
        level0: Vec<u8>,
        bytes_per_texel: u32,
        labels: Option<Arc<LabelVolume>>,
    ) -> (Self, wgpu::TextureView, Option<wgpu::TextureView>) {
        let [w, h, _] = layout.dims;
        let make = |label: &str, format: wgpu::TextureFormat| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: layout.depth },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D3,
                format,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            })
        };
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

    /// Makes the textures hold `pass`'s planes (nothing to do when they do).
    pub fn hold(&self, queue: &wgpu::Queue, pass: &SlabPass) {
        let mut resident = self.resident.lock().unwrap_or_else(|p| p.into_inner());
        if *resident == Some((pass.origin, pass.held)) {
            return;
        }
        let [w, h, _] = self.layout.dims;
        let plane = w as usize * h as usize;
        let span = pass.origin as usize * plane..(pass.origin + pass.held) as usize * plane;
        let size = wgpu::Extent3d { width: w, height: h, depth_or_array_layers: pass.held };
        let bpt = self.bytes_per_texel as usize;
        let bytes = &self.level0[span.start * bpt..span.end * bpt];
        let layout = |bpt: u32| wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(bpt * w), rows_per_image: Some(h) };
        queue.write_texture(self.texture.as_image_copy(), bytes, layout(self.bytes_per_texel), size);
        let mut written = bytes.len() as u64;
        if let Some((labels, texture)) = &self.labels {
            let values = bytemuck::cast_slice(&labels.values[span]);
            queue.write_texture(texture.as_image_copy(), values, layout(4), size);
            written += values.len() as u64;
        }
        *self.uploaded.lock().unwrap_or_else(|p| p.into_inner()) += written;
        *resident = Some((pass.origin, pass.held));
    }
}
