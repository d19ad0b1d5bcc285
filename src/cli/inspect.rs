//! `gearsynth inspect F.h5 [--json] [--verify] [--card [--baselines R.json]...]`: summary
//! (samples, channels, length, sampling rate, class balance per split) and the overlap audit;
//! with `--verify`, also read every chunk of every dataset and cross-check labels, runs and
//! splits ([`crate::dataset::inspect::verify`]); with `--card`, the Markdown dataset card
//! rendered from the file and the baseline results ([`crate::dataset::card`]). A failed audit or verification exits with status 3
//! (an [`Error::AuditFailed`]); a file that cannot be opened is bad input (status 2).

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Arguments of `gearsynth inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// Dataset file.
    pub file: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Read every chunk (Fletcher-32 checksums) and check labels, runs and splits for
    /// consistency.
    #[arg(long)]
    pub verify: bool,
    /// Print the Markdown dataset card rendered from the file (instead of the summary).
    #[arg(long, conflicts_with = "json")]
    pub card: bool,
    /// Baseline results (JSON written by examples/python/*_baseline*.py --json) to put on the
    /// card; each must have been measured on this file. Repeatable.
    #[arg(long, requires = "card")]
    pub baselines: Vec<PathBuf>,
}

/// The `--json` document of `inspect` (with `verify`, also of `--verify`) and the problems
/// found: what the CLI prints and the Python package's `inspect` returns.
pub fn report_json(path: &Path, verify: bool) -> Result<(serde_json::Value, Vec<String>)> {
    let report = crate::dataset::inspect::inspect(path)?;
    let verified = if verify {
        Some(crate::dataset::inspect::verify(path)?)
    } else {
        None
    };
    let json_err = |e: serde_json::Error| Error::Numerical(format!("JSON: {e}"));
    let mut v = serde_json::to_value(&report).map_err(json_err)?;
    v["audit_ok"] = serde_json::Value::Bool(report.audit_ok());
    let mut problems = report.problems.clone();
    if let Some(r) = &verified {
        v["verify"] = serde_json::to_value(r).map_err(json_err)?;
        v["verify_ok"] = serde_json::Value::Bool(r.problems.is_empty());
        problems.extend(r.problems.iter().cloned());
    }
    Ok((v, problems))
}

/// `problems` plus, with `--verify`, those of reading every chunk; the
/// verification text goes to stdout, or to stderr when stdout carries a card.
fn with_verify(
    args: &InspectArgs,
    mut problems: Vec<String>,
    to_stderr: bool,
) -> Result<Vec<String>> {
    if args.verify {
        let r = crate::dataset::inspect::verify(&args.file)?;
        if to_stderr {
            eprint!("{}", r.text());
        } else {
            print!("{}", r.text());
        }
        problems.extend(r.problems.iter().cloned());
    }
    Ok(problems)
}

/// Run `gearsynth inspect`.
pub fn run(args: &InspectArgs) -> Result<()> {
    let problems = if args.card {
        let (card, report) = crate::dataset::card::render_card(&args.file, &args.baselines)?;
        print!("{card}");
        with_verify(args, report.problems, true)?
    } else if args.json {
        let (v, problems) = report_json(&args.file, args.verify)?;
        println!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(|e| Error::Numerical(format!("JSON: {e}")))?
        );
        problems
    } else {
        let report = crate::dataset::inspect::inspect(&args.file)?;
        print!("{}", report.text());
        with_verify(args, report.problems, false)?
    };
    if problems.is_empty() {
        Ok(())
    } else {
        Err(Error::AuditFailed(format!(
            "{}: {}",
            args.file.display(),
            problems.join("; ")
        )))
    }
}
