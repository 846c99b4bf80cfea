//! `radiosity bake SCENE --out OUT.exr` through the library: the same EXR, in three lines.
//!
//! `cargo run --release --example bake -- scenes/cornell-box.obj cornell.exr`

use std::path::Path;

use radiosity::bake::{bake, write_outputs, BakeConfig, BakeError};

/// Bakes `scene` into the EXR `out` with every default of `radiosity bake`: the method chosen
/// by the patch count, the default estimator, solver, camera and render.
pub fn bake_scene(scene: &Path, out: &Path) -> Result<(), BakeError> {
    let config = BakeConfig::new(scene, out);
    let baked = bake(&config, &())?;
    write_outputs(&config.outputs, &baked.files(&config))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scene, out] = args.as_slice() else {
        return Err("usage: bake SCENE OUT.exr".into());
    };
    bake_scene(Path::new(scene), Path::new(out))?;
    Ok(())
}
