//! The full final gather's indirect light: one bounce of the solution gathered at a shading
//! point by cosine-weighted rays.
//!
//! At a point `x` with normal `n`, `N` cosine-weighted directions (Owen-scrambled Sobol points
//! keyed by seed, pixel, camera sample; Malley's method) are traced to their first hit. A ray
//! that meets the front of patch `q` brings `R_q = B_q − E_q`, the solution's reflected
//! radiosity there (its emission is the direct light's, [`super::direct`]); misses and back
//! faces bring nothing. With density `cos θ / π` the irradiance `H(x) = ∫ L cos θ dω` is
//! `π · mean(R_q / π) = mean(R_q)`, so the estimate of `H/π` is `mean(R_q) / π`, unbiased
//! given the solution. Its sampling variance is the sample variance of the rays over `N`
//! (an upper estimate for stratified points). The solution's own error enters in two
//! parts, both the same for every pixel that sees `q` (so they go to the pixel's shared
//! bar): its expected error `t_q`, signed, as `mean(t_q) / π` (errors of opposite sign on
//! the patches a point sees cancel in its gather, as they do in the true error), and its
//! noise `ν_q`, independent between patches, as the variance `Σ ν_q² / (N π)²`.

use glam::Vec3;

use crate::raytrace::Tracer;
use crate::sampling::{sobol2, stream_seed, MAX_STREAM_SAMPLES};
use crate::scene::Scene;

/// Fewest and most gather rays per camera sample.
pub const MIN_BOUNCE_RAYS: u32 = 2;
pub const MAX_BOUNCE_RAYS: u32 = 4096;

/// The fourth key of a gather's stream: apart from the direct light's emitter indices.
const STREAM_KEY: u64 = u64::MAX;

/// One bounce of a solution, ready to be gathered at any point.
pub(crate) struct IndirectLight<'a> {
    /// Per patch of the scene traced: its reflected radiosity `B − E`.
    reflected: &'a [[f64; 3]],
    /// Per patch: the error of `reflected` (empty: no bar), its expected part, signed
    /// (smooth, shared by neighbours), and its sampling part (independent between patches).
    trend: &'a [[f64; 3]],
    noise: &'a [[f64; 3]],
    /// The noise of `trend` as a multiple of `noise` (0: the trend is noiseless).
    trend_noise: f64,
    rays: u32,
    seed: u64,
}

/// What one gather at a point brings, per channel, all divided by π (radiance per unit
/// reflectance).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Bounce {
    /// `mean(R_q) / π`.
    pub value: [f64; 3],
    /// The sampling variance of `value`.
    pub variance: [f64; 3],
    /// `mean(t_q) / π`: the solution's expected error seen through the bounce, signed.
    pub trend: [f64; 3],
    /// `Σ ν_q² / (N π)²`: the variance the solution's noise brings through the bounce
    /// (`trend` holds it too, times [`IndirectLight::trend_noise`] squared).
    pub solution_variance: [f64; 3],
}

impl<'a> IndirectLight<'a> {
    /// The bounce of `reflected` (per patch, `B − E`) with errors `(trend, noise)` (per
    /// patch, or empty), `rays` gather rays per point (clamped to
    /// `MIN_BOUNCE_RAYS..=MAX_BOUNCE_RAYS`).
    pub fn new(
        reflected: &'a [[f64; 3]],
        (trend, noise): (&'a [[f64; 3]], &'a [[f64; 3]]),
        rays: u32,
        seed: u64,
    ) -> IndirectLight<'a> {
        IndirectLight {
            reflected,
            trend,
            noise,
            trend_noise: 0.0,
            rays: rays
                .clamp(MIN_BOUNCE_RAYS, MAX_BOUNCE_RAYS)
                .min(MAX_STREAM_SAMPLES),
            seed,
        }
    }

    /// The same bounce, its trend's noise being `k` times `noise` (a trend `c d` made from
    /// a correction `d` whose noise is `noise`).
    pub fn with_trend_noise(self, k: f64) -> IndirectLight<'a> {
        IndirectLight {
            trend_noise: k,
            ..self
        }
    }

    /// The noise of the trend as a multiple of the noise (0 unless set by
    /// [`IndirectLight::with_trend_noise`]).
    pub fn trend_noise(&self) -> f64 {
        self.trend_noise
    }

    /// The bounce at `x` (front normal `n`) of `scene` (traced by `tracer`), for the stream
    /// keyed by `(a, b)` (a pixel and camera sample, or a leaf and point).
    pub fn at(
        &self,
        scene: &Scene,
        tracer: &Tracer,
        x: Vec3,
        n: Vec3,
        (a, b): (u64, u64),
    ) -> Bounce {
        let seed = stream_seed(self.seed, a, b, STREAM_KEY);
        let origin = x + n * tracer.offset(x);
        let (mut sum, mut sum2, mut sys) = ([0.0f64; 3], [0.0f64; 3], [0.0f64; 3]);
        let mut independent = [0.0f64; 3];
        for k in 0..self.rays {
            let d = cosine_direction(n, sobol2(k, 0, seed));
            let Some(q) = self.front_hit(scene, tracer, origin, d) else {
                continue;
            };
            let r = self.reflected.get(q).copied().unwrap_or_default();
            let s = self.trend.get(q).copied().unwrap_or_default();
            let v = self.noise.get(q).copied().unwrap_or_default();
            for c in 0..3 {
                sum[c] += r[c];
                sum2[c] += r[c] * r[c];
                sys[c] += s[c];
                independent[c] += v[c] * v[c];
            }
        }
        let m = f64::from(self.rays);
        let pi = std::f64::consts::PI;
        let mut out = Bounce::default();
        for c in 0..3 {
            let mean = sum[c] / m;
            let var = ((sum2[c] / m - mean * mean) * m / (m - 1.0)).max(0.0);
            out.value[c] = mean / pi;
            out.variance[c] = var / m / (pi * pi);
            out.trend[c] = sys[c] / m / pi;
            out.solution_variance[c] = independent[c] / (m * m * pi * pi);
        }
        out
    }

    /// The patch whose front the ray `origin + t·d` meets first, if any.
    fn front_hit(&self, scene: &Scene, tracer: &Tracer, origin: Vec3, d: Vec3) -> Option<usize> {
        let hit = tracer.first_hit(scene, origin, d)?;
        let patch = scene.patches.get(hit.patch as usize)?;
        (d.dot(patch.normal) < 0.0).then_some(hit.patch as usize)
    }
}

/// A unit direction about unit `n` with density `cos θ / π`, from `u ∈ [0,1)²` (Malley's
/// method: a uniform point on the disk lifted to the hemisphere).
fn cosine_direction(n: Vec3, u: [f32; 2]) -> Vec3 {
    let (t, b) = n.any_orthonormal_pair();
    let r = u[0].sqrt();
    let (s, c) = libm::sincosf(std::f32::consts::TAU * u[1]);
    let cos_theta = (1.0 - u[0]).max(0.0).sqrt();
    (t * (r * c) + b * (r * s) + n * cos_theta).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Malley's directions have mean cosine 2/3 (the cosine density's) and stay above the face.
    #[test]
    fn directions_are_cosine_distributed_about_the_normal() {
        let n = Vec3::new(0.2, 0.9, -0.4).normalize();
        let m = 4096;
        let mut sum = 0.0f64;
        for k in 0..m {
            let d = cosine_direction(n, sobol2(k, 0, 12345));
            assert!(d.dot(n) >= -1e-6, "below the face");
            sum += f64::from(d.dot(n));
        }
        let mean = sum / f64::from(m);
        assert!((mean - 2.0 / 3.0).abs() < 2e-3, "mean cosine {mean}");
    }
}
