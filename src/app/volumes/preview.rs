//! The coarse preview of a large volume (issue 28): shown as soon as the
//! loader thread sends it, with what it replaced kept aside, so that the
//! full volume replaces it, or a failed or cancelled load brings the
//! previous volume back (CPU and GPU). While it shows, the tools that read
//! the volume (export, gallery, convergence, the inspector, the slices)
//! work on the preview, and the Volume section says so.
//!
//! Also here: when the start-up load's first images were painted, and the
//! longest UI frame while it ran ([`FirstImages`]).

use std::sync::Arc;
use std::time::Instant;

use crate::app::view::ViewResources;
use crate::app::volumes::loader::{self, Loaded, PreviewOf};
use crate::app::{CpuVolume, VolumeInfo, WorkbenchApp};
use crate::params::RenderParams;
use crate::render::RenderError;
use crate::render::volume_texture::VolumeTexture;
use crate::volume::histogram::Histogram;
use crate::volume::prepared::PreparedVolume;

/// Set to show when the start-up load's images were painted on stderr
/// (docs/PERFORMANCE.md, "A first image while a large file loads").
pub const LOAD_TIMES_VAR: &str = "VOLWB_LOAD_TIMES";

/// A preview on screen, and what it replaced.
pub struct PreviewShown {
    /// The spec of the load it previews.
    pub spec: String,
    pub of: PreviewOf,
    /// The preview's own dims.
    pub dims: [u32; 3],
    previous: Previous,
}

impl PreviewShown {
    /// The status line: "coarse preview: level 2, 128 x 128 x 150 - full
    /// resolution loading...".
    pub fn line(&self) -> String {
        let [x, y, z] = self.dims;
        format!("Coarse preview: level {}, {x} x {y} x {z} \u{2014} full resolution loading...", self.of.level)
    }
}

/// What a preview replaced.
struct Previous {
    texture: Option<VolumeTexture>,
    cpu: Option<Arc<CpuVolume>>,
    info: Option<VolumeInfo>,
    spec: Option<String>,
    /// The parameters before the preview fitted new ones.
    params: Option<RenderParams>,
}

/// When the start-up load's first images were painted (seconds from the
/// process's start, [`crate::app::start::process_clock`]) and the longest
/// UI frame while it ran: measured at the start of the UI frame after the
/// one whose paint drew it (egui presents a frame before the next begins).
#[derive(Debug, Default)]
pub struct FirstImages {
    /// The view generation of the preview / full volume, until painted.
    preview_generation: Option<u64>,
    full_generation: Option<u64>,
    pub preview_s: Option<f64>,
    pub full_s: Option<f64>,
    /// The longest time between two UI frames while the load ran (s).
    pub longest_frame_s: f64,
    /// When it ended: before the preview, while it showed, or once the full
    /// volume was swapped in (before its image was painted).
    pub longest_frame_when: &'static str,
    last_frame: Option<Instant>,
    /// Done (the full image was painted, or the load failed).
    pub done: bool,
}

impl FirstImages {
    /// The readout: "first image 1.31 s, full resolution 2.90 s after start;
    /// longest UI frame 40 ms (while the preview showed)".
    pub fn line(&self) -> Option<String> {
        let full = self.full_s?;
        let first = self.preview_s.map_or(String::new(), |p| format!("first image {p:.2} s, "));
        let (longest, when) = (self.longest_frame_s * 1e3, self.longest_frame_when);
        Some(format!("{first}full resolution {full:.2} s after start; longest UI frame {longest:.0} ms ({when})"))
    }
}

impl WorkbenchApp {
    /// The fit a load of `spec` asks the loader thread for: the parameters
    /// and aspect a volume opened without a preset starts from (none for a
    /// preset's volume, which keeps the preset's).
    pub(in crate::app) fn fit_for(&self, spec: &str) -> Option<(RenderParams, f32)> {
        let start_preset = self.options.preset_path.is_some() && self.volumes.cpu.is_none() && self.volumes.preview.is_none();
        let by_preset = start_preset || self.presets.pending.as_ref().is_some_and(|p| p.volume == spec);
        (self.options.fit_new_volumes && !by_preset).then(|| (self.params.clone(), self.viewport.aspect))
    }

    /// Loads the first volume: now (tests, snapshots), or in the background
    /// (adopting the load started before the window,
    /// [`crate::app::start::options_from_cli`]), the loader given the
    /// device to upload with.
    pub(in crate::app) fn start_first_load(&mut self, rs: &egui_wgpu::RenderState, labels: Option<String>) {
        // A preload is dropped (and stopped) when the load is synchronous.
        let adopted = self.options.preload.take(&self.options.volume, labels.as_deref()).filter(|_| !self.load_synchronously);
        let started = adopted.is_some();
        if let Some(loader) = adopted {
            self.volumes.loader = loader;
        }
        self.volumes.loader.provide_gpu(&rs.device, &rs.queue);
        if self.load_synchronously {
            let loaded = loader::with_labels(loader::load_now(&self.options.volume), labels.as_deref());
            self.finish_load(loaded);
            return;
        }
        if !started {
            let fit = self.fit_for(&self.options.volume);
            self.volumes.loader.start_fitted(self.options.volume.clone(), labels, fit);
        }
    }

    /// Shows a preview the loader sent: its texture swapped in (the one
    /// before kept aside), and the starting parameters of the full volume
    /// applied now, so the full volume changes nothing but the detail.
    pub(in crate::app) fn show_preview(
        &mut self,
        loaded: Loaded,
        of: PreviewOf,
        texture: Option<Result<VolumeTexture, RenderError>>,
        starting: Option<RenderParams>,
        histogram: Option<Histogram>,
    ) {
        let Some(rs) = self.render_state.clone() else { return };
        // A second preview of one load does not happen; a preview's texture
        // that failed to upload is skipped (the full load reports its own).
        let Ok(prepared) = loaded.result else { return };
        if self.volumes.preview.is_some() {
            return;
        }
        let PreparedVolume { volume, mips, skip } = prepared;
        // A loader without the device: the preview is small enough to upload here.
        let texture = texture.unwrap_or_else(|| VolumeTexture::upload(&rs.device, &rs.queue, &volume, &mips, skip.clone()));
        let Ok(texture) = texture else { return };
        let old_texture = {
            let mut renderer = rs.renderer.write();
            let Some(resources) = renderer.callback_resources.get_mut::<ViewResources>() else { return };
            let old = resources.swap_volume(Some(texture));
            self.volumes.first_images.volume_shown(resources.volume_generation(), true);
            old
        };
        let mut previous = Previous {
            texture: old_texture,
            cpu: self.volumes.cpu.clone(),
            info: self.volumes.info.clone(),
            spec: self.volumes.spec.clone(),
            params: None,
        };
        if self.fit_for(&loaded.spec).is_some() {
            if let Some(starting) = starting {
                previous.params = Some(std::mem::replace(&mut self.params, starting));
            } else if !volume.is_scalar() && self.volumes.cpu.is_some() {
                // As `finish_load` does for an RGBA volume (the same box).
                previous.params = Some(self.params.clone());
                self.params.camera = crate::first_image::framing_camera(&volume, self.viewport.aspect);
            }
        }
        let generation = self.volumes.cpu.as_ref().map_or(1, |v| v.generation + 1);
        self.volumes.spec = Some(loaded.spec.clone());
        self.volumes.info = Some(VolumeInfo::of(&volume, &mips, loaded.seconds));
        let dims = volume.dims;
        self.volumes.cpu = Some(Arc::new(CpuVolume { volume, mips, skip, frame: 0, generation }));
        if let Some(histogram) = histogram {
            self.transfer_ui.seed_histogram(generation, histogram);
        }
        self.volumes.preview = Some(PreviewShown { spec: loaded.spec, of, dims, previous });
    }

    /// The shown preview's previous volume back in place (a failed or
    /// cancelled load), with the parameters before the preview's.
    pub(in crate::app) fn restore_previous(&mut self, shown: PreviewShown) {
        let Previous { texture, cpu, info, spec, params } = shown.previous;
        if let Some(rs) = self.render_state.clone()
            && let Some(resources) = rs.renderer.write().callback_resources.get_mut::<ViewResources>()
        {
            resources.swap_volume(texture);
        }
        // A generation past the preview's: what was worked out on the
        // preview is not taken for the volume back.
        let generation = self.volumes.cpu.as_ref().map_or(1, |v| v.generation + 1);
        self.volumes.cpu = cpu.map(|c| {
            let mut c = Arc::try_unwrap(c).unwrap_or_else(|c| CpuVolume {
                volume: c.volume.clone(),
                mips: c.mips.clone(),
                skip: c.skip.clone(),
                frame: c.frame,
                generation: c.generation,
            });
            c.generation = generation;
            Arc::new(c)
        });
        self.volumes.info = info;
        self.volumes.spec = spec;
        if let Some(params) = params {
            self.params = params;
        }
        self.volumes.first_images.done = true;
    }

    /// Once a frame (from the side panel, which every frame draws): the
    /// start-up load's frame times and painted images.
    pub(in crate::app) fn note_load_frame(&mut self) {
        let times = &mut self.volumes.first_images;
        if times.done {
            return;
        }
        let now = Instant::now();
        if let Some(last) = times.last_frame
            && (now - last).as_secs_f64() > 0.2
        {
            crate::app::start::mark(&format!("a UI frame took {:.0} ms", (now - last).as_secs_f64() * 1e3));
        }
        if let Some(last) = times.last_frame
            && (now - last).as_secs_f64() > times.longest_frame_s
        {
            times.longest_frame_s = (now - last).as_secs_f64();
            times.longest_frame_when = if times.full_generation.is_some() {
                "as the full volume landed"
            } else if times.preview_s.is_some() || times.preview_generation.is_some() {
                "while the preview showed"
            } else {
                "before any image"
            };
        }
        times.last_frame = Some(now);
        let Some(rs) = &self.render_state else { return };
        let renderer = rs.renderer.read();
        let Some(shown) = renderer.callback_resources.get::<ViewResources>().and_then(|r| r.shown_generation(0)) else { return };
        let at = crate::app::start::process_clock().elapsed().as_secs_f64();
        if times.preview_generation == Some(shown) {
            times.preview_generation = None;
            times.preview_s = Some(at);
            crate::app::start::mark("the preview's image is painted");
        }
        if times.full_generation == Some(shown) {
            times.full_generation = None;
            times.full_s = Some(at);
            times.done = true;
            if crate::app::start::load_times_on()
                && let Some(line) = times.line()
            {
                eprintln!("volwb: {line}");
            }
        }
    }
}

impl FirstImages {
    /// The view generation `generation` now shows the start-up load's
    /// preview (`preview`) or full volume.
    pub(in crate::app) fn volume_shown(&mut self, generation: u64, preview: bool) {
        if self.done {
            return;
        }
        crate::app::start::mark(if preview { "the preview is swapped in" } else { "the full volume is swapped in" });
        if preview {
            self.preview_generation = Some(generation);
        } else {
            self.full_generation = Some(generation);
        }
    }
}
