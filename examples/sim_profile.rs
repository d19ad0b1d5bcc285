//! Profiling driver: the chen2013 healthy case, 1 simulated second at 20 kHz, repeated.
//! `cargo run --release --example sim_profile -- [repeats] [exponential|dopri5] [point|band]
//! [constant|ramp|periodic]` (use under `perf record` or `valgrind --tool=callgrind`). `point`
//! is `simulate::simulate` (point samples at 20 kHz); `band` (default) is the dataset path: the
//! band-limited simulation of the series the default housing sensors read
//! (`antialias::simulate_outputs`). `ramp` runs a +200 rpm ramp instead of constant speed;
//! `periodic` the same constant-speed run as a dataset makes it, from one period of
//! lcm(Z_s, Z_p) mesh cycles (`periodic::simulate_periodic`).
use gearsynth::antialias::{self, AntiAlias};
use gearsynth::config::{ConfigFile, IntegratorKind, Simulation};
use gearsynth::periodic::{self, Periodic};
use gearsynth::sensor::{self, SensorConfig};
use gearsynth::simulate::simulate;
use gearsynth::stiffness::fault_tables;
use std::time::Instant;

fn main() {
    let arg = |i: usize| std::env::args().nth(i);
    let reps: usize = arg(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let cfg = ConfigFile::chen2013();
    let gb = cfg.gearbox().unwrap();
    let mut op = cfg.operating().unwrap();
    if arg(4).as_deref() == Some("ramp") {
        op.speed_profile = gearsynth::config::SpeedProfileKind::Ramp;
        op.speed_end_rpm = op.speed_rpm + 200.0;
    }
    let base = cfg.simulation().unwrap();
    let tables = fault_tables(&gb, None).unwrap();
    let sim = Simulation {
        sampling_rate_hz: 20_000.0,
        duration_s: 0.9,
        settle_s: 0.1,
        rtol: base.rtol,
        integrator: match arg(2).as_deref() {
            Some("dopri5") => IntegratorKind::Dopri5,
            _ => IntegratorKind::Exponential,
        },
    };
    let band = arg(3).as_deref() != Some("point");
    let outputs = sensor::required_outputs(&SensorConfig::default(), gb.planets);
    for _ in 0..reps {
        let t0 = Instant::now();
        let r = if arg(4).as_deref() == Some("periodic") {
            let cycles = periodic::record_cycles(&gb);
            match periodic::simulate_periodic(
                &gb,
                &tables,
                &op,
                &sim,
                &AntiAlias::default(),
                Some(&outputs),
                Some(cycles),
            ) {
                Ok(Periodic::Accepted { sim, .. }) => Ok(*sim),
                Ok(other) => panic!("not periodic: {other:?}"),
                Err(e) => Err(e),
            }
        } else if band {
            antialias::simulate_outputs(
                &gb,
                &tables,
                &op,
                &sim,
                &AntiAlias::default(),
                Some(&outputs),
            )
        } else {
            simulate(&gb, &tables, &op, &sim)
        }
        .unwrap();
        let s = r.stats;
        println!(
            "{:.1} ms  steps {} rejected {} rhs {}",
            t0.elapsed().as_secs_f64() * 1e3,
            s.steps,
            s.rejected,
            s.rhs_evals
        );
    }
}
