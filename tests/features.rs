//! Known-answer tests of the feature functions (analytic values; tolerances from float error
//! or from the sampling distribution of the estimator where noise is involved).

use std::f64::consts::{PI, SQRT_2};
use std::path::Path;

use gearsynth::config::{ConfigFile, Gearbox};

use gearsynth::features::indicators::IndicatorEngine;
use gearsynth::features::sideband::{
    sideband_energy_ratio, sideband_index, sideband_level_factor, sideband_pair,
};
use gearsynth::features::time::time_stats;
use gearsynth::features::tsa::{order_sets, tsa, Domain, OrderSets};
use gearsynth::features::{
    compute, compute_with, group, Baseline, FeatureConfig, FeatureEngine, FeatureGroup,
    FeatureInput,
};
use gearsynth::sensor::{measure, SensorConfig};
use gearsynth::signals::{IntegrationStats, SimResult};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn sine(n: usize, fs: f64, f: f64, a: f64, phase: f64) -> Vec<f32> {
    (0..n)
        .map(|i| (a * (2.0 * PI * f * i as f64 / fs + phase).sin()) as f32)
        .collect()
}

fn gaussian(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = Normal::new(0.0, 1.0).unwrap();
    (0..n).map(|_| d.sample(&mut rng)).collect()
}

/// Sine of amplitude A over whole periods, sampled so the crest is hit: RMS = A/√2,
/// crest factor √2, kurtosis 3/2 (E[sin⁴] = 3/8, E[sin²]² = 1/4), skewness 0, shape factor
/// π/(2√2), impulse factor π/2. Tolerance: f32 storage (1e-6 relative).
#[test]
fn sine_statistics() {
    let a = 2.5;
    let x = sine(20_000, 20_000.0, 100.0, a, 0.0); // 200 samples per period, 100 periods
    let s = time_stats(&x);
    let rel = |v: f64, e: f64| ((v - e) / e).abs();
    assert!(s.mean.abs() < 1e-6);
    assert!(rel(s.rms, a / SQRT_2) < 1e-6, "rms {}", s.rms);
    assert!(rel(s.peak, a) < 1e-6);
    assert!(rel(s.peak_to_peak, 2.0 * a) < 1e-6);
    assert!(
        rel(s.crest_factor, SQRT_2) < 1e-6,
        "crest {}",
        s.crest_factor
    );
    assert!(rel(s.kurtosis, 1.5) < 1e-6, "kurtosis {}", s.kurtosis);
    assert!(s.skewness.abs() < 1e-6);
    // E|sin| over whole periods of a finely sampled sine → 2/π (Riemann sum error ~1e-5).
    assert!(rel(s.shape_factor, PI / (2.0 * SQRT_2)) < 1e-4);
    assert!(rel(s.impulse_factor, PI / 2.0) < 1e-4);
}

/// Gaussian white noise, n = 400 000, fixed seed. The kurtosis estimator has standard error
/// √(24/n) = 0.0077 and the skewness √(6/n) = 0.0039 (large-n normal theory); we allow 5σ.
#[test]
fn gaussian_noise_statistics() {
    let n = 400_000;
    let x: Vec<f32> = gaussian(n, 7)
        .iter()
        .map(|&v| (3.0 * v + 1.0) as f32)
        .collect();
    let s = time_stats(&x);
    let se_k = (24.0 / n as f64).sqrt();
    let se_s = (6.0 / n as f64).sqrt();
    assert!(
        (s.kurtosis - 3.0).abs() < 5.0 * se_k,
        "kurtosis {}",
        s.kurtosis
    );
    assert!(s.skewness.abs() < 5.0 * se_s, "skewness {}", s.skewness);
    // σ̂ has relative standard error 1/√(2n) = 0.0011.
    assert!((s.rms / 3.0 - 1.0).abs() < 5.0 / (2.0 * n as f64).sqrt());
    assert!((s.mean - 1.0).abs() < 5.0 * 3.0 / (n as f64).sqrt());
}

/// A unit sine gives amplitude 1: exactly at its bin for whole periods, and through the Hann
/// interpolation for a tone between bins (error bounded by the leakage of the negative-frequency
/// image, ~1e-4 at 137 bins from DC).
#[test]
fn spectrum_amplitude_scaling() {
    let mut eng = FeatureEngine::new(FeatureConfig::default()).unwrap();
    let fs = 20_000.0;
    let x = sine(20_000, fs, 350.0, 1.0, 0.3);
    let sp = eng.amplitude_spectrum(&x, fs);
    assert!((sp.df - 1.0).abs() < 1e-12);
    assert!((sp.amp[350] - 1.0).abs() < 1e-6, "{}", sp.amp[350]);
    assert!((sp.amplitude_at(350.0) - 1.0).abs() < 1e-6);
    assert!((sp.amp[349] - 0.5).abs() < 1e-6); // Hann neighbours carry half
    assert!(sp.amp[347] < 1e-6);
    for &f in &[137.3, 1000.5, 2345.77] {
        let x = sine(20_000, fs, f, 0.7, 1.1);
        let sp = eng.amplitude_spectrum(&x, fs);
        let a = sp.amplitude_at(f);
        assert!((a / 0.7 - 1.0).abs() < 1e-3, "f = {f}: {a}");
    }
    // Above Nyquist: NaN.
    assert!(sp.amplitude_at(10_500.0).is_nan());
}

/// AM signal x = A (1 + m cos 2π f_a t) cos 2π f_c t: sidebands at f_c ± f_a of exactly m A/2,
/// carrier A; SLF = m A / σ_x with σ_x = A √(1/2 + m²/4); SER = 2 (mA/2)² / A² = m²/2.
#[test]
fn am_signal_sidebands() {
    let (fs, n) = (20_000.0, 20_000);
    let (a, m, fc, fa) = (2.0, 0.4, 350.0, 11.0);
    let x: Vec<f32> = (0..n)
        .map(|i| {
            let t = i as f64 / fs;
            (a * (1.0 + m * (2.0 * PI * fa * t).cos()) * (2.0 * PI * fc * t).cos()) as f32
        })
        .collect();
    let mut eng = FeatureEngine::new(FeatureConfig::default()).unwrap();
    let sp = eng.amplitude_spectrum(&x, fs);
    let (lo, hi) = sideband_pair(&sp, fc, 1, fa, 1);
    assert!((lo - m * a / 2.0).abs() < 1e-5, "{lo}");
    assert!((hi - m * a / 2.0).abs() < 1e-5, "{hi}");
    assert!((sp.amplitude_at(fc) - a).abs() < 1e-5);
    let (lo2, hi2) = sideband_pair(&sp, fc, 1, fa, 2);
    assert!(lo2 < 1e-5 && hi2 < 1e-5);
    let sigma = time_stats(&x).rms;
    assert!((sigma - a * (0.5 + m * m / 4.0).sqrt()).abs() < 1e-5);
    let slf = sideband_level_factor(&sp, fc, fa, sigma);
    assert!((slf - m * a / sigma).abs() < 1e-5);
    assert!((sideband_index(&sp, fc, fa) - m * a / 2.0).abs() < 1e-5);
    let ser = sideband_energy_ratio(&sp, fc, 1, fa, 6);
    assert!((ser - m * m / 2.0).abs() < 1e-5, "{ser}");
}

/// Envelope spectrum of the same AM signal: the envelope is A (1 + m cos 2π f_a t), so its
/// spectrum peaks at f_a with amplitude m A (exact bin), and holds nothing at 2 f_a.
#[test]
fn am_envelope_peaks_at_modulation_frequency() {
    let (fs, n) = (20_000.0, 20_000);
    let (a, m, fc, fa) = (1.5, 0.3, 350.0, 17.0);
    let x: Vec<f32> = (0..n)
        .map(|i| {
            let t = i as f64 / fs;
            (a * (1.0 + m * (2.0 * PI * fa * t).cos()) * (2.0 * PI * fc * t).cos()) as f32
        })
        .collect();
    let mut eng = FeatureEngine::new(FeatureConfig::default()).unwrap();
    let env = eng.envelope_spectrum(&x, fs, fc);
    let k = env.argmax_in(1.0, 150.0).unwrap();
    assert!(
        (env.frequency(k) - fa).abs() < 1e-9,
        "peak at {}",
        env.frequency(k)
    );
    assert!(
        (env.amplitude_at(fa) - m * a).abs() < 1e-4,
        "{}",
        env.amplitude_at(fa)
    );
    assert!(env.amplitude_at(2.0 * fa) < 1e-4);
}

/// TSA of a signal periodic in an angle that advances non-uniformly (±30 % speed swing):
/// x(t) = g(θ(t)) with θ(t) = 2π f t + 0.3·(f/g) sin 2π g t. The average recovers g on the
/// angle grid; the error is the cubic interpolation error, O((Δθ·order)^4) ≈ 1e-4 here.
#[test]
fn tsa_recovers_waveform_under_speed_variation() {
    let (fs, n) = (10_000.0, 40_000);
    let (f, fg) = (25.0, 1.3);
    let theta: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / fs;
            2.0 * PI * f * t + 0.3 * (f / fg) * (2.0 * PI * fg * t).sin()
        })
        .collect();
    let g = |p: f64| (5.0 * p).cos() + 0.5 * (12.0 * p + 1.0).sin() + 0.2 * (3.0 * p).cos();
    let x: Vec<f32> = theta.iter().map(|&p| g(p) as f32).collect();
    let (avg, revs) = tsa(&x, &theta, Some(256));
    assert!(revs >= 95, "{revs}");
    let phi0 = theta[1];
    let err = avg
        .iter()
        .enumerate()
        .map(|(j, v)| (v - g(phi0 + 2.0 * PI * j as f64 / 256.0)).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-3, "max error {err}");
    // The same signal averaged on the *time* grid (wrong angle = uniform) would smear it.
    let uniform: Vec<f64> = (0..n).map(|i| 2.0 * PI * f * i as f64 / fs).collect();
    let (bad, _) = tsa(&x, &uniform, Some(256));
    let err_bad = bad
        .iter()
        .enumerate()
        .map(|(j, v)| (v - g(uniform[1] + 2.0 * PI * j as f64 / 256.0)).abs())
        .fold(0.0, f64::max);
    assert!(err_bad > 0.3, "uniform-angle TSA error {err_bad}");
}

fn mesh_tsa(p: usize, z: usize) -> Vec<f64> {
    (0..p)
        .map(|j| {
            let phi = 2.0 * PI * j as f64 / p as f64;
            (z as f64 * phi).cos() + 0.3 * (2.0 * z as f64 * phi + 0.4).cos()
        })
        .collect()
}

/// FM4 of mesh harmonics plus a Gaussian-like difference signal is the kurtosis of that
/// Gaussian sequence: 3 ± 5·√(24/P) (P = 4096); with an impulse instead, FM4 ≫ 3. FM0 of a
/// pure single mesh harmonic of amplitude a is PP/A = 2a/a = 2.
#[test]
fn fm4_gaussian_vs_impulse_and_fm0() {
    let (p, z) = (4096, 30);
    let sets: OrderSets = order_sets(Domain::SunRelative, z as u32, 70, 20, 4, p / 2 - 1);
    let mut eng = IndicatorEngine::new();
    let noise = gaussian(p, 11);
    let x: Vec<f64> = mesh_tsa(p, z)
        .iter()
        .zip(&noise)
        .map(|(m, d)| m + 0.05 * d)
        .collect();
    let ind = eng.analyze(&x, z, &sets, None);
    assert!(
        (ind.fm4 - 3.0).abs() < 5.0 * (24.0 / p as f64).sqrt(),
        "FM4 {}",
        ind.fm4
    );
    // M6A of a Gaussian → 15, M8A → 105 (moments of the normal law); loose bounds (heavy
    // estimator variance).
    assert!((ind.m6a - 15.0).abs() < 5.0, "M6A {}", ind.m6a);
    assert!((ind.m8a - 105.0).abs() < 60.0, "M8A {}", ind.m8a);
    // ER = RMS(d)/RMS(y) ≈ 0.05 / √((1 + 0.09)/2)
    let er = 0.05 / ((1.0f64 + 0.09) / 2.0).sqrt();
    assert!((ind.er / er - 1.0).abs() < 0.05, "ER {} vs {er}", ind.er);

    let mut x = mesh_tsa(p, z);
    x[1234] += 2.0;
    let imp = eng.analyze(&x, z, &sets, None);
    assert!(imp.fm4 > 100.0, "impulse FM4 {}", imp.fm4);
    assert!(imp.na4 > 100.0);

    let x: Vec<f64> = (0..p)
        .map(|j| 0.8 * (z as f64 * 2.0 * PI * j as f64 / p as f64).sin())
        .collect();
    let pure = eng.analyze(&x, z, &sets, None);
    assert!((pure.fm0 - 2.0).abs() < 1e-9, "FM0 {}", pure.fm0);
}

/// NA4 with a healthy baseline: the residual kurtosis normalised by the healthy residual
/// variance, so a doubled residual amplitude gives NA4 = 16 × (its own kurtosis).
#[test]
fn na4_uses_baseline_variance() {
    let (p, z) = (2048, 20);
    let sets = order_sets(Domain::PlanetSpin, 30, 70, z as u32, 4, p / 2 - 1);
    let mut eng = IndicatorEngine::new();
    let noise = gaussian(p, 3);
    let healthy: Vec<f64> = mesh_tsa(p, z)
        .iter()
        .zip(&noise)
        .map(|(m, d)| m + 0.1 * d)
        .collect();
    let h = eng.analyze(&healthy, z, &sets, None);
    let faulty: Vec<f64> = mesh_tsa(p, z)
        .iter()
        .zip(&noise)
        .map(|(m, d)| m + 0.2 * d)
        .collect();
    let own = eng.analyze(&faulty, z, &sets, None);
    let f = eng.analyze(
        &faulty,
        z,
        &sets,
        Some((h.residual_variance, h.envelope_variance)),
    );
    assert!(
        (f.na4 / own.na4 - 16.0).abs() < 1e-6,
        "{} vs {}",
        f.na4,
        own.na4
    );
    assert!((own.residual_variance / h.residual_variance - 4.0).abs() < 1e-9);
}

struct Sample {
    names: Vec<String>,
    units: Vec<String>,
    channels: Vec<Vec<f32>>,
    ca: Vec<f64>,
    sa: Vec<f64>,
}

/// A synthetic 4-channel 1 s record at the paper's speed (1000 rpm sun, 30/70/20, N = 4).
fn sample(impulse: f64, seed: u64) -> Sample {
    let (fs, n) = (20_000.0, 20_000);
    let f_s = 1000.0 / 60.0;
    let f_c = f_s * 30.0 / 100.0;
    let ca: Vec<f64> = (0..n).map(|i| 2.0 * PI * f_c * i as f64 / fs).collect();
    let sa: Vec<f64> = (0..n).map(|i| 2.0 * PI * f_s * i as f64 / fs).collect();
    let noise = gaussian(4 * n, seed);
    let f_ds = 4.0 * (f_s - f_c);
    let channels = (0..4)
        .map(|c| {
            (0..n)
                .map(|i| {
                    let t = i as f64 / fs;
                    let mesh = (2.0 * PI * 350.0 * t).cos() + 0.3 * (2.0 * PI * 700.0 * t).sin();
                    let ph = (t * f_ds).fract();
                    // A tooth fault: a ringing 3 kHz impulse plus a short amplitude modulation of
                    // the mesh, once per sun-tooth/planet meeting (f_ds).
                    let decay = (-ph * 400.0).exp();
                    let imp = impulse * decay * (2.0 * PI * 3000.0 * t).sin();
                    let am = 1.0 + 0.2 * impulse * (-ph * 30.0).exp();
                    (mesh * am * (1.0 + 0.1 * c as f64) + imp + 0.05 * noise[c * n + i]) as f32
                })
                .collect()
        })
        .collect();
    Sample {
        names: (0..4).map(|c| format!("acc{c}")).collect(),
        units: vec!["m/s^2".to_string(); 4],
        channels,
        ca,
        sa,
    }
}

/// Mount angles of the four synthetic channels (rad).
const SENSOR_ANGLES: [Option<f64>; 4] = [Some(0.0), Some(1.0), Some(2.0), Some(4.0)];

fn input(s: &Sample) -> FeatureInput<'_> {
    FeatureInput {
        sampling_rate_hz: 20_000.0,
        channel_names: &s.names,
        units: &s.units,
        channels: &s.channels,
        carrier_angle: &s.ca,
        sun_angle: &s.sa,
        planets: 4,
        sensor_angles: &SENSOR_ANGLES,
        sun_teeth: 30,
        ring_teeth: 70,
        planet_teeth: 20,
    }
}

fn check_layout(groups: &[FeatureGroup]) {
    let names: Vec<&str> = groups.iter().map(|g| g.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "time",
            "severity",
            "spectrum",
            "sidebands",
            "envelope",
            "angle"
        ]
    );
    for g in groups {
        let n = g.names.len();
        assert!(n > 0);
        assert_eq!(g.units.len(), n);
        assert_eq!(g.formulas.len(), n);
        assert_eq!(g.references.len(), n);
        assert_eq!(g.values.len(), n);
        let mut u = g.names.clone();
        u.sort();
        u.dedup();
        assert_eq!(u.len(), n, "duplicate names in {}", g.name);
    }
}

/// The whole engine: layout, reuse of the cached schema, the healthy baseline (severity 0
/// against itself), and fault sensitivity of crest factor, FM4 and the f_ds envelope line.
#[test]
fn engine_end_to_end() {
    let mut eng = FeatureEngine::new(FeatureConfig::default()).unwrap();
    let healthy = sample(0.0, 1);
    let g0 = eng.compute(&input(&healthy), None).unwrap();
    check_layout(&g0);
    let time = group(&g0, "time").unwrap();
    assert_eq!(time.values.len(), 40);
    assert!(group(&g0, "severity")
        .unwrap()
        .values
        .iter()
        .all(|v| v.is_nan()));
    let again = eng.compute(&input(&healthy), None).unwrap();
    // Same schema and bit-identical values (NaN included) from the cached template.
    for (a, b) in g0.iter().zip(&again) {
        assert!(a.names == b.names && a.units == b.units && a.formulas == b.formulas);
        let same = a
            .values
            .iter()
            .zip(&b.values)
            .all(|(x, y)| x.to_bits() == y.to_bits());
        assert!(same, "group {} differs between calls", a.name);
    }
    let angle = group(&g0, "angle").unwrap();
    assert_eq!(angle.get("sun.points_per_rev"), Some(1728.0));
    assert_eq!(angle.get("carrier.revolutions"), Some(4.0));
    assert!(angle.values.iter().all(|v| v.is_finite()));

    // A sample against itself: every baseline comparison is zero (windowed averages included,
    // which only an engine-made baseline carries).
    let base = eng.baseline(&g0).unwrap();
    let self_rel = eng.compute(&input(&healthy), Some(&base)).unwrap();
    let sev = group(&self_rel, "severity").unwrap();
    // 8 Eq. 25 statistics, 7 octave bands, 3 residual variances, sun and 4 planet windowed
    // differences per channel
    assert_eq!(sev.values.len(), 4 * (8 + 7 + 3 + 5));
    assert!(
        sev.values.iter().all(|&v| v.abs() < 1e-6),
        "{:?}",
        sev.names
            .iter()
            .zip(&sev.values)
            .filter(|(_, v)| v.is_nan() || v.abs() >= 1e-6)
            .collect::<Vec<_>>()
    );
    // A baseline made from the groups alone has no averages: those differences are NaN.
    let bare = Baseline::new(&g0).unwrap();
    let g_bare = eng.compute(&input(&healthy), Some(&bare)).unwrap();
    let sev = group(&g_bare, "severity").unwrap();
    for (n, v) in sev.names.iter().zip(&sev.values) {
        assert_eq!(n.ends_with(".baseline_difference"), v.is_nan(), "{n} = {v}");
    }

    let faulty = sample(3.0, 1);
    let g1 = eng.compute(&input(&faulty), Some(&base)).unwrap();
    check_layout(&g1);
    let sev = group(&g1, "severity").unwrap();
    assert!(sev.get("acc0.crest_factor.relative_severity").unwrap() > 0.5);
    let a1 = group(&g1, "angle").unwrap();
    assert!(a1.get("acc0.sun.fm4").unwrap() > 2.0 * angle.get("acc0.sun.fm4").unwrap());
    assert!(a1.get("acc0.sun.na4").unwrap() > 10.0);
    let e0 = group(&g0, "envelope")
        .unwrap()
        .get("acc0.env.f_ds")
        .unwrap();
    let e1 = group(&g1, "envelope")
        .unwrap()
        .get("acc0.env.f_ds")
        .unwrap();
    assert!(e1 > 10.0 * e0, "{e1} vs {e0}");
    let sp = group(&g0, "spectrum").unwrap();
    assert!((sp.get("acc0.mesh_h1").unwrap() - 1.0).abs() < 1e-3);
    // Noise σ = 0.05 gives a Hann-bin amplitude error of std σ√(6/n) ≈ 9e-4: allow ~3.5σ.
    let h2 = sp.get("acc1.mesh_h2").unwrap();
    assert!((h2 - 0.33).abs() < 3e-3, "{h2}");
}

#[test]
fn bad_input_is_rejected() {
    let mut eng = FeatureEngine::new(FeatureConfig::default()).unwrap();
    let mut s = sample(0.0, 2);
    s.channels[2].pop();
    let e = eng.compute(&input(&s), None).unwrap_err();
    assert!(e.is_input(), "{e}");
    let s = sample(0.0, 2);
    let mut inp = input(&s);
    inp.sampling_rate_hz = -1.0;
    assert!(eng.compute(&inp, None).unwrap_err().is_input());
    let cfg = FeatureConfig {
        sideband_orders: 0,
        ..FeatureConfig::default()
    };
    assert!(FeatureEngine::new(cfg).unwrap_err().is_input());
    // A baseline of another channel set is refused.
    let g = eng.compute(&input(&s), None).unwrap();
    let base = Baseline::new(&g).unwrap();
    let mut s2 = sample(0.0, 2);
    s2.names[0] = "other".into();
    assert!(eng
        .compute(&input(&s2), Some(&base))
        .unwrap_err()
        .is_input());
}

// ----------------------------------------------------------------------------------------
// Pipeline contract: sensor::measure → features::compute
// ----------------------------------------------------------------------------------------

fn chen_gearbox() -> Gearbox {
    ConfigFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/chen2013.toml"))
        .unwrap()
        .gearbox()
        .unwrap()
}

/// A synthetic simulation of the paper's gearbox at 1000 rpm, 1 s at 20 kHz: rigid rotation
/// (exact angles), ring-planet mesh forces of 3 kN static load plus a 200 N mesh-frequency
/// ripple in the Parker & Lin phasing, a ring-body acceleration at f_m and a planet-1 radial
/// acceleration at f_m. `fault` adds an f_ds-periodic ringing impulse to planet 1's mesh forces
/// and radial acceleration.
fn pipeline_sim(gb: &Gearbox, fault: f64) -> SimResult {
    let (fs, n) = (20_000.0, 20_000usize);
    let kin = gb.kinematics(1000.0);
    let mut dof_names = Vec::new();
    for m in ["carrier", "ring", "sun"] {
        for c in ["x", "y", "u"] {
            dof_names.push(format!("{m}.{c}"));
        }
    }
    for p in 1..=gb.planets {
        for c in ["zeta", "eta", "u"] {
            dof_names.push(format!("planet{p}.{c}"));
        }
    }
    let mut mesh_names = Vec::new();
    for kind in ["sun", "ring"] {
        for p in 1..=gb.planets {
            mesh_names.push(format!("{kind}-planet{p}"));
        }
    }
    let (nd, nm) = (dof_names.len(), mesh_names.len());
    let t = |i: usize| i as f64 / fs;
    let carrier_angle: Vec<f64> = (0..n).map(|i| 2.0 * PI * kin.f_c * t(i)).collect();
    let sun_angle: Vec<f64> = (0..n).map(|i| 2.0 * PI * kin.f_s * t(i)).collect();
    let zr = gb.ring.teeth as f64;
    let mut mesh_force = vec![vec![0.0; n]; nm];
    for p in 0..gb.planets {
        let gamma = (-zr * gb.planet_angles[p] / (2.0 * PI)).rem_euclid(1.0);
        for mi in [p, gb.planets + p] {
            mesh_force[mi] = (0..n)
                .map(|i| {
                    let ph = 2.0 * PI * (kin.f_m * t(i) - gamma);
                    let imp = if p == 0 {
                        let u = (t(i) * kin.f_ds).fract();
                        fault * 2000.0 * (-u * 300.0).exp() * (2.0 * PI * 2500.0 * t(i)).sin()
                    } else {
                        0.0
                    };
                    3000.0 + 200.0 * ph.cos() + imp
                })
                .collect();
        }
    }
    let mut acceleration = vec![vec![0.0; n]; nd];
    let rx = dof_names.iter().position(|d| d == "ring.x").unwrap();
    acceleration[rx] = (0..n)
        .map(|i| 0.5 * (2.0 * PI * kin.f_m * t(i)).sin())
        .collect();
    // Planet 1's radial acceleration, read by the virtual rotating-frame channel.
    let z1 = dof_names.iter().position(|d| d == "planet1.zeta").unwrap();
    acceleration[z1] = (0..n)
        .map(|i| {
            let u = (t(i) * kin.f_ds).fract();
            0.3 * (2.0 * PI * kin.f_m * t(i)).cos()
                + fault * (-u * 300.0).exp() * (2.0 * PI * 2500.0 * t(i)).sin()
        })
        .collect();
    SimResult {
        sampling_rate_hz: fs,
        t0: 0.0,
        dof_names,
        displacement: vec![vec![0.0; n]; nd],
        velocity: vec![vec![0.0; n]; nd],
        acceleration,
        mesh_names,
        mesh_force,
        mesh_stiffness: vec![vec![4e8; n]; nm],
        carrier_angle,
        sun_angle,
        planet_angles: gb.planet_angles.clone(),
        kinematics: kin,
        stats: IntegrationStats::default(),
    }
}

/// End to end through the contract `features::compute(&Measurement, &SimResult, &Gearbox,
/// Option<&Baseline>)`: the default sensor chain (noise, band limits, ADC) on a synthetic run,
/// then all groups. Checks the group names and shapes, the channel prefixes, finiteness of every
/// value (with a baseline, the severities too), that the per-thread cached engine gives the same
/// values as a fresh one, and that the f_ds fault raises the sun-domain FM4 and the f_ds envelope
/// line.
#[test]
fn measure_then_compute_end_to_end() {
    let gb = chen_gearbox();
    let cfg = SensorConfig::default();
    let healthy_sim = pipeline_sim(&gb, 0.0);
    let meas = measure(&healthy_sim, &gb, &cfg, 7).unwrap();
    let g0 = compute(&meas, &healthy_sim, &gb, None).unwrap();
    check_layout(&g0);
    let nch = meas.channels.len();
    let time = group(&g0, "time").unwrap();
    assert_eq!(time.values.len(), 10 * nch);
    for (c, ch) in meas.channel_names.iter().enumerate() {
        assert_eq!(time.names[10 * c], format!("{ch}.mean"));
        assert_eq!(time.units[10 * c + 1], meas.units[c]);
    }
    // Eq. 25 on 8 statistics and 7 octave bands, 3 residual variances, 5 windowed differences
    assert_eq!(group(&g0, "severity").unwrap().values.len(), 23 * nch);
    // `env` (around f_m) and `envhf` (structural band), 8 targets each
    assert_eq!(group(&g0, "envelope").unwrap().values.len(), 16 * nch);
    // 3 domains × 9 indicators, and coverage and 9 indicators for the windowed sun average and
    // each of the 4 planets' windowed averages.
    assert_eq!(
        group(&g0, "angle").unwrap().values.len(),
        6 + (27 + 5 * 10) * nch
    );
    for g in &g0 {
        if g.name != "severity" {
            let bad: Vec<_> = g
                .names
                .iter()
                .zip(&g.values)
                .filter(|(_, v)| !v.is_finite())
                .collect();
            assert!(bad.is_empty(), "non-finite in {}: {bad:?}", g.name);
        }
    }
    assert_eq!(
        group(&g0, "angle").unwrap().get("carrier.revolutions"),
        Some(4.0)
    );

    // The cached per-thread engine agrees bit for bit with a fresh engine.
    let mut fresh = FeatureEngine::new(FeatureConfig::default()).unwrap();
    let g0b = compute_with(&mut fresh, &meas, &healthy_sim, &gb, None).unwrap();
    for (a, b) in g0.iter().zip(&g0b) {
        assert_eq!(a.names, b.names);
        assert!(a
            .values
            .iter()
            .zip(&b.values)
            .all(|(x, y)| x.to_bits() == y.to_bits()));
    }

    // Faulty run of the same seed against the healthy baseline (the helper skips the
    // envelope spectra: the same baseline as from the full features).
    let base = gearsynth::features::baseline(&meas, &healthy_sim, &gb).unwrap();
    assert_eq!(base, fresh.baseline(&g0b).unwrap());
    let faulty_sim = pipeline_sim(&gb, 1.0);
    let meas1 = measure(&faulty_sim, &gb, &cfg, 7).unwrap();
    let g1 = compute(&meas1, &faulty_sim, &gb, Some(&base)).unwrap();
    check_layout(&g1);
    for g in &g1 {
        assert!(
            g.values.iter().all(|v| v.is_finite()),
            "non-finite in {} with a baseline",
            g.name
        );
    }
    let ch = &meas.channel_names[0];
    let a0 = group(&g0, "angle").unwrap();
    let a1 = group(&g1, "angle").unwrap();
    let fm4 = |g: &FeatureGroup| g.get(&format!("{ch}.sun.fm4")).unwrap();
    assert!(fm4(a1) > 1.5 * fm4(a0), "{} vs {}", fm4(a1), fm4(a0));
    // The synthetic fault rings at 2.5 kHz: through the structural path it lands in the
    // structural envelope band [3 f_m, 0.4 f_s].
    let env = |g: &[FeatureGroup]| {
        group(g, "envelope")
            .unwrap()
            .get(&format!("{ch}.envhf.f_ds"))
            .unwrap()
    };
    assert!(env(&g1) > 5.0 * env(&g0), "{} vs {}", env(&g1), env(&g0));
}

/// A measurement at half the simulation rate is synchronised by interpolating the angles (same
/// revolutions counted); one that outlasts the simulation is refused as an input error.
#[test]
fn compute_resamples_angles_and_rejects_long_measurements() {
    let gb = chen_gearbox();
    let sim = pipeline_sim(&gb, 0.0);
    let meas = measure(&sim, &gb, &SensorConfig::default(), 3).unwrap();
    let mut half = meas.clone();
    half.sampling_rate_hz = 10_000.0;
    half.channels = meas
        .channels
        .iter()
        .map(|c| c.iter().step_by(2).copied().collect())
        .collect();
    let g = compute(&half, &sim, &gb, None).unwrap();
    let angle = group(&g, "angle").unwrap();
    assert_eq!(angle.get("carrier.revolutions"), Some(4.0));
    assert_eq!(angle.get("sun.revolutions"), Some(11.0));
    let mut long = meas.clone();
    long.channels.iter_mut().for_each(|c| c.push(0.0));
    assert!(compute(&long, &sim, &gb, None).unwrap_err().is_input());
}

/// `compute_baseline`, which the dataset pipeline uses for every healthy twin and which skips
/// the envelope spectra, gives exactly the baseline of the full computation, on a fresh engine
/// and on one whose layout template is already built, and leaves the engine computing the
/// envelope group again afterwards.
#[test]
fn compute_baseline_is_the_baseline_of_the_full_features() {
    let healthy = sample(0.0, 11);
    let faulty = sample(1.0, 12);
    let mut full = FeatureEngine::new(FeatureConfig::default()).unwrap();
    let groups = full.compute(&input(&healthy), None).unwrap();
    let want = full.baseline(&groups).unwrap();
    let mut fresh = FeatureEngine::new(FeatureConfig::default()).unwrap();
    assert_eq!(fresh.compute_baseline(&input(&healthy)).unwrap(), want);
    assert_eq!(full.compute_baseline(&input(&healthy)).unwrap(), want);
    // Afterwards the envelope is computed again, and a faulty sample against either baseline
    // gets the same features.
    let a = full.compute(&input(&faulty), Some(&want)).unwrap();
    let b = fresh.compute(&input(&faulty), Some(&want)).unwrap();
    let env = group(&a, "envelope").unwrap();
    assert!(env.values.iter().all(|v| v.is_finite()));
    assert_eq!(a, b);
}
