//! Train/val/test splits (the README's "Splits"), grouped by run: the windows of one simulated
//! run are always on the same side, because windows of one run share the unit, the fault, the
//! operating condition and the noise realisation and would leak between splits otherwise.
//!
//! Every split is a deterministic function of the master seed, the recipe and the set of runs
//! (their labels), so an unsharded file and merged shards get the same splits. Runs are sorted
//! by `run_id` before a seeded shuffle (ChaCha8 stream `SPLIT_STREAM_BASE + k` for strategy k).
//!
//! Strategies:
//! - `stratified`: within each class of (`fault_component`, `severity_class`), runs are
//!   shuffled and the first round(test·n) go to test, the next round(val·n) to val, the rest to
//!   train. With `faults.balance = "exact"` the class counts themselves are exact, so every
//!   part holds its share of every class to within rounding.
//! - `held_out_speed`: `speed_bins` equal-width bins over the support of the recipe's
//!   `operating.speed_rpm`; runs in `test_speed_bins` (default: the highest bin) are test; the
//!   others are split stratified (same classes) into train/val with ratio train : val.
//! - `held_out_unit`: runs of `test_units` (default: the last unit) are test; others as above.
//! - `severe_to_incipient`: faulted runs go by severity class — severe → train, moderate → val,
//!   incipient → test; healthy runs are split stratified with the recipe fractions.
//!
//! A strategy that cannot be built (one speed only, one unit only) is still written, empty,
//! with the attribute `skipped` giving the reason.

use std::collections::BTreeMap;

use rand::seq::SliceRandom;

use crate::dataset::recipe::{Recipe, Strategy};
use crate::error::Result;
use crate::sampling::{stream_rng, SPLIT_STREAM_BASE};

/// What the splits need to know about one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunInfo {
    /// Global run id.
    pub run_id: u64,
    /// Index of its first sample in the file.
    pub first_sample: u64,
    /// Number of samples (windows).
    pub n_windows: usize,
    /// fault_component label.
    pub fault_component: i32,
    /// severity_class label.
    pub severity_class: i32,
    /// speed_rpm label.
    pub speed_rpm: f64,
    /// unit_id label.
    pub unit_id: i32,
}

/// One split strategy: sample indices of train/val/test and the rule as attributes.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitSet {
    /// Group name under /splits.
    pub strategy: String,
    /// Attributes (rule, parameters).
    pub attrs: Vec<(String, String)>,
    /// Train sample indices, increasing.
    pub train: Vec<u64>,
    /// Validation sample indices, increasing.
    pub val: Vec<u64>,
    /// Test sample indices, increasing.
    pub test: Vec<u64>,
    /// Runs per part (train, val, test).
    pub n_runs: [usize; 3],
}

impl SplitSet {
    /// Number of runs in `part` ("train", "val", "test").
    pub fn runs_in(&self, part: &str) -> usize {
        match part {
            "train" => self.n_runs[0],
            "val" => self.n_runs[1],
            _ => self.n_runs[2],
        }
    }
}

/// The stratification class of a run: (fault_component, severity_class) as one key.
fn class_key(r: &RunInfo) -> i32 {
    4 * r.fault_component + r.severity_class
}

/// Split `runs` stratified by `key` with fractions (train, val, test).
fn stratified<'a>(
    runs: &[&'a RunInfo],
    fr: [f64; 3],
    rng: &mut rand_chacha::ChaCha8Rng,
    key: impl Fn(&RunInfo) -> i32,
) -> [Vec<&'a RunInfo>; 3] {
    let mut groups: BTreeMap<i32, Vec<&RunInfo>> = BTreeMap::new();
    for r in runs {
        groups.entry(key(r)).or_default().push(r);
    }
    let total = fr[0] + fr[1] + fr[2];
    let mut out: [Vec<&RunInfo>; 3] = Default::default();
    for (_, mut g) in groups {
        g.sort_by_key(|r| r.run_id);
        g.shuffle(rng);
        let n = g.len();
        let n_test = if total > 0.0 {
            ((fr[2] / total) * n as f64).round() as usize
        } else {
            0
        }
        .min(n);
        let n_val = if total > 0.0 {
            ((fr[1] / total) * n as f64).round() as usize
        } else {
            0
        }
        .min(n - n_test);
        for (i, r) in g.into_iter().enumerate() {
            let part = if i < n_test {
                2
            } else if i < n_test + n_val {
                1
            } else {
                0
            };
            out[part].push(r);
        }
    }
    out
}

fn indices(parts: &[Vec<&RunInfo>; 3]) -> ([Vec<u64>; 3], [usize; 3]) {
    let mut idx: [Vec<u64>; 3] = Default::default();
    let mut n = [0; 3];
    for k in 0..3 {
        n[k] = parts[k].len();
        for r in &parts[k] {
            idx[k].extend(r.first_sample..r.first_sample + r.n_windows as u64);
        }
        idx[k].sort_unstable();
    }
    (idx, n)
}

/// Build every strategy the recipe asks for.
pub fn build_splits(recipe: &Recipe, runs: &[RunInfo]) -> Result<Vec<SplitSet>> {
    let sp = &recipe.file.splits;
    let seed = recipe.file.dataset.seed;
    let fr = [sp.train, sp.val, sp.test];
    let all: Vec<&RunInfo> = runs.iter().collect();
    let mut out = Vec::new();
    let mut strategies = sp.strategies.clone();
    strategies.sort();
    strategies.dedup();
    for strategy in strategies {
        let k = Strategy::ALL
            .iter()
            .position(|s| *s == strategy)
            .unwrap_or(0) as u64;
        let mut rng = stream_rng(seed, SPLIT_STREAM_BASE + k);
        let mut attrs = vec![
            ("strategy".to_string(), strategy.name().to_string()),
            ("group_by".to_string(), "run_id".to_string()),
            ("seed".to_string(), seed.to_string()),
            (
                "fractions_train_val_test".to_string(),
                format!("{}, {}, {}", sp.train, sp.val, sp.test),
            ),
        ];
        let rest = |test: &[&RunInfo]| -> Vec<&RunInfo> {
            let held: std::collections::HashSet<u64> = test.iter().map(|t| t.run_id).collect();
            all.iter()
                .copied()
                .filter(|r| !held.contains(&r.run_id))
                .collect()
        };
        let parts: [Vec<&RunInfo>; 3] = match strategy {
            Strategy::Stratified => {
                attrs.push((
                    "rule".into(),
                    "within each (fault_component, severity_class) class, runs shuffled (seeded) and split by the fractions; all windows of a run on one side".into(),
                ));
                attrs.push((
                    "stratify_by".into(),
                    "fault_component, severity_class".into(),
                ));
                stratified(&all, fr, &mut rng, class_key)
            }
            Strategy::HeldOutSpeed => {
                let (lo, hi) = recipe.file.operating.speed_rpm.support();
                let bins = sp.speed_bins;
                let test_bins = sp.test_speed_bins.clone().unwrap_or(vec![bins - 1]);
                let edges: Vec<String> = (0..=bins)
                    .map(|i| format!("{}", lo + (hi - lo) * i as f64 / bins as f64))
                    .collect();
                attrs.push(("speed_bin_edges_rpm".into(), edges.join(", ")));
                attrs.push((
                    "test_speed_bins".into(),
                    test_bins
                        .iter()
                        .map(|b| b.to_string())
                        .collect::<Vec<_>>()
                        .join(", "),
                ));
                attrs.push((
                    "rule".into(),
                    "test = runs whose speed_rpm falls in test_speed_bins (equal-width bins over the recipe's speed support); the rest split stratified by (fault_component, severity_class) into train/val with ratio train:val".into(),
                ));
                if hi <= lo {
                    attrs.push((
                        "skipped".into(),
                        "operating.speed_rpm is fixed: no speed to hold out".into(),
                    ));
                    Default::default()
                } else {
                    let bin = |s: f64| {
                        (((s - lo) / (hi - lo) * bins as f64).floor() as isize)
                            .clamp(0, bins as isize - 1) as usize
                    };
                    let test: Vec<&RunInfo> = all
                        .iter()
                        .copied()
                        .filter(|r| test_bins.contains(&bin(r.speed_rpm)))
                        .collect();
                    let [tr, va, _] =
                        stratified(&rest(&test), [fr[0], fr[1], 0.0], &mut rng, class_key);
                    [tr, va, test]
                }
            }
            Strategy::HeldOutUnit => {
                let count = recipe.units.len();
                let test_units = sp
                    .test_units
                    .clone()
                    .unwrap_or(vec![count.saturating_sub(1)]);
                attrs.push((
                    "test_units".into(),
                    test_units
                        .iter()
                        .map(|b| b.to_string())
                        .collect::<Vec<_>>()
                        .join(", "),
                ));
                attrs.push((
                    "rule".into(),
                    "test = runs of the gearbox units test_units; the rest split stratified by (fault_component, severity_class) into train/val with ratio train:val".into(),
                ));
                if count < 2 {
                    attrs.push((
                        "skipped".into(),
                        "units.count = 1: no unit to hold out".into(),
                    ));
                    Default::default()
                } else {
                    let test: Vec<&RunInfo> = all
                        .iter()
                        .copied()
                        .filter(|r| test_units.contains(&(r.unit_id as usize)))
                        .collect();
                    let [tr, va, _] =
                        stratified(&rest(&test), [fr[0], fr[1], 0.0], &mut rng, class_key);
                    [tr, va, test]
                }
            }
            Strategy::SevereToIncipient => {
                attrs.push((
                    "rule".into(),
                    "faulted runs by severity_class: severe -> train, moderate -> val, incipient -> test; healthy runs split by the fractions".into(),
                ));
                let healthy: Vec<&RunInfo> = all
                    .iter()
                    .copied()
                    .filter(|r| r.severity_class == 0)
                    .collect();
                let [mut tr, mut va, mut te] = stratified(&healthy, fr, &mut rng, |_| 0);
                for r in &all {
                    match r.severity_class {
                        3 => tr.push(r),
                        2 => va.push(r),
                        1 => te.push(r),
                        _ => {}
                    }
                }
                [tr, va, te]
            }
        };
        let (idx, n_runs) = indices(&parts);
        let [train, val, test] = idx;
        out.push(SplitSet {
            strategy: strategy.name().to_string(),
            attrs,
            train,
            val,
            test,
            n_runs,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn runs(n: u64) -> Vec<RunInfo> {
        (0..n)
            .map(|r| RunInfo {
                run_id: r,
                first_sample: 2 * r,
                n_windows: 2,
                fault_component: (r % 3) as i32,
                severity_class: if r % 3 == 0 {
                    0
                } else {
                    1 + (r % 4) as i32 % 3
                },
                speed_rpm: 600.0 + (r as f64 * 37.0) % 1200.0,
                unit_id: (r % 4) as i32,
            })
            .collect()
    }

    #[test]
    fn stratified_fractions_per_class_and_disjoint() {
        let rs = runs(300);
        let all: Vec<&RunInfo> = rs.iter().collect();
        let mut rng = stream_rng(1, SPLIT_STREAM_BASE);
        let parts = stratified(&all, [0.7, 0.15, 0.15], &mut rng, |r| r.fault_component);
        for class in 0..3 {
            let n: Vec<usize> = parts
                .iter()
                .map(|p| p.iter().filter(|r| r.fault_component == class).count())
                .collect();
            assert_eq!(n, [70, 15, 15], "class {class}");
        }
        let (idx, n_runs) = indices(&parts);
        assert_eq!(n_runs.iter().sum::<usize>(), 300);
        let mut seen = std::collections::HashSet::new();
        for part in &idx {
            for &i in part {
                assert!(seen.insert(i), "sample {i} twice");
            }
        }
        assert_eq!(seen.len(), 600);
        // Deterministic and independent of the input order.
        let mut rev = all.clone();
        rev.reverse();
        let mut rng2 = stream_rng(1, SPLIT_STREAM_BASE);
        let parts2 = stratified(&rev, [0.7, 0.15, 0.15], &mut rng2, |r| r.fault_component);
        assert_eq!(indices(&parts2).0, idx);
    }
}
