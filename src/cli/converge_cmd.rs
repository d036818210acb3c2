//! `volwb converge`: a step-convergence sweep and its table.

use super::*;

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

/// The readable form of `volwb converge`: a header line, then one row per value.
pub(super) fn print_converge_table(renderer: &OffscreenRenderer, frame: &ResolvedFrame, records: &[ConvergeRecord]) {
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
    let Some(first) = records.first() else { return };
    println!("{:>12} {:>9} {:>9} {:>9}", first.param, "PSNR dB", "GPU ms", "wall ms");
    for r in records {
        let gpu = r.gpu_ms.map_or("-".to_owned(), |v| format!("{v:.2}"));
        let mark = if r.value == r.reference_value { "  reference" } else { "" };
        println!("{:>12} {:>9.2} {:>9} {:>9.2}{mark}", r.value, r.psnr_db, gpu, r.wall_ms);
    }
}

pub fn run_converge(args: &ConvergeArgs) -> Result<(), CliError> {
    if args.frames == 0 {
        return Err(CliError::BadFrames(0));
    }
    let param = parse_sweep_param(&args.param)?;
    let asked = parse_values(&args.values)?;
    let frame = args.frame.resolve()?;
    let (volume, mips) = load_volume(&frame, [&frame.params])?;
    // Bad values fail here, before a GPU is opened; run_sweep checks them again.
    let values = converge::sweep_values(param, frame.params.stage, &asked, mips.level_count())?;
    warn_clamped_mips(param, &asked, mips.level_count(), &frame.volume_name());

    let mut renderer = OffscreenRenderer::new_headless()?;
    renderer.set_gpu_budget(frame.params.gpu_budget_mb);
    renderer.set_volume(&volume, &mips)?;
    let sweep =
        converge::run_sweep(&mut renderer, &frame.params, frame.width, frame.height, param, &values, args.frames, &mut |_, _| true)?;
    let records =
        ConvergeRecord::of_sweep(&renderer, &frame.volume_name(), (frame.width, frame.height), &frame.params, &sweep, args.frames);
    if args.json {
        for record in &records {
            println!("{}", serde_json::to_string(record).expect("record serialises"));
        }
    } else {
        print_converge_table(&renderer, &frame, &records);
    }
    Ok(())
}
