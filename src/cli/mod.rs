//! Subcommands: parse arguments (clap), run the library, print summaries. Only this layer turns
//! errors into messages (anyhow) and exit codes.

mod accuracy;
mod args;
mod bake;
mod bench;
mod compare;
mod compare_sweep;
mod formfactors;
mod generate;
mod hemicube;
mod progress;
mod report;
mod stress;

use anyhow::{Context, Result};
use clap::Parser;

use args::{Cli, Command};

/// Parses the command line and runs the chosen subcommand.
pub fn run() -> Result<()> {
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
        Command::Version => {
            println!("radiosity {}", env!("CARGO_PKG_VERSION"));
            println!("embree: {}", env!("RADIOSITY_EMBREE_SOURCE"));
            Ok(())
        }
    }
}
