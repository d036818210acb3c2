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

/// How a view lays its slice out on screen: which voxel axis runs across
/// the image (screen-right) and which down it, and whether each runs the
/// other way. The image, the edge letters, the crosshair (drawn and
/// clicked), the crop box and the inspector's ray all go through it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ViewMapping {
    /// The slice's normal.
    pub axis: Axis,
    /// The voxel axis along the image's columns (0 = x, 1 = y, 2 = z).
    pub across: usize,
    /// `across` grows to the left (its texture coordinate 1 is the left edge).
    pub across_reversed: bool,
    /// The voxel axis along the image's rows.
    pub down: usize,
    /// `down` grows upwards (its texture coordinate 1 is the top row).
    pub down_reversed: bool,
}

/// Which way screen-right and screen-down point in the patient (LPS axis,
/// sign) for each patient plane: the radiological convention, as 3D Slicer,
/// ITK-SNAP and OHIF draw their slices and as the MR standard display
/// orientation puts it (mr-tip.com, "orientation": "transverse: A to top of
/// image and L to right; coronal: H to top of image and L to right;
/// sagittal: H to top of image and A to left").
fn radiological_screen(plane: crate::volume::orientation::PatientPlane) -> [(usize, f64); 2] {
    use crate::volume::orientation::PatientPlane;
    match plane {
        // Right: the patient's left (+x); down: posterior (+y), so anterior is at the top.
        PatientPlane::Axial => [(0, 1.0), (1, 1.0)],
        // Right: left (+x); down: inferior (-z).
        PatientPlane::Coronal => [(0, 1.0), (2, -1.0)],
        // Right: posterior (+y), so anterior is on the left; down: inferior (-z).
        PatientPlane::Sagittal => [(1, 1.0), (2, -1.0)],
    }
}

impl ViewMapping {
    /// The volume's own layout ([`Axis::plane`]): what every view drew before
    /// the orientation was read, and still draws without one (or an oblique one).
    pub fn voxel_order(axis: Axis) -> Self {
        let (across, down, up) = axis.plane();
        Self { axis, across, across_reversed: false, down, down_reversed: up }
    }

    /// The radiological layout of an `axis` slice of a volume pointing
    /// `orientation` ([`radiological_screen`]); the voxel axes are matched to
    /// the patient's by [`Orientation::patient_axes`].
    pub fn radiological(axis: Axis, orientation: &Orientation) -> Self {
        let patient = orientation.patient_axes();
        let [(right, right_sign), (down, down_sign)] = radiological_screen(orientation.plane_across(axis.index()));
        // The voxel axis running along patient axis `p`, and whether it points against `sign`.
        let voxel = |p: usize, sign: f64| {
            let a = (0..3).find(|&a| patient[a] == p).expect("the assignment is one-to-one");
            (a, orientation.columns[a][p] * sign < 0.0)
        };
        let ((across, across_reversed), (down, down_reversed)) = (voxel(right, right_sign), voxel(down, down_sign));
        Self { axis, across, across_reversed, down, down_reversed }
    }

    /// [`Self::radiological`] when the orientation is known and not oblique, else [`Self::voxel_order`].
    pub fn of(axis: Axis, orientation: Option<&Orientation>) -> Self {
        match orientation {
            Some(o) if !o.is_oblique() => Self::radiological(axis, o),
            _ => Self::voxel_order(axis),
        }
    }

    /// Width and height in texels of the image of a level with `dims`.
    pub fn image_size(&self, dims: [u32; 3]) -> [u32; 2] {
        [dims[self.across], dims[self.down]]
    }

    /// The texel (on the plane; the `axis` component is left 0) at column
    /// `col`, row `row` of the image of a level with `dims`.
    pub fn texel_at(&self, dims: [u32; 3], col: u32, row: u32) -> [u32; 3] {
        let mut texel = [0; 3];
        texel[self.across] = if self.across_reversed { dims[self.across] - 1 - col } else { col };
        texel[self.down] = if self.down_reversed { dims[self.down] - 1 - row } else { row };
        texel
    }

    /// The texture coordinates on the plane of the point at `uv` in the
    /// image (fractions: column, row from the top): `(axis, coordinate)` across, then down.
    pub fn texcoord_of(&self, uv: [f64; 2]) -> [(usize, f64); 2] {
        let flip = |f: f64, reversed: bool| if reversed { 1.0 - f } else { f };
        [(self.across, flip(uv[0], self.across_reversed)), (self.down, flip(uv[1], self.down_reversed))]
    }

    /// Where texture coordinates `uvw` are in the image, as fractions
    /// (column, row from the top; the `axis` component is dropped).
    pub fn uv_of(&self, uvw: DVec3) -> [f64; 2] {
        let flip = |f: f64, reversed: bool| if reversed { 1.0 - f } else { f };
        [flip(uvw[self.across], self.across_reversed), flip(uvw[self.down], self.down_reversed)]
    }

    /// The voxel axis and sign (+1 or -1) that screen-right points along.
    pub fn right(&self) -> (usize, i64) {
        (self.across, if self.across_reversed { -1 } else { 1 })
    }

    /// "x right, y up" style caption of the image axes (where each axis grows).
    pub fn caption(&self) -> String {
        let names = ["x", "y", "z"];
        format!(
            "{} {}, {} {}",
            names[self.across],
            if self.across_reversed { "left" } else { "right" },
            names[self.down],
            if self.down_reversed { "up" } else { "down" }
        )
    }

    /// `image`, a slice in the volume's layout ([`Self::voxel_order`], as
    /// `volume::slices` cuts it) of a level with `dims`, laid out as this mapping draws it.
    pub fn arrange(&self, image: image::RgbaImage, dims: [u32; 3]) -> image::RgbaImage {
        let source = Self::voxel_order(self.axis);
        if *self == source {
            return image;
        }
        let [w, h] = self.image_size(dims);
        image::RgbaImage::from_fn(w, h, |col, row| {
            let texel = self.texel_at(dims, col, row);
            let (sc, sr) = (texel[source.across], texel[source.down]);
            let sr = if source.down_reversed { dims[source.down] - 1 - sr } else { sr };
            *image.get_pixel(sc, sr)
        })
    }
}

/// Where the edges of a slice image drawn with `mapping` point in the patient.
pub fn edge_letters(orientation: &Orientation, mapping: &ViewMapping) -> EdgeLetters {
    let end = |axis: usize, positive: bool| if positive { orientation.axis_letter(axis) } else { orientation.axis_letter_negative(axis) };
    let (across, down) = (mapping.across, mapping.down);
    EdgeLetters {
        left: end(across, mapping.across_reversed),
        right: end(across, !mapping.across_reversed),
        top: end(down, mapping.down_reversed),
        bottom: end(down, !mapping.down_reversed),
    }
}

/// The title, caption, hover text and edge letters of the `axis` view
/// showing slice `index` of `last + 1` (`level_note`: " (level 2)" or "").
pub fn view_labels(axis: Axis, orientation: Option<&Orientation>, index: u32, last: u32, level_note: &str) -> ViewLabels {
    let mapping = ViewMapping::of(axis, orientation);
    let axes = mapping.caption();
    let voxel_caption = format!("{} {} = {index} / {last}{level_note}", view_name(axis), axis.name());
    let Some(o) = orientation else {
        return ViewLabels {
            title: view_name(axis).to_owned(),
            caption: voxel_caption,
            hover: format!("{axes}; the volume's axes (the file gives no patient orientation)"),
            letters: None,
        };
    };
    let letters = Some(edge_letters(o, &mapping));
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

/// Width and height in world units of a slice drawn with `mapping` of a
/// volume with `dims` voxels of `spacing`: what its image's aspect must be.
pub fn plane_extent(dims: [u32; 3], spacing: glam::Vec3, mapping: &ViewMapping) -> Vec2 {
    let (col, row) = (mapping.across, mapping.down);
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

/// Where texture coordinates `uvw` appear in a slice drawn with `mapping`
/// in `image` (their component along the slice's axis is dropped).
pub fn screen_of(image: Rect, mapping: &ViewMapping, uvw: DVec3) -> Pos2 {
    let [u, v] = mapping.uv_of(uvw);
    image.min + Vec2::new(u as f32, v as f32) * image.size()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slice_keeps_the_aspect_of_its_voxels() {
        // 64 x 64 voxels of 1 x 2 mm: twice as tall as wide.
        let extent = plane_extent([64, 64, 10], glam::Vec3::new(1.0, 2.0, 3.0), &ViewMapping::voxel_order(Axis::Z));
        assert_eq!(extent, Vec2::new(64.0, 128.0));
        let rect = fit(Rect::from_min_size(Pos2::ZERO, Vec2::new(300.0, 200.0)), extent);
        assert_eq!(rect.size(), Vec2::new(100.0, 200.0));
        assert_eq!(rect.center(), Pos2::new(150.0, 100.0));
        // A sagittal slice has z across.
        assert_eq!(plane_extent([64, 64, 10], glam::Vec3::new(1.0, 2.0, 3.0), &ViewMapping::voxel_order(Axis::X)), Vec2::new(30.0, 128.0));
        assert_eq!(fit(Rect::from_min_size(Pos2::ZERO, Vec2::ZERO), extent).size(), Vec2::ZERO);
    }

    fn mapping(axis: Axis, across: usize, across_reversed: bool, down: usize, down_reversed: bool) -> ViewMapping {
        ViewMapping { axis, across, across_reversed, down, down_reversed }
    }

    /// The orientation with voxel axes pointing along the LPS axes `axes` with `signs`.
    fn signed(axes: [usize; 3], signs: [f64; 3]) -> Orientation {
        Orientation::from_lps_columns(std::array::from_fn(|a| {
            let mut c = [0.0; 3];
            c[axes[a]] = signs[a];
            c
        }))
        .unwrap()
    }

    #[test]
    fn an_lps_volume_has_radiological_letters_and_patient_names() {
        let lps = Orientation::LPS;
        // Axial: +x (the patient's left) to the right, +y (posterior) down: anterior at the top.
        assert_eq!(ViewMapping::of(Axis::Z, Some(&lps)), mapping(Axis::Z, 0, false, 1, false));
        assert_eq!(edge_letters(&lps, &ViewMapping::of(Axis::Z, Some(&lps))), EdgeLetters { left: 'R', right: 'L', top: 'A', bottom: 'P' });
        // Coronal: x to the right, +z (superior) up.
        assert_eq!(ViewMapping::of(Axis::Y, Some(&lps)), mapping(Axis::Y, 0, false, 2, true));
        // Sagittal: +y (posterior) to the right, so anterior on the left; z up.
        assert_eq!(ViewMapping::of(Axis::X, Some(&lps)), mapping(Axis::X, 1, false, 2, true));
        let axial = view_labels(Axis::Z, Some(&lps), 3, 9, "");
        assert_eq!((axial.title.as_str(), axial.caption.as_str()), ("Axial (z)", "Axial (z): 3 / 9"));
        assert!(axial.hover.contains("LPS") && axial.hover.starts_with("x right, y down"), "{}", axial.hover);
        assert_eq!(view_axes(Some(&lps)), VIEW_AXES);
    }

    #[test]
    fn las_and_ras_volumes_flip_what_runs_against_the_convention() {
        // anatomical.nii (nibabel: LAS): x to the left, y anterior, z superior.
        let las = signed([0, 1, 2], [1.0, -1.0, 1.0]);
        assert_eq!(las.code(), "LAS");
        // The axial view is the volume's own layout (y drawn up puts anterior at the top) ...
        assert_eq!(ViewMapping::of(Axis::Z, Some(&las)), ViewMapping::voxel_order(Axis::Z));
        // ... the coronal view turns z up (superior at the top) ...
        assert_eq!(ViewMapping::of(Axis::Y, Some(&las)), mapping(Axis::Y, 0, false, 2, true));
        // ... and the sagittal one has y across, growing to the left (anterior), z up.
        assert_eq!(ViewMapping::of(Axis::X, Some(&las)), mapping(Axis::X, 1, true, 2, true));
        assert_eq!(ViewMapping::of(Axis::X, Some(&las)).caption(), "y left, z up");
        // RAS (the identity affine of a NIfTI file): x grows to the patient's right, drawn leftwards.
        let ras = signed([0, 1, 2], [-1.0, -1.0, 1.0]);
        assert_eq!(ras.code(), "RAS");
        assert_eq!(ViewMapping::of(Axis::Z, Some(&ras)), mapping(Axis::Z, 0, true, 1, true));
        assert_eq!(ViewMapping::of(Axis::Y, Some(&ras)), mapping(Axis::Y, 0, true, 2, true));
        assert_eq!(ViewMapping::of(Axis::X, Some(&ras)), mapping(Axis::X, 1, true, 2, true));
    }

    #[test]
    fn a_sagittal_acquisitions_views_take_their_axes_from_the_patient() {
        // DICOM sagittal: x posterior, y inferior, z to the right ("PIR").
        let o = Orientation::from_dicom([0.0, 1.0, 0.0, 0.0, 0.0, -1.0]).unwrap();
        // Axial (across y): z across, growing leftwards in the image (it points right); x (posterior) down.
        assert_eq!(ViewMapping::of(Axis::Y, Some(&o)), mapping(Axis::Y, 2, true, 0, false));
        // Coronal (across x): z across, reversed; y (inferior) down.
        assert_eq!(ViewMapping::of(Axis::X, Some(&o)), mapping(Axis::X, 2, true, 1, false));
        // Sagittal (across z): the acquired image as stored, x (posterior) right, y (inferior) down.
        assert_eq!(ViewMapping::of(Axis::Z, Some(&o)), mapping(Axis::Z, 0, false, 1, false));
    }

    #[test]
    fn every_axis_aligned_orientation_is_drawn_with_the_same_letters() {
        let permutations = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
        for axes in permutations {
            for bits in 0..8 {
                let signs = std::array::from_fn(|a| if bits >> a & 1 == 1 { -1.0 } else { 1.0 });
                let o = signed(axes, signs);
                for axis in Axis::ALL {
                    let m = ViewMapping::of(axis, Some(&o));
                    assert!(m.across != m.down && m.across != axis.index() && m.down != axis.index(), "{m:?}");
                    let expected = match o.plane_across(axis.index()).name() {
                        "Axial" => ['R', 'L', 'A', 'P'],
                        "Coronal" => ['R', 'L', 'S', 'I'],
                        _ => ['A', 'P', 'S', 'I'],
                    };
                    let l = edge_letters(&o, &m);
                    assert_eq!([l.left, l.right, l.top, l.bottom], expected, "{} {axis:?}", o.code());
                }
            }
        }
    }

    #[test]
    fn an_arranged_image_holds_the_texel_its_mapping_names() {
        let dims = [4, 3, 5];
        let las = signed([0, 1, 2], [1.0, -1.0, 1.0]);
        for axis in Axis::ALL {
            let index = 1;
            let [w, h] = crate::volume::slices::slice_size(dims, axis);
            // A slice as `volume::slices` cuts it, each pixel holding its texel's indices.
            let cut = image::RgbaImage::from_fn(w, h, |c, r| {
                let [x, y, z] = crate::volume::slices::texel_at(dims, axis, index, c, r);
                image::Rgba([x as u8, y as u8, z as u8, 255])
            });
            let m = ViewMapping::of(axis, Some(&las));
            let shown = m.arrange(cut, dims);
            assert_eq!([shown.width(), shown.height()], m.image_size(dims));
            for (col, row, px) in shown.enumerate_pixels() {
                let mut texel = m.texel_at(dims, col, row);
                texel[axis.index()] = index;
                assert_eq!(px.0, [texel[0] as u8, texel[1] as u8, texel[2] as u8, 255], "{axis:?} ({col}, {row})");
            }
        }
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
        assert_eq!(view_labels(Axis::Z, Some(&o), 0, 1, "").letters, Some(EdgeLetters { left: 'A', right: 'P', top: 'S', bottom: 'I' }));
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
        assert_eq!(ViewMapping::of(Axis::Z, Some(&o)), ViewMapping::voxel_order(Axis::Z), "drawn in the volume's layout");
    }

    #[test]
    fn screen_and_uv_agree() {
        let image = Rect::from_min_size(Pos2::new(10.0, 20.0), Vec2::new(100.0, 50.0));
        // Axial: x right, y up, so texture y = 1 is the top row.
        let axial = ViewMapping::voxel_order(Axis::Z);
        assert_eq!(screen_of(image, &axial, DVec3::new(0.25, 1.0, 0.7)), Pos2::new(35.0, 20.0));
        // Coronal: x right, z down.
        let coronal = ViewMapping::voxel_order(Axis::Y);
        assert_eq!(screen_of(image, &coronal, DVec3::new(1.0, 0.3, 0.2)), Pos2::new(110.0, 30.0));
        // Sagittal of an LAS volume: y right to left, z up.
        let sagittal = mapping(Axis::X, 1, true, 2, true);
        assert_eq!(screen_of(image, &sagittal, DVec3::new(0.5, 0.25, 0.2)), Pos2::new(85.0, 60.0));
        // A point and its image coordinates go both ways.
        let uv = sagittal.uv_of(DVec3::new(0.5, 0.25, 0.2));
        let [(a, u), (b, v)] = sagittal.texcoord_of(uv);
        assert!((a, b) == (1, 2) && (u - 0.25).abs() < 1e-12 && (v - 0.2).abs() < 1e-12, "{u} {v}");
        assert_eq!(uv_in(image, Pos2::new(60.0, 45.0)), [0.5, 0.5]);
        assert_eq!(uv_in(image, Pos2::new(0.0, 500.0)), [0.0, 1.0]);
    }
}
