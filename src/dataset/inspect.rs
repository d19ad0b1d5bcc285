//! Summary and audit of a dataset file (`gearsynth inspect`).
//!
//! The audit fails when: the file is not marked complete; a label or metadata column, a
//! feature matrix or the tach channel does not have one row per sample; a split index is out
//! of range or repeated; a sample or a run appears in two parts of one split.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use serde::Serialize;

use crate::dataset::column::Column;
use crate::dataset::h5::{opt_attr_str, read_attr_num, read_attr_strs};
use crate::error::{Error, InputError, Result};

/// One part (train/val/test) of a split.
#[derive(Debug, Clone, Serialize)]
pub struct PartReport {
    /// Samples.
    pub samples: u64,
    /// Distinct runs.
    pub runs: u64,
    /// Samples per fault_component class name.
    pub fault_component: BTreeMap<String, u64>,
    /// Samples per severity_class name.
    pub severity_class: BTreeMap<String, u64>,
    /// Runs per fault_component class name (each run counted once, by its first window).
    pub runs_by_fault_component: BTreeMap<String, u64>,
    /// Runs per severity_class name.
    pub runs_by_severity_class: BTreeMap<String, u64>,
}

/// One split strategy.
#[derive(Debug, Clone, Serialize)]
pub struct SplitReport {
    /// Strategy name.
    pub strategy: String,
    /// Rule text.
    pub rule: String,
    /// Reason when the strategy could not be built.
    pub skipped: Option<String>,
    /// train, val, test.
    pub parts: BTreeMap<String, PartReport>,
    /// Runs found on two sides (empty when the audit passes).
    pub runs_on_two_sides: u64,
    /// Samples found on two sides.
    pub samples_on_two_sides: u64,
}

/// The summary of a file.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// File.
    pub path: String,
    /// Dataset name.
    pub name: Option<String>,
    /// Root attribute schema_version.
    pub schema_version: Option<String>,
    /// Generator.
    pub generator: Option<String>,
    /// Recipe hash.
    pub recipe_sha256: Option<String>,
    /// Master seed.
    pub seed: Option<u64>,
    /// Creation time.
    pub created_utc: Option<String>,
    /// Shard I/N, when a shard.
    pub shard: Option<String>,
    /// Marked complete.
    pub complete: bool,
    /// Samples.
    pub samples: u64,
    /// Channels.
    pub channels: Vec<String>,
    /// Channel units.
    pub units: Vec<String>,
    /// Samples per window.
    pub length: u64,
    /// Sampling rate (Hz).
    pub sampling_rate_hz: f64,
    /// Tach present.
    pub tach: bool,
    /// Distinct runs.
    pub runs: u64,
    /// Feature groups and their widths.
    pub features: BTreeMap<String, u64>,
    /// Samples per fault_component class over the file.
    pub fault_component: BTreeMap<String, u64>,
    /// Samples per severity_class over the file.
    pub severity_class: BTreeMap<String, u64>,
    /// Splits.
    pub splits: Vec<SplitReport>,
    /// Generation cost attributes present in the file (`generation_wall_s`,
    /// `generation_run_core_s`, `generation_threads`; [`crate::dataset::writer::GENERATION_ATTRS`]).
    pub generation: BTreeMap<String, f64>,
    /// Audit problems (empty when the audit passes).
    pub problems: Vec<String>,
}

impl Report {
    /// True when the audit found nothing.
    pub fn audit_ok(&self) -> bool {
        self.problems.is_empty()
    }

    /// Human-readable summary.
    pub fn text(&self) -> String {
        let mut o = String::new();
        let opt = |x: &Option<String>| x.clone().unwrap_or_else(|| "?".into());
        o.push_str(&format!("file            {}\n", self.path));
        o.push_str(&format!("name            {}\n", opt(&self.name)));
        o.push_str(&format!(
            "generator       {} (schema {})\n",
            opt(&self.generator),
            opt(&self.schema_version)
        ));
        o.push_str(&format!(
            "recipe_sha256   {}\nseed            {}\ncreated_utc     {}\n",
            opt(&self.recipe_sha256),
            self.seed.map(|s| s.to_string()).unwrap_or("?".into()),
            opt(&self.created_utc)
        ));
        if let Some(s) = &self.shard {
            o.push_str(&format!("shard           {s}\n"));
        }
        o.push_str(&format!("complete        {}\n", self.complete));
        o.push_str(&format!(
            "samples         {} ({} runs)\nchannels        {} [{}] ({})\nlength          {} samples at {} Hz ({} s)\ntach            {}\n",
            self.samples,
            self.runs,
            self.channels.len(),
            self.channels.join(", "),
            self.units.join(", "),
            self.length,
            self.sampling_rate_hz,
            self.length as f64 / self.sampling_rate_hz,
            if self.tach { "yes" } else { "no" }
        ));
        for (g, n) in &self.features {
            o.push_str(&format!("features        {g}: {n} columns\n"));
        }
        let fmt = |m: &BTreeMap<String, u64>| {
            m.iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        o.push_str(&format!("fault_component {}\n", fmt(&self.fault_component)));
        o.push_str(&format!("severity_class  {}\n", fmt(&self.severity_class)));
        for s in &self.splits {
            o.push_str(&format!("split {}", s.strategy));
            if let Some(r) = &s.skipped {
                o.push_str(&format!(" (skipped: {r})\n"));
                continue;
            }
            o.push_str(&format!(
                ": overlap runs {} samples {}\n",
                s.runs_on_two_sides, s.samples_on_two_sides
            ));
            for part in ["train", "val", "test"] {
                if let Some(p) = s.parts.get(part) {
                    o.push_str(&format!(
                        "  {part:<5} {:>8} samples {:>6} runs | {} | {}\n",
                        p.samples,
                        p.runs,
                        fmt(&p.fault_component),
                        fmt(&p.severity_class)
                    ));
                }
            }
        }
        if self.problems.is_empty() {
            o.push_str("audit           OK (no run on two sides of any split)\n");
        } else {
            for p in &self.problems {
                o.push_str(&format!("audit FAILED    {p}\n"));
            }
        }
        o
    }
}

fn counts(
    idx: impl Iterator<Item = usize>,
    col: Option<&Column>,
    names: &[String],
) -> BTreeMap<String, u64> {
    let mut m = BTreeMap::new();
    if let Some(c) = col {
        for i in idx {
            let v = c.get_f64(i) as i64;
            let name = names
                .get(v as usize)
                .cloned()
                .unwrap_or_else(|| v.to_string());
            *m.entry(name).or_insert(0) += 1;
        }
    }
    m
}

/// Read and audit a file.
pub fn inspect(path: &Path) -> Result<Report> {
    let file = hdf5::File::open(path).map_err(|e| {
        Error::Input(InputError::new(
            "FILE",
            format!("cannot open {}: {e}", path.display()),
        ))
    })?;
    let mut problems = Vec::new();
    let complete = read_attr_num::<u8>(&file, "complete").unwrap_or(0) == 1;
    if !complete {
        problems.push("file is not marked complete (interrupted or not a gearsynth file)".into());
    }
    let vib = file.dataset("signals/vibration").map_err(|e| {
        Error::Input(InputError::new(
            "FILE",
            format!("{}: no /signals/vibration: {e}", path.display()),
        ))
    })?;
    let shape = vib.shape();
    if shape.len() != 3 {
        return Err(Error::Hdf5(format!(
            "/signals/vibration has rank {}, expected 3",
            shape.len()
        )));
    }
    let n = shape[0];
    let channels = read_attr_strs(&vib, "channels").unwrap_or_default();
    if channels.len() != shape[1] {
        problems.push(format!(
            "signals/vibration: {} channel names for {} channels",
            channels.len(),
            shape[1]
        ));
    }
    // A virtual (merged --virtual) file reads fill values where a shard has gone missing.
    if let Some(srcs) = opt_attr_str(&vib, "virtual_sources") {
        for src in srcs.split(", ").filter(|s| !s.is_empty()) {
            if !Path::new(src).is_file() {
                problems.push(format!("virtual source shard {src} is missing"));
            }
        }
    }
    let tach = file.link_exists("signals/tach");
    if tach {
        let t = file.dataset("signals/tach")?.shape();
        if t.first() != Some(&n) {
            problems.push(format!(
                "signals/tach has {:?} rows, expected {n}",
                t.first()
            ));
        }
    }
    let mut labels: HashMap<String, (Column, Vec<String>)> = HashMap::new();
    if let Ok(lg) = file.group("labels") {
        for name in lg.member_names()? {
            let ds = lg.dataset(&name)?;
            let col = Column::read_native(&ds)?;
            if col.len() != n {
                problems.push(format!(
                    "labels/{name} has {} rows, expected {n}",
                    col.len()
                ));
            }
            let classes = read_attr_strs(&ds, "class_names").unwrap_or_default();
            labels.insert(name, (col, classes));
        }
    } else {
        problems.push("no /labels group".into());
    }
    if let Ok(mg) = file.group("meta") {
        for name in mg.member_names()? {
            let len = mg.dataset(&name)?.shape().first().copied().unwrap_or(0);
            if len != n {
                problems.push(format!("meta/{name} has {len} rows, expected {n}"));
            }
        }
    }
    let mut features = BTreeMap::new();
    if let Ok(fg) = file.group("features") {
        for name in fg.member_names()? {
            let s = fg.dataset(&name)?.shape();
            if s.first() != Some(&n) {
                problems.push(format!(
                    "features/{name} has {:?} rows, expected {n}",
                    s.first()
                ));
            }
            features.insert(name, s.get(1).copied().unwrap_or(0) as u64);
        }
    }
    let lab = |name: &str| labels.get(name).filter(|(c, _)| c.len() == n);
    let empty: Vec<String> = Vec::new();
    let fc = lab("fault_component");
    let sc = lab("severity_class");
    let run_id = lab("run_id").map(|(c, _)| c);
    if run_id.is_none() {
        problems.push("labels/run_id missing: the overlap audit needs it".into());
    }
    let fc_names = fc.map(|x| &x.1).unwrap_or(&empty);
    let sc_names = sc.map(|x| &x.1).unwrap_or(&empty);
    let runs = run_id
        .map(|c| {
            (0..n)
                .map(|i| c.get_f64(i) as u64)
                .collect::<std::collections::HashSet<_>>()
                .len() as u64
        })
        .unwrap_or(0);
    let mut splits = Vec::new();
    if let Ok(sg) = file.group("splits") {
        let mut names = sg.member_names()?;
        names.sort();
        for strategy in names {
            let g = sg.group(&strategy)?;
            let mut parts = BTreeMap::new();
            let mut owner: HashMap<u64, usize> = HashMap::new();
            let mut sample_owner: HashMap<u64, usize> = HashMap::new();
            let (mut runs_two, mut samples_two) = (0u64, 0u64);
            for (pi, part) in ["train", "val", "test"].iter().enumerate() {
                let idx: Vec<u64> = match g.dataset(part) {
                    Ok(ds) => ds.read_raw()?,
                    Err(_) => {
                        problems.push(format!("splits/{strategy}/{part} missing"));
                        continue;
                    }
                };
                let mut valid = Vec::with_capacity(idx.len());
                let mut seen = std::collections::HashSet::new();
                let mut dup = 0;
                for &i in &idx {
                    if i as usize >= n {
                        problems.push(format!(
                            "splits/{strategy}/{part}: index {i} >= {n} samples"
                        ));
                        break;
                    }
                    if !seen.insert(i) {
                        dup += 1;
                        continue;
                    }
                    valid.push(i as usize);
                    if let Some(&o) = sample_owner.get(&i) {
                        if o != pi {
                            samples_two += 1;
                        }
                    } else {
                        sample_owner.insert(i, pi);
                    }
                }
                if dup > 0 {
                    problems.push(format!("splits/{strategy}/{part}: {dup} repeated indices"));
                }
                let mut part_runs = std::collections::HashSet::new();
                let mut run_first = Vec::new();
                if let Some(c) = run_id {
                    for &i in &valid {
                        let r = c.get_f64(i) as u64;
                        if part_runs.insert(r) {
                            run_first.push(i);
                            match owner.get(&r) {
                                Some(&o) if o != pi => runs_two += 1,
                                Some(_) => {}
                                None => {
                                    owner.insert(r, pi);
                                }
                            }
                        }
                    }
                }
                parts.insert(
                    part.to_string(),
                    PartReport {
                        samples: valid.len() as u64,
                        runs: part_runs.len() as u64,
                        fault_component: counts(valid.iter().copied(), fc.map(|x| &x.0), fc_names),
                        severity_class: counts(valid.iter().copied(), sc.map(|x| &x.0), sc_names),
                        runs_by_fault_component: counts(
                            run_first.iter().copied(),
                            fc.map(|x| &x.0),
                            fc_names,
                        ),
                        runs_by_severity_class: counts(
                            run_first.iter().copied(),
                            sc.map(|x| &x.0),
                            sc_names,
                        ),
                    },
                );
            }
            if runs_two > 0 || samples_two > 0 {
                problems.push(format!(
                    "split {strategy}: {runs_two} runs and {samples_two} samples on two sides"
                ));
            }
            splits.push(SplitReport {
                rule: opt_attr_str(&g, "rule").unwrap_or_default(),
                skipped: opt_attr_str(&g, "skipped"),
                strategy,
                parts,
                runs_on_two_sides: runs_two,
                samples_on_two_sides: samples_two,
            });
        }
    }
    let shard = match (
        read_attr_num::<u64>(&file, "shard_index"),
        read_attr_num::<u64>(&file, "shard_count"),
    ) {
        (Ok(i), Ok(c)) if c > 1 => Some(format!("{i}/{c}")),
        _ => None,
    };
    Ok(Report {
        path: path.display().to_string(),
        name: opt_attr_str(&file, "name"),
        schema_version: opt_attr_str(&file, "schema_version"),
        generator: opt_attr_str(&file, "generator"),
        recipe_sha256: opt_attr_str(&file, "recipe_sha256"),
        seed: read_attr_num(&file, "seed").ok(),
        created_utc: opt_attr_str(&file, "created_utc"),
        shard,
        complete,
        samples: n as u64,
        units: read_attr_strs(&vib, "units").unwrap_or_default(),
        channels,
        length: shape[2] as u64,
        sampling_rate_hz: read_attr_num(&vib, "sampling_rate_hz").unwrap_or(f64::NAN),
        tach,
        runs,
        features,
        fault_component: counts(0..n, fc.map(|x| &x.0), fc_names),
        severity_class: counts(0..n, sc.map(|x| &x.0), sc_names),
        splits,
        generation: crate::dataset::writer::GENERATION_ATTRS
            .iter()
            .filter_map(|&a| {
                read_attr_num::<f64>(&file, a)
                    .ok()
                    .map(|v| (a.to_string(), v))
            })
            .collect(),
        problems,
    })
}

/// What `inspect --verify` found (see [`verify`]).
#[derive(Debug, Clone, Default, Serialize)]
pub struct VerifyReport {
    /// Datasets read in full.
    pub datasets: u64,
    /// Of those, datasets that carry the Fletcher-32 checksum filter.
    pub with_checksum: u64,
    /// Chunks read (signals: one per sample).
    pub chunks: u64,
    /// Bytes of stored (decoded) data read.
    pub bytes: u64,
    /// Problems found (empty when the file verifies).
    pub problems: Vec<String>,
}

impl VerifyReport {
    /// Human-readable summary.
    pub fn text(&self) -> String {
        let mut o = format!(
            "verify          {} datasets ({} with Fletcher-32 checksums), {} chunks, {:.1} MB read\n",
            self.datasets,
            self.with_checksum,
            self.chunks,
            self.bytes as f64 / 1e6
        );
        if self.problems.is_empty() {
            o.push_str(
                "verify          OK (every chunk read; labels, runs and splits consistent)\n",
            );
        } else {
            for p in &self.problems {
                o.push_str(&format!("verify FAILED   {p}\n"));
            }
        }
        o
    }
}

fn has_checksum(ds: &hdf5::Dataset) -> bool {
    ds.filters()
        .iter()
        .any(|f| matches!(f, hdf5::filters::Filter::Fletcher32))
}

/// Read every chunk of every dataset of a gearsynth file and check that its contents agree
/// with each other (`gearsynth inspect --verify`).
///
/// What passes guarantees:
/// - every chunk of `/signals`, `/features`, `/labels`, `/meta`, `/splits` and `/recipe`
///   decodes; for datasets with the Fletcher-32 filter (every non-empty dataset gearsynth
///   ≥ 0.3.0 writes, except virtual ones) HDF5 checks each chunk's checksum on read, so a
///   changed byte fails (a random corruption passes with probability about 2⁻³² per chunk);
/// - every signal value is finite, and no feature is ±∞ (undefined features are NaN);
/// - the labels agree with each other: healthy ⇔ fault_component = healthy ⇔
///   severity_class = healthy ⇔ tooth_index = −1, crack sizes 0 on healthy samples and
///   0 < q0, 0 < wc_ratio ≤ 1, 0 ≤ q2 ≤ q0 on faulted ones, planet_index set exactly for
///   planet faults, severity in [0, 1] and severity_class its bin (labels/schema.toml);
/// - the windows of each run are consecutive samples with window_index 0, 1, … and the same
///   run-level labels;
/// - every split equals the one the stored recipe builds from these labels (so no run is on
///   two sides and no sample is missing or repeated).
///
/// It does not re-run the physics: a file whose signals were replaced consistently, with
/// checksums recomputed, passes.
pub fn verify(path: &Path) -> Result<VerifyReport> {
    let file = hdf5::File::open(path).map_err(|e| {
        Error::Input(InputError::new(
            "FILE",
            format!("cannot open {}: {e}", path.display()),
        ))
    })?;
    let mut rep = VerifyReport::default();
    let mut problems = Vec::new();
    // Signals, one chunk (sample) at a time.
    let mut n = 0usize;
    for name in ["signals/vibration", "signals/tach"] {
        let Ok(ds) = file.dataset(name) else {
            if name == "signals/vibration" {
                problems.push("no /signals/vibration".into());
            }
            continue;
        };
        rep.datasets += 1;
        rep.with_checksum += has_checksum(&ds) as u64;
        let shape = ds.shape();
        if name == "signals/vibration" {
            n = shape.first().copied().unwrap_or(0);
        }
        for i in 0..shape.first().copied().unwrap_or(0) {
            let read = if shape.len() == 3 {
                ds.read_slice::<f32, _, ndarray::Ix3>((i..i + 1, .., ..))
                    .map(|a| a.into_raw_vec_and_offset().0)
            } else {
                ds.read_slice::<f32, _, ndarray::Ix2>((i..i + 1, ..))
                    .map(|a| a.into_raw_vec_and_offset().0)
            };
            match read {
                Ok(v) => {
                    rep.chunks += 1;
                    rep.bytes += 4 * v.len() as u64;
                    if v.iter().any(|x| !x.is_finite()) {
                        problems.push(format!("{name}: sample {i} holds non-finite values"));
                    }
                }
                Err(e) => problems.push(format!("{name}: sample {i} cannot be read: {e}")),
            }
        }
    }
    // Features.
    if let Ok(fg) = file.group("features") {
        for g in fg.member_names()? {
            let ds = fg.dataset(&g)?;
            rep.datasets += 1;
            rep.with_checksum += has_checksum(&ds) as u64;
            rep.chunks += ds.num_chunks().unwrap_or(1) as u64;
            match ds.read_raw::<f32>() {
                Ok(v) => {
                    rep.bytes += 4 * v.len() as u64;
                    if v.iter().any(|x| x.is_infinite()) {
                        problems.push(format!("features/{g} holds ±inf"));
                    }
                    let names = read_attr_strs(&ds, "names").unwrap_or_default();
                    if ds.shape().get(1) != Some(&names.len()) {
                        problems.push(format!(
                            "features/{g}: {} names for {:?} columns",
                            names.len(),
                            ds.shape().get(1)
                        ));
                    }
                }
                Err(e) => problems.push(format!("features/{g} cannot be read: {e}")),
            }
        }
    }
    // Labels and metadata.
    let mut labels: Vec<(String, Column)> = Vec::new();
    for group in ["labels", "meta"] {
        let Ok(g) = file.group(group) else {
            problems.push(format!("no /{group} group"));
            continue;
        };
        for name in g.member_names()? {
            let ds = g.dataset(&name)?;
            rep.datasets += 1;
            rep.with_checksum += has_checksum(&ds) as u64;
            rep.chunks += ds.num_chunks().unwrap_or(1) as u64;
            match Column::read_native(&ds) {
                Ok(c) => {
                    rep.bytes += 8 * c.len() as u64;
                    if c.len() != n {
                        problems.push(format!("{group}/{name} has {} rows, expected {n}", c.len()));
                    } else if group == "labels" {
                        labels.push((name, c));
                    }
                }
                Err(e) => problems.push(format!("{group}/{name} cannot be read: {e}")),
            }
        }
    }
    let recipe_text = match crate::dataset::h5::read_str_dataset(&file, "recipe") {
        Ok(t) => {
            rep.datasets += 1;
            rep.bytes += t.len() as u64;
            Some(t)
        }
        Err(e) => {
            problems.push(format!("/recipe cannot be read: {e}"));
            None
        }
    };
    check_labels(&labels, &mut problems);
    // Splits: stored == rebuilt from the stored recipe and the labels.
    let rebuilt = match (&recipe_text, crate::dataset::writer::run_infos(&labels)) {
        (Some(t), Ok(runs)) => match crate::dataset::recipe::Recipe::parse_stored(t, "/recipe") {
            Ok(r) => match crate::dataset::splits::build_splits(&r, &runs) {
                Ok(s) => Some(s),
                Err(e) => {
                    problems.push(format!("splits cannot be rebuilt: {e}"));
                    None
                }
            },
            Err(e) => {
                problems.push(format!("the stored recipe does not parse: {e}"));
                None
            }
        },
        (_, Err(e)) => {
            problems.push(format!("runs: {e}"));
            None
        }
        _ => None,
    };
    if let Ok(sg) = file.group("splits") {
        let mut names = sg.member_names()?;
        names.sort();
        let mut expected: Vec<String> = rebuilt
            .iter()
            .flatten()
            .map(|s| s.strategy.clone())
            .collect();
        expected.sort();
        if rebuilt.is_some() && names != expected {
            problems.push(format!(
                "splits {names:?} differ from the recipe's strategies {expected:?}"
            ));
        }
        for strategy in names {
            let g = sg.group(&strategy)?;
            let want = rebuilt.iter().flatten().find(|s| s.strategy == strategy);
            for part in ["train", "val", "test"] {
                let Ok(ds) = g.dataset(part) else {
                    problems.push(format!("splits/{strategy}/{part} missing"));
                    continue;
                };
                rep.datasets += 1;
                rep.with_checksum += has_checksum(&ds) as u64;
                match ds.read_raw::<u64>() {
                    Ok(idx) => {
                        rep.bytes += 8 * idx.len() as u64;
                        let expect = want.map(|w| match part {
                            "train" => &w.train,
                            "val" => &w.val,
                            _ => &w.test,
                        });
                        if let Some(e) = expect {
                            if *e != idx {
                                problems.push(format!(
                                    "splits/{strategy}/{part} ({} samples) differs from the split \
                                     the stored recipe builds from the labels ({} samples)",
                                    idx.len(),
                                    e.len()
                                ));
                            }
                        }
                    }
                    Err(e) => {
                        problems.push(format!("splits/{strategy}/{part} cannot be read: {e}"))
                    }
                }
            }
        }
    } else {
        problems.push("no /splits group".into());
    }
    rep.problems = problems;
    Ok(rep)
}

/// Cross-checks of the label columns (see [`verify`]).
fn check_labels(labels: &[(String, Column)], problems: &mut Vec<String>) {
    let col = |name: &str| labels.iter().find(|(n, _)| n == name).map(|(_, c)| c);
    let names = [
        "fault_component",
        "planet_index",
        "tooth_index",
        "q0_mm",
        "wc_ratio",
        "q2_mm",
        "severity",
        "severity_class",
        "run_id",
        "window_index",
    ];
    let cols: Vec<Option<&Column>> = names.iter().map(|n| col(n)).collect();
    if let Some(i) = cols.iter().position(|c| c.is_none()) {
        problems.push(format!("labels/{} missing", names[i]));
        return;
    }
    let c: Vec<&Column> = cols.into_iter().flatten().collect();
    let [fc, pi, ti, q0, wc, q2, sev, sc, run, win] =
        [c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9]];
    let bins = &crate::dataset::schema::LabelSchema::builtin().severity_classes;
    let mut bad = 0usize;
    let mut first: Option<String> = None;
    let mut flag = |i: usize, what: &str| {
        bad += 1;
        if first.is_none() {
            first = Some(format!("sample {i}: {what}"));
        }
    };
    let n = fc.len();
    for i in 0..n {
        let f = fc.get_f64(i) as i64;
        let healthy = f == 0;
        let (q0v, wcv, q2v, s) = (q0.get_f64(i), wc.get_f64(i), q2.get_f64(i), sev.get_f64(i));
        if !(0..=3).contains(&f) {
            flag(i, "fault_component out of range");
        }
        if healthy != (ti.get_f64(i) as i64 == -1) {
            flag(i, "tooth_index is -1 exactly when healthy");
        }
        if (f == 2) != (pi.get_f64(i) as i64 >= 0) {
            flag(i, "planet_index is set exactly for planet faults");
        }
        if healthy && (q0v != 0.0 || wcv != 0.0 || q2v != 0.0 || s != 0.0) {
            flag(i, "a healthy sample has a crack size or severity");
        }
        let crack_ok = q0v > 0.0 && wcv > 0.0 && wcv <= 1.0 && (0.0..=q0v).contains(&q2v);
        if !healthy && !crack_ok {
            flag(
                i,
                "crack sizes outside 0 < q0, 0 < wc_ratio <= 1, 0 <= q2 <= q0",
            );
        }
        if !(0.0..=1.0).contains(&s) {
            flag(i, "severity outside [0, 1]");
        }
        if sc.get_f64(i) as i64 != bins.classify(!healthy, s) as i64 {
            flag(i, "severity_class is not the bin of severity");
        }
        // Runs: consecutive windows 0, 1, … with the same run-level labels.
        let w = win.get_f64(i) as i64;
        let same_run = i > 0 && run.get_f64(i) == run.get_f64(i - 1);
        if same_run {
            if w != win.get_f64(i - 1) as i64 + 1 {
                flag(
                    i,
                    "window_index does not follow the previous window of its run",
                );
            }
            if fc.get_f64(i) != fc.get_f64(i - 1) || sev.get_f64(i) != sev.get_f64(i - 1) {
                flag(i, "run-level labels differ within a run");
            }
        } else if w != 0 {
            flag(i, "a run does not start at window_index 0");
        }
    }
    if bad > 0 {
        problems.push(format!(
            "labels: {bad} inconsistencies, first at {}",
            first.unwrap_or_default()
        ));
    }
}
