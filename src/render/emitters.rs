//! The emitting faces a final gather lights points with, and a tree over them that finds or
//! draws the faces that may light a point without visiting every face.
//!
//! A sky or a lamp of thousands of faces faces most points of a scene; visiting each face
//! at each shading point made the gather's cost grow with the emitters' face count. The
//! tree (a bounding volume hierarchy split at the median centroid along the widest axis)
//! keeps per node the faces' bounding box, their summed power `Σ L A` and, when they share
//! it, their normal. From these a node gets
//!
//! - a test that none of its faces may light `x`: its box wholly behind `x`'s tangent
//!   plane, or `x` behind the plane of every face when they share a normal. The test is
//!   conservative: a face that may light `x` ([`Face::may_light`]) never sits in a pruned
//!   node;
//! - a draw weight: the node seen as one face of its power at its centroid, softened by its
//!   size, or, when the node is large beside its distance, the sum of its grandchildren's
//!   such weights; positive wherever a face under it may light `x`.
//!
//! [`EmitterTree::facing`] lists the faces that may light `x` when there are at most a given
//! number; [`EmitterTree::draw`] descends from the root choosing each child by its weight
//! down to a node of a few faces, and there a face by the faces' own weights, so that a
//! face is drawn with the product of those probabilities, positive for every face that may
//! light `x`: the draw is unbiased.

use glam::DVec3;

use crate::sampling::PolygonSampler;
use crate::scene::Patch;

/// One emitting face.
pub(super) struct Face {
    pub id: u32,
    /// Emitted radiance `L_e` per channel.
    pub radiance: [f64; 3],
    pub corners: Vec<DVec3>,
    pub normal: DVec3,
    /// `L_e` summed over channels, for the draw's weight.
    pub luminance: f64,
    pub area: f64,
    pub centroid: DVec3,
    pub sampler: PolygonSampler,
}

impl Face {
    /// The face of emitting patch `p`.
    pub fn new(p: &Patch) -> Face {
        Face {
            id: p.id,
            radiance: p.emission.map(f64::from),
            corners: p.vertices.iter().map(|v| v.as_dvec3()).collect(),
            normal: p.normal.as_dvec3(),
            luminance: p.emission.iter().map(|&l| f64::from(l)).sum(),
            area: p.area,
            centroid: p.centroid.as_dvec3(),
            sampler: PolygonSampler::new(&p.vertices),
        }
    }

    /// True if `x` (normal `n`) may see this face's front: `x` in front of its plane and a
    /// corner above `x`'s tangent plane (else `F_{x→e} = 0`).
    pub fn may_light(&self, x: DVec3, n: DVec3) -> bool {
        (x - self.corners[0]).dot(self.normal) > 0.0
            && self.corners.iter().any(|c| (*c - x).dot(n) > 0.0)
    }

    /// A cheap stand-in for `L_e F_{x→e}` summed over channels, the face seen as a point at
    /// its centroid, softened near (`+ A`) and at grazing angles (`+ 0.05`) so that it is
    /// positive wherever the face may light `x`: the draw's weight.
    pub fn weight(&self, x: DVec3, n: DVec3) -> f64 {
        soft_weight(
            self.luminance * self.area,
            self.centroid - x,
            n,
            Some(self.normal),
            self.area,
        )
    }
}

/// `P (cos_x⁺ + 0.05)(cos_e⁺ + 0.05) / (π r² + s)` for power `P` at offset `d` from a point
/// of normal `n`, `cos_e` from the emitters' normal `ne` (1 without one), softened by `s`.
fn soft_weight(power: f64, d: DVec3, n: DVec3, ne: Option<DVec3>, s: f64) -> f64 {
    let r2 = d.length_squared();
    let r = r2.sqrt();
    if r == 0.0 || !r.is_finite() {
        return power / s.max(f64::MIN_POSITIVE);
    }
    let cos_x = n.dot(d) / r;
    let cos_e = ne.map_or(1.0, |ne| -ne.dot(d) / r);
    power * (cos_x.max(0.0) + 0.05) * (cos_e.max(0.0) + 0.05) / (std::f64::consts::PI * r2 + s)
}

/// One node of the tree: a face, or two children.
struct Node {
    lo: DVec3,
    hi: DVec3,
    /// `Σ L A` of its faces (channels summed).
    power: f64,
    /// The power-weighted centroid of its faces.
    centroid: DVec3,
    /// Their shared normal, and the least `c · n` over their first corners `c` (a point
    /// `x` with `x · n` at most that is behind every face's plane).
    plane: Option<(DVec3, f64)>,
    /// Its faces: `order[start..end]` of the tree.
    start: usize,
    end: usize,
    /// Its two children, if it has more than one face.
    children: Option<(usize, usize)>,
}

/// A node of at most this many faces is drawn from face by face, by the faces' own
/// weights: the draw's probabilities are then those of the faces' weights within it, and
/// only the nodes above it stand in for their faces.
const CLUSTER: usize = 32;

/// How many levels below a node large beside its distance its weight looks: the sum of its
/// descendants' point weights that many levels down (four grandchildren), so that such a
/// node is not weighed as one point. On the 10,079-face city (a sky of 2,401 faces),
/// the default bake's residual passes contract by 1.00 per pass with the node itself as
/// the point, 0.86 with every node's grandchildren, 0.88 with those of near nodes only
/// ([`NEAR`]), 0.79 with every face's own weight.
const LOOKAHEAD: u32 = 2;

/// A node is looked into ([`LOOKAHEAD`]) only when its box's diagonal is more than half its
/// distance (squared: a quarter): beyond, its faces are as good as one point, and at 10⁶
/// faces looking into every node made the draw most of the residual pass's time.
const NEAR: f64 = 0.25;

/// A bounding volume hierarchy over the emitting faces.
pub(super) struct EmitterTree {
    nodes: Vec<Node>,
    /// Face indices, each node's contiguous.
    order: Vec<usize>,
}

impl EmitterTree {
    /// The tree over `faces` (empty for no faces).
    pub fn new(faces: &[Face]) -> EmitterTree {
        let mut order: Vec<usize> = (0..faces.len()).collect();
        let mut nodes = Vec::with_capacity(2 * faces.len());
        if !order.is_empty() {
            build(faces, &mut order, 0, &mut nodes);
        }
        EmitterTree { nodes, order }
    }

    /// False if no face under `node` may light `x` (normal `n`): its box's highest corner
    /// over `x`'s tangent plane, `(centre − x)·n + Σ half_i |n_i|`, not above it (with a
    /// rounding margin, so that the test stays conservative), or `x` behind every face's
    /// plane.
    fn may_light(&self, node: usize, x: DVec3, n: DVec3) -> bool {
        let nd = &self.nodes[node];
        let (centre, half) = ((nd.lo + nd.hi) * 0.5, (nd.hi - nd.lo) * 0.5);
        let offset = centre - x;
        let highest = offset.dot(n) + half.dot(n.abs());
        let margin = 1e-12 * (offset.abs().element_sum() + half.element_sum());
        highest > -margin && nd.plane.is_none_or(|(ne, least)| x.dot(ne) > least)
    }

    /// The draw weight of inner node `node` at `x` (0 where none of its faces may light
    /// `x`): its descendants' [`LOOKAHEAD`] levels down.
    fn weight(&self, node: usize, x: DVec3, n: DVec3) -> f64 {
        self.weight_ahead(node, x, n, LOOKAHEAD)
    }

    /// The sum of the point weights of `node`'s descendants `depth` levels down (or of
    /// those that have no children), each 0 where none of its faces may light `x`.
    fn weight_ahead(&self, node: usize, x: DVec3, n: DVec3, depth: u32) -> f64 {
        let nd = &self.nodes[node];
        if !self.may_light(node, x, n) {
            return 0.0;
        }
        let size = (nd.hi - nd.lo).length_squared();
        let offset = nd.centroid - x;
        // Only a node large beside its distance is looked into: a small far one is a point.
        let near = size > NEAR * offset.length_squared();
        if let (Some((l, r)), true) = (nd.children, depth > 0 && near) {
            return self.weight_ahead(l, x, n, depth - 1) + self.weight_ahead(r, x, n, depth - 1);
        }
        soft_weight(nd.power, offset, n, nd.plane.map(|p| p.0), size)
    }

    /// The faces (indices, ascending) other than `own` that may light `x` (normal `n`), or
    /// `None` if there are more than `most`.
    pub fn facing(
        &self,
        faces: &[Face],
        x: DVec3,
        n: DVec3,
        own: u32,
        most: usize,
    ) -> Option<Vec<usize>> {
        let mut found = Vec::new();
        let mut stack = Vec::new();
        if !self.nodes.is_empty() {
            stack.push(0);
        }
        while let Some(node) = stack.pop() {
            let nd = &self.nodes[node];
            match nd.children {
                Some((l, r)) => {
                    if self.may_light(node, x, n) {
                        stack.push(r);
                        stack.push(l);
                    }
                }
                None => {
                    for &k in &self.order[nd.start..nd.end] {
                        if faces[k].id != own && faces[k].may_light(x, n) {
                            if found.len() == most {
                                return None;
                            }
                            found.push(k);
                        }
                    }
                }
            }
        }
        found.sort_unstable();
        Some(found)
    }

    /// Draws a face for `x` (normal `n`) from `u ∈ [0, 1)`: from the root, each child with
    /// probability proportional to its weight down to a node of at most [`CLUSTER`] faces,
    /// then one of its faces by the faces' weights, `u` rescaled at each step into the
    /// chosen part's share (so that stratified `u` give stratified draws). Returns the face
    /// and its probability, or `None` where the descent meets zero weights only.
    pub fn draw(
        &self,
        faces: &[Face],
        x: DVec3,
        n: DVec3,
        own: u32,
        mut u: f64,
    ) -> Option<(usize, f64)> {
        let mut node = 0;
        let mut p = 1.0f64;
        if self.nodes.is_empty() {
            return None;
        }
        while let (Some((l, r)), true) = (
            self.nodes[node].children,
            self.nodes[node].end - self.nodes[node].start > CLUSTER,
        ) {
            let (wl, wr) = (self.weight(l, x, n), self.weight(r, x, n));
            let pl = split(wl, wr)?;
            if u < pl {
                (node, p, u) = (l, p * pl, u / pl);
            } else {
                (node, p, u) = (r, p * (1.0 - pl), (u - pl) / (1.0 - pl));
            }
            u = u.clamp(0.0, 1.0 - f64::EPSILON);
        }
        let nd = &self.nodes[node];
        let members = &self.order[nd.start..nd.end];
        debug_assert!(
            members.len() <= CLUSTER,
            "a node of one face or at most CLUSTER"
        );
        let mut weights = [0.0f64; CLUSTER];
        let mut total = 0.0;
        for (w, &k) in weights.iter_mut().zip(members) {
            if faces[k].id != own && faces[k].may_light(x, n) {
                *w = faces[k].weight(x, n);
                total += *w;
            }
        }
        if total <= 0.0 || !total.is_finite() {
            return None;
        }
        let at = u * total;
        let mut below = 0.0;
        let mut last = None;
        for (&w, &k) in weights.iter().zip(members) {
            if w <= 0.0 {
                continue;
            }
            last = Some((k, w));
            below += w;
            if at < below {
                break;
            }
        }
        last.map(|(k, w)| (k, p * w / total))
    }
}

/// The probability of the first of two parts of weights `wl` and `wr`, `None` if neither
/// has any.
fn split(wl: f64, wr: f64) -> Option<f64> {
    let total = wl + wr;
    (total > 0.0 && total.is_finite()).then(|| wl / total)
}

/// Appends the subtree over `order` (whose first face is at `start` of the tree's order)
/// to `nodes` and returns its index (children after it).
fn build(faces: &[Face], order: &mut [usize], start: usize, nodes: &mut Vec<Node>) -> usize {
    let at = nodes.len();
    nodes.push(summary(faces, order, start));
    if order.len() > 1 {
        let axis = widest_axis(faces, order);
        order.sort_by(|&a, &b| {
            faces[a].centroid[axis]
                .total_cmp(&faces[b].centroid[axis])
                .then(a.cmp(&b))
        });
        let half = order.len() / 2;
        let (left, right) = order.split_at_mut(half);
        let l = build(faces, left, start, nodes);
        let r = build(faces, right, start + half, nodes);
        nodes[at].children = Some((l, r));
    }
    at
}

/// The node over `faces[order]`, starting at `start` of the tree's order, without children
/// (the caller sets them).
fn summary(faces: &[Face], order: &[usize], start: usize) -> Node {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    let (mut power, mut weighted) = (0.0f64, DVec3::ZERO);
    let mut plane = order.first().map(|&k| (faces[k].normal, f64::INFINITY));
    for &k in order {
        let f = &faces[k];
        for c in &f.corners {
            lo = lo.min(*c);
            hi = hi.max(*c);
        }
        let w = f.luminance * f.area;
        power += w;
        weighted += f.centroid * w;
        plane = plane.and_then(|(ne, least)| {
            (f.normal.dot(ne) >= 1.0 - 1e-12).then(|| (ne, least.min(f.corners[0].dot(ne))))
        });
    }
    let centroid = match power > 0.0 && weighted.is_finite() {
        true => weighted / power,
        false => (lo + hi) * 0.5,
    };
    Node {
        lo,
        hi,
        power,
        centroid,
        plane,
        start,
        end: start + order.len(),
        children: None,
    }
}

/// The axis along which the faces' centroids spread most.
fn widest_axis(faces: &[Face], order: &[usize]) -> usize {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for &k in order {
        lo = lo.min(faces[k].centroid);
        hi = hi.max(faces[k].centroid);
    }
    let extent = hi - lo;
    if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// A sky of `side × side` unit faces over `[0, side]²` at height 10 facing down, and
    /// as many facing up at height 12 (which light nothing below them).
    fn sky(side: u32) -> Vec<Face> {
        let mut faces = Vec::new();
        for (y, down) in [(10.0f32, true), (12.0, false)] {
            for i in 0..side {
                for j in 0..side {
                    let (x, z) = (i as f32, j as f32);
                    let mut v = vec![
                        Vec3::new(x, y, z),
                        Vec3::new(x, y, z + 1.0),
                        Vec3::new(x + 1.0, y, z + 1.0),
                        Vec3::new(x + 1.0, y, z),
                    ];
                    if down {
                        v.reverse();
                    }
                    let id = faces.len() as u32;
                    let le = 1.0 + (i + 2 * j) as f32 % 3.0;
                    let p = Patch::new(id, 0, id, v, [0.5; 3], [le; 3]).expect("face");
                    faces.push(Face::new(&p));
                }
            }
        }
        faces
    }

    /// Points under the sky, some tilted so that only part of it is above their plane, one
    /// facing down (which no face can light), one on the sky's own face 5 and one just
    /// under the sky.
    fn points() -> Vec<(DVec3, DVec3, u32)> {
        vec![
            (DVec3::new(3.0, 0.0, 4.0), DVec3::Y, u32::MAX),
            (
                DVec3::new(-5.0, 2.0, 8.0),
                DVec3::new(1.0, 0.2, 0.0).normalize(),
                u32::MAX,
            ),
            (
                DVec3::new(8.0, 9.0, 8.0),
                DVec3::new(0.3, 0.1, -1.0).normalize(),
                u32::MAX,
            ),
            (DVec3::new(4.0, 5.0, 4.0), -DVec3::Y, u32::MAX),
            (DVec3::new(5.5, 10.0, 5.5), -DVec3::Y, 5),
            (DVec3::new(7.3, 9.8, 2.1), DVec3::Y, u32::MAX),
        ]
    }

    /// The faces other than `own` that may light `x`, by visiting every face.
    fn brute(faces: &[Face], x: DVec3, n: DVec3, own: u32) -> Vec<usize> {
        (0..faces.len())
            .filter(|&k| faces[k].id != own && faces[k].may_light(x, n))
            .collect()
    }

    #[test]
    fn the_faces_found_are_those_that_may_light_the_point() {
        let faces = sky(16);
        let tree = EmitterTree::new(&faces);
        for (x, n, own) in points() {
            let all = brute(&faces, x, n, own);
            assert_eq!(
                tree.facing(&faces, x, n, own, faces.len()),
                Some(all.clone())
            );
            let few = tree.facing(&faces, x, n, own, 8);
            assert_eq!(few, (all.len() <= 8).then_some(all));
        }
    }

    /// Over a fine grid of `u`, each face is drawn as often as the probability the draw
    /// returns for it says (within one grid step per face), only faces that may light the
    /// point are drawn, and every one of them is: so `E[f/p]` is `Σ f` over them.
    #[test]
    fn every_face_that_may_light_a_point_is_drawn_with_the_probability_returned() {
        let faces = sky(16);
        let tree = EmitterTree::new(&faces);
        let grid = 1 << 17;
        for (x, n, own) in points() {
            let all = brute(&faces, x, n, own);
            let mut hits = vec![0u32; faces.len()];
            let mut p = vec![f64::NAN; faces.len()];
            for i in 0..grid {
                let u = (f64::from(i) + 0.5) / f64::from(grid);
                let Some((k, pk)) = tree.draw(&faces, x, n, own, u) else {
                    continue;
                };
                assert!(pk > 0.0 && pk <= 1.0, "probability {pk}");
                assert!(
                    p[k].is_nan() || p[k] == pk,
                    "face {k} drawn with two probabilities"
                );
                p[k] = pk;
                hits[k] += 1;
            }
            let drawn: Vec<usize> = (0..faces.len()).filter(|&k| hits[k] > 0).collect();
            assert_eq!(drawn, all, "the faces drawn at {x}");
            let step = 1.0 / f64::from(grid);
            for &k in &all {
                let seen = f64::from(hits[k]) * step;
                assert!(
                    (seen - p[k]).abs() <= 2.0 * step,
                    "face {k}: {seen} vs {}",
                    p[k]
                );
            }
            let total: f64 = all.iter().map(|&k| p[k]).sum();
            if !all.is_empty() {
                assert!((total - 1.0).abs() < 1e-9, "probabilities sum to {total}");
            }
        }
    }
}
