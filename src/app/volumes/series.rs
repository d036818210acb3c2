//! The series picker of the Volume section: when the DICOM folder (or DICOMDIR) of the volume
//! shown holds several series, a combo box lists them and opens the chosen one (by its first file, so the
//! recent list and a reload keep it; a failed load keeps the volume shown).
//!
//! The list comes with the volume ([`crate::volume::Volume::dicom_series`]): the loader groups the
//! folder's files into series as it reads them, so nothing reads the headers again.

use std::path::{Path, PathBuf};

use crate::app::action::Action;
use crate::volume::formats::dicom::{self, SeriesInfo};

#[derive(Default)]
pub struct SeriesPicker {
    /// The series of the shown volume's folder (empty: not DICOM).
    pub list: Vec<SeriesInfo>,
    /// The number of the series shown.
    pub shown: Option<usize>,
}

impl SeriesPicker {
    /// The volume `spec` was loaded with the series `list` of its folder (empty when not DICOM).
    pub fn volume_loaded(&mut self, spec: &str, list: &[SeriesInfo]) {
        self.shown = dicom::shown(list, Path::new(spec)).map(|s| s.number);
        self.list = list.to_vec();
    }

    /// The file that opens series `number`.
    pub fn file_of(&self, number: usize) -> Option<PathBuf> {
        self.list.iter().find(|s| s.number == number).map(|s| s.first_file.clone())
    }
}

/// The combo box, when there is more than one series; the action opens the chosen one.
pub fn ui(picker: &mut SeriesPicker, ui: &mut egui::Ui) -> Option<Action> {
    if picker.list.len() < 2 {
        return None;
    }
    let shown = picker.shown.and_then(|n| picker.list.iter().find(|s| s.number == n));
    let text = shown.map_or_else(|| "choose one".to_owned(), short);
    let holder = if picker.list[0].dicomdir.is_some() { "DICOMDIR" } else { "DICOM folder" };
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
            .on_hover_text(format!("{} series in this {holder} (--series N opens one from the command line)", picker.list.len()))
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
        let load = |spec: &str| crate::volume::load::load(spec).unwrap();
        let mut p = SeriesPicker::default();
        p.volume_loaded(&two(), &load(&two()).dicom_series);
        assert_eq!((p.list.len(), p.shown), (3, Some(2)));
        assert_eq!(short(&p.list[0]), "1: CT scout 8 x 8 x 2");
        assert_eq!(p.file_of(3), Some(Path::new(&two()).join("c1.dcm")));
        let c1 = format!("{}/c1.dcm", two());
        p.volume_loaded(&c1, &load(&c1).dicom_series);
        assert_eq!(p.shown, Some(3));
        // A DICOMDIR's series: its first file opens it through the DICOMDIR, which lists both.
        let dicomdir = concat!(env!("CARGO_MANIFEST_DIR"), "/data/dicom-tests/dicomdir/DICOMDIR");
        p.volume_loaded(dicomdir, &load(dicomdir).dicom_series);
        assert_eq!((p.list.len(), p.shown), (2, Some(1)));
        let second = p.file_of(2).unwrap().display().to_string();
        assert!(second.ends_with("SE000001/IM000000"), "{second}");
        p.volume_loaded(&second, &load(&second).dicom_series);
        assert_eq!((p.list.len(), p.shown), (2, Some(2)));
        // Not DICOM: no list.
        p.volume_loaded("builtin:house64", &load("builtin:house64").dicom_series);
        assert!(p.list.is_empty() && p.shown.is_none());
    }
}
