//! The image panel's reference: the scene path traced through the report's camera, and the
//! noise floor its own error bars put under every error measured against it.
//!
//! The scene is loaded with whole faces and path traced ([`crate::pathtrace::render`]) as
//! `radiosity pathtrace` would, through the camera a bake of the same size chooses. Its
//! `stderr` layer gives each pixel's standard error; the floor is what an exact bake would
//! still measure against this reference: per pixel, the RMS over lit pixels of the relative
//! standard error of the luminance; per block, the median relative standard error of the
//! blocks' mean luminance ([`crate::pathtrace::noise()`]). The bakes are given this camera
//! explicitly, so both images share one pixel grid whatever scene each was chosen on.

use std::path::Path;

use super::{ImageOptions, ReportError};
use crate::bake::{choose_camera, CameraChoice};
use crate::pathtrace::{noise, render, PathTraced, TraceOptions, STDERR_LAYER};
use crate::raytrace::Tracer;
use crate::render::{Camera, Frame};
use crate::scene::{self, LoadOptions};

/// Side of the blocks whose errors the panel reports.
pub const BLOCK: u32 = 32;

/// Rec. 709 luminance weights (as `radiosity verify` and the path tracer's noise use).
const LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// The Rec. 709 luminance of a linear RGB value.
pub fn luminance(v: &[f32; 3]) -> f64 {
    (0..3).map(|c| LUMINANCE[c] * f64::from(v[c])).sum()
}

/// What an exact image would still measure against the reference, from its error bars.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseFloor {
    /// Pixels with a lit reference (luminance > 0).
    pub lit_pixels: usize,
    /// RMS over lit pixels of the luminance's relative standard error.
    pub pixel_rms_rel: f64,
    /// Median relative standard error of a [`BLOCK`]-pixel block's mean luminance.
    pub median_block: f64,
}

/// The path-traced reference of the image panel.
#[derive(Clone, Debug)]
pub struct ImageReference {
    pub spp: u32,
    /// The camera, with the pixel grid every bake of the panel renders.
    pub camera: Camera,
    /// Layer 0 the radiance, [`STDERR_LAYER`] its standard error.
    pub traced: PathTraced,
    pub floor: NoiseFloor,
}

impl ImageReference {
    /// The reference's radiance per pixel.
    pub fn radiance(&self) -> &[[f32; 3]] {
        &self.traced.frame.layers[0].1
    }

    /// The camera as bake settings: its eye, target, up, field of view and size given
    /// explicitly (in the input's coordinates).
    pub fn camera_choice(&self) -> CameraChoice {
        let c = &self.camera;
        CameraChoice {
            eye: Some(c.input_eye().as_vec3()),
            target: Some(c.input_target().as_vec3()),
            up: Some(c.up),
            fov: Some(f64::from(c.fov_y_deg)),
            width: Some(c.width),
            height: Some(c.height),
        }
    }

    /// One line for the progress and `report.md`.
    pub fn describe(&self) -> String {
        format!(
            "path traced {}x{} at {} samples per pixel in {:.2} s; noise floor: RMS relative error per lit pixel {:.2} %, median {BLOCK}x{BLOCK} block {:.3} %",
            self.camera.width,
            self.camera.height,
            self.spp,
            self.traced.seconds,
            100.0 * self.floor.pixel_rms_rel,
            100.0 * self.floor.median_block
        )
    }
}

/// Fewest and most samples per pixel [`auto_spp`] chooses.
pub const AUTO_SPP: (u32, u32) = (16, 4096);

/// Samples per pixel of a reference that takes about `budget` seconds when a trace at
/// `pilot_spp` took `pilot_seconds`: a power of two within [`AUTO_SPP`].
pub fn auto_spp(pilot_spp: u32, pilot_seconds: f64, budget: f64) -> u32 {
    let per_sample = pilot_seconds.max(1e-9) / f64::from(pilot_spp.max(1));
    let fit = (budget / per_sample).clamp(f64::from(AUTO_SPP.0), f64::from(AUTO_SPP.1));
    // The largest power of two not above the fit (exact: `fit` is at most 4096).
    let mut spp = AUTO_SPP.0;
    while f64::from(spp) * 2.0 <= fit {
        spp *= 2;
    }
    spp
}

/// Path traces the scene at `path` through the camera a bake with `options`' size chooses,
/// at `options.reference_spp` samples per pixel, or when that is `None` at [`auto_spp`] for
/// the image budget after a pilot trace at the fewest.
///
/// # Errors
/// A scene that does not load, a camera that does not fit it, an Embree scene that cannot be
/// built, samples out of range.
pub fn trace(
    path: &Path,
    options: &ImageOptions,
    seed: u64,
) -> Result<ImageReference, ReportError> {
    let scene = scene::load(path, &LoadOptions::default())?;
    let tracer = Tracer::new(&scene).map_err(|e| ReportError::Tracer(e.to_string()))?;
    let choice = CameraChoice {
        width: Some(options.width),
        height: Some(options.height),
        ..CameraChoice::default()
    };
    let camera = choose_camera(&choice, path, &scene)?;
    let at = |spp| TraceOptions {
        spp,
        seed,
        max_depth: None,
    };
    let (spp, traced) = match options.reference_spp {
        Some(spp) => (spp, render(&scene, &tracer, &camera, &at(spp))?),
        None => {
            let pilot = render(&scene, &tracer, &camera, &at(AUTO_SPP.0))?;
            match auto_spp(AUTO_SPP.0, pilot.seconds, options.budget) {
                spp if spp == AUTO_SPP.0 => (spp, pilot),
                spp => (spp, render(&scene, &tracer, &camera, &at(spp))?),
            }
        }
    };
    let floor = noise_floor(&traced.frame);
    Ok(ImageReference {
        spp,
        camera,
        traced,
        floor,
    })
}

/// The noise floor of a frame with a [`STDERR_LAYER`] (NaN where nothing is lit).
pub fn noise_floor(frame: &Frame) -> NoiseFloor {
    let blocks = noise(frame, BLOCK);
    let (Some((_, value)), Some(stderr)) = (frame.layers.first(), frame.layer(STDERR_LAYER)) else {
        return NoiseFloor {
            lit_pixels: 0,
            pixel_rms_rel: f64::NAN,
            median_block: f64::NAN,
        };
    };
    let (mut n, mut sum) = (0usize, 0.0f64);
    for (v, s) in value.iter().zip(stderr) {
        let y = luminance(v);
        if y > 0.0 && y.is_finite() {
            let rel = luminance(s) / y;
            n += 1;
            sum += rel * rel;
        }
    }
    NoiseFloor {
        lit_pixels: n,
        pixel_rms_rel: if n > 0 {
            (sum / n as f64).sqrt()
        } else {
            f64::NAN
        },
        median_block: blocks.median_block,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pilot of 16 samples in 0.1 s: 1 s holds 160 samples, so 128; the bounds hold
    /// whatever the budget.
    #[test]
    fn the_automatic_samples_fill_the_budget_within_bounds() {
        assert_eq!(auto_spp(16, 0.1, 1.0), 128);
        assert_eq!(auto_spp(16, 0.1, 1.6), 256);
        assert_eq!(auto_spp(16, 0.1, 0.01), AUTO_SPP.0);
        assert_eq!(auto_spp(16, 0.1, 1e6), AUTO_SPP.1);
        assert_eq!(auto_spp(16, 0.0, 1.0), AUTO_SPP.1);
    }
}
