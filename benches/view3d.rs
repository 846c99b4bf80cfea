//! Time and peak memory to read a 22k-surface `.vs3` case and to write View3D's dense
//! `out=0` file and the sparse form.
//!
//! `cargo bench --bench view3d`. The generated city (`radiosity generate city --patches
//! 22005`, seed 0) is written as a `.vs3` (one `S` line per patch, its own vertices) to a
//! temporary folder and read back. The matrix written is synthetic, 500 nonzero entries per
//! row (the writers' cost depends only on N and the number of nonzeros, not on the values).
//! Prints seconds, file sizes and the process's peak resident memory after each step.

// Tests, benches and examples may use std's transcendental functions: they compute
// independent answers, not the engine's output (clippy.toml bans them in the library).
#![allow(clippy::disallowed_methods)]

use std::fmt::Write as _;
use std::time::Instant;

use radiosity::matrix::surfaces::{SurfaceEntry, SurfaceGroups, SurfaceMatrix};
use radiosity::output::view3d::{write_sparse, write_view3d, Header, Selection};
use radiosity::scene::{self, vs3, LoadOptions};
use radiosity::tools::generate::{generate, SceneKind};

const NONZEROS_PER_ROW: usize = 500;

/// Peak resident set size of this process, in MiB.
fn peak_mib() -> f64 {
    radiosity::machine::peak_memory_bytes().map_or(f64::NAN, |b| b as f64 / f64::from(1 << 20))
}

fn main() {
    let dir = tempfile::tempdir().expect("tempdir");
    let obj = dir.path().join("city.obj");
    generate(SceneKind::City, 22_005, 0)
        .write_obj(&obj, "bench")
        .expect("write the city");
    let city = scene::load(&obj, &LoadOptions::default()).expect("load the city");
    let mut text = String::from("T generated city\nC encl=0 eps=1e-4\nF 3\n");
    let mut vertices = 0usize;
    let mut surfaces = 0usize;
    for p in &city.patches {
        for k in 1..p.vertices.len() - 1 {
            // Quads stay whole, larger polygons become a fan of triangles.
            let corners: Vec<_> = if p.vertices.len() == 4 {
                p.vertices.clone()
            } else {
                vec![p.vertices[0], p.vertices[k], p.vertices[k + 1]]
            };
            for v in &corners {
                vertices += 1;
                let _ = writeln!(text, "V {vertices} {} {} {}", v.x, v.y, v.z);
            }
            let first = vertices - corners.len() + 1;
            let ids: Vec<String> = (0..4)
                .map(|c| {
                    if c < corners.len() {
                        (first + c).to_string()
                    } else {
                        "0".into()
                    }
                })
                .collect();
            surfaces += 1;
            let _ = writeln!(text, "S {surfaces} {} 0 0 0.90 s{surfaces}", ids.join(" "));
            if p.vertices.len() == 4 {
                break;
            }
        }
    }
    text.push_str("End of data\n");
    let path = dir.path().join("city.vs3");
    std::fs::write(&path, &text).expect("write vs3");
    println!(
        "case         {} surfaces, {} vertices, {:.1} MB .vs3; peak {:.0} MiB before reading",
        surfaces,
        vertices,
        text.len() as f64 / 1e6,
        peak_mib()
    );
    drop(text);
    let t = Instant::now();
    let (case, scene) = vs3::read(&path, &LoadOptions::default()).expect("read vs3");
    println!(
        "read         {:.3} s ({} patches); peak {:.0} MiB",
        t.elapsed().as_secs_f64(),
        scene.patches.len(),
        peak_mib()
    );
    let groups = SurfaceGroups::view3d(&case, &scene);
    let n = groups.len();
    let rows: Vec<Vec<SurfaceEntry>> = (0..n)
        .map(|i| {
            let mut cols: Vec<u32> = (0..NONZEROS_PER_ROW)
                .map(|k| ((i as u64 * 2_654_435_761 + k as u64 * 40_503) % n as u64) as u32)
                .filter(|&j| j as usize != i)
                .collect();
            cols.sort_unstable();
            cols.dedup();
            cols.into_iter()
                .map(|j| SurfaceEntry {
                    j,
                    value: 1.0 / NONZEROS_PER_ROW as f64,
                    stderr: 1e-4,
                })
                .collect()
        })
        .collect();
    let nnz: usize = rows.iter().map(Vec::len).sum();
    let matrix = SurfaceMatrix {
        areas: scene.patches.iter().map(|p| p.area).collect(),
        rows,
    };
    println!(
        "matrix       {n} surfaces, {nnz} nonzeros (synthetic); peak {:.0} MiB",
        peak_mib()
    );
    let header = Header::default();
    let sparse = dir.path().join("city.txt");
    let t = Instant::now();
    write_sparse(&sparse, &header, &groups, &matrix, &Selection::default()).expect("sparse");
    let size = std::fs::metadata(&sparse).map_or(0, |m| m.len());
    println!(
        "sparse       {:.3} s, {:.1} MB; peak {:.0} MiB",
        t.elapsed().as_secs_f64(),
        size as f64 / 1e6,
        peak_mib()
    );
    let dense = dir.path().join("city.vf");
    let t = Instant::now();
    write_view3d(&dense, &header, &groups, &matrix, &Selection::default()).expect("dense");
    let size = std::fs::metadata(&dense).map_or(0, |m| m.len());
    println!(
        "dense        {:.3} s, {:.2} GB; peak {:.0} MiB",
        t.elapsed().as_secs_f64(),
        size as f64 / 1e9,
        peak_mib()
    );
}
