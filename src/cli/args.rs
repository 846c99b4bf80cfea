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
    /// Form factors, solve and render: write the lit scene as HDR OpenEXR.
    Bake(Box<BakeArgs>),
    /// Throughput of the form factor pass next to raw Embree on the same rays.
    Bench(BenchArgs),
    /// Write a deterministic test scene of about N patches (OBJ + MTL).
    Generate(GenerateArgs),
    /// Hemicube against Monte Carlo on the same patches: per-entry, row-sum and radiosity
    /// errors as CSV, JSON and an error image.
    Compare(Box<CompareArgs>),
    /// Run the accuracy stress suite against closed forms and print the table.
    Stress(StressArgs),
    /// Print the version and which Embree library the build linked.
    Version,
    /// Error against run time of every method and solver: runs.csv, report.md and plots.
    Report(ReportArgs),
    /// An unbiased path-traced reference with a standard error per pixel (HDR OpenEXR).
    Pathtrace(Box<super::pathtrace::PathtraceArgs>),
    /// A bake's EXR against a path-traced reference, judged by the reference's error bars.
    Verify(super::verify::VerifyArgs),
}

/// Scene input shared by the commands that read a scene.
#[derive(Args, Clone)]
pub struct SceneArgs {
    /// Wavefront OBJ scene (materials from the MTL files it names), or View3D `.vs3`.
    pub scene: PathBuf,
    /// Split faces until no patch edge is longer than this (scene units).
    #[arg(long, value_name = "L", allow_negative_numbers = true)]
    pub patch_size: Option<f32>,
    /// Refuse a form factor pass over more patches than this (its time and memory grow as
    /// the square of the patch count).
    #[arg(long, value_name = "N", default_value_t = 100_000)]
    pub max_patches: u64,
    /// Refuse a form factor pass whose matrix may need more memory than this (e.g. 8G;
    /// default: half the physical memory); with `bake --method hierarchical`, refuse a run
    /// whose estimate exceeds it and stop refinement before links and elements take more
    /// (default: all of it).
    #[arg(long, value_name = "BYTES", value_parser = radiosity::bake::limits::parse_bytes)]
    pub max_memory: Option<u64>,
}

/// How form factors are estimated.
#[derive(Args, Clone)]
pub struct EstimatorArgs {
    /// Form factor method: area, solid-angle, projected, analytic, auto, hemicube or
    /// exact-visibility.
    #[arg(long, default_value_t = Method::default())]
    pub method: Method,
    /// Point pairs per patch pair.
    #[arg(long, value_name = "N", default_value_t = radiosity::formfactor::DEFAULT_SAMPLES,
          value_parser = clap::value_parser!(u32).range(1..=1 << 20))]
    pub samples: u32,
    /// Seed of every random stream.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub accuracy: super::accuracy::AccuracyArgs,
}

#[derive(Args)]
pub struct FormFactorArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub estimator: EstimatorArgs,
    #[command(flatten)]
    pub hemicube: HemicubeArgs,
    #[command(flatten)]
    pub view3d: super::view3d::View3dArgs,
    /// Write patches and nonzero form factors as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// A vector argument written `x,y,z`.
#[derive(Clone, Copy, Debug)]
pub struct Vec3Arg(pub glam::Vec3);

impl std::str::FromStr for Vec3Arg {
    type Err = String;
    fn from_str(s: &str) -> Result<Vec3Arg, String> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let nums: Result<Vec<f32>, _> = parts.iter().map(|p| p.parse::<f32>()).collect();
        match nums {
            Ok(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => {
                Ok(Vec3Arg(glam::Vec3::new(v[0], v[1], v[2])))
            }
            _ => Err(format!("expected three finite numbers x,y,z, got '{s}'")),
        }
    }
}

/// `--start`: `e` (emission), `zero`, or a constant such as `0.5`.
#[derive(Clone, Copy, Debug)]
pub struct StartArg(pub radiosity::solve::Start);

impl std::str::FromStr for StartArg {
    type Err = String;
    fn from_str(s: &str) -> Result<StartArg, String> {
        use radiosity::solve::Start;
        match s {
            "e" | "emission" => Ok(StartArg(Start::Emission)),
            "zero" | "0" => Ok(StartArg(Start::Zero)),
            other => match other.parse::<f64>() {
                Ok(c) if c.is_finite() => Ok(StartArg(Start::Constant(c))),
                _ => Err(format!("expected e, zero or a number, got '{other}'")),
            },
        }
    }
}

/// Extra EXR layers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Layer {
    /// `direct`, `bounce1` … `bounceK`, `rest`: they add up to the full image.
    Bounces,
    /// The patch id per pixel (`patch.id`, u32).
    Patch,
    /// Propagated standard error of the radiance.
    Stderr,
}

/// `--shading`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ShadingArg {
    Flat,
    Smooth,
}

impl From<ShadingArg> for radiosity::render::Shading {
    fn from(s: ShadingArg) -> Self {
        match s {
            ShadingArg::Flat => radiosity::render::Shading::Flat,
            ShadingArg::Smooth => radiosity::render::Shading::Smooth,
        }
    }
}

/// `--gather`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum GatherArg {
    /// The method's own: `full` for the hierarchy, `none` for the full matrix.
    Auto,
    None,
    Direct,
    Full,
}

/// Camera and image size.
#[derive(Args, Clone)]
pub struct CameraArgs {
    /// Camera position x,y,z (with --target; default: the scene's camera file, else a view
    /// framing the scene).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub eye: Option<Vec3Arg>,
    /// Point the camera looks at.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub target: Option<Vec3Arg>,
    /// Up direction (default 0,1,0).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub up: Option<Vec3Arg>,
    /// Vertical field of view in degrees (default 40, or the camera file's).
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub fov: Option<f64>,
    /// Image width in pixels (default 512, or the camera file's).
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub width: Option<u32>,
    /// Image height in pixels.
    #[arg(long, value_name = "H", allow_negative_numbers = true)]
    pub height: Option<u32>,
}

#[derive(Args)]
pub struct BakeArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Form factor method.
    #[command(flatten)]
    pub estimator: BakeEstimatorArgs,
    #[command(flatten)]
    pub hemicube: HemicubeArgs,
    /// Output OpenEXR file.
    #[arg(long, value_name = "FILE.exr")]
    pub out: PathBuf,
    /// Solver [default: gauss-seidel; under mpirun jacobi, and only jacobi or cg].
    #[arg(long)]
    pub solver: Option<radiosity::solve::SolverKind>,
    /// Relative tolerance: stop when the true residual ‖e − (I − RF) b‖∞ is at most this
    /// fraction of the largest emitted radiosity (per channel), or --abs-tol if larger.
    #[arg(
        long,
        value_name = "T",
        default_value_t = 1e-7,
        allow_negative_numbers = true
    )]
    pub tol: f64,
    /// Absolute tolerance on the true residual, in radiosity units (W m⁻²).
    #[arg(
        long,
        value_name = "T",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub abs_tol: f64,
    /// Iteration limit (reaching it is an error that says how far the solve got).
    #[arg(long, value_name = "N", default_value_t = 10_000)]
    pub max_iters: usize,
    /// First iterate: e (emission), zero, or a constant such as 0.5.
    #[arg(
        long,
        value_name = "START",
        default_value = "e",
        allow_negative_numbers = true
    )]
    pub start: StartArg,
    /// Limit the light to K bounces (the first K+1 terms of the power series).
    #[arg(long, value_name = "K")]
    pub bounces: Option<usize>,
    /// Extra EXR layers (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub layers: Vec<Layer>,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Samples per pixel (stratified).
    #[arg(long, value_name = "N", default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub spp: u32,
    /// Flat (one value per patch) or smooth (interpolated across shared vertices).
    #[arg(long, default_value = "smooth")]
    pub shading: ShadingArg,
    /// Final gather: `direct` computes each emitter's direct light at every shading point
    /// (exact form factor, shadow rays), the solution giving only the indirect light; `full`
    /// also gathers the indirect light there, one bounce of the solution by cosine rays;
    /// `auto`: `full` for the hierarchy, `none` for the full matrix.
    #[arg(long, default_value = "auto")]
    pub gather: GatherArg,
    /// --gather direct|full: shadow rays per emitter and camera sample.
    #[arg(long, value_name = "N", default_value_t = 4, value_parser = clap::value_parser!(u32).range(2..=1024))]
    pub gather_rays: u32,
    /// --gather full: cosine rays per camera sample that gather the solution's light.
    #[arg(long, value_name = "N", default_value_t = 16, value_parser = clap::value_parser!(u32).range(2..=4096))]
    pub gather_bounce_rays: u32,
    /// Also write a tone-mapped sRGB PNG.
    #[arg(long, value_name = "FILE.png")]
    pub preview: Option<PathBuf>,
    /// Write per-patch radiosity as JSON or CSV (by extension).
    #[arg(long, value_name = "FILE")]
    pub patches_out: Option<PathBuf>,
    /// Write the baked mesh as glTF 2.0: `.glb` (binary) or `.gltf` (JSON, buffer embedded).
    #[arg(long, value_name = "FILE.glb")]
    pub gltf: Option<PathBuf>,
    /// --method hierarchical: also write per-leaf-element radiosity as JSON or CSV.
    #[arg(long, value_name = "FILE")]
    pub leaves_out: Option<PathBuf>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// `bake --method`: a form factor method for the full matrix, or `hierarchical`.
pub use radiosity::bake::BakeMethod;

/// Form factor settings of `bake`, whose defaults favour a quick image over tight error bars.
#[derive(Args, Clone)]
pub struct BakeEstimatorArgs {
    /// Form factor method for the full matrix (area, solid-angle, projected, analytic, auto,
    /// hemicube), or hierarchical: links refined to --epsilon, no full matrix (default: auto
    /// up to 1,000 patches, hierarchical with the full gather and two residual passes above).
    #[arg(long)]
    pub method: Option<BakeMethod>,
    /// --method hierarchical: refine every link whose transported radiosity may be off by
    /// more than E times its receiver's radiosity (at least a tenth of the scene's mean).
    #[arg(
        long,
        value_name = "E",
        default_value_t = radiosity::bake::DEFAULT_EPSILON,
        allow_negative_numbers = true
    )]
    pub epsilon: f64,
    /// --method hierarchical: do not split elements whose longest edge is at most L (scene
    /// units; default: 1/64 of the longest side of the scene's bounding box).
    #[arg(long, value_name = "L", allow_negative_numbers = true)]
    pub min_element: Option<f32>,
    /// --method hierarchical: correct the leaves' radiosity N times by a residual pass (one
    /// bounce of accurate transport at points on every leaf, its residual carried through
    /// the links); 0 keeps the hierarchy's radiosity [default: 2, or 0 with --gather direct].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(0..=16))]
    pub residual_passes: Option<u32>,
    /// Samples per patch pair (32: with auto most pairs are exact and the rest use
    /// projected sampling, so the bake stays under a minute on 2 cores).
    #[arg(long, value_name = "N", default_value_t = 32, value_parser = clap::value_parser!(u32).range(1..=1 << 20))]
    pub samples: u32,
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub accuracy: super::accuracy::AccuracyArgs,
}

pub use radiosity::bake::PatchSize;

/// `generate` scene kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum GenerateKind {
    /// Box buildings on a ground plane under an emitting sky panel.
    City,
    /// A closed room with boxes on the floor and a ceiling light.
    RoomClutter,
    /// A high-albedo hall with columns, arcades, benches and crates, lit by a few small lamps.
    Interior,
}

#[derive(Args)]
pub struct GenerateArgs {
    /// What to generate.
    pub kind: GenerateKind,
    /// About how many patches (faces are split to reach it).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=4_000_000))]
    pub patches: u64,
    /// Seed of the layout.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Output OBJ (the MTL is written beside it).
    #[arg(long, value_name = "FILE.obj")]
    pub out: PathBuf,
}

#[derive(Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Point pairs per patch pair.
    #[arg(long, value_name = "N", default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=1 << 20))]
    pub samples: u32,
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Estimator whose rays are timed: area, projected or auto.
    #[arg(long, value_name = "M", default_value = "area")]
    pub method: radiosity::formfactor::Method,
    /// Profile the hierarchical bake's refinement and solve instead (its phases in CPU
    /// time, its link evaluations by kind, its rays against raw Embree).
    #[arg(long)]
    pub hierarchical: bool,
    /// With `--hierarchical`: the refinement tolerance, as `bake --epsilon`.
    #[arg(long, value_name = "E", default_value_t = 0.3)]
    pub epsilon: f64,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// Hemicube settings (`--method hemicube` and `compare`).
#[derive(Args, Clone)]
pub struct HemicubeArgs {
    /// Hemicube resolution R: top face R×R pixels, side faces R×R/2 (even).
    #[arg(long, value_name = "R", default_value_t = 128)]
    pub resolution: u32,
    /// Hemicubes per patch (1: one at the centroid; more: stratified points over the patch).
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub hemicube_samples: u32,
    /// Pixel weights: delta form factors, or the radiosity note's unweighted count n/M.
    #[arg(long, value_name = "W", default_value = "delta")]
    pub hemicube_weights: HemicubeWeightsArg,
    /// Turn every hemicube about the normal by a random angle (breaks aliasing).
    #[arg(long)]
    pub hemicube_rotate: bool,
}

/// `--hemicube-weights`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum HemicubeWeightsArg {
    /// Delta form factors (correct).
    Delta,
    /// 1/M per pixel (the radiosity note's formula, kept to measure its error).
    Uniform,
}

#[derive(Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// The reference method (any but hemicube).
    #[arg(long, default_value = "auto")]
    pub method: Method,
    /// Monte Carlo point pairs per patch pair (the reference).
    #[arg(long, value_name = "N", default_value_t = radiosity::formfactor::DEFAULT_SAMPLES,
          value_parser = clap::value_parser!(u32).range(1..=1 << 20))]
    pub samples: u32,
    /// Seed of every random stream.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Hemicube resolution R (even); several (`32,64,128`) sweep R and plot each cause's
    /// error against it.
    #[arg(
        long,
        value_name = "R,...",
        value_delimiter = ',',
        default_value = "128"
    )]
    pub resolution: Vec<u32>,
    /// Hemicubes per patch (1: the centroid); in a sweep, each S > 1 is a second series
    /// beside S = 1.
    #[arg(long, value_name = "S,...", value_delimiter = ',', default_value = "1")]
    pub hemicube_samples: Vec<u32>,
    /// Pixel weights: delta form factors, or the radiosity note's unweighted count n/M.
    #[arg(long, value_name = "W", default_value = "delta")]
    pub hemicube_weights: HemicubeWeightsArg,
    /// Turn every hemicube about the normal by a random angle (breaks aliasing).
    #[arg(long)]
    pub hemicube_rotate: bool,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Samples per pixel of the error image.
    #[arg(long, value_name = "N", default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub spp: u32,
    /// Colour scale of the heat maps.
    #[arg(long, value_name = "SCALE", default_value = "log")]
    pub error_scale: ErrorScaleArg,
    /// Fixed colour bar range of radiosity-error.png, so runs can be compared (default: the
    /// range of the values).
    #[arg(long, value_name = "LO,HI")]
    pub error_range: Option<RangeArg>,
    /// Fixed colour bar range of formfactor-error.png (default: the range of the values).
    #[arg(long, value_name = "LO,HI")]
    pub row_error_range: Option<RangeArg>,
    /// radiosity-error.png shows the absolute error mean_c |dB| (W/m²), not the relative one.
    #[arg(long)]
    pub absolute_error: bool,
    /// Output directory (created if missing): entries.csv, summary.json,
    /// radiosity-error.exr, radiosity-error.png, formfactor-error.png.
    #[arg(long, value_name = "DIR", default_value = "compare-out")]
    pub out: PathBuf,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// `--error-scale`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ErrorScaleArg {
    Linear,
    Log,
}

/// A range argument written `lo,hi`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangeArg(pub f64, pub f64);

impl std::str::FromStr for RangeArg {
    type Err = String;
    fn from_str(s: &str) -> Result<RangeArg, String> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        match parts.as_slice() {
            [a, b] => {
                let num = |t: &str| {
                    t.parse::<f64>()
                        .map_err(|_| format!("`{t}` in `{s}` is not a number"))
                };
                Ok(RangeArg(num(a)?, num(b)?))
            }
            _ => Err(format!("expected LO,HI (two numbers), got `{s}`")),
        }
    }
}

#[derive(Args)]
pub struct StressArgs {
    /// Also write stress.csv and stress.md into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

// --- radiosity report ---
#[derive(Args)]
pub struct ReportArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Output directory (created if missing): runs.csv, solver-history.csv, report.md, plots.
    #[arg(long, value_name = "DIR", default_value = "report-out")]
    pub out: PathBuf,
    /// Seconds the whole sweep may spend on form factor passes (the reference is extra).
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = radiosity::tools::report::DEFAULT_BUDGET,
        allow_negative_numbers = true
    )]
    pub budget: f64,
    /// Seed of every random stream.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Samples per pair of the computed reference (auto), where no exact one is shipped.
    #[arg(long, value_name = "N", default_value_t = radiosity::tools::report::DEFAULT_REFERENCE_SAMPLES)]
    pub reference_samples: u32,
    #[command(flatten)]
    pub images: super::report::ImageArgs,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
}
