//! The patches' triangles grown by a margin, so that no kernel of Embree's misses a hit that
//! the f64 test of [`super::first_hit`] accepts.
//!
//! Embree's triangle test is not watertight on every kernel: a ray through the shared edge of
//! two leaves (or two faces of a mesh) may slip between them under one kernel and hit one of
//! them under another, and a ray within rounding of an open edge may hit or miss. A candidate
//! hit can be checked in f64 afterwards, but a miss cannot. So the queries whose answer must
//! not depend on the CPU ([`super::Tracer::first_hit`], [`super::Tracer::blocked`]) run on a
//! second scene whose every triangle is grown outwards in its plane by [`margin`]: twice the
//! tolerance within which the f64 test accepts a hit. Every hit the f64 test can accept then
//! lies well inside a grown triangle, where every kernel reports it; hits in the grown rim
//! are rejected in f64, whichever kernel reported them, and the ray is cast on past them.

use glam::{DVec3, Vec3};

use crate::scene::Scene;

/// How far each edge is moved outwards at a corner `v` of a scene of size `scale`: 32 f32
/// rounding steps at the larger of the two, four times `Surfaces::rim`.
pub(crate) fn margin(v: DVec3, scale: f64) -> f64 {
    32.0 * f64::from(f32::EPSILON) * v.abs().max_element().max(scale)
}

/// A corner never moves further than this many margins (at the tip of a sliver, where the
/// offset edges meet far out).
const MAX_STRETCH: f64 = 64.0;

/// The fan triangles of every patch of `scene`, grown by [`margin`], as separate corners:
/// `(vertices, triangles, triangle → patch)`, in the order `Tracer::new` fans them.
pub(crate) fn grown_triangles(scene: &Scene, scale: f64) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for p in &scene.patches {
        let v: Vec<DVec3> = p.vertices.iter().map(|c| c.as_dvec3()).collect();
        for k in 1..v.len().saturating_sub(1) {
            let base = vertices.len() as u32;
            vertices.extend(grow([v[0], v[k], v[k + 1]], scale));
            triangles.push([base, base + 1, base + 2]);
        }
    }
    (vertices, triangles)
}

/// Triangle `t` with each edge moved outwards in its plane by the margin at its corners.
/// A degenerate triangle is returned as it is.
fn grow(t: [DVec3; 3], scale: f64) -> [Vec3; 3] {
    let n = (t[1] - t[0]).cross(t[2] - t[0]);
    let len = n.length();
    if len == 0.0 || !len.is_finite() {
        return t.map(|c| c.as_vec3());
    }
    let n = n / len;
    let delta = t.iter().map(|&c| margin(c, scale)).fold(0.0f64, f64::max);
    // Outward normal of the edge a → b of a counter-clockwise triangle about n.
    let outward = |a: DVec3, b: DVec3| (b - a).cross(n).normalize_or_zero();
    let mut out = [Vec3::ZERO; 3];
    for (i, slot) in out.iter_mut().enumerate() {
        let (u, v, w) = (t[(i + 2) % 3], t[i], t[(i + 1) % 3]);
        let (o1, o2) = (outward(u, v), outward(v, w));
        // The point on both offset edge lines: (p − v)·o1 = (p − v)·o2 = delta.
        let denom = 1.0 + o1.dot(o2);
        let mut shift = if denom > 0.0 {
            (o1 + o2) * (delta / denom)
        } else {
            DVec3::ZERO
        };
        let reach = shift.length();
        if reach > MAX_STRETCH * delta {
            shift *= MAX_STRETCH * delta / reach;
        }
        *slot = (v + shift).as_vec3();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_edge_moves_out_by_the_margin_and_the_triangle_stays_in_its_plane() {
        let t = [
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(3.0, 0.0, 1.0),
            DVec3::new(0.0, 4.0, 1.0),
        ];
        let g = grow(t, 5.0).map(|c| c.as_dvec3());
        let delta = margin(DVec3::new(3.0, 4.0, 1.0), 5.0);
        for c in g {
            assert!((c.z - 1.0).abs() < 1e-7, "{c}");
        }
        // Distance of each grown edge's line from the original's, in the plane.
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            let o = (b - a).cross(DVec3::Z).normalize();
            let (ga, gb) = (g[i], g[(i + 1) % 3]);
            for p in [ga, gb] {
                let d = (p - a).dot(o);
                assert!(
                    (d - delta).abs() < 0.05 * delta,
                    "edge {i}: {d:e} against {delta:e}"
                );
            }
        }
    }

    #[test]
    fn a_sliver_tip_moves_at_most_the_stretch_limit() {
        let t = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1e-9, 0.0),
        ];
        let g = grow(t, 1.0);
        let delta = margin(DVec3::ONE, 1.0);
        for (c, o) in g.iter().zip(t) {
            assert!((c.as_dvec3() - o).length() <= MAX_STRETCH * delta * 1.001);
        }
    }
}
