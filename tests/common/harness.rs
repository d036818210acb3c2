//! The workbench under egui_kittest on a wgpu device (lavapipe on CI), as the
//! app starts it: for the test binaries that drive the whole window.
#![allow(dead_code)]

use std::sync::Arc;

use egui_kittest::Harness;
use volwb::app::view::Tiling;
use volwb::app::{AppOptions, WorkbenchApp};
use volwb::params::RenderParams;

pub const VOLUME: &str = "builtin:house64";

pub fn wgpu_setup() -> egui_wgpu::WgpuSetup {
    // Before the harness's first wgpu call, as `main` does: no
    // "XDG_RUNTIME_DIR is invalid" from Mesa.
    volwb::files::ensure_private_runtime_dir();
    let mut setup = egui_kittest::wgpu::default_wgpu_setup();
    if let egui_wgpu::WgpuSetup::CreateNew(create) = &mut setup {
        // Timestamps and the adapter's limits, as the app asks for them.
        create.device_descriptor = Arc::new(volwb::render::context::device_descriptor);
    }
    setup
}

/// Options for a test app: house64 loaded up front, no hot reload, no
/// run-to-run readouts, nothing kept in the user's config folder.
pub fn test_options(params: RenderParams) -> AppOptions {
    AppOptions {
        volume: VOLUME.to_owned(),
        params,
        load_synchronously: true,
        hot_reload: false,
        stable_readouts: true,
        persist_recent: false,
        user_preset_dir: None,
        // One pass per frame, so a snapshot never catches a frame half drawn.
        tiling: Tiling::Off,
        ..AppOptions::default()
    }
}

pub fn harness_with(options: AppOptions, size: egui::Vec2) -> Harness<'static, WorkbenchApp> {
    // An app that renders in bands asks for frames until its bands are
    // drawn, and its views draw when the harness renders.
    let banded = options.tiling != Tiling::Off;
    let mut builder = Harness::builder().with_size(size).wgpu_setup(wgpu_setup());
    if banded {
        builder = builder.with_max_steps(64);
    }
    let mut harness = builder.build_eframe(move |cc| WorkbenchApp::new(cc, options));
    harness.set_render_every_step(banded);
    harness.run();
    harness
}

/// Steps until `done` holds after a step, at most `n` times (sleeping a
/// little between, for background threads).
pub fn step_until(harness: &mut Harness<'_, WorkbenchApp>, n: usize, mut done: impl FnMut(&WorkbenchApp) -> bool) -> bool {
    for _ in 0..n {
        harness.step();
        if done(harness.state()) {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    false
}
