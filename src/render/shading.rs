//! Per-patch radiance lookup for the renderer: flat (one value per patch) or smooth
//! (radiosity interpolated across shared vertices of coplanar patches of one object).
//!
//! Smooth shading, built once per render by [`Shader::new`]:
//! - Corner positions are welded with a tolerance of `1e-5 ×` the scene scale (a grid of that
//!   cell size, searching the 27 neighbouring cells, so nearby points never fall on opposite
//!   sides of a cell boundary).
//! - A patch corner's value is the area-weighted average of B over the patches that share
//!   the welded position, belong to the same object, have a normal within `1e-3` of the
//!   patch's own and a centroid within `1e-4 ×` the scene scale of its plane. The patch itself
//!   always counts, so an isolated corner keeps the patch's own B.
//! - Emitters (any nonzero emission) are shaded flat and are left out of every average.
//! - At a hit point the patch's corner values are blended with **mean-value coordinates**
//!   (Floater 2003), which equal barycentric coordinates on triangles, reproduce linear
//!   functions on any convex polygon and are smooth inside it. A point on an edge gets the
//!   edge's linear interpolation; if the weights break down numerically the patch's flat
//!   value is used.
//!
//! Every value is radiance: B / π. Layers shorter than the patch list read as black for the
//! patches they do not cover.

use std::collections::HashMap;
use std::f64::consts::PI;

use glam::{DVec3, Vec3};

use crate::scene::{Patch, Scene};

/// Relative tolerances of the smooth-shading weld (see the module docs).
const WELD_REL: f32 = 1e-5;
const PLANE_REL: f32 = 1e-4;
const NORMAL_TOL: f32 = 1e-3;

/// Radiance of every layer at any point of any patch.
pub(crate) struct Shader {
    /// `flat[layer][patch]`: B / π.
    flat: Vec<Vec<[f64; 3]>>,
    smooth: Option<Corners>,
}

/// Per-corner radiance tables for smooth shading.
struct Corners {
    /// Corner values of patch `p` are `values[layer][start[p]..start[p + 1]]`.
    start: Vec<usize>,
    values: Vec<Vec<[f64; 3]>>,
    /// False for patches shaded flat (emitters).
    interpolate: Vec<bool>,
}

/// Scratch space reused across the hits of one row.
#[derive(Default)]
pub(crate) struct Scratch {
    weights: Vec<f64>,
    tan_half: Vec<f64>,
    offsets: Vec<DVec3>,
}

impl Shader {
    /// Precomputes the flat values and, if `smooth`, the per-corner tables.
    pub fn new(scene: &Scene, layers: &[(&str, &[[f64; 3]])], smooth: bool) -> Shader {
        let n = scene.patches.len();
        let flat: Vec<Vec<[f64; 3]>> = layers
            .iter()
            .map(|(_, b)| (0..n).map(|p| radiance(b, p)).collect())
            .collect();
        let smooth = smooth.then(|| Corners::new(scene, layers));
        Shader { flat, smooth }
    }

    pub fn layer_count(&self) -> usize {
        self.flat.len()
    }

    /// Adds every layer's radiance at `point` on patch number `p` to `acc[layer]`.
    pub fn add(&self, p: usize, patch: &Patch, point: Vec3, s: &mut Scratch, acc: &mut [[f64; 3]]) {
        if let Some(c) = &self.smooth {
            if c.interpolate[p] && mean_value_weights(patch, point, s) {
                let range = c.start[p]..c.start[p + 1];
                for (a, values) in acc.iter_mut().zip(&c.values) {
                    for (w, v) in s.weights.iter().zip(&values[range.clone()]) {
                        for ch in 0..3 {
                            a[ch] += w * v[ch];
                        }
                    }
                }
                return;
            }
        }
        for (a, values) in acc.iter_mut().zip(&self.flat) {
            for ch in 0..3 {
                a[ch] += values[p][ch];
            }
        }
    }
}

/// Radiance `B/π` at every corner of every patch (`out[patch][corner]`), as the renderer
/// shades it: the smooth-shading corner averages if `smooth`, else each patch's own value.
pub fn corner_radiance(scene: &Scene, b: &[[f64; 3]], smooth: bool) -> Vec<Vec<[f64; 3]>> {
    let corners = smooth.then(|| Corners::new(scene, &[("rgb", b)]));
    scene
        .patches
        .iter()
        .enumerate()
        .map(|(p, patch)| match &corners {
            Some(c) if c.interpolate[p] => c.values[0][c.start[p]..c.start[p + 1]].to_vec(),
            _ => vec![radiance(b, p); patch.vertices.len()],
        })
        .collect()
}

/// `B[p] / π`, black if the layer does not cover patch `p`.
fn radiance(b: &[[f64; 3]], p: usize) -> [f64; 3] {
    debug_assert!(p < b.len(), "layer shorter than the patch list");
    b.get(p).map_or([0.0; 3], |v| v.map(|x| x / PI))
}

impl Corners {
    fn new(scene: &Scene, layers: &[(&str, &[[f64; 3]])]) -> Corners {
        let weld = Weld::new(scene);
        let mut start = Vec::with_capacity(scene.patches.len() + 1);
        let mut values: Vec<Vec<[f64; 3]>> = vec![Vec::new(); layers.len()];
        let mut shared = Vec::new();
        for (index, patch) in scene.patches.iter().enumerate() {
            start.push(values.first().map_or(0, Vec::len));
            for &v in &patch.vertices {
                weld.coplanar_sharing(scene, index as u32, v, &mut shared);
                for (out, (_, b)) in values.iter_mut().zip(layers) {
                    out.push(area_average(scene, &shared, b));
                }
            }
        }
        start.push(values.first().map_or(0, Vec::len));
        let interpolate = scene.patches.iter().map(|p| !p.is_emitter()).collect();
        Corners {
            start,
            values,
            interpolate,
        }
    }
}

/// Area-weighted average radiance of the patches at indices `ids` (assumed non-empty).
fn area_average(scene: &Scene, ids: &[u32], b: &[[f64; 3]]) -> [f64; 3] {
    let mut sum = [0.0; 3];
    let mut area = 0.0;
    for &id in ids {
        let p = &scene.patches[id as usize];
        let v = radiance(b, id as usize);
        for ch in 0..3 {
            sum[ch] += p.area * v[ch];
        }
        area += p.area;
    }
    if area > 0.0 {
        sum.map(|s| s / area)
    } else {
        sum
    }
}

/// A grid of non-emitter patch corners for finding patches that share a vertex.
struct Weld {
    cell: f32,
    plane_tol: f32,
    grid: HashMap<[i64; 3], Vec<u32>>,
}

impl Weld {
    fn new(scene: &Scene) -> Weld {
        let scale = scene.scale().max(f32::MIN_POSITIVE);
        let cell = (WELD_REL * scale).max(f32::MIN_POSITIVE);
        let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        for (index, p) in scene.patches.iter().enumerate() {
            if p.is_emitter() {
                continue;
            }
            for &v in &p.vertices {
                grid.entry(cell_of(v, cell)).or_default().push(index as u32);
            }
        }
        Weld {
            cell,
            plane_tol: PLANE_REL * scale,
            grid,
        }
    }

    /// Fills `out` with the indices (sorted, unique) of the patches coplanar with patch
    /// `index`, of the same object, with a corner within the weld tolerance of `v`; always
    /// includes `index` itself.
    fn coplanar_sharing(&self, scene: &Scene, index: u32, v: Vec3, out: &mut Vec<u32>) {
        let patch = &scene.patches[index as usize];
        out.clear();
        out.push(index);
        if patch.is_emitter() {
            return;
        }
        let [cx, cy, cz] = cell_of(v, self.cell);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(ids) = self.grid.get(&[cx + dx, cy + dy, cz + dz]) else {
                        continue;
                    };
                    for &id in ids {
                        let q = &scene.patches[id as usize];
                        if self.joins(patch, q, v) {
                            out.push(id);
                        }
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }

    fn joins(&self, p: &Patch, q: &Patch, v: Vec3) -> bool {
        q.object == p.object
            && (q.normal - p.normal).length() <= NORMAL_TOL
            && p.plane_distance(q.centroid).abs() <= self.plane_tol
            && q.vertices.iter().any(|w| w.distance(v) <= self.cell)
    }
}

fn cell_of(v: Vec3, cell: f32) -> [i64; 3] {
    (v / cell).floor().to_array().map(|x| x as i64)
}

/// Mean-value coordinates of `x` in `patch`, written to `scratch.weights` (summing to 1).
/// Returns false if they cannot be computed (the caller falls back to flat shading).
pub(crate) fn mean_value_weights(patch: &Patch, x: Vec3, scratch: &mut Scratch) -> bool {
    if !x.is_finite() {
        return false;
    }
    let verts = &patch.vertices;
    let m = verts.len();
    let n = patch.normal.as_dvec3();
    let x = x.as_dvec3();
    let s = &mut scratch.offsets;
    s.clear();
    s.extend(verts.iter().map(|v| v.as_dvec3() - x));
    let w = &mut scratch.weights;
    w.clear();
    w.resize(m, 0.0);
    let tiny = 1e-7 * f64::from(patch.longest_edge());
    if let Some(k) = s.iter().position(|si| si.length() <= tiny) {
        w[k] = 1.0;
        return true;
    }
    // tan(α_i / 2) for the angle α_i that edge (i, i+1) subtends at x.
    let tan_half = &mut scratch.tan_half;
    tan_half.clear();
    tan_half.resize(m, 0.0);
    for i in 0..m {
        let (a, b) = (s[i], s[(i + 1) % m]);
        let (ra, rb) = (a.length(), b.length());
        let denom = ra * rb + a.dot(b);
        if denom <= 1e-6 * ra * rb {
            // x lies on edge i (α ≈ π): linear interpolation along it.
            w[i] = rb / (ra + rb);
            w[(i + 1) % m] = ra / (ra + rb);
            return w[i].is_finite() && w[(i + 1) % m].is_finite();
        }
        tan_half[i] = a.cross(b).dot(n) / denom;
    }
    let mut sum = 0.0;
    for i in 0..m {
        w[i] = (tan_half[(i + m - 1) % m] + tan_half[i]) / s[i].length();
        sum += w[i];
    }
    if !sum.is_finite() || sum <= 0.0 {
        return false;
    }
    w.iter_mut().for_each(|wi| *wi /= sum);
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn patch(vertices: Vec<Vec3>) -> Patch {
        Patch::new(0, 0, 0, vertices, [0.5; 3], [0.0; 3]).expect("valid test patch")
    }

    #[test]
    fn triangle_weights_are_barycentric() {
        let p = patch(vec![Vec3::ZERO, Vec3::X, Vec3::Y]);
        let mut s = Scratch::default();
        assert!(mean_value_weights(&p, Vec3::new(0.2, 0.3, 0.0), &mut s));
        for (w, want) in s.weights.iter().zip([0.5, 0.2, 0.3]) {
            assert!((w - want).abs() < 1e-6, "{:?}", s.weights);
        }
    }

    #[test]
    fn polygon_weights_reproduce_linear_functions() {
        let v = vec![
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.5, 1.0, 0.0),
            Vec3::new(1.0, 2.0, 0.0),
            Vec3::new(-0.5, 1.0, 0.0),
        ];
        let p = patch(v.clone());
        let mut s = Scratch::default();
        for x in [Vec3::new(1.0, 1.0, 0.0), Vec3::new(1.0, 0.0, 0.0)] {
            assert!(mean_value_weights(&p, x, &mut s));
            let back: Vec3 = s.weights.iter().zip(&v).map(|(w, q)| *q * *w as f32).sum();
            assert!(back.distance(x) < 1e-5, "{back} vs {x}");
        }
    }
}
