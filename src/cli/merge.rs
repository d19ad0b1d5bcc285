//! `gearsynth merge shard*.h5 --out F.h5 [--virtual]`: concatenate shards in global run order
//! ([`crate::dataset::merge::merge`]). The output is never one of the shards (any path or link),
//! and an existing output is replaced only with `--force`.

use std::path::PathBuf;

use crate::error::Result;

/// Arguments of `gearsynth merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// Input shards (every shard of one recipe, any order).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output HDF5 file.
    #[arg(long)]
    pub out: PathBuf,
    /// Store the signals as HDF5 virtual datasets over the shards (no copy; the shards must
    /// stay in place). Labels, metadata, features and splits are copied.
    #[arg(long = "virtual")]
    pub virtual_signals: bool,
    /// Replace an existing output file (never one of the shards).
    #[arg(long)]
    pub force: bool,
}

/// Run `gearsynth merge`.
pub fn run(args: &MergeArgs) -> Result<()> {
    let inputs: Vec<&std::path::Path> = args.inputs.iter().map(|p| p.as_path()).collect();
    crate::outfile::check_outputs(
        &[crate::outfile::Output {
            flag: "--out",
            path: &args.out,
        }],
        &inputs,
        args.force,
    )?;
    let s = crate::dataset::merge::merge(&args.inputs, &args.out, args.virtual_signals)?;
    eprintln!(
        "gearsynth: wrote {} ({} samples from {} runs{})",
        args.out.display(),
        s.samples,
        s.runs,
        if s.virtual_signals {
            ", virtual signals"
        } else {
            ""
        }
    );
    Ok(())
}
