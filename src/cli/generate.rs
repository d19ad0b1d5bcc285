//! `gearsynth generate RECIPE --out F.h5 [--threads N] [--shard I/N]`: a thin shell over
//! [`crate::dataset::generate`] with a progress bar (samples/s, ETA).
//!
//! The recipe, the shard and the output path are all checked before any simulation; bad input
//! exits with status 2 and leaves no output file. SIGINT (Ctrl-C) or SIGTERM stops the run
//! within about one run's time, removes the temporary file and exits with status 130; a second
//! signal kills at once (the temporary file may then remain).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use indicatif::{ProgressBar, ProgressStyle};

use crate::dataset::{generate, GenerateOptions, Recipe, Shard};
use crate::error::{Error, Result};
use crate::pipeline::physics_source;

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
    install_interrupt_handler();
    let summary = generate(
        &recipe,
        source.as_ref(),
        &args.out,
        &GenerateOptions {
            threads,
            shard,
            progress: Some(&progress),
            interrupt: Some(&INTERRUPTED),
        },
    );
    bar.finish_and_clear();
    let summary = summary?;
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

/// Set by the SIGINT/SIGTERM handler; polled by the dataset writer.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Signal handler: record the request and restore the default action, so that a second
/// signal terminates at once. Only async-signal-safe work (an atomic store, `signal`).
#[cfg(unix)]
extern "C" fn on_signal(sig: libc::c_int) {
    INTERRUPTED.store(true, Ordering::SeqCst);
    // SAFETY: `signal` is async-signal-safe; SIG_DFL is a valid disposition.
    unsafe {
        libc::signal(sig, libc::SIG_DFL);
    }
}

/// Route SIGINT and SIGTERM to [`on_signal`] for the rest of the process.
fn install_interrupt_handler() {
    #[cfg(unix)]
    // SAFETY: `on_signal` only does async-signal-safe work; the handler stays valid for the
    // life of the process (a static function).
    unsafe {
        let h = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::signal(libc::SIGINT, h);
        libc::signal(libc::SIGTERM, h);
    }
    #[cfg(not(unix))]
    let _ = &INTERRUPTED;
}
