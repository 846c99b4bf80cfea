//! The estimator of the radiance arriving along one camera ray: unidirectional path tracing
//! with next-event estimation, multiple importance sampling and Russian roulette.
//!
//! At each front-facing hit `x` (normal `n`, reflectance ρ) the path
//! - adds the hit's emission `L_e` if it is an emitter seen from the front, weighted by the
//!   power heuristic against the light sampling that could have found it (weight 1 for the
//!   camera ray);
//! - samples a light point `y` on an emitter by power ([`super::emitters`]) and, if `x` and
//!   `y` face each other and see each other, adds `β ρ/π L_e cos θ_x cos θ_y / (r² p_A)`
//!   weighted by the power heuristic against the cosine-weighted BSDF sampling;
//! - continues in a cosine-weighted direction (`β ← β ρ`).
//!
//! A back face ends the path with nothing added: it is black, emits and reflects nothing, but
//! blocks (rays stop there, and occlusion rays are blocked by either side). Both strategies
//! are applied at the same vertices (both or neither when the depth cap is reached), so the
//! MIS weights of a path sum to 1 and the estimator is unbiased. From the third segment on,
//! a path survives with probability `q = min(1, max_c β_c)` and its throughput is divided by
//! `q` (Russian roulette: unbiased).

use glam::{DVec3, Vec3};

use super::emitters::Emitters;
use super::lambertian::cosine_direction;
use super::stream::Stream;
use crate::raytrace::Tracer;
use crate::scene::Scene;

/// Segments before Russian roulette starts (camera ray = segment 1).
const ROULETTE_FROM: u32 = 3;

/// The power heuristic weight of a strategy of density `a` against one of density `b`.
#[inline]
fn power_heuristic(a: f64, b: f64) -> f64 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 {
        a2 / (a2 + b2)
    } else {
        0.0
    }
}

fn rgb(v: [f32; 3]) -> DVec3 {
    DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]))
}

/// Everything one path needs, shared by all threads.
pub(crate) struct Integrator<'a> {
    pub scene: &'a Scene,
    pub tracer: &'a Tracer,
    pub emitters: &'a Emitters,
    /// Most segments of a path (camera to light); `u32::MAX`: unbounded.
    pub max_segments: u32,
}

impl Integrator<'_> {
    /// The radiance arriving at `origin` along unit `dir`; `rays` counts the rays cast.
    pub(crate) fn radiance(
        &self,
        origin: Vec3,
        dir: Vec3,
        rng: &mut Stream,
        rays: &mut u64,
    ) -> DVec3 {
        let mut l = DVec3::ZERO;
        let mut beta = DVec3::ONE;
        let (mut o, mut d) = (origin, dir);
        // The previous vertex and the BSDF density of the direction taken from it.
        let mut from: Option<(Vec3, f64)> = None;
        let mut segments = 1u32;
        loop {
            *rays += 1;
            let Some(hit) = self.tracer.first_hit(self.scene, o, d) else {
                break;
            };
            let Some(patch) = self.scene.patches.get(hit.patch as usize) else {
                break;
            };
            let cos_hit = -f64::from(d.dot(patch.normal));
            if cos_hit <= 0.0 || cos_hit.is_nan() {
                break; // a back face: black, and it blocks
            }
            if patch.is_emitter() {
                let w = match from {
                    None => 1.0,
                    Some((x, pdf_bsdf)) => {
                        let r2 = f64::from((hit.point - x).length_squared());
                        let pdf_light = self.emitters.pdf_area(hit.patch) * r2 / cos_hit;
                        power_heuristic(pdf_bsdf, pdf_light)
                    }
                };
                l += beta * rgb(patch.emission) * w;
            }
            if patch.is_black() || segments >= self.max_segments {
                break;
            }
            let (x, n) = (hit.point, patch.normal);
            let rho = rgb(patch.reflectance);
            l += beta * rho * self.light_sample(x, n, rng, rays);
            let (wi, cos) = cosine_direction(n, [rng.f32(), rng.f32()]);
            if cos <= 0.0 {
                break;
            }
            beta *= rho;
            segments += 1;
            if segments > ROULETTE_FROM {
                let q = beta.max_element().min(1.0);
                if q <= 0.0 || rng.f64() >= q {
                    break;
                }
                beta /= q;
            }
            from = Some((x, f64::from(cos) / std::f64::consts::PI));
            o = x + n * self.tracer.offset(x);
            d = wi;
        }
        l
    }

    /// Next-event estimation at `x` (front normal `n`): `(1/π) L_e cos θ_x cos θ_y / (r² p_A)`
    /// with its MIS weight, for one light point; ρ and β are applied by the caller.
    fn light_sample(&self, x: Vec3, n: Vec3, rng: &mut Stream, rays: &mut u64) -> DVec3 {
        let pick = rng.f64();
        let u = [rng.f32(), rng.f32()];
        let Some(light) = self.emitters.sample(pick, u) else {
            return DVec3::ZERO;
        };
        let emitter = &self.scene.patches[light.patch as usize];
        let to = light.point - x;
        let r2 = f64::from(to.length_squared());
        if r2 <= 0.0 || light.pdf_area <= 0.0 {
            return DVec3::ZERO;
        }
        let w = to.normalize();
        let cos_x = f64::from(w.dot(n));
        let cos_y = -f64::from(w.dot(emitter.normal));
        if cos_x <= 0.0 || cos_y <= 0.0 {
            return DVec3::ZERO;
        }
        *rays += 1;
        if self
            .tracer
            .blocked(self.scene, x, n, light.point, emitter.normal)
        {
            return DVec3::ZERO;
        }
        let pdf_light = light.pdf_area * r2 / cos_y;
        let pdf_bsdf = cos_x / std::f64::consts::PI;
        let weight = power_heuristic(pdf_light, pdf_bsdf);
        rgb(emitter.emission) * (cos_x / std::f64::consts::PI / pdf_light * weight)
    }
}
