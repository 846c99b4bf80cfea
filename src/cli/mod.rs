//! Subcommands: parse arguments (clap), run the library, print summaries. Only this layer turns
//! errors into messages (anyhow) and exit codes.

/// `println!` for summaries: a closed or full standard output is recorded, not a panic
/// (see [`out`]).
macro_rules! say {
    ($($t:tt)*) => {
        $crate::cli::out::line(format_args!($($t)*))
    };
}

mod accuracy;
mod args;
mod bake;
mod bake_hierarchical;
#[cfg(feature = "mpi")]
mod bake_mpi;
mod bench;
mod compare;
mod compare_sweep;
mod formfactors;
#[cfg(feature = "mpi")]
mod formfactors_mpi;
mod generate;
mod hemicube;
mod out;
mod pathtrace;
mod progress;
mod report;
mod stress;
mod verify;
mod view;
mod view3d;

use anyhow::{Context, Result};
use clap::Parser;

use args::{Cli, Command};

/// Whether `e` was printed where it happened (an MPI rank prints before the job is torn down).
pub fn already_reported(e: &anyhow::Error) -> bool {
    #[cfg(feature = "mpi")]
    if e.downcast_ref::<formfactors_mpi::Reported>().is_some() {
        return true;
    }
    let _ = e;
    false
}

/// Parses the command line and runs the chosen subcommand; then standard output must have
/// taken every line (a closed pipe is [`std::io::ErrorKind::BrokenPipe`]).
pub fn run() -> Result<()> {
    run_command()?;
    out::finish().map_err(|e| anyhow::Error::new(e).context("writing to standard output"))
}

fn run_command() -> Result<()> {
    let cli = Cli::parse();
    radiosity::output::remove_temporaries_on_signals()
        .context("installing the SIGINT/SIGTERM handler")?;
    match cli.command {
        Command::Formfactors(a) => formfactors::run(&a),
        Command::Bake(a) => bake::run(&a),
        Command::Generate(a) => generate::run(&a),
        Command::Bench(a) => bench::run(&a),
        Command::Compare(a) => compare::run(&a),
        Command::Stress(a) => stress::run(&a),
        Command::Report(a) => report::run(&a),
        Command::Pathtrace(a) => pathtrace::run(&a),
        Command::Verify(a) => verify::run(&a),
        Command::Version => {
            say!("radiosity {}", env!("CARGO_PKG_VERSION"));
            say!("embree: {}", env!("RADIOSITY_EMBREE_SOURCE"));
            Ok(())
        }
    }
}
