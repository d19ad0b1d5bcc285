//! `gearsynth inspect F.h5 [--json]`: summary (samples, channels, length, sampling rate, class
//! balance per split) and the overlap audit; exit status 1 when the audit fails.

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
pub fn run(args: &InspectArgs) -> Result<()> {
    let report = crate::dataset::inspect::inspect(&args.file)?;
    if args.json {
        let mut v =
            serde_json::to_value(&report).map_err(|e| Error::Numerical(format!("JSON: {e}")))?;
        v["audit_ok"] = serde_json::Value::Bool(report.audit_ok());
        println!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(|e| Error::Numerical(format!("JSON: {e}")))?
        );
    } else {
        print!("{}", report.text());
    }
    if report.audit_ok() {
        Ok(())
    } else {
        Err(Error::Numerical(format!(
            "audit of {} failed: {}",
            args.file.display(),
            report.problems.join("; ")
        )))
    }
}
