//! Criterion benches: raw occlusion rays and area-to-area form factor pairs on the Cornell box.
//!
//! `cargo bench --bench formfactors`. Throughput is reported per element (rays, pairs).

// Tests, benches and examples may use std's transcendental functions: they compute
// independent answers, not the engine's output (clippy.toml bans them in the library).
#![allow(clippy::disallowed_methods)]

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glam::Vec3;
use radiosity::formfactor::{cull, AreaSampling, Estimator, PairCull};
use radiosity::raytrace::Tracer;
use radiosity::sampling::{sobol4, PolygonSampler};
use radiosity::scene::{self, LoadOptions, Scene};

fn cornell(patch_size: f32) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.obj");
    scene::load(
        &path,
        &LoadOptions {
            patch_size: Some(patch_size),
        },
    )
    .expect("cornell box")
}

/// Point pairs between visible patch pairs, as the form factor pass would make them.
fn segments(scene: &Scene, count: usize) -> Vec<(Vec3, Vec3, Vec3, Vec3)> {
    let samplers: Vec<_> = scene
        .patches
        .iter()
        .map(|p| PolygonSampler::new(&p.vertices))
        .collect();
    let n = scene.patches.len();
    let mut out = Vec::with_capacity(count);
    let mut k = 0u32;
    while out.len() < count {
        let (i, j) = ((k as usize * 7919) % n, (k as usize * 104_729 + 1) % n);
        k += 1;
        let (pi, pj) = (&scene.patches[i], &scene.patches[j]);
        if i == j || cull(pi, pj) != PairCull::Keep {
            continue;
        }
        let u = sobol4(k % (1 << 16), 3);
        out.push((
            samplers[i].sample([u[0], u[1]]),
            pi.normal,
            samplers[j].sample([u[2], u[3]]),
            pj.normal,
        ));
    }
    out
}

fn bench(c: &mut Criterion) {
    let scene = cornell(30.0);
    let tracer = Tracer::new(&scene).expect("embree");
    let rays = segments(&scene, 1 << 14);
    let mut g = c.benchmark_group("cornell");
    g.throughput(Throughput::Elements(rays.len() as u64));
    g.bench_function("occluded1 rays", |b| {
        b.iter(|| {
            rays.iter()
                .filter(|(x, nx, y, ny)| tracer.occluded(*x, *nx, *y, *ny))
                .count()
        })
    });
    let est = AreaSampling::new(&scene, &tracer, 64, 0);
    let pairs: Vec<(usize, usize)> = (0..scene.patches.len())
        .flat_map(|i| (0..scene.patches.len()).map(move |j| (i, j)))
        .filter(|&(i, j)| i != j && cull(&scene.patches[i], &scene.patches[j]) == PairCull::Keep)
        .step_by(97)
        .take(2000)
        .collect();
    g.throughput(Throughput::Elements(pairs.len() as u64));
    g.bench_function("area pairs (64 samples)", |b| {
        b.iter(|| {
            pairs
                .iter()
                .map(|&(i, j)| est.estimate(i, j).value)
                .sum::<f64>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
