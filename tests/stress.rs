//! The stress suite: extreme scenes against closed forms computed here (Howell, furnace law).

use radiosity::formfactor::{EstimatorSettings, Method};
use radiosity::tools::stress::{form_factor_row, furnace, scenes, two_box_range, GEOMETRY_FLOOR};

use crate::support::howell::{parallel_rectangles as c11, perpendicular_rectangles as c14};

/// Asserts `F_ij` by `method` within 3 error bars plus the f32 geometry floor.
fn check(case: &str, scene: &radiosity::scene::Scene, ij: (usize, usize), exact: f64, m: Method) {
    let row =
        form_factor_row(case, scene, ij, exact, m, &EstimatorSettings::new(4096, 0)).expect("runs");
    let tol = 3.0 * row.stderr + GEOMETRY_FLOOR * exact;
    assert!(
        (row.estimate - exact).abs() <= tol && row.stderr.is_finite(),
        "{case} by {m}: {} vs {exact}, |error| {:.2e} > {tol:.2e}",
        row.estimate,
        (row.estimate - exact).abs()
    );
}

#[test]
fn touching_perpendicular_patches_with_size_ratios_up_to_ten_thousand() {
    for h in [1.0f32, 1e-2, 1e-4] {
        let s = scenes::perpendicular(1.0, h, 1.0);
        let h = h as f64;
        check("big→small", &s, (0, 1), c14(1.0, h, 1.0), Method::Auto);
        check("small→big", &s, (1, 0), c14(h, 1.0, 1.0), Method::Auto);
        check(
            "big→small",
            &s,
            (0, 1),
            c14(1.0, h, 1.0),
            Method::SolidAngle,
        );
        check("big→small", &s, (0, 1), c14(1.0, h, 1.0), Method::Projected);
    }
    for h in [1.0f32, 1e-2] {
        let s = scenes::perpendicular(1.0, h, 1.0);
        check(
            "small→big",
            &s,
            (1, 0),
            c14(h as f64, 1.0, 1.0),
            Method::Projected,
        );
        check(
            "small→big",
            &s,
            (1, 0),
            c14(h as f64, 1.0, 1.0),
            Method::SolidAngle,
        );
    }
}

#[test]
fn parallel_plates_a_thousandth_apart_see_almost_only_each_other() {
    let exact = c11(1.0, 1.0, 1e-3);
    assert!(exact > 0.997);
    let s = scenes::parallel(1.0, 1.0, 1e-3);
    for m in [Method::Auto, Method::Projected, Method::SolidAngle] {
        check("gap 1e-3", &s, (0, 1), exact, m);
    }
    // Gap 1e-6: the offsets of the occlusion rays shrink with the gap, so solid-angle rays
    // still run between the plates.
    let s = scenes::parallel(1.0, 1.0, 1e-6);
    check(
        "gap 1e-6",
        &s,
        (0, 1),
        c11(1.0, 1.0, 1e-6),
        Method::SolidAngle,
    );
}

#[test]
fn form_factors_do_not_change_when_the_scene_is_scaled_by_ten_to_the_four() {
    let base = scenes::perpendicular(1.0, 0.5, 1.0);
    let exact = c14(1.0, 0.5, 1.0);
    for k in [1e-4f32, 1e4] {
        let s = scenes::scaled(&base, k);
        for m in [Method::Auto, Method::Projected, Method::SolidAngle] {
            check("scaled", &s, (0, 1), exact, m);
        }
    }
}

#[test]
fn slivers_with_aspect_ratio_one_to_a_thousand() {
    let s = scenes::parallel(1.0, 1e-3, 1e-2);
    let p = scenes::perpendicular(1e-3, 1.0, 1.0);
    for m in [Method::Auto, Method::Projected, Method::SolidAngle] {
        check("parallel slivers", &s, (0, 1), c11(1.0, 1e-3, 1e-2), m);
        check("touching sliver", &p, (0, 1), c14(1e-3, 1.0, 1.0), m);
    }
}

#[test]
fn furnace_boxes_reach_e_over_one_minus_rho_to_a_millionth() {
    for rho in [0.99, 0.999, 0.9999] {
        let r = furnace(rho).expect("solves");
        // The law, computed here from the stored (f32) ρ and E = π·1.
        let rho_s = rho as f32 as f64;
        let exact = std::f64::consts::PI / (1.0 - rho_s);
        assert!((r.exact / exact - 1.0).abs() < 1e-12);
        assert!(r.worst_relative <= 1e-6, "ρ = {rho}: {r:?}");
        assert!(r.raw_row_error < 1e-6, "rows before normalising: {r:?}");
        if rho >= 0.999 {
            assert!(r.solver.contains("cg converged"), "{}", r.solver);
        }
    }
}

#[test]
fn emission_over_twelve_decades_in_one_scene() {
    let rows = two_box_range().expect("solves");
    for (row, radiance) in rows.iter().zip([1e6f32, 1e-6]) {
        let exact = 2.0 * std::f64::consts::PI * radiance as f64;
        assert!((row.exact / exact - 1.0).abs() < 1e-12);
        assert!((row.estimate / exact - 1.0).abs() < 1e-5, "{row:?}");
    }
}

#[test]
fn every_row_of_the_table_passes() {
    // At the CLI's 4096 samples, on two seeds. (At 256 samples solid-angle's touching 1:10⁴
    // big→small row fails: the big patch's points rarely see the small one.)
    let rows: Vec<_> = [0, 1]
        .into_iter()
        .flat_map(|seed| radiosity::tools::stress::run_suite(4096, seed).expect("suite"))
        .collect();
    assert!(rows.len() > 30);
    for r in &rows {
        assert!(r.estimate.is_finite() && r.exact.is_finite(), "{r:?}");
        assert!(r.pass, "{r:?}");
    }
    let away = rows
        .iter()
        .find(|r| r.case.contains("facing away"))
        .expect("row");
    assert!(away.pass, "{away:?}");
}
