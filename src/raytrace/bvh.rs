//! A bounding-volume hierarchy over boxes, for queries that prune by a box predicate.

use glam::DVec3;

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub lo: DVec3,
    pub hi: DVec3,
}

impl Aabb {
    /// The bounds of `points` (at least one).
    pub fn of(points: &[DVec3]) -> Aabb {
        points.iter().fold(
            Aabb {
                lo: DVec3::splat(f64::INFINITY),
                hi: DVec3::splat(f64::NEG_INFINITY),
            },
            |b, p| Aabb {
                lo: b.lo.min(*p),
                hi: b.hi.max(*p),
            },
        )
    }

    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }

    /// True if the boxes overlap by more than `tol` on every axis.
    pub fn overlaps(&self, o: &Aabb, tol: f64) -> bool {
        (self.lo - o.hi).max_element() < -tol && (o.lo - self.hi).max_element() < -tol
    }

    fn centre(&self) -> DVec3 {
        0.5 * (self.lo + self.hi)
    }
}

/// Nodes in depth-first order; a leaf holds up to [`LEAF`] items.
pub struct Bvh {
    nodes: Vec<Node>,
    items: Vec<usize>,
}

const LEAF: usize = 4;

struct Node {
    bounds: Aabb,
    /// Leaf: `items[start..start + count]`; inner: children at `self + 1` and `right`.
    start: usize,
    count: usize,
    right: usize,
}

impl Bvh {
    /// A hierarchy over `boxes` by median splits on the widest axis of the centres.
    pub fn new(boxes: Vec<Aabb>) -> Bvh {
        let mut bvh = Bvh {
            nodes: Vec::new(),
            items: (0..boxes.len()).collect(),
        };
        if !boxes.is_empty() {
            bvh.build(&boxes, 0, boxes.len());
        }
        bvh
    }

    fn build(&mut self, boxes: &[Aabb], start: usize, end: usize) -> usize {
        let items = &mut self.items[start..end];
        let bounds = items
            .iter()
            .map(|&k| boxes[k])
            .reduce(|a, b| a.union(&b))
            .unwrap_or(boxes[0]);
        let node = self.nodes.len();
        self.nodes.push(Node {
            bounds,
            start,
            count: end - start,
            right: 0,
        });
        if end - start <= LEAF {
            return node;
        }
        let cb = Aabb::of(&items.iter().map(|&k| boxes[k].centre()).collect::<Vec<_>>());
        let ext = cb.hi - cb.lo;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mid = (end - start) / 2;
        items.select_nth_unstable_by(mid, |&a, &b| {
            boxes[a].centre()[axis].total_cmp(&boxes[b].centre()[axis])
        });
        self.build(boxes, start, start + mid);
        let right = self.build(boxes, start + mid, end);
        self.nodes[node].count = 0;
        self.nodes[node].right = right;
        node
    }

    /// True if `hit` returns true for an item in a leaf whose path `keep` accepts throughout
    /// (stops at the first). `stack` is scratch space for the traversal.
    pub fn any(
        &self,
        stack: &mut Vec<usize>,
        keep: &dyn Fn(&Aabb) -> bool,
        hit: &mut dyn FnMut(usize) -> bool,
    ) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        stack.clear();
        stack.push(0);
        while let Some(k) = stack.pop() {
            let n = &self.nodes[k];
            if !keep(&n.bounds) {
                continue;
            }
            if n.count > 0 {
                if self.items[n.start..n.start + n.count]
                    .iter()
                    .any(|&i| hit(i))
                {
                    return true;
                }
            } else {
                stack.push(n.right);
                stack.push(k + 1);
            }
        }
        false
    }
}
