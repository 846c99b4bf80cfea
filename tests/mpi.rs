//! The MPI pass and bake (`--features mpi`): `mpirun -n K radiosity formfactors` and
//! `mpirun -n K radiosity bake` for K = 1, 2, 3 against the single-process run (the same JSON
//! but for the timing, the same image), the shards' balance, and the faults every rank must
//! report. Needs `mpirun` (Open MPI: `--allow-run-as-root
//! --oversubscribe`, as CI runs as root on two cores).

#![cfg(feature = "mpi")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use radiosity::distributed::shard::partition;

#[path = "support/exr.rs"]
mod exr;
use exr::exr_content;

const BIN: &str = env!("CARGO_BIN_EXE_radiosity");
const SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell-box.obj");
/// A small pass: the Cornell box's patches at edge 100, 32 point pairs per pair.
const PASS: [&str; 4] = ["--patch-size", "100", "--samples", "32"];

/// The MPI launcher's variables, removed so the single-process run is not taken for a rank.
const LAUNCHER_VARS: [&str; 4] = ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "PMI_RANK"];

fn formfactors(scene: &str, extra: &[&str], json: &Path) -> Vec<String> {
    let mut a: Vec<String> = vec!["formfactors".into(), scene.into()];
    a.extend(extra.iter().map(|s| s.to_string()));
    a.extend([
        "--json".into(),
        json.display().to_string(),
        "--quiet".into(),
    ]);
    a
}

/// `mpirun` with one or more `-n K PROGRAM ARGS` groups (MPMD, joined by `:`), each rank
/// single-threaded (the machine has two cores for up to three ranks).
fn mpirun(groups: &[(usize, Vec<String>)]) -> Output {
    let mut c = Command::new("mpirun");
    c.args(["--allow-run-as-root", "--oversubscribe"]);
    for (k, (n, args)) in groups.iter().enumerate() {
        if k > 0 {
            c.arg(":");
        }
        c.args(["-n", &n.to_string(), BIN]).args(args);
    }
    c.env("RAYON_NUM_THREADS", "1")
        .output()
        .expect("mpirun runs (install openmpi-bin)")
}

fn single(args: &[String]) -> Output {
    let mut c = Command::new(BIN);
    c.args(args);
    for v in LAUNCHER_VARS {
        c.env_remove(v);
    }
    c.output().expect("radiosity runs")
}

/// The file's text with the value of `"seconds"` (the only timing) blanked.
fn without_timing(path: &Path) -> String {
    let text = std::fs::read_to_string(path).expect("JSON written");
    let key = "\"seconds\":";
    let at = text.find(key).expect("stats.seconds") + key.len();
    let end = at + text[at..].find([',', '}']).expect("value ends");
    format!("{}{}", &text[..at], &text[end..])
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn k_ranks_write_the_single_process_json() {
    let dir = tempfile::tempdir().expect("temp dir");
    let one = dir.path().join("one.json");
    let run = single(&formfactors(SCENE, &PASS, &one));
    assert!(run.status.success(), "{}", text(&run));
    let expected = without_timing(&one);
    let reports = accuracy_lines(&text(&run));
    assert!(
        reports.len() >= 3 && reports.iter().any(|l| l.starts_with("reciprocity")),
        "{reports:?}"
    );
    let parsed: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&one).expect("written")).expect("parses");
    let entries = parsed["form_factors"].as_array().map_or(0, Vec::len);
    let patches = parsed["patches"].as_array().map_or(0, Vec::len);
    assert!(
        patches >= 30 && entries > patches,
        "{patches} patches, {entries} entries"
    );
    for k in 1..=3 {
        let out = dir.path().join(format!("k{k}.json"));
        let run = mpirun(&[(k, formfactors(SCENE, &PASS, &out))]);
        let said = text(&run);
        assert!(run.status.success(), "K = {k}: {said}");
        // It ran as K ranks (not K copies of one process, which would write the same file).
        assert!(
            said.contains(&format!("distributed over {k} rank")),
            "{said}"
        );
        assert!(said.contains(&format!("rank {}", k - 1)), "{said}");
        assert_eq!(without_timing(&out), expected, "K = {k}");
        // The reports that need other ranks' rows (reciprocity) or all rows (closure) too.
        assert_eq!(accuracy_lines(&said), reports, "K = {k}");
    }
}

/// The summary's shaft, reciprocity and closure lines.
fn accuracy_lines(said: &str) -> Vec<String> {
    said.lines()
        .filter(|l| {
            ["shafts", "reciprocity", "closure"]
                .iter()
                .any(|k| l.starts_with(k))
                || l.contains("pairs with geometry in the shaft")
        })
        .map(String::from)
        .collect()
}

/// A bake of the small pass writing the image (with its bounce and error-bar layers) to
/// `exr` and the per-patch radiosity and error bars beside it.
fn bake(solver: &str, exr: &Path) -> Vec<String> {
    let mut a: Vec<String> = vec!["bake".into(), SCENE.into()];
    a.extend(PASS.iter().map(|s| s.to_string()));
    a.extend(
        [
            "--solver",
            solver,
            "--layers",
            "bounces,stderr",
            "--width",
            "48",
            "--height",
            "48",
            "--spp",
            "2",
            "--quiet",
            "--out",
        ]
        .map(String::from),
    );
    a.push(exr.display().to_string());
    a.push("--patches-out".into());
    a.push(exr.with_extension("patches.json").display().to_string());
    a
}

#[test]
fn k_ranks_bake_the_single_process_image_with_jacobi_and_cg() {
    let dir = tempfile::tempdir().expect("temp dir");
    for solver in ["jacobi", "cg"] {
        let one = dir.path().join(format!("one-{solver}.exr"));
        let run = single(&bake(solver, &one));
        assert!(run.status.success(), "{}", text(&run));
        let expected = exr_content(&one);
        let patches = std::fs::read(one.with_extension("patches.json")).ok();
        assert!(patches.as_ref().is_some_and(|p| p.len() > 1000));
        for k in 1..=3 {
            let out = dir.path().join(format!("k{k}-{solver}.exr"));
            let run = mpirun(&[(k, bake(solver, &out))]);
            let said = text(&run);
            assert!(run.status.success(), "{solver}, K = {k}: {said}");
            assert!(
                said.contains(&format!("distributed over {k} rank")),
                "{said}"
            );
            // The solve gathered the iterate per product; CG's transpose crossed ranks.
            assert!(said.contains("all-gathers"), "{said}");
            assert!(
                exr_content(&out) == expected,
                "{solver}, K = {k}: images differ"
            );
            assert!(
                std::fs::read(out.with_extension("patches.json")).ok() == patches,
                "{solver}, K = {k}: per-patch radiosity or error bars differ"
            );
        }
    }
}

#[test]
fn a_bake_that_cannot_run_split_is_refused_by_every_rank() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("b.exr");
    for (extra, message) in [
        (
            vec!["--solver", "gauss-seidel"],
            "--solver gauss-seidel updates one patch at a time",
        ),
        (
            vec!["--method", "hierarchical"],
            "the hierarchical bake runs in one process",
        ),
    ] {
        let mut args: Vec<String> = vec!["bake".into(), SCENE.into()];
        args.extend(PASS.iter().chain(&extra).map(|s| s.to_string()));
        args.extend(["--out".into(), out.display().to_string()]);
        let run = mpirun(&[(2, args)]);
        let said = text(&run);
        assert!(!run.status.success(), "{said}");
        assert_eq!(said.matches(message).count(), 2, "{said}");
        assert_eq!(
            std::fs::read_dir(dir.path()).map(|d| d.count()).ok(),
            Some(0)
        );
    }
}

#[test]
fn a_rank_with_other_arguments_stops_every_rank_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("f.json");
    let other: Vec<&str> = vec!["--patch-size", "100", "--samples", "64"];
    let run = mpirun(&[
        (1, formfactors(SCENE, &PASS, &out)),
        (1, formfactors(SCENE, &other, &out)),
    ]);
    let said = text(&run);
    assert!(!run.status.success(), "{said}");
    // Both ranks report rank 1's message.
    assert_eq!(
        said.matches("error: rank 1 of 2: its scene files or arguments differ")
            .count(),
        2,
        "{said}"
    );
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).map(|d| d.count()).ok(),
        Some(0)
    );
}

#[test]
fn a_scene_only_one_rank_cannot_read_stops_every_rank() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("f.json");
    let missing: PathBuf = dir.path().join("missing.obj");
    let run = mpirun(&[
        (1, formfactors(SCENE, &PASS, &out)),
        (1, formfactors(&missing.display().to_string(), &PASS, &out)),
        (1, formfactors(SCENE, &PASS, &out)),
    ]);
    let said = text(&run);
    assert!(!run.status.success(), "{said}");
    let message = format!("rank 1 of 3: cannot read {}", missing.display());
    assert_eq!(said.matches(&message).count(), 3, "{said}");
    assert_eq!(
        std::fs::read_dir(dir.path()).map(|d| d.count()).ok(),
        Some(0)
    );
}

#[test]
fn shards_cover_the_rows_in_order_within_one_row_of_their_share() {
    // Costs of very different sizes, as rows of an open city are.
    let costs: Vec<f64> = (0..997u64)
        .map(|i| 1.0 + ((i * 7919) % 101) as f64 * if i % 13 == 0 { 50.0 } else { 1.0 })
        .collect();
    let total: f64 = costs.iter().sum();
    let largest = costs.iter().copied().fold(0.0, f64::max);
    for k in [1, 2, 3, 7, 64] {
        let shards = partition(&costs, k);
        assert_eq!(shards.len(), k);
        assert_eq!(shards[0].start, 0);
        assert_eq!(shards[k - 1].end, costs.len());
        assert!(shards.windows(2).all(|w| w[0].end == w[1].start));
        for s in &shards {
            let cost: f64 = costs[s.clone()].iter().sum();
            assert!(
                cost <= total / k as f64 + largest,
                "k = {k}: {cost} of {total}"
            );
        }
    }
    // Equal costs: equal counts; more ranks than rows: empty shards, every row once.
    let equal = partition(&[1.0; 12], 4);
    assert!(equal.iter().all(|s| s.len() == 3), "{equal:?}");
    let sparse = partition(&[1.0; 2], 5);
    assert_eq!(sparse.iter().map(|s| s.len()).sum::<usize>(), 2);
}
