//! A DICOMDIR (PS3.10 §8, PS3.3 F.5): the directory of a DICOM medium, read for its image
//! records and the files they reference.
//!
//! [`parse`] reads the bytes of a DICOMDIR without touching the disk (the fuzz target calls it):
//! the file meta group, then the data set in explicit VR little endian (as PS3.10 requires;
//! implicit VR little endian and explicit big endian are read too), its Directory Record
//! Sequence (0004,1220) item by item. Every length must fit the element, item or file that holds
//! it; nested sequences (icons, codes) are skipped, at most [`MAX_DEPTH`] deep.
//!
//! The records are taken in sequence order (writers emit them depth first: a SERIES record,
//! then its IMAGE records): an IMAGE or RT DOSE record belongs to the SERIES record before it.
//! The offsets (0004,1200 / 0004,1202 / 0004,1400 / 0004,1420) are not followed to read the
//! records; they are only checked, each record once (a visited set): one past the end of the file,
//! or a record reached twice (a loop), is an error; offsets that point at no record are counted
//! for a warning. Records whose RecordInUseFlag (0004,1410) is 0 are skipped, as are the leaves
//! that are not images (SR DOCUMENT, PRESENTATION, RT PLAN, ...), which are counted by type.
//!
//! [`read`] then finds each Referenced File ID (0004,1500) (components separated by `\`, relative
//! to the DICOMDIR's folder) on disk: the exact path, else each component matched without regard
//! to case (and to an ISO 9660 `;1` version or a trailing `.`), as media written on one system and
//! copied on another have them. A series with a missing file is left out with a warning; when
//! no series is complete, the first missing file is the error.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::ffi::OsString;

use super::*;

/// The SOP class of a DICOMDIR (Media Storage Directory Storage).
pub const DICOMDIR_CLASS: &str = "1.2.840.10008.1.3.10";
/// Deeper nesting inside a record than real files have; deeper is refused.
pub const MAX_DEPTH: usize = 32;
/// The largest DICOMDIR read (a medium of some 100 000 images).
pub const MAX_DICOMDIR_BYTES: u64 = 64 << 20;
/// Most components of a Referenced File ID (PS3.10 allows 8; a few more are accepted).
const MAX_COMPONENTS: usize = 16;
/// Folders above a file searched for the DICOMDIR that lists it (a file ID has at most 8
/// components, so the file lies at most 7 folders below its DICOMDIR).
const MAX_LEVELS_UP: usize = 8;

const ITEM: (u16, u16) = (0xFFFE, 0xE000);
const ITEM_END: (u16, u16) = (0xFFFE, 0xE00D);
const SEQUENCE_END: (u16, u16) = (0xFFFE, 0xE0DD);
const UNDEFINED: u32 = 0xFFFF_FFFF;
const FIRST_RECORD: (u16, u16) = (0x0004, 0x1200);
const LAST_RECORD: (u16, u16) = (0x0004, 0x1202);
const RECORD_SEQUENCE: (u16, u16) = (0x0004, 0x1220);
const NEXT_RECORD: (u16, u16) = (0x0004, 0x1400);
const IN_USE: (u16, u16) = (0x0004, 0x1410);
const LOWER_RECORD: (u16, u16) = (0x0004, 0x1420);
const RECORD_TYPE: (u16, u16) = (0x0004, 0x1430);
const FILE_ID: (u16, u16) = (0x0004, 0x1500);
const SERIES_UID: (u16, u16) = (0x0020, 0x000E);
const SERIES_NUM: (u16, u16) = (0x0020, 0x0011);
const MODALITY_TAG: (u16, u16) = (0x0008, 0x0060);
const DESCRIPTION: (u16, u16) = (0x0008, 0x103E);

/// One directory record, as read.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Record {
    /// Where its item starts in the file (what the offsets of other records name).
    pub offset: usize,
    /// DirectoryRecordType: `PATIENT`, `STUDY`, `SERIES`, `IMAGE`, `RT DOSE`, `SR DOCUMENT`, ...
    pub kind: String,
    /// OffsetOfTheNextDirectoryRecord and OffsetOfReferencedLowerLevelDirectoryEntity (0: none).
    pub next: u32,
    pub lower: u32,
    /// RecordInUseFlag is not 0 (absent: in use).
    pub in_use: bool,
    /// ReferencedFileID, its components (empty: none).
    pub file_id: Vec<String>,
    /// A SERIES record's keys.
    pub series_uid: String,
    pub modality: String,
    pub description: String,
    pub series_number: Option<i64>,
}

/// A DICOMDIR's records.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Directory {
    /// In sequence order.
    pub records: Vec<Record>,
    /// Offsets (of the root and of records) that point at no record's start.
    pub offset_misses: usize,
}

/// A SERIES record and the image files under it, in sequence order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SeriesRecord {
    /// `None`: image records before any SERIES record.
    pub series: Option<Record>,
    /// The Referenced File IDs of its IMAGE and RT DOSE records.
    pub files: Vec<Vec<String>>,
}

impl SeriesRecord {
    /// `series 2 "axial" (CT, UID 1.2.3)`, for warnings.
    pub fn name(&self) -> String {
        let Some(s) = &self.series else { return "the image records before any SERIES record".to_owned() };
        let mut text = "series".to_owned();
        if let Some(n) = s.series_number {
            text.push_str(&format!(" {n}"));
        }
        if !s.description.is_empty() {
            text.push_str(&format!(" {:?}", crate::text::one_line(&s.description)));
        }
        let mut what = Vec::new();
        if !s.modality.is_empty() {
            what.push(s.modality.clone());
        }
        what.push(if s.series_uid.is_empty() { "no UID".to_owned() } else { format!("UID {}", s.series_uid) });
        format!("{text} ({})", what.join(", "))
    }
}

/// Record types whose files are read as images.
const IMAGE_RECORDS: [&str; 2] = ["IMAGE", "RT DOSE"];

impl Directory {
    /// The records grouped by SERIES record (sequence order), and the counts of the leaves that
    /// were skipped, by type (not images, without a file ID, not in use).
    pub fn series(&self) -> (Vec<SeriesRecord>, BTreeMap<String, usize>) {
        let mut out: Vec<SeriesRecord> = Vec::new();
        let mut skipped = BTreeMap::new();
        let mut current: Option<usize> = None;
        for r in &self.records {
            if !r.in_use {
                *skipped.entry("not in use".to_owned()).or_insert(0) += 1;
                continue;
            }
            match r.kind.as_str() {
                "PATIENT" | "STUDY" => current = None,
                "SERIES" => {
                    out.push(SeriesRecord { series: Some(r.clone()), files: Vec::new() });
                    current = Some(out.len() - 1);
                }
                k if IMAGE_RECORDS.contains(&k) && !r.file_id.is_empty() => {
                    let at = match current {
                        Some(at) => at,
                        None => {
                            out.push(SeriesRecord::default());
                            current = Some(out.len() - 1);
                            out.len() - 1
                        }
                    };
                    out[at].files.push(r.file_id.clone());
                }
                k if IMAGE_RECORDS.contains(&k) => *skipped.entry(format!("{k} without a ReferencedFileID")).or_insert(0) += 1,
                "" => *skipped.entry("without a DirectoryRecordType".to_owned()).or_insert(0) += 1,
                k => *skipped.entry(crate::text::one_line(k)).or_insert(0) += 1,
            }
        }
        (out, skipped)
    }
}

#[derive(Clone, Copy)]
struct Syntax {
    explicit: bool,
    big_endian: bool,
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    syntax: Syntax,
}

/// One element's header: tag, VR (explicit syntaxes), value length.
struct Header {
    tag: (u16, u16),
    vr: Option<[u8; 2]>,
    len: u32,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, end: usize) -> Result<&'a [u8], String> {
        let why = if end == self.bytes.len() {
            "the file ends inside an element header"
        } else {
            "an element header runs past the end of its record"
        };
        let stop = self.pos.checked_add(n).filter(|&e| e <= end).ok_or(why)?;
        let out = &self.bytes[self.pos..stop];
        self.pos = stop;
        Ok(out)
    }

    fn u16(&mut self, end: usize) -> Result<u16, String> {
        let b = self.take(2, end)?;
        Ok(if self.syntax.big_endian { u16::from_be_bytes([b[0], b[1]]) } else { u16::from_le_bytes([b[0], b[1]]) })
    }

    fn u32(&mut self, end: usize) -> Result<u32, String> {
        let b = self.take(4, end)?;
        let a = [b[0], b[1], b[2], b[3]];
        Ok(if self.syntax.big_endian { u32::from_be_bytes(a) } else { u32::from_le_bytes(a) })
    }

    fn header(&mut self, end: usize) -> Result<Header, String> {
        let tag = (self.u16(end)?, self.u16(end)?);
        if tag.0 == 0xFFFE || !self.syntax.explicit {
            return Ok(Header { tag, vr: None, len: self.u32(end)? });
        }
        let vr = self.take(2, end)?;
        let vr = [vr[0], vr[1]];
        let len = if crate::volume::formats::dicom_lengths::has_long_length(&vr) {
            self.take(2, end)?;
            self.u32(end)?
        } else {
            self.u16(end)? as u32
        };
        Ok(Header { tag, vr: Some(vr), len })
    }

    /// The `len` bytes of a value that must end by `end`.
    fn value(&mut self, h: &Header, end: usize) -> Result<&'a [u8], String> {
        let remaining = end - self.pos;
        if h.len as usize > remaining {
            return Err(format!(
                "element ({:04X},{:04X}) says it holds {} bytes, but only {remaining} bytes remain",
                h.tag.0, h.tag.1, h.len
            ));
        }
        self.take(h.len as usize, end)
    }

    /// Skips the value of `h` (a defined length, or items up to a sequence delimiter).
    fn skip(&mut self, h: &Header, end: usize, depth: usize) -> Result<(), String> {
        if h.len != UNDEFINED {
            return self.value(h, end).map(|_| ());
        }
        if depth >= MAX_DEPTH {
            return Err(format!("sequences nested deeper than {MAX_DEPTH}"));
        }
        loop {
            let item = self.header(end)?;
            match item.tag {
                SEQUENCE_END => return Ok(()),
                ITEM if item.len == UNDEFINED => self.elements(end, depth + 1, &mut |_, _| Ok(()))?,
                ITEM => {
                    self.value(&item, end)?;
                }
                t => return Err(format!("({:04X},{:04X}) where a sequence item should be", t.0, t.1)),
            }
        }
    }

    /// The elements of an item up to `end` (a defined length) or to the item end marker when
    /// `end` is the file's end and one comes; each top-level element's value is given to `each`
    /// (nested sequences are skipped).
    fn elements(
        &mut self,
        end: usize,
        depth: usize,
        each: &mut dyn FnMut((u16, u16), &'a [u8]) -> Result<(), String>,
    ) -> Result<(), String> {
        while self.pos < end {
            let h = self.header(end)?;
            if h.tag == ITEM_END {
                return Ok(());
            }
            let sequence = h.len == UNDEFINED || h.vr == Some(*b"SQ");
            if sequence {
                if h.len == UNDEFINED {
                    self.skip(&h, end, depth)?;
                } else {
                    self.value(&h, end)?;
                }
                continue;
            }
            let v = self.value(&h, end)?;
            each(h.tag, v)?;
        }
        Ok(())
    }
}

fn text_of(v: &[u8]) -> String {
    String::from_utf8_lossy(v).trim_matches(['\0', ' ']).to_owned()
}

/// A UL or US value (by its length: implicit VR does not say which).
fn number_of(tag: (u16, u16), v: &[u8], big_endian: bool, at: usize) -> Result<u32, String> {
    match v.len() {
        4 => {
            let a = [v[0], v[1], v[2], v[3]];
            Ok(if big_endian { u32::from_be_bytes(a) } else { u32::from_le_bytes(a) })
        }
        2 => Ok(if big_endian { u16::from_be_bytes([v[0], v[1]]) } else { u16::from_le_bytes([v[0], v[1]]) } as u32),
        n => Err(format!(
            "the record at offset {at}: ({:04X},{:04X}) holds {n} bytes; expected a 4-byte offset or a 2-byte flag",
            tag.0, tag.1
        )),
    }
}

/// The components of a Referenced File ID, checked: none empty, `.` or `..`, and none holding a
/// `/`, `:` or NUL (a file ID names a file below the DICOMDIR's folder, never above it).
fn file_id_of(v: &[u8], at: usize) -> Result<Vec<String>, String> {
    let text = text_of(v);
    if text.is_empty() {
        return Ok(Vec::new());
    }
    let parts: Vec<String> = text.split('\\').map(|c| c.trim_matches(['\0', ' ']).to_owned()).collect();
    let bad = |why: &str| Err(format!("the record at offset {at}: ReferencedFileID {:?} {why}", crate::text::one_line(&parts.join("\\"))));
    if parts.len() > MAX_COMPONENTS {
        return bad(&format!("has {} components; expected at most {MAX_COMPONENTS}", parts.len()));
    }
    for c in &parts {
        if c.is_empty() || c == "." || c == ".." {
            return bad("has an empty, \".\" or \"..\" component");
        }
        if c.chars().any(|ch| ch == '/' || ch == ':' || ch.is_control()) {
            return bad("has a component with '/', ':' or a control character");
        }
    }
    Ok(parts)
}

/// The records of the DICOMDIR `bytes`, or why they cannot be read (one line, without the path).
pub fn parse(bytes: &[u8]) -> Result<Directory, String> {
    if bytes.get(128..132) != Some(b"DICM") {
        return Err("not a DICOM file (no DICM after the 128-byte preamble); a DICOMDIR is one".into());
    }
    let end = bytes.len();
    let mut r = Reader { bytes, pos: 132, syntax: Syntax { explicit: true, big_endian: false } };
    let (mut class, mut syntax) = (String::new(), String::new());
    while r.bytes.get(r.pos..r.pos + 2) == Some(&[0x02, 0x00]) {
        let h = r.header(end)?;
        let v = r.value(&h, end)?;
        match h.tag {
            (0x0002, 0x0002) => class = text_of(v),
            (0x0002, 0x0010) => syntax = text_of(v),
            _ => {}
        }
    }
    if !class.is_empty() && class != DICOMDIR_CLASS {
        return Err(format!("its MediaStorageSOPClassUID is {}, not a DICOMDIR's ({DICOMDIR_CLASS})", crate::text::one_line(&class)));
    }
    r.syntax = match syntax.as_str() {
        "" | "1.2.840.10008.1.2.1" => Syntax { explicit: true, big_endian: false },
        "1.2.840.10008.1.2" => Syntax { explicit: false, big_endian: false },
        "1.2.840.10008.1.2.2" => Syntax { explicit: true, big_endian: true },
        other => {
            return Err(format!(
                "a DICOMDIR in transfer syntax {}; expected explicit VR little endian (1.2.840.10008.1.2.1)",
                crate::text::one_line(other)
            ));
        }
    };
    let be = r.syntax.big_endian;
    let (mut first, mut last, mut records, mut seen_sequence) = (0u32, 0u32, Vec::new(), false);
    while r.pos < end {
        let h = r.header(end)?;
        match h.tag {
            FIRST_RECORD | LAST_RECORD => {
                let v = r.value(&h, end)?;
                let n = number_of(h.tag, v, be, 0)?;
                if h.tag == FIRST_RECORD { first = n } else { last = n }
            }
            RECORD_SEQUENCE if !seen_sequence => {
                seen_sequence = true;
                records = read_records(&mut r, &h, end)?;
            }
            _ => r.skip(&h, end, 0)?,
        }
    }
    if !seen_sequence {
        return Err("no DirectoryRecordSequence (0004,1220)".into());
    }
    let offset_misses = check_offsets(&records, first, last, end)?;
    Ok(Directory { records, offset_misses })
}

/// The items of the Directory Record Sequence `h`, each a record.
fn read_records(r: &mut Reader<'_>, h: &Header, end: usize) -> Result<Vec<Record>, String> {
    let seq_end = if h.len == UNDEFINED {
        end
    } else {
        let remaining = end - r.pos;
        if h.len as usize > remaining {
            return Err(format!("the DirectoryRecordSequence says it holds {} bytes, but only {remaining} bytes remain", h.len));
        }
        r.pos + h.len as usize
    };
    let mut records = Vec::new();
    loop {
        if h.len != UNDEFINED && r.pos == seq_end {
            return Ok(records);
        }
        let offset = r.pos;
        let item = r.header(seq_end)?;
        let item_end = match item.tag {
            SEQUENCE_END if h.len == UNDEFINED => return Ok(records),
            ITEM if item.len == UNDEFINED => seq_end,
            ITEM => {
                let remaining = seq_end - r.pos;
                if item.len as usize > remaining {
                    return Err(format!(
                        "the record at offset {offset} says it holds {} bytes, but only {remaining} bytes remain",
                        item.len
                    ));
                }
                r.pos + item.len as usize
            }
            t => return Err(format!("({:04X},{:04X}) at offset {offset}, where a directory record should be", t.0, t.1)),
        };
        let be = r.syntax.big_endian;
        let mut rec = Record { offset, in_use: true, ..Record::default() };
        r.elements(item_end, 1, &mut |tag, v| {
            match tag {
                NEXT_RECORD => rec.next = number_of(tag, v, be, offset)?,
                LOWER_RECORD => rec.lower = number_of(tag, v, be, offset)?,
                IN_USE => rec.in_use = number_of(tag, v, be, offset)? != 0,
                RECORD_TYPE => rec.kind = text_of(v).to_ascii_uppercase(),
                FILE_ID => rec.file_id = file_id_of(v, offset)?,
                SERIES_UID => rec.series_uid = text_of(v),
                MODALITY_TAG => rec.modality = text_of(v),
                DESCRIPTION => rec.description = text_of(v),
                SERIES_NUM => rec.series_number = text_of(v).parse().ok(),
                _ => {}
            }
            Ok(())
        })?;
        if item.len != UNDEFINED {
            r.pos = item_end;
        }
        records.push(rec);
    }
}

/// The record offsets checked, each record visited once: none past the end of the file, no
/// record reached twice (a loop). Returns how many offsets point at no record's start.
fn check_offsets(records: &[Record], first: u32, last: u32, file_len: usize) -> Result<usize, String> {
    let at: HashMap<usize, usize> = records.iter().enumerate().map(|(k, r)| (r.offset, k)).collect();
    let past = |what: &str, v: u32| -> Result<(), String> {
        if v as usize >= file_len {
            return Err(format!("{what} offset {v} is past the end of the file ({file_len} bytes)"));
        }
        Ok(())
    };
    let mut misses = 0;
    for (name, v) in [("the first record's", first), ("the last record's", last)] {
        if v != 0 {
            past(name, v)?;
            misses += usize::from(!at.contains_key(&(v as usize)));
        }
    }
    for r in records {
        for (name, v) in [("next record", r.next), ("lower-level record", r.lower)] {
            if v != 0 {
                past(&format!("the record at offset {}: its {name}", r.offset), v)?;
                misses += usize::from(!at.contains_key(&(v as usize)));
            }
        }
    }
    // From the root, along next and lower links: each record at most once.
    let mut visited: HashSet<usize> = HashSet::new();
    let mut todo: Vec<(u32, usize)> = if first != 0 { vec![(first, usize::MAX)] } else { Vec::new() };
    while let Some((offset, from)) = todo.pop() {
        let Some(&k) = at.get(&(offset as usize)) else { continue };
        if !visited.insert(k) {
            let from = if from == usize::MAX { "the root".to_owned() } else { format!("the record at offset {from}") };
            return Err(format!("a record offset loop: the record at offset {offset} is reached a second time, from {from}"));
        }
        let r = &records[k];
        for v in [r.next, r.lower] {
            if v != 0 {
                todo.push((v, r.offset));
            }
        }
    }
    Ok(misses)
}

/// Whether a file name is a DICOMDIR's (any case).
pub fn is_dicomdir_name(name: &std::ffi::OsStr) -> bool {
    name.to_str().is_some_and(|n| n.eq_ignore_ascii_case("DICOMDIR"))
}

/// Whether `path` is a DICOMDIR: named so (any case), or a DICOM file whose meta group says it is
/// one.
pub fn is_dicomdir(path: &Path) -> bool {
    if path.file_name().is_some_and(is_dicomdir_name) {
        return true;
    }
    let mut head = Vec::new();
    let read = std::fs::File::open(path).and_then(|f| std::io::Read::read_to_end(&mut std::io::Read::take(f, 1024), &mut head));
    if read.is_err() || head.get(128..132) != Some(b"DICM") {
        return false;
    }
    let uid = DICOMDIR_CLASS.as_bytes();
    head.windows(uid.len() + 1).any(|w| w.starts_with(uid) && !(w[uid.len()].is_ascii_digit() || w[uid.len()] == b'.'))
}

/// The DICOMDIR at the top of the folder `dir` (its name in any case), if any.
pub fn in_folder(dir: &Path) -> Option<PathBuf> {
    for name in ["DICOMDIR", "dicomdir"] {
        let p = dir.join(name);
        if p.is_file() {
            return Some(p);
        }
    }
    std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok())
        .take(MAX_FILES)
        .find(|e| is_dicomdir_name(&e.file_name()) && e.file_type().is_ok_and(|t| t.is_file()))
        .map(|e| e.path())
}

/// A name as file IDs are matched: lower case, without an ISO 9660 version (`;1`) or a trailing
/// dot.
fn match_key(name: &str) -> String {
    let base = match name.rsplit_once(';') {
        Some((b, v)) if !v.is_empty() && v.bytes().all(|c| c.is_ascii_digit()) => b,
        _ => name,
    };
    base.trim_end_matches('.').to_ascii_lowercase()
}

/// The DICOMDIR in the file's folder or up to [`MAX_LEVELS_UP`] folders above whose image records
/// list `file`; `Err` with why when the nearest DICOMDIR found cannot be read.
pub fn set_of(file: &Path) -> Result<Option<PathBuf>, (PathBuf, String)> {
    let Ok(file) = std::path::absolute(file) else { return Ok(None) };
    let mut dir = file.parent();
    let mut below: Vec<String> = file.file_name().map(|n| vec![match_key(&n.to_string_lossy())]).unwrap_or_default();
    for _ in 0..MAX_LEVELS_UP {
        let Some(d) = dir else { break };
        for name in ["DICOMDIR", "dicomdir"] {
            let p = d.join(name);
            if !p.is_file() {
                continue;
            }
            let directory = read_bytes(&p).and_then(|b| parse(&b)).map_err(|e| (p.clone(), e))?;
            let wanted: Vec<String> = below.iter().rev().cloned().collect();
            let listed = directory.records.iter().any(|r| {
                r.in_use
                    && IMAGE_RECORDS.contains(&r.kind.as_str())
                    && r.file_id.len() == wanted.len()
                    && r.file_id.iter().zip(&wanted).all(|(a, b)| match_key(a) == *b)
            });
            if listed {
                return Ok(Some(p));
            }
        }
        if let Some(n) = d.file_name() {
            below.push(match_key(&n.to_string_lossy()));
        }
        dir = d.parent();
    }
    Ok(None)
}

fn read_bytes(path: &Path) -> Result<Vec<u8>, String> {
    let size = std::fs::metadata(path).map_err(|e| e.to_string())?.len();
    if size > MAX_DICOMDIR_BYTES {
        return Err(format!("{size} bytes; a DICOMDIR of at most {} MiB is read", MAX_DICOMDIR_BYTES >> 20));
    }
    std::fs::read(path).map_err(|e| e.to_string())
}

/// Finds file IDs below a folder: the exact path first, else each component without regard to
/// case; each folder listed once.
struct Finder {
    root: PathBuf,
    listings: HashMap<PathBuf, HashMap<String, OsString>>,
}

impl Finder {
    fn find(&mut self, id: &[String]) -> Option<PathBuf> {
        let exact = id.iter().fold(self.root.clone(), |p, c| p.join(c));
        if exact.is_file() {
            return Some(exact);
        }
        let mut at = self.root.clone();
        for c in id {
            let direct = at.join(c);
            if direct.exists() {
                at = direct;
                continue;
            }
            let listing = self.listings.entry(at.clone()).or_insert_with(|| {
                let mut names = HashMap::new();
                for e in std::fs::read_dir(&at).into_iter().flatten().filter_map(|e| e.ok()).take(MAX_FILES) {
                    names.entry(match_key(&e.file_name().to_string_lossy())).or_insert_with(|| e.file_name());
                }
                names
            });
            let name = listing.get(&match_key(c))?.clone();
            at = at.join(name);
        }
        at.is_file().then_some(at)
    }
}

/// What [`read`] found: the image files' slices, and notes (warnings start with `warning: `).
pub(super) struct Read {
    pub(super) slices: Vec<Slice>,
    pub(super) notes: Vec<String>,
}

/// The slices of every complete series that the DICOMDIR `path` lists.
pub(super) fn read(path: &Path) -> Result<Read, FormatError> {
    let bad = |msg: String| header_err(path, msg);
    let bytes = read_bytes(path).map_err(|e| bad(format!("DICOMDIR: {e}")))?;
    let directory = parse(&bytes).map_err(|e| bad(format!("DICOMDIR: {e}")))?;
    let (series, skipped) = directory.series();
    let mut notes = Vec::new();
    let shown = shown_path(path);
    if directory.offset_misses > 0 {
        notes.push(format!(
            "warning: {shown}: {} record offsets point at no record; the records were read in sequence order",
            directory.offset_misses
        ));
    }
    if !skipped.is_empty() {
        let what: Vec<String> = skipped.iter().map(|(k, n)| format!("{n} {k}")).collect();
        notes.push(format!("DICOMDIR: records not read as images: {}", what.join(", ")));
    }
    let count: usize = series.iter().map(|s| s.files.len()).sum();
    if count == 0 {
        let holds = if skipped.is_empty() {
            String::new()
        } else {
            format!(" (it holds {})", skipped.iter().map(|(k, n)| format!("{n} {k}")).collect::<Vec<_>>().join(", "))
        };
        return Err(bad(format!("DICOMDIR: no IMAGE record with a file{holds}")));
    }
    if count > MAX_FILES {
        return Err(bad(format!("DICOMDIR: {count} image records; at most {MAX_FILES} are read")));
    }
    let mut finder = Finder { root: folder_of(path).to_owned(), listings: HashMap::new() };
    let mut files = Vec::new();
    let mut first_missing: Option<(String, String)> = None;
    let mut incomplete = Vec::new();
    for s in &series {
        let found: Vec<Option<PathBuf>> = s.files.iter().map(|id| finder.find(id)).collect();
        let missing: Vec<String> = s.files.iter().zip(&found).filter(|(_, f)| f.is_none()).map(|(id, _)| id.join("\\")).collect();
        if missing.is_empty() {
            files.extend(found.into_iter().flatten());
            continue;
        }
        first_missing.get_or_insert_with(|| (missing[0].clone(), s.name()));
        incomplete.push(format!(
            "{}: {} of its {} files missing, the first {}",
            s.name(),
            missing.len(),
            s.files.len(),
            crate::text::one_line(&missing[0])
        ));
    }
    let under = shown_path(&finder.root);
    if files.is_empty() {
        let (id, name) = first_missing.unwrap_or_default();
        return Err(bad(format!(
            "DICOMDIR: the file {} of {name} is missing (not under {under}, in any case)",
            crate::text::one_line(&id)
        )));
    }
    if !incomplete.is_empty() {
        notes.push(format!(
            "warning: {shown}: {} series could not be read (files missing under {under}): {}",
            incomplete.len(),
            incomplete.join("; ")
        ));
    }
    files.sort();
    files.dedup();
    let slices = read_slices(&files)?;
    if slices.is_empty() {
        let holds = kinds_held(&files, "they hold");
        return Err(bad(format!("DICOMDIR: no DICOM image among its {} referenced files{holds}", files.len())));
    }
    if slices.len() < files.len() {
        notes.push(format!("DICOMDIR: {} of its {} referenced files hold no image", files.len() - slices.len(), files.len()));
    }
    Ok(Read { slices, notes })
}
