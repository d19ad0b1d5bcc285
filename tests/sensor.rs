//! Invariants of the fixed-sensor model (src/sensor), on synthetic `SimResult`s whose planet
//! motions, forces and angles are known in closed form. These are property tests of the signal
//! chain, not literature checks.

use std::f64::consts::{PI, TAU};
use std::path::Path;

use gearsynth::config::{ConfigFile, Gearbox};
use gearsynth::sensor::filter::{Biquad, Cascade};
use gearsynth::sensor::{
    measure, measure_with_report, window_weight, DriftKind, NoiseMode, Resonance, SensorConfig,
    WindowKind,
};
use gearsynth::signals::{IntegrationStats, SimResult};

fn gearbox() -> Gearbox {
    ConfigFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/chen2013.toml"))
        .unwrap()
        .gearbox()
        .unwrap()
}

/// A run with zero vibration: rigid rotation at `sun_rpm` (carrier at f_s Z_s/(Z_s+Z_r)), all
/// DOF series and mesh forces zero, angles starting at `c0` (carrier) and `s0` (sun).
fn synth(gb: &Gearbox, fs: f64, duration: f64, sun_rpm: f64, c0: f64, s0: f64) -> SimResult {
    let n = (fs * duration).round() as usize;
    let kin = gb.kinematics(sun_rpm);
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
    let nd = dof_names.len();
    let nm = mesh_names.len();
    let t = |i: usize| i as f64 / fs;
    SimResult {
        sampling_rate_hz: fs,
        t0: 0.0,
        dof_names,
        displacement: vec![vec![0.0; n]; nd],
        velocity: vec![vec![0.0; n]; nd],
        acceleration: vec![vec![0.0; n]; nd],
        mesh_names,
        mesh_force: vec![vec![0.0; n]; nm],
        mesh_stiffness: vec![vec![0.0; n]; nm],
        carrier_angle: (0..n).map(|i| c0 + TAU * kin.f_c * t(i)).collect(),
        sun_angle: (0..n).map(|i| s0 + TAU * kin.f_s * t(i)).collect(),
        planet_angles: gb.planet_angles.clone(),
        kinematics: kin,
        stats: IntegrationStats::default(),
    }
}

fn dof(sim: &SimResult, name: &str) -> usize {
    sim.dof(name).unwrap()
}

fn mesh(sim: &SimResult, name: &str) -> usize {
    sim.mesh_names.iter().position(|m| m == name).unwrap()
}

/// No impairments at all: the output is the clean transmitted vibration.
/// The legacy (0.2.0) windowed paths alone, without impairments: these tests check the window,
/// projection and impairment chain on synthetic runs; the structural path has its own tests in
/// tests/sensor_path.rs.
fn quiet() -> SensorConfig {
    let mut c = SensorConfig::default();
    c.structure.ring_mesh_gain = 0.0;
    c.structure.bearing_gain = 0.0;
    c.ring_mesh_force_gain = 1.0;
    c.noise.mode = NoiseMode::None;
    c.adc.enabled = false;
    c.band.highpass_hz = 0.0;
    c.band.lowpass_hz = Some(0.0);
    c.tach.enabled = false;
    c.planet1_radial_virtual = false;
    c
}

fn var(x: &[f64]) -> f64 {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64
}

fn to64(x: &[f32]) -> Vec<f64> {
    x.iter().map(|&v| v as f64).collect()
}

/// Power of `x` in the DFT bins of frequencies in [f_lo, f_hi) (direct DFT, small ranges only).
fn band_power(x: &[f64], fs: f64, f_lo: f64, f_hi: f64) -> f64 {
    let n = x.len();
    let df = fs / n as f64;
    let (k0, k1) = ((f_lo / df).ceil() as usize, (f_hi / df).ceil() as usize);
    let mut p = 0.0;
    for k in k0..k1 {
        let (mut re, mut im) = (0.0, 0.0);
        let w = TAU * k as f64 / n as f64;
        for (i, v) in x.iter().enumerate() {
            let a = w * i as f64;
            re += v * a.cos();
            im -= v * a.sin();
        }
        p += re * re + im * im;
    }
    p
}

/// DFT amplitude of `x` at exactly `f` (single bin, Goertzel-like direct sum), normalised so a
/// unit sinusoid gives 1.
fn amplitude_at(x: &[f64], fs: f64, f: f64) -> f64 {
    let (mut re, mut im) = (0.0, 0.0);
    for (i, v) in x.iter().enumerate() {
        let a = TAU * f * i as f64 / fs;
        re += v * a.cos();
        im += v * a.sin();
    }
    2.0 * re.hypot(im) / x.len() as f64
}

// ----------------------------------------------------------------------------------------
// Planet-pass window
// ----------------------------------------------------------------------------------------

/// Summed window weight S(t) = Σ_n w(Δ_n(t)) recovered from the output: the ring-mesh forces of
/// all planets are A cos(2π f_m t) in one run and A sin(2π f_m t) in a second, so
/// √(x₁² + x₂²) = S(t) A / m_eff exactly.
fn summed_window(gb: &Gearbox, cfg: &SensorConfig, planets: &[usize]) -> (SimResult, Vec<f64>) {
    let fs = 20_000.0;
    let mut sim = synth(gb, fs, 2.0, 1000.0, 0.0, 0.0); // f_c = 5 Hz: 10 carrier revolutions
    let f_m = sim.kinematics.f_m; // 350 Hz, 700 whole periods: the record mean is 0
    let amp = 1000.0; // N
    let mut outs = Vec::new();
    for phase in [0.0, PI / 2.0] {
        for p in 1..=gb.planets {
            let m = mesh(&sim, &format!("ring-planet{p}"));
            let on = planets.contains(&p);
            // Static load 3 kN (removed by the sensor model) + dynamic part.
            sim.mesh_force[m] = (0..sim.len())
                .map(|i| {
                    3000.0
                        + if on {
                            amp * (TAU * f_m * i as f64 / fs - phase).cos()
                        } else {
                            0.0
                        }
                })
                .collect();
        }
        let m = measure(&sim, gb, cfg, 1).unwrap();
        outs.push(to64(&m.channels[0]));
    }
    let scale = gb.ring.mass / amp;
    let s = outs[0]
        .iter()
        .zip(&outs[1])
        .map(|(a, b)| a.hypot(*b) * scale)
        .collect();
    (sim, s)
}

#[test]
fn hann_window_passes_each_planet_once_per_carrier_revolution() {
    let gb = gearbox();
    let mut cfg = quiet();
    cfg.ring_gain = 0.0;
    cfg.accelerometers[0].angle_deg = 30.0;
    let theta_k = 30f64.to_radians();

    // Planet 1 alone: one window lobe per carrier revolution, peaking at ψ_1 + θ_c = θ_k.
    let (sim, s1) = summed_window(&gb, &cfg, &[1]);
    let mut lobes = 0;
    let mut inside = false;
    for (i, &v) in s1.iter().enumerate() {
        if v > 0.5 && !inside {
            lobes += 1;
        }
        inside = v > 0.5;
        // the lobe is exactly the Hann window of the planet's angle to the sensor
        let expected = window_weight(
            WindowKind::Hann,
            TAU / 4.0,
            4.0,
            theta_k - sim.planet_angles[0] - sim.carrier_angle[i],
        );
        assert!((v - expected).abs() < 1e-4, "sample {i}: {v} vs {expected}");
    }
    let revs = (sim.carrier_angle.last().unwrap() - sim.carrier_angle[0]) / TAU;
    assert!((revs - 10.0).abs() < 1e-2);
    assert_eq!(
        lobes, 10,
        "planet 1 must pass the sensor once per carrier revolution"
    );
    let i_peak = s1[..4000]
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.partial_cmp(b.1).unwrap())
        .unwrap()
        .0;
    let ang = wrap(theta_k - sim.planet_angles[0] - sim.carrier_angle[i_peak]);
    assert!(
        ang.abs() < 2.0 * TAU * 5.0 / 20_000.0,
        "peak off by {ang} rad"
    );

    // All planets: the summed amplitude is periodic with 1/(N f_c) and not with half of it.
    let (_, s) = summed_window(&gb, &cfg, &[1, 2, 3, 4]);
    let period = (20_000.0 / (4.0 * 5.0)) as usize; // 1000 samples
    let mut worst = 0.0f64;
    for i in 0..s.len() - period {
        worst = worst.max((s[i + period] - s[i]).abs());
    }
    assert!(worst < 1e-4, "not periodic with 1/(N f_c): {worst}");
    let mut half = 0.0f64;
    for i in 0..s.len() - period / 2 {
        half = half.max((s[i + period / 2] - s[i]).abs());
    }
    assert!(
        half > 0.9,
        "Hann 2π/N windows must dip to 0 between planets"
    );
    let (smax, smin) = s
        .iter()
        .fold((0.0f64, 1.0f64), |(a, b), &v| (a.max(v), b.min(v)));
    assert!((smax - 1.0).abs() < 1e-3 && smin < 1e-3, "{smin} {smax}");
    // A width that is not 2π/m takes the general path; 120° = 2π/3 the polynomial one.
    for width in [100.0f64, 120.0] {
        let mut c2 = cfg.clone();
        c2.window.width_deg = Some(width);
        let (sim, s2) = summed_window(&gb, &c2, &[1, 2, 3, 4]);
        for (i, &v) in s2.iter().enumerate().step_by(7) {
            let e: f64 = sim
                .planet_angles
                .iter()
                .map(|psi| {
                    window_weight(
                        WindowKind::Hann,
                        width.to_radians(),
                        4.0,
                        theta_k - psi - sim.carrier_angle[i],
                    )
                })
                .sum();
            assert!(
                (v - e).abs() < 1e-4,
                "width {width}, sample {i}: {v} vs {e}"
            );
        }
    }
    // Spectrum of S: planet-pass harmonics k N f_c only.
    let amp_npass = amplitude_at(&s, 20_000.0, 20.0);
    for f in [5.0, 10.0, 15.0, 25.0] {
        assert!(amplitude_at(&s, 20_000.0, f) < 1e-3 * amp_npass, "{f} Hz");
    }
}

#[test]
fn exponential_window_sum_matches_and_has_planet_pass_period() {
    let gb = gearbox();
    let mut cfg = quiet();
    cfg.ring_gain = 0.0;
    cfg.window.kind = WindowKind::Exponential;
    cfg.window.kappa = 6.0;
    cfg.accelerometers[0].angle_deg = -50.0;
    let (sim, s) = summed_window(&gb, &cfg, &[1, 2, 3, 4]);
    for (i, &v) in s.iter().enumerate() {
        let e: f64 = sim
            .planet_angles
            .iter()
            .map(|psi| {
                (6.0 * ((-50f64.to_radians() - psi - sim.carrier_angle[i]).cos() - 1.0)).exp()
            })
            .sum();
        assert!((v - e).abs() < 1e-4 * e.max(1e-3), "sample {i}: {v} vs {e}");
    }
    let amp_npass = amplitude_at(&s, 20_000.0, 20.0);
    assert!(amp_npass > 0.05);
    for f in [5.0, 10.0, 15.0] {
        assert!(amplitude_at(&s, 20_000.0, f) < 1e-3 * amp_npass, "{f} Hz");
    }
}

/// Planet-pass sideband structure (McFadden & Smith 1985; physics.md §7): ring-mesh forces of
/// equal amplitude whose phase is the number of ring teeth passed, cos(Z_r(ψ_n + θ_c)), seen
/// through the window of N = 4 equally spaced planets survive only at carrier orders
/// j ≡ 0 (mod N) around Z_r = 70: the spectrum peaks at orders 68 and 72, and 70 (the mesh
/// frequency itself) cancels.
#[test]
fn fixed_sensor_spectrum_peaks_at_carrier_orders_68_and_72() {
    let gb = gearbox();
    let fs = 20_000.0;
    let mut sim = synth(&gb, fs, 2.0, 1000.0, 0.0, 0.0);
    let z_r = gb.ring.teeth as f64;
    for p in 1..=gb.planets {
        let m = mesh(&sim, &format!("ring-planet{p}"));
        let psi = sim.planet_angles[p - 1];
        sim.mesh_force[m] = sim
            .carrier_angle
            .iter()
            .map(|c| 3000.0 + 500.0 * (z_r * (psi + c)).cos())
            .collect();
    }
    let mut cfg = quiet();
    cfg.ring_gain = 0.0;
    let y = to64(&measure(&sim, &gb, &cfg, 0).unwrap().channels[0]);
    let f_c = sim.kinematics.f_c;
    let a = |order: f64| amplitude_at(&y, fs, order * f_c);
    let (a68, a70, a72) = (a(68.0), a(70.0), a(72.0));
    assert!(a68 > 0.1 * 500.0 / gb.ring.mass && a72 > 0.1 * 500.0 / gb.ring.mass);
    assert!(a70 < 1e-6 * a68, "order 70 must cancel: {a70} vs {a68}");
    for order in [66.0, 67.0, 69.0, 71.0, 73.0, 74.0] {
        assert!(a(order) < 1e-6 * a68, "order {order}");
    }
}

fn wrap(a: f64) -> f64 {
    a - TAU * (a / TAU).round()
}

#[test]
fn exponential_window_shape() {
    for d in [-3.0, -1.0, 0.0, 0.5, 2.0] {
        let w = window_weight(WindowKind::Exponential, 1.0, 4.0, d);
        assert!((w - (4.0 * (f64::cos(d) - 1.0)).exp()).abs() < 1e-15);
    }
    assert_eq!(window_weight(WindowKind::Exponential, 1.0, 4.0, 0.0), 1.0);
    // Hann: half width edges and periodic wrap
    let l = TAU / 4.0;
    assert_eq!(window_weight(WindowKind::Hann, l, 0.0, l / 2.0), 0.0);
    assert!((window_weight(WindowKind::Hann, l, 0.0, l / 4.0) - 0.5).abs() < 1e-12);
    assert!(
        (window_weight(WindowKind::Hann, l, 0.0, TAU + 0.1)
            - window_weight(WindowKind::Hann, l, 0.0, 0.1))
        .abs()
            < 1e-12
    );
}

// ----------------------------------------------------------------------------------------
// Noise
// ----------------------------------------------------------------------------------------

/// A ring-body signal: ring.x = sin(2π 1 kHz t) + 0.3 sin(2π 3.3 kHz t) (rotating frame).
fn ring_signal(gb: &Gearbox, duration: f64) -> SimResult {
    let mut sim = synth(gb, 20_000.0, duration, 1000.0, 0.0, 0.0);
    let ix = dof(&sim, "ring.x");
    sim.acceleration[ix] = (0..sim.len())
        .map(|i| {
            let t = i as f64 / 20_000.0;
            (TAU * 1000.0 * t).sin() + 0.3 * (TAU * 3300.0 * t).sin()
        })
        .collect();
    sim
}

#[test]
fn white_noise_snr_as_set() {
    let gb = gearbox();
    let sim = ring_signal(&gb, 4.0); // 80 000 samples
    let mut clean_cfg = quiet();
    clean_cfg.frame_rotation_terms = false;
    let clean = to64(&measure(&sim, &gb, &clean_cfg, 7).unwrap().channels[0]);
    for snr in [0.0, 10.0, 20.0, 40.0] {
        let mut cfg = clean_cfg.clone();
        cfg.noise.mode = NoiseMode::Snr;
        cfg.noise.snr_db = snr;
        let m = measure(&sim, &gb, &cfg, 7).unwrap();
        let noisy = to64(&m.channels[0]);
        let e: Vec<f64> = noisy.iter().zip(&clean).map(|(a, b)| a - b).collect();
        let measured = 10.0 * (var(&clean) / var(&e)).log10();
        assert!(
            (measured - snr).abs() < 0.3,
            "set {snr} dB, measured {measured}"
        );
        assert!(
            (m.snr_db[0] - measured).abs() < 0.01,
            "reported {}",
            m.snr_db[0]
        );
        // white: equal power in equal bandwidths (two 500 Hz bands away from the tones)
        let p1 = band_power(&e[..8000], 20_000.0, 5000.0, 5500.0);
        let p2 = band_power(&e[..8000], 20_000.0, 8000.0, 8500.0);
        assert!(
            (10.0 * (p1 / p2).log10()).abs() < 1.0,
            "not white: {p1} {p2}"
        );
    }
}

#[test]
fn noise_density_sets_variance() {
    let gb = gearbox();
    let sim = ring_signal(&gb, 4.0);
    let mut cfg = quiet();
    let clean = to64(&measure(&sim, &gb, &cfg, 3).unwrap().channels[0]);
    cfg.noise.mode = NoiseMode::Density;
    cfg.noise.density_m_s2_per_rthz = 2e-3;
    let (m, rep) = measure_with_report(&sim, &gb, &cfg, 3).unwrap();
    let e: Vec<f64> = to64(&m.channels[0])
        .iter()
        .zip(&clean)
        .map(|(a, b)| a - b)
        .collect();
    let expected = 2e-3f64.powi(2) * 10_000.0; // D² f_s/2
    assert!((rep.noise_sigma[0].powi(2) / expected - 1.0).abs() < 1e-12);
    assert!(
        (var(&e) / expected - 1.0).abs() < 0.03,
        "{} vs {expected}",
        var(&e)
    );
}

#[test]
fn pink_noise_has_equal_power_per_octave() {
    let gb = gearbox();
    let sim = ring_signal(&gb, 1.0);
    let mut cfg = quiet();
    let clean = to64(&measure(&sim, &gb, &cfg, 5).unwrap().channels[0]);
    cfg.noise.mode = NoiseMode::Snr;
    cfg.noise.pink_fraction = 1.0;
    cfg.noise.snr_db = 10.0;
    let m = measure(&sim, &gb, &cfg, 5).unwrap();
    let e: Vec<f64> = to64(&m.channels[0])
        .iter()
        .zip(&clean)
        .map(|(a, b)| a - b)
        .collect();
    let measured = 10.0 * (var(&clean) / var(&e)).log10();
    assert!((measured - 10.0).abs() < 0.05, "{measured}"); // pink is normalised exactly
                                                           // 1/f: one octave at 100–200 Hz carries the same power as 400–800 Hz (white: 4× less).
    let lo = band_power(&e, 20_000.0, 100.0, 200.0);
    let hi = band_power(&e, 20_000.0, 400.0, 800.0);
    let ratio_db = 10.0 * (lo / hi).log10();
    assert!(ratio_db.abs() < 1.5, "pink octave ratio {ratio_db} dB");
}

// ----------------------------------------------------------------------------------------
// ADC
// ----------------------------------------------------------------------------------------

#[test]
fn adc_clips_and_quantises_with_step_range_over_2_pow_bits() {
    let gb = gearbox();
    let sim = ring_signal(&gb, 0.5);
    let cfg0 = quiet();
    let clean = to64(&measure(&sim, &gb, &cfg0, 1).unwrap().channels[0]);
    let peak = clean.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut cfg = cfg0.clone();
    cfg.adc.enabled = true;
    cfg.adc.bits = 8;
    let fs_adc = 0.6 * peak;
    cfg.adc.full_scale_m_s2 = Some(fs_adc);
    let (m, rep) = measure_with_report(&sim, &gb, &cfg, 1).unwrap();
    let step = 2.0 * fs_adc / 256.0;
    assert!((rep.quantisation_step[0] / step - 1.0).abs() < 1e-12);
    assert_eq!(rep.full_scale[0], fs_adc);
    let out = to64(&m.channels[0]);
    let mut expected_clipped = 0;
    for (o, c) in out.iter().zip(&clean) {
        let code = o / step;
        assert!(
            (code - code.round()).abs() < 1e-4,
            "not on the grid: {code}"
        );
        assert!(code.round() >= -128.0 && code.round() <= 127.0);
        if *c > fs_adc - step / 2.0 || *c < -fs_adc - step / 2.0 {
            expected_clipped += 1;
        } else {
            assert!(
                (o - c).abs() <= step / 2.0 * (1.0 + 1e-6),
                "error beyond step/2"
            );
        }
    }
    assert!(expected_clipped > 100);
    assert!(
        (rep.clipped[0] as i64 - expected_clipped as i64).abs() <= 2,
        "{} vs {expected_clipped}",
        rep.clipped[0]
    );
    let max = out.iter().cloned().fold(f64::MIN, f64::max);
    let min = out.iter().cloned().fold(f64::MAX, f64::min);
    assert!((max - (fs_adc - step)).abs() < 1e-5 * fs_adc);
    assert!((min + fs_adc).abs() < 1e-5 * fs_adc);
    // the set of levels used is spaced by exactly one step
    let mut codes: Vec<i64> = out.iter().map(|o| (o / step).round() as i64).collect();
    codes.sort();
    codes.dedup();
    assert!(codes.windows(2).filter(|w| w[1] - w[0] == 1).count() > 200);

    // Auto-ranging: FS = headroom × clean peak, no clipping without noise.
    cfg.adc.full_scale_m_s2 = None;
    cfg.adc.bits = 16;
    let (_, rep) = measure_with_report(&sim, &gb, &cfg, 1).unwrap();
    assert_eq!(rep.clipped[0], 0);
    assert!((rep.full_scale[0] / (4.0 * peak) - 1.0).abs() < 1e-6);
}

// ----------------------------------------------------------------------------------------
// Filters
// ----------------------------------------------------------------------------------------

#[test]
fn resonance_peaks_at_set_frequency() {
    let fs = 20_000.0;
    for (f0, zeta, g) in [(500.0, 0.05, 1.0), (3000.0, 0.02, 2.5), (9000.0, 0.01, 0.7)] {
        let bq = Biquad::resonance(f0, zeta, g, fs);
        assert!(bq.pole_radius() < 1.0);
        let (mut fbest, mut mbest) = (0.0, 0.0);
        let mut f = 1.0;
        while f < fs / 2.0 {
            let m = bq.magnitude(f, fs);
            if m > mbest {
                mbest = m;
                fbest = f;
            }
            f += 0.5;
        }
        assert!((fbest / f0 - 1.0).abs() < 0.01, "peak at {fbest}, set {f0}");
        assert!((mbest / g - 1.0).abs() < 1e-3, "peak gain {mbest}, set {g}");
    }

    // End to end: an impulse on the ring through a housing with one 3 kHz mode.
    let gb = gearbox();
    let mut sim = synth(&gb, fs, 0.5, 0.0, 0.0, 0.0);
    let ix = dof(&sim, "ring.x");
    sim.acceleration[ix][100] = 1.0;
    let mut cfg = quiet();
    cfg.housing.direct_gain = 0.0;
    cfg.housing.resonances = vec![Resonance {
        frequency_hz: 3000.0,
        damping_ratio: 0.02,
        gain: 3.0,
    }];
    let y = to64(&measure(&sim, &gb, &cfg, 0).unwrap().channels[0]);
    let (mut fbest, mut abest) = (0.0, 0.0);
    let mut f = 100.0;
    while f < 9000.0 {
        let a = amplitude_at(&y, fs, f);
        if a > abest {
            abest = a;
            fbest = f;
        }
        f += 5.0;
    }
    assert!(
        (fbest / 3000.0 - 1.0).abs() < 0.01,
        "impulse response peak at {fbest}"
    );
}

/// Exact magnitude of a bilinear (prewarped) Butterworth: the analog response at the warped
/// frequency tan(πf/f_s)/tan(πf_c/f_s).
fn butterworth_mag(f: f64, fc: f64, fs: f64, order: u32, high: bool) -> f64 {
    let r = (PI * f / fs).tan() / (PI * fc / fs).tan();
    let r = if high { 1.0 / r } else { r };
    1.0 / (1.0 + r.powi(2 * order as i32)).sqrt()
}

#[test]
fn band_limits_attenuate_as_designed() {
    let fs = 20_000.0;
    for order in [2, 4, 6, 8] {
        let lp = Cascade::butterworth_lowpass(order, 2000.0, fs);
        let hp = Cascade::butterworth_highpass(order, 10.0, fs);
        let db = |m: f64| 20.0 * m.log10();
        assert!((db(lp.magnitude(2000.0, fs)) + 3.0103).abs() < 1e-3);
        assert!((db(hp.magnitude(10.0, fs)) + 3.0103).abs() < 1e-3);
        for f in [1.0, 5.0, 20.0, 500.0, 1000.0, 4000.0, 8000.0, 9900.0] {
            let (m_lp, e_lp) = (
                lp.magnitude(f, fs),
                butterworth_mag(f, 2000.0, fs, order, false),
            );
            let (m_hp, e_hp) = (
                hp.magnitude(f, fs),
                butterworth_mag(f, 10.0, fs, order, true),
            );
            assert!((db(m_lp) - db(e_lp)).abs() < 0.01, "lp {order} at {f}");
            assert!((db(m_hp) - db(e_hp)).abs() < 0.01, "hp {order} at {f}");
        }
        // an octave beyond each corner: ≈ −6·order dB
        assert!(db(hp.magnitude(5.0, fs)) < -6.0 * order as f64 + 0.5);
        assert!(db(lp.magnitude(4000.0, fs)) < -6.0 * order as f64);
        for s in &lp.sections {
            assert!(s.pole_radius() < 1.0);
        }
    }

    // End to end: steady-state sinusoids through the default band (10 Hz order 2, 0.4 f_s
    // = 8 kHz order 4), stationary carrier so ring.x maps straight onto the radial axis.
    let gb = gearbox();
    let mut cfg = quiet();
    cfg.band = Default::default();
    for f in [5.0, 10.0, 40.0, 1000.0, 8000.0, 9000.0] {
        let mut sim = synth(&gb, fs, 2.0, 0.0, 0.0, 0.0);
        let ix = dof(&sim, "ring.x");
        sim.acceleration[ix] = (0..sim.len())
            .map(|i| (TAU * f * i as f64 / fs).sin())
            .collect();
        let y = to64(&measure(&sim, &gb, &cfg, 0).unwrap().channels[0]);
        let a = amplitude_at(&y[20_000..], fs, f); // skip the 10 Hz transient
        let e = butterworth_mag(f, 10.0, fs, 2, true) * butterworth_mag(f, 8000.0, fs, 4, false);
        assert!((a / e - 1.0).abs() < 0.01, "{f} Hz: {a} vs {e}");
    }
}

// ----------------------------------------------------------------------------------------
// Tachometer
// ----------------------------------------------------------------------------------------

fn rising_edges(x: &[bool]) -> Vec<usize> {
    (1..x.len()).filter(|&i| x[i] && !x[i - 1]).collect()
}

#[test]
fn tach_pulse_count_is_revolutions_times_pulses_per_rev() {
    let gb = gearbox();
    let (c0, s0) = (0.3, 0.1);
    let sim = synth(&gb, 20_000.0, 2.0, 1000.0, c0, s0);
    let mut cfg = quiet();
    cfg.tach.enabled = true;
    cfg.tach.carrier_pulses_per_rev = 3;
    cfg.tach.sun_pulses_per_rev = 2;
    let (m, rep) = measure_with_report(&sim, &gb, &cfg, 9).unwrap();
    let tach = m.tach.unwrap();
    // levels: carrier 5 V, sun 2.5 V, both 7.5 V
    let carrier: Vec<bool> = tach.iter().map(|&v| v > 3.75).collect();
    let sun: Vec<bool> = tach
        .iter()
        .map(|&v| ((v / 2.5).round() as i64) % 2 == 1)
        .collect();
    for &v in &tach {
        assert!([0.0, 2.5, 5.0, 7.5].contains(&v), "level {v}");
    }
    let expect =
        |a0: f64, a1: f64, p: f64| ((a1 * p / TAU).floor() - (a0 * p / TAU).floor()) as usize;
    let n = sim.len();
    let ec = expect(sim.carrier_angle[0], sim.carrier_angle[n - 1], 3.0);
    let es = expect(sim.sun_angle[0], sim.sun_angle[n - 1], 2.0);
    assert_eq!(ec, 30); // 10 carrier revolutions × 3
    assert!(es == 66 || es == 67); // 33.3 sun revolutions × 2
    let rc = rising_edges(&carrier);
    let rs = rising_edges(&sun);
    assert_eq!(rc.len(), ec);
    assert_eq!(rs.len(), es);
    assert_eq!(rep.carrier_pulses, ec);
    assert_eq!(rep.sun_pulses, es);
    // Without jitter each rising edge is the first sample at or past the pulse angle.
    for &i in &rc {
        let u = sim.carrier_angle[i] * 3.0 / TAU;
        let up = sim.carrier_angle[i - 1] * 3.0 / TAU;
        assert!(u.floor() > up.floor(), "edge at {i} not at a pulse angle");
    }

    // Jitter moves edges by about σ but keeps the count.
    cfg.tach.jitter_s = 2e-4; // 4 samples
    let m2 = measure(&sim, &gb, &cfg, 9).unwrap();
    let carrier2: Vec<bool> = m2.tach.unwrap().iter().map(|&v| v > 3.75).collect();
    let rc2 = rising_edges(&carrier2);
    assert_eq!(rc2.len(), ec);
    let shifts: Vec<f64> = rc
        .iter()
        .zip(&rc2)
        .map(|(a, b)| *b as f64 - *a as f64)
        .collect();
    let rms = (shifts.iter().map(|s| s * s).sum::<f64>() / shifts.len() as f64).sqrt();
    assert!(rms > 1.5 && rms < 8.0, "jitter rms {rms} samples");
}

// ----------------------------------------------------------------------------------------
// Reproducibility
// ----------------------------------------------------------------------------------------

#[test]
fn same_seed_identical_different_seed_different() {
    let gb = gearbox();
    let sim = ring_signal(&gb, 0.5);
    let mut cfg = SensorConfig {
        planet1_radial_virtual: true,
        ..Default::default()
    };
    cfg.noise.pink_fraction = 0.3;
    cfg.drift.kind = DriftKind::RandomWalk;
    cfg.tach.jitter_s = 1e-4;
    cfg.accelerometers.push(gearsynth::sensor::Accelerometer {
        name: Some("acc_top".into()),
        angle_deg: 90.0,
        ..Default::default()
    });
    let a = measure(&sim, &gb, &cfg, 42).unwrap();
    let b = measure(&sim, &gb, &cfg, 42).unwrap();
    assert_eq!(a, b);
    for (x, y) in a.channels.iter().zip(&b.channels) {
        assert!(x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()));
    }
    let c = measure(&sim, &gb, &cfg, 43).unwrap();
    for (x, y) in a.channels.iter().zip(&c.channels) {
        let differ = x.iter().zip(y).filter(|(p, q)| p != q).count();
        assert!(
            differ > x.len() / 2,
            "different seeds must give different noise"
        );
    }
    assert_ne!(a.tach, c.tach);
    // Adding a channel leaves the first channel's noise unchanged (one stream per channel).
    let mut cfg1 = cfg.clone();
    cfg1.accelerometers.truncate(1);
    let d = measure(&sim, &gb, &cfg1, 42).unwrap();
    assert_eq!(d.channels[0], a.channels[0]);
    assert_eq!(
        a.channel_names,
        vec!["acc1", "acc_top", "planet1_radial_virtual"]
    );
    assert_eq!(a.units, vec!["m/s^2"; 3]);
}

// ----------------------------------------------------------------------------------------
// Frame transform and virtual channel
// ----------------------------------------------------------------------------------------

/// A ring held still in the fixed frame, offset by P, appears in the rotating frame as
/// q(t) = R(−θ_c) P with the matching q̇, q̈: the fixed-frame acceleration — what the sensor
/// sees — must vanish when the frame-rotation terms are included.
#[test]
fn frame_rotation_terms_cancel_for_a_ring_at_rest() {
    let gb = gearbox();
    let mut sim = synth(&gb, 20_000.0, 0.5, 6000.0, 0.2, 0.0); // f_c = 30 Hz
    let w = TAU * sim.kinematics.f_c;
    let (px, py) = (1e-5, -4e-6);
    let (ix, iy) = (dof(&sim, "ring.x"), dof(&sim, "ring.y"));
    for i in 0..sim.len() {
        let c = sim.carrier_angle[i];
        let (co, si) = (c.cos(), c.sin());
        // q = R(−c) P
        let (x, y) = (co * px + si * py, -si * px + co * py);
        // q̇ = −Ω J q,  q̈ = −Ω² q (uniform rotation)
        sim.displacement[ix][i] = x;
        sim.displacement[iy][i] = y;
        sim.velocity[ix][i] = w * y;
        sim.velocity[iy][i] = -w * x;
        sim.acceleration[ix][i] = -w * w * x;
        sim.acceleration[iy][i] = -w * w * y;
    }
    let mut cfg = quiet();
    let scale = w * w * px.hypot(py);
    let y = to64(&measure(&sim, &gb, &cfg, 0).unwrap().channels[0]);
    let peak = y[1..y.len() - 1].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(peak < 1e-6 * scale, "residual {peak} vs {scale}");
    cfg.frame_rotation_terms = false;
    let y = to64(&measure(&sim, &gb, &cfg, 0).unwrap().channels[0]);
    let peak = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(
        peak > 0.9 * scale,
        "without the terms the centripetal part shows: {peak}"
    );
}

/// A ring vibrating in the fixed frame, P(t) = (A sin ωt, B cos ω₂t), seen from the rotating
/// frame (q = R(−θ_c)P, q̇ = R(−θ_c)(Ṗ − ΩJP), q̈ = R(−θ_c)(P̈ − 2ΩJṖ − Ω²P)): a radial sensor
/// at 0° must read P̈_x, one at 90° P̈_y, a tangential one at 0° P̈_y — this fixes the sense of
/// the carrier-angle rotation in the projection.
#[test]
fn ring_body_projection_recovers_fixed_frame_vibration() {
    let gb = gearbox();
    let mut sim = synth(&gb, 20_000.0, 0.5, 6000.0, 0.4, 0.0); // f_c = 30 Hz
    let w = TAU * sim.kinematics.f_c;
    let (a, om) = (2e-6, TAU * 700.0);
    let (b, om2) = (1e-6, TAU * 1300.0);
    let (ix, iy) = (dof(&sim, "ring.x"), dof(&sim, "ring.y"));
    let mut pdd = Vec::new();
    for i in 0..sim.len() {
        let t = i as f64 / 20_000.0;
        let (p, pd, pa) = (
            [a * (om * t).sin(), b * (om2 * t).cos()],
            [a * om * (om * t).cos(), -b * om2 * (om2 * t).sin()],
            [
                -a * om * om * (om * t).sin(),
                -b * om2 * om2 * (om2 * t).cos(),
            ],
        );
        pdd.push(pa);
        let jv = |v: [f64; 2]| [-v[1], v[0]];
        let (jp, jpd) = (jv(p), jv(pd));
        let vel = [pd[0] - w * jp[0], pd[1] - w * jp[1]];
        let acc = [
            pa[0] - 2.0 * w * jpd[0] - w * w * p[0],
            pa[1] - 2.0 * w * jpd[1] - w * w * p[1],
        ];
        let c = sim.carrier_angle[i];
        let rt = |v: [f64; 2]| {
            [
                c.cos() * v[0] + c.sin() * v[1],
                -c.sin() * v[0] + c.cos() * v[1],
            ]
        };
        let (q, qd, qdd) = (rt(p), rt(vel), rt(acc));
        sim.displacement[ix][i] = q[0];
        sim.displacement[iy][i] = q[1];
        sim.velocity[ix][i] = qd[0];
        sim.velocity[iy][i] = qd[1];
        sim.acceleration[ix][i] = qdd[0];
        sim.acceleration[iy][i] = qdd[1];
    }
    let mut cfg = quiet();
    cfg.accelerometers[0].angle_deg = 0.0;
    cfg.accelerometers.push(gearsynth::sensor::Accelerometer {
        name: Some("at90".into()),
        angle_deg: 90.0,
        ..Default::default()
    });
    cfg.accelerometers.push(gearsynth::sensor::Accelerometer {
        name: Some("tan0".into()),
        angle_deg: 0.0,
        axis: gearsynth::sensor::Axis::Tangential,
        ..Default::default()
    });
    let m = measure(&sim, &gb, &cfg, 0).unwrap();
    let scale = a * om * om;
    for (i, pa) in pdd.iter().enumerate().take(sim.len() - 1).skip(1) {
        assert!(
            (m.channels[0][i] as f64 - pa[0]).abs() < 1e-4 * scale,
            "x at {i}"
        );
        assert!(
            (m.channels[1][i] as f64 - pa[1]).abs() < 1e-4 * scale,
            "y at {i}"
        );
        assert!(
            (m.channels[2][i] as f64 - pa[1]).abs() < 1e-4 * scale,
            "t at {i}"
        );
    }
}

#[test]
fn virtual_channel_is_planet1_radial() {
    let gb = gearbox();
    let mut sim = ring_signal(&gb, 0.2);
    let iz = dof(&sim, "planet1.zeta");
    sim.acceleration[iz] = (0..sim.len())
        .map(|i| (i as f64 * 0.37).sin() * 3.0)
        .collect();
    sim.displacement[iz] = (0..sim.len())
        .map(|i| (i as f64 * 0.11).cos() * 1e-6)
        .collect();
    let mut cfg = quiet();
    cfg.planet1_radial_virtual = true;
    cfg.virtual_impairments = false;
    let m = measure(&sim, &gb, &cfg, 0).unwrap();
    assert_eq!(m.channel_names, vec!["acc1", "planet1_radial_virtual"]);
    let v = &m.channels[1];
    for (a, b) in v.iter().zip(&sim.acceleration[iz]) {
        assert_eq!(*a, *b as f32);
    }
    assert_eq!(m.snr_db[1], f64::INFINITY);
    cfg.virtual_quantity = gearsynth::sensor::VirtualQuantity::Displacement;
    let m = measure(&sim, &gb, &cfg, 0).unwrap();
    assert_eq!(m.units[1], "m");
    assert_eq!(m.channels[1][5], sim.displacement[iz][5] as f32);
    // with impairments the virtual channel gets noise at the set SNR
    cfg.virtual_quantity = Default::default();
    cfg.virtual_impairments = true;
    cfg.noise.mode = NoiseMode::Snr;
    cfg.noise.snr_db = 20.0;
    let m = measure(&sim, &gb, &cfg, 0).unwrap();
    assert!((m.snr_db[1] - 20.0).abs() < 0.5, "{}", m.snr_db[1]);
}

/// The window selects the planet nearest the sensor: with only planet 3 vibrating, a sensor at
/// ψ_3 + θ_c sees it fully and a sensor opposite sees nothing.
#[test]
fn planet_acceleration_path_is_windowed_and_projected() {
    let gb = gearbox();
    let mut sim = synth(&gb, 20_000.0, 0.05, 0.0, 0.0, 0.0); // carrier at rest at θ_c = 0
    let iz = dof(&sim, "planet3.zeta");
    sim.acceleration[iz] = (0..sim.len()).map(|i| (i as f64 * 0.2).sin()).collect();
    let mut cfg = quiet();
    cfg.ring_gain = 0.0;
    cfg.ring_mesh_force_gain = 0.0;
    cfg.planet_acceleration_gain = 1.0;
    let psi3 = sim.planet_angles[2].to_degrees();
    cfg.accelerometers[0].angle_deg = psi3;
    cfg.accelerometers.push(gearsynth::sensor::Accelerometer {
        name: Some("opposite".into()),
        angle_deg: psi3 + 180.0,
        ..Default::default()
    });
    cfg.accelerometers.push(gearsynth::sensor::Accelerometer {
        name: Some("tangential".into()),
        angle_deg: psi3,
        axis: gearsynth::sensor::Axis::Tangential,
        ..Default::default()
    });
    let m = measure(&sim, &gb, &cfg, 0).unwrap();
    for (a, b) in m.channels[0].iter().zip(&sim.acceleration[iz]) {
        assert!((*a as f64 - b).abs() < 1e-6);
    }
    assert!(m.channels[1].iter().all(|&v| v == 0.0));
    assert!(m.channels[2].iter().all(|&v| v.abs() < 1e-6)); // ζ is radial
}

// ----------------------------------------------------------------------------------------
// Validation
// ----------------------------------------------------------------------------------------

#[test]
fn bad_config_values_name_the_field() {
    let cases = [
        ("noise = { snr_db = 500.0 }", "sensors.noise.snr_db"),
        (
            "noise = { pink_fraction = 1.5 }",
            "sensors.noise.pink_fraction",
        ),
        (
            "noise = { density_m_s2_per_rthz = -1.0 }",
            "sensors.noise.density_m_s2_per_rthz",
        ),
        ("adc = { bits = 1 }", "sensors.adc.bits"),
        (
            "adc = { full_scale_m_s2 = 0.0 }",
            "sensors.adc.full_scale_m_s2",
        ),
        ("adc = { auto_headroom = 0.5 }", "sensors.adc.auto_headroom"),
        ("band = { lowpass_order = 3 }", "sensors.band.lowpass_order"),
        (
            "band = { highpass_order = 10 }",
            "sensors.band.highpass_order",
        ),
        ("band = { highpass_hz = -1.0 }", "sensors.band.highpass_hz"),
        (
            "band = { highpass_hz = 100.0, lowpass_hz = 50.0 }",
            "sensors.band.lowpass_hz",
        ),
        ("window = { width_deg = 0.0 }", "sensors.window.width_deg"),
        ("window = { kappa = -2.0 }", "sensors.window.kappa"),
        (
            "accelerometers = [{ angle_deg = 400.0 }]",
            "sensors.accelerometers[0].angle_deg",
        ),
        (
            "accelerometers = [{ angle_deg = 0.0 }, { gain = 0.0 }]",
            "sensors.accelerometers[1].gain",
        ),
        (
            "accelerometers = [{ name = \"a\" }, { name = \"a\" }]",
            "sensors.accelerometers[1].name",
        ),
        (
            "accelerometers = []\nplanet1_radial_virtual = false",
            "sensors.accelerometers",
        ),
        ("ring_gain = -1.0", "sensors.ring_gain"),
        ("effective_mass_kg = 0.0", "sensors.effective_mass_kg"),
        (
            "housing = { resonances = [{ frequency_hz = -5.0 }] }",
            "sensors.housing.resonances[0].frequency_hz",
        ),
        (
            "housing = { resonances = [{ frequency_hz = 500.0, damping_ratio = 2.0 }] }",
            "sensors.housing.resonances[0].damping_ratio",
        ),
        (
            "drift = { frequency_hz = 0.0 }",
            "sensors.drift.frequency_hz",
        ),
        ("tach = { duty_cycle = 1.5 }", "sensors.tach.duty_cycle"),
        ("tach = { jitter_s = 0.5 }", "sensors.tach.jitter_s"),
        (
            "tach = { carrier_pulses_per_rev = 0 }",
            "sensors.tach.carrier_pulses_per_rev",
        ),
        ("tach = { high_level_v = 0.0 }", "sensors.tach.high_level_v"),
        ("unknown_key = 1", "sensors"),
        ("noise = { mode = \"loud\" }", "sensors"),
    ];
    for (text, field) in cases {
        let e = SensorConfig::from_toml(text).expect_err(text);
        assert!(e.is_input(), "{text}");
        match e {
            gearsynth::Error::Input(ie) => {
                assert_eq!(ie.field, field, "{text}: {}", ie.problem);
                assert!(!ie.problem.is_empty());
            }
            _ => unreachable!(),
        }
    }
    // a complete, valid table parses, with defaults for the rest
    let ok = SensorConfig::from_toml(
        "accelerometers = [{ name = \"top\", angle_deg = 90.0 }]\n\
         [noise]\nmode = \"density\"\ndensity_m_s2_per_rthz = 1e-3\n\
         [housing]\nresonances = [{ frequency_hz = 3500.0, damping_ratio = 0.03, gain = 2.0 }]\n",
    )
    .unwrap();
    assert_eq!(ok.accelerometers[0].name.as_deref(), Some("top"));
    assert_eq!(ok.band.highpass_hz, 10.0);
    assert_eq!(
        SensorConfig::from_toml("").unwrap(),
        SensorConfig::default()
    );

    // sampling-rate dependent checks happen in measure()
    let gb = gearbox();
    let sim = synth(&gb, 20_000.0, 0.01, 1000.0, 0.0, 0.0);
    let mut cfg = SensorConfig::default();
    cfg.housing.resonances = vec![Resonance {
        frequency_hz: 12_000.0,
        damping_ratio: 0.02,
        gain: 1.0,
    }];
    let e = measure(&sim, &gb, &cfg, 0).unwrap_err();
    assert!(
        matches!(e, gearsynth::Error::Input(ref ie) if ie.field == "sensors.housing.resonances[0].frequency_hz")
    );
    let mut cfg = SensorConfig::default();
    cfg.band.lowpass_hz = Some(10_000.0);
    let e = measure(&sim, &gb, &cfg, 0).unwrap_err();
    assert!(matches!(e, gearsynth::Error::Input(ref ie) if ie.field == "sensors.band.lowpass_hz"));
    // a simulation result without the planet DOFs is refused, naming what is missing
    let mut bad = sim.clone();
    bad.dof_names[9] = "planetX.zeta".into();
    let e = measure(&bad, &gb, &SensorConfig::default(), 0).unwrap_err();
    assert!(e.to_string().contains("planet1.zeta"), "{e}");
    // a non-finite simulation value is a numerical failure, not silently measured
    let mut nan = sim.clone();
    let ix = dof(&nan, "ring.x");
    nan.acceleration[ix][3] = f64::NAN;
    let e = measure(&nan, &gb, &SensorConfig::default(), 0).unwrap_err();
    assert!(matches!(e, gearsynth::Error::Numerical(_)), "{e}");
}
