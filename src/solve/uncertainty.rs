//! The error bar of the solved radiosity, from the form factors' errors.
//!
//! To first order, an error `δF` in the form factors moves the solution by
//! `δb = (I − RF)⁻¹ R δF b`. The entries of a row share sample points, so their errors are
//! correlated and no sum of per-entry variances gives `δb`'s spread. When the matrix keeps its
//! entries' replicate deviations ([`FormFactorMatrix::deviations`]), replicate `r`'s
//! perturbation `δF_r` (its means minus the matrix) is propagated exactly:
//! `δb_r = (I − RF)⁻¹ R δF_r b`, all 16 at once by Jacobi iterations, and the error bar of
//! `b` is their spread ([`replicate_stderr`]), which holds whatever the correlation. The part
//! of an entry's bar its replicates do not show (a pair with all rays blocked, a quadrature
//! error) is added as independent: `ρ_i √(Σ_j u_ij b_j²)` carried through the non-negative
//! inverse (which adds the bounces' magnitudes: an upper estimate). Without deviations every
//! entry's bar is treated that way, as independent. Entries without an error bar (NaN) count
//! as exact.
//!
//! [`FormFactorMatrix::deviations`]: crate::matrix::FormFactorMatrix::deviations

use super::{Jacobi, RowOperator, RowSplit, SolveParams, Solver, Start, System, Whole};
use crate::matrix::{replicate_stderr, FormFactorMatrix, REPLICATES};

/// Per-patch standard error of `b` propagated from the errors of the matrix `sys.k`.
pub fn uncertainty(sys: &System, b: &[f64]) -> Vec<f64> {
    uncertainty_on(sys, sys.k, b)
}

/// [`uncertainty`] where `sys.k` is an operator whose rows may be split over the processes
/// of a job and `matrix` holds this process's rows of it (with their replicates): each
/// process propagates its rows and gathers the rest, so every process gets the whole error
/// bar, bit-identical to one process. A collective when split.
pub fn uncertainty_on<K: RowOperator + ?Sized>(
    sys: &System<K>,
    matrix: &FormFactorMatrix,
    b: &[f64],
) -> Vec<f64> {
    let whole = Whole::new(sys.n());
    let split: &dyn RowSplit = sys.k.split().unwrap_or(&whole);
    let unshown = |i: usize| -> f64 {
        let (cols, _, errs) = matrix.row(i);
        let var: f64 = match matrix.deviations(i) {
            Some((_, u)) => cols
                .iter()
                .zip(u)
                .map(|(&j, &u)| u as f64 * b[j as usize].powi(2))
                .sum(),
            None => cols
                .iter()
                .zip(errs)
                .filter(|(_, s)| s.is_finite())
                .map(|(&j, &s)| (s as f64 * b[j as usize]).powi(2))
                .sum(),
        };
        sys.rho[i] * var.sqrt()
    };
    let mine: Vec<f64> = split.owned().map(unshown).collect();
    let mut direct = vec![0.0; sys.n()];
    split.all_gather(&mine, &mut direct);
    let independent = carried(sys, &direct);
    match replicated(sys, matrix, split, b) {
        Some(spread) => spread
            .iter()
            .zip(&independent)
            .map(|(s, u)| libm::hypot(*s, *u))
            .collect(),
        None => independent,
    }
}

/// `(I − RF)⁻¹ s` for a non-negative `s` (the independent part's bound).
fn carried<K: RowOperator + ?Sized>(sys: &System<K>, direct: &[f64]) -> Vec<f64> {
    let scale = direct.iter().fold(0.0f64, |a, &v| a.max(v));
    if scale == 0.0 {
        return direct.to_vec();
    }
    let carried = System::new(sys.k, sys.area, sys.rho, direct);
    // The residual to 1e-6 of the largest direct error (`scale = ‖direct‖∞`).
    let params = SolveParams {
        abs_tol: 0.0,
        rel_tol: 1e-6,
        max_iters: MAX_ITERATIONS,
        start: Start::Emission,
    };
    Jacobi
        .solve(&carried, &params, &mut |_| {})
        .map_or(direct.to_vec(), |info| info.b)
}

/// Most Jacobi iterations of a propagation.
const MAX_ITERATIONS: usize = 100_000;

/// The spread of `δb_r = (I − RF)⁻¹ R δF_r b` over the replicates, or `None` if the matrix
/// keeps no deviations (or the iteration does not settle, which a solvable system never
/// does). All 16 replicates at once by Jacobi, `x ← R δF b + R F x`, which runs on rows split
/// over processes (each iteration gathers the 16 values of every row).
fn replicated<K: RowOperator + ?Sized>(
    sys: &System<K>,
    matrix: &FormFactorMatrix,
    split: &dyn RowSplit,
    b: &[f64],
) -> Option<Vec<f64>> {
    let n = sys.n();
    let own = split.owned();
    // Every process must take the same branch: whether each keeps deviations (or has no
    // entries to keep them for), and whether any does.
    let has = matrix.has_deviations();
    let keeps = has || own.clone().all(|i| matrix.row(i).0.is_empty());
    let flag = |b: bool| if b { 1.0 } else { 0.0 };
    let mut flags = vec![0.0; 2 * split.shards().len()];
    split.all_gather(&[flag(keeps), flag(has)], &mut flags);
    let all_keep = flags.chunks_exact(2).all(|f| f[0] == 1.0);
    let any_has = flags.chunks_exact(2).any(|f| f[1] == 1.0);
    if !(all_keep && any_has) {
        return None;
    }
    // The right-hand sides R δF_r b, 16 per patch, this process's rows.
    let rhs_own: Vec<f64> = own
        .clone()
        .flat_map(|i| {
            let mut r = [0.0f64; REPLICATES];
            let (cols, _, _) = matrix.row(i);
            if let Some((devs, _)) = matrix.deviations(i) {
                for (&j, d) in cols.iter().zip(devs) {
                    let bj = b[j as usize];
                    for (r, d) in r.iter_mut().zip(d) {
                        *r += *d as f64 * bj;
                    }
                }
            }
            r.map(|v| v * sys.rho[i])
        })
        .collect();
    let mut rhs = vec![0.0; n * REPLICATES];
    split.all_gather(&rhs_own, &mut rhs);
    let scale = rhs.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut x = rhs.clone();
    if scale > 0.0 {
        let tol = 1e-6 * scale;
        let mut next = vec![0.0; n * REPLICATES];
        let mut settled = false;
        for _ in 0..MAX_ITERATIONS {
            let mine: Vec<f64> = own
                .clone()
                .flat_map(|i| {
                    let (cols, vals, _) = matrix.row(i);
                    let mut acc = [0.0f64; REPLICATES];
                    for (&j, &f) in cols.iter().zip(vals) {
                        let xj = &x[j as usize * REPLICATES..][..REPLICATES];
                        for (a, xj) in acc.iter_mut().zip(xj) {
                            *a += f as f64 * xj;
                        }
                    }
                    let r = &rhs[i * REPLICATES..][..REPLICATES];
                    std::array::from_fn::<f64, REPLICATES, _>(|k| r[k] + sys.rho[i] * acc[k])
                })
                .collect();
            split.all_gather(&mine, &mut next);
            let step = next
                .iter()
                .zip(&x)
                .fold(0.0f64, |a, (n, o)| a.max((n - o).abs()));
            std::mem::swap(&mut x, &mut next);
            if !step.is_finite() {
                return None;
            }
            if step < tol {
                settled = true;
                break;
            }
        }
        if !settled {
            return None;
        }
    }
    Some(
        x.chunks_exact(REPLICATES)
            .map(|xi| replicate_stderr(xi.iter().copied()))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrix::{Entry, FormFactorMatrix};

    #[test]
    fn correlated_perturbations_of_both_rows_add_through_the_bounces() {
        // F01 = F10 = 0.5, both with deviations +d, −d, … in the same replicates, ρ = 0.5,
        // b = (1, 2). With a = ρF = 0.25 and r = ρ d_r (b1, b0) = d_r (1, 0.5):
        // δb0 = (r0 + a r1)/(1 − a²) = 1.2 d_r, δb1 = (r1 + a r0)/(1 − a²) = 0.8 d_r.
        let d = 0.01f32;
        let devs: [f32; 16] = std::array::from_fn(|r| if r % 2 == 0 { d } else { -d });
        let shown = replicate_stderr(devs.map(f64::from)) as f32;
        let entry = |j| {
            (
                Entry {
                    j,
                    value: 0.5,
                    stderr: shown,
                },
                Some(devs),
            )
        };
        let f = FormFactorMatrix::from_replicated_rows(vec![vec![entry(1)], vec![entry(0)]], true);
        let (area, rho, e) = ([1.0, 1.0], [0.5, 0.5], [1.0, 0.0]);
        let s = uncertainty(&System::new(&f, &area, &rho, &e), &[1.0, 2.0]);
        let unit = crate::matrix::T_FACTOR * d as f64 * (16.0f64 / 240.0).sqrt();
        assert!((s[0] - 1.2 * unit).abs() < 1e-4 * unit, "{s:?}");
        assert!((s[1] - 0.8 * unit).abs() < 1e-4 * unit, "{s:?}");
    }

    #[test]
    fn replicates_propagate_exactly_through_the_bounces() {
        // Two patches, F01 = F10 = 0.5 with replicate deviations ±d on F01 only (alternating
        // sign), ρ = 0.5, b = (1, 2). Replicate r perturbs F01 by d_r: δb_r solves
        // (I − RF) δb_r = (ρ d_r b1, 0), so δb0 = ρ d_r b1 / (1 − ρ² F01 F10), and the bar is
        // T · √(Σ δb0² / (16 · 15)) = T · |ρ b1 / (1 − ρ²/4)| · d · √(16 / 240).
        let d = 0.01f32;
        let devs: [f32; 16] = std::array::from_fn(|r| if r % 2 == 0 { d } else { -d });
        let shown = replicate_stderr(devs.map(f64::from));
        let f = FormFactorMatrix::from_replicated_rows(
            vec![
                vec![(
                    Entry {
                        j: 1,
                        value: 0.5,
                        stderr: shown as f32,
                    },
                    Some(devs),
                )],
                vec![(
                    Entry {
                        j: 0,
                        value: 0.5,
                        stderr: 0.0,
                    },
                    None,
                )],
            ],
            true,
        );
        let (area, rho, e) = ([1.0, 1.0], [0.5, 0.5], [1.0, 0.0]);
        let sys = System::new(&f, &area, &rho, &e);
        let s = uncertainty(&sys, &[1.0, 2.0]);
        let gain = 0.5 * 2.0 / (1.0 - 0.25 * 0.25);
        let expect0 = crate::matrix::T_FACTOR * gain * d as f64 * (16.0f64 / 240.0).sqrt();
        assert!(
            (s[0] - expect0).abs() < 1e-4 * expect0,
            "{} vs {expect0}",
            s[0]
        );
        // Patch 1 sees patch 0's error through F10 = 0.5, ρ = 0.5: a quarter of it.
        assert!((s[1] - 0.25 * s[0]).abs() < 1e-4 * s[0], "{s:?}");
    }

    #[test]
    fn two_patches_by_hand() {
        // F01 = 0.2 ± 0.01, F10 = 0.2 exact, ρ = 0.5: the direct part is s0 = ρ σ01 b1,
        // s1 = 0, and carrying it through (I − RF)⁻¹ gives σ0 = s0 / (1 − ρ² F01 F10).
        let f = FormFactorMatrix::from_rows(vec![
            vec![Entry {
                j: 1,
                value: 0.2,
                stderr: 0.01,
            }],
            vec![Entry {
                j: 0,
                value: 0.2,
                stderr: 0.0,
            }],
        ]);
        let (area, rho, e) = ([1.0, 1.0], [0.5, 0.5], [1.0, 0.0]);
        let sys = System::new(&f, &area, &rho, &e);
        let b = [1.0, 2.0];
        let s = uncertainty(&sys, &b);
        let s0 = 0.5 * 0.01f32 as f64 * 2.0;
        let expect0 = s0 / (1.0 - 0.25 * 0.2f32 as f64 * 0.2f32 as f64);
        assert!(
            (s[0] - expect0).abs() < 1e-5 * expect0,
            "{} vs {expect0}",
            s[0]
        );
        assert!((s[1] - 0.5 * 0.2f32 as f64 * s[0]).abs() < 1e-5 * s[0]);
    }
}
