//! The camera a command uses when none is given sees the scene's lit front faces, and any
//! camera that would draw a black image is warned about.

use std::path::Path;

use glam::{DVec3, Vec3};
use radiosity::bake::{choose_camera, describe_camera, CameraChoice};
use radiosity::output::read_exr_channel;
use radiosity::render::view::ViewProblem;
use radiosity::scene::{self, LoadOptions};

use crate::scene_input::write_wild_box;
use crate::support::{run_cli, scene_path};

fn small() -> CameraChoice {
    CameraChoice {
        width: Some(64),
        height: Some(64),
        ..CameraChoice::default()
    }
}

#[test]
fn the_default_view_of_an_open_box_looks_into_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write_wild_box(dir.path());
    let s = scene::load(&path, &LoadOptions::default()).expect("loads");
    let cam = choose_camera(&small(), &path, &s).expect("camera");
    // The box opens towards +z: the eye is outside on that side, looking −z.
    assert!(cam.eye.z > 1.0 && cam.target.z < cam.eye.z, "{cam:?}");
    let note = cam.note.expect("noted");
    let choice = note.chosen.expect("chosen, not given");
    assert!(!choice.view.inside);
    assert!(note.survey.front_fraction() > 0.3, "{note}");
    assert!(note.survey.lit_fraction() > 0.2, "{note}");
    assert_eq!(note.survey.problem(), None);
    assert!(note.to_string().contains("looking −z"), "{note}");
}

#[test]
fn the_default_view_of_a_closed_room_is_from_inside() {
    let path = scene_path("unit-box");
    let s = scene::load(&path, &LoadOptions::default()).expect("loads");
    let cam = choose_camera(&small(), &path, &s).expect("camera");
    let note = cam.note.expect("noted");
    assert!(note.chosen.expect("chosen").view.inside, "{note}");
    assert!(note.survey.front_fraction() > 0.9, "{note}");
    for k in 0..3 {
        assert!((0.0..=1.0).contains(&cam.eye[k]), "inside the box: {cam:?}");
    }
}

#[test]
fn the_shipped_cornell_box_keeps_its_camera_file() {
    let path = scene_path("cornell-box");
    let s = scene::load(&path, &LoadOptions::default()).expect("loads");
    let cam = choose_camera(&CameraChoice::default(), &path, &s).expect("camera");
    assert_eq!(cam.eye, Vec3::new(278.0, 273.0, -800.0));
    assert_eq!(cam.target, Vec3::new(278.0, 273.0, 0.0));
    assert_eq!(cam.fov_y_deg, 39.3077);
    let note = cam.note.expect("surveyed");
    assert!(note.chosen.is_none());
    assert_eq!(note.survey.problem(), None);
}

#[test]
fn a_camera_behind_every_face_is_flagged() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write_wild_box(dir.path());
    let s = scene::load(&path, &LoadOptions::default()).expect("loads");
    // Where the old default stood: behind the back wall, looking +z.
    let behind = CameraChoice {
        eye: Some(Vec3::new(0.0, 1.0, -5.1)),
        target: Some(Vec3::new(0.0, 1.0, 0.0)),
        ..small()
    };
    let cam = choose_camera(&behind, &path, &s).expect("camera");
    let problem = cam.note.and_then(|n| n.survey.problem());
    assert!(
        matches!(problem, Some(ViewProblem::OnlyBackFaces { .. })),
        "{problem:?}"
    );
    let away = CameraChoice {
        eye: Some(Vec3::new(0.0, 1.0, 5.0)),
        target: Some(Vec3::new(0.0, 1.0, 10.0)),
        ..small()
    };
    let cam = choose_camera(&away, &path, &s).expect("camera");
    assert_eq!(
        cam.note.and_then(|n| n.survey.problem()),
        Some(ViewProblem::Nothing)
    );
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf8 path")
}

#[test]
fn bake_without_a_camera_draws_the_lit_box_and_says_which_view() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write_wild_box(dir.path());
    let out = dir.path().join("wild.exr");
    let args = [
        "bake",
        s(&path),
        "--out",
        s(&out),
        "--width",
        "32",
        "--height",
        "32",
        "--patch-size",
        "0.5",
    ];
    let o = run_cli(&[&args[..], &["--quiet"]].concat(), &[]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("camera: chose the view"), "{stderr}");
    // The floor stored twice is dropped: no receiver counts it twice.
    assert!(!stderr.contains("row of F sums to"), "{stderr}");
    assert!(stderr.contains("--eye"), "{stderr}");
    let g = read_exr_channel(&out, "G").expect("G");
    let max = g.iter().copied().fold(0.0f32, f32::max);
    assert!(max > 0.0, "the image is black");
    // A camera behind the box: drawn as asked, with a warning saying how to move it.
    let behind = ["--eye", "0,1,-5.1", "--target", "0,1,0"];
    let out2 = dir.path().join("behind.exr");
    let args2 = [
        "bake",
        s(&path),
        "--out",
        s(&out2),
        "--width",
        "16",
        "--height",
        "16",
        "--patch-size",
        "0.5",
    ];
    let o = run_cli(&[&args2[..], &behind[..], &["--quiet"]].concat(), &[]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning: the camera sees only the backs of faces")
            && stderr.contains("--eye"),
        "{stderr}"
    );
}

#[test]
fn cameras_are_given_and_reported_in_the_input_coordinates() {
    let dir = tempfile::tempdir().expect("tempdir");
    let offset = DVec3::new(500_000.0, 5_000_000.0, 0.0);
    // The wild box moved to UTM-like coordinates.
    let moved: String = crate::scene_input::WILD_BOX_OBJ
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(rest) => {
                let n: Vec<f64> = rest
                    .split_whitespace()
                    .map(|x| x.parse().expect("number"))
                    .collect();
                let p = offset + DVec3::new(n[0], n[1], n[2]);
                format!("v {:?} {:?} {:?}\n", p.x, p.y, p.z)
            }
            None => format!("{l}\n"),
        })
        .collect();
    std::fs::write(
        dir.path().join("wild.mtl"),
        crate::scene_input::WILD_BOX_MTL,
    )
    .expect("mtl");
    let path = dir.path().join("far.obj");
    std::fs::write(&path, moved).expect("obj");
    let s = scene::load(&path, &LoadOptions::default()).expect("loads");
    assert!((s.origin - (offset + DVec3::new(0.0, 1.0, 0.0))).length() < 1e-9);
    let choice = CameraChoice {
        eye: Some(Vec3::new(500_000.0, 5_000_001.0, 5.0)),
        target: Some(Vec3::new(500_000.0, 5_000_001.0, 0.0)),
        ..small()
    };
    let cam = choose_camera(&choice, &path, &s).expect("camera");
    assert_eq!(cam.eye, Vec3::new(0.0, 0.0, 5.0));
    assert_eq!(cam.input_eye(), DVec3::new(500_000.0, 5_000_001.0, 5.0));
    assert!(
        describe_camera(&cam).starts_with("eye [500000, 5000001, 5]"),
        "{}",
        describe_camera(&cam)
    );
    assert_eq!(cam.note.and_then(|n| n.survey.problem()), None);
    // The default view is found in the moved scene as at the origin.
    let auto = choose_camera(&small(), &path, &s).expect("camera");
    assert!(auto.eye.z > 1.0, "{auto:?}");
}
