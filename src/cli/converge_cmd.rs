//! `volwb converge`: a convergence sweep (steps, shadow steps, shadow mip,
//! accumulated frames) and its table, once per classification asked for.

use super::*;
use crate::bench::converge::Sweep;
use crate::params::Classification;

/// `--param`, checked before anything is loaded.
pub(super) fn parse_sweep_param(name: &str) -> Result<SweepParam, CliError> {
    SweepParam::from_name(name.trim()).ok_or_else(|| CliError::BadListItem {
        key: "--param".to_owned(),
        value: name.to_owned(),
        allowed: SweepParam::all().into_iter().map(SweepParam::name).collect::<Vec<_>>().join(", "),
    })
}

/// `--values` as integers (their ranges are checked by [`converge::sweep_values`]).
pub(super) fn parse_values(items: &[String]) -> Result<Vec<u32>, CliError> {
    items.iter().map(|v| v.trim().parse().map_err(|_| CliError::BadValues(v.clone()))).collect()
}

/// Warns when mip levels past the volume's last level were asked for (they are clamped).
pub(super) fn warn_clamped_mips(param: SweepParam, values: &[u32], level_count: u32, volume: &str) {
    let last = level_count.saturating_sub(1);
    if let Some(&v) = values.iter().filter(|&&v| v > last).min().filter(|_| param.levels()) {
        eprintln!("warning: shadow_mip {v} and above clamped to {last}, the last mip level of {volume}");
    }
}

/// `--classifications`, in their order, each once; none: the preset's.
pub(super) fn parse_classifications(items: &[String], preset: Classification) -> Result<Vec<Classification>, CliError> {
    let mut out = Vec::new();
    for item in items {
        let c = Classification::ALL.into_iter().find(|c| c.name() == item.trim()).ok_or_else(|| CliError::BadListItem {
            key: "--classifications".to_owned(),
            value: item.clone(),
            allowed: Classification::NAMES.join(", "),
        })?;
        if !out.contains(&c) {
            out.push(c);
        }
    }
    if out.is_empty() {
        out.push(preset);
    }
    Ok(out)
}

/// The steps of the many-step reference, if the sweep takes one: those asked
/// for; otherwise [`converge::default_reference_steps`] for an accumulate
/// sweep, or when classifications are compared (they need one reference).
pub(super) fn reference_steps(
    param: SweepParam,
    asked: Option<u32>,
    classifications: &[Classification],
    preset_steps: u32,
) -> Result<Option<u32>, CliError> {
    if let Some(n) = asked {
        converge::check_reference_steps(param, n)?;
        return Ok(Some(n));
    }
    let comparing = classifications.len() > 1;
    if comparing && !param.takes_reference_steps() {
        return Err(SweepError::CompareNeedsReference { param: param.name() }.into());
    }
    Ok((comparing || param == SweepParam::Accumulate).then(|| converge::default_reference_steps(preset_steps)))
}

/// The readable form of `volwb converge`: a header line, then one row per
/// value, with a group of columns per classification when there are several.
pub(super) fn print_converge_table(renderer: &OffscreenRenderer, frame: &ResolvedFrame, sweeps: &[(Classification, Sweep)]) {
    let info = &renderer.ctx.adapter_info;
    println!(
        "adapter: {} ({})   volume: {}   {}x{}   stage {}, mode {}",
        info.name,
        backend_name(info.backend),
        frame.volume_name(),
        frame.width,
        frame.height,
        frame.params.stage.name(),
        frame.params.mode.name()
    );
    if !renderer.has_timestamps() {
        eprintln!("note: {} has no timestamp queries; GPU ms is not available", info.name);
    }
    let Some((_, first)) = sweeps.first() else { return };
    if let converge::SweepReference::Steps(_) = first.reference {
        println!("reference: {}", first.reference.describe(first.param));
    }
    let columns = format!(" {:>9} {:>9} {:>9}", "PSNR dB", "GPU ms", "wall ms");
    if sweeps.len() > 1 {
        let groups: String = sweeps.iter().map(|(c, _)| format!(" {:^29}", c.name())).collect();
        println!("{}", format!("{:>12}{groups}", "").trim_end());
    }
    println!("{:>12}{}", first.param.name(), columns.repeat(sweeps.len()));
    for (i, point) in first.points.iter().enumerate() {
        let cells: String = sweeps
            .iter()
            .filter_map(|(_, sweep)| sweep.points.get(i))
            .map(|p| {
                let gpu = p.gpu_ms.map_or("-".to_owned(), |v| format!("{v:.2}"));
                format!(" {:>9.2} {:>9} {:>9.2}", p.psnr_db, gpu, p.wall_ms)
            })
            .collect();
        let mark = if first.reference.value() == Some(point.value) { "  reference" } else { "" };
        println!("{:>12}{cells}{mark}", point.value);
    }
}

pub fn run_converge(args: &ConvergeArgs) -> Result<(), CliError> {
    if args.frames == 0 {
        return Err(CliError::BadFrames(0));
    }
    let param = parse_sweep_param(&args.param)?;
    let asked = parse_values(&args.values)?;
    let frame = args.frame.resolve()?;
    if let Some(warning) = super::frame::lod_ignored_warning(&frame.params, "`volwb converge`") {
        eprintln!("{warning}");
    }
    let classifications = parse_classifications(&args.classifications, frame.params.classification)?;
    let reference_steps = reference_steps(param, args.reference_steps, &classifications, frame.params.steps)?;
    let (volume, mips) = load_volume(&frame, [&frame.params])?;
    // Bad values fail here, before a GPU is opened; run_sweep checks them again.
    let values = converge::sweep_values(param, frame.params.stage, &asked, mips.level_count())?;
    warn_clamped_mips(param, &asked, mips.level_count(), &frame.volume_name());
    if param == SweepParam::Accumulate && !frame.params.accel.jitter {
        eprintln!("note: jitter turned on for the accumulate sweep (the preset has it off; without it every frame is the same)");
    }

    let mut renderer = OffscreenRenderer::new_headless()?;
    renderer.set_gpu_budget(frame.params.gpu_budget_mb);
    renderer.set_volume(&volume, &mips)?;
    let (w, h) = (frame.width, frame.height);
    // One reference for every classification (it is post-classified).
    let reference = reference_steps.map(|n| converge::render_reference(&mut renderer, &frame.params, w, h, n)).transpose()?;
    let mut sweeps = Vec::new();
    let mut records = Vec::new();
    for &classification in &classifications {
        let base = RenderParams { classification, ..frame.params.clone() };
        let sweep =
            converge::run_sweep_against(&mut renderer, &base, w, h, param, &values, args.frames, reference.as_ref(), &mut |_, _| true)?;
        records.extend(ConvergeRecord::of_sweep(&renderer, &frame.volume_name(), (w, h), &base, &sweep, args.frames));
        sweeps.push((classification, sweep));
    }
    if args.json {
        for record in &records {
            println!("{}", serde_json::to_string(record).expect("record serialises"));
        }
    } else {
        print_converge_table(&renderer, &frame, &sweeps);
    }
    Ok(())
}
