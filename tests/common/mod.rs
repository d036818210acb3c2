//! Shared pieces of the integration tests: one GPU renderer per test binary,
//! paths to `../shared`, and small volume makers.
#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

use image::RgbaImage;
use volwb::params::RenderParams;
use volwb::render::OffscreenRenderer;
use volwb::volume::Volume;
use volwb::volume::mips::MipChain;

/// `../shared` beside the project (read-only test data and conformance cases).
pub fn shared_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared");
    assert!(dir.join("data").is_dir(), "test data not found at {}: the tests need ../shared beside the project", dir.display());
    dir
}

pub fn shared_data(name: &str) -> PathBuf {
    shared_dir().join("data").join(name)
}

/// The one GPU renderer of this test binary (tests take turns on it).
pub fn gpu() -> std::sync::MutexGuard<'static, OffscreenRenderer> {
    static RENDERER: OnceLock<Mutex<OffscreenRenderer>> = OnceLock::new();
    RENDERER
        .get_or_init(|| {
            let renderer = OffscreenRenderer::new_headless().expect("a GPU adapter (lavapipe on CI)");
            eprintln!("GPU tests on {}", renderer.ctx.adapter_label());
            Mutex::new(renderer)
        })
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Renders on the GPU.
pub fn render_gpu(volume: &Volume, mips: &MipChain, params: &RenderParams, w: u32, h: u32) -> RgbaImage {
    let mut gpu = gpu();
    gpu.set_volume(volume, mips).expect("upload");
    gpu.render(params, w, h).expect("render")
}

/// A seeded random volume with partial alpha (splitmix64), non-cubic on purpose.
pub fn random_volume(dims: [u32; 3], seed: u64) -> Volume {
    let mut state = seed;
    let mut next = move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    let count = dims.iter().map(|&d| d as usize).product();
    let voxels = (0..count)
        .map(|_| {
            let r = next();
            let alpha = if r & 3 == 0 { 0 } else { ((r >> 8) & 0xff) as u8 / 2 };
            [(r >> 16) as u8, (r >> 24) as u8, (r >> 32) as u8, alpha]
        })
        .collect();
    Volume::new(dims, voxels, format!("random{dims:?}"))
}

pub fn load_png(path: &std::path::Path) -> RgbaImage {
    image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgba8()
}
