#![no_main]
//! A NIfTI-1 file: `.nii.gz` when the input starts with the gzip magic, else `.nii`.
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let name = if data.starts_with(&[0x1f, 0x8b]) { "f.nii.gz" } else { "f.nii" };
    let dir = common::scratch();
    let p = common::write(&dir, name, data);
    common::load_and_check(&p, name);
});
