//! Bake's default on a scene above the full matrix's threshold, the shipped Cornell box
//! (2,464 patches): the hierarchy with its full gather and two residual passes must agree
//! with the path tracer in every window a user looks at, within its own error bar, and that
//! bar must be tight enough to mean something.

use crate::support::{run_cli, scene_path};

/// The Cornell windows of `docs/pathtrace.md` at 64×64 (the 128×128 rectangles halved).
const WINDOWS: &[&str] = &[
    "back=35,12,46,29",
    "ceiling=12,1,25,5",
    "floor=10,56,27,62",
    "red=1,15,7,50",
    "green=57,15,63,50",
    "tall=21,28,32,50",
];

/// `ratio ± bar` and `z` of every `window NAME …` line of `radiosity verify`.
fn windows(report: &str) -> Vec<(String, f64, f64, f64)> {
    report
        .lines()
        .filter_map(|l| l.trim().strip_prefix("window "))
        .map(|l| {
            let words: Vec<&str> = l.split_whitespace().collect();
            let num = |k: usize| {
                words[k]
                    .trim_end_matches(')')
                    .parse::<f64>()
                    .expect("number")
            };
            let z = words.iter().position(|w| *w == "z").expect("z") + 1;
            (words[0].to_string(), num(2), num(4), num(z))
        })
        .collect()
}

#[test]
fn the_default_bake_of_the_cornell_box_agrees_with_the_path_tracer_in_every_window() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = |n: &str| dir.path().join(n).to_str().expect("utf8").to_string();
    let scene = scene_path("cornell-box");
    let scene = scene.to_str().expect("utf8");
    let size = ["--width", "64", "--height", "64", "--quiet"];
    let mut args = vec!["pathtrace", scene, "--out"];
    let reference = s("ref.exr");
    args.extend([reference.as_str(), "--spp", "1024"]);
    args.extend(size);
    let o = run_cli(&args, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let baked = s("bake.exr");
    let mut args = vec!["bake", scene, "--out", baked.as_str(), "--layers", "stderr"];
    args.extend(size);
    let o = run_cli(&args, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut args = vec!["verify", baked.as_str(), "--reference", reference.as_str()];
    for w in WINDOWS {
        args.extend(["--window", w]);
    }
    let o = run_cli(&args, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = String::from_utf8_lossy(&o.stdout);
    let found = windows(&report);
    assert_eq!(found.len(), WINDOWS.len(), "{report}");
    for (name, ratio, bar, z) in found {
        eprintln!("{name}: {ratio} ± {bar}, z {z}");
        // Within three of its own bars (the bake's and the reference's together), and within
        // 1.5 % (measured within 0.8 % at 128×128): a default that regressed to the old
        // hierarchy (up to 16 % off in these windows) fails.
        assert!(z.abs() <= 3.0, "{name}: z {z}\n{report}");
        assert!(
            (ratio - 1.0).abs() <= 0.015,
            "{name}: ratio {ratio}\n{report}"
        );
        // The bar is the error a user reads: it must not hide a 5 % error either.
        assert!(bar <= 0.05, "{name}: bar {bar}\n{report}");
    }
}
