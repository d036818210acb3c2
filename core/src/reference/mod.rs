//! The CPU reference renderer: SPEC §2-§3, §6 and §7 as directly executable
//! code, in f64, written for clarity rather than speed (rows run in parallel
//! with rayon). Every GPU mode is checked against it.
//!
//! - this module: the scene, the course's five stages, sampling;
//! - [`classify`]: RGBA or data value + TF to `(rgb, A)`, and `f` of §7;
//! - [`lighting`]: the gradient and Blinn-Phong;
//! - [`projection`]: MIP and MinIP; [`iso`]: the isosurface.

pub mod classify;
pub mod iso;
pub mod lighting;
pub mod projection;

use glam::{DVec3, DVec4};
use image::RgbaImage;
use rayon::prelude::*;

use crate::camera::CameraFrame;
use crate::cut::labels::{LabelTable, LabelVolume};
use crate::cut::region::KeptRegion;
use crate::params::{Classification, RenderParams, Stage};
use crate::preintegration::TfIntegral;
use crate::volume::Volume;
use crate::volume::mips::{LevelRef, MipChain};
pub use crate::volume::sampling::{sample, sample_value, trilinear};
use classify::{Classifier, RawSample, f_of, sample_raw};

/// Renders one frame of `volume` with `params` at `width` x `height`.
pub fn render(volume: &Volume, mips: &MipChain, params: &RenderParams, width: u32, height: u32) -> RgbaImage {
    let scene = Scene::new(volume, mips, params, width, height);
    let mut image = RgbaImage::new(width, height);
    image.par_chunks_mut(width as usize * 4).enumerate().for_each(|(py, row)| {
        for px in 0..width {
            let rgb = scene.pixel(px, py as u32);
            let out = rgb.map(to_unorm8);
            row[px as usize * 4..px as usize * 4 + 4].copy_from_slice(&[out.x, out.y, out.z, 255.0].map(|v| v as u8));
        }
    });
    image
}

/// Display value in [0, 1] to the nearest byte.
pub fn to_unorm8(v: f64) -> f64 {
    (v.clamp(0.0, 1.0) * 255.0).round()
}

/// Everything one pixel needs, fixed for the frame.
pub struct Scene<'a> {
    pub params: &'a RenderParams,
    pub frame: CameraFrame,
    pub width: u32,
    pub height: u32,
    pub box_min: DVec3,
    pub box_max: DVec3,
    pub level0: LevelRef<'a>,
    pub shadow_level: LevelRef<'a>,
    pub light: DVec3,
    /// RGBA as is, or data values through the TF.
    pub classifier: Classifier<'a>,
    /// The iso stage's value (data units; RGBA: alpha).
    pub iso_value: f64,
    /// SPEC §8: the crop box and clip planes the rays sample.
    pub region: KeptRegion,
    /// SPEC §8: the label volume (none: every voxel is label 0).
    pub label_volume: Option<&'a LabelVolume>,
    /// SPEC §8: the label factors and colours, with a label volume or `labels.only`.
    pub label_table: Option<LabelTable>,
    /// SPEC §8: a scalar volume's gradient-opacity curve applies.
    pub gradient_opacity: bool,
    /// SPEC §9: the TF's integrals when stages 3-5 pre-integrate.
    pub preintegration: Option<TfIntegral>,
}

impl<'a> Scene<'a> {
    pub fn new(volume: &'a Volume, mips: &'a MipChain, params: &'a RenderParams, width: u32, height: u32) -> Self {
        let h = volume.box_half_extent().as_dvec3();
        let label_volume = volume.labels.as_deref();
        let label_table = (label_volume.is_some() || params.labels.only)
            .then(|| LabelTable::new(&params.labels, label_volume.map_or(0, LabelVolume::max_label)));
        Self {
            params,
            frame: CameraFrame::new(&params.camera, width, height),
            width,
            height,
            box_min: -h,
            box_max: h,
            level0: mips.level(volume, 0),
            shadow_level: mips.level(volume, params.effective_shadow_mip(mips.level_count())),
            light: params.light_dir.as_dvec3().normalize(),
            classifier: Classifier::new(&params.transfer, volume.data_range()),
            iso_value: params.effective_iso_value(volume.data_range()) as f64,
            region: KeptRegion::new(-h, h, &params.crop, &params.clip),
            label_volume,
            label_table,
            gradient_opacity: volume.is_scalar() && params.transfer.gradient_opacity.is_some(),
            preintegration: (volume.is_scalar() && params.classification == Classification::Preintegrated)
                .then(|| TfIntegral::new(&params.transfer)),
        }
    }

    /// The label at a world point: its nearest level-0 texel's (SPEC §8), 0 without a label volume.
    pub fn label_at(&self, pos: DVec3) -> u32 {
        self.label_volume.map_or(0, |labels| labels.at(self.uvw(pos)))
    }

    /// The label factor `k_l` at a world point (1 without labels).
    pub fn label_factor_at(&self, pos: DVec3) -> f64 {
        self.label_table.as_ref().map_or(1.0, |t| t.factor(self.label_at(pos)) as f64)
    }

    /// Whether a sample at `pos` may be chosen by MIP, MinIP or iso (SPEC §8: not with `k_l = 0`).
    pub fn is_candidate(&self, pos: DVec3) -> bool {
        self.label_factor_at(pos) != 0.0
    }

    /// The gradient-opacity magnitude `g` at `pos` (SPEC §8): one-voxel central
    /// differences of the data value, halved, over the TF range, clamped to [0, 1].
    pub fn gradient_magnitude(&self, pos: DVec3) -> f64 {
        // §7's gradient is the same one-voxel difference over 2 h per axis.
        let voxel = (self.box_max - self.box_min) / DVec3::from_array(self.level0.dims.map(f64::from));
        let [lo, hi] = match self.classifier {
            Classifier::Scalar { range, .. } => range,
            Classifier::Rgba => [0.0, 1.0],
        };
        ((self.gradient(pos) * voxel).length() / (hi - lo)).clamp(0.0, 1.0)
    }

    /// A classified sample `(rgb, A)` at `pos` with SPEC §8's factors: the
    /// gradient opacity (scalar volumes), then the label's factor and colour;
    /// and the label there.
    pub fn classify_at(&self, pos: DVec3, raw: RawSample) -> (DVec4, u32) {
        let label = self.label_at(pos);
        (self.with_factors(pos, label, self.classifier.rgba(raw)), label)
    }

    /// SPEC §8's factors at `pos`, whose label is `label`, on a classified `(rgb, A)`.
    fn with_factors(&self, pos: DVec3, label: u32, classified: DVec4) -> DVec4 {
        let mut rgba = classified;
        if self.gradient_opacity {
            rgba.w *= self.params.transfer.gradient_factor_at(self.gradient_magnitude(pos) as f32) as f64;
        }
        if let Some(table) = &self.label_table {
            let (rgb, a) = table.apply(label, rgba.truncate(), rgba.w);
            rgba = rgb.extend(a);
        }
        rgba
    }

    /// The unclassified trilinear sample of level 0 at a world point.
    pub fn raw_at(&self, pos: DVec3) -> RawSample {
        sample_raw(self.level0, self.uvw(pos))
    }

    /// `f` of SPEC §7 at a world point (level 0).
    pub fn f_at(&self, pos: DVec3) -> f64 {
        f_of(self.raw_at(pos))
    }

    /// Straight `(rgb, A)` of level 0 at a world point.
    pub fn rgba_at(&self, pos: DVec3) -> DVec4 {
        self.classifier.rgba(self.raw_at(pos))
    }

    /// The linear result `rgb + (1 - a) bg_lin` in display space (gamma).
    pub fn over_background(&self, rgb: DVec3, alpha: f64) -> DVec3 {
        let gamma = self.params.gamma as f64;
        let bg_lin = self.params.background.as_dvec3().powf(gamma);
        (rgb + (1.0 - alpha) * bg_lin).max(DVec3::ZERO).powf(1.0 / gamma)
    }

    /// Texture coordinates of a world point.
    pub fn uvw(&self, p: DVec3) -> DVec3 {
        (p - self.box_min) / (self.box_max - self.box_min)
    }

    /// The primary ray of pixel (px, py): origin and unit direction (SPEC §2).
    pub fn ray(&self, px: u32, py: u32) -> (DVec3, DVec3) {
        self.frame.ray(px, py, self.width, self.height)
    }

    /// Where sample i of pixel (px, py) lies within its step: 0.5 (SPEC §3),
    /// or the pixel's blue-noise jitter offset.
    pub fn sample_offset(&self, px: u32, py: u32) -> f64 {
        let accel = &self.params.accel;
        if accel.jitter { (jitter_offset(px, py, accel.jitter_seed) + jitter_shift(accel.jitter_frame) as f32 as f64).fract() } else { 0.5 }
    }

    /// The display-space RGB of pixel (px, py), unclamped for stages 1-3.
    pub fn pixel(&self, px: u32, py: u32) -> DVec3 {
        let (o, d) = self.ray(px, py);
        match self.region.ray_interval(o, d) {
            Some((tmin, tmax)) => self.shade(o, d, tmin, tmax, self.sample_offset(px, py), |_| {}),
            None => self.params.background.as_dvec3(),
        }
    }

    /// The display-space RGB of a ray that hits the box on `[tmin, tmax]`;
    /// `visit` sees every sample of stages 3-5 as it is composited (the ray
    /// inspector records them; the renderer passes a no-op).
    pub fn shade(&self, o: DVec3, d: DVec3, tmin: f64, tmax: f64, offset: f64, mut visit: impl FnMut(&SampleStep)) -> DVec3 {
        let p = self.params;
        let dt = tmax - tmin;
        let n = p.steps as f64;
        match p.stage {
            Stage::Box => DVec3::splat(dt / 3.5),
            Stage::Texture => {
                let exit = o + tmax * d;
                self.classify_at(exit, self.raw_at(exit)).0.truncate()
            }
            Stage::Average => {
                let mut sum = DVec3::ZERO;
                for i in 0..p.steps {
                    let step = self.composite_step(o, d, tmin, dt, offset, i);
                    let weight = step.rgba.w * dt / n;
                    let contribution = weight * step.rgba.truncate();
                    sum += contribution;
                    visit(&SampleStep { weight, contribution, ..step });
                }
                sum
            }
            Stage::Composite | Stage::Shadows => {
                let c_density = p.density as f64;
                let mut result = DVec4::ZERO;
                for i in 0..p.steps {
                    let step = self.composite_step(o, d, tmin, dt, offset, i);
                    let (pos, rgba) = (step.pos, step.rgba);
                    let mut rgb = rgba.truncate();
                    let mut n_dot_l = None;
                    if p.shading {
                        rgb = self.lit(rgb, pos, d);
                        n_dot_l = Some(self.n_dot_l(pos, d));
                    }
                    let illumination = if p.stage == Stage::Shadows { (-self.shadow(pos)).exp() } else { 1.0 };
                    let rgb = rgb * illumination;
                    let a = 1.0 - (-c_density * rgba.w * dt / n).exp();
                    let weight = (1.0 - result.w) * a;
                    result += (1.0 - result.w) * (a * rgb).extend(a);
                    visit(&SampleStep {
                        illumination,
                        opacity: a,
                        weight,
                        contribution: weight * rgb,
                        accumulated_alpha: result.w,
                        n_dot_l,
                        ..step
                    });
                }
                self.over_background(result.truncate(), result.w)
            }
            Stage::Mip | Stage::Minip => self.projection(o, d, tmin, tmax, offset, &mut visit),
            Stage::Iso => self.iso(o, d, tmin, tmax, offset, &mut visit),
        }
    }

    /// Sample i of a ray: where it lies, its value and its classification
    /// (the other fields are the stage's to fill).
    pub fn sample_step(&self, o: DVec3, d: DVec3, tmin: f64, dt: f64, offset: f64, i: u32) -> SampleStep {
        self.step(o, d, tmin, dt, offset, i, false)
    }

    /// Sample i of stages 3-5: [`Self::sample_step`], or with pre-integration
    /// (SPEC §9, scalar volumes) its rgba from the segment between the data
    /// values half a step before and after it (within the ray's interval),
    /// with SPEC §8's factors at it.
    pub fn composite_step(&self, o: DVec3, d: DVec3, tmin: f64, dt: f64, offset: f64, i: u32) -> SampleStep {
        self.step(o, d, tmin, dt, offset, i, self.preintegration.is_some())
    }

    #[allow(clippy::too_many_arguments)]
    fn step(&self, o: DVec3, d: DVec3, tmin: f64, dt: f64, offset: f64, i: u32, segment: bool) -> SampleStep {
        let t = tmin + dt * (i as f64 + offset) / self.params.steps as f64;
        let pos = o + t * d;
        let raw = self.raw_at(pos);
        let value = f_of(raw);
        let tf_x = match raw {
            RawSample::Value(v) => self.classifier.position(v),
            RawSample::Rgba(_) => None,
        };
        let classified = match (&self.preintegration, self.classifier) {
            (Some(integral), Classifier::Scalar { range: [lo, hi], .. }) if segment => {
                // Half a step to either side, kept inside [tmin, tmax] (docs/SPEC.md).
                let half = 0.5 * dt / self.params.steps as f64;
                let position = |t: f64| (f_of(self.raw_at(o + t * d)) - lo) / (hi - lo);
                let s = integral.segment(position((t - half).max(tmin)), position((t + half).min(tmin + dt)));
                if s[3] > 0.0 { DVec4::new(s[0] / s[3], s[1] / s[3], s[2] / s[3], s[3]) } else { DVec4::ZERO }
            }
            _ => self.classifier.rgba(raw),
        };
        let label = self.label_at(pos);
        SampleStep {
            index: i,
            t,
            pos,
            rgba: self.with_factors(pos, label, classified),
            label,
            value,
            tf_x,
            illumination: 1.0,
            opacity: 0.0,
            weight: 0.0,
            contribution: DVec3::ZERO,
            accumulated_alpha: 0.0,
            n_dot_l: None,
        }
    }

    /// `shadow_i` of SPEC §3 stage 5 for a sample at `pos`.
    pub fn shadow(&self, pos: DVec3) -> f64 {
        self.shadow_with(pos, |_| {})
    }

    /// `shadow_i` for a sample at `pos`, with `visit` seeing each of the S
    /// light-ray samples.
    pub fn shadow_with(&self, pos: DVec3, mut visit: impl FnMut(&ShadowStep)) -> f64 {
        let p = self.params;
        let Some(s) = self.region.exit(pos, self.light) else {
            return 0.0;
        };
        let steps = p.shadow_steps as f64;
        let mut sum = 0.0;
        for j in 0..p.shadow_steps {
            let u = s * (j as f64 + 0.5) / steps;
            let q = pos + u * self.light;
            let alpha = self.classifier.rgba(sample_raw(self.shadow_level, self.uvw(q))).w * self.label_factor_at(q);
            let term = p.density as f64 * alpha * s / steps;
            sum += term;
            visit(&ShadowStep { index: j, u, pos: q, alpha, term, shadow: sum });
        }
        sum
    }
}

/// One sample of the raymarch loop of stages 3-5, as [`Scene::shade`] uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleStep {
    /// i, 0-based.
    pub index: u32,
    /// Ray parameter `t_i` (world units from the eye).
    pub t: f64,
    /// World position `p_i`.
    pub pos: DVec3,
    /// Straight `(rgb_i, A_i)` at `p_i` (through the TF for a scalar volume),
    /// with SPEC §8's gradient-opacity and label factors.
    pub rgba: DVec4,
    /// The label at `p_i` (0: none, or no label volume).
    pub label: u32,
    /// `f_i` of SPEC §7: the data value `v_i`, or `A_i` of an RGBA volume.
    pub value: f64,
    /// The TF position `x_i` of a scalar sample.
    pub tf_x: Option<f64>,
    /// `exp(-shadow_i)` in stage 5, 1 otherwise.
    pub illumination: f64,
    /// Segment opacity `a_i = 1 - exp(-C A_i dt / N)`; 0 in stage 3, which does not composite.
    pub opacity: f64,
    /// How much of the sample's colour reaches the pixel: `(1 - alpha_before) a_i`
    /// in stages 4-5, `A_i dt / N` in stage 3.
    pub weight: f64,
    /// Linear colour the sample adds to the pixel: `weight * rgb_i * illumination`.
    pub contribution: DVec3,
    /// Accumulated opacity after this sample (stages 4-5; 0 in stage 3).
    pub accumulated_alpha: f64,
    /// `n . L` of a shaded sample (0 where the gradient is zero).
    pub n_dot_l: Option<f64>,
}

/// One sample of a stage-5 light ray, as [`Scene::shadow_with`] uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowStep {
    /// j, 0-based.
    pub index: u32,
    /// Distance from the shaded sample along the light direction.
    pub u: f64,
    /// World position.
    pub pos: DVec3,
    /// A of the shadow mip level at `pos`, times the label factor there.
    pub alpha: f64,
    /// `C A s / S`: this sample's share of `shadow_i`.
    pub term: f64,
    /// `shadow_i` summed up to and including this sample.
    pub shadow: f64,
}

/// How far frame `k` of an accumulation moves every jitter offset: `k`
/// golden-ratio steps, mod 1 (a low-discrepancy sequence: the frames of one
/// pixel spread evenly over its step). The shader gets it as an f32.
pub fn jitter_shift(k: u32) -> f64 {
    (k as f64 * 0.618_033_988_749_894_9).fract()
}

/// The sample offset in (0, 1) of a jittered pixel (SPEC §9): the blue-noise
/// mask's value there, the tile shifted by the seed ([`crate::blue_noise`]);
/// the shader's `sample_offset` reads the same f32 from its texture. Without
/// jitter every renderer uses 0.5 (SPEC §3).
pub fn jitter_offset(px: u32, py: u32, seed: u32) -> f64 {
    crate::blue_noise::offset(px, py, seed) as f64
}
