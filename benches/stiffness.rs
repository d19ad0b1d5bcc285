//! Criterion benchmarks of the stiffness hot paths: building the table of a new crack (the
//! process-wide cache bypassed) and one table lookup.

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use gearsynth::config::{ConfigFile, Crack};
use gearsynth::geometry::MeshKind;
use gearsynth::stiffness::{mesh_model, mesh_table, CrackedGear, MeshModel};

fn bench(c: &mut Criterion) {
    let gb = ConfigFile::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/chen2013.toml"
    )))
    .unwrap()
    .gearbox()
    .unwrap();
    let model = mesh_model(&gb, MeshKind::SunPlanet).unwrap();
    for (name, q0, wc, q2) in [("crack2.C", 1.0, 1.0, 0.0), ("crack2.H", 1.5, 1.0, 1.5)] {
        let crack = Crack::from_mm_deg("b", q0, wc, q2, 60.0).unwrap();
        c.bench_function(&format!("sun crack table ({name}, uncached)"), |b| {
            b.iter(|| {
                model
                    .cracked_table(CrackedGear::Sun, 3, black_box(&crack), "")
                    .unwrap()
            })
        });
        c.bench_function(&format!("planet crack table ({name}, uncached)"), |b| {
            b.iter(|| {
                model
                    .cracked_table(CrackedGear::Planet, 3, black_box(&crack), "")
                    .unwrap()
            })
        });
    }
    c.bench_function("healthy mesh model + table (uncached)", |b| {
        b.iter(|| {
            MeshModel::new(black_box(&gb), MeshKind::SunPlanet)
                .unwrap()
                .healthy_table()
                .unwrap()
        })
    });
    let crack = Crack::from_mm_deg("b", 1.5, 1.0, 1.0, 60.0).unwrap();
    let table = mesh_table(
        &gb,
        MeshKind::SunPlanet,
        Some((CrackedGear::Sun, 0, &crack)),
    )
    .unwrap();
    let mut h = 0.0f64;
    c.bench_function("table lookup eval(h)", |b| {
        b.iter(|| {
            h += 0.013_7;
            black_box(table.eval(black_box(h)))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
