//! What a bake needs, validated once before any work.

use std::path::{Path, PathBuf};

use super::camera::CameraChoice;
use super::limits::{PassLimits, PassTooLarge};
use crate::formfactor::{EstimatorError, EstimatorSettings, Method};
use crate::matrix::diagnostics::Reciprocity;
use crate::output::{scene_files, OutputError};
use crate::render::{CameraError, RenderOptions};
use crate::solve::{SolveError, SolverKind, Start};

/// Most bounce layers `--layers bounces` may add (each is a full image per sample).
pub const MAX_BOUNCE_LAYERS: usize = 64;

/// How faces are split into patches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PatchSize {
    /// Patches no longer than this (scene units).
    Fixed(f32),
    /// The longest side of the scene's bounding box divided by this.
    FractionOfBounds(f32),
}

/// Solver, stopping rule and start of the radiosity solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveSettings {
    pub solver: SolverKind,
    /// Relative tolerance: the solve stops when the true residual is at most this fraction
    /// of the channel's largest emitted radiosity, or `abs_tol` if larger.
    pub tol: f64,
    /// Absolute tolerance on the true residual, in radiosity units (W m⁻²).
    pub abs_tol: f64,
    pub max_iters: usize,
    pub start: Start,
    /// Light limited to this many bounces (the first K+1 terms of the power series).
    pub bounces: Option<usize>,
}

/// The EXR's extra layers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Layers {
    /// `direct`, `bounce1` … `bounceK`, `rest`: they add up to the full image.
    pub bounces: bool,
    /// The patch id per pixel (`patch.id`).
    pub patch: bool,
    /// The error bar of the radiance.
    pub stderr: bool,
}

/// Where a bake writes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OutputPaths {
    /// The OpenEXR image (always written).
    pub exr: PathBuf,
    /// A tone-mapped sRGB PNG.
    pub preview: Option<PathBuf>,
    /// Radiosity and its error bar per patch, JSON or CSV by extension.
    pub patches: Option<PathBuf>,
    /// The baked mesh as glTF 2.0 (`.glb` or `.gltf`).
    pub gltf: Option<PathBuf>,
    /// Hierarchical bakes: radiosity per leaf element.
    pub leaves: Option<PathBuf>,
}

impl OutputPaths {
    /// Every path, the EXR first.
    pub fn all(&self) -> Vec<PathBuf> {
        std::iter::once(&self.exr)
            .chain(&self.preview)
            .chain(&self.patches)
            .chain(&self.gltf)
            .chain(&self.leaves)
            .cloned()
            .collect()
    }
}

impl OutputPaths {
    /// Extensions, directories and writability of every output, then the clobber guard
    /// against every input of `scene` and every other output.
    ///
    /// # Errors
    /// The first output that could not be written, or would overwrite an input or another
    /// output.
    pub fn check(&self, scene: &Path) -> Result<(), BakeError> {
        let mut typed = vec![(&self.exr, &["exr"][..])];
        if let Some(p) = &self.preview {
            typed.push((p, &["png"]));
        }
        if let Some(p) = &self.gltf {
            typed.push((p, &["glb", "gltf"]));
        }
        for (path, exts) in typed {
            if !exts.iter().any(|e| extension(path).as_deref() == Some(*e)) {
                return Err(setting(format!(
                    "{}: output must end in .{}",
                    path.display(),
                    exts.join(" or .")
                )));
            }
        }
        let all = self.all();
        for path in &all {
            check_writable(path)?;
        }
        for (p, flag) in [
            (&self.patches, "--patches-out"),
            (&self.leaves, "--leaves-out"),
        ] {
            if let Some(p) = p {
                let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
                if ext != "json" && ext != "csv" {
                    return Err(setting(format!(
                        "{}: {flag} must end in .json or .csv",
                        p.display()
                    )));
                }
            }
        }
        crate::output::check_outputs(&scene_files(scene), &all)?;
        Ok(())
    }
}

/// Everything a full-matrix bake needs.
#[derive(Clone, Debug, PartialEq)]
pub struct BakeConfig {
    /// The OBJ (or View3D) scene.
    pub scene: PathBuf,
    pub patch_size: PatchSize,
    pub limits: PassLimits,
    pub method: Method,
    /// Samples, seed, target error, quadrature and hemicube settings of the estimator.
    pub estimator: EstimatorSettings,
    pub reciprocity: Reciprocity,
    pub solve: SolveSettings,
    pub layers: Layers,
    pub camera: CameraChoice,
    pub render: RenderOptions,
    pub outputs: OutputPaths,
}

/// Why a bake did not run or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    #[error("{0}")]
    Setting(String),
    #[error(transparent)]
    Estimator(#[from] EstimatorError),
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    #[error(transparent)]
    TooLarge(#[from] PassTooLarge),
    #[error("building the Embree scene")]
    Embree(#[from] crate::raytrace::EmbreeError),
    #[error(transparent)]
    Camera(#[from] CameraError),
    #[error("camera {}", path.display())]
    CameraFile { path: PathBuf, source: CameraError },
    #[error("solving with {solver}")]
    Solve {
        solver: SolverKind,
        source: SolveError,
    },
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("writing {}", path.display())]
    Write { path: PathBuf, source: OutputError },
}

fn setting(message: String) -> BakeError {
    BakeError::Setting(message)
}

impl BakeConfig {
    /// Checks every setting and every output before any work, so a bad value writes nothing.
    ///
    /// # Errors
    /// The first setting, camera or output that cannot give a meaningful result.
    pub fn validate(&self) -> Result<(), BakeError> {
        if self.outputs.leaves.is_some() {
            return Err(setting(format!(
                "--leaves-out needs --method hierarchical: --method {} makes the full matrix, which has no leaf elements",
                self.method
            )));
        }
        self.outputs.check(&self.scene)?;
        self.check_settings()?;
        self.camera.check()?;
        Ok(())
    }

    fn check_settings(&self) -> Result<(), BakeError> {
        let tol = self.solve.tol;
        if !(tol.is_finite() && tol > 0.0) {
            return Err(setting(format!(
                "--tol must be a positive finite fraction (such as 1e-7), got {tol}"
            )));
        }
        if tol >= 1.0 {
            return Err(setting(format!(
                "--tol {tol} would stop before the first bounce is converged: it is a fraction of the largest emitted radiosity, use a value below 1 (such as 1e-7)"
            )));
        }
        let abs = self.solve.abs_tol;
        if !(abs.is_finite() && abs >= 0.0) {
            return Err(setting(format!(
                "--abs-tol must be a non-negative finite radiosity (such as 0), got {abs}"
            )));
        }
        if self.solve.max_iters == 0 {
            return Err(setting("--max-iters must be at least 1".into()));
        }
        let bounces = self.solve.bounces.unwrap_or(3);
        if self.layers.bounces && bounces > MAX_BOUNCE_LAYERS {
            return Err(setting(format!(
                "--layers bounces with --bounces {bounces} would write {} image layers (at most {MAX_BOUNCE_LAYERS} bounces): lower --bounces, or leave out --layers bounces",
                bounces + 2
            )));
        }
        crate::formfactor::check_settings(self.method, &self.estimator)?;
        Ok(())
    }
}

fn extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
}

/// The directory of `path` exists and takes a new file now, not after the form factors,
/// solve and render; `path` is not a directory.
fn check_writable(path: &Path) -> Result<(), BakeError> {
    // A device or FIFO is written in place: its directory (`/dev`) takes no new file.
    if crate::output::is_special(path) {
        return Ok(());
    }
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if dir.exists() && !dir.is_dir() {
        return Err(setting(format!(
            "{}: {} is not a directory",
            path.display(),
            dir.display()
        )));
    }
    if !dir.is_dir() {
        return Err(setting(format!(
            "{}: directory {} does not exist",
            path.display(),
            dir.display()
        )));
    }
    let probe = dir.join(format!(".radiosity-write-test-{}", std::process::id()));
    match std::fs::File::create_new(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
        }
        Err(e) => {
            return Err(setting(format!(
                "{}: cannot write in {}: {e}",
                path.display(),
                dir.display()
            )))
        }
    }
    if path.is_dir() {
        return Err(setting(format!("{}: is a directory", path.display())));
    }
    Ok(())
}
