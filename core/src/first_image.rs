//! The workbench's starting parameters for a scalar volume opened without a
//! preset (issue 25): a TF that shows what the data holds, a stage and
//! density that give a readable first image, a dark background and a camera
//! that frames the volume. SPEC's defaults for a preset that leaves keys
//! out, and the CLI's, are not these: only the workbench starts here.
//!
//! - A CT in Hounsfield units (air at -1000: the 5th percentile below
//!   -500 and the range past 500) gets a TF over [-1000, 2000] HU: soft
//!   tissue faint and warm, bone bright.
//! - Anything else gets a window from the 1st to the 99.5th percentile,
//!   transparent up to Otsu's threshold (the background and noise) and a
//!   warm ramp above it. A volume with no background (more than half of its
//!   box's faces above that threshold: a crop of the body's inside) is
//!   transparent up to the threshold of the values above it instead, so its
//!   brightest tissue shows as a shape rather than the box's faces.
//! - Stage 4 (composite) with shading, faithful; the density puts an optical
//!   depth of about 3 across the box for the mean voxel; steps follow the
//!   largest dimension (64 to 384); the shadow mip is chosen from the size.
//! - The camera looks from yaw 30, pitch 20 with a 45 degree field of view
//!   at the part of the box the TF shows (the cells of a coarse grid that
//!   hold a visible voxel), as near as keeps every corner of those cells
//!   inside 92 % of the view's width and height at the view's aspect, and
//!   centred ([`frame_cells`]).
//!
//! - A DICOM MONOCHROME1 scan (high values show dark) gets the default grey
//!   ramp mirrored (low values white and opaque) over the 1st to 99.5th
//!   percentile window; its values are as stored.
//! - Voxels the file marks as padding (DICOM PixelPaddingValue) are left out
//!   of the percentiles, the threshold and the range.
//!
//! An RGBA volume keeps the parameters it is given.

use glam::Vec3;

use crate::cut::Crop;
use crate::params::{Camera, Mode, RenderParams, Stage, Transfer};
use crate::volume::{ValuesRef, Volume, VoxelData};

/// The starting parameters for `volume`, from `base` (what the workbench has), for a view of
/// `aspect` (width / height) where the camera frames it.
pub fn starting_params(volume: &Volume, base: &RenderParams, aspect: f32) -> RenderParams {
    let VoxelData::Scalar(data) = &volume.data else { return base.clone() };
    // The range the TF defaults to: without the file's padding, whose voxels the window and
    // the threshold leave out too.
    let data_range = volume.data_range().unwrap_or(data.range);
    let mut sample = subsample(&data.values, 1 << 18);
    if volume.display.default_range.is_some() {
        let kept: Vec<f32> = sample.iter().copied().filter(|v| (data_range[0]..=data_range[1]).contains(v)).collect();
        if !kept.is_empty() {
            sample = kept;
        }
    }
    let pct = |q: f64| sample[((sample.len() - 1) as f64 * q).round() as usize];
    let hounsfield = pct(0.05) < -500.0 && data_range[1] > 500.0;
    let transfer = if volume.display.inverted {
        // MONOCHROME1 (high values show dark): the default grey ramp mirrored, low values
        // white and opaque, over the window of the values.
        let (lo, hi) = (pct(0.01), pct(0.995));
        let range = if lo < hi { [lo, hi] } else { data_range };
        let grey = Transfer::default();
        Transfer {
            range: (range[0] < range[1]).then_some(range),
            opacity: grey.opacity.iter().rev().map(|&[x, a]| [1.0 - x, a]).collect(),
            color: grey.color.iter().rev().map(|&[x, r, g, b]| [1.0 - x, r, g, b]).collect(),
            gradient_opacity: None,
        }
    } else if hounsfield {
        // x = (HU + 1000) / 3000: fat -100 HU at 0.30, soft tissue 0-100 at
        // 0.33-0.37, bone from 300 HU at 0.43.
        Transfer {
            range: Some([-1000.0, 2000.0]),
            opacity: vec![[0.0, 0.0], [0.31, 0.0], [0.34, 0.04], [0.4, 0.04], [0.43, 0.0], [0.45, 0.35], [0.6, 0.85], [1.0, 0.95]],
            color: vec![[0.0, 0.55, 0.25, 0.15], [0.36, 0.9, 0.55, 0.4], [0.45, 1.0, 0.93, 0.82], [1.0, 1.0, 1.0, 1.0]],
            gradient_opacity: None,
        }
    } else {
        let (lo, hi) = (pct(0.01), pct(0.995));
        let range = if lo < hi { [lo, hi] } else { data_range };
        // Transparent up to the foreground's threshold (Otsu's, between the
        // background's values and the rest), then a ramp.
        let t = if range[0] < range[1] {
            (foreground_cut(volume, &data.values, data_range, &sample, range) - range[0]) / (range[1] - range[0])
        } else {
            0.2
        };
        let t = t.clamp(0.02, 0.8);
        Transfer {
            range: (range[0] < range[1]).then_some(range),
            opacity: vec![[0.0, 0.0], [t, 0.0], [t + 0.3 * (1.0 - t), 0.3], [1.0, 0.8]],
            color: vec![[0.0, 0.35, 0.15, 0.1], [0.5, 0.85, 0.6, 0.45], [1.0, 1.0, 0.96, 0.9]],
            gradient_opacity: None,
        }
    };
    let tf_range = transfer.effective_range(data_range);
    let mean_alpha = sample.iter().map(|&v| transfer.alpha_at(Transfer::position(tf_range, v)) as f64).sum::<f64>() / sample.len() as f64;
    let h = volume.box_half_extent();
    // An optical depth of about 3 across the box (2 max(h) long) for the mean voxel.
    let density = (3.0 / (mean_alpha.max(1e-4) * 2.0 * h.max_element() as f64)).clamp(2.0, 200.0) as f32;
    let (yaw_deg, pitch_deg, fov_y_deg) = FIRST_VIEW;
    let cells = visible_cells(volume, &data.values, &transfer, tf_range);
    let (target, distance) = frame_cells(&cells, h, yaw_deg, pitch_deg, fov_y_deg, aspect);
    let largest = *volume.dims.iter().max().expect("three dims");
    RenderParams {
        stage: Stage::Composite,
        mode: Mode::Faithful,
        shading: true,
        density,
        steps: largest.clamp(64, 384),
        shadow_mip_auto: true,
        background: Vec3::new(0.08, 0.08, 0.1),
        camera: Camera { yaw_deg, pitch_deg, distance, fov_y_deg, target },
        transfer,
        iso_value: None,
        time: 0,
        crop: Crop::default(),
        clip: Vec::new(),
        ..base.clone()
    }
}

/// A camera for `volume` opened without a preset whose parameters are kept
/// (an RGBA volume): the first image's angles and field of view, framing
/// the whole box in a view of `aspect` as [`starting_params`] frames the
/// part the TF shows. The previous volume's camera (a preset's, close to a
/// small box or seeing it from below) does not fit a new one.
pub fn framing_camera(volume: &Volume, aspect: f32) -> Camera {
    let (yaw_deg, pitch_deg, fov_y_deg) = FIRST_VIEW;
    let (target, distance) = frame_cells(&[(Vec3::ZERO, Vec3::ONE)], volume.box_half_extent(), yaw_deg, pitch_deg, fov_y_deg, aspect);
    Camera { yaw_deg, pitch_deg, distance, fov_y_deg, target }
}

/// The first image's yaw, pitch and vertical field of view, degrees.
const FIRST_VIEW: (f32, f32, f32) = (30.0, 20.0, 45.0);

/// At most this many cells along each axis in [`visible_cells`].
const FRAME_CELLS: u32 = 24;

/// The cells of a coarse grid (at most [`FRAME_CELLS`] along each axis) that
/// hold a voxel `transfer` gives an opacity (over `tf_range`), as
/// texture-coordinate boxes `(lo, hi)`, read on a grid of at most about 2^21
/// voxels; the whole box when none is visible. A voxel's box is its cell
/// `[i, i + 1) / n`, so a cell reaches the faces where the data does.
fn visible_cells<'a>(volume: &Volume, values: impl Into<ValuesRef<'a>>, transfer: &Transfer, tf_range: [f32; 2]) -> Vec<(Vec3, Vec3)> {
    let [nx, ny, nz] = volume.dims;
    let cells = volume.dims.map(|n| n.min(FRAME_CELLS));
    let cell_of = |a: usize, c: u32| (c as u64 * cells[a] as u64 / volume.dims[a] as u64) as usize;
    let mut occupied = vec![false; cells.iter().map(|&c| c as usize).product()];
    let values = values.into();
    let stride = crate::volume::grid_stride(values.len(), 1 << 21) as u32;
    for z in (0..nz).step_by(stride as usize) {
        for y in (0..ny).step_by(stride as usize) {
            let row = (nx as usize) * (y as usize + ny as usize * z as usize);
            let cell_row = cells[0] as usize * (cell_of(1, y) + cells[1] as usize * cell_of(2, z));
            for x in (0..nx).step_by(stride as usize) {
                if transfer.alpha_at(Transfer::position(tf_range, values.get(row + x as usize))) > 0.0 {
                    occupied[cell_row + cell_of(0, x)] = true;
                }
            }
        }
    }
    // Cell k along axis a covers voxels [k n / c, (k + 1) n / c): texture coordinates [k / c, (k + 1) / c).
    let boxes: Vec<(Vec3, Vec3)> = occupied
        .iter()
        .enumerate()
        .filter(|(_, o)| **o)
        .map(|(i, _)| {
            let k = [i % cells[0] as usize, i / cells[0] as usize % cells[1] as usize, i / (cells[0] * cells[1]) as usize];
            let lo = Vec3::from_array(std::array::from_fn(|a| k[a] as f32 / cells[a] as f32));
            let hi = Vec3::from_array(std::array::from_fn(|a| (k[a] + 1) as f32 / cells[a] as f32));
            (lo, hi)
        })
        .collect();
    if boxes.is_empty() { vec![(Vec3::ZERO, Vec3::ONE)] } else { boxes }
}

/// How much of the view's half width and half height the framed data may reach.
const FRAME_MARGIN: f64 = 0.92;

/// The camera target and distance that frame `cells` (texture-coordinate
/// boxes of a box of half extent `h`) seen from `yaw_deg`, `pitch_deg`, in a
/// view of `aspect` (width / height) and a vertical field of view of
/// `fov_y_deg`: every corner of every cell inside [`FRAME_MARGIN`] of the
/// view's width and height, centred across and up. Not nearer than frames a
/// sphere of half the box's bounding sphere, so that a speck does not fill
/// the view.
///
/// With the viewing direction fixed, moving the target across (`right`) or
/// up (`up`) moves the eye with it and leaves each corner's depth alone. A
/// corner at `x` across and `z` deeper than the target is inside the view's
/// half width `t` (the tangent) at distance `d` when `|x - tx| <= t (d + z)`:
/// `d >= (x - tx) / t - z` and `d >= (tx - x) / t - z`. With `A` the largest
/// `x / t - z` and `B` the largest `-x / t - z`, the least `d` is
/// `(A + B) / 2`; the same holds up the view. The distance is the larger of
/// the two (and the floor), so the shift that centres the data at it is
/// found afterwards, axis by axis.
fn frame_cells(cells: &[(Vec3, Vec3)], h: Vec3, yaw_deg: f32, pitch_deg: f32, fov_y_deg: f32, aspect: f32) -> (Vec3, f32) {
    let frame = crate::camera::CameraFrame::new(&Camera { yaw_deg, pitch_deg, distance: 1.0, fov_y_deg, target: Vec3::ZERO }, 1, 1);
    let (right, up, forward) = (frame.right, frame.up, frame.forward);
    let tan_y = frame.tan_half_fov * FRAME_MARGIN;
    let tan_x = frame.tan_half_fov * aspect.max(1e-3) as f64 * FRAME_MARGIN;
    let world = |t: Vec3| ((2.0 * t - Vec3::ONE) * h).as_dvec3();
    let corners: Vec<glam::DVec3> = cells
        .iter()
        .flat_map(|&(lo, hi)| (0..8).map(move |c| Vec3::new([lo.x, hi.x][c & 1], [lo.y, hi.y][c >> 1 & 1], [lo.z, hi.z][c >> 2])))
        .map(world)
        .collect();
    // The least distance across one view axis `along` with half-view tangent `t`.
    let fit = |along: glam::DVec3, t: f64| {
        let (mut a, mut b) = (f64::MIN, f64::MIN);
        for q in &corners {
            let (x, z) = (q.dot(along), q.dot(forward));
            a = a.max(x / t - z);
            b = b.max(-x / t - z);
        }
        0.5 * (a + b)
    };
    let (dx, dy) = (fit(right, tan_x), fit(up, tan_y));
    let floor = 0.5 * h.length() as f64 / frame.tan_half_fov.min(frame.tan_half_fov * aspect as f64).atan().sin();
    let distance = dx.max(dy).max(floor);
    // At that distance, the shift that leaves as much room on either side:
    // the left edge's reach less the right's grows with the shift.
    let centred = |along: glam::DVec3| {
        let reach = |shift: f64| {
            let (mut plus, mut minus) = (f64::MIN, f64::MIN);
            for q in &corners {
                let depth = distance + q.dot(forward);
                let x = q.dot(along) - shift;
                plus = plus.max(x / depth);
                minus = minus.max(-x / depth);
            }
            minus - plus
        };
        let (mut lo, mut hi) = (-2.0 * h.length() as f64, 2.0 * h.length() as f64);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if reach(mid) < 0.0 { lo = mid } else { hi = mid }
        }
        0.5 * (lo + hi)
    };
    ((centred(right) * right + centred(up) * up).as_vec3(), distance as f32)
}

/// Where the TF's ramp starts for a volume that is not a Hounsfield CT:
/// Otsu's threshold of the `sample` (sorted) over `range`, which splits the
/// background (air and noise around the body) from the body. When most of
/// the box's faces are above it, there is no background: the volume is a
/// crop of the body's inside (`anatomical.nii`, a brain's inside), whose
/// faces would show as a textured box. The cut is then Otsu's threshold of
/// the part above the first one, so the brightest class (white matter in a
/// T1 brain) shows as a shape and the rest is clear.
fn foreground_cut<'a>(volume: &Volume, values: impl Into<ValuesRef<'a>>, kept: [f32; 2], sample: &[f32], range: [f32; 2]) -> f32 {
    let cut = otsu(sample, range);
    if shell_share_above(volume, values, kept, cut) <= 0.5 {
        return cut;
    }
    let upper = &sample[sample.partition_point(|&v| v <= cut)..];
    if upper.is_empty() { cut } else { otsu(upper, [cut, range[1]]) }
}

/// Otsu's threshold of sorted `values` over `range` (256 bins): the value
/// that best splits them into two classes.
fn otsu(values: &[f32], range: [f32; 2]) -> f32 {
    let bins = 256usize;
    let scale = bins as f32 / (range[1] - range[0]);
    let mut histogram = vec![0f64; bins];
    for &v in values {
        histogram[(((v - range[0]) * scale) as usize).min(bins - 1)] += 1.0;
    }
    let total: f64 = histogram.iter().sum();
    let sum_all: f64 = histogram.iter().enumerate().map(|(i, &c)| i as f64 * c).sum();
    let (mut weight_below, mut sum_below, mut best, mut best_bin) = (0.0, 0.0, -1.0, 0);
    for (i, &c) in histogram.iter().enumerate() {
        weight_below += c;
        sum_below += i as f64 * c;
        let weight_above = total - weight_below;
        if weight_below == 0.0 || weight_above == 0.0 {
            continue;
        }
        let between = weight_below * weight_above * (sum_below / weight_below - (sum_all - sum_below) / weight_above).powi(2);
        if between > best {
            best = between;
            best_bin = i;
        }
    }
    range[0] + (best_bin as f32 + 1.0) / scale
}

/// The share of the voxels on the box's six faces (padding left out: those
/// outside `kept`) whose value is above `cut`.
fn shell_share_above<'a>(volume: &Volume, values: impl Into<ValuesRef<'a>>, kept: [f32; 2], cut: f32) -> f64 {
    let values = values.into();
    let [nx, ny, nz] = volume.dims;
    let (mut above, mut all) = (0u64, 0u64);
    let mut count = |x: u32, y: u32, z: u32| {
        let v = values.get(volume.index(x, y, z));
        if (kept[0]..=kept[1]).contains(&v) {
            all += 1;
            above += u64::from(v > cut);
        }
    };
    // Each face on a grid of at most 128 x 128 voxels.
    let grid = |n: u32| (0..n).step_by((n as usize).div_ceil(128).max(1));
    for a in grid(ny) {
        for b in grid(nz) {
            count(0, a, b);
            count(nx - 1, a, b);
        }
    }
    for a in grid(nx) {
        for b in grid(nz) {
            count(a, 0, b);
            count(a, ny - 1, b);
        }
        for b in grid(ny) {
            count(a, b, 0);
            count(a, b, nz - 1);
        }
    }
    if all == 0 { 0.0 } else { above as f64 / all as f64 }
}

/// Up to `most` values spread evenly over `values`, sorted.
fn subsample<'a>(values: impl Into<ValuesRef<'a>>, most: usize) -> Vec<f32> {
    let values = values.into();
    let stride = values.len().div_ceil(most).max(1);
    let mut sample: Vec<f32> = values.iter().step_by(stride).collect();
    sample.sort_by(f32::total_cmp);
    sample
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::load;
    use crate::volume::mips::MipChain;

    /// The workbench's 3D view at 1280 x 800 (the window's default size): 802 x 635 pixels, as
    /// its Timing panel reports; the coverage is measured on a quarter of it at that aspect.
    const VIEW: (u32, u32) = (802, 635);
    const ASPECT: f32 = VIEW.0 as f32 / VIEW.1 as f32;

    /// Share of pixels that differ from the background by more than 16 levels, and how many
    /// of those are on the image's outermost ring of pixels (clipped at the view's edges).
    fn coverage_and_edge(volume: &Volume, params: &RenderParams) -> (f64, usize) {
        let mips = MipChain::build(volume);
        let (w, h) = (VIEW.0 / 4, VIEW.1 / 4);
        let image = crate::reference::render(volume, &mips, params, w, h);
        if let Some(dir) = std::env::var_os("VOLWB_SAVE_FIRST") {
            image.save(std::path::Path::new(&dir).join(format!("{}.png", volume.source.replace('/', "_")))).unwrap();
        }
        let bg = (params.background * 255.0).round();
        let shown = |p: &image::Rgba<u8>| (0..3).any(|c| (p.0[c] as f32 - bg[c]).abs() > 16.0);
        let count = image.pixels().filter(|p| shown(p)).count();
        let edge = image.enumerate_pixels().filter(|(x, y, p)| (*x == 0 || *y == 0 || *x == w - 1 || *y == h - 1) && shown(p)).count();
        (count as f64 / (w * h) as f64, edge)
    }

    fn coverage(volume: &Volume, params: &RenderParams) -> f64 {
        coverage_and_edge(volume, params).0
    }

    #[test]
    fn every_shipped_scan_fills_a_fifth_of_the_view_and_stays_whole() {
        let data = crate::repo_path("data/scalar/").display().to_string();
        // Scans, not label maps; short_5x4x3.mgh (5 x 4 x 3 counting values) and test.mgz
        // are format tests, measured all the same.
        for name in [
            "HeadMRVolume.mhd",
            "anatomical.nii",
            "someones_anatomy.nii.gz",
            "headsq/quarter.nhdr",
            "stent_64x64x128_uint8.raw",
            "stent_pulse_4d.nii.gz",
            "dicom-ct5n",
            "BallBinary30x30x30_gz.nrrd",
            "example_nifti2.nii.gz",
            "test.mgz",
            "short_5x4x3.mgh",
        ] {
            let volume = load::load(&format!("{data}{name}")).unwrap();
            let params = starting_params(&volume, &RenderParams::default(), ASPECT);
            let (share, edge) = coverage_and_edge(&volume, &params);
            eprintln!("{name}: {:.0} %, {edge} pixels on the edge", share * 100.0);
            if std::env::var_os("VOLWB_SAVE_FIRST").is_none() {
                assert!(share >= 0.2, "{name}: the volume covers {:.0} % of the view", share * 100.0);
                assert_eq!(edge, 0, "{name}: the volume reaches the view's edge");
            }
        }
    }

    #[test]
    fn the_framing_fits_the_view_it_is_shown_in() {
        // A box twice as wide as it is tall and deep, seen in a wide view and a tall one: the
        // wide view's camera comes nearer, and each keeps every corner inside.
        let volume = Volume::scalar([64, 32, 32], vec![1.0; 64 * 32 * 32], "slab");
        let h = volume.box_half_extent();
        let cells = [(Vec3::ZERO, Vec3::ONE)];
        let (mut distances, corners) =
            (Vec::new(), (0..8).map(|c| Vec3::new([-h.x, h.x][c & 1], [-h.y, h.y][c >> 1 & 1], [-h.z, h.z][c >> 2])));
        let corners: Vec<Vec3> = corners.collect();
        for (w, ht) in [(1600u32, 800u32), (400, 800)] {
            let (target, distance) = frame_cells(&cells, h, 30.0, 20.0, 45.0, w as f32 / ht as f32);
            let frame =
                crate::camera::CameraFrame::new(&Camera { yaw_deg: 30.0, pitch_deg: 20.0, distance, fov_y_deg: 45.0, target }, w, ht);
            let points: Vec<glam::DVec2> = corners.iter().map(|c| frame.project(c.as_dvec3(), w, ht).unwrap()).collect();
            let (min, max) = points.iter().fold((glam::DVec2::MAX, glam::DVec2::MIN), |(a, b), p| (a.min(*p), b.max(*p)));
            let size = glam::DVec2::new(w as f64, ht as f64);
            // Inside the margin, touching it along one axis, and centred.
            assert!(min.cmpge(glam::DVec2::ZERO).all() && max.cmple(size).all(), "{w}x{ht}: corners {min} .. {max}");
            let reach = ((max - min) / (FRAME_MARGIN * size)).max_element();
            assert!((reach - 1.0).abs() < 1e-3, "{w}x{ht}: the corners span {reach} of the margin");
            assert!(((min + max) * 0.5 - size * 0.5).abs().max_element() < 1e-3 * size.max_element(), "{w}x{ht}: off centre");
            distances.push(distance);
        }
        assert!(distances[0] < distances[1], "the wide view frames nearer: {distances:?}");
    }

    #[test]
    fn a_crop_of_a_brain_shows_its_brightest_tissue_not_its_box() {
        // anatomical.nii: 33 x 41 x 25 voxels inside a T1 brain, its faces tissue, not air.
        let volume = load::load(&crate::repo_path("data/scalar/anatomical.nii").display().to_string()).unwrap();
        let params = starting_params(&volume, &RenderParams::default(), ASPECT);
        let VoxelData::Scalar(data) = &volume.data else { panic!("anatomical.nii is scalar") };
        let range = params.transfer.effective_range(data.range);
        let clear = data.values.iter().filter(|&v| params.transfer.alpha_at(Transfer::position(range, v)) == 0.0).count();
        let clear = clear as f64 / data.values.len() as f64;
        // Otsu's cut alone left 32 % of the voxels clear and the box's faces showing.
        assert!(clear > 0.6, "{:.0} % of the voxels are clear", clear * 100.0);
        // What shows fills a fifth of the view but leaves a good part of the box's outline clear.
        let first = coverage(&volume, &params);
        let opaque = Transfer { opacity: vec![[0.0, 1.0], [1.0, 1.0]], ..params.transfer.clone() };
        let outline = coverage(&volume, &RenderParams { transfer: opaque, density: 200.0, ..params.clone() });
        eprintln!("anatomical.nii: {:.0} % clear, covers {first:.2} of the view, its box {outline:.2}", clear * 100.0);
        assert!(first >= 0.2 && first < 0.8 * outline, "the first image covers {first:.2} of the view, the box {outline:.2}");
    }

    #[test]
    fn the_shell_tells_a_body_in_air_from_a_crop() {
        // A bright ball in a dark box: its faces are background.
        let n = 16u32;
        let ball: Vec<f32> = (0..n * n * n)
            .map(|i| {
                let p = [i % n, i / n % n, i / (n * n)].map(|c| c as f32 - 7.5);
                if p.iter().map(|c| c * c).sum::<f32>() < 36.0 { 100.0 } else { 5.0 }
            })
            .collect();
        let ball = Volume::scalar([n; 3], ball, "ball");
        let VoxelData::Scalar(data) = &ball.data else { unreachable!() };
        assert_eq!(shell_share_above(&ball, &data.values, data.range, 50.0), 0.0);
        let sample = subsample(&data.values, 1 << 18);
        let cut = foreground_cut(&ball, &data.values, data.range, &sample, data.range);
        assert!((5.0..100.0).contains(&cut), "Otsu's cut between the two: {cut}");
        // The same values with the box's faces bright: every face voxel is above the cut.
        let mut crop = data.values.to_vec();
        for (i, v) in crop.iter_mut().enumerate() {
            let p = [i as u32 % n, i as u32 / n % n, i as u32 / (n * n)];
            if p.iter().any(|&c| c == 0 || c == n - 1) {
                *v = 100.0;
            }
        }
        let crop = Volume::scalar([n; 3], crop, "crop");
        assert_eq!(shell_share_above(&crop, &crop.scalar_data().unwrap().values, [0.0, 100.0], 50.0), 1.0);
    }

    #[test]
    fn a_hounsfield_ct_gets_the_ct_window_and_rgba_keeps_its_parameters() {
        let mut values = vec![-1000.0f32; 4096];
        values[..600].iter_mut().for_each(|v| *v = 40.0);
        values[..100].iter_mut().for_each(|v| *v = 1200.0);
        let ct = Volume::scalar([16, 16, 16], values, "ct");
        assert_eq!(starting_params(&ct, &RenderParams::default(), ASPECT).transfer.range, Some([-1000.0, 2000.0]));
        let mr = Volume::scalar([2, 2, 2], (0..8).map(|i| i as f32 * 10.0).collect(), "mr");
        let p = starting_params(&mr, &RenderParams::default(), ASPECT);
        assert_eq!((p.stage, p.shading, p.transfer.range), (Stage::Composite, true, Some([0.0, 70.0])));
        // MONOCHROME1: the default grey ramp mirrored over the window; the values are not.
        let mut xray = mr.clone();
        xray.display.inverted = true;
        let p = starting_params(&xray, &RenderParams::default(), ASPECT);
        assert_eq!(p.transfer.range, Some([0.0, 70.0]));
        assert_eq!((p.transfer.alpha_at(0.0), p.transfer.alpha_at(1.0)), (1.0, 0.0));
        assert_eq!((p.transfer.rgb_at(0.0), p.transfer.rgb_at(1.0)), (Vec3::ONE, Vec3::ZERO));
        assert!(xray.scalar_data() == mr.scalar_data());
        // Padding kept out of the range: the window is that of the other values.
        let mut padded = Volume::scalar([2, 2, 2], vec![-2000.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0], "padded");
        padded.display.default_range = Some([10.0, 70.0]);
        assert_eq!(padded.data_range(), Some([10.0, 70.0]));
        assert_eq!(starting_params(&padded, &RenderParams::default(), ASPECT).transfer.range, Some([10.0, 70.0]));
        let house = crate::volume::house::house(8);
        let base = RenderParams { steps: 77, ..RenderParams::default() };
        assert_eq!(starting_params(&house, &base, ASPECT), base);
        // Its camera alone is fitted, with the whole box in view.
        let camera = framing_camera(&house, ASPECT);
        let (share, edge) = coverage_and_edge(&house, &RenderParams { camera, ..base });
        assert!(share > 0.2 && edge == 0, "the house covers {share:.2} of the view, {edge} pixels on its edge");
    }
}
