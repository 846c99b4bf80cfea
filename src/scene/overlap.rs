//! Finds coplanar faces that cover the same area, which a receiver would count twice.
//!
//! Exact duplicates (the same corners in the same cycle) are dropped by the OBJ reader before
//! this runs; what is left are faces in one plane that overlap with different corners
//! (a wall modelled twice, once split), or back to back (the two sides of a thin surface,
//! which is correct and only reported). Faces are grouped by their plane (normal and offset
//! rounded to a grid), swept along one axis by their bounds, and each candidate pair's
//! overlap is the area of the intersection of the two convex polygons in their plane.
//! Overlaps below 10⁻⁶ of the smaller face (faces meeting along an edge) do not count, nor
//! do slivers no wider than the corners' single-precision rounding (a few units in the last
//! place of the scene's largest coordinate) along the smaller face's boundary: faces that
//! meet along an edge written to a file in f32 overlap by that much.

use std::collections::HashMap;

use glam::{DVec2, DVec3, Vec3};

use super::error::Warning;
use super::patch::polygon_frame;

/// Fraction of the smaller face an overlap must cover to count.
const MIN_OVERLAP: f64 = 1e-6;

/// Width of a rounding sliver, in units in the last place of the largest coordinate.
const ROUNDING_ULPS: f64 = 8.0;

/// Grid for the plane key: normals to 10⁻⁴, offsets to 10⁻⁶ of the scene's size.
const NORMAL_GRID: f64 = 1e4;
const OFFSET_GRID: f64 = 1e6;

/// Warnings for overlapping coplanar pieces `(corners, object, OBJ line)` (convex, planar),
/// at most one for faces facing the same way and one for faces back to back.
pub(super) fn report(pieces: &[(&[Vec3], u32, usize)], objects: &[String]) -> Vec<Warning> {
    let frames: Vec<_> = pieces.iter().map(|p| polygon_frame(p.0)).collect();
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for v in pieces.iter().flat_map(|p| p.0) {
        lo = lo.min(v.as_dvec3());
        hi = hi.max(v.as_dvec3());
    }
    let size = (hi - lo).length();
    if !(size > 0.0 && size.is_finite()) {
        return Vec::new();
    }
    let sliver = ROUNDING_ULPS * f64::from(f32::EPSILON) * lo.abs().max(hi.abs()).max_element();
    // Plane key (orientation-free) → pieces, with the side each faces.
    let mut planes: HashMap<[i64; 4], Vec<(usize, bool)>> = HashMap::new();
    for (k, f) in frames.iter().enumerate() {
        let Some((_, n, c)) = f else { continue };
        let mut n = n.as_dvec3();
        let first = [n.x, n.y, n.z]
            .into_iter()
            .find(|x| x.abs() > 0.5 / NORMAL_GRID)
            .unwrap_or(1.0);
        let front = first > 0.0;
        if !front {
            n = -n;
        }
        let d = n.dot(c.as_dvec3()) / size;
        let key = [
            (n.x * NORMAL_GRID).round() as i64,
            (n.y * NORMAL_GRID).round() as i64,
            (n.z * NORMAL_GRID).round() as i64,
            (d * OFFSET_GRID).round() as i64,
        ];
        planes.entry(key).or_default().push((k, front));
    }
    let mut same = (0usize, 0.0f64, None);
    let mut opposite = (0usize, 0.0f64, None);
    for members in planes.values() {
        if members.len() < 2 {
            continue;
        }
        let Some((_, n, _)) = frames[members[0].0] else {
            continue;
        };
        let (u, v) = plane_axes(n.as_dvec3());
        let flat: Vec<Vec<DVec2>> = members
            .iter()
            .map(|&(k, _)| {
                pieces[k]
                    .0
                    .iter()
                    .map(|p| DVec2::new(p.as_dvec3().dot(u), p.as_dvec3().dot(v)))
                    .collect()
            })
            .collect();
        let bounds: Vec<(DVec2, DVec2)> = flat
            .iter()
            .map(|p| {
                p.iter().fold(
                    (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
                    |(a, b), x| (a.min(*x), b.max(*x)),
                )
            })
            .collect();
        let mut order: Vec<usize> = (0..members.len()).collect();
        order.sort_by(|&a, &b| bounds[a].0.x.total_cmp(&bounds[b].0.x));
        for (i, &a) in order.iter().enumerate() {
            for &b in &order[i + 1..] {
                if bounds[b].0.x >= bounds[a].1.x {
                    break;
                }
                if bounds[b].0.y >= bounds[a].1.y || bounds[a].0.y >= bounds[b].1.y {
                    continue;
                }
                let area = intersection_area(&flat[a], &flat[b]);
                let smaller = polygon_area(&flat[a]).min(polygon_area(&flat[b]));
                let rim = perimeter(&flat[a]).min(perimeter(&flat[b]));
                if area <= (MIN_OVERLAP * smaller).max(sliver * rim) {
                    continue;
                }
                let (ka, kb) = (members[a].0, members[b].0);
                let tally = if members[a].1 == members[b].1 {
                    &mut same
                } else {
                    &mut opposite
                };
                tally.0 += 1;
                tally.1 += area;
                let name = |k: usize| {
                    let o = objects
                        .get(pieces[k].1 as usize)
                        .cloned()
                        .unwrap_or_default();
                    (o, pieces[k].2)
                };
                let example = [name(ka.min(kb)), name(ka.max(kb))];
                if tally
                    .2
                    .as_ref()
                    .is_none_or(|e: &[(String, usize); 2]| example[0].1 < e[0].1)
                {
                    tally.2 = Some(example);
                }
            }
        }
    }
    let mut out = Vec::new();
    for (same_side, (pairs, area, example)) in [(true, same), (false, opposite)] {
        if let Some(example) = example {
            out.push(Warning::Overlapping {
                same_side,
                pairs,
                area,
                example,
            });
        }
    }
    out
}

/// Two unit vectors spanning the plane with normal `n`.
fn plane_axes(n: DVec3) -> (DVec3, DVec3) {
    let helper = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let u = n.cross(helper).normalize();
    (u, n.cross(u))
}

/// Absolute area of a simple polygon in the plane.
fn perimeter(p: &[DVec2]) -> f64 {
    let n = p.len();
    (0..n).map(|k| p[k].distance(p[(k + 1) % n])).sum()
}

fn polygon_area(p: &[DVec2]) -> f64 {
    let n = p.len();
    0.5 * (0..n)
        .map(|k| p[k].perp_dot(p[(k + 1) % n]))
        .sum::<f64>()
        .abs()
}

/// Area of the intersection of two convex polygons (either winding), by clipping `a` to each
/// edge of `b` (Sutherland–Hodgman).
fn intersection_area(a: &[DVec2], b: &[DVec2]) -> f64 {
    let orient = |p: &[DVec2]| {
        let n = p.len();
        let s: f64 = (0..n).map(|k| p[k].perp_dot(p[(k + 1) % n])).sum();
        if s < 0.0 {
            p.iter().rev().copied().collect::<Vec<_>>()
        } else {
            p.to_vec()
        }
    };
    let mut out = orient(a);
    let clip = orient(b);
    for k in 0..clip.len() {
        let (e0, e1) = (clip[k], clip[(k + 1) % clip.len()]);
        let inside = |p: DVec2| (e1 - e0).perp_dot(p - e0) >= 0.0;
        let input = std::mem::take(&mut out);
        for j in 0..input.len() {
            let (p, q) = (input[j], input[(j + 1) % input.len()]);
            let (ip, iq) = (inside(p), inside(q));
            if ip {
                out.push(p);
            }
            if ip != iq {
                let dp = (e1 - e0).perp_dot(p - e0);
                let dq = (e1 - e0).perp_dot(q - e0);
                out.push(p + (q - p) * (dp / (dp - dq)));
            }
        }
        if out.len() < 3 {
            return 0.0;
        }
    }
    polygon_area(&out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intersection_of_offset_squares() {
        let sq = |x: f64, y: f64| {
            vec![
                DVec2::new(x, y),
                DVec2::new(x + 1.0, y),
                DVec2::new(x + 1.0, y + 1.0),
                DVec2::new(x, y + 1.0),
            ]
        };
        assert!((intersection_area(&sq(0.0, 0.0), &sq(0.5, 0.5)) - 0.25).abs() < 1e-12);
        assert!(intersection_area(&sq(0.0, 0.0), &sq(1.0, 0.0)).abs() < 1e-12);
        let mut rev = sq(0.25, 0.0);
        rev.reverse();
        assert!((intersection_area(&sq(0.0, 0.0), &rev) - 0.75).abs() < 1e-12);
    }

    /// Two 0.1-wide strips at x ≈ 10 meeting along an edge whose shared corner is one f32
    /// step apart (as a file written in f32 stores them) are not an overlap; the same strips
    /// overlapping by a hundredth of their width are.
    #[test]
    fn rounding_slivers_are_not_overlaps_but_real_ones_are() {
        let strip = |x0: f32, x1: f32| {
            vec![
                Vec3::new(x0, 0.0, 0.0),
                Vec3::new(x1, 0.0, 0.0),
                Vec3::new(x1, 1.0, 0.0),
                Vec3::new(x0, 1.0, 0.0),
            ]
        };
        let edge = 10.1f32;
        let objects = ["a".to_string(), "b".to_string()];
        let report_of = |right_start: f32| {
            let (a, b) = (strip(10.0, edge), strip(right_start, 10.2));
            report(&[(&a, 0, 1), (&b, 1, 2)], &objects)
        };
        assert!(report_of(edge.next_down()).is_empty());
        let real = report_of(edge - 0.001);
        assert!(
            matches!(real[..], [Warning::Overlapping { pairs: 1, same_side: true, area, .. }] if (area - 0.001).abs() < 1e-5),
            "{real:?}"
        );
    }
}
