//! Loads volumes off the UI thread: file or built-in, then the mip chain and
//! the skipping grids, then the GPU textures, so the UI thread only swaps
//! them in. A large volume sends a coarse preview first (one of its mip
//! levels, prepared and uploaded on its own, [`Preview`]), shown while the
//! rest loads. A load shows its stage and progress, can be cancelled (the
//! previous volume stays, or comes back from under a preview), and a panic
//! in it arrives as the load's error.

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use egui_wgpu::wgpu;

use crate::app::background::{BackgroundTask, TaskError};
use crate::params::RenderParams;
use crate::render::RenderError;
use crate::render::volume_texture::VolumeTexture;
use crate::volume::histogram::{DEFAULT_BINS, Histogram};
use crate::volume::labels::{LabelReadError, LabelVolume};
use crate::volume::load;
use crate::volume::load::VolumeError;
use crate::volume::mips::{MipChain, level_dims};
use crate::volume::prepared::{PreparedVolume, SkipData};
use crate::volume::progress::{self, LoadProgress};
use crate::volume::{Volume, voxel_count};

/// Level 0 above this many voxels gets a coarse preview first: at 16 Mi
/// (256^3) the whole load takes about 0.4 s on lavapipe's 2-core machine,
/// so a preview would only add work (docs/PERFORMANCE.md, "A first image
/// while a large file loads").
pub const PREVIEW_ABOVE_VOXELS: usize = 16 << 20;

/// The preview is the first mip level with at most this many voxels
/// (4 Mi: 128 x 128 x 150 of a 512 x 512 x 600 CT, uploaded in about 30 ms).
pub const PREVIEW_MAX_VOXELS: usize = 4 << 20;

/// Why a load gave no volume.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("{spec} is a preset, not a volume: start volwb with --preset {spec}, or drop it on the window")]
    IsPreset { spec: String },
    /// The file did not read (the loader's message names it).
    #[error(transparent)]
    Volume(#[from] VolumeError),
    /// Cancelled between reading and preparing.
    #[error("{0}")]
    Stopped(std::io::Error),
    /// The label volume loaded with it failed (on one line: a loader's
    /// message may hold a file's own line breaks).
    #[error("{}", crate::text::one_line(&.0.to_string()))]
    Labels(#[from] LabelReadError),
    /// The loader thread panicked or vanished.
    #[error("{spec}: {source}")]
    Task { spec: String, source: TaskError },
    /// A load whose preview was shown was cancelled (or replaced by another
    /// load): what the preview replaced comes back, and nothing is reported.
    #[error("{spec}: {}", progress::CANCELLED)]
    Cancelled { spec: String },
}

/// A coarse preview of a large volume, sent before the full one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PreviewOf {
    /// The mip level of the full volume the preview is.
    pub level: u32,
    /// The full volume's level-0 dims.
    pub full_dims: [u32; 3],
}

/// A finished load: the spec it was started with and the volume or the error.
pub struct Loaded {
    pub spec: String,
    /// The volume, or why there is none.
    pub result: Result<PreparedVolume, LoadError>,
    pub seconds: f64,
}

impl Loaded {
    pub fn new(spec: impl Into<String>, result: Result<PreparedVolume, LoadError>, seconds: f64) -> Self {
        Self { spec: spec.into(), result, seconds }
    }
}

/// What the loader thread hands the app: a load (or a coarse preview of
/// one), with what it made of it beside the volume.
pub struct Arrival {
    pub loaded: Loaded,
    /// Set when this is a coarse preview; the full volume follows.
    pub preview: Option<PreviewOf>,
    /// The volume's textures, uploaded on the loader thread (`None`: not
    /// uploaded, as by a loader without a device: the UI thread uploads).
    pub texture: Option<Result<VolumeTexture, RenderError>>,
    /// The starting parameters of a volume opened without a preset
    /// (`first_image::starting_params`), computed on the loader thread from
    /// the FULL volume, so that the preview and the full image share them.
    pub starting: Option<RenderParams>,
    /// The TF editor's histogram of a scalar volume, counted on the loader
    /// thread (`None`: the editor counts it when it first shows).
    pub histogram: Option<Histogram>,
}

impl From<Loaded> for Arrival {
    /// A load with nothing made beside it (a load on the UI thread).
    fn from(loaded: Loaded) -> Self {
        Self { loaded, preview: None, texture: None, starting: None, histogram: None }
    }
}

/// The TF editor's histogram of `volume` ([`crate::app::transfer::TransferUi`]).
fn editor_histogram(volume: &Volume) -> Option<Histogram> {
    Histogram::of_volume(volume, DEFAULT_BINS)
}

/// What a load runs: [`load_now`] (tests put a failing one in its place).
pub type LoadFn = fn(&str) -> Loaded;

/// The device and queue the loader thread uploads with. A load can start
/// before the window (and its device) exists: its thread waits here once
/// the volume is prepared, until the app provides them.
#[derive(Clone, Default)]
pub struct GpuSlot(Arc<(Mutex<Option<Gpu>>, Condvar)>);

/// A device and its queue.
type Gpu = (wgpu::Device, wgpu::Queue);

impl GpuSlot {
    /// Gives the loads waiting on this slot (and later ones) the device.
    pub fn provide(&self, device: &wgpu::Device, queue: &wgpu::Queue) {
        let (slot, ready) = &*self.0;
        *slot.lock().unwrap_or_else(|e| e.into_inner()) = Some((device.clone(), queue.clone()));
        ready.notify_all();
    }

    /// The device, once provided; a cancelled load stops waiting.
    fn wait(&self) -> std::io::Result<Gpu> {
        let (slot, ready) = &*self.0;
        let mut held = slot.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            if let Some(gpu) = held.as_ref() {
                return Ok(gpu.clone());
            }
            progress::check()?;
            held = ready.wait_timeout(held, Duration::from_millis(20)).unwrap_or_else(|e| e.into_inner()).0;
        }
    }
}

/// Wakes the UI when the loader thread has something for it (a preview, the
/// finished load), so the UI need not poll at a high rate while a load runs:
/// on a machine without a GPU every UI frame is drawn on the CPU the load
/// needs (docs/PERFORMANCE.md, "A first image while a large file loads").
/// Set once the window exists; a load started before it sees the context
/// when it comes.
#[derive(Clone, Default)]
pub struct Waker(Arc<Mutex<Option<egui::Context>>>);

impl Waker {
    pub fn set(&self, ctx: &egui::Context) {
        *self.0.lock().unwrap_or_else(|e| e.into_inner()) = Some(ctx.clone());
    }

    fn wake(&self) {
        if let Some(ctx) = &*self.0.lock().unwrap_or_else(|e| e.into_inner()) {
            ctx.request_repaint();
        }
    }
}

/// Holds a load after its preview until opened (tests: to see the preview
/// before the full volume lands).
#[derive(Clone, Default)]
pub struct Gate(Arc<(Mutex<bool>, Condvar)>);

impl Gate {
    pub fn open(&self) {
        let (open, changed) = &*self.0;
        *open.lock().unwrap_or_else(|e| e.into_inner()) = true;
        changed.notify_all();
    }

    fn pass(&self) -> std::io::Result<()> {
        let (open, changed) = &*self.0;
        let mut is_open = open.lock().unwrap_or_else(|e| e.into_inner());
        while !*is_open {
            progress::check()?;
            is_open = changed.wait_timeout(is_open, Duration::from_millis(20)).unwrap_or_else(|e| e.into_inner()).0;
        }
        Ok(())
    }
}

/// What the loader thread does besides loading: the preview, the starting
/// parameters, the upload. Installed on the thread for the load, as the
/// progress is, so that a [`LoadFn`] keeps its signature.
struct Job {
    previews: Sender<Arrival>,
    /// The parameters and view aspect to fit the volume from.
    fit: Option<(RenderParams, f32)>,
    preview_above: usize,
    gpu: Option<GpuSlot>,
    gate: Option<Gate>,
    waker: Waker,
    started: Instant,
    /// Filled once computed (with the preview, or after the load).
    starting: RefCell<Option<RenderParams>>,
}

thread_local! {
    static JOB: RefCell<Option<Rc<Job>>> = const { RefCell::new(None) };
}

fn with_job<R>(f: impl FnOnce(&Job) -> R) -> Option<R> {
    let job = JOB.with(|j| j.borrow().clone())?;
    Some(f(&job))
}

struct Pending {
    /// Dropping a load (a dropped loader, a preload nobody took) stops it.
    _stop_on_drop: StopOnDrop,
    spec: String,
    started: Instant,
    progress: Arc<LoadProgress>,
    task: BackgroundTask<Arrival>,
    previews: Receiver<Arrival>,
    /// A preview of this load has been handed to the app.
    preview_sent: bool,
}

struct StopOnDrop(Arc<LoadProgress>);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        self.0.cancel();
    }
}

/// A load in progress, for the progress indicator.
pub struct LoadStatus<'a> {
    pub spec: &'a str,
    pub seconds: f64,
    /// What it does now ("reading", "building the mip chain", ...).
    pub stage: String,
    /// Share of the stage done, when known.
    pub fraction: Option<f32>,
}

pub struct VolumeLoader {
    pending: Option<Pending>,
    /// The function a load runs.
    pub load_fn: LoadFn,
    /// Where loads upload their textures (`None`: the UI thread uploads).
    pub gpu: Option<GpuSlot>,
    /// Level 0 above this many voxels gets a coarse preview first
    /// ([`PREVIEW_ABOVE_VOXELS`]; tests lower it; `usize::MAX`: never).
    pub preview_above: usize,
    /// Holds each load after its preview until opened (tests).
    pub gate: Option<Gate>,
    /// Wakes the UI when a preview or the finished load arrives.
    pub waker: Waker,
    /// A cancelled load had shown its preview: [`Self::poll`] says so once,
    /// so the app brings back what the preview replaced.
    cancelled_preview: Option<String>,
}

impl Default for VolumeLoader {
    fn default() -> Self {
        Self {
            pending: None,
            load_fn: load_now,
            gpu: None,
            preview_above: PREVIEW_ABOVE_VOXELS,
            gate: None,
            waker: Waker::default(),
            cancelled_preview: None,
        }
    }
}

/// Loads `spec` and builds its mips and grids on the calling thread (on the
/// loader thread, with its preview and starting parameters).
pub fn load_now(spec: &str) -> Loaded {
    let started = Instant::now();
    if crate::app::presets::is_preset_file(std::path::Path::new(spec)) {
        let error = LoadError::IsPreset { spec: spec.to_owned() };
        return Loaded::new(spec, Err(error), 0.0);
    }
    let result = in_loader_pool(|| load::load(spec)).map_err(LoadError::Volume).and_then(|volume| {
        crate::app::start::mark("the volume is read");
        // A cancelled load stops here rather than build what nobody will see.
        progress::check().map_err(LoadError::Stopped)?;
        prepare(spec, volume)
    });
    Loaded::new(spec, result, started.elapsed().as_secs_f64())
}

/// The mip chain and the skipping data of `volume` (as
/// [`PreparedVolume::new`]), with the preview sent between the two when the
/// loader thread asks for one.
fn prepare(spec: &str, volume: Volume) -> Result<PreparedVolume, LoadError> {
    progress::begin("building the mip chain", 0);
    let mips = in_loader_pool(|| MipChain::build(&volume));
    crate::app::start::mark("its mip chain is built");
    with_job(|job| send_preview(job, spec, &volume, &mips)).transpose()?;
    progress::begin("scanning the macrocells", 0);
    let skip = in_loader_pool(|| SkipData::build(&volume, &mips));
    crate::app::start::mark("its skipping data is built");
    Ok(PreparedVolume { volume, mips, skip })
}

/// The starting parameters of `volume` for `job` (once).
fn fit(job: &Job, volume: &Volume) -> Option<RenderParams> {
    let (base, aspect) = job.fit.as_ref().filter(|_| volume.is_scalar())?;
    let mut starting = job.starting.borrow_mut();
    Some(starting.get_or_insert_with(|| crate::first_image::starting_params(volume, base, *aspect)).clone())
}

/// The level of a volume of `dims` its preview shows: the first with at
/// most [`PREVIEW_MAX_VOXELS`] voxels (the coarsest when none has).
pub fn preview_level(dims: [u32; 3], level_count: u32) -> u32 {
    (1..level_count).find(|&k| voxel_count(level_dims(dims, k)) <= PREVIEW_MAX_VOXELS).unwrap_or(level_count.saturating_sub(1))
}

/// Sends `volume`'s preview when it is large enough: prepared, uploaded and
/// with the starting parameters of the full volume.
fn send_preview(job: &Job, spec: &str, volume: &Volume, mips: &MipChain) -> Result<(), LoadError> {
    let starting = fit(job, volume);
    if volume.voxel_count() <= job.preview_above || volume.frames.is_some() || mips.level_count() < 2 {
        return Ok(());
    }
    progress::begin("preparing a coarse preview", 0);
    let level = preview_level(volume.dims, mips.level_count());
    let small = crate::volume::lod::level_volume(volume, mips, level);
    let small_mips = MipChain::build(&small);
    let skip = SkipData::build(&small, &small_mips);
    let prepared = PreparedVolume { volume: small, mips: small_mips, skip };
    crate::app::start::mark("the preview is prepared");
    let texture = upload(job, &prepared).map_err(LoadError::Stopped)?;
    crate::app::start::mark("the preview is uploaded");
    let preview = Arrival {
        histogram: editor_histogram(&prepared.volume),
        loaded: Loaded::new(spec, Ok(prepared), job.started.elapsed().as_secs_f64()),
        preview: Some(PreviewOf { level, full_dims: volume.dims }),
        texture,
        starting,
    };
    // Nobody listening: the load was dropped, and stops at its next check.
    let _ = job.previews.send(preview);
    job.waker.wake();
    if let Some(gate) = &job.gate {
        gate.pass().map_err(LoadError::Stopped)?;
    }
    Ok(())
}

/// `prepared`'s textures made with the job's device (waiting for it), or
/// `None` without one; an error only when cancelled while waiting.
fn upload(job: &Job, prepared: &PreparedVolume) -> std::io::Result<Option<Result<VolumeTexture, RenderError>>> {
    let Some(slot) = &job.gpu else { return Ok(None) };
    progress::begin("waiting for the window's GPU device", 0);
    let (device, queue) = slot.wait()?;
    crate::app::start::mark("the loader has the device");
    progress::begin("uploading to the GPU", 0);
    let texture = in_loader_pool(|| VolumeTexture::upload(&device, &queue, &prepared.volume, &prepared.mips, prepared.skip.clone()));
    // Submits the upload's writes now: until a submit, wgpu keeps them (and
    // the textures they fill) even when no frame is drawn.
    queue.submit(std::iter::empty());
    Ok(Some(texture))
}

/// `loaded` with the label volume `labels` read and attached (SPEC §8); a
/// label volume that does not load or match fails the whole load.
pub fn with_labels(mut loaded: Loaded, labels: Option<&str>) -> Loaded {
    let (Some(spec), Ok(prepared)) = (labels, &mut loaded.result) else { return loaded };
    progress::begin("reading the label volume", 0);
    match LabelVolume::read(spec, &prepared.volume) {
        Ok(l) => prepared.volume.labels = Some(Arc::new(l)),
        Err(e) => loaded.result = Err(e.into()),
    }
    loaded
}

/// The loader thread's whole load: `load_fn`, the labels, the starting
/// parameters and the upload (the preview goes out from inside `load_fn`).
fn run_job(job: Job, spec: &str, labels: Option<&str>, load_fn: LoadFn) -> Arrival {
    let job = Rc::new(job);
    JOB.with(|j| *j.borrow_mut() = Some(job.clone()));
    let mut arrival = Arrival::from(with_labels(load_fn(spec), labels));
    JOB.with(|j| *j.borrow_mut() = None);
    let job: &Job = &job;
    if let Ok(prepared) = &arrival.loaded.result {
        arrival.starting = fit(job, &prepared.volume);
        // The TF editor's histogram is counted while the upload runs (mostly
        // one thread: the texture writes), on the loader's own pool.
        let (uploaded, histogram) = std::thread::scope(|scope| {
            let counting = scope.spawn(|| in_loader_pool(|| editor_histogram(&prepared.volume)));
            (upload(job, prepared), counting.join().ok().flatten())
        });
        arrival.histogram = histogram;
        match uploaded {
            Ok(texture) => {
                crate::app::start::mark("the full volume is uploaded");
                arrival.texture = texture
            }
            Err(e) => arrival.loaded.result = Err(LoadError::Stopped(e)),
        }
    }
    arrival
}

/// Runs `work`, a load's parallel step, on the loader's own threads, apart
/// from rayon's global pool: a UI frame that counts a histogram on the
/// global pool would otherwise wait until the load's whole parallel step is
/// done (rayon's workers finish their own queue before they take injected
/// work), which froze the UI for a second as the preview came in; the OS
/// shares the cores between the two pools instead. Only steps that compute
/// go there, never a wait for the device or a gate: a load blocked on its
/// pool's threads would hold up every other load's steps. The load's
/// progress (its stage, its cancel) goes with the work, and a step with
/// none (a load on the UI thread) gets a progress of its own: a pool thread
/// may run it while it waits inside another load's step, whose progress
/// (cancelled, perhaps) is the thread's own then.
fn in_loader_pool<R: Send>(work: impl FnOnce() -> R + Send) -> R {
    let load = progress::current().unwrap_or_default();
    loader_pool().install(move || progress::run_with(load, work))
}

fn loader_pool() -> &'static rayon::ThreadPool {
    static POOL: std::sync::OnceLock<rayon::ThreadPool> = std::sync::OnceLock::new();
    POOL.get_or_init(|| {
        rayon::ThreadPoolBuilder::new()
            .thread_name(|i| format!("loader-{i}"))
            .build()
            .unwrap_or_else(|_| rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a one-thread pool"))
    })
}

impl VolumeLoader {
    /// Starts loading `spec` on a worker thread; a load already running is
    /// cancelled (and its result dropped).
    pub fn start(&mut self, spec: String) {
        self.start_with_labels(spec, None);
    }

    /// [`Self::start`], then the label volume `labels` read and checked
    /// against the volume on the same worker ([`with_labels`]).
    pub fn start_with_labels(&mut self, spec: String, labels: Option<String>) {
        self.start_fitted(spec, labels, None);
    }

    /// [`Self::start_with_labels`], with the starting parameters fitted
    /// from `fit` (the app's parameters and view aspect) on the worker.
    pub fn start_fitted(&mut self, spec: String, labels: Option<String>, fit: Option<(RenderParams, f32)>) {
        self.cancel();
        let progress = LoadProgress::new();
        let (previews, preview_receiver) = channel();
        let job = Job {
            previews,
            fit,
            preview_above: self.preview_above,
            gpu: self.gpu.clone(),
            gate: self.gate.clone(),
            waker: self.waker.clone(),
            started: Instant::now(),
            starting: RefCell::new(None),
        };
        let (worker_spec, worker_progress, load_fn, waker) = (spec.clone(), progress.clone(), self.load_fn, self.waker.clone());
        let task = BackgroundTask::spawn_then(
            "loader",
            move || progress::run_with(worker_progress, || run_job(job, &worker_spec, labels.as_deref(), load_fn)),
            move || waker.wake(),
        );
        self.pending = Some(Pending {
            _stop_on_drop: StopOnDrop(progress.clone()),
            spec,
            started: Instant::now(),
            progress,
            task,
            previews: preview_receiver,
            preview_sent: false,
        });
    }

    /// Gives this loader's loads (the running one too) the device to upload with.
    pub fn provide_gpu(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) {
        self.gpu.get_or_insert_with(GpuSlot::default).provide(device, queue);
    }

    /// Stops the running load: the previous volume stays (a preview shown
    /// of it goes: [`Self::poll`] says so), and the worker stops at its
    /// next check.
    pub fn cancel(&mut self) {
        if let Some(p) = self.pending.take() {
            p.progress.cancel();
            if p.preview_sent {
                self.cancelled_preview = Some(p.spec);
            }
        }
    }

    /// The spec of the running load.
    pub fn spec(&self) -> Option<&str> {
        self.pending.as_ref().map(|p| p.spec.as_str())
    }

    /// What is loading, for how long, and how far it is.
    pub fn in_progress(&self) -> Option<LoadStatus<'_>> {
        self.pending.as_ref().map(|p| LoadStatus {
            spec: p.spec.as_str(),
            seconds: p.started.elapsed().as_secs_f64(),
            stage: p.progress.stage(),
            fraction: p.progress.fraction(),
        })
    }

    /// What arrived, if anything: a cancelled load's preview to take back
    /// ([`LoadError::Cancelled`]), a preview ([`Arrival::preview`]), or the
    /// finished load (a panic in it is its error).
    pub fn poll(&mut self) -> Option<Arrival> {
        if let Some(spec) = self.cancelled_preview.take() {
            return Some(Loaded::new(spec.clone(), Err(LoadError::Cancelled { spec }), 0.0).into());
        }
        let pending = self.pending.as_mut()?;
        if let Ok(preview) = pending.previews.try_recv() {
            pending.preview_sent = true;
            return Some(preview);
        }
        let outcome = pending.task.poll()?;
        let pending = self.pending.take()?;
        Some(Self::finished(pending.spec, outcome))
    }

    /// Blocks until the running load finishes (tests, start-up with `--wait`);
    /// its preview, if any, is dropped.
    pub fn wait(&mut self) -> Option<Arrival> {
        let pending = self.pending.take()?;
        Some(Self::finished(pending.spec, pending.task.wait()))
    }

    fn finished(spec: String, outcome: Result<Arrival, TaskError>) -> Arrival {
        outcome.unwrap_or_else(|source| Loaded::new(spec.clone(), Err(LoadError::Task { spec, source }), 0.0).into())
    }
}

/// A load started before the window and its device exist (`volwb FILE`),
/// which the app takes over: its thread reads and prepares the volume while
/// the window opens, and uploads once the app gives it the device.
#[derive(Clone, Default)]
pub struct Preload(Arc<Mutex<Option<Preloading>>>);

/// A preload's label volume and loader.
type Preloading = (Option<String>, VolumeLoader);

impl std::fmt::Debug for Preload {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let held = self.0.lock().unwrap_or_else(|e| e.into_inner());
        f.debug_tuple("Preload").field(&held.as_ref().and_then(|(_, l)| l.spec().map(str::to_owned))).finish()
    }
}

impl Preload {
    /// Starts loading `spec` with the label volume `labels`, fitted from
    /// `fit` ([`VolumeLoader::start_fitted`]); it waits for a device to
    /// upload with.
    pub fn start(spec: &str, labels: Option<String>, fit: Option<(RenderParams, f32)>) -> Self {
        let mut loader = VolumeLoader { gpu: Some(GpuSlot::default()), ..Default::default() };
        loader.start_fitted(spec.to_owned(), labels.clone(), fit);
        Self(Arc::new(Mutex::new(Some((labels, loader)))))
    }

    /// The loader, when its load is of `spec` with `labels` (once); any
    /// other is stopped.
    pub fn take(&self, spec: &str, labels: Option<&str>) -> Option<VolumeLoader> {
        let held = self.0.lock().unwrap_or_else(|e| e.into_inner()).take();
        held.filter(|(l, loader)| loader.spec() == Some(spec) && l.as_deref() == labels).map(|(_, loader)| loader)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panicking_load(_: &str) -> Loaded {
        panic!("a reader bug")
    }

    #[test]
    fn a_panicking_load_arrives_as_its_error() {
        let mut loader = VolumeLoader { load_fn: panicking_load, ..Default::default() };
        loader.start("data/house64".to_owned());
        let loaded = loader.wait().unwrap().loaded;
        assert_eq!(loaded.result.err().unwrap().to_string(), "data/house64: the loader thread panicked: a reader bug");
    }

    #[test]
    fn a_cancelled_load_is_dropped_and_its_worker_told_to_stop() {
        let mut loader = VolumeLoader::default();
        loader.start("builtin:phantom512".to_owned());
        let progress = loader.pending.as_ref().unwrap().progress.clone();
        let status = loader.in_progress().unwrap();
        assert_eq!(status.spec, "builtin:phantom512");
        loader.cancel();
        assert!(loader.in_progress().is_none() && loader.poll().is_none(), "nothing left to arrive");
        assert!(progress.is_cancelled());
    }

    #[test]
    fn a_finished_load_wakes_the_ui_and_brings_the_editors_histogram() {
        let ctx = egui::Context::default();
        let woken = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let flag = woken.clone();
        ctx.set_request_repaint_callback(move |_| flag.store(true, std::sync::atomic::Ordering::SeqCst));
        let mut loader = VolumeLoader::default();
        loader.waker.set(&ctx);
        loader.start("builtin:phantom32".to_owned());
        let started = Instant::now();
        while !woken.load(std::sync::atomic::Ordering::SeqCst) {
            assert!(started.elapsed() < Duration::from_secs(60), "the load wakes the UI");
            std::thread::sleep(Duration::from_millis(5));
        }
        let arrival = loader.poll().expect("woken once the load can be polled");
        let volume = &arrival.loaded.result.as_ref().unwrap().volume;
        assert_eq!(arrival.histogram, Histogram::of_volume(volume, DEFAULT_BINS));
        assert!(arrival.histogram.is_some());
    }

    #[test]
    fn a_load_reports_its_stages() {
        let progress = LoadProgress::new();
        let loaded = progress::run_with(progress.clone(), || load_now("builtin:house16"));
        assert!(loaded.result.is_ok());
        // The last stage of a load is the macrocell scan, after the mips.
        assert_eq!(progress.stage(), "scanning the macrocells");
        let cancelled = LoadProgress::new();
        cancelled.cancel();
        let loaded = progress::run_with(cancelled, || load_now("builtin:house16"));
        assert_eq!(loaded.result.err().unwrap().to_string(), progress::CANCELLED);
    }

    #[test]
    fn a_preview_keeps_the_full_box_and_range_even_with_odd_dims() {
        let values: Vec<f32> = (0..65 * 33 * 17).map(|i| (i % 7) as f32).collect();
        let mut volume = Volume::scalar([65, 33, 17], values, "odd");
        volume.spacing = glam::Vec3::new(1.0, 2.0, 0.5);
        let mips = MipChain::build(&volume);
        let level = preview_level(volume.dims, mips.level_count());
        assert_eq!(level, 1, "the first level under the cap");
        let small = crate::volume::lod::level_volume(&volume, &mips, level);
        assert_eq!(small.dims, [32, 16, 8]);
        assert!((small.box_half_extent() - volume.box_half_extent()).abs().max_element() < 1e-6);
        assert_eq!(small.data_range(), volume.data_range(), "the TF reads the full volume's range");
        assert_eq!(preview_level([512, 512, 600], 10), 2, "128 x 128 x 150 of the CT");
    }
}
