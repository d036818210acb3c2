//! The raymarch inside egui: [`ViewCallback`] (an `egui_wgpu::CallbackTrait`)
//! renders each view into its own offscreen texture in `prepare()` (its own
//! timed render pass, the same pass the CLI uses) and `paint()` only blits that
//! texture into the view's rect. GPU state lives once in [`ViewResources`],
//! stored in egui-wgpu's `callback_resources`.
//!
//! The central view that hosts it is [`crate::app::viewport`], the band cost model
//! [`cost`] and the timing history [`timing`].

pub mod accumulate;
mod blit;
pub mod cost;
mod gpu_times;
pub mod interaction;
pub mod timing;

use blit::BlitPipeline;
pub use gpu_times::GpuTime;
use gpu_times::QueryInfo;

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use egui_wgpu::wgpu;
use wgpu_profiler::{GpuProfiler, GpuProfilerSettings};

use accumulate::{AccumTarget, AccumulatePipeline};
use cost::{CostClass, CostRates, UNMEASURED_BANDS, frame_work};

use crate::params::RenderParams;
use crate::render::RenderError;
use crate::render::gpu_data::RaymarchUniforms;
use crate::render::offscreen::{TARGET_FORMAT, check_image_size, create_image_texture};
use crate::render::raymarch::{RaymarchBindings, RaymarchPipeline};
use crate::render::volume_texture::VolumeTexture;
use crate::volume::Volume;
use crate::volume::mips::MipChain;
use crate::volume::prepared::SkipData;

use crate::render::readback::ImageReadback;

/// Profiler frames in flight before the oldest is waited for.
const MAX_PENDING_PROFILER_FRAMES: usize = 4;

/// What a view's image was rendered from; a frame with the same key is reused.
#[derive(Clone, PartialEq)]
struct RenderKey {
    params: RenderParams,
    size: [u32; 2],
    volume_generation: u64,
    pipeline_generation: u64,
}

impl RenderKey {
    /// Whether this is the key `resources` would make of `params` at `size`
    /// (without copying the parameters, as the UI asks every frame).
    fn is_of(&self, resources: &ViewResources, params: &RenderParams, size: [u32; 2]) -> bool {
        self.size == size
            && self.volume_generation == resources.volume_generation
            && self.pipeline_generation == resources.pipeline_generation
            && self.params == *params
    }
}

/// A frame rendered in horizontal bands, one band per UI frame, so an
/// expensive frame never blocks the window. Each band is the same pass with
/// `pixel_offset` set, into a band-sized image copied into the view's image:
/// the finished image is that of one pass.
struct Progressive {
    key: RenderKey,
    bands: u32,
    band_height: u32,
    /// Bands recorded so far.
    done: u32,
    /// Which progressive frame this is, for its GPU time (the bands' sum).
    serial: u64,
}

/// One view's offscreen image and bindings.
struct ViewTarget {
    bindings: RaymarchBindings,
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    /// Unique per texture (a new size is a new texture).
    texture_id: u64,
    /// Unique per rendered image: changes whenever the pixels do.
    image_id: u64,
    blit_bind_group: wgpu::BindGroup,
    size: [u32; 2],
    /// The key of the finished image in `texture` (`None` while bands come in).
    rendered: Option<RenderKey>,
    /// `texture` holds something to show (a finished image, or the bands so far over the last one).
    has_content: bool,
    progress: Option<Progressive>,
    /// The band image of a progressive frame (width, band height).
    band: Option<(wgpu::Texture, wgpu::TextureView, [u32; 2])>,
    /// The image the view showed at its previous size: stretched under the
    /// bands of the first frame at this size, so they come in over it
    /// instead of over black (a drag's previews and the frame after it
    /// differ in size).
    previous: Option<wgpu::TextureView>,
    /// The running sum and mean image, once the view accumulates.
    accum: Option<AccumTarget>,
    /// The accumulation in progress (or done) and what it is of.
    accumulation: Option<Accumulation>,
}

impl ViewTarget {
    /// The mean image, while it holds at least one frame of the current accumulation.
    fn accumulated(&self) -> Option<&AccumTarget> {
        self.accum.as_ref().filter(|_| self.accumulation.as_ref().is_some_and(|a| a.done > 0))
    }
}

/// A view's accumulation: the key of the parameters as the app gave them
/// (`jitter_frame` of frame 0) and how many of its frames are in the sum.
struct Accumulation {
    base: RenderKey,
    done: u32,
}

/// How many views the workbench draws at most: compare mode's A to D.
pub const MAX_VIEWS: usize = 4;

/// How soon after a frame the app looks for its GPU time.
const TIME_COLLECTION_DELAY: std::time::Duration = std::time::Duration::from_millis(30);

/// How a view's frame may be split into bands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tiling {
    /// Always one pass.
    Off,
    /// Bands when the frame is predicted to take longer than this many ms
    /// (from the GPU time per sample of earlier frames), each about half of it.
    Budget(f64),
    /// Exactly this many bands (tests).
    Bands(u32),
}

/// All GPU state of the workbench views, created once.
pub struct ViewResources {
    /// Shared with the thread that compiles a variant ahead of its first
    /// frame ([`Self::compile_ahead`]).
    raymarch: Arc<RaymarchPipeline>,
    pipeline_generation: u64,
    blit: BlitPipeline,
    /// Draws a view's previous image into its new one ([`ViewTarget::previous`]),
    /// made the first time a view changes size.
    rescale: std::sync::OnceLock<BlitPipeline>,
    accumulate: std::sync::OnceLock<AccumulatePipeline>,
    /// The largest storage buffer the device binds (a view's running sum).
    max_storage_bytes: u64,
    target_format: wgpu::TextureFormat,
    /// Source of `texture_id` / `image_id`.
    next_id: u64,
    volume: Option<VolumeTexture>,
    volume_generation: u64,
    views: Vec<Option<ViewTarget>>,
    profiler: Option<GpuProfiler>,
    /// The app frame whose prepare calls are being recorded.
    current_frame: u64,
    /// Queries recorded in `current_frame` (its profiler frame must be ended).
    frame_has_queries: bool,
    pending_profiler_frames: usize,
    gpu_times: VecDeque<GpuTime>,
    frames_rendered: Arc<AtomicU64>,
    /// What each timed query in flight measures, by its label.
    queries: std::collections::HashMap<String, QueryInfo>,
    next_query: u64,
    /// Bands of progressive frames measured so far: (view, serial) -> (ms, bands measured).
    band_sums: std::collections::HashMap<(usize, u64), (f64, u32)>,
    /// The cost estimate.
    ms_per_work: CostRates,
}

impl ViewResources {
    pub fn new(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> Result<Self, RenderError> {
        let raymarch = Arc::new(RaymarchPipeline::builtin(device, TARGET_FORMAT)?);
        let profiler = if device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
            let settings = GpuProfilerSettings {
                enable_timer_queries: true,
                enable_debug_groups: false,
                max_num_pending_frames: MAX_PENDING_PROFILER_FRAMES,
            };
            GpuProfiler::new(device, settings).ok()
        } else {
            None
        };
        Ok(Self {
            raymarch,
            pipeline_generation: 0,
            blit: BlitPipeline::new(device, target_format),
            rescale: std::sync::OnceLock::new(),
            accumulate: std::sync::OnceLock::new(),
            max_storage_bytes: device.limits().max_storage_buffer_binding_size.min(device.limits().max_buffer_size),
            target_format,
            next_id: 0,
            volume: None,
            volume_generation: 0,
            views: Vec::new(),
            profiler,
            current_frame: u64::MAX,
            frame_has_queries: false,
            pending_profiler_frames: 0,
            gpu_times: VecDeque::new(),
            frames_rendered: Arc::default(),
            queries: Default::default(),
            next_query: 0,
            band_sums: Default::default(),
            ms_per_work: Default::default(),
        })
    }

    pub fn has_timestamps(&self) -> bool {
        self.profiler.is_some()
    }

    pub fn volume(&self) -> Option<&VolumeTexture> {
        self.volume.as_ref()
    }

    /// Counts raymarch passes recorded (idle frames add none); shared so the
    /// app and tests can read it without the renderer lock.
    pub fn frames_rendered_counter(&self) -> Arc<AtomicU64> {
        self.frames_rendered.clone()
    }

    /// Uploads a new volume; on error the previous one stays.
    pub fn set_volume(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        volume: &Volume,
        mips: &MipChain,
        skip: SkipData,
    ) -> Result<(), RenderError> {
        let texture = VolumeTexture::upload(device, queue, volume, mips, skip)?;
        // Submits the upload's writes now: until a submit, wgpu keeps them
        // (and the textures they fill) even when no frame is drawn.
        queue.submit(std::iter::empty());
        self.swap_volume(Some(texture));
        Ok(())
    }

    /// Shows `texture` (uploaded elsewhere: the loader thread makes them;
    /// `None`: no volume) in place of the volume before, which it returns (a preview's
    /// previous volume comes back through it when the full load fails).
    pub fn swap_volume(&mut self, texture: Option<VolumeTexture>) -> Option<VolumeTexture> {
        self.volume_generation += 1;
        self.views.clear();
        std::mem::replace(&mut self.volume, texture)
    }

    /// Changes with every volume shown ([`Self::swap_volume`]).
    pub fn volume_generation(&self) -> u64 {
        self.volume_generation
    }

    /// The volume generation of view `index`'s finished image (its last
    /// whole frame, or its accumulated mean): when it is the current one,
    /// the volume shown has been painted.
    pub fn shown_generation(&self, index: usize) -> Option<u64> {
        let target = self.views.get(index)?.as_ref()?;
        match &target.accumulation {
            Some(a) if a.done > 0 => Some(a.base.volume_generation),
            _ => target.rendered.as_ref().map(|k| k.volume_generation),
        }
    }

    /// Compiles the pipeline that `params` draw a volume of this kind with
    /// on a thread of its own, so that the first frame of a volume still
    /// loading does not wait for it (on lavapipe a variant takes 0.1-0.4 s:
    /// docs/PERFORMANCE.md, "A first image while a large file loads"). A
    /// frame that needs it meanwhile waits for that compile, not a second one.
    pub fn compile_ahead(&self, device: &wgpu::Device, params: &RenderParams, scalar: bool) {
        let key = crate::render::raymarch::VariantKey::of(params, scalar, params.label_volume.is_some());
        let (pipeline, device) = (self.raymarch.clone(), device.clone());
        let spawned = std::thread::Builder::new().name("compile ahead".to_owned()).spawn(move || {
            pipeline.variant(&device, &key);
        });
        // No thread: the first frame compiles it, as without this.
        drop(spawned);
    }

    /// Rebuilds the raymarch pipeline from new WGSL; on error the last good one stays.
    pub fn reload_shader(&mut self, device: &wgpu::Device, source: &str, path: &str) -> Result<(), RenderError> {
        let pipeline = RaymarchPipeline::new(device, source, path, TARGET_FORMAT)?;
        self.raymarch = Arc::new(pipeline);
        self.pipeline_generation += 1;
        self.views.clear();
        Ok(())
    }

    /// What the samples a frame skips depend on besides its [`CostClass`]:
    /// the volume, the TF, the iso value and the acceleration keys.
    fn cost_context(&self, params: &RenderParams) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        self.volume_generation.hash(&mut h);
        let t = &params.transfer;
        let floats = t.range.iter().flatten().chain(t.opacity.iter().flatten()).chain(t.color.iter().flatten());
        // Destructured, so a new acceleration key cannot be left out.
        let crate::params::Accel {
            jitter,
            jitter_seed,
            early_termination,
            termination_threshold,
            skipping,
            macrocell_size,
            light_volume_size,
            jitter_frame: _,
        } = &params.accel;
        floats.chain(params.iso_value.iter()).chain([termination_threshold]).for_each(|v| v.to_bits().hash(&mut h));
        (jitter, jitter_seed, early_termination, skipping, macrocell_size, light_volume_size).hash(&mut h);
        params.classification.hash(&mut h);
        h.finish()
    }

    fn key(&self, params: &RenderParams, size: [u32; 2]) -> RenderKey {
        RenderKey { params: params.clone(), size, volume_generation: self.volume_generation, pipeline_generation: self.pipeline_generation }
    }

    /// Bands a new frame of `params` at `size` is split into: its GPU ms
    /// predicted from the time per sample of earlier frames ([`CostRates`];
    /// `context` is [`Self::cost_context`] of `params`).
    fn band_count(&self, params: &RenderParams, size: [u32; 2], tiling: Tiling, preview: bool, context: u64) -> u32 {
        let class = CostClass::of(params);
        match tiling {
            Tiling::Off => 1,
            Tiling::Bands(n) => n,
            Tiling::Budget(budget) => match self.ms_per_work.rate(class, context, preview).map(|rate| rate * frame_work(params, size)) {
                Some(ms) if ms > budget => {
                    let bands = (ms / (0.5 * budget)).ceil() as u32;
                    // A borrowed rate can be far off (a naive stage 5 rate gave a
                    // 65 ms composite frame 71 bands): no more bands than a first
                    // frame gets, until this class is measured in this context.
                    if self.ms_per_work.measured(class, context, preview) { bands } else { bands.min(UNMEASURED_BANDS) }
                }
                Some(_) => 1,
                None => UNMEASURED_BANDS,
            },
        }
        .clamp(1, size[1].max(1))
    }

    /// When the app should draw again for view `index` to show `params` at
    /// `size`, asked in the UI pass before this frame's paint callback
    /// renders: at once while a frame comes in bands (the band this frame
    /// draws is not the last); shortly after a frame drawn in one pass (to
    /// collect its GPU time); `None` once it is shown. The view renders in
    /// its paint callback, after the UI pass could ask, so without this the
    /// next band, or the time, would wait for the next input event.
    pub fn next_frame_wanted(
        &self,
        index: usize,
        params: &RenderParams,
        size: [u32; 2],
        tiling: Tiling,
        preview: bool,
    ) -> Option<std::time::Duration> {
        self.volume.as_ref()?;
        let target = self.views.get(index).and_then(Option::as_ref).filter(|t| t.size == size);
        let frames = self.accumulation_frames(params, preview, size);
        if frames > 1 {
            // Accumulating: the next frame at once, until the last is drawn.
            let done = self.accumulated(index, params, size).filter(|_| target.is_some()).unwrap_or(0);
            return match frames - done.min(frames) {
                0 => None,
                1 => {
                    let mut last = params.clone();
                    last.accel.jitter_frame = params.accel.jitter_frame.wrapping_add(done);
                    self.frame_wanted(target, &last, size, tiling, preview).or(Some(std::time::Duration::ZERO))
                }
                _ => Some(std::time::Duration::ZERO),
            };
        }
        self.frame_wanted(target, params, size, tiling, preview)
    }

    /// [`Self::next_frame_wanted`] of one frame of `params` into `target`.
    fn frame_wanted(
        &self,
        target: Option<&ViewTarget>,
        params: &RenderParams,
        size: [u32; 2],
        tiling: Tiling,
        preview: bool,
    ) -> Option<std::time::Duration> {
        if target.and_then(|t| t.rendered.as_ref()).is_some_and(|k| k.is_of(self, params, size)) {
            return None;
        }
        let progress = target.and_then(|t| t.progress.as_ref()).filter(|p| p.key.is_of(self, params, size));
        let more_bands = match progress {
            Some(p) => p.done + 1 < p.bands,
            None => self.band_count(params, size, tiling, preview, self.cost_context(params)) > 1,
        };
        Some(if more_bands { std::time::Duration::ZERO } else { TIME_COLLECTION_DELAY })
    }

    /// `(bands done, bands)` of view `index`'s progressive frame in progress.
    pub fn progress(&self, index: usize) -> Option<(u32, u32)> {
        let p = self.views.get(index)?.as_ref()?.progress.as_ref()?;
        Some((p.done, p.bands))
    }

    /// Called from the first `prepare` of each app frame: the previous frame's
    /// command buffers have been submitted by now, so its profiler frame ends.
    pub(crate) fn begin_frame(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, frame: u64) {
        if frame == self.current_frame {
            return;
        }
        self.current_frame = frame;
        if self.frame_has_queries {
            if let Some(profiler) = &mut self.profiler
                && profiler.end_frame().is_ok()
            {
                self.pending_profiler_frames += 1;
            }
            self.frame_has_queries = false;
        }
        let must_wait = self.pending_profiler_frames + 1 >= MAX_PENDING_PROFILER_FRAMES;
        self.collect_profiler_results(device, queue, must_wait);
    }

    fn ensure_view(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, index: usize, size: [u32; 2]) -> Option<&mut ViewTarget> {
        let volume = self.volume.as_ref()?;
        if self.views.len() <= index {
            self.views.resize_with(index + 1, || None);
        }
        let slot = &mut self.views[index];
        if slot.as_ref().is_none_or(|t| t.size != size) {
            let previous = slot.take().filter(|t| t.has_content).map(|t| t.view);
            let usage = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::COPY_DST;
            let (texture, view) = create_image_texture(device, "view image", size[0], size[1], usage);
            let blit_bind_group = self.blit.bind_group(device, &view);
            let bindings = RaymarchBindings::new(device, queue, volume);
            self.next_id += 1;
            let texture_id = self.next_id;
            *slot = Some(ViewTarget {
                bindings,
                texture,
                view,
                texture_id,
                image_id: 0,
                blit_bind_group,
                size,
                rendered: None,
                has_content: false,
                progress: None,
                band: None,
                previous,
                accum: None,
                accumulation: None,
            });
        }
        slot.as_mut()
    }

    /// Records the raymarch of view `index` unless its image is already
    /// current: in one pass, or (see [`Tiling`]) the next band of a
    /// progressive frame. A change of key abandons a frame in progress.
    /// With jitter and `accumulate = K > 1` (not in a preview) the image is
    /// the mean of frames 0..K-1 ([`accumulate`]): each call renders (a band
    /// of) the next frame, and a finished frame is added to the sum.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn render_view(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        index: usize,
        params: &RenderParams,
        size: [u32; 2],
        preview: bool,
        tiling: Tiling,
    ) -> Option<wgpu::CommandBuffer> {
        self.ensure_view(device, queue, index, size)?;
        let frames = self.accumulation_frames(params, preview, size);
        if frames <= 1 {
            self.views[index].as_mut()?.accumulation = None;
            // Every paint asks; a current image costs a comparison, not a copy of
            // the parameters or the cost estimate.
            if self.views[index].as_ref()?.rendered.as_ref().is_some_and(|k| k.is_of(self, params, size)) {
                return None;
            }
            return self.record_frame(device, queue, index, params, size, preview, tiling, None).map(|e| e.finish());
        }
        let done = self.accumulated(index, params, size).unwrap_or(0);
        if done >= frames {
            return None;
        }
        let mut frame = params.clone();
        frame.accel.jitter_frame = params.accel.jitter_frame.wrapping_add(done);
        let base = self.key(params, size);
        let already = self.views[index].as_ref()?.rendered.as_ref().is_some_and(|k| k.is_of(self, &frame, size));
        let mut encoder = if already {
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("view accumulate") })
        } else {
            self.record_frame(device, queue, index, &frame, size, preview, tiling, Some((done + 1, frames)))?
        };
        let finished = self.views[index].as_ref()?.rendered.as_ref().is_some_and(|k| k.is_of(self, &frame, size));
        let pipeline = self.accumulate.get_or_init(|| AccumulatePipeline::new(device));
        let blit = &self.blit;
        let target = self.views[index].as_mut()?;
        if finished {
            if target.accum.is_none() {
                self.next_id += 1;
                target.accum = Some(AccumTarget::new(device, pipeline, &target.view, size, |v| blit.bind_group(device, v), self.next_id));
            }
            let accum = target.accum.as_ref().expect("made above");
            accum.record(queue, &mut encoder, pipeline, done + 1, params.gamma);
            self.next_id += 1;
            target.image_id = self.next_id;
        }
        target.accumulation = Some(Accumulation { base, done: done + u32::from(finished) });
        Some(encoder.finish())
    }

    /// Frames a view of `params` at `size` accumulates ([`accumulate::frames_of`]),
    /// 1 when its running sum would not fit a storage buffer of the device.
    fn accumulation_frames(&self, params: &RenderParams, preview: bool, size: [u32; 2]) -> u32 {
        let bytes = accumulate::sum_bytes(size);
        if bytes > self.max_storage_bytes { 1 } else { accumulate::frames_of(params, preview) }
    }

    /// Frames in view `index`'s sum when it accumulates `params` at `size`
    /// (`None`: it accumulates something else, or nothing).
    fn accumulated(&self, index: usize, params: &RenderParams, size: [u32; 2]) -> Option<u32> {
        let a = self.views.get(index)?.as_ref()?.accumulation.as_ref()?;
        a.base.is_of(self, params, size).then_some(a.done)
    }

    /// `(frames in the sum, frames)` of view `index`'s accumulation as it
    /// will stand once this frame's paint callback showing `params` at
    /// `size` has run (asked in the UI pass, before it): None while the view
    /// does not accumulate, or before its first frame is in.
    pub fn accumulation_after_paint(&self, index: usize, params: &RenderParams, size: [u32; 2], preview: bool) -> Option<(u32, u32)> {
        let frames = self.accumulation_frames(params, preview, size);
        if frames <= 1 || self.volume.is_none() {
            return None;
        }
        let target = self.views.get(index).and_then(Option::as_ref).filter(|t| t.size == size);
        let done = self.accumulated(index, params, size).filter(|_| target.is_some()).unwrap_or(0);
        if done >= frames {
            return Some((frames, frames));
        }
        // The frame this paint draws is finished unless bands of it remain.
        let mut frame = params.clone();
        frame.accel.jitter_frame = params.accel.jitter_frame.wrapping_add(done);
        let banded = target.and_then(|t| t.progress.as_ref()).filter(|p| p.key.is_of(self, &frame, size));
        let finishes = banded.is_none_or(|p| p.done + 1 >= p.bands);
        let done = done + u32::from(finishes);
        (done > 0).then_some((done, frames))
    }

    /// Records frame `params` (or its next band) into view `index`'s image.
    #[allow(clippy::too_many_arguments)]
    fn record_frame(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        index: usize,
        params: &RenderParams,
        size: [u32; 2],
        preview: bool,
        tiling: Tiling,
        frame: Option<(u32, u32)>,
    ) -> Option<wgpu::CommandEncoder> {
        let key = self.key(params, size);
        let context = self.cost_context(params);
        let bands = self.band_count(params, size, tiling, preview, context);
        let work = frame_work(params, size);
        let volume = self.volume.as_ref()?;
        let target = self.views[index].as_mut()?;
        let continuing = target.progress.as_ref().is_some_and(|p| p.key == key);
        if !continuing && bands > 1 {
            self.next_id += 1;
            let band_height = size[1].div_ceil(bands);
            target.progress =
                Some(Progressive { key: key.clone(), bands: size[1].div_ceil(band_height), band_height, done: 0, serial: self.next_id });
            target.rendered = None;
        } else if !continuing {
            target.progress = None;
        }
        let mut uniforms = RaymarchUniforms::new(params, volume, size[0], size[1]);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("view raymarch") });
        // The last image goes under a new size's first bands; a frame in one
        // pass covers it all at once.
        if let Some(previous) = target.previous.take()
            && !continuing
            && bands > 1
        {
            let rescale = self.rescale.get_or_init(|| BlitPipeline::new(device, TARGET_FORMAT));
            rescale.draw_into(device, &mut encoder, &previous, &target.view);
        }
        let band = target.progress.as_ref().map(|p| (p.done, p.band_height, p.bands, p.serial));
        if let Some((k, band_height, _, _)) = band {
            uniforms.pixel_offset = glam::Vec2::new(0.0, (k * band_height) as f32);
        }
        target.bindings.prepare((device, queue), &mut encoder, &self.raymarch, volume, params, &uniforms, None);
        self.next_query += 1;
        let label = format!("view{index} #{}", self.next_query);
        let query = self.profiler.as_ref().map(|p| p.begin_pass_query(label.clone(), &mut encoder));
        let writes = query.as_ref().and_then(|q| q.render_pass_timestamp_writes());
        match band {
            None => target.bindings.record_pass(device, &mut encoder, &self.raymarch, params, &target.view, size, writes),
            Some((k, band_height, _, _)) => {
                let band_size = [size[0], band_height];
                if target.band.as_ref().is_none_or(|b| b.2 != band_size) {
                    let (texture, view) =
                        create_image_texture(device, "view band", band_size[0], band_size[1], wgpu::TextureUsages::COPY_SRC);
                    target.band = Some((texture, view, band_size));
                }
                let (band_texture, band_view, _) = target.band.as_ref().expect("made above");
                target.bindings.record_pass(device, &mut encoder, &self.raymarch, params, band_view, band_size, writes);
                let y = k * band_height;
                encoder.copy_texture_to_texture(
                    band_texture.as_image_copy(),
                    wgpu::TexelCopyTextureInfo {
                        texture: &target.texture,
                        mip_level: 0,
                        origin: wgpu::Origin3d { x: 0, y, z: 0 },
                        aspect: wgpu::TextureAspect::All,
                    },
                    wgpu::Extent3d { width: size[0], height: band_height.min(size[1] - y), depth_or_array_layers: 1 },
                );
            }
        }
        if let (Some(profiler), Some(query)) = (&mut self.profiler, query) {
            profiler.end_query(&mut encoder, query);
            profiler.resolve_queries(&mut encoder);
            self.frame_has_queries = true;
            let (band_work, band_info) = match band {
                Some((_, _, bands, serial)) => (work / bands as f64, Some((serial, bands))),
                None => (work, None),
            };
            let class = CostClass::of(params);
            let steps = params.steps;
            self.queries
                .insert(label, QueryInfo { view: index, preview, size, work: band_work, class, context, band: band_info, steps, frame });
        }
        target.has_content = true;
        match &mut target.progress {
            Some(p) => {
                p.done += 1;
                if p.done == p.bands {
                    target.progress = None;
                    target.rendered = Some(key);
                }
            }
            None => target.rendered = Some(key),
        }
        self.next_id += 1;
        target.image_id = self.next_id;
        self.frames_rendered.fetch_add(1, Ordering::Relaxed);
        Some(encoder)
    }

    pub(crate) fn blit_target_format(&self) -> wgpu::TextureFormat {
        self.target_format
    }

    /// The texture view `index` shows now: its finished image, or a
    /// progressive frame's bands so far over the last one.
    pub(crate) fn shown_texture(&self, index: usize) -> Option<&wgpu::Texture> {
        let target = self.views.get(index)?.as_ref()?;
        match target.accumulated() {
            Some(accum) => Some(&accum.texture),
            None => Some(&target.texture).filter(|_| target.has_content),
        }
    }

    /// View `index`'s finished image: `(texture id, image id, view, texture)`
    /// of the accumulated mean so far, or of its last finished frame.
    fn finished_image(&self, index: usize) -> Option<(u64, u64, &wgpu::TextureView, &wgpu::Texture)> {
        let target = self.views.get(index)?.as_ref()?;
        match target.accumulated() {
            Some(a) => Some((a.texture_id, target.image_id, &a.view, &a.texture)),
            None => target.rendered.is_some().then_some((target.texture_id, target.image_id, &target.view, &target.texture)),
        }
    }

    /// `(texture_id, image_id)` of a rendered view.
    pub(crate) fn target_ids(&self, index: usize) -> Option<(u64, u64)> {
        self.finished_image(index).map(|(t, i, _, _)| (t, i))
    }

    pub(crate) fn image_view(&self, index: usize) -> Option<&wgpu::TextureView> {
        self.finished_image(index).map(|(_, _, v, _)| v)
    }

    pub(crate) fn image_texture(&self, index: usize) -> Option<&wgpu::Texture> {
        self.finished_image(index).map(|(_, _, _, t)| t)
    }

    /// Renders `params` at `width` x `height` into a fresh texture with the
    /// views' pipeline and volume and reads it back (blocking): the export.
    /// The same pass as `volwb render`, so the same pixels (with jitter, the
    /// mean of `accumulate` frames, as there).
    pub fn render_image(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        params: &RenderParams,
        width: u32,
        height: u32,
    ) -> Result<image::RgbaImage, RenderError> {
        crate::accumulate::accumulate(params, |frame| self.render_frame_image(device, queue, frame, width, height))
    }

    /// One frame of [`Self::render_image`].
    fn render_frame_image(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        params: &RenderParams,
        width: u32,
        height: u32,
    ) -> Result<image::RgbaImage, RenderError> {
        let volume = self.volume.as_ref().ok_or_else(|| RenderError::Gpu("no volume loaded".into()))?;
        check_image_size(device, width, height)?;
        let (texture, view) = create_image_texture(device, "export image", width, height, wgpu::TextureUsages::COPY_SRC);
        let mut bindings = RaymarchBindings::new(device, queue, volume);
        let uniforms = RaymarchUniforms::new(params, volume, width, height);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("export raymarch") });
        bindings.prepare((device, queue), &mut encoder, &self.raymarch, volume, params, &uniforms, None);
        bindings.record_pass(device, &mut encoder, &self.raymarch, params, &view, [width, height], None);
        let readback = ImageReadback::record(device, &mut encoder, &texture);
        queue.submit([encoder.finish()]);
        readback.read_blocking(device).map_err(RenderError::Readback)
    }
}

/// One view's draw for one frame: what to render and at what pixel size.
pub struct ViewCallback {
    /// Which view (0 in the single view, 0..4 in compare layouts).
    pub view: usize,
    pub params: RenderParams,
    /// Offscreen image size in pixels (viewport size times render scale).
    pub size: [u32; 2],
    /// The app's frame counter, so the first prepare of a frame is known.
    pub frame: u64,
    /// `params` are a drag preview's (for the timing readout).
    pub preview: bool,
    pub tiling: Tiling,
}

impl egui_wgpu::CallbackTrait for ViewCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen_descriptor: &egui_wgpu::ScreenDescriptor,
        _egui_encoder: &mut wgpu::CommandEncoder,
        callback_resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(resources) = callback_resources.get_mut::<ViewResources>() else {
            return Vec::new();
        };
        resources.begin_frame(device, queue, self.frame);
        resources.render_view(device, queue, self.view, &self.params, self.size, self.preview, self.tiling).into_iter().collect()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        callback_resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(resources) = callback_resources.get::<ViewResources>() else { return };
        let Some(Some(target)) = resources.views.get(self.view) else { return };
        let bind_group = match target.accumulated() {
            Some(accum) => &accum.blit_bind_group,
            None if target.has_content => &target.blit_bind_group,
            None => return,
        };
        render_pass.set_pipeline(&resources.blit.pipeline);
        render_pass.set_bind_group(0, bind_group, &[]);
        render_pass.draw(0..3, 0..1);
    }
}
