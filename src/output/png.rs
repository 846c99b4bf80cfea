//! PNG previews: the main layer of a [`Frame`] tone-mapped to 8-bit sRGB.
//!
//! Tone mapping: each linear channel is multiplied by the exposure, clamped to [0, 1] and
//! encoded with the sRGB transfer function (the file carries an `sRGB` chunk). Non-finite
//! values show as black. With a NaN exposure an automatic one is chosen: the 99th percentile
//! of the Rec. 709 luminance of the non-black pixels is mapped to 0.8 (so the brightest 1 %,
//! usually light sources, may clip); an all-black image uses exposure 1.

use std::path::Path;

use super::{check_frame, write_atomically, OutputError};
use crate::render::Frame;

/// Writes layer 0 of `frame` to `path` as an sRGB PNG (atomically) and returns the
/// exposure used (the automatic one if `exposure` is NaN).
pub fn write_preview_png(path: &Path, frame: &Frame, exposure: f32) -> Result<f32, OutputError> {
    check_frame(path, frame)?;
    let pixels = &frame.layers[0].1;
    let exposure = if exposure.is_nan() {
        auto_exposure(pixels)
    } else if exposure.is_finite() && exposure >= 0.0 {
        exposure
    } else {
        return Err(OutputError::Frame {
            path: path.to_path_buf(),
            reason: format!("exposure must be a finite number ≥ 0 or NaN (auto), got {exposure}"),
        });
    };
    let bytes: Vec<u8> = pixels
        .iter()
        .flat_map(|p| p.map(|c| encode(c * exposure)))
        .collect();
    let png_err = |source| OutputError::Png {
        path: path.to_path_buf(),
        source,
    };
    write_atomically(path, |out| {
        let mut encoder = ::png::Encoder::new(out, frame.width, frame.height);
        encoder.set_color(::png::ColorType::Rgb);
        encoder.set_depth(::png::BitDepth::Eight);
        encoder.set_source_srgb(::png::SrgbRenderingIntent::Perceptual);
        let mut writer = encoder.write_header().map_err(png_err)?;
        writer.write_image_data(&bytes).map_err(png_err)?;
        writer.finish().map_err(png_err)
    })?;
    Ok(exposure)
}

/// Exposure mapping the 99th percentile luminance of the non-black pixels to 0.8.
pub fn auto_exposure(pixels: &[[f32; 3]]) -> f32 {
    let mut lum: Vec<f32> = pixels
        .iter()
        .map(|p| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])
        .filter(|l| l.is_finite() && *l > 0.0)
        .collect();
    if lum.is_empty() {
        return 1.0;
    }
    let k = ((lum.len() - 1) as f64 * 0.99).round() as usize;
    let (_, p99, _) = lum.select_nth_unstable_by(k, f32::total_cmp);
    let exposure = 0.8 / *p99;
    if exposure.is_finite() {
        exposure
    } else {
        1.0
    }
}

/// Linear value → 8-bit sRGB code.
fn encode(linear: f32) -> u8 {
    let c = if linear.is_finite() {
        linear.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * libm::powf(c, 1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}
