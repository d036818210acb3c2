//! The crop box and clip planes over the 3D view (SPEC §8): the box's
//! outline with a handle at each face centre that drags that face along its
//! axis (Shift: whole voxels), and each enabled plane's outline (its polygon
//! inside the crop box) with a handle that drags it along its normal. The
//! corners are projected with the view's camera ([`CameraFrame::project`],
//! as the inspector projects its points). A handle takes the drag, so the
//! camera does not orbit under it.

use egui::{Color32, Pos2, Rect, Stroke};
use glam::DVec3;

use crate::camera::CameraFrame;
use crate::cut::{ClipPlane, Crop};
use crate::params::RenderParams;

use crate::app::WorkbenchApp;
use crate::app::cut::{CutUi, world_box};

/// Radius of a handle's disc, points (its hit area is a little larger).
pub const HANDLE_RADIUS: f32 = 5.0;
const HIT_RADIUS: f32 = 8.0;
const BOX_COLOUR: Color32 = Color32::from_rgb(255, 200, 60);
const PLANE_COLOUR: Color32 = Color32::from_rgb(90, 200, 255);

/// What a handle moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Handle {
    /// The crop box's face on `axis` (0-2) at its `max` (else min) side.
    CropFace { axis: usize, max: bool },
    /// The `index`-th plane of `params.clip`.
    Plane(usize),
}

/// A handle's drag in progress: where its value started and how far the
/// pointer has moved it (before Shift's snapping).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandleDrag {
    pub handle: Handle,
    pub start: f32,
    pub moved: f32,
}

/// World points projected into the view's rect.
pub struct ViewProjection {
    frame: CameraFrame,
    size: [u32; 2],
    rect: Rect,
}

impl ViewProjection {
    pub fn new(params: &RenderParams, rect: Rect, ppp: f32) -> Self {
        let size = [((rect.width() * ppp).round() as u32).max(1), ((rect.height() * ppp).round() as u32).max(1)];
        Self { frame: CameraFrame::new(&params.camera, size[0], size[1]), size, rect }
    }

    /// Where `q` appears in the view (points), `None` behind the eye.
    pub fn point(&self, q: DVec3) -> Option<Pos2> {
        let p = self.frame.project(q, self.size[0], self.size[1])?;
        let uv = egui::vec2((p.x / self.size[0] as f64) as f32, (p.y / self.size[1] as f64) as f32);
        Some(self.rect.min + uv * self.rect.size())
    }

    /// The screen motion (points) of one world unit along `dir` at `q`.
    pub fn screen_direction(&self, q: DVec3, dir: DVec3) -> Option<egui::Vec2> {
        let eps = 1e-3;
        let (a, b) = (self.point(q)?, self.point(q + eps * dir)?);
        Some((b - a) / eps as f32)
    }
}

/// The world motion along a direction whose screen motion per world unit is
/// `screen`, for a pointer motion `delta` (0 when the direction faces the eye).
pub fn world_motion(delta: egui::Vec2, screen: egui::Vec2) -> f32 {
    let len2 = screen.length_sq();
    if len2 < 1e-2 { 0.0 } else { delta.dot(screen) / len2 }
}

/// The world corners of `crop` in the volume box `[lo, hi]`.
fn crop_world(lo: DVec3, hi: DVec3, crop: &Crop) -> (DVec3, DVec3) {
    (lo + crop.min.as_dvec3() * (hi - lo), lo + crop.max.as_dvec3() * (hi - lo))
}

/// The 12 edges of the box `[a, b]`.
pub fn box_edges(a: DVec3, b: DVec3) -> Vec<(DVec3, DVec3)> {
    let corner = |i: usize| DVec3::new([a.x, b.x][i & 1], [a.y, b.y][(i >> 1) & 1], [a.z, b.z][(i >> 2) & 1]);
    let mut edges = Vec::with_capacity(12);
    for i in 0..8 {
        for bit in [1, 2, 4] {
            if i & bit == 0 {
                edges.push((corner(i), corner(i | bit)));
            }
        }
    }
    edges
}

/// The polygon where `plane` cuts the box `[a, b]`, in order around it
/// (empty when the plane misses the box).
pub fn plane_polygon(plane: &ClipPlane, a: DVec3, b: DVec3) -> Vec<DVec3> {
    let Some(n) = plane.normal.as_dvec3().try_normalize() else { return Vec::new() };
    let offset = plane.offset as f64;
    let mut points: Vec<DVec3> = Vec::new();
    for (p0, p1) in box_edges(a, b) {
        let (d0, d1) = (n.dot(p0) - offset, n.dot(p1) - offset);
        if (d0 <= 0.0) != (d1 <= 0.0) {
            let q = p0 + (p1 - p0) * (d0 / (d0 - d1));
            if !points.iter().any(|p| p.distance(q) < 1e-9) {
                points.push(q);
            }
        }
    }
    if points.len() < 3 {
        return Vec::new();
    }
    let centre = points.iter().copied().sum::<DVec3>() / points.len() as f64;
    let u = n.any_orthonormal_vector();
    let v = n.cross(u);
    points.sort_by(|p, q| {
        let angle = |x: DVec3| (x - centre).dot(v).atan2((x - centre).dot(u));
        angle(*p).total_cmp(&angle(*q))
    });
    points
}

/// Where each handle is (world), for the crop box when it is on and each plane of `params.clip`.
pub fn handles(params: &RenderParams, cut: &CutUi, half: glam::Vec3) -> Vec<(Handle, DVec3, DVec3)> {
    let (lo, hi) = world_box(half);
    let (a, b) = crop_world(lo, hi, &params.crop);
    let mut out = Vec::new();
    if cut.crop_enabled {
        let centre = (a + b) * 0.5;
        for axis in 0..3 {
            for max in [false, true] {
                let mut c = centre;
                c[axis] = if max { b[axis] } else { a[axis] };
                out.push((Handle::CropFace { axis, max }, c, DVec3::AXES[axis]));
            }
        }
    }
    for (i, plane) in params.clip.iter().enumerate() {
        let polygon = plane_polygon(plane, a, b);
        if !polygon.is_empty() {
            let centre = polygon.iter().copied().sum::<DVec3>() / polygon.len() as f64;
            out.push((Handle::Plane(i), centre, plane.normal.as_dvec3().normalize()));
        }
    }
    out
}

/// Moves `crop`'s face to `value` (texture coordinates), at least one voxel
/// from the opposite face and inside [0, 1].
pub fn move_crop_face(crop: &mut Crop, axis: usize, max: bool, value: f32, dims: [u32; 3]) {
    let voxel = 1.0 / dims[axis] as f32;
    if max {
        crop.max[axis] = value.clamp((crop.min[axis] + voxel).min(1.0), 1.0);
    } else {
        crop.min[axis] = value.clamp(0.0, (crop.max[axis] - voxel).max(0.0));
    }
}

impl WorkbenchApp {
    /// The handles' input, before the camera's: returns whether a handle
    /// has the pointer (then the camera leaves the drag alone).
    pub(in crate::app) fn cut_handles_input(&mut self, ui: &mut egui::Ui, rect: Rect) -> bool {
        self.cut.follow(&self.params);
        let Some(cpu) = self.volumes.cpu.clone() else { return false };
        if !self.cut.show_handles || self.compare.enabled {
            self.cut_drag = None;
            return false;
        }
        let projection = ViewProjection::new(&self.params, rect, ui.ctx().pixels_per_point());
        let mut busy = false;
        for (handle, at, dir) in handles(&self.params, &self.cut, cpu.volume.box_half_extent()) {
            let Some(pos) = projection.point(at).filter(|p| rect.contains(*p)) else { continue };
            let id = ui.scope_id().with(("cut handle", handle));
            let response = ui.interact(Rect::from_center_size(pos, egui::Vec2::splat(2.0 * HIT_RADIUS)), id, egui::Sense::drag());
            let response = response.on_hover_text(match handle {
                Handle::CropFace { .. } => "Drag to move this face (Shift: whole voxels)",
                Handle::Plane(_) => "Drag to move the plane along its normal",
            });
            busy |= response.dragged();
            if response.drag_started() {
                let start = match handle {
                    Handle::CropFace { axis, max } => {
                        if max {
                            self.params.crop.max[axis]
                        } else {
                            self.params.crop.min[axis]
                        }
                    }
                    Handle::Plane(i) => self.params.clip[i].offset,
                };
                self.cut_drag = Some(HandleDrag { handle, start, moved: 0.0 });
            }
            if response.dragged()
                && let Some(drag) = self.cut_drag.as_mut().filter(|d| d.handle == handle)
                && let Some(screen) = projection.screen_direction(at, dir)
            {
                let world = world_motion(response.drag_delta(), screen);
                let shift = ui.input(|i| i.modifiers.shift);
                let dims = cpu.volume.dims;
                match handle {
                    Handle::CropFace { axis, max } => {
                        // World units to texture coordinates: the box spans 2h.
                        drag.moved += world / (2.0 * cpu.volume.box_half_extent()[axis]);
                        let mut value = drag.start + drag.moved;
                        if shift {
                            value = (value * dims[axis] as f32).round() / dims[axis] as f32;
                        }
                        let mut crop = self.params.crop;
                        move_crop_face(&mut crop, axis, max, value, dims);
                        self.params.crop = crop;
                        self.cut.crop_box = crop;
                    }
                    Handle::Plane(i) => {
                        drag.moved += world;
                        let offset = drag.start + drag.moved;
                        if let Some(entry) = self.cut.planes.iter_mut().filter(|e| e.enabled).nth(i) {
                            entry.plane.offset = offset;
                        }
                        self.cut.apply_planes(&mut self.params);
                    }
                }
            }
            if response.drag_stopped() {
                self.cut_drag = None;
            }
        }
        busy || self.cut_drag.is_some()
    }

    /// Draws the crop box and the planes over the view's image.
    pub(in crate::app) fn draw_cut_overlay(&self, ui: &egui::Ui, rect: Rect) {
        let Some(cpu) = self.volumes.cpu.as_ref() else { return };
        if !self.cut.show_handles || self.compare.enabled || (!self.cut.crop_enabled && self.params.clip.is_empty()) {
            return;
        }
        let painter = ui.painter().with_clip_rect(rect);
        let projection = ViewProjection::new(&self.params, rect, ui.ctx().pixels_per_point());
        let (lo, hi) = world_box(cpu.volume.box_half_extent());
        let (a, b) = crop_world(lo, hi, &self.params.crop);
        let line = |p: DVec3, q: DVec3, stroke: Stroke| {
            if let (Some(p), Some(q)) = (projection.point(p), projection.point(q)) {
                painter.line_segment([p, q], stroke);
            }
        };
        if self.cut.crop_enabled {
            for (p, q) in box_edges(a, b) {
                line(p, q, Stroke::new(1.5, BOX_COLOUR));
            }
        }
        for plane in &self.params.clip {
            let polygon = plane_polygon(plane, a, b);
            for (k, &p) in polygon.iter().enumerate() {
                line(p, polygon[(k + 1) % polygon.len()], Stroke::new(1.5, PLANE_COLOUR));
            }
        }
        let hovered = |handle: Handle| self.cut_drag.is_some_and(|d| d.handle == handle);
        for (handle, at, _) in handles(&self.params, &self.cut, cpu.volume.box_half_extent()) {
            let Some(pos) = projection.point(at) else { continue };
            let colour = if matches!(handle, Handle::Plane(_)) { PLANE_COLOUR } else { BOX_COLOUR };
            let radius = if hovered(handle) { HANDLE_RADIUS + 2.0 } else { HANDLE_RADIUS };
            painter.circle(pos, radius, colour, Stroke::new(1.0, Color32::BLACK));
        }
    }

    /// Where `handle` is drawn now (points), for tests.
    pub fn handle_pos(&self, handle: Handle) -> Option<Pos2> {
        let rect = self.viewport.rect?;
        let cpu = self.volumes.cpu.as_ref()?;
        let projection = ViewProjection::new(&self.params, rect, 1.0);
        let (_, at, _) = handles(&self.params, &self.cut, cpu.volume.box_half_extent()).into_iter().find(|(h, _, _)| *h == handle)?;
        projection.point(at)
    }

    /// Where the crop face handle `axis`/`max` is drawn now (points), for tests.
    pub fn crop_handle_pos(&self, axis: usize, max: bool) -> Option<Pos2> {
        self.handle_pos(Handle::CropFace { axis, max })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn a_plane_through_the_middle_cuts_a_square() {
        let plane = ClipPlane { normal: Vec3::new(2.0, 0.0, 0.0), offset: 0.25 };
        let polygon = plane_polygon(&plane, DVec3::splat(-1.0), DVec3::ONE);
        assert_eq!(polygon.len(), 4);
        assert!(polygon.iter().all(|p| (p.x - 0.25).abs() < 1e-12));
        // In order around it: neighbours share a coordinate.
        for k in 0..4 {
            let (p, q) = (polygon[k], polygon[(k + 1) % 4]);
            assert!((p.y - q.y).abs() < 1e-12 || (p.z - q.z).abs() < 1e-12, "{p} {q}");
        }
        assert!(plane_polygon(&ClipPlane { normal: Vec3::X, offset: 3.0 }, DVec3::splat(-1.0), DVec3::ONE).is_empty());
        // A corner cut is a triangle; a diagonal one a hexagon.
        let corner = ClipPlane { normal: Vec3::ONE, offset: 1.5 };
        assert_eq!(plane_polygon(&corner, DVec3::splat(-1.0), DVec3::ONE).len(), 3);
        let diagonal = ClipPlane { normal: Vec3::ONE, offset: 0.0 };
        assert_eq!(plane_polygon(&diagonal, DVec3::splat(-1.0), DVec3::ONE).len(), 6);
        assert_eq!(box_edges(DVec3::ZERO, DVec3::ONE).len(), 12);
    }

    #[test]
    fn a_face_stays_a_voxel_from_the_other() {
        let mut crop = Crop::default();
        move_crop_face(&mut crop, 0, true, 0.5, [10, 10, 10]);
        assert_eq!(crop.max.x, 0.5);
        move_crop_face(&mut crop, 0, false, 0.9, [10, 10, 10]);
        assert!((crop.min.x - 0.4).abs() < 1e-6);
        move_crop_face(&mut crop, 1, false, -3.0, [10, 10, 10]);
        assert_eq!(crop.min.y, 0.0);
    }

    #[test]
    fn pointer_motion_along_the_projected_axis_is_world_motion() {
        assert_eq!(world_motion(egui::vec2(10.0, 0.0), egui::vec2(100.0, 0.0)), 0.1);
        assert_eq!(world_motion(egui::vec2(0.0, 10.0), egui::vec2(100.0, 0.0)), 0.0);
        assert_eq!(world_motion(egui::vec2(10.0, 0.0), egui::vec2(0.0, 0.0)), 0.0, "an axis facing the eye does not move");
    }
}
