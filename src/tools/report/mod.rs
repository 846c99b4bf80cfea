//! Error against run time: sweeps every form factor method and solver on one scene and
//! measures each run's time and error against a reference.
//!
//! [`run`] loads the scene, finds the reference (`reference`: an exact sidecar file, a cached
//! high-accuracy matrix, or one computed and cached now), sweeps the Monte Carlo estimators,
//! the hemicube and the solvers (`sweep`) and the hierarchy at decreasing ε
//! ([`hierarchical`]), and measures every run ([`metrics`]). The image panel then path traces
//! the scene ([`image_reference`]) and bakes it with both methods at increasing effort
//! ([`image_sweep`]), each image against the reference pixel by pixel ([`image_errors`]).
//! [`write()`] turns the result into `runs.csv`, `solver-history.csv`, `image-runs.csv`,
//! `report.md`, the plots (PNG and SVG), the reference (EXR and PNG) and the heat maps, every
//! file written atomically after all the work is done.

pub(crate) mod csv;
pub mod hierarchical;
pub mod image_errors;
pub mod image_reference;
pub mod image_sweep;
pub(crate) mod markdown;
pub mod metrics;
pub mod plot;
pub(crate) mod reference;
pub(crate) mod sweep;

use std::path::{Path, PathBuf};

pub use image_reference::ImageReference;
pub use image_sweep::{ImageMethod, ImagePanel, ImageRun};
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
    #[error("the image panel's time budget must be a positive number of seconds, got {0}")]
    ImageBudget(f64),
    #[error("the image panel's reference needs 2..={max} samples per pixel, got {0}", max = crate::pathtrace::MAX_SPP)]
    ReferenceSpp(u32),
    #[error("the image panel's size must be in 1..={max} pixels each way, got {0}x{1}", max = crate::render::camera::MAX_SIZE)]
    ImageSize(u32, u32),
    #[error("the image panel's reference")]
    PathTrace(#[from] crate::pathtrace::PathTraceError),
    #[error("the image panel's bake")]
    Bake(#[from] crate::bake::BakeError),
    #[error("comparing an image with the reference")]
    Verify(#[from] crate::tools::verify::VerifyError),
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
    /// The image panel: path-traced reference and both methods' bakes against it.
    pub images: ImageOptions,
}

/// Settings of the image panel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageOptions {
    /// Pixels of the reference and of every bake.
    pub width: u32,
    pub height: u32,
    /// Samples per pixel of the path-traced reference; `None`: as many as fit in the budget
    /// ([`image_reference::auto_spp`]).
    pub reference_spp: Option<u32>,
    /// Wall-clock seconds the bakes may take, half per method; the reference chosen by the
    /// budget may take as long again.
    pub budget: f64,
}

impl Default for ImageOptions {
    /// 128 × 128 pixels, a reference as good as the budget allows, a [`DEFAULT_IMAGE_BUDGET`].
    fn default() -> Self {
        ImageOptions {
            width: 128,
            height: 128,
            reference_spp: None,
            budget: DEFAULT_IMAGE_BUDGET,
        }
    }
}

impl ImageOptions {
    /// A positive budget, samples and size in range.
    ///
    /// # Errors
    /// The first setting out of range.
    pub fn validate(&self) -> Result<(), ReportError> {
        if !(self.budget.is_finite() && self.budget > 0.0) {
            return Err(ReportError::ImageBudget(self.budget));
        }
        if let Some(spp) = self.reference_spp {
            if !(2..=crate::pathtrace::MAX_SPP).contains(&spp) {
                return Err(ReportError::ReferenceSpp(spp));
            }
        }
        let size = 1..=crate::render::camera::MAX_SIZE;
        if !(size.contains(&self.width) && size.contains(&self.height)) {
            return Err(ReportError::ImageSize(self.width, self.height));
        }
        Ok(())
    }
}

/// Seconds the image panel's bakes take unless told otherwise (the command line gives them
/// the report's `--budget`).
pub const DEFAULT_IMAGE_BUDGET: f64 = DEFAULT_BUDGET;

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
            images: ImageOptions::default(),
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
        self.images.validate()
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
    /// The image panel; `None` when it could not be made (see `images_skipped`).
    pub images: Option<ImagePanel>,
    /// Why there is no image panel: nothing in the scene emits (the images would be black),
    /// or the scene cannot be path traced or baked as a whole.
    pub images_skipped: Option<String>,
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
    let (images, images_skipped) = if scene.has_emitters() {
        match image_panel(path, options, progress) {
            Ok(panel) => (Some(panel), None),
            Err(e) => (None, Some(error_chain(&e))),
        }
    } else {
        (None, Some("nothing in the scene emits".to_string()))
    };
    if let Some(why) = &images_skipped {
        progress(&format!("image        no image panel: {why}"));
    }
    Ok(Report {
        scene: path.display().to_string(),
        patches: scene.patches.len(),
        budget: options.budget,
        reference,
        runs,
        solvers,
        images,
        images_skipped,
    })
}

/// An error with its sources, `: `-separated.
pub(crate) fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut source = e.source();
    while let Some(cause) = source {
        s.push_str(": ");
        s.push_str(&cause.to_string());
        source = cause.source();
    }
    s
}

/// The path-traced reference and both methods' series against it.
fn image_panel(
    path: &Path,
    options: &ReportOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<ImagePanel, ReportError> {
    let reference = image_reference::trace(path, &options.images, options.seed)?;
    progress(&format!("image ref    {}", reference.describe()));
    image_sweep::sweep(path, reference, &options.images, options.seed, progress)
}

/// The files [`write()`] makes in `dir`: the CSVs, `report.md` and every plot as SVG and PNG.
pub fn output_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = ["runs.csv", "solver-history.csv", "report.md"]
        .iter()
        .chain(&IMAGE_FILES)
        .map(|f| dir.join(f))
        .collect();
    for chart in plot::CHART_FILES.iter().chain(&[plot::IMAGE_CHART]) {
        files.extend(["svg", "png"].map(|ext| dir.join(format!("{chart}.{ext}"))));
    }
    files
}

/// The image panel's files besides its plot: its table, the reference's EXR (radiance and
/// `stderr`) and PNG, and the heat maps of each method's last run.
pub const IMAGE_FILES: [&str; 5] = [
    "image-runs.csv",
    "image-reference.exr",
    "image-reference.png",
    "image-heatmap-matrix.png",
    "image-heatmap-hierarchical.png",
];

/// Writes `runs.csv`, `solver-history.csv`, `report.md`, the plots and the image panel's files
/// into `dir` (created if missing), all together or none; `command` is the command line recorded at the top of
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
    if let Some(panel) = &report.images {
        written.extend(write_image_files(panel, dir)?);
    }
    let md = dir.join("report.md");
    let text = markdown::render(report, command);
    crate::output::write_atomically(&md, |w| std::io::Write::write_all(w, text.as_bytes()))
        .map_err(|e: std::io::Error| err(&md, e.to_string()))?;
    written.push(md);
    Ok(written)
}

/// `image-runs.csv`, the reference's EXR and PNG, the panel's plot and the heat maps.
fn write_image_files(panel: &ImagePanel, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let err = |path: &Path, reason: String| ReportError::Write {
        path: path.to_path_buf(),
        reason,
    };
    let mut written = Vec::new();
    let table = dir.join(IMAGE_FILES[0]);
    crate::output::write_atomically(&table, |w| csv::write_image_runs(w, panel))
        .map_err(|e: std::io::Error| err(&table, e.to_string()))?;
    written.push(table);
    let frame = &panel.reference.traced.frame;
    let exr = dir.join(IMAGE_FILES[1]);
    let attributes = [
        ("method", "pathtrace".to_string()),
        ("spp", panel.reference.spp.to_string()),
        (
            "camera",
            crate::bake::describe_camera(&panel.reference.camera),
        ),
    ]
    .map(|(k, v)| (format!("radiosity/{k}"), v));
    crate::output::write_exr(&exr, frame, &attributes, false)
        .map_err(|e| err(&exr, e.to_string()))?;
    written.push(exr);
    let png = dir.join(IMAGE_FILES[2]);
    crate::output::write_preview_png(&png, frame, f32::NAN)
        .map_err(|e| err(&png, e.to_string()))?;
    written.push(png);
    written.extend(plot::write_panels(&plot::image_charts(panel), dir)?);
    for (method, v) in &panel.last {
        let path = dir.join(format!("image-heatmap-{}.png", method.name()));
        crate::tools::verify::write_heatmap(&path, v).map_err(|e| err(&path, e.to_string()))?;
        written.push(path);
    }
    Ok(written)
}
