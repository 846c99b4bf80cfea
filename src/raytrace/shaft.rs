//! Shaft culling (Haines & Wallace 1991): does any other patch lie between two patches?
//!
//! The shaft of a pair is the convex hull of its two convex polygons. Its faces are the
//! planes through an edge of one polygon and a corner of the other that support every corner
//! of both (plus either polygon's own plane when it supports the rest). A third patch can
//! only block the pair if it crosses the hull's interior; it is ruled out when all its
//! corners lie outside (or on) one hull face, or when every hull corner lies on one side of
//! its own plane. Candidates come from a bounding-volume hierarchy over the patches' boxes,
//! pruned by the same face planes, with an early exit at the first patch that may block.
//! The test is conservative: "empty" is exact, "maybe occupied" may be a false alarm, which
//! only costs rays.

use std::cell::RefCell;

use glam::DVec3;

use super::bvh::{Aabb, Bvh};
use crate::scene::Scene;

/// Shaft tests over one scene.
pub struct Shafts<'a> {
    scene: &'a Scene,
    bvh: Bvh,
    corners: Vec<Vec<DVec3>>,
}

/// A plane `n·p ≤ d` bounding the shaft (outside where `n·p > d`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Face {
    pub n: DVec3,
    pub d: f64,
}

impl<'a> Shafts<'a> {
    pub fn new(scene: &'a Scene) -> Self {
        let corners: Vec<Vec<DVec3>> = scene
            .patches
            .iter()
            .map(|p| p.vertices.iter().map(|v| v.as_dvec3()).collect())
            .collect();
        let boxes = corners.iter().map(|c| Aabb::of(c)).collect();
        Shafts {
            scene,
            bvh: Bvh::new(boxes),
            corners,
        }
    }

    /// True if no patch other than `i` and `j` can intersect the shaft between them.
    pub fn is_empty(&self, i: usize, j: usize) -> bool {
        SCRATCH.with(|s| {
            let (faces, stack) = &mut *s.borrow_mut();
            self.is_empty_with(&self.corners[i], &self.corners[j], [i, j], faces, stack)
        })
    }

    /// Appends to `out` every patch other than `i` and `j` that may intersect the shaft
    /// between them (the same conservative test as [`Shafts::is_empty`], without its early
    /// exit), in ascending order: the occluders an exact visibility computation must
    /// project.
    pub fn occupants(&self, i: usize, j: usize, out: &mut Vec<usize>) {
        SCRATCH.with(|s| {
            let (faces, stack) = &mut *s.borrow_mut();
            let start = out.len();
            self.visit_with(
                &self.corners[i],
                &self.corners[j],
                [i, j],
                faces,
                stack,
                &mut |k| {
                    out.push(k);
                    false
                },
            );
            out[start..].sort_unstable();
        })
    }

    /// True if no patch other than those in `skip` can intersect the shaft between the convex
    /// polygons `a` and `b` (pieces of patches, e.g. hierarchical elements, whose own patches
    /// are the ones skipped).
    pub fn is_empty_between(&self, a: &[DVec3], b: &[DVec3], skip: [usize; 2]) -> bool {
        SCRATCH.with(|s| {
            let (faces, stack) = &mut *s.borrow_mut();
            self.is_empty_with(a, b, skip, faces, stack)
        })
    }

    /// [`Shafts::is_empty`] with the face list and traversal stack supplied (reused across
    /// pairs: the test runs for every unculled pair, and allocating per pair made the
    /// threads queue on the allocator's lock).
    fn is_empty_with(
        &self,
        ci: &[DVec3],
        cj: &[DVec3],
        skip: [usize; 2],
        faces: &mut Vec<Face>,
        stack: &mut Vec<usize>,
    ) -> bool {
        !self.visit_with(ci, cj, skip, faces, stack, &mut |_| true)
    }

    /// Calls `found` with each patch other than `i` and `j` that may block the shaft between
    /// `ci` and `cj`, until it returns true; returns whether it did.
    fn visit_with(
        &self,
        ci: &[DVec3],
        cj: &[DVec3],
        [i, j]: [usize; 2],
        faces: &mut Vec<Face>,
        stack: &mut Vec<usize>,
        found: &mut dyn FnMut(usize) -> bool,
    ) -> bool {
        let tol = 1e-6 * size(ci, cj);
        hull_faces(ci, cj, tol, faces);
        let faces = &faces[..];
        let hull = Aabb::of(ci).union(&Aabb::of(cj));
        let scene = self.scene;
        self.bvh.any(
            stack,
            &|b: &Aabb| b.overlaps(&hull, tol) && !box_outside_any(b, faces, tol),
            &mut |k: usize| {
                k != i
                    && k != j
                    && may_block(
                        &self.corners[k],
                        scene.patches[k].normal.as_dvec3(),
                        ci,
                        cj,
                        faces,
                        tol,
                    )
                    && found(k)
            },
        )
    }
}

/// Length scale of a pair: its bounding box diagonal.
fn size(a: &[DVec3], b: &[DVec3]) -> f64 {
    let bb = Aabb::of(a).union(&Aabb::of(b));
    (bb.hi - bb.lo).length()
}

thread_local! {
    /// Per-thread face list and BVH stack for [`Shafts::is_empty`].
    static SCRATCH: RefCell<(Vec<Face>, Vec<usize>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// The supporting planes of the convex hull of two convex polygons (outward normals), written
/// into `faces` (cleared first).
/// A plane is kept when every corner is on its inner side within `tol` (a length).
pub(crate) fn hull_faces(a: &[DVec3], b: &[DVec3], tol: f64, faces: &mut Vec<Face>) {
    faces.clear();
    let all = || a.iter().chain(b.iter());
    let mut try_plane = |n: DVec3, p: DVec3| {
        let len = n.length();
        if len == 0.0 {
            return;
        }
        // Signed distances unnormalised (tolerance scaled by |n|); most candidates cut the
        // hull, and the loop stops at the first corner on each side.
        let (t, d) = (tol * len, n.dot(p));
        let (mut above, mut below) = (false, false);
        for q in all() {
            let s = n.dot(*q) - d;
            above |= s > t;
            below |= s < -t;
            if above && below {
                return;
            }
        }
        let (n, d) = (n / len, d / len);
        let face = if !above {
            Face { n, d }
        } else {
            Face { n: -n, d: -d }
        };
        // Parallel edges give the same plane more than once (box-shaped scenes: most of
        // them); each copy would be tested again at every BVH node. Dropping a face only
        // enlarges the hull, so the test stays conservative whatever the tolerance.
        let same = |g: &Face| g.n.dot(face.n) > 1.0 - 1e-12 && (g.d - face.d).abs() <= tol;
        if !faces.iter().any(same) {
            faces.push(face);
        }
    };
    for (p, q) in [(a, b), (b, a)] {
        let m = p.len();
        try_plane((p[1] - p[0]).cross(p[2] - p[0]), p[0]);
        for k in 0..m {
            let (e0, e1) = (p[k], p[(k + 1) % m]);
            for v in q {
                try_plane((e1 - e0).cross(*v - e0), e0);
            }
        }
    }
}

/// True if the whole box lies outside (or on) one of the faces.
fn box_outside_any(b: &Aabb, faces: &[Face], tol: f64) -> bool {
    let c = 0.5 * (b.lo + b.hi);
    let h = 0.5 * (b.hi - b.lo);
    faces
        .iter()
        .any(|f| f.n.dot(c) - f.n.abs().dot(h) - f.d >= -tol)
}

/// True unless a separating plane shows that polygon `k` misses the hull's interior.
fn may_block(k: &[DVec3], nk: DVec3, a: &[DVec3], b: &[DVec3], faces: &[Face], tol: f64) -> bool {
    let outside = |f: &Face| k.iter().all(|v| f.n.dot(*v) - f.d >= -tol);
    if faces.iter().any(outside) {
        return false;
    }
    let dk = nk.dot(k[0]);
    let (lo, hi) =
        a.iter()
            .chain(b.iter())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
                let s = nk.dot(*q) - dk;
                (lo.min(s), hi.max(s))
            });
    !(lo >= -tol || hi <= tol)
}
