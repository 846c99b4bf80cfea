//! Progressive refinement (Southwell iteration): repeatedly shoot the patch with the most
//! unshot power.
//!
//! State: the shot radiosity `x` (Southwell's iterate), the unshot radiosity
//! `ΔB = e − (I − RF) x`, and the displayed `b = x + ΔB = e + RF x`. Shooting patch `i` moves
//! its `ΔB_i` into `x_i` and gives every receiver `j` the amount `ρ_j F_ji ΔB_i`, added to both
//! `ΔB_j` and `b_j`. This needs column `i` of F, so the transpose of the stored F is built
//! once; that is exact even for a non-reciprocal F, since the equation is
//! `b_j = e_j + ρ_j Σ_i F_ji b_i`.
//!
//! The true residual of `b` is `e − (I − RF) b = RF ΔB`, so
//! `‖residual‖∞ ≤ max ρ · max row sum · ‖ΔB‖∞ ≤ ‖ΔB‖∞`: stopping on `‖ΔB‖∞ < tol` bounds
//! the residual by tol.

use super::blockmax::BlockMax;
use super::csr::Csr;
use super::monitor::Monitor;
use super::{
    initial_guess, max_abs, true_residual, validate, IterationRecord, SolveError, SolveInfo,
    SolveParams, Solver, System,
};

/// Southwell / progressive refinement; stops when the largest unshot `|ΔB_i|` is below tol.
///
/// Units: one *iteration* is `n` shots, the work of one Jacobi sweep, so `max_iters` allows
/// `max_iters · n` shots, `iterations` is `⌈shots / n⌉`, and a record (with a true residual,
/// costing a pass over F) is made every `n` shots and at the end; its `step` is the largest
/// unshot `|ΔB_i|`.
///
/// `start` sets the shot radiosity `x⁰`: [`Start::Zero`](super::Start::Zero) is classic
/// progressive refinement (`b⁰ = e`, `ΔB⁰ = e`); the default `Emission` starts at
/// `b⁰ = e + RFe`. Needs positive areas (shooting order is by power `A_i |ΔB_i|`).
#[derive(Clone, Copy, Debug, Default)]
pub struct Southwell;

impl Solver for Southwell {
    fn name(&self) -> &'static str {
        "southwell"
    }

    fn solve(
        &self,
        sys: &System,
        params: &SolveParams,
        progress: &mut dyn FnMut(&IterationRecord),
    ) -> Result<SolveInfo, SolveError> {
        validate(sys, true)?;
        let mut mon = Monitor::new(self.name(), progress);
        if sys.n() == 0 {
            return Ok(mon.finish(sys, Vec::new(), 0));
        }
        let mut state = State::new(sys, &initial_guess(sys, params.start));
        let n = sys.n();
        let max_shots = params.max_iters.saturating_mul(n);
        let mut shots = 0usize;
        loop {
            let sweeps = shots.div_ceil(n);
            let (top_power, shooter) = state.power.max();
            if state.bound < params.tol || top_power < params.tol * state.min_area {
                let unshot = state.refresh_bound();
                if !unshot.is_finite() {
                    return Err(mon.diverged(sweeps));
                }
                if unshot < params.tol {
                    if !shots.is_multiple_of(n) {
                        mon.record(sweeps, unshot, true_residual(sys, &state.b));
                    }
                    return Ok(mon.finish(sys, state.b, sweeps));
                }
            }
            if shots >= max_shots {
                let residual = true_residual(sys, &state.b);
                return Err(mon.no_convergence(sweeps, residual, state.refresh_bound()));
            }
            state.shoot(shooter);
            shots += 1;
            if shots.is_multiple_of(n) {
                record_sweep(&mut mon, sys, &mut state, shots / n)?;
            }
        }
    }
}

/// The record made every `n` shots; a non-finite unshot radiosity is divergence.
fn record_sweep(
    mon: &mut Monitor,
    sys: &System,
    state: &mut State,
    sweeps: usize,
) -> Result<(), SolveError> {
    let unshot = state.refresh_bound();
    if !unshot.is_finite() {
        return Err(mon.diverged(sweeps));
    }
    mon.record(sweeps, unshot, true_residual(sys, &state.b));
    Ok(())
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
    /// `b = e + RF x`, `ΔB = b − x`.
    fn new(sys: &System<'s>, x: &[f64]) -> State<'s> {
        let gives = receiver_weights(sys);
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
        state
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

/// The transpose of `R F`: row `i` lists `(j, ρ_j F_ji)` (black receivers dropped).
fn receiver_weights(sys: &System) -> Csr {
    let mut rf = Csr::with_capacity(sys.f.nnz());
    for i in 0..sys.n() {
        if sys.rho[i] > 0.0 {
            for entry in sys.f.row_entries(i) {
                rf.push(entry.j, sys.rho[i] * entry.value as f64);
            }
        }
        rf.end_row();
    }
    rf.transpose(sys.n())
}
