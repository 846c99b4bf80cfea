//! Area-to-area Monte Carlo form factors with Embree occlusion rays (DESIGN.md §3, item 1).
//!
//! For a pair (i, j) the estimator averages `A_j cos θ_i cos θ_j V(x, y) / (π r²)` over point
//! pairs `x ∈ A_i`, `y ∈ A_j` taken from a 4-D Owen-scrambled Sobol sequence (stratified and
//! low-discrepancy on both patches at once). The `N` pairs are split into `R` independently
//! scrambled replicates (randomised quasi-Monte Carlo): the estimate is the mean of the
//! replicate means and its standard error is their spread, `sd / √R`. That error bar is
//! honest for the low-discrepancy points, which the i.i.d. formula is not.
//!
//! Trap (DESIGN.md §3): for patches that touch along an edge and are not coplanar, the
//! kernel's second moment diverges near the edge; the estimate converges slowly and its error
//! bar understates the error.

use glam::Vec3;

use super::{Estimate, Estimator};
use crate::raytrace::Tracer;
use crate::sampling::{sobol4, stream_seed, PolygonSampler, MAX_STREAM_SAMPLES};
use crate::scene::Scene;

/// The area-to-area estimator over one scene.
pub struct AreaSampling<'a> {
    scene: &'a Scene,
    tracer: &'a Tracer,
    samplers: Vec<PolygonSampler>,
    replicates: u32,
    per_replicate: u32,
    seed: u64,
}

/// Most replicates per pair: enough for a stable spread, few enough to keep each replicate's
/// low-discrepancy set large.
pub const REPLICATES: u32 = 16;

impl<'a> AreaSampling<'a> {
    /// An estimator casting about `samples` point pairs per patch pair.
    ///
    /// The pairs are split into `min(16, samples)` replicates of `⌈samples / R⌉` points
    /// each (at most 2¹⁶), so the count actually used is [`AreaSampling::samples_per_pair`].
    pub fn new(scene: &'a Scene, tracer: &'a Tracer, samples: u32, seed: u64) -> Self {
        let samples = samples.max(1);
        let replicates = REPLICATES.min(samples);
        let per_replicate = samples.div_ceil(replicates).min(MAX_STREAM_SAMPLES);
        AreaSampling {
            scene,
            tracer,
            samplers: scene
                .patches
                .iter()
                .map(|p| PolygonSampler::new(&p.vertices))
                .collect(),
            replicates,
            per_replicate,
            seed,
        }
    }

    /// Point pairs per patch pair actually used.
    pub fn samples_per_pair(&self) -> u32 {
        self.replicates * self.per_replicate
    }

    /// Mean of the kernel over one replicate's points; also returns the rays cast.
    fn replicate(&self, i: usize, j: usize, r: u32) -> (f64, u64) {
        let (pi, pj) = (&self.scene.patches[i], &self.scene.patches[j]);
        let (si, sj) = (&self.samplers[i], &self.samplers[j]);
        let seed = stream_seed(self.seed, i as u64, j as u64, r as u64);
        let mut sum = 0.0f64;
        let mut rays = 0u64;
        for k in 0..self.per_replicate {
            let u = sobol4(k, seed);
            let x = si.sample([u[0], u[1]]);
            let y = sj.sample([u[2], u[3]]);
            if let Some(g) = kernel(x, pi.normal, y, pj.normal) {
                rays += 1;
                if !self.tracer.occluded(x, pi.normal, y, pj.normal) {
                    sum += g;
                }
            }
        }
        (pj.area * sum / self.per_replicate as f64, rays)
    }
}

/// `cos θ_x cos θ_y / (π r²)` for points facing each other, `None` otherwise.
#[inline]
pub(crate) fn kernel(x: Vec3, nx: Vec3, y: Vec3, ny: Vec3) -> Option<f64> {
    let d = (y - x).as_dvec3();
    let r2 = d.length_squared();
    let cx = d.dot(nx.as_dvec3());
    let cy = -d.dot(ny.as_dvec3());
    (cx > 0.0 && cy > 0.0 && r2 > 0.0).then(|| cx * cy / (std::f64::consts::PI * r2 * r2))
}

impl Estimator for AreaSampling<'_> {
    fn name(&self) -> &'static str {
        "area"
    }

    fn estimate(&self, i: usize, j: usize) -> Estimate {
        let mut means = [0.0f64; REPLICATES as usize];
        let mut rays = 0;
        for r in 0..self.replicates {
            let (m, n) = self.replicate(i, j, r);
            means[r as usize] = m;
            rays += n;
        }
        let means = &means[..self.replicates as usize];
        let (value, stderr) = mean_and_stderr(means);
        Estimate {
            value,
            stderr,
            rays,
        }
    }
}

/// Mean of independent replicate estimates and the standard error of that mean
/// (NaN for a single replicate).
pub(crate) fn mean_and_stderr(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (mean, f64::NAN);
    }
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}
