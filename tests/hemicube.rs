//! Hemicube form factors against closed forms: weights, convergence in R, area values,
//! occlusion, and the error of the radiosity note's unweighted count.

use std::f64::consts::PI;

use glam::{DVec3, Vec3};
use radiosity::formfactor::hemicube::{Face, Frame, Hemicube, Weighting};
use radiosity::formfactor::{compute_hemicube, HemicubeOptions};
use radiosity::scene::{Patch, Scene};

use crate::support::{howell, lambert, load, run_cli, scene_path};

/// A scene of one polygon (corners in order; flipped if needed to face `eye`).
fn one_polygon(mut corners: Vec<DVec3>, eye: DVec3) -> (Scene, Vec<DVec3>) {
    let n = (corners[1] - corners[0]).cross(corners[2] - corners[0]);
    if n.dot(eye - corners[0]) < 0.0 {
        corners.reverse();
    }
    let v: Vec<Vec3> = corners.iter().map(|c| c.as_vec3()).collect();
    let p = Patch::new(0, 0, 0, v, [0.5; 3], [0.0; 3]).expect("polygon");
    // Use the f32 corners for the analytic value too: both see the same polygon.
    let exact = p.vertices.iter().map(|c| c.as_dvec3()).collect();
    (Scene::from_patches("one", vec!["p".into()], vec![p]), exact)
}

fn frame_z(angle: f64) -> Frame {
    Frame::new(DVec3::ZERO, DVec3::Z, DVec3::X)
        .expect("frame")
        .rotated(angle)
}

#[test]
fn weights_sum_to_one_and_match_the_classic_delta_form_factors() {
    for r in [2, 8, 64, 256, 1024] {
        let cube = Hemicube::new(r, Weighting::Delta).expect("cube");
        let sum = cube.weight_sum();
        assert!((sum - 1.0).abs() < 1e-12, "R = {r}: sum {sum}");
        if r < 8 {
            continue;
        }
        // The classic midpoint value k(centre) h² differs from the pixel's integral by the
        // midpoint rule's error h²/24 Δk per unit k. Top: k ∝ (1+ρ²)⁻², Δk/k =
        // (16ρ² − 8)/(1+ρ²)², |.| ≤ 8. Side: k = z·f, Δk/k = Δf/f + 2 f_z/(z f), which adds
        // −8/(1+ρ²), |.| ≤ 16. So relative ≤ 16 h²/24 = 8/(3R²) plus higher orders;
        // allow 4/R².
        let h = 2.0 / r as f64;
        let tol = 4.0 / (r as f64 * r as f64);
        let c = |k: u32| -1.0 + (k as f64 + 0.5) * h;
        let worst = |face: Face, kernel: &dyn Fn(u32, u32) -> f64| {
            let w = cube.weights(face);
            let rows = w.len() as u32 / r;
            (0..rows)
                .flat_map(|py| (0..r).map(move |px| (px, py)))
                .map(|(px, py)| {
                    let mid = kernel(px, py) * h * h;
                    (w[(py * r + px) as usize] - mid).abs() / mid
                })
                .fold(0.0, f64::max)
        };
        let top = worst(Face::Top, &|px, py| {
            1.0 / (PI * (c(px).powi(2) + c(py).powi(2) + 1.0).powi(2))
        });
        let side = worst(Face::PosX, &|px, py| {
            let z = (py as f64 + 0.5) * h;
            z / (PI * (c(px).powi(2) + z * z + 1.0).powi(2))
        });
        assert!(
            top < tol && side < tol,
            "R = {r}: {top:.2e}, {side:.2e} > {tol:.2e}"
        );
    }
    let uniform = Hemicube::new(16, Weighting::Uniform).expect("cube");
    assert!((uniform.weight_sum() - 1.0).abs() < 1e-12);
    assert!(Hemicube::new(0, Weighting::Delta).is_err());
    assert!(Hemicube::new(63, Weighting::Delta).is_err());
}

#[test]
fn point_to_polygon_converges_to_lamberts_formula_as_r_grows() {
    let (scene, corners) = one_polygon(
        vec![
            DVec3::new(-0.4, -0.3, 0.9),
            DVec3::new(1.5, 0.2, 0.4),
            DVec3::new(0.1, 1.2, 0.7),
        ],
        DVec3::ZERO,
    );
    let exact = lambert::point_to_polygon(DVec3::ZERO, DVec3::Z, &corners);
    let rs = [16u32, 24, 32, 48, 64, 96, 128, 192, 256];
    let mut logs = Vec::new();
    for &r in &rs {
        let cube = Hemicube::new(r, Weighting::Delta).expect("cube");
        let angles = 64;
        let sq: f64 = (0..angles)
            .map(|k| {
                let f = cube.view(&scene, &frame_z(k as f64 * 2.39996), None, 1e-9)[0];
                (f - exact).powi(2)
            })
            .sum();
        let rms = (sq / angles as f64).sqrt();
        eprintln!("R = {r}: rms error {rms:.3e} (F = {exact:.6})");
        logs.push(((r as f64).ln(), rms.ln()));
    }
    // Expected rate: only pixels crossed by the projected edges are wrong, each by at most
    // its weight ~ 1/R², and there are ~R of them. If their errors add up (an edge along the
    // grid) the error goes like 1/R; for a generic edge in a random rotation they are
    // independent and add like √R · 1/R² = R^{-3/2}. The fitted slope must lie between the
    // two, with 0.3 of margin for the scatter of single R values (measured: −1.58).
    let slope = fit_slope(&logs);
    eprintln!("slope {slope:.3}");
    assert!(slope < -0.7 && slope > -1.8, "slope {slope}");
}

/// Least-squares slope of `y` against `x`.
fn fit_slope(p: &[(f64, f64)]) -> f64 {
    let n = p.len() as f64;
    let (mx, my) = (
        p.iter().map(|q| q.0).sum::<f64>() / n,
        p.iter().map(|q| q.1).sum::<f64>() / n,
    );
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    sxy / sxx
}

fn area_options(resolution: u32, samples: u32, seed: u64) -> HemicubeOptions {
    HemicubeOptions {
        resolution,
        samples,
        weighting: Weighting::Delta,
        rotate: true,
        seed,
    }
}

/// The bound, derived: the area hemicube is `(1/S) Σ_ρ F_h(x_ρ)` with
/// `F_h(x) = F_{dA→j}(x) + a(x)`, the exact point-to-polygon value plus the aliasing error
/// of the pixel grid. The delta weights are exact pixel integrals, so `a` is only the
/// pixel-centre coverage error along the projected edges, which has mean zero when the
/// edges' offsets against the grid are random: here every hemicube is turned by a random
/// angle and stands at a scrambled point, so `a` is noise, not bias. The quadrature error
/// of the sample points is noise too (Owen scrambling is unbiased). Independent seeds
/// therefore give independent, unbiased estimates, and their spread `σ` over K runs is an
/// honest error bar for their mean (randomised QMC). What is left is bias from the eye's
/// lift off the surface (1e-5 of the scene size, which moves `F_{dA→j}` by less than 1e-5
/// here) and the sliver clipped below the base; we allow 1e-4 for both.
/// So `|mean − F_exact| < 4 σ/√K + 1e-4`.
#[test]
fn unit_squares_match_howell_within_the_derived_bound() {
    let cases = [
        (
            "parallel-squares",
            howell::parallel_rectangles(1.0, 1.0, 1.0),
        ),
        (
            "perpendicular-squares",
            howell::perpendicular_rectangles(1.0, 1.0, 1.0),
        ),
    ];
    let runs = 8;
    for (name, exact) in cases {
        let scene = load(name);
        for (i, j) in [(0, 1), (1, 0)] {
            let mut values = Vec::new();
            let mut reported = Vec::new();
            for seed in 0..runs {
                let opts = area_options(64, 128, seed);
                let (m, stats) = compute_hemicube(&scene, &opts, &|| {}).expect("ok");
                assert_eq!(stats.rays, 0);
                let e = m.entry(i, j).expect("nonzero");
                values.push(e.value as f64);
                reported.push(e.stderr as f64);
            }
            let n = runs as f64;
            let mean = values.iter().sum::<f64>() / n;
            let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            let bound = 4.0 * sd / n.sqrt() + 1e-4;
            let err = (mean - exact).abs();
            let min_reported = reported.iter().copied().fold(f64::INFINITY, f64::min);
            eprintln!(
                "{name} F_{i}{j}: {mean:.6} vs {exact:.6}, error {err:.2e}, bound {bound:.2e}, \
                 run spread {sd:.2e}, reported stderr >= {min_reported:.2e}"
            );
            assert!(
                err < bound,
                "{name} F_{i}{j}: error {err:.2e} > {bound:.2e}"
            );
            // The bound has teeth: well below the 1e-3 a user would notice.
            assert!(bound < 1e-3, "{name}: bound {bound:.2e}");
            // The per-run error bar (spread across the stratified points) is an upper
            // estimate of a run's actual spread.
            assert!(min_reported > sd, "{min_reported:.2e} vs {sd:.2e}");
        }
    }
}

#[test]
fn a_blocker_occludes_and_back_faces_block_without_receiving() {
    let scene = load("blocked-squares");
    let (m, _) = compute_hemicube(&scene, &area_options(128, 16, 0), &|| {}).expect("ok");
    // bottom 0 → top 2 through the blocker 1, which faces the bottom.
    assert_eq!(m.get(0, 2), 0.0);
    assert_eq!(m.get(2, 0), 0.0);
    // The top sees only the blocker's back: nothing at all.
    assert_eq!(m.row_sum(2), 0.0);
    // Not vacuous: the bottom does see the blocker's front, the 2 × 2 square [−½, 3/2]² one
    // above: its exact value is the corner sum, within 4 of the entry's bar (the spread of
    // its 16 rotated hemicubes, an upper estimate: tests/calibration.rs).
    let exact = howell::parallel_offset([0.0, 1.0, 0.0, 1.0], [-0.5, 1.5, -0.5, 1.5], 1.0);
    let e = m.entry(0, 1).expect("seen");
    assert!(e.stderr > 0.0 && e.stderr < 0.01, "{e:?}");
    assert!(
        (e.value as f64 - exact).abs() < 4.0 * e.stderr as f64,
        "{e:?} vs {exact}"
    );
}

#[test]
fn uniform_weights_are_wrong_by_the_predicted_factor_overhead() {
    // A square of side 1/4 centred 1 above the eye, edges on pixel boundaries for R = 256
    // (±1/8 = ±16 pixels of 2/256): it covers exactly 32 × 32 = 1024 top-face pixels.
    // Delta weights integrate the kernel exactly over whole pixels, so they give Lambert's
    // value to rounding. The uniform count gives n/M = 1024/(3 · 256²) = 1/192, where the
    // truth is about s²/π = 1/(16π): the uniform value is low by about π/12 ≈ 0.262.
    let s = 0.25;
    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .map(|(a, b)| DVec3::new(a * s / 2.0, b * s / 2.0, 1.0))
        .to_vec();
    let (scene, corners) = one_polygon(corners, DVec3::ZERO);
    let exact = lambert::point_to_polygon(DVec3::ZERO, DVec3::Z, &corners);
    let delta = Hemicube::new(256, Weighting::Delta).expect("cube");
    let uniform = Hemicube::new(256, Weighting::Uniform).expect("cube");
    let fd = delta.view(&scene, &frame_z(0.0), None, 1e-9)[0];
    let fu = uniform.view(&scene, &frame_z(0.0), None, 1e-9)[0];
    assert!((fd - exact).abs() < 1e-12, "delta {fd} vs {exact}");
    assert!((fu - 1.0 / 192.0).abs() < 1e-15, "uniform {fu}");
    let predicted = (1.0 / 192.0) / exact;
    assert!((fu / exact - predicted).abs() < 1e-12);
    // Analytically: exact = ∫ 1/(π(1+r²)²) dA ≈ (s²/π)(1 − 2⟨r²⟩) with ⟨r²⟩ = s²/6 over the
    // square, so the ratio is (π/12)/(1 − s²/3) ≈ 0.2674, up to the next order 3⟨r⁴⟩ ≈ 5e-4.
    let analytic = (PI / 12.0) / (1.0 - s * s / 3.0);
    assert!(
        (predicted / analytic - 1.0).abs() < 1e-3,
        "{predicted} vs {analytic}"
    );
}

fn json_without_timing(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).expect("json");
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("parses");
    v["stats"]
        .as_object_mut()
        .expect("stats")
        .remove("seconds")
        .expect("seconds recorded");
    v
}

#[test]
fn hemicube_json_has_the_schema_and_is_identical_on_one_and_two_threads() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = scene_path("cornell-box");
    let mut outputs = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.path().join(format!("h{threads}.json"));
        let o = run_cli(
            &[
                "formfactors",
                scene.to_str().expect("utf8"),
                "--method",
                "hemicube",
                "--resolution",
                "32",
                "--hemicube-samples",
                "4",
                "--hemicube-rotate",
                "--patch-size",
                "150",
                "--quiet",
                "--json",
                out.to_str().expect("utf8"),
            ],
            &[("RAYON_NUM_THREADS", threads)],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        outputs.push(json_without_timing(&out));
    }
    let v = &outputs[0];
    assert_eq!(v["method"], "hemicube");
    assert_eq!(v["samples"], 4);
    assert_eq!(v["stats"]["rays"], 0);
    let ff = v["form_factors"].as_array().expect("ff");
    assert!(ff.len() > 1000);
    assert!(ff
        .iter()
        .all(|e| e["stderr"].as_f64().is_some_and(|s| s >= 0.0)));
    assert_eq!(outputs[0], outputs[1]);
}

#[test]
fn one_hemicube_per_patch_has_no_error_bar() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("h.json");
    let scene = scene_path("parallel-squares");
    let o = run_cli(
        &[
            "formfactors",
            scene.to_str().expect("utf8"),
            "--method",
            "hemicube",
            "--resolution",
            "64",
            "--json",
            out.to_str().expect("utf8"),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = json_without_timing(&out);
    assert!(v["form_factors"][0]["stderr"].is_null());
}

#[test]
fn bad_hemicube_settings_exit_nonzero_and_write_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = scene_path("parallel-squares");
    let out = dir.path().join("h.json");
    let exr = dir.path().join("b.exr");
    let cases: [(&[&str], &str); 4] = [
        (&["--resolution", "0"], "resolution"),
        (&["--resolution", "33"], "resolution"),
        (&["--hemicube-samples", "0"], "sample points"),
        (&["--hemicube-weights", "counted"], "counted"),
    ];
    for (extra, message) in cases {
        let mut args = vec![
            "formfactors",
            scene.to_str().expect("utf8"),
            "--method",
            "hemicube",
        ];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--json", out.to_str().expect("utf8")]);
        let o = run_cli(&args, &[]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && stderr.contains(message),
            "{extra:?}: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
        let mut bake = vec![
            "bake",
            scene.to_str().expect("utf8"),
            "--method",
            "hemicube",
        ];
        bake.extend_from_slice(extra);
        bake.extend_from_slice(&["--out", exr.to_str().expect("utf8")]);
        assert!(!run_cli(&bake, &[]).status.success(), "bake {extra:?}");
    }
    assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 0);
}

#[test]
fn bake_solves_with_hemicube_form_factors() {
    let dir = tempfile::tempdir().expect("tempdir");
    let exr = dir.path().join("h.exr");
    let scene = scene_path("cornell-box");
    let o = run_cli(
        &[
            "bake",
            scene.to_str().expect("utf8"),
            "--method",
            "hemicube",
            "--resolution",
            "32",
            "--patch-size",
            "200",
            "--width",
            "32",
            "--height",
            "32",
            "--spp",
            "1",
            "--quiet",
            "--out",
            exr.to_str().expect("utf8"),
        ],
        &[],
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("form factors hemicube (R = 32"), "{stdout}");
    let summary = radiosity::output::read_exr_summary(&exr).expect("exr");
    assert_eq!((summary.width, summary.height), (32, 32));
}
