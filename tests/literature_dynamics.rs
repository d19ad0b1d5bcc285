//! Dynamic response against the published findings of Chen & Shao (2013), Sec. 4.2
//! (Figs. 8–17, Eqs. 6–7 and 26), for the Table 2 gearbox at 1000 rpm, 300 N·m, N = 4.
//!
//! The response in the rotating frame is exactly periodic: one mesh cycle when healthy, Z_s mesh
//! cycles (1/f_e) with a sun crack, Z_p cycles (1/f_dp) with a planet crack. The spectra below
//! use record lengths that are whole periods and a sampling rate that is a multiple of the
//! fundamental (49 kHz = 4200 f_e = 2800 f_dp = 140 f_m, above twice the 21 kHz top mode), so
//! every line falls on a DFT bin and no window is needed.

use gearsynth::config::{ConfigFile, Simulation};
use gearsynth::signals::SimResult;
use gearsynth::simulate::simulate_fault;

const FS: f64 = 49_000.0;
const F_M: f64 = 350.0;
const F_E: f64 = 35.0 / 3.0;
const F_DP: f64 = 17.5;

fn config() -> ConfigFile {
    ConfigFile::chen2013()
}

fn run(spec: &str, samples: usize) -> SimResult {
    let c = config();
    let gb = c.gearbox().unwrap();
    let op = c.operating().unwrap();
    let sim = Simulation {
        sampling_rate_hz: FS,
        duration_s: samples as f64 / FS,
        settle_s: 0.05,
        rtol: 1e-6,
        integrator: Default::default(),
    };
    let fault = c.fault(spec).unwrap();
    let r = simulate_fault(&gb, fault.as_ref(), &op, &sim).unwrap();
    assert_eq!(r.len(), samples);
    r
}

fn zeta1(r: &SimResult) -> &[f64] {
    &r.displacement[r.dof("planet1.zeta").unwrap()]
}

/// Single-sided amplitude of the line at `f` (exact bin for whole-period records).
fn line(x: &[f64], f: f64) -> f64 {
    let n = x.len() as f64;
    let w = 2.0 * std::f64::consts::PI * f / FS;
    let (mut re, mut im) = (0.0, 0.0);
    let mean = x.iter().sum::<f64>() / n;
    for (i, v) in x.iter().enumerate() {
        let (s, c) = (w * i as f64).sin_cos();
        re += (v - mean) * c;
        im -= (v - mean) * s;
    }
    2.0 * (re * re + im * im).sqrt() / n
}

/// Healthy: the spectrum of planet-1 radial vibration holds only the mesh frequency 350 Hz
/// (Eq. 5, Sec. 4.1) and its harmonics (Fig. 15/16 dotted curves: "no sideband"). Record: 20
/// mesh cycles; check every bin up to 4 kHz: off-harmonic lines below 1e-6 of the 350 Hz line.
#[test]
fn healthy_mesh_line_350_hz() {
    let r = run("healthy", 2800);
    assert!((r.kinematics.f_m - F_M).abs() < 1e-9);
    let x = zeta1(&r);
    let a_m = line(x, F_M);
    assert!(a_m > 1e-10, "350 Hz line {a_m}");
    let df = FS / x.len() as f64; // 17.5 Hz
    let mut worst: f64 = 0.0;
    for k in 1..(4000.0 / df) as usize {
        let f = k as f64 * df;
        let harmonic = (f / F_M - (f / F_M).round()).abs() < 1e-9;
        if !harmonic {
            worst = worst.max(line(x, f) / a_m);
        }
    }
    assert!(
        worst < 1e-6,
        "off-harmonic line {worst:e} of the 350 Hz line"
    );
}

/// Energy fraction of `d` (squared) inside windows [t_k − 0.5 ms, t_k + 8 ms] of the given
/// instants, and the fraction in each window.
fn window_energy(d: &[f64], t0: f64, instants: &[f64]) -> (f64, Vec<f64>) {
    let total: f64 = d.iter().map(|v| v * v).sum();
    let mut per = vec![0.0; instants.len()];
    for (i, v) in d.iter().enumerate() {
        let t = t0 + i as f64 / FS;
        for (k, &tk) in instants.iter().enumerate() {
            if t >= tk - 0.5e-3 && t < tk + 8e-3 {
                per[k] += v * v;
            }
        }
    }
    let inside: f64 = per.iter().sum();
    (inside / total, per.iter().map(|p| p / total).collect())
}

/// Sun crack Crack2 Ds: impulses in planet-1 radial acceleration repeat every
/// 1/f_ds = 0.0214 s (Eq. 6, Fig. 9), one per planet contact of the cracked tooth, all four
/// visible at planet 1 (shapes differ). Check: ≥ 80% of the crack-induced energy (cracked minus
/// healthy) lies within 8.5 ms windows at the kinematic contact instants (0.0214 s apart, 40% of
/// the record), and each of the four windows holds ≥ 2%.
#[test]
fn sun_crack_impulse_spacing() {
    let n = 4200; // one sun revolution relative to the carrier, 1/f_e
    let h = run("healthy", n);
    let c = run("sun:crack2.Ds", n);
    let k = h.dof("planet1.zeta").unwrap();
    let d: Vec<f64> = c.acceleration[k]
        .iter()
        .zip(&h.acceleration[k])
        .map(|(a, b)| a - b)
        .collect();
    let spacing = 1.0 / c.kinematics.f_ds;
    assert!((spacing - 0.0214).abs() < 5e-5);
    // Sun tooth 0 enters the mesh of planet p at h = 7.5 p (mod 30) mesh cycles (phasing doc).
    let t0 = c.t0;
    let mut instants = Vec::new();
    let mut j = 0;
    loop {
        let t = j as f64 * spacing;
        if t > t0 + n as f64 / FS + 0.01 {
            break;
        }
        if t > t0 - 0.01 {
            instants.push(t);
        }
        j += 1;
    }
    let (frac, per) = window_energy(&d, t0, &instants);
    assert!(
        frac > 0.8,
        "energy in contact windows {frac}, per window {per:?}"
    );
    let big = per.iter().filter(|&&p| p > 0.02).count();
    assert!(big >= 4, "windows with ≥2% of the energy: {per:?}");
}

/// Planet crack Crack2 Dp on planet 1: impulses repeat every 1/f_dp = 0.0571 s (Eq. 7, Fig. 11).
/// Check: ≥ 80% of the crack-induced energy within 8.5 ms of the instants the cracked tooth
/// enters the sun mesh (every Z_p = 20 mesh cycles, 15% of the record).
#[test]
fn planet_crack_impulse_spacing() {
    let n = 5600; // two planet periods
    let h = run("healthy", n);
    let c = run("planet1:crack2.Dp", n);
    let k = h.dof("planet1.zeta").unwrap();
    let d: Vec<f64> = c.acceleration[k]
        .iter()
        .zip(&h.acceleration[k])
        .map(|(a, b)| a - b)
        .collect();
    let spacing = 1.0 / c.kinematics.f_dp;
    assert!((spacing - 0.0571).abs() < 5e-5);
    let instants: Vec<f64> = (0..6).map(|j| j as f64 * spacing).collect();
    let (frac, per) = window_energy(&d, c.t0, &instants);
    assert!(
        frac > 0.8,
        "energy in contact windows {frac}, per window {per:?}"
    );
}

/// Sideband spacing (Sec. 4.2, Figs. 15–16): with a sun crack the mesh lines are modulated by
/// f_e = 11.67 Hz (not f_ds = 46.67 Hz): the first sidebands f_m ± f_e exceed 0.1% of the mesh
/// line (the paper gives no amplitudes) and grow from the healthy case by > 100×. With a planet crack the spacing is
/// f_dp = 17.5 Hz (paper: 17.3–17.5 Hz): f_m ± f_dp likewise.
#[test]
fn sideband_spacing_sun_and_planet() {
    let n = 8400; // 2/f_e = 3/f_dp... (8400/49000 s = 2/f_e = 3/f_dp)
    let h = run("healthy", n);
    let s = run("sun:crack2.Ds", n);
    let p = run("planet1:crack2.Dp", n);
    let (xh, xs, xp) = (zeta1(&h), zeta1(&s), zeta1(&p));
    for (x, f, name) in [(xs, F_E, "sun"), (xp, F_DP, "planet")] {
        let am = line(x, F_M);
        for sb in [F_M - f, F_M + f] {
            let a = line(x, sb);
            let a0 = line(xh, sb);
            assert!(a > 1e-3 * am, "{name}: {sb} Hz line {a:e} vs mesh {am:e}");
            assert!(
                a > 100.0 * a0,
                "{name}: {sb} Hz cracked {a:e} vs healthy {a0:e}"
            );
        }
    }
}

/// Eq. 26 with N = 4: n_i + n_{i+1} = 4i, n_1 = 1 gives n = 1, 3, 5, 7, …; below ~1800 Hz the
/// sidebands f_m ± n f_e with n = 2, 4, 6 are suppressed (Fig. 15b). Check around f_m and 2 f_m
/// (both sides, n ≤ 7, all below 1800 Hz): mean amplitude of the even-n lines < 0.3 × that of
/// the odd-n lines.
#[test]
fn sun_crack_even_sidebands_suppressed_n4() {
    let n = 8400;
    let s = run("sun:crack2.Ds", n);
    let x = zeta1(&s);
    let (mut even, mut odd, mut ne, mut no) = (0.0, 0.0, 0, 0);
    for h in [1.0, 2.0] {
        for k in 1..=7 {
            for sign in [-1.0, 1.0] {
                let f = h * F_M + sign * k as f64 * F_E;
                assert!(f < 1800.0);
                let a = line(x, f);
                if k % 2 == 0 {
                    even += a;
                    ne += 1;
                } else {
                    odd += a;
                    no += 1;
                }
            }
        }
    }
    let (even, odd) = (even / ne as f64, odd / no as f64);
    assert!(
        even < 0.3 * odd,
        "even-n sidebands {even:e} vs odd-n {odd:e}"
    );
}

/// Crest factor is the most sensitive indicator and rises with crack size (Fig. 13b): planet-1
/// radial vibration for sun cracks Crack2 A → B → C → D → H, non-decreasing (2% slack for B,
/// which the paper calls hard to detect), and H at least 10% above A (the paper's Fig. 13 is
/// qualitative here; this model gives about +13%).
#[test]
fn crest_factor_rises_through_crack2() {
    let n = 4200;
    let mut cf = Vec::new();
    for case in ["A", "B", "C", "D", "H"] {
        let r = run(&format!("sun:crack2.{case}s"), n);
        cf.push(gearsynth::cli::simulate::time_stats(zeta1(&r)).crest_factor);
    }
    for w in cf.windows(2) {
        assert!(w[1] >= 0.98 * w[0], "crest factors A..H: {cf:?}");
    }
    assert!(cf[4] > 1.1 * cf[0], "crest factors A..H: {cf:?}");
}
