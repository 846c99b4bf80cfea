//! Bounded property tests of the OBJ/MTL loader and of degenerate geometry: random OBJ text
//! (extreme numbers, bad indices, missing names, junk) and random polygons (slivers, huge
//! and tiny scales, many corners, concave stars). Every load is a scene with finite patches
//! or an error naming the file; every form factor matrix is finite, non-negative, with rows
//! summing to at most 1 within their error bars; every case finishes within a time bound.
//! A fixed seed and a small case count keep the run deterministic and a few seconds long.

use std::fmt::Write as _;
use std::fs;
use std::path::Path;
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

use radiosity::formfactor::{build_estimator, compute, EstimatorSettings, Method};
use radiosity::raytrace::Tracer;
use radiosity::scene::{self, LoadOptions, Scene};

/// A runner with a fixed seed, `cases` cases and no failure files.
fn runner(cases: u32) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 64,
        ..Config::default()
    };
    let seed = *b"radiosity-hostil";
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::XorShift, &seed))
}

/// Numbers as an OBJ writer (or a hostile one) may spell them.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (-10.0f64..10.0).prop_map(|x| format!("{x}")),
        1 => prop::sample::select(vec![
            "0", "-0", "1e-40", "1e38", "3.5e38", "-1e-45", "nan", "inf", "-inf", "1e400",
            "0x10", "1,5", "", "1e", "--1",
        ])
        .prop_map(String::from),
    ]
}

/// One OBJ line: vertices with 1 to 7 numbers, faces with good and bad indices, material and
/// group lines with and without names, junk.
fn obj_line() -> impl Strategy<Value = String> {
    let index = prop_oneof![
        4 => (1i64..12).prop_map(|i| i.to_string()),
        1 => prop::sample::select(vec!["0", "-1", "-20", "99", "1/2/3", "1//1", "x", "4294967297"])
            .prop_map(String::from),
    ];
    prop_oneof![
        6 => prop::collection::vec(number(), 3..=3).prop_map(|v| format!("v {}", v.join(" "))),
        2 => prop::collection::vec(number(), 1..=7).prop_map(|v| format!("v {}", v.join(" "))),
        5 => prop::collection::vec(index, 1..=7).prop_map(|v| format!("f {}", v.join(" "))),
        1 => prop::sample::select(vec![
            "usemtl light", "usemtl grey", "usemtl", "usemtl missing", "mtllib m.mtl",
            "mtllib", "mtllib m.mtl m.mtl", "mtllib nothere.mtl", "o", "o box", "g", "s 1",
            "vt 0 0", "vn 0 0 1", "# comment", "", "l 1 2", "p 1", "\u{1}\u{7f}",
        ])
        .prop_map(String::from),
    ]
}

fn mtl_text() -> impl Strategy<Value = String> {
    let line = prop_oneof![
        prop::sample::select(vec![
            "newmtl light",
            "newmtl grey",
            "newmtl",
            "Kd 0.5 0.5 0.5",
            "Ke 1 1 1",
            "Kd 1 1 1",
            "Kd -1 0 0",
            "Ke nan 0 0",
            "Kd 0.5",
            "Ka 0 0 0",
            "Ns 10",
            "map_Kd x.png",
            "",
        ])
        .prop_map(String::from),
        (number(), number(), number()).prop_map(|(a, b, c)| format!("Ke {a} {b} {c}")),
    ];
    prop::collection::vec(line, 0..8).prop_map(|v| v.join("\n"))
}

/// A loaded scene's patches are finite, with positive finite areas and unit normals.
fn check_scene(s: &Scene) -> Result<(), String> {
    for p in &s.patches {
        let finite = p.vertices.iter().all(|v| v.is_finite()) && p.normal.is_finite();
        if !(finite && p.area.is_finite() && p.area > 0.0) {
            return Err(format!("patch {} not finite: {p:?}", p.id));
        }
        if (p.normal.length() - 1.0).abs() > 1e-3 {
            return Err(format!("patch {} normal not unit: {:?}", p.id, p.normal));
        }
        let rho_ok = p.reflectance.iter().all(|r| (0.0..1.0).contains(r));
        let e_ok = p.emission.iter().all(|e| e.is_finite() && *e >= 0.0);
        if !(rho_ok && e_ok) {
            return Err(format!("patch {} material out of range: {p:?}", p.id));
        }
    }
    Ok(())
}

/// Loads `obj` (with `mtl` beside it) and checks the result; the error names the file.
fn load_checked(dir: &Path, obj: &[u8], mtl: &str, patch_size: Option<f32>) -> Result<(), String> {
    let path = dir.join("s.obj");
    fs::write(&path, obj).map_err(|e| e.to_string())?;
    fs::write(dir.join("m.mtl"), mtl).map_err(|e| e.to_string())?;
    match scene::load(&path, &LoadOptions { patch_size }) {
        Ok(s) => check_scene(&s),
        Err(e) => {
            let msg = e.to_string();
            match msg.contains("s.obj") || msg.contains("m.mtl") || msg.contains(".mtl") {
                true => Ok(()),
                false => Err(format!("error names no file: {msg}")),
            }
        }
    }
}

/// Per-case bound on a load or a form factor pass over a few patches.
const CASE_BOUND: Duration = Duration::from_secs(5);

#[test]
fn random_obj_and_mtl_text_loads_cleanly_or_fails_with_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let strategy = (
        prop::collection::vec(obj_line(), 0..24),
        mtl_text(),
        prop::option::of(prop::sample::select(vec![1e-15f32, 1e-3, 0.3, 5.0])),
        prop::bool::ANY,
    );
    runner(512)
        .run(&strategy, |(lines, mtl, size, junk)| {
            let mut obj = lines.join("\n").into_bytes();
            if junk {
                obj.extend_from_slice(b"\nv 1 \xff 0\n");
            }
            let start = Instant::now();
            let r = load_checked(dir.path(), &obj, &mtl, size);
            prop_assert!(
                start.elapsed() < CASE_BOUND,
                "load took {:?}",
                start.elapsed()
            );
            prop_assert!(r.is_ok(), "{}", r.unwrap_err());
            Ok(())
        })
        .expect("every random OBJ loads cleanly or fails naming its file");
}

/// A polygon over the unit disc: `corners` corners, every other one pulled in to `inner` of
/// the radius (a star, concave when `inner < cos(π/corners)`), squashed to `aspect` in y (a
/// sliver when small), all scaled by `scale`.
fn polygon(corners: usize, inner: f64, aspect: f64, scale: f64) -> Vec<[f64; 3]> {
    (0..corners)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / corners as f64;
            let r = if k % 2 == 1 { inner } else { 1.0 };
            [scale * r * a.cos(), scale * aspect * r * a.sin(), 0.0]
        })
        .collect()
}

/// The polygon (emitting, facing +z) under a square of side 2·scale at height `gap`·scale
/// facing down.
fn polygon_obj(poly: &[[f64; 3]], scale: f64, gap: f64) -> String {
    let mut s = String::from("mtllib m.mtl\nusemtl light\n");
    for v in poly {
        writeln!(s, "v {:e} {:e} {:e}", v[0], v[1], v[2]).expect("write");
    }
    s.push('f');
    for k in 1..=poly.len() {
        write!(s, " {k}").expect("write");
    }
    let (h, z) = (scale, gap * scale);
    write!(
        s,
        "\nusemtl grey\nv {:e} {:e} {z:e}\nv {:e} {h:e} {z:e}\nv {h:e} {h:e} {z:e}\nv {h:e} {:e} {z:e}\nf -4 -3 -2 -1\n",
        -h, -h, -h, -h
    )
    .expect("write");
    s
}

const MTL: &str = "newmtl light\nKd 0.5 0.5 0.5\nKe 1 1 1\nnewmtl grey\nKd 0.5 0.5 0.5\n";

/// Form factors of `scene` by `method` are finite, non-negative, within 1 + 6 error bars, and
/// so are the row sums.
fn check_matrix(scene: &Scene, method: Method) -> Result<(), String> {
    let tracer = Tracer::new(scene).map_err(|e| format!("tracer: {e}"))?;
    let settings = EstimatorSettings::new(32, 1);
    let est = build_estimator(method, scene, &tracer, &settings).map_err(|e| e.to_string())?;
    let (m, _) = compute(scene, est.as_ref(), &|| {});
    for i in 0..m.n() {
        for e in m.row_entries(i) {
            let ok = e.value.is_finite()
                && e.value >= 0.0
                && (e.stderr.is_nan() || (e.stderr.is_finite() && e.stderr >= 0.0))
                // Area sampling of touching plates is unbiased but heavy-tailed: a value
                // above 1 must come with the error bar that says so.
                && f64::from(e.value) <= 1.0 + 1e-4 + 6.0 * f64::from(e.stderr.max(0.0));
            if !ok {
                return Err(format!("{method}: entry ({i}, {}) = {e:?}", e.j));
            }
        }
        let (sum, bar) = (m.row_sum(i), m.row_sum_stderr(i));
        if !(sum.is_finite() && sum <= 1.0 + 1e-3 + 6.0 * bar) {
            return Err(format!("{method}: row {i} sums to {sum} ± {bar}"));
        }
    }
    Ok(())
}

#[test]
fn degenerate_polygons_give_finite_form_factors_in_bounded_time() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("s.obj");
    fs::write(dir.path().join("m.mtl"), MTL).expect("mtl");
    let strategy = (
        prop_oneof![3..8usize, 8..64usize, 64..400usize],
        prop_oneof![Just(1.0f64), 0.05f64..1.0],
        prop_oneof![Just(1.0f64), 1e-5f64..1e-1],
        (-7.0f64..13.0).prop_map(|e| 10f64.powf(e)),
        prop_oneof![Just(1.0f64), 1e-6f64..1e-2, 1.0f64..100.0],
        prop::sample::select(vec![Method::Analytic, Method::Auto, Method::Area]),
    );
    runner(96)
        .run(&strategy, |(corners, inner, aspect, scale, gap, method)| {
            let poly = polygon(corners, inner, aspect, scale);
            fs::write(&path, polygon_obj(&poly, scale, gap)).expect("obj");
            let start = Instant::now();
            let scene = match scene::load(&path, &LoadOptions::default()) {
                Ok(s) => s,
                // A sliver too thin for f32 is skipped (zero area): then the scene may be
                // empty or lack an emitter; an error must name the file.
                Err(e) => {
                    prop_assert!(e.to_string().contains("s.obj"), "{e}");
                    return Ok(());
                }
            };
            prop_assert!(check_scene(&scene).is_ok(), "{:?}", check_scene(&scene));
            let r = check_matrix(&scene, method);
            prop_assert!(
                r.is_ok(),
                "{} corners, inner {inner}, aspect {aspect}, scale {scale}, gap {gap}: {}",
                corners,
                r.unwrap_err()
            );
            prop_assert!(
                start.elapsed() < CASE_BOUND,
                "{corners} corners, {method}: {:?}",
                start.elapsed()
            );
            Ok(())
        })
        .expect("every degenerate polygon gives a finite matrix in bounded time");
}
