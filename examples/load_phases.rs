//! Where the time to a first frame goes for one volume file (issue 28's
//! in-core case): load, mip chain, skipping data, texture upload, one frame.
//! `cargo run --release --example load_phases -- FILE [PRESET]`.

use std::time::Instant;

use volwb::render::offscreen::OffscreenRenderer;
use volwb::volume::mips::MipChain;
use volwb::volume::prepared::SkipData;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let file = args.first().ok_or("usage: load_phases FILE [PRESET]")?;
    let params = match args.get(1) {
        Some(preset) => volwb::preset::load(std::path::Path::new(preset))?,
        None => volwb::params::RenderParams::default(),
    };
    let start = Instant::now();
    let mut lap = {
        let mut last = Instant::now();
        move |what: &str| {
            let now = Instant::now();
            println!("{what:>14}: {:7.0} ms", (now - last).as_secs_f64() * 1e3);
            last = now;
        }
    };
    let volume = volwb::volume::load::load(file)?;
    lap("load");
    let mips = MipChain::build(&volume);
    lap("mips");
    if std::env::var_os("PHASES_DETAIL").is_some() {
        let f = volwb::volume::f_ranges::RangeGrid::build_all(mips.level(&volume, 0));
        lap("  f ranges");
        let _ = volwb::volume::scalar_skip::ScalarRanges::build(&volume, &mips, &f[0]);
        lap("  scalar ranges");
    }
    let skip = SkipData::build(&volume, &mips);
    lap("skipping data");
    let mut renderer = OffscreenRenderer::new_headless()?;
    lap("device");
    renderer.set_volume_with(&volume, &mips, skip)?;
    lap("upload");
    renderer.render(&params, 512, 512)?;
    lap("first frame");
    println!("{:>14}: {:7.0} ms", "total", start.elapsed().as_secs_f64() * 1e3);
    Ok(())
}
