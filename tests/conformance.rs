//! `tests/conformance/` (a copy of the project's shared conformance cases):
//! presets with images from an independent implementation of SPEC. GPU and
//! CPU reference must both reach 40 dB (iso: 30 dB and 99 % of pixels within
//! 8 levels), and each case stays near what it measures ([`MEASURED`]).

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

/// What each case measures on lavapipe (llvmpipe, LLVM 15), GPU and CPU
/// reference, in dB against the independent renderer's image. A case holds
/// the GPU within [`GPU_SLACK_DB`] of it and the CPU reference within
/// [`CPU_SLACK_DB`] (exact float math gives 100 dB, the identical image, on
/// most), never below SPEC's 40 dB: a change that costs a case more than
/// rounding fails here even while it still passes SPEC's bar. Re-measure a
/// case with `cargo test --test conformance -- --nocapture`.
#[rustfmt::skip]
const MEASURED: [(&str, f64, f64); 36] = [
    ("anatomical-nii-be-composite", 79.3, 100.0),
    ("ball-nrrd-gzip-iso", 86.2, 100.0),
    ("bunny64-composite-orbit", 81.2, 100.0),
    ("bunny64-shadows-orbit", 68.2, 100.0),
    ("bunny64-shadows-shaded", 68.2, 100.0),
    ("bunny64-texture-orbit", 100.0, 100.0),
    ("cranium-iso", 86.9, 90.9),
    ("cranium-shadows-shaded", 52.6, 52.6),
    ("dicom-ct5n-composite-default-range", 100.0, 100.0),
    ("headmr-mhd-mip", 100.0, 100.0),
    ("headsq-clip-iso", 82.1, 100.0),
    ("headsq-clip-shadows", 86.8, 100.0),
    ("headsq-crop-box", 100.0, 100.0),
    ("headsq-crop-composite", 89.0, 100.0),
    ("headsq-gradient-opacity-shaded", 74.9, 100.0),
    ("headsq-iso", 79.8, 100.0),
    ("headsq-labels-composite", 89.0, 100.0),
    ("headsq-labels-mip", 85.6, 100.0),
    ("headsq-labels-only-shadows", 89.0, 100.0),
    ("headsq-nrrd-detached-composite", 56.1, 56.1),
    ("headsq-shadows-shaded", 55.0, 55.2),
    ("house64-average", 79.0, 100.0),
    ("house64-box", 100.0, 100.0),
    ("house64-composite", 72.9, 100.0),
    ("house64-composite-inside", 60.5, 100.0),
    ("house64-composite-shaded", 68.8, 100.0),
    ("house64-iso", 64.4, 100.0),
    ("house64-mip", 100.0, 100.0),
    ("house64-shadows", 73.0, 100.0),
    ("house64-shadows-gamma1-white", 66.4, 100.0),
    ("house64-texture", 69.8, 93.8),
    ("house64z32-shadows-nocube", 73.2, 100.0),
    ("someones-anatomy-niigz-slope-average", 87.8, 100.0),
    ("stent-composite", 56.4, 56.4),
    ("stent-minip", 100.0, 100.0),
    ("stent-pulse-4d-frame2", 90.8, 100.0),
];

/// How far below its measured PSNR a case's GPU image may fall (drivers
/// round differently; a rejected change measured 40-45 dB on cases at 56+).
const GPU_SLACK_DB: f64 = 6.0;
/// The same for the CPU reference (f64 math: only a real change moves it).
const CPU_SLACK_DB: f64 = 1.0;

/// The GPU and CPU floors of a case.
fn floors(name: &str) -> (f64, f64) {
    let &(_, gpu, cpu) =
        MEASURED.iter().find(|(n, _, _)| *n == name).unwrap_or_else(|| panic!("{name}: add its measured PSNR to MEASURED"));
    ((gpu - GPU_SLACK_DB).max(MIN_PSNR_DB), (cpu - CPU_SLACK_DB).max(MIN_PSNR_DB))
}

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
fn passes(stage: volwb::params::Stage, image: &image::RgbaImage, expected: &image::RgbaImage, floor: f64) -> (bool, String) {
    let db = psnr_rgb(image, expected);
    if stage == volwb::params::Stage::Iso {
        let share = share_within(image, expected, 8);
        (db >= ISO_MIN_PSNR_DB.max(floor) && share >= ISO_MIN_SHARE, format!("{db:6.1} dB, {:5.1} % within 8", share * 100.0))
    } else {
        (db >= MIN_PSNR_DB.max(floor), format!("{db:6.1} dB"))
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
        let (gpu_floor, cpu_floor) = floors(&name);
        let (gpu_ok, gpu_says) = passes(params.stage, &gpu, &expected, gpu_floor);
        let (cpu_ok, cpu_says) = passes(params.stage, &cpu, &expected, cpu_floor);
        eprintln!("{name:<40} GPU {gpu_says}   CPU reference {cpu_says}");
        if !gpu_ok || !cpu_ok {
            failures.push(format!("{name}: GPU {gpu_says} (floor {gpu_floor:.1}), CPU {cpu_says} (floor {cpu_floor:.1})"));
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
