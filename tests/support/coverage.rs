//! Coverage and σ-ratio of the error bars of entries, row sums and radiosity against the
//! exact values of [`super::exact`], over seeds.
//!
//! A *trial* is one value with its reported error bar `σ` and its true error `e` (value minus
//! the closed form). It *misses* when `|e| > 3σ`; coverage is the share that does not. The
//! *σ-ratio* is RMS bar over RMS error, taken per *group* (one entry, one row or one patch's B,
//! over the seeds) and combined as `1/√(mean_g Σe²/Σσ²)`, so that every group weighs the same
//! whatever the size of its values: 1 for calibrated bars, above for inflated ones. A
//! group's *bias* is its summed error over its summed variance, `|Σe| / √(Σσ²)`: about
//! normal with unit spread for an unbiased estimator with honest bars over independent seeds,
//! and large for a systematic error (or a wrong closed form) that coverage alone dilutes
//! among the other groups.

use std::collections::BTreeMap;
use std::ops::Range;

use radiosity::formfactor::hemicube::Weighting;
use radiosity::formfactor::{
    build_estimator, compute_hemicube, compute_rows_keeping, EstimatorSettings, FormFactorMatrix,
    HemicubeOptions, Method,
};
use radiosity::raytrace::Tracer;
use radiosity::scene::Scene;
use radiosity::solve::{uncertainty, GaussSeidel, SolveParams, Solver, System};

use super::exact::Exact;

/// `|err| ≤ tol`, false for a NaN error or tolerance (which counts as a miss).
fn within(err: f64, tol: f64) -> bool {
    err.abs() <= tol
}

/// A bar below this claims an exact value (up to the f32 rounding of the entries).
const EXACT: f64 = 1e-6;

/// The estimator under test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Under {
    Method(Method),
    /// Hemicubes of this resolution at `samples` rotated points per patch.
    Hemicube(u32),
}

impl std::fmt::Display for Under {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Under::Method(m) => write!(f, "{m}"),
            Under::Hemicube(r) => write!(f, "hemicube R = {r}"),
        }
    }
}

impl Under {
    /// Whether the scene's bars are claimed to hold: not the area estimator's on touching
    /// patches (infinite second moment, [`Exact::touching`]).
    pub fn valid_on(&self, s: &Exact) -> bool {
        !(s.touching && *self == Under::Method(Method::Area))
    }

    /// Whether `(i, j)` of `s` is sampled: `projected` (control variate) and `auto` are
    /// exact on a pair with nothing between its patches.
    fn samples(&self, s: &Exact, i: usize, j: usize) -> bool {
        match self {
            Under::Method(Method::Projected | Method::Auto) => s.occluded.contains(&(i, j)),
            _ => true,
        }
    }

    /// The matrix of `s` at `samples` and `seed`, keeping the replicates.
    pub fn matrix(&self, s: &Exact, tracer: &Tracer, samples: u32, seed: u64) -> FormFactorMatrix {
        match *self {
            Under::Method(m) => {
                let settings = EstimatorSettings::new(samples, seed);
                let est = build_estimator(m, &s.scene, tracer, &settings).expect("estimator");
                compute_rows_keeping(&s.scene, est.as_ref(), None, true, &|| {}).0
            }
            Under::Hemicube(resolution) => {
                let options = HemicubeOptions {
                    resolution,
                    samples,
                    weighting: Weighting::Delta,
                    rotate: true,
                    seed,
                };
                compute_hemicube(&s.scene, &options, &|| {})
                    .expect("hemicube")
                    .0
            }
        }
    }

    /// Only the rows `rows` of `scene` (the others left empty) at `samples` and `seed`.
    pub fn rows_of(
        &self,
        scene: &Scene,
        tracer: &Tracer,
        rows: &[usize],
        samples: u32,
        seed: u64,
    ) -> FormFactorMatrix {
        let mut settings = EstimatorSettings::new(samples, seed);
        let method = match *self {
            Under::Method(m) => m,
            Under::Hemicube(resolution) => {
                settings.hemicube = HemicubeOptions {
                    resolution,
                    samples,
                    weighting: Weighting::Delta,
                    rotate: true,
                    seed,
                };
                Method::Hemicube
            }
        };
        let est = build_estimator(method, scene, tracer, &settings).expect("estimator");
        let skip: Vec<bool> = (0..scene.patches.len())
            .map(|i| rows.binary_search(&i).is_err())
            .collect();
        compute_rows_keeping(scene, est.as_ref(), Some(&skip), false, &|| {}).0
    }
}

/// Trials of one kind (entries, rows or B).
#[derive(Clone, Debug, Default)]
pub struct Tally {
    pub trials: usize,
    pub misses: usize,
    /// Per group: Σσ², Σe², Σe.
    groups: BTreeMap<String, (f64, f64, f64)>,
}

impl Tally {
    pub fn add(&mut self, group: String, err: f64, bar: f64) {
        self.trials += 1;
        self.misses += usize::from(!within(err, 3.0 * bar));
        let g = self.groups.entry(group).or_default();
        g.0 += bar * bar;
        g.1 += err * err;
        g.2 += err;
    }

    /// [`Tally::add`] against a reference with its own standard error `ref_se`: the trial
    /// misses beyond 3 bars of both combined, and the reference's variance is taken out of the
    /// squared error (what is left estimates the squared error of the value alone).
    pub fn add_against(&mut self, group: String, err: f64, bar: f64, ref_se: f64) {
        self.trials += 1;
        self.misses += usize::from(!within(err, 3.0 * bar.hypot(ref_se)));
        let g = self.groups.entry(group).or_default();
        g.0 += bar * bar;
        g.1 += err * err - ref_se * ref_se;
        g.2 += err;
    }

    /// Share of trials within 3 bars (NaN with none).
    pub fn coverage(&self) -> f64 {
        1.0 - self.misses as f64 / self.trials as f64
    }

    /// `1/√(mean_g Σe²/Σσ²)` (module doc).
    pub fn sigma_ratio(&self) -> f64 {
        let inv: f64 = self.groups.values().map(|(b, e, _)| e / b).sum::<f64>();
        (self.groups.len() as f64 / inv).sqrt()
    }

    /// The σ-ratio of one group alone (`None` if it has no trial).
    pub fn group_ratio(&self, name: &str) -> Option<f64> {
        self.groups.get(name).map(|(b, e, _)| (b / e).sqrt())
    }

    /// The group with the largest bias `|Σe| / √(Σσ²)` (module doc), and that bias.
    pub fn largest_bias(&self) -> (String, f64) {
        self.groups
            .iter()
            .map(|(g, (b, _, e))| (g.clone(), e.abs() / b.sqrt()))
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .unwrap_or_default()
    }

    /// `coverage, σ-ratio (misses of trials)` for messages and tables.
    pub fn summary(&self) -> String {
        format!(
            "coverage {:.2} %, σ-ratio {:.2} ({} of {} beyond 3 bars)",
            100.0 * self.coverage(),
            self.sigma_ratio(),
            self.misses,
            self.trials
        )
    }
}

/// The trials of one estimator over scenes and seeds.
#[derive(Clone, Debug, Default)]
pub struct Tallies {
    pub entries: Tally,
    pub rows: Tally,
    pub b: Tally,
    /// Entries claimed exact (not sampled) that are off by more than 3 bars or whose bar is
    /// above 1e-6, and rows with a bar below 1e-6 off by more than 3 bars + 1e-6: each one
    /// described.
    pub exact_off: Vec<String>,
    /// Sampled pairs with an exact value above 0 left out of the matrix (no value, no bar).
    pub dropped: Vec<String>,
}

/// Runs `under` at `samples` over `seeds` on every scene it is valid on.
pub fn run(under: Under, scenes: &[Exact], samples: u32, seeds: Range<u64>) -> Tallies {
    let mut t = Tallies::default();
    for s in scenes.iter().filter(|s| under.valid_on(s)) {
        let tracer = Tracer::new(&s.scene).expect("embree");
        let n = s.f.len();
        let exact_b = s.radiosity();
        let sampled_any = (0..n).any(|i| (0..n).any(|j| i != j && under.samples(s, i, j)));
        let area = s.scene.areas();
        let rho: Vec<f64> = s.scene.reflectances().iter().map(|r| r[0]).collect();
        let e: Vec<f64> = s.scene.emitted_radiosity().iter().map(|r| r[0]).collect();
        // Where nothing is sampled the values do not depend on the seed: one is checked.
        let seeds = if sampled_any {
            seeds.clone()
        } else {
            seeds.start..seeds.end.min(seeds.start + 1)
        };
        for seed in seeds {
            let m = under.matrix(s, &tracer, samples, seed);
            for i in 0..n {
                let mut row_sampled = false;
                for j in (0..n).filter(|&j| j != i) {
                    let (v, bar) = m
                        .entry(i, j)
                        .map_or((0.0, 0.0), |e| (e.value as f64, e.stderr as f64));
                    let err = v - s.f[i][j];
                    if s.f[i][j] == 0.0 && v == 0.0 {
                        continue;
                    }
                    if under.samples(s, i, j) {
                        row_sampled = true;
                        if m.entry(i, j).is_none() {
                            t.dropped.push(format!("{} F{i}{j} seed {seed}", s.name));
                        }
                        t.entries.add(format!("{} F{i}{j}", s.name), err, bar);
                    } else if !(within(err, 3.0 * bar) && bar <= EXACT) {
                        t.exact_off.push(format!(
                            "{} F{i}{j} seed {seed}: {v} ± {bar:.1e}, exact {}",
                            s.name, s.f[i][j]
                        ));
                    }
                }
                let (err, bar) = (m.row_sum(i) - s.row_sum(i), m.row_sum_stderr(i));
                if row_sampled && bar >= EXACT {
                    t.rows.add(format!("{} row {i}", s.name), err, bar);
                } else if row_sampled && !within(err, 3.0 * bar + EXACT) {
                    // A row exact by construction (a hemicube in a closed box sees every
                    // pixel covered): its error is the entries' f32 rounding.
                    t.exact_off
                        .push(format!("{} row {i} seed {seed}: off by {err:.1e}", s.name));
                }
            }
            if sampled_any {
                let sys = System::new(&m, &area, &rho, &e);
                let b = GaussSeidel
                    .solve(&sys, &SolveParams::default(), &mut |_| {})
                    .expect("solves")
                    .b;
                let bar = uncertainty(&sys, &b);
                for i in 0..n {
                    t.b.add(format!("{} B{i}", s.name), b[i] - exact_b[i], bar[i]);
                }
            }
        }
    }
    t
}

/// The row sums of `rows` of `scene` by `under` at `samples` over `seeds`, against a
/// reference `(value, standard error)` per row ([`Tally::add_against`]), one group per row.
pub fn run_row_sums(
    under: Under,
    scene: &Scene,
    tracer: &Tracer,
    reference: &[(usize, f64, f64)],
    samples: u32,
    seeds: Range<u64>,
) -> Tally {
    let rows: Vec<usize> = reference.iter().map(|r| r.0).collect();
    let mut t = Tally::default();
    for seed in seeds {
        let m = under.rows_of(scene, tracer, &rows, samples, seed);
        for &(i, r, rse) in reference {
            t.add_against(
                format!("row {i}"),
                m.row_sum(i) - r,
                m.row_sum_stderr(i),
                rse,
            );
        }
    }
    t
}

/// Whether patch `i` touches a patch that is not in its plane (a vertex of one on an edge of
/// the other, to 1e-4 of the scene's size): there the area estimator's kernel has an
/// infinite second moment ([`Under::valid_on`]).
pub fn touches(scene: &Scene, i: usize) -> bool {
    let eps = 1e-4 * scene.scale();
    let near = |p: glam::Vec3, a: &[glam::Vec3]| {
        (0..a.len()).any(|k| {
            let (u, v) = (a[k], a[(k + 1) % a.len()]);
            let t = ((p - u).dot(v - u) / (v - u).length_squared()).clamp(0.0, 1.0);
            (u + (v - u) * t).distance(p) <= eps
        })
    };
    let pi = &scene.patches[i];
    scene.patches.iter().enumerate().any(|(j, pj)| {
        j != i
            && pi.normal.dot(pj.normal) < 0.999
            && (pi.vertices.iter().any(|&p| near(p, &pj.vertices))
                || pj.vertices.iter().any(|&p| near(p, &pi.vertices)))
    })
}
