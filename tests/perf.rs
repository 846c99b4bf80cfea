//! Work a scene does not need (ARCHITECTURE.md §4): each omission is counted and changes no result.

use radiosity::formfactor::{
    all_shafts_empty, build_estimator, build_estimator_without_tracer, compute, compute_rows,
    needs_tracer, AreaSampling, EstimatorSettings, Method, SampleBudget, TargetError,
};
use radiosity::raytrace::Tracer;
use radiosity::scene::{self, LoadOptions};
use radiosity::solve::{solve_rgb, GaussSeidel, Jacobi, SolveParams, Solver};
use radiosity::tools::stress::scenes;

use crate::support::{howell, load, scene_path};

#[test]
fn an_empty_convex_box_is_solved_without_an_embree_scene_and_the_same_values() {
    let scene = load("unit-box");
    assert!(all_shafts_empty(&scene));
    assert!(!needs_tracer(Method::Auto, &scene));
    assert!(needs_tracer(Method::Projected, &scene));
    let s = EstimatorSettings::new(64, 0);
    let lazy = build_estimator_without_tracer(Method::Auto, &scene, &s).expect("auto");
    let (m, stats) = compute(&scene, lazy.as_ref(), &|| {});
    assert!(!stats.embree_scene);
    assert_eq!((stats.rays, stats.unoccluded_without_rays), (0, 30));
    assert_eq!(stats.assumed_unoccluded, 0);

    let tracer = Tracer::new(&scene).expect("embree");
    let full = build_estimator(Method::Auto, &scene, &tracer, &s).expect("auto");
    let (m2, stats2) = compute(&scene, full.as_ref(), &|| {});
    assert!(stats2.embree_scene);
    assert_eq!(m, m2);
    // And the values are Howell's: one opposed face, four adjacent ones.
    let opposed = howell::parallel_rectangles(1.0, 1.0, 1.0);
    let adjacent = howell::perpendicular_rectangles(1.0, 1.0, 1.0);
    let near = |v: f64| (v - opposed).abs() < 1e-6;
    let row: Vec<f64> = (1..6).map(|j| m.get(0, j) as f64).collect();
    assert_eq!(row.iter().filter(|&&v| near(v)).count(), 1, "{row:?}");
    assert!(
        row.iter().all(|&v| near(v) || (v - adjacent).abs() < 1e-6),
        "{row:?}"
    );
    // A method that casts rays refuses to run without a tracer.
    assert!(build_estimator_without_tracer(Method::Projected, &scene, &s).is_err());
}

#[test]
fn a_blocker_makes_auto_need_the_embree_scene() {
    let scene = load("blocked-squares");
    assert!(!all_shafts_empty(&scene));
    assert!(needs_tracer(Method::Auto, &scene));
    assert!(!needs_tracer(Method::Analytic, &scene));
}

#[test]
fn the_cli_says_when_no_embree_scene_was_built() {
    let box_path = scene_path("unit-box");
    let out = crate::support::run_cli(&["formfactors", box_path.to_str().unwrap(), "--quiet"], &[]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("no scene built"), "{text}");
    let blocked = scene_path("blocked-squares");
    let out = crate::support::run_cli(&["formfactors", blocked.to_str().unwrap(), "--quiet"], &[]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && !text.contains("no scene built"),
        "{text}"
    );
}

#[test]
fn black_rows_left_out_give_exactly_the_same_radiosity() {
    let opts = LoadOptions {
        patch_size: Some(150.0),
    };
    let scene = scene::load(&scene_path("cornell-box"), &opts).expect("cornell");
    let black: Vec<bool> = scene
        .patches
        .iter()
        .map(|p| p.reflectance.iter().all(|&r| r == 0.0))
        .collect();
    let n_black = black.iter().filter(|&&b| b).count() as u64;
    assert!(n_black > 0, "the Cornell light is black");
    let tracer = Tracer::new(&scene).expect("embree");
    let est = build_estimator(
        Method::Area,
        &scene,
        &tracer,
        &EstimatorSettings::new(64, 1),
    )
    .expect("area");
    let (full, fs) = compute(&scene, est.as_ref(), &|| {});
    let (part, ps) = compute_rows(&scene, est.as_ref(), Some(&black), &|| {});
    assert_eq!((fs.rows_skipped, ps.rows_skipped), (0, n_black));
    assert!(ps.rays < fs.rays);
    for (i, &is_black) in black.iter().enumerate() {
        if is_black {
            assert_eq!(part.row_entries(i).count(), 0);
            assert!(full.row_entries(i).count() > 0);
        } else {
            let (a, b): (Vec<_>, Vec<_>) =
                (part.row_entries(i).collect(), full.row_entries(i).collect());
            assert_eq!(a, b, "row {i}");
        }
    }
    let area: Vec<f64> = scene.areas();
    let rho: Vec<[f64; 3]> = scene.reflectances();
    let e: Vec<[f64; 3]> = scene.emitted_radiosity();
    for solver in [&Jacobi as &dyn Solver, &GaussSeidel] {
        let p = SolveParams::default();
        let a = solve_rgb(&full, &area, &rho, &e, solver, &p, &mut |_, _| {}).expect("full");
        let b = solve_rgb(&part, &area, &rho, &e, solver, &p, &mut |_, _| {}).expect("part");
        assert_eq!(a.b, b.b, "{}", solver.name());
    }
}

#[test]
fn a_target_error_stops_pairs_early_within_the_error_bars() {
    let scene = scenes::parallel(1.0, 1.0, 1.0);
    let tracer = Tracer::new(&scene).expect("embree");
    let max = 1 << 16;
    let mut s = EstimatorSettings::new(0, 2);
    s.budget = SampleBudget {
        samples: 0,
        target: Some(TargetError::Absolute(1e-3)),
        min_samples: 64,
        max_samples: max,
    };
    let est = build_estimator(Method::Projected, &scene, &tracer, &s).expect("projected");
    let (m, stats) = compute(&scene, est.as_ref(), &|| {});
    assert_eq!((stats.target_pairs, stats.target_met), (2, 2));
    // Each sample casts at most one ray: far fewer than the budget were used.
    assert!(stats.rays < (max as u64) / 8, "{} rays", stats.rays);
    let fixed = build_estimator(
        Method::Projected,
        &scene,
        &tracer,
        &EstimatorSettings::new(max, 2),
    )
    .expect("projected");
    let (mf, fixed_stats) = compute(&scene, fixed.as_ref(), &|| {});
    assert!(fixed_stats.rays > 16 * stats.rays);
    let exact = howell::parallel_rectangles(1.0, 1.0, 1.0);
    for (i, j) in [(0, 1), (1, 0)] {
        let (a, b) = (m.entry(i, j).expect("a"), mf.entry(i, j).expect("b"));
        let bar = 3.0 * (a.stderr as f64).hypot(b.stderr as f64);
        assert!(((a.value - b.value) as f64).abs() <= bar, "{a:?} vs {b:?}");
        assert!((a.value as f64 - exact).abs() <= 3.0 * a.stderr as f64);
    }
}

#[test]
fn every_estimator_regenerates_exactly_the_rays_it_casts() {
    // bench replays these segments through raw Embree; they must be the pass's own rays.
    let scene = load("blocked-squares");
    let tracer = Tracer::new(&scene).expect("embree");
    for method in [Method::Area, Method::Projected, Method::Auto] {
        let s = EstimatorSettings::new(256, 5);
        let est = build_estimator(method, &scene, &tracer, &s).expect("estimator");
        let (_, stats) = compute(&scene, est.as_ref(), &|| {});
        let mut segs = Vec::new();
        let n = scene.patches.len();
        for i in 0..n {
            for j in (0..n).filter(|&j| j != i) {
                let (pi, pj) = (&scene.patches[i], &scene.patches[j]);
                if radiosity::formfactor::cull(pi, pj) == radiosity::formfactor::PairCull::Keep {
                    assert!(est.segments(i, j, &mut segs));
                }
            }
        }
        assert!(stats.rays > 0, "{method}");
        assert_eq!(segs.len() as u64, stats.rays, "{method}");
    }
}

#[test]
fn area_points_made_per_pair_give_the_cached_results_bit_for_bit() {
    // Beyond the cache limit each pair makes its points itself; the points, and so every
    // entry and error bar, must be exactly those of the precomputed sets.
    let scene = scene::load(
        &scene_path("cornell-box"),
        &LoadOptions {
            patch_size: Some(150.0),
        },
    )
    .expect("cornell box");
    let tracer = Tracer::new(&scene).expect("embree");
    let cached = AreaSampling::new(&scene, &tracer, 64, 3);
    let per_pair = AreaSampling::with_cache_limit(&scene, &tracer, 64, 3, 0);
    assert!(cached.points_cached() && !per_pair.points_cached());
    let (a, sa) = compute(&scene, &cached, &|| {});
    let (b, sb) = compute(&scene, &per_pair, &|| {});
    assert!(sa.rays > 0 && sa.rays == sb.rays);
    assert_eq!(a.nnz(), b.nnz());
    for i in 0..scene.patches.len() {
        assert_eq!(a.row(i), b.row(i), "row {i}");
    }
}

#[test]
fn the_bake_says_how_many_black_rows_it_left_out() {
    // The Cornell light is black (ρ = 0): bake computes no row for its patches and says so.
    let dir = tempfile::tempdir().expect("tempdir");
    let cornell = scene_path("cornell-box");
    let out = dir.path().join("c.exr");
    let o = crate::support::run_cli(
        &[
            "bake",
            cornell.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--patch-size",
            "150",
            "--samples",
            "16",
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
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}");
    let scene = scene::load(
        &cornell,
        &LoadOptions {
            patch_size: Some(150.0),
        },
    )
    .expect("cornell");
    let black = scene
        .patches
        .iter()
        .filter(|p| p.reflectance.iter().all(|&r| r == 0.0))
        .count();
    assert!(black > 0);
    assert!(
        text.contains(&format!(", {black} rows skipped (black)")),
        "{black} black patches: {text}"
    );
}
