//! The gather / push-pull operator and the iteration that solves with it.
//!
//! [`Operator::apply`] maps radiosity `B` to `E + ρ K B` on the hierarchy (Hanrahan, Salzman &
//! Aupperle 1991): every element gathers `Σ F B` over its links ([`LinkSet::gather`]); the
//! gathered sums are pushed down each face's tree (a child receives all its ancestors'
//! gathered light, since they were spread uniformly), a leaf's radiosity is `E + ρ ·` what
//! reached it, and radiosity is pulled back up as area-weighted averages of the children, to
//! the face roots and through the clusters. [`solve`] iterates it (Jacobi on the hierarchy,
//! which started from `E` sums the bounces) until no element changes by more than the
//! tolerance.

use super::clusters::Clusters;
use super::elements::Elements;
use super::links::{LinkSet, Radiosity};
use super::node::Node;

/// Per input face: reflectance and emitted radiosity `E = π L_e`, per channel.
#[derive(Clone, Debug)]
pub struct FaceData {
    pub rho: Vec<[f64; 3]>,
    pub e: Vec<[f64; 3]>,
}

/// `B ↦ E + ρ K B` on one hierarchy and link set.
pub struct Operator<'a> {
    pub links: &'a LinkSet,
    pub elements: &'a Elements,
    pub clusters: &'a Clusters,
    pub faces: &'a FaceData,
}

/// How a solve went.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveInfo {
    pub iterations: usize,
    /// Largest change of any element's radiosity in the last iteration.
    pub change: f64,
}

/// The iteration ran out before converging.
#[derive(Debug, thiserror::Error)]
#[error("hierarchical solve did not converge in {iterations} iterations (last change {change:.3e}, tolerance {tol:.3e})")]
pub struct NoConvergence {
    pub iterations: usize,
    pub change: f64,
    pub tol: f64,
}

impl Operator<'_> {
    /// `E + ρ K b` with radiosity pulled up to every element and cluster.
    pub fn apply(&self, b: &Radiosity) -> Radiosity {
        let mut gathered = vec![[0.0; 3]; self.elements.len()];
        self.links.gather(b, &mut gathered);
        self.push_pull(&gathered)
    }

    /// Pushes `gathered` down every face's tree and pulls the radiosity up (see the module
    /// docs); `gathered` has one entry per element.
    pub fn push_pull(&self, gathered: &[[f64; 3]]) -> Radiosity {
        let n = self.elements.len();
        let mut out = Radiosity {
            elements: vec![[0.0; 3]; n],
            clusters: vec![[0.0; 3]; self.clusters.items.len()],
            cluster_max: vec![[0.0; 3]; self.clusters.items.len()],
        };
        let faces = self.faces.e.len();
        let mut face_max = vec![[0.0; 3]; faces];
        for (f, m) in face_max.iter_mut().enumerate() {
            *m = self.push(f, [0.0; 3], gathered, &mut out.elements).1;
        }
        self.pull_clusters(&mut out, &face_max);
        out
    }

    /// Radiosity of element `e` and its brightest leaf, given what its ancestors gathered.
    fn push(
        &self,
        e: usize,
        inherited: [f64; 3],
        gathered: &[[f64; 3]],
        b: &mut [[f64; 3]],
    ) -> ([f64; 3], [f64; 3]) {
        let el = &self.elements.items[e];
        let g = [0, 1, 2].map(|c| inherited[c] + gathered[e][c]);
        let result = if el.is_leaf() {
            let f = el.face as usize;
            let (rho, em) = (self.faces.rho[f], self.faces.e[f]);
            let v = [0, 1, 2].map(|c| em[c] + rho[c] * g[c]);
            (v, v)
        } else {
            let (mut sum, mut max, mut area) = ([0.0; 3], [0.0f64; 3], 0.0);
            for c in el.children() {
                let (v, m) = self.push(c, g, gathered, b);
                let a = self.elements.items[c].area;
                for k in 0..3 {
                    sum[k] += a * v[k];
                    max[k] = max[k].max(m[k]);
                }
                area += a;
            }
            ([0, 1, 2].map(|k| sum[k] / area), max)
        };
        b[e] = result.0;
        result
    }

    /// Clusters in index order (children first): area-weighted averages and maxima.
    fn pull_clusters(&self, out: &mut Radiosity, face_max: &[[f64; 3]]) {
        for (k, cl) in self.clusters.items.iter().enumerate() {
            let (mut sum, mut max) = ([0.0; 3], [0.0f64; 3]);
            for ch in cl.children {
                let (v, m, a) = match ch.node() {
                    Node::Element(e) => (out.elements[e], face_max[e], self.elements.items[e].area),
                    Node::Cluster(j) => (
                        out.clusters[j],
                        out.cluster_max[j],
                        self.clusters.items[j].area,
                    ),
                };
                for c in 0..3 {
                    sum[c] += a * v[c];
                    max[c] = max[c].max(m[c]);
                }
            }
            out.clusters[k] = [0, 1, 2].map(|c| if cl.area > 0.0 { sum[c] / cl.area } else { 0.0 });
            out.cluster_max[k] = max;
        }
    }

    /// `E` pushed and pulled with nothing gathered: the first iterate.
    pub fn emission(&self) -> Radiosity {
        self.push_pull(&vec![[0.0; 3]; self.elements.len()])
    }
}

/// Iterates `b ← E + ρ K b` from `b` until no element changes by more than `tol`.
pub fn solve(
    op: &Operator,
    b: &mut Radiosity,
    tol: f64,
    max_iters: usize,
) -> Result<SolveInfo, NoConvergence> {
    let mut info = SolveInfo::default();
    for it in 1..=max_iters {
        let next = op.apply(b);
        let change = next
            .elements
            .iter()
            .zip(&b.elements)
            .flat_map(|(x, y)| (0..3).map(move |c| (x[c] - y[c]).abs()))
            .fold(0.0, f64::max);
        *b = next;
        info = SolveInfo {
            iterations: it,
            change,
        };
        if change <= tol {
            return Ok(info);
        }
    }
    Err(NoConvergence {
        iterations: info.iterations,
        change: info.change,
        tol,
    })
}
