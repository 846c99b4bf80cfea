//! The reference matrix a report measures against: exact where a sidecar file gives it, else
//! a high-accuracy `auto` matrix computed once and cached beside the scene under a hash.
//!
//! Exact sidecar: `NAME.reference.json` beside `NAME.obj`, used only when the scene is loaded
//! whole (no `--patch-size`) and its `obj_sha256` matches the OBJ's bytes:
//! `{"source": "...", "obj_sha256": "hex", "patches": N, "entries": [{"i": 0, "j": 1,
//! "value": F}, ...]}` (entries absent are 0). Cache: `NAME.reference-<hash>.json`, where the
//! hash (SHA-256, first 16 hex digits) covers the OBJ and MTL bytes and the settings (patch
//! size, method, samples, seed, cache version), so any change makes a new file and a stale
//! one is never read. Beside the scene when that directory is writable, else in the fallback
//! directory (the report's output directory).

use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::{ReportError, ReportOptions};
use crate::formfactor::{build_estimator, compute, Entry, EstimatorSettings, FormFactorMatrix};
use crate::formfactor::{Method, QuadratureOptions};
use crate::raytrace::Tracer;
use crate::scene::Scene;

/// Bump when the cached format or the way the reference is computed changes.
const CACHE_VERSION: u32 = 1;

/// Where the reference came from.
#[derive(Clone, Debug, PartialEq)]
pub enum ReferenceSource {
    /// Closed forms from the sidecar file.
    Exact { path: PathBuf, source: String },
    /// Read from the cache file.
    Cached { path: PathBuf },
    /// Computed now and written to the cache file.
    Computed { path: PathBuf },
}

/// The reference matrix with its provenance and its own error bar.
#[derive(Clone, Debug)]
pub struct Reference {
    pub matrix: FormFactorMatrix,
    pub source: ReferenceSource,
    /// `auto` samples per pair (0 for exact).
    pub samples: u32,
    /// Seconds the reference's form factor pass took when it was computed.
    pub seconds: f64,
    /// Largest and RMS error bar of its entries (0 for exact).
    pub max_stderr: f64,
    pub rms_stderr: f64,
    /// The hash of scene and settings (empty for exact).
    pub hash: String,
    /// What was wrong with a cache file that was ignored (and recomputed).
    pub warnings: Vec<String>,
}

impl Reference {
    /// One line: where it came from and its error bar.
    pub fn describe(&self) -> String {
        match &self.source {
            ReferenceSource::Exact { path, source } => {
                format!("exact ({source}, from {})", path.display())
            }
            ReferenceSource::Cached { path } | ReferenceSource::Computed { path } => format!(
                "{}: auto at {} samples per pair ({:.2} s when computed), error bar max {:.2e}, rms {:.2e}, {}",
                if matches!(self.source, ReferenceSource::Cached { .. }) { "cached" } else { "computed" },
                self.samples, self.seconds, self.max_stderr, self.rms_stderr, path.display()
            ),
        }
    }
}

#[derive(Serialize, Deserialize)]
struct ExactFile {
    source: String,
    obj_sha256: String,
    patches: usize,
    entries: Vec<ExactEntry>,
}

#[derive(Serialize, Deserialize)]
struct ExactEntry {
    i: u32,
    j: u32,
    value: f64,
}

#[derive(Serialize, Deserialize)]
struct CacheFile {
    hash: String,
    settings: String,
    patches: usize,
    samples: u32,
    seconds: f64,
    /// Rows of `[j, value, stderr]`.
    rows: Vec<Vec<(u32, f32, f32)>>,
}

/// The exact sidecar, the cache, or a new reference (written to the cache).
///
/// # Errors
/// Unreadable scene files, a malformed sidecar or cache file, an unwritable cache.
pub fn obtain(
    obj: &Path,
    scene: &Scene,
    tracer: &Tracer,
    options: &ReportOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<Reference, ReportError> {
    let read = |p: &Path| {
        fs::read(p).map_err(|source| ReportError::Read {
            path: p.to_path_buf(),
            source,
        })
    };
    let obj_bytes = read(obj)?;
    if options.patch_size.is_none() {
        if let Some(r) = exact(obj, &obj_bytes, scene)? {
            return Ok(r);
        }
    }
    let settings = format!(
        "version={CACHE_VERSION};patch_size={:?};method=auto;samples={};seed={}",
        options.patch_size, options.reference_samples, options.seed
    );
    let mut h = Sha256::new();
    h.update(&obj_bytes);
    for mtl in mtl_paths(obj, &obj_bytes) {
        h.update(mtl.to_string_lossy().as_bytes());
        h.update(fs::read(&mtl).unwrap_or_default());
    }
    h.update(settings.as_bytes());
    let hash: String = h
        .finalize()
        .iter()
        .take(8)
        .map(|b| format!("{b:02x}"))
        .collect();
    let stem = obj
        .file_stem()
        .map_or("scene".into(), |s| s.to_string_lossy());
    let name = format!("{stem}.reference-{hash}.json");
    let beside = obj.parent().unwrap_or(Path::new(".")).join(&name);
    let fallback = options.fallback_dir.join(&name);
    let mut warnings = Vec::new();
    for path in [&beside, &fallback] {
        if path.is_file() {
            match read_cache(&read(path)?, &hash, &settings, scene.patches.len()) {
                Ok((matrix, samples, seconds)) => {
                    let source = ReferenceSource::Cached { path: path.clone() };
                    return Ok(finish(matrix, source, samples, seconds, hash));
                }
                Err(reason) => warnings.push(format!(
                    "{}: {reason}: ignored, the reference is computed again",
                    path.display()
                )),
            }
        }
    }

    progress(&format!(
        "reference    computing auto at {} samples per pair ...",
        options.reference_samples
    ));
    let s = EstimatorSettings {
        quadrature: QuadratureOptions::default(),
        ..EstimatorSettings::new(options.reference_samples, options.seed)
    };
    let est = build_estimator(Method::Auto, scene, tracer, &s)?;
    let (matrix, stats) = compute(scene, est.as_ref(), &|| {});
    let file = CacheFile {
        hash: hash.clone(),
        settings,
        patches: scene.patches.len(),
        samples: options.reference_samples,
        seconds: stats.seconds,
        rows: (0..matrix.n())
            .map(|i| {
                matrix
                    .row_entries(i)
                    .map(|e| (e.j, e.value, e.stderr))
                    .collect()
            })
            .collect(),
    };
    let bytes = serde_json::to_vec(&file).map_err(|e| bad(&beside, e))?;
    let store = |p: &Path| {
        crate::output::write_atomically(p, |w| std::io::Write::write_all(w, &bytes))
            .map_err(|e: std::io::Error| e)
    };
    let path = match store(&beside) {
        Ok(()) => beside,
        Err(_) => {
            fs::create_dir_all(&options.fallback_dir).map_err(|e| write_err(&fallback, e))?;
            store(&fallback).map_err(|e| write_err(&fallback, e))?;
            fallback
        }
    };
    let samples = options.reference_samples;
    let mut r = finish(
        matrix,
        ReferenceSource::Computed { path },
        samples,
        stats.seconds,
        hash,
    );
    r.warnings = warnings;
    Ok(r)
}

/// Slack on a row sum above 1 in a reference: rounding, plus 6 error bars of the row.
const ROW_SUM_SLACK: f64 = 1e-4;

/// A cached reference, checked against what this run would compute: same hash, settings and
/// patch count, a well-formed matrix ([`FormFactorMatrix::try_from_rows`]) whose rows sum to
/// at most 1 within their error bars.
fn read_cache(
    bytes: &[u8],
    hash: &str,
    settings: &str,
    patches: usize,
) -> Result<(FormFactorMatrix, u32, f64), String> {
    let file: CacheFile = serde_json::from_slice(bytes).map_err(|e| e.to_string())?;
    if file.hash != hash || file.settings != settings {
        return Err("hash or settings do not match this run".into());
    }
    if file.patches != patches || file.rows.len() != patches {
        return Err(format!(
            "{} rows for {} patches, the scene has {patches}",
            file.rows.len(),
            file.patches
        ));
    }
    if !(file.seconds.is_finite() && file.seconds >= 0.0) {
        return Err(format!("seconds {} is not a duration", file.seconds));
    }
    let matrix = try_from_rows(file.rows)?;
    check_row_sums(&matrix)?;
    Ok((matrix, file.samples, file.seconds))
}

/// Every row of a reference sums to at most 1 (within [`ROW_SUM_SLACK`] and 6 error bars).
fn check_row_sums(m: &FormFactorMatrix) -> Result<(), String> {
    for i in 0..m.n() {
        let (sum, bar) = (m.row_sum(i), m.row_sum_stderr(i));
        if sum > 1.0 + ROW_SUM_SLACK + 6.0 * bar {
            return Err(format!(
                "row {i} of F sums to {sum:.6}: no patch sends out more than all its light"
            ));
        }
    }
    Ok(())
}

fn exact(obj: &Path, obj_bytes: &[u8], scene: &Scene) -> Result<Option<Reference>, ReportError> {
    let path = obj.with_extension("reference.json");
    if !path.is_file() {
        return Ok(None);
    }
    let bytes = fs::read(&path).map_err(|source| ReportError::Read {
        path: path.clone(),
        source,
    })?;
    let file: ExactFile = serde_json::from_slice(&bytes).map_err(|e| bad(&path, e))?;
    if file.obj_sha256 != hex(&Sha256::digest(obj_bytes)) || file.patches != scene.patches.len() {
        return Ok(None);
    }
    let n = scene.patches.len();
    let mut rows: Vec<Vec<(u32, f32, f32)>> = vec![Vec::new(); n];
    for e in &file.entries {
        if e.i as usize >= n || e.j as usize >= n || !e.value.is_finite() {
            return Err(bad(&path, format!("entry ({}, {}) out of range", e.i, e.j)));
        }
        rows[e.i as usize].push((e.j, e.value as f32, 0.0));
    }
    for r in &mut rows {
        r.sort_by_key(|e| e.0);
    }
    let matrix = try_from_rows(rows).map_err(|e| bad(&path, e))?;
    check_row_sums(&matrix).map_err(|e| bad(&path, e))?;
    let source = ReferenceSource::Exact {
        path,
        source: file.source,
    };
    Ok(Some(finish(matrix, source, 0, 0.0, String::new())))
}

/// SHA-256 of `bytes` in lower-case hex (the sidecar's `obj_sha256`).
pub fn hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// The MTL files an OBJ names with `mtllib`, relative to its directory.
fn mtl_paths(obj: &Path, bytes: &[u8]) -> Vec<PathBuf> {
    let dir = obj.parent().unwrap_or(Path::new("."));
    String::from_utf8_lossy(bytes)
        .lines()
        .filter_map(|l| l.trim().strip_prefix("mtllib "))
        .flat_map(|names| {
            names
                .split_whitespace()
                .map(|n| dir.join(n))
                .collect::<Vec<_>>()
        })
        .collect()
}

fn try_from_rows(rows: Vec<Vec<(u32, f32, f32)>>) -> Result<FormFactorMatrix, String> {
    FormFactorMatrix::try_from_rows(
        rows.into_iter()
            .map(|r| {
                r.into_iter()
                    .map(|(j, value, stderr)| Entry { j, value, stderr })
                    .collect()
            })
            .collect(),
    )
}

fn finish(
    matrix: FormFactorMatrix,
    source: ReferenceSource,
    samples: u32,
    seconds: f64,
    hash: String,
) -> Reference {
    let (mut max, mut sq, mut n) = (0.0f64, 0.0, 0usize);
    for i in 0..matrix.n() {
        for e in matrix.row_entries(i) {
            let s = if e.stderr.is_finite() {
                f64::from(e.stderr)
            } else {
                0.0
            };
            max = max.max(s);
            sq += s * s;
            n += 1;
        }
    }
    let rms_stderr = if n > 0 { (sq / n as f64).sqrt() } else { 0.0 };
    Reference {
        matrix,
        source,
        samples,
        seconds,
        max_stderr: max,
        rms_stderr,
        hash,
        warnings: Vec::new(),
    }
}

fn bad(path: &Path, e: impl std::fmt::Display) -> ReportError {
    ReportError::BadReference {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

fn write_err(path: &Path, e: std::io::Error) -> ReportError {
    ReportError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}
