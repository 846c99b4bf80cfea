//! Lambert's contour formula for the point-to-polygon form factor, computed here, never by
//! the engine.

use glam::DVec3;
use std::f64::consts::PI;

/// `F_{dA→P} = 1/(2π) |Σ_k γ_k n·(R_k × R_{k+1}) / |R_k × R_{k+1}||` from the point `x` with
/// unit normal `n` to the polygon `poly`, which must lie wholly above the plane of `x` (no
/// clipping to the hemisphere is done). `γ_k` is the angle between `R_k = v_k − x` and
/// `R_{k+1}`.
pub fn point_to_polygon(x: DVec3, n: DVec3, poly: &[DVec3]) -> f64 {
    let mut sum = 0.0;
    for k in 0..poly.len() {
        let (a, b) = (poly[k] - x, poly[(k + 1) % poly.len()] - x);
        let c = a.cross(b);
        let gamma = c.length().atan2(a.dot(b));
        sum += gamma * n.dot(c) / c.length();
    }
    (sum / (2.0 * PI)).abs()
}

#[test]
fn a_small_square_overhead_is_its_area_over_pi() {
    let s = 1e-3;
    let sq = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .map(|(a, b)| DVec3::new(a * s / 2.0, b * s / 2.0, 1.0));
    let f = point_to_polygon(DVec3::ZERO, DVec3::Z, &sq);
    assert!((f - s * s / PI).abs() < 1e-6 * s * s, "{f}");
}
