//! Writing a bake's files: the EXR and every output asked for, together or not at all.

use super::config::{BakeError, OutputPaths};
use crate::output::{
    auto_exposure, patches::write_patch_results, together, write_exr, write_gltf,
    write_preview_png, GltfInput, OutputError,
};
use crate::render::{Camera, Frame};
use crate::scene::Scene;

/// What a bake writes, whichever method made it.
pub struct BakeFiles<'a> {
    pub frame: &'a Frame,
    pub attributes: &'a [(String, String)],
    pub camera: &'a Camera,
    /// Per input patch: the scene's patches, their B and B's error bars (may be empty).
    pub per_face: (&'a Scene, &'a [[f64; 3]], &'a [[f64; 3]]),
    /// Hierarchical bakes: the leaf elements, their B and its error bars.
    pub leaves: Option<LeafTable<'a>>,
    /// The mesh whose B the glTF carries (patches, or the hierarchy's leaves).
    pub mesh: (&'a Scene, &'a [[f64; 3]]),
    /// The EXR gets the `patch.id` layer.
    pub patch_layer: bool,
    /// The glTF shares vertices where smooth shading does.
    pub smooth: bool,
}

/// The leaf elements of a hierarchical bake, their B and its error bars (may be empty).
pub struct LeafTable<'a> {
    pub leaves: &'a Scene,
    pub b: &'a [[f64; 3]],
    pub stderr: &'a [[f64; 3]],
}

/// Writes the EXR and every output in `paths`; they appear together or not at all.
///
/// # Errors
/// The first file that cannot be written, naming it; nothing is left behind.
pub fn write_outputs(paths: &OutputPaths, o: &BakeFiles) -> Result<(), BakeError> {
    let named = |path: &std::path::Path| {
        let path = path.to_path_buf();
        move |source: OutputError| BakeError::Write { path, source }
    };
    together(|| -> Result<(), BakeError> {
        write_exr(&paths.exr, o.frame, o.attributes, o.patch_layer).map_err(named(&paths.exr))?;
        if let Some(png) = &paths.preview {
            write_preview_png(png, o.frame, f32::NAN).map_err(named(png))?;
        }
        if let Some(path) = &paths.patches {
            let (scene, b, stderr) = o.per_face;
            write_patch_results(path, scene, b, stderr).map_err(named(path))?;
        }
        if let (Some(path), Some(t)) = (&paths.leaves, &o.leaves) {
            write_patch_results(path, t.leaves, t.b, t.stderr).map_err(named(path))?;
        }
        if let Some(path) = &paths.gltf {
            let (mesh, b) = o.mesh;
            let input = GltfInput {
                radiosity: b,
                smooth: o.smooth,
                exposure: auto_exposure(&o.frame.layers[0].1),
                attributes: o.attributes,
                camera: Some(o.camera),
            };
            write_gltf(path, mesh, &input).map_err(named(path))?;
        }
        Ok(())
    })
}
