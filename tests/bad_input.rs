//! Bad input, in every `cargo test`: a few thousand seeded mutations of every reader's files
//! (byte flips, truncations, header field changes, length lies, appended garbage) and of presets
//! and `--set`. Each must give `Ok` or a one-line error naming the file (for `--set`: the key);
//! never a panic (each case runs under `catch_unwind`, a panic is reported with its reader, seed
//! and mutation), never a hang (a watchdog names the case), and never an allocation beyond what
//! the input's real size justifies (a counting global allocator: the peak during one load must
//! stay below `64 MiB + 16 x` the input's size). The explicit limit and decompression-bomb tests
//! and the regression files of `tests/regressions/` are here too.
//!
//! `BAD_INPUT_SCALE=4 cargo test --test bad_input` runs four times as many cases (other seeds).

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use volwb::params::RenderParams;
use volwb::preset;
use volwb::volume::load::load_file;

// ---------------------------------------------------------------------------
// The counting allocator.

/// Counts the bytes held by the whole process and their peak; refuses (and reports) any single
/// request above [`HARD_CAP`], which no input of this file justifies, rather than commit it.
struct Counting;

static HELD: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
/// Set while a case runs, so that a refused request can name it.
static IN_CASE: AtomicBool = AtomicBool::new(false);
/// The case that runs now: reader, seed, mutation (read by the allocator and the watchdog).
static CASE: Mutex<String> = Mutex::new(String::new());
const HARD_CAP: usize = 1 << 30;
/// The last refused request (0: none).
static REFUSED: AtomicUsize = AtomicUsize::new(0);

fn held_add(n: usize) {
    let now = HELD.fetch_add(n, Ordering::Relaxed) + n;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

/// Writes the refused request and the case to stderr without allocating.
fn report_huge(size: usize) {
    REFUSED.store(size, Ordering::Relaxed);
    let mut digits = [0u8; 20];
    let mut i = digits.len();
    let mut n = size;
    loop {
        i -= 1;
        digits[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(b"\nbad_input: refused an allocation of ");
    let _ = err.write_all(&digits[i..]);
    let _ = err.write_all(b" bytes during ");
    if IN_CASE.load(Ordering::Relaxed) {
        if let Ok(case) = CASE.try_lock() {
            let _ = err.write_all(case.as_bytes());
        }
    } else {
        let _ = err.write_all(b"no case");
    }
    let _ = err.write_all(b"\n");
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > HARD_CAP {
            report_huge(layout.size());
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            held_add(layout.size());
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if layout.size() > HARD_CAP {
            report_huge(layout.size());
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            held_add(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        HELD.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > HARD_CAP {
            report_huge(new_size);
            return std::ptr::null_mut();
        }
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            if new_size >= layout.size() {
                held_add(new_size - layout.size());
            } else {
                HELD.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
            }
        }
        p
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Every test of this binary holds this lock, so that the peak of one load is its own.
fn serial() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// Runs `f` and returns its result with the peak bytes allocated above what was held before.
fn peak_during<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let base = HELD.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let out = f();
    (out, PEAK.load(Ordering::Relaxed).saturating_sub(base))
}

const MIB: usize = 1 << 20;

/// What an input of `size` bytes may allocate while it is loaded.
fn alloc_bound(size: usize) -> usize {
    64 * MIB + 16 * size
}

// ---------------------------------------------------------------------------
// Seeded mutations.

/// splitmix64.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 { 0 } else { (self.next() % n as u64) as usize }
    }
    fn chance(&mut self, percent: u64) -> bool {
        self.next() % 100 < percent
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// Numbers a header field is set to: edge cases, huge, negative, not numbers.
const NUMBERS: &[&str] = &[
    "0",
    "1",
    "2",
    "3",
    "-1",
    "-2",
    "4096",
    "4097",
    "65535",
    "65536",
    "2147483647",
    "2147483648",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "9223372036854775808",
    "-9223372036854775808",
    "18446744073709551615",
    "18446744073709551616",
    "99999999999999999999999999",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "1e-308",
    "-0",
    "0.5",
    "1.5",
    "",
    "abc",
    "0x10",
    "1e",
    "+",
];

fn number(rng: &mut Rng) -> String {
    if rng.chance(30) { (rng.below(70) as i64 - 5).to_string() } else { rng.pick(NUMBERS).to_string() }
}

fn numbers(rng: &mut Rng) -> String {
    let n = *rng.pick(&[3usize, 3, 3, 3, 0, 1, 2, 4, 5]);
    (0..n).map(|_| number(rng)).collect::<Vec<_>>().join(" ")
}

/// Interesting binary words for length lies.
const WORDS: &[u64] = &[0, 1, 0x7F, 0x80, 0xFF, 0x7FFF, 0x8000, 0xFFFF, 0x7FFF_FFFF, 0x8000_0000, 0xFFFF_FFFF, 0xFFFF_FFFE, u64::MAX, 4096];

/// A generic byte mutation, most of them inside `hot` (the header); returns what it did.
fn mutate_bytes(rng: &mut Rng, b: &mut Vec<u8>, hot: usize) -> String {
    let len = b.len();
    let hot = hot.clamp(1, len.max(1));
    let at = |rng: &mut Rng| if rng.chance(75) { rng.below(hot) } else { rng.below(len.max(1)) };
    match rng.below(8) {
        0 | 1 => {
            let n = 1 + rng.below(8);
            let mut spots = Vec::new();
            for _ in 0..n {
                if len > 0 {
                    let i = at(rng);
                    b[i] ^= 1 << rng.below(8);
                    spots.push(i);
                }
            }
            format!("flip bits at {spots:?}")
        }
        2 => {
            let cut = if rng.chance(50) { at(rng) } else { rng.below(len + 1) };
            b.truncate(cut);
            format!("truncate to {cut} bytes")
        }
        3 => {
            let most = if rng.chance(80) { 64 } else { 8192 };
            let n = 1 + rng.below(most);
            let byte = rng.next() as u8;
            let same = rng.chance(50);
            for _ in 0..n {
                b.push(if same { byte } else { rng.next() as u8 });
            }
            format!("append {n} garbage bytes")
        }
        4 => {
            let w = *rng.pick(WORDS);
            let width = *rng.pick(&[2usize, 4, 8]);
            let big = rng.chance(30);
            let bytes = if big { w.to_be_bytes()[8 - width..].to_vec() } else { w.to_le_bytes()[..width].to_vec() };
            if len >= width {
                let i = at(rng).min(len - width);
                b[i..i + width].copy_from_slice(&bytes);
                format!("write {w:#x} ({width} bytes, {}) at {i}", if big { "BE" } else { "LE" })
            } else {
                "nothing (too short)".into()
            }
        }
        5 => {
            let i = rng.below(len + 1);
            let n = 1 + rng.below(16);
            let ins: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
            b.splice(i..i, ins);
            format!("insert {n} bytes at {i}")
        }
        6 => {
            let i = rng.below(len + 1);
            let n = rng.below(64).min(len - i);
            b.drain(i..i + n);
            format!("delete {n} bytes at {i}")
        }
        _ => {
            let i = at(rng).min(len);
            let v = *rng.pick(&[0u8, 0xFF, b'\n', b'\r', b' ', b'=', b':', b'%', b'0', b'9', b'-']);
            if i < len {
                b[i] = v;
            }
            format!("set byte {i} to {v:#x}")
        }
    }
}

/// A text header as `key<sep>value` lines: a field set to a value of its list (or a generic
/// number), a line removed, duplicated, swapped or added, or a byte-level change.
fn mutate_header(rng: &mut Rng, text: &str, sep: &str, fields: &[(&str, &[&str])]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let what = match rng.below(10) {
        0..=4 => {
            let (key, values) = rng.pick(fields);
            let value = if values.is_empty() || rng.chance(25) { numbers(rng) } else { rng.pick(values).to_string() };
            let line = format!("{key}{sep}{value}");
            match lines.iter().position(|l| l.to_ascii_lowercase().starts_with(&key.to_ascii_lowercase())) {
                Some(i) => lines[i] = line.clone(),
                None => {
                    let i = 1 + rng.below(lines.len().max(1));
                    lines.insert(i.min(lines.len()), line.clone());
                }
            }
            format!("set {line:?}")
        }
        5 if lines.len() > 1 => {
            let i = rng.below(lines.len());
            format!("remove line {:?}", lines.remove(i))
        }
        6 if !lines.is_empty() => {
            let i = rng.below(lines.len());
            let l = lines[i].clone();
            lines.insert(i, l.clone());
            format!("duplicate line {l:?}")
        }
        7 if lines.len() > 1 => {
            let (i, j) = (rng.below(lines.len()), rng.below(lines.len()));
            lines.swap(i, j);
            format!("swap lines {i} and {j}")
        }
        8 => {
            let l = rng.pick(&["garbage", "a: b: c", "=", ":", "x = ", "# comment", "\u{0}\u{1}", "é: ü", "key:=value"]).to_string();
            let i = rng.below(lines.len() + 1);
            lines.insert(i, l.clone());
            format!("insert line {l:?}")
        }
        _ => {
            let mut b = lines.join("\n").into_bytes();
            let what = mutate_bytes(rng, &mut b, usize::MAX);
            return format!("{what}\u{0}{}", String::from_utf8_lossy(&b));
        }
    };
    format!("{what}\u{0}{}", lines.join("\n"))
}

/// Splits mutate_header's result into (description, new header text).
fn split_mutation(s: String) -> (String, String) {
    let (a, b) = s.split_once('\u{0}').unwrap();
    (a.to_string(), b.to_string())
}

// ---------------------------------------------------------------------------
// The harness.

/// Collects the failures of one reader's cases.
struct Run {
    reader: &'static str,
    cases: usize,
    failures: Vec<String>,
    slowest: Duration,
}

/// The last panic's message and place (the hook records it instead of printing it while a case runs).
static LAST_PANIC: Mutex<String> = Mutex::new(String::new());

fn install_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if IN_CASE.load(Ordering::Relaxed) {
                let msg = info
                    .payload()
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| info.payload().downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                let at = info.location().map(|l| format!("{}:{}", l.file(), l.line())).unwrap_or_default();
                *LAST_PANIC.lock().unwrap_or_else(|e| e.into_inner()) = format!("{msg} at {at}");
            } else {
                default(info);
            }
        }));
    });
}

/// A case running longer than this is a hang.
const HANG: Duration = Duration::from_secs(10);
/// A case running longer than this is too slow (a near-hang), reported as a failure.
const SLOW: Duration = Duration::from_secs(3);

impl Run {
    fn new(reader: &'static str) -> Self {
        install_hook();
        Run { reader, cases: 0, failures: Vec::new(), slowest: Duration::ZERO }
    }

    /// Runs one case: `f` loads the input and returns `Ok` or the error message, which must be one
    /// line containing `name`; `size` is the input's real size (for the allocation bound).
    fn case(&mut self, seed: u64, what: &str, name: &str, size: usize, f: impl FnOnce() -> Result<(), String>) {
        self.cases += 1;
        let id = format!("{} seed {seed:#018x}: {what}", self.reader);
        *CASE.lock().unwrap() = id.clone();
        let start = Instant::now();
        REFUSED.store(0, Ordering::Relaxed);
        IN_CASE.store(true, Ordering::Relaxed);
        let (result, peak) = peak_during(|| std::panic::catch_unwind(AssertUnwindSafe(f)));
        IN_CASE.store(false, Ordering::Relaxed);
        let took = start.elapsed();
        self.slowest = self.slowest.max(took);
        let fail = match result {
            Err(_) => Some(format!("panic: {}", LAST_PANIC.lock().unwrap())),
            Ok(Err(msg)) if msg.contains('\n') || msg.contains('\r') => Some(format!("multi-line error: {msg:?}")),
            Ok(Err(msg)) if !msg.contains(name) => Some(format!("error does not name {name:?}: {msg}")),
            _ if REFUSED.load(Ordering::Relaxed) > 0 => {
                Some(format!("asked for {} bytes for a {size}-byte input", REFUSED.load(Ordering::Relaxed)))
            }
            // DICOM included: its element lengths are walked before dicom-parser reserves them.
            _ if peak > alloc_bound(size) => Some(format!("allocated {peak} bytes for a {size}-byte input")),
            _ if took > SLOW => Some(format!("took {took:?}")),
            _ => None,
        };
        if let Some(why) = fail {
            self.failures.push(format!("{id}: {why}"));
        }
    }

    fn finish(self) {
        eprintln!("{}: {} cases, slowest {:?}", self.reader, self.cases, self.slowest);
        assert!(
            self.failures.is_empty(),
            "{} of {} {} cases failed:\n{}",
            self.failures.len(),
            self.cases,
            self.reader,
            self.failures.iter().take(30).cloned().collect::<Vec<_>>().join("\n")
        );
    }
}

/// Runs `body` on a worker thread; panics naming the running case when one takes longer than
/// [`HANG`].
fn with_watchdog(body: impl FnOnce() + Send + 'static) {
    let worker = std::thread::spawn(body);
    let mut last = String::new();
    let mut since = Instant::now();
    while !worker.is_finished() {
        std::thread::sleep(Duration::from_millis(50));
        let now = CASE.lock().map(|c| c.clone()).unwrap_or_default();
        if now != last {
            last = now;
            since = Instant::now();
        } else if since.elapsed() > HANG {
            panic!("hang: {last} has run for more than {HANG:?}");
        }
    }
    if let Err(e) = worker.join() {
        std::panic::resume_unwind(e);
    }
}

/// How many cases: `n` times `BAD_INPUT_SCALE` (default 1).
fn cases(n: usize) -> usize {
    let scale: usize = std::env::var("BAD_INPUT_SCALE").ok().and_then(|s| s.parse().ok()).unwrap_or(1);
    n * scale.max(1)
}

/// The first seed of a reader: fixed per reader, another one per `BAD_INPUT_SCALE` run.
fn seed_of(reader: &str, i: usize) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in reader.bytes() {
        h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
    }
    h ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data").join(rel)
}

/// A scratch folder on tmpfs when there is one.
fn scratch() -> tempfile::TempDir {
    let shm = Path::new("/dev/shm");
    if shm.is_dir()
        && let Ok(d) = tempfile::Builder::new().prefix("volwb-bad-input").tempdir_in(shm)
    {
        return d;
    }
    tempfile::tempdir().unwrap()
}

/// `load_file(path)` as `Ok(())` or its message.
fn load(path: &Path) -> Result<(), String> {
    match load_file(path) {
        Ok(v) => {
            // A loaded volume is consistent with its dims.
            assert!(v.dims.iter().all(|&d| d >= 1));
            Ok(())
        }
        Err(e) => Err(e.to_string()),
    }
}

fn gz(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

fn gunzip(bytes: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    std::io::Read::read_to_end(&mut flate2::read::GzDecoder::new(bytes), &mut out).unwrap();
    out
}

fn zlib(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

// ---------------------------------------------------------------------------
// The readers' mutation tests.

/// Dims for a file name: mostly small, sometimes zero, over the limits or overflowing.
fn name_dims(rng: &mut Rng, real: [u64; 3]) -> String {
    let mut d = real.map(|v| v.to_string());
    let n = 1 + rng.below(3);
    for _ in 0..n {
        let axis = rng.below(3);
        d[axis] = rng
            .pick(&[
                "0",
                "1",
                "2",
                "4096",
                "4097",
                "65536",
                "4294967295",
                "4294967296",
                "18446744073709551615",
                "99999999999999999999",
                "-1",
                "",
                "1.5",
            ])
            .to_string();
    }
    if rng.chance(5) {
        return format!("{}x{}", d[0], d[1]);
    }
    format!("{}x{}x{}", d[0], d[1], d[2])
}

#[test]
fn course_raw_mutations() {
    let _g = serial();
    with_watchdog(|| {
        let dir = scratch();
        let mut run = Run::new("course_raw");
        let cube: Vec<u8> = (0..6 * 6 * 6 * 4).map(|i| (i * 7 % 256) as u8).collect();
        for i in 0..cases(300) {
            let seed = seed_of("course_raw", i);
            let mut rng = Rng(seed);
            let mut b = cube.clone();
            let what = mutate_bytes(&mut rng, &mut b, usize::MAX);
            let name = *rng.pick(&["cube", "house64", "bunny64", "a.bin"]);
            let p = dir.path().join(name);
            std::fs::write(&p, &b).unwrap();
            run.case(seed, &format!("{name}: {what}"), name, b.len(), || load(&p));
        }
        run.finish();
    });
}

#[test]
fn named_raw_mutations() {
    let _g = serial();
    with_watchdog(|| {
        let dir = scratch();
        let mut run = Run::new("named_raw");
        let types = ["rgba8", "uint8", "int8", "uint16", "int16", "u32", "int32", "float32", "f64", "int64", "rgb8", "", "UINT8"];
        for i in 0..cases(700) {
            let seed = seed_of("named_raw", i);
            let mut rng = Rng(seed);
            let ty = *rng.pick(&types[..9]);
            let size = match ty {
                "rgba8" | "u32" | "int32" | "float32" => 4,
                "uint16" | "int16" => 2,
                "f64" => 8,
                _ => 1,
            };
            let real = [4u64, 5, 6];
            let mut b: Vec<u8> = (0..4 * 5 * 6 * size).map(|i| (i * 13 % 251) as u8).collect();
            if ty.starts_with('f') {
                // Finite floats: small integers.
                b = (0..4 * 5 * 6)
                    .flat_map(|v| if size == 4 { (v as f32).to_le_bytes().to_vec() } else { (v as f64).to_le_bytes().to_vec() })
                    .collect();
            }
            let (dims, ty2, what) = match rng.below(3) {
                0 => (format!("{}x{}x{}", real[0], real[1], real[2]), ty.to_string(), mutate_bytes(&mut rng, &mut b, usize::MAX)),
                1 => {
                    let d = name_dims(&mut rng, real);
                    (d.clone(), ty.to_string(), format!("dims {d} in the name"))
                }
                _ => {
                    let t = rng.pick(&types).to_string();
                    (format!("{}x{}x{}", real[0], real[1], real[2]), t.clone(), format!("type {t:?} in the name"))
                }
            };
            let name = format!("v_{dims}_{ty2}.raw");
            let p = dir.path().join(&name);
            std::fs::write(&p, &b).unwrap();
            run.case(seed, &format!("{name}: {what}"), &name, b.len(), || load(&p));
            std::fs::remove_file(&p).unwrap();
        }
        run.finish();
    });
}

/// NIfTI-1 header fields (offset, width, float?) and what they are set to.
fn mutate_nifti_header(rng: &mut Rng, b: &mut [u8], big: bool) -> String {
    // (name, offset, is i16 (else f32 / i32 for sizeof_hdr))
    const FIELDS: &[(&str, usize, char)] = &[
        ("sizeof_hdr", 0, 'i'),
        ("dim[0]", 40, 's'),
        ("dim[1]", 42, 's'),
        ("dim[2]", 44, 's'),
        ("dim[3]", 46, 's'),
        ("dim[4]", 48, 's'),
        ("dim[5]", 50, 's'),
        ("datatype", 70, 's'),
        ("bitpix", 72, 's'),
        ("pixdim[1]", 80, 'f'),
        ("pixdim[3]", 88, 'f'),
        ("vox_offset", 108, 'f'),
        ("scl_slope", 112, 'f'),
        ("scl_inter", 116, 'f'),
    ];
    let (name, at, kind) = *rng.pick(FIELDS);
    match kind {
        's' => {
            let v = *rng.pick(&[0i16, 1, -1, 2, 3, 4, 7, 8, 16, 32, 64, 128, 256, 512, 768, 1792, 4096, 4097, i16::MAX, i16::MIN, 30000]);
            let bytes = if big { v.to_be_bytes() } else { v.to_le_bytes() };
            b[at..at + 2].copy_from_slice(&bytes);
            format!("{name} = {v}")
        }
        'i' => {
            let v = *rng.pick(&[0i32, 348, 540, -1, i32::MAX, 347]);
            let bytes = if big { v.to_be_bytes() } else { v.to_le_bytes() };
            b[at..at + 4].copy_from_slice(&bytes);
            format!("{name} = {v}")
        }
        _ => {
            let v = *rng.pick(&[
                0.0f32,
                -1.0,
                1.0,
                0.5,
                348.0,
                352.0,
                353.0,
                1e12,
                1e13,
                4e9,
                -0.0,
                f32::NAN,
                f32::INFINITY,
                f32::NEG_INFINITY,
                f32::MAX,
                1e-40,
                352.5,
            ]);
            let bytes = if big { v.to_be_bytes() } else { v.to_le_bytes() };
            b[at..at + 4].copy_from_slice(&bytes);
            format!("{name} = {v}")
        }
    }
}

#[test]
fn nifti_mutations() {
    let _g = serial();
    with_watchdog(|| {
        let dir = scratch();
        let mut run = Run::new("nifti");
        let nii = std::fs::read(data("scalar/anatomical.nii")).unwrap();
        let big = i32::from_le_bytes(nii[..4].try_into().unwrap()) != 348;
        for i in 0..cases(500) {
            let seed = seed_of("nifti", i);
            let mut rng = Rng(seed);
            let mut b = nii.clone();
            let what = if rng.chance(50) { mutate_nifti_header(&mut rng, &mut b, big) } else { mutate_bytes(&mut rng, &mut b, 352) };
            let p = dir.path().join("anatomical.nii");
            std::fs::write(&p, &b).unwrap();
            run.case(seed, &what, "anatomical.nii", b.len(), || load(&p));
        }
        // .nii.gz: header mutations inside the stream (recompressed), or mutations of the
        // compressed bytes (the gzip header, deflate blocks, the CRC/length trailer).
        let niigz = std::fs::read(data("scalar/someones_anatomy.nii.gz")).unwrap();
        let inner = gunzip(&niigz);
        let inner_big = i32::from_le_bytes(inner[..4].try_into().unwrap()) != 348;
        let small = gz(&nii);
        for i in 0..cases(250) {
            let seed = seed_of("nifti.gz", i);
            let mut rng = Rng(seed);
            let (mut b, what, real) = match rng.below(4) {
                0 => {
                    let mut n = inner.clone();
                    let w = mutate_nifti_header(&mut rng, &mut n, inner_big);
                    (gz(&n), format!("inside the gzip: {w}"), inner.len())
                }
                1 => {
                    let mut n = nii.clone();
                    let w = mutate_nifti_header(&mut rng, &mut n, big);
                    (gz(&n), format!("anatomical.nii gzipped, {w}"), nii.len())
                }
                2 => {
                    let mut c = small.clone();
                    let w = mutate_bytes(&mut rng, &mut c, 64);
                    (c, format!("anatomical.nii gzipped, compressed bytes: {w}"), nii.len())
                }
                _ => {
                    let mut c = niigz.clone();
                    let n = c.len();
                    let w = if rng.chance(30) {
                        // A lying ISIZE / CRC trailer.
                        let v = *rng.pick(WORDS) as u32;
                        let at = n - 4 * (1 + rng.below(2));
                        c[at..at + 4].copy_from_slice(&v.to_le_bytes());
                        format!("trailer word at {at} = {v:#x}")
                    } else {
                        mutate_bytes(&mut rng, &mut c, 64)
                    };
                    (c, format!("compressed bytes: {w}"), inner.len())
                }
            };
            if b.is_empty() {
                b.push(0);
            }
            let p = dir.path().join("someones_anatomy.nii.gz");
            std::fs::write(&p, &b).unwrap();
            run.case(seed, &what, "someones_anatomy.nii.gz", real.max(b.len()), || load(&p));
        }
        run.finish();
    });
}

const NRRD_TYPES: &[&str] =
    &["short", "uchar", "signed char", "ushort", "int", "uint", "float", "double", "int64", "longlong", "block", "", "unsigned short int"];

fn nrrd_fields() -> Vec<(&'static str, &'static [&'static str])> {
    vec![
        ("dimension", &["3", "4", "2", "1", "0", "-3", "99999999999"]),
        ("type", NRRD_TYPES),
        (
            "sizes",
            &[
                "64 64 3",
                "64 64 2",
                "64 64",
                "1 64 64 3",
                "4096 4096 4096",
                "65536 65536 65536",
                "0 64 3",
                "18446744073709551615 2 2",
                "64 64 -3",
                "64 64 3 1",
            ],
        ),
        ("spacings", &["3.2 3.2 1.5", "nan nan nan", "0 0 0", "-1 1 1", "1e308 1e308 1e308", "1 1", "inf 1 1"]),
        (
            "space directions",
            &[
                "(1,0,0) (0,1,0) (0,0,1)",
                "none (1,0,0) (0,1,0) (0,0,1)",
                "(nan,0,0) (0,1,0) (0,0,1)",
                "(1,0,0)",
                "((((",
                "(1,0,0) (0,1,0) (0,0,1e308)",
                "(1,0,0 (0,1,0) (0,0,1)",
            ],
        ),
        ("endian", &["little", "big", "middle", ""]),
        ("encoding", &["raw", "gzip", "gz", "ascii", "hex", "bzip2", ""]),
        ("byte skip", &["0", "-1", "-2", "1", "8192", "18446744073709551615", "9223372036854775807"]),
        ("line skip", &["0", "1", "2", "18446744073709551615", "-1"]),
        (
            "data file",
            &[
                "quarter.%d 1 3 1",
                "quarter.%d 3 1 -1",
                "quarter.%d 1 3 0",
                "quarter.%d 1 2 1",
                "quarter.%d 1 93 1",
                "quarter.%d 1 999999999999 1",
                "quarter.%d -9223372036854775808 9223372036854775807 1",
                "quarter.%d -9223372036854775808 9223372036854775807 9223372036854775807",
                "quarter.%d 9223372036854775807 -9223372036854775808 -9223372036854775808",
                "quarter.%d 0 9223372036854775807 4611686018427387904",
                "quarter.%d 1 1000000 1",
                "quarter.%999d 1 3 1",
                "quarter.%03d 1 3 1",
                "quarter.%s 1 3 1",
                "quarter.% 1 3 1",
                "LIST",
                "quarter.1",
                "nonexistent.raw",
                ".",
                "..",
                "/dev/zero",
                "/nonexistent/x.raw",
                "%d 1 3 1",
                "",
            ],
        ),
    ]
}

#[test]
fn nrrd_mutations() {
    let _g = serial();
    with_watchdog(|| {
        let mut run = Run::new("nrrd");
        let fields = nrrd_fields();
        // Attached, gzip: BallBinary30x30x30_gz.nrrd.
        let ball = std::fs::read(data("scalar/BallBinary30x30x30_gz.nrrd")).unwrap();
        let split = ball.windows(2).position(|w| w == b"\n\n").unwrap() + 2;
        let (ball_head, ball_data) = (String::from_utf8(ball[..split - 1].to_vec()).unwrap(), ball[split..].to_vec());
        let dir = scratch();
        for i in 0..cases(450) {
            let seed = seed_of("nrrd.gz", i);
            let mut rng = Rng(seed);
            let mut b;
            let what;
            if rng.chance(60) {
                let (w, head) = split_mutation(mutate_header(&mut rng, &ball_head, ": ", &fields));
                b = head.into_bytes();
                b.extend(b"\n\n");
                b.extend(&ball_data);
                what = w;
            } else {
                b = ball.clone();
                what = mutate_bytes(&mut rng, &mut b, split + 64);
            }
            let p = dir.path().join("BallBinary30x30x30_gz.nrrd");
            std::fs::write(&p, &b).unwrap();
            run.case(seed, &what, "BallBinary30x30x30_gz.nrrd", b.len().max(30 * 30 * 30 * 2), || load(&p));
        }
        // Detached: headsq's header over 3 of its slices.
        let head = std::fs::read_to_string(data("scalar/headsq/quarter.nhdr"))
            .unwrap()
            .replace("sizes: 64 64 93", "sizes: 64 64 3")
            .replace("quarter.%d 1 93 1", "quarter.%d 1 3 1");
        let slices: Vec<Vec<u8>> = (1..=3).map(|k| std::fs::read(data(&format!("scalar/headsq/quarter.{k}"))).unwrap()).collect();
        let dir = scratch();
        for i in 0..cases(450) {
            let seed = seed_of("nrrd.nhdr", i);
            let mut rng = Rng(seed);
            for (k, s) in slices.iter().enumerate() {
                std::fs::write(dir.path().join(format!("quarter.{}", k + 1)), s).unwrap();
            }
            let mut text = head.clone();
            let what = if rng.chance(80) {
                let (w, h) = split_mutation(mutate_header(&mut rng, &head, ": ", &fields));
                text = h;
                w
            } else {
                let k = rng.below(3);
                let mut s = slices[k].clone();
                let w = mutate_bytes(&mut rng, &mut s, usize::MAX);
                std::fs::write(dir.path().join(format!("quarter.{}", k + 1)), &s).unwrap();
                format!("quarter.{}: {w}", k + 1)
            };
            if text.contains("LIST") && rng.chance(70) {
                text.push_str("\nquarter.1\nquarter.2\nquarter.3");
            }
            let p = dir.path().join("quarter.nhdr");
            std::fs::write(&p, &text).unwrap();
            run.case(seed, &what, "quarter.nhdr", text.len() + 3 * 8192, || load(&p));
        }
        run.finish();
    });
}

fn mha_fields() -> Vec<(&'static str, &'static [&'static str])> {
    vec![
        ("ObjectType", &["Image", "Mesh", ""]),
        ("NDims", &["3", "2", "4", "0", "-1", "18446744073709551616"]),
        (
            "DimSize",
            &["48 62 42", "8 6 5", "4096 4096 4096", "65536 65536 65536", "0 1 1", "18446744073709551615 2 2", "1 2", "8 6 -5", "nan 1 1"],
        ),
        ("ElementType", &["MET_UCHAR", "MET_SHORT", "MET_FLOAT", "MET_DOUBLE", "MET_UINT", "MET_LONG", "MET_FLOAT_ARRAY", "", "met_char"]),
        ("ElementSpacing", &["4 4 4", "nan nan nan", "0 0 0", "-1 1 1", "1 1", "inf 1 1", "1e308 1 1"]),
        ("ElementSize", &["4 4 4", "nan 1 1", "1"]),
        ("ElementByteOrderMSB", &["True", "False", "1", "0", "maybe", ""]),
        ("BinaryDataByteOrderMSB", &["True", "False"]),
        ("CompressedData", &["True", "False", "yes"]),
        ("CompressedDataSize", &["1", "0", "18446744073709551615", "-1"]),
        ("HeaderSize", &["0", "-1", "-2", "1", "100000", "18446744073709551615", "9223372036854775807"]),
        ("ElementNumberOfChannels", &["1", "3", "0", "18446744073709551615"]),
        (
            "ElementDataFile",
            &[
                "LOCAL",
                "HeadMRVolume.raw",
                "data.raw",
                "LIST",
                "slice%03d.raw 1 5 1",
                "nonexistent.raw",
                ".",
                "..",
                "/dev/zero",
                "/nonexistent/x",
                "a b",
                "",
            ],
        ),
    ]
}

#[test]
fn metaimage_mutations() {
    let _g = serial();
    with_watchdog(|| {
        let mut run = Run::new("metaimage");
        let fields = mha_fields();
        // .mhd + .raw: HeadMRVolume.
        let mhd = std::fs::read_to_string(data("scalar/HeadMRVolume.mhd")).unwrap();
        let raw = std::fs::read(data("scalar/HeadMRVolume.raw")).unwrap();
        let dir = scratch();
        for i in 0..cases(350) {
            let seed = seed_of("metaimage.mhd", i);
            let mut rng = Rng(seed);
            let mut r = raw.clone();
            let (what, text) = if rng.chance(80) {
                split_mutation(mutate_header(&mut rng, &mhd, " = ", &fields))
            } else {
                (format!("HeadMRVolume.raw: {}", mutate_bytes(&mut rng, &mut r, usize::MAX)), mhd.clone())
            };
            std::fs::write(dir.path().join("HeadMRVolume.raw"), &r).unwrap();
            let p = dir.path().join("HeadMRVolume.mhd");
            std::fs::write(&p, &text).unwrap();
            run.case(seed, &what, "HeadMRVolume.mhd", text.len() + r.len(), || load(&p));
        }
        // .mha built here: 8x6x5 int16, raw and zlib.
        let vals: Vec<u8> = (0..8 * 6 * 5).flat_map(|v: i16| (v * 37 - 500).to_le_bytes()).collect();
        let z = zlib(&vals);
        let raw_head = "ObjectType = Image\nNDims = 3\nDimSize = 8 6 5\nElementType = MET_SHORT\nElementSpacing = 1 1 2\nElementByteOrderMSB = False\nElementDataFile = LOCAL".to_string();
        let z_head = format!(
            "ObjectType = Image\nNDims = 3\nDimSize = 8 6 5\nElementType = MET_SHORT\nElementSpacing = 1 1 2\nElementByteOrderMSB = False\nCompressedData = True\nCompressedDataSize = {}\nElementDataFile = LOCAL",
            z.len()
        );
        for (label, head, body, n) in [("small.mha", &raw_head, &vals, 350), ("small_zlib.mha", &z_head, &z, 400)] {
            for i in 0..cases(n) {
                let seed = seed_of(label, i);
                let mut rng = Rng(seed);
                let mut b;
                let what;
                if rng.chance(55) {
                    let (w, h) = split_mutation(mutate_header(&mut rng, head, " = ", &fields));
                    b = h.into_bytes();
                    b.push(b'\n');
                    b.extend(body.iter());
                    what = w;
                } else {
                    b = head.clone().into_bytes();
                    b.push(b'\n');
                    let hot = b.len() + 16;
                    b.extend(body.iter());
                    what = mutate_bytes(&mut rng, &mut b, hot);
                }
                let p = dir.path().join(label);
                std::fs::write(&p, &b).unwrap();
                run.case(seed, &what, label, b.len().max(vals.len()), || load(&p));
            }
        }
        run.finish();
    });
}

/// Offsets of the value of the explicit-VR-little-endian element `tag` in a DICOM file:
/// (offset of its length field, length field width).
fn dicom_element(b: &[u8], group: u16, elem: u16) -> Option<(usize, usize)> {
    let mut tag = group.to_le_bytes().to_vec();
    tag.extend(elem.to_le_bytes());
    let at = b.windows(4).position(|w| w == tag)?;
    let vr = b.get(at + 4..at + 6)?;
    let long = matches!(vr, b"OB" | b"OW" | b"OF" | b"SQ" | b"UT" | b"UN");
    Some(if long { (at + 8, 4) } else { (at + 6, 2) })
}

#[test]
fn dicom_mutations() {
    let _g = serial();
    with_watchdog(|| {
        let mut run = Run::new("dicom");
        let src = data("scalar/dicom-ct5n");
        let mut names: Vec<String> =
            std::fs::read_dir(&src).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        let files: Vec<Vec<u8>> = names.iter().map(|n| std::fs::read(src.join(n)).unwrap()).collect();
        let total: usize = files.iter().map(Vec::len).sum();
        let holder = scratch();
        let dir = holder.path().join("dicom-ct5n");
        std::fs::create_dir(&dir).unwrap();
        for (n, b) in names.iter().zip(&files) {
            std::fs::write(dir.join(n), b).unwrap();
        }
        // (group, element, name) of the fields a lie is told about.
        const TAGS: &[(u16, u16, &str)] = &[
            (0x0028, 0x0010, "Rows"),
            (0x0028, 0x0011, "Columns"),
            (0x0028, 0x0100, "BitsAllocated"),
            (0x0028, 0x0101, "BitsStored"),
            (0x0028, 0x0102, "HighBit"),
            (0x0028, 0x0103, "PixelRepresentation"),
            (0x0028, 0x0002, "SamplesPerPixel"),
            (0x7FE0, 0x0010, "PixelData"),
            (0x0020, 0x0032, "ImagePositionPatient"),
            (0x0020, 0x0037, "ImageOrientationPatient"),
            (0x0028, 0x0030, "PixelSpacing"),
            (0x0028, 0x1053, "RescaleSlope"),
            (0x0002, 0x0010, "TransferSyntaxUID"),
            (0x0002, 0x0000, "FileMetaInformationGroupLength"),
        ];
        for i in 0..cases(120) {
            let seed = seed_of("dicom", i);
            let mut rng = Rng(seed);
            let k = rng.below(files.len());
            let mut b = files[k].clone();
            let what = match rng.below(3) {
                0 => {
                    let (g, e, tag) = *rng.pick(TAGS);
                    match dicom_element(&b, g, e) {
                        Some((at, width)) if rng.chance(50) => {
                            // A length lie.
                            let v = *rng.pick(WORDS);
                            b[at..at + width].copy_from_slice(&v.to_le_bytes()[..width]);
                            format!("{}: {tag} length = {v:#x}", names[k])
                        }
                        Some((at, width)) => {
                            // A value change (the first bytes of the value).
                            let v = *rng.pick(&[0u16, 1, 2, 3, 7, 8, 9, 15, 16, 17, 32, 64, 0x7FFF, 0xFFFF, 0x3030, 0x2D2D]);
                            let start = at + width;
                            if start + 2 <= b.len() {
                                b[start..start + 2].copy_from_slice(&v.to_le_bytes());
                            }
                            format!("{}: {tag} value starts {v:#x}", names[k])
                        }
                        None => format!("{}: no {tag}", names[k]),
                    }
                }
                _ => format!("{}: {}", names[k], mutate_bytes(&mut rng, &mut b, 1000)),
            };
            std::fs::write(dir.join(&names[k]), &b).unwrap();
            let name = dir.display().to_string();
            run.case(seed, &what, &name, total + b.len(), || load(&dir));
            std::fs::write(dir.join(&names[k]), &files[k]).unwrap();
        }
        run.finish();
    });
}

// ---------------------------------------------------------------------------
// Presets and --set.

/// TOML values a key is set to: of every type, NaN/inf, huge, nested, long.
fn toml_value(rng: &mut Rng) -> String {
    let fixed = [
        "1",
        "0",
        "-1",
        "16.0",
        "nan",
        "-nan",
        "inf",
        "-inf",
        "1e39",
        "-1e39",
        "1e-46",
        "3.4028236e38",
        "9223372036854775807",
        "9223372036854775808",
        "-9223372036854775808",
        "true",
        "\"shadows\"",
        "\"\"",
        "\"a\\nb\"",
        "[]",
        "[1]",
        "[0, 1, 0]",
        "[nan, 0, 0]",
        "[0, 0, 0]",
        "[1, 2, 3, 4]",
        "[[0.0, 0.0], [1.0, 1.0]]",
        "[[0.5, 0.5], [0.5, 0.5]]",
        "[[1.0, 0.0], [0.0, 1.0]]",
        "[[0.0, 0.0, 0.0, 0.0]]",
        "{}",
        "{ a = 1 }",
        "1979-05-27",
        "'''x'''",
        "\"\\u0000\"",
        "[0, \"a\"]",
        "[[nan, 1.0]]",
        "4096",
        "4097",
        "1025",
        "0.0",
        "-0.0",
        "180.0",
        "[-1000, 3000]",
        "[3000, -1000]",
        "[5, 5]",
    ];
    match rng.below(10) {
        0 => {
            // Long lists: points past the 256 limit, or many.
            let n = *rng.pick(&[255usize, 256, 257, 5000]);
            let pts: Vec<String> = (0..n).map(|k| format!("[{}, 0.5]", k as f64 / n as f64)).collect();
            format!("[{}]", pts.join(", "))
        }
        1 => {
            // Deep nesting.
            let d = *rng.pick(&[10usize, 64, 200, 1000]);
            format!("{}1{}", "[".repeat(d), "]".repeat(d))
        }
        _ => rng.pick(&fixed).to_string(),
    }
}

/// Every preset key (tables' keys dotted), from the preset module's own
/// tables, plus names that are not keys.
fn preset_keys() -> Vec<String> {
    use volwb::preset::{CAMERA_KEYS, KEYS, LIGHTING_KEYS, TRANSFER_KEYS};
    let tables: [(&str, &[&str]); 3] = [("camera", &CAMERA_KEYS), ("transfer", &TRANSFER_KEYS), ("lighting", &LIGHTING_KEYS)];
    let mut keys: Vec<String> = KEYS.iter().filter(|k| tables.iter().all(|(t, _)| t != *k)).map(|k| k.to_string()).collect();
    for (table, table_keys) in tables {
        keys.extend(table_keys.iter().map(|k| format!("{table}.{k}")));
    }
    keys.extend(["nonsense", "camera.nonsense", "camera", "transfer", "stage.x"].map(String::from));
    keys
}

#[test]
fn preset_toml_mutations() {
    let _g = serial();
    with_watchdog(|| {
        let mut run = Run::new("preset_toml");
        let keys = preset_keys();
        let dir_presets = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("presets");
        let mut texts: Vec<String> = std::fs::read_dir(&dir_presets)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .map(|p| std::fs::read_to_string(p).unwrap())
            .collect();
        texts.sort();
        let dir = scratch();
        for i in 0..cases(900) {
            let seed = seed_of("preset_toml", i);
            let mut rng = Rng(seed);
            let base = rng.pick(&texts).clone();
            let (what, bytes) = match rng.below(4) {
                0 | 1 => {
                    // A key set to a value (in its table when dotted).
                    let key = rng.pick(&keys).as_str();
                    let value = toml_value(&mut rng);
                    let text = match key.split_once('.') {
                        Some((table, k)) => format!("{base}\n[{table}]\n{k} = {value}\n"),
                        None => {
                            let mut lines: Vec<String> = base.lines().map(str::to_string).collect();
                            let i = lines.iter().position(|l| l.starts_with(&format!("{key} "))).unwrap_or(0);
                            lines.insert(i, format!("{key} = {value}"));
                            if lines.get(i + 1).is_some_and(|l| l.starts_with(&format!("{key} "))) {
                                lines.remove(i + 1);
                            }
                            lines.join("\n")
                        }
                    };
                    (format!("{key} = {}", value.chars().take(60).collect::<String>()), text.into_bytes())
                }
                2 => {
                    let mut b = base.into_bytes();
                    let w = mutate_bytes(&mut rng, &mut b, usize::MAX);
                    (w, b)
                }
                _ => {
                    let (w, t) = split_mutation(mutate_header(&mut rng, &base, " = ", &[("stage", &[]), ("density", &[]), ("steps", &[])]));
                    (w, t.into_bytes())
                }
            };
            let name = format!("mutated-{i}.toml");
            if rng.chance(25) {
                // Through the file (invalid UTF-8 included).
                let p = dir.path().join(&name);
                std::fs::write(&p, &bytes).unwrap();
                run.case(seed, &what, &name, bytes.len(), || preset::load(&p).map(|_| ()).map_err(|e| e.to_string()));
            } else {
                let text = String::from_utf8_lossy(&bytes).into_owned();
                let path = PathBuf::from(format!("presets/{name}"));
                run.case(seed, &what, &name, bytes.len(), || {
                    preset::from_toml_str(&text, Some(&path)).map(|_| ()).map_err(|e| e.to_string())
                });
            }
        }
        run.finish();
    });
}

/// Control characters escaped as the preset module shows them in a message.
fn escaped(s: &str) -> String {
    s.chars().flat_map(|c| if c.is_control() { c.escape_default().collect::<Vec<_>>() } else { vec![c] }).collect()
}

#[test]
fn preset_set_mutations() {
    let _g = serial();
    with_watchdog(|| {
        let mut run = Run::new("preset_set");
        let keys = preset_keys();
        for i in 0..cases(900) {
            let seed = seed_of("preset_set", i);
            let mut rng = Rng(seed);
            let mut key = rng.pick(&keys).to_string();
            if rng.chance(15) {
                let mut b = key.into_bytes();
                mutate_bytes(&mut rng, &mut b, usize::MAX);
                key = String::from_utf8_lossy(&b).into_owned();
            }
            let value = toml_value(&mut rng);
            let assignment = match rng.below(12) {
                0 => key.clone(),
                1 => format!("{key}=={value}"),
                2 => format!(" {key} = {value} "),
                3 => format!("{key}="),
                _ => format!("{key}={value}"),
            };
            let what = format!("--set {}", assignment.chars().take(80).collect::<String>());
            let shown_key = escaped(assignment.split_once('=').map_or(assignment.as_str(), |(k, _)| k).trim());
            let size = assignment.len();
            run.case(seed, &what, &shown_key, size, || {
                let mut p = RenderParams::default();
                let before = p.clone();
                match preset::apply_set(&mut p, &assignment) {
                    Ok(()) => Ok(()),
                    Err(e) => {
                        assert_eq!(p, before, "a failed --set changed the parameters");
                        Err(e.to_string())
                    }
                }
            });
        }
        run.finish();
    });
}

// ---------------------------------------------------------------------------
// Limits, enforced before anything is allocated.

/// The error of loading `path`, checked to be one line naming `name`, with the peak allocation.
fn load_err(path: &Path, name: &str) -> (String, usize) {
    let (r, peak) = peak_during(|| load_file(path));
    let msg = match r {
        Ok(v) => panic!("{} loaded as {:?}; expected an error", path.display(), v.dims),
        Err(e) => e.to_string(),
    };
    assert!(msg.contains(name) && !msg.contains('\n'), "{msg}");
    (msg, peak)
}

#[test]
fn headers_over_the_limits_or_the_file_are_refused_before_allocating() {
    let _g = serial();
    let dir = scratch();
    let d = dir.path();
    // 4096^3 voxels: over max_voxels (1024^3); the message says how many and the limit.
    std::fs::write(d.join("huge.nrrd"), "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4096 4096 4096\nencoding: raw\n\n0123").unwrap();
    let (msg, peak) = load_err(&d.join("huge.nrrd"), "huge.nrrd");
    assert!(msg.contains("68719476736 voxels") && msg.contains("1073741824") && msg.contains("max_voxels"), "{msg}");
    assert!(peak < 4 * MIB, "{peak}");
    // One axis over max_dim (4096).
    std::fs::write(d.join("long.mha"), "NDims = 3\nDimSize = 5000 1 1\nElementType = MET_UCHAR\nElementDataFile = LOCAL\nxx").unwrap();
    let (msg, _) = load_err(&d.join("long.mha"), "long.mha");
    assert!(msg.contains("5000 voxels") && msg.contains("4096") && msg.contains("max_dim"), "{msg}");
    // Within the limits but more than the file holds: a size error, nothing allocated for it.
    std::fs::write(d.join("lie.nrrd"), "NRRD0004\ntype: double\ndimension: 3\nsizes: 1024 1024 1000\nencoding: raw\n\n0123").unwrap();
    let (msg, peak) = load_err(&d.join("lie.nrrd"), "lie.nrrd");
    assert!(msg.contains("4 bytes of data") && msg.contains("8388608000 bytes"), "{msg}");
    assert!(peak < 4 * MIB, "{peak}");
    let (msg, peak) = load_err(&d.join("v_1024x1024x1000_float64.raw"), "v_1024x1024x1000_float64.raw");
    assert!(msg.contains("No such file"), "{msg}");
    assert!(peak < 4 * MIB, "{peak}");
    std::fs::write(d.join("v_1024x1024x1000_float64.raw"), [0u8; 16]).unwrap();
    let (msg, peak) = load_err(&d.join("v_1024x1024x1000_float64.raw"), "v_1024x1024x1000_float64.raw");
    assert!(msg.contains("16 bytes") && msg.contains("8388608000 bytes"), "{msg}");
    assert!(peak < 4 * MIB, "{peak}");
    // Named RGBA raws and course cubes keep the limits too (a 4097-wide name, over max_dim).
    std::fs::write(d.join("w_4097x1x1_rgba8.raw"), vec![0u8; 4097 * 4]).unwrap();
    let (msg, _) = load_err(&d.join("w_4097x1x1_rgba8.raw"), "w_4097x1x1_rgba8.raw");
    assert!(msg.contains("max_dim"), "{msg}");
}

#[test]
fn decompression_bombs_are_stopped() {
    let _g = serial();
    let dir = scratch();
    let d = dir.path();
    // A gzip stream of 64 MiB of zeros (64 KiB compressed) under a header that says 64^3 bytes:
    // read through take(expected + 1), so the peak stays near the header's size.
    let zeros = vec![0u8; 64 * MIB];
    let bomb = gz(&zeros);
    let mut f = b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 64 64 64\nencoding: gzip\n\n".to_vec();
    f.extend(&bomb);
    std::fs::write(d.join("bomb.nrrd"), &f).unwrap();
    let (msg, peak) = load_err(&d.join("bomb.nrrd"), "bomb.nrrd");
    assert!(msg.contains("more than the 262144 bytes"), "{msg}");
    assert!(peak < 8 * MIB, "{peak}");
    // The same for MetaImage's zlib.
    let mut f = b"NDims = 3\nDimSize = 64 64 64\nElementType = MET_UCHAR\nCompressedData = True\nElementDataFile = LOCAL\n".to_vec();
    f.extend(zlib(&zeros));
    std::fs::write(d.join("bomb.mha"), &f).unwrap();
    let (msg, peak) = load_err(&d.join("bomb.mha"), "bomb.mha");
    assert!(msg.contains("more than the 262144 bytes"), "{msg}");
    assert!(peak < 8 * MIB, "{peak}");
    // A header that claims more than deflate can expand the file to: refused before inflating.
    let mut f = b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 1024 1024 512\nencoding: gzip\n\n".to_vec();
    f.extend(gz(&[0u8; 1000]));
    std::fs::write(d.join("claims.nrrd"), &f).unwrap();
    let (msg, peak) = load_err(&d.join("claims.nrrd"), "claims.nrrd");
    assert!(msg.contains("cannot hold the 536870912 bytes"), "{msg}");
    assert!(peak < 4 * MIB, "{peak}");
    drop(zeros);
}

// ---------------------------------------------------------------------------
// Inputs that found bugs (tests/regressions/<reader>/), each with the error it must give now.

fn regression(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/regressions").join(rel)
}

#[test]
fn regressions() {
    let _g = serial();
    // The pattern's `k * step` overflowed i64 (a panic): now the data file is missing.
    let (msg, _) = load_err(&regression("nrrd/pattern_step_overflow.nhdr"), "pattern_step_overflow.nhdr");
    assert!(msg.contains("No such file") && msg.contains("data file of"), "{msg}");
    // A count of 2^64 files wrapped to 0 (no data files: a division by zero): now too many files.
    let (msg, _) = load_err(&regression("nrrd/pattern_count_wraps.nhdr"), "pattern_count_wraps.nhdr");
    assert!(msg.contains("18446744073709551616 files"), "{msg}");
    // `data file:` empty named the folder itself (read as data): now "not a regular file".
    let (msg, _) = load_err(&regression("nrrd/data_file_is_a_folder.nhdr"), "data_file_is_a_folder.nhdr");
    assert!(msg.contains("not a regular file"), "{msg}");
    // A missing data file's error did not name the header.
    let (msg, _) = load_err(&regression("nrrd/missing_data_file.nhdr"), "missing_data_file.nhdr");
    assert!(msg.contains("missing.raw") && msg.contains("data file of"), "{msg}");
    // 2^31 x 2^31 x 4 RGBA voxels wrapped the byte count to 0, so an empty file matched (a panic).
    let (msg, _) = load_err(&regression("named_raw/v_2147483648x2147483648x4_rgba8.raw"), "v_2147483648x2147483648x4_rgba8.raw");
    assert!(msg.contains("0 bytes"), "{msg}");
    // Found by the nrrd fuzz target: a `data file:` name of binary bytes (a CR among them) made
    // the error two lines; paths in errors are shown with control characters escaped, and cut.
    let (msg, _) = load_err(&regression("nrrd/data_file_name_with_control_bytes.nrrd"), "data_file_name_with_control_bytes.nrrd");
    assert!(!msg.contains('\r') && msg.contains("characters)...") && msg.len() < 800, "{msg}");
    // Found by the dicom fuzz target: a slice of 4 KB whose element said it held 3.2 GB, which
    // dicom-parser reserves before it reads; the lengths are walked first now, and refused.
    let (msg, peak) = load_err(&regression("dicom/element_length_lie"), "element_length_lie");
    assert!(msg.contains("bytes remain"), "{msg}");
    assert!(peak < 16 * MIB, "{peak}");
    // Its second: an SS element of 575 bytes; dicom-parser read 287 values and went on one
    // byte early, into a 2.8 GB length. Lengths must be whole values of a binary VR now.
    let (msg, peak) = load_err(&regression("dicom/odd_length_misaligns_the_parser"), "odd_length_misaligns_the_parser");
    assert!(msg.contains("not a whole number of 2-byte values"), "{msg}");
    assert!(peak < 16 * MIB, "{peak}");
    // Found by the dicom fuzz target (December 24): a deflated data set whose bytes after the
    // pixel data read as an element of 3.2 GB, which the walk left to the parser, as it left every
    // deflated data set. The walk inflates it now (at most 256 MiB) and refuses the length.
    let (msg, peak) = load_err(&regression("dicom/ob_length_past_the_pixels"), "ob_length_past_the_pixels");
    assert!(msg.contains("deflated data set") && msg.contains("3166485692 bytes"), "{msg}");
    assert!(peak < 16 * MIB, "{peak}");
    // Three inputs the dicom fuzz target reported as slow (14 to 24 s under its sanitizer): the
    // same over-reservations; each is now a quick one-line error with a small peak.
    for k in 1..=3 {
        let name = format!("slow_{k}");
        let (_, peak) = load_err(&regression(&format!("dicom/{name}")), &name);
        assert!(peak < 16 * MIB, "{name}: {peak}");
    }
}

/// Found by the `preset_set` fuzz target: a key with carriage returns around
/// its dot (`camera\r\r\r\r\r\r.eye=[1,2\t4`). The fuzz check wanted the
/// error to name the key byte for byte; the parser reads it as TOML does
/// (`camera.eye`), so the error names that key, one line, and nothing changes.
#[test]
fn set_regressions() {
    let text = std::fs::read(regression("preset_set/camera_key_with_carriage_returns.txt")).unwrap();
    let text = String::from_utf8_lossy(&text);
    let mut p = volwb::params::RenderParams::default();
    let before = p.clone();
    let first = text.split('\n').next().unwrap();
    let msg = preset::apply_set(&mut p, first).unwrap_err().to_string();
    assert!(msg.contains("camera.eye") && !msg.contains('\n') && !msg.contains('\r'), "{msg}");
    assert_eq!(p, before);
    // And a key with a control byte and NULs inside a part: named with them escaped.
    let text = std::fs::read(regression("preset_set/key_with_nul_bytes.txt")).unwrap();
    let text = String::from_utf8_lossy(&text);
    let msg = preset::apply_set(&mut p, text.split('\n').next().unwrap()).unwrap_err().to_string();
    assert!(msg.contains("transfer.ir\\u{18}\\u{0}") && !msg.contains('\0'), "{msg}");
    assert_eq!(p, before);
    // Form feeds around a key are trimmed (TOML whitespace); inside it they are named escaped.
    let text = std::fs::read(regression("preset_set/key_with_form_feeds.txt")).unwrap();
    let text = String::from_utf8_lossy(&text);
    let line = text.split('\n').find(|l| l.contains("sw_w_mip")).unwrap();
    let msg = preset::apply_set(&mut p, line).unwrap_err().to_string();
    assert!(msg.contains("unknown key A\\u{c}\\u{c}\\u{c}\\u{c}\\u{c}sw_w_mip"), "{msg}");
    assert_eq!(p, before);
    // An empty dotted part: the assignment is quoted whole, its control characters escaped.
    let text = std::fs::read(regression("preset_set/key_with_an_empty_part.txt")).unwrap();
    let text = String::from_utf8_lossy(&text);
    let line = text.split('\n').find(|l| l.contains("eye")).unwrap();
    let msg = preset::apply_set(&mut p, line).unwrap_err().to_string();
    assert!(msg.contains(". \\u{1f}eye") && msg.contains("empty part"), "{msg}");
    assert_eq!(p, before);
}
