#![no_main]
//! An OME-Zarr store of one dataset, from three parts of the input: the root
//! metadata, the array metadata and the first chunk. Zarr v3 when the array
//! metadata says `"zarr_format": 3` (`zarr.json` files, the chunk at
//! `s0/c/0/0/0`), else v2 (`.zattrs`, `s0/.zarray`, the chunk under both
//! dimension separators). Metadata that names another dataset, or chunks
//! that are missing, must be refused in one line too.
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let parts = common::parts(data, 3);
    let root = common::scratch().join("f.ome.zarr");
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(root.join("s0/0/0")).unwrap();
    let (attrs, array) = (parts[0], parts.get(1).copied().unwrap_or_default());
    let chunk = parts.get(2).copied().unwrap_or_default();
    let text = String::from_utf8_lossy(array);
    if text.contains("\"zarr_format\": 3") || text.contains("\"zarr_format\":3") {
        std::fs::create_dir_all(root.join("s0/c/0/0")).unwrap();
        common::write(&root, "zarr.json", attrs);
        common::write(&root.join("s0"), "zarr.json", array);
        common::write(&root.join("s0/c/0/0"), "0", chunk);
    } else {
        common::write(&root, ".zgroup", br#"{"zarr_format": 2}"#);
        common::write(&root, ".zattrs", attrs);
        common::write(&root.join("s0"), ".zarray", array);
        common::write(&root.join("s0/0/0"), "0", chunk);
        common::write(&root.join("s0"), "0.0.0", chunk);
    }
    common::load_and_check(&root, "f.ome.zarr");
});
