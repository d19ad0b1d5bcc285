//! Dataset generation: sample runs, produce them in parallel, write them in order.
//!
//! Workers (`threads` OS threads) claim runs group by group, in groups of B = 4·threads
//! consecutive runs, costliest first within a group ([`SampleSource::relative_cost`]; ties
//! in increasing order); a worker may start run k only while k < (runs written) + B, so at
//! most B runs are in flight or waiting in the reorder buffer: memory is bounded by a few
//! runs per thread whatever the dataset size. (Costliest first keeps a long run from starting
//! last while the other threads idle: on the quickstart recipe, 24 runs on 2 threads, a
//! varying-speed run costs 2.4 times a constant-speed one. With B = 2·threads a long run at
//! the head of the window stalled the other thread: quickstart 1.75–1.82 s against 1.69–1.71 s
//! with 4·threads and 1.66–1.73 s with 8·threads, three alternating rounds, same peak RSS.)
//! The single writer (the calling thread) writes run k as soon as runs 0..k are written.
//! Because every run's content depends only on the master seed and its run index, the file
//! content is the same for any thread count and any shard layout.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Condvar, Mutex};

use crate::dataset::recipe::Recipe;
use crate::dataset::schema::LabelSchema;
use crate::dataset::source::SampleSource;
use crate::dataset::splits::SplitSet;
use crate::dataset::writer::{DatasetWriter, FileInfo, RunRecord, Shard};
use crate::error::{Error, Result};

/// Options of [`generate`].
pub struct GenerateOptions<'a> {
    /// Worker threads (≥ 1).
    pub threads: usize,
    /// Write only this shard.
    pub shard: Option<Shard>,
    /// Called by the writer after each run with (samples written, samples total).
    pub progress: Option<&'a (dyn Fn(u64, u64) + Sync)>,
    /// Polled by the writer (every 100 ms and after each run): once it is set, generation
    /// stops with [`Error::Interrupted`] and the temporary file is removed. The CLI sets it
    /// from SIGINT/SIGTERM.
    pub interrupt: Option<&'a AtomicBool>,
}

impl Default for GenerateOptions<'_> {
    fn default() -> Self {
        Self {
            threads: 1,
            shard: None,
            progress: None,
            interrupt: None,
        }
    }
}

/// Summary of a generated file.
#[derive(Debug, Clone)]
pub struct GenerateSummary {
    /// Runs written.
    pub runs: u64,
    /// Samples written.
    pub samples: u64,
    /// Splits built.
    pub splits: Vec<SplitSet>,
}

/// Everything the writer stores for run `run` of `recipe`: the case drawn from the master seed
/// and the run index, its windows from `source`, and the labels of `schema`. This is the only
/// way a run is made, for a file ([`generate`]) and for a stream of samples (the Python
/// package's `Stream`) alike, so both hold the same values. A panicking source becomes an error
/// naming the run.
pub fn produce_run(
    recipe: &Recipe,
    source: &dyn SampleSource,
    schema: &LabelSchema,
    run: u64,
) -> Result<RunRecord> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        recipe
            .sample_run(run)
            .and_then(|case| source.run(&case).map(|o| (case, o)))
            .and_then(|(case, o)| RunRecord::from_case(&case, o, schema))
    }))
    .unwrap_or_else(|p| {
        let msg = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        Err(Error::Numerical(format!(
            "run {run}: sample source panicked: {msg}"
        )))
    })
}

/// Draw every run of the file once ([`Recipe::sample_run`]) on `opts.threads` threads and
/// return the error of the lowest failing run; stops early on an interrupt.
fn preflight(
    recipe: &Recipe,
    source: &dyn SampleSource,
    shard: Shard,
    n_local: u64,
    opts: &GenerateOptions<'_>,
) -> Result<Vec<f64>> {
    let threads = (opts.threads as u64).min(n_local).max(1);
    let interrupted = || opts.interrupt.is_some_and(|f| f.load(Ordering::SeqCst));
    let mut cost = vec![1.0; n_local as usize];
    let mut failures: Vec<(u64, Error)> = Vec::new();
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                s.spawn(move || {
                    let mut costs = Vec::new();
                    for k in (t..n_local).step_by(threads as usize) {
                        if interrupted() {
                            return (costs, None);
                        }
                        match recipe.sample_run(shard.index + k * shard.count) {
                            Ok(case) => costs.push((k, source.relative_cost(&case))),
                            Err(e) => return (costs, Some((k, e))),
                        }
                    }
                    (costs, None)
                })
            })
            .collect();
        for h in handles {
            if let Ok((costs, failure)) = h.join() {
                for (k, c) in costs {
                    cost[k as usize] = c;
                }
                failures.extend(failure);
            }
        }
    });
    if interrupted() {
        return Err(Error::Interrupted(
            "stopped while drawing the runs; nothing was written".into(),
        ));
    }
    match failures.into_iter().min_by_key(|(k, _)| *k) {
        Some((_, e)) => Err(e),
        None => Ok(cost),
    }
}

/// The order in which runs 0..n are started: groups of `group` consecutive runs, in order,
/// each costliest first (ties in increasing run order). Starting run `order[i]` needs at most
/// the runs before its group written, so a writer that waits for runs in increasing order
/// never waits on a run that cannot start.
fn start_order(cost: &[f64], group: usize) -> Vec<u64> {
    let group = group.max(1);
    let mut order: Vec<u64> = (0..cost.len() as u64).collect();
    for chunk in order.chunks_mut(group) {
        chunk.sort_by(|&a, &b| {
            cost[b as usize]
                .total_cmp(&cost[a as usize])
                .then(a.cmp(&b))
        });
    }
    order
}

/// Generate the dataset (or one shard of it) into `out`, atomically.
pub fn generate(
    recipe: &Recipe,
    source: &dyn SampleSource,
    out: &Path,
    opts: &GenerateOptions<'_>,
) -> Result<GenerateSummary> {
    if opts.threads == 0 || opts.threads > 1024 {
        return Err(Error::input(
            "--threads",
            format!("must be in [1, 1024], got {}", opts.threads),
        ));
    }
    let shard = opts.shard.unwrap_or(Shard { index: 0, count: 1 });
    let n_local = shard.run_count(recipe.runs);
    if n_local == 0 {
        return Err(Error::input(
            "--shard",
            format!(
                "shard {}/{} has no runs (dataset.runs = {}); use at most {} shards",
                shard.index, shard.count, recipe.runs, recipe.runs
            ),
        ));
    }
    let started = std::time::Instant::now();
    // Draw and check every run of this file before any simulation (a crack through its tooth,
    // a unit gearbox out of range): bad input fails in seconds, not after hours. Severity by
    // design makes a draw cost stiffness tables (≈ 3 ms each), so the threads share the work;
    // the error reported is that of the lowest failing run, whatever the thread count.
    let cost = preflight(recipe, source, shard, n_local, opts)?;
    let mut writer = DatasetWriter::create(
        out,
        FileInfo {
            recipe,
            shard: opts.shard,
            runs_in_file: n_local,
            extra_attrs: vec![],
        },
    )?;
    let total = writer.n_samples() as u64;
    let schema = LabelSchema::builtin();
    let threads = opts.threads;
    let max_ahead = 4 * threads as u64;
    let order = start_order(&cost, max_ahead as usize);
    let next = AtomicU64::new(0);
    let compute_ns = AtomicU64::new(0);
    let cancel = AtomicBool::new(false);
    let written = Mutex::new(0u64);
    let cv = Condvar::new();
    let (tx, rx) = mpsc::sync_channel::<(u64, Result<RunRecord>)>(max_ahead as usize);

    let result: Result<()> = std::thread::scope(|s| {
        for _ in 0..threads {
            let tx = tx.clone();
            let (next, cancel, written, cv) = (&next, &cancel, &written, &cv);
            let (compute_ns, order) = (&compute_ns, &order);
            s.spawn(move || loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= n_local || cancel.load(Ordering::SeqCst) {
                    break;
                }
                let k = order[i as usize];
                {
                    let mut w = written.lock().unwrap_or_else(|p| p.into_inner());
                    while k >= *w + max_ahead && !cancel.load(Ordering::SeqCst) {
                        w = cv.wait(w).unwrap_or_else(|p| p.into_inner());
                    }
                }
                if cancel.load(Ordering::SeqCst) {
                    break;
                }
                let run = shard.index + k * shard.count;
                // A panicking source must not leave the writer waiting for this run forever.
                let t0 = std::time::Instant::now();
                let rec = produce_run(recipe, source, schema, run);
                compute_ns.fetch_add(t0.elapsed().as_nanos() as u64, Ordering::Relaxed);
                if tx.send((k, rec)).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        let mut pending: BTreeMap<u64, RunRecord> = BTreeMap::new();
        let mut next_write = 0u64;
        let res = (|| -> Result<()> {
            let interrupted = || opts.interrupt.is_some_and(|f| f.load(Ordering::SeqCst));
            loop {
                if interrupted() {
                    return Err(Error::Interrupted(format!(
                        "stopped after {next_write} of {n_local} runs; nothing was written at {}",
                        out.display()
                    )));
                }
                let (k, rec) = match rx.recv_timeout(std::time::Duration::from_millis(100)) {
                    Ok(m) => m,
                    Err(mpsc::RecvTimeoutError::Timeout) => continue,
                    Err(mpsc::RecvTimeoutError::Disconnected) => break,
                };
                pending.insert(k, rec?);
                while let Some(rec) = pending.remove(&next_write) {
                    writer.push(&rec)?;
                    next_write += 1;
                    *written.lock().unwrap_or_else(|p| p.into_inner()) = next_write;
                    cv.notify_all();
                    if let Some(p) = opts.progress {
                        p(writer.written() as u64, total);
                    }
                }
                if next_write == n_local {
                    break;
                }
            }
            if next_write != n_local {
                return Err(Error::Numerical(format!(
                    "generation stopped after {next_write} of {n_local} runs (a worker panicked?)"
                )));
            }
            Ok(())
        })();
        if res.is_err() {
            cancel.store(true, Ordering::SeqCst);
            let _guard = written.lock().unwrap_or_else(|p| p.into_inner());
            cv.notify_all();
        }
        drop(rx);
        res
    });
    // On error `writer` is dropped here and removes its temporary file.
    result?;
    writer.record_generation(&[
        ("generation_wall_s", started.elapsed().as_secs_f64()),
        (
            "generation_run_core_s",
            compute_ns.load(Ordering::Relaxed) as f64 * 1e-9,
        ),
        ("generation_threads", threads as f64),
    ]);
    let splits = writer.finish()?;
    Ok(GenerateSummary {
        runs: n_local,
        samples: total,
        splits,
    })
}

#[cfg(test)]
mod tests {
    use super::start_order;

    #[test]
    fn runs_start_costliest_first_within_each_group() {
        let cost = [1.0, 3.0, 2.0, 3.0, 0.5, 5.0, 1.0];
        // Groups of 3: [0, 1, 2], [3, 4, 5], [6].
        assert_eq!(start_order(&cost, 3), vec![1, 2, 0, 5, 3, 4, 6]);
        // Equal costs keep the run order; a group of one is the plain order.
        assert_eq!(start_order(&[1.0; 5], 2), vec![0, 1, 2, 3, 4]);
        assert_eq!(start_order(&cost, 1), (0..7).collect::<Vec<u64>>());
        // Every run exactly once, each within its own group.
        let order = start_order(&cost, 4);
        for (i, &k) in order.iter().enumerate() {
            assert_eq!(k as usize / 4, i / 4);
        }
        let mut sorted = order.clone();
        sorted.sort();
        assert_eq!(sorted, (0..7).collect::<Vec<u64>>());
    }
}
