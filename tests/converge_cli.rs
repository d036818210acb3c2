//! `volwb converge` over accumulated frames and classifications: PSNR against
//! a many-step reference rises with K, classifications share one reference
//! and one table, and bad input names its flag.

use std::process::{Command, Output};

use serde_json::Value;

fn volwb(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_volwb")).args(args).output().expect("run volwb")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn json_lines(out: &Output) -> Vec<Value> {
    String::from_utf8(out.stdout.clone()).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

/// A small scalar volume, few steps: quick on lavapipe, and noisy enough at
/// one frame that averaging jittered frames shows.
const SMALL: [&str; 8] = ["converge", "--volume", "builtin:phantom32", "--size", "48x48", "--stage", "composite", "--frames"];

#[test]
fn accumulate_psnr_rises_with_k_against_a_many_step_reference() {
    let args = [&SMALL[..], &["1", "--set", "steps=12", "--param", "accumulate", "--values", "1,4,16", "--json"]].concat();
    let out = volwb(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("jitter turned on for the accumulate sweep"), "the notice: {}", stderr(&out));
    let rows = json_lines(&out);
    assert_eq!(rows.iter().map(|r| r["value"].as_u64().unwrap()).collect::<Vec<_>>(), [1, 4, 16]);
    for r in &rows {
        assert_eq!(r["param"], "accumulate");
        assert_eq!(r["classification"], "post");
        assert_eq!(r["steps"], 12, "the swept images keep the preset's steps");
        // The default reference: 8x the steps, at least 2048; no swept K is it.
        assert_eq!((&r["reference_value"], &r["reference_steps"]), (&Value::Null, &serde_json::json!(2048)), "{r}");
        assert!(r["wall_ms"].as_f64().unwrap() > 0.0);
    }
    let psnr: Vec<f64> = rows.iter().map(|r| r["psnr_db"].as_f64().unwrap()).collect();
    eprintln!("accumulate 1, 4, 16 at 12 steps vs 2048 steps: {psnr:?} dB");
    assert!(psnr[0] < psnr[1] && psnr[1] < psnr[2], "PSNR should rise with K: {psnr:?}");
    assert!(psnr[2] < 100.0, "K frames of 12 steps are not the reference");
}

#[test]
fn reference_steps_replaces_the_largest_value_of_a_steps_sweep() {
    let args = [&SMALL[..], &["1", "--values", "8,32", "--reference-steps", "512", "--json"]].concat();
    let out = volwb(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let rows = json_lines(&out);
    assert_eq!(rows.len(), 2);
    assert!(rows.iter().all(|r| r["reference_steps"] == 512 && r["reference_value"].is_null()), "{rows:?}");
    let psnr: Vec<f64> = rows.iter().map(|r| r["psnr_db"].as_f64().unwrap()).collect();
    assert!(psnr[0] < psnr[1] && psnr[1] < 100.0, "32 steps is closer to 512 than 8, and not it: {psnr:?}");
}

#[test]
fn classifications_are_compared_in_one_table_against_one_reference() {
    // The table: a column group per classification, the reference named.
    let args = [&SMALL[..], &["1", "--values", "8,16", "--classifications", "post,preintegrated"]].concat();
    let out = volwb(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let stdout = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 6, "{stdout}");
    assert_eq!(lines[1], "reference: 2048 steps, post, no jitter");
    let groups: Vec<&str> = lines[2].split_whitespace().collect();
    assert_eq!(groups, ["post", "preintegrated"], "{stdout}");
    assert_eq!(
        lines[3].split_whitespace().collect::<Vec<_>>(),
        ["steps", "PSNR", "dB", "GPU", "ms", "wall", "ms", "PSNR", "dB", "GPU", "ms", "wall", "ms"]
    );
    for (line, value) in lines[4..].iter().zip(["8", "16"]) {
        let cells: Vec<&str> = line.split_whitespace().collect();
        assert_eq!((cells.len(), cells[0]), (7, value), "{line}");
    }

    // The JSON lines carry the classification; both share the reference.
    let args =
        [&SMALL[..], &["1", "--param", "accumulate", "--values", "1,4", "--classifications", "preintegrated,post", "--json"]].concat();
    let out = volwb(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let rows = json_lines(&out);
    let seen: Vec<(&str, u64)> = rows.iter().map(|r| (r["classification"].as_str().unwrap(), r["value"].as_u64().unwrap())).collect();
    assert_eq!(seen, [("preintegrated", 1), ("preintegrated", 4), ("post", 1), ("post", 4)], "in the order asked");
    assert!(rows.iter().all(|r| r["reference_steps"] == 2048), "{rows:?}");
    let post: Vec<f64> = rows[2..].iter().map(|r| r["psnr_db"].as_f64().unwrap()).collect();
    let pre: Vec<f64> = rows[..2].iter().map(|r| r["psnr_db"].as_f64().unwrap()).collect();
    eprintln!("accumulate 1, 4: post {post:?} dB, pre-integrated {pre:?} dB");
    assert_ne!(post, pre, "the classifications render differently");
}

#[test]
fn bad_accumulate_and_classification_input_exits_2_naming_the_flag() {
    let base = ["converge", "--volume", "builtin:house16", "--size", "16x16"];
    let cases: [(&[&str], &str); 6] = [
        (&["--stage", "composite", "--param", "accumulate", "--values", "0"], "accumulate = 0 is out of range: allowed 1..=1024"),
        (&["--stage", "composite", "--param", "accumulate", "--values", "2000"], "accumulate = 2000"),
        (&["--stage", "composite", "--param", "accumulate", "--reference-steps", "0"], "--reference-steps = 0 is out of range"),
        (&["--stage", "shadows", "--param", "shadow_steps", "--reference-steps", "512"], "--reference-steps"),
        (&["--classifications", "post,pre"], "--classifications pre: not one of post, preintegrated"),
        (&["--stage", "shadows", "--param", "shadow_mip", "--classifications", "post,preintegrated"], "--classifications"),
    ];
    for (extra, needle) in cases {
        let args = [&base[..], extra].concat();
        let out = volwb(&args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err:?}");
        assert!(err.contains(needle), "{args:?}: {err:?} should contain {needle:?}");
        assert!(out.stdout.is_empty(), "{args:?}: nothing on stdout");
    }
}
