//! Physics of the fixed housing channel: what a crack does to the accelerometer on the ring
//! housing, through the structural path of `src/sensor/path.rs` (ring modes driven by the
//! moving ring–planet mesh forces, housing mount mode driven by the bearing reactions, ring
//! body), for the Chen & Shao (2013) gearbox at its operating point (1000 rpm, 300 N·m, N = 4).
//!
//! "Fault part" = RMS(x_cracked − x_healthy) / RMS(x_healthy) of the same run without noise:
//! the share of the channel that the crack changes. The thresholds are the acceptance targets
//! of the housing-path work (gearsynth 0.2.0, whose flat windowed path this replaces, measured
//! 1.9 % for crack2 Hs, 1.3 % for Ds, 1.7 % for planet-1 Hp, and a TE ratio of 0.27). They are
//! self-consistency targets of the model, not literature values.

use std::f64::consts::PI;

use gearsynth::antialias::{self, AntiAlias};
use gearsynth::config::{ConfigFile, Gearbox, Operating, Simulation};
use gearsynth::sensor::path::{Mode, ThinRing};
use gearsynth::sensor::{measure_referenced, measure_with_report, NoiseMode, SensorConfig};
use gearsynth::signals::SimResult;
use gearsynth::stiffness;

const FS: f64 = 20_000.0;

fn config(te_um: Option<f64>) -> ConfigFile {
    let mut text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/chen2013.toml"
    ))
    .unwrap();
    if let Some(te) = te_um {
        text = text.replace(
            "transmission_error_um = 10.0",
            &format!("transmission_error_um = {te}"),
        );
    }
    ConfigFile::parse(&text, "chen2013.toml").unwrap()
}

fn run(c: &ConfigFile, spec: &str, duration: f64) -> (Gearbox, SimResult) {
    let gb = c.gearbox().unwrap();
    let op: Operating = c.operating().unwrap();
    let sim = Simulation {
        sampling_rate_hz: FS,
        duration_s: duration,
        settle_s: 0.1,
        rtol: gearsynth::config::default_rtol(),
        integrator: Default::default(),
    };
    let fault = c.fault(spec).unwrap();
    let tables = stiffness::fault_tables(&gb, fault.as_ref()).unwrap();
    let r = antialias::simulate(&gb, &tables, &op, &sim, &AntiAlias::default()).unwrap();
    (gb, r)
}

/// Default sensor (one radial accelerometer at 0°, structural path), without noise or ADC.
fn noiseless() -> SensorConfig {
    let mut s = SensorConfig::default();
    s.noise.mode = NoiseMode::None;
    s.adc.enabled = false;
    s.tach.enabled = false;
    s
}

fn channel(gb: &Gearbox, sim: &SimResult, cfg: &SensorConfig) -> Vec<f64> {
    let (m, _) = measure_with_report(sim, gb, cfg, 0).unwrap();
    m.channels[0].iter().map(|&v| v as f64).collect()
}

fn rms(x: &[f64]) -> f64 {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64).sqrt()
}

fn fault_part(x: &[f64], h: &[f64]) -> f64 {
    let d: Vec<f64> = x.iter().zip(h).map(|(a, b)| a - b).collect();
    rms(&d) / rms(h)
}

#[test]
fn crack_reaches_the_housing_channel_and_grows_with_size() {
    let c = config(None);
    let cfg = noiseless();
    let (gb, h) = run(&c, "healthy", 1.0);
    let xh = channel(&gb, &h, &cfg);
    let part = |spec: &str| {
        let (gb, s) = run(&c, spec, 1.0);
        fault_part(&channel(&gb, &s, &cfg), &xh)
    };
    let (bs, cs, ds, hs) = (
        part("sun:crack2.Bs"),
        part("sun:crack2.Cs"),
        part("sun:crack2.Ds"),
        part("sun:crack2.Hs"),
    );
    let hp = part("planet1:crack2.Hp");
    eprintln!(
        "fault part: Bs {:.2}% Cs {:.2}% Ds {:.2}% Hs {:.2}% planet1 Hp {:.2}%",
        100.0 * bs,
        100.0 * cs,
        100.0 * ds,
        100.0 * hs,
        100.0 * hp
    );
    assert!(hs >= 0.05, "sun crack2.Hs fault part {hs}");
    assert!(ds >= 0.035, "sun crack2.Ds fault part {ds}");
    assert!(hp >= 0.05, "planet1 crack2.Hp fault part {hp}");
    assert!(bs < cs && cs < ds && ds < hs, "{bs} {cs} {ds} {hs}");
}

#[test]
fn fault_part_is_not_drowned_by_the_transmission_error_line() {
    let cfg = noiseless();
    let part = |te: f64| {
        let c = config(Some(te));
        let (gb, h) = run(&c, "healthy", 0.5);
        let (_, s) = run(&c, "sun:crack2.Hs", 0.5);
        fault_part(&channel(&gb, &s, &cfg), &channel(&gb, &h, &cfg))
    };
    let (p10, p2) = (part(10.0), part(2.0));
    eprintln!(
        "Hs fault part at TE 10 um {:.2}%, at 2 um {:.2}%: ratio {:.3}",
        100.0 * p10,
        100.0 * p2,
        p10 / p2
    );
    assert!(p10 / p2 >= 0.5, "ratio {}", p10 / p2);
}

/// Envelope spectrum amplitude at `f` of x band-passed to [lo, hi] (FFT band-pass, analytic
/// signal by the FFT), Hann-windowed.
fn envelope_line(x: &[f64], lo: f64, hi: f64, f: f64) -> f64 {
    use realfft::num_complex::Complex;
    use rustfft::FftPlanner;
    let n = x.len();
    let mut p = FftPlanner::<f64>::new();
    let fwd = p.plan_fft_forward(n);
    let inv = p.plan_fft_inverse(n);
    let mut z: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
    fwd.process(&mut z);
    for (k, v) in z.iter_mut().enumerate() {
        let fk = k as f64 * FS / n as f64;
        // analytic signal: keep positive frequencies in the band, doubled
        *v = if k < n / 2 && fk >= lo && fk <= hi {
            *v * 2.0
        } else {
            Complex::new(0.0, 0.0)
        };
    }
    inv.process(&mut z);
    let env: Vec<f64> = z.iter().map(|v| v.norm() / n as f64).collect();
    let m = env.iter().sum::<f64>() / n as f64;
    let (mut best, mut wsum) = (0.0f64, 0.0);
    for i in 0..n {
        wsum += 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos();
    }
    // largest of the bins within ±1 bin of f
    let df = FS / n as f64;
    for off in [-df, 0.0, df] {
        let w = 2.0 * PI * (f + off) / FS;
        let (mut re, mut im) = (0.0, 0.0);
        for (i, v) in env.iter().enumerate() {
            let hw = 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos();
            let (s, c) = (w * i as f64).sin_cos();
            re += (v - m) * hw * c;
            im -= (v - m) * hw * s;
        }
        best = best.max(2.0 * (re * re + im * im).sqrt() / wsum);
    }
    best
}

#[test]
fn envelope_shows_the_sun_fault_frequency_at_the_default_noise() {
    // default sensor: 30 dB SNR referred to the healthy twin, 24-bit ADC
    let c = config(None);
    let cfg = SensorConfig::default();
    let (gb, h) = run(&c, "healthy", 1.0);
    let (_, s) = run(&c, "sun:crack2.Hs", 1.0);
    let (mh, rh) = measure_with_report(&h, &gb, &cfg, 11).unwrap();
    let (ms, rs) = measure_referenced(&s, &gb, &cfg, 12, Some(&rh.clean_rms)).unwrap();
    // the noise level does not depend on the label
    let rel = (rh.noise_sigma[0] / rs.noise_sigma[0] - 1.0).abs();
    assert!(rel < 1e-12, "{:?} vs {:?}", rh.noise_sigma, rs.noise_sigma);
    let xh: Vec<f64> = mh.channels[0].iter().map(|&v| v as f64).collect();
    let xs: Vec<f64> = ms.channels[0].iter().map(|&v| v as f64).collect();
    let f_ds = 4.0 * (1000.0 / 60.0) * (1.0 - 30.0 / 100.0);
    for k in [1.0, 2.0] {
        let (eh, es) = (
            envelope_line(&xh, 1000.0, 8000.0, k * f_ds),
            envelope_line(&xs, 1000.0, 8000.0, k * f_ds),
        );
        let db = 20.0 * (es / eh).log10();
        eprintln!("envelope at {k} f_ds: healthy {eh:.4}, Hs {es:.4}: {db:+.1} dB");
        assert!(db >= 6.0, "{k} f_ds: {db} dB");
    }
    // and the fault is above the noise floor: fault RMS / noise sigma >= 0 dB
    let xh0 = channel(&gb, &h, &noiseless());
    let xs0 = channel(&gb, &s, &noiseless());
    let d: Vec<f64> = xs0.iter().zip(&xh0).map(|(a, b)| a - b).collect();
    let ratio_db = 20.0 * (rms(&d) / rs.noise_sigma[0]).log10();
    eprintln!("fault RMS / noise sigma: {ratio_db:+.1} dB");
    assert!(ratio_db >= 0.0, "{ratio_db} dB");
}

#[test]
fn healthy_gearbox_is_exactly_symmetric_so_bearing_and_ring_body_paths_are_silent() {
    // With equally spaced planets, Z_s and Z_r ≡ 2 (mod 4) and no manufacturing errors, the
    // sun, carrier and ring centres do not move in translation: only a crack (or an asymmetry)
    // puts anything on the bearing and ring-body paths.
    let c = config(None);
    let mut cfg = noiseless();
    cfg.structure.ring_mesh_gain = 0.0; // bearing path and ring body only
    let (gb, h) = run(&c, "healthy", 0.3);
    let (_, s) = run(&c, "sun:crack2.Hs", 0.3);
    let full = channel(&gb, &h, &noiseless());
    let xh = channel(&gb, &h, &cfg);
    let xs = channel(&gb, &s, &cfg);
    eprintln!(
        "bearing + ring body: healthy {:.3e}, cracked {:.3e}, full healthy channel {:.3e} m/s^2",
        rms(&xh),
        rms(&xs),
        rms(&full)
    );
    assert!(rms(&xh) < 1e-6 * rms(&full), "{}", rms(&xh));
    assert!(rms(&xs) > 1e-2 * rms(&full), "{}", rms(&xs));
}

#[test]
fn thin_ring_modes_follow_hoppe() {
    let gb = config(None).gearbox().unwrap();
    let ring = ThinRing::of(&gb, None).unwrap();
    let f: Vec<f64> = (2..=5).map(|n| ring.mode(n, 0.02).frequency_hz).collect();
    // Hoppe: f_n ∝ n(n²−1)/√(n²+1), so f_3/f_2 = √8 and f_4/f_2 = √(3600·5/(17·36)) exactly
    assert!((f[1] / f[0] - 8f64.sqrt()).abs() < 1e-12);
    assert!((f[2] / f[0] - (3600.0f64 * 5.0 / (17.0 * 36.0)).sqrt()).abs() < 1e-12);
    // closed form for n = 2 from the ring's own numbers
    let w2 = (ring.bending_stiffness / (ring.mass_per_length * ring.mean_radius_m.powi(4)) * 36.0
        / 5.0)
        .sqrt();
    assert!((f[0] - w2 / (2.0 * PI)).abs() < 1e-9 * f[0]);
    // the ring keeps the configured mass, μ 2πR = m_ring, and the backup-ratio rim
    let m = ring.mass_per_length * 2.0 * PI * ring.mean_radius_m;
    assert!((m - gb.ring.mass).abs() < 1e-12);
    assert!((ring.rim_thickness_m - 1.2 * 2.25 * 1.7e-3).abs() < 1e-12);
    eprintln!(
        "chen2013 ring: rim {:.2} mm, R {:.2} mm, modes {:?} Hz",
        ring.rim_thickness_m * 1e3,
        ring.mean_radius_m * 1e3,
        f.iter().map(|v| v.round()).collect::<Vec<_>>()
    );
    // a thicker rim is stiffer: f ∝ t^{3/2} at fixed μ
    let thick = ThinRing::of(&gb, Some(2.0 * ring.rim_thickness_m)).unwrap();
    assert!(thick.mode(2, 0.02).frequency_hz > 2.0 * f[0]);
}

#[test]
fn single_mode_accelerance_matches_closed_form() {
    let m = Mode {
        order: 0,
        frequency_hz: 2000.0,
        modal_mass_kg: 0.6,
        damping_ratio: 0.02,
    };
    let bq = m.biquad(FS);
    // at resonance: |H| = 1/(2ζm) exactly, phase +90° (−ω²/(2iζω²m) = i/(2ζm)) within 0.1°
    let (re, im) = bq.response(m.frequency_hz, FS);
    let (cre, cim) = m.accelerance(m.frequency_hz);
    assert!((re.hypot(im) - 1.0 / (2.0 * 0.02 * 0.6)).abs() < 1e-9 * im);
    assert!((re.atan2(im)).abs() < 0.1f64.to_radians() && cre.abs() < 1e-9 * cim);
    // stiffness line and either side of the peak: within 0.2 % of the closed form
    for f in [100.0, 350.0, 1000.0, 1500.0, 1950.0, 2100.0, 3000.0] {
        let d = bq.magnitude(f, FS);
        let (a, b) = m.accelerance(f);
        let c = a.hypot(b);
        assert!((d / c - 1.0).abs() < 2e-3, "{f} Hz: {d} vs {c}");
    }
    assert!((m.accelerance(1e7).0 - 1.0 / 0.6).abs() < 1e-3);
    // a driven sine reaches the closed-form steady-state amplitude
    let f = 1200.0;
    let n = 20_000;
    let x: Vec<f64> = (0..n)
        .map(|i| (2.0 * PI * f * i as f64 / FS).sin())
        .collect();
    let mut y = vec![0.0; n];
    gearsynth::sensor::path::filter_warm(bq, &x, 0, &mut y);
    let amp = y[n / 2..].iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let (a, b) = m.accelerance(f);
    assert!((amp / a.hypot(b) - 1.0).abs() < 0.01, "{amp}");
    // free decay after an impulse: envelope decays as exp(−ζω t)
    let mut imp = vec![0.0; n];
    imp[0] = 1.0;
    let mut r = vec![0.0; n];
    gearsynth::sensor::path::filter_warm(bq, &imp, 0, &mut r);
    let peak = |a: usize, b: usize| r[a..b].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let (t1, t2) = (1000, 3000);
    let rate = (peak(t1, t1 + 20) / peak(t2, t2 + 20)).ln() / ((t2 - t1) as f64 / FS);
    let want = 0.02 * 2.0 * PI * 2000.0;
    assert!((rate / want - 1.0).abs() < 0.01, "decay {rate} vs {want}");
}
