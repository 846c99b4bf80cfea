//! `radiosity compare`: hemicube against Monte Carlo on the same patches, as numbers and a
//! picture.
//!
//! Both matrices are computed on the same patches, compared entry by entry and row by row
//! ([`radiosity::tools::compare`]), both are solved with Gauss–Seidel and the per-patch radiosity
//! error is rendered from the scene's camera. Files in `--out DIR`: `entries.csv`,
//! `summary.json`, `radiosity-error.exr` (main layer `|B_h − B_mc|/π` per channel, layers
//! `relative`, `monte_carlo`, `hemicube`, the per-patch scalars `relative_b`, `absolute_b`,
//! `row_error` and `front`, and the `patch` id of every pixel), and two heat maps with a
//! colour bar ([`radiosity::tools::compare::heatmap`]): `radiosity-error.png` (per-patch relative
//! error of B, or with `--absolute-error` the absolute one) and `formfactor-error.png` (the
//! row error `Σ_j |ΔF_ij|`).

use std::io::{self, Write};
use std::path::Path;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use serde::Serialize;

use radiosity::formfactor::hemicube::HemicubePass;
use radiosity::formfactor::{
    build_estimator, compute, samples_per_pair, EstimatorSettings, FormFactorMatrix, Method,
};
use radiosity::output::{
    check_outputs, create_out_dir, scene_files, together, write_atomically, write_exr, OutDir,
};
use radiosity::raytrace::Tracer;
use radiosity::render::{self, RenderOptions, Shading};
use radiosity::scene::Scene;
use radiosity::solve::{solve_rgb, GaussSeidel, SolveParams, Start};
use radiosity::tools::compare::causes::{
    cause_totals, classify, dominant, set_shares, with_cause, write_causes_csv, CauseTotal, Rule,
};
use radiosity::tools::compare::heatmap::{write_heatmap_png, ColourScale, HeatMap, ScaleKind};
use radiosity::tools::compare::{
    entry_errors, entry_pairs, patch_absolute_errors, patch_relative_errors, radiosity_errors,
    row_errors, row_sum_errors, write_entries_csv, EntryErrors, RadiosityErrors, RowSumErrors,
};

use super::args::{CompareArgs, ErrorScaleArg, HemicubeArgs, RangeArg};
use super::bake::camera_choice;
use super::formfactors::load_scene;
use super::{hemicube, progress};
use radiosity::bake::choose_camera;

/// The error-bar multiple of the "exceeds the Monte Carlo error bar" count.
pub(super) const K: f64 = 3.0;

#[derive(Serialize)]
struct MethodRun {
    method: String,
    settings: String,
    seconds: f64,
    rays: u64,
    nonzero: u64,
}

#[derive(Serialize)]
struct Summary {
    scene: String,
    patches: usize,
    monte_carlo: MethodRun,
    hemicube: MethodRun,
    entries: EntryErrors,
    row_sums: RowSumErrors,
    radiosity: RadiosityErrors,
    /// Per cause (see `radiosity::tools::compare::causes`): count, area-weighted |dF|, radiosity.
    causes: Vec<CauseTotal>,
    /// The cause with the largest share of the radiosity error.
    dominant_cause: Option<String>,
    heat_maps: HeatMaps,
}

/// What each heat map shows and on which scale.
#[derive(Serialize)]
struct HeatMaps {
    radiosity: HeatMapInfo,
    form_factor_rows: HeatMapInfo,
}

#[derive(Serialize)]
struct HeatMapInfo {
    file: &'static str,
    quantity: &'static str,
    scale: ColourScale,
}

pub fn run(args: &CompareArgs) -> Result<()> {
    if args.resolution.len() > 1 || args.hemicube_samples.len() > 1 {
        return super::compare_sweep::run(args);
    }
    let options = hemicube::options(&hemicube_args(args, 0, 0), args.seed)?;
    // A bad colour range fails before any work.
    heat_maps(
        args,
        &PatchErrors {
            relative: Vec::new(),
            absolute: Vec::new(),
            rows: Vec::new(),
        },
    )?;
    let files = OUT_FILES.map(|f| args.out.join(f));
    check_outputs(&scene_files(&args.scene.scene), &files)?;
    let out_dir = prepare_out_dir(&args.out)?;
    let scene = load_scene(&args.scene)?;
    let tracer = Tracer::new(&scene).context("building the Embree scene")?;
    let camera = choose_camera(&camera_choice(&args.camera), &args.scene.scene, &scene)?;
    super::view::report_camera(&camera);

    if args.method == Method::Hemicube {
        bail!("--method names the reference; the hemicube is the method compared against it");
    }
    let settings = EstimatorSettings::new(args.samples, args.seed);
    let estimator = build_estimator(args.method, &scene, &tracer, &settings)
        .map_err(super::accuracy::estimator_in_flags)?;
    let bar = progress::bar("monte carlo", scene.patches.len() as u64, args.quiet);
    let (mc, mc_stats) = compute(&scene, estimator.as_ref(), &|| bar.inc(1));
    bar.finish_and_clear();
    let (hc, hc_stats) = hemicube::matrix(&scene, &options, args.quiet)?;

    let area: Vec<f64> = scene.areas();
    let pairs = entry_pairs(&mc, &hc);
    let b_mc = solve(&scene, &mc).context("solving with the Monte Carlo form factors")?;
    let b_hc = solve(&scene, &hc).context("solving with the hemicube form factors")?;
    let values = PatchErrors {
        relative: patch_relative_errors(&b_mc, &b_hc),
        absolute: patch_absolute_errors(&b_mc, &b_hc),
        rows: row_errors(&pairs, scene.patches.len()),
    };
    let heat_maps = heat_maps(args, &values)?;
    let causes = causes(&scene, &options, &pairs, &b_mc)?;
    let summary = Summary {
        scene: scene.name.clone(),
        patches: scene.patches.len(),
        monte_carlo: MethodRun {
            method: args.method.to_string(),
            settings: format!(
                "{} samples per patch pair",
                samples_per_pair(args.method, args.samples)
            ),
            seconds: mc_stats.seconds,
            rays: mc_stats.rays,
            nonzero: mc_stats.nonzero,
        },
        hemicube: MethodRun {
            method: "hemicube".into(),
            settings: hemicube::describe(&options),
            seconds: hc_stats.seconds,
            rays: 0,
            nonzero: hc_stats.nonzero,
        },
        entries: entry_errors(&pairs, &area, K),
        row_sums: row_sum_errors(&mc, &hc),
        radiosity: radiosity_errors(&b_mc, &b_hc, &area),
        dominant_cause: dominant(&causes).map(|t| t.cause.name().to_string()),
        causes,
        heat_maps,
    };

    let started = Instant::now();
    let layers = error_layers(&b_mc, &b_hc, &values);
    let refs: Vec<(&str, &[[f64; 3]])> = layers.iter().map(|(n, v)| (*n, v.as_slice())).collect();
    let opts = RenderOptions {
        spp: args.spp,
        shading: Shading::Flat,
        seed: args.seed,
    };
    let frame = render::render(&scene, &tracer, &camera, &opts, &refs);
    let render_seconds = started.elapsed().as_secs_f64();
    let front: Vec<bool> = frame
        .layer("front")
        .map(|l| l.iter().map(|p| p[0] > 0.5).collect())
        .unwrap_or_default();
    let (hb, hr) = (
        &summary.heat_maps.radiosity,
        &summary.heat_maps.form_factor_rows,
    );
    let b_map = HeatMap {
        title: hb.quantity,
        formula: if args.absolute_error {
            "mean over RGB of |B_hc - B_mc| (W/m2)"
        } else {
            "sum_RGB |B_hc - B_mc| / sum_RGB B_mc"
        },
        scale: hb.scale,
        values: if args.absolute_error {
            &values.absolute
        } else {
            &values.relative
        },
        front: &front,
    };
    let row_map = HeatMap {
        title: hr.quantity,
        formula: "sum_j |F_hc,ij - F_mc,ij| of the patch's row",
        scale: hr.scale,
        values: &values.rows,
        front: &front,
    };

    let [csv, json, exr, png, row_png, causes_csv] = &files;
    let attributes = vec![
        ("radiosity/scene".to_string(), scene.name.clone()),
        ("radiosity/compare".to_string(), describe_main_layer()),
        (
            "radiosity/hemicube".to_string(),
            hemicube::describe(&options),
        ),
        ("radiosity/samples".to_string(), args.samples.to_string()),
    ];
    // The four files appear together or not at all.
    together(|| -> Result<()> {
        write_atomically(csv, |w| write_entries_csv(w, &pairs))
            .map_err(|e: io::Error| e)
            .with_context(|| format!("writing {}", csv.display()))?;
        write_atomically(json, |w| {
            serde_json::to_writer_pretty(&mut *w, &summary).map_err(io::Error::other)?;
            w.write_all(b"\n")
        })
        .map_err(|e: io::Error| e)
        .with_context(|| format!("writing {}", json.display()))?;
        write_exr(exr, &frame, &attributes, true)
            .with_context(|| format!("writing {}", exr.display()))?;
        write_atomically(causes_csv, |w| write_causes_csv(w, &summary.causes))
            .map_err(|e: io::Error| e)
            .with_context(|| format!("writing {}", causes_csv.display()))?;
        for (path, map) in [(png, &b_map), (row_png, &row_map)] {
            write_heatmap_png(path, &frame, map)
                .with_context(|| format!("writing {}", path.display()))?;
        }
        Ok(())
    })?;
    out_dir.keep();

    print_summary(&summary, render_seconds);
    for p in &files {
        say!("wrote        {}", p.display());
    }
    Ok(())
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

/// The files `compare` writes into `--out`.
const OUT_FILES: [&str; 6] = [
    "entries.csv",
    "summary.json",
    "radiosity-error.exr",
    "radiosity-error.png",
    "formfactor-error.png",
    "causes.csv",
];

/// Every entry's cause, and per cause its totals with the radiosity error of the solution
/// that takes only that cause's entries from the hemicube.
pub(super) fn causes(
    scene: &Scene,
    options: &radiosity::formfactor::HemicubeOptions,
    pairs: &[radiosity::tools::compare::EntryPair],
    b_mc: &[[f64; 3]],
) -> Result<Vec<CauseTotal>> {
    let pass = HemicubePass::new(scene, options).context("invalid hemicube settings")?;
    let eyes: Vec<_> = (0..scene.patches.len()).map(|i| pass.eyes(i)).collect();
    let rule = Rule {
        resolution: options.resolution,
        eyes: &eyes,
        k: K,
    };
    let measures = classify(scene, pairs, &rule);
    let area: Vec<f64> = scene.areas();
    let mut totals = cause_totals(pairs, &measures, &area);
    for t in &mut totals {
        if t.count == 0 {
            continue;
        }
        let f = with_cause(pairs, &measures, t.cause, scene.patches.len());
        let b = solve(scene, &f)
            .with_context(|| format!("solving with the {} entries", t.cause.name()))?;
        t.radiosity_error = radiosity_errors(b_mc, &b, &area).area_weighted_rel;
    }
    set_shares(&mut totals);
    Ok(totals)
}

fn describe_main_layer() -> String {
    "main layer |B_hemicube - B_mc| / pi per channel; layers relative (|dB|/B_mc), \
     monte_carlo and hemicube (B/pi); per-patch scalars in all three channels: relative_b \
     (sum_c |dB_c| / sum_c B_mc,c), absolute_b (mean_c |dB_c|), row_error (sum_j |dF_ij|), \
     front (1 on front faces)"
        .to_string()
}

/// Creates `dir` if needed (removed again if the command fails); fails if it is a file.
pub(super) fn prepare_out_dir(dir: &Path) -> Result<OutDir> {
    if dir.exists() && !dir.is_dir() {
        bail!("{}: --out must be a directory", dir.display());
    }
    Ok(create_out_dir(dir)?)
}

/// Radiosity of every patch with Gauss–Seidel, to a true residual of 1e-9 of each channel's
/// largest emitted radiosity.
pub(super) fn solve(scene: &Scene, f: &FormFactorMatrix) -> Result<Vec<[f64; 3]>> {
    let area: Vec<f64> = scene.areas();
    let rho: Vec<[f64; 3]> = scene.reflectances();
    let e: Vec<[f64; 3]> = scene.emitted_radiosity();
    let params = SolveParams {
        abs_tol: 0.0,
        rel_tol: 1e-9,
        max_iters: 100_000,
        start: Start::Emission,
    };
    Ok(solve_rgb(f, &area, &rho, &e, &GaussSeidel, &params, &mut |_, _| {})?.b)
}

/// Per-patch errors shown by the heat maps.
struct PatchErrors {
    relative: Vec<f64>,
    absolute: Vec<f64>,
    rows: Vec<f64>,
}

/// The quantity and colour scale of each heat map (`--error-range` etc. or fitted).
fn heat_maps(args: &CompareArgs, v: &PatchErrors) -> Result<HeatMaps> {
    let kind = match args.error_scale {
        ErrorScaleArg::Linear => ScaleKind::Linear,
        ErrorScaleArg::Log => ScaleKind::Log,
    };
    let scale = |range: Option<RangeArg>, values: &[f64], flag: &str| -> Result<ColourScale> {
        match range {
            Some(RangeArg(lo, hi)) => {
                ColourScale::new(kind, lo, hi).with_context(|| format!("invalid {flag}"))
            }
            None => Ok(ColourScale::fit(kind, values)),
        }
    };
    let (quantity, b) = if args.absolute_error {
        ("absolute error of B", &v.absolute)
    } else {
        ("relative error of B", &v.relative)
    };
    Ok(HeatMaps {
        radiosity: HeatMapInfo {
            file: OUT_FILES[3],
            quantity,
            scale: scale(args.error_range, b, "--error-range")?,
        },
        form_factor_rows: HeatMapInfo {
            file: OUT_FILES[4],
            quantity: "form factor row error",
            scale: scale(args.row_error_range, &v.rows, "--row-error-range")?,
        },
    })
}

/// Layers of the error image: absolute error (main), relative error, both solutions, and
/// the per-patch scalars of the heat maps.
fn error_layers(
    b_mc: &[[f64; 3]],
    b_hc: &[[f64; 3]],
    v: &PatchErrors,
) -> Vec<(&'static str, Vec<[f64; 3]>)> {
    let pi = std::f64::consts::PI;
    let abs: Vec<[f64; 3]> = b_mc
        .iter()
        .zip(b_hc)
        .map(|(m, h)| std::array::from_fn(|c| (h[c] - m[c]).abs()))
        .collect();
    // The renderer divides by π (radiance); raw values are pre-multiplied to survive it.
    let rel: Vec<[f64; 3]> = b_mc
        .iter()
        .zip(&abs)
        .map(|(m, d)| std::array::from_fn(|c| if m[c] > 0.0 { pi * d[c] / m[c] } else { 0.0 }))
        .collect();
    let scalar = |x: &[f64]| -> Vec<[f64; 3]> {
        x.iter()
            .map(|&x| [if x.is_finite() { pi * x } else { 0.0 }; 3])
            .collect()
    };
    vec![
        ("rgb", abs),
        ("relative", rel),
        ("monte_carlo", b_mc.to_vec()),
        ("hemicube", b_hc.to_vec()),
        ("relative_b", scalar(&v.relative)),
        ("absolute_b", scalar(&v.absolute)),
        ("row_error", scalar(&v.rows)),
        ("front", vec![[pi; 3]; b_mc.len()]),
    ]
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
