//! Area-to-area Monte Carlo form factors with Embree occlusion rays (ARCHITECTURE.md §3, item 1).
//!
//! For a pair (i, j) the estimator averages `A_j cos θ_i cos θ_j V(x, y) / (π r²)` over point
//! pairs `x ∈ A_i`, `y ∈ A_j` taken from a 4-D Owen-scrambled Sobol sequence (stratified and
//! low-discrepancy on both patches at once). The `N` pairs are split into `R` independently
//! scrambled replicates (randomised quasi-Monte Carlo): the estimate is the mean of the
//! replicate means and its standard error is their spread, `t · sd / √R`, with the Student-t
//! factor of the other estimators ([`T_FACTOR`], for 16 replicates) so that ±3 bars are the
//! 99.73 % interval (with the plain `sd / √R`, 1.0 % of the entries of the calibration tests
//! fell beyond 3 bars at 256 samples). That error bar is honest for the low-discrepancy
//! points, which the i.i.d. formula is not. Below 16 samples there are fewer replicates and
//! the plain `sd / √R` is reported.
//!
//! Trap (ARCHITECTURE.md §3): for patches that touch along an edge and are not coplanar, the
//! kernel's second moment diverges near the edge; the estimate converges slowly and its error
//! bar understates the error.
//!
//! Each patch's halves of the points are computed once per pass ([`PointSets`]), so the
//! per-ray work is a subtraction, the kernel and the write into the packet.

use glam::Vec3;

use crate::formfactor::adaptive::REPLICATES;
use crate::formfactor::point_sets::{PointSets, Role, SurfacePoint, CACHE_BYTES};
use crate::formfactor::{Estimate, Estimator};
use crate::matrix::T_FACTOR;
use crate::raytrace::{Segment, Tracer, VisibilityBatch};
use crate::sampling::MAX_STREAM_SAMPLES;
use crate::scene::Scene;

/// The area-to-area estimator over one scene.
pub struct AreaSampling<'a> {
    scene: &'a Scene,
    tracer: &'a Tracer,
    points: PointSets<'a>,
    replicates: u32,
    per_replicate: u32,
}

impl<'a> AreaSampling<'a> {
    /// An estimator casting about `samples` point pairs per patch pair.
    ///
    /// The pairs are split into `min(16, samples)` replicates of `⌈samples / R⌉` points
    /// each (at most 2¹⁶), so the count actually used is [`AreaSampling::samples_per_pair`].
    pub fn new(scene: &'a Scene, tracer: &'a Tracer, samples: u32, seed: u64) -> Self {
        Self::with_cache_limit(scene, tracer, samples, seed, CACHE_BYTES)
    }

    /// [`AreaSampling::new`] with the precomputed point sets limited to `cache_bytes`
    /// (beyond it each pair makes its points itself: slower, same results).
    pub fn with_cache_limit(
        scene: &'a Scene,
        tracer: &'a Tracer,
        samples: u32,
        seed: u64,
        cache_bytes: usize,
    ) -> Self {
        let samples = samples.max(1);
        let replicates = REPLICATES.min(samples);
        let per_replicate = samples.div_ceil(replicates).min(MAX_STREAM_SAMPLES);
        AreaSampling {
            scene,
            tracer,
            points: PointSets::new(scene, tracer, replicates, per_replicate, seed, cache_bytes),
            replicates,
            per_replicate,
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

    /// Whether every patch's points were precomputed (see [`PointSets`]).
    pub fn points_cached(&self) -> bool {
        self.points.is_cached()
    }

    /// Calls `cast(replicate, origin, dir, kernel)` for every point pair of (i, j) whose
    /// points face each other, in order: the occlusion segment `origin + t·dir`, `0 < t < 1`,
    /// with both ends pushed off their surfaces as [`Tracer::segment`] does, and the kernel
    /// `cos θ_x cos θ_y / r²` (the `1/π` is applied to the sums). Public for `bench`, which
    /// times this loop on its own.
    #[inline(always)]
    pub fn for_each_ray(&self, i: usize, j: usize, mut cast: impl FnMut(usize, Vec3, Vec3, f64)) {
        let (ni, nj) = (self.scene.patches[i].normal, self.scene.patches[j].normal);
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        let xs = self.points.get(i, Role::Source, &mut xs);
        let ys = self.points.get(j, Role::Target, &mut ys);
        let m = self.per_replicate as usize;
        for (r, (xr, yr)) in xs.chunks_exact(m).zip(ys.chunks_exact(m)).enumerate() {
            // A few lanes computed first, without a branch between them, then the facing ones
            // cast in order: the same rays in the same order as one at a time, in a shorter
            // chain per ray (docs/performance.md).
            let (xb, yb) = (xr.chunks_exact(LANES), yr.chunks_exact(LANES));
            let (xt, yt) = (xb.remainder(), yb.remainder());
            for (xb, yb) in xb.zip(yb) {
                let mut lanes = [Lane::default(); LANES];
                for ((lane, x), y) in lanes.iter_mut().zip(xb).zip(yb) {
                    *lane = Lane::new(x, y, ni, nj);
                }
                for lane in &lanes {
                    if lane.faces {
                        cast(r, lane.origin, lane.dir, lane.kernel);
                    }
                }
            }
            for (x, y) in xt.iter().zip(yt) {
                let lane = Lane::new(x, y, ni, nj);
                if lane.faces {
                    cast(r, lane.origin, lane.dir, lane.kernel);
                }
            }
        }
    }

    /// Kernel sums per replicate (before the `A_j / (π M)` factor) and the rays cast, tracing
    /// the pair's rays in packets of 16.
    fn replicate_sums(&self, i: usize, j: usize, sums: &mut [f64]) -> u64 {
        let mut batch = VisibilityBatch::new(self.tracer);
        self.for_each_ray(i, j, |r, o, dir, g| {
            batch.push_ray(o, dir, 0.0, 1.0, g, r, sums)
        });
        batch.finish(sums)
    }
}

impl Estimator for AreaSampling<'_> {
    fn name(&self) -> &'static str {
        "area"
    }

    fn estimate(&self, i: usize, j: usize) -> Estimate {
        let mut sums = [0.0f64; REPLICATES as usize];
        let sums = &mut sums[..self.replicates as usize];
        let rays = self.replicate_sums(i, j, sums);
        let scale = self.scene.patches[j].area / (std::f64::consts::PI * self.per_replicate as f64);
        for s in sums.iter_mut() {
            *s *= scale;
        }
        let (value, se) = mean_and_stderr(sums);
        let t = if sums.len() == REPLICATES as usize {
            T_FACTOR
        } else {
            1.0
        };
        Estimate {
            value,
            stderr: t * se,
            rays,
            replicates: Estimate::deviations(sums, value),
        }
    }

    fn segments(&self, i: usize, j: usize, out: &mut Vec<Segment>) -> bool {
        AreaSampling::segments(self, i, j, out);
        true
    }
}

/// Point pairs whose kernels are computed together in [`AreaSampling::for_each_ray`].
const LANES: usize = 8;

/// One point pair's ray: whether its points face each other, the segment, the kernel.
#[derive(Clone, Copy, Default)]
struct Lane {
    faces: bool,
    origin: Vec3,
    dir: Vec3,
    kernel: f64,
}

impl Lane {
    /// The ray between `x` on a patch of normal `ni` and `y` on one of normal `nj` (the
    /// segment and kernel are only meaningful when `faces`).
    #[inline(always)]
    fn new(x: &SurfacePoint, y: &SurfacePoint, ni: Vec3, nj: Vec3) -> Lane {
        let d = y.p - x.p;
        let cx = d.dot(ni);
        let cy = -d.dot(nj);
        let r2 = d.length_squared();
        let kernel = (cx as f64 * cy as f64) / (r2 as f64 * r2 as f64);
        let o = x.p + ni * lesser(x.offset, 0.25 * cx);
        let t = y.p + nj * lesser(y.offset, 0.25 * cy);
        Lane {
            faces: cx > 0.0 && cy > 0.0 && r2 > 0.0,
            origin: o,
            dir: t - o,
            kernel,
        }
    }
}

/// The lesser of two numbers neither of which is NaN (a point's offset and a quarter of a
/// positive height): what `f32::min` gives them, in one instruction instead of `min`'s
/// NaN handling.
#[inline(always)]
fn lesser(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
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
    /// the same order and from the same points, for benchmarking Embree on exactly those rays.
    pub fn segments(&self, i: usize, j: usize, out: &mut Vec<Segment>) {
        self.for_each_ray(i, j, |_, origin, dir, _| {
            out.push(Segment {
                origin,
                dir,
                tnear: 0.0,
                tfar: 1.0,
            })
        });
    }
}
