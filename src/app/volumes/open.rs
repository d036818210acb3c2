//! Opening a volume in the app: a load started in the background (a `.toml`
//! opens as a preset), a finished load's textures swapped into the view's
//! resources (or its error kept beside the volume still shown; a large
//! load's preview first, [`super::preview`]), and files dropped on the
//! window.

use std::path::PathBuf;
use std::sync::Arc;

use crate::app::view::ViewResources;
use crate::app::volumes::loader::{self, Arrival, LoadError};
use crate::app::{CpuVolume, DEFAULT_VOLUME, VolumeInfo, WorkbenchApp, presets};
use crate::render::RenderError;
use crate::render::volume_texture::VolumeTexture;
use crate::volume::prepared::PreparedVolume;

impl WorkbenchApp {
    /// Starts loading a volume in the background; the current one stays until
    /// it arrives. A `.toml` file is loaded as a preset (with its volume).
    pub fn open_volume(&mut self, spec: impl Into<String>) {
        let spec = spec.into();
        if presets::is_preset_file(std::path::Path::new(&spec)) && std::path::Path::new(&spec).is_file() {
            self.volumes.load_error = None;
            self.volumes.fallback_error = None;
            self.load_preset(std::path::Path::new(&spec));
            return;
        }
        self.open_volume_with_labels(spec, None);
    }

    /// Starts loading a volume with the label volume `labels` (SPEC §8),
    /// both checked before either replaces what is shown.
    pub fn open_volume_with_labels(&mut self, spec: String, labels: Option<String>) {
        self.volumes.load_error = None;
        self.volumes.fallback_error = None;
        let fit = self.fit_for(&spec);
        self.volumes.loader.start_fitted(spec, labels, fit);
    }

    /// Shows what the loader sent: a preview ([`Arrival::preview`]), or the
    /// finished load, whose textures the loader thread made (the UI thread
    /// only swaps them in; it uploads itself only a load made without the
    /// loader's device). A failure keeps the previous volume, or brings it
    /// back from under a preview.
    pub fn finish_load(&mut self, arrival: impl Into<Arrival>) {
        let Some(rs) = self.render_state.clone() else { return };
        let Arrival { loaded, preview, texture: uploaded, mut starting, histogram } = arrival.into();
        if let Some(of) = preview {
            self.show_preview(loaded, of, uploaded, starting, histogram);
            return;
        }
        let shown = self.volumes.preview.take();
        let PreparedVolume { volume, mips, skip } = match loaded.result {
            Ok(v) => v,
            Err(error) => {
                if let Some(shown) = shown {
                    self.restore_previous(shown);
                }
                self.volumes.first_images.done = true;
                if matches!(error, LoadError::Cancelled { .. }) {
                    return;
                }
                let message = error.to_string();
                self.finish_pending_preset(&loaded.spec, Some(&message));
                if self.volumes.info.is_none() && loaded.spec != DEFAULT_VOLUME {
                    // Nothing to keep showing: fall back to the default volume.
                    let error = format!("{message}\nShowing {DEFAULT_VOLUME} instead.");
                    self.volumes.load_error = Some(error.clone());
                    self.volumes.fallback_error = Some(error);
                    if self.load_synchronously {
                        self.finish_load(loader::load_now(DEFAULT_VOLUME));
                    } else {
                        self.volumes.loader.start(DEFAULT_VOLUME.to_owned());
                    }
                    return;
                }
                self.volumes.load_error = Some(message);
                return;
            }
        };
        let uploaded = uploaded.unwrap_or_else(|| {
            let texture = VolumeTexture::upload(&rs.device, &rs.queue, &volume, &mips, skip.clone());
            // Submits the upload's writes now (as `ViewResources::set_volume`).
            rs.queue.submit(std::iter::empty());
            texture
        });
        let swapped = uploaded.and_then(|texture| {
            let mut renderer = rs.renderer.write();
            let resources = renderer.callback_resources.get_mut::<ViewResources>().ok_or(RenderError::Gpu("no view resources".into()))?;
            resources.swap_volume(Some(texture));
            self.volumes.first_images.volume_shown(resources.volume_generation(), false);
            Ok(())
        });
        match swapped {
            Ok(()) => {
                self.volumes.spec = Some(loaded.spec.clone());
                self.volumes.info = Some(VolumeInfo::of(&volume, &mips, loaded.seconds));
                // A volume opened without a preset starts where its data
                // reads well (issue 25); a preset's volume keeps the preset's.
                // The start-up preset's volume is the first one loaded (no
                // volume is held yet; `info` is set above). A preview
                // shown of it has set them already (from this volume).
                let start_preset = self.options.preset_path.is_some() && self.volumes.cpu.is_none();
                let by_preset = start_preset || self.presets.pending.as_ref().is_some_and(|p| p.volume == loaded.spec);
                if self.options.fit_new_volumes && !by_preset && shown.is_none() {
                    // The history sees the change on its next frame: undo goes back.
                    if volume.is_scalar() {
                        self.params = starting
                            .take()
                            .unwrap_or_else(|| crate::first_image::starting_params(&volume, &self.params, self.viewport.aspect));
                    } else if self.volumes.cpu.is_some() {
                        // An RGBA volume that replaces another keeps the
                        // parameters, not the last volume's camera; the
                        // first one keeps SPEC's or the command line's.
                        self.params.camera = crate::first_image::framing_camera(&volume, self.viewport.aspect);
                    }
                }
                let listed = volume.dicom_series.clone();
                let generation = self.volumes.cpu.as_ref().map_or(1, |v| v.generation + 1);
                // The labels of the volume before are not this one's.
                self.labels.spec = volume.labels.as_ref().map(|l| l.source.clone());
                self.cut.reveal |= self.labels.spec.is_some();
                self.volumes.cpu = Some(Arc::new(CpuVolume { volume, mips, skip, frame: 0, generation }));
                if let Some(histogram) = histogram {
                    self.transfer_ui.seed_histogram(generation, histogram);
                }
                self.volumes.load_error = self.volumes.fallback_error.take();
                self.volumes.recent.add(&loaded.spec);
                self.volumes.series.volume_loaded(&loaded.spec, &listed);
                self.finish_pending_preset(&loaded.spec, None);
                // What `label_volume` says of the volume just shown (the
                // preset's or the start-up parameters' own path, or none).
                if self.labels.spec.is_none() {
                    self.params.label_volume = None;
                }
                self.labels.param = self.params.label_volume.clone();
            }
            Err(e) => {
                if let Some(shown) = shown {
                    self.restore_previous(shown);
                }
                self.volumes.first_images.done = true;
                self.finish_pending_preset(&loaded.spec, Some(&e.to_string()));
                self.volumes.load_error = Some(e.to_string());
            }
        }
    }

    /// Files dropped on the window: the first `.toml` is loaded as a preset,
    /// the first other file is opened as a volume.
    pub(in crate::app) fn handle_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        let paths: Vec<PathBuf> = dropped.iter().map(|f| f.path().to_path_buf()).filter(|p| !p.as_os_str().is_empty()).collect();
        if let Some(path) = paths.iter().find(|p| !presets::is_preset_file(p)) {
            self.open_volume(path.display().to_string());
        }
        if let Some(path) = paths.iter().find(|p| presets::is_preset_file(p)) {
            self.load_preset(path);
        }
    }
}
