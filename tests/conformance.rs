//! `tests/conformance/` (a copy of the project's shared conformance cases):
//! presets with images from an independent implementation of SPEC. GPU and
//! CPU reference must both reach 40 dB.

mod common;

use std::path::{Path, PathBuf};

use common::{conformance_dir, conformance_volume, load_png, render_gpu};
use volwb::cut::labels::LabelVolume;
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

/// Share of pixels whose RGB channels are all within `tolerance` levels.
fn share_within(a: &image::RgbaImage, b: &image::RgbaImage, tolerance: u8) -> f64 {
    let close = a.pixels().zip(b.pixels()).filter(|(p, q)| (0..3).all(|c| p.0[c].abs_diff(q.0[c]) <= tolerance)).count();
    close as f64 / (a.width() * a.height()) as f64
}

/// The pass criterion of a case (the folder's README): 40 dB; an isosurface
/// flips whole pixels where a ray grazes it, so `iso` cases need 99 % of
/// pixels within 8 levels and 30 dB.
fn passes(stage: volwb::params::Stage, image: &image::RgbaImage, expected: &image::RgbaImage) -> (bool, String) {
    let db = psnr_rgb(image, expected);
    if stage == volwb::params::Stage::Iso {
        let share = share_within(image, expected, 8);
        (db >= ISO_MIN_PSNR_DB && share >= ISO_MIN_SHARE, format!("{db:6.1} dB, {:5.1} % within 8", share * 100.0))
    } else {
        (db >= MIN_PSNR_DB, format!("{db:6.1} dB"))
    }
}

const ISO_MIN_PSNR_DB: f64 = 30.0;
const ISO_MIN_SHARE: f64 = 0.99;

/// The volume of a case with what its preset adds (SPEC §8): the label
/// volume named by `label_volume`, relative to the case, and the frame `time`.
fn case_volume(case: &Path, volume_path: &Path, params: &volwb::params::RenderParams) -> volwb::volume::Volume {
    let name = case.display();
    let mut volume = load::load_file(volume_path).unwrap_or_else(|e| panic!("{name}: {e}"));
    if let Some(labels) = &params.label_volume {
        let path = conformance_volume(labels).unwrap_or_else(|| panic!("{name}: no label volume {labels}"));
        let labels = load::load_file(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        volume.labels = Some(std::sync::Arc::new(LabelVolume::new(&labels, &volume).unwrap_or_else(|e| panic!("{name}: {e}"))));
    }
    volume.at_time(params.time)
}

/// Runs every case of `dir` on the GPU and the CPU reference; exactly
/// `expected` must run (a case skips only when its volume is a GPL file that
/// `VOLWB_GPL_DATA` does not provide, and a missing shipped file fails).
fn run_cases(dir: &Path, expected: usize) {
    let mut cases: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    cases.sort();
    let mut failures = Vec::new();
    let (mut ran, mut gpl_ran) = (0, 0);
    for case in &cases {
        let name = case.file_stem().unwrap().to_string_lossy().into_owned();
        let params = preset::load(case).unwrap();
        let (volume_path, w, h) = case_header(case);
        let Some(volume_path) = volume_path else { continue };
        let volume = case_volume(case, &volume_path, &params);
        let mips = MipChain::build(&volume);
        let expected = load_png(&case.with_extension("png"));
        assert_eq!(expected.dimensions(), (w, h), "{name}: image size");
        let gpu = render_gpu(&volume, &mips, &params, w, h);
        let cpu = reference::render(&volume, &mips, &params, w, h);
        let ((gpu_ok, gpu_says), (cpu_ok, cpu_says)) = (passes(params.stage, &gpu, &expected), passes(params.stage, &cpu, &expected));
        eprintln!("{name:<40} GPU {gpu_says}   CPU reference {cpu_says}");
        if !gpu_ok || !cpu_ok {
            failures.push(format!("{name}: GPU {gpu_says}, CPU {cpu_says}"));
        }
        if common::is_gpl(&volume_path) {
            gpl_ran += 1;
        } else {
            ran += 1;
        }
    }
    assert!(failures.is_empty(), "below the bar: {failures:#?}");
    assert_eq!(ran, expected, "cases of {} that ran without GPL data (plus {gpl_ran} with it)", dir.display());
}

#[test]
fn conformance_cases() {
    run_cases(&conformance_dir(), 11);
}

/// SPEC §7 on RGBA and scalar volumes.
#[test]
fn stage_conformance_cases() {
    run_cases(&conformance_dir().join("stages"), 7);
}

/// SPEC §6: every file format, with transfer functions.
#[test]
fn scalar_conformance_cases() {
    run_cases(&conformance_dir().join("scalar"), 7);
}

/// SPEC §8: crop box, clip planes, labels, gradient opacity, time.
#[test]
fn cut_conformance_cases() {
    run_cases(&conformance_dir().join("cut"), 9);
}
