//! The exact form factor from a point to the part of a polygon it sees past occluders.
//!
//! From `x` (unit normal `n_x`), the source polygon `j` is first clipped to the half-space in
//! front of `x`'s tangent plane (`J`). Each occluder is clipped to the pyramid with apex `x`
//! and base `J` (the planes through `x` and each edge of `J`, and `j`'s plane): what is left
//! is exactly the part of it that stands between `x` and `J`, whichever way it faces, also
//! when it crosses `x`'s tangent plane or `j`'s plane. That part is projected centrally from
//! `x` onto `j`'s plane, `y = x + (p − x) h / (h − d(p))` (`h`, `d(p)` the heights of `x`
//! and `p` above `j`'s plane), which keeps it convex and inside `J`. The shadows are merged
//! into their union, and
//!
//! `F_dx→visible = F_dx→J − F_dx→∪shadows`,
//!
//! both by Lambert's contour formula ([`super::lambert::contour`]), exact for polygons: the
//! union's by its boundary, every shadow's edges less the parts inside other shadows
//! ([`union_boundary_sum`]), so overlapping shadows are not subtracted twice. No term is
//! sampled: the only error is rounding.
//!
//! All shadows are convex, so the union needs no general polygon boolean: each edge loses
//! at most one interval to each other shadow (Cyrus–Beck), in f64 with no snapping of
//! coordinates to a grid, and no pieces are made (the convex pieces of an arrangement of
//! many overlapping shadows grow with the square of their edges).

use glam::DVec3;

use super::clip::{clip_polygon, with_clipped};
use super::lambert::contour;

/// Shadows thinner than this fraction of the source's area (twice the area over the squared
/// extent of `J`) are dropped: their form factor is below the rounding of the sum.
const SLIVER: f64 = 1e-14;

/// Distance, relative to the extent of `J`, within which a shadow's edge lies along another's
/// (the shadows of patches that share an edge: the same points, rounded differently).
const COLLINEAR: f64 = 1e-12;

/// What is left of `F_dx→J` after the shadows, relative to it, below which it is rounding
/// (a few ulps per contour term).
const ROUNDING: f64 = 64.0 * f64::EPSILON;

/// Reusable buffers for [`visible_form_factor`] (one per thread, to keep allocation out of
/// the quadrature's inner loop).
#[derive(Default)]
pub struct VisibleScratch {
    shadows: Vec<Vec<DVec3>>,
    /// Indices into the last call's occluders of those that cast a shadow on the source.
    casting: Vec<usize>,
    spans: Vec<(f64, f64)>,
    a: Vec<DVec3>,
    b: Vec<DVec3>,
}

impl VisibleScratch {
    /// The occluders (indices into the slice given to the last [`visible_form_factor`]) whose
    /// shadow on the part of the source in front of the point has area: what the point's
    /// value depends on. Cubature compares these between its points, since an occluder that
    /// casts a shadow from some points of a cell and not from others is an event the rule's
    /// own error estimate may not see.
    pub fn casting(&self) -> &[usize] {
        &self.casting
    }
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
    scratch.casting.clear();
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

/// `F_dx→∪shadows`: the occluders' shadows on `seen` (the source clipped to `x`'s
/// hemisphere, at height `h` below `x`), their union's form factor by Lambert's formula on
/// its boundary ([`union_boundary_sum`]).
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
    s.shadows.clear();
    for (k, occ) in occluders.iter().enumerate() {
        if !pyramid_clip(x, seen, nj, occ, &mut s.a, &mut s.b) {
            continue;
        }
        if !project(x, nj, h, &mut s.a) || area2(&s.a, nj) <= min_area2 {
            continue;
        }
        orient(&mut s.a, nj);
        s.shadows.push(s.a.clone());
        s.casting.push(k);
    }
    match s.shadows.len() {
        0 => 0.0,
        1 => contour(x, nx, &s.shadows[0]),
        _ => union_boundary_sum(
            x,
            nx,
            nj,
            &s.shadows,
            COLLINEAR * extent.sqrt(),
            &mut s.spans,
        ),
    }
}

/// Lambert's sum over the boundary of the union of the convex polygons `shadows` (each
/// counter-clockwise about `n`, in one plane), divided by 2π: its form factor from `x`.
///
/// Lambert's formula is a line integral over the boundary, one term per straight segment,
/// so the boundary need not be chained into contours: it is every edge of every shadow
/// with the parts inside any other shadow removed (each convex shadow removes one interval
/// of a segment, found by Cyrus–Beck clipping). Holes come out clockwise by themselves. An
/// edge lying along another shadow's edge (shadows of patches sharing an edge) is kept when
/// the two run opposite ways (the shadows lie on either side, and the two terms cancel) and
/// kept once, by the lower index, when they run the same way. No fragment is made, so many
/// overlapping shadows cost the number of edge pairs, not the pieces of their arrangement.
fn union_boundary_sum(
    x: DVec3,
    nx: DVec3,
    n: DVec3,
    shadows: &[Vec<DVec3>],
    tol: f64,
    spans: &mut Vec<(f64, f64)>,
) -> f64 {
    let boxes: Vec<(DVec3, DVec3)> = shadows.iter().map(|p| bounds(p)).collect();
    let mut sum = 0.0;
    for (k, p) in shadows.iter().enumerate() {
        let m = p.len();
        for e in 0..m {
            let (a, b) = (p[e], p[(e + 1) % m]);
            let (lo, hi) = (a.min(b), a.max(b));
            spans.clear();
            spans.push((0.0, 1.0));
            for (l, q) in shadows.iter().enumerate() {
                let (qlo, qhi) = boxes[l];
                if l == k || (lo - qhi).max_element() > tol || (qlo - hi).max_element() > tol {
                    continue;
                }
                if let Some((t0, t1)) = inside_interval(a, b, q, n, l < k, tol) {
                    remove_interval(spans, t0, t1);
                    if spans.is_empty() {
                        break;
                    }
                }
            }
            for &(t0, t1) in spans.iter() {
                let (u, v) = (a + (b - a) * t0 - x, a + (b - a) * t1 - x);
                let c = u.cross(v);
                let len = c.length();
                if len > 0.0 {
                    sum += libm::atan2(len, u.dot(v)) * nx.dot(c) / len;
                }
            }
        }
    }
    (sum / (2.0 * std::f64::consts::PI)).abs()
}

/// The parameter interval of the segment `a → b` inside the convex polygon `q`
/// (counter-clockwise about `n`): its open interior, and along an edge of `q` running the
/// same way when `q` comes first (`first`). `None` if empty.
fn inside_interval(
    a: DVec3,
    b: DVec3,
    q: &[DVec3],
    n: DVec3,
    first: bool,
    tol: f64,
) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let m = q.len();
    for k in 0..m {
        let (q0, q1) = (q[k], q[(k + 1) % m]);
        let inward = n.cross(q1 - q0).normalize_or_zero();
        let (da, db) = ((a - q0).dot(inward), (b - q0).dot(inward));
        if da.abs() <= tol && db.abs() <= tol {
            if first && (b - a).dot(q1 - q0) > 0.0 {
                continue;
            }
            return None;
        }
        if da <= tol && db <= tol {
            return None;
        }
        let t = da / (da - db);
        if da < db {
            t0 = t0.max(t);
        } else {
            t1 = t1.min(t);
        }
        if t1 <= t0 {
            return None;
        }
    }
    Some((t0, t1))
}

/// Removes `(t0, t1)` from the sorted, disjoint intervals `spans`.
fn remove_interval(spans: &mut Vec<(f64, f64)>, t0: f64, t1: f64) {
    let mut out = Vec::with_capacity(spans.len() + 1);
    for &(s0, s1) in spans.iter() {
        if t1 <= s0 || t0 >= s1 {
            out.push((s0, s1));
            continue;
        }
        if s0 < t0 {
            out.push((s0, t0));
        }
        if t1 < s1 {
            out.push((t1, s1));
        }
    }
    *spans = out;
}

/// The corners' componentwise minimum and maximum.
fn bounds(p: &[DVec3]) -> (DVec3, DVec3) {
    p.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), v| (lo.min(*v), hi.max(*v)),
    )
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
    fn a_frame_of_touching_and_overlapping_blockers_leaves_its_hole_lit() {
        // Four blockers at z = ½ making the frame [0.3, 0.7]² minus [0.4, 0.6]² (bottom shares
        // its side edges with left and right, top overlaps both): from (½, ½, 0) the shadow is
        // [0.1, 0.9]² with the hole [0.3, 0.7]².
        let (x, n) = (DVec3::new(0.5, 0.5, 0.0), DVec3::Z);
        let mut source = rect(0.0, 1.0, 0.0, 1.0, 1.0);
        source.reverse();
        let mut frame = vec![
            rect(0.3, 0.4, 0.3, 0.7, 0.5),
            rect(0.6, 0.7, 0.3, 0.7, 0.5),
            rect(0.4, 0.6, 0.3, 0.4, 0.5),
            rect(0.35, 0.65, 0.6, 0.7, 0.5),
        ];
        frame[1].reverse(); // facing down: blocks all the same
        let got = visible_form_factor(x, n, &source, -DVec3::Z, &frame, &mut Default::default());
        let want = point_to_polygon(x, n, &source)
            - point_to_polygon(x, n, &rect(0.1, 0.9, 0.1, 0.9, 1.0))
            + point_to_polygon(x, n, &rect(0.3, 0.7, 0.3, 0.7, 1.0));
        assert!((got - want).abs() < 1e-15, "{got} vs {want}");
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
