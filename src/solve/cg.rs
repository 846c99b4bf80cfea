//! Conjugate gradients on the symmetrised radiosity system, with iterative refinement.
//!
//! Row `i` of `(I − RF) b = e` times `A_i/ρ_i` gives `(diag(A/ρ) − G) b = A e/ρ` with
//! `G_ij = A_i F_ij`, symmetric exactly when F is reciprocal (here `F` is the system's
//! operator `K`, read by rows through [`RowOperator`]). Monte Carlo form factors are not
//! exactly reciprocal, so G is symmetrised explicitly, `G_ij = (A_i F_ij + A_j F_ji)/2`; the
//! matrix `M = diag(A/ρ) − G` is then symmetric, and positive definite for `0 < ρ < 1` when
//! rows of F sum to at most 1 (it is diagonally dominant). Patches with `ρ = 0` are eliminated
//! (`b_i = e_i`).
//!
//! The symmetrised system's solution differs from the original's by O(reciprocity error), so
//! CG never solves for `b` directly. It solves for corrections, iterative refinement style:
//! `r = e − (I − RF) b` with the ORIGINAL F, `M δ = (A/ρ) r`, `b += δ`, repeated. Each outer step
//! shrinks the error by about the relative asymmetry of `A F`, so this converges to the
//! original system's solution unless F is far from reciprocal, in which case the solve returns
//! [`SolveError::Stagnated`] with the residual it reached. With an exactly reciprocal F one
//! inner CG run does the whole solve.

use std::ops::Range;

use super::csr::{merge_half_sum, Csr};
use super::monitor::Monitor;
use super::split::{compact_shards, RowSplit, Whole};
use super::{
    initial_guess, max_abs, norm_inf, residual_vector, true_residual, validate, IterationRecord,
    RowOperator, SolveError, SolveInfo, SolveParams, Solver, System,
};

/// Jacobi-preconditioned CG with iterative refinement; stops after the first iteration whose
/// TRUE residual of the original system `‖e − (I − RF) b‖∞` is at most the threshold (0
/// iterations if the start meets it).
///
/// Each iteration costs one product with `M` and one with F (for the true residual). An outer
/// refinement step whose residual is not below 0.9 times the previous one ends the solve with
/// [`SolveError::Stagnated`]; a non-positive curvature `pᵀMp ≤ 0` ends it with
/// [`SolveError::NotPositiveDefinite`]. Needs positive areas.
#[derive(Clone, Copy, Debug, Default)]
pub struct Cg;

const NAME: &str = "cg";

impl<K: RowOperator + ?Sized> Solver<K> for Cg {
    fn name(&self) -> &'static str {
        NAME
    }

    fn solve(
        &self,
        sys: &System<'_, K>,
        params: &SolveParams,
        progress: &mut dyn FnMut(&IterationRecord),
    ) -> Result<SolveInfo, SolveError> {
        let tol = validate(sys, params, true)?;
        let mon = Monitor::new(NAME, progress);
        let mut run = Run {
            op: SymOperator::new(sys),
            sys,
            max_iters: params.max_iters,
            tol,
            mon,
            iterations: 0,
        };
        let mut b = initial_guess(sys, params.start);
        let mut r = residual_vector(sys, &b);
        let mut res = norm_inf(&r);
        let mut previous = f64::INFINITY;
        loop {
            if res <= tol {
                break;
            }
            if !res.is_finite() {
                return Err(run.mon.diverged(run.iterations));
            }
            if res >= 0.9 * previous {
                let stagnated = SolveError::Stagnated {
                    solver: NAME,
                    iterations: run.iterations,
                    residual: res,
                };
                return fall_back(sys, params, run, stagnated);
            }
            previous = res;
            run.correct(&mut b, &r, res)?;
            r = residual_vector(sys, &b);
            res = norm_inf(&r);
        }
        let iterations = run.iterations;
        Ok(run.mon.finish(b, iterations, res))
    }
}

/// After refinement stagnated (`stagnated`): Gauss–Seidel on the original system, which
/// needs no symmetry, within the iterations left, its history appended to CG's. The
/// solution's [`SolveInfo::note`] says so. Split rows (MPI) cannot sweep: the stagnation
/// stays an error there.
///
/// Why refinement stagnates: each step shrinks the error by the spectral radius of
/// `I − M⁻¹ M₀` (`M₀ = diag(A/ρ) − A F`, `M` its symmetrised part), which is small only
/// when `A F` is nearly symmetric. A noisy, non-reciprocal F (area sampling of large patches
/// that share edges, where its variance diverges, with rows summing far above 1) pushes it
/// to 1 or past: the symmetrised system no longer describes the original, while Gauss–Seidel
/// still converges on the original (its sweep uses F as it is).
fn fall_back<K: RowOperator + ?Sized>(
    sys: &System<'_, K>,
    params: &SolveParams,
    run: Run<'_, '_, K>,
    stagnated: SolveError,
) -> Result<SolveInfo, SolveError> {
    if sys.k.split().is_some() {
        return Err(stagnated);
    }
    let Run {
        mut mon,
        iterations,
        ..
    } = run;
    let left = SolveParams {
        max_iters: params.max_iters.saturating_sub(iterations).max(1),
        ..*params
    };
    let gs = super::gauss_seidel::GaussSeidel.solve(sys, &left, &mut |r| {
        mon.record(iterations + r.iteration, r.step, r.residual)
    })?;
    let total = iterations + gs.iterations;
    let mut info = mon.finish(gs.b, total, gs.residual);
    info.note = Some(format!(
        "{stagnated} (the symmetrised matrix is far from the non-reciprocal F); solved by gauss-seidel in {} more iterations",
        gs.iterations
    ));
    Ok(info)
}

/// `M = diag(A/ρ) − G` on the patches with `ρ > 0`, in compact numbering.
///
/// When the operator's rows are split over processes, this process stores the rows of `G`
/// of its own unknowns (`own`) and gathers the rest of every product `M x` from the others;
/// the vectors are whole on every process.
struct SymOperator<'s> {
    /// Patch of each unknown.
    free: Vec<usize>,
    /// `A_i/ρ_i` of each unknown.
    d: Vec<f64>,
    /// Symmetrised `A_i F_ij` between unknowns: the rows of `own`, columns of all.
    g: Csr,
    /// The unknowns whose rows of `G` this process holds.
    own: Range<usize>,
    /// Inverse diagonal of M (the preconditioner).
    inv_diag: Vec<f64>,
    split: Splitting<'s>,
}

/// The split of the operator's rows, or the whole (an owned [`Whole`] for one process).
enum Splitting<'s> {
    Whole(Whole),
    Split(&'s dyn RowSplit),
}

impl Splitting<'_> {
    fn get(&self) -> &dyn RowSplit {
        match self {
            Splitting::Whole(w) => w,
            Splitting::Split(s) => *s,
        }
    }
}

impl<'s> SymOperator<'s> {
    fn new<K: RowOperator + ?Sized>(sys: &System<'s, K>) -> SymOperator<'s> {
        let split = match sys.k.split() {
            Some(s) => Splitting::Split(s),
            None => Splitting::Whole(Whole::new(sys.n())),
        };
        let is_free: Vec<bool> = sys.rho.iter().map(|&r| r > 0.0).collect();
        let free: Vec<usize> = (0..sys.n()).filter(|&i| is_free[i]).collect();
        let shards = compact_shards(split.get().shards(), &is_free);
        let own = shards[split.get().rank()].clone();
        let mut pos = vec![u32::MAX; sys.n()];
        for (p, &i) in free.iter().enumerate() {
            pos[i] = p as u32;
        }
        let mut weighted = Csr::with_capacity(sys.k.nnz());
        for &i in &free[own.clone()] {
            for (j, value) in sys.k.row_entries(i) {
                let p = pos[j as usize];
                if p != u32::MAX {
                    weighted.push(p, sys.area[i] * value);
                }
            }
            weighted.end_row();
        }
        let g = match split.get().is_split() {
            false => weighted.symmetric_part(),
            true => symmetric_rows(&weighted, &own, &shards, split.get()),
        };
        let d: Vec<f64> = free.iter().map(|&i| sys.area[i] / sys.rho[i]).collect();
        let own_inv_diag: Vec<f64> = own
            .clone()
            .enumerate()
            .map(|(r, p)| 1.0 / (d[p] - g.entry(r, p)))
            .collect();
        let mut inv_diag = vec![0.0; free.len()];
        split.get().all_gather(&own_inv_diag, &mut inv_diag);
        SymOperator {
            free,
            d,
            g,
            own,
            inv_diag,
            split,
        }
    }

    fn len(&self) -> usize {
        self.free.len()
    }

    /// `y = M x`: this process's rows, then the others' gathered.
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        let mine: Vec<f64> = self
            .own
            .clone()
            .enumerate()
            .map(|(r, p)| {
                let (c, v) = self.g.row(r);
                let gx: f64 = c.iter().zip(v).map(|(&j, &a)| a * x[j as usize]).sum();
                self.d[p] * x[p] - gx
            })
            .collect();
        self.split.get().all_gather(&mine, y);
    }
}

/// The rows `own` of `(W + Wᵀ)/2` where this process holds the rows `own` of `W` (`weighted`,
/// row `r` is unknown `own.start + r`) and the others hold theirs (`shards`, in compact
/// numbering): each entry `W_pq` is sent to the owner of row `q` as `(q, p)`, and each row is
/// merged with the column received, exactly as [`Csr::symmetric_part`] does in one process.
fn symmetric_rows(
    weighted: &Csr,
    own: &Range<usize>,
    shards: &[Range<usize>],
    split: &dyn RowSplit,
) -> Csr {
    let owner = |q: usize| shards.partition_point(|s| s.end <= q);
    let mut outgoing = vec![Vec::new(); shards.len()];
    for r in 0..weighted.rows() {
        let p = (own.start + r) as u64;
        let (c, v) = weighted.row(r);
        for (&q, &w) in c.iter().zip(v) {
            outgoing[owner(q as usize)].extend([(u64::from(q) << 32) | p, w.to_bits()]);
        }
    }
    // From process 0 up, and each process's rows in order: every column arrives sorted.
    let incoming = split.all_to_all(&outgoing);
    let column = |w: &[u64]| (w[0] >> 32) as usize - own.start;
    let mut count = vec![0usize; own.len() + 1];
    for words in &incoming {
        for w in words.chunks_exact(2) {
            count[column(w) + 1] += 1;
        }
    }
    for k in 0..own.len() {
        count[k + 1] += count[k];
    }
    let start = count.clone();
    let total = count[own.len()];
    let (mut cols, mut vals) = (vec![0u32; total], vec![0.0f64; total]);
    for words in &incoming {
        for w in words.chunks_exact(2) {
            let slot = &mut count[column(w)];
            cols[*slot] = (w[0] & u64::from(u32::MAX)) as u32;
            vals[*slot] = f64::from_bits(w[1]);
            *slot += 1;
        }
    }
    let mut out = Csr::with_capacity(weighted.rows() + total);
    for r in 0..own.len() {
        let (a, b) = (start[r], start[r + 1]);
        merge_half_sum(weighted.row(r), (&cols[a..b], &vals[a..b]), &mut out);
        out.end_row();
    }
    out
}

/// State of one CG solve across refinement steps.
struct Run<'s, 'p, K: ?Sized> {
    op: SymOperator<'s>,
    sys: &'s System<'s, K>,
    max_iters: usize,
    /// The stopping threshold on the true residual.
    tol: f64,
    mon: Monitor<'p>,
    iterations: usize,
}

impl<K: RowOperator + ?Sized> Run<'_, '_, K> {
    /// One refinement step: solves `M δ = (A/ρ) r` by PCG and applies `b += δ`.
    ///
    /// Stops when the true residual of `b + δ` is at most the threshold, or when CG's own residual (mapped
    /// back to the original scale) falls below a tenth of the true one (the asymmetry of F then
    /// dominates and a new refinement step is needed), or at the iteration limit (an error).
    fn correct(&mut self, b: &mut [f64], r: &[f64], residual: f64) -> Result<(), SolveError> {
        let (sys, op) = (self.sys, &self.op);
        let mut pcg = Pcg::new(op, r);
        let mut candidate = b.to_vec();
        let (mut true_res, mut step) = (residual, f64::NAN);
        while pcg.rz != 0.0 {
            if self.iterations >= self.max_iters {
                return Err(self.mon.no_convergence(self.iterations, true_res, step));
            }
            step = pcg
                .step(op)
                .map_err(|curvature| SolveError::NotPositiveDefinite {
                    solver: NAME,
                    iterations: self.iterations,
                    curvature,
                })?;
            self.iterations += 1;
            for (k, &i) in op.free.iter().enumerate() {
                candidate[i] = b[i] + pcg.x[k];
            }
            true_res = true_residual(sys, &candidate);
            self.mon.record(self.iterations, step, true_res);
            let own = pcg.own_residual(op, sys);
            if true_res.is_nan() || true_res <= self.tol || own < 0.1 * true_res {
                break;
            }
            pcg.next_direction(op);
        }
        b.copy_from_slice(&candidate);
        Ok(())
    }
}

/// Jacobi-preconditioned CG vectors for `M x = (A/ρ) r`, from `x = 0`.
struct Pcg {
    x: Vec<f64>,
    /// CG's (recursively updated) residual of the scaled system.
    rr: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    rz: f64,
}

impl Pcg {
    fn new(op: &SymOperator, r: &[f64]) -> Pcg {
        let rr: Vec<f64> = op.free.iter().zip(&op.d).map(|(&i, &d)| r[i] * d).collect();
        let z: Vec<f64> = rr.iter().zip(&op.inv_diag).map(|(a, w)| a * w).collect();
        Pcg {
            x: vec![0.0; op.len()],
            rz: dot(&rr, &z),
            p: z.clone(),
            q: vec![0.0; op.len()],
            rr,
            z,
        }
    }

    /// Moves `x` along `p`; returns `‖Δx‖∞`, or the curvature `pᵀMp` if it is not positive.
    fn step(&mut self, op: &SymOperator) -> Result<f64, f64> {
        op.apply(&self.p, &mut self.q);
        let curvature = dot(&self.p, &self.q);
        if curvature.is_nan() || curvature <= 0.0 {
            return Err(curvature);
        }
        let alpha = self.rz / curvature;
        axpy(alpha, &self.p, &mut self.x);
        axpy(-alpha, &self.q, &mut self.rr);
        Ok(self.p.iter().fold(0.0, |s, &v| max_abs(s, alpha * v)))
    }

    /// CG's own residual mapped back to the original system's scale, `‖(ρ/A) rr‖∞`.
    fn own_residual<K: ?Sized>(&self, op: &SymOperator, sys: &System<'_, K>) -> f64 {
        op.free
            .iter()
            .zip(&self.rr)
            .fold(0.0, |s, (&i, &v)| max_abs(s, v * sys.rho[i] / sys.area[i]))
    }

    /// The next search direction `p = z + β p`.
    fn next_direction(&mut self, op: &SymOperator) {
        for ((zi, &ri), &w) in self.z.iter_mut().zip(&self.rr).zip(&op.inv_diag) {
            *zi = ri * w;
        }
        let rz_new = dot(&self.rr, &self.z);
        let beta = rz_new / self.rz;
        self.rz = rz_new;
        for (pi, &zi) in self.p.iter_mut().zip(&self.z) {
            *pi = zi + beta * *pi;
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `y += a x`.
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    y.iter_mut().zip(x).for_each(|(yi, xi)| *yi += a * xi);
}
