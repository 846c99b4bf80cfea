//! `radiosity bake`: the arguments made into a [`BakeConfig`], the library's [`bake::bake`]
//! run (which chooses the method when `--method` is not given), its errors named by their
//! flags, and its summary printed (the hierarchy's in [`super::bake_hierarchical`]).

use std::sync::Mutex;

use anyhow::Result;
use indicatif::ProgressBar;

use radiosity::bake::limits::{LimitNames, PassTooLarge};
use radiosity::bake::{
    self, describe_choice, BakeConfig, BakeError, BakeMethod, Baked, CameraChoice, Gather,
    HierarchySettings, ImageDimension, Layers, MatrixRun, MethodChoice, MethodRun, Observer,
    OutputCheck, OutputPaths, PatchSize, ResidualSettings, ResultTable, SettingError,
    DEFAULT_RESIDUAL_PASSES, MAX_BOUNCE_LAYERS,
};
use radiosity::formfactor::Method;
use radiosity::render::GatherOptions;
use radiosity::scene::{Scene, SceneError};
use radiosity::solve::{ChannelSolve, IterationRecord, RgbSolution, RowSumViolation, SolverKind};

use super::args::{BakeArgs, CameraArgs, GatherArg, Layer};
use super::{hemicube, progress};

pub fn run(args: &BakeArgs) -> Result<()> {
    // Started by mpirun in a build with MPI: one rank of the distributed bake.
    #[cfg(feature = "mpi")]
    if radiosity::distributed::launched_by_mpirun() {
        gather_on_one_process(args)?;
        return super::bake_mpi::run(args);
    }
    super::out::keep_stdout_for(&output_paths(args).all());
    let config = config(args, SolverKind::GaussSeidel)?;
    let baked = bake::bake(&config, &Progress::new(args.quiet)).map_err(in_flags)?;
    super::view::report_camera(&baked.camera);
    if let Some(m) = baked.matrix() {
        warn_row_sums(&m.row_sum_violations);
    }
    bake::write_outputs(&config.outputs, &baked.files(&config))?;
    match &baked.run {
        MethodRun::Matrix(m) => print_summary(&config, &baked, m),
        MethodRun::Hierarchy(h) => super::bake_hierarchical::print_summary(&config, &baked, h),
    }
    Ok(())
}

/// Warns of the rows of F summing above 1 + 4 error bars (the first five, then the count).
pub(super) fn warn_row_sums(violations: &[RowSumViolation]) {
    for v in violations.iter().take(5) {
        eprintln!(
            "warning: patch {} row of F sums to {:.6} (> 1 by {:.1} error bars): the matrix overestimates it",
            v.row,
            v.sum,
            (v.sum - 1.0) / v.stderr.max(f64::MIN_POSITIVE)
        );
    }
    if violations.len() > 5 {
        eprintln!(
            "warning: {} rows of F sum above 1 + 4 error bars in all",
            violations.len()
        );
    }
}

/// `--gather direct|full` is for bakes on one process only.
#[cfg(feature = "mpi")]
fn gather_on_one_process(args: &BakeArgs) -> Result<()> {
    if matches!(args.gather, GatherArg::Direct | GatherArg::Full) {
        anyhow::bail!(
            "--gather needs a bake on one process, not an MPI bake (leave out --gather, or run without mpirun)"
        );
    }
    Ok(())
}

/// The bake's configuration: [`BakeConfig::new`] with what the arguments set (checked by the
/// library before any work), and `solver` where `--solver` is not given.
pub(super) fn config(args: &BakeArgs, solver: SolverKind) -> Result<BakeConfig> {
    let est = &args.estimator;
    let mut config = BakeConfig::new(&args.scene.scene, &args.out).with_seed(est.seed);
    config.method = est.method;
    config.estimator.budget =
        super::accuracy::settings(est.samples, est.seed, &est.accuracy).budget;
    if est.method == Some(BakeMethod::Matrix(Method::Hemicube)) {
        config.estimator.hemicube = hemicube::options(&args.hemicube, est.seed)?;
    }
    config.hierarchy = HierarchySettings {
        epsilon: est.epsilon,
        min_element: est.min_element,
        residual: ResidualSettings {
            // The direct gather replaces the links' direct light, which passes would add back.
            passes: est.residual_passes.map_or(
                match args.gather {
                    GatherArg::Direct => 0,
                    _ => DEFAULT_RESIDUAL_PASSES,
                },
                |n| n as usize,
            ),
            ..ResidualSettings::default()
        },
    };
    if let Some(l) = args.scene.patch_size {
        config.patch_size = PatchSize::Fixed(l);
    }
    config.limits.max_patches = args.scene.max_patches;
    config.limits.max_memory = args.scene.max_memory;
    config.reciprocity = est.accuracy.reciprocity;
    let s = &mut config.solve;
    s.solver = args.solver.unwrap_or(solver);
    (s.tol, s.abs_tol, s.max_iters) = (args.tol, args.abs_tol, args.max_iters);
    (s.start, s.bounces) = (args.start.0, args.bounces);
    config.layers = Layers {
        bounces: args.layers.contains(&Layer::Bounces),
        patch: args.layers.contains(&Layer::Patch),
        stderr: args.layers.contains(&Layer::Stderr),
    };
    config.camera = camera_choice(&args.camera);
    config.render.spp = args.spp;
    config.render.shading = args.shading.into();
    let full = GatherOptions {
        rays: args.gather_rays,
        bounce: Some(args.gather_bounce_rays),
    };
    config.gather = match args.gather {
        GatherArg::Auto => Gather::ByMethod(full),
        GatherArg::None => Gather::Off,
        GatherArg::Direct => Gather::With(GatherOptions {
            rays: args.gather_rays,
            bounce: None,
        }),
        GatherArg::Full => Gather::With(full),
    };
    config.outputs = output_paths(args);
    Ok(config)
}

/// A bake's error in the command line's words: a setting out of range is named by its flag.
pub(super) fn in_flags(e: BakeError) -> anyhow::Error {
    match e {
        BakeError::Invalid(s) => anyhow::anyhow!(setting_in_flags(&s)),
        BakeError::Estimator(e) => super::accuracy::estimator_in_flags(e),
        BakeError::TooLarge(e) => too_large_in_flags(&e),
        BakeError::Scene(e) => scene_in_flags(e),
        BakeError::Hierarchical(e) => {
            super::bake_hierarchical::hierarchy_in_flags(e, "hierarchical radiosity")
        }
        BakeError::OutputPath(OutputCheck::TableExtension { path, table }) => {
            let flag = match table {
                ResultTable::Patches => "--patches-out",
                ResultTable::Leaves => "--leaves-out",
            };
            anyhow::anyhow!("{}: {flag} must end in .json or .csv", path.display())
        }
        other => other.into(),
    }
}

/// A scene that did not load; a patch size that splits it too finely is named by its flag.
pub(super) fn scene_in_flags(e: SceneError) -> anyhow::Error {
    match e {
        SceneError::TooManyPatches { path, size, limit } => anyhow::anyhow!(
            "{}: splitting faces to patch size {size} would make more than {limit} patches: use a larger --patch-size",
            path.display()
        ),
        other => other.into(),
    }
}

/// A pass refused as too large, its limits and patch size named by their flags.
pub(super) fn too_large_in_flags(e: &PassTooLarge) -> anyhow::Error {
    anyhow::anyhow!(e.describe(&LimitNames {
        max_patches: "--max-patches",
        max_memory: "--max-memory",
        patch_size: "--patch-size",
    }))
}

/// [`SettingError`] naming the flag that set the value.
pub(super) fn setting_in_flags(s: &SettingError) -> String {
    match *s {
        SettingError::Tolerance(tol) => {
            format!("--tol must be a positive finite fraction (such as 1e-7), got {tol}")
        }
        SettingError::ToleranceNotBelowOne(tol) => format!(
            "--tol {tol} would stop before the first bounce is converged: it is a fraction of the largest emitted radiosity, use a value below 1 (such as 1e-7)"
        ),
        SettingError::AbsoluteTolerance(abs) => format!(
            "--abs-tol must be a non-negative finite radiosity (such as 0), got {abs}"
        ),
        SettingError::NoIterations => "--max-iters must be at least 1".into(),
        SettingError::TooManyBounceLayers { bounces } => format!(
            "--layers bounces with --bounces {bounces} would write {} image layers (at most {MAX_BOUNCE_LAYERS} bounces): lower --bounces, or leave out --layers bounces",
            bounces + 2
        ),
        SettingError::ImageSize { dimension, value } => {
            let flag = match dimension {
                ImageDimension::Width => "--width",
                ImageDimension::Height => "--height",
            };
            format!(
                "{flag} must be in 1..={}, got {value}",
                radiosity::render::camera::MAX_SIZE
            )
        }
        SettingError::FieldOfView(fov) => format!(
            "--fov: the vertical field of view must be between 0 and 180 degrees (exclusive), got {fov}"
        ),
        SettingError::ZeroUp => "--up must not be the zero vector".into(),
        SettingError::EyeWithoutTarget => "--eye and --target go together".into(),
        SettingError::HierarchyBounceLayers => {
            "--layers Bounces is not available with --method hierarchical (only patch)".into()
        }
        SettingError::HierarchyBounceLimit => {
            "--bounces is not available with --method hierarchical".into()
        }
        SettingError::DirectGatherWithPasses => {
            "--gather direct takes the links' direct light out of the hierarchy's leaves, which --residual-passes replace: use --gather full, or --residual-passes 0".into()
        }
        SettingError::LeavesNeedHierarchy(m) => format!(
            "--leaves-out needs --method hierarchical: --method {m} makes the full matrix, which has no leaf elements"
        ),
        SettingError::LeavesNeedHierarchyChosen(choice) => format!(
            "--leaves-out needs --method hierarchical: this bake uses the full matrix ({}), which has no leaf elements",
            why(choice)
        ),
    }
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

/// Progress bars for the form factor pass and the solve, and the scene's warnings.
pub(super) struct Progress {
    quiet: bool,
    rows: Mutex<Option<ProgressBar>>,
    solve: Mutex<Option<ProgressBar>>,
    refine: Mutex<Option<ProgressBar>>,
}

impl Progress {
    pub(super) fn new(quiet: bool) -> Progress {
        Progress {
            quiet,
            rows: Mutex::new(None),
            solve: Mutex::new(None),
            refine: Mutex::new(None),
        }
    }
}

/// The method chosen for a bake without `--method`, why, and the flag that overrides it.
fn why(choice: MethodChoice) -> String {
    let method = choice.method();
    match choice {
        MethodChoice::NeedsMatrix(_) => {
            format!("{method} (--bounces and --layers bounces need the full matrix)")
        }
        MethodChoice::ByPatches { patches, .. } => {
            let other = match method {
                BakeMethod::Hierarchical => "auto",
                BakeMethod::Matrix(_) => "hierarchical",
            };
            format!(
                "{method} ({}; --method {other} to override)",
                describe_choice(method, patches)
            )
        }
    }
}

impl Observer for Progress {
    fn method_chosen(&self, choice: &MethodChoice) {
        if !self.quiet {
            say!("method       {}", why(*choice));
        }
    }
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
    fn refine_start(&self) {
        if let Ok(mut b) = self.refine.lock() {
            let bar = progress::spinner("hierarchical", self.quiet);
            bar.set_message("refining and solving");
            *b = Some(bar);
        }
    }
    fn refine_end(&self) {
        if let Ok(Some(b)) = self.refine.lock().map(|mut b| b.take()) {
            b.finish_and_clear();
        }
    }
}

pub(super) fn print_summary(config: &BakeConfig, baked: &Baked, run: &MatrixRun) {
    let scene = &baked.scene;
    let ff = &run.form_factors;
    say!(
        "scene        {} ({} patches, {} warnings)",
        scene.name,
        scene.patches.len(),
        scene.warnings.len()
    );
    let method = config.estimator_method();
    let detail = match method {
        Method::Hemicube => config.estimator.hemicube.describe(),
        _ => format!("{} samples/pair", config.estimator.budget.samples),
    };
    say!(
        "form factors {method} ({detail}): {:.2} s, {} rays ({:.2} Mrays/s), {} nonzero, {} pairs culled",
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
    let cov = &run.covered;
    if cov.patches + cov.whole > 0 {
        say!(
            "covered      {} patches partly inside other geometry ({:.3} of {:.3} area units covered), rows divided by their open fraction; {} wholly covered: {:.2} s",
            cov.patches,
            cov.area,
            cov.total_area,
            cov.whole,
            cov.seconds
        );
    } else {
        say!(
            "covered      no patch lies inside other geometry: {:.2} s",
            cov.seconds
        );
    }
    print_solve(config, &run.solution, run.seconds.solve);
    if run.stderr.is_some() {
        say!(
            "error bars   B from the form factors' {} replicates{}: {:.3} s",
            radiosity::matrix::REPLICATES,
            if run.stderr_from_replicates {
                ""
            } else {
                " (not kept: entries taken as independent)"
            },
            run.seconds.stderr
        );
    }
    if ff.unresolved > 0 {
        say!(
            "             {} pairs with every ray blocked kept as 0 with the bound of what the rays missed",
            ff.unresolved
        );
    }
    say!(
        "render       {}x{}, {} spp, {:?} shading{}: {:.2} s",
        baked.camera.width,
        baked.camera.height,
        config.render.spp,
        config.render.shading,
        baked
            .attributes
            .iter()
            .find(|(k, _)| k == "radiosity/gather")
            .map_or(String::new(), |(_, v)| format!(", final gather ({v})")),
        baked.render_seconds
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

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::super::args::{Cli, Command};
    use super::*;

    /// `radiosity bake` with no flags is [`BakeConfig::new`]: the defaults live in the library
    /// and the command line repeats none of them differently.
    #[test]
    fn a_bake_without_flags_is_the_librarys_default_bake() {
        let cli =
            Cli::try_parse_from(["radiosity", "bake", "s.obj", "--out", "s.exr"]).expect("parses");
        let Command::Bake(args) = cli.command else {
            panic!("not a bake")
        };
        let config = config(&args, SolverKind::GaussSeidel).expect("config");
        assert_eq!(config, BakeConfig::new("s.obj", "s.exr"));
    }
}
