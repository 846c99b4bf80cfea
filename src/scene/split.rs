//! A loaded scene split into smaller patches, so that a caller who needs the whole faces
//! first (to size the patches by the scene's bounds, or to count them) reads the file once.

use std::path::Path;

use super::subdivide::{patch_count, subdivide};
use super::{Patch, Scene, SceneError};

/// Most patches a split may make (about 8·10¹² form factor pairs), whether at load or after:
/// a guard against a typo in a patch size.
pub(super) const MAX_PATCHES: u64 = 4_000_000;

impl Scene {
    /// This scene (loaded with whole faces from `path`) with every patch split until no edge
    /// is longer than `size`: the scene [`super::load`] gives for the same file with that
    /// patch size, patch for patch, without reading the file again (a textured scene is read
    /// again: each piece's reflectance is the texture's mean over that piece).
    ///
    /// # Errors
    /// A size that is not a positive finite length, or a split into more than 4,000,000
    /// patches (refused before any is made).
    pub fn split(&self, path: &Path, size: f32) -> Result<Scene, SceneError> {
        if !(size.is_finite() && size > 0.0) {
            return Err(SceneError::PatchSize {
                path: path.into(),
                value: size,
            });
        }
        let count = self
            .patches
            .iter()
            .try_fold(0u64, |sum, p| {
                sum.checked_add(patch_count(&p.vertices, size)?)
            })
            .filter(|&c| c <= MAX_PATCHES);
        if count.is_none() {
            return Err(SceneError::TooManyPatches {
                path: path.into(),
                size,
                limit: MAX_PATCHES,
            });
        }
        if self.textured {
            // A texture's mean over each piece needs the faces' texture coordinates, which
            // only the file has.
            return super::load(
                path,
                &super::LoadOptions {
                    patch_size: Some(size),
                },
            );
        }
        let mut patches = Vec::new();
        for whole in &self.patches {
            for piece in subdivide(&whole.vertices, size) {
                let id = patches.len() as u32;
                let (object, face) = (whole.object, whole.face);
                let (rho, emission) = (whole.reflectance, whole.emission);
                if let Some(p) = Patch::new(id, object, face, piece, rho, emission) {
                    patches.push(p);
                }
            }
        }
        Ok(Scene {
            name: self.name.clone(),
            objects: self.objects.clone(),
            patches,
            warnings: self.warnings.clone(),
            origin: self.origin,
            gltf: self.gltf.clone(),
            textured: false,
        })
    }
}
