//! Ray tracing: the scene's patches in Embree, and the visibility questions asked of it.
//!
//! [`Tracer`] owns one committed Embree scene (every patch fan-triangulated, one-sided faces
//! still block light from behind) and answers the two questions the rest of the engine asks:
//! "do these two surface points see each other?" ([`Tracer::occluded`], an any-hit occlusion
//! ray, for form factors) and "which patch does this ray hit first?" ([`Tracer::first_hit`]).
//! The image's and the gather's shadow rays ask [`Tracer::blocked`], which like `first_hit`
//! gives the same answer whichever of Embree's kernels the CPU runs (`grown`, `first_hit`).
//! No other module builds raw Embree rays. Before any ray, `shaft::Shafts` answers "can anything lie
//! between these two patches?" from a bounding-volume hierarchy (`bvh`) over the patches.
//!
//! May use: `scene`.

mod batch;
pub(crate) mod bvh;
mod first_hit;
mod grown;
pub(crate) mod shaft;
// The one module allowed `unsafe`: the Embree bindings and their safe wrapper.
#[allow(unsafe_code)]
pub(crate) mod embree;

#[cfg(test)]
use glam::DVec3;
use glam::Vec3;

pub use batch::VisibilityBatch;
pub use embree::{
    EmbreeError, Hit, Packet16, Packet4, Packet8, RayPacket, RayScene, Segment, PACKET_WIDTH,
};

use crate::scene::Scene;
use first_hit::{Resolution, Surfaces};

/// The scene's patches as one Embree scene, with a map from triangle to patch.
pub struct Tracer {
    rays: RayScene,
    /// `triangle_patch[t]` is the patch that Embree triangle `t` belongs to.
    triangle_patch: Vec<u32>,
    /// Relative part of the self-intersection offset (see [`Tracer::offset`]).
    rel_eps: f32,
    /// Absolute floor of the offset: a small fraction of the scene's size.
    abs_eps: f32,
    /// The patches in f64, built on the first [`Tracer::first_hit`] or [`Tracer::blocked`]
    /// (form factor passes never ask for them).
    surfaces: std::sync::OnceLock<Surfaces>,
    /// The patches' triangles grown by a margin (`grown`), built with `surfaces`; `None` if
    /// Embree could not build them, when `rays` answers instead.
    grown: std::sync::OnceLock<Option<RayScene>>,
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
            grown: std::sync::OnceLock::new(),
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

    /// True if something blocks the segment between surface points `x` and `y`, answered
    /// the same way by every Embree kernel (unlike [`Tracer::occluded`]). `scene` must be the
    /// scene the tracer was built from.
    ///
    /// The segment is blocked if a patch crosses it inside its polygon (up to the f64
    /// tolerance of `first_hit`) and more than `end_margin` from either end. The grown
    /// triangles' any-hit query clears most free segments at once; a blocked one is confirmed
    /// candidate by candidate in f64.
    pub fn blocked(&self, scene: &Scene, x: Vec3, nx: Vec3, y: Vec3, ny: Vec3) -> bool {
        let s = self.segment(x, nx, y, ny);
        let (rays, surfaces) = self.resolving(scene);
        if !rays.occluded(s.origin, s.dir, s.tnear, s.tfar) {
            return false;
        }
        let len = s.dir.as_dvec3().length();
        let range = (
            end_margin(s.origin, self.scale) / len,
            1.0 - end_margin(s.origin + s.dir, self.scale) / len,
        );
        // A segment shorter than its two margins (or a NaN range) crosses nothing.
        if range.0.partial_cmp(&range.1) != Some(std::cmp::Ordering::Less) {
            return false;
        }
        let mut tnear = 0.0f32;
        for _ in 0..MAX_CANDIDATES {
            let Some(hit) = rays.intersect(s.origin, s.dir, tnear, s.tfar) else {
                return false;
            };
            match self.resolve(surfaces, hit.triangle, s.origin, s.dir, range) {
                Resolution::Hit(_) | Resolution::Parallel => return true,
                Resolution::Rejected { past } => tnear = cast_on(hit.t, past),
            }
        }
        true
    }

    /// The first patch hit by the ray `origin + t·dir`, `t > 0` (front or back face).
    /// `scene` must be the scene the tracer was built from.
    ///
    /// The answer does not depend on which of Embree's kernels the CPU runs: Embree's hit on
    /// the grown triangles (`grown`) is a candidate, and the patch, `t` and point are
    /// resolved in f64 among every patch the ray meets within rounding of it, the lowest id
    /// winning (`first_hit`); a candidate in a grown rim is passed and the ray cast on.
    pub fn first_hit(&self, scene: &Scene, origin: Vec3, dir: Vec3) -> Option<SurfaceHit> {
        let (rays, surfaces) = self.resolving(scene);
        let range = (
            end_margin(origin, self.scale) / dir.as_dvec3().length(),
            f64::INFINITY,
        );
        let mut tnear = 0.0f32;
        for _ in 0..MAX_CANDIDATES {
            let hit = rays.intersect(origin, dir, tnear, f32::INFINITY)?;
            match self.resolve(surfaces, hit.triangle, origin, dir, range) {
                Resolution::Hit(r) => {
                    return Some(SurfaceHit {
                        patch: r.patch,
                        t: r.t as f32,
                        point: r.point.as_vec3(),
                    })
                }
                Resolution::Parallel => {
                    return Some(SurfaceHit {
                        patch: self.patch_of_triangle(hit.triangle),
                        t: hit.t,
                        point: origin + dir * hit.t,
                    })
                }
                Resolution::Rejected { past } => tnear = cast_on(hit.t, past),
            }
        }
        None
    }

    /// The grown scene and the f64 patches, built on first use.
    fn resolving(&self, scene: &Scene) -> (&RayScene, &Surfaces) {
        let surfaces = self.surfaces.get_or_init(|| Surfaces::new(scene));
        let grown = self.grown.get_or_init(|| {
            let (vertices, triangles) = grown::grown_triangles(scene, self.scale);
            RayScene::new(&vertices, &triangles).ok()
        });
        (grown.as_ref().unwrap_or(&self.rays), surfaces)
    }

    /// [`Surfaces::resolve`] of Embree triangle `triangle`'s patch, on this thread's stack.
    fn resolve(
        &self,
        surfaces: &Surfaces,
        triangle: u32,
        origin: Vec3,
        dir: Vec3,
        range: (f64, f64),
    ) -> Resolution {
        // One traversal stack per thread: this runs per camera ray and per path vertex.
        thread_local! {
            static STACK: std::cell::RefCell<Vec<usize>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        let candidate = self.patch_of_triangle(triangle);
        STACK.with_borrow_mut(|stack| {
            surfaces.resolve(candidate, origin, dir, self.scale, range, stack)
        })
    }
}

/// At most this many candidates are passed along one ray before it counts as blocked (or,
/// for `first_hit`, as missing everything): far more than any real ray meets in rims.
const MAX_CANDIDATES: usize = 256;

/// How close to a ray's ends a crossing is not counted: [`Surfaces::rim`] at the end, below
/// the kernels' disagreement on `t` there and below the self-intersection offset's floor.
fn end_margin(p: Vec3, scale: f64) -> f64 {
    Surfaces::rim(p.as_dvec3(), scale)
}

/// The `tnear` to cast on from after rejecting a candidate at `t` whose window ends at
/// `past`: past both, by at least one f32 step.
fn cast_on(t: f32, past: f64) -> f32 {
    (past as f32).max(t.next_up())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Patch;

    /// A 16 × 16 grid of unit squares in the plane z = 0, facing +z, as separate patches.
    fn grid() -> Scene {
        let mut patches = Vec::new();
        for i in 0..16u32 {
            for j in 0..16u32 {
                let (x, y) = (i as f32, j as f32);
                let v = vec![
                    Vec3::new(x, y, 0.0),
                    Vec3::new(x + 1.0, y, 0.0),
                    Vec3::new(x + 1.0, y + 1.0, 0.0),
                    Vec3::new(x, y + 1.0, 0.0),
                ];
                let id = patches.len() as u32;
                patches.push(Patch::new(id, 0, id, v, [0.5; 3], [0.0; 3]).expect("square"));
            }
        }
        Scene::from_patches("grid", vec!["o".into()], patches)
    }

    #[test]
    fn rays_through_shared_edges_and_corners_are_never_let_through() {
        let scene = grid();
        let tracer = Tracer::new(&scene).expect("embree");
        let mut rays = 0;
        for i in 1..16 {
            for k in 0..64 {
                // On the edge x = i, at heights that are not grid lines, from oblique origins,
                // and exactly through the corners (i, j).
                let y = if k % 4 == 0 {
                    (k / 4) as f32
                } else {
                    k as f32 / 4.0 + 0.01
                };
                let target = Vec3::new(i as f32, y, 0.0);
                let origin = Vec3::new(3.7 + 0.1 * k as f32, 5.3 - 0.05 * i as f32, 9.0);
                let dir = target - origin;
                let hit = tracer.first_hit(&scene, origin, dir).expect("a hit");
                let p = &scene.patches[hit.patch as usize];
                let lo = p.vertices[0];
                assert!(
                    (lo.x..=lo.x + 1.0).contains(&target.x) && (lo.y..=lo.y + 1.0).contains(&y),
                    "ray to {target} hit patch {} at {lo}",
                    hit.patch
                );
                assert!((hit.t - 1.0).abs() < 1e-5, "t {}", hit.t);
                let (below, across) = (origin + dir * 1.5, dir.cross(Vec3::Y).normalize());
                assert!(tracer.blocked(&scene, origin, across, below, across));
                rays += 1;
            }
        }
        assert_eq!(rays, 15 * 64);
    }

    #[test]
    fn the_open_edge_counts_within_its_rim_and_not_beyond() {
        let scene = grid();
        let tracer = Tracer::new(&scene).expect("embree");
        let rim = Surfaces::rim(DVec3::new(16.0, 8.0, 0.0), tracer.scale);
        let origin = Vec3::new(8.0, 8.0, 5.0);
        for (x, hits) in [(16.0 + 0.5 * rim, true), (16.0 + 2.0 * rim, false)] {
            let target = Vec3::new(x as f32, 8.5, 0.0);
            let dir = target - origin;
            assert_eq!(
                tracer.first_hit(&scene, origin, dir).is_some(),
                hits,
                "x = 16 + {} rims",
                (x - 16.0) / rim
            );
            // Normals across the segment, so that neither end is pushed off along it.
            let (below, across) = (origin + dir * 1.5, dir.cross(Vec3::Y).normalize());
            assert_eq!(tracer.blocked(&scene, origin, across, below, across), hits);
        }
    }
}
