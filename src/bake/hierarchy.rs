//! The hierarchical bake: the same configuration, camera, render and outputs as the full
//! matrix's, with links refined to `ε` instead of the form factor matrix.
//!
//! Input faces (or the patches of a [`PatchSize::Fixed`] size) are the roots of the element
//! trees. The image renders the leaf elements; the per-patch results keep their meaning (one
//! row per input face, the area-weighted average of its leaves), the leaves' results add one
//! row per leaf, and the EXR's `patch` layer holds leaf indices.

use std::time::Instant;

use super::camera::choose_camera;
use super::config::{BakeConfig, BakeError, PatchSize, SettingError};
use super::limits::default_max_memory;
use super::outputs::BakeFiles;
use super::run::{run_attributes, Observer};
use crate::hierarchical::{
    check_memory_estimate, default_min_element, solve_scene, HierarchicalError, MemoryEstimate,
    Settings, Solution,
};
use crate::raytrace::Tracer;
use crate::render::{self, Camera, Frame, Shading};
use crate::scene::{self, LoadOptions, Scene};

/// What the hierarchy needs beyond the [`BakeConfig`] (whose seed, tolerances, iteration
/// limit and memory limit it shares).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HierarchySettings {
    /// Largest error a link may carry, as a fraction of what its receiver gets
    /// ([`crate::hierarchical::Settings::epsilon`]).
    pub epsilon: f64,
    /// Elements are not split below this size (`None`: [`default_min_element`]).
    pub min_element: Option<f32>,
}

impl Default for HierarchySettings {
    /// `ε = 0.3` (see [`crate::hierarchical::Settings::epsilon`]), elements down to the
    /// default size.
    fn default() -> Self {
        HierarchySettings {
            epsilon: 0.3,
            min_element: None,
        }
    }
}

/// A finished hierarchical bake: everything the outputs and the summary need.
pub struct BakedHierarchy {
    /// The input faces (the trees' roots).
    pub scene: Scene,
    /// The leaf elements as a scene, and their radiosity.
    pub leaves: Scene,
    pub leaf_b: Vec<[f64; 3]>,
    /// Radiosity per input face: the area-weighted average of its leaves.
    pub face_b: Vec<[f64; 3]>,
    pub camera: Camera,
    pub frame: Frame,
    /// The EXR header's `radiosity/*` attributes (also the glTF's extras).
    pub attributes: Vec<(String, String)>,
    /// The hierarchy's settings as run.
    pub settings: Settings,
    pub solution: Solution,
    /// The memory estimated before refinement.
    pub estimate: MemoryEstimate,
    /// Seconds to load the scene, build its Embree scene and choose the camera.
    pub load_seconds: f64,
    pub render_seconds: f64,
}

impl BakedHierarchy {
    /// The files of this bake of `config`, for [`super::write_outputs`]: the glTF holds the
    /// leaf elements, shaded as the image is.
    pub fn files<'a>(&'a self, config: &BakeConfig) -> BakeFiles<'a> {
        BakeFiles {
            frame: &self.frame,
            attributes: &self.attributes,
            camera: &self.camera,
            per_face: (&self.scene, &self.face_b, &[]),
            leaves: Some((&self.leaves, &self.leaf_b)),
            mesh: (&self.leaves, &self.leaf_b),
            patch_layer: config.layers.patch,
            smooth: config.render.shading == Shading::Smooth,
        }
    }
}

impl BakeConfig {
    /// [`BakeConfig::validate`] for the hierarchy: the outputs, the solve's settings and the
    /// camera, and no layer or bounce limit the hierarchy cannot make.
    ///
    /// # Errors
    /// The first output or setting that cannot give a meaningful result.
    pub fn validate_hierarchy(&self) -> Result<(), BakeError> {
        self.outputs.check(&self.scene)?;
        self.camera.check()?;
        if self.layers.bounces {
            return Err(SettingError::HierarchyBounceLayers.into());
        }
        if self.layers.stderr {
            return Err(SettingError::HierarchyStderrLayer.into());
        }
        if self.solve.bounces.is_some() {
            return Err(SettingError::HierarchyBounceLimit.into());
        }
        self.solve.check()?;
        Ok(())
    }
}

/// Runs the hierarchical bake of `config` with `h`: validation, the scene, refinement and
/// solve, the leaves' render (no file is written: see [`super::write_outputs`]).
///
/// # Errors
/// The configuration's own ([`BakeConfig::validate_hierarchy`]), a scene that does not load,
/// a run over the memory limit, and a solve that does not converge.
pub fn bake_hierarchy(
    config: &BakeConfig,
    h: &HierarchySettings,
    observer: &dyn Observer,
) -> Result<BakedHierarchy, BakeError> {
    config.validate_hierarchy()?;
    let load_start = Instant::now();
    let patch_size = match config.patch_size {
        PatchSize::Fixed(l) => Some(l),
        PatchSize::FractionOfBounds(_) => None,
    };
    let scene = scene::load(&config.scene, &LoadOptions { patch_size })?;
    observer.scene_loaded(&scene);
    let settings = Settings {
        epsilon: h.epsilon,
        min_element: h.min_element.unwrap_or_else(|| default_min_element(&scene)),
        seed: config.estimator.seed,
        abs_tol: config.solve.abs_tol,
        rel_tol: config.solve.tol,
        max_iters: config.solve.max_iters,
        max_memory: Some(config.limits.max_memory.unwrap_or_else(default_max_memory)),
        ..Settings::for_scene(&scene)
    };
    // Refused here, before the ray tracer and the hierarchy take any memory.
    let estimate = check_memory_estimate(&scene, &settings)?;
    let tracer = Tracer::new(&scene)?;
    let camera = choose_camera(&config.camera, &config.scene, &scene)?;
    let load_seconds = load_start.elapsed().as_secs_f64();
    observer.refine_start();
    let solution = solve_scene(&scene, Some(&tracer), &settings)?;
    observer.refine_end();

    let render_start = Instant::now();
    let (leaves, leaf_b) = solution.leaf_scene(&scene);
    let leaf_tracer = Tracer::new(&leaves).map_err(BakeError::EmbreeLeaves)?;
    let frame = match &config.gather {
        Some(gather) => {
            let order = solution.leaves();
            let direct = solution.direct_radiosity();
            let indirect: Vec<[f64; 3]> = leaf_b
                .iter()
                .zip(&order)
                .map(|(b, &e)| [0, 1, 2].map(|c| b[c] - direct[e][c]))
                .collect();
            let owner = order
                .iter()
                .map(|&e| solution.elements.items[e].face)
                .collect();
            render::direct::render_gathered_by(
                &leaves,
                &leaf_tracer,
                &camera,
                &config.render,
                &[("rgb", &indirect)],
                &scene,
                owner,
                gather,
            )
        }
        None => render::render(
            &leaves,
            &leaf_tracer,
            &camera,
            &config.render,
            &[("rgb", &leaf_b)],
        ),
    };
    let render_seconds = render_start.elapsed().as_secs_f64();
    drop(leaf_tracer);
    let mut attributes = run_attributes(
        &scene,
        &[
            ("elements", leaves.patches.len().to_string()),
            ("method", "hierarchical".to_string()),
            ("epsilon", settings.epsilon.to_string()),
            ("min-element", settings.min_element.to_string()),
            ("seed", settings.seed.to_string()),
        ],
        &camera,
    );
    if let Some(gather) = &config.gather {
        attributes.push((
            "radiosity/gather".to_string(),
            format!(
                "direct, {} shadow rays per emitter and camera sample",
                gather
                    .rays
                    .clamp(render::MIN_GATHER_RAYS, render::MAX_GATHER_RAYS)
            ),
        ));
    }
    Ok(BakedHierarchy {
        face_b: solution.face_radiosity(),
        scene,
        leaves,
        leaf_b,
        camera,
        frame,
        attributes,
        settings,
        solution,
        estimate,
        load_seconds,
        render_seconds,
    })
}

impl From<HierarchicalError> for BakeError {
    fn from(e: HierarchicalError) -> BakeError {
        BakeError::Hierarchical(e)
    }
}
