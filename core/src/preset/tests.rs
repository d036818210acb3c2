//! The preset reader, writer and `--set` against SPEC §4-§5 and the project's rules.

use super::*;
use crate::cut::{ClipPlane, Crop, Labels};
use crate::params::{Accel, Classification, Lighting, Lod, Mode, Skipping, Stage};

fn err(text: &str) -> String {
    let e = from_toml_str(text, Some(Path::new("presets/test.toml"))).expect_err(text);
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "multi-line message: {msg}");
    assert!(msg.starts_with("presets/test.toml"), "no file in: {msg}");
    msg
}

fn assert_contains(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "{msg:?} does not contain {p:?}");
    }
}

fn params(text: &str) -> RenderParams {
    from_toml_str(text, None).unwrap_or_else(|e| panic!("{text}: {e}"))
}

#[test]
fn empty_file_gives_defaults() {
    assert_eq!(params(""), RenderParams::default());
    assert_eq!(params("version = 1\n"), RenderParams::default());
    assert_eq!(params("[camera]\n"), RenderParams::default());
}

#[test]
fn spec_example_gives_defaults() {
    let text = r#"
version = 1
stage = "shadows"        # box | texture | average | composite | shadows
density = 16.0           # C, >= 0
steps = 64               # N, 1..=4096
shadow_steps = 16        # S, 1..=1024
shadow_mip = 4           # M, 0..=levels-1 (clamped to the last level, with a warning)
light_dir = [0.70710677, 0.70710677, 0.0]   # towards the light, any non-zero length
gamma = 2.2              # > 0
background = [0.8, 0.8, 1.0]
# volume = "house64"

[camera]
yaw_deg = 0.0
pitch_deg = 0.0
distance = 3.0           # > 0
fov_y_deg = 90.0         # (0, 180)
target = [0.0, 0.0, 0.0]
"#;
    assert_eq!(params(text), RenderParams::default());
}

#[test]
fn values_are_read() {
    let p = params(
        "stage = \"box\"\nmode = \"naive\"\ndensity = 3.5\nsteps = 4096\nshadow_steps = 1\nshadow_mip = 0\n\
         light_dir = [0, -1, 0]\ngamma = 1\nbackground = [0, 0.5, 1]\nvolume = \"builtin:house64\"\n\
         description = \"hi\"\n[camera]\nyaw_deg = -30\npitch_deg = 120\ndistance = 0.5\nfov_y_deg = 179.5\ntarget = [1, 2.5, -3]\n",
    );
    assert_eq!(p.stage, Stage::Box);
    assert_eq!(p.mode, Mode::Naive);
    assert_eq!(p.density, 3.5);
    assert_eq!((p.steps, p.shadow_steps, p.shadow_mip), (4096, 1, 0));
    assert_eq!(p.light_dir, Vec3::new(0.0, -1.0, 0.0));
    assert_eq!(p.gamma, 1.0);
    assert_eq!(p.background, Vec3::new(0.0, 0.5, 1.0));
    assert_eq!(p.volume.as_deref(), Some("builtin:house64"));
    assert_eq!(p.description.as_deref(), Some("hi"));
    assert_eq!(p.camera.yaw_deg, -30.0);
    assert_eq!(p.camera.pitch_deg, 120.0, "pitch is clamped where used, not here");
    assert_eq!(p.camera.distance, 0.5);
    assert_eq!(p.camera.fov_y_deg, 179.5);
    assert_eq!(p.camera.target, Vec3::new(1.0, 2.5, -3.0));
}

#[test]
fn all_stage_and_mode_names() {
    for s in Stage::ALL {
        assert_eq!(params(&format!("stage = \"{}\"", s.name())).stage, s);
    }
    for m in Mode::ALL {
        assert_eq!(params(&format!("mode = \"{}\"", m.name())).mode, m);
    }
    let msg = err("stage = \"shadow\"");
    assert_contains(&msg, &["stage", "\"shadow\"", "box | texture | average | composite | shadows"]);
    let msg = err("stage = 5");
    assert_contains(&msg, &["stage", "wrong type", "box | texture | average | composite | shadows", "integer 5"]);
    let msg = err("mode = \"quick\"");
    assert_contains(&msg, &["mode", "naive | faithful | fast"]);
}

#[test]
fn ints_for_floats_but_not_floats_for_ints() {
    assert_eq!(params("density = 16").density, 16.0);
    assert_eq!(params("gamma = 2").gamma, 2.0);
    assert_eq!(params("[camera]\ndistance = 4").camera.distance, 4.0);
    let msg = err("steps = 64.0");
    assert_contains(&msg, &["steps", "wrong type", "integer in 1..=4096", "float 64.0"]);
    let msg = err("shadow_steps = 1e1");
    assert_contains(&msg, &["shadow_steps", "integer in 1..=1024"]);
    let msg = err("shadow_mip = \"4\"");
    assert_contains(&msg, &["shadow_mip", "integer in 0..=15", "string \"4\""]);
    let msg = err("density = \"16\"");
    assert_contains(&msg, &["density", "wrong type", "a number"]);
    let msg = err("density = true");
    assert_contains(&msg, &["density", "boolean true"]);
}

#[test]
fn out_of_range_messages() {
    let cases: &[(&str, &[&str])] = &[
        ("density = -1", &["density = -1 is out of range: allowed >= 0"]),
        ("density = -0.5", &["density = -0.5", ">= 0"]),
        ("density = 2e6", &["density", "<= 1e6"]),
        ("steps = 0", &["steps = 0 is out of range: allowed 1..=4096"]),
        ("steps = 4097", &["steps = 4097", "1..=4096"]),
        ("steps = -3", &["steps = -3", "1..=4096"]),
        ("steps = 99999999999", &["steps = 99999999999", "1..=4096"]),
        ("shadow_steps = 0", &["shadow_steps = 0", "1..=1024"]),
        ("shadow_steps = 1025", &["shadow_steps = 1025", "1..=1024"]),
        ("shadow_mip = -1", &["shadow_mip = -1", "0..=15"]),
        ("shadow_mip = 16", &["shadow_mip = 16", "0..=15"]),
        ("gamma = 0", &["gamma = 0", "> 0"]),
        ("gamma = -2.2", &["gamma = -2.2", "> 0"]),
        ("gamma = 1e-40", &["gamma", "> 0"]),
        ("gamma = 101", &["gamma = 101", "<= 100"]),
        ("light_dir = [0, 0, 0]", &["light_dir = [0, 0, 0]", "non-zero length"]),
        ("light_dir = [1e-50, 0, 0]", &["light_dir", "non-zero length", "rounds to 0"]),
        ("gamma = 1e-300", &["gamma", "> 0", "rounds to 0"]),
        ("background = [1.5, 0, 0]", &["background = [1.5, 0, 0]", "[0, 1]"]),
        ("background = [0, -0.1, 0]", &["background", "[0, 1]"]),
        ("volume = \"\"", &["volume", "non-empty"]),
        ("description = \"two\\nlines\"", &["description", "\"two\\nlines\"", "single line"]),
        ("[camera]\ndistance = 0", &["camera.distance = 0 is out of range: allowed > 0"]),
        ("[camera]\ndistance = -3", &["camera.distance = -3", "> 0"]),
        ("[camera]\nfov_y_deg = 180", &["camera.fov_y_deg = 180", "(0, 180)"]),
        ("[camera]\nfov_y_deg = 0.0", &["camera.fov_y_deg = 0.0", "(0, 180)"]),
        ("[transfer]\nrange = [3, 3]", &["transfer.range = [3, 3]", "lo < hi (data values"]),
        ("[transfer]\nrange = [300000000, 300000001]", &["transfer.range = [300000000, 300000001]", "lo < hi as 32-bit floats"]),
    ];
    for (text, parts) in cases {
        let msg = err(text);
        assert_contains(&msg, parts);
        assert!(msg.contains("out of range"), "{msg}");
    }
}

#[test]
fn boundaries_are_accepted() {
    params("density = 0\nsteps = 1\nshadow_steps = 1024\nshadow_mip = 15\ngamma = 100\nbackground = [0, 1, 1]");
    params("density = 1e6\nsteps = 4096\nshadow_mip = 0\ngamma = 0.001\nlight_dir = [1e-20, 0, 0]");
    params("[camera]\nfov_y_deg = 0.001\npitch_deg = -1000\nyaw_deg = 7200\ndistance = 1e-3");
    // Their squared lengths leave the f32 range; they normalize in f64.
    for text in ["light_dir = [1e-30, 0, 0]", "light_dir = [1e20, 1e20, 0]", "light_dir = [3e38, -3e38, 1e-44]"] {
        let p = params(text);
        let unit = p.unit_light_dir();
        assert!(unit.is_finite() && (unit.length() - 1.0).abs() < 1e-6, "{text}: {unit}");
    }
}

#[test]
fn wrong_shapes() {
    let msg = err("light_dir = [1, 0]");
    assert_contains(&msg, &["light_dir", "array of 3 numbers", "[1, 0]"]);
    let msg = err("light_dir = [1, 0, 0, 0]");
    assert_contains(&msg, &["light_dir", "array of 3 numbers"]);
    let msg = err("light_dir = [1, \"a\", 0]");
    assert_contains(&msg, &["light_dir", "array of 3 numbers"]);
    let msg = err("background = 0.5");
    assert_contains(&msg, &["background", "array of 3 numbers", "[0, 1]", "float 0.5"]);
    let msg = err("camera = 3");
    assert_contains(&msg, &["camera", "a table"]);
    let msg = err("[[camera]]\ndistance = 3");
    assert_contains(&msg, &["camera", "a table"]);
    let msg = err("[camera]\ntarget = 0");
    assert_contains(&msg, &["camera.target", "array of 3 numbers"]);
    let msg = err("volume = 64");
    assert_contains(&msg, &["volume", "a string"]);
    let msg = err("description = [\"a\"]");
    assert_contains(&msg, &["description", "a string"]);
}

#[test]
fn nan_and_inf_are_rejected() {
    let cases: &[(&str, &str)] = &[
        ("density = nan", "density = nan"),
        ("density = inf", "density = inf"),
        ("density = 1e39", "density = 1e39"),
        ("gamma = -inf", "gamma = -inf"),
        ("light_dir = [nan, 1, 0]", "light_dir = [nan, 1, 0]"),
        ("background = [0, inf, 0]", "background = [0, inf, 0]"),
        ("[camera]\nyaw_deg = nan", "camera.yaw_deg = nan"),
        ("[camera]\npitch_deg = +inf", "camera.pitch_deg = inf"),
        ("[camera]\ndistance = inf", "camera.distance = inf"),
        ("[camera]\ntarget = [0, 0, -nan]", "camera.target"),
    ];
    for (text, part) in cases {
        let e = from_toml_str(text, Some(Path::new("x.toml"))).expect_err(text);
        assert!(matches!(e, PresetError::NotFinite { .. }), "{text}: {e:?}");
        assert_contains(&e.to_string(), &["x.toml: ", part, "not a finite number"]);
    }
}

#[test]
fn unknown_keys() {
    let msg = err("densty = 3");
    assert_contains(&msg, &["unknown key densty", "density", "camera"]);
    let msg = err("[camera]\nroll_deg = 3");
    assert_contains(&msg, &["unknown key camera.roll_deg", "camera.yaw_deg", "camera.target"]);
    let msg = err("[light]\ndir = [0, 1, 0]");
    assert_contains(&msg, &["unknown key light"]);
    let e = from_toml_str("[camera]\nroll_deg = 3", None).unwrap_err();
    assert_eq!(e.key(), Some("camera.roll_deg"));
    assert_eq!(e.path(), None);
}

#[test]
fn versions() {
    assert_eq!(params("version = 1"), RenderParams::default());
    let msg = err("version = 2");
    assert_contains(&msg, &["version = 2", "allowed 1"]);
    let msg = err("version = 0");
    assert_contains(&msg, &["version = 0", "allowed 1"]);
    let msg = err("version = 1.0");
    assert_contains(&msg, &["version", "the integer 1"]);
    let msg = err("version = \"1\"");
    assert_contains(&msg, &["version", "the integer 1"]);
}

#[test]
fn toml_syntax_errors_are_one_line_with_position() {
    let msg = err("steps = 64\ndensity = = 3\n");
    assert_contains(&msg, &["presets/test.toml: invalid TOML at line 2"]);
    let msg = err("steps = 64\nsteps = 65\n");
    assert_contains(&msg, &["invalid TOML", "line 2"]);
    let msg = err("stage = \"unterminated\n");
    assert_contains(&msg, &["invalid TOML"]);
}

#[test]
fn io_error_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("missing.toml");
    let e = load(&path).unwrap_err();
    assert!(matches!(e, PresetError::Io { .. }));
    let msg = e.to_string();
    assert_contains(&msg, &["missing.toml", "cannot read"]);
    assert!(!msg.contains('\n'));
}

fn weird() -> RenderParams {
    RenderParams {
        stage: Stage::Average,
        mode: Mode::Fast,
        density: 1e-7,
        steps: 4096,
        shadow_steps: 1,
        shadow_mip: 15,
        shadow_mip_auto: true,
        light_dir: Vec3::new(-0.0, 123456.78, 1e-30),
        gamma: 0.1 + 0.2,
        background: Vec3::new(1.0 / 3.0, 0.0, 1.0),
        camera: Camera {
            yaw_deg: -0.0,
            pitch_deg: 89.99999,
            distance: f32::MAX,
            fov_y_deg: 179.99998,
            target: Vec3::new(f32::MIN_POSITIVE, -1.0e-45, 16777216.0),
        },
        volume: Some("dir with spaces/\"q\" \\ é\t.raw".into()),
        description: Some("a \"quoted\" one-liner \\ with # and ' and unicode ✓".into()),
        accel: Accel {
            jitter: true,
            jitter_seed: u32::MAX,
            early_termination: true,
            termination_threshold: 0.999_999,
            skipping: Skipping::Cells,
            macrocell_size: 16,
            light_volume_size: 512,
            jitter_frame: 0,
        },
        shading: true,
        iso_value: Some(-1.0e-38),
        lighting: Lighting { ambient: 0.0, diffuse: 1000.0, specular: 1.0 / 3.0, shininess: 1.0 },
        transfer: Transfer {
            range: Some([-3071.5, 1e9]),
            opacity: vec![[0.0, 1.0], [1.0 / 3.0, 0.0], [0.33333337, 1e-7], [1.0, 0.5]],
            color: vec![[0.1, 0.2, 0.3, 0.4]],
            gradient_opacity: Some(vec![[0.0, 0.0], [0.05, 0.3], [1.0, 1.0]]),
        },
        time: 7,
        label_volume: Some("seg \"1\".nii.gz".into()),
        crop: Crop { min: Vec3::new(0.1, 0.0, 1.0 / 3.0), max: Vec3::new(0.9, 1e-7, 1.0) },
        clip: vec![
            ClipPlane { normal: Vec3::new(1.0, 0.5, -0.0), offset: 0.1 },
            ClipPlane { normal: Vec3::new(0.0, 0.0, -1e-30), offset: -1e9 },
        ],
        labels: Labels {
            mix: 0.7,
            only: true,
            hidden: vec![2, 65535],
            colors: vec![(3, [1.0, 0.2, 0.6])],
            opacity: vec![(12, 0.3), (1, 0.0)],
            names: vec![(1, "liver \"left\"".into())],
        },
        classification: Classification::Preintegrated,
        accumulate: 1024,
        lod: Lod::Auto,
        gpu_budget_mb: 1 << 30,
        ram_budget_mb: 16,
    }
}

#[test]
fn cut_keys() {
    let p = params(
        "time = 2\nlabel_volume = \"seg.nii.gz\"\n[crop]\nmin = [0.25, 0.2, 0.3]\n[[clip]]\nnormal = [1.0, 0.5, 0.0]\noffset = 0.1\n[labels]\nhidden = [2]\ncolors = [[3, 1.0, 0.2, 0.6]]\n",
    );
    assert_eq!((p.time, p.label_volume.as_deref()), (2, Some("seg.nii.gz")));
    assert_eq!((p.crop.min, p.crop.max), (Vec3::new(0.25, 0.2, 0.3), Vec3::ONE));
    assert_eq!(p.clip, vec![ClipPlane { normal: Vec3::new(1.0, 0.5, 0.0), offset: 0.1 }]);
    assert_eq!((p.labels.hidden.clone(), p.labels.colors.clone(), p.labels.mix), (vec![2], vec![(3, [1.0, 0.2, 0.6])], 1.0));
    assert_contains(&err("[crop]\nmin = [0.5, 0.0, 0.0]\nmax = [0.5, 1.0, 1.0]"), &["crop.max", "min < max"]);
    assert_contains(&err("[crop]\nmin = [-0.5, 0.0, 0.0]"), &["crop.min", "[0, 1]"]);
    assert_contains(&err("[[clip]]\nnormal = [0.0, 0.0, 0.0]"), &["clip[0].normal", "non-zero"]);
    assert_contains(&err("[[clip]]\noffset = 1.0"), &["clip[0].normal", "required"]);
    assert_contains(&err("[[clip]]\nnormal = [1, 0, 0]\nfoo = 1"), &["clip[0].foo"]);
    let seven = "[[clip]]\nnormal = [1, 0, 0]\n".repeat(7);
    assert_contains(&err(&seven), &["clip", "at most 6 planes"]);
    assert_contains(&err("[labels]\nhidden = [0]"), &["labels.hidden[0]", "1..="]);
    assert_contains(&err("[labels]\nhidden = [-1]"), &["labels.hidden[0]"]);
    assert_contains(&err("[labels]\nhidden = [1.5]"), &["labels.hidden[0]", "integer"]);
    assert_contains(&err("[labels]\ncolors = [[3, 1.0, 2.0, 0.0]]"), &["labels.colors[0]", "[0, 1]"]);
    assert_contains(&err("[labels]\nopacity = [[3, 0.5], [3, 0.2]]"), &["labels.opacity[1]", "once"]);
    assert_contains(&err("[labels]\nmix = 2"), &["labels.mix", "[0, 1]"]);
    assert_contains(&err("[transfer]\ngradient_opacity = [[0.5, 0.0], [0.2, 1.0]]"), &["transfer.gradient_opacity[1]"]);
    assert_contains(&err("time = -1"), &["time"]);
}

#[test]
fn cut_keys_can_be_set() {
    let mut p = RenderParams::default();
    apply_set(&mut p, "crop.min=[0.25, 0.2, 0.3]").unwrap();
    assert_eq!(p.crop.min, Vec3::new(0.25, 0.2, 0.3));
    apply_set(&mut p, "labels.hidden=[2]").unwrap();
    assert_eq!(p.labels.hidden, vec![2]);
    apply_set(&mut p, "clip=[{normal = [1.0, 0.5, 0.0], offset = 0.1}]").unwrap();
    assert_eq!(p.clip, vec![ClipPlane { normal: Vec3::new(1.0, 0.5, 0.0), offset: 0.1 }]);
    apply_set(&mut p, "time=3").unwrap();
    assert_eq!(p.time, 3);
    let before = p.clone();
    assert!(apply_set(&mut p, "crop.max=[0.1, 1, 1]").unwrap_err().to_string().contains("crop.max"));
    assert_eq!(p, before);
}

#[test]
fn project_keys() {
    let p = params(
        "jitter = true\nskipping = \"cells\"\nmacrocell_size = 4\nlight_volume_size = 128\nearly_termination = true\ntermination_threshold = 0.95\n",
    );
    assert!(p.accel.jitter && p.accel.early_termination);
    assert_eq!((p.accel.skipping, p.accel.macrocell_size, p.accel.light_volume_size), (Skipping::Cells, 4, 128));
    assert_eq!(p.accel.termination_threshold, 0.95);
    assert_contains(&err("macrocell_size = 5"), &["macrocell_size", "one of 4, 8, 16, 32"]);
    assert_contains(&err("skipping = \"fast\""), &["skipping", "off | range | cells | both"]);
    assert_contains(&err("termination_threshold = 0.0"), &["termination_threshold", "(0, 1]"]);
    assert_contains(&err("jitter = 1"), &["jitter", "boolean"]);
    assert_contains(&err("light_volume_size = 4"), &["light_volume_size", "8..=512"]);
    // Defaults are not written, so SPEC-only presets stay SPEC-only.
    assert!(!to_toml_string(&RenderParams::default()).contains("jitter"));
    let mut q = RenderParams::default();
    apply_set(&mut q, "skipping=both").unwrap();
    assert_eq!(q.accel.skipping, Skipping::Both);
    // Setting the shadow mip turns its auto switch off, as the workbench's slider does.
    let mut auto = RenderParams { shadow_mip_auto: true, ..RenderParams::default() };
    apply_set(&mut auto, "shadow_mip=1").unwrap();
    assert_eq!((auto.shadow_mip, auto.shadow_mip_auto), (1, false));
    apply_set(&mut auto, "shadow_mip_auto=true").unwrap();
    assert!(auto.shadow_mip_auto);
    // A number TOML cannot hold is not taken as a bare word.
    let err = apply_set(&mut auto, "steps=99999999999999999999").unwrap_err().to_string();
    assert!(err.contains("beyond the numbers TOML holds"), "{err}");
}

fn assert_bits_eq(a: &RenderParams, b: &RenderParams) {
    assert_eq!(a, b);
    let bits = |p: &RenderParams| {
        let c = &p.camera;
        let mut v = vec![p.density, p.gamma, c.yaw_deg, c.pitch_deg, c.distance, c.fov_y_deg];
        v.extend(p.light_dir.to_array());
        v.extend(p.background.to_array());
        v.extend(c.target.to_array());
        v.into_iter().map(f32::to_bits).collect::<Vec<_>>()
    };
    assert_eq!(bits(a), bits(b));
}

#[test]
fn round_trip_defaults_and_weird() {
    let d = RenderParams::default();
    let text = to_toml_string(&d);
    assert_bits_eq(&params(&text), &d);
    assert!(text.contains("light_dir = [0.70710677, 0.70710677, 0.0]"), "{text}");
    assert!(text.contains("density = 16.0\n"), "{text}");
    assert!(text.contains("gamma = 2.2\n"), "{text}");
    assert!(!text.contains("volume") && !text.contains("description"));
    assert!(text.trim_end().ends_with("target = [0.0, 0.0, 0.0]"));

    let w = weird();
    let text = to_toml_string(&w);
    assert_bits_eq(&params(&text), &w);
    assert!(text.contains("density = 1e-7\n"), "{text}");
    assert!(text.contains("yaw_deg = -0.0\n"), "{text}");
    assert!(text.contains("123456.78"), "{text}");
}

#[test]
fn written_keys_are_in_spec_order() {
    let text = to_toml_string(&weird());
    let keys: Vec<&str> = text.lines().filter_map(|l| l.split_once(" = ").map(|(k, _)| k)).collect();
    let tables = ["transfer", "lighting", "crop", "clip", "labels", "camera"];
    let mut expected: Vec<&str> = KEYS.iter().copied().filter(|k| !tables.contains(k)).collect();
    expected.extend(TRANSFER_KEYS);
    expected.extend(LIGHTING_KEYS);
    expected.extend(cut::CROP_KEYS);
    expected.extend(cut::CLIP_KEYS.repeat(2));
    expected.extend(cut::LABELS_KEYS);
    expected.extend(CAMERA_KEYS);
    assert_eq!(keys, expected);
    assert!(text.contains("\n[transfer]\n") && text.contains("\n[lighting]\n") && text.contains("\n[camera]\n"));
}

#[test]
fn f32_round_trip_sampled() {
    // Spread over all bit patterns; the TOML reader parses as f64, then
    // narrows. An exhaustive offline run over all 2^32 patterns found only
    // +-7.038531e-26 where the shortest f32 decimal fails through f64; those
    // take the exact-f64 fallback of fmt_f32 (checked below).
    let mut bits: u32 = 0x9E37_79B9;
    for i in 0..200_000u32 {
        bits = bits.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        let b = if i % 2 == 0 { bits } else { i.wrapping_mul(21_475) };
        let x = f32::from_bits(b);
        if !x.is_finite() {
            continue;
        }
        let s = fmt_f32(x);
        let t: Table = format!("x = {s}").parse().unwrap();
        let y = t["x"].as_float().unwrap() as f32;
        assert_eq!(y.to_bits(), x.to_bits(), "{x:?} written as {s}");
    }
    for x in [7.038531e-26f32, 0.0, -0.0, 1.0, 16.0, 1e16, 9.999999e15, 1e-4, 9.9999e-5, f32::MAX, f32::MIN, f32::EPSILON, 1e-45] {
        let s = fmt_f32(x);
        let t: Table = format!("x = {s}").parse().unwrap();
        assert!(t["x"].is_float(), "{s}");
        assert_eq!((t["x"].as_float().unwrap() as f32).to_bits(), x.to_bits(), "{s}");
    }
}

#[test]
fn save_is_atomic_and_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.toml");
    let w = weird();
    save(&path, &w).unwrap();
    assert_bits_eq(&load(&path).unwrap(), &w);
    save(&path, &RenderParams::default()).unwrap();
    assert_eq!(load(&path).unwrap(), RenderParams::default());
    // Only the preset is left in the directory: no temporary files.
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, vec![std::ffi::OsString::from("p.toml")]);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o644);
    }
    // A directory that does not exist: an error naming the file, nothing written.
    let bad = dir.path().join("no/such/dir/p.toml");
    let e = save(&bad, &w).unwrap_err();
    assert_contains(&e.to_string(), &["p.toml", "cannot write"]);
    assert!(!bad.exists());
}

#[test]
fn apply_set_cases() {
    let mut p = RenderParams::default();
    apply_set(&mut p, "camera.yaw_deg=30").unwrap();
    assert_eq!(p.camera.yaw_deg, 30.0);
    apply_set(&mut p, "stage=box").unwrap();
    assert_eq!(p.stage, Stage::Box);
    apply_set(&mut p, "stage=\"texture\"").unwrap();
    assert_eq!(p.stage, Stage::Texture);
    apply_set(&mut p, "light_dir=[0, 1, 0]").unwrap();
    assert_eq!(p.light_dir, Vec3::Y);
    apply_set(&mut p, " background = [1,1,1] ").unwrap();
    assert_eq!(p.background, Vec3::ONE);
    apply_set(&mut p, "steps=128").unwrap();
    assert_eq!(p.steps, 128);
    apply_set(&mut p, "density=2.5").unwrap();
    assert_eq!(p.density, 2.5);
    apply_set(&mut p, "mode=naive").unwrap();
    assert_eq!(p.mode, Mode::Naive);
    apply_set(&mut p, "volume=builtin:house256").unwrap();
    assert_eq!(p.volume.as_deref(), Some("builtin:house256"));
    apply_set(&mut p, "volume=64").unwrap();
    assert_eq!(p.volume.as_deref(), Some("64"));
    apply_set(&mut p, "description=2 lights, one = sun").unwrap();
    assert_eq!(p.description.as_deref(), Some("2 lights, one = sun"));
    apply_set(&mut p, "camera.target=[0, 0.5, 0]").unwrap();
    assert_eq!(p.camera.target, Vec3::new(0.0, 0.5, 0.0));
    apply_set(&mut p, "camera={distance = 2}").unwrap();
    assert_eq!(p.camera, Camera { distance: 2.0, ..Camera::default() });
    apply_set(&mut p, "version=1").unwrap();
    // Other values untouched by all of this.
    assert_eq!(p.shadow_steps, 16);
    assert_eq!(p.gamma, 2.2);
}

#[test]
fn apply_set_errors_leave_params_unchanged() {
    let mut p = weird();
    let before = p.clone();
    let cases: &[(&str, &[&str])] = &[
        ("steps", &["--set steps", "key=value"]),
        ("=3", &["empty"]),
        ("camera..yaw_deg=3", &["empty part"]),
        ("stage=shadow", &["stage = \"shadow\"", "box | texture"]),
        ("steps=64.0", &["steps", "integer in 1..=4096"]),
        ("steps=0", &["steps = 0", "1..=4096"]),
        ("density=-1", &["density = -1", ">= 0"]),
        ("density=nan", &["density = nan", "not a finite"]),
        ("camera.distance=0", &["camera.distance = 0", "> 0"]),
        ("camera.fov_y_deg=inf", &["camera.fov_y_deg"]),
        ("camera.roll=1", &["unknown key camera.roll", "camera.yaw_deg"]),
        ("foo=1", &["unknown key foo", "density"]),
        ("foo.bar=1", &["unknown key foo.bar"]),
        ("steps.x=1", &["unknown key steps.x", "no sub-keys"]),
        ("camera.target.x=1", &["unknown key camera.target.x"]),
        ("light_dir=[0, 1", &["light_dir", "array of 3 numbers"]),
        ("light_dir=[0,0,0]", &["light_dir", "non-zero"]),
        ("version=2", &["version = 2"]),
        ("camera=3", &["camera", "table"]),
        ("camera={fov = 3}", &["unknown key camera.fov"]),
        ("description=", &[]),
    ];
    for (a, parts) in cases {
        match apply_set(&mut p, a) {
            Ok(()) => {
                // Only `description=` (an empty one-liner) is fine.
                assert_eq!(*a, "description=");
                p = before.clone();
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(!msg.contains('\n'), "{msg}");
                assert_contains(&msg, parts);
                assert_bits_eq(&p, &before);
            }
        }
    }
    // `volume=` is an empty volume: an error.
    assert!(apply_set(&mut p, "volume=").is_err());
    assert_bits_eq(&p, &before);
}

#[test]
fn apply_set_keeps_exact_values() {
    let mut p = weird();
    apply_set(&mut p, "steps=7").unwrap();
    let mut w = weird();
    w.steps = 7;
    assert_bits_eq(&p, &w);
}

fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn project_presets_parse_and_are_canonical() {
    let dir = crate::repo_path("presets");
    let files = toml_files(&dir);
    assert!(files.len() >= 6, "{files:?}");
    for f in &files {
        let p = load(f).unwrap_or_else(|e| panic!("{e}"));
        // Written as to_toml_string writes them, after a comment header.
        let text = std::fs::read_to_string(f).unwrap();
        let body: String = text.lines().skip_while(|l| l.starts_with('#')).map(|l| format!("{l}\n")).collect();
        assert_eq!(body, to_toml_string(&p), "{} is not in canonical form", f.display());
    }
    assert_eq!(load(&dir.join("default.toml")).unwrap(), RenderParams::default());
    for s in Stage::ALL {
        let p = load(&dir.join(format!("{}-{}.toml", s.number(), s.name()))).unwrap();
        assert_eq!(p.stage, s);
        let desc = p.description.as_deref().unwrap();
        assert!(desc.starts_with(&format!("Stage {}:", s.number())), "{desc}");
        if Stage::COURSE.contains(&s) {
            // The course's stage presets differ from the defaults only in
            // stage, and pick the shadow level from the volume's size.
            assert!(p.shadow_mip_auto, "{s:?}");
            assert_eq!(RenderParams { stage: Stage::Shadows, description: None, shadow_mip_auto: false, ..p }, RenderParams::default());
        } else {
            assert!(p.volume.is_some(), "{s:?}: the preset opens a volume that suits the stage");
        }
    }
}

#[test]
fn conformance_presets_parse() {
    let dir = crate::repo_path("tests/conformance");
    let files = toml_files(&dir);
    assert!(!files.is_empty());
    for f in &files {
        let p = load(f).unwrap_or_else(|e| panic!("{e}"));
        // And they survive a round trip.
        assert_bits_eq(&params(&to_toml_string(&p)), &p);
    }
}

/// A value of `row` within its range, from `seed`.
fn random_value(row: &Param, seed: &mut u64) -> registry::Value {
    use registry::Value;
    *seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
    let r = (*seed >> 33) as u32;
    let unit = r as f32 / (1u64 << 31) as f32;
    match row.kind {
        Kind::Int { min, max, one_of, .. } if !one_of.is_empty() => Value::Int(one_of[r as usize % one_of.len()].clamp(min, max)),
        Kind::Int { min, max, .. } => Value::Int(min + (r as u64 % (max as u64 - min as u64 + 1)) as u32),
        Kind::Float { valid, .. } => {
            let top = valid.max.min(1e4);
            let x = valid.min + unit * (top - valid.min);
            Value::Float(if valid.contains(x) { x } else { top })
        }
        Kind::Bool { .. } => Value::Bool(r % 2 == 1),
        Kind::Choice { names, .. } => Value::Choice(r as usize % names.len()),
        Kind::Custom { .. } => unreachable!(),
    }
}

fn generic_rows() -> impl Iterator<Item = &'static Param> {
    PARAMS.iter().filter(|r| r.is_generic())
}

#[test]
fn every_registry_row_round_trips_at_random_values() {
    let mut seed = 11;
    for round in 0..200 {
        let mut p = if round % 2 == 0 { RenderParams::default() } else { weird() };
        for row in generic_rows() {
            row.set(&mut p, random_value(row, &mut seed));
        }
        let text = to_toml_string(&p);
        assert_bits_eq(&params(&text), &p);
        for row in generic_rows() {
            assert!(row.get(&params(&text)).unwrap().same(row.get(&p).unwrap()), "{}: {text}", row.key);
        }
    }
}

#[test]
fn every_registry_row_can_be_set() {
    let mut seed = 5;
    for row in generic_rows() {
        for _ in 0..20 {
            let mut p = weird();
            let mut expected = p.clone();
            let v = random_value(row, &mut seed);
            // `--set` sets a key as a user does (the shadow mip turns its auto switch off).
            row.set_by_hand(&mut expected, v);
            let text = row_text(row, &expected);
            apply_set(&mut p, &format!("{}={text}", row.key)).unwrap_or_else(|e| panic!("{}={text}: {e}", row.key));
            assert_bits_eq(&p, &expected);
            // A choice's bare name is taken as a string.
            if let registry::Value::Choice(i) = v {
                let mut q = weird();
                apply_set(&mut q, &format!("{}={}", row.key, text.trim_matches('"'))).unwrap();
                assert!(row.get(&q).unwrap().same(registry::Value::Choice(i)));
            }
        }
    }
}

#[test]
fn every_registry_row_rejects_values_outside_its_range_naming_the_key() {
    for row in generic_rows() {
        let mut bad: Vec<String> = Vec::new();
        match row.kind {
            Kind::Int { min, max, one_of, .. } => {
                bad.push((max as i64 + 1).to_string());
                bad.push((min as i64 - 1).to_string());
                bad.push(format!("{min}.5"));
                if let Some(v) = (min..=max).find(|v| !one_of.is_empty() && !one_of.contains(v)) {
                    bad.push(v.to_string());
                }
            }
            Kind::Float { valid, .. } => {
                bad.push(fmt_f32(valid.max * 2.0));
                bad.push(fmt_f32(valid.min - 1.0));
                bad.push("nan".into());
                bad.push("\"1\"".into());
            }
            Kind::Bool { .. } => bad.extend(["1".to_owned(), "\"true\"".to_owned()]),
            Kind::Choice { .. } => bad.extend(["\"no such name\"".to_owned(), "3".to_owned()]),
            Kind::Custom { .. } => unreachable!(),
        }
        for value in bad {
            let text = match row.table() {
                Some(table) => format!("[{table}]\n{} = {value}\n", row.name()),
                None => format!("{} = {value}\n", row.key),
            };
            let e = from_toml_str(&text, Some(Path::new("p.toml"))).expect_err(&text);
            assert_eq!(e.key(), Some(row.key), "{text}: {e}");
            let msg = e.to_string();
            assert!(msg.starts_with("p.toml: ") && msg.contains(row.key) && !msg.contains('\n'), "{msg}");
            let mut p = weird();
            assert!(apply_set(&mut p, &format!("{}={value}", row.key)).is_err(), "--set {}={value}", row.key);
            assert_bits_eq(&p, &weird());
        }
    }
}

#[test]
fn keys_come_from_the_registry() {
    // SPEC's keys in SPEC's order (§4, then §6 and §7's), with the
    // project's keys (written only when they differ from the default)
    // anywhere between them.
    let spec_order = [
        "version",
        "stage",
        "density",
        "steps",
        "shadow_steps",
        "shadow_mip",
        "light_dir",
        "gamma",
        "background",
        "volume",
        "description",
        "mode",
        "shading",
        "iso_value",
        "transfer",
        "lighting",
        "camera",
    ];
    let spec_keys: Vec<&str> = KEYS.iter().copied().filter(|k| spec_order.contains(k)).collect();
    assert_eq!(spec_keys, spec_order);
    for key in KEYS.iter().filter(|k| !spec_order.contains(k)) {
        let row = registry::param(key).unwrap_or_else(|| panic!("{key} has no row"));
        assert_eq!(row.write, registry::Write::UnlessDefault, "{key}: a project key must keep SPEC-only presets SPEC-only");
    }
    assert_eq!(&KEYS[..2], ["version", "stage"]);
    assert_eq!(LIGHTING_KEYS, ["ambient", "diffuse", "specular", "shininess"]);
    assert!(LIGHTING_KEYS.iter().copied().eq(registry::table_rows("lighting").map(Param::name)));
}
