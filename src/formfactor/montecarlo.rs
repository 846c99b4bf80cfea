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
use crate::raytrace::{Tracer, VisibilityBatch};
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

    /// The tracer the estimator casts its rays with.
    pub fn tracer(&self) -> &Tracer {
        self.tracer
    }

    /// Point pairs per patch pair actually used.
    pub fn samples_per_pair(&self) -> u32 {
        self.replicates * self.per_replicate
    }

    /// Kernel sums per replicate (before the `A_j / M` factor) and the rays cast, tracing
    /// the pair's rays in packets of 16.
    fn replicate_sums(&self, i: usize, j: usize, sums: &mut [f64]) -> u64 {
        let (pi, pj) = (&self.scene.patches[i], &self.scene.patches[j]);
        let (si, sj) = (&self.samplers[i], &self.samplers[j]);
        let mut batch = VisibilityBatch::new(self.tracer);
        for r in 0..self.replicates {
            let seed = stream_seed(self.seed, i as u64, j as u64, r as u64);
            for k in 0..self.per_replicate {
                let u = sobol4(k, seed);
                let x = si.sample([u[0], u[1]]);
                let y = sj.sample([u[2], u[3]]);
                if let Some(g) = kernel(x, pi.normal, y, pj.normal) {
                    batch.push(x, pi.normal, y, pj.normal, g, r as usize, sums);
                }
            }
        }
        batch.finish(sums)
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
        let mut sums = [0.0f64; REPLICATES as usize];
        let sums = &mut sums[..self.replicates as usize];
        let rays = self.replicate_sums(i, j, sums);
        let scale = self.scene.patches[j].area / self.per_replicate as f64;
        for s in sums.iter_mut() {
            *s *= scale;
        }
        let (value, stderr) = mean_and_stderr(sums);
        Estimate {
            value,
            stderr,
            rays,
        }
    }

    fn segments(&self, i: usize, j: usize, out: &mut Vec<crate::raytrace::Segment>) -> bool {
        AreaSampling::segments(self, i, j, out);
        true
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

impl AreaSampling<'_> {
    /// Appends the occlusion segments that [`Estimator::estimate`] casts for pair (i, j), in
    /// the same order and from the same seeds, for benchmarking Embree on exactly those rays.
    pub fn segments(&self, i: usize, j: usize, out: &mut Vec<crate::raytrace::Segment>) {
        let (pi, pj) = (&self.scene.patches[i], &self.scene.patches[j]);
        let (si, sj) = (&self.samplers[i], &self.samplers[j]);
        for r in 0..self.replicates {
            let seed = stream_seed(self.seed, i as u64, j as u64, r as u64);
            for k in 0..self.per_replicate {
                let u = sobol4(k, seed);
                let x = si.sample([u[0], u[1]]);
                let y = sj.sample([u[2], u[3]]);
                if kernel(x, pi.normal, y, pj.normal).is_some() {
                    out.push(self.tracer.segment(x, pi.normal, y, pj.normal));
                }
            }
        }
    }
}
