//! An independent reference for form factors and row sums: plain cosine-weighted rays from
//! uniform points of a patch, counted by the first patch they hit.
//!
//! `F_ij` is the probability that a ray leaving a uniform point of `i` in a cosine-weighted
//! direction first hits the front of `j`, so the hit fraction estimates it with the binomial
//! error `√(p(1 − p)/M)`, and the fraction hitting anything estimates the row sum. It shares
//! nothing with the engine's estimators but the Embree scene: its own random numbers
//! (SplitMix64), uniform points by triangle-fan area, no strata, no replicates, no kernel.

use glam::Vec3;
use radiosity::raytrace::Tracer;
use radiosity::scene::Scene;

/// SplitMix64: a stream of uniforms independent of the engine's Sobol and hash streams.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x5851_F42D_4C95_7F2D)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A uniform point of the convex polygon `v` (a fan triangle chosen by area).
fn point_on(v: &[Vec3], rng: &mut Rng) -> Vec3 {
    let tri = |k: usize| (v[0], v[k], v[k + 1]);
    let areas: Vec<f64> = (1..v.len() - 1)
        .map(|k| {
            let (a, b, c) = tri(k);
            (b - a).cross(c - a).length() as f64
        })
        .collect();
    let total: f64 = areas.iter().sum();
    let mut u = rng.uniform() * total;
    let mut k = 1;
    for (m, a) in areas.iter().enumerate() {
        k = m + 1;
        if u < *a {
            break;
        }
        u -= a;
    }
    let (a, b, c) = tri(k);
    let (mut s, mut t) = (rng.uniform() as f32, rng.uniform() as f32);
    if s + t > 1.0 {
        (s, t) = (1.0 - s, 1.0 - t);
    }
    a + (b - a) * s + (c - a) * t
}

/// A cosine-weighted direction about `n` (Malley: a uniform disc point lifted).
fn cosine_direction(n: Vec3, rng: &mut Rng) -> Vec3 {
    let (t, b) = n.any_orthonormal_pair();
    let r = rng.uniform().sqrt();
    let phi = 2.0 * std::f64::consts::PI * rng.uniform();
    let (x, y) = (r * phi.cos(), r * phi.sin());
    let z = (1.0 - r * r).max(0.0).sqrt();
    (t * x as f32 + b * y as f32 + n * z as f32).normalize()
}

/// Hits of `rays` cosine rays from patch `i`: per patch the number whose first hit is its
/// front, and the number that hit anything (front or back).
pub fn hits(scene: &Scene, tracer: &Tracer, i: usize, rays: u64, seed: u64) -> (Vec<u64>, u64) {
    let p = &scene.patches[i];
    let mut rng = Rng::new(seed.wrapping_mul(0x1000_0001).wrapping_add(i as u64));
    let mut per = vec![0u64; scene.patches.len()];
    let mut any = 0;
    for _ in 0..rays {
        let x = point_on(&p.vertices, &mut rng);
        let o = x + p.normal * tracer.offset(x);
        let d = cosine_direction(p.normal, &mut rng);
        if let Some(h) = tracer.first_hit(scene, o, d) {
            any += 1;
            let j = h.patch as usize;
            if j != i && d.dot(scene.patches[j].normal) < 0.0 {
                per[j] += 1;
            }
        }
    }
    (per, any)
}

/// A hit fraction and its binomial standard error (with no hit, the error of one hit: a
/// fraction of 0 is not known to be 0).
pub fn fraction(count: u64, rays: u64) -> (f64, f64) {
    let p = count as f64 / rays as f64;
    let q = p.max(1.0 / rays as f64);
    (p, (q * (1.0 - p) / rays as f64).sqrt())
}

/// The reference row sums of `rows`, `(row, value, standard error)`: the fraction of `rays`
/// cosine rays from each whose first hit is a patch's front (a back is never a form factor's
/// target). Rows in parallel, each with its own stream, so the result does not depend on the
/// thread count.
pub fn row_sums(
    scene: &Scene,
    tracer: &Tracer,
    rows: &[usize],
    rays: u64,
    seed: u64,
) -> Vec<(usize, f64, f64)> {
    use rayon::prelude::*;
    rows.par_iter()
        .map(|&i| {
            let (per, _) = hits(scene, tracer, i, rays, seed);
            let (r, rse) = fraction(per.iter().sum(), rays);
            (i, r, rse)
        })
        .collect()
}
