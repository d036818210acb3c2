//! `volwb render`: one frame, a range of frames, or a volume streamed past
//! `ram_budget_mb`, to PNG.

use super::*;
use crate::volume::stream::PlaneSource;
use crate::volume::stream::mapped::FilePlanes;

/// The folder `--out` writes into must exist, and `out` must not be a folder.
pub(super) fn check_out_path(out: &std::path::Path) -> Result<(), CliError> {
    let bad = |why: String| Err(CliError::BadOut { path: out.to_owned(), why });
    if out.is_dir() {
        return bad("is a folder; expected a .png file name".into());
    }
    let folder = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    if !folder.is_dir() {
        return bad(format!("the folder {} does not exist", folder.display()));
    }
    Ok(())
}

/// `--frames A..B` (or `A`): the first and last frame, inclusive.
pub fn parse_frame_range(text: &str) -> Result<(u32, u32), CliError> {
    let bad = || CliError::BadFrameRange(text.to_owned());
    let number = |t: &str| t.trim().parse::<u32>().map_err(|_| bad());
    let (first, last) = match text.split_once("..") {
        Some((a, b)) => (number(a)?, number(b.strip_prefix('=').unwrap_or(b))?),
        None => (number(text)?, number(text)?),
    };
    if first > last {
        return Err(bad());
    }
    Ok((first, last))
}

/// `volwb render --frames A..B --out DIR`: one PNG per frame of a 4D volume.
pub(super) fn run_render_frames(args: &RenderArgs, range: &str) -> Result<(), CliError> {
    let (first, last) = parse_frame_range(range)?;
    let dir = &args.out;
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::BadOut { path: dir.clone(), why: "is a file; --frames writes one PNG per frame into a folder".into() });
    }
    let parent = dir.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    if !parent.is_dir() {
        return Err(CliError::BadOut { path: dir.clone(), why: format!("the folder {} does not exist", parent.display()) });
    }
    if let Some(animation) = &args.animation {
        let bad = |why: String| CliError::BadAnimation { path: animation.clone(), why };
        if !animation.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
            return Err(bad("an animation is written as an animated PNG: name it .png".into()));
        }
        check_out_path(animation).map_err(|e| match e {
            CliError::BadOut { why, .. } => bad(why),
            other => other,
        })?;
    }
    let frame = args.frame.resolve()?;
    let (volume, _, messages) = load_volume_quietly(&frame, [&frame.params])?;
    let count = volume.frame_count();
    if last >= count {
        return Err(CliError::FramesPastEnd { range: range.to_owned(), volume: frame.volume_spec.clone(), count });
    }
    for message in messages.into_iter().chain(super::frame::lod_ignored_warning(&frame.params, "--frames")) {
        eprintln!("{message}");
    }
    std::fs::create_dir_all(dir).map_err(|e| CliError::BadOut { path: dir.clone(), why: e.to_string() })?;
    let mut renderer = if args.cpu { None } else { Some(OffscreenRenderer::new_headless()?) };
    let mut animated = Vec::new();
    for k in first..=last {
        let at = volume.clone().at_time(k);
        let mips = MipChain::build(&at);
        let params = RenderParams { time: k, ..frame.params.clone() };
        let image = match renderer.as_mut() {
            None => accumulate::accumulate(&params, |p| Ok::<_, CliError>(reference::render(&at, &mips, p, frame.width, frame.height)))?,
            Some(r) => {
                r.set_gpu_budget(params.gpu_budget_mb);
                r.set_volume(&at, &mips)?;
                accumulate::accumulate(&params, |p| r.render(p, frame.width, frame.height))?
            }
        };
        let path = dir.join(format!("frame_{k:04}.png"));
        write_png_atomically(&path, &image)?;
        println!("wrote {} (frame {k} of {count})", path.display());
        if args.animation.is_some() {
            animated.push(image);
        }
    }
    if let Some(animation) = &args.animation {
        write_apng_atomically(animation, &animated, args.fps)?;
        println!("wrote {} ({} frames at {} fps)", animation.display(), animated.len(), args.fps);
    }
    Ok(())
}

pub fn run_render(args: &RenderArgs) -> Result<(), CliError> {
    if let Some(range) = &args.frames {
        return run_render_frames(args, range);
    }
    check_out_path(&args.out)?;
    let frame = args.frame.resolve()?;
    if let Some(source) = streamed_source(&frame)? {
        return run_render_streamed(args, &frame, source);
    }
    let (volume, mips) = load_volume(&frame, [&frame.params])?;
    let (volume, mips, params, lod_note) = super::frame::at_auto_level(&frame, volume, mips);
    if let Some(note) = lod_note {
        eprintln!("{note}");
    }
    // SPEC §9: `accumulate` frames averaged in linear light (one without jitter).
    let (image, renderer_name) = if args.cpu {
        let image =
            accumulate::accumulate(&params, |p| Ok::<_, CliError>(reference::render(&volume, &mips, p, frame.width, frame.height)))?;
        (image, "the CPU reference".to_owned())
    } else {
        let mut renderer = OffscreenRenderer::new_headless()?;
        renderer.set_gpu_budget(params.gpu_budget_mb);
        renderer.set_volume(&volume, &mips)?;
        let image = accumulate::accumulate(&params, |p| renderer.render(p, frame.width, frame.height))?;
        (image, renderer.ctx.adapter_label())
    };
    write_png_atomically(&args.out, &image)?;
    println!("wrote {} ({}x{}, stage {}, {})", args.out.display(), frame.width, frame.height, frame.params.stage.name(), renderer_name);
    Ok(())
}

/// A volume read a slab at a time, and what the user is told of it.
pub(super) struct StreamedSource {
    pub source: Arc<dyn PlaneSource>,
    pub notes: Vec<String>,
    /// A file's source, to say how often a compressed stream was decoded.
    pub file: Option<Arc<FilePlanes>>,
}

/// `frame`'s volume when it is read a slab at a time (issue 28): a scalar
/// volume whose level 0, as the f32 values volwb holds, passes
/// `ram_budget_mb`: an OME-Zarr store (its metadata read once, here), or a
/// raw, NIfTI, NRRD or MetaImage file (its header parsed once, here; read
/// through a memory map when uncompressed, decoded a run of planes at a time
/// when compressed). An RGBA file past the budget, or an NRRD split over
/// several data files, is refused; other volumes (DICOM, MGH, built-ins) are
/// read whole.
pub(super) fn streamed_source(frame: &ResolvedFrame) -> Result<Option<StreamedSource>, CliError> {
    let budget = frame.params.ram_budget_mb as u64 * 1024 * 1024;
    if budget == 0 {
        return Ok(None);
    }
    let past = |voxels: u64| voxels.saturating_mul(4) > budget;
    let refuse = |what: String| CliError::NotStreamable { volume: frame.volume_spec.clone(), budget_mb: frame.params.ram_budget_mb, what };
    let path = std::path::Path::new(&frame.volume_spec);
    if crate::volume::formats::omezarr::is_store(path) {
        return match crate::volume::formats::omezarr::OmeZarr::open(&frame.volume_spec, &STREAM_LIMITS) {
            Ok(store) if past(store.levels()[0].dims.iter().product::<u64>()) => {
                let planes = ZarrPlanes::new(store, frame.channel, frame.params.time)?;
                let notes = planes.notes.clone();
                Ok(Some(StreamedSource { source: Arc::new(planes), notes, file: None }))
            }
            // Within the budget it is read whole; a store that does not open
            // gets the in-core load's error, which names what is wrong.
            Ok(_) | Err(_) => Ok(None),
        };
    }
    if frame.channel.is_some() || !path.is_file() {
        // The in-core load refuses a file's channel, and names a missing file.
        return Ok(None);
    }
    if let Some(layout) = crate::volume::stream::mapped::layout_of(path) {
        return match layout {
            Ok(layout) if past(layout.dims.iter().map(|&d| d as u64).product()) => {
                if let crate::volume::formats::layout::Stored::Split { files } = layout.stored {
                    return Err(refuse(format!("an NRRD whose values are split over {files} data files")));
                }
                let planes = FilePlanes::open(layout, &frame.volume_spec, frame.params.time)?;
                let notes = planes.notes.clone();
                let planes = Arc::new(planes);
                Ok(Some(StreamedSource { source: planes.clone(), notes, file: Some(planes) }))
            }
            // A header that does not parse gets the in-core load's error.
            Ok(_) | Err(_) => Ok(None),
        };
    }
    if rgba_file_voxels(path).is_some_and(past) {
        return Err(refuse("an RGBA volume".into()));
    }
    Ok(None)
}

/// Voxels of an RGBA raw file: dims in its name (`_rgba8.raw`), or a course
/// cube of `N^3 * 4` bytes; `None` for any other file.
fn rgba_file_voxels(path: &std::path::Path) -> Option<u64> {
    let name = path.file_name()?.to_string_lossy().to_ascii_lowercase();
    if !name.ends_with(".raw") {
        return None;
    }
    if let Some((dims, kind)) = crate::volume::load::dims_from_name(&name) {
        return (kind == crate::volume::load::RawKind::Rgba8).then(|| dims.iter().map(|&d| d as u64).product());
    }
    let voxels = std::fs::metadata(path).ok()?.len() / 4;
    let n = (voxels as f64).cbrt().round() as u64;
    (n * n * n == voxels).then_some(voxels)
}

/// `volwb render` of a streamed volume: built in two passes over its
/// planes (half the RAM budget for the passes' runs, half for the slabs
/// read last), drawn in slabs.
pub(super) fn run_render_streamed(args: &RenderArgs, frame: &ResolvedFrame, input: StreamedSource) -> Result<(), CliError> {
    let params = &frame.params;
    if args.cpu {
        return Err(CliError::NotStreamable {
            volume: frame.volume_spec.clone(),
            budget_mb: params.ram_budget_mb,
            what: "the CPU reference (--cpu)".to_owned(),
        });
    }
    let started = std::time::Instant::now();
    let mut renderer = OffscreenRenderer::new_headless()?;
    renderer.set_gpu_budget(params.gpu_budget_mb);
    let streamed = build_streamed(frame, &input)?;
    let mut params = params.clone();
    match streamed_at_auto_level(frame, &streamed) {
        // SPEC §9 lod = "auto" at a level held whole: one in-core frame, no slabs.
        Some((volume, level)) => {
            params.shadow_mip = params.shadow_mip.saturating_sub(level);
            renderer.set_volume(&volume, &MipChain::build(&volume))?
        }
        None => renderer.set_streamed(streamed, input.source.clone(), params.ram_budget_mb as u64 * 1024 * 1024 / 2)?,
    }
    let image = accumulate::accumulate(&params, |p| renderer.render(p, frame.width, frame.height))?;
    if let Some(file) = input.file.as_ref().filter(|f| !f.is_mapped()) {
        eprintln!("note: {}: its stream was decoded from the start {} times", frame.volume_spec, file.decoder_starts());
    }
    write_png_atomically(&args.out, &image)?;
    println!(
        "wrote {} ({}x{}, stage {}, {}, {:.1} s)",
        args.out.display(),
        frame.width,
        frame.height,
        params.stage.name(),
        renderer.ctx.adapter_label(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Builds a streamed volume from `input` in two passes over its planes (half
/// the RAM budget for the passes' runs, half for the slabs read last) and
/// hands it to `renderer`, which draws it in slabs (`render` and `bench`).
pub(super) fn set_streamed(renderer: &mut OffscreenRenderer, frame: &ResolvedFrame, input: &StreamedSource) -> Result<(), CliError> {
    let streamed = build_streamed(frame, input)?;
    renderer.set_streamed(streamed, input.source.clone(), frame.params.ram_budget_mb as u64 * 1024 * 1024 / 2)?;
    Ok(())
}

/// SPEC §9 `lod = "auto"` of a streamed volume: the level whose voxel
/// covers about a pixel, as a volume of its own, when the streamed build
/// holds it whole (levels [`crate::volume::stream::COARSE_BASE`] and on);
/// `None` for `exact` or a finer level, which level 0's slabs draw. Says which.
fn streamed_at_auto_level(frame: &ResolvedFrame, streamed: &crate::volume::stream::StreamedVolume) -> Option<(Volume, u32)> {
    use crate::volume::lod;
    if frame.params.lod != crate::params::Lod::Auto {
        return None;
    }
    let level = lod::auto_level(&frame.params.camera, streamed.dims, streamed.spacing, frame.height, streamed.level_count);
    let spec = &frame.volume_spec;
    match lod::streamed_level_volume(streamed, level) {
        Some(volume) => {
            eprintln!(
                "note: lod = \"auto\": {spec} at level {level}, {:?} voxels, for a {}x{} image",
                volume.dims, frame.width, frame.height
            );
            Some((volume, level))
        }
        None if level == 0 => {
            eprintln!("note: lod = \"auto\": {spec} at level 0 (level 1's voxels would be larger than a pixel), in slabs");
            None
        }
        None => {
            eprintln!(
                "note: lod = \"auto\" reads level {level} of {spec}, finer than the levels its streamed build holds whole (from {}): level 0 in slabs",
                crate::volume::stream::COARSE_BASE
            );
            None
        }
    }
}

/// [`set_streamed`]'s build, on its own.
fn build_streamed(frame: &ResolvedFrame, input: &StreamedSource) -> Result<crate::volume::stream::StreamedVolume, CliError> {
    let params = &frame.params;
    let refuse =
        |what: &str| CliError::NotStreamable { volume: frame.volume_spec.clone(), budget_mb: params.ram_budget_mb, what: what.to_owned() };
    if frame.labels_spec.is_some() {
        return Err(refuse("a label volume"));
    }
    if frame.upsample > 1 {
        return Err(refuse("--upsample"));
    }
    let ram = params.ram_budget_mb as u64 * 1024 * 1024;
    let started = std::time::Instant::now();
    for note in &input.notes {
        eprintln!("note: {note}");
    }
    let source = input.source.clone();
    let streamed = crate::progress_bar::with_progress(|| crate::volume::stream::StreamedVolume::build(source.as_ref(), ram / 2))?;
    eprintln!(
        "note: {}: {:?} voxels read a slab at a time (ram_budget_mb = {}): built in {:.1} s, {} planes a run",
        frame.volume_spec,
        streamed.dims,
        params.ram_budget_mb,
        started.elapsed().as_secs_f64(),
        streamed.run_planes
    );
    Ok(streamed)
}
