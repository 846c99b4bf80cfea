//! Enclosure conditioning: makes the surfaces' form factors reciprocal, rows sum to 1 and
//! every entry lie in [0, its exact unoccluded value], changing each entry in proportion to
//! its variance, and audits the changes in error bars.
//!
//! 1. Reciprocity: `G_IJ = G_JI = (A_I F_IJ + A_J F_JI) / 2`, the area-weighted mean.
//! 2. Rows to 1 by the least change: minimise `Σ (X_p − G_p)² / v_p` over the symmetric
//!    pairs `p` subject to `Σ_J X_IJ = A_I`, where `v_p` is the variance of `G_p` plus a floor
//!    of ([`FLOOR`]·A)² (exact entries may move by their rounding only). The solution is
//!    `X_IJ = G_IJ + v_IJ (μ_I + μ_J)` with `(Σ_p v_p m_p m_pᵀ) μ = A − M G`, solved by
//!    conjugate gradients until every row sums to 1 within [`ROW_TOLERANCE`].
//! 3. Bounds: an entry pushed outside `[0, A_I F⁰_IJ]` (`F⁰` the exact unoccluded value) is
//!    fixed at the bound and the rest solved again, until none is outside.
//!
//! The audit gives, per row, the largest entry change and the row sum's change, in error bars
//! (`σ` of the estimate combined with [`FLOOR`]). **Rule**: the conditioning is refused when an
//! entry changes by more than [`MAX_SIGMAS`] error bars, or a row sum was more than
//! [`MAX_SIGMAS`] error bars from 1: the matrix is then not that of a closed enclosure within
//! its own error bars, and forcing it would hide the fault.

use std::collections::HashMap;

use super::surfaces::{SurfaceEntry, SurfaceGroups, SurfaceMatrix};
use crate::geometry::{unoccluded_form_factor, QuadratureOptions};
use crate::scene::Scene;

/// Error-bar floor on every entry (form factor units): the precision of an exact entry
/// stored in f32 and of the files' six decimals.
pub const FLOOR: f64 = 1e-6;
/// Rows sum to 1 within this after conditioning.
pub const ROW_TOLERANCE: f64 = 1e-9;
/// Largest change, in error bars, the conditioning may make.
pub const MAX_SIGMAS: f64 = 4.0;

/// The largest change in one row.
#[derive(Clone, Debug, PartialEq)]
pub struct RowAudit {
    pub row: usize,
    /// `Σ_J F_IJ` before, and its error bar.
    pub sum_before: f64,
    pub sum_sigma: f64,
    /// Column, value before and after, and the change in error bars, of the entry that
    /// changed most (in error bars).
    pub column: usize,
    pub before: f64,
    pub after: f64,
    pub entry_sigmas: f64,
}

impl RowAudit {
    /// `|1 − Σ_J F_IJ|` in error bars.
    pub fn sum_sigmas(&self) -> f64 {
        (1.0 - self.sum_before).abs() / self.sum_sigma
    }
}

/// What the conditioning changed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Audit {
    pub rows: Vec<RowAudit>,
    /// Entries fixed at a bound (0 or the unoccluded value).
    pub clamped: usize,
    /// Conjugate-gradient iterations over all rounds.
    pub iterations: usize,
}

impl Audit {
    /// The row whose largest entry change is largest in error bars.
    pub fn worst_entry(&self) -> Option<&RowAudit> {
        self.rows
            .iter()
            .max_by(|a, b| a.entry_sigmas.total_cmp(&b.entry_sigmas))
    }

    /// The row whose sum was farthest from 1 in error bars.
    pub fn worst_row(&self) -> Option<&RowAudit> {
        self.rows
            .iter()
            .max_by(|a, b| a.sum_sigmas().total_cmp(&b.sum_sigmas()))
    }

    /// True if every change is within [`MAX_SIGMAS`] error bars.
    pub fn acceptable(&self) -> bool {
        self.rows
            .iter()
            .all(|r| r.entry_sigmas <= MAX_SIGMAS && r.sum_sigmas() <= MAX_SIGMAS)
    }

    /// Lines for a report: the worst entry and the worst row.
    pub fn summary(&self) -> String {
        let mut s = format!(
            "enclosure    rule: refuse if an entry changes by more than {MAX_SIGMAS} error bars or a row sum is more than {MAX_SIGMAS} from 1 (error bar: σ combined with {FLOOR:e}); {} entries clamped",
            self.clamped
        );
        if let Some(r) = self.worst_entry() {
            s += &format!(
                "\n             largest entry change: F({}, {}) {:.6} → {:.6}, {:.2} error bars",
                r.row + 1,
                r.column + 1,
                r.before,
                r.after,
                r.entry_sigmas
            );
        }
        if let Some(r) = self.worst_row() {
            s += &format!(
                "\n             largest row change: row {} summed to {:.6} ± {:.2e}, {:.2} error bars from 1",
                r.row + 1,
                r.sum_before,
                r.sum_sigma,
                r.sum_sigmas()
            );
        }
        s
    }
}

/// Why a matrix could not be conditioned.
#[derive(Debug, thiserror::Error)]
pub enum EnclosureError {
    #[error("the surfaces do not form an enclosure within the error bars: conditioning refused\n{}", .0.summary())]
    Refused(Audit),
    #[error("row {row} cannot sum to 1 within the bounds [0, unoccluded value] (it reaches {sum:.6}): not an enclosure, conditioning refused\n{}", .audit.summary())]
    Infeasible { row: usize, sum: f64, audit: Audit },
}

/// The exact unoccluded `F⁰_IJ` of every stored entry: `Σ_{i∈I, j∈J} A_i F⁰_ij / A_I`.
pub fn unoccluded_bounds(
    scene: &Scene,
    groups: &SurfaceGroups,
    m: &SurfaceMatrix,
) -> SurfaceMatrix {
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); m.n()];
    for (i, g) in groups.of_patch.iter().enumerate() {
        if let Some(g) = g {
            members[*g as usize].push(i);
        }
    }
    let opts = QuadratureOptions::default();
    let rows = m
        .rows
        .iter()
        .enumerate()
        .map(|(big_i, row)| {
            row.iter()
                .map(|e| {
                    let mut af = 0.0;
                    for &i in &members[big_i] {
                        for &j in &members[e.j as usize] {
                            let (pi, pj) = (&scene.patches[i], &scene.patches[j]);
                            let (v, err) = unoccluded_form_factor(pi, pj, &opts);
                            af += pi.area * (v + err);
                        }
                    }
                    SurfaceEntry {
                        j: e.j,
                        value: af / m.areas[big_i],
                        stderr: 0.0,
                    }
                })
                .collect()
        })
        .collect();
    SurfaceMatrix {
        areas: m.areas.clone(),
        rows,
    }
}

/// One symmetric pair `{I, J}`.
struct Pair {
    i: usize,
    j: usize,
    g: f64,
    v: f64,
    upper: f64,
    fixed: bool,
}

/// Conditions `m` for an enclosure (see the module docs), with `bounds` from
/// [`unoccluded_bounds`].
///
/// # Errors
/// [`EnclosureError::Refused`] with the audit when the changes exceed the rule;
/// [`EnclosureError::Infeasible`] (with the audit) when a row cannot reach 1 within its
/// bounds.
pub fn condition(
    m: &SurfaceMatrix,
    bounds: &SurfaceMatrix,
) -> Result<(SurfaceMatrix, Audit), EnclosureError> {
    let (n, a) = (m.n(), &m.areas);
    let mut pairs = symmetric_pairs(m, bounds);
    let mut audit = Audit::default();
    let x = project(&mut pairs, a, n, &mut audit);
    let mut sums = vec![0.0; n];
    for (p, xp) in pairs.iter().zip(&x) {
        sums[p.i] += xp;
        if p.i != p.j {
            sums[p.j] += xp;
        }
    }
    let infeasible = (0..n).find(|&r| (sums[r] / a[r] - 1.0).abs() > ROW_TOLERANCE);
    let rows = conditioned_rows(&pairs, &x, a, n);
    let rows = audit_rows(m, rows, &mut audit);
    if let Some(row) = infeasible {
        return Err(EnclosureError::Infeasible {
            row: row + 1,
            sum: sums[row] / a[row],
            audit,
        });
    }
    if !audit.acceptable() {
        return Err(EnclosureError::Refused(audit));
    }
    Ok((
        SurfaceMatrix {
            areas: m.areas.clone(),
            rows,
        },
        audit,
    ))
}

/// One pair per unordered `(i, j)` of `m`: its estimate `g` of `A_i F_ij` (the two
/// directions averaged), the variance `v` of that estimate and the upper bound from
/// `bounds`, clamped to it.
fn symmetric_pairs(m: &SurfaceMatrix, bounds: &SurfaceMatrix) -> Vec<Pair> {
    let a = &m.areas;
    let mut pairs: Vec<Pair> = Vec::new();
    let mut index: HashMap<(usize, usize), usize> = HashMap::new();
    for (i, row) in m.rows.iter().enumerate() {
        for (e, b) in row.iter().zip(&bounds.rows[i]) {
            let j = e.j as usize;
            let key = (i.min(j), i.max(j));
            let half = if i == j { 1.0 } else { 0.5 };
            let sigma = if e.stderr.is_finite() { e.stderr } else { 0.0 };
            let k = *index.entry(key).or_insert_with(|| {
                pairs.push(Pair {
                    i: key.0,
                    j: key.1,
                    g: 0.0,
                    v: (FLOOR * a[key.0].min(a[key.1])).powi(2),
                    upper: f64::INFINITY,
                    fixed: false,
                });
                pairs.len() - 1
            });
            let p = &mut pairs[k];
            p.g += half * a[i] * e.value;
            p.v += (half * a[i] * sigma).powi(2);
            p.upper = p.upper.min(a[i] * b.value);
        }
    }
    for p in &mut pairs {
        if p.g > p.upper {
            p.g = p.upper;
        }
    }
    pairs
}

/// The weighted projection onto the rows' sums, pairs leaving `[0, upper]` fixed at the
/// bound and the rest projected again (at most 100 rounds): the conditioned `A_i F_ij` per
/// pair. Counts the clamped pairs and the multipliers' iterations in `audit`.
fn project(pairs: &mut [Pair], a: &[f64], n: usize, audit: &mut Audit) -> Vec<f64> {
    let mut x: Vec<f64> = pairs.iter().map(|p| p.g).collect();
    for _round in 0..100 {
        let mu = solve_multipliers(pairs, a, n, &mut audit.iterations);
        let mut outside = 0;
        for (p, xp) in pairs.iter_mut().zip(x.iter_mut()) {
            if p.fixed {
                continue;
            }
            let shift = if p.i == p.j {
                mu[p.i]
            } else {
                mu[p.i] + mu[p.j]
            };
            let value = p.g + p.v * shift;
            if value < 0.0 || value > p.upper {
                *xp = value.clamp(0.0, p.upper);
                p.g = *xp;
                p.fixed = true;
                outside += 1;
            } else {
                *xp = value;
            }
        }
        audit.clamped += outside;
        if outside == 0 {
            break;
        }
    }
    x
}

/// The rows of `F` from the conditioned `A_i F_ij` per pair, both directions, sorted by
/// column (error bars filled in by [`audit_rows`]).
fn conditioned_rows(pairs: &[Pair], x: &[f64], a: &[f64], n: usize) -> Vec<Vec<SurfaceEntry>> {
    let mut rows: Vec<Vec<SurfaceEntry>> = vec![Vec::new(); n];
    for (p, xp) in pairs.iter().zip(x) {
        rows[p.i].push(SurfaceEntry {
            j: p.j as u32,
            value: xp / a[p.i],
            stderr: 0.0,
        });
        if p.i != p.j {
            rows[p.j].push(SurfaceEntry {
                j: p.i as u32,
                value: xp / a[p.j],
                stderr: 0.0,
            });
        }
    }
    for row in &mut rows {
        row.sort_by_key(|e| e.j);
    }
    rows
}

/// Gives the conditioned `rows` the estimates' error bars of `m` and records, per row, the
/// entry that moved farthest in its own error bars.
fn audit_rows(
    m: &SurfaceMatrix,
    mut rows: Vec<Vec<SurfaceEntry>>,
    audit: &mut Audit,
) -> Vec<Vec<SurfaceEntry>> {
    for (i, row) in rows.iter_mut().enumerate() {
        let before = &m.rows[i];
        let sum_before: f64 = before.iter().map(|e| e.value).sum();
        let var: f64 = before
            .iter()
            .filter(|e| e.stderr.is_finite())
            .map(|e| e.stderr * e.stderr)
            .sum();
        let mut worst = RowAudit {
            row: i,
            sum_before,
            sum_sigma: (var + FLOOR * FLOOR).sqrt(),
            column: i,
            before: 0.0,
            after: 0.0,
            entry_sigmas: 0.0,
        };
        for e in row.iter_mut() {
            let old = before
                .binary_search_by_key(&e.j, |o| o.j)
                .map(|k| before[k])
                .ok();
            let (value, sigma) = old.map_or((0.0, 0.0), |o| (o.value, o.stderr));
            e.stderr = sigma;
            let sigma = if sigma.is_finite() { sigma } else { 0.0 };
            let z = (e.value - value).abs() / libm::hypot(sigma, FLOOR);
            if z > worst.entry_sigmas {
                worst.column = e.j as usize;
                worst.before = value;
                worst.after = e.value;
                worst.entry_sigmas = z;
            }
        }
        audit.rows.push(worst);
    }
    rows
}

/// Solves `K μ = A − (row sums of the current pairs)` by conjugate gradients, where
/// `K = Σ_p v_p m_p m_pᵀ` over the free pairs (`m_p` has a 1 at both of its surfaces).
fn solve_multipliers(pairs: &[Pair], a: &[f64], n: usize, iterations: &mut usize) -> Vec<f64> {
    let apply = |x: &[f64], y: &mut [f64]| {
        y.iter_mut().for_each(|v| *v = 0.0);
        for p in pairs.iter().filter(|p| !p.fixed) {
            if p.i == p.j {
                y[p.i] += p.v * x[p.i];
            } else {
                let s = p.v * (x[p.i] + x[p.j]);
                y[p.i] += s;
                y[p.j] += s;
            }
        }
    };
    let mut r: Vec<f64> = a.to_vec();
    for p in pairs {
        r[p.i] -= p.g;
        if p.i != p.j {
            r[p.j] -= p.g;
        }
    }
    let scale: f64 = a.iter().fold(0.0, |m, &x| m.max(x));
    let mut mu = vec![0.0; n];
    let mut d = r.clone();
    let mut kd = vec![0.0; n];
    let mut rr: f64 = r.iter().map(|x| x * x).sum();
    for _ in 0..10 * n + 100 {
        let rmax = r.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if rmax <= 0.1 * ROW_TOLERANCE * scale {
            break;
        }
        apply(&d, &mut kd);
        let dkd: f64 = d.iter().zip(&kd).map(|(x, y)| x * y).sum();
        if dkd <= 0.0 {
            break;
        }
        let alpha = rr / dkd;
        for k in 0..n {
            mu[k] += alpha * d[k];
            r[k] -= alpha * kd[k];
        }
        let rr_new: f64 = r.iter().map(|x| x * x).sum();
        let beta = rr_new / rr;
        rr = rr_new;
        for k in 0..n {
            d[k] = r[k] + beta * d[k];
        }
        *iterations += 1;
    }
    mu
}

#[cfg(test)]
mod tests {
    use super::*;

    fn matrix(f: impl Fn(usize, usize) -> (f64, f64)) -> SurfaceMatrix {
        SurfaceMatrix {
            areas: vec![1.0; 4],
            rows: (0..4)
                .map(|i| {
                    (0..4)
                        .filter(|&j| j != i)
                        .map(|j| {
                            let (value, stderr) = f(i, j);
                            SurfaceEntry {
                                j: j as u32,
                                value,
                                stderr,
                            }
                        })
                        .collect()
                })
                .collect(),
        }
    }

    /// A regular tetrahedron's faces see each other with F = 1/3 (symmetry and closure).
    /// Estimates 0.6 for the pairs {1, 2} and {3, 4}, above that unoccluded bound (as
    /// View3D's F = 1.31 near an obstruction), and 0.2 elsewhere: rows already sum to 1, so
    /// only the clamp moves anything, and the closed rows then force every entry to 1/3.
    #[test]
    fn an_entry_above_its_unoccluded_value_is_clamped_and_the_rows_rebalanced() {
        let third = 1.0 / 3.0;
        let est = matrix(|i, j| match (i.min(j), i.max(j)) {
            (0, 1) | (2, 3) => (0.6, 0.1),
            _ => (0.2, 0.1),
        });
        let bounds = matrix(|_, _| (third, 0.0));
        let (out, audit) = condition(&est, &bounds).expect("conditions");
        assert!(audit.clamped >= 1, "{audit:?}");
        for i in 0..4 {
            assert!((out.row_sum(i) - 1.0).abs() < 1e-9);
            for j in (0..4).filter(|&j| j != i) {
                let v = out.get(i, j);
                assert!((v - third).abs() < 1e-8, "F{i}{j} = {v}");
            }
        }
        let worst = audit.worst_entry().expect("rows");
        assert!((worst.entry_sigmas - (0.6 - third) / libm::hypot(0.1, FLOOR)).abs() < 1e-6);
    }

    /// The same estimates with error bars ten times smaller: moving 0.6 to 1/3 is 27 error
    /// bars, so the conditioning is refused.
    #[test]
    fn changes_beyond_four_error_bars_are_refused() {
        let est = matrix(|i, j| match (i.min(j), i.max(j)) {
            (0, 1) | (2, 3) => (0.6, 0.01),
            _ => (0.2, 0.01),
        });
        let bounds = matrix(|_, _| (1.0 / 3.0, 0.0));
        match condition(&est, &bounds) {
            Err(EnclosureError::Refused(audit)) => assert!(!audit.acceptable()),
            other => panic!("expected a refusal, got {other:?}"),
        }
    }
}
