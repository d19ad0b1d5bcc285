//! End-to-end cost of one dataset sample: `PhysicsSource::run` (stiffness tables from the
//! cache, anti-aliased simulation, sensor, features) for one run of one 1 s, 20 kHz window of
//! the quickstart recipe, healthy and faulted (the faulted run includes its paired healthy
//! baseline). Samples per second per core = 1 / (time per run / windows per run).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use gearsynth::dataset::{Recipe, SampleSource};
use gearsynth::pipeline::PhysicsSource;

fn bench(c: &mut Criterion) {
    let one_second = include_str!("../datasets/quickstart.toml")
        .replacen("window_length = 8192", "window_length = 20000", 1)
        .replacen("windows_per_run = 2", "windows_per_run = 1", 1);
    // gearsynth 0.2.0's integration (DOPRI5 at rtol 1e-5) next to the current default, in
    // one session.
    let v020 = one_second.replacen("settle_s = 0.1", "settle_s = 0.1\nrtol = 1e-5", 1);
    let mut g = c.benchmark_group("pipeline");
    g.sample_size(10);
    for (label, text) in [
        ("", one_second.as_str()),
        (" (rtol 1e-5, v0.2.0)", v020.as_str()),
    ] {
        let recipe = Recipe::parse(text, "quickstart-1s.toml").unwrap();
        let source = PhysicsSource::new(&recipe).unwrap();
        let cases: Vec<_> = (0..recipe.runs)
            .map(|r| recipe.sample_run(r).unwrap())
            .collect();
        let healthy = cases.iter().find(|c| c.fault.is_none()).unwrap().clone();
        let faulted = cases.iter().find(|c| c.fault.is_some()).unwrap().clone();
        g.bench_function(format!("healthy run, one 1 s 20 kHz window{label}"), |b| {
            b.iter(|| source.run(black_box(&healthy)).unwrap())
        });
        g.bench_function(
            format!("faulted run + healthy baseline, one 1 s window{label}"),
            |b| b.iter(|| source.run(black_box(&faulted)).unwrap()),
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
