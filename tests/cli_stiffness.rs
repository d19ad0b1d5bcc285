//! `gearsynth stiffness` end to end: JSON keys, faults, CSV/PNG output, bad input.

use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_gearsynth");

fn config() -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/chen2013.toml").to_string()
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .arg("stiffness")
        .args(args)
        .output()
        .unwrap()
}

fn json(args: &[&str]) -> serde_json::Value {
    let o = run(args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn json_keys_and_values() {
    let v = json(&["--config", &config(), "--json"]);
    for mesh in ["sun_planet", "ring_planet"] {
        for key in ["mean", "min", "max", "contact_ratio"] {
            assert!(v[mesh][key].as_f64().unwrap() > 0.0, "{mesh}.{key}");
        }
        assert!(v[mesh]["min"].as_f64() < v[mesh]["max"].as_f64());
    }
    assert!(v["fault"].is_null());
    assert!(v["faulted_mesh"].is_null());
    let ksp = v["sun_planet"]["mean"].as_f64().unwrap();
    assert!((ksp - 3.936e8).abs() / 3.936e8 < 5e-3);
}

#[test]
fn fault_lowers_the_minimum() {
    let h = json(&["--config", &config(), "--json"]);
    for (spec, mesh) in [
        ("sun:crack2.Ds", "sun-planet1"),
        ("planet1:crack2.Dp", "sun-planet1"),
        ("planet3:1,1,0,60", "sun-planet3"),
    ] {
        let v = json(&["--config", &config(), "--json", "--fault", spec]);
        assert_eq!(v["faulted_mesh"].as_str(), Some(mesh), "{spec}");
        assert!(!v["fault"].is_null());
        let hmin = h["sun_planet"]["min"].as_f64().unwrap();
        let fmin = v["sun_planet"]["min"].as_f64().unwrap();
        assert!(fmin < 0.95 * hmin, "{spec}: {fmin} vs {hmin}");
        assert_eq!(v["healthy"]["sun_planet"]["min"], h["sun_planet"]["min"]);
        // The ring mesh is untouched by default.
        assert_eq!(v["ring_planet"]["min"], h["ring_planet"]["min"]);
    }
}

#[test]
fn csv_and_plot_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("k.csv");
    let png = dir.path().join("k.png");
    let o = run(&[
        "--config",
        &config(),
        "--fault",
        "sun:crack2.Hs",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("sun_angle_deg,h,healthy_n_per_m,faulted_n_per_m")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 30 * 100);
    assert!((rows.last().unwrap()[0] - 360.0 * (2999.0 / 100.0) / 30.0).abs() < 1e-6);
    assert!(rows.iter().any(|r| r[3] < r[2] * 0.9));
    assert!(rows.iter().all(|r| r[3] <= r[2] * (1.0 + 1e-9)));
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[1..4], b"PNG");
    // Only the two requested files, no temporaries.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

fn assert_bad(args: &[&str], field: &str, dir: &Path) {
    let o = run(args);
    assert_eq!(o.status.code(), Some(2), "{args:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains(field), "expected '{field}' in: {err}");
    assert_eq!(
        std::fs::read_dir(dir).unwrap().count(),
        0,
        "files left for {args:?}"
    );
}

#[test]
fn bad_input_exits_2_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("k.csv");
    let png = dir.path().join("k.png");
    let (c, p) = (csv.to_str().unwrap(), png.to_str().unwrap());
    let cfg = config();
    assert_bad(
        &[
            "--config",
            &cfg,
            "--fault",
            "sun:crack9.Ds",
            "--csv",
            c,
            "--plot",
            p,
        ],
        "--fault",
        dir.path(),
    );
    assert_bad(
        &["--config", &cfg, "--fault", "moon:1,1,0,60", "--csv", c],
        "--fault",
        dir.path(),
    );
    assert_bad(
        &[
            "--config",
            &cfg,
            "--fault",
            "sun:3,1,3,60",
            "--csv",
            c,
            "--plot",
            p,
        ],
        "q0_mm",
        dir.path(),
    );
    assert_bad(
        &["--config", &cfg, "--fault", "planet1:crack2.Ds", "--csv", c],
        "--fault",
        dir.path(),
    );
    let missing = dir.path().join("nope.toml");
    assert_bad(
        &["--config", missing.to_str().unwrap(), "--csv", c],
        "--config",
        dir.path(),
    );
    // A config with a bad key, in another directory so the output dir stays empty.
    let cdir = tempfile::tempdir().unwrap();
    let bad = cdir.path().join("bad.toml");
    let text = std::fs::read_to_string(&cfg)
        .unwrap()
        .replace("face_width_mm", "face_widht_mm");
    std::fs::write(&bad, text).unwrap();
    assert_bad(
        &["--config", bad.to_str().unwrap(), "--csv", c, "--plot", p],
        "face_widht_mm",
        dir.path(),
    );
    let text = std::fs::read_to_string(&cfg).unwrap().replace(
        "planet_bore_radius_mm = 5.634",
        "planet_bore_radius_mm = 50.0",
    );
    std::fs::write(&bad, text).unwrap();
    assert_bad(
        &["--config", bad.to_str().unwrap(), "--csv", c],
        "planet_bore_radius_mm",
        dir.path(),
    );
    assert_bad(
        &[
            "--config",
            &cfg,
            "--plot",
            dir.path().join("k.jpg").to_str().unwrap(),
        ],
        "--plot",
        dir.path(),
    );
}
