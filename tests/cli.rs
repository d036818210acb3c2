//! The `volwb` binary as a user runs it: exit codes, one-line errors, no
//! output file on failure, the PNG it writes, and `converge` with the sweep API
//! behind it.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::{data, load_png};
use volwb::metrics::psnr_rgb;

fn volwb(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_volwb")).args(args).output().expect("run volwb")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn data_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data").join(name)
}

fn temp_dir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn presets_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("presets")
}

/// The top-level keys of one JSON object line, in the order they are written
/// (`serde_json::Value` sorts them, so the line is scanned).
fn keys_in_order(line: &str) -> Vec<String> {
    let (mut keys, mut depth, mut in_string, mut escaped) = (Vec::new(), 0, false, false);
    let (mut current, mut last_string) = (String::new(), None);
    for c in line.chars() {
        if in_string {
            match c {
                _ if escaped => {
                    escaped = false;
                    current.push(c);
                }
                '\\' => escaped = true,
                '"' => {
                    in_string = false;
                    last_string = Some(std::mem::take(&mut current));
                }
                _ => current.push(c),
            }
            continue;
        }
        match c {
            '"' => in_string = true,
            '{' | '[' => depth += 1,
            '}' | ']' => depth -= 1,
            ':' if depth == 1 => keys.extend(last_string.take()),
            _ => {}
        }
    }
    keys
}

const FRAME_KEYS: [&str; 9] = ["adapter", "backend", "volume", "size", "stage", "mode", "steps", "shadow_steps", "shadow_mip"];

/// Bad input: exit 2, one line on stderr containing `needle`, no file at `out`.
fn assert_bad_input(args: &[&str], out: &Path, needle: &str) {
    let result = volwb(args);
    let err = stderr(&result);
    assert_eq!(result.status.code(), Some(2), "args {args:?}: stderr {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one-line error expected, got {err:?}");
    assert!(err.contains(needle), "error {err:?} should mention {needle:?}");
    assert!(!out.exists(), "{} must not be written", out.display());
}

#[test]
fn render_gpu_and_cpu_agree_and_write_rgba_png() {
    let dir = temp_dir();
    let gpu_png = dir.path().join("gpu.png");
    let cpu_png = dir.path().join("cpu.png");
    let volume = data("house64");
    let common = ["--volume", volume.to_str().unwrap(), "--size", "80x48", "--set", "shadow_mip=2"];
    let mut gpu_args = vec!["render", "--out", gpu_png.to_str().unwrap()];
    gpu_args.extend(common);
    let mut cpu_args = vec!["render", "--cpu", "--out", cpu_png.to_str().unwrap()];
    cpu_args.extend(common);
    for args in [&gpu_args, &cpu_args] {
        let out = volwb(args);
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    }
    let (gpu, cpu) = (load_png(&gpu_png), load_png(&cpu_png));
    assert_eq!(gpu.dimensions(), (80, 48));
    assert!(gpu.pixels().all(|p| p[3] == 255), "alpha must be 255");
    let psnr = psnr_rgb(&gpu, &cpu);
    assert!(psnr >= 40.0, "GPU vs --cpu: {psnr:.1} dB");
    // No temporary files left beside the output.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

#[test]
fn stage_presets_render_distinct_images() {
    let dir = temp_dir();
    let mut images = Vec::new();
    for name in ["1-box", "2-texture", "3-average", "4-composite", "5-shadows"] {
        let out = dir.path().join(format!("{name}.png"));
        let preset = presets_dir().join(format!("{name}.toml"));
        let result = volwb(&[
            "render",
            "--cpu",
            "--volume",
            "builtin:house32",
            "--preset",
            preset.to_str().unwrap(),
            "--size",
            "40x30",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(result.status.success(), "{name}: {}", stderr(&result));
        images.push(load_png(&out));
    }
    for i in 0..images.len() {
        for j in i + 1..images.len() {
            assert_ne!(images[i], images[j], "presets {i} and {j} render the same image");
        }
    }
}

#[test]
fn set_and_stage_override_the_preset() {
    let dir = temp_dir();
    let a = dir.path().join("a.png");
    let b = dir.path().join("b.png");
    let preset = presets_dir().join("4-composite.toml");
    let base = ["render", "--cpu", "--volume", "builtin:house32", "--size", "32x32", "--preset", preset.to_str().unwrap()];
    let mut args_a = base.to_vec();
    args_a.extend(["--stage", "box", "--out", a.to_str().unwrap()]);
    let mut args_b = base.to_vec();
    args_b.extend(["--set", "stage=box", "--set", "camera.yaw_deg=0", "--out", b.to_str().unwrap()]);
    assert!(volwb(&args_a).status.success());
    assert!(volwb(&args_b).status.success());
    let (ia, ib) = (load_png(&a), load_png(&b));
    assert_eq!(ia, ib);
    // Stage 1 is grey.
    assert!(ia.pixels().any(|p| p[0] == p[1] && p[1] == p[2] && p[0] < 200));
}

#[test]
fn bad_inputs_exit_2_with_a_one_line_error_and_no_file() {
    let dir = temp_dir();
    let out = dir.path().join("out.png");
    let o = out.to_str().unwrap();
    let truncated = dir.path().join("truncated.raw");
    std::fs::write(&truncated, vec![0u8; 1000]).unwrap();
    let bad_preset = dir.path().join("bad.toml");
    std::fs::write(&bad_preset, "version = 1\ndensity = -3.0\n").unwrap();
    let unknown_key = dir.path().join("unknown.toml");
    std::fs::write(&unknown_key, "version = 1\ndensty = 3.0\n").unwrap();

    assert_bad_input(&["render", "--volume", truncated.to_str().unwrap(), "--cpu", "--out", o], &out, "truncated.raw");
    assert_bad_input(&["render", "--volume", "/nonexistent/house64", "--cpu", "--out", o], &out, "/nonexistent/house64");
    assert_bad_input(&["render", "--volume", "builtin:castle", "--cpu", "--out", o], &out, "builtin:castle");
    // An --out in a folder that does not exist, or that is a folder, is the user's input too.
    let nowhere = dir.path().join("no-such-folder").join("o.png");
    assert_bad_input(&["render", "--volume", "builtin:house16", "--cpu", "--out", nowhere.to_str().unwrap()], &nowhere, "no-such-folder");
    let folder = dir.path().to_str().unwrap();
    assert_bad_input(&["render", "--volume", "builtin:house16", "--cpu", "--out", folder], &out, "is a folder");
    assert_bad_input(
        &["render", "--volume", "builtin:house16", "--preset", bad_preset.to_str().unwrap(), "--cpu", "--out", o],
        &out,
        "density",
    );
    assert_bad_input(
        &["render", "--volume", "builtin:house16", "--preset", unknown_key.to_str().unwrap(), "--cpu", "--out", o],
        &out,
        "densty",
    );
    assert_bad_input(&["render", "--volume", "builtin:house16", "--set", "steps=0", "--cpu", "--out", o], &out, "steps");
    assert_bad_input(&["render", "--volume", "builtin:house16", "--set", "gamma=nan", "--cpu", "--out", o], &out, "gamma");
    assert_bad_input(&["render", "--volume", "builtin:house16", "--stage", "sparkles", "--cpu", "--out", o], &out, "stage");
    assert_bad_input(&["render", "--volume", "builtin:house16", "--size", "0x10", "--cpu", "--out", o], &out, "--size");
    assert_bad_input(&["render", "--cpu", "--out", o], &out, "volume");
    // One line whatever a value, key or path holds.
    assert_bad_input(&["render", "--volume", "builtin:house16", "--set", "description=a\nb", "--cpu", "--out", o], &out, "a\\nb");
    let two_lines = dir.path().join("two\nlines.toml");
    assert_bad_input(
        &["render", "--volume", "builtin:house16", "--preset", two_lines.to_str().unwrap(), "--cpu", "--out", o],
        &out,
        "two\\nlines",
    );
    // Usage errors are one line too, and still exit 2.
    assert_bad_input(&["render", "--volume", "builtin:house16"], &out, "--out");
    assert_bad_input(&["render", "--bogus", "--out", o], &out, "--bogus");
    assert_bad_input(&["rendr", "--volume", "builtin:house16"], &out, "--volume");
    // Numbers TOML cannot hold are not bare words.
    assert_bad_input(&["render", "--volume", "builtin:house16", "--set", "density=1e400", "--cpu", "--out", o], &out, "1e400");
    // An upsampled volume meets the load limits before it is allocated
    // (2048^3 voxels would be 32 GiB).
    assert_bad_input(&["render", "--volume", "builtin:house128", "--upsample", "16", "--out", o], &out, "--upsample 16");
}

/// SPEC §8 from the command line: `--labels` and the cut keys render, and a
/// label volume of the wrong size or a bad cut key is bad input.
#[test]
fn labels_and_cut_keys_from_the_command_line() {
    let dir = temp_dir();
    let out = dir.path().join("out.png");
    let o = out.to_str().unwrap();
    let head = data_path("scalar/headsq/quarter.nhdr");
    let labels = data_path("scalar/headsq_labels.nii.gz");
    let other = data_path("scalar/HeadMRVolume.mhd");
    let (h, l, m) = (head.to_str().unwrap(), labels.to_str().unwrap(), other.to_str().unwrap());
    let ok = volwb(&[
        "render",
        "--volume",
        h,
        "--labels",
        l,
        "--size",
        "32x32",
        "--stage",
        "composite",
        "--set",
        "labels.hidden=[2]",
        "--set",
        "crop.min=[0.25, 0.2, 0.3]",
        "--set",
        "clip=[{normal = [1.0, 0.5, 0.0], offset = 0.1}]",
        "--set",
        "labels.colors=[[7, 1.0, 0.0, 0.0]]",
        "--cpu",
        "--out",
        o,
    ]);
    assert!(ok.status.success(), "{}", stderr(&ok));
    assert!(stderr(&ok).contains("labels.colors names label 7"), "{}", stderr(&ok));
    assert!(out.exists());
    std::fs::remove_file(&out).unwrap();
    assert_bad_input(
        &["render", "--volume", m, "--labels", l, "--cpu", "--out", o],
        &out,
        "headsq_labels.nii.gz: label volume dims [64, 64, 93]",
    );
    assert_bad_input(&["render", "--volume", h, "--set", "crop.max=[0.0, 1.0, 1.0]", "--cpu", "--out", o], &out, "crop.max");
    assert_bad_input(&["render", "--volume", h, "--set", "labels.hidden=[-2]", "--cpu", "--out", o], &out, "labels.hidden[0]");
    let seven = format!("clip=[{}]", ["{normal = [1, 0, 0]}"; 7].join(", "));
    assert_bad_input(&["render", "--volume", h, "--set", &seven, "--cpu", "--out", o], &out, "at most 6 planes");
    assert_bad_input(&["render", "--volume", h, "--labels", m, "--cpu", "--out", o], &out, "HeadMRVolume.mhd");
}

/// SPEC §8 time: `--frames A..B` writes one PNG per frame into a folder, the
/// frames differ, and `time` past the last frame warns.
#[test]
fn render_frames_of_a_4d_series() {
    let dir = temp_dir();
    let series = data_path("scalar/stent_pulse_4d.nii.gz");
    let s = series.to_str().unwrap();
    let out = dir.path().join("frames");
    let o = out.to_str().unwrap();
    let result = volwb(&["render", "--volume", s, "--frames", "1..3", "--size", "24x32", "--stage", "mip", "--cpu", "--out", o]);
    assert!(result.status.success(), "{}", stderr(&result));
    let images: Vec<_> = (1..=3).map(|k| image::open(out.join(format!("frame_{k:04}.png"))).unwrap().to_rgba8()).collect();
    assert!(!out.join("frame_0000.png").exists());
    assert!(images[0] != images[1] && images[1] != images[2], "the ball moves between frames");
    let one = dir.path().join("one.png");
    let warned = volwb(&["render", "--volume", s, "--set", "time=9", "--size", "8x8", "--cpu", "--out", one.to_str().unwrap()]);
    assert!(warned.status.success());
    assert!(
        stderr(&warned).contains("time = 9 is past the last frame") && stderr(&warned).contains("showing frame 3"),
        "{}",
        stderr(&warned)
    );
    let bad = dir.path().join("bad");
    assert_bad_input(&["render", "--volume", s, "--frames", "2..9", "--cpu", "--out", bad.to_str().unwrap()], &bad, "4 frames");
    assert_bad_input(&["render", "--volume", s, "--frames", "3..1", "--cpu", "--out", bad.to_str().unwrap()], &bad, "A <= B");
}

/// `--animation FILE.png` writes the frames of `--frames` as one looping APNG
/// whose frames are the PNGs, at `--fps`; anything else is refused first.
#[test]
fn render_frames_as_an_animated_png() {
    use image::AnimationDecoder;
    let dir = temp_dir();
    let series = data_path("scalar/stent_pulse_4d.nii.gz");
    let s = series.to_str().unwrap();
    let out = dir.path().join("frames");
    let anim = dir.path().join("pulse.png");
    let (o, a) = (out.to_str().unwrap(), anim.to_str().unwrap());
    let result = volwb(&[
        "render",
        "--volume",
        s,
        "--frames",
        "0..2",
        "--size",
        "24x16",
        "--stage",
        "mip",
        "--cpu",
        "--out",
        o,
        "--animation",
        a,
        "--fps",
        "5",
    ]);
    assert!(result.status.success(), "{}", stderr(&result));
    let decoder = image::codecs::png::PngDecoder::new(std::io::BufReader::new(std::fs::File::open(&anim).unwrap())).unwrap();
    assert!(decoder.is_apng().unwrap());
    let frames = decoder.apng().unwrap().into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), 3);
    for (k, frame) in frames.iter().enumerate() {
        let png = image::open(out.join(format!("frame_{k:04}.png"))).unwrap().to_rgba8();
        assert_eq!(frame.buffer(), &png, "frame {k}");
        assert_eq!(frame.delay().numer_denom_ms(), (200, 1), "5 fps");
    }
    let gif = dir.path().join("pulse.gif");
    assert_bad_input(
        &["render", "--volume", s, "--frames", "0..1", "--cpu", "--out", o, "--animation", gif.to_str().unwrap()],
        &gif,
        "animated PNG",
    );
    let nowhere = dir.path().join("missing/pulse.png");
    assert_bad_input(
        &["render", "--volume", s, "--frames", "0..1", "--cpu", "--out", o, "--animation", nowhere.to_str().unwrap()],
        &nowhere,
        "does not exist",
    );
}

#[test]
fn the_later_of_stage_and_set_stage_wins() {
    let dir = temp_dir();
    let render = |extra: &[&str]| {
        let out = dir.path().join("o.png");
        let mut args = vec!["render", "--cpu", "--volume", "builtin:house16", "--size", "16x16", "--out", out.to_str().unwrap()];
        args.extend(extra);
        let result = volwb(&args);
        assert!(result.status.success(), "{extra:?}: {}", stderr(&result));
        load_png(&out)
    };
    let (box_stage, texture) = (render(&["--stage", "box"]), render(&["--stage", "texture"]));
    assert_ne!(box_stage, texture);
    assert_eq!(render(&["--set", "stage=texture", "--stage", "box"]), box_stage);
    assert_eq!(render(&["--stage", "box", "--set", "stage=texture"]), texture);
    assert_eq!(render(&["--set", "steps=8", "--stage", "box", "--set", "steps=9"]), box_stage);
}

#[test]
fn warnings_name_what_the_frame_reads() {
    let dir = temp_dir();
    let out = dir.path().join("o.png");
    let warnings = |extra: &[&str]| {
        let mut args = vec!["render", "--cpu", "--volume", "builtin:house8", "--size", "8x8", "--out", out.to_str().unwrap()];
        args.extend(extra);
        let result = volwb(&args);
        assert!(result.status.success(), "{extra:?}: {}", stderr(&result));
        stderr(&result).lines().filter(|l| l.starts_with("warning:")).map(str::to_owned).collect::<Vec<_>>()
    };
    // house8 has 4 levels: shadow_mip = 4 is clamped only where it is read.
    assert_eq!(warnings(&["--stage", "shadows"]), ["warning: shadow_mip = 4 clamped to 3, the last mip level of builtin:house8"]);
    assert!(warnings(&["--stage", "composite"]).is_empty());
    assert!(warnings(&["--stage", "shadows", "--set", "shadow_mip_auto=true"]).is_empty());
    // Below the data every ray hits at once; above it none does.
    let below = warnings(&["--stage", "iso", "--set", "iso_value=-1"]);
    assert!(below.len() == 1 && below[0].contains("entry face"), "{below:?}");
    let above = warnings(&["--stage", "iso", "--set", "iso_value=2"]);
    assert!(above.len() == 1 && above[0].contains("no surface"), "{above:?}");
}

#[test]
fn bench_prints_spec_json_lines() {
    let out = volwb(&[
        "bench",
        "--volume",
        "builtin:house16",
        "--size",
        "32x24",
        "--frames",
        "2",
        "--warmup",
        "1",
        "--stages",
        "composite,shadows",
        "--steps-list",
        "8,16",
        "--modes",
        "naive,faithful",
        "--json",
        "--set",
        "shadow_mip=1",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let stdout = String::from_utf8(out.stdout).unwrap();
    let records: Vec<serde_json::Value> = stdout.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(records.len(), 8, "2 stages x 2 step counts x 2 modes");
    // Every line has the same keys in the same order (scripts read them).
    let bench_keys = [
        "density",
        "frames",
        "gpu_ms",
        "cpu_ms",
        "psnr_vs_naive_db",
        "identical_to_naive",
        "skipping",
        "macrocell_size",
        "light_volume_size",
        "early_termination",
        "jitter",
        "grid_build_ms",
        "light_build_gpu_ms",
        "light_build_wall_ms",
        "light_reach_build_ms",
        "upload_ms",
    ];
    for line in stdout.lines() {
        assert_eq!(keys_in_order(line), [&FRAME_KEYS[..], &bench_keys[..]].concat(), "{line}");
    }
    for r in &records {
        for key in [
            "adapter",
            "backend",
            "volume",
            "size",
            "stage",
            "mode",
            "steps",
            "shadow_steps",
            "shadow_mip",
            "frames",
            "gpu_ms",
            "cpu_ms",
            "psnr_vs_naive_db",
        ] {
            assert!(r.get(key).is_some(), "missing {key} in {r}");
        }
        assert_eq!(r["size"], serde_json::json!([32, 24]));
        assert_eq!(r["frames"], 2);
        assert!(r["cpu_ms"]["median"].as_f64().unwrap() > 0.0);
        if !r["gpu_ms"].is_null() {
            assert!(r["gpu_ms"]["p95"].as_f64().unwrap() >= r["gpu_ms"]["median"].as_f64().unwrap());
        }
        match r["mode"].as_str().unwrap() {
            "naive" => assert!(r["psnr_vs_naive_db"].is_null() && r["identical_to_naive"].is_null(), "{r}"),
            // Faithful skips only what cannot change the image: the same bytes.
            _ => {
                assert_eq!(r["identical_to_naive"], true, "faithful must equal naive bit for bit: {r}");
                assert_eq!(r["psnr_vs_naive_db"], 100.0, "{r}");
            }
        }
    }
}

#[test]
fn converge_prints_a_monotone_steps_sweep_as_json_lines() {
    let out = volwb(&[
        "converge",
        "--volume",
        "builtin:house64",
        "--size",
        "64x64",
        "--stage",
        "composite",
        "--param",
        "steps",
        "--values",
        "8,16,32,64,128,256",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let stdout = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<serde_json::Value> = stdout.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let values: Vec<u64> = rows.iter().map(|r| r["value"].as_u64().unwrap()).collect();
    assert_eq!(values, [8, 16, 32, 64, 128, 256], "one row per value, cheapest first");
    for r in &rows {
        for key in ["adapter", "backend", "psnr_db", "gpu_ms", "wall_ms", "shadow_steps", "shadow_mip"] {
            assert!(r.get(key).is_some(), "missing {key} in {r}");
        }
        assert_eq!(r["volume"], "builtin:house64");
        assert_eq!(r["size"], serde_json::json!([64, 64]));
        assert_eq!((r["stage"].as_str(), r["mode"].as_str(), r["param"].as_str()), (Some("composite"), Some("faithful"), Some("steps")));
        assert_eq!(r["steps"], r["value"], "steps is the value this row used");
        assert_eq!(
            (&r["reference_value"], &r["reference_steps"], &r["classification"]),
            (&serde_json::json!(256), &serde_json::Value::Null, &serde_json::json!("post"))
        );
        assert!(r["wall_ms"].as_f64().unwrap() > 0.0);
        assert!(r["gpu_ms"].is_null() || r["gpu_ms"].as_f64().unwrap() > 0.0, "{r}");
    }
    let converge_keys =
        ["param", "value", "classification", "reference_value", "reference_steps", "psnr_db", "gpu_ms", "wall_ms", "frames"];
    for line in stdout.lines() {
        assert_eq!(keys_in_order(line), [&FRAME_KEYS[..], &converge_keys[..]].concat(), "{line}");
    }
    let psnr: Vec<f64> = rows.iter().map(|r| r["psnr_db"].as_f64().unwrap()).collect();
    assert_eq!(psnr[5], 100.0, "the reference (256 steps) against itself");
    assert!(psnr[0] < psnr[2] && psnr[2] < psnr[4], "PSNR should rise with steps: {psnr:?}");
    for pair in psnr.windows(2) {
        assert!(pair[1] >= pair[0] - 1.0, "PSNR drops by more than 1 dB: {psnr:?}");
    }
}

/// Without `--param` the sweep is over steps, and `--help` says so.
#[test]
fn converge_sweeps_steps_by_default() {
    let out = volwb(&[
        "converge",
        "--volume",
        "builtin:house16",
        "--size",
        "16x16",
        "--stage",
        "composite",
        "--values",
        "8,16",
        "--frames",
        "1",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let stdout = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<serde_json::Value> = stdout.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(rows.len(), 2);
    assert!(rows.iter().all(|r| r["param"] == "steps" && r["steps"] == r["value"]), "{rows:?}");

    let help = volwb(&["converge", "--help"]);
    let text = String::from_utf8(help.stdout).unwrap();
    let param = text.lines().skip_while(|l| !l.contains("--param")).take(3).collect::<Vec<_>>().join(" ");
    assert!(param.contains("[default: steps]"), "--help names the default: {param}");
}

/// The table of `volwb bench`: the header and one row per case, columns as before.
#[test]
fn bench_prints_a_table() {
    let out = volwb(&[
        "bench",
        "--volume",
        "builtin:house16",
        "--size",
        "16x8",
        "--frames",
        "1",
        "--warmup",
        "0",
        "--stages",
        "composite",
        "--modes",
        "naive,faithful",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let stdout = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 4, "{stdout}");
    assert!(lines[0].starts_with("adapter: ") && lines[0].contains("   volume: builtin:house16   upload "), "{}", lines[0]);
    assert_eq!(
        lines[1],
        "size          stage mode       skip     cell light  steps   S/M   gpu med   gpu p95  wall med  light ms  reach ms    psnr dB"
    );
    assert!(lines[2].starts_with("16x8      composite naive      -           -     -     64  16/"), "{}", lines[2]);
    assert!(lines[3].starts_with("16x8      composite faithful   range       4     -     64  16/"), "{}", lines[3]);
    assert!(lines[2].ends_with("          -") && lines[3].ends_with("  identical"), "{stdout}");
}

#[test]
fn converge_bad_input_exits_2_naming_the_key() {
    let dir = temp_dir();
    let none = dir.path().join("none");
    let base = ["converge", "--volume", "builtin:house16", "--size", "16x16"];
    let with = |extra: &[&'static str]| [&base[..], extra].concat();
    assert_bad_input(&with(&["--stage", "composite", "--param", "shadow_steps"]), &none, "shadow_steps");
    assert_bad_input(&with(&["--param", "steps", "--values", "0"]), &none, "steps");
    assert_bad_input(&with(&["--param", "steps", "--values", "8,x"]), &none, "--values");
    assert_bad_input(&with(&["--param", "density"]), &none, "--param");
    assert_bad_input(&with(&["--param", "shadow_mip", "--values", "16"]), &none, "shadow_mip");
    assert_bad_input(&with(&["--param", "steps", "--frames", "0"]), &none, "--frames");
}

/// The library call the workbench makes: progress counts every render, and a
/// `false` from it cancels.
#[test]
fn run_sweep_reports_progress_and_cancels() {
    use volwb::bench::converge::{SweepError, SweepParam, run_sweep};
    use volwb::params::{RenderParams, Stage};

    let volume = volwb::volume::load::load("builtin:house16").unwrap();
    let mips = volwb::volume::mips::MipChain::build(&volume);
    let mut gpu = common::gpu();
    gpu.set_volume(&volume, &mips).unwrap();
    let base = RenderParams { stage: Stage::Shadows, ..RenderParams::default() };

    let mut calls = Vec::new();
    let sweep = run_sweep(&mut gpu, &base, 16, 16, SweepParam::ShadowMip, &[0, 2, 9], 2, &mut |done, total| {
        calls.push((done, total));
        true
    })
    .unwrap();
    // house16 has 5 levels: 9 is clamped to 4; cheapest (coarsest) first.
    assert_eq!(sweep.points.iter().map(|p| p.value).collect::<Vec<_>>(), [4, 2, 0]);
    assert_eq!(sweep.reference, volwb::bench::converge::SweepReference::Value(0));
    assert_eq!(sweep.points[2].psnr_db, 100.0);
    assert!(sweep.points[0].psnr_db < sweep.points[1].psnr_db, "{:?}", sweep.points);
    let total = 1 + 3 * (1 + 2);
    assert_eq!(calls, (0..=total).map(|done| (done, total)).collect::<Vec<_>>());

    let mut renders = 0;
    let cancelled = run_sweep(&mut gpu, &base, 16, 16, SweepParam::Steps, &[8, 16], 1, &mut |done, _| {
        renders = done;
        done < 2
    });
    assert!(matches!(cancelled, Err(SweepError::Cancelled)), "{cancelled:?}");
    assert_eq!(renders, 2, "stops at the first false");

    let composite = RenderParams { stage: Stage::Composite, ..base };
    let mut called = false;
    let err = run_sweep(&mut gpu, &composite, 16, 16, SweepParam::ShadowSteps, &[], 1, &mut |_, _| {
        called = true;
        true
    });
    assert!(matches!(err, Err(SweepError::NotApplicable { param: "shadow_steps", stage: "composite", .. })), "{err:?}");
    assert!(!called, "checked before any render");
}

#[test]
fn bench_varies_any_preset_key_through_the_registry() {
    let out = volwb(&[
        "bench",
        "--volume",
        "builtin:house16",
        "--size",
        "16x16",
        "--frames",
        "1",
        "--warmup",
        "0",
        "--vary",
        "density=2,32",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 2);
    for (line, density) in lines.iter().zip([2.0, 32.0]) {
        assert_eq!(line["density"], density);
        assert_eq!(line["varied"][0], format!("density={density}"));
    }
    // A value the row refuses is the --set error, naming the key; a malformed axis names --vary.
    let bad = volwb(&["bench", "--volume", "builtin:house16", "--vary", "density=-3"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("density") && stderr(&bad).lines().count() == 1, "{}", stderr(&bad));
    let malformed = volwb(&["bench", "--volume", "builtin:house16", "--vary", "density"]);
    assert_eq!(malformed.status.code(), Some(2));
    assert!(stderr(&malformed).contains("--vary"), "{}", stderr(&malformed));
}
