//! Solid-angle sampling: points on patch i, directions uniform in the solid angle of patch j.
//!
//! For `x` on `i` (stratified, the first two dimensions of a 4-D Owen-scrambled Sobol
//! stream), `j` is clipped to the hemisphere above `x` and split into a fan of spherical
//! triangles; the last two dimensions pick a triangle by its solid angle and a direction in
//! it (Arvo 1995, [`crate::sampling::spherical`]). With `Ω` the clipped polygon's solid angle,
//! `F_dx→j = (1/π) ∫_Ω cos θ_x V dω` is estimated by `(Ω/π) cos θ_x V(ω)`, at most 2: the
//! integrand is bounded, so the variance is finite even where `i` and `j` touch (the area
//! estimator's `1/r²` is gone into the change of variables `dω = cos θ_y dA / r²`). The
//! outer average over `x` then gives `F_ij = 1/A_i ∫ F_dx→j dA_x`. Visibility is one
//! occlusion ray from `x` to the point `y` where the direction meets `j`'s plane.

use glam::{DVec3, Vec3};

use crate::formfactor::adaptive::{replicated, SampleBudget};
use crate::formfactor::counters::CounterCells;
use crate::formfactor::{Counters, Estimate, Estimator};
use crate::geometry::{corners_f64, with_clipped};
use crate::raytrace::{Segment, Tracer};
use crate::sampling::spherical::{sample_spherical_triangle, solid_angle};
use crate::sampling::{sobol4, stream_seed, PolygonSampler};
use crate::scene::Scene;

/// Most fan triangles kept on the stack.
const MAX_TRIANGLES: usize = 32;

/// A clipped polygon seen from `x`: its fan of spherical triangles and their solid angles.
pub(crate) struct SphericalPolygon<'p> {
    pub x: DVec3,
    corners: &'p [DVec3],
    cdf: [f64; MAX_TRIANGLES],
    count: usize,
    /// Total solid angle.
    pub omega: f64,
}

impl<'p> SphericalPolygon<'p> {
    /// The fan from corner 0 (`None` for an empty or degenerate polygon).
    pub fn new(x: DVec3, corners: &'p [DVec3]) -> Option<Self> {
        let count = corners.len().checked_sub(2)?.min(MAX_TRIANGLES);
        let mut cdf = [0.0; MAX_TRIANGLES];
        let mut acc = 0.0;
        for (t, c) in cdf.iter_mut().enumerate().take(count) {
            acc += solid_angle(x, &[corners[0], corners[t + 1], corners[t + 2]]);
            *c = acc;
        }
        (acc > 0.0).then_some(SphericalPolygon {
            x,
            corners,
            cdf,
            count,
            omega: acc,
        })
    }

    /// A direction uniform in the solid angle: `u[0]` picks the triangle and, rescaled
    /// within its share, drives Arvo's map with `u[1]`.
    pub fn sample(&self, u: [f64; 2]) -> Option<DVec3> {
        let target = u[0] * self.omega;
        let t = self.cdf[..self.count]
            .partition_point(|&c| c <= target)
            .min(self.count - 1);
        let lo = if t == 0 { 0.0 } else { self.cdf[t - 1] };
        let width = self.cdf[t] - lo;
        let s = if width > 0.0 {
            ((target - lo) / width).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let c = self.corners;
        sample_spherical_triangle(self.x, &[c[0], c[t + 1], c[t + 2]], [s, u[1]]).map(|(w, _)| w)
    }
}

/// The point where the ray `x + t w` meets the plane through `p` with normal `n` (`None` if
/// it runs parallel or away).
pub(crate) fn hit_plane(x: DVec3, w: DVec3, p: DVec3, n: DVec3) -> Option<DVec3> {
    let den = w.dot(n);
    let t = (p - x).dot(n) / den;
    (den < 0.0 && t > 0.0 && t.is_finite()).then(|| x + w * t)
}

/// The occlusion segment from `x` on `i` toward the point of `j`'s plane along `w` (`None`
/// if `w` does not reach `j`'s front).
pub(crate) fn segment_along(
    tracer: &Tracer,
    x: Vec3,
    ni: Vec3,
    w: DVec3,
    pj: DVec3,
    nj: Vec3,
) -> Option<Segment> {
    let y = hit_plane(x.as_dvec3(), w, pj, nj.as_dvec3())?;
    Some(tracer.segment(x, ni, y.as_vec3(), nj))
}

/// Casts the occlusion ray from `x` on `i` toward the point of `j`'s plane along `w`:
/// `Some(visible)`, or `None` if `w` does not reach `j`'s front.
pub(crate) fn visible_along(
    tracer: &Tracer,
    x: Vec3,
    ni: Vec3,
    w: DVec3,
    pj: DVec3,
    nj: Vec3,
) -> Option<bool> {
    let s = segment_along(tracer, x, ni, w, pj, nj)?;
    Some(
        !tracer
            .ray_scene()
            .occluded(s.origin, s.dir, s.tnear, s.tfar),
    )
}

/// The solid-angle estimator over one scene.
pub struct SolidAngle<'a> {
    scene: &'a Scene,
    tracer: &'a Tracer,
    samplers: Vec<PolygonSampler>,
    corners: Vec<(Vec<DVec3>, DVec3)>,
    budget: SampleBudget,
    seed: u64,
    cells: CounterCells,
}

impl<'a> SolidAngle<'a> {
    pub fn new(scene: &'a Scene, tracer: &'a Tracer, budget: SampleBudget, seed: u64) -> Self {
        SolidAngle {
            scene,
            tracer,
            samplers: scene
                .patches
                .iter()
                .map(|p| PolygonSampler::new(&p.vertices))
                .collect(),
            corners: scene.patches.iter().map(corners_f64).collect(),
            budget,
            seed,
            cells: CounterCells::default(),
        }
    }

    /// `(Ω/π) cos θ_x V` for sample `k` of stream `seed`, and the rays cast (0 or 1).
    fn sample(&self, i: usize, j: usize, seed: u32, k: u32) -> (f64, u64) {
        let (pi, pj) = (&self.scene.patches[i], &self.scene.patches[j]);
        let u = sobol4(k, seed);
        let x = self.samplers[i].sample([u[0], u[1]]);
        let (xd, ni) = (x.as_dvec3(), pi.normal.as_dvec3());
        let (cj, nj) = &self.corners[j];
        if (xd - cj[0]).dot(*nj) <= 0.0 {
            return (0.0, 0);
        }
        with_clipped(cj, xd, ni, |poly| {
            let Some(sp) = SphericalPolygon::new(xd, poly) else {
                return (0.0, 0);
            };
            let Some(w) = sp.sample([u[2] as f64, u[3] as f64]) else {
                return (0.0, 0);
            };
            let cos = w.dot(ni).max(0.0);
            match visible_along(self.tracer, x, pi.normal, w, cj[0], pj.normal) {
                Some(true) => (sp.omega * cos / std::f64::consts::PI, 1),
                Some(false) => (0.0, 1),
                None => (0.0, 0),
            }
        })
    }
}

impl Estimator for SolidAngle<'_> {
    fn name(&self) -> &'static str {
        "solid-angle"
    }

    fn estimate(&self, i: usize, j: usize) -> Estimate {
        replicated(
            &self.budget,
            &self.cells,
            0.0,
            &|| false,
            &mut |r, k0, k1| {
                let seed = stream_seed(self.seed, i as u64, j as u64, r as u64);
                (k0..k1).fold((0.0, 0), |(s, n), k| {
                    let (v, m) = self.sample(i, j, seed, k);
                    (s + v, n + m)
                })
            },
        )
    }

    fn counters(&self) -> Counters {
        self.cells.get()
    }
}
