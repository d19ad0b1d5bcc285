//! The `gearsynth modes` and `gearsynth simulate` command lines (design.md contract): JSON
//! shapes, HDF5 layout, exit status 2 on bad input with no file left behind.

use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_gearsynth");
const CHEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/chen2013.toml");

#[test]
fn modes_json_contract() {
    let out = Command::new(BIN)
        .args(["modes", "--config", CHEN, "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 15);
    assert_eq!(modes[0]["freq_hz"].as_f64().unwrap(), 0.0);
    assert_eq!(modes[0]["kind"], "rotational");
    assert_eq!(modes[1]["kind"], "translational");
    assert_eq!(modes[1]["multiplicity"], 2);
    let f: Vec<f64> = modes
        .iter()
        .map(|m| m["freq_hz"].as_f64().unwrap())
        .collect();
    assert!(f.windows(2).all(|w| w[0] < w[1]));
    assert!((f[1] - 1115.0).abs() < 11.0);
    let kinds: Vec<&str> = modes.iter().map(|m| m["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds.iter().filter(|k| **k == "planet").count(), 3);
    // Text table too.
    let out = Command::new(BIN)
        .args(["modes", "--config", CHEN])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("rigid body"));
}

#[test]
fn modes_bad_config_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    let text = std::fs::read_to_string(CHEN)
        .unwrap()
        .replace("planets = 4", "planets = 3");
    std::fs::write(&p, text).unwrap();
    let out = Command::new(BIN)
        .args(["modes", "--config", p.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("gearbox.planets"), "{err}");
}

#[test]
fn simulate_writes_h5_plot_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let h5 = dir.path().join("run.h5");
    let png = dir.path().join("run.png");
    let out = Command::new(BIN)
        .args([
            "simulate",
            "--config",
            CHEN,
            "--fault",
            "sun:crack2.Ds",
            "--duration",
            "0.02",
            "--out",
            h5.to_str().unwrap(),
            "--plot",
            png.to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let a = &v["planet1_radial_acceleration"];
    assert!(a["rms"].as_f64().unwrap() > 0.0);
    assert!(a["kurtosis"].as_f64().unwrap() > 1.0);
    assert!(a["crest_factor"].as_f64().unwrap() > 1.0);
    assert!((v["mesh_frequency_hz"].as_f64().unwrap() - 350.0).abs() < 1e-6);
    assert!(v["integrator"]["rhs_evals"].as_u64().unwrap() > 0);
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    let f = hdf5::File::open(&h5).unwrap();
    let d = f.dataset("signals/displacement").unwrap();
    assert_eq!(d.shape(), vec![21, 400]);
    let fs: f64 = d.attr("sampling_rate_hz").unwrap().read_scalar().unwrap();
    assert_eq!(fs, 20000.0);
    let x: ndarray::Array2<f32> = d.read_2d().unwrap();
    assert!(x.iter().all(|v| v.is_finite()));
    assert!(x.iter().any(|v| *v != 0.0));
    for name in ["velocity", "acceleration", "mesh_force", "mesh_stiffness"] {
        assert!(f.dataset(&format!("signals/{name}")).is_ok(), "{name}");
    }
    assert_eq!(
        f.dataset("signals/mesh_force").unwrap().shape(),
        vec![8, 400]
    );
    // No temporary files remain.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

#[test]
fn simulate_bad_input_exit_2_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let h5 = dir.path().join("bad.h5");
    for args in [
        vec!["--fault", "sun:crack9.Ds"],
        vec!["--fault", "planet7:1,1,0,60"],
        vec!["--duration", "0"],
    ] {
        let mut cmd = Command::new(BIN);
        cmd.args(["simulate", "--config", CHEN, "--out", h5.to_str().unwrap()]);
        cmd.args(&args);
        let out = cmd.output().unwrap();
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "{args:?}"
        );
    }
}
