//! Issue 26's DICOMDIR: a medium's directory opens its series as a folder of them does (the same
//! listing, the largest by default, `--series N|UID`), files are found whatever their case, and
//! a missing file, a truncated DICOMDIR or bad record offsets are one line naming the DICOMDIR.
//! The set is pydicom-written (`data/dicom-tests/make_dicomdir.py`): series 1 "axial"
//! 16 x 16 x 5 in PT000000/ST000000/SE000000, series 2 "coronal" 16 x 16 x 3 in .../SE000001.

#[path = "common/harness.rs"]
mod common_harness;

use std::path::{Path, PathBuf};
use std::process::Command;

use egui_kittest::kittest::Queryable;

use volwb::volume::formats::dicom::{self, dicomdir};
use volwb::volume::load::load;

const ROOT: &str = "1.2.826.0.1.3680043.8.498.7726.9";

fn set() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/dicom-tests/dicomdir")
}

fn series_folder(k: usize) -> PathBuf {
    set().join(format!("PT000000/ST000000/SE00000{k}"))
}

fn values(spec: &Path) -> ([u32; 3], Vec<f32>) {
    let v = load(spec.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"));
    (v.dims, v.scalar_data().expect("scalar").values.to_vec())
}

/// The set copied to a new folder, each name passed through `rename` (folders too).
fn copy_set(rename: &dyn Fn(&str) -> String) -> tempfile::TempDir {
    fn walk(from: &Path, to: &Path, rename: &dyn Fn(&str) -> String) {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap().flatten() {
            let name = rename(&e.file_name().to_string_lossy());
            if e.file_type().unwrap().is_dir() {
                walk(&e.path(), &to.join(name), rename);
            } else {
                std::fs::copy(e.path(), to.join(name)).unwrap();
            }
        }
    }
    let dir = tempfile::tempdir().unwrap();
    walk(&set(), dir.path(), rename);
    dir
}

fn error_of(spec: &Path) -> String {
    let msg = match load(spec.to_str().unwrap()) {
        Ok(v) => panic!("expected an error, got a volume {:?}", v.dims),
        Err(e) => e.to_string(),
    };
    assert!(!msg.contains('\n'), "{msg}");
    msg
}

#[test]
fn the_dicomdir_and_its_folder_open_the_largest_series_as_its_folder_does() {
    let plain = values(&series_folder(0));
    assert_eq!(plain.0, [16, 16, 5]);
    // Slice k holds 100 k + row * 16 + column, whatever order the records list them in.
    assert_eq!((plain.1[0], plain.1[16 * 16 * 4 + 17]), (0.0, 417.0));
    for spec in [set().join("DICOMDIR"), set()] {
        assert_eq!(values(&spec), plain, "{}", spec.display());
    }
    let v = load(set().join("DICOMDIR").to_str().unwrap()).unwrap();
    assert!(v.notes.iter().any(|n| n == &format!("DICOM series 1 of 2, UID {ROOT}.1: 5 slices")), "{:?}", v.notes);
    assert!(
        v.notes.iter().any(|n| n.starts_with("1 other series in the DICOMDIR (--series N or UID opens one): 2: CT \"coronal\"")),
        "{:?}",
        v.notes
    );
    let labels: Vec<String> = v.dicom_series.iter().map(dicom::SeriesInfo::label).collect();
    assert_eq!(
        labels,
        [format!("1: CT \"axial\" 16 x 16 x 5 (5 files), UID {ROOT}.1"), format!("2: CT \"coronal\" 16 x 16 x 3 (3 files), UID {ROOT}.2"),]
    );
    assert!(v.dicom_series.iter().all(|s| s.dicomdir.as_deref() == Some(set().join("DICOMDIR").as_path())));
    assert_eq!(dicom::shown(&v.dicom_series, &set().join("DICOMDIR")).unwrap().number, 1);
    // A plain folder of the set lists its own files only.
    assert!(load(series_folder(1).to_str().unwrap()).unwrap().dicom_series.iter().all(|s| s.dicomdir.is_none()));
}

#[test]
fn series_picks_by_number_and_uid_and_a_file_opens_through_its_dicomdir() {
    let coronal = values(&series_folder(1));
    assert_eq!((coronal.0, coronal.1[16 * 16 * 2]), ([16, 16, 3], 1200.0));
    for spec in [set().join("DICOMDIR"), set(), series_folder(0).join("IM000000")] {
        for choice in ["2", &format!("{ROOT}.2")] {
            let chosen = dicom::choose_series(&spec, choice).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(chosen.number, 2);
            // The first file opens its series through the DICOMDIR: the same voxels, and the
            // whole set's listing (the workbench's picker keeps both series).
            let v = load(chosen.first_file.to_str().unwrap()).unwrap();
            assert_eq!((v.dims, v.scalar_data().unwrap().values.to_vec()), coronal);
            assert_eq!(v.dicom_series.len(), 2);
            assert_eq!(dicom::shown(&v.dicom_series, &chosen.first_file).unwrap().number, 2);
        }
    }
    let e = dicom::choose_series(&set(), "3").unwrap_err().to_string();
    let dd = set().join("DICOMDIR").display().to_string();
    assert!(e.starts_with(&format!("{dd}: --series 3: no such series; the DICOMDIR holds 2 series: 1: CT \"axial\"")), "{e}");
    // And on the command line.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.png");
    let o = Command::new(env!("CARGO_BIN_EXE_volwb"))
        .args(["render", "--cpu", "--size", "16x16", "--volume", &dd, "--series", &format!("{ROOT}.2"), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains(&format!("DICOM series 2 of 2, UID {ROOT}.2: 3 slices")), "{err}");
}

#[test]
fn lowercase_files_on_disk_open_by_their_uppercase_ids() {
    let lower = copy_set(&|n| n.to_ascii_lowercase());
    assert!(lower.path().join("dicomdir").is_file() && lower.path().join("pt000000/st000000/se000001/im000002").is_file());
    assert_eq!(values(&lower.path().join("dicomdir")), values(&set()));
    assert_eq!(values(lower.path()), values(&set()));
    // A DICOMDIR by another name is told by its SOP class.
    std::fs::rename(lower.path().join("dicomdir"), lower.path().join("index.dcm")).unwrap();
    assert_eq!(values(&lower.path().join("index.dcm")), values(&set()));
    // ISO 9660 names, as some media show them: a version after the name.
    let versioned = copy_set(&|n| if n.starts_with("IM") { format!("{n};1") } else { n.to_owned() });
    assert_eq!(values(versioned.path()), values(&set()));
}

#[test]
fn a_missing_file_leaves_its_series_out_with_a_warning_or_is_one_line() {
    let dir = copy_set(&|n| n.to_owned());
    std::fs::remove_file(dir.path().join("PT000000/ST000000/SE000000/IM000002")).unwrap();
    let v = load(dir.path().to_str().unwrap()).unwrap();
    assert_eq!(v.dims, [16, 16, 3]);
    let dd = dir.path().join("DICOMDIR").display().to_string();
    let warning = v.notes.iter().find(|n| n.starts_with("warning: ")).unwrap_or_else(|| panic!("{:?}", v.notes));
    assert!(
        warning.starts_with(&format!("warning: {dd}: 1 series could not be read (files missing under {}): ", dir.path().display())),
        "{warning}"
    );
    assert!(
        warning
            .contains(&format!("series 1 (CT, UID {ROOT}.1): 1 of its 5 files missing, the first PT000000\\ST000000\\SE000000\\IM000002")),
        "{warning}"
    );
    assert_eq!(v.dicom_series.len(), 1);
    // A file of the series left out says why.
    let msg = error_of(&dir.path().join("PT000000/ST000000/SE000000/IM000000"));
    assert!(msg.contains("its series is not among those") && msg.contains("IM000002"), "{msg}");
    // No series complete: the first missing file is the error.
    std::fs::remove_file(dir.path().join("PT000000/ST000000/SE000001/IM000000")).unwrap();
    for spec in [dir.path().join("DICOMDIR"), dir.path().to_path_buf()] {
        let msg = error_of(&spec);
        assert!(
            msg.starts_with(&format!("{dd}: DICOMDIR: the file PT000000\\ST000000\\SE000000\\IM000002 of series 1 (CT, UID {ROOT}.1)")),
            "{msg}"
        );
        assert!(msg.contains("is missing (not under"), "{msg}");
    }
}

#[test]
fn a_truncated_dicomdir_is_one_line_naming_it() {
    let bytes = std::fs::read(set().join("DICOMDIR")).unwrap();
    // Every cut of the record sequence is refused by the parse, never read past.
    for cut in 0..bytes.len() {
        assert!(dicomdir::parse(&bytes[..cut]).is_err(), "cut at {cut}");
    }
    let dir = tempfile::tempdir().unwrap();
    let dd = dir.path().join("DICOMDIR");
    for cut in [100, 500, 1000, bytes.len() - 1] {
        std::fs::write(&dd, &bytes[..cut]).unwrap();
        let msg = error_of(&dd);
        assert!(msg.starts_with(&format!("{}: DICOMDIR: ", dd.display())), "{msg}");
        // The folder reads it too, not its files.
        assert_eq!(error_of(dir.path()), msg);
    }
}

/// The image files of the set copied into `dir`.
fn copy_images(dir: &Path) {
    let copy = copy_set(&|n| n.to_owned());
    std::fs::rename(copy.path().join("PT000000"), dir.join("PT000000")).unwrap();
}

/// The offset of the first record's OffsetOfTheNextDirectoryRecord value.
fn first_next_offset(b: &[u8]) -> (usize, u32) {
    let tag = [0x04, 0x00, 0x00, 0x14, b'U', b'L', 4, 0];
    let at = b.windows(8).position(|w| w == tag).unwrap() + 8;
    (at, u32::from_le_bytes(b[at..at + 4].try_into().unwrap()))
}

#[test]
fn record_offsets_past_the_end_or_in_a_loop_are_refused() {
    let bytes = std::fs::read(set().join("DICOMDIR")).unwrap();
    let parsed = dicomdir::parse(&bytes).unwrap();
    let kinds: Vec<&str> = parsed.records.iter().map(|r| r.kind.as_str()).collect();
    assert_eq!(kinds, ["PATIENT", "STUDY", "SERIES", "IMAGE", "IMAGE", "IMAGE", "IMAGE", "IMAGE", "SERIES", "IMAGE", "IMAGE", "IMAGE"]);
    assert_eq!(parsed.offset_misses, 0);
    let (series, skipped) = parsed.series();
    assert_eq!((series.len(), series[1].files.len(), skipped.len()), (2, 3, 0));
    assert_eq!(series[1].files[2], ["PT000000", "ST000000", "SE000001", "IM000002"]);
    let first = parsed.records[0].offset as u32;
    let (at, _) = first_next_offset(&bytes);
    let dir = tempfile::tempdir().unwrap();
    let dd = dir.path().join("DICOMDIR");
    for (value, says) in [
        (first, format!("a record offset loop: the record at offset {first} is reached a second time")),
        (1 << 30, format!("the record at offset {first}: its next record offset 1073741824 is past the end of the file")),
    ] {
        let mut b = bytes.clone();
        b[at..at + 4].copy_from_slice(&value.to_le_bytes());
        std::fs::write(&dd, &b).unwrap();
        let msg = error_of(&dd);
        assert!(msg.starts_with(&format!("{}: DICOMDIR: {says}", dd.display())), "{msg}");
    }
    // An offset into the middle of a record: the records are read in sequence order, with a warning.
    let mut b = bytes.clone();
    b[at..at + 4].copy_from_slice(&(first + 2).to_le_bytes());
    assert_eq!(dicomdir::parse(&b).unwrap().offset_misses, 1);
    std::fs::write(&dd, &b).unwrap();
    copy_images(dir.path());
    let v = load(dd.to_str().unwrap()).unwrap();
    assert!(
        v.notes.iter().any(|n| n.contains("1 record offsets point at no record; the records were read in sequence order")),
        "{:?}",
        v.notes
    );
    // A referenced file ID that climbs out of the folder is refused.
    let mut b = bytes.clone();
    let id = b"PT000000\\ST000000\\SE000000\\IM000000";
    let k = b.windows(id.len()).position(|w| w == id).unwrap();
    b[k..k + 9].copy_from_slice(b"..\\..\\..\\");
    let msg = dicomdir::parse(&b).unwrap_err();
    assert!(msg.contains("has an empty, \".\" or \"..\" component"), "{msg}");
}

/// A DICOMDIR written here: the meta group, then a Directory Record Sequence of undefined
/// length holding `records` (each the bytes of one item's elements, explicit VR little endian).
fn handmade(records: &[Vec<u8>]) -> Vec<u8> {
    fn element(out: &mut Vec<u8>, tag: (u16, u16), vr: &[u8; 2], value: &[u8]) {
        out.extend(tag.0.to_le_bytes());
        out.extend(tag.1.to_le_bytes());
        out.extend(vr);
        out.extend((value.len() as u16).to_le_bytes());
        out.extend(value);
    }
    let mut meta = Vec::new();
    element(&mut meta, (0x0002, 0x0002), b"UI", b"1.2.840.10008.1.3.10");
    element(&mut meta, (0x0002, 0x0010), b"UI", b"1.2.840.10008.1.2.1\0");
    let mut out = vec![0u8; 128];
    out.extend(b"DICM");
    out.extend(meta);
    out.extend([0x04, 0x00, 0x20, 0x12, b'S', b'Q', 0, 0, 0xFF, 0xFF, 0xFF, 0xFF]);
    for r in records {
        out.extend([0xFE, 0xFF, 0x00, 0xE0]);
        out.extend((r.len() as u32).to_le_bytes());
        out.extend(r);
    }
    out.extend([0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0]);
    out
}

#[test]
fn nested_sequences_in_a_record_are_skipped_to_a_bound() {
    // An IMAGE record with an icon sequence of undefined length nested `depth` deep.
    let image = |depth: usize| {
        let mut r = Vec::new();
        r.extend([0x04, 0x00, 0x30, 0x14, b'C', b'S', 6, 0]);
        r.extend(b"IMAGE ");
        r.extend([0x04, 0x00, 0x00, 0x15, b'C', b'S', 4, 0]);
        r.extend(b"A\\B ");
        for _ in 0..depth {
            r.extend([0x88, 0x00, 0x00, 0x02, b'S', b'Q', 0, 0, 0xFF, 0xFF, 0xFF, 0xFF]);
            r.extend([0xFE, 0xFF, 0x00, 0xE0, 0xFF, 0xFF, 0xFF, 0xFF]);
        }
        for _ in 0..depth {
            r.extend([0xFE, 0xFF, 0x0D, 0xE0, 0, 0, 0, 0]);
            r.extend([0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0]);
        }
        r
    };
    let parsed = dicomdir::parse(&handmade(&[image(3)])).unwrap();
    assert_eq!((parsed.records.len(), parsed.records[0].file_id.clone()), (1, vec!["A".to_owned(), "B".to_owned()]));
    let msg = dicomdir::parse(&handmade(&[image(40)])).unwrap_err();
    assert!(msg.contains("sequences nested deeper than 32"), "{msg}");
    // No image record: one line saying what the DICOMDIR holds.
    let report = [0x04, 0x00, 0x30, 0x14, b'C', b'S', 12, 0].iter().copied().chain(*b"SR DOCUMENT ").collect::<Vec<u8>>();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("DICOMDIR"), handmade(&[report])).unwrap();
    let msg = error_of(dir.path());
    assert!(msg.ends_with("DICOMDIR: DICOMDIR: no IMAGE record with a file (it holds 1 SR DOCUMENT)"), "{msg}");
}

/// Found by the `dicom` fuzz target (December 2026): a DICOMDIR cut so that an element header
/// straddles the end of its record, read as a slice of a folder. The length walker read the
/// header past the item's end, then `end - pos` wrapped, it accepted the next length, and
/// `dicom-object` asked for 4 GB. Both readers now refuse it in one line.
#[test]
fn an_element_header_past_the_end_of_its_item_is_refused_not_allocated() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/dicom-tests/fuzz/header-past-item.dcm");
    let bytes = std::fs::read(&file).unwrap();
    let msg = volwb::volume::formats::dicom_lengths::check(&bytes).unwrap_err();
    assert!(msg.contains("the header of element (0020,4933) runs 2 bytes past the end of its item"), "{msg}");
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(&file, dir.path().join("s0")).unwrap();
    let msg = error_of(dir.path());
    assert!(msg.starts_with(&format!("{}: the header of element", dir.path().join("s0").display())), "{msg}");
    assert_eq!(dicomdir::parse(&bytes).unwrap_err(), "an element header runs past the end of its record");
}

/// The workbench's picker lists a DICOMDIR's series and opens the one clicked through it (by its
/// first file), keeping the whole listing.
#[test]
fn the_workbench_picker_opens_a_dicomdirs_series() {
    let dd = set().join("DICOMDIR").display().to_string();
    let options = volwb::app::AppOptions { volume: dd, ..common_harness::test_options(volwb::app::workbench_default_params()) };
    let mut harness = common_harness::harness_with(options, egui::vec2(1024.0, 720.0));
    let dims = |h: &egui_kittest::Harness<'_, volwb::app::WorkbenchApp>| h.state().volumes.info.as_ref().map(|i| i.dims);
    assert_eq!(dims(&harness), Some([16, 16, 5]));
    assert_eq!((harness.state().volumes.series.list.len(), harness.state().volumes.series.shown), (2, Some(1)));
    let idle = |app: &volwb::app::WorkbenchApp| app.volumes.loader.in_progress().is_none();
    harness.get_by_label("DICOM series").click();
    harness.run();
    harness.get_by_label("2: CT coronal 16 x 16 x 3").click();
    harness.step();
    assert!(common_harness::step_until(&mut harness, 400, idle), "the load finishes");
    harness.run();
    assert_eq!(dims(&harness), Some([16, 16, 3]));
    assert_eq!((harness.state().volumes.series.list.len(), harness.state().volumes.series.shown), (2, Some(2)));
    let spec = harness.state().volumes.spec.clone().unwrap();
    assert_eq!(Path::new(&spec), series_folder(1).join("IM000000"));
}
