//! Splits a planar convex polygon into patches whose edges are no longer than a given length.
//!
//! Triangles are cut into `k²` similar triangles (`k = ⌈longest edge / L⌉`); quadrilaterals into
//! an `n × m` bilinear grid, whose cells stay planar and convex and whose edges interpolate the
//! quad's opposite edges (so none is longer than `L`). Other polygons are fanned into triangles
//! first.

use glam::Vec3;

/// How many pieces [`subdivide`] will make of `poly` for edge length `size`; `None` if the
/// count does not fit in a `u64`.
pub fn patch_count(poly: &[Vec3], size: f32) -> Option<u64> {
    let squared = |t: &[Vec3]| triangle_divisions(t, size).and_then(|k| k.checked_mul(k));
    match poly.len() {
        3 => squared(poly),
        4 => {
            let (n, m) = quad_divisions(poly, size)?;
            n.checked_mul(m)
        }
        _ => (1..poly.len() - 1).try_fold(0u64, |sum, k| {
            sum.checked_add(squared(&[poly[0], poly[k], poly[k + 1]])?)
        }),
    }
}

/// Pieces of `poly` (counter-clockwise, planar, convex) with no edge longer than `size`.
pub fn subdivide(poly: &[Vec3], size: f32) -> Vec<Vec<Vec3>> {
    match poly.len() {
        3 => split_triangle([poly[0], poly[1], poly[2]], size),
        4 => split_quad([poly[0], poly[1], poly[2], poly[3]], size),
        _ => (1..poly.len() - 1)
            .flat_map(|k| split_triangle([poly[0], poly[k], poly[k + 1]], size))
            .collect(),
    }
}

/// Pieces along an edge of `length`: `⌈length / size⌉` (at least 1), `None` beyond 2³².
/// No face can be split into more pieces per side than that within the patch limit, and the
/// bound keeps the squares and products of the counts inside a `u64`.
fn divisions(length: f32, size: f32) -> Option<u64> {
    let k = (f64::from(length) / f64::from(size)).ceil();
    (k.is_finite() && k <= f64::from(u32::MAX)).then(|| (k as u64).max(1))
}

fn triangle_divisions(t: &[Vec3], size: f32) -> Option<u64> {
    let longest = (0..3)
        .map(|k| t[k].distance(t[(k + 1) % 3]))
        .fold(0.0, f32::max);
    divisions(longest, size)
}

fn quad_divisions(q: &[Vec3], size: f32) -> Option<(u64, u64)> {
    let u = q[0].distance(q[1]).max(q[3].distance(q[2]));
    let v = q[0].distance(q[3]).max(q[1].distance(q[2]));
    Some((divisions(u, size)?, divisions(v, size)?))
}

fn split_triangle(t: [Vec3; 3], size: f32) -> Vec<Vec<Vec3>> {
    let k = triangle_divisions(&t, size).unwrap_or(1) as usize;
    if k == 1 {
        return vec![t.to_vec()];
    }
    // Lattice point (a, b) = t0 + a/k (t1 - t0) + b/k (t2 - t0), a + b ≤ k.
    let p = |a: usize, b: usize| {
        let (fa, fb) = (a as f32 / k as f32, b as f32 / k as f32);
        t[0] + (t[1] - t[0]) * fa + (t[2] - t[0]) * fb
    };
    let mut out = Vec::with_capacity(k * k);
    for b in 0..k {
        for a in 0..k - b {
            out.push(vec![p(a, b), p(a + 1, b), p(a, b + 1)]);
            if a + b + 1 < k {
                out.push(vec![p(a + 1, b), p(a + 1, b + 1), p(a, b + 1)]);
            }
        }
    }
    out
}

fn split_quad(q: [Vec3; 4], size: f32) -> Vec<Vec<Vec3>> {
    let (n, m) = quad_divisions(&q, size).unwrap_or((1, 1));
    let (n, m) = (n as usize, m as usize);
    if n == 1 && m == 1 {
        return vec![q.to_vec()];
    }
    let p = |a: usize, b: usize| {
        let (s, t) = (a as f32 / n as f32, b as f32 / m as f32);
        let bottom = q[0].lerp(q[1], s);
        let top = q[3].lerp(q[2], s);
        bottom.lerp(top, t)
    };
    let mut out = Vec::with_capacity(n * m);
    for b in 0..m {
        for a in 0..n {
            out.push(vec![p(a, b), p(a + 1, b), p(a + 1, b + 1), p(a, b + 1)]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::polygon_frame;

    fn area(polys: &[Vec<Vec3>]) -> f64 {
        polys
            .iter()
            .map(|p| polygon_frame(p).map_or(0.0, |f| f.0))
            .sum()
    }

    fn longest(polys: &[Vec<Vec3>]) -> f32 {
        polys
            .iter()
            .flat_map(|p| (0..p.len()).map(move |k| p[k].distance(p[(k + 1) % p.len()])))
            .fold(0.0, f32::max)
    }

    #[test]
    fn quad_grid_keeps_area_and_edge_bound() {
        let q = [
            Vec3::ZERO,
            Vec3::new(3.0, 0.0, 0.0),
            Vec3::new(2.5, 2.0, 0.0),
            Vec3::new(0.2, 1.0, 0.0),
        ];
        let parts = subdivide(&q, 0.4);
        assert_eq!(Some(parts.len() as u64), patch_count(&q, 0.4));
        assert!(longest(&parts) <= 0.4 * (1.0 + 1e-5));
        let whole = polygon_frame(&q).map(|f| f.0).unwrap_or(0.0);
        assert!((area(&parts) - whole).abs() < 1e-5 * whole);
    }

    #[test]
    fn triangle_lattice_keeps_area_edges_and_orientation() {
        let t = [
            Vec3::ZERO,
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
        ];
        let parts = subdivide(&t, 0.5);
        assert_eq!(parts.len(), 25); // hypotenuse √5 ≈ 2.24 → 5 divisions
        assert!(longest(&parts) <= 0.5 * (1.0 + 1e-5));
        assert!((area(&parts) - 1.0).abs() < 1e-5);
        for p in &parts {
            let n = polygon_frame(p).map(|f| f.1).unwrap_or(Vec3::ZERO);
            assert!(n.dot(Vec3::Z) > 0.999, "piece flipped: {p:?}");
        }
    }

    #[test]
    fn counts_beyond_u64_are_none_not_wrapped() {
        let t = [
            Vec3::ZERO,
            Vec3::new(1000.0, 0.0, 0.0),
            Vec3::new(0.0, 1000.0, 0.0),
        ];
        let q = [t[0], t[1], Vec3::new(1000.0, 1000.0, 0.0), t[2]];
        // ⌈√2·1000 / 1e-15⌉ ≈ 1.4·10¹⁸ divisions per side: its square is beyond u64.
        assert_eq!(patch_count(&t, 1e-15), None);
        assert_eq!(patch_count(&q, 1e-15), None);
        // 1000 / 0.5 = 2000 per side: the triangle's 2829² pieces, the quad's 2000².
        assert_eq!(patch_count(&t, 0.5), Some(2829 * 2829));
        assert_eq!(patch_count(&q, 0.5), Some(2000 * 2000));
    }
}
