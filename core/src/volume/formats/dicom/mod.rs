//! DICOM: a folder of single-frame slices of one series, or one multi-frame file
//! (`dicom-object` + `dicom-pixeldata` and the codecs of `dicom-transfer-syntax-registry`).
//!
//! Every file of the folder (not its subfolders) is tried; files that are not DICOM are ignored,
//! but a folder with no DICOM file is an error. A DICOMDIR ([`dicomdir`]: a file named so, a
//! folder with one at its top, or a DICOM file that one lists) is read for the files its image
//! records name instead, and they go through the same grouping, listing and choice. The files are grouped into series ([`series`]:
//! by SeriesInstanceUID, split by image size, pixel format and orientation) and listed; the one
//! with the most slices opens (a DICOM file given alone opens its own series from its folder;
//! `--series` opens one by its first file) and the others are named in the notes. The
//! slices are sorted by ImagePositionPatient projected on the slice normal
//! `cross(row direction, column direction)` of ImageOrientationPatient, ascending; every slice must
//! have the same size, orientation, pixel spacing and pixel format. Each slice's own
//! RescaleSlope/RescaleIntercept are applied (1 and 0 when absent). Voxels that are
//! PixelPaddingValue (or between it and PixelPaddingRangeLimit), in stored units rescaled like
//! the pixels, keep their values but are left out of the range the TF defaults to
//! ([`crate::volume::DisplayHints::default_range`]), with a note that counts them. Spacing: x = PixelSpacing[1]
//! (the column spacing), y = PixelSpacing[0] (the row spacing), z = the mean distance between
//! consecutive slice positions along the normal; uneven, missing and tilted slices are warnings
//! ([`geometry`], notes that start with `warning: `), slices that coincide an error. A single
//! slice takes SliceThickness (else 1) as its z spacing. PALETTE COLOR images go through their
//! lookup tables, plain or segmented ([`segmented`]), into RGBA8 ([`colour`]).
//!
//! A multi-frame file (NumberOfFrames > 1) is a volume of its own: its frames are the slices,
//! placed by the ImagePositionPatient of each frame's PlanePositionSequence in the
//! PerFrameFunctionalGroupsSequence (orientation, pixel spacing and rescale from the shared or
//! per-frame functional groups), or, for RT dose, by GridFrameOffsetVector along the normal from
//! ImagePositionPatient, with DoseGridScaling applied (a note says "values in Gy" when DoseUnits
//! is GY). A multi-frame file without either keeps its frames in stored order, spaced by
//! SpacingBetweenSlices (else SliceThickness, else 1), with a note.
//!
//! Transfer syntaxes ([`TRANSFER_SYNTAXES`]): implicit and explicit VR little endian, explicit VR
//! big endian, deflated explicit VR little endian, RLE lossless, JPEG baseline, extended (12-bit
//! DCT through libjpeg-turbo, [`jpeg12`]) and lossless, JPEG-LS lossless and near-lossless (CharLS, after [`jpegls`] checks each frame's
//! header against the DICOM one), JPEG 2000 (and HTJ2K, through the same OpenJPEG decoder). Any
//! other is refused in one line naming it and its UID before the pixel data is read.
//!
//! Pixel formats: BitsAllocated 1 (packed bits, read as 0 and 1), 8, 16 or 32 with
//! PixelRepresentation 0 (unsigned) or 1 (signed), one sample per pixel. A value is the BitsStored
//! bits of its cell ending at HighBit (the top one its sign when signed): bits outside them, such as
//! overlays, are dropped. Native PixelData must hold Rows x Columns x frames cells (plus one byte
//! of padding to an even length); bytes after the pixel data that are not DICOM elements are
//! dropped with a note. MONOCHROME1 data is kept as stored (low values are what viewers show
//! bright), with a note, and the volume says so ([`crate::volume::DisplayHints::inverted`]): the
//! workbench starts it with an inverted grey ramp.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use dicom_object::{DefaultDicomObject, InMemDicomObject, OpenFileOptions, Tag};
use dicom_pixeldata::{DecodedPixelData, PixelDecoder};

use super::{
    FieldExtras, FormatError, LoadLimits, ScalarField, ScalarType, check_dims, dicom_lengths, header_err, io_err, refuse_infinite,
    sanitize_spacing, shown_path,
};

mod colour;
pub mod dicomdir;
mod geometry;
mod header;
mod jpeg12;
mod jpegls;
mod pixels;
mod segmented;
mod series;
mod syntax;
#[cfg(test)]
mod tests;

use colour::*;
pub use header::is_dicom_file;
use header::*;
use jpeg12::decode_jpeg12;
use jpegls::*;
use pixels::*;
use segmented::expand_segmented;
use series::folder_of;
pub use series::{SeriesInfo, choose_series, list_series, listing, pick, shown};
use syntax::*;
pub use syntax::{Codec, TRANSFER_SYNTAXES, codec_of};

/// Most files of a folder that are tried.
const MAX_FILES: usize = 100_000;

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn name(p: &Path) -> String {
    p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// Where a series' files come from: the files of a folder, or those a DICOMDIR references.
#[derive(Clone, Debug, PartialEq)]
enum Source {
    Folder(PathBuf),
    /// The folder of a file the user named: its files that do not read are left out with a
    /// warning (the named file was read on its own first).
    FolderOfFile(PathBuf),
    /// A file the user named, alone: its series in its folder did not open.
    File(PathBuf),
    Dicomdir(PathBuf),
}

impl Source {
    /// What opening `path` reads: a DICOMDIR (by its name or its SOP class), a folder through the
    /// DICOMDIR at its top, or else its files; a file the DICOMDIR at or above its folder lists
    /// through that DICOMDIR, or else the files of its folder. A DICOMDIR above a file that
    /// cannot be read is a warning, and the folder is read.
    fn of(path: &Path) -> (Source, Vec<String>) {
        if path.is_dir() {
            return (dicomdir::in_folder(path).map_or_else(|| Source::Folder(path.to_owned()), Source::Dicomdir), Vec::new());
        }
        if dicomdir::is_dicomdir(path) {
            return (Source::Dicomdir(path.to_owned()), Vec::new());
        }
        let folder = Source::FolderOfFile(folder_of(path).to_owned());
        match dicomdir::set_of(path) {
            Ok(Some(d)) => (Source::Dicomdir(d), Vec::new()),
            Ok(None) => (folder, Vec::new()),
            Err((d, why)) => {
                (folder, vec![format!("warning: {}: DICOMDIR: {why}; the files of the folder were read instead", shown_path(&d))])
            }
        }
    }

    /// The folder or the DICOMDIR, as messages name it.
    fn path(&self) -> &Path {
        match self {
            Source::Folder(p) | Source::FolderOfFile(p) | Source::File(p) | Source::Dicomdir(p) => p,
        }
    }

    /// `folder` or `DICOMDIR`.
    fn word(&self) -> &'static str {
        match self {
            Source::Folder(_) | Source::FolderOfFile(_) => "folder",
            Source::File(_) => "file",
            Source::Dicomdir(_) => "DICOMDIR",
        }
    }

    /// Its image slices, and notes on what was left out.
    fn read(&self) -> Result<(Vec<Slice>, Vec<String>), FormatError> {
        match self {
            Source::Folder(dir) => read_folder(dir, false),
            Source::FolderOfFile(dir) => read_folder(dir, true),
            Source::File(file) => Ok((read_slices(std::slice::from_ref(file))?, Vec::new())),
            Source::Dicomdir(d) => dicomdir::read(d).map(|r| (r.slices, r.notes)),
        }
    }

    fn dicomdir(&self) -> Option<&Path> {
        match self {
            Source::Folder(_) | Source::FolderOfFile(_) | Source::File(_) => None,
            Source::Dicomdir(p) => Some(p),
        }
    }
}

/// Whether `a` and `b` name the same file: the same path, or the same name and the same
/// canonical path.
fn same_file(a: &Path, b: &Path) -> bool {
    a == b || (a.file_name() == b.file_name() && matches!((std::fs::canonicalize(a), std::fs::canonicalize(b)), (Ok(x), Ok(y)) if x == y))
}

/// Loads the series that the DICOM file `file` belongs to, from its folder or from the DICOMDIR
/// that lists it (as a viewer opens a series from one of its files); a DICOMDIR opens its
/// largest series.
pub fn load_series_of(file: &Path, limits: &LoadLimits) -> Result<ScalarField, FormatError> {
    if dicomdir::is_dicomdir(file) {
        return load_series(&Source::Dicomdir(file.to_owned()), limits, None, Vec::new());
    }
    if read_slice(file)?.is_none() {
        return Err(header_err(file, format!("a DICOM {} without an image (no Rows/Columns)", object_kind(file))));
    }
    let (source, notes) = Source::of(file);
    match load_series(&source, limits, Some(file), notes) {
        Err(series) if matches!(source, Source::FolderOfFile(_)) => {
            // Its series does not assemble in its folder (slices at one position, no
            // orientation to order them by, ...): the file alone, as pydicom reads it, with
            // why its series did not open. Should it fail alone too, the series' error stands.
            let Ok(mut alone) = load_series(&Source::File(file.to_owned()), limits, Some(file), Vec::new()) else { return Err(series) };
            let why = crate::text::one_line(&series.to_string());
            alone.notes.push(format!("warning: {}: opened alone, because its series did not open: {why}", shown_path(file)));
            Ok(alone)
        }
        result => result,
    }
}

/// Loads the largest DICOM series in the folder `dir` (through its DICOMDIR when it has one).
pub fn load(dir: &Path, limits: &LoadLimits) -> Result<ScalarField, FormatError> {
    load_series(&Source::of(dir).0, limits, None, Vec::new())
}

/// Loads the largest series that the DICOMDIR `path` lists.
pub fn load_dicomdir(path: &Path, limits: &LoadLimits) -> Result<ScalarField, FormatError> {
    load_series(&Source::Dicomdir(path.to_owned()), limits, None, Vec::new())
}

/// Every DICOM image file of the folder `dir` (not its subfolders), in name order. A file that
/// does not read is the error (the first in name order), unless `lenient`: then, as when the
/// user named one file of the folder (read on its own first, so its own failure is the error),
/// the files that do not read are left out with a warning naming them, so that an unrelated
/// broken file does not stop the series. An error too when it holds no image, or when no file
/// read and one failed.
fn read_folder(dir: &Path, lenient: bool) -> Result<(Vec<Slice>, Vec<String>), FormatError> {
    let bad = |msg: String| header_err(dir, msg);
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io_err(dir))?
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .map(|e| e.path())
        .take(MAX_FILES + 1)
        .collect();
    if files.len() > MAX_FILES {
        return Err(bad(format!("more than {MAX_FILES} files; expected a folder of one DICOM series")));
    }
    files.sort();
    let (mut slices, mut first_failure, mut failures) = (Vec::new(), None, 0usize);
    for read in read_each(&files) {
        match read {
            Ok(slice) => slices.extend(slice),
            Err(e) if !lenient => return Err(e),
            Err(e) => {
                failures += 1;
                first_failure.get_or_insert(e);
            }
        }
    }
    if slices.is_empty() {
        if let Some(e) = first_failure {
            return Err(e);
        }
        let holds = kinds_held(&files, "it holds");
        return Err(bad(format!("no DICOM image among its {} files{holds}; expected a folder of DICOM slices", files.len())));
    }
    let notes = match first_failure {
        Some(e) => vec![format!(
            "warning: {}: {failures} of its {} files could not be read and were left out (the first: {})",
            shown_path(dir),
            files.len(),
            crate::text::one_line(&e.to_string())
        )],
        None => Vec::new(),
    };
    Ok((slices, notes))
}

/// Loads the series of `source` that holds the file `wanted`, or its largest; `notes` come first.
fn load_series(source: &Source, limits: &LoadLimits, wanted: Option<&Path>, notes: Vec<String>) -> Result<ScalarField, FormatError> {
    let dir = source.path();
    let bad = |msg: String| header_err(dir, msg);
    let (slices, read_notes) = source.read()?;
    let mut notes = notes;
    notes.extend(read_notes);
    let mut groups = series::group(&slices);
    let listed = series::infos(&groups, source.dicomdir());
    let at = match wanted {
        Some(file) => match groups.iter().position(|g| g.iter().any(|s| same_file(&s.path, file))) {
            Some(at) => at,
            // A file of a series that was left out (its DICOMDIR says why).
            None => {
                let why: Vec<&str> = notes.iter().filter(|n| n.starts_with("warning: ")).map(|n| n["warning: ".len()..].trim()).collect();
                return Err(header_err(file, format!("its series is not among those {} lists; {}", shown_path(dir), why.join("; "))));
            }
        },
        None => series::largest(&listed),
    };
    if listed.len() > 1 {
        let mut others: Vec<String> = listed.iter().filter(|i| i.number != at + 1).map(SeriesInfo::label).collect();
        let count = others.len();
        // A folder of many series: the first ten, then how many more (a bad --series lists all).
        if count > 10 {
            others.truncate(10);
            others.push(format!("and {} more", count - 10));
        }
        notes.push(format!("{count} other series in the {} (--series N or UID opens one): {}", source.word(), others.join("; ")));
    }
    let uid = match listed[at].uid.as_str() {
        "" if listed.len() > 1 => format!("{} of {} (no UID)", at + 1, listed.len()),
        "" => "<no UID>".to_owned(),
        u if listed.len() > 1 => format!("{} of {}, UID {u}", at + 1, listed.len()),
        u => u.to_owned(),
    };
    let uid = uid.as_str();
    let chosen: Vec<&Slice> = groups.swap_remove(at);
    let first = chosen[0];
    let codec = codec_of(&first.transfer_syntax).map_err(|e| header_err(&first.path, e))?;
    for s in &chosen {
        if is_dct(s) && (s.bits_stored > 12 || (s.bits_stored > 8 && s.samples != 1)) {
            return Err(header_err(
                &s.path,
                format!(
                    "transfer syntax {} ({}) with BitsStored {} and {} samples per pixel is not supported; DCT JPEG has 8-bit samples, or 12-bit greyscale ones",
                    syntax_name(&s.transfer_syntax),
                    s.transfer_syntax,
                    s.bits_stored,
                    s.samples
                ),
            ));
        }
        let fail = |what: &str| header_err(&s.path, format!("{what} differs from {} in the same series", name(&first.path)));
        if s.transfer_syntax != first.transfer_syntax {
            codec_of(&s.transfer_syntax).map_err(|e| header_err(&s.path, e))?;
        }
        if (s.rows, s.columns) != (first.rows, first.columns) {
            return Err(fail("Rows/Columns"));
        }
        if (s.bits, s.signed, s.samples) != (first.bits, first.signed, first.samples) {
            return Err(fail("the pixel format"));
        }
        check_photometric(s, codec_of(&s.transfer_syntax).map_err(|e| header_err(&s.path, e))?)?;
        if s.samples == 3 && (s.photometric.as_str(), s.planar) != (first.photometric.as_str(), first.planar) {
            return Err(fail("PhotometricInterpretation/PlanarConfiguration"));
        }
        if s.frames == 0 || (s.frames > 1 && chosen.len() > 1) {
            return Err(header_err(
                &s.path,
                format!(
                    "NumberOfFrames {} in a series of {} files; expected one multi-frame file or single-frame slices",
                    s.frames,
                    chosen.len()
                ),
            ));
        }
        let close = |a: &[f64], b: &[f64], tol: f64| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol);
        match (s.orientation, first.orientation) {
            (Some(a), Some(b)) if close(&a, &b, 1e-3) => {}
            (None, None) => {}
            _ => return Err(fail("ImageOrientationPatient")),
        }
        match (s.pixel_spacing, first.pixel_spacing) {
            (Some(a), Some(b)) if close(&a, &b, 1e-4 * a[0].abs().max(1.0)) => {}
            (None, None) => {}
            _ => return Err(fail("PixelSpacing")),
        }
    }
    let stored_type = match (first.bits, first.signed) {
        (1, _) => ScalarType::U8,
        (8, false) => ScalarType::U8,
        (8, true) => ScalarType::I8,
        (16, false) => ScalarType::U16,
        (16, true) => ScalarType::I16,
        (32, false) => ScalarType::U32,
        (32, true) => ScalarType::I32,
        (b, _) => return Err(header_err(&first.path, format!("BitsAllocated {b}; expected 1, 8, 16 or 32"))),
    };
    let depth = if first.frames > 1 { first.frames as u64 } else { chosen.len() as u64 };
    let dims = check_dims(dir, [first.columns as u64, first.rows as u64, depth], limits)?;
    let multi_frame = first.frames > 1;
    let mut planes: Vec<Plane> = if multi_frame {
        frames_of(first, &mut notes)?
    } else {
        chosen.iter().map(|s| Plane { slice: s, frame: 0, position: s.position, slope: s.slope, intercept: s.intercept }).collect()
    };
    let palette = first.photometric == "PALETTE COLOR";
    if palette {
        // The tables index the stored values: no rescale applies.
        planes.iter_mut().for_each(|p| (p.slope, p.intercept) = (1.0, 0.0));
    }
    // Order along the slice normal.
    let z_spacing = if planes.len() == 1 {
        first.thickness.unwrap_or(1.0)
    } else if planes.iter().all(|p| p.position.is_none()) && multi_frame {
        first.spacing_between.or(first.thickness).unwrap_or(1.0)
    } else {
        let o = first.orientation.ok_or_else(|| header_err(&first.path, "no ImageOrientationPatient; cannot order the slices"))?;
        let normal = cross([o[0], o[1], o[2]], [o[3], o[4], o[5]]);
        let len = dot(normal, normal).sqrt();
        if len.is_nan() || len <= 0.5 {
            return Err(header_err(&first.path, format!("ImageOrientationPatient {o:?} has no slice normal (parallel row and column)")));
        }
        let mut keyed = Vec::with_capacity(planes.len());
        for p in &planes {
            let at = p.position.ok_or_else(|| header_err(&p.slice.path, "no ImagePositionPatient; cannot order the slices"))?;
            keyed.push((dot(at, normal) / len, *p));
        }
        keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.slice.path.cmp(&b.1.slice.path)).then(a.1.frame.cmp(&b.1.frame)));
        let along: Vec<f64> = keyed.iter().map(|k| k.0).collect();
        let scale = (along[along.len() - 1] - along[0]).abs() / (along.len() - 1) as f64;
        for (k, w) in along.windows(2).enumerate() {
            if w[1] - w[0] <= 1e-6 * scale.max(1.0) {
                return Err(bad(format!(
                    "slices {} and {} are at the same position {:.4} along the normal",
                    keyed[k].1.label(),
                    keyed[k + 1].1.label(),
                    keyed[k].0
                )));
            }
        }
        let positions: Vec<[f64; 3]> = keyed.iter().map(|k| k.1.position.expect("placed")).collect();
        let unit = normal.map(|c| c / len);
        let (mean, warnings) = geometry::spacing_and_warnings(&shown_path(dir), &along, &positions, unit, |k| keyed[k].1.label());
        notes.extend(warnings);
        planes = keyed.into_iter().map(|(_, p)| p).collect();
        mean
    };
    // Where the voxel axes point (issue 25): x along the rows (IOP's row direction), y down the
    // columns, z along row x column, the direction the planes were sorted in (ascending).
    let orientation = first.orientation.and_then(crate::volume::orientation::Orientation::from_dicom);
    let ps = first.pixel_spacing.map_or([1.0, 1.0], |p| [p[1], p[0]]);
    if first.pixel_spacing.is_none() {
        notes.push("no PixelSpacing: 1 used".into());
    }
    let spacing = sanitize_spacing([ps[0], ps[1], z_spacing], "the DICOM series", &mut notes);
    let per_slice = dims[0] as usize * dims[1] as usize;
    crate::volume::progress::begin("reading slices", planes.len() as u64);
    if first.samples == 3 {
        let rgba = colour_planes(&planes, first, per_slice)?;
        notes.push(format!("DICOM {}: RGBA8 volume, alpha = luminance (0.299 R + 0.587 G + 0.114 B)", first.photometric));
        if codec != Codec::Native {
            notes.push(format!("DICOM {}: decoded", syntax_name(&first.transfer_syntax)));
        }
        notes.push(series_note(multi_frame, first, uid, planes.len()));
        let extras = FieldExtras { rgba: Some(rgba), orientation, dicom_series: listed.clone(), ..FieldExtras::default() };
        return Ok(ScalarField { dims, spacing, values: Vec::new().into(), frames: 1, stored_type: ScalarType::U8, notes, extras });
    }
    // Decoding and conversion run in parallel (rayon), each plane into its own place in `values`,
    // so the result keeps the order of `planes`. A folder's slices are decoded each on its own;
    // a multi-frame file is decoded once (its RLE frames in parallel), then its frames converted.
    let progress = crate::volume::progress::current();
    let whole =
        if multi_frame { Some(decode(first, codec_of(&first.transfer_syntax).map_err(|e| header_err(&first.path, e))?)?) } else { None };
    let mut values = vec![0f32; per_slice * planes.len()];
    {
        use rayon::prelude::*;
        let convert = |out: &mut [f32], p: &Plane| -> Result<(), FormatError> {
            let s = p.slice;
            crate::volume::progress::check().map_err(|e| header_err(&s.path, e.to_string()))?;
            if !p.slope.is_finite() || !p.intercept.is_finite() {
                return Err(header_err(&s.path, format!("RescaleSlope {} / RescaleIntercept {} are not finite", p.slope, p.intercept)));
            }
            let own;
            let px = match &whole {
                Some(px) => px,
                None => {
                    own = decode(s, codec_of(&s.transfer_syntax).map_err(|e| header_err(&s.path, e))?)?;
                    &own
                }
            };
            plane_values(p, px, first, per_slice, stored_type, out)?;
            crate::volume::progress::advance(1);
            Ok(())
        };
        values.par_chunks_mut(per_slice.max(1)).zip(planes.par_iter()).try_for_each(|(out, p)| match &progress {
            Some(pr) => crate::volume::progress::run_with(pr.clone(), || convert(out, p)),
            None => convert(out, p),
        })?;
    }
    drop(whole);
    if palette {
        let rgba = palette_voxels(&planes, &values, per_slice)?;
        notes.push(format!(
            "DICOM PALETTE COLOR: RGBA8 volume through its {}-entry lookup tables, alpha = luminance (0.299 R + 0.587 G + 0.114 B)",
            planes[0].slice.palette.as_ref().and_then(|p| p.as_ref().ok()).map_or(0, |p| p.rgb[0].len())
        ));
        if codec != Codec::Native {
            notes.push(format!("DICOM {}: decoded", syntax_name(&first.transfer_syntax)));
        }
        notes.push(series_note(multi_frame, first, uid, planes.len()));
        let extras = FieldExtras { rgba: Some(rgba), orientation, dicom_series: listed.clone(), ..FieldExtras::default() };
        return Ok(ScalarField { dims, spacing, values: Vec::new().into(), frames: 1, stored_type: ScalarType::U8, notes, extras });
    }
    if first.grid_offsets.is_none() && planes.iter().any(|p| p.slope != 1.0 || p.intercept != 0.0) {
        notes.push(format!("DICOM RescaleSlope {} and RescaleIntercept {} applied", planes[0].slope, planes[0].intercept));
    }
    refuse_infinite(dir, &values, dims)?;
    if codec != Codec::Native {
        notes.push(format!("DICOM {}: decoded", syntax_name(&first.transfer_syntax)));
    }
    if first.bits == 1 {
        notes.push("BitsAllocated 1: packed bits read as 0 and 1".into());
    }
    let mut extras = FieldExtras { orientation, dicom_series: listed.clone(), ..FieldExtras::default() };
    if let (Some((padded, kept)), Some((value, limit))) = (padding_of(&planes, &values, per_slice), first.padding) {
        let what = match limit {
            Some(l) => format!("PixelPaddingValue {value} to PixelPaddingRangeLimit {l}"),
            None => format!("PixelPaddingValue {value}"),
        };
        match kept {
            _ if padded == 0 => notes.push(format!("{what}: no voxel is padding")),
            Some(range) => {
                extras.display.default_range = Some(range);
                notes.push(format!("{what}: {padded} voxels kept out of the default range (values kept)"));
            }
            None => notes.push(format!("{what}: every voxel is padding; the default range is theirs")),
        }
    }
    if first.photometric.eq_ignore_ascii_case("MONOCHROME1") {
        extras.display.inverted = true;
        notes.push("MONOCHROME1: values kept as stored (high values show dark: the workbench starts with an inverted grey ramp)".into());
    }
    for s in chosen.iter() {
        let excess = excess_bytes(s);
        if excess > 0 {
            notes.push(format!("warning: {}: its PixelData holds {excess} bytes more than its pixels; they were ignored", name(&s.path)));
        }
    }
    for s in chosen.iter().filter(|s| s.trailing > 0) {
        notes.push(format!("{}: {} bytes after the pixel data that are not DICOM elements were ignored", name(&s.path), s.trailing));
    }
    notes.push(series_note(multi_frame, first, uid, planes.len()));
    Ok(ScalarField { dims, spacing, values: values.into(), frames: 1, stored_type, notes, extras })
}

/// The last note: what was opened.
fn series_note(multi_frame: bool, first: &Slice, uid: &str, planes: usize) -> String {
    if multi_frame {
        format!("DICOM multi-frame {}: {planes} frames", name(&first.path))
    } else {
        format!("DICOM series {uid}: {planes} slices")
    }
}

/// Refuses a photometric interpretation this loader does not read, in one line naming it.
fn check_photometric(s: &Slice, codec: Codec) -> Result<(), FormatError> {
    let pi = s.photometric.as_str();
    let big_endian = s.transfer_syntax == "1.2.840.10008.1.2.2";
    match s.samples {
        1 if ["", "MONOCHROME1", "MONOCHROME2"].contains(&pi) => Ok(()),
        1 if pi == "PALETTE COLOR" => match &s.palette {
            _ if ![8, 16].contains(&s.bits) => {
                Err(header_err(&s.path, format!("BitsAllocated {} for PALETTE COLOR is not supported; expected 8 or 16", s.bits)))
            }
            Some(Ok(_)) => Ok(()),
            Some(Err(why)) => Err(header_err(&s.path, format!("PALETTE COLOR: {why}"))),
            None => Err(header_err(&s.path, "PALETTE COLOR without its lookup tables")),
        },
        1 => Err(header_err(
            &s.path,
            format!(
                "PhotometricInterpretation {pi} is not supported; expected MONOCHROME1, MONOCHROME2 or PALETTE COLOR (or 3 samples of RGB or YBR)"
            ),
        )),
        3 if s.bits != 8 && !colour_supported(pi, codec, s.bits, big_endian) => Err(header_err(
            &s.path,
            format!(
                "BitsAllocated {} with 3 samples per pixel ({pi}, {}) is not supported; expected 8-bit colour, or 16 or 32-bit RGB uncompressed (little endian) or RLE",
                s.bits,
                syntax_name(&s.transfer_syntax)
            ),
        )),
        3 if colour_supported(pi, codec, s.bits, big_endian) => Ok(()),
        3 => Err(header_err(
            &s.path,
            format!(
                "PhotometricInterpretation {pi} with 3 samples per pixel in {} is not supported; expected RGB, YBR_FULL or YBR_FULL_422",
                syntax_name(&s.transfer_syntax)
            ),
        )),
        n => Err(header_err(&s.path, format!("{n} samples per pixel; expected 1 (greyscale) or 3 (RGB or YBR colour)"))),
    }
}

/// The image slices of `files`, read in parallel; the first error in file
/// order is the one reported, whichever thread met it first.
fn read_slices(files: &[PathBuf]) -> Result<Vec<Slice>, FormatError> {
    Ok(read_each(files).into_iter().collect::<Result<Vec<_>, _>>()?.into_iter().flatten().collect())
}

/// Each of `files` read in parallel, in their order: a slice, nothing (no image), or why not.
fn read_each(files: &[PathBuf]) -> Vec<Result<Option<Slice>, FormatError>> {
    use rayon::prelude::*;
    files.par_iter().map(|p| read_slice(p)).collect()
}

/// What the DICOM files among `files` hold when none is an image (a report,
/// a structure set, ...), as " (`lead` KIND, ...)", or nothing.
fn kinds_held(files: &[PathBuf], lead: &str) -> String {
    let kinds: Vec<String> =
        files.iter().filter(|f| is_dicom_file(f)).map(|f| object_kind(f)).collect::<BTreeSet<_>>().into_iter().collect();
    if kinds.is_empty() { String::new() } else { format!(" ({lead} {})", kinds.join(", ")) }
}
