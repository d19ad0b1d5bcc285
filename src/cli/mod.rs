//! Command-line interface (the README's "Commands"). Each subcommand lives in its own file and
//! is a thin shell over library stages; this file parses and dispatches, and maps errors to
//! exit statuses: 0 success, 2 bad input (clap usage errors included; unwritable or full
//! outputs too), 3 a dataset that `inspect` read but whose audit failed, 130 interrupted
//! (`generate` after SIGINT/SIGTERM/SIGHUP), 1 anything else (a numerical failure, an
//! unexpected library error).

use clap::{Parser, Subcommand};

pub mod generate;
pub mod inspect;
pub mod merge;
pub mod modes;
pub mod sensor_out;
pub mod simulate;
pub mod stiffness;

/// Labelled synthetic vibration datasets of planetary gearboxes with tooth root cracks.
#[derive(Debug, Parser)]
#[command(name = "gearsynth", version, about, long_about = None)]
pub struct Cli {
    /// Subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Natural frequencies and mode types of the lumped planetary model.
    Modes(modes::ModesArgs),
    /// Angle-dependent mesh stiffness of the sun–planet and ring–planet meshes.
    Stiffness(stiffness::StiffnessArgs),
    /// Simulate one run and write its time series.
    Simulate(simulate::SimulateArgs),
    /// Generate a labelled HDF5 dataset from a recipe.
    Generate(generate::GenerateArgs),
    /// Merge dataset shards into one file.
    Merge(merge::MergeArgs),
    /// Summarise and audit a dataset file.
    Inspect(inspect::InspectArgs),
}

/// Parse the command line, run, and return the process exit status.
pub fn main() -> i32 {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Modes(a) => modes::run(a),
        Command::Stiffness(a) => stiffness::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Generate(a) => generate::run(a),
        Command::Merge(a) => merge::run(a),
        Command::Inspect(a) => inspect::run(a),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("gearsynth: error: {e}");
            exit_status(&e)
        }
    }
}

/// Exit status of an error (module doc).
pub fn exit_status(e: &crate::error::Error) -> i32 {
    use crate::error::Error;
    match e {
        Error::Input(_) => 2,
        Error::AuditFailed(_) => 3,
        Error::Interrupted(_) => 130,
        Error::Numerical(_) | Error::Io(_) | Error::Hdf5(_) => 1,
    }
}
