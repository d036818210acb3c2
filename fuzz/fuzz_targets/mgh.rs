#![no_main]
//! A FreeSurfer MGH file: `.mgz` when the input starts with the gzip magic, else `.mgh`.
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let name = if data.starts_with(&[0x1f, 0x8b]) { "f.mgz" } else { "f.mgh" };
    let dir = common::scratch();
    let p = common::write(&dir, name, data);
    common::load_and_check(&p, name);
});
