//! Merge shards (`generate --shard I/N`) into one file in global run order.
//!
//! Global run r lives in shard r mod N at local position r div N. The merged file has the same
//! signals, features, labels and metadata as an unsharded `generate` of the same recipe, and
//! the splits are rebuilt over all runs (they are a deterministic function of seed, recipe and
//! run labels, so they match the unsharded file too).
//!
//! With `virtual_signals`, `/signals/vibration` (and `/signals/tach`) become HDF5 virtual
//! datasets (HDF5 ≥ 1.10) that map each shard's samples with one strided hyperslab
//! (start I·w, stride N·w, block w, w = windows per run) — no signal bytes are copied, and the
//! shards must stay where they are (absolute paths are recorded). Labels, metadata, features
//! and splits are always copied.

use std::path::{Path, PathBuf};

use crate::dataset::column::Column;
use crate::dataset::h5::{
    opt_attr_str, read_attr_num, read_attr_str, read_attr_strs, read_str_dataset,
};
use crate::dataset::recipe::Recipe;
use crate::dataset::schema::LabelSchema;
use crate::dataset::writer::{DatasetWriter, FeatureBlock, FileInfo, RunRecord, VirtualSignals};
use crate::error::{Error, InputError, Result};

/// Summary of a merge.
#[derive(Debug, Clone)]
pub struct MergeSummary {
    /// Runs in the merged file.
    pub runs: u64,
    /// Samples in the merged file.
    pub samples: u64,
    /// Whether the signals are virtual.
    pub virtual_signals: bool,
}

struct ShardFile {
    path: PathBuf,
    file: hdf5::File,
    index: u64,
    runs: u64,
    labels: Vec<(String, Column)>,
    meta: Vec<(String, Column)>,
    features: Vec<(FeatureBlock, hdf5::Dataset)>,
}

fn input_err(path: &Path, problem: impl Into<String>) -> Error {
    Error::Input(InputError::new("SHARD", problem).in_file(path.display().to_string()))
}

fn read_err(path: &Path, e: hdf5::Error) -> Error {
    input_err(path, format!("cannot read: {e}"))
}

fn read_columns(group: &hdf5::Group, order: &[String]) -> Result<Vec<(String, Column)>> {
    let mut names = group.member_names()?;
    // Schema order first (labels), then the rest alphabetically.
    names.sort_by_key(|n| {
        (
            order.iter().position(|o| o == n).unwrap_or(usize::MAX),
            n.clone(),
        )
    });
    names
        .into_iter()
        .map(|n| {
            let ds = group.dataset(&n)?;
            Ok((n, Column::read_native(&ds)?))
        })
        .collect()
}

/// Merge `inputs` (every shard of one recipe, in any order) into `out`.
pub fn merge(inputs: &[PathBuf], out: &Path, virtual_signals: bool) -> Result<MergeSummary> {
    if inputs.is_empty() {
        return Err(Error::input("SHARD", "no input files given"));
    }
    // The output must be none of the shards (through any path or link): a virtual merge over
    // itself would point at itself, a copy would replace a shard being read.
    for p in inputs {
        if crate::outfile::same_file(out, p) {
            return Err(Error::input(
                "--out",
                format!(
                    "{} is also an input ({}): choose another output path",
                    out.display(),
                    p.display()
                ),
            ));
        }
    }
    crate::dataset::writer::prepare_output(out)?;
    let schema = LabelSchema::builtin();
    let label_order: Vec<String> = schema.fields.iter().map(|f| f.name.clone()).collect();
    let mut shards = Vec::new();
    let mut recipe: Option<Recipe> = None;
    let mut generator: Option<String> = None;
    let mut count = 0;
    for p in inputs {
        let file = hdf5::File::open(p).map_err(|e| input_err(p, format!("cannot open: {e}")))?;
        let complete: u8 = read_attr_num(&file, "complete").unwrap_or(0);
        if complete != 1 {
            return Err(input_err(
                p,
                "not a complete gearsynth file (attribute complete != 1)",
            ));
        }
        // Shards of one recipe from different generator versions hold different physics
        // (0.1.0 aliased accelerations and mesh forces): never join them.
        let gen = read_attr_str(&file, "generator").unwrap_or_default();
        match &generator {
            None => generator = Some(gen),
            Some(g0) if *g0 != gen => {
                return Err(input_err(
                    p,
                    format!(
                        "generator '{gen}' differs from the first shard's '{g0}': regenerate all \
                         shards with one gearsynth version"
                    ),
                ));
            }
            Some(_) => {}
        }
        let text = read_str_dataset(&file, "recipe")?;
        let r = Recipe::parse_stored(&text, &p.display().to_string())?;
        let index: u64 = read_attr_num(&file, "shard_index")?;
        let n: u64 = read_attr_num(&file, "shard_count")?;
        let runs: u64 = read_attr_num(&file, "runs_in_file")?;
        match &recipe {
            None => {
                count = n;
                recipe = Some(r);
            }
            Some(r0) => {
                if r0.sha256 != r.sha256 {
                    return Err(input_err(
                        p,
                        format!(
                            "recipe_sha256 {} differs from the first shard's {}: shards of different recipes",
                            r.sha256, r0.sha256
                        ),
                    ));
                }
                if n != count {
                    return Err(input_err(
                        p,
                        format!("shard_count {n} differs from the first shard's {count}"),
                    ));
                }
            }
        }
        let labels = read_columns(&file.group("labels")?, &label_order)?;
        let meta = read_columns(&file.group("meta")?, &[])?;
        let mut features = Vec::new();
        if let Ok(fg) = file.group("features") {
            let mut names = fg.member_names()?;
            names.sort();
            for name in names {
                let ds = fg.dataset(&name)?;
                features.push((
                    FeatureBlock {
                        name: name.clone(),
                        names: read_attr_strs(&ds, "names")?,
                        units: read_attr_strs(&ds, "units")?,
                        formulas: read_attr_strs(&ds, "formula")?,
                        references: read_attr_strs(&ds, "reference")?,
                        values: vec![],
                    },
                    ds,
                ));
            }
        }
        shards.push(ShardFile {
            path: p.clone(),
            file,
            index,
            runs,
            labels,
            meta,
            features,
        });
    }
    let recipe = recipe.expect("at least one input");
    shards.sort_by_key(|s| s.index);
    for (i, s) in shards.iter().enumerate() {
        if s.index != i as u64 {
            return Err(input_err(
                &s.path,
                format!(
                    "shards must be exactly 0..{count} once each; found shard {} where {i} was expected",
                    s.index
                ),
            ));
        }
    }
    if shards.len() as u64 != count {
        return Err(Error::input(
            "SHARD",
            format!(
                "shard_count is {count} but {} files were given",
                shards.len()
            ),
        ));
    }
    let total_runs: u64 = shards.iter().map(|s| s.runs).sum();
    if total_runs != recipe.runs {
        return Err(Error::input(
            "SHARD",
            format!(
                "the shards hold {total_runs} runs, the recipe {}",
                recipe.runs
            ),
        ));
    }
    let wpr = recipe.windows_per_run();
    let sources = inputs
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let werr = |e: Error| crate::outfile::write_error("--out", out, e);
    let mut writer = DatasetWriter::create(
        out,
        FileInfo {
            recipe: &recipe,
            shard: None,
            runs_in_file: total_runs,
            extra_attrs: vec![
                ("merged_from".into(), sources),
                (
                    "signals_storage".into(),
                    if virtual_signals { "virtual" } else { "copied" }.into(),
                ),
            ],
        },
    )
    .map_err(werr)?;
    let vib0 = shards[0].file.dataset("signals/vibration")?;
    let shape = vib0.shape();
    let (nch, len) = (shape[1], shape[2]);
    let channel_names = read_attr_strs(&vib0, "channels")?;
    let channel_units = read_attr_strs(&vib0, "units")?;
    let fs: f64 = read_attr_num(&vib0, "sampling_rate_hz")?;
    let has_tach = shards[0].file.link_exists("signals/tach");
    let tach_unit = if has_tach {
        let t = shards[0].file.dataset("signals/tach")?;
        opt_attr_str(&t, "units")
    } else {
        None
    };
    if virtual_signals {
        let files = shards
            .iter()
            .map(|s| {
                std::fs::canonicalize(&s.path)
                    .map(|p| (p, s.runs))
                    .map_err(|e| input_err(&s.path, format!("cannot resolve path: {e}")))
            })
            .collect::<Result<Vec<_>>>()?;
        writer.set_virtual_signals(VirtualSignals {
            shards: files,
            windows_per_run: wpr,
            tach: has_tach,
        });
    }
    for r in 0..total_runs {
        let s = &shards[(r % count) as usize];
        let k = (r / count) as usize;
        let (a, b) = (k * wpr, (k + 1) * wpr);
        let cols = |c: &[(String, Column)]| -> Vec<(String, Column)> {
            c.iter()
                .map(|(n, col)| (n.clone(), col.slice(a..b)))
                .collect()
        };
        let labels = cols(&s.labels);
        let run_col = &labels
            .iter()
            .find(|(n, _)| n == "run_id")
            .ok_or_else(|| input_err(&s.path, "no labels/run_id"))?
            .1;
        if run_col.get_f64(0) as u64 != r {
            return Err(input_err(
                &s.path,
                format!(
                    "sample {a} has run_id {} where run {r} was expected (not a shard of this layout?)",
                    run_col.get_f64(0)
                ),
            ));
        }
        let (vibration, tach) = if virtual_signals {
            (Vec::new(), has_tach.then(Vec::new))
        } else {
            let v = s
                .file
                .dataset("signals/vibration")?
                .read_slice::<f32, _, ndarray::Ix3>((a..b, .., ..))
                .map_err(|e| read_err(&s.path, e))?
                .into_raw_vec_and_offset()
                .0;
            let t = if has_tach {
                Some(
                    s.file
                        .dataset("signals/tach")?
                        .read_slice::<f32, _, ndarray::Ix2>((a..b, ..))
                        .map_err(|e| read_err(&s.path, e))?
                        .into_raw_vec_and_offset()
                        .0,
                )
            } else {
                None
            };
            (v, t)
        };
        let features = s
            .features
            .iter()
            .map(|(spec, ds)| {
                let mut blk = spec.clone();
                blk.values = ds
                    .read_slice::<f32, _, ndarray::Ix2>((a..b, ..))
                    .map_err(|e| read_err(&s.path, e))?
                    .into_raw_vec_and_offset()
                    .0;
                Ok(blk)
            })
            .collect::<Result<Vec<_>>>()?;
        let rec = RunRecord {
            run_id: r,
            n_windows: wpr,
            length: len,
            channel_names: channel_names.clone(),
            channel_units: channel_units.clone(),
            tach_unit: tach_unit.clone(),
            sampling_rate_hz: fs,
            vibration,
            tach,
            features,
            labels,
            meta: cols(&s.meta),
        };
        if !virtual_signals && rec.vibration.len() != wpr * nch * len {
            return Err(input_err(
                &s.path,
                "signals/vibration has an unexpected shape",
            ));
        }
        writer.push(&rec).map_err(werr)?;
    }
    let samples = writer.n_samples() as u64;
    // Generation cost of the whole file: the shards' wall and run times, summed.
    let sum = |name: &str| -> Option<f64> {
        shards
            .iter()
            .map(|s| read_attr_num::<f64>(&s.file, name).ok())
            .sum()
    };
    if let (Some(wall), Some(core)) = (sum("generation_wall_s"), sum("generation_run_core_s")) {
        writer.record_generation(&[("generation_wall_s", wall), ("generation_run_core_s", core)]);
    }
    drop(shards);
    writer.finish().map_err(werr)?;
    Ok(MergeSummary {
        runs: total_runs,
        samples,
        virtual_signals,
    })
}
