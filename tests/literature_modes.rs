//! Natural frequencies and mode structure against published values.
//!
//! Sources: Chen & Shao (2013) Table 3 (14 natural frequencies of the Table 2 gearbox, with mode
//! type and multiplicity); Lin & Parker (1999), "Analytical characterization of the unique
//! properties of planetary gear free vibration", J. Vib. Acoust. 121: for equally spaced planets
//! every mode is rotational (single), translational (double) or a planet mode (multiplicity
//! N − 3), with 6 rotational (rigid body included), 6 translational and 3 planet frequencies.

use gearsynth::config::{ConfigFile, Gearbox, MeshStiffnessOverride};
use gearsynth::model::{modes, Mode, ModeKind, PlanetaryModel};

fn chen_config() -> ConfigFile {
    ConfigFile::chen2013()
}

/// The Table 2 gearbox with N planets; Z_p = 21, Z_r = 72 for N = 3 and 6 (paper Sec. 4.2).
fn gearbox(n: usize) -> Gearbox {
    let mut c = chen_config();
    c.gearbox.planets = n;
    if n % 3 == 0 {
        c.gearbox.planet.teeth = 21;
        c.gearbox.ring.teeth = 72;
    }
    c.gearbox().unwrap()
}

/// Table 3 (Hz) with type letters.
const TABLE3: [(f64, ModeKind); 14] = [
    (1115.0, ModeKind::Translational),
    (2003.0, ModeKind::Translational),
    (2878.0, ModeKind::Translational),
    (3112.0, ModeKind::Rotational),
    (3642.0, ModeKind::Planet),
    (3714.0, ModeKind::Rotational),
    (3951.0, ModeKind::Translational),
    (5255.0, ModeKind::Rotational),
    (11485.0, ModeKind::Planet),
    (13273.0, ModeKind::Translational),
    (16278.0, ModeKind::Rotational),
    (18115.0, ModeKind::Planet),
    (19701.0, ModeKind::Translational),
    (21005.0, ModeKind::Rotational),
];

fn check_table3(ms: &[Mode], tol: f64) -> f64 {
    assert_eq!(ms.len(), 15, "14 elastic frequencies + rigid body");
    assert_eq!(ms[0].kind, ModeKind::RigidBody);
    assert!(ms[0].freq_hz.abs() < 1e-6);
    let mut worst: f64 = 0.0;
    for (m, &(f, kind)) in ms[1..].iter().zip(TABLE3.iter()) {
        let rel = (m.freq_hz - f).abs() / f;
        worst = worst.max(rel);
        assert!(
            rel < tol,
            "{} Hz vs Table 3 {} Hz: {:.3}%",
            m.freq_hz,
            f,
            100.0 * rel
        );
        assert_eq!(m.kind, kind, "type of the {f} Hz mode");
        let mult = match kind {
            ModeKind::Translational => 2,
            _ => 1,
        };
        assert_eq!(m.multiplicity, mult, "multiplicity of the {f} Hz mode");
    }
    worst
}

/// Table 3 with the mean mesh stiffnesses that fit it (k_sp = 3.936e8, k_rp = 7.283e8 N/m,
/// BRIEF "Published facts": within 0.04%). Tolerance 0.1% here (Table 3 is given to 4–5 digits).
#[test]
fn table3_calibrated_constant_stiffness() {
    let gb = gearbox(4);
    let m = PlanetaryModel::new(&gb, 3.936e8, 7.283e8).unwrap();
    let worst = check_table3(&modes(&m).unwrap(), 1e-3);
    assert!(worst < 4.5e-4, "worst {worst}");
}

/// Table 3 through the `mesh_stiffness_n_per_m` override of a config (same constants).
#[test]
fn table3_via_config_override() {
    let mut c = chen_config();
    c.gearbox.mesh_stiffness_n_per_m = Some(MeshStiffnessOverride {
        sun_planet: 3.936e8,
        ring_planet: 7.283e8,
    });
    let gb = c.gearbox().unwrap();
    let (ksp, krp) = gearsynth::model::mean_mesh_stiffness(&gb).unwrap();
    let m = PlanetaryModel::new(&gb, ksp, krp).unwrap();
    check_table3(&modes(&m).unwrap(), 1e-3);
}

/// Lin & Parker (1999) mode structure for N = 3..6 (exact rules; tolerance is numerical).
#[test]
fn lin_parker_structure_n3_to_n6() {
    for n in 3..=6 {
        let gb = gearbox(n);
        let m = PlanetaryModel::new(&gb, 3.936e8, 7.283e8).unwrap();
        let ms = modes(&m).unwrap();
        let count = |k: ModeKind| ms.iter().filter(|x| x.kind == k).count();
        assert_eq!(count(ModeKind::RigidBody), 1, "N = {n}");
        assert_eq!(count(ModeKind::Rotational), 5, "N = {n}");
        assert_eq!(count(ModeKind::Translational), 6, "N = {n}");
        assert_eq!(
            count(ModeKind::Planet),
            if n > 3 { 3 } else { 0 },
            "N = {n}"
        );
        let dofs: usize = ms.iter().map(|x| x.multiplicity).sum();
        assert_eq!(dofs, 3 * (n + 3));
        for x in &ms {
            let want = match x.kind {
                ModeKind::Translational => 2,
                ModeKind::Planet => n - 3,
                _ => 1,
            };
            assert_eq!(x.multiplicity, want, "N = {n}, {} Hz", x.freq_hz);
            let s = &x.shape;
            let central_t = (0..9)
                .filter(|d| d % 3 != 2)
                .map(|d| s[d].abs())
                .fold(0.0, f64::max);
            let central_r = (0..9)
                .filter(|d| d % 3 == 2)
                .map(|d| s[d].abs())
                .fold(0.0, f64::max);
            let peak = s.iter().map(|v| v.abs()).fold(0.0, f64::max);
            match x.kind {
                ModeKind::Rotational | ModeKind::RigidBody => {
                    assert!(central_t < 1e-8 * peak);
                    // every planet moves identically
                    for p in 1..n {
                        for c in 0..3 {
                            assert!((s[9 + 3 * p + c] - s[9 + c]).abs() < 1e-8 * peak);
                        }
                    }
                }
                ModeKind::Translational => assert!(central_r < 1e-8 * peak),
                ModeKind::Planet => assert!(central_t.max(central_r) < 1e-8 * peak),
            }
        }
    }
}

/// Table 3 through the potential-energy mesh stiffness (healthy means of the stiffness tables
/// with the preset's bore radii). Tolerance 1% (the bar: the bore radii were fitted to
/// the two calibrated means, so the residual is that of the fit plus the 0.04% of the model).
#[test]
fn table3_potential_energy_stiffness() {
    let gb = gearbox(4);
    assert!(gb.mesh_stiffness_override.is_none());
    let (ksp, krp) = gearsynth::model::mean_mesh_stiffness(&gb).unwrap();
    let m = PlanetaryModel::new(&gb, ksp, krp).unwrap();
    check_table3(&modes(&m).unwrap(), 1e-2);
}
