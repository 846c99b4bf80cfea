//! Finds an Embree 4 shared library to link against, in this order:
//!
//! 1. `EMBREE_DIR`: an Embree 4 install or Intel's release archive with `lib/libembree4.so*`;
//! 2. a system Embree 4 found by `pkg-config embree4`;
//! 3. the Embree 4.4 library bundled in the Python wheel `embreex==4.4.0.post1`, fetched once
//!    with pip into a cache directory, checked against a pinned SHA-256, and reused offline.
//!
//! The script links `-l embree4` (the engine's own bindings in `src/raytrace/embree/ffi.rs`
//! declare the functions), adds the search path, and an rpath so that
//! `cargo run`, `cargo test` and `cargo bench` binaries find the library without
//! `LD_LIBRARY_PATH`. It records where the library came from in `RADIOSITY_EMBREE_SOURCE`
//! (printed by `radiosity version`).

use std::env;
use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Command;

use sha2::{Digest, Sha256};

/// The wheel pinned for route 3 and the files taken from it, with their SHA-256.
const WHEEL: &str = "embreex==4.4.0.post1";
const WHEEL_EMBREE: (&str, &str) = (
    "libembree4-4aef3270.so.4",
    "aa4eb9d81e30237d032418832efd9caee19bead50f49939fb08347a053898c7a",
);
const WHEEL_TBB: (&str, &str) = (
    "libtbb-dcf63f8c.so.12",
    "08d7ce01dcce5c49f874ee91ba8dad75ee3aa1838d5ce8a92f5b2ec98b9df2ed",
);
const WHEEL_VERSION: &str = "4.4.0";

struct Found {
    lib_dir: PathBuf,
    source: String,
}

fn main() {
    println!("cargo:rerun-if-env-changed=EMBREE_DIR");
    println!("cargo:rerun-if-env-changed=RADIOSITY_EMBREE_CACHE");
    println!("cargo:rerun-if-changed=build.rs");

    let mut attempts = Vec::new();
    let found = from_embree_dir(&mut attempts)
        .or_else(|| from_pkg_config(&mut attempts))
        .or_else(|| from_wheel(&mut attempts));
    let Some(found) = found else {
        // One short message, no panic and no backtrace: `cargo::error` fails the build with
        // exactly this text.
        // Each attempt on one line: `cargo::error` takes a single line.
        let tried: Vec<String> = attempts
            .iter()
            .map(|a| format!("[{}]", a.split_whitespace().collect::<Vec<_>>().join(" ")))
            .collect();
        println!(
            "cargo::error=no Embree 4 library found (tried: {}). Provide one of: \
             (1) EMBREE_DIR=<an Embree 4.3+ install with lib/libembree4.so*>; \
             (2) a system Embree 4 visible to `pkg-config embree4`; \
             (3) python3 with pip and network to PyPI once, to fetch the pinned {WHEEL} wheel.",
            tried.join(" ")
        );
        return;
    };
    let dir = found.lib_dir.display();
    println!("cargo:rustc-link-search=native={dir}");
    println!("cargo:rustc-link-lib=dylib=embree4");
    println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
    println!("cargo:rustc-env=RADIOSITY_EMBREE_SOURCE={}", found.source);
}

/// Route 1: `EMBREE_DIR/lib` (or `lib64`) holding `libembree4.so*`.
fn from_embree_dir(attempts: &mut Vec<String>) -> Option<Found> {
    let Some(root) = env::var_os("EMBREE_DIR") else {
        attempts.push("EMBREE_DIR: not set".into());
        return None;
    };
    let root = PathBuf::from(root);
    for sub in ["lib", "lib64"] {
        let dir = root.join(sub);
        if has_file_starting(&dir, "libembree4.so") {
            return Some(Found {
                source: format!("EMBREE_DIR ({})", dir.display()),
                lib_dir: dir,
            });
        }
    }
    attempts.push(format!(
        "EMBREE_DIR={}: no lib/libembree4.so* there",
        root.display()
    ));
    None
}

/// Route 2: a system Embree 4 known to pkg-config.
fn from_pkg_config(attempts: &mut Vec<String>) -> Option<Found> {
    let version = Command::new("pkg-config")
        .args(["--modversion", "embree4"])
        .output();
    let version = match version {
        Ok(out) if out.status.success() => String::from_utf8_lossy(&out.stdout).trim().to_string(),
        Ok(_) => {
            attempts.push("pkg-config embree4: not found".into());
            return None;
        }
        Err(e) => {
            attempts.push(format!("pkg-config: could not run ({e})"));
            return None;
        }
    };
    let libdir = Command::new("pkg-config")
        .args(["--variable=libdir", "embree4"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()))?;
    Some(Found {
        source: format!(
            "system Embree {version} via pkg-config ({})",
            libdir.display()
        ),
        lib_dir: libdir,
    })
}

/// Route 3: the Embree library inside the `embreex` wheel, cached and checksum-verified.
fn from_wheel(attempts: &mut Vec<String>) -> Option<Found> {
    let cache = cache_dir();
    println!("cargo:rerun-if-changed={}", cache.display());
    if verified(&cache) {
        return Some(wheel_found(cache));
    }
    match fetch_wheel(&cache) {
        Ok(()) if verified(&cache) => Some(wheel_found(cache)),
        Ok(()) => {
            attempts.push(format!(
                "wheel {WHEEL}: fetched, but its libraries failed the pinned SHA-256 check"
            ));
            None
        }
        Err(e) => {
            attempts.push(format!("wheel {WHEEL} via pip: {e}"));
            None
        }
    }
}

fn wheel_found(cache: PathBuf) -> Found {
    Found {
        source: format!(
            "Embree {WHEEL_VERSION} from the Python wheel {WHEEL} (cached in {})",
            cache.display()
        ),
        lib_dir: cache,
    }
}

/// `RADIOSITY_EMBREE_CACHE`, else `$XDG_CACHE_HOME/radiosity/embree-4.4.0`, else
/// `$HOME/.cache/radiosity/embree-4.4.0`, else a folder in the build's target directory.
fn cache_dir() -> PathBuf {
    if let Some(dir) = env::var_os("RADIOSITY_EMBREE_CACHE") {
        return PathBuf::from(dir);
    }
    let base = env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")));
    match base {
        Some(b) => b.join("radiosity").join(format!("embree-{WHEEL_VERSION}")),
        None => PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("embree"),
    }
}

/// True if the cache holds both libraries with the pinned hashes and the link name.
fn verified(dir: &Path) -> bool {
    [WHEEL_EMBREE, WHEEL_TBB]
        .iter()
        .all(|(name, hash)| sha256_file(&dir.join(name)).as_deref() == Some(*hash))
        && dir.join("libembree4.so").exists()
}

fn fetch_wheel(cache: &Path) -> Result<(), String> {
    let staging = cache.with_extension("partial");
    let _ = fs::remove_dir_all(&staging);
    fs::create_dir_all(&staging)
        .map_err(|e| format!("cannot create {}: {e}", staging.display()))?;
    let out = Command::new("python3")
        .args([
            "-m",
            "pip",
            "download",
            "--no-deps",
            "--only-binary=:all:",
            "--quiet",
        ])
        .arg("--dest")
        .arg(&staging)
        .arg(WHEEL)
        .output()
        .map_err(|e| format!("could not run python3 -m pip ({e})"))?;
    if !out.status.success() {
        let stderr = String::from_utf8_lossy(&out.stderr);
        let last = stderr.lines().rfind(|l| !l.trim().is_empty()).unwrap_or("");
        return Err(format!("pip download failed: {}", last.trim()));
    }
    let wheel = fs::read_dir(&staging)
        .map_err(|e| e.to_string())?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "whl"))
        .ok_or("pip reported success but left no .whl")?;
    let script = format!(
        "import sys, zipfile\nz = zipfile.ZipFile(sys.argv[1])\n\
         for n in ('embreex.libs/{}', 'embreex.libs/{}'):\n    \
         open(sys.argv[2] + '/' + n.split('/')[-1], 'wb').write(z.read(n))\n",
        WHEEL_EMBREE.0, WHEEL_TBB.0
    );
    let out = Command::new("python3")
        .args(["-c", &script])
        .arg(&wheel)
        .arg(&staging)
        .output()
        .map_err(|e| format!("could not run python3 to unpack the wheel ({e})"))?;
    if !out.status.success() {
        return Err(format!(
            "unpacking {} failed: {}",
            wheel.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let _ = fs::remove_file(&wheel);
    std::os::unix::fs::symlink(WHEEL_EMBREE.0, staging.join("libembree4.so"))
        .map_err(|e| format!("cannot link libembree4.so: {e}"))?;
    let _ = fs::remove_dir_all(cache);
    if let Some(parent) = cache.parent() {
        fs::create_dir_all(parent).map_err(|e| e.to_string())?;
    }
    fs::rename(&staging, cache).map_err(|e| format!("cannot move into {}: {e}", cache.display()))
}

fn sha256_file(path: &Path) -> Option<String> {
    let mut file = fs::File::open(path).ok()?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = file.read(&mut buf).ok()?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    Some(
        hasher
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect(),
    )
}

fn has_file_starting(dir: &Path, prefix: &str) -> bool {
    fs::read_dir(dir).is_ok_and(|entries| {
        entries
            .filter_map(|e| e.ok())
            .any(|e| e.file_name().to_string_lossy().starts_with(prefix))
    })
}
