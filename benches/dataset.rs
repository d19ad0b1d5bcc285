//! Dataset writer throughput: 1 s, 20 kHz, 4-channel f32 samples (320 kB each) written with
//! gzip (level 4) + shuffle, one sample per chunk, labels/meta/splits included at finish.
//! Signals come from the synthetic test source (mesh tone + impulses + uniform noise), built
//! before timing, so only the writer is measured.

#[path = "../tests/dataset_support/mod.rs"]
mod dataset_support;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use dataset_support::{recipe_with, SyntheticSource};
use gearsynth::dataset::writer::FileInfo;
use gearsynth::dataset::{DatasetWriter, LabelSchema, Recipe, RunRecord, SampleSource};

const SAMPLES: u64 = 16;

fn bench_writer(c: &mut Criterion) {
    let text = recipe_with("window_length = 256", "window_length = 20000")
        .replace("windows_per_run = 3", "windows_per_run = 1")
        .replace("runs = 24", &format!("runs = {SAMPLES}"));
    let recipe = Recipe::parse(&text, "bench.toml").unwrap();
    let src = SyntheticSource {
        channels: 4,
        tach: false,
        ..Default::default()
    };
    let records: Vec<RunRecord> = (0..SAMPLES)
        .map(|r| {
            let case = recipe.sample_run(r).unwrap();
            let out = src.run(&case).unwrap();
            RunRecord::from_case(&case, out, LabelSchema::builtin()).unwrap()
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let mut g = c.benchmark_group("dataset_writer");
    g.throughput(Throughput::Elements(SAMPLES));
    g.sample_size(10);
    g.bench_function("write_1s_20kHz_4ch_gzip_shuffle", |b| {
        let mut k = 0;
        b.iter_batched(
            || {
                k += 1;
                dir.path().join(format!("bench{k}.h5"))
            },
            |out| {
                let mut w = DatasetWriter::create(
                    &out,
                    FileInfo {
                        recipe: &recipe,
                        shard: None,
                        runs_in_file: SAMPLES,
                        extra_attrs: vec![],
                    },
                )
                .unwrap();
                for r in &records {
                    w.push(r).unwrap();
                }
                w.finish().unwrap();
                std::fs::remove_file(&out).unwrap();
            },
            BatchSize::PerIteration,
        )
    });
    g.finish();
}

criterion_group!(benches, bench_writer);
criterion_main!(benches);
