//! `examples/python/baseline_classifier.py` must not report a score it cannot measure: a CV over
//! a class with a single run, or a stored split whose test part holds one class, is skipped
//! (tests/python/classifier_edge_cases.py, on a small hand-made file; until gearsynth 0.12.0
//! both were printed, and written to the card JSON, as balanced accuracy 1.000, the recall of
//! the healthy class alone). The same file checks that a separable task is still scored.
//!
//! Needs numpy, h5py and scikit-learn in the test interpreter (see `dataset_support::python`):
//! without them a loud SKIPPED, or a failure when CI is set.

mod dataset_support;

use std::process::Command;

use dataset_support::{python, python_imports, skip_python_test};

#[test]
fn the_classifier_skips_what_it_cannot_score() {
    if let Err(why) = python_imports("h5py, numpy, sklearn") {
        skip_python_test("baseline classifier edge cases", &why);
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/python/classifier_edge_cases.py"
    );
    let res = Command::new(python())
        .arg(script)
        .arg(dir.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&res.stdout);
    assert!(
        res.status.success(),
        "classifier_edge_cases.py failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&res.stderr)
    );
    assert!(stdout.starts_with("OK: detect cv5"), "{stdout}");
    println!("{stdout}");
}
