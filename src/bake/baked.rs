//! A finished bake, whichever method made it: the image and the radiosity per patch every
//! bake has, and what the full matrix or the hierarchy did besides.

use super::choice::MethodChoice;
use super::config::BakeConfig;
use super::outputs::{BakeFiles, LeafTable};
use super::run::{max_residual, Covered, StageSeconds};
use crate::formfactor::FormFactorStats;
use crate::hierarchical::{MemoryEstimate, Settings, Solution};
use crate::render::{Camera, Frame, Shading};
use crate::scene::Scene;
use crate::solve::{RgbSolution, RowSumViolation};

/// A finished bake: everything the outputs and the summary need.
pub struct Baked {
    /// The patches the results are per: the full matrix's patches, or the hierarchy's input
    /// faces (the roots of its element trees).
    pub scene: Scene,
    pub camera: Camera,
    pub frame: Frame,
    /// The EXR header's `radiosity/*` attributes (also the glTF's extras).
    pub attributes: Vec<(String, String)>,
    /// Radiosity per patch of `scene` (for the full matrix, the solution or its first
    /// `bounces + 1` terms; for the hierarchy, the area-weighted average of a face's leaves).
    pub b: Vec<[f64; 3]>,
    pub render_seconds: f64,
    /// The method chosen and why, when the configuration named none.
    pub choice: Option<MethodChoice>,
    /// What the method did.
    pub run: MethodRun,
}

/// What one method of a bake did.
pub enum MethodRun {
    Matrix(MatrixRun),
    Hierarchy(HierarchyRun),
}

/// What a full-matrix bake did besides its image and radiosity.
pub struct MatrixRun {
    pub form_factors: FormFactorStats,
    /// Rows of `F` summing above 1 by more than 4 error bars.
    pub row_sum_violations: Vec<RowSumViolation>,
    pub solution: RgbSolution,
    /// The error bar of `b` per patch, when a layer or file needs it.
    pub stderr: Option<Vec<[f64; 3]>>,
    /// Whether that error bar comes from the entries' replicates (else from entries taken as
    /// independent: the hemicube has no replicates).
    pub stderr_from_replicates: bool,
    pub seconds: StageSeconds,
    /// What [`super::uncover`] found.
    pub covered: Covered,
}

/// What a hierarchical bake did besides its image and radiosity.
pub struct HierarchyRun {
    /// The leaf elements as a scene, and their radiosity.
    pub leaves: Scene,
    pub leaf_b: Vec<[f64; 3]>,
    /// The residual passes and the error bars they gave, if they ran.
    pub residual: Option<Box<ResidualRun>>,
    /// The hierarchy's settings as run.
    pub settings: Settings,
    pub solution: Solution,
    /// The memory estimated before refinement.
    pub estimate: MemoryEstimate,
    /// Seconds to load the scene, build its Embree scene and choose the camera.
    pub load_seconds: f64,
}

/// What the residual passes of a hierarchical bake found.
pub struct ResidualRun {
    /// The error bar of the leaves' radiosity.
    pub leaf_bar: Vec<[f64; 3]>,
    /// The same per input face (the area-weighted mean of its leaves' bars).
    pub face_bar: Vec<[f64; 3]>,
    /// Passes run, the measured contraction of the last correction, seconds.
    pub passes: usize,
    pub contraction: f64,
    pub seconds: f64,
}

impl Baked {
    /// The full matrix's run, if that is the method that ran.
    pub fn matrix(&self) -> Option<&MatrixRun> {
        match &self.run {
            MethodRun::Matrix(m) => Some(m),
            MethodRun::Hierarchy(_) => None,
        }
    }

    /// The hierarchy's run, if that is the method that ran.
    pub fn hierarchy(&self) -> Option<&HierarchyRun> {
        match &self.run {
            MethodRun::Hierarchy(h) => Some(h),
            MethodRun::Matrix(_) => None,
        }
    }

    /// The largest true residual of the full matrix's channels (the hierarchy's solve
    /// alternates with its refinement and is measured by its links' error instead).
    pub fn residual(&self) -> Option<f64> {
        self.matrix().map(|m| max_residual(&m.solution))
    }

    /// The files of this bake of `config`, for [`super::write_outputs`]. A hierarchy's glTF
    /// holds its leaf elements, shaded as the image is.
    pub fn files<'a>(&'a self, config: &BakeConfig) -> BakeFiles<'a> {
        let (stderr, leaves, mesh) = match &self.run {
            MethodRun::Matrix(m) => (
                m.stderr.as_deref().unwrap_or_default(),
                None,
                (&self.scene, self.b.as_slice()),
            ),
            MethodRun::Hierarchy(h) => {
                let mesh = (&h.leaves, h.leaf_b.as_slice());
                let bars = h.residual.as_deref();
                let leaves = LeafTable {
                    leaves: &h.leaves,
                    b: &h.leaf_b,
                    stderr: bars.map_or(&[][..], |r| &r.leaf_bar),
                };
                (bars.map_or(&[][..], |r| &r.face_bar), Some(leaves), mesh)
            }
        };
        BakeFiles {
            frame: &self.frame,
            attributes: &self.attributes,
            camera: &self.camera,
            per_face: (&self.scene, &self.b, stderr),
            leaves,
            mesh,
            patch_layer: config.layers.patch,
            smooth: config.render.shading == Shading::Smooth,
        }
    }
}
