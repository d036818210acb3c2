#![no_main]
//! MetaImage: one part is a `.mha`; two parts are a `h.mhd` and its data file `data.raw`.
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let parts = common::parts(data, 2);
    let dir = common::scratch();
    let name = if parts.len() == 1 { "h.mha" } else { "h.mhd" };
    let p = common::write(&dir, name, parts[0]);
    if let Some(raw) = parts.get(1) {
        common::write(&dir, "data.raw", raw);
    }
    common::load_and_check(&p, name);
});
