//! Links: which node gathers light from which, with the form factor and error found for it,
//! and the link set as an operator on radiosity.
//!
//! A link's receiver is always an element (a cluster's light is gathered by the elements
//! that see it); its source may be an element or a cluster. [`LinkSet`] keeps the links
//! grouped by receiver; [`LinkSet::gather`] applies them to the sources' radiosity, giving
//! each receiver its irradiance-like sum `Σ F_pq B_q` (reflectance is applied by the
//! push-pull, [`super::gather`]). One receiver's sum is one thread's work, in link order, so
//! the result does not depend on the thread count.

use rayon::prelude::*;

use super::node::{Node, NodeId};
use super::oracle::LinkKind;

/// One link: the receiver element gathers `f` times the source's radiosity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link {
    pub receiver: u32,
    pub source: NodeId,
    pub f: f32,
    /// Form factor error (cluster links: the upper bound `F↑`).
    pub df: f32,
    pub kind: LinkKind,
}

/// Radiosity (RGB) of every element and every cluster, with each node's brightest leaf.
#[derive(Clone, Debug, Default)]
pub struct Radiosity {
    pub elements: Vec<[f64; 3]>,
    pub clusters: Vec<[f64; 3]>,
    /// Per cluster: the largest leaf radiosity below it, per channel.
    pub cluster_max: Vec<[f64; 3]>,
    /// Per cluster: what it sends each way (`gather::Directional`).
    pub cluster_dir: Vec<super::gather::Directional>,
}

impl Radiosity {
    /// Average radiosity of node `n`.
    #[inline]
    pub fn of(&self, n: NodeId) -> [f64; 3] {
        match n.node() {
            Node::Element(i) => self.elements[i],
            Node::Cluster(i) => self.clusters[i],
        }
    }

    /// The radiosity node `n` shows an element centred at `at`: its own for an element, for a
    /// cluster that of its faces facing `at` (`gather::toward`).
    pub fn seen_from(&self, n: NodeId, at: glam::Vec3, clusters: &super::Clusters) -> [f64; 3] {
        match n.node() {
            Node::Element(i) => self.elements[i],
            Node::Cluster(i) => {
                let cl = &clusters.items[i];
                let w = (at - cl.centroid).as_dvec3().normalize_or_zero();
                super::gather::toward(&self.cluster_dir[i], cl, w)
            }
        }
    }

    /// Largest radiosity below node `n` (for an element, its own).
    #[inline]
    pub fn max_of(&self, n: NodeId) -> [f64; 3] {
        match n.node() {
            Node::Element(i) => self.elements[i],
            Node::Cluster(i) => self.cluster_max[i],
        }
    }
}

/// Links sorted by receiver, with each receiver's range.
#[derive(Clone, Debug, Default)]
pub struct LinkSet {
    links: Vec<Link>,
    /// Links of element `e` are `links[starts[e]..starts[e + 1]]`.
    starts: Vec<usize>,
    /// Per element, the factor a leaf's gathered sum is scaled by ([`super::closure`]);
    /// empty: 1 for every element.
    scale: Vec<f64>,
}

impl LinkSet {
    /// Groups `links` by receiver (stable: each receiver keeps its links' order) for
    /// `elements` elements.
    pub fn new(mut links: Vec<Link>, elements: usize) -> LinkSet {
        links.sort_by_key(|l| l.receiver);
        let mut starts = vec![0usize; elements + 1];
        for l in &links {
            starts[l.receiver as usize + 1] += 1;
        }
        for k in 0..elements {
            starts[k + 1] += starts[k];
        }
        LinkSet {
            links,
            starts,
            scale: Vec::new(),
        }
    }

    /// Sets each element's scale of its gathered sum (`closure::row_scale`).
    pub fn set_scale(&mut self, scale: Vec<f64>) {
        self.scale = scale;
    }

    /// The factor element `e`'s gathered sum is scaled by at a leaf.
    #[inline]
    pub fn scale(&self, e: usize) -> f64 {
        self.scale.get(e).copied().unwrap_or(1.0)
    }

    pub fn len(&self) -> usize {
        self.links.len()
    }

    pub fn is_empty(&self) -> bool {
        self.links.is_empty()
    }

    pub fn links(&self) -> &[Link] {
        &self.links
    }

    pub fn into_links(self) -> Vec<Link> {
        self.links
    }

    /// Links gathered by element `e`.
    pub fn of(&self, e: usize) -> &[Link] {
        &self.links[self.starts[e]..self.starts[e + 1]]
    }

    /// `out[p] = Σ_{links (p ← q)} F_pq B_q` per channel, for every element `p`.
    pub fn gather(&self, b: &Radiosity, out: &mut [[f64; 3]]) {
        self.gather_with(out, |l| {
            let s = b.of(l.source);
            let f = l.f as f64;
            [f * s[0], f * s[1], f * s[2]]
        });
    }

    /// `out[p] = Σ_{links (p ← q)} term(link)` per channel.
    pub fn gather_with(&self, out: &mut [[f64; 3]], term: impl Fn(&Link) -> [f64; 3] + Sync) {
        out.par_iter_mut().enumerate().for_each(|(e, o)| {
            *o = [0.0; 3];
            if e + 1 < self.starts.len() {
                for l in self.of(e) {
                    let t = term(l);
                    for c in 0..3 {
                        o[c] += t[c];
                    }
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gather_sums_each_receivers_links() {
        let link = |r, s, f| Link {
            receiver: r,
            source: NodeId::element(s),
            f,
            df: 0.0,
            kind: LinkKind::Unoccluded,
        };
        let set = LinkSet::new(
            vec![link(1, 0, 0.5), link(0, 1, 0.25), link(1, 2, 0.125)],
            3,
        );
        let b = Radiosity {
            elements: vec![[1.0; 3], [2.0; 3], [4.0; 3]],
            ..Default::default()
        };
        let mut out = vec![[0.0; 3]; 3];
        set.gather(&b, &mut out);
        assert_eq!(out[0][0], 0.5);
        assert_eq!(out[1][1], 0.5 + 0.5);
        assert_eq!(out[2][2], 0.0);
    }
}
