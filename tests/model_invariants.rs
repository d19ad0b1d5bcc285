//! Structural invariants of the lumped model and the simulation (self-consistency, not
//! literature values): symmetry, the rank-one mesh structure against the Lin & Parker block
//! formulas, gyroscopic antisymmetry, the rigid-body mode, mesh-phasing cancellation, energy
//! conservation without damping and its decay with damping, and the static torque balance.

use std::sync::Arc;

use gearsynth::config::{ConfigFile, Gearbox, Simulation};
use gearsynth::integrate::{Dopri5, Dopri5Options, OdeSystem, OutputGrid};
use gearsynth::model::{mesh_phasing, modal_basis, PlanetaryModel};
use gearsynth::simulate::{prepare, simulate_fault};
use gearsynth::stiffness::MeshTable;
use nalgebra::DMatrix;

fn config() -> ConfigFile {
    ConfigFile::chen2013()
}

fn gearbox(n: usize, angles: Option<Vec<f64>>) -> Gearbox {
    let mut c = config();
    c.gearbox.planets = n;
    if n % 3 == 0 {
        c.gearbox.planet.teeth = 21;
        c.gearbox.ring.teeth = 72;
    }
    c.gearbox.planet_angles_deg = angles;
    c.gearbox().unwrap()
}

fn asym(m: &DMatrix<f64>) -> f64 {
    (m - m.transpose()).amax() / m.amax().max(1e-300)
}

#[test]
fn symmetry_and_block_formulas() {
    let cases = [
        gearbox(3, None),
        gearbox(4, None),
        gearbox(5, None),
        gearbox(6, None),
        gearbox(4, Some(vec![0.0, 93.6, 180.0, 270.0])),
    ];
    for gb in &cases {
        let m = PlanetaryModel::new(gb, 3.9e8, 7.3e8).unwrap();
        assert_eq!(m.ndof, 3 * (gb.planets + 3));
        assert!(asym(&m.mass_matrix()) == 0.0);
        assert!(asym(&m.mean_stiffness_matrix()) < 1e-15);
        // Distinct stiffness per mesh: the rank-one sum equals the block formulas.
        let k: Vec<f64> = (0..2 * gb.planets)
            .map(|j| 3e8 + 1.7e7 * j as f64)
            .collect();
        let a = m.mesh_matrix(&k);
        let b = m.block_formula_km(&k);
        assert!(asym(&a) < 1e-15);
        let rel = (&a - &b).amax() / b.amax();
        assert!(
            rel < 1e-14,
            "N = {}: rank-one vs blocks {rel:e}",
            gb.planets
        );
        // Gyroscopic matrix antisymmetric, centripetal diagonal and non-negative.
        let g = m.gyroscopic_matrix();
        assert!((&g + g.transpose()).amax() == 0.0);
        assert!(g.amax() > 0.0);
        let ko = m.centripetal_matrix();
        assert!(ko.iter().all(|&v| v >= 0.0));
        // Each mesh vector has 6 entries.
        for mesh in &m.meshes {
            assert_eq!(mesh.v.val.iter().filter(|v| **v != 0.0).count(), 6);
        }
    }
}

#[test]
fn rigid_body_mode_is_kinematic() {
    let gb = gearbox(4, None);
    let m = PlanetaryModel::new(&gb, 3.9e8, 7.3e8).unwrap();
    let b = modal_basis(&m).unwrap();
    assert_eq!(b.rigid, 1);
    assert_eq!(b.omega[0], 0.0);
    let phi: Vec<f64> = b.phi.column(0).iter().cloned().collect();
    let peak = phi.iter().map(|v| v.abs()).fold(0.0, f64::max);
    // No mesh or bearing deflects; the ring does not move.
    for mesh in &m.meshes {
        assert!(mesh.v.dot(&phi).abs() < 1e-9 * peak);
    }
    for s in &m.bearings {
        assert!(s.dot(&phi).abs() < 1e-9 * peak);
    }
    for v in &phi[3..6] {
        assert!(v.abs() < 1e-9 * peak);
    }
    // u_s / u_c = cos α_s + cos α_r for the lumped model.
    let ratio = phi[8] / phi[2];
    assert!((ratio - 2.0 * m.alpha.cos()).abs() < 1e-8, "{ratio}");
}

/// Parker & Lin (2004): with Z_r mod N = 2 (paper set, N = 4) the f_m component of the
/// transmission-error excitation cancels on the ring (torque and force) and on the sun; with
/// Z_r mod N = 0 (N = 5 with Z_r = 70) it adds up on the rotations (N times one mesh).
#[test]
fn mesh_phasing_cancellation() {
    for (n, cancels) in [(4usize, true), (5, false)] {
        let gb = gearbox(n, None);
        let m = PlanetaryModel::new(&gb, 3.9e8, 7.3e8).unwrap();
        let p = mesh_phasing(&gb).unwrap();
        // γ_sp,n = −Z_s ψ_n/2π with the integer part kept.
        for (k, psi) in gb.planet_angles.iter().enumerate() {
            let expect = -(gb.sun.teeth as f64) * psi / (2.0 * std::f64::consts::PI);
            assert!((p.gamma_sp[k] - expect).abs() < 1e-12);
        }
        let mut re = vec![0.0; m.ndof];
        let mut im = vec![0.0; m.ndof];
        for (j, mesh) in m.meshes.iter().enumerate() {
            let ph = 2.0 * std::f64::consts::PI * p.offset(j);
            let v = mesh.v.dense(m.ndof);
            for d in 0..m.ndof {
                re[d] += ph.cos() * v[d];
                im[d] += ph.sin() * v[d];
            }
        }
        let ring_sun: f64 = (3..9).map(|d| re[d].hypot(im[d])).fold(0.0, f64::max);
        if cancels {
            assert!(ring_sun < 1e-12, "N = {n}: central excitation {ring_sun:e}");
        } else {
            let ring_u = re[5].hypot(im[5]);
            assert!(
                (ring_u - n as f64).abs() < 1e-9,
                "N = {n}: ring torque {ring_u}"
            );
        }
    }
}

/// Without damping, transmission error and load, with constant mesh stiffness, the energy
/// ½ q̇ᵀMq̇ + ½ qᵀ(K_b + K_m − Ω_c² K_Ω) q is conserved (gyroscopic forces and the M-orthogonal
/// rigid-body projection do no work); with ζ = 0.05 it decays.
#[test]
fn energy_conserved_without_damping_and_decays_with_it() {
    for (zeta, conserve) in [(0.0, true), (0.05, false)] {
        let mut c = config();
        c.gearbox.damping_ratio = zeta;
        c.gearbox.transmission_error_um = 0.0;
        c.operating.torque_nm = 0.0;
        let gb = c.gearbox().unwrap();
        let op = c.operating().unwrap();
        let (ksp, krp) = (3.936e8, 7.283e8);
        let tsp = Arc::new(MeshTable::constant(ksp).unwrap());
        let trp = Arc::new(MeshTable::constant(krp).unwrap());
        let sp: Vec<_> = (0..4).map(|_| tsp.clone()).collect();
        let rp: Vec<_> = (0..4).map(|_| trp.clone()).collect();
        let prep = prepare(&gb, &sp, &rp, &op, &c.simulation().unwrap()).unwrap();
        let model = PlanetaryModel::new(&gb, ksp, krp).unwrap();
        let basis = modal_basis(&model).unwrap();
        let om = op.speed_rpm * 2.0 * std::f64::consts::PI / 60.0 * 30.0 / 100.0;
        let k = model.mean_stiffness_matrix() - model.centripetal_matrix() * (om * om);
        let n = model.ndof;
        // Start on a mix of elastic modes (M-orthogonal to the rigid-body mode).
        let mut y0 = vec![0.0; 2 * n];
        for i in [1usize, 5, 9, 14] {
            for (d, y) in y0.iter_mut().take(n).enumerate() {
                *y += 1e-6 * basis.phi[(d, i)];
            }
        }
        let energy = |y: &[f64]| {
            let q = nalgebra::DVector::from_column_slice(&y[..n]);
            let kin: f64 = (0..n).map(|d| model.mass[d] * y[n + d] * y[n + d]).sum();
            0.5 * kin + 0.5 * q.dot(&(&k * &q))
        };
        let e0 = energy(&y0);
        let mut sys = prep.system.clone();
        let mut opts = Dopri5Options::new(1e-10, prep.atol.iter().map(|_| 1e-16).collect());
        opts.max_steps = 10_000_000;
        let mut dopri = Dopri5::new(sys.dim(), opts).unwrap();
        let mut es = Vec::new();
        let grid = OutputGrid {
            t_first: 0.0,
            dt: 1e-3,
            n: 11,
        };
        dopri
            .integrate(
                &mut sys,
                0.0,
                &y0,
                0.01,
                grid,
                |_| None,
                |_, _, y| es.push(energy(y)),
            )
            .unwrap();
        if conserve {
            for e in &es {
                assert!((e - e0).abs() < 1e-6 * e0, "energy {e} vs {e0}");
            }
        } else {
            for w in es.windows(2) {
                assert!(w[1] < w[0], "energy must decay: {es:?}");
            }
            assert!(es[10] < 0.5 * e0);
        }
    }
}

/// Static torque balance: the mean sun–planet mesh forces times the sun base radius carry the
/// input torque (300 N·m), within 0.5% (the transmission error and stiffness variation average
/// out over whole mesh cycles).
#[test]
fn mean_mesh_forces_carry_the_input_torque() {
    let c = config();
    let gb = c.gearbox().unwrap();
    let op = c.operating().unwrap();
    let sim = Simulation {
        sampling_rate_hz: 35_000.0,
        duration_s: 0.02,
        settle_s: 0.03,
        rtol: 1e-6,
        integrator: Default::default(),
    };
    let r = simulate_fault(&gb, None, &op, &sim).unwrap();
    let rs = gb.base_radius(gb.sun.teeth);
    let n = r.len() as f64;
    let torque: f64 = (0..gb.planets)
        .map(|p| r.mesh_force[p].iter().sum::<f64>() / n * rs)
        .sum();
    assert!(
        (torque - op.torque_nm).abs() < 5e-3 * op.torque_nm,
        "Σ F_sp r_s = {torque} N·m"
    );
    assert!(r.stats.rhs_evals > 0 && r.stats.steps > 0);
    for row in r.displacement.iter().chain(&r.acceleration) {
        assert!(row.iter().all(|v| v.is_finite()));
    }
}
