#![no_main]
//! A raw file with dims and type in its name (`v_4x5x6_int16.raw`, `..._rgba8.raw`): the
//! input's first line is the file name (made safe: no `/`, at most 200 bytes, `.raw` added
//! when missing), the rest the data.
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let (name, body) = match data.iter().position(|&b| b == b'\n') {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let mut name: String =
        String::from_utf8_lossy(name).chars().filter(|c| c.is_ascii_alphanumeric() || "_x.-".contains(*c)).take(200).collect();
    if name.is_empty() || name.starts_with('.') {
        name.insert(0, 'v');
    }
    if !name.ends_with(".raw") {
        name.push_str(".raw");
    }
    let dir = common::scratch();
    let p = common::write(&dir, &name, body);
    common::load_and_check(&p, &name);
});
