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
    for kd in ["1.001 0.5 0.5", "0.5 -0.1 0.5", "0.2 0.2 1.5"] {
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

/// A Cornell box as public files write it: CRLF line ends, tabs, negative indices, no normals,
/// `Kd` = 1 in one channel, and the floor stored twice (same corners, rotated). Open towards
/// +z; x in [−1, 1], y in [0, 2], z in [−1, 1].
pub(crate) const WILD_BOX_OBJ: &str = "# exported\r\nmtllib\twild.mtl\r\n\
o floor\r\nusemtl\tfloor\r\nv -1 0 1\r\nv 1 0 1\r\nv 1 0 -1\r\nv -1 0 -1\r\nf\t-4 -3 -2 -1\r\n\
f -3 -2 -1 -4\r\n\
o ceiling\r\nusemtl floor\r\nv -1 2 1\r\nv -1 2 -1\r\nv 1 2 -1\r\nv 1 2 1\r\nf -4 -3 -2 -1\r\n\
o backWall\r\nusemtl floor\r\nv -1 0 -1\r\nv 1 0 -1\r\nv 1 2 -1\r\nv -1 2 -1\r\nf -4 -3 -2 -1\r\n\
o leftWall\r\nusemtl leftWall\r\nv -1 0 1\r\nv -1 0 -1\r\nv -1 2 -1\r\nv -1 2 1\r\nf -4 -3 -2 -1\r\n\
o rightWall\r\nusemtl rightWall\r\nv 1 0 -1\r\nv 1 0 1\r\nv 1 2 1\r\nv 1 2 -1\r\nf -4 -3 -2 -1\r\n\
o light\r\nusemtl light\r\nv -0.25 1.99 0.25\r\nv -0.25 1.99 -0.25\r\nv 0.25 1.99 -0.25\r\nv 0.25 1.99 0.25\r\nf -4 -3 -2 -1\r\n";

pub(crate) const WILD_BOX_MTL: &str = "newmtl floor\r\n\tKd\t0.725 0.71 0.68\r\n\
newmtl leftWall\r\nKd 1 0.065 0.05\r\n\
newmtl rightWall\r\nKd 0.14 0.45 0.091\r\n\
newmtl light\r\nKd 0.78 0.78 0.78\r\nKe 17 12 4\r\n";

/// Writes the wild box into `dir` and returns the OBJ's path.
pub(crate) fn write_wild_box(dir: &Path) -> PathBuf {
    fs::write(dir.join("wild.mtl"), WILD_BOX_MTL).expect("write mtl");
    let path = dir.join("wild.obj");
    fs::write(&path, WILD_BOX_OBJ).expect("write obj");
    path
}

#[test]
fn a_public_cornell_box_loads_as_written() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write_wild_box(dir.path());
    let s = scene::load(&path, &LoadOptions::default()).expect("loads");
    // Six faces: the floor's second copy is dropped, with one warning naming it.
    assert_eq!(s.patches.len(), 6, "{:?}", s.warnings);
    let dups: Vec<_> = s
        .warnings
        .iter()
        .filter(|w| matches!(w, Warning::DuplicateFace { .. }))
        .collect();
    assert_eq!(
        dups,
        [&Warning::DuplicateFace {
            object: "floor".into(),
            line: 10,
            first_object: "floor".into(),
            first_line: 9,
        }]
    );
    let left = s
        .patches
        .iter()
        .find(|p| s.object_name(p) == "leftWall")
        .expect("left wall");
    assert_eq!(left.reflectance, [1.0, 0.065, 0.05]);
    let light = s
        .patches
        .iter()
        .find(|p| s.object_name(p) == "light")
        .expect("light");
    assert_eq!(light.emission, [17.0, 12.0, 4.0]);
    assert!(!s.warnings.iter().any(|w| matches!(
        w,
        Warning::NoMaterial { .. } | Warning::UnknownMaterial { .. }
    )));
    let shown = dups[0].to_string();
    assert!(
        shown.contains("line 10") && shown.contains("floor"),
        "{shown}"
    );
}

#[test]
fn a_closed_scene_that_absorbs_nothing_in_a_channel_is_refused() {
    let faces = "o box\nusemtl white\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
f 1 2 3 4\nf 5 8 7 6\nf 1 5 6 2\nf 2 6 7 3\nf 3 7 8 4\nf 4 8 5 1\n";
    // Outward faces or inward: both close up. Green is lossless everywhere.
    let obj = format!("mtllib s.mtl\n{faces}");
    let (e, msg) = load_err(&obj, Some("newmtl white\nKd 0.5 1 0.5\nKe 1 1 1\n"));
    assert!(
        matches!(e, SceneError::Lossless { channel: "green", ref surfaces, .. } if surfaces == &["box"]),
        "{msg}"
    );
    // One absorbing face is enough for a solution.
    let lossy = format!(
        "mtllib s.mtl\n{}",
        faces.replace("f 4 8 5 1\n", "usemtl grey\nf 4 8 5 1\n")
    );
    let s = load_ok(
        &lossy,
        Some("newmtl white\nKd 0.5 1 0.5\nKe 1 1 1\nnewmtl grey\nKd 0.5 0.5 0.5\n"),
    );
    assert_eq!(s.patches.len(), 6);
    // Open (one face missing): light escapes, so it has a solution.
    let open = format!("mtllib s.mtl\n{}", faces.replace("f 4 8 5 1\n", ""));
    let s = load_ok(&open, Some("newmtl white\nKd 0.5 1 0.5\nKe 1 1 1\n"));
    assert_eq!(s.patches.len(), 5);
}

#[test]
fn tabs_and_crlf_are_whitespace_everywhere() {
    let obj = "mtllib\ts.mtl\r\no\tlamp\r\nusemtl\tlamp\r\nv\t0 0 1\r\nv 0\t1 1\r\nv 1 1 1\r\nv 1 0 1\r\nf\t1\t2\t3\t4\r\n";
    let s = load_ok(obj, Some("newmtl\tlamp\r\nKd\t0 0 0\r\nKe\t1\t1 1\r\n"));
    assert_eq!(s.patches[0].emission, [1.0; 3]);
    assert_eq!(s.object_name(&s.patches[0]), "lamp");
}

#[test]
fn vertex_colours_on_some_lines_are_ignored() {
    let obj =
        "mtllib s.mtl\nusemtl lamp\nv 0 0 0 1 0 0\nv 1 0 0\nv 1 1 0 0 1 0\nv 0 1 0\nf 1 2 3 4\n";
    let s = load_ok(obj, Some(MTL));
    assert!((s.patches[0].area - 1.0).abs() < 1e-12);
}

#[test]
fn texture_and_normal_indices_out_of_range_say_where() {
    let (e, msg) = load_err(&format!("{QUAD}vn 0 0 1\nf 1//1 2//1 3//99\n"), None);
    assert!(matches!(e, SceneError::Syntax { line: 6, .. }), "{msg}");
    assert!(msg.contains("normals"), "{msg}");
    let (e, msg) = load_err(&format!("{QUAD}f 1/1 2/1 3/1\n"), None);
    assert!(matches!(e, SceneError::Syntax { line: 5, .. }), "{msg}");
    // In range, they are accepted (and not used).
    let s = load_ok(
        &format!("{QUAD}vt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/-1/-1 4//1\n"),
        None,
    );
    assert_eq!(s.patches.len(), 1);
}

#[test]
fn unknown_materials_and_empty_libraries_are_named() {
    let obj = format!("mtllib s.mtl\no a\nusemtl nosuch\n{QUAD}f 1 2 3 4\n{LAMP}");
    let s = load_ok(&obj, Some(MTL));
    let w = s
        .warnings
        .iter()
        .find(|w| matches!(w, Warning::UnknownMaterial { .. }))
        .expect("warned");
    let text = w.to_string();
    assert!(
        text.contains("nosuch") && text.contains("line 3") && text.contains("s.mtl"),
        "{text}"
    );
    let dir = tempfile::tempdir().expect("tempdir");
    fs::write(dir.path().join("empty.mtl"), "# nothing\n").expect("write");
    fs::write(dir.path().join("passwd"), "root:x:0:0:root:/root:/bin/sh\n").expect("write");
    for lib in ["empty.mtl", "passwd"] {
        let path = dir.path().join("s.obj");
        fs::write(
            &path,
            format!("mtllib {lib}\nusemtl white\n{QUAD}f 1 2 3 4\n"),
        )
        .expect("write");
        let s = scene::load(&path, &LoadOptions::default()).expect("loads");
        let all: Vec<String> = s.warnings.iter().map(ToString::to_string).collect();
        assert!(
            all.iter()
                .any(|w| w.contains(lib) && w.contains("defines no material")),
            "{all:?}"
        );
        assert!(all.iter().any(|w| w.contains("'white'")), "{all:?}");
    }
}

#[test]
fn a_missing_library_names_the_obj_line() {
    let (e, msg) = load_err(&format!("# lib\nmtllib gone.mtl\n{QUAD}f 1 2 3 4\n"), None);
    assert!(matches!(e, SceneError::Library { line: 2, .. }), "{msg}");
    assert!(msg.contains("gone.mtl") && msg.contains("s.obj:2"), "{msg}");
}

#[test]
fn a_bow_tie_keeps_its_true_area() {
    let obj = format!(
        "mtllib s.mtl\no tie\nusemtl white\nv 0 0 0\nv 1 1 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 4\n{LAMP}"
    );
    let s = load_ok(&obj, Some(MTL));
    let tie: Vec<_> = s.patches.iter().filter(|p| p.object == 0).collect();
    assert_eq!(tie.len(), 2);
    let area: f64 = tie.iter().map(|p| p.area).sum();
    assert!((area - 0.5).abs() < 1e-6, "area {area}");
    assert!(
        tie[0].normal.dot(tie[1].normal) > 0.999,
        "lobes face one way"
    );
    assert!(s
        .warnings
        .iter()
        .any(|w| matches!(w, Warning::SelfIntersecting { object, .. } if object == "tie")));
}

#[test]
fn other_formats_are_refused_by_name() {
    let dir = tempfile::tempdir().expect("tempdir");
    let stl = "solid cube\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 1 0\n  endloop\n endfacet\nendsolid cube\n";
    let mut binary = vec![0u8; 84 + 50];
    binary[80] = 1;
    let cases: [(&str, &[u8]); 4] = [
        ("cube.stl", stl.as_bytes()),
        ("cube.obj", stl.as_bytes()),
        ("cube.dat", &binary),
        ("mesh.ply", b"ply\nformat ascii 1.0\n"),
    ];
    for (name, bytes) in cases {
        let path = dir.path().join(name);
        fs::write(&path, bytes).expect("write");
        let err = scene::load(&path, &LoadOptions::default()).expect_err(name);
        assert!(
            matches!(err, SceneError::UnsupportedFormat { .. }),
            "{name}: {err}"
        );
        let msg = err.to_string();
        assert!(msg.contains("OBJ") && msg.contains(".vs3"), "{msg}");
    }
}

#[test]
fn coplanar_overlapping_faces_are_reported_with_count_and_area() {
    // The same unit square twice, once split into two halves (different corners).
    let obj = format!(
        "mtllib s.mtl\no a\nusemtl white\n{QUAD}f 1 2 3 4\nv 0.5 0 0\nv 0.5 1 0\nf 1 5 6 4\nf 5 2 3 6\nf 4 3 2 1\n{LAMP}"
    );
    let s = load_ok(&obj, Some(MTL));
    let same = s
        .warnings
        .iter()
        .find_map(|w| match w {
            Warning::Overlapping {
                same_side: true,
                pairs,
                area,
                ..
            } => Some((*pairs, *area)),
            _ => None,
        })
        .expect("same-side overlap reported");
    assert_eq!(same.0, 2);
    assert!((same.1 - 1.0).abs() < 1e-9, "{same:?}");
    // The reversed copy is back to back with each: reported, kept.
    assert!(s.warnings.iter().any(|w| matches!(
        w,
        Warning::Overlapping {
            same_side: false,
            pairs: 3,
            ..
        }
    )));
    assert_eq!(s.patches.len(), 5);
}
