//! What a bake needs, validated once before any work.

use std::path::{Path, PathBuf};

use super::camera::CameraChoice;
use super::choice::{BakeMethod, MethodChoice};
use super::hierarchy::HierarchySettings;
use super::limits::{PassLimits, PassTooLarge};
use crate::formfactor::{EstimatorError, EstimatorSettings, Method, QuadratureOptions};
use crate::matrix::diagnostics::Reciprocity;
use crate::output::{scene_files, OutputError};
use crate::render::camera::MAX_SIZE;
use crate::render::{CameraError, GatherOptions, RenderOptions, Shading};
use crate::solve::{SolveError, SolverKind, Start};

/// Most bounce layers [`Layers::bounces`] may add (each is a full image per sample).
pub const MAX_BOUNCE_LAYERS: usize = 64;

/// Bounces the bounce layers split off when [`SolveSettings::bounces`] does not say.
pub const DEFAULT_BOUNCE_LAYERS: usize = 3;

/// A bake's analytic values, by the double contour integral to 1e-8 absolute: far below the
/// noise of the sampled pairs at a bake's sample count.
pub const BAKE_QUADRATURE: QuadratureOptions = QuadratureOptions {
    rel_tol: 1e-4,
    abs_tol: 1e-8,
    max_splits: 256,
    contour: true,
};

/// Patches no longer than the longest side of the scene's bounding box divided by this,
/// unless a size is given: about 2,500 patches for the Cornell box, as fine as a bake can go
/// within a minute.
pub const DEFAULT_PATCH_FRACTION: f32 = 16.0;

/// Samples per pair of a bake's Monte Carlo estimators: a quick image over tight error bars.
pub const DEFAULT_SAMPLES: u32 = 32;

/// How faces are split into patches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PatchSize {
    /// Patches no longer than this (scene units).
    Fixed(f32),
    /// The longest side of the scene's bounding box divided by this.
    FractionOfBounds(f32),
}

impl Default for PatchSize {
    /// [`DEFAULT_PATCH_FRACTION`] of the scene's bounds.
    fn default() -> Self {
        PatchSize::FractionOfBounds(DEFAULT_PATCH_FRACTION)
    }
}

impl PatchSize {
    /// The longest side a patch of `whole` (the scene as loaded, faces unsplit) may have.
    pub fn resolve(self, whole: &crate::scene::Scene) -> f32 {
        match self {
            PatchSize::Fixed(l) => l,
            PatchSize::FractionOfBounds(k) => {
                let (lo, hi) = whole.bounds();
                (hi - lo).max_element() / k
            }
        }
    }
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

impl Default for SolveSettings {
    /// Gauss–Seidel from the emission to `1e-7` of the largest emitted radiosity, at most
    /// 10,000 iterations, every bounce.
    fn default() -> Self {
        SolveSettings {
            solver: SolverKind::GaussSeidel,
            tol: 1e-7,
            abs_tol: 0.0,
            max_iters: 10_000,
            start: Start::Emission,
            bounces: None,
        }
    }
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
                return Err(OutputCheck::Extension {
                    path: path.clone(),
                    expected: exts,
                }
                .into());
            }
        }
        let all = self.all();
        for path in &all {
            check_writable(path)?;
        }
        for (p, table) in [
            (&self.patches, ResultTable::Patches),
            (&self.leaves, ResultTable::Leaves),
        ] {
            if let Some(p) = p {
                let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
                if ext != "json" && ext != "csv" {
                    return Err(OutputCheck::TableExtension {
                        path: p.clone(),
                        table,
                    }
                    .into());
                }
            }
        }
        crate::output::check_outputs(&scene_files(scene), &all)?;
        Ok(())
    }
}

/// Everything a bake needs, whichever method it runs.
#[derive(Clone, Debug, PartialEq)]
pub struct BakeConfig {
    /// The OBJ (or View3D) scene.
    pub scene: PathBuf,
    pub patch_size: PatchSize,
    pub limits: PassLimits,
    /// The full matrix by one of its estimators, or the hierarchy; `None`: chosen by the
    /// scene's patch count ([`super::choose_method`]).
    pub method: Option<BakeMethod>,
    /// Samples, seed, target error, quadrature and hemicube settings of the full matrix's
    /// estimator.
    pub estimator: EstimatorSettings,
    /// ε and the smallest element of the hierarchy (when it runs).
    pub hierarchy: HierarchySettings,
    pub reciprocity: Reciprocity,
    pub solve: SolveSettings,
    pub layers: Layers,
    pub camera: CameraChoice,
    pub render: RenderOptions,
    /// The final gather: direct light computed per shading point at render time
    /// (`docs/final-gather.md`). By default the method's own ([`Gather::ByMethod`], the full
    /// gather for the hierarchy).
    pub gather: Gather,
    pub outputs: OutputPaths,
}

/// Which final gather a bake runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gather {
    /// The method's own: this full gather for the hierarchy, whose leaves alone are measured
    /// 4.6 % off the path tracer per 32×32 block on the Cornell box and 0.2–0.4 % with it;
    /// none for the full matrix, whose patches carry the light.
    ByMethod(GatherOptions),
    /// No final gather: the image shows the solution's radiosity.
    Off,
    /// This gather, whichever the method.
    With(GatherOptions),
}

impl Default for Gather {
    /// [`Gather::ByMethod`] with [`GatherOptions::full`].
    fn default() -> Gather {
        Gather::ByMethod(GatherOptions::full())
    }
}

impl Gather {
    /// The gather a bake by `method` runs.
    pub fn for_method(self, method: BakeMethod) -> Option<GatherOptions> {
        match (self, method) {
            (Gather::ByMethod(g), BakeMethod::Hierarchical) => Some(g),
            (Gather::ByMethod(_), BakeMethod::Matrix(_)) | (Gather::Off, _) => None,
            (Gather::With(g), _) => Some(g),
        }
    }
}

impl From<Option<GatherOptions>> for Gather {
    /// `Some(g)` is [`Gather::With`], `None` is [`Gather::Off`].
    fn from(g: Option<GatherOptions>) -> Gather {
        g.map_or(Gather::Off, Gather::With)
    }
}

impl BakeConfig {
    /// The bake of `scene` into the EXR `exr` with every default of `radiosity bake`: the
    /// method chosen by the patch count; for the full matrix the `auto` estimator at
    /// [`DEFAULT_SAMPLES`] samples per pair and [`BAKE_QUADRATURE`], for the hierarchy
    /// [`HierarchySettings::default`]; seed 0, patches of [`DEFAULT_PATCH_FRACTION`] of the
    /// bounds, [`SolveSettings::default`], the default limits and camera, 16 samples per pixel
    /// with smooth shading, no other output.
    pub fn new(scene: impl Into<PathBuf>, exr: impl Into<PathBuf>) -> BakeConfig {
        BakeConfig {
            scene: scene.into(),
            patch_size: PatchSize::default(),
            limits: PassLimits::default(),
            method: None,
            estimator: EstimatorSettings {
                quadrature: BAKE_QUADRATURE,
                ..EstimatorSettings::new(DEFAULT_SAMPLES, 0)
            },
            hierarchy: HierarchySettings::default(),
            reciprocity: Reciprocity::default(),
            solve: SolveSettings::default(),
            layers: Layers::default(),
            camera: CameraChoice::default(),
            render: RenderOptions {
                shading: Shading::Smooth,
                ..RenderOptions::default()
            },
            gather: Gather::default(),
            outputs: OutputPaths {
                exr: exr.into(),
                ..OutputPaths::default()
            },
        }
    }

    /// The same bake with `seed` for the estimators, the hemicube's orientation and the
    /// render.
    #[must_use]
    pub fn with_seed(mut self, seed: u64) -> BakeConfig {
        self.estimator.seed = seed;
        self.estimator.hemicube.seed = seed;
        self.render.seed = seed;
        self
    }

    /// The full matrix's estimator: the one asked for, else the default the automatic
    /// choice uses.
    pub fn estimator_method(&self) -> Method {
        match self.method {
            Some(BakeMethod::Matrix(m)) => m,
            _ => Method::default(),
        }
    }
}

/// A setting that cannot give a meaningful bake, found before any work. The messages name
/// the setting; the command line names its flag instead.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum SettingError {
    #[error("the relative tolerance must be a positive finite fraction (such as 1e-7), got {0}")]
    Tolerance(f64),
    #[error("a relative tolerance of {0} would stop before the first bounce is converged: it is a fraction of the largest emitted radiosity, use a value below 1 (such as 1e-7)")]
    ToleranceNotBelowOne(f64),
    #[error("the absolute tolerance must be a non-negative finite radiosity (such as 0), got {0}")]
    AbsoluteTolerance(f64),
    #[error("the solver's iteration limit must be at least 1")]
    NoIterations,
    #[error("bounce layers up to bounce {bounces} would write {} image layers (at most {MAX_BOUNCE_LAYERS} bounces)", bounces + 2)]
    TooManyBounceLayers { bounces: usize },
    #[error("the image {dimension} must be in 1..={MAX_SIZE}, got {value}")]
    ImageSize {
        dimension: ImageDimension,
        value: u32,
    },
    #[error("the vertical field of view must be between 0 and 180 degrees (exclusive), got {0}")]
    FieldOfView(f64),
    #[error("the camera's up direction must not be the zero vector")]
    ZeroUp,
    #[error("a camera's eye and target go together")]
    EyeWithoutTarget,
    #[error("the hierarchical bake makes no bounce layers")]
    HierarchyBounceLayers,
    #[error("the hierarchical bake cannot limit the bounces")]
    HierarchyBounceLimit,
    #[error("the direct gather takes the links' direct light out of the leaves, which residual passes replace: use the full gather, or no residual passes")]
    DirectGatherWithPasses,
    #[error("the leaf elements' results need the hierarchical method: {0} makes the full matrix, which has no leaf elements")]
    LeavesNeedHierarchy(Method),
    #[error("the leaf elements' results need the hierarchical method: the method chosen is the full matrix, which has no leaf elements")]
    LeavesNeedHierarchyChosen(MethodChoice),
}

/// Which side of the image a [`SettingError::ImageSize`] is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageDimension {
    Width,
    Height,
}

impl std::fmt::Display for ImageDimension {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ImageDimension::Width => "width",
            ImageDimension::Height => "height",
        })
    }
}

/// An output path that cannot be written, found before any work.
#[derive(Debug, thiserror::Error)]
pub enum OutputCheck {
    #[error("{}: output must end in .{}", path.display(), expected.join(" or ."))]
    Extension {
        path: PathBuf,
        expected: &'static [&'static str],
    },
    #[error("{}: the {table} must end in .json or .csv", path.display())]
    TableExtension { path: PathBuf, table: ResultTable },
    #[error("{}: {} is not a directory", path.display(), dir.display())]
    NotADirectory { path: PathBuf, dir: PathBuf },
    #[error("{}: directory {} does not exist", path.display(), dir.display())]
    NoDirectory { path: PathBuf, dir: PathBuf },
    #[error("{}: cannot write in {}: {source}", path.display(), dir.display())]
    CannotWrite {
        path: PathBuf,
        dir: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: is a directory", path.display())]
    IsDirectory { path: PathBuf },
}

/// Which per-patch results file an [`OutputCheck::TableExtension`] is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResultTable {
    /// Radiosity per patch ([`OutputPaths::patches`]).
    Patches,
    /// Radiosity per leaf element ([`OutputPaths::leaves`]).
    Leaves,
}

impl std::fmt::Display for ResultTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ResultTable::Patches => "per-patch results file",
            ResultTable::Leaves => "per-leaf results file",
        })
    }
}

/// Why a bake did not run or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// An output that cannot be written.
    #[error(transparent)]
    OutputPath(#[from] OutputCheck),
    #[error(transparent)]
    Invalid(#[from] SettingError),
    #[error(transparent)]
    Estimator(#[from] EstimatorError),
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    #[error(transparent)]
    TooLarge(#[from] PassTooLarge),
    #[error("building the Embree scene")]
    Embree(#[from] crate::raytrace::EmbreeError),
    #[error("building the Embree scene of the leaves")]
    EmbreeLeaves(#[source] crate::raytrace::EmbreeError),
    #[error("hierarchical radiosity")]
    Hierarchical(#[source] crate::hierarchical::HierarchicalError),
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

impl BakeConfig {
    /// Checks every setting and every output before any work, so a bad value writes nothing:
    /// what the method asked for cannot make, the outputs, then the settings and camera.
    ///
    /// # Errors
    /// The first setting, camera or output that cannot give a meaningful result.
    pub fn validate(&self) -> Result<(), BakeError> {
        self.check_method()?;
        self.outputs.check(&self.scene)?;
        self.validate_settings()
    }

    /// [`BakeConfig::validate`] without the method and the outputs: the settings and the
    /// camera, which touch no file.
    ///
    /// # Errors
    /// The first setting or camera setting that cannot give a meaningful result.
    pub fn validate_settings(&self) -> Result<(), BakeError> {
        self.solve.check()?;
        if self.method != Some(BakeMethod::Hierarchical) {
            let bounces = self.solve.bounces.unwrap_or(DEFAULT_BOUNCE_LAYERS);
            if self.layers.bounces && bounces > MAX_BOUNCE_LAYERS {
                return Err(SettingError::TooManyBounceLayers { bounces }.into());
            }
            crate::formfactor::check_settings(self.estimator_method(), &self.estimator)?;
        }
        self.camera.check()?;
        Ok(())
    }

    /// What only the other method makes: leaf results from the full matrix; bounce and
    /// error-bar layers, a bounce limit or the final gather from the hierarchy.
    fn check_method(&self) -> Result<(), SettingError> {
        match self.method {
            Some(BakeMethod::Matrix(m)) if self.outputs.leaves.is_some() => {
                Err(SettingError::LeavesNeedHierarchy(m))
            }
            Some(BakeMethod::Hierarchical) => self.check_hierarchy(),
            _ => Ok(()),
        }
    }

    fn check_hierarchy(&self) -> Result<(), SettingError> {
        if self.layers.bounces {
            return Err(SettingError::HierarchyBounceLayers);
        }
        if self.solve.bounces.is_some() {
            return Err(SettingError::HierarchyBounceLimit);
        }
        let direct_only = self
            .gather
            .for_method(BakeMethod::Hierarchical)
            .is_some_and(|g| g.bounce.is_none());
        if direct_only && self.hierarchy.residual.passes > 0 {
            return Err(SettingError::DirectGatherWithPasses);
        }
        Ok(())
    }

    /// The method's own check of [`BakeConfig::validate`] once the method is chosen for a configuration that named
    /// none.
    ///
    /// # Errors
    /// An output or setting the chosen method cannot make.
    pub fn check_choice(&self, choice: MethodChoice) -> Result<(), SettingError> {
        match choice.method() {
            BakeMethod::Matrix(_) if self.outputs.leaves.is_some() => {
                Err(SettingError::LeavesNeedHierarchyChosen(choice))
            }
            BakeMethod::Matrix(_) => Ok(()),
            BakeMethod::Hierarchical => self.check_hierarchy(),
        }
    }
}

impl SolveSettings {
    /// A relative tolerance in (0, 1), a finite non-negative absolute one, at least one
    /// iteration.
    ///
    /// # Errors
    /// The first setting out of range.
    pub fn check(&self) -> Result<(), SettingError> {
        let tol = self.tol;
        if !(tol.is_finite() && tol > 0.0) {
            return Err(SettingError::Tolerance(tol));
        }
        if tol >= 1.0 {
            return Err(SettingError::ToleranceNotBelowOne(tol));
        }
        let abs = self.abs_tol;
        if !(abs.is_finite() && abs >= 0.0) {
            return Err(SettingError::AbsoluteTolerance(abs));
        }
        if self.max_iters == 0 {
            return Err(SettingError::NoIterations);
        }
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
fn check_writable(path: &Path) -> Result<(), OutputCheck> {
    // A device or FIFO is written in place: its directory (`/dev`) takes no new file.
    if crate::output::is_special(path) {
        return Ok(());
    }
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let (path, dir) = (path.to_path_buf(), dir.to_path_buf());
    if dir.exists() && !dir.is_dir() {
        return Err(OutputCheck::NotADirectory { path, dir });
    }
    if !dir.is_dir() {
        return Err(OutputCheck::NoDirectory { path, dir });
    }
    let probe = dir.join(format!(".radiosity-write-test-{}", std::process::id()));
    match std::fs::File::create_new(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
        }
        Err(source) => return Err(OutputCheck::CannotWrite { path, dir, source }),
    }
    if path.is_dir() {
        return Err(OutputCheck::IsDirectory { path });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_gather_is_the_full_one_for_the_hierarchy_and_none_for_the_matrix() {
        let config = BakeConfig::new("s.obj", "o.exr");
        let full = GatherOptions::full();
        assert_eq!(full.bounce, Some(16));
        assert_eq!(
            config.gather.for_method(BakeMethod::Hierarchical),
            Some(full)
        );
        let matrix = BakeMethod::Matrix(Method::Auto);
        assert_eq!(config.gather.for_method(matrix), None);
        assert_eq!(Gather::Off.for_method(BakeMethod::Hierarchical), None);
        let direct = GatherOptions::default();
        assert_eq!(Gather::With(direct).for_method(matrix), Some(direct));
        assert_eq!(config.hierarchy.residual.passes, 2);
        assert_eq!(config.hierarchy.epsilon, 0.2);
    }

    #[test]
    fn the_direct_gather_with_the_default_passes_is_refused_and_without_them_is_not() {
        let mut config = BakeConfig::new("s.obj", "o.exr");
        config.method = Some(BakeMethod::Hierarchical);
        config.gather = Gather::With(GatherOptions::default());
        assert!(matches!(
            config.check_hierarchy(),
            Err(SettingError::DirectGatherWithPasses)
        ));
        config.hierarchy.residual.passes = 0;
        assert!(config.check_hierarchy().is_ok());
    }
}
