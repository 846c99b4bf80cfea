//! A patch: the unit of the radiosity system, a planar convex polygon with one material.

use glam::{DVec3, Vec3};

/// A planar convex polygon (counter-clockwise seen from its front) with its material.
#[derive(Clone, Debug, PartialEq)]
pub struct Patch {
    /// Index of the patch in [`crate::scene::Scene::patches`].
    pub id: u32,
    /// Index into [`crate::scene::Scene::objects`].
    pub object: u32,
    /// Index of the source face within its object (0-based, in file order).
    pub face: u32,
    /// Corners, counter-clockwise seen from the front (3 or more, coplanar, convex).
    pub vertices: Vec<Vec3>,
    /// Area in scene units squared (computed in f64 from the f32 corners).
    pub area: f64,
    pub centroid: Vec3,
    /// Unit normal on the front side (right-hand rule on `vertices`).
    pub normal: Vec3,
    /// Diffuse reflectance ρ per RGB channel, each in [0, 1].
    pub reflectance: [f32; 3],
    /// Emitted radiance L_e per RGB channel (W·m⁻²·sr⁻¹); exitance is `π L_e`.
    pub emission: [f32; 3],
}

impl Patch {
    /// Builds a patch from its corners, computing area, centroid and normal.
    ///
    /// Returns `None` for a degenerate polygon (zero area or non-finite geometry).
    pub fn new(
        id: u32,
        object: u32,
        face: u32,
        vertices: Vec<Vec3>,
        reflectance: [f32; 3],
        emission: [f32; 3],
    ) -> Option<Patch> {
        let (area, normal, centroid) = polygon_frame(&vertices)?;
        Some(Patch {
            id,
            object,
            face,
            vertices,
            area,
            centroid,
            normal,
            reflectance,
            emission,
        })
    }

    /// True if the patch emits in any channel.
    pub fn is_emitter(&self) -> bool {
        self.emission.iter().any(|&e| e > 0.0)
    }

    /// True if the patch reflects nothing in every channel.
    pub fn is_black(&self) -> bool {
        self.reflectance.iter().all(|&r| r == 0.0)
    }

    /// Fan triangles `(v0, v_k, v_{k+1})` covering the patch.
    pub fn triangles(&self) -> impl Iterator<Item = [Vec3; 3]> + '_ {
        let v = &self.vertices;
        (1..v.len() - 1).map(move |k| [v[0], v[k], v[k + 1]])
    }

    /// Signed distance of `p` from the patch's plane (positive in front).
    #[inline]
    pub fn plane_distance(&self, p: Vec3) -> f32 {
        (p - self.centroid).dot(self.normal)
    }

    /// Longest edge length.
    pub fn longest_edge(&self) -> f32 {
        let v = &self.vertices;
        (0..v.len())
            .map(|k| v[k].distance(v[(k + 1) % v.len()]))
            .fold(0.0, f32::max)
    }
}

/// Area (f64), unit normal and area-weighted centroid of a planar polygon, by Newell's method.
pub fn polygon_frame(vertices: &[Vec3]) -> Option<(f64, Vec3, Vec3)> {
    if vertices.len() < 3 || vertices.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let p: Vec<DVec3> = vertices.iter().map(|v| v.as_dvec3()).collect();
    let mut n = DVec3::ZERO;
    let mut c = DVec3::ZERO;
    let mut total = 0.0;
    for k in 1..p.len() - 1 {
        let cross = (p[k] - p[0]).cross(p[k + 1] - p[0]);
        n += cross;
        let w = cross.length();
        c += w * (p[0] + p[k] + p[k + 1]) / 3.0;
        total += w;
    }
    let len = n.length();
    let usable = len > 0.0 && len.is_finite() && total > 0.0;
    if !usable {
        return None;
    }
    Some((0.5 * len, (n / len).as_vec3(), (c / total).as_vec3()))
}
