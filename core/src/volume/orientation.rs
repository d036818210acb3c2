//! Where a volume's voxel axes point in the patient (issue 25), read from the file's header for
//! display only: the slice views name their planes and edges with it; rendering, the world box and
//! the camera stay in voxel axes (SPEC §1, §6).
//!
//! The convention is DICOM's LPS: patient +x is the patient's left, +y posterior, +z superior.
//! Formats in RAS (NIfTI, MGH) have their x and y flipped on reading. An [`Orientation`] holds, for
//! each voxel index axis i, j, k (x, y, z of the volume), the unit vector it points along in LPS:
//! the direction cosines without the spacing.

/// The patient directions of the voxel axes, in LPS ([module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orientation {
    /// `columns[a]`: the unit LPS vector voxel axis `a` (0 = x, 1 = y, 2 = z) points along.
    pub columns: [[f64; 3]; 3],
}

/// A slice plane by its patient name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PatientPlane {
    /// Normal along superior-inferior (LPS z).
    Axial,
    /// Normal along anterior-posterior (LPS y).
    Coronal,
    /// Normal along left-right (LPS x).
    Sagittal,
}

impl PatientPlane {
    /// "Axial", "Coronal", "Sagittal".
    pub fn name(self) -> &'static str {
        match self {
            PatientPlane::Axial => "Axial",
            PatientPlane::Coronal => "Coronal",
            PatientPlane::Sagittal => "Sagittal",
        }
    }

    /// The plane whose normal is the LPS axis `patient_axis` (0 = x, 1 = y, 2 = z).
    pub fn of_normal(patient_axis: usize) -> Self {
        [PatientPlane::Sagittal, PatientPlane::Coronal, PatientPlane::Axial][patient_axis]
    }
}

/// Below this largest |component| (cos 30 degrees) a voxel axis is oblique: it is more than 30
/// degrees off every patient axis.
pub const OBLIQUE_COS: f64 = 0.866_025_403_784_438_6;

/// The patient letter of the direction `dir` (LPS, any length): that of its largest component,
/// `L`/`R` for x, `P`/`A` for y, `S`/`I` for z; `?` for a zero or non-finite vector.
pub fn letter_of(dir: [f64; 3]) -> char {
    let Some(a) = dominant(dir) else { return '?' };
    let positive = dir[a] > 0.0;
    match (a, positive) {
        (0, true) => 'L',
        (0, false) => 'R',
        (1, true) => 'P',
        (1, false) => 'A',
        (2, true) => 'S',
        _ => 'I',
    }
}

/// The index of the largest |component| (`None` for a zero or non-finite vector).
fn dominant(dir: [f64; 3]) -> Option<usize> {
    if dir.iter().any(|c| !c.is_finite()) || dir.iter().all(|&c| c == 0.0) {
        return None;
    }
    (0..3).max_by(|&a, &b| dir[a].abs().total_cmp(&dir[b].abs()))
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

impl Orientation {
    /// The identity: x left, y posterior, z superior ("LPS").
    pub const LPS: Orientation = Orientation { columns: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] };

    /// From the LPS directions of the voxel axes, any non-zero lengths (spacing included, as in an
    /// affine's columns); `None` when one is zero or not finite, or two are (nearly) parallel.
    pub fn from_lps_columns(columns: [[f64; 3]; 3]) -> Option<Self> {
        let mut unit = [[0.0; 3]; 3];
        for (u, c) in unit.iter_mut().zip(columns) {
            let n = norm(c);
            if !n.is_finite() || n <= 0.0 {
                return None;
            }
            *u = c.map(|x| x / n);
        }
        // The three must span space: |det| of unit columns well above 0.
        let det = cross(unit[0], unit[1]).iter().zip(unit[2]).map(|(a, b)| a * b).sum::<f64>();
        (det.abs() > 1e-3).then_some(Self { columns: unit })
    }

    /// From RAS directions (NIfTI, FreeSurfer): x and y flipped to LPS.
    pub fn from_ras_columns(columns: [[f64; 3]; 3]) -> Option<Self> {
        Self::from_lps_columns(columns.map(|c| [-c[0], -c[1], c[2]]))
    }

    /// From the rows of a 3x3 matrix whose columns are the voxel axes (an affine's 3x3 part, RAS).
    pub fn from_ras_rows(rows: [[f64; 3]; 3]) -> Option<Self> {
        Self::from_ras_columns(std::array::from_fn(|j| [rows[0][j], rows[1][j], rows[2][j]]))
    }

    /// From a code of three letters, one for each voxel axis, each naming the end the axis
    /// comes *from*: MetaIO's `AnatomicalOrientation` (its letters stand for `MET_ORIENTATION_RL`,
    /// `_AP`, `_IS`, ...: "R" is right to left) and ITK's `ITK_COORDINATE_ORIENTATION_*` names.
    /// So "RAI" is x toward the left, y posterior, z superior: DICOM's LPS, the identity here.
    /// Case is ignored. An error says what is wrong with any other code (a letter that is not
    /// one of R L A P S I, two letters on one patient axis, not three letters).
    pub fn from_origin_letters(code: &str) -> Result<Self, String> {
        let letters: Vec<char> = code.trim().chars().map(|c| c.to_ascii_uppercase()).collect();
        if letters.len() != 3 {
            return Err(format!("{code:?} is not three letters"));
        }
        let mut columns = [[0.0; 3]; 3];
        for (column, &letter) in columns.iter_mut().zip(&letters) {
            // The direction the axis points to, in LPS: away from the end it comes from.
            *column = match letter {
                'R' => [1.0, 0.0, 0.0],
                'L' => [-1.0, 0.0, 0.0],
                'A' => [0.0, 1.0, 0.0],
                'P' => [0.0, -1.0, 0.0],
                'I' => [0.0, 0.0, 1.0],
                'S' => [0.0, 0.0, -1.0],
                other => return Err(format!("{code:?}: {other:?} is not one of R, L, A, P, S, I")),
            };
        }
        Self::from_lps_columns(columns).ok_or_else(|| format!("{code:?} names one patient axis twice"))
    }

    /// DICOM: ImageOrientationPatient's row direction (along x, the columns of a row) and column
    /// direction (along y), and the slice direction (along z): the cross product row x column,
    /// which is the way the loader orders slices (ascending along it).
    pub fn from_dicom(iop: [f64; 6]) -> Option<Self> {
        let (row, col) = ([iop[0], iop[1], iop[2]], [iop[3], iop[4], iop[5]]);
        Self::from_lps_columns([row, col, cross(row, col)])
    }

    /// The patient letter voxel axis `axis` (0 = x, 1 = y, 2 = z) points to.
    pub fn axis_letter(&self, axis: usize) -> char {
        letter_of(self.columns[axis])
    }

    /// The letter of the opposite end of voxel axis `axis`.
    pub fn axis_letter_negative(&self, axis: usize) -> char {
        letter_of(self.columns[axis].map(|c| -c))
    }

    /// Where +x, +y, +z point, e.g. "LPS" (DICOM's usual), "RAS", "LAS" (nibabel's `aff2axcodes`).
    pub fn code(&self) -> String {
        (0..3).map(|a| self.axis_letter(a)).collect()
    }

    /// Whether some voxel axis is more than 30 degrees off every patient axis ([`OBLIQUE_COS`]).
    pub fn is_oblique(&self) -> bool {
        self.columns.iter().any(|c| c.iter().fold(0.0f64, |m, x| m.max(x.abs())) < OBLIQUE_COS)
    }

    /// For each voxel axis, the patient axis (LPS 0 = x, 1 = y, 2 = z) it is taken to run along:
    /// the one-to-one assignment with the largest sum of |cosines| (so two voxel axes near 45
    /// degrees never claim the same patient axis).
    pub fn patient_axes(&self) -> [usize; 3] {
        const PERMUTATIONS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
        let score = |p: &[usize; 3]| (0..3).map(|a| self.columns[a][p[a]].abs()).sum::<f64>();
        *PERMUTATIONS.iter().max_by(|a, b| score(a).total_cmp(&score(b))).expect("six permutations")
    }

    /// The plane of a slice across voxel axis `axis` (its normal): the plane of the patient axis
    /// that voxel axis runs along.
    pub fn plane_across(&self, axis: usize) -> PatientPlane {
        PatientPlane::of_normal(self.patient_axes()[axis])
    }

    /// The voxel axis that is the slice normal of `plane`.
    pub fn normal_axis(&self, plane: PatientPlane) -> usize {
        (0..3).find(|&a| self.plane_across(a) == plane).expect("the assignment is one-to-one")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn letters_follow_lps() {
        assert_eq!(Orientation::LPS.code(), "LPS");
        assert_eq!((letter_of([-1.0, 0.0, 0.0]), letter_of([0.0, -0.2, 0.1]), letter_of([0.1, 0.0, -3.0])), ('R', 'A', 'I'));
        assert_eq!(letter_of([0.0; 3]), '?');
        assert_eq!(Orientation::LPS.axis_letter_negative(1), 'A');
        assert!(!Orientation::LPS.is_oblique());
        assert_eq!(Orientation::LPS.normal_axis(PatientPlane::Axial), 2);
        assert_eq!(Orientation::LPS.plane_across(0), PatientPlane::Sagittal);
    }

    #[test]
    fn origin_letters_name_where_each_axis_comes_from() {
        // ITK's MetaImage writer puts "RAI" for the identity direction: LPS.
        assert_eq!(Orientation::from_origin_letters("RAI"), Ok(Orientation::LPS));
        // "LPS" read as origins: x toward the right, y anterior, z inferior.
        let lps = Orientation::from_origin_letters("lps").unwrap();
        assert_eq!(lps.columns, [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]);
        assert_eq!(lps.code(), "RAI");
        // A sagittal stack written PIR: x toward A, y toward S, z toward L.
        assert_eq!(Orientation::from_origin_letters("PIR").unwrap().code(), "ASL");
        for bad in ["RAX", "RRI", "RA", "RAIS", "???", ""] {
            let e = Orientation::from_origin_letters(bad).unwrap_err();
            assert!(e.contains(&format!("{bad:?}")), "{bad}: {e}");
        }
    }

    #[test]
    fn ras_columns_flip_x_and_y() {
        // The identity affine of a NIfTI file is RAS; as LPS its x and y run the other way.
        let ras = Orientation::from_ras_rows([[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]]).unwrap();
        assert_eq!(ras.code(), "RAS");
        assert_eq!(ras.columns[0], [-1.0, 0.0, 0.0]);
        // A coronal acquisition: x right to left, y superior to inferior, z anterior to posterior.
        let coronal = Orientation::from_lps_columns([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]).unwrap();
        assert_eq!(coronal.code(), "LIP");
        assert_eq!(coronal.normal_axis(PatientPlane::Axial), 1);
        assert_eq!(coronal.normal_axis(PatientPlane::Coronal), 2);
        assert_eq!(coronal.plane_across(0), PatientPlane::Sagittal);
    }

    #[test]
    fn oblique_and_degenerate_axes() {
        let (c, s) = (40f64.to_radians().cos(), 40f64.to_radians().sin());
        // Rotated 40 degrees about z: x and y are oblique, still one-to-one.
        let o = Orientation::from_lps_columns([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]).unwrap();
        assert!(o.is_oblique());
        assert_eq!(o.code(), "LPS");
        assert_eq!(o.patient_axes(), [0, 1, 2]);
        // 45 degrees exactly: the letters tie-break, the planes stay one-to-one.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let o45 = Orientation::from_lps_columns([[h, h, 0.0], [-h, h, 0.0], [0.0, 0.0, 1.0]]).unwrap();
        let axes = o45.patient_axes();
        assert!(axes[0] != axes[1] && axes[2] == 2, "{axes:?}");
        // 20 degrees is not oblique.
        let (c20, s20) = (20f64.to_radians().cos(), 20f64.to_radians().sin());
        assert!(!Orientation::from_lps_columns([[c20, s20, 0.0], [-s20, c20, 0.0], [0.0, 0.0, 1.0]]).unwrap().is_oblique());
        assert_eq!(Orientation::from_lps_columns([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), None, "parallel");
        assert_eq!(Orientation::from_lps_columns([[0.0; 3], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), None, "zero");
        assert_eq!(Orientation::from_lps_columns([[f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), None);
    }

    #[test]
    fn dicom_slices_run_along_row_cross_column() {
        // Axial: rows along +x (to the left), columns along +y (posterior): slices ascend superior.
        assert_eq!(Orientation::from_dicom([1.0, 0.0, 0.0, 0.0, 1.0, 0.0]).unwrap().code(), "LPS");
        // Sagittal: rows posterior, columns inferior; row x column = (0,1,0) x (0,0,-1) = (-1,0,0).
        let sagittal = Orientation::from_dicom([0.0, 1.0, 0.0, 0.0, 0.0, -1.0]).unwrap();
        assert_eq!(sagittal.code(), "PIR");
        assert_eq!(sagittal.normal_axis(PatientPlane::Sagittal), 2);
        assert_eq!(Orientation::from_dicom([1.0, 0.0, 0.0, 1.0, 0.0, 0.0]), None);
    }
}
