//! Progressive refinement (Southwell iteration): repeatedly shoot the patch with the most
//! unshot power.
//!
//! State: the shot radiosity `x` (Southwell's iterate), the unshot radiosity
//! `ΔB = e − (I − RF) x`, and the displayed `b = x + ΔB = e + RF x`. Shooting patch `i` moves
//! its `ΔB_i` into `x_i` and gives every receiver `j` the amount `ρ_j F_ji ΔB_i`, added to both
//! `ΔB_j` and `b_j`. This needs column `i` of F, so the transpose of the stored F is built
//! once; that is exact even for a non-reciprocal F, since the equation is
//! `b_j = e_j + ρ_j Σ_i F_ji b_i`. (`F` is the system's operator `K`, read by rows through
//! [`RowOperator`].)
//!
//! The true residual of `b` is `e − (I − RF) b = RF ΔB`, so
//! `‖residual‖∞ ≤ g · ‖ΔB‖∞` with `g = max_i ρ_i Σ_j |F_ij|` (below 1 when rows sum to at most 1): once the unshot
//! radiosity is below `threshold / g`, the residual is below the threshold. The solve decides
//! on the true residual itself, computed directly every `n` shots and whenever that bound
//! says the threshold is met.

use super::blockmax::BlockMax;
use super::csr::Csr;
use super::monitor::Monitor;
use super::{
    initial_guess, max_abs, refuse_split, true_residual, validate, IterationRecord, RowOperator,
    SolveError, SolveInfo, SolveParams, Solver, System,
};

/// Southwell / progressive refinement; stops at the first check whose true residual is at
/// most the threshold.
///
/// Units: one *iteration* is `n` shots, the work of one Jacobi sweep, so `max_iters` allows
/// `max_iters · n` shots, `iterations` is `⌈shots / n⌉`, and a record (with a true residual,
/// costing a pass over K, and a stopping check) is made every `n` shots and at the end; its
/// `step` is the largest unshot `|ΔB_i|`. Between records the residual is checked when the
/// unshot radiosity bounds it below the threshold (see the module docs); a check that rounding
/// keeps above the threshold waits for the unshot radiosity to halve, and one with nothing
/// left to shoot ends the solve with [`SolveError::Stagnated`].
///
/// `start` sets the shot radiosity `x⁰`: [`Start::Zero`](super::Start::Zero) is classic
/// progressive refinement (`b⁰ = e`, `ΔB⁰ = e`); the default `Emission` starts at
/// `b⁰ = e + RFe`. Needs positive areas (shooting order is by power `A_i |ΔB_i|`) and a
/// [`RowOperator`].
#[derive(Clone, Copy, Debug, Default)]
pub struct Southwell;

const NAME: &str = "southwell";

impl<K: RowOperator + ?Sized> Solver<K> for Southwell {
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
        let tol = validate(sys, params, true)?;
        let mut mon = Monitor::new(NAME, progress);
        if sys.n() == 0 {
            return Ok(mon.finish(Vec::new(), 0, 0.0));
        }
        let (mut state, gain) = State::new(sys, &initial_guess(sys, params.start));
        let n = sys.n();
        let max_shots = params.max_iters.saturating_mul(n);
        // ‖ΔB‖∞ ≤ limit bounds the true residual by tol.
        let mut limit = if gain > 0.0 {
            tol / gain
        } else {
            f64::INFINITY
        };
        let mut shots = 0usize;
        loop {
            let sweeps = shots.div_ceil(n);
            let (top_power, shooter) = state.power.max();
            if state.bound <= limit || top_power <= limit * state.min_area {
                let unshot = state.refresh_bound();
                if !unshot.is_finite() {
                    return Err(mon.diverged(sweeps));
                }
                if unshot <= limit {
                    let residual = true_residual(sys, &state.b);
                    if residual <= tol {
                        if !shots.is_multiple_of(n) {
                            mon.record(sweeps, unshot, residual);
                        }
                        return Ok(mon.finish(state.b, sweeps, residual));
                    }
                    if unshot == 0.0 {
                        return Err(SolveError::Stagnated {
                            solver: NAME,
                            iterations: sweeps,
                            residual,
                        });
                    }
                    limit = 0.5 * unshot;
                }
            }
            if shots >= max_shots {
                let residual = true_residual(sys, &state.b);
                return Err(mon.no_convergence(sweeps, residual, state.refresh_bound()));
            }
            state.shoot(shooter);
            shots += 1;
            if shots.is_multiple_of(n) {
                let residual = record_sweep(&mut mon, sys, &mut state, shots / n)?;
                if residual <= tol {
                    return Ok(mon.finish(state.b, shots / n, residual));
                }
            }
        }
    }
}

/// The record made every `n` shots; returns its true residual. A non-finite unshot radiosity
/// is divergence.
fn record_sweep<K: RowOperator + ?Sized>(
    mon: &mut Monitor,
    sys: &System<'_, K>,
    state: &mut State,
    sweeps: usize,
) -> Result<f64, SolveError> {
    let unshot = state.refresh_bound();
    if !unshot.is_finite() {
        return Err(mon.diverged(sweeps));
    }
    let residual = true_residual(sys, &state.b);
    mon.record(sweeps, unshot, residual);
    Ok(residual)
}

/// Radiosities and shooting priority of a running solve.
struct State<'s> {
    area: &'s [f64],
    /// Row `i` holds `(j, ρ_j F_ji)`: what patch `i` gives each receiver per unit shot.
    gives: Csr,
    b: Vec<f64>,
    unshot: Vec<f64>,
    /// `A_i |ΔB_i|`, to pick the shooter.
    power: BlockMax,
    /// Smallest area, to turn the largest unshot power into a bound on `|ΔB|`.
    min_area: f64,
    /// An upper bound on `max |ΔB_i|`: raised by every receiver, made exact by
    /// [`State::refresh_bound`] (every `n` shots).
    bound: f64,
}

impl<'s> State<'s> {
    /// `b = e + RF x`, `ΔB = b − x`; also returns `g = max_i ρ_i Σ_j |F_ij|`.
    fn new<K: RowOperator + ?Sized>(sys: &System<'s, K>, x: &[f64]) -> (State<'s>, f64) {
        let (gives, gain) = receiver_weights(sys);
        let mut b = sys.e.to_vec();
        for (i, &x_i) in x.iter().enumerate() {
            let (cols, vals) = gives.row(i);
            for (&j, &w) in cols.iter().zip(vals) {
                b[j as usize] += w * x_i;
            }
        }
        let unshot: Vec<f64> = b.iter().zip(x).map(|(b, x)| b - x).collect();
        let power: Vec<f64> = unshot
            .iter()
            .zip(sys.area)
            .map(|(u, a)| (u * a).abs())
            .collect();
        let mut state = State {
            area: sys.area,
            power: BlockMax::new(power),
            min_area: sys.area.iter().copied().fold(f64::INFINITY, f64::min),
            bound: f64::INFINITY,
            gives,
            b,
            unshot,
        };
        state.refresh_bound();
        (state, gain)
    }

    /// Recomputes `max |ΔB_i|` exactly (one pass over the patches) and returns it.
    fn refresh_bound(&mut self) -> f64 {
        self.bound = self.unshot.iter().copied().fold(0.0, max_abs);
        self.bound
    }

    /// Shoots patch `i`'s unshot radiosity to its receivers.
    fn shoot(&mut self, i: usize) {
        let amount = self.unshot[i];
        let State {
            area,
            gives,
            b,
            unshot,
            power,
            bound,
            ..
        } = self;
        unshot[i] = 0.0;
        power.set(i, 0.0);
        let (cols, vals) = gives.row(i);
        for (&j, &w) in cols.iter().zip(vals) {
            let (j, gain) = (j as usize, w * amount);
            b[j] += gain;
            unshot[j] += gain;
            power.set(j, (unshot[j] * area[j]).abs());
            *bound = bound.max(unshot[j].abs());
        }
    }
}

/// The transpose of `R F`: row `i` lists `(j, ρ_j F_ji)` (black receivers dropped); and the
/// largest absolute row sum of `R F`, `max_i ρ_i Σ_j |F_ij|`.
fn receiver_weights<K: RowOperator + ?Sized>(sys: &System<'_, K>) -> (Csr, f64) {
    let mut rf = Csr::with_capacity(sys.k.nnz());
    let mut gain = 0.0f64;
    for i in 0..sys.n() {
        if sys.rho[i] > 0.0 {
            let mut row = 0.0;
            for (j, value) in sys.k.row_entries(i) {
                let w = sys.rho[i] * value;
                rf.push(j, w);
                row += w.abs();
            }
            gain = gain.max(row);
        }
        rf.end_row();
    }
    (rf.transpose(sys.n()), gain)
}
