//! Accuracy options shared by `formfactors` and `bake`: target error, reciprocity, and the
//! one place that turns `--method` and its settings into a form factor pass.

use anyhow::Result;
use clap::Args;

use radiosity::formfactor::{
    EstimatorError, EstimatorSettings, FormFactorStats, HemicubeOptions, Method, Pass, PassOptions,
    QuadratureOptions, SampleBudget, TargetError,
};
use radiosity::matrix::diagnostics::{closure, Closure, Reciprocity};
use radiosity::raytrace::Tracer;
use radiosity::scene::Scene;

use super::progress;

/// `--target-error`, `--min-samples`, `--max-samples`, `--reciprocity`.
#[derive(Args, Clone, Debug)]
pub struct AccuracyArgs {
    /// Refine each pair until its error bar meets E (absolute on F, or E% relative);
    /// solid-angle, projected, auto and exact-visibility only.
    #[arg(long, value_name = "E", allow_negative_numbers = true)]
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

/// An estimator's error in the command line's words: the settings named by their flags.
pub fn estimator_in_flags(e: EstimatorError) -> anyhow::Error {
    let most = radiosity::formfactor::MOST_SAMPLES;
    match e {
        EstimatorError::MinAboveMax { min, max } => {
            anyhow::anyhow!("--min-samples {min} is larger than --max-samples {max}")
        }
        EstimatorError::MaxTooLarge(n) => anyhow::anyhow!(
            "--max-samples {n} is more than the {most} samples per pair the replicates' streams hold"
        ),
        EstimatorError::NoMinSamples => anyhow::anyhow!("--min-samples must be at least 1"),
        EstimatorError::NoTarget(m) => anyhow::anyhow!(
            "--target-error needs --method solid-angle, projected, auto or exact-visibility (not {m})"
        ),
        other => other.into(),
    }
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
    (quadrature, hemicube): (QuadratureOptions, Option<HemicubeOptions>),
    skip: Option<&[bool]>,
    keep_deviations: bool,
    quiet: bool,
) -> Result<Pass> {
    let mut settings = EstimatorSettings {
        quadrature,
        ..settings(samples, seed, acc)
    };
    if let Some(h) = hemicube {
        settings.hemicube = h;
    }
    let bar = progress::bar("form factors", scene.patches.len() as u64, quiet);
    let options = PassOptions {
        reciprocity: acc.reciprocity,
        skip,
        keep_deviations,
    };
    let pass =
        radiosity::formfactor::run_pass(scene, tracer, method, &settings, options, &|| bar.inc(1))
            .map_err(estimator_in_flags)?;
    bar.finish_and_clear();
    Ok(pass)
}

/// The estimator settings of the arguments (the library checks them: see
/// [`radiosity::formfactor::check_settings`]).
pub fn settings(samples: u32, seed: u64, acc: &AccuracyArgs) -> EstimatorSettings {
    let mut s = EstimatorSettings::new(samples, seed);
    if let Some(t) = acc.target_error {
        s.budget = SampleBudget {
            samples,
            target: Some(t),
            min_samples: acc.min_samples,
            max_samples: acc.max_samples,
        };
    }
    s
}

/// Summary lines on shaft culling, target error, reciprocity and closure.
pub fn print_accuracy(pass: &Pass, acc: &AccuracyArgs) {
    print_accuracy_of(
        &pass.stats,
        pass.reciprocity_sigmas,
        closure(&pass.matrix),
        acc,
    );
}

/// [`print_accuracy`] from the pass's counts, its largest reciprocity violation and its
/// row-sum report (also as reduced over the ranks of an MPI job).
pub fn print_accuracy_of(
    s: &FormFactorStats,
    reciprocity_sigmas: Option<f64>,
    closure: Option<Closure>,
    acc: &AccuracyArgs,
) {
    if !s.embree_scene {
        say!("embree       no scene built: no occlusion rays (shafts and contours only)");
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
    if let Some(r) = reciprocity_sigmas {
        let note = if acc.reciprocity == Reciprocity::Average {
            " (before averaging)"
        } else {
            ""
        };
        say!("reciprocity  largest violation {r:.2} error bars{note}");
    }
    if let Some(c) = closure {
        say!(
            "closure      row sums in [{:.6}, {:.6}]; if the scene is closed, farthest from 1: row {} at {:.2} error bars",
            c.min_sum, c.max_sum, c.worst_row, c.worst_sigmas
        );
    }
}
