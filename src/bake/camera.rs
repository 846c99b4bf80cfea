//! Which camera a bake renders with: the one given, the scene's camera file, or the candidate
//! view that sees most of the scene's lit front faces ([`crate::render::view`]).
//!
//! `--eye`/`--target` and camera files are in the input's coordinates: they are moved into
//! the scene's (by [`Scene::origin`]) and the camera keeps the origin for its outputs.

use std::path::Path;

use glam::Vec3;

use super::config::{BakeError, ImageDimension, SettingError};
use crate::raytrace::Tracer;
use crate::render::camera::MAX_SIZE;
use crate::render::{camera_file_beside, choose_view, load_camera_file, survey, Camera, ViewNote};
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

/// The camera of `c.eye`/`c.target`, else the camera file beside `scene_path`, else the
/// candidate view that sees most of the scene's lit front faces; `up` and `fov` apply to
/// whichever is used. Every camera carries a [`ViewNote`]: what it sees, and for a chosen
/// view, which it is and why.
///
/// # Errors
/// A setting out of range, a bad camera file, or an Embree scene that cannot be built.
pub fn choose_camera(
    c: &CameraChoice,
    scene_path: &Path,
    scene: &Scene,
) -> Result<Camera, BakeError> {
    c.check()?;
    let tracer = Tracer::new(scene)?;
    let local = |p: Vec3| scene.to_scene(p.as_dvec3());
    let mut cam = if let (Some(eye), Some(target)) = (c.eye, c.target) {
        let up = c.up.unwrap_or(Vec3::Y);
        let (w, h) = (c.width.unwrap_or(512), c.height.unwrap_or(512));
        Camera::new(
            local(eye),
            local(target),
            up,
            c.fov.map_or(40.0, fov_f32),
            w,
            h,
        )?
    } else {
        let file = camera_file_beside(scene_path);
        if file.exists() {
            let mut cam = load_camera_file(&file, c.width, c.height)?;
            (cam.eye, cam.target) = (local(cam.eye), local(cam.target));
            override_camera(cam, c).map_err(|source| match source {
                BakeError::Camera(source) => BakeError::CameraFile { path: file, source },
                other => other,
            })?
        } else {
            let chosen = choose_view(
                scene,
                &tracer,
                c.width.unwrap_or(512),
                c.height.unwrap_or(512),
            );
            let note = chosen.note;
            let mut cam = override_camera(chosen, c)?;
            cam.note = note;
            cam
        }
    };
    cam.origin = scene.origin;
    let seen = survey(scene, &tracer, &cam);
    cam.note = Some(match cam.note {
        Some(note) => ViewNote {
            survey: seen,
            ..note
        },
        None => ViewNote {
            survey: seen,
            chosen: None,
        },
    });
    Ok(cam)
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

/// One line for the EXR header and the glTF extras: eye, target, up, fov and size, eye and
/// target in the input's coordinates.
pub fn describe_camera(c: &Camera) -> String {
    if c.origin == glam::DVec3::ZERO {
        return format!(
            "eye {} target {} up {} fov {} size {}x{}",
            c.eye, c.target, c.up, c.fov_y_deg, c.width, c.height
        );
    }
    format!(
        "eye {} target {} up {} fov {} size {}x{}",
        c.input_eye(),
        c.input_target(),
        c.up,
        c.fov_y_deg,
        c.width,
        c.height
    )
}
