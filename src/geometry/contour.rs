//! Polygon-to-polygon form factors by the double contour integral (Stokes), for unoccluded
//! pairs.
//!
//! `A_i F_ij = |(1/2π) Σ_p Σ_q (d_p·d_q) ∫_{e_p} ∫_{e_q} ln r dt ds|` over the edges `e_p` of `i`
//! and `e_q` of `j` (unit directions `d`), after clipping `j` to the front of `i`'s plane and
//! `i` to the front of `j`'s, so that every point of one sees the whole front of the other.
//! The inner integral is closed-form (`∫ ln √(u² + h²) du = ½u ln(u² + h²) − u + h atan(u/h)`,
//! `h` the point's distance from the edge's line), the outer one adaptive Gauss–Legendre along
//! `e_p`. Unlike cubature over the area, nothing here is missed at the scale of a tiny gap:
//! plates 10⁻⁶ apart come out with `1 − F` right. Since `Σ_p d_p ℓ_p = 0` on a closed contour,
//! the result does not depend on the unit of length.

use std::f64::consts::PI;

use glam::DVec3;

use super::clip::with_clipped;

/// 8-point Gauss–Legendre nodes and weights on [−1, 1] (positive half).
const GL8: [(f64, f64); 4] = [
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
];

/// `∫_0^L ln |P − (q0 + t d)| dt` for a segment from `q0` along unit `d`, length `len`.
fn log_distance_integral(p: DVec3, q0: DVec3, d: DVec3, len: f64) -> f64 {
    let w = p - q0;
    let u0 = w.dot(d);
    let h = w.cross(d).length();
    let g = |u: f64| -> f64 {
        let r2 = u * u + h * h;
        let log_part = if r2 > 0.0 {
            0.5 * u * libm::log(r2)
        } else {
            0.0
        };
        let atan_part = if h > 0.0 { h * libm::atan(u / h) } else { 0.0 };
        log_part - u + atan_part
    };
    g(len - u0) - g(-u0)
}

/// `∫_a^b f` by Gauss–Legendre on `[a, b]`.
fn gl(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let (m, r) = (0.5 * (a + b), 0.5 * (b - a));
    r * GL8
        .iter()
        .map(|&(x, w)| w * (f(m - r * x) + f(m + r * x)))
        .sum::<f64>()
}

/// Most Gauss–Legendre panels one pair of polygons may spend: enough for slivers touching
/// at a corner, and a bound on the work when rounding keeps the halves from agreeing.
const PANEL_BUDGET: u32 = 1 << 14;

/// Adaptive `∫_a^b f` with an error estimate: bisect while halves disagree with the whole by
/// more than `tol` and more than rounding can resolve, and while `budget` (panels left to
/// the pair) lasts. When the budget runs out the error estimate of the unrefined intervals
/// is what is returned, so the caller's error bar reports it.
fn adaptive(
    f: &dyn Fn(f64) -> f64,
    (a, b): (f64, f64),
    tol: f64,
    depth: u32,
    budget: &mut u32,
) -> (f64, f64) {
    let whole = gl(f, a, b);
    let m = 0.5 * (a + b);
    let (l, r) = (gl(f, a, m), gl(f, m, b));
    *budget = budget.saturating_sub(3);
    let err = (whole - l - r).abs();
    let rounding = 64.0 * f64::EPSILON * (l.abs() + r.abs());
    if err <= tol || err <= rounding || depth == 0 || *budget == 0 {
        return (l + r, err);
    }
    let (vl, el) = adaptive(f, (a, m), 0.5 * tol, depth - 1, budget);
    let (vr, er) = adaptive(f, (m, b), 0.5 * tol, depth - 1, budget);
    (vl + vr, el + er)
}

/// `(A_i F_ij, error estimate)` for convex polygons `ci` (normal `ni`) and `cj` (normal `nj`)
/// with nothing between them; `tol` is the absolute tolerance on `A_i F_ij`.
pub fn area_times_form_factor(
    ci: &[DVec3],
    ni: DVec3,
    cj: &[DVec3],
    nj: DVec3,
    tol: f64,
) -> (f64, f64) {
    with_clipped(cj, ci[0], ni, |cj| {
        if cj.is_empty() {
            return (0.0, 0.0);
        }
        with_clipped(ci, cj[0], nj, |ci| {
            if ci.is_empty() {
                return (0.0, 0.0);
            }
            double_contour(ci, cj, tol)
        })
    })
}

fn edges(c: &[DVec3]) -> impl Iterator<Item = (DVec3, DVec3, f64)> + '_ {
    (0..c.len()).filter_map(move |k| {
        let (a, b) = (c[k], c[(k + 1) % c.len()]);
        let len = a.distance(b);
        (len > 0.0).then(|| (a, (b - a) / len, len))
    })
}

fn double_contour(ci: &[DVec3], cj: &[DVec3], tol: f64) -> (f64, f64) {
    let pairs = (ci.len() * cj.len()) as f64;
    let (mut sum, mut err) = (0.0, 0.0);
    let mut budget = PANEL_BUDGET;
    for (p0, dp, lp) in edges(ci) {
        for (q0, dq, lq) in edges(cj) {
            let c = dp.dot(dq);
            if c.abs() < 1e-15 {
                continue;
            }
            let f = |s: f64| log_distance_integral(p0 + dp * s, q0, dq, lq);
            let (v, e) = adaptive(&f, (0.0, lp), tol / pairs, 40, &mut budget);
            sum += c * v;
            err += c.abs() * e;
        }
    }
    ((sum / (2.0 * PI)).abs(), err / (2.0 * PI))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_inner_integral_matches_brute_force() {
        let (p, q0, d) = (DVec3::new(0.3, 0.2, 0.1), DVec3::ZERO, DVec3::X);
        let n = 200_000;
        let brute: f64 = (0..n)
            .map(|k| libm::log((p - d * ((k as f64 + 0.5) / n as f64)).length()) / n as f64)
            .sum();
        assert!((log_distance_integral(p, q0, d, 1.0) - brute).abs() < 1e-9);
    }
}
