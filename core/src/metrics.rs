//! Image comparison: PSNR over RGB (8-bit, peak 255), as the conformance
//! cases and the bench's `psnr_vs_naive_db` use it, and the amplified
//! difference image |a - b| with the gain that shows it well (the
//! workbench's difference view and its export).

use image::RgbaImage;

/// Reported for bit-identical images (PSNR is infinite there); JSON has no infinity.
pub const IDENTICAL_PSNR_DB: f64 = 100.0;

/// Mean squared error over the RGB channels; panics when sizes differ.
pub fn mse_rgb(a: &RgbaImage, b: &RgbaImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions(), "images differ in size");
    let mut sum = 0u64;
    for (pa, pb) in a.pixels().zip(b.pixels()) {
        for c in 0..3 {
            let d = pa[c] as i64 - pb[c] as i64;
            sum += (d * d) as u64;
        }
    }
    sum as f64 / (a.width() as f64 * a.height() as f64 * 3.0)
}

/// PSNR in dB over RGB, capped at [`IDENTICAL_PSNR_DB`] for identical images.
pub fn psnr_rgb(a: &RgbaImage, b: &RgbaImage) -> f64 {
    let mse = mse_rgb(a, b);
    if mse == 0.0 {
        return IDENTICAL_PSNR_DB;
    }
    (10.0 * (255.0f64 * 255.0 / mse).log10()).min(IDENTICAL_PSNR_DB)
}

/// Largest per-channel difference over RGB.
pub fn max_abs_diff_rgb(a: &RgbaImage, b: &RgbaImage) -> u8 {
    a.pixels().zip(b.pixels()).map(|(pa, pb)| (0..3).map(|c| pa[c].abs_diff(pb[c])).max().unwrap_or(0)).max().unwrap_or(0)
}

/// The largest difference amplification offered.
pub const MAX_DIFF_GAIN: f32 = 64.0;

/// A gain that shows the difference of two images without washing it out:
/// the 99th percentile of the channel differences maps to 3/4 of full scale
/// (1 for identical images, at most [`MAX_DIFF_GAIN`]).
pub fn fitted_gain(a: &RgbaImage, b: &RgbaImage) -> f32 {
    let mut counts = [0u64; 256];
    for (pa, pb) in a.pixels().zip(b.pixels()) {
        for c in 0..3 {
            counts[pa[c].abs_diff(pb[c]) as usize] += 1;
        }
    }
    let total: u64 = counts.iter().sum();
    let mut seen = 0;
    let p99 = counts.iter().position(|&n| {
        seen += n;
        seen * 100 >= total * 99
    });
    match p99 {
        Some(d) if d > 0 => (0.75 * 255.0 / d as f32).clamp(1.0, MAX_DIFF_GAIN),
        _ => 1.0,
    }
}

/// The difference image of two views' display bytes: `min(255, |a - b| * gain)`
/// per RGB channel, alpha 255. The difference view's shader does the same.
pub fn difference_image(a: &RgbaImage, b: &RgbaImage, gain: f32) -> RgbaImage {
    assert_eq!(a.dimensions(), b.dimensions(), "images differ in size");
    let mut out = RgbaImage::new(a.width(), a.height());
    for ((o, pa), pb) in out.pixels_mut().zip(a.pixels()).zip(b.pixels()) {
        for c in 0..3 {
            o[c] = ((pa[c].abs_diff(pb[c]) as f32 * gain).round()).min(255.0) as u8;
        }
        o[3] = 255;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psnr_of_known_error() {
        let a = RgbaImage::from_pixel(4, 4, image::Rgba([100, 100, 100, 255]));
        let mut b = a.clone();
        assert_eq!(psnr_rgb(&a, &b), IDENTICAL_PSNR_DB);
        // One channel of one pixel off by 16: mse = 256 / 48.
        b.get_pixel_mut(1, 2)[0] = 116;
        let expected = 10.0 * (255.0f64 * 255.0 / (256.0 / 48.0)).log10();
        assert!((psnr_rgb(&a, &b) - expected).abs() < 1e-9);
        assert_eq!(max_abs_diff_rgb(&a, &b), 16);
        // Alpha does not count.
        let mut c = a.clone();
        c.get_pixel_mut(0, 0)[3] = 0;
        assert_eq!(mse_rgb(&a, &c), 0.0);
    }

    #[test]
    fn fitted_gain_puts_the_99th_percentile_at_three_quarters() {
        let a = RgbaImage::from_pixel(10, 10, image::Rgba([100, 100, 100, 255]));
        assert_eq!(fitted_gain(&a, &a), 1.0, "identical images");
        let b = RgbaImage::from_pixel(10, 10, image::Rgba([120, 80, 100, 255]));
        // Channel differences 20, 20, 0: the 99th percentile is 20.
        assert_eq!(fitted_gain(&a, &b), 0.75 * 255.0 / 20.0);
        let c = RgbaImage::from_pixel(10, 10, image::Rgba([101, 100, 100, 255]));
        assert_eq!(fitted_gain(&a, &c), MAX_DIFF_GAIN, "a tiny difference gets the largest gain");
    }

    #[test]
    fn difference_is_amplified_and_saturates() {
        let a = RgbaImage::from_pixel(1, 1, image::Rgba([10, 200, 0, 255]));
        let b = RgbaImage::from_pixel(1, 1, image::Rgba([13, 100, 0, 255]));
        assert_eq!(difference_image(&a, &b, 8.0).get_pixel(0, 0).0, [24, 255, 0, 255]);
    }
}
