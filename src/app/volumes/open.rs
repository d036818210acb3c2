//! Opening a volume in the app: a load started in the background (a `.toml`
//! opens as a preset), a finished load uploaded to the view's resources (or
//! its error kept beside the volume still shown), and files dropped on the
//! window.

use std::path::PathBuf;
use std::sync::Arc;

use crate::app::view::ViewResources;
use crate::app::volumes::loader::{self, Loaded};
use crate::app::{CpuVolume, DEFAULT_VOLUME, VolumeInfo, WorkbenchApp, presets};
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
        self.volumes.loader.start_with_labels(spec, labels);
    }

    /// Uploads a finished load; a failure keeps the previous volume.
    pub fn finish_load(&mut self, loaded: Loaded) {
        let Some(rs) = self.render_state.clone() else { return };
        let PreparedVolume { volume, mips, skip } = match loaded.result {
            Ok(v) => v,
            Err(error) => {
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
        let uploaded = {
            let mut renderer = rs.renderer.write();
            let Some(resources) = renderer.callback_resources.get_mut::<ViewResources>() else { return };
            resources.set_volume(&rs.device, &rs.queue, &volume, &mips, skip.clone())
        };
        match uploaded {
            Ok(()) => {
                self.volumes.spec = Some(loaded.spec.clone());
                self.volumes.info = Some(VolumeInfo {
                    source: volume.source.clone(),
                    dims: volume.dims,
                    bytes: volume.size_bytes(),
                    level_dims: (0..mips.level_count()).map(|k| mips.level(&volume, k).dims).collect(),
                    load_seconds: loaded.seconds,
                });
                // A volume opened without a preset starts where its data
                // reads well (issue 25); a preset's volume keeps the preset's.
                // The start-up preset's volume is the first one loaded (no
                // volume is held yet; `info` is set above).
                let start_preset = self.options.preset_path.is_some() && self.volumes.cpu.is_none();
                let by_preset = start_preset || self.presets.pending.as_ref().is_some_and(|p| p.volume == loaded.spec);
                if self.options.fit_new_volumes && !by_preset {
                    // The history sees the change on its next frame: undo goes back.
                    if volume.is_scalar() {
                        self.params = crate::first_image::starting_params(&volume, &self.params, self.viewport.aspect);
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
