//! Copies of an `Rgba8Unorm` image into a mappable buffer, read back as
//! an [`RgbaImage`] (alpha forced to 255, as the offscreen renderer does), either
//! blocking (export) or without stalling the UI (the difference view's PSNR).

use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};

use image::RgbaImage;

/// Why an image could not be read back from the GPU.
#[derive(Debug, thiserror::Error)]
pub enum ReadbackError {
    #[error("mapping the readback buffer failed")]
    MapFailed,
    #[error("the readback buffer was not mapped after waiting")]
    NotMapped,
    #[error("waiting for the GPU to finish the readback failed: {0}")]
    Poll(String),
    #[error("reading the mapped readback buffer failed: {0}")]
    Mapped(String),
}

/// Where a mapping request stands.
const MAP_PENDING: u8 = 0;
const MAP_DONE: u8 = 1;
const MAP_FAILED: u8 = 2;

pub struct ImageReadback {
    buffer: wgpu::Buffer,
    width: u32,
    height: u32,
    padded_row_bytes: u32,
    state: Option<Arc<AtomicU8>>,
}

impl ImageReadback {
    /// Records a copy of all of `texture` (one 2D RGBA8 level) into a new buffer.
    pub fn record(device: &wgpu::Device, encoder: &mut wgpu::CommandEncoder, texture: &wgpu::Texture) -> Self {
        let (width, height) = (texture.width(), texture.height());
        let padded_row_bytes = (4 * width).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("image readback"),
            size: padded_row_bytes as u64 * height as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(padded_row_bytes), rows_per_image: Some(height) },
            },
            texture.size(),
        );
        Self { buffer, width, height, padded_row_bytes, state: None }
    }

    /// Asks for the buffer to be mapped; call only after the copy was submitted.
    pub fn request_map(&mut self) {
        if self.state.is_some() {
            return;
        }
        let state = Arc::new(AtomicU8::new(MAP_PENDING));
        let done = state.clone();
        self.buffer.slice(..).map_async(wgpu::MapMode::Read, move |result| {
            done.store(if result.is_ok() { MAP_DONE } else { MAP_FAILED }, Ordering::Release);
        });
        self.state = Some(state);
    }

    /// `None` while the mapping is pending, then the image (or the failure).
    pub fn try_read(&self) -> Option<Result<RgbaImage, ReadbackError>> {
        match self.state.as_ref()?.load(Ordering::Acquire) {
            MAP_PENDING => None,
            MAP_DONE => Some(self.read_mapped()),
            _ => Some(Err(ReadbackError::MapFailed)),
        }
    }

    /// Maps and reads, waiting for the GPU; call only after the copy was submitted.
    pub fn read_blocking(mut self, device: &wgpu::Device) -> Result<RgbaImage, ReadbackError> {
        self.request_map();
        device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| ReadbackError::Poll(e.to_string()))?;
        self.try_read().unwrap_or(Err(ReadbackError::NotMapped))
    }

    fn read_mapped(&self) -> Result<RgbaImage, ReadbackError> {
        let row_bytes = 4 * self.width as usize;
        let mut pixels = Vec::with_capacity(row_bytes * self.height as usize);
        {
            let data = self.buffer.slice(..).get_mapped_range().map_err(|e| ReadbackError::Mapped(e.to_string()))?;
            for row in data.chunks_exact(self.padded_row_bytes as usize) {
                pixels.extend_from_slice(&row[..row_bytes]);
            }
        }
        self.buffer.unmap();
        for px in pixels.chunks_exact_mut(4) {
            px[3] = 255;
        }
        Ok(RgbaImage::from_raw(self.width, self.height, pixels).expect("buffer holds width * height pixels"))
    }
}
