//! The series picker of the Volume section: when the DICOM folder of the volume shown holds
//! several series, a combo box lists them and opens the chosen one (by its first file, so the
//! recent list and a reload keep it; a failed load keeps the volume shown).
//!
//! The list is read off the UI thread once a DICOM volume has loaded (the files' headers again).

use std::path::{Path, PathBuf};

use crate::app::action::Action;
use crate::app::background::{BackgroundTask, TaskError};
use crate::volume::formats::FormatError;
use crate::volume::formats::dicom::{self, SeriesInfo};

/// Why the folder's series were not listed.
#[derive(Debug, thiserror::Error)]
enum SeriesError {
    #[error(transparent)]
    List(#[from] FormatError),
    #[error(transparent)]
    Task(#[from] TaskError),
}

/// What the listing found for one load.
struct Listed {
    spec: String,
    series: Result<Vec<SeriesInfo>, FormatError>,
}

#[derive(Default)]
pub struct SeriesPicker {
    /// The series of the shown volume's folder (empty: not DICOM, or not listed yet).
    pub list: Vec<SeriesInfo>,
    /// The number of the series shown.
    pub shown: Option<usize>,
    /// Why the folder could not be listed.
    pub error: Option<String>,
    task: Option<BackgroundTask<Listed>>,
}

/// Whether `spec` is a DICOM folder or file (what has series to list).
fn is_dicom(spec: &str) -> bool {
    let path = Path::new(spec);
    if path.is_dir() {
        return !crate::volume::formats::omezarr::is_store(path);
    }
    dicom::is_dicom_file(path)
}

impl SeriesPicker {
    /// The volume `spec` was loaded: list its folder's series (on a worker; at once when `wait`).
    pub fn volume_loaded(&mut self, spec: &str, wait: bool) {
        self.task = None;
        if !is_dicom(spec) {
            *self = Self::default();
            return;
        }
        let spec = spec.to_owned();
        let task = BackgroundTask::spawn("series list", move || {
            let series = dicom::list_series(Path::new(&spec));
            Listed { spec, series }
        });
        if wait {
            self.take(task.wait());
        } else {
            self.task = Some(task);
        }
    }

    /// Whether a listing is still being read.
    pub fn listing(&self) -> bool {
        self.task.is_some()
    }

    /// Takes the listing when it has finished.
    pub fn poll(&mut self) {
        if let Some(outcome) = self.task.as_ref().and_then(BackgroundTask::poll) {
            self.task = None;
            self.take(outcome);
        }
    }

    fn take(&mut self, outcome: Result<Listed, TaskError>) {
        match outcome.map_err(SeriesError::from).and_then(|l| Ok((l.spec, l.series?))) {
            Ok((spec, list)) => {
                self.shown = dicom::shown(&list, Path::new(&spec)).map(|s| s.number);
                self.list = list;
                self.error = None;
            }
            Err(e) => {
                *self = Self { error: Some(e.to_string()), ..Self::default() };
            }
        }
    }

    /// The file that opens series `number`.
    pub fn file_of(&self, number: usize) -> Option<PathBuf> {
        self.list.iter().find(|s| s.number == number).map(|s| s.first_file.clone())
    }
}

/// The combo box, when there is more than one series; the action opens the chosen one.
pub fn ui(picker: &mut SeriesPicker, ui: &mut egui::Ui) -> Option<Action> {
    picker.poll();
    if picker.list.len() < 2 {
        return None;
    }
    let shown = picker.shown.and_then(|n| picker.list.iter().find(|s| s.number == n));
    let text = shown.map_or_else(|| "choose one".to_owned(), short);
    let mut chosen = None;
    ui.horizontal(|ui| {
        ui.label("Series");
        egui::ComboBox::from_id_salt("dicom series")
            .selected_text(text)
            .truncate()
            .show_ui(ui, |ui| {
                for s in &picker.list {
                    let here = Some(s.number) == picker.shown;
                    if ui.selectable_label(here, short(s)).on_hover_text(s.label()).clicked() && !here {
                        chosen = Some(s.number);
                    }
                }
            })
            .response
            .on_hover_text(format!("{} series in this DICOM folder (--series N opens one from the command line)", picker.list.len()))
            .accessible_name("DICOM series");
    });
    chosen.and_then(|n| picker.file_of(n)).map(|file| Action::OpenVolume(file.display().to_string()))
}

/// `2: CT "axial" 512 x 512 x 300`.
fn short(s: &SeriesInfo) -> String {
    let mut text = format!("{}:", s.number);
    if !s.modality.is_empty() {
        text.push_str(&format!(" {}", s.modality));
    }
    if !s.description.is_empty() {
        text.push_str(&format!(" {}", crate::text::one_line(&s.description)));
    }
    format!("{text} {} x {} x {}", s.dims[0], s.dims[1], s.dims[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two() -> String {
        concat!(env!("CARGO_MANIFEST_DIR"), "/data/dicom-tests/series/two").to_owned()
    }

    #[test]
    fn a_folder_of_three_series_lists_them_and_knows_the_one_shown() {
        let mut p = SeriesPicker::default();
        p.volume_loaded(&two(), true);
        assert_eq!((p.list.len(), p.shown, p.error.as_deref()), (3, Some(2), None));
        assert_eq!(short(&p.list[0]), "1: CT scout 8 x 8 x 2");
        assert_eq!(p.file_of(3), Some(Path::new(&two()).join("c1.dcm")));
        p.volume_loaded(&format!("{}/c1.dcm", two()), true);
        assert_eq!(p.shown, Some(3));
        // Not DICOM: no list.
        p.volume_loaded("builtin:house64", true);
        assert!(p.list.is_empty() && p.shown.is_none());
    }
}
