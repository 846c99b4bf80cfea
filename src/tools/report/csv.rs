//! `runs.csv` and `solver-history.csv`: the report's numbers, one row per run or iteration.

use std::io::{self, Write};

use super::{Run, SolverHistory};

/// Header of `runs.csv`.
pub const RUNS_HEADER: &str = "method,parameter,value,points,seconds,rays,f_max,f_rms,\
f_area_weighted,b_max_rel,b_area_weighted_rel,stderr_rms,error_rms,residual";

/// Writes one row per run (empty cells where a value does not exist).
pub fn write_runs(w: &mut dyn Write, runs: &[Run]) -> io::Result<()> {
    writeln!(w, "{RUNS_HEADER}")?;
    for r in runs {
        let e = &r.errors;
        let cells = [
            e.f_max,
            e.f_rms,
            e.f_area_weighted,
            e.b_max_rel,
            e.b_area_weighted_rel,
            e.stderr_rms,
            e.error_rms,
            r.residual,
        ];
        let cells: Vec<String> = cells.iter().map(|&x| opt(x)).collect();
        writeln!(
            w,
            "{},{},{},{},{:e},{},{}",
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
            cells.join(",")
        )?;
    }
    Ok(())
}

/// Writes `solver,iteration,residual,seconds` for every recorded iteration.
pub fn write_history(w: &mut dyn Write, solvers: &[SolverHistory]) -> io::Result<()> {
    writeln!(w, "solver,iteration,residual,seconds")?;
    for s in solvers {
        for r in &s.history {
            writeln!(
                w,
                "{},{},{},{}",
                s.solver, r.iteration, r.residual, r.seconds
            )?;
        }
    }
    Ok(())
}

fn opt(x: f64) -> String {
    if x.is_finite() {
        format!("{x:e}")
    } else {
        String::new()
    }
}

/// Header of `image-runs.csv`.
pub const IMAGE_RUNS_HEADER: &str = "method,parameter,value,elements,seconds,lit_pixels,\
pixel_rms_rel,pixel_excess_rel,median_block,worst_block,ratio";

/// Writes the reference's row (`pathtrace`, `spp`: its errors are its own noise floor, the
/// values an exact image would measure), then one row per bake of the image panel.
pub fn write_image_runs(w: &mut dyn Write, panel: &super::ImagePanel) -> io::Result<()> {
    writeln!(w, "{IMAGE_RUNS_HEADER}")?;
    let r = &panel.reference;
    writeln!(
        w,
        "pathtrace,spp,{},,{:e},{},{},,{},,",
        r.spp,
        r.traced.seconds,
        r.floor.lit_pixels,
        opt(r.floor.pixel_rms_rel),
        opt(r.floor.median_block)
    )?;
    for run in &panel.runs {
        let e = &run.errors;
        let cells: Vec<String> = [
            e.pixel_rms_rel,
            e.pixel_excess_rel,
            e.median_block,
            e.worst_block,
            e.ratio,
        ]
        .iter()
        .map(|&x| opt(x))
        .collect();
        writeln!(
            w,
            "{},{},{},{},{:e},{},{}",
            run.method.name(),
            run.method.parameter(),
            run.value,
            run.elements,
            run.seconds,
            e.lit_pixels,
            cells.join(",")
        )?;
    }
    Ok(())
}
