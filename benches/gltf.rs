//! Criterion bench: writing the baked mesh as GLB for the generated city at 22k faces.
//!
//! `cargo bench --bench gltf`. The city (`radiosity generate city --patches 22005`, seed 0)
//! is written as OBJ to a temporary folder and loaded; its radiosity is a smooth synthetic
//! field (the writer's cost does not depend on the values). Each iteration writes the GLB
//! with smooth-shading vertex sharing, atomically; the file size is printed once.

// Tests, benches and examples may use std's transcendental functions: they compute
// independent answers, not the engine's output (clippy.toml bans them in the library).
#![allow(clippy::disallowed_methods)]

use criterion::{criterion_group, criterion_main, Criterion};
use radiosity::output::{write_gltf, GltfInput};
use radiosity::scene::{self, LoadOptions};
use radiosity::tools::generate::{generate, SceneKind};

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let obj = dir.path().join("city.obj");
    generate(SceneKind::City, 22_005, 0)
        .write_obj(&obj, "bench")
        .expect("write the city");
    let scene = scene::load(&obj, &LoadOptions::default()).expect("load the city");
    let b: Vec<[f64; 3]> = scene
        .patches
        .iter()
        .map(|p| {
            let v = 1.0 + 0.5 * (p.centroid.x * 0.01).sin() as f64;
            [v, 0.9 * v, 0.8 * v]
        })
        .collect();
    let out = dir.path().join("city.glb");
    let input = GltfInput {
        radiosity: &b,
        smooth: true,
        exposure: 0.5,
        attributes: &[],
        camera: None,
    };
    write_gltf(&out, &scene, &input).expect("write");
    let size = std::fs::metadata(&out).expect("glb").len();
    println!(
        "city: {} faces, {} patches, GLB {:.2} MB",
        scene.patches.len(),
        scene.patches.len(),
        size as f64 / 1e6
    );
    let mut g = c.benchmark_group(format!("gltf city {} patches", scene.patches.len()));
    g.sample_size(10);
    g.bench_function("write GLB (smooth)", |bench| {
        bench.iter(|| write_gltf(&out, &scene, &input).expect("write"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
