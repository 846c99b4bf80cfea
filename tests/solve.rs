//! Solver tests against independent answers: closed forms, a dense LU solve, hand algebra.

use radiosity::formfactor::{Entry, FormFactorMatrix};
use radiosity::solve::{
    bounce_terms, dense_solve, row_sum_violations, solve_rgb, true_residual, truncated,
    ChannelSolve, IterationRecord, Jacobi, Operator, SolveError, SolveInfo, SolveParams, Solver,
    SolverKind, Start, System,
};

/// A tiny deterministic generator (Knuth's MMIX LCG).
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A matrix from a dense rule, zeros left out, every entry exact (stderr 0).
fn matrix(n: usize, f: impl Fn(usize, usize) -> f64) -> FormFactorMatrix {
    let rows = (0..n)
        .map(|i| {
            (0..n)
                .filter(|&j| f(i, j) != 0.0)
                .map(|j| Entry {
                    j: j as u32,
                    value: f(i, j) as f32,
                    stderr: 0.0,
                })
                .collect()
        })
        .collect();
    FormFactorMatrix::from_rows(rows)
}

/// A sphere-like enclosure: `F_ij = A_j / A_total` (patches see themselves), exactly
/// row-stochastic and reciprocal in f32 because the areas are integers summing to 2048.
fn furnace() -> (FormFactorMatrix, Vec<f64>) {
    let mut rng = Lcg(7);
    let mut area: Vec<f64> = (0..31)
        .map(|_| (1.0 + 64.0 * rng.uniform()).floor())
        .collect();
    area.push(2048.0 - area.iter().sum::<f64>());
    let f = matrix(area.len(), |_, j| area[j] / 2048.0);
    (f, area)
}

struct Scene {
    f: FormFactorMatrix,
    area: Vec<f64>,
    rho: Vec<f64>,
    e: Vec<f64>,
}

impl Scene {
    fn sys(&self) -> System<'_> {
        System::new(&self.f, &self.area, &self.rho, &self.e)
    }
}

/// Random areas, a random reciprocal F from a symmetric `G = A F` scaled so rows sum to at
/// most 0.95, `ρ ∈ [0, 0.9]` with some black patches, and sparse emission.
fn random_scene(n: usize, seed: u64) -> Scene {
    let mut rng = Lcg(seed);
    let area: Vec<f64> = (0..n).map(|_| 0.5 + 2.5 * rng.uniform()).collect();
    let mut g = vec![0.0; n * n];
    for i in 0..n {
        for j in i + 1..n {
            if rng.uniform() < 0.6 {
                let v = rng.uniform() * area[i] * area[j];
                g[i * n + j] = v;
                g[j * n + i] = v;
            }
        }
    }
    let max_row = (0..n)
        .map(|i| g[i * n..(i + 1) * n].iter().sum::<f64>() / area[i])
        .fold(0.0, f64::max);
    let scale = 0.95 / max_row;
    let f = matrix(n, |i, j| scale * g[i * n + j] / area[i]);
    let rho = (0..n)
        .map(|i| if i % 5 == 0 { 0.0 } else { 0.9 * rng.uniform() })
        .collect();
    let e = (0..n)
        .map(|i| if i % 3 == 0 { 5.0 * rng.uniform() } else { 0.0 })
        .collect();
    Scene { f, area, rho, e }
}

/// `max |a − b| / max |b|`.
fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    diff / scale
}

fn solve(kind: SolverKind, sys: &System, params: &SolveParams) -> SolveInfo {
    match kind.solver().solve(sys, params, &mut |_| {}) {
        Ok(info) => info,
        Err(err) => panic!("{kind}: {err}"),
    }
}

/// Absolute tolerance `tol` on the true residual.
fn params(tol: f64, max_iters: usize) -> SolveParams {
    SolveParams {
        abs_tol: tol,
        rel_tol: 0.0,
        max_iters,
        ..SolveParams::default()
    }
}

#[test]
fn furnace_every_solver_reaches_e_over_one_minus_rho() {
    let (f, area) = furnace();
    let n = area.len();
    let p = params(1e-11, 100_000);
    for kind in SolverKind::ALL {
        let mut iterations = Vec::new();
        for rho in [0.5, 0.99] {
            let (rho_v, e) = (vec![rho; n], vec![1.0; n]);
            let sys = System::new(&f, &area, &rho_v, &e);
            let info = solve(kind, &sys, &p);
            let exact = vec![1.0 / (1.0 - rho); n];
            let err = rel_diff(&info.b, &exact);
            assert!(err < 1e-8, "{kind} at ρ = {rho}: relative error {err:e}");
            iterations.push(info.iterations);
        }
        if kind == SolverKind::Jacobi {
            // F is rank one and e uniform, so b^k = Σ_{m≤k} ρ^m and its true residual is
            // ρ^{k+1} exactly: the first k with ρ^{k+1} ≤ 1e-11.
            for (rho, &got) in [0.5f64, 0.99].iter().zip(&iterations) {
                let expected = (1e-11f64.ln() / rho.ln()).ceil() as usize - 1;
                assert!(
                    got.abs_diff(expected) <= 1,
                    "ρ = {rho}: {got} vs {expected}"
                );
            }
        }
        if kind == SolverKind::Cg {
            assert!(iterations[1] >= iterations[0], "{kind}: {iterations:?}");
        } else {
            assert!(iterations[1] > 10 * iterations[0], "{kind}: {iterations:?}");
        }
    }
}

/// `max_i |e_i − b_i + ρ_i Σ_j F_ij b_j|`, summed here from the matrix's entries, not by the
/// solvers' code.
fn residual_by_hand(f: &FormFactorMatrix, rho: &[f64], e: &[f64], b: &[f64]) -> f64 {
    (0..b.len())
        .map(|i| {
            let gathered: f64 = (0..b.len()).map(|j| f.get(i, j) as f64 * b[j]).sum();
            (e[i] - b[i] + rho[i] * gathered).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn every_solver_stops_at_the_first_true_residual_within_the_same_tolerances() {
    let (f, area) = furnace();
    let n = area.len();
    let random = random_scene(30, 13);
    let mut cases = Vec::new();
    for rho in [0.5, 0.99] {
        // The furnace: rows of F sum to 1, so B = E / (1 − ρ) exactly.
        cases.push((
            format!("furnace ρ = {rho}"),
            f.clone(),
            area.clone(),
            vec![rho; n],
            vec![1.0; n],
        ));
    }
    cases.push(("random".into(), random.f, random.area, random.rho, random.e));
    // The relative tolerance deciding, then the absolute one.
    for (abs_tol, rel_tol) in [(0.0, 1e-9), (1e-7, 1e-12)] {
        for (name, f, area, rho, e) in &cases {
            let sys = System::new(f, area, rho, e);
            let e_max = e.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let threshold = f64::max(abs_tol, rel_tol * e_max);
            let p = SolveParams {
                abs_tol,
                rel_tol,
                ..params(0.0, 100_000)
            };
            assert_eq!(p.threshold(e), threshold);
            let reference = dense_solve(&sys);
            // ‖(I − RF)⁻¹‖∞ ≤ 1 / (1 − max ρ), rows of F summing to at most 1.
            let amplification = 1.0 / (1.0 - rho.iter().fold(0.0f64, |m, &r| m.max(r)));
            for kind in SolverKind::ALL {
                let info = solve(kind, &sys, &p);
                let b_max = info.b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let by_hand = residual_by_hand(f, rho, e, &info.b);
                // The same sums in another order: a few roundings of ‖b‖∞.
                assert!(
                    (info.residual - by_hand).abs() <= 4.0 * f64::EPSILON * b_max,
                    "{kind} on {name}: reported {:e}, by hand {by_hand:e}",
                    info.residual
                );
                assert!(
                    info.residual <= threshold,
                    "{kind} on {name}: {:e} > {threshold:e}",
                    info.residual
                );
                // It stopped at the first check that met the threshold, not later.
                let (last, earlier) = info.history.split_last().expect("iterated");
                assert_eq!(last.residual, info.residual, "{kind} on {name}");
                assert!(
                    earlier.iter().all(|r| r.residual > threshold),
                    "{kind} on {name}: an earlier check already met {threshold:e}"
                );
                // And the residual bounds the error.
                let err = info
                    .b
                    .iter()
                    .zip(&reference)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                assert!(
                    err <= amplification * info.residual + 1e-12 * b_max,
                    "{kind} on {name}: error {err:e}, residual {:e}",
                    info.residual
                );
            }
        }
    }
}

/// A matrix-free operator: each of `n` patches on a ring sees its two neighbours with 1/4
/// each, and every patch (itself included) with 1/(4n); rows sum to 3/4.
struct Ring {
    n: usize,
}

impl Operator for Ring {
    fn n(&self) -> usize {
        self.n
    }

    fn apply(&self, x: &[f64], out: &mut [f64]) {
        let n = self.n;
        let mean = x.iter().sum::<f64>() / n as f64;
        for (i, o) in out.iter_mut().enumerate() {
            *o = 0.25 * (x[(i + n - 1) % n] + x[(i + 1) % n]) + 0.25 * mean;
        }
    }
}

#[test]
fn jacobi_solves_with_an_operator_that_is_not_a_matrix() {
    let n = 16;
    let ring = Ring { n };
    // The same K assembled (every entry exact in f32), for an independent dense answer.
    let m = matrix(n, |i, j| {
        let neighbour = j == (i + 1) % n || j == (i + n - 1) % n;
        (if neighbour { 0.25 } else { 0.0 }) + 0.25 / n as f64
    });
    let area = vec![1.0; n];
    let rho: Vec<f64> = (0..n)
        .map(|i| if i == 3 { 0.0 } else { 0.5 + 0.03 * i as f64 })
        .collect();
    let e: Vec<f64> = (0..n)
        .map(|i| if i % 4 == 0 { 1.0 + i as f64 } else { 0.0 })
        .collect();
    let reference = dense_solve(&System::new(&m, &area, &rho, &e));
    let p = SolveParams {
        abs_tol: 0.0,
        rel_tol: 1e-12,
        ..SolveParams::default()
    };
    // Through a trait object, as a caller holding any operator would.
    let op: &dyn Operator = &ring;
    let sys = System::new(op, &area, &rho, &e);
    let info = Jacobi.solve(&sys, &p, &mut |_| {}).expect("converges");
    assert!(
        rel_diff(&info.b, &reference) < 1e-10,
        "{:e}",
        rel_diff(&info.b, &reference)
    );
    assert!(info.residual <= 1e-12 * 13.0);
    assert_eq!(info.residual, true_residual(&sys, &info.b));
    assert!((info.residual - residual_by_hand(&m, &rho, &e, &info.b)).abs() < 1e-14);
    assert_eq!(info.b[3], e[3], "black patch");
    // The dense solve of the operator itself (assembled from K e_j) agrees too.
    assert!(rel_diff(&dense_solve(&sys), &reference) < 1e-14);
    // Closed form: uniform ρ and e give B = e / (1 − ρ · 3/4).
    let (rho_u, e_u) = (vec![0.8; n], vec![1.0; n]);
    let uniform = Jacobi
        .solve(&System::new(&ring, &area, &rho_u, &e_u), &p, &mut |_| {})
        .expect("converges");
    let exact = 1.0 / (1.0 - 0.8 * 0.75);
    assert!(
        uniform.b.iter().all(|b| (b - exact).abs() < 1e-11 * exact),
        "{:?}",
        uniform.b
    );
}

#[test]
fn every_solver_and_start_agrees_with_dense_lu() {
    let scene = random_scene(30, 11);
    let sys = scene.sys();
    let reference = dense_solve(&sys);
    for kind in SolverKind::ALL {
        for start in [Start::Emission, Start::Constant(0.5), Start::Zero] {
            let p = SolveParams {
                start,
                ..params(1e-12, 10_000)
            };
            let info = solve(kind, &sys, &p);
            let err = rel_diff(&info.b, &reference);
            assert!(err < 1e-9, "{kind} from {start:?}: {err:e}");
            for i in (0..30).filter(|&i| scene.rho[i] == 0.0) {
                assert_eq!(info.b[i], scene.e[i], "{kind}: black patch {i}");
            }
        }
    }
}

#[test]
fn dense_solve_matches_two_patch_algebra() {
    let f = matrix(2, |i, j| if i == j { 0.0 } else { [0.25, 0.5][i] });
    let (area, rho, e) = ([2.0, 1.0], [0.5, 0.8], [1.0, 3.0]);
    let sys = System::new(&f, &area, &rho, &e);
    // b0 = e0 + ρ0 F01 b1, b1 = e1 + ρ1 F10 b0.
    let (a, c) = (0.5 * 0.25, 0.8 * 0.5);
    let b0 = (1.0 + a * 3.0) / (1.0 - a * c);
    let b1 = 3.0 + c * b0;
    let b = dense_solve(&sys);
    assert!(
        (b[0] - b0).abs() < 1e-14 && (b[1] - b1).abs() < 1e-14,
        "{b:?}"
    );
    // Residual of a wrong answer, by hand: r = e − b + RF b.
    let hand = (1.0 - b[0] + a * 7.0)
        .abs()
        .max((3.0 - 7.0 + c * b[0]).abs());
    assert!((true_residual(&sys, &[b[0], 7.0]) - hand).abs() < 1e-14);
}

#[test]
fn cg_refinement_solves_a_non_reciprocal_system() {
    let mut scene = random_scene(30, 5);
    let n = scene.area.len();
    let base = scene.f.clone();
    // Perturb every entry by up to ±5 %: rows still sum to below 1, reciprocity broken.
    scene.f = matrix(n, |i, j| {
        base.get(i, j) as f64 * (1.0 + 0.1 * (noise(i * n + j) - 0.5))
    });
    let sys = scene.sys();
    let info = solve(SolverKind::Cg, &sys, &params(1e-12, 10_000));
    let err = rel_diff(&info.b, &dense_solve(&sys));
    assert!(err < 1e-9, "{err:e}");
    assert!(info.residual < 1e-12);
}

/// A reproducible uniform number in [0, 1) for position `k` (stateless, for use in `Fn`).
fn noise(k: usize) -> f64 {
    let mut r = Lcg(k as u64 * 2654435761 + 1);
    r.uniform();
    r.uniform()
}

#[test]
fn bounce_terms_add_up_and_truncation_sums_them() {
    let scene = random_scene(30, 3);
    let sys = scene.sys();
    let full = solve(SolverKind::Jacobi, &sys, &params(1e-13, 10_000)).b;
    let (terms, rest) = bounce_terms(&sys, 4, &full);
    assert_eq!(terms.len(), 5);
    assert_eq!(terms[0], scene.e);
    let mut rf_e = vec![0.0; 30];
    scene.f.mul_vec(&scene.e, &mut rf_e);
    rf_e.iter_mut().zip(&scene.rho).for_each(|(v, r)| *v *= r);
    assert!(rel_diff(&terms[1], &rf_e) < 1e-15);
    let sum: Vec<f64> = (0..30)
        .map(|i| terms.iter().map(|t| t[i]).sum::<f64>() + rest[i])
        .collect();
    assert!(rel_diff(&sum, &full) < 1e-12);
    for k in 0..=4 {
        let partial: Vec<f64> = (0..30)
            .map(|i| terms[..=k].iter().map(|t| t[i]).sum())
            .collect();
        assert!(rel_diff(&truncated(&sys, k), &partial) < 1e-14, "K = {k}");
    }
    // Independently: rest = (I − RF)⁻¹ (RF)^5 e.
    let mut t5 = vec![0.0; 30];
    scene.f.mul_vec(&terms[4], &mut t5);
    t5.iter_mut().zip(&scene.rho).for_each(|(v, r)| *v *= r);
    let rest_sys = System::new(&scene.f, &scene.area, &scene.rho, &t5);
    let rest_ref = dense_solve(&rest_sys);
    let scale = full.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = rest
        .iter()
        .zip(&rest_ref)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(diff / scale < 1e-11, "{:e}", diff / scale);
}

#[test]
fn iteration_limit_is_an_error_that_says_how_far_it_got() {
    let (f, area) = furnace();
    let n = area.len();
    let (rho, e) = (vec![0.99; n], vec![1.0; n]);
    let sys = System::new(&f, &area, &rho, &e);
    for kind in SolverKind::ALL {
        let limit = 3;
        let mut calls = 0;
        let result = kind
            .solver()
            .solve(&sys, &params(1e-12, limit), &mut |_| calls += 1);
        match result {
            Err(SolveError::NoConvergence {
                solver,
                iterations,
                residual,
                step,
            }) => {
                assert_eq!(solver, kind.name());
                assert_eq!(iterations, limit, "{kind}");
                assert!(residual > 1e-3 && step > 0.0, "{kind}: {residual} {step}");
                assert_eq!(calls, limit, "{kind}: progress calls");
            }
            other => panic!("{kind}: expected NoConvergence, got {other:?}"),
        }
    }
}

#[test]
fn reported_residual_is_the_true_residual_and_history_is_complete() {
    let scene = random_scene(30, 17);
    let sys = scene.sys();
    for kind in SolverKind::ALL {
        let mut seen: Vec<IterationRecord> = Vec::new();
        let p = params(1e-10, 10_000);
        let info = kind
            .solver()
            .solve(&sys, &p, &mut |r| seen.push(*r))
            .unwrap();
        assert_eq!(info.solver, kind.name());
        assert_eq!(info.residual, true_residual(&sys, &info.b));
        assert!(info.residual < 1e-10, "{kind}: {:e}", info.residual);
        assert_eq!(seen, info.history, "{kind}");
        let last = info.history.last().unwrap();
        assert_eq!(last.iteration, info.iterations, "{kind}");
        assert!((last.residual - info.residual).abs() < 1e-13, "{kind}");
        assert!(info
            .history
            .windows(2)
            .all(|w| w[0].iteration < w[1].iteration));
        assert!(info
            .history
            .windows(2)
            .all(|w| w[0].seconds <= w[1].seconds));
        assert!(info.seconds >= last.seconds);
        if kind == SolverKind::Southwell {
            // Its residual is RF ΔB, bounded by the unshot radiosity it reports as `step`.
            assert!(info.history.iter().all(|r| r.residual <= r.step + 1e-14));
        }
    }
}

/// Below rounding error a solve either ends at a fixed point of the rounded iteration, where
/// the computed residual `(e + ρ K b) − b` is exactly 0, or says it stagnated: never a result
/// above the threshold. Both happen on these scenes (CG's refinement stagnates on seed 7 and
/// it falls back to Gauss–Seidel, which reaches a fixed point; Southwell runs out of unshot
/// radiosity to shoot).
#[test]
fn a_tolerance_below_rounding_error_is_met_exactly_or_an_error() {
    let mut stagnated = Vec::new();
    let mut fell_back = Vec::new();
    for seed in [7, 29] {
        let scene = random_scene(30, seed);
        let sys = scene.sys();
        for kind in SolverKind::ALL {
            match kind
                .solver()
                .solve(&sys, &params(1e-300, 2_000), &mut |_| {})
            {
                Ok(info) => {
                    assert_eq!(info.residual, 0.0, "{kind} on seed {seed}");
                    assert_eq!(true_residual(&sys, &info.b), 0.0, "{kind} on seed {seed}");
                    if info.note.is_some() {
                        fell_back.push((kind, seed));
                    }
                }
                Err(SolveError::Stagnated { residual, .. }) => {
                    assert!(residual > 1e-300, "{kind} on seed {seed}: {residual:e}");
                    // It stagnated at rounding level, not far from the solution.
                    assert!(residual < 1e-13, "{kind} on seed {seed}: {residual:e}");
                    stagnated.push((kind, seed));
                }
                Err(other) => panic!("{kind} on seed {seed}: {other}"),
            }
        }
    }
    assert_eq!(fell_back, [(SolverKind::Cg, 7)], "{stagnated:?}");
    assert!(
        stagnated.contains(&(SolverKind::Southwell, 29)),
        "{stagnated:?}"
    );
}

#[test]
fn rgb_reuses_a_solve_for_grey_scenes_only() {
    let scene = random_scene(30, 23);
    let grey: Vec<[f64; 3]> = scene.rho.iter().map(|&r| [r; 3]).collect();
    let white: Vec<[f64; 3]> = scene.e.iter().map(|&e| [e, 0.8 * e, 0.0]).collect();
    let p = params(1e-12, 10_000);
    let solver = SolverKind::GaussSeidel.solver();
    let rgb = solve_rgb(
        &scene.f,
        &scene.area,
        &grey,
        &white,
        &*solver,
        &p,
        &mut |_, _| {},
    );
    let rgb = rgb.unwrap();
    assert_eq!(rgb.solves, 1);
    assert!(matches!(rgb.channels[0], ChannelSolve::Solved(_)));
    assert!(
        matches!(rgb.channels[1], ChannelSolve::ScaledFrom { channel: 0, factor } if (factor - 0.8).abs() < 1e-15)
    );
    assert!(
        matches!(rgb.channels[2], ChannelSolve::ScaledFrom { channel: 0, factor } if factor == 0.0)
    );
    for c in 0..3 {
        let e: Vec<f64> = white.iter().map(|v| v[c]).collect();
        let sys = System::new(&scene.f, &scene.area, &scene.rho, &e);
        let separate = solve(SolverKind::GaussSeidel, &sys, &p).b;
        let got: Vec<f64> = rgb.b.iter().map(|v| v[c]).collect();
        let scale = rgb.b.iter().fold(0.0f64, |m, v| m.max(v[0].abs()));
        let diff = got
            .iter()
            .zip(&separate)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(diff / scale < 1e-9, "channel {c}");
    }
    let tinted: Vec<[f64; 3]> = scene.rho.iter().map(|&r| [r, 0.9 * r, 0.5 * r]).collect();
    let rgb = solve_rgb(
        &scene.f,
        &scene.area,
        &tinted,
        &white,
        &*solver,
        &p,
        &mut |_, _| {},
    );
    assert_eq!(rgb.unwrap().solves, 3);
}

#[test]
fn row_sum_violations_respect_error_bars() {
    let e = |j: u32, value: f32, stderr: f32| Entry { j, value, stderr };
    let f = FormFactorMatrix::from_rows(vec![
        vec![e(1, 0.6, 1e-5), e(2, 0.6, 1e-5)], // 1.2, tiny error: bad
        vec![e(0, 0.5, 7e-4), e(2, 0.5000001, 7e-4)], // 1.0000001 ± 1e-3: fine
        vec![e(0, 0.5, 7e-6), e(1, 0.502, 7e-6)], // 1.002 ± 1e-5: bad
        vec![e(0, 0.6, f32::NAN), e(1, 0.45, f32::NAN)], // 1.05, no error bar: bad
        vec![e(0, 0.4, 0.0), e(1, 0.4, 0.0)],   // 0.8: fine
    ]);
    let bad = row_sum_violations(&f, 3.0);
    let rows: Vec<usize> = bad.iter().map(|v| v.row).collect();
    assert_eq!(rows, [0, 2, 3]);
    assert!((bad[0].sum - 1.2).abs() < 1e-6);
    assert_eq!(bad[2].stderr, 0.0);
    assert!(row_sum_violations(&f, 1000.0).iter().all(|v| v.row != 2));
}

#[test]
fn solver_kinds_parse_and_print() {
    for kind in SolverKind::ALL {
        assert_eq!(kind.to_string().parse::<SolverKind>(), Ok(kind));
        assert_eq!(kind.solver().name(), kind.to_string());
    }
    assert_eq!("gauss-seidel".parse(), Ok(SolverKind::GaussSeidel));
    assert!("newton".parse::<SolverKind>().is_err());
}

#[test]
fn bad_inputs_are_errors_not_results() {
    let scene = random_scene(10, 1);
    let mut rho = scene.rho.clone();
    rho[4] = 1.5;
    let sys = System::new(&scene.f, &scene.area, &rho, &scene.e);
    for kind in SolverKind::ALL {
        let got = kind
            .solver()
            .solve(&sys, &SolveParams::default(), &mut |_| {});
        assert!(
            matches!(got, Err(SolveError::InvalidInput { index: 4, .. })),
            "{kind}: {got:?}"
        );
        for (abs_tol, rel_tol) in [(-1e-9, 1e-9), (0.0, f64::NAN), (f64::INFINITY, 0.0)] {
            let p = SolveParams {
                abs_tol,
                rel_tol,
                ..SolveParams::default()
            };
            let got = kind.solver().solve(&scene.sys(), &p, &mut |_| {});
            assert!(
                matches!(got, Err(SolveError::InvalidTolerance { .. })),
                "{kind}: {got:?}"
            );
        }
    }
}

#[test]
#[should_panic(expected = "dimension mismatch")]
fn dimension_mismatch_panics() {
    let scene = random_scene(10, 1);
    System::new(&scene.f, &scene.area, &scene.rho[..9], &scene.e);
}
