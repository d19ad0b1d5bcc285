//! Shared test support: a deterministic synthetic `SampleSource` and small recipes.
//!
//! The synthetic source is NOT physics: it makes signals whose content depends on the case
//! (mesh-frequency tone, fault impulses at the fault frequency, seeded noise) so that the
//! dataset machinery (writer, splits, merge, inspect, reproducibility) can be tested before
//! the physics stages are wired. It computes the time features with the formulas the h5py test
//! recomputes in numpy.
#![allow(dead_code)]

use std::sync::atomic::{AtomicU64, Ordering};

use gearsynth::config::CrackSite;
use gearsynth::dataset::{FeatureRow, Recipe, RunCase, RunOutput, SampleSource, Window};
use gearsynth::{Error, Result};
use rand::{Rng, SeedableRng};

/// Recipe used by most tests: 24 runs × 3 windows of 256 samples, 3 units, all profiles.
pub const RECIPE: &str = r#"
[gearbox]
planets = 4
module_mm = 1.7
face_width_mm = 25.0
generation_pressure_angle_deg = 20.0
mesh_pressure_angle_deg = 21.34
sun     = { teeth = 30, mass_kg = 0.46,  inertia_over_r2_kg = 0.272, bearing_n_per_m = 1e8, torsional_n_per_m = 0.0 }
ring    = { teeth = 70, mass_kg = 0.588, inertia_over_r2_kg = 0.759, bearing_n_per_m = 1e8, torsional_n_per_m = 1e9 }
planet  = { teeth = 20, mass_kg = 0.177, inertia_over_r2_kg = 0.1,   bearing_n_per_m = 1e8 }
carrier = {             mass_kg = 3.0,   inertia_over_r2_kg = 1.5,   bearing_n_per_m = 1e8, torsional_n_per_m = 0.0 }

[units]
count = 3
transmission_error_rel_sd = 0.1
bearing_stiffness_rel_sd = 0.05
damping_ratio_rel_sd = 0.1

[faults]
healthy_fraction = 0.3
location_weights = { sun = 1.0, planet = 1.0 }
q0_mm = { type = "uniform", min = 0.1, max = 1.5 }
wc_ratio = { type = "choice", values = [0.5, 1.0] }
q2_mm = { type = "uniform", min = 0.0, max = 1.0 }
q2_rule = "clip_to_q0"
angle_deg = { type = "normal", mean = 50.0, sd = 10.0, min = 20.0, max = 70.0 }

[operating]
speed_rpm = { type = "uniform", min = 600.0, max = 1800.0 }
torque_nm = { type = "log_uniform", min = 100.0, max = 400.0 }
speed_profile_weights = { constant = 2.0, ramp = 1.0, sinusoidal = 1.0 }
ramp_delta_rpm = { type = "uniform", min = -100.0, max = 100.0 }
speed_fluctuation_rpm = { type = "uniform", min = 5.0, max = 20.0 }
speed_fluctuation_hz = 2.0

[sensors]
anything = "passed through"

[signal]
sampling_rate_hz = 20000.0
window_length = 256
windows_per_run = 3
settle_s = 0.0

[dataset]
name = "test-dataset"
runs = 24
seed = 42

[splits]
train = 0.6
val = 0.2
test = 0.2
"#;

/// The test recipe with some text replaced.
pub fn recipe_with(from: &str, to: &str) -> String {
    assert!(RECIPE.contains(from), "test recipe lacks '{from}'");
    RECIPE.replacen(from, to, 1)
}

/// Parse the default test recipe.
pub fn recipe() -> Recipe {
    Recipe::parse(RECIPE, "test.toml").expect("test recipe is valid")
}

/// Deterministic synthetic source.
pub struct SyntheticSource {
    /// Channels.
    pub channels: usize,
    /// With a tach channel.
    pub tach: bool,
    /// Fail (Error::Numerical) when asked for this run.
    pub fail_at_run: Option<u64>,
    /// Sleep this many ms on even runs (forces out-of-order completion with threads > 1).
    pub even_delay_ms: u64,
    /// Runs produced (for tests of early stop).
    pub produced: AtomicU64,
}

impl Default for SyntheticSource {
    fn default() -> Self {
        Self {
            channels: 3,
            tach: true,
            fail_at_run: None,
            even_delay_ms: 0,
            produced: AtomicU64::new(0),
        }
    }
}

/// Time features of one channel, mean removed: RMS = sqrt(mean((x−x̄)²)),
/// crest = max|x−x̄| / RMS, kurtosis = mean((x−x̄)⁴)/RMS⁴ (non-excess; 3 for a Gaussian).
pub fn time_features(x: &[f32]) -> [f32; 3] {
    let n = x.len() as f64;
    let mean = x.iter().map(|&v| v as f64).sum::<f64>() / n;
    let (mut m2, mut m4, mut peak) = (0.0f64, 0.0f64, 0.0f64);
    for &v in x {
        let d = v as f64 - mean;
        m2 += d * d;
        m4 += d * d * d * d;
        peak = peak.max(d.abs());
    }
    m2 /= n;
    m4 /= n;
    let rms = m2.sqrt();
    [rms as f32, (peak / rms) as f32, (m4 / (m2 * m2)) as f32]
}

impl SampleSource for SyntheticSource {
    fn run(&self, case: &RunCase) -> Result<RunOutput> {
        if Some(case.run_id) == self.fail_at_run {
            return Err(Error::Numerical(format!(
                "synthetic failure at run {}",
                case.run_id
            )));
        }
        if self.even_delay_ms > 0 && case.run_id % 2 == 0 {
            std::thread::sleep(std::time::Duration::from_millis(self.even_delay_ms));
        }
        let fs = case.simulation.sampling_rate_hz;
        let k = case.gearbox.kinematics(case.operating.speed_rpm);
        let (severity, f_fault) = match case.fault.as_ref() {
            None => (0.0, 0.0),
            Some(f) => (
                (f.crack.q0 / 2e-3 * (0.5 + 0.5 * f.crack.wc_ratio)).clamp(0.0, 1.0),
                match f.site {
                    CrackSite::Sun { .. } => k.f_ds,
                    CrackSite::Planet { .. } => k.f_dp,
                },
            ),
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(case.noise_seed);
        let len = case.window_length;
        let total = (case.windows_per_run - 1) * case.window_hop + len;
        let amp = case.gearbox.transmission_error * 1e5;
        let signal: Vec<Vec<f32>> = (0..self.channels)
            .map(|c| {
                (0..total)
                    .map(|i| {
                        let t = i as f64 / fs;
                        let tone = amp * (2.0 * std::f64::consts::PI * k.f_m * t + c as f64).sin();
                        let imp = if f_fault > 0.0 {
                            let ph = (t * f_fault).fract();
                            severity * 5.0 * (-ph * 200.0).exp()
                        } else {
                            0.0
                        };
                        let noise: f64 = rng.gen_range(-0.1..0.1);
                        (tone + imp + noise + 0.01 * c as f64) as f32
                    })
                    .collect()
            })
            .collect();
        let tach: Vec<f32> = (0..total)
            .map(|i| ((i as f64 / fs * k.f_s).fract() < 0.05) as i32 as f32)
            .collect();
        let windows = (0..case.windows_per_run)
            .map(|w| {
                let s = w * case.window_hop;
                let mut vibration = Vec::with_capacity(self.channels * len);
                let mut names = Vec::new();
                let mut values = Vec::new();
                for (c, ch) in signal.iter().enumerate() {
                    vibration.extend_from_slice(&ch[s..s + len]);
                    let f = time_features(&ch[s..s + len]);
                    for (j, n) in ["rms", "crest_factor", "kurtosis"].iter().enumerate() {
                        names.push(format!("{n}_ch{c}"));
                        values.push(f[j]);
                    }
                }
                let nf = names.len();
                let per = |v: &[&str]| {
                    (0..nf)
                        .map(|j| v[j % 3].to_string())
                        .collect::<Vec<String>>()
                };
                Window {
                    vibration,
                    tach: self.tach.then(|| tach[s..s + len].to_vec()),
                    features: vec![FeatureRow {
                        name: "time".into(),
                        names,
                        units: per(&["m/s^2", "1", "1"]),
                        formulas: per(&[
                            "sqrt(mean((x-mean(x))^2))",
                            "max|x-mean(x)|/rms",
                            "mean((x-mean(x))^4)/rms^4",
                        ]),
                        references: per(&["synthetic test source"; 3]),
                        values,
                    }],
                    meta: vec![("synthetic_window".into(), w as f64)],
                }
            })
            .collect();
        self.produced.fetch_add(1, Ordering::SeqCst);
        Ok(RunOutput {
            channel_names: (0..self.channels).map(|c| format!("accel{c}")).collect(),
            channel_units: vec!["m/s^2".into(); self.channels],
            tach_unit: self.tach.then(|| "1".into()),
            sampling_rate_hz: fs,
            severity,
            meta: vec![("snr_db".into(), 20.0 + case.run_id as f64 * 0.0)],
            windows,
        })
    }
}

/// Read /signals/vibration as raw f32 values.
pub fn read_vibration(path: &std::path::Path) -> Vec<f32> {
    let f = hdf5::File::open(path).unwrap();
    f.dataset("signals/vibration")
        .unwrap()
        .read_raw::<f32>()
        .unwrap()
}

/// Read a label/meta column as f64.
pub fn read_f64(path: &std::path::Path, name: &str) -> Vec<f64> {
    let f = hdf5::File::open(path).unwrap();
    f.dataset(name).unwrap().read_raw::<f64>().unwrap()
}

/// The Python interpreter of the Python tests (h5py reading, the Python package):
/// `$GEARSYNTH_PYTHON` if set, else the repository's `.venv/bin/python` (the README's install
/// line creates it), else `python3`.
pub fn python() -> String {
    if let Some(p) = std::env::var_os("GEARSYNTH_PYTHON") {
        return p.to_string_lossy().into_owned();
    }
    let venv = concat!(env!("CARGO_MANIFEST_DIR"), "/.venv/bin/python");
    if std::path::Path::new(venv).exists() {
        venv.to_string()
    } else {
        "python3".to_string()
    }
}

/// Whether the test interpreter ([`python`]) imports `modules` (e.g. "h5py, numpy"); the
/// reason when it does not.
pub fn python_imports(modules: &str) -> std::result::Result<(), String> {
    let out = std::process::Command::new(python())
        .args(["-c", &format!("import {modules}")])
        .output()
        .map_err(|e| format!("{} not runnable: {e}", python()))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "{} lacks {modules}: {}",
            python(),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

/// A Python test that cannot run here (`why`): a loud SKIPPED, or a failure when the
/// environment variable CI is set (CI installs what these tests need).
pub fn skip_python_test(what: &str, why: &str) {
    if std::env::var_os("CI").is_some() {
        panic!("{what} cannot run in CI: {why}");
    }
    eprintln!("\n**************** SKIPPED: {what}: {why} ****************\n");
}

/// Sets the planet count of a configuration, with tooth counts that space the planets
/// equally ((Z_s + Z_r) / N whole): the paper's Z_s = 30, Z_p = 20, Z_r = 70 for N = 4 and 5,
/// and Z_p = 21, Z_r = 72 for N = 3 (the period lcm(Z_s, Z_p) is then 210 mesh cycles).
pub fn set_planets(cfg: &mut gearsynth::config::ConfigFile, planets: usize) {
    cfg.gearbox.planets = planets;
    if planets == 3 {
        cfg.gearbox.planet.teeth = 21;
        cfg.gearbox.ring.teeth = 72;
    }
}
