//! The error of one run against the reference, built on [`crate::tools::compare`].
//!
//! Errors of F are per entry over the entries nonzero in either matrix: max `|ΔF|`, RMS, and
//! area-weighted `Σ A_i |ΔF_ij| / Σ A_i`. Errors of B: both matrices are solved with
//! Gauss–Seidel and compared per patch and channel: the largest relative error and the
//! area-weighted relative error `Σ A_i |ΔB_i| / Σ A_i B_i`. "Reported vs true": the RMS of
//! the run's own error bars against the RMS of its true errors, over the same entries.

use serde::Serialize;

use super::ReportError;
use crate::formfactor::FormFactorMatrix;
use crate::scene::Scene;
use crate::solve::{solve_rgb, GaussSeidel, SolveError, SolveParams, Start};
use crate::tools::compare::{entry_errors, entry_pairs, radiosity_errors};

/// What a run is measured against: the reference matrix's patches and solution.
pub struct Truth<'a> {
    pub reference: &'a FormFactorMatrix,
    pub area: Vec<f64>,
    pub rho: Vec<[f64; 3]>,
    pub e: Vec<[f64; 3]>,
    /// Gauss–Seidel radiosity with the reference matrix.
    pub b: Vec<[f64; 3]>,
}

/// The error metrics of one run (NaN where a value does not exist).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct RunErrors {
    pub f_max: f64,
    pub f_rms: f64,
    pub f_area_weighted: f64,
    /// Largest `|ΔB| / B_ref` over patches and channels with `B_ref > 0`.
    pub b_max_rel: f64,
    /// `Σ A_i |ΔB_i| / Σ A_i B_ref,i` over channels.
    pub b_area_weighted_rel: f64,
    /// RMS of the run's error bars (NaN if it gives none).
    pub stderr_rms: f64,
    /// RMS of the true errors over the same entries as `stderr_rms`.
    pub error_rms: f64,
}

impl<'a> Truth<'a> {
    /// Solves the reference system once.
    ///
    /// # Errors
    /// The reference system does not converge.
    pub fn new(scene: &Scene, reference: &'a FormFactorMatrix) -> Result<Truth<'a>, ReportError> {
        let area = scene.areas();
        let rho = scene.reflectances();
        let e = scene.emitted_radiosity();
        let mut t = Truth {
            reference,
            area,
            rho,
            e,
            b: Vec::new(),
        };
        t.b = t.solve(reference)?;
        Ok(t)
    }

    /// Gauss–Seidel radiosity of `f`, to a true residual of 1e-10 of each channel's largest
    /// emitted radiosity.
    ///
    /// # Errors
    /// The solve does not converge (e.g. rows of a noisy F summing above 1).
    pub fn solve(&self, f: &FormFactorMatrix) -> Result<Vec<[f64; 3]>, SolveError> {
        let params = self.params(1e-10);
        Ok(solve_rgb(
            f,
            &self.area,
            &self.rho,
            &self.e,
            &GaussSeidel,
            &params,
            &mut |_, _| {},
        )?
        .b)
    }

    /// Solver settings with the shared stopping rule at relative tolerance `rel`: every
    /// solver stops at a true residual of at most `rel` × the channel's largest emitted
    /// radiosity.
    pub fn params(&self, rel: f64) -> SolveParams {
        SolveParams {
            abs_tol: 0.0,
            rel_tol: rel,
            max_iters: 100_000,
            start: Start::Emission,
        }
    }

    /// The errors of the matrix `f` (`b`: its solution, if it converged).
    pub fn measure(&self, f: &FormFactorMatrix) -> RunErrors {
        let pairs = entry_pairs(self.reference, f);
        let fe = entry_errors(&pairs, &self.area, 3.0);
        let (mut s2, mut e2, mut n) = (0.0, 0.0, 0usize);
        for p in &pairs {
            if p.stderr_test.is_finite() {
                s2 += p.stderr_test * p.stderr_test;
                e2 += p.difference() * p.difference();
                n += 1;
            }
        }
        let (stderr_rms, error_rms) = if n > 0 {
            ((s2 / n as f64).sqrt(), (e2 / n as f64).sqrt())
        } else {
            (f64::NAN, f64::NAN)
        };
        let (b_max_rel, b_area_weighted_rel) = match self.solve(f) {
            Ok(b) => {
                let r = radiosity_errors(&self.b, &b, &self.area);
                (r.max_rel, r.area_weighted_rel)
            }
            Err(_) => (f64::NAN, f64::NAN),
        };
        RunErrors {
            f_max: fe.max_abs,
            f_rms: fe.rms_abs,
            f_area_weighted: fe.area_weighted_abs,
            b_max_rel,
            b_area_weighted_rel,
            stderr_rms,
            error_rms,
        }
    }
}
