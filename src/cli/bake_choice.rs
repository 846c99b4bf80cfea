//! `bake` without `--method`: counts the patches the full matrix would use and lets the
//! library choose between it and the hierarchy ([`radiosity::hierarchical::choose_bake_method`]),
//! printing the choice and why.

use anyhow::Result;

use radiosity::formfactor::Method;
use radiosity::hierarchical::{choose_bake_method, describe_choice, BakeChoice};
use radiosity::scene::{self, patch_count, LoadOptions};

use super::args::{BakeArgs, BakeMethod, Layer};

/// The method for a bake without `--method`, and the line that says why: the scene's input
/// faces are read once and split in count only (no patches are made) at the patch size the
/// full matrix would use.
pub fn choose(args: &BakeArgs) -> Result<(BakeMethod, String)> {
    let matrix = BakeMethod::Matrix(Method::default());
    if args.bounces.is_some() || args.layers.iter().any(|l| *l != Layer::Patch) {
        let why = format!("{matrix} (--bounces and --layers bounces|stderr need the full matrix)");
        return Ok((matrix, why));
    }
    let whole = scene::load(&args.scene.scene, &LoadOptions::default())?;
    let size = match args.scene.patch_size {
        Some(l) => l,
        None => {
            let (lo, hi) = whole.bounds();
            (hi - lo).max_element() / super::bake::DEFAULT_PATCH_FRACTION
        }
    };
    let patches = whole
        .patches
        .iter()
        .map(|p| patch_count(&p.vertices, size).unwrap_or(u64::MAX))
        .fold(0u64, u64::saturating_add);
    let choice = choose_bake_method(patches);
    let method = match choice {
        BakeChoice::Hierarchical => BakeMethod::Hierarchical,
        BakeChoice::Matrix => matrix,
    };
    Ok((method, describe_choice(choice, patches)))
}
