//! Uniform directions in the solid angle of a spherical triangle (Arvo 1995), in f64.
//!
//! Sampling comes as a pbrt-style pair: [`sample_spherical_triangle`] maps `[0,1)²` to a unit
//! direction from a point toward a planar triangle, uniform in solid angle, and
//! [`spherical_triangle_pdf`] is its density `1/Ω`. The solid angle `Ω` itself comes from the
//! Van Oosterom–Strackee formula ([`solid_angle`]), which stays accurate for tiny triangles
//! where the angle-sum formula `α + β + γ − π` cancels catastrophically.

use std::f64::consts::PI;

use glam::DVec3;

/// Solid angle subtended at `p` by the triangle `v` (Van Oosterom & Strackee 1983).
pub fn solid_angle(p: DVec3, v: &[DVec3; 3]) -> f64 {
    let [a, b, c] = v.map(|q| q - p);
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    if la == 0.0 || lb == 0.0 || lc == 0.0 {
        return 0.0;
    }
    let triple = a.dot(b.cross(c)).abs();
    let denom = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    let half = libm::atan2(triple, denom);
    2.0 * if half < 0.0 { half + PI } else { half }
}

/// Density (per steradian) of [`sample_spherical_triangle`] for the triangle `v` seen from
/// `p`: `1/Ω`, or 0 for a degenerate triangle.
pub fn spherical_triangle_pdf(p: DVec3, v: &[DVec3; 3]) -> f64 {
    let omega = solid_angle(p, v);
    if omega > 0.0 {
        1.0 / omega
    } else {
        0.0
    }
}

/// Angle between unit vectors, accurate near 0 and π.
fn angle_between(a: DVec3, b: DVec3) -> f64 {
    if a.dot(b) < 0.0 {
        PI - 2.0 * libm::asin(((a + b).length() / 2.0).min(1.0))
    } else {
        2.0 * libm::asin(((b - a).length() / 2.0).min(1.0))
    }
}

/// `v` minus its component along unit `w`, normalised (zero if parallel).
fn orthonormal_part(v: DVec3, w: DVec3) -> DVec3 {
    (v - v.dot(w) * w).normalize_or_zero()
}

/// A direction from `p` toward the triangle `v`, uniform in its solid angle, with the solid
/// angle `Ω` (the pdf is `1/Ω`); `None` for a degenerate triangle seen edge-on.
///
/// Arvo's construction as in pbrt-v4: `u[0]` picks the sub-triangle of area `u[0]·Ω` (which
/// fixes the point `c'` on arc `ac`), `u[1]` the point on the arc from `b` to `c'`.
pub fn sample_spherical_triangle(p: DVec3, v: &[DVec3; 3], u: [f64; 2]) -> Option<(DVec3, f64)> {
    let omega = solid_angle(p, v);
    let [a, b, c] = v.map(|q| (q - p).normalize_or_zero());
    let (n_ab, n_bc, n_ca) = (a.cross(b), b.cross(c), c.cross(a));
    if omega.is_nan()
        || omega <= 0.0
        || [n_ab, n_bc, n_ca].iter().any(|n| n.length_squared() == 0.0)
    {
        return None;
    }
    let (n_ab, n_ca) = (n_ab.normalize(), n_ca.normalize());
    let alpha = angle_between(n_ab, -n_ca);
    // Sub-triangle area A' = u0·Ω: A' + π = the angle sum of (a, b, c').
    let ap = u[0] * omega;
    let (sin_ap, cos_ap) = libm::sincos(PI + ap);
    let (sin_alpha, cos_alpha) = libm::sincos(alpha);
    let sin_phi = sin_ap * cos_alpha - cos_ap * sin_alpha;
    let cos_phi = cos_ap * cos_alpha + sin_ap * sin_alpha;
    let k1 = cos_phi + cos_alpha;
    let k2 = sin_phi - sin_alpha * a.dot(b);
    let denom = (k2 * sin_phi + k1 * cos_phi) * sin_alpha;
    let cos_bp = if denom != 0.0 {
        ((k2 + (k2 * cos_phi - k1 * sin_phi) * cos_alpha) / denom).clamp(-1.0, 1.0)
    } else {
        1.0
    };
    let sin_bp = (1.0 - cos_bp * cos_bp).max(0.0).sqrt();
    let cp = cos_bp * a + sin_bp * orthonormal_part(c, a);
    let cos_theta = 1.0 - u[1] * (1.0 - cp.dot(b));
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let w = cos_theta * b + sin_theta * orthonormal_part(cp, b);
    Some((w.normalize(), omega))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::{hash64, sobol2};

    fn tri() -> [DVec3; 3] {
        [
            DVec3::new(-0.3, -0.2, 1.0),
            DVec3::new(0.8, 0.1, 0.6),
            DVec3::new(0.1, 0.9, 1.4),
        ]
    }

    /// Barycentric-style inside test: the ray from `p` along `w` crosses the triangle.
    fn inside(p: DVec3, v: &[DVec3; 3], w: DVec3) -> bool {
        let [a, b, c] = v.map(|q| q - p);
        let s = [a.cross(b).dot(w), b.cross(c).dot(w), c.cross(a).dot(w)];
        s.iter().all(|&x| x >= -1e-9) || s.iter().all(|&x| x <= 1e-9)
    }

    #[test]
    fn solid_angle_of_a_cube_face_is_a_sixth_of_the_sphere() {
        let p = DVec3::ZERO;
        let q = [
            DVec3::new(-1.0, -1.0, 1.0),
            DVec3::new(1.0, -1.0, 1.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(-1.0, 1.0, 1.0),
        ];
        let o = solid_angle(p, &[q[0], q[1], q[2]]) + solid_angle(p, &[q[0], q[2], q[3]]);
        assert!((o - 4.0 * PI / 6.0).abs() < 1e-12, "{o}");
        // A tiny far triangle: Ω ≈ area / r².
        let t = [
            DVec3::new(0.0, 0.0, 1e4),
            DVec3::new(1e-3, 0.0, 1e4),
            DVec3::new(0.0, 1e-3, 1e4),
        ];
        let exact = 0.5e-6 / 1e8;
        assert!((solid_angle(p, &t) / exact - 1.0).abs() < 1e-6);
    }

    #[test]
    fn samples_lie_in_the_triangle_and_are_uniform_in_solid_angle() {
        let (p, v) = (DVec3::new(0.1, 0.0, -0.2), tri());
        let omega = solid_angle(p, &v);
        assert!((spherical_triangle_pdf(p, &v) - 1.0 / omega).abs() < 1e-12);
        // Sub-triangle (v0, v1, midpoint of v1 v2): its share of the solid angle.
        let m = 0.5 * (v[1] + v[2]);
        let sub = [v[0], v[1], m];
        let share = solid_angle(p, &sub) / omega;
        let n = 1 << 14;
        let mut hits = 0;
        for k in 0..n {
            let u = sobol2(k, 0, 5).map(f64::from);
            let (w, o) = sample_spherical_triangle(p, &v, u).expect("sample");
            assert_eq!(o, omega);
            assert!(inside(p, &v, w), "sample {k} outside");
            hits += inside(p, &sub, w) as u32;
        }
        let frac = hits as f64 / n as f64;
        assert!((frac - share).abs() < 3e-3, "{frac} vs {share}");
    }

    #[test]
    fn round_trip_mean_of_cosine_matches_the_projected_solid_angle() {
        // E[cos θ]·Ω over uniform directions is ∫ cos θ dω, which the contour integral gives.
        let (p, v) = (DVec3::ZERO, tri());
        let n = DVec3::Z;
        let omega = solid_angle(p, &v);
        let m = 1 << 14;
        let mut sum = 0.0;
        for k in 0..m {
            let h = hash64(3, k as u64, 0, 0);
            let u = [
                (h >> 11) as f64 / (1u64 << 53) as f64,
                sobol2(k, 0, 9)[1] as f64,
            ];
            let (w, _) = sample_spherical_triangle(p, &v, u).expect("sample");
            sum += w.dot(n);
        }
        let est = sum / m as f64 * omega;
        let exact = crate::geometry::point_to_polygon(p, n, &v) * PI;
        assert!((est - exact).abs() < 2e-3 * exact, "{est} vs {exact}");
    }
}
