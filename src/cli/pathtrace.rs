//! `radiosity pathtrace`: the flags made into a [`PathTraceConfig`], the library's path
//! tracer run, and its summary printed.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use radiosity::pathtrace::{self, describe_depth, PathTraceConfig, PathTraceError, TraceOptions};

use super::args::CameraArgs;

#[derive(Args)]
pub struct PathtraceArgs {
    /// Wavefront OBJ scene (materials from the MTL files it names), or View3D `.vs3`; loaded
    /// with whole faces.
    pub scene: PathBuf,
    /// Output OpenEXR file: radiance and a `stderr` layer (standard error of each pixel).
    #[arg(long, value_name = "FILE.exr")]
    pub out: PathBuf,
    /// Samples per pixel, each an independent path (at least 2).
    #[arg(long, value_name = "N", default_value_t = pathtrace::DEFAULT_SPP,
          value_parser = clap::value_parser!(u32).range(2..=i64::from(pathtrace::MAX_SPP)))]
    pub spp: u32,
    /// Seed of every random stream.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Most bounces of a path (0: emitters only, 1: direct light) [default: unbounded, paths
    /// end by Russian roulette].
    #[arg(long, value_name = "K")]
    pub max_depth: Option<u32>,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Also write a tone-mapped sRGB PNG.
    #[arg(long, value_name = "FILE.png")]
    pub preview: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// A path trace's error in the command line's words: a setting out of range is named by its
/// flag, as the bake names the camera and output settings it shares.
fn in_flags(e: PathTraceError) -> anyhow::Error {
    match e {
        PathTraceError::Spp(spp) => anyhow::anyhow!(
            "--spp must be in 2..={} (the standard error needs two samples), got {spp}",
            pathtrace::MAX_SPP
        ),
        PathTraceError::Check(e) => super::bake::in_flags(e),
        PathTraceError::Camera(s) => anyhow::anyhow!(super::bake::setting_in_flags(&s)),
        other => other.into(),
    }
}

pub fn run(args: &PathtraceArgs) -> Result<()> {
    let mut config = PathTraceConfig::new(&args.scene, &args.out);
    config.camera = super::bake::camera_choice(&args.camera);
    config.trace = TraceOptions {
        spp: args.spp,
        seed: args.seed,
        max_depth: args.max_depth,
    };
    config.preview.clone_from(&args.preview);
    let bar = std::sync::Mutex::new(None);
    let run = pathtrace::run_observed(
        &config,
        &|scene, camera| {
            for w in &scene.warnings {
                eprintln!("warning: {}: {w}", scene.name);
            }
            super::view::report_camera(camera);
            if let Ok(mut b) = bar.lock() {
                let rows = u64::from(camera.height);
                *b = Some(super::progress::bar("pathtrace", rows, args.quiet));
            }
        },
        &|| {
            if let Ok(Some(b)) = bar.lock().as_deref() {
                b.inc(1);
            }
        },
    )
    .map_err(in_flags)?;
    if let Ok(Some(b)) = bar.lock().map(|mut b| b.take()) {
        b.finish_and_clear();
    }
    pathtrace::write_outputs(&config, &run)?;
    let t = &run.traced;
    let n = &t.noise;
    say!(
        "pathtrace: {} faces, {}x{} pixels, {} samples per pixel, max depth {}",
        run.scene.patches.len(),
        run.camera.width,
        run.camera.height,
        config.trace.spp,
        describe_depth(config.trace.max_depth)
    );
    say!(
        "  {:.2} s, {} paths, {} rays ({:.2} Mrays/s)",
        t.seconds,
        t.paths,
        t.rays,
        t.rays as f64 / t.seconds.max(1e-9) / 1e6
    );
    say!(
        "  relative standard error: {:.2} % per pixel (mean over {} lit pixels); {}x{} blocks: median {:.3} %, worst {:.3} % ({} blocks)",
        100.0 * n.mean_pixel,
        n.pixels,
        n.block,
        n.block,
        100.0 * n.median_block,
        100.0 * n.worst_block,
        n.blocks
    );
    say!("  wrote {}", config.out.display());
    if let Some(p) = &config.preview {
        say!("  wrote {}", p.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The library names the sample count in words; the command line by its flag.
    #[test]
    fn a_sample_count_out_of_range_is_named_by_its_flag_only_on_the_command_line() {
        let e = TraceOptions {
            spp: 1,
            ..TraceOptions::default()
        }
        .check()
        .expect_err("one sample has no standard error");
        let library = e.to_string();
        assert!(!library.contains("--"), "{library}");
        let cli = in_flags(e).to_string();
        assert!(cli.starts_with("--spp must be in 2..="), "{cli}");
    }
}
