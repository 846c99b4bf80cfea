//! The image: every pixel's mean over its samples and the standard error of that mean.
//!
//! Sample `s` of pixel `p` takes its position in the pixel and every random number of its path
//! from its own stream (`stream`), so samples are independent and identically
//! distributed: the pixel value is their mean, and `sqrt(s² / n)` with `s²` the unbiased
//! sample variance (Welford's update, per channel) is the standard error of that mean. Rows
//! are rendered in parallel (rayon) and each pixel is a pure function of (seed, pixel), so the
//! image is bit-identical for any number of threads.

use glam::DVec3;
use rayon::prelude::*;

use super::integrator::Integrator;
use super::stream::Stream;
use crate::render::camera::Basis;
use crate::render::Frame;

/// Name of the layer holding the standard error of each pixel's mean.
pub const STDERR_LAYER: &str = "stderr";

/// One rendered row: means, standard errors and the rays cast.
struct Row {
    mean: Vec<[f32; 3]>,
    stderr: Vec<[f32; 3]>,
    rays: u64,
}

/// Renders `width × height` pixels of `spp ≥ 2` samples each: layer 0 (`rgb`) the means,
/// layer 1 ([`STDERR_LAYER`]) their standard errors. Returns the frame and the rays cast;
/// `row_done` is called once per finished row (from any thread).
pub(crate) fn render_rows(
    integrator: &Integrator,
    basis: &Basis,
    (width, height): (u32, u32),
    (spp, seed): (u32, u64),
    row_done: &(dyn Fn() + Sync),
) -> (Frame, u64) {
    let rows: Vec<Row> = (0..height)
        .into_par_iter()
        .map(|y| {
            let r = row(integrator, basis, width, y, spp, seed);
            row_done();
            r
        })
        .collect();
    let n = width as usize * height as usize;
    let (mut mean, mut stderr, mut rays) = (Vec::with_capacity(n), Vec::with_capacity(n), 0);
    for r in rows {
        mean.extend(r.mean);
        stderr.extend(r.stderr);
        rays += r.rays;
    }
    let frame = Frame {
        width,
        height,
        layers: vec![("rgb".into(), mean), (STDERR_LAYER.into(), stderr)],
        patch_id: vec![u32::MAX; n],
    };
    (frame, rays)
}

fn row(integrator: &Integrator, basis: &Basis, width: u32, y: u32, spp: u32, seed: u64) -> Row {
    let mut out = Row {
        mean: Vec::with_capacity(width as usize),
        stderr: Vec::with_capacity(width as usize),
        rays: 0,
    };
    for x in 0..width {
        let pixel = u64::from(y) * u64::from(width) + u64::from(x);
        // Welford: running mean and sum of squared deviations per channel.
        let (mut mean, mut m2) = (DVec3::ZERO, DVec3::ZERO);
        for s in 0..spp {
            let mut rng = Stream::new(seed, pixel, u64::from(s));
            let (px, py) = (x as f32 + rng.f32(), y as f32 + rng.f32());
            let (origin, dir) = basis.ray(px, py);
            let l = if dir.is_finite() {
                integrator.radiance(origin, dir, &mut rng, &mut out.rays)
            } else {
                DVec3::ZERO
            };
            let k = f64::from(s + 1);
            let delta = l - mean;
            mean += delta / k;
            m2 += delta * (l - mean);
        }
        let n = f64::from(spp.max(2));
        let se = (m2.max(DVec3::ZERO) / ((n - 1.0) * n)).map(f64::sqrt);
        out.mean.push(mean.as_vec3().to_array());
        out.stderr.push(se.as_vec3().to_array());
    }
    out
}
