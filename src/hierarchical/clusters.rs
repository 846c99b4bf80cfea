//! The cluster hierarchy over the input faces: a binary tree of boxes whose leaves are the
//! faces' root elements, so that one link can carry the light of many faces and no initial
//! link between every pair of faces is needed (Smits, Arvo & Greenberg 1994; Sillion 1995).
//!
//! Each cluster keeps what its links' conservative bounds need (see [`super::oracle`]): its
//! box, its faces' total (one-sided) area, their area-weighted centroid, and the
//! per-axis projected areas `P_a = Σ A_k max(n_k,a, 0)` and `N_a = Σ A_k max(−n_k,a, 0)`.
//! Then `Σ_k A_k max(n_k·ω, 0) ≤ Σ_a (max(ω_a, 0) P_a + max(−ω_a, 0) N_a)` for every
//! direction `ω`, with equality when every face is axis-aligned. Clusters are stored
//! children first, so pulling radiosity up is one pass in index order.

use glam::{DVec3, Vec3};

use super::node::NodeId;
use crate::scene::Scene;

/// A set of input faces in a box.
#[derive(Clone, Debug)]
pub struct Cluster {
    pub lo: Vec3,
    pub hi: Vec3,
    /// Total area of the faces inside.
    pub area: f64,
    /// Area-weighted centroid of the faces.
    pub centroid: Vec3,
    /// `P_a`: area projected on each positive axis by the faces facing it.
    pub proj_pos: DVec3,
    /// `N_a`: the same for the negative axes.
    pub proj_neg: DVec3,
    pub children: [NodeId; 2],
    /// The faces inside are `Clusters::order[first .. first + count]`.
    pub first: u32,
    pub count: u32,
}

impl Cluster {
    /// `Σ_a (max(ω_a, 0) P_a + max(−ω_a, 0) N_a)`: the faces' projected area towards `ω`
    /// (an upper bound; exact for axis-aligned faces).
    pub fn projected_area(&self, w: DVec3) -> f64 {
        let pos = w.max(DVec3::ZERO);
        let neg = (-w).max(DVec3::ZERO);
        pos.dot(self.proj_pos) + neg.dot(self.proj_neg)
    }
}

/// What one subtree sums to while building.
struct Summary {
    lo: Vec3,
    hi: Vec3,
    area: f64,
    moment: DVec3,
    pos: DVec3,
    neg: DVec3,
}

/// The hierarchy and its root (an element when the scene has one face).
#[derive(Clone, Debug)]
pub struct Clusters {
    pub items: Vec<Cluster>,
    pub root: Option<NodeId>,
    /// Face indices in tree order: every cluster's faces are a contiguous range.
    pub order: Vec<u32>,
}

impl Clusters {
    /// Median splits along the widest axis of the face centroids.
    pub fn build(scene: &Scene) -> Clusters {
        let mut faces: Vec<usize> = (0..scene.patches.len()).collect();
        let mut c = Clusters {
            items: Vec::new(),
            root: None,
            order: Vec::new(),
        };
        if !faces.is_empty() {
            let (root, _) = c.build_range(scene, &mut faces, 0);
            c.root = Some(root);
        }
        c.order = faces.iter().map(|&f| f as u32).collect();
        c
    }

    fn build_range(
        &mut self,
        scene: &Scene,
        faces: &mut [usize],
        first: usize,
    ) -> (NodeId, Summary) {
        if faces.len() == 1 {
            let p = &scene.patches[faces[0]];
            let (lo, hi) = p.vertices.iter().fold(
                (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                |(lo, hi), v| (lo.min(*v), hi.max(*v)),
            );
            let n = p.normal.as_dvec3() * p.area;
            let s = Summary {
                lo,
                hi,
                area: p.area,
                moment: p.centroid.as_dvec3() * p.area,
                pos: n.max(DVec3::ZERO),
                neg: (-n).max(DVec3::ZERO),
            };
            return (NodeId::element(faces[0]), s);
        }
        let (lo, hi) = faces.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), &f| {
                let c = scene.patches[f].centroid;
                (lo.min(c), hi.max(c))
            },
        );
        let axis = (hi - lo).max_position();
        let mid = faces.len() / 2;
        faces.select_nth_unstable_by(mid, |&a, &b| {
            let (ca, cb) = (scene.patches[a].centroid, scene.patches[b].centroid);
            ca[axis].total_cmp(&cb[axis]).then(a.cmp(&b))
        });
        let (left, right) = faces.split_at_mut(mid);
        let (l, sl) = self.build_range(scene, left, first);
        let (r, sr) = self.build_range(scene, right, first + mid);
        let s = Summary {
            lo: sl.lo.min(sr.lo),
            hi: sl.hi.max(sr.hi),
            area: sl.area + sr.area,
            moment: sl.moment + sr.moment,
            pos: sl.pos + sr.pos,
            neg: sl.neg + sr.neg,
        };
        let centroid = if s.area > 0.0 {
            (s.moment / s.area).as_vec3()
        } else {
            0.5 * (s.lo + s.hi)
        };
        self.items.push(Cluster {
            lo: s.lo,
            hi: s.hi,
            area: s.area,
            centroid,
            proj_pos: s.pos,
            proj_neg: s.neg,
            children: [l, r],
            first: first as u32,
            count: faces.len() as u32,
        });
        (NodeId::cluster(self.items.len() - 1), s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Patch;

    fn square(id: u32, z: f32, up: bool) -> Patch {
        let mut v = vec![
            Vec3::new(0.0, 0.0, z),
            Vec3::new(1.0, 0.0, z),
            Vec3::new(1.0, 1.0, z),
            Vec3::new(0.0, 1.0, z),
        ];
        if !up {
            v.reverse();
        }
        Patch::new(id, 0, id, v, [0.5; 3], [0.0; 3]).unwrap()
    }

    #[test]
    fn the_root_sums_its_faces_and_children_come_first() {
        let patches: Vec<Patch> = (0..5).map(|k| square(k, k as f32, k % 2 == 0)).collect();
        let scene = Scene::from_patches("t", vec!["o".into()], patches);
        let c = Clusters::build(&scene);
        assert_eq!(c.items.len(), 4);
        let root = c.items.last().unwrap();
        assert_eq!(c.root, Some(NodeId::cluster(3)));
        assert!((root.area - 5.0).abs() < 1e-12);
        // Three faces look up (+z), two down.
        assert!((root.projected_area(DVec3::Z) - 3.0).abs() < 1e-12);
        assert!((root.projected_area(-DVec3::Z) - 2.0).abs() < 1e-12);
        assert_eq!(root.lo, Vec3::ZERO);
        assert_eq!(root.hi, Vec3::new(1.0, 1.0, 4.0));
        for (k, cl) in c.items.iter().enumerate() {
            for ch in cl.children {
                if let super::super::node::Node::Cluster(j) = ch.node() {
                    assert!(j < k);
                }
            }
        }
    }
}
