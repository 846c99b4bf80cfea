//! `radiosity compare`: hemicube against Monte Carlo on the same patches, as numbers and a
//! picture.
//!
//! The flags made into a [`CompareConfig`], the library's [`compare`] run (both matrices on
//! the same patches, compared entry by entry and row by row, both solved with Gauss–Seidel,
//! the per-patch radiosity error rendered from the scene's camera), and its summary printed. Files in `--out DIR`: `entries.csv`,
//! `summary.json`, `radiosity-error.exr` (main layer `|B_h − B_mc|/π` per channel, layers
//! `relative`, `monte_carlo`, `hemicube`, the per-patch scalars `relative_b`, `absolute_b`,
//! `row_error` and `front`, and the `patch` id of every pixel), and two heat maps with a
//! colour bar ([`radiosity::tools::compare::heatmap`]): `radiosity-error.png` (per-patch relative
//! error of B, or with `--absolute-error` the absolute one) and `formfactor-error.png` (the
//! row error `Σ_j |ΔF_ij|`).

use std::path::Path;

use anyhow::{bail, Context, Result};

use radiosity::output::{create_out_dir, OutDir};
use radiosity::tools::compare::heatmap::{ColourScale, ScaleKind};
use radiosity::tools::compare::{
    compare, write_outputs, CompareConfig, CompareError, HeatMapSettings, Summary,
};

use super::args::{CompareArgs, ErrorScaleArg, HemicubeArgs, RangeArg};
use super::bake::{camera_choice, Progress};
use super::formfactors::load_scene;
use super::hemicube;

pub fn run(args: &CompareArgs) -> Result<()> {
    if args.resolution.len() > 1 || args.hemicube_samples.len() > 1 {
        return super::compare_sweep::run(args);
    }
    let config = config(args)?;
    config.validate().map_err(in_flags)?;
    let out_dir = prepare_out_dir(&args.out)?;
    let scene = load_scene(&args.scene)?;
    let compared = compare(&config, &scene, &Progress::new(args.quiet)).map_err(in_flags)?;
    super::view::report_camera(&compared.camera);
    write_outputs(&config, &compared)?;
    out_dir.keep();
    print_summary(&compared.summary, compared.render_seconds);
    for p in &config.files() {
        say!("wrote        {}", p.display());
    }
    Ok(())
}

/// [`CompareConfig::new`] with what the flags set; a bad colour range fails here, before any
/// work.
fn config(args: &CompareArgs) -> Result<CompareConfig> {
    let mut config = CompareConfig::new(&args.scene.scene, &args.out);
    config.method = args.method;
    config.estimator = radiosity::formfactor::EstimatorSettings::new(args.samples, args.seed);
    config.hemicube = hemicube::options(&hemicube_args(args, 0, 0), args.seed)?;
    config.camera = camera_choice(&args.camera);
    config.spp = args.spp;
    let kind = match args.error_scale {
        ErrorScaleArg::Linear => ScaleKind::Linear,
        ErrorScaleArg::Log => ScaleKind::Log,
    };
    let scale = |range: Option<RangeArg>, flag: &str| -> Result<Option<ColourScale>> {
        range
            .map(|RangeArg(lo, hi)| {
                ColourScale::new(kind, lo, hi).with_context(|| format!("invalid {flag}"))
            })
            .transpose()
    };
    config.heat_maps = HeatMapSettings {
        kind,
        radiosity: scale(args.error_range, "--error-range")?,
        rows: scale(args.row_error_range, "--row-error-range")?,
        absolute: args.absolute_error,
    };
    Ok(config)
}

/// A comparison's error in the command line's words.
fn in_flags(e: CompareError) -> anyhow::Error {
    match e {
        CompareError::HemicubeReference => anyhow::anyhow!(
            "--method names the reference; the hemicube is the method compared against it"
        ),
        CompareError::Estimator(e) => super::accuracy::estimator_in_flags(e),
        other => other.into(),
    }
}

/// The hemicube settings of `args` with its `r`-th resolution and `s`-th sample count.
pub(super) fn hemicube_args(args: &CompareArgs, r: usize, s: usize) -> HemicubeArgs {
    HemicubeArgs {
        resolution: args.resolution.get(r).copied().unwrap_or(128),
        hemicube_samples: args.hemicube_samples.get(s).copied().unwrap_or(1),
        hemicube_weights: args.hemicube_weights,
        hemicube_rotate: args.hemicube_rotate,
    }
}

/// Creates `dir` if needed (removed again if the command fails); fails if it is a file.
pub(super) fn prepare_out_dir(dir: &Path) -> Result<OutDir> {
    if dir.exists() && !dir.is_dir() {
        bail!("{}: --out must be a directory", dir.display());
    }
    Ok(create_out_dir(dir)?)
}

fn print_summary(s: &Summary, render_seconds: f64) {
    let (e, r, b) = (&s.entries, &s.row_sums, &s.radiosity);
    say!("scene        {} ({} patches)", s.scene, s.patches);
    for m in [&s.monte_carlo, &s.hemicube] {
        say!(
            "{:<12} {}: {:.3} s, {} rays, {} nonzero",
            m.method,
            m.settings,
            m.seconds,
            m.rays,
            m.nonzero
        );
    }
    say!(
        "entries      {} compared: |dF| max {:.3e}, rms {:.3e}, area-weighted {:.3e}",
        e.entries,
        e.max_abs,
        e.rms_abs,
        e.area_weighted_abs
    );
    say!(
        "relative     over {} resolved entries: max {:.3e}, rms {:.3e}; area-weighted {:.3e}",
        e.resolved,
        e.max_rel,
        e.rms_rel,
        e.area_weighted_rel
    );
    say!(
        "error bars   {} of {} differences exceed {} Monte Carlo standard errors",
        e.exceeding,
        e.entries,
        e.k
    );
    say!(
        "row sums     |d| max {:.3e}, rms {:.3e} (mean {:.6} Monte Carlo, {:.6} hemicube)",
        r.max_abs,
        r.rms,
        r.mean_ref,
        r.mean_test
    );
    say!(
        "radiosity    |dB| max {:.3e}, rms {:.3e}, area-weighted {:.3e}; relative max {:.3e}, area-weighted {:.3e}",
        b.max_abs, b.rms, b.area_weighted_abs, b.max_rel, b.area_weighted_rel
    );
    say!(
        "causes       {:<11} {:>8} {:>12} {:>12} {:>7}",
        "",
        "entries",
        "A|dF|",
        "B error",
        "share"
    );
    for t in &s.causes {
        say!(
            "             {:<11} {:>8} {:>12.3e} {:>12.3e} {:>6.1}%",
            t.cause.name(),
            t.count,
            t.area_weighted_abs,
            t.radiosity_error,
            100.0 * t.radiosity_share
        );
    }
    if let Some(d) = &s.dominant_cause {
        say!("dominant     {d}");
    }
    for m in [&s.heat_maps.radiosity, &s.heat_maps.form_factor_rows] {
        say!(
            "heat map     {}: {}, {}",
            m.file,
            m.quantity,
            m.scale.describe()
        );
    }
    say!("render       {render_seconds:.2} s");
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::super::args::{Cli, Command};
    use super::*;

    /// `radiosity compare` with no flags is [`CompareConfig::new`]: the defaults live in the
    /// library and the command line repeats none of them differently.
    #[test]
    fn a_compare_without_flags_is_the_librarys_default_comparison() {
        let cli = Cli::try_parse_from(["radiosity", "compare", "s.obj"]).expect("parses");
        let Command::Compare(args) = cli.command else {
            panic!("not a compare")
        };
        let config = config(&args).expect("config");
        assert_eq!(config, CompareConfig::new("s.obj", "compare-out"));
    }
}
