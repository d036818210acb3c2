//! Where a series' slices lie: the spacing volwb stacks them with, and warnings when the file's
//! positions are not an even, untilted grid (uneven gaps, missing slices, gantry tilt).
//!
//! volwb's grid is regular and unsheared, so it does what ITK and Slicer do without their
//! optional resampling: the slices are stacked in order along the normal, `mean` apart (the
//! distance from the first to the last, divided by the gaps), which keeps the stack's extent,
//! and a warning says how far a slice may then sit from where the file puts it.

/// How far a position may be from the even grid: 1 % of the mean spacing, at least 0.01 mm
/// (DICOM positions are decimal strings, often rounded to 0.01 mm or finer).
pub(super) fn tolerance(mean: f64) -> f64 {
    (0.01 * mean.abs()).max(0.01)
}

/// A gap this many times the typical (median) gap is taken for missing slices.
pub(super) const MISSING_RATIO: f64 = 1.5;

/// The mean spacing of the slices at `along` (their distances along the unit slice normal
/// `normal`, ascending, distinct) and `positions` (their ImagePositionPatient, same order), and
/// the warnings about them, each naming `folder` (as shown) and, through `label`, the slices.
pub(super) fn spacing_and_warnings(
    folder: &str,
    along: &[f64],
    positions: &[[f64; 3]],
    normal: [f64; 3],
    label: impl Fn(usize) -> String,
) -> (f64, Vec<String>) {
    let n = along.len();
    if n < 2 {
        return (1.0, Vec::new());
    }
    let gaps: Vec<f64> = along.windows(2).map(|w| w[1] - w[0]).collect();
    let mean = (along[n - 1] - along[0]) / (n - 1) as f64;
    let tol = tolerance(mean);
    let mut warnings = Vec::new();
    let mut sorted = gaps.clone();
    sorted.sort_by(f64::total_cmp);
    // The lower median: with two gaps, the smaller is the usual one.
    let median = sorted[(sorted.len() - 1) / 2];
    let (widest, &largest) = gaps.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).expect("a gap");
    let (narrowest, &smallest) = gaps.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)).expect("a gap");
    let missing: Vec<usize> = (0..gaps.len()).filter(|&k| gaps[k] > MISSING_RATIO * median && gaps[k] - median > tol).collect();
    if !missing.is_empty() {
        let count: f64 = missing.iter().map(|&k| (gaps[k] / median).round() - 1.0).sum::<f64>().max(1.0);
        warnings.push(format!(
            "warning: {folder}: about {count:.0} slice(s) missing: {} gap(s) wider than {MISSING_RATIO} times the usual {median:.4} mm, the widest {largest:.4} mm from {} to {}; the slices are stacked {mean:.4} mm apart (the mean spacing), so those near a gap are shown off their place",
            missing.len(),
            label(widest),
            label(widest + 1),
        ));
    } else {
        let (worst, dev) =
            (0..n).map(|k| (k, (along[k] - (along[0] + k as f64 * mean)).abs())).max_by(|a, b| a.1.total_cmp(&b.1)).expect("a slice");
        if dev > tol {
            warnings.push(format!(
                "warning: {folder}: uneven slice spacing: gaps from {smallest:.4} mm ({} to {}) to {largest:.4} mm ({} to {}); stacked {mean:.4} mm apart (the mean spacing), {} is {dev:.4} mm from its place (tolerance {tol:.4} mm)",
                label(narrowest),
                label(narrowest + 1),
                label(widest),
                label(widest + 1),
                label(worst),
            ));
        }
    }
    // Tilt: the step from the first slice to the last, sideways of the normal.
    let d: [f64; 3] = std::array::from_fn(|i| positions[n - 1][i] - positions[0][i]);
    let straight = d[0] * normal[0] + d[1] * normal[1] + d[2] * normal[2];
    let side: [f64; 3] = std::array::from_fn(|i| d[i] - straight * normal[i]);
    let sideways = (side[0] * side[0] + side[1] * side[1] + side[2] * side[2]).sqrt();
    if sideways > tol {
        let angle = sideways.atan2(straight.abs()).to_degrees();
        warnings.push(format!(
            "warning: {folder}: tilted slices (gantry tilt?): the positions step {angle:.2} degrees off the slice normal, {} is {sideways:.3} mm sideways of {}; stacked unsheared along the normal, {mean:.4} mm apart",
            label(n - 1),
            label(0),
        ));
    }
    (mean, warnings)
}
