//! Criterion benches of the engine's kernels with fixed seeds: the ray kernel (single rays
//! against packets of 4, 8 and 16), one form factor pair per estimator, one hemicube and one
//! solver iteration, all on the Cornell box.
//!
//! `cargo bench --bench kernels -- --warm-up-time 1 --measurement-time 3`. Figures and the
//! machine they came from: `docs/performance.md`.

// Tests, benches and examples may use std's transcendental functions: they compute
// independent answers, not the engine's output (clippy.toml bans them in the library).
#![allow(clippy::disallowed_methods)]

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use radiosity::formfactor::hemicube::HemicubePass;
use radiosity::formfactor::{
    build_estimator, compute, cull, EstimatorSettings, HemicubeOptions, Method, PairCull,
};
use radiosity::raytrace::{Packet16, Packet4, Packet8, RayPacket, RayScene, Segment, Tracer};
use radiosity::scene::{self, LoadOptions, Scene};
use radiosity::solve::{GaussSeidel, Jacobi, SolveParams, Solver, Start, System};

fn cornell(patch_size: f32) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.obj");
    let opts = LoadOptions {
        patch_size: Some(patch_size),
    };
    scene::load(&path, &opts).expect("cornell box")
}

/// Every 97th pair that passes culling, at most `count`.
fn pairs(scene: &Scene, count: usize) -> Vec<(usize, usize)> {
    let n = scene.patches.len();
    (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .filter(|&(i, j)| i != j && cull(&scene.patches[i], &scene.patches[j]) == PairCull::Keep)
        .step_by(97)
        .take(count)
        .collect()
}

fn rays(c: &mut Criterion) {
    let scene = cornell(30.0);
    let tracer = Tracer::new(&scene).expect("embree");
    let est = build_estimator(
        Method::Area,
        &scene,
        &tracer,
        &EstimatorSettings::new(64, 0),
    )
    .expect("area");
    // The area estimator's own rays for a spread of pairs (coherent within a pair).
    let mut segs: Vec<Segment> = Vec::new();
    for (i, j) in pairs(&scene, 256) {
        est.segments(i, j, &mut segs);
    }
    let rs = tracer.ray_scene();
    let mut g = c.benchmark_group("ray kernel");
    g.throughput(Throughput::Elements(segs.len() as u64));
    g.bench_function("rtcOccluded1", |b| {
        b.iter(|| {
            segs.iter()
                .filter(|s| rs.occluded(s.origin, s.dir, s.tnear, s.tfar))
                .count()
        })
    });
    bench_packets::<Packet4>(&mut g, "rtcOccluded4", rs, &segs);
    bench_packets::<Packet8>(&mut g, "rtcOccluded8", rs, &segs);
    bench_packets::<Packet16>(&mut g, "rtcOccluded16", rs, &segs);
    g.finish();
}

/// `segs` cast in packets of `P::WIDTH`, each filled in the timed loop (as the engine does).
fn bench_packets<P: RayPacket>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    rs: &RayScene,
    segs: &[Segment],
) {
    g.bench_function(name, |b| {
        let mut p = P::empty();
        b.iter(|| {
            segs.chunks(P::WIDTH)
                .map(|c| {
                    p.clear();
                    for s in c {
                        p.push(s.origin, s.dir, s.tnear, s.tfar);
                    }
                    rs.occluded_packet(&mut p).count_ones()
                })
                .sum::<u32>()
        })
    });
}

fn estimators(c: &mut Criterion) {
    let scene = cornell(30.0);
    let tracer = Tracer::new(&scene).expect("embree");
    let pairs = pairs(&scene, 500);
    let mut g = c.benchmark_group("estimator per pair");
    g.sample_size(10);
    g.throughput(Throughput::Elements(pairs.len() as u64));
    for (method, samples) in [
        (Method::Area, 64),
        (Method::Projected, 64),
        (Method::Auto, 64),
        (Method::Analytic, 0),
    ] {
        let s = EstimatorSettings::new(samples, 0);
        let est = build_estimator(method, &scene, &tracer, &s).expect("estimator");
        g.bench_function(format!("{method} ({samples} samples)"), |b| {
            b.iter(|| {
                pairs
                    .iter()
                    .map(|&(i, j)| est.estimate(i, j).value)
                    .sum::<f64>()
            })
        });
    }
    g.finish();
}

fn hemicube(c: &mut Criterion) {
    let scene = cornell(100.0);
    let options = HemicubeOptions::default();
    let pass = HemicubePass::new(&scene, &options).expect("valid options");
    let mut buffers = pass.buffers();
    let mut g = c.benchmark_group("hemicube");
    g.sample_size(20);
    g.throughput(Throughput::Elements(1));
    g.bench_function(format!("one hemicube R = {}", options.resolution), |b| {
        b.iter(|| pass.row(7, &mut buffers).len())
    });
    g.finish();
}

fn solvers(c: &mut Criterion) {
    let scene = cornell(60.0);
    let tracer = Tracer::new(&scene).expect("embree");
    let est = build_estimator(
        Method::Area,
        &scene,
        &tracer,
        &EstimatorSettings::new(16, 0),
    )
    .expect("area");
    let (f, _) = compute(&scene, est.as_ref(), &|| {});
    let area: Vec<f64> = scene.patches.iter().map(|p| p.area).collect();
    let rho: Vec<f64> = scene
        .patches
        .iter()
        .map(|p| p.reflectance[1] as f64)
        .collect();
    let e: Vec<f64> = scene.patches.iter().map(|p| p.emission[1] as f64).collect();
    let sys = System::new(&f, &area, &rho, &e);
    let params = SolveParams {
        abs_tol: 0.0,
        rel_tol: 0.0,
        max_iters: 1,
        start: Start::Emission,
    };
    let mut g = c.benchmark_group(format!(
        "one solver iteration ({} patches, {} nonzero)",
        f.n(),
        f.nnz()
    ));
    for solver in [&Jacobi as &dyn Solver, &GaussSeidel] {
        g.bench_function(solver.name(), |b| {
            b.iter(|| solver.solve(&sys, &params, &mut |_| {}).is_ok())
        });
    }
    g.finish();
}

criterion_group!(benches, rays, estimators, hemicube, solvers);
criterion_main!(benches);
