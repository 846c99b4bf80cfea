//! A baked image against the panel's path-traced reference, pixel by pixel and block by block.
//!
//! Per pixel: the RMS over the reference's lit pixels (luminance > 0) of the relative error of
//! the luminance, `sqrt(mean (Y_bake / Y_ref − 1)²)`. The reference's own noise adds to it in
//! quadrature (the two are independent), so `sqrt(max(0, rms² − floor²))` with the floor of
//! [`super::image_reference::NoiseFloor`] estimates the bake's own error with that noise taken
//! out. Per block and overall: `radiosity verify`'s comparison ([`crate::tools::verify::compare`]):
//! the median and largest relative error of a block's mean luminance, and the ratio of the
//! mean luminances.

use super::image_reference::{luminance, ImageReference, BLOCK};
use super::ReportError;
use crate::render::Frame;
use crate::tools::verify::{compare, Image, Verification, VerifyOptions};

/// The errors of one baked image against the reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageErrors {
    /// Pixels compared: lit in the reference, finite in both.
    pub lit_pixels: usize,
    /// RMS relative error of the luminance per lit pixel.
    pub pixel_rms_rel: f64,
    /// The same with the reference's noise floor removed in quadrature.
    pub pixel_excess_rel: f64,
    /// Median and largest relative error of a [`BLOCK`]-pixel block's mean luminance.
    pub median_block: f64,
    pub worst_block: f64,
    /// `Σ Y_bake / Σ Y_ref` over the pixels compared.
    pub ratio: f64,
}

/// `bake` (layer 0 its radiance) against `reference`; also the block comparison, for a heat
/// map.
///
/// # Errors
/// A frame whose size is not the reference's.
pub fn measure(
    bake: &Frame,
    reference: &ImageReference,
) -> Result<(ImageErrors, Verification), ReportError> {
    let image = |name: &str, frame: &Frame, stderr: Option<Vec<[f32; 3]>>| Image {
        path: name.into(),
        width: frame.width,
        height: frame.height,
        value: frame
            .layers
            .first()
            .map(|l| l.1.clone())
            .unwrap_or_default(),
        // A path-traced image: all of its error bar is independent pixel noise.
        noise: stderr.clone(),
        stderr,
    };
    let ref_frame = &reference.traced.frame;
    let stderr = ref_frame
        .layer(crate::pathtrace::STDERR_LAYER)
        .map(<[[f32; 3]]>::to_vec);
    let b = image("bake", bake, None);
    let r = image("path-traced reference", ref_frame, stderr);
    let opts = VerifyOptions {
        block: BLOCK,
        ..VerifyOptions::default()
    };
    let v = compare(&b, &r, &opts)?;
    let (n, rms) = pixel_rms_rel(&b.value, &r.value);
    let floor = reference.floor.pixel_rms_rel;
    let errors = ImageErrors {
        lit_pixels: n,
        pixel_rms_rel: rms,
        pixel_excess_rel: (rms * rms - floor * floor).max(0.0).sqrt(),
        median_block: v.median_block_error,
        worst_block: v.worst_block_error,
        ratio: v.ratio,
    };
    Ok((errors, v))
}

/// Pixels compared and the RMS relative error of the luminance over the pixels where the
/// reference is lit and both are finite (NaN for none).
pub fn pixel_rms_rel(bake: &[[f32; 3]], reference: &[[f32; 3]]) -> (usize, f64) {
    let (mut n, mut sum) = (0usize, 0.0f64);
    for (b, r) in bake.iter().zip(reference) {
        let (yb, yr) = (luminance(b), luminance(r));
        if yr > 0.0 && yr.is_finite() && yb.is_finite() {
            let e = yb / yr - 1.0;
            n += 1;
            sum += e * e;
        }
    }
    let rms = if n > 0 {
        (sum / n as f64).sqrt()
    } else {
        f64::NAN
    };
    (n, rms)
}
