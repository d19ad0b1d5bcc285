//! Periodic, piecewise-smooth mesh-stiffness tables K(h) with O(1) lookup.
//!
//! h is the mesh-cycle coordinate: it advances by 1 per mesh period (one base pitch of roll).
//! A healthy mesh repeats every cycle; a cracked tooth makes the curve periodic over the Z
//! teeth of the cracked gear (docs/phasing.md, Chen & Shao 2013 Eqs. 20–21).
//!
//! The curve jumps where the number of tooth pairs in contact changes. The table stores, for
//! each uniform cell of width 1/`cells_per_cycle`, one cubic polynomial per smooth piece of the
//! cell (at most one jump per cell), fitted at the four Chebyshev points of the piece so that it
//! is never evaluated exactly on a jump. Evaluation is one floor, one branch and a Horner cubic:
//! no allocation and no search.

use crate::error::{Error, Result};

#[derive(Debug, Clone, Copy, PartialEq)]
struct Cell {
    /// Local coordinate in [0, 1) of the jump inside this cell, or 2.0 when there is none.
    split: f64,
    /// Cubic coefficients (in the cell-local coordinate l ∈ [0, 1]) left of the split.
    left: [f64; 4],
    /// Cubic coefficients right of the split.
    right: [f64; 4],
}

/// A periodic stiffness curve K(h) (N/m) over `period_cycles` mesh cycles.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshTable {
    period_cycles: u32,
    cells_per_cycle: u32,
    period: f64,
    inv_period: f64,
    inv_cell: f64,
    /// Index of the last cell, as f64 (for [`MeshTable::eval`]).
    last_cell: f64,
    cells: Vec<Cell>,
    /// Jump positions in [0, period), sorted.
    transitions: Vec<f64>,
    mean: f64,
    min: f64,
    max: f64,
    /// Mean of the healthy curve of the same mesh, when this table carries a fault.
    healthy_mean: Option<f64>,
}

/// Cubic through the values at the 4 Chebyshev points of [a, b], expressed in the cell-local
/// coordinate l = (h − h_cell)/Δ with Δ = cell width. `f` is evaluated only strictly inside.
fn fit_cubic(a: f64, b: f64, h_cell: f64, width: f64, f: &mut impl FnMut(f64) -> f64) -> [f64; 4] {
    // Chebyshev nodes of the first kind on [a, b].
    let mut xs = [0.0; 4];
    let mut ys = [0.0; 4];
    for k in 0..4 {
        let t = ((2 * k + 1) as f64 * std::f64::consts::PI / 8.0).cos();
        let h = 0.5 * (a + b) + 0.5 * (b - a) * t;
        xs[k] = (h - h_cell) / width;
        ys[k] = f(h);
    }
    // Newton divided differences, then expand to monomial coefficients.
    let mut d = ys;
    for j in 1..4 {
        for i in (j..4).rev() {
            d[i] = (d[i] - d[i - 1]) / (xs[i] - xs[i - j]);
        }
    }
    // p(l) = d0 + d1 (l−x0) + d2 (l−x0)(l−x1) + d3 (l−x0)(l−x1)(l−x2)
    let mut c = [d[3], 0.0, 0.0, 0.0]; // highest first, built by Horner on the Newton form
    for (deg, i) in (0..3).rev().enumerate() {
        // c(l) = c(l)·(l − x_i) + d_i
        let mut next = [0.0; 4];
        for k in 0..=deg {
            next[k] += c[k]; // times l → shifts degree up (stored highest first)
            next[k + 1] -= c[k] * xs[i];
        }
        next[deg + 1] += d[i];
        c = next;
    }
    // c is highest-degree first: c0 l³ + c1 l² + c2 l + c3.
    [c[3], c[2], c[1], c[0]]
}

#[inline(always)]
fn horner(c: &[f64; 4], l: f64) -> f64 {
    ((c[3] * l + c[2]) * l + c[1]) * l + c[0]
}

impl MeshTable {
    /// Build a table of `f` over `period_cycles` cycles with `cells_per_cycle` cells per cycle.
    ///
    /// `jumps` lists every position in [0, period) where `f` is discontinuous (the contact
    /// changes); `f` is smooth between them. It must be finite and positive everywhere.
    /// Cells are refined (doubled) until no cell holds more than one jump.
    pub fn from_fn(
        period_cycles: u32,
        cells_per_cycle: u32,
        jumps: &[f64],
        mut f: impl FnMut(f64) -> f64,
    ) -> Result<Self> {
        if period_cycles == 0 || cells_per_cycle == 0 {
            return Err(Error::input(
                "mesh table",
                "period and cell count must be positive",
            ));
        }
        let period = period_cycles as f64;
        let mut transitions: Vec<f64> = jumps
            .iter()
            .map(|&j| j - period * (j / period).floor())
            .collect();
        transitions.sort_by(|a, b| a.total_cmp(b));
        transitions.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let mut cpc = cells_per_cycle;
        loop {
            let ncell = (period_cycles * cpc) as usize;
            let mut counts = vec![0u32; ncell];
            for &t in &transitions {
                let i = ((t * cpc as f64) as usize).min(ncell - 1);
                counts[i] += 1;
            }
            if counts.iter().all(|&c| c <= 1) {
                break;
            }
            cpc *= 2;
            if cpc > 1 << 16 {
                return Err(Error::Numerical(
                    "mesh table: stiffness jumps closer than 1/65536 cycle".into(),
                ));
            }
        }
        let ncell = (period_cycles * cpc) as usize;
        let width = 1.0 / cpc as f64;
        let mut cells = Vec::with_capacity(ncell);
        let mut ti = 0;
        for i in 0..ncell {
            let h0 = i as f64 * width;
            let h1 = h0 + width;
            let jump = if ti < transitions.len() && transitions[ti] < h1 {
                let t = transitions[ti];
                ti += 1;
                Some(t)
            } else {
                None
            };
            let cell = match jump {
                Some(t) if t - h0 > 1e-9 * width && h1 - t > 1e-9 * width => Cell {
                    split: (t - h0) / width,
                    left: fit_cubic(h0, t, h0, width, &mut f),
                    right: fit_cubic(t, h1, h0, width, &mut f),
                },
                _ => {
                    let c = fit_cubic(h0, h1, h0, width, &mut f);
                    Cell {
                        split: 2.0,
                        left: c,
                        right: c,
                    }
                }
            };
            cells.push(cell);
        }
        let mut table = Self {
            period_cycles,
            cells_per_cycle: cpc,
            period,
            inv_period: 1.0 / period,
            inv_cell: cpc as f64,
            last_cell: (cells.len() - 1) as f64,
            cells,
            transitions,
            mean: 0.0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            healthy_mean: None,
        };
        table.summarise()?;
        Ok(table)
    }

    /// A constant stiffness `k` (N/m): period 1, no jumps (used with the mean-stiffness
    /// override and in tests).
    pub fn constant(k: f64) -> Result<Self> {
        Self::from_fn(1, 1, &[], |_| k)
    }

    fn summarise(&mut self) -> Result<()> {
        // Exact mean of the piecewise cubics; min/max from 16 samples per piece.
        let mut integral = 0.0;
        let width = 1.0 / self.inv_cell;
        for c in &self.cells {
            let int = |co: &[f64; 4], a: f64, b: f64| {
                let p =
                    |l: f64| l * (co[0] + l * (co[1] / 2.0 + l * (co[2] / 3.0 + l * co[3] / 4.0)));
                p(b) - p(a)
            };
            let s = c.split.min(1.0);
            integral += width * (int(&c.left, 0.0, s) + int(&c.right, s, 1.0));
            for (co, a, b) in [(&c.left, 0.0, s), (&c.right, s, 1.0)] {
                if b <= a {
                    continue;
                }
                for k in 0..=16 {
                    let v = horner(co, a + (b - a) * k as f64 / 16.0);
                    self.min = self.min.min(v);
                    self.max = self.max.max(v);
                }
            }
        }
        self.mean = integral / self.period;
        if !(self.min.is_finite() && self.max.is_finite() && self.min > 0.0) {
            return Err(Error::Numerical(format!(
                "mesh table is not finite and positive (min {}, max {})",
                self.min, self.max
            )));
        }
        Ok(())
    }

    /// K(h) (N/m) at mesh-cycle coordinate h (any real; the table is periodic).
    #[inline(always)]
    pub fn eval(&self, h: f64) -> f64 {
        let x = h - self.period * (h * self.inv_period).floor();
        let u = x * self.inv_cell;
        // i = ⌊u⌋ limited to the last cell, as `(u as usize).min(len − 1)` for every finite u
        // (x may round to one period, or a hair below 0), without the saturating conversion's
        // range checks; a NaN h still gives NaN (through l).
        let uc = u.max(0.0).min(self.last_cell);
        // SAFETY: uc is finite and in [0, len − 1] (f64::max returns 0.0 for a NaN u).
        let i = unsafe { uc.to_int_unchecked::<usize>() };
        let l = u - i as f64;
        // SAFETY: i ≤ len − 1 (above); a table has at least one cell.
        let c = unsafe { self.cells.get_unchecked(i) };
        if l < c.split {
            horner(&c.left, l)
        } else {
            horner(&c.right, l)
        }
    }

    /// Period of the table in mesh cycles (1 healthy; Z of the cracked gear otherwise).
    pub fn period_cycles(&self) -> u32 {
        self.period_cycles
    }

    /// Cells per mesh cycle after refinement.
    pub fn cells_per_cycle(&self) -> u32 {
        self.cells_per_cycle
    }

    /// Positions in [0, period) where the stiffness jumps (contact changes), sorted.
    pub fn transitions(&self) -> &[f64] {
        &self.transitions
    }

    /// The first jump position strictly greater than `h` (unwrapped, i.e. may exceed the
    /// period), or `None` for a table without jumps. Lets an integrator land steps on jumps.
    pub fn next_transition_after(&self, h: f64) -> Option<f64> {
        if self.transitions.is_empty() {
            return None;
        }
        let base = self.period * (h * self.inv_period).floor();
        let x = h - base;
        let idx = self.transitions.partition_point(|&t| t <= x);
        Some(if idx < self.transitions.len() {
            base + self.transitions[idx]
        } else {
            base + self.period + self.transitions[0]
        })
    }

    /// Mean over the period (N/m), exact for the stored piecewise cubic.
    pub fn mean(&self) -> f64 {
        self.mean
    }

    /// Mean of the healthy curve of the same mesh (N/m): set by the stiffness module on faulted
    /// tables ([`MeshTable::with_healthy_mean`]), otherwise equal to [`MeshTable::mean`]. The
    /// modal analysis uses it so that a fault does not shift the mean-stiffness modes.
    pub fn healthy_mean(&self) -> f64 {
        self.healthy_mean.unwrap_or(self.mean)
    }

    /// Record the healthy mean of the same mesh on a faulted table.
    pub fn with_healthy_mean(mut self, mean: f64) -> Self {
        self.healthy_mean = Some(mean);
        self
    }

    /// Minimum (N/m).
    pub fn min(&self) -> f64 {
        self.min
    }

    /// Maximum (N/m).
    pub fn max(&self) -> f64 {
        self.max
    }

    /// `n` uniformly spaced samples (h, K(h)) over one period, for CSV and plots.
    pub fn samples(&self, n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| {
                let h = self.period * i as f64 / n as f64;
                (h, self.eval(h))
            })
            .collect()
    }

    /// The same curve scaled by `factor` (unit-to-unit stiffness spread).
    pub fn scaled(&self, factor: f64) -> Self {
        let mut t = self.clone();
        for c in &mut t.cells {
            for v in c.left.iter_mut().chain(c.right.iter_mut()) {
                *v *= factor;
            }
        }
        t.mean *= factor;
        t.healthy_mean = t.healthy_mean.map(|m| m * factor);
        t.min *= factor;
        t.max *= factor;
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_table() {
        let t = MeshTable::constant(4e8).unwrap();
        for h in [-3.2, 0.0, 0.5, 17.9] {
            assert!((t.eval(h) - 4e8).abs() < 1e-3);
        }
        assert!((t.mean() - 4e8).abs() < 1e-3);
        assert!(t.next_transition_after(0.3).is_none());
    }

    #[test]
    fn square_wave_with_smooth_pieces() {
        // Double contact on [0, 0.6), single on [0.6, 1): smooth pieces with jumps.
        let f = |h: f64| {
            let x = h - h.floor();
            if x < 0.6 {
                5e8 + 1e7 * (x * 3.0).sin()
            } else {
                3e8 + 2e7 * x * x
            }
        };
        let t = MeshTable::from_fn(2, 64, &[0.0, 0.6, 1.0, 1.6], f).unwrap();
        for i in 0..2000 {
            let h = -1.0 + 4.0 * i as f64 / 2000.0 + 1e-7;
            let e = (t.eval(h) - f(h)).abs() / f(h);
            assert!(e < 1e-9, "h = {h}: rel err {e}");
        }
        // Exact mean of f over one cycle.
        let m =
            0.6 * 5e8 + 1e7 * (1.0 - (1.8f64).cos()) / 3.0 + 0.4 * 3e8 + 2e7 * (1.0 - 0.216) / 3.0;
        assert!((t.mean() - m).abs() / m < 1e-9);
        // sin(3x) peaks at 3x = π/2 inside [0, 0.6).
        assert!((t.max() - (5e8 + 1e7)).abs() < 1e3);
        assert!(t.min() >= 3e8 - 1.0 && t.min() < 3e8 + 0.4 * 2e7);
        assert_eq!(t.next_transition_after(0.1), Some(0.6));
        assert_eq!(t.next_transition_after(1.7), Some(2.0));
        assert_eq!(t.next_transition_after(3.7), Some(4.0));
    }

    #[test]
    fn close_jumps_refine_cells() {
        let t = MeshTable::from_fn(1, 4, &[0.1, 0.12], |h| {
            let x = h - h.floor();
            if (0.1..0.12).contains(&x) {
                1.0
            } else {
                2.0
            }
        })
        .unwrap();
        assert!(t.cells_per_cycle() >= 64);
        assert!((t.eval(0.11) - 1.0).abs() < 1e-12);
        assert!((t.eval(0.13) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_nonpositive() {
        assert!(MeshTable::from_fn(1, 8, &[], |_| -1.0).is_err());
    }
}
