//! The full-matrix bake across the ranks of an MPI job: the library's bake pipeline with the
//! form factor pass sharded ([`run_rank_pass`]) and the solve on the distributed operator
//! ([`ShardOperator`]); rank 0 renders.
//!
//! Every rank loads the scene and builds its Embree scene (the pass traces rays against the
//! whole scene), computes its shard of rows, and solves with Jacobi or CG, gathering the
//! iterate per product, so every rank ends with the whole radiosity, bit-identical to one
//! process. Rank 0 alone renders the image and returns the [`Baked`] to write; the others
//! return `None`. The error bar of `B` propagates each rank's rows' replicates and gathers
//! the rest per iteration, as the solve does.

use std::ops::Range;

use super::operator::{MpiSplit, ShardOperator, Traffic};
use super::pass::run_rank_pass;
use super::{agree, DistributedError, World};
use crate::bake::{
    add_error_bar, finish, light, prepare, wants_stderr, BakeConfig, Baked, Found, Observer,
};
use crate::formfactor::PassOptions;
use crate::matrix::diagnostics::Reciprocity;
use crate::matrix::FormFactorMatrix;
use crate::solve::{row_sum_violations, RowSplit, RowSumViolation};

/// What the bake of one rank did, besides the bake itself.
pub struct RankBake {
    /// The finished bake, on rank 0.
    pub baked: Option<Baked>,
    /// Every rank's rows, in rank order.
    pub shards: Vec<Range<usize>>,
    /// Seconds each rank spent on its rows.
    pub rank_seconds: Vec<f64>,
    /// The largest rank's matrix, in bytes.
    pub max_rank_bytes: u64,
    /// What the solve's collectives moved, on this rank.
    pub gathers: u64,
    pub gathered_bytes: u64,
    pub exchanged_bytes: u64,
}

/// Why a configuration cannot be baked across ranks (every rank refuses it the same way).
#[derive(Debug, thiserror::Error)]
pub enum NotDistributable {
    #[error(
        "the {0} solver updates one patch at a time: across ranks use the jacobi or cg solver"
    )]
    Solver(crate::solve::SolverKind),
    #[error(
        "averaging reciprocity needs both rows of every pair on one rank: run it in one process"
    )]
    Reciprocity,
}

/// Refuses what the distributed bake does not do.
///
/// # Errors
/// A solver that sweeps patch by patch, reciprocity averaging.
pub fn check_distributable(config: &BakeConfig) -> Result<(), NotDistributable> {
    if !config.solve.solver.runs_split() {
        return Err(NotDistributable::Solver(config.solve.solver));
    }
    if config.reciprocity == Reciprocity::Average {
        return Err(NotDistributable::Reciprocity);
    }
    Ok(())
}

/// Bakes `config` as one rank of the job. A collective: every rank calls it with the same
/// configuration; if any rank fails, every rank returns that rank's error.
///
/// # Errors
/// As [`crate::bake::bake`], and [`NotDistributable`], from whichever rank failed first.
pub fn bake(
    world: &World,
    config: &BakeConfig,
    observer: &dyn Observer,
) -> Result<RankBake, DistributedError> {
    agree(world, check_distributable(config))?;
    let prepared = agree(world, prepare(config, observer))?;
    let scene = &prepared.scene;
    let want_stderr =
        wants_stderr(config) && config.estimator_method() != crate::formfactor::Method::Hemicube;
    let black: Vec<bool> = scene
        .patches
        .iter()
        .map(crate::scene::Patch::is_black)
        .collect();
    observer.rows_start(scene.patches.len() as u64);
    let pass = run_rank_pass(
        world,
        scene,
        Some(&prepared.tracer),
        config.estimator_method(),
        &config.estimator,
        PassOptions {
            skip: Some(&black),
            keep_deviations: want_stderr,
            ..PassOptions::default()
        },
        &|| observer.row_done(),
    )?;
    observer.rows_end();
    let mut pass = pass;
    let covered = crate::bake::uncover(config, scene, &prepared.tracer, &mut pass.matrix);
    let split = MpiSplit::new(world, pass.shards.clone());
    let violations = gather_violations(&split, &pass.matrix);
    let operator = ShardOperator::new(&pass.matrix, &split);
    let mut lit = agree(world, light(config, scene, &operator, observer))?;
    if wants_stderr(config) {
        add_error_bar(config, scene, &operator, &pass.matrix, &mut lit);
    }
    let Traffic {
        gathers,
        gathered_bytes,
        exchanged_bytes,
    } = split.traffic();
    let mut out = RankBake {
        baked: None,
        shards: pass.shards.clone(),
        rank_seconds: pass.rank_seconds.clone(),
        max_rank_bytes: pass.summary.max_rank_bytes,
        gathers: gathers.load(std::sync::atomic::Ordering::Relaxed),
        gathered_bytes: gathered_bytes.load(std::sync::atomic::Ordering::Relaxed),
        exchanged_bytes: exchanged_bytes.load(std::sync::atomic::Ordering::Relaxed),
    };
    if world.rank() == 0 {
        let found = Found {
            form_factors: pass.stats,
            row_sum_violations: violations,
            covered,
        };
        out.baked = Some(finish(config, prepared, found, lit));
    }
    Ok(out)
}

/// The rows of the whole matrix summing above 1 by more than 4 error bars, in row order, on
/// every rank (each rank checks its own rows).
fn gather_violations(split: &MpiSplit, matrix: &FormFactorMatrix) -> Vec<RowSumViolation> {
    let own = split.owned();
    let mine: Vec<f64> = row_sum_violations(matrix, 4.0)
        .into_iter()
        .filter(|v| own.contains(&v.row))
        .flat_map(|v| [v.row as f64, v.sum, v.stderr])
        .collect();
    // Each rank's count first, so the gathered vector can be sized.
    let mut counts = vec![0.0; split.shards().len()];
    split.all_gather(&[mine.len() as f64], &mut counts);
    let total = counts.iter().map(|&c| c as usize).sum();
    let mut all = vec![0.0; total];
    split.all_gather(&mine, &mut all);
    all.chunks_exact(3)
        .map(|v| RowSumViolation {
            row: v[0] as usize,
            sum: v[1],
            stderr: v[2],
        })
        .collect()
}
