//! `gearsynth stiffness` (under construction).

use std::path::PathBuf;

use crate::error::{Error, Result};

/// Arguments of `gearsynth stiffness`.
#[derive(Debug, clap::Args)]
pub struct StiffnessArgs {
    /// Config file (TOML).
    #[arg(long)]
    pub config: PathBuf,
    /// Fault spec.
    #[arg(long, default_value = "healthy")]
    pub fault: String,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// CSV output.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// PNG plot.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Run `gearsynth stiffness`.
pub fn run(_args: &StiffnessArgs) -> Result<()> {
    Err(Error::Numerical(
        "gearsynth stiffness is not built yet".into(),
    ))
}
