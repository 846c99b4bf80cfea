//! Detecting form factor rows that sum to more than 1 beyond their error bars.

use crate::matrix::FormFactorMatrix;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrix::Entry;
    use crate::matrix::{replicate_stderr, Deviations, REPLICATES};

    /// A row of ten entries of 0.1 whose replicates all move together by ±d (the shared
    /// points' correlation), times `bias` on the first entry.
    fn row(d: f32, bias: f32) -> FormFactorMatrix {
        let devs: Deviations = std::array::from_fn(|r| if r % 2 == 0 { d } else { -d });
        let bar = replicate_stderr(devs.map(f64::from)) as f32;
        let entries = (0..10)
            .map(|j| {
                let value = if j == 0 { 0.1 * bias } else { 0.1 };
                (
                    Entry {
                        j: j + 1,
                        value,
                        stderr: bar,
                    },
                    Some(devs),
                )
            })
            .collect();
        let mut rows = vec![entries];
        rows.extend((0..10).map(|_| Vec::new()));
        FormFactorMatrix::from_replicated_rows(rows, false)
    }

    #[test]
    fn the_warning_uses_the_correlated_bar_and_fires_on_a_biased_row() {
        // Correlated deviations add up: the row's bar is 10 entry bars, not √10.
        let d = 1e-3;
        let m = row(d, 1.0);
        let entry = replicate_stderr([d as f64; REPLICATES]);
        assert!((m.row_sum_stderr(0) - 10.0 * entry).abs() < 1e-6 * entry);
        // An exact sum of 1 does not warn; 1 + 3 bars does not either (the threshold is 4).
        assert!(row_sum_violations(&m, 4.0).is_empty());
        let three = 1.0 + 3.0 * m.row_sum_stderr(0);
        let m3 = row(d, (three as f32 - 0.9) / 0.1);
        assert!(row_sum_violations(&m3, 4.0).is_empty());
        // The first entry biased up by 5 row bars: the warning fires on row 0.
        let five = 1.0 + 5.0 * m.row_sum_stderr(0);
        let biased = row(d, (five as f32 - 0.9) / 0.1);
        let v = row_sum_violations(&biased, 4.0);
        assert_eq!(v.len(), 1);
        assert_eq!(v[0].row, 0);
    }
}
