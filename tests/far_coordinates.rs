//! Scenes far from the origin (geo-referenced models) and at the ends of the accepted size
//! range give the form factors they give at the origin at unit size.

use std::fs;
use std::path::PathBuf;

use glam::DVec3;
use radiosity::scene::{self, LoadOptions, Scene};

use crate::support::area_form_factors;

const MTL: &str = "newmtl emitter\nKd 0 0 0\nKe 1 1 1\nnewmtl grey\nKd 0.5 0.5 0.5\n";

/// Two opposed unit squares 1 apart (Howell C-11: F = 0.19982), scaled by `k` and moved by
/// `offset`, written with full f64 digits; with `blocker`, a 2 × 2 square halfway between
/// them hides each from the other (and the squares are 2 apart).
fn squares(dir: &std::path::Path, offset: DVec3, k: f64, blocker: bool) -> PathBuf {
    let gap = if blocker { 2.0 } else { 1.0 };
    let v = |x: f64, y: f64, z: f64| {
        let p = offset + k * DVec3::new(x, y, z);
        format!("v {:?} {:?} {:?}\n", p.x, p.y, p.z)
    };
    let mut obj = String::from("mtllib s.mtl\no bottom\nusemtl emitter\n");
    for (x, y) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
        obj += &v(x, y, 0.0);
    }
    obj += "f 1 2 3 4\n";
    if blocker {
        obj += "o blocker\nusemtl grey\n";
        for (x, y) in [(-0.5, 1.5), (1.5, 1.5), (1.5, -0.5), (-0.5, -0.5)] {
            obj += &v(x, y, 1.0);
        }
        obj += "f -4 -3 -2 -1\n";
    }
    obj += "o top\nusemtl grey\n";
    for (x, y) in [(0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (0.0, 0.0)] {
        obj += &v(x, y, gap);
    }
    obj += "f -4 -3 -2 -1\n";
    fs::write(dir.join("s.mtl"), MTL).expect("write mtl");
    let path = dir.join("s.obj");
    fs::write(&path, obj).expect("write obj");
    path
}

fn load(offset: DVec3, k: f64, blocker: bool) -> Scene {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = squares(dir.path(), offset, k, blocker);
    scene::load(&path, &LoadOptions::default()).expect("loads")
}

/// UTM-like offsets: easting 5·10⁵, northing 5·10⁶, and both with a height.
const OFFSETS: [[f64; 3]; 4] = [
    [5e5, 0.0, 0.0],
    [0.0, 0.0, 5e6],
    [500_000.0, 5_000_000.0, 0.0],
    [512_345.678, 5_412_345.678, 321.5],
];

#[test]
fn facing_squares_far_from_the_origin_see_each_other_as_at_the_origin() {
    let (near, _) = area_form_factors(&load(DVec3::ZERO, 1.0, false), 1024, 3);
    let reference = near.entry(0, 1).expect("entry");
    assert!((f64::from(reference.value) - 0.19982).abs() < 4.0 * f64::from(reference.stderr));
    for offset in OFFSETS.map(DVec3::from_array) {
        let scene = load(offset, 1.0, false);
        // Moved to its centre before rounding to f32: corners exact to f32 at unit size.
        let centre = offset + DVec3::new(0.5, 0.5, 0.5);
        assert!(
            (scene.origin - centre).length() < 1e-9,
            "{:?}",
            scene.origin
        );
        let (far, stats) = area_form_factors(&scene, 1024, 3);
        assert_eq!(
            stats.culled, 0,
            "offset {offset}: nothing is behind anything"
        );
        let e = far.entry(0, 1).expect("entry");
        let (a, b) = (f64::from(e.value), f64::from(reference.value));
        let bar = f64::from(e.stderr.max(reference.stderr));
        assert!(
            (a - b).abs() <= 4.0 * bar + 1e-6,
            "offset {offset}: {a} vs {b} ± {bar}"
        );
    }
}

#[test]
fn a_complete_blocker_blocks_far_from_the_origin() {
    for offset in OFFSETS.map(DVec3::from_array) {
        let scene = load(offset, 1.0, true);
        let (m, _) = area_form_factors(&scene, 256, 1);
        assert_eq!(m.get(0, 2), 0.0, "offset {offset}");
        assert_eq!(m.get(2, 0), 0.0, "offset {offset}");
        assert!(m.get(0, 1) > 0.1, "offset {offset}: the blocker is seen");
    }
}

/// Scale factors whose bounding-box diagonals are near the accepted range's ends.
fn extreme_scales() -> [f64; 2] {
    let (min, max) = scene::EXTENT_RANGE;
    // The unblocked pair is √3 across at k = 1, the blocked one √(2² + 2² + 2²) = √12.
    [2.0 * min, 0.25 * max]
}

#[test]
fn form_factors_hold_at_the_ends_of_the_accepted_size_range() {
    let (near, _) = area_form_factors(&load(DVec3::ZERO, 1.0, false), 1024, 3);
    let b = f64::from(near.get(0, 1));
    for k in extreme_scales() {
        let (m, _) = area_form_factors(&load(DVec3::ZERO, k, false), 1024, 3);
        let e = m.entry(0, 1).expect("entry");
        let a = f64::from(e.value);
        assert!(
            (a - b).abs() <= 4.0 * f64::from(e.stderr) + 1e-5,
            "scale {k}: {a} vs {b}"
        );
        let (m, _) = area_form_factors(&load(DVec3::ZERO, k, true), 256, 1);
        assert_eq!(m.get(0, 2), 0.0, "scale {k}: blocked");
        assert!(m.get(0, 1) > 0.1, "scale {k}: the blocker is seen");
    }
}

#[test]
fn a_scene_beyond_the_range_is_refused() {
    let (min, max) = scene::EXTENT_RANGE;
    for k in [0.1 * min, 2.0 * max] {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = squares(dir.path(), DVec3::ZERO, k, false);
        let err = scene::load(&path, &LoadOptions::default()).expect_err("refused");
        assert!(matches!(err, scene::SceneError::Extent { .. }), "{err}");
    }
}

#[test]
fn outputs_give_positions_in_the_input_coordinates() {
    let dir = tempfile::tempdir().expect("tempdir");
    let offset = DVec3::new(512_345.678, 5_412_345.678, 321.5);
    let path = squares(dir.path(), offset, 1.0, false);
    let p = path.to_str().expect("utf8");
    let json = dir.path().join("ff.json");
    let o = crate::support::run_cli(
        &[
            "formfactors",
            p,
            "--json",
            json.to_str().expect("utf8"),
            "--quiet",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(&json).expect("json")).expect("parse");
    let c: Vec<f64> = v["patches"][0]["centroid"]
        .as_array()
        .expect("centroid")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect();
    let want = offset + DVec3::new(0.5, 0.5, 0.0);
    assert!(
        (DVec3::new(c[0], c[1], c[2]) - want).length() < 1e-6,
        "{c:?}"
    );
    // glTF: the meshes in scene coordinates under a node translated by the origin, the camera
    // at the eye given in input coordinates.
    let gltf = dir.path().join("s.gltf");
    let exr = dir.path().join("s.exr");
    let eye = format!("{},{},{}", offset.x + 0.5, offset.y + 0.5, offset.z + 0.5);
    let target = format!("{},{},{}", offset.x + 0.5, offset.y + 0.5, offset.z + 1.0);
    let o = crate::support::run_cli(
        &[
            "bake",
            p,
            "--out",
            exr.to_str().expect("utf8"),
            "--gltf",
            gltf.to_str().expect("utf8"),
            "--width",
            "16",
            "--height",
            "16",
            "--eye",
            &eye,
            "--target",
            &target,
            "--quiet",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(&gltf).expect("gltf")).expect("parse");
    let nodes = doc["nodes"].as_array().expect("nodes");
    let origin = offset + DVec3::splat(0.5);
    for n in nodes {
        let t: Vec<f64> = n["translation"]
            .as_array()
            .expect("translation")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect();
        let t = DVec3::new(t[0], t[1], t[2]);
        let want = if n.get("camera").is_some() {
            // The eye as f32 arguments give it (f32 steps are 1/32 and 1/2 out there).
            DVec3::new(
                f64::from((offset.x + 0.5) as f32),
                f64::from((offset.y + 0.5) as f32),
                f64::from((offset.z + 0.5) as f32),
            )
        } else {
            origin
        };
        assert!((t - want).length() < 1e-6, "{n}: {t} vs {want}");
    }
}
