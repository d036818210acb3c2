#![no_main]
//! A DICOM series: the input's parts (1 to 3) are the slice files of a folder.
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let parts = common::parts(data, 3);
    let base = common::scratch();
    let dir = base.join("series");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir(&dir).unwrap();
    for (k, part) in parts.iter().enumerate() {
        common::write(&dir, &format!("s{k}"), part);
    }
    let name = dir.display().to_string();
    common::load_and_check(&dir, &name);
});
