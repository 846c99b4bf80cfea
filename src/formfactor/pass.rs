//! The form factor pass: every ordered pair of patches, culled, estimated, gathered into rows.
//!
//! Rows are independent, so rayon runs over rows and each row is a pure function of (scene,
//! row, method, samples, seed): bit-identical output for any thread count, and a row range is
//! the natural unit for splitting the work across machines (ARCHITECTURE.md §6).

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use super::{Entry, Estimate, Estimator, FormFactorMatrix};
use crate::geometry::{contour, corners_f64, with_clipped};
use crate::matrix::Deviations;
use crate::scene::{Patch, Scene};

/// Point pairs per patch pair when none is given: the error bar of the opposed unit squares
/// (F = 0.19982) comes out near 3e-4 (measured), below the 1e-3 a user expects by default.
pub const DEFAULT_SAMPLES: u32 = 4096;

/// What a pass did: the counts a run summary prints.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FormFactorStats {
    /// Ordered pairs (i, j), i ≠ j, considered.
    pub pairs: u64,
    /// Pairs skipped because one patch lies wholly behind the other's plane.
    pub culled: u64,
    /// Entries stored with an estimate, all but the unresolved (a control variate's estimate
    /// below 0 is one of them, stored as 0 with its bar).
    pub nonzero: u64,
    /// Pairs none of whose rays got through: stored as 0 with the bound of what the rays may
    /// have missed as error bar ([`unresolved_bound`]).
    pub unresolved: u64,
    /// Occlusion rays cast.
    pub rays: u64,
    pub seconds: f64,
    /// Pairs whose shaft held no other geometry, solved exactly without rays.
    pub unoccluded_without_rays: u64,
    /// `analytic` only: pairs with geometry in their shaft, still treated as unoccluded.
    pub assumed_unoccluded: u64,
    /// `auto`: pairs with geometry in their shaft far enough apart for area sampling.
    pub area_sampled: u64,
    /// Pairs refined toward `--target-error`, and how many met it.
    pub target_pairs: u64,
    pub target_met: u64,
    /// Largest error bar of any pair estimated.
    pub largest_stderr_left: f64,
    /// Rows left out because the caller does not need them (`bake`: black patches).
    pub rows_skipped: u64,
    /// Whether the pass had an Embree scene (false: nothing could occlude, none was built).
    pub embree_scene: bool,
}

impl FormFactorStats {
    /// Occlusion rays per second of wall time.
    pub fn rays_per_second(&self) -> f64 {
        if self.seconds > 0.0 {
            self.rays as f64 / self.seconds
        } else {
            0.0
        }
    }
}

/// Why a pair is skipped before any sampling.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairCull {
    /// Both patches can see each other's front: estimate it.
    Keep,
    /// `j` lies wholly behind (or in) the plane of `i`, or `i` behind `j`'s.
    Behind,
}

/// Decides whether patches `i` and `j` can exchange light at all.
///
/// A patch is behind another's plane when none of its corners is in front by more than a
/// rounding tolerance relative to the pair's size; coplanar patches are culled this way too.
pub fn cull(pi: &Patch, pj: &Patch) -> PairCull {
    // Rounding of f32 plane distances grows with the coordinates' magnitude and the distance.
    let size = |p: &Patch| p.centroid.abs().max_element();
    let tol = 1e-6 * (size(pi) + size(pj) + pi.centroid.distance(pj.centroid));
    let in_front =
        |from: &Patch, to: &Patch| to.vertices.iter().any(|&v| from.plane_distance(v) > tol);
    if in_front(pi, pj) && in_front(pj, pi) {
        PairCull::Keep
    } else {
        PairCull::Behind
    }
}

/// Runs `estimator` over every pair of `scene` that passes [`cull`], calling `row_done` once
/// per finished row (for progress bars).
pub fn compute(
    scene: &Scene,
    estimator: &dyn Estimator,
    row_done: &(dyn Fn() + Sync),
) -> (FormFactorMatrix, FormFactorStats) {
    compute_rows(scene, estimator, None, row_done)
}

/// [`compute`] over the rows `i` with `skip[i]` false only; skipped rows are left empty and
/// counted as `rows_skipped`. The rows computed are exactly those [`compute`] gives.
///
/// A patch with reflectance 0 in every channel needs no row to solve for B (`b_i = e_i`),
/// which is what `bake` uses this for (ARCHITECTURE.md §4).
///
/// # Panics
/// If `skip` is given and its length is not the number of patches.
#[track_caller]
pub fn compute_rows(
    scene: &Scene,
    estimator: &dyn Estimator,
    skip: Option<&[bool]>,
    row_done: &(dyn Fn() + Sync),
) -> (FormFactorMatrix, FormFactorStats) {
    compute_rows_keeping(scene, estimator, skip, false, row_done)
}

/// [`compute_rows`], keeping every entry's replicate deviations in the matrix when `keep`
/// (for error bars of functions of the whole matrix, such as the radiosity's).
#[track_caller]
pub fn compute_rows_keeping(
    scene: &Scene,
    estimator: &dyn Estimator,
    skip: Option<&[bool]>,
    keep: bool,
    row_done: &(dyn Fn() + Sync),
) -> (FormFactorMatrix, FormFactorStats) {
    let start = Instant::now();
    let n = scene.patches.len();
    if let Some(s) = skip {
        assert_eq!(s.len(), n, "one skip flag per patch");
    }
    let skipped = |i: usize| skip.is_some_and(|s| s[i]);
    let culled = AtomicU64::new(0);
    let rays = AtomicU64::new(0);
    let rows: Vec<Vec<(Entry, Option<Deviations>)>> = (0..n)
        .into_par_iter()
        .map(|i| {
            if skipped(i) {
                row_done();
                return Vec::new();
            }
            let (row, row_culled, row_rays) = compute_row(scene, estimator, i);
            culled.fetch_add(row_culled, Ordering::Relaxed);
            rays.fetch_add(row_rays, Ordering::Relaxed);
            row_done();
            row
        })
        .collect();
    let unresolved = rows
        .iter()
        .flatten()
        // Every ray blocked: 0 with a bound and no replicates.
        .filter(|(e, d)| e.value == 0.0 && d.is_none())
        .count() as u64;
    let matrix = FormFactorMatrix::from_replicated_rows(rows, keep);
    let c = estimator.counters();
    let stats = FormFactorStats {
        unoccluded_without_rays: c.unoccluded_without_rays,
        assumed_unoccluded: c.assumed_unoccluded,
        area_sampled: c.area_sampled,
        target_pairs: c.target_pairs,
        target_met: c.target_met,
        largest_stderr_left: c.largest_stderr_left,
        embree_scene: estimator.traces_rays(),
        rows_skipped: (0..n).filter(|&i| skipped(i)).count() as u64,
        pairs: (n as u64) * (n as u64).saturating_sub(1),
        culled: culled.into_inner(),
        nonzero: matrix.nnz() as u64 - unresolved,
        unresolved,
        rays: rays.into_inner(),
        seconds: start.elapsed().as_secs_f64(),
    };
    (matrix, stats)
}

/// Relative error of an estimate once stored as f32 and computed from f32 corners: one f32
/// epsilon (half of it is the rounding of the stored value, the rest covers the corners'
/// rounding, a few 1e-8 relative for the analytic values).
const F32_RELATIVE_ERROR: f64 = f32::EPSILON as f64;

/// The entry as stored: an f32 value whose error bar is never below its own rounding, so an
/// exact (analytic) value does not claim 1e-15 after it has been rounded to 1e-7.
fn stored_entry(j: usize, value: f64, stderr: f64) -> Entry {
    let stored = value as f32;
    let floor = (F32_RELATIVE_ERROR * value.abs()) as f32;
    let stderr = stderr as f32;
    Entry {
        j: j as u32,
        value: stored,
        stderr: if stderr.is_nan() {
            stderr
        } else {
            stderr.max(floor)
        },
    }
}

/// The error bar of a pair none of whose `rays` got through, from (a bound on) its unoccluded
/// value `f0`:
/// with no ray through in `n`, the visible share is below `5.9/n` at 99.7 % (the rule of
/// three, taken at 3σ: `(1 − p)ⁿ = 0.0027`), so the bar is a third of `f0 · 5.9/n` and the
/// ±3-bar interval is that bound. Projected sampling with its control variate gives the same
/// bar itself.
pub fn unresolved_bound(f0: f64, rays: u64) -> f64 {
    f0 * 5.9 / (3.0 * rays.max(1) as f64)
}

/// The estimate with a bar for a pair whose rays were all blocked and that has none: 0 is
/// not known to be 0 (a pair seen through a gap no ray met).
fn bounded(scene: &Scene, i: usize, j: usize, e: Estimate) -> Estimate {
    if e.value != 0.0 || e.rays == 0 || e.stderr > 0.0 {
        return e;
    }
    let f0 = largest_point_value(&scene.patches[i], &scene.patches[j]);
    Estimate {
        stderr: unresolved_bound(f0, e.rays),
        replicates: None,
        ..e
    }
}

/// The largest unoccluded point-to-polygon value `F_dx→j` over the centroid and corners of
/// `i` (Lambert's closed form, j clipped to x's hemisphere): a cheap stand-in for the
/// unoccluded `F_ij`, their mean over `i`, that is at least it wherever `F_dx→j` peaks at a
/// corner or the centroid (it is a few contour sums, against a double integral per pair: a
/// default bake of the Cornell box has a million pairs with every ray blocked).
fn largest_point_value(pi: &Patch, pj: &Patch) -> f64 {
    let (ci, ni) = corners_f64(pi);
    let (cj, _) = corners_f64(pj);
    ci.iter()
        .copied()
        .chain([pi.centroid.as_dvec3()])
        .map(|x| with_clipped(&cj, x, ni, |poly| contour(x, ni, poly)))
        .fold(0.0, f64::max)
}

/// One row: the entries with their replicates, the pairs culled and the rays cast. A pair with
/// value 0 is kept when it has an error bar (all rays blocked: unresolved).
fn compute_row(
    scene: &Scene,
    estimator: &dyn Estimator,
    i: usize,
) -> (Vec<(Entry, Option<Deviations>)>, u64, u64) {
    let pi = &scene.patches[i];
    if let Some(entries) = estimator.estimate_row(i) {
        let culled = culled_in_row(scene, i);
        return (entries.into_iter().map(|e| (e, None)).collect(), culled, 0);
    }
    let mut row = Vec::new();
    let (mut culled, mut rays) = (0, 0);
    for (j, pj) in scene.patches.iter().enumerate() {
        if j == i {
            continue;
        }
        if cull(pi, pj) == PairCull::Behind {
            culled += 1;
            continue;
        }
        let (entry, pair_rays) = estimate_pair(scene, estimator, i, j);
        rays += pair_rays;
        row.extend(entry);
    }
    (row, culled, rays)
}

/// Pair (i, j) as the pass stores it (none when it is 0 with no error bar), and the rays it
/// cast; the pair must pass [`cull`]. Public for `bench`, which times it on its own.
#[inline]
pub fn estimate_pair(
    scene: &Scene,
    estimator: &dyn Estimator,
    i: usize,
    j: usize,
) -> (Option<(Entry, Option<Deviations>)>, u64) {
    let e = bounded(scene, i, j, estimator.estimate(i, j));
    let kept = e.value > 0.0 || (e.value == 0.0 && e.stderr > 0.0);
    let entry = kept.then(|| (stored_entry(j, e.value, e.stderr), e.replicates));
    (entry, e.rays)
}

/// Pairs `(i, j)` of row `i` that [`cull`] rejects.
fn culled_in_row(scene: &Scene, i: usize) -> u64 {
    let pi = &scene.patches[i];
    scene
        .patches
        .iter()
        .enumerate()
        .filter(|&(j, pj)| j != i && cull(pi, pj) == PairCull::Behind)
        .count() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stored_error_bar_covers_the_f32_rounding_of_its_value() {
        // An analytic value with a quadrature error of 1e-15 loses ~1e-8 when stored as f32.
        let exact = 0.199_824_407_9_f64;
        let e = stored_entry(3, exact, 1e-15);
        assert!(((e.value as f64) - exact).abs() <= e.stderr as f64);
        assert!(e.stderr >= (f32::EPSILON as f64 * exact) as f32);
        // A Monte Carlo error bar far above the rounding is kept as it is; NaN stays NaN.
        assert_eq!(stored_entry(3, 0.2, 1e-3).stderr, 1e-3);
        assert!(stored_entry(3, 0.2, f64::NAN).stderr.is_nan());
    }
}
