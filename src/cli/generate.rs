//! `gearsynth generate RECIPE --out F.h5 [--threads N] [--shard I/N]`: a thin shell over
//! [`crate::dataset::generate`] with a progress bar (samples/s, ETA).
//!
//! The recipe, the shard and the output path are all checked before any simulation; bad input
//! exits with status 2 and leaves no output file.

use std::path::PathBuf;

use indicatif::{ProgressBar, ProgressStyle};

use crate::dataset::{generate, physics_source, GenerateOptions, Recipe, Shard};
use crate::error::{Error, Result};

/// Arguments of `gearsynth generate`.
#[derive(Debug, clap::Args)]
pub struct GenerateArgs {
    /// Recipe (TOML), e.g. datasets/quickstart.toml.
    pub recipe: PathBuf,
    /// Output HDF5 file (written as <out>.tmp-<pid>, renamed when complete).
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads (default: all cores). The file is identical for any value.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write only shard I of N: the runs r with r ≡ I (mod N). Merge with `gearsynth merge`.
    #[arg(long)]
    pub shard: Option<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Run `gearsynth generate`.
pub fn run(args: &GenerateArgs) -> Result<()> {
    let recipe = Recipe::load(&args.recipe)?;
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    let threads = match args.threads {
        Some(t) => t,
        None => std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
    };
    if threads == 0 || threads > 1024 {
        return Err(Error::input(
            "--threads",
            format!("must be in [1, 1024], got {threads}"),
        ));
    }
    if let Some(s) = shard {
        if s.run_count(recipe.runs) == 0 {
            return Err(Error::input(
                "--shard",
                format!(
                    "shard {}/{} has no runs (dataset.runs = {} in {})",
                    s.index, s.count, recipe.runs, recipe.source_name
                ),
            ));
        }
    }
    crate::dataset::writer::prepare_output(&args.out)?;
    let source = physics_source(&recipe)?;
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(0)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} samples  {per_sec}  ETA {eta_precise}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let progress = |done: u64, total: u64| {
        bar.set_length(total);
        bar.set_position(done);
    };
    let summary = generate(
        &recipe,
        source.as_ref(),
        &args.out,
        &GenerateOptions {
            threads,
            shard,
            progress: Some(&progress),
        },
    )?;
    bar.finish_and_clear();
    eprintln!(
        "gearsynth: wrote {} ({} samples from {} runs{})",
        args.out.display(),
        summary.samples,
        summary.runs,
        shard
            .map(|s| format!(", shard {}/{}", s.index, s.count))
            .unwrap_or_default()
    );
    Ok(())
}
