//! The statistics of a bake against a reference: per pixel and per block, in standard errors.

use serde::Serialize;

use super::read::Image;
use super::{VerifyError, VerifyOptions};

/// Rec. 709 luminance weights.
const LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];

fn luminance(v: [f64; 3]) -> f64 {
    (0..3).map(|c| LUMINANCE[c] * v[c]).sum()
}

/// One block of pixels (smaller at the right and bottom edges).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Block {
    /// Block column and row.
    pub bx: u32,
    pub by: u32,
    /// Its first pixel and its size.
    pub x0: u32,
    pub y0: u32,
    pub width: u32,
    pub height: u32,
    /// Pixels compared in it (both images finite).
    pub pixels: usize,
    /// Mean radiance of the reference and the bake per channel.
    pub reference: [f64; 3],
    pub bake: [f64; 3],
    /// Combined standard error of the difference of the means, per channel.
    pub sigma: [f64; 3],
    /// `(bake − reference) / σ` per channel (NaN where not judged).
    pub z: [f64; 3],
    /// `|Y_bake / Y_ref − 1|` of the luminance (NaN where the reference is black).
    pub relative_error: f64,
}

/// The comparison of a bake with a reference.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verification {
    pub width: u32,
    pub height: u32,
    pub options_block: u32,
    pub k: f64,
    /// Pixels compared (finite in both images).
    pub pixels: usize,
    /// `Σ Y_bake / Σ Y_ref` over the pixels compared.
    pub ratio: f64,
    /// Pixel channels judged, and the fraction of them within `k σ`; RMS of their `z`.
    pub pixel_values: usize,
    pub pixel_within: f64,
    pub pixel_rms_z: f64,
    /// Median and largest block relative error (over blocks with a lit reference).
    pub median_block_error: f64,
    pub worst_block_error: f64,
    /// Block channels judged, and the fraction of them within `k σ`; RMS of their `z`.
    pub block_values: usize,
    pub block_within: f64,
    pub block_rms_z: f64,
    /// Whether the bake brought its own error bars (combined in quadrature).
    pub bake_has_stderr: bool,
    pub blocks: Vec<Block>,
}

/// `z` of a difference `d` with standard error `sigma`: NaN when there is nothing to judge
/// (`σ = 0`, no difference), infinite for a difference without any error bar.
fn z_score(d: f64, sigma: f64) -> f64 {
    if sigma > 0.0 {
        d / sigma
    } else if d == 0.0 {
        f64::NAN
    } else {
        d.signum() * f64::INFINITY
    }
}

/// Running count, count within `k`, and sum of `z²` of the judged values.
#[derive(Default)]
struct Tally {
    n: usize,
    within: usize,
    z2: f64,
}

impl Tally {
    fn add(&mut self, z: f64, k: f64) {
        if z.is_nan() {
            return;
        }
        self.n += 1;
        self.within += usize::from(z.abs() <= k);
        self.z2 += z * z;
    }
    fn fraction(&self) -> f64 {
        self.within as f64 / self.n as f64
    }
    fn rms(&self) -> f64 {
        (self.z2 / self.n as f64).sqrt()
    }
}

/// Compares `bake` with `reference`, which must have the same size and a stderr layer.
///
/// # Errors
/// Different sizes (naming both files), a reference without error bars, a block size of 0 or
/// a `k` that is not positive.
pub fn compare(
    bake: &Image,
    reference: &Image,
    opts: &VerifyOptions,
) -> Result<Verification, VerifyError> {
    if (bake.width, bake.height) != (reference.width, reference.height) {
        return Err(VerifyError::Size {
            bake: bake.path.clone(),
            bake_size: (bake.width, bake.height),
            reference: reference.path.clone(),
            reference_size: (reference.width, reference.height),
        });
    }
    if opts.block == 0 || !(opts.k > 0.0 && opts.k.is_finite()) {
        return Err(VerifyError::Block {
            block: opts.block,
            k: opts.k,
        });
    }
    let ref_err = reference
        .stderr
        .as_deref()
        .ok_or_else(|| VerifyError::NoReferenceError(reference.path.clone()))?;
    let n = bake.width as usize * bake.height as usize;
    let zero = vec![[0.0f32; 3]; n];
    let bake_err = bake.stderr.as_deref().unwrap_or(&zero);
    let layers = [
        (bake, &bake.value[..]),
        (reference, &reference.value[..]),
        (bake, bake_err),
        (reference, ref_err),
    ];
    for (image, layer) in layers {
        if layer.len() != n {
            return Err(VerifyError::Setting(format!(
                "{}: a layer has {} pixels, expected {n}",
                image.path.display(),
                layer.len()
            )));
        }
    }
    let (w, bs) = (bake.width as usize, opts.block as usize);
    let (bw, bh) = (w.div_ceil(bs), (bake.height as usize).div_ceil(bs));
    // Per block: sums of reference, bake and variance per channel, and the pixel count.
    let mut sums = vec![([0.0f64; 3], [0.0f64; 3], [0.0f64; 3], 0usize); bw * bh];
    let mut pixel = Tally::default();
    let (mut pixels, mut sum_bake, mut sum_ref) = (0usize, 0.0f64, 0.0f64);
    for k in 0..n {
        let (r, b) = (reference.value[k], bake.value[k]);
        let (sr, sb) = (ref_err[k], bake_err[k]);
        let finite = r.iter().chain(&b).all(|v| v.is_finite());
        if !finite {
            continue;
        }
        pixels += 1;
        let (r, b) = (r.map(f64::from), b.map(f64::from));
        sum_ref += luminance(r);
        sum_bake += luminance(b);
        let s = &mut sums[(k / w) / bs * bw + (k % w) / bs];
        for c in 0..3 {
            let var = f64::from(sr[c]).powi(2) + f64::from(sb[c]).powi(2);
            let var = if var.is_finite() { var } else { f64::INFINITY };
            pixel.add(z_score(b[c] - r[c], var.sqrt()), opts.k);
            s.0[c] += r[c];
            s.1[c] += b[c];
            s.2[c] += var;
        }
        s.3 += 1;
    }
    let mut block = Tally::default();
    let mut blocks = Vec::with_capacity(bw * bh);
    for (i, (sr, sb, var, count)) in sums.into_iter().enumerate() {
        let (bx, by) = ((i % bw) as u32, (i / bw) as u32);
        let (x0, y0) = (bx * opts.block, by * opts.block);
        let m = count.max(1) as f64;
        let ref_mean = sr.map(|v| v / m);
        let bake_mean = sb.map(|v| v / m);
        let sigma = var.map(|v| v.sqrt() / m);
        let z: [f64; 3] = std::array::from_fn(|c| {
            if count == 0 {
                f64::NAN
            } else {
                z_score(bake_mean[c] - ref_mean[c], sigma[c])
            }
        });
        z.iter().for_each(|&v| block.add(v, opts.k));
        let yr = luminance(ref_mean);
        blocks.push(Block {
            bx,
            by,
            x0,
            y0,
            width: opts.block.min(reference.width - x0),
            height: opts.block.min(reference.height - y0),
            pixels: count,
            reference: ref_mean,
            bake: bake_mean,
            sigma,
            z,
            relative_error: if yr > 0.0 {
                (luminance(bake_mean) / yr - 1.0).abs()
            } else {
                f64::NAN
            },
        });
    }
    let mut errors: Vec<f64> = blocks
        .iter()
        .map(|b| b.relative_error)
        .filter(|e| !e.is_nan())
        .collect();
    errors.sort_by(f64::total_cmp);
    Ok(Verification {
        width: reference.width,
        height: reference.height,
        options_block: opts.block,
        k: opts.k,
        pixels,
        ratio: sum_bake / sum_ref,
        pixel_values: pixel.n,
        pixel_within: pixel.fraction(),
        pixel_rms_z: pixel.rms(),
        median_block_error: errors.get(errors.len() / 2).copied().unwrap_or(f64::NAN),
        worst_block_error: errors.last().copied().unwrap_or(f64::NAN),
        block_values: block.n,
        block_within: block.fraction(),
        block_rms_z: block.rms(),
        bake_has_stderr: bake.stderr.is_some(),
        blocks,
    })
}
