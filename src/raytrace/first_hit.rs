//! A ray's first hit, made independent of which of Embree's kernels answered.
//!
//! Embree's closest-hit query is exact up to f32 rounding, and that rounding depends on the
//! kernel the CPU selects (SSE, AVX2, AVX-512 compute the ray–triangle test with different
//! instructions): its `t` differs in the last bits, and a ray that passes within rounding of
//! a shared edge, a corner or a coplanar duplicate may be given either face, or slip between
//! two. So the hit Embree reports on the grown triangles (`super::grown`) is only a
//! candidate. [`Surfaces::resolve`] recomputes the distance to that patch's plane in f64,
//! gathers every patch whose own f64 intersection with the ray lies within
//! [`Surfaces::tolerance`] of it (inside its polygon up to [`Surfaces::rim`], within the
//! caller's range of `t`), and returns the one with the lowest id, or rejects the candidate
//! so that the caller casts on past it. That answer depends on the scene and the ray only,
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

    /// How far outside its polygon a hit still counts: 8 f32 rounding steps, as
    /// [`Surfaces::tolerance`]. Above the kernels' disagreement on which side of an edge a
    /// ray passes, and a quarter of the triangles' growth (`grown::margin`), so every hit it
    /// accepts lies well inside a grown triangle.
    pub fn rim(point: DVec3, scale: f64) -> f64 {
        8.0 * f64::from(f32::EPSILON) * point.abs().max_element().max(scale)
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

    /// The first hit of `origin + t·dir` within `range` (of `t`) given the patch Embree
    /// reported (see the module doc).
    ///
    /// Every patch the ray meets within [`Surfaces::tolerance`] of the candidate's f64
    /// intersection, inside its polygon up to [`Surfaces::rim`] and with `t` inside `range`,
    /// is a hit; the lowest id wins. If none is, the candidate is `Rejected` and the caller
    /// casts on from `past`, the end of the window examined. `Parallel` if the ray lies in
    /// the candidate's plane in f64 (the caller keeps Embree's answer).
    pub fn resolve(
        &self,
        candidate: u32,
        origin: Vec3,
        dir: Vec3,
        scale: f64,
        range: (f64, f64),
        stack: &mut Vec<usize>,
    ) -> Resolution {
        let (o, d) = (origin.as_dvec3(), dir.as_dvec3());
        let Some(t) = self.plane_t(candidate as usize, o, d) else {
            return Resolution::Parallel;
        };
        let point = o + d * t;
        let tol = Surfaces::tolerance(point, scale);
        let rim = Surfaces::rim(point, scale);
        let dir_len = d.length();
        let accepts = |q: usize, tq: f64, xq: DVec3| {
            tq > range.0 && tq < range.1 && self.contains(q, xq, rim)
        };
        let mut best = accepts(candidate as usize, t, point).then_some(Resolved {
            patch: candidate,
            t,
            point,
        });
        let reach = Aabb {
            lo: point - DVec3::splat(tol),
            hi: point + DVec3::splat(tol),
        };
        self.bvh.any(
            stack,
            &|b: &Aabb| b.lo.cmple(reach.hi).all() && reach.lo.cmple(b.hi).all(),
            &mut |q| {
                if best.is_some_and(|b| q as u32 >= b.patch) || q as u32 == candidate {
                    return false;
                }
                let Some(tq) = self.plane_t(q, o, d) else {
                    return false;
                };
                let xq = o + d * tq;
                if ((tq - t) * dir_len).abs() <= tol && accepts(q, tq, xq) {
                    best = Some(Resolved {
                        patch: q as u32,
                        t: tq,
                        point: xq,
                    });
                }
                false
            },
        );
        match best {
            Some(r) => Resolution::Hit(r),
            None => Resolution::Rejected {
                past: t + tol / dir_len,
            },
        }
    }
}

/// What [`Surfaces::resolve`] made of a candidate.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Resolution {
    /// The first hit.
    Hit(Resolved),
    /// No patch near the candidate is hit inside its polygon and range: cast on from `past`.
    Rejected { past: f64 },
    /// The ray lies in the candidate's plane in f64.
    Parallel,
}

impl Resolution {
    #[cfg(test)]
    fn patch(self) -> Option<u32> {
        match self {
            Resolution::Hit(r) => Some(r.patch),
            _ => None,
        }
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
            let Resolution::Hit(r) = s.resolve(candidate, o, d, 2.0, ANY, &mut stack) else {
                panic!("candidate {candidate} is hit");
            };
            assert_eq!(r.patch, 0, "candidate {candidate}");
            assert_eq!(r.t, 3.0);
        }
        // Away from the edge the duplicate pair resolves to its lower id; the first square
        // is not a candidate there.
        let o = Vec3::new(1.5, 0.5, 3.0);
        for candidate in 1..3 {
            assert_eq!(
                s.resolve(candidate, o, d, 2.0, ANY, &mut stack).patch(),
                Some(1)
            );
        }
        // A ray well inside one square keeps it.
        let o = Vec3::new(0.25, 0.5, 3.0);
        assert_eq!(s.resolve(0, o, d, 2.0, ANY, &mut stack).patch(), Some(0));
        // A candidate found in its grown rim, outside every polygon by more than the
        // tolerance, is rejected and the caller casts on past it.
        let o = Vec3::new(-1e-3, 0.5, 3.0);
        match s.resolve(0, o, d, 2.0, ANY, &mut stack) {
            Resolution::Rejected { past } => assert!(past > 3.0 && past < 3.0 + 1e-4, "{past}"),
            r => panic!("{r:?}"),
        }
        // A hit outside the range is rejected too.
        let o = Vec3::new(0.25, 0.5, 3.0);
        assert!(s
            .resolve(0, o, d, 2.0, (0.0, 2.9), &mut stack)
            .patch()
            .is_none());
    }

    const ANY: (f64, f64) = (0.0, f64::INFINITY);

    #[test]
    fn the_hit_point_is_computed_in_f64_on_the_patch_plane() {
        let scene = Scene::from_patches("one", vec!["o".into()], vec![square(0, 0.0, 1.0)]);
        let s = Surfaces::new(&scene);
        let o = Vec3::new(0.3, 0.7, 0.1);
        let d = Vec3::new(0.1, -0.2, -0.3);
        let Resolution::Hit(r) = s.resolve(0, o, d, 1.0, ANY, &mut Vec::new()) else {
            panic!("a hit");
        };
        let t = f64::from(0.1f32) / f64::from(0.3f32);
        assert!((r.t - t).abs() <= 1e-15 * t);
        assert!(r.point.z.abs() <= 1e-16, "{}", r.point.z);
    }
}
