//! The pinhole camera that turns image positions into world rays (and back), plus camera files.
//!
//! Conventions follow pbrt/Mitsuba's look-at: `forward = normalize(target − eye)`,
//! `right = normalize(forward × up)`, `true_up = right × forward`. The field of view is
//! vertical, in degrees. Image coordinates are continuous pixel units with the origin at the
//! top-left corner, x to the right and y down, so pixel `(px, py)` has its centre at
//! `(px + 0.5, py + 0.5)`. With eye `(278, 273, −800)` looking at `(278, 273, 0)` and up `+y`,
//! `right = (−1, 0, 0)`: world −x appears on the image's right side.

use std::path::{Path, PathBuf};

use glam::{DVec3, Vec3};
use serde_json::{Map, Value};

use super::view::ViewNote;

/// Largest accepted image width or height.
pub const MAX_SIZE: u32 = 16384;

/// Image size used when neither a camera file nor the caller gives one.
pub const DEFAULT_SIZE: u32 = 512;

/// A camera argument or camera file that cannot describe a view.
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    #[error("camera {field} must be finite, got {value:?}")]
    NotFinite { field: &'static str, value: Vec3 },
    #[error("camera eye and target are the same point {0:?}; they must differ")]
    EyeIsTarget(Vec3),
    #[error("camera eye {eye:?} and target {target:?} are {distance:.3e} apart: {why}")]
    Distance {
        eye: Vec3,
        target: Vec3,
        distance: f64,
        why: &'static str,
    },
    #[error("camera up {up:?} is zero or parallel to the view direction {forward:?}")]
    UpParallel { up: Vec3, forward: Vec3 },
    #[error("camera field of view must be strictly between 0 and 180 degrees, got {0}")]
    Fov(f32),
    #[error("image {field} must be in 1..={MAX_SIZE}, got {value}")]
    Size { field: &'static str, value: u64 },
    #[error("cannot read camera file {path}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("camera file {path} is not valid JSON: {message}")]
    Json { path: PathBuf, message: String },
    #[error("camera file {path}: field `{field}` {message}")]
    Field {
        path: PathBuf,
        field: String,
        message: String,
    },
    /// The file's values make no camera: the reason in the message (not also as a source).
    #[error("camera file {path}: {error}")]
    Invalid {
        path: PathBuf,
        error: Box<CameraError>,
    },
}

/// A validated pinhole camera (construct with [`Camera::new`] or [`frame_bounds`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    /// Vertical field of view in degrees, in (0, 180).
    pub fov_y_deg: f32,
    pub width: u32,
    pub height: u32,
    /// Where the scene's coordinates have their zero in the input's ([`crate::scene::Scene::origin`]):
    /// `eye` and `target` are in scene coordinates, outputs add this back. Zero from
    /// [`Camera::new`].
    pub origin: DVec3,
    /// How the camera was chosen and what it sees, when a command chose or checked it
    /// ([`super::view`]); `None` from [`Camera::new`].
    pub note: Option<ViewNote>,
}

/// The orthonormal frame and image-plane extents derived from a [`Camera`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Basis {
    pub eye: Vec3,
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    /// `tan(fov/2)·aspect` and `tan(fov/2)`: image-plane half extents at distance 1.
    pub half_w: f32,
    pub half_h: f32,
    pub width: f32,
    pub height: f32,
}

impl Camera {
    /// A camera after checking every argument (see [`CameraError`] for what is rejected).
    pub fn new(
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        fov_y_deg: f32,
        width: u32,
        height: u32,
    ) -> Result<Camera, CameraError> {
        for (field, value) in [("eye", eye), ("target", target), ("up", up)] {
            if !value.is_finite() {
                return Err(CameraError::NotFinite { field, value });
            }
        }
        let forward = view_direction(eye, target)?;
        let parallel = up
            .try_normalize()
            .is_none_or(|u| u.cross(forward).length() < 1e-6);
        if parallel {
            return Err(CameraError::UpParallel { up, forward });
        }
        if !(fov_y_deg > 0.0 && fov_y_deg < 180.0) {
            return Err(CameraError::Fov(fov_y_deg));
        }
        check_size("width", u64::from(width))?;
        check_size("height", u64::from(height))?;
        Ok(Camera {
            eye,
            target,
            up,
            fov_y_deg,
            width,
            height,
            origin: DVec3::ZERO,
            note: None,
        })
    }

    /// The eye in the input's coordinates (`eye + origin`, in f64).
    pub fn input_eye(&self) -> DVec3 {
        self.eye.as_dvec3() + self.origin
    }

    /// The target in the input's coordinates (`target + origin`, in f64).
    pub fn input_target(&self) -> DVec3 {
        self.target.as_dvec3() + self.origin
    }

    /// `width / height`.
    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }

    pub(crate) fn basis(&self) -> Basis {
        let forward = view_direction(self.eye, self.target).unwrap_or(Vec3::ZERO);
        let right = forward.cross(self.up).normalize_or_zero();
        let half_h = libm::tanf(0.5 * self.fov_y_deg.to_radians());
        Basis {
            eye: self.eye,
            forward,
            right,
            up: right.cross(forward),
            half_w: half_h * self.aspect(),
            half_h,
            width: self.width as f32,
            height: self.height as f32,
        }
    }

    /// The ray `(origin, unit direction)` through continuous image position `(x, y)`
    /// (pixel units, origin at the top-left corner, y down).
    pub fn ray(&self, x: f32, y: f32) -> (Vec3, Vec3) {
        self.basis().ray(x, y)
    }

    /// The continuous image position of world point `p` (the inverse of [`Camera::ray`]), or
    /// `None` if `p` is not in front of the camera. Positions outside the image are returned
    /// as they are (outside `[0, width) × [0, height)`).
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        let b = self.basis();
        let d = p - b.eye;
        let z = d.dot(b.forward);
        if z.is_nan() || z <= 0.0 {
            return None;
        }
        let ndc_x = d.dot(b.right) / (z * b.half_w);
        let ndc_y = d.dot(b.up) / (z * b.half_h);
        let x = 0.5 * (ndc_x + 1.0) * b.width;
        let y = 0.5 * (1.0 - ndc_y) * b.height;
        (x.is_finite() && y.is_finite()).then_some((x, y))
    }
}

impl Basis {
    #[inline]
    pub fn ray(&self, x: f32, y: f32) -> (Vec3, Vec3) {
        let ndc_x = x / self.width * 2.0 - 1.0;
        let ndc_y = 1.0 - y / self.height * 2.0;
        let dir = self.forward + ndc_x * self.half_w * self.right + ndc_y * self.half_h * self.up;
        (self.eye, dir.normalize())
    }
}

/// The unit vector from `eye` to `target`, in f32 as the renderer uses it. Where f32 cannot
/// normalise the difference, f64 says why: the same point, or a distance whose square f32
/// cannot hold (beyond about 1e19, or below 1e-19), from where the f32 ray tracer cannot
/// resolve the scene: refused as such, not as "the same point".
fn view_direction(eye: Vec3, target: Vec3) -> Result<Vec3, CameraError> {
    if let Some(forward) = (target - eye).try_normalize() {
        return Ok(forward);
    }
    let distance = (target.as_dvec3() - eye.as_dvec3()).length();
    if distance == 0.0 {
        return Err(CameraError::EyeIsTarget(eye));
    }
    let why = if (target - eye).length_squared() < 1.0 {
        "too close together for f32 geometry (the ray tracer's), whose squared lengths underflow; move the eye back from the target"
    } else {
        "too far apart for f32 geometry (the ray tracer's), whose squared lengths overflow; bring the eye closer to the scene"
    };
    Err(CameraError::Distance {
        eye,
        target,
        distance,
        why,
    })
}

fn check_size(field: &'static str, value: u64) -> Result<u32, CameraError> {
    match u32::try_from(value) {
        Ok(v) if (1..=MAX_SIZE).contains(&v) => Ok(v),
        _ => Err(CameraError::Size { field, value }),
    }
}

/// A default view of the box `[lo, hi]`: from the −z side looking +z at its centre, up +y,
/// 40° vertical field of view, far enough back that the box's bounding sphere fits both
/// ways. A degenerate or non-finite box is treated as the unit cube at the origin; sizes are
/// clamped to `1..=MAX_SIZE`.
pub fn frame_bounds(lo: Vec3, hi: Vec3, width: u32, height: u32) -> Camera {
    frame_bounds_along(lo, hi, Vec3::Z, Vec3::Y, width, height)
}

/// [`frame_bounds`] looking along `forward` (a unit axis direction) with `up`: the eye on the
/// `−forward` side of the box.
pub fn frame_bounds_along(
    lo: Vec3,
    hi: Vec3,
    forward: Vec3,
    up: Vec3,
    width: u32,
    height: u32,
) -> Camera {
    let (width, height) = (width.clamp(1, MAX_SIZE), height.clamp(1, MAX_SIZE));
    let fov = 40.0_f32;
    let ok = lo.is_finite() && hi.is_finite() && hi.cmpge(lo).all();
    let (lo, hi) = if ok {
        (lo, hi)
    } else {
        (Vec3::splat(-0.5), Vec3::splat(0.5))
    };
    let centre = 0.5 * (lo + hi);
    let radius = (0.5 * (hi - lo).length()).max(1e-3 * centre.abs().max_element().max(1.0));
    let half_v = (0.5 * fov).to_radians();
    let half_h = libm::atanf(libm::tanf(half_v) * width as f32 / height as f32);
    let distance = radius / libm::sinf(half_v.min(half_h));
    let eye = centre - forward * distance;
    Camera::new(eye, centre, up, fov, width, height).unwrap_or(Camera {
        eye: Vec3::new(0.0, 0.0, -3.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y_deg: fov,
        width,
        height,
        origin: DVec3::ZERO,
        note: None,
    })
}

/// The camera file that goes with a scene: `cornell-box.obj` → `cornell-box.camera.json`.
pub fn camera_file_beside(scene_path: &Path) -> PathBuf {
    scene_path.with_extension("camera.json")
}

const FIELDS: [&str; 6] = ["eye", "target", "up", "fov", "width", "height"];

/// Reads a camera file: JSON `{"eye":[x,y,z], "target":[x,y,z], "up":[x,y,z], "fov":deg,
/// "width":W, "height":H}`. `up` defaults to `[0,1,0]`; the size comes from the `width` /
/// `height` arguments if given (they override the file), else the file, else
/// [`DEFAULT_SIZE`]. Unknown fields are rejected (they are usually typos).
pub fn load_camera_file(
    path: &Path,
    width: Option<u32>,
    height: Option<u32>,
) -> Result<Camera, CameraError> {
    let text = std::fs::read_to_string(path).map_err(|source| CameraError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let value: Value = serde_json::from_str(&text).map_err(|e| CameraError::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let file = CameraFile {
        path,
        value: &value,
    };
    let obj = file.object()?;
    let eye = file.vec3(obj, "eye")?.ok_or_else(|| file.missing("eye"))?;
    let target = file
        .vec3(obj, "target")?
        .ok_or_else(|| file.missing("target"))?;
    let up = file.vec3(obj, "up")?.unwrap_or(Vec3::Y);
    let fov = file
        .number(obj, "fov")?
        .ok_or_else(|| file.missing("fov"))?;
    let width = match width {
        Some(w) => w,
        None => file.size(obj, "width")?.unwrap_or(DEFAULT_SIZE),
    };
    let height = match height {
        Some(h) => h,
        None => file.size(obj, "height")?.unwrap_or(DEFAULT_SIZE),
    };
    Camera::new(eye, target, up, fov as f32, width, height).map_err(|e| CameraError::Invalid {
        path: path.to_path_buf(),
        error: Box::new(e),
    })
}

/// A parsed camera file with its path, for error messages.
struct CameraFile<'a> {
    path: &'a Path,
    value: &'a Value,
}

impl CameraFile<'_> {
    fn field_error(&self, field: &str, message: impl Into<String>) -> CameraError {
        CameraError::Field {
            path: self.path.to_path_buf(),
            field: field.to_string(),
            message: message.into(),
        }
    }

    fn missing(&self, field: &str) -> CameraError {
        self.field_error(field, "is missing")
    }

    fn object(&self) -> Result<&Map<String, Value>, CameraError> {
        let obj = self.value.as_object().ok_or_else(|| CameraError::Json {
            path: self.path.to_path_buf(),
            message: "expected a JSON object {\"eye\": [...], ...}".into(),
        })?;
        if let Some(k) = obj.keys().find(|k| !FIELDS.contains(&k.as_str())) {
            return Err(self.field_error(
                k,
                format!("is not a camera field (expected {})", FIELDS.join(", ")),
            ));
        }
        Ok(obj)
    }

    fn number(&self, obj: &Map<String, Value>, field: &str) -> Result<Option<f64>, CameraError> {
        match obj.get(field) {
            None => Ok(None),
            Some(v) => v
                .as_f64()
                .filter(|x| x.is_finite())
                .map(Some)
                .ok_or_else(|| self.field_error(field, format!("must be a number, got {v}"))),
        }
    }

    fn vec3(&self, obj: &Map<String, Value>, field: &str) -> Result<Option<Vec3>, CameraError> {
        let Some(v) = obj.get(field) else {
            return Ok(None);
        };
        let bad = || self.field_error(field, format!("must be an array of 3 numbers, got {v}"));
        let items = v.as_array().filter(|a| a.len() == 3).ok_or_else(bad)?;
        let mut out = [0.0f32; 3];
        for (o, item) in out.iter_mut().zip(items) {
            *o = item.as_f64().ok_or_else(bad)? as f32;
        }
        Ok(Some(Vec3::from_array(out)))
    }

    fn size(
        &self,
        obj: &Map<String, Value>,
        field: &'static str,
    ) -> Result<Option<u32>, CameraError> {
        let Some(v) = obj.get(field) else {
            return Ok(None);
        };
        let n = v.as_u64().ok_or_else(|| {
            self.field_error(
                field,
                format!("must be an integer in 1..={MAX_SIZE}, got {v}"),
            )
        })?;
        check_size(field, n)
            .map(Some)
            .map_err(|_| self.field_error(field, format!("must be in 1..={MAX_SIZE}, got {n}")))
    }
}
