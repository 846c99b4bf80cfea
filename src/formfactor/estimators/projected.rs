//! Projected-solid-angle sampling: the exact unoccluded value at each point, visibility
//! estimated by rays drawn with the cosine-weighted density over patch j.
//!
//! For `x` on `i` (stratified, a 2-D Owen-scrambled Sobol stream), let `Ω_j` be `j` clipped to
//! the hemisphere above `x` and `Fx = F_dx→j = (1/π) ∫_{Ω_j} cos θ_x dω` its exact unoccluded
//! value (Lambert's contour formula, [`crate::geometry::lambert`]). Draw one direction `ω` from
//! `p(ω) = cos θ_x / (π Fx)` on `Ω_j` and return `Fx · V(ω)`.
//!
//! **Unbiasedness.** `E_p[Fx V] = Fx ∫ V cos θ_x / (π Fx) dω = (1/π) ∫_{Ω_j} cos θ_x V dω`, which
//! is the occluded `F_dx→j`; averaging over uniform stratified `x` gives
//! `F_ij = (1/A_i) ∫ F_dx→j dA_x`. The density is sampled exactly by rejection: candidates
//! uniform in solid angle (Arvo) are accepted with probability `cos θ_x / c_max`, where
//! `c_max` bounds `cos θ_x` on `Ω_j` (the largest of the corners, the arcs' interior maxima
//! and 1 when the normal points into `Ω_j`); an accepted candidate has density
//! `∝ cos θ_x`, whatever `c_max` is. The candidates come from a counter-based stream of
//! (pair, replicate, sample, attempt), so results do not depend on threads. Should a sample
//! reject [`MAX_ATTEMPTS`] candidates (probability below `(1 − acceptance)^4096`) its last
//! candidate is used.
//!
//! An unoccluded pair is exact for every `x` (`V = 1`): only the outer integral over `i` and
//! visibility contribute variance, and the integrand is bounded by 1, also for touching
//! patches.
//!
//! **Only where `i` sees `j`.** When part of `i` lies behind `j`'s plane (grazing pairs,
//! patches whose planes cross), those points have `Fx = 0`. The points are then drawn on the
//! part of `i` in front of `j`'s plane ([`Source`]) and every value is scaled by that part's
//! share of `A_i`, which keeps the mean (`Fx` is 0 elsewhere) and spends no sample on zeros.
//! Without it a pair where `j` is seen from 5 % of `i` gets no sample there with probability
//! 0.95⁶⁴ = 4 % at 64 samples: a value of exactly 0 with no error bar, while the pair the
//! other way round is exact to 1 %.

use glam::DVec3;

use super::solid_angle::{segment_along, SphericalPolygon};
use crate::formfactor::adaptive::{replicated, SampleBudget, REPLICATES};
use crate::formfactor::counters::CounterCells;
use crate::formfactor::{Counters, Estimate, Estimator};
use crate::geometry::QuadratureOptions;
use crate::geometry::{contour, corners_f64, unoccluded_form_factor, with_clipped};
use crate::raytrace::shaft::Shafts;
use crate::raytrace::{Segment, Tracer, VisibilityBatch};
use crate::sampling::{hash64, sobol2, stream_seed, PolygonSampler};
use crate::scene::Scene;

/// Candidates per sample before the rejection loop gives up.
pub const MAX_ATTEMPTS: u32 = 4096;

/// The projected-solid-angle estimator over one scene.
pub struct Projected<'a> {
    scene: &'a Scene,
    tracer: &'a Tracer,
    samplers: Vec<PolygonSampler>,
    corners: Vec<(Vec<DVec3>, DVec3)>,
    budget: SampleBudget,
    seed: u64,
    cells: CounterCells,
    /// With a control variate: the exact unoccluded `F⁰_ij` to this accuracy (see
    /// [`Projected::with_control_variate`]).
    control: Option<QuadratureOptions>,
    /// Shaft tests for pairs all of whose rays got through: only a pair with geometry in its
    /// shaft gets the bar of what its samples may have missed. `None` when every pair this
    /// estimator is given has geometry in its shaft (`auto`).
    shafts: Option<Shafts<'a>>,
}

/// What one sample point gave.
enum Sampled {
    /// `x` does not see `j` (`Fx = 0`).
    Unseen,
    /// `Fx > 0` and a visibility segment along the sampled direction.
    Ray(f64, Segment),
    /// `Fx > 0` but no usable direction (degenerate polygon or grazing hit): counted as
    /// occluded, as before.
    Blocked(f64),
}

/// Where a pair's sample points are drawn on `i`: all of it, or the part in front of `j`'s
/// plane with that part's share of `A_i`.
enum Source<'s> {
    Whole(&'s PolygonSampler),
    Front(PolygonSampler, f64),
}

impl Source<'_> {
    #[inline]
    fn sample(&self, u: [f32; 2]) -> glam::Vec3 {
        match self {
            Source::Whole(s) => s.sample(u),
            Source::Front(s, _) => s.sample(u),
        }
    }

    /// The factor every value is scaled by.
    #[inline]
    fn share(&self) -> f64 {
        match self {
            Source::Whole(_) => 1.0,
            Source::Front(_, f) => *f,
        }
    }
}

/// Area of a planar polygon.
fn polygon_area(poly: &[DVec3]) -> f64 {
    let o = poly[0];
    (1..poly.len().saturating_sub(1))
        .map(|k| (poly[k] - o).cross(poly[k + 1] - o).length())
        .sum::<f64>()
        / 2.0
}

/// Largest `n·ω` over the spherical polygon of `poly` seen from `x`.
fn max_cosine(x: DVec3, n: DVec3, poly: &[DVec3]) -> f64 {
    let m = poly.len().min(STACK);
    let mut dirs = [DVec3::ZERO; STACK];
    for (d, p) in dirs.iter_mut().zip(poly) {
        *d = (*p - x).normalize_or_zero();
    }
    let mut best = dirs[..m].iter().map(|d| d.dot(n)).fold(0.0, f64::max);
    let mut inside = [true, true];
    for k in 0..m {
        let (a, b) = (dirs[k], dirs[(k + 1) % m]);
        let g = a.cross(b);
        let side = g.dot(n);
        inside[0] &= side >= 0.0;
        inside[1] &= side <= 0.0;
        let len = g.length();
        if len == 0.0 {
            continue;
        }
        let g = g / len;
        // The projection of n onto the arc's great circle, if it falls inside the arc.
        let q = n - n.dot(g) * g;
        if a.cross(q).dot(g) >= 0.0 && q.cross(b).dot(g) >= 0.0 {
            best = best.max(q.length());
        }
    }
    if inside[0] || inside[1] {
        1.0
    } else {
        best.min(1.0)
    }
}

/// Corners handled by [`max_cosine`] (clipped patches have fewer).
const STACK: usize = 33;

/// A uniform in (0, 1) from 32 bits.
#[inline]
fn unit(bits: u64) -> f64 {
    ((bits & 0xFFFF_FFFF) as f64 + 0.5) / 4_294_967_296.0
}

impl<'a> Projected<'a> {
    pub fn new(scene: &'a Scene, tracer: &'a Tracer, budget: SampleBudget, seed: u64) -> Self {
        Projected {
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
            control: None,
            shafts: Some(Shafts::new(scene)),
        }
    }

    /// The same estimator with the exact unoccluded value as a control variate.
    ///
    /// `F_ij = F⁰_ij − (1/A_i) ∫ F_dx→j (1 − V̄(x)) dA_x`, where `F⁰_ij` is the unoccluded form
    /// factor (double contour integral, exact to `quadrature`) and `V̄(x)` the visible fraction
    /// of `F_dx→j`. Each sample then returns `F⁰ − Fx + Fx·V`: its mean is the occluded
    /// `F_ij` (because the mean of `Fx` over uniform `x` is `F⁰`), and only the occluded part
    /// carries variance. An unoccluded pair is exact, however narrow the band near an edge
    /// where `Fx` drops (plates 10⁻⁶ apart), which the plain estimator's points never reach.
    /// The quadrature's (and f32 geometry's) error is combined with the error bar before a
    /// target error is checked. Costs one contour integral per pair.
    ///
    /// A pair none of whose rays gets through is reported as 0, the plain estimate: the
    /// control variate's `F⁰ − mean(Fx)` vanishes only on average and would leak light through
    /// closed walls at the level of its noise. A pair all of whose rays get through is `F⁰`
    /// with no spread; its error bar is then the bound on what `n` samples can miss, `F⁰ ·
    /// 5.9 / (3n)` (a blocked share below `5.9/n` at 99.7 %), and the same bound is the bar of
    /// the all-blocked zero.
    pub fn with_control_variate(mut self, quadrature: QuadratureOptions) -> Self {
        self.control = Some(quadrature);
        self
    }

    /// The same estimator for a caller that only gives it pairs whose shaft holds geometry
    /// (`auto`): the shaft test for pairs with every ray through is skipped.
    pub fn for_occupied_shafts(mut self) -> Self {
        self.shafts = None;
        self
    }

    /// A direction with density `∝ cos θ_x` on `sp` (rejection), for sample `key`.
    fn cosine_direction(&self, sp: &SphericalPolygon, n: DVec3, cmax: f64, key: u64) -> DVec3 {
        let mut last = n;
        for attempt in 0..MAX_ATTEMPTS as u64 {
            let h0 = hash64(self.seed, key, attempt, 0);
            let h1 = hash64(self.seed, key, attempt, 1);
            let Some(w) = sp.sample([unit(h0), unit(h0 >> 32)]) else {
                continue;
            };
            last = w;
            if unit(h1) * cmax < w.dot(n) {
                return w;
            }
        }
        last
    }

    /// Where pair (i, j) draws its points: the part of `i` in front of `j`'s plane when a
    /// corner of `i` is behind it by more than rounding, else all of `i`.
    fn source(&self, i: usize, j: usize) -> Source<'_> {
        let whole = Source::Whole(&self.samplers[i]);
        let (ci, _) = &self.corners[i];
        let (cj, nj) = &self.corners[j];
        let size = ci
            .iter()
            .chain(cj)
            .map(|c| c.abs().max_element())
            .fold(0.0, f64::max);
        let tol = 1e-6 * size;
        if ci.iter().all(|c| (*c - cj[0]).dot(*nj) >= -tol) {
            return whole;
        }
        let area_i = self.scene.patches[i].area;
        with_clipped(ci, cj[0], *nj, |front| {
            let share = if front.is_empty() {
                0.0
            } else {
                polygon_area(front) / area_i
            };
            if !(share > 0.0 && share.is_finite()) {
                return whole;
            }
            let corners: Vec<glam::Vec3> = front.iter().map(|c| c.as_vec3()).collect();
            Source::Front(PolygonSampler::new(&corners), share.min(1.0))
        })
    }

    /// `Fx` (scaled by the source's share of `A_i`) and the occlusion segment of sample `k`
    /// of the replicate stream `seed`: the sample's value is `Fx · V(segment)`.
    fn sample(&self, src: &Source, i: usize, j: usize, seed: u32, r: u32, k: u32) -> Sampled {
        let (pi, pj) = (&self.scene.patches[i], &self.scene.patches[j]);
        let x = src.sample(sobol2(k, 0, seed));
        let (xd, ni) = (x.as_dvec3(), pi.normal.as_dvec3());
        let (cj, nj) = &self.corners[j];
        if (xd - cj[0]).dot(*nj) <= 0.0 {
            return Sampled::Unseen;
        }
        with_clipped(cj, xd, ni, |poly| {
            let fx = contour(xd, ni, poly) * src.share();
            if fx <= 0.0 {
                return Sampled::Unseen;
            }
            let Some(sp) = SphericalPolygon::new(xd, poly) else {
                return Sampled::Blocked(fx);
            };
            let key = hash64(i as u64, j as u64, r as u64, k as u64);
            let w = self.cosine_direction(&sp, ni, max_cosine(xd, ni, poly), key);
            match segment_along(self.tracer, x, pi.normal, w, cj[0], pj.normal) {
                Some(s) => Sampled::Ray(fx, s),
                None => Sampled::Blocked(fx),
            }
        })
    }

    /// Corrects the counters [`replicated`] kept for estimate `e` once it is replaced by
    /// `value` with the bar `bar` (the bound of what no sample met): the largest bar left, and whether the target
    /// is still met, so the summary counts the bars the entries carry.
    fn recount(&self, e: Estimate, value: f64, bar: f64) {
        self.cells.stderr(bar);
        if let Some(t) = self.budget.target {
            if e.stderr <= t.threshold(e.value) && bar > t.threshold(value) {
                self.cells.unmet();
            }
        }
    }

    /// Appends the occlusion segments [`Estimator::estimate`] casts for pair (i, j) with a
    /// fixed budget (no target error), in the same order and from the same seeds.
    pub fn segments(&self, i: usize, j: usize, out: &mut Vec<Segment>) {
        let per = self.budget.samples_per_pair() / REPLICATES;
        let src = self.source(i, j);
        for r in 0..REPLICATES {
            let seed = stream_seed(self.seed, i as u64, j as u64, r as u64);
            out.extend(
                (0..per).filter_map(|k| match self.sample(&src, i, j, seed, r, k) {
                    Sampled::Ray(_, s) => Some(s),
                    _ => None,
                }),
            );
        }
    }
}

/// What the replicated sampling of one pair saw.
struct Sampling {
    estimate: Estimate,
    /// Some ray got through.
    any_visible: bool,
    /// Some sample was blocked (by the ray or before it).
    any_blocked: bool,
    samples: u64,
}

impl Projected<'_> {
    /// The control variate of pair `(i, j)`: its unoccluded form factor `F⁰` and the floor
    /// of its error, when the estimator has one.
    fn control(&self, i: usize, j: usize) -> Option<(f64, f64)> {
        self.control.map(|q| {
            let (pi, pj) = (&self.scene.patches[i], &self.scene.patches[j]);
            unoccluded_form_factor(pi, pj, &q)
        })
    }

    /// The replicated estimate of pair `(i, j)`: the plain one, or with `control` every
    /// sample's `F⁰ − Fx` added to the unblocked rays' `Fx`.
    fn sample_pair(&self, i: usize, j: usize, control: Option<(f64, f64)>) -> Sampling {
        let (f0, floor) = control.unwrap_or((0.0, 0.0));
        let src = self.source(i, j);
        let any_visible = std::cell::Cell::new(false);
        let (mut any_blocked, mut samples) = (false, 0u64);
        let estimate = replicated(
            &self.budget,
            &self.cells,
            floor,
            &|| !any_visible.get(),
            &mut |r, k0, k1| {
                let seed = stream_seed(self.seed, i as u64, j as u64, r as u64);
                // `visible` sums Fx over the unblocked rays (the plain estimator); with the
                // control variate every sample also adds F⁰ − Fx, summed in `control_part`.
                let mut visible = [0.0];
                let mut control_part = f0 * (k1 - k0) as f64;
                let mut batch = VisibilityBatch::new(self.tracer);
                for k in k0..k1 {
                    match self.sample(&src, i, j, seed, r, k) {
                        Sampled::Ray(fx, s) => {
                            control_part -= fx;
                            batch.push_segment(s, fx, 0, &mut visible);
                        }
                        Sampled::Blocked(fx) => {
                            control_part -= fx;
                            any_blocked = true;
                        }
                        Sampled::Unseen => {}
                    }
                }
                let rays = batch.finish(&mut visible);
                any_visible.set(any_visible.get() || visible[0] > 0.0);
                any_blocked |= batch.visible() < rays;
                samples += u64::from(k1 - k0);
                let value = match control {
                    Some(_) => control_part + visible[0],
                    None => visible[0],
                };
                (value, rays)
            },
        );
        Sampling {
            estimate,
            any_visible: any_visible.get(),
            any_blocked,
            samples,
        }
    }

    /// The control-variate estimate of pair `(i, j)` (unoccluded value `f0`) made honest
    /// where the samples cannot see their own error: all blocked, all through an occupied
    /// shaft, or below 0.
    fn bound_unseen(&self, i: usize, j: usize, f0: f64, sampling: &Sampling) -> Estimate {
        let e = sampling.estimate;
        // With none of n samples blocked (or none through), the blocked (or visible) share of
        // F⁰ is below 5.9/n at 99.7 % (the rule of three at 3σ): the bar is at least a third
        // of that bound, since the replicates' spread cannot see what no sample met.
        let unseen = f0 * 5.9 / (3.0 * sampling.samples.max(1) as f64);
        if !sampling.any_visible {
            self.recount(e, 0.0, unseen);
            // Every ray was blocked: the plain estimate, exactly 0. The control variate's
            // F⁰ − mean(Fx) is 0 only on average, and would leak light through a closed
            // wall at the level of its sampling noise (a 10⁻⁶ box beside a 10⁶ one).
            return Estimate {
                value: 0.0,
                stderr: unseen,
                rays: e.rays,
                replicates: None,
            };
        }
        let occupied = || self.shafts.as_ref().is_none_or(|s| !s.is_empty(i, j));
        if !sampling.any_blocked && occupied() {
            // Every ray got through: the value is F⁰ exactly and the spread 0, but the shaft
            // holds geometry, which may block a share of the pair no sample fell on.
            self.recount(e, e.value, e.stderr.max(unseen));
            return Estimate {
                stderr: e.stderr.max(unseen),
                ..e
            };
        }
        if e.value < 0.0 {
            // F⁰ − mean(Fx) + mean(Fx·V) falls below 0 now and then where most rays are
            // blocked (seeds 52 and 72 of the deep shadow in the calibration tests, at 32
            // samples); F does not. Such an entry used to be dropped with no error bar; it is
            // kept as 0 with its bar, which covers F from 0 whenever it covered it from the
            // estimate (0 lies between the estimate and F). The replicates still show the
            // spread.
            return Estimate { value: 0.0, ..e };
        }
        e
    }
}

impl Estimator for Projected<'_> {
    fn name(&self) -> &'static str {
        "projected"
    }

    fn estimate(&self, i: usize, j: usize) -> Estimate {
        let control = self.control(i, j);
        let sampling = self.sample_pair(i, j, control);
        match control {
            None => sampling.estimate,
            Some((f0, _)) => self.bound_unseen(i, j, f0, &sampling),
        }
    }

    fn segments(&self, i: usize, j: usize, out: &mut Vec<Segment>) -> bool {
        Projected::segments(self, i, j, out);
        true
    }

    fn counters(&self) -> Counters {
        self.cells.get()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cosine_bound_holds_and_is_tight_at_the_zenith() {
        let sq = [
            DVec3::new(-1.0, -1.0, 1.0),
            DVec3::new(1.0, -1.0, 1.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(-1.0, 1.0, 1.0),
        ];
        assert_eq!(max_cosine(DVec3::ZERO, DVec3::Z, &sq), 1.0);
        // A wall beside x: the largest cosine is on its top arc or a top corner.
        let wall = [
            DVec3::new(1.0, -1.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(1.0, -1.0, 1.0),
        ];
        let c = max_cosine(DVec3::ZERO, DVec3::Z, &wall);
        assert!((c - 1.0 / 2f64.sqrt()).abs() < 1e-12, "{c}");
    }
}
