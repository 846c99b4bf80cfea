//! Detecting form factor rows that sum to more than 1 beyond their error bars.

use crate::formfactor::FormFactorMatrix;
use serde::Serialize;

/// A row of F whose sum exceeds 1 by more than its error bar allows.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RowSumViolation {
    pub row: usize,
    /// `Σ_j F_ij`.
    pub sum: f64,
    /// Standard error of the sum (0 where the matrix gives NaN).
    pub stderr: f64,
}

/// Rows with `Σ_j F_ij > 1 + sigmas · stderr + 1e-6`: a bad matrix, to report before solving.
///
/// A row sum above 1 means a patch sends out more power than it has, which can make the
/// iterations diverge and CG's matrix indefinite. A NaN standard error counts as 0; the
/// `1e-6` absorbs f32 rounding of exact form factors.
pub fn row_sum_violations(f: &FormFactorMatrix, sigmas: f64) -> Vec<RowSumViolation> {
    (0..f.n())
        .filter_map(|row| {
            let sum = f.row_sum(row);
            let raw = f.row_sum_stderr(row);
            let stderr = if raw.is_nan() { 0.0 } else { raw };
            (sum > 1.0 + sigmas * stderr + 1e-6).then_some(RowSumViolation { row, sum, stderr })
        })
        .collect()
}
