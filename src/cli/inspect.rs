//! `gearsynth inspect F.h5 [--json] [--verify]`: summary (samples, channels, length, sampling
//! rate, class balance per split) and the overlap audit; with `--verify`, also read every chunk
//! of every dataset and cross-check labels, runs and splits
//! ([`crate::dataset::inspect::verify`]). A failed audit or verification exits with status 3
//! (an [`Error::AuditFailed`]); a file that cannot be opened is bad input (status 2).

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
    /// Read every chunk (Fletcher-32 checksums) and check labels, runs and splits for
    /// consistency.
    #[arg(long)]
    pub verify: bool,
}

/// Run `gearsynth inspect`.
pub fn run(args: &InspectArgs) -> Result<()> {
    let report = crate::dataset::inspect::inspect(&args.file)?;
    let verified = if args.verify {
        Some(crate::dataset::inspect::verify(&args.file)?)
    } else {
        None
    };
    if args.json {
        let mut v =
            serde_json::to_value(&report).map_err(|e| Error::Numerical(format!("JSON: {e}")))?;
        v["audit_ok"] = serde_json::Value::Bool(report.audit_ok());
        if let Some(r) = &verified {
            v["verify"] =
                serde_json::to_value(r).map_err(|e| Error::Numerical(format!("JSON: {e}")))?;
            v["verify_ok"] = serde_json::Value::Bool(r.problems.is_empty());
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(|e| Error::Numerical(format!("JSON: {e}")))?
        );
    } else {
        print!("{}", report.text());
        if let Some(r) = &verified {
            print!("{}", r.text());
        }
    }
    let mut problems = report.problems.clone();
    if let Some(r) = &verified {
        problems.extend(r.problems.iter().cloned());
    }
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
