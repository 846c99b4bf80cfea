//! `mpirun -n K radiosity formfactors SCENE --json F.json` (`--features mpi`): the pass
//! sharded over the job's ranks by estimated row cost, the JSON streamed out by rank 0 as it
//! receives the other ranks' rows; the file is the one a single process writes.
//!
//! Rank 0 writes (not every rank into one file): the JSON's byte offset of a row depends on
//! the printed length of every row before it, so a parallel write would need a prefix sum of
//! byte lengths and MPI-IO, while one writer streaming ~10⁷ entries a second is far from the
//! bottleneck of a pass that traces ~10⁹ rays for them.

use anyhow::{bail, Context, Result};

use mpi::traits::CommunicatorCollectives;
use radiosity::distributed::inputs::{check_same_inputs, hash_inputs};
use radiosity::distributed::operator::MpiSplit;
use radiosity::distributed::pass::{run_rank_pass, RankPass};
use radiosity::distributed::rows::{gather_rows_in_order, send_rows};
use radiosity::distributed::{agree, diagnostics, World};
use radiosity::formfactor::{
    needs_tracer, samples_per_pair, EstimatorSettings, Method, PassOptions, QuadratureOptions,
};
use radiosity::matrix::diagnostics::Reciprocity;
use radiosity::output::json::{FormFactorJson, RunInfo, TargetRecord};
use radiosity::raytrace::Tracer;
use radiosity::scene::Scene;

use super::args::FormFactorArgs;
use super::formfactors::load_scene;
use super::{accuracy, hemicube, progress};

/// An error this rank has already printed (every rank prints the failed rank's message
/// before any of them exits: `mpirun` kills the rest of the job once one rank has exited
/// non-zero, which would cut off the others' messages).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Reported(String);

/// Runs `formfactors` as one rank of the MPI job; every rank prints and returns the same
/// error if any rank fails.
pub fn run(args: &FormFactorArgs) -> Result<()> {
    collective(|world| run_rank(args, world))
}

/// Runs `rank` as this process's part of the MPI job. Every error it returns must be
/// collective (all ranks fail with the same message, [`agree`]): every rank prints it and
/// returns it as [`Reported`].
pub fn collective(rank: impl FnOnce(&World) -> Result<()>) -> Result<()> {
    let world = World::init()?;
    let result = rank(&world);
    if let Err(e) = &result {
        // Every error below is collective: all ranks are here, with the same message.
        // One write, so the ranks' lines do not interleave.
        let line = format!("error: {e:#}\n");
        let _ = std::io::Write::write_all(&mut std::io::stderr(), line.as_bytes());
        world.comm().barrier();
        drop(world);
        return Err(Reported(format!("{e:#}")).into());
    }
    result
}

fn run_rank(args: &FormFactorArgs, world: &World) -> Result<()> {
    let rank = world.rank();
    let inputs = radiosity::output::scene_files(&args.scene.scene);
    // The OBJ and its MTLs: the sidecars (`.camera.json`, `.reference*.json`) are not read
    // by this command, so a reference cache on one node only is no mismatch.
    check_same_scene(world, &args.scene.scene, &inputs, |_| false)?;
    let (scene, tracer, settings) = agree(world, set_up(args, rank, &inputs))?;
    let est = &args.estimator;
    let bar = progress::bar(
        "form factors",
        scene.patches.len() as u64,
        args.quiet || rank != 0,
    );
    let pass = run_rank_pass(
        world,
        &scene,
        tracer.as_ref(),
        est.method,
        &settings,
        PassOptions::default(),
        &|| bar.inc(1),
    )?;
    bar.finish_and_clear();
    let samples = match est.method {
        Method::Hemicube => settings.hemicube.samples,
        _ => samples_per_pair(est.method, est.samples),
    };
    let split = MpiSplit::new(world, pass.shards.clone());
    let reciprocity = diagnostics::reciprocity(&split, &pass.matrix, &scene.areas());
    let closure = diagnostics::closure(&split, &pass.matrix);
    if rank == 0 {
        print_summary(&scene, &pass, samples);
        accuracy::print_accuracy_of(
            &pass.stats,
            reciprocity.map(|v| v.sigmas),
            closure,
            &est.accuracy,
        );
    }
    if let Some(path) = &args.json {
        let run = RunInfo {
            scene: &scene.name,
            method: &est.method.to_string(),
            samples,
            seed: est.seed,
            target: est.accuracy.target_error.map(|t| TargetRecord {
                error: t.to_string(),
                min_samples: est.accuracy.min_samples,
                max_samples: est.accuracy.max_samples,
            }),
        };
        let written: Result<()> = if rank == 0 {
            radiosity::output::write_atomically::<_, std::io::Error, std::io::Error>(path, |w| {
                let mut out = FormFactorJson::begin(&mut *w, &run, &scene)?;
                gather_rows_in_order(world, &pass.matrix, &pass.shards, |i, entries| {
                    out.row(i, entries)
                })?;
                out.finish(&pass.stats).map(drop)
            })
            .with_context(|| format!("writing {}", path.display()))
        } else {
            send_rows(world, &pass.matrix, pass.shards[rank].clone()).map_err(Into::into)
        };
        agree(world, written)?;
        if rank == 0 {
            say!("wrote        {}", path.display());
        }
    }
    Ok(())
}

/// Checks that every rank has the same arguments and reads the same scene `obj`: the OBJ, its
/// MTLs, and the JSON sidecars of `inputs` that `reads_sidecar` accepts.
pub fn check_same_scene(
    world: &World,
    obj: &std::path::Path,
    inputs: &[std::path::PathBuf],
    reads_sidecar: impl Fn(&std::path::Path) -> bool,
) -> Result<()> {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let read: Vec<_> = inputs
        .iter()
        .skip(1)
        .filter(|f| f.extension().is_none_or(|e| e != "json") || reads_sidecar(f))
        .cloned()
        .collect();
    check_same_inputs(world, hash_inputs(&argv, obj, &read))?;
    Ok(())
}

/// What every rank must have before the pass: settings this mode can run, the outputs
/// checked (rank 0, which writes them), the scene and its Embree scene.
fn set_up(
    args: &FormFactorArgs,
    rank: usize,
    inputs: &[std::path::PathBuf],
) -> Result<(Scene, Option<Tracer>, EstimatorSettings)> {
    if !args.view3d.outputs().is_empty() {
        bail!("--view3d-out and --sparse-out need the whole matrix on one rank: run them without mpirun");
    }
    let est = &args.estimator;
    if est.accuracy.reciprocity == Reciprocity::Average {
        bail!("--reciprocity average needs both rows of every pair on one rank: run it without mpirun");
    }
    if rank == 0 {
        let outputs: Vec<_> = args.json.iter().cloned().collect();
        radiosity::output::check_outputs(inputs, &outputs)?;
    }
    let mut settings = EstimatorSettings {
        quadrature: QuadratureOptions::default(),
        ..accuracy::settings(est.samples, est.seed, &est.accuracy)
    };
    if est.method == Method::Hemicube {
        settings.hemicube = hemicube::options(&args.hemicube, est.seed)?;
    }
    radiosity::formfactor::check_settings(est.method, &settings)
        .map_err(super::accuracy::estimator_in_flags)?;
    let scene = load_scene(&args.scene)?;
    let tracer = match needs_tracer(est.method, &scene) {
        true => Some(Tracer::new(&scene).context("building the Embree scene")?),
        false => None,
    };
    Ok((scene, tracer, settings))
}

/// The summary lines of the single-process run that the reduced statistics give, and the
/// ranks' shards and times.
fn print_summary(scene: &Scene, pass: &RankPass, samples: u32) {
    let (s, m) = (&pass.stats, &pass.summary);
    super::formfactors::print_counts(
        scene,
        s,
        &format!("{samples} point pairs per patch pair"),
        " (slowest rank)",
    );
    say!(
        "stderr       largest {:.3e}, mean {:.3e}",
        m.max_stderr,
        m.mean_stderr()
    );
    say!(
        "row sums     min {:.6}, max {:.6}",
        m.min_row_sum,
        m.max_row_sum
    );
    print_ranks(
        &format!("{} entries, ", m.nnz),
        &pass.shards,
        &pass.rank_seconds,
        m.max_rank_bytes,
    );
}

/// The matrix's spread over the ranks (`entries` opens the line) and each rank's rows and
/// time.
pub fn print_ranks(entries: &str, shards: &[std::ops::Range<usize>], seconds: &[f64], bytes: u64) {
    let size = shards.len();
    say!(
        "matrix       {entries}distributed over {size} rank{}; largest rank {bytes} bytes",
        if size == 1 { "" } else { "s" },
    );
    for (r, (rows, secs)) in shards.iter().zip(seconds).enumerate() {
        say!(
            "rank {r:<7} rows {}..{} ({}), {secs:.3} s",
            rows.start,
            rows.end,
            rows.len()
        );
    }
}
