//! `radiosity formfactors`: the form factor matrix of a scene, summarised and optionally as JSON.

use anyhow::{Context, Result};

use radiosity::formfactor::{needs_tracer, FormFactorMatrix, FormFactorStats, Method};
use radiosity::output::json::{write_form_factors, RunInfo};
use radiosity::raytrace::Tracer;
use radiosity::scene::{self, LoadOptions, Scene};

use super::accuracy::{print_accuracy, run_pass};
use super::args::{FormFactorArgs, PatchSize, SceneArgs};
use super::hemicube;

/// Loads the scene named by `args`, printing its warnings to stderr.
pub fn load_scene(args: &SceneArgs) -> Result<Scene> {
    load_scene_sized(args, args.patch_size.map(PatchSize::Fixed))
}

/// Loads the scene named by `args` with the given patch size, printing its warnings, and
/// refuses a full-matrix pass too large for `--max-patches` / `--max-memory`.
pub fn load_scene_sized(args: &SceneArgs, size: Option<PatchSize>) -> Result<Scene> {
    let (scene, patch_size) = load_with_size(args, size)?;
    let limits = radiosity::bake::PassLimits {
        max_patches: args.max_patches,
        max_memory: args.max_memory,
    };
    radiosity::bake::limits::check_pass(&limits, &args.scene, scene.patches.len(), patch_size)
        .map_err(|e| super::bake::too_large_in_flags(&e))?;
    Ok(scene)
}

/// [`scene::load`], a patch size that splits too finely named by its flag.
fn load(path: &std::path::Path, options: &LoadOptions) -> Result<Scene> {
    scene::load(path, options).map_err(super::bake::scene_in_flags)
}

/// The scene and the patch size it was split with.
fn load_with_size(args: &SceneArgs, size: Option<PatchSize>) -> Result<(Scene, Option<f32>)> {
    let patch_size = match size {
        None => None,
        Some(PatchSize::Fixed(l)) => Some(l),
        Some(size) => Some(size.resolve(&load(&args.scene, &LoadOptions::default())?)),
    };
    let scene = load(&args.scene, &LoadOptions { patch_size })?;
    for w in &scene.warnings {
        eprintln!("warning: {}: {w}", args.scene.display());
    }
    Ok((scene, patch_size))
}

pub fn run(args: &FormFactorArgs) -> Result<()> {
    // Started by mpirun in a build with MPI: one rank of the distributed pass.
    #[cfg(feature = "mpi")]
    if radiosity::distributed::launched_by_mpirun() {
        return super::formfactors_mpi::run(args);
    }
    let inputs = radiosity::output::scene_files(&args.scene.scene);
    let outputs: Vec<_> = args
        .json
        .iter()
        .cloned()
        .chain(args.view3d.outputs())
        .collect();
    radiosity::output::check_outputs(&inputs, &outputs)?;
    super::out::keep_stdout_for(&outputs);
    let view3d = super::view3d::plan(&args.view3d, &args.scene.scene)?;
    let est = &args.estimator;
    let hemicube = match est.method {
        Method::Hemicube => Some(hemicube::options(&args.hemicube, est.seed)?),
        _ => None,
    };
    let scene = load_scene(&args.scene)?;
    let tracer = match needs_tracer(est.method, &scene) {
        true => Some(Tracer::new(&scene).context("building the Embree scene")?),
        false => None,
    };
    let pass = run_pass(
        &scene,
        tracer.as_ref(),
        (est.method, est.samples, est.seed),
        &est.accuracy,
        (
            radiosity::formfactor::QuadratureOptions::default(),
            hemicube,
        ),
        None,
        false,
        args.quiet,
    )?;
    let line = match hemicube {
        Some(o) => hemicube::describe(&o) + " (no rays)",
        None => samples_line(pass.samples, est.samples),
    };
    let (matrix, stats, samples) = (&pass.matrix, &pass.stats, pass.samples);
    print_summary(&scene, matrix, stats, &line);
    if est.method != Method::Hemicube {
        print_accuracy(&pass, &est.accuracy);
    }
    if est.method == Method::ExactVisibility {
        say!(
            "note         exact-visibility: error bars checked on isolated obstructed pairs; on a generated city 99.6 % of entries are within 3 bars of a ray-cast reference and 33 of 17,990 beyond 5 (docs/estimators.md, large receivers among many occluders)"
        );
    }
    let run = RunInfo {
        scene: &scene.name,
        method: &est.method.to_string(),
        samples,
        seed: est.seed,
        target: est
            .accuracy
            .target_error
            .map(|t| radiosity::output::json::TargetRecord {
                error: t.to_string(),
                min_samples: est.accuracy.min_samples,
                max_samples: est.accuracy.max_samples,
            }),
    };
    let written = radiosity::output::together(|| {
        let mut written = super::view3d::write(&view3d, &args.view3d, &scene, matrix)?;
        if let Some(path) = &args.json {
            write_form_factors(path, &run, &scene, matrix, stats)
                .with_context(|| format!("writing {}", path.display()))?;
            written.push(format!("wrote        {}", path.display()));
        }
        anyhow::Ok(written)
    })?;
    for line in &written {
        say!("{line}");
    }
    Ok(())
}

/// The `samples` line of a Monte Carlo method's summary (0 samples: `analytic`).
fn samples_line(samples: u32, asked: u32) -> String {
    let note = if samples != asked && samples != 0 {
        format!(" (asked {asked}; rounded up to whole replicates)")
    } else {
        String::new()
    };
    format!("{samples} point pairs per patch pair{note}")
}

/// The summary's first lines, from the pass's counts (also as reduced over MPI ranks, where
/// `time_note` says whose time it is).
pub(super) fn print_counts(
    scene: &Scene,
    s: &FormFactorStats,
    samples_line: &str,
    time_note: &str,
) {
    say!("scene        {}", scene.name);
    say!(
        "patches      {} ({} warning{})",
        scene.patches.len(),
        scene.warnings.len(),
        if scene.warnings.len() == 1 { "" } else { "s" }
    );
    say!("samples      {samples_line}");
    say!(
        "pairs        {} considered, {} culled (behind each other's plane), {} nonzero, {} unresolved (every ray blocked: 0 with a bound)",
        s.pairs, s.culled, s.nonzero, s.unresolved
    );
    say!(
        "rays         {} cast, {:.3} Mrays/s",
        s.rays,
        s.rays_per_second() / 1e6
    );
    say!("time         {:.3} s{time_note}", s.seconds);
}

fn print_summary(scene: &Scene, m: &FormFactorMatrix, s: &FormFactorStats, samples_line: &str) {
    let n = m.n();
    let (lo, hi) = (0..n)
        .map(|i| m.row_sum(i))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    print_counts(scene, s, samples_line, "");
    say!(
        "stderr       largest {:.3e}, mean {:.3e}",
        m.max_stderr(),
        m.mean_stderr()
    );
    say!("row sums     min {lo:.6}, max {hi:.6}");
    let bytes = m.memory_bytes();
    say!(
        "matrix       {} entries, {} bytes ({:.1} bytes per entry)",
        m.nnz(),
        bytes,
        bytes as f64 / m.nnz().max(1) as f64
    );
}
