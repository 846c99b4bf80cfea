//! Area-to-area Monte Carlo form factors against closed forms and conservation laws.

use glam::Vec3;
use radiosity::formfactor::DEFAULT_SAMPLES;
use radiosity::scene::{Patch, Scene};

use crate::support::{area_form_factors, howell, load};

/// Tail scale of the area estimator's error for two unit squares touching at a right angle.
///
/// Near the shared edge the kernel `f ~ x z / (π r⁴)` has the tail `P(f > s) = K s^{-3/2}`,
/// `K = (1/3) π^{-3/2} ∫ (x z)^{3/2} dΩ ≈ 0.0218` (integral over the quarter sphere x, z > 0,
/// evaluated once by Monte Carlo). An average of `N` such samples has infinite variance and
/// converges like a stable law of index 3/2: its error is of order `K^{2/3} N^{-1/3}`, whatever
/// error bar the sample spread suggests (ARCHITECTURE.md §3, the "stiff" case).
fn touching_error_scale(n: u32) -> f64 {
    0.0218f64.powf(2.0 / 3.0) * (n as f64).powf(-1.0 / 3.0)
}

#[test]
fn opposed_parallel_squares_match_howell_within_four_standard_errors() {
    let exact = howell::parallel_rectangles(1.0, 1.0, 1.0);
    let scene = load("parallel-squares");
    let (m, _) = area_form_factors(&scene, DEFAULT_SAMPLES, 1);
    for (i, j) in [(0, 1), (1, 0)] {
        let e = m.entry(i, j).expect("nonzero");
        let err = (e.value as f64 - exact).abs();
        assert!(
            e.stderr < 1e-3,
            "stderr {} at the default sample count",
            e.stderr
        );
        assert!(
            err < 4.0 * e.stderr as f64,
            "F_{i}{j} = {} vs {exact}: error {err:.2e} > 4 × {:.2e}",
            e.value,
            e.stderr
        );
    }
}

#[test]
fn area_points_keep_their_four_dimensional_stratification() {
    // Each patch's half of the 4-D Sobol points is made once and paired with every other
    // patch's half; the pairs must still form one 4-D net. On the smooth opposed-squares
    // kernel a net's error falls like N^-1 or faster, so 16× the samples shrink the error
    // bar by 16 or more; independent or randomly paired points would shrink it by √16 = 4.
    // The threshold 8 sits between the two, with room for the error bars' own ±25 % noise.
    let scene = load("parallel-squares");
    let bar = |n| {
        let (m, _) = area_form_factors(&scene, n, 2);
        m.entry(0, 1).expect("nonzero").stderr as f64
    };
    let (coarse, fine) = (bar(1024), bar(16384));
    assert!(
        coarse / fine > 8.0,
        "error bar {coarse:.2e} at 1024 samples, {fine:.2e} at 16384: ratio {:.1}",
        coarse / fine
    );
}

#[test]
fn perpendicular_squares_sharing_an_edge_match_howell_within_the_singular_tail() {
    let exact = howell::perpendicular_rectangles(1.0, 1.0, 1.0);
    let n = 1 << 16;
    let scene = load("perpendicular-squares");
    let (m, _) = area_form_factors(&scene, n, 1);
    // Eight tail scales: the stable law's bulk lies within a few units (measured 3–4 here);
    // the standard error is not used because it is not trustworthy for this pair.
    let tol = 8.0 * touching_error_scale(n);
    for (i, j) in [(0, 1), (1, 0)] {
        let v = m.get(i, j) as f64;
        assert!(
            (v - exact).abs() < tol,
            "F_{i}{j} = {v} vs {exact}: error {:.2e} > {tol:.2e}",
            (v - exact).abs()
        );
    }
}

/// A unit square and a 0.5 × 0.25 rectangle, tilted and offset: F_ij ≠ F_ji.
fn asymmetric_pair() -> Scene {
    let big = vec![
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    ];
    let (c, s) = (0.3f32.cos(), 0.3f32.sin());
    let o = Vec3::new(0.7, 0.4, 0.8);
    // Facing down, tilted about x by 0.3 rad.
    let small: Vec<Vec3> = [(0.0, 0.0), (0.0, 0.25), (0.5, 0.25), (0.5, 0.0)]
        .iter()
        .map(|&(u, v)| o + Vec3::new(u, v * c, v * s))
        .collect();
    let p0 = Patch::new(0, 0, 0, big, [0.5; 3], [1.0; 3]).expect("patch");
    let p1 = Patch::new(1, 1, 0, small, [0.5; 3], [0.0; 3]).expect("patch");
    assert!(p1.normal.z < 0.0);
    Scene::from_patches(
        "asymmetric",
        vec!["big".into(), "small".into()],
        vec![p0, p1],
    )
}

#[test]
fn reciprocity_holds_within_the_combined_error_bars() {
    let scene = asymmetric_pair();
    let (m, _) = area_form_factors(&scene, DEFAULT_SAMPLES, 3);
    let (a0, a1) = (scene.patches[0].area, scene.patches[1].area);
    let (e01, e10) = (m.entry(0, 1).expect("F01"), m.entry(1, 0).expect("F10"));
    assert!(
        (e01.value - e10.value).abs() > 0.05,
        "the pair should be asymmetric"
    );
    let lhs = a0 * e01.value as f64;
    let rhs = a1 * e10.value as f64;
    let sigma = ((a0 * e01.stderr as f64).powi(2) + (a1 * e10.stderr as f64).powi(2)).sqrt();
    assert!(
        (lhs - rhs).abs() < 4.0 * sigma,
        "A0 F01 = {lhs}, A1 F10 = {rhs}, |diff| > 4 × {sigma:.2e}"
    );
}

#[test]
fn rows_of_a_closed_box_sum_to_one() {
    // By solid-angle sampling, whose bar holds on touching patches (the area estimator's does
    // not: above), so the tolerance is the row's own bar: 4 bars (a calibrated bar misses
    // that 6·10⁻⁵ of the time per row), plus the f32 storage of five entries. At 2¹⁵ samples
    // the bar is 3e-4 to 6e-4, so the tolerance is about 0.2 % (the old area tolerance of tail
    // scales was ±6 %).
    let scene = load("unit-box");
    let (m, stats) = crate::support::method_form_factors(
        &scene,
        radiosity::formfactor::Method::SolidAngle,
        1 << 15,
        5,
    );
    assert_eq!(stats.culled, 0);
    assert_eq!(m.nnz(), 30);
    for i in 0..6 {
        let (s, bar) = (m.row_sum(i), m.row_sum_stderr(i));
        assert!(bar > 0.0 && bar < 1e-3, "row {i}: bar {bar:.2e}");
        let tol = 4.0 * bar + 5.0 * f32::EPSILON as f64;
        assert!(
            (s - 1.0).abs() < tol,
            "row {i} sums to {s}, tolerance {tol:.3e}"
        );
    }
}

#[test]
fn a_complete_blocker_gives_exactly_zero() {
    let scene = load("blocked-squares");
    let (bottom, top) = (0, 2);
    assert_eq!(scene.object_name(&scene.patches[bottom]), "bottom");
    assert_eq!(scene.object_name(&scene.patches[top]), "top");
    let (m, stats) = area_form_factors(&scene, 1024, 2);
    assert!(stats.rays > 0);
    assert_eq!(m.get(bottom, top), 0.0);
    assert_eq!(m.get(top, bottom), 0.0);
    // Not known to be 0 from 1024 blocked rays: kept with the bound of what they missed.
    let unresolved = m.entry(bottom, top).expect("kept with a bound");
    assert!(
        unresolved.stderr > 0.0 && unresolved.stderr < 1e-3,
        "{unresolved:?}"
    );
    assert_eq!(stats.unresolved, 2);
    // The blocker itself is seen: the pass did cast rays between the squares and the blocker.
    // Its exact value: the corner sum from the bottom [0, 1]² to the 2 × 2 blocker [−½, 3/2]²
    // one above.
    let exact = howell::parallel_offset([0.0, 1.0, 0.0, 1.0], [-0.5, 1.5, -0.5, 1.5], 1.0);
    let e = m.entry(bottom, 1).expect("entry");
    assert!(
        (e.value as f64 - exact).abs() < 4.0 * e.stderr as f64,
        "{e:?} vs {exact}"
    );
}

#[test]
fn pairs_behind_each_other_are_culled_and_counted() {
    // Two squares back to back: neither can see the other.
    let scene = load("blocked-squares");
    let (m, stats) = area_form_factors(&scene, 64, 0);
    // blocker (faces down, z = 1) and top (faces down, z = 2): top is behind the blocker.
    assert_eq!(stats.pairs, 6);
    assert_eq!(stats.culled, 2);
    assert_eq!(m.get(1, 2), 0.0);
    assert_eq!(m.get(2, 1), 0.0);
}

#[test]
fn form_factors_do_not_change_when_the_scene_is_scaled() {
    let scene = asymmetric_pair();
    let scaled = |k: f32| {
        let patches = scene
            .patches
            .iter()
            .map(|p| {
                let v = p.vertices.iter().map(|&v| v * k).collect();
                Patch::new(p.id, p.object, p.face, v, p.reflectance, p.emission).expect("patch")
            })
            .collect();
        Scene::from_patches("scaled", scene.objects.clone(), patches)
    };
    let (m, _) = area_form_factors(&scene, 1024, 9);
    for k in [1e-4f32, 1e4] {
        let (mk, _) = area_form_factors(&scaled(k), 1024, 9);
        for (i, j) in [(0, 1), (1, 0)] {
            let (a, b) = (m.get(i, j), mk.get(i, j));
            assert!((a - b).abs() < 1e-4 * a, "scale {k}: F_{i}{j} {a} vs {b}");
        }
    }
}
