//! Image comparison: PSNR over RGB (8-bit, peak 255), as the conformance
//! cases and the bench's `psnr_vs_naive_db` use it.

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
}
