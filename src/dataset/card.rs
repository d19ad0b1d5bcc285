//! Dataset cards rendered from the file (`gearsynth inspect F.h5 --card [--baselines R.json]`).
//!
//! Everything on the card except the baseline results is read from the file itself: the root
//! attributes (name, description, generator, recipe hash, seed, license, citation, generation
//! cost), the stored recipe (its leading comment block and `dataset.limitations`), the signal
//! and feature layout, the labels' units and descriptions, and the class balance of every split
//! part counted by runs. So a card cannot disagree with the file it was rendered from.
//!
//! Baseline results come from JSON files that the example scripts write
//! (`examples/python/baseline_classifier.py --json`, `examples/python/cnn_baseline.py --json`,
//! format `gearsynth-baselines/1`). Each names the file it was measured on by its
//! `recipe_sha256`, `generator` and sample count; a result measured on another file is refused
//! (bad input, naming `--baselines`), so a card cannot carry numbers of another build.

use std::fmt::Write as _;
use std::path::Path;

use crate::dataset::h5::{opt_attr_str, read_attr_strs, read_str_dataset};
use crate::dataset::inspect::{inspect, Report};
use crate::error::{Error, InputError, Result};

/// Limitations every gearsynth dataset shares, printed on every card after the recipe's own
/// `dataset.limitations`.
pub const MODEL_LIMITATIONS: &[&str] = &[
    "Synthetic data from a lumped-parameter model (Chen & Shao 2013): rigid bodies on linear \
     mesh and bearing springs, spur gears, no backlash, contact loss or tooth friction. A crack \
     changes mesh stiffness only.",
    "The housing path is a thin-ring modal model of the ring plus one mount mode, not a \
     measured transfer path; where its modes fall relative to the mesh harmonics sets how much \
     of a crack reaches the accelerometers.",
    "Labels are exact (no label noise); `severity` is the loss of minimum mesh stiffness that \
     the model computes, and the severity classes are bins of it (incipient < 0.03, \
     severe >= 0.12).",
    "Spectral and sideband features use the mean speed of the window and smear under ramps \
     and fluctuations; the angle-domain features use the rigid-body angles of the speed \
     profile (what a tachometer resolves), not the vibrating shaft angle.",
    "The `severity` feature group compares each run with its own healthy twin (same unit and \
     operating condition, independent noise): a best case for a healthy reference recording.",
];

/// Everything the card needs from a baselines JSON file.
#[derive(Debug, Clone)]
struct Baselines {
    source: String,
    kind: String,
    command: String,
    results: Vec<serde_json::Value>,
}

fn bad(field: &str, problem: String) -> Error {
    Error::Input(InputError::new(field, problem))
}

/// Read a baselines file and check that it was measured on the file of `report`.
fn read_baselines(path: &Path, report: &Report) -> Result<Baselines> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad("--baselines", format!("cannot read {name}: {e}")))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| bad("--baselines", format!("{name} is not JSON: {e}")))?;
    if v["format"] != "gearsynth-baselines/1" {
        return Err(bad(
            "--baselines",
            format!(
                "{name}: format must be \"gearsynth-baselines/1\", got {}",
                v["format"]
            ),
        ));
    }
    let sha = v["file"]["recipe_sha256"].as_str().unwrap_or("");
    let samples = v["file"]["samples"].as_u64().unwrap_or(u64::MAX);
    let generator = v["file"]["generator"].as_str().unwrap_or("");
    if Some(sha) != report.recipe_sha256.as_deref()
        || samples != report.samples
        || Some(generator) != report.generator.as_deref()
    {
        return Err(bad(
            "--baselines",
            format!(
                "{name} was measured on another file (recipe_sha256 {sha}, {samples} samples, \
                 {generator}); {} has recipe_sha256 {}, {} samples, {}: re-run the baseline on \
                 this file",
                report.path,
                report.recipe_sha256.as_deref().unwrap_or("?"),
                report.samples,
                report.generator.as_deref().unwrap_or("?")
            ),
        ));
    }
    Ok(Baselines {
        source: name,
        kind: v["kind"].as_str().unwrap_or("?").to_string(),
        command: v["command"].as_str().unwrap_or("").to_string(),
        results: v["results"].as_array().cloned().unwrap_or_default(),
    })
}

/// The recipe's leading comment block (lines starting with `#` before the first other line),
/// without the `# ` prefix.
fn recipe_preamble(recipe: &str) -> String {
    recipe
        .lines()
        .take_while(|l| l.trim_start().starts_with('#') || l.trim().is_empty())
        .map(|l| {
            let t = l.trim_start();
            t.strip_prefix("# ")
                .or_else(|| t.strip_prefix('#'))
                .unwrap_or(t)
        })
        .collect::<Vec<_>>()
        .join("\n")
        .trim()
        .to_string()
}

fn f3(v: &serde_json::Value) -> String {
    v.as_f64().map(|x| format!("{x:.3}")).unwrap_or_default()
}

fn f2(v: &serde_json::Value) -> String {
    v.as_f64().map(|x| format!("{x:.2}")).unwrap_or_default()
}

fn baseline_table(b: &Baselines, o: &mut String) {
    let _ = writeln!(o, "**{}** — `{}`", b.kind, b.command);
    let _ = writeln!(o, "(results file `{}`)\n", b.source);
    o.push_str(
        "| task | evaluated on | model | runs | balanced accuracy ± s.e. | ROC AUC | recall per class | cracked recall by severity |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in &b.results {
        let recall = r["recall"]
            .as_object()
            .map(|m| {
                m.iter()
                    .map(|(k, v)| format!("{k} {} (n={})", f2(&v["recall"]), v["runs"]))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default();
        let by_sev = r["cracked_recall_by_severity"]
            .as_object()
            .map(|m| {
                m.iter()
                    .map(|(k, v)| format!("{k} {}", f2(v)))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default();
        let ev = r["evaluation"].as_str().unwrap_or("?");
        let ev = match ev.strip_prefix("cv") {
            Some(k) if !k.is_empty() => format!("{k}-fold CV, all runs"),
            _ => format!("split `{ev}`, test part"),
        };
        let _ = writeln!(
            o,
            "| {} | {ev} | {} | {} | {} ± {} | {} | {recall} | {by_sev} |",
            r["task"].as_str().unwrap_or("?"),
            r["model"].as_str().unwrap_or("?"),
            r["runs"],
            f3(&r["balanced_accuracy"]),
            f3(&r["standard_error"]),
            f3(&r["roc_auc"]),
        );
    }
    o.push('\n');
}

/// Render the Markdown card of the dataset file `path`, with the baseline results files
/// `baselines` (module doc). The audit result is printed on the card; a file whose audit fails
/// still gets a card, and the caller decides the exit status from [`Report::problems`].
pub fn render_card(path: &Path, baselines: &[std::path::PathBuf]) -> Result<(String, Report)> {
    let report = inspect(path)?;
    let results = baselines
        .iter()
        .map(|b| read_baselines(b, &report))
        .collect::<Result<Vec<_>>>()?;
    let file = hdf5::File::open(path)?;
    let attr = |k: &str| opt_attr_str(&file, k).unwrap_or_default();
    let recipe = read_str_dataset(&file, "recipe").unwrap_or_default();
    let table: toml::Table = toml::from_str(&recipe).unwrap_or_default();
    let dataset = table.get("dataset");
    let limitations: Vec<String> = dataset
        .and_then(|d| d.get("limitations"))
        .and_then(|l| l.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|x| x.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    let name = report.name.clone().unwrap_or_else(|| "?".into());
    let mut o = String::new();
    let _ = writeln!(o, "# Dataset card: {name}\n");
    let _ = writeln!(
        o,
        "<!-- rendered by `gearsynth inspect {} --card` from the file itself; do not edit by hand -->\n",
        path.file_name().map(|f| f.to_string_lossy()).unwrap_or_default()
    );
    let desc = attr("description");
    if !desc.is_empty() {
        let _ = writeln!(o, "{desc}\n");
    }
    o.push_str("| | |\n|---|---|\n");
    let opt = |x: &Option<String>| x.clone().unwrap_or_else(|| "?".into());
    let _ = writeln!(
        o,
        "| generator | {} (label schema {}) |",
        opt(&report.generator),
        opt(&report.schema_version)
    );
    let _ = writeln!(
        o,
        "| recipe | sha256 `{}`, stored in the file at `/recipe` |",
        opt(&report.recipe_sha256)
    );
    let _ = writeln!(
        o,
        "| seed | {} |",
        report.seed.map(|s| s.to_string()).unwrap_or("?".into())
    );
    let _ = writeln!(o, "| created (UTC) | {} |", opt(&report.created_utc));
    let _ = writeln!(o, "| license | {} |", attr("license"));
    let _ = writeln!(
        o,
        "| size | {} samples from {} runs |",
        report.samples, report.runs
    );
    let _ = writeln!(
        o,
        "| signals | `/signals/vibration`: {} channels ({}) in {}; {} samples at {} Hz ({:.3} s) per sample{} |",
        report.channels.len(),
        report.channels.join(", "),
        report.units.join(", "),
        report.length,
        report.sampling_rate_hz,
        report.length as f64 / report.sampling_rate_hz,
        if report.tach { "; `/signals/tach` (tachometer pulses)" } else { "" }
    );
    let feats = report
        .features
        .iter()
        .map(|(g, n)| format!("`{g}` {n}"))
        .collect::<Vec<_>>()
        .join(", ");
    let _ = writeln!(o, "| features (columns) | {feats} |");
    let g = &report.generation;
    if let (Some(wall), Some(core)) = (g.get("generation_wall_s"), g.get("generation_run_core_s")) {
        let threads = g
            .get("generation_threads")
            .map(|t| format!(" on {t} threads"))
            .unwrap_or_else(|| " (summed over shards)".into());
        let _ = writeln!(
            o,
            "| generation time | {wall:.0} s wall{threads}; {core:.0} core-seconds producing runs ({:.2} s per run) |",
            core / report.runs.max(1) as f64
        );
    }
    let _ = writeln!(
        o,
        "| audit | {} |\n",
        if report.audit_ok() {
            "OK: complete, one row per sample everywhere, no run on two sides of any split"
                .to_string()
        } else {
            format!("FAILED: {}", report.problems.join("; "))
        }
    );

    let pre = recipe_preamble(&recipe);
    if !pre.is_empty() {
        o.push_str("## About this dataset (from its recipe)\n\n```text\n");
        o.push_str(&pre);
        o.push_str("\n```\n\n");
    }
    o.push_str(
        "Rebuild: the recipe travels in the file. Extract it with\n\
         `python -c \"import h5py; print(h5py.File('F.h5')['recipe'][()].decode())\" > recipe.toml`\n\
         and run `gearsynth generate recipe.toml --out F.h5`; the same generator version gives \
         the same signals, labels and splits for any thread count or shard layout.\n\n",
    );

    o.push_str("## Class balance by split (runs)\n\n");
    let mut classes: Vec<String> = report.severity_class.keys().cloned().collect();
    let order = ["healthy", "incipient", "moderate", "severe"];
    classes.sort_by_key(|c| order.iter().position(|o| o == c).unwrap_or(9));
    let comps: Vec<String> = report
        .fault_component
        .keys()
        .filter(|c| c.as_str() != "healthy")
        .cloned()
        .collect();
    for s in &report.splits {
        let _ = writeln!(o, "**`{}`** — {}", s.strategy, s.rule);
        if let Some(r) = &s.skipped {
            let _ = writeln!(o, "(not built: {r})\n");
            continue;
        }
        o.push('\n');
        let mut head = "| part | runs | samples |".to_string();
        for c in classes.iter().chain(&comps) {
            let _ = write!(head, " {c} |");
        }
        let _ = writeln!(
            o,
            "{head}\n|{}",
            "---|".repeat(3 + classes.len() + comps.len())
        );
        for part in ["train", "val", "test"] {
            if let Some(p) = s.parts.get(part) {
                let _ = write!(o, "| {part} | {} | {} |", p.runs, p.samples);
                for c in &classes {
                    let _ = write!(
                        o,
                        " {} |",
                        p.runs_by_severity_class.get(c).copied().unwrap_or(0)
                    );
                }
                for c in &comps {
                    let _ = write!(
                        o,
                        " {} |",
                        p.runs_by_fault_component.get(c).copied().unwrap_or(0)
                    );
                }
                o.push('\n');
            }
        }
        o.push('\n');
    }

    o.push_str("## Labels (`/labels`)\n\n| name | unit | description |\n|---|---|---|\n");
    if let Ok(lg) = file.group("labels") {
        let mut names = lg.member_names()?;
        names.sort();
        for n in names {
            let ds = lg.dataset(&n)?;
            let classes = read_attr_strs(&ds, "class_names").unwrap_or_default();
            let desc = opt_attr_str(&ds, "description").unwrap_or_default();
            let desc = if classes.is_empty() {
                desc
            } else {
                format!(
                    "{desc} ({})",
                    classes
                        .iter()
                        .enumerate()
                        .map(|(i, c)| format!("{i} = {c}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            };
            let _ = writeln!(
                o,
                "| `{n}` | {} | {} |",
                opt_attr_str(&ds, "unit").unwrap_or_default(),
                desc.replace('|', "/")
            );
        }
    }
    o.push('\n');

    o.push_str("## Measured baselines\n\n");
    if results.is_empty() {
        o.push_str("None measured for this file.\n\n");
    } else {
        o.push_str(
            "Counted by runs (the windows of a run are averaged); the standard error is that of \
             a mean of binomial recalls. Chance is 0.5 for two classes and 1/k for k.\n\n",
        );
        for b in &results {
            baseline_table(b, &mut o);
        }
    }

    o.push_str("## Known limitations\n\n");
    for l in limitations
        .iter()
        .map(String::as_str)
        .chain(MODEL_LIMITATIONS.iter().copied())
    {
        let _ = writeln!(o, "- {l}");
    }
    let _ = writeln!(o, "\n## Citation\n\n{}", attr("citation"));
    Ok((o, report))
}
