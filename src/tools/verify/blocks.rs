//! The statistics of a bake against a reference: per pixel and per block, in standard errors.

use serde::Serialize;

use super::read::Image;
use super::{VerifyError, VerifyOptions};

/// Rec. 709 luminance weights.
const LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];

pub(super) fn luminance(v: [f64; 3]) -> f64 {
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
    /// The combined error bar of that ratio, `Σ_c w_c σ_c / Y_ref` (channels taken as fully
    /// correlated; NaN where the reference is black).
    pub relative_sigma: f64,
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
    /// Median block relative error bar (`relative_sigma`), to set beside the median error.
    pub median_block_sigma: f64,
    /// Block channels judged, and the fraction of them within `k σ`; RMS of their `z`.
    pub block_values: usize,
    pub block_within: f64,
    pub block_rms_z: f64,
    /// Whether the bake brought its own error bars.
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

/// Per block and channel: sums of the reference, the bake, the independent variances and the
/// shared error bars, and the pixel count.
#[derive(Clone, Copy, Default)]
struct BlockSums {
    reference: [f64; 3],
    bake: [f64; 3],
    independent: [f64; 3],
    shared: [f64; 3],
    count: usize,
}

/// A non-finite error bar (overflowed, or NaN) as an infinite one: nothing is judged by it.
fn finite_or_inf(bar: f64) -> f64 {
    match bar.is_finite() {
        true => bar.abs(),
        false => f64::INFINITY,
    }
}

/// The part of an error bar `total` that is not its independent part `noise`:
/// `sqrt(total² − noise²)`.
fn shared_part(total: f64, noise: f64) -> f64 {
    match total.is_finite() {
        true => (total * total - noise * noise).max(0.0).sqrt(),
        false => f64::INFINITY,
    }
}

/// Refuses a bake and a reference of different sizes, naming both.
pub(super) fn same_size(bake: &Image, reference: &Image) -> Result<(), VerifyError> {
    match (bake.width, bake.height) == (reference.width, reference.height) {
        true => Ok(()),
        false => Err(VerifyError::Size {
            bake: bake.path.clone(),
            bake_size: (bake.width, bake.height),
            reference: reference.path.clone(),
            reference_size: (reference.width, reference.height),
        }),
    }
}

/// The median of the values that are not NaN (NaN if none is).
fn median(values: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.filter(|e| !e.is_nan()).collect();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Compares `bake` with `reference`, which must have the same size and a stderr layer.
///
/// Per pixel the two error bars add in quadrature. Per block the independent parts
/// ([`Image::noise`]) add in quadrature over the pixels, and the shared parts add linearly
/// (fully correlated, the safe assumption for an error that a patch or leaf shows in all its
/// pixels): `σ_block = sqrt(Σ n_p² + (Σ s_p)²) / N` with `s_p = sqrt(σ_p² − n_p²)`.
///
/// # Errors
/// Different sizes (naming both files), a reference without error bars, a block size of 0 or
/// a `k` that is not positive.
pub fn compare(
    bake: &Image,
    reference: &Image,
    opts: &VerifyOptions,
) -> Result<Verification, VerifyError> {
    same_size(bake, reference)?;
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
    let bake_noise = bake.noise.as_deref().unwrap_or(&zero);
    let ref_noise = reference.noise.as_deref().unwrap_or(&zero);
    let layers = [
        (bake, &bake.value[..]),
        (reference, &reference.value[..]),
        (bake, bake_err),
        (reference, ref_err),
        (bake, bake_noise),
        (reference, ref_noise),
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
    let mut sums = vec![BlockSums::default(); bw * bh];
    let mut pixel = Tally::default();
    let (mut pixels, mut sum_bake, mut sum_ref) = (0usize, 0.0f64, 0.0f64);
    for k in 0..n {
        let (r, b) = (reference.value[k], bake.value[k]);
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
            let bar = |layer: &[[f32; 3]]| finite_or_inf(f64::from(layer[k][c]));
            let (sr, sb) = (bar(ref_err), bar(bake_err));
            let (nr, nb) = (bar(ref_noise).min(sr), bar(bake_noise).min(sb));
            pixel.add(z_score(b[c] - r[c], (sr * sr + sb * sb).sqrt()), opts.k);
            s.reference[c] += r[c];
            s.bake[c] += b[c];
            s.independent[c] += nr * nr + nb * nb;
            s.shared[c] += shared_part(sr, nr) + shared_part(sb, nb);
        }
        s.count += 1;
    }
    let mut block = Tally::default();
    let mut blocks = Vec::with_capacity(bw * bh);
    for (i, sums) in sums.into_iter().enumerate() {
        let (bx, by) = ((i % bw) as u32, (i / bw) as u32);
        let (x0, y0) = (bx * opts.block, by * opts.block);
        let count = sums.count;
        let m = count.max(1) as f64;
        let ref_mean = sums.reference.map(|v| v / m);
        let bake_mean = sums.bake.map(|v| v / m);
        let sigma: [f64; 3] = std::array::from_fn(|c| {
            (sums.independent[c] + sums.shared[c] * sums.shared[c]).sqrt() / m
        });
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
            relative_sigma: if yr > 0.0 {
                luminance(sigma) / yr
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
    let median_block_sigma = median(blocks.iter().map(|b| b.relative_sigma));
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
        median_block_sigma,
        block_values: block.n,
        block_within: block.fraction(),
        block_rms_z: block.rms(),
        bake_has_stderr: bake.stderr.is_some(),
        blocks,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `side × side` image of one value, with the given error-bar layers.
    fn flat(side: u32, value: f32, stderr: f32, noise: Option<f32>) -> Image {
        let n = (side * side) as usize;
        Image {
            path: "flat.exr".into(),
            width: side,
            height: side,
            value: vec![[value; 3]; n],
            stderr: Some(vec![[stderr; 3]; n]),
            noise: noise.map(|v| vec![[v; 3]; n]),
        }
    }

    fn block_z(bake: &Image, reference: &Image) -> f64 {
        let opts = VerifyOptions { block: 32, k: 3.0 };
        let v = compare(bake, reference, &opts).expect("same size");
        assert_eq!(v.blocks.len(), 1);
        v.blocks[0].z[0]
    }

    #[test]
    fn a_shared_error_bar_is_not_divided_by_the_pixel_count() {
        // A reference of 1.0 known to 0.1 per pixel (noise): its 32×32 block mean to 0.1/32.
        let reference = flat(32, 1.0, 0.1, Some(0.1));
        // A bake 2 % bright everywhere that says so with a 2 % bar it shares over its pixels.
        let bake = flat(32, 1.02, 0.02, None);
        let sigma = (0.02f64.powi(2) + (0.1f64 / 32.0).powi(2)).sqrt();
        let expected = (1.02f32 as f64 - 1.0) / sigma;
        assert!((block_z(&bake, &reference) - expected).abs() < 1e-6);
        // Pixel noise of the same size would shrink to 0.02/32 per block: 30 σ away.
        let noisy = flat(32, 1.02, 0.02, Some(0.02));
        assert!(block_z(&noisy, &reference) > 5.0);
        // A noise layer larger than the whole bar counts as the whole bar, no more.
        let over = flat(32, 1.02, 0.02, Some(0.5));
        assert_eq!(block_z(&over, &reference), block_z(&noisy, &reference));
    }

    #[test]
    fn a_path_traced_reference_compared_with_itself_is_independent_noise() {
        let a = flat(32, 1.0, 0.1, Some(0.1));
        let b = flat(32, 1.0 + 0.1 / 32.0, 0.1, Some(0.1));
        // Two independent 1/32-sized noises per block: z = (0.1/32) / (√2 · 0.1/32).
        let z = block_z(&b, &a);
        assert!((z - 1.0 / 2f64.sqrt()).abs() < 1e-3, "{z}");
    }
}
