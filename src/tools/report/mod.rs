//! Error against run time: sweeps every form factor method and solver on one scene and
//! measures each run's time and error against a reference.
//!
//! [`run`] loads the scene, finds the reference (`reference`: an exact sidecar file, a cached
//! high-accuracy matrix, or one computed and cached now), sweeps the Monte Carlo estimators,
//! the hemicube and the solvers (`sweep`) and the hierarchy at decreasing ε
//! ([`hierarchical`]), and measures every run ([`metrics`]). [`write()`]
//! turns the result into `runs.csv`, `solver-history.csv`, `report.md` and the plots (PNG and
//! SVG), every file written atomically after all the work is done.

pub(crate) mod csv;
pub mod hierarchical;
pub(crate) mod markdown;
pub mod metrics;
pub mod plot;
pub(crate) mod reference;
pub(crate) mod sweep;

use std::path::{Path, PathBuf};

pub use metrics::RunErrors;
pub use reference::{Reference, ReferenceSource};
pub use sweep::{Run, SolverHistory};

use crate::scene::{self, LoadOptions};

/// Why a report cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("the time budget must be a positive number of seconds, got {0}")]
    Budget(f64),
    #[error("the reference's samples per pair must be between 16 and {max}, got {0}", max = max_reference_samples())]
    ReferenceSamples(u32),
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    #[error("building the Embree scene: {0}")]
    Tracer(String),
    #[error(transparent)]
    Estimator(#[from] crate::formfactor::EstimatorError),
    #[error(transparent)]
    Hemicube(#[from] crate::formfactor::hemicube::HemicubeError),
    #[error("solving the reference system")]
    Solve(#[from] crate::solve::SolveError),
    #[error("reading {path}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {reason}")]
    BadReference { path: PathBuf, reason: String },
    #[error("writing {path}: {reason}")]
    Write { path: PathBuf, reason: String },
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    #[error("hierarchical run")]
    Hierarchical(#[from] crate::hierarchical::HierarchicalError),
}

/// Most samples per pair the reference's `auto` pass can take (whole replicates of the
/// longest sample stream); more would be silently capped.
pub fn max_reference_samples() -> u32 {
    crate::formfactor::samples_per_pair(crate::formfactor::Method::Auto, u32::MAX)
}

/// Settings of a report.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportOptions {
    /// Wall-clock seconds the sweep may spend on form factor passes (the reference is extra).
    pub budget: f64,
    pub patch_size: Option<f32>,
    pub seed: u64,
    /// Samples per pair of the computed reference (`auto`).
    pub reference_samples: u32,
    /// Where the reference cache goes when the scene's directory is not writable.
    pub fallback_dir: PathBuf,
}

/// Seconds a report's sweep spends on form factor passes unless told otherwise.
pub const DEFAULT_BUDGET: f64 = 60.0;

/// Samples per pair of the computed reference unless told otherwise.
pub const DEFAULT_REFERENCE_SAMPLES: u32 = 1 << 14;

impl ReportOptions {
    /// The defaults of `radiosity report`: a [`DEFAULT_BUDGET`] sweep over whole faces,
    /// seed 0, a reference at [`DEFAULT_REFERENCE_SAMPLES`] samples per pair cached beside
    /// the scene (or in `fallback_dir`).
    pub fn new(fallback_dir: impl Into<PathBuf>) -> ReportOptions {
        ReportOptions {
            budget: DEFAULT_BUDGET,
            patch_size: None,
            seed: 0,
            reference_samples: DEFAULT_REFERENCE_SAMPLES,
            fallback_dir: fallback_dir.into(),
        }
    }

    /// Checks the settings before any work.
    ///
    /// # Errors
    /// A non-positive or non-finite budget; fewer than 16 reference samples.
    pub fn validate(&self) -> Result<(), ReportError> {
        if !(self.budget.is_finite() && self.budget > 0.0) {
            return Err(ReportError::Budget(self.budget));
        }
        if !(16..=max_reference_samples()).contains(&self.reference_samples) {
            return Err(ReportError::ReferenceSamples(self.reference_samples));
        }
        Ok(())
    }
}

/// Everything measured for one scene.
#[derive(Clone, Debug)]
pub struct Report {
    pub scene: String,
    pub patches: usize,
    pub budget: f64,
    pub reference: Reference,
    pub runs: Vec<Run>,
    pub solvers: Vec<SolverHistory>,
}

/// Measures every method on the scene at `path`.
///
/// # Errors
/// Bad options, an unreadable scene or reference, or a reference system that cannot be solved.
pub fn run(
    path: &Path,
    options: &ReportOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<Report, ReportError> {
    options.validate()?;
    let scene = scene::load(
        path,
        &LoadOptions {
            patch_size: options.patch_size,
        },
    )?;
    let tracer =
        crate::raytrace::Tracer::new(&scene).map_err(|e| ReportError::Tracer(e.to_string()))?;
    let reference = reference::obtain(path, &scene, &tracer, options, progress)?;
    progress(&format!("reference    {}", reference.describe()));
    let truth = metrics::Truth::new(&scene, &reference.matrix)?;
    let mut runs = sweep::sweep(&scene, &tracer, &truth, options, progress)?;
    runs.extend(hierarchical::sweep(
        &scene, &tracer, &truth, options, progress,
    )?);
    let solvers = sweep::solvers(&reference.matrix, &truth);
    runs.extend(sweep::solver_runs(&solvers));
    Ok(Report {
        scene: path.display().to_string(),
        patches: scene.patches.len(),
        budget: options.budget,
        reference,
        runs,
        solvers,
    })
}

/// The files [`write()`] makes in `dir`: the CSVs, `report.md` and every plot as SVG and PNG.
pub fn output_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = ["runs.csv", "solver-history.csv", "report.md"]
        .iter()
        .map(|f| dir.join(f))
        .collect();
    for chart in plot::CHART_FILES {
        files.extend(["svg", "png"].map(|ext| dir.join(format!("{chart}.{ext}"))));
    }
    files
}

/// Writes `runs.csv`, `solver-history.csv`, `report.md` and the plots into `dir` (created if
/// missing), all together or none; `command` is the command line recorded at the top of
/// `report.md`.
///
/// # Errors
/// `dir` is a file or cannot be created; a file cannot be written.
pub fn write(report: &Report, dir: &Path, command: &str) -> Result<Vec<PathBuf>, ReportError> {
    crate::output::together(|| write_files(report, dir, command))
}

fn write_files(report: &Report, dir: &Path, command: &str) -> Result<Vec<PathBuf>, ReportError> {
    let err = |path: &Path, reason: String| ReportError::Write {
        path: path.to_path_buf(),
        reason,
    };
    if dir.exists() && !dir.is_dir() {
        return Err(err(dir, "not a directory".into()));
    }
    std::fs::create_dir_all(dir).map_err(|e| err(dir, e.to_string()))?;
    let mut written = Vec::new();
    let runs = dir.join("runs.csv");
    crate::output::write_atomically(&runs, |w| csv::write_runs(w, &report.runs))
        .map_err(|e: std::io::Error| err(&runs, e.to_string()))?;
    written.push(runs);
    let hist = dir.join("solver-history.csv");
    crate::output::write_atomically(&hist, |w| csv::write_history(w, &report.solvers))
        .map_err(|e: std::io::Error| err(&hist, e.to_string()))?;
    written.push(hist);
    written.extend(plot::write_all(report, dir)?);
    let md = dir.join("report.md");
    let text = markdown::render(report, command);
    crate::output::write_atomically(&md, |w| std::io::Write::write_all(w, text.as_bytes()))
        .map_err(|e: std::io::Error| err(&md, e.to_string()))?;
    written.push(md);
    Ok(written)
}
