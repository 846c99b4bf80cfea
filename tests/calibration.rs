//! Two-sided calibration of the row sums' error bars against an independent reference
//! (about 15 s on 2 cores).
//!
//! The reference is plain cosine rays from uniform points of each patch (the fraction whose
//! first hit is a patch's front, [`support::hemisphere`]), which shares no sampling with the
//! engine; its own agreement with a closed form is tested first.
//!
//! **Bounds.** Over `N` independent trials of calibrated bars, the number beyond ±3 bars is
//! binomial with `p = 0.27 %`. With `N` = 4 seeds × every row (see the test for the count),
//! coverage above 99.95 % means fewer than `0.0005 N` misses and below 97 % more than
//! `0.03 N`; for `N` = 1,672 (418 rows × 4 seeds) 4.5 misses are expected, so a calibrated bar
//! fails the upper bound (0 misses) with probability e^-4.5 ≈ 1.1 % and the lower one (more
//! than 50) practically never (10⁻³⁰). Measured: 8 misses (99.52 %), σ-ratio 1.19; the old
//! bar (entries as independent) misses 51 (96.9 %) and fails, the bar × 1.6 gives a
//! σ-ratio of 1.91 and fails. Coverage alone cannot see bars inflated by 1.5 (they still miss now and then), so
//! the σ-ratio carries the upper check: RMS bar over RMS true error (the reference's binomial
//! variance taken out of the squared error). Over `N` trials its relative spread is about
//! `1/√(2N)` ≈ 1.6 % for comparable rows (more where a few rows dominate), so [0.7, 1.6]
//! fails for bars off by those factors.
//! The seeds and rows are fixed, so the test is deterministic; the bounds say how unlikely a
//! pass of a wrong bar, or a failure of a right one, would be on another seed set.

use radiosity::formfactor::{build_estimator, compute, EstimatorSettings, Method};
use radiosity::raytrace::Tracer;
use radiosity::scene::{self, LoadOptions};

use crate::support::{hemisphere, howell, scene_path};

#[test]
fn the_cosine_ray_reference_agrees_with_a_closed_form() {
    // Two opposed unit squares one apart: F = 0.19982 (Howell's catalogue), to 3σ of the
    // reference's binomial error.
    let exact = howell::parallel_rectangles(1.0, 1.0, 1.0);
    let scene = crate::support::load("parallel-squares");
    let tracer = Tracer::new(&scene).expect("embree");
    let rays = 400_000;
    let (per, _) = hemisphere::hits(&scene, &tracer, 0, rays, 3);
    let (f, se) = hemisphere::fraction(per[1], rays);
    assert!((f - exact).abs() < 3.0 * se, "{f} ± {se} vs {exact}");
}

#[test]
fn cornell_row_sum_bars_cover_the_reference_and_are_not_inflated() {
    let scene = scene::load(
        &scene_path("cornell-box"),
        &LoadOptions {
            patch_size: Some(90.0),
        },
    )
    .expect("scene");
    let tracer = Tracer::new(&scene).expect("embree");
    let n = scene.patches.len();
    let rays = 40_000;
    let reference: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let (per, _) = hemisphere::hits(&scene, &tracer, i, rays, 5);
            hemisphere::fraction(per.iter().sum(), rays)
        })
        .collect();
    let (mut trials, mut misses) = (0usize, 0usize);
    let (mut bar2, mut err2) = (0.0f64, 0.0f64);
    for seed in 0..4 {
        let est = build_estimator(
            Method::Auto,
            &scene,
            &tracer,
            &EstimatorSettings::new(32, seed),
        )
        .expect("estimator");
        let (m, _) = compute(&scene, est.as_ref(), &|| {});
        for (i, &(r, rse)) in reference.iter().enumerate() {
            let (err, bar) = (m.row_sum(i) - r, m.row_sum_stderr(i));
            trials += 1;
            misses += usize::from(err.abs() > 3.0 * bar.hypot(rse));
            // The reference's own variance is taken out of the squared error.
            bar2 += bar * bar;
            err2 += err * err - rse * rse;
        }
    }
    let coverage = 1.0 - misses as f64 / trials as f64;
    let sigma_ratio = (bar2 / err2).sqrt();
    assert!(
        (0.97..=0.9995).contains(&coverage),
        "coverage {coverage} over {trials} row sums ({misses} beyond 3 bars)"
    );
    assert!(
        (0.7..=1.6).contains(&sigma_ratio),
        "σ-ratio {sigma_ratio} over {trials} row sums"
    );
}
