//! The report's `hierarchical` series: the hierarchy at decreasing ε, its B per patch against
//! the reference's.
//!
//! The report's scene is already split into patches; each patch is an input face of the
//! hierarchy and `min_element` is set so large that no patch is split, so the hierarchy
//! solves for the same unknowns as the reference matrix and its B per patch is compared with
//! the reference solution exactly as a matrix run's is: largest relative error and
//! area-weighted relative error `Σ A_i |ΔB_i| / Σ A_i B_i` ([`crate::compare::
//! radiosity_errors`]). It has no matrix, so its F errors are absent (NaN). Its time is the
//! whole run (refinement with its ray casts, and the solves between refinement passes), since
//! the two alternate.
//!
//! ε runs over [`EPSILONS`] in its own share of the budget, a twentieth (nominally the
//! solvers' share; they run once each regardless): the next ε is skipped when the time spent
//! plus twice the last run's would exceed it (the run time grew 1.6–2.9× per decade of ε on
//! the Cornell box, so at most about 2× per half decade). The first ε always runs.

use std::time::Instant;

use super::metrics::{RunErrors, Truth};
use super::sweep::Run;
use super::{ReportError, ReportOptions};
use crate::compare::radiosity_errors;
use crate::hierarchical::{solve_scene, Settings};
use crate::raytrace::Tracer;
use crate::scene::Scene;

/// ε swept, as a fraction of the largest emitted radiosity, in half decades.
pub const EPSILONS: [f64; 7] = [1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4];

/// Fraction of the budget for the series.
pub const SHARE: f64 = 1.0 / 20.0;

/// The runs of the series, largest ε first.
///
/// # Errors
/// A hierarchical run that fails (its solve does not converge).
pub fn sweep(
    scene: &Scene,
    tracer: &Tracer,
    truth: &Truth,
    options: &ReportOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<Run>, ReportError> {
    let share = options.budget * SHARE;
    let (mut spent, mut last) = (0.0, 0.0);
    let mut runs = Vec::new();
    for epsilon in EPSILONS {
        if spent > 0.0 && spent + 2.0 * last > share {
            break;
        }
        let (run, seconds) = measure(scene, tracer, truth, options.seed, epsilon)?;
        progress(&format!(
            "{:<12} epsilon={}: {:.3} s, B area-weighted rel {:.2e}",
            run.method, run.value, run.seconds, run.errors.b_area_weighted_rel
        ));
        runs.push(run);
        (spent, last) = (spent + seconds, seconds);
    }
    Ok(runs)
}

/// One run at `epsilon`, every patch one element; the run and its wall time.
///
/// # Errors
/// The hierarchical run fails.
pub fn measure(
    scene: &Scene,
    tracer: &Tracer,
    truth: &Truth,
    seed: u64,
    epsilon: f64,
) -> Result<(Run, f64), ReportError> {
    let settings = Settings {
        epsilon,
        min_element: f32::MAX,
        seed,
        abs_tol: 0.0,
        rel_tol: 1e-10,
        ..Settings::for_scene(scene)
    };
    let start = Instant::now();
    let sol = solve_scene(scene, Some(tracer), &settings)?;
    let seconds = start.elapsed().as_secs_f64();
    let r = radiosity_errors(&truth.b, &sol.face_radiosity(), &truth.area);
    let run = Run {
        method: "hierarchical".into(),
        parameter: "epsilon",
        value: epsilon,
        points: 0,
        seconds,
        rays: sol.stats.rays,
        residual: f64::NAN,
        errors: RunErrors {
            f_max: f64::NAN,
            f_rms: f64::NAN,
            f_area_weighted: f64::NAN,
            b_max_rel: r.max_rel,
            b_area_weighted_rel: r.area_weighted_rel,
            stderr_rms: f64::NAN,
            error_rms: f64::NAN,
        },
    };
    Ok((run, seconds))
}
