//! Hemicube form factors (Cohen & Greenberg 1985): a z-buffered item buffer on a half-cube.
//!
//! A [`Hemicube`] of resolution `R` (top face `R × R`, four side faces `R × R/2`) stands at
//! an eye point with a [`Frame`] whose `+z` is the surface normal. [`Hemicube::accumulate`]
//! rasterises every patch of a scene into the five faces on the CPU (`raster`, no Embree:
//! this is the classic rasteriser), keeps the nearest patch per pixel, and adds each pixel's
//! delta form factor ([`weights`]) to that patch's entry of a row: the point-to-area form
//! factors `F_{dA→j}` seen from the eye. [`compute_hemicube`] turns that into the matrix
//! `F_ij` by averaging hemicubes at sample points over each patch.
//!
//! The known errors of the method are kept visible, not hidden: aliasing of patch edges on
//! the pixel grid, visibility decided at a few points only, and (with
//! [`Weighting::Uniform`]) the radiosity note's unweighted pixel count.

mod estimator;
mod pass;
pub(crate) mod raster;
pub mod weights;

pub use estimator::HemicubeEstimator;
pub use pass::{compute_hemicube, HemicubeOptions, HemicubePass};
pub use weights::Weighting;

use glam::DVec3;

use crate::scene::Scene;
use raster::{FaceBuffer, Scratch, NO_ITEM};

/// Largest resolution accepted (the top face then has 16 M pixels).
pub const MAX_RESOLUTION: u32 = 4096;

/// Invalid hemicube settings.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum HemicubeError {
    #[error("hemicube resolution must be an even number from 2 to {MAX_RESOLUTION}, got {0}")]
    Resolution(u32),
    #[error("hemicube sample points per patch must be between 1 and {max}, got {0}", max = crate::sampling::MAX_STREAM_SAMPLES)]
    Samples(u32),
}

/// Accepts an even resolution in `2..=MAX_RESOLUTION`.
fn check_resolution(r: u32) -> Result<(), HemicubeError> {
    if (2..=MAX_RESOLUTION).contains(&r) && r.is_multiple_of(2) {
        Ok(())
    } else {
        Err(HemicubeError::Resolution(r))
    }
}

/// The five faces, in the order of [`Hemicube::weights`] and the buffers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    /// Looking along `+z` (the normal).
    Top,
    PosX,
    NegX,
    PosY,
    NegY,
}

impl Face {
    pub const ALL: [Face; 5] = [Face::Top, Face::PosX, Face::NegX, Face::PosY, Face::NegY];

    /// Face camera coordinates `(sx, sy, depth)` of a point in hemicube coordinates; side
    /// faces have `sy = z` (height above the base).
    #[inline]
    pub fn camera(self, p: DVec3) -> DVec3 {
        match self {
            Face::Top => p,
            Face::PosX => DVec3::new(p.y, p.z, p.x),
            Face::NegX => DVec3::new(p.y, p.z, -p.x),
            Face::PosY => DVec3::new(p.x, p.z, p.y),
            Face::NegY => DVec3::new(p.x, p.z, -p.y),
        }
    }
}

/// An orthonormal frame at the eye: `normal` is the hemicube's `+z`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub origin: DVec3,
    pub tangent: DVec3,
    pub bitangent: DVec3,
    pub normal: DVec3,
}

impl Frame {
    /// A right-handed frame with `+z = normal` and `+x` along `tangent` projected
    /// perpendicular to it; `None` if either is zero, not finite, or they are parallel.
    pub fn new(origin: DVec3, normal: DVec3, tangent: DVec3) -> Option<Frame> {
        let n = normal.try_normalize()?;
        let t = (tangent - n * n.dot(tangent)).try_normalize()?;
        Some(Frame {
            origin,
            tangent: t,
            bitangent: n.cross(t),
            normal: n,
        })
    }

    /// The frame turned by `angle` radians about its normal.
    pub fn rotated(&self, angle: f64) -> Frame {
        let (s, c) = libm::sincos(angle);
        Frame {
            tangent: self.tangent * c + self.bitangent * s,
            bitangent: self.bitangent * c - self.tangent * s,
            ..*self
        }
    }

    /// Hemicube coordinates of `p`.
    #[inline]
    pub fn local(&self, p: DVec3) -> DVec3 {
        let d = p - self.origin;
        DVec3::new(
            d.dot(self.tangent),
            d.dot(self.bitangent),
            d.dot(self.normal),
        )
    }
}

/// A hemicube: resolution and the weight of every pixel, computed once in f64.
#[derive(Clone, Debug)]
pub struct Hemicube {
    resolution: u32,
    weighting: Weighting,
    top: Vec<f64>,
    side: Vec<f64>,
}

impl Hemicube {
    /// A hemicube of resolution `r` (even, `2..=MAX_RESOLUTION`).
    ///
    /// # Errors
    /// [`HemicubeError::Resolution`] for an odd, zero or too large `r`.
    pub fn new(r: u32, weighting: Weighting) -> Result<Hemicube, HemicubeError> {
        check_resolution(r)?;
        let (top, side) = match weighting {
            Weighting::Delta => (weights::top_face(r), weights::side_face(r)),
            Weighting::Uniform => {
                let w = 1.0 / (3.0 * r as f64 * r as f64);
                (vec![w; (r * r) as usize], vec![w; (r * r / 2) as usize])
            }
        };
        Ok(Hemicube {
            resolution: r,
            weighting,
            top,
            side,
        })
    }

    pub fn resolution(&self) -> u32 {
        self.resolution
    }

    pub fn weighting(&self) -> Weighting {
        self.weighting
    }

    /// Pixel weights of `face`, row-major (`R × R` for the top, `R` wide by `R/2` high from
    /// the base for the sides).
    pub fn weights(&self, face: Face) -> &[f64] {
        match face {
            Face::Top => &self.top,
            _ => &self.side,
        }
    }

    /// Sum of the weights of all pixels of the five faces (1 up to rounding).
    pub fn weight_sum(&self) -> f64 {
        Face::ALL
            .iter()
            .map(|&f| self.weights(f).iter().sum::<f64>())
            .sum()
    }

    /// Empty buffers for this hemicube (reuse them across calls).
    pub fn buffers(&self) -> Buffers {
        Buffers {
            faces: Face::ALL.map(|f| FaceBuffer::new(self.resolution, f != Face::Top)),
            scratch: Scratch::default(),
        }
    }

    /// Rasterises every patch of `scene` except `skip` from `frame` and adds each visible
    /// patch's share of the hemicube to `row[j]` (`row.len() == scene.patches.len()`).
    ///
    /// Geometry closer than `near` to the eye (along a face's axis) is clipped, as is
    /// everything below the base plane `z = 0`. Patches seen from behind block but receive
    /// nothing (faces are one-sided).
    ///
    /// # Panics
    /// If `row` does not have one entry per patch.
    #[track_caller]
    pub fn accumulate(
        &self,
        scene: &Scene,
        frame: &Frame,
        skip: Option<usize>,
        near: f64,
        buffers: &mut Buffers,
        row: &mut [f64],
    ) {
        assert_eq!(row.len(), scene.patches.len(), "one row entry per patch");
        buffers.faces.iter_mut().for_each(FaceBuffer::clear);
        let mut local = Vec::new();
        let mut cam = Vec::new();
        for (j, p) in scene.patches.iter().enumerate() {
            if Some(j) == skip {
                continue;
            }
            local.clear();
            local.extend(p.vertices.iter().map(|v| frame.local(v.as_dvec3())));
            if local.iter().all(|q| q.z < 0.0) {
                continue; // below the base
            }
            let eye_side = (frame.origin - p.centroid.as_dvec3()).dot(p.normal.as_dvec3());
            let item = if eye_side > 0.0 { j as u32 } else { NO_ITEM };
            for (face, buf) in Face::ALL.iter().zip(buffers.faces.iter_mut()) {
                cam.clear();
                cam.extend(local.iter().map(|&q| face.camera(q)));
                buf.draw(&cam, item, near, &mut buffers.scratch);
            }
        }
        for (face, buf) in Face::ALL.iter().zip(&buffers.faces) {
            for (&item, &w) in buf.item.iter().zip(self.weights(*face)) {
                if item != NO_ITEM {
                    row[item as usize] += w;
                }
            }
        }
    }

    /// Point-to-patch form factors `F_{dA→j}` from `frame` for every patch (allocating).
    pub fn view(&self, scene: &Scene, frame: &Frame, skip: Option<usize>, near: f64) -> Vec<f64> {
        let mut row = vec![0.0; scene.patches.len()];
        self.accumulate(scene, frame, skip, near, &mut self.buffers(), &mut row);
        row
    }
}

/// Z-buffers and item buffers of the five faces, plus scratch space.
#[derive(Clone, Debug)]
pub struct Buffers {
    faces: [FaceBuffer; 5],
    scratch: Scratch,
}
