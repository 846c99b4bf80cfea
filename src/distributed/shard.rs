//! Which rows each rank computes: contiguous row ranges of about equal estimated cost.
//!
//! The cost model is static, in units of one occlusion ray: a row of `i` costs one cull test
//! per other patch ([`CULL_COST`] rays each) plus, for every pair that passes culling, the
//! method's point pairs ([`pair_cost`]). How many pairs of a row pass culling is counted over
//! at most [`SAMPLED_COLUMNS`] columns spread evenly across the scene and scaled to `n`, so
//! the model costs `O(n · 1024)` cull tests (over the rank's threads) and every rank computes the same shards from the same scene.
//! It knows nothing of occlusion: a pair solved without rays (empty shaft) is charged as many
//! rays as one that is traced, and a target error's refinement is charged its start only.
//!
//! The shards never change the output: every row is a pure function of the scene, the row
//! and the settings, so they only balance the ranks' time.

use std::ops::Range;

use rayon::prelude::*;

use crate::formfactor::{cull, samples_per_pair, Method, PairCull};
use crate::scene::Scene;

/// Columns sampled per row to estimate how many of its pairs pass culling.
pub const SAMPLED_COLUMNS: usize = 1024;

/// Cost of culling one pair, in rays (a few plane distances against a BVH traversal).
pub const CULL_COST: f64 = 0.05;

/// Cost of one pair that passes culling, in rays: the method's point pairs per pair, at least
/// one (the analytic contour integral, the hemicube's rasterisation of one patch).
pub fn pair_cost(method: Method, samples: u32) -> f64 {
    match method {
        Method::Analytic | Method::Hemicube => 1.0,
        _ => f64::from(samples_per_pair(method, samples).max(1)),
    }
}

/// The estimated cost of every row of `scene` (see the module's model).
pub fn row_costs(scene: &Scene, method: Method, samples: u32) -> Vec<f64> {
    let n = scene.patches.len();
    let stride = n.div_ceil(SAMPLED_COLUMNS).max(1);
    let per_pair = pair_cost(method, samples);
    let others = n.saturating_sub(1) as f64;
    // Rows in parallel; each row's cost depends on that row alone, so the costs (and the
    // shards) are the same for any thread count.
    (0..n)
        .into_par_iter()
        .map(|i| {
            let pi = &scene.patches[i];
            let (mut seen, mut kept) = (0usize, 0usize);
            for j in (0..n).step_by(stride).filter(|&j| j != i) {
                seen += 1;
                if cull(pi, &scene.patches[j]) == PairCull::Keep {
                    kept += 1;
                }
            }
            let kept_share = if seen == 0 {
                0.0
            } else {
                kept as f64 / seen as f64
            };
            others * (CULL_COST + kept_share * per_pair)
        })
        .collect()
}

/// Splits rows `0..costs.len()` into `parts` contiguous ranges in order, rank `r` taking
/// the rows whose cost prefix (at the row's middle) falls in `[r, r + 1) · total / parts`;
/// so no part exceeds its share by more than one row's cost. Parts may be empty (more ranks
/// than rows). With `parts == 0` there is nothing to split into: no ranges.
pub fn partition(costs: &[f64], parts: usize) -> Vec<Range<usize>> {
    if parts == 0 {
        return Vec::new();
    }
    let total: f64 = costs.iter().sum();
    let mut bounds = Vec::with_capacity(parts + 1);
    bounds.push(0);
    let mut prefix = 0.0;
    let mut row = 0;
    for r in 1..parts {
        let cut = total * r as f64 / parts as f64;
        while row < costs.len() && prefix + costs[row] / 2.0 < cut {
            prefix += costs[row];
            row += 1;
        }
        bounds.push(row);
    }
    bounds.push(costs.len());
    bounds.windows(2).map(|w| w[0]..w[1]).collect()
}

/// The rows a rank does not compute: `skip` for the pass over `owned`.
pub fn skip_outside(n: usize, owned: &Range<usize>) -> Vec<bool> {
    (0..n).map(|i| !owned.contains(&i)).collect()
}
