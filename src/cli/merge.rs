//! `gearsynth merge` (under construction).

use std::path::PathBuf;

use crate::error::{Error, Result};

/// Arguments of `gearsynth merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// Input shards.
    pub inputs: Vec<PathBuf>,
    /// Output HDF5 file.
    #[arg(long)]
    pub out: PathBuf,
}

/// Run `gearsynth merge`.
pub fn run(_args: &MergeArgs) -> Result<()> {
    Err(Error::Numerical("gearsynth merge is not built yet".into()))
}
