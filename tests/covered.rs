//! Covered area: patches partly inside other geometry gather on their open part only, and the
//! bake divides their rows by their open fraction, so no light is lost at contacts.
//!
//! The scene is a furnace: a closed room with two boxes resting on its floor and pushed into
//! each other, every face with ρ = 0.5 and the same emission `E`. Every point others can see
//! then has exactly `B = E/(1 − ρ)`, whatever the geometry; a patch half inside a box, with
//! its row summing to ½ before the correction, would show `E/(1 − ρ/2)` instead: a third
//! too dark.

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use radiosity::formfactor::covered::{covered_fractions, POINTS};
use radiosity::raytrace::Tracer;
use radiosity::scene::{load, LoadOptions};
use serde_json::Value;

use crate::support::run_cli;

/// OBJ text for `faces` (each a corner list, counter-clockwise seen from the front), one
/// object per group.
fn obj(groups: &[(&str, Vec<[[f32; 3]; 4]>)]) -> String {
    let mut s = String::from("mtllib furnace.mtl\nusemtl glow\n");
    let mut v = 0;
    for (name, faces) in groups {
        writeln!(s, "o {name}").unwrap();
        for f in faces {
            for c in f {
                writeln!(s, "v {} {} {}", c[0], c[1], c[2]).unwrap();
            }
            writeln!(s, "f {} {} {} {}", v + 1, v + 2, v + 3, v + 4).unwrap();
            v += 4;
        }
    }
    s
}

/// The five outward faces of a box on the floor (no bottom).
fn box_on_floor(lo: [f32; 3], hi: [f32; 3]) -> Vec<[[f32; 3]; 4]> {
    let ([a, b, c], [x, y, z]) = (lo, hi);
    vec![
        [[a, b, c], [a, b, z], [a, y, z], [a, y, c]],
        [[x, b, c], [x, y, c], [x, y, z], [x, b, z]],
        [[a, b, c], [a, y, c], [x, y, c], [x, b, c]],
        [[a, b, z], [x, b, z], [x, y, z], [a, y, z]],
        [[a, y, c], [a, y, z], [x, y, z], [x, y, c]],
    ]
}

/// The inward faces of a room `[0, w] × [0, h] × [0, d]`.
fn room(w: f32, h: f32, d: f32) -> Vec<[[f32; 3]; 4]> {
    vec![
        [[0., 0., 0.], [0., 0., d], [w, 0., d], [w, 0., 0.]],
        [[0., h, 0.], [w, h, 0.], [w, h, d], [0., h, d]],
        [[0., 0., 0.], [w, 0., 0.], [w, h, 0.], [0., h, 0.]],
        [[0., 0., d], [0., h, d], [w, h, d], [w, 0., d]],
        [[0., 0., 0.], [0., h, 0.], [0., h, d], [0., 0., d]],
        [[w, 0., 0.], [w, 0., d], [w, h, d], [w, h, 0.]],
    ]
}

fn write_furnace(dir: &Path) -> std::path::PathBuf {
    let text = obj(&[
        ("room", room(3.0, 2.0, 3.0)),
        ("a", box_on_floor([1.0, 0.0, 1.0], [2.0, 0.8, 2.0])),
        ("b", box_on_floor([1.5, 0.0, 1.4], [2.3, 0.5, 2.2])),
    ]);
    let path = dir.join("furnace.obj");
    fs::write(&path, text).expect("write obj");
    // E = π L_e = π · 0.1; B = E/(1 − ρ) = 0.2 π wherever anyone can see.
    fs::write(
        dir.join("furnace.mtl"),
        "newmtl glow\nKd 0.5 0.5 0.5\nKe 0.1 0.1 0.1\n",
    )
    .expect("write mtl");
    path
}

#[test]
fn every_visible_patch_of_a_furnace_with_interpenetrating_boxes_has_e_over_one_minus_rho() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene_path = write_furnace(dir.path());
    let patches = dir.path().join("p.json");
    let exr = dir.path().join("f.exr");
    let s = |p: &Path| p.to_str().expect("utf8").to_string();
    let args = [
        "bake",
        &s(&scene_path),
        "--out",
        &s(&exr),
        "--patches-out",
        &s(&patches),
        "--patch-size",
        "0.5",
        "--samples",
        "64",
        "--width",
        "16",
        "--height",
        "16",
        "--quiet",
    ];
    let run = run_cli(&args, &[]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let json: Value =
        serde_json::from_str(&fs::read_to_string(&patches).expect("patches")).expect("json");
    let rows = json["patches"].as_array().expect("patches array");

    // The open fractions, from the library on the same patches.
    let options = LoadOptions {
        patch_size: Some(0.5),
    };
    let scene = load(&scene_path, &options).expect("scene");
    let tracer = Tracer::new(&scene).expect("tracer");
    let open = covered_fractions(&scene, &tracer, 0);
    assert_eq!(rows.len(), scene.patches.len());
    let partly = open.iter().filter(|&&a| a > 0.0 && a < 1.0).count();
    assert!(
        partly >= 8,
        "the boxes cover parts of some patches: {partly}"
    );

    let exact = 0.2 * std::f64::consts::PI;
    let mut checked = 0;
    let mut corrected = 0;
    for (row, &a) in rows.iter().zip(&open) {
        if a < 0.5 {
            continue; // mostly inside: no one sees it, and its open sliver is noisy
        }
        let b = row["radiosity"][0].as_f64().expect("B");
        let bar = row["stderr"][0].as_f64().expect("stderr");
        // Three error bars of the entries, plus what the open fraction's own sampling error
        // (up to two points' share where a boundary crosses the patch) does to B:
        // dB/B = ρ dS/(1 − ρ) = dS at ρ = ½.
        let tol = 3.0 * bar + exact * 2.0 / (f64::from(POINTS) * a);
        assert!(
            (b - exact).abs() <= tol,
            "patch {} (open {a:.3}): B = {b:.5}, exact {exact:.5}, tolerance {tol:.5}",
            row["id"]
        );
        checked += 1;
        if a < 1.0 {
            corrected += 1;
        }
    }
    assert!(
        checked > 100 && corrected >= 4,
        "{checked} checked, {corrected} corrected"
    );
}
