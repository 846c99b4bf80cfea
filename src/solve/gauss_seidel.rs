//! Gauss–Seidel: in-place sweeps in patch order, each update using the newest values.

use super::monitor::Monitor;
use super::{
    initial_guess, max_abs, refuse_split, true_residual, validate, IterationRecord, RowOperator,
    SolveError, SolveInfo, SolveParams, Solver, System,
};

/// Gauss–Seidel sweeps `b_i ← e_i + ρ_i Σ_j K_ij b_j` for `i = 0..n`; stops after the first
/// sweep whose true residual is at most the threshold.
///
/// Typically needs about half as many sweeps as Jacobi. The residual of a sweep comes from the
/// identity `r_i = ρ_i Σ_{j≥i} K_ij (b_j^new − b_j^old)` (exact in exact arithmetic), which
/// costs half a pass over `K` instead of a full one; once it is at most the threshold, the
/// residual is computed directly ([`true_residual`], one more pass) and the stop is decided on
/// that, which is then the sweep's record. Needs a [`RowOperator`].
#[derive(Clone, Copy, Debug, Default)]
pub struct GaussSeidel;

const NAME: &str = "gauss-seidel";

impl<K: RowOperator + ?Sized> Solver<K> for GaussSeidel {
    fn name(&self) -> &'static str {
        NAME
    }

    fn solve(
        &self,
        sys: &System<'_, K>,
        params: &SolveParams,
        progress: &mut dyn FnMut(&IterationRecord),
    ) -> Result<SolveInfo, SolveError> {
        refuse_split(sys, NAME)?;
        let tol = validate(sys, params, false)?;
        let mut mon = Monitor::new(NAME, progress);
        let mut b = initial_guess(sys, params.start);
        let mut delta = vec![0.0; sys.n()];
        for k in 1..=params.max_iters {
            let step = sweep(sys, &mut b, &mut delta);
            let swept = sweep_residual(sys, &delta);
            if swept <= tol {
                let residual = true_residual(sys, &b);
                mon.record(k, step, residual);
                if residual <= tol {
                    return Ok(mon.finish(b, k, residual));
                }
            } else {
                mon.record(k, step, swept);
            }
            if !step.is_finite() {
                return Err(mon.diverged(k));
            }
        }
        let (residual, step) = mon
            .last()
            .map_or((f64::NAN, f64::NAN), |r| (r.residual, r.step));
        Err(mon.no_convergence(params.max_iters, residual, step))
    }
}

/// One in-place sweep; `delta` receives the changes. Returns the largest change.
fn sweep<K: RowOperator + ?Sized>(sys: &System<'_, K>, b: &mut [f64], delta: &mut [f64]) -> f64 {
    let mut step = 0.0;
    for i in 0..sys.n() {
        if sys.rho[i] == 0.0 {
            delta[i] = 0.0;
            continue;
        }
        let new = sys.e[i] + sys.rho[i] * sys.k.row_dot(i, b);
        delta[i] = new - b[i];
        b[i] = new;
        step = max_abs(step, delta[i]);
    }
    step
}

/// True residual after a sweep by the identity: `max_i |ρ_i Σ_{j≥i} K_ij δ_j|`.
fn sweep_residual<K: RowOperator + ?Sized>(sys: &System<'_, K>, delta: &[f64]) -> f64 {
    (0..sys.n())
        .filter(|&i| sys.rho[i] != 0.0)
        .map(|i| sys.rho[i] * sys.k.row_dot_from_diagonal(i, delta))
        .fold(0.0, max_abs)
}
