//! The hierarchical bake: the same configuration, camera, render and outputs as the full
//! matrix's, with links refined to `ε` instead of the form factor matrix.
//!
//! Input faces (or the patches of a [`PatchSize::Fixed`] size) are the roots of the element
//! trees. The image renders the leaf elements; the per-patch results keep their meaning (one
//! row per input face, the area-weighted average of its leaves), the leaves' results add one
//! row per leaf, and the EXR's `patch` layer holds leaf indices.

use std::time::Instant;

use super::baked::{Baked, HierarchyRun, MethodRun, ResidualRun};
use super::camera::choose_camera;
use super::choice::BakeMethod;
use super::config::{BakeConfig, BakeError, PatchSize};
use super::limits::default_max_memory;
use super::residual::{correct_leaves, face_means, Corrected, ResidualSettings};
use super::run::{gather_attribute, run_attributes, Observer};
use crate::hierarchical::{
    check_memory_estimate, default_min_element, solve_scene, HierarchicalError, Settings,
};
use crate::raytrace::Tracer;
use crate::render;
use crate::scene::Scene;

/// The hierarchy's default ε. Chosen by measurement against the path tracer on the Cornell
/// box with the full gather and two residual passes (docs/hierarchical.md, "Bake's default"):
/// at 0.2 every window is within 0.8 % of the reference, at 0.3 the short block's front is
/// 2.2 % off.
pub const DEFAULT_EPSILON: f64 = 0.2;

/// What the hierarchy needs beyond the [`BakeConfig`] (whose seed, tolerances, iteration
/// limit and memory limit it shares).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HierarchySettings {
    /// Largest error a link may carry, as a fraction of what its receiver gets
    /// ([`crate::hierarchical::Settings::epsilon`]).
    pub epsilon: f64,
    /// Elements are not split below this size (`None`: [`default_min_element`]).
    pub min_element: Option<f32>,
    /// The residual pass that gives every leaf its error bar (run for the `stderr` layer
    /// and the full final gather).
    pub residual: ResidualSettings,
}

impl Default for HierarchySettings {
    /// `ε =` [`DEFAULT_EPSILON`] (see [`crate::hierarchical::Settings::epsilon`]), elements
    /// down to the default size, [`ResidualSettings::default`] (two residual passes).
    fn default() -> Self {
        HierarchySettings {
            epsilon: DEFAULT_EPSILON,
            min_element: None,
            residual: ResidualSettings::default(),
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

    let (leaves, mut leaf_b) = solution.leaf_scene(&scene);
    let leaf_tracer = Tracer::new(&leaves).map_err(BakeError::EmbreeLeaves)?;
    let residual = &config.hierarchy.residual;
    // The bar costs a residual pass: made for the `stderr` layer (or with the passes that
    // correct the leaves anyway); the tables carry it when it is made.
    let corrected = (config.layers.stderr || residual.passes > 0).then(|| {
        correct_leaves(
            &scene,
            &solution,
            &leaves,
            &leaf_tracer,
            leaf_b.clone(),
            residual,
            settings.seed,
        )
    });
    if let Some(c) = &corrected {
        leaf_b.clone_from(&c.b);
    }
    let render_start = Instant::now();
    let frame = render_leaves(
        config,
        &scene,
        &solution,
        (&leaves, &leaf_tracer),
        &camera,
        &leaf_b,
        corrected.as_ref(),
    );
    let render_seconds = render_start.elapsed().as_secs_f64();
    drop(leaf_tracer);
    let b = match residual.passes {
        0 => solution.face_radiosity(),
        _ => face_means(&solution, &leaf_b),
    };
    let residual = corrected.map(|c| {
        let leaf_bar = c.bar();
        Box::new(ResidualRun {
            face_bar: face_means(&solution, &leaf_bar),
            leaf_bar,
            passes: c.passes,
            contraction: c.contraction,
            seconds: c.seconds,
        })
    });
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
    let gather = config.gather.for_method(BakeMethod::Hierarchical);
    attributes.extend(gather.as_ref().map(gather_attribute));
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
            residual,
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

/// Renders the leaves: flat or smooth, or with the final gather (direct light per point from
/// the input faces, and with the full gather one bounce of the leaves' light); with the
/// leaves' bar as the `stderr` layer and the gather's sampling error as `noise` when asked.
fn render_leaves(
    config: &BakeConfig,
    scene: &Scene,
    solution: &crate::hierarchical::Solution,
    (leaves, tracer): (&Scene, &Tracer),
    camera: &render::Camera,
    leaf_b: &[[f64; 3]],
    corrected: Option<&Corrected>,
) -> render::Frame {
    let leaf_bar = corrected.map(Corrected::bar);
    let stderr = leaf_bar.as_deref().filter(|_| config.layers.stderr);
    let Some(gather) = &config.gather.for_method(BakeMethod::Hierarchical) else {
        let mut layers: Vec<(&str, &[[f64; 3]])> = vec![("rgb", leaf_b)];
        layers.extend(stderr.map(|s| ("stderr", s)));
        return render::render(leaves, tracer, camera, &config.render, &layers);
    };
    let order = solution.leaves();
    let emission: Vec<[f64; 3]> = leaves
        .patches
        .iter()
        .map(|p| p.emission.map(|l| std::f64::consts::PI * f64::from(l)))
        .collect();
    let reflected: Vec<[f64; 3]> = leaf_b
        .iter()
        .zip(&emission)
        .map(|(b, e)| [0, 1, 2].map(|c| b[c] - e[c]))
        .collect();
    let zero = vec![[0.0; 3]; leaf_b.len()];
    let (main, own_bar) = match gather.bounce {
        Some(_) => (emission.clone(), zero.as_slice()),
        None => {
            let direct = solution.direct_radiosity();
            let indirect: Vec<[f64; 3]> = leaf_b
                .iter()
                .zip(&order)
                .map(|(b, &e)| [0, 1, 2].map(|c| b[c] - direct[e][c]))
                .collect();
            (indirect, stderr.unwrap_or(&zero))
        }
    };
    let mut layers: Vec<(&str, &[[f64; 3]])> = vec![("rgb", &main)];
    if stderr.is_some() {
        layers.push(("stderr", own_bar));
        layers.push(("noise", &zero));
    }
    let owner = order
        .iter()
        .map(|&e| solution.elements.items[e].face)
        .collect();
    let light =
        render::direct::DirectLight::lighting(scene, owner, gather.rays, config.render.seed);
    let bounce = gather.bounce.map(|rays| {
        render::indirect::IndirectLight::new(
            &reflected,
            corrected.map_or((&[][..], &[][..]), |c| {
                (c.trend.as_slice(), c.noise.as_slice())
            }),
            rays,
            config.render.seed,
        )
        .with_trend_noise(corrected.map_or(0.0, |c| c.contraction))
    });
    let plan = render::GatherPlan {
        direct: &light,
        indirect: bounce.as_ref(),
        stderr_layer: stderr.map(|_| 1),
        noise_layer: stderr.map(|_| 2),
    };
    render::render_with(leaves, tracer, camera, &config.render, &layers, Some(&plan))
}
