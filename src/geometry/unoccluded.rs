//! The exact form factor of two patches when nothing lies between them, and how far the
//! patches' f32 corners let it be from the file's.

use glam::DVec3;

use super::contour::area_times_form_factor;
use super::lambert::point_to_patch;
use super::quadrature::{integrate_over_polygon, QuadratureOptions};
use crate::scene::Patch;

/// A patch's corners and normal in f64.
pub fn corners_f64(p: &Patch) -> (Vec<DVec3>, DVec3) {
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
        let (v, e) = area_times_form_factor(&ci, ni, &cj, nj, tol);
        (v / pi.area, e / pi.area)
    } else {
        let (integral, err) =
            integrate_over_polygon(&ci, opts, &|x| point_to_patch(x, ni, &cj, nj));
        (integral / pi.area, err / pi.area)
    };
    (
        value,
        libm::hypot(quadrature, geometry_error(pi, pj, value)),
    )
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
