//! The periodic-steady-state healthy twin (`gearsynth::periodic`) against the full simulation.
//!
//! Self-consistency, not published values: at constant speed and torque a healthy run is
//! periodic in the mesh cycle, so its band-limited outputs rebuilt from a short fit must equal
//! the full simulation's over the whole record. Tolerance: 1.5e-3 relative RMS on every
//! series; measured ≤ 6.2e-4 (gearsynth 0.10, where both forms derive every series from the
//! integrals Q and K: the full run by derivatives, the periodic form from box means); 1.1e-3
//! with 0.9 (the periodic form from point samples of q and J) and ≈ 2.8e-3 before (both from
//! point samples). What is left is the two grids' weakened images, not an error of the fit.

mod dataset_support;
use dataset_support::set_planets;
use gearsynth::antialias::{self, AntiAlias};
use gearsynth::config::{ConfigFile, Gearbox, Operating, Simulation, SpeedProfileKind};
use gearsynth::periodic::{self, period_cycles, record_cycles, Periodic};
use gearsynth::signals::SimResult;
use gearsynth::stiffness::fault_tables;

fn chen2013() -> (Gearbox, Operating, Simulation) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/chen2013.toml"
    ))
    .unwrap();
    let cfg = ConfigFile::parse(&text, "chen2013.toml").unwrap();
    (
        cfg.gearbox().unwrap(),
        cfg.operating().unwrap(),
        cfg.simulation().unwrap(),
    )
}

/// Standard deviation of a series.
fn sd(x: &[f64]) -> f64 {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
}

/// The band-limited series of `a` and `b` by family: (family, series of a, of b, names).
type Family<'a> = (&'static str, &'a [Vec<f64>], &'a [Vec<f64>], &'a [String]);
fn families<'a>(a: &'a SimResult, b: &'a SimResult) -> [Family<'a>; 4] {
    [
        (
            "displacement",
            &a.displacement,
            &b.displacement,
            &a.dof_names,
        ),
        ("velocity", &a.velocity, &b.velocity, &a.dof_names),
        (
            "acceleration",
            &a.acceleration,
            &b.acceleration,
            &a.dof_names,
        ),
        ("force", &a.mesh_force, &b.mesh_force, &a.mesh_names),
    ]
}

/// Worst relative RMS difference (over the standard deviation of the full series, floored at
/// 1e-6 of the largest of its family: series that vanish by symmetry hold rounding noise) and
/// the name of its series.
fn worst_difference(a: &SimResult, b: &SimResult) -> (f64, String) {
    let mut worst = (0.0, String::new());
    for (fam, xa, xb, names) in families(a, b) {
        let scale = xa.iter().map(|x| sd(x)).fold(0.0, f64::max);
        for ((x, y), name) in xa.iter().zip(xb.iter()).zip(names) {
            assert_eq!(x.len(), y.len());
            let e = x.iter().zip(y).map(|(p, q)| (p - q).powi(2)).sum::<f64>() / x.len() as f64;
            let r = e.sqrt() / sd(x).max(1e-6 * scale);
            if r > worst.0 {
                worst = (r, format!("{fam} {name}"));
            }
        }
    }
    worst
}

/// `x` band-limited to below 0.4 f_s (FFT, bins above zeroed): the in-band part that the
/// accuracy contract judges.
fn in_band(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let (fwd, inv) = (planner.plan_fft_forward(n), planner.plan_fft_inverse(n));
    let mut buf = x.to_vec();
    let mut spec = fwd.make_output_vec();
    fwd.process(&mut buf, &mut spec).unwrap();
    // Bin k is at k f_s / n: 0.4 f_s is bin 0.4 n.
    let cut = (0.4 * n as f64) as usize;
    for v in spec.iter_mut().skip(cut + 1) {
        *v = realfft::num_complex::Complex::new(0.0, 0.0);
    }
    let last = spec.len() - 1;
    spec[last].im = 0.0;
    let mut out = inv.make_output_vec();
    inv.process(&mut spec, &mut out).unwrap();
    out.iter().map(|v| v / n as f64).collect()
}

/// [`worst_difference`] of the in-band parts (< 0.4 f_s) of every series.
fn worst_in_band(a: &SimResult, b: &SimResult) -> (f64, String) {
    let band = |r: &SimResult| -> SimResult {
        let f = |v: &Vec<Vec<f64>>| -> Vec<Vec<f64>> {
            v.iter()
                .map(|x| if x.is_empty() { vec![] } else { in_band(x) })
                .collect()
        };
        SimResult {
            displacement: f(&r.displacement),
            velocity: f(&r.velocity),
            acceleration: f(&r.acceleration),
            mesh_force: f(&r.mesh_force),
            ..r.clone()
        }
    };
    worst_difference(&band(a), &band(b))
}

#[test]
fn periodic_twin_equals_the_full_simulation() {
    let (gb, op0, base) = chen2013();
    let tables = fault_tables(&gb, None).unwrap();
    let aa = AntiAlias::default();
    for (rpm, settle) in [(1000.0, base.settle_s), (600.0, 0.1), (1800.0, 0.1)] {
        let op = Operating {
            speed_rpm: rpm,
            speed_end_rpm: rpm,
            ..op0
        };
        let sim = Simulation {
            duration_s: 1.0,
            settle_s: settle,
            ..base
        };
        let full = antialias::simulate(&gb, &tables, &op, &sim, &aa).unwrap();
        let (per, fit_resid) =
            match periodic::simulate_periodic(&gb, &tables, &op, &sim, &aa, None, None) {
                Ok(Periodic::Accepted { sim, residual }) => (sim, residual),
                other => panic!("{rpm} rpm: a healthy constant-speed run is periodic: {other:?}"),
            };
        let (d, name) = worst_difference(&full, &per);
        println!(
            "{rpm} rpm, settle {settle} s: fit residual {fit_resid:.2e}, worst difference \
             {d:.2e} ({name}); steps {} vs {}",
            per.stats.steps, full.stats.steps
        );
        assert!(d < 1.5e-3, "{rpm} rpm: {name} differs by {d:.2e}");
        for (x, y) in [
            (&full.carrier_angle, &per.carrier_angle),
            (&full.sun_angle, &per.sun_angle),
        ] {
            let e = x
                .iter()
                .zip(y)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max);
            // Angles are point samples (not filtered): the sun's torsional vibration near
            // 14.7 kHz (42 f_m at 1000 rpm, 3.4e-5 rad RMS in all) aliases at the output rate
            // beyond the fitted harmonics, and the full run drifts by ≈ 4e-7 rad/s along the
            // rigid-body mode. 1e-4 rad is 5e-4 of a sun tooth pitch, far below what the
            // tachometer and the angle-domain features resolve.
            assert!(e < 1e-4, "{rpm} rpm: angle differs by {e:e} rad");
        }
    }
}

#[test]
fn non_periodic_runs_are_simulated_in_full() {
    let (gb, op0, base) = chen2013();
    let healthy = fault_tables(&gb, None).unwrap();
    let ramp = Operating {
        speed_profile: SpeedProfileKind::Ramp,
        speed_end_rpm: op0.speed_rpm + 100.0,
        ..op0
    };
    assert_eq!(period_cycles(&gb, &healthy, &op0), Some(1));
    assert_eq!(period_cycles(&gb, &healthy, &ramp), None);
    let torque = Operating {
        torque_fluctuation_nm: 20.0,
        torque_fluctuation_hz: 5.0,
        ..op0
    };
    assert_eq!(period_cycles(&gb, &healthy, &torque), None);
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/chen2013.toml"
    ))
    .unwrap();
    let cfg = ConfigFile::parse(&text, "chen2013.toml").unwrap();
    let fault = cfg.fault("sun:crack2.Hs").unwrap();
    let cracked = fault_tables(&gb, fault.as_ref()).unwrap();
    assert_eq!(period_cycles(&gb, &cracked, &op0), Some(30));
    let sim = Simulation {
        duration_s: 0.2,
        ..base
    };
    // A cracked sun repeats after Z_s = 30 mesh cycles, not after one.
    let r = periodic::simulate_periodic(
        &gb,
        &cracked,
        &op0,
        &sim,
        &AntiAlias::default(),
        None,
        Some(1),
    )
    .unwrap();
    assert!(matches!(r, Periodic::NotApplicable));
    // A ramp never repeats.
    let r = periodic::simulate_periodic(
        &gb,
        &healthy,
        &ramp,
        &sim,
        &AntiAlias::default(),
        None,
        Some(record_cycles(&gb)),
    )
    .unwrap();
    assert!(matches!(r, Periodic::NotApplicable));
}

/// Worst relative difference of the mesh-harmonic lines k f_m (k ≥ 1, below 0.4 f_s) between
/// the series of `a` and `b`, over the lines above 5 % of the largest of each series of `a` and
/// of its RMS (Hann-windowed projections), and the series' name: the line part of the accuracy contract.
fn worst_mesh_line(a: &SimResult, b: &SimResult) -> (f64, String) {
    let fm = a.kinematics.f_m;
    let fs = a.sampling_rate_hz;
    let line = |x: &[f64], f: f64| -> f64 {
        let n = x.len();
        let (mut re, mut im, mut wsum) = (0.0, 0.0, 0.0);
        for (i, v) in x.iter().enumerate() {
            let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos();
            let ph = 2.0 * std::f64::consts::PI * f * i as f64 / fs;
            re += w * v * ph.cos();
            im -= w * v * ph.sin();
            wsum += w;
        }
        2.0 * (re * re + im * im).sqrt() / wsum
    };
    let kmax = (0.4 * fs / fm).floor() as usize;
    let mut worst = (0.0, String::new());
    for (fam, xa, xb, names) in families(a, b) {
        let scale = xa
            .iter()
            .filter(|x| !x.is_empty())
            .map(|x| sd(x))
            .fold(0.0, f64::max);
        for ((x, y), name) in xa.iter().zip(xb.iter()).zip(names) {
            // Series that vanish by symmetry (below 1e-4 of the largest of their family) hold
            // rounding noise, not lines.
            if x.is_empty() || sd(x) < 1e-4 * scale {
                continue;
            }
            let la: Vec<f64> = (1..=kmax).map(|k| line(x, k as f64 * fm)).collect();
            let lb: Vec<f64> = (1..=kmax).map(|k| line(y, k as f64 * fm)).collect();
            // Lines of the series, not of its rounding noise: above 5 % of its largest line
            // and above 5 % of its RMS (a mesh line that symmetry cancels, as on the sun's
            // translations with four planets, is not one).
            let top = la.iter().cloned().fold(0.0, f64::max);
            let own = sd(x);
            for (k, (p, q)) in la.iter().zip(&lb).enumerate() {
                if *p > 0.05 * top && *p > 0.05 * own {
                    let r = (p - q).abs() / p;
                    if r > worst.0 {
                        worst = (r, format!("{fam} {name}, line {}", k + 1));
                    }
                }
            }
        }
    }
    worst
}

/// Faulted, healthy, three- and five-planet runs at constant speed from one period of
/// lcm(Z_s, Z_p) mesh cycles, against the full simulation. Every mesh line above 5 % of the
/// largest within 1 % (measured ≤ 5.3e-4). Four planets: every series within 1.5e-3 relative
/// RMS in band (< 0.4 f_s; measured ≤ 5.7e-4 with gearsynth 0.10, 9.4e-4 with 0.9, 2.6e-3
/// before). Three and five planets mesh in phase on the sun (30/3 and 30/5 teeth between
/// planets), which makes the sun–planet forces rich in far harmonics: within 1e-2 (measured
/// 3.7e-3 and 5.3e-3; 8.1e-3 and 1.1e-2 with 0.9, whose periodic form differentiated point
/// samples of the mesh impulse). Before gearsynth 0.9 the full run's 80 kHz grid folded them
/// between the mesh lines (at 0.43 f_m and 0.57 f_m off them), 3.6–5.1 % of those forces' RMS,
/// and only the lines were compared there.
#[test]
fn faulted_runs_from_one_period_equal_the_full_simulation() {
    let (_, op0, base) = chen2013();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/chen2013.toml"
    ))
    .unwrap();
    let cfg = ConfigFile::parse(&text, "chen2013.toml").unwrap();
    let aa = AntiAlias::default();
    let sim = Simulation {
        duration_s: 0.82,
        settle_s: 0.1,
        ..base
    };
    for (planets, rpm, fault) in [
        (4, 1000.0, "sun:crack2.H"),
        (4, 1000.0, "planet1:crack2.H"),
        (4, 700.0, "healthy"),
        (3, 1500.0, "sun:crack2.D"),
        (5, 1000.0, "planet1:crack2.H"),
    ] {
        let mut cfg_n = cfg.clone();
        set_planets(&mut cfg_n, planets);
        let gb = cfg_n.gearbox().unwrap();
        let op = Operating {
            speed_rpm: rpm,
            speed_end_rpm: rpm,
            ..op0
        };
        let f = cfg.fault(fault).unwrap();
        let tables = fault_tables(&gb, f.as_ref()).unwrap();
        let full = antialias::simulate(&gb, &tables, &op, &sim, &aa).unwrap();
        let cycles = Some(record_cycles(&gb));
        let (per, resid) =
            match periodic::simulate_periodic(&gb, &tables, &op, &sim, &aa, None, cycles) {
                Ok(Periodic::Accepted { sim, residual }) => (sim, residual),
                other => panic!("{fault}: {other:?}"),
            };
        let (d, name) = worst_in_band(&full, &per);
        let (l, lname) = worst_mesh_line(&full, &per);
        println!(
            "N = {planets}, {rpm} rpm, {fault}: periodicity residual {resid:.2e}, in band \
             {d:.2e} ({name}), mesh lines {l:.2e} ({lname}); steps {} vs {}",
            per.stats.steps, full.stats.steps
        );
        assert!(resid < 1e-6, "{fault}: periodicity residual {resid:e}");
        assert!(l < 1e-2, "{fault}: {lname} differs by {l:.2e}");
        let bound = if planets == 4 { 1.5e-3 } else { 1e-2 };
        assert!(d < bound, "{fault}: {name} differs by {d:.2e}");
    }
}
