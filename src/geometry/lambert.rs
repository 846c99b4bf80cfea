//! Lambert's closed form for the form factor from a point to a polygon.
//!
//! `F_dx→j = 1/(2π) Σ_k γ_k n·(R_k × R_{k+1}) / |R_k × R_{k+1}|` (ARCHITECTURE.md §3), with `R_k`
//! the polygon's corners relative to `x` and `γ_k` the angle between consecutive corners, after
//! clipping the polygon to the hemisphere above `x` (the half-space in front of `x`'s tangent
//! plane), so the clamped cosine `max(cos θ_x, 0)` is integrated exactly. Everything is f64.

use glam::DVec3;
use std::f64::consts::PI;

use super::clip::with_clipped;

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
            sum += libm::atan2(len, a.dot(b)) * n.dot(c) / len;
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
            * (a / (1.0 + a * a).sqrt() * libm::atan(b / (1.0 + a * a).sqrt())
                + b / (1.0 + b * b).sqrt() * libm::atan(a / (1.0 + b * b).sqrt()));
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
