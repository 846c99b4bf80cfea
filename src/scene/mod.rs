//! Scenes: OBJ + MTL, glTF 2.0 or View3D `.vs3` input turned into patches, the unit of the
//! radiosity system.
//!
//! [`load`] recognises the file's format ([`mod@format`]: OBJ, glTF ([`mod@gltf`]) or View3D `.vs3`; others are
//! refused by name), reads it with every error naming its file and line, checks every material
//! and vertex, splits faces into [`Patch`]es (whole faces by default, smaller with
//! `patch_size`) and collects the warnings a user should see. A scene far from the origin is
//! moved to its centre before its corners become `f32` ([`Scene::origin`]). Everything
//! downstream (ray tracing, form factors, solve, rendering) reads the [`Scene`] only.

mod error;
pub mod format;
pub mod gltf;
mod obj;
mod obj_text;
mod overlap;
mod patch;
mod split;
mod subdivide;
pub mod texture;
pub mod vs3;

pub use error::{SceneError, Warning};
pub use gltf::GltfTree;
pub use obj::LoadOptions;

/// Smallest and largest bounding-box diagonal a scene may have (scene units).
pub const EXTENT_RANGE: (f64, f64) = (obj::MIN_EXTENT, obj::MAX_EXTENT);
pub use patch::{polygon_frame, Patch};
pub use subdivide::{patch_count, subdivide};

use std::path::Path;

use glam::{DVec3, Vec3};

/// Loads a scene: glTF 2.0 ([`mod@gltf`]), View3D's `.vs3` ([`vs3`]) or Wavefront OBJ; a file
/// recognisably in another format (STL, PLY, FBX, …, by extension or content) is refused
/// naming it ([`SceneError::UnsupportedFormat`]).
pub fn load(path: &Path, options: &LoadOptions) -> Result<Scene, SceneError> {
    if gltf::is_gltf(path) {
        return gltf::load(path, options);
    }
    format::check(path)?;
    if vs3::is_vs3(path) {
        vs3::load(path, options)
    } else {
        obj::load(path, options)
    }
}

/// Patches with the names of the objects they came from.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// Where the scene came from (a path, or a generator's name).
    pub name: String,
    /// Object names, indexed by [`Patch::object`].
    pub objects: Vec<String>,
    pub patches: Vec<Patch>,
    /// Things the loader fixed or skipped, for the run summary.
    pub warnings: Vec<Warning>,
    /// Where the scene's coordinates have their zero in the input's coordinates: patch corners
    /// are `input − origin`. Zero unless the input lies far from its own origin (farther than it
    /// is across), where it is the input's bounding-box centre, subtracted in `f64` before the
    /// corners were rounded to `f32`. Outputs that give positions add it back.
    pub origin: DVec3,
    /// The glTF node tree the scene was read from (`None` for other formats), so that the
    /// baked glTF keeps the input's names, hierarchy and materials.
    pub gltf: Option<std::sync::Arc<GltfTree>>,
    /// Some face's reflectance is a texture's mean over each of its patches, so the scene
    /// split at another patch size must be read again (see [`Scene::split`]).
    pub textured: bool,
}

impl Scene {
    /// A scene from ready-made patches (ids are reassigned to their index).
    pub fn from_patches(name: &str, objects: Vec<String>, mut patches: Vec<Patch>) -> Scene {
        for (k, p) in patches.iter_mut().enumerate() {
            p.id = k as u32;
        }
        Scene {
            name: name.to_string(),
            objects,
            patches,
            warnings: Vec::new(),
            origin: DVec3::ZERO,
            gltf: None,
            textured: false,
        }
    }

    /// A point in scene coordinates given in the input's (`p − origin`).
    pub fn to_scene(&self, p: DVec3) -> Vec3 {
        (p - self.origin).as_vec3()
    }

    /// A point in the input's coordinates given in the scene's (`p + origin`).
    pub fn to_input(&self, p: Vec3) -> DVec3 {
        p.as_dvec3() + self.origin
    }

    /// Axis-aligned bounds `(min, max)` of all patch corners.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for v in self.patches.iter().flat_map(|p| &p.vertices) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        (lo, hi)
    }

    /// Length of the bounding box diagonal: the scene's length scale.
    pub fn scale(&self) -> f32 {
        let (lo, hi) = self.bounds();
        if lo.x.is_finite() {
            (hi - lo).length()
        } else {
            0.0
        }
    }

    /// Name of the object patch `p` belongs to.
    pub fn object_name(&self, p: &Patch) -> &str {
        self.objects
            .get(p.object as usize)
            .map_or("", String::as_str)
    }

    /// Patch areas, in patch order.
    pub fn areas(&self) -> Vec<f64> {
        self.patches.iter().map(|p| p.area).collect()
    }

    /// Reflectance ρ of every patch per RGB channel, in f64 (the solvers' precision).
    pub fn reflectances(&self) -> Vec<[f64; 3]> {
        self.patches
            .iter()
            .map(|p| p.reflectance.map(f64::from))
            .collect()
    }

    /// Emitted radiosity `E = π L_e` of every patch per RGB channel.
    pub fn emitted_radiosity(&self) -> Vec<[f64; 3]> {
        let pi = std::f64::consts::PI;
        self.patches
            .iter()
            .map(|p| p.emission.map(|l| pi * f64::from(l)))
            .collect()
    }

    /// True if any patch emits.
    pub fn has_emitters(&self) -> bool {
        self.patches.iter().any(Patch::is_emitter)
    }
}
