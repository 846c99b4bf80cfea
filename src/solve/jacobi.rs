//! Jacobi iteration `b^k = e + R K b^{k−1}`, and the bounce series it sums.
//!
//! Started from `b⁰ = e`, the iterate `b^m` is `Σ_{k≤m} (RK)^k e`, where term `k` is the light
//! after exactly `k` bounces (term 0 is the emission, the directly visible light). That makes
//! Jacobi the natural way to split a solution into bounce layers ([`bounce_terms`]) or to
//! limit light to `m` bounces ([`truncated`]).

use super::monitor::Monitor;
use super::{
    initial_guess, jacobi_value, max_abs, validate, IterationRecord, Operator, SolveError,
    SolveInfo, SolveParams, Solver, System,
};

/// Jacobi iteration; stops at the first `b^k` whose true residual is at most the threshold.
///
/// The true residual of `b^k` is exactly `‖b^{k+1} − b^k‖∞` (entry by entry the same sum as
/// [`super::true_residual`]), so measuring it costs nothing: each iteration computes the next
/// iterate before deciding whether to stop, and the returned `b` is `b^k` with
/// `k = iterations` (0 if the start already meets the threshold). Needs only
/// [`Operator::apply`]: one product with `K` per iteration. Converges for `ρ < 1` and rows of
/// `K` summing to at most 1, with the error shrinking by about `max ρ` per iteration; with
/// `ρ = 1` on some patches, as long as light still leaves every chain of them (absorbed or
/// escaping), more slowly: by the spectral radius of `RK`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Jacobi;

const NAME: &str = "jacobi";

impl<K: Operator + ?Sized> Solver<K> for Jacobi {
    fn name(&self) -> &'static str {
        NAME
    }

    fn solve(
        &self,
        sys: &System<'_, K>,
        params: &SolveParams,
        progress: &mut dyn FnMut(&IterationRecord),
    ) -> Result<SolveInfo, SolveError> {
        self.solve_from(sys, params, initial_guess(sys, params.start), progress)
    }
}

impl Jacobi {
    /// Iterates from the first iterate `b0` instead of [`SolveParams::start`] (a warm start:
    /// the solution of a nearby system), with the same stopping rule.
    ///
    /// # Errors
    /// As [`Solver::solve`].
    ///
    /// # Panics
    /// On a dimension mismatch in `sys` or `b0`.
    #[track_caller]
    pub fn solve_from<K: Operator + ?Sized>(
        &self,
        sys: &System<'_, K>,
        params: &SolveParams,
        b0: Vec<f64>,
        progress: &mut dyn FnMut(&IterationRecord),
    ) -> Result<SolveInfo, SolveError> {
        let tol = validate(sys, params, false)?;
        assert!(
            b0.len() == sys.n(),
            "dimension mismatch: b0 has {}",
            b0.len()
        );
        let mut mon = Monitor::new(NAME, progress);
        let mut b = b0;
        let mut next = vec![0.0; sys.n()];
        let mut step = f64::NAN;
        let mut k = 0;
        loop {
            let residual = jacobi_step(sys, &b, &mut next);
            if k > 0 {
                mon.record(k, step, residual);
            }
            if residual <= tol {
                return Ok(mon.finish(b, k, residual));
            }
            if !residual.is_finite() {
                return Err(mon.diverged(k));
            }
            if k >= params.max_iters {
                return Err(mon.no_convergence(k, residual, step));
            }
            step = residual;
            std::mem::swap(&mut b, &mut next);
            k += 1;
        }
    }
}

/// `next = e + RK b`; returns `‖next − b‖∞`, the true residual of `b`.
fn jacobi_step<K: Operator + ?Sized>(sys: &System<'_, K>, b: &[f64], next: &mut [f64]) -> f64 {
    sys.k.apply(b, next);
    let mut change = 0.0;
    for (i, out) in next.iter_mut().enumerate() {
        *out = jacobi_value(sys, i, *out);
        change = max_abs(change, *out - b[i]);
    }
    change
}

/// `out = R K x` (black patches get exactly 0).
fn mul_rk<K: Operator + ?Sized>(sys: &System<'_, K>, x: &[f64], out: &mut [f64]) {
    sys.k.apply(x, out);
    for (o, &rho) in out.iter_mut().zip(sys.rho) {
        *o = if rho == 0.0 { 0.0 } else { rho * *o };
    }
}

/// Bounce terms `t_0 = e, t_k = (RK)^k e` for `k = 0..=bounces`, and the rest of `full`.
///
/// Term `k` is the light after exactly `k` bounces. `full` is a converged solution of the same
/// system (e.g. [`SolveInfo::b`] from any solver); `rest = full − Σ_k t_k` is the light after
/// more than `bounces` bounces, so the layers `t_0, …, t_bounces, rest` add up to `full` exactly up
/// to rounding. `rest` inherits the solve's error and may be slightly negative where it is
/// tiny.
///
/// # Panics
/// On a dimension mismatch (including `full`).
#[track_caller]
pub fn bounce_terms<K: Operator + ?Sized>(
    sys: &System<'_, K>,
    bounces: usize,
    full: &[f64],
) -> (Vec<Vec<f64>>, Vec<f64>) {
    sys.assert_dimensions();
    assert!(
        full.len() == sys.n(),
        "dimension mismatch: full has {}",
        full.len()
    );
    let mut terms = vec![sys.e.to_vec()];
    for k in 1..=bounces {
        let mut t = vec![0.0; sys.n()];
        mul_rk(sys, &terms[k - 1], &mut t);
        terms.push(t);
    }
    let mut rest = full.to_vec();
    for t in &terms {
        rest.iter_mut().zip(t).for_each(|(r, v)| *r -= v);
    }
    (terms, rest)
}

/// Light limited to `bounces` bounces: `Σ_{k≤bounces} (RK)^k e`.
///
/// Equals the sum of the terms of [`bounce_terms`] and Jacobi's `b^bounces` from `b⁰ = e`.
/// `bounces = 0` gives `e`. The sum stops early once a term is below the resolution of the
/// largest radiosity (2⁻⁶⁰ of it): later terms are smaller still (`‖RK‖∞ ≤ 1` when no row
/// of `K` sums above 1), so a huge `bounces` costs what the series needs, not `bounces`
/// products.
///
/// # Panics
/// On a dimension mismatch.
#[track_caller]
pub fn truncated<K: Operator + ?Sized>(sys: &System<'_, K>, bounces: usize) -> Vec<f64> {
    sys.assert_dimensions();
    let mut term = sys.e.to_vec();
    let mut sum = term.clone();
    let mut next = vec![0.0; sys.n()];
    let largest = |v: &[f64]| v.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
    for _ in 0..bounces {
        mul_rk(sys, &term, &mut next);
        std::mem::swap(&mut term, &mut next);
        sum.iter_mut().zip(&term).for_each(|(s, t)| *s += t);
        if largest(&term) <= largest(&sum) * 2f64.powi(-60) {
            break;
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrix::{Entry, FormFactorMatrix};

    #[test]
    fn an_unbounded_bounce_count_stops_at_the_closed_form() {
        // Two patches seeing each other with F = f both ways, ρ on both, only patch 0 emits:
        // b0 = 1 / (1 − (ρf)²), b1 = ρf b0.
        let (f, rho) = (0.75f32, 0.9);
        let m = FormFactorMatrix::from_rows(vec![
            vec![Entry {
                j: 1,
                value: f,
                stderr: 0.0,
            }],
            vec![Entry {
                j: 0,
                value: f,
                stderr: 0.0,
            }],
        ]);
        let (area, rhos, e) = ([1.0, 1.0], [rho, rho], [1.0, 0.0]);
        let sys = System::new(&m, &area, &rhos, &e);
        let q = rho * f64::from(f);
        let b0 = 1.0 / (1.0 - q * q);
        let start = std::time::Instant::now();
        let b = truncated(&sys, usize::MAX);
        assert!(start.elapsed().as_secs_f64() < 1.0, "{:?}", start.elapsed());
        assert!((b[0] - b0).abs() < 1e-14 * b0, "{} vs {b0}", b[0]);
        assert!((b[1] - q * b0).abs() < 1e-14 * b0, "{} vs {}", b[1], q * b0);
        // A small bounce count is still the partial sum, not the limit.
        assert_eq!(truncated(&sys, 1), vec![1.0, q]);
    }
}
