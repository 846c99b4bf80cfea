//! Which camera a bake renders with: the one given, the scene's camera file, or a view
//! framing the scene.

use std::path::Path;

use glam::Vec3;

use super::config::{BakeError, ImageDimension, SettingError};
use crate::render::camera::MAX_SIZE;
use crate::render::{camera_file_beside, frame_bounds, load_camera_file, Camera};
use crate::scene::Scene;

/// The camera settings of a bake; `None` fields fall back to the camera file beside the
/// scene, else to a view framing the scene's bounds (512 × 512, 40° where nothing says).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CameraChoice {
    pub eye: Option<Vec3>,
    pub target: Option<Vec3>,
    pub up: Option<Vec3>,
    /// Vertical field of view in degrees, as given (checked in f64, then rounded to the
    /// nearest f32 inside (0°, 180°)).
    pub fov: Option<f64>,
    pub width: Option<u32>,
    pub height: Option<u32>,
}

impl CameraChoice {
    /// `fov` in (0°, 180°), `up` not zero and the image size within the renderer's, whether
    /// or not an `eye` is given (the framing view would otherwise clamp a size silently).
    ///
    /// # Errors
    /// The first setting out of range.
    pub fn check(&self) -> Result<(), SettingError> {
        for (dimension, size) in [
            (ImageDimension::Width, self.width),
            (ImageDimension::Height, self.height),
        ] {
            if let Some(value) = size.filter(|v| !(1..=MAX_SIZE).contains(v)) {
                return Err(SettingError::ImageSize { dimension, value });
            }
        }
        if let Some(fov) = self.fov {
            if !(fov > 0.0 && fov < 180.0) {
                return Err(SettingError::FieldOfView(fov));
            }
        }
        if self.up.is_some_and(|up| up.length_squared() == 0.0) {
            return Err(SettingError::ZeroUp);
        }
        if self.eye.is_some() != self.target.is_some() {
            return Err(SettingError::EyeWithoutTarget);
        }
        Ok(())
    }
}

/// The camera of `c.eye`/`c.target`, else the camera file beside `scene_path`, else a view
/// framing the scene's bounds; `up` and `fov` apply to whichever is used.
///
/// # Errors
/// A setting out of range, or a bad camera file.
pub fn choose_camera(
    c: &CameraChoice,
    scene_path: &Path,
    scene: &Scene,
) -> Result<Camera, BakeError> {
    c.check()?;
    if let (Some(eye), Some(target)) = (c.eye, c.target) {
        let up = c.up.unwrap_or(Vec3::Y);
        let (w, h) = (c.width.unwrap_or(512), c.height.unwrap_or(512));
        return Ok(Camera::new(
            eye,
            target,
            up,
            c.fov.map_or(40.0, fov_f32),
            w,
            h,
        )?);
    }
    let file = camera_file_beside(scene_path);
    if file.exists() {
        let cam = load_camera_file(&file, c.width, c.height)?;
        return override_camera(cam, c).map_err(|source| match source {
            BakeError::Camera(source) => BakeError::CameraFile { path: file, source },
            other => other,
        });
    }
    let (lo, hi) = scene.bounds();
    let cam = frame_bounds(lo, hi, c.width.unwrap_or(512), c.height.unwrap_or(512));
    override_camera(cam, c)
}

/// A field of view checked in (0°, 180°) as f64, as the f32 the camera holds: rounding must
/// not push it onto a bound (179.999999° would round to 180°).
fn fov_f32(fov: f64) -> f32 {
    let f = fov as f32;
    if f >= 180.0 {
        180f32.next_down()
    } else if f <= 0.0 {
        f32::MIN_POSITIVE
    } else {
        f
    }
}

/// `cam` with `up` and `fov` applied where given.
fn override_camera(cam: Camera, c: &CameraChoice) -> Result<Camera, BakeError> {
    if c.up.is_none() && c.fov.is_none() {
        return Ok(cam);
    }
    let up = c.up.unwrap_or(cam.up);
    let fov = c.fov.map_or(cam.fov_y_deg, fov_f32);
    Ok(Camera::new(
        cam.eye, cam.target, up, fov, cam.width, cam.height,
    )?)
}

/// One line for the EXR header and the glTF extras: eye, target, up, fov and size.
pub fn describe_camera(c: &Camera) -> String {
    format!(
        "eye {} target {} up {} fov {} size {}x{}",
        c.eye, c.target, c.up, c.fov_y_deg, c.width, c.height
    )
}
