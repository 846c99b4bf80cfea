//! View3D interop: `.vs3` input, View3D's `out=0` file and the sparse form, on View3D's own
//! cases, every value against a closed form or an independent computation in this file.

use std::fs;
use std::path::{Path, PathBuf};

use glam::DVec3;
use radiosity::scene::{self, vs3, LoadOptions, SceneError};

use crate::support::howell::{parallel_rectangles, perpendicular_rectangles};
use crate::support::lambert::point_to_polygon;
use crate::support::run_cli;

/// The unit cube, as in View3D's manual (`encl=0` here: conditioning is tested apart).
const CUBE: &str = "T The unit cube
C encl=0 list=3 eps=1e-4
F 3
!  #   x    y    z      coordinates of vertices
V  1   0.   0.   0.
V  2   1.   0.   0.
V  3   1.   1.   0.
V  4   0.   1.   0.
V  5   0.   0.   1.
V  6   1.   0.   1.
V  7   1.   1.   1.
V  8   0.   1.   1.
!  #   v1  v2  v3  v4 base cmb  emit  name
S  1    1   2   3   4   0   0   0.50  zeq0
S  2    1   4   8   5   0   0   0.50  xeq0
S  3    1   5   6   2   0   0   0.50  yeq0
S  4    7   6   5   8   0   0   0.50  zeq1
S  5    7   3   2   6   0   0   0.50  xeq1
S  6    7   8   4   3   0   0   0.50  yeq1
End of data
";

/// Two unit squares 1 apart, a 0.5 × 0.5 square at mid-height over one corner.
const SQUARE_OBSTRUCTION: &str = "T Two squares with a square obstruction in between
C encl=0 list=3
F 3
V  1   0.   0.   0.
V  2   1.   0.   0.
V  3   1.   1.   0.
V  4   0.   1.   0.
V  5   0.   0.   1.
V  6   1.   0.   1.
V  7   1.   1.   1.
V  8   0.   1.   1.
V  9   0.   0.   .5
V 10   .5   0.   .5
V 11   .5   .5   .5
V 12   0.   .5   .5
S  1    1   2   3   4   0   0   0.50  zeq0.0
S  2    7   6   5   8   0   0   0.50  zeq1.0
S  3    9  10  11  12   0   0   0.50  zeq0.5
End of data
";

/// Pinney & Bean test 4, the L-shaped room of View3D's manual: ceiling 7 and floor 8 are
/// each combined from three rectangles. `CMB` is replaced by the cmb column of 9–12.
const L_ROOM: &str = "T  Pinney & Bean test 4: L shaped room
C  encl=0 list=2 eps=1.e-4 maxu=8 maxo=8 mino=0 emit=0
F  3
V  1   0.   3.   3.
V  2   1.   3.   3.
V  3   0.   3.   0.
V  4   1.   3.   0.
V  5   0.   1.   0.
V  6   1.   1.   0.
V  7   3.   1.   0.
V  8   0.   0.   0.
V  9   1.   0.   0.
V 10   3.   0.   0.
V 11   0.   0.   3.
V 12   1.   0.   3.
V 13   3.   0.   3.
V 14   0.   1.   3.
V 15   1.   1.   3.
V 16   3.   1.   3.
S  1   11  13  10   8   0   0   0.90  srf-1
S  2   10  13  16   7   0   0   0.90  srf-2
S  3    6   7  16  15   0   0   0.90  srf-3
S  4    4   6  15   2   0   0   0.90  srf-4
S  5    3   4   2   1   0   0   0.90  srf-5
S  6    8   3   1  11   0   0   0.90  srf-6
S  7   11  14  15  12   0   0   0.90  srf-7
S  8    8   9   6   5   0   0   0.90  srf-8
S  9    1   2  15  14   0   C7  0.90  srf-7b    ! surfaces that combine
S 10   15  16  13  12   0   C7  0.90  srf-7c
S 11    5   6   4   3   0   C8  0.90  srf-8b
S 12    9  10   7   6   0   C8  0.90  srf-8c
End of data
";

fn l_room(combined: bool) -> String {
    L_ROOM
        .replace("C7", if combined { "7" } else { "0" })
        .replace("C8", if combined { "8" } else { "0" })
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    fs::write(&path, text).expect("write case");
    path
}

/// View3D's `out=0` file, read as View3D's `ReadF0s` does.
struct Dense {
    header: Vec<String>,
    areas: Vec<f64>,
    f: Vec<Vec<f64>>,
    emit: Vec<f64>,
    lines: Vec<String>,
}

fn read_dense(path: &Path) -> Dense {
    let text = fs::read_to_string(path).expect("dense file");
    let lines: Vec<String> = text.lines().map(str::to_string).collect();
    let nums = |l: &str| -> Vec<f64> { l.split(' ').map(|x| x.parse().expect("number")).collect() };
    let header: Vec<String> = lines[0].split_whitespace().map(str::to_string).collect();
    let n: usize = header[5].parse().expect("N");
    assert_eq!(lines.len(), n + 3, "header, areas, N rows, emissivities");
    Dense {
        header,
        areas: nums(&lines[1]),
        f: (0..n).map(|k| nums(&lines[2 + k])).collect(),
        emit: nums(&lines[n + 2]),
        lines,
    }
}

/// The sparse file: `(i, j, F, sigma)` with 1-based indices, `#` lines skipped.
fn read_sparse(path: &Path) -> Vec<(usize, usize, f64, f64)> {
    fs::read_to_string(path)
        .expect("sparse file")
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            assert_eq!(w.len(), 4, "{l}");
            (
                w[0].parse().expect("i"),
                w[1].parse().expect("j"),
                w[2].parse().expect("F"),
                w[3].parse().expect("sigma"),
            )
        })
        .collect()
}

fn sparse_get(s: &[(usize, usize, f64, f64)], i: usize, j: usize) -> (f64, f64) {
    s.iter()
        .find(|e| e.0 == i && e.1 == j)
        .map_or((0.0, 0.0), |e| (e.2, e.3))
}

/// Runs `formfactors CASE --view3d-out --sparse-out` and reads both files.
fn run_case(dir: &Path, case: &Path, extra: &[&str]) -> (Dense, Vec<(usize, usize, f64, f64)>) {
    let dense = dir.join("case.vf");
    let sparse = dir.join("case.txt");
    let mut args = vec![
        "formfactors",
        case.to_str().expect("utf-8 path"),
        "--quiet",
        "--view3d-out",
        dense.to_str().expect("utf-8 path"),
        "--sparse-out",
        sparse.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(extra);
    let out = run_cli(&args, &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (read_dense(&dense), read_sparse(&sparse))
}

/// Gauss–Legendre nodes and weights on [0, 1] (Newton on the Legendre recurrence).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (1..=n)
        .map(|k| {
            let mut x = (std::f64::consts::PI * (k as f64 - 0.25) / (n as f64 + 0.5)).cos();
            let mut dp = 0.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for m in 2..=n {
                    let p2 = ((2 * m - 1) as f64 * x * p1 - (m - 1) as f64 * p0) / m as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    break;
                }
            }
            ((1.0 - x) / 2.0, 1.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// `∫∫_[0,s]² f(x, y) dx dy / s²` by a tensor Gauss–Legendre rule.
fn mean_over_square(s: f64, f: impl Fn(f64, f64) -> f64) -> f64 {
    let rule = gauss_legendre(40);
    let mut sum = 0.0;
    for &(u, wu) in &rule {
        for &(v, wv) in &rule {
            sum += wu * wv * f(s * u, s * v);
        }
    }
    sum
}

fn rect(x0: f64, x1: f64, y0: f64, y1: f64, z: f64) -> [DVec3; 4] {
    [
        DVec3::new(x0, y0, z),
        DVec3::new(x1, y0, z),
        DVec3::new(x1, y1, z),
        DVec3::new(x0, y1, z),
    ]
}

/// A value against its exact answer: within 4 error bars plus `slack` (rounding of the
/// file's digits, f32 storage).
fn assert_close(what: &str, got: f64, sigma: f64, exact: f64, slack: f64) {
    let tol = 4.0 * sigma + slack;
    assert!(
        (got - exact).abs() <= tol,
        "{what}: {got} ± {sigma}, exact {exact}, off by {:.3e} > {tol:.3e}",
        (got - exact).abs()
    );
    println!("{what}: {got:.9} ± {sigma:.2e} (exact {exact:.9})");
}

#[test]
fn the_unit_cube_matches_the_closed_forms_in_view3ds_layout() {
    let opposite = parallel_rectangles(1.0, 1.0, 1.0);
    let adjacent = perpendicular_rectangles(1.0, 1.0, 1.0);
    assert!((opposite - 0.19982489569838746).abs() < 1e-15);
    assert!((adjacent - 0.20004377607540316).abs() < 1e-15);
    let dir = tempfile::tempdir().expect("tempdir");
    let case = write(dir.path(), "cube.vs3", CUBE);
    let (dense, sparse) = run_case(dir.path(), &case, &[]);
    assert_eq!(dense.header[2..], ["0", "0", "0", "6"]);
    assert_eq!(dense.lines[0].len(), 30, "header padded to 30 characters");
    assert_eq!(dense.lines[1], "1 1 1 1 1 1");
    assert_eq!(dense.lines[8], "0.500 0.500 0.500 0.500 0.500 0.500");
    assert_eq!(dense.areas, vec![1.0; 6]);
    assert_eq!(dense.emit, vec![0.5; 6]);
    let header = fs::read_to_string(dir.path().join("case.txt")).expect("sparse");
    assert!(header.contains("# title The unit cube\n"));
    assert!(header.contains("# surface 4 1e0 0.5 zeq1 (4)\n"));
    // Opposite faces: 1–4, 2–5, 3–6.
    for i in 0..6 {
        for j in 0..6 {
            let exact = match (i, j) {
                _ if i == j => 0.0,
                _ if (i + 3) % 6 == j => opposite,
                _ => adjacent,
            };
            let (v, s) = sparse_get(&sparse, i + 1, j + 1);
            assert_close(
                &format!("cube F{}{} (sparse)", i + 1, j + 1),
                v,
                s,
                exact,
                1e-7,
            );
            assert_close(
                &format!("cube F{}{} (dense)", i + 1, j + 1),
                dense.f[i][j],
                s,
                exact,
                5e-7 + 1e-7,
            );
        }
    }
    // View3D's manual prints these digits for the cube.
    assert_eq!(
        dense.lines[2],
        "0.000000 0.200044 0.200044 0.199825 0.200044 0.200044"
    );
}

#[test]
fn two_squares_with_a_blocker_match_the_shadow_projection() {
    // From x = (x0, y0, 0) the blocker [0, ½]² at z = ½ throws its shadow on z = 1 over
    // 2p − x, the unit square [−x0, 1 − x0] × [−y0, 1 − y0]: the top square is visible
    // except for [0, 1 − x0] × [0, 1 − y0].
    let top = rect(0.0, 1.0, 0.0, 1.0, 1.0);
    let f12 = mean_over_square(1.0, |x0, y0| {
        let x = DVec3::new(x0, y0, 0.0);
        point_to_polygon(x, DVec3::Z, &top)
            - point_to_polygon(x, DVec3::Z, &rect(0.0, 1.0 - x0, 0.0, 1.0 - y0, 1.0))
    });
    // The blocker (front up) sees the top square unobstructed, from half a unit below.
    let f32_ = mean_over_square(0.5, |x0, y0| {
        point_to_polygon(DVec3::new(x0, y0, 0.5), DVec3::Z, &top)
    });
    let unblocked = parallel_rectangles(1.0, 1.0, 1.0);
    assert!(f12 < unblocked && f12 > unblocked - 0.25 / std::f64::consts::PI);
    let dir = tempfile::tempdir().expect("tempdir");
    let case = write(dir.path(), "squares.vs3", SQUARE_OBSTRUCTION);
    let (dense, sparse) = run_case(dir.path(), &case, &[]);
    assert_eq!(dense.areas, vec![1.0, 1.0, 0.25]);
    let exact = [[0.0, f12, 0.0], [f12, 0.0, 0.25 * f32_], [0.0, f32_, 0.0]];
    for (i, row) in exact.iter().enumerate() {
        for (j, &want) in row.iter().enumerate() {
            let (v, s) = sparse_get(&sparse, i + 1, j + 1);
            assert_close(&format!("squares F{}{}", i + 1, j + 1), v, s, want, 2e-7);
            assert!(
                (dense.f[i][j] - v).abs() <= 5.1e-7,
                "dense and sparse agree"
            );
        }
    }
}

#[test]
fn the_l_shaped_room_merges_its_combined_surfaces_area_weighted() {
    let dir = tempfile::tempdir().expect("tempdir");
    let split = write(dir.path(), "l-split.vs3", &l_room(false));
    let (dense_split, parts) = run_case(dir.path(), &split, &[]);
    assert_eq!(dense_split.areas.len(), 12);
    // Directly opposed pieces of floor and ceiling see each other unobstructed.
    let (v, s) = sparse_get(&parts, 8, 7);
    assert_close(
        "L room F(8, 7)",
        v,
        s,
        parallel_rectangles(1.0, 1.0, 3.0),
        2e-7,
    );
    let (v, s) = sparse_get(&parts, 11, 9);
    assert_close(
        "L room F(8b, 7b)",
        v,
        s,
        parallel_rectangles(1.0, 2.0, 3.0),
        2e-7,
    );
    // A closed room: every row sums to 1 within its error bar.
    for i in 1..=12 {
        let row: Vec<_> = parts.iter().filter(|e| e.0 == i).collect();
        let sum: f64 = row.iter().map(|e| e.2).sum();
        let sigma = row.iter().map(|e| e.3 * e.3).sum::<f64>().sqrt();
        assert_close(&format!("L room row {i} sum"), sum, sigma, 1.0, 1e-6);
    }
    let combined = write(dir.path(), "l-combined.vs3", &l_room(true));
    let (dense, merged) = run_case(dir.path(), &combined, &[]);
    // 12 input surfaces, 8 output surfaces: ceiling 7 and floor 8 are 5 m² each.
    assert_eq!(dense.header[5], "8");
    assert_eq!(dense.areas, vec![9.0, 3.0, 6.0, 6.0, 3.0, 9.0, 5.0, 5.0]);
    let group = |k: usize| match k {
        9 | 10 => 7,
        11 | 12 => 8,
        k => k,
    };
    let area = |k: usize| dense_split.areas[k - 1];
    for big_i in 1..=8 {
        for big_j in 1..=8 {
            // A_I F_IJ = Σ_{i∈I, j∈J} A_i F_ij from the run without combination.
            let (mut af, mut var) = (0.0, 0.0);
            for &(i, j, f, s) in &parts {
                if group(i) == big_i && group(j) == big_j {
                    af += area(i) * f;
                    var += (area(i) * s).powi(2);
                }
            }
            let a = dense.areas[big_i - 1];
            let (v, s) = sparse_get(&merged, big_i, big_j);
            assert!(
                (v - af / a).abs() <= 1e-12 + 1e-7 * v,
                "F{big_i}{big_j}: {v} vs {}",
                af / a
            );
            assert!((s - var.sqrt() / a).abs() <= 1e-12 + 1e-6 * s);
        }
        let row: Vec<_> = merged.iter().filter(|e| e.0 == big_i).collect();
        let sum: f64 = row.iter().map(|e| e.2).sum();
        let sigma = row.iter().map(|e| e.3 * e.3).sum::<f64>().sqrt();
        assert_close(
            &format!("L room merged row {big_i} sum"),
            sum,
            sigma,
            1.0,
            1e-6,
        );
    }
}

fn load_err(text: &str) -> String {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write(dir.path(), "bad.vs3", text);
    let err = scene::load(&path, &LoadOptions::default()).expect_err("must fail");
    assert!(
        matches!(err, SceneError::Syntax { .. } | SceneError::Parse { .. }),
        "{err}"
    );
    let msg = err.to_string();
    assert!(msg.contains("bad.vs3"), "names no file: {msg}");
    msg
}

#[test]
fn bad_vs3_input_is_refused_naming_the_line() {
    let cube = |from: &str, to: &str| CUBE.replacen(from, to, 1);
    let cases = [
        (cube("F 3", "F 3a"), ":3:", "F=3a"),
        (cube("F 3", "F 2"), ":3:", "F=2"),
        (
            cube(
                "S  1    1   2   3   4   0   0   0.50",
                "S  1    1   2   3   9   0   0   0.50",
            ),
            ":14:",
            "vertex '9'",
        ),
        (cube("0.50  zeq1", "1.50  zeq1"), ":17:", "emissivity"),
        (cube("0.50  yeq0", "0.001 yeq0"), ":16:", "emissivity"),
        (
            cube("V  3   1.   1.   0.", "V  3   1.   x    0."),
            ":7:",
            "'x'",
        ),
        (cube("V  5", "V  9"), ":9:", "in order"),
        (cube("C encl=0", "C encl=2"), ":2:", "encl=2"),
        (cube("C encl=0", "C foo=1"), ":2:", "foo"),
        (
            cube(
                "S  3    1   5   6   2   0   0",
                "S  3    1   5   6   2   0   3",
            ),
            ":16:",
            "cmb",
        ),
        (
            cube("S  2    1   4   8   5", "S  2    1   8   4   5"),
            ":15:",
            "zero area",
        ),
        (
            cube(
                "S  2    1   4   8   5   0   0",
                "S  2    1   4   8   5   1   0",
            ),
            ":15:",
            "subsurface",
        ),
        (cube("S  6", "M  6"), ":19:", "masking"),
    ];
    for (text, line, word) in cases {
        let msg = load_err(&text);
        assert!(
            msg.contains(line) && msg.contains(word),
            "expected {line} and '{word}': {msg}"
        );
    }
    let msg = load_err(&CUBE.replace("C encl=0 list=3 eps=1e-4", "C row=7"));
    assert!(msg.contains("row=7"), "{msg}");
}

#[test]
fn a_subsurface_is_cut_out_of_its_base_and_obstructions_only_block() {
    // A 1 × 1 window in the middle of a 3 × 3 wall, an obstruction plate beside them.
    let text = "T window
C encl=0 out=0
F 3
V 1 0 0 0
V 2 3 0 0
V 3 3 3 0
V 4 0 3 0
V 5 1 1 0
V 6 2 1 0
V 7 2 2 0
V 8 1 2 0
V 9 0 0 1
V 10 0 3 1
V 11 3 3 1
S 1 1 2 3 4 0 0 0.9 wall   ! base
S 2 5 6 7 8 1 0 0.5 window ! its subsurface
O 3 9 10 11 0 0 0 0.9 plate
End of data
";
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write(dir.path(), "window.vs3", text);
    let (case, scene) = vs3::read(&path, &LoadOptions::default()).expect("loads");
    assert_eq!(case.title, "window");
    assert_eq!(
        case.control.ignored,
        vec![("out".to_string(), "0".to_string())]
    );
    let area = |object: u32| -> f64 {
        scene
            .patches
            .iter()
            .filter(|p| p.object == object)
            .map(|p| p.area)
            .sum()
    };
    assert!(
        (area(0) - 8.0).abs() < 1e-6,
        "wall minus window: {}",
        area(0)
    );
    assert!((area(1) - 1.0).abs() < 1e-6);
    assert!((area(2) - 4.5).abs() < 1e-6);
    for p in &scene.patches {
        let expected = [0.1f32, 0.5, 0.0][p.object as usize];
        assert!(
            (p.reflectance[0] - expected).abs() < 1e-6,
            "ρ = 1 − ε, obstructions black"
        );
    }
    // The output has the wall and the window, not the plate.
    let (dense, _) = run_case(dir.path(), &path, &[]);
    assert_eq!(dense.areas, vec![8.0, 1.0]);
    assert_eq!(dense.emit, vec![0.9, 0.5]);
}

/// The exact cube matrix: 0 on the diagonal, `opposite` for faces k and k + 3.
fn exact_cube() -> Vec<Vec<f64>> {
    let (opposite, adjacent) = (
        parallel_rectangles(1.0, 1.0, 1.0),
        perpendicular_rectangles(1.0, 1.0, 1.0),
    );
    (0..6)
        .map(|i| {
            (0..6)
                .map(|j| match j {
                    _ if i == j => 0.0,
                    _ if (i + 3) % 6 == j => opposite,
                    _ => adjacent,
                })
                .collect()
        })
        .collect()
}

/// `M⁻¹ B` for dense `M` by Gauss–Jordan elimination with partial pivoting.
fn solve_dense(mut m: Vec<Vec<f64>>, mut b: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    let n = m.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&x, &y| m[x][c].abs().total_cmp(&m[y][c].abs()))
            .expect("rows");
        m.swap(c, p);
        b.swap(c, p);
        for r in 0..n {
            if r != c {
                let k = m[r][c] / m[c][c];
                for q in 0..n {
                    m[r][q] -= k * m[c][q];
                    b[r][q] -= k * b[c][q];
                }
            }
        }
    }
    (0..n)
        .map(|r| (0..n).map(|q| b[r][q] / m[r][r]).collect())
        .collect()
}

#[test]
fn enclosure_conditioning_keeps_an_exact_cube_and_closes_a_sampled_room() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cube = write(dir.path(), "cube.vs3", &CUBE.replace("encl=0", "encl=1"));
    let (dense, sparse) = run_case(dir.path(), &cube, &[]);
    assert_eq!(dense.header[3], "1", "encl in the header");
    let exact = exact_cube();
    for (i, row) in exact.iter().enumerate() {
        let sum: f64 = sparse.iter().filter(|e| e.0 == i + 1).map(|e| e.2).sum();
        assert!((sum - 1.0).abs() < 1e-9, "row {i} sums to {sum}");
        for (j, &want) in row.iter().enumerate() {
            let (v, s) = sparse_get(&sparse, i + 1, j + 1);
            assert_close(
                &format!("conditioned cube F{}{}", i + 1, j + 1),
                v,
                s,
                want,
                2e-7,
            );
        }
    }
    // The sampled L room: rows to 1, reciprocal, within [0, unoccluded], the exact
    // unoccluded pair unchanged within its error bar.
    let room = write(
        dir.path(),
        "l.vs3",
        &l_room(true).replace("encl=0", "encl=1"),
    );
    let (dense, merged) = run_case(dir.path(), &room, &[]);
    let a = &dense.areas;
    for i in 1..=8 {
        let sum: f64 = merged.iter().filter(|e| e.0 == i).map(|e| e.2).sum();
        assert!(
            (sum - 1.0).abs() < 1e-8,
            "conditioned row {i} sums to {sum}"
        );
    }
    for &(i, j, f, _) in &merged {
        let (back, _) = sparse_get(&merged, j, i);
        let (x, y) = (a[i - 1] * f, a[j - 1] * back);
        assert!(
            (x - y).abs() <= 1e-9 * x.max(y),
            "A F reciprocal at ({i}, {j}): {x} vs {y}"
        );
        assert!((0.0..=1.0).contains(&f));
    }
    // The separate run: floor piece 8 sees ceiling piece 7 unobstructed; conditioned, the
    // combined 8 → 7 keeps that part exact, so it stays ≥ the exact piece's share.
    let (f87, _) = sparse_get(&merged, 8, 7);
    assert!(f87 * 5.0 >= parallel_rectangles(1.0, 1.0, 3.0) - 1e-6);
}

#[test]
fn an_open_scene_is_refused_as_an_enclosure_with_the_audit() {
    let dir = tempfile::tempdir().expect("tempdir");
    let case = write(dir.path(), "squares.vs3", SQUARE_OBSTRUCTION);
    let out_file = dir.path().join("out.vf");
    let out = run_cli(
        &[
            "formfactors",
            case.to_str().expect("utf-8"),
            "--quiet",
            "--enclosure",
            "--view3d-out",
            out_file.to_str().expect("utf-8"),
        ],
        &[],
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("refuse") && err.contains("error bars from 1"),
        "{err}"
    );
    assert!(!out_file.exists(), "no output written on refusal");
}

#[test]
fn exchange_factors_of_a_closed_grey_box_conserve_and_are_reciprocal() {
    let emissivity = [0.1, 0.3, 0.5, 0.7, 0.9, 0.99];
    let mut text = CUBE.replace("encl=0", "encl=0 emit=1");
    for (k, e) in emissivity.iter().enumerate() {
        let line_start = text.find(&format!("S  {}", k + 1)).expect("surface line");
        let at = line_start + text[line_start..].find("0.50").expect("emit");
        text.replace_range(at..at + 4, &format!("{e:.2}"));
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let case = write(dir.path(), "grey.vs3", &text);
    let (dense, sparse) = run_case(dir.path(), &case, &[]);
    assert_eq!(dense.header[4], "1", "emit in the header");
    assert_eq!(dense.emit, emissivity.to_vec());
    // Independent: Hottel's A_i 𝓕_ij = ε_i ε_j A_i [(I − F R)⁻¹ F]_ij, R = diag(1 − ε),
    // by dense elimination on the exact cube matrix.
    let f = exact_cube();
    let m: Vec<Vec<f64>> = (0..6)
        .map(|i| {
            (0..6)
                .map(|j| f64::from(u8::from(i == j)) - f[i][j] * (1.0 - emissivity[j]))
                .collect()
        })
        .collect();
    let inv_f = solve_dense(m, f.clone());
    for i in 0..6 {
        let row: f64 = sparse.iter().filter(|e| e.0 == i + 1).map(|e| e.2).sum();
        assert!(
            (row - emissivity[i]).abs() < 2e-6,
            "row {i}: Σ_j 𝓕_ij = {row}, ε = {}",
            emissivity[i]
        );
        for j in 0..6 {
            let (v, _) = sparse_get(&sparse, i + 1, j + 1);
            let (back, _) = sparse_get(&sparse, j + 1, i + 1);
            assert!(
                (v - back).abs() < 1e-6,
                "reciprocity ({i}, {j}): {v} vs {back}"
            );
            let want = emissivity[i] * emissivity[j] * inv_f[i][j];
            assert_close(&format!("exchange 𝓕{}{}", i + 1, j + 1), v, 0.0, want, 1e-6);
        }
    }
}

#[test]
fn an_obstruction_only_surface_blocks_but_has_no_row() {
    // The blocker of the two-squares case as an `O` surface: the same shadow, two outputs.
    let top = rect(0.0, 1.0, 0.0, 1.0, 1.0);
    let f12 = mean_over_square(1.0, |x0, y0| {
        let x = DVec3::new(x0, y0, 0.0);
        point_to_polygon(x, DVec3::Z, &top)
            - point_to_polygon(x, DVec3::Z, &rect(0.0, 1.0 - x0, 0.0, 1.0 - y0, 1.0))
    });
    let text = SQUARE_OBSTRUCTION.replace("S  3    9", "O  3    9");
    let dir = tempfile::tempdir().expect("tempdir");
    let case = write(dir.path(), "obstructed.vs3", &text);
    let (dense, sparse) = run_case(dir.path(), &case, &[]);
    assert_eq!(dense.areas, vec![1.0, 1.0]);
    let (v, s) = sparse_get(&sparse, 1, 2);
    assert_close("obstructed F12", v, s, f12, 2e-7);
}

#[test]
fn split_patches_merge_back_to_the_cube_and_row_col_restrict_the_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let case = write(
        dir.path(),
        "cube.vs3",
        &CUBE.replace("encl=0", "encl=0 row=1 col=4"),
    );
    let (dense, sparse) = run_case(dir.path(), &case, &["--patch-size", "0.5"]);
    assert_eq!(
        dense.areas,
        vec![1.0; 6],
        "4 patches per face merge to 6 surfaces"
    );
    assert_eq!(sparse.len(), 1, "only F(1, 4) is reported: {sparse:?}");
    let (v, s) = sparse_get(&sparse, 1, 4);
    assert_close(
        "cube F14 from 16 patch pairs",
        v,
        s,
        parallel_rectangles(1.0, 1.0, 1.0),
        1e-6,
    );
    for (i, row) in dense.f.iter().enumerate() {
        for (j, &x) in row.iter().enumerate() {
            assert!(
                x == 0.0 || (i, j) == (0, 3),
                "F{}{} = {x} outside row 1, col 4",
                i + 1,
                j + 1
            );
        }
    }
}
