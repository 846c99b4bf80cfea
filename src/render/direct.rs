//! The final gather's direct light: each emitter's irradiance at a shading point, from the
//! exact point-to-polygon form factor and a visible fraction measured by shadow rays.
//!
//! For a point `x` with normal `n` and an emitter `e` (radiance `L_e`) whose front faces `x`,
//! `H_e(x) = π L_e · F_{x→e} · v(x, e)`:
//! - `F_{x→e}` is Lambert's closed form ([`crate::geometry::lambert::point_to_patch`]), exact
//!   without occlusion;
//! - `v` is the kernel-weighted visible fraction `Σ g_k V_k / Σ g_k` over `rays` stratified
//!   points `y_k` uniform on `e` (Owen-scrambled Sobol points keyed by seed, pixel, camera
//!   sample and emitter), with `g = cos θ_x cos θ_e / (π r²)` and `V` an occlusion ray.
//!
//! This is a ratio estimator: exact where the emitter is wholly visible (`v = 1`) or wholly
//! hidden (`v = 0`), consistent in the penumbra with a bias of order `1/rays` there. Its
//! sampling variance is the delta-method one, `Σ g_k² (V_k − v)² / (rays (rays − 1) ḡ²)`
//! (zero outside the penumbra).

use glam::{DVec3, Vec3};

use crate::geometry::point_to_patch;
use crate::raytrace::Tracer;
use crate::sampling::{sobol2, stream_seed, PolygonSampler, MAX_STREAM_SAMPLES};
use crate::scene::Scene;

/// Fewest and most shadow rays per emitter and camera sample.
pub const MIN_GATHER_RAYS: u32 = 2;
pub const MAX_GATHER_RAYS: u32 = 1024;

/// One emitting face.
struct Face {
    id: u32,
    /// Emitted radiance `L_e` per channel.
    radiance: [f64; 3],
    corners: Vec<DVec3>,
    normal: DVec3,
    sampler: PolygonSampler,
}

/// The emitters of a scene, ready to light any point.
pub(crate) struct DirectLight {
    faces: Vec<Face>,
    rays: u32,
    seed: u64,
    /// When the lights are the faces of another scene than the one rendered (the input
    /// faces of a hierarchy whose leaves are rendered): per rendered patch, the light id of
    /// the face it is part of, so that no face lights itself.
    owner: Option<Vec<u32>>,
}

/// Irradiance at one point and the variance of its estimate, per channel.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Irradiance {
    /// `Σ_e L_e F_{x→e} v(x, e)`: the irradiance divided by π.
    pub value: [f64; 3],
    /// The sampling variance of `value`.
    pub variance: [f64; 3],
}

impl DirectLight {
    /// The emitting patches of `scene` (nonzero emission and area), sampled with `rays`
    /// shadow rays each (clamped to `MIN_GATHER_RAYS..=MAX_GATHER_RAYS`).
    pub fn new(scene: &Scene, rays: u32, seed: u64) -> DirectLight {
        let faces = scene
            .patches
            .iter()
            .filter(|p| p.is_emitter() && p.area > 0.0)
            .map(|p| Face {
                id: p.id,
                radiance: p.emission.map(f64::from),
                corners: p.vertices.iter().map(|v| v.as_dvec3()).collect(),
                normal: p.normal.as_dvec3(),
                sampler: PolygonSampler::new(&p.vertices),
            })
            .collect();
        DirectLight {
            faces,
            rays: rays
                .clamp(MIN_GATHER_RAYS, MAX_GATHER_RAYS)
                .min(MAX_STREAM_SAMPLES),
            seed,
            owner: None,
        }
    }

    /// The emitters of `lights` lighting another scene whose patch `k` is part of face
    /// `owner[k]` of `lights`.
    pub fn lighting(lights: &Scene, owner: Vec<u32>, rays: u32, seed: u64) -> DirectLight {
        DirectLight {
            owner: Some(owner),
            ..DirectLight::new(lights, rays, seed)
        }
    }

    /// The direct light at `x` (normal `n`) on patch `patch`, for camera sample `sample` of
    /// pixel `pixel` (the keys of its random streams); `tracer` traces `scene`, the scene `x`
    /// lies in.
    #[allow(clippy::too_many_arguments)]
    pub fn at(
        &self,
        scene: &Scene,
        tracer: &Tracer,
        patch: u32,
        x: Vec3,
        n: Vec3,
        pixel: u64,
        sample: u32,
    ) -> Irradiance {
        let mut out = Irradiance::default();
        let (xd, nd) = (x.as_dvec3(), n.as_dvec3());
        let own = match &self.owner {
            Some(o) => o.get(patch as usize).copied().unwrap_or(u32::MAX),
            None => patch,
        };
        for (k, face) in self.faces.iter().enumerate() {
            if face.id == own {
                continue;
            }
            let f = point_to_patch(xd, nd, &face.corners, face.normal);
            if f <= 0.0 || !f.is_finite() {
                continue;
            }
            let seed = stream_seed(self.seed, pixel, u64::from(sample), k as u64);
            let (v, var) = self.visible_fraction(scene, tracer, face, x, n, seed);
            for ch in 0..3 {
                let scale = face.radiance[ch] * f;
                out.value[ch] += scale * v;
                out.variance[ch] += scale * scale * var;
            }
        }
        out
    }

    /// The kernel-weighted visible fraction of `face` from `x` and its variance.
    fn visible_fraction(
        &self,
        scene: &Scene,
        tracer: &Tracer,
        face: &Face,
        x: Vec3,
        n: Vec3,
        seed: u32,
    ) -> (f64, f64) {
        let ne = face.normal.as_vec3();
        let mut g = Vec::with_capacity(self.rays as usize);
        let mut seen = Vec::with_capacity(self.rays as usize);
        for k in 0..self.rays {
            let y = face.sampler.sample(sobol2(k, 0, seed));
            let d = (y - x).as_dvec3();
            let r2 = d.length_squared();
            let cos_x = n.as_dvec3().dot(d);
            let cos_e = -face.normal.dot(d);
            if r2 <= 0.0 || cos_x <= 0.0 || cos_e <= 0.0 {
                continue;
            }
            g.push(cos_x * cos_e / (r2 * r2));
            let bl = tracer.blocked(scene, x, n, y, ne);
            if (x.x - 283.8271).abs() < 1e-3 && (x.z - 98.318).abs() < 1e-3 {
                eprintln!("DBG3 x {:?} y {:?} blocked {bl}", x, y);
            }
            seen.push(!bl);
        }
        let total: f64 = g.iter().sum();
        if g.is_empty() || total <= 0.0 || !total.is_finite() {
            // No sample point faces x (x is at the rim of the emitter's hemisphere, where
            // F is vanishing too): take it as visible.
            return (1.0, 0.0);
        }
        let visible: f64 = g
            .iter()
            .zip(&seen)
            .filter(|(_, s)| **s)
            .map(|(w, _)| w)
            .sum();
        let v = visible / total;
        let m = self.rays as f64;
        let mean = total / m;
        let spread: f64 = g
            .iter()
            .zip(&seen)
            .map(|(w, s)| {
                let dv = f64::from(u8::from(*s)) - v;
                (w * dv) * (w * dv)
            })
            .sum();
        (v, spread / (m * (m - 1.0) * mean * mean))
    }
}
