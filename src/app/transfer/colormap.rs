//! The colour maps the transfer-function editor offers: `colorous`'s
//! perceptual maps and grey, converted to linear light, and Moreland's
//! diverging cool-warm (interpolated in Msh space through CIELAB).

use egui::ecolor::{gamma_u8_from_linear_f32, linear_f32_from_gamma_u8};

/// The colour maps the editor offers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Colormap {
    /// Black to white, even steps in sRGB.
    #[default]
    Grey,
    Viridis,
    Magma,
    Inferno,
    Plasma,
    Turbo,
    /// Moreland's diverging cool-warm (2009), interpolated in Msh space
    /// between his published endpoints.
    CoolWarm,
}

impl Colormap {
    pub const ALL: [Colormap; 7] =
        [Colormap::Grey, Colormap::Viridis, Colormap::Magma, Colormap::Inferno, Colormap::Plasma, Colormap::Turbo, Colormap::CoolWarm];

    pub fn name(self) -> &'static str {
        match self {
            Colormap::Grey => "grey",
            Colormap::Viridis => "viridis",
            Colormap::Magma => "magma",
            Colormap::Inferno => "inferno",
            Colormap::Plasma => "plasma",
            Colormap::Turbo => "turbo",
            Colormap::CoolWarm => "cool-warm",
        }
    }

    /// The map at `t` in [0, 1], linear-light rgb in [0, 1].
    pub fn linear(self, t: f32) -> [f32; 3] {
        let t = t.clamp(0.0, 1.0);
        let gradient = match self {
            Colormap::Grey => {
                let g = linear_f32_from_gamma_u8((t * 255.0).round() as u8);
                return [g; 3];
            }
            Colormap::CoolWarm => return cool_warm(t),
            Colormap::Viridis => colorous::VIRIDIS,
            Colormap::Magma => colorous::MAGMA,
            Colormap::Inferno => colorous::INFERNO,
            Colormap::Plasma => colorous::PLASMA,
            Colormap::Turbo => colorous::TURBO,
        };
        gradient.eval_continuous(f64::from(t)).as_array().map(linear_f32_from_gamma_u8)
    }

    /// The map at `t` as sRGB bytes.
    pub fn srgb(self, t: f32) -> [u8; 3] {
        self.linear(t).map(gamma_u8_from_linear_f32)
    }
}

/// Moreland's cool-warm at `t`, linear rgb: Msh interpolation between
/// sRGB (59, 76, 192) and (180, 4, 38) through a white of M = 88.
fn cool_warm(t: f32) -> [f32; 3] {
    let to_msh = |srgb: [u8; 3]| lab_to_msh(linear_to_lab(srgb.map(linear_f32_from_gamma_u8).map(f64::from)));
    let (mut a, mut b) = (to_msh([59, 76, 192]), to_msh([180, 4, 38]));
    let mut t = f64::from(t);
    // Diverging: through an unsaturated middle.
    let mid = a[0].max(b[0]).max(88.0);
    if t < 0.5 {
        b = [mid, 0.0, 0.0];
        t *= 2.0;
    } else {
        a = [mid, 0.0, 0.0];
        t = 2.0 * t - 1.0;
    }
    if a[1] < 0.05 && b[1] > 0.05 {
        a[2] = adjust_hue(b, a[0]);
    } else if b[1] < 0.05 && a[1] > 0.05 {
        b[2] = adjust_hue(a, b[0]);
    }
    let msh: [f64; 3] = std::array::from_fn(|i| (1.0 - t) * a[i] + t * b[i]);
    lab_to_linear(msh_to_lab(msh)).map(|c| (c as f32).clamp(0.0, 1.0))
}

/// The hue an unsaturated colour of magnitude `m` takes next to `msh` (Moreland 2009).
fn adjust_hue(msh: [f64; 3], m: f64) -> f64 {
    let [mm, s, h] = msh;
    if mm >= m {
        return h;
    }
    let spin = s * (m * m - mm * mm).sqrt() / (mm * s.sin());
    if h > -std::f64::consts::FRAC_PI_3 { h + spin } else { h - spin }
}

const WHITE_D65: [f64; 3] = [0.95047, 1.0, 1.08883];

fn linear_to_lab(rgb: [f64; 3]) -> [f64; 3] {
    let [r, g, b] = rgb;
    let xyz = [0.4124 * r + 0.3576 * g + 0.1805 * b, 0.2126 * r + 0.7152 * g + 0.0722 * b, 0.0193 * r + 0.1192 * g + 0.9505 * b];
    let f = |t: f64| if t > 0.008856 { t.cbrt() } else { 7.787 * t + 16.0 / 116.0 };
    let [fx, fy, fz] = std::array::from_fn(|i| f(xyz[i] / WHITE_D65[i]));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

fn lab_to_linear(lab: [f64; 3]) -> [f64; 3] {
    let [l, a, b] = lab;
    let fy = (l + 16.0) / 116.0;
    let f = [fy + a / 500.0, fy, fy - b / 200.0];
    let finv = |t: f64| if t > 0.206893 { t * t * t } else { (t - 16.0 / 116.0) / 7.787 };
    let [x, y, z]: [f64; 3] = std::array::from_fn(|i| finv(f[i]) * WHITE_D65[i]);
    [3.2406 * x - 1.5372 * y - 0.4986 * z, -0.9689 * x + 1.8758 * y + 0.0415 * z, 0.0557 * x - 0.2040 * y + 1.0570 * z]
}

fn lab_to_msh(lab: [f64; 3]) -> [f64; 3] {
    let [l, a, b] = lab;
    let m = (l * l + a * a + b * b).sqrt();
    [m, if m > 0.0 { (l / m).acos() } else { 0.0 }, b.atan2(a)]
}

fn msh_to_lab(msh: [f64; 3]) -> [f64; 3] {
    let [m, s, h] = msh;
    [m * s.cos(), m * s.sin() * h.cos(), m * s.sin() * h.sin()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cool_warm_matches_morelands_table() {
        // Moreland's published ends and white-ish middle (221, 221, 221).
        assert_eq!(Colormap::CoolWarm.srgb(0.0).map(i32::from), [59, 76, 192]);
        assert_eq!(Colormap::CoolWarm.srgb(1.0).map(i32::from), [180, 4, 38]);
        let mid = Colormap::CoolWarm.srgb(0.5);
        assert!(mid.iter().all(|&c| (218..=224).contains(&c)), "{mid:?}");
        // Blue side bluer, red side redder.
        let (q1, q3) = (Colormap::CoolWarm.srgb(0.25), Colormap::CoolWarm.srgb(0.75));
        assert!(q1[2] > q1[0] && q3[0] > q3[2], "{q1:?} {q3:?}");
    }

    #[test]
    fn colorous_maps_are_converted_to_linear_light() {
        // viridis starts at #440154: 0x44 = 68 -> linear 0.0578.
        let v = Colormap::Viridis.linear(0.0);
        assert!((v[0] - linear_f32_from_gamma_u8(0x44)).abs() < 1e-6, "{v:?}");
        assert_eq!(Colormap::Viridis.srgb(0.0), [0x44, 0x01, 0x54]);
        assert_eq!(Colormap::Grey.linear(0.0), [0.0; 3]);
        assert_eq!(Colormap::Grey.linear(1.0), [1.0; 3]);
        // Mid grey in sRGB is about 0.21 in linear light, not 0.5.
        assert!((Colormap::Grey.linear(0.5)[0] - 0.216).abs() < 0.01);
    }
}
