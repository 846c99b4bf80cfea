//! `generate` and `bench`: deterministic scenes of the requested size, and a bench that
//! replays exactly the rays the pass cast.

use std::fs;

use radiosity::scene::{self, LoadOptions};
use radiosity::tools::generate::{generate, SceneKind};

use crate::support::run_cli;

#[test]
fn generated_scenes_have_the_requested_size_and_are_deterministic() {
    for kind in [SceneKind::City, SceneKind::RoomClutter] {
        let a = generate(kind, 3000, 4);
        let b = generate(kind, 3000, 4);
        let n = a.face_count();
        // Bisection stops at the largest edge length reaching the target: a few percent over.
        assert!((3000..3300).contains(&n), "{kind:?}: {n} patches");
        let dir = tempfile::tempdir().expect("tempdir");
        let (pa, pb) = (dir.path().join("a.obj"), dir.path().join("sub"));
        fs::create_dir(&pb).expect("mkdir");
        let pb = pb.join("a.obj");
        a.write_obj(&pa, "a").expect("write");
        b.write_obj(&pb, "a").expect("write");
        let same = fs::read(&pa).expect("a") == fs::read(&pb).expect("b");
        assert!(same, "{kind:?}: two runs wrote different files");
        let loaded = scene::load(&pa, &LoadOptions::default()).expect("loads");
        assert_eq!(loaded.patches.len(), n);
        assert!(loaded.has_emitters());
        assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
        // Another seed moves the random objects (buildings, boxes): the second one differs.
        let other = generate(kind, 3000, 5);
        let k = a
            .objects
            .iter()
            .position(|o| o.name.starts_with('b'))
            .expect("random object");
        assert_ne!(other.objects[k + 1].faces[0], a.objects[k + 1].faces[0]);
    }
}

#[test]
fn bench_replays_the_rays_of_the_pass_and_ends_with_the_ratio() {
    let dir = tempfile::tempdir().expect("tempdir");
    let obj = dir.path().join("room.obj");
    let path = obj.to_str().expect("utf8");
    let o = run_cli(
        &[
            "generate",
            "room-clutter",
            "--patches",
            "300",
            "--out",
            path,
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run_cli(&["bench", path, "--samples", "16", "--quiet"], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        !out.contains("warning: replayed"),
        "replay must cast the same rays: {out}"
    );
    let ratio = |prefix: &str| -> f64 {
        out.lines()
            .find_map(|l| l.strip_prefix(prefix))
            .and_then(|r| r.parse().ok())
            .unwrap_or_else(|| panic!("no line '{prefix}…' in {out}"))
    };
    for r in [
        ratio("ratio engine/raw: "),
        ratio("ratio engine/raw rtcOccluded16, CPU time: "),
    ] {
        assert!(r > 0.0 && r.is_finite(), "{out}");
    }
}
