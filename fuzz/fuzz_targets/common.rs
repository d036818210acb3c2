//! Shared by the file-based targets: a scratch folder (tmpfs when there is one), the
//! multi-file input layout, and the check every load result must pass.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Separates the files of one input: the main file, then its data files / slices.
pub const SEP: &[u8] = b"\n--volwb-fuzz-file--\n";

/// A scratch folder of this process, emptied before every input.
pub fn scratch() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    let dir = DIR.get_or_init(|| {
        let base = if Path::new("/dev/shm").is_dir() { PathBuf::from("/dev/shm") } else { std::env::temp_dir() };
        let d = base.join(format!("volwb-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    });
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let _ = std::fs::remove_file(e.path());
    }
    dir.clone()
}

/// The input cut at every [`SEP`] (at most `max` parts; the rest stays in the last).
pub fn parts(data: &[u8], max: usize) -> Vec<&[u8]> {
    let mut out = Vec::new();
    let mut rest = data;
    while out.len() + 1 < max {
        match rest.windows(SEP.len()).position(|w| w == SEP) {
            Some(i) => {
                out.push(&rest[..i]);
                rest = &rest[i + SEP.len()..];
            }
            None => break,
        }
    }
    out.push(rest);
    out
}

/// Writes `bytes` to `dir/name`.
pub fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// Loads `path` through the one entry point; an error must be one line naming `name`.
pub fn load_and_check(path: &Path, name: &str) {
    if let Err(e) = volwb_core::volume::load::load_file(path) {
        let msg = e.to_string();
        assert!(!msg.contains('\n') && !msg.contains('\r'), "multi-line error: {msg:?}");
        assert!(msg.contains(name), "error does not name {name}: {msg}");
    }
}
