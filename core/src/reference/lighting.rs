//! Blinn-Phong lighting with a central-difference gradient (SPEC §7).

use glam::DVec3;

use super::Scene;
use super::classify::{f_of, sample_raw};

impl Scene<'_> {
    /// The gradient of `f` at `pos` by central differences on level 0, one
    /// voxel apart per axis in world units.
    pub fn gradient(&self, pos: DVec3) -> DVec3 {
        let size = self.box_max - self.box_min;
        let dims = self.level0.dims;
        let f = |q: DVec3| f_of(sample_raw(self.level0, self.uvw(q)));
        let mut g = DVec3::ZERO;
        for axis in 0..3 {
            let h = size[axis] / dims[axis] as f64;
            let mut e = DVec3::ZERO;
            e[axis] = h;
            g[axis] = (f(pos + e) - f(pos - e)) / (2.0 * h);
        }
        g
    }

    /// The normal used for lighting at `pos` seen along `d` (facing the
    /// viewer), `None` where the gradient is zero.
    pub fn normal(&self, pos: DVec3, d: DVec3) -> Option<DVec3> {
        let g = self.gradient(pos);
        let len = g.length();
        if len == 0.0 {
            return None;
        }
        let n = -g / len;
        Some(if n.dot(d) > 0.0 { -n } else { n })
    }

    /// `rgb` lit at `pos` seen along `d`; unchanged where the gradient is zero.
    pub fn lit(&self, rgb: DVec3, pos: DVec3, d: DVec3) -> DVec3 {
        match self.normal(pos, d) {
            None => rgb,
            Some(n) => self.blinn_phong(rgb, n, d),
        }
    }

    /// Blinn-Phong of `rgb` with normal `n`, view direction `d`.
    pub fn blinn_phong(&self, rgb: DVec3, n: DVec3, d: DVec3) -> DVec3 {
        let l = &self.params.lighting;
        let light = self.light;
        let half = (light - d).normalize_or_zero();
        let diffuse = n.dot(light).max(0.0);
        let specular = n.dot(half).max(0.0).powf(l.shininess as f64);
        rgb * (l.ambient as f64 + l.diffuse as f64 * diffuse) + DVec3::splat(l.specular as f64 * specular)
    }

    /// `n . L` at `pos` (0 where the gradient is zero), for the inspector.
    pub fn n_dot_l(&self, pos: DVec3, d: DVec3) -> f64 {
        self.normal(pos, d).map_or(0.0, |n| n.dot(self.light))
    }
}
