//! Profiling driver: the chen2013 healthy case, 1 simulated second at 20 kHz, repeated.
//! `cargo run --release --example sim_profile -- [repeats] [exponential|dopri5]` (use under
//! `perf record`).
use gearsynth::config::{ConfigFile, Simulation};
use gearsynth::simulate::simulate;
use gearsynth::stiffness::fault_tables;
use std::time::Instant;

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/chen2013.toml");
    let cfg = ConfigFile::parse(&std::fs::read_to_string(path).unwrap(), "chen2013.toml").unwrap();
    let gb = cfg.gearbox().unwrap();
    let op = cfg.operating().unwrap();
    let base = cfg.simulation().unwrap();
    let tables = fault_tables(&gb, None).unwrap();
    let sim = Simulation {
        sampling_rate_hz: 20_000.0,
        duration_s: 0.9,
        settle_s: 0.1,
        rtol: base.rtol,
        integrator: match std::env::args().nth(2).as_deref() {
            Some("dopri5") => gearsynth::config::IntegratorKind::Dopri5,
            _ => gearsynth::config::IntegratorKind::Exponential,
        },
    };
    for _ in 0..reps {
        let t0 = Instant::now();
        let r = simulate(&gb, &tables, &op, &sim).unwrap();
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
