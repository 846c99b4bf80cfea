//! `radiosity report`: error against run time of every method and solver on one scene.

use std::path::Path;

use anyhow::{bail, Result};
use clap::Args;

use radiosity::output::{check_outputs, create_out_dir, scene_files, OutDir};
use radiosity::tools::report::{self, ImageOptions, ReportError, ReportOptions};

use super::args::ReportArgs;

/// The image panel's settings: a path-traced reference and both methods' bakes against it.
#[derive(Args, Clone)]
pub struct ImageArgs {
    /// Pixels across of the image panel's reference and bakes.
    #[arg(long, value_name = "PIXELS", default_value_t = ImageOptions::default().width)]
    pub image_width: u32,
    /// Pixels down of the image panel's reference and bakes.
    #[arg(long, value_name = "PIXELS", default_value_t = ImageOptions::default().height)]
    pub image_height: u32,
    /// Samples per pixel of the image panel's path-traced reference (its noise floor is
    /// printed); default: as many as fit in the image budget, 16 to 4096.
    #[arg(long, value_name = "N")]
    pub reference_spp: Option<u32>,
    /// Seconds the image panel's bakes may take, half per method (a reference chosen by the
    /// budget may take as long again); default: the --budget.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub image_budget: Option<f64>,
}

impl ImageArgs {
    /// The panel's settings; its budget is `budget` (the report's) unless given.
    fn options(&self, budget: f64) -> ImageOptions {
        ImageOptions {
            width: self.image_width,
            height: self.image_height,
            reference_spp: self.reference_spp,
            budget: self.image_budget.unwrap_or(budget),
        }
    }
}

pub fn run(args: &ReportArgs) -> Result<()> {
    let mut options = ReportOptions::new(&args.out);
    options.budget = args.budget;
    options.patch_size = args.scene.patch_size;
    options.seed = args.seed;
    options.reference_samples = args.reference_samples;
    options.images = args.images.options(args.budget);
    options.validate().map_err(in_flags)?;
    check_outputs(
        &scene_files(&args.scene.scene),
        &report::output_files(&args.out),
    )?;
    // The scene is read once here to refuse a sweep too large for --max-patches/--max-memory.
    super::formfactors::load_scene(&args.scene)?;
    let out_dir = check_out_dir(&args.out)?;
    let quiet = args.quiet;
    let rep = report::run(&args.scene.scene, &options, &mut |line| {
        if !quiet {
            say!("{line}");
        }
    })
    .map_err(in_flags)?;
    for w in &rep.reference.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(why) = &rep.images_skipped {
        eprintln!("warning: no image panel: {why}");
    }
    if quiet {
        say!("reference    {}", rep.reference.describe());
        if let Some(panel) = &rep.images {
            say!("image ref    {}", panel.reference.describe());
        }
    }
    let command = command_line();
    for path in report::write(&rep, &args.out, &command)? {
        say!("wrote        {}", path.display());
    }
    out_dir.keep();
    Ok(())
}

/// A report's error in the command line's words: a setting out of range is named by its flag.
fn in_flags(e: ReportError) -> anyhow::Error {
    match e {
        ReportError::Budget(b) => {
            anyhow::anyhow!("--budget must be a positive number of seconds, got {b}")
        }
        ReportError::ReferenceSamples(n) => anyhow::anyhow!(
            "--reference-samples must be between 16 and {}, got {n}",
            report::max_reference_samples()
        ),
        ReportError::ImageBudget(b) => {
            anyhow::anyhow!("--image-budget must be a positive number of seconds, got {b}")
        }
        ReportError::ReferenceSpp(n) => anyhow::anyhow!(
            "--reference-spp must be between 2 and {}, got {n}",
            radiosity::pathtrace::MAX_SPP
        ),
        ReportError::ImageSize(w, h) => anyhow::anyhow!(
            "--image-width and --image-height must be in 1..={}, got {w}x{h}",
            radiosity::render::camera::MAX_SIZE
        ),
        ReportError::Hierarchical(e) => {
            super::bake_hierarchical::hierarchy_in_flags(e, "hierarchical run")
        }
        other => other.into(),
    }
}

/// Fails early (before any work) if `dir` is a file or cannot be created and written; the
/// directories it creates are removed again unless the report succeeds.
fn check_out_dir(dir: &Path) -> Result<OutDir> {
    if dir.exists() && !dir.is_dir() {
        bail!("{}: --out must be a directory", dir.display());
    }
    let made = create_out_dir(dir)?;
    let probe = dir.join(".radiosity-write-test");
    if let Err(e) = std::fs::write(&probe, b"") {
        bail!("--out directory {} is not writable: {e}", dir.display());
    }
    let _ = std::fs::remove_file(&probe);
    Ok(made)
}

/// The command as typed, program name shortened to `radiosity`.
fn command_line() -> String {
    let mut parts: Vec<String> = std::env::args().skip(1).collect();
    parts.insert(0, "radiosity".into());
    parts.join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The library names the budget and the reference's samples in words; the command line
    /// by their flags.
    #[test]
    fn a_report_setting_is_named_by_its_flag_only_on_the_command_line() {
        let cases = [
            (ReportError::Budget(-1.0), "--budget must be"),
            (
                ReportError::ReferenceSamples(3),
                "--reference-samples must be between 16 and",
            ),
            (ReportError::ImageBudget(0.0), "--image-budget must be"),
            (
                ReportError::ReferenceSpp(1),
                "--reference-spp must be between 2",
            ),
            (
                ReportError::ImageSize(0, 8),
                "--image-width and --image-height",
            ),
        ];
        for (e, flag) in cases {
            let library = e.to_string();
            assert!(!library.contains("--"), "{library}");
            let cli = in_flags(e).to_string();
            assert!(cli.starts_with(flag), "{cli}");
        }
    }
}
