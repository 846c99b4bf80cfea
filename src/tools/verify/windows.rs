//! Windows: the mean radiance of a bake and its reference over named pixel rectangles (the
//! floor, the back wall), each ratio with its error bar, for targets stated per surface.

use serde::Serialize;

use super::blocks::{luminance, same_size};
use super::read::Image;
use super::VerifyError;

/// A named rectangle of pixels, `x0..x1` × `y0..y1` (rows from the top, ends excluded).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Window {
    pub name: String,
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl std::str::FromStr for Window {
    type Err = String;
    /// `NAME=X0,Y0,X1,Y1`.
    fn from_str(s: &str) -> Result<Window, String> {
        let bad = || format!("'{s}': expected NAME=X0,Y0,X1,Y1 (pixels, ends excluded)");
        let (name, rect) = s.split_once('=').ok_or_else(bad)?;
        let v: Vec<u32> = rect
            .split(',')
            .map(|c| c.trim().parse::<u32>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad())?;
        let [x0, y0, x1, y1] = v[..] else {
            return Err(bad());
        };
        if name.is_empty() || x1 <= x0 || y1 <= y0 {
            return Err(bad());
        }
        Ok(Window {
            name: name.to_string(),
            x0,
            y0,
            x1,
            y1,
        })
    }
}

/// A window's luminance ratio bake/reference and its standard error.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindowStat {
    pub name: String,
    /// Pixels compared in it (finite in both images).
    pub pixels: usize,
    /// `Σ Y_bake / Σ Y_ref` over the window.
    pub ratio: f64,
    /// The ratio's standard error from both images' error bars, combined as in a block
    /// (independent parts in quadrature, shared parts linearly).
    pub sigma: f64,
}

/// The luminance error bar of one pixel of `image`: its independent and shared parts.
fn bar_parts(image: &Image, k: usize) -> (f64, f64) {
    let total = image
        .stderr
        .as_ref()
        .map_or(0.0, |s| luminance(s[k].map(f64::from)));
    let noise = image
        .noise
        .as_ref()
        .map_or(0.0, |n| luminance(n[k].map(f64::from)));
    let noise = noise.min(total);
    (noise, (total * total - noise * noise).max(0.0).sqrt())
}

/// The statistics of `window` (clipped to the image).
///
/// # Errors
/// Images of different sizes, or a window with no pixel inside the image.
pub fn window_stat(
    bake: &Image,
    reference: &Image,
    window: &Window,
) -> Result<WindowStat, VerifyError> {
    same_size(bake, reference)?;
    let (x1, y1) = (window.x1.min(bake.width), window.y1.min(bake.height));
    let (mut pixels, mut sum_bake, mut sum_ref) = (0usize, 0.0f64, 0.0f64);
    let (mut independent, mut shared) = (0.0f64, 0.0f64);
    for y in window.y0..y1 {
        for x in window.x0..x1 {
            let k = y as usize * bake.width as usize + x as usize;
            let (b, r) = (bake.value[k], reference.value[k]);
            if !b.iter().chain(&r).all(|v| v.is_finite()) {
                continue;
            }
            pixels += 1;
            sum_bake += luminance(b.map(f64::from));
            sum_ref += luminance(r.map(f64::from));
            for (n, s) in [bar_parts(bake, k), bar_parts(reference, k)] {
                independent += n * n;
                shared += s;
            }
        }
    }
    if pixels == 0 {
        return Err(VerifyError::Setting(format!(
            "window '{}' has no pixel inside the {}x{} image",
            window.name, bake.width, bake.height
        )));
    }
    let ratio = sum_bake / sum_ref;
    Ok(WindowStat {
        name: window.name.clone(),
        pixels,
        ratio,
        sigma: (independent + shared * shared).sqrt() / sum_ref,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(value: f32, stderr: f32, noise: Option<f32>) -> Image {
        let n = 16;
        Image {
            path: "i.exr".into(),
            width: 4,
            height: 4,
            value: vec![[value; 3]; n],
            stderr: Some(vec![[stderr; 3]; n]),
            noise: noise.map(|v| vec![[v; 3]; n]),
        }
    }

    #[test]
    fn a_window_reads_its_name_and_rectangle_and_refuses_empty_ones() {
        let w: Window = "floor=1,2,3,4".parse().expect("valid");
        assert_eq!(
            (w.name.as_str(), w.x0, w.y0, w.x1, w.y1),
            ("floor", 1, 2, 3, 4)
        );
        for bad in ["floor", "=1,2,3,4", "a=1,2,3", "a=3,2,1,4", "a=1,2,3,x"] {
            assert!(bad.parse::<Window>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_window_ratio_carries_both_images_bars() {
        // Bake 1.1 with a shared bar 0.05; reference 1.0 with noise 0.2 per pixel.
        let (bake, reference) = (image(1.1, 0.05, None), image(1.0, 0.2, Some(0.2)));
        let w: Window = "all=0,0,4,4".parse().expect("valid");
        let s = window_stat(&bake, &reference, &w).expect("inside");
        assert_eq!(s.pixels, 16);
        assert!((s.ratio - 1.1).abs() < 1e-6);
        // Shared: 16 × 0.05 linearly; noise: √16 × 0.2; over Σ Y_ref = 16.
        let expected = ((16.0 * 0.05f64).powi(2) + 16.0 * 0.04).sqrt() / 16.0;
        assert!(
            (s.sigma - expected).abs() < 1e-6,
            "{} vs {expected}",
            s.sigma
        );
        let outside: Window = "far=10,10,12,12".parse().expect("valid");
        assert!(window_stat(&bake, &reference, &outside).is_err());
    }
}
