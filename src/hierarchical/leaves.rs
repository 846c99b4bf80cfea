//! The leaf elements as a scene: what is rendered and written per leaf.
//!
//! Adaptive subdivision leaves T-vertices: a corner of a small leaf in the middle of a larger
//! neighbour's edge. Smooth shading interpolates each polygon's corner values, so without
//! care the two sides of such an edge disagree and the image shows a crack of shading.
//! Every corner in the trees is a midpoint of midpoints of an input edge, computed as
//! `0.5 (a + b)` on both sides of any shared edge, so the T-vertices of an edge `(a, b)` are
//! found exactly: if the midpoint of `(a, b)` is some leaf's corner, it is inserted, and both
//! halves are searched again. With the T-vertices made corners of the larger leaf (a convex
//! polygon with collinear corners), both sides share the corner values along the edge and the
//! shading is continuous.

use std::collections::HashSet;

use glam::Vec3;

use super::Solution;
use crate::scene::{Patch, Scene};

/// Exact bit pattern of a point, for the corner set.
fn key(v: Vec3) -> [u32; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

/// Appends the corners of the set strictly inside edge `(a, b)`, in order from `a`.
fn t_vertices(a: Vec3, b: Vec3, corners: &HashSet<[u32; 3]>, depth: u32, out: &mut Vec<Vec3>) {
    let m = 0.5 * (a + b);
    if depth == 0 || m == a || m == b || !corners.contains(&key(m)) {
        return;
    }
    t_vertices(a, m, corners, depth - 1, out);
    out.push(m);
    t_vertices(m, b, corners, depth - 1, out);
}

impl Solution {
    /// The leaves as patches (same objects and materials as their faces, T-vertices made
    /// corners), with their radiosity, in [`Solution::leaves`] order, in the scene's
    /// coordinates (and with its origin).
    pub fn leaf_scene(&self, scene: &Scene) -> (Scene, Vec<[f64; 3]>) {
        let leaves = self.leaves();
        let corners: HashSet<[u32; 3]> = leaves
            .iter()
            .flat_map(|&e| self.elements.items[e].corners.iter().map(|&v| key(v)))
            .collect();
        let mut patches = Vec::with_capacity(leaves.len());
        let mut b = Vec::with_capacity(leaves.len());
        let mut polygon = Vec::new();
        for &e in &leaves {
            let el = &self.elements.items[e];
            let face = &scene.patches[el.face as usize];
            polygon.clear();
            let c = &el.corners;
            for k in 0..c.len() {
                polygon.push(c[k]);
                t_vertices(c[k], c[(k + 1) % c.len()], &corners, 32, &mut polygon);
            }
            patches.push(Patch {
                id: 0,
                object: face.object,
                face: face.face,
                vertices: polygon.clone(),
                area: el.area,
                centroid: el.centroid,
                normal: face.normal,
                reflectance: face.reflectance,
                emission: face.emission,
            });
            b.push(self.b.elements[e]);
        }
        // Same coordinates as the faces: outputs of the leaves add the same origin back.
        let leaf_scene = Scene {
            origin: scene.origin,
            gltf: scene.gltf.clone(),
            textured: scene.textured,
            ..Scene::from_patches(&scene.name, scene.objects.clone(), patches)
        };
        (leaf_scene, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn midpoints_of_midpoints_are_found_in_order() {
        let (a, b) = (Vec3::ZERO, Vec3::new(1.0, 0.5, 0.25));
        let m = 0.5 * (a + b);
        let q = 0.5 * (m + b);
        let set: HashSet<[u32; 3]> = [key(m), key(q)].into_iter().collect();
        let mut out = Vec::new();
        t_vertices(a, b, &set, 32, &mut out);
        assert_eq!(out, vec![m, q]);
        // The quarter point alone is no T-vertex: its edge would have to pass the midpoint.
        let only_q: HashSet<[u32; 3]> = [key(q)].into_iter().collect();
        out.clear();
        t_vertices(a, b, &only_q, 32, &mut out);
        assert!(out.is_empty());
    }
}
