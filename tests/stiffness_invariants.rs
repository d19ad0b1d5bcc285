//! Invariants of the mesh-stiffness tables (self-consistency, not literature values).

use std::path::Path;
use std::sync::Arc;

use gearsynth::config::{ConfigFile, Crack, CrackSite, Fault, Gearbox};
use gearsynth::geometry::MeshKind;
use gearsynth::stiffness::crack::CrackedTooth;
use gearsynth::stiffness::{
    contact_ratio, fault_tables, mesh_table, CrackedGear, MeshModel, MeshTable,
};

fn gb() -> Gearbox {
    ConfigFile::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/chen2013.toml"
    )))
    .unwrap()
    .gearbox()
    .unwrap()
}

fn crack(q0: f64, wc: f64, q2: f64, a: f64) -> Crack {
    Crack::from_mm_deg("t", q0, wc, q2, a).unwrap()
}

fn tables(g: &Gearbox) -> Vec<(MeshKind, MeshTable, u32)> {
    let c = crack(1.5, 1.0, 1.0, 60.0);
    vec![
        (
            MeshKind::SunPlanet,
            mesh_table(g, MeshKind::SunPlanet, None).unwrap(),
            1,
        ),
        (
            MeshKind::RingPlanet,
            mesh_table(g, MeshKind::RingPlanet, None).unwrap(),
            1,
        ),
        (
            MeshKind::SunPlanet,
            mesh_table(g, MeshKind::SunPlanet, Some((CrackedGear::Sun, 3, &c))).unwrap(),
            30,
        ),
        (
            MeshKind::SunPlanet,
            mesh_table(g, MeshKind::SunPlanet, Some((CrackedGear::Planet, 11, &c))).unwrap(),
            20,
        ),
        (
            MeshKind::RingPlanet,
            mesh_table(g, MeshKind::RingPlanet, Some((CrackedGear::Planet, 11, &c))).unwrap(),
            20,
        ),
    ]
}

#[test]
fn periodic_with_the_cracked_gear_tooth_count() {
    let g = gb();
    for (_, t, p) in tables(&g) {
        assert_eq!(t.period_cycles(), p);
        for i in 0..997 {
            let h = p as f64 * i as f64 / 997.0 + 1e-4;
            for k in [-2.0, 1.0, 3.0] {
                let a = t.eval(h);
                let b = t.eval(h + k * p as f64);
                assert!((a - b).abs() <= 1e-7 * a, "h {h}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn positive_and_finite() {
    let g = gb();
    for (_, t, p) in tables(&g) {
        assert!(t.min() > 1e8 && t.max() < 2e9);
        for (_, k) in t.samples(400 * p as usize) {
            assert!(k.is_finite() && k > 0.0);
        }
    }
}

#[test]
fn single_pair_below_double_pair() {
    let g = gb();
    for kind in [MeshKind::SunPlanet, MeshKind::RingPlanet] {
        let m = MeshModel::new(&g, kind).unwrap();
        let t = mesh_table(&g, kind, None).unwrap();
        let eps = contact_ratio(&g, kind);
        // Double contact on [0, ε − 1), single on [ε − 1, 1).
        let n = 400;
        let mut max_single: f64 = 0.0;
        let mut min_double = f64::INFINITY;
        for i in 0..n {
            let h = (i as f64 + 0.5) / n as f64;
            let pairs = m.geometry.pairs_count(h);
            if h < eps - 1.0 {
                assert_eq!(pairs, 2);
                min_double = min_double.min(t.eval(h));
            } else {
                assert_eq!(pairs, 1);
                max_single = max_single.max(t.eval(h));
            }
        }
        assert!(
            max_single < min_double,
            "{kind:?}: {max_single} vs {min_double}"
        );
        // The jumps are where the contact changes.
        let tr = t.transitions();
        assert_eq!(tr.len(), 2);
        assert!(tr[0].abs() < 1e-12 && (tr[1] - (eps - 1.0)).abs() < 1e-12);
    }
}

#[test]
fn table_matches_direct_evaluation() {
    let g = gb();
    let c = crack(1.0, 1.0, 0.0, 60.0);
    for kind in [MeshKind::SunPlanet, MeshKind::RingPlanet] {
        let m = MeshModel::new(&g, kind).unwrap();
        let healthy = mesh_table(&g, kind, None).unwrap();
        for i in 0..500 {
            let h = (i as f64 + 0.37) / 500.0;
            let direct: f64 = m
                .geometry
                .pairs_in_contact(h)
                .map(|(_, tau)| m.pair_stiffness_direct(tau))
                .sum();
            let e = (healthy.eval(h) - direct).abs() / direct;
            assert!(e < 1e-6, "{kind:?} h {h}: rel err {e}");
        }
    }
    // Cracked sun tooth: fast slice path against the direct slice integral.
    let m = MeshModel::new(&g, MeshKind::SunPlanet).unwrap();
    let ct = CrackedTooth::new(&m.central, g.face_width, &c, "").unwrap();
    let t = mesh_table(&g, MeshKind::SunPlanet, Some((CrackedGear::Sun, 0, &c))).unwrap();
    for i in 0..200 {
        let tau = m.contact_ratio() * (i as f64 + 0.5) / 200.0;
        let cp = m.geometry.contact(tau);
        let l = m.central.load(cp.roll_central);
        let fast = ct.compliance(&l, m.central.compliance(cp.roll_central).total());
        let slow = ct.compliance_direct(cp.roll_central);
        // Interpolated partial crack moments: 1e-7 relative (the table itself is 1e-6).
        assert!(
            (fast - slow).abs() / slow < 1e-7,
            "τ {tau}: {fast} vs {slow}"
        );
        // Table at h = τ (tooth 0 enters at 0) against the direct sum.
        let direct: f64 = m
            .geometry
            .pairs_in_contact(tau)
            .map(|(j, tt)| {
                if j.rem_euclid(30) == 0 {
                    let cp = m.geometry.contact(tt);
                    let lc = m.central.load(cp.roll_central);
                    let lp = m.planet.load(cp.roll_planet);
                    let comp = m.hertz / g.face_width
                        + ct.compliance_direct(cp.roll_central)
                        + m.central_foundation.as_ref().unwrap().compliance(&lc) / g.face_width
                        + m.planet.compliance(cp.roll_planet).total() / g.face_width
                        + m.planet_foundation.compliance(&lp) / g.face_width;
                    1.0 / comp
                } else {
                    m.pair_stiffness_direct(tt)
                }
            })
            .sum();
        let e = (t.eval(tau) - direct).abs() / direct;
        assert!(e < 1e-6, "cracked h {tau}: rel err {e}");
    }
}

#[test]
fn fault_tables_share_healthy_tables_and_keep_healthy_means() {
    let g = gb();
    let healthy = fault_tables(&g, None).unwrap();
    assert_eq!(healthy.sun_planet.len(), 4);
    assert!(Arc::ptr_eq(&healthy.sun_planet[0], &healthy.sun_planet[3]));
    let c = crack(1.0, 1.0, 0.0, 60.0);
    let sun = Fault {
        site: CrackSite::Sun { tooth: 2 },
        crack: c,
        name: None,
    };
    let ft = fault_tables(&g, Some(&sun)).unwrap();
    assert_eq!(ft.sun_planet[0].period_cycles(), 30);
    assert!(Arc::ptr_eq(&ft.sun_planet[0], &ft.sun_planet[2]));
    assert!(Arc::ptr_eq(&ft.ring_planet[0], &healthy.ring_planet[0]));
    assert_eq!(ft.healthy_means(), healthy.healthy_means());
    assert!(ft.sun_planet[0].mean() < healthy.sun_planet[0].mean());
    let pl = Fault {
        site: CrackSite::Planet {
            planet: 2,
            tooth: 5,
        },
        crack: c,
        name: None,
    };
    let ft = fault_tables(&g, Some(&pl)).unwrap();
    assert_eq!(ft.sun_planet[2].period_cycles(), 20);
    assert!(Arc::ptr_eq(&ft.sun_planet[0], &healthy.sun_planet[0]));
    assert!(Arc::ptr_eq(&ft.ring_planet[2], &healthy.ring_planet[0]));
    // Cached: the same Arc again.
    let again = fault_tables(&g, Some(&pl)).unwrap();
    assert!(Arc::ptr_eq(&ft.sun_planet[2], &again.sun_planet[2]));
    // With the option, the planet crack also weakens its ring mesh.
    let mut g2 = g.clone();
    g2.planet_crack_on_ring_mesh = true;
    let ft = fault_tables(&g2, Some(&pl)).unwrap();
    assert_eq!(ft.ring_planet[2].period_cycles(), 20);
    assert!(ft.ring_planet[2].min() < healthy.ring_planet[0].min());
}

#[test]
fn override_gives_constant_tables() {
    let mut g = gb();
    g.mesh_stiffness_override = Some(gearsynth::config::MeshStiffnessOverride {
        sun_planet: 5e8,
        ring_planet: 6e8,
    });
    let ft = fault_tables(&g, None).unwrap();
    assert_eq!(ft.healthy_means(), (5e8, 6e8));
    assert!(ft.sun_planet[0].transitions().is_empty());
}

#[test]
fn crack_through_the_tooth_is_refused() {
    let g = gb();
    let c = crack(2.0, 1.0, 0.0, 60.0);
    let e = mesh_table(&g, MeshKind::SunPlanet, Some((CrackedGear::Sun, 0, &c))).unwrap_err();
    assert!(e.is_input());
    let s = e.to_string();
    assert!(
        s.contains("q0_mm") && s.contains("must be below 1.85"),
        "{s}"
    );
    // The planet tooth is thinner at the root: its limit is lower.
    let c = crack(1.75, 1.0, 0.0, 60.0);
    assert!(mesh_table(&g, MeshKind::SunPlanet, Some((CrackedGear::Planet, 0, &c))).is_err());
    assert!(mesh_table(&g, MeshKind::SunPlanet, Some((CrackedGear::Sun, 0, &c))).is_ok());
    // Tooth index out of range.
    let c = crack(1.0, 1.0, 0.0, 60.0);
    assert!(
        mesh_table(&g, MeshKind::SunPlanet, Some((CrackedGear::Sun, 30, &c)))
            .unwrap_err()
            .is_input()
    );
}

#[test]
fn sainsot_range_gives_warnings_not_errors() {
    let mut g = gb();
    assert!(gearsynth::stiffness::stiffness_warnings(&g)
        .unwrap()
        .is_empty());
    // A thin sun rim (bore at 90 % of the root radius) is outside the fitted range.
    g.sun_bore_radius = Some(0.9 * 23.375e-3);
    let w = gearsynth::stiffness::stiffness_warnings(&g).unwrap();
    assert!(
        !w.is_empty() && w.iter().all(|s| s.starts_with("sun: Sainsot")),
        "{w:?}"
    );
    assert!(fault_tables(&g, None).is_ok());
    // A ring rim radius adds a ring foundation term: the ring mesh gets more compliant.
    let base = mesh_table(&gb(), MeshKind::RingPlanet, None)
        .unwrap()
        .mean();
    let mut g = gb();
    g.ring_rim_radius = Some(70e-3);
    let with_rim = mesh_table(&g, MeshKind::RingPlanet, None).unwrap().mean();
    assert!(with_rim < base, "{with_rim} vs {base}");
    // An impossible bore is an input error naming the key.
    let mut g = gb();
    g.planet_bore_radius = Some(20e-3);
    let e = fault_tables(&g, None).unwrap_err();
    assert!(
        e.is_input() && e.to_string().contains("planet_bore_radius_mm"),
        "{e}"
    );
}
