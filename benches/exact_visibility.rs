//! Time per obstructed pair against its error: `exact-visibility` and `projected` (with its
//! control variate), each asked for the same absolute target error from 1e-3 to 1e-8.
//!
//! `cargo bench --bench exact_visibility`. Two unit squares 1 apart facing each other, with
//! View3D's quarter-area blocker over a corner halfway (exact `F₁₂ = ¾ F⁰`, the derivation in
//! `tests/exact_visibility.rs`), with a blocker half outside the shaft, and with two stacked
//! blockers whose shadows overlap (reference for these two: exact-visibility to 1e-12, which
//! the tests check against an independent cell quadrature to 1e-7 and better).
//! `projected` refines from 64 samples by doubling up to 2²⁰ (`--max-samples` at its
//! largest). Each time is the fastest of three runs of one pair on one thread. Prints one
//! Markdown table row per case, method and target: seconds, the error against the
//! reference, the error bar, and whether the bar met the target.

// Tests, benches and examples may use std's transcendental functions: they compute
// independent answers, not the engine's output (clippy.toml bans them in the library).
#![allow(clippy::disallowed_methods)]

use std::time::Instant;

use glam::Vec3;
use radiosity::formfactor::{
    build_estimator, build_estimator_without_tracer, Estimate, EstimatorSettings, Method,
    TargetError, MOST_SAMPLES,
};
use radiosity::raytrace::Tracer;
use radiosity::scene::{Patch, Scene};

/// Directly opposed unit squares 1 apart (Howell C-11).
fn opposed_unit_squares() -> f64 {
    let x1 = 2f64.sqrt();
    2.0 / std::f64::consts::PI
        * ((x1 * x1 * x1 * x1 / 3.0).sqrt().ln() + 2.0 * x1 * (1.0 / x1).atan() - 2.0 * 1f64.atan())
}

/// A flat blocker `[x0, x1] × [y0, y1]` at height `z`: `([x0, x1, y0, y1], z)`.
type Flat = ([f32; 4], f32);

/// Receiver `[0, 1]²` at z = 0 (up), source at z = 1 (down), and flat blockers.
fn scene(blockers: &[Flat]) -> Scene {
    let rect = |r: [f32; 4], z: f32| {
        vec![
            Vec3::new(r[0], r[2], z),
            Vec3::new(r[1], r[2], z),
            Vec3::new(r[1], r[3], z),
            Vec3::new(r[0], r[3], z),
        ]
    };
    let mut top = rect([0.0, 1.0, 0.0, 1.0], 1.0);
    top.reverse();
    let mut polys = vec![rect([0.0, 1.0, 0.0, 1.0], 0.0), top];
    polys.extend(blockers.iter().map(|&(r, z)| rect(r, z)));
    let patches: Vec<Patch> = polys
        .into_iter()
        .enumerate()
        .map(|(k, v)| Patch::new(k as u32, k as u32, 0, v, [0.5; 3], [0.0; 3]).expect("patch"))
        .collect();
    let names = (0..patches.len()).map(|k| format!("p{k}")).collect();
    Scene::from_patches("bench", names, patches)
}

fn settings(target: f64) -> EstimatorSettings {
    let mut s = EstimatorSettings::new(64, 0);
    s.budget.target = Some(TargetError::Absolute(target));
    s.budget.min_samples = 64;
    s.budget.max_samples = MOST_SAMPLES;
    s
}

/// The fastest of three runs of `f`, and its result.
fn timed(f: impl Fn() -> Estimate) -> (f64, Estimate) {
    let mut best = f64::INFINITY;
    let mut e = f();
    for _ in 0..3 {
        let t = Instant::now();
        e = f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    (best, e)
}

fn main() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("one thread");
    let cases: [(&str, Vec<Flat>); 3] = [
        (
            "View3D square obstruction",
            vec![([0.0, 0.5, 0.0, 0.5], 0.5)],
        ),
        (
            "blocker partly in the shaft",
            vec![([0.5, 1.5, 0.25, 0.75], 0.5)],
        ),
        (
            "two stacked blockers",
            vec![
                ([0.25, 0.625, 0.125, 0.5], 0.25),
                ([0.375, 0.75, 0.25, 0.75], 0.625),
            ],
        ),
    ];
    println!("| case | method | target | seconds | error | error bar | met |");
    println!("|---|---|---|---|---|---|---|");
    for (name, blockers) in &cases {
        let s = scene(blockers);
        let tracer = Tracer::new(&s).expect("embree scene");
        let reference = if *name == "View3D square obstruction" {
            0.75 * opposed_unit_squares()
        } else {
            let est = build_estimator_without_tracer(Method::ExactVisibility, &s, &settings(1e-12))
                .expect("estimator");
            est.estimate(0, 1).value
        };
        for target in [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8] {
            for method in [Method::ExactVisibility, Method::Projected] {
                let st = settings(target);
                let est = build_estimator(method, &s, &tracer, &st).expect("estimator");
                let (secs, e) = pool.install(|| timed(|| est.estimate(0, 1)));
                println!(
                    "| {name} | {method} | {target:.0e} | {secs:.2e} | {:.1e} | {:.1e} | {} |",
                    (e.value - reference).abs(),
                    e.stderr,
                    if e.stderr <= target { "yes" } else { "no" }
                );
            }
        }
    }
}
