//! The physics pipeline end to end (stiffness → simulate → sensor → features → HDF5): the same
//! recipe and seed give byte-identical signals for 1 or 2 threads and for 2 merged shards, the
//! labels agree with the physics, and the file passes the audit.

mod dataset_support;

use std::path::{Path, PathBuf};

use dataset_support::{read_f64, read_vibration};
use gearsynth::dataset::merge::merge;
use gearsynth::dataset::{generate, GenerateOptions, Recipe, Shard};
use gearsynth::pipeline::{physics_source, twin_record};

/// The quickstart recipe shrunk to 6 runs of two 1024-sample windows.
fn tiny_recipe() -> Recipe {
    let text = include_str!("../datasets/quickstart.toml")
        .replacen("runs = 24", "runs = 6", 1)
        .replacen("window_length = 8192", "window_length = 1024", 1)
        .replacen("settle_s = 0.1", "settle_s = 0.02", 1);
    assert!(text.contains("runs = 6") && text.contains("window_length = 1024"));
    Recipe::parse(&text, "tiny-quickstart.toml").expect("tiny recipe is valid")
}

fn gen(recipe: &Recipe, dir: &Path, name: &str, threads: usize, shard: Option<Shard>) -> PathBuf {
    let out = dir.join(name);
    let source = physics_source(recipe).unwrap();
    generate(
        recipe,
        source.as_ref(),
        &out,
        &GenerateOptions {
            threads,
            shard,
            progress: None,
            interrupt: None,
        },
    )
    .unwrap();
    out
}

#[test]
fn physics_dataset_is_reproducible_across_threads_and_shards() {
    let recipe = tiny_recipe();
    let dir = tempfile::tempdir().unwrap();
    let one = gen(&recipe, dir.path(), "one.h5", 1, None);
    let two = gen(&recipe, dir.path(), "two.h5", 2, None);
    let s0 = gen(
        &recipe,
        dir.path(),
        "s0.h5",
        1,
        Some(Shard { index: 0, count: 2 }),
    );
    let s1 = gen(
        &recipe,
        dir.path(),
        "s1.h5",
        2,
        Some(Shard { index: 1, count: 2 }),
    );
    let merged = dir.path().join("merged.h5");
    merge(&[s0, s1], &merged, false).unwrap();

    let v1 = read_vibration(&one);
    assert_eq!(
        v1.len(),
        12 * 2 * 1024,
        "12 windows × 2 channels × 1024 samples"
    );
    assert!(v1.iter().all(|x| x.is_finite()));
    assert!(v1.iter().any(|&x| x != 0.0));
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&v1), bits(&read_vibration(&two)), "1 vs 2 threads");
    assert_eq!(
        bits(&v1),
        bits(&read_vibration(&merged)),
        "unsharded vs 2 shards merged"
    );
    for field in ["labels/severity", "labels/speed_rpm", "features/time"] {
        let a = read_f64(&one, field);
        let b = read_f64(&merged, field);
        assert_eq!(a.len(), b.len(), "{field}");
        assert!(
            a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
            "{field} differs between unsharded and merged"
        );
    }
}

#[test]
fn physics_labels_agree_with_the_physics() {
    let recipe = tiny_recipe();
    let dir = tempfile::tempdir().unwrap();
    let out = gen(&recipe, dir.path(), "labels.h5", 2, None);
    let comp = read_f64(&out, "labels/fault_component");
    let sev = read_f64(&out, "labels/severity");
    let q0 = read_f64(&out, "labels/q0_mm");
    let class = read_f64(&out, "labels/severity_class");
    assert_eq!(comp.len(), 12);
    let mut faulted = 0;
    for i in 0..comp.len() {
        if comp[i] == 0.0 {
            // Healthy: no crack, no stiffness loss, class healthy.
            assert_eq!((sev[i], q0[i], class[i]), (0.0, 0.0, 0.0), "sample {i}");
        } else {
            faulted += 1;
            // A crack of at least 0.1 mm lowers the minimum mesh stiffness, but never by half.
            assert!(
                sev[i] > 0.0 && sev[i] < 0.5,
                "sample {i}: severity {}",
                sev[i]
            );
            assert!(q0[i] >= 0.1 && class[i] >= 1.0, "sample {i}");
        }
    }
    assert!(faulted > 0, "the tiny recipe must contain faulted runs");
    // Recompute the severity label of each run from the stiffness stage directly.
    for r in 0..recipe.runs {
        let case = recipe.sample_run(r).unwrap();
        let healthy = gearsynth::stiffness::fault_tables(&case.gearbox, None).unwrap();
        let tables =
            gearsynth::stiffness::fault_tables(&case.gearbox, case.fault.as_ref()).unwrap();
        let s = gearsynth::pipeline::severity(&healthy, &tables, case.fault.as_ref());
        for w in 0..2 {
            let i = (r as usize) * 2 + w;
            assert!(
                (sev[i] - s).abs() <= 1e-6 * s.max(1e-9),
                "run {r}: {} vs {s}",
                sev[i]
            );
        }
    }
    // The Eq. 25 baseline is measured with independent noise: a healthy window is not its own
    // baseline, so its relative severity is noise-sized, not zero (which would leak the label).
    let f = hdf5::File::open(&out).unwrap();
    let sev_feat = f.dataset("features/severity").unwrap();
    let cols = sev_feat.shape()[1];
    assert!(
        comp.contains(&0.0),
        "the tiny recipe must contain healthy runs"
    );
    let r = sev_feat.read_raw::<f32>().unwrap();
    for i in (0..comp.len()).filter(|&i| comp[i] == 0.0) {
        let row = &r[i * cols..(i + 1) * cols];
        let max = row.iter().map(|v| v.abs()).fold(0.0f32, f32::max);
        assert!(
            max > 1e-5,
            "healthy sample {i}: relative severity {max} is an oracle"
        );
    }
    let audit = gearsynth::dataset::inspect::inspect(&out).unwrap();
    assert!(audit.audit_ok(), "split audit failed");
}

/// Angle-domain features read the rigid-body angles a tachometer resolves, not the vibrating
/// shaft angle: the bookkeeping columns of the `angle` group (coverage of the windowed averages,
/// points per revolution, revolutions) are bit-identical between a healthy and a cracked run at
/// the same operating condition. With the vibrating angle the coverage differed between the
/// two in the 7th digit, and a logistic regression separated healthy from incipient runs of
/// the benchmark-v2 incipient tier through it (balanced accuracy 0.82, a leak).
#[test]
fn angle_bookkeeping_features_do_not_depend_on_the_label() {
    let text = include_str!("../datasets/benchmark-v2-easy.toml")
        .replacen("runs = 750", "runs = 12", 1)
        .replacen("window_length = 16384", "window_length = 8192", 1)
        .replacen("settle_s = 0.1", "settle_s = 0.05", 1);
    let recipe = Recipe::parse(&text, "easy-small.toml").unwrap();
    let source = physics_source(&recipe).unwrap();
    let cases: Vec<_> = (0..12).map(|r| recipe.sample_run(r).unwrap()).collect();
    let healthy = cases.iter().find(|c| c.fault.is_none()).unwrap();
    let cracked = cases.iter().find(|c| c.fault.is_some()).unwrap();
    let book = |case| {
        let out = source.run(case).unwrap();
        let g = out.windows[0]
            .features
            .iter()
            .find(|g| g.name == "angle")
            .unwrap()
            .clone();
        g.names
            .iter()
            .zip(&g.values)
            .filter(|(n, _)| {
                n.ends_with(".coverage")
                    || n.ends_with("points_per_rev")
                    || n.ends_with("revolutions")
            })
            .map(|(n, v)| (n.clone(), v.to_bits()))
            .collect::<Vec<_>>()
    };
    let (h, c) = (book(healthy), book(cracked));
    assert!(h.len() >= 10, "{h:?}");
    assert_eq!(h, c);
}

/// The `severity` group of the first healthy run and of the first sun-cracked run among the 24
/// first runs of a cut of the easy tier with `window` samples per record.
fn easy_healthy_and_sun(window: usize) -> [gearsynth::features::FeatureGroup; 2] {
    easy_cut(window, "").map(|(g, _)| g)
}

/// [`easy_healthy_and_sun`] with `extra` appended to the recipe, and each run's meta.
fn easy_cut(
    window: usize,
    extra: &str,
) -> [(gearsynth::features::FeatureGroup, Vec<(String, f64)>); 2] {
    let text = include_str!("../datasets/benchmark-v2-easy.toml")
        .replacen("runs = 750", "runs = 24", 1)
        .replacen("settle_s = 0.1", "settle_s = 0.05", 1)
        .replacen(
            "window_length = 16384",
            &format!("window_length = {window}"),
            1,
        )
        + extra;
    let recipe = Recipe::parse(&text, "easy-small.toml").unwrap();
    let source = physics_source(&recipe).unwrap();
    let cases: Vec<_> = (0..24).map(|r| recipe.sample_run(r).unwrap()).collect();
    let healthy = cases.iter().find(|c| c.fault.is_none()).unwrap();
    let sun = cases
        .iter()
        .find(|c| {
            matches!(
                c.fault.as_ref().map(|f| &f.site),
                Some(gearsynth::config::CrackSite::Sun { .. })
            )
        })
        .unwrap();
    [healthy, sun].map(|case| {
        let out = source.run(case).unwrap();
        let g = out.windows[0]
            .features
            .iter()
            .find(|g| g.name == "severity")
            .unwrap()
            .clone();
        (g, out.meta)
    })
}

/// The baseline comparisons of the `severity` group (octave bands, residual variances and
/// McFadden windowed averages against the healthy twin) carry a sun crack on the housing
/// channels, and a healthy run is compared with a twin of independent noise, never with itself
/// (a zero difference would reveal the label).
#[test]
fn baseline_comparisons_carry_a_sun_crack_and_never_reveal_a_healthy_run() {
    let [h, s] = easy_healthy_and_sun(16384);
    for ch in ["acc_ring_0deg", "acc_ring_90deg"] {
        let d = |g: &gearsynth::features::FeatureGroup| {
            g.get(&format!("{ch}.sun_windowed.baseline_difference"))
                .unwrap()
        };
        let b = |g: &gearsynth::features::FeatureGroup| {
            g.get(&format!("{ch}.band_rms.oct4000.relative_severity"))
                .unwrap()
        };
        // Measured: D 0.044 healthy (the twin's independent noise at 30 dB) and 0.12 with
        // the sun crack; oct4000 −0.003 and +0.09.
        assert!(
            d(&h) > 0.02,
            "{ch}: healthy D {} (compared with itself?)",
            d(&h)
        );
        assert!(
            d(&s) > 2.0 * d(&h),
            "{ch}: D {} vs healthy {}",
            d(&s),
            d(&h)
        );
        assert!(
            b(&h).abs() < 0.02 && b(&s) > 0.05,
            "{ch}: {} / {}",
            b(&h),
            b(&s)
        );
    }
}

/// Longer records sharpen the windowed-average difference: its healthy floor (the noise of the
/// run's and the twin's averages) falls as 1/√(revolutions averaged), while a sun crack's part
/// of it, √(D² − D_healthy²), stays. The README's record-length table rests on this.
#[test]
fn windowed_difference_floor_falls_with_the_record_and_the_crack_part_stays() {
    let d = |window: usize| {
        easy_healthy_and_sun(window).map(|g| {
            ["acc_ring_0deg", "acc_ring_90deg"].map(|ch| {
                g.get(&format!("{ch}.sun_windowed.baseline_difference"))
                    .unwrap() as f64
            })
        })
    };
    let [h1, s1] = d(8192);
    let [h4, s4] = d(32768);
    for c in 0..2 {
        // Four times the record: the floor falls by √4 (measured 0.065 → 0.033, ×1.95 and ×1.98
        // on the two channels); the crack part stays (0.108 → 0.116, ×1.07 and ×1.06).
        let fall = h1[c] / h4[c];
        assert!(
            (1.7..2.3).contains(&fall),
            "channel {c}: healthy D {} at 0.41 s, {} at 1.64 s (ratio {fall})",
            h1[c],
            h4[c]
        );
        let part = |s: f64, h: f64| (s * s - h * h).max(0.0).sqrt();
        let (p1, p4) = (part(s1[c], h1[c]), part(s4[c], h4[c]));
        assert!(
            (0.85..1.2).contains(&(p4 / p1)),
            "channel {c}: crack part of D {p1} at 0.41 s, {p4} at 1.64 s"
        );
    }
}

/// A `[baseline]` spread (the twin at a slightly different speed and load, as a rig's earlier
/// baseline recording) raises a healthy run's baseline differences above the exact twin's
/// noise floor, and the ratios are stored in the run's meta.
#[test]
fn a_baseline_spread_raises_the_healthy_floor_of_the_comparisons() {
    let extra = "\n[baseline]\nspeed_rel_sd = 0.005\ntorque_rel_sd = 0.05\n";
    let [(exact, meta0), _] = easy_cut(16384, "");
    let [(moved, meta1), _] = easy_cut(16384, extra);
    let get = |m: &[(String, f64)], k: &str| m.iter().find(|(n, _)| n == k).map(|(_, v)| *v);
    assert_eq!(get(&meta0, "baseline_speed_ratio"), None);
    let rs = get(&meta1, "baseline_speed_ratio").unwrap();
    let rt = get(&meta1, "baseline_torque_ratio").unwrap();
    assert!(rs != 1.0 && rt != 1.0, "{rs} {rt}");
    let f = |g: &gearsynth::features::FeatureGroup, k: &str| g.get(k).unwrap() as f64;
    let d0 = f(&exact, "acc_ring_0deg.sun_windowed.baseline_difference");
    let d1 = f(&moved, "acc_ring_0deg.sun_windowed.baseline_difference");
    let r0 = f(&exact, "acc_ring_0deg.rms.relative_severity").abs();
    let r1 = f(&moved, "acc_ring_0deg.rms.relative_severity").abs();
    eprintln!(
        "speed ×{rs:.4}, torque ×{rt:.4}: D {d0:.4} → {d1:.4}, |Eq. 25 RMS| {r0:.4} → {r1:.4}"
    );
    assert!(d1 > 1.2 * d0, "D {d0} → {d1}");
}

/// On the easy tier (one unit, one operating point) a healthy and a cracked run differ only in
/// their label: every stored run parameter and numerical diagnostic (integration steps, the
/// twin's periodicity residual, characteristic frequencies, unit values) must be equal, so that
/// none of them is a label oracle. The exceptions are the noise seed (random per run) and the
/// realised SNR (a crack adds vibration power at a noise level fixed by the healthy twin). A
/// run's own periodicity residual was such an oracle (≈ 8e-10 healthy, ≈ 3e-12 cracked) and is
/// therefore not stored.
#[test]
fn run_diagnostics_in_meta_do_not_reveal_the_label() {
    let [(_, h), (_, s)] = easy_cut(4096, "");
    assert_eq!(
        h.iter().map(|(k, _)| k).collect::<Vec<_>>(),
        s.iter().map(|(k, _)| k).collect::<Vec<_>>(),
        "healthy and cracked runs store different fields"
    );
    for ((k, a), (_, b)) in h.iter().zip(&s) {
        if k == "noise_seed" || k.starts_with("snr_db_") {
            continue;
        }
        assert!(
            a == b || (a - b).abs() <= 1e-12 * a.abs().max(b.abs()),
            "meta/{k}: healthy {a:e}, cracked {b:e}"
        );
    }
    assert!(!h.iter().any(|(k, _)| k == "record_periodic_residual"));
}

/// `[baseline] profile = "steady"` on runs with a speed ramp and a torque fluctuation: the
/// twin is steady at the run's means, so it comes from one period of its steady state (its
/// periodicity residual is stored, −1 would mean a full simulation), its condition is in the
/// meta, healthy and cracked runs store the same fields, and the comparisons read the
/// difference of condition: a healthy run's windowed-average difference D rises far above its
/// floor with the exact twin.
#[test]
fn a_steady_baseline_is_periodic_under_a_ramp_and_a_torque_fluctuation() {
    let plain = include_str!("../datasets/benchmark-v2-easy.toml")
        .replacen("runs = 750", "runs = 24", 1)
        .replacen("settle_s = 0.1", "settle_s = 0.05", 1)
        .replacen("window_length = 16384", "window_length = 4096", 1)
        .replacen("windows_per_run = 1", "windows_per_run = 3", 1)
        .replacen(
            "speed_profile_weights = { constant = 1.0, ramp = 0.0, sinusoidal = 0.0 }",
            "speed_profile_weights = { constant = 0.0, ramp = 1.0, sinusoidal = 0.0 }\n\
             ramp_delta_rpm = 100.0\ntorque_fluctuation_nm = 20.0\ntorque_fluctuation_hz = 3.0",
            1,
        );
    let text = format!("{plain}\n[baseline]\nprofile = \"steady\"\n");
    let recipe = Recipe::parse(&text, "easy-steady.toml").unwrap();
    let source = physics_source(&recipe).unwrap();
    let cases: Vec<_> = (0..24).map(|r| recipe.sample_run(r).unwrap()).collect();
    let healthy = cases.iter().find(|c| c.fault.is_none()).unwrap();
    let cracked = cases.iter().find(|c| c.fault.is_some()).unwrap();
    let get = |m: &[(String, f64)], k: &str| m.iter().find(|(n, _)| n == k).map(|(_, v)| *v);
    let sun_d_at = |out: &gearsynth::dataset::RunOutput, w: usize| {
        out.windows[w]
            .features
            .iter()
            .find(|g| g.name == "severity")
            .unwrap()
            .get("acc_ring_0deg.sun_windowed.baseline_difference")
            .unwrap()
    };
    let sun_d = |out: &gearsynth::dataset::RunOutput| sun_d_at(out, 0);
    let exact = Recipe::parse(&plain, "easy-ramp.toml").unwrap();
    let floor = sun_d(
        &physics_source(&exact)
            .unwrap()
            .run(&exact.sample_run(healthy.run_id).unwrap())
            .unwrap(),
    );
    let mut keys = Vec::new();
    for case in [healthy, cracked] {
        assert_eq!(case.operating.speed_end_rpm, 1100.0);
        // The steady reference is one record of one window, whatever the run's window count.
        let (twin, twin_windows) = twin_record(case);
        assert_eq!(twin_windows, 1);
        assert_eq!(twin.duration_s, 4096.0 / twin.sampling_rate_hz);
        assert_eq!(twin.settle_s, case.simulation.settle_s);
        assert_eq!(case.windows_per_run, 3);
        let out = source.run(case).unwrap();
        assert_eq!(out.windows.len(), 3);
        let m = &out.meta;
        let residual = get(m, "baseline_periodic_residual").unwrap();
        assert!(
            (0.0..1e-6).contains(&residual),
            "twin not periodic: {residual}"
        );
        assert_eq!(get(m, "baseline_speed_rpm"), Some(1050.0));
        assert_eq!(get(m, "baseline_torque_nm"), Some(300.0));
        assert_eq!(get(m, "baseline_speed_ratio"), Some(1.0));
        // Every window is compared with that one reference.
        for w in 0..3 {
            let d = sun_d_at(&out, w);
            eprintln!(
                "cracked {}, window {w}: D {d:.4} against a steady twin (healthy, exact twin: \
                 {floor:.4})",
                case.fault.is_some()
            );
            assert!(
                d.is_finite() && d > 3.0 * floor,
                "window {w}: D {d}, exact twin's floor {floor}"
            );
        }
        keys.push(m.iter().map(|(k, _)| k.clone()).collect::<Vec<_>>());
    }
    assert_eq!(
        keys[0], keys[1],
        "healthy and cracked runs store different fields"
    );
}
