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

/// `bench --hierarchical` profiles the hierarchy: every phase, every kind of link
/// evaluation (their rays adding up to the refinement's), and raw Embree on its rays.
#[test]
fn bench_hierarchical_splits_the_run_by_phase_and_link_kind() {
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
    let o = run_cli(&["bench", path, "--hierarchical", "--quiet"], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    for phase in [
        "closure rays",
        "refinement: link evaluation",
        "solve (gather, push-pull)",
    ] {
        assert!(out.contains(phase), "no phase {phase}: {out}");
    }
    let kinds = [
        "culled",
        "unoccluded exact",
        "shaft rays",
        "cluster rays",
        "cluster bound only",
    ];
    let rays: u64 = kinds
        .iter()
        .map(|k| {
            let line = out
                .lines()
                .find(|l| l.trim_start().starts_with(k))
                .unwrap_or_else(|| panic!("no kind {k}: {out}"));
            let words: Vec<&str> = line.split_whitespace().collect();
            words[words.len() - 2].parse::<u64>().expect("rays")
        })
        .sum();
    let total: u64 = out
        .lines()
        .find_map(|l| l.strip_prefix("rays         "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no rays line: {out}"));
    assert_eq!(rays, total, "{out}");
    assert!(
        total > 0 && out.contains("raw embree   rtcOccluded1"),
        "{out}"
    );
}
