//! Hemicube errors sorted by cause: every compared entry `(i, j)` gets one cause by a stated,
//! measurable rule, tried in this order (the first that holds wins):
//!
//! 1. **aliasing**: `j` covers fewer than [`ALIASING_PIXELS`] pixels of `i`'s hemicube. The
//!    count is `Ω_j / Ω_px`: `Ω_j` the solid angle of `j` (clipped to the hemisphere) from
//!    `i`'s centroid, `Ω_px = (2/R)² c³` the solid angle of one hemicube pixel in the direction
//!    of `j`'s centroid, `c` the largest of that direction's coordinates `|x|, |y|, z` in
//!    `i`'s frame (the cosine to the face it falls on).
//! 2. **visibility**: the Monte Carlo visible fraction `v_mc = F_mc / U_ij` (`U_ij` the exact
//!    unoccluded value, [`unoccluded_form_factor`], by the contour integral) differs from the
//!    hemicube's `v_hc = F_hc / P_ij` (`P_ij` the exact unoccluded point-to-patch value
//!    averaged over the hemicube's eye points: the centroid for one hemicube) by more than
//!    [`VISIBILITY_GAP`] and by more than `k σ_mc / U_ij` (noise).
//! 3. **proximity**: the centroids are closer than [`PROXIMITY`] times `i`'s diameter (the
//!    hemicube stands on `i`: a single point stands for it badly when `j` is that close).
//! 4. **resolution**: everything else (edge quantisation on the pixel grid).
//!
//! Per cause, [`cause_totals`] gives the count and `Σ A_i |ΔF_ij| / Σ A_i` over its entries
//! (the causes add up to `area_weighted_abs` of [`super::EntryErrors`]); [`with_cause`] builds
//! the matrix that takes only one cause's entries from the hemicube, whose solution measures
//! that cause's share of the radiosity error.

use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use super::EntryPair;
use crate::formfactor::{Entry, FormFactorMatrix, QuadratureOptions};
use crate::geometry::{point_to_patch, unoccluded_form_factor, with_clipped};
use crate::sampling::spherical::solid_angle;
use crate::scene::{Patch, Scene};

/// Fewer hemicube pixels than this: aliasing.
pub const ALIASING_PIXELS: f64 = 4.0;
/// Visible fractions further apart than this: visibility.
pub const VISIBILITY_GAP: f64 = 0.25;
/// Centroids closer than this many diameters of `i`: proximity.
pub const PROXIMITY: f64 = 2.0;

/// The cause of an entry's hemicube error.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Cause {
    Proximity,
    Visibility,
    Aliasing,
    Resolution,
}

impl Cause {
    pub const ALL: [Cause; 4] = [
        Cause::Proximity,
        Cause::Visibility,
        Cause::Aliasing,
        Cause::Resolution,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Cause::Proximity => "proximity",
            Cause::Visibility => "visibility",
            Cause::Aliasing => "aliasing",
            Cause::Resolution => "resolution",
        }
    }
}

/// What the rule measured for one entry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measures {
    /// `|c_i − c_j| / diameter(i)`.
    pub distance: f64,
    /// `v_mc` and `v_hc` (NaN where the unoccluded value is 0).
    pub visible_mc: f64,
    pub visible_hc: f64,
    /// Hemicube pixels `j` covers from `i`'s centroid.
    pub pixels: f64,
    pub cause: Cause,
}

/// The settings the rule needs: the hemicube's resolution and eye points, and `k`.
pub struct Rule<'a> {
    pub resolution: u32,
    /// Per patch, the hemicube eye points over it.
    pub eyes: &'a [Vec<DVec3>],
    /// The error-bar multiple of the visibility test's noise floor.
    pub k: f64,
}

/// Classifies every pair of `pairs` (from [`super::entry_pairs`] on `scene`'s patches).
pub fn classify(scene: &Scene, pairs: &[EntryPair], rule: &Rule) -> Vec<Measures> {
    let diameters: Vec<f64> = scene.patches.iter().map(diameter).collect();
    let quadrature = QuadratureOptions {
        rel_tol: 1e-5,
        ..QuadratureOptions::default()
    };
    pairs
        .par_iter()
        .map(|p| {
            let (pi, pj) = (&scene.patches[p.i as usize], &scene.patches[p.j as usize]);
            measure(
                pi,
                pj,
                diameters[p.i as usize],
                p,
                rule,
                &rule.eyes[p.i as usize],
                &quadrature,
            )
        })
        .collect()
}

fn measure(
    pi: &Patch,
    pj: &Patch,
    diameter_i: f64,
    p: &EntryPair,
    rule: &Rule,
    eyes: &[DVec3],
    quadrature: &QuadratureOptions,
) -> Measures {
    let (ci, cj) = (pi.centroid.as_dvec3(), pj.centroid.as_dvec3());
    let ni = pi.normal.as_dvec3();
    let corners: Vec<DVec3> = pj.vertices.iter().map(|v| v.as_dvec3()).collect();
    let nj = pj.normal.as_dvec3();
    let distance = ci.distance(cj) / diameter_i.max(f64::MIN_POSITIVE);
    let pixels = pixels_covered(pi, ci, &corners, cj, rule.resolution);
    let (u, _) = unoccluded_form_factor(pi, pj, quadrature);
    let point: f64 = eyes
        .iter()
        .map(|&x| point_to_patch(x, ni, &corners, nj))
        .sum::<f64>()
        / eyes.len().max(1) as f64;
    let frac = |f: f64, of: f64| if of > 0.0 { f / of } else { f64::NAN };
    let (visible_mc, visible_hc) = (frac(p.f_ref, u), frac(p.f_test, point));
    let sigma = if p.stderr_ref.is_finite() {
        p.stderr_ref
    } else {
        0.0
    };
    let gap = (visible_mc - visible_hc).abs();
    let cause = if pixels < ALIASING_PIXELS {
        Cause::Aliasing
    } else if gap > VISIBILITY_GAP && gap > rule.k * frac(sigma, u) {
        Cause::Visibility
    } else if distance < PROXIMITY {
        Cause::Proximity
    } else {
        Cause::Resolution
    };
    Measures {
        distance,
        visible_mc,
        visible_hc,
        pixels,
        cause,
    }
}

/// Largest distance between two corners of `p`.
fn diameter(p: &Patch) -> f64 {
    let v = &p.vertices;
    v.iter()
        .flat_map(|a| v.iter().map(move |b| a.as_dvec3().distance(b.as_dvec3())))
        .fold(0.0, f64::max)
}

/// `Ω_j / Ω_px` seen from `i`'s centroid `x` (see the module docs).
fn pixels_covered(pi: &Patch, x: DVec3, corners: &[DVec3], cj: DVec3, r: u32) -> f64 {
    let n = pi.normal.as_dvec3();
    let omega = with_clipped(corners, x, n, |c| {
        (1..c.len().saturating_sub(1))
            .map(|k| solid_angle(x, &[c[0], c[k], c[k + 1]]))
            .sum::<f64>()
    });
    let edge = (pi.vertices[1] - pi.vertices[0]).as_dvec3();
    let t = (edge - n * n.dot(edge))
        .try_normalize()
        .unwrap_or_else(|| n.any_orthonormal_vector());
    let b = n.cross(t);
    let Some(d) = (cj - x).try_normalize() else {
        return f64::INFINITY;
    };
    let c = d.dot(t).abs().max(d.dot(b).abs()).max(d.dot(n));
    let px = (2.0 / f64::from(r)).powi(2) * c.powi(3);
    if px > 0.0 {
        omega / px
    } else {
        f64::INFINITY
    }
}

/// One cause's share of the error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CauseTotal {
    pub cause: Cause,
    pub count: usize,
    /// `Σ A_i |ΔF_ij| / Σ A_i` over the cause's entries.
    pub area_weighted_abs: f64,
    /// Area-weighted relative radiosity error with only this cause's entries from the
    /// hemicube (the rest from the reference); filled in by the caller, who solves.
    pub radiosity_error: f64,
    /// `radiosity_error` over the sum of all causes' (0 to 1).
    pub radiosity_share: f64,
}

/// Count and area-weighted `|ΔF|` per cause, in the order of [`Cause::ALL`].
pub fn cause_totals(pairs: &[EntryPair], measures: &[Measures], area: &[f64]) -> Vec<CauseTotal> {
    let total_area: f64 = area.iter().sum();
    Cause::ALL
        .iter()
        .map(|&cause| {
            let (mut count, mut sum) = (0, 0.0);
            for (p, m) in pairs.iter().zip(measures) {
                if m.cause == cause {
                    count += 1;
                    sum += area[p.i as usize] * p.difference().abs();
                }
            }
            CauseTotal {
                cause,
                count,
                area_weighted_abs: if total_area > 0.0 {
                    sum / total_area
                } else {
                    0.0
                },
                radiosity_error: 0.0,
                radiosity_share: 0.0,
            }
        })
        .collect()
}

/// Sets every total's `radiosity_share` from the `radiosity_error`s.
pub fn set_shares(totals: &mut [CauseTotal]) {
    let sum: f64 = totals.iter().map(|t| t.radiosity_error).sum();
    for t in totals {
        t.radiosity_share = if sum > 0.0 {
            t.radiosity_error / sum
        } else {
            0.0
        };
    }
}

/// The cause with the largest radiosity share (ties: the larger `|ΔF|`), if any entry has one.
pub fn dominant(totals: &[CauseTotal]) -> Option<&CauseTotal> {
    totals.iter().filter(|t| t.count > 0).max_by(|a, b| {
        a.radiosity_share
            .total_cmp(&b.radiosity_share)
            .then(a.area_weighted_abs.total_cmp(&b.area_weighted_abs))
    })
}

/// The matrix of `n` patches with `F_test` for the entries of `cause`, `F_ref` elsewhere.
pub fn with_cause(
    pairs: &[EntryPair],
    measures: &[Measures],
    cause: Cause,
    n: usize,
) -> FormFactorMatrix {
    let mut rows: Vec<Vec<Entry>> = vec![Vec::new(); n];
    for (p, m) in pairs.iter().zip(measures) {
        let value = if m.cause == cause { p.f_test } else { p.f_ref };
        if value > 0.0 {
            if let Some(row) = rows.get_mut(p.i as usize) {
                row.push(Entry {
                    j: p.j,
                    value: value as f32,
                    stderr: f32::NAN,
                });
            }
        }
    }
    FormFactorMatrix::from_rows(rows)
}

/// Writes the totals as CSV: `cause,count,area_weighted_abs_df,radiosity_error,radiosity_share`.
pub fn write_causes_csv(w: &mut dyn std::io::Write, totals: &[CauseTotal]) -> std::io::Result<()> {
    writeln!(
        w,
        "cause,count,area_weighted_abs_df,radiosity_error,radiosity_share"
    )?;
    for t in totals {
        writeln!(
            w,
            "{},{},{},{},{}",
            t.cause.name(),
            t.count,
            t.area_weighted_abs,
            t.radiosity_error,
            t.radiosity_share
        )?;
    }
    Ok(())
}
