//! Published signal-model facts the features must reproduce.
//!
//! Source: McFadden, P. D. & Smith, J. D. (1985), "An explanation for the asymmetry of the
//! modulation sidebands about the tooth meshing frequency in epicyclic gear vibration",
//! Proc. IMechE C 199(1), 65–70; restated in physics.md §7 and used by Chen & Shao (2013)
//! Sec. 4.2 (Eq. 26) for the suppressed sidebands. The fixed-sensor signal of N equally spaced
//! planets is s(t) = Σ_n w(φ_n(t) − θ_sensor) a_n(t), φ_n = θ_c + ψ_n, with a Hann window w of
//! width 2π/N and ring-mesh vibration a_n(t) = cos(Z_r θ_c − 2π γ_rp,n),
//! γ_rp,n = frac(−Z_r ψ_n / 2π) (Parker & Lin 2004 phasing). Only carrier orders
//! o ≡ 0 (mod N) survive; for the paper's set (Z_r = 70, N = 4) the peaks sit at orders 68 and
//! 72, not at the mesh order 70.
//!
//! Expected amplitudes: with w(u) = Σ_k c_k e^{iku}, A(o) = N |c_{o − Z_r}| for o ≡ 0 (mod N),
//! where for the Hann window of half-width a = π/N
//! c_k = (1/4π) [2 sin(k a)/k + sin((N − k) a)/(N − k) + sin((N + k) a)/(N + k)]
//! (limits taken at k = 0, ±N). For N = 4, k = ±2: c = 1/(3π), A = 4/(3π) = 0.4244.
//! Tolerance: the record holds 5 whole carrier revolutions (exact bins), so the only error is
//! f32 storage of the signal and the window's own truncation between samples: 1e-3 relative on
//! the peaks, and the cancelled orders below 1e-4 of the peak.

use std::f64::consts::PI;

use gearsynth::features::sideband::{carrier_order_amplitude, surviving_orders_around};
use gearsynth::features::tsa::{order_sets, tsa, Domain};
use gearsynth::features::{FeatureConfig, FeatureEngine};

/// Fourier coefficient c_k of the periodic Hann window of width 2π/N.
fn hann_coeff(k: i64, n: usize) -> f64 {
    let a = PI / n as f64;
    let nn = n as f64;
    let kf = k as f64;
    let term = |m: f64| if m.abs() < 1e-12 { a } else { (m * a).sin() / m };
    (2.0 * term(kf) + term(nn - kf) + term(nn + kf)) / (4.0 * PI)
}

/// Fixed-sensor planet-pass signal of physics.md §7 at constant carrier speed f_c.
fn planet_pass_signal(z_r: u32, planets: usize, f_c: f64, fs: f64, n: usize) -> (Vec<f32>, Vec<f64>) {
    let theta_sensor = 0.3; // arbitrary sensor position (rad)
    let psi: Vec<f64> = (0..planets).map(|p| 2.0 * PI * p as f64 / planets as f64).collect();
    let gamma: Vec<f64> = psi
        .iter()
        .map(|&s| (-(z_r as f64) * s / (2.0 * PI)).rem_euclid(1.0))
        .collect();
    let half = PI / planets as f64;
    let mut theta_c = Vec::with_capacity(n);
    let x = (0..n)
        .map(|i| {
            let th = 2.0 * PI * f_c * i as f64 / fs;
            theta_c.push(th);
            let mut s = 0.0;
            for p in 0..planets {
                let d = (th + psi[p] - theta_sensor + PI).rem_euclid(2.0 * PI) - PI;
                if d.abs() < half {
                    let w = 0.5 * (1.0 + (planets as f64 * d).cos());
                    s += w * (z_r as f64 * th - 2.0 * PI * gamma[p]).cos();
                }
            }
            s as f32
        })
        .collect();
    (x, theta_c)
}

/// Paper set: Z_r = 70, N = 4, 1000 rpm on the sun → f_c = 5 Hz, f_m = 350 Hz; 1 s at 20 kHz.
#[test]
fn planet_pass_peaks_at_orders_68_and_72_not_70() {
    let (z_r, planets, f_c, fs, n) = (70u32, 4usize, 5.0, 20_000.0, 20_000usize);
    let (x, theta_c) = planet_pass_signal(z_r, planets, f_c, fs, n);
    let mut eng = FeatureEngine::new(FeatureConfig::default()).unwrap();
    let spec = eng.amplitude_spectrum(&x, fs);

    let expect = 4.0 / (3.0 * PI);
    assert!((hann_coeff(2, 4) * 4.0 - expect).abs() < 1e-12);
    let a68 = carrier_order_amplitude(&spec, 68.0, f_c);
    let a70 = carrier_order_amplitude(&spec, 70.0, f_c);
    let a72 = carrier_order_amplitude(&spec, 72.0, f_c);
    assert!((a68 / expect - 1.0).abs() < 1e-3, "A(68) = {a68}, expected {expect}");
    assert!((a72 / expect - 1.0).abs() < 1e-3, "A(72) = {a72}, expected {expect}");
    assert!(a70 < 1e-4 * a72, "A(70) = {a70} must cancel");
    assert_eq!(surviving_orders_around(1, z_r, planets), (68, 72));

    // Every carrier order 50..=90: present iff o ≡ 0 (mod 4), with amplitude N |c_{o−70}|.
    let mut peak = (0, 0.0);
    for o in 50..=90i64 {
        let a = carrier_order_amplitude(&spec, o as f64, f_c);
        if o % 4 == 0 {
            let e = planets as f64 * hann_coeff(o - 70, planets).abs();
            assert!((a - e).abs() < 1e-3 * expect, "order {o}: {a} vs {e}");
        } else {
            assert!(a < 1e-4 * expect, "order {o} should cancel: {a}");
        }
        if a > peak.1 {
            peak = (o, a);
        }
    }
    assert!(peak.0 == 68 || peak.0 == 72, "largest order {}", peak.0);

    // The carrier-angle TSA shows the same order structure (exact orders of one revolution).
    let (avg, revs) = tsa(&x, &theta_c, Some(512));
    assert_eq!(revs, 4);
    let p = avg.len();
    let order_amp = |o: usize| {
        let (mut re, mut im) = (0.0, 0.0);
        for (j, v) in avg.iter().enumerate() {
            let ph = 2.0 * PI * (o * j) as f64 / p as f64;
            re += v * ph.cos();
            im -= v * ph.sin();
        }
        2.0 * (re * re + im * im).sqrt() / p as f64
    };
    assert!((order_amp(68) / expect - 1.0).abs() < 1e-3);
    assert!((order_amp(72) / expect - 1.0).abs() < 1e-3);
    assert!(order_amp(70) < 1e-4 * expect);
    // ... and the carrier-domain regular orders used for FM4/NA4 contain 68 and 72.
    let sets = order_sets(Domain::Carrier, 30, z_r, 20, planets, p / 2 - 1);
    assert!(sets.mesh.contains(&68) && sets.mesh.contains(&72));
}

/// Three planets with Z_r = 72 (Chen & Shao 2013 Sec. 4.2, Fig. 17a set): Z_r ≡ 0 (mod 3), so
/// the mesh order 72 itself survives and is the peak, with amplitude N c_0 = N · (1/2N) = 1/2.
#[test]
fn three_planets_ring_72_keeps_mesh_order() {
    let (z_r, planets, f_c, fs, n) = (72u32, 3usize, 5.0, 20_000.0, 20_000usize);
    let (x, _) = planet_pass_signal(z_r, planets, f_c, fs, n);
    let mut eng = FeatureEngine::new(FeatureConfig::default()).unwrap();
    let spec = eng.amplitude_spectrum(&x, fs);
    let a72 = carrier_order_amplitude(&spec, 72.0, f_c);
    assert!((a72 - 0.5).abs() < 1e-3 * 0.5, "A(72) = {a72}");
    for o in [70.0, 71.0, 73.0, 74.0] {
        assert!(carrier_order_amplitude(&spec, o, f_c) < 1e-4);
    }
    assert_eq!(surviving_orders_around(1, z_r, planets), (72, 72));
}
