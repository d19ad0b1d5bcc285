//! Throughput of the sensor model: `measure()` on a 1 s, 20 kHz synthetic run (Chen & Shao
//! gearbox, 1000 rpm) with 4 accelerometer channels and the tach.

use std::f64::consts::TAU;
use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use gearsynth::config::{ConfigFile, Gearbox};
use gearsynth::sensor::{measure, Accelerometer, Resonance, SensorConfig};
use gearsynth::signals::{IntegrationStats, SimResult};

fn gearbox() -> Gearbox {
    ConfigFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/chen2013.toml"))
        .unwrap()
        .gearbox()
        .unwrap()
}

/// Every DOF and mesh force a sum of two tones (mesh frequency and a modal frequency).
fn synthetic(gb: &Gearbox) -> SimResult {
    let fs = 20_000.0;
    let n = 20_000;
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
    let series = |j: usize, scale: f64| -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64 / fs;
                scale
                    * ((TAU * kin.f_m * t + j as f64).sin()
                        + 0.3 * (TAU * 3112.0 * t + 2.0 * j as f64).sin())
            })
            .collect()
    };
    let nd = dof_names.len();
    let nm = mesh_names.len();
    SimResult {
        sampling_rate_hz: fs,
        t0: 0.1,
        displacement: (0..nd).map(|j| series(j, 1e-6)).collect(),
        velocity: (0..nd).map(|j| series(j, 1e-3)).collect(),
        acceleration: (0..nd).map(|j| series(j, 10.0)).collect(),
        dof_names,
        mesh_force: (0..nm).map(|j| series(j, 200.0)).collect(),
        mesh_stiffness: vec![vec![5e8; n]; nm],
        mesh_names,
        carrier_angle: (0..n).map(|i| TAU * kin.f_c * i as f64 / fs).collect(),
        sun_angle: (0..n).map(|i| TAU * kin.f_s * i as f64 / fs).collect(),
        planet_angles: gb.planet_angles.clone(),
        kinematics: kin,
        stats: IntegrationStats::default(),
    }
}

fn four_channels() -> SensorConfig {
    let mut cfg = SensorConfig {
        planet1_radial_virtual: false,
        ..Default::default()
    };
    cfg.accelerometers = (0..4)
        .map(|k| Accelerometer {
            angle_deg: 90.0 * k as f64,
            ..Default::default()
        })
        .collect();
    cfg
}

fn bench(c: &mut Criterion) {
    let gb = gearbox();
    let sim = synthetic(&gb);
    let cfg = four_channels();
    c.bench_function("measure_1s_20kHz_4ch_default", |b| {
        b.iter(|| measure(black_box(&sim), &gb, &cfg, 7).unwrap())
    });
    let mut full = four_channels();
    full.planet_acceleration_gain = 1.0;
    full.sun_mesh_force_gain = 0.5;
    full.carrier_gain = 0.5;
    full.noise.pink_fraction = 0.3;
    full.housing.resonances = vec![
        Resonance {
            frequency_hz: 2500.0,
            damping_ratio: 0.03,
            gain: 2.0,
        },
        Resonance {
            frequency_hz: 5200.0,
            damping_ratio: 0.02,
            gain: 1.5,
        },
        Resonance {
            frequency_hz: 7800.0,
            damping_ratio: 0.02,
            gain: 1.0,
        },
    ];
    full.tach.sun_pulses_per_rev = 1;
    full.tach.jitter_s = 1e-5;
    c.bench_function("measure_1s_20kHz_4ch_all_paths_3_modes_pink", |b| {
        b.iter(|| measure(black_box(&sim), &gb, &full, 7).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
