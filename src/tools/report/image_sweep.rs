//! The image panel's sweeps: whole bakes of both methods at increasing effort, each image
//! against the path-traced reference, against its wall time.
//!
//! Every run is a library bake ([`crate::bake::bake`]) with the defaults of `radiosity bake`
//! and the reference's camera, so its time is what a user waits for the image: loading,
//! form factors or refinement, solve and render. Each method varies the setting that buys its
//! accuracy:
//!
//! - `matrix` (the `auto` estimator at the bake's samples per pair): the patch size, as the
//!   longest side of the scene's bounds divided by [`PATCH_FRACTIONS`] in steps of √2. The
//!   image of a full-matrix bake is limited by its patches (constant radiosity per patch,
//!   smoothed at render), so the patch size is what a second more buys; the samples per pair
//!   only reduce noise down to that floor. A step doubles the patches and quadruples the
//!   pairs, so the next step is skipped when the time spent plus 4× the last run's would
//!   exceed the method's share.
//! - `hierarchical`: ε over [`EPSILONS`] in half decades, elements down to the bake's
//!   default size; the next ε is skipped when the time spent plus 2× the last run's would
//!   exceed the share.
//!
//! Each method has half the image budget; its first setting always runs. A setting that
//! cannot run (a pass too large for the limits, a solve that does not converge) ends that
//! method's series with a note; the rest of the report is kept.

use std::path::Path;
use std::time::Instant;

use super::image_errors::{measure, ImageErrors};
use super::image_reference::ImageReference;
use super::{error_chain, ImageOptions, ReportError};
use crate::bake::{bake, BakeConfig, BakeError, BakeMethod, PatchSize};
use crate::formfactor::Method;
use crate::tools::verify::Verification;

/// Divisors of the scene's longest side giving the matrix series' patch sizes.
pub const PATCH_FRACTIONS: [f64; 9] = [2.0, 2.83, 4.0, 5.66, 8.0, 11.3, 16.0, 22.6, 32.0];

/// ε of the hierarchical series (a fraction of what each receiver gets).
pub const EPSILONS: [f64; 7] = [1.0, 0.3, 0.1, 0.03, 0.01, 0.003, 0.001];

/// The two methods of the panel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageMethod {
    /// The full matrix (`auto`), swept over the patch size.
    Matrix,
    /// The hierarchy, swept over ε.
    Hierarchical,
}

impl ImageMethod {
    /// Both, in the order they run.
    pub const ALL: [ImageMethod; 2] = [ImageMethod::Matrix, ImageMethod::Hierarchical];

    /// The name in `image-runs.csv`, the plot and `report.md`.
    pub fn name(self) -> &'static str {
        match self {
            ImageMethod::Matrix => "matrix",
            ImageMethod::Hierarchical => "hierarchical",
        }
    }

    /// What the series varies.
    pub fn parameter(self) -> &'static str {
        match self {
            ImageMethod::Matrix => "patch-fraction",
            ImageMethod::Hierarchical => "epsilon",
        }
    }

    /// The settings of the series, least effort first.
    pub fn values(self) -> Vec<f64> {
        match self {
            ImageMethod::Matrix => PATCH_FRACTIONS.to_vec(),
            ImageMethod::Hierarchical => EPSILONS.to_vec(),
        }
    }

    /// How much longer the next setting is expected to take than the last.
    fn growth(self) -> f64 {
        match self {
            ImageMethod::Matrix => 4.0,
            ImageMethod::Hierarchical => 2.0,
        }
    }
}

/// One bake of the panel.
#[derive(Clone, Debug)]
pub struct ImageRun {
    pub method: ImageMethod,
    /// The patch fraction or ε ([`ImageMethod::parameter`]).
    pub value: f64,
    /// Patches of the matrix, leaf elements of the hierarchy.
    pub elements: usize,
    /// Wall time of the whole bake.
    pub seconds: f64,
    pub errors: ImageErrors,
}

/// Both series, with the block comparison of each series' last run (for its heat map).
#[derive(Clone, Debug)]
pub struct ImagePanel {
    pub reference: ImageReference,
    pub runs: Vec<ImageRun>,
    /// Per method, the block comparison of its last (most accurate) run.
    pub last: Vec<(ImageMethod, Verification)>,
    /// Settings that could not run, and why.
    pub notes: Vec<String>,
}

/// Runs both series against `reference`.
///
/// # Errors
/// An image that cannot be compared with the reference (a different pixel grid).
pub fn sweep(
    path: &Path,
    reference: ImageReference,
    options: &ImageOptions,
    seed: u64,
    progress: &mut dyn FnMut(&str),
) -> Result<ImagePanel, ReportError> {
    let share = options.budget / 2.0;
    let mut panel = ImagePanel {
        reference,
        runs: Vec::new(),
        last: Vec::new(),
        notes: Vec::new(),
    };
    for method in ImageMethod::ALL {
        let (mut spent, mut last) = (0.0, 0.0);
        let mut verification = None;
        for value in method.values() {
            if spent > 0.0 && spent + method.growth() * last > share {
                break;
            }
            match run(path, &panel.reference, method, value, seed) {
                Ok((r, v)) => {
                    progress(&format!(
                        "image        {} {}={}: {:.3} s, {} elements, pixel RMS rel {:.2} %, median block {:.2} %",
                        method.name(), method.parameter(), r.value, r.seconds, r.elements,
                        100.0 * r.errors.pixel_rms_rel, 100.0 * r.errors.median_block
                    ));
                    (spent, last) = (spent + r.seconds, r.seconds);
                    panel.runs.push(r);
                    verification = Some(v);
                }
                Err(RunFailure::Bake(e)) => {
                    let note = format!(
                        "{} {}={value} did not run: {}",
                        method.name(),
                        method.parameter(),
                        error_chain(&e)
                    );
                    progress(&format!("image        {note}"));
                    panel.notes.push(note);
                    break;
                }
                Err(RunFailure::Compare(e)) => return Err(e),
            }
        }
        if let Some(v) = verification {
            panel.last.push((method, v));
        }
    }
    Ok(panel)
}

/// The bake of `method` at `value` through the reference's camera; nothing is written.
pub fn config(
    path: &Path,
    reference: &ImageReference,
    method: ImageMethod,
    value: f64,
    seed: u64,
) -> BakeConfig {
    // The bake checks that its EXR could be written; it is never written.
    let exr = std::env::temp_dir().join("radiosity-report-image.exr");
    let mut config = BakeConfig::new(path, exr).with_seed(seed);
    config.camera = reference.camera_choice();
    match method {
        ImageMethod::Hierarchical => {
            config.method = Some(BakeMethod::Hierarchical);
            config.hierarchy.epsilon = value;
        }
        ImageMethod::Matrix => {
            config.method = Some(BakeMethod::Matrix(Method::Auto));
            config.patch_size = PatchSize::FractionOfBounds(value as f32);
        }
    }
    config
}

enum RunFailure {
    Bake(BakeError),
    Compare(ReportError),
}

fn run(
    path: &Path,
    reference: &ImageReference,
    method: ImageMethod,
    value: f64,
    seed: u64,
) -> Result<(ImageRun, Verification), RunFailure> {
    let config = config(path, reference, method, value, seed);
    let start = Instant::now();
    let baked = bake(&config, &()).map_err(RunFailure::Bake)?;
    let seconds = start.elapsed().as_secs_f64();
    let (errors, v) = measure(&baked.frame, reference).map_err(RunFailure::Compare)?;
    let elements = baked
        .hierarchy()
        .map_or(baked.scene.patches.len(), |h| h.leaves.patches.len());
    let run = ImageRun {
        method,
        value,
        elements,
        seconds,
        errors,
    };
    Ok((run, v))
}

/// One bake of `method` at `value`, measured against `reference` (what each step of
/// [`sweep`] does).
///
/// # Errors
/// The bake fails, or its image has another pixel grid than the reference's.
pub fn measure_one(
    path: &Path,
    reference: &ImageReference,
    method: ImageMethod,
    value: f64,
    seed: u64,
) -> Result<ImageRun, ReportError> {
    match run(path, reference, method, value, seed) {
        Ok((r, _)) => Ok(r),
        Err(RunFailure::Bake(e)) => Err(ReportError::Bake(e)),
        Err(RunFailure::Compare(e)) => Err(e),
    }
}
