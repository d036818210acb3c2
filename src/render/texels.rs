//! How a volume's values become texels: a scalar volume's stored format and
//! its mapping from data values, and the one constructor of the 3D textures
//! (levels, labels, grids, slabs). Both the whole volume and its slabs use it.

use crate::volume::ValuesRef;

use super::RenderError;

/// How a scalar volume's data values are stored: normalised over the
/// volume's range, `u = (v - lo) / scale`, and read back as `lo + u scale`.
///
/// `R16Unorm` is the first choice for whole-number data spanning at most
/// 65535 (8- and 16-bit files, most CT and MRI): each value within half a
/// unit, half the memory of `R32Float`, and filterable on lavapipe. Other
/// data (float, or 32-bit integers spanning more) take `R32Float` (with
/// `FLOAT32_FILTERABLE`), as do adapters without 16-bit norm formats: 16
/// bits over a wide range would leave a narrow TF window a few steps of it
/// (SPEC §6's 40 dB).
/// The environment variable that picks `R32Float` over `R16Unorm` (measurements).
pub const SCALAR_FORMAT_VAR: &str = "VOLWB_SCALAR_FORMAT";

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScalarFormat {
    R16Unorm,
    R32Float,
}

impl ScalarFormat {
    /// The format this device can hold and filter, or an error naming what is
    /// missing. `VOLWB_SCALAR_FORMAT=r32float` asks for `R32Float` where the
    /// device can filter it (to measure one format against the other).
    pub fn for_device(device: &wgpu::Device, volume: &str, fits_16_bits: bool) -> Result<Self, RenderError> {
        let features = device.features();
        let wants_f32 = !fits_16_bits || std::env::var_os(SCALAR_FORMAT_VAR).is_some_and(|v| v == "r32float");
        if wants_f32 && features.contains(wgpu::Features::FLOAT32_FILTERABLE) {
            Ok(ScalarFormat::R32Float)
        } else if features.contains(wgpu::Features::TEXTURE_FORMAT_16BIT_NORM) {
            Ok(ScalarFormat::R16Unorm)
        } else if features.contains(wgpu::Features::FLOAT32_FILTERABLE) {
            Ok(ScalarFormat::R32Float)
        } else {
            Err(RenderError::MissingFeature {
                volume: volume.to_owned(),
                what: "a filterable single-channel format for scalar volumes (TEXTURE_FORMAT_16BIT_NORM or FLOAT32_FILTERABLE)".into(),
            })
        }
    }

    pub fn texture_format(self) -> wgpu::TextureFormat {
        match self {
            ScalarFormat::R16Unorm => wgpu::TextureFormat::R16Unorm,
            ScalarFormat::R32Float => wgpu::TextureFormat::R32Float,
        }
    }

    pub(super) fn bytes_per_texel(self) -> u32 {
        match self {
            ScalarFormat::R16Unorm => 2,
            ScalarFormat::R32Float => 4,
        }
    }
}

/// The mapping between data values and what a scalar texture stores.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScalarEncoding {
    pub format: ScalarFormat,
    /// Data value of a stored 0.
    pub lo: f32,
    /// Data units of a stored 1 above `lo` (> 0).
    pub scale: f32,
}

impl ScalarEncoding {
    pub fn new(format: ScalarFormat, range: [f32; 2]) -> Self {
        let scale = if range[1] > range[0] { range[1] - range[0] } else { 1.0 };
        Self { format, lo: range[0], scale }
    }

    /// `(v - lo) / scale`, unclamped.
    fn normalised(&self, v: f32) -> f64 {
        (v as f64 - self.lo as f64) * (1.0 / self.scale as f64)
    }

    /// The `R16Unorm` texel of a data value.
    fn unorm16(&self, v: f32) -> u16 {
        (self.normalised(v).clamp(0.0, 1.0) * 65535.0).round() as u16
    }

    /// A data value in the units the shader reads it in (the quantised
    /// texel, in [0, 1]).
    pub fn stored(&self, v: f32) -> f64 {
        match self.format {
            ScalarFormat::R16Unorm => self.unorm16(v) as f64 / 65535.0,
            ScalarFormat::R32Float => self.normalised(v).clamp(0.0, 1.0),
        }
    }

    /// The level's texels as the texture's bytes.
    pub fn encode<'a>(&self, values: impl Into<ValuesRef<'a>>) -> Vec<u8> {
        let mut bytes = Vec::new();
        self.encode_into(values, &mut bytes);
        bytes
    }

    /// [`Self::encode`] into `out` (replacing what it held), in parallel
    /// chunks and with no copy: a level of 300 MB is encoded in pieces.
    /// Codes (issue 28) go to `R16Unorm` through a table of their 65536
    /// texels, with no f32 in between: the same texel as from the value
    /// `base + code`, which the sum gives exactly.
    pub fn encode_into<'a>(&self, values: impl Into<ValuesRef<'a>>, out: &mut Vec<u8>) {
        use rayon::prelude::*;
        const CHUNK: usize = 1 << 16;
        let values = values.into();
        let bpt = self.format.bytes_per_texel() as usize;
        out.clear();
        out.resize(values.len() * bpt, 0);
        let chunks = out.par_chunks_mut(CHUNK * bpt).zip(values.par_chunks(CHUNK));
        match (self.format, values) {
            (ScalarFormat::R16Unorm, ValuesRef::Codes { base, .. }) => {
                // A fixed-size table: indexing it by a u16 needs no bounds check.
                let mut table = vec![0u16; 1 << 16].into_boxed_slice();
                table.par_chunks_mut(CHUNK / 16).enumerate().for_each(|(k, t)| {
                    for (i, t) in t.iter_mut().enumerate() {
                        *t = self.unorm16(base + (k * (CHUNK / 16) + i) as f32);
                    }
                });
                let table: &[u16; 1 << 16] = (&*table).try_into().expect("65536 entries");
                chunks.for_each(|(o, v)| {
                    let ValuesRef::Codes { codes, .. } = v else { unreachable!("a piece of codes") };
                    match bytemuck::try_cast_slice_mut::<u8, u16>(o) {
                        Ok(o) => o.iter_mut().zip(codes).for_each(|(o, &c)| *o = table[c as usize]),
                        Err(_) => {
                            for (o, &c) in o.chunks_exact_mut(2).zip(codes) {
                                o.copy_from_slice(&table[c as usize].to_ne_bytes());
                            }
                        }
                    }
                })
            }
            (ScalarFormat::R16Unorm, _) => chunks.for_each(|(o, v)| fill(o, v, |v| self.unorm16(v).to_ne_bytes())),
            (ScalarFormat::R32Float, _) => chunks.for_each(|(o, v)| fill(o, v, |v| (self.normalised(v) as f32).to_ne_bytes())),
        }
    }

    /// Data units between neighbouring stored values (the GPU's reading error bound).
    pub fn storage_step(&self) -> f64 {
        match self.format {
            ScalarFormat::R16Unorm => self.scale as f64 / 65535.0,
            ScalarFormat::R32Float => self.scale as f64 * f32::EPSILON as f64,
        }
    }
}

/// `out`'s texels of `B` bytes, `texel(v)` of each value (a loop per form).
fn fill<const B: usize>(out: &mut [u8], values: ValuesRef<'_>, texel: impl Fn(f32) -> [u8; B]) {
    match values {
        ValuesRef::F32(v) => out.chunks_exact_mut(B).zip(v).for_each(|(o, &v)| o.copy_from_slice(&texel(v))),
        ValuesRef::Codes { base, codes } => {
            out.chunks_exact_mut(B).zip(codes).for_each(|(o, &c)| o.copy_from_slice(&texel(base + c as f32)))
        }
    }
}

/// Encoded bytes a texture upload writes and waits for at a time.
pub const PIECE_BYTES: u64 = 16 << 20;

/// Writes z runs of a 3D texture's levels a piece at a time: a write that
/// would take the bytes staged since the last wait past [`PIECE_BYTES`]
/// first waits for them, so that their staging copies are freed then and an
/// upload holds about one piece of staging memory, not the whole level's.
/// Writes that fit one piece together (a small volume's every level, a time
/// series' frame) wait for nothing.
pub struct PieceWriter<'a> {
    device: &'a wgpu::Device,
    queue: &'a wgpu::Queue,
    /// Bytes written since the last wait.
    staged: u64,
}

impl<'a> PieceWriter<'a> {
    pub fn new(device: &'a wgpu::Device, queue: &'a wgpu::Queue) -> Self {
        Self { device, queue, staged: 0 }
    }

    /// Planes `z..` of `texture`'s `mip_level`, `[w, h]` texels of `bpt`
    /// bytes a plane, as many planes as `bytes` holds.
    pub fn write(&mut self, texture: &wgpu::Texture, mip_level: u32, [w, h]: [u32; 2], bpt: u32, z: u32, bytes: &[u8]) {
        if self.staged > 0 && self.staged + bytes.len() as u64 > PIECE_BYTES {
            self.queue.submit([]);
            // A lost device shows in the frame's own submission.
            let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
            self.staged = 0;
        }
        self.staged += bytes.len() as u64;
        let depth = (bytes.len() / (w as usize * h as usize * bpt as usize)) as u32;
        let at =
            wgpu::TexelCopyTextureInfo { texture, mip_level, origin: wgpu::Origin3d { x: 0, y: 0, z }, aspect: wgpu::TextureAspect::All };
        let layout = wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(bpt * w), rows_per_image: Some(h) };
        self.queue.write_texture(at, bytes, layout, wgpu::Extent3d { width: w, height: h, depth_or_array_layers: depth });
    }
}

/// Planes a piece of [`PIECE_BYTES`] holds of a plane of `plane_bytes`.
pub fn planes_per_piece(plane_bytes: u64) -> u32 {
    (PIECE_BYTES / plane_bytes.max(1)).clamp(1, u32::MAX as u64) as u32
}

/// A 3D texture the shaders read and the CPU writes: the volume's levels,
/// its labels, its grids and its slabs.
pub fn texture_3d(device: &wgpu::Device, label: &str, dims: [u32; 3], format: wgpu::TextureFormat, levels: u32) -> wgpu::Texture {
    texture_3d_for(device, label, dims, format, levels, wgpu::TextureUsages::COPY_DST)
}

/// A 3D texture the shaders read and a compute pass writes: the light volume
/// and the gradient-opacity volume.
pub fn storage_texture_3d(device: &wgpu::Device, label: &str, dims: [u32; 3], format: wgpu::TextureFormat) -> wgpu::Texture {
    texture_3d_for(device, label, dims, format, 1, wgpu::TextureUsages::STORAGE_BINDING)
}

fn texture_3d_for(
    device: &wgpu::Device,
    label: &str,
    [w, h, d]: [u32; 3],
    format: wgpu::TextureFormat,
    levels: u32,
    written_by: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: d },
        mip_level_count: levels,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | written_by,
        view_formats: &[],
    })
}
