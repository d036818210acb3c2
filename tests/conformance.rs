//! `tests/conformance/` (a copy of the project's shared conformance cases):
//! presets with images from an independent implementation of SPEC. GPU and
//! CPU reference must both reach 40 dB.

mod common;

use std::path::{Path, PathBuf};

use common::{conformance_dir, conformance_volume, load_png, render_gpu};
use volwb::metrics::psnr_rgb;
use volwb::preset;
use volwb::reference;
use volwb::volume::load;
use volwb::volume::mips::MipChain;

const MIN_PSNR_DB: f64 = 40.0;

/// The first line of a case: `# volume: ../data/house64   size: 128x96`; the
/// volume is `None` when the case needs a file the repository may not ship.
fn case_header(toml_path: &Path) -> (Option<PathBuf>, u32, u32) {
    let text = std::fs::read_to_string(toml_path).unwrap();
    let first = text.lines().next().unwrap();
    let mut volume = None;
    let mut size = None;
    let words: Vec<&str> = first.trim_start_matches('#').split_whitespace().collect();
    for pair in words.windows(2) {
        match pair[0] {
            "volume:" => volume = Some(conformance_volume(pair[1])),
            "size:" => size = Some(volwb::cli::parse_size(pair[1]).unwrap()),
            _ => {}
        }
    }
    let (w, h) = size.expect("size in header");
    (volume.expect("volume in header"), w, h)
}

#[test]
fn conformance_cases() {
    let dir = conformance_dir();
    let mut cases: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    cases.sort();
    assert!(cases.len() >= 10, "expected the conformance cases in {}", dir.display());
    let mut failures = Vec::new();
    for case in &cases {
        let name = case.file_stem().unwrap().to_string_lossy().into_owned();
        let params = preset::load(case).unwrap();
        let (volume_path, w, h) = case_header(case);
        let Some(volume_path) = volume_path else { continue };
        let volume = load::load_file(&volume_path).unwrap();
        let mips = MipChain::build(&volume);
        let expected = load_png(&case.with_extension("png"));
        assert_eq!(expected.dimensions(), (w, h), "{name}: image size");
        let gpu = render_gpu(&volume, &mips, &params, w, h);
        let cpu = reference::render(&volume, &mips, &params, w, h);
        let (gpu_db, cpu_db) = (psnr_rgb(&gpu, &expected), psnr_rgb(&cpu, &expected));
        eprintln!("{name:<34} GPU {gpu_db:6.1} dB   CPU reference {cpu_db:6.1} dB");
        if gpu_db < MIN_PSNR_DB || cpu_db < MIN_PSNR_DB {
            failures.push(format!("{name}: GPU {gpu_db:.1} dB, CPU {cpu_db:.1} dB"));
        }
    }
    assert!(failures.is_empty(), "below {MIN_PSNR_DB} dB: {failures:#?}");
}
