//! Solve stress: the furnace (closed box, ρ → 1) and emission over twelve decades.
//!
//! Furnace: a closed unit box with the same `e` and `ρ` on every face has `B = e/(1 − ρ)`
//! exactly, provided every row of F sums to exactly 1. Its form factors come from `auto`
//! (each face sees the others through an empty shaft, so they are analytic), but their row
//! sums are 1 only to the quadrature error and the f32 storage (≈10⁻⁸), which `1/(1 − ρ)`
//! amplifies by 10⁴ at ρ = 0.9999. So this case normalises each row explicitly: entries are
//! divided by their row sum and rounded to multiples of 2⁻²⁴ (exact in f32), with the last
//! entry taking up the remainder, so that the stored row sums to 1 exactly. The
//! unnormalised row sums are reported in the note. The case tests the solver, which
//! [`solve_choosing`] picks: Gauss–Seidel first, conjugate gradients when it does not
//! converge within 10,000 iterations, and the row says which one did.

use super::{scenes, StressError, StressRow};
use crate::formfactor::{
    build_estimator, compute, Entry, EstimatorSettings, FormFactorMatrix, Method,
};
use crate::raytrace::Tracer;
use crate::scene::Scene;
use crate::solve::{Cg, GaussSeidel, SolveError, SolveParams, Solver, Start, System};

/// The outcome of one furnace solve.
#[derive(Clone, Debug, PartialEq)]
pub struct FurnaceResult {
    pub rho: f64,
    pub exact: f64,
    /// Largest relative error over the faces.
    pub worst_relative: f64,
    pub solver: String,
    /// Largest `|row sum − 1|` before normalisation.
    pub raw_row_error: f64,
}

impl FurnaceResult {
    pub fn row(&self) -> StressRow {
        StressRow {
            case: format!("furnace ρ = {}", self.rho),
            method: "auto".into(),
            exact: self.exact,
            estimate: self.exact * (1.0 + self.worst_relative),
            stderr: 1e-6 * self.exact,
            sigmas: self.worst_relative / 1e-6,
            pass: self.worst_relative <= 1e-6,
            note: format!(
                "{}; rows normalised (raw |Σ F − 1| ≤ {:.1e})",
                self.solver, self.raw_row_error
            ),
        }
    }
}

/// F of `scene` by `auto`.
fn auto_matrix(scene: &Scene) -> Result<FormFactorMatrix, StressError> {
    let tracer = Tracer::new(scene)?;
    let est = build_estimator(
        Method::Auto,
        scene,
        &tracer,
        &EstimatorSettings::new(1024, 0),
    )?;
    Ok(compute(scene, est.as_ref(), &|| {}).0)
}

/// Rows scaled to sum to exactly 1 in f64 from f32 entries (see the module doc).
pub fn normalise_rows(m: &FormFactorMatrix) -> FormFactorMatrix {
    let q = (1u64 << 24) as f64;
    let rows = (0..m.n())
        .map(|i| {
            let s = m.row_sum(i);
            let mut row: Vec<Entry> = m.row_entries(i).collect();
            let mut acc = 0.0;
            let last = row.len().saturating_sub(1);
            for (k, e) in row.iter_mut().enumerate() {
                let v = if k == last {
                    1.0 - acc
                } else {
                    (e.value as f64 / s * q).round() / q
                };
                acc += v;
                e.value = v as f32;
            }
            row
        })
        .collect();
    FormFactorMatrix::from_rows(rows)
}

/// Solves one grey channel of `scene` with F = `m` to a true residual of at most `tol`
/// (absolute): Gauss–Seidel, else CG; returns B and which solver converged (with its
/// iterations).
pub fn solve_choosing(
    scene: &Scene,
    m: &FormFactorMatrix,
    tol: f64,
) -> Result<(Vec<f64>, String), StressError> {
    let area: Vec<f64> = scene.patches.iter().map(|p| p.area).collect();
    let rho: Vec<f64> = scene
        .patches
        .iter()
        .map(|p| p.reflectance[0] as f64)
        .collect();
    let pi = std::f64::consts::PI;
    let e: Vec<f64> = scene
        .patches
        .iter()
        .map(|p| pi * p.emission[0] as f64)
        .collect();
    let sys = System::new(m, &area, &rho, &e);
    let params = SolveParams {
        abs_tol: tol,
        rel_tol: 0.0,
        max_iters: 10_000,
        start: Start::Emission,
    };
    let mut tried = Vec::new();
    let solvers: [&dyn Solver; 2] = [&GaussSeidel, &Cg];
    let mut last_err = None;
    for s in solvers {
        match s.solve(&sys, &params, &mut |_| {}) {
            Ok(info) => {
                tried.push(format!(
                    "{} converged in {} iterations",
                    s.name(),
                    info.iterations
                ));
                return Ok((info.b, tried.join(", ")));
            }
            Err(err @ SolveError::NoConvergence { .. }) => {
                tried.push(format!("{} did not converge", s.name()));
                last_err = Some(err);
            }
            Err(err) => return Err(err.into()),
        }
    }
    Err(last_err.map_or_else(
        || {
            StressError::Solve(SolveError::Diverged {
                solver: "none",
                iterations: 0,
            })
        },
        StressError::Solve,
    ))
}

/// The furnace at reflectance `rho` with emitted radiance 1 (E = π).
pub fn furnace(rho: f64) -> Result<FurnaceResult, StressError> {
    let scene = scenes::closed_box(rho as f32, 1.0);
    let raw = auto_matrix(&scene)?;
    let raw_row_error = (0..raw.n())
        .map(|i| (raw.row_sum(i) - 1.0).abs())
        .fold(0.0, f64::max);
    let m = normalise_rows(&raw);
    // ρ as stored (f32) is what the solver sees.
    let rho_s = scene.patches[0].reflectance[0] as f64;
    let e = std::f64::consts::PI;
    let exact = e / (1.0 - rho_s);
    let (b, solver) = solve_choosing(&scene, &m, 1e-10 * e)?;
    let worst_relative = b
        .iter()
        .map(|v| (v / exact - 1.0).abs())
        .fold(0.0, f64::max);
    Ok(FurnaceResult {
        rho,
        exact,
        worst_relative,
        solver,
        raw_row_error,
    })
}

/// Two closed boxes emitting radiance 10⁶ and 10⁻⁶ (ρ = 0.5), F unnormalised: each box is a
/// furnace, `B = 2E`, and the dim box must come out right next to the bright one. The solve
/// tolerance is relative to the SMALLEST emission (an absolute tolerance scaled to the
/// largest would stop before the dim box has converged).
pub fn two_box_range() -> Result<Vec<StressRow>, StressError> {
    let (hi, lo) = (1e6f32, 1e-6f32);
    let scene = scenes::two_boxes(hi, lo);
    let m = auto_matrix(&scene)?;
    let pi = std::f64::consts::PI;
    let (b, solver) = solve_choosing(&scene, &m, 1e-9 * pi * lo as f64)?;
    let rows = [(0..6, hi, "bright"), (6..12, lo, "dim")].map(|(r, radiance, label)| {
        let exact = 2.0 * pi * radiance as f64;
        let worst = r
            .clone()
            .map(|k| b[k])
            .max_by(|a, c| (a / exact - 1.0).abs().total_cmp(&(c / exact - 1.0).abs()))
            .unwrap_or(f64::NAN);
        let rel = (worst / exact - 1.0).abs();
        StressRow {
            case: format!("emission 1e-6..1e6: {label} box B"),
            method: "auto".into(),
            exact,
            estimate: worst,
            stderr: 1e-5 * exact,
            sigmas: rel / 1e-5,
            pass: rel <= 1e-5,
            note: solver.clone(),
        }
    });
    Ok(rows.to_vec())
}
