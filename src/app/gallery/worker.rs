//! The gallery's thumbnail thread: one long-lived thread with its own
//! [`OffscreenRenderer`] on the app's device renders the jobs it is sent, one
//! after another, and sends each image back; the UI thread only sends and
//! polls, so it never waits for a render.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::SystemTime;

use image::RgbaImage;

use crate::params::RenderParams;
use crate::preset::{self, PresetError};
use crate::render::context::GpuContext;
use crate::render::{OffscreenRenderer, RenderError};

use crate::app::CpuVolume;
use crate::app::background::panic_message;
use crate::volume::mips::{MipChain, Texels, level_dims};
use crate::volume::{Volume, VoxelData};

/// Thumbnail size in pixels.
pub const THUMBNAIL_SIZE: [u32; 2] = [96, 96];
/// At most this many steps along each ray: lavapipe renders a thumbnail of
/// the 512-step preset in about the time of this many.
pub const THUMBNAIL_MAX_STEPS: u32 = 96;
/// At most this many shadow steps per sample.
pub const THUMBNAIL_MAX_SHADOW_STEPS: u32 = 8;
/// At most this many voxels per axis in the volume a thumbnail renders
/// ([`thumbnail_volume`]).
pub const THUMBNAIL_VOLUME_MAX: u32 = 128;

/// Which volume a thumbnail shows: a load ([`CpuVolume::generation`]) and
/// the frame of a 4D volume.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct VolumeStamp {
    pub generation: u64,
    pub frame: u32,
}

impl VolumeStamp {
    pub fn of(volume: &CpuVolume) -> Self {
        Self { generation: volume.generation, frame: volume.frame }
    }
}

/// What a thumbnail is cached by: the volume, and the preset file as it was
/// on disk (a saved change gives a new key, so it is rendered again).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct ThumbnailKey {
    pub volume: VolumeStamp,
    pub path: PathBuf,
    pub modified: Option<SystemTime>,
}

impl ThumbnailKey {
    /// The key of the preset at `path` on the volume `volume` now.
    pub fn now(volume: VolumeStamp, path: &Path) -> Self {
        let modified = std::fs::metadata(path).and_then(|m| m.modified()).ok();
        Self { volume, path: path.to_path_buf(), modified }
    }
}

/// Why the thumbnail thread has no renderer (every job says it).
#[derive(Clone, Debug, thiserror::Error)]
pub enum SetupFailure {
    #[error("no device")]
    NoDevice,
    #[error("{0}")]
    Renderer(Arc<RenderError>),
}

/// Why a thumbnail has no image.
#[derive(thiserror::Error, Debug)]
pub enum ThumbnailError {
    #[error(transparent)]
    Preset(#[from] PresetError),
    #[error("could not render: {0}")]
    Render(#[from] RenderError),
    #[error("the thumbnail renderer could not start: {0}")]
    Setup(SetupFailure),
    #[error("the thumbnail thread panicked: {0}")]
    Panicked(String),
    #[error("could not start the thumbnail thread: {0}")]
    Spawn(String),
}

/// A finished thumbnail.
pub struct RenderedThumbnail {
    pub key: ThumbnailKey,
    pub image: Result<PresetImage, ThumbnailError>,
}

/// A preset's thumbnail and what it says of the preset on this volume.
pub struct PresetImage {
    pub image: RgbaImage,
    /// Why the preset shows little here, when it is plain from its keys
    /// ([`super::fit::transfer_misses_data`]).
    pub note: Option<String>,
}

struct ThumbnailJob {
    key: ThumbnailKey,
    volume: Arc<CpuVolume>,
}

/// What a thumbnail renders of `preset`: the preset on the current volume
/// (its own volume and label volume are not read), with at most
/// [`THUMBNAIL_MAX_STEPS`] steps and [`THUMBNAIL_MAX_SHADOW_STEPS`] shadow steps.
pub fn thumbnail_params(preset: &RenderParams) -> RenderParams {
    RenderParams {
        volume: None,
        label_volume: None,
        steps: preset.steps.min(THUMBNAIL_MAX_STEPS),
        shadow_steps: preset.shadow_steps.min(THUMBNAIL_MAX_SHADOW_STEPS),
        accumulate: 1,
        ..preset.clone()
    }
}

/// The volume thumbnails render of `volume`: `None` (the volume itself) when
/// no axis is longer than [`THUMBNAIL_VOLUME_MAX`], else the finest of its
/// mip levels within that, with the original's box and value range (so that
/// a preset's camera and TF frame it alike) and no label volume. A 96-pixel
/// image shows nothing finer, and the volume itself would be a second full
/// copy on the GPU beside the view's (past any `gpu_budget_mb`) and seconds
/// a thumbnail.
pub fn thumbnail_volume(volume: &Volume, mips: &MipChain) -> Option<(Volume, MipChain)> {
    let fits = |dims: [u32; 3]| dims.iter().all(|&n| n <= THUMBNAIL_VOLUME_MAX);
    if fits(volume.dims) {
        return None;
    }
    let k = (1..mips.level_count()).find(|&k| fits(level_dims(volume.dims, k))).unwrap_or(mips.level_count() - 1);
    let level = mips.level(volume, k);
    let source = format!("{} (mip level {k})", volume.source);
    let mut small = match level.texels {
        Texels::Scalar(values) => {
            let mut small = Volume::scalar(level.dims, values.to_vec(), source);
            if let (VoxelData::Scalar(data), Some(range)) = (&mut small.data, volume.data_range()) {
                data.range = range;
            }
            small
        }
        Texels::Rgba8(voxels) => Volume::new(level.dims, voxels.to_vec(), source),
    };
    let scale = |a: usize| volume.dims[a] as f32 / level.dims[a] as f32;
    small.spacing = volume.spacing * glam::Vec3::new(scale(0), scale(1), scale(2));
    small.display = volume.display;
    let small_mips = MipChain::build(&small);
    Some((small, small_mips))
}

/// The thumbnail thread, as the UI thread sees it.
pub struct ThumbnailWorker {
    jobs: Sender<ThumbnailJob>,
    done: Receiver<RenderedThumbnail>,
    /// The volume thumbnails are wanted of: jobs of any other are dropped
    /// unrendered (the volume changed while they waited).
    wanted: Arc<Mutex<Option<VolumeStamp>>>,
}

impl ThumbnailWorker {
    /// Starts the thread; its renderer is built there, on the first job.
    pub fn spawn(ctx: GpuContext) -> Result<Self, ThumbnailError> {
        let (jobs, job_receiver) = channel();
        let (done_sender, done) = channel();
        let wanted = Arc::new(Mutex::new(None));
        let thread_wanted = wanted.clone();
        std::thread::Builder::new()
            .name("thumbnails".to_owned())
            .spawn(move || run(ctx, &job_receiver, &done_sender, &thread_wanted))
            .map_err(|e| ThumbnailError::Spawn(e.to_string()))?;
        Ok(Self { jobs, done, wanted })
    }

    /// Drops the jobs of any volume but `volume` that are still waiting.
    pub fn want(&self, volume: VolumeStamp) {
        *self.wanted.lock().unwrap_or_else(|e| e.into_inner()) = Some(volume);
    }

    /// Queues the thumbnail `key` of `volume`; false when the thread is gone.
    pub fn request(&self, key: ThumbnailKey, volume: Arc<CpuVolume>) -> bool {
        self.jobs.send(ThumbnailJob { key, volume }).is_ok()
    }

    /// The thumbnails finished since the last call.
    pub fn finished(&self) -> Vec<RenderedThumbnail> {
        self.done.try_iter().collect()
    }
}

/// The thread: renders each job whose volume is still wanted, until the app
/// drops its [`ThumbnailWorker`].
fn run(ctx: GpuContext, jobs: &Receiver<ThumbnailJob>, done: &Sender<RenderedThumbnail>, wanted: &Mutex<Option<VolumeStamp>>) {
    let mut ctx = Some(ctx);
    let mut renderer: Option<Result<OffscreenRenderer, SetupFailure>> = None;
    let mut uploaded: Option<VolumeStamp> = None;
    for job in jobs {
        if *wanted.lock().unwrap_or_else(|e| e.into_inner()) != Some(job.key.volume) {
            continue;
        }
        let renderer = renderer.get_or_insert_with(|| match ctx.take() {
            Some(ctx) => OffscreenRenderer::new(ctx).map_err(|e| SetupFailure::Renderer(Arc::new(e))),
            None => Err(SetupFailure::NoDevice),
        });
        let image = match renderer {
            Ok(renderer) => catch_unwind(AssertUnwindSafe(|| render_job(renderer, &mut uploaded, &job))).unwrap_or_else(|payload| {
                uploaded = None;
                Err(ThumbnailError::Panicked(panic_message(payload.as_ref())))
            }),
            Err(e) => Err(ThumbnailError::Setup(e.clone())),
        };
        if done.send(RenderedThumbnail { key: job.key, image }).is_err() {
            return;
        }
    }
}

fn render_job(
    renderer: &mut OffscreenRenderer,
    uploaded: &mut Option<VolumeStamp>,
    job: &ThumbnailJob,
) -> Result<PresetImage, ThumbnailError> {
    let params = thumbnail_params(&preset::load(&job.key.path)?);
    let note = super::fit::transfer_misses_data(&params, job.volume.volume.data_range());
    if *uploaded != Some(job.key.volume) {
        *uploaded = None;
        match thumbnail_volume(&job.volume.volume, &job.volume.mips) {
            Some((small, mips)) => renderer.set_volume(&small, &mips)?,
            None => renderer.set_volume_with(&job.volume.volume, &job.volume.mips, job.volume.skip.clone())?,
        }
        *uploaded = Some(job.key.volume);
    }
    let [w, h] = THUMBNAIL_SIZE;
    Ok(PresetImage { image: renderer.render(&params, w, h)?, note })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn big_volumes_render_their_thumbnails_from_a_mip_level_with_the_same_box() {
        let volume = crate::volume::Volume::scalar([300, 40, 20], (0..300 * 40 * 20).map(|i| (i % 997) as f32).collect(), "test:long");
        let mips = MipChain::build(&volume);
        let (small, small_mips) = thumbnail_volume(&volume, &mips).expect("an axis past the limit");
        assert_eq!(small.dims, [75, 10, 5]);
        assert!((small.box_half_extent() - volume.box_half_extent()).abs().max_element() < 1e-6);
        assert_eq!(small.data_range(), volume.data_range());
        assert_eq!(small_mips.level_count(), small.mip_level_count());
        let fits = crate::volume::Volume::scalar([128, 2, 2], vec![0.0; 512], "test:fits");
        assert!(thumbnail_volume(&fits, &MipChain::build(&fits)).is_none());
    }

    #[test]
    fn thumbnails_cap_the_steps_and_read_no_other_volume() {
        let preset = RenderParams {
            steps: 512,
            shadow_steps: 64,
            volume: Some("../data/x.raw".to_owned()),
            label_volume: Some("l.raw".to_owned()),
            accumulate: 8,
            ..RenderParams::default()
        };
        let thumb = thumbnail_params(&preset);
        assert_eq!((thumb.steps, thumb.shadow_steps, thumb.accumulate), (THUMBNAIL_MAX_STEPS, THUMBNAIL_MAX_SHADOW_STEPS, 1));
        assert_eq!((thumb.volume, thumb.label_volume), (None, None));
        let cheap = RenderParams { steps: 32, shadow_steps: 4, ..RenderParams::default() };
        assert_eq!((thumbnail_params(&cheap).steps, thumbnail_params(&cheap).shadow_steps), (32, 4));
    }

    #[test]
    fn a_saved_change_gives_a_new_key() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.toml");
        std::fs::write(&path, "version = 1\n").unwrap();
        let volume = VolumeStamp { generation: 1, frame: 0 };
        let before = ThumbnailKey::now(volume, &path);
        let file = std::fs::File::options().write(true).open(&path).unwrap();
        file.set_modified(SystemTime::now() + std::time::Duration::from_secs(5)).unwrap();
        assert_ne!(ThumbnailKey::now(volume, &path), before);
        assert_ne!(ThumbnailKey::now(VolumeStamp { generation: 2, frame: 0 }, &path).volume, before.volume);
    }
}
