//! The exponential integrator (`gearsynth::expint`, the default) gives the same bits whichever
//! compiled form of its step runs: the AVX2 kernels or the portable ones, the loop compiled for
//! the model's size or for any size. A dataset must not depend on the machine that made it.

mod dataset_support;
use dataset_support::set_planets;
use gearsynth::antialias::{self, AntiAlias};
use gearsynth::config::{ConfigFile, IntegratorKind};
use gearsynth::expint::KERNEL_CHOICE;
use gearsynth::signals::SimResult;
use gearsynth::stiffness::fault_tables;
use std::sync::atomic::Ordering;

fn series(r: &SimResult) -> Vec<&Vec<f64>> {
    r.displacement
        .iter()
        .chain(&r.velocity)
        .chain(&r.acceleration)
        .chain(&r.mesh_force)
        .chain(&r.mesh_stiffness)
        .chain([&r.carrier_angle, &r.sun_angle])
        .collect()
}

#[test]
fn every_compiled_form_of_the_step_gives_the_same_bits() {
    let cfg = ConfigFile::chen2013();
    let mut sim = cfg.simulation().unwrap();
    assert_eq!(sim.integrator, IntegratorKind::Exponential);
    sim.duration_s = 0.05;
    sim.settle_s = 0.02;
    for (planets, fault) in [
        (4, None),
        (4, Some("sun:crack2.H")),
        (3, Some("planet1:crack2.D")),
    ] {
        let mut c = cfg.clone();
        set_planets(&mut c, planets);
        let gb = c.gearbox().unwrap();
        let mut op = c.operating().unwrap();
        // A ramp, so that the speed terms are exercised as well.
        op.speed_end_rpm = op.speed_rpm + 150.0;
        op.speed_profile = gearsynth::config::SpeedProfileKind::Ramp;
        let f = fault.map(|s| c.fault(s).unwrap().unwrap());
        let tables = fault_tables(&gb, f.as_ref()).unwrap();
        let runs: Vec<SimResult> = [0u8, 1, 2]
            .iter()
            .map(|&k| {
                KERNEL_CHOICE.store(k, Ordering::SeqCst);
                let r = antialias::simulate(&gb, &tables, &op, &sim, &AntiAlias::default());
                KERNEL_CHOICE.store(0, Ordering::SeqCst);
                r.unwrap()
            })
            .collect();
        for k in 1..3 {
            for (i, (a, b)) in series(&runs[0]).iter().zip(series(&runs[k])).enumerate() {
                assert_eq!(a.len(), b.len());
                let same = a
                    .iter()
                    .zip(b.iter())
                    .all(|(x, y)| x.to_bits() == y.to_bits());
                assert!(
                    same,
                    "{planets} planets, {fault:?}: series {i} differs with kernel choice {k}"
                );
            }
        }
    }
}
