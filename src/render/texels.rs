//! How a volume's values become texels: a scalar volume's stored format and
//! its mapping from data values, and the one constructor of the 3D textures
//! (levels, labels, grids, slabs). Both the whole volume and its slabs use it.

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
    pub fn encode(&self, values: &[f32]) -> Vec<u8> {
        match self.format {
            ScalarFormat::R16Unorm => {
                let q: Vec<u16> = values.iter().map(|&v| self.unorm16(v)).collect();
                bytemuck::cast_slice(&q).to_vec()
            }
            ScalarFormat::R32Float => {
                let q: Vec<f32> = values.iter().map(|&v| self.normalised(v) as f32).collect();
                bytemuck::cast_slice(&q).to_vec()
            }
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
