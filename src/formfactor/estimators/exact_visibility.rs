//! `--method exact-visibility`: partially obstructed pairs without sampling visibility.
//!
//! For a point `x` of the receiver `i`, the part of the source `j` it sees is `j` minus the
//! central projections from `x` of every occluder in the pair's shaft (found by
//! [`Shafts::occupants`], counted whichever way they face), and its form factor
//! `F_dx→visible` is exact by Lambert's contour formula
//! ([`visible_form_factor`](crate::geometry::visible_form_factor)). The outer integral
//! `F_ij = (1/A_i) ∫_i F_dx→visible dA_x` is adaptive cubature ([`super::shadow_cells`]:
//! Radon's degree-5 rule against the same rule on the quarters, the worst triangle split until
//! the estimates meet the tolerance, and every cell's estimate raised by what an occluder that
//! casts a shadow from only some of its points could hide), so the entry's error bar is a
//! quadrature error estimate, not a sampling spread; it is combined with the f32 geometry's
//! ([`geometry_error`]).
//!
//! The integrand is continuous across the receiver except where an occluder stands on it
//! or passes through it: on either side of such a line the occluder hides different parts
//! of `j`, a jump that cubature would chase cell by cell. The receiver is therefore cut
//! along the line of every occluder that meets its plane within it, and each convex piece is
//! integrated on its own. Only the part of `i` in front of `j`'s plane is integrated (the
//! rest sees nothing of `j`). A pair with an empty shaft gets the exact unoccluded value,
//! the double contour integral, as `analytic` and `auto` give it.
//!
//! Tolerances: the settings' [`QuadratureOptions`]; with a target error, an absolute target
//! is the absolute tolerance on `F_ij` and a relative one the relative tolerance, with a
//! larger budget of splits ([`TARGET_SPLITS`]).

use glam::DVec3;

use super::analytic::exact_estimate;
use super::shadow_cells::{integrate_visible, ShadowIntegrand};
use crate::formfactor::counters::CounterCells;
use crate::formfactor::{Counters, Estimate, Estimator, TargetError};
use crate::geometry::clip::clip_polygon;
use crate::geometry::{corners_f64, geometry_error, with_clipped, QuadratureOptions};
use crate::raytrace::shaft::Shafts;
use crate::scene::Scene;

/// The absolute tolerance kept under a relative target, so that a pair whose value is 0
/// (every point shadowed) still stops.
const RELATIVE_FLOOR: f64 = 1e-14;

/// Most triangle splits per receiver piece when a target error is given.
pub const TARGET_SPLITS: u32 = 1 << 16;

/// The exact-visibility estimator over one scene.
pub struct ExactVisibility<'a> {
    scene: &'a Scene,
    shafts: Shafts<'a>,
    corners: Vec<(Vec<DVec3>, DVec3)>,
    quadrature: QuadratureOptions,
    target: Option<TargetError>,
    cells: CounterCells,
}

impl<'a> ExactVisibility<'a> {
    /// The estimator with the quadrature's tolerances, or those of `target` when given.
    pub fn new(
        scene: &'a Scene,
        quadrature: QuadratureOptions,
        target: Option<TargetError>,
    ) -> Self {
        let quadrature = match target {
            None => quadrature,
            Some(TargetError::Absolute(e)) => QuadratureOptions {
                abs_tol: e,
                rel_tol: 0.0,
                max_splits: TARGET_SPLITS,
                ..quadrature
            },
            Some(TargetError::Relative(r)) => QuadratureOptions {
                rel_tol: r,
                abs_tol: RELATIVE_FLOOR,
                max_splits: TARGET_SPLITS,
                ..quadrature
            },
        };
        ExactVisibility {
            scene,
            shafts: Shafts::new(scene),
            corners: scene.patches.iter().map(corners_f64).collect(),
            quadrature,
            target,
            cells: CounterCells::default(),
        }
    }

    /// `(∫_i F_dx→visible dA_x, error estimate)` past the occluders `occ`.
    fn integral(&self, i: usize, j: usize, occ: &[Vec<DVec3>]) -> (f64, f64) {
        let (ci, ni) = (&self.corners[i].0, self.corners[i].1);
        let (cj, nj) = (&self.corners[j].0, self.corners[j].1);
        let pieces = with_clipped(ci, cj[0], nj, |front| receiver_pieces(front, ni, occ));
        let f = ShadowIntegrand::new(ni, ci[0], cj, nj, occ);
        pieces
            .iter()
            .map(|p| integrate_visible(p, &self.quadrature, &f))
            .fold((0.0, 0.0), |(v, e), (pv, pe)| (v + pv, e + pe))
    }
}

/// The receiver's front part `front` (in the plane of normal `n`) cut along the line of
/// every occluder that meets that plane within it: convex pieces on each of which the
/// visible form factor is continuous.
fn receiver_pieces(front: &[DVec3], n: DVec3, occ: &[Vec<DVec3>]) -> Vec<Vec<DVec3>> {
    if front.len() < 3 {
        return Vec::new();
    }
    let tol = 1e-9 * scale(front);
    let mut pieces = vec![front.to_vec()];
    for o in occ {
        let Some((a, b)) = trace_on_plane(o, front[0], n, tol) else {
            continue;
        };
        let across = n.cross(b - a);
        let mut next = Vec::with_capacity(pieces.len() + 1);
        for p in pieces {
            let d = |v: DVec3| (v - a).dot(across);
            let (lo, hi) = p
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                    (l.min(d(*v)), h.max(d(*v)))
                });
            let t = tol * across.length();
            if lo >= -t || hi <= t || !segment_meets(a, b, &p, n, tol) {
                next.push(p);
                continue;
            }
            for sign in [1.0, -1.0] {
                let mut half = Vec::with_capacity(p.len() + 1);
                clip_polygon(&p, |v| sign * d(v), &mut |v| half.push(v));
                if half.len() >= 3 {
                    next.push(half);
                }
            }
        }
        pieces = next;
    }
    pieces
}

/// The two ends of the segment where the convex polygon `poly` meets the plane through `o`
/// with normal `n`, if it crosses or touches it along a segment longer than `tol` (not when
/// it lies in the plane).
fn trace_on_plane(poly: &[DVec3], o: DVec3, n: DVec3, tol: f64) -> Option<(DVec3, DVec3)> {
    let s: Vec<f64> = poly.iter().map(|v| (*v - o).dot(n)).collect();
    let (lo, hi) = s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    if lo > tol || hi < -tol || (lo >= -tol && hi <= tol) {
        return None;
    }
    let m = poly.len();
    let mut pts = Vec::with_capacity(4);
    for k in 0..m {
        let (sa, sb) = (s[k], s[(k + 1) % m]);
        if sa.abs() <= tol {
            pts.push(poly[k]);
        } else if (sa > tol && sb < -tol) || (sa < -tol && sb > tol) {
            pts.push(poly[k] + (poly[(k + 1) % m] - poly[k]) * (sa / (sa - sb)));
        }
    }
    let mut best = None;
    let mut far = tol * tol;
    for (k, a) in pts.iter().enumerate() {
        for b in &pts[k + 1..] {
            let d = a.distance_squared(*b);
            if d > far {
                far = d;
                best = Some((*a, *b));
            }
        }
    }
    best
}

/// Whether the segment `a → b` passes through the interior of the convex polygon `p` (in
/// the plane of normal `n`): only then does it cut `p` (a wall standing elsewhere on a
/// large receiver does not).
fn segment_meets(a: DVec3, b: DVec3, p: &[DVec3], n: DVec3, tol: f64) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let ccw = p
        .windows(3)
        .next()
        .map_or(1.0, |w| (w[1] - w[0]).cross(w[2] - w[1]).dot(n).signum());
    let m = p.len();
    for k in 0..m {
        let (q0, q1) = (p[k], p[(k + 1) % m]);
        let inward = (n.cross(q1 - q0) * ccw).normalize_or_zero();
        let (da, db) = ((a - q0).dot(inward), (b - q0).dot(inward));
        if da <= tol && db <= tol {
            return false;
        }
        if da < 0.0 || db < 0.0 {
            let t = da / (da - db);
            if da < db {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    t1 - t0 > tol / a.distance(b).max(f64::MIN_POSITIVE)
}

/// Bounding-box diagonal of a polygon.
fn scale(poly: &[DVec3]) -> f64 {
    let (lo, hi) = poly.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), v| (lo.min(*v), hi.max(*v)),
    );
    (hi - lo).length()
}

impl Estimator for ExactVisibility<'_> {
    fn name(&self) -> &'static str {
        "exact-visibility"
    }

    fn estimate(&self, i: usize, j: usize) -> Estimate {
        let mut ids = Vec::new();
        self.shafts.occupants(i, j, &mut ids);
        if ids.is_empty() {
            self.cells.unoccluded();
            let e = exact_estimate(self.scene, i, j, &self.quadrature, &self.cells);
            self.count_target(&e);
            return e;
        }
        let occ: Vec<Vec<DVec3>> = ids.iter().map(|&k| self.corners[k].0.clone()).collect();
        let (pi, pj) = (&self.scene.patches[i], &self.scene.patches[j]);
        let (integral, err) = self.integral(i, j, &occ);
        let value = integral / pi.area;
        let stderr = libm::hypot(err / pi.area, geometry_error(pi, pj, value));
        self.cells.stderr(stderr);
        let e = Estimate {
            value,
            stderr,
            rays: 0,
            replicates: None,
        };
        self.count_target(&e);
        e
    }

    fn counters(&self) -> Counters {
        self.cells.get()
    }

    fn traces_rays(&self) -> bool {
        false
    }
}

impl ExactVisibility<'_> {
    /// Counts a pair toward the target error, if there is one.
    fn count_target(&self, e: &Estimate) {
        if let Some(t) = self.target {
            self.cells.target(e.stderr <= t.threshold(e.value));
        }
    }
}
