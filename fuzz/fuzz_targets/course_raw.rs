#![no_main]
//! A course raw cube (no header, N inferred from the size): the input is the file.
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let dir = common::scratch();
    let p = common::write(&dir, "cube", data);
    common::load_and_check(&p, "cube");
});
