//! Closure of each receiver's links: no leaf gathers more than all the light around it, and
//! a leaf that sees only surfaces gathers all of it.
//!
//! A point's form factors to everything it sees sum to at most 1, and to exactly 1 where
//! every direction of its hemisphere meets the front of some face (a closed room). The links'
//! form factors are estimates (cluster links above all: a point estimate from the cluster's
//! centre within a conservative bound), so a leaf's total `R = Σ F` over its links and its
//! ancestors' can come out above 1, and then `ρ R > 1` for `ρ` near 1 and the solve diverges,
//! or below 1 in a closed scene, which loses light at every bounce. Each leaf's gathered sum
//! is therefore scaled by
//! - `1 / R` if its face is **closed**: each of [`CLOSURE_RAYS`] cosine-distributed rays from
//!   stratified points of the face meets the front of a face (none leaves the scene, none
//!   meets a back face, as from a piece inside other geometry);
//! - `1 / max(R, 1)` otherwise.
//!
//! So `ρ K` is a contraction whenever every `ρ < 1` (a cluster shows a convex combination of
//! its faces' radiosity, an element the mean of its leaves, so `‖K x‖∞ ≤ max R ‖x‖∞ ≤ ‖x‖∞`),
//! and a closed furnace keeps its energy exactly: `B = E / (1 − ρ)`. The rays decide only
//! which rule applies: with all `n` rays on front faces, the part of the hemisphere that is
//! open or behind faces is below `3 / n` at 95 % (the rule of three).

use glam::Vec3;
use rayon::prelude::*;

use super::elements::Elements;
use super::links::LinkSet;
use crate::raytrace::Tracer;
use crate::sampling::{sobol4, stream_seed, PolygonSampler};
use crate::scene::{Patch, Scene};

/// Rays per face that decide whether it is closed.
pub const CLOSURE_RAYS: u32 = 64;

/// Per face: every one of [`CLOSURE_RAYS`] cosine rays from it meets a front face.
pub fn closed_faces(scene: &Scene, tracer: &Tracer, seed: u64) -> Vec<bool> {
    scene
        .patches
        .par_iter()
        .map(|p| is_closed(scene, tracer, p, seed))
        .collect()
}

fn is_closed(scene: &Scene, tracer: &Tracer, p: &Patch, seed: u64) -> bool {
    let sampler = PolygonSampler::new(&p.vertices);
    let s = stream_seed(seed, u64::from(p.id), 0, 0x434c_4f53);
    let n = p.normal;
    let t = (p.vertices[1] - p.vertices[0]).normalize_or_zero();
    let b = n.cross(t);
    (0..CLOSURE_RAYS).all(|k| {
        let u = sobol4(k, s);
        let x = sampler.sample([u[0], u[1]]);
        let r = u[2].sqrt();
        let phi = 2.0 * std::f32::consts::PI * u[3];
        let d = (t * (r * libm::cosf(phi)) + b * (r * libm::sinf(phi)) + n * (1.0 - u[2]).sqrt())
            .normalize_or_zero();
        let origin = x + n * tracer.offset(x);
        meets_front(scene, tracer, origin, d)
    })
}

fn meets_front(scene: &Scene, tracer: &Tracer, origin: Vec3, d: Vec3) -> bool {
    tracer
        .first_hit(scene, origin, d)
        .and_then(|h| scene.patches.get(h.patch as usize))
        .is_some_and(|q| q.normal.dot(d) < 0.0)
}

/// Per element, the factor its gathered sum is scaled by (1 for interior elements): see the
/// module docs. `closed[f]` says whether face `f` is closed.
pub fn row_scale(links: &LinkSet, elements: &Elements, closed: &[bool]) -> Vec<f64> {
    let mut scale = vec![1.0f64; elements.len()];
    for (f, &is_closed) in closed.iter().enumerate() {
        scale_below(links, elements, f, 0.0, is_closed, &mut scale);
    }
    scale
}

fn scale_below(
    links: &LinkSet,
    elements: &Elements,
    e: usize,
    inherited: f64,
    closed: bool,
    scale: &mut [f64],
) {
    let r = inherited + links.of(e).iter().map(|l| f64::from(l.f)).sum::<f64>();
    let el = &elements.items[e];
    if el.is_leaf() {
        let s = match (closed, r > 0.0) {
            (true, true) => 1.0 / r,
            _ => 1.0 / r.max(1.0),
        };
        scale[e] = s;
    } else {
        for c in el.children() {
            scale_below(links, elements, c, r, closed, scale);
        }
    }
}
