//! Shared pieces of the integration tests: one GPU renderer per test binary,
//! paths to the repository's `data/` and `tests/conformance/`, and small volume
//! makers. Nothing here reads outside the repository, except [`gpl_data`] when
//! `VOLWB_GPL_DATA` asks for it.
#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

use image::RgbaImage;
use volwb::params::RenderParams;
use volwb::render::OffscreenRenderer;
use volwb::volume::Volume;
use volwb::volume::mips::MipChain;

/// The repository's `data/` folder (see `data/README.md`).
pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data")
}

/// A file of the repository's `data/` folder (`house64`, `scalar/...`).
pub fn data(name: &str) -> PathBuf {
    let path = data_dir().join(name);
    assert!(path.exists(), "test volume {} is missing from the repository", path.display());
    path
}

/// The conformance cases, copied unchanged into `tests/conformance/`.
pub fn conformance_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/conformance")
}

/// A GPL file the repository may not ship (`scalar/cranium_128x128x108_uint8.raw`):
/// read from the folder `VOLWB_GPL_DATA` names, when it is set and holds the
/// file, else `None` after a message naming the file (the caller skips).
/// Nothing is read from beside the repository unless asked for.
pub fn gpl_data(name: &str) -> Option<PathBuf> {
    let found = std::env::var_os("VOLWB_GPL_DATA").map(|dir| PathBuf::from(dir).join(name)).filter(|p| p.exists());
    if found.is_none() {
        eprintln!("skipped: {name} is GPL-2 and not in the repository; set VOLWB_GPL_DATA to a folder that holds it to run this case");
    }
    found
}

/// Whether `path` is one of the GPL files read through [`gpl_data`].
pub fn is_gpl(path: &std::path::Path) -> bool {
    !path.starts_with(data_dir())
}

/// The volume a conformance case names (`../data/house64`, `../../data/scalar/x`):
/// the part after `data/` is a file of the repository's `data/` folder, or of
/// the GPL files of [`gpl_data`]; `None` means skip.
pub fn conformance_volume(named: &str) -> Option<PathBuf> {
    let (_, rest) = named.split_once("data/").unwrap_or_else(|| panic!("conformance volume {named} is not under data/"));
    let local = data_dir().join(rest);
    if local.exists() { Some(local) } else { gpl_data(rest) }
}

/// The one GPU renderer of this test binary (tests take turns on it).
pub fn gpu() -> std::sync::MutexGuard<'static, OffscreenRenderer> {
    static RENDERER: OnceLock<Mutex<OffscreenRenderer>> = OnceLock::new();
    RENDERER
        .get_or_init(|| {
            // As `main` does: no "XDG_RUNTIME_DIR is invalid" from Mesa.
            volwb::files::ensure_private_runtime_dir();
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

/// A splitmix64 generator of 64-bit values from `seed`.
pub fn splitmix64(seed: u64) -> impl FnMut() -> u64 {
    let mut state = seed;
    move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

/// A seeded random volume with partial alpha (splitmix64), non-cubic on purpose.
pub fn random_volume(dims: [u32; 3], seed: u64) -> Volume {
    let mut next = splitmix64(seed);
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

/// A seeded scalar volume (int16-like data values from -1000 to 3000): smooth
/// blobs and a ramp, plus a little noise, non-cubic on purpose.
pub fn scalar_volume(dims: [u32; 3], seed: u64) -> Volume {
    let mut bits = splitmix64(seed);
    let mut next = move || (bits() >> 11) as f64 / (1u64 << 53) as f64;
    let blobs: Vec<([f64; 3], f64, f64)> =
        (0..5).map(|_| ([next(), next(), next()], 0.1 + 0.25 * next(), 1000.0 + 2000.0 * next())).collect();
    let mut values = Vec::with_capacity(dims.iter().map(|&d| d as usize).product());
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let p = [x, y, z].map(|c| c as f64 + 0.5);
                let p = [p[0] / dims[0] as f64, p[1] / dims[1] as f64, p[2] / dims[2] as f64];
                let mut v = -1000.0 + 300.0 * p[1];
                for (c, r, h) in &blobs {
                    let d2 = (0..3).map(|a| (p[a] - c[a]).powi(2)).sum::<f64>() / (r * r);
                    if d2 < 1.0 {
                        v += h * (1.0 - d2);
                    }
                }
                v += 40.0 * (next() - 0.5);
                values.push(v.round() as f32);
            }
        }
    }
    Volume::scalar(dims, values, format!("scalar{dims:?}"))
}
