//! Users read the files with h5py: generate a small file with the synthetic source and run
//! tests/python/read_dataset.py on it (three-line load, shapes, labels, run-disjoint splits,
//! features recomputed in numpy).
//!
//! The interpreter is `$GEARSYNTH_PYTHON` if set, else the repository's virtual environment
//! `.venv/bin/python` (the README's install line creates it), else `python3`. When it lacks
//! h5py or numpy the test prints a loud SKIPPED and passes — unless the environment variable
//! CI is set, in which case it fails.

mod dataset_support;

use std::process::Command;

use dataset_support::*;
use gearsynth::dataset::{generate, GenerateOptions};

#[test]
fn h5py_reads_the_dataset() {
    if let Err(why) = python_imports("h5py, numpy") {
        skip_python_test("h5py reading test", &why);
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("py.h5");
    generate(
        &recipe(),
        &SyntheticSource::default(),
        &out,
        &GenerateOptions {
            threads: 2,
            ..Default::default()
        },
    )
    .unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python/read_dataset.py");
    let res = Command::new(python())
        .arg(script)
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&res.stdout);
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert!(
        res.status.success(),
        "read_dataset.py failed:\n{stdout}\n{stderr}"
    );
    assert!(
        stdout.contains("OK: 72 samples x 3 channels x 256"),
        "{stdout}"
    );
    println!("{stdout}");
    // The script can fail: corrupt one stored feature and it must say so.
    {
        let f = hdf5::File::open_rw(&out).unwrap();
        let ds = f.dataset("features/time").unwrap();
        let mut v: Vec<f32> = ds.read_raw().unwrap();
        v[0] *= 1.01;
        let nf = ds.shape()[1];
        let arr = ndarray::Array2::from_shape_vec((v.len() / nf, nf), v).unwrap();
        ds.write(&arr).unwrap();
    }
    let res = Command::new(python())
        .arg(script)
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&res.stdout);
    assert!(
        !res.status.success() && stdout.contains("FAIL: sample 0 rms_ch0"),
        "{stdout}"
    );
}
