#![no_main]
//! A DICOM series: the input's parts (1 to 3) are the slice files of a folder. When the first part
//! parses as a DICOMDIR, the input is instead a medium: that DICOMDIR and (up to 9 more parts)
//! the files its image records reference, in record order, at the paths the records name. Every
//! input is also parsed whole as a DICOMDIR from memory.
mod common;

use volwb_core::volume::formats::dicom::dicomdir;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = dicomdir::parse(data);
    let base = common::scratch();
    let medium = common::parts(data, 10);
    if let Ok(directory) = dicomdir::parse(medium[0]) {
        let dir = base.join("medium");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir(&dir).unwrap();
        common::write(&dir, "DICOMDIR", medium[0]);
        let ids: Vec<Vec<String>> = directory.series().0.into_iter().flat_map(|s| s.files).collect();
        // The parse refuses IDs with `..`, `/` or `:`: every path stays below `dir`. A path
        // that cannot be made (a file where a folder should be) is left missing.
        for (id, part) in ids.iter().zip(&medium[1..]) {
            let path = id.iter().fold(dir.clone(), |p, c| p.join(c));
            assert!(path.starts_with(&dir));
            if path.parent().is_some_and(|p| std::fs::create_dir_all(p).is_ok()) && !path.is_dir() {
                let _ = std::fs::write(&path, part);
            }
        }
        let name = dir.display().to_string();
        common::load_and_check(&dir.join("DICOMDIR"), &name);
        return;
    }
    let parts = common::parts(data, 3);
    let dir = base.join("series");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir(&dir).unwrap();
    for (k, part) in parts.iter().enumerate() {
        common::write(&dir, &format!("s{k}"), part);
    }
    let name = dir.display().to_string();
    common::load_and_check(&dir, &name);
});
