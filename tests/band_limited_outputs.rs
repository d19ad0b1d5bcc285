//! Band-limited simulation outputs (`gearsynth::antialias`): signals with jumps must not be
//! point-sampled.
//!
//! Wherever a mesh stiffness jumps (a contact change), the spring force and hence every
//! acceleration and mesh force jumps too. The spectrum of such a signal falls only as 1/f, so
//! point samples, even on the 4× oversampled grid, fold far mesh harmonics onto the band and
//! onto the mesh harmonics themselves (on chen2013 the folded 2nd mesh harmonic of planet-1
//! radial acceleration was 40× the true one). These are self-consistency tests of the model's
//! output, not published values: the band-limited acceleration (computed from the displacement)
//! must be the time derivative of the band-limited velocity at every mesh harmonic, and a
//! healthy run, which is periodic in the mesh cycle, must put its in-band power on the mesh
//! harmonics.

use std::f64::consts::PI;

use gearsynth::antialias::{self, AntiAlias};
use gearsynth::config::{ConfigFile, Simulation};
use gearsynth::signals::SimResult;
use gearsynth::stiffness::fault_tables;

fn healthy_chen2013() -> SimResult {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/chen2013.toml"
    ))
    .unwrap();
    let cfg = ConfigFile::parse(&text, "chen2013.toml").unwrap();
    let gb = cfg.gearbox().unwrap();
    let op = cfg.operating().unwrap();
    let base = cfg.simulation().unwrap();
    let tables = fault_tables(&gb, None).unwrap();
    // 1000 rpm: f_m = 350 Hz, so 0.4 s holds exactly 140 mesh cycles (no leakage).
    let sim = Simulation {
        sampling_rate_hz: 20_000.0,
        duration_s: 0.4,
        settle_s: 0.1,
        rtol: base.rtol,
        integrator: Default::default(),
    };
    antialias::simulate(&gb, &tables, &op, &sim, &AntiAlias::default()).unwrap()
}

/// |X(f)| of a Hann-windowed record at one frequency (a single DFT term).
fn amplitude(x: &[f64], fs: f64, f: f64) -> f64 {
    let n = x.len() as f64;
    let (mut re, mut im) = (0.0, 0.0);
    for (i, v) in x.iter().enumerate() {
        let w = 0.5 - 0.5 * (2.0 * PI * i as f64 / n).cos();
        let ph = 2.0 * PI * f * i as f64 / fs;
        re += w * v * ph.cos();
        im -= w * v * ph.sin();
    }
    (re * re + im * im).sqrt()
}

#[test]
fn acceleration_is_the_derivative_of_velocity_at_every_mesh_harmonic() {
    let r = healthy_chen2013();
    let fs = r.sampling_rate_hz;
    let f_m = 350.0;
    let dofs = [
        "planet1.zeta",
        "planet1.eta",
        "planet1.u",
        "sun.u",
        "ring.u",
        "carrier.u",
    ];
    // Per DOF: (f, |A(f)|, 2πf |V(f)|) at the first 20 mesh harmonics.
    type Lines = Vec<(f64, f64, f64)>;
    let all: Vec<(&str, Lines)> = dofs
        .iter()
        .map(|&dof| {
            let i = r.dof_names.iter().position(|d| d == dof).unwrap();
            let (a, v) = (&r.acceleration[i], &r.velocity[i]);
            let lines = (1..=20)
                .map(|m| {
                    let f = m as f64 * f_m;
                    (f, amplitude(a, fs, f), 2.0 * PI * f * amplitude(v, fs, f))
                })
                .collect();
            (dof, lines)
        })
        .collect();
    // One scale for all DOFs: lines of DOFs that do not move (e.g. the sun's x, y by symmetry)
    // are rounding noise and are skipped.
    let peak = all
        .iter()
        .flat_map(|(_, l)| l.iter().map(|x| x.2))
        .fold(0.0, f64::max);
    let mut checked = 0;
    for (dof, lines) in all {
        for (f, a_f, dv_f) in lines {
            // Lines above 1% of the largest: within 2% (the low-pass ripple is ≤ 1.2% to 7 kHz,
            // the differentiators' error ≈ 1e-4).
            if dv_f > 0.01 * peak {
                checked += 1;
                let rel = (a_f - dv_f).abs() / dv_f;
                assert!(
                    rel < 0.02,
                    "{dof} at {f} Hz: |A| = {a_f:.4e}, |2πf V| = {dv_f:.4e} ({:.1}% apart)",
                    100.0 * rel
                );
            }
        }
    }
    assert!(
        checked >= 20,
        "only {checked} lines above 1% of the largest"
    );
}

#[test]
fn healthy_in_band_acceleration_power_sits_on_the_mesh_harmonics() {
    let r = healthy_chen2013();
    let fs = r.sampling_rate_hz;
    let i = r
        .dof_names
        .iter()
        .position(|d| d == "planet1.zeta")
        .unwrap();
    let a = &r.acceleration[i];
    let n = a.len();
    // Power per 2.5 Hz bin (0.4 s record) below 8 kHz, on and off the 350 Hz grid.
    let (mut on, mut off) = (0.0, 0.0);
    for k in 1..(8000.0 * n as f64 / fs) as usize {
        let f = k as f64 * fs / n as f64;
        let p = amplitude(a, fs, f).powi(2);
        let nearest = (f / 350.0).round() * 350.0;
        if (f - nearest).abs() < 3.0 {
            on += p;
        } else {
            off += p;
        }
    }
    let share = off / (on + off);
    // Point-sampled accelerations put 23% of this power off the grid, the derivative of the
    // band-limited velocity 7e-4, the second derivative of the displacement 5e-6.
    assert!(share < 1e-4, "off-grid share of in-band power {share:.2e}");
}

#[test]
fn healthy_in_band_mesh_force_power_sits_on_the_mesh_harmonics() {
    let r = healthy_chen2013();
    let fs = r.sampling_rate_hz;
    for (j, name) in r.mesh_names.iter().enumerate() {
        let x = &r.mesh_force[j];
        let n = x.len();
        let mean = x.iter().sum::<f64>() / n as f64;
        let xc: Vec<f64> = x.iter().map(|v| v - mean).collect();
        let (mut on, mut off) = (0.0, 0.0);
        for k in 1..(8000.0 * n as f64 / fs) as usize {
            let f = k as f64 * fs / n as f64;
            let p = amplitude(&xc, fs, f).powi(2);
            if (f - (f / 350.0).round() * 350.0).abs() < 3.0 {
                on += p;
            } else {
                off += p;
            }
        }
        // Point-sampled forces put 0.4–0.5% of this power off the grid.
        let share = off / (on + off);
        assert!(
            share < 5e-4,
            "{name}: off-grid share of in-band power {share:.2e}"
        );
    }
}

#[test]
fn planet_torque_balance_holds_for_the_mean_mesh_forces() {
    // A planet's mean angular acceleration is zero, so over whole mesh cycles its sun-mesh and
    // ring-mesh forces have the same mean (both act on the base circle of the same planet).
    // The aliased point samples missed this by 2e-4.
    let r = healthy_chen2013();
    let np = r.mesh_names.len() / 2;
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    for p in 0..np {
        let (fs, fr) = (mean(&r.mesh_force[p]), mean(&r.mesh_force[np + p]));
        let rel = (fs - fr).abs() / fs.abs();
        assert!(
            rel < 2e-5,
            "planet {}: mean sun-mesh force {fs} N, ring-mesh {fr} N",
            p + 1
        );
    }
}
