//! The streaming, atomic HDF5 writer (the README's "The dataset file").
//!
//! Layout: root attributes (schema_version, generator, recipe_sha256, seed, created_utc,
//! license, citation, shard info, `complete`), `/recipe`, `/gearbox` attributes,
//! `/signals/vibration` f32 `[n_samples, n_channels, length]` (one sample per chunk, gzip +
//! shuffle), optional `/signals/tach` f32 `[n_samples, length]`, `/labels/<field>`,
//! `/meta/<field>`, `/features/<group>` f32 `[n_samples, n_features]`,
//! `/splits/<strategy>/{train,val,test}` u64. Every non-empty dataset carries the HDF5
//! Fletcher-32 checksum filter, so a corrupted chunk fails to read (`inspect --verify`).
//!
//! Signals and features are written run by run as they arrive (in sample order); labels and
//! metadata (a few scalars per sample) are kept in memory and written by [`DatasetWriter::finish`],
//! which also builds the splits from them. The file is written under `<out>.tmp-<pid>` and
//! renamed to `<out>` only after everything is written and closed; any error (or a panic)
//! removes the temporary file. The root attribute `complete = 1` is written last.

use std::path::{Path, PathBuf};

use crate::config::{GearboxSection, SpeedProfileKind};
use crate::dataset::column::Column;
use crate::dataset::h5::{attr_num, attr_nums, attr_str, attr_strs, write_str_dataset};
use crate::dataset::recipe::{Recipe, RunCase};
use crate::dataset::schema::LabelSchema;
use crate::dataset::source::RunOutput;
use crate::dataset::splits::{build_splits, RunInfo, SplitSet};
use crate::error::{Error, InputError, Result};

/// Generator name stored in the root attribute `generator`.
pub fn generator() -> String {
    format!("gearsynth {}", env!("CARGO_PKG_VERSION"))
}

/// A feature group's columns and this run's rows.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureBlock {
    /// Group name.
    pub name: String,
    /// Feature names.
    pub names: Vec<String>,
    /// Units.
    pub units: Vec<String>,
    /// Formulas.
    pub formulas: Vec<String>,
    /// References.
    pub references: Vec<String>,
    /// Row-major values, `n_windows × names.len()`.
    pub values: Vec<f32>,
}

/// Everything the writer stores for one run (its windows are consecutive samples).
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// Global run id.
    pub run_id: u64,
    /// Number of windows (samples).
    pub n_windows: usize,
    /// Samples per window.
    pub length: usize,
    /// Channel names.
    pub channel_names: Vec<String>,
    /// Channel units.
    pub channel_units: Vec<String>,
    /// Tach unit, when a tach channel is present.
    pub tach_unit: Option<String>,
    /// Sampling rate (Hz).
    pub sampling_rate_hz: f64,
    /// `n_windows × n_channels × length` values.
    pub vibration: Vec<f32>,
    /// `n_windows × length` values.
    pub tach: Option<Vec<f32>>,
    /// Feature groups.
    pub features: Vec<FeatureBlock>,
    /// Label columns in schema order, `n_windows` values each.
    pub labels: Vec<(String, Column)>,
    /// Metadata columns, `n_windows` values each.
    pub meta: Vec<(String, Column)>,
}

/// Units and meanings of the metadata the writer derives from a run case.
pub const META_DOCS: &[(&str, &str, &str)] = &[
    (
        "noise_seed",
        "",
        "seed of the run's measurement noise (sensor stage)",
    ),
    (
        "window_start_sample",
        "sample",
        "start of the window in the recorded run (after settling)",
    ),
    (
        "window_start_s",
        "s",
        "start time of the window after settling",
    ),
    (
        "speed_end_rpm",
        "rpm",
        "end speed of a ramp (= speed_rpm otherwise)",
    ),
    (
        "speed_fluctuation_rpm",
        "rpm",
        "sinusoidal speed fluctuation amplitude",
    ),
    (
        "speed_fluctuation_hz",
        "Hz",
        "sinusoidal speed fluctuation frequency",
    ),
    (
        "torque_fluctuation_nm",
        "N·m",
        "torque fluctuation amplitude",
    ),
    (
        "torque_fluctuation_hz",
        "Hz",
        "torque fluctuation frequency",
    ),
    (
        "unit_transmission_error_um",
        "µm",
        "transmission-error amplitude of the run's gearbox unit",
    ),
    (
        "unit_damping_ratio",
        "1",
        "modal damping ratio of the run's gearbox unit",
    ),
    (
        "unit_sun_bearing_n_per_m",
        "N/m",
        "sun bearing stiffness of the unit",
    ),
    (
        "unit_ring_bearing_n_per_m",
        "N/m",
        "ring bearing stiffness of the unit",
    ),
    (
        "unit_planet_bearing_n_per_m",
        "N/m",
        "planet bearing stiffness of the unit",
    ),
    (
        "unit_carrier_bearing_n_per_m",
        "N/m",
        "carrier bearing stiffness of the unit",
    ),
    (
        "unit_planet_position_error_rms_um",
        "µm",
        "RMS over the unit's planets of the pin position error (tangential and radial)",
    ),
    (
        "unit_sun_runout_um",
        "µm",
        "sun run-out (eccentricity) of the unit",
    ),
    ("f_sun_hz", "Hz", "sun rotation frequency at speed_rpm"),
    (
        "f_carrier_hz",
        "Hz",
        "carrier rotation frequency at speed_rpm",
    ),
    ("f_mesh_hz", "Hz", "mesh frequency at speed_rpm"),
    (
        "f_planet_rel_hz",
        "Hz",
        "planet rotation frequency relative to the carrier",
    ),
    (
        "f_fault_sun_hz",
        "Hz",
        "sun-tooth fault frequency (local sun fault)",
    ),
    (
        "f_fault_planet_hz",
        "Hz",
        "planet-tooth fault frequency (local planet fault)",
    ),
    (
        "f_fault_ring_hz",
        "Hz",
        "ring-tooth fault frequency (local ring fault)",
    ),
];

impl RunRecord {
    /// Build the record of a run from its case and the source's output (labels from the
    /// schema, metadata from the case and the output).
    pub fn from_case(case: &RunCase, out: RunOutput, schema: &LabelSchema) -> Result<Self> {
        let n = case.windows_per_run;
        let len = case.window_length;
        let nch = out.channel_names.len();
        let bad = |what: String| Err(Error::Numerical(format!("run {}: {what}", case.run_id)));
        if out.windows.len() != n {
            return bad(format!(
                "sample source returned {} windows, expected windows_per_run = {n}",
                out.windows.len()
            ));
        }
        if nch == 0 || out.channel_units.len() != nch {
            return bad("sample source returned no channels or mismatched units".into());
        }
        if (out.sampling_rate_hz - case.simulation.sampling_rate_hz).abs()
            > 1e-9 * case.simulation.sampling_rate_hz
        {
            return bad(format!(
                "sample source sampling rate {} Hz differs from the recipe's {} Hz",
                out.sampling_rate_hz, case.simulation.sampling_rate_hz
            ));
        }
        if !(out.severity.is_finite() && (0.0..=1.0).contains(&out.severity)) {
            return bad(format!("severity {} is outside [0, 1]", out.severity));
        }
        let has_tach = out.windows[0].tach.is_some();
        let mut vibration = Vec::with_capacity(n * nch * len);
        let mut tach = has_tach.then(|| Vec::with_capacity(n * len));
        let mut features: Vec<FeatureBlock> = out.windows[0]
            .features
            .iter()
            .map(|g| FeatureBlock {
                name: g.name.clone(),
                names: g.names.clone(),
                units: g.units.clone(),
                formulas: g.formulas.clone(),
                references: g.references.clone(),
                values: Vec::with_capacity(n * g.names.len()),
            })
            .collect();
        let mut window_meta: Vec<(String, Column)> = out.windows[0]
            .meta
            .iter()
            .map(|(k, _)| (k.clone(), Column::F64(Vec::with_capacity(n))))
            .collect();
        for (w, win) in out.windows.iter().enumerate() {
            if win.vibration.len() != nch * len {
                return bad(format!(
                    "window {w} has {} values, expected {nch} channels × {len}",
                    win.vibration.len()
                ));
            }
            if win.vibration.iter().any(|x| !x.is_finite()) {
                return bad(format!("window {w} contains non-finite samples"));
            }
            vibration.extend_from_slice(&win.vibration);
            match (&mut tach, &win.tach) {
                (Some(t), Some(x)) if x.len() == len => t.extend_from_slice(x),
                (None, None) => {}
                _ => return bad(format!("window {w}: tach missing or of the wrong length")),
            }
            if win.features.len() != features.len() {
                return bad(format!("window {w}: feature groups differ from window 0"));
            }
            for (blk, g) in features.iter_mut().zip(&win.features) {
                if g.name != blk.name || g.values.len() != blk.names.len() {
                    return bad(format!("window {w}: feature group '{}' differs", g.name));
                }
                blk.values.extend_from_slice(&g.values);
            }
            if win.meta.len() != window_meta.len() {
                return bad(format!("window {w}: metadata names differ from window 0"));
            }
            for ((k, col), (k2, v)) in window_meta.iter_mut().zip(&win.meta) {
                if k != k2 {
                    return bad(format!(
                        "window {w}: metadata '{k2}' where '{k}' was expected"
                    ));
                }
                if let Column::F64(c) = col {
                    c.push(*v);
                }
            }
        }
        // Labels, in schema order.
        let labels = case_labels(case, out.severity, n, schema)?;
        let op = &case.operating;
        // Metadata.
        let g = &case.gearbox_section;
        let k = case.gearbox.kinematics(op.speed_rpm);
        let fs = case.simulation.sampling_rate_hz;
        let starts: Vec<u64> = (0..n).map(|w| (w * case.window_hop) as u64).collect();
        let f64c = |v: f64| Column::F64(vec![v; n]);
        let mut meta = vec![
            (
                "noise_seed".to_string(),
                Column::U64(vec![case.noise_seed; n]),
            ),
            (
                "window_start_sample".to_string(),
                Column::U64(starts.clone()),
            ),
            (
                "window_start_s".to_string(),
                Column::F64(starts.iter().map(|&s| s as f64 / fs).collect()),
            ),
            ("speed_end_rpm".to_string(), f64c(op.speed_end_rpm)),
            (
                "speed_fluctuation_rpm".to_string(),
                f64c(op.speed_fluctuation_rpm),
            ),
            (
                "speed_fluctuation_hz".to_string(),
                f64c(op.speed_fluctuation_hz),
            ),
            (
                "torque_fluctuation_nm".to_string(),
                f64c(op.torque_fluctuation_nm),
            ),
            (
                "torque_fluctuation_hz".to_string(),
                f64c(op.torque_fluctuation_hz),
            ),
            (
                "unit_transmission_error_um".to_string(),
                f64c(g.transmission_error_um),
            ),
            ("unit_damping_ratio".to_string(), f64c(g.damping_ratio)),
            (
                "unit_sun_bearing_n_per_m".to_string(),
                f64c(g.sun.bearing_n_per_m),
            ),
            (
                "unit_ring_bearing_n_per_m".to_string(),
                f64c(g.ring.bearing_n_per_m),
            ),
            (
                "unit_planet_bearing_n_per_m".to_string(),
                f64c(g.planet.bearing_n_per_m),
            ),
            (
                "unit_carrier_bearing_n_per_m".to_string(),
                f64c(g.carrier.bearing_n_per_m),
            ),
            (
                "unit_planet_position_error_rms_um".to_string(),
                f64c({
                    let e = &case.gearbox.planet_position_error;
                    let s2: f64 = e.iter().map(|v| v[0] * v[0] + v[1] * v[1]).sum();
                    (s2 / e.len().max(1) as f64).sqrt() / 1e-6
                }),
            ),
            (
                "unit_sun_runout_um".to_string(),
                f64c(case.gearbox.sun_runout / 1e-6),
            ),
            ("f_sun_hz".to_string(), f64c(k.f_s)),
            ("f_carrier_hz".to_string(), f64c(k.f_c)),
            ("f_mesh_hz".to_string(), f64c(k.f_m)),
            ("f_planet_rel_hz".to_string(), f64c(k.f_p_rel)),
            ("f_fault_sun_hz".to_string(), f64c(k.f_ds)),
            ("f_fault_planet_hz".to_string(), f64c(k.f_dp)),
            ("f_fault_ring_hz".to_string(), f64c(k.f_dr)),
        ];
        for (name, v) in &out.meta {
            if meta.iter().any(|(m, _)| m == name) {
                return bad(format!(
                    "source metadata '{name}' clashes with a writer field"
                ));
            }
            meta.push((name.clone(), f64c(*v)));
        }
        for (name, col) in window_meta {
            if meta.iter().any(|(m, _)| *m == name) {
                return bad(format!(
                    "window metadata '{name}' clashes with another field"
                ));
            }
            meta.push((name, col));
        }
        Ok(RunRecord {
            run_id: case.run_id,
            n_windows: n,
            length: len,
            channel_names: out.channel_names,
            channel_units: out.channel_units,
            tach_unit: out.tach_unit,
            sampling_rate_hz: out.sampling_rate_hz,
            vibration,
            tach,
            features,
            labels,
            meta,
        })
    }
}

/// A shard: this file holds the runs r with r ≡ index (mod count).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// I (0-based).
    pub index: u64,
    /// N.
    pub count: u64,
}

impl Shard {
    /// Parse `I/N` (0 ≤ I < N, N ≥ 1).
    pub fn parse(s: &str) -> Result<Self> {
        let err = || {
            Error::input(
                "--shard",
                format!("expected I/N with integers 0 <= I < N (e.g. 0/4), got '{s}'"),
            )
        };
        let (i, n) = s.split_once('/').ok_or_else(err)?;
        let index: u64 = i.trim().parse().map_err(|_| err())?;
        let count: u64 = n.trim().parse().map_err(|_| err())?;
        if count == 0 || index >= count {
            return Err(err());
        }
        Ok(Shard { index, count })
    }

    /// Global run ids of this shard among `runs`.
    pub fn runs(&self, runs: u64) -> impl Iterator<Item = u64> {
        (self.index..runs).step_by(self.count as usize)
    }

    /// Number of runs of this shard among `runs`.
    pub fn run_count(&self, runs: u64) -> u64 {
        if self.index >= runs {
            0
        } else {
            (runs - self.index).div_ceil(self.count)
        }
    }
}

/// What the header of a file says, besides the recipe.
#[derive(Debug, Clone)]
pub struct FileInfo<'a> {
    /// The recipe.
    pub recipe: &'a Recipe,
    /// Shard, when this file is one.
    pub shard: Option<Shard>,
    /// Number of runs in this file.
    pub runs_in_file: u64,
    /// Extra root attributes (name, value), e.g. merge provenance.
    pub extra_attrs: Vec<(String, String)>,
}

/// A temporary path removed on drop unless committed.
#[derive(Debug)]
struct TempPath {
    path: PathBuf,
    keep: bool,
}

impl Drop for TempPath {
    fn drop(&mut self) {
        if !self.keep {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Check an output path before any work: not a directory, parent directory exists (created
/// when missing) and is writable. Returns the temporary name `<out>.tmp-<pid>`
/// ([`crate::outfile::temp_path`]). The command line adds the input, overwrite and stale-file
/// rules of [`crate::outfile::check_outputs`].
pub fn prepare_output(out: &Path) -> Result<PathBuf> {
    let name = out.display().to_string();
    let bad = |p: String| Error::Input(InputError::new("--out", p));
    if out.is_dir() {
        return Err(bad(format!("{name} is a directory")));
    }
    if out.file_name().is_none() {
        return Err(bad(format!("{name} has no file name")));
    }
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    // A missing output folder (e.g. the git-ignored `out/` of a fresh clone) is created; one
    // that cannot be created is bad input.
    if !parent.is_dir() {
        std::fs::create_dir_all(&parent)
            .map_err(|e| bad(format!("cannot create directory {}: {e}", parent.display())))?;
    }
    let tmp = crate::outfile::temp_path(out);
    // Probe writability now so that a bad path fails before any simulation.
    std::fs::File::create(&tmp)
        .map_err(|e| crate::outfile::write_error("--out", out, Error::Io(e)))?;
    let _ = std::fs::remove_file(&tmp);
    Ok(tmp)
}

/// Current UTC time as ISO 8601 (seconds), without external crates.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Civil-from-days (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

/// Signals stored as HDF5 virtual datasets over shard files (see [`crate::dataset::merge`]).
#[derive(Debug, Clone)]
pub struct VirtualSignals {
    /// Shard files (absolute paths) in shard order, with their run counts.
    pub shards: Vec<(PathBuf, u64)>,
    /// Windows per run.
    pub windows_per_run: usize,
    /// Map /signals/tach too.
    pub tach: bool,
}

/// Streaming writer of one dataset file.
pub struct DatasetWriter {
    virtual_signals: Option<VirtualSignals>,
    out: PathBuf,
    tmp: TempPath,
    file: Option<hdf5::File>,
    recipe: Recipe,
    n_samples: usize,
    written: usize,
    vibration: Option<hdf5::Dataset>,
    tach: Option<hdf5::Dataset>,
    features: Vec<(FeatureBlock, hdf5::Dataset)>,
    first: Option<RunRecord>,
    labels: Vec<(String, Column)>,
    meta: Vec<(String, Column)>,
    generation: Vec<(String, f64)>,
}

/// Root attributes of generation cost that [`DatasetWriter::record_generation`] writes:
/// `generation_wall_s` (s, from the first run drawn to the last run written; summed over the
/// shards of a merged file), `generation_run_core_s` (s, the sum over runs of the time a worker
/// spent producing the run: simulation, sensor model and features; core-seconds) and
/// `generation_threads` (worker threads; absent in a merged file). They vary from build to
/// build, like `created_utc`; the data do not.
pub const GENERATION_ATTRS: [&str; 3] = [
    "generation_wall_s",
    "generation_run_core_s",
    "generation_threads",
];

impl DatasetWriter {
    /// Record generation-cost attributes ([`GENERATION_ATTRS`]) for [`Self::finish`] to write.
    pub fn record_generation(&mut self, attrs: &[(&str, f64)]) {
        self.generation = attrs.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    }

    /// Create `<out>.tmp-<pid>` and write the header (root attributes, /recipe, /gearbox).
    pub fn create(out: &Path, info: FileInfo<'_>) -> Result<Self> {
        let tmp_path = prepare_output(out)?;
        let tmp = TempPath {
            path: tmp_path.clone(),
            keep: false,
        };
        let file = hdf5::File::create(&tmp_path).map_err(|e| {
            Error::Input(InputError::new(
                "--out",
                format!("cannot create {}: {e}", tmp_path.display()),
            ))
        })?;
        let recipe = info.recipe;
        let schema = LabelSchema::builtin();
        let d = &recipe.file.dataset;
        attr_str(&file, "schema_version", &schema.schema_version)?;
        attr_str(&file, "generator", &generator())?;
        attr_str(&file, "recipe_sha256", &recipe.sha256)?;
        attr_num(&file, "seed", d.seed)?;
        attr_str(&file, "created_utc", &utc_now())?;
        attr_str(&file, "license", &d.license)?;
        attr_str(&file, "citation", &d.citation)?;
        attr_str(&file, "name", &d.name)?;
        attr_str(&file, "description", &d.description)?;
        attr_num(&file, "runs_total", recipe.runs)?;
        attr_num(&file, "runs_in_file", info.runs_in_file)?;
        attr_num(&file, "windows_per_run", recipe.windows_per_run() as u64)?;
        attr_num(
            &file,
            "window_length",
            recipe.file.signal.window_length as u64,
        )?;
        attr_num(&file, "window_hop", recipe.window_hop as u64)?;
        attr_num(&file, "settle_s", recipe.file.signal.settle_s)?;
        match info.shard {
            Some(s) => {
                attr_num(&file, "shard_index", s.index)?;
                attr_num(&file, "shard_count", s.count)?;
                attr_str(
                    &file,
                    "shard_rule",
                    &format!(
                        "runs r with r ≡ {} (mod {}), in increasing r; run_id labels are global, sample indices local",
                        s.index, s.count
                    ),
                )?;
            }
            None => {
                attr_num(&file, "shard_index", 0u64)?;
                attr_num(&file, "shard_count", 1u64)?;
                attr_str(&file, "shard_rule", "all runs, in increasing run_id")?;
            }
        }
        for (k, v) in &info.extra_attrs {
            attr_str(&file, k, v)?;
        }
        attr_num(&file, "complete", 0u8)?;
        write_str_dataset(&file, "recipe", &recipe.text)?;
        write_gearbox(&file.create_group("gearbox")?, &recipe.file.gearbox, recipe)?;
        let n_samples = (info.runs_in_file as usize)
            .checked_mul(recipe.windows_per_run())
            .ok_or_else(|| Error::input("dataset.runs", "too many samples"))?;
        Ok(Self {
            virtual_signals: None,
            out: out.to_path_buf(),
            tmp,
            file: Some(file),
            recipe: recipe.clone(),
            n_samples,
            written: 0,
            vibration: None,
            tach: None,
            features: Vec::new(),
            first: None,
            labels: Vec::new(),
            meta: Vec::new(),
            generation: Vec::new(),
        })
    }

    /// Store the signals as virtual datasets over shard files instead of writing them; the
    /// records pushed then carry no signal values. Call before the first push.
    pub fn set_virtual_signals(&mut self, v: VirtualSignals) {
        self.virtual_signals = Some(v);
    }

    /// Samples written so far.
    pub fn written(&self) -> usize {
        self.written
    }

    /// Total samples of the file.
    pub fn n_samples(&self) -> usize {
        self.n_samples
    }

    fn file(&self) -> &hdf5::File {
        self.file.as_ref().expect("file open until finish")
    }

    fn create_datasets(&mut self, rec: &RunRecord) -> Result<()> {
        let file = self.file().clone();
        let n = self.n_samples;
        let nch = rec.channel_names.len();
        let len = rec.length;
        let sig = file.create_group("signals")?;
        let (vib, tach) = match &self.virtual_signals {
            None => {
                let vib = sig
                    .new_dataset::<f32>()
                    .shape((n, nch, len))
                    .chunk((1, nch, len))
                    .shuffle()
                    .deflate(4)
                    .fletcher32()
                    .create("vibration")?;
                let tach = if rec.tach.is_some() {
                    Some(
                        sig.new_dataset::<f32>()
                            .shape((n, len))
                            .chunk((1, len))
                            .shuffle()
                            .deflate(4)
                            .fletcher32()
                            .create("tach")?,
                    )
                } else {
                    None
                };
                (vib, tach)
            }
            Some(v) => {
                use hdf5::{Hyperslab, Selection, SliceOrIndex};
                let w = v.windows_per_run;
                let count = v.shards.len();
                let full = |c: usize| SliceOrIndex::SliceCount {
                    start: 0,
                    step: 1,
                    count: c,
                    block: 1,
                };
                let runs_sel = |i: usize, runs: u64| SliceOrIndex::SliceCount {
                    start: i * w,
                    step: count * w,
                    count: runs as usize,
                    block: w,
                };
                let mut b = sig.new_dataset::<f32>().shape((n, nch, len));
                for (i, (path, runs)) in v.shards.iter().enumerate() {
                    let ns = *runs as usize * w;
                    b = b.virtual_map(
                        path.display().to_string(),
                        "signals/vibration",
                        (ns, nch, len),
                        Selection::All,
                        (n, nch, len),
                        Selection::Hyperslab(Hyperslab::from(vec![
                            runs_sel(i, *runs),
                            full(nch),
                            full(len),
                        ])),
                    );
                }
                let vib = b.create("vibration")?;
                let tach = if v.tach {
                    let mut b = sig.new_dataset::<f32>().shape((n, len));
                    for (i, (path, runs)) in v.shards.iter().enumerate() {
                        let ns = *runs as usize * w;
                        b = b.virtual_map(
                            path.display().to_string(),
                            "signals/tach",
                            (ns, len),
                            Selection::All,
                            (n, len),
                            Selection::Hyperslab(Hyperslab::from(vec![
                                runs_sel(i, *runs),
                                full(len),
                            ])),
                        );
                    }
                    Some(b.create("tach")?)
                } else {
                    None
                };
                attr_str(
                    &vib,
                    "virtual_sources",
                    &v.shards
                        .iter()
                        .map(|(p, _)| p.display().to_string())
                        .collect::<Vec<_>>()
                        .join(", "),
                )?;
                (vib, tach)
            }
        };
        attr_strs(&vib, "channels", &rec.channel_names)?;
        attr_strs(&vib, "units", &rec.channel_units)?;
        // 1 for a channel a rig can record (housing accelerometers), 0 for the paper's
        // rotating-frame virtual channel.
        let measurable: Vec<u8> = rec
            .channel_names
            .iter()
            .map(|c| u8::from(!c.ends_with("_virtual")))
            .collect();
        attr_nums(&vib, "measurable", &measurable)?;
        attr_num(&vib, "sampling_rate_hz", rec.sampling_rate_hz)?;
        attr_strs(&vib, "dims", &["sample", "channel", "time"])?;
        self.vibration = Some(vib);
        if let Some(t) = tach {
            attr_str(&t, "units", rec.tach_unit.as_deref().unwrap_or(""))?;
            attr_num(&t, "sampling_rate_hz", rec.sampling_rate_hz)?;
            self.tach = Some(t);
        }
        if !rec.features.is_empty() {
            let fg = file.create_group("features")?;
            for b in &rec.features {
                let nf = b.names.len().max(1);
                let rows = (65_536 / nf).clamp(1, n);
                let ds = fg
                    .new_dataset::<f32>()
                    .shape((n, b.names.len()))
                    .chunk((rows, nf))
                    .shuffle()
                    .deflate(4)
                    .fletcher32()
                    .create(b.name.as_str())?;
                attr_strs(&ds, "names", &b.names)?;
                attr_strs(&ds, "units", &b.units)?;
                attr_strs(&ds, "formula", &b.formulas)?;
                attr_strs(&ds, "reference", &b.references)?;
                let mut spec = b.clone();
                spec.values.clear();
                self.features.push((spec, ds));
            }
        }
        self.labels = rec
            .labels
            .iter()
            .map(|(k, c)| (k.clone(), Column::empty(c.dtype())))
            .collect();
        self.meta = rec
            .meta
            .iter()
            .map(|(k, c)| (k.clone(), Column::empty(c.dtype())))
            .collect();
        let mut first = rec.clone();
        first.vibration.clear();
        first.tach = None;
        self.first = Some(first);
        Ok(())
    }

    /// Append one run (its windows become the next samples).
    pub fn push(&mut self, rec: &RunRecord) -> Result<()> {
        if self.first.is_none() {
            self.create_datasets(rec)?;
        }
        let first = self.first.as_ref().expect("set above");
        let bad = |what: &str| {
            Err(Error::Numerical(format!(
                "run {}: {what} differs from the first run of the file",
                rec.run_id
            )))
        };
        if rec.channel_names != first.channel_names || rec.channel_units != first.channel_units {
            return bad("channel names/units");
        }
        if rec.length != first.length || rec.sampling_rate_hz != first.sampling_rate_hz {
            return bad("window length or sampling rate");
        }
        if rec.tach.is_some() != self.tach.is_some() {
            return bad("presence of a tach channel");
        }
        let a = self.written;
        let b = a + rec.n_windows;
        if b > self.n_samples {
            return Err(Error::Numerical(format!(
                "more samples than announced ({} > {})",
                b, self.n_samples
            )));
        }
        let nch = rec.channel_names.len();
        let len = rec.length;
        if self.virtual_signals.is_none() {
            let view = ndarray::ArrayView3::from_shape((rec.n_windows, nch, len), &rec.vibration)
                .map_err(|e| {
                Error::Numerical(format!("run {}: vibration shape: {e}", rec.run_id))
            })?;
            self.vibration
                .as_ref()
                .expect("created")
                .write_slice(view, (a..b, .., ..))?;
            if let (Some(ds), Some(t)) = (&self.tach, &rec.tach) {
                let view =
                    ndarray::ArrayView2::from_shape((rec.n_windows, len), t).map_err(|e| {
                        Error::Numerical(format!("run {}: tach shape: {e}", rec.run_id))
                    })?;
                ds.write_slice(view, (a..b, ..))?;
            }
        }
        if rec.features.len() != self.features.len() {
            return bad("set of feature groups");
        }
        for ((spec, ds), blk) in self.features.iter().zip(&rec.features) {
            if blk.name != spec.name || blk.names != spec.names {
                return bad(&format!("feature group '{}'", blk.name));
            }
            let view =
                ndarray::ArrayView2::from_shape((rec.n_windows, blk.names.len()), &blk.values)
                    .map_err(|e| Error::Numerical(format!("run {}: features: {e}", rec.run_id)))?;
            ds.write_slice(view, (a..b, ..))?;
        }
        if rec.labels.len() != self.labels.len() || rec.meta.len() != self.meta.len() {
            return bad("set of label/metadata columns");
        }
        for (dst, src) in self
            .labels
            .iter_mut()
            .zip(&rec.labels)
            .chain(self.meta.iter_mut().zip(&rec.meta))
        {
            if dst.0 != src.0 || src.1.len() != rec.n_windows {
                return Err(Error::Numerical(format!(
                    "run {}: column '{}' differs from the first run of the file",
                    rec.run_id, src.0
                )));
            }
            dst.1.extend(&src.1)?;
        }
        self.written = b;
        Ok(())
    }

    /// Write labels, metadata and splits, mark the file complete, close and rename it to the
    /// output path. Returns the splits built.
    pub fn finish(mut self) -> Result<Vec<SplitSet>> {
        if self.written != self.n_samples {
            return Err(Error::Numerical(format!(
                "only {} of {} samples were written",
                self.written, self.n_samples
            )));
        }
        let file = self.file.take().expect("open");
        let schema = LabelSchema::builtin();
        let lg = file.create_group("labels")?;
        for (name, col) in &self.labels {
            let ds = col.write(&lg, name)?;
            if let Some(f) = schema.field(name) {
                attr_str(&ds, "unit", &f.unit)?;
                attr_str(&ds, "description", &f.description)?;
                if !f.class_names.is_empty() {
                    attr_strs(&ds, "class_names", &f.class_names)?;
                }
            }
        }
        let mg = file.create_group("meta")?;
        for (name, col) in &self.meta {
            let ds = col.write(&mg, name)?;
            if let Some((_, unit, desc)) = META_DOCS.iter().find(|(n, _, _)| n == name) {
                attr_str(&ds, "unit", unit)?;
                attr_str(&ds, "description", desc)?;
            }
        }
        let runs = run_infos(&self.labels)?;
        let splits = build_splits(&self.recipe, &runs)?;
        write_splits(&file, &splits)?;
        for (name, value) in &self.generation {
            attr_num(&file, name, *value)?;
        }
        file.attr("complete")?.as_writer().write_scalar(&1u8)?;
        file.flush()?;
        drop(self.vibration.take());
        drop(self.tach.take());
        self.features.clear();
        file.close()?;
        std::fs::rename(&self.tmp.path, &self.out).map_err(|e| {
            Error::Io(std::io::Error::new(
                e.kind(),
                format!(
                    "cannot rename {} to {}: {e}",
                    self.tmp.path.display(),
                    self.out.display()
                ),
            ))
        })?;
        self.tmp.keep = true;
        Ok(splits)
    }
}

/// Group the label columns by run (runs are stored as consecutive samples).
pub fn run_infos(labels: &[(String, Column)]) -> Result<Vec<RunInfo>> {
    let col = |name: &str| {
        labels
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, c)| c)
            .ok_or_else(|| Error::Numerical(format!("label '{name}' missing")))
    };
    let run_id = col("run_id")?;
    let fc = col("fault_component")?;
    let sc = col("severity_class")?;
    let speed = col("speed_rpm")?;
    let unit = col("unit_id")?;
    let mut out: Vec<RunInfo> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for i in 0..run_id.len() {
        let r = run_id.get_f64(i) as u64;
        match out.last_mut() {
            Some(last) if last.run_id == r => last.n_windows += 1,
            _ => {
                if !seen.insert(r) {
                    return Err(Error::Numerical(format!(
                        "run {r}: its samples are not consecutive"
                    )));
                }
                out.push(RunInfo {
                    run_id: r,
                    first_sample: i as u64,
                    n_windows: 1,
                    fault_component: fc.get_f64(i) as i32,
                    severity_class: sc.get_f64(i) as i32,
                    speed_rpm: speed.get_f64(i),
                    unit_id: unit.get_f64(i) as i32,
                })
            }
        }
    }
    Ok(out)
}

fn write_splits(file: &hdf5::File, splits: &[SplitSet]) -> Result<()> {
    let sg = file.create_group("splits")?;
    for s in splits {
        let g = sg.create_group(&s.strategy)?;
        for (k, v) in &s.attrs {
            attr_str(&g, k, v)?;
        }
        for (part, idx) in [("train", &s.train), ("val", &s.val), ("test", &s.test)] {
            let mut b = g.new_dataset_builder();
            if !idx.is_empty() {
                b = b.fletcher32();
            }
            let ds = b.with_data(idx.as_slice()).create(part)?;
            attr_num(&ds, "n_runs", s.runs_in(part) as u64)?;
        }
    }
    Ok(())
}

fn write_gearbox(g: &hdf5::Group, s: &GearboxSection, recipe: &Recipe) -> Result<()> {
    let gb = &recipe.gearbox;
    attr_num(g, "planets", s.planets as u64)?;
    attr_num(g, "sun_teeth", s.sun.teeth)?;
    attr_num(g, "ring_teeth", s.ring.teeth)?;
    attr_num(g, "planet_teeth", s.planet.teeth)?;
    attr_nums(
        g,
        "teeth_sun_ring_planet",
        &[s.sun.teeth, s.ring.teeth, s.planet.teeth],
    )?;
    attr_nums(
        g,
        "planet_angles_deg",
        &gb.planet_angles
            .iter()
            .map(|a| a.to_degrees())
            .collect::<Vec<_>>(),
    )?;
    attr_num(g, "module_mm", s.module_mm)?;
    attr_num(g, "face_width_mm", s.face_width_mm)?;
    attr_num(
        g,
        "generation_pressure_angle_deg",
        s.generation_pressure_angle_deg,
    )?;
    attr_num(
        g,
        "mesh_pressure_angle_deg",
        gb.mesh_pressure_angle.to_degrees(),
    )?;
    attr_num(g, "youngs_modulus_pa", s.youngs_modulus_pa)?;
    attr_num(g, "poisson_ratio", s.poisson_ratio)?;
    attr_num(g, "damping_ratio", s.damping_ratio)?;
    attr_num(g, "transmission_error_um", s.transmission_error_um)?;
    attr_num(g, "units", recipe.units.len() as u64)?;
    let toml = toml::to_string(s).map_err(|e| Error::Numerical(format!("gearbox to TOML: {e}")))?;
    attr_str(g, "section_toml", &toml)?;
    attr_str(
        g,
        "note",
        "nominal gearbox of the recipe; per-unit values in /meta/unit_*, characteristic frequencies per sample in /meta/f_*",
    )?;
    Ok(())
}

/// The label columns of a run (schema order, `n` windows each): what the writer stores under
/// /labels, from the case and the run's severity. Also the labels of a case before it is
/// simulated (the Python package's `cases`), since none of them needs the simulation.
pub fn case_labels(
    case: &RunCase,
    severity: f64,
    n: usize,
    schema: &LabelSchema,
) -> Result<Vec<(String, Column)>> {
    let faulted = case.fault.is_some();
    let class = schema
        .severity_classes
        .classify(faulted, if faulted { severity } else { 0.0 }) as i32;
    let [q0, wc, q2, ang] = case.crack_mm_deg;
    let op = &case.operating;
    let profile = match op.speed_profile {
        SpeedProfileKind::Constant => 0,
        SpeedProfileKind::Ramp => 1,
        SpeedProfileKind::Sinusoidal => 2,
    };
    let mut labels = Vec::with_capacity(schema.fields.len());
    for f in &schema.fields {
        let i32c = |v: i32| Column::I32(vec![v; n]);
        let f64c = |v: f64| Column::F64(vec![v; n]);
        let col = match f.name.as_str() {
            "fault_component" => i32c(case.fault_component()),
            "planet_index" => i32c(case.planet_index()),
            "tooth_index" => i32c(case.tooth_index()),
            "q0_mm" => f64c(q0),
            "wc_ratio" => f64c(wc),
            "q2_mm" => f64c(q2),
            "angle_deg" => f64c(ang),
            "severity" => f64c(if faulted { severity } else { 0.0 }),
            "severity_class" => i32c(class),
            "speed_rpm" => f64c(op.speed_rpm),
            "torque_nm" => f64c(op.torque_nm),
            "speed_profile" => i32c(profile),
            "unit_id" => i32c(case.unit_id as i32),
            "run_id" => Column::U64(vec![case.run_id; n]),
            "window_index" => Column::I32((0..n as i32).collect()),
            other => {
                return Err(Error::Numerical(format!(
                    "label schema field '{other}' has no producer in the writer"
                )))
            }
        };
        if col.dtype() != f.dtype {
            return Err(Error::Numerical(format!(
                "label '{}' is produced as {} but the schema says {}",
                f.name,
                col.dtype().name(),
                f.dtype.name()
            )));
        }
        labels.push((f.name.clone(), col));
    }
    Ok(labels)
}
