//! The gather / push-pull operator and the solve with it.
//!
//! On the hierarchy (Hanrahan, Salzman & Aupperle 1991) every element gathers `Σ F B` over its
//! links ([`LinkSet::gather`]); the gathered sums are pushed down each face's tree (a child
//! receives all its ancestors' gathered light, since they were spread uniformly), a leaf's
//! radiosity is `E + ρ ·` what reached it, and radiosity is pulled back up as area-weighted
//! averages of the children, to the face roots and through the clusters.
//!
//! Reflectance and emission are the same over a face's tree, so on the element radiosities
//! this map is `B ↦ E + ρ K B`, with `K` the gather and push-pull without them. [`GatherOperator`]
//! implements [`solve::Operator`] as that `K` on the element vector, three channels
//! interleaved (`x[3e + c]`), and [`solve_gather`] runs Jacobi on it, its geometric tail extrapolated (started from
//! `E`, it sums the bounces), with the stopping rule every solver shares: the true residual
//! `‖E − (I − ρK) B‖∞` over elements and channels at most `max(abs_tol, rel_tol · max E)`.
//! Clusters are not unknowns: their radiosity is pulled from the face roots.

use glam::DVec3;

use super::clusters::Clusters;
use super::elements::Elements;
use super::links::{LinkSet, Radiosity};
use super::node::Node;
use crate::solve::{self, SolveError, SolveInfo};

/// Per input face: reflectance and emitted radiosity `E = π L_e`, per channel, and the
/// front normal.
#[derive(Clone, Debug)]
pub struct FaceData {
    pub rho: Vec<[f64; 3]>,
    pub e: Vec<[f64; 3]>,
    pub normal: Vec<DVec3>,
}

/// What a cluster sends each way: per axis direction (`+x, +y, +z, −x, −y, −z`) and channel,
/// `Σ_k A_k B_k max(0, ±n_k,a)` over its faces. Divided by the matching projected area it is
/// the radiosity of the faces that face that way ([`toward`]).
pub type Directional = [[f64; 3]; 6];

/// The radiosity cluster `cl` shows towards unit direction `w` (from the cluster outwards):
/// the projected-area-weighted radiosity of its faces that face `w`, `0` if none does. A
/// cluster's area average would mix in faces turned away from the receiver (a lamp facing
/// down, the undersides of boxes), so light sent through cluster links would be off by the
/// ratio of the two.
pub fn toward(dir: &Directional, cl: &super::clusters::Cluster, w: DVec3) -> [f64; 3] {
    let proj = cl.projected_area(w);
    if proj.is_nan() || proj <= 0.0 {
        return [0.0; 3];
    }
    let (pos, neg) = (w.max(DVec3::ZERO), (-w).max(DVec3::ZERO));
    [0, 1, 2].map(|c| {
        let sent = pos.x * dir[0][c]
            + pos.y * dir[1][c]
            + pos.z * dir[2][c]
            + neg.x * dir[3][c]
            + neg.y * dir[4][c]
            + neg.z * dir[5][c];
        (sent / proj).max(0.0)
    })
}

/// A leaf's open area: its area, or 0 if it lies inside other geometry.
fn open_area(el: &super::elements::Element) -> f64 {
    if el.open {
        el.area
    } else {
        0.0
    }
}

/// The mean of children's values over their open area (the part of a face others can see
/// and that can see them), or over their whole area where none of it is open.
#[derive(Default)]
struct OpenMean {
    open: f64,
    area: f64,
    by_open: [f64; 3],
    by_area: [f64; 3],
}

impl OpenMean {
    fn add(&mut self, area: f64, open: f64, v: [f64; 3]) {
        self.area += area;
        self.open += open;
        for (c, x) in v.iter().enumerate() {
            self.by_area[c] += area * x;
            self.by_open[c] += open * x;
        }
    }

    /// The mean and the open area.
    fn value(&self) -> ([f64; 3], f64) {
        if self.open > 0.0 {
            (self.by_open.map(|s| s / self.open), self.open)
        } else {
            (self.by_area.map(|s| s / self.area), 0.0)
        }
    }
}

/// The gather and push-pull on one hierarchy and link set (see the module docs).
pub struct GatherOperator<'a> {
    pub links: &'a LinkSet,
    pub elements: &'a Elements,
    pub clusters: &'a Clusters,
    pub faces: &'a FaceData,
}

impl GatherOperator<'_> {
    /// Pushes `gathered` down every face's tree and pulls the radiosity up (see the module
    /// docs); `gathered` has one entry per element.
    pub fn push_pull(&self, gathered: &[[f64; 3]]) -> Radiosity {
        let n = self.elements.len();
        let mut elements = vec![[0.0; 3]; n];
        let faces = self.faces.e.len();
        let mut face_max = vec![[0.0; 3]; faces];
        for (f, m) in face_max.iter_mut().enumerate() {
            *m = self.push(f, [0.0; 3], gathered, &mut elements).1;
        }
        self.pulled(elements, &face_max)
    }

    /// Element radiosities with the clusters pulled up from them, given each face's brightest
    /// leaf.
    fn pulled(&self, elements: Vec<[f64; 3]>, face_max: &[[f64; 3]]) -> Radiosity {
        let (clusters, cluster_max, cluster_dir) = self.pull_clusters(&elements, Some(face_max));
        Radiosity {
            elements,
            clusters,
            cluster_max,
            cluster_dir,
        }
    }

    /// Radiosity of element `e` and its brightest leaf, given what its ancestors gathered.
    fn push(
        &self,
        e: usize,
        inherited: [f64; 3],
        gathered: &[[f64; 3]],
        b: &mut [[f64; 3]],
    ) -> ([f64; 3], [f64; 3]) {
        let (v, max, _) = self.push_open(e, inherited, gathered, b);
        (v, max)
    }

    /// [`Self::push`], with the open area below `e` (see [`OpenMean`]).
    fn push_open(
        &self,
        e: usize,
        inherited: [f64; 3],
        gathered: &[[f64; 3]],
        b: &mut [[f64; 3]],
    ) -> ([f64; 3], [f64; 3], f64) {
        let el = &self.elements.items[e];
        let g = [0, 1, 2].map(|c| inherited[c] + gathered[e][c]);
        let result = if el.is_leaf() {
            let f = el.face as usize;
            let (rho, em) = (self.faces.rho[f], self.faces.e[f]);
            let s = self.links.scale(e);
            let v = [0, 1, 2].map(|c| em[c] + rho[c] * s * g[c]);
            (v, v, open_area(el))
        } else {
            let (mut mean, mut max) = (OpenMean::default(), [0.0f64; 3]);
            for c in el.children() {
                let (v, m, open) = self.push_open(c, g, gathered, b);
                mean.add(self.elements.items[c].area, open, v);
                for k in 0..3 {
                    max[k] = max[k].max(m[k]);
                }
            }
            let (v, open) = mean.value();
            (v, max, open)
        };
        b[e] = result.0;
        result
    }

    /// `(K x)` below element `e`: what reached it and its ancestors, averaged over its open
    /// leaves (no reflectance, no emission); with the open area below `e`.
    fn push_gathered(
        &self,
        e: usize,
        inherited: [f64; 3],
        gathered: &[[f64; 3]],
        out: &mut [[f64; 3]],
    ) -> ([f64; 3], f64) {
        let el = &self.elements.items[e];
        let g = [0, 1, 2].map(|c| inherited[c] + gathered[e][c]);
        let (v, open) = if el.is_leaf() {
            let s = self.links.scale(e);
            (g.map(|x| s * x), open_area(el))
        } else {
            let mut mean = OpenMean::default();
            for c in el.children() {
                let (v, open) = self.push_gathered(c, g, gathered, out);
                mean.add(self.elements.items[c].area, open, v);
            }
            mean.value()
        };
        out[e] = v;
        (v, open)
    }

    /// Clusters in index order (children first): area-weighted averages of the face roots'
    /// radiosity in `elements`, given each face's brightest leaf the maxima (else empty), and
    /// what each sends each way ([`Directional`]).
    #[allow(clippy::type_complexity)]
    fn pull_clusters(
        &self,
        elements: &[[f64; 3]],
        face_max: Option<&[[f64; 3]]>,
    ) -> (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<Directional>) {
        let count = self.clusters.items.len();
        let mut avg = vec![[0.0; 3]; count];
        let mut top = vec![[0.0; 3]; if face_max.is_some() { count } else { 0 }];
        let mut dir = vec![[[0.0; 3]; 6]; count];
        for (k, cl) in self.clusters.items.iter().enumerate() {
            let (mut sum, mut max) = ([0.0; 3], [0.0f64; 3]);
            let mut sent = [[0.0; 3]; 6];
            for ch in cl.children {
                match ch.node() {
                    Node::Element(e) => {
                        let n = self.faces.normal[e] * self.elements.items[e].area;
                        let axes = [n.x, n.y, n.z, -n.x, -n.y, -n.z];
                        for (s, a) in sent.iter_mut().zip(axes) {
                            if a > 0.0 {
                                for c in 0..3 {
                                    s[c] += a * elements[e][c];
                                }
                            }
                        }
                    }
                    Node::Cluster(j) => {
                        for (s, d) in sent.iter_mut().zip(&dir[j]) {
                            for c in 0..3 {
                                s[c] += d[c];
                            }
                        }
                    }
                }
                let (v, m, a) = match ch.node() {
                    Node::Element(e) => (
                        elements[e],
                        face_max.map_or([0.0; 3], |fm| fm[e]),
                        self.elements.items[e].area,
                    ),
                    Node::Cluster(j) => (
                        avg[j],
                        top.get(j).copied().unwrap_or([0.0; 3]),
                        self.clusters.items[j].area,
                    ),
                };
                for c in 0..3 {
                    sum[c] += a * v[c];
                    max[c] = max[c].max(m[c]);
                }
            }
            avg[k] = [0, 1, 2].map(|c| if cl.area > 0.0 { sum[c] / cl.area } else { 0.0 });
            if let Some(t) = top.get_mut(k) {
                *t = max;
            }
            dir[k] = sent;
        }
        (avg, top, dir)
    }

    /// `E` pushed and pulled with nothing gathered: the first iterate.
    pub fn emission(&self) -> Radiosity {
        self.push_pull(&vec![[0.0; 3]; self.elements.len()])
    }

    /// The full radiosity (clusters and brightest leaves pulled up) of element radiosities.
    pub fn radiosity(&self, elements: Vec<[f64; 3]>) -> Radiosity {
        let face_max: Vec<[f64; 3]> = (0..self.faces.e.len())
            .map(|f| self.brightest_leaf(f, &elements))
            .collect();
        self.pulled(elements, &face_max)
    }

    /// Per channel, the largest radiosity of a leaf under element `e`.
    fn brightest_leaf(&self, e: usize, elements: &[[f64; 3]]) -> [f64; 3] {
        let el = &self.elements.items[e];
        if el.is_leaf() {
            return elements[e];
        }
        el.children().fold([0.0f64; 3], |m, c| {
            let v = self.brightest_leaf(c, elements);
            [0, 1, 2].map(|k| m[k].max(v[k]))
        })
    }

    /// Reflectance and emission of every element (its face's), channels interleaved.
    fn element_data(&self) -> (Vec<f64>, Vec<f64>) {
        let faces = self.elements.items.iter().map(|el| el.face as usize);
        let rho = faces.clone().flat_map(|f| self.faces.rho[f]).collect();
        let e = faces.flat_map(|f| self.faces.e[f]).collect();
        (rho, e)
    }
}

impl solve::Operator for GatherOperator<'_> {
    /// Three unknowns (channels) per element.
    fn n(&self) -> usize {
        3 * self.elements.len()
    }

    /// `out = K x`: gather with clusters pulled from `x`'s face roots, then push and pull
    /// without reflectance or emission.
    fn apply(&self, x: &[f64], out: &mut [f64]) {
        let (x, rest) = x.as_chunks::<3>();
        let (out, out_rest) = out.as_chunks_mut::<3>();
        assert!(
            rest.is_empty()
                && out_rest.is_empty()
                && x.len() == self.elements.len()
                && out.len() == x.len(),
            "dimension mismatch: {} elements",
            self.elements.len()
        );
        let (_, _, dir) = self.pull_clusters(x, None);
        let mut gathered = vec![[0.0; 3]; x.len()];
        self.links.gather_with(&mut gathered, |l| {
            let s = match l.source.node() {
                Node::Element(i) => x[i],
                Node::Cluster(i) => {
                    let cl = &self.clusters.items[i];
                    let to = self.elements.items[l.receiver as usize].centroid - cl.centroid;
                    toward(&dir[i], cl, to.as_dvec3().normalize_or_zero())
                }
            };
            let f = l.f as f64;
            [f * s[0], f * s[1], f * s[2]]
        });
        for f in 0..self.faces.e.len() {
            self.push_gathered(f, [0.0; 3], &gathered, out);
        }
    }
}

/// Solves `B = E + ρ K B` by Jacobi from `b` (a warm start: the previous pass's radiosity)
/// until the true residual over elements and channels is at most
/// `max(abs_tol, rel_tol · max E)`, and sets `b` to the result (clusters pulled up). The
/// returned report's `b` is the same element radiosity, channels interleaved.
///
/// Jacobi's steps shrink by the operator's dominant ratio `λ` (about `ρ` in a closed room),
/// so near `ρ = 1` it needs `ln(tol) / ln(λ)` steps (14,000 for `ρ = 0.999`). Once two
/// successive step ratios agree to [`TAIL_SETTLED`], the rest of the geometric series is
/// added at once (`b + Δ λ / (1 − λ)`, Aitken's extrapolation of the bounce series) and kept
/// only if its true residual is smaller; the stopping rule is unchanged.
///
/// # Errors
/// The solve's: [`SolveError::NoConvergence`] after `max_iters` iterations,
/// [`SolveError::Diverged`] on a non-finite iterate, bad tolerances.
///
/// # Panics
/// If `b` does not have one radiosity per element.
#[track_caller]
pub fn solve_gather(
    op: &GatherOperator,
    b: &mut Radiosity,
    abs_tol: f64,
    rel_tol: f64,
    max_iters: usize,
) -> Result<SolveInfo, SolveError> {
    let start = std::time::Instant::now();
    solve::check_tolerances(abs_tol, rel_tol)?;
    let (rho, e) = op.element_data();
    assert_eq!(b.elements.len() * 3, e.len(), "one radiosity per element");
    let tol = abs_tol.max(rel_tol * e.iter().fold(0.0f64, |m, &v| m.max(v.abs())));
    let step = |x: &[f64], next: &mut [f64]| -> f64 {
        solve::Operator::apply(op, x, next);
        let mut r = 0.0f64;
        for i in 0..x.len() {
            next[i] = e[i] + rho[i] * next[i];
            let d = (next[i] - x[i]).abs();
            r = if d.is_nan() { f64::NAN } else { r.max(d) };
        }
        r
    };
    let mut x = b.elements.as_flattened().to_vec();
    let mut next = vec![0.0; x.len()];
    let mut tail = vec![0.0; x.len()];
    let mut tail_next = vec![0.0; x.len()];
    let (mut last, mut last_ratio, mut jumps) = (f64::NAN, f64::NAN, 0usize);
    let mut k = 0;
    loop {
        let r = step(&x, &mut next);
        if !r.is_finite() {
            return Err(SolveError::Diverged {
                solver: "jacobi",
                iterations: k,
            });
        }
        if r <= tol {
            *b = op.radiosity(x.as_chunks::<3>().0.to_vec());
            return Ok(SolveInfo {
                b: x,
                iterations: k,
                seconds: start.elapsed().as_secs_f64(),
                residual: r,
                history: Vec::new(),
                solver: "jacobi",
                note: (jumps > 0).then(|| format!("{jumps} geometric tails extrapolated")),
            });
        }
        if k >= max_iters {
            return Err(SolveError::NoConvergence {
                solver: "jacobi",
                iterations: k,
                residual: r,
                step: last,
            });
        }
        let ratio = r / last;
        let settled = (ratio - last_ratio).abs() <= TAIL_SETTLED * (1.0 - ratio);
        (last, last_ratio) = (r, ratio);
        if ratio > 0.0 && ratio < 1.0 && settled {
            let c = ratio / (1.0 - ratio);
            for i in 0..x.len() {
                tail[i] = next[i] + c * (next[i] - x[i]);
            }
            let rt = step(&tail, &mut tail_next);
            if rt.is_finite() && rt < r {
                std::mem::swap(&mut x, &mut tail);
                (last, last_ratio) = (f64::NAN, f64::NAN);
                jumps += 1;
                k += 1;
                continue;
            }
        }
        std::mem::swap(&mut x, &mut next);
        k += 1;
    }
}

/// How closely two successive step ratios `λ` must agree, relative to `1 − λ`, before the
/// rest of the geometric series is extrapolated.
const TAIL_SETTLED: f64 = 0.01;
