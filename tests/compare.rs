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
            "--error-range",
            "0.001,1",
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
    heat_map_pixels_have_the_colour_of_their_patch_error(&out);
}

/// Viridis from its definition (plotters' eight sRGB nodes at k/7, linearly interpolated).
fn viridis(t: f64) -> [f64; 3] {
    const N: [[f64; 3]; 8] = [
        [68.0, 1.0, 84.0],
        [70.0, 50.0, 127.0],
        [54.0, 92.0, 141.0],
        [39.0, 127.0, 143.0],
        [31.0, 162.0, 136.0],
        [74.0, 194.0, 110.0],
        [160.0, 219.0, 57.0],
        [254.0, 232.0, 37.0],
    ];
    let x = t.clamp(0.0, 1.0) * 7.0;
    let k = (x.floor() as usize).min(6);
    let f = x - k as f64;
    std::array::from_fn(|c| N[k][c] * (1.0 - f) + N[k + 1][c] * f)
}

/// Pixels well inside a patch: the patch's relative error, recomputed from the EXR's two
/// solutions, placed on the stated log scale [0.001, 1], gives the PNG's colour there.
fn heat_map_pixels_have_the_colour_of_their_patch_error(out: &std::path::Path) {
    use radiosity::output::exr::PATCH_ID_CHANNEL;
    use radiosity::output::{read_exr_channel, read_exr_channel_u32};
    let exr = out.join("radiosity-error.exr");
    let ch = |name: &str| read_exr_channel(&exr, name).expect(name);
    let ids = read_exr_channel_u32(&exr, PATCH_ID_CHANNEL).expect("ids");
    let mc = ["R", "G", "B"].map(|c| ch(&format!("monte_carlo.{c}")));
    let hc = ["R", "G", "B"].map(|c| ch(&format!("hemicube.{c}")));
    let front = ch("front.R");
    let stored = ch("relative_b.R");
    let decoder = png::Decoder::new(fs::File::open(out.join("radiosity-error.png")).expect("png"));
    let mut reader = decoder.read_info().expect("header");
    let mut rgb = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut rgb).expect("pixels");
    let (w, h, pw) = (48usize, 48usize, info.width as usize);
    assert!(pw > w, "the colour bar sits beside the image");
    let mut checked = 0;
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let k = y * w + x;
            let inside = (-1..=1).all(|dy: isize| {
                (-1..=1).all(|dx: isize| {
                    let q = (y as isize + dy) as usize * w + (x as isize + dx) as usize;
                    ids[q] == ids[k] && front[q] > 0.99
                })
            });
            if !inside || ids[k] == u32::MAX {
                continue;
            }
            let dif: f64 = (0..3).map(|c| f64::from((hc[c][k] - mc[c][k]).abs())).sum();
            let sum: f64 = (0..3).map(|c| f64::from(mc[c][k])).sum();
            let rel = dif / sum;
            assert!((f64::from(stored[k]) - rel).abs() <= 1e-4 * rel + 1e-6);
            let want = viridis((rel / 1e-3).log10() / 3.0);
            let at = (y * pw + x) * 3;
            for c in 0..3 {
                let got = f64::from(rgb[at + c]);
                // The solutions are stored as f32: one code of rounding either way.
                assert!(
                    (got - want[c]).abs() <= 1.5,
                    "pixel ({x}, {y}) patch {}: error {rel}, colour {:?} against {want:?}",
                    ids[k],
                    &rgb[at..at + 3]
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 200, "only {checked} interior pixels");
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
    let o = run_cli(
        &[
            "compare",
            scene.to_str().expect("utf8"),
            "--error-range",
            "0,1",
            "--out",
            out.to_str().expect("utf8"),
        ],
        &[],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--error-range") && err.contains("LO > 0"),
        "{err}"
    );
    assert!(!out.exists());
}

/// A unit square `name` at height `z` facing up (`up`) or down, with corners `(x0, y0)` and
/// side `s`, as OBJ text (vertex indices from `base + 1`).
fn square(name: &str, mtl: &str, [x0, y0, z]: [f64; 3], s: f64, up: bool, base: usize) -> String {
    let c = [(x0, y0), (x0 + s, y0), (x0 + s, y0 + s), (x0, y0 + s)];
    let mut t = format!("o {name}\nusemtl {mtl}\n");
    for (x, y) in c {
        t += &format!("v {x} {y} {z}\n");
    }
    let (a, b, c, d) = (base + 1, base + 2, base + 3, base + 4);
    t += &if up {
        format!("f {a} {b} {c} {d}\n")
    } else {
        format!("f {d} {c} {b} {a}\n")
    };
    t
}

/// Runs `compare` on the OBJ `body` and returns the summary and the printed text.
fn compare_scene(body: &str, extra: &[&str]) -> (Value, String, String) {
    let dir = tempfile::tempdir().expect("tempdir");
    let obj = dir.path().join("s.obj");
    fs::write(
        dir.path().join("s.mtl"),
        "newmtl light\nKd 0.5 0.5 0.5\nKe 10 10 10\nnewmtl grey\nKd 0.5 0.5 0.5\n",
    )
    .expect("mtl");
    fs::write(&obj, format!("mtllib s.mtl\n{body}")).expect("obj");
    let out = dir.path().join("cmp");
    let mut args = vec![
        "compare",
        obj.to_str().expect("utf8"),
        "--samples",
        "4096",
        "--width",
        "16",
        "--height",
        "16",
        "--spp",
        "1",
        "--quiet",
        "--out",
        out.to_str().expect("utf8"),
    ];
    args.extend_from_slice(extra);
    let o = run_cli(&args, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).expect("json"))
            .expect("parses");
    let csv = fs::read_to_string(out.join("causes.csv")).expect("causes.csv");
    (
        summary,
        String::from_utf8_lossy(&o.stdout).into_owned(),
        csv,
    )
}

/// The dominant cause is `want` by both measures, and the CSV agrees with the JSON.
fn assert_dominant(summary: &Value, stdout: &str, csv: &str, want: &str) {
    assert_eq!(summary["dominant_cause"].as_str(), Some(want), "{stdout}");
    assert!(stdout.contains(&format!("dominant     {want}")), "{stdout}");
    let causes = summary["causes"].as_array().expect("causes");
    let get = |c: &Value, k: &str| c[k].as_f64().expect(k);
    let best = causes
        .iter()
        .max_by(|a, b| get(a, "area_weighted_abs").total_cmp(&get(b, "area_weighted_abs")))
        .expect("a cause");
    assert_eq!(best["cause"].as_str(), Some(want), "{causes:?}");
    let shares: f64 = causes.iter().map(|c| get(c, "radiosity_share")).sum();
    assert!((shares - 1.0).abs() < 1e-9, "{causes:?}");
    // The causes split the entries and the area-weighted |dF| of the whole comparison.
    let count: u64 = causes.iter().map(|c| c["count"].as_u64().expect("n")).sum();
    assert_eq!(Some(count), summary["entries"]["entries"].as_u64());
    let sum: f64 = causes.iter().map(|c| get(c, "area_weighted_abs")).sum();
    let all = summary["entries"]["area_weighted_abs"]
        .as_f64()
        .expect("all");
    assert!((sum - all).abs() <= 1e-9 * all, "{sum} against {all}");
    let line = csv
        .lines()
        .find(|l| l.starts_with(&format!("{want},")))
        .expect("row of the cause");
    let count_csv: u64 = line.split(',').nth(1).expect("count").parse().expect("n");
    let entry = causes.iter().find(|c| c["cause"] == want).expect("cause");
    assert_eq!(Some(count_csv), entry["count"].as_u64());
    assert!(get(entry, "radiosity_share") > 0.5, "{causes:?}");
}

#[test]
fn two_close_parallel_plates_err_by_proximity() {
    // Unit plates 0.1 apart, split 2 × 2: every centroid is within 2 diameters of every
    // patch of the other plate, and nothing blocks.
    let body = square("bottom", "light", [0.0, 0.0, 0.0], 1.0, true, 0)
        + &square("top", "grey", [0.0, 0.0, 0.1], 1.0, false, 4);
    let (s, out, csv) = compare_scene(&body, &["--patch-size", "0.5", "--resolution", "64"]);
    assert_dominant(&s, &out, &csv, "proximity");
}

#[test]
fn a_small_far_light_errs_by_aliasing() {
    // A 0.02 light 5 above a unit floor covers ~0.02 pixels of the floor's R = 64 hemicube.
    let body = square("floor", "grey", [0.0, 0.0, 0.0], 1.0, true, 0)
        + &square("light", "light", [0.49, 0.49, 5.0], 0.02, false, 4);
    let (s, out, csv) = compare_scene(&body, &["--resolution", "64"]);
    assert_dominant(&s, &out, &csv, "aliasing");
}

#[test]
fn a_blocker_that_hides_only_the_centroid_errs_by_visibility() {
    // Unit floor and light 10 apart; a 0.12 square (two faces 0.001 apart) 1 above the
    // floor's centre covers the light from the centroid (0.06 / 1 > 0.5 / 10) but from
    // only a few per cent of the floor.
    let body = square("floor", "grey", [0.0, 0.0, 0.0], 1.0, true, 0)
        + &square("light", "light", [0.0, 0.0, 10.0], 1.0, false, 4)
        + &square("under", "grey", [0.44, 0.44, 1.0], 0.12, false, 8)
        + &square("over", "grey", [0.44, 0.44, 1.001], 0.12, true, 12);
    let (s, out, csv) = compare_scene(&body, &["--resolution", "64"]);
    assert_dominant(&s, &out, &csv, "visibility");
}

#[test]
fn a_resolution_sweep_matches_single_runs_and_draws_its_plot() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = scene_path("cornell-box");
    let run = |out: &std::path::Path, r: &str, s: &str| {
        let o = run_cli(
            &[
                "compare",
                scene.to_str().expect("utf8"),
                "--samples",
                "64",
                "--resolution",
                r,
                "--hemicube-samples",
                s,
                "--width",
                "16",
                "--height",
                "16",
                "--spp",
                "1",
                "--quiet",
                "--out",
                out.to_str().expect("utf8"),
            ],
            &[],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let sweep = dir.path().join("sweep");
    run(&sweep, "16,32", "4");
    let single = dir.path().join("single");
    run(&single, "32", "1");
    let csv = fs::read_to_string(sweep.join("causes-vs-resolution.csv")).expect("csv");
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    // S = 1 and S = 4, two resolutions, four causes.
    assert_eq!(rows.len(), 16, "{csv}");
    assert_eq!(
        rows.iter().filter(|r| r[0] == "4" && r[1] == "16").count(),
        4
    );
    // The sweep's S = 1, R = 32 rows are the single run's cause table.
    let table = fs::read_to_string(single.join("causes.csv")).expect("causes");
    for line in table.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        let row = rows
            .iter()
            .find(|r| r[0] == "1" && r[1] == "32" && r[3] == c[0])
            .expect("row");
        assert_eq!(&row[4..], &c[1..], "{line}");
    }
    for ext in ["png", "svg"] {
        let len = fs::metadata(sweep.join(format!("causes-vs-resolution.{ext}")))
            .expect("plot")
            .len();
        assert!(len > 1000, "{ext}: {len} bytes");
    }
}
