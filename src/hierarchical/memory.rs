//! What a hierarchical run will need, estimated from its input before anything is allocated,
//! so a run that would not fit under `--max-memory` is refused at once instead of after
//! minutes of refinement.
//!
//! - **Elements: a bound.** Splitting halves an element's longest edge (midpoint split of
//!   triangles and quadrilaterals; a polygon of `n ≥ 5` corners first becomes `n`
//!   quadrilaterals no longer than its diameter), and stops at `min_element`, so each face's
//!   tree has at most `1 + c (4^d − 1) / 3` nodes for the `d` halvings its longest edge needs
//!   (`c` its first split's children). No refinement can make more.
//! - **Links: a calibrated estimate, not a bound** (the only true bound, every element to
//!   every node, is useless). Links per element measured on the generated city,
//!   room-clutter and the Cornell box (`docs/hierarchical.md`) stay under
//!   [`LINKS_PER_ELEMENT_AT_1E_2`] `· √(0.01 / ε)`, capped at every receiving element
//!   linked to every node.
//! - **Two figures.** How far refinement splits the faces is not known before it runs, so
//!   the estimate is given for the faces unsplit (`bytes`: an upper estimate where the faces
//!   are already below `min_element`, as in large scenes) and for every face split down to
//!   `min_element` (`bytes_max`: refinement can grow that far, but rarely does — 10× to 60×
//!   above the measured peak on the city at 2.5k faces and the Cornell box). A run is
//!   refused on the first: refusing on the second would refuse runs that fit; refinement
//!   itself still stops at the limit if splitting takes it there.
//! - **Bytes** from the structures' own sizes: per link three `Link`s (during a refinement
//!   pass the previous pass's links, the links kept and the growth of that list coexist) and
//!   a decision byte; per element the element with four corners and its radiosity, gathered
//!   and pushed sums; per face its patch, its share of the cluster tree, the shafts' and the
//!   ray tracer's copies of its geometry ([`FACE_BYTES`]), and a fixed [`BASE_BYTES`] for the
//!   program itself.

use super::clusters::Cluster;
use super::elements::Element;
use super::links::Link;
use super::Settings;
use crate::scene::{Patch, Scene};

/// Links per reflecting element at ε = 0.01: the largest measured is 138 (generated city,
/// 20,002 faces, 15,241 of them reflecting: 2,108,820 links), so 160.
pub const LINKS_PER_ELEMENT_AT_1E_2: f64 = 160.0;

/// Bytes per link at the peak of a refinement pass.
pub const LINK_BYTES: u64 = 3 * std::mem::size_of::<Link>() as u64 + 1;

/// Bytes per element: itself, four corners, and three radiosity vectors (its B, gathered,
/// pushed).
pub const ELEMENT_BYTES: u64 = (std::mem::size_of::<Element>() + 4 * 12 + 3 * 24) as u64;

/// Bytes per input face beyond its root element: the patch with four corners, two cluster
/// nodes and its index, reflectance and emission, and 256 bytes for Embree's and the shafts'
/// copies of its two triangles (Embree's BVH takes about 100 bytes per triangle).
pub const FACE_BYTES: u64 =
    (std::mem::size_of::<Patch>() + 4 * 12 + 2 * std::mem::size_of::<Cluster>() + 4 + 2 * 24 + 256)
        as u64;

/// The program before any scene: code, the Embree library, thread stacks.
pub const BASE_BYTES: u64 = 16 << 20;

/// The estimate for one run: two figures, because how far refinement will split the faces
/// cannot be known before it runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemoryEstimate {
    /// Links if no face is split (calibrated upper estimate).
    pub links: u64,
    /// Bytes at the peak of refinement if no face is split: what the run is refused on.
    pub bytes: u64,
    /// At most this many elements, every face split down to `min_element` (a bound).
    pub elements_max: u64,
    /// Links with every face split down to `min_element`.
    pub links_max: u64,
    /// Bytes with every face split down to `min_element` (what refinement could grow to).
    pub bytes_max: u64,
    /// Elements in one row of `min_element` along every edge of the faces larger than it:
    /// where faces meet, the light's error does not shrink with the receiver, so refinement
    /// goes down to the floor along shared edges whatever ε is.
    pub edge_elements: u64,
    /// Links of those edge elements (calibrated per element, as `links`).
    pub edge_links: u64,
    /// Bytes of the edge elements and their links.
    pub edge_bytes: u64,
}

/// CPU seconds per link of a refinement and its solves, measured: the unit box at ε = 1e-3
/// evaluated 2.48·10⁶ links in 34 s on 2 threads (2.7·10⁻⁵). A rough figure that says
/// whether a run takes seconds or days.
pub const CPU_SECONDS_PER_LINK: f64 = 2.7e-5;

/// The smallest ε the link estimate is calibrated at (the report's sweep ends there). Below
/// it refinement splits nearly every face to `min_element` (the unit box at 1e-4: 91% of the
/// elements of the full trees), so the run is judged by the figures at the floor.
pub const CALIBRATED_EPSILON: f64 = 1e-4;

/// Longest a run may be estimated to take before it is refused (see [`MemoryEstimate::seconds`]).
pub const MAX_SECONDS: f64 = 3600.0;

impl MemoryEstimate {
    /// Seconds `links` links take on the worker threads ([`CPU_SECONDS_PER_LINK`]).
    pub fn seconds(links: u64) -> f64 {
        links as f64 * CPU_SECONDS_PER_LINK / rayon::current_num_threads().max(1) as f64
    }
}

/// The estimate for `scene` under `settings` (ε and `min_element`).
pub fn estimate(scene: &Scene, settings: &Settings) -> MemoryEstimate {
    estimate_with(scene, settings.epsilon, settings.min_element)
}

fn estimate_with(scene: &Scene, epsilon: f64, min_element: f32) -> MemoryEstimate {
    let (mut elements, mut receivers, mut receiving_faces) = (0u64, 0u64, 0u64);
    let mut edge_elements = 0u64;
    for p in &scene.patches {
        let n = tree_nodes(&p.vertices, min_element);
        if n > 1 {
            let v = &p.vertices;
            let perimeter: f64 = (0..v.len())
                .map(|k| f64::from(v[k].distance(v[(k + 1) % v.len()])))
                .sum();
            let row = (perimeter / f64::from(min_element)).ceil();
            let row = if row < u64::MAX as f64 {
                row as u64
            } else {
                u64::MAX
            };
            edge_elements = edge_elements.saturating_add(row);
        }
        elements = elements.saturating_add(n);
        if !p.is_black() {
            receivers = receivers.saturating_add(n);
            receiving_faces += 1;
        }
    }
    let faces = scene.patches.len() as u64;
    let per_element =
        LINKS_PER_ELEMENT_AT_1E_2 * (0.01 / epsilon).sqrt().max(1.0 / LINKS_PER_ELEMENT_AT_1E_2);
    // Every receiving element linked to every element and cluster at most.
    let links_of = |receivers: u64, nodes: u64| {
        let l = (per_element * receivers as f64).min(receivers as f64 * nodes as f64);
        if l.is_finite() && l < u64::MAX as f64 {
            l.ceil() as u64
        } else {
            u64::MAX
        }
    };
    let bytes_of = |elements: u64, links: u64| {
        BASE_BYTES
            .saturating_add(faces.saturating_mul(FACE_BYTES))
            .saturating_add(elements.saturating_mul(ELEMENT_BYTES))
            .saturating_add(links.saturating_mul(LINK_BYTES))
    };
    let links = links_of(receiving_faces, faces.saturating_mul(2));
    let links_max = links_of(receivers, elements.saturating_add(faces));
    let edge_links = links_of(edge_elements, edge_elements.saturating_add(faces));
    MemoryEstimate {
        links,
        bytes: bytes_of(faces, links),
        elements_max: elements,
        links_max,
        bytes_max: bytes_of(elements, links_max),
        edge_elements,
        edge_links,
        edge_bytes: bytes_of(edge_elements.saturating_add(faces), edge_links),
    }
}

/// Nodes of the full element tree of a face with corners `v` split down to `min_element`.
fn tree_nodes(v: &[glam::Vec3], min_element: f32) -> u64 {
    let longest = (0..v.len())
        .map(|k| v[k].distance(v[(k + 1) % v.len()]))
        .fold(0.0f32, f32::max);
    // Not split (also for a NaN size: the driver splits only while it exceeds the minimum).
    if longest.partial_cmp(&min_element) != Some(std::cmp::Ordering::Greater) {
        return 1;
    }
    // The first split's children and the longest edge they can have.
    let (first, child) = if v.len() <= 4 {
        (4u64, longest / 2.0)
    } else {
        let diameter = v
            .iter()
            .flat_map(|a| v.iter().map(move |b| a.distance(*b)))
            .fold(0.0f32, f32::max);
        (v.len() as u64, diameter.max(longest / 2.0))
    };
    // Halvings each child still needs, then a full quadtree below it.
    let d = halvings(child, min_element);
    let below = 4u64.checked_pow(d + 1).map_or(u64::MAX, |p| (p - 1) / 3);
    first.saturating_mul(below).saturating_add(1)
}

/// How many times `size` must be halved to be at most `min` (64 at most: a bound anyway).
fn halvings(size: f32, min: f32) -> u32 {
    let mut s = f64::from(size);
    let mut d = 0;
    while s > f64::from(min) && d < 64 {
        s /= 2.0;
        d += 1;
    }
    d
}

/// The smallest ε (from the current one upwards, by factors of √10) whose estimate fits
/// under `limit` bytes, if any.
pub fn epsilon_that_fits(scene: &Scene, settings: &Settings, limit: u64) -> Option<f64> {
    let mut eps = settings.epsilon;
    for _ in 0..40 {
        eps *= 10f64.sqrt();
        if estimate_with(scene, eps, settings.min_element).bytes <= limit {
            return Some(eps);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn square(side: f32) -> Vec<Vec3> {
        vec![
            Vec3::ZERO,
            Vec3::new(side, 0.0, 0.0),
            Vec3::new(side, side, 0.0),
            Vec3::new(0.0, side, 0.0),
        ]
    }

    /// Counts the nodes of the tree the driver's rule makes: split while the longest edge
    /// exceeds `min`.
    fn split_all(v: &[Vec3], min: f32) -> u64 {
        let longest = (0..v.len())
            .map(|k| v[k].distance(v[(k + 1) % v.len()]))
            .fold(0.0f32, f32::max);
        if longest <= min {
            return 1;
        }
        1 + super::super::elements::split_polygon(v)
            .iter()
            .map(|c| split_all(c, min))
            .sum::<u64>()
    }

    #[test]
    fn the_element_bound_holds_and_is_exact_for_squares() {
        // A unit square down to 1/8: 1 + 4 + 16 + 64 nodes, by splitting it for real.
        assert_eq!(split_all(&square(1.0), 0.125), 85);
        assert_eq!(tree_nodes(&square(1.0), 0.125), 85);
        assert_eq!(tree_nodes(&square(1.0), 2.0), 1);
        let tri = vec![
            Vec3::ZERO,
            Vec3::new(3.0, 0.0, 0.0),
            Vec3::new(0.5, 1.0, 0.0),
        ];
        let pent = vec![
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(3.0, 1.0, 0.0),
            Vec3::new(1.0, 3.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        ];
        for (poly, min) in [(tri, 0.2), (pent, 0.3)] {
            let real = split_all(&poly, min);
            let bound = tree_nodes(&poly, min);
            assert!(real <= bound, "{real} > {bound}");
        }
        // A tiny minimum saturates instead of overflowing.
        assert_eq!(tree_nodes(&square(1.0), 1e-30), u64::MAX);
    }
}
