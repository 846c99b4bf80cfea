//! Hottel's exchange factors ("script-F", total interchange areas over area) for grey diffuse
//! surfaces, from the radiosity solve with reflectance `ρ = 1 − ε`.
//!
//! With unit black-body emissive power on surface `i` only, the radiosity is
//! `J = (I − RF)⁻¹ ε_i e_i`, the irradiation of `j` is `(F J)_j`, and `j` absorbs
//! `A_j ε_j (F J)_j`: that is the total interchange area `S_iS_j = A_i 𝓕_ij`, so
//! `𝓕_ij = A_j ε_j (F J⁽ⁱ⁾)_j / A_i`. It is what View3D writes with `emit=1`. In a closed
//! enclosure every emitted watt is absorbed somewhere: `Σ_j 𝓕_ij = ε_i` (the fraction of `i`'s
//! emission absorbed by `j`, `𝓕_ij / ε_i`, sums to 1), and `A_i 𝓕_ij = A_j 𝓕_ji` when
//! `F` is reciprocal. One Gauss–Seidel solve per surface: for up to a few thousand surfaces.

use crate::matrix::surfaces::{SurfaceEntry, SurfaceMatrix};
use crate::matrix::{Entry, FormFactorMatrix};

use super::{GaussSeidel, SolveError, SolveParams, Solver, Start, System};

/// Absolute tolerance of each solve on its true residual (unit emissive power).
pub const EXCHANGE_TOLERANCE: f64 = 1e-13;

/// The exchange factors `𝓕_ij` of the surfaces of `m` with emissivities `emissivity`. The
/// results carry no error bar (`stderr` is NaN).
///
/// # Errors
/// A solve that does not converge, or an emissivity outside (0, 1].
pub fn exchange_factors(
    m: &SurfaceMatrix,
    emissivity: &[f64],
) -> Result<SurfaceMatrix, SolveError> {
    let n = m.n();
    if let Some((index, &value)) = emissivity
        .iter()
        .enumerate()
        .find(|(_, e)| !(**e > 0.0 && **e <= 1.0))
    {
        return Err(SolveError::InvalidInput {
            what: "emissivity",
            index,
            value,
        });
    }
    let f = FormFactorMatrix::from_rows(
        m.rows
            .iter()
            .map(|row| {
                row.iter()
                    .map(|e| Entry {
                        j: e.j,
                        value: e.value as f32,
                        stderr: e.stderr as f32,
                    })
                    .collect()
            })
            .collect(),
    );
    let rho: Vec<f64> = emissivity.iter().map(|e| 1.0 - e).collect();
    let params = SolveParams {
        abs_tol: EXCHANGE_TOLERANCE,
        rel_tol: 0.0,
        max_iters: 100_000,
        start: Start::Zero,
    };
    let mut columns: Vec<Vec<f64>> = Vec::with_capacity(n);
    let mut e = vec![0.0; n];
    let mut irradiation = vec![0.0; n];
    for i in 0..n {
        e.iter_mut().for_each(|x| *x = 0.0);
        e[i] = emissivity[i];
        let sys = System::new(&f, &m.areas, &rho, &e);
        let solved = GaussSeidel.solve(&sys, &params, &mut |_| {})?;
        f.mul_vec(&solved.b, &mut irradiation);
        columns.push(
            (0..n)
                .map(|j| m.areas[j] * emissivity[j] * irradiation[j] / m.areas[i])
                .collect(),
        );
    }
    let rows = columns
        .into_iter()
        .map(|row| {
            row.into_iter()
                .enumerate()
                .filter(|(_, v)| *v != 0.0)
                .map(|(j, value)| SurfaceEntry {
                    j: j as u32,
                    value,
                    stderr: f64::NAN,
                })
                .collect()
        })
        .collect();
    Ok(SurfaceMatrix {
        areas: m.areas.clone(),
        rows,
    })
}
