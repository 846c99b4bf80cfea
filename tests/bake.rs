//! `radiosity bake` end to end: the EXR it writes, its layers, its per-patch results, its errors.

use std::fs;
use std::path::Path;

use radiosity::output::{read_exr_channel, read_exr_summary};
use serde_json::Value;

use crate::golden::exr;
use crate::support::{run_cli, scene_path};

fn s(p: &Path) -> &str {
    p.to_str().expect("utf8 path")
}

/// Bakes the unit box (split to 0.25 patches) into `dir/box.exr` with extra arguments.
fn bake_box(dir: &Path, extra: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    bake_box_from(dir, CAMERA, extra, env)
}

/// A view from just under the lid, looking down.
const CAMERA: &[&str] = &[
    "--eye",
    "0.5,0.5,0.95",
    "--target",
    "0.5,0.5,0",
    "--up",
    "0,1,0",
    "--fov",
    "100",
];

fn bake_box_from(
    dir: &Path,
    camera: &[&str],
    extra: &[&str],
    env: &[(&str, &str)],
) -> std::process::Output {
    let scene = scene_path("unit-box");
    let out = dir.join("box.exr");
    let size = ["--width", "48", "--height", "32", "--spp", "4", "--quiet"];
    let mut args = vec!["bake", s(&scene), "--out", s(&out), "--patch-size", "0.25"];
    args.extend_from_slice(&["--samples", "64"]);
    args.extend_from_slice(&size);
    args.extend_from_slice(camera);
    args.extend_from_slice(extra);
    run_cli(&args, env)
}

#[test]
fn the_exr_holds_the_image_layers_and_the_run_in_its_header() {
    let dir = tempfile::tempdir().expect("tempdir");
    let o = bake_box(
        dir.path(),
        &[
            "--layers",
            "bounces,patch,stderr",
            "--bounces",
            "2",
            "--solver",
            "jacobi",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let exr = dir.path().join("box.exr");
    let summary = read_exr_summary(&exr).expect("read back");
    assert_eq!((summary.width, summary.height), (48, 32));
    for ch in [
        "R",
        "G",
        "B",
        "direct.R",
        "bounce1.G",
        "bounce2.B",
        "rest.R",
        "stderr.R",
        "patch.id",
    ] {
        assert!(
            summary.channels.iter().any(|c| c == ch),
            "no channel {ch}: {:?}",
            summary.channels
        );
    }
    let attr = |k: &str| {
        summary
            .attributes
            .iter()
            .find(|(n, _)| n == k)
            .map(|(_, v)| v.clone())
            .unwrap_or_else(|| panic!("no attribute {k}: {:?}", summary.attributes))
    };
    assert!(attr("radiosity/scene").ends_with("unit-box.obj"));
    assert_eq!(attr("radiosity/solver"), "jacobi");
    assert_eq!(attr("radiosity/samples"), "64");
    assert_eq!(attr("radiosity/seed"), "0");
    assert_eq!(attr("radiosity/bounces"), "2");
    assert!(attr("radiosity/camera").contains("fov 100"));
    let residual: f64 = attr("radiosity/residual").parse().expect("number");
    assert!(residual < 1e-5, "residual {residual}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("1 of 3 channels solved"),
        "grey scene should solve once: {stdout}"
    );
}

#[test]
fn bounce_layers_add_up_to_the_full_image() {
    let dir = tempfile::tempdir().expect("tempdir");
    let o = bake_box(
        dir.path(),
        &["--layers", "bounces", "--shading", "flat"],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let exr = dir.path().join("box.exr");
    let full = read_exr_channel(&exr, "G").expect("G");
    let mut sum = vec![0.0f64; full.len()];
    for layer in ["direct", "bounce1", "bounce2", "bounce3", "rest"] {
        let v = read_exr_channel(&exr, &format!("{layer}.G")).expect("layer");
        for (a, b) in sum.iter_mut().zip(v) {
            *a += b as f64;
        }
    }
    let peak = full.iter().fold(0.0f32, |a, &b| a.max(b)) as f64;
    assert!(peak > 0.0);
    for (a, b) in sum.iter().zip(&full) {
        // f32 storage of five layers: a few ulps of the peak.
        assert!((a - *b as f64).abs() < 1e-5 * peak, "{a} vs {b}");
    }
}

#[test]
fn per_patch_results_satisfy_the_radiosity_equation_with_the_same_form_factors() {
    let dir = tempfile::tempdir().expect("tempdir");
    let patches = dir.path().join("patches.json");
    let o = bake_box(
        dir.path(),
        &["--patches-out", s(&patches), "--solver", "cg"],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The same form factors, from the other command (deterministic for the same settings).
    let ff = dir.path().join("ff.json");
    let scene = scene_path("unit-box");
    let o = run_cli(
        &[
            "formfactors",
            s(&scene),
            "--patch-size",
            "0.25",
            "--samples",
            "64",
            "--quiet",
            "--json",
            s(&ff),
        ],
        &[],
    );
    assert!(o.status.success());
    let ff: Value = serde_json::from_str(&fs::read_to_string(&ff).expect("ff")).expect("json");
    let res: Value =
        serde_json::from_str(&fs::read_to_string(&patches).expect("patches")).expect("json");
    let b: Vec<[f64; 3]> = res["patches"]
        .as_array()
        .expect("patches")
        .iter()
        .map(|p| {
            let r = &p["radiosity"];
            [0, 1, 2].map(|c| r[c].as_f64().expect("number"))
        })
        .collect();
    let info = ff["patches"].as_array().expect("patches");
    assert_eq!(info.len(), b.len());
    let mut gathered = vec![[0.0f64; 3]; b.len()];
    for e in ff["form_factors"].as_array().expect("ff") {
        let (i, j) = (
            e["i"].as_u64().expect("i") as usize,
            e["j"].as_u64().expect("j") as usize,
        );
        let f = e["value"].as_f64().expect("value");
        for c in 0..3 {
            gathered[i][c] += f * b[j][c];
        }
    }
    let pi = std::f64::consts::PI;
    for (i, p) in info.iter().enumerate() {
        for c in 0..3 {
            let rho = p["reflectance"][c].as_f64().expect("rho");
            let e = pi * p["emission"][c].as_f64().expect("Le");
            let lhs = b[i][c];
            let rhs = e + rho * gathered[i][c];
            // The solve's tolerance is 1e-7 of the largest emission (π); f32 JSON values.
            assert!(
                (lhs - rhs).abs() < 1e-5 * pi,
                "patch {i} channel {c}: B {lhs} vs E + ρΣFB {rhs}"
            );
        }
    }
}

#[test]
fn the_image_is_identical_on_one_and_two_threads() {
    let mut images = Vec::new();
    for threads in ["1", "2"] {
        let dir = tempfile::tempdir().expect("tempdir");
        let o = bake_box(dir.path(), &[], &[("RAYON_NUM_THREADS", threads)]);
        assert!(o.status.success());
        let exr = dir.path().join("box.exr");
        images.push(["R", "G", "B"].map(|c| read_exr_channel(&exr, c).expect("channel")));
    }
    assert_eq!(images[0], images[1]);
}

fn assert_fails(dir: &Path, camera: &[&str], needle: &str) {
    let extra = camera;
    let o = bake_box_from(dir, camera, &[], &[]);
    assert!(!o.status.success(), "should fail: {extra:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(needle),
        "message for {extra:?} lacks '{needle}': {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(!dir.join("box.exr").exists(), "no output after a failure");
}

#[test]
fn bad_camera_arguments_are_clear_errors() {
    let dir = tempfile::tempdir().expect("tempdir");
    let view = |eye: &'static str, up: &'static str, fov: &'static str| {
        [
            "--eye",
            eye,
            "--target",
            "0.5,0.5,0",
            "--up",
            up,
            "--fov",
            fov,
        ]
    };
    assert_fails(dir.path(), &["--target", "0.5,0.5,0.95"], "eye");
    assert_fails(dir.path(), &view("0.5,0.5,0", "0,1,0", "60"), "eye");
    assert_fails(
        dir.path(),
        &view("0.5,0.5,0.9", "0,1,0", "0"),
        "field of view",
    );
    assert_fails(
        dir.path(),
        &view("0.5,0.5,0.9", "0,1,0", "180"),
        "field of view",
    );
    assert_fails(dir.path(), &view("0.5,0.5,0.9", "0,0,1", "60"), "up");
    assert_fails(dir.path(), &["--eye", "1,2", "--target", "0,0,0"], "x,y,z");
}

#[test]
fn bad_output_arguments_are_clear_errors() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = scene_path("unit-box");
    for (out, needle) in [("missing/dir/x.exr", "does not exist"), ("x.png", ".exr")] {
        let path = dir.path().join(out);
        let o = run_cli(&["bake", s(&scene), "--out", s(&path), "--quiet"], &[]);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{err}");
        assert!(!path.exists());
    }
    let exr = dir.path().join("ok.exr");
    let bad_patches = dir.path().join("p.txt");
    let o = run_cli(
        &[
            "bake",
            s(&scene),
            "--out",
            s(&exr),
            "--patches-out",
            s(&bad_patches),
            "--quiet",
        ],
        &[],
    );
    assert!(!o.status.success());
    assert!(!exr.exists(), "nothing written when an argument is bad");
}

#[test]
fn an_iteration_limit_is_an_error_that_says_how_far_it_got() {
    let dir = tempfile::tempdir().expect("tempdir");
    let o = bake_box(
        dir.path(),
        &["--solver", "jacobi", "--max-iters", "2", "--tol", "1e-12"],
        &[],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("did not converge") && err.contains("residual"),
        "{err}"
    );
    assert!(!dir.path().join("box.exr").exists());
}

/// The library reproduces `radiosity bake`: `BakeConfig::new` carries the command line's
/// defaults, so the same scene, patch size and seed give the same EXR, bit for bit (size,
/// attributes and every sample).
#[test]
fn a_scene_bakes_through_the_library_without_the_command_line() {
    use radiosity::bake::{bake, write_outputs, BakeConfig, PatchSize};

    let dir = tempfile::tempdir().expect("temp dir");
    let mut config = BakeConfig::new(scene_path("unit-box"), dir.path().join("lib.exr"));
    config.patch_size = PatchSize::Fixed(0.25);
    let baked = bake(&config, &()).expect("bake");
    write_outputs(&config.outputs, &baked.files(&config)).expect("write");

    let cli = dir.path().join("cli.exr");
    let box_obj = scene_path("unit-box");
    let out = run_cli(
        &[
            "bake",
            s(&box_obj),
            "--out",
            s(&cli),
            "--patch-size",
            "0.25",
            "--quiet",
        ],
        &[],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Compared as content: the header's attributes are written in hash-map order.
    let (lib, cli) = (
        exr::exr_content(&config.outputs.exr),
        exr::exr_content(&cli),
    );
    assert!(
        lib == cli,
        "the library's EXR differs from the command line's"
    );
}

/// The library example (`examples/bake.rs`), compiled into this test as it is.
#[allow(dead_code)]
#[path = "../examples/bake.rs"]
mod example;

/// `radiosity bake SCENE --out X.exr` and the library example's three lines write the same
/// EXR: size, channels, attributes and every sample bit for bit (the file's bytes differ only
/// in the order of the header's attributes, which the EXR writer keeps in a hash map). No flag
/// is given, so the method choice, the patch size from the bounds and every default are the
/// library's on both sides.
#[test]
fn the_library_example_writes_the_exr_radiosity_bake_writes() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scene = scene_path("parallel-squares");
    let (lib, cli) = (dir.path().join("lib.exr"), dir.path().join("cli.exr"));
    example::bake_scene(&scene, &lib).expect("library bake");
    let out = run_cli(&["bake", s(&scene), "--out", s(&cli), "--quiet"], &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (lib, cli) = (exr::exr_content(&lib), exr::exr_content(&cli));
    assert!(!lib.is_empty());
    assert!(
        lib == cli,
        "the library example's EXR differs from the command line's"
    );
}

/// The bake through the library's pipeline, with no command line: the closed unit box's total
/// power obeys the conservation law `Σ A_i B_i = Σ A_i E_i / (1 − ρ)` (every row of `F` sums
/// to 1 and `A_i F_ij = A_j F_ji` in a closed box with one reflectance), and the files it
/// writes together are there. `analytic` is exact for a convex box up to its quadrature
/// tolerance (1e-8 absolute per entry, 80 entries per row), so 1e-6 relative is far above
/// the method's error and far below any mistake in the pipeline (one bounce missing is 50 %).
#[test]
fn a_library_bake_conserves_energy_and_writes_its_files() {
    use radiosity::bake::{bake, write_outputs, BakeConfig, BakeMethod, PatchSize};
    use radiosity::formfactor::{EstimatorSettings, Method};

    let dir = tempfile::tempdir().expect("temp dir");
    let mut config = BakeConfig::new(scene_path("unit-box"), dir.path().join("box.exr"));
    config.patch_size = PatchSize::Fixed(0.25);
    config.method = Some(BakeMethod::Matrix(Method::Analytic));
    config.estimator = EstimatorSettings::new(32, 0);
    config.solve.tol = 1e-12;
    config.layers.stderr = true;
    (config.camera.width, config.camera.height) = (Some(16), Some(16));
    config.render = Default::default();
    config.outputs.patches = Some(dir.path().join("box.json"));
    let baked = bake(&config, &()).expect("bake");
    let area = baked.scene.areas();
    let total = |v: &[[f64; 3]]| -> f64 { v.iter().zip(&area).map(|(b, a)| a * b[0]).sum() };
    let (power, emitted) = (total(&baked.b), total(&baked.scene.emitted_radiosity()));
    let rho = baked.scene.reflectances()[0][0];
    let expected = emitted / (1.0 - rho);
    assert!(emitted > 0.0);
    assert!(
        ((power - expected) / expected).abs() < 1e-6,
        "Σ A B = {power}, conservation law {expected}"
    );
    let residual = baked.residual().expect("a full-matrix bake");
    assert!(residual < 1e-10, "residual {residual}");
    write_outputs(&config.outputs, &baked.files(&config)).expect("write");
    let summary = read_exr_summary(&config.outputs.exr).expect("EXR");
    assert_eq!((summary.width, summary.height), (16, 16));
    assert!(summary.channels.iter().any(|c| c == "stderr.R"));
    let json: Value =
        serde_json::from_str(&fs::read_to_string(dir.path().join("box.json")).expect("json"))
            .expect("parses");
    assert_eq!(
        json["patches"].as_array().map(Vec::len),
        Some(baked.scene.patches.len())
    );
}
