//! Issue 24: does a drag hold the target frame time? Simulates the
//! workbench's adaptive interaction quality over real frames: the view's
//! controller (`volwb::app::view::interaction`) picks the render scale and
//! steps of each drag frame from the GPU times measured so far (handed to it
//! `LATENCY` frames late, as the timestamp queries reach the app), the
//! offscreen renderer (the view's pass) draws the frame with the camera
//! orbiting, and its GPU time is printed against the target.
//!
//! `cargo run --release --example interaction_quality -- [VOLUME] [WxH] [TARGET_MS] [FRAMES] [STEPS]`
//! (defaults `builtin:house256 960x720 33 40 64`: the workbench's default
//! parameters, stage 5, at about the view's size in a 1280x800 window).

use volwb::app::view::interaction::QualityController;
use volwb::app::workbench_default_params;
use volwb::render::OffscreenRenderer;
use volwb::volume::load;
use volwb::volume::mips::MipChain;

/// Frames between a frame and its GPU time reaching the controller.
const LATENCY: usize = 2;
/// Frames a drag takes to settle, left out of the summary.
const SETTLE: usize = 8;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    volwb::files::ensure_private_runtime_dir();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or_else(|| default.to_owned());
    let source = arg(0, "builtin:house256");
    let size = arg(1, "960x720");
    let (w, h) = size.split_once('x').ok_or("size is WxH")?;
    let full = [w.parse::<u32>()?, h.parse::<u32>()?];
    let target_ms: f64 = arg(2, "33").parse()?;
    let frames: usize = arg(3, "40").parse()?;
    let mut params = workbench_default_params();
    params.steps = arg(4, "64").parse()?;

    let volume = load::load(&source)?;
    let mips = MipChain::build(&volume);
    let mut renderer = OffscreenRenderer::new_headless()?;
    renderer.set_volume(&volume, &mips)?;
    let gpu_ms = |r: &mut OffscreenRenderer, p: &volwb::params::RenderParams, size: [u32; 2]| -> Result<f64, Box<dyn std::error::Error>> {
        let t = r.render_timed(p, size[0], size[1])?;
        Ok(t.gpu_ms.unwrap_or(t.cpu_ms))
    };
    let full_work = full[0] as f64 * full[1] as f64 * params.steps as f64;
    // Warm up, then the still frame before the drag (the app measures it too).
    gpu_ms(&mut renderer, &params, full)?;
    let still = gpu_ms(&mut renderer, &params, full)?;
    let mut controller = QualityController::new(target_ms);
    controller.observe(still, full_work, full_work, false);
    println!("{source}, stage {}, {} steps, {}x{}, target {target_ms} ms", params.stage.number(), params.steps, full[0], full[1]);
    println!("full quality (still): {still:.1} ms");
    println!("frame  scale  steps  image      GPU ms");
    let mut in_flight = std::collections::VecDeque::new();
    let mut times = Vec::new();
    for k in 0..frames {
        let q = controller.quality(1.0, params.steps);
        let mut frame = params.clone();
        frame.camera.yaw_deg += 2.0 * k as f32;
        let steps_full = frame.steps;
        frame.steps = q.steps;
        frame.shadow_steps = ((frame.shadow_steps as f64 * q.step_share).round() as u32).max(4).min(params.shadow_steps);
        let size = [((full[0] as f32 * q.scale).round() as u32).max(1), ((full[1] as f32 * q.scale).round() as u32).max(1)];
        let ms = gpu_ms(&mut renderer, &frame, size)?;
        println!("{k:5}  {:4.0} %  {:3}/{steps_full}  {:4}x{:<4}  {ms:6.1}", q.scale * 100.0, q.steps, size[0], size[1]);
        times.push(ms);
        in_flight.push_back((ms, size[0] as f64 * size[1] as f64 * q.steps as f64));
        if in_flight.len() > LATENCY {
            let (ms, work) = in_flight.pop_front().expect("queued");
            controller.observe(ms, work, full_work, true);
        }
    }
    let mut settled: Vec<f64> = times.iter().skip(SETTLE).copied().collect();
    settled.sort_by(f64::total_cmp);
    if settled.is_empty() {
        return Ok(());
    }
    let at = |q: f64| settled[((settled.len() - 1) as f64 * q).round() as usize];
    let within = settled.iter().filter(|&&ms| (ms - target_ms).abs() <= 0.2 * target_ms).count();
    println!(
        "after {SETTLE} frames: median {:.1} ms, 10-90 % {:.1}-{:.1} ms, {within} of {} within 20 % of {target_ms} ms",
        at(0.5),
        at(0.1),
        at(0.9),
        settled.len()
    );
    // The fixed preview the workbench drew before (half scale, half steps).
    let mut half = params.clone();
    half.steps = (params.steps / 2).max(8);
    half.shadow_steps = (params.shadow_steps / 2).max(4);
    let ms = gpu_ms(&mut renderer, &half, [full[0] / 2, full[1] / 2])?;
    println!("the fixed preview before issue 24 (half scale, half steps): {ms:.1} ms");
    Ok(())
}
