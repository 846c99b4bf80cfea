//! Refactoring guard: the shipped scenes' JSON and EXR output at fixed seeds, bit for bit.
//!
//! Moving code must not change a single output bit. Each case runs one command of the CLI and
//! hashes what it wrote (64-bit FNV-1a): the EXR's size, string attributes (sorted: the `exr`
//! crate writes them in hash-map order, so the file's bytes vary from run to run) and every
//! channel's sample bits, and the JSON with its timings and the scene's path taken out. The expected hashes in `tests/golden/hashes.txt` were
//! recorded from the tree before a move; after the move every case must reproduce them.
//!
//! A change that is meant to change output (a new stopping rule, a better estimator) records
//! new hashes with `RADIOSITY_BLESS=1 cargo test golden`, and its commit message says what
//! changed and by how much. About 10 s on 2 cores.
//!
//! The same cases also run as another CPU would run them: with Embree limited to its SSE4.2
//! kernels, and with glibc's FMA/AVX variants of its maths functions masked. Both must give
//! the recorded hashes, so output that starts to depend on the CPU fails on any machine, not
//! only on the next one (docs/numerics.md, "Reproducibility").

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::support::run_cli;

#[path = "support/exr.rs"]
pub(crate) mod exr;
use exr::exr_content;

/// One command whose outputs are hashed: a name, the arguments (the outputs are appended as
/// `--json`/`--out`/`--patches-out` into a temporary directory), and which outputs it writes.
struct Case {
    name: &'static str,
    args: &'static [&'static str],
    outputs: &'static [Output],
}

#[derive(Clone, Copy)]
enum Output {
    FormFactorJson,
    Exr,
    PatchesJson,
}

const CASES: &[Case] = &[
    Case {
        name: "formfactors-cornell-auto",
        args: &[
            "formfactors",
            "scenes/cornell-box.obj",
            "--patch-size",
            "100",
            "--samples",
            "32",
            "--seed",
            "7",
        ],
        outputs: &[Output::FormFactorJson],
    },
    Case {
        name: "formfactors-parallel-area",
        args: &[
            "formfactors",
            "scenes/parallel-squares.obj",
            "--method",
            "area",
            "--samples",
            "256",
            "--seed",
            "3",
        ],
        outputs: &[Output::FormFactorJson],
    },
    Case {
        name: "formfactors-perpendicular-solid-angle",
        args: &[
            "formfactors",
            "scenes/perpendicular-squares.obj",
            "--method",
            "solid-angle",
            "--samples",
            "256",
            "--seed",
            "3",
        ],
        outputs: &[Output::FormFactorJson],
    },
    Case {
        name: "formfactors-blocked-projected",
        args: &[
            "formfactors",
            "scenes/blocked-squares.obj",
            "--method",
            "projected",
            "--samples",
            "256",
            "--seed",
            "3",
        ],
        outputs: &[Output::FormFactorJson],
    },
    Case {
        name: "formfactors-unit-box-hemicube",
        args: &[
            "formfactors",
            "scenes/unit-box.obj",
            "--method",
            "hemicube",
            "--patch-size",
            "0.25",
            "--resolution",
            "64",
        ],
        outputs: &[Output::FormFactorJson],
    },
    Case {
        name: "bake-cornell-auto",
        args: &[
            "bake",
            "scenes/cornell-box.obj",
            "--method",
            "auto",
            "--patch-size",
            "100",
            "--seed",
            "7",
            "--width",
            "64",
            "--height",
            "64",
            "--layers",
            "stderr",
        ],
        outputs: &[Output::Exr, Output::PatchesJson],
    },
    Case {
        name: "bake-cornell-hierarchical",
        args: &[
            "bake",
            "scenes/cornell-box.obj",
            "--method",
            "hierarchical",
            "--seed",
            "7",
            "--width",
            "64",
            "--height",
            "64",
        ],
        outputs: &[Output::Exr, Output::PatchesJson],
    },
    Case {
        name: "bake-unit-box-hemicube",
        args: &[
            "bake",
            "scenes/unit-box.obj",
            "--method",
            "hemicube",
            "--patch-size",
            "0.25",
            "--resolution",
            "64",
            "--width",
            "32",
            "--height",
            "32",
            // The view a bake without a camera took before the default camera looked for the
            // lit front faces (from outside, on the −z side: the backs of the box's faces),
            // pinned so that this guard of the pipeline keeps its recorded hash.
            "--eye",
            "0.5,0.5,-2.032089",
            "--target",
            "0.5,0.5,0.5",
        ],
        outputs: &[Output::Exr, Output::PatchesJson],
    },
];

fn hashes_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/hashes.txt")
}

/// 64-bit FNV-1a.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The JSON without what legitimately differs between runs: timings and the scene's path.
fn stable_json(text: &str) -> String {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(map) => {
                map.retain(|k, _| !(k.contains("second") || k == "scene"));
                map.values_mut().for_each(strip);
            }
            serde_json::Value::Array(items) => items.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v: serde_json::Value = serde_json::from_str(text).expect("output JSON parses");
    strip(&mut v);
    v.to_string()
}

/// The environments the cases run in besides the machine's own: each makes this machine take
/// a code path another x86-64 CPU would take.
const OTHER_CPUS: &[(&str, &[(&str, &str)])] = &[
    (
        "Embree's SSE4.2 kernels",
        &[("RADIOSITY_EMBREE_CONFIG", "max_isa=sse4.2")],
    ),
    (
        "glibc without its FMA/AVX variants",
        &[(
            "GLIBC_TUNABLES",
            "glibc.cpu.hwcaps=-FMA,-AVX2,-AVX512F,-AVX,-AVX_Usable,-AVX2_Usable,-FMA_Usable",
        )],
    ),
];

/// Runs every case and returns `name/output → hash`.
fn run_cases() -> BTreeMap<String, String> {
    run_cases_with(&[])
}

/// Runs every case with `env` added to the command's environment.
fn run_cases_with(env: &[(&str, &str)]) -> BTreeMap<String, String> {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut out = BTreeMap::new();
    for case in CASES {
        let mut args: Vec<String> = case.args.iter().map(|s| s.to_string()).collect();
        let mut files = Vec::new();
        for (k, o) in case.outputs.iter().enumerate() {
            let (flag, ext, tag) = match o {
                Output::FormFactorJson => ("--json", "json", "json"),
                Output::Exr => ("--out", "exr", "exr"),
                Output::PatchesJson => ("--patches-out", "json", "patches"),
            };
            let path = dir.path().join(format!("{}-{k}.{ext}", case.name));
            args.push(flag.into());
            args.push(path.display().to_string());
            files.push((*o, tag, path));
        }
        args.push("--quiet".into());
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let run = run_cli(&refs, env);
        assert!(
            run.status.success(),
            "{}: {}",
            case.name,
            String::from_utf8_lossy(&run.stderr)
        );
        for (o, tag, path) in files {
            let bytes = std::fs::read(&path).expect("output written");
            let hash = match o {
                Output::Exr => fnv1a(&exr_content(&path)),
                Output::FormFactorJson | Output::PatchesJson => {
                    fnv1a(stable_json(&String::from_utf8_lossy(&bytes)).as_bytes())
                }
            };
            out.insert(format!("{}/{tag}", case.name), format!("{hash:016x}"));
        }
    }
    out
}

fn recorded() -> BTreeMap<String, String> {
    let recorded = std::fs::read_to_string(hashes_file()).expect("tests/golden/hashes.txt");
    recorded
        .lines()
        .filter_map(|l| l.split_once(' '))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

fn as_text(hashes: &BTreeMap<String, String>) -> String {
    hashes.iter().map(|(k, v)| format!("{k} {v}\n")).collect()
}

/// The keys whose hashes differ between `want` and `got` (or are in only one).
fn differing<'a>(
    want: &'a BTreeMap<String, String>,
    got: &'a BTreeMap<String, String>,
) -> Vec<&'a String> {
    let keys: std::collections::BTreeSet<&String> = want
        .keys()
        .chain(got.keys())
        .filter(|k| want.get(*k) != got.get(*k))
        .collect();
    keys.into_iter().collect()
}

#[test]
fn shipped_scenes_give_the_recorded_output_bit_for_bit() {
    let got = run_cases();
    let text = as_text(&got);
    if std::env::var_os("RADIOSITY_BLESS").is_some() {
        std::fs::write(hashes_file(), &text).expect("write hashes");
        return;
    }
    let want = recorded();
    let differ = differing(&want, &got);
    assert!(
        differ.is_empty(),
        "outputs differ from tests/golden/hashes.txt: {differ:?}\nnow:\n{text}"
    );
}

#[test]
fn shipped_scenes_give_the_recorded_output_on_other_cpus_code_paths() {
    if std::env::var_os("RADIOSITY_BLESS").is_some() {
        return;
    }
    let want = recorded();
    for (what, env) in OTHER_CPUS {
        let got = run_cases_with(env);
        let differ = differing(&want, &got);
        assert!(
            differ.is_empty(),
            "with {what}, outputs differ from tests/golden/hashes.txt: {differ:?}\nnow:\n{}",
            as_text(&got)
        );
    }
}

#[test]
fn the_hash_sees_a_single_flipped_bit() {
    // The guard is only as good as its hash: one bit of one byte must change it.
    let a = b"radiosity".to_vec();
    let mut b = a.clone();
    b[4] ^= 1;
    assert_ne!(fnv1a(&a), fnv1a(&b));
    // Timings and paths are left out, values are not.
    let x = r#"{"scene":"a","stats":{"seconds":1.0,"rays":5},"v":0.5}"#;
    let y = r#"{"scene":"b","stats":{"seconds":2.0,"rays":5},"v":0.5}"#;
    let z = r#"{"scene":"b","stats":{"seconds":2.0,"rays":5},"v":0.50000001}"#;
    assert_eq!(stable_json(x), stable_json(y));
    assert_ne!(stable_json(y), stable_json(z));
}
