//! `gearsynth modes` (under construction).

use std::path::PathBuf;

use crate::error::{Error, Result};

/// Arguments of `gearsynth modes`.
#[derive(Debug, clap::Args)]
pub struct ModesArgs {
    /// Config file (TOML).
    #[arg(long)]
    pub config: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Run `gearsynth modes`.
pub fn run(_args: &ModesArgs) -> Result<()> {
    Err(Error::Numerical("gearsynth modes is not built yet".into()))
}
