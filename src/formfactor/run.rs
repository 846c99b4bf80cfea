//! A method's pass as the commands run it: the estimator built from the settings, its rows
//! computed, reciprocity measured and, if asked, averaged.

use super::{
    build_estimator_for, compute_rows_keeping, samples_per_pair, EstimatorError, EstimatorSettings,
    FormFactorStats, Method,
};
use crate::matrix::diagnostics::{average_reciprocal, reciprocity_violation, Reciprocity};
use crate::matrix::FormFactorMatrix;
use crate::raytrace::Tracer;
use crate::scene::Scene;

/// A form factor pass as asked: matrix, statistics, samples per pair used (hemicubes per
/// patch for the hemicube).
pub struct Pass {
    pub matrix: FormFactorMatrix,
    pub stats: FormFactorStats,
    pub samples: u32,
    /// Worst reciprocity violation before any averaging, in error bars (none when rows were
    /// skipped: a skipped row would read as a violation of every pair in it).
    pub reciprocity_sigmas: Option<f64>,
}

/// How to run a pass besides the method and its settings.
#[derive(Clone, Copy, Debug, Default)]
pub struct PassOptions<'a> {
    /// `--reciprocity`: keep the estimates, or average `A_i F_ij` with `A_j F_ji`.
    pub reciprocity: Reciprocity,
    /// Rows not needed (`skip[i]`); ignored when averaging, which needs every row.
    pub skip: Option<&'a [bool]>,
    /// Keep every entry's replicates in the matrix (for the radiosity's error bar).
    pub keep_deviations: bool,
}

/// Builds the estimator of `method` (without a tracer only the methods
/// [`super::needs_tracer`] exempts can run) and runs it over every pair, calling `row_done`
/// once per row.
///
/// # Errors
/// Settings the estimator refuses ([`EstimatorError`]), before any work.
pub fn run_pass(
    scene: &Scene,
    tracer: Option<&Tracer>,
    method: Method,
    settings: &EstimatorSettings,
    options: PassOptions,
    row_done: &(dyn Fn() + Sync),
) -> Result<Pass, EstimatorError> {
    let averaging = options.reciprocity == Reciprocity::Average;
    let skip = options.skip.filter(|_| !averaging);
    let estimator = build_estimator_for(method, scene, tracer, settings)?;
    // Averaging needs both entries' replicates to keep the row sums' replicates.
    let keep = options.keep_deviations || averaging;
    let (mut matrix, stats) = compute_rows_keeping(scene, estimator.as_ref(), skip, keep, row_done);
    let area = scene.areas();
    let reciprocity_sigmas = match stats.rows_skipped {
        0 => reciprocity_violation(&matrix, &area).map(|v| v.sigmas),
        _ => None,
    };
    if averaging {
        matrix = average_reciprocal(&matrix, &area);
    }
    Ok(Pass {
        matrix,
        stats,
        samples: match method {
            Method::Hemicube => settings.hemicube.samples,
            _ => samples_per_pair(method, settings.budget.samples),
        },
        reciprocity_sigmas,
    })
}
