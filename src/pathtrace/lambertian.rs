//! The Lambertian reflector: cosine-weighted directions about a face's front normal.
//!
//! A diffuse face of reflectance ρ has the BRDF `ρ/π` on its front side and reflects nothing
//! on its back. Sampling directions with density `cos θ / π` makes the throughput factor
//! `f cos θ / pdf` exactly ρ.

use glam::Vec3;

/// A unit direction in the hemisphere about unit `n`, with density `cos θ / π`, from
/// `u ∈ [0,1)²` (Malley's method: a uniform point on the disk lifted to the hemisphere).
/// Returns the direction and its `cos θ`.
#[inline]
pub(crate) fn cosine_direction(n: Vec3, u: [f32; 2]) -> (Vec3, f32) {
    let (t, b) = n.any_orthonormal_pair();
    let r = u[0].sqrt();
    let phi = std::f32::consts::TAU * u[1];
    let (s, c) = libm::sincosf(phi);
    let cos_theta = (1.0 - u[0]).max(0.0).sqrt();
    let d = t * (r * c) + b * (r * s) + n * cos_theta;
    (d.normalize(), cos_theta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directions_lie_above_the_face_with_mean_cosine_two_thirds() {
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        let mut s = crate::pathtrace::stream::Stream::new(0, 0, 0);
        let m = 1 << 16;
        let mut sum = 0.0f64;
        for _ in 0..m {
            let (d, c) = cosine_direction(n, [s.f32(), s.f32()]);
            assert!(d.dot(n) >= -1e-6 && (d.length() - 1.0).abs() < 1e-5);
            assert!((d.dot(n) - c).abs() < 1e-4);
            sum += f64::from(c);
        }
        // E[cos θ] under cos θ / π is 2/3.
        let mean = sum / f64::from(m);
        assert!((mean - 2.0 / 3.0).abs() < 5e-3, "{mean}");
    }
}
