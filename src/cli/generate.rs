//! `gearsynth generate RECIPE --out F.h5 [--threads N] [--shard I/N]`: a thin shell over
//! [`crate::dataset::generate()`] with a progress bar (samples/s, ETA).
//!
//! The recipe, the shard and the output path are all checked before any simulation; bad input
//! exits with status 2 and leaves no output file. An existing output is replaced only with
//! `--force`, and never when it is the recipe itself ([`crate::outfile`]). SIGINT (Ctrl-C),
//! SIGTERM or SIGHUP (the terminal closing) stops the run within about one run's time, removes
//! the temporary file and exits with status 130; a second signal kills at once (the temporary
//! file then remains until the next run on the same output removes it).

use std::path::{Path, PathBuf};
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
    /// Output HDF5 file (written as OUT.tmp-PID, renamed when complete).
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
    /// Replace an existing output file (never the recipe itself).
    #[arg(long)]
    pub force: bool,
}

/// Run `gearsynth generate`.
pub fn run(args: &GenerateArgs) -> Result<()> {
    // From the start, so that a signal during the checks below still ends in the clean path.
    install_interrupt_handler();
    let recipe = Recipe::load(&args.recipe)?;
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
    let summary = generate_file(
        &recipe,
        &FileRequest {
            recipe_path: Some(&args.recipe),
            out: &args.out,
            threads: args.threads,
            shard: args.shard.as_deref(),
            force: args.force,
        },
        Some(&progress),
        Some(&INTERRUPTED),
    );
    bar.finish_and_clear();
    let (summary, shard) = summary?;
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

/// Where and how [`generate_file`] writes.
pub struct FileRequest<'a> {
    /// The recipe's own path (never overwritten), when it came from a file.
    pub recipe_path: Option<&'a Path>,
    /// Output file.
    pub out: &'a Path,
    /// Worker threads (`None`: all cores).
    pub threads: Option<usize>,
    /// Shard `I/N`.
    pub shard: Option<&'a str>,
    /// Replace an existing output.
    pub force: bool,
}

/// `generate` with every check of the command line (threads, shard, memory, output path)
/// before any simulation: what the CLI and the Python package run. Returns the summary and
/// the shard written.
pub fn generate_file(
    recipe: &Recipe,
    req: &FileRequest<'_>,
    progress: Option<&(dyn Fn(u64, u64) + Sync)>,
    interrupt: Option<&AtomicBool>,
) -> Result<(crate::dataset::GenerateSummary, Option<Shard>)> {
    let shard = req.shard.map(Shard::parse).transpose()?;
    let threads = match req.threads {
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
    check_memory(recipe, threads)?;
    let protected: Vec<&Path> = req.recipe_path.into_iter().collect();
    crate::outfile::check_outputs(
        &[crate::outfile::Output {
            flag: "--out",
            path: req.out,
        }],
        &protected,
        req.force,
    )?;
    let source = physics_source(recipe)?;
    let summary = generate(
        recipe,
        source.as_ref(),
        req.out,
        &GenerateOptions {
            threads,
            shard,
            progress,
            interrupt,
        },
    )
    .map_err(|e| crate::outfile::write_error("--out", req.out, e))?;
    Ok((summary, shard))
}

/// Refuse a recipe whose peak-memory estimate ([`Recipe::peak_memory_bytes`]) exceeds the
/// memory available now (`MemAvailable` of /proc/meminfo; no check where it cannot be read).
fn check_memory(recipe: &Recipe, threads: usize) -> Result<()> {
    let Some(avail) = available_memory_bytes() else {
        return Ok(());
    };
    let need = recipe.peak_memory_bytes(threads);
    if need <= avail {
        return Ok(());
    }
    let per_thread = recipe.peak_memory_bytes(1) - crate::dataset::recipe::PEAK_MEMORY_BASE_BYTES;
    let fit = ((avail - crate::dataset::recipe::PEAK_MEMORY_BASE_BYTES) / per_thread).floor();
    let advice = if fit >= 1.0 {
        format!("use --threads {fit} or shorten the runs")
    } else {
        "shorten the runs (signal.window_length, windows_per_run, window_hop, settle_s)".into()
    };
    let gb = |b: f64| b / 1e9;
    Err(Error::Input(
        crate::error::InputError::new(
            "signal.window_length",
            format!(
                "a run of {} samples needs about {:.1} GB per worker thread, {:.1} GB with {} \
                 threads, but {:.1} GB of memory are available: {advice}",
                recipe.run_samples(),
                gb(per_thread),
                gb(need),
                threads.min(recipe.runs as usize),
                gb(avail)
            ),
        )
        .in_file(recipe.source_name.clone()),
    ))
}

/// `MemAvailable` of /proc/meminfo in bytes (Linux), `None` elsewhere.
fn available_memory_bytes() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// Set by the SIGINT/SIGTERM/SIGHUP handler; polled by the dataset writer.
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

/// Route SIGINT, SIGTERM and SIGHUP to [`on_signal`] for the rest of the process.
fn install_interrupt_handler() {
    #[cfg(unix)]
    // SAFETY: `on_signal` only does async-signal-safe work; the handler stays valid for the
    // life of the process (a static function).
    unsafe {
        let h = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::signal(libc::SIGINT, h);
        libc::signal(libc::SIGTERM, h);
        libc::signal(libc::SIGHUP, h);
    }
    #[cfg(not(unix))]
    let _ = &INTERRUPTED;
}
