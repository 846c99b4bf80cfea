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
    #[error("{path}: parse error: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}:{line}: cannot read material library {library}: {source}")]
    Library {
        path: PathBuf,
        line: usize,
        library: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "{path}: is {format}, which is not a scene format this program reads; supported: {supported}"
    )]
    UnsupportedFormat {
        path: PathBuf,
        format: String,
        supported: &'static str,
    },
    #[error(
        "{path}: in the {channel} channel every surface reflects everything (Kd = 1) and the faces close up, so no light is absorbed or escapes and the radiosity equation has no solution; lower Kd below 1 on one of: {}",
        surfaces.join(", ")
    )]
    Lossless {
        path: PathBuf,
        channel: &'static str,
        surfaces: Vec<String>,
    },
    #[error("{path}:{line}: material '{material}': {message}")]
    Material {
        path: PathBuf,
        /// The material's `newmtl` line.
        line: usize,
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
    #[error("{path}: not a valid glTF 2.0 file: {message}")]
    Gltf { path: PathBuf, message: String },
    #[error("{path}: {what}: {message}")]
    GltfData {
        path: PathBuf,
        /// The buffer, mesh, primitive or accessor at fault, as glTF names or numbers it.
        what: String,
        message: String,
    },
    #[error("{path}: mesh {mesh} primitive {primitive}: mode {mode} is not triangles, a triangle strip or a fan (points and lines have no area)")]
    PrimitiveMode {
        path: PathBuf,
        mesh: String,
        primitive: usize,
        mode: String,
    },
    #[error("{path}: patch size must be a positive finite length, got {value}")]
    PatchSize { path: PathBuf, value: f32 },
    #[error(
        "{path}: splitting faces to patch size {size} would make more than {limit} patches: use a larger patch size"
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
    /// A `usemtl` names a material no library defines; its faces got grey ρ = 0.5.
    UnknownMaterial {
        material: String,
        /// The OBJ line of the first `usemtl` naming it.
        line: usize,
        object: String,
        faces: usize,
        /// The libraries that were read.
        libraries: Vec<String>,
    },
    /// A material library (an `mtllib` at `line`) defines no material.
    EmptyLibrary { library: String, line: usize },
    /// A face with the same corners in the same cycle as an earlier one was dropped (a
    /// receiver would count both copies).
    DuplicateFace {
        object: String,
        line: usize,
        first_object: String,
        first_line: usize,
    },
    /// A self-intersecting quadrilateral (bow-tie) was split at its crossing into two triangles.
    SelfIntersecting { object: String, face: usize },
    /// A texture (MTL `map_Kd`, glTF `baseColorTexture`) could not be read or decoded: the
    /// material's faces use its colour factor (`Kd`, `baseColorFactor`) alone.
    MissingTexture {
        material: String,
        texture: String,
        reason: String,
    },
    /// Faces of a textured material without texture coordinates: their ρ is the factor alone.
    NoTexCoords {
        material: String,
        object: String,
        faces: usize,
    },
    /// Coplanar faces cover the same area: `pairs` pairs, `area` in total.
    Overlapping {
        /// True if the faces face the same way (a receiver counts both), false if back to back
        /// (the two sides of a thin surface, which is correct).
        same_side: bool,
        pairs: usize,
        area: f64,
        /// One of the pairs: (object, OBJ line) of each face.
        example: [(String, usize); 2],
    },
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
            Warning::UnknownMaterial {
                material,
                line,
                object,
                faces,
                libraries,
            } => {
                let libs = if libraries.is_empty() {
                    "no mtllib was read".to_string()
                } else {
                    format!("libraries read: {}", libraries.join(", "))
                };
                write!(
                    f,
                    "line {line}: usemtl '{material}' is defined in no material library ({libs}): object '{object}', {faces} face(s) grey ρ = 0.5, no emission"
                )
            }
            Warning::EmptyLibrary { library, line } => write!(
                f,
                "line {line}: material library {library} defines no material (no newmtl line)"
            ),
            Warning::DuplicateFace {
                object,
                line,
                first_object,
                first_line,
            } => write!(
                f,
                "object '{object}' line {line}: the same face as line {first_line} (object '{first_object}'), dropped"
            ),
            Warning::SelfIntersecting { object, face } => write!(
                f,
                "object '{object}' face {face}: self-intersecting (bow-tie), split at the crossing into two triangles"
            ),
            Warning::MissingTexture {
                material,
                texture,
                reason,
            } => write!(
                f,
                "material '{material}': texture {texture} not used ({reason}): its faces take the colour factor alone"
            ),
            Warning::NoTexCoords {
                material,
                object,
                faces,
            } => write!(
                f,
                "object '{object}': {faces} face(s) of textured material '{material}' have no texture coordinates: they take the colour factor alone"
            ),
            Warning::Overlapping {
                same_side,
                pairs,
                area,
                example,
            } => {
                let [(o1, l1), (o2, l2)] = example;
                if *same_side {
                    write!(f, "{pairs} pair(s) of coplanar faces facing the same way overlap, {area:e} units² in all (e.g. object '{o1}' line {l1} and object '{o2}' line {l2}): light reaching them is counted twice; remove one of each pair")
                } else {
                    write!(f, "{pairs} pair(s) of coplanar faces lie back to back, {area:e} units² in all (e.g. object '{o1}' line {l1} and object '{o2}' line {l2}): kept, as the two sides of a thin surface")
                }
            }
        }
    }
}
