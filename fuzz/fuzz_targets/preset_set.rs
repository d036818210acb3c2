#![no_main]
//! `--set key=value`: each input line is one assignment, applied in turn; a failed one must
//! leave the parameters unchanged and give a one-line error naming its key.
use volwb_core::params::RenderParams;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let mut p = RenderParams::default();
    for assignment in text.split('\n').take(8) {
        let before = p.clone();
        if let Err(e) = volwb_core::preset::apply_set(&mut p, assignment) {
            let msg = e.to_string();
            assert!(!msg.contains('\n') && !msg.contains('\r'), "multi-line error: {msg:?}");
            // The key as the parser reads it (each dotted part trimmed of whitespace, as TOML
            // does) or as typed (a key it cannot read is quoted whole), control characters escaped.
            let key = assignment.split_once('=').map_or(assignment, |(k, _)| k);
            let escape =
                |s: &str| s.chars().flat_map(|c| if c.is_control() { c.escape_default().collect() } else { vec![c] }).collect::<String>();
            let parsed: Vec<String> = key.split('.').map(|part| escape(part.trim())).collect();
            let named = msg.contains(&parsed.join(".")) || msg.contains(&escape(key.trim()));
            assert!(named, "error does not name the key {key:?}: {msg}");
            assert_eq!(p, before, "a failed --set changed the parameters");
        }
    }
});
