//! The hemicube pass: one row of `F` per patch from hemicubes at sample points over it.
//!
//! Row `i` is `F_ij = Σ_ρ (A_iρ/A_i) F_{iρ→j}`, the radiosity note's sub-patch sum, with the
//! hemicube standing at `S` sample points `x_ρ` over patch `i`: the centroid for `S = 1`
//! (the classic single hemicube), otherwise `S` points of a 2-D Owen-scrambled Sobol
//! sequence mapped uniformly by area, so each stands for `A_iρ/A_i = 1/S` of the patch. The
//! eye is lifted off the surface by a scale-aware offset, so patch `i` and every patch
//! coplanar with it fall below the hemicube's base and stay invisible. Optionally each
//! hemicube is turned about the normal by a random angle, which turns the grid's aliasing
//! into noise that the error bar sees.
//!
//! The error bar of an entry is the standard error of the mean across the sample points,
//! `sd/√S` (NaN for `S = 1`); for the stratified points this is an upper estimate. Each row
//! is a pure function of (scene, i, options, seed), so the matrix is bit-identical for any
//! thread count. No rays are cast (`rays = 0`); `pairs` and `culled` count exactly as the
//! Monte Carlo pass does ([`crate::formfactor::cull`]), although the hemicube needs no culling.

use std::f64::consts::PI;

use glam::DVec3;

use super::{Buffers, Frame, Hemicube, HemicubeError, Weighting};
use crate::formfactor::{Entry, FormFactorMatrix, FormFactorStats};
use crate::sampling::{sobol2, stream_seed, PolygonSampler, MAX_STREAM_SAMPLES};
use crate::scene::{Patch, Scene};

/// Settings of a hemicube pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HemicubeOptions {
    /// `R`: the top face is `R × R` pixels, each side `R × R/2` (even).
    pub resolution: u32,
    /// `S`: hemicubes per patch (`1` = one at the centroid).
    pub samples: u32,
    pub weighting: Weighting,
    /// Turn every hemicube about the normal by a random angle.
    pub rotate: bool,
    pub seed: u64,
}

impl Default for HemicubeOptions {
    fn default() -> Self {
        HemicubeOptions {
            resolution: 128,
            samples: 1,
            weighting: Weighting::Delta,
            rotate: false,
            seed: 0,
        }
    }
}

impl HemicubeOptions {
    /// One line describing the settings, e.g. `R = 128, 1 hemicube per patch (centroid),
    /// delta weights, fixed orientation`.
    pub fn describe(&self) -> String {
        let points = if self.samples == 1 {
            "1 hemicube per patch (centroid)".to_string()
        } else {
            format!("{} hemicubes per patch (stratified points)", self.samples)
        };
        format!(
            "R = {}, {points}, {} weights, {} orientation",
            self.resolution,
            self.weighting.name(),
            if self.rotate { "random" } else { "fixed" }
        )
    }

    /// Checks the settings without doing any work.
    ///
    /// # Errors
    /// A bad resolution (zero, odd, above the maximum) or zero sample points.
    pub fn validate(&self) -> Result<(), HemicubeError> {
        super::check_resolution(self.resolution)?;
        if self.samples == 0 || self.samples > MAX_STREAM_SAMPLES {
            return Err(HemicubeError::Samples(self.samples));
        }
        Ok(())
    }
}

/// Relative offset of the eye above the surface and of the near plane, times the scene's
/// size: far above f32 rounding of coordinates (~1e-7), far below any patch.
const EYE_OFFSET: f64 = 1e-5;

/// Stream counter that separates hemicube sample points from other streams of a patch.
const STREAM: u64 = 0x4845_4d49;

/// Everything the rows share: the scene, the hemicube and the samplers.
pub struct HemicubePass<'a> {
    scene: &'a Scene,
    options: HemicubeOptions,
    cube: Hemicube,
    samplers: Vec<PolygonSampler>,
    offset: f64,
}

impl<'a> HemicubePass<'a> {
    /// Prepares a pass over `scene`.
    ///
    /// # Errors
    /// Invalid `options` (see [`HemicubeOptions::validate`]).
    pub fn new(scene: &'a Scene, options: &HemicubeOptions) -> Result<Self, HemicubeError> {
        options.validate()?;
        Ok(HemicubePass {
            scene,
            options: *options,
            cube: Hemicube::new(options.resolution, options.weighting)?,
            samplers: scene
                .patches
                .iter()
                .map(|p| PolygonSampler::new(&p.vertices))
                .collect(),
            offset: EYE_OFFSET * f64::from(scene.scale()).max(f64::MIN_POSITIVE),
        })
    }

    /// Row `i`: entries sorted by column, values the mean over the sample points and
    /// stderr their standard error (NaN for one sample point).
    pub fn row(&self, i: usize, buffers: &mut Buffers) -> Vec<Entry> {
        let n = self.scene.patches.len();
        let s = self.options.samples;
        let mut view = vec![0.0; n];
        let mut mean = vec![0.0; n];
        let mut m2 = vec![0.0; n];
        for k in 0..s {
            view.fill(0.0);
            let frame = self.frame(i, k);
            self.cube
                .accumulate(self.scene, &frame, Some(i), self.offset, buffers, &mut view);
            // Welford's update of the mean and the sum of squared deviations.
            let count = f64::from(k + 1);
            for ((m, q), &x) in mean.iter_mut().zip(m2.iter_mut()).zip(&view) {
                let d = x - *m;
                *m += d / count;
                *q += d * (x - *m);
            }
        }
        let sf = f64::from(s);
        (0..n)
            .filter(|&j| mean[j] > 0.0)
            .map(|j| Entry {
                j: j as u32,
                value: mean[j] as f32,
                stderr: if s > 1 {
                    (m2[j].max(0.0) / (sf - 1.0) / sf).sqrt() as f32
                } else {
                    f32::NAN
                },
            })
            .collect()
    }

    /// Empty buffers for [`HemicubePass::row`].
    pub fn buffers(&self) -> Buffers {
        self.cube.buffers()
    }

    /// The eye points of the hemicubes over patch `i` (lifted off the surface), in order.
    pub fn eyes(&self, i: usize) -> Vec<DVec3> {
        (0..self.options.samples)
            .map(|k| self.frame(i, k).origin)
            .collect()
    }

    /// The hemicube frame of sample point `k` over patch `i`.
    fn frame(&self, i: usize, k: u32) -> Frame {
        let p = &self.scene.patches[i];
        let seed = stream_seed(self.options.seed, i as u64, STREAM, 0);
        let (point, angle) = if self.options.samples == 1 {
            let u = sobol2(0, 1, seed);
            (p.centroid, f64::from(u[0]))
        } else {
            let u = sobol2(k, 0, seed);
            (self.samplers[i].sample(u), f64::from(sobol2(k, 1, seed)[0]))
        };
        let normal = p.normal.as_dvec3();
        let origin = point.as_dvec3() + normal * self.offset;
        let base = patch_frame(p, origin);
        if self.options.rotate {
            base.rotated(2.0 * PI * angle)
        } else {
            base
        }
    }
}

/// The patch's own frame at `origin`: `+x` along its first edge, `+z` its normal.
fn patch_frame(p: &Patch, origin: DVec3) -> Frame {
    let n = p.normal.as_dvec3();
    let edge = (p.vertices[1] - p.vertices[0]).as_dvec3();
    Frame::new(origin, n, edge)
        .or_else(|| Frame::new(origin, n, n.any_orthonormal_vector()))
        .unwrap_or(Frame {
            origin,
            tangent: DVec3::X,
            bitangent: DVec3::Y,
            normal: DVec3::Z,
        })
}

/// Hemicube form factors of every row of `scene` (the pass over rows with a
/// [`super::HemicubeEstimator`]), calling `row_done` once per finished row.
///
/// # Errors
/// Invalid `options`, before any work.
pub fn compute_hemicube(
    scene: &Scene,
    options: &HemicubeOptions,
    row_done: &(dyn Fn() + Sync),
) -> Result<(FormFactorMatrix, FormFactorStats), HemicubeError> {
    let estimator = super::HemicubeEstimator::new(scene, options)?;
    Ok(crate::formfactor::compute(scene, &estimator, row_done))
}
