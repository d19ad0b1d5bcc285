//! `gearsynth generate` (under construction).

use std::path::PathBuf;

use crate::error::{Error, Result};

/// Arguments of `gearsynth generate`.
#[derive(Debug, clap::Args)]
pub struct GenerateArgs {
    /// Recipe (TOML).
    pub recipe: PathBuf,
    /// Output HDF5 file.
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Shard I/N.
    #[arg(long)]
    pub shard: Option<String>,
}

/// Run `gearsynth generate`.
pub fn run(_args: &GenerateArgs) -> Result<()> {
    Err(Error::Numerical(
        "gearsynth generate is not built yet".into(),
    ))
}
