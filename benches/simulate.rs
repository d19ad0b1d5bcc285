//! Simulation throughput (design.md "Quality bars", issue 3 item 7): the chen2013 healthy case
//! (1000 rpm, 300 N·m, N = 4) integrated over **1 simulated second** (0.1 s settling + 0.9 s
//! recorded) with 20 kHz output, on one core; plus one right-hand-side evaluation, in the
//! time-loop (block) form and in the generic reference form.
//!
//! The simulate group runs the default exponential integrator (`gearsynth::expint`) and DOPRI5
//! at its default rtol (3e-5, see `config::default_rtol`) and at gearsynth 0.2.0's default 1e-5
//! (old and new side by side in one session), on the healthy case, a Crack2 H sun tooth, 2400
//! rpm and a +200 rpm ramp; `point` cases are `simulate::simulate` (point samples at 20 kHz),
//! `band` cases the dataset path (`antialias::simulate_outputs` of the series the default
//! housing sensors read, 4× oversampled and filtered). Criterion's throughput line ("elem/s",
//! one element = one simulated second) is the real-time factor: simulated seconds per
//! wall-clock second (goal ≥ 20). Before the timings, one run per case prints the integrator
//! counters.
//!
//! Run: `cargo bench --bench simulate -- --warm-up-time 1 --measurement-time 3`.

use std::time::Instant;

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use gearsynth::antialias::{self, AntiAlias};
use gearsynth::config::{ConfigFile, IntegratorKind, Operating, Simulation, SpeedProfileKind};
use gearsynth::integrate::OdeSystem;
use gearsynth::sensor::{self, SensorConfig};
use gearsynth::simulate::{prepare, simulate};
use gearsynth::stiffness::{fault_tables, FaultTables};

fn config() -> ConfigFile {
    ConfigFile::chen2013()
}

fn bench(c: &mut Criterion) {
    let cfg = config();
    let gb = cfg.gearbox().unwrap();
    let op = cfg.operating().unwrap();
    let base = cfg.simulation().unwrap();
    let tables = fault_tables(&gb, None).unwrap();

    // One RHS evaluation at a representative state (static deflection plus a perturbation).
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

    // The same evaluation through the generic sparse-spring reference (the pre-optimisation
    // form of the RHS): a like-for-like comparison under the same machine load.
    let mut sys_ref = prep.system.clone();
    c.bench_function("rhs_eval_chen2013_reference", |b| {
        b.iter(|| {
            t += 1.3e-6;
            sys_ref.rhs_reference(black_box(t), black_box(&y), &mut dy);
            black_box(dy[0])
        })
    });

    // 1 simulated second: 0.1 s settling + 0.9 s recorded at 20 kHz.
    let sim_at = |rtol: f64, integrator: IntegratorKind| Simulation {
        sampling_rate_hz: 20_000.0,
        duration_s: 0.9,
        settle_s: 0.1,
        rtol,
        integrator,
    };
    let dopri = IntegratorKind::Dopri5;
    let expo = IntegratorKind::Exponential;
    let sun_crack = fault_tables(&gb, cfg.fault("sun:crack2.H").unwrap().as_ref()).unwrap();
    let mut op2400 = op;
    op2400.speed_rpm = 2400.0;
    let mut ramp = op;
    ramp.speed_profile = SpeedProfileKind::Ramp;
    ramp.speed_end_rpm = op.speed_rpm + 200.0;
    let outputs = sensor::required_outputs(&SensorConfig::default(), gb.planets);
    // (name, band-limited, rtol, integrator, tables, operating point)
    let cases = [
        (
            "point_healthy_exponential_default",
            false,
            base.rtol,
            expo,
            &tables,
            op,
        ),
        (
            "point_healthy_dopri5_rtol_3e-5",
            false,
            base.rtol,
            dopri,
            &tables,
            op,
        ),
        (
            "point_healthy_dopri5_rtol_1e-5_v0.2.0_default",
            false,
            1e-5,
            dopri,
            &tables,
            op,
        ),
        (
            "band_healthy_exponential_default",
            true,
            base.rtol,
            expo,
            &tables,
            op,
        ),
        (
            "band_healthy_dopri5_rtol_3e-5",
            true,
            base.rtol,
            dopri,
            &tables,
            op,
        ),
        (
            "band_sun_crack2H_exponential",
            true,
            base.rtol,
            expo,
            &sun_crack,
            op,
        ),
        (
            "band_sun_crack2H_dopri5_rtol_3e-5",
            true,
            base.rtol,
            dopri,
            &sun_crack,
            op,
        ),
        (
            "band_2400rpm_exponential",
            true,
            base.rtol,
            expo,
            &tables,
            op2400,
        ),
        (
            "band_2400rpm_dopri5_rtol_3e-5",
            true,
            base.rtol,
            dopri,
            &tables,
            op2400,
        ),
        (
            "band_ramp_exponential",
            true,
            base.rtol,
            expo,
            &tables,
            ramp,
        ),
        (
            "band_ramp_dopri5_rtol_3e-5",
            true,
            base.rtol,
            dopri,
            &tables,
            ramp,
        ),
    ];
    let run = |band: bool, sim: &Simulation, tab: &FaultTables, o: &Operating| {
        if band {
            antialias::simulate_outputs(&gb, tab, o, sim, &AntiAlias::default(), Some(&outputs))
        } else {
            simulate(&gb, tab, o, sim)
        }
        .unwrap()
    };
    // Counters from one run of each case.
    for &(name, band, rtol, integrator, tab, o) in &cases {
        let sim = sim_at(rtol, integrator);
        let simulated = sim.duration_s + sim.settle_s;
        let t0 = Instant::now();
        let r = run(band, &sim, tab, &o);
        let wall = t0.elapsed().as_secs_f64();
        let s = r.stats;
        eprintln!(
            "chen2013 {name}: {simulated:.3} s simulated in {wall:.3} s wall \
             ({:.2}× real time); steps {} (rejected {}), RHS evaluations {} ({:.0} per \
             simulated s), contact states {}",
            simulated / wall,
            s.steps,
            s.rejected,
            s.rhs_evals,
            s.rhs_evals as f64 / simulated,
            s.contact_states,
        );
    }
    let mut g = c.benchmark_group("simulate_chen2013_1s_20kHz");
    g.sample_size(10);
    // One element = one simulated second: elem/s is the real-time factor.
    g.throughput(Throughput::Elements(1));
    for &(name, band, rtol, integrator, tab, o) in &cases {
        let sim = sim_at(rtol, integrator);
        g.bench_function(name, |b| {
            b.iter(|| black_box(run(band, &sim, tab, &o).len()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
