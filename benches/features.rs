//! All features of one sample: 1 s at 20 kHz, 4 channels, the paper's kinematics
//! (1000 rpm sun, Z = 30/70/20, N = 4). Goal ≤ 2 ms with a reused `FeatureEngine`.
//!
//! Two measurements of the same call: `features_1s_20kHz_4ch` is criterion's wall-clock time;
//! `features_1s_20kHz_4ch_cpu` is the calling thread's on-CPU time (first field of
//! /proc/thread-self/schedstat, ns), which does not count the time the thread waits for a core
//! on a shared, overloaded machine. On an idle machine the two agree.

use std::f64::consts::PI;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use gearsynth::features::{FeatureConfig, FeatureEngine, FeatureInput};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn bench_features(c: &mut Criterion) {
    let (fs, n) = (20_000.0, 20_000usize);
    let f_s = 1000.0 / 60.0;
    let f_c = f_s * 30.0 / 100.0;
    let ca: Vec<f64> = (0..n).map(|i| 2.0 * PI * f_c * i as f64 / fs).collect();
    let sa: Vec<f64> = (0..n).map(|i| 2.0 * PI * f_s * i as f64 / fs).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let normal = Normal::new(0.0, 0.1).unwrap();
    let channels: Vec<Vec<f32>> = (0..4)
        .map(|_| {
            (0..n)
                .map(|i| {
                    let t = i as f64 / fs;
                    ((2.0 * PI * 350.0 * t).cos() + normal.sample(&mut rng)) as f32
                })
                .collect()
        })
        .collect();
    let names: Vec<String> = (0..4).map(|c| format!("acc{c}")).collect();
    let units = vec!["m/s^2".to_string(); 4];
    let input = FeatureInput {
        sampling_rate_hz: fs,
        channel_names: &names,
        units: &units,
        channels: &channels,
        carrier_angle: &ca,
        sun_angle: &sa,
        planets: 4,
        // Four housing accelerometers: the windowed sun averages are computed too.
        sensor_angles: &[Some(0.0), Some(0.5 * PI), Some(PI), Some(1.5 * PI)],
        sun_teeth: 30,
        ring_teeth: 70,
        planet_teeth: 20,
    };
    let mut eng = FeatureEngine::new(FeatureConfig::default()).unwrap();
    eng.compute(&input, None).unwrap();
    c.bench_function("features_1s_20kHz_4ch", |b| {
        b.iter(|| eng.compute(std::hint::black_box(&input), None).unwrap())
    });
    // With a healthy baseline (the sample itself): Eq. 25, the octave and residual-variance
    // changes and the windowed-average differences are computed too, as for every dataset row.
    let groups = eng.compute(&input, None).unwrap();
    let base = eng.baseline(&groups).unwrap();
    c.bench_function("features_1s_20kHz_4ch_with_baseline", |b| {
        b.iter(|| {
            eng.compute(std::hint::black_box(&input), Some(&base))
                .unwrap()
        })
    });
    if thread_cpu_ns().is_some() {
        c.bench_function("features_1s_20kHz_4ch_cpu", |b| {
            b.iter_custom(|iters| {
                let t0 = thread_cpu_ns().unwrap();
                for _ in 0..iters {
                    std::hint::black_box(eng.compute(std::hint::black_box(&input), None).unwrap());
                }
                Duration::from_nanos(thread_cpu_ns().unwrap() - t0)
            })
        });
    }
}

/// On-CPU time of the calling thread (ns) from /proc/thread-self/schedstat, if available.
fn thread_cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

criterion_group!(benches, bench_features);
criterion_main!(benches);
