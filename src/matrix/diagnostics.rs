//! Reciprocity and closure: averaging `A_i F_ij` with `A_j F_ji`, and how far a matrix is
//! from reciprocal or closed, in error-bar units.
//!
//! Exact form factors satisfy `A_i F_ij = A_j F_ji`; estimates of the two entries are
//! independent, so their area-weighted mean estimates both with less variance
//! ([`average_reciprocal`], `--reciprocity average`). Before averaging,
//! [`reciprocity_violation`] measures the largest `|A_i F_ij − A_j F_ji|` in units of its
//! combined error bar; [`closure`] the row sums (1 in a closed scene).

use super::sparse::Deviations;
use super::{Entry, FormFactorMatrix};

/// `--reciprocity`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Reciprocity {
    /// Keep both estimates as they are.
    #[default]
    Keep,
    /// Replace `A_i F_ij` and `A_j F_ji` by their mean.
    Average,
}

impl std::str::FromStr for Reciprocity {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "keep" | "none" => Ok(Reciprocity::Keep),
            "average" => Ok(Reciprocity::Average),
            o => Err(format!("expected keep or average, got '{o}'")),
        }
    }
}

/// The worst pair of a reciprocity check.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReciprocityViolation {
    pub i: usize,
    pub j: usize,
    /// `|A_i F_ij − A_j F_ji| / σ` (σ the combined error bar; infinite when σ = 0 and the
    /// difference is not).
    pub sigmas: f64,
    /// `|A_i F_ij − A_j F_ji| / max(A_i F_ij, A_j F_ji)`.
    pub relative: f64,
}

fn entry_or_zero(m: &FormFactorMatrix, i: usize, j: usize) -> (f64, f64) {
    m.entry(i, j).map_or((0.0, 0.0), |e| {
        let s = if e.stderr.is_finite() { e.stderr } else { 0.0 };
        (e.value as f64, s as f64)
    })
}

/// Entry (i, j)'s replicate deviations, if the matrix keeps them and stores the entry.
fn deviations(m: &FormFactorMatrix, i: usize, j: usize) -> Option<Deviations> {
    let (devs, _) = m.deviations(i)?;
    let k = m.row(i).0.binary_search(&(j as u32)).ok()?;
    Some(devs[k])
}

/// The pair farthest from reciprocity, in error-bar units (`None` for an empty matrix).
pub fn reciprocity_violation(m: &FormFactorMatrix, area: &[f64]) -> Option<ReciprocityViolation> {
    reciprocity_violation_of_rows(m, 0..m.n(), area, |i, j| entry_or_zero(m, j, i))
}

/// [`reciprocity_violation`] over the entries of the rows `rows`, with `transposed(i, j)` the
/// value and error bar of `F_ji` (0 and 0 if not stored): the first largest violation in row
/// order.
pub fn reciprocity_violation_of_rows(
    m: &FormFactorMatrix,
    rows: std::ops::Range<usize>,
    area: &[f64],
    transposed: impl Fn(usize, usize) -> (f64, f64),
) -> Option<ReciprocityViolation> {
    let mut worst: Option<ReciprocityViolation> = None;
    for i in rows {
        for e in m.row_entries(i) {
            let j = e.j as usize;
            let (fji, sji) = transposed(i, j);
            let (a, b) = (area[i] * e.value as f64, area[j] * fji);
            let s_ij = if e.stderr.is_finite() {
                e.stderr as f64
            } else {
                0.0
            };
            let sigma = ((area[i] * s_ij).powi(2) + (area[j] * sji).powi(2)).sqrt();
            let diff = (a - b).abs();
            let sigmas = if sigma > 0.0 {
                diff / sigma
            } else if diff > 0.0 {
                f64::INFINITY
            } else {
                0.0
            };
            let v = ReciprocityViolation {
                i,
                j,
                sigmas,
                relative: diff / a.max(b),
            };
            if worst.is_none_or(|w| v.sigmas > w.sigmas) {
                worst = Some(v);
            }
        }
    }
    worst
}

/// `F` with `A_i F_ij` and `A_j F_ji` replaced by their mean (an entry missing on one side
/// counts as an estimate of 0 with no error bar).
pub fn average_reciprocal(m: &FormFactorMatrix, area: &[f64]) -> FormFactorMatrix {
    let rows = (0..m.n())
        .map(|i| {
            let mut cols: Vec<u32> = m.row(i).0.to_vec();
            // Entries j → i whose mirror i → j is missing still give row i an entry.
            for j in 0..m.n() {
                if m.entry(j, i).is_some() && m.entry(i, j).is_none() {
                    cols.push(j as u32);
                }
            }
            cols.sort_unstable();
            cols.into_iter()
                .map(|j| {
                    let (fij, sij) = entry_or_zero(m, i, j as usize);
                    let (fji, sji) = entry_or_zero(m, j as usize, i);
                    let aj = area[j as usize];
                    let value = (area[i] * fij + aj * fji) / (2.0 * area[i]);
                    let var = (area[i] * sij).powi(2) + (aj * sji).powi(2);
                    let entry = Entry {
                        j,
                        value: value as f32,
                        stderr: (var.sqrt() / (2.0 * area[i])) as f32,
                    };
                    // Replicate r of the mean is the mean of both entries' replicate r.
                    let (dij, dji) = (deviations(m, i, j as usize), deviations(m, j as usize, i));
                    let devs = (dij.is_some() || dji.is_some()).then(|| {
                        let (dij, dji) = (dij.unwrap_or_default(), dji.unwrap_or_default());
                        std::array::from_fn(|r| {
                            ((area[i] * dij[r] as f64 + aj * dji[r] as f64) / (2.0 * area[i]))
                                as f32
                        })
                    });
                    (entry, devs)
                })
                .collect()
        })
        .collect();
    FormFactorMatrix::from_replicated_rows(rows, m.has_deviations())
}

/// Row sums: the largest `|Σ_j F_ij − 1|` in error-bar units and the extreme sums.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closure {
    pub min_sum: f64,
    pub max_sum: f64,
    /// Row with the largest `|sum − 1| / σ_sum`, and that value (meaningful for a closed
    /// scene, where every row must sum to 1 within its error bar).
    pub worst_row: usize,
    pub worst_sigmas: f64,
}

/// Row-sum diagnostics of `m` (`None` for an empty matrix).
pub fn closure(m: &FormFactorMatrix) -> Option<Closure> {
    closure_of_rows(m, 0..m.n())
}

/// [`closure`] over the rows `rows` only (`None` if there are none).
pub fn closure_of_rows(m: &FormFactorMatrix, rows: std::ops::Range<usize>) -> Option<Closure> {
    rows.map(|i| {
        let (s, se) = (m.row_sum(i), m.row_sum_stderr(i));
        let sig = if se > 0.0 {
            (s - 1.0).abs() / se
        } else {
            f64::INFINITY
        };
        (i, s, sig)
    })
    .fold(None, |acc: Option<Closure>, (i, s, sig)| {
        let mut c = acc.unwrap_or(Closure {
            min_sum: s,
            max_sum: s,
            worst_row: i,
            worst_sigmas: sig,
        });
        c.min_sum = c.min_sum.min(s);
        c.max_sum = c.max_sum.max(s);
        if sig > c.worst_sigmas {
            (c.worst_row, c.worst_sigmas) = (i, sig);
        }
        Some(c)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn averaging_makes_the_matrix_reciprocal_and_shrinks_the_bars() {
        let e = |j, value, stderr| Entry { j, value, stderr };
        let m = FormFactorMatrix::from_rows(vec![vec![e(1, 0.30, 0.01)], vec![e(0, 0.18, 0.01)]]);
        let area = [1.0, 2.0];
        let v = reciprocity_violation(&m, &area).expect("entries");
        // A0 F01 = 0.30, A1 F10 = 0.36: 0.06 / √(0.01² + 0.02²).
        assert!((v.sigmas - 0.06 / 0.0005f64.sqrt()).abs() < 1e-5, "{v:?}");
        let a = average_reciprocal(&m, &area);
        let (f01, f10) = (a.get(0, 1) as f64, a.get(1, 0) as f64);
        assert!((f01 - 0.33).abs() < 1e-6 && (2.0 * f10 - 0.33).abs() < 1e-6);
        assert!(a.entry(0, 1).expect("e").stderr < 0.02);
    }
}
