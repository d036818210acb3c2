//! Issue 26's DICOM series: choosing one of a folder's series (`--series N|UID` on the
//! commands and the workbench's command line), the warnings of uneven, missing and tilted
//! slices as the CLI prints them, and PALETTE COLOR images as the CLI and workbench open them.
//! The files are pydicom-written (`data/dicom-tests/make_dicom_series.py`).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use volwb::app::start::{StartArgs, options_from_cli};
use volwb::volume::load::load;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/dicom-tests").join(name)
}

fn volwb(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_volwb")).args(args).output().expect("run volwb")
}

/// `volwb render --cpu` of `volume` (with `extra`), 16 x 16: its exit code and stderr.
fn render(volume: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.png");
    let mut args = vec!["render", "--cpu", "--size", "16x16", "--volume", volume.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend(extra);
    let o = volwb(&args);
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
}

const ROOT: &str = "1.2.826.0.1.3680043.8.498.7726.1";

#[test]
fn render_opens_the_series_asked_for_by_number_or_uid() {
    let two = data("series/two");
    // Without --series: the largest (4 slices), the others named.
    let (code, err) = render(&two, &[]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("DICOM series 2 of 3, UID 1.2.826.0.1.3680043.8.498.7726.1.1: 4 slices"), "{err}");
    assert!(err.contains("2 other series in the folder (--series N or UID opens one): 1: CT \"scout\" 8 x 8 x 2 (2 files)"), "{err}");
    let (code, err) = render(&two, &["--series", "1"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains(&format!("DICOM series 1 of 3, UID {ROOT}.2: 2 slices")), "{err}");
    let (code, err) = render(&two, &["--series", &format!("{ROOT}.2")]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("DICOM series 1 of 3"), "{err}");
    // The 4 x 4 series shares its UID with the 8 x 8 one: by number only.
    let (code, err) = render(&two, &["--series", "3"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("DICOM series 3 of 3"), "{err}");
}

#[test]
fn a_bad_series_is_one_line_listing_the_series_found() {
    let two = data("series/two");
    for (bad, says) in [
        ("7", "--series 7: no such series"),
        ("1.2.3", "--series 1.2.3: no such series"),
        (&format!("{ROOT}.1"), "that UID holds 2 series"),
    ] {
        let (code, err) = render(&two, &["--series", bad]);
        assert_eq!(code, Some(2), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with(&format!("volwb: {}: ", two.display())) && err.contains(says), "{err}");
        assert!(
            err.contains(&format!(
                "the folder holds 3 series: 1: CT \"scout\" 8 x 8 x 2 (2 files), UID {ROOT}.2; 2: CT \"axial\" 8 x 8 x 4 (4 files), UID {ROOT}.1; 3: CT \"axial\" 4 x 4 x 1 (1 file), UID {ROOT}.1"
            )),
            "{err}"
        );
    }
    let house = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/house64");
    let (code, err) = render(&house, &["--series", "1"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--series 1 picks a series of a DICOM folder"), "{err}");
}

#[test]
fn the_workbench_command_line_opens_the_series_by_its_first_file() {
    let two = data("series/two").display().to_string();
    let args = |series: &str| StartArgs { volume: Some(two.clone()), series: Some(series.to_owned()), ..StartArgs::default() };
    let options = options_from_cli(args("1")).unwrap();
    assert_eq!(Path::new(&options.volume), data("series/two/b1.dcm"));
    assert_eq!(load(&options.volume).unwrap().dims, [8, 8, 2]);
    let err = options_from_cli(args("0")).unwrap().start_error.expect("shown over the default volume");
    assert!(err.contains("--series 0: no such series; the folder holds 3 series") && !err.contains('\n'), "{err}");
}

#[test]
fn geometry_warnings_name_the_folder_and_the_numbers() {
    let (code, err) = render(&data("series/uneven"), &[]);
    assert_eq!(code, Some(0), "{err}");
    let folder = data("series/uneven").display().to_string();
    let line = err.lines().find(|l| l.starts_with("warning: ") && l.contains("uneven")).unwrap_or_else(|| panic!("{err}"));
    assert!(line.starts_with(&format!("warning: {folder}: uneven slice spacing: gaps from 0.8000 mm")), "{line}");
    assert!(line.contains("stacked 1.0000 mm apart (the mean spacing)"), "{line}");
    let (_, err) = render(&data("series/missing"), &[]);
    assert!(err.contains("about 1 slice(s) missing") && err.contains("the widest 2.0000 mm from s3.dcm to s4.dcm"), "{err}");
    let (_, err) = render(&data("series/tilted"), &[]);
    assert!(err.contains("tilted slices (gantry tilt?): the positions step 10.00 degrees off the slice normal"), "{err}");
    // The volume keeps its grid: 0.75 x 0.5 x 2 mm voxels.
    assert_eq!(load(&data("series/tilted").display().to_string()).unwrap().spacing.to_array(), [0.75, 0.5, 2.0]);
}

#[test]
fn palette_colour_opens_as_an_rgba_volume_with_the_tables_colours() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["sc_palette.dcm", "sc_palette16.dcm"] {
        std::fs::copy(data(name), dir.path().join(name)).unwrap();
    }
    // Both files share a series UID but not a pixel format: two series, each opened by its file.
    let v = load(&dir.path().join("sc_palette.dcm").display().to_string()).unwrap();
    assert_eq!((v.kind_name(), v.dims), ("RGBA8", [4, 4, 1]));
    // pydicom's apply_color_lut: pixel 5 is entry 3 = (90, 165, 21); 9 and past the end: entry 7.
    assert_eq!(v.get(1, 1, 0), [90, 165, 21, 126]);
    assert_eq!(v.get(1, 2, 0), [210, 45, 49, 95]);
    assert_eq!(v.get(0, 0, 0), [0, 255, 0, 150]);
    let v = load(&dir.path().join("sc_palette16.dcm").display().to_string()).unwrap();
    assert_eq!(v.get(1, 1, 0), [40, 215, 128, 153]);
}

/// The listing comes with the volume, from the pass that read the folder (the workbench's picker
/// shows it without reading the headers again); other sources have none.
#[test]
fn the_volume_carries_its_folders_series() {
    let v = load(data("series/two").to_str().unwrap()).unwrap();
    let numbers: Vec<(usize, [u32; 3])> = v.dicom_series.iter().map(|s| (s.number, s.dims)).collect();
    assert_eq!(numbers, [(1, [8, 8, 2]), (2, [8, 8, 4]), (3, [4, 4, 1])]);
    let one = load(data("series/two/c1.dcm").to_str().unwrap()).unwrap();
    assert_eq!((one.dims, one.dicom_series.len()), ([4, 4, 1], 3));
    assert!(load("builtin:house64").unwrap().dicom_series.is_empty());
}
