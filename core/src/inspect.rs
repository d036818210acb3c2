//! The ray inspector's numbers: one pixel's ray traced by the CPU reference
//! renderer ([`reference::Scene`]), sample by sample, with the same arithmetic
//! that renders the reference image, so what the inspector plots is exactly
//! what makes the pixel.

use glam::{DVec2, DVec3};

use crate::params::Stage;
use crate::reference::iso::IsoHit;
use crate::reference::{self, SampleStep, Scene, ShadowStep};

/// Accumulated opacity the inspector marks ("99 % opaque here").
pub const OPACITY_MARK: f64 = 0.99;

/// The primary ray of one pixel and everything along it.
#[derive(Clone, Debug, PartialEq)]
pub struct RayTrace {
    /// The pixel, row 0 at the top, in an image of `size`.
    pub pixel: [u32; 2],
    pub size: [u32; 2],
    pub stage: Stage,
    /// Ray origin (the eye) and unit direction.
    pub origin: DVec3,
    pub dir: DVec3,
    /// Whether the eye is inside the volume's box (then `tmin` is 0).
    pub starts_inside: bool,
    /// `None` when the ray misses the box (the pixel shows the background).
    pub hit: Option<RayHit>,
    /// Samples of stages 3-5 in marching order (empty for stages 1-2 and misses).
    pub samples: Vec<SampleStep>,
    /// The pixel's display value before rounding (unclamped in stages 1-3).
    pub display_rgb: DVec3,
    /// The pixel as the reference image stores it.
    pub pixel_bytes: [u8; 3],
    /// The first sample after which the accumulated opacity is at least
    /// [`OPACITY_MARK`] (stages 4-5), if any.
    pub opacity_reached: Option<usize>,
    /// MIP and MinIP: the sample the ray picks (SPEC §7).
    pub chosen: Option<usize>,
    /// The isosurface: the bracketing samples, the bisection, the hit and its normal.
    pub iso: Option<IsoHit>,
}

/// Where the ray crosses the box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Entry (clamped to 0 when the eye is inside) and exit parameters.
    pub tmin: f64,
    pub tmax: f64,
    /// `tmax - tmin` (SPEC §3's `dt`, the length of the ray inside the box).
    pub length: f64,
    /// Distance between samples: `length / N`.
    pub step: f64,
    /// Offset of each sample within its step (0.5, or the pixel's blue-noise jitter offset).
    pub offset: f64,
}

impl RayTrace {
    /// The world position at the ray parameter `t`.
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + t * self.dir
    }

    /// Final accumulated opacity (stages 4-5).
    pub fn final_alpha(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.accumulated_alpha)
    }

    /// The sample whose colour reaches the pixel most (for picking a light ray to show).
    pub fn strongest_sample(&self) -> Option<usize> {
        self.samples.iter().enumerate().max_by(|a, b| a.1.weight.total_cmp(&b.1.weight)).filter(|(_, s)| s.weight > 0.0).map(|(i, _)| i)
    }
}

/// Traces pixel (px, py) of `scene`.
pub fn trace_pixel(scene: &Scene<'_>, px: u32, py: u32) -> RayTrace {
    let (origin, dir) = scene.ray(px, py);
    let starts_inside = origin.cmpge(scene.box_min).all() && origin.cmple(scene.box_max).all();
    let mut samples = Vec::new();
    let mut iso = None;
    let (hit, display_rgb) = match scene.region.ray_interval(origin, dir) {
        Some((tmin, tmax)) => {
            let offset = scene.sample_offset(px, py);
            let mut record = |s: &SampleStep| samples.push(*s);
            let rgb = if scene.params.stage == Stage::Iso {
                // The hit itself is kept for the inspector (shade would drop it).
                iso = scene.iso_hit(origin, dir, tmin, tmax, offset, &mut record);
                scene.iso_display(iso.as_ref())
            } else {
                scene.shade(origin, dir, tmin, tmax, offset, record)
            };
            let length = tmax - tmin;
            (Some(RayHit { tmin, tmax, length, step: length / scene.params.steps as f64, offset }), rgb)
        }
        None => (None, scene.params.background.as_dvec3()),
    };
    let opacity_reached = match scene.params.stage {
        Stage::Composite | Stage::Shadows => samples.iter().position(|s| s.accumulated_alpha >= OPACITY_MARK),
        _ => None,
    };
    let chosen = match scene.params.stage {
        Stage::Mip | Stage::Minip => {
            let candidates: Vec<bool> = samples.iter().map(|s| scene.is_candidate(s.pos)).collect();
            Scene::projection_choice_among(&samples, &candidates, scene.params.stage == Stage::Mip)
        }
        _ => None,
    };
    RayTrace {
        pixel: [px, py],
        size: [scene.width, scene.height],
        stage: scene.params.stage,
        origin,
        dir,
        starts_inside,
        hit,
        samples,
        display_rgb,
        pixel_bytes: display_rgb.to_array().map(|v| reference::to_unorm8(v) as u8),
        opacity_reached,
        chosen,
        iso,
    }
}

/// The stage-5 light ray of one sample: from the sample towards the light to
/// where it leaves the box.
#[derive(Clone, Debug, PartialEq)]
pub struct LightTrace {
    /// The shaded sample's position.
    pub from: DVec3,
    /// Where the light ray leaves the box (`from` itself when it does not enter).
    pub to: DVec3,
    /// `s`, the light ray's length inside the box.
    pub length: f64,
    pub samples: Vec<ShadowStep>,
    /// `shadow_i` and `exp(-shadow_i)`.
    pub shadow: f64,
    pub illumination: f64,
}

/// Traces the light ray of the sample at `pos`.
pub fn trace_light(scene: &Scene<'_>, pos: DVec3) -> LightTrace {
    let mut samples = Vec::new();
    let shadow = scene.shadow_with(pos, |s| samples.push(*s));
    let length = scene.region.exit(pos, scene.light).unwrap_or(0.0);
    LightTrace { from: pos, to: pos + length * scene.light, length, samples, shadow, illumination: (-shadow).exp() }
}

/// Where `q` appears in the traced image, as a fraction of its width and
/// height (0..1 inside the image), or `None` behind the eye.
pub fn project_to_view(scene: &Scene<'_>, q: DVec3) -> Option<DVec2> {
    let p = scene.frame.project(q, scene.width, scene.height)?;
    Some(p / DVec2::new(scene.width as f64, scene.height as f64))
}

/// The pixel under a point at fraction `uv` (0..1, row 0 at the top) of an
/// image of `size`, clamped into the image.
pub fn pixel_at(uv: DVec2, size: [u32; 2]) -> [u32; 2] {
    [0, 1].map(|k| ((uv[k] * size[k] as f64).floor().max(0.0) as u32).min(size[k].saturating_sub(1)))
}

#[cfg(test)]
mod tests {
    use glam::{DVec4, Vec3};

    use super::*;
    use crate::params::RenderParams;
    use crate::reference::sample;
    use crate::volume::Volume;
    use crate::volume::mips::MipChain;

    /// A 16^3 volume: an opaque orange block in the middle of empty space.
    fn block() -> (Volume, MipChain) {
        let n = 16;
        let mut voxels = vec![[0u8; 4]; n * n * n];
        for z in 4..12 {
            for y in 4..12 {
                for x in 4..12 {
                    voxels[x + n * (y + n * z)] = [240, 120, 40, 200];
                }
            }
        }
        let volume = Volume::new([16; 3], voxels, "block");
        let mips = MipChain::build(&volume);
        (volume, mips)
    }

    fn params(stage: Stage) -> RenderParams {
        RenderParams { stage, steps: 32, shadow_steps: 8, shadow_mip: 1, density: 8.0, ..RenderParams::default() }
    }

    #[test]
    fn mip_marks_the_first_largest_sample_and_iso_its_hit() {
        let (volume, mips) = block();
        let p = params(Stage::Mip);
        let trace = trace_pixel(&Scene::new(&volume, &mips, &p, 32, 32), 16, 16);
        let k = trace.chosen.expect("MIP picks a sample");
        let best = trace.samples.iter().map(|s| s.value).fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(trace.samples[k].value, best);
        assert!(trace.samples[..k].iter().all(|s| s.value < best), "the first largest");

        let p = RenderParams { iso_value: Some(0.5), ..params(Stage::Iso) };
        let scene = Scene::new(&volume, &mips, &p, 32, 32);
        let trace = trace_pixel(&scene, 16, 16);
        let hit = trace.iso.clone().expect("the centre ray meets the block");
        let i = hit.sample as usize;
        assert!(trace.samples[i].value >= 0.5 && trace.samples[i - 1].value < 0.5, "the bracket straddles the iso value");
        assert_eq!(hit.bisection.len(), 8);
        let [lo, hi] = *hit.bisection.last().unwrap();
        assert!(scene.f_at(trace.at(lo)) < 0.5 && scene.f_at(trace.at(hi)) >= 0.5);
        assert_eq!(hit.t, 0.5 * (lo + hi));
        // The block's front face seen head-on: the normal points at the viewer.
        let n = hit.normal.expect("a gradient at the surface");
        assert!(n.z > 0.9, "{n:?}");
        assert_eq!(trace_pixel(&scene, 0, 0).iso, None, "a corner ray misses the block");
    }

    #[test]
    fn samples_match_a_direct_computation_of_spec_stage_4() {
        let (volume, mips) = block();
        let p = params(Stage::Composite);
        let scene = Scene::new(&volume, &mips, &p, 32, 32);
        let trace = trace_pixel(&scene, 16, 16);
        let hit = trace.hit.expect("the centre ray hits the box");
        // Direct: the course camera at (0, 0, 3) looks down -z into [-1, 1]^3.
        assert!((hit.tmin - 2.0).abs() < 0.01 && (hit.tmax - 4.0).abs() < 0.01, "{hit:?}");
        assert_eq!(trace.samples.len(), 32);
        let mut alpha = 0.0;
        for (i, s) in trace.samples.iter().enumerate() {
            let t = hit.tmin + hit.length * (i as f64 + 0.5) / 32.0;
            assert_eq!(s.t, t);
            let c: DVec4 = sample(mips.level(&volume, 0), scene.uvw(trace.at(t)));
            assert_eq!(s.rgba, c);
            let a = 1.0 - (-8.0 * c.w * hit.length / 32.0).exp();
            assert!((s.opacity - a).abs() < 1e-15);
            assert!((s.weight - (1.0 - alpha) * a).abs() < 1e-15);
            alpha += (1.0 - alpha) * a;
            assert!((s.accumulated_alpha - alpha).abs() < 1e-12);
            assert_eq!(s.illumination, 1.0);
        }
        // The block is dense: the ray saturates inside it.
        let reached = trace.opacity_reached.expect("the ray through the block saturates");
        assert!(trace.samples[reached].accumulated_alpha >= OPACITY_MARK);
        assert!(reached == 0 || trace.samples[reached - 1].accumulated_alpha < OPACITY_MARK);
        assert!(trace.samples[reached].t > 2.0 + 0.5 && trace.samples[reached].t < 3.5);
    }

    /// The stages whose trace takes its own path (the iso hit kept for the inspector, the MIP
    /// choice made again): the same pixel as the renderer. Stages 1-5 are checked against SPEC
    /// itself in [`recorded_samples_and_pixels_agree_with_spec_computed_here`].
    #[test]
    fn final_pixel_is_the_reference_images_pixel_for_projections_and_iso() {
        let (volume, mips) = block();
        for stage in [Stage::Mip, Stage::Minip, Stage::Iso] {
            let p = RenderParams { light_dir: Vec3::new(1.0, 2.0, 0.5), ..params(stage) };
            let image = reference::render(&volume, &mips, &p, 24, 20);
            let scene = Scene::new(&volume, &mips, &p, 24, 20);
            for (px, py) in [(0, 0), (12, 10), (7, 13), (23, 19), (15, 4)] {
                let trace = trace_pixel(&scene, px, py);
                let expected = image.get_pixel(px, py).0;
                assert_eq!(trace.pixel_bytes, [expected[0], expected[1], expected[2]], "{stage:?} ({px}, {py})");
            }
        }
    }

    /// The block's voxel (x, y, z) as straight RGBA in [0, 1], from its definition in [`block`].
    fn block_voxel(x: i64, y: i64, z: i64) -> DVec4 {
        let inside = |c: i64| (4..12).contains(&c);
        if inside(x) && inside(y) && inside(z) { DVec4::new(240.0, 120.0, 40.0, 200.0) / 255.0 } else { DVec4::ZERO }
    }

    /// SPEC §1 trilinear sampling of the block's level 0 at world point `p` (box [-1, 1]^3), written
    /// out here: texel centres at (i + 0.5) / 16, clamp to edge.
    fn block_sample(p: DVec3) -> DVec4 {
        let n = 16.0;
        let coord = |c: f64| ((c + 1.0) / 2.0 * n - 0.5).clamp(0.0, n - 1.0);
        let (fx, fy, fz) = (coord(p.x), coord(p.y), coord(p.z));
        let (x0, y0, z0) = (fx.floor(), fy.floor(), fz.floor());
        let (wx, wy, wz) = (fx - x0, fy - y0, fz - z0);
        let mut sum = DVec4::ZERO;
        for (dz, kz) in [(0, 1.0 - wz), (1, wz)] {
            for (dy, ky) in [(0, 1.0 - wy), (1, wy)] {
                for (dx, kx) in [(0, 1.0 - wx), (1, wx)] {
                    let at = |c0: f64, d: i64| ((c0 as i64) + d).min(15);
                    sum += kx * ky * kz * block_voxel(at(x0, dx), at(y0, dy), at(z0, dz));
                }
            }
        }
        sum
    }

    /// SPEC §2 by hand: the orbit camera's ray through pixel (px, py), and its slab interval
    /// against [-1, 1]^3 with tmin clamped to 0 (`None`: a miss).
    fn spec_ray(p: &RenderParams, w: u32, h: u32, px: u32, py: u32) -> (DVec3, DVec3, Option<(f64, f64)>) {
        let (yaw, pitch) = ((p.camera.yaw_deg as f64).to_radians(), (p.camera.pitch_deg as f64).to_radians());
        let eye = p.camera.distance as f64 * DVec3::new(pitch.cos() * yaw.sin(), pitch.sin(), pitch.cos() * yaw.cos());
        let forward = (-eye).normalize();
        let right = forward.cross(DVec3::Y).normalize();
        let up = right.cross(forward);
        let tan = ((p.camera.fov_y_deg as f64).to_radians() / 2.0).tan();
        let sx = (2.0 * (px as f64 + 0.5) / w as f64 - 1.0) * tan * (w as f64 / h as f64);
        let sy = (1.0 - 2.0 * (py as f64 + 0.5) / h as f64) * tan;
        let d = (forward + sx * right + sy * up).normalize();
        let (mut tmin, mut tmax) = (f64::NEG_INFINITY, f64::INFINITY);
        for k in 0..3 {
            let (a, b) = ((-1.0 - eye[k]) / d[k], (1.0 - eye[k]) / d[k]);
            tmin = tmin.max(a.min(b));
            tmax = tmax.min(a.max(b));
        }
        let tmin = tmin.max(0.0);
        (eye, d, (tmax > tmin).then_some((tmin, tmax)))
    }

    #[test]
    fn recorded_samples_and_pixels_agree_with_spec_computed_here() {
        let (volume, mips) = block();
        let (w, h) = (24, 20);
        for stage in [Stage::Box, Stage::Texture, Stage::Average, Stage::Composite, Stage::Shadows] {
            let mut p = RenderParams { light_dir: Vec3::new(1.0, 2.0, 0.5), ..params(stage) };
            p.camera.yaw_deg = 30.0;
            p.camera.pitch_deg = -20.0;
            let image = reference::render(&volume, &mips, &p, w, h);
            let scene = Scene::new(&volume, &mips, &p, w, h);
            let n = p.steps as usize;
            let (c, gamma) = (p.density as f64, p.gamma as f64);
            let bg = p.background.as_dvec3();
            let mut hits = 0;
            let pixels = (0..h).step_by(2).flat_map(|py| (0..w).step_by(3).map(move |px| (px + py % 3, py)));
            for (px, py) in pixels {
                let trace = trace_pixel(&scene, px, py);
                let (o, d, interval) = spec_ray(&p, w, h, px, py);
                assert!((trace.origin - o).length() < 1e-9 && (trace.dir - d).length() < 1e-12, "{stage:?} ({px}, {py}): the ray");
                let expected = match interval {
                    None => {
                        assert!(trace.hit.is_none() && trace.samples.is_empty(), "{stage:?} ({px}, {py}) misses the box");
                        bg
                    }
                    Some((tmin, tmax)) => {
                        hits += 1;
                        let hit = trace.hit.unwrap_or_else(|| panic!("{stage:?} ({px}, {py}) hits the box"));
                        assert!((hit.tmin - tmin).abs() < 1e-9 && (hit.tmax - tmax).abs() < 1e-9, "{hit:?} against {tmin} {tmax}");
                        let dt = tmax - tmin;
                        if stage == Stage::Box {
                            assert!(trace.samples.is_empty());
                            DVec3::splat(dt / 3.5)
                        } else if stage == Stage::Texture {
                            assert!(trace.samples.is_empty());
                            block_sample(o + tmax * d).truncate()
                        } else {
                            assert_eq!(trace.samples.len(), n, "{stage:?} ({px}, {py})");
                            let (mut rgb, mut alpha) = (DVec3::ZERO, 0.0);
                            for (i, s) in trace.samples.iter().enumerate() {
                                let t = tmin + dt * (i as f64 + 0.5) / n as f64;
                                assert!((s.t - t).abs() < 1e-9, "sample {i}: t {} against {t}", s.t);
                                assert!((s.pos - (o + t * d)).length() < 1e-9, "sample {i}: position");
                                let want = block_sample(o + t * d);
                                assert!((s.rgba - want).abs().max_element() < 1e-9, "sample {i}: {} against {want}", s.rgba);
                                let a_i = s.rgba.w;
                                if stage == Stage::Average {
                                    rgb += a_i * s.rgba.truncate() * dt / n as f64;
                                    continue;
                                }
                                // Stage 5's illumination is the light trace's (checked against
                                // SPEC in light_trace_sums_to_the_samples_shadow); stage 4 has none.
                                let lit = if stage == Stage::Shadows {
                                    assert!(s.illumination > 0.0 && s.illumination <= 1.0);
                                    s.illumination
                                } else {
                                    assert_eq!(s.illumination, 1.0);
                                    1.0
                                };
                                let a = 1.0 - (-c * a_i * dt / n as f64).exp();
                                rgb += (1.0 - alpha) * a * lit * s.rgba.truncate();
                                alpha += (1.0 - alpha) * a;
                            }
                            if stage == Stage::Average {
                                rgb
                            } else {
                                assert!((trace.final_alpha() - alpha).abs() < 1e-12);
                                (rgb + (1.0 - alpha) * bg.powf(gamma)).powf(1.0 / gamma)
                            }
                        }
                    }
                };
                assert!(
                    (trace.display_rgb - expected).abs().max_element() < 1e-9,
                    "{stage:?} ({px}, {py}): {} against {expected}",
                    trace.display_rgb
                );
                let bytes = expected.to_array().map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8);
                let pixel = image.get_pixel(px, py).0;
                assert_eq!([pixel[0], pixel[1], pixel[2]], bytes, "{stage:?} ({px}, {py}): reference::render");
                assert_eq!(trace.pixel_bytes, bytes, "{stage:?} ({px}, {py}): the inspector");
            }
            assert!((10..80).contains(&hits), "{stage:?}: {hits} of the 80 pixels see the box");
        }
    }

    #[test]
    fn a_ray_that_misses_has_no_samples_and_shows_the_background() {
        let (volume, mips) = block();
        let p = params(Stage::Shadows);
        let scene = Scene::new(&volume, &mips, &p, 32, 32);
        // The corner ray of a 90 degree view from z = 3 passes beside the box.
        let trace = trace_pixel(&scene, 0, 0);
        assert!(trace.hit.is_none());
        assert!(trace.samples.is_empty() && trace.opacity_reached.is_none());
        assert_eq!(trace.display_rgb, p.background.as_dvec3());
        assert!(!trace.starts_inside);
    }

    #[test]
    fn a_ray_from_inside_the_box_starts_at_zero() {
        let (volume, mips) = block();
        let mut p = params(Stage::Composite);
        p.camera.distance = 0.5;
        let scene = Scene::new(&volume, &mips, &p, 16, 16);
        let trace = trace_pixel(&scene, 8, 8);
        assert!(trace.starts_inside);
        let hit = trace.hit.unwrap();
        assert_eq!(hit.tmin, 0.0);
        // From (0, 0, 0.5) straight down -z (pixel 8 of 16 is just off centre).
        let exit = trace.at(hit.tmax);
        assert!((exit.z + 1.0).abs() < 1e-9, "{exit}");
        assert!((trace.samples[0].t - hit.length * 0.5 / 32.0).abs() < 1e-12);
    }

    #[test]
    fn light_trace_sums_to_the_samples_shadow() {
        let (volume, mips) = block();
        let p = RenderParams { light_dir: Vec3::new(0.0, 1.0, 0.0), ..params(Stage::Shadows) };
        let scene = Scene::new(&volume, &mips, &p, 32, 32);
        let trace = trace_pixel(&scene, 16, 16);
        let shaded = trace.samples.iter().find(|s| s.rgba.w > 0.5).unwrap();
        let light = trace_light(&scene, shaded.pos);
        assert_eq!(light.samples.len(), 8);
        assert!((light.illumination - shaded.illumination).abs() < 1e-15);
        // Straight up from y = p.y to the top face y = 1.
        assert!((light.length - (1.0 - shaded.pos.y)).abs() < 1e-12);
        assert!((light.to.y - 1.0).abs() < 1e-12);
        let level = mips.level(&volume, 1);
        let direct: f64 = (0..8)
            .map(|j| {
                let q = shaded.pos + light.length * (j as f64 + 0.5) / 8.0 * DVec3::Y;
                8.0 * sample(level, scene.uvw(q)).w * light.length / 8.0
            })
            .sum();
        assert!((light.shadow - direct).abs() < 1e-12);
        assert!(light.illumination < 1.0, "the block shadows its own inside");
    }

    #[test]
    fn projection_inverts_the_pixel_ray() {
        let (volume, mips) = block();
        let mut p = params(Stage::Composite);
        p.camera.yaw_deg = 30.0;
        p.camera.pitch_deg = -20.0;
        let scene = Scene::new(&volume, &mips, &p, 40, 30);
        for (px, py) in [(0, 0), (39, 29), (17, 5)] {
            let (o, d) = scene.ray(px, py);
            let uv = project_to_view(&scene, o + 2.5 * d).unwrap();
            assert_eq!(pixel_at(uv, [40, 30]), [px, py]);
            let centre = uv * DVec2::new(40.0, 30.0);
            assert!((centre - DVec2::new(px as f64 + 0.5, py as f64 + 0.5)).length() < 1e-9);
        }
        assert!(project_to_view(&scene, scene.frame.eye - scene.frame.forward).is_none());
    }
}
