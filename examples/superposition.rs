//! Is a constant-speed run with a torque fluctuation the sum of two simpler runs? A measurement
//! for the design of a cheaper form of such runs (issue 10), not a feature: **it is not**.
//!
//! At constant speed the model would be linear in its inputs (the sun torque T(t) and the
//! transmission error e(t)) if the stiffness tables were read at the kinematic mesh position.
//! They are read at the actual one, which includes the elastic wind-up of the gears under load
//! (`ContactSystem::mesh_state`, h_true = kinematic + h_vib). Had that been negligible, a run at
//! T(t) = T₀ + ΔT sin(2π f_T t) with transmission error e would be a run at T₀ with e
//! (periodic: one period of its steady state, `gearsynth::periodic`) plus a run at
//! ΔT sin(2π f_T t) without e (by Floquet e^{2πi f_T t} times a periodic function, so also from
//! one period of a cos and a sin run): benchmark-v1's constant-speed runs, half of them, all with
//! a torque fluctuation, would have cost ≈ 1/6 of their full simulations.
//!
//! Printed per series the default housing sensors read (ring accelerations, ring–planet forces):
//! RMS(full − (steady + fluctuation)) over the RMS of the full series and of the steady one's
//! vibration about its mean. With `static` as the sixth argument the same for constant torques
//! without transmission error: T₀ + ΔT against T₀ plus ΔT, pure linearity in the load.
//!
//! Measured 2026-12-24 (gearsynth 0.12.0, chen2013 gearbox at 1000 rpm, 0.1 s settling, 0.5 s
//! record), worst series ring.u acceleration / ring–planet force, in units of the steady
//! vibration: 300 ± 30 N·m at 5 Hz 0.12 / 0.011 (sun Crack2 H the same 0.12); `static`
//! 330 = 300 + 30 N·m 0.30 / 0.13, 303 = 300 + 3 N·m 0.030 / 0.012, 600 = 300 + 300 N·m 3.0 / 1.3,
//! The harmonics printed last show why: the amplitudes scale with the load exactly (ratio
//! 2.0000 at 600/300 N·m, 1.1000 at 330/300), but the waveform moves in time, 47.3 µs earlier
//! per 300 N·m at every harmonic (0.158 µs per N·m, 1.7 % of a mesh cycle): the contact changes
//! are placed at the nominal kinematics plus the static wind-up at the mean torque (module doc
//! of `gearsynth::simulate`), mostly the planet bearings' 1e8 N/m, and a shift is not a sum.
//! With the fluctuation run's contact changes placed by T₀'s wind-up instead (a temporary patch
//! of `simulate::prepare`, not in the code) the 300 ± 30 N·m case drops to 1.8e-3 / 7.3e-3
//! (healthy and sun Crack2 H alike): what is left is the stiffness read at the dynamic mesh
//! position, above the 5e-3 waveform limit of the accuracy contract on the forces. A periodic
//! form of torque-fluctuation runs would need that schedule and an error below the contract.
//!
//! `cargo run --release --example superposition [rpm] [T₀] [ΔT] [f_T] [fault] [static]`, e.g.
//! `1000 300 30 5 sun:crack2.H`.

use gearsynth::antialias::{self, AntiAlias};
use gearsynth::config::ConfigFile;
use gearsynth::sensor::{self, SensorConfig};
use gearsynth::signals::SimResult;
use gearsynth::stiffness::fault_tables;

/// The series of one family (accelerations or mesh forces) of a run.
type Family = fn(&SimResult) -> &Vec<Vec<f64>>;

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

fn main() {
    let arg = |i: usize| std::env::args().nth(i);
    let num = |i: usize, d: f64| arg(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (rpm, t0, dt, ft) = (num(1, 1000.0), num(2, 300.0), num(3, 30.0), num(4, 5.0));
    let fault_spec = arg(5).unwrap_or_else(|| "healthy".into());
    let cfg = ConfigFile::chen2013();
    let gb = cfg.gearbox().unwrap();
    let fault = cfg.fault(&fault_spec).unwrap();
    let tables = fault_tables(&gb, fault.as_ref()).unwrap();
    let mut sim = cfg.simulation().unwrap();
    sim.settle_s = 0.1;
    sim.duration_s = 0.5;
    let aa = AntiAlias::default();
    let outputs = sensor::required_outputs(&SensorConfig::default(), gb.planets);
    let run = |gb: &gearsynth::config::Gearbox, torque: f64, fluct: f64| -> SimResult {
        let mut op = cfg.operating().unwrap();
        op.speed_rpm = rpm;
        op.speed_end_rpm = rpm;
        op.torque_nm = torque;
        op.torque_fluctuation_nm = fluct;
        op.torque_fluctuation_hz = ft;
        antialias::simulate_outputs(gb, &tables, &op, &sim, &aa, Some(&outputs)).unwrap()
    };
    let mut no_te = gb.clone();
    no_te.transmission_error = 0.0;
    // `static`: a constant torque T₀ + ΔT against T₀ plus ΔT, no TE (linearity in the load).
    let (full, steady, fluct) = if arg(6).as_deref() == Some("static") {
        (
            run(&no_te, t0 + dt, 0.0),
            run(&no_te, t0, 0.0),
            run(&no_te, dt, 0.0),
        )
    } else {
        (run(&gb, t0, dt), run(&gb, t0, 0.0), run(&no_te, 0.0, dt))
    };
    let mut worst = (0.0, String::new());
    let mut report = |name: &str, a: &[f64], b: &[f64], c: &[f64]| {
        // Empty (not read by the sensors) or zero by symmetry (the ring translations of four
        // equally spaced planets, ≈ 1e-12 m/s²): nothing to compare.
        if a.is_empty() || rms(a) < 1e-6 {
            return;
        }
        let d: Vec<f64> = (0..a.len()).map(|i| a[i] - (b[i] + c[i])).collect();
        // The force series carry their mean; compare the vibration about it.
        let mean = a.iter().sum::<f64>() / a.len() as f64;
        let ac: Vec<f64> = a.iter().map(|v| v - mean).collect();
        let rel = rms(&d) / rms(&ac).max(1e-300);
        let fl = rms(c) / rms(&ac).max(1e-300);
        let mb = b.iter().sum::<f64>() / b.len() as f64;
        let vib = rms(&b.iter().map(|v| v - mb).collect::<Vec<_>>());
        println!(
            "{name:24} error {rel:.2e} of the signal, {:.2e} of the steady vibration (fluctuation part {fl:.2e}); rms {:.3e}",
            rms(&d) / vib.max(1e-300),
            rms(&ac)
        );
        if rel > worst.0 {
            worst = (rel, name.to_string());
        }
    };
    let families: [(&str, &[String], Family); 2] = [
        ("acc", &full.dof_names, |r| &r.acceleration),
        ("force", &full.mesh_names, |r| &r.mesh_force),
    ];
    for (family, names, series) in families {
        for (i, name) in names.iter().enumerate() {
            let [a, b, c] = [&full, &steady, &fluct].map(|r| &series(r)[i]);
            report(&format!("{family} {name}"), a, b, c);
        }
    }
    println!(
        "{fault_spec}, {rpm} rpm, {t0} N·m ± {dt} N·m at {ft} Hz: worst {:.2e} ({})",
        worst.0, worst.1
    );
    // Phase of the first mesh harmonics of the ring–planet-1 force, full run against the steady
    // one (Hann-windowed DFT at k f_m): a time shift τ shows as a phase growing as 2π k f_m τ.
    let fm = full.kinematics.f_m;
    let fs = full.sampling_rate_hz;
    let line = |x: &[f64], f: f64| -> (f64, f64) {
        let n = x.len();
        let (mut re, mut im) = (0.0, 0.0);
        for (i, v) in x.iter().enumerate() {
            let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos();
            let ph = 2.0 * std::f64::consts::PI * f * i as f64 / fs;
            re += w * v * ph.cos();
            im -= w * v * ph.sin();
        }
        ((re * re + im * im).sqrt(), im.atan2(re))
    };
    let rp1 = full
        .mesh_names
        .iter()
        .position(|n| n == "ring-planet1")
        .unwrap();
    let (a, b) = (&full.mesh_force[rp1], &steady.mesh_force[rp1]);
    for k in [1, 2, 4, 8, 16] {
        let f = k as f64 * fm;
        let ((aa, pa), (ab, pb)) = (line(a, f), line(b, f));
        let dp = (pa - pb + 3.0 * std::f64::consts::PI) % (2.0 * std::f64::consts::PI)
            - std::f64::consts::PI;
        println!(
            "harmonic {k:2} ({f:7.1} Hz): amplitude ratio {:.4}, phase {dp:+.4} rad = {:+.2} µs",
            aa / ab,
            -dp / (2.0 * std::f64::consts::PI * f) * 1e6
        );
    }
}
