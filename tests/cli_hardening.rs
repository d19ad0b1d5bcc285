//! The cases of "nothing lost, nothing crashes": every command that writes refuses to replace
//! an input or an existing file (unless --force), bad recipes and configs fail up front naming
//! the field, unwritable and full outputs are one line with exit status 2, signals and stale
//! temporary files leave nothing behind, and `inspect --verify` finds corrupted files.
//!
//! Each test checks the exit status, the one-line message and the files left in the folder.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn gearsynth(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gearsynth"))
        .args(args)
        .output()
        .expect("run gearsynth")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// Exit status `code`, one line on stderr containing every one of `needles`.
fn assert_fails(o: &Output, code: i32, needles: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(code), "stderr: {e}");
    assert_eq!(e.trim().lines().count(), 1, "one line expected: {e}");
    for n in needles {
        assert!(e.contains(n), "'{n}' missing from: {e}");
    }
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    v.sort();
    v
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// A small physics recipe: 4 runs of one 2048-sample window, a fraction of a second to generate.
fn recipe_text() -> String {
    let q = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/quickstart.toml"
    ))
    .unwrap();
    q.replace("window_length = 8192", "window_length = 2048")
        .replace("windows_per_run = 2", "windows_per_run = 1")
        .replace("runs = 24", "runs = 4")
}

fn edited(from: &str, to: &str) -> String {
    let r = recipe_text();
    assert!(r.contains(from), "recipe lacks '{from}'");
    r.replacen(from, to, 1)
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn config_path() -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/chen2013.toml").to_string()
}

// ---- 1, 2: outputs never replace inputs, existing files only with --force -------------------

#[test]
fn merge_refuses_an_output_that_is_one_of_its_shards() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let r = write(d, "r.toml", &recipe_text());
    for (i, out) in ["s0.h5", "s1.h5"].iter().enumerate() {
        let o = gearsynth(&[
            "generate",
            &s(&r),
            "--out",
            &s(&d.join(out)),
            "--shard",
            &format!("{i}/2"),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    std::os::unix::fs::symlink(d.join("s0.h5"), d.join("soft.h5")).unwrap();
    std::fs::hard_link(d.join("s1.h5"), d.join("hard.h5")).unwrap();
    let s0 = std::fs::read(d.join("s0.h5")).unwrap();
    let s1 = std::fs::read(d.join("s1.h5")).unwrap();
    let before = entries(d);
    for out in [
        s(&d.join("s0.h5")),
        format!("{}/./s0.h5", s(d)),
        s(&d.join("soft.h5")),
        s(&d.join("hard.h5")),
    ] {
        for extra in [&["--virtual", "--force"][..], &["--force"][..], &[][..]] {
            let mut args = vec![
                "merge".to_string(),
                s(&d.join("s0.h5")),
                s(&d.join("s1.h5")),
                "--out".into(),
                out.clone(),
            ];
            args.extend(extra.iter().map(|x| x.to_string()));
            let a: Vec<&str> = args.iter().map(|x| x.as_str()).collect();
            assert_fails(&gearsynth(&a), 2, &["--out", "is also an input"]);
        }
    }
    assert_eq!(std::fs::read(d.join("s0.h5")).unwrap(), s0);
    assert_eq!(std::fs::read(d.join("s1.h5")).unwrap(), s1);
    assert_eq!(entries(d), before, "nothing added or removed");
}

#[test]
fn generate_never_writes_over_its_recipe_and_needs_force_to_replace() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = recipe_text();
    let r = write(d, "r.toml", &text);
    for extra in [&["--force"][..], &[][..]] {
        let mut args = vec![
            "generate",
            r.to_str().unwrap(),
            "--out",
            r.to_str().unwrap(),
        ];
        args.extend(extra);
        assert_fails(&gearsynth(&args), 2, &["--out", "is also an input"]);
    }
    assert_eq!(std::fs::read_to_string(&r).unwrap(), text);
    let out = d.join("o.h5");
    std::fs::write(&out, b"precious").unwrap();
    let o = gearsynth(&["generate", &s(&r), "--out", &s(&out), "--quiet"]);
    assert_fails(&o, 2, &["--out", "o.h5 exists", "--force"]);
    assert_eq!(std::fs::read(&out).unwrap(), b"precious");
    let o = gearsynth(&["generate", &s(&r), "--out", &s(&out), "--quiet", "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_ne!(std::fs::read(&out).unwrap(), b"precious");
    assert_eq!(entries(d), ["o.h5", "r.toml"]);
}

#[test]
fn simulate_and_stiffness_need_force_and_never_replace_the_config() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cfg = write(
        d,
        "c.toml",
        &std::fs::read_to_string(config_path()).unwrap(),
    );
    let csv = d.join("k.csv");
    let png = d.join("k.png");
    std::fs::write(&csv, b"keep").unwrap();
    let base = ["stiffness", "--config", cfg.to_str().unwrap()];
    let with = |extra: &[&str]| {
        let mut a = base.to_vec();
        a.extend(extra);
        gearsynth(&a)
    };
    assert_fails(
        &with(&["--csv", &s(&csv)]),
        2,
        &["--csv", "exists", "--force"],
    );
    assert_eq!(std::fs::read(&csv).unwrap(), b"keep");
    assert_fails(
        &with(&["--csv", &s(&cfg), "--force"]),
        2,
        &["--csv", "is also an input"],
    );
    let o = with(&["--csv", &s(&csv), "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&csv)
        .unwrap()
        .starts_with("sun_angle_deg"));
    let same = d.join("same.png");
    assert_fails(
        &with(&["--csv", &s(&same), "--plot", &s(&same)]),
        2,
        &["--plot", "also the output of --csv"],
    );
    std::fs::write(&png, b"keep").unwrap();
    let sim = |extra: &[&str]| {
        let mut a = vec![
            "simulate",
            "--config",
            cfg.to_str().unwrap(),
            "--duration",
            "0.01",
        ];
        a.extend(extra);
        gearsynth(&a)
    };
    assert_fails(
        &sim(&["--plot", &s(&png)]),
        2,
        &["--plot", "exists", "--force"],
    );
    assert_eq!(std::fs::read(&png).unwrap(), b"keep");
    assert_fails(
        &sim(&["--out", &s(&cfg), "--force"]),
        2,
        &["--out", "is also an input"],
    );
    assert_eq!(entries(d), ["c.toml", "k.csv", "k.png"]);
}

// ---- 3, 4, 6, 7, 8: recipes refused up front, naming the field -----------------------------

fn assert_recipe_refused(text: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let r = write(dir.path(), "r.toml", text);
    let out = dir.path().join("o.h5");
    let o = gearsynth(&["generate", &s(&r), "--out", &s(&out), "--quiet"]);
    assert_fails(&o, 2, needles);
    assert_eq!(entries(dir.path()), ["r.toml"], "no output left behind");
}

#[test]
fn runs_that_cannot_fit_in_memory_are_refused_with_the_estimate() {
    // 3000 s at 1 MHz: a run of 3e9 samples, terabytes on any machine.
    let text = edited("window_length = 2048", "window_length = 10000000")
        .replace("windows_per_run = 1", "windows_per_run = 300")
        .replace("sampling_rate_hz = 20000.0", "sampling_rate_hz = 1000000.0");
    assert_recipe_refused(
        &text,
        &[
            "signal.window_length",
            // 300 windows of 1e7 samples plus the settling interval
            "a run of 30001",
            "GB",
            "available",
        ],
    );
}

#[test]
fn the_documented_window_minimum_is_the_real_one() {
    assert_recipe_refused(
        &edited("window_length = 2048", "window_length = 63"),
        &["signal.window_length", "[64, 10000000]", "got 63"],
    );
    let dir = tempfile::tempdir().unwrap();
    let r = write(
        dir.path(),
        "r.toml",
        &edited("window_length = 2048", "window_length = 64"),
    );
    let o = gearsynth(&[
        "generate",
        &s(&r),
        "--out",
        &s(&dir.path().join("o.h5")),
        "--quiet",
    ]);
    assert!(o.status.success(), "64 samples must work: {}", stderr(&o));
}

#[test]
fn channel_names_are_checked_up_front() {
    let acc = r#"accelerometers = [
  { name = "acc_ring_0deg", angle_deg = 0.0, axis = "radial" },
  { name = "acc_ring_90deg", angle_deg = 90.0, axis = "radial" },
]"#;
    assert_recipe_refused(
        &edited(
            acc,
            r#"accelerometers = [{ name = "a", angle_deg = 0.0 }, { name = "a/b", angle_deg = 90.0 }]"#,
        ),
        &["sensors.accelerometers[1].name", "`a/b`", "letters, digits"],
    );
    assert_recipe_refused(
        &edited(
            acc,
            r#"accelerometers = [{ name = "ring", angle_deg = 0.0 }, { name = "Ring", angle_deg = 90.0 }]"#,
        ),
        &["sensors.accelerometers[1].name", "must differ"],
    );
}

#[test]
fn overlapping_planets_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = std::fs::read_to_string(config_path()).unwrap();
    assert!(cfg.contains("planets = 4"));
    for (text, needles) in [
        (
            cfg.replacen("planets = 4", "planets = 10", 1),
            &[
                "gearbox.planets",
                "10 equally spaced planets overlap",
                "at most 6",
            ][..],
        ),
        (
            cfg.replacen(
                "planets = 4",
                "planets = 4\nplanet_angles_deg = [0.0, 3.6, 180.0, 270.0]",
                1,
            ),
            &[
                "gearbox.planet_angles_deg",
                "planets 1 and 2 are 3.60° apart",
            ][..],
        ),
    ] {
        let p = write(dir.path(), "c.toml", &text);
        assert_fails(&gearsynth(&["modes", "--config", &s(&p)]), 2, needles);
    }
    // 6 equally spaced planets fit; (30 + 70)/6 is not an integer, so space them by hand.
    let p = write(
        dir.path(),
        "c.toml",
        &cfg.replacen(
            "planets = 4",
            "planets = 5\nplanet_angles_deg = [0.0, 72.0, 144.0, 216.0, 288.0]",
            1,
        ),
    );
    let o = gearsynth(&["modes", "--config", &s(&p)]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn speeds_that_put_features_above_nyquist_are_refused_with_the_highest_valid_speed() {
    let fixed = |rpm: &str| {
        edited(
            "speed_rpm = { type = \"uniform\", min = 600.0, max = 1800.0 }",
            &format!("speed_rpm = {rpm}"),
        )
        .replace(
            "speed_profile_weights = { constant = 3.0, ramp = 1.0, sinusoidal = 1.0 }",
            "speed_profile_weights = { constant = 1.0 }",
        )
    };
    assert_recipe_refused(
        &fixed("25000.0"),
        &[
            "operating.speed_rpm",
            "Nyquist",
            "highest valid speed is 5681 rpm",
        ],
    );
    // At the highest valid speed every feature is defined.
    let dir = tempfile::tempdir().unwrap();
    let r = write(dir.path(), "r.toml", &fixed("5681.0"));
    let out = dir.path().join("o.h5");
    let o = gearsynth(&["generate", &s(&r), "--out", &s(&out), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let f = hdf5::File::open(&out).unwrap();
    let g = f.group("features").unwrap();
    for name in g.member_names().unwrap() {
        let ds = g.dataset(&name).unwrap();
        let v: Vec<f32> = ds.read_raw().unwrap();
        let nan = v.iter().filter(|x| x.is_nan()).count();
        assert_eq!(nan, 0, "features/{name}: {nan} NaN at 5681 rpm");
    }
}

#[test]
fn q2_above_q0_and_cracks_through_the_tooth_name_the_recipe_fields() {
    assert_recipe_refused(
        &edited("q2_rule = \"clip_to_q0\"\n", ""),
        &["faults.q2_mm", "can exceed faults.q0_mm", "q2_rule"],
    );
    // Deep cracks at 85°: q0 sin α reaches the root half-thickness on some draw.
    let text = edited(
        "q0_mm = { type = \"uniform\", min = 0.1, max = 1.5 }",
        "q0_mm = { type = \"uniform\", min = 1.55, max = 1.6 }",
    )
    .replace(
        "angle_deg = { type = \"uniform\", min = 30.0, max = 60.0 }",
        "angle_deg = 85.0",
    )
    .replace("healthy_fraction = 0.25", "healthy_fraction = 0.0");
    let dir = tempfile::tempdir().unwrap();
    let r = write(dir.path(), "r.toml", &text);
    let o = gearsynth(&["generate", &s(&r), "--out", &s(&dir.path().join("o.h5"))]);
    assert_fails(
        &o,
        2,
        &["faults.q0_mm", "goes through the tooth", "sampled in run"],
    );
    assert!(!stderr(&o).contains("--fault"), "{}", stderr(&o));
    assert_eq!(entries(dir.path()), ["r.toml"]);
}

// ---- 9: unwritable, read-only and full outputs -----------------------------------------------

/// Run gearsynth with `dir` replaced by a fresh tmpfs of `size` (read-only when `ro`), in a
/// private mount namespace (`unshare`; root or user namespaces). None when no namespace can be
/// made here (a container without the privilege): the test then says SKIPPED loudly.
fn in_tmpfs(dir: &Path, size: &str, ro: bool, args: &[&str]) -> Option<Output> {
    let probe = Command::new("unshare").args(["-rm", "true"]).output();
    if !probe.map(|o| o.status.success()).unwrap_or(false) {
        eprintln!("\n******** SKIPPED: no mount namespace (unshare -rm) ********\n");
        return None;
    }
    let opts = format!("size={size}{}", if ro { ",ro" } else { "" });
    let script = "mount -t tmpfs -o \"$1\" tmpfs \"$2\" && shift 2 && \"$@\"; rc=$?; ls -A \"$D\" >&2; exit $rc";
    let mut c = Command::new("unshare");
    c.args(["-rm", "sh", "-c", script, "sh", &opts, &s(dir)])
        .arg(env!("CARGO_BIN_EXE_gearsynth"))
        .args(args)
        .env("D", dir);
    Some(c.output().expect("unshare"))
}

/// stderr of an `in_tmpfs` run: the gearsynth line, then the files left in the tmpfs.
fn split_err(o: &Output) -> (String, Vec<String>) {
    let e = stderr(o);
    let mut lines = e.lines();
    let first = lines.next().unwrap_or("").to_string();
    (first, lines.map(|l| l.to_string()).collect())
}

#[test]
fn full_and_read_only_outputs_are_one_line_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let mnt = dir.path().join("mnt");
    std::fs::create_dir(&mnt).unwrap();
    let r = write(
        dir.path(),
        "r.toml",
        &recipe_text().replace("runs = 4", "runs = 40"),
    );
    let cfg = config_path();
    let out = s(&mnt.join("o.h5"));
    let png = s(&mnt.join("p.png"));
    let csv = s(&mnt.join("k.csv"));
    let cases: Vec<(&str, bool, Vec<&str>, &str)> = vec![
        // A 40-run dataset does not fit in 64 kB.
        (
            "64k",
            false,
            vec!["generate", r.to_str().unwrap(), "--out", &out, "--quiet"],
            "--out",
        ),
        (
            "8k",
            false,
            vec!["stiffness", "--config", &cfg, "--csv", &csv],
            "--csv",
        ),
        (
            "8k",
            false,
            vec!["stiffness", "--config", &cfg, "--plot", &png],
            "--plot",
        ),
        (
            "4k",
            false,
            vec![
                "simulate",
                "--config",
                &cfg,
                "--duration",
                "0.05",
                "--out",
                &out,
            ],
            "--out",
        ),
        (
            "8k",
            false,
            vec![
                "simulate",
                "--config",
                &cfg,
                "--duration",
                "0.05",
                "--plot",
                &png,
            ],
            "--plot",
        ),
    ];
    for (size, ro, args, flag) in &cases {
        let Some(o) = in_tmpfs(&mnt, size, *ro, args) else {
            return;
        };
        let (line, left) = split_err(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(
            line.contains(flag) && line.contains("cannot write") && line.contains("no space left"),
            "{args:?}: {line}"
        );
        assert!(left.is_empty(), "{args:?} left {left:?}");
    }
    for (args, flag) in [
        (
            vec!["generate", r.to_str().unwrap(), "--out", &out, "--quiet"],
            "--out",
        ),
        (
            vec!["stiffness", "--config", &cfg, "--plot", &png],
            "--plot",
        ),
        (
            vec![
                "simulate",
                "--config",
                &cfg,
                "--duration",
                "0.01",
                "--out",
                &out,
            ],
            "--out",
        ),
    ] {
        let Some(o) = in_tmpfs(&mnt, "1m", true, &args) else {
            return;
        };
        let (line, left) = split_err(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(
            line.contains(flag) && line.contains("cannot write") && line.contains("Read-only"),
            "{args:?}: {line}"
        );
        assert!(left.is_empty(), "{args:?} left {left:?}");
    }
}

// ---- 10: SIGHUP and stale temporary files ----------------------------------------------------

#[test]
fn sighup_stops_generate_and_removes_its_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let r = write(
        d,
        "r.toml",
        &recipe_text().replace("runs = 4", "runs = 400"),
    );
    let out = d.join("o.h5");
    let child = Command::new(env!("CARGO_BIN_EXE_gearsynth"))
        .args([
            "generate",
            &s(&r),
            "--out",
            &s(&out),
            "--quiet",
            "--threads",
            "1",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let tmp = d.join(format!("o.h5.tmp-{}", child.id()));
    let t0 = std::time::Instant::now();
    while !tmp.exists() {
        assert!(t0.elapsed().as_secs() < 60, "no temporary file appeared");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: sending a signal to our own child process.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGHUP);
    }
    let o = child.wait_with_output().unwrap();
    assert_fails(&o, 130, &["interrupted"]);
    assert_eq!(entries(d), ["r.toml"]);
}

#[test]
fn stale_temporary_files_of_dead_processes_are_removed_by_the_next_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let r = write(d, "r.toml", &recipe_text());
    // A pid above the kernel's limit (2^22) never runs; this test's own pid is alive.
    let dead = d.join("o.h5.tmp-4194999");
    let live = d.join(format!("o.h5.tmp-{}", std::process::id()));
    std::fs::write(&dead, b"left by kill -9").unwrap();
    std::fs::write(&live, b"someone is writing").unwrap();
    let o = gearsynth(&["generate", &s(&r), "--out", &s(&d.join("o.h5")), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!dead.exists() && live.exists());
    assert_eq!(
        entries(d),
        [
            "o.h5".to_string(),
            format!("o.h5.tmp-{}", std::process::id()),
            "r.toml".to_string()
        ]
    );
}

// ---- 11: TOML errors ------------------------------------------------------------------------

#[test]
fn toml_errors_give_line_and_column_and_types_in_words() {
    let text = edited("runs = 4", "runs = \"four\"");
    let line = text.lines().position(|l| l.starts_with("runs = ")).unwrap() + 1;
    assert_recipe_refused(
        &text,
        &[&format!("recipe line {line}, column 8"), "an integer ≥ 0"],
    );
    let tmp = tempfile::tempdir().unwrap();
    let x = tmp.path().join("x.h5");
    let o = gearsynth(&["generate", "/dev/null", "--out", &s(&x)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!stderr(&o).contains("byte"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("usize"), "{}", stderr(&o));
    let dir = tempfile::tempdir().unwrap();
    let c = write(dir.path(), "c.toml", "[gearbox\nplanets = 4\n");
    assert_fails(
        &gearsynth(&["modes", "--config", &s(&c)]),
        2,
        &["config line 1, column 9"],
    );
}

// ---- 5, 12: inspect audit and --verify -------------------------------------------------------

/// Generate a small file with the physics CLI.
fn small_file(d: &Path) -> PathBuf {
    let r = write(d, "r.toml", &recipe_text());
    let out = d.join("o.h5");
    let o = gearsynth(&["generate", &s(&r), "--out", &s(&out), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_file(r).unwrap();
    out
}

#[test]
fn a_failed_audit_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let out = small_file(dir.path());
    assert!(gearsynth(&["inspect", &s(&out)]).status.success());
    {
        // Put the training samples into the test part too: runs on two sides.
        let f = hdf5::File::open_rw(&out).unwrap();
        let g = f.group("splits/stratified").unwrap();
        let train: Vec<u64> = g.dataset("train").unwrap().read_raw().unwrap();
        g.unlink("test").unwrap();
        g.new_dataset_builder()
            .with_data(train.as_slice())
            .create("test")
            .unwrap();
    }
    let o = gearsynth(&["inspect", &s(&out)]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("audit failed") && e.contains("on two sides"),
        "{e}"
    );
    assert!(!e.contains("numerical failure"), "{e}");
}

#[test]
fn verify_reads_every_chunk_and_finds_corruption_and_inconsistent_labels() {
    let dir = tempfile::tempdir().unwrap();
    let out = small_file(dir.path());
    let o = gearsynth(&["inspect", &s(&out), "--verify"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(text.contains("verify          OK"), "{text}");
    // Every dataset with data carries a checksum.
    {
        let f = hdf5::File::open(&out).unwrap();
        for name in [
            "signals/vibration",
            "signals/tach",
            "labels/severity",
            "features/time",
        ] {
            let ds = f.dataset(name).unwrap();
            assert!(
                ds.filters()
                    .iter()
                    .any(|x| matches!(x, hdf5::filters::Filter::Fletcher32)),
                "{name} has no Fletcher-32 filter"
            );
        }
    }
    // A flipped byte inside one stored chunk (one sample).
    let (addr, size, sample) = {
        let f = hdf5::File::open(&out).unwrap();
        let ds = f.dataset("signals/vibration").unwrap();
        let c = ds.chunk_info(2).unwrap();
        (c.addr, c.size, c.offset[0])
    };
    let good = std::fs::read(&out).unwrap();
    let mut bad = good.clone();
    bad[(addr + size / 2) as usize] ^= 0x5a;
    std::fs::write(&out, &bad).unwrap();
    assert!(
        gearsynth(&["inspect", &s(&out)]).status.success(),
        "the plain audit does not read the signals"
    );
    let o = gearsynth(&["inspect", &s(&out), "--verify"]);
    let needle = format!("signals/vibration: sample {sample} cannot be read");
    assert_fails(&o, 3, &["audit failed", &needle]);
    // Labels that disagree (severity_class no longer the bin of severity).
    std::fs::write(&out, &good).unwrap();
    {
        let f = hdf5::File::open_rw(&out).unwrap();
        let ds = f.dataset("labels/severity_class").unwrap();
        let mut v: Vec<i32> = ds.read_raw().unwrap();
        let i = v.iter().position(|&x| x > 0).unwrap_or(0);
        v[i] = if v[i] == 3 { 1 } else { 3 };
        ds.write_raw(&v).unwrap();
    }
    let o = gearsynth(&["inspect", &s(&out), "--verify"]);
    assert_fails(&o, 3, &["severity_class is not the bin of severity"]);
}
