//! Gauss–Seidel: in-place sweeps in patch order, each update using the newest values.

use super::monitor::Monitor;
use super::{
    initial_guess, max_abs, validate, IterationRecord, SolveError, SolveInfo, SolveParams, Solver,
    System,
};

/// Gauss–Seidel sweeps `b_i ← e_i + ρ_i Σ_j F_ij b_j` for `i = 0..n`; stops when the largest
/// change of a sweep is below `tol`.
///
/// Typically needs about half as many sweeps as Jacobi. The recorded residual of a sweep comes
/// from the identity `r_i = ρ_i Σ_{j≥i} F_ij (b_j^new − b_j^old)` (exact in exact arithmetic),
/// which costs half a pass over `F` instead of a full one.
#[derive(Clone, Copy, Debug, Default)]
pub struct GaussSeidel;

impl Solver for GaussSeidel {
    fn name(&self) -> &'static str {
        "gauss-seidel"
    }

    fn solve(
        &self,
        sys: &System,
        params: &SolveParams,
        progress: &mut dyn FnMut(&IterationRecord),
    ) -> Result<SolveInfo, SolveError> {
        validate(sys, false)?;
        let mut mon = Monitor::new(self.name(), progress);
        let mut b = initial_guess(sys, params.start);
        let mut delta = vec![0.0; sys.n()];
        for k in 1..=params.max_iters {
            let step = sweep(sys, &mut b, &mut delta);
            let residual = sweep_residual(sys, &delta);
            mon.record(k, step, residual);
            if step < params.tol {
                return Ok(mon.finish(sys, b, k));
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
fn sweep(sys: &System, b: &mut [f64], delta: &mut [f64]) -> f64 {
    let mut step = 0.0;
    for i in 0..sys.n() {
        if sys.rho[i] == 0.0 {
            delta[i] = 0.0;
            continue;
        }
        let new = sys.e[i] + sys.rho[i] * sys.f.row_dot(i, b);
        delta[i] = new - b[i];
        b[i] = new;
        step = max_abs(step, delta[i]);
    }
    step
}

/// True residual after a sweep: `max_i |ρ_i Σ_{j≥i} F_ij δ_j|`.
fn sweep_residual(sys: &System, delta: &[f64]) -> f64 {
    (0..sys.n())
        .filter(|&i| sys.rho[i] != 0.0)
        .map(|i| {
            let (cols, vals, _) = sys.f.row(i);
            let from = cols.partition_point(|&j| (j as usize) < i);
            let sum: f64 = cols[from..]
                .iter()
                .zip(&vals[from..])
                .map(|(&j, &v)| v as f64 * delta[j as usize])
                .sum();
            sys.rho[i] * sum
        })
        .fold(0.0, max_abs)
}
