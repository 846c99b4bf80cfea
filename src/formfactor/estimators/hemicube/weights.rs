//! Delta form factors: the share of the cosine-weighted hemisphere each hemicube pixel covers.
//!
//! The hemicube has side 2 around the eye at the origin, normal `+z`: the top face is the
//! plane `z = 1`, `x, y ∈ [−1, 1]`, and each side face (e.g. `x = 1`) spans `y ∈ [−1, 1]`,
//! `z ∈ [0, 1]`. Pixels are squares of side `h = 2/R`. The classic delta form factors
//! (Cohen & Greenberg 1985) are the kernels at the pixel centre times `ΔA = h²`:
//! top `1/(π(x²+y²+1)²) ΔA`, side `z/(π(y²+z²+1)²) ΔA`. Here each pixel carries the exact
//! integral of that kernel over the pixel, in closed form, so the weights of one hemicube
//! sum to 1 up to rounding (the midpoint values miss 1 by about `1/R²`) and differ from
//! the midpoint values by a relative `O(1/R²)`.
//!
//! [`Weighting::Uniform`] is the radiosity note's unweighted count: every pixel `1/M`,
//! `M = 3R²`, which is right only if every pixel subtended the same projected solid angle.

use std::f64::consts::PI;

/// How hemicube pixels are weighted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Weighting {
    /// Delta form factors (the correct hemicube).
    #[default]
    Delta,
    /// `1/M` per pixel: the radiosity note's `n_ijρ / M`, kept so its error can be measured.
    Uniform,
}

impl Weighting {
    /// The name used on the command line and in summaries.
    pub fn name(self) -> &'static str {
        match self {
            Weighting::Delta => "delta",
            Weighting::Uniform => "uniform",
        }
    }
}

/// `∫₀ˣ∫₀ʸ 1/(π(1+u²+v²)²) dv du` (odd in `x` and in `y`): the form factor from the eye to
/// the rectangle `[0,x]×[0,y]` of the top face.
fn top_corner(x: f64, y: f64) -> f64 {
    let (ax, ay) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / ax * libm::atan(y / ax) + y / ay * libm::atan(x / ay)) / (2.0 * PI)
}

/// An antiderivative `H(y, z)` of the side kernel `z/(π(1+y²+z²)²)` in `y` and `z`: the
/// integral over `z` is `−1/(2(1+y²+z²))`, then over `y`
/// `−atan(y/√(1+z²)) / (2π √(1+z²))`, up to terms in one variable that cancel.
fn side_corner(y: f64, z: f64) -> f64 {
    let a = (1.0 + z * z).sqrt();
    -libm::atan(y / a) / (2.0 * PI * a)
}

/// Integral of `f`'s mixed derivative over `[x0,x1]×[y0,y1]` from its corner values.
fn rectangle(f: fn(f64, f64) -> f64, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    (f(x1, y1) - f(x0, y1)) - (f(x1, y0) - f(x0, y0))
}

/// Delta form factors of the top face, `R × R`, row-major (`py` then `px`), pixel `(px, py)`
/// covering `x ∈ [−1 + px h, −1 + (px+1) h]`, `y` likewise.
pub fn top_face(r: u32) -> Vec<f64> {
    let h = 2.0 / r as f64;
    let edge = |k: u32| -1.0 + k as f64 * h;
    let mut w = Vec::with_capacity((r * r) as usize);
    for py in 0..r {
        for px in 0..r {
            w.push(rectangle(
                top_corner,
                edge(px),
                edge(px + 1),
                edge(py),
                edge(py + 1),
            ));
        }
    }
    w
}

/// Delta form factors of one side face, `R` wide by `R/2` high, row-major from the base:
/// pixel `(px, py)` covers `y ∈ [−1 + px h, −1 + (px+1) h]`, `z ∈ [py h, (py+1) h]`.
/// All four side faces share these weights.
pub fn side_face(r: u32) -> Vec<f64> {
    let h = 2.0 / r as f64;
    let mut w = Vec::with_capacity((r * r / 2) as usize);
    for pz in 0..r / 2 {
        for py in 0..r {
            let (y0, y1) = (-1.0 + py as f64 * h, -1.0 + (py + 1) as f64 * h);
            let (z0, z1) = (pz as f64 * h, (pz + 1) as f64 * h);
            w.push(rectangle(side_corner, y0, y1, z0, z1));
        }
    }
    w
}

/// The classic midpoint delta form factor of a top-face pixel centred at `(x, y)`.
pub fn top_midpoint(x: f64, y: f64, r: u32) -> f64 {
    let da = (2.0 / r as f64).powi(2);
    da / (PI * (x * x + y * y + 1.0).powi(2))
}

/// The classic midpoint delta form factor of a side-face pixel centred at `(y, z)`.
pub fn side_midpoint(y: f64, z: f64, r: u32) -> f64 {
    let da = (2.0 / r as f64).powi(2);
    z * da / (PI * (y * y + z * z + 1.0).powi(2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn top_face_takes_the_known_share() {
        // 4 · top_corner(1, 1) = (2√2/π) atan(1/√2) ≈ 0.5541, the sides take the rest.
        let top: f64 = top_face(2).iter().sum();
        let expected = 2.0 * 2f64.sqrt() / PI * libm::atan(0.5f64.sqrt());
        assert!((top - expected).abs() < 1e-15, "{top} vs {expected}");
    }
}
