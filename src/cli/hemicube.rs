//! Hemicube settings from the command line, and the hemicube pass behind a progress bar.

use anyhow::{Context, Result};

use radiosity::formfactor::hemicube::Weighting;
use radiosity::formfactor::{compute_hemicube, FormFactorMatrix, FormFactorStats, HemicubeOptions};
use radiosity::scene::Scene;

use super::args::{HemicubeArgs, HemicubeWeightsArg};
use super::progress;

/// The validated hemicube options of `args` (call before any work, so a bad value writes
/// nothing).
pub fn options(args: &HemicubeArgs, seed: u64) -> Result<HemicubeOptions> {
    let o = HemicubeOptions {
        resolution: args.resolution,
        samples: args.hemicube_samples,
        weighting: match args.hemicube_weights {
            HemicubeWeightsArg::Delta => Weighting::Delta,
            HemicubeWeightsArg::Uniform => Weighting::Uniform,
        },
        rotate: args.hemicube_rotate,
        seed,
    };
    o.validate().context("invalid hemicube settings")?;
    Ok(o)
}

/// Runs the hemicube pass over `scene` with a progress bar.
pub fn matrix(
    scene: &Scene,
    o: &HemicubeOptions,
    quiet: bool,
) -> Result<(FormFactorMatrix, FormFactorStats)> {
    let bar = progress::bar("hemicubes", scene.patches.len() as u64, quiet);
    let out = compute_hemicube(scene, o, &|| bar.inc(1))?;
    bar.finish_and_clear();
    Ok(out)
}

/// One line describing the settings (see [`HemicubeOptions::describe`]).
pub fn describe(o: &HemicubeOptions) -> String {
    o.describe()
}
