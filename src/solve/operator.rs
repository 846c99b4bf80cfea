//! The transport operator `K` of the system `(I − R K) b = e`, as the solvers see it.
//!
//! [`Operator`] is all an operator must do: apply itself to a vector. Jacobi, the bounce
//! series and the true residual need nothing more, so they run on any operator: the
//! assembled form factor matrix, the hierarchical link set, a test's own struct.
//! [`RowOperator`] adds access to the stored rows, which the solvers that work entry by entry
//! need: Gauss–Seidel's in-place sweep, Southwell's shots (the columns of `K`, found once by
//! transposing the rows) and CG's symmetrised matrix `(A_i K_ij + A_j K_ji)/2` (built from
//! the rows and their transpose). [`FormFactorMatrix`] implements both, with `K = F`.

use super::RowSplit;
use crate::matrix::FormFactorMatrix;

/// A square linear operator `x ↦ K x` on `f64` vectors.
///
/// `apply` must be a function of `x` alone (same `x`, bit-identical `out`), so that solves
/// are deterministic.
pub trait Operator: Sync {
    /// Number of unknowns (rows and columns of `K`).
    fn n(&self) -> usize;

    /// `out = K x`.
    ///
    /// # Panics
    /// May panic if `x` or `out` is not of length [`Operator::n`].
    fn apply(&self, x: &[f64], out: &mut [f64]);
}

/// An operator stored row by row, for the solvers that need single rows or entries.
pub trait RowOperator: Operator {
    /// `(K x)_i = Σ_j K_ij x_j`, summed in the order of [`RowOperator::row_entries`].
    fn row_dot(&self, i: usize, x: &[f64]) -> f64;

    /// `Σ_{j ≥ i} K_ij x_j`: row `i` from the diagonal on (Gauss–Seidel's residual of a
    /// sweep).
    fn row_dot_from_diagonal(&self, i: usize, x: &[f64]) -> f64 {
        self.row_entries(i)
            .filter(|&(j, _)| j as usize >= i)
            .map(|(j, v)| v * x[j as usize])
            .sum()
    }

    /// The stored entries `(j, K_ij)` of row `i`, by increasing `j`.
    fn row_entries(&self, i: usize) -> impl Iterator<Item = (u32, f64)> + '_;

    /// Number of stored entries (a capacity hint for derived matrices).
    fn nnz(&self) -> usize;

    /// How the rows are split over the processes of a job, if they are: then only the rows
    /// of this process's shard are stored here (the others' [`RowOperator::row_entries`] are
    /// empty), and [`Operator::apply`] gathers the rest. `None`: every row is here.
    fn split(&self) -> Option<&dyn RowSplit> {
        None
    }
}

impl Operator for FormFactorMatrix {
    fn n(&self) -> usize {
        FormFactorMatrix::n(self)
    }

    fn apply(&self, x: &[f64], out: &mut [f64]) {
        self.mul_vec(x, out);
    }
}

impl RowOperator for FormFactorMatrix {
    #[inline]
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        FormFactorMatrix::row_dot(self, i, x)
    }

    fn row_dot_from_diagonal(&self, i: usize, x: &[f64]) -> f64 {
        let (cols, vals, _) = self.row(i);
        let from = cols.partition_point(|&j| (j as usize) < i);
        cols[from..]
            .iter()
            .zip(&vals[from..])
            .map(|(&j, &v)| v as f64 * x[j as usize])
            .sum()
    }

    fn row_entries(&self, i: usize) -> impl Iterator<Item = (u32, f64)> + '_ {
        let (cols, vals, _) = self.row(i);
        cols.iter().zip(vals).map(|(&j, &v)| (j, v as f64))
    }

    fn nnz(&self) -> usize {
        FormFactorMatrix::nnz(self)
    }
}
