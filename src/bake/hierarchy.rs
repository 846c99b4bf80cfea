//! The hierarchical bake: the same configuration, camera, render and outputs as the full
//! matrix's, with links refined to `ε` instead of the form factor matrix.
//!
//! Input faces (or the patches of a [`PatchSize::Fixed`] size) are the roots of the element
//! trees. The image renders the leaf elements; the per-patch results keep their meaning (one
//! row per input face, the area-weighted average of its leaves), the leaves' results add one
//! row per leaf, and the EXR's `patch` layer holds leaf indices.

use std::time::Instant;

use super::baked::{Baked, HierarchyRun, MethodRun};
use super::camera::choose_camera;
use super::config::{BakeConfig, BakeError, PatchSize};
use super::limits::default_max_memory;
use super::run::{gather_attribute, run_attributes, Observer};
use crate::hierarchical::{
    check_memory_estimate, default_min_element, solve_scene, HierarchicalError, Settings,
};
use crate::raytrace::Tracer;
use crate::render;
use crate::scene::Scene;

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

/// The hierarchy's stages on a validated configuration and `whole`, its scene loaded with
/// whole faces from `load_start` on: refinement and solve, the leaves' render (no file is written: see
/// [`super::write_outputs`]).
///
/// # Errors
/// A run over the memory limit, a solve that does not converge.
pub(super) fn bake_hierarchy(
    config: &BakeConfig,
    whole: Scene,
    load_start: Instant,
    observer: &dyn Observer,
) -> Result<Baked, BakeError> {
    let scene = match config.patch_size {
        PatchSize::Fixed(l) => whole.split(&config.scene, l)?,
        PatchSize::FractionOfBounds(_) => whole,
    };
    observer.scene_loaded(&scene);
    let h = &config.hierarchy;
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
    let b = solution.face_radiosity();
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
    attributes.extend(config.gather.as_ref().map(gather_attribute));
    Ok(Baked {
        scene,
        camera,
        frame,
        attributes,
        b,
        render_seconds,
        choice: None,
        run: MethodRun::Hierarchy(HierarchyRun {
            leaves,
            leaf_b,
            settings,
            solution,
            estimate,
            load_seconds,
        }),
    })
}

impl From<HierarchicalError> for BakeError {
    fn from(e: HierarchicalError) -> BakeError {
        BakeError::Hierarchical(e)
    }
}
