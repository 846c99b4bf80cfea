//! `report.md`: the command, the reference, a table of every run, and findings written from
//! the numbers (nothing in it is typed by hand).

use std::fmt::Write;

use super::{ImageMethod, ImagePanel, ImageRun, Report, Run};

/// A findings metric: its label, how to read it from a run, the reference's error bar of it.
type Level = (&'static str, fn(&Run) -> f64, f64);

/// Error levels of the findings.
pub const THRESHOLDS: [f64; 3] = [1e-2, 1e-3, 1e-4];

/// The whole `report.md`.
pub fn render(report: &Report, command: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Error against run time: {}\n", report.scene);
    let _ = writeln!(
        s,
        "Made with:\n\n    {command}\n\nMachine: {}.\n",
        machine()
    );
    let _ = writeln!(s, "{} patches; budget {} s for the sweep; a run's time is the wall time of its form factor pass (solving for B is not counted; for `hierarchical` the whole run, since its refinement and solves alternate). Reference: {}.\n", report.patches, report.budget, report.reference.describe());
    let _ = writeln!(s, "Errors of F are per entry against the reference (max, RMS, area-weighted `Σ A_i |ΔF_ij| / Σ A_i`); errors of B are from Gauss–Seidel solves of both matrices, per patch and channel (largest relative error, and area-weighted relative `Σ A_i |ΔB_i| / Σ A_i B_i`). `stderr rms` is the run's own error bars, `error rms` its true errors over the same entries. Solver rows: `value` is iterations, `residual` the final true residual. Hierarchical rows (`epsilon=E`, a fraction of the largest emitted radiosity): each patch is an input face of the hierarchy and none is split, so its B per patch is compared with the reference solution at equal element size, as the matrix runs' B is; it has no matrix, so its F columns are empty.\n");
    let _ = writeln!(s, "## Findings\n\n{}\n", findings(report));
    let _ = writeln!(s, "## Runs\n");
    let _ = writeln!(s, "| method | parameter | points | seconds | rays | max \\|ΔF\\| | RMS \\|ΔF\\| | area-weighted \\|ΔF\\| | B max rel | B area-weighted rel | stderr rms | error rms | residual |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &report.runs {
        let e = &r.errors;
        let _ = writeln!(
            s,
            "| {} | {}={} | {} | {:.4} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.method,
            r.parameter,
            r.value,
            if r.points > 0 {
                r.points.to_string()
            } else {
                String::new()
            },
            r.seconds,
            r.rays,
            sci(e.f_max),
            sci(e.f_rms),
            sci(e.f_area_weighted),
            sci(e.b_max_rel),
            sci(e.b_area_weighted_rel),
            sci(e.stderr_rms),
            sci(e.error_rms),
            sci(r.residual)
        );
    }
    if let Some(panel) = &report.images {
        s.push_str(&image_section(panel));
    } else if let Some(why) = &report.images_skipped {
        let _ = writeln!(
            s,
            "\n## Per-pixel error against a path-traced reference\n\nNo image panel: {why}."
        );
    }
    let _ = writeln!(s, "\n## Plots\n");
    for (file, what) in [
        (
            "error-vs-time",
            "RMS error of F against seconds, every method, with a 1/√t guide; beside it the area-weighted relative error of B, with the hierarchical series",
        ),
        (
            "hemicube-vs-resolution",
            "hemicube RMS error against resolution, per number of sample points",
        ),
        (
            "solver-residual-vs-iteration",
            "solver residual against iteration",
        ),
        (
            "solver-residual-vs-seconds",
            "solver residual against seconds",
        ),
        (
            "calibration",
            "reported RMS error bar (x) against true RMS error (y), with y = x",
        ),
    ] {
        let _ = writeln!(
            s,
            "- {what}: [PNG]({file}.png), [SVG]({file}.svg)\n\n  ![{what}]({file}.png)\n"
        );
    }
    s
}

/// The image panel: the reference and its noise floor, a row per bake, what the curves show,
/// the figure, the heat maps and the reference image.
pub fn image_section(panel: &ImagePanel) -> String {
    let mut s = String::new();
    let r = &panel.reference;
    let _ = writeln!(s, "\n## Per-pixel error against a path-traced reference\n");
    let _ = writeln!(s, "Reference: {}. Each row is a whole bake (`radiosity bake` defaults, the reference's camera) timed from start to image: `matrix` is the full matrix (`auto`) at patches of the scene's longest side divided by `patch-fraction`, `hierarchical` the hierarchy at `epsilon`. Errors are of the Rec. 709 luminance against the reference: RMS relative error over the {} lit pixels, the same with the reference's noise floor taken out in quadrature (excess), and `radiosity verify`'s median and worst relative error of a {b}x{b} block's mean and the ratio of the mean luminances. The `pathtrace` row is the reference's own noise: what an exact image would still measure.\n", r.describe(), r.floor.lit_pixels, b = super::image_reference::BLOCK);
    let _ = writeln!(s, "| method | setting | elements | seconds | pixel RMS rel | pixel excess | median block | worst block | mean ratio |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    let _ = writeln!(
        s,
        "| pathtrace | spp={} | | {:.3} | {} | | {} | | |",
        r.spp,
        r.traced.seconds,
        pct(r.floor.pixel_rms_rel),
        pct(r.floor.median_block)
    );
    for run in &panel.runs {
        let e = &run.errors;
        let _ = writeln!(
            s,
            "| {} | {}={} | {} | {:.3} | {} | {} | {} | {} | {:.4} |",
            run.method.name(),
            run.method.parameter(),
            run.value,
            run.elements,
            run.seconds,
            pct(e.pixel_rms_rel),
            pct(e.pixel_excess_rel),
            pct(e.median_block),
            pct(e.worst_block),
            e.ratio
        );
    }
    let _ = writeln!(s, "\n{}\n", image_findings(panel));
    for note in &panel.notes {
        let _ = writeln!(s, "- {note}");
    }
    let what = "per-pixel RMS relative error (left) and median block error (right) against seconds, one curve per method, the reference's noise floor in grey";
    let _ = writeln!(
        s,
        "- {what}: [PNG]({f}.png), [SVG]({f}.svg)\n\n  ![{what}]({f}.png)\n",
        f = super::plot::IMAGE_CHART
    );
    for (method, _) in &panel.last {
        let name = method.name();
        let _ = writeln!(
            s,
            "- {name}, its last run: block errors [image-heatmap-{name}.png](image-heatmap-{name}.png)"
        );
    }
    let _ = writeln!(
        s,
        "- the reference: [image-reference.png](image-reference.png), with its `stderr` layer in `image-reference.exr` (for `radiosity verify`)\n"
    );
    s
}

/// Per method: its error from the first to the last run, and where it meets the reference's
/// noise floor.
fn image_findings(panel: &ImagePanel) -> String {
    let floor = panel.reference.floor;
    let mut out = Vec::new();
    for method in ImageMethod::ALL {
        let runs: Vec<&ImageRun> = panel.runs.iter().filter(|r| r.method == method).collect();
        let (Some(first), Some(last)) = (runs.first(), runs.last()) else {
            continue;
        };
        let name = method.name();
        out.push(format!(
            "{name}: per-pixel RMS relative error {} at {}={} ({}) to {} at {}={} ({}); median block {} to {}.",
            pct(first.errors.pixel_rms_rel),
            method.parameter(),
            first.value,
            secs(first.seconds),
            pct(last.errors.pixel_rms_rel),
            method.parameter(),
            last.value,
            secs(last.seconds),
            pct(first.errors.median_block),
            pct(last.errors.median_block)
        ));
        let near = |e: f64, f: f64| e <= 2.0 * f;
        if let Some(r) = runs
            .iter()
            .find(|r| near(r.errors.pixel_rms_rel, floor.pixel_rms_rel))
        {
            out.push(format!("{name} reaches twice the reference's per-pixel noise floor ({}) at {}={} in {}: below that the reference cannot tell its errors apart, so more reference samples (`--reference-spp`) are needed to see further.", pct(floor.pixel_rms_rel), method.parameter(), r.value, secs(r.seconds)));
        }
        if let Some(r) = runs
            .iter()
            .find(|r| near(r.errors.median_block, floor.median_block))
        {
            out.push(format!(
                "{name}'s median block error reaches twice the reference's block noise ({}) at {}={} in {}.",
                pct(floor.median_block),
                method.parameter(),
                r.value,
                secs(r.seconds)
            ));
        }
    }
    if out.is_empty() {
        "No bake ran.".into()
    } else {
        out.join(" ")
    }
}

/// A fraction as a percentage with three decimals (empty if not finite).
fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:.3} %", 100.0 * x)
    } else {
        String::new()
    }
}

fn sci(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2e}")
    } else {
        String::new()
    }
}

/// Best run of each sweep series, keyed like the plots.
fn series_name(r: &Run) -> String {
    if r.points > 0 {
        format!("hemicube S={}", r.points)
    } else {
        r.method.clone()
    }
}

/// The paragraph of findings: who reaches each error level first, where the hemicube stops
/// improving, and how honest the error bars are.
pub fn findings(report: &Report) -> String {
    let runs: Vec<&Run> = report
        .runs
        .iter()
        .filter(|r| r.parameter != "iterations")
        .collect();
    let mut names: Vec<String> = Vec::new();
    for r in &runs {
        let n = series_name(r);
        if !names.contains(&n) {
            names.push(n);
        }
    }
    let mut out = Vec::new();
    let r = &report.reference;
    let levels: [Level; 2] = [
        ("max |ΔF|", |r| r.errors.f_max, r.max_stderr),
        ("RMS |ΔF|", |r| r.errors.f_rms, r.rms_stderr),
    ];
    for (label, metric, bar) in levels {
        for t in THRESHOLDS {
            out.push(first_to_reach(&runs, &names, label, metric, t, bar));
        }
    }
    // B: the one error every series has, the hierarchy included (the reference's own error
    // bar of B is not known here, so no level is flagged as within its noise).
    for t in &THRESHOLDS[..2] {
        out.push(first_to_reach(
            &runs,
            &names,
            "area-weighted |ΔB|/B",
            |r| r.errors.b_area_weighted_rel,
            *t,
            0.0,
        ));
    }
    let h: Vec<&&Run> = runs.iter().filter(|r| r.method == "hierarchical").collect();
    if let (Some(a), Some(b)) = (h.first(), h.last()) {
        out.push(format!(
            "hierarchical: area-weighted |ΔB|/B {:.2e} at ε = {} ({}) to {:.2e} at ε = {} ({}), {} runs.",
            a.errors.b_area_weighted_rel,
            a.value,
            secs(a.seconds),
            b.errors.b_area_weighted_rel,
            b.value,
            secs(b.seconds),
            h.len()
        ));
    }
    for n in names.iter().filter(|n| n.starts_with("hemicube")) {
        let h: Vec<&&Run> = runs.iter().filter(|r| series_name(r) == *n).collect();
        let stop = h
            .windows(2)
            .find(|w| w[1].errors.f_rms > 0.7 * w[0].errors.f_rms);
        match (stop, h.last()) {
            (Some(w), _) => {
                let bar = report.reference.rms_stderr;
                let against = if bar > 0.0 {
                    format!(
                        "{:.0}× the reference's RMS error bar",
                        w[0].errors.f_rms / bar
                    )
                } else {
                    "against an exact reference".to_string()
                };
                out.push(format!(
                    "{n} stops improving beyond R = {} at RMS {:.2e} (R = {} gives {:.2e}); that is {against}, so the floor is the hemicube's own error{}.",
                    w[0].value, w[0].errors.f_rms, w[1].value, w[1].errors.f_rms,
                    if n.ends_with("S=1") { " (one point per patch: the point-to-area assumption and visibility at one point)" } else { "" }
                ))
            }
            (None, Some(last)) => out.push(format!(
                "{n} still improves up to the largest resolution run, R = {} (RMS {:.2e}).",
                last.value, last.errors.f_rms
            )),
            (None, None) => {}
        }
    }
    for n in &names {
        let ratios: Vec<f64> = runs
            .iter()
            .filter(|r| {
                series_name(r) == *n && r.errors.stderr_rms > 0.0 && r.errors.error_rms.is_finite()
            })
            .map(|r| r.errors.error_rms / r.errors.stderr_rms)
            .collect();
        if !ratios.is_empty() {
            let mut sorted = ratios.clone();
            sorted.sort_by(f64::total_cmp);
            out.push(format!(
                "{n}: true/reported RMS error median {:.2} over {} runs.",
                sorted[sorted.len() / 2],
                sorted.len()
            ));
        }
    }
    for s in &report.solvers {
        match (&s.failure, s.history.last()) {
            (Some(f), _) => out.push(format!("{}: {f}.", s.solver)),
            (None, Some(l)) => out.push(format!(
                "{} converges in {} iterations, {}, residual {:.1e}.",
                s.solver,
                l.iteration,
                secs(l.seconds),
                l.residual
            )),
            (None, None) => out.push(format!("{} needed no iteration.", s.solver)),
        }
    }
    out.join(" ")
}

/// "`label` ≤ t is reached first by …", or that no run reached it (and whether the
/// reference's own error bar `bar` allows resolving that level at all).
fn first_to_reach(
    runs: &[&Run],
    names: &[String],
    label: &str,
    metric: fn(&Run) -> f64,
    t: f64,
    bar: f64,
) -> String {
    let mut reached: Vec<(String, f64)> = names
        .iter()
        .filter_map(|n| {
            runs.iter()
                .filter(|r| series_name(r) == *n && metric(r) <= t)
                .map(|r| r.seconds)
                .fold(None, |b: Option<f64>, x| Some(b.map_or(x, |b| b.min(x))))
                .map(|x| (n.clone(), x))
        })
        .collect();
    reached.sort_by(|a, b| a.1.total_cmp(&b.1));
    let caveat = if t < 3.0 * bar {
        format!(
            " (the reference's own {label} error bar is {bar:.1e}: this level is within its noise)"
        )
    } else {
        String::new()
    };
    if reached.is_empty() {
        format!("No method reaches {label} ≤ {t:.0e} within the budget{caveat}.")
    } else {
        let list: Vec<String> = reached
            .iter()
            .map(|(n, x)| format!("{n} in {}", secs(*x)))
            .collect();
        format!(
            "{label} ≤ {t:.0e} is reached first by {} (all: {}){caveat}.",
            reached[0].0,
            list.join(", ")
        )
    }
}

/// Seconds with three significant digits.
fn secs(x: f64) -> String {
    if x >= 0.1 {
        format!("{x:.3} s")
    } else {
        format!("{x:.2e} s")
    }
}

/// Cores and CPU model of this machine (the model from `/proc/cpuinfo` where there is one).
pub fn machine() -> String {
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!(
        "{cores} cores, {model}, {} {}",
        std::env::consts::OS,
        std::env::consts::ARCH
    )
}
