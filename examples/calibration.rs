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
//! `cargo run --release --example calibration -- warnings [SEEDS]`: the bake's bad-matrix
//! warning (a row sum above 1 + 4 bars) on the Cornell box at the bake's defaults over SEEDS
//! seeds (20): how many rows fire per seed.
//!
//! `cargo run --release --example calibration -- table [SEEDS] [SEEDS_4096]`: coverage and
//! σ-ratio of every estimator's entries, row sums and B (red) on the scenes known in closed
//! form (tests/support/exact.rs) at 32, 256 and 4096 samples (hemicube: points per patch,
//! R = 32), over SEEDS seeds (300) and SEEDS_4096 at 4096 (50; the hemicube a fifth of
//! each), as the Markdown table of docs/error-bars.md.
//!
//! `cargo run --release --example calibration -- cornell [SEEDS]`: coverage and σ-ratio of
//! every estimator's row sums on the Cornell box at patch size 180 (129 rows) against 40,000
//! cosine rays per row, at 32, 256 and 4096 samples (hemicube: points per patch, R = 32) over
//! SEEDS seeds (16; a quarter at 4096), as a Markdown table; `area` also on the rows that
//! touch no patch of another plane only.
//!
//! `cargo run --release --example calibration -- entries SCENE.obj SAMPLES [ROWS] [RAYS]`:
//! entries and row sums of ROWS rows (60, spread over the scene) against the cosine-ray
//! reference with RAYS rays per row (200,000): ±3-bar coverage, RMS z-score, σ-ratio, and
//! the pairs with every ray blocked against their bound.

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
        "warnings" => warnings(arg(1, "20").parse().expect("SEEDS")),
        "table" => table(
            arg(1, "300").parse().expect("SEEDS"),
            arg(2, "50").parse().expect("SEEDS_4096"),
        ),
        "cornell" => cornell(arg(1, "16").parse().expect("SEEDS")),
        "entries" => entries(
            &arg(1, "scene.obj"),
            arg(2, "32").parse().expect("SAMPLES"),
            arg(3, "60").parse().expect("ROWS"),
            arg(4, "200000").parse().expect("RAYS"),
        ),
        _ => eprintln!(
            "usage: calibration rows [SEEDS] | b [SEEDS] | warnings [SEEDS] | table [SEEDS] [SEEDS_4096] | cornell [SEEDS] | entries SCENE.obj SAMPLES [ROWS] [RAYS]"
        ),
    }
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
                    max_ref = max_ref.max(r);
                    above += usize::from(r - 3.0 * rse > bound);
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
        "unresolved {unresolved} pairs with every ray blocked: reference up to {max_ref:.2e}, above the bound (3 bars) beyond its own 3σ: {above}, largest reference / bound {worst_ratio:.2}"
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

fn warnings(seeds: u64) {
    let scene = load("scenes/cornell-box.obj", Some(34.95));
    let tracer = Tracer::new(&scene).expect("embree");
    let n = scene.patches.len();
    let mut total = 0;
    for seed in 0..seeds {
        let rows: Vec<usize> = (0..n).collect();
        let m = some_rows(&scene, &tracer, &rows, 32, seed);
        let v = radiosity::solve::row_sum_violations(&m, 4.0);
        total += v.len();
        println!(
            "seed {seed}: {} rows warned {:?}",
            v.len(),
            v.iter().map(|v| v.row).collect::<Vec<_>>()
        );
    }
    println!("{total} warnings over {seeds} seeds of {n} rows");
}

fn radiosity_spread(seeds: u64) {
    use radiosity::formfactor::FormFactorMatrix;
    use radiosity::solve::{uncertainty, GaussSeidel, SolveParams, Solver, System};
    let scene = load("scenes/cornell-box.obj", Some(90.0));
    let tracer = Tracer::new(&scene).expect("embree");
    let n = scene.patches.len();
    let area: Vec<f64> = scene.patches.iter().map(|p| p.area).collect();
    let rho: Vec<f64> = scene
        .patches
        .iter()
        .map(|p| p.reflectance[0] as f64)
        .collect();
    let e: Vec<f64> = scene
        .patches
        .iter()
        .map(|p| std::f64::consts::PI * p.emission[0] as f64)
        .collect();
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

fn cornell(seeds: u64) {
    use coverage::Under;
    let scene = load("scenes/cornell-box.obj", Some(180.0));
    let tracer = Tracer::new(&scene).expect("embree");
    let all: Vec<usize> = (0..scene.patches.len()).collect();
    let reference = hemisphere::row_sums(&scene, &tracer, &all, 40_000, 5);
    let apart: Vec<_> = reference
        .iter()
        .copied()
        .filter(|r| !coverage::touches(&scene, r.0))
        .collect();
    println!(
        "Cornell box, patch size 180 ({} rows, {} touching no other plane), row sums against 40,000 cosine rays per row",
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
    for (u, only_apart) in under {
        for samples in [32u32, 256, 4096] {
            let k = if samples == 4096 { (seeds / 4).max(2) } else { seeds };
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
