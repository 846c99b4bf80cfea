//! The residual pass of a hierarchical bake: every leaf's radiosity checked against one
//! bounce of accurate transport, which gives each leaf an error bar.
//!
//! At `S` stratified points `y` on leaf `ℓ` (Owen-scrambled Sobol points uniform on it), the
//! irradiance `H(y)` is gathered as the full final gather gathers it at a pixel: the direct
//! light from the emitters' exact form factors and shadow rays (`render::direct`), the
//! indirect light from `N` cosine rays that bring the solution's reflected radiosity `B − E`
//! of the leaves they hit (`render::indirect`). Then
//!
//! - `G_ℓ = E_ℓ + ρ_ℓ · mean_y H(y)`: one Jacobi step of the radiosity equation with accurate
//!   transport from the hierarchy's solution;
//! - `σ_G`: its sampling error, `ρ · sd_y(H) / √S` (the spread over the points includes the
//!   rays' and the light's variance within the leaf: an upper estimate for stratified points);
//! - `r = G − B`, the residual. Since the true radiosity solves `B* = E + ρ K* B*` and
//!   `G = E + ρ K* B`, the error of the solution solves `B* − B = ρ K* (B* − B) + r`, so
//!   `d = (I − ρ K)⁻¹ r`, with `K` the hierarchy's own gather and push-pull on its links,
//!   estimates `B* − B` (its first term, `r`, with the accurate transport; only the tail of
//!   further bounces uses the links);
//! - `σ_d = √(σ_G² + (ρ K σ_G)²)`: the noise of `d`. The residuals' noise is independent
//!   between leaves, so through `(I − ρ K)⁻¹` it adds in quadrature and shrinks: a leaf's
//!   own term, and one bounce of its neighbours' added by magnitudes (an upper estimate of
//!   their quadrature sum); further bounces spread it thinner still.
//!
//! The leaf's bar is then `√(d² + σ_d²)` around `B` (what the hierarchy solved): `d` is the
//! error itself to first order, `σ_d` how well it is known.

use std::time::Instant;

use rayon::prelude::*;

use crate::hierarchical::{GatherOperator, Solution};
use crate::raytrace::Tracer;
use crate::render::direct::DirectLight;
use crate::render::indirect::IndirectLight;
use crate::sampling::{sobol2, stream_seed, PolygonSampler};
use crate::scene::Scene;
use crate::solve::Operator;

/// Residual passes a hierarchical bake runs by default. Measured against the path tracer
/// (docs/hierarchical.md, "Bake's default"): two passes bring the Cornell box's median 32×32
/// block from 4.6 % to 0.2–0.4 % and the 50,200-face interior's mean from 1.023 to 1.007; a
/// third changes the leaves by less than their bar (the second's contraction is about 0.4).
pub const DEFAULT_RESIDUAL_PASSES: usize = 2;

/// How many points per leaf and rays per point the residual pass gathers with, and how many
/// times its correction is applied.
///
/// By default two passes correct the leaves ([`DEFAULT_RESIDUAL_PASSES`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ResidualSettings {
    /// Residual passes whose correction `d` is added to the leaves' radiosity (0: the
    /// hierarchy's `B` is kept, one pass gives its bar when a bar is wanted).
    pub passes: usize,
    /// Stratified points per leaf (at least 2, for the spread).
    pub points: u32,
    /// Cosine rays per point for the indirect light.
    pub bounce_rays: u32,
    /// Shadow rays per emitter and point for the direct light.
    pub shadow_rays: u32,
}

impl Default for ResidualSettings {
    fn default() -> Self {
        ResidualSettings {
            passes: DEFAULT_RESIDUAL_PASSES,
            points: 8,
            bounce_rays: 16,
            shadow_rays: 4,
        }
    }
}

/// What the residual pass found, per leaf in [`Solution::leaves`] order.
pub struct LeafCheck {
    /// `G`: the leaf's radiosity after one bounce of accurate transport.
    pub gathered: Vec<[f64; 3]>,
    /// `d = (I − ρ K)⁻¹ (G − B)`: the estimated error of the hierarchy's `B`.
    pub correction: Vec<[f64; 3]>,
    /// `σ_d`: how well `d` is known (sampling).
    pub noise: Vec<[f64; 3]>,
    /// Iterations of the propagation through the links.
    pub iterations: usize,
    pub seconds: f64,
}

impl LeafCheck {
    /// Per leaf, the systematic part of the error of the radiosity the pass checked,
    /// `√max(d² − σ_d², 0)` (`d²` holds its own noise `σ_d²` on average), scaled by `c`.
    fn systematic(&self, c: f64) -> Vec<[f64; 3]> {
        self.correction
            .iter()
            .zip(&self.noise)
            .map(|(d, s)| [0, 1, 2].map(|k| c * (d[k] * d[k] - s[k] * s[k]).max(0.0).sqrt()))
            .collect()
    }

    /// Per leaf, signed, `c d`: the error expected to remain after the last correction `d`.
    /// Not stripped of its noise per leaf: an error shared by many leaves but below each
    /// one's noise (links that carry a face's light a little short) survives the gather's
    /// mean over many leaves, where the noise cancels.
    fn trend(&self, c: f64) -> Vec<[f64; 3]> {
        self.correction.iter().map(|d| d.map(|v| c * v)).collect()
    }

    /// `Σ A · max(d² − σ_d², 0)` over leaves of area `area` and channels: the squared size
    /// of the correction without its noise.
    fn signal(&self, area: &[f64]) -> f64 {
        self.correction
            .iter()
            .zip(&self.noise)
            .zip(area)
            .map(|((d, s), a)| {
                a * (0..3)
                    .map(|k| (d[k] * d[k] - s[k] * s[k]).max(0.0))
                    .sum::<f64>()
            })
            .sum()
    }
}

/// The leaves' radiosity after the residual passes, and its error bar in two parts.
pub struct Corrected {
    /// Per leaf: `B` plus every applied pass's correction.
    pub b: Vec<[f64; 3]>,
    /// Per leaf: the systematic part of the error of `b` (smooth, shared by neighbours).
    pub systematic: Vec<[f64; 3]>,
    /// Per leaf: the sampling part (independent between leaves).
    pub noise: Vec<[f64; 3]>,
    /// Per leaf, signed: the error `b` is still expected to have, `c d` (the last correction
    /// scaled by the contraction). What a gather averages over many leaves keeps its sign,
    /// so that errors of opposite sign cancel there as the true errors do.
    pub trend: Vec<[f64; 3]>,
    /// Passes run (one, only measuring, when none is applied).
    pub passes: usize,
    /// The measured contraction of the last correction (1 with fewer than two passes): the
    /// error left is taken as `c` times that correction (so `trend`'s noise is `c` times
    /// `noise`). The geometric tail `c / (1 − c)` of every correction still to come was
    /// tried: it made the Cornell box's median 32×32 bar 3.4× its median error (2.4× with
    /// `c`), and it has no value where `c` is measured near 1.
    pub contraction: f64,
    pub seconds: f64,
}

impl Corrected {
    /// The whole error bar of `b` per leaf: both parts in quadrature.
    pub fn bar(&self) -> Vec<[f64; 3]> {
        self.systematic
            .iter()
            .zip(&self.noise)
            .map(|(a, b)| [0, 1, 2].map(|c| libm::hypot(a[c], b[c])))
            .collect()
    }
}

/// Runs `settings.passes` residual passes over the leaves, each adding its correction to
/// `leaf_b` ([`check_leaves`] for the arguments), or one pass that only measures when
/// `passes` is 0.
///
/// The bar, in two parts. With no correction applied: the systematic part is the
/// correction without its noise, `√max(d² − σ_d², 0)`, the sampling part `σ_d`. Each
/// applied pass solves for the error with the links' `(I − ρ K)⁻¹` where the true operator
/// is `(I − ρ K*)⁻¹`, so the error left after it is about `c d`, `c` the contraction of the
/// iteration, measured from the last two passes' corrections without their noise,
/// `c² = Σ A max(d_P² − σ_P², 0) / Σ A max(d_{P−1}² − σ_{P−1}², 0)` (at most 1; 1 with one
/// pass); the systematic part is then `c √max(d_P² − σ_P², 0)` and the sampling part the
/// noise the last correction brought, `σ_P`.
#[allow(clippy::too_many_arguments)]
pub fn correct_leaves(
    scene: &Scene,
    solution: &Solution,
    leaves: &Scene,
    leaf_tracer: &Tracer,
    mut leaf_b: Vec<[f64; 3]>,
    settings: &ResidualSettings,
    seed: u64,
) -> Corrected {
    let start = Instant::now();
    let run = |b: &[[f64; 3]], pass: usize| {
        let seed = seed.wrapping_add(pass as u64);
        check_leaves(scene, solution, leaves, leaf_tracer, b, settings, seed)
    };
    let area: Vec<f64> = leaves.patches.iter().map(|p| p.area).collect();
    let (mut last, mut contraction) = (f64::NAN, 1.0);
    let mut check = run(&leaf_b, 0);
    for pass in 0..settings.passes {
        if pass > 0 {
            check = run(&leaf_b, pass);
        }
        for (b, d) in leaf_b.iter_mut().zip(&check.correction) {
            for c in 0..3 {
                b[c] += d[c];
            }
        }
        let now = check.signal(&area);
        if last > 0.0 {
            contraction = (now / last).sqrt().clamp(0.0, 1.0);
        }
        last = now;
    }
    Corrected {
        b: leaf_b,
        systematic: check.systematic(contraction),
        trend: check.trend(contraction),
        noise: check.noise.clone(),
        passes: settings.passes.max(1),
        contraction,
        seconds: start.elapsed().as_secs_f64(),
    }
}

/// Runs the residual pass over the leaves of `solution` (`leaves` and `leaf_b` from
/// [`Solution::leaf_scene`] of `scene`, `leaf_tracer` built from `leaves`).
pub fn check_leaves(
    scene: &Scene,
    solution: &Solution,
    leaves: &Scene,
    leaf_tracer: &Tracer,
    leaf_b: &[[f64; 3]],
    settings: &ResidualSettings,
    seed: u64,
) -> LeafCheck {
    let start = Instant::now();
    let order = solution.leaves();
    let seed = seed ^ RESIDUAL_SEED;
    let owner = order
        .iter()
        .map(|&e| solution.elements.items[e].face)
        .collect();
    let light = DirectLight::lighting(scene, owner, settings.shadow_rays, seed);
    let reflected: Vec<[f64; 3]> = leaves
        .patches
        .iter()
        .zip(leaf_b)
        .map(|(p, b)| [0, 1, 2].map(|c| b[c] - std::f64::consts::PI * f64::from(p.emission[c])))
        .collect();
    let bounce = IndirectLight::new(&reflected, (&[], &[]), settings.bounce_rays, seed);
    let points = settings.points.max(2);
    let gathered: Vec<([f64; 3], [f64; 3])> = (0..order.len())
        .into_par_iter()
        .map(|k| {
            let el = &solution.elements.items[order[k]];
            if !el.open {
                return (leaf_b[k], [0.0; 3]);
            }
            gather_leaf(
                leaves,
                leaf_tracer,
                &light,
                &bounce,
                k,
                &el.corners,
                points,
                seed,
            )
        })
        .collect();
    let residual: Vec<[f64; 3]> = gathered
        .iter()
        .zip(leaf_b)
        .map(|((g, _), b)| [0, 1, 2].map(|c| g[c] - b[c]))
        .collect();
    let sigma: Vec<[f64; 3]> = gathered.iter().map(|(_, s)| *s).collect();
    let op = operator(solution);
    let (correction, iterations) = propagate(&op, solution, &order, &residual);
    let spread = one_bounce(&op, solution, &order, &sigma);
    let noise = sigma
        .iter()
        .zip(&spread)
        .map(|(s, k)| [0, 1, 2].map(|c| (s[c] * s[c] + k[c] * k[c]).sqrt()))
        .collect();
    LeafCheck {
        gathered: gathered.into_iter().map(|(g, _)| g).collect(),
        correction,
        noise,
        iterations,
        seconds: start.elapsed().as_secs_f64(),
    }
}

/// Keeps the residual pass's streams apart from the render's.
const RESIDUAL_SEED: u64 = 0x05EE_D0F1_EAFC_4EC0;

/// `G` and `σ_G` of leaf `k` (corners `corners`) from `points` stratified points.
#[allow(clippy::too_many_arguments)]
fn gather_leaf(
    leaves: &Scene,
    tracer: &Tracer,
    light: &DirectLight,
    bounce: &IndirectLight,
    k: usize,
    corners: &[glam::Vec3],
    points: u32,
    seed: u64,
) -> ([f64; 3], [f64; 3]) {
    let patch = &leaves.patches[k];
    let sampler = PolygonSampler::new(corners);
    let point_seed = stream_seed(seed, k as u64, 0, 0);
    let (mut sum, mut sum2) = ([0.0f64; 3], [0.0f64; 3]);
    for i in 0..points {
        let y = sampler.sample(sobol2(i, 0, point_seed));
        let h = light.at(leaves, tracer, k as u32, y, patch.normal, k as u64, i);
        let b = bounce.at(leaves, tracer, y, patch.normal, (k as u64, u64::from(i)));
        for c in 0..3 {
            let v = h.value[c] + b.value[c];
            sum[c] += v;
            sum2[c] += v * v;
        }
    }
    let m = f64::from(points);
    let pi = std::f64::consts::PI;
    let mut g = [0.0; 3];
    let mut s = [0.0; 3];
    for c in 0..3 {
        let rho = f64::from(patch.reflectance[c]);
        let mean = sum[c] / m;
        let var = ((sum2[c] / m - mean * mean) * m / (m - 1.0)).max(0.0);
        g[c] = pi * f64::from(patch.emission[c]) + rho * pi * mean;
        s[c] = rho * pi * (var / m).sqrt();
    }
    (g, s)
}

/// The hierarchy's gather and push-pull `K` on its links.
fn operator(solution: &Solution) -> GatherOperator<'_> {
    GatherOperator {
        links: &solution.links,
        elements: &solution.elements,
        clusters: &solution.clusters,
        faces: &solution.faces,
    }
}

/// Per element, channels interleaved: the leaves' values (in `order`) and every inner
/// element the area-weighted mean of its children.
fn element_vector(solution: &Solution, order: &[usize], leaf: &[[f64; 3]]) -> Vec<f64> {
    let items = &solution.elements.items;
    let mut x = vec![[0.0f64; 3]; items.len()];
    for (&e, v) in order.iter().zip(leaf) {
        x[e] = *v;
    }
    pull_up(solution, &mut x);
    x.into_iter().flatten().collect()
}

/// Sets every inner element to the area-weighted mean of its children (children are stored
/// after their parents).
fn pull_up(solution: &Solution, x: &mut [[f64; 3]]) {
    let items = &solution.elements.items;
    for e in (0..items.len()).rev() {
        let el = &items[e];
        if el.is_leaf() {
            continue;
        }
        let (mut sum, mut area) = ([0.0f64; 3], 0.0f64);
        for c in el.children() {
            let a = items[c].area;
            area += a;
            for k in 0..3 {
                sum[k] += a * x[c][k];
            }
        }
        x[e] = sum.map(|s| if area > 0.0 { s / area } else { 0.0 });
    }
}

/// `ρ K x` at the leaves, for leaf values `leaf`.
fn reflect(
    op: &GatherOperator,
    solution: &Solution,
    order: &[usize],
    leaf: &[[f64; 3]],
) -> Vec<[f64; 3]> {
    let x = element_vector(solution, order, leaf);
    let mut out = vec![0.0; x.len()];
    op.apply(&x, &mut out);
    order
        .iter()
        .map(|&e| {
            let rho = solution.faces.rho[solution.elements.items[e].face as usize];
            [0, 1, 2].map(|c| rho[c] * out[3 * e + c])
        })
        .collect()
}

/// `ρ K |s|` at the leaves: one bounce of `s` through the links.
fn one_bounce(
    op: &GatherOperator,
    solution: &Solution,
    order: &[usize],
    s: &[[f64; 3]],
) -> Vec<[f64; 3]> {
    reflect(op, solution, order, s)
}

/// Most iterations of the propagation, and the step it stops at, relative to `max |r|`.
const MAX_PROPAGATION: usize = 500;
const PROPAGATION_TOL: f64 = 1e-4;

/// `(I − ρ K)⁻¹ r` at the leaves by Jacobi (`d ← r + ρ K d`), with its iterations.
fn propagate(
    op: &GatherOperator,
    solution: &Solution,
    order: &[usize],
    r: &[[f64; 3]],
) -> (Vec<[f64; 3]>, usize) {
    let scale = r.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut d = r.to_vec();
    for k in 0..MAX_PROPAGATION {
        let kd = reflect(op, solution, order, &d);
        let mut step = 0.0f64;
        for ((di, ri), ki) in d.iter_mut().zip(r).zip(&kd) {
            for c in 0..3 {
                let next = ri[c] + ki[c];
                step = step.max((next - di[c]).abs());
                di[c] = next;
            }
        }
        if step.is_nan() || step <= PROPAGATION_TOL * scale {
            return (d, k + 1);
        }
    }
    (d, MAX_PROPAGATION)
}

/// Per input face of `solution`: the area-weighted mean of its leaves' `leaf` values (in
/// [`Solution::leaves`] order).
pub fn face_means(solution: &Solution, leaf: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let order = solution.leaves();
    let x = element_vector(solution, &order, leaf);
    x.chunks_exact(3)
        .take(solution.faces.e.len())
        .map(|c| [c[0], c[1], c[2]])
        .collect()
}
