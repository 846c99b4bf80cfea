//! Hierarchical radiosity against closed forms (two plates, the furnace) and against the full
//! form factor matrix on a small occluded scene.

use glam::Vec3;

use radiosity::formfactor::Method;
use radiosity::hierarchical::{solve_scene, GatherOperator, Settings};
use radiosity::raytrace::Tracer;
use radiosity::scene::{self, LoadOptions, Patch, Scene};
use radiosity::solve::{solve_rgb, true_residual, GaussSeidel, SolveParams, System};

use crate::support::{howell, method_form_factors, scene_path};

const PI: f32 = std::f32::consts::PI;

fn quad(id: u32, v: [Vec3; 4], rho: f32, radiance: f32) -> Patch {
    Patch::new(id, id, 0, v.to_vec(), [rho; 3], [radiance; 3]).expect("valid quad")
}

fn settings(scene: &Scene, epsilon: f64, min_element: f32) -> Settings {
    Settings {
        epsilon,
        min_element,
        rel_tol: 1e-9,
        ..Settings::for_scene(scene)
    }
}

/// A black emitter (E = 1) under a grey unit square 1 above: the square's radiosity is
/// exactly ρ F with F from Howell's C-11, however it is subdivided, since the exact pieces'
/// form factors add up to the whole one.
#[test]
fn two_plates_match_the_closed_form_at_every_refinement() {
    let (x, y, z) = (Vec3::X, Vec3::Y, Vec3::Z);
    let bottom = quad(0, [Vec3::ZERO, x, x + y, y], 0.0, 1.0 / PI);
    let top = quad(1, [z + y, z + x + y, z + x, z], 0.5, 0.0);
    let scene = Scene::from_patches(
        "plates",
        vec!["bottom".into(), "top".into()],
        vec![bottom, top],
    );
    let tracer = Tracer::new(&scene).expect("embree");
    let exact = 0.5 * howell::parallel_rectangles(1.0, 1.0, 1.0);
    for (eps, refined) in [(10.0, false), (1e-3, true)] {
        let sol = solve_scene(&scene, Some(&tracer), &settings(&scene, eps, 0.1)).expect("runs");
        let b = sol.face_radiosity()[1][0];
        assert!((b - exact).abs() < 1e-6, "eps {eps}: B {b} vs {exact}");
        assert_eq!(
            sol.elements.len() > 2,
            refined,
            "eps {eps}: {} elements",
            sol.elements.len()
        );
        // The black emitter gathers nothing.
        assert_eq!(sol.stats.black_receivers, 1);
        assert!((sol.face_radiosity()[0][0] - 1.0).abs() < 1e-6);
    }
}

/// The closed unit box with ρ = 0.5 and E = 1 on every face: B = E / (1 − ρ) = 2 everywhere.
#[test]
fn furnace_gives_e_over_one_minus_rho() {
    let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let faces = [
        [c(0., 0., 0.), c(0., 1., 0.), c(1., 1., 0.), c(1., 0., 0.)],
        [c(0., 0., 1.), c(1., 0., 1.), c(1., 1., 1.), c(0., 1., 1.)],
        [c(0., 0., 0.), c(1., 0., 0.), c(1., 0., 1.), c(0., 0., 1.)],
        [c(0., 1., 0.), c(0., 1., 1.), c(1., 1., 1.), c(1., 1., 0.)],
        [c(0., 0., 0.), c(0., 0., 1.), c(0., 1., 1.), c(0., 1., 0.)],
        [c(1., 0., 0.), c(1., 1., 0.), c(1., 1., 1.), c(1., 0., 1.)],
    ];
    let inward = |k: usize, v: [Vec3; 4]| {
        let p = quad(k as u32, v, 0.5, 1.0 / PI);
        let outward = (c(0.5, 0.5, 0.5) - p.centroid).dot(p.normal) < 0.0;
        match outward {
            true => quad(k as u32, [v[3], v[2], v[1], v[0]], 0.5, 1.0 / PI),
            false => p,
        }
    };
    let patches: Vec<Patch> = faces
        .iter()
        .enumerate()
        .map(|(k, v)| inward(k, *v))
        .collect();
    for p in &patches {
        // Inward-facing: the normal points to the box's centre.
        assert!((c(0.5, 0.5, 0.5) - p.centroid).dot(p.normal) > 0.0);
    }
    let objects = (0..6).map(|k| format!("f{k}")).collect();
    let scene = Scene::from_patches("furnace", objects, patches);
    let tracer = Tracer::new(&scene).expect("embree");
    for eps in [1e-2, 1e-3] {
        let sol = solve_scene(&scene, Some(&tracer), &settings(&scene, eps, 0.13)).expect("runs");
        let est = sol.error_estimate();
        let worst_face = sol
            .face_radiosity()
            .iter()
            .map(|b| (b[0] - 2.0).abs())
            .fold(0.0, f64::max);
        let worst_leaf = sol
            .leaves()
            .iter()
            .map(|&e| (sol.b.elements[e][0] - 2.0).abs())
            .fold(0.0, f64::max);
        // Every leaf within the run's own error bound, faces far tighter.
        assert!(
            worst_leaf <= est.all_bounces * sol.e_max,
            "eps {eps}: {worst_leaf} > {est:?}"
        );
        assert!(worst_face < 2.0 * eps, "eps {eps}: face error {worst_face}");
        // The box is closed: every leaf's links sum to 1 (the closure of each receiver's
        // links), so the radiosity is exact to the solve's tolerance at every ε.
        assert!(worst_leaf < 1e-6, "eps {eps}: {worst_leaf}");
        assert!(sol.stats.cluster_links == 0 || sol.links.len() > 6);
        // The last solve met the rule every solver shares: the true residual of the final
        // radiosity under its own operator, over elements and channels, within the tolerance.
        let op = GatherOperator {
            links: &sol.links,
            elements: &sol.elements,
            clusters: &sol.clusters,
            faces: &sol.faces,
        };
        let faces = sol.elements.items.iter().map(|el| el.face as usize);
        let rho: Vec<f64> = faces.clone().flat_map(|f| sol.faces.rho[f]).collect();
        let e: Vec<f64> = faces.flat_map(|f| sol.faces.e[f]).collect();
        let area = vec![1.0; e.len()];
        let sys = System::new(&op, &area, &rho, &e);
        let residual = true_residual(&sys, sol.b.elements.as_flattened());
        assert!(
            residual <= 1e-9 * sol.e_max,
            "eps {eps}: residual {residual:e}"
        );
    }
}

/// Area-weighted relative error of `b` against `reference` over the first channel.
fn relative_error(scene: &Scene, b: &[[f64; 3]], reference: &[[f64; 3]]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (k, p) in scene.patches.iter().enumerate() {
        for c in 0..3 {
            num += p.area * (b[k][c] - reference[k][c]).abs();
            den += p.area * reference[k][c].abs();
        }
    }
    num / den
}

/// The Cornell box with its blocks at a coarse patch size: with elements no smaller than the
/// patches, the hierarchy converges to the full matrix's answer as ε shrinks.
#[test]
fn cornell_box_approaches_the_full_matrix_as_epsilon_shrinks() {
    let scene = scene::load(
        &scene_path("cornell-box"),
        &LoadOptions {
            patch_size: Some(150.0),
        },
    )
    .expect("loads");
    let (f, _) = method_form_factors(&scene, Method::Auto, 256, 1);
    let area: Vec<f64> = scene.areas();
    let rho: Vec<[f64; 3]> = scene.reflectances();
    let e: Vec<[f64; 3]> = scene.emitted_radiosity();
    let params = SolveParams {
        abs_tol: 1e-9,
        rel_tol: 0.0,
        ..SolveParams::default()
    };
    let full = solve_rgb(&f, &area, &rho, &e, &GaussSeidel, &params, &mut |_, _| {})
        .expect("full solve")
        .b;
    let tracer = Tracer::new(&scene).expect("embree");
    let mut errors = Vec::new();
    for eps in [1e-1, 1e-2, 1e-5] {
        let s = Settings {
            rays: 64,
            ..settings(&scene, eps, 1e9)
        };
        let sol = solve_scene(&scene, Some(&tracer), &s).expect("runs");
        assert_eq!(sol.elements.len(), scene.patches.len(), "no face is split");
        errors.push(relative_error(&scene, &sol.face_radiosity(), &full));
    }
    // Measured: 0.60 %, 0.36 %, 0.29 % (ε relative to each receiver's light; with ε a
    // fraction of the brightest emission they were 19 %, 7.4 %, 0.35 %). What is left at
    // small ε is the two estimators' sampling of visibility (64 rays per occluded link here,
    // 256 point pairs for auto).
    assert!(errors[0] > errors[1] && errors[1] > errors[2], "{errors:?}");
    assert!(errors[0] < 0.02 && errors[2] < 0.005, "{errors:?}");
}

fn path_str(p: &std::path::Path) -> &str {
    p.to_str().expect("utf8 path")
}

/// `bake --method hierarchical` on the plates: one `--patches-out` row per input face (the
/// average of its leaves, matching the exact two-patch system to its ε), one per leaf in
/// `--leaves-out`, and the summary's counts.
#[test]
fn bake_hierarchical_writes_per_face_and_per_leaf_results() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (exr, faces, leaves) = (
        dir.path().join("p.exr"),
        dir.path().join("faces.json"),
        dir.path().join("leaves.csv"),
    );
    let scene = scene_path("parallel-squares");
    let o = crate::support::run_cli(
        &[
            "bake",
            path_str(&scene),
            "--method",
            "hierarchical",
            "--epsilon",
            "1e-4",
            "--min-element",
            "0.2",
            "--out",
            path_str(&exr),
            "--patches-out",
            path_str(&faces),
            "--leaves-out",
            path_str(&leaves),
            "--width",
            "16",
            "--height",
            "16",
            "--spp",
            "1",
            "--quiet",
        ],
        &[],
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains(" clusters"), "{out}");
    for word in [
        "elements", "links", "rays", "passes", "time", "memory", "error",
    ] {
        assert!(
            out.lines().any(|l| l.starts_with(word)),
            "no '{word}' line in\n{out}"
        );
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&faces).expect("faces")).expect("json");
    let rows = v["patches"].as_array().expect("rows");
    assert_eq!(rows.len(), 2);
    // Both plates ρ = 0.5, bottom E = π L_e = π: B_top = ρ F E / (1 − ρ² F²) for uniform plates; the
    // refined solution differs from that by the non-uniformity it resolves, well under 1 %.
    let f = howell::parallel_rectangles(1.0, 1.0, 1.0);
    let two_patch = std::f64::consts::PI * 0.5 * f / (1.0 - 0.25 * f * f);
    let top = rows[1]["radiosity"][0].as_f64().expect("number");
    assert!(
        (top - two_patch).abs() < 0.01 * two_patch,
        "{top} vs {two_patch}"
    );
    let leaf_rows = std::fs::read_to_string(&leaves)
        .expect("leaves")
        .lines()
        .count()
        - 1;
    assert!(leaf_rows > 2, "{leaf_rows} leaves");
}

#[test]
fn bake_hierarchical_refuses_a_bad_epsilon_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let exr = dir.path().join("p.exr");
    let scene = scene_path("parallel-squares");
    let o = crate::support::run_cli(
        &[
            "bake",
            path_str(&scene),
            "--method",
            "hierarchical",
            "--epsilon",
            "0",
            "--out",
            path_str(&exr),
            "--quiet",
        ],
        &[],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--epsilon"), "{err}");
    assert!(!exr.exists());
}

/// Same scene, settings and seed on one thread and on two: bit-identical radiosity.
#[test]
fn results_do_not_depend_on_the_thread_count() {
    let scene = scene::load(
        &scene_path("cornell-box"),
        &LoadOptions {
            patch_size: Some(150.0),
        },
    )
    .expect("loads");
    let tracer = Tracer::new(&scene).expect("embree");
    let s = settings(&scene, 0.1, 40.0);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| solve_scene(&scene, Some(&tracer), &s).expect("runs"))
    };
    let (one, two) = (run(1), run(2));
    assert!(
        one.elements.len() > scene.patches.len(),
        "some element is split"
    );
    assert_eq!(one.links.links(), two.links.links());
    assert_eq!(one.b.elements, two.b.elements);
}

/// A run whose estimate exceeds `--max-memory` is refused before refinement, naming the
/// estimate and what would fit, and writes nothing; under a limit above the estimate it runs
/// and its summary prints the estimate beside the measured peak. (Refinement's own stop at
/// the limit is tested in the library, where the estimate can be bypassed.)
#[test]
fn bake_hierarchical_refuses_to_outgrow_max_memory() {
    let dir = tempfile::tempdir().expect("tempdir");
    let exr = dir.path().join("p.exr");
    let scene = scene_path("parallel-squares");
    let run = |limit: &str, epsilon: &str| {
        crate::support::run_cli(
            &[
                "bake",
                path_str(&scene),
                "--min-element",
                "0.05",
                "--method",
                "hierarchical",
                "--epsilon",
                epsilon,
                "--max-memory",
                limit,
                "--out",
                path_str(&exr),
                "--width",
                "8",
                "--height",
                "8",
                "--spp",
                "1",
                "--quiet",
            ],
            &[],
        )
    };
    // Below what the program itself takes: nothing fits.
    let o = run("64K", "1e-4");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("needs an estimated")
            && err.contains("links")
            && err.contains("over --max-memory 64 KiB")
            && err.contains("no larger --epsilon fits"),
        "{err}"
    );
    assert!(!exr.exists());
    assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 0);
    let o = run("1G", "1e-4");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(exr.exists());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.lines().any(
            |l| l.starts_with("memory       peak") && l.contains("estimated before refinement")
        ),
        "{out}"
    );
}

/// The generated city at 2,537 faces (1,753 of them reflecting) at ε = 1e-4: about 2.8 M
/// links of 61 bytes with no face split (1,600 per face), so refused under 100 MiB before
/// refinement; ε = 3.16e-4 still needs about 115 MB, ε = 1e-3 about 73 MB, so 1e-3 is named
/// as fitting; nothing is written.
#[test]
fn bake_hierarchical_refuses_a_city_over_max_memory_and_names_an_epsilon_that_fits() {
    let dir = tempfile::tempdir().expect("tempdir");
    let obj = dir.path().join("city.obj");
    radiosity::tools::generate::generate(radiosity::tools::generate::SceneKind::City, 2500, 0)
        .write_obj(&obj, "# test city")
        .expect("written");
    let exr = dir.path().join("c.exr");
    let o = crate::support::run_cli(
        &[
            "bake",
            path_str(&obj),
            "--method",
            "hierarchical",
            "--epsilon",
            "1e-4",
            "--max-memory",
            "100M",
            "--out",
            path_str(&exr),
            "--quiet",
        ],
        &[],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("over --max-memory 100.0 MiB"), "{err}");
    let fit: f64 = err
        .split("would fit: --epsilon ")
        .nth(1)
        .and_then(|t| t.split(',').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no --epsilon that fits in {err}"));
    assert!((fit / 1e-3 - 1.0).abs() < 1e-3, "{err}");
    assert!(!exr.exists());
}
