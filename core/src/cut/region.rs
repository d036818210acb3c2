//! The kept region of SPEC §8: the crop box (in place of the volume's box in
//! the ray-box test) and the half-spaces of the clip planes, as the ray
//! intervals the renderers sample. In f64, as SPEC computes; the shader gets
//! the same box and planes as f32 uniforms.

use glam::DVec3;

use super::{ClipPlane, Crop};
use crate::camera::intersect_box;

/// The convex region a frame keeps: a box and up to six half-spaces `n . p <= offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct KeptRegion {
    /// The crop box in world units.
    pub box_min: DVec3,
    pub box_max: DVec3,
    /// Unit normals (normalised in f64) and offsets.
    pub planes: Vec<(DVec3, f64)>,
}

impl KeptRegion {
    /// The region of `crop` and `clip` in a volume whose world box is
    /// `[volume_min, volume_max]`.
    pub fn new(volume_min: DVec3, volume_max: DVec3, crop: &Crop, clip: &[ClipPlane]) -> Self {
        let size = volume_max - volume_min;
        Self {
            box_min: volume_min + crop.min.as_dvec3() * size,
            box_max: volume_min + crop.max.as_dvec3() * size,
            planes: clip.iter().map(|c| (c.normal.as_dvec3().normalize(), c.offset as f64)).collect(),
        }
    }

    /// `[tmin, tmax]` of the ray `o + t d` inside the region (tmin >= 0), or
    /// `None` when it misses: the crop box's slab test, then each plane
    /// narrows the interval (SPEC §8).
    pub fn ray_interval(&self, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
        let (mut tmin, mut tmax) = intersect_box(o, d, self.box_min, self.box_max)?;
        for &(n, offset) in &self.planes {
            let (nd, no) = (n.dot(d), n.dot(o));
            let t = (offset - no) / nd;
            if nd > 0.0 {
                tmax = tmax.min(t);
            } else if nd < 0.0 {
                tmin = tmin.max(t);
            } else if no > offset {
                return None;
            }
        }
        (tmax > tmin).then_some((tmin, tmax))
    }

    /// How far from `p` along `dir` the region ends (stage 5's shadow ray, which
    /// starts inside it); `None` when the ray meets none of it.
    pub fn exit(&self, p: DVec3, dir: DVec3) -> Option<f64> {
        self.ray_interval(p, dir).map(|(_, tmax)| tmax)
    }

    /// Whether the region is the whole box `[volume_min, volume_max]` with no plane.
    pub fn is_whole(&self, volume_min: DVec3, volume_max: DVec3) -> bool {
        self.planes.is_empty() && self.box_min == volume_min && self.box_max == volume_max
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn region(crop: Crop, clip: &[ClipPlane]) -> KeptRegion {
        KeptRegion::new(DVec3::splat(-1.0), DVec3::ONE, &crop, clip)
    }

    #[test]
    fn the_crop_box_replaces_the_volume_box() {
        let r = region(Crop { min: Vec3::new(0.25, 0.0, 0.0), max: Vec3::new(0.75, 1.0, 1.0) }, &[]);
        let (tmin, tmax) = r.ray_interval(DVec3::new(-5.0, 0.0, 0.0), DVec3::X).unwrap();
        assert!((tmin - 4.5).abs() < 1e-12 && (tmax - 5.5).abs() < 1e-12, "{tmin} {tmax}");
        assert!(r.ray_interval(DVec3::new(0.9, -5.0, 0.0), DVec3::Y).is_none());
    }

    #[test]
    fn planes_narrow_from_either_side_and_parallel_rays_keep_or_miss() {
        let plane = ClipPlane { normal: Vec3::new(2.0, 0.0, 0.0), offset: 0.5 };
        let r = region(Crop::default(), &[plane]);
        // Along +x the plane ends the interval at x = 0.5.
        let (tmin, tmax) = r.ray_interval(DVec3::new(-5.0, 0.0, 0.0), DVec3::X).unwrap();
        assert!((tmin - 4.0).abs() < 1e-12 && (tmax - 5.5).abs() < 1e-12);
        // Along -x it starts it there.
        let (tmin, tmax) = r.ray_interval(DVec3::new(5.0, 0.0, 0.0), -DVec3::X).unwrap();
        assert!((tmin - 4.5).abs() < 1e-12 && (tmax - 6.0).abs() < 1e-12);
        // Parallel to the plane: kept on its side, missed beyond it.
        assert!(r.ray_interval(DVec3::new(0.0, -5.0, 0.0), DVec3::Y).is_some());
        assert!(r.ray_interval(DVec3::new(0.6, -5.0, 0.0), DVec3::Y).is_none());
        // A plane that keeps nothing of the box.
        let none = region(Crop::default(), &[ClipPlane { normal: Vec3::X, offset: -2.0 }]);
        assert!(none.ray_interval(DVec3::new(-5.0, 0.0, 0.0), DVec3::X).is_none());
    }

    #[test]
    fn the_shadow_ray_ends_where_it_leaves_the_region() {
        let r = region(Crop::default(), &[ClipPlane { normal: Vec3::Y, offset: 0.25 }]);
        let s = r.exit(DVec3::ZERO, DVec3::Y).unwrap();
        assert!((s - 0.25).abs() < 1e-12);
        assert_eq!(r.exit(DVec3::ZERO, DVec3::X), Some(1.0));
    }
}
