//! Where the slice views go: their names and order, the size of each
//! slice's image with the voxel spacing's aspect, the mapping between
//! a slice image on screen and the volume's texture coordinates, and the
//! names and edge letters a view gets from the volume's patient orientation.
//! Geometry only, so it is tested without a window.

use egui::{Pos2, Rect, Vec2};
use glam::DVec3;

use crate::volume::orientation::Orientation;
use crate::volume::slices::Axis;

/// The slice views from top to bottom without a patient orientation: the
/// volume's z, y and x ("axial, coronal, sagittal" in the volume's axes).
pub const VIEW_AXES: [Axis; 3] = [Axis::Z, Axis::Y, Axis::X];

/// The view's name for a slice along `axis` in the volume's axes (used when
/// the file gives no orientation, or an oblique one).
pub fn view_name(axis: Axis) -> &'static str {
    match axis {
        Axis::Z => "Axial",
        Axis::Y => "Coronal",
        Axis::X => "Sagittal",
    }
}

/// The patient directions at the middle of each edge of a slice image: where
/// screen-left, -right, -up and -down point (`L`/`R`, `P`/`A`, `S`/`I`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EdgeLetters {
    pub left: char,
    pub right: char,
    pub top: char,
    pub bottom: char,
}

/// What a slice view along `axis` is called and labelled with.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewLabels {
    /// "Axial (z)" with a (non-oblique) orientation, else [`view_name`].
    pub title: String,
    /// Its caption: "Axial (z): 12 / 24", or without a patient plane "Axial z = 12 / 24".
    pub caption: String,
    /// The caption's hover text: the image axes, and the orientation it came from.
    pub hover: String,
    /// The letters at the image's edges, when the orientation is known.
    pub letters: Option<EdgeLetters>,
}

/// The slice views from top to bottom: axial, coronal, sagittal in the
/// patient's axes when the orientation is known and not oblique (a sagittal
/// acquisition's z is then the last view), else [`VIEW_AXES`].
pub fn view_axes(orientation: Option<&Orientation>) -> [Axis; 3] {
    match orientation {
        Some(o) if !o.is_oblique() => {
            use crate::volume::orientation::PatientPlane;
            [PatientPlane::Axial, PatientPlane::Coronal, PatientPlane::Sagittal].map(|p| Axis::ALL[o.normal_axis(p)])
        }
        _ => VIEW_AXES,
    }
}

/// Where the edges of an `axis` slice image point in the patient: its
/// columns run along `plane().0` (screen-right is +that axis), its rows along
/// `plane().1`, top row first when `up` (then screen-up is +that axis).
pub fn edge_letters(orientation: &Orientation, axis: Axis) -> EdgeLetters {
    let (col, row, up) = axis.plane();
    let (plus, minus) = (orientation.axis_letter(row), orientation.axis_letter_negative(row));
    let (top, bottom) = if up { (plus, minus) } else { (minus, plus) };
    EdgeLetters { left: orientation.axis_letter_negative(col), right: orientation.axis_letter(col), top, bottom }
}

/// The title, caption, hover text and edge letters of the `axis` view
/// showing slice `index` of `last + 1` (`level_note`: " (level 2)" or "").
pub fn view_labels(axis: Axis, orientation: Option<&Orientation>, index: u32, last: u32, level_note: &str) -> ViewLabels {
    let axes = axis.plane_caption();
    let voxel_caption = format!("{} {} = {index} / {last}{level_note}", view_name(axis), axis.name());
    let Some(o) = orientation else {
        return ViewLabels {
            title: view_name(axis).to_owned(),
            caption: voxel_caption,
            hover: format!("{axes}; the volume's axes (the file gives no patient orientation)"),
            letters: None,
        };
    };
    let letters = Some(edge_letters(o, axis));
    let code = o.code();
    if o.is_oblique() {
        return ViewLabels {
            title: view_name(axis).to_owned(),
            caption: voxel_caption,
            hover: format!(
                "{axes}; the volume's axes. Oblique: the file's orientation ({code}, the nearest letters) is more than 30 degrees off the patient axes, so the edge letters are those of the nearest axis"
            ),
            letters,
        };
    }
    let title = format!("{} ({})", o.plane_across(axis.index()).name(), axis.name());
    ViewLabels {
        caption: format!("{title}: {index} / {last}{level_note}"),
        hover: format!("{axes}; the volume's axes, which point {code} (+x, +y, +z) in the patient, as the file says"),
        title,
        letters,
    }
}

/// Width and height in world units of a slice along `axis` of a volume with
/// `dims` voxels of `spacing`: what its image's aspect must be.
pub fn plane_extent(dims: [u32; 3], spacing: glam::Vec3, axis: Axis) -> Vec2 {
    let (col, row, _) = axis.plane();
    Vec2::new(dims[col] as f32 * spacing[col], dims[row] as f32 * spacing[row])
}

/// The largest rect of `extent`'s aspect inside `area`, centred in it.
pub fn fit(area: Rect, extent: Vec2) -> Rect {
    if extent.x <= 0.0 || extent.y <= 0.0 || area.width() <= 0.0 || area.height() <= 0.0 {
        return Rect::from_center_size(area.center(), Vec2::ZERO);
    }
    let scale = (area.width() / extent.x).min(area.height() / extent.y);
    Rect::from_center_size(area.center(), extent * scale)
}

/// Where `pos` is in `image` as fractions (column, row from the top),
/// clamped into the image.
pub fn uv_in(image: Rect, pos: Pos2) -> [f64; 2] {
    let uv = (pos - image.min) / image.size();
    [uv.x.clamp(0.0, 1.0) as f64, uv.y.clamp(0.0, 1.0) as f64]
}

/// Where texture coordinates `uvw` appear in an `axis` slice drawn in
/// `image` (their component along `axis` is dropped).
pub fn screen_of(image: Rect, axis: Axis, uvw: DVec3) -> Pos2 {
    let (col, row, up) = axis.plane();
    let v = if up { 1.0 - uvw[row] } else { uvw[row] };
    image.min + Vec2::new(uvw[col] as f32, v as f32) * image.size()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slice_keeps_the_aspect_of_its_voxels() {
        // 64 x 64 voxels of 1 x 2 mm: twice as tall as wide.
        let extent = plane_extent([64, 64, 10], glam::Vec3::new(1.0, 2.0, 3.0), Axis::Z);
        assert_eq!(extent, Vec2::new(64.0, 128.0));
        let rect = fit(Rect::from_min_size(Pos2::ZERO, Vec2::new(300.0, 200.0)), extent);
        assert_eq!(rect.size(), Vec2::new(100.0, 200.0));
        assert_eq!(rect.center(), Pos2::new(150.0, 100.0));
        // A sagittal slice has z across.
        assert_eq!(plane_extent([64, 64, 10], glam::Vec3::new(1.0, 2.0, 3.0), Axis::X), Vec2::new(30.0, 128.0));
        assert_eq!(fit(Rect::from_min_size(Pos2::ZERO, Vec2::ZERO), extent).size(), Vec2::ZERO);
    }

    #[test]
    fn an_lps_volume_has_radiological_letters_and_patient_names() {
        let lps = Orientation::LPS;
        // Axial: x right (+x is the patient's left), y drawn up (+y posterior).
        assert_eq!(edge_letters(&lps, Axis::Z), EdgeLetters { left: 'R', right: 'L', top: 'P', bottom: 'A' });
        // Coronal: x right, z drawn down (+z superior at the bottom).
        assert_eq!(edge_letters(&lps, Axis::Y), EdgeLetters { left: 'R', right: 'L', top: 'I', bottom: 'S' });
        // Sagittal: z right, y up.
        assert_eq!(edge_letters(&lps, Axis::X), EdgeLetters { left: 'I', right: 'S', top: 'P', bottom: 'A' });
        let axial = view_labels(Axis::Z, Some(&lps), 3, 9, "");
        assert_eq!((axial.title.as_str(), axial.caption.as_str()), ("Axial (z)", "Axial (z): 3 / 9"));
        assert!(axial.hover.contains("LPS"), "{}", axial.hover);
        assert_eq!(view_axes(Some(&lps)), VIEW_AXES);
    }

    #[test]
    fn without_an_orientation_the_views_keep_the_volume_axes() {
        let none = view_labels(Axis::Y, None, 3, 9, " (level 1)");
        assert_eq!((none.title.as_str(), none.caption.as_str(), none.letters), ("Coronal", "Coronal y = 3 / 9 (level 1)", None));
        assert_eq!(view_axes(None), VIEW_AXES);
    }

    #[test]
    fn a_sagittal_acquisition_names_its_views_by_the_patient_planes() {
        // DICOM sagittal: rows posterior, columns inferior, slices to the right.
        let o = Orientation::from_dicom([0.0, 1.0, 0.0, 0.0, 0.0, -1.0]).unwrap();
        assert_eq!(view_axes(Some(&o)), [Axis::Y, Axis::X, Axis::Z], "axial is across y, coronal across x");
        assert_eq!(view_labels(Axis::Z, Some(&o), 0, 1, "").title, "Sagittal (z)");
        assert_eq!(view_labels(Axis::Y, Some(&o), 0, 1, "").title, "Axial (y)");
        // The z view: z (to the right, R) across, y (inferior) drawn up.
        assert_eq!(edge_letters(&o, Axis::Z), EdgeLetters { left: 'A', right: 'P', top: 'I', bottom: 'S' });
    }

    #[test]
    fn an_oblique_orientation_keeps_the_names_with_the_nearest_letters() {
        let (c, s) = (40f64.to_radians().cos(), 40f64.to_radians().sin());
        let o = Orientation::from_lps_columns([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]).unwrap();
        let labels = view_labels(Axis::Z, Some(&o), 1, 2, "");
        assert_eq!((labels.title.as_str(), labels.caption.as_str()), ("Axial", "Axial z = 1 / 2"));
        assert!(labels.hover.contains("Oblique"), "{}", labels.hover);
        assert_eq!(labels.letters, Some(EdgeLetters { left: 'R', right: 'L', top: 'P', bottom: 'A' }));
        assert_eq!(view_axes(Some(&o)), VIEW_AXES);
    }

    #[test]
    fn screen_and_uv_agree() {
        let image = Rect::from_min_size(Pos2::new(10.0, 20.0), Vec2::new(100.0, 50.0));
        // Axial: x right, y up, so texture y = 1 is the top row.
        assert_eq!(screen_of(image, Axis::Z, DVec3::new(0.25, 1.0, 0.7)), Pos2::new(35.0, 20.0));
        // Coronal: x right, z down.
        assert_eq!(screen_of(image, Axis::Y, DVec3::new(1.0, 0.3, 0.2)), Pos2::new(110.0, 30.0));
        assert_eq!(uv_in(image, Pos2::new(60.0, 45.0)), [0.5, 0.5]);
        assert_eq!(uv_in(image, Pos2::new(0.0, 500.0)), [0.0, 1.0]);
    }
}
