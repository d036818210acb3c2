//! The series of a folder or a DICOMDIR: its files grouped, listed and chosen (`--series N|UID`).
//!
//! Files are grouped by SeriesInstanceUID and, within one UID, by what must be the same for the
//! slices to stack (as ITK's series helper and Slicer split them): Rows and Columns, the pixel
//! format, ImageOrientationPatient; a multi-frame file is a series of its own. Series are listed
//! by SeriesNumber (those without one last), then UID, then their first file's name, and numbered
//! from 1 in that order.

use super::*;

/// One series of a folder, as listed.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesInfo {
    /// From 1, in the listing's order.
    pub number: usize,
    /// SeriesInstanceUID (empty when the files have none).
    pub uid: String,
    pub modality: String,
    pub description: String,
    /// Columns, rows, and slices (or the frames of one multi-frame file).
    pub dims: [u32; 3],
    /// Its files, by name.
    pub files: Vec<PathBuf>,
    /// Its first file by name: opening that file opens this series (of its DICOMDIR, when the
    /// series is listed by one).
    pub first_file: PathBuf,
    /// The DICOMDIR that lists it (`None`: the files of a folder).
    pub dicomdir: Option<PathBuf>,
}

impl SeriesInfo {
    /// One line: `2: CT "chest 1 mm" 512 x 512 x 300 (300 files), UID 1.2.3`.
    pub fn label(&self) -> String {
        let mut text = format!("{}:", self.number);
        if !self.modality.is_empty() {
            text.push_str(&format!(" {}", self.modality));
        }
        if !self.description.is_empty() {
            text.push_str(&format!(" {:?}", crate::text::one_line(&self.description)));
        }
        let [x, y, z] = self.dims;
        let files = if self.files.len() == 1 { "1 file".to_owned() } else { format!("{} files", self.files.len()) };
        let uid = if self.uid.is_empty() { "no UID" } else { &self.uid };
        format!("{text} {x} x {y} x {z} ({files}), UID {uid}")
    }

    /// The planes it stacks: its slices, or its frames.
    pub fn slices(&self) -> u32 {
        self.dims[2]
    }
}

/// Whether `b` stacks with the series whose first slice is `a`.
fn same_series(a: &Slice, b: &Slice) -> bool {
    let close = |x: &[f64; 6], y: &[f64; 6]| x.iter().zip(y).all(|(p, q)| (p - q).abs() <= 1e-3);
    a.series == b.series
        && a.frames <= 1
        && b.frames <= 1
        && (a.rows, a.columns, a.bits, a.signed, a.samples) == (b.rows, b.columns, b.bits, b.signed, b.samples)
        && match (&a.orientation, &b.orientation) {
            (Some(x), Some(y)) => close(x, y),
            (None, None) => true,
            _ => false,
        }
}

/// The slices (in file order) grouped into series, in the listing's order.
pub(super) fn group(slices: &[Slice]) -> Vec<Vec<&Slice>> {
    let mut groups: Vec<Vec<&Slice>> = Vec::new();
    for s in slices {
        match groups.iter_mut().find(|g| same_series(g[0], s)) {
            Some(g) => g.push(s),
            None => groups.push(vec![s]),
        }
    }
    let key = |g: &Vec<&Slice>| (g[0].series_number.is_none(), g[0].series_number, g[0].series.clone(), g[0].path.clone());
    groups.sort_by_key(key);
    groups
}

/// What the listing says of each group.
pub(super) fn infos(groups: &[Vec<&Slice>], dicomdir: Option<&Path>) -> Vec<SeriesInfo> {
    groups
        .iter()
        .enumerate()
        .map(|(k, g)| {
            let s = g[0];
            let planes = if s.frames > 1 { s.frames } else { g.len() as u32 };
            SeriesInfo {
                number: k + 1,
                uid: s.series.clone(),
                modality: s.modality.clone(),
                description: s.description.clone(),
                dims: [s.columns, s.rows, planes],
                files: g.iter().map(|s| s.path.clone()).collect(),
                first_file: s.path.clone(),
                dicomdir: dicomdir.map(Path::to_path_buf),
            }
        })
        .collect()
}

/// The series opened without `--series`: the one with the most slices (ties: the first listed).
pub(super) fn largest(infos: &[SeriesInfo]) -> usize {
    let mut best = 0;
    for (k, i) in infos.iter().enumerate() {
        if i.slices() > infos[best].slices() {
            best = k;
        }
    }
    best
}

/// The series that opening `path` shows: a folder or a DICOMDIR its largest, a file its own.
pub fn shown<'a>(infos: &'a [SeriesInfo], path: &Path) -> Option<&'a SeriesInfo> {
    let whole_set = infos.first().and_then(|i| i.dicomdir.as_deref()).is_some_and(|d| same_file(d, path));
    if path.is_dir() || whole_set {
        return infos.get(largest(infos));
    }
    infos.iter().find(|i| i.files.iter().any(|f| same_file(f, path)))
}

/// Every DICOM image of the folder `path` (or of the folder of the file `path`), or of the
/// DICOMDIR that lists them ([`Source::of`]), by series.
pub fn list_series(path: &Path) -> Result<Vec<SeriesInfo>, FormatError> {
    let (source, _) = Source::of(path);
    let (slices, _) = source.read()?;
    Ok(infos(&group(&slices), source.dicomdir()))
}

/// The folder a path names: itself, or the folder of a file.
pub(super) fn folder_of(path: &Path) -> &Path {
    if path.is_dir() { path } else { path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")) }
}

/// The series `choice` names among `infos`: a number from 1, or a SeriesInstanceUID (which must
/// name one series; a UID split by image size or orientation is chosen by number). The error is
/// one line that lists the series.
pub fn pick<'a>(infos: &'a [SeriesInfo], choice: &str) -> Result<&'a SeriesInfo, String> {
    let choice = choice.trim();
    let found: Vec<&SeriesInfo> = match choice.parse::<usize>() {
        Ok(n) if !choice.contains('.') => infos.iter().filter(|i| i.number == n).collect(),
        _ => infos.iter().filter(|i| i.uid == choice).collect(),
    };
    match found.as_slice() {
        [one] => Ok(one),
        [] => Err(format!("--series {}: no such series; {}", crate::text::one_line(choice), listing(infos))),
        many => Err(format!(
            "--series {choice}: that UID holds {} series (different image sizes or orientations), give a number; {}",
            many.len(),
            listing(infos)
        )),
    }
}

/// `the folder holds 2 series: 1: ..., 2: ...` (`the DICOMDIR holds` for a DICOMDIR's).
pub fn listing(infos: &[SeriesInfo]) -> String {
    let n = infos.len();
    let what = if n == 1 { "1 series".to_owned() } else { format!("{n} series") };
    let holder = if infos.first().is_some_and(|i| i.dicomdir.is_some()) { "DICOMDIR" } else { "folder" };
    format!("the {holder} holds {what}: {}", infos.iter().map(SeriesInfo::label).collect::<Vec<_>>().join("; "))
}

/// The first file of the series `choice` (a number or a UID) of the folder `path` (or of the
/// folder of the file `path`, or of the DICOMDIR either is read through): opening it opens that
/// series.
pub fn choose_series(path: &Path, choice: &str) -> Result<SeriesInfo, FormatError> {
    if !path.is_dir() && !is_dicom_file(path) {
        return Err(header_err(
            path,
            format!(
                "--series {} picks a series of a DICOM folder or DICOMDIR (or of one of its files); this is neither",
                crate::text::one_line(choice)
            ),
        ));
    }
    let (source, _) = Source::of(path);
    let (slices, _) = source.read()?;
    let infos = infos(&group(&slices), source.dicomdir());
    pick(&infos, choice).cloned().map_err(|e| header_err(source.path(), e))
}
