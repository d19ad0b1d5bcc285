//! Learnability regression, end to end: a small cut of the benchmark-v2 easy tier (90 runs,
//! exactly balanced: 30 healthy, 30 moderate, 30 severe; one 0.41 s window each, housing
//! channels only) is generated, `examples/python/baseline_classifier.py --cv 5 --json` scores
//! it, and `gearsynth inspect --card --baselines` renders the result into a card.
//!
//! What it guards: that the housing channels' features keep carrying a severe crack (a change
//! to the sensor model or the features that loses the signal fails here, not in a release), and
//! that the baseline JSON round trip works. The bound is far below the measured value so that
//! the test is about losing the signal, not about the fourth digit: measured 2026-12-24 with
//! gearsynth 0.12.0, healthy vs severe 1.000 with every feature group and 0.967 without the
//! baseline comparisons (`--exclude-groups severity`; healthy vs cracked 0.933 / 0.900; 0.7.0:
//! 1.000 / 0.950 and 0.925 / 0.908); the bound is 0.85 for both. `--nocapture` prints them.
//!
//! Needs numpy, h5py and scikit-learn in the test interpreter (see `dataset_support::python`):
//! without them a loud SKIPPED, or a failure when CI is set.

mod dataset_support;

use std::process::Command;

use dataset_support::{python, python_imports, skip_python_test};
use gearsynth::dataset::{generate, GenerateOptions, Recipe};
use gearsynth::pipeline::physics_source;

/// Balanced accuracy of the forest's 5-fold CV on `task` from a baseline JSON file.
fn cv_forest(json: &serde_json::Value, task: &str) -> f64 {
    json["results"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["task"] == task && r["model"] == "forest" && r["evaluation"] == "cv5")
        .unwrap_or_else(|| panic!("no forest cv5 result for {task}: {json}"))["balanced_accuracy"]
        .as_f64()
        .unwrap()
}

#[test]
fn housing_channels_carry_a_severe_crack_and_the_card_renders_the_baseline() {
    if let Err(why) = python_imports("h5py, numpy, sklearn") {
        skip_python_test("learnability test", &why);
        return;
    }
    let text = include_str!("../datasets/benchmark-v2-easy.toml")
        .replacen("runs = 750", "runs = 90", 1)
        .replacen("window_length = 16384", "window_length = 8192", 1)
        .replacen("settle_s = 0.1", "settle_s = 0.05", 1);
    let recipe = Recipe::parse(&text, "easy-cut.toml").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("easy-cut.h5");
    let source = physics_source(&recipe).unwrap();
    generate(
        &recipe,
        source.as_ref(),
        &file,
        &GenerateOptions {
            threads: 2,
            ..Default::default()
        },
    )
    .unwrap();

    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/python/baseline_classifier.py"
    );
    let score = |extra: &[&str], name: &str| {
        let json = dir.path().join(name);
        let res = Command::new(python())
            .arg(script)
            .arg(&file)
            .args([
                "--cv",
                "5",
                "--tasks",
                "detect,healthy_severe",
                "--trees",
                "200",
            ])
            .args(extra)
            .arg("--json")
            .arg(&json)
            .output()
            .unwrap();
        assert!(
            res.status.success(),
            "baseline_classifier failed:\n{}\n{}",
            String::from_utf8_lossy(&res.stdout),
            String::from_utf8_lossy(&res.stderr)
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        (json, v)
    };
    let (all_path, all) = score(&[], "all.json");
    let (_, bare) = score(&["--exclude-groups", "severity"], "bare.json");
    assert_eq!(all["format"], "gearsynth-baselines/1");
    assert_eq!(all["kind"], "features");
    assert!(
        bare["kind"]
            .as_str()
            .unwrap()
            .contains("no healthy baseline"),
        "{}",
        bare["kind"]
    );
    for (what, v) in [("all groups", &all), ("without severity", &bare)] {
        let hs = cv_forest(v, "healthy_severe");
        eprintln!(
            "{what}: healthy vs severe {hs:.3}, detect {:.3}",
            cv_forest(v, "detect")
        );
        assert!(hs >= 0.85, "{what}: healthy vs severe {hs} < 0.85");
    }

    let out = Command::new(env!("CARGO_BIN_EXE_gearsynth"))
        .arg("inspect")
        .arg(&file)
        .arg("--card")
        .arg("--baselines")
        .arg(&all_path)
        .output()
        .unwrap();
    let card = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{card}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(card.contains("**features** — `python examples/python/baseline_classifier.py"));
    assert!(card.contains("| healthy_severe | 5-fold CV, all runs | forest |"));
}
