//! How noisy a path-traced image is: relative standard errors per pixel and per block.
//!
//! A pixel's relative error is that of its Rec. 709 luminance, `Σ_c w_c σ_c / Σ_c w_c v_c`,
//! which bounds the luminance's own relative standard error from above whatever the
//! correlation between channels. A block's mean has standard error `sqrt(Σ σ_p²) / N` over its
//! `N` pixels (pixels are independent); blocks at the right and bottom edges may be smaller.
//! Pixels and blocks of zero luminance (background, back faces) are left out.

use serde::Serialize;

use super::emitters::LUMINANCE;
use super::image::STDERR_LAYER;
use crate::render::Frame;

/// Relative standard errors of a frame with a [`STDERR_LAYER`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Noise {
    /// Pixels of nonzero luminance.
    pub pixels: usize,
    /// Mean over those pixels of the luminance's relative standard error.
    pub mean_pixel: f64,
    /// Side of the square blocks.
    pub block: u32,
    /// Blocks of nonzero luminance.
    pub blocks: usize,
    /// Median and largest relative standard error of a block's mean luminance.
    pub median_block: f64,
    pub worst_block: f64,
}

fn luminance(v: &[f32; 3]) -> f64 {
    (0..3).map(|c| LUMINANCE[c] * f64::from(v[c])).sum()
}

/// The noise of `frame` in blocks of `block × block` pixels (NaN where nothing is lit or the
/// frame has no stderr layer).
pub fn noise(frame: &Frame, block: u32) -> Noise {
    let block = block.max(1);
    let (Some(value), Some(stderr)) = (frame.layers.first(), frame.layer(STDERR_LAYER)) else {
        return Noise {
            mean_pixel: f64::NAN,
            median_block: f64::NAN,
            worst_block: f64::NAN,
            block,
            ..Noise::default()
        };
    };
    let value = &value.1;
    let (w, h) = (frame.width as usize, frame.height as usize);
    let (bw, bh) = (w.div_ceil(block as usize), h.div_ceil(block as usize));
    let mut sums = vec![(0.0f64, 0.0f64, 0usize); bw * bh];
    let (mut pixels, mut rel_sum) = (0usize, 0.0f64);
    for (k, (v, s)) in value.iter().zip(stderr).enumerate() {
        let (lv, ls) = (luminance(v), luminance(s));
        let b = &mut sums[(k / w) / block as usize * bw + (k % w) / block as usize];
        b.0 += lv;
        b.1 += ls * ls;
        b.2 += 1;
        if lv > 0.0 && ls.is_finite() {
            pixels += 1;
            rel_sum += ls / lv;
        }
    }
    let mut rel: Vec<f64> = sums
        .iter()
        .filter(|(v, _, _)| *v > 0.0)
        .map(|(v, s2, n)| s2.sqrt() / *n as f64 / (v / *n as f64))
        .collect();
    rel.sort_by(f64::total_cmp);
    Noise {
        pixels,
        mean_pixel: if pixels > 0 {
            rel_sum / pixels as f64
        } else {
            f64::NAN
        },
        block,
        blocks: rel.len(),
        median_block: rel.get(rel.len() / 2).copied().unwrap_or(f64::NAN),
        worst_block: rel.last().copied().unwrap_or(f64::NAN),
    }
}
