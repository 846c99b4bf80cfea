//! The command line: summaries, JSON output, exit codes, determinism across thread counts.

use std::fs;

use serde_json::Value;

use crate::support::{run_cli, scene_path};

fn json_without_timing(path: &std::path::Path) -> Value {
    let mut v: Value =
        serde_json::from_str(&fs::read_to_string(path).expect("json")).expect("parses");
    v["stats"]
        .as_object_mut()
        .expect("stats")
        .remove("seconds")
        .expect("seconds recorded");
    v
}

#[test]
fn formfactors_json_has_the_documented_schema() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("ff.json");
    let scene = scene_path("parallel-squares");
    let o = run_cli(
        &[
            "formfactors",
            scene.to_str().expect("utf8"),
            "--method",
            "area",
            "--samples",
            "512",
            "--seed",
            "7",
            "--json",
            out.to_str().expect("utf8"),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    for key in [
        "patches", "pairs", "culled", "rays", "Mrays/s", "stderr", "row sums",
    ] {
        assert!(stdout.contains(key), "summary lacks {key}: {stdout}");
    }
    let v: Value = serde_json::from_str(&fs::read_to_string(&out).expect("json")).expect("parses");
    assert_eq!(v["method"], "area");
    assert_eq!(v["samples"], 512);
    assert_eq!(v["seed"], 7);
    let p = &v["patches"][1];
    assert_eq!(p["object"], "top");
    assert_eq!(p["normal"][2], -1.0);
    assert_eq!(p["area"], 1.0);
    let ff = v["form_factors"].as_array().expect("array");
    assert_eq!(ff.len(), 2);
    // Howell's opposed unit squares one apart, within 4 of the file's own error bars.
    let exact = crate::support::howell::parallel_rectangles(1.0, 1.0, 1.0);
    let stderr = ff[0]["stderr"].as_f64().expect("stderr");
    assert!(stderr > 0.0);
    assert!((ff[0]["value"].as_f64().expect("value") - exact).abs() < 4.0 * stderr);
    assert_eq!(v["stats"]["pairs"], 2);
    assert_eq!(v["stats"]["rays"], 1024);
}

#[test]
fn output_is_identical_on_one_and_two_threads() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = scene_path("cornell-box");
    for method in ["area", "auto"] {
        let mut outputs = Vec::new();
        for threads in ["1", "2"] {
            let out = dir.path().join(format!("ff{method}{threads}.json"));
            let o = run_cli(
                &[
                    "formfactors",
                    scene.to_str().expect("utf8"),
                    "--method",
                    method,
                    "--patch-size",
                    "150",
                    "--samples",
                    "64",
                    "--quiet",
                    "--json",
                    out.to_str().expect("utf8"),
                ],
                &[("RAYON_NUM_THREADS", threads)],
            );
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            outputs.push(json_without_timing(&out));
        }
        assert!(outputs[0]["form_factors"].as_array().expect("ff").len() > 1000);
        assert_eq!(outputs[0], outputs[1], "{method}");
        if method == "auto" {
            let unoccluded = outputs[0]["stats"]["unoccluded_without_rays"].as_u64();
            assert!(unoccluded.expect("counted") > 1000);
        }
    }
}

#[test]
fn auto_is_the_default_and_reports_shafts_target_and_reciprocity() {
    let scene = scene_path("perpendicular-squares");
    let o = run_cli(
        &[
            "formfactors",
            scene.to_str().expect("utf8"),
            "--target-error",
            "1%",
            "--reciprocity",
            "average",
            "--quiet",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    for key in [
        "2 unoccluded pairs solved without rays",
        "reciprocity  largest violation",
        "closure",
    ] {
        assert!(stdout.contains(key), "summary lacks {key}: {stdout}");
    }
}

#[test]
fn bad_accuracy_options_exit_nonzero_and_write_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out.json");
    let scene = scene_path("parallel-squares");
    let s = scene.to_str().expect("utf8");
    let o_ = out.to_str().expect("utf8");
    let cases: [&[&str]; 4] = [
        &["--target-error", "-1"],
        &[
            "--target-error",
            "1e-3",
            "--min-samples",
            "512",
            "--max-samples",
            "64",
        ],
        &["--target-error", "1e-3", "--method", "area"],
        &["--method", "hemisphere"],
    ];
    for extra in cases {
        let mut args = vec!["formfactors", s, "--json", o_];
        args.extend_from_slice(extra);
        let o = run_cli(&args, &[]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{extra:?} accepted");
        assert!(
            !stderr.contains("panicked") && !stderr.is_empty(),
            "{stderr}"
        );
        assert!(!out.exists(), "{extra:?} wrote output");
    }
}

#[test]
fn bad_input_exits_nonzero_with_a_message_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let bad = dir.path().join("bad.obj");
    fs::write(&bad, "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n").expect("write");
    let out = dir.path().join("out.json");
    let o = run_cli(
        &[
            "formfactors",
            bad.to_str().expect("utf8"),
            "--json",
            out.to_str().expect("utf8"),
        ],
        &[],
    );
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("bad.obj:2") && stderr.contains("not finite"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!out.exists());
    assert_eq!(
        fs::read_dir(dir.path()).expect("dir").count(),
        1,
        "no temporary files left"
    );
}

#[test]
fn warnings_are_counted_in_the_summary() {
    let scene = scene_path("cornell-box");
    let o = run_cli(
        &[
            "formfactors",
            scene.to_str().expect("utf8"),
            "--samples",
            "16",
            "--quiet",
        ],
        &[],
    );
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("(1 warning)"));
    assert!(String::from_utf8_lossy(&o.stderr).contains("red_wall"));
}
