//! `bake` without `--method`: counts the patches the full matrix would use and lets the
//! library choose between it and the hierarchy ([`radiosity::hierarchical::choose_bake_method`]),
//! printing the choice and why.

use anyhow::Result;

use radiosity::bake::PatchSize;
use radiosity::formfactor::Method;
use radiosity::hierarchical::{choose_bake_method, describe_choice, BakeChoice};
use radiosity::scene::{self, patch_count, LoadOptions};

use super::args::{BakeArgs, BakeMethod, Layer};

/// The method for a bake without `--method`: the scene's input faces are read once and split
/// in count only (no patches are made) at the patch size the full matrix would use.
pub fn choose(args: &BakeArgs) -> Result<BakeMethod> {
    let matrix = BakeMethod::Matrix(Method::default());
    if args.bounces.is_some() || args.layers.iter().any(|l| *l != Layer::Patch) {
        say!("method       {matrix} (--bounces and --layers bounces|stderr need the full matrix)");
        return Ok(matrix);
    }
    let whole = scene::load(&args.scene.scene, &LoadOptions::default())?;
    let size = args
        .scene
        .patch_size
        .map_or_else(PatchSize::default, PatchSize::Fixed)
        .resolve(&whole);
    let patches = whole
        .patches
        .iter()
        .map(|p| patch_count(&p.vertices, size).unwrap_or(u64::MAX))
        .fold(0u64, u64::saturating_add);
    let choice = choose_bake_method(patches);
    say!("method       {}", describe_choice(choice, patches));
    Ok(match choice {
        BakeChoice::Hierarchical => BakeMethod::Hierarchical,
        BakeChoice::Matrix => matrix,
    })
}
