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
                if let Some(c) = run_id {
                    for &i in &valid {
                        let r = c.get_f64(i) as u64;
                        if part_runs.insert(r) {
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
        problems,
    })
}
