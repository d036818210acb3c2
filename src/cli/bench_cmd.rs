//! `volwb bench` (SPEC §5): the case lists, the timed runs and their rows.

use super::*;

pub(super) fn parse_list<T>(names: &[String], key: &str, parse: impl Fn(&str) -> Option<T>, allowed: &str) -> Result<Vec<T>, CliError> {
    names
        .iter()
        .map(|n| {
            parse(n.trim()).ok_or_else(|| CliError::BadListItem { key: key.to_owned(), value: n.clone(), allowed: allowed.to_owned() })
        })
        .collect()
}

/// The lists of `volwb bench`, parsed; the library expands them into cases.
pub(super) fn case_lists(args: &BenchArgs) -> Result<CaseLists, CliError> {
    Ok(CaseLists {
        stages: parse_list(&args.stages, "--stages", Stage::from_name, &Stage::ALL.map(Stage::name).join(", "))?,
        steps: args.steps_list.clone(),
        modes: parse_list(&args.modes, "--modes", Mode::from_name, "naive, faithful, fast")?,
        skipping: parse_list(&args.skipping, "--skipping", Skipping::from_name, "off, range, cells, both")?,
        macrocell_sizes: args.cells.clone(),
        light_volume_sizes: args.light_sizes.clone(),
        sizes: args.sizes.iter().map(|s| parse_size(s)).collect::<Result<_, _>>()?,
        vary: args
            .vary
            .iter()
            .map(|v| {
                VaryAxis::parse(v).ok_or_else(|| CliError::BadListItem {
                    key: "--vary".to_owned(),
                    value: v.clone(),
                    allowed: "KEY=V1,V2,... with KEY a preset key".to_owned(),
                })
            })
            .collect::<Result<_, _>>()?,
    })
}

pub fn run_bench(args: &BenchArgs) -> Result<(), CliError> {
    if args.frames == 0 {
        return Err(CliError::BadFrames(0));
    }
    let frame = args.frame.resolve()?;
    if let Some(warning) = super::frame::lod_ignored_warning(&frame.params, "`volwb bench`") {
        eprintln!("{warning}");
    }
    let lists = case_lists(args)?;
    let cases = lists.cases(&frame.params, (frame.width, frame.height))?;

    let volume_name = frame.volume_name();
    let (mut renderer, upload) = match render_cmd::streamed_source(&frame)? {
        // Past ram_budget_mb: read a slab at a time, as `volwb render` does; the
        // "upload" is then the two passes over the planes and the upload.
        Some(input) => {
            let started = std::time::Instant::now();
            let mut renderer = OffscreenRenderer::new_headless()?;
            renderer.set_gpu_budget(frame.params.gpu_budget_mb);
            render_cmd::set_streamed(&mut renderer, &frame, &input)?;
            (renderer, bench::Upload { upload_ms: started.elapsed().as_secs_f64() * 1e3, grid_build_ms: 0.0 })
        }
        None => {
            let (volume, mips) = load_volume(&frame, cases.iter().map(|c| &c.params))?;
            if let (VoxelData::Rgba8(_), Some(axis)) =
                (&volume.data, lists.vary.iter().find(|a| a.values.len() > 1 && a.key.split('.').next() == Some("transfer")))
            {
                let why = format!("{} is an RGBA volume, which has no TF", frame.volume_spec);
                return Err(CaseError::ChangesNothing { key: axis.key.clone(), why }.into());
            }
            let mut renderer = OffscreenRenderer::new_headless()?;
            // SPEC §9: every case shares the upload, and so the preset's budget.
            renderer.set_gpu_budget(frame.params.gpu_budget_mb);
            let upload = bench::upload(&mut renderer, &volume, &mips)?;
            (renderer, upload)
        }
    };
    let info = renderer.ctx.adapter_info.clone();
    if !renderer.has_timestamps() && !args.json {
        eprintln!("note: {} has no timestamp queries; gpu_ms is not available, cpu_ms is wall time", info.name);
    }
    if !args.json {
        println!(
            "adapter: {} ({})   volume: {}   upload {:.0} ms (macrocell grids {:.1} ms)",
            info.name,
            backend_name(info.backend),
            volume_name,
            upload.upload_ms,
            upload.grid_build_ms
        );
        println!(
            "{:<9} {:>9} {:<10} {:<8} {:>4} {:>5} {:>6} {:>5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10}",
            "size",
            "stage",
            "mode",
            "skip",
            "cell",
            "light",
            "steps",
            "S/M",
            "gpu med",
            "gpu p95",
            "wall med",
            "light ms",
            "reach ms",
            "psnr dB"
        );
    }
    let frame_samples = bench::time_interleaved(&mut renderer, &cases, args.warmup, args.frames)?;
    for (case, frames) in cases.iter().zip(&frame_samples) {
        let record = bench::measure_case(&mut renderer, case, frames, args.frames, &volume_name, upload)?;
        if args.json {
            println!("{}", serde_json::to_string(&record).expect("record serialises"));
        } else {
            print_bench_row(case, &record);
        }
    }
    Ok(())
}

/// One row of the `volwb bench` table.
pub(super) fn print_bench_row(case: &BenchCase, record: &BenchRecord) {
    let ms = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.2}"));
    let psnr = match (record.psnr_vs_naive_db, record.identical_to_naive) {
        (None, _) => "-".to_owned(),
        (_, Some(true)) => "identical".to_owned(),
        (Some(p), _) => format!("{p:.1}"),
    };
    let (params, (w, h)) = (&case.params, case.size);
    let skip = if params.mode == Mode::Naive { "-" } else { params.accel.skipping.name() };
    println!(
        "{:<9} {:>9} {:<10} {:<8} {:>4} {:>5} {:>6} {:>5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10}",
        format!("{w}x{h}"),
        record.frame.stage,
        record.frame.mode,
        skip,
        if params.mode == Mode::Naive { "-".to_owned() } else { record.macrocell_size.to_string() },
        record.light_volume_size.map_or("-".to_owned(), |s| s.to_string()),
        record.frame.steps,
        format!("{}/{}", record.frame.shadow_steps, record.frame.shadow_mip),
        ms(record.gpu_ms.map(|s| s.median)),
        ms(record.gpu_ms.map(|s| s.p95)),
        ms(Some(record.cpu_ms.median)),
        ms(record.light_build_wall_ms.map(|s| s.median)),
        ms(record.light_reach_build_ms),
        psnr
    );
    if !case.varied.is_empty() {
        println!("          {}", case.varied.join("  "));
    }
}
