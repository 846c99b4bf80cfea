//! The refinement oracle: a link's form factor, and how wrong the light it carries may be.
//!
//! A link from source `q` to receiver element `p` carries `ρ_p F_pq B_q`, spread uniformly
//! over `p`. [`Geometry::element_link`] and [`Geometry::cluster_link`] give `F_pq` and a
//! form factor error `δF`; the driver turns it into an error in transported radiosity with
//! the source's current radiosity ([`transported_error`]) and refines the link while that
//! exceeds `ε`.
//!
//! **Element to element.** Faces are one-sided: a pair with either wholly behind the other's
//! plane is culled (`F = 0` exactly). The unoccluded value `F⁰_pq` is the double contour
//! integral ([`mod@crate::geometry::contour`]). The error has three parts, added:
//! - receiver: the spread of the exact point value `F_dx→q` over `x` at `p`'s corners and
//!   centroid (`p` gets one value where the true light varies that much);
//! - source: `A_q/A_p` times the spread of `F_dy→p` over `q`'s corners and centroid (light
//!   leaving different parts of `q` is not weighted alike);
//! - visibility: zero when the shaft between the two pieces is empty
//!   ([`crate::raytrace::shaft`], the faces they belong to excluded) — then `F = F⁰`
//!   exactly. Otherwise `n` rays between stratified point pairs give the visible fraction
//!   `v`, each ray weighted by the point-to-point kernel `cos θ cos θ' / r²` (a ratio
//!   estimator: visibility where the kernel is large counts more), and `F = v F⁰`. A partly
//!   visible link (`0 < v < 1`) gets `max(v, 1 − v) F⁰`, the most it can be off since
//!   `0 ≤ F ≤ F⁰`, so it is refined, not averaged, and shadow boundaries get small elements.
//!   A link whose `n` rays all agree gets `3 F⁰ / n` (the rule of three: a blocked or open
//!   fraction the rays missed is below `3/n` at 95 %).
//!
//! **Element to cluster.** Conservative bounds from the boxes alone, no rays. With `D` the
//! box of `x − y` over `x` in `p`'s box and `y` in the cluster's, `d = min |D|`:
//! `F_pq ≤ F↑ = min(1, c_p · Σ_a (ω⁺_a P_a + ω⁻_a N_a) / (π d²))`, where `c_p = max(−n_p·v)/d`
//! over `v ∈ D` bounds the cosine at `p`, `ω⁺_a = max(v_a)/d` and `ω⁻_a = max(−v_a)/d` bound
//! the direction's components (each clamped to `[0, 1]`), and `P_a`, `N_a` are the cluster's
//! projected areas ([`super::clusters`]). Visibility only lowers `F`, so `0 ≤ F ≤ F↑`. The
//! value used is the point-to-cluster estimate from `p`'s centroid to the cluster's
//! (`c_p(ω) · projected area(ω) / (π r²)`) times a visible fraction from [`CLUSTER_RAYS`]
//! rays to the centroids of faces picked in the cluster (kernel-weighted like above),
//! clamped to `F↑`; the rays only improve the value, the bound does not rely on them. Since the cluster's faces may be
//! unequally bright, its error uses the brightest face below it: `ρ max(F B̄, F↑ B_max − F B̄)`.
//! Overlapping boxes give `d = 0` and an unbounded `F↑`: such a link is always refined.

use std::cell::RefCell;

use glam::{DVec3, Vec3};

use super::clusters::Cluster;
use super::elements::Element;
use crate::geometry::contour::area_times_form_factor;
use crate::geometry::point_to_patch;
use crate::raytrace::shaft::Shafts;
use crate::raytrace::Tracer;
use crate::sampling::{sobol4, stream_seed, PolygonSampler};
use crate::scene::Scene;

/// Occlusion rays per element-to-cluster link.
pub const CLUSTER_RAYS: u32 = 8;

/// How a link's form factor was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum LinkKind {
    /// Empty shaft: the exact contour integral.
    Unoccluded = 0,
    /// Geometry in the shaft: `v F⁰` from occlusion rays.
    Sampled = 1,
    /// Element to cluster: the point estimate within conservative bounds.
    Cluster = 2,
}

/// A link's form factor and its error (for cluster links, `df` is the upper bound `F↑`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eval {
    pub f: f32,
    pub df: f32,
    pub kind: LinkKind,
    /// Occlusion rays cast (a point pair with zero kernel casts none).
    pub rays: u32,
}

thread_local! {
    /// A candidate link's corners in double precision, reused from link to link: the
    /// refinement evaluates every candidate, and two fresh vectors each were its hot path's
    /// only allocations.
    static CORNERS: RefCell<[Vec<DVec3>; 2]> = const { RefCell::new([Vec::new(), Vec::new()]) };
}

/// The two ends of an element-to-element link: receiver `p` (index `ip`, normal `np`) and
/// source `q`.
#[derive(Clone, Copy)]
struct LinkEnds<'e> {
    ip: usize,
    p: &'e Element,
    np: Vec3,
    iq: usize,
    q: &'e Element,
    nq: Vec3,
}

/// What a cluster link's rays need of one face: where they end.
#[derive(Clone, Copy, Debug)]
struct FacePoint {
    centroid: Vec3,
    normal: Vec3,
    area: f64,
}

/// What the oracle needs from the scene.
pub struct Geometry<'a> {
    pub scene: &'a Scene,
    pub shafts: Shafts<'a>,
    pub tracer: Option<&'a Tracer>,
    /// Occlusion rays per sampled link.
    pub rays: u32,
    pub seed: u64,
    /// The faces' centroids, normals and areas in the clusters' order
    /// ([`super::Clusters::order`]), so that a cluster's faces are side by side in memory:
    /// its rays pick faces at random within it, and reading them from the patches was the
    /// cluster links' largest cost besides the rays (a cache miss per ray).
    faces_in_order: Vec<FacePoint>,
}

impl<'a> Geometry<'a> {
    /// The oracle for `scene`, whose clusters list their faces in `order`.
    pub fn new(
        scene: &'a Scene,
        tracer: Option<&'a Tracer>,
        rays: u32,
        seed: u64,
        order: &[u32],
    ) -> Self {
        let faces_in_order = order
            .iter()
            .map(|&f| {
                let p = &scene.patches[f as usize];
                FacePoint {
                    centroid: p.centroid,
                    normal: p.normal,
                    area: p.area,
                }
            })
            .collect();
        Geometry {
            scene,
            shafts: Shafts::new(scene),
            tracer,
            rays,
            seed,
            faces_in_order,
        }
    }

    fn normal(&self, e: &Element) -> Vec3 {
        self.scene.patches[e.face as usize].normal
    }

    /// The link from element `q` to element `p`, `None` if `F_pq = 0` for sure.
    pub fn element_link(&self, ip: usize, p: &Element, iq: usize, q: &Element) -> Option<Eval> {
        if p.face == q.face {
            return None;
        }
        let (np, nq) = (self.normal(p), self.normal(q));
        if !in_front(p, np, q) || !in_front(q, nq, p) {
            return None;
        }
        CORNERS.with_borrow_mut(|[cp, cq]| {
            cp.clear();
            cp.extend(p.corners.iter().map(|v| v.as_dvec3()));
            cq.clear();
            cq.extend(q.corners.iter().map(|v| v.as_dvec3()));
            let ends = LinkEnds {
                ip,
                p,
                np,
                iq,
                q,
                nq,
            };
            self.facing_link(&ends, cp, cq)
        })
    }

    /// [`Geometry::element_link`] of two elements facing each other, their corners `cp` and
    /// `cq` in double precision.
    fn facing_link(&self, e: &LinkEnds, cp: &[DVec3], cq: &[DVec3]) -> Option<Eval> {
        let LinkEnds {
            ip,
            p,
            np,
            iq,
            q,
            nq,
        } = *e;
        let (npd, nqd) = (np.as_dvec3(), nq.as_dvec3());
        let (af, _) = area_times_form_factor(cp, npd, cq, nqd, 1e-7 * p.area);
        let f0 = af / p.area;
        if f0 <= 0.0 {
            return None;
        }
        let recv = spread(cp, p.centroid, npd, cq, nqd);
        let src = q.area / p.area * spread(cq, q.centroid, nqd, cp, npd);
        let (f, vis, kind, rays) = match self.tracer {
            Some(t)
                if !self
                    .shafts
                    .is_empty_between(cp, cq, [p.face as usize, q.face as usize]) =>
            {
                let ends = (ip, p, np, iq, q, nq);
                // Rays actually cast: a point pair whose kernel is zero casts none.
                let mut cast = 0;
                let (v, n) = self.visible_fraction(ends, |x, nx, y, ny| {
                    cast += 1;
                    t.occluded(x, nx, y, ny)
                });
                let bound = if v > 0.0 && v < 1.0 {
                    v.max(1.0 - v)
                } else {
                    (3.0 / n as f64).min(1.0)
                };
                (v * f0, bound * f0, LinkKind::Sampled, cast)
            }
            _ => (f0, 0.0, LinkKind::Unoccluded, 0),
        };
        Some(Eval {
            f: f as f32,
            df: (recv + src + vis) as f32,
            kind,
            rays,
        })
    }

    /// Calls `cast` with the rays element `q` (index `iq`) casts to element `p` (index `ip`)
    /// when their link is evaluated with geometry in its shaft ([`crate::raytrace::Tracer::occluded`]'s
    /// arguments, in order), as if none were blocked.
    pub fn element_rays(
        &self,
        ip: usize,
        p: &Element,
        iq: usize,
        q: &Element,
        cast: &mut dyn FnMut(Vec3, Vec3, Vec3, Vec3) -> bool,
    ) {
        let ends = (ip, p, self.normal(p), iq, q, self.normal(q));
        self.visible_fraction(ends, cast);
    }

    /// The kernel-weighted visible fraction between `n` stratified point pairs of `p` and
    /// `q`, `cast(x, n_x, y, n_y)` saying whether each segment is blocked; with `n`.
    fn visible_fraction(
        &self,
        (ip, p, np, iq, q, nq): (usize, &Element, Vec3, usize, &Element, Vec3),
        mut cast: impl FnMut(Vec3, Vec3, Vec3, Vec3) -> bool,
    ) -> (f64, u32) {
        let (sp, sq) = (
            PolygonSampler::new(&p.corners),
            PolygonSampler::new(&q.corners),
        );
        let seed = stream_seed(self.seed, ip as u64, iq as u64, 0x4852);
        let n = self.rays.max(1);
        let (mut seen, mut total) = (0.0, 0.0);
        for k in 0..n {
            let u = sobol4(k, seed);
            let x = sp.sample([u[0], u[1]]);
            let y = sq.sample([u[2], u[3]]);
            let d = y - x;
            let r2 = d.length_squared() as f64;
            let w = (np.dot(d).max(0.0) as f64) * ((-nq.dot(d)).max(0.0) as f64) / (r2 * r2);
            if !(w > 0.0 && w.is_finite()) {
                continue;
            }
            total += w;
            if !cast(x, np, y, nq) {
                seen += w;
            }
        }
        let v = if total > 0.0 { seen / total } else { 1.0 };
        (v, n)
    }

    /// The link from cluster `q` to element `p` (see the module docs), `None` if `F_pq = 0`.
    pub fn cluster_link(&self, ip: usize, p: &Element, iq: usize, q: &Cluster) -> Option<Eval> {
        self.cluster_link_unless(ip, p, iq, q, &|_, _| false)
            .map(|(eval, _)| eval)
    }

    /// [`Geometry::cluster_link`], except that a link which `refined(F↑, f_max)` says will
    /// be refined whatever its rays find (its value is at most `f_max`) casts none: it is
    /// returned valued as fully visible, with `true` (its value is then a placeholder, never
    /// to be kept).
    pub fn cluster_link_unless(
        &self,
        ip: usize,
        p: &Element,
        iq: usize,
        q: &Cluster,
        refined: &dyn Fn(f32, f64) -> bool,
    ) -> Option<(Eval, bool)> {
        let np = self.normal(p).as_dvec3();
        let (plo, phi) = p.bounds();
        // D = box of x − y.
        let lo = (plo - q.hi).as_dvec3();
        let hi = (phi - q.lo).as_dvec3();
        // Largest −n_p·v over D: q's box must reach in front of p's plane.
        let reach = (-np * lo).max(-np * hi);
        let reach = reach.x + reach.y + reach.z;
        if reach <= 0.0 {
            return None;
        }
        let gap = DVec3::ZERO.max(lo).max(-hi);
        let d = gap.length();
        let estimate = point_estimate(p, np, q);
        if d <= 0.0 {
            let eval = Eval {
                f: estimate as f32,
                df: f32::INFINITY,
                kind: LinkKind::Cluster,
                rays: 0,
            };
            return Some((eval, false));
        }
        let c = (reach / d).min(1.0);
        let up = (hi.max(DVec3::ZERO) / d).min(DVec3::ONE);
        let down = ((-lo).max(DVec3::ZERO) / d).min(DVec3::ONE);
        let projected = up.dot(q.proj_pos) + down.dot(q.proj_neg);
        if projected <= 0.0 {
            return None;
        }
        let bound = (c * projected / (std::f64::consts::PI * d * d)).min(1.0);
        let unvalued = self.tracer.is_some() && refined(bound as f32, estimate.min(bound));
        let (v, rays) = match self.tracer {
            Some(t) if !unvalued => {
                let mut cast = 0;
                let v = self.cluster_visibility(ip, p, iq, q, |x, nx, y, ny| {
                    cast += 1;
                    t.occluded(x, nx, y, ny)
                });
                (v, cast)
            }
            _ => (1.0, 0),
        };
        let eval = Eval {
            f: (v * estimate).min(bound) as f32,
            df: bound as f32,
            kind: LinkKind::Cluster,
            rays,
        };
        Some((eval, unvalued))
    }

    /// Calls `cast` with the rays cluster `q` (index `iq`) casts to element `p` (index `ip`)
    /// when their link is evaluated, as [`Geometry::element_rays`].
    pub fn cluster_rays(
        &self,
        ip: usize,
        p: &Element,
        iq: usize,
        q: &Cluster,
        cast: &mut dyn FnMut(Vec3, Vec3, Vec3, Vec3) -> bool,
    ) {
        self.cluster_visibility(ip, p, iq, q, cast);
    }

    /// The kernel-weighted visible fraction between points of `p` and the centroids of
    /// [`CLUSTER_RAYS`] faces of `q` (chosen uniformly by index), each weighted by
    /// `A_k cos θ_p cos θ_k / r²`, `cast(x, n_x, y, n_y)` saying whether each segment is
    /// blocked; 1 if no chosen face faces `p`.
    fn cluster_visibility(
        &self,
        ip: usize,
        p: &Element,
        iq: usize,
        q: &Cluster,
        mut cast: impl FnMut(Vec3, Vec3, Vec3, Vec3) -> bool,
    ) -> f64 {
        let np = self.normal(p);
        let sp = PolygonSampler::new(&p.corners);
        let seed = stream_seed(self.seed, ip as u64, iq as u64, 0x434c);
        let faces = &self.faces_in_order[q.first as usize..(q.first + q.count) as usize];
        let (mut seen, mut total) = (0.0, 0.0);
        for k in 0..CLUSTER_RAYS {
            let u = sobol4(k, seed);
            let x = sp.sample([u[0], u[1]]);
            let pick = ((u[2] * faces.len() as f32) as usize).min(faces.len() - 1);
            let face = &faces[pick];
            let d = face.centroid - x;
            let r2 = d.length_squared() as f64;
            let w =
                face.area * (np.dot(d).max(0.0) as f64) * ((-face.normal.dot(d)).max(0.0) as f64)
                    / (r2 * r2);
            if !(w > 0.0 && w.is_finite()) {
                continue;
            }
            total += w;
            if !cast(x, np, face.centroid, face.normal) {
                seen += w;
            }
        }
        if total > 0.0 {
            seen / total
        } else {
            1.0
        }
    }
}

/// `F_dp→q` from `p`'s centroid to the cluster's centroid: `cos θ_p · projected area / πr²`.
fn point_estimate(p: &Element, np: DVec3, q: &Cluster) -> f64 {
    let v = (p.centroid - q.centroid).as_dvec3();
    let r2 = v.length_squared();
    if r2 <= 0.0 {
        return 0.0;
    }
    let w = v / r2.sqrt();
    let cos_p = (-np.dot(w)).max(0.0);
    (cos_p * q.projected_area(w) / (std::f64::consts::PI * r2)).min(1.0)
}

/// True if some corner of `to` is in front of `from`'s plane (beyond rounding).
fn in_front(from: &Element, n: Vec3, to: &Element) -> bool {
    let size = from.centroid.abs().max_element() + to.centroid.abs().max_element();
    let tol = 1e-6 * (size + from.centroid.distance(to.centroid));
    to.corners.iter().any(|&v| (v - from.centroid).dot(n) > tol)
}

/// Largest minus smallest unoccluded `F_dx→b` over `a`'s corners and centroid.
fn spread(a: &[DVec3], centroid: Vec3, na: DVec3, b: &[DVec3], nb: DVec3) -> f64 {
    let (lo, hi) = a
        .iter()
        .copied()
        .chain(std::iter::once(centroid.as_dvec3()))
        .map(|x| point_to_patch(x, na, b, nb))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), f| {
            (lo.min(f), hi.max(f))
        });
    hi - lo
}

/// A lower bound of [`transported_error`] of a cluster link with upper bound `df` and a
/// value `f` in `[0, f_max]` (as f32, `f_max` before rounding), whatever its rays find:
/// with `D = F↑ B_max`, `max(F B̄, D − F B̄)` is at least `D / 2`, and at least
/// `D − f_max B̄` since `F ≤ f_max`, so the error is at least `ρ max(D / 2, D − f_max B̄)`.
/// `f_max` is raised by f32's rounding and the result lowered by [`ROUNDING_MARGIN`] of `D`,
/// which covers the f64 roundings of both (a few epsilons of `D`), so it is below every
/// value [`transported_error`] can return.
pub fn cluster_error_floor(df: f32, f_max: f64, rho: f64, b: f64, b_max: f64) -> f64 {
    if b_max <= 0.0 {
        return 0.0;
    }
    let d = df as f64 * b_max;
    let f_max = f_max * (1.0 + 2.0 * f64::from(f32::EPSILON));
    let least = (0.5 * d).max(d - f_max * b.max(0.0));
    (rho * (least - ROUNDING_MARGIN * d)).max(0.0)
}

/// The margin of [`cluster_error_floor`], relative to `F↑ B_max`: far above the few f64
/// roundings it covers.
pub const ROUNDING_MARGIN: f64 = 1e-12;

/// The error in radiosity a link may carry, for one channel: `ρ δF B` for element sources,
/// `ρ max(F B̄, F↑ B_max − F B̄)` for clusters (see the module docs). Zero when the source
/// gives no light.
pub fn transported_error(kind: LinkKind, f: f32, df: f32, rho: f64, b: f64, b_max: f64) -> f64 {
    if b <= 0.0 && b_max <= 0.0 {
        return 0.0;
    }
    let (f, df) = (f as f64, df as f64);
    match kind {
        LinkKind::Cluster => rho * (f * b).max(df * b_max - f * b),
        _ => rho * df * b,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The floor is below the error of every value a cluster link may take (`F` from 0 to
    /// `f_max`, including the minimiser `F B̄ = F↑ B_max / 2`), and within rounding of the
    /// least of them, `ρ max(F↑ B_max / 2, F↑ B_max − f_max B̄)` in closed form.
    #[test]
    fn the_cluster_error_floor_is_the_least_error_of_any_value() {
        let cases = [
            (0.3f32, 0.3, 0.8, 1.0, 2.0),
            (0.3, 0.05, 0.8, 1.0, 2.0),
            (1e-6, 1e-6, 0.5, 3.0, 3.0),
            (1.0, 0.2, 0.99, 0.0, 5.0),
            (0.0625, 0.001, 0.1, 7.0, 7.5),
        ];
        for (df, f_max, rho, b, b_max) in cases {
            let floor = cluster_error_floor(df, f_max, rho, b, b_max);
            let d = f64::from(df) * b_max;
            let least = rho * (d / 2.0).max(d - f_max * b);
            assert!(
                floor <= least && floor >= least * (1.0 - 1e-6),
                "{floor} {least}"
            );
            let at = |f: f32| transported_error(LinkKind::Cluster, f, df, rho, b, b_max);
            let minimiser = if b > 0.0 {
                (d / (2.0 * b)).min(f_max)
            } else {
                0.0
            } as f32;
            let values = (0..=64).map(|k| (f_max * k as f64 / 64.0) as f32);
            for f in values.chain([minimiser, f_max as f32]) {
                assert!(at(f) >= floor, "F {f}: {} < {floor}", at(f));
            }
            // At the minimiser the error is the least, up to F's rounding to f32.
            assert!(at(minimiser) <= least * (1.0 + 1e-6), "{}", at(minimiser));
        }
        assert_eq!(cluster_error_floor(0.5, 0.5, 0.9, 1.0, 0.0), 0.0);
    }
}
