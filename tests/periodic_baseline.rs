//! The periodic-steady-state healthy twin (`gearsynth::periodic`) against the full simulation.
//!
//! Self-consistency, not published values: at constant speed and torque a healthy run is
//! periodic in the mesh cycle, so its band-limited outputs rebuilt from a short fit must equal
//! the full simulation's over the whole record. Tolerance: 1e-2 relative RMS on every series;
//! measured ≈ 5e-3, which is the full simulation's own alias floor (its acceleration puts up to
//! 2.8e-5 of a DOF's power off the mesh-harmonic grid, aliases of harmonics above 40 kHz folded
//! by the 80 kHz integration grid), not an error of the fit.

use gearsynth::antialias::{self, AntiAlias};
use gearsynth::config::{ConfigFile, Gearbox, Operating, Simulation, SpeedProfileKind};
use gearsynth::periodic::{self, mesh_periodic, Periodic};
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

/// Worst relative RMS difference (over the standard deviation of the full series, floored at
/// 1e-6 of the largest of its family: series that vanish by symmetry hold rounding noise) and
/// the name of its series.
fn worst_difference(a: &SimResult, b: &SimResult) -> (f64, String) {
    let mut worst = (0.0, String::new());
    let fams = [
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
    ];
    for (fam, xa, xb, names) in fams {
        let sd = |x: &[f64]| {
            let mean = x.iter().sum::<f64>() / x.len() as f64;
            (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
        };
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
        let (per, fit_resid) = match periodic::simulate_periodic(&gb, &tables, &op, &sim, &aa, None)
        {
            Ok(Periodic::Accepted { sim, residual }) => (sim, residual),
            other => panic!("{rpm} rpm: a healthy constant-speed run is periodic: {other:?}"),
        };
        let (d, name) = worst_difference(&full, &per);
        println!(
            "{rpm} rpm, settle {settle} s: fit residual {fit_resid:.2e}, worst difference \
             {d:.2e} ({name}); steps {} vs {}",
            per.stats.steps, full.stats.steps
        );
        assert!(d < 1e-2, "{rpm} rpm: {name} differs by {d:.2e}");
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
    assert!(mesh_periodic(&gb, &healthy, &op0));
    assert!(!mesh_periodic(&gb, &healthy, &ramp));
    let torque = Operating {
        torque_fluctuation_nm: 20.0,
        torque_fluctuation_hz: 5.0,
        ..op0
    };
    assert!(!mesh_periodic(&gb, &healthy, &torque));
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/chen2013.toml"
    ))
    .unwrap();
    let cfg = ConfigFile::parse(&text, "chen2013.toml").unwrap();
    let fault = cfg.fault("sun:crack2.Hs").unwrap();
    let cracked = fault_tables(&gb, fault.as_ref()).unwrap();
    assert!(!mesh_periodic(&gb, &cracked, &op0));
    let sim = Simulation {
        duration_s: 0.2,
        ..base
    };
    let r = periodic::simulate_periodic(&gb, &cracked, &op0, &sim, &AntiAlias::default(), None)
        .unwrap();
    assert!(matches!(r, Periodic::NotApplicable));
}
