//! `radiosity report`: every file, runs.csv rows recomputed independently, the reference
//! cache reused and invalidated, bad arguments; the image panel's rows, noise floor and
//! curves.

use std::fs;
use std::path::Path;

use radiosity::formfactor::hemicube::Weighting;
use radiosity::formfactor::{build_estimator, compute, compute_hemicube, EstimatorSettings};
use radiosity::formfactor::{FormFactorMatrix, HemicubeOptions, Method};
use radiosity::raytrace::Tracer;
use radiosity::tools::report::image_reference::{self, ImageReference};
use radiosity::tools::report::image_sweep::measure_one;
use radiosity::tools::report::{self, ImageMethod, ImageOptions, ReferenceSource, ReportOptions};
use radiosity::tools::verify::read_image;

use crate::support::{howell, load, run_cli, scene_path};

const FILES: [&str; 20] = [
    "runs.csv",
    "solver-history.csv",
    "report.md",
    "error-vs-time.png",
    "error-vs-time.svg",
    "hemicube-vs-resolution.png",
    "hemicube-vs-resolution.svg",
    "solver-residual-vs-iteration.png",
    "solver-residual-vs-iteration.svg",
    "solver-residual-vs-seconds.png",
    "solver-residual-vs-seconds.svg",
    "calibration.png",
    "calibration.svg",
    "image-runs.csv",
    "image-reference.exr",
    "image-reference.png",
    "image-error-vs-time.png",
    "image-error-vs-time.svg",
    "image-heatmap-matrix.png",
    "image-heatmap-hierarchical.png",
];

/// The runs.csv row of `method` with `value` (and hemicube `points`), as named columns.
fn row(csv: &str, method: &str, value: &str, points: &str) -> Vec<(String, String)> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let line = lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .find(|c| c[0] == method && c[2] == value && c[3] == points)
        .unwrap_or_else(|| panic!("no row {method} {value} {points} in\n{csv}"));
    header
        .iter()
        .zip(line)
        .map(|(h, c)| (h.to_string(), c.to_string()))
        .collect()
}

fn cell(row: &[(String, String)], name: &str) -> f64 {
    let c = &row.iter().find(|(h, _)| h == name).expect("column").1;
    c.parse()
        .unwrap_or_else(|_| panic!("{name} = {c:?} is not a number"))
}

/// max and RMS |ΔF| of a 2-patch matrix against the exact value (stored as f32, as the report does).
fn errors(f: &FormFactorMatrix, exact: f64) -> (f64, f64) {
    let t = f64::from(exact as f32);
    let d = [f.get(0, 1), f.get(1, 0)].map(|v| (f64::from(v) - t).abs());
    (d[0].max(d[1]), ((d[0] * d[0] + d[1] * d[1]) / 2.0).sqrt())
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()) + 1e-18
}

#[test]
fn tiny_scene_writes_every_file_and_two_rows_recompute() {
    let out = tempfile::tempdir().expect("temp dir");
    let dir = out.path().join("rep");
    let scene = scene_path("parallel-squares");
    let o = run_cli(
        &[
            "report",
            scene.to_str().unwrap(),
            "--budget",
            "1",
            "--image-width",
            "32",
            "--image-height",
            "32",
            "--out",
            dir.to_str().unwrap(),
            "--quiet",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("reference    exact"));
    for f in FILES {
        let meta = fs::metadata(dir.join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        assert!(meta.len() > 100, "{f} is nearly empty");
    }
    let csv = fs::read_to_string(dir.join("runs.csv")).expect("runs.csv");
    for method in [
        "area",
        "solid-angle",
        "projected",
        "hemicube",
        "jacobi",
        "gauss-seidel",
        "cg",
        "southwell",
        "hierarchical",
    ] {
        assert!(
            csv.lines().any(|l| l.starts_with(&format!("{method},"))),
            "no {method} row"
        );
    }
    let md = fs::read_to_string(dir.join("report.md")).expect("report.md");
    assert!(md.contains("## Findings") && md.contains("error-vs-time.png"));

    // Recompute two rows independently: projected at 256 samples, hemicube R = 16 with 4 points.
    let exact = howell::parallel_rectangles(1.0, 1.0, 1.0);
    let sc = load("parallel-squares");
    let tracer = Tracer::new(&sc).expect("embree");
    let est = build_estimator(
        Method::Projected,
        &sc,
        &tracer,
        &EstimatorSettings::new(256, 0),
    )
    .expect("estimator");
    let (f, _) = compute(&sc, est.as_ref(), &|| {});
    let r = row(&csv, "projected", "256", "");
    let (max, rms) = errors(&f, exact);
    assert!(
        close(cell(&r, "f_max"), max),
        "projected f_max {} vs {max}",
        cell(&r, "f_max")
    );
    assert!(
        close(cell(&r, "f_rms"), rms),
        "projected f_rms {} vs {rms}",
        cell(&r, "f_rms")
    );
    // Equal areas: the area-weighted error is the mean of the two rows' errors.
    let aw = (f64::from(f.get(0, 1)) - f64::from(exact as f32)).abs() / 2.0
        + (f64::from(f.get(1, 0)) - f64::from(exact as f32)).abs() / 2.0;
    assert!(close(cell(&r, "f_area_weighted"), aw));

    let h = HemicubeOptions {
        resolution: 16,
        samples: 4,
        weighting: Weighting::Delta,
        rotate: false,
        seed: 0,
    };
    let (f, _) = compute_hemicube(&sc, &h, &|| {}).expect("hemicube");
    let r = row(&csv, "hemicube", "16", "4");
    let (max, rms) = errors(&f, exact);
    assert!(
        close(cell(&r, "f_max"), max),
        "hemicube f_max {} vs {max}",
        cell(&r, "f_max")
    );
    assert!(
        close(cell(&r, "f_rms"), rms),
        "hemicube f_rms {} vs {rms}",
        cell(&r, "f_rms")
    );
}

fn options(fallback: &Path) -> ReportOptions {
    ReportOptions {
        budget: 0.2,
        patch_size: None,
        seed: 0,
        reference_samples: 64,
        fallback_dir: fallback.to_path_buf(),
        images: ImageOptions {
            width: 8,
            height: 8,
            reference_spp: Some(16),
            budget: 0.01,
        },
    }
}

#[test]
fn reference_cache_is_reused_and_invalidated_by_a_scene_change() {
    let tmp = tempfile::tempdir().expect("temp dir");
    for ext in ["obj", "mtl"] {
        fs::copy(
            scene_path("unit-box").with_extension(ext),
            tmp.path().join(format!("unit-box.{ext}")),
        )
        .expect("copy");
    }
    let obj = tmp.path().join("unit-box.obj");
    let o = options(&tmp.path().join("out"));
    let first = report::run(&obj, &o, &mut |_| {}).expect("first report");
    let ReferenceSource::Computed { path } = first.reference.source.clone() else {
        panic!("first run should compute: {:?}", first.reference.source);
    };
    assert_eq!(path.parent(), Some(tmp.path()), "cache beside the scene");
    let mtime = fs::metadata(&path)
        .and_then(|m| m.modified())
        .expect("mtime");

    let second = report::run(&obj, &o, &mut |_| {}).expect("second report");
    assert_eq!(
        second.reference.source,
        ReferenceSource::Cached { path: path.clone() }
    );
    assert_eq!(
        fs::metadata(&path)
            .and_then(|m| m.modified())
            .expect("mtime"),
        mtime
    );
    assert_eq!(second.reference.hash, first.reference.hash);

    let mtl = tmp.path().join("unit-box.mtl");
    let text = fs::read_to_string(&mtl).expect("mtl");
    fs::write(&mtl, text.replacen("Kd 0.5", "Kd 0.4", 1)).expect("edit mtl");
    let third = report::run(&obj, &o, &mut |_| {}).expect("third report");
    let ReferenceSource::Computed { path: new } = third.reference.source.clone() else {
        panic!(
            "a changed scene must recompute: {:?}",
            third.reference.source
        );
    };
    assert_ne!(new, path);
    assert_ne!(third.reference.hash, first.reference.hash);

    // A different setting (the seed) is a different reference too.
    let other = report::run(
        &obj,
        &ReportOptions {
            seed: 1,
            ..o.clone()
        },
        &mut |_| {},
    )
    .expect("seed 1");
    assert!(matches!(
        other.reference.source,
        ReferenceSource::Computed { .. }
    ));
}

#[test]
fn bad_budget_and_out_dir_are_clear_errors_with_nothing_written() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scene = scene_path("parallel-squares");
    for budget in ["0", "-1", "nan"] {
        let dir = tmp.path().join(format!("b{budget}"));
        let o = run_cli(
            &[
                "report",
                scene.to_str().unwrap(),
                "--budget",
                budget,
                "--out",
                dir.to_str().unwrap(),
            ],
            &[],
        );
        assert!(!o.status.success());
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("budget"),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(!dir.exists(), "nothing written for --budget {budget}");
    }
    let file = tmp.path().join("a-file");
    fs::write(&file, b"x").expect("write");
    let o = run_cli(
        &[
            "report",
            scene.to_str().unwrap(),
            "--budget",
            "1",
            "--out",
            file.to_str().unwrap(),
        ],
        &[],
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("directory"));
}

/// The `hierarchical` series: on the Cornell box at 200 mm patches (every patch one element
/// of the hierarchy, so both solve for the same unknowns) its B error against the full
/// matrix's falls as ε falls, and is the area-weighted relative error computed here by hand.
#[test]
fn hierarchical_series_error_shrinks_with_epsilon() {
    use radiosity::tools::report::hierarchical::{measure, EPSILONS};
    use radiosity::tools::report::metrics::Truth;
    let scene = radiosity::scene::load(
        &scene_path("cornell-box"),
        &radiosity::scene::LoadOptions {
            patch_size: Some(200.0),
        },
    )
    .expect("loads");
    let (reference, _) = crate::support::method_form_factors(&scene, Method::Auto, 1024, 7);
    let truth = Truth::new(&scene, &reference).expect("reference solves");
    let tracer = Tracer::new(&scene).expect("embree");
    let (first, _) = measure(&scene, &tracer, &truth, 0, EPSILONS[0]).expect("runs");
    let (last, _) = measure(&scene, &tracer, &truth, 0, 1e-3).expect("runs");
    assert_eq!(
        (first.method.as_str(), first.parameter),
        ("hierarchical", "epsilon")
    );
    assert!(first.errors.f_rms.is_nan() && first.rays > 0);

    // The same error, by hand, from an independent run at the first ε.
    let settings = radiosity::hierarchical::Settings {
        epsilon: EPSILONS[0],
        min_element: f32::MAX,
        abs_tol: 0.0,
        rel_tol: 1e-10,
        ..radiosity::hierarchical::Settings::for_scene(&scene)
    };
    let b = radiosity::hierarchical::solve_scene(&scene, Some(&tracer), &settings)
        .expect("runs")
        .face_radiosity();
    let (mut num, mut den) = (0.0, 0.0);
    for ((p, bh), br) in scene.patches.iter().zip(&b).zip(&truth.b) {
        for (h, r) in bh.iter().zip(br) {
            num += p.area * (h - r).abs();
            den += p.area * r;
        }
    }
    assert!(
        close(first.errors.b_area_weighted_rel, num / den),
        "{first:?}"
    );

    // ε = 0.1 lets each link carry a tenth of what its receiver gets: under a per cent here
    // (0.65 % measured). At ε = 1e-3 what is left is mostly the two estimators' visibility
    // sampling (16 rays per occluded link against 1,024 point pairs), a few tenths of a per
    // cent (0.35 % at 150 mm with 64 rays in tests/hierarchical.rs). A smaller ε must cut
    // the error; an error above 1 % at ε = 1e-3 would mean the refinement is not converging.
    let (e0, e1) = (
        first.errors.b_area_weighted_rel,
        last.errors.b_area_weighted_rel,
    );
    assert!(e0 < 0.03 && e1 < e0 && e1 < 0.01, "{e0} -> {e1}");
}

/// The named cells of every row of `csv` whose first cell is `method`.
fn rows_of(csv: &str, method: &str) -> Vec<Vec<(String, String)>> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|c| c[0] == method)
        .map(|c| {
            header
                .iter()
                .zip(c)
                .map(|(h, c)| (h.to_string(), c.to_string()))
                .collect()
        })
        .collect()
}

/// RMS over lit pixels of the relative standard error of the luminance, computed here from
/// the image's own layers (Rec. 709 weights; a sum of the channels' errors, as the path
/// tracer bounds the luminance's).
fn floor_by_hand(value: &[[f32; 3]], stderr: &[[f32; 3]]) -> f64 {
    let y = |v: &[f32; 3]| {
        0.2126 * f64::from(v[0]) + 0.7152 * f64::from(v[1]) + 0.0722 * f64::from(v[2])
    };
    let rel: Vec<f64> = value
        .iter()
        .zip(stderr)
        .filter(|(v, _)| y(v) > 0.0)
        .map(|(v, s)| y(s) / y(v))
        .collect();
    (rel.iter().map(|r| r * r).sum::<f64>() / rel.len() as f64).sqrt()
}

/// The image panel from the command line: the reference's samples and noise printed, a row
/// for it and for each method in `image-runs.csv` (the first setting of each, which always
/// runs), its noise floor the one its EXR's `stderr` layer gives, and both methods' curves
/// and the floor in the figure.
#[test]
fn image_panel_has_the_reference_noise_and_both_methods_in_its_rows_and_plot() {
    let tmp = tempfile::tempdir().expect("temp dir");
    for ext in ["obj", "mtl", "reference.json"] {
        let name = format!("parallel-squares.{ext}");
        fs::copy(
            scene_path("parallel-squares").with_file_name(&name),
            tmp.path().join(&name),
        )
        .expect("copy");
    }
    let dir = tmp.path().join("rep");
    let obj = tmp.path().join("parallel-squares.obj");
    let o = run_cli(
        &[
            "report",
            obj.to_str().unwrap(),
            "--budget",
            "0.2",
            "--image-width",
            "32",
            "--image-height",
            "24",
            "--reference-spp",
            "64",
            "--image-budget",
            "0.001",
            "--out",
            dir.to_str().unwrap(),
            "--quiet",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("image ref    path traced 32x24 at 64 samples per pixel")
            && stdout.contains("noise floor"),
        "{stdout}"
    );
    let csv = fs::read_to_string(dir.join("image-runs.csv")).expect("image-runs.csv");
    let reference = rows_of(&csv, "pathtrace");
    assert_eq!(reference.len(), 1, "{csv}");
    assert_eq!(reference[0][2].1, "64");
    // The floor in the table is the one the written reference's error bars give.
    let image = read_image(&dir.join("image-reference.exr")).expect("reference EXR");
    assert_eq!((image.width, image.height), (32, 24));
    let by_hand = floor_by_hand(&image.value, image.stderr.as_deref().expect("stderr layer"));
    let floor = cell(&reference[0], "pixel_rms_rel");
    assert!(
        (floor - by_hand).abs() <= 1e-9 * by_hand && floor > 0.0,
        "{floor} vs {by_hand}"
    );
    // A budget shorter than any bake: each method's first setting, and only that.
    let matrix = rows_of(&csv, "matrix");
    let hierarchy = rows_of(&csv, "hierarchical");
    assert_eq!((matrix.len(), hierarchy.len()), (1, 1), "{csv}");
    assert_eq!(
        (matrix[0][1].1.as_str(), matrix[0][2].1.as_str()),
        ("patch-fraction", "2")
    );
    assert_eq!(
        (hierarchy[0][1].1.as_str(), hierarchy[0][2].1.as_str()),
        ("epsilon", "1")
    );
    for row in [&matrix[0], &hierarchy[0]] {
        let (rms, excess) = (cell(row, "pixel_rms_rel"), cell(row, "pixel_excess_rel"));
        // The floor comes out in quadrature.
        assert!(
            (excess * excess + floor * floor - rms * rms).abs() <= 1e-9 * rms * rms,
            "{row:?}"
        );
        assert!(cell(row, "seconds") > 0.0 && cell(row, "elements") >= 2.0);
        assert!((cell(row, "ratio") - 1.0).abs() < 0.2, "{row:?}");
    }
    let svg = fs::read_to_string(dir.join("image-error-vs-time.svg")).expect("svg");
    for name in [
        "matrix (patch-fraction)",
        "hierarchical (epsilon)",
        "reference noise (64 spp)",
    ] {
        assert!(svg.contains(name), "no {name} in the figure");
    }
    let md = fs::read_to_string(dir.join("report.md")).expect("report.md");
    assert!(
        md.contains("## Per-pixel error against a path-traced reference")
            && md.contains("| pathtrace | spp=64 |")
            && md.contains("image-error-vs-time.png"),
        "{md}"
    );
}

fn small_reference(scene: &str, spp: u32, seed: u64) -> ImageReference {
    let options = ImageOptions {
        width: 32,
        height: 32,
        reference_spp: Some(spp),
        budget: 1.0,
    };
    image_reference::trace(&scene_path(scene), &options, seed).expect("traces")
}

/// Two independent references differ per pixel by their two noises in quadrature: the floor
/// the panel draws is the error an exact image would measure. On the Cornell box at 32 × 32
/// and 512 samples per pixel (a floor near 8 % each) four pairs of seeds measured 0.96–1.04×
/// the prediction. The RMS over ~1,000 pixels of a noise whose square has a relative spread
/// of about √2 per pixel is uncertain by about √2/√1000 ≈ 4.5 %, so 20 % either way is over
/// 4 standard deviations: it fails a floor off by a factor, not by chance. (The prediction is
/// first order in the noise: at 128 samples, a floor near 15 %, one pair of four measured
/// 2.8×, a dark pixel's noisy denominator.)
#[test]
fn the_noise_floor_predicts_the_difference_of_two_independent_references() {
    let (a, b) = (
        small_reference("cornell-box", 512, 0),
        small_reference("cornell-box", 512, 1),
    );
    let (n, rms) = report::image_errors::pixel_rms_rel(a.radiance(), b.radiance());
    let predicted = (a.floor.pixel_rms_rel.powi(2) + b.floor.pixel_rms_rel.powi(2)).sqrt();
    assert!(n > 1000, "{n} lit pixels");
    let ratio = rms / predicted;
    assert!(
        (0.8..1.2).contains(&ratio),
        "measured {rms}, predicted {predicted}"
    );
    // An image compared with itself has no error at all.
    assert_eq!(
        report::image_errors::pixel_rms_rel(a.radiance(), a.radiance()).1,
        0.0
    );
}

/// More effort buys per-pixel accuracy with the full matrix on the parallel squares, whose
/// receiver's radiosity falls from its centre to its corners (point form factor 0.24 at the
/// centre against about 0.14 at a corner), so patch-sized constants cannot show it: four
/// patches a face (fraction 2) against 64 (fraction 8). Measured with the reference's floor
/// taken out: 9.7 % to 4.5 %; half again (0.7×) is the bound, far outside the reference's
/// noise, which is common to both runs. The hierarchy's default bake gathers the direct light
/// at every pixel, so its coarsest setting (ε = 1, 8 elements) already beats the coarse
/// matrix by the same margin (measured 4.2 %, its own gather's noise).
#[test]
fn per_pixel_error_falls_with_matrix_effort_and_the_gather_beats_a_coarse_matrix() {
    let reference = small_reference("parallel-squares", 256, 0);
    let path = scene_path("parallel-squares");
    let error = |method, value| {
        measure_one(&path, &reference, method, value, 0)
            .expect("bake")
            .errors
            .pixel_excess_rel
    };
    let (coarse, fine) = (
        error(ImageMethod::Matrix, 2.0),
        error(ImageMethod::Matrix, 8.0),
    );
    assert!(fine < 0.7 * coarse, "matrix: {coarse} -> {fine}");
    let gathered = error(ImageMethod::Hierarchical, 1.0);
    assert!(
        gathered < 0.7 * coarse,
        "hierarchy at ε = 1: {gathered} against the coarse matrix's {coarse}"
    );
}
