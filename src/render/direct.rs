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
//!
//! A point facing more than [`MAX_EMITTERS_PER_POINT`] emitters gets that many of them,
//! drawn by a cheap stand-in for their unoccluded contribution `L_e F_{x→e}` through a tree
//! over the emitters (`super::emitters`), so that the cost per point does not grow with an
//! emitter's face count.

use glam::Vec3;

use super::emitters::{EmitterTree, Face};
use crate::geometry::point_to_patch;
use crate::raytrace::Tracer;
use crate::sampling::{sobol2, stream_seed, MAX_STREAM_SAMPLES};
use crate::scene::Scene;

/// Above this many emitters facing a shading point, the gather draws this many of them by
/// their unoccluded contribution instead of tracing every one ([`DirectLight::at`]): a lamp
/// or a sky made of hundreds of faces (the generated hall's seven lamps are 448 faces, the
/// city's sky 2,401) would otherwise cost `rays` shadow rays per face at every point.
pub const MAX_EMITTERS_PER_POINT: usize = 8;

/// The stream key of the draw among emitters (far above any emitter index).
const DRAW_KEY: u64 = 1 << 40;

/// Stratified draws in each of the two replicates of a draw among emitters (together
/// [`MAX_EMITTERS_PER_POINT`]).
const REPLICATE: u32 = MAX_EMITTERS_PER_POINT as u32 / 2;

/// Fewest and most shadow rays per emitter and camera sample.
pub const MIN_GATHER_RAYS: u32 = 2;
pub const MAX_GATHER_RAYS: u32 = 1024;

/// The emitters of a scene, ready to light any point.
pub(crate) struct DirectLight {
    faces: Vec<Face>,
    tree: EmitterTree,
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
        let faces: Vec<Face> = scene
            .patches
            .iter()
            .filter(|p| p.is_emitter() && p.area > 0.0)
            .map(Face::new)
            .collect();
        let tree = EmitterTree::new(&faces);
        DirectLight {
            faces,
            tree,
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
        let (xd, nd) = (x.as_dvec3(), n.as_dvec3());
        let own = match &self.owner {
            Some(o) => o.get(patch as usize).copied().unwrap_or(u32::MAX),
            None => patch,
        };
        // Every emitter that may light x, if there are few.
        let facing = self
            .tree
            .facing(&self.faces, xd, nd, own, MAX_EMITTERS_PER_POINT);
        let visible = |k: usize, key: u64| {
            let seed = stream_seed(self.seed, pixel, u64::from(sample), key);
            self.visible_fraction(scene, tracer, &self.faces[k], x, n, seed)
        };
        // `L_e F_{x→e}`, the emitter's unoccluded contribution.
        let contribution = |k: usize| {
            let face = &self.faces[k];
            let f = point_to_patch(xd, nd, &face.corners, face.normal);
            (f > 0.0 && f.is_finite()).then(|| face.radiance.map(|l| l * f))
        };
        let mut out = Irradiance::default();
        if let Some(facing) = facing {
            for &k in &facing {
                let Some(w) = contribution(k) else {
                    continue;
                };
                let (v, var) = visible(k, k as u64);
                for (ch, wc) in w.iter().enumerate() {
                    out.value[ch] += wc * v;
                    out.variance[ch] += wc * wc * var;
                }
            }
            return out;
        }
        self.drawn(
            |u| self.tree.draw(&self.faces, xd, nd, own, u),
            (pixel, sample),
            |k, key| contribution(k).map(|w| (w, visible(k, key).0)),
        )
    }

    /// [`DirectLight::at`] among more than [`MAX_EMITTERS_PER_POINT`] emitters: that many
    /// are drawn (`pick(u)` gives the face drawn from `u ∈ [0, 1)` and its probability
    /// `p_e`), each estimated as `L_e F_{x→e} v(x, e) / p_e` (`light(k, key)` gives
    /// `L_e F_{x→e}` and `v`), and the estimates averaged. Unbiased (up to the visible
    /// fraction's own ratio bias): every emitter that may light the point can be drawn.
    ///
    /// The draws are two independently scrambled replicates of [`REPLICATE`] stratified
    /// points each, so that their two means `a`, `b` give an unbiased variance of the
    /// estimate, `(a − b)² / 4`, without taking the strata's gain for noise or their
    /// trend for spread.
    fn drawn(
        &self,
        pick: impl Fn(f64) -> Option<(usize, f64)>,
        (pixel, sample): (u64, u32),
        light: impl Fn(usize, u64) -> Option<([f64; 3], f64)>,
    ) -> Irradiance {
        let mut means = [[0.0f64; 3]; 2];
        for (r, mean) in means.iter_mut().enumerate() {
            let seed = stream_seed(self.seed, pixel, u64::from(sample), DRAW_KEY - 1 - r as u64);
            for i in 0..REPLICATE {
                let j = r as u64 * u64::from(REPLICATE) + u64::from(i);
                let u = sobol2(i, 0, seed)[0];
                let e = pick(f64::from(u))
                    .filter(|(_, p)| *p > 0.0)
                    .and_then(|(k, p)| {
                        let key = DRAW_KEY + 1 + j * self.faces.len() as u64 + k as u64;
                        light(k, key).map(|(w, v)| w.map(|c| c * v / p))
                    })
                    .unwrap_or([0.0; 3]);
                for c in 0..3 {
                    mean[c] += e[c] / f64::from(REPLICATE);
                }
            }
        }
        let [a, b] = means;
        Irradiance {
            value: [0, 1, 2].map(|c| 0.5 * (a[c] + b[c])),
            variance: [0, 1, 2].map(|c| 0.25 * (a[c] - b[c]) * (a[c] - b[c])),
        }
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
            seen.push(!tracer.blocked(scene, x, n, y, ne));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Patch;
    use glam::DVec3;

    /// `[x0, x1] × [z0, z1]` at height `y`, facing down if `down`.
    fn square(id: u32, x: [f32; 2], z: [f32; 2], y: f32, down: bool, le: f32) -> Patch {
        let mut v = vec![
            Vec3::new(x[0], y, z[0]),
            Vec3::new(x[0], y, z[1]),
            Vec3::new(x[1], y, z[1]),
            Vec3::new(x[1], y, z[0]),
        ];
        if down {
            v.reverse();
        }
        Patch::new(id, 0, id, v, [0.5; 3], [le; 3]).expect("square")
    }

    /// A floor, an 8 × 8 lamp of 64 faces (`[-1, 1]²` at height 1, facing down) and, if
    /// `blocker`, a plate at height ½ over `x < 0.15` that hides the lamp's `x < 0.3` from the
    /// origin (across a column of faces, so that some faces are partly hidden).
    fn scene(blocker: bool) -> Scene {
        let mut patches = vec![square(0, [-4.0, 4.0], [-4.0, 4.0], 0.0, false, 0.0)];
        for i in 0..8 {
            for j in 0..8 {
                let (x, z) = (-1.0 + 0.25 * i as f32, -1.0 + 0.25 * j as f32);
                let id = patches.len() as u32;
                patches.push(square(id, [x, x + 0.25], [z, z + 0.25], 1.0, true, 2.0));
            }
        }
        if blocker {
            let id = patches.len() as u32;
            patches.push(square(id, [-3.0, 0.15], [-3.0, 3.0], 0.5, true, 0.0));
        }
        Scene::from_patches("lamp", vec!["o".into()], patches)
    }

    /// `L F` of the whole lamp, or of its part `x > 0.3`, at the origin: one polygon each.
    fn exact(half: bool) -> f64 {
        let x0 = if half { 0.3 } else { -1.0 };
        let corners = [
            DVec3::new(1.0, 1.0, -1.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(x0, 1.0, 1.0),
            DVec3::new(x0, 1.0, -1.0),
        ];
        2.0 * point_to_patch(DVec3::ZERO, DVec3::Y, &corners, -DVec3::Y)
    }

    /// Over 256 pixels' draws at the origin: the mean against `exact` within 4 bars of the
    /// draws' own spread, and the reported variance against that spread. The reported
    /// variance is unbiased, the mean of 256 one-degree-of-freedom estimates (relative
    /// spread √2/16 ≈ 9 %), against a 256-sample variance (≈ 9 % too): their ratio is
    /// within 0.7–1.4 at about 2.5σ.
    fn check_draws(blocker: bool, exact: f64) {
        let scene = scene(blocker);
        let tracer = Tracer::new(&scene).expect("embree");
        let light = DirectLight::new(&scene, 4, 3);
        let n = 256;
        let runs: Vec<Irradiance> = (0..n)
            .map(|pixel| light.at(&scene, &tracer, 0, Vec3::ZERO, Vec3::Y, pixel, 0))
            .collect();
        let values: Vec<f64> = runs.iter().map(|h| h.value[0]).collect();
        let mean = values.iter().sum::<f64>() / n as f64;
        let spread = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let reported = runs.iter().map(|h| h.variance[0]).sum::<f64>() / n as f64;
        let bar = (spread / n as f64).sqrt();
        eprintln!("mean {mean}, exact {exact}, bar {bar}, seen {spread:e}, reported {reported:e}");
        assert!(spread > 0.0, "the draw is random");
        assert!(
            (mean - exact).abs() < 4.0 * bar,
            "{mean} vs {exact} ± {bar}"
        );
        let ratio = reported / spread;
        assert!(
            (0.7..1.4).contains(&ratio),
            "reported {reported}, seen {spread}"
        );
    }

    #[test]
    fn a_many_faced_lamp_in_full_view_is_drawn_without_bias() {
        check_draws(false, exact(false));
    }

    #[test]
    fn a_partly_hidden_many_faced_lamp_is_drawn_without_bias() {
        check_draws(true, exact(true));
    }
}
