//! Writer round trip, reproducibility across threads and shards, merge, atomicity, inspect.
//! (Self-consistency tests of the dataset machinery, using the synthetic source.)

mod dataset_support;

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use dataset_support::*;
use gearsynth::dataset::h5::{read_attr_num, read_attr_str, read_attr_strs, read_str_dataset};
use gearsynth::dataset::inspect::inspect;
use gearsynth::dataset::merge::merge;
use gearsynth::dataset::{generate, GenerateOptions, LabelSchema, Shard};

fn gen(dir: &Path, name: &str, threads: usize, shard: Option<Shard>) -> PathBuf {
    let out = dir.join(name);
    let src = SyntheticSource {
        even_delay_ms: if threads > 1 { 3 } else { 0 },
        ..Default::default()
    };
    generate(
        &recipe(),
        &src,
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

fn no_leftovers(dir: &Path) {
    let left: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

#[test]
fn round_trip_layout_attrs_labels_features_splits() {
    let dir = tempfile::tempdir().unwrap();
    let out = gen(dir.path(), "a.h5", 2, None);
    no_leftovers(dir.path());
    let r = recipe();
    let f = hdf5::File::open(&out).unwrap();
    // Root attributes.
    let schema = LabelSchema::builtin();
    assert_eq!(
        read_attr_str(&f, "schema_version").unwrap(),
        schema.schema_version
    );
    assert!(read_attr_str(&f, "generator")
        .unwrap()
        .starts_with("gearsynth "));
    assert_eq!(read_attr_str(&f, "recipe_sha256").unwrap(), r.sha256);
    assert_eq!(r.sha256.len(), 64);
    assert_eq!(read_attr_num::<u64>(&f, "seed").unwrap(), 42);
    assert_eq!(read_attr_num::<u8>(&f, "complete").unwrap(), 1);
    let created = read_attr_str(&f, "created_utc").unwrap();
    assert!(
        created.len() == 20 && created.ends_with('Z') && created.starts_with("20"),
        "{created}"
    );
    assert_eq!(read_attr_str(&f, "license").unwrap(), "CC-BY-4.0");
    assert!(read_attr_str(&f, "citation").unwrap().contains("Chen"));
    assert_eq!(read_str_dataset(&f, "recipe").unwrap(), RECIPE);
    let gb = f.group("gearbox").unwrap();
    assert_eq!(read_attr_num::<u64>(&gb, "planets").unwrap(), 4);
    assert_eq!(read_attr_num::<u32>(&gb, "sun_teeth").unwrap(), 30);
    // Signals.
    let n = 24 * 3;
    let vib = f.dataset("signals/vibration").unwrap();
    assert_eq!(vib.shape(), vec![n, 3, 256]);
    assert_eq!(vib.chunk(), Some(vec![1, 3, 256]));
    let filters = format!("{:?}", vib.filters());
    assert!(
        filters.contains("Shuffle") && filters.contains("Deflate"),
        "{filters}"
    );
    assert_eq!(
        read_attr_strs(&vib, "channels").unwrap(),
        ["accel0", "accel1", "accel2"]
    );
    assert_eq!(
        read_attr_num::<f64>(&vib, "sampling_rate_hz").unwrap(),
        20000.0
    );
    assert_eq!(f.dataset("signals/tach").unwrap().shape(), vec![n, 256]);
    // Labels: every schema field, right length, class names.
    let lg = f.group("labels").unwrap();
    for field in &schema.fields {
        let ds = lg.dataset(&field.name).unwrap();
        assert_eq!(ds.shape(), vec![n], "{}", field.name);
        if !field.class_names.is_empty() {
            assert_eq!(
                read_attr_strs(&ds, "class_names").unwrap(),
                field.class_names
            );
        }
    }
    // Labels agree with the sampled cases, window by window.
    let run_id: Vec<u64> = lg.dataset("run_id").unwrap().read_raw().unwrap();
    let win: Vec<i32> = lg.dataset("window_index").unwrap().read_raw().unwrap();
    let fc: Vec<i32> = lg.dataset("fault_component").unwrap().read_raw().unwrap();
    let q0: Vec<f64> = lg.dataset("q0_mm").unwrap().read_raw().unwrap();
    let speed: Vec<f64> = lg.dataset("speed_rpm").unwrap().read_raw().unwrap();
    let unit: Vec<i32> = lg.dataset("unit_id").unwrap().read_raw().unwrap();
    let sev: Vec<f64> = lg.dataset("severity").unwrap().read_raw().unwrap();
    let sc: Vec<i32> = lg.dataset("severity_class").unwrap().read_raw().unwrap();
    for i in 0..n {
        let run = (i / 3) as u64;
        assert_eq!(run_id[i], run);
        assert_eq!(win[i], (i % 3) as i32);
        let case = r.sample_run(run).unwrap();
        assert_eq!(fc[i], case.fault_component());
        assert_eq!(q0[i], case.crack_mm_deg[0]);
        assert_eq!(speed[i], case.operating.speed_rpm);
        assert_eq!(unit[i] as usize, case.unit_id);
        let bins = schema.severity_classes;
        assert_eq!(sc[i], bins.classify(case.fault.is_some(), sev[i]) as i32);
        assert!((0.0..=1.0).contains(&sev[i]));
    }
    assert!(
        fc.contains(&0) && fc.contains(&1) && fc.contains(&2),
        "{fc:?}"
    );
    // Meta: recorded parameters.
    let mg = f.group("meta").unwrap();
    for name in [
        "noise_seed",
        "window_start_sample",
        "speed_end_rpm",
        "unit_transmission_error_um",
        "f_mesh_hz",
        "snr_db",
        "synthetic_window",
    ] {
        assert_eq!(mg.dataset(name).unwrap().shape(), vec![n], "{name}");
    }
    let starts: Vec<u64> = mg
        .dataset("window_start_sample")
        .unwrap()
        .read_raw()
        .unwrap();
    assert_eq!(&starts[..3], &[0, 256, 512]);
    // Features agree with the signals.
    let feat = f.dataset("features/time").unwrap();
    assert_eq!(feat.shape(), vec![n, 9]);
    assert_eq!(read_attr_strs(&feat, "names").unwrap()[0], "rms_ch0");
    let fv: Vec<f32> = feat.read_raw().unwrap();
    let sig: Vec<f32> = vib.read_raw().unwrap();
    for i in [0, 7, n - 1] {
        for c in 0..3 {
            let x = &sig[(i * 3 + c) * 256..(i * 3 + c + 1) * 256];
            let t = time_features(x);
            for j in 0..3 {
                assert_eq!(fv[i * 9 + c * 3 + j], t[j]);
            }
        }
    }
    // Splits: every strategy, disjoint by run, covering (stratified) every sample.
    let sg = f.group("splits").unwrap();
    let mut names = sg.member_names().unwrap();
    names.sort();
    assert_eq!(
        names,
        [
            "held_out_speed",
            "held_out_unit",
            "severe_to_incipient",
            "stratified"
        ]
    );
    for s in &names {
        let g = sg.group(s).unwrap();
        assert!(!read_attr_str(&g, "rule").unwrap().is_empty());
        let mut owner: HashMap<u64, &str> = HashMap::new();
        let mut total = 0;
        for part in ["train", "val", "test"] {
            let idx: Vec<u64> = g.dataset(part).unwrap().read_raw().unwrap();
            total += idx.len();
            assert!(
                idx.windows(2).all(|w| w[0] < w[1]),
                "{s}/{part} not increasing"
            );
            for &i in &idx {
                let r = run_id[i as usize];
                if let Some(o) = owner.insert(r, part) {
                    assert_eq!(o, part, "{s}: run {r} on two sides");
                }
            }
        }
        if s != "severe_to_incipient" {
            assert_eq!(total, n, "{s} does not cover every sample");
        }
    }
    // held_out_unit: test = unit 2 only.
    let test: Vec<u64> = sg
        .group("held_out_unit")
        .unwrap()
        .dataset("test")
        .unwrap()
        .read_raw()
        .unwrap();
    assert!(!test.is_empty() && test.iter().all(|&i| unit[i as usize] == 2));
    // held_out_speed: test = highest of 4 bins over [600, 1800] → speed ≥ 1500.
    let test: Vec<u64> = sg
        .group("held_out_speed")
        .unwrap()
        .dataset("test")
        .unwrap()
        .read_raw()
        .unwrap();
    assert!(test.iter().all(|&i| speed[i as usize] >= 1500.0));
    let n_fast = speed.iter().filter(|&&s| s >= 1500.0).count();
    assert_eq!(test.len(), n_fast);
    // severe_to_incipient: train faulted only severe, test faulted only incipient.
    let g = sg.group("severe_to_incipient").unwrap();
    let tr: Vec<u64> = g.dataset("train").unwrap().read_raw().unwrap();
    let te: Vec<u64> = g.dataset("test").unwrap().read_raw().unwrap();
    assert!(tr
        .iter()
        .all(|&i| sc[i as usize] == 0 || sc[i as usize] == 3));
    assert!(te
        .iter()
        .all(|&i| sc[i as usize] == 0 || sc[i as usize] == 1));
    // And inspect agrees.
    let rep = inspect(&out).unwrap();
    assert!(rep.audit_ok(), "{:?}", rep.problems);
    assert_eq!(rep.samples, n as u64);
    assert_eq!(rep.runs, 24);
    assert_eq!(rep.length, 256);
    assert_eq!(rep.channels.len(), 3);
    assert_eq!(rep.splits.len(), 4);
}

#[test]
fn identical_signals_for_any_thread_count_and_shard_layout() {
    let dir = tempfile::tempdir().unwrap();
    let one = gen(dir.path(), "t1.h5", 1, None);
    let three = gen(dir.path(), "t3.h5", 3, None);
    let v1 = read_vibration(&one);
    assert_eq!(v1.len(), 24 * 3 * 3 * 256);
    let v3 = read_vibration(&three);
    assert!(v1.iter().zip(&v3).all(|(a, b)| a.to_bits() == b.to_bits()) && v1.len() == v3.len());
    // Shards: 0/2 and 1/2 (written with different thread counts), merged in either order.
    let s0 = gen(dir.path(), "s0.h5", 2, Some(Shard { index: 0, count: 2 }));
    let s1 = gen(dir.path(), "s1.h5", 1, Some(Shard { index: 1, count: 2 }));
    let f0 = hdf5::File::open(&s0).unwrap();
    assert_eq!(read_attr_num::<u64>(&f0, "shard_count").unwrap(), 2);
    assert!(read_attr_str(&f0, "shard_rule").unwrap().contains("mod 2"));
    let ids: Vec<u64> = f0.dataset("labels/run_id").unwrap().read_raw().unwrap();
    assert!(ids.iter().all(|r| r % 2 == 0));
    drop(f0);
    let merged = dir.path().join("merged.h5");
    merge(&[s1.clone(), s0.clone()], &merged, false).unwrap();
    let vm = read_vibration(&merged);
    assert!(vm.len() == v1.len() && v1.iter().zip(&vm).all(|(a, b)| a.to_bits() == b.to_bits()));
    // Labels, meta, features and splits of the merged file equal the unsharded ones.
    for name in [
        "labels/severity",
        "labels/speed_rpm",
        "meta/speed_end_rpm",
        "meta/window_start_s",
    ] {
        assert_eq!(read_f64(&one, name), read_f64(&merged, name), "{name}");
    }
    let fa = hdf5::File::open(&one).unwrap();
    let fb = hdf5::File::open(&merged).unwrap();
    for name in ["labels/run_id", "meta/noise_seed"] {
        let a: Vec<u64> = fa.dataset(name).unwrap().read_raw().unwrap();
        let b: Vec<u64> = fb.dataset(name).unwrap().read_raw().unwrap();
        assert_eq!(a, b, "{name}");
    }
    let a: Vec<f32> = fa.dataset("features/time").unwrap().read_raw().unwrap();
    let b: Vec<f32> = fb.dataset("features/time").unwrap().read_raw().unwrap();
    assert_eq!(a, b);
    let a: Vec<f32> = fa.dataset("signals/tach").unwrap().read_raw().unwrap();
    let b: Vec<f32> = fb.dataset("signals/tach").unwrap().read_raw().unwrap();
    assert_eq!(a, b);
    for s in [
        "stratified",
        "held_out_speed",
        "held_out_unit",
        "severe_to_incipient",
    ] {
        for part in ["train", "val", "test"] {
            let p = format!("splits/{s}/{part}");
            let a: Vec<u64> = fa.dataset(&p).unwrap().read_raw().unwrap();
            let b: Vec<u64> = fb.dataset(&p).unwrap().read_raw().unwrap();
            assert_eq!(a, b, "{p}");
        }
    }
    assert!(inspect(&merged).unwrap().audit_ok());
    // Virtual merge: same bytes through the virtual dataset.
    let virt = dir.path().join("virtual.h5");
    merge(&[s0.clone(), s1.clone()], &virt, true).unwrap();
    let vv = read_vibration(&virt);
    assert!(vv.len() == v1.len() && v1.iter().zip(&vv).all(|(a, b)| a.to_bits() == b.to_bits()));
    let fv = hdf5::File::open(&virt).unwrap();
    assert_eq!(read_attr_str(&fv, "signals_storage").unwrap(), "virtual");
    assert_eq!(
        fv.dataset("signals/vibration").unwrap().layout(),
        hdf5::plist::dataset_create::Layout::Virtual
    );
    assert_eq!(
        fb.dataset("signals/vibration").unwrap().layout(),
        hdf5::plist::dataset_create::Layout::Chunked
    );
    let t: Vec<f32> = fv.dataset("signals/tach").unwrap().read_raw().unwrap();
    let t1: Vec<f32> = fa.dataset("signals/tach").unwrap().read_raw().unwrap();
    assert_eq!(t, t1);
    assert!(inspect(&virt).unwrap().audit_ok());
    // A virtual file whose shard went away fails the audit.
    drop(fv);
    std::fs::rename(&s1, dir.path().join("moved.h5")).unwrap();
    let rep = inspect(&virt).unwrap();
    assert!(
        rep.problems.iter().any(|p| p.contains("virtual source")),
        "{:?}",
        rep.problems
    );
    no_leftovers(dir.path());
}

#[test]
fn merge_refuses_incomplete_shard_sets_and_foreign_shards() {
    let dir = tempfile::tempdir().unwrap();
    let s0 = gen(dir.path(), "s0.h5", 1, Some(Shard { index: 0, count: 3 }));
    let s1 = gen(dir.path(), "s1.h5", 1, Some(Shard { index: 1, count: 3 }));
    let out = dir.path().join("m.h5");
    let e = merge(&[s0.clone(), s1.clone()], &out, false).unwrap_err();
    assert!(e.is_input(), "{e}");
    assert!(e.to_string().contains("shard"), "{e}");
    let e = merge(&[s0.clone(), s0.clone(), s1.clone()], &out, false).unwrap_err();
    assert!(e.is_input(), "{e}");
    // A shard of another recipe (different seed).
    let other = dir.path().join("other.h5");
    let text = recipe_with("seed = 42", "seed = 43");
    let r = gearsynth::dataset::Recipe::parse(&text, "other.toml").unwrap();
    generate(
        &r,
        &SyntheticSource::default(),
        &other,
        &GenerateOptions {
            threads: 1,
            shard: Some(Shard { index: 2, count: 3 }),
            progress: None,
            interrupt: None,
        },
    )
    .unwrap();
    let e = merge(&[s0.clone(), s1.clone(), other], &out, false).unwrap_err();
    assert!(e.to_string().contains("recipe_sha256"), "{e}");
    assert!(!out.exists());
    // The third shard of the same recipe, but written by another generator version.
    let s2 = gen(dir.path(), "s2.h5", 1, Some(Shard { index: 2, count: 3 }));
    {
        use hdf5::types::VarLenUnicode;
        let f = hdf5::File::open_rw(&s2).unwrap();
        f.delete_attr("generator").unwrap();
        let v: VarLenUnicode = "gearsynth 0.1.0".parse().unwrap();
        f.new_attr::<VarLenUnicode>()
            .create("generator")
            .unwrap()
            .write_scalar(&v)
            .unwrap();
    }
    let e = merge(&[s0, s1, s2], &out, false).unwrap_err();
    assert!(e.is_input(), "{e}");
    assert!(e.to_string().contains("generator"), "{e}");
    assert!(!out.exists());
    no_leftovers(dir.path());
}

#[test]
fn error_mid_run_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    for threads in [1, 3] {
        let out = dir.path().join(format!("fail{threads}.h5"));
        let src = SyntheticSource {
            fail_at_run: Some(13),
            ..Default::default()
        };
        let e = generate(
            &recipe(),
            &src,
            &out,
            &GenerateOptions {
                threads,
                shard: None,
                progress: None,
                interrupt: None,
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("synthetic failure at run 13"), "{e}");
        assert!(!out.exists(), "a file was left at the output path");
        no_leftovers(dir.path());
        // Bounded look-ahead: workers stop soon after the failure (a run starts at most
        // 4·threads ahead of the writer).
        let produced = src.produced.load(std::sync::atomic::Ordering::SeqCst);
        assert!(
            produced <= 13 + 4 * threads as u64,
            "produced {produced} runs"
        );
    }
    // An existing file at the output path is kept untouched by a failing run.
    let out = dir.path().join("keep.h5");
    std::fs::write(&out, b"previous").unwrap();
    let src = SyntheticSource {
        fail_at_run: Some(2),
        ..Default::default()
    };
    assert!(generate(&recipe(), &src, &out, &GenerateOptions::default()).is_err());
    assert_eq!(std::fs::read(&out).unwrap(), b"previous");
    no_leftovers(dir.path());
}

#[test]
fn bad_output_path_and_shard_are_input_errors() {
    let dir = tempfile::tempdir().unwrap();
    let src = SyntheticSource::default();
    let r = recipe();
    // A missing folder is created; one that cannot be (its parent is a file) is bad input.
    let other = tempfile::tempdir().unwrap();
    std::fs::write(other.path().join("afile"), b"x").unwrap();
    let blocked = other.path().join("afile/sub/x.h5");
    let e = generate(&r, &src, &blocked, &GenerateOptions::default()).unwrap_err();
    assert!(e.is_input() && e.to_string().contains("--out"), "{e}");
    let created = other.path().join("new/sub/x.h5");
    generate(
        &r,
        &SyntheticSource::default(),
        &created,
        &GenerateOptions::default(),
    )
    .unwrap();
    assert!(created.exists());
    let e = generate(&r, &src, dir.path(), &GenerateOptions::default()).unwrap_err();
    assert!(e.is_input() && e.to_string().contains("directory"), "{e}");
    let e = generate(
        &r,
        &src,
        &dir.path().join("x.h5"),
        &GenerateOptions {
            threads: 1,
            shard: Some(Shard {
                index: 30,
                count: 40,
            }),
            progress: None,
            interrupt: None,
        },
    )
    .unwrap_err();
    assert!(e.is_input() && e.to_string().contains("--shard"), "{e}");
    assert_eq!(src.produced.load(std::sync::atomic::Ordering::SeqCst), 0);
    for bad in ["3/3", "1", "a/b", "-1/2", "0/0"] {
        assert!(Shard::parse(bad).unwrap_err().is_input(), "{bad}");
    }
    assert_eq!(Shard::parse("2/5").unwrap(), Shard { index: 2, count: 5 });
    assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none());
}

#[test]
fn inspect_detects_overlap_and_incomplete_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = gen(dir.path(), "a.h5", 1, None);
    // Move one train sample of run 0's neighbour into test: a run on two sides.
    {
        let f = hdf5::File::open_rw(&out).unwrap();
        let g = f.group("splits/stratified").unwrap();
        let train: Vec<u64> = g.dataset("train").unwrap().read_raw().unwrap();
        let mut test: Vec<u64> = g.dataset("test").unwrap().read_raw().unwrap();
        test.push(train[0]);
        g.unlink("test").unwrap();
        g.new_dataset_builder()
            .with_data(test.as_slice())
            .create("test")
            .unwrap();
    }
    let rep = inspect(&out).unwrap();
    assert!(!rep.audit_ok());
    let s = rep
        .splits
        .iter()
        .find(|s| s.strategy == "stratified")
        .unwrap();
    assert_eq!(s.runs_on_two_sides, 1);
    assert_eq!(s.samples_on_two_sides, 1);
    assert!(rep.text().contains("audit FAILED"));
    // Marked incomplete → audit fails.
    let out2 = gen(dir.path(), "b.h5", 1, None);
    {
        let f = hdf5::File::open_rw(&out2).unwrap();
        f.attr("complete")
            .unwrap()
            .as_writer()
            .write_scalar(&0u8)
            .unwrap();
    }
    let rep = inspect(&out2).unwrap();
    assert!(rep.problems.iter().any(|p| p.contains("complete")));
    let ok = inspect(&gen(dir.path(), "c.h5", 1, None)).unwrap();
    assert!(ok.audit_ok());
    let set: HashSet<_> = ok.fault_component.keys().cloned().collect();
    assert!(set.contains("healthy") && set.contains("sun") && set.contains("planet"));
}

struct PanickingSource;

impl gearsynth::dataset::SampleSource for PanickingSource {
    fn run(
        &self,
        case: &gearsynth::dataset::RunCase,
    ) -> gearsynth::Result<gearsynth::dataset::RunOutput> {
        if case.run_id == 5 {
            panic!("source panicked at run 5");
        }
        SyntheticSource::default().run(case)
    }
}

#[test]
fn panic_in_a_worker_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("panic.h5");
    let res = std::panic::catch_unwind(|| {
        generate(
            &recipe(),
            &PanickingSource,
            &out,
            &GenerateOptions {
                threads: 2,
                shard: None,
                progress: None,
                interrupt: None,
            },
        )
    });
    let e = res.expect("the panic is turned into an error").unwrap_err();
    assert!(e.to_string().contains("panicked"), "{e}");
    assert!(!out.exists());
    no_leftovers(dir.path());
}
