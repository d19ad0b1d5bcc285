//! The generate / merge / inspect command lines: exit statuses, one-line errors, no output
//! file on failure.

mod dataset_support;

use std::path::Path;
use std::process::{Command, Output};

use dataset_support::*;
use gearsynth::dataset::{generate, GenerateOptions, Shard};

fn gearsynth(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gearsynth"))
        .args(args)
        .output()
        .expect("run gearsynth")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn only_entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    v.sort();
    v
}

#[test]
fn generate_bad_input_exits_2_with_one_line_and_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let write = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let good = write("good.toml", RECIPE);
    let out = d.join("out.h5").display().to_string();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                write(
                    "unknown.toml",
                    &recipe_with("[units]\n", "[units]\ncolour = 2\n"),
                ),
                "--out".into(),
                out.clone(),
            ],
            "colour",
        ),
        (
            vec![
                write(
                    "wc.toml",
                    &recipe_with(
                        "wc_ratio = { type = \"choice\", values = [0.5, 1.0] }",
                        "wc_ratio = 1.5",
                    ),
                ),
                "--out".into(),
                out.clone(),
            ],
            "faults.wc_ratio",
        ),
        (
            vec![
                write(
                    "planets.toml",
                    &recipe_with("planets = 4\n", "planets = 7\n"),
                ),
                "--out".into(),
                out.clone(),
            ],
            "gearbox.planets",
        ),
        (
            vec![
                good.clone(),
                "--out".into(),
                out.clone(),
                "--shard".into(),
                "2/2".into(),
            ],
            "--shard",
        ),
        (
            vec![
                good.clone(),
                "--out".into(),
                out.clone(),
                "--shard".into(),
                "30/40".into(),
            ],
            "--shard",
        ),
        (
            vec![
                good.clone(),
                "--out".into(),
                out.clone(),
                "--threads".into(),
                "0".into(),
            ],
            "--threads",
        ),
        (
            vec![
                good.clone(),
                "--out".into(),
                // A folder that cannot be created: its parent is a regular file.
                d.join("good.toml/sub/x.h5").display().to_string(),
            ],
            "cannot create directory",
        ),
        (
            vec![
                d.join("nope.toml").display().to_string(),
                "--out".into(),
                out.clone(),
            ],
            "cannot read",
        ),
    ];
    for (args, needle) in cases {
        let mut a = vec!["generate"];
        a.extend(args.iter().map(|s| s.as_str()));
        let o = gearsynth(&a);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{a:?}: not one line: {e}");
        assert!(e.contains(needle), "{a:?}: {e}");
        assert!(!Path::new(&out).exists());
    }
    // The recipe error names the file.
    let o = gearsynth(&[
        "generate",
        &d.join("wc.toml").display().to_string(),
        "--out",
        &out,
    ]);
    assert!(stderr(&o).contains("wc.toml"), "{}", stderr(&o));
    let entries = only_entries(d);
    assert!(entries.iter().all(|n| n.ends_with(".toml")), "{entries:?}");
}

#[test]
fn generate_with_physics_writes_a_complete_audited_file() {
    // The shipped quickstart recipe, shrunk to 4 runs of two 1024-sample windows, through the
    // real physics pipeline; the output folder does not exist yet and is created.
    let dir = tempfile::tempdir().unwrap();
    let text = include_str!("../datasets/quickstart.toml")
        .replacen("runs = 24", "runs = 4", 1)
        .replacen("window_length = 8192", "window_length = 1024", 1)
        .replacen("settle_s = 0.1", "settle_s = 0.02", 1);
    let recipe = dir.path().join("r.toml");
    std::fs::write(&recipe, text).unwrap();
    let out = dir.path().join("out/quick.h5");
    let o = gearsynth(&[
        "generate",
        recipe.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(out.exists());
    let i = gearsynth(&["inspect", out.to_str().unwrap(), "--json"]);
    assert_eq!(i.status.code(), Some(0), "{}", stderr(&i));
    let j: serde_json::Value = serde_json::from_slice(&i.stdout).unwrap();
    assert_eq!(j["samples"].as_u64(), Some(8), "{j}");
    assert_eq!(only_entries(&dir.path().join("out")), ["quick.h5"]);
}

#[test]
fn inspect_and_merge_command_lines() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut shards = Vec::new();
    for i in 0..2 {
        let p = d.join(format!("shard-{i}.h5"));
        generate(
            &recipe(),
            &SyntheticSource::default(),
            &p,
            &GenerateOptions {
                threads: 1,
                shard: Some(Shard { index: i, count: 2 }),
                progress: None,
                interrupt: None,
            },
        )
        .unwrap();
        // HDF5 opens files without O_CLOEXEC: a child process that another test of this binary
        // spawns while this process writes the shard inherits the descriptor and its lock, and
        // `merge` below then fails with "unable to lock file" (seen once in CI). A copy is a
        // new file that no descriptor refers to.
        let copy = d.join(format!("shard-{i}-copy.h5"));
        std::fs::copy(&p, &copy).unwrap();
        shards.push(copy.display().to_string());
    }
    let full = d.join("full.h5").display().to_string();
    let o = gearsynth(&["merge", &shards[0], &shards[1], "--out", &full]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = gearsynth(&["inspect", &full]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    for needle in [
        "samples         72 (24 runs)",
        "256 samples at 20000 Hz",
        "split stratified",
        "audit           OK",
    ] {
        assert!(text.contains(needle), "missing '{needle}' in\n{text}");
    }
    let o = gearsynth(&["inspect", &full, "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("valid JSON");
    assert_eq!(v["samples"], 72);
    assert_eq!(v["audit_ok"], true);
    assert_eq!(v["channels"].as_array().unwrap().len(), 3);
    assert_eq!(v["splits"].as_array().unwrap().len(), 4);
    let o = gearsynth(&["inspect", &shards[0], "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["shard"], "0/2");
    // Virtual merge through the CLI.
    let virt = d.join("virt.h5").display().to_string();
    let o = gearsynth(&["merge", &shards[0], &shards[1], "--out", &virt, "--virtual"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(
        read_vibration(Path::new(&virt)),
        read_vibration(Path::new(&full))
    );
    // Missing shard → exit 2, no file.
    let bad = d.join("bad.h5").display().to_string();
    let o = gearsynth(&["merge", &shards[0], "--out", &bad]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!Path::new(&bad).exists());
    // Not an HDF5 file.
    let junk = d.join("junk.h5");
    std::fs::write(&junk, b"not hdf5").unwrap();
    let o = gearsynth(&["inspect", junk.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // A tampered file fails the audit with a nonzero exit. The tampering goes to a fresh copy:
    // this process read `full` above through HDF5 (no O_CLOEXEC), and a `gearsynth` child that
    // another test spawned meanwhile may still hold that descriptor and its lock (seen in CI
    // once the card test spawned children in parallel). `std::fs::copy` opens with O_CLOEXEC.
    let full = {
        let t = d.join("tampered.h5");
        std::fs::copy(&full, &t).unwrap();
        t.display().to_string()
    };
    {
        let f = hdf5::File::open_rw(&full).unwrap();
        let g = f.group("splits/held_out_unit").unwrap();
        let train: Vec<u64> = g.dataset("train").unwrap().read_raw().unwrap();
        g.unlink("val").unwrap();
        g.new_dataset_builder()
            .with_data(&train[..3])
            .create("val")
            .unwrap();
    }
    let o = gearsynth(&["inspect", &full]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "a failed audit has its own exit status"
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("audit FAILED"));
    assert!(stderr(&o).contains("held_out_unit"), "{}", stderr(&o));
}

/// Ctrl-C (SIGINT) during `generate`: exit status 130, the temporary file is removed and no
/// file appears at `--out` (README "Commands"; previously the temporary file was left behind).
#[cfg(unix)]
#[test]
fn sigint_during_generate_exits_130_and_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("q.h5");
    let recipe = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/quickstart.toml");
    let mut child = Command::new(env!("CARGO_BIN_EXE_gearsynth"))
        .args(["generate", recipe, "--threads", "1", "--quiet", "--out"])
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run gearsynth");
    let tmp = dir.path().join(format!("q.h5.tmp-{}", child.id()));
    // The writer creates the temporary file (header) before the first run; the quickstart
    // takes ≥ 10 s on one thread, so there is ample time to interrupt it mid-way.
    let t0 = std::time::Instant::now();
    while !tmp.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "generate ended before it could be interrupted"
        );
        assert!(
            t0.elapsed().as_secs() < 120,
            "no temporary file after 120 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    // SAFETY: sending a signal to our own child process.
    assert_eq!(
        unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) },
        0
    );
    let res = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&res.stderr).to_string();
    assert_eq!(res.status.code(), Some(130), "stderr: {err}");
    assert!(err.contains("interrupted"), "stderr: {err}");
    assert_eq!(
        only_entries(dir.path()),
        Vec::<String>::new(),
        "no temporary and no output file may remain"
    );
}

/// `inspect --card`: the card is rendered from the file (class balance by runs per split part,
/// generation time, the recipe's own limitations and preamble) plus baseline results measured
/// on that file; results of another file are refused (exit 2, naming `--baselines`).
#[test]
fn card_is_rendered_from_the_file_and_refuses_foreign_baselines() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = format!(
        "# A test dataset for the card.\n# Second line of its preamble.\n{}",
        RECIPE.replacen(
            "seed = 42",
            "seed = 42\nlimitations = [\"Only a test: the signals are synthetic sines.\"]",
            1
        )
    );
    let r = gearsynth::dataset::Recipe::parse(&text, "card.toml").unwrap();
    let p = d.join("card.h5");
    generate(
        &r,
        &SyntheticSource::default(),
        &p,
        &GenerateOptions {
            threads: 2,
            shard: None,
            progress: None,
            interrupt: None,
        },
    )
    .unwrap();
    let copy = d.join("card-copy.h5");
    std::fs::copy(&p, &copy).unwrap();
    let file = copy.to_str().unwrap();
    let o = gearsynth(&["inspect", file, "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        v["generation"]["generation_run_core_s"].as_f64().unwrap() >= 0.0,
        "{v}"
    );
    assert_eq!(v["generation"]["generation_threads"].as_f64(), Some(2.0));
    let good = serde_json::json!({
        "format": "gearsynth-baselines/1",
        "kind": "features",
        "command": "python examples/python/baseline_classifier.py card.h5",
        "file": {"recipe_sha256": v["recipe_sha256"], "generator": v["generator"],
                 "samples": v["samples"]},
        "results": [{"task": "detect", "evaluation": "stratified", "model": "forest",
                     "runs": 5, "balanced_accuracy": 0.8125, "standard_error": 0.0625,
                     "roc_auc": 0.9, "recall": {"healthy": {"recall": 0.75, "runs": 4}}}]
    });
    let json = d.join("good.json");
    let card_with = |doc: &serde_json::Value| {
        std::fs::write(&json, doc.to_string()).unwrap();
        gearsynth(&[
            "inspect",
            file,
            "--card",
            "--baselines",
            json.to_str().unwrap(),
        ])
    };
    let o = card_with(&good);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let card = String::from_utf8_lossy(&o.stdout).to_string();
    // The test part's runs per severity class, as inspect counts them.
    let strat = v["splits"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["strategy"] == "stratified")
        .unwrap();
    let test = &strat["parts"]["test"];
    let row = format!(
        "| test | {} | {} | {} |",
        test["runs"], test["samples"], test["runs_by_severity_class"]["healthy"]
    );
    for needle in [
        "# Dataset card: test-dataset",
        "Second line of its preamble.",
        row.as_str(),
        "| detect | split `stratified`, test part | forest | 5 | 0.812 ± 0.062 | 0.900 | healthy 0.75 (n=4) |",
        "- Only a test: the signals are synthetic sines.",
        "generation time |",
        "audit | OK",
    ] {
        assert!(card.contains(needle), "missing '{needle}' in\n{card}");
    }
    // Another file's results are refused.
    let mut foreign = good.clone();
    foreign["file"]["recipe_sha256"] = serde_json::json!("0000");
    let o = card_with(&foreign);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--baselines") && stderr(&o).contains("another file"),
        "{}",
        stderr(&o)
    );
}
