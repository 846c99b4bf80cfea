//! Calibration tables of the error bars, too heavy for the test suite.
//!
//! `cargo run --release --example calibration -- rows [SEEDS]`: the Cornell box at the bake's
//! patch size (34.95) and 32 samples per pair, the floor rows 140, 155, 230 and 628: over
//! SEEDS seeds (20), each row sum's spread against its error bar, combined as independent
//! entries (the old bar) and from the replicates (the new), and against an independent
//! reference (cosine rays from the patch, the fraction that hits anything).
//!
//! `cargo run --release --example calibration -- b [SEEDS]`: the radiosity (red channel) of
//! the Cornell box at patch size 90 and 32 samples over SEEDS seeds (20): per patch, the
//! spread of B across seeds against its mean error bar, propagated per replicate (new) and
//! with the entries as independent (old); summarised as RMS bar / spread over the patches.
//!
//! `cargo run --release --example calibration -- warnings [SEEDS] [SCENE.obj ...]`: the
//! bake's bad-matrix warning (a row sum above 1 + 4 bars) on each scene (the Cornell box) at
//! the bake's defaults (`auto`, 32 samples, patches a sixteenth of the bounds, rows of
//! reflectance 0 skipped) over SEEDS seeds (20): how many rows fire per seed. On the Cornell
//! box also the rows 140, 155, 230 and 628 scaled alone by `1.02 / r` (`r` their reference
//! sum, 10⁶ cosine rays): at how many bars each fires.
//!
//! `cargo run --release --example calibration -- shared [SEEDS] [area|projected]`: whether
//! sharing a patch's points along its row makes B's error larger or smaller than independent
//! points per pair, at equal rays. The Cornell box at patch size 90, area sampling (or
//! projected sampling without its control variate) at 32 samples, red channel,
//! SEEDS (20) trials each: (a) every pair of a row from the same points (the pass), (b) the
//! pair `(i, j)` from an estimator seeded by its column `j` and the trial, so each pair's
//! points are independent of the rest of its row. Both have the same expectation per pair,
//! so their errors are compared as spreads over the trials: RMS over the patches of B's
//! spread and of the row sums' spread, (b) / (a), and the per-patch ratios' quartiles.
//!
//! `cargo run --release --example calibration -- table [SEEDS] [SEEDS_4096]`: coverage and
//! σ-ratio of every estimator's entries, row sums and B (red) on the scenes known in closed
//! form (tests/support/exact.rs) at 32, 256 and 4096 samples (hemicube: points per patch,
//! R = 32), over SEEDS seeds (300) and SEEDS_4096 at 4096 (50; the hemicube a fifth of
//! each), as the Markdown table of docs/error-bars.md.
//!
//! `cargo run --release --example calibration -- cornell [SEEDS] [SEEDS_4096] [ESTIMATORS]`: coverage and
//! σ-ratio of every estimator's row sums on the Cornell box at patch size 180 (129 rows)
//! against 2,000,000 cosine rays per row, at 32, 256 and 4096 samples (hemicube: points per
//! patch, R = 32) over SEEDS seeds (16; SEEDS_4096, 4, at 4096), as a Markdown table; `area` also on the rows that
//! touch no patch of another plane only. ESTIMATORS (all) picks some, e.g. `auto,hemicube`.
//!
//! `cargo run --release --example calibration -- entries SCENE.obj SAMPLES [ROWS] [RAYS]`:
//! entries and row sums of ROWS rows (60, spread over the scene) against the cosine-ray
//! reference with RAYS rays per row (200,000): ±3-bar coverage, RMS z-score, σ-ratio, and
//! the pairs with every ray blocked against their bound.

// Tests, benches and examples may use std's transcendental functions: they compute
// independent answers, not the engine's output (clippy.toml bans them in the library).
#![allow(clippy::disallowed_methods)]

#[path = "../tests/support/coverage.rs"]
#[allow(dead_code)]
mod coverage;
#[path = "../tests/support/exact.rs"]
#[allow(dead_code)]
mod exact;
#[path = "../tests/support/hemisphere.rs"]
mod hemisphere;
#[path = "../tests/support/howell.rs"]
#[allow(dead_code)]
mod howell;

use radiosity::formfactor::{build_estimator, compute_rows, EstimatorSettings, Method};
use radiosity::raytrace::Tracer;
use radiosity::scene::{self, LoadOptions, Scene};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |k: usize, d: &str| args.get(k).cloned().unwrap_or_else(|| d.to_string());
    match arg(0, "").as_str() {
        "rows" => rows(arg(1, "20").parse().expect("SEEDS")),
        "b" => radiosity_spread(arg(1, "20").parse().expect("SEEDS")),
        "warnings" => {
            let scenes: Vec<String> = if args.len() > 2 {
                args[2..].to_vec()
            } else {
                vec!["scenes/cornell-box.obj".to_string()]
            };
            warnings(arg(1, "20").parse().expect("SEEDS"), &scenes)
        }
        "shared" => shared(arg(1, "20").parse().expect("SEEDS"), &arg(2, "area")),
        "table" => table(
            arg(1, "300").parse().expect("SEEDS"),
            arg(2, "50").parse().expect("SEEDS_4096"),
        ),
        "cornell" => cornell(
            arg(1, "16").parse().expect("SEEDS"),
            arg(2, "4").parse().expect("SEEDS_4096"),
            &arg(3, "area,solid-angle,projected,auto,hemicube"),
        ),
        "entries" => entries(
            &arg(1, "scene.obj"),
            arg(2, "32").parse().expect("SAMPLES"),
            arg(3, "60").parse().expect("ROWS"),
            arg(4, "200000").parse().expect("RAYS"),
        ),
        _ => eprintln!(
            "usage: calibration rows [SEEDS] | b [SEEDS] | warnings [SEEDS] [SCENE.obj ...] | shared [SEEDS] [area|projected] | table [SEEDS] [SEEDS_4096] | cornell [SEEDS] [SEEDS_4096] [ESTIMATORS] | entries SCENE.obj SAMPLES [ROWS] [RAYS]"
        ),
    }
}

/// Areas, reflectances and emitted radiosity of the red channel.
fn red_channel(scene: &Scene) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let area = scene.patches.iter().map(|p| p.area).collect();
    let rho = scene
        .patches
        .iter()
        .map(|p| p.reflectance[0] as f64)
        .collect();
    let e = scene
        .patches
        .iter()
        .map(|p| std::f64::consts::PI * p.emission[0] as f64)
        .collect();
    (area, rho, e)
}

fn load(path: &str, patch_size: Option<f32>) -> Scene {
    scene::load(std::path::Path::new(path), &LoadOptions { patch_size }).expect("scene loads")
}

/// Only `rows` of `auto` at `samples`, seed `seed`.
fn some_rows(
    scene: &Scene,
    tracer: &Tracer,
    rows: &[usize],
    samples: u32,
    seed: u64,
) -> radiosity::formfactor::FormFactorMatrix {
    let est = build_estimator(
        Method::Auto,
        scene,
        tracer,
        &EstimatorSettings::new(samples, seed),
    )
    .expect("estimator");
    let skip: Vec<bool> = (0..scene.patches.len())
        .map(|i| !rows.contains(&i))
        .collect();
    compute_rows(scene, est.as_ref(), Some(&skip), &|| {}).0
}

/// The old row-sum bar: the entries' bars combined as independent.
fn independent_bar(m: &radiosity::formfactor::FormFactorMatrix, i: usize) -> f64 {
    let (_, v, s) = m.row(i);
    v.iter()
        .zip(s)
        .filter(|(v, s)| **v > 0.0 && s.is_finite())
        .map(|(_, s)| (*s as f64).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn rows(seeds: u64) {
    let scene = load("scenes/cornell-box.obj", Some(34.95));
    let tracer = Tracer::new(&scene).expect("embree");
    let rows = [140usize, 155, 230, 628];
    let rays = 4_000_000;
    println!("Cornell box, patch size 34.95, auto, 32 samples, {seeds} seeds; reference {rays} cosine rays");
    println!("| row | centroid | reference | mean sum | spread (sd) | old bar | new bar | |sum − ref| > 3 bars, old / new |");
    println!("|---|---|---|---|---|---|---|---|");
    let runs: Vec<_> = (0..seeds)
        .map(|s| some_rows(&scene, &tracer, &rows, 32, s))
        .collect();
    for &i in &rows {
        let (_, any) = hemisphere::hits(&scene, &tracer, i, rays, 7);
        let (r, rse) = hemisphere::fraction(any, rays);
        let sums: Vec<f64> = runs.iter().map(|m| m.row_sum(i)).collect();
        let n = sums.len() as f64;
        let mean = sums.iter().sum::<f64>() / n;
        let sd = (sums.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let old: Vec<f64> = runs.iter().map(|m| independent_bar(m, i)).collect();
        let new: Vec<f64> = runs.iter().map(|m| m.row_sum_stderr(i)).collect();
        let miss = |bars: &[f64]| {
            sums.iter()
                .zip(bars)
                .filter(|(s, b)| (*s - r).abs() > 3.0 * b.hypot(rse))
                .count()
        };
        let c = scene.patches[i].centroid;
        println!(
            "| {i} | ({:.1}, {:.1}, {:.1}) | {r:.5} ± {rse:.5} | {mean:.5} | {sd:.5} | {:.5} | {:.5} | {} / {} of {seeds} |",
            c.x,
            c.y,
            c.z,
            old.iter().sum::<f64>() / n,
            new.iter().sum::<f64>() / n,
            miss(&old),
            miss(&new)
        );
    }
}

fn entries(path: &str, samples: u32, nrows: usize, rays: u64) {
    let scene = load(path, None);
    let tracer = Tracer::new(&scene).expect("embree");
    let n = scene.patches.len();
    let rows: Vec<usize> = (0..nrows.min(n)).map(|k| k * n / nrows.min(n)).collect();
    let m = some_rows(&scene, &tracer, &rows, samples, 1);
    let (mut z2, mut nz, mut beyond) = (0.0, 0usize, 0usize);
    let (mut sig_sum, mut err2) = (0.0, 0.0);
    let (mut unresolved, mut above, mut worst_ratio, mut max_ref) =
        (0usize, 0usize, 0.0f64, 0.0f64);
    let (mut above_raw, mut max_ref_bound) = (0usize, 0.0f64);
    let mut missing = (0usize, 0.0f64);
    let (mut rz2, mut rbeyond, mut rsig, mut rerr2) = (0.0, 0usize, 0.0, 0.0);
    for &i in &rows {
        let (per, any) = hemisphere::hits(&scene, &tracer, i, rays, 11);
        let (cols, vals, errs) = m.row(i);
        for (j, &c) in per.iter().enumerate() {
            let (r, rse) = hemisphere::fraction(c, rays);
            match cols.binary_search(&(j as u32)) {
                Ok(k) if vals[k] > 0.0 => {
                    let (f, s) = (vals[k] as f64, errs[k] as f64);
                    let z = (f - r) / s.hypot(rse);
                    z2 += z * z;
                    nz += 1;
                    beyond += usize::from(z.abs() > 3.0);
                    sig_sum += s * s;
                    err2 += (f - r).powi(2) - rse * rse;
                }
                Ok(k) => {
                    unresolved += 1;
                    let bound = 3.0 * errs[k] as f64;
                    above += usize::from(r - 3.0 * rse > bound);
                    above_raw += usize::from(r > bound);
                    if r >= max_ref {
                        max_ref = r;
                        max_ref_bound = bound;
                    }
                    if bound > 0.0 {
                        worst_ratio = worst_ratio.max(r / bound);
                    }
                }
                Err(_) if c > 0 => {
                    missing.0 += 1;
                    missing.1 = missing.1.max(r);
                }
                Err(_) => {}
            }
        }
        // The row sum counts fronts only (a back is never a form factor's target).
        let (r, rse) = hemisphere::fraction(per.iter().sum(), rays);
        let _ = any;
        let (s, se) = (m.row_sum(i), m.row_sum_stderr(i));
        let z = (s - r) / se.hypot(rse);
        if z.abs() > 3.0 {
            println!("  row {i}: sum {s:.5} ± {se:.5}, reference {r:.5} ± {rse:.5}, z {z:.1}");
        }
        rz2 += z * z;
        rbeyond += usize::from(z.abs() > 3.0);
        rsig += se;
        rerr2 += (s - r).powi(2) - rse * rse;
    }
    let nr = rows.len() as f64;
    println!(
        "{path}: {n} patches, auto at {samples} samples, {} rows, {rays} reference rays per row",
        rows.len()
    );
    println!(
        "entries   {nz} with a value: beyond 3 bars {:.2} % (0.27 % expected), RMS z {:.2}, RMS bar / RMS error {:.2}",
        100.0 * beyond as f64 / nz as f64,
        (z2 / nz as f64).sqrt(),
        (sig_sum / err2.max(0.0)).sqrt()
    );
    println!(
        "unresolved {unresolved} pairs with every ray blocked: reference above the bound (3 bars) at {above_raw}, by more than its own 3σ at {above}; largest reference {max_ref:.2e} (its bound {max_ref_bound:.2e}, ratio {:.2}); largest reference / bound {worst_ratio:.2}",
        max_ref / max_ref_bound
    );
    println!(
        "missing   {} pairs the reference hits but the matrix lacks (culled), up to {:.2e}",
        missing.0, missing.1
    );
    println!(
        "row sums  beyond 3 bars {rbeyond} of {}, RMS z {:.2}, σ-ratio {:.2}",
        rows.len(),
        (rz2 / nr).sqrt(),
        (rsig / nr) / (rerr2 / nr).max(0.0).sqrt()
    );
}

fn warnings(seeds: u64, scenes: &[String]) {
    for path in scenes {
        let whole = load(path, None);
        let (lo, hi) = whole.bounds();
        let size = (hi - lo).max_element() / 16.0;
        let scene = load(path, Some(size));
        let tracer = Tracer::new(&scene).expect("embree");
        let n = scene.patches.len();
        let rows: Vec<usize> = (0..n)
            .filter(|&i| scene.patches[i].reflectance.iter().any(|&r| r > 0.0))
            .collect();
        let mut total = 0;
        let mut biased = Vec::new();
        let cornell = path.ends_with("cornell-box.obj");
        let probes: Vec<(usize, f64)> = if cornell {
            [140usize, 155, 230, 628]
                .iter()
                .map(|&i| {
                    let (per, _) = hemisphere::hits(&scene, &tracer, i, 1_000_000, 7);
                    (i, hemisphere::fraction(per.iter().sum(), 1_000_000).0)
                })
                .collect()
        } else {
            Vec::new()
        };
        for seed in 0..seeds {
            let m = some_rows(&scene, &tracer, &rows, 32, seed);
            let v = radiosity::solve::row_sum_violations(&m, 4.0);
            total += v.len();
            println!(
                "{path} seed {seed}: {} rows warned {:?}",
                v.len(),
                v.iter().map(|v| v.row).collect::<Vec<_>>()
            );
            for &(i, r) in &probes {
                // All of row i's entries and bars (its replicates with them) scaled alone.
                let k = 1.02 / r;
                let (s, se) = (m.row_sum(i) * k, m.row_sum_stderr(i) * k);
                biased.push((i, (s - 1.0) / se));
            }
        }
        println!(
            "{path}: patch size {size:.2}, {n} patches, {} rows: {total} warnings over {seeds} seeds, {:.3} rows per seed ({:.3} per seed at P(t15 > 4.78) = 1.2e-4 per row summing to 1)",
            rows.len(),
            total as f64 / seeds as f64,
            1.2e-4 * rows.len() as f64
        );
        for &(i, _) in &probes {
            let z: Vec<f64> = biased.iter().filter(|b| b.0 == i).map(|b| b.1).collect();
            let fired = z.iter().filter(|&&z| z > 4.0).count();
            let (lo, hi) = z
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), &z| (a.min(z), b.max(z)));
            println!(
                "  row {i} × 1.02 / reference: {lo:.1} to {hi:.1} bars above 1, fires at {fired} of {seeds} seeds"
            );
        }
    }
}

/// B (red) and the row sums from a matrix of `values(i, j)` over every pair that passes the
/// cull.
fn solve_red(scene: &Scene, values: &(dyn Fn(usize, usize) -> f64 + Sync)) -> (Vec<f64>, Vec<f64>) {
    use radiosity::formfactor::{cull, Entry, FormFactorMatrix, PairCull};
    use radiosity::solve::{GaussSeidel, SolveParams, Solver, System};
    use rayon::prelude::*;
    let n = scene.patches.len();
    let rows: Vec<Vec<Entry>> = (0..n)
        .into_par_iter()
        .map(|i| {
            (0..n)
                .filter(|&j| j != i && cull(&scene.patches[i], &scene.patches[j]) == PairCull::Keep)
                .filter_map(|j| {
                    let v = values(i, j).max(0.0) as f32;
                    (v > 0.0).then_some(Entry {
                        j: j as u32,
                        value: v,
                        stderr: 0.0,
                    })
                })
                .collect()
        })
        .collect();
    let m = FormFactorMatrix::from_rows(rows);
    let (area, rho, e) = red_channel(scene);
    let sys = System::new(&m, &area, &rho, &e);
    let b = GaussSeidel
        .solve(&sys, &SolveParams::default(), &mut |_| {})
        .expect("solve")
        .b;
    (b, (0..n).map(|i| m.row_sum(i)).collect())
}

fn shared(seeds: u64, method: &str) {
    use radiosity::formfactor::{AreaSampling, Estimator, Projected, SampleBudget};
    let projected = method == "projected";
    let scene = load("scenes/cornell-box.obj", Some(90.0));
    let tracer = Tracer::new(&scene).expect("embree");
    let n = scene.patches.len();
    let samples = 32;
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let start = std::time::Instant::now();
    for t in 0..seeds {
        // (b) seeds each column's estimator apart from every pass (a) uses.
        let column_seed = |j: usize| 1_000_000 + t * n as u64 + j as u64;
        if projected {
            let budget = SampleBudget::fixed(samples);
            let pass = Projected::new(&scene, &tracer, budget, t);
            a.push(solve_red(&scene, &|i, j| pass.estimate(i, j).value));
            let columns: Vec<Projected> = (0..n)
                .map(|j| Projected::new(&scene, &tracer, budget, column_seed(j)))
                .collect();
            b.push(solve_red(&scene, &|i, j| columns[j].estimate(i, j).value));
        } else {
            let pass = AreaSampling::new(&scene, &tracer, samples, t);
            a.push(solve_red(&scene, &|i, j| pass.estimate(i, j).value));
            // With no point cache each makes its points per pair (same values as with it).
            let columns: Vec<AreaSampling> = (0..n)
                .map(|j| {
                    AreaSampling::with_cache_limit(&scene, &tracer, samples, column_seed(j), 0)
                })
                .collect();
            b.push(solve_red(&scene, &|i, j| columns[j].estimate(i, j).value));
        }
        eprintln!("trial {t}: {:.0} s", start.elapsed().as_secs_f64());
    }
    fn part(r: &(Vec<f64>, Vec<f64>), k: usize) -> &[f64] {
        if k == 0 {
            &r.0
        } else {
            &r.1
        }
    }
    let spread = |runs: &[(Vec<f64>, Vec<f64>)], k: usize, i: usize| {
        let m = runs.len() as f64;
        let mean = runs.iter().map(|r| part(r, k)[i]).sum::<f64>() / m;
        runs.iter()
            .map(|r| (part(r, k)[i] - mean).powi(2))
            .sum::<f64>()
            / (m - 1.0)
    };
    for (what, pick) in [("B (red)", 0), ("row sums", 1)] {
        let (mut va, mut vb) = (0.0, 0.0);
        let mut ratios = Vec::new();
        for i in 0..n {
            let (x, y) = (spread(&a, pick, i), spread(&b, pick, i));
            va += x;
            vb += y;
            if x > 0.0 {
                ratios.push((y / x).sqrt());
            }
        }
        ratios.sort_by(f64::total_cmp);
        let q = |p: f64| ratios[((ratios.len() - 1) as f64 * p).round() as usize];
        println!(
            "{what}: RMS spread over {n} patches, independent points / shared points = {:.3}; per patch: quartiles {:.2} / {:.2} / {:.2}, range {:.2} to {:.2}",
            (vb / va).sqrt(),
            q(0.25),
            q(0.5),
            q(0.75),
            q(0.0),
            q(1.0)
        );
    }
    println!("Cornell box, patch size 90, {method} sampling (no control variate), {samples} samples, {seeds} trials each");
}

fn radiosity_spread(seeds: u64) {
    use radiosity::formfactor::FormFactorMatrix;
    use radiosity::solve::{uncertainty, GaussSeidel, SolveParams, Solver, System};
    let scene = load("scenes/cornell-box.obj", Some(90.0));
    let tracer = Tracer::new(&scene).expect("embree");
    let n = scene.patches.len();
    let (area, rho, e) = red_channel(&scene);
    let (mut bs, mut new, mut old) = (Vec::new(), Vec::new(), Vec::new());
    for seed in 0..seeds {
        let est = build_estimator(
            Method::Auto,
            &scene,
            &tracer,
            &EstimatorSettings::new(32, seed),
        )
        .expect("estimator");
        let m =
            radiosity::formfactor::compute_rows_keeping(&scene, est.as_ref(), None, true, &|| {}).0;
        let sys = System::new(&m, &area, &rho, &e);
        let b = GaussSeidel
            .solve(&sys, &SolveParams::default(), &mut |_| {})
            .expect("solve")
            .b;
        new.push(uncertainty(&sys, &b));
        let rows = (0..n).map(|i| m.row_entries(i).collect()).collect();
        let plain = FormFactorMatrix::from_rows(rows);
        old.push(uncertainty(&System::new(&plain, &area, &rho, &e), &b));
        bs.push(b);
    }
    let k = seeds as f64;
    let (mut spread2, mut new2, mut old2) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let mean = bs.iter().map(|b| b[i]).sum::<f64>() / k;
        spread2 += bs.iter().map(|b| (b[i] - mean).powi(2)).sum::<f64>() / (k - 1.0);
        new2 += new.iter().map(|s| s[i] * s[i]).sum::<f64>() / k;
        old2 += old.iter().map(|s| s[i] * s[i]).sum::<f64>() / k;
    }
    println!(
        "Cornell box, patch size 90 ({n} patches), auto, 32 samples, {seeds} seeds, red channel: RMS bar / RMS spread of B over patches: replicates {:.2}, independent entries {:.2}",
        (new2 / spread2).sqrt(),
        (old2 / spread2).sqrt()
    );
}

fn table(seeds: u64, seeds_4096: u64) {
    use coverage::{Tally, Under};
    use radiosity::formfactor::Method;
    let scenes = exact::all();
    let cell = |t: &Tally| {
        format!(
            "{:.2} % | {:.2} | {}",
            100.0 * t.coverage(),
            t.sigma_ratio(),
            t.trials
        )
    };
    println!("| estimator | samples | seeds | entries: coverage | σ-ratio | trials | rows: coverage | σ-ratio | trials | B: coverage | σ-ratio | trials | seconds |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let under = [
        Under::Method(Method::Area),
        Under::Method(Method::SolidAngle),
        Under::Method(Method::Projected),
        Under::Method(Method::Auto),
        Under::Hemicube(32),
    ];
    for u in under {
        for samples in [32u32, 256, 4096] {
            let mut k = if samples == 4096 { seeds_4096 } else { seeds };
            if matches!(u, Under::Hemicube(_)) {
                k = (k / 5).max(2);
            }
            let start = std::time::Instant::now();
            let t = coverage::run(u, &scenes, samples, 0..k);
            let secs = start.elapsed().as_secs_f64();
            println!(
                "| {u} | {samples} | {k} | {} | {} | {} | {secs:.1} |",
                cell(&t.entries),
                cell(&t.rows),
                cell(&t.b)
            );
            for w in t.exact_off.iter().chain(&t.dropped) {
                eprintln!("  {u} at {samples}: {w}");
            }
        }
    }
}

fn cornell(seeds: u64, seeds_4096: u64, only: &str) {
    use coverage::Under;
    let scene = load("scenes/cornell-box.obj", Some(180.0));
    let tracer = Tracer::new(&scene).expect("embree");
    let all: Vec<usize> = (0..scene.patches.len()).collect();
    // The reference's own error must stay below the estimators' at 4096 samples.
    let reference = hemisphere::row_sums(&scene, &tracer, &all, 2_000_000, 5);
    let apart: Vec<_> = reference
        .iter()
        .copied()
        .filter(|r| !coverage::touches(&scene, r.0))
        .collect();
    println!(
        "Cornell box, patch size 180 ({} rows, {} touching no other plane), row sums against 2,000,000 cosine rays per row",
        all.len(),
        apart.len()
    );
    println!("| estimator | rows | samples | seeds | coverage | σ-ratio | trials | seconds |");
    println!("|---|---|---|---|---|---|---|---|");
    let under = [
        (Under::Method(Method::Area), true),
        (Under::Method(Method::Area), false),
        (Under::Method(Method::SolidAngle), false),
        (Under::Method(Method::Projected), false),
        (Under::Method(Method::Auto), false),
        (Under::Hemicube(32), false),
    ];
    let named = |u: &Under| match u {
        Under::Method(m) => m.to_string(),
        Under::Hemicube(_) => "hemicube".to_string(),
    };
    for (u, only_apart) in under {
        if !only.split(',').any(|o| o == named(&u)) {
            continue;
        }
        for samples in [32u32, 256, 4096] {
            let k = if samples == 4096 { seeds_4096 } else { seeds };
            let rows = if only_apart { &apart } else { &reference };
            let start = std::time::Instant::now();
            let t = coverage::run_row_sums(u, &scene, &tracer, rows, samples, 0..k);
            println!(
                "| {u} | {} | {samples} | {k} | {:.2} % | {:.2} | {} | {:.1} |",
                if only_apart { "not touching" } else { "all" },
                100.0 * t.coverage(),
                t.sigma_ratio(),
                t.trials,
                start.elapsed().as_secs_f64()
            );
        }
    }
}
