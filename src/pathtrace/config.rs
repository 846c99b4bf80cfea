//! What a path trace needs, with its defaults, validated once before any work.

use std::path::PathBuf;

use crate::bake::{BakeError, CameraChoice, OutputPaths};
use crate::output::OutputError;
use crate::raytrace::EmbreeError;
use crate::scene::SceneError;

/// Samples per pixel unless told: enough for at most 0.5 % relative standard error in every
/// 32 × 32 block of the shipped Cornell box at 256 × 256, the two blocks cut by the light's
/// edge included (at 2048 they were at 0.51 %, every other block under 0.27 %;
/// docs/pathtrace.md).
pub const DEFAULT_SPP: u32 = 2304;

/// Most samples per pixel.
pub const MAX_SPP: u32 = 1 << 24;

/// How one image is path traced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TraceOptions {
    /// Samples per pixel, at least 2 (the standard error needs two).
    pub spp: u32,
    /// Seed of every random stream.
    pub seed: u64,
    /// Most bounces of a path (0: emitters only, 1: direct light); `None`: unbounded, paths
    /// end by Russian roulette.
    pub max_depth: Option<u32>,
}

impl Default for TraceOptions {
    fn default() -> Self {
        TraceOptions {
            spp: DEFAULT_SPP,
            seed: 0,
            max_depth: None,
        }
    }
}

impl TraceOptions {
    /// `spp` in `2..=MAX_SPP`.
    ///
    /// # Errors
    /// [`PathTraceError::Spp`]: a sample count out of range.
    pub fn check(&self) -> Result<(), PathTraceError> {
        if !(2..=MAX_SPP).contains(&self.spp) {
            return Err(PathTraceError::Spp(self.spp));
        }
        Ok(())
    }
}

/// Everything `radiosity pathtrace` needs.
#[derive(Clone, Debug, PartialEq)]
pub struct PathTraceConfig {
    /// The OBJ (or View3D) scene, loaded with whole faces.
    pub scene: PathBuf,
    /// The camera, chosen exactly as a bake chooses it (so the pixels line up).
    pub camera: CameraChoice,
    pub trace: TraceOptions,
    /// The OpenEXR reference (always written).
    pub out: PathBuf,
    /// A tone-mapped sRGB PNG of the radiance.
    pub preview: Option<PathBuf>,
}

impl PathTraceConfig {
    /// The defaults for `scene` written to `out`: the scene's camera, [`DEFAULT_SPP`],
    /// seed 0, unbounded depth, no preview.
    pub fn new(scene: impl Into<PathBuf>, out: impl Into<PathBuf>) -> PathTraceConfig {
        PathTraceConfig {
            scene: scene.into(),
            camera: CameraChoice::default(),
            trace: TraceOptions::default(),
            out: out.into(),
            preview: None,
        }
    }

    /// The outputs in the form the bake's checks take.
    pub fn output_paths(&self) -> OutputPaths {
        OutputPaths {
            exr: self.out.clone(),
            preview: self.preview.clone(),
            ..OutputPaths::default()
        }
    }

    /// Settings, camera settings and outputs (extensions, directories, no input overwritten),
    /// before any work.
    ///
    /// # Errors
    /// The first that cannot give a result.
    pub fn validate(&self) -> Result<(), PathTraceError> {
        self.output_paths().check(&self.scene)?;
        self.trace.check()?;
        self.camera.check()?;
        Ok(())
    }
}

impl Default for PathTraceConfig {
    fn default() -> Self {
        PathTraceConfig::new("scene.obj", "reference.exr")
    }
}

/// Why a path trace did not run or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum PathTraceError {
    #[error("the samples per pixel must be in 2..={MAX_SPP} (the standard error needs two samples), got {0}")]
    Spp(u32),
    /// A camera or output check shared with the bake.
    #[error(transparent)]
    Check(#[from] BakeError),
    /// A camera setting the bake would refuse too.
    #[error(transparent)]
    Camera(#[from] crate::bake::SettingError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("building the Embree scene: {0}")]
    Embree(#[from] EmbreeError),
    #[error("{} has no emitting face (no Ke > 0): the image would be black", .0.display())]
    NoEmitters(PathBuf),
    #[error("writing {}: {source}", path.display())]
    Write { path: PathBuf, source: OutputError },
    #[error(transparent)]
    Output(#[from] OutputError),
}
