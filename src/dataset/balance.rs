//! Exact class balance (`faults.balance = "exact"`): a plan, fixed before any run is simulated,
//! that gives every run its class (healthy, or fault location × severity class) so that the
//! class counts are exact instead of binomial.
//!
//! With `balance = "independent"` (the default) every run draws its class from its own stream,
//! so the healthy share, the sun/planet share and the severity shares hold only in expectation:
//! for 300 test runs at a 1/3 share the count has a standard deviation of 8 runs. The plan
//! removes that spread:
//!
//! 1. **Classes and counts.** The class weights are w_healthy = h (`healthy_fraction`),
//!    w_(loc, sev) = (1 − h) · λ_loc / Σλ · σ_sev / Σσ, with λ the `location_weights` and σ the
//!    `severity_classes` weights (one severity cell per location when no severity table is
//!    given). Over the R runs, class c gets n_c = ⌊R w_c⌋ runs plus one for the classes with
//!    the largest remainders R w_c − ⌊R w_c⌋ (Hamilton's largest-remainder method, ties in class
//!    order), so Σ n_c = R and |n_c − R w_c| < 1.
//! 2. **Units.** Runs belong to units round-robin (run r is unit r mod U). The list of classes,
//!    each repeated n_c times in class order, is dealt like cards: position p goes to unit
//!    p mod U. Every unit therefore holds ⌊n_c/U⌋ or ⌈n_c/U⌉ runs of each class, and a
//!    held-out-unit test part is balanced to within one run per class. Within a unit the dealt
//!    classes are shuffled over its runs (ChaCha8 stream `BALANCE_STREAM_BASE + u`).
//! 3. **Speeds.** Within each class the runs (in run order) get the strata 0..n_c of a seeded
//!    permutation (stream `BALANCE_STREAM_BASE + 2³² + c`); run k of the class draws its speed at
//!    probability u = (π_c(k) + v)/n_c of the speed distribution's inverse CDF, v uniform from
//!    the run's own stream (stratified sampling, one run per stratum). Each class then covers
//!    the speed range evenly, and an equal-probability speed bin — the held-out-speed test
//!    part — holds its share of every class to within one run. A `normal` speed distribution
//!    has no inverse CDF here and is drawn independently.
//!
//! Splits stratify by (fault_component, severity_class), so stratified train/val/test parts
//! inherit the exact counts up to rounding per class. The plan depends on the seed, R, U and
//! the weights only, so shards and thread counts see the same plan.

use rand::seq::SliceRandom;
use rand::Rng;

use crate::dataset::schema::SeverityClass;
use crate::sampling::{stream_rng, BALANCE_STREAM_BASE};

/// One class of the plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Cell {
    /// `None` for healthy, else 0 = sun, 1 = planet.
    pub location: Option<usize>,
    /// Target severity class of a faulted cell (`None`: whatever the crack draw gives).
    pub severity: Option<SeverityClass>,
}

/// The per-run classes and speed strata of a recipe with `faults.balance = "exact"`.
#[derive(Debug, Clone, PartialEq)]
pub struct BalancePlan {
    /// What the plan was built from (for [`BalancePlan::block`]).
    spec: Spec,
    /// The classes, in class order (healthy first).
    pub cells: Vec<Cell>,
    /// Runs per class (Σ = runs).
    pub counts: Vec<u64>,
    /// Class index of each run.
    run_cell: Vec<u32>,
    /// Speed stratum of each run within its class.
    run_stratum: Vec<u32>,
}

/// The inputs of a plan: master seed, runs per block R, units U and the class weights.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Spec {
    seed: u64,
    runs: u64,
    units: usize,
    healthy: f64,
    location: [f64; 2],
    severity: Option<[f64; 3]>,
}

/// Largest-remainder (Hamilton) apportionment of `total` items to `weights` (≥ 0, positive
/// sum): ⌊total·w/Σw⌋ each, then one more to the largest remainders, ties to the lower index.
pub fn apportion(total: u64, weights: &[f64]) -> Vec<u64> {
    let sum: f64 = weights.iter().sum();
    let exact: Vec<f64> = weights.iter().map(|w| total as f64 * w / sum).collect();
    let mut n: Vec<u64> = exact.iter().map(|x| x.floor() as u64).collect();
    let given: u64 = n.iter().sum();
    let mut order: Vec<usize> = (0..weights.len()).filter(|&i| weights[i] > 0.0).collect();
    order.sort_by(|&a, &b| {
        let (ra, rb) = (exact[a] - exact[a].floor(), exact[b] - exact[b].floor());
        rb.partial_cmp(&ra)
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.cmp(&b))
    });
    for &i in order
        .iter()
        .cycle()
        .take(total.saturating_sub(given) as usize)
    {
        n[i] += 1;
    }
    n
}

impl BalancePlan {
    /// Build the plan for `runs` runs over `units` units (module doc). `healthy` is the healthy
    /// fraction, `location` the (sun, planet) weights and `severity` the optional
    /// (incipient, moderate, severe) weights; classes of weight 0 are left out.
    pub fn new(
        seed: u64,
        runs: u64,
        units: usize,
        healthy: f64,
        location: [f64; 2],
        severity: Option<[f64; 3]>,
    ) -> Self {
        let spec = Spec {
            seed,
            runs,
            units,
            healthy,
            location,
            severity,
        };
        Self::for_block(spec, 0)
    }

    /// The plan of block `block`: runs block·R … block·R + R − 1 (R = [`Self::runs`]), each
    /// block balanced exactly like the first, with its own shuffles (streams offset by
    /// block · 2⁴⁰). Block 0 is the plan itself. Streams and sharded generation past `dataset.runs` read the
    /// following blocks.
    pub fn block(&self, block: u64) -> Self {
        Self::for_block(self.spec, block)
    }

    fn for_block(spec: Spec, block: u64) -> Self {
        let Spec {
            seed,
            runs,
            units,
            healthy,
            location,
            severity,
        } = spec;
        let tag = block << 40;
        let mut cells = Vec::new();
        let mut weights = Vec::new();
        if healthy > 0.0 {
            cells.push(Cell {
                location: None,
                severity: None,
            });
            weights.push(healthy);
        }
        let lsum = location[0] + location[1];
        if healthy < 1.0 && lsum > 0.0 {
            let classes = [
                SeverityClass::Incipient,
                SeverityClass::Moderate,
                SeverityClass::Severe,
            ];
            for (loc, &lw) in location.iter().enumerate() {
                if lw <= 0.0 {
                    continue;
                }
                let w_loc = (1.0 - healthy) * lw / lsum;
                match severity {
                    None => {
                        cells.push(Cell {
                            location: Some(loc),
                            severity: None,
                        });
                        weights.push(w_loc);
                    }
                    Some(sw) => {
                        let ssum: f64 = sw.iter().sum();
                        for (class, &w) in classes.iter().zip(&sw) {
                            if w > 0.0 {
                                cells.push(Cell {
                                    location: Some(loc),
                                    severity: Some(*class),
                                });
                                weights.push(w_loc * w / ssum);
                            }
                        }
                    }
                }
            }
        }
        let counts = apportion(runs, &weights);
        // The class list in class order, dealt to units round-robin.
        let list: Vec<u32> = counts
            .iter()
            .enumerate()
            .flat_map(|(c, &n)| std::iter::repeat_n(c as u32, n as usize))
            .collect();
        let units = units.max(1) as u64;
        // Positions p ≡ u (mod U) hold the runs of one unit (of unit (block·R + u) mod U in a
        // later block: the same set of runs, so the same balance).
        let mut run_cell = vec![0u32; runs as usize];
        for u in 0..units.min(runs) {
            let mut dealt: Vec<u32> = (u..runs)
                .step_by(units as usize)
                .map(|p| list[p as usize])
                .collect();
            dealt.shuffle(&mut stream_rng(seed, BALANCE_STREAM_BASE + tag + u));
            for (j, c) in dealt.into_iter().enumerate() {
                run_cell[(u + j as u64 * units) as usize] = c;
            }
        }
        // Speed strata per class.
        let mut run_stratum = vec![0u32; runs as usize];
        for (c, &n) in counts.iter().enumerate() {
            let mut strata: Vec<u32> = (0..n as u32).collect();
            strata.shuffle(&mut stream_rng(
                seed,
                BALANCE_STREAM_BASE + tag + (1 << 32) + c as u64,
            ));
            let mut k = 0;
            for (r, &rc) in run_cell.iter().enumerate() {
                if rc as usize == c {
                    run_stratum[r] = strata[k];
                    k += 1;
                }
            }
        }
        Self {
            spec,
            cells,
            counts,
            run_cell,
            run_stratum,
        }
    }

    /// Number of runs the plan covers.
    pub fn runs(&self) -> u64 {
        self.run_cell.len() as u64
    }

    /// The class of run `run` (< [`Self::runs`]).
    pub fn cell(&self, run: u64) -> Cell {
        self.cells[self.run_cell[run as usize] as usize]
    }

    /// The probability at which run `run` draws its speed, (π_c(k) + v)/n_c, with `v` a
    /// uniform draw in [0, 1) from the run's stream.
    pub fn speed_probability<R: Rng + ?Sized>(&self, run: u64, rng: &mut R) -> f64 {
        let c = self.run_cell[run as usize] as usize;
        let v: f64 = rng.gen();
        (self.run_stratum[run as usize] as f64 + v) / self.counts[c] as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn apportion_is_exact_and_close() {
        assert_eq!(apportion(10, &[1.0, 1.0, 1.0]), vec![4, 3, 3]);
        assert_eq!(apportion(7, &[0.25, 0.75]), vec![2, 5]);
        assert_eq!(apportion(5, &[0.0, 1.0, 1.0]), vec![0, 3, 2]);
        let w = [0.25, 0.125, 0.125, 0.5];
        for total in [0, 1, 13, 240, 1001] {
            let n = apportion(total, &w);
            assert_eq!(n.iter().sum::<u64>(), total);
            for (ni, wi) in n.iter().zip(&w) {
                assert!((*ni as f64 - total as f64 * wi).abs() < 1.0);
            }
        }
    }

    #[test]
    fn plan_balances_totals_units_and_speed_strata() {
        let (runs, units) = (1000u64, 8usize);
        let p = BalancePlan::new(7, runs, units, 0.25, [1.0, 1.0], Some([1.0, 1.0, 2.0]));
        assert_eq!(p.cells.len(), 7);
        assert_eq!(p.counts.iter().sum::<u64>(), runs);
        assert_eq!(p.counts[0], 250);
        for c in 0..p.cells.len() {
            let n = p.counts[c];
            for u in 0..units as u64 {
                let in_unit = (u..runs)
                    .step_by(units)
                    .filter(|&r| p.run_cell[r as usize] as usize == c)
                    .count() as f64;
                assert!(
                    (in_unit - n as f64 / units as f64).abs() < 1.0,
                    "class {c} unit {u}"
                );
            }
            // The class's strata are a permutation of 0..n.
            let mut s: Vec<u32> = (0..runs as usize)
                .filter(|&r| p.run_cell[r] as usize == c)
                .map(|r| p.run_stratum[r])
                .collect();
            s.sort_unstable();
            assert_eq!(s, (0..n as u32).collect::<Vec<_>>());
        }
        // Deterministic in the seed; another seed gives another arrangement.
        assert_eq!(
            p,
            BalancePlan::new(7, runs, units, 0.25, [1.0, 1.0], Some([1.0, 1.0, 2.0]))
        );
        let q = BalancePlan::new(8, runs, units, 0.25, [1.0, 1.0], Some([1.0, 1.0, 2.0]));
        assert_eq!(p.counts, q.counts);
        assert_ne!(p.run_cell, q.run_cell);
    }
}
