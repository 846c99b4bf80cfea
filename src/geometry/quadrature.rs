//! Adaptive cubature of a function over a convex polygon, with an error estimate.
//!
//! The polygon is fanned into triangles; each triangle carries Radon's 7-point degree-5 rule
//! `Q(T)` and the same rule on its four quarters, and `|Q(T) − Σ Q(quarters)|` is its error
//! estimate (see [`Cell`] for slivers). The triangle with the largest estimate is split until
//! the estimates sum below the tolerance or the budget of splits is spent. The value returned
//! is the sum over the quarters; the error returned is the sum of the estimates, which
//! measures the coarser level and so overstates the refined value's error (a conservative
//! error bar). Splitting crowds triangles toward edge singularities (touching patches), and
//! slivers are split along their length.

use std::collections::BinaryHeap;

use glam::DVec3;

/// Tolerance and budget of [`integrate_over_polygon`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadratureOptions {
    /// Stop when the error estimate is below `rel_tol · |value|` …
    pub rel_tol: f64,
    /// … or below `abs_tol` (in units of the integral divided by the polygon's area).
    pub abs_tol: f64,
    /// Most triangles split per polygon.
    pub max_splits: u32,
    /// Pair values by the double contour integral (`contour`) instead of cubature
    /// of the point-to-polygon value (exact also for near-coincident patches; slower for
    /// many small pairs).
    pub contour: bool,
}

impl Default for QuadratureOptions {
    fn default() -> Self {
        QuadratureOptions {
            rel_tol: 1e-7,
            abs_tol: 1e-10,
            max_splits: 4000,
            contour: true,
        }
    }
}

/// Radon's degree-5 rule: (barycentric a, weight) for the orbits (a, a, 1 − 2a).
fn radon() -> [(f64, f64); 2] {
    let s = 15f64.sqrt();
    [
        ((6.0 - s) / 21.0, (155.0 - s) / 1200.0),
        ((6.0 + s) / 21.0, (155.0 + s) / 1200.0),
    ]
}

/// `∫_T f dA` by Radon's rule.
pub(crate) fn rule(t: &[DVec3; 3], f: &dyn Fn(DVec3) -> f64) -> f64 {
    let area = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length();
    let mut sum = 0.225 * f((t[0] + t[1] + t[2]) / 3.0);
    for (a, w) in radon() {
        let b = 1.0 - 2.0 * a;
        sum += w
            * (f(a * t[0] + a * t[1] + b * t[2])
                + f(a * t[0] + b * t[1] + a * t[2])
                + f(b * t[0] + a * t[1] + a * t[2]));
    }
    area * sum
}

/// The halves of `t` across its longest edge.
pub(crate) fn bisect(t: &[DVec3; 3]) -> [[DVec3; 3]; 2] {
    let len = |k: usize| t[k].distance_squared(t[(k + 1) % 3]);
    let k = (0..3)
        .max_by(|&a, &b| len(a).total_cmp(&len(b)))
        .unwrap_or(0);
    let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
    let m = 0.5 * (a + b);
    [[a, m, c], [m, b, c]]
}

/// The four similar quarters of `t` (corners and middle).
pub(crate) fn quarter(t: &[DVec3; 3]) -> [[DVec3; 3]; 4] {
    let [a, b, c] = *t;
    let (ab, bc, ca) = (0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a));
    [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
}

/// True for a sliver: longest edge² over twice the area above 4 (a right isosceles
/// triangle has 2).
pub(crate) fn is_sliver(t: &[DVec3; 3]) -> bool {
    let area2 = (t[1] - t[0]).cross(t[2] - t[0]).length();
    let longest = (0..3)
        .map(|k| t[k].distance_squared(t[(k + 1) % 3]))
        .fold(0.0, f64::max);
    longest > 4.0 * area2
}

/// A triangle with its refined pieces' values and its error estimate.
///
/// The estimate compares the rule on `T` with the rule on its four quarters: a bisection
/// alone cannot see variation across the cut edge (an integrand constant along the longest
/// edge, like `F_dx→j` along a shared edge, gives identical halves). Slivers are split in
/// two along their length instead, with the estimate taken over both refinements.
struct Cell {
    err: f64,
    value: f64,
    pieces: Vec<([DVec3; 3], f64)>,
}

impl Cell {
    fn new(t: &[DVec3; 3], q: f64, f: &dyn Fn(DVec3) -> f64) -> Cell {
        let quarters: Vec<([DVec3; 3], f64)> =
            quarter(t).iter().map(|c| (*c, rule(c, f))).collect();
        let q4: f64 = quarters.iter().map(|p| p.1).sum();
        let mut err = (q - q4).abs();
        let pieces = if is_sliver(t) {
            let halves: Vec<([DVec3; 3], f64)> =
                bisect(t).iter().map(|c| (*c, rule(c, f))).collect();
            err = err.max((q - halves[0].1 - halves[1].1).abs());
            halves
        } else {
            quarters
        };
        Cell {
            err,
            value: q4,
            pieces,
        }
    }
    fn value(&self) -> f64 {
        self.value
    }
}

impl PartialEq for Cell {
    fn eq(&self, o: &Self) -> bool {
        self.err == o.err
    }
}
impl Eq for Cell {}
impl PartialOrd for Cell {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Cell {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.err.total_cmp(&o.err)
    }
}

/// `(∫_P f dA, error estimate)` over the convex polygon `corners`.
pub fn integrate_over_polygon(
    corners: &[DVec3],
    opts: &QuadratureOptions,
    f: &dyn Fn(DVec3) -> f64,
) -> (f64, f64) {
    let mut heap = BinaryHeap::new();
    let mut area = 0.0;
    for k in 1..corners.len() - 1 {
        let t = [corners[0], corners[k], corners[k + 1]];
        area += 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length();
        heap.push(Cell::new(&t, rule(&t, f), f));
    }
    let total = |h: &BinaryHeap<Cell>| {
        h.iter()
            .fold((0.0, 0.0), |(v, e), c| (v + c.value(), e + c.err))
    };
    let (mut value, mut err) = total(&heap);
    let mut splits = 0;
    while err > (opts.rel_tol * value.abs()).max(opts.abs_tol * area) && splits < opts.max_splits {
        let Some(cell) = heap.pop() else { break };
        value -= cell.value();
        err -= cell.err;
        for (t, q) in cell.pieces {
            let c = Cell::new(&t, q, f);
            value += c.value();
            err += c.err;
            heap.push(c);
        }
        splits += 1;
        if splits % 64 == 0 {
            // Re-summed now and then so the running update cannot drift.
            (value, err) = total(&heap);
        }
    }
    if splits % 64 != 0 {
        (value, err) = total(&heap);
    }
    (value, err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polynomials_of_degree_five_are_exact_on_one_triangle() {
        let t = [DVec3::ZERO, DVec3::X, DVec3::Y];
        // ∫ x² y³ over the unit right triangle = 2! 3! / 7! = 12/5040.
        let q = rule(&t, &|p| p.x * p.x * p.y * p.y * p.y);
        assert!((q - 12.0 / 5040.0).abs() < 1e-15);
    }

    #[test]
    fn an_edge_singularity_converges_to_the_tolerance() {
        // ∫₀¹∫₀¹ √x dx dy = 2/3 over the unit square (singular derivative at x = 0).
        let sq = [DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y];
        let opts = QuadratureOptions::default();
        let (v, e) = integrate_over_polygon(&sq, &opts, &|p| p.x.max(0.0).sqrt());
        assert!(e <= 1e-7, "error estimate {e}");
        assert!(
            (v - 2.0 / 3.0).abs() <= e,
            "{v}: error {} > {e}",
            v - 2.0 / 3.0
        );
    }
}
