//! Accuracy options shared by `formfactors` and `bake`: target error, reciprocity, and the
//! one place that turns `--method` and its settings into a form factor pass.

use anyhow::{bail, Result};
use clap::Args;

use radiosity::formfactor::{
    build_estimator, build_estimator_without_tracer, compute_rows_keeping, samples_per_pair,
    EstimatorSettings, FormFactorMatrix, FormFactorStats, Method, QuadratureOptions, SampleBudget,
    TargetError,
};
use radiosity::matrix::diagnostics::{
    average_reciprocal, closure, reciprocity_violation, Reciprocity,
};
use radiosity::raytrace::Tracer;
use radiosity::scene::Scene;

use super::progress;

/// `--target-error`, `--min-samples`, `--max-samples`, `--reciprocity`.
#[derive(Args, Clone, Debug)]
pub struct AccuracyArgs {
    /// Refine each pair until its error bar meets E (absolute on F, or E% relative);
    /// solid-angle, projected and auto only.
    #[arg(long, value_name = "E")]
    pub target_error: Option<TargetError>,
    /// With --target-error: samples per pair to start from.
    #[arg(long, value_name = "N", default_value_t = 64)]
    pub min_samples: u32,
    /// With --target-error: most samples per pair.
    #[arg(long, value_name = "N", default_value_t = 1 << 16)]
    pub max_samples: u32,
    /// keep, or average (replace A_i F_ij and A_j F_ji by their mean).
    #[arg(long, value_name = "MODE", default_value = "keep")]
    pub reciprocity: Reciprocity,
}

/// A form factor pass as asked: matrix, statistics, samples per pair used.
pub struct Pass {
    pub matrix: FormFactorMatrix,
    pub stats: FormFactorStats,
    pub samples: u32,
    /// Worst reciprocity violation before any averaging, in error bars.
    pub reciprocity_sigmas: Option<f64>,
}

/// Checks the settings, then runs `method` over all pairs (with a progress bar); without a
/// tracer only the methods [`radiosity::formfactor::needs_tracer`] exempts can run. With
/// `keep_deviations` the matrix keeps every entry's replicates (for the radiosity's error bar).
#[allow(clippy::too_many_arguments)]
pub fn run_pass(
    scene: &Scene,
    tracer: Option<&Tracer>,
    (method, samples, seed): (Method, u32, u64),
    acc: &AccuracyArgs,
    quadrature: QuadratureOptions,
    skip: Option<&[bool]>,
    keep_deviations: bool,
    quiet: bool,
) -> Result<Pass> {
    // Averaging A_i F_ij with A_j F_ji needs every row.
    let skip = skip.filter(|_| acc.reciprocity == Reciprocity::Keep);
    let mut settings = settings(method, samples, seed, acc)?;
    settings.quadrature = quadrature;
    let estimator = match tracer {
        Some(t) => build_estimator(method, scene, t, &settings)?,
        None => build_estimator_without_tracer(method, scene, &settings)?,
    };
    let bar = progress::bar("form factors", scene.patches.len() as u64, quiet);
    // Averaging needs both entries' replicates to keep the row sums' replicates.
    let keep = keep_deviations || acc.reciprocity == Reciprocity::Average;
    let (mut matrix, stats) =
        compute_rows_keeping(scene, estimator.as_ref(), skip, keep, &|| bar.inc(1));
    bar.finish_and_clear();
    let area: Vec<f64> = scene.patches.iter().map(|p| p.area).collect();
    // A skipped row would read as a violation of every pair in it.
    let reciprocity_sigmas = match stats.rows_skipped {
        0 => reciprocity_violation(&matrix, &area).map(|v| v.sigmas),
        _ => None,
    };
    if acc.reciprocity == Reciprocity::Average {
        matrix = average_reciprocal(&matrix, &area);
    }
    Ok(Pass {
        matrix,
        stats,
        samples: samples_per_pair(method, samples),
        reciprocity_sigmas,
    })
}

/// The estimator settings, with user errors as messages.
pub fn settings(
    method: Method,
    samples: u32,
    seed: u64,
    acc: &AccuracyArgs,
) -> Result<EstimatorSettings> {
    let mut s = EstimatorSettings::new(samples, seed);
    if let Some(t) = acc.target_error {
        if acc.min_samples == 0 {
            bail!("--min-samples must be at least 1");
        }
        if acc.min_samples > acc.max_samples {
            bail!(
                "--min-samples {} is larger than --max-samples {}",
                acc.min_samples,
                acc.max_samples
            );
        }
        if matches!(method, Method::Area | Method::Analytic) {
            bail!("--target-error needs --method solid-angle, projected or auto (not {method})");
        }
        s.budget = SampleBudget {
            samples,
            target: Some(t),
            min_samples: acc.min_samples,
            max_samples: acc.max_samples,
        };
    }
    Ok(s)
}

/// Summary lines on shaft culling, target error, reciprocity and closure.
pub fn print_accuracy(pass: &Pass, acc: &AccuracyArgs) {
    let s = &pass.stats;
    if !s.embree_scene {
        say!("embree       no scene built: no pair that passes culling can be occluded");
    }
    say!(
        "shafts       {} unoccluded pairs solved without rays",
        s.unoccluded_without_rays
    );
    if s.area_sampled > 0 {
        say!(
            "             {} pairs with geometry in the shaft, far apart for their size: area sampling",
            s.area_sampled
        );
    }
    if s.assumed_unoccluded > 0 {
        say!(
            "warning      {} pairs have geometry in their shaft but were treated as unoccluded (analytic): use --method auto",
            s.assumed_unoccluded
        );
    }
    if let Some(t) = acc.target_error {
        say!(
            "target       {t}: met by {} of {} pairs refined, largest error bar left {:.3e}",
            s.target_met,
            s.target_pairs,
            s.largest_stderr_left
        );
    }
    if let Some(r) = pass.reciprocity_sigmas {
        let note = if acc.reciprocity == Reciprocity::Average {
            " (before averaging)"
        } else {
            ""
        };
        say!("reciprocity  largest violation {r:.2} error bars{note}");
    }
    if let Some(c) = closure(&pass.matrix) {
        say!(
            "closure      row sums in [{:.6}, {:.6}]; if the scene is closed, farthest from 1: row {} at {:.2} error bars",
            c.min_sum, c.max_sum, c.worst_row, c.worst_sigmas
        );
    }
}
