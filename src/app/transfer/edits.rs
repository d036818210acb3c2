//! The transfer-function edits behind the editor, free of any widget: adding
//! points and stops, setting the range, window/level, spreading a colour
//! map over the opacity window and recognising one, and the SPEC §6
//! validity every edit keeps ([`is_valid`]).

use egui::Vec2;
use glam::Vec3;

use crate::app::transfer::colormap::Colormap;
use crate::params::Transfer;

/// Smallest x gap kept between neighbouring points, so x stays strictly increasing.
pub const MIN_GAP: f32 = 1e-4;

/// Colour stops a colour map is sampled to.
pub const COLORMAP_STOPS: usize = 16;

/// A thing in the graph that can be picked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Handle {
    /// `transfer.opacity[i]`.
    Opacity(usize),
    /// `transfer.color[i]`.
    Color(usize),
    /// The data value at TF position 0.
    RangeLo,
    /// The data value at TF position 1.
    RangeHi,
}

/// `x` kept strictly between the x of points `i - 1` and `i + 1` (by [`MIN_GAP`])
/// and in [0, 1]; the old x where the neighbours leave no room.
pub(super) fn clamp_between(xs: &[f32], i: usize, x: f32) -> f32 {
    let lo = if i > 0 { xs[i - 1] + MIN_GAP } else { 0.0 };
    let hi = if i + 1 < xs.len() { xs[i + 1] - MIN_GAP } else { 1.0 };
    if !x.is_finite() || lo > hi { xs[i] } else { x.clamp(lo, hi) }
}

/// Adds an opacity point at TF position x (clamped to [0, 1]) unless one is
/// within [`MIN_GAP`] or the list is full; the new point's handle.
pub fn add_opacity_point(t: &mut Transfer, x: f32, alpha: f32) -> Option<Handle> {
    let x = x.clamp(0.0, 1.0);
    insert_at(&mut t.opacity, [x, alpha.clamp(0.0, 1.0)]).map(Handle::Opacity)
}

/// Adds a colour stop at TF position x with the colour the TF has there.
pub fn add_color_stop(t: &mut Transfer, x: f32) -> Option<Handle> {
    let x = x.clamp(0.0, 1.0);
    let rgb = t.rgb_at(x).clamp(Vec3::ZERO, Vec3::ONE);
    insert_at(&mut t.color, [x, rgb.x, rgb.y, rgb.z]).map(Handle::Color)
}

fn insert_at<const K: usize>(points: &mut Vec<[f32; K]>, p: [f32; K]) -> Option<usize> {
    if !p[0].is_finite() || points.len() >= Transfer::MAX_POINTS || points.iter().any(|q| (q[0] - p[0]).abs() < MIN_GAP) {
        return None;
    }
    let i = points.partition_point(|q| q[0] < p[0]);
    points.insert(i, p);
    Some(i)
}

/// Sets `transfer.range` to `[lo, hi]`, widened to `lo < hi` where needed;
/// non-finite values leave it as it was.
pub fn set_range(t: &mut Transfer, lo: f32, mut hi: f32, data_range: [f32; 2]) {
    if !lo.is_finite() || !hi.is_finite() {
        return;
    }
    // Both finite: no NaN in these comparisons.
    if hi - lo < min_width(data_range) {
        hi = lo + min_width(data_range);
    }
    if hi <= lo {
        hi = lo.next_up();
    }
    if (hi - lo).is_finite() && hi.is_finite() {
        t.range = Some([lo, hi]);
    }
}

/// The TF positions where the opacity is above zero: from the last zero point
/// before the first non-zero one to the first zero point after the last
/// non-zero one; [0, 1] when the opacity is zero everywhere.
pub fn opacity_window(t: &Transfer) -> [f32; 2] {
    let o = &t.opacity;
    let (Some(first), Some(last)) = (o.iter().position(|p| p[1] > 0.0), o.iter().rposition(|p| p[1] > 0.0)) else { return [0.0, 1.0] };
    let start = if first == 0 { 0.0 } else { o[first - 1][0] };
    let end = if last + 1 == o.len() { 1.0 } else { o[last + 1][0] };
    if end - start < 1e-3 { [0.0, 1.0] } else { [start, end] }
}

/// The colour map whose colours the stops of `t` hold, wherever they sit
/// (an opacity edit moves the window a map is spread over, not its colours):
/// [`COLORMAP_STOPS`] samples of the map, or for grey any grey ramp that
/// rises from black to white (the default TF's two stops). `None`: the
/// preset's own colours.
pub fn colormap_of(t: &Transfer) -> Option<Colormap> {
    let close = |a: f32, b: f32| (a - b).abs() <= 1e-4;
    let greys = t.color.iter().all(|c| close(c[1], c[2]) && close(c[2], c[3]));
    let rises = t.color.windows(2).all(|w| w[1][1] >= w[0][1]);
    let (first, last) = (t.color.first()?, t.color.last()?);
    if greys && rises && close(first[1], 0.0) && close(last[1], 1.0) {
        return Some(Colormap::Grey);
    }
    if t.color.len() != COLORMAP_STOPS {
        return None;
    }
    let last = (COLORMAP_STOPS - 1) as f32;
    Colormap::ALL.into_iter().find(|&map| {
        t.color.iter().enumerate().all(|(i, c)| {
            let [r, g, b] = map.linear(i as f32 / last);
            close(c[1], r) && close(c[2], g) && close(c[3], b)
        })
    })
}

/// Replaces the colour stops with [`COLORMAP_STOPS`] samples of `map`, spread
/// over the [`opacity_window`] (vtk-js #554), in linear light.
pub fn apply_colormap(t: &mut Transfer, map: Colormap) {
    let [start, end] = opacity_window(t);
    let last = (COLORMAP_STOPS - 1) as f32;
    t.color = (0..COLORMAP_STOPS)
        .map(|i| {
            let s = i as f32 / last;
            let [r, g, b] = map.linear(s);
            [(start + s * (end - start)).clamp(0.0, 1.0), r, g, b]
        })
        .collect();
}

/// Slicer-style window/level from a drag of `delta` points over a view of
/// `view_size`: right widens the window, left narrows it; up raises the level
/// (the range's centre), down lowers it. A drag across the whole view moves by
/// the data range's width. The range stays `lo < hi`.
pub fn window_level_drag(transfer: &mut Transfer, data_range: [f32; 2], delta: Vec2, view_size: Vec2) {
    if !delta.is_finite() {
        return;
    }
    let [lo, hi] = transfer.effective_range(data_range);
    let span = data_span(data_range);
    let window = (hi - lo + delta.x / view_size.x.max(1.0) * span).max(min_width(data_range));
    let level = 0.5 * (lo + hi) - delta.y / view_size.y.max(1.0) * span;
    set_range(transfer, level - 0.5 * window, level + 0.5 * window, data_range);
}

/// Whether `t` follows SPEC §6: `lo < hi` (finite), 1 to 256 points a list, every
/// number in [0, 1], x strictly increasing.
pub fn is_valid(t: &Transfer) -> bool {
    fn list<const K: usize>(points: &[[f32; K]]) -> bool {
        (1..=Transfer::MAX_POINTS).contains(&points.len())
            && points.iter().flatten().all(|c| (0.0..=1.0).contains(c))
            && points.windows(2).all(|w| w[0][0] < w[1][0])
    }
    let range = match t.range {
        None => true,
        Some([lo, hi]) => lo.is_finite() && hi.is_finite() && lo < hi && (hi - lo).is_finite(),
    };
    range && list(&t.opacity) && list(&t.color)
}

/// Width of the data range, 1 for a flat volume.
pub(super) fn data_span(data_range: [f32; 2]) -> f32 {
    let s = data_range[1] - data_range[0];
    if s > 0.0 && s.is_finite() { s } else { 1.0 }
}

/// Narrowest TF range the editor makes.
pub(super) fn min_width(data_range: [f32; 2]) -> f32 {
    data_span(data_range) * 1e-4
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamp_between_keeps_x_strictly_increasing() {
        let xs = [0.0, 0.5, 1.0];
        assert_eq!(clamp_between(&xs, 1, 2.0), 1.0 - MIN_GAP);
        assert_eq!(clamp_between(&xs, 1, -1.0), MIN_GAP);
        assert_eq!(clamp_between(&xs, 0, -1.0), 0.0);
        assert_eq!(clamp_between(&xs, 2, 0.2), 0.5 + MIN_GAP);
        assert_eq!(clamp_between(&xs, 1, f32::NAN), 0.5);
    }
}
