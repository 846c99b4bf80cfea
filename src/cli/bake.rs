//! `radiosity bake`: the arguments made into a [`BakeConfig`], the library's pipeline run,
//! and its summary printed.

use std::sync::Mutex;

use anyhow::{bail, Result};
use indicatif::ProgressBar;

use radiosity::bake::{
    self, BakeConfig, BakeFiles, Baked, CameraChoice, Layers, Observer, OutputPaths, PassLimits,
    PatchSize, SolveSettings,
};
use radiosity::formfactor::{EstimatorSettings, Method, QuadratureOptions};
use radiosity::render::RenderOptions;
use radiosity::scene::Scene;
use radiosity::solve::{ChannelSolve, IterationRecord, RgbSolution, SolverKind};

use super::args::{BakeArgs, BakeMethod, CameraArgs, Layer};
use super::{hemicube, progress};

/// Analytic values by the double contour integral to 1e-8 absolute: far below the noise of the
/// sampled pairs at bake's sample count.
const BAKE_QUADRATURE: QuadratureOptions = QuadratureOptions {
    rel_tol: 1e-4,
    abs_tol: 1e-8,
    max_splits: 256,
    contour: true,
};

/// Patches no longer than the longest side of the scene's bounding box divided by this,
/// unless `--patch-size` says.
pub(super) const DEFAULT_PATCH_FRACTION: f32 = 16.0;

pub fn run(args: &BakeArgs) -> Result<()> {
    // Started by mpirun in a build with MPI: one rank of the distributed bake.
    #[cfg(feature = "mpi")]
    if radiosity::distributed::launched_by_mpirun() {
        return super::bake_mpi::run(args);
    }
    super::out::keep_stdout_for(&output_paths(args).all());
    let method = match args.estimator.method {
        Some(BakeMethod::Hierarchical) => return super::bake_hierarchical::run(args),
        Some(BakeMethod::Matrix(m)) => m,
        None => {
            // Every setting is checked before the choice is made and printed (the leaf file
            // is checked once the method is known).
            let mut early = config(args, Method::default(), SolverKind::GaussSeidel)?;
            early.outputs.leaves = None;
            early.validate()?;
            let (choice, why) = super::bake_choice::choose(args)?;
            if let (BakeMethod::Matrix(_), Some(_)) = (choice, &args.leaves_out) {
                bail!("--leaves-out needs --method hierarchical: this bake uses the full matrix ({why}), which has no leaf elements");
            }
            if !args.quiet {
                say!("method       {why}");
            }
            match choice {
                BakeMethod::Hierarchical => return super::bake_hierarchical::run(args),
                BakeMethod::Matrix(m) => m,
            }
        }
    };
    let config = config(args, method, SolverKind::GaussSeidel)?;
    let baked = bake::bake(&config, &Progress::new(args.quiet))?;
    warn_row_sums(&baked);
    bake::write_outputs(&config.outputs, &files(&config, &baked))?;
    print_summary(&config, &baked);
    Ok(())
}

/// Warns of the rows of F summing above 1 + 4 error bars (the first five, then the count).
pub(super) fn warn_row_sums(baked: &Baked) {
    for v in baked.row_sum_violations.iter().take(5) {
        eprintln!(
            "warning: patch {} row of F sums to {:.6} (> 1 by {:.1} error bars): the matrix overestimates it",
            v.row,
            v.sum,
            (v.sum - 1.0) / v.stderr.max(f64::MIN_POSITIVE)
        );
    }
    if baked.row_sum_violations.len() > 5 {
        eprintln!(
            "warning: {} rows of F sum above 1 + 4 error bars in all",
            baked.row_sum_violations.len()
        );
    }
}

/// The bake's configuration from its arguments (checked by the library before any work),
/// with `solver` where `--solver` is not given.
pub(super) fn config(args: &BakeArgs, method: Method, solver: SolverKind) -> Result<BakeConfig> {
    let est = &args.estimator;
    let mut estimator = EstimatorSettings {
        quadrature: BAKE_QUADRATURE,
        ..super::accuracy::settings(est.samples, est.seed, &est.accuracy)
    };
    if method == Method::Hemicube {
        estimator.hemicube = hemicube::options(&args.hemicube, est.seed)?;
    }
    Ok(BakeConfig {
        scene: args.scene.scene.clone(),
        // One sixteenth of the longest side of the scene's bounding box unless given (about
        // 2,500 patches for the Cornell box): as fine as bake can go within a minute.
        patch_size: match args.scene.patch_size {
            Some(l) => PatchSize::Fixed(l),
            None => PatchSize::FractionOfBounds(DEFAULT_PATCH_FRACTION),
        },
        limits: PassLimits {
            max_patches: args.scene.max_patches,
            max_memory: args.scene.max_memory,
        },
        method,
        estimator,
        reciprocity: est.accuracy.reciprocity,
        solve: SolveSettings {
            solver: args.solver.unwrap_or(solver),
            tol: args.tol,
            abs_tol: args.abs_tol,
            max_iters: args.max_iters,
            start: args.start.0,
            bounces: args.bounces,
        },
        layers: Layers {
            bounces: args.layers.contains(&Layer::Bounces),
            patch: args.layers.contains(&Layer::Patch),
            stderr: args.layers.contains(&Layer::Stderr),
        },
        camera: camera_choice(&args.camera),
        render: RenderOptions {
            spp: args.spp,
            shading: args.shading.into(),
            seed: est.seed,
        },
        outputs: output_paths(args),
    })
}

/// `--out`, `--preview`, `--patches-out`, `--gltf`, `--leaves-out`.
pub(super) fn output_paths(args: &BakeArgs) -> OutputPaths {
    OutputPaths {
        exr: args.out.clone(),
        preview: args.preview.clone(),
        patches: args.patches_out.clone(),
        gltf: args.gltf.clone(),
        leaves: args.leaves_out.clone(),
    }
}

/// `--eye`, `--target`, `--up`, `--fov`, `--width`, `--height`.
pub(super) fn camera_choice(c: &CameraArgs) -> CameraChoice {
    CameraChoice {
        eye: c.eye.map(|v| v.0),
        target: c.target.map(|v| v.0),
        up: c.up.map(|v| v.0),
        fov: c.fov,
        width: c.width,
        height: c.height,
    }
}

/// The files of a full-matrix bake.
pub(super) fn files<'a>(config: &BakeConfig, baked: &'a Baked) -> BakeFiles<'a> {
    BakeFiles {
        frame: &baked.frame,
        attributes: &baked.attributes,
        camera: &baked.camera,
        per_face: (
            &baked.scene,
            &baked.b,
            baked.stderr.as_deref().unwrap_or_default(),
        ),
        leaves: None,
        mesh: (&baked.scene, &baked.b),
        patch_layer: config.layers.patch,
        smooth: config.render.shading == radiosity::render::Shading::Smooth,
    }
}

/// Progress bars for the form factor pass and the solve, and the scene's warnings.
pub(super) struct Progress {
    quiet: bool,
    rows: Mutex<Option<ProgressBar>>,
    solve: Mutex<Option<ProgressBar>>,
}

impl Progress {
    pub(super) fn new(quiet: bool) -> Progress {
        Progress {
            quiet,
            rows: Mutex::new(None),
            solve: Mutex::new(None),
        }
    }
}

impl Observer for Progress {
    fn scene_loaded(&self, scene: &Scene) {
        for w in &scene.warnings {
            eprintln!("warning: {}: {w}", scene.name);
        }
    }
    fn rows_start(&self, rows: u64) {
        if let Ok(mut b) = self.rows.lock() {
            *b = Some(progress::bar("form factors", rows, self.quiet));
        }
    }
    fn row_done(&self) {
        if let Ok(Some(b)) = self.rows.lock().as_deref() {
            b.inc(1);
        }
    }
    fn rows_end(&self) {
        if let Ok(Some(b)) = self.rows.lock().map(|mut b| b.take()) {
            b.finish_and_clear();
        }
    }
    fn solve_iteration(&self, channel: usize, r: &IterationRecord) {
        if let Ok(mut b) = self.solve.lock() {
            let bar = b.get_or_insert_with(|| progress::spinner("solve", self.quiet));
            bar.set_message(format!(
                "channel {channel} iteration {} residual {:.2e}",
                r.iteration, r.residual
            ));
        }
    }
    fn solve_end(&self) {
        if let Ok(Some(b)) = self.solve.lock().map(|mut b| b.take()) {
            b.finish_and_clear();
        }
    }
}

pub(super) fn print_summary(config: &BakeConfig, baked: &Baked) {
    let scene = &baked.scene;
    let ff = &baked.form_factors;
    say!(
        "scene        {} ({} patches, {} warnings)",
        scene.name,
        scene.patches.len(),
        scene.warnings.len()
    );
    let detail = match config.method {
        Method::Hemicube => config.estimator.hemicube.describe(),
        _ => format!("{} samples/pair", config.estimator.budget.samples),
    };
    say!(
        "form factors {} ({detail}): {:.2} s, {} rays ({:.2} Mrays/s), {} nonzero, {} pairs culled",
        config.method,
        ff.seconds,
        ff.rays,
        ff.rays_per_second() / 1e6,
        ff.nonzero,
        ff.culled
    );
    say!(
        "             {} unoccluded pairs solved without rays, {} far pairs by area sampling, {} rows skipped (black)",
        ff.unoccluded_without_rays, ff.area_sampled, ff.rows_skipped
    );
    print_solve(config, &baked.solution, baked.seconds.solve);
    if baked.stderr.is_some() {
        say!(
            "error bars   B from the form factors' {} replicates{}: {:.3} s",
            radiosity::matrix::REPLICATES,
            if baked.stderr_from_replicates {
                ""
            } else {
                " (not kept: entries taken as independent)"
            },
            baked.seconds.stderr
        );
    }
    if ff.unresolved > 0 {
        say!(
            "             {} pairs with every ray blocked kept as 0 with the bound of what the rays missed",
            ff.unresolved
        );
    }
    say!(
        "render       {}x{}, {} spp, {:?} shading: {:.2} s",
        baked.camera.width,
        baked.camera.height,
        config.render.spp,
        config.render.shading,
        baked.seconds.render
    );
    for p in config.outputs.all() {
        say!("wrote        {}", p.display());
    }
}

fn print_solve(config: &BakeConfig, sol: &RgbSolution, seconds: f64) {
    let iters: Vec<String> = sol
        .channels
        .iter()
        .map(|c| match c {
            ChannelSolve::Solved(info) => info.iterations.to_string(),
            ChannelSolve::ScaledFrom { channel, .. } => format!("reused {channel}"),
        })
        .collect();
    say!(
        "solve        {}: {} of 3 channels solved, iterations [{}], residual {:.3e}, {:.3} s",
        config.solve.solver,
        sol.solves,
        iters.join(", "),
        radiosity::bake::max_residual(sol),
        seconds
    );
    for (k, c) in sol.channels.iter().enumerate() {
        if let ChannelSolve::Solved(info) = c {
            if let Some(note) = &info.note {
                eprintln!("note: channel {k}: {note}");
            }
        }
    }
    if let Some(k) = config.solve.bounces {
        say!("bounces      light limited to {k} bounce(s)");
    }
}
