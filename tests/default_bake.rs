//! Bake's default on a scene above the full matrix's threshold, the shipped Cornell box
//! (2,464 patches): the hierarchy with its full gather and two residual passes must agree
//! with the path tracer in every window a user looks at, within its own error bar, and that
//! bar must be calibrated: it covers the error of the image's blocks without overstating it.

use crate::support::{run_cli, scene_path};

/// The Cornell windows of `docs/pathtrace.md` at 128×128.
const WINDOWS: &[&str] = &[
    "back=70,25,92,58",
    "ceiling=25,3,50,10",
    "floor=20,112,55,124",
    "red=2,30,14,100",
    "green=114,30,126,100",
    "tall=42,56,64,100",
];

/// An 8×8 pixel window across the lamp's rim: at 16 samples per pixel its coverage is known
/// to several percent only (−9 % off here), which the bar must say: without the camera
/// samples' spread in the bake's noise it was 5.7 bars off.
const LAMP_RIM: &str = "lamp_rim=56,8,64,16";

/// The first number after `after` (skipping words such as `median`) in the first line of
/// `report` that holds `line`.
fn number_in(report: &str, line: &str, after: &str) -> f64 {
    let rest = report
        .lines()
        .filter(|l| l.contains(line))
        .find_map(|l| l.split_once(after).map(|(_, rest)| rest))
        .unwrap_or_else(|| panic!("no `{line}` … `{after}` in\n{report}"));
    rest.split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .find_map(|w| w.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("no number after `{after}`: {rest}"))
}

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
    let size = ["--width", "128", "--height", "128", "--quiet"];
    let mut args = vec!["pathtrace", scene, "--out"];
    let reference = s("ref.exr");
    // 2,304 samples: the reference's 32×32 blocks are then known to 0.06 %, a third of the
    // bake's median block error, so that the bake's bars are judged against its own error.
    args.extend([reference.as_str(), "--spp", "2304"]);
    args.extend(size);
    let o = run_cli(&args, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let baked = s("bake.exr");
    let mut args = vec!["bake", scene, "--out", baked.as_str(), "--layers", "stderr"];
    args.extend(size);
    let o = run_cli(&args, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut args = vec!["verify", baked.as_str(), "--reference", reference.as_str()];
    for w in WINDOWS.iter().chain([&LAMP_RIM]) {
        args.extend(["--window", w]);
    }
    let o = run_cli(&args, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = String::from_utf8_lossy(&o.stdout);
    let mut found = windows(&report);
    assert_eq!(found.len(), WINDOWS.len() + 1, "{report}");
    let (_, _, _, z) = found.pop().expect("the rim window");
    assert!(z.abs() <= 3.0, "the lamp's rim: z {z}\n{report}");
    for (name, ratio, bar, z) in found {
        eprintln!("{name}: {ratio} ± {bar}, z {z}");
        // Within three of its own bars (the bake's and the reference's together), and within
        // 1.5 % (measured within 0.8 %): a default that regressed to the old hierarchy (up to
        // 16 % off in these windows) fails.
        assert!(z.abs() <= 3.0, "{name}: z {z}\n{report}");
        assert!(
            (ratio - 1.0).abs() <= 0.015,
            "{name}: ratio {ratio}\n{report}"
        );
        // The bar is the error a user reads: it must not hide a 5 % error either.
        assert!(bar <= 0.05, "{name}: bar {bar}\n{report}");
    }
    // The calibration of the targets over the 16 blocks of 32×32: at least 95 % of
    // them (per channel) within 3 bars, and the median bar at most 3× the median error
    // (measured 100 % and 2.4×; with each leaf's error bar added up over a pixel's bounce
    // rays as if fully correlated it was 4.9×).
    let within = number_in(&report, "blocks within 3 σ", ")");
    assert!(
        within >= 95.0,
        "{within} % of blocks within 3 bars\n{report}"
    );
    let bar = number_in(&report, "block error bar", "median");
    let over = number_in(&report, "block error bar", "(");
    eprintln!("median block bar {bar} %, {over}x the median error, {within} % within 3 bars");
    assert!(
        over <= 3.0,
        "the bar overstates the error {over}x\n{report}"
    );
}
