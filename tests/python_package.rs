//! The Python package (`pip install .`, see the README's "From Python"): runs its pytest suite
//! (python/tests) with this build's CLI binary, which the suite compares the package against
//! byte for byte.
//!
//! The interpreter is `$GEARSYNTH_PYTHON` if set, else the repository's `.venv/bin/python`,
//! else `python3`. When it lacks the package, pytest or h5py, or when the installed package is
//! older than the Rust or Python sources (re-run `pip install .`), the test prints a loud
//! SKIPPED and passes, unless the environment variable CI is set: then it fails. `.ci/run`
//! builds the wheel and installs it before the tests.

mod dataset_support;

use std::path::Path;
use std::process::Command;
use std::time::SystemTime;

use dataset_support::{python, skip_python_test};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Newest modification time of the files under `dir` (recursively).
fn newest(dir: &Path) -> SystemTime {
    let mut t = SystemTime::UNIX_EPOCH;
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            let m = if p.is_dir() {
                newest(&p)
            } else {
                e.metadata()
                    .and_then(|m| m.modified())
                    .unwrap_or(SystemTime::UNIX_EPOCH)
            };
            t = t.max(m);
        }
    }
    t
}

/// Ok when the installed package can be tested against these sources.
fn ready() -> Result<(), String> {
    let out = Command::new(python())
        .args([
            "-c",
            "import pytest, h5py, gearsynth._gearsynth as m; print(m.__file__)",
        ])
        .output()
        .map_err(|e| format!("{} not runnable: {e}", python()))?;
    if !out.status.success() {
        return Err(format!(
            "{} lacks pytest, h5py or the gearsynth package (pip install . pytest h5py): {}",
            python(),
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let so = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let built = std::fs::metadata(&so)
        .and_then(|m| m.modified())
        .map_err(|e| format!("cannot stat {so}: {e}"))?;
    let sources = [
        "src",
        "python/src",
        "python/gearsynth",
        "labels",
        "Cargo.toml",
    ]
    .iter()
    .map(|d| {
        let p = Path::new(ROOT).join(d);
        if p.is_dir() {
            newest(&p)
        } else {
            std::fs::metadata(&p)
                .and_then(|m| m.modified())
                .unwrap_or(SystemTime::UNIX_EPOCH)
        }
    })
    .max()
    .unwrap_or(SystemTime::UNIX_EPOCH);
    if sources > built {
        return Err(format!(
            "the installed package {so} is older than the sources: re-run `.venv/bin/pip install .`"
        ));
    }
    Ok(())
}

#[test]
fn python_package_matches_the_cli() {
    if let Err(why) = ready() {
        skip_python_test("Python package test", &why);
        return;
    }
    let out = Command::new(python())
        .args([
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "python/tests",
        ])
        .current_dir(ROOT)
        .env("GEARSYNTH_BIN", env!("CARGO_BIN_EXE_gearsynth"))
        .output()
        .expect("run pytest");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "pytest failed:\n{text}");
    assert!(text.contains(" passed"), "{text}");
    assert!(!text.contains("skipped"), "pytest skipped tests:\n{text}");
}
