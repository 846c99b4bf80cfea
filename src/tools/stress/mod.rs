//! The accuracy stress suite: extreme scenes with exact answers, run through the engine.
//!
//! Every case pairs a scene built in [`scenes`] with an exact value from a closed form
//! (`exact`, Howell's catalogue) or a conservation law (the furnace `B = e/(1 − ρ)`), and
//! reports the estimate, its error bar and the error in error-bar units. A form factor case
//! passes when `|error| ≤ 3σ + 2·10⁻⁷|exact|`; the second term is the f32 geometry floor
//! (corners rounded to 2⁻²⁴ relative move F by a few 10⁻⁸, ARCHITECTURE.md §2). A furnace case
//! passes at 10⁻⁶ relative; see `furnace`.

pub(crate) mod exact;
mod furnace;
pub mod scenes;

use crate::formfactor::{build_estimator, EstimatorError, EstimatorSettings, Method};
use crate::raytrace::{EmbreeError, Tracer};
use crate::scene::Scene;

pub use furnace::{furnace, solve_choosing, two_box_range, FurnaceResult};

/// One line of the stress table.
#[derive(Clone, Debug, PartialEq)]
pub struct StressRow {
    pub case: String,
    pub method: String,
    pub exact: f64,
    pub estimate: f64,
    /// Error bar (standard error, or the quadrature's error estimate; for solves the
    /// tolerance used).
    pub stderr: f64,
    /// `(estimate − exact) / stderr`.
    pub sigmas: f64,
    pub pass: bool,
    /// What else the case reports (e.g. which solver converged).
    pub note: String,
}

/// Why the suite could not run.
#[derive(Debug, thiserror::Error)]
pub enum StressError {
    #[error(transparent)]
    Embree(#[from] EmbreeError),
    #[error(transparent)]
    Estimator(#[from] EstimatorError),
    #[error(transparent)]
    Solve(#[from] crate::solve::SolveError),
}

/// Relative floor of the pass test for form factors (f32 geometry).
pub const GEOMETRY_FLOOR: f64 = 2e-7;

/// The pass rule for form factors: within three error bars plus the geometry floor.
pub fn within(exact: f64, estimate: f64, stderr: f64) -> bool {
    (estimate - exact).abs() <= 3.0 * stderr + GEOMETRY_FLOOR * exact.abs()
}

/// Estimates `F_ij` of `scene` with `method` and turns it into a row against `exact`.
pub fn form_factor_row(
    case: &str,
    scene: &Scene,
    (i, j): (usize, usize),
    exact: f64,
    method: Method,
    settings: &EstimatorSettings,
) -> Result<StressRow, StressError> {
    let tracer = Tracer::new(scene)?;
    let est = build_estimator(method, scene, &tracer, settings)?;
    let e = est.estimate(i, j);
    let sigmas = if e.stderr > 0.0 {
        (e.value - exact) / e.stderr
    } else if e.value == exact {
        0.0
    } else {
        f64::INFINITY
    };
    Ok(StressRow {
        case: case.to_string(),
        method: method.to_string(),
        exact,
        estimate: e.value,
        stderr: e.stderr,
        sigmas,
        pass: within(exact, e.value, e.stderr) && e.value.is_finite(),
        note: format!("{} rays", e.rays),
    })
}

/// The form factor cases: (name, scene, pair, exact value).
pub fn form_factor_cases() -> Vec<(String, Scene, (usize, usize), f64)> {
    use exact::{parallel_rectangles as c11, perpendicular_rectangles as c14};
    let mut cases = Vec::new();
    for (label, h) in [("1:1", 1.0f32), ("1:100", 1e-2), ("1:10^4", 1e-4)] {
        let s = scenes::perpendicular(1.0, h, 1.0);
        let h = h as f64;
        cases.push((
            format!("touching ⟂ {label}, big→small"),
            s.clone(),
            (0, 1),
            c14(1.0, h, 1.0),
        ));
        cases.push((
            format!("touching ⟂ {label}, small→big"),
            s,
            (1, 0),
            c14(h, 1.0, 1.0),
        ));
    }
    for (label, c) in [("1e-3", 1e-3f32), ("1e-6", 1e-6)] {
        let s = scenes::parallel(1.0, 1.0, c);
        cases.push((
            format!("parallel plates gap {label}"),
            s,
            (0, 1),
            c11(1.0, 1.0, c as f64),
        ));
    }
    let base = scenes::perpendicular(1.0, 0.5, 1.0);
    for (label, k) in [("1e-4", 1e-4f32), ("1e4", 1e4)] {
        let s = scenes::scaled(&base, k);
        cases.push((
            format!("touching ⟂ 1:2 scaled {label}"),
            s,
            (0, 1),
            c14(1.0, 0.5, 1.0),
        ));
    }
    let s = scenes::parallel(1.0, 1e-3, 1e-2);
    cases.push((
        "parallel slivers 1:1000".into(),
        s,
        (0, 1),
        c11(1.0, 1e-3, 1e-2),
    ));
    let s = scenes::perpendicular(1e-3, 1.0, 1.0);
    cases.push((
        "touching ⟂ sliver 1:1000".into(),
        s,
        (0, 1),
        c14(1e-3, 1.0, 1.0),
    ));
    cases
}

/// Runs every case: form factors with `auto`, `projected` and `solid-angle` at `samples`,
/// then the furnace and emission-range solves and the emitter facing away.
pub fn run_suite(samples: u32, seed: u64) -> Result<Vec<StressRow>, StressError> {
    let settings = EstimatorSettings::new(samples, seed);
    let mut rows = Vec::new();
    for (name, scene, pair, exact) in form_factor_cases() {
        for m in [Method::Auto, Method::Projected, Method::SolidAngle] {
            rows.push(form_factor_row(&name, &scene, pair, exact, m, &settings)?);
        }
    }
    for rho in [0.99, 0.999, 0.9999] {
        rows.push(furnace(rho)?.row());
    }
    rows.extend(two_box_range()?);
    rows.push(facing_away()?);
    Ok(rows)
}

/// An emitter facing away from everything: its row and column of F are zero, the solve is
/// finite, and it keeps exactly its own emission while the rest stay dark.
fn facing_away() -> Result<StressRow, StressError> {
    let scene = scenes::emitter_facing_away();
    let tracer = Tracer::new(&scene)?;
    let est = build_estimator(
        Method::Auto,
        &scene,
        &tracer,
        &EstimatorSettings::new(256, 0),
    )?;
    let (m, _) = crate::formfactor::compute(&scene, est.as_ref(), &|| {});
    let total: f64 = m.row_sum(0) + (1..m.n()).map(|i| m.get(i, 0) as f64).sum::<f64>();
    let (b, solver) = solve_choosing(&scene, &m, 1e-12)?;
    let finite = b.iter().all(|v| v.is_finite());
    let e = std::f64::consts::PI * scene.patches[0].emission[0] as f64;
    let dark = b[1..].iter().all(|&v| v == 0.0);
    Ok(StressRow {
        case: "emitter facing away (its F row + column)".into(),
        method: "auto".into(),
        exact: 0.0,
        estimate: total,
        stderr: 0.0,
        sigmas: 0.0,
        pass: total == 0.0 && finite && b[0] == e && dark,
        note: format!(
            "{solver}; B finite: {finite}, B_emitter = E: {}, rest dark: {dark}",
            b[0] == e
        ),
    })
}

/// The table as Markdown.
pub fn markdown(rows: &[StressRow]) -> String {
    let mut s = String::from(
        "| case | method | exact | estimate | error bar | error / bar | pass | note |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {:.9e} | {:.9e} | {:.3e} | {:.2} | {} | {} |\n",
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
    s
}

/// The table as CSV.
pub fn csv(rows: &[StressRow]) -> String {
    let mut s = String::from("case,method,exact,estimate,stderr,sigmas,pass,note\n");
    for r in rows {
        s += &format!(
            "\"{}\",{},{:e},{:e},{:e},{},{},\"{}\"\n",
            r.case, r.method, r.exact, r.estimate, r.stderr, r.sigmas, r.pass, r.note
        );
    }
    s
}
