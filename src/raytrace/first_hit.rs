//! The camera ray's first hit, made independent of which of Embree's kernels answered.
//!
//! Embree's closest-hit query is exact up to f32 rounding, and that rounding depends on the
//! kernel the CPU selects (SSE, AVX2, AVX-512 compute the ray–triangle test with different
//! instructions): its `t` differs in the last bits, and a ray that passes within rounding of
//! a shared edge, a corner or a coplanar duplicate may be given either face. So the hit
//! Embree reports is only a candidate. [`Surfaces::resolve`] recomputes the distance to that
//! patch's plane in f64, gathers every patch whose own f64 intersection with the ray lies
//! within [`Surfaces::tolerance`] of it (inside its polygon, up to the same tolerance), and
//! returns the one with the lowest id. That answer depends on the scene and the ray only,
//! not on which candidate Embree found first, so images are bit-identical across CPUs
//! (docs/numerics.md, "Reproducibility").

use glam::{DVec3, Vec3};

use super::bvh::{Aabb, Bvh};
use crate::scene::Scene;

/// The patches' polygons in f64 and a hierarchy over their bounds, for [`Surfaces::resolve`].
pub(crate) struct Surfaces {
    /// `corners[start[p]..start[p + 1]]` are patch `p`'s corners, counter-clockwise.
    corners: Vec<DVec3>,
    start: Vec<usize>,
    normals: Vec<DVec3>,
    bvh: Bvh,
}

/// A resolved hit: the patch, the ray parameter and the point, both computed in f64.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Resolved {
    pub patch: u32,
    pub t: f64,
    pub point: DVec3,
}

impl Surfaces {
    pub fn new(scene: &Scene) -> Surfaces {
        let mut corners = Vec::new();
        let mut start = Vec::with_capacity(scene.patches.len() + 1);
        let mut normals = Vec::with_capacity(scene.patches.len());
        let mut boxes = Vec::with_capacity(scene.patches.len());
        for p in &scene.patches {
            start.push(corners.len());
            let first = corners.len();
            corners.extend(p.vertices.iter().map(|v| v.as_dvec3()));
            normals.push(p.normal.as_dvec3());
            boxes.push(Aabb::of(&corners[first..]));
        }
        start.push(corners.len());
        Surfaces {
            corners,
            start,
            normals,
            bvh: Bvh::new(boxes),
        }
    }

    fn polygon(&self, p: usize) -> &[DVec3] {
        &self.corners[self.start[p]..self.start[p + 1]]
    }

    /// How far apart two intersections may be and still be the same one: 64 f32 rounding
    /// steps at the larger of the point's magnitude and the scene's size `scale`.
    pub fn tolerance(point: DVec3, scale: f64) -> f64 {
        64.0 * f64::from(f32::EPSILON) * point.abs().max_element().max(scale)
    }

    /// `origin + t·dir` on patch `p`'s plane, if the ray is not parallel to it.
    fn plane_t(&self, p: usize, origin: DVec3, dir: DVec3) -> Option<f64> {
        let n = self.normals[p];
        let denom = n.dot(dir);
        if denom == 0.0 || !denom.is_finite() {
            return None;
        }
        let t = n.dot(self.polygon(p)[0] - origin) / denom;
        t.is_finite().then_some(t)
    }

    /// True if `x` (on patch `p`'s plane) lies inside its convex polygon, or within `tol` of
    /// its boundary.
    fn contains(&self, p: usize, x: DVec3, tol: f64) -> bool {
        let poly = self.polygon(p);
        let n = self.normals[p];
        (0..poly.len()).all(|k| {
            let a = poly[k];
            let b = poly[(k + 1) % poly.len()];
            let edge = b - a;
            let len = edge.length();
            len == 0.0 || edge.cross(x - a).dot(n) / len >= -tol
        })
    }

    /// The first hit of `origin + t·dir` given the patch Embree reported (see the module doc),
    /// or `None` if the ray is parallel to that patch's plane in f64 (the caller keeps
    /// Embree's answer).
    pub fn resolve(
        &self,
        candidate: u32,
        origin: Vec3,
        dir: Vec3,
        scale: f64,
        stack: &mut Vec<usize>,
    ) -> Option<Resolved> {
        let (o, d) = (origin.as_dvec3(), dir.as_dvec3());
        let t = self.plane_t(candidate as usize, o, d)?;
        let point = o + d * t;
        let tol = Surfaces::tolerance(point, scale);
        let reach = Aabb {
            lo: point - DVec3::splat(tol),
            hi: point + DVec3::splat(tol),
        };
        let mut best = Resolved {
            patch: candidate,
            t,
            point,
        };
        let dir_len = d.length();
        self.bvh.any(
            stack,
            &|b: &Aabb| b.lo.cmple(reach.hi).all() && reach.lo.cmple(b.hi).all(),
            &mut |q| {
                if q as u32 >= best.patch {
                    return false;
                }
                let Some(tq) = self.plane_t(q, o, d) else {
                    return false;
                };
                let xq = o + d * tq;
                if tq > 0.0 && ((tq - t) * dir_len).abs() <= tol && self.contains(q, xq, tol) {
                    best = Resolved {
                        patch: q as u32,
                        t: tq,
                        point: xq,
                    };
                }
                false
            },
        );
        Some(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Patch;

    fn square(id: u32, x0: f32, x1: f32) -> Patch {
        let v = vec![
            Vec3::new(x0, 0.0, 0.0),
            Vec3::new(x1, 0.0, 0.0),
            Vec3::new(x1, 1.0, 0.0),
            Vec3::new(x0, 1.0, 0.0),
        ];
        Patch::new(id, 0, id, v, [0.5; 3], [0.0; 3]).expect("a square")
    }

    #[test]
    fn a_ray_on_a_shared_edge_gets_the_lower_id_whichever_candidate_embree_gave() {
        // Two coplanar squares sharing the edge x = 1, a third copy of the second on top.
        let patches = vec![
            square(0, 0.0, 1.0),
            square(1, 1.0, 2.0),
            square(2, 1.0, 2.0),
        ];
        let scene = Scene::from_patches("edge", vec!["o".into()], patches);
        let s = Surfaces::new(&scene);
        let mut stack = Vec::new();
        let (o, d) = (Vec3::new(1.0, 0.5, 3.0), Vec3::new(0.0, 0.0, -1.0));
        for candidate in 0..3 {
            let r = s
                .resolve(candidate, o, d, 2.0, &mut stack)
                .expect("not parallel");
            assert_eq!(r.patch, 0, "candidate {candidate}");
            assert_eq!(r.t, 3.0);
        }
        // Away from the edge the duplicate pair resolves to its lower id; the first square
        // is not a candidate there.
        let o = Vec3::new(1.5, 0.5, 3.0);
        for candidate in 1..3 {
            assert_eq!(
                s.resolve(candidate, o, d, 2.0, &mut stack).map(|r| r.patch),
                Some(1)
            );
        }
        // A ray well inside one square keeps it.
        let o = Vec3::new(0.25, 0.5, 3.0);
        assert_eq!(
            s.resolve(0, o, d, 2.0, &mut stack).map(|r| r.patch),
            Some(0)
        );
    }

    #[test]
    fn the_hit_point_is_computed_in_f64_on_the_patch_plane() {
        let scene = Scene::from_patches("one", vec!["o".into()], vec![square(0, 0.0, 1.0)]);
        let s = Surfaces::new(&scene);
        let o = Vec3::new(0.3, 0.7, 0.1);
        let d = Vec3::new(0.1, -0.2, -0.3);
        let r = s
            .resolve(0, o, d, 1.0, &mut Vec::new())
            .expect("not parallel");
        let t = f64::from(0.1f32) / f64::from(0.3f32);
        assert!((r.t - t).abs() <= 1e-15 * t);
        assert!(r.point.z.abs() <= 1e-16, "{}", r.point.z);
    }
}
