//! Config loading and validation: the chen2013 preset, fault specs, and bad input that must be
//! refused with the file, the field and the allowed range.

use gearsynth::config::{ConfigFile, CrackSite};
use gearsynth::Error;

const CHEN: &str = include_str!("../datasets/chen2013.toml");

fn chen() -> ConfigFile {
    ConfigFile::parse(CHEN, "chen2013.toml").expect("preset parses")
}

#[test]
fn chen2013_preset_is_table2() {
    let cfg = chen();
    cfg.validate().unwrap();
    let gb = cfg.gearbox().unwrap();
    assert_eq!(gb.planets, 4);
    assert_eq!((gb.sun.teeth, gb.ring.teeth, gb.planet.teeth), (30, 70, 20));
    // Table 2 base radii 0.024 / 0.056 / 0.016 m are the 20° standard ones, printed to 1 mm.
    assert!((gb.base_radius(30) - 0.024).abs() < 5e-4);
    assert!((gb.base_radius(70) - 0.056).abs() < 5e-4);
    assert!((gb.base_radius(20) - 0.016).abs() < 5e-4);
    assert!((gb.mesh_pressure_angle.to_degrees() - 21.34).abs() < 1e-12);
    assert!((gb.planet_angles[1].to_degrees() - 90.0).abs() < 1e-12);
    let k = gb.kinematics(cfg.operating().unwrap().speed_rpm);
    assert!((k.f_m - 350.0).abs() < 1e-9);
    // Table 1: three groups of five cases.
    for g in ["crack1", "crack2", "crack3"] {
        let cases: Vec<_> = cfg.cracks[g].keys().cloned().collect();
        assert_eq!(cases, ["A", "B", "C", "D", "H"], "{g}");
    }
}

#[test]
fn fault_specs_resolve() {
    let cfg = chen();
    assert!(cfg.fault("healthy").unwrap().is_none());
    let f = cfg.fault("sun:crack2.Ds").unwrap().unwrap();
    assert_eq!(f.site, CrackSite::Sun { tooth: 0 });
    assert!((f.crack.q0 - 1.5e-3).abs() < 1e-15 && (f.crack.q2 - 1.0e-3).abs() < 1e-15);
    assert!((f.crack.angle.to_degrees() - 60.0).abs() < 1e-12);
    let f = cfg.fault("planet1:crack2.Dp").unwrap().unwrap();
    assert_eq!(f.site, CrackSite::Planet { planet: 0, tooth: 0 });
    let f = cfg.fault("planet3#7:0.5,0.5,0,45").unwrap().unwrap();
    assert_eq!(f.site, CrackSite::Planet { planet: 2, tooth: 7 });
    assert!((f.crack.wc_ratio - 0.5).abs() < 1e-15);
    let f = cfg.fault("sun:crack1.B").unwrap().unwrap();
    assert_eq!(f.name.as_deref(), Some("crack1.Bs"));
}

#[test]
fn crack_depth_profile_eqs_18_19() {
    let cfg = chen();
    let w = 0.025;
    // Crack2 B: Wc = W/2, q2 = 0: zero on [0, W/2], q0 √((x − W/2)/(W/2)) beyond (Eq. 18).
    let b = cfg.fault("sun:crack2.Bs").unwrap().unwrap().crack;
    assert_eq!(b.depth_at(0.2 * w, w), 0.0);
    assert!((b.depth_at(0.75 * w, w) - 0.5e-3 * 0.5f64.sqrt()).abs() < 1e-15);
    assert!((b.depth_at(w, w) - 0.5e-3).abs() < 1e-15);
    // Crack2 D: Wc = W: √((q0² − q2²) x/W + q2²) (Eq. 19): q2 at 0, q0 at W.
    let d = cfg.fault("sun:crack2.Ds").unwrap().unwrap().crack;
    assert!((d.depth_at(0.0, w) - 1.0e-3).abs() < 1e-15);
    assert!((d.depth_at(w, w) - 1.5e-3).abs() < 1e-15);
    let mid = ((1.5e-3f64.powi(2) - 1.0e-3f64.powi(2)) * 0.5 + 1.0e-3f64.powi(2)).sqrt();
    assert!((d.depth_at(0.5 * w, w) - mid).abs() < 1e-15);
    // Case A is null.
    assert!(cfg.fault("sun:crack2.As").unwrap().unwrap().crack.is_null());
}

fn input_err(r: Result<impl std::fmt::Debug, Error>) -> String {
    match r {
        Err(e @ Error::Input(_)) => e.to_string(),
        other => panic!("expected an input error, got {other:?}"),
    }
}

#[test]
fn bad_fault_specs_name_the_problem() {
    let cfg = chen();
    let m = input_err(cfg.fault("planet5:crack2.Dp"));
    assert!(m.contains("--fault") && m.contains("[1, 4]"), "{m}");
    let m = input_err(cfg.fault("sun:crack2.Dp"));
    assert!(m.contains("planet case"), "{m}");
    let m = input_err(cfg.fault("sun:crack9.D"));
    assert!(m.contains("crack9") && m.contains("crack1"), "{m}");
    let m = input_err(cfg.fault("sun:1,1.5,0,60"));
    assert!(m.contains("wc_ratio") && m.contains("[0, 1]"), "{m}");
    let m = input_err(cfg.fault("sun:1,0.5,0.5,60"));
    assert!(m.contains("q2_mm"), "{m}");
    let m = input_err(cfg.fault("sun:-1,1,0,60"));
    assert!(m.contains("q0_mm"), "{m}");
    let m = input_err(cfg.fault("sun#30:crack2.Ds"));
    assert!(m.contains("[0, 29]"), "{m}");
    let m = input_err(cfg.fault("ring:crack2.D"));
    assert!(m.contains("sun or planetK"), "{m}");
}

fn with(replace: &str, by: &str) -> String {
    assert!(CHEN.contains(replace), "{replace}");
    CHEN.replacen(replace, by, 1)
}

#[test]
fn bad_configs_name_file_field_and_range() {
    // Unknown key.
    let m = input_err(ConfigFile::parse(
        &with("planets = 4", "planets = 4\nplanet_count = 4"),
        "x.toml",
    ));
    assert!(m.starts_with("x.toml") && m.contains("planet_count"), "{m}");
    // Impossible planet count for equal spacing: (30 + 70)/3 is not an integer.
    let cfg = ConfigFile::parse(&with("planets = 4", "planets = 3"), "x.toml").unwrap();
    let m = input_err(cfg.validate());
    assert!(m.contains("gearbox.planets") && m.contains("1, 2, 4, 5"), "{m}");
    // Ring teeth inconsistent with sun + 2 planet.
    let cfg = ConfigFile::parse(&with("teeth = 70", "teeth = 72"), "x.toml").unwrap();
    let m = input_err(cfg.validate());
    assert!(m.contains("gearbox.ring.teeth") && m.contains("70"), "{m}");
    // Out-of-range values.
    let cfg = ConfigFile::parse(&with("poisson_ratio = 0.3", "poisson_ratio = 0.7"), "x.toml")
        .unwrap();
    let m = input_err(cfg.validate());
    assert!(m.contains("gearbox.poisson_ratio") && m.contains("[0, 0.49]"), "{m}");
    let cfg = ConfigFile::parse(&with("speed_rpm = 1000.0", "speed_rpm = -5"), "x.toml").unwrap();
    let m = input_err(cfg.validate());
    assert!(m.contains("operating.speed_rpm"), "{m}");
    let cfg = ConfigFile::parse(
        &with("B = { q0_mm = 0.5, wc_ratio = 0.5", "B = { q0_mm = 0.5, wc_ratio = 1.5"),
        "x.toml",
    )
    .unwrap();
    let m = input_err(cfg.validate());
    assert!(m.contains("cracks.crack2.B.wc_ratio"), "{m}");
    // Missing file.
    let m = input_err(ConfigFile::load(std::path::Path::new("/nonexistent/x.toml")));
    assert!(m.contains("cannot read"), "{m}");
}

#[test]
fn override_and_planet_angles() {
    let cfg = ConfigFile::parse(
        &with(
            "planets = 4",
            "planets = 4\nplanet_angles_deg = [0.0, 85.0, 180.0, 275.0]\nmesh_stiffness_n_per_m = { sun_planet = 5e8, ring_planet = 6e8 }",
        ),
        "x.toml",
    )
    .unwrap();
    let gb = cfg.gearbox().unwrap();
    assert!(!gb.equally_spaced);
    assert_eq!(gb.mesh_stiffness_override.unwrap().ring_planet, 6e8);
    let cfg = ConfigFile::parse(
        &with("planets = 4", "planets = 4\nplanet_angles_deg = [0.0, 90.0, 80.0, 270.0]"),
        "x.toml",
    )
    .unwrap();
    let m = input_err(cfg.validate());
    assert!(m.contains("strictly increasing"), "{m}");
}
