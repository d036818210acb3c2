//! Headless rendering: the raymarch pass into an `Rgba8Unorm` texture of any
//! size, read back as an image. Used by `volwb render`, `volwb bench` and tests.

use std::time::Instant;

use image::RgbaImage;

use super::gpu_data::RaymarchUniforms;
use super::raymarch::{RaymarchBindings, RaymarchPipeline};
use super::readback::ImageReadback;
use super::timing::PassTimer;
use super::volume_texture::VolumeTexture;
use super::{GpuContext, RenderError};
use crate::params::RenderParams;
use crate::volume::Volume;
use crate::volume::mips::MipChain;
use crate::volume::prepared::{PreparedVolume, SkipData};

pub const TARGET_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Time of one frame: GPU pass time (timestamps) and wall time from encoding
/// to GPU completion.
#[derive(Clone, Copy, Debug)]
pub struct FrameTiming {
    pub gpu_ms: Option<f64>,
    pub cpu_ms: f64,
    /// GPU time of the light-volume build, when this frame rebuilt it.
    pub light_volume_gpu_ms: Option<f64>,
}

struct Target {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    width: u32,
    height: u32,
}

/// Refuses image sizes the device cannot render.
pub fn check_image_size(device: &wgpu::Device, width: u32, height: u32) -> Result<(), RenderError> {
    let max = device.limits().max_texture_dimension_2d;
    if width == 0 || height == 0 || width > max || height > max {
        return Err(RenderError::BadImageSize { width, height, max });
    }
    Ok(())
}

/// A `TARGET_FORMAT` image the raymarch pass can render into, plus `usage`.
pub fn create_image_texture(
    device: &wgpu::Device,
    label: &str,
    width: u32,
    height: u32,
    usage: wgpu::TextureUsages,
) -> (wgpu::Texture, wgpu::TextureView) {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: TARGET_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | usage,
        view_formats: &[],
    });
    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
    (texture, view)
}

/// The volume currently on the GPU and what the pass needs to draw it.
struct LoadedVolume {
    texture: VolumeTexture,
    bindings: RaymarchBindings,
}

pub struct OffscreenRenderer {
    pub ctx: GpuContext,
    pipeline: RaymarchPipeline,
    loaded: Option<LoadedVolume>,
    target: Option<Target>,
    timer: Option<PassTimer>,
    light_timer: Option<PassTimer>,
}

impl OffscreenRenderer {
    pub fn new(ctx: GpuContext) -> Result<Self, RenderError> {
        let pipeline = RaymarchPipeline::builtin(&ctx.device, TARGET_FORMAT)?;
        let timer = PassTimer::new(&ctx.device, &ctx.queue);
        let light_timer = PassTimer::new(&ctx.device, &ctx.queue);
        Ok(Self { ctx, pipeline, loaded: None, target: None, timer, light_timer })
    }

    /// Opens a headless device and builds the renderer on it.
    pub fn new_headless() -> Result<Self, RenderError> {
        Self::new(GpuContext::new_headless()?)
    }

    pub fn has_timestamps(&self) -> bool {
        self.timer.is_some()
    }

    /// Uploads a volume and its mips (building its skipping data here); on
    /// error the previous volume stays.
    pub fn set_volume(&mut self, volume: &Volume, mips: &MipChain) -> Result<(), RenderError> {
        self.upload(volume, mips, SkipData::build(volume, mips))
    }

    /// Uploads a prepared volume, consuming its skipping data; on error the previous volume stays.
    pub fn set_prepared(&mut self, prepared: PreparedVolume) -> Result<(), RenderError> {
        self.upload(&prepared.volume, &prepared.mips, prepared.skip)
    }

    fn upload(&mut self, volume: &Volume, mips: &MipChain, skip: SkipData) -> Result<(), RenderError> {
        let texture = VolumeTexture::upload(&self.ctx.device, &self.ctx.queue, volume, mips, skip)?;
        let bindings = RaymarchBindings::new(&self.ctx.device, &self.ctx.queue, &texture);
        self.loaded = Some(LoadedVolume { texture, bindings });
        Ok(())
    }

    /// CPU time of the last TF rebuild of a scalar volume (table and grids).
    pub fn transfer_build_ms(&self) -> Option<f64> {
        self.loaded.as_ref()?.bindings.transfer_build_ms()
    }

    fn ensure_target(&mut self, width: u32, height: u32) -> Result<(), RenderError> {
        check_image_size(&self.ctx.device, width, height)?;
        if self.target.as_ref().is_some_and(|t| t.width == width && t.height == height) {
            return Ok(());
        }
        let (texture, view) = create_image_texture(&self.ctx.device, "offscreen target", width, height, wgpu::TextureUsages::COPY_SRC);
        self.target = Some(Target { texture, view, width, height });
        Ok(())
    }

    /// Renders one frame and waits for it; `read_back` also copies the image out.
    fn frame(
        &mut self,
        params: &RenderParams,
        width: u32,
        height: u32,
        read_back: bool,
    ) -> Result<(FrameTiming, Option<RgbaImage>), RenderError> {
        self.ensure_target(width, height)?;
        let loaded = self.loaded.as_mut().ok_or_else(|| RenderError::Gpu("no volume uploaded".into()))?;
        let target = self.target.as_ref().expect("target exists after ensure_target");
        let uniforms = RaymarchUniforms::new(params, &loaded.texture, width, height);
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);

        let start = Instant::now();
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("raymarch frame") });
        let light_writes = self.light_timer.as_ref().map(|t| t.compute_timestamp_writes());
        let light_rebuilt =
            loaded.bindings.prepare((device, queue), &mut encoder, &self.pipeline, &loaded.texture, params, &uniforms, light_writes);
        let writes = self.timer.as_ref().map(|t| t.timestamp_writes());
        loaded.bindings.record_pass(device, &mut encoder, &self.pipeline, params, &target.view, [width, height], writes);
        if let Some(timer) = &self.timer {
            timer.resolve(&mut encoder);
        }
        if let (Some(timer), true) = (&self.light_timer, light_rebuilt) {
            timer.resolve(&mut encoder);
        }
        let readback = read_back.then(|| ImageReadback::record(device, &mut encoder, &target.texture));
        queue.submit([encoder.finish()]);
        let gpu_ms = match &self.timer {
            Some(timer) => timer.read_ms(device),
            None => {
                device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| RenderError::Gpu(e.to_string()))?;
                None
            }
        };
        let cpu_ms = start.elapsed().as_secs_f64() * 1e3;
        let light_volume_gpu_ms = match (&self.light_timer, light_rebuilt) {
            (Some(timer), true) => timer.read_ms(device),
            _ => None,
        };
        let image = match readback {
            Some(readback) => Some(readback.read_blocking(device).map_err(RenderError::Gpu)?),
            None => None,
        };
        Ok((FrameTiming { gpu_ms, cpu_ms, light_volume_gpu_ms }, image))
    }

    /// Renders one frame and returns it as an RGBA8 image (alpha 255).
    pub fn render(&mut self, params: &RenderParams, width: u32, height: u32) -> Result<RgbaImage, RenderError> {
        Ok(self.frame(params, width, height, true)?.1.expect("read back"))
    }

    /// Rebuilds the light volume of `params` (fast mode, stage 5) on its own and
    /// times it: GPU time of the compute pass and wall time to completion.
    pub fn time_light_volume_build(&mut self, params: &RenderParams) -> Result<FrameTiming, RenderError> {
        let loaded = self.loaded.as_mut().ok_or_else(|| RenderError::Gpu("no volume uploaded".into()))?;
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);
        // The light volume does not depend on the image size.
        let uniforms = RaymarchUniforms::new(params, &loaded.texture, 1, 1);
        loaded.bindings.invalidate_light_volume();
        let start = Instant::now();
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("light volume") });
        let writes = self.light_timer.as_ref().map(|t| t.compute_timestamp_writes());
        let built = loaded.bindings.prepare((device, queue), &mut encoder, &self.pipeline, &loaded.texture, params, &uniforms, writes);
        if let (Some(timer), true) = (&self.light_timer, built) {
            timer.resolve(&mut encoder);
        }
        queue.submit([encoder.finish()]);
        let gpu_ms = match (&self.light_timer, built) {
            (Some(timer), true) => timer.read_ms(device),
            _ => {
                device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| RenderError::Gpu(e.to_string()))?;
                None
            }
        };
        Ok(FrameTiming { gpu_ms, cpu_ms: start.elapsed().as_secs_f64() * 1e3, light_volume_gpu_ms: gpu_ms })
    }

    /// Rebuilds the light reach of `params` (stage 5, faithful or fast) on its
    /// own and returns its CPU time in ms (`None` when `params` use none).
    pub fn time_light_reach_build(&mut self, params: &RenderParams) -> Result<Option<f64>, RenderError> {
        let loaded = self.loaded.as_mut().ok_or_else(|| RenderError::Gpu("no volume uploaded".into()))?;
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);
        let uniforms = RaymarchUniforms::new(params, &loaded.texture, 1, 1);
        loaded.bindings.invalidate_light_reach();
        loaded.bindings.reach_build_ms = None;
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("light reach") });
        loaded.bindings.prepare((device, queue), &mut encoder, &self.pipeline, &loaded.texture, params, &uniforms, None);
        queue.submit([encoder.finish()]);
        Ok(loaded.bindings.reach_build_ms)
    }

    /// Mip levels of the current volume (`None` before [`Self::set_volume`]).
    pub fn level_count(&self) -> Option<u32> {
        self.loaded.as_ref().map(|l| l.texture.level_count)
    }

    /// CPU time the current volume's macrocell grids took to build.
    pub fn macrocell_build_ms(&self) -> Option<f64> {
        self.loaded.as_ref().map(|l| l.texture.macrocell_build_ms)
    }

    /// Renders one frame without reading it back, for timing.
    pub fn render_timed(&mut self, params: &RenderParams, width: u32, height: u32) -> Result<FrameTiming, RenderError> {
        Ok(self.frame(params, width, height, false)?.0)
    }
}
