//! The stages of a full-matrix bake, in order: scene → patches → form factors → solve →
//! render. Each is a function of the configuration and the stage before it.

use std::time::Instant;

use super::baked::{Baked, MatrixRun, MethodRun};
use super::camera::{choose_camera, describe_camera};
use super::choice::{BakeMethod, MethodChoice};
use super::config::{BakeConfig, BakeError, DEFAULT_BOUNCE_LAYERS};
use super::limits::check_pass;
use crate::formfactor::{run_pass, FormFactorStats, Method, Pass, PassOptions};
use crate::matrix::FormFactorMatrix;
use crate::raytrace::Tracer;
use crate::render::{self, Camera};
use crate::scene::{self, LoadOptions, Scene};
use crate::solve::{
    bounce_terms, row_sum_violations, solve_rgb, truncated, uncertainty_on, ChannelSolve,
    IterationRecord, RgbSolution, RowOperator, RowSumViolation, SolveParams, System,
};

/// What a caller hears while a bake runs (all no-ops by default).
pub trait Observer: Sync {
    /// The method is chosen for a configuration that names none (before any heavy work).
    fn method_chosen(&self, _choice: &MethodChoice) {}
    /// The scene is loaded and split (its warnings are worth showing now).
    fn scene_loaded(&self, _scene: &Scene) {}
    /// The form factor pass starts over `rows` rows.
    fn rows_start(&self, _rows: u64) {}
    /// One more row is done.
    fn row_done(&self) {}
    /// The form factor pass is over.
    fn rows_end(&self) {}
    /// One solver iteration of channel `channel` (0, 1, 2).
    fn solve_iteration(&self, _channel: usize, _record: &IterationRecord) {}
    /// The solve is over.
    fn solve_end(&self) {}
    /// The hierarchy's refinement and solve start (one stage: they alternate).
    fn refine_start(&self) {}
    /// The hierarchy's refinement and solve are over.
    fn refine_end(&self) {}
}

/// No one listens: `bake(&config, &())` runs silently.
impl Observer for () {}

/// Seconds per stage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageSeconds {
    pub solve: f64,
    /// The error bar of `B` from the form factors' replicates.
    pub stderr: f64,
}

/// The patches found partly inside other geometry, whose rows were divided by their open
/// fraction ([`crate::formfactor::covered`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Covered {
    /// Patches partly covered (rows rescaled).
    pub patches: usize,
    /// Patches wholly covered (left as they are: no one sees them).
    pub whole: usize,
    /// Covered area, and the scene's whole area.
    pub area: f64,
    pub total_area: f64,
    pub seconds: f64,
}

/// Measures each patch's open fraction and divides its row of `matrix` by it, so that `B` is
/// the radiosity of the part others see (see [`crate::formfactor::covered`]).
pub fn uncover(
    config: &BakeConfig,
    scene: &Scene,
    tracer: &Tracer,
    matrix: &mut crate::matrix::FormFactorMatrix,
) -> Covered {
    let start = Instant::now();
    let open = crate::formfactor::covered::covered_fractions(scene, tracer, config.estimator.seed);
    let sums: Vec<f64> = (0..matrix.n()).map(|i| matrix.row_sum(i)).collect();
    matrix.scale_rows(&crate::formfactor::covered::row_factors(&open, &sums));
    let mut c = Covered {
        total_area: scene.patches.iter().map(|p| p.area).sum(),
        ..Covered::default()
    };
    for (p, &a) in scene.patches.iter().zip(&open) {
        if a < 1.0 {
            c.area += p.area * (1.0 - a);
            if a > 0.0 {
                c.patches += 1;
            } else {
                c.whole += 1;
            }
        }
    }
    c.seconds = start.elapsed().as_secs_f64();
    c
}

/// Loads the scene with whole faces (one read of the file, whatever the method and the patch
/// size need from it).
///
/// # Errors
/// A scene that does not load.
pub fn load_whole(config: &BakeConfig) -> Result<Scene, BakeError> {
    Ok(scene::load(&config.scene, &LoadOptions::default())?)
}

/// The full matrix's patches: `whole` (from [`load_whole`]) split at the configured size,
/// refusing a pass that would not fit the limits.
///
/// # Errors
/// A patch size that is not a positive length, or a pass over the limits.
pub fn matrix_patches(config: &BakeConfig, whole: &Scene) -> Result<Scene, BakeError> {
    let patch_size = config.patch_size.resolve(whole);
    let scene = whole.split(&config.scene, patch_size)?;
    check_pass(
        &config.limits,
        &config.scene,
        scene.patches.len(),
        Some(patch_size),
    )?;
    Ok(scene)
}

/// The scene split into patches, its Embree scene and the camera: what every stage needs.
pub struct Prepared {
    pub scene: Scene,
    pub tracer: Tracer,
    pub camera: Camera,
}

/// Checks the configuration, loads the scene, splits it into the full matrix's patches,
/// builds its Embree scene and chooses the camera.
///
/// # Errors
/// The configuration's own ([`BakeConfig::validate`]), a scene that does not load or is too
/// large, a camera that does not fit the scene.
pub fn prepare(config: &BakeConfig, observer: &dyn Observer) -> Result<Prepared, BakeError> {
    config.validate()?;
    let scene = matrix_patches(config, &load_whole(config)?)?;
    prepare_patches(config, scene, observer)
}

/// [`prepare`] for the patches already made ([`matrix_patches`]).
///
/// # Errors
/// A scene Embree refuses, a camera that does not fit the scene.
pub fn prepare_patches(
    config: &BakeConfig,
    scene: Scene,
    observer: &dyn Observer,
) -> Result<Prepared, BakeError> {
    observer.scene_loaded(&scene);
    let tracer = Tracer::new(&scene)?;
    let camera = choose_camera(&config.camera, &config.scene, &scene)?;
    Ok(Prepared {
        scene,
        tracer,
        camera,
    })
}

/// Whether an output needs the error bar of `B` (the `stderr` layer, `--patches-out`).
pub fn wants_stderr(config: &BakeConfig) -> bool {
    config.layers.stderr || config.outputs.patches.is_some()
}

/// The full matrix's stages on a validated configuration and its patches: form factors,
/// solve and render (no file is written: see [`super::write_outputs`]).
///
/// # Errors
/// A scene Embree refuses, a camera that does not fit, a solve that does not converge.
pub(super) fn bake_matrix(
    config: &BakeConfig,
    scene: Scene,
    observer: &dyn Observer,
) -> Result<Baked, BakeError> {
    let prepared = prepare_patches(config, scene, observer)?;
    let want_stderr = wants_stderr(config);
    let mut pass = form_factors(
        config,
        &prepared.scene,
        &prepared.tracer,
        want_stderr,
        observer,
    )?;
    let covered = uncover(config, &prepared.scene, &prepared.tracer, &mut pass.matrix);
    let violations = row_sum_violations(&pass.matrix, 4.0);
    let mut lit = light(config, &prepared.scene, &pass.matrix, observer)?;
    if want_stderr {
        add_error_bar(
            config,
            &prepared.scene,
            &pass.matrix,
            &pass.matrix,
            &mut lit,
        );
    }
    remove_direct(config, &prepared.scene, &pass.matrix, &mut lit);
    let found = Found {
        form_factors: pass.stats,
        row_sum_violations: violations,
        covered,
    };
    Ok(finish(config, prepared, found, lit))
}

/// For the final gather (`config.gather`): replaces the `rgb` layer by what the render does
/// not gather per point. For the direct gather that is `E + ρ·H_indirect`, the radiosity
/// without the direct part the solve gave it, `B_p − ρ_p Σ_j F_pj E_j` (the same `F` the
/// solve used); for the full gather, the emission `E` alone, and the `stderr` layer is then
/// zero per patch (the render adds the bar of what it gathers). With the `stderr` layer a
/// `noise` layer is added, for the gather's sampling error. `b` and the error bar are left as
/// they are. Nothing to do without a gather, or when only emission is kept (`bounces` 0: the
/// image has no light to gather).
pub fn remove_direct(config: &BakeConfig, scene: &Scene, matrix: &FormFactorMatrix, lit: &mut Lit) {
    let Some(gather) = matrix_gather(config) else {
        return;
    };
    if config.solve.bounces == Some(0) {
        return;
    }
    let e = scene.emitted_radiosity();
    let emitters: Vec<bool> = e.iter().map(|v| v.iter().any(|&c| c != 0.0)).collect();
    let Some((_, rgb)) = lit.layers.first_mut() else {
        return;
    };
    if gather.bounce.is_some() {
        rgb.clone_from(&e);
    } else {
        for (i, (b, patch)) in rgb.iter_mut().zip(&scene.patches).enumerate() {
            let mut direct = [0.0f64; 3];
            for entry in matrix.row_entries(i) {
                let j = entry.j as usize;
                if emitters.get(j).copied().unwrap_or(false) {
                    for ch in 0..3 {
                        direct[ch] += f64::from(entry.value) * e[j][ch];
                    }
                }
            }
            for ch in 0..3 {
                b[ch] -= f64::from(patch.reflectance[ch]) * direct[ch];
            }
        }
    }
    if let Some((_, bar)) = lit.layers.iter_mut().find(|(n, _)| n == "stderr") {
        if gather.bounce.is_some() {
            bar.iter_mut().for_each(|v| *v = [0.0; 3]);
        }
        let zero = vec![[0.0; 3]; bar.len()];
        lit.layers.push(("noise".into(), zero));
    }
    lit.direct_removed = true;
}

/// Adds the error bar of `B` to `lit` (and its `stderr` layer if configured): the form
/// factors' replicates in `matrix` (this process's rows of the operator `k`) propagated
/// through the solved system. A collective when `k`'s rows are split.
pub fn add_error_bar<K: RowOperator + ?Sized>(
    config: &BakeConfig,
    scene: &Scene,
    k: &K,
    matrix: &FormFactorMatrix,
    lit: &mut Lit,
) {
    // Timed: it is what the correlation-aware bar costs over the solve.
    let start = Instant::now();
    let system = RgbSystem::new(scene, k);
    let stderr = system.map_channels_with(&lit.solution, |sys, b| uncertainty_on(sys, matrix, b));
    lit.seconds.stderr = start.elapsed().as_secs_f64();
    if config.layers.stderr {
        lit.layers.push(("stderr".into(), stderr.clone()));
    }
    lit.stderr = Some(stderr);
    lit.stderr_from_replicates = matrix.has_deviations();
}

/// The light of a solved scene: the solution, the radiosity written, the image layers.
pub struct Lit {
    pub solution: RgbSolution,
    /// Radiosity per patch: the solution, or its first `bounces + 1` terms.
    pub b: Vec<[f64; 3]>,
    /// Named per-patch layers to render, `rgb` first.
    pub layers: Vec<(String, Vec<[f64; 3]>)>,
    /// The error bar of `b` per patch, when a layer or file needs it.
    pub stderr: Option<Vec<[f64; 3]>>,
    /// Whether that error bar comes from the entries' replicates.
    pub stderr_from_replicates: bool,
    pub seconds: StageSeconds,
    /// Whether the `rgb` layer is without its direct part (`remove_direct`): the render
    /// then adds the direct light per point (the final gather).
    pub direct_removed: bool,
}

/// Solves the three channels on the operator `k` (the matrix, or this process's rows of it
/// under MPI) and derives the radiosity and layers the configuration asks for; no error bar
/// (that needs the matrix itself: see [`super::bake`]).
///
/// # Errors
/// A solve that does not converge, or a solver that cannot run on `k`.
pub fn light<K: RowOperator + ?Sized>(
    config: &BakeConfig,
    scene: &Scene,
    k: &K,
    observer: &dyn Observer,
) -> Result<Lit, BakeError> {
    let system = RgbSystem::new(scene, k);
    let (solution, solve_seconds) = solve(config, &system, observer)?;
    let b = match config.solve.bounces {
        Some(bounces) => system.map_channels(|sys| truncated(sys, bounces)),
        None => solution.b.clone(),
    };
    let mut layers: Vec<(String, Vec<[f64; 3]>)> = vec![("rgb".into(), b.clone())];
    if config.layers.bounces {
        let bounces = config.solve.bounces.unwrap_or(DEFAULT_BOUNCE_LAYERS);
        layers.extend(bounce_layers(&system, &solution, bounces));
    }
    Ok(Lit {
        solution,
        b,
        layers,
        stderr: None,
        stderr_from_replicates: false,
        direct_removed: false,
        seconds: StageSeconds {
            solve: solve_seconds,
            ..StageSeconds::default()
        },
    })
}

/// What the form factor pass found: its counts, the rows of `F` summing above 1 by more
/// than 4 error bars, the covered patches.
pub struct Found {
    pub form_factors: FormFactorStats,
    pub row_sum_violations: Vec<RowSumViolation>,
    pub covered: Covered,
}

/// Renders the layers of `lit` and describes the run: the finished bake.
/// The full matrix's final gather: the one `config` names (by default none).
fn matrix_gather(config: &BakeConfig) -> Option<render::GatherOptions> {
    config
        .gather
        .for_method(BakeMethod::Matrix(Method::default()))
}

pub fn finish(config: &BakeConfig, prepared: Prepared, found: Found, lit: Lit) -> Baked {
    let Prepared {
        scene,
        tracer,
        camera,
    } = prepared;
    let render_start = Instant::now();
    let refs: Vec<(&str, &[[f64; 3]])> = lit
        .layers
        .iter()
        .map(|(n, v)| (n.as_str(), v.as_slice()))
        .collect();
    let gather = matrix_gather(config).filter(|_| lit.direct_removed);
    let frame = match gather {
        Some(gather) => render_gathered(config, (&scene, &tracer), &camera, &refs, &gather, &lit),
        None => render::render(&scene, &tracer, &camera, &config.render, &refs),
    };
    let render_seconds = render_start.elapsed().as_secs_f64();
    let mut attributes = attributes(config, &scene, &camera, &lit.solution);
    attributes.extend(gather.as_ref().map(gather_attribute));
    Baked {
        scene,
        camera,
        frame,
        attributes,
        b: lit.b,
        render_seconds,
        choice: None,
        run: MethodRun::Matrix(MatrixRun {
            form_factors: found.form_factors,
            row_sum_violations: found.row_sum_violations,
            solution: lit.solution,
            stderr: lit.stderr,
            stderr_from_replicates: lit.stderr_from_replicates,
            seconds: lit.seconds,
            covered: found.covered,
        }),
    }
}

/// The full matrix's image with the final gather of `gather`: the direct light per point,
/// and with the full gather one bounce of `lit`'s radiosity (`B − E` per patch, with `B`'s
/// error bar when it was computed).
fn render_gathered(
    config: &BakeConfig,
    (scene, tracer): (&Scene, &Tracer),
    camera: &Camera,
    refs: &[(&str, &[[f64; 3]])],
    gather: &render::GatherOptions,
    lit: &Lit,
) -> render::Frame {
    let position = |name: &str| refs.iter().position(|(n, _)| *n == name);
    let light = render::direct::DirectLight::new(scene, gather.rays, config.render.seed);
    let e = scene.emitted_radiosity();
    let reflected: Vec<[f64; 3]> = lit
        .b
        .iter()
        .zip(&e)
        .map(|(b, e)| [0, 1, 2].map(|c| b[c] - e[c]))
        .collect();
    let bounce = gather.bounce.map(|rays| {
        render::indirect::IndirectLight::new(
            &reflected,
            // B's bar has no known sign: as a positive trend it adds linearly.
            (lit.stderr.as_deref().unwrap_or_default(), &[]),
            rays,
            config.render.seed,
        )
    });
    let plan = render::GatherPlan {
        direct: &light,
        indirect: bounce.as_ref(),
        stderr_layer: position("stderr"),
        noise_layer: position("noise"),
    };
    render::render_with(scene, tracer, camera, &config.render, refs, Some(&plan))
}

/// The form factor pass of `config` over `scene`. Rows of black patches are not needed to
/// solve for B (`b_i = e_i`): left out. Replicates are kept when `B`'s error bar is wanted
/// and the method has them (the hemicube has none).
fn form_factors(
    config: &BakeConfig,
    scene: &Scene,
    tracer: &Tracer,
    want_stderr: bool,
    observer: &dyn Observer,
) -> Result<Pass, BakeError> {
    let black: Vec<bool> = scene
        .patches
        .iter()
        .map(crate::scene::Patch::is_black)
        .collect();
    let options = PassOptions {
        reciprocity: config.reciprocity,
        skip: Some(&black),
        keep_deviations: want_stderr && config.estimator_method() != Method::Hemicube,
    };
    observer.rows_start(scene.patches.len() as u64);
    let pass = run_pass(
        scene,
        Some(tracer),
        config.estimator_method(),
        &config.estimator,
        options,
        &|| observer.row_done(),
    )?;
    observer.rows_end();
    Ok(pass)
}

/// Solves the three channels with the configured solver, each to a true residual of at most
/// `max(abs_tol, tol · ‖e‖∞)` of its own channel.
fn solve<K: RowOperator + ?Sized>(
    config: &BakeConfig,
    system: &RgbSystem<K>,
    observer: &dyn Observer,
) -> Result<(RgbSolution, f64), BakeError> {
    let s = &config.solve;
    let params = SolveParams {
        abs_tol: s.abs_tol,
        rel_tol: s.tol,
        max_iters: s.max_iters,
        start: s.start,
    };
    let solver = s.solver.solver_on::<K>();
    let start = Instant::now();
    let solution = solve_rgb(
        system.f,
        &system.area,
        &system.rho,
        &system.e,
        solver.as_ref(),
        &params,
        &mut |c, r| observer.solve_iteration(c, r),
    )
    .map_err(|source| BakeError::Solve {
        solver: s.solver,
        source,
    })?;
    observer.solve_end();
    Ok((solution, start.elapsed().as_secs_f64()))
}

/// The EXR header's description of a full-matrix run.
fn attributes(
    config: &BakeConfig,
    scene: &Scene,
    camera: &Camera,
    solution: &RgbSolution,
) -> Vec<(String, String)> {
    let est = &config.estimator;
    let method = config.estimator_method();
    let mut a = run_attributes(
        scene,
        &[
            ("method", method.to_string()),
            ("samples", est.budget.samples.to_string()),
            ("seed", est.seed.to_string()),
            ("solver", config.solve.solver.to_string()),
            ("residual", format!("{:.6e}", max_residual(solution))),
            (
                "bounces",
                config.solve.bounces.map_or("all".into(), |k| k.to_string()),
            ),
        ],
        camera,
    );
    if method == Method::Hemicube {
        a.push((
            "radiosity/hemicube".to_string(),
            config.estimator.hemicube.describe(),
        ));
    }
    a
}

/// The `radiosity/gather` attribute of a bake rendered with the final gather, for either
/// method: the shadow rays as the renderer clamps them.
pub(super) fn gather_attribute(gather: &render::GatherOptions) -> (String, String) {
    let rays = gather
        .rays
        .clamp(render::MIN_GATHER_RAYS, render::MAX_GATHER_RAYS);
    let text = match gather.bounce {
        None => format!("direct, {rays} shadow rays per emitter and camera sample"),
        Some(n) => format!(
            "full, {rays} shadow rays per emitter and {} bounce rays per camera sample",
            n.clamp(render::MIN_BOUNCE_RAYS, render::MAX_BOUNCE_RAYS)
        ),
    };
    ("radiosity/gather".to_string(), text)
}

/// The one list of a bake's `radiosity/*` attributes, for either method: the scene and its
/// patch count, then the method's own (`method`), then the camera and the units.
pub(super) fn run_attributes(
    scene: &Scene,
    method: &[(&str, String)],
    camera: &Camera,
) -> Vec<(String, String)> {
    let mut a = vec![
        ("radiosity/scene".to_string(), scene.name.clone()),
        (
            "radiosity/patches".to_string(),
            scene.patches.len().to_string(),
        ),
    ];
    a.extend(
        method
            .iter()
            .map(|(k, v)| (format!("radiosity/{k}"), v.clone())),
    );
    a.push(("radiosity/camera".to_string(), describe_camera(camera)));
    a.push((
        "radiosity/units".to_string(),
        "radiance B/pi, W m^-2 sr^-1".to_string(),
    ));
    a
}

/// Per-channel inputs of the radiosity system built from a scene and its form factors.
struct RgbSystem<'a, K: ?Sized = FormFactorMatrix> {
    f: &'a K,
    area: Vec<f64>,
    rho: Vec<[f64; 3]>,
    /// Emitted radiosity `E = π L_e`.
    e: Vec<[f64; 3]>,
}

impl<'a, K: RowOperator + ?Sized> RgbSystem<'a, K> {
    fn new(scene: &Scene, f: &'a K) -> RgbSystem<'a, K> {
        RgbSystem {
            f,
            area: scene.areas(),
            rho: scene.reflectances(),
            e: scene.emitted_radiosity(),
        }
    }

    fn channel<T>(&self, c: usize, f: impl FnOnce(&System<K>) -> T) -> T {
        let rho: Vec<f64> = self.rho.iter().map(|v| v[c]).collect();
        let e: Vec<f64> = self.e.iter().map(|v| v[c]).collect();
        f(&System::new(self.f, &self.area, &rho, &e))
    }

    /// Applies a per-channel computation and gathers the results per patch.
    fn map_channels(&self, f: impl Fn(&System<K>) -> Vec<f64>) -> Vec<[f64; 3]> {
        let ch: Vec<Vec<f64>> = (0..3).map(|c| self.channel(c, &f)).collect();
        (0..self.area.len())
            .map(|i| [ch[0][i], ch[1][i], ch[2][i]])
            .collect()
    }

    fn map_channels_with(
        &self,
        sol: &RgbSolution,
        f: impl Fn(&System<K>, &[f64]) -> Vec<f64>,
    ) -> Vec<[f64; 3]> {
        let ch: Vec<Vec<f64>> = (0..3)
            .map(|c| {
                let b: Vec<f64> = sol.b.iter().map(|v| v[c]).collect();
                self.channel(c, |s| f(s, &b))
            })
            .collect();
        (0..self.area.len())
            .map(|i| [ch[0][i], ch[1][i], ch[2][i]])
            .collect()
    }
}

/// `direct`, `bounce1` … `bounceK` and `rest` layers, which add up to the full solution.
fn bounce_layers<K: RowOperator + ?Sized>(
    system: &RgbSystem<K>,
    sol: &RgbSolution,
    k: usize,
) -> Vec<(String, Vec<[f64; 3]>)> {
    let per_channel: Vec<(Vec<Vec<f64>>, Vec<f64>)> = (0..3)
        .map(|c| {
            let b: Vec<f64> = sol.b.iter().map(|v| v[c]).collect();
            system.channel(c, |s| bounce_terms(s, k, &b))
        })
        .collect();
    let n = system.area.len();
    let mut out = Vec::new();
    for t in 0..=k {
        let name = if t == 0 {
            "direct".to_string()
        } else {
            format!("bounce{t}")
        };
        let v = (0..n)
            .map(|i| {
                [
                    per_channel[0].0[t][i],
                    per_channel[1].0[t][i],
                    per_channel[2].0[t][i],
                ]
            })
            .collect();
        out.push((name, v));
    }
    let rest = (0..n)
        .map(|i| {
            [
                per_channel[0].1[i],
                per_channel[1].1[i],
                per_channel[2].1[i],
            ]
        })
        .collect();
    out.push(("rest".to_string(), rest));
    out
}

/// The largest true residual of the channels solved (a reused channel has its source's).
pub fn max_residual(sol: &RgbSolution) -> f64 {
    sol.channels
        .iter()
        .filter_map(|c| match c {
            ChannelSolve::Solved(info) => Some(info.residual),
            ChannelSolve::ScaledFrom { .. } => None,
        })
        .fold(0.0, f64::max)
}
