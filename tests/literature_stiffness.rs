//! Literature checks of the potential-energy mesh stiffness (Chen & Shao 2013, J. Vib. Acoust.
//! 135, 031004, Sec. 2.2, Table 1, Figs. 4–7; Tian 2004 / Wu, Zuo & Parey 2008 for the α-form).
//! Each test states its source and tolerance.

use std::path::Path;

use gearsynth::config::{ConfigFile, Crack, Gearbox};
use gearsynth::geometry::MeshKind;
use gearsynth::stiffness::tooth::hertz_compliance_per_width;
use gearsynth::stiffness::{fault_tables, mesh_table, CrackedGear, MeshModel};

fn cfg() -> ConfigFile {
    ConfigFile::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/chen2013.toml"
    )))
    .unwrap()
}

fn gb() -> Gearbox {
    cfg().gearbox().unwrap()
}

fn table_crack(group: &str, case: &str) -> Crack {
    let c = &cfg().cracks[group][case];
    Crack::from_mm_deg("t", c.q0_mm, c.wc_ratio, c.q2_mm, c.angle_deg).unwrap()
}

/// Paper Eq. 11: 1/k_h = 4(1 − ν²)/(π E W). With E = 2.068e11 Pa, ν = 0.3, W = 25 mm,
/// k_h = π·2.068e11·0.025/(4·0.91) = 4.4621e9 N/m (hand value, 5 significant digits; tolerance
/// 1e-4 relative for the rounding of the hand value).
#[test]
fn hertz_term_value() {
    let g = gb();
    let kh = g.face_width / hertz_compliance_per_width(g.youngs_modulus, g.poisson_ratio);
    assert!((kh - 4.4621e9).abs() / 4.4621e9 < 1e-4, "k_h = {kh}");
}

/// Tian (2004) closed α-form (paper Eqs. 8–10 written in the involute angle α) against the
/// general centreline integration, for sun and planet teeth along the whole contact path. The
/// two are the same integrals in different variables; tolerance 1e-9 relative (quadrature).
#[test]
fn tian_alpha_form_matches_general_integration() {
    let g = gb();
    let m = MeshModel::new(&g, MeshKind::SunPlanet).unwrap();
    let eps = m.contact_ratio();
    for i in 0..=20 {
        let tau = eps * i as f64 / 20.0;
        let c = m.geometry.contact(tau);
        for (tooth, roll) in [(&m.central, c.roll_central), (&m.planet, c.roll_planet)] {
            let a = tooth.compliance(roll);
            let b = tooth.compliance_tian(roll);
            for (x, y) in [
                (a.bending, b.bending),
                (a.shear, b.shear),
                (a.axial, b.axial),
            ] {
                assert!((x - y).abs() <= 1e-9 * x.abs().max(1e-30), "{x} vs {y}");
            }
        }
    }
}

/// Table 1 case A (0, 0, 0, 0°) is the healthy gear (Chen & Shao 2013, Table 1 and Figs. 4–6,
/// where curve A is the healthy reference): identical tables (exact).
#[test]
fn case_a_equals_healthy() {
    let g = gb();
    let healthy = mesh_table(&g, MeshKind::SunPlanet, None).unwrap();
    for group in ["crack1", "crack2", "crack3"] {
        let a = table_crack(group, "A");
        for gear in [CrackedGear::Sun, CrackedGear::Planet] {
            let t = mesh_table(&g, MeshKind::SunPlanet, Some((gear, 0, &a))).unwrap();
            assert_eq!(t.mean(), healthy.mean());
            assert_eq!(t.min(), healthy.min());
            for i in 0..500 {
                let h = 30.0 * i as f64 / 500.0;
                assert_eq!(t.eval(h), healthy.eval(h));
            }
        }
    }
}

fn min_mean(gear: CrackedGear, group: &str, case: &str) -> (f64, f64) {
    let g = gb();
    let c = table_crack(group, case);
    let t = mesh_table(&g, MeshKind::SunPlanet, Some((gear, 0, &c))).unwrap();
    (t.min(), t.mean())
}

/// Chen & Shao (2013) Sec. 3 and Figs. 4–5: "as the growth of crack size ... more serious
/// deduction happens to the gear mesh stiffness": min and mean fall strictly from A to H in
/// Crack1 and Crack2, for a sun and for a planet crack (qualitative; strict ordering).
#[test]
fn stiffness_falls_with_crack_size() {
    for gear in [CrackedGear::Sun, CrackedGear::Planet] {
        for group in ["crack1", "crack2"] {
            let v: Vec<_> = ["A", "B", "C", "D", "H"]
                .iter()
                .map(|c| min_mean(gear, group, c))
                .collect();
            for w in v.windows(2) {
                assert!(w[1].0 < w[0].0, "{gear:?} {group} min {v:?}");
                assert!(w[1].1 < w[0].1, "{gear:?} {group} mean {v:?}");
            }
        }
    }
}

/// Chen & Shao (2013) Fig. 6 (Crack3, q0 = 1 mm through the width, α_c = 0, 20, 40, 60°): the
/// reduction grows with the inclination. Under Tian's assumption (crack bottom at h_root −
/// q sin α_c) an α_c = 0 crack removes no material, so case B equals A (to rounding, 1e-12
/// relative) and C, D, H fall strictly.
#[test]
fn stiffness_falls_with_inclination() {
    for gear in [CrackedGear::Sun, CrackedGear::Planet] {
        let v: Vec<_> = ["A", "B", "C", "D", "H"]
            .iter()
            .map(|c| min_mean(gear, "crack3", c))
            .collect();
        assert!((v[0].0 - v[1].0).abs() < 1e-12 * v[0].0, "{v:?}");
        assert!((v[0].1 - v[1].1).abs() < 1e-12 * v[0].1, "{v:?}");
        for w in v[1..].windows(2) {
            assert!(w[1].0 < w[0].0 && w[1].1 < w[0].1, "{gear:?} {v:?}");
        }
    }
}

/// Chen & Shao (2013) Sec. 2.3 / Eq. 6: a cracked sun tooth meets each planet once per sun
/// revolution relative to the carrier (Z_s mesh cycles), so over [0, Z_s) the sun–planet
/// stiffness of a planet is lowered on exactly one interval, the contact interval [t, t + ε) of
/// the cracked tooth (width ε within one sampling step of 1/400 cycle).
#[test]
fn sun_crack_dips_once_per_revolution() {
    let g = gb();
    let c = table_crack("crack2", "D");
    let tooth = 7;
    let healthy = mesh_table(&g, MeshKind::SunPlanet, None).unwrap();
    let cracked = mesh_table(&g, MeshKind::SunPlanet, Some((CrackedGear::Sun, tooth, &c))).unwrap();
    assert_eq!(cracked.period_cycles(), 30);
    let eps = MeshModel::new(&g, MeshKind::SunPlanet)
        .unwrap()
        .contact_ratio();
    let n = 30 * 400;
    let low: Vec<bool> = (0..n)
        .map(|i| {
            let h = 30.0 * (i as f64 + 0.5) / n as f64;
            cracked.eval(h) < healthy.eval(h) * (1.0 - 1e-6)
        })
        .collect();
    // Count rising edges (periodic).
    let edges = (0..n).filter(|&i| low[i] && !low[(i + n - 1) % n]).count();
    assert_eq!(edges, 1);
    let width = low.iter().filter(|&&b| b).count() as f64 / 400.0;
    assert!(
        (width - eps).abs() <= 1.0 / 400.0 + 1e-9,
        "width {width} vs ε {eps}"
    );
    let first = low.iter().position(|&b| b).unwrap() as f64 / 400.0;
    assert!(
        (first - tooth as f64).abs() <= 1.0 / 400.0,
        "starts at {first}"
    );
}

/// Calibration targets (brief; /tmp/fit_table3.py): k_sp = 3.936e8 N/m and k_rp = 7.283e8 N/m
/// reproduce the 14 Table 3 frequencies within 0.04 %. The bore radii of datasets/chen2013.toml
/// must put the healthy potential-energy means within 0.5 % of them (frequencies ∝ √k, so
/// within ~0.25 % in frequency).
#[test]
fn healthy_means_hit_calibration_targets() {
    let ft = fault_tables(&gb(), None).unwrap();
    let (ksp, krp) = ft.healthy_means();
    assert!((ksp - 3.936e8).abs() / 3.936e8 < 5e-3, "k_sp = {ksp}");
    assert!((krp - 7.283e8).abs() / 7.283e8 < 5e-3, "k_rp = {krp}");
    // The default rule (keys absent: 0.379 × root radius, rigid ring rim) lands there too.
    let mut g = gb();
    g.sun_bore_radius = None;
    g.planet_bore_radius = None;
    g.ring_rim_radius = None;
    let (ksp, krp) = fault_tables(&g, None).unwrap().healthy_means();
    assert!(
        (ksp - 3.936e8).abs() / 3.936e8 < 5e-3,
        "default k_sp = {ksp}"
    );
    assert!(
        (krp - 7.283e8).abs() / 7.283e8 < 5e-3,
        "default k_rp = {krp}"
    );
}
