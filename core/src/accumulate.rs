//! SPEC §9 `accumulate = K`: K frames averaged in linear light before gamma.
//! Frame k moves every pixel's jitter offset by k golden-ratio steps
//! ([`crate::reference::jitter_shift`]), so the average samples each pixel's
//! step evenly; without jitter every frame is the same, and one is rendered.

use image::RgbaImage;

use crate::params::RenderParams;

/// The average of `params.accumulate` frames that `render` makes (each with its
/// `accel.jitter_frame`), in linear light: each display byte is decoded with
/// the preset's gamma, the frames are averaged, and the mean encoded again.
pub fn accumulate<E>(params: &RenderParams, mut render: impl FnMut(&RenderParams) -> Result<RgbaImage, E>) -> Result<RgbaImage, E> {
    let frames = if params.accel.jitter { params.accumulate.max(1) } else { 1 };
    if frames == 1 {
        return render(params);
    }
    let gamma = params.gamma as f64;
    let mut sum: Vec<f64> = Vec::new();
    let mut size = (0, 0);
    for k in 0..frames {
        let mut frame = params.clone();
        frame.accel.jitter_frame = params.accel.jitter_frame.wrapping_add(k);
        let image = render(&frame)?;
        size = image.dimensions();
        if sum.is_empty() {
            sum = vec![0.0; image.as_raw().len()];
        }
        for (s, &b) in sum.iter_mut().zip(image.as_raw()) {
            *s += (b as f64 / 255.0).powf(gamma);
        }
    }
    let bytes = sum
        .iter()
        .enumerate()
        .map(|(i, &s)| if i % 4 == 3 { 255 } else { ((s / frames as f64).powf(1.0 / gamma).clamp(0.0, 1.0) * 255.0).round() as u8 })
        .collect();
    Ok(RgbaImage::from_raw(size.0, size.1, bytes).expect("the frames' size"))
}
