//! Closed-form form factors from Howell's catalogue, computed here, never by the engine.

use std::f64::consts::PI;

/// Directly opposed parallel rectangles `a × b` at distance `c` (Howell C-11).
pub fn parallel_rectangles(a: f64, b: f64, c: f64) -> f64 {
    let (x, y) = (a / c, b / c);
    let (x1, y1) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    2.0 / (PI * x * y)
        * ((x1 * x1 * y1 * y1 / (1.0 + x * x + y * y)).sqrt().ln()
            + x * y1 * (x / y1).atan()
            + y * x1 * (y / x1).atan()
            - x * x.atan()
            - y * y.atan())
}

/// From a `w × l` rectangle to an `h × l` rectangle at a right angle sharing the edge of
/// length `l` (Howell C-14).
pub fn perpendicular_rectangles(w: f64, h: f64, l: f64) -> f64 {
    let (w, h) = (w / l, h / l);
    let (w2, h2) = (w * w, h * h);
    let s = (w2 + h2).sqrt();
    let log_term = ((1.0 + w2) * (1.0 + h2) / (1.0 + w2 + h2)).ln()
        + w2 * (w2 * (1.0 + w2 + h2) / ((1.0 + w2) * (w2 + h2))).ln()
        + h2 * (h2 * (1.0 + h2 + w2) / ((1.0 + h2) * (h2 + w2))).ln();
    1.0 / (PI * w)
        * (w * (1.0 / w).atan() + h * (1.0 / h).atan() - s * (1.0 / s).atan() + 0.25 * log_term)
}

/// Axis-aligned parallel rectangles in any position: `[x1, x2] × [y1, y2]` in one plane to
/// `[ξ1, ξ2] × [η1, η2]` in a parallel plane `z` away, facing each other.
///
/// Lambert's double integral `1/A₁ ∫∫ z² / (π r⁴) dA₁ dA₂` with `r² = (x − ξ)² + (y − η)² + z²`
/// is the alternating corner sum `Σ (−1)^{i+j+k+l} G(x_i − ξ_l, y_j − η_k)` of a primitive `G`
/// whose mixed fourth derivative is the kernel (the form factor algebra of the catalogue).
/// Checked below against C-11 and against Lambert's formula integrated numerically.
pub fn parallel_offset(a: [f64; 4], b: [f64; 4], z: f64) -> f64 {
    let g = |u: f64, v: f64| {
        let (su, sv) = ((u * u + z * z).sqrt(), (v * v + z * z).sqrt());
        (v * su * v.atan2(su) + u * sv * u.atan2(sv) - 0.5 * z * z * (u * u + v * v + z * z).ln())
            / (2.0 * PI)
    };
    let mut sum = 0.0;
    for (i, x) in [a[0], a[1]].into_iter().enumerate() {
        for (j, y) in [a[2], a[3]].into_iter().enumerate() {
            for (l, xi) in [b[0], b[1]].into_iter().enumerate() {
                for (k, eta) in [b[2], b[3]].into_iter().enumerate() {
                    let sign = if (i + j + k + l) % 2 == 0 { 1.0 } else { -1.0 };
                    sum += sign * g(x - xi, y - eta);
                }
            }
        }
    }
    sum / ((a[1] - a[0]) * (a[3] - a[2]))
}

/// From a `w × l` rectangle to an `h × l` rectangle at a right angle, parallel to the edge of
/// length `l` but starting `g` from the line where their planes meet (the gap): C-14 for the
/// wall of height `g + h` minus C-14 for the strip of height `g` (form factor algebra).
pub fn perpendicular_with_gap(w: f64, g: f64, h: f64, l: f64) -> f64 {
    perpendicular_rectangles(w, g + h, l) - perpendicular_rectangles(w, g, l)
}

#[test]
fn the_corner_sum_agrees_with_c11_and_with_lamberts_formula_integrated() {
    for (a, b, c) in [(1.0, 1.0, 1.0), (2.0, 1.0, 0.5), (0.3, 3.0, 2.0)] {
        let corner = parallel_offset([0.0, a, 0.0, b], [0.0, a, 0.0, b], c);
        assert!(
            (corner - parallel_rectangles(a, b, c)).abs() < 1e-13,
            "{a} {b} {c}"
        );
    }
    // An offset, unequal pair: the midpoint rule over the first rectangle of Lambert's
    // point-to-polygon value (smooth here: error ~1e-7 at 200 × 200 points).
    let (a, b, z) = ([0.0, 1.0, -0.5, 0.5], [0.3, 2.0, 0.1, 0.9], 0.7);
    let k = 200;
    let poly = [(b[0], b[2]), (b[1], b[2]), (b[1], b[3]), (b[0], b[3])]
        .map(|(x, y)| glam::DVec3::new(x, y, z));
    let numeric = (0..k * k)
        .map(|q| {
            let x = a[0] + (a[1] - a[0]) * ((q % k) as f64 + 0.5) / k as f64;
            let y = a[2] + (a[3] - a[2]) * ((q / k) as f64 + 0.5) / k as f64;
            super::lambert::point_to_polygon(glam::DVec3::new(x, y, 0.0), glam::DVec3::Z, &poly)
        })
        .sum::<f64>()
        / (k * k) as f64;
    let corner = parallel_offset(a, b, z);
    assert!((corner - numeric).abs() < 1e-6, "{corner} vs {numeric}");
}

#[test]
fn catalogue_values_match_the_published_digits() {
    assert!((parallel_rectangles(1.0, 1.0, 1.0) - 0.19982).abs() < 5e-6);
    assert!((perpendicular_rectangles(1.0, 1.0, 1.0) - 0.20004).abs() < 5e-6);
}
