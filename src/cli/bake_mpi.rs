//! `mpirun -n K radiosity bake SCENE --out F.exr` (`--features mpi`): the full-matrix bake
//! with its form factor pass sharded over the job's ranks and its solve distributed (Jacobi
//! by default, or CG); rank 0 renders and writes the files a single process writes.

use anyhow::{bail, Result};

use radiosity::bake::{self, BakeMethod};
use radiosity::distributed::bake::{check_distributable, NotDistributable, RankBake};
use radiosity::distributed::World;
use radiosity::formfactor::Method;
use radiosity::solve::SolverKind;

use super::args::BakeArgs;
use super::bake::{config, print_summary, warn_row_sums, Progress};
use super::formfactors_mpi::{check_same_scene, collective};

/// Runs `bake` as one rank of the MPI job; every rank prints and returns the same error if
/// any rank fails, and no file is written.
pub fn run(args: &BakeArgs) -> Result<()> {
    collective(|world| run_rank(args, world))
}

fn run_rank(args: &BakeArgs, world: &World) -> Result<()> {
    let rank = world.rank();
    let inputs = radiosity::output::scene_files(&args.scene.scene);
    // The OBJ, its MTLs and the camera sidecar (bake reads it when no --eye is given).
    let camera = radiosity::render::camera_file_beside(&args.scene.scene);
    check_same_scene(world, &args.scene.scene, &inputs, |f| f == camera)?;
    let method = radiosity::distributed::agree(world, method(args))?;
    // Settings out of range named by their flags, as a single process names them.
    let config = config(args, SolverKind::Jacobi).and_then(|mut c| {
        c.method = Some(BakeMethod::Matrix(method));
        c.validate_settings().map_err(super::bake::in_flags)?;
        check_distributable(&c).map_err(not_distributable_in_flags)?;
        Ok(c)
    });
    let config = radiosity::distributed::agree(world, config)?;
    let observer: Box<dyn bake::Observer> = match rank {
        0 => Box::new(Progress::new(args.quiet)),
        _ => Box::new(Silent),
    };
    let done = radiosity::distributed::bake::bake(world, &config, observer.as_ref())?;
    let written = match &done.baked {
        Some(baked) => {
            if let Some(m) = baked.matrix() {
                warn_row_sums(&m.row_sum_violations);
            }
            bake::write_outputs(&config.outputs, &baked.files(&config)).map_err(anyhow::Error::from)
        }
        None => Ok(()),
    };
    radiosity::distributed::agree(world, written)?;
    if let Some((baked, run)) = done.baked.as_ref().and_then(|b| Some((b, b.matrix()?))) {
        print_summary(&config, baked, run);
        print_ranks(&done);
    }
    Ok(())
}

/// What the distributed bake does not do, named by the flags that asked for it.
fn not_distributable_in_flags(e: NotDistributable) -> anyhow::Error {
    match e {
        NotDistributable::Solver(solver) => anyhow::anyhow!(
            "--solver {solver} updates one patch at a time: under mpirun use --solver jacobi or cg"
        ),
        NotDistributable::Reciprocity => anyhow::anyhow!(
            "--reciprocity average needs both rows of every pair on one rank: run it without mpirun"
        ),
    }
}

/// The full-matrix method: `--method`, or `auto` (the hierarchy is not distributed).
fn method(args: &BakeArgs) -> Result<Method> {
    Ok(match args.estimator.method {
        Some(BakeMethod::Matrix(m)) => m,
        Some(BakeMethod::Hierarchical) => {
            bail!("the hierarchical bake runs in one process: run it without mpirun, or give a full-matrix --method")
        }
        None => Method::default(),
    })
}

/// How the work and the solve's traffic were spread over the ranks.
fn print_ranks(done: &RankBake) {
    super::formfactors_mpi::print_ranks("", &done.shards, &done.rank_seconds, done.max_rank_bytes);
    say!(
        "solve comm   rank 0: {} all-gathers, {} bytes received ({} per all-gather), {} bytes sent in the transpose",
        done.gathers,
        done.gathered_bytes,
        done.gathered_bytes.checked_div(done.gathers).unwrap_or(0),
        done.exchanged_bytes
    );
}

/// The observer of the ranks other than 0: rank 0 alone reports.
struct Silent;

impl bake::Observer for Silent {}

#[cfg(test)]
mod tests {
    use super::*;

    /// The library names the solver and the reciprocity averaging in words; the command line
    /// by their flags.
    #[test]
    fn a_bake_that_cannot_be_distributed_is_named_by_its_flags_only_on_the_command_line() {
        let cases = [
            (
                NotDistributable::Solver(SolverKind::GaussSeidel),
                "--solver",
            ),
            (NotDistributable::Reciprocity, "--reciprocity average"),
        ];
        for (e, flag) in cases {
            let library = e.to_string();
            assert!(!library.contains("--"), "{library}");
            let cli = not_distributable_in_flags(e).to_string();
            assert!(cli.starts_with(flag), "{cli}");
        }
    }
}
