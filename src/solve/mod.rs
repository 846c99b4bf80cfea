//! Iterative solvers for the radiosity system `(I − R K) b = e`, one colour channel at a time.
//!
//! Conventions: `K` is the transport operator ([`Operator`]); for the assembled matrix it is
//! `F`, where `F_ij` is the fraction of the power leaving patch `i` that arrives at `j` (rows
//! sum to at most 1, `A_i F_ij = A_j F_ji`). `R = diag(ρ)` with `0 ≤ ρ ≤ 1`, and every vector
//! is `f64`. Jacobi started from `b⁰ = e` is the power series `Σ_k (RK)^k e`, whose term `k` is
//! the light after `k` bounces ([`jacobi::bounce_terms`]).
//!
//! **One stopping rule.** Every solver stops at the first check where the true residual
//! `‖e − (I − RK) b‖∞`, computed as [`true_residual`] does, is at most
//! `max(abs_tol, rel_tol · ‖e‖∞)` ([`SolveParams::threshold`]); [`SolveInfo::residual`] is
//! that residual of the returned `b`. Where a solver checks differs (Jacobi and CG after every
//! iteration, Gauss–Seidel when its sweep's residual says it is close, Southwell every `n`
//! shots or when its unshot radiosity bounds the residual below the threshold), what it
//! measures does not.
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
mod operator;
mod rgb;
mod rowsum;
pub(crate) mod southwell;
mod split;
mod uncertainty;

pub use cg::Cg;
pub use dense::dense_solve;
pub use gauss_seidel::GaussSeidel;
pub use jacobi::{bounce_terms, truncated, Jacobi};
pub use kind::{ParseSolverKindError, SolverKind};
pub use operator::{Operator, RowOperator};
pub use rgb::{solve_rgb, ChannelSolve, RgbSolution};
pub use rowsum::{row_sum_violations, RowSumViolation};
pub use southwell::Southwell;
pub use split::{RowSplit, Whole};
pub use uncertainty::{uncertainty, uncertainty_on};

use crate::matrix::FormFactorMatrix;
use serde::{Deserialize, Serialize};

/// One colour channel of a radiosity system: transport operator, areas, reflectances,
/// emission.
///
/// `K` defaults to the assembled form factor matrix; Jacobi, [`true_residual`] and the bounce
/// series take any [`Operator`], Gauss–Seidel, CG and Southwell a [`RowOperator`].
pub struct System<'a, K: ?Sized = FormFactorMatrix> {
    /// The transport operator `K` (for the matrix, `F`).
    pub k: &'a K,
    pub area: &'a [f64],
    pub rho: &'a [f64],
    pub e: &'a [f64],
}

impl<K: ?Sized> Clone for System<'_, K> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<K: ?Sized> Copy for System<'_, K> {}

impl<K: Operator + ?Sized> std::fmt::Debug for System<'_, K> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("System")
            .field("n", &self.k.n())
            .field("area", &self.area)
            .field("rho", &self.rho)
            .field("e", &self.e)
            .finish_non_exhaustive()
    }
}

impl<'a, K: Operator + ?Sized> System<'a, K> {
    /// Bundles one channel's data, checking that every vector has one entry per unknown.
    ///
    /// # Panics
    /// If `area`, `rho` or `e` is not of length `k.n()` (a programmer error).
    #[track_caller]
    pub fn new(k: &'a K, area: &'a [f64], rho: &'a [f64], e: &'a [f64]) -> System<'a, K> {
        let sys = System { k, area, rho, e };
        sys.assert_dimensions();
        sys
    }

    /// Number of unknowns (patches).
    pub fn n(&self) -> usize {
        self.k.n()
    }

    /// Asserts that every vector has one entry per unknown (the fields are public, so solvers
    /// check again).
    ///
    /// # Panics
    /// On a dimension mismatch.
    #[track_caller]
    pub fn assert_dimensions(&self) {
        let n = self.k.n();
        assert!(
            self.area.len() == n && self.rho.len() == n && self.e.len() == n,
            "dimension mismatch: K is {n}×{n}, area {}, rho {}, e {}",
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
///
/// A solve stops at the first check where the true residual `‖e − (I − RK) b‖∞` is at most
/// [`SolveParams::threshold`], `max(abs_tol, rel_tol · ‖e‖∞)` (faer's `CgParams` rule, in the
/// ∞-norm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolveParams {
    /// Absolute tolerance on the true residual, in radiosity units. Default 0.
    pub abs_tol: f64,
    /// Tolerance on the true residual relative to `‖e‖∞`, the largest emitted radiosity of
    /// the channel. Default `1e-10`.
    pub rel_tol: f64,
    /// Iteration limit; each iteration costs about one pass over `K` (Southwell: `n` shots).
    /// Default `10_000`.
    pub max_iters: usize,
    /// First iterate. Default [`Start::Emission`].
    pub start: Start,
}

impl Default for SolveParams {
    fn default() -> SolveParams {
        SolveParams {
            abs_tol: 0.0,
            rel_tol: 1e-10,
            max_iters: 10_000,
            start: Start::Emission,
        }
    }
}

impl SolveParams {
    /// The residual a solve of emission `e` must reach: `max(abs_tol, rel_tol · ‖e‖∞)`.
    pub fn threshold(&self, e: &[f64]) -> f64 {
        stopping_threshold(self.abs_tol, self.rel_tol, norm_inf(e))
    }

    /// Checks that both tolerances are finite and non-negative.
    ///
    /// # Errors
    /// [`SolveError::InvalidTolerance`] naming the bad one.
    pub fn check(&self) -> Result<(), SolveError> {
        check_tolerances(self.abs_tol, self.rel_tol)
    }
}

/// `max(abs_tol, rel_tol · e_norm)`: the stopping threshold of [`SolveParams`], for callers
/// that measure `‖e‖∞` themselves (the hierarchical solve).
pub fn stopping_threshold(abs_tol: f64, rel_tol: f64, e_norm: f64) -> f64 {
    abs_tol.max(rel_tol * e_norm)
}

/// Checks that `abs_tol` and `rel_tol` are finite and non-negative.
///
/// # Errors
/// [`SolveError::InvalidTolerance`] naming the bad one.
pub fn check_tolerances(abs_tol: f64, rel_tol: f64) -> Result<(), SolveError> {
    for (what, value) in [
        ("absolute tolerance", abs_tol),
        ("relative tolerance", rel_tol),
    ] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(SolveError::InvalidTolerance { what, value });
        }
    }
    Ok(())
}

/// Progress of one iteration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct IterationRecord {
    /// 1-based iteration number.
    pub iteration: usize,
    /// The solver's own progress measure: `‖b^k − b^{k−1}‖∞` (Jacobi, Gauss–Seidel, CG) or
    /// the largest unshot radiosity (Southwell). Not what stops the solve.
    pub step: f64,
    /// True residual `‖e − (I − RK) b^k‖∞` of the current iterate (Gauss–Seidel: by the
    /// sweep identity, exact up to rounding, and by [`true_residual`] at a stopping check).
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
    /// True residual `‖e − (I − RK) b‖∞` of `b`, as [`true_residual`] computes it: at most
    /// [`SolveParams::threshold`].
    pub residual: f64,
    /// One record per iteration (Southwell: per `n` shots and at the end).
    pub history: Vec<IterationRecord>,
    /// Name of the solver, as [`Solver::name`].
    pub solver: &'static str,
    /// What the solver had to do besides its own method (CG: the fall-back to Gauss–Seidel
    /// after its refinement stagnated), for the caller to print.
    pub note: Option<String>,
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
    /// The solver updates one patch at a time in patch order, which the rows of an operator
    /// split over processes do not allow (Jacobi and CG run split).
    #[error("{solver} cannot run on rows split over processes: use jacobi or cg")]
    NotDistributable { solver: &'static str },
    /// A tolerance of [`SolveParams`] is negative, infinite or NaN.
    #[error("invalid {what} {value}: tolerances must be finite and non-negative")]
    InvalidTolerance { what: &'static str, value: f64 },
    /// An input value is out of range: `ρ ∉ [0, 1]`, a non-finite `e`, or a non-positive area
    /// for a solver that weights by area.
    #[error("invalid {what} {value} at patch {index}")]
    InvalidInput {
        what: &'static str,
        index: usize,
        value: f64,
    },
}

/// An iterative solver of one channel's radiosity system with operator `K`.
///
/// `K` defaults to the assembled matrix, so `dyn Solver` is a solver of the matrix system.
pub trait Solver<K: ?Sized = FormFactorMatrix>: Sync {
    /// Short name, as accepted by [`SolverKind`]'s `FromStr`.
    fn name(&self) -> &'static str;

    /// Solves `(I − RK) b = e`, calling `progress` after every recorded iteration.
    ///
    /// # Errors
    /// [`SolveError::NoConvergence`] at the iteration limit, [`SolveError::InvalidInput`] and
    /// [`SolveError::InvalidTolerance`] on bad input, and solver-specific failures.
    ///
    /// # Panics
    /// On a dimension mismatch in `sys`.
    fn solve(
        &self,
        sys: &System<'_, K>,
        params: &SolveParams,
        progress: &mut dyn FnMut(&IterationRecord),
    ) -> Result<SolveInfo, SolveError>;
}

/// The true residual `‖e − (I − RK) b‖∞`, computed directly (one product with `K`).
///
/// Entry `i` is `(e_i + ρ_i (K b)_i) − b_i` (black patches: `e_i − b_i`), so it is exactly
/// the change of a Jacobi step from `b`.
///
/// # Panics
/// If `b` or a vector of `sys` is not of length `n`.
#[track_caller]
pub fn true_residual<K: Operator + ?Sized>(sys: &System<'_, K>, b: &[f64]) -> f64 {
    norm_inf(&residual_vector(sys, b))
}

/// The residual vector `e − (I − RK) b` (see [`true_residual`]).
#[track_caller]
pub(crate) fn residual_vector<K: Operator + ?Sized>(sys: &System<'_, K>, b: &[f64]) -> Vec<f64> {
    sys.assert_dimensions();
    assert!(b.len() == sys.n(), "dimension mismatch: b has {}", b.len());
    let mut r = vec![0.0; sys.n()];
    sys.k.apply(b, &mut r);
    for (i, ri) in r.iter_mut().enumerate() {
        *ri = jacobi_value(sys, i, *ri) - b[i];
    }
    r
}

/// `e_i + ρ_i (K b)_i` given `kb_i = (K b)_i`; exactly `e_i` for a black patch.
#[inline]
pub(crate) fn jacobi_value<K: ?Sized>(sys: &System<'_, K>, i: usize, kb_i: f64) -> f64 {
    if sys.rho[i] == 0.0 {
        sys.e[i]
    } else {
        sys.e[i] + sys.rho[i] * kb_i
    }
}

/// Checks the tolerances, `ρ ∈ [0, 1]` and finite `e` (and, with `need_area`, finite positive
/// areas); returns the stopping threshold.
#[track_caller]
pub(crate) fn validate<K: Operator + ?Sized>(
    sys: &System<'_, K>,
    params: &SolveParams,
    need_area: bool,
) -> Result<f64, SolveError> {
    sys.assert_dimensions();
    params.check()?;
    let bad = |what, index, value| Err(SolveError::InvalidInput { what, index, value });
    for i in 0..sys.n() {
        let rho = sys.rho[i];
        // ρ = 1 is a surface that absorbs nothing: the system still has a solution while some
        // light is absorbed elsewhere or escapes (the scene loader refuses a closed scene
        // lossless in a channel), and the stopping rule reports a solve that does not converge.
        if !(0.0..=1.0).contains(&rho) {
            return bad("reflectance", i, rho);
        }
        if !sys.e[i].is_finite() {
            return bad("emission", i, sys.e[i]);
        }
        if need_area && !(sys.area[i].is_finite() && sys.area[i] > 0.0) {
            return bad("area", i, sys.area[i]);
        }
    }
    Ok(params.threshold(sys.e))
}

/// Refuses an operator whose rows are split over processes (for the solvers that sweep
/// patch by patch).
pub(crate) fn refuse_split<K: RowOperator + ?Sized>(
    sys: &System<'_, K>,
    solver: &'static str,
) -> Result<(), SolveError> {
    match sys.k.split() {
        Some(s) if s.is_split() => Err(SolveError::NotDistributable { solver }),
        _ => Ok(()),
    }
}

/// `b⁰` for `start`, with every black patch (`ρ = 0`) at its `e`.
pub(crate) fn initial_guess<K: ?Sized>(sys: &System<'_, K>, start: Start) -> Vec<f64> {
    (0..sys.e.len())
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
