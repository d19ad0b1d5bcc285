//! `gearsynth inspect` (under construction).

use std::path::PathBuf;

use crate::error::{Error, Result};

/// Arguments of `gearsynth inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// Dataset file.
    pub file: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Run `gearsynth inspect`.
pub fn run(_args: &InspectArgs) -> Result<()> {
    Err(Error::Numerical(
        "gearsynth inspect is not built yet".into(),
    ))
}
