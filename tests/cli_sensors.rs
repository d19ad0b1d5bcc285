//! `gearsynth simulate --sensors`: fixed-sensor channels and their features from the command
//! line (issue 4), and bad `[sensors]` input refused with the field named.

use std::process::Command;

fn gearsynth(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gearsynth"))
        .args(args)
        .output()
        .expect("run gearsynth")
}

const CHEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/chen2013.toml");

#[test]
fn simulate_emits_sensor_channels_and_features() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.h5");
    let png = dir.path().join("sensor.png");
    let o = gearsynth(&[
        "simulate",
        "--config",
        CHEN,
        "--fault",
        "sun:crack2.Ds",
        "--duration",
        "0.2",
        "--out",
        out.to_str().unwrap(),
        "--sensor-plot",
        png.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let acc = &j["sensors"]["channels"]["acc1"];
    // Default sensor: white noise at 30 dB SNR (sensor::NoiseConfig).
    assert!(
        (acc["snr_db"].as_f64().unwrap() - 30.0).abs() < 0.5,
        "{acc}"
    );
    assert!(acc["rms"].as_f64().unwrap() > 0.0);
    for g in [
        "time",
        "spectrum",
        "sidebands",
        "envelope",
        "angle",
        "severity",
    ] {
        assert!(
            j["sensors"]["features"][g].is_object(),
            "feature group {g} missing"
        );
    }
    assert!(
        j["sensors"]["features"]["time"]["acc1.crest_factor"]
            .as_f64()
            .unwrap()
            > 1.0
    );
    // The healthy twin is the baseline, as in a dataset: every Eq. 25 relative severity is a
    // number (NaN without a baseline), and the cracked run's RMS is above its twin's. 8
    // statistics, 7 octaves, 3 residual variances, 5 windowed differences: NaN exactly where
    // the compared quantity is (this 0.2 s record holds less than one carrier revolution, and
    // its windowed averages do not cover the teeth).
    let sev = j["sensors"]["features"]["severity"].as_object().unwrap();
    let angle = j["sensors"]["features"]["angle"].as_object().unwrap();
    assert_eq!(sev.len(), 23);
    for (name, v) in sev {
        let compared = match name.strip_suffix(".relative_severity") {
            Some(base) if base.ends_with("residual_variance") => angle[base].as_f64().is_some(),
            Some(_) => true,
            None => {
                let avg = name.replace(".baseline_difference", ".coverage");
                angle[&avg].as_f64().is_some_and(|c| c >= 0.1)
            }
        };
        assert_eq!(
            v.as_f64().is_some_and(f64::is_finite),
            compared,
            "{name} = {v}"
        );
    }
    assert!(sev["acc1.rms.relative_severity"].as_f64().unwrap() > 0.0);
    let f = hdf5::File::open(&out).unwrap();
    let v = f.dataset("sensors/vibration").unwrap();
    // one housing accelerometer (the virtual channel is off by default)
    assert_eq!(v.shape(), vec![1, 4000]);
    assert_eq!(f.dataset("features/time").unwrap().shape()[0], 1);
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
}

#[test]
fn bad_sensor_table_is_refused_with_its_field() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.toml");
    let text = std::fs::read_to_string(CHEN).unwrap()
        + "\n[sensors]\nnoise = { mode = \"snr\", snr_db = 500.0 }\n";
    std::fs::write(&cfg, text).unwrap();
    let out = dir.path().join("x.h5");
    let o = gearsynth(&[
        "simulate",
        "--config",
        cfg.to_str().unwrap(),
        "--sensors",
        "--out",
        out.to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("sensors.noise.snr_db") && e.contains("c.toml"),
        "{e}"
    );
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(!out.exists());
}
