//! `radiosity compare --resolution 32,64,128 [--hemicube-samples S]`: each cause's hemicube
//! error against the resolution.
//!
//! The Monte Carlo reference is computed once; for every hemicube count `S` (always 1, the
//! centroid, then each `S > 1` asked for) and every resolution `R`, the hemicube pass runs,
//! its entries are sorted by cause ([`mod@radiosity::tools::compare::causes`]) and each cause's
//! area-weighted `|ΔF|` and radiosity error are recorded. Files in `--out DIR`, written
//! together: `causes-vs-resolution.csv` (one row per S, R and cause) and
//! `causes-vs-resolution.png` / `.svg` (area-weighted `|ΔF|` per cause against R, log–log,
//! one curve per cause and S, with a `1/R` guide).

use std::io::{self, Write};

use anyhow::{bail, Context, Result};

use radiosity::formfactor::{build_estimator, compute, EstimatorSettings, Method};
use radiosity::output::{check_outputs, scene_files, together, write_atomically};
use radiosity::raytrace::Tracer;
use radiosity::tools::compare::causes::{Cause, CauseTotal};
use radiosity::tools::compare::entry_pairs;
use radiosity::tools::report::plot::{write_chart, Chart, Series};

use super::args::CompareArgs;
use super::compare::{hemicube_args, prepare_out_dir};
use super::formfactors::load_scene;
use super::{hemicube, progress};
use radiosity::tools::compare::{causes, solve};

/// The stem of the plot files.
const PLOT: &str = "causes-vs-resolution";

/// One hemicube run of the sweep.
struct Point {
    samples: u32,
    resolution: u32,
    seconds: f64,
    totals: Vec<CauseTotal>,
}

pub fn run(args: &CompareArgs) -> Result<()> {
    if args.method == Method::Hemicube {
        bail!("--method names the reference; the hemicube is the method compared against it");
    }
    // S = 1 first, then the other counts asked for, each once.
    let mut counts = vec![0usize];
    for (k, &s) in args.hemicube_samples.iter().enumerate() {
        if s != 1 && !counts[1..].iter().any(|&c| args.hemicube_samples[c] == s) {
            counts.push(k);
        }
    }
    let mut runs = Vec::new();
    for &s in &counts {
        for r in 0..args.resolution.len() {
            let mut a = hemicube_args(args, r, s);
            if runs.len() < args.resolution.len() {
                a.hemicube_samples = 1;
            }
            runs.push(hemicube::options(&a, args.seed)?);
        }
    }
    let csv_path = args.out.join(format!("{PLOT}.csv"));
    let files = [
        csv_path.clone(),
        args.out.join(format!("{PLOT}.png")),
        args.out.join(format!("{PLOT}.svg")),
    ];
    check_outputs(&scene_files(&args.scene.scene), &files)?;
    let out_dir = prepare_out_dir(&args.out)?;
    let scene = load_scene(&args.scene)?;
    let tracer = Tracer::new(&scene).context("building the Embree scene")?;
    let settings = EstimatorSettings::new(args.samples, args.seed);
    let estimator = build_estimator(args.method, &scene, &tracer, &settings)
        .map_err(super::accuracy::estimator_in_flags)?;
    let bar = progress::bar("monte carlo", scene.patches.len() as u64, args.quiet);
    let (mc, _) = compute(&scene, estimator.as_ref(), &|| bar.inc(1));
    bar.finish_and_clear();
    let b_mc = solve(&scene, &mc, "Monte Carlo")?;

    let mut points = Vec::new();
    for options in &runs {
        let (hc, stats) = hemicube::matrix(&scene, options, args.quiet)?;
        let pairs = entry_pairs(&mc, &hc);
        let totals = causes(&scene, options, &pairs, &b_mc)?;
        points.push(Point {
            samples: options.samples,
            resolution: options.resolution,
            seconds: stats.seconds,
            totals,
        });
        if !args.quiet {
            eprintln!(
                "S = {}, R = {}: {:.2} s",
                options.samples, options.resolution, stats.seconds
            );
        }
    }

    let chart = chart(&scene.name, &points);
    together(|| -> Result<()> {
        write_atomically(&csv_path, |w| write_csv(w, &points))
            .map_err(|e: io::Error| e)
            .with_context(|| format!("writing {}", csv_path.display()))?;
        write_chart(&chart, &args.out).map_err(anyhow::Error::from)?;
        Ok(())
    })?;
    out_dir.keep();
    print_table(&points);
    for p in &files {
        say!("wrote        {}", p.display());
    }
    Ok(())
}

fn write_csv(w: &mut dyn Write, points: &[Point]) -> io::Result<()> {
    writeln!(
        w,
        "hemicube_samples,resolution,hemicube_seconds,cause,count,area_weighted_abs_df,radiosity_error,radiosity_share"
    )?;
    for p in points {
        for t in &p.totals {
            writeln!(
                w,
                "{},{},{},{},{},{},{},{}",
                p.samples,
                p.resolution,
                p.seconds,
                t.cause.name(),
                t.count,
                t.area_weighted_abs,
                t.radiosity_error,
                t.radiosity_share
            )?;
        }
    }
    Ok(())
}

/// Area-weighted |ΔF| per cause against R: a curve per cause and S, and a 1/R guide through
/// the resolution curve's first point.
fn chart(scene: &str, points: &[Point]) -> Chart {
    let mut series = Vec::new();
    let mut counts: Vec<u32> = points.iter().map(|p| p.samples).collect();
    counts.dedup();
    for &s in &counts {
        for cause in Cause::ALL {
            let pts: Vec<(f64, f64)> = points
                .iter()
                .filter(|p| p.samples == s)
                .filter_map(|p| {
                    let t = p.totals.iter().find(|t| t.cause == cause)?;
                    Some((f64::from(p.resolution), t.area_weighted_abs))
                })
                .collect();
            series.push(Series {
                name: format!("{}, S = {s}", cause.name()),
                points: pts,
                guide: false,
            });
        }
    }
    let first = series
        .iter()
        .find(|s| s.name.starts_with("resolution"))
        .and_then(|s| s.points.iter().find(|p| p.1 > 0.0).copied());
    let last_r = points
        .iter()
        .map(|p| f64::from(p.resolution))
        .fold(0.0, f64::max);
    if let Some((r0, e0)) = first {
        series.push(Series {
            name: "1/R guide".into(),
            points: vec![(r0, e0), (last_r, e0 * r0 / last_r)],
            guide: true,
        });
    }
    Chart {
        file: PLOT,
        title: format!("Hemicube error by cause vs resolution: {scene}"),
        x_label: "hemicube resolution R",
        y_label: "area-weighted |dF| of the cause's entries",
        log_x: true,
        log_y: true,
        series,
    }
}

fn print_table(points: &[Point]) {
    print!("{:>4} {:>5}", "S", "R");
    for c in Cause::ALL {
        print!(" {:>22}", c.name());
    }
    say!("");
    for p in points {
        print!("{:>4} {:>5}", p.samples, p.resolution);
        for t in &p.totals {
            print!(
                " {:>10.3e} ({:>4.1}% B)",
                t.area_weighted_abs,
                100.0 * t.radiosity_share
            );
        }
        say!("");
    }
}
