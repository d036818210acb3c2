//! The orbit camera and ray generation of SPEC §2, in f64 for the CPU
//! reference; the GPU gets the same basis rounded to f32 (see `render::gpu_data`).

use glam::{DVec3, Vec3};

use crate::limits;

/// The orbit camera of SPEC §2.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub yaw_deg: f32,
    /// Clamped to [-89, 89] where it is used (SPEC §2), not rejected.
    pub pitch_deg: f32,
    /// > 0.
    pub distance: f32,
    /// In (0, 180).
    pub fov_y_deg: f32,
    pub target: Vec3,
}

impl Default for Camera {
    fn default() -> Self {
        Self { yaw_deg: 0.0, pitch_deg: 0.0, distance: 3.0, fov_y_deg: 90.0, target: Vec3::ZERO }
    }
}

/// The camera's world-space frame for one image size.
#[derive(Clone, Copy, Debug)]
pub struct CameraFrame {
    pub eye: DVec3,
    pub forward: DVec3,
    pub right: DVec3,
    pub up: DVec3,
    pub tan_half_fov: f64,
    pub aspect: f64,
}

impl CameraFrame {
    pub fn new(camera: &Camera, width: u32, height: u32) -> Self {
        let yaw = (camera.yaw_deg as f64).to_radians();
        let pitch = (camera.pitch_deg.clamp(*limits::PITCH_DEG.start(), *limits::PITCH_DEG.end()) as f64).to_radians();
        let target = camera.target.as_dvec3();
        let eye = target + camera.distance as f64 * DVec3::new(pitch.cos() * yaw.sin(), pitch.sin(), pitch.cos() * yaw.cos());
        let forward = (target - eye).normalize();
        let right = forward.cross(DVec3::Y).normalize();
        let up = right.cross(forward);
        Self {
            eye,
            forward,
            right,
            up,
            tan_half_fov: ((camera.fov_y_deg as f64).to_radians() / 2.0).tan(),
            aspect: width as f64 / height as f64,
        }
    }

    /// The ray through pixel (px, py), row 0 at the top: origin and unit direction.
    pub fn ray(&self, px: u32, py: u32, width: u32, height: u32) -> (DVec3, DVec3) {
        let sx = (2.0 * (px as f64 + 0.5) / width as f64 - 1.0) * self.tan_half_fov * self.aspect;
        let sy = (1.0 - 2.0 * (py as f64 + 0.5) / height as f64) * self.tan_half_fov;
        (self.eye, (self.forward + sx * self.right + sy * self.up).normalize())
    }

    /// Where world point `q` appears in a `width` x `height` image, in
    /// continuous pixel coordinates (pixel (px, py) covers `[px, px + 1)`, row 0
    /// at the top): the inverse of [`CameraFrame::ray`]. `None` behind the eye.
    pub fn project(&self, q: DVec3, width: u32, height: u32) -> Option<glam::DVec2> {
        let v = q - self.eye;
        let depth = v.dot(self.forward);
        if depth <= 1e-9 {
            return None;
        }
        let sx = v.dot(self.right) / depth / (self.tan_half_fov * self.aspect);
        let sy = v.dot(self.up) / depth / self.tan_half_fov;
        Some(glam::DVec2::new((sx + 1.0) * 0.5 * width as f64, (1.0 - sy) * 0.5 * height as f64))
    }
}

/// Smallest direction component magnitude used by the slab test: a component
/// below it is replaced by it (with its sign), so `1 / d` stays finite on every
/// renderer. The shader uses the same constant.
pub const MIN_DIR_COMPONENT: f64 = 1e-12;

/// Slab intersection of the ray with `[box_min, box_max]`, with `tmin` clamped
/// to 0 (SPEC §2). `None` when the ray misses (`tmax <= tmin`).
pub fn intersect_box(o: DVec3, d: DVec3, box_min: DVec3, box_max: DVec3) -> Option<(f64, f64)> {
    let safe = |c: f64| if c.abs() < MIN_DIR_COMPONENT { MIN_DIR_COMPONENT.copysign(c) } else { c };
    let inv = DVec3::new(1.0 / safe(d.x), 1.0 / safe(d.y), 1.0 / safe(d.z));
    let t1 = (box_min - o) * inv;
    let t2 = (box_max - o) * inv;
    let tmin = t1.min(t2).max_element().max(0.0);
    let tmax = t1.max(t2).min_element();
    (tmax > tmin).then_some((tmin, tmax))
}
