//! Command-line arguments as clap parses them.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use radiosity::formfactor::Method;

#[derive(Parser)]
#[command(
    name = "radiosity",
    version,
    about = "Radiosity form factors by ray tracing, solved and rendered to HDR"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Compute the form factor matrix of a scene, with an error bar on every entry.
    Formfactors(FormFactorArgs),
    /// Print the version and which Embree library the build linked.
    Version,
}

/// Scene input shared by the commands that read a scene.
#[derive(Args, Clone)]
pub struct SceneArgs {
    /// Wavefront OBJ scene (materials from the MTL files it names).
    pub scene: PathBuf,
    /// Split faces until no patch edge is longer than this (scene units).
    #[arg(long, value_name = "L")]
    pub patch_size: Option<f32>,
}

/// How form factors are estimated.
#[derive(Args, Clone)]
pub struct EstimatorArgs {
    /// Form factor method.
    #[arg(long, default_value = "area")]
    pub method: Method,
    /// Point pairs per patch pair.
    #[arg(long, value_name = "N", default_value_t = radiosity::formfactor::DEFAULT_SAMPLES,
          value_parser = clap::value_parser!(u32).range(1..=1 << 20))]
    pub samples: u32,
    /// Seed of every random stream.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
}

#[derive(Args)]
pub struct FormFactorArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub estimator: EstimatorArgs,
    /// Write patches and nonzero form factors as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}
