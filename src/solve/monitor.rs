//! Bookkeeping shared by the solvers: timing, iteration history, progress calls and results.

use super::{IterationRecord, SolveError, SolveInfo};
use std::time::Instant;

/// Records iterations of one solve and turns its end into a [`SolveInfo`] or an error.
pub(crate) struct Monitor<'p> {
    solver: &'static str,
    start: Instant,
    history: Vec<IterationRecord>,
    progress: &'p mut dyn FnMut(&IterationRecord),
}

impl<'p> Monitor<'p> {
    /// Starts the clock.
    pub(crate) fn new(solver: &'static str, progress: &'p mut dyn FnMut(&IterationRecord)) -> Self {
        Monitor {
            solver,
            start: Instant::now(),
            history: Vec::new(),
            progress,
        }
    }

    /// Appends a record and reports it.
    pub(crate) fn record(&mut self, iteration: usize, step: f64, residual: f64) {
        let rec = IterationRecord {
            iteration,
            step,
            residual,
            seconds: self.start.elapsed().as_secs_f64(),
        };
        (self.progress)(&rec);
        self.history.push(rec);
    }

    /// The last record, if any.
    pub(crate) fn last(&self) -> Option<&IterationRecord> {
        self.history.last()
    }

    /// A converged result; `residual` is `b`'s true residual as the stopping check measured
    /// it ([`super::true_residual`]).
    pub(crate) fn finish(self, b: Vec<f64>, iterations: usize, residual: f64) -> SolveInfo {
        SolveInfo {
            b,
            iterations,
            seconds: self.start.elapsed().as_secs_f64(),
            residual,
            history: self.history,
            solver: self.solver,
            note: None,
        }
    }

    /// The iteration limit was reached.
    pub(crate) fn no_convergence(&self, iterations: usize, residual: f64, step: f64) -> SolveError {
        SolveError::NoConvergence {
            solver: self.solver,
            iterations,
            residual,
            step,
        }
    }

    /// The iterate became non-finite.
    pub(crate) fn diverged(&self, iterations: usize) -> SolveError {
        SolveError::Diverged {
            solver: self.solver,
            iterations,
        }
    }
}
