//! Hostile input, one table: each row is a scene (files written to a fresh directory) and a
//! command line, with the message fragment expected, the exit code, and a bound on the run
//! time. A row that must fail leaves no file behind that was not there before; no row may
//! panic. Every scene is tiny, so the table runs in seconds.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::support::scene_path;

/// What a row expects.
enum Expect {
    /// Exit code 1 (or 2 for clap's argument errors) and this fragment on stderr.
    Error(i32, &'static str),
    /// Exit code 0 and this fragment on stdout.
    Ok(&'static str),
}

struct Row {
    name: &'static str,
    /// Files written into the row's directory before the run: (name, bytes).
    files: Vec<(String, Vec<u8>)>,
    /// Arguments; `@` at the start of one stands for the row's directory.
    args: Vec<&'static str>,
    expect: Expect,
}

/// Longest any row may take (release-built binary, tiny scenes).
const TIME_BOUND: Duration = Duration::from_secs(30);

fn shipped(name: &str) -> Vec<(String, Vec<u8>)> {
    let obj = scene_path(name);
    let mut out = Vec::new();
    for ext in ["obj", "mtl", "camera.json", "reference.json"] {
        let p = obj.with_extension(ext);
        if let Ok(bytes) = fs::read(&p) {
            out.push((format!("{name}.{ext}"), bytes));
        }
    }
    out
}

/// Two unit squares 1 apart (emitter below, grey above) with `vertex` replacing the first
/// vertex line and `extra` appended: the smallest scene the loader accepts.
fn squares(vertex: &str, extra: &str) -> Vec<(String, Vec<u8>)> {
    let obj = format!(
        "mtllib m.mtl\nusemtl light\n{vertex}\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n\
         usemtl grey\nv 0 1 1\nv 1 1 1\nv 1 0 1\nv 0 0 1\nf 5 6 7 8\n{extra}"
    );
    vec![
        ("s.obj".into(), obj.into_bytes()),
        (
            "m.mtl".into(),
            b"newmtl light\nKd 0.5 0.5 0.5\nKe 1 1 1\nnewmtl grey\nKd 0.5 0.5 0.5\n".to_vec(),
        ),
    ]
}

/// The squares scaled by `s`.
fn scaled_squares(s: f64) -> Vec<(String, Vec<u8>)> {
    let mut files = squares("v 0 0 0", "");
    let text = String::from_utf8(files[0].1.clone()).expect("utf8");
    let scaled: String = text
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(rest) => {
                let c: Vec<String> = rest
                    .split_whitespace()
                    .map(|x| format!("{:e}", x.parse::<f64>().expect("number") * s))
                    .collect();
                format!("v {}\n", c.join(" "))
            }
            None => format!("{l}\n"),
        })
        .collect();
    files[0].1 = scaled.into_bytes();
    files
}

/// A concave polygon of `n` corners: the unit circle with every third corner moved by up to
/// 0.3 of the radius (slivers between the ears, where the contour quadrature used to recurse
/// toward a tolerance rounding cannot meet).
fn wavy_scene(n: usize) -> Vec<(String, Vec<u8>)> {
    let mut files = polygon_scene(n, false);
    let mut obj = String::from("mtllib m.mtl\nusemtl light\n");
    for k in 0..n {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        let r = if k % 3 == 0 {
            1.0 + 0.3 * (7.0 * a).sin()
        } else {
            1.0
        };
        writeln!(obj, "v {} {} 0", r * a.cos(), r * a.sin()).expect("write");
    }
    let text = String::from_utf8(files[0].1.clone()).expect("utf8");
    let face = text.find("\nf ").expect("face");
    obj.push_str(&text[face + 1..]);
    files[0].1 = obj.into_bytes();
    files
}

/// A polygon of `n` corners around the origin in the plane z = 0, facing +z, under the
/// grey square at z = 1 facing down; concave (a star) when `star`.
fn polygon_scene(n: usize, star: bool) -> Vec<(String, Vec<u8>)> {
    let mut obj = String::from("mtllib m.mtl\nusemtl light\n");
    for k in 0..n {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        let r = if star && k % 2 == 1 { 0.5 } else { 1.0 };
        writeln!(obj, "v {} {} 0", r * a.cos(), r * a.sin()).expect("write");
    }
    obj.push('f');
    for k in 1..=n {
        write!(obj, " {k}").expect("write");
    }
    obj.push_str("\nusemtl grey\nv -1 -1 1\nv -1 1 1\nv 1 1 1\nv 1 -1 1\nf -4 -3 -2 -1\n");
    let mut files = squares("v 0 0 0", "");
    files[0].1 = obj.into_bytes();
    files
}

/// The shipped parallel squares with their exact reference's entries replaced.
fn reference_with(entries: &str) -> Vec<(String, Vec<u8>)> {
    let mut files = shipped("parallel-squares");
    for (name, bytes) in &mut files {
        if name.ends_with("reference.json") {
            let mut v: serde_json::Value = serde_json::from_slice(bytes).expect("json");
            v["entries"] = serde_json::from_str(entries).expect("entries");
            *bytes = serde_json::to_vec(&v).expect("json");
        }
    }
    files
}

fn with(mut files: Vec<(String, Vec<u8>)>, name: &str, bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    files.push((name.into(), bytes.to_vec()));
    files
}

/// `files` with `bytes` appended to the file `name`.
fn append(mut files: Vec<(String, Vec<u8>)>, name: &str, bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    for (n, b) in &mut files {
        if n == name {
            b.extend_from_slice(bytes);
        }
    }
    files
}

/// The squares with their two materials in two libraries on one `mtllib` line.
fn two_libraries() -> Vec<(String, Vec<u8>)> {
    let obj = String::from_utf8(squares("v 0 0 0", "")[0].1.clone()).expect("utf8");
    vec![
        (
            "s.obj".into(),
            obj.replace("mtllib m.mtl", "mtllib a.mtl b.mtl")
                .into_bytes(),
        ),
        (
            "a.mtl".into(),
            b"newmtl light\nKd 0.5 0.5 0.5\nKe 1 1 1\n".to_vec(),
        ),
        ("b.mtl".into(), b"newmtl grey\nKd 0.5 0.5 0.5\n".to_vec()),
    ]
}

/// Bake flags that keep a row fast: a tiny image, no progress bars.
const SMALL: [&str; 5] = ["--width", "8", "--height", "8", "--quiet"];

fn bake(scene: &'static str, extra: &[&'static str]) -> Vec<&'static str> {
    let mut a = vec!["bake", scene, "--out", "@/out.exr"];
    a.extend_from_slice(extra);
    a.extend_from_slice(&SMALL);
    a
}

fn ff(scene: &'static str, extra: &[&'static str]) -> Vec<&'static str> {
    let mut a = vec!["formfactors", scene, "--quiet", "--json", "@/ff.json"];
    a.extend_from_slice(extra);
    a
}

fn report(scene: &'static str, extra: &[&'static str]) -> Vec<&'static str> {
    let mut a = vec![
        "report", scene, "--quiet", "--out", "@/rep", "--budget", "0.2",
    ];
    a.extend_from_slice(extra);
    a
}

/// View3D's unit cube (six inward-facing squares, emissivity 0.5), as in `tests/view3d.rs`.
const CUBE_VS3: &str = "T The unit cube
C encl=0 list=3 eps=1e-4
F 3
V  1   0.   0.   0.
V  2   1.   0.   0.
V  3   1.   1.   0.
V  4   0.   1.   0.
V  5   0.   0.   1.
V  6   1.   0.   1.
V  7   1.   1.   1.
V  8   0.   1.   1.
S  1    1   2   3   4   0   0   0.50  zeq0
S  2    1   4   8   5   0   0   0.50  xeq0
S  3    1   5   6   2   0   0   0.50  yeq0
S  4    7   6   5   8   0   0   0.50  zeq1
S  5    7   3   2   6   0   0   0.50  xeq1
S  6    7   8   4   3   0   0   0.50  yeq1
End of data
";

/// The cube's first `lines` lines (`head -n lines`).
fn cube_head(lines: usize) -> Vec<(String, Vec<u8>)> {
    let text: String = CUBE_VS3
        .lines()
        .take(lines)
        .map(|l| format!("{l}\n"))
        .collect();
    vec![("c.vs3".into(), text.into_bytes())]
}

fn cube_vs3(from: &str, to: &str) -> Vec<(String, Vec<u8>)> {
    vec![("c.vs3".into(), CUBE_VS3.replace(from, to).into_bytes())]
}

/// An output name of `len` bytes ending in `.ext`, under the row's directory (`@/`).
fn long_name(len: usize, ext: &str) -> &'static str {
    let stem = "n".repeat(len - ext.len() - 1);
    Box::leak(format!("@/{stem}.{ext}").into_boxed_str())
}

fn rows() -> Vec<Row> {
    use Expect::{Error, Ok};
    let row = |name, files, args, expect| Row {
        name,
        files,
        args,
        expect,
    };
    let cornell = || shipped("cornell-box");
    let sq = || squares("v 0 0 0", "");
    let big_face = polygon_scene(5000, false);
    vec![
        // Sizes: checked patch counts, the pass estimated and refused before it runs.
        row(
            "patch size 1e-15",
            cornell(),
            ff("@/cornell-box.obj", &["--patch-size", "1e-15"]),
            Error(1, "would make more than 4000000 patches"),
        ),
        row(
            "patch size 1e-10",
            cornell(),
            ff("@/cornell-box.obj", &["--patch-size", "1e-10"]),
            Error(1, "would make more than 4000000 patches"),
        ),
        row(
            "patch size 2: N² pass",
            cornell(),
            ff("@/cornell-box.obj", &["--patch-size", "2"]),
            Error(
                1,
                "more than --max-patches 100000; use a larger --patch-size",
            ),
        ),
        row(
            "pass above --max-memory",
            sq(),
            ff("@/s.obj", &["--patch-size", "0.05", "--max-memory", "1M"]),
            Error(1, "the form factor matrix may take up to 14.6 MiB"),
        ),
        row(
            "bad --max-memory",
            sq(),
            ff("@/s.obj", &["--max-memory", "lots"]),
            Error(2, "expected a size such as 8G"),
        ),
        row(
            "patch size 0",
            sq(),
            ff("@/s.obj", &["--patch-size", "0"]),
            Error(1, "patch size must be a positive finite length"),
        ),
        // Adaptive loops with budgets: many corners, concave, huge faces.
        row(
            "concave wavy 1000-corner face",
            wavy_scene(1000),
            ff("@/s.obj", &[]),
            Ok("row sums"),
        ),
        row(
            "concave 800-corner star",
            polygon_scene(800, true),
            ff("@/s.obj", &["--method", "analytic"]),
            Ok("row sums"),
        ),
        row(
            "concave 1000-corner star, auto",
            polygon_scene(1000, true),
            ff("@/s.obj", &[]),
            Ok("row sums"),
        ),
        row(
            "convex 4000-corner face",
            polygon_scene(4000, false),
            ff("@/s.obj", &["--method", "analytic"]),
            Ok("row sums"),
        ),
        row(
            "5000-corner face",
            big_face,
            ff("@/s.obj", &[]),
            Error(1, "s.obj:5003: face has 5000 corners (at most 4096)"),
        ),
        // Bounces.
        row(
            "--bounces 4000000000",
            sq(),
            bake("@/s.obj", &["--bounces", "4000000000"]),
            Ok("light limited to 4000000000 bounce(s)"),
        ),
        row(
            "--layers bounces --bounces 3000",
            sq(),
            bake("@/s.obj", &["--layers", "bounces", "--bounces", "3000"]),
            Error(1, "would write 3002 image layers (at most 64 bounces)"),
        ),
        // References.
        row(
            "reference: duplicate entry",
            reference_with(r#"[{"i":0,"j":1,"value":0.2},{"i":0,"j":1,"value":0.2}]"#),
            report("@/parallel-squares.obj", &[]),
            Error(
                1,
                "parallel-squares.reference.json: row 0: column 1 after column 1",
            ),
        ),
        row(
            "reference: F too large",
            reference_with(r#"[{"i":0,"j":1,"value":1.7},{"i":1,"j":0,"value":0.2}]"#),
            report("@/parallel-squares.obj", &[]),
            Error(
                1,
                "parallel-squares.reference.json: row 0 of F sums to 1.700000",
            ),
        ),
        row(
            "reference: negative",
            reference_with(r#"[{"i":0,"j":1,"value":-0.2},{"i":1,"j":0,"value":0.2}]"#),
            report("@/parallel-squares.obj", &[]),
            Error(
                1,
                "parallel-squares.reference.json: entry (0, 1): value -0.2 is not a form factor",
            ),
        ),
        row(
            "reference: F_ii",
            reference_with(r#"[{"i":0,"j":0,"value":0.1},{"i":1,"j":0,"value":0.2}]"#),
            report("@/parallel-squares.obj", &[]),
            Error(1, "parallel-squares.reference.json: row 0: diagonal entry"),
        ),
        row(
            "--reference-samples 4294967295",
            shipped("parallel-squares"),
            report(
                "@/parallel-squares.obj",
                &["--reference-samples", "4294967295"],
            ),
            Error(1, "--reference-samples must be between 16 and 1048576"),
        ),
        // Camera flags, with and without a camera file.
        row(
            "--fov NaN",
            sq(),
            bake("@/s.obj", &["--fov", "NaN"]),
            Error(
                1,
                "--fov: the vertical field of view must be between 0 and 180 degrees",
            ),
        ),
        row(
            "--fov 0",
            sq(),
            bake("@/s.obj", &["--fov", "0"]),
            Error(
                1,
                "--fov: the vertical field of view must be between 0 and 180 degrees",
            ),
        ),
        row(
            "--fov 360",
            sq(),
            bake("@/s.obj", &["--fov", "360"]),
            Error(
                1,
                "--fov: the vertical field of view must be between 0 and 180 degrees",
            ),
        ),
        row(
            "--fov -5",
            sq(),
            bake("@/s.obj", &["--fov=-5"]),
            Error(
                1,
                "--fov: the vertical field of view must be between 0 and 180 degrees",
            ),
        ),
        row(
            "--width 0 without a camera",
            sq(),
            vec![
                "bake",
                "@/s.obj",
                "--out",
                "@/out.exr",
                "--width",
                "0",
                "--quiet",
            ],
            Error(1, "--width must be in 1..=16384, got 0"),
        ),
        row(
            "--height 4294967295",
            sq(),
            vec![
                "bake",
                "@/s.obj",
                "--out",
                "@/out.exr",
                "--height",
                "4294967295",
                "--quiet",
            ],
            Error(1, "--height must be in 1..=16384, got 4294967295"),
        ),
        row(
            "--up 0,0,0",
            sq(),
            bake("@/s.obj", &["--up", "0,0,0"]),
            Error(1, "--up must not be the zero vector"),
        ),
        row(
            "--up with a camera file",
            cornell(),
            bake(
                "@/cornell-box.obj",
                &["--up", "0,0,1", "--patch-size", "200"],
            ),
            Error(1, "camera up"),
        ),
        // Solver settings.
        row(
            "--tol inf",
            sq(),
            bake("@/s.obj", &["--tol", "inf"]),
            Error(1, "--tol must be a positive finite fraction"),
        ),
        row(
            "--tol 0",
            sq(),
            bake("@/s.obj", &["--tol", "0"]),
            Error(1, "--tol must be a positive finite fraction"),
        ),
        row(
            "--tol NaN",
            sq(),
            bake("@/s.obj", &["--tol", "NaN"]),
            Error(1, "--tol must be a positive finite fraction"),
        ),
        row(
            "--tol -1",
            sq(),
            bake("@/s.obj", &["--tol=-1"]),
            Error(1, "--tol must be a positive finite fraction"),
        ),
        row(
            "--tol 2",
            sq(),
            bake("@/s.obj", &["--tol", "2"]),
            Error(1, "use a value below 1"),
        ),
        row(
            "--max-iters 0",
            sq(),
            bake("@/s.obj", &["--max-iters", "0"]),
            Error(1, "--max-iters must be at least 1"),
        ),
        // Geometry: homogeneous w, scale.
        row(
            "v with w = 1e-40",
            squares("v 1 0 0 1e-40", ""),
            ff("@/s.obj", &[]),
            Error(1, "s.obj:3: vertex weight w = 1e-40 makes the point"),
        ),
        row(
            "v with w = 0",
            squares("v 1 0 0 0", ""),
            ff("@/s.obj", &[]),
            Error(1, "s.obj:3: vertex weight w = 0"),
        ),
        row(
            "v with w = 2",
            squares("v 0 0 0 2", ""),
            ff("@/s.obj", &[]),
            Ok("row sums"),
        ),
        row(
            "scene scaled by 1e-15",
            scaled_squares(1e-15),
            bake("@/s.obj", &[]),
            Error(1, "rescale the scene"),
        ),
        row(
            "scene scaled by 1e20",
            scaled_squares(1e20),
            ff("@/s.obj", &[]),
            Error(1, "rescale the scene"),
        ),
        row(
            "scene scaled by 1e-6",
            scaled_squares(1e-6),
            ff("@/s.obj", &["--method", "analytic"]),
            Ok("row sums     min 0.199825"),
        ),
        // Messages with file and line.
        row(
            "invalid UTF-8",
            append(sq(), "s.obj", b"v 1 \xff 0\n"),
            ff("@/s.obj", &[]),
            Error(1, "s.obj:14: invalid UTF-8"),
        ),
        row(
            "v with 5 numbers",
            squares("v 0 0 0 1 2", ""),
            ff("@/s.obj", &[]),
            Error(1, "s.obj:3: vertex has 5 numbers"),
        ),
        row(
            "v with 2 numbers",
            squares("v 0 0", ""),
            ff("@/s.obj", &[]),
            Error(1, "s.obj:3: vertex has 2 numbers"),
        ),
        row(
            "empty usemtl",
            squares("v 0 0 0", "usemtl\n"),
            ff("@/s.obj", &[]),
            Error(1, "s.obj:14: usemtl needs a name"),
        ),
        row(
            "empty newmtl",
            with(
                squares("v 0 0 0", ""),
                "m.mtl",
                b"newmtl light\nKe 1 1 1\nnewmtl \nKd 0.5 0.5 0.5\n",
            ),
            ff("@/s.obj", &[]),
            Error(1, "m.mtl:3: newmtl needs a material name"),
        ),
        row(
            "mtllib a.mtl b.mtl",
            two_libraries(),
            ff("@/s.obj", &[]),
            Ok("patches      2 (0 warnings)"),
        ),
        row(
            "MTL named by mtllib missing",
            squares("v 0 0 0", "")
                .into_iter()
                .filter(|(n, _)| n != "m.mtl")
                .collect(),
            ff("@/s.obj", &[]),
            Error(1, "m.mtl"),
        ),
        row(
            "--out regfile/x.exr",
            with(sq(), "regfile", b"x"),
            vec!["bake", "@/s.obj", "--out", "@/regfile/x.exr", "--quiet"],
            Error(1, "regfile is not a directory"),
        ),
        row(
            "--out in an unwritable directory",
            sq(),
            vec!["bake", "@/s.obj", "--out", "/proc/x.exr", "--quiet"],
            Error(1, "/proc/x.exr: cannot write in /proc"),
        ),
        row(
            "--hemicube-samples 1000000",
            sq(),
            ff(
                "@/s.obj",
                &["--method", "hemicube", "--hemicube-samples", "1000000"],
            ),
            Error(1, "must be between 1 and 65536, got 1000000"),
        ),
        // Hostile-input round: flags, limits, special and long output names, View3D input.
        row(
            "--leaves-out without --method",
            sq(),
            bake("@/s.obj", &["--leaves-out", "@/l.csv"]),
            Error(1, "--leaves-out needs --method hierarchical: this bake uses the full matrix"),
        ),
        row(
            "--leaves-out with --method auto",
            sq(),
            bake("@/s.obj", &["--method", "auto", "--leaves-out", "@/l.csv"]),
            Error(1, "--leaves-out needs --method hierarchical: --method auto makes the full matrix"),
        ),
        row(
            "--fov -10 (a separate negative value)",
            sq(),
            bake("@/s.obj", &["--fov", "-10"]),
            Error(
                1,
                "--fov: the vertical field of view must be between 0 and 180 degrees (exclusive), got -10",
            ),
        ),
        row(
            "--tol -1 (a separate negative value)",
            sq(),
            bake("@/s.obj", &["--tol", "-1"]),
            Error(1, "--tol must be a positive finite fraction (such as 1e-7), got -1"),
        ),
        row(
            "--fov 179.999999 is inside (0, 180)",
            sq(),
            bake("@/s.obj", &["--fov", "179.999999"]),
            Ok("render       8x8"),
        ),
        row(
            "--max-patches 0",
            sq(),
            ff("@/s.obj", &["--max-patches", "0"]),
            Error(1, "--max-patches must be at least 1 (0 refuses every scene)"),
        ),
        row(
            "--max-memory 1",
            sq(),
            ff("@/s.obj", &["--max-memory", "1"]),
            Error(
                1,
                "more than --max-memory 1 B; no pass over 2 or more patches fits (it needs at least 48 B): raise --max-memory",
            ),
        ),
        // 1000 bytes hold 6 patches (6·5·24 = 720 B; 7 need 1008 B). Two unit squares split
        // at size 0.5 or more but below 1 make 4 patches each: the size that fits is 1.
        row(
            "--max-memory 1000 suggests a patch size that fits",
            sq(),
            ff("@/s.obj", &["--patch-size", "0.05", "--max-memory", "1000"]),
            Error(
                1,
                "use a larger --patch-size (1 or more: 2 patches, at most 6 fit)",
            ),
        ),
        row(
            "the suggested patch size fits",
            sq(),
            ff("@/s.obj", &["--patch-size", "1", "--max-memory", "1000"]),
            Ok("patches      2 (0 warnings)"),
        ),
        row(
            "--max-memory u64::MAX",
            sq(),
            ff("@/s.obj", &["--max-memory=18446744073709551615"]),
            Ok("row sums"),
        ),
        row(
            "--max-memory above u64::MAX",
            sq(),
            ff("@/s.obj", &["--max-memory=18446744073709551616"]),
            Error(2, "is more than the largest size"),
        ),
        row(
            "--eye 1e30 from the scene",
            sq(),
            bake("@/s.obj", &["--eye", "1e30,0.5,3", "--target", "0.5,0.5,0"]),
            Error(1, "are 1.000e30 apart: too far apart for f32 geometry"),
        ),
        row(
            "Ke 1e300",
            with(
                sq(),
                "m.mtl",
                b"newmtl light\nKd 0.5 0.5 0.5\nKe 1e300 1 1\nnewmtl grey\nKd 0.5 0.5 0.5\n",
            ),
            ff("@/s.obj", &[]),
            Error(1, "m.mtl:3: Ke component 1e300 is beyond single precision"),
        ),
        // Kd 0.99999999 is 1 in f32, and ρ = 1 is a surface that absorbs nothing: legal in an
        // open scene (light escapes), refused only where nothing absorbs and nothing escapes.
        row(
            "Kd 0.99999999 in an open scene",
            with(
                sq(),
                "m.mtl",
                b"newmtl light\nKd 0.99999999 0.5 0.5\nKe 1 1 1\nnewmtl grey\nKd 0.5 0.5 0.5\n",
            ),
            ff("@/s.obj", &[]),
            Ok("row sums"),
        ),
        row(
            "Kd 0.99999999 in red on every face of a closed box",
            with(
                shipped("unit-box"),
                "unit-box.mtl",
                b"newmtl emitter\nKd 0.99999999 0.5 0.5\nKe 1 1 1\nnewmtl white\nKd 0.99999999 0.5 0.5\n",
            ),
            ff("@/unit-box.obj", &[]),
            Error(1, "in the red channel every surface reflects everything (Kd = 1) and the faces close up"),
        ),
        row(
            "a 250-byte --json name",
            sq(),
            vec!["formfactors", "@/s.obj", "--quiet", "--json", long_name(250, "json")],
            Ok("row sums"),
        ),
        row(
            "a 255-byte --out name",
            sq(),
            {
                let mut a = vec!["bake", "@/s.obj", "--out", long_name(255, "exr")];
                a.extend_from_slice(&SMALL);
                a
            },
            Ok("wrote"),
        ),
        row(
            "stress --out in a missing directory",
            vec![],
            vec!["stress", "--out", "@/st/new"],
            Ok("st/new/stress.md"),
        ),
        row(
            ".vs3 cut before End of data",
            cube_head(15),
            ff("@/c.vs3", &[]),
            Error(
                1,
                "c.vs3:15: the file ends without its 'End of data' line: it may be cut short (4 surfaces read)",
            ),
        ),
        row(
            ".vs3 of obstructions only",
            vec![(
                "c.vs3".into(),
                CUBE_VS3.replace("\nS ", "\nO ").into_bytes(),
            )],
            ff("@/c.vs3", &[]),
            Error(1, "c.vs3:18: no radiating surface (S line), only 6 obstruction(s)"),
        ),
        row(
            ".vs3 control row=99",
            cube_vs3("C encl=0 list=3 eps=1e-4", "C row=99"),
            ff("@/c.vs3", &[]),
            Error(1, "c.vs3:2: control row=99, but there are only 6 surfaces"),
        ),
        row(
            ".vs3 complete",
            cube_vs3("", ""),
            ff("@/c.vs3", &[]),
            Ok("patches      6"),
        ),
    ]
}

/// Runs the binary with `args`, killed after [`TIME_BOUND`].
fn run_bounded(args: &[String]) -> (Output, Duration) {
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_radiosity"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run radiosity");
    // Drain the pipes on threads so a chatty run cannot block on a full pipe.
    let mut out_pipe = child.stdout.take().expect("stdout");
    let mut err_pipe = child.stderr.take().expect("stderr");
    let out = std::thread::spawn(move || {
        let mut v = Vec::new();
        std::io::Read::read_to_end(&mut out_pipe, &mut v).map(|_| v)
    });
    let err = std::thread::spawn(move || {
        let mut v = Vec::new();
        std::io::Read::read_to_end(&mut err_pipe, &mut v).map(|_| v)
    });
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if start.elapsed() > TIME_BOUND {
            let _ = child.kill();
            break child.wait().expect("wait");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let output = Output {
        status,
        stdout: out.join().expect("join").expect("read stdout"),
        stderr: err.join().expect("join").expect("read stderr"),
    };
    (output, start.elapsed())
}

/// Every file under `dir`, relative (directories are left out: whether a failed `report`
/// may leave its empty output directory is a question of how outputs are written, not of
/// input checking).
fn listing(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).expect("read dir").flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).expect("inside").to_path_buf());
            }
        }
    }
    out.sort();
    out
}

fn check(row: &Row) -> Result<(), String> {
    let dir = tempfile::tempdir().expect("tempdir");
    for (name, bytes) in &row.files {
        fs::write(dir.path().join(name), bytes).expect("write input");
    }
    let before = listing(dir.path());
    let root = dir.path().to_str().expect("utf8 temp path");
    let args: Vec<String> = row
        .args
        .iter()
        .map(|a| match a.strip_prefix('@') {
            Some(rest) => format!("{root}{rest}"),
            None => a.to_string(),
        })
        .collect();
    let (o, took) = run_bounded(&args);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let shown = format!(
        "exit {:?} after {took:.1?}\nstdout:\n{stdout}\nstderr:\n{stderr}",
        o.status.code()
    );
    if took > TIME_BOUND {
        return Err(format!("did not finish within {TIME_BOUND:?}: {shown}"));
    }
    if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
        return Err(format!("panicked: {shown}"));
    }
    match row.expect {
        Expect::Error(code, fragment) => {
            if o.status.code() != Some(code) {
                return Err(format!("expected exit {code}: {shown}"));
            }
            if !stderr.contains(fragment) {
                return Err(format!("stderr lacks '{fragment}': {shown}"));
            }
            let after = listing(dir.path());
            if after != before {
                return Err(format!("left files behind: {:?} → {after:?}", before));
            }
        }
        Expect::Ok(fragment) => {
            if !o.status.success() {
                return Err(format!("expected success: {shown}"));
            }
            if !stdout.contains(fragment) {
                return Err(format!("stdout lacks '{fragment}': {shown}"));
            }
        }
    }
    Ok(())
}

#[test]
fn hostile_input_gets_a_clear_error_or_a_correct_result() {
    let rows = rows();
    let failures: Vec<String> = rows
        .iter()
        .filter_map(|r| check(r).err().map(|e| format!("--- {}: {e}", r.name)))
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} rows failed:\n{}",
        failures.len(),
        rows.len(),
        failures.join("\n")
    );
}

#[test]
fn a_full_or_closed_stdout_is_an_error_not_a_panic() {
    let scene = scene_path("parallel-squares");
    let scene = scene.to_str().expect("utf8");
    let full = fs::File::options().write(true).open("/dev/full");
    if let Ok(full) = full {
        let o = Command::new(env!("CARGO_BIN_EXE_radiosity"))
            .args(["formfactors", scene, "--quiet", "--method", "analytic"])
            .stdout(full)
            .output()
            .expect("run");
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{stderr}");
        assert!(
            stderr.contains("writing to standard output: No space left on device"),
            "{stderr}"
        );
    }
    // A reader that closes the pipe before the first line (`| head -0`).
    let mut child = Command::new(env!("CARGO_BIN_EXE_radiosity"))
        .args(["formfactors", scene, "--quiet", "--method", "analytic"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run");
    drop(child.stdout.take());
    let o = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        !stderr.contains("error"),
        "a closed pipe is not worth a message: {stderr}"
    );
}

/// The cache file `report` left in `dir`.
fn cache_file(dir: &Path) -> PathBuf {
    fs::read_dir(dir)
        .expect("read dir")
        .flatten()
        .map(|e| e.path())
        .find(|p| p.to_string_lossy().contains(".reference-"))
        .expect("a reference cache was written")
}

#[test]
fn a_corrupted_reference_cache_is_recomputed_with_a_warning() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (name, bytes) in shipped("parallel-squares") {
        if !name.ends_with("reference.json") {
            fs::write(dir.path().join(name), bytes).expect("write");
        }
    }
    let root = dir.path().to_str().expect("utf8").to_string();
    let args: Vec<String> = [
        "report",
        &format!("{root}/parallel-squares.obj"),
        "--patch-size",
        "0.5",
        "--budget",
        "0.2",
        "--reference-samples",
        "16",
        "--quiet",
        "--out",
        &format!("{root}/rep"),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let (first, _) = run_bounded(&args);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let path = cache_file(dir.path());
    let good: serde_json::Value =
        serde_json::from_slice(&fs::read(&path).expect("read")).expect("json");
    type Edit = fn(&mut serde_json::Value);
    let edits: [(&str, Edit, &str); 10] = [
        (
            "unsorted row",
            |v| v["rows"][0].as_array_mut().expect("row").reverse(),
            "after column",
        ),
        (
            "duplicate column",
            |v| {
                let e = v["rows"][0][0].clone();
                v["rows"][0] = serde_json::json!([e, e])
            },
            "duplicate or unsorted",
        ),
        (
            "column out of range",
            |v| v["rows"][0][0][0] = 99.into(),
            "column 99 out of range",
        ),
        (
            "a row too few",
            |v| {
                v["rows"].as_array_mut().expect("rows").pop();
            },
            "7 rows for 8 patches",
        ),
        (
            "a row too many",
            |v| {
                v["rows"]
                    .as_array_mut()
                    .expect("rows")
                    .push(serde_json::json!([]))
            },
            "9 rows for 8 patches",
        ),
        (
            "negative value",
            |v| v["rows"][0][0][1] = serde_json::json!(-0.5),
            "is not a form factor",
        ),
        (
            "F_ii",
            |v| v["rows"][0] = serde_json::json!([[0, 0.1, 0.0]]),
            "diagonal entry",
        ),
        (
            "row sum 1.7",
            |v| v["rows"][0] = serde_json::json!([[4, 1.7, 1e-8]]),
            "row 0 of F sums to 1.700000",
        ),
        (
            "edited settings",
            |v| {
                v["settings"] =
                    "version=1;patch_size=Some(0.5);method=auto;samples=17;seed=0".into()
            },
            "settings do not match",
        ),
        ("not JSON", |v| *v = serde_json::json!("x"), "invalid type"),
    ];
    for (name, edit, reason) in edits {
        let mut bad = good.clone();
        edit(&mut bad);
        fs::write(&path, serde_json::to_vec(&bad).expect("json")).expect("write");
        let (o, _) = run_bounded(&args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        assert!(
            stderr.contains("ignored, the reference is computed again") && stderr.contains(reason),
            "{name}: no warning with '{reason}': {stderr}"
        );
        // Recomputed (deterministic): the same rows as the first run wrote.
        let again: serde_json::Value =
            serde_json::from_slice(&fs::read(&path).expect("read")).expect("json");
        assert_eq!(again["rows"], good["rows"], "{name}: cache not rewritten");
    }
}

/// Runs the binary with `args` (a finished run, its stdout and stderr as text).
fn run_text(args: &[&str]) -> (Output, String, String) {
    let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    let (o, took) = run_bounded(&args);
    assert!(took < TIME_BOUND, "{args:?} did not finish");
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    );
    (o, out, err)
}

/// Writes the squares into a fresh directory; returns it and its `s.obj` path.
fn squares_dir() -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().expect("tempdir");
    for (name, bytes) in squares("v 0 0 0", "") {
        fs::write(dir.path().join(name), bytes).expect("write");
    }
    let obj = dir.path().join("s.obj").to_str().expect("utf8").to_string();
    (dir, obj)
}

#[cfg(unix)]
#[test]
fn hostile_a_fifo_or_a_device_output_is_written_in_place() {
    use std::os::unix::fs::FileTypeExt;
    let (dir, obj) = squares_dir();
    let fifo = dir.path().join("f.json");
    let made = Command::new("mkfifo").arg(&fifo).status().expect("mkfifo");
    assert!(made.success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || fs::read(fifo).expect("read the fifo"))
    };
    let fifo_s = fifo.to_str().expect("utf8");
    let exr = dir.path().join("o.exr");
    let (o, _, err) = run_text(&[
        "bake",
        &obj,
        "--out",
        exr.to_str().expect("utf8"),
        "--patches-out",
        fifo_s,
        "--width",
        "8",
        "--height",
        "8",
        "--quiet",
    ]);
    assert!(o.status.success(), "{err}");
    // Checked before the reader is joined: a replaced FIFO never gets its writer.
    let kind = fs::symlink_metadata(&fifo).expect("fifo").file_type();
    assert!(kind.is_fifo(), "the FIFO was replaced: {kind:?}");
    let bytes = reader.join().expect("reader");
    let json: serde_json::Value = serde_json::from_slice(&bytes).expect("the FIFO got the JSON");
    let patches = json["patches"].as_array().expect("patches");
    assert_eq!(patches.len(), 512, "every patch of the squares");
    assert!(exr.is_file(), "the rest of the set is written as usual");

    // /dev/null stays a character device.
    let (o, _, err) = run_text(&[
        "formfactors",
        &obj,
        "--quiet",
        "--method",
        "analytic",
        "--json",
        "/dev/null",
    ]);
    assert!(o.status.success(), "{err}");
    let kind = fs::metadata("/dev/null").expect("/dev/null").file_type();
    assert!(kind.is_char_device(), "{kind:?}");
    let stray: Vec<_> = fs::read_dir(std::env::temp_dir())
        .expect("tmp")
        .flatten()
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(".rad-tmp-null-")
        })
        .collect();
    assert!(stray.is_empty(), "scratch files left: {stray:?}");

    // `--json /dev/stdout | jq`: stdout holds the JSON alone, the summary goes to stderr.
    let (o, out, err) = run_text(&[
        "formfactors",
        &obj,
        "--quiet",
        "--method",
        "analytic",
        "--json",
        "/dev/stdout",
    ]);
    assert!(o.status.success(), "{err}");
    let json: serde_json::Value = serde_json::from_str(&out).expect("stdout is the JSON alone");
    assert_eq!(json["patches"].as_array().map(Vec::len), Some(2));
    assert!(err.contains("row sums"), "{err}");
}

/// 64-bit FNV-1a, written out from its definition (offset basis, prime) for the test.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 14_695_981_039_346_656_037;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(1_099_511_628_211);
    }
    h
}

#[test]
fn hostile_a_stale_temporary_of_a_dead_process_is_removed_by_the_next_run() {
    let (dir, obj) = squares_dir();
    // 4194305 is above the largest pid Linux hands out: that process is gone.
    let stale = format!(".rad-tmp-ff.json-{:016x}-4194305-0", fnv1a(b"ff.json"));
    let other = format!(".rad-tmp-gg.json-{:016x}-4194305-0", fnv1a(b"gg.json"));
    for n in [&stale, &other] {
        fs::write(dir.path().join(n), "half a file").expect("plant");
    }
    let json = dir.path().join("ff.json");
    let (o, _, err) = run_text(&[
        "formfactors",
        &obj,
        "--quiet",
        "--method",
        "analytic",
        "--json",
        json.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{err}");
    assert!(json.is_file());
    assert!(
        !dir.path().join(&stale).exists(),
        "the stale temporary of ff.json stays"
    );
    assert!(
        dir.path().join(&other).exists(),
        "another target's temporary went"
    );
}

#[test]
fn hostile_leaf_csv_leaves_missing_error_bars_empty_as_the_json_has_null() {
    let (dir, obj) = squares_dir();
    let d = |n: &str| dir.path().join(n).to_str().expect("utf8").to_string();
    let (o, _, err) = run_text(&[
        "bake",
        &obj,
        "--method",
        "hierarchical",
        "--residual-passes",
        "0",
        "--out",
        &d("h.exr"),
        "--leaves-out",
        &d("l.csv"),
        "--patches-out",
        &d("p.csv"),
        "--width",
        "8",
        "--height",
        "8",
        "--quiet",
    ]);
    assert!(o.status.success(), "{err}");
    let (o, _, err) = run_text(&[
        "bake",
        &obj,
        "--method",
        "hierarchical",
        "--residual-passes",
        "0",
        "--out",
        &d("h2.exr"),
        "--leaves-out",
        &d("l.json"),
        "--width",
        "8",
        "--height",
        "8",
        "--quiet",
    ]);
    assert!(o.status.success(), "{err}");
    let json: serde_json::Value =
        serde_json::from_slice(&fs::read(d("l.json")).expect("json")).expect("json");
    let leaves = json["patches"].as_array().expect("patches");
    for name in ["l.csv", "p.csv"] {
        let text = fs::read_to_string(d(name)).expect("csv");
        assert!(!text.contains("NaN"), "{name}: {text}");
        for line in text.lines().skip(1) {
            let fields: Vec<&str> = line.split(',').collect();
            assert_eq!(fields.len(), 9, "{line}");
            assert_eq!(&fields[6..], ["", "", ""], "{name}: {line}");
            for f in &fields[3..6] {
                assert!(f.parse::<f64>().is_ok_and(f64::is_finite), "{line}");
            }
        }
    }
    // The same leaves, the same B, and null where the CSV is empty.
    let csv = fs::read_to_string(d("l.csv")).expect("csv");
    assert_eq!(csv.lines().count() - 1, leaves.len());
    for (line, leaf) in csv.lines().skip(1).zip(leaves) {
        let r: f64 = line.split(',').nth(3).expect("r").parse().expect("r");
        assert_eq!(Some(r), leaf["radiosity"][0].as_f64());
        assert!(leaf["stderr"]
            .as_array()
            .expect("stderr")
            .iter()
            .all(|v| v.is_null()));
    }
}

#[test]
fn hostile_quiet_silences_the_method_choice_and_errors_come_first() {
    let (dir, obj) = squares_dir();
    let out = dir.path().join("o.exr");
    let out = out.to_str().expect("utf8");
    let (o, stdout, err) = run_text(&[
        "bake", &obj, "--out", out, "--width", "8", "--height", "8", "--quiet",
    ]);
    assert!(o.status.success(), "{err}");
    assert!(!stdout.contains("auto-selected"), "{stdout}");
    // Without --quiet the choice is printed ...
    let (o, stdout, err) = run_text(&["bake", &obj, "--out", out, "--width", "8", "--height", "8"]);
    assert!(o.status.success(), "{err}");
    assert!(
        stdout.contains("method       auto (auto-selected: "),
        "{stdout}"
    );
    // ... but not before a bad setting is refused.
    let (o, stdout, err) = run_text(&["bake", &obj, "--out", out, "--tol", "NaN"]);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("--tol must be a positive finite fraction"),
        "{err}"
    );
    assert_eq!(stdout, "", "printed before the error");
}

#[test]
fn hostile_messages_do_not_repeat_their_cause() {
    let (dir, obj) = squares_dir();
    let missing = dir.path().join("missing.obj");
    let out = dir.path().join("o.exr");
    let (o, _, err) = run_text(&[
        "bake",
        missing.to_str().expect("utf8"),
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
    let (o, _, err) = run_text(&[
        "bake",
        &obj,
        "--out",
        out.to_str().expect("utf8"),
        "--method",
        "auto",
        "--max-iters",
        "1",
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.matches("did not converge").count(), 1, "{err}");
    // An output that cannot be written, named once with its cause once.
    let (o, _, err) = run_text(&[
        "formfactors",
        &obj,
        "--quiet",
        "--json",
        "/proc/self/x/ff.json",
    ]);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let first = err.lines().next().unwrap_or("");
    assert_eq!(first.matches("(os error").count(), 1, "{err}");
}

#[test]
fn hostile_a_hierarchical_smooth_bake_at_the_largest_scale_is_finite_and_scale_free() {
    // The unit box, and the same box scaled to the largest accepted size (5e10: a diagonal of
    // 8.7e10 against the limit 1e11); a box 1e14 across is refused, saying so.
    const LARGEST: f64 = 5e10;
    let dir = tempfile::tempdir().expect("tempdir");
    let obj = fs::read_to_string(scene_path("unit-box")).expect("unit box");
    let scaled = |s: f64| -> String {
        obj.lines()
            .map(|l| match l.strip_prefix("v ") {
                Some(rest) => {
                    let c: Vec<String> = rest
                        .split_whitespace()
                        .map(|x| format!("{:e}", x.parse::<f64>().expect("number") * s))
                        .collect();
                    format!("v {}\n", c.join(" "))
                }
                None => format!("{l}\n"),
            })
            .collect()
    };
    fs::write(dir.path().join("small.obj"), &obj).expect("write");
    fs::write(dir.path().join("big.obj"), scaled(LARGEST)).expect("write");
    fs::write(dir.path().join("huge.obj"), scaled(1e14)).expect("write");
    fs::copy(
        scene_path("unit-box").with_extension("mtl"),
        dir.path().join("unit-box.mtl"),
    )
    .expect("mtl");
    let image = |name: &str, shading: &str| {
        let scene = dir.path().join(format!("{name}.obj"));
        let exr = dir.path().join(format!("{name}-{shading}.exr"));
        // From inside, looking down past a wall at the emitting floor.
        let s = if name == "big" { LARGEST } else { 1.0 };
        let (eye, target) = (
            format!("{:e},{:e},{:e}", 0.5 * s, 0.5 * s, 0.9 * s),
            format!("{:e},{:e},{:e}", 0.5 * s, 0.0, 0.3 * s),
        );
        let (o, _, err) = run_text(&[
            "bake",
            scene.to_str().expect("utf8"),
            "--method",
            "hierarchical",
            "--shading",
            shading,
            "--out",
            exr.to_str().expect("utf8"),
            "--width",
            "16",
            "--height",
            "16",
            "--spp",
            "4",
            "--eye",
            &eye,
            "--target",
            &target,
            "--quiet",
        ]);
        assert!(o.status.success(), "{err}");
        ["R", "G", "B"].map(|c| radiosity::output::read_exr_channel(&exr, c).expect("channel"))
    };
    let worst = |shading: &str| {
        let (small, big) = (image("small", shading), image("big", shading));
        let peak = small[0].iter().fold(0.0f32, |m, &v| m.max(v));
        assert!(peak > 0.0);
        let mut worst = 0.0f32;
        for (s, b) in small.iter().zip(&big) {
            for (&x, &y) in s.iter().zip(b) {
                assert!(
                    y.is_finite(),
                    "{shading}: a pixel of the scaled bake is {y}"
                );
                worst = worst.max((x - y).abs());
            }
        }
        worst / peak
    };
    // Radiance does not depend on the scene's scale, but each hierarchy is refined to its own
    // error ε = 0.01 of max E (on f32 geometry, so the leaves differ slightly): the images
    // agree to 2ε of the brightest pixel, flat (no interpolation) as well as smooth.
    let (smooth, flat) = (worst("smooth"), worst("flat"));
    assert!(
        smooth <= 0.02,
        "smooth: largest difference {smooth} of the peak"
    );
    assert!(flat <= 0.02, "flat: largest difference {flat} of the peak");
    let huge = dir.path().join("huge.obj");
    let out = dir.path().join("huge.exr");
    let (o, _, err) = run_text(&[
        "bake",
        huge.to_str().expect("utf8"),
        "--out",
        out.to_str().expect("utf8"),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("huge.obj: the scene is 1.7")
            && err.contains("e14 units across")
            && err.contains("outside [1e-9, 1e11]")
            && err.contains("rescale the scene"),
        "{err}"
    );
    assert!(!out.exists(), "a refused bake wrote {}", out.display());
}

#[test]
fn hostile_cg_converges_where_its_refinement_stagnated() {
    // Area sampling of large Cornell patches: rows of F up to 2.4, far from reciprocal.
    let dir = tempfile::tempdir().expect("tempdir");
    for (name, bytes) in shipped("cornell-box") {
        fs::write(dir.path().join(name), bytes).expect("write");
    }
    let obj = dir.path().join("cornell-box.obj");
    let solve = |solver: &str| {
        let exr = dir.path().join(format!("{solver}.exr"));
        let json = dir.path().join(format!("{solver}.json"));
        let (o, out, err) = run_text(&[
            "bake",
            obj.to_str().expect("utf8"),
            "--patch-size",
            "150",
            "--method",
            "area",
            "--samples",
            "64",
            "--solver",
            solver,
            "--out",
            exr.to_str().expect("utf8"),
            "--patches-out",
            json.to_str().expect("utf8"),
            "--width",
            "8",
            "--height",
            "8",
            "--quiet",
        ]);
        assert!(o.status.success(), "{solver}: {err}");
        let residual: f64 = out
            .lines()
            .find_map(|l| l.split("residual ").nth(1))
            .and_then(|r| r.split(',').next())
            .expect("residual")
            .parse()
            .expect("number");
        let v: serde_json::Value =
            serde_json::from_slice(&fs::read(&json).expect("json")).expect("json");
        let b: Vec<f64> = v["patches"]
            .as_array()
            .expect("patches")
            .iter()
            .flat_map(|p| (0..3).map(|c| p["radiosity"][c].as_f64().expect("B")))
            .collect();
        (residual, b, err)
    };
    let (cg_res, cg_b, cg_err) = solve("cg");
    let (_, gs_b, _) = solve("gauss-seidel");
    // The stopping threshold: --tol 1e-7 of the largest emitted radiosity, π · Ke 17.
    let tol = 1e-7 * std::f64::consts::PI * 17.0;
    assert!(cg_res <= tol, "true residual {cg_res} > {tol}");
    assert!(
        cg_err.contains("solved by gauss-seidel"),
        "no word of the fall-back: {cg_err}"
    );
    let b_max = gs_b.iter().fold(0.0f64, |m, &v| m.max(v));
    for (x, y) in cg_b.iter().zip(&gs_b) {
        // Two solutions whose residuals are below tol differ by at most tol / (1 − ρ·ΣF),
        // well under 1e-5 of the largest B here.
        assert!((x - y).abs() <= 1e-5 * b_max, "cg {x} vs gauss-seidel {y}");
    }
}

#[test]
fn hostile_a_hierarchical_run_that_cannot_finish_is_refused_at_once() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (name, bytes) in shipped("unit-box") {
        fs::write(dir.path().join(name), bytes).expect("write");
    }
    let obj = dir.path().join("unit-box.obj");
    let exr = dir.path().join("u.exr");
    let cases: [(&[&str], &str); 4] = [
        (
            &["--epsilon", "1e-12"],
            "at --epsilon 1e-12 (below 1e-4) refinement splits every face",
        ),
        (
            &["--epsilon", "1e-6"],
            "raise --epsilon (to 1e-4 or more) or --min-element",
        ),
        (&["--epsilon", "1e-300"], "up to 32766 elements"),
        (&["--min-element", "1e-12"], "raise --min-element"),
    ];
    for (flags, fragment) in cases {
        let mut args = vec![
            "bake",
            obj.to_str().expect("utf8"),
            "--method",
            "hierarchical",
            "--out",
            exr.to_str().expect("utf8"),
            "--quiet",
        ];
        args.extend_from_slice(flags);
        let start = Instant::now();
        let (o, _, err) = run_text(&args);
        let took = start.elapsed();
        assert_eq!(o.status.code(), Some(1), "{flags:?}: {err}");
        assert!(err.contains(fragment), "{flags:?}: no '{fragment}': {err}");
        // The estimate of time as well as of memory.
        assert!(
            err.contains("iB and") && err.contains("an hour"),
            "{flags:?}: {err}"
        );
        assert!(took < Duration::from_secs(5), "{flags:?} took {took:?}");
        assert!(!exr.exists());
    }
}
