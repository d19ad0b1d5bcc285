//! Simulation throughput (design.md "Quality bars"): one right-hand-side evaluation of the
//! chen2013 model and simulated seconds per wall-clock second for the healthy chen2013 case at
//! 20 kHz output (1000 rpm, 300 N·m, N = 4, rtol from the preset), on one core.
//!
//! Besides criterion's timings it prints the integrator counters of one run (steps, rejected,
//! RHS evaluations) and the derived ns per RHS evaluation and real-time factor.

use std::time::Instant;

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use gearsynth::config::{ConfigFile, Simulation};
use gearsynth::integrate::OdeSystem;
use gearsynth::simulate::{prepare, simulate};
use gearsynth::stiffness::fault_tables;

fn config() -> ConfigFile {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/chen2013.toml"
    ))
    .unwrap();
    ConfigFile::parse(&text, "chen2013.toml").unwrap()
}

fn bench(c: &mut Criterion) {
    let cfg = config();
    let gb = cfg.gearbox().unwrap();
    let op = cfg.operating().unwrap();
    let base = cfg.simulation().unwrap();
    let tables = fault_tables(&gb, None).unwrap();

    // One RHS evaluation at a representative state.
    let prep = prepare(&gb, &tables.sun_planet, &tables.ring_planet, &op, &base).unwrap();
    let mut sys = prep.system.clone();
    let mut y = prep.y0.clone();
    for (i, v) in y.iter_mut().enumerate() {
        *v += 1e-8 * ((i as f64) * 0.37).sin();
    }
    let mut dy = vec![0.0; y.len()];
    let mut t = 0.1;
    c.bench_function("rhs_eval_chen2013", |b| {
        b.iter(|| {
            t += 1.3e-6;
            sys.rhs(black_box(t), black_box(&y), &mut dy);
            black_box(dy[0])
        })
    });

    // Simulated time: 0.1 s recorded after a 0.01 s settle, 20 kHz output.
    let sim = Simulation {
        sampling_rate_hz: 20_000.0,
        duration_s: 0.1,
        settle_s: 0.01,
        rtol: base.rtol,
    };
    let simulated = sim.duration_s + sim.settle_s;
    let t0 = Instant::now();
    let r = simulate(&gb, &tables, &op, &sim).unwrap();
    let wall = t0.elapsed().as_secs_f64();
    let s = r.stats;
    eprintln!(
        "chen2013 healthy, rtol {:e}: {:.3} s simulated in {:.3} s wall ({:.2}× real time); \
         steps {} (rejected {}), RHS evaluations {} ({:.0}/simulated s), {:.0} ns per evaluation incl. stepping",
        sim.rtol,
        simulated,
        wall,
        simulated / wall,
        s.steps,
        s.rejected,
        s.rhs_evals,
        s.rhs_evals as f64 / simulated,
        wall * 1e9 / s.rhs_evals as f64
    );
    let mut g = c.benchmark_group("simulate_chen2013_healthy");
    g.sample_size(10);
    g.bench_function("0.11s_simulated_20kHz", |b| {
        b.iter(|| black_box(simulate(&gb, &tables, &op, &sim).unwrap().len()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
