//! `gearsynth._gearsynth`: the Rust core of the Python package (PyO3).
//!
//! This is glue only. Every function calls the same library code as the command line
//! (`gearsynth::cli::*` and `gearsynth::dataset`), so inputs are validated with the same
//! messages and outputs hold the same values. The Python layer (`python/gearsynth/__init__.py`)
//! turns paths, TOML strings and dicts into a (kind, text) pair, parses the JSON summaries and
//! documents the public functions; this module takes that pair and returns numpy arrays, dicts
//! and JSON text.
//!
//! Errors map to Python exceptions by the CLI's exit statuses: bad input (status 2) raises
//! `ValueError` with the CLI's message, a failed audit `gearsynth.AuditError`, an interrupt
//! `KeyboardInterrupt`, a numerical failure `RuntimeError`, I/O and HDF5 failures `OSError`.
//! The GIL is released during every computation.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{mpsc, Arc, Condvar, Mutex};
use std::time::Duration;

use gearsynth::cli;
use gearsynth::config::ConfigFile;
use gearsynth::dataset::column::Column;
use gearsynth::dataset::{produce_run, LabelSchema, Recipe, RunRecord, Shard};
use gearsynth::pipeline::PhysicsSource;
use gearsynth::Error;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

create_exception!(
    _gearsynth,
    AuditError,
    PyException,
    "A dataset file that was read but whose audit or verification failed (CLI exit status 3)."
);

/// The Python exception of a library error (module doc).
fn py_err(e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::Input(_) => PyValueError::new_err(msg),
        Error::AuditFailed(_) => AuditError::new_err(msg),
        Error::Interrupted(_) => PyKeyboardInterrupt::new_err(msg),
        Error::Numerical(_) => PyRuntimeError::new_err(msg),
        Error::Io(_) | Error::Hdf5(_) => PyOSError::new_err(msg),
    }
}

/// TOML text from a JSON document (a Python dict serialised by the Python layer). TOML has no
/// null, so a `None` value is refused naming its key.
fn toml_from_json(json: &str, what: &str) -> gearsynth::Result<String> {
    let v: serde_json::Value = serde_json::from_str(json)
        .map_err(|e| Error::input(what, format!("is not a valid mapping: {e}")))?;
    fn find_null(v: &serde_json::Value, path: &str) -> Option<String> {
        match v {
            serde_json::Value::Null => Some(path.to_string()),
            serde_json::Value::Object(m) => m.iter().find_map(|(k, x)| {
                find_null(
                    x,
                    &if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    },
                )
            }),
            serde_json::Value::Array(a) => a
                .iter()
                .enumerate()
                .find_map(|(i, x)| find_null(x, &format!("{path}[{i}]"))),
            _ => None,
        }
    }
    if let Some(key) = find_null(&v, "") {
        return Err(Error::input(
            key,
            "is None; TOML has no null: leave the key out for its default",
        ));
    }
    if !v.is_object() {
        return Err(Error::input(what, "must be a mapping of sections"));
    }
    let t: toml::Value = serde_json::from_value(v)
        .map_err(|e| Error::input(what, format!("cannot be written as TOML: {e}")))?;
    toml::to_string(&t).map_err(|e| Error::input(what, format!("cannot be written as TOML: {e}")))
}

/// Load a config given as (kind, text): kind `path` (a file), `toml` (TOML text) or `json` (a
/// dict serialised as JSON). Returns it with the source name used in messages.
fn load_config(kind: &str, text: &str) -> gearsynth::Result<(ConfigFile, String)> {
    match kind {
        "path" => Ok((ConfigFile::load(Path::new(text))?, text.to_string())),
        "toml" => Ok((
            ConfigFile::from_text(text, "<config string>")?,
            "<config string>".into(),
        )),
        "json" => {
            let t = toml_from_json(text, "config")?;
            Ok((
                ConfigFile::from_text(&t, "<config dict>")?,
                "<config dict>".into(),
            ))
        }
        other => Err(Error::input("config", format!("unknown kind {other:?}"))),
    }
}

/// Load a recipe given as (kind, text), as [`load_config`]; with `seed`, its `dataset.seed`
/// replaced ([`Recipe::with_seed`]).
fn load_recipe(kind: &str, text: &str, seed: Option<u64>) -> gearsynth::Result<Recipe> {
    let r = match kind {
        "path" => Recipe::load(Path::new(text))?,
        "toml" => Recipe::parse(text, "<recipe string>")?,
        "json" => Recipe::parse(&toml_from_json(text, "recipe")?, "<recipe dict>")?,
        other => return Err(Error::input("recipe", format!("unknown kind {other:?}"))),
    };
    match seed {
        Some(s) => r.with_seed(s),
        None => Ok(r),
    }
}

fn to_json(v: &impl serde::Serialize) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| PyRuntimeError::new_err(format!("JSON: {e}")))
}

/// Rows of equal length as a 2-D array (rows × n).
fn rows<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    rows: &[Vec<T>],
) -> PyResult<Bound<'py, PyAny>> {
    let n = rows.first().map_or(0, |r| r.len());
    let flat: Vec<T> = rows.iter().flatten().copied().collect();
    let a = Array2::from_shape_vec((rows.len(), n), flat)
        .map_err(|e| PyRuntimeError::new_err(format!("shape: {e}")))?;
    Ok(a.into_pyarray(py).into_any())
}

/// Feature groups as {group: {"names", "units", "formulas", "references", "values"}}.
fn feature_dict<'py>(
    py: Python<'py>,
    groups: impl Iterator<Item = (&'py str, FeatureMeta<'py>, Vec<f32>)>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, meta, values) in groups {
        let g = PyDict::new(py);
        g.set_item("names", meta.names)?;
        g.set_item("units", meta.units)?;
        g.set_item("formulas", meta.formulas)?;
        g.set_item("references", meta.references)?;
        g.set_item("values", PyArray1::from_vec(py, values))?;
        d.set_item(name, g)?;
    }
    Ok(d)
}

struct FeatureMeta<'a> {
    names: &'a [String],
    units: &'a [String],
    formulas: &'a [String],
    references: &'a [String],
}

/// `stiffness(kind, text, fault, samples_per_cycle)` → (summary JSON, curves dict).
#[pyfunction]
#[pyo3(signature = (kind, text, fault, samples_per_cycle))]
fn stiffness<'py>(
    py: Python<'py>,
    kind: &str,
    text: &str,
    fault: &str,
    samples_per_cycle: u32,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let (report, curves) = py
        .detach(|| -> gearsynth::Result<_> {
            cli::stiffness::check_samples_per_cycle(samples_per_cycle)?;
            let (cfg, source) = load_config(kind, text)?;
            let r = cli::stiffness::compute_from(&cfg, &source, fault)?;
            let c = r.curves(samples_per_cycle);
            Ok((r.json(), c))
        })
        .map_err(py_err)?;
    let d = PyDict::new(py);
    for (k, v) in [
        ("sun_angle_deg", curves.sun_angle_deg),
        ("h", curves.h),
        ("sun_planet_healthy", curves.sun_planet_healthy),
        ("sun_planet_faulted", curves.sun_planet_faulted),
        ("ring_planet_healthy", curves.ring_planet_healthy),
        ("ring_planet_faulted", curves.ring_planet_faulted),
    ] {
        d.set_item(k, PyArray1::from_vec(py, v))?;
    }
    Ok((to_json(&report)?, d))
}

/// `modes(kind, text)` → the JSON of `gearsynth modes --json`.
#[pyfunction]
fn modes(py: Python<'_>, kind: &str, text: &str) -> PyResult<String> {
    let out = py
        .detach(|| -> gearsynth::Result<_> {
            let (cfg, source) = load_config(kind, text)?;
            cli::modes::compute_from(&cfg, &source)
        })
        .map_err(py_err)?;
    to_json(&out)
}

/// `simulate(...)` → dict of arrays (the layout of `gearsynth simulate --out`, in f64) and,
/// with sensors, the channels and features. With `out`, also writes the CLI's HDF5 file.
#[pyfunction]
#[pyo3(signature = (kind, text, fault, duration, sensors, seed, oversampling, integrator, out, force))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    kind: &str,
    text: &str,
    fault: &str,
    duration: Option<f64>,
    sensors: bool,
    seed: u64,
    oversampling: usize,
    integrator: Option<String>,
    out: Option<String>,
    force: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let (prepared, run) = py
        .detach(|| -> gearsynth::Result<_> {
            let (cfg, source) = load_config(kind, text)?;
            let request = cli::simulate::SimulateRequest {
                fault: fault.to_string(),
                duration,
                oversampling,
                integrator,
                sensors,
                seed,
            };
            let prepared = request.prepare(&cfg, &source)?;
            if let Some(o) = &out {
                let protected: Vec<&Path> = if kind == "path" {
                    vec![Path::new(text)]
                } else {
                    vec![]
                };
                gearsynth::outfile::check_outputs(
                    &[gearsynth::outfile::Output {
                        flag: "--out",
                        path: Path::new(o),
                    }],
                    &protected,
                    force,
                )?;
            }
            let run = prepared.run()?;
            if let Some(o) = &out {
                gearsynth::outfile::write_atomic("--out", Path::new(o), |tmp| {
                    prepared.write_h5(tmp, &run)
                })?;
            }
            Ok((prepared, run))
        })
        .map_err(py_err)?;
    let r = &run.res;
    let d = PyDict::new(py);
    d.set_item("fault", fault)?;
    d.set_item("sampling_rate_hz", r.sampling_rate_hz)?;
    d.set_item("t0_s", r.t0)?;
    d.set_item("speed_rpm", prepared.operating.speed_rpm)?;
    d.set_item("torque_nm", prepared.operating.torque_nm)?;
    d.set_item("mesh_frequency_hz", r.kinematics.f_m)?;
    d.set_item("kinematics_json", to_json(&r.kinematics)?)?;
    d.set_item("integrator_json", to_json(&r.stats)?)?;
    d.set_item("wall_time_s", run.wall_time_s)?;
    d.set_item("dof_names", PyList::new(py, &r.dof_names)?)?;
    d.set_item("mesh_names", PyList::new(py, &r.mesh_names)?)?;
    d.set_item("displacement", rows(py, &r.displacement)?)?;
    d.set_item("velocity", rows(py, &r.velocity)?)?;
    d.set_item("acceleration", rows(py, &r.acceleration)?)?;
    d.set_item("mesh_force", rows(py, &r.mesh_force)?)?;
    d.set_item("mesh_stiffness", rows(py, &r.mesh_stiffness)?)?;
    d.set_item("sun_angle", PyArray1::from_slice(py, &r.sun_angle))?;
    d.set_item("carrier_angle", PyArray1::from_slice(py, &r.carrier_angle))?;
    if let Some(s) = &run.sensed {
        let m = &s.measurement;
        let sd = PyDict::new(py);
        sd.set_item("channels", PyList::new(py, &m.channel_names)?)?;
        sd.set_item("units", PyList::new(py, &m.units)?)?;
        sd.set_item("snr_db", PyList::new(py, &m.snr_db)?)?;
        sd.set_item("sampling_rate_hz", m.sampling_rate_hz)?;
        sd.set_item("vibration", rows(py, &m.channels)?)?;
        match &m.tach {
            Some(t) => sd.set_item("tach", PyArray1::from_slice(py, t))?,
            None => sd.set_item("tach", py.None())?,
        }
        d.set_item("sensors", sd)?;
        let groups = s.features.iter().map(|g| {
            (
                g.name.as_str(),
                FeatureMeta {
                    names: &g.names,
                    units: &g.units,
                    formulas: &g.formulas,
                    references: &g.references,
                },
                g.values.clone(),
            )
        });
        d.set_item("features", feature_dict(py, groups)?)?;
    } else {
        d.set_item("sensors", py.None())?;
        d.set_item("features", py.None())?;
    }
    Ok(d)
}

/// Run `work` on a worker thread while this (Python) thread waits without the GIL, checking
/// for signals every 50 ms: a Ctrl-C sets `interrupt` (which the work polls) and its
/// `KeyboardInterrupt` is raised once the work has stopped.
fn run_interruptible<T: Send>(
    py: Python<'_>,
    interrupt: &AtomicBool,
    work: impl FnOnce() -> gearsynth::Result<T> + Send,
) -> PyResult<T> {
    let mut signal_err: Option<PyErr> = None;
    let result = std::thread::scope(|s| {
        let h = s.spawn(work);
        loop {
            let finished = py.detach(|| {
                std::thread::sleep(Duration::from_millis(50));
                h.is_finished()
            });
            if finished {
                break;
            }
            if signal_err.is_none() {
                if let Err(e) = py.check_signals() {
                    interrupt.store(true, Ordering::SeqCst);
                    signal_err = Some(e);
                }
            }
        }
        h.join()
    });
    if let Some(e) = signal_err {
        return Err(e);
    }
    match result {
        Ok(r) => r.map_err(py_err),
        Err(_) => Err(PyRuntimeError::new_err("generation thread panicked")),
    }
}

/// `generate(kind, text, out, threads, shard, force, seed, progress)` → summary JSON. The
/// progress callable gets (samples written, samples total) after each run; an exception in it
/// stops the generation (no file is left) and is raised.
#[pyfunction]
#[pyo3(signature = (kind, text, out, threads, shard, force, seed, progress))]
#[allow(clippy::too_many_arguments)]
fn generate(
    py: Python<'_>,
    kind: &str,
    text: &str,
    out: &str,
    threads: Option<usize>,
    shard: Option<String>,
    force: bool,
    seed: Option<u64>,
    progress: Option<Py<PyAny>>,
) -> PyResult<String> {
    let recipe = py
        .detach(|| load_recipe(kind, text, seed))
        .map_err(py_err)?;
    let interrupt = AtomicBool::new(false);
    let callback_err: Mutex<Option<PyErr>> = Mutex::new(None);
    let report = |done: u64, total: u64| {
        if let Some(cb) = &progress {
            Python::attach(|py| {
                if let Err(e) = cb.bind(py).call1((done, total)) {
                    interrupt.store(true, Ordering::SeqCst);
                    let mut slot = callback_err.lock().unwrap_or_else(|p| p.into_inner());
                    slot.get_or_insert(e);
                }
            });
        }
    };
    let recipe_path = (kind == "path").then(|| Path::new(text));
    let out_path = Path::new(out);
    let res = run_interruptible(py, &interrupt, || {
        cli::generate::generate_file(
            &recipe,
            &cli::generate::FileRequest {
                recipe_path,
                out: out_path,
                threads,
                shard: shard.as_deref(),
                force,
            },
            Some(&report),
            Some(&interrupt),
        )
    });
    if let Some(e) = callback_err
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .take()
    {
        return Err(e);
    }
    let (summary, shard) = res?;
    let v = serde_json::json!({
        "out": out,
        "runs": summary.runs,
        "samples": summary.samples,
        "shard": shard.map(|s| format!("{}/{}", s.index, s.count)),
        "splits": summary
            .splits
            .iter()
            .map(|s| serde_json::json!({
                "strategy": s.strategy,
                "runs": {"train": s.n_runs[0], "val": s.n_runs[1], "test": s.n_runs[2]},
                "samples": {"train": s.train.len(), "val": s.val.len(), "test": s.test.len()},
            }))
            .collect::<Vec<_>>(),
    });
    to_json(&v)
}

/// `inspect(path, verify)` → (the JSON of `gearsynth inspect --json [--verify]`, problems).
#[pyfunction]
fn inspect(py: Python<'_>, path: &str, verify: bool) -> PyResult<(String, Vec<String>)> {
    let (v, problems) = py
        .detach(|| cli::inspect::report_json(Path::new(path), verify))
        .map_err(py_err)?;
    Ok((to_json(&v)?, problems))
}

/// `card(path, baselines)` → (Markdown, problems): the dataset card of `gearsynth inspect
/// --card --baselines ...` and the audit's problems (empty when the audit passes).
#[pyfunction]
fn card(py: Python<'_>, path: &str, baselines: Vec<String>) -> PyResult<(String, Vec<String>)> {
    let baselines: Vec<std::path::PathBuf> = baselines.into_iter().map(Into::into).collect();
    let (text, report) = py
        .detach(|| gearsynth::dataset::card::render_card(Path::new(path), &baselines))
        .map_err(py_err)?;
    Ok((text, report.problems))
}

/// `cases(kind, text, seed, runs)` → {label: array over `runs`}: the labels of those runs of
/// the recipe (schema order, `window_index` left out) without simulating them. The severity
/// comes from the mesh-stiffness tables alone, exactly as in the file.
#[pyfunction]
fn cases<'py>(
    py: Python<'py>,
    kind: &str,
    text: &str,
    seed: Option<u64>,
    runs: Vec<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let cols = py
        .detach(|| -> gearsynth::Result<Vec<(String, Column)>> {
            let recipe = load_recipe(kind, text, seed)?;
            let schema = LabelSchema::builtin();
            let mut cols: Vec<(String, Column)> = Vec::new();
            for &run in &runs {
                let case = recipe.sample_run(run)?;
                let healthy = gearsynth::stiffness::fault_tables(&case.gearbox, None)?;
                let tables =
                    gearsynth::stiffness::fault_tables(&case.gearbox, case.fault.as_ref())?;
                let sev = gearsynth::pipeline::severity(&healthy, &tables, case.fault.as_ref());
                let labels = gearsynth::dataset::writer::case_labels(&case, sev, 1, schema)?;
                if cols.is_empty() {
                    cols = labels
                        .iter()
                        .map(|(k, c)| (k.clone(), Column::empty(c.dtype())))
                        .collect();
                }
                for ((_, all), (_, one)) in cols.iter_mut().zip(&labels) {
                    all.extend(one)?;
                }
            }
            Ok(cols)
        })
        .map_err(py_err)?;
    let d = PyDict::new(py);
    for (name, col) in cols {
        if name == "window_index" {
            continue;
        }
        match col {
            Column::I32(v) => d.set_item(name, PyArray1::from_vec(py, v))?,
            Column::U64(v) => d.set_item(name, PyArray1::from_vec(py, v))?,
            Column::F64(v) => d.set_item(name, PyArray1::from_vec(py, v))?,
        }
    }
    Ok(d)
}

/// Label and metadata value `i` of a column as a Python int or float.
fn column_value<'py>(py: Python<'py>, c: &Column, i: usize) -> PyResult<Bound<'py, PyAny>> {
    Ok(match c {
        Column::I32(v) => v[i].into_pyobject(py)?.into_any(),
        Column::U64(v) => v[i].into_pyobject(py)?.into_any(),
        Column::F64(v) => v[i].into_pyobject(py)?.into_any(),
    })
}

/// What the producer threads of a [`Stream`] share.
struct Shared {
    recipe: Arc<Recipe>,
    source: Arc<PhysicsSource>,
    /// The runs of the stream, in order.
    runs: Vec<u64>,
    /// Next position of `runs` to claim.
    claim: AtomicUsize,
    /// Runs handed to the consumer; a worker starts position k only while
    /// k < consumed + max_ahead, so memory is bounded by a few runs per thread.
    consumed: Mutex<usize>,
    cv: Condvar,
    cancel: AtomicBool,
    max_ahead: usize,
}

/// Background threads that compute the runs of a [`Stream`] ahead of the consumer (the
/// scheme of `gearsynth::dataset::generate`: claim in order, bounded look-ahead, reorder
/// buffer), so that generation overlaps whatever Python does with the samples.
struct Producer {
    shared: Arc<Shared>,
    rx: Mutex<mpsc::Receiver<(usize, gearsynth::Result<RunRecord>)>>,
    pending: BTreeMap<usize, gearsynth::Result<RunRecord>>,
    next: usize,
}

impl Producer {
    fn start(shared: Arc<Shared>, threads: usize) -> PyResult<Self> {
        let (tx, rx) = mpsc::channel();
        for i in 0..threads.min(shared.runs.len()).max(1) {
            let (tx, sh) = (tx.clone(), shared.clone());
            std::thread::Builder::new()
                .name(format!("gearsynth-stream-{i}"))
                .spawn(move || worker(&sh, &tx))
                .map_err(|e| PyRuntimeError::new_err(format!("cannot start a thread: {e}")))?;
        }
        Ok(Self {
            shared,
            rx: Mutex::new(rx),
            pending: BTreeMap::new(),
            next: 0,
        })
    }

    /// The next run in order (`None` at the end), waiting without the GIL and raising
    /// `KeyboardInterrupt` on Ctrl-C.
    fn next_run(&mut self, py: Python<'_>) -> PyResult<Option<RunRecord>> {
        if self.next >= self.shared.runs.len() {
            return Ok(None);
        }
        loop {
            if let Some(r) = self.pending.remove(&self.next) {
                self.next += 1;
                *self
                    .shared
                    .consumed
                    .lock()
                    .unwrap_or_else(|p| p.into_inner()) = self.next;
                self.shared.cv.notify_all();
                return r.map(Some).map_err(py_err);
            }
            let rx = &self.rx;
            let got = py.detach(|| {
                rx.lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .recv_timeout(Duration::from_millis(50))
            });
            match got {
                Ok((k, r)) => {
                    self.pending.insert(k, r);
                }
                Err(mpsc::RecvTimeoutError::Timeout) => py.check_signals()?,
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(PyRuntimeError::new_err(
                        "the stream's worker threads stopped before every run was made",
                    ))
                }
            }
        }
    }
}

impl Drop for Producer {
    fn drop(&mut self) {
        // Workers finish the run they are on and exit (their sends then fail).
        self.shared.cancel.store(true, Ordering::SeqCst);
        let _g = self.shared.consumed.lock();
        self.shared.cv.notify_all();
    }
}

fn worker(sh: &Shared, tx: &mpsc::Sender<(usize, gearsynth::Result<RunRecord>)>) {
    let schema = LabelSchema::builtin();
    loop {
        let k = sh.claim.fetch_add(1, Ordering::SeqCst);
        if k >= sh.runs.len() || sh.cancel.load(Ordering::SeqCst) {
            return;
        }
        {
            let mut c = sh.consumed.lock().unwrap_or_else(|p| p.into_inner());
            while k >= *c + sh.max_ahead && !sh.cancel.load(Ordering::SeqCst) {
                c = sh.cv.wait(c).unwrap_or_else(|p| p.into_inner());
            }
        }
        if sh.cancel.load(Ordering::SeqCst) {
            return;
        }
        let rec = produce_run(&sh.recipe, sh.source.as_ref(), schema, sh.runs[k]);
        if tx.send((k, rec)).is_err() {
            return;
        }
    }
}

/// Labelled windows of a recipe, in file order, computed on demand (see the Python docstring
/// of `gearsynth.Stream`). The producer threads start at the first item, not at construction
/// (a stream made before a fork, e.g. by a DataLoader, has no threads to lose).
#[pyclass(module = "gearsynth._gearsynth")]
struct Stream {
    shared: Arc<Shared>,
    threads: usize,
    producer: Option<Producer>,
    /// The run being yielded and its next window.
    current: Option<RunRecord>,
    window: usize,
    /// Set after an error: the stream ends.
    failed: bool,
    /// Description of the channels, features and labels (JSON), from the first run computed.
    info: Option<String>,
}

impl Stream {
    /// Make `current` a run with windows left, unless the stream is at its end.
    fn fill(&mut self, py: Python<'_>) -> PyResult<()> {
        if self.current.is_some() || self.failed {
            return Ok(());
        }
        if self.producer.is_none() {
            self.producer = Some(Producer::start(self.shared.clone(), self.threads)?);
        }
        let p = self.producer.as_mut().expect("started above");
        match p.next_run(py) {
            Ok(r) => self.current = r,
            Err(e) => {
                if !e.is_instance_of::<PyKeyboardInterrupt>(py) {
                    self.failed = true;
                    self.producer = None;
                }
                return Err(e);
            }
        }
        self.window = 0;
        if self.info.is_none() {
            if let Some(rec) = &self.current {
                self.info = Some(describe(rec)?);
            }
        }
        Ok(())
    }
}

/// Channels, units, sampling rate, window length, features and labels of a run, as JSON.
fn describe(rec: &RunRecord) -> PyResult<String> {
    let schema = LabelSchema::builtin();
    let features: Vec<serde_json::Value> = rec
        .features
        .iter()
        .map(|b| {
            serde_json::json!({
                "name": b.name, "names": b.names, "units": b.units,
                "formulas": b.formulas, "references": b.references,
            })
        })
        .collect();
    let labels: Vec<serde_json::Value> = schema
        .fields
        .iter()
        .map(|f| {
            serde_json::json!({
                "name": f.name, "dtype": f.dtype.name(), "unit": f.unit,
                "class_names": f.class_names, "description": f.description,
            })
        })
        .collect();
    to_json(&serde_json::json!({
        "channels": rec.channel_names,
        "units": rec.channel_units,
        "tach_unit": rec.tach_unit,
        "sampling_rate_hz": rec.sampling_rate_hz,
        "window_length": rec.length,
        "windows_per_run": rec.n_windows,
        "features": features,
        "labels": labels,
        "meta": rec.meta.iter().map(|(k, _)| k).collect::<Vec<_>>(),
    }))
}

#[pymethods]
impl Stream {
    #[new]
    #[pyo3(signature = (kind, text, seed, start_run, stop_run, shard, threads, runs))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        kind: &str,
        text: &str,
        seed: Option<u64>,
        start_run: u64,
        stop_run: Option<u64>,
        shard: Option<String>,
        threads: usize,
        runs: Option<Vec<u64>>,
    ) -> PyResult<Self> {
        let recipe = py
            .detach(|| load_recipe(kind, text, seed))
            .map_err(py_err)?;
        let source = PhysicsSource::new(&recipe).map_err(py_err)?;
        let stop = stop_run.unwrap_or(recipe.runs);
        if stop < start_run {
            return Err(py_err(Error::input(
                "stop_run",
                format!("must be >= start_run = {start_run}, got {stop}"),
            )));
        }
        if !(1..=1024).contains(&threads) {
            return Err(py_err(Error::input(
                "threads",
                format!("must be in [1, 1024], got {threads}"),
            )));
        }
        let shard = shard
            .as_deref()
            .map(Shard::parse)
            .transpose()
            .map_err(py_err)?
            .unwrap_or(Shard { index: 0, count: 1 });
        // An explicit list (any order, e.g. a curriculum) or the range; the shard filters both.
        let runs: Vec<u64> = runs
            .unwrap_or_else(|| (start_run..stop).collect())
            .into_iter()
            .filter(|r| r % shard.count == shard.index)
            .collect();
        Ok(Self {
            shared: Arc::new(Shared {
                recipe: Arc::new(recipe),
                source: Arc::new(source),
                runs,
                claim: AtomicUsize::new(0),
                consumed: Mutex::new(0),
                cv: Condvar::new(),
                cancel: AtomicBool::new(false),
                max_ahead: 2 * threads,
            }),
            threads,
            producer: None,
            current: None,
            window: 0,
            failed: false,
            info: None,
        })
    }

    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__<'py>(&mut self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.fill(py)?;
        let Some(rec) = &self.current else {
            return Ok(None);
        };
        let w = self.window;
        let (nch, len) = (rec.channel_names.len(), rec.length);
        let d = PyDict::new(py);
        d.set_item("run_id", rec.run_id)?;
        d.set_item("window_index", w)?;
        d.set_item("sample_index", rec.run_id * rec.n_windows as u64 + w as u64)?;
        let vib = rec.vibration[w * nch * len..(w + 1) * nch * len].to_vec();
        let vib = Array2::from_shape_vec((nch, len), vib)
            .map_err(|e| PyRuntimeError::new_err(format!("shape: {e}")))?;
        d.set_item("vibration", vib.into_pyarray(py))?;
        match &rec.tach {
            Some(t) => d.set_item(
                "tach",
                Array1::from(t[w * len..(w + 1) * len].to_vec()).into_pyarray(py),
            )?,
            None => d.set_item("tach", py.None())?,
        }
        let labels = PyDict::new(py);
        for (name, col) in &rec.labels {
            labels.set_item(name, column_value(py, col, w)?)?;
        }
        d.set_item("labels", labels)?;
        let meta = PyDict::new(py);
        for (name, col) in &rec.meta {
            meta.set_item(name, column_value(py, col, w)?)?;
        }
        d.set_item("meta", meta)?;
        let feats = PyDict::new(py);
        for b in &rec.features {
            let k = b.names.len();
            feats.set_item(
                &b.name,
                PyArray1::from_slice(py, &b.values[w * k..(w + 1) * k]),
            )?;
        }
        d.set_item("features", feats)?;
        self.window += 1;
        if self.window == rec.n_windows {
            self.current = None;
            self.window = 0;
        }
        Ok(Some(d))
    }

    /// Samples this stream yields in all (runs × windows_per_run).
    fn __len__(&self) -> usize {
        self.shared.runs.len() * self.shared.recipe.file.signal.windows_per_run
    }

    /// Runs this stream yields in all.
    #[getter]
    fn runs(&self) -> u64 {
        self.shared.runs.len() as u64
    }

    /// The recipe's `dataset.runs` (the runs of the file that `generate` writes).
    #[getter]
    fn dataset_runs(&self) -> u64 {
        self.shared.recipe.runs
    }

    /// Run ids not yet handed out (some may be computing already).
    #[getter]
    fn pending_runs(&self) -> Vec<u64> {
        let next = self.producer.as_ref().map_or(0, |p| p.next);
        self.shared.runs[next..].to_vec()
    }

    /// The recipe text the stream follows (with the seed override applied).
    #[getter]
    fn recipe_text(&self) -> String {
        self.shared.recipe.text.clone()
    }

    /// Master seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.shared.recipe.file.dataset.seed
    }

    /// Channel names, units, sampling rate, window length and feature descriptions, as JSON
    /// (computes the first run when none has been computed).
    fn info_json(&mut self, py: Python<'_>) -> PyResult<String> {
        self.fill(py)?;
        self.info
            .clone()
            .ok_or_else(|| PyRuntimeError::new_err("the stream has no runs"))
    }
}

/// The Rust core of the `gearsynth` Python package.
#[pymodule]
fn _gearsynth(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("AuditError", m.py().get_type::<AuditError>())?;
    m.add_function(wrap_pyfunction!(stiffness, m)?)?;
    m.add_function(wrap_pyfunction!(modes, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(generate, m)?)?;
    m.add_function(wrap_pyfunction!(inspect, m)?)?;
    m.add_function(wrap_pyfunction!(card, m)?)?;
    m.add_function(wrap_pyfunction!(cases, m)?)?;
    m.add_class::<Stream>()?;
    Ok(())
}
