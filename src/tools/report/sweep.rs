//! The runs of a report: each Monte Carlo estimator at doubling sample counts, the hemicube
//! at doubling resolutions, each solver on the reference matrix.
//!
//! A run's time is the wall time of its form factor pass only (solving for B to measure its
//! error is not counted). The budget is split in shares: a quarter to each Monte Carlo
//! estimator, a fifth to the hemicube (a third of that per number of sample points), the rest
//! nominally to the solvers (which run once each). Within a share, the next run is skipped
//! when the time spent plus the last run's time × its growth factor (2 per doubling of
//! samples, 4 per doubling of R) would exceed the share; 2¹⁶ samples and R = 1024 end a
//! sweep regardless. The first run of every sweep always runs.

use serde::Serialize;

use super::metrics::{RunErrors, Truth};
use super::{ReportError, ReportOptions};
use crate::formfactor::{build_estimator, compute, compute_hemicube, samples_per_pair};
use crate::formfactor::{EstimatorSettings, FormFactorMatrix, HemicubeOptions, Method};
use crate::raytrace::Tracer;
use crate::scene::Scene;
use crate::solve::{solve_rgb, IterationRecord, SolverKind};
use crate::tools::compare::radiosity_errors;

/// The Monte Carlo estimators swept.
pub const MONTE_CARLO: [Method; 3] = [Method::Area, Method::SolidAngle, Method::Projected];
/// Largest sample count per pair.
pub const MAX_SAMPLES: u32 = 1 << 16;
/// Hemicube resolutions and sample points swept.
pub const RESOLUTIONS: [u32; 7] = [16, 32, 64, 128, 256, 512, 1024];
pub const HEMICUBE_POINTS: [u32; 3] = [1, 4, 16];

/// One measured run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Run {
    /// `area`, `solid-angle`, `projected`, `hemicube`, `hierarchical` or a solver's name.
    pub method: String,
    /// What was varied: `samples`, `resolution`, `epsilon` or `iterations`.
    pub parameter: &'static str,
    pub value: f64,
    /// Hemicube sample points per patch (0 for other methods).
    pub points: u32,
    pub seconds: f64,
    pub rays: u64,
    /// Solvers: the final true residual `‖e − (I − RF) b‖∞` (NaN for form factor runs).
    pub residual: f64,
    pub errors: RunErrors,
}

/// Residual and time of every iteration of one solver on the reference matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverHistory {
    pub solver: &'static str,
    /// Channel 0's iterations (the others are similar or scaled copies).
    pub history: Vec<IterationRecord>,
    /// The solver's error, if it did not converge.
    pub failure: Option<String>,
    /// Errors of its B against the reference solution (Gauss–Seidel to 1e-10).
    pub b_max_rel: f64,
    pub b_area_weighted_rel: f64,
}

/// Runs the Monte Carlo and hemicube sweeps.
///
/// # Errors
/// An estimator or hemicube setting the engine rejects (not expected for the fixed sweep).
pub fn sweep(
    scene: &Scene,
    tracer: &Tracer,
    truth: &Truth,
    options: &ReportOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<Run>, ReportError> {
    let mut runs = Vec::new();
    for method in MONTE_CARLO {
        let share = options.budget / 4.0;
        let (mut spent, mut last, mut samples, mut used) = (0.0, 0.0, 1u32, 0u32);
        while samples <= MAX_SAMPLES && (spent == 0.0 || spent + 2.0 * last <= share) {
            // Counts below the replicate count round up to it: run each real count once.
            let actual = samples_per_pair(method, samples);
            if actual == used {
                samples *= 2;
                continue;
            }
            used = actual;
            let s = EstimatorSettings::new(samples, options.seed);
            let est = build_estimator(method, scene, tracer, &s)?;
            let (f, stats) = compute(scene, est.as_ref(), &|| {});
            runs.push(measured(
                truth,
                &f,
                method.to_string(),
                "samples",
                f64::from(actual),
                0,
                stats.seconds,
                stats.rays,
            ));
            progress(&line(runs.last()));
            (spent, last) = (spent + stats.seconds, stats.seconds);
            samples *= 2;
        }
    }
    for points in HEMICUBE_POINTS {
        let share = options.budget / 5.0 / HEMICUBE_POINTS.len() as f64;
        let (mut spent, mut last) = (0.0, 0.0);
        for resolution in RESOLUTIONS {
            if spent > 0.0 && spent + 4.0 * last > share {
                break;
            }
            let o = HemicubeOptions {
                resolution,
                samples: points,
                seed: options.seed,
                ..HemicubeOptions::default()
            };
            let (f, stats) = compute_hemicube(scene, &o, &|| {})?;
            runs.push(measured(
                truth,
                &f,
                "hemicube".into(),
                "resolution",
                f64::from(resolution),
                points,
                stats.seconds,
                0,
            ));
            progress(&line(runs.last()));
            (spent, last) = (spent + stats.seconds, stats.seconds);
        }
    }
    Ok(runs)
}

#[allow(clippy::too_many_arguments)]
fn measured(
    truth: &Truth,
    f: &FormFactorMatrix,
    method: String,
    parameter: &'static str,
    value: f64,
    points: u32,
    seconds: f64,
    rays: u64,
) -> Run {
    Run {
        method,
        parameter,
        value,
        points,
        seconds,
        rays,
        residual: f64::NAN,
        errors: truth.measure(f),
    }
}

fn line(run: Option<&Run>) -> String {
    run.map_or(String::new(), |r| {
        format!(
            "{:<12} {}={}{}: {:.3} s, |dF| max {:.2e}, rms {:.2e}",
            r.method,
            r.parameter,
            r.value,
            if r.points > 0 {
                format!(" points={}", r.points)
            } else {
                String::new()
            },
            r.seconds,
            r.errors.f_max,
            r.errors.f_rms
        )
    })
}

/// Every solver on the reference matrix under the same stopping rule (a true residual of at
/// most 1e-12 of the channel's largest emitted radiosity), so the rows compare like with
/// like; records the residual per iteration (channel 0).
pub fn solvers(reference: &FormFactorMatrix, truth: &Truth) -> Vec<SolverHistory> {
    let params = truth.params(1e-12);
    SolverKind::ALL
        .iter()
        .map(|kind| {
            let solver = kind.solver();
            let mut history = Vec::new();
            let result = solve_rgb(
                reference,
                &truth.area,
                &truth.rho,
                &truth.e,
                solver.as_ref(),
                &params,
                &mut |c, r| {
                    if c == 0 {
                        history.push(*r);
                    }
                },
            );
            let (b_max_rel, b_area_weighted_rel) = match &result {
                Ok(sol) => {
                    let r = radiosity_errors(&truth.b, &sol.b, &truth.area);
                    (r.max_rel, r.area_weighted_rel)
                }
                Err(_) => (f64::NAN, f64::NAN),
            };
            SolverHistory {
                solver: kind.name(),
                history,
                failure: result.err().map(|e| e.to_string()),
                b_max_rel,
                b_area_weighted_rel,
            }
        })
        .collect()
}

/// The solver runs as rows of `runs.csv`: iterations, seconds and the error of B against the
/// reference solution (F errors are those of the reference itself: 0); `residual` is the
/// true residual of the last iteration.
pub fn solver_runs(solvers: &[SolverHistory]) -> Vec<Run> {
    solvers
        .iter()
        .map(|s| {
            let last = s.history.last();
            Run {
                method: s.solver.to_string(),
                parameter: "iterations",
                value: last.map_or(0.0, |r| r.iteration as f64),
                points: 0,
                seconds: last.map_or(0.0, |r| r.seconds),
                rays: 0,
                residual: last.map_or(f64::NAN, |r| r.residual),
                errors: RunErrors {
                    b_max_rel: s.b_max_rel,
                    b_area_weighted_rel: s.b_area_weighted_rel,
                    stderr_rms: f64::NAN,
                    error_rms: f64::NAN,
                    ..RunErrors::default()
                },
            }
        })
        .collect()
}
