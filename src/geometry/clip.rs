//! Clipping convex polygons to a half-space (Sutherland–Hodgman), on the stack where small.

use glam::DVec3;

/// Most corners a polygon clipped on the stack may have; larger ones use the heap.
const STACK_CORNERS: usize = 32;

/// Calls `f` with `poly` clipped to the closed half-space `(v − x)·n ≥ 0` (Sutherland–Hodgman;
/// a convex polygon stays convex and gains at most one corner).
pub fn with_clipped<R>(poly: &[DVec3], x: DVec3, n: DVec3, f: impl FnOnce(&[DVec3]) -> R) -> R {
    if poly.len() < STACK_CORNERS {
        let mut buf = [DVec3::ZERO; STACK_CORNERS];
        let len = clip_into(poly, x, n, &mut |k, v| buf[k] = v);
        f(&buf[..len])
    } else {
        let mut out = vec![DVec3::ZERO; poly.len() + 1];
        let len = clip_into(poly, x, n, &mut |k, v| out[k] = v);
        f(&out[..len])
    }
}

/// Writes the clipped corners through `put(index, corner)`; returns how many.
fn clip_into(poly: &[DVec3], x: DVec3, n: DVec3, put: &mut dyn FnMut(usize, DVec3)) -> usize {
    let mut len = 0;
    clip_polygon(poly, |v| (v - x).dot(n), &mut |v| {
        put(len, v);
        len += 1;
    });
    if len < 3 {
        0
    } else {
        len
    }
}

/// Sutherland–Hodgman against one half-space: passes the corners of the part of `poly` where
/// `distance ≥ 0` to `put`, in order (a convex polygon stays convex and gains at most one
/// corner; fewer than three corners means nothing is left). The one clipper of the engine:
/// Lambert's formula clips to a point's hemisphere with it, the hemicube to its view volume.
pub fn clip_polygon(poly: &[DVec3], distance: impl Fn(DVec3) -> f64, put: &mut dyn FnMut(DVec3)) {
    let m = poly.len();
    for k in 0..m {
        let (a, b) = (poly[k], poly[(k + 1) % m]);
        let (da, db) = (distance(a), distance(b));
        if da >= 0.0 {
            put(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            put(a + (b - a) * t);
        }
    }
}
