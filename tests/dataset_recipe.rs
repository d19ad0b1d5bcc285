//! Recipe validation (one-line errors naming file, field and range) and run sampling.

mod dataset_support;

use dataset_support::*;
use gearsynth::config::{CrackSite, SpeedProfileKind};
use gearsynth::dataset::Recipe;

fn err(text: &str) -> String {
    let e = Recipe::parse(text, "bad.toml").unwrap_err();
    assert!(e.is_input(), "not an input error: {e}");
    let s = e.to_string();
    assert!(!s.contains('\n'), "multi-line error: {s}");
    assert!(s.starts_with("bad.toml: "), "file not named: {s}");
    s
}

#[test]
fn unknown_keys_are_refused_everywhere_but_sensors() {
    for (from, to, key) in [
        ("[units]\n", "[units]\ncolour = 1\n", "colour"),
        ("[faults]\n", "[faults]\nhealthy = 0.1\n", "healthy"),
        ("[signal]\n", "[signal]\nfs = 1\n", "fs"),
        ("[dataset]\n", "[dataset]\nsize = 1\n", "size"),
        ("[splits]\n", "[splits]\nkfold = 5\n", "kfold"),
        ("[operating]\n", "[operating]\nrpm = 5\n", "rpm"),
        (
            "planets = 4\n",
            "planets = 4\nsatellites = 4\n",
            "satellites",
        ),
    ] {
        let e = err(&recipe_with(from, to));
        assert!(e.contains(key), "{e}");
    }
    let e = err(&recipe_with("[splits]\n", "[nonsense]\nx = 1\n[splits]\n"));
    assert!(e.contains("nonsense"), "{e}");
    // Keys inside distributions too.
    let e = err(&recipe_with(
        "q0_mm = { type = \"uniform\", min = 0.1, max = 1.5 }",
        "q0_mm = { type = \"uniform\", min = 0.1, max = 1.5, sd = 1 }",
    ));
    assert!(e.contains("sd"), "{e}");
    // [sensors] is opaque here: anything goes, the sensor stage validates it.
    let r = recipe();
    assert_eq!(
        r.file.sensors.get("anything").and_then(|v| v.as_str()),
        Some("passed through")
    );
    assert_eq!(r.sample_run(0).unwrap().sensors, r.file.sensors);
}

#[test]
fn out_of_range_distributions_name_field_and_range() {
    let cases = [
        (
            "wc_ratio = { type = \"choice\", values = [0.5, 1.0] }",
            "wc_ratio = { type = \"uniform\", min = 0.5, max = 1.2 }",
            "faults.wc_ratio",
            "[0, 1]",
        ),
        (
            "wc_ratio = { type = \"choice\", values = [0.5, 1.0] }",
            "wc_ratio = { type = \"uniform\", min = 0.0, max = 1.0 }",
            "faults.wc_ratio",
            "(0, 1]",
        ),
        (
            "q0_mm = { type = \"uniform\", min = 0.1, max = 1.5 }",
            "q0_mm = { type = \"uniform\", min = 0.0, max = 1.5 }",
            "faults.q0_mm",
            "> 0",
        ),
        (
            "angle_deg = { type = \"normal\", mean = 50.0, sd = 10.0, min = 20.0, max = 70.0 }",
            "angle_deg = 95",
            "faults.angle_deg",
            "[0, 89]",
        ),
        (
            "speed_rpm = { type = \"uniform\", min = 600.0, max = 1800.0 }",
            "speed_rpm = { type = \"uniform\", min = 600.0, max = 40000.0 }",
            "operating.speed_rpm",
            "30000",
        ),
        (
            "torque_nm = { type = \"log_uniform\", min = 100.0, max = 400.0 }",
            "torque_nm = { type = \"log_uniform\", min = 0.0, max = 400.0 }",
            "operating.torque_nm",
            "min > 0",
        ),
        (
            "speed_fluctuation_rpm = { type = \"uniform\", min = 5.0, max = 20.0 }",
            "speed_fluctuation_rpm = { type = \"uniform\", min = 5.0, max = 400.0 }",
            "operating.speed_fluctuation_rpm",
            "half",
        ),
        (
            "speed_fluctuation_rpm = { type = \"uniform\", min = 5.0, max = 20.0 }",
            "speed_fluctuation_rpm = 0",
            "operating.speed_fluctuation_rpm",
            "sinusoidal",
        ),
        (
            "ramp_delta_rpm = { type = \"uniform\", min = -100.0, max = 100.0 }",
            "ramp_delta_rpm = { type = \"uniform\", min = -1000.0, max = 100.0 }",
            "operating.ramp_delta_rpm",
            "end speed",
        ),
        (
            "healthy_fraction = 0.3",
            "healthy_fraction = 1.5",
            "faults.healthy_fraction",
            "[0, 1]",
        ),
        (
            "window_length = 256",
            "window_length = 8",
            "signal.window_length",
            "[64, 10000000]",
        ),
        (
            "windows_per_run = 3",
            "windows_per_run = 0",
            "signal.windows_per_run",
            "[1, 100000]",
        ),
        (
            "sampling_rate_hz = 20000.0",
            "sampling_rate_hz = 10.0",
            "signal.sampling_rate_hz",
            "[100, 1000000]",
        ),
        ("runs = 24", "runs = 0", "dataset.runs", "[1, 1000000000]"),
        ("count = 3", "count = 0", "units.count", "[1, 100000]"),
        (
            "transmission_error_rel_sd = 0.1",
            "transmission_error_rel_sd = 0.8",
            "units.transmission_error_rel_sd",
            "0.9",
        ),
        ("test = 0.2", "test = 0.3", "splits.test", "must be 1"),
    ];
    for (from, to, field, range) in cases {
        let e = err(&recipe_with(from, to));
        assert!(e.contains(field) && e.contains(range), "{to}: {e}");
    }
}

#[test]
fn ring_faults_planet_weights_and_planet_counts() {
    let e = err(&recipe_with(
        "location_weights = { sun = 1.0, planet = 1.0 }",
        "location_weights = { sun = 1.0, planet = 1.0, ring = 0.5 }",
    ));
    assert!(
        e.contains("faults.location_weights.ring") && e.contains("not modelled"),
        "{e}"
    );
    let e = err(&recipe_with(
        "location_weights = { sun = 1.0, planet = 1.0 }",
        "location_weights = { sun = 1.0, planet = 1.0 }\nplanet_weights = [1.0, 1.0, 1.0]",
    ));
    assert!(
        e.contains("faults.planet_weights") && e.contains("gearbox.planets = 4"),
        "{e}"
    );
    // 7 planets cannot be equally spaced with Z_s + Z_r = 100.
    let e = err(&recipe_with("planets = 4\n", "planets = 7\n"));
    assert!(
        e.contains("gearbox.planets") && e.contains("allowed planet counts"),
        "{e}"
    );
    let e = err(&recipe_with("planets = 4\n", "planets = 40\n"));
    assert!(
        e.contains("gearbox.planets") && e.contains("[1, 12]"),
        "{e}"
    );
    let e = err(&recipe_with("[splits]\n", "[splits]\ntest_units = [3]\n"));
    assert!(
        e.contains("splits.test_units") && e.contains("[0, 2]"),
        "{e}"
    );
    let e = err(&recipe_with("runs = 24", "runs = 24\nsamples = 72"));
    assert!(e.contains("dataset.samples"), "{e}");
    let e = err(&recipe_with("runs = 24", "samples = 70"));
    assert!(e.contains("multiple of signal.windows_per_run = 3"), "{e}");
    let r = Recipe::parse(&recipe_with("runs = 24", "samples = 72"), "x.toml").unwrap();
    assert_eq!(r.runs, 24);
    // Unit spread that pushes the damping ratio out of its range names the unit.
    let e = err(
        &recipe_with("damping_ratio_rel_sd = 0.1", "damping_ratio_rel_sd = 0.4\n")
            .replace("carrier = {", "damping_ratio = 0.45\ncarrier = {"),
    );
    assert!(
        e.contains("gearbox.damping_ratio") && e.contains("unit"),
        "{e}"
    );
}

#[test]
fn minimal_recipe_uses_documented_defaults() {
    let gearbox = RECIPE.split("[units]").next().unwrap().to_string();
    let r = Recipe::parse(&format!("{gearbox}\n[dataset]\nruns = 5\n"), "min.toml").unwrap();
    assert_eq!(r.file.faults.healthy_fraction, 0.25);
    assert_eq!(r.file.signal.window_length, 20_000);
    assert_eq!(r.file.signal.sampling_rate_hz, 20_000.0);
    assert_eq!(r.file.dataset.seed, 0);
    assert_eq!(r.units.len(), 1);
    assert_eq!(r.file.splits.strategies.len(), 4);
    assert!((r.simulation.duration_s - 1.0).abs() < 1e-12);
    let e = err(&format!("{gearbox}\n[dataset]\nseed = 1\n"));
    assert!(e.contains("dataset.runs") && e.contains("required"), "{e}");
    let e = Recipe::parse(&gearbox, "nogearbox.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("dataset"), "{e}");
}

#[test]
fn sampling_is_deterministic_recorded_and_follows_the_recipe() {
    let r = recipe();
    let text = recipe_with("runs = 24", "runs = 2000");
    let big = Recipe::parse(&text, "big.toml").unwrap();
    // Same run → same case, whatever else was sampled and whatever the run count.
    let a = r.sample_run(7).unwrap();
    let b = big.sample_run(7).unwrap();
    assert_eq!(a.noise_seed, b.noise_seed);
    assert_eq!(a.crack_mm_deg, b.crack_mm_deg);
    assert_eq!(a.operating, b.operating);
    assert_eq!(a.fault, b.fault);
    let mut healthy = 0;
    let (mut sun, mut planet) = (0, 0);
    let mut profiles = [0; 3];
    let mut seeds = std::collections::HashSet::new();
    for run in 0..2000 {
        let c = big.sample_run(run).unwrap();
        assert!(seeds.insert(c.noise_seed));
        assert_eq!(c.unit_id, (run % 3) as usize);
        let s = c.operating.speed_rpm;
        assert!((600.0..=1800.0).contains(&s));
        assert!((100.0..=400.0).contains(&c.operating.torque_nm));
        profiles[match c.operating.speed_profile {
            SpeedProfileKind::Constant => 0,
            SpeedProfileKind::Ramp => 1,
            SpeedProfileKind::Sinusoidal => 2,
        }] += 1;
        if c.operating.speed_profile == SpeedProfileKind::Ramp {
            assert!((c.operating.speed_end_rpm - s).abs() <= 100.0);
        }
        match &c.fault {
            None => {
                healthy += 1;
                assert_eq!(c.crack_mm_deg, [0.0; 4]);
                assert_eq!(
                    (c.fault_component(), c.planet_index(), c.tooth_index()),
                    (0, -1, -1)
                );
            }
            Some(f) => {
                let [q0, wc, q2, ang] = c.crack_mm_deg;
                assert!((0.1..=1.5).contains(&q0));
                assert!(wc == 0.5 || wc == 1.0);
                if wc < 1.0 {
                    assert_eq!(q2, 0.0);
                } else {
                    assert!(q2 <= q0);
                }
                assert!((20.0..=70.0).contains(&ang));
                assert!((f.crack.q0 - q0 * 1e-3).abs() < 1e-15);
                match f.site {
                    CrackSite::Sun { tooth } => {
                        sun += 1;
                        assert!(tooth < 30);
                        assert_eq!(c.fault_component(), 1);
                    }
                    CrackSite::Planet { planet: p, tooth } => {
                        planet += 1;
                        assert!(p < 4 && tooth < 20);
                        assert_eq!(c.planet_index(), p as i32);
                    }
                }
            }
        }
    }
    // Binomial(2000, 0.3): sd ≈ 20.5; 5 sd band.
    assert!((healthy as f64 - 600.0).abs() < 103.0, "healthy {healthy}");
    assert!(
        (sun as f64 - planet as f64).abs() < 200.0,
        "sun {sun} planet {planet}"
    );
    // Weights 2:1:1.
    assert!((profiles[0] as f64 - 1000.0).abs() < 120.0, "{profiles:?}");
    // Unit spread: units differ, factors stay within ±2 sd.
    assert_eq!(r.units.len(), 3);
    assert_ne!(r.units[0], r.units[1]);
    for u in &r.units {
        assert!((u.transmission_error - 1.0).abs() <= 0.2 + 1e-12);
        assert!((u.damping_ratio - 1.0).abs() <= 0.2 + 1e-12);
        for b in u.bearing {
            assert!((b - 1.0).abs() <= 0.1 + 1e-12);
        }
    }
    let c = r.sample_run(4).unwrap();
    let u = r.units[c.unit_id];
    assert!((c.gearbox_section.transmission_error_um - 10.0 * u.transmission_error).abs() < 1e-12);
    assert!((c.gearbox.damping_ratio - 0.05 * u.damping_ratio).abs() < 1e-15);
    // Another seed gives other runs.
    let other = Recipe::parse(&recipe_with("seed = 42", "seed = 1"), "o.toml").unwrap();
    assert_ne!(other.sample_run(7).unwrap().noise_seed, a.noise_seed);
    // The simulated duration covers every window.
    assert!((c.simulation.duration_s - 3.0 * 256.0 / 20000.0).abs() < 1e-12);
}

/// Every recipe shipped under `datasets/` parses and validates with this version (the README
/// and the dataset cards tell users to generate them).
#[test]
fn every_shipped_recipe_parses() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets");
    let mut seen = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        if !text.contains("[dataset]") {
            continue; // a simulation config, not a recipe
        }
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        gearsynth::dataset::Recipe::parse(&text, &name).unwrap_or_else(|e| panic!("{e}"));
        seen += 1;
    }
    assert!(seen >= 4, "found only {seen} recipes in {dir}");
}

/// Severity by design (`faults.severity_classes`): every faulted run lands in a class of
/// positive weight, the classes are shared by the weights (binomial bounds), the location and
/// tooth of each run are those of the plain recipe, and an unreachable class is refused naming
/// the field.
#[test]
fn severity_classes_put_faulted_runs_in_the_asked_classes() {
    use gearsynth::dataset::schema::{LabelSchema, SeverityClass};
    use gearsynth::stiffness::fault_tables;
    // Planet cracks: with q0 ≤ 1.5 mm a planet crack spans all three classes (a sun crack stays
    // below the severe bin, 0.118 at most, which the refusal below checks).
    let base = recipe_with("runs = 24", "runs = 90").replacen(
        "location_weights = { sun = 1.0, planet = 1.0 }",
        "location_weights = { sun = 0.0, planet = 1.0 }",
        1,
    );
    let plain = Recipe::parse(&base, "plain.toml").unwrap();
    let text = base.replacen(
        "[faults]",
        "[faults]\nseverity_classes = { incipient = 1.0, moderate = 1.0, severe = 2.0 }",
        1,
    );
    let r = Recipe::parse(&text, "designed.toml").unwrap();
    let bins = LabelSchema::builtin().severity_classes;
    let mut counts = [0usize; 4];
    for run in 0..90 {
        let c = r.sample_run(run).unwrap();
        let p = plain.sample_run(run).unwrap();
        // The run's other draws are those of the plain recipe.
        assert_eq!(c.noise_seed, p.noise_seed);
        assert_eq!(c.operating, p.operating);
        assert_eq!(c.fault.is_some(), p.fault.is_some());
        let Some(f) = &c.fault else { continue };
        assert_eq!(
            f.site,
            p.fault.as_ref().unwrap().site,
            "run {run}: location kept"
        );
        let healthy = fault_tables(&c.gearbox, None).unwrap();
        let tables = fault_tables(&c.gearbox, Some(f)).unwrap();
        let s = gearsynth::pipeline::severity(&healthy, &tables, Some(f));
        let class = bins.classify(true, s);
        counts[class as usize] += 1;
        // The recorded parameters are the crack's.
        let [q0, wc, _, angle] = c.crack_mm_deg;
        assert!(
            (f.crack.q0 - q0 * 1e-3).abs() < 1e-12 && f.crack.wc_ratio == wc,
            "run {run}"
        );
        assert!(
            (f.crack.angle.to_degrees() - angle).abs() < 1e-9,
            "run {run}"
        );
    }
    let faulted: usize = counts[1..].iter().sum();
    assert!(faulted > 40, "{counts:?}");
    // Shares 1/4, 1/4, 1/2 of the faulted runs: each count within 4 binomial sd.
    for (class, share) in [(1, 0.25), (2, 0.25), (3, 0.5)] {
        let n = faulted as f64;
        let (mean, sd) = (n * share, (n * share * (1.0 - share)).sqrt());
        let k = counts[class] as f64;
        assert!(
            (k - mean).abs() <= 4.0 * sd,
            "class {class}: {k} of {n} ({counts:?})"
        );
    }
    assert_eq!(counts[SeverityClass::Healthy as usize], 0);
    // A class the crack distributions cannot reach (severe for a sun crack here) is refused
    // when its run is drawn (`generate` draws every run before simulating any), with the
    // severities it reached.
    let sun = Recipe::parse(
        &text.replacen(
            "location_weights = { sun = 0.0, planet = 1.0 }",
            "location_weights = { sun = 1.0, planet = 0.0 }",
            1,
        ),
        "sun.toml",
    )
    .unwrap();
    let e = (0..90)
        .find_map(|run| sun.sample_run(run).err())
        .expect("an unreachable class must be refused")
        .to_string();
    assert!(
        e.contains("faults.severity_classes")
            && e.contains("sampled in run")
            && e.contains("severities drawn"),
        "{e}"
    );
    let e = err(&text.replacen(
        "severity_classes = { incipient = 1.0, moderate = 1.0, severe = 2.0 }",
        "severity_classes = { incipient = 0.0 }",
        1,
    ));
    assert!(e.contains("faults.severity_classes"), "{e}");
    let e = err(&text.replacen(
        "severity_classes = { incipient = 1.0, moderate = 1.0, severe = 2.0 }",
        "severity_classes = { incipient = 1.0, mild = 1.0 }",
        1,
    ));
    assert!(e.contains("mild"), "{e}");
}

/// `faults.balance = "exact"`: the class counts (healthy, location × severity class) are the
/// largest-remainder apportionment of the runs, every unit holds its share of every class to
/// within one run, each class covers the speed range stratified (every quarter of the range
/// within two runs of its share), the severity of each faulted run is its planned class, and
/// the stratified, held-out-unit and held-out-speed test parts inherit the balance.
#[test]
fn exact_balance_fixes_class_counts_per_unit_speed_bin_and_split() {
    use gearsynth::dataset::schema::LabelSchema;
    use gearsynth::dataset::splits::{build_splits, RunInfo};
    use gearsynth::stiffness::fault_tables;
    let text = recipe_with("runs = 24", "runs = 120")
        .replacen(
            "location_weights = { sun = 1.0, planet = 1.0 }",
            "location_weights = { sun = 0.0, planet = 1.0 }\nbalance = \"exact\"\n\
             severity_classes = { incipient = 1.0, moderate = 1.0, severe = 2.0 }",
            1,
        )
        .replacen(
            "test = 0.2",
            "test = 0.2\nstrategies = [\"stratified\", \"held_out_unit\", \"held_out_speed\"]",
            1,
        );
    let r = Recipe::parse(&text, "exact.toml").unwrap();
    let bins = LabelSchema::builtin().severity_classes;
    // healthy 0.3, planet incipient/moderate/severe 0.175/0.175/0.35 of 120 runs.
    let want = [36usize, 21, 21, 42];
    let mut count = [0usize; 4];
    let mut per_unit = [[0usize; 4]; 3];
    let mut per_quarter = [[0usize; 4]; 4];
    let mut infos = Vec::new();
    for run in 0..120u64 {
        let c = r.sample_run(run).unwrap();
        let class = match &c.fault {
            None => 0,
            Some(f) => {
                assert!(matches!(f.site, CrackSite::Planet { .. }), "run {run}");
                let h = fault_tables(&c.gearbox, None).unwrap();
                let t = fault_tables(&c.gearbox, Some(f)).unwrap();
                bins.classify(true, gearsynth::pipeline::severity(&h, &t, Some(f))) as usize
            }
        };
        count[class] += 1;
        per_unit[c.unit_id][class] += 1;
        let s = c.operating_section.speed_rpm;
        assert!((600.0..=1800.0).contains(&s));
        per_quarter[(((s - 600.0) / 300.0) as usize).min(3)][class] += 1;
        infos.push(RunInfo {
            run_id: run,
            first_sample: run,
            n_windows: 1,
            fault_component: c.fault_component(),
            severity_class: class as i32,
            speed_rpm: s,
            unit_id: c.unit_id as i32,
        });
    }
    assert_eq!(count, want);
    for u in 0..3 {
        for k in 0..4 {
            let d = per_unit[u][k] as f64 - want[k] as f64 / 3.0;
            assert!(d.abs() < 1.0, "unit {u} class {k}: {per_unit:?}");
        }
    }
    for q in 0..4 {
        for k in 0..4 {
            let d = per_quarter[q][k] as f64 - want[k] as f64 / 4.0;
            assert!(
                d.abs() <= 2.0,
                "speed quarter {q} class {k}: {per_quarter:?}"
            );
        }
    }
    let splits = build_splits(&r, &infos).unwrap();
    for s in &splits {
        let mut test = [0usize; 4];
        for &i in &s.test {
            test[infos[i as usize].severity_class as usize] += 1;
        }
        let share = match s.strategy.as_str() {
            "stratified" => 0.2,
            "held_out_unit" => 1.0 / 3.0,
            _ => 0.25,
        };
        for k in 0..4 {
            let d = test[k] as f64 - want[k] as f64 * share;
            assert!(
                d.abs() <= 2.0,
                "{} test part class {k}: {test:?}",
                s.strategy
            );
        }
    }
    // The same plan from any parse.
    let again = Recipe::parse(&text, "exact.toml").unwrap();
    assert_eq!(
        again.sample_run(77).unwrap().fault,
        r.sample_run(77).unwrap().fault
    );
    // Independent balance (the default) draws exactly as before the field existed.
    let plain = Recipe::parse(&recipe_with("runs = 24", "runs = 120"), "p.toml").unwrap();
    let indep = Recipe::parse(
        &recipe_with("runs = 24", "runs = 120").replacen(
            "[faults]",
            "[faults]\nbalance = \"independent\"",
            1,
        ),
        "i.toml",
    )
    .unwrap();
    for run in [0, 5, 119] {
        let (a, b) = (
            plain.sample_run(run).unwrap(),
            indep.sample_run(run).unwrap(),
        );
        assert_eq!((a.fault, a.operating), (b.fault, b.operating));
    }
    let e = err(&recipe_with("[faults]", "[faults]\nbalance = \"perfect\""));
    assert!(e.contains("perfect") || e.contains("balance"), "{e}");
}

/// With severity by design a crack draw that would go through its tooth is a rejected draw,
/// not a refusal: deep planet cracks at steep angles (about 40 % of the draws go through the
/// 1.49 mm root half-thickness) all land severe and inside their tooth, and the same
/// distributions without the table are refused naming the draw.
#[test]
fn severity_classes_redraw_cracks_that_go_through_the_tooth() {
    use gearsynth::dataset::schema::{LabelSchema, SeverityClass};
    use gearsynth::stiffness::fault_tables;
    let base = recipe_with("runs = 24", "runs = 30")
        .replacen(
            "q0_mm = { type = \"uniform\", min = 0.1, max = 1.5 }",
            "q0_mm = { type = \"uniform\", min = 1.6, max = 1.95 }",
            1,
        )
        .replacen(
            "location_weights = { sun = 1.0, planet = 1.0 }",
            "location_weights = { sun = 0.0, planet = 1.0 }",
            1,
        )
        .replacen(
            "angle_deg = { type = \"normal\", mean = 50.0, sd = 10.0, min = 20.0, max = 70.0 }",
            "angle_deg = { type = \"uniform\", min = 35.0, max = 70.0 }",
            1,
        )
        .replacen(
            "q2_mm = { type = \"uniform\", min = 0.0, max = 1.0 }",
            "q2_mm = 3.0",
            1,
        )
        .replacen(
            "wc_ratio = { type = \"choice\", values = [0.5, 1.0] }",
            "wc_ratio = 1.0",
            1,
        );
    let plain = Recipe::parse(&base, "plain.toml").unwrap();
    let e = (0..30)
        .find_map(|run| plain.sample_run(run).err())
        .expect("some draw goes through the tooth")
        .to_string();
    assert!(e.contains("goes through the tooth"), "{e}");
    let text = base.replacen(
        "[faults]",
        "[faults]\nseverity_classes = { severe = 1.0 }",
        1,
    );
    let r = Recipe::parse(&text, "severe.toml").unwrap();
    let bins = LabelSchema::builtin().severity_classes;
    let mut faulted = 0;
    for run in 0..30 {
        let c = r
            .sample_run(run)
            .unwrap_or_else(|e| panic!("run {run}: {e}"));
        let Some(f) = &c.fault else { continue };
        faulted += 1;
        let [q0, _, _, angle] = c.crack_mm_deg;
        // Root half-thickness of this gearbox: 1.61 mm (sun), 1.49 mm (planet).
        let half = match f.site {
            CrackSite::Sun { .. } => 1.61,
            CrackSite::Planet { .. } => 1.49,
        };
        assert!(
            q0 * angle.to_radians().sin() < half,
            "run {run}: {q0} mm at {angle}°"
        );
        let h = fault_tables(&c.gearbox, None).unwrap();
        let t = fault_tables(&c.gearbox, Some(f)).unwrap();
        let s = gearsynth::pipeline::severity(&h, &t, Some(f));
        assert_eq!(
            bins.classify(true, s),
            SeverityClass::Severe,
            "run {run}: {s}"
        );
    }
    assert!(faulted >= 10, "{faulted}");
}

/// Runs past `dataset.runs` of an exact-balance recipe (a stream's later epochs) come in blocks
/// of `dataset.runs`, each balanced exactly like the file: the same class counts, every unit
/// within one run of its share (also when the block does not start at unit 0: 40 runs over 3
/// units, so that a block starts at unit 1), and a shuffle of its own.
#[test]
fn exact_balance_extends_in_balanced_blocks_past_dataset_runs() {
    use gearsynth::dataset::schema::LabelSchema;
    use gearsynth::stiffness::fault_tables;
    let text = recipe_with("runs = 24", "runs = 40").replacen(
        "location_weights = { sun = 1.0, planet = 1.0 }",
        "location_weights = { sun = 0.0, planet = 1.0 }\nbalance = \"exact\"\n\
         severity_classes = { incipient = 1.0, moderate = 1.0, severe = 2.0 }",
        1,
    );
    let r = Recipe::parse(&text, "exact.toml").unwrap();
    assert_eq!(r.units.len(), 3);
    let bins = LabelSchema::builtin().severity_classes;
    // healthy 0.3, planet incipient/moderate/severe 0.175/0.175/0.35 of 40 runs.
    let want = [12usize, 7, 7, 14];
    let mut blocks = Vec::new();
    for b in 0..3u64 {
        let mut count = [0usize; 4];
        let mut per_unit = [[0usize; 4]; 3];
        let mut classes = Vec::new();
        for run in b * 40..(b + 1) * 40 {
            let c = r.sample_run(run).unwrap();
            assert_eq!(c.unit_id, (run % 3) as usize);
            let class = match &c.fault {
                None => 0,
                Some(f) => {
                    let h = fault_tables(&c.gearbox, None).unwrap();
                    let t = fault_tables(&c.gearbox, Some(f)).unwrap();
                    bins.classify(true, gearsynth::pipeline::severity(&h, &t, Some(f))) as usize
                }
            };
            count[class] += 1;
            per_unit[c.unit_id][class] += 1;
            classes.push(class);
        }
        assert_eq!(count, want, "block {b}");
        for (u, row) in per_unit.iter().enumerate() {
            // Unit u holds ⌊n/3⌋ or ⌈n/3⌉ of each class (its 13 or 14 runs of the block).
            for k in 0..4 {
                let d = row[k] as f64 - want[k] as f64 / 3.0;
                assert!(d.abs() < 1.0, "block {b} unit {u} class {k}: {per_unit:?}");
            }
        }
        blocks.push(classes);
    }
    assert_ne!(blocks[0], blocks[1]);
    assert_ne!(blocks[1], blocks[2]);
}

/// `[baseline]`: the twin's speed and torque spread moves only the twin (every label and the
/// run's own condition as without it), stays within ±3σ, differs from run to run, is exactly
/// the run's condition without the table, and out-of-range values are refused naming the field.
#[test]
fn baseline_spread_moves_only_the_twin() {
    let plain = Recipe::parse(RECIPE, "plain.toml").unwrap();
    let text = format!("{RECIPE}\n[baseline]\nspeed_rel_sd = 0.01\ntorque_rel_sd = 0.05\n");
    let spread = Recipe::parse(&text, "spread.toml").unwrap();
    let mut speed_ratios = Vec::new();
    for run in 0..40 {
        let a = plain.sample_run(run).unwrap();
        let b = spread.sample_run(run).unwrap();
        assert_eq!(a.baseline_operating, a.operating);
        assert_eq!(a.baseline_ratios, (1.0, 1.0));
        assert_eq!(
            a.operating, b.operating,
            "run {run}: the run's own condition moved"
        );
        assert_eq!(a.fault, b.fault);
        assert_eq!(a.noise_seed, b.noise_seed);
        let (rs, rt) = b.baseline_ratios;
        assert!((rs - 1.0).abs() <= 0.03 + 1e-12 && (rt - 1.0).abs() <= 0.15 + 1e-12);
        assert!(
            (b.baseline_operating.speed_rpm / b.operating.speed_rpm - rs).abs() < 1e-12
                && (b.baseline_operating.torque_nm / b.operating.torque_nm - rt).abs() < 1e-12
        );
        speed_ratios.push(rs);
    }
    let mean = speed_ratios.iter().sum::<f64>() / 40.0;
    let sd = (speed_ratios.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / 39.0).sqrt();
    // 40 draws of σ = 0.01: the sample sd is within ±35 % of it with probability > 0.99.
    assert!((0.0065..0.0135).contains(&sd), "speed ratio sd {sd}");
    for (body, field) in [
        ("speed_rel_sd = 0.06", "baseline.speed_rel_sd"),
        ("torque_rel_sd = -0.01", "baseline.torque_rel_sd"),
    ] {
        let e = err(&format!("{RECIPE}\n[baseline]\n{body}\n"));
        assert!(e.contains(field) && e.contains("must be in"), "{e}");
    }
    let e = err(&format!("{RECIPE}\n[baseline]\ndrift = 1\n"));
    assert!(e.contains("unknown field `drift`"), "{e}");
}

/// A weight table weighs only what it names: a location or speed profile it leaves out gets
/// no runs (as `faults.severity_classes` already did), run for run the same recipe as the one
/// that writes the zero out. Up to gearsynth 0.11.0 a left-out `sun`, `planet` or `constant`
/// counted 1, so `{ planet = 1.0 }` also drew sun cracks and `{ ramp = 1.0 }` also constant
/// speeds.
#[test]
fn a_weight_table_leaves_out_what_it_does_not_name() {
    let base = recipe_with("runs = 24", "runs = 60");
    let named = |from: &str, to: &str| {
        let t = base.replacen(from, to, 1);
        assert_ne!(t, base, "{from} not in the test recipe");
        t
    };
    let lw = "location_weights = { sun = 1.0, planet = 1.0 }";
    let pw = "speed_profile_weights = { constant = 2.0, ramp = 1.0, sinusoidal = 1.0 }";
    let pairs = [
        (
            named(lw, "location_weights = { planet = 1.0 }"),
            named(lw, "location_weights = { sun = 0.0, planet = 1.0 }"),
        ),
        (
            named(pw, "speed_profile_weights = { ramp = 1.0 }"),
            named(
                pw,
                "speed_profile_weights = { constant = 0.0, ramp = 1.0, sinusoidal = 0.0 }",
            ),
        ),
    ];
    for (i, (short, explicit)) in pairs.iter().enumerate() {
        let a = Recipe::parse(short, "short.toml").unwrap();
        let b = Recipe::parse(explicit, "explicit.toml").unwrap();
        let mut faulted = 0;
        for run in 0..60 {
            let (ca, cb) = (a.sample_run(run).unwrap(), b.sample_run(run).unwrap());
            assert_eq!(ca.operating, cb.operating, "table {i}, run {run}");
            assert_eq!(ca.fault, cb.fault, "table {i}, run {run}");
            if i == 0 {
                if let Some(f) = &ca.fault {
                    faulted += 1;
                    assert!(
                        matches!(f.site, CrackSite::Planet { .. }),
                        "run {run}: {:?}",
                        f.site
                    );
                }
            } else {
                assert_eq!(
                    ca.operating.speed_profile,
                    SpeedProfileKind::Ramp,
                    "run {run}"
                );
            }
        }
        if i == 0 {
            assert!(faulted > 30, "{faulted} faulted runs of 60");
        }
    }
    // Without the tables the defaults stand: sun and planet cracks, constant speed.
    let bare = Recipe::parse(&named(pw, "").replacen(lw, "", 1), "bare.toml").unwrap();
    let (mut sun, mut planet) = (0, 0);
    for run in 0..60 {
        let c = bare.sample_run(run).unwrap();
        assert_eq!(c.operating.speed_profile, SpeedProfileKind::Constant);
        match c.fault.map(|f| f.site) {
            Some(CrackSite::Sun { .. }) => sun += 1,
            Some(CrackSite::Planet { .. }) => planet += 1,
            None => {}
        }
    }
    assert!(sun > 5 && planet > 5, "sun {sun}, planet {planet}");
}

/// `[baseline] profile = "steady"`: the twin runs at the run's mean speed (the middle of a
/// ramp, the centre of a speed fluctuation) and mean torque, without ramp or fluctuations,
/// the spread on top of that; the run itself is as without the table; a profile that is
/// neither "run" nor "steady" is refused naming the field.
#[test]
fn a_steady_baseline_runs_the_twin_at_the_runs_means() {
    let base = recipe_with(
        "speed_fluctuation_hz = 2.0\n",
        "speed_fluctuation_hz = 2.0\ntorque_fluctuation_nm = 20.0\ntorque_fluctuation_hz = 3.0\n",
    );
    let plain = Recipe::parse(&base, "plain.toml").unwrap();
    let steady = Recipe::parse(
        &format!("{base}\n[baseline]\nprofile = \"steady\"\n"),
        "s.toml",
    )
    .unwrap();
    let spread = Recipe::parse(
        &format!("{base}\n[baseline]\nprofile = \"steady\"\nspeed_rel_sd = 0.01\n"),
        "ss.toml",
    )
    .unwrap();
    let mut kinds = std::collections::BTreeSet::new();
    for run in 0..40 {
        let (a, b, c) = (
            plain.sample_run(run).unwrap(),
            steady.sample_run(run).unwrap(),
            spread.sample_run(run).unwrap(),
        );
        assert_eq!(
            a.operating, b.operating,
            "run {run}: the run's own condition moved"
        );
        assert_eq!((a.fault, a.noise_seed), (b.fault, b.noise_seed));
        let (op, tw) = (&b.operating, &b.baseline_operating);
        kinds.insert(op.speed_profile.name());
        let mean = match op.speed_profile {
            SpeedProfileKind::Ramp => 0.5 * (op.speed_rpm + op.speed_end_rpm),
            _ => op.speed_rpm,
        };
        assert_eq!(tw.speed_profile, SpeedProfileKind::Constant, "run {run}");
        assert_eq!((tw.speed_rpm, tw.speed_end_rpm), (mean, mean), "run {run}");
        assert_eq!(tw.torque_nm, op.torque_nm);
        assert_eq!(op.torque_fluctuation_nm, 20.0);
        assert_eq!(
            (tw.torque_fluctuation_nm, tw.speed_fluctuation_rpm),
            (0.0, 0.0),
            "run {run}"
        );
        assert_eq!(b.baseline_ratios, (1.0, 1.0));
        let (rs, _) = c.baseline_ratios;
        assert!(rs != 1.0 && (rs - 1.0).abs() <= 0.03 + 1e-12);
        let tc = &c.baseline_operating;
        assert!((tc.speed_rpm / mean - rs).abs() < 1e-12 && tc.torque_nm == op.torque_nm);
        assert_eq!(tc.speed_profile, SpeedProfileKind::Constant);
    }
    assert_eq!(
        kinds.len(),
        3,
        "not every speed profile was drawn: {kinds:?}"
    );
    let e = err(&format!("{base}\n[baseline]\nprofile = \"ramp\"\n"));
    assert!(e.contains("line") && e.contains("`run` or `steady`"), "{e}");
}

/// Every key that takes one of a few names refuses any other with one line that gives the
/// place, the key and every allowed name (serde's derived message named the values only).
#[test]
fn every_choice_key_is_refused_naming_the_key_and_its_names() {
    let base = include_str!("../datasets/quickstart.toml");
    for (from, to, want) in [
        (
            "tooth_index = \"uniform\"",
            "tooth_index = \"first\"",
            "faults.tooth_index must be `uniform` or `zero`, got `first`",
        ),
        (
            "q2_rule = \"clip_to_q0\"",
            "q2_rule = \"clip\"",
            "faults.q2_rule must be `refuse` or `clip_to_q0`, got `clip`",
        ),
        (
            "settle_s = 0.1\n",
            "settle_s = 0.1\nintegrator = \"rk4\"\n",
            "integrator must be `exponential` or `dopri5`, got `rk4`",
        ),
    ] {
        assert_eq!(base.matches(from).count(), 1, "{from}");
        let e = err(&base.replacen(from, to, 1));
        assert!(e.contains("line") && e.contains(want), "{e}");
    }
    // The simulation configs share the operating and simulation sections.
    let config = include_str!("../datasets/chen2013.toml").replacen(
        "torque_nm = 300.0    # sun\n",
        "torque_nm = 300.0    # sun\nspeed_profile = \"linear\"\n",
        1,
    );
    let e = gearsynth::config::ConfigFile::parse(&config, "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line")
            && e.contains(
                "operating.speed_profile must be `constant`, `ramp` or `sinusoidal`, got `linear`"
            ),
        "{e}"
    );
    // The names themselves still parse.
    for (from, to) in [
        ("tooth_index = \"uniform\"", "tooth_index = \"zero\""),
        ("q2_rule = \"clip_to_q0\"", "q2_rule = \"refuse\""),
        (
            "settle_s = 0.1\n",
            "settle_s = 0.1\nintegrator = \"dopri5\"\n",
        ),
    ] {
        // (`refuse` needs q2 ≤ q0 for every draw.)
        let text = base.replacen(from, to, 1).replacen(
            "q2_mm = { type = \"uniform\", min = 0.0, max = 1.0 }",
            "q2_mm = 0.0",
            1,
        );
        Recipe::parse(&text, "ok.toml").unwrap_or_else(|e| panic!("{to}: {e}"));
    }
}
