//! `gearsynth simulate` (under construction).

use std::path::PathBuf;

use crate::error::{Error, Result};

/// Arguments of `gearsynth simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// Config file (TOML).
    #[arg(long)]
    pub config: PathBuf,
    /// Fault spec.
    #[arg(long, default_value = "healthy")]
    pub fault: String,
    /// Duration (s).
    #[arg(long)]
    pub duration: Option<f64>,
    /// HDF5 output.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// PNG plot.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Run `gearsynth simulate`.
pub fn run(_args: &SimulateArgs) -> Result<()> {
    Err(Error::Numerical(
        "gearsynth simulate is not built yet".into(),
    ))
}
