#![no_main]
//! NRRD: one part is an attached `.nrrd`; more parts are a detached `h.nhdr` and its data
//! files `quarter.1`, `quarter.2`, ... (the seeds' header says `data file: quarter.%d 1 2 1`).
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let parts = common::parts(data, 5);
    let dir = common::scratch();
    let name = if parts.len() == 1 { "h.nrrd" } else { "h.nhdr" };
    let p = common::write(&dir, name, parts[0]);
    for (k, part) in parts[1..].iter().enumerate() {
        common::write(&dir, &format!("quarter.{}", k + 1), part);
    }
    common::load_and_check(&p, name);
});
