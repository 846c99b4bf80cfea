//! What can go wrong reading a scene (errors) and what the loader fixed or skipped (warnings).

use std::fmt;
use std::path::PathBuf;

/// A scene that cannot be used. Every variant names the file, and where it can, the line,
/// object or material at fault.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("cannot read {path}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}:{line}: {message}")]
    Syntax {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{path}: OBJ/MTL parse error: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: material '{material}': {message}")]
    Material {
        path: PathBuf,
        material: String,
        message: String,
    },
    #[error("{path}: the scene has no faces with nonzero area")]
    Empty { path: PathBuf },
    #[error(
        "{path}: the scene is {extent:e} units across (bounding-box diagonal), outside [{min:e}, {max:e}]: single-precision geometry cannot resolve it; rescale the scene"
    )]
    Extent {
        path: PathBuf,
        extent: f64,
        min: f64,
        max: f64,
    },
    #[error("{path}: patch size must be a positive finite length, got {value}")]
    PatchSize { path: PathBuf, value: f32 },
    #[error(
        "{path}: splitting faces to patch size {size} would make more than {limit} patches: use a larger --patch-size"
    )]
    TooManyPatches {
        path: PathBuf,
        size: f32,
        limit: u64,
    },
}

/// Something the loader fixed or skipped; counted and listed in the run summary.
#[derive(Clone, Debug, PartialEq)]
pub enum Warning {
    /// A face of (numerically) zero area was skipped.
    ZeroAreaFace { object: String, face: usize },
    /// Faces without a material got grey ρ = 0.5 and no emission.
    NoMaterial { object: String, faces: usize },
    /// A material without `Kd` got grey ρ = 0.5.
    NoDiffuse { material: String },
    /// A polygon whose corners are not coplanar was split into triangles.
    NonPlanar { object: String, face: usize },
    /// A planar but non-convex polygon was split into triangles.
    NonConvex { object: String, face: usize },
    /// Nothing in the scene emits: every radiosity will be zero.
    NoEmitters,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::ZeroAreaFace { object, face } => {
                write!(f, "object '{object}' face {face}: zero area, skipped")
            }
            Warning::NoMaterial { object, faces } => write!(
                f,
                "object '{object}': {faces} face(s) without a material, using grey ρ = 0.5, no emission"
            ),
            Warning::NoDiffuse { material } => {
                write!(f, "material '{material}': no Kd, using grey ρ = 0.5")
            }
            Warning::NonPlanar { object, face } => {
                write!(f, "object '{object}' face {face}: not planar, split into triangles")
            }
            Warning::NonConvex { object, face } => {
                write!(f, "object '{object}' face {face}: not convex, split into triangles")
            }
            Warning::NoEmitters => write!(f, "no material emits (Ke): the scene will be black"),
        }
    }
}
