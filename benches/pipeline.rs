//! End-to-end cost of one dataset sample: `PhysicsSource::run` (stiffness tables from the
//! cache, anti-aliased simulation, sensor, features) for one run of one 1 s, 20 kHz window of
//! the quickstart recipe: healthy and faulted at constant speed (the healthy twin from its
//! periodic steady state) and faulted at varying speed (the twin a second full simulation).
//! Samples per second per core = 1 / (time per run / windows per run).
//!
//! Criterion repeats one run, so after the first iteration its contact states come from the
//! integrator's per-thread cache; in a dataset every run has a new model and diagonalises its
//! states again (the quickstart: 1 002 states in 24 runs). The `cold` cases empty the cache
//! before each iteration and so measure a run as the generator meets it.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use gearsynth::config::SpeedProfileKind;
use gearsynth::dataset::{Recipe, RunCase, SampleSource};
use gearsynth::pipeline::PhysicsSource;

fn bench(c: &mut Criterion) {
    let one_second = include_str!("../datasets/quickstart.toml")
        .replacen("window_length = 8192", "window_length = 20000", 1)
        .replacen("windows_per_run = 2", "windows_per_run = 1", 1);
    let mut g = c.benchmark_group("pipeline");
    g.sample_size(10);
    let recipe = Recipe::parse(&one_second, "quickstart-1s.toml").unwrap();
    let source = PhysicsSource::new(&recipe).unwrap();
    let cases: Vec<_> = (0..recipe.runs)
        .map(|r| recipe.sample_run(r).unwrap())
        .collect();
    let constant = |c: &&RunCase| c.operating.speed_profile == SpeedProfileKind::Constant;
    let pick = |want_fault: bool, want_constant: bool| {
        cases
            .iter()
            .find(|c| c.fault.is_some() == want_fault && constant(c) == want_constant)
            .unwrap()
            .clone()
    };
    for (name, case) in [
        (
            "healthy run, constant speed (periodic twin)",
            pick(false, true),
        ),
        (
            "faulted run, constant speed (periodic twin)",
            pick(true, true),
        ),
        ("faulted run, varying speed (full twin)", pick(true, false)),
    ] {
        g.bench_function(format!("{name}, one 1 s 20 kHz window"), |b| {
            b.iter(|| source.run(black_box(&case)).unwrap())
        });
        if case.fault.is_some() {
            g.bench_function(format!("{name}, one 1 s 20 kHz window, cold"), |b| {
                b.iter(|| {
                    gearsynth::expint::clear_state_cache();
                    source.run(black_box(&case)).unwrap()
                })
            });
        }
    }
    g.finish();
}

/// benchmark-v1's mix of runs end to end: the 8 runs of `--shard 7/8` of the recipe with
/// `runs = 64` (4 at constant speed, 2 healthy; every run with a torque fluctuation), 32
/// one-second samples an iteration, each run with an empty contact-state cache as the
/// generator meets it, healthy reference included. With the recipe's steady reference and with
/// the run's exact profile as reference (the recipe without its `[baseline]` table), on one
/// thread and on two (rayon). Throughput is in samples.
fn bench_v1(c: &mut Criterion) {
    use rayon::prelude::*;
    let steady =
        include_str!("../datasets/benchmark-v1.toml").replacen("runs = 2500", "runs = 64", 1);
    let table = "[baseline]\nprofile = \"steady\"\n";
    assert!(steady.contains(table));
    let exact = steady.replacen(table, "", 1);
    let mut g = c.benchmark_group("benchmark_v1");
    g.sample_size(10);
    g.throughput(criterion::Throughput::Elements(32));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for (reference, text) in [("steady reference", &steady), ("exact twin", &exact)] {
        let recipe = Recipe::parse(text, "benchmark-v1-64.toml").unwrap();
        let source = PhysicsSource::new(&recipe).unwrap();
        let cases: Vec<RunCase> = (7..64)
            .step_by(8)
            .map(|r| recipe.sample_run(r).unwrap())
            .collect();
        let run = |case: &RunCase| {
            gearsynth::expint::clear_state_cache();
            source.run(black_box(case)).unwrap()
        };
        g.bench_function(format!("8-run mix, {reference}, one thread"), |b| {
            b.iter(|| cases.iter().for_each(|c| drop(black_box(run(c)))))
        });
        g.bench_function(format!("8-run mix, {reference}, two threads"), |b| {
            b.iter(|| pool.install(|| cases.par_iter().for_each(|c| drop(black_box(run(c))))))
        });
    }
    g.finish();
}

criterion_group!(benches, bench, bench_v1);
criterion_main!(benches);
