#![no_main]
//! The preset TOML parser: any text gives a preset or a one-line error naming the file.
use std::path::Path;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Err(e) = volwb_core::preset::from_toml_str(&text, Some(Path::new("fuzz.toml"))) {
        let msg = e.to_string();
        assert!(!msg.contains('\n') && !msg.contains('\r'), "multi-line error: {msg:?}");
        assert!(msg.starts_with("fuzz.toml"), "error does not name the file: {msg}");
    }
});
