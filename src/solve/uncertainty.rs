//! Propagated uncertainty of the solved radiosity, from the form factors' standard errors.
//!
//! To first order, an error `δF` in the form factors moves the solution by
//! `δb = (I − RF)⁻¹ R δF b`. With independent entries, the direct part has standard deviation
//! `s_i = ρ_i √(Σ_j σ_ij² b_j²)`; carrying it through the (non-negative) inverse by solving
//! `(I − RF) σ_b = s` gives a per-patch bound that counts every bounce of the perturbation but
//! adds their magnitudes (an upper estimate, not a correlation-exact variance). Entries
//! without an error bar (NaN) count as exact.

use super::{GaussSeidel, SolveParams, Solver, Start, System};

/// Per-patch standard error of `b` propagated from the standard errors stored in `sys.f`.
pub fn uncertainty(sys: &System, b: &[f64]) -> Vec<f64> {
    let n = sys.n();
    let direct: Vec<f64> = (0..n)
        .map(|i| {
            let (cols, _, errs) = sys.f.row(i);
            let var: f64 = cols
                .iter()
                .zip(errs)
                .filter(|(_, s)| s.is_finite())
                .map(|(&j, &s)| (s as f64 * b[j as usize]).powi(2))
                .sum();
            sys.rho[i] * var.sqrt()
        })
        .collect();
    let scale = direct.iter().fold(0.0f64, |a, &v| a.max(v));
    if scale == 0.0 {
        return direct;
    }
    let carried = System::new(sys.f, sys.area, sys.rho, &direct);
    let params = SolveParams {
        tol: 1e-6 * scale,
        max_iters: 100_000,
        start: Start::Emission,
    };
    GaussSeidel
        .solve(&carried, &params, &mut |_| {})
        .map_or(direct.clone(), |info| info.b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formfactor::{Entry, FormFactorMatrix};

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
