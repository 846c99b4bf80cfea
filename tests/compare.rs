//! `radiosity compare`: its files exist and parse, and its numbers match a direct computation.

use std::fs;

use radiosity::formfactor::hemicube::Weighting;
use radiosity::formfactor::{compute_hemicube, HemicubeOptions};
use serde_json::Value;

use crate::support::{area_form_factors, load, run_cli, scene_path};

/// One parsed row of `entries.csv`.
struct Row {
    i: usize,
    j: usize,
    f_mc: f64,
    stderr_mc: f64,
    f_h: f64,
    diff: f64,
}

fn parse_csv(text: &str) -> Vec<Row> {
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("i,j,f_mc,stderr_mc,f_hemicube,difference,stderr_hemicube")
    );
    lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            assert_eq!(c.len(), 7, "{l}");
            let num = |k: usize| c[k].parse::<f64>().expect("number");
            Row {
                i: c[0].parse().expect("i"),
                j: c[1].parse().expect("j"),
                f_mc: num(2),
                stderr_mc: num(3),
                f_h: num(4),
                diff: num(5),
            }
        })
        .collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn compare_writes_files_whose_numbers_match_a_direct_computation() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("cmp");
    let scene_file = scene_path("cornell-box");
    let o = run_cli(
        &[
            "compare",
            scene_file.to_str().expect("utf8"),
            "--method",
            "area",
            "--samples",
            "256",
            "--resolution",
            "32",
            "--width",
            "48",
            "--height",
            "48",
            "--spp",
            "1",
            "--quiet",
            "--out",
            out.to_str().expect("utf8"),
        ],
        &[],
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for key in [
        "exceed 3 Monte Carlo",
        "row sums",
        "radiosity",
        "hemicube",
        "area",
    ] {
        assert!(stdout.contains(key), "summary lacks {key}: {stdout}");
    }
    let rows = parse_csv(&fs::read_to_string(out.join("entries.csv")).expect("csv"));
    let summary: Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).expect("json"))
            .expect("parses");
    let exr = radiosity::output::read_exr_summary(&out.join("radiosity-error.exr")).expect("exr");
    assert_eq!((exr.width, exr.height), (48, 48));
    assert!(
        exr.channels.iter().any(|c| c == "relative.R"),
        "{:?}",
        exr.channels
    );
    assert!(
        fs::metadata(out.join("radiosity-error.png"))
            .expect("png")
            .len()
            > 100
    );

    // The CSV against the library run directly on the same patches, seed and settings.
    let scene = load("cornell-box");
    let (mc, mc_stats) = area_form_factors(&scene, 256, 0);
    let options = HemicubeOptions {
        resolution: 32,
        samples: 1,
        weighting: Weighting::Delta,
        rotate: false,
        seed: 0,
    };
    let (hc, _) = compute_hemicube(&scene, &options, &|| {}).expect("hemicube");
    for r in &rows {
        assert_eq!(r.f_mc, mc.get(r.i, r.j) as f64, "({}, {})", r.i, r.j);
        assert_eq!(r.f_h, hc.get(r.i, r.j) as f64, "({}, {})", r.i, r.j);
        assert_eq!(r.diff, r.f_h - r.f_mc);
    }
    let union = (0..scene.patches.len())
        .flat_map(|i| (0..scene.patches.len()).map(move |j| (i, j)))
        // Stored entries: a Monte Carlo pair with every ray blocked is stored as 0 with a bar.
        .filter(|&(i, j)| mc.entry(i, j).is_some() || hc.get(i, j) > 0.0)
        .count();
    assert_eq!(rows.len(), union);

    // Two metrics recomputed from the CSV rows.
    let e = &summary["entries"];
    let max_abs = rows.iter().map(|r| r.diff.abs()).fold(0.0, f64::max);
    let exceeding = rows
        .iter()
        .filter(|r| r.diff.abs() > 3.0 * r.stderr_mc)
        .count();
    assert!(close(e["max_abs"].as_f64().expect("max"), max_abs));
    assert_eq!(e["exceeding"].as_u64().expect("count") as usize, exceeding);
    assert_eq!(e["entries"].as_u64().expect("count") as usize, rows.len());
    let rms = (rows.iter().map(|r| r.diff * r.diff).sum::<f64>() / rows.len() as f64).sqrt();
    assert!(close(e["rms_abs"].as_f64().expect("rms"), rms));
    // The hemicube differs from the reference by more than noise somewhere (it is not MC).
    assert!(exceeding > 0);
    assert_eq!(summary["monte_carlo"]["rays"].as_u64(), Some(mc_stats.rays));
    assert!(summary["hemicube"]["seconds"].as_f64().expect("seconds") >= 0.0);
    assert!(summary["radiosity"]["max_abs"].as_f64().expect("B error") > 0.0);
}

#[test]
fn compare_rejects_an_odd_resolution_before_writing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("cmp");
    let scene = scene_path("parallel-squares");
    let o = run_cli(
        &[
            "compare",
            scene.to_str().expect("utf8"),
            "--resolution",
            "7",
            "--out",
            out.to_str().expect("utf8"),
        ],
        &[],
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("even"));
    assert!(!out.exists());
}
