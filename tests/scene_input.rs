//! Scene input: every bad input is a clear error naming what is at fault; fixable oddities are
//! warnings.

use std::fs;
use std::path::{Path, PathBuf};

use radiosity::scene::{self, LoadOptions, SceneError, Warning};

use crate::support::load;

const MTL: &str = "newmtl white\nKd 0.5 0.5 0.5\nnewmtl lamp\nKd 0 0 0\nKe 1 1 1\n";
const QUAD: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";
const LAMP: &str = "o lamp\nusemtl lamp\nv 0 0 1\nv 0 1 1\nv 1 1 1\nv 1 0 1\nf -4 -3 -2 -1\n";

/// Writes `obj` (and `mtl`, if any) into a fresh directory and returns the OBJ path.
fn write_scene(dir: &Path, obj: &str, mtl: Option<&str>) -> PathBuf {
    if let Some(m) = mtl {
        fs::write(dir.join("s.mtl"), m).expect("write mtl");
    }
    let path = dir.join("s.obj");
    fs::write(&path, obj).expect("write obj");
    path
}

fn load_err(obj: &str, mtl: Option<&str>) -> (SceneError, String) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write_scene(dir.path(), obj, mtl);
    let err = scene::load(&path, &LoadOptions::default()).expect_err("must fail");
    let msg = err.to_string();
    assert!(
        msg.contains("s.obj") || msg.contains("s.mtl"),
        "names no file: {msg}"
    );
    (err, msg)
}

fn load_ok(obj: &str, mtl: Option<&str>) -> scene::Scene {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write_scene(dir.path(), obj, mtl);
    scene::load(&path, &LoadOptions::default()).expect("loads")
}

#[test]
fn a_missing_file_names_the_path() {
    let err =
        scene::load(Path::new("no/such/scene.obj"), &LoadOptions::default()).expect_err("missing");
    assert!(matches!(err, SceneError::Io { .. }));
    assert!(err.to_string().contains("no/such/scene.obj"));
}

#[test]
fn an_unreadable_file_names_the_path() {
    let dir = tempfile::tempdir().expect("tempdir");
    // A directory cannot be read as a file (root ignores permission bits).
    let path = dir.path().join("dir.obj");
    fs::create_dir(&path).expect("mkdir");
    let err = scene::load(&path, &LoadOptions::default()).expect_err("unreadable");
    assert!(matches!(err, SceneError::Io { .. }), "{err}");
    assert!(err.to_string().contains("dir.obj"));
}

#[test]
fn obj_syntax_errors_say_where() {
    let (e, msg) = load_err("v 0 0 0\nv 1 zero 0\n", None);
    assert!(matches!(e, SceneError::Syntax { line: 2, .. }), "{msg}");
    assert!(msg.contains("s.obj:2"), "{msg}");
    let (e, msg) = load_err("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 9\n", None);
    assert!(matches!(e, SceneError::Syntax { line: 4, .. }), "{msg}");
    let (e, _) = load_err("v 0 0 0\nv 1 0 0\nf 1 2\n", None);
    assert!(matches!(e, SceneError::Syntax { line: 3, .. }));
}

#[test]
fn mtl_syntax_errors_say_where() {
    let obj = format!("mtllib s.mtl\nusemtl white\n{QUAD}f 1 2 3 4\n");
    let (e, msg) = load_err(&obj, Some("newmtl white\nKd 0.5 half 0.5\n"));
    assert!(matches!(e, SceneError::Syntax { line: 2, .. }), "{msg}");
    assert!(msg.contains("s.mtl:2"), "{msg}");
}

#[test]
fn a_missing_mtl_file_is_an_error_naming_it() {
    let obj = format!("mtllib gone.mtl\nusemtl white\n{QUAD}f 1 2 3 4\n");
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write_scene(dir.path(), &obj, None);
    let err = scene::load(&path, &LoadOptions::default()).expect_err("missing mtl");
    assert!(err.to_string().contains("gone.mtl"), "{err}");
}

#[test]
fn reflectance_outside_zero_one_names_the_material() {
    let obj = format!("mtllib s.mtl\nusemtl bright\n{QUAD}f 1 2 3 4\n");
    for kd in ["1 0.5 0.5", "0.5 -0.1 0.5", "0.2 0.2 1.5"] {
        let (e, msg) = load_err(&obj, Some(&format!("newmtl bright\nKd {kd}\n")));
        assert!(
            matches!(e, SceneError::Material { ref material, .. } if material == "bright"),
            "{msg}"
        );
    }
}

#[test]
fn non_finite_emission_names_the_material() {
    let obj = format!("mtllib s.mtl\nusemtl hot\n{QUAD}f 1 2 3 4\n");
    for ke in ["inf 1 1", "1 NaN 1", "1 1 -2"] {
        let (e, msg) = load_err(
            &obj,
            Some(&format!("newmtl hot\nKd 0.1 0.1 0.1\nKe {ke}\n")),
        );
        assert!(
            matches!(e, SceneError::Material { ref material, .. } if material == "hot"),
            "{msg}"
        );
    }
}

#[test]
fn non_finite_vertices_say_where() {
    for bad in ["nan", "inf", "-inf"] {
        let (e, msg) = load_err(&format!("v 0 0 0\nv 1 0 0\nv 0 {bad} 0\nf 1 2 3\n"), None);
        assert!(matches!(e, SceneError::Syntax { line: 3, .. }), "{msg}");
        assert!(msg.contains("not finite"), "{msg}");
    }
}

#[test]
fn an_empty_scene_is_an_error() {
    let (e, _) = load_err("# nothing here\n", None);
    assert!(matches!(e, SceneError::Empty { .. }));
    // Only degenerate faces: also empty.
    let (e, _) = load_err("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", None);
    assert!(matches!(e, SceneError::Empty { .. }));
}

#[test]
fn zero_area_faces_are_skipped_with_a_warning() {
    let obj = format!("mtllib s.mtl\no a\nusemtl white\n{QUAD}f 1 2 3 4\nv 5 0 0\nf 1 2 5\n{LAMP}");
    let s = load_ok(&obj, Some(MTL));
    assert_eq!(s.patches.len(), 2);
    assert!(
        s.warnings.contains(&Warning::ZeroAreaFace {
            object: "a".into(),
            face: 1
        }),
        "{:?}",
        s.warnings
    );
}

#[test]
fn faces_without_a_material_are_grey_with_a_warning() {
    let obj = format!("mtllib s.mtl\no plain\n{QUAD}f 1 2 3 4\n{LAMP}");
    let s = load_ok(&obj, Some(MTL));
    let plain = &s.patches[0];
    assert_eq!(plain.reflectance, [0.5; 3]);
    assert_eq!(plain.emission, [0.0; 3]);
    assert!(s.warnings.contains(&Warning::NoMaterial {
        object: "plain".into(),
        faces: 1
    }));
}

#[test]
fn non_planar_polygons_are_triangulated_with_a_warning() {
    let obj = format!("mtllib s.mtl\no bent\nusemtl white\nv 0 0 0\nv 1 0 0\nv 1 1 0.3\nv 0 1 0\nf 1 2 3 4\n{LAMP}");
    let s = load_ok(&obj, Some(MTL));
    let bent: Vec<_> = s.patches.iter().filter(|p| p.object == 0).collect();
    assert_eq!(bent.len(), 2);
    assert!(bent.iter().all(|p| p.vertices.len() == 3 && p.face == 0));
    let total: f64 = bent.iter().map(|p| p.area).sum();
    assert!(total > 1.0, "triangles cover the bent quad");
    assert!(s.warnings.contains(&Warning::NonPlanar {
        object: "bent".into(),
        face: 0
    }));
}

#[test]
fn a_scene_without_emitters_loads_with_a_warning() {
    let obj = format!("mtllib s.mtl\nusemtl white\n{QUAD}f 1 2 3 4\n");
    let s = load_ok(&obj, Some(MTL));
    assert!(s.warnings.contains(&Warning::NoEmitters));
}

#[test]
fn the_cornell_box_loads_as_measured() {
    let s = load("cornell-box");
    let light = s
        .patches
        .iter()
        .find(|p| s.object_name(p) == "light")
        .expect("light");
    assert_eq!(light.emission, [17.0, 12.0, 4.0]);
    assert_eq!(light.reflectance, [0.0; 3]);
    assert!((light.area - 130.0 * 105.0).abs() < 1e-2);
    assert!(light.normal.y < -0.999);
    // Every wall faces the inside of the box.
    let centre = glam::Vec3::new(278.0, 274.4, 279.6);
    for p in &s.patches {
        let name = s.object_name(p);
        if !name.ends_with("block") {
            assert!(p.plane_distance(centre) > 0.0, "{name} faces away");
        }
    }
    // The measured red wall is non-planar by ~3 mm and is split, with a warning.
    assert!(s
        .warnings
        .iter()
        .any(|w| matches!(w, Warning::NonPlanar { object, .. } if object == "red_wall")));
}

#[test]
fn patch_size_bounds_every_edge_and_keeps_area() {
    let whole = load("cornell-box");
    let opts = LoadOptions {
        patch_size: Some(100.0),
    };
    let split = scene::load(&crate::support::scene_path("cornell-box"), &opts).expect("loads");
    assert!(split.patches.len() > 4 * whole.patches.len());
    assert!(split
        .patches
        .iter()
        .all(|p| p.longest_edge() <= 100.0 * (1.0 + 1e-5)));
    let area = |s: &scene::Scene| s.patches.iter().map(|p| p.area).sum::<f64>();
    assert!((area(&split) - area(&whole)).abs() < 1e-5 * area(&whole));
    let bad = scene::load(
        &crate::support::scene_path("cornell-box"),
        &LoadOptions {
            patch_size: Some(-1.0),
        },
    );
    assert!(matches!(bad, Err(SceneError::PatchSize { .. })));
}
