//! Iterative solvers for the radiosity system `(I − R F) b = e`, one colour channel at a time.
//!
//! Conventions: `F_ij` is the fraction of the power leaving patch `i` that arrives at `j`
//! (rows sum to at most 1, `A_i F_ij = A_j F_ji`), `R = diag(ρ)` with `0 ≤ ρ < 1`, and every
//! vector is `f64`. Jacobi started from `b⁰ = e` is the power series `Σ_k (RF)^k e`, whose term
//! `k` is the light after `k` bounces ([`jacobi::bounce_terms`]).
//!
//! Every solver implements [`Solver`], records the true residual and the time of every
//! iteration, and returns [`SolveError::NoConvergence`] rather than a silent result when it runs
//! out of iterations. Patches with `ρ = 0` are never updated: their `b` is exactly their `e`.

mod blockmax;
pub(crate) mod cg;
mod csr;
pub(crate) mod dense;
pub mod exchange;
pub(crate) mod gauss_seidel;
pub(crate) mod jacobi;
mod kind;
mod monitor;
mod rgb;
mod rowsum;
pub(crate) mod southwell;
mod uncertainty;

pub use cg::Cg;
pub use dense::dense_solve;
pub use gauss_seidel::GaussSeidel;
pub use jacobi::{bounce_terms, truncated, Jacobi};
pub use kind::{ParseSolverKindError, SolverKind};
pub use rgb::{solve_rgb, ChannelSolve, RgbSolution};
pub use rowsum::{row_sum_violations, RowSumViolation};
pub use southwell::Southwell;
pub use uncertainty::uncertainty;

use crate::matrix::FormFactorMatrix;
use serde::{Deserialize, Serialize};

/// One colour channel of a radiosity system: form factors, areas, reflectances, emission.
#[derive(Clone, Copy, Debug)]
pub struct System<'a> {
    pub f: &'a FormFactorMatrix,
    pub area: &'a [f64],
    pub rho: &'a [f64],
    pub e: &'a [f64],
}

impl<'a> System<'a> {
    /// Bundles one channel's data, checking that every vector has one entry per patch.
    ///
    /// # Panics
    /// If `area`, `rho` or `e` is not of length `f.n()` (a programmer error).
    #[track_caller]
    pub fn new(
        f: &'a FormFactorMatrix,
        area: &'a [f64],
        rho: &'a [f64],
        e: &'a [f64],
    ) -> System<'a> {
        let sys = System { f, area, rho, e };
        sys.assert_dimensions();
        sys
    }

    /// Number of patches.
    pub fn n(&self) -> usize {
        self.f.n()
    }

    /// Asserts that every vector has one entry per patch (the fields are public, so solvers
    /// check again).
    ///
    /// # Panics
    /// On a dimension mismatch.
    #[track_caller]
    pub fn assert_dimensions(&self) {
        let n = self.f.n();
        assert!(
            self.area.len() == n && self.rho.len() == n && self.e.len() == n,
            "dimension mismatch: F is {n}×{n}, area {}, rho {}, e {}",
            self.area.len(),
            self.rho.len(),
            self.e.len()
        );
    }
}

/// The first iterate `b⁰` of a solve.
///
/// Whatever the start, patches with `ρ = 0` start (and stay) at their `e`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Start {
    /// `b⁰ = e`: Jacobi then sums the bounce series term by term.
    Emission,
    /// The same value on every patch (0.5 in the reference implementation).
    Constant(f64),
    /// `b⁰ = 0`.
    Zero,
}

/// Stopping rule and start shared by all solvers.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolveParams {
    /// Absolute tolerance, in radiosity units, on the solver's progress measure:
    /// `‖b^k − b^{k−1}‖∞` for Jacobi and Gauss–Seidel, the true residual for CG, the largest
    /// unshot radiosity for Southwell. Default `1e-10`.
    pub tol: f64,
    /// Iteration limit; each iteration costs about one pass over `F` (Southwell: `n` shots).
    /// Default `10_000`.
    pub max_iters: usize,
    /// First iterate. Default [`Start::Emission`].
    pub start: Start,
}

impl Default for SolveParams {
    fn default() -> SolveParams {
        SolveParams {
            tol: 1e-10,
            max_iters: 10_000,
            start: Start::Emission,
        }
    }
}

/// Progress of one iteration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct IterationRecord {
    /// 1-based iteration number.
    pub iteration: usize,
    /// The solver's progress measure: `‖b^k − b^{k−1}‖∞` (Jacobi, Gauss–Seidel, CG) or the
    /// largest unshot radiosity (Southwell).
    pub step: f64,
    /// True residual `‖e − (I − RF) b^k‖∞` of the current iterate.
    pub residual: f64,
    /// Seconds since the solve started.
    pub seconds: f64,
}

/// A converged solve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SolveInfo {
    /// The radiosity of every patch.
    pub b: Vec<f64>,
    /// Iterations used (0 if the start already met the tolerance).
    pub iterations: usize,
    /// Wall time of the solve.
    pub seconds: f64,
    /// True residual `‖e − (I − RF) b‖∞`, recomputed from `b` at the end.
    pub residual: f64,
    /// One record per iteration (Southwell: per `n` shots and at the end).
    pub history: Vec<IterationRecord>,
    /// Name of the solver, as [`Solver::name`].
    pub solver: &'static str,
}

/// Why a solve produced no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The iteration limit was reached before the tolerance.
    #[error(
        "{solver} did not converge in {iterations} iterations: true residual {residual:.3e}, \
         last step {step:.3e}"
    )]
    NoConvergence {
        solver: &'static str,
        iterations: usize,
        residual: f64,
        step: f64,
    },
    /// CG met a direction of non-positive curvature: the symmetrised matrix is not SPD
    /// (form factor rows summing to more than 1 can cause this).
    #[error(
        "{solver}: the symmetrised system is not positive definite (curvature {curvature:.3e} \
         at iteration {iterations}); check row_sum_violations"
    )]
    NotPositiveDefinite {
        solver: &'static str,
        iterations: usize,
        curvature: f64,
    },
    /// The solver stopped making progress before the tolerance (e.g. CG's refinement
    /// against a strongly non-reciprocal F, or a tolerance below rounding error).
    #[error("{solver} stagnated after {iterations} iterations at true residual {residual:.3e}")]
    Stagnated {
        solver: &'static str,
        iterations: usize,
        residual: f64,
    },
    /// The iterate became infinite or NaN: the system does not converge (rows of F summing
    /// well above 1?).
    #[error("{solver} diverged (non-finite iterate) at iteration {iterations}")]
    Diverged {
        solver: &'static str,
        iterations: usize,
    },
    /// An input value is out of range: `ρ ∉ [0, 1)`, a non-finite `e`, or a non-positive area
    /// for a solver that weights by area.
    #[error("invalid {what} {value} at patch {index}")]
    InvalidInput {
        what: &'static str,
        index: usize,
        value: f64,
    },
}

/// An iterative solver of one channel's radiosity system.
pub trait Solver: Sync {
    /// Short name, as accepted by [`SolverKind`]'s `FromStr`.
    fn name(&self) -> &'static str;

    /// Solves `(I − RF) b = e`, calling `progress` after every recorded iteration.
    ///
    /// # Errors
    /// [`SolveError::NoConvergence`] at the iteration limit, [`SolveError::InvalidInput`] on
    /// bad input, and solver-specific failures.
    ///
    /// # Panics
    /// On a dimension mismatch in `sys`.
    fn solve(
        &self,
        sys: &System,
        params: &SolveParams,
        progress: &mut dyn FnMut(&IterationRecord),
    ) -> Result<SolveInfo, SolveError>;
}

/// The true residual `‖e − (I − RF) b‖∞`, computed directly (one pass over `F`).
///
/// # Panics
/// If `b` or a vector of `sys` is not of length `n`.
#[track_caller]
pub fn true_residual(sys: &System, b: &[f64]) -> f64 {
    sys.assert_dimensions();
    assert!(b.len() == sys.n(), "dimension mismatch: b has {}", b.len());
    (0..sys.n())
        .map(|i| residual_at(sys, b, i))
        .fold(0.0, max_abs)
}

/// `e_i − b_i + ρ_i Σ_j F_ij b_j`.
pub(crate) fn residual_at(sys: &System, b: &[f64], i: usize) -> f64 {
    let gather = if sys.rho[i] == 0.0 {
        0.0
    } else {
        sys.rho[i] * sys.f.row_dot(i, b)
    };
    sys.e[i] - b[i] + gather
}

/// Checks `ρ ∈ [0, 1)` and finite `e` (and, with `need_area`, finite positive areas).
#[track_caller]
pub(crate) fn validate(sys: &System, need_area: bool) -> Result<(), SolveError> {
    sys.assert_dimensions();
    let bad = |what, index, value| Err(SolveError::InvalidInput { what, index, value });
    for i in 0..sys.n() {
        let rho = sys.rho[i];
        if !(0.0..1.0).contains(&rho) {
            return bad("reflectance", i, rho);
        }
        if !sys.e[i].is_finite() {
            return bad("emission", i, sys.e[i]);
        }
        if need_area && !(sys.area[i].is_finite() && sys.area[i] > 0.0) {
            return bad("area", i, sys.area[i]);
        }
    }
    Ok(())
}

/// `b⁰` for `start`, with every black patch (`ρ = 0`) at its `e`.
pub(crate) fn initial_guess(sys: &System, start: Start) -> Vec<f64> {
    (0..sys.n())
        .map(|i| match start {
            _ if sys.rho[i] == 0.0 => sys.e[i],
            Start::Emission => sys.e[i],
            Start::Constant(c) => c,
            Start::Zero => 0.0,
        })
        .collect()
}

/// `max(acc, |v|)`, with NaN winning so that a broken iterate is never hidden.
pub(crate) fn max_abs(acc: f64, v: f64) -> f64 {
    if v.is_nan() || acc.is_nan() {
        f64::NAN
    } else {
        acc.max(v.abs())
    }
}

/// `‖x‖∞` (NaN if any entry is NaN).
pub(crate) fn norm_inf(x: &[f64]) -> f64 {
    x.iter().copied().fold(0.0, max_abs)
}
