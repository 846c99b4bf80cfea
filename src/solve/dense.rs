//! A direct dense solve of `(I − RK) b = e`, the reference answer for tests and small scenes.

use super::{Operator, System};

/// Solves `(I − RK) b = e` by LU factorisation with partial pivoting, in f64.
///
/// Works on any operator: `K` is assembled column by column as `K e_j` (n products), so the
/// reference does not depend on how the operator stores itself. O(n³) time (plus the n
/// products) and O(n²) memory: for tests and scenes of at most a few thousand patches.
/// Never panics on a singular matrix (impossible for `ρ < 1` and rows of F summing to at most
/// 1); the result then contains non-finite values.
///
/// # Panics
/// On a dimension mismatch in `sys`.
#[track_caller]
pub fn dense_solve<K: Operator + ?Sized>(sys: &System<'_, K>) -> Vec<f64> {
    sys.assert_dimensions();
    let n = sys.n();
    let mut a = assemble(sys);
    let mut x = sys.e.to_vec();
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&p, &q| a[p * n + col].abs().total_cmp(&a[q * n + col].abs()))
            .unwrap_or(col);
        if pivot != col {
            swap_rows(&mut a, n, pivot, col);
            x.swap(pivot, col);
        }
        eliminate_below(&mut a, &mut x, n, col);
    }
    back_substitute(&a, &mut x, n);
    x
}

/// `I − RK` as a row-major dense matrix, column `j` from `K e_j`.
fn assemble<K: Operator + ?Sized>(sys: &System<'_, K>) -> Vec<f64> {
    let n = sys.n();
    let mut a = vec![0.0; n * n];
    let (mut unit, mut column) = (vec![0.0; n], vec![0.0; n]);
    for j in 0..n {
        unit[j] = 1.0;
        sys.k.apply(&unit, &mut column);
        unit[j] = 0.0;
        for (i, &k_ij) in column.iter().enumerate() {
            a[i * n + j] = -sys.rho[i] * k_ij;
        }
        a[j * n + j] += 1.0;
    }
    a
}

fn swap_rows(a: &mut [f64], n: usize, p: usize, q: usize) {
    for k in 0..n {
        a.swap(p * n + k, q * n + k);
    }
}

/// Subtracts multiples of row `col` from the rows below it (and the same from `x`).
fn eliminate_below(a: &mut [f64], x: &mut [f64], n: usize, col: usize) {
    let diag = a[col * n + col];
    for row in col + 1..n {
        let factor = a[row * n + col] / diag;
        if factor == 0.0 {
            continue;
        }
        for k in col..n {
            a[row * n + k] -= factor * a[col * n + k];
        }
        x[row] -= factor * x[col];
    }
}

/// Solves the upper-triangular system in place.
fn back_substitute(a: &[f64], x: &mut [f64], n: usize) {
    for i in (0..n).rev() {
        let sum: f64 = (i + 1..n).map(|k| a[i * n + k] * x[k]).sum();
        x[i] = (x[i] - sum) / a[i * n + i];
    }
}
