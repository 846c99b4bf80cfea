//! Comparing two form factor matrices of the same patches: a method against a reference.
//!
//! Built for `radiosity compare` (hemicube against Monte Carlo), whose run is [`compare`]
//! ([`CompareConfig::new`] has the command's defaults); the statistics themselves are pure:
//! given the two matrices, the patch areas and (for radiosity) two solutions, they compute
//! the errors. The reference's error bars decide whether a difference is real or noise: an
//! entry counts as *exceeding* when `|F_test − F_ref| > k σ_ref`.
//!
//! Definitions (the entries considered are those nonzero in either matrix):
//! - `difference = F_test − F_ref`; `max_abs`, `rms_abs` over the entries;
//! - `area_weighted_abs = Σ_ij A_i |d_ij| / Σ_i A_i`: the area-weighted mean over rows of
//!   each row's total misdirected fraction of power;
//! - relative errors `|d| / F_ref` over the entries the reference resolves
//!   (`F_ref > k σ_ref`), and `area_weighted_rel = Σ A_i |d_ij| / Σ A_i F_ref,ij`: the
//!   misdirected power over the power exchanged, which tiny entries cannot dominate.

pub mod causes;
pub mod heatmap;
mod run;

pub use run::{
    causes, compare, solve, write_outputs, CompareConfig, CompareError, Compared, HeatMapInfo,
    HeatMapSettings, HeatMaps, MatrixRun, PatchErrors, Summary, K, OUT_FILES,
};

use std::io::{self, Write};

use serde::Serialize;

use crate::formfactor::FormFactorMatrix;

/// One entry nonzero in either matrix (0 and stderr 0 where a matrix stores nothing).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EntryPair {
    pub i: u32,
    pub j: u32,
    pub f_ref: f64,
    pub stderr_ref: f64,
    pub f_test: f64,
    /// NaN where the test method gives no error bar.
    pub stderr_test: f64,
}

impl EntryPair {
    /// `F_test − F_ref`.
    pub fn difference(&self) -> f64 {
        self.f_test - self.f_ref
    }
}

/// Statistics of the per-entry differences.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct EntryErrors {
    /// Entries nonzero in either matrix.
    pub entries: usize,
    pub max_abs: f64,
    pub rms_abs: f64,
    pub area_weighted_abs: f64,
    /// Entries the reference resolves (`F_ref > k σ_ref`): the relative errors' domain.
    pub resolved: usize,
    pub max_rel: f64,
    pub rms_rel: f64,
    pub area_weighted_rel: f64,
    /// The `k` of the error-bar test.
    pub k: f64,
    /// Entries with `|d| > k σ_ref`: differences the reference's noise does not explain.
    pub exceeding: usize,
}

/// Statistics of the row sums `Σ_j F_ij`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RowSumErrors {
    pub max_abs: f64,
    pub rms: f64,
    pub mean_ref: f64,
    pub mean_test: f64,
}

/// Statistics of the solved radiosity `B` (every patch and channel).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RadiosityErrors {
    pub max_abs: f64,
    pub rms: f64,
    /// `Σ_i A_i mean_c |ΔB_ic| / Σ_i A_i`.
    pub area_weighted_abs: f64,
    /// Largest `|ΔB_ic| / B_ref,ic` over channels with `B_ref > 0`.
    pub max_rel: f64,
    /// `Σ_ic A_i |ΔB_ic| / Σ_ic A_i B_ref,ic` (0 for a dark scene).
    pub area_weighted_rel: f64,
}

/// Every entry nonzero in `reference` or `test`, sorted by `(i, j)`.
///
/// # Panics
/// If the matrices differ in size.
#[track_caller]
pub fn entry_pairs(reference: &FormFactorMatrix, test: &FormFactorMatrix) -> Vec<EntryPair> {
    assert_eq!(reference.n(), test.n(), "matrices of different sizes");
    let mut out = Vec::new();
    for i in 0..reference.n() {
        let (a, b): (Vec<_>, Vec<_>) = (
            reference.row_entries(i).collect(),
            test.row_entries(i).collect(),
        );
        let (mut x, mut y) = (0, 0);
        while x < a.len() || y < b.len() {
            let ja = a.get(x).map_or(u32::MAX, |e| e.j);
            let jb = b.get(y).map_or(u32::MAX, |e| e.j);
            let j = ja.min(jb);
            let mut p = EntryPair {
                i: i as u32,
                j,
                f_ref: 0.0,
                stderr_ref: 0.0,
                f_test: 0.0,
                stderr_test: f64::NAN,
            };
            if ja == j {
                (p.f_ref, p.stderr_ref) = (a[x].value as f64, a[x].stderr as f64);
                x += 1;
            }
            if jb == j {
                (p.f_test, p.stderr_test) = (b[y].value as f64, b[y].stderr as f64);
                y += 1;
            }
            out.push(p);
        }
    }
    out
}

/// Per-entry statistics of `pairs`, with `area[i]` the area of patch `i` and `k` the
/// error-bar multiple.
pub fn entry_errors(pairs: &[EntryPair], area: &[f64], k: f64) -> EntryErrors {
    let mut e = EntryErrors {
        entries: pairs.len(),
        k,
        ..EntryErrors::default()
    };
    let (mut sq, mut sq_rel, mut weighted, mut weighted_ref) = (0.0, 0.0, 0.0, 0.0);
    for p in pairs {
        let d = p.difference().abs();
        let sigma = if p.stderr_ref.is_finite() {
            p.stderr_ref
        } else {
            0.0
        };
        e.max_abs = e.max_abs.max(d);
        sq += d * d;
        weighted += area[p.i as usize] * d;
        weighted_ref += area[p.i as usize] * p.f_ref;
        if d > k * sigma {
            e.exceeding += 1;
        }
        if p.f_ref > 0.0 && p.f_ref > k * sigma {
            let r = d / p.f_ref;
            e.resolved += 1;
            e.max_rel = e.max_rel.max(r);
            sq_rel += r * r;
        }
    }
    let total_area: f64 = area.iter().sum();
    e.rms_abs = mean_sqrt(sq, e.entries);
    e.rms_rel = mean_sqrt(sq_rel, e.resolved);
    e.area_weighted_abs = ratio(weighted, total_area);
    e.area_weighted_rel = ratio(weighted, weighted_ref);
    e
}

/// Row-sum statistics of `test` against `reference`.
pub fn row_sum_errors(reference: &FormFactorMatrix, test: &FormFactorMatrix) -> RowSumErrors {
    let n = reference.n();
    let (mut max, mut sq, mut sr, mut st) = (0.0f64, 0.0, 0.0, 0.0);
    for i in 0..n {
        let (a, b) = (reference.row_sum(i), test.row_sum(i));
        max = max.max((b - a).abs());
        sq += (b - a).powi(2);
        sr += a;
        st += b;
    }
    RowSumErrors {
        max_abs: max,
        rms: mean_sqrt(sq, n),
        mean_ref: ratio(sr, n as f64),
        mean_test: ratio(st, n as f64),
    }
}

/// Radiosity statistics of `test` against `reference` (per patch `[r, g, b]`).
///
/// # Panics
/// If the slices differ in length.
#[track_caller]
pub fn radiosity_errors(
    reference: &[[f64; 3]],
    test: &[[f64; 3]],
    area: &[f64],
) -> RadiosityErrors {
    assert!(reference.len() == test.len() && test.len() == area.len());
    let mut e = RadiosityErrors::default();
    let (mut sq, mut weighted, mut weighted_ref, mut total_area) = (0.0, 0.0, 0.0, 0.0);
    for ((r, t), &a) in reference.iter().zip(test).zip(area) {
        for c in 0..3 {
            let d = (t[c] - r[c]).abs();
            e.max_abs = e.max_abs.max(d);
            sq += d * d;
            weighted += a * d;
            weighted_ref += a * r[c];
            if r[c] > 0.0 {
                e.max_rel = e.max_rel.max(d / r[c]);
            }
        }
        total_area += a;
    }
    e.rms = mean_sqrt(sq, 3 * area.len());
    e.area_weighted_abs = ratio(weighted / 3.0, total_area);
    e.area_weighted_rel = ratio(weighted, weighted_ref);
    e
}

/// Per patch, the relative radiosity error `Σ_c |ΔB_c| / Σ_c B_ref,c` over the three
/// channels (NaN for a patch the reference leaves black).
///
/// # Panics
/// If the slices differ in length.
#[track_caller]
pub fn patch_relative_errors(reference: &[[f64; 3]], test: &[[f64; 3]]) -> Vec<f64> {
    assert_eq!(reference.len(), test.len());
    reference
        .iter()
        .zip(test)
        .map(|(r, t)| {
            let d: f64 = (0..3).map(|c| (t[c] - r[c]).abs()).sum();
            let b: f64 = r.iter().sum();
            if b > 0.0 {
                d / b
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// Per patch, the absolute radiosity error `mean_c |ΔB_c|` (W/m²).
///
/// # Panics
/// If the slices differ in length.
#[track_caller]
pub fn patch_absolute_errors(reference: &[[f64; 3]], test: &[[f64; 3]]) -> Vec<f64> {
    assert_eq!(reference.len(), test.len());
    reference
        .iter()
        .zip(test)
        .map(|(r, t)| (0..3).map(|c| (t[c] - r[c]).abs()).sum::<f64>() / 3.0)
        .collect()
}

/// Per patch `i`, the row error `Σ_j |F_test,ij − F_ref,ij|` of `pairs` (`n` patches).
pub fn row_errors(pairs: &[EntryPair], n: usize) -> Vec<f64> {
    let mut out = vec![0.0; n];
    for p in pairs {
        if let Some(r) = out.get_mut(p.i as usize) {
            *r += p.difference().abs();
        }
    }
    out
}

/// Writes `pairs` as CSV: `i,j,f_mc,stderr_mc,f_hemicube,difference,stderr_hemicube`
/// (empty where a value is NaN).
pub fn write_entries_csv(w: &mut dyn Write, pairs: &[EntryPair]) -> io::Result<()> {
    writeln!(
        w,
        "i,j,f_mc,stderr_mc,f_hemicube,difference,stderr_hemicube"
    )?;
    let opt = |x: f64| {
        if x.is_finite() {
            x.to_string()
        } else {
            String::new()
        }
    };
    for p in pairs {
        writeln!(
            w,
            "{},{},{},{},{},{},{}",
            p.i,
            p.j,
            p.f_ref,
            opt(p.stderr_ref),
            p.f_test,
            p.difference(),
            opt(p.stderr_test)
        )?;
    }
    Ok(())
}

fn mean_sqrt(sum_sq: f64, n: usize) -> f64 {
    if n == 0 {
        0.0
    } else {
        (sum_sq / n as f64).sqrt()
    }
}

fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formfactor::Entry;

    #[test]
    fn union_of_entries_and_their_statistics() {
        let e = |j, value, stderr| Entry { j, value, stderr };
        let reference = FormFactorMatrix::from_rows(vec![vec![e(1, 0.5, 0.01)], vec![]]);
        let test =
            FormFactorMatrix::from_rows(vec![vec![e(1, 0.25, f32::NAN)], vec![e(0, 0.125, 0.0)]]);
        let pairs = entry_pairs(&reference, &test);
        assert_eq!(pairs.len(), 2);
        assert_eq!((pairs[1].i, pairs[1].j, pairs[1].f_ref), (1, 0, 0.0));
        let s = entry_errors(&pairs, &[1.0, 3.0], 3.0);
        assert_eq!(s.max_abs, 0.25);
        assert_eq!(s.exceeding, 2);
        assert_eq!(s.resolved, 1);
        assert_eq!(s.max_rel, 0.5);
        // (1 · 0.25 + 3 · 0.125) / (1 · 0.5)
        assert!((s.area_weighted_rel - 1.25).abs() < 1e-12);
    }
}
