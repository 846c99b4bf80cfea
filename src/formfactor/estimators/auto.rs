//! `--method auto`: the exact value where no occluder can intervene, sampling elsewhere.
//!
//! Each pair's shaft ([`crate::raytrace::shaft`]) is tested first. An empty shaft means `V = 1` on the
//! whole pair, so the analytic value (Lambert's contour formula integrated over `i`) is the
//! answer, at no ray; it is counted as "unoccluded pairs solved without rays". A pair with
//! geometry in its shaft goes to [`Projected`] with its control variate (the exact
//! unoccluded value, so only the occluded part is sampled) when its patches are close for
//! their size, where the area kernel `cos θ cos θ' / r²` is unbounded (touching patches,
//! ARCHITECTURE.md §3) and the exact per-point value pays for itself. Without the control variate a
//! facade standing on a ground patch it overlaps by 0.15 % of the ground's width was 5 error
//! bars off (the integrand over the facade peaks at its foot); with it, that pair is exact.
//! When they are [`well_separated`] the kernel is bounded, and the area estimator
//! ([`AreaSampling`], 43 ns per sample against 0.9 µs for a projected sample in `cargo bench
//! --bench kernels`) gives a calibrated error bar at a twentieth of the cost; those pairs are
//! counted as `area_sampled`. With a target error every such pair goes to [`Projected`], the
//! estimator that refines, except under a target at least as tight as 1e-4 (or 0.1 %)
//! ([`exact_visibility_pays`]): there a pair with at most [`EXACT_MOST_OCCLUDERS`] occluders
//! in its shaft goes to [`ExactVisibility`], which reaches such targets in milliseconds where
//! sampling needs 2²⁰ samples or cannot (docs/estimators.md). Without a target error (every
//! bake) it is never used.
//!
//! When [`all_shafts_empty`] holds (an empty convex room), the pass needs no Embree scene at
//! all: [`Auto::without_rays`] is built without a tracer.

use rayon::prelude::*;

use super::analytic::exact_estimate;
use super::projected::Projected;
use super::{AreaSampling, ExactVisibility};
use crate::formfactor::counters::CounterCells;
use crate::formfactor::{cull, Counters, Estimate, Estimator, PairCull, TargetError};
use crate::geometry::QuadratureOptions;
use crate::raytrace::shaft::Shafts;
use crate::scene::{Patch, Scene};

/// Which estimator `auto` gives a pair that passes culling (see [`Auto::route`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Route {
    /// Empty shaft: the exact value by the double contour integral, no rays.
    EmptyShaft,
    /// Geometry in the shaft, far apart for their size: area sampling.
    Area,
    /// Geometry in the shaft, close: projected sampling (or assumed unoccluded without a
    /// tracer).
    Projected,
    /// Geometry in the shaft, a tight target error and few occluders: exact visibility.
    ExactVisibility,
}

/// Loosest absolute target error at which `auto` gives an obstructed pair to exact
/// visibility: at 1e-4 `projected` needs about 2²⁰ samples (1.2–2.5 s a pair, often not
/// enough), exact visibility milliseconds (docs/estimators.md, "Time against error").
pub const EXACT_LOOSEST_ABSOLUTE: f64 = 1e-4;

/// Loosest relative target error for the same (0.1 %: 1e-4 on a form factor of 0.1).
pub const EXACT_LOOSEST_RELATIVE: f64 = 1e-3;

/// Most occluders in a pair's shaft for which `auto` prefers exact visibility: its cost
/// grows with the events between shadows (two overlapping shadows cost 15× one at 1e-3),
/// and on a city's pairs with tens of occluders it is seconds a pair.
pub const EXACT_MOST_OCCLUDERS: usize = 4;

/// Whether a target error is tight enough for exact visibility to be the cheaper way to it
/// on a pair with few occluders.
pub fn exact_visibility_pays(target: TargetError) -> bool {
    match target {
        TargetError::Absolute(e) => e <= EXACT_LOOSEST_ABSOLUTE,
        TargetError::Relative(r) => r <= EXACT_LOOSEST_RELATIVE,
    }
}

/// Analytic for empty shafts, [`Projected`] for the rest.
pub struct Auto<'a> {
    scene: &'a Scene,
    shafts: Shafts<'a>,
    quadrature: QuadratureOptions,
    /// `None` when built by [`Auto::without_rays`].
    projected: Option<Projected<'a>>,
    /// For well-separated pairs with geometry in the shaft; `None` with a target error.
    area: Option<AreaSampling<'a>>,
    /// For obstructed pairs with few occluders under a tight target error
    /// ([`exact_visibility_pays`]); `None` otherwise.
    exact: Option<ExactVisibility<'a>>,
    /// Bounding-sphere radius of each patch about its centroid.
    radii: Vec<f32>,
    cells: CounterCells,
}

/// Whether two patches are far apart for their size and each wholly in front of the other:
/// the gap between their bounding spheres is at least the sum of the radii
/// (`d ≥ 2 (r_i + r_j)` between centroids), and no corner of either is behind the other's
/// plane.
///
/// Then every distance between a point of one and a point of the other is within a factor 3
/// of every other, so the area kernel varies by at most 81× in `1/r⁴` and its variance is
/// finite: the replicates' spread is a sound error bar (unlike for touching patches). A pair
/// whose planes cross the other patch goes to projected sampling, which draws its points
/// only where they see the other patch.
pub fn well_separated(pi: &Patch, ri: f32, pj: &Patch, rj: f32) -> bool {
    let d = pi.centroid.distance(pj.centroid);
    let in_front = |a: &Patch, b: &Patch| b.vertices.iter().all(|&v| a.plane_distance(v) >= 0.0);
    d >= 2.0 * (ri + rj) && in_front(pi, pj) && in_front(pj, pi)
}

/// Bounding-sphere radius of `p` about its centroid.
fn radius(p: &Patch) -> f32 {
    p.vertices
        .iter()
        .map(|v| v.distance(p.centroid))
        .fold(0.0, f32::max)
}

impl<'a> Auto<'a> {
    /// `auto` casting rays with `projected` and, for well-separated pairs, `area` (`None`
    /// sends every pair with geometry in its shaft to `projected`).
    pub fn new(
        scene: &'a Scene,
        quadrature: QuadratureOptions,
        projected: Projected<'a>,
        area: Option<AreaSampling<'a>>,
    ) -> Self {
        Auto {
            scene,
            shafts: Shafts::new(scene),
            quadrature,
            projected: Some(projected),
            area,
            exact: None,
            radii: scene.patches.iter().map(radius).collect(),
            cells: CounterCells::default(),
        }
    }

    /// Gives obstructed pairs with at most [`EXACT_MOST_OCCLUDERS`] occluders to exact
    /// visibility when `target` is tight enough ([`exact_visibility_pays`]); without a
    /// target (every bake) nothing changes.
    pub fn with_exact_visibility(mut self, target: Option<TargetError>) -> Self {
        self.exact = target
            .filter(|&t| exact_visibility_pays(t))
            .map(|t| ExactVisibility::new(self.scene, self.quadrature, Some(t)));
        self
    }

    /// The exact-visibility estimator if pair (i, j), whose shaft holds geometry, goes to it.
    fn exact_for(&self, i: usize, j: usize) -> Option<&ExactVisibility<'a>> {
        let exact = self.exact.as_ref()?;
        let mut ids = Vec::new();
        self.shafts.occupants(i, j, &mut ids);
        (ids.len() <= EXACT_MOST_OCCLUDERS).then_some(exact)
    }

    /// The area estimator if pair (i, j) goes to it.
    fn area_for(&self, i: usize, j: usize) -> Option<&AreaSampling<'a>> {
        let (pi, pj) = (&self.scene.patches[i], &self.scene.patches[j]);
        self.area
            .as_ref()
            .filter(|_| well_separated(pi, self.radii[i], pj, self.radii[j]))
    }

    /// The estimator [`Estimator::estimate`] gives pair (i, j), which must pass [`cull`]
    /// (for `bench`, which times each route on its own).
    pub fn route(&self, i: usize, j: usize) -> Route {
        if self.shafts.is_empty(i, j) {
            Route::EmptyShaft
        } else if self.exact_for(i, j).is_some() {
            Route::ExactVisibility
        } else if self.area_for(i, j).is_some() {
            Route::Area
        } else {
            Route::Projected
        }
    }

    /// `auto` with no tracer, for scenes where [`all_shafts_empty`] holds. A pair whose shaft
    /// does hold geometry is then treated as unoccluded and counted as
    /// `assumed_unoccluded`, as `--method analytic` does.
    pub fn without_rays(scene: &'a Scene, quadrature: QuadratureOptions) -> Self {
        Auto {
            scene,
            shafts: Shafts::new(scene),
            quadrature,
            projected: None,
            area: None,
            exact: None,
            radii: Vec::new(),
            cells: CounterCells::default(),
        }
    }
}

/// True if every pair that passes [`cull`] has an empty shaft, so that no occlusion ray is
/// needed (stops at the first pair with geometry in its shaft).
pub fn all_shafts_empty(scene: &Scene) -> bool {
    let shafts = Shafts::new(scene);
    let n = scene.patches.len();
    (0..n).into_par_iter().all(|i| {
        let pi = &scene.patches[i];
        scene
            .patches
            .iter()
            .enumerate()
            .all(|(j, pj)| j == i || cull(pi, pj) == PairCull::Behind || shafts.is_empty(i, j))
    })
}

impl Estimator for Auto<'_> {
    fn name(&self) -> &'static str {
        "auto"
    }

    fn estimate(&self, i: usize, j: usize) -> Estimate {
        if !self.shafts.is_empty(i, j) {
            if let Some(exact) = self.exact_for(i, j) {
                return exact.estimate(i, j);
            }
            if let Some(area) = self.area_for(i, j) {
                // Student-t calibrated like the other estimators' bars (`crate::matrix::T_FACTOR`).
                let e = area.estimate(i, j);
                self.cells.area();
                self.cells.stderr(e.stderr);
                return e;
            }
            match &self.projected {
                Some(p) => return p.estimate(i, j),
                None => self.cells.assumed(),
            }
        } else {
            self.cells.unoccluded();
        }
        exact_estimate(self.scene, i, j, &self.quadrature, &self.cells)
    }

    fn counters(&self) -> Counters {
        let a = self.cells.get();
        let p = self
            .projected
            .as_ref()
            .map(|p| p.counters())
            .unwrap_or_default();
        // Exact visibility's own empty-shaft count stays 0 here: `auto` tests the shaft first.
        let e = self
            .exact
            .as_ref()
            .map(|e| e.counters())
            .unwrap_or_default();
        Counters {
            unoccluded_without_rays: a.unoccluded_without_rays,
            assumed_unoccluded: a.assumed_unoccluded,
            area_sampled: a.area_sampled,
            target_pairs: p.target_pairs + e.target_pairs,
            target_met: p.target_met + e.target_met,
            largest_stderr_left: a
                .largest_stderr_left
                .max(p.largest_stderr_left)
                .max(e.largest_stderr_left),
        }
    }

    fn segments(&self, i: usize, j: usize, out: &mut Vec<crate::raytrace::Segment>) -> bool {
        if self.projected.is_none() || self.shafts.is_empty(i, j) || self.exact_for(i, j).is_some()
        {
            return true;
        }
        match (self.area_for(i, j), &self.projected) {
            (Some(a), _) => a.segments(i, j, out),
            (None, Some(p)) => p.segments(i, j, out),
            (None, None) => {}
        }
        true
    }

    fn traces_rays(&self) -> bool {
        self.projected.is_some()
    }
}
