//! Criterion bench: hemicube rows (patches) per second at R = 64, 128, 256 on the Cornell box.
//!
//! `cargo bench --bench hemicube`. The box is split to 100 mm patches (a few hundred); each
//! iteration computes 32 rows, one hemicube at each patch's centroid, on one thread, so
//! the throughput is patches per second per core.

// Tests, benches and examples may use std's transcendental functions: they compute
// independent answers, not the engine's output (clippy.toml bans them in the library).
#![allow(clippy::disallowed_methods)]

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use radiosity::formfactor::hemicube::HemicubePass;
use radiosity::formfactor::HemicubeOptions;
use radiosity::scene::{self, LoadOptions};

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.obj");
    let scene = scene::load(
        &path,
        &LoadOptions {
            patch_size: Some(100.0),
        },
    )
    .expect("cornell box");
    let n = scene.patches.len();
    let rows: Vec<usize> = (0..n).step_by((n / 32).max(1)).take(32).collect();
    let mut g = c.benchmark_group(format!("cornell {n} patches"));
    g.sample_size(10);
    g.throughput(Throughput::Elements(rows.len() as u64));
    for r in [64, 128, 256] {
        let options = HemicubeOptions {
            resolution: r,
            ..HemicubeOptions::default()
        };
        let pass = HemicubePass::new(&scene, &options).expect("valid options");
        let mut buffers = pass.buffers();
        g.bench_function(format!("hemicube rows R = {r}"), |b| {
            b.iter(|| {
                rows.iter()
                    .map(|&i| pass.row(i, &mut buffers).len())
                    .sum::<usize>()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
