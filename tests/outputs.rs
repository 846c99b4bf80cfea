//! Outputs are never clobbered and never partial: an output that is an input or another
//! output is refused before any work; an interrupted run leaves neither temporaries nor part
//! of a set; stale temporaries of a killed run are removed; a failed command leaves no
//! directory it created.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::support::{run_cli, scene_path};

fn s(p: &Path) -> &str {
    p.to_str().expect("utf8 path")
}

/// Every file under `dir` (recursively) with its bytes: symlinks as their target.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    for e in fs::read_dir(dir).expect("list").flatten() {
        let p = e.path();
        let meta = fs::symlink_metadata(&p).expect("meta");
        if meta.file_type().is_symlink() {
            let target = fs::read_link(&p).expect("link");
            out.insert(p, target.to_string_lossy().as_bytes().to_vec());
        } else if meta.is_dir() {
            out.insert(p.clone(), b"<dir>".to_vec());
            out.extend(snapshot(&p));
        } else {
            out.insert(p.clone(), fs::read(&p).expect("read"));
        }
    }
    out
}

/// The unit box copied into `dir` as `obj_name`, with its MTL as `mtl_name`.
fn plant_box(dir: &Path, obj_name: &str, mtl_name: &str) -> PathBuf {
    let obj = fs::read_to_string(scene_path("unit-box")).expect("obj");
    let obj = obj.replace("mtllib unit-box.mtl", &format!("mtllib {mtl_name}"));
    let mtl = fs::read(scene_path("unit-box").with_extension("mtl")).expect("mtl");
    let path = dir.join(obj_name);
    fs::write(&path, obj).expect("write obj");
    fs::write(dir.join(mtl_name), mtl).expect("write mtl");
    path
}

const SMALL_BAKE: &[&str] = &[
    "--patch-size",
    "0.5",
    "--samples",
    "16",
    "--width",
    "16",
    "--height",
    "16",
    "--spp",
    "1",
    "--quiet",
];

/// Runs `args`, expects a refusal naming every fragment, and checks nothing in `dir` changed.
fn refused(dir: &Path, args: &[&str], fragments: &[&str]) {
    let before = snapshot(dir);
    let started = Instant::now();
    let o = run_cli(args, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} succeeded");
    assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
    for f in fragments {
        assert!(err.contains(f), "{args:?}: message lacks `{f}`: {err}");
    }
    assert_eq!(snapshot(dir), before, "{args:?} changed files");
    // Refused before any work: no form factor pass, no stress suite.
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "{args:?} did work"
    );
}

#[test]
fn a_bake_over_its_own_scene_is_refused_and_the_scene_kept() {
    // The issue's case: `cp unit-box.obj box.exr; radiosity bake box.exr --out box.exr`.
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = plant_box(dir.path(), "box.exr", "box.mtl");
    fs::create_dir(dir.path().join("sub")).expect("sub");
    let via_parent = dir.path().join("sub/../box.exr");
    for out in [&scene, &via_parent] {
        let mut args = vec!["bake", s(&scene), "--out", s(out)];
        args.extend_from_slice(SMALL_BAKE);
        refused(
            dir.path(),
            &args,
            &["would overwrite the input", s(out), s(&scene)],
        );
    }
}

#[cfg(unix)]
#[test]
fn every_writing_command_refuses_an_output_that_is_an_input_or_another_output() {
    use std::os::unix::fs::symlink;
    let dir = tempfile::tempdir().expect("tempdir");
    let d = |n: &str| dir.path().join(n);
    // An MTL named like an image, the scene's camera file and reference sidecar.
    plant_box(dir.path(), "s.obj", "m.exr");
    fs::write(
        d("s.camera.json"),
        r#"{"eye":[0.5,0.5,0.9],"target":[0.5,0.5,0]}"#,
    )
    .expect("camera");
    symlink(d("s.obj"), d("link.png")).expect("link to the scene");
    fs::write(d("old.exr"), "an earlier image").expect("old");
    symlink(d("old.exr"), d("also-old.png")).expect("link to an output");
    let cases: Vec<(Vec<String>, Vec<String>)> = {
        let p = |n: &str| d(n).to_string_lossy().into_owned();
        let bake = |extra: &[&str]| {
            let mut v = vec!["bake".to_string(), p("s.obj")];
            v.extend(extra.iter().map(|a| a.to_string()));
            v.extend(SMALL_BAKE.iter().map(|a| a.to_string()));
            v
        };
        vec![
            (bake(&["--out", &p("m.exr")]), vec![p("m.exr")]),
            (
                bake(&["--out", &p("x.exr"), "--preview", &p("link.png")]),
                vec![p("link.png"), p("s.obj")],
            ),
            (
                bake(&["--out", &p("x.exr"), "--patches-out", &p("s.camera.json")]),
                vec![p("s.camera.json")],
            ),
            (
                bake(&["--out", &p("old.exr"), "--preview", &p("also-old.png")]),
                vec!["same file".into(), p("old.exr"), p("also-old.png")],
            ),
            (
                vec![
                    "formfactors".into(),
                    p("s.obj"),
                    "--json".into(),
                    p("s.reference.json"),
                ],
                vec![p("s.reference.json")],
            ),
            (
                vec![
                    "formfactors".into(),
                    p("s.obj"),
                    "--json".into(),
                    p("m.exr"),
                ],
                vec![p("m.exr")],
            ),
        ]
    };
    for (args, fragments) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let fragments: Vec<&str> = fragments.iter().map(String::as_str).collect();
        refused(dir.path(), &args, &fragments);
    }
}

#[cfg(unix)]
#[test]
fn directory_outputs_are_checked_file_by_file() {
    use std::os::unix::fs::symlink;
    let dir = tempfile::tempdir().expect("tempdir");
    let d = |n: &str| dir.path().join(n);
    fs::create_dir(d("out")).expect("out");
    // A scene whose MTL sits where report writes report.md, and one named like compare's JSON.
    let report_scene = plant_box(dir.path(), "r.obj", "out/report.md");
    let compare_scene = plant_box(&d("out"), "summary.json", "c.mtl");
    // generate: the MTL beside the OBJ is a link to it; stress: stress.md links to stress.csv.
    fs::write(d("g.obj"), "# an earlier scene").expect("g");
    symlink(d("g.obj"), d("g.mtl")).expect("g.mtl");
    fs::write(d("out/stress.csv"), "earlier").expect("csv");
    symlink(d("out/stress.csv"), d("out/stress.md")).expect("md");
    let (out, g) = (d("out"), d("g.obj"));
    let cases: [(&[&str], &[&str]); 4] = [
        (
            &["report", s(&report_scene), "--out", s(&out)],
            &["would overwrite the input", "report.md"],
        ),
        (
            &["compare", s(&compare_scene), "--out", s(&out)],
            &["would overwrite the input", "summary.json"],
        ),
        (
            &["generate", "city", "--patches", "10", "--out", s(&g)],
            &["same file", "g.obj", "g.mtl"],
        ),
        (
            &["stress", "--out", s(&out)],
            &["same file", "stress.csv", "stress.md"],
        ),
    ];
    for (args, fragments) in cases {
        refused(dir.path(), args, fragments);
    }
}

/// A bake of the unit box into `dir` that spends a second or more writing: a 1024² image with
/// eleven layers, a preview and the patch results.
fn slow_bake(dir: &Path) -> Command {
    let scene = scene_path("unit-box");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_radiosity"));
    cmd.args(["bake", s(&scene), "--out", s(&dir.join("box.exr"))])
        .args(["--preview", s(&dir.join("box.png"))])
        .args(["--patches-out", s(&dir.join("box.json"))])
        .args(["--patch-size", "0.25", "--samples", "16", "--spp", "1"])
        .args(["--width", "1024", "--height", "1024"])
        .args(["--layers", "bounces,stderr", "--bounces", "8", "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    cmd
}

fn temporaries(dir: &Path) -> Vec<String> {
    fs::read_dir(dir)
        .expect("list")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".rad-tmp-"))
        .collect()
}

fn send(signal: &str, pid: u32) {
    let ok = Command::new("kill")
        .args([&format!("-{signal}"), &pid.to_string()])
        .status()
        .expect("kill");
    assert!(ok.success(), "kill -{signal} {pid}");
}

const SET: [&str; 3] = ["box.exr", "box.png", "box.json"];

/// Starts the slow bake over the outputs of an earlier run, waits for `ready` (checked every
/// millisecond), sends `signal`, and checks: the exit status is 128 + the signal, no temporary
/// is left, and the three outputs are all the earlier ones or all new ones.
fn interrupt(signal: &str, status: i32, ready: impl Fn(&Path) -> bool) {
    // The moment `ready` looks for can be short (a temporary that lives a few milliseconds on
    // a loaded machine): a run that ends before the poll saw it is tried again, up to 8
    // times; every run that was signalled must leave a whole set.
    for _attempt in 0..8 {
        if interrupt_once(signal, status, &ready) {
            return;
        }
    }
    panic!("the bake ended before the signal in 8 runs");
}

/// One interrupted run; false if the bake ended before `ready` held.
fn interrupt_once(signal: &str, status: i32, ready: &impl Fn(&Path) -> bool) -> bool {
    let dir = tempfile::tempdir().expect("tempdir");
    for name in SET {
        fs::write(dir.path().join(name), "earlier run").expect("earlier output");
    }
    let mut child = slow_bake(dir.path()).spawn().expect("spawn");
    let started = Instant::now();
    while !ready(dir.path()) {
        if child.try_wait().expect("poll").is_some() {
            return false;
        }
        assert!(started.elapsed() < Duration::from_secs(120), "never ready");
        std::thread::sleep(Duration::from_millis(1));
    }
    send(signal, child.id());
    let o = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&o.stderr);
    if o.status.success() {
        // It finished between the poll and the signal: the set must be whole and new.
        assert_eq!(temporaries(dir.path()), Vec::<String>::new(), "{err}");
        for n in SET {
            assert_ne!(fs::read(dir.path().join(n)).expect("there"), b"earlier run");
        }
        return false;
    }
    assert_eq!(o.status.code(), Some(status), "{err}");
    assert!(
        err.contains(&format!("interrupted by SIG{signal}")),
        "{err}"
    );
    assert_eq!(temporaries(dir.path()), Vec::<String>::new(), "{err}");
    let earlier: Vec<bool> = SET
        .iter()
        .map(|n| fs::read(dir.path().join(n)).expect("still there") == b"earlier run")
        .collect();
    assert!(
        earlier.iter().all(|&e| e) || earlier.iter().all(|&e| !e),
        "a mixed set (true: the earlier file): {earlier:?}"
    );
    true
}

#[test]
fn sigint_while_writing_leaves_no_temporary_and_no_partial_set() {
    // The preview's temporary appears once the EXR is written: with the EXR renamed at once,
    // this signal would leave a new EXR beside the earlier preview and patch file.
    interrupt("INT", 130, |d| {
        temporaries(d)
            .iter()
            .any(|t| t.starts_with(".rad-tmp-box.png-"))
    });
}

#[test]
fn sigterm_mid_run_leaves_the_earlier_outputs() {
    let started = Instant::now();
    interrupt("TERM", 143, |_| {
        started.elapsed() > Duration::from_millis(300)
    });
}

#[test]
fn a_later_run_removes_stale_temporaries_of_its_outputs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = |n: &str| dir.path().join(n);
    // 4194305 is above the largest pid Linux hands out: that process is gone.
    let stale = [
        ".box.exr.radiosity-tmp-4194305-0",
        ".box.png.radiosity-tmp-4194305-7",
        ".box.exr.tmp.4194305.0",
    ];
    let kept = [".other.exr.radiosity-tmp-4194305-0", ".box.exr.backup"];
    for n in stale.iter().chain(&kept) {
        fs::write(d(n), "half an image").expect("plant");
    }
    let scene = scene_path("unit-box");
    let (exr, png) = (d("box.exr"), d("box.png"));
    let mut args = vec!["bake", s(&scene), "--out", s(&exr), "--preview", s(&png)];
    args.extend_from_slice(SMALL_BAKE);
    let o = run_cli(&args, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut left: Vec<String> = fs::read_dir(dir.path())
        .expect("list")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    let mut expected: Vec<String> = ["box.exr", "box.png"]
        .iter()
        .chain(&kept)
        .map(|s| s.to_string())
        .collect();
    expected.sort();
    assert_eq!(left, expected);
}

#[test]
fn a_failed_report_or_compare_leaves_no_directory_it_created() {
    let dir = tempfile::tempdir().expect("tempdir");
    let missing = dir.path().join("missing.obj");
    let bad = dir.path().join("bad.obj");
    fs::write(&bad, "v 0 0 0\nf 1 2 3\n").expect("bad scene");
    let out = dir.path().join("new/deeper");
    for scene in [&missing, &bad] {
        for cmd in ["report", "compare"] {
            let o = run_cli(&[cmd, s(scene), "--out", s(&out), "--quiet"], &[]);
            assert!(!o.status.success(), "{cmd} {} succeeded", scene.display());
            assert!(
                !dir.path().join("new").exists(),
                "{cmd} {} left {}",
                scene.display(),
                out.display()
            );
        }
    }
    // A directory that was there before stays.
    fs::create_dir(dir.path().join("kept")).expect("kept");
    let kept = dir.path().join("kept");
    let o = run_cli(&["report", s(&missing), "--out", s(&kept)], &[]);
    assert!(!o.status.success());
    assert!(kept.is_dir());
}
