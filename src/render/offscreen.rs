//! Headless rendering: the raymarch pass into an `Rgba8Unorm` texture of any
//! size, read back as an image. Used by `volwb render`, `volwb bench` and tests.

use std::sync::Arc;
use std::time::Instant;

use image::RgbaImage;

use super::gpu_data::RaymarchUniforms;
use super::raymarch::{RaymarchBindings, RaymarchPipeline};
use super::readback::ImageReadback;
use super::slabs::{self, SlabLimit};
use super::timing::PassTimer;
use super::volume_texture::VolumeTexture;
use super::{GpuContext, RenderError};
use crate::params::{RenderParams, Stage};
use crate::volume::Volume;
use crate::volume::mips::MipChain;
use crate::volume::prepared::{PreparedVolume, SkipData};
use crate::volume::stream::{PlaneSource, StreamedVolume};

pub const TARGET_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// The GPU budget of a streamed volume when none is set (SPEC §9: "0 =
/// chosen from the adapter"; wgpu does not say how much memory it has).
pub const STREAMED_GPU_BUDGET_MB: u32 = 1024;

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
    /// SPEC §9 `gpu_budget_mb` the next upload keeps within (0: none).
    gpu_budget_mb: u32,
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
        Ok(Self { ctx, gpu_budget_mb: 0, pipeline, loaded: None, target: None, timer, light_timer })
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

    /// Uploads a volume with the skipping data already built for it (a
    /// workbench volume keeps its own); on error the previous volume stays.
    pub fn set_volume_with(&mut self, volume: &Volume, mips: &MipChain, skip: SkipData) -> Result<(), RenderError> {
        self.upload(volume, mips, skip)
    }

    /// Uploads a prepared volume, consuming its skipping data; on error the previous volume stays.
    pub fn set_prepared(&mut self, prepared: PreparedVolume) -> Result<(), RenderError> {
        self.upload(&prepared.volume, &prepared.mips, prepared.skip)
    }

    /// SPEC §9 `gpu_budget_mb` for the volumes uploaded from now on (0: none):
    /// a volume past it is drawn in slabs ([`super::slabs`]).
    pub fn set_gpu_budget(&mut self, budget_mb: u32) {
        self.gpu_budget_mb = budget_mb;
    }

    /// Bytes uploaded to the slab textures since the current volume was
    /// loaded (`None`: the volume is on the GPU whole).
    pub fn slab_uploaded_bytes(&self) -> Option<u64> {
        self.loaded.as_ref()?.texture.slabs.as_ref().map(|s| s.uploaded_bytes())
    }

    /// Uploads a volume too big for RAM ([`StreamedVolume`]), read from
    /// `source` a slab at a time within the GPU budget (0: 1 GiB) and
    /// `cache_bytes` of RAM for the slabs read last; on error the previous
    /// volume stays.
    pub fn set_streamed(&mut self, streamed: StreamedVolume, source: Arc<dyn PlaneSource>, cache_bytes: u64) -> Result<(), RenderError> {
        let budget = if self.gpu_budget_mb == 0 { STREAMED_GPU_BUDGET_MB } else { self.gpu_budget_mb };
        let texture = VolumeTexture::upload_streamed(&self.ctx.device, &self.ctx.queue, streamed, source, budget, cache_bytes)?;
        let bindings = RaymarchBindings::new(&self.ctx.device, &self.ctx.queue, &texture);
        self.loaded = Some(LoadedVolume { texture, bindings });
        Ok(())
    }

    /// The slab cache's hits and misses of a streamed volume.
    pub fn slab_cache_counts(&self) -> Option<(u64, u64)> {
        self.loaded.as_ref()?.texture.slabs.as_ref()?.cache_counts()
    }

    fn upload(&mut self, volume: &Volume, mips: &MipChain, skip: SkipData) -> Result<(), RenderError> {
        let texture = VolumeTexture::upload_within(&self.ctx.device, &self.ctx.queue, volume, mips, skip, self.gpu_budget_mb)?;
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

        // Stage 1 reads no voxel: one pass, whatever is held.
        if loaded.texture.slabs.is_some() && params.stage != Stage::Box {
            return slab_frame(loaded, &self.pipeline, (device, queue), params, uniforms, target, read_back);
        }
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
            Some(readback) => Some(readback.read_blocking(device).map_err(RenderError::Readback)?),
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

/// An out-of-core frame ([`super::slabs`]): the bindings brought up to date,
/// then per slab its upload and its passes in a submission of their own,
/// then the resolve (and the readback). No GPU timestamps: the frame's time
/// is its wall time.
fn slab_frame(
    loaded: &mut LoadedVolume,
    pipeline: &RaymarchPipeline,
    (device, queue): (&wgpu::Device, &wgpu::Queue),
    params: &RenderParams,
    mut uniforms: RaymarchUniforms,
    target: &Target,
    read_back: bool,
) -> Result<(FrameTiming, Option<RgbaImage>), RenderError> {
    let texture = &loaded.texture;
    let store = texture.slabs.as_ref().expect("a volume in slabs");
    let layout = store.layout;
    let shadow_mip = uniforms.shadow_mip as u32;
    if let Err(what) = slabs::check_params(params, texture.label_max.is_some(), shadow_mip, texture.coarse_base) {
        let volume = texture.source.clone();
        return Err(SlabLimit::NeedsWholeVolume { volume, budget_mb: layout.budget_mb, needed_mb: layout.whole_mib(), what }.into());
    }
    let apron = slabs::apron_for(params, texture.dims, texture.half_extent);
    let n = texture.dims[slabs::AXIS];
    let (lo, hi) = (uniforms.box_min[slabs::AXIS], uniforms.box_max[slabs::AXIS]);
    let plane = |k: u32| lo + (hi - lo) * (k as f32 / n as f32);
    let voxel_of = |z: f32| (z as f64 - lo as f64) / (hi as f64 - lo as f64) * n as f64;
    let keep = [
        voxel_of(uniforms.cut_min[slabs::AXIS]).floor().clamp(0.0, n as f64) as u32,
        voxel_of(uniforms.cut_max[slabs::AXIS]).ceil().clamp(0.0, n as f64) as u32,
    ];
    let mut passes = slabs::passes(&layout, apron, keep, voxel_of(uniforms.eye[slabs::AXIS])).map_err(|apron| SlabLimit::ApronTooWide {
        volume: texture.source.clone(),
        apron,
        steps: params.steps,
        depth: layout.depth,
    })?;
    if matches!(params.stage, Stage::Mip | Stage::Minip) {
        let colour = slabs::colour_sweep(&passes);
        passes.extend(colour);
    }
    let size = [target.width, target.height];
    let start = Instant::now();
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("slab frame") });
    loaded.bindings.prepare((device, queue), &mut encoder, pipeline, texture, params, &uniforms, None);
    queue.submit([encoder.finish()]);
    let [w, h, _] = layout.dims;
    uniforms.sub_dims = glam::Vec3::new(w as f32, h as f32, layout.depth as f32);
    uniforms.slab_axis = slabs::AXIS as u32;
    let mut draws = 0;
    for pass in &passes {
        store.hold(device, queue, pass)?;
        uniforms.sub_origin = glam::Vec3::new(0.0, 0.0, pass.origin as f32);
        uniforms.slab_lo = plane(pass.lo);
        uniforms.slab_hi = plane(pass.hi);
        uniforms.slab_sign = pass.sign;
        uniforms.slab_flags = pass.flags;
        loaded.bindings.write_uniforms(queue, &uniforms);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("slab pass") });
        loaded.bindings.record_slab_draws(device, &mut encoder, pipeline, params, size, &mut draws);
        queue.submit([encoder.finish()]);
    }
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("slab resolve") });
    if draws == 0 {
        // Nothing to march (the crop keeps no slab): every pixel is the background.
        uniforms.slab_flags = slabs::FIRST_DRAW;
        loaded.bindings.write_uniforms(queue, &uniforms);
        loaded.bindings.record_slab_draws(device, &mut encoder, pipeline, params, size, &mut draws);
    }
    loaded.bindings.record_slab_resolve(device, &mut encoder, pipeline, params, &target.view, size, draws);
    let readback = read_back.then(|| ImageReadback::record(device, &mut encoder, &target.texture));
    queue.submit([encoder.finish()]);
    device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| RenderError::Gpu(e.to_string()))?;
    let cpu_ms = start.elapsed().as_secs_f64() * 1e3;
    let image = match readback {
        Some(readback) => Some(readback.read_blocking(device).map_err(RenderError::Readback)?),
        None => None,
    };
    Ok((FrameTiming { gpu_ms: None, cpu_ms, light_volume_gpu_ms: None }, image))
}
