//! The exact form factor from a point to the part of a polygon it sees past occluders.
//!
//! From `x` (unit normal `n_x`), the source polygon `j` is first clipped to the half-space in
//! front of `x`'s tangent plane (`J`). Each occluder is clipped to the pyramid with apex `x`
//! and base `J` (the planes through `x` and each edge of `J`, and `j`'s plane): what is left
//! is exactly the part of it that stands between `x` and `J`, whichever way it faces, also
//! when it crosses `x`'s tangent plane or `j`'s plane. That part is projected centrally from
//! `x` onto `j`'s plane, `y = x + (p − x) h / (h − d(p))` (`h`, `d(p)` the heights of `x`
//! and `p` above `j`'s plane), which keeps it convex and inside `J`. The shadows are merged
//! into disjoint convex pieces (each new shadow minus every piece so far, split edge by edge:
//! overlapping shadows are not subtracted twice), and
//!
//! `F_dx→visible = F_dx→J − Σ_pieces F_dx→piece`,
//!
//! every term by Lambert's contour formula ([`super::lambert::contour`]), exact for convex
//! polygons. No term is sampled: the only error is rounding.
//!
//! All inputs are convex, so a difference of convex polygons needs no general polygon
//! boolean: `C ∖ Q` is the parts of `C` outside each edge line of `Q` in turn, every one
//! a Sutherland–Hodgman clip ([`super::clip::clip_polygon`]) in f64 with no snapping of
//! coordinates to a grid.

use glam::DVec3;

use super::clip::{clip_polygon, with_clipped};
use super::lambert::contour;

/// Pieces thinner than this fraction of the source's area (twice the area over the squared
/// extent of `J`) are dropped: their form factor is below the rounding of the sum.
const SLIVER: f64 = 1e-14;

/// What is left of `F_dx→J` after the shadows, relative to it, below which it is rounding
/// (a few ulps per contour term).
const ROUNDING: f64 = 64.0 * f64::EPSILON;

/// Reusable buffers for [`visible_form_factor`] (one per thread, to keep allocation out of
/// the quadrature's inner loop).
#[derive(Default)]
pub struct VisibleScratch {
    pieces: Vec<Vec<DVec3>>,
    frags: Vec<Vec<DVec3>>,
    next: Vec<Vec<DVec3>>,
    a: Vec<DVec3>,
    b: Vec<DVec3>,
}

/// `F_dx→j` counting only the part of the source polygon `source` (unit normal `nj`) that
/// `x` (unit normal `nx`) sees past every polygon in `occluders`; 0 when `x` is behind the
/// source's plane (faces are one-sided; occluders block from both sides).
pub fn visible_form_factor(
    x: DVec3,
    nx: DVec3,
    source: &[DVec3],
    nj: DVec3,
    occluders: &[Vec<DVec3>],
    scratch: &mut VisibleScratch,
) -> f64 {
    let h = (x - source[0]).dot(nj);
    if h <= 0.0 {
        return 0.0;
    }
    with_clipped(source, x, nx, |seen| {
        if seen.is_empty() {
            return 0.0;
        }
        let whole = contour(x, nx, seen);
        let shadowed = shadow_form_factor(x, nx, seen, nj, h, occluders, scratch);
        let left = whole - shadowed;
        // A difference at the rounding of its terms is a point that sees nothing: 0, so a
        // closed wall does not leak light at 1e-17.
        if left <= ROUNDING * whole {
            0.0
        } else {
            left.min(whole)
        }
    })
}

/// `Σ F_dx→piece` over the disjoint convex pieces of the union of the occluders' shadows on
/// `seen` (the source clipped to `x`'s hemisphere, at height `h` below `x`).
fn shadow_form_factor(
    x: DVec3,
    nx: DVec3,
    seen: &[DVec3],
    nj: DVec3,
    h: f64,
    occluders: &[Vec<DVec3>],
    s: &mut VisibleScratch,
) -> f64 {
    let extent = extent2(seen);
    let min_area2 = SLIVER * extent;
    s.pieces.clear();
    for occ in occluders {
        if !pyramid_clip(x, seen, nj, occ, &mut s.a, &mut s.b) {
            continue;
        }
        if !project(x, nj, h, &mut s.a) || area2(&s.a, nj) <= min_area2 {
            continue;
        }
        orient(&mut s.a, nj);
        s.frags.clear();
        s.frags.push(s.a.clone());
        for q in &s.pieces {
            s.next.clear();
            for f in &s.frags {
                subtract(f, q, nj, min_area2, &mut s.next, &mut s.b);
            }
            std::mem::swap(&mut s.frags, &mut s.next);
            if s.frags.is_empty() {
                break;
            }
        }
        s.pieces.append(&mut s.frags);
    }
    s.pieces.iter().map(|p| contour(x, nx, p)).sum()
}

/// Clips `occ` to the pyramid of apex `x` over `seen` (base on the source's plane), into
/// `out`; false if nothing with area is left. `tmp` is scratch.
fn pyramid_clip(
    x: DVec3,
    seen: &[DVec3],
    nj: DVec3,
    occ: &[DVec3],
    out: &mut Vec<DVec3>,
    tmp: &mut Vec<DVec3>,
) -> bool {
    let centre = seen.iter().copied().sum::<DVec3>() / seen.len() as f64;
    out.clear();
    out.extend_from_slice(occ);
    let base = seen[0];
    clip_into(out, tmp, |v| (v - base).dot(nj));
    let m = seen.len();
    for k in 0..m {
        if out.len() < 3 {
            return false;
        }
        let side = (seen[k] - x).cross(seen[(k + 1) % m] - x);
        let sign = if (centre - x).dot(side) >= 0.0 {
            1.0
        } else {
            -1.0
        };
        let side = side * sign;
        clip_into(out, tmp, |v| (v - x).dot(side));
    }
    out.len() >= 3
}

/// Replaces `poly` by its part where `distance ≥ 0`, using `tmp` as scratch.
fn clip_into(poly: &mut Vec<DVec3>, tmp: &mut Vec<DVec3>, distance: impl Fn(DVec3) -> f64) {
    tmp.clear();
    clip_polygon(poly, distance, &mut |v| tmp.push(v));
    std::mem::swap(poly, tmp);
}

/// Projects `poly` (inside the pyramid) centrally from `x` onto the source's plane, `h` below
/// `x`; false if a corner is at the apex (a polygon through `x` is seen edge-on).
fn project(x: DVec3, nj: DVec3, h: f64, poly: &mut [DVec3]) -> bool {
    for p in poly.iter_mut() {
        let drop = (x - *p).dot(nj);
        if drop <= h * 1e-12 {
            return false;
        }
        *p = x + (*p - x) * (h / drop);
    }
    true
}

/// Twice the signed area of a planar polygon along `n`.
fn signed_area2(poly: &[DVec3], n: DVec3) -> f64 {
    let o = poly[0];
    (1..poly.len() - 1)
        .map(|k| (poly[k] - o).cross(poly[k + 1] - o).dot(n))
        .sum()
}

/// Twice the area of a planar polygon with normal `n` (0 for fewer than three corners).
fn area2(poly: &[DVec3], n: DVec3) -> f64 {
    if poly.len() < 3 {
        return 0.0;
    }
    signed_area2(poly, n).abs()
}

/// Squared diagonal of the polygon's bounding box.
fn extent2(poly: &[DVec3]) -> f64 {
    let (lo, hi) = poly.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), v| (lo.min(*v), hi.max(*v)),
    );
    (hi - lo).length_squared()
}

/// Makes `poly` counter-clockwise about `n`.
fn orient(poly: &mut [DVec3], n: DVec3) {
    if signed_area2(poly, n) < 0.0 {
        poly.reverse();
    }
}

/// Appends to `out` the convex pieces of `c ∖ q` (both convex, counter-clockwise about `n`,
/// in one plane): the part of `c` outside the first edge line of `q`, then of what is left
/// the part outside the second, and so on; what is left at the end lies in `q`. Pieces of
/// twice-area `min_area2` or less are dropped.
fn subtract(
    c: &[DVec3],
    q: &[DVec3],
    n: DVec3,
    min_area2: f64,
    out: &mut Vec<Vec<DVec3>>,
    tmp: &mut Vec<DVec3>,
) {
    if !boxes_overlap(c, q) {
        out.push(c.to_vec());
        return;
    }
    let mut rest = c.to_vec();
    let m = q.len();
    for k in 0..m {
        let a = q[k];
        let inward = n.cross(q[(k + 1) % m] - a);
        let mut outside = Vec::with_capacity(rest.len() + 1);
        clip_polygon(&rest, |v| -(v - a).dot(inward), &mut |v| outside.push(v));
        if area2(&outside, n) > min_area2 {
            out.push(outside);
        }
        clip_into(&mut rest, tmp, |v| (v - a).dot(inward));
        if area2(&rest, n) <= min_area2 {
            return;
        }
    }
}

/// Whether the bounding boxes of two polygons overlap.
fn boxes_overlap(a: &[DVec3], b: &[DVec3]) -> bool {
    let bounds = |p: &[DVec3]| {
        p.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), v| (lo.min(*v), hi.max(*v)),
        )
    };
    let ((alo, ahi), (blo, bhi)) = (bounds(a), bounds(b));
    alo.cmple(bhi).all() && blo.cmple(ahi).all()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::point_to_polygon;

    fn rect(x0: f64, x1: f64, y0: f64, y1: f64, z: f64) -> Vec<DVec3> {
        vec![
            DVec3::new(x0, y0, z),
            DVec3::new(x1, y0, z),
            DVec3::new(x1, y1, z),
            DVec3::new(x0, y1, z),
        ]
    }

    #[test]
    fn a_blocker_halfway_casts_a_shadow_twice_its_size() {
        // From (0.2, 0.3, 0) the blocker [0.4, 0.6]² at z = ½ shadows 2p − x on z = 1:
        // [0.6, 1.0] × [0.5, 0.9].
        let (x, n) = (DVec3::new(0.2, 0.3, 0.0), DVec3::Z);
        let mut source = rect(0.0, 1.0, 0.0, 1.0, 1.0);
        source.reverse(); // faces down, toward x
        let blocker = rect(0.4, 0.6, 0.4, 0.6, 0.5);
        let got = visible_form_factor(
            x,
            n,
            &source,
            -DVec3::Z,
            &[blocker],
            &mut Default::default(),
        );
        let want = point_to_polygon(x, n, &source)
            - point_to_polygon(x, n, &rect(0.6, 1.0, 0.5, 0.9, 1.0));
        assert!((got - want).abs() < 1e-15, "{got} vs {want}");
    }

    #[test]
    fn overlapping_shadows_are_subtracted_once() {
        // The same blocker twice, and a second one inside the first's shadow: one shadow.
        let (x, n) = (DVec3::new(0.5, 0.5, 0.0), DVec3::Z);
        let mut source = rect(0.0, 1.0, 0.0, 1.0, 1.0);
        source.reverse();
        let a = rect(0.3, 0.6, 0.3, 0.6, 0.5);
        let inner = rect(0.425, 0.525, 0.425, 0.525, 0.25);
        let one = visible_form_factor(
            x,
            n,
            &source,
            -DVec3::Z,
            std::slice::from_ref(&a),
            &mut Default::default(),
        );
        let three = visible_form_factor(
            x,
            n,
            &source,
            -DVec3::Z,
            &[a.clone(), inner, a],
            &mut Default::default(),
        );
        assert!((one - three).abs() < 1e-15, "{one} vs {three}");
        let want = point_to_polygon(x, n, &source)
            - point_to_polygon(x, n, &rect(0.1, 0.7, 0.1, 0.7, 1.0));
        assert!((one - want).abs() < 1e-15, "{one} vs {want}");
    }

    #[test]
    fn an_occluder_behind_the_point_or_beyond_the_source_blocks_nothing() {
        let (x, n) = (DVec3::new(0.5, 0.5, 0.0), DVec3::Z);
        let mut source = rect(0.0, 1.0, 0.0, 1.0, 1.0);
        source.reverse();
        let open = point_to_polygon(x, n, &source);
        for z in [-0.5, 1.5] {
            let occ = rect(-1.0, 2.0, -1.0, 2.0, z);
            let got =
                visible_form_factor(x, n, &source, -DVec3::Z, &[occ], &mut Default::default());
            assert_eq!(got, open);
        }
        // One spanning the whole pyramid blocks everything, facing either way.
        let mut occ = rect(-1.0, 2.0, -1.0, 2.0, 0.5);
        let got = visible_form_factor(
            x,
            n,
            &source,
            -DVec3::Z,
            std::slice::from_ref(&occ),
            &mut Default::default(),
        );
        occ.reverse();
        let back = visible_form_factor(x, n, &source, -DVec3::Z, &[occ], &mut Default::default());
        assert!(got.abs() < 1e-15 && back.abs() < 1e-15, "{got} {back}");
    }
}
