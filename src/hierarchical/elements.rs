//! The element tree over each input face: the face is the root, split on demand into
//! smaller convex pieces down to a minimum size.
//!
//! A triangle splits into four at its edge midpoints; any other convex polygon with `n`
//! corners into `n` quadrilaterals (a corner, the midpoints of its two edges and the mean of
//! the corners), which for a quadrilateral is the usual split into four. Children are stored
//! consecutively, after their parent, so an element names its children by a range. Element
//! `f` is the root of input face `f`.

use glam::Vec3;

use crate::scene::{polygon_frame, Scene};

/// A convex planar piece of an input face.
#[derive(Clone, Debug)]
pub struct Element {
    /// The input face (scene patch) this element is part of.
    pub face: u32,
    pub corners: Box<[Vec3]>,
    pub area: f64,
    pub centroid: Vec3,
    /// Longest edge: the element's size for `--min-element`.
    pub size: f32,
    /// Children are `first_child .. first_child + child_count` (none while a leaf).
    pub first_child: u32,
    pub child_count: u32,
    /// False for a piece found inside other geometry (where it can neither receive nor
    /// send light): averages over a tree weight such leaves by zero.
    pub open: bool,
}

impl Element {
    fn new(face: u32, corners: Vec<Vec3>) -> Option<Element> {
        let (area, _, centroid) = polygon_frame(&corners)?;
        let size = longest_edge(&corners);
        Some(Element {
            face,
            corners: corners.into_boxed_slice(),
            area,
            centroid,
            size,
            first_child: 0,
            child_count: 0,
            open: true,
        })
    }

    pub fn is_leaf(&self) -> bool {
        self.child_count == 0
    }

    pub fn children(&self) -> std::ops::Range<usize> {
        let s = self.first_child as usize;
        s..s + self.child_count as usize
    }

    /// Axis-aligned bounds `(lo, hi)` of the corners.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.corners.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), v| (lo.min(*v), hi.max(*v)),
        )
    }
}

fn longest_edge(v: &[Vec3]) -> f32 {
    (0..v.len())
        .map(|k| v[k].distance(v[(k + 1) % v.len()]))
        .fold(0.0, f32::max)
}

/// The pieces a convex polygon splits into (see the module docs).
pub fn split_polygon(v: &[Vec3]) -> Vec<Vec<Vec3>> {
    let n = v.len();
    let mid: Vec<Vec3> = (0..n).map(|k| 0.5 * (v[k] + v[(k + 1) % n])).collect();
    if n == 3 {
        return vec![
            vec![v[0], mid[0], mid[2]],
            vec![mid[0], v[1], mid[1]],
            vec![mid[2], mid[1], v[2]],
            vec![mid[0], mid[1], mid[2]],
        ];
    }
    let c = v.iter().copied().sum::<Vec3>() / n as f32;
    (0..n)
        .map(|k| vec![v[k], mid[k], c, mid[(k + n - 1) % n]])
        .collect()
}

/// Every face's element tree, in one arena.
#[derive(Clone, Debug, Default)]
pub struct Elements {
    pub items: Vec<Element>,
}

impl Elements {
    /// One root element per scene patch (element `f` is face `f`).
    pub fn roots(scene: &Scene) -> Elements {
        let items = scene
            .patches
            .iter()
            .map(|p| Element {
                face: p.id,
                corners: p.vertices.clone().into_boxed_slice(),
                area: p.area,
                centroid: p.centroid,
                size: p.longest_edge(),
                first_child: 0,
                child_count: 0,
                open: true,
            })
            .collect();
        Elements { items }
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Splits leaf `e` into its children (no-op if it has them); false if it cannot be split
    /// (a piece came out degenerate).
    pub fn split(&mut self, e: usize) -> bool {
        if !self.items[e].is_leaf() {
            return true;
        }
        let face = self.items[e].face;
        let kids: Option<Vec<Element>> = split_polygon(&self.items[e].corners)
            .into_iter()
            .map(|c| Element::new(face, c))
            .collect();
        let Some(kids) = kids else {
            return false;
        };
        let first = self.items.len();
        let count = kids.len();
        self.items.extend(kids);
        self.items[e].first_child = first as u32;
        self.items[e].child_count = count as u32;
        true
    }

    /// The leaves under element `e`, depth first.
    pub fn leaves_under(&self, e: usize, out: &mut Vec<usize>) {
        let el = &self.items[e];
        if el.is_leaf() {
            out.push(e);
        } else {
            for c in el.children() {
                self.leaves_under(c, out);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(v: &[Vec3]) -> f64 {
        polygon_frame(v).unwrap().0
    }

    #[test]
    fn pieces_tile_their_parent() {
        let tri = vec![
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let quad = vec![
            Vec3::ZERO,
            Vec3::new(3.0, 0.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
        ];
        let pent = vec![
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(3.0, 1.0, 0.0),
            Vec3::new(1.0, 3.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        ];
        for (poly, pieces) in [(tri, 4), (quad, 4), (pent, 5)] {
            let kids = split_polygon(&poly);
            assert_eq!(kids.len(), pieces);
            let sum: f64 = kids.iter().map(|k| area(k)).sum();
            assert!((sum - area(&poly)).abs() < 1e-5 * area(&poly), "{sum}");
            for k in &kids {
                // Same orientation as the parent: every piece's normal is +z.
                assert!(polygon_frame(k).unwrap().1.z > 0.99);
            }
        }
    }
}
