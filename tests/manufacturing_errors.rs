//! Manufacturing errors (planet pin position errors, sun run-out) as mesh displacement
//! excitations (`gearsynth::simulate` module doc; Inalpolat & Kahraman, J. Sound Vib. 329
//! (2010) 371–393). Self-consistency and physics invariants, not published values:
//! - without errors a healthy gearbox stays exactly symmetric, and zero errors given
//!   explicitly change nothing, bit for bit;
//! - a pin position error unbalances the load sharing, linearly in the error, while the
//!   planets together still carry the input torque;
//! - a sun run-out modulates the sun meshes at the sun's rotation relative to the carrier,
//!   f_s − f_c, linearly in the eccentricity;
//! - a recipe's unit spread of errors reaches the unit gearboxes, and leaves recipes without
//!   it unchanged.

use std::f64::consts::PI;

use gearsynth::antialias::{self, AntiAlias};
use gearsynth::config::{ConfigFile, Gearbox, GearboxSection, Simulation};
use gearsynth::dataset::Recipe;
use gearsynth::periodic::{self, Periodic};
use gearsynth::signals::SimResult;
use gearsynth::stiffness::fault_tables;

fn config() -> ConfigFile {
    ConfigFile::chen2013()
}

fn run(section: &GearboxSection, duration: f64) -> (Gearbox, SimResult) {
    let cfg = config();
    let gb = Gearbox::from_section(section).unwrap();
    let op = cfg.operating().unwrap();
    let base = cfg.simulation().unwrap();
    let sim = Simulation {
        duration_s: duration,
        ..base
    };
    let tables = fault_tables(&gb, None).unwrap();
    let r = antialias::simulate(&gb, &tables, &op, &sim, &AntiAlias::default()).unwrap();
    (gb, r)
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Mean sun–planet mesh force of each planet (N).
fn sun_mesh_means(r: &SimResult) -> Vec<f64> {
    r.mesh_names
        .iter()
        .zip(&r.mesh_force)
        .filter(|(n, _)| n.starts_with("sun-planet"))
        .map(|(_, f)| mean(f))
        .collect()
}

/// |X(f)| of a Hann-windowed record at one frequency (a single DFT term), mean removed.
fn amplitude(x: &[f64], fs: f64, f: f64) -> f64 {
    let n = x.len() as f64;
    let m = mean(x);
    let (mut re, mut im, mut wsum) = (0.0, 0.0, 0.0);
    for (i, v) in x.iter().enumerate() {
        let w = 0.5 - 0.5 * (2.0 * PI * i as f64 / n).cos();
        let ph = 2.0 * PI * f * i as f64 / fs;
        re += w * (v - m) * ph.cos();
        im -= w * (v - m) * ph.sin();
        wsum += w;
    }
    2.0 * (re * re + im * im).sqrt() / wsum
}

#[test]
fn without_errors_the_healthy_gearbox_is_symmetric_and_explicit_zeros_change_nothing() {
    let base = config().gearbox;
    let (gb, r) = run(&base, 0.2);
    assert!(!gb.has_manufacturing_errors());
    let m = sun_mesh_means(&r);
    let spread =
        m.iter().cloned().fold(f64::MIN, f64::max) - m.iter().cloned().fold(f64::MAX, f64::min);
    assert!(
        spread < 1e-6 * mean(&m),
        "load sharing spread {spread:e} N of {m:?}"
    );
    let zeros = GearboxSection {
        planet_tangential_error_um: Some(vec![0.0; base.planets]),
        planet_radial_error_um: Some(vec![0.0; base.planets]),
        sun_runout_um: 0.0,
        sun_runout_phase_deg: 30.0,
        ..base.clone()
    };
    let (_, r0) = run(&zeros, 0.2);
    assert_eq!(r.mesh_force, r0.mesh_force);
    assert_eq!(r.acceleration, r0.acceleration);
}

#[test]
fn a_pin_position_error_unbalances_load_sharing_linearly_and_keeps_the_torque() {
    let base = config().gearbox;
    let with = |um: f64| GearboxSection {
        planet_tangential_error_um: Some(vec![um, 0.0, 0.0, 0.0]),
        ..base.clone()
    };
    let (_, r0) = run(&base, 0.2);
    let (_, r5) = run(&with(5.0), 0.2);
    let (_, r10) = run(&with(10.0), 0.2);
    let (m0, m5, m10) = (
        sun_mesh_means(&r0),
        sun_mesh_means(&r5),
        sun_mesh_means(&r10),
    );
    let share = |m: &[f64]| m[0] / m.iter().sum::<f64>();
    let d5 = share(&m5) - share(&m0);
    let d10 = share(&m10) - share(&m0);
    println!(
        "planet 1 load share: {:.4} healthy, {:.4} at 5 µm, {:.4} at 10 µm",
        share(&m0),
        share(&m5),
        share(&m10)
    );
    assert!(
        d10.abs() > 0.01,
        "10 µm moves planet 1's share by only {d10:.4}"
    );
    assert!(
        (d10 / d5 - 2.0).abs() < 0.05,
        "not linear: {d5:.5} at 5 µm, {d10:.5} at 10 µm"
    );
    // The planets together still carry the input torque (the mean mesh forces sum alike).
    let (s0, s10): (f64, f64) = (m0.iter().sum(), m10.iter().sum());
    assert!(
        (s10 / s0 - 1.0).abs() < 1e-3,
        "total sun-mesh force {s0} → {s10}"
    );
}

#[test]
fn a_sun_runout_modulates_the_sun_meshes_at_the_relative_sun_rotation() {
    let base = config().gearbox;
    let with = |um: f64| GearboxSection {
        sun_runout_um: um,
        sun_runout_phase_deg: 20.0,
        ..base.clone()
    };
    let duration = 0.6;
    let (gb, r0) = run(&base, duration);
    let (_, r10) = run(&with(10.0), duration);
    let (_, r20) = run(&with(20.0), duration);
    let k = gb.kinematics(config().operating().unwrap().speed_rpm);
    let f_e = k.f_s - k.f_c;
    let fs = r0.sampling_rate_hz;
    let j = r0
        .mesh_names
        .iter()
        .position(|n| n == "sun-planet1")
        .unwrap();
    let a = |r: &SimResult| amplitude(&r.mesh_force[j], fs, f_e);
    let (a0, a10, a20) = (a(&r0), a(&r10), a(&r20));
    println!("sun-planet1 force at f_s − f_c = {f_e:.2} Hz: {a0:.3e} healthy, {a10:.3e} N at 10 µm, {a20:.3e} N at 20 µm");
    assert!(
        a10 > 20.0 * a0.max(1e-9),
        "run-out line {a10:e} N not above healthy {a0:e} N"
    );
    assert!(
        (a20 / a10 - 2.0).abs() < 0.1,
        "not linear: {a10:e} → {a20:e}"
    );
    // A run-out turns once per sun revolution relative to the carrier: the run repeats after
    // Z_s = 30 mesh cycles, not after one.
    let g20 = Gearbox::from_section(&with(20.0)).unwrap();
    let cfg = config();
    let tables = fault_tables(&g20, None).unwrap();
    let op = cfg.operating().unwrap();
    assert_eq!(periodic::period_cycles(&g20, &tables, &op), Some(30));
    let sim = Simulation {
        duration_s: 1.0,
        ..cfg.simulation().unwrap()
    };
    let p = periodic::simulate_periodic(
        &g20,
        &tables,
        &op,
        &sim,
        &AntiAlias::default(),
        None,
        Some(1),
    )
    .unwrap();
    assert!(matches!(p, Periodic::NotApplicable));
}

#[test]
fn bad_errors_are_refused_with_the_field() {
    let base = config().gearbox;
    let cases = [
        (
            GearboxSection {
                planet_tangential_error_um: Some(vec![1.0, 2.0]),
                ..base.clone()
            },
            "gearbox.planet_tangential_error_um",
        ),
        (
            GearboxSection {
                planet_radial_error_um: Some(vec![0.0, 0.0, 500.0, 0.0]),
                ..base.clone()
            },
            "gearbox.planet_radial_error_um[2]",
        ),
        (
            GearboxSection {
                sun_runout_um: -1.0,
                ..base.clone()
            },
            "gearbox.sun_runout_um",
        ),
    ];
    for (s, field) in cases {
        let e = Gearbox::from_section(&s).unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
    }
}

#[test]
fn a_recipe_spread_of_errors_reaches_the_units() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/quickstart.toml"
    ))
    .unwrap();
    let plain = Recipe::parse(&text, "quickstart.toml").unwrap();
    let spread = text.replacen(
        "[units]\n",
        "[units]\nplanet_position_error_sd_um = 10.0\nsun_runout_sd_um = 8.0\n",
        1,
    );
    let r = Recipe::parse(&spread, "quickstart.toml").unwrap();
    for k in 0..plain.units.len() {
        let (_, g0) = plain.unit_gearbox(k).unwrap();
        let (_, g1) = r.unit_gearbox(k).unwrap();
        assert!(!g0.has_manufacturing_errors());
        assert!(g1.has_manufacturing_errors(), "unit {k}");
        // The other unit factors are drawn first and do not move.
        assert_eq!(g0.transmission_error, g1.transmission_error);
        assert_eq!(g0.sun.bearing, g1.sun.bearing);
        assert!(g1.sun_runout > 0.0 && g1.sun_runout <= 16e-6);
        assert!(g1
            .planet_position_error
            .iter()
            .flatten()
            .all(|e| e.abs() <= 20e-6));
    }
    let bad = text.replacen("[units]\n", "[units]\nsun_runout_sd_um = 80.0\n", 1);
    let e = Recipe::parse(&bad, "quickstart.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("units.sun_runout_sd_um"), "{e}");
}
