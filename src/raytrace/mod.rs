//! Ray tracing: the scene's patches in Embree, and the visibility questions asked of it.
//!
//! [`Tracer`] owns one committed Embree scene (every patch fan-triangulated, one-sided faces
//! still block light from behind) and answers the two questions the rest of the engine asks:
//! "do these two surface points see each other?" ([`Tracer::occluded`], an any-hit occlusion
//! ray) and "which patch does this camera ray hit first?" ([`Tracer::first_hit`]). No other
//! module builds raw Embree rays. Before any ray, `shaft::Shafts` answers "can anything lie
//! between these two patches?" from a bounding-volume hierarchy (`bvh`) over the patches.
//!
//! May use: `scene`.

mod batch;
pub(crate) mod bvh;
mod first_hit;
pub(crate) mod shaft;
// The one module allowed `unsafe`: the Embree bindings and their safe wrapper.
#[allow(unsafe_code)]
pub(crate) mod embree;

use glam::Vec3;

pub use batch::VisibilityBatch;
pub use embree::{
    EmbreeError, Hit, Packet16, Packet4, Packet8, RayPacket, RayScene, Segment, PACKET_WIDTH,
};

use crate::scene::Scene;
use first_hit::Surfaces;

/// The scene's patches as one Embree scene, with a map from triangle to patch.
pub struct Tracer {
    rays: RayScene,
    /// `triangle_patch[t]` is the patch that Embree triangle `t` belongs to.
    triangle_patch: Vec<u32>,
    /// Relative part of the self-intersection offset (see [`Tracer::offset`]).
    rel_eps: f32,
    /// Absolute floor of the offset: a small fraction of the scene's size.
    abs_eps: f32,
    /// The patches in f64, built on the first [`Tracer::first_hit`] (form factor passes never
    /// ask for it).
    surfaces: std::sync::OnceLock<Surfaces>,
    /// The scene's size, for [`Surfaces::tolerance`].
    scale: f64,
}

/// A camera ray's first hit.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub patch: u32,
    pub t: f32,
    pub point: Vec3,
}

impl Tracer {
    /// Builds and commits the Embree scene for `scene`'s patches.
    pub fn new(scene: &Scene) -> Result<Tracer, EmbreeError> {
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        let mut triangle_patch = Vec::new();
        for p in &scene.patches {
            let base = vertices.len() as u32;
            vertices.extend_from_slice(&p.vertices);
            for k in 1..p.vertices.len() as u32 - 1 {
                triangles.push([base, base + k, base + k + 1]);
                triangle_patch.push(p.id);
            }
        }
        let rays = RayScene::new(&vertices, &triangles)?;
        let scale = scene.scale().max(f32::MIN_POSITIVE);
        Ok(Tracer {
            rays,
            triangle_patch,
            rel_eps: 256.0 * f32::EPSILON,
            abs_eps: 1e-6 * scale,
            surfaces: std::sync::OnceLock::new(),
            scale: f64::from(scale),
        })
    }

    /// The underlying Embree scene (for benchmarks of raw throughput).
    pub fn ray_scene(&self) -> &RayScene {
        &self.rays
    }

    /// Patch owning Embree triangle `t`.
    pub fn patch_of_triangle(&self, t: u32) -> u32 {
        self.triangle_patch[t as usize]
    }

    /// Self-intersection offset at `p`: a multiple of f32's rounding error at `p`'s magnitude,
    /// floored at a millionth of the scene size. It scales with the scene, so form factors do
    /// not change when the scene is scaled.
    #[inline]
    pub fn offset(&self, p: Vec3) -> f32 {
        (self.rel_eps * p.abs().max_element()).max(self.abs_eps)
    }

    /// The occlusion segment from `x` (normal `nx`) to `y` (normal `ny`), both ends pushed off
    /// their surfaces along the normals so neither patch shadows itself or its neighbour.
    ///
    /// Each push is at most a quarter of the other end's height above the surface, so that
    /// for surfaces closer than the offset (plates a millionth of their size apart) the
    /// segment still runs between them instead of crossing both.
    #[inline]
    pub fn segment(&self, x: Vec3, nx: Vec3, y: Vec3, ny: Vec3) -> Segment {
        let d = y - x;
        let hx = 0.25 * d.dot(nx).abs();
        let hy = 0.25 * d.dot(ny).abs();
        let o = x + nx * self.offset(x).min(hx);
        let t = y + ny * self.offset(y).min(hy);
        Segment {
            origin: o,
            dir: t - o,
            tnear: 0.0,
            tfar: 1.0,
        }
    }

    /// True if something blocks the segment between surface points `x` and `y` (any-hit).
    #[inline]
    pub fn occluded(&self, x: Vec3, nx: Vec3, y: Vec3, ny: Vec3) -> bool {
        let s = self.segment(x, nx, y, ny);
        self.rays.occluded(s.origin, s.dir, s.tnear, s.tfar)
    }

    /// The first patch hit by the ray `origin + t·dir`, `t > 0` (front or back face).
    /// `scene` must be the scene the tracer was built from.
    ///
    /// The answer does not depend on which of Embree's kernels the CPU runs: Embree's hit is
    /// a candidate, and the patch, `t` and point are resolved in f64 among every patch the ray
    /// meets within rounding of it, the lowest id winning (`first_hit`).
    pub fn first_hit(&self, scene: &Scene, origin: Vec3, dir: Vec3) -> Option<SurfaceHit> {
        let hit = self.rays.intersect(origin, dir, 0.0, f32::INFINITY)?;
        let candidate = self.patch_of_triangle(hit.triangle);
        let surfaces = self.surfaces.get_or_init(|| Surfaces::new(scene));
        // One traversal stack per thread: first_hit runs per camera ray and per path vertex.
        thread_local! {
            static STACK: std::cell::RefCell<Vec<usize>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        let resolved = STACK
            .with_borrow_mut(|stack| surfaces.resolve(candidate, origin, dir, self.scale, stack));
        Some(match resolved {
            Some(r) => SurfaceHit {
                patch: r.patch,
                t: r.t as f32,
                point: r.point.as_vec3(),
            },
            None => SurfaceHit {
                patch: candidate,
                t: hit.t,
                point: origin + dir * hit.t,
            },
        })
    }
}
