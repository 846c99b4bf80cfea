//! Uniform points on a convex polygon from points of the unit square.

use glam::Vec3;

/// Maps `[0,1)²` to a convex polygon uniformly by area, keeping stratification: the first
/// coordinate picks a fan triangle by its share of the area and is rescaled within it.
#[derive(Clone, Debug)]
pub struct PolygonSampler {
    origin: Vec3,
    /// Fan triangles `(origin, a, b)` as edge vectors `(a − origin, b − origin)`.
    edges: Vec<(Vec3, Vec3)>,
    /// Cumulative area fractions, last = 1.
    cdf: Vec<f32>,
}

impl PolygonSampler {
    /// A sampler for the polygon `vertices` (3 or more, convex, planar).
    pub fn new(vertices: &[Vec3]) -> PolygonSampler {
        let origin = vertices[0];
        let edges: Vec<(Vec3, Vec3)> = (1..vertices.len() - 1)
            .map(|k| (vertices[k] - origin, vertices[k + 1] - origin))
            .collect();
        let areas: Vec<f64> = edges
            .iter()
            .map(|(a, b)| a.as_dvec3().cross(b.as_dvec3()).length())
            .collect();
        let total: f64 = areas.iter().sum();
        let mut acc = 0.0;
        let mut cdf: Vec<f32> = areas
            .iter()
            .map(|a| {
                acc += a;
                (acc / total) as f32
            })
            .collect();
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        PolygonSampler { origin, edges, cdf }
    }

    /// The point for `u ∈ [0,1)²`.
    #[inline]
    pub fn sample(&self, u: [f32; 2]) -> Vec3 {
        let (k, lo, hi) = if self.edges.len() == 1 {
            (0, 0.0, 1.0)
        } else {
            let k = self
                .cdf
                .partition_point(|&c| c <= u[0])
                .min(self.cdf.len() - 1);
            let lo = if k == 0 { 0.0 } else { self.cdf[k - 1] };
            (k, lo, self.cdf[k])
        };
        let s = ((u[0] - lo) / (hi - lo)).clamp(0.0, 1.0);
        let (a, b) = self.edges[k];
        // Square-root warp: uniform on the triangle (origin, origin + a, origin + b).
        let r = s.sqrt();
        self.origin + a * (r * (1.0 - u[1])) + b * (r * u[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quad_samples_are_uniform_by_area() {
        // An L-shaped split: triangle areas 1.5 and 0.5 inside a 2 × 1 trapezoid.
        let v = [
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let s = PolygonSampler::new(&v);
        let n = 4096;
        let mut mean = Vec3::ZERO;
        for k in 0..n {
            let p = s.sample(crate::sampling::sobol2(k, 0, 11));
            assert!(p.x >= -1e-6 && p.y >= -1e-6 && p.x + p.y <= 2.0 + 1e-5);
            mean += p / n as f32;
        }
        // Centroid of the trapezoid (0,0),(2,0),(1,1),(0,1): x = 7/9, y = 4/9.
        assert!((mean.x - 7.0 / 9.0).abs() < 5e-3, "{mean}");
        assert!((mean.y - 4.0 / 9.0).abs() < 5e-3, "{mean}");
    }
}
