//! The volume a command renders: the file, frame and labels it names, loaded
//! once with its mip chain, and the warnings its presets earn on it.

use super::*;

/// A frame's inputs, resolved: parameters, volume and size.
pub struct ResolvedFrame {
    pub params: RenderParams,
    pub volume_spec: String,
    /// SPEC §8: the label volume, from `--labels` or the preset's `label_volume`.
    pub labels_spec: Option<String>,
    /// `--channel`: the channel of an OME-Zarr store's c axis.
    pub channel: Option<u32>,
    /// `--series`: the series of a DICOM folder, by number or UID.
    pub series: Option<String>,
    pub upsample: u32,
    pub width: u32,
    pub height: u32,
}

impl FrameArgs {
    /// Takes from the subcommand's matches where `--stage` stood among the
    /// `--set`s (SPEC §5: it is short for `--set stage=...`).
    pub fn order_from(&mut self, matches: &clap::ArgMatches) {
        if let Some(stage_at) = matches.index_of("stage") {
            self.sets_before_stage = matches.indices_of("set").map_or(0, |at| at.filter(|&i| i < stage_at).count());
        }
    }

    pub fn resolve(&self) -> Result<ResolvedFrame, CliError> {
        let (width, height) = parse_size(&self.size)?;
        let mut params = match &self.preset {
            Some(path) => preset::load(path)?,
            None => RenderParams::default(),
        };
        // A malformed assignment's error already quotes it.
        let failed = |flag: String, source: PresetError| match source {
            PresetError::BadAssignment { .. } => CliError::Preset(source),
            source => CliError::Override { flag, source: Box::new(source) },
        };
        let apply_stage = |params: &mut RenderParams| match &self.stage {
            Some(stage) => {
                preset::apply_set(params, &format!("stage={stage}")).map_err(|e| failed(format!("--stage {}", one_line(stage)), e))
            }
            None => Ok(()),
        };
        for (i, assignment) in self.set.iter().enumerate() {
            if i == self.sets_before_stage {
                apply_stage(&mut params)?;
            }
            preset::apply_set(&mut params, assignment).map_err(|e| failed(format!("--set {}", one_line(assignment)), e))?;
        }
        if self.sets_before_stage >= self.set.len() {
            apply_stage(&mut params)?;
        }
        let volume_spec = match (&self.volume, &params.volume) {
            (Some(v), _) => v.clone(),
            (None, Some(v)) => resolve_relative(v, self.preset.as_deref()),
            (None, None) => return Err(CliError::NoVolume),
        };
        let upsample = match self.upsample {
            None => 1,
            Some(k @ 1..=16) => k,
            Some(k) => return Err(CliError::BadUpsample(k)),
        };
        let labels_spec = match (&self.labels, &params.label_volume) {
            (Some(l), _) => Some(l.clone()),
            (None, Some(l)) => Some(resolve_relative(l, self.preset.as_deref())),
            (None, None) => None,
        };
        Ok(ResolvedFrame { params, volume_spec, labels_spec, channel: self.channel, series: self.series.clone(), upsample, width, height })
    }
}

impl ResolvedFrame {
    /// The volume as reports name it: the spec, plus ` series S` when chosen and ` xK` when
    /// upsampled.
    pub fn volume_name(&self) -> String {
        let mut name = self.volume_spec.clone();
        if let Some(s) = &self.series {
            name.push_str(&format!(" series {}", one_line(s)));
        }
        if self.upsample > 1 {
            name.push_str(&format!(" x{}", self.upsample));
        }
        name
    }

    /// What to load: the volume, or with `--series` the first file of that series of the DICOM
    /// folder (a file opens its own series).
    fn load_spec(&self) -> Result<String, CliError> {
        match &self.series {
            Some(choice) => {
                let chosen = crate::volume::formats::dicom::choose_series(std::path::Path::new(&self.volume_spec), choice)?;
                Ok(chosen.first_file.display().to_string())
            }
            None => Ok(self.volume_spec.clone()),
        }
    }
}

/// Loads the volume and builds its mip chain, and warns about what the
/// frames to be rendered with `renders` will meet: a `shadow_mip` past the
/// last level (clamped), an iso value outside the data.
pub fn load_volume<'a>(frame: &ResolvedFrame, renders: impl IntoIterator<Item = &'a RenderParams>) -> Result<(Volume, MipChain), CliError> {
    let (volume, mips, messages) = load_volume_quietly(frame, renders)?;
    for message in messages {
        eprintln!("{message}");
    }
    Ok((volume, mips))
}

/// [`load_volume`] with its notes and warnings returned, not printed: a
/// caller that may still refuse the input prints them after its own checks,
/// so that an error stays one line.
pub(super) fn load_volume_quietly<'a>(
    frame: &ResolvedFrame,
    renders: impl IntoIterator<Item = &'a RenderParams>,
) -> Result<(Volume, MipChain, Vec<String>), CliError> {
    let (spec, upsample) = (frame.volume_spec.as_str(), frame.upsample);
    let renders: Vec<&RenderParams> = renders.into_iter().collect();
    let mut messages = Vec::new();
    let load_spec = frame.load_spec()?;
    let mut volume = crate::progress_bar::with_progress(|| load::load_channel(&load_spec, frame.channel))?;
    // SPEC §8: a 4D volume renders the frame `time` picks.
    if let Some(warning) = volume.time_warning(frame.params.time) {
        messages.push(format!("warning: {warning}"));
    }
    volume = volume.at_time(frame.params.time);
    let mut labels = frame.labels_spec.as_deref().map(load::load).transpose()?;
    if upsample > 1 {
        // Checked before the copy is allocated, as a file's header is.
        let dims = volume.dims.map(|n| n as u64 * upsample as u64);
        if let Some(why) = dims_problem(dims, &LoadLimits::default()) {
            return Err(CliError::UpsampleTooLarge { k: upsample, spec: spec.to_owned(), dims, why });
        }
        volume = volume.upsample_nearest(upsample);
        labels = labels.map(|l| l.upsample_nearest(upsample));
    }
    if let Some(labels) = labels {
        let labels = LabelVolume::new(&labels, &volume)?;
        messages.extend(label_warnings(&labels, renders.iter().copied()).into_iter().map(|w| format!("warning: {w}")));
        volume.labels = Some(std::sync::Arc::new(labels));
    }
    let mips = MipChain::build(&volume);
    // A loader's warnings name their file or folder themselves.
    messages.extend(volume.notes.iter().map(|note| match note.strip_prefix("warning: ") {
        Some(_) => note.clone(),
        None => format!("note: {spec}: {note}"),
    }));
    messages.extend(frame_warnings(spec, &volume, mips.level_count(), renders).into_iter().map(|w| format!("warning: {w}")));
    Ok((volume, mips, messages))
}

/// Labels a preset colours or weights that the label volume does not hold.
pub(super) fn label_warnings<'a>(labels: &LabelVolume, renders: impl IntoIterator<Item = &'a RenderParams>) -> Vec<String> {
    let mut warnings = Vec::new();
    for params in renders {
        let l = &params.labels;
        let named = l.colors.iter().map(|(k, _)| ("labels.colors", *k)).chain(l.opacity.iter().map(|(k, _)| ("labels.opacity", *k)));
        for (key, label) in named.chain(l.hidden.iter().map(|&k| ("labels.hidden", k))) {
            let w = format!("{key} names label {label}, which {} does not hold", labels.source);
            if !labels.holds(label) && !warnings.contains(&w) {
                warnings.push(w);
            }
        }
    }
    warnings
}

/// The warnings of `load_volume`, each once: only for what a frame reads
/// (the shadow mip at stage 5 without `shadow_mip_auto`, the iso value at
/// stage 8).
pub(super) fn frame_warnings<'a>(
    spec: &str,
    volume: &Volume,
    level_count: u32,
    renders: impl IntoIterator<Item = &'a RenderParams>,
) -> Vec<String> {
    let last = level_count - 1;
    let mut warnings = Vec::new();
    let mut add = |w: String| {
        if !warnings.contains(&w) {
            warnings.push(w);
        }
    };
    for params in renders {
        if params.stage == Stage::Shadows && !params.shadow_mip_auto && params.shadow_mip > last {
            add(format!("shadow_mip = {} clamped to {last}, the last mip level of {spec}", params.shadow_mip));
        }
        if params.ram_budget_mb != 0 {
            add(format!(
                "ram_budget_mb = {}: {spec} is read into RAM whole (past the budget OME-Zarr stores and raw, NIfTI, NRRD and MetaImage files are streamed)",
                params.ram_budget_mb
            ));
        }
        if params.stage == Stage::Iso {
            let iso = params.effective_iso_value(volume.data_range());
            if let Some(side) = reference::iso::iso_outside_data(&volume.data, iso) {
                let range = volume.data_range().unwrap_or([0.0, 1.0]);
                add(format!("iso_value = {iso} is outside the data of {spec} ({} to {}): {}", range[0], range[1], side.shows()));
            }
        }
    }
    warnings
}

/// SPEC §9 `lod = "auto"` for one frame of `volwb render`: the volume at the
/// level L whose voxel covers about a pixel ([`crate::volume::lod`]), with
/// its own mip chain and the parameters it is drawn with (shadow rays still
/// read level M of the whole chain, or L where L is coarser: `shadow_mip`
/// counts from L), and a note that says which. Level 0 stays where L is 0,
/// and with a label volume (its labels are level 0's).
pub(super) fn at_auto_level(frame: &ResolvedFrame, volume: Volume, mips: MipChain) -> (Volume, MipChain, RenderParams, Option<String>) {
    use crate::volume::lod;
    let mut params = frame.params.clone();
    if params.lod != crate::params::Lod::Auto {
        return (volume, mips, params, None);
    }
    let level = lod::auto_level(&params.camera, volume.dims, volume.spacing, frame.height, mips.level_count());
    let spec = &frame.volume_spec;
    if level == 0 {
        let note = format!("note: lod = \"auto\": {spec} at level 0 (level 1's voxels would be larger than a pixel)");
        return (volume, mips, params, Some(note));
    }
    if volume.labels.is_some() {
        let note =
            format!("note: lod = \"auto\" would read level {level}, but {spec} has a label volume, whose labels are level 0's: level 0");
        return (volume, mips, params, Some(note));
    }
    let at_level = lod::level_volume(&volume, &mips, level);
    let note =
        format!("note: lod = \"auto\": {spec} at level {level}, {:?} voxels, for a {}x{} image", at_level.dims, frame.width, frame.height);
    params.shadow_mip = params.shadow_mip.saturating_sub(level);
    let level_mips = MipChain::build(&at_level);
    (at_level, level_mips, params, Some(note))
}

/// The warning of a command that draws every frame from level 0 whatever `lod` says.
pub(super) fn lod_ignored_warning(params: &RenderParams, command: &str) -> Option<String> {
    (params.lod == crate::params::Lod::Auto)
        .then(|| format!("warning: lod = \"auto\" applies to one frame of `volwb render`; {command} reads level 0, as lod = \"exact\""))
}
