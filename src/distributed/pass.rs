//! The pass on one rank: its shard of rows computed with all its threads, and the counts of
//! every rank reduced so that each rank holds the statistics of the whole pass.

use std::ops::Range;

use mpi::collective::SystemOperation;
use mpi::traits::CommunicatorCollectives;

use super::shard::{partition, row_costs, skip_outside};
use super::{agree, DistributedError, World};
use crate::formfactor::{
    build_estimator_for, compute_rows_keeping, EstimatorSettings, FormFactorMatrix,
    FormFactorStats, Method, PassOptions,
};
use crate::raytrace::Tracer;
use crate::scene::Scene;

/// One rank's part of the pass: its rows, and what the whole pass did.
pub struct RankPass {
    /// `n × n`, with entries in the rows `shards[rank]` only.
    pub matrix: FormFactorMatrix,
    /// Every rank's row range, in rank order (the same on every rank).
    pub shards: Vec<Range<usize>>,
    /// Statistics of the whole pass (reduced over the ranks).
    pub stats: FormFactorStats,
    /// Row sums and error bars of the whole matrix.
    pub summary: RowSummary,
    /// Seconds this rank spent on its rows, per rank (gathered).
    pub rank_seconds: Vec<f64>,
}

/// What a run's summary says about the whole matrix, reduced over the ranks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowSummary {
    pub nnz: u64,
    pub min_row_sum: f64,
    pub max_row_sum: f64,
    pub max_stderr: f64,
    /// Sum and count of the finite error bars (for their mean).
    pub stderr_sum: f64,
    pub stderr_count: u64,
    /// Bytes of the largest rank's matrix.
    pub max_rank_bytes: u64,
}

impl RowSummary {
    pub fn mean_stderr(&self) -> f64 {
        match self.stderr_count {
            0 => 0.0,
            c => self.stderr_sum / c as f64,
        }
    }
}

/// Runs `method` over the rows of this rank's shard (shards by [`row_costs`]) and reduces
/// the statistics; the rows `options.skip` flags are left out (they cost nothing in the
/// sharding and count as skipped). `options.reciprocity` must be `Keep` (averaging needs
/// both rows of a pair on one rank). `row_done` is called once per row of the whole matrix
/// (skipped rows included), on this rank. A collective: every rank calls it with the same
/// inputs.
///
/// # Errors
/// Settings an estimator refuses, on any rank (every rank returns it).
pub fn run_rank_pass(
    world: &World,
    scene: &Scene,
    tracer: Option<&Tracer>,
    method: Method,
    settings: &EstimatorSettings,
    options: PassOptions,
    row_done: &(dyn Fn() + Sync),
) -> Result<RankPass, DistributedError> {
    let n = scene.patches.len();
    let left_out = |i: usize| {
        options
            .skip
            .is_some_and(|s| s.get(i).copied().unwrap_or(false))
    };
    let mut costs = row_costs(scene, method, settings.budget.samples);
    for (i, c) in costs.iter_mut().enumerate() {
        if left_out(i) {
            *c = 0.0;
        }
    }
    let shards = partition(&costs, world.size());
    let owned = shards[world.rank()].clone();
    let estimator = agree(world, build_estimator_for(method, scene, tracer, settings))?;
    let mut skip = skip_outside(n, &owned);
    for (i, s) in skip.iter_mut().enumerate() {
        *s |= left_out(i);
    }
    let (matrix, local) = compute_rows_keeping(
        scene,
        estimator.as_ref(),
        Some(&skip),
        options.keep_deviations,
        row_done,
    );
    let mut stats = reduce_stats(world, &local);
    stats.rows_skipped = (0..n).filter(|&i| left_out(i)).count() as u64;
    let summary = reduce_summary(world, &matrix, &owned);
    let mut rank_seconds = vec![0.0f64; world.size()];
    world
        .comm()
        .all_gather_into(&local.seconds, &mut rank_seconds[..]);
    Ok(RankPass {
        matrix,
        shards,
        stats,
        summary,
        rank_seconds,
    })
}

/// The statistics of the whole pass from each rank's: counts summed, the largest error bar
/// and the time (the slowest rank's) maximised. The rows each rank skipped are the other
/// ranks' rows, so none is skipped in the whole pass. A collective.
pub fn reduce_stats(world: &World, s: &FormFactorStats) -> FormFactorStats {
    let comm = world.comm();
    let counts = [
        s.culled,
        s.nonzero,
        s.unresolved,
        s.rays,
        s.unoccluded_without_rays,
        s.assumed_unoccluded,
        s.area_sampled,
        s.target_pairs,
        s.target_met,
    ];
    let mut sums = [0u64; 9];
    comm.all_reduce_into(&counts[..], &mut sums[..], SystemOperation::sum());
    let maxima = [s.largest_stderr_left, s.seconds];
    let mut max = [0.0f64; 2];
    comm.all_reduce_into(&maxima[..], &mut max[..], SystemOperation::max());
    let [culled, nonzero, unresolved, rays, unoccluded_without_rays, assumed_unoccluded, area_sampled, target_pairs, target_met] =
        sums;
    FormFactorStats {
        pairs: s.pairs,
        culled,
        nonzero,
        unresolved,
        rays,
        seconds: max[1],
        unoccluded_without_rays,
        assumed_unoccluded,
        area_sampled,
        target_pairs,
        target_met,
        largest_stderr_left: max[0],
        rows_skipped: 0,
        embree_scene: s.embree_scene,
    }
}

/// Row sums and error bars of the rows `owned` of `matrix`, reduced over the ranks.
fn reduce_summary(world: &World, matrix: &FormFactorMatrix, owned: &Range<usize>) -> RowSummary {
    let comm = world.comm();
    let sums = owned.clone().map(|i| matrix.row_sum(i));
    let (lo, hi) = sums.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let finite = owned
        .clone()
        .flat_map(|i| matrix.row(i).2.iter().copied())
        .filter(|s| s.is_finite());
    let (mut ssum, mut scount, mut smax) = (0.0f64, 0u64, 0.0f64);
    for s in finite {
        ssum += f64::from(s);
        scount += 1;
        smax = smax.max(f64::from(s));
    }
    let nnz = owned
        .clone()
        .map(|i| matrix.row(i).0.len() as u64)
        .sum::<u64>();
    let mut max = [0.0f64; 3];
    comm.all_reduce_into(
        &[hi, smax, matrix.memory_bytes() as f64][..],
        &mut max[..],
        SystemOperation::max(),
    );
    let mut min = 0.0f64;
    comm.all_reduce_into(&lo, &mut min, SystemOperation::min());
    let mut sum = [0.0f64; 1];
    comm.all_reduce_into(&[ssum][..], &mut sum[..], SystemOperation::sum());
    let mut counts = [0u64; 2];
    comm.all_reduce_into(&[scount, nnz][..], &mut counts[..], SystemOperation::sum());
    RowSummary {
        nnz: counts[1],
        min_row_sum: min,
        max_row_sum: max[0],
        max_stderr: max[1],
        stderr_sum: sum[0],
        stderr_count: counts[0],
        max_rank_bytes: max[2] as u64,
    }
}
