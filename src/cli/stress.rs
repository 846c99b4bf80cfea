//! `radiosity stress`: the accuracy stress suite as a table (and CSV/Markdown files).

use std::io::Write;

use anyhow::{bail, Context, Result};

use radiosity::output::write_atomically;
use radiosity::tools::stress::{csv, markdown, run_suite};

use super::args::StressArgs;

/// Samples per pair for the sampled methods in the table.
const SAMPLES: u32 = 4096;

pub fn run(args: &StressArgs) -> Result<()> {
    // Created if missing (as `report` and `compare` do), removed again if the run fails
    // before writing into it.
    let out_dir = match &args.out {
        Some(dir) => Some(
            radiosity::output::create_out_dir(dir)
                .with_context(|| format!("--out {}", dir.display()))?,
        ),
        None => None,
    };
    let files = args
        .out
        .iter()
        .flat_map(|d| ["stress.csv", "stress.md"].map(|f| d.join(f)))
        .collect::<Vec<_>>();
    radiosity::output::check_outputs(&[], &files)?;
    let rows = run_suite(SAMPLES, 0).context("running the stress suite")?;
    say!(
        "{:<34} {:<11} {:>16} {:>16} {:>10} {:>8}  pass  note",
        "case",
        "method",
        "exact",
        "estimate",
        "error bar",
        "err/bar"
    );
    for r in &rows {
        say!(
            "{:<34} {:<11} {:>16.9e} {:>16.9e} {:>10.3e} {:>8.2}  {:<4}  {}",
            r.case,
            r.method,
            r.exact,
            r.estimate,
            r.stderr,
            r.sigmas,
            if r.pass { "yes" } else { "NO" },
            r.note
        );
    }
    if let Some(dir) = &args.out {
        let texts = [("stress.csv", csv(&rows)), ("stress.md", markdown(&rows))];
        radiosity::output::together(|| -> Result<()> {
            for (name, text) in &texts {
                let path = dir.join(name);
                write_atomically::<_, std::io::Error, std::io::Error>(&path, |w| {
                    w.write_all(text.as_bytes())
                })
                .with_context(|| format!("writing {}", path.display()))?;
            }
            Ok(())
        })?;
        if let Some(made) = out_dir {
            made.keep();
        }
        for (name, _) in &texts {
            say!("wrote        {}", dir.join(name).display());
        }
    }
    let failed = rows.iter().filter(|r| !r.pass).count();
    if failed > 0 {
        bail!("{failed} of {} stress cases failed", rows.len());
    }
    say!("all {} stress cases pass", rows.len());
    Ok(())
}
