//! Choosing a solver by name.

use super::{Cg, GaussSeidel, Jacobi, RowOperator, Solver, Southwell};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The available solvers, named `jacobi`, `gauss-seidel`, `cg` and `southwell`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolverKind {
    Jacobi,
    GaussSeidel,
    Cg,
    Southwell,
}

impl SolverKind {
    /// Every solver, in a fixed order.
    pub const ALL: [SolverKind; 4] = [
        SolverKind::Jacobi,
        SolverKind::GaussSeidel,
        SolverKind::Cg,
        SolverKind::Southwell,
    ];

    /// The name accepted by `FromStr` and printed by `Display`.
    pub fn name(&self) -> &'static str {
        self.solver().name()
    }

    /// A solver of this kind, of the matrix system.
    pub fn solver(&self) -> Box<dyn Solver> {
        self.solver_on()
    }

    /// A solver of this kind, of the system of any operator stored by rows.
    pub fn solver_on<K: RowOperator + ?Sized>(&self) -> Box<dyn Solver<K>> {
        match self {
            SolverKind::Jacobi => Box::new(Jacobi),
            SolverKind::GaussSeidel => Box::new(GaussSeidel),
            SolverKind::Cg => Box::new(Cg),
            SolverKind::Southwell => Box::new(Southwell),
        }
    }

    /// Whether it runs on rows split over the processes of an MPI job.
    pub fn runs_split(&self) -> bool {
        matches!(self, SolverKind::Jacobi | SolverKind::Cg)
    }
}

impl fmt::Display for SolverKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A solver name that is none of `jacobi`, `gauss-seidel`, `cg`, `southwell`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown solver {0:?} (expected jacobi, gauss-seidel, cg or southwell)")]
pub struct ParseSolverKindError(pub String);

impl FromStr for SolverKind {
    type Err = ParseSolverKindError;

    /// Parses a solver name (exact, lower case).
    fn from_str(s: &str) -> Result<SolverKind, ParseSolverKindError> {
        SolverKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| ParseSolverKindError(s.to_string()))
    }
}
