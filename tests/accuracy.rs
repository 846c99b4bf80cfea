//! The accuracy estimators against closed forms: touching patches, calibrated error bars
//! over many seeds, shaft culling, target error and reciprocity averaging.

use glam::Vec3;
use radiosity::formfactor::{
    build_estimator, compute, Estimator, EstimatorSettings, Method, Projected, SampleBudget,
    TargetError,
};
use radiosity::matrix::diagnostics;
use radiosity::raytrace::Tracer;
use radiosity::scene::Scene;
use radiosity::tools::stress::scenes;

use crate::support::{howell, load, method_form_factors};

/// `(value, stderr)` of `F_ij` by `method` at `samples` and `seed` (f64, not the f32 matrix).
fn estimate(
    scene: &Scene,
    method: Method,
    samples: u32,
    seed: u64,
    ij: (usize, usize),
) -> (f64, f64) {
    let tracer = Tracer::new(scene).expect("embree");
    let est = build_estimator(
        method,
        scene,
        &tracer,
        &EstimatorSettings::new(samples, seed),
    )
    .expect("estimator");
    let e = est.estimate(ij.0, ij.1);
    (e.value, e.stderr)
}

/// Fraction of `seeds` seeds whose error lies within 3 error bars.
fn coverage(
    scene: &Scene,
    method: Method,
    samples: u32,
    ij: (usize, usize),
    exact: f64,
    seeds: u64,
) -> f64 {
    let tracer = Tracer::new(scene).expect("embree");
    let mut inside = 0;
    for seed in 0..seeds {
        let est = build_estimator(
            method,
            scene,
            &tracer,
            &EstimatorSettings::new(samples, seed),
        )
        .expect("estimator");
        let e = est.estimate(ij.0, ij.1);
        assert!(e.stderr > 0.0 && e.value.is_finite());
        inside += ((e.value - exact).abs() <= 3.0 * e.stderr) as u32;
    }
    inside as f64 / seeds as f64
}

#[test]
fn touching_squares_error_bars_hold_in_99_percent_of_200_seeds() {
    // The case where the area estimator's bar lies (tests/formfactors.rs): with solid-angle
    // and projected sampling the integrand is bounded and the bar is honest.
    let exact = howell::perpendicular_rectangles(1.0, 1.0, 1.0);
    let scene = scenes::perpendicular(1.0, 1.0, 1.0);
    for m in [Method::SolidAngle, Method::Projected] {
        for ij in [(0, 1), (1, 0)] {
            let c = coverage(&scene, m, 256, ij, exact, 200);
            assert!(c >= 0.99, "{m} F{ij:?}: coverage {c}");
        }
    }
}

#[test]
fn unequal_touching_and_opposed_pairs_keep_calibrated_bars() {
    let cases = [
        (
            scenes::perpendicular(1.0, 0.1, 1.0),
            (1, 0),
            howell::perpendicular_rectangles(0.1, 1.0, 1.0),
        ),
        (
            scenes::perpendicular(1.0, 0.1, 1.0),
            (0, 1),
            howell::perpendicular_rectangles(1.0, 0.1, 1.0),
        ),
        (
            scenes::parallel(1.0, 1.0, 1.0),
            (0, 1),
            howell::parallel_rectangles(1.0, 1.0, 1.0),
        ),
    ];
    for (scene, ij, exact) in &cases {
        for m in [Method::SolidAngle, Method::Projected] {
            let c = coverage(scene, m, 256, *ij, *exact, 200);
            assert!(c >= 0.99, "{m} F{ij:?} exact {exact}: coverage {c}");
        }
    }
}

#[test]
fn touching_squares_converge_at_the_monte_carlo_rate_not_n_to_the_minus_third() {
    let exact = howell::perpendicular_rectangles(1.0, 1.0, 1.0);
    let scene = scenes::perpendicular(1.0, 1.0, 1.0);
    // `projected` uses the exact unoccluded value as a control variate, so on this
    // unoccluded pair it is exact at any sample count: its bar is the geometry's f32 floor.
    let (v, s) = estimate(&scene, Method::Projected, 64, 1, (0, 1));
    assert!(
        (v - exact).abs() < 3.0 * s && s < 1e-7,
        "projected: {v} ± {s:.1e}"
    );
    {
        let m = Method::SolidAngle;
        let (_, s_small) = estimate(&scene, m, 1024, 1, (0, 1));
        let (v, s_big) = estimate(&scene, m, 16384, 1, (0, 1));
        // 16× the samples: at least 3× smaller bar (4× for N^-1/2; N^-1/3 would give 2.5×).
        assert!(s_big < s_small / 3.0, "{m}: {s_small:.2e} → {s_big:.2e}");
        assert!(
            (v - exact).abs() < 3.0 * s_big,
            "{m}: {v} vs {exact} ± {s_big:.1e}"
        );
    }
}

#[test]
fn auto_is_exact_for_an_empty_box_and_casts_no_rays() {
    let scene = load("unit-box");
    let (m, stats) = method_form_factors(&scene, Method::Auto, 64, 0);
    assert_eq!(stats.rays, 0);
    assert_eq!(stats.unoccluded_without_rays, 30);
    let (opposed, adjacent) = (
        howell::parallel_rectangles(1.0, 1.0, 1.0),
        howell::perpendicular_rectangles(1.0, 1.0, 1.0),
    );
    for i in 0..6 {
        assert_eq!(m.row_entries(i).count(), 5, "row {i}");
        for e in m.row_entries(i) {
            // Which closed form applies follows from the faces' normals, not from the value.
            let (ni, nj) = (scene.patches[i].normal, scene.patches[e.j as usize].normal);
            let exact = match ni.dot(nj).round() as i32 {
                -1 => opposed,
                0 => adjacent,
                d => panic!("faces {i} and {}: normals' dot product {d}", e.j),
            };
            let v = e.value as f64;
            // Quadrature error bar, plus f32 storage of the value (2⁻²⁴ relative).
            let tol = 3.0 * e.stderr as f64 + 1e-7 * exact;
            assert!((v - exact).abs() <= tol, "F{i},{}: {v} vs {exact}", e.j);
            assert!(e.stderr < 1e-6, "F{i},{}: bar {}", e.j, e.stderr);
        }
        assert!(
            (m.row_sum(i) - 1.0).abs() < 1e-6,
            "row {i}: {}",
            m.row_sum(i)
        );
    }
}

#[test]
fn a_blocker_in_the_shaft_sends_auto_to_rays_and_gives_zero() {
    let scene = load("blocked-squares");
    let (m, stats) = method_form_factors(&scene, Method::Auto, 256, 0);
    assert!(stats.rays > 0);
    assert_eq!(m.get(0, 2), 0.0);
    assert_eq!(m.get(2, 0), 0.0);
    // Bottom ↔ blocker has an empty shaft: exact, against the corner sum for the unit square
    // [0, 1]² and the 2 × 2 blocker [−½, 3/2]² one above.
    let exact = howell::parallel_offset([0.0, 1.0, 0.0, 1.0], [-0.5, 1.5, -0.5, 1.5], 1.0);
    let e = m.entry(0, 1).expect("entry");
    assert!(e.stderr < 1e-6, "{e:?}");
    assert!(
        (e.value as f64 - exact).abs() <= 3.0 * e.stderr as f64,
        "auto {e:?} vs {exact}"
    );
}

#[test]
fn a_target_error_is_met_and_counted() {
    let scene = scenes::perpendicular(1.0, 1.0, 1.0);
    let tracer = Tracer::new(&scene).expect("embree");
    let mut s = EstimatorSettings::new(0, 4);
    s.budget = SampleBudget {
        samples: 0,
        target: Some(TargetError::Absolute(2e-4)),
        min_samples: 64,
        max_samples: 1 << 18,
    };
    let est = build_estimator(Method::Projected, &scene, &tracer, &s).expect("projected");
    let (m, stats) = compute(&scene, est.as_ref(), &|| {});
    assert_eq!((stats.target_pairs, stats.target_met), (2, 2));
    assert!(stats.largest_stderr_left <= 2e-4 && stats.largest_stderr_left > 0.0);
    let exact = howell::perpendicular_rectangles(1.0, 1.0, 1.0);
    for (i, j) in [(0, 1), (1, 0)] {
        let e = m.entry(i, j).expect("entry");
        assert!((e.value as f64 - exact).abs() < 3.0 * e.stderr as f64);
    }
    // An impossible target within the budget is reported as not met.
    s.budget.target = Some(TargetError::Absolute(1e-9));
    s.budget.max_samples = 256;
    let est = build_estimator(Method::Projected, &scene, &tracer, &s).expect("projected");
    let (_, stats) = compute(&scene, est.as_ref(), &|| {});
    assert_eq!((stats.target_pairs, stats.target_met), (2, 0));
}

#[test]
fn reciprocity_averaging_is_reciprocal_and_within_the_original_bars() {
    let scene = scenes::perpendicular(1.0, 0.3, 1.0);
    let (m, _) = method_form_factors(&scene, Method::SolidAngle, 1024, 2);
    let area: Vec<f64> = scene.patches.iter().map(|p| p.area).collect();
    let v = diagnostics::reciprocity_violation(&m, &area).expect("pairs");
    assert!(v.sigmas < 4.0, "{v:?}");
    let a = diagnostics::average_reciprocal(&m, &area);
    let (l, r) = (area[0] * a.get(0, 1) as f64, area[1] * a.get(1, 0) as f64);
    assert!((l - r).abs() < 1e-6 * l);
    let exact = howell::perpendicular_rectangles(1.0, 0.3, 1.0);
    let e = a.entry(0, 1).expect("entry");
    assert!(e.stderr < m.entry(0, 1).expect("entry").stderr);
    assert!((e.value as f64 - exact).abs() < 3.0 * e.stderr as f64);
}

/// Fraction of 200 seeds whose plain projected estimate (no control variate: the sampler
/// `auto` uses where a shaft holds geometry) of `F_ij` lies within 3 error bars of `exact`.
fn plain_projected_coverage(scene: &Scene, samples: u32, ij: (usize, usize), exact: f64) -> f64 {
    let tracer = Tracer::new(scene).expect("embree");
    let mut inside = 0;
    for seed in 0..200 {
        let est = Projected::new(scene, &tracer, SampleBudget::fixed(samples), seed);
        let e = est.estimate(ij.0, ij.1);
        assert!(
            e.stderr > 0.0,
            "seed {seed}: F{ij:?} = {} with no error bar",
            e.value
        );
        inside += ((e.value - exact).abs() <= 3.0 * e.stderr) as u32;
    }
    inside as f64 / 200.0
}

#[test]
fn plain_projected_bars_hold_for_touching_and_grazing_pairs() {
    // Touching squares against Howell C-14.
    let exact = howell::perpendicular_rectangles(1.0, 1.0, 1.0);
    let scene = scenes::perpendicular(1.0, 1.0, 1.0);
    for ij in [(0, 1), (1, 0)] {
        let c = plain_projected_coverage(&scene, 256, ij, exact);
        assert!(c >= 0.99, "touching F{ij:?}: coverage {c}");
    }
    // A wall whose plane cuts the floor: only the floor's last 5 % (x > 0.95) sees the wall's
    // front. Points drawn on all of the floor would miss that strip in about 4 % of seeds at
    // 64 samples and report exactly 0 with no error bar; drawn on the strip, every seed's bar
    // holds. The exact value: the strip x ∈ [0.95, 1] and the wall z ∈ [0.5, 1.5] above the
    // line x = 0.95 are perpendicular rectangles with a gap of 0.5 (C-14 differences), and
    // the rest of the floor sees nothing of the wall's front.
    let graze = Scene::from_patches(
        "graze",
        vec!["floor".into(), "wall".into()],
        vec![
            scenes::rect(Vec3::ZERO, Vec3::X, Vec3::Y, 0.5, 0.0),
            scenes::rect(Vec3::new(0.95, 0.0, 0.5), Vec3::Y, Vec3::Z, 0.5, 0.0),
        ],
    );
    let strip = 0.05 * howell::perpendicular_with_gap(0.05, 0.5, 1.0, 1.0);
    assert!(strip > 1e-4 && strip < 1e-3, "{strip}");
    // Both patches have unit area: F_wall→floor = F_floor→wall.
    for ij in [(0, 1), (1, 0)] {
        let c = plain_projected_coverage(&graze, 64, ij, strip);
        assert!(c >= 0.99, "grazing F{ij:?}: coverage {c}");
    }
}

#[test]
fn a_pair_whose_rays_all_miss_a_small_blocker_keeps_an_honest_bar() {
    // A unit source, a 1.2 × 1.2 receiver 1 above it and a 0.1 × 0.1 blocker halfway, which
    // hides 2.1 % of the pair: at 64 samples some seeds cast no ray at it, and the control
    // variate then returns the unoccluded F⁰ with no spread at all. Their bar must still cover
    // the blocked share (the bound on what 64 samples can miss, F⁰ · 5.9 / (3 · 64)), or those
    // seeds would claim 1e-9 while being 2.1 % off. The blocker's shadow stays inside the
    // receiver, so the exact value is F⁰ minus the blocker's form factor (shadow projection,
    // tests/support/exact.rs).
    let s = crate::support::exact::shadowed(
        "small blocker",
        [-0.5, 0.5, -0.5, 0.5],
        [-0.05, 0.05, -0.05, 0.05],
        0.5,
        [-0.6, 0.6, -0.6, 0.6],
        1.0,
    );
    let exact = s.f[0][2];
    let unoccluded = howell::parallel_offset([-0.5, 0.5, -0.5, 0.5], [-0.6, 0.6, -0.6, 0.6], 1.0);
    assert!(exact < 0.99 * unoccluded && exact > 0.95 * unoccluded);
    let tracer = Tracer::new(&s.scene).expect("embree");
    let (mut inside, mut all_through) = (0, 0);
    for seed in 0..200 {
        let settings = EstimatorSettings::new(64, seed);
        let est =
            build_estimator(Method::Projected, &s.scene, &tracer, &settings).expect("projected");
        let e = est.estimate(0, 2);
        // Every ray through: the value is the quadrature's F⁰ (to its 1e-9 and f32 corners).
        if (e.value - unoccluded).abs() < 1e-6 * unoccluded {
            all_through += 1;
            assert!(
                e.stderr >= 0.999 * unoccluded * 5.9 / (3.0 * 64.0),
                "seed {seed}: {e:?}"
            );
        }
        inside += ((e.value - exact).abs() <= 3.0 * e.stderr) as u32;
    }
    // About (1 − 0.021)^64 = 26 % of the seeds are expected to see no blocked ray.
    eprintln!("{all_through} of 200 seeds with every ray through");
    assert!(
        (20..=90).contains(&all_through),
        "the case must occur: {all_through} of 200 seeds"
    );
    let c = inside as f64 / 200.0;
    assert!(
        c >= 0.99,
        "coverage {c} ({all_through} seeds with every ray through)"
    );
}
