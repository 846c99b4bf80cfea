//! `radiosity verify`: a bake's EXR against a path-traced reference; the table printed, the
//! heat map and CSV written.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;

use radiosity::output::{check_outputs, together};
use radiosity::tools::verify::{self, VerifyError, VerifyOptions};

#[derive(Args)]
pub struct VerifyArgs {
    /// The bake's OpenEXR image (a `stderr` layer, if present, is included; see `docs/pathtrace.md`).
    pub bake: PathBuf,
    /// The path-traced reference (`radiosity pathtrace`), with its `stderr` layer.
    #[arg(long, value_name = "REF.exr")]
    pub reference: PathBuf,
    /// Side of the square blocks, in pixels.
    #[arg(long, value_name = "N", default_value_t = 32,
          value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub block: u32,
    /// Write a heat map of each block's relative error, with a colour bar.
    #[arg(long, value_name = "FILE.png")]
    pub heatmap: Option<PathBuf>,
    /// Write one CSV row per block.
    #[arg(long, value_name = "FILE.csv")]
    pub csv: Option<PathBuf>,
    /// Also compare the mean over a named pixel rectangle (rows from the top, ends excluded),
    /// e.g. `--window floor=20,112,55,124`; repeatable.
    #[arg(long, value_name = "NAME=X0,Y0,X1,Y1")]
    pub window: Vec<verify::Window>,
}

/// The outputs' extensions and directories, then the clobber guard, before any work.
fn check(args: &VerifyArgs) -> Result<Vec<PathBuf>> {
    let mut outputs = Vec::new();
    for (path, ext) in [(&args.heatmap, "png"), (&args.csv, "csv")] {
        let Some(path) = path else { continue };
        let ok = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case(ext));
        if !ok {
            bail!("{}: output must end in .{ext}", path.display());
        }
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(std::path::Path::new("."));
        if !dir.is_dir() {
            bail!(
                "{}: directory {} does not exist",
                path.display(),
                dir.display()
            );
        }
        outputs.push(path.clone());
    }
    check_outputs(&[args.bake.clone(), args.reference.clone()], &outputs)?;
    Ok(outputs)
}

/// A verification's error in the command line's words: the block side and the image size are
/// named by their flags.
fn in_flags(e: VerifyError) -> anyhow::Error {
    match e {
        VerifyError::Block { block, k } => {
            anyhow::anyhow!("--block must be at least 1 and k positive, got {block} and {k}")
        }
        VerifyError::Size {
            bake,
            bake_size: (bw, bh),
            reference,
            reference_size: (rw, rh),
        } => anyhow::anyhow!(
            "{} is {bw}x{bh} but {} is {rw}x{rh}: a bake and its reference must have the same pixel grid (same camera and --width/--height)",
            bake.display(),
            reference.display()
        ),
        other => other.into(),
    }
}

pub fn run(args: &VerifyArgs) -> Result<()> {
    check(args)?;
    let bake = verify::read_image(&args.bake)?;
    let reference = verify::read_image(&args.reference)?;
    let opts = VerifyOptions {
        block: args.block,
        ..VerifyOptions::default()
    };
    let v = verify::compare(&bake, &reference, &opts).map_err(in_flags)?;
    let windows = args
        .window
        .iter()
        .map(|w| verify::window_stat(&bake, &reference, w).map_err(in_flags))
        .collect::<Result<Vec<_>>>()?;
    together(|| -> Result<(), radiosity::output::OutputError> {
        if let Some(p) = &args.heatmap {
            verify::write_heatmap(p, &v)?;
        }
        if let Some(p) = &args.csv {
            verify::write_blocks_csv(p, &v)?;
        }
        Ok(())
    })?;
    let pct = |x: f64| 100.0 * x;
    let b = v.options_block;
    say!(
        "verify {} against {} ({}x{} pixels{})",
        args.bake.display(),
        args.reference.display(),
        v.width,
        v.height,
        if v.bake_has_stderr {
            "; the bake's stderr layer included, its shared part correlated per block"
        } else {
            ""
        }
    );
    say!("  pixels compared                     {}", v.pixels);
    say!("  mean radiance ratio bake/reference  {:.4}", v.ratio);
    say!(
        "  {b}x{b} block relative error         median {:.3} %, worst {:.3} % ({} blocks)",
        pct(v.median_block_error),
        pct(v.worst_block_error),
        v.blocks.len()
    );
    say!(
        "  blocks within {} σ (per channel)      {:.1} % of {}, RMS z {:.2}",
        v.k,
        pct(v.block_within),
        v.block_values,
        v.block_rms_z
    );
    say!(
        "  pixels within {} σ (per channel)      {:.1} % of {}, RMS z {:.2}",
        v.k,
        pct(v.pixel_within),
        v.pixel_values,
        v.pixel_rms_z
    );
    say!(
        "  {b}x{b} block error bar              median {:.3} % ({:.2}x the median error)",
        pct(v.median_block_sigma),
        v.median_block_sigma / v.median_block_error
    );
    for w in &windows {
        say!(
            "  window {:<12} ratio {:.4} ± {:.4} ({} pixels, {:+.2} % off, z {:+.1})",
            w.name,
            w.ratio,
            w.sigma,
            w.pixels,
            pct(w.ratio - 1.0),
            (w.ratio - 1.0) / w.sigma
        );
    }
    for p in args.heatmap.iter().chain(&args.csv) {
        say!("  wrote {}", p.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The library names the block side and the image size in words; the command line by
    /// their flags.
    #[test]
    fn a_verify_setting_is_named_by_its_flag_only_on_the_command_line() {
        let cases = [
            (VerifyError::Block { block: 0, k: 3.0 }, "--block"),
            (
                VerifyError::Size {
                    bake: "b.exr".into(),
                    bake_size: (4, 2),
                    reference: "r.exr".into(),
                    reference_size: (2, 4),
                },
                "--width/--height",
            ),
        ];
        for (e, flag) in cases {
            let library = e.to_string();
            assert!(!library.contains("--"), "{library}");
            let cli = in_flags(e).to_string();
            assert!(cli.contains(flag), "{cli}");
        }
    }
}
