//! Next-event estimation's light choice: emitting faces picked by power, points uniform on them.
//!
//! Face `k` is picked with probability `P_k = A_k Y(L_e,k) / Σ_j A_j Y(L_e,j)`, with `Y` the
//! Rec. 709 luminance, and a point on it uniformly by area, so the density of a light point
//! in area measure is `P_k / A_k`. Only the front side emits; which side a point sees is the
//! integrator's business.

use glam::Vec3;

use crate::sampling::PolygonSampler;
use crate::scene::Scene;

/// Rec. 709 luminance weights of linear RGB.
pub(crate) const LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// A point on an emitting face.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LightPoint {
    pub patch: u32,
    pub point: Vec3,
    /// Density of this point in area measure (per scene unit²).
    pub pdf_area: f64,
}

struct Emitter {
    patch: u32,
    sampler: PolygonSampler,
}

/// The emitting faces of a scene with their selection probabilities.
pub(crate) struct Emitters {
    faces: Vec<Emitter>,
    /// Cumulative selection probabilities, last = 1.
    cdf: Vec<f64>,
    /// Per patch: the area density `P_k / A_k` of light points on it (0 for non-emitters).
    pdf_area: Vec<f64>,
}

impl Emitters {
    /// The emitters of `scene` (none if nothing emits).
    pub(crate) fn new(scene: &Scene) -> Emitters {
        let power = |p: &crate::scene::Patch| {
            let y: f64 = (0..3)
                .map(|c| LUMINANCE[c] * f64::from(p.emission[c]).max(0.0))
                .sum();
            p.area * y
        };
        let chosen: Vec<(u32, f64)> = scene
            .patches
            .iter()
            .filter(|p| p.is_emitter() && p.area > 0.0)
            .map(|p| (p.id, power(p)))
            .filter(|(_, w)| *w > 0.0 && w.is_finite())
            .collect();
        let total: f64 = chosen.iter().map(|(_, w)| w).sum();
        let mut pdf_area = vec![0.0; scene.patches.len()];
        let mut cdf = Vec::with_capacity(chosen.len());
        let mut faces = Vec::with_capacity(chosen.len());
        let mut acc = 0.0;
        for (id, w) in &chosen {
            let p = &scene.patches[*id as usize];
            acc += w / total;
            cdf.push(acc);
            pdf_area[*id as usize] = w / total / p.area;
            faces.push(Emitter {
                patch: *id,
                sampler: PolygonSampler::new(&p.vertices),
            });
        }
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        Emitters {
            faces,
            cdf,
            pdf_area,
        }
    }

    /// A light point from `pick ∈ [0,1)` (the face) and `u ∈ [0,1)²` (the point on it).
    #[inline]
    pub(crate) fn sample(&self, pick: f64, u: [f32; 2]) -> Option<LightPoint> {
        let k = self
            .cdf
            .partition_point(|&c| c <= pick)
            .min(self.faces.len().checked_sub(1)?);
        let face = &self.faces[k];
        Some(LightPoint {
            patch: face.patch,
            point: face.sampler.sample(u),
            pdf_area: self.pdf_area[face.patch as usize],
        })
    }

    /// The area density with which [`Emitters::sample`] picks points on `patch`.
    #[inline]
    pub(crate) fn pdf_area(&self, patch: u32) -> f64 {
        self.pdf_area.get(patch as usize).copied().unwrap_or(0.0)
    }
}
