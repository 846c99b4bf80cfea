//! Exact point-to-polygon form factors (Lambert's contour formula) and the analytic estimator.
//!
//! `F_dx→j = 1/(2π) Σ_k γ_k n·(R_k × R_{k+1}) / |R_k × R_{k+1}|` (ARCHITECTURE.md §3.3), with `R_k`
//! the polygon's corners relative to `x` and `γ_k` the angle between consecutive corners, after
//! clipping the polygon to the hemisphere above `x` (the half-space in front of `x`'s tangent
//! plane), so the clamped cosine `max(cos θ_x, 0)` is integrated exactly. Everything is f64.
//! [`Analytic`] integrates that value over patch `i` with adaptive quadrature
//! ([`super::quadrature`]): the exact answer for pairs nothing can occlude, with the
//! quadrature's error estimate as the error bar and no rays.

use glam::DVec3;
use std::f64::consts::PI;

use super::counters::CounterCells;
use super::quadrature::{integrate_over_polygon, QuadratureOptions};
use super::shaft::Shafts;
use super::{Counters, Estimate, Estimator};
use crate::scene::{Patch, Scene};

/// Most corners a polygon clipped on the stack may have; larger ones use the heap.
const STACK_CORNERS: usize = 32;

/// Calls `f` with `poly` clipped to the closed half-space `(v − x)·n ≥ 0` (Sutherland–Hodgman;
/// a convex polygon stays convex and gains at most one corner).
pub fn with_clipped<R>(poly: &[DVec3], x: DVec3, n: DVec3, f: impl FnOnce(&[DVec3]) -> R) -> R {
    if poly.len() < STACK_CORNERS {
        let mut buf = [DVec3::ZERO; STACK_CORNERS];
        let len = clip_into(poly, x, n, &mut |k, v| buf[k] = v);
        f(&buf[..len])
    } else {
        let mut out = vec![DVec3::ZERO; poly.len() + 1];
        let len = clip_into(poly, x, n, &mut |k, v| out[k] = v);
        f(&out[..len])
    }
}

/// Writes the clipped corners through `put(index, corner)`; returns how many.
fn clip_into(poly: &[DVec3], x: DVec3, n: DVec3, put: &mut dyn FnMut(usize, DVec3)) -> usize {
    let mut len = 0;
    let m = poly.len();
    for k in 0..m {
        let (a, b) = (poly[k], poly[(k + 1) % m]);
        let (da, db) = ((a - x).dot(n), (b - x).dot(n));
        if da >= 0.0 {
            put(len, a);
            len += 1;
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            put(len, a + (b - a) * t);
            len += 1;
        }
    }
    if len < 3 {
        0
    } else {
        len
    }
}

/// Lambert's contour sum for a polygon already in the half-space above `x`, divided by 2π;
/// its absolute value, so either winding gives the form factor.
pub fn contour(x: DVec3, n: DVec3, poly: &[DVec3]) -> f64 {
    let m = poly.len();
    let mut sum = 0.0;
    for k in 0..m {
        let (a, b) = (poly[k] - x, poly[(k + 1) % m] - x);
        let c = a.cross(b);
        let len = c.length();
        if len > 0.0 {
            sum += len.atan2(a.dot(b)) * n.dot(c) / len;
        }
    }
    (sum / (2.0 * PI)).abs()
}

/// `F_dx→P`: the form factor from a differential area at `x` with unit normal `n` to the
/// polygon `poly`, ignoring occlusion and which side of `poly` faces `x`.
pub fn point_to_polygon(x: DVec3, n: DVec3, poly: &[DVec3]) -> f64 {
    with_clipped(poly, x, n, |c| contour(x, n, c))
}

/// `F_dx→j` for patch `j` given as f64 corners and normal: 0 when `x` is behind `j`'s plane
/// (faces are one-sided).
pub fn point_to_patch(x: DVec3, nx: DVec3, corners: &[DVec3], nj: DVec3) -> f64 {
    if (x - corners[0]).dot(nj) <= 0.0 {
        return 0.0;
    }
    point_to_polygon(x, nx, corners)
}

/// A patch's corners and normal in f64.
pub(crate) fn corners_f64(p: &Patch) -> (Vec<DVec3>, DVec3) {
    (
        p.vertices.iter().map(|v| v.as_dvec3()).collect(),
        p.normal.as_dvec3(),
    )
}

/// The exact unoccluded form factor of a pair: `F_ij = 1/A_i ∫_{A_i} F_dx→j dA_x`, and its
/// error bar: the quadrature's error estimate combined with [`geometry_error`].
pub fn unoccluded_form_factor(pi: &Patch, pj: &Patch, opts: &QuadratureOptions) -> (f64, f64) {
    let (ci, ni) = corners_f64(pi);
    let (cj, nj) = corners_f64(pj);
    let (value, quadrature) = if opts.contour {
        let tol = opts.abs_tol * pi.area;
        let (v, e) = super::contour::area_times_form_factor(&ci, ni, &cj, nj, tol);
        (v / pi.area, e / pi.area)
    } else {
        let (integral, err) =
            integrate_over_polygon(&ci, opts, &|x| point_to_patch(x, ni, &cj, nj));
        (integral / pi.area, err / pi.area)
    };
    (value, quadrature.hypot(geometry_error(pi, pj, value)))
}

/// The unoccluded value of pair (i, j) as an estimate that cast no ray, its error bar
/// recorded in `cells` (`analytic`, and `auto` for empty shafts).
pub(crate) fn exact_estimate(
    scene: &Scene,
    i: usize,
    j: usize,
    opts: &QuadratureOptions,
    cells: &CounterCells,
) -> Estimate {
    let (value, stderr) = unoccluded_form_factor(&scene.patches[i], &scene.patches[j], opts);
    cells.stderr(stderr);
    Estimate {
        value,
        stderr,
        rays: 0,
        replicates: None,
    }
}

/// How far `value` can be from the form factor of the patches the file describes, because
/// their corners were rounded to f32: each coordinate moves by up to half an f32 ulp of the
/// largest coordinate, which is that much relative to the smaller patch's size, and a form
/// factor moves by about as much relative (it scales with the patches' extents). One f32
/// epsilon relative to the size covers it.
pub fn geometry_error(pi: &Patch, pj: &Patch, value: f64) -> f64 {
    let coord = pi
        .vertices
        .iter()
        .chain(&pj.vertices)
        .fold(0.0f32, |m, v| m.max(v.abs().max_element())) as f64;
    let size = pi.area.min(pj.area).sqrt().max(f64::MIN_POSITIVE);
    f32::EPSILON as f64 * (coord / size).max(1.0) * value.abs()
}

/// `--method analytic`: every pair as if nothing could occlude it (exact for scenes where
/// that holds, e.g. convex rooms); pairs whose shaft holds other geometry are counted, so a
/// run can say how many values may be too large.
pub struct Analytic<'a> {
    scene: &'a Scene,
    shafts: Shafts<'a>,
    opts: QuadratureOptions,
    cells: CounterCells,
}

impl<'a> Analytic<'a> {
    pub fn new(scene: &'a Scene, opts: QuadratureOptions) -> Self {
        Analytic {
            scene,
            shafts: Shafts::new(scene),
            opts,
            cells: CounterCells::default(),
        }
    }
}

impl Estimator for Analytic<'_> {
    fn name(&self) -> &'static str {
        "analytic"
    }

    fn estimate(&self, i: usize, j: usize) -> Estimate {
        if self.shafts.is_empty(i, j) {
            self.cells.unoccluded();
        } else {
            self.cells.assumed();
        }
        exact_estimate(self.scene, i, j, &self.opts, &self.cells)
    }

    fn counters(&self) -> Counters {
        self.cells.get()
    }

    fn traces_rays(&self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(z: f64, up: bool) -> Vec<DVec3> {
        let mut v = vec![
            DVec3::new(0.0, 0.0, z),
            DVec3::new(1.0, 0.0, z),
            DVec3::new(1.0, 1.0, z),
            DVec3::new(0.0, 1.0, z),
        ];
        if !up {
            v.reverse();
        }
        v
    }

    #[test]
    fn a_point_under_a_huge_square_sees_one() {
        let big: Vec<DVec3> = square(1.0, false)
            .iter()
            .map(|v| (*v - DVec3::new(0.5, 0.5, 1.0)) * 1e6 + DVec3::Z)
            .collect();
        let f = point_to_polygon(DVec3::ZERO, DVec3::Z, &big);
        assert!((f - 1.0).abs() < 1e-5, "{f}");
    }

    #[test]
    fn point_below_a_square_corner_matches_the_closed_form() {
        // Howell B-3: dA parallel to a 1 × 1 square at height 1 below one corner.
        let f = point_to_polygon(DVec3::ZERO, DVec3::Z, &square(1.0, false));
        let (a, b) = (1.0f64, 1.0f64);
        let exact = 1.0 / (2.0 * PI)
            * (a / (1.0 + a * a).sqrt() * (b / (1.0 + a * a).sqrt()).atan()
                + b / (1.0 + b * b).sqrt() * (a / (1.0 + b * b).sqrt()).atan());
        assert!((f - exact).abs() < 1e-14, "{f} vs {exact}");
    }

    #[test]
    fn clipping_keeps_only_the_part_above_the_tangent_plane() {
        // A vertical square straddling the plane z = 0: only its upper half counts.
        let wall = vec![
            DVec3::new(1.0, -0.5, -1.0),
            DVec3::new(1.0, 0.5, -1.0),
            DVec3::new(1.0, 0.5, 1.0),
            DVec3::new(1.0, -0.5, 1.0),
        ];
        let upper = vec![
            DVec3::new(1.0, -0.5, 0.0),
            DVec3::new(1.0, 0.5, 0.0),
            DVec3::new(1.0, 0.5, 1.0),
            DVec3::new(1.0, -0.5, 1.0),
        ];
        let f = point_to_polygon(DVec3::ZERO, DVec3::Z, &wall);
        assert!(f > 0.0);
        assert!((f - contour(DVec3::ZERO, DVec3::Z, &upper)).abs() < 1e-15);
    }
}
