//! Adaptive explicit Runge–Kutta integration: Dormand–Prince 5(4) with dense output.
//!
//! The method is DOPRI5 as described by Hairer, Nørsett & Wanner, *Solving Ordinary
//! Differential Equations I* (2nd ed., Springer 1993), Sec. II.4–II.6 and their Fortran code
//! `DOPRI5`: the 7-stage Dormand–Prince (1980) pair with the first-same-as-last property
//! (FSAL), local extrapolation (the 5th-order solution is propagated), a PI step-size
//! controller (Gustafsson 1991, HNW Sec. IV.2) and the continuous extension of order 4 by
//! Shampine (1986) / Dormand–Prince (HNW Sec. II.6, the 5-coefficient form of `CONTD5`).
//!
//! ## Error norm
//! With stage derivatives k_j, step h and embedded-error weights ê_j = b_j − b̂_j,
//!
//! ```text
//! err = sqrt( (1/n) Σ_i ( h Σ_j ê_j k_{j,i} / sc_i )² ),   sc_i = atol_i + rtol · max(|y_i|, |y_new,i|)
//! ```
//!
//! A step is accepted when err ≤ 1. The next step is h_new = h / fac with
//! fac = clamp(err^(0.2 − 0.75 β) / err_old^β / 0.9, 1/10, 5), β = 0.04 (HNW defaults);
//! after a rejection h_new = h / min(5, err^(0.2 − 0.75 β) / 0.9) and the following accepted step
//! may not grow.
//!
//! ## Breakpoints (discontinuities of the right-hand side)
//! A mesh-stiffness jump makes f discontinuous in t. An adaptive method stepping blindly across
//! it rejects steps until h is tiny (docs/phasing.md). `integrate` therefore asks the caller for
//! the next discontinuity time t_b > t (`next_break`) and
//! - shortens the step that would cross t_b so that it ends exactly on t_b (a step that would
//!   overshoot by less than 1 % is stretched to t_b; one that would end within one further step
//!   of it is halved so that no sliver step remains);
//! - evaluates the stages of that step that sit at t_b (c₆ = c₇ = 1) at t_b − δ, and the first
//!   stage after the break at t_b + δ, with δ = min(256 ε (|t_b| + h), 10⁻⁶ h). So **the
//!   right-hand side is only ever sampled strictly inside a smooth segment**, and the system
//!   never has to decide on which side of a jump the exact time t_b lies (floating-point
//!   rounding of t_b would make that a coin toss). The error of the shift is h·δ·∂f/∂t within
//!   the smooth piece, far below any tolerance;
//! - restarts after t_b: the FSAL derivative (the left limit) is discarded and f is
//!   re-evaluated on the new segment; the step size proposed before the landing step was
//!   shortened is kept, times a restart factor 0.8 (the new segment may be stiffer).
//!
//! ## Dense output
//! On each accepted step [t, t + h], θ = (τ − t)/h,
//! y(τ) ≈ r₁ + θ (r₂ + (1 − θ)(r₃ + θ (r₄ + (1 − θ) r₅))) with r₁ = y, r₂ = y_new − y,
//! r₃ = h k₁ − r₂, r₄ = r₂ − h k₇ − r₃, r₅ = h Σ d_j k_j (HNW `CONTD5`, order 4, C¹ across
//! steps). It is evaluated only at the points of the uniform output grid.
//!
//! The hot loop does not allocate: every stage buffer lives in [`Dopri5`] and is reused across
//! steps and calls.
//!
//! ## Example
//! A unit oscillator whose stiffness doubles at t = 1 s, sampled at 10 Hz:
//!
//! ```
//! use gearsynth::integrate::{Dopri5, Dopri5Options, OdeSystem, OutputGrid};
//!
//! struct Osc;
//! impl OdeSystem for Osc {
//!     fn dim(&self) -> usize { 2 }
//!     fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
//!         let k = if t < 1.0 { 1.0 } else { 2.0 };
//!         d[0] = y[1];
//!         d[1] = -k * y[0];
//!     }
//! }
//!
//! let mut dopri = Dopri5::new(2, Dopri5Options::uniform(2, 1e-8, 1e-10)).unwrap();
//! let grid = OutputGrid { t_first: 0.0, dt: 0.1, n: 21 };
//! let mut x = vec![0.0; grid.n];
//! let stats = dopri
//!     .integrate(&mut Osc, 0.0, &[1.0, 0.0], 2.0, grid,
//!         |t| (t < 1.0).then_some(1.0),  // the one discontinuity
//!         |i, _t, y| x[i] = y[0])
//!     .unwrap();
//! assert!((x[10] - 1f64.cos()).abs() < 1e-7);
//! assert!(stats.rejected < 5);
//! ```

use crate::error::{Error, Result};
pub use crate::signals::IntegrationStats;

/// A first-order system y' = f(t, y).
pub trait OdeSystem {
    /// Number of state components n.
    fn dim(&self) -> usize;
    /// Write f(t, y) into `dydt` (both of length n). Called only with t strictly inside a smooth
    /// segment between breakpoints (see the module doc), never exactly on a breakpoint.
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]);
}

impl<S: OdeSystem + ?Sized> OdeSystem for &mut S {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        (**self).rhs(t, y, dydt)
    }
}

/// A system whose right-hand side is smooth between known breakpoints.
pub trait Breakpoints {
    /// The next discontinuity of the right-hand side strictly after t (s), if any.
    fn next_break(&self, t: f64) -> Option<f64>;
}

/// The one interface of the time integrators ([`Dopri5`], [`crate::expint::ExpIntegrator`]):
/// integrate a system `S` from (t0, y0) to t_end and report the state at every point of a
/// uniform output grid through `out(i, t_i, y(t_i))`, in order.
pub trait Integrator<S: ?Sized> {
    /// Integrate (see the trait doc); returns the step counters. Errors: `Error::Input` for
    /// inconsistent arguments, `Error::Numerical` for a NaN/∞ or diverging solution.
    fn integrate_grid(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        grid: OutputGrid,
        out: &mut dyn FnMut(usize, f64, &[f64]),
    ) -> Result<IntegrationStats>;

    /// Tell the integrator which parts of the reported state its caller reads: the
    /// displacements q_d with `dofs[d]` true, and the velocities only when `velocity`. An
    /// integrator whose output costs work per component (the exponential one maps modal
    /// coordinates to every reported component) may then leave the others at zero; the state it
    /// integrates is the same. The default reports everything.
    fn select_outputs(&mut self, dofs: &[bool], velocity: bool) {
        let _ = (dofs, velocity);
    }

    /// When the state carries integrals after [q, q̇, J] — the displacement integrals
    /// Q_d = ∫ (q_d − q_d(t0)) dt, then the impulse integrals K_j = ∫ (J_j − F_ref,j t) dt (see
    /// [`crate::simulate::simulate_fine`]) — the caller reads only the Q_d with
    /// `dofs[d]` true and the K_j with `meshes[j]` true (the others may be left at zero), and
    /// `force_ref` are the reference forces F_ref (N, one per mesh) of K, for an integrator
    /// that computes K itself. The default (an integrator that takes every rate from the
    /// system's right-hand side) integrates and reports everything and ignores `force_ref`.
    fn select_integrals(&mut self, dofs: &[bool], meshes: &[bool], force_ref: &[f64]) {
        let _ = (dofs, meshes, force_ref);
    }
}

impl<S: OdeSystem + Breakpoints + Clone> Integrator<S> for Dopri5 {
    /// [`Dopri5::integrate`] with the system's own breakpoints (asked of a clone, so that the
    /// system can be borrowed mutably by the stepper).
    fn integrate_grid(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        grid: OutputGrid,
        out: &mut dyn FnMut(usize, f64, &[f64]),
    ) -> Result<IntegrationStats> {
        let breaker = sys.clone();
        self.integrate(sys, t0, y0, t_end, grid, |t| breaker.next_break(t), out)
    }
}

/// Options of [`Dopri5`].
#[derive(Debug, Clone, PartialEq)]
pub struct Dopri5Options {
    /// Relative tolerance, in (0, 0.1].
    pub rtol: f64,
    /// Absolute tolerance per component (same unit as the component), each > 0; length n.
    pub atol: Vec<f64>,
    /// First step (s); `None` = the HNW starting-step heuristic.
    pub h_init: Option<f64>,
    /// Largest step (s), > 0 (may be +∞).
    pub h_max: f64,
    /// Number of leading components under error control, 1..=n (`None` = all). The rest are
    /// quadratures, z' = g(t, y) with g independent of z (e.g. the running integral of a
    /// force): they are integrated and interpolated like the others but never shorten a step.
    pub error_components: Option<usize>,
    /// Largest number of attempted (accepted + rejected) steps per `integrate` call, ≥ 1.
    pub max_steps: u64,
}

impl Dopri5Options {
    /// `rtol` and per-component `atol`, automatic first step, no step limit, 10⁸ steps.
    pub fn new(rtol: f64, atol: Vec<f64>) -> Self {
        Self {
            rtol,
            atol,
            h_init: None,
            h_max: f64::INFINITY,
            error_components: None,
            max_steps: 100_000_000,
        }
    }

    /// The same absolute tolerance for all `dim` components.
    pub fn uniform(dim: usize, rtol: f64, atol: f64) -> Self {
        Self::new(rtol, vec![atol; dim])
    }

    /// Check every field for a system of dimension `dim`; `Error::Input` names the field.
    pub fn validate(&self, dim: usize) -> Result<()> {
        if !(self.rtol.is_finite() && self.rtol > 0.0 && self.rtol <= 0.1) {
            return Err(Error::input(
                "rtol",
                format!("must be in (0, 0.1], got {}", self.rtol),
            ));
        }
        if self.atol.len() != dim {
            return Err(Error::input(
                "atol",
                format!(
                    "must have one entry per state component ({dim}), got {}",
                    self.atol.len()
                ),
            ));
        }
        if let Some((i, a)) = self
            .atol
            .iter()
            .enumerate()
            .find(|(_, a)| !(a.is_finite() && **a > 0.0))
        {
            return Err(Error::input(
                format!("atol[{i}]"),
                format!("must be finite and > 0, got {a}"),
            ));
        }
        if let Some(h) = self.h_init {
            if !(h.is_finite() && h > 0.0) {
                return Err(Error::input(
                    "h_init",
                    format!("must be finite and > 0 s, got {h}"),
                ));
            }
        }
        if self.h_max.is_nan() || self.h_max <= 0.0 {
            return Err(Error::input(
                "h_max",
                format!("must be > 0 s (may be infinite), got {}", self.h_max),
            ));
        }
        if let Some(ne) = self.error_components {
            if !(1..=dim).contains(&ne) {
                return Err(Error::input(
                    "error_components",
                    format!("must be in [1, {dim}], got {ne}"),
                ));
            }
        }
        if self.max_steps == 0 {
            return Err(Error::input("max_steps", "must be ≥ 1, got 0"));
        }
        Ok(())
    }
}

/// Uniform output grid t_i = t_first + i·dt, i = 0..n.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputGrid {
    /// Time of the first output sample (s), ≥ t0.
    pub t_first: f64,
    /// Sample spacing (s), > 0 when n > 1.
    pub dt: f64,
    /// Number of samples (0 = no output).
    pub n: usize,
}

impl OutputGrid {
    /// Time of sample i (s), computed as t_first + i·dt (no accumulated rounding).
    #[inline]
    pub fn time(&self, i: usize) -> f64 {
        self.t_first + i as f64 * self.dt
    }

    /// Time of the last sample (s), or `t_first` when n = 0.
    pub fn t_last(&self) -> f64 {
        if self.n == 0 {
            self.t_first
        } else {
            self.time(self.n - 1)
        }
    }
}

// Dormand–Prince 5(4) coefficients (HNW Table II.5.2 / DOPRI5).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error weights ê = b − b̂.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (HNW DOPRI5, CONTD5).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

// Step-size control (HNW defaults).
const SAFE: f64 = 0.9;
const FAC_MIN_INV: f64 = 5.0; // 1/fac1, fac1 = 0.2: h may shrink at most 5×
const FAC_MAX_INV: f64 = 0.1; // 1/fac2, fac2 = 10: h may grow at most 10×
/// PI exponent β. HNW's default 0.04 is kept: on `benches/integrator.rs` β = 0.08 removes most
/// stability-limited rejections of the smooth 42-state system (RHS evaluations −11 %) but costs
/// +21 % on the same system with jumping mesh springs and breakpoint landing.
const BETA: f64 = 0.04;
const EXPO1: f64 = 0.2 - BETA * 0.75;
/// Step-size factor applied when restarting after a breakpoint. A jump can make the new smooth
/// segment stiffer than the old; on the 8-jumps-per-mesh-cycle test system of
/// `tests/integrator.rs` a factor 0.8 removes nearly all first-step rejections after breaks
/// (51 → 2 of 140 restarts at rtol 1e-5) and lowers the RHS count by 5 %.
const RESTART_FACTOR: f64 = 0.8;
/// Consecutive steps with a non-finite error estimate tolerated (h /10 each) before giving up.
const MAX_NONFINITE: u32 = 12;

/// Dormand–Prince 5(4) integrator with its work buffers.
#[derive(Debug, Clone)]
pub struct Dopri5 {
    dim: usize,
    opts: Dopri5Options,
    y: Vec<f64>,
    y1: Vec<f64>,
    ys: Vec<f64>,
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    k5: Vec<f64>,
    k6: Vec<f64>,
    k7: Vec<f64>,
    r2: Vec<f64>,
    r3: Vec<f64>,
    r4: Vec<f64>,
    r5: Vec<f64>,
    yout: Vec<f64>,
    t: f64,
    h_next: f64,
    /// Run the stage loops from the AVX2 build (CPU feature detected in `new`).
    avx2: bool,
}

/// Outcome of one attempted step.
struct Trial {
    err: f64,
    finite: bool,
}

impl Dopri5 {
    /// An integrator for systems of dimension `dim` (validated options, buffers allocated once).
    pub fn new(dim: usize, opts: Dopri5Options) -> Result<Self> {
        if dim == 0 {
            return Err(Error::input("dim", "must be ≥ 1, got 0"));
        }
        opts.validate(dim)?;
        let z = || vec![0.0; dim];
        Ok(Self {
            dim,
            opts,
            y: z(),
            y1: z(),
            ys: z(),
            k1: z(),
            k2: z(),
            k3: z(),
            k4: z(),
            k5: z(),
            k6: z(),
            k7: z(),
            r2: z(),
            r3: z(),
            r4: z(),
            r5: z(),
            yout: z(),
            t: f64::NAN,
            h_next: f64::NAN,
            #[cfg(target_arch = "x86_64")]
            avx2: std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            avx2: false,
        })
    }

    /// State dimension n.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The options in use.
    pub fn options(&self) -> &Dopri5Options {
        &self.opts
    }

    /// State at the end of the last `integrate` call (t = [`Dopri5::time`]).
    pub fn state(&self) -> &[f64] {
        &self.y
    }

    /// Time reached by the last `integrate` call (NaN before the first call).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Step size the controller proposed at the end of the last call (s), e.g. as `h_init` of a
    /// continuation.
    pub fn last_step_proposal(&self) -> f64 {
        self.h_next
    }

    /// Integrate y' = f(t, y) from (t0, y0) to t_end.
    ///
    /// Writes the dense-output solution at every point of `grid` through `out(i, t_i, y(t_i))`
    /// (in order; the grid must lie in [t0, t_end]). `next_break(t)` returns the next
    /// discontinuity time of f strictly after t (or `None`); steps land exactly on it and the
    /// method restarts there (module doc). Returns the step counters of this call.
    ///
    /// Errors: `Error::Input` for a dimension mismatch, a non-finite y0, t_end < t0, a grid
    /// outside [t0, t_end] or a `next_break` answer not after t; `Error::Numerical` (message
    /// with t and the reason) when the state or derivative becomes NaN/∞, the step size
    /// underflows, or `max_steps` is exceeded.
    #[allow(clippy::too_many_arguments)]
    pub fn integrate<S, B, O>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        grid: OutputGrid,
        mut next_break: B,
        mut out: O,
    ) -> Result<IntegrationStats>
    where
        S: OdeSystem + ?Sized,
        B: FnMut(f64) -> Option<f64>,
        O: FnMut(usize, f64, &[f64]),
    {
        let n = self.dim;
        if sys.dim() != n {
            return Err(Error::input(
                "sys.dim",
                format!("system dimension {} ≠ integrator dimension {n}", sys.dim()),
            ));
        }
        if y0.len() != n {
            return Err(Error::input(
                "y0",
                format!("must have {n} entries, got {}", y0.len()),
            ));
        }
        if let Some(i) = y0.iter().position(|v| !v.is_finite()) {
            return Err(Error::input(
                format!("y0[{i}]"),
                format!("must be finite, got {}", y0[i]),
            ));
        }
        if !t0.is_finite() {
            return Err(Error::input("t0", format!("must be finite, got {t0}")));
        }
        if !(t_end.is_finite() && t_end >= t0) {
            return Err(Error::input(
                "t_end",
                format!("must be finite and ≥ t0 = {t0} s, got {t_end}"),
            ));
        }
        let span = t_end - t0;
        let grid_tol = 1e-9 * grid.dt.abs().max(span).max(f64::MIN_POSITIVE);
        if grid.n > 0 {
            if !grid.t_first.is_finite() || grid.t_first < t0 - grid_tol {
                return Err(Error::input(
                    "grid.t_first",
                    format!(
                        "must be in [t0, t_end] = [{t0}, {t_end}] s, got {}",
                        grid.t_first
                    ),
                ));
            }
            if grid.n > 1 && !(grid.dt.is_finite() && grid.dt > 0.0) {
                return Err(Error::input(
                    "grid.dt",
                    format!("must be finite and > 0 s, got {}", grid.dt),
                ));
            }
            if grid.t_last() > t_end + grid_tol {
                return Err(Error::input(
                    "grid.n",
                    format!(
                        "last output time {} s lies after t_end = {t_end} s",
                        grid.t_last()
                    ),
                ));
            }
        }

        let mut stats = IntegrationStats::default();
        self.y.copy_from_slice(y0);
        self.t = t0;
        let mut t = t0;
        let mut next_out = 0usize;

        // Output points at t0 (within rounding).
        while next_out < grid.n && grid.time(next_out) <= t0 + grid_tol {
            out(next_out, grid.time(next_out), &self.y);
            next_out += 1;
        }
        if span == 0.0 {
            self.h_next = self.opts.h_init.unwrap_or(0.0);
            return Ok(stats);
        }

        let eps = f64::EPSILON;
        let mut tb = query_break(&mut next_break, t)?;

        sys.rhs(t, &self.y, &mut self.k1);
        stats.rhs_evals += 1;
        if self.k1.iter().any(|v| !v.is_finite()) {
            return Err(Error::Numerical(format!(
                "DOPRI5: non-finite derivative f(t0, y0) at t = {t:.9e} s"
            )));
        }

        let mut h = match self.opts.h_init {
            Some(h) => h,
            None => {
                let h = self.initial_step(sys, t, &mut stats);
                if !h.is_finite() {
                    return Err(Error::Numerical(format!(
                        "DOPRI5: non-finite derivative in the starting-step estimate at t = {t:.9e} s"
                    )));
                }
                h
            }
        };
        h = h.min(self.opts.h_max).min(span);

        let mut facold: f64 = 1e-4;
        let mut reject = false;
        let mut nonfinite = 0u32;
        // A non-finite trial since the last break/start (reported on step-size underflow).
        let mut nonfinite_seen = false;

        loop {
            // The next target: a breakpoint before t_end, or t_end.
            let (target, at_break) = match tb {
                Some(b) if b < t_end => (b, true),
                _ => (t_end, false),
            };
            let gap = target - t;
            if gap <= 16.0 * eps * t.abs() {
                // Already there within rounding: no step possible or needed.
                t = target;
                if !at_break {
                    break;
                }
                tb = query_break(&mut next_break, t)?;
                let tr = t + nudge(t, h);
                sys.rhs(tr, &self.y, &mut self.k1);
                stats.rhs_evals += 1;
                continue;
            }

            if stats.steps + stats.rejected >= self.opts.max_steps {
                self.t = t;
                return Err(Error::Numerical(format!(
                    "DOPRI5: max_steps = {} exceeded at t = {t:.9e} s ({} accepted, {} rejected, h = {h:.3e} s)",
                    self.opts.max_steps, stats.steps, stats.rejected
                )));
            }
            if h <= 10.0 * eps * t.abs().max(span) || h.is_nan() {
                self.t = t;
                let why = if nonfinite_seen {
                    "after non-finite (NaN/inf) state or derivative values in rejected steps"
                } else {
                    "the solution varies too fast for the tolerances (divergence or a singularity)"
                };
                return Err(Error::Numerical(format!(
                    "DOPRI5: step size underflow at t = {t:.9e} s (h = {h:.3e} s): {why}"
                )));
            }

            let h_plan = h;
            let landing = t + 1.01 * h >= target;
            if landing {
                h = gap;
            } else if t + 2.0 * h > target {
                h = 0.5 * gap;
            }
            // Stages at c = 1 are sampled just left of a breakpoint (module doc).
            let t_hi = if landing && at_break {
                target - nudge(target, h)
            } else {
                t + h
            };

            let trial = self.step(sys, t, h, t_hi);
            stats.rhs_evals += 6;

            if !trial.finite {
                nonfinite += 1;
                nonfinite_seen = true;
                stats.rejected += 1;
                if nonfinite > MAX_NONFINITE {
                    self.t = t;
                    return Err(Error::Numerical(format!(
                        "DOPRI5: non-finite (NaN/inf) state or derivative at t = {t:.9e} s \
                         persisting down to step h = {h:.3e} s"
                    )));
                }
                h *= 0.1;
                reject = true;
                continue;
            }
            nonfinite = 0;

            let err = trial.err;
            let fac11 = err.powf(EXPO1);
            if err <= 1.0 {
                // Accepted.
                let fac = (fac11 / facold.powf(BETA) / SAFE).clamp(FAC_MAX_INV, FAC_MIN_INV);
                let mut hnew = h / fac;
                facold = err.max(1e-4);
                stats.steps += 1;
                let t_new = if landing { target } else { t + h };

                if next_out < grid.n && grid.time(next_out) <= t_new {
                    self.prepare_dense(h);
                    while next_out < grid.n {
                        let ti = grid.time(next_out);
                        if ti > t_new {
                            break;
                        }
                        let theta = ((ti - t) / (t_new - t)).clamp(0.0, 1.0);
                        self.dense(theta);
                        out(next_out, ti, &self.yout);
                        next_out += 1;
                    }
                }

                std::mem::swap(&mut self.y, &mut self.y1);
                std::mem::swap(&mut self.k1, &mut self.k7);
                t = t_new;

                hnew = hnew.min(self.opts.h_max);
                if reject {
                    hnew = hnew.min(h);
                }
                if landing && h < h_plan && !reject {
                    // The step was only short because it landed: keep the earlier proposal.
                    hnew = hnew.max(h_plan.min(self.opts.h_max));
                }
                reject = false;
                h = hnew;

                if landing {
                    if !at_break {
                        break;
                    }
                    // Restart on the new smooth segment: the FSAL derivative is a left limit.
                    // The new segment may be stiffer than the old one: start it a little
                    // more cautiously than the controller proposed.
                    h *= RESTART_FACTOR;
                    tb = query_break(&mut next_break, t)?;
                    let tr = t + nudge(t, h);
                    sys.rhs(tr, &self.y, &mut self.k1);
                    stats.rhs_evals += 1;
                }
            } else {
                // Rejected.
                h /= FAC_MIN_INV.min(fac11 / SAFE);
                reject = true;
                stats.rejected += 1;
            }
        }

        // Output points that rounding left just beyond the end (within grid_tol).
        while next_out < grid.n {
            out(next_out, grid.time(next_out), &self.y);
            next_out += 1;
        }
        self.t = t;
        self.h_next = h;
        Ok(stats)
    }

    /// One Dormand–Prince step (see [`Dopri5::step_body`]); on x86-64 CPUs with AVX2 the stage
    /// loops run from a 4-wide build of the same code (strict IEEE arithmetic, no FMA
    /// contraction: identical numbers on every CPU).
    fn step<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t: f64, h: f64, t_hi: f64) -> Trial {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only when the CPU reports AVX2 (see `new`).
            return unsafe { self.step_avx2(sys, t, h, t_hi) };
        }
        self.step_body(sys, t, h, t_hi)
    }

    /// [`Dopri5::step_body`] compiled with AVX2 enabled.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn step_avx2<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        t_hi: f64,
    ) -> Trial {
        self.step_body(sys, t, h, t_hi)
    }

    /// One Dormand–Prince step of size h from (t, y, k1 = f(t, y)); fills k2..k7 and y1.
    /// `t_hi` is the sample time of the stages with c = 1 (t + h, or just left of a break).
    #[inline(always)]
    fn step_body<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        t_hi: f64,
    ) -> Trial {
        let n = self.dim;
        // Re-slicing every buffer to exactly n lets the compiler drop the bounds checks.
        let y = &self.y[..n];
        let k1 = &self.k1[..n];
        let ys = &mut self.ys[..n];

        for i in 0..n {
            ys[i] = y[i] + h * A21 * k1[i];
        }
        sys.rhs(t + C2 * h, ys, &mut self.k2[..n]);
        let k2 = &self.k2[..n];
        for i in 0..n {
            ys[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        sys.rhs(t + C3 * h, ys, &mut self.k3[..n]);
        let k3 = &self.k3[..n];
        for i in 0..n {
            ys[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        sys.rhs(t + C4 * h, ys, &mut self.k4[..n]);
        let k4 = &self.k4[..n];
        for i in 0..n {
            ys[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        sys.rhs(t + C5 * h, ys, &mut self.k5[..n]);
        let k5 = &self.k5[..n];
        for i in 0..n {
            ys[i] =
                y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        sys.rhs(t_hi, ys, &mut self.k6[..n]);
        let k6 = &self.k6[..n];
        let y1 = &mut self.y1[..n];
        for i in 0..n {
            y1[i] =
                y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        sys.rhs(t_hi, y1, &mut self.k7[..n]);
        let k7 = &self.k7[..n];

        let rtol = self.opts.rtol;
        let atol = &self.opts.atol[..n];
        // Four interleaved partial sums (component i in lane i mod 4): the loop vectorises and
        // the add chain is a quarter as long as a sequential sum.
        let ne = self.opts.error_components.unwrap_or(n).min(n);
        let mut sum = [0.0f64; 4];
        let mut bad = [0.0f64; 4]; // NaN/∞ propagate into these sums
        for i in 0..ne {
            let e =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let sc = atol[i] + rtol * y[i].abs().max(y1[i].abs());
            let r = e / sc;
            sum[i % 4] += r * r;
            bad[i % 4] += 0.0 * (y1[i] + k7[i]);
        }
        // Quadratures: checked for NaN/∞ only.
        for i in ne..n {
            bad[i % 4] += 0.0 * (y1[i] + k7[i]);
        }
        let err = (((sum[0] + sum[1]) + (sum[2] + sum[3])) / ne as f64).sqrt();
        let bad = (bad[0] + bad[1]) + (bad[2] + bad[3]);
        Trial {
            err,
            finite: err.is_finite() && bad == 0.0,
        }
    }

    /// Dense-output coefficients r₂..r₅ of the just-computed step (y, y1, k's still in place).
    fn prepare_dense(&mut self, h: f64) {
        for i in 0..self.dim {
            let ydiff = self.y1[i] - self.y[i];
            let bspl = h * self.k1[i] - ydiff;
            self.r2[i] = ydiff;
            self.r3[i] = bspl;
            self.r4[i] = ydiff - h * self.k7[i] - bspl;
            self.r5[i] = h
                * (D1 * self.k1[i]
                    + D3 * self.k3[i]
                    + D4 * self.k4[i]
                    + D5 * self.k5[i]
                    + D6 * self.k6[i]
                    + D7 * self.k7[i]);
        }
    }

    /// yout = continuous extension at θ ∈ [0, 1] of the current step.
    fn dense(&mut self, theta: f64) {
        let th1 = 1.0 - theta;
        for i in 0..self.dim {
            self.yout[i] = self.y[i]
                + theta
                    * (self.r2[i] + th1 * (self.r3[i] + theta * (self.r4[i] + th1 * self.r5[i])));
        }
    }

    /// HNW starting step (DOPRI5 `HINIT`, order 5): h₀ = 0.01 ‖y₀‖/‖f₀‖, one explicit Euler
    /// step to estimate ‖y''‖, then h = min(100 h₀, (0.01 / max(‖f₀‖, ‖y''‖))^(1/5), h_max).
    /// Norms are unscaled sums over components weighted by sc_i = atol_i + rtol |y_i|.
    fn initial_step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        stats: &mut IntegrationStats,
    ) -> f64 {
        let rtol = self.opts.rtol;
        let ne = self.opts.error_components.unwrap_or(self.dim).min(self.dim);
        let mut dnf = 0.0;
        let mut dny = 0.0;
        for i in 0..ne {
            let sk = self.opts.atol[i] + rtol * self.y[i].abs();
            dnf += (self.k1[i] / sk).powi(2);
            dny += (self.y[i] / sk).powi(2);
        }
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(self.opts.h_max);
        for i in 0..self.dim {
            self.ys[i] = self.y[i] + h * self.k1[i];
        }
        sys.rhs(t + h, &self.ys, &mut self.k2);
        stats.rhs_evals += 1;
        let mut der2 = 0.0;
        for i in 0..ne {
            let sk = self.opts.atol[i] + rtol * self.y[i].abs();
            der2 += ((self.k2[i] - self.k1[i]) / sk).powi(2);
        }
        let der2 = der2.sqrt() / h;
        let der12 = der2.abs().max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(1.0 / 5.0)
        };
        (100.0 * h).min(h1).min(self.opts.h_max)
    }
}

/// Inward shift of stage sample times at a breakpoint t_b for a step of size h (module doc).
#[inline]
fn nudge(tb: f64, h: f64) -> f64 {
    (256.0 * f64::EPSILON * (tb.abs() + h.abs())).min(1e-6 * h.abs())
}

/// Ask for the next breakpoint after t and check the answer.
fn query_break(next_break: &mut impl FnMut(f64) -> Option<f64>, t: f64) -> Result<Option<f64>> {
    match next_break(t) {
        Some(b) if b.is_nan() || b <= t => Err(Error::input(
            "next_break",
            format!("must return a time strictly after t = {t:.17e} s, got {b:.17e}"),
        )),
        other => Ok(other),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Decay;
    impl OdeSystem for Decay {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
            d[0] = -y[0];
        }
    }

    #[test]
    fn exponential_decay_on_grid() {
        let mut d = Dopri5::new(1, Dopri5Options::uniform(1, 1e-10, 1e-12)).unwrap();
        let grid = OutputGrid {
            t_first: 0.0,
            dt: 0.1,
            n: 21,
        };
        let mut max_err: f64 = 0.0;
        let mut count = 0;
        let st = d
            .integrate(
                &mut Decay,
                0.0,
                &[1.0],
                2.0,
                grid,
                |_| None,
                |i, t, y| {
                    assert_eq!(i, count);
                    count += 1;
                    max_err = max_err.max((y[0] - (-t).exp()).abs());
                },
            )
            .unwrap();
        assert_eq!(count, 21);
        assert!(max_err < 1e-9, "max error {max_err}");
        assert!((d.time() - 2.0).abs() == 0.0);
        assert!(st.steps > 5 && st.rhs_evals >= 6 * st.steps);
    }

    /// y' = −y with the quadrature z' = y (z = 1 − e^{−t}).
    struct DecayWithIntegral;
    impl OdeSystem for DecayWithIntegral {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
            d[0] = -y[0];
            d[1] = y[0];
        }
    }

    #[test]
    fn quadrature_components_are_integrated_but_never_shorten_a_step() {
        let grid = OutputGrid {
            t_first: 0.0,
            dt: 0.1,
            n: 21,
        };
        let run = |sys: &mut dyn OdeSystem, opts: Dopri5Options| {
            let mut d = Dopri5::new(sys.dim(), opts).unwrap();
            let mut last = vec![];
            let y0 = [1.0, 0.0];
            let st = d
                .integrate(
                    sys,
                    0.0,
                    &y0[..sys.dim()],
                    2.0,
                    grid,
                    |_| None,
                    |_, _, y| last = y.to_vec(),
                )
                .unwrap();
            (st, last)
        };
        let (plain, _) = run(&mut Decay, Dopri5Options::uniform(1, 1e-8, 1e-10));
        // A quadrature with an absurdly tight tolerance would force tiny steps if it were
        // error-controlled; excluded, it changes nothing.
        let mut opts = Dopri5Options::new(1e-8, vec![1e-10, 1e-16]);
        opts.error_components = Some(1);
        let (quad, y) = run(&mut DecayWithIntegral, opts);
        assert_eq!(plain.steps, quad.steps);
        assert!(
            (y[1] - (1.0 - (-2.0f64).exp())).abs() < 1e-8,
            "z(2) = {}",
            y[1]
        );
        // Under error control the same tolerance does shorten the steps.
        let (controlled, _) = run(
            &mut DecayWithIntegral,
            Dopri5Options::new(1e-8, vec![1e-10, 1e-16]),
        );
        assert!(controlled.steps > plain.steps);
        let mut bad = Dopri5Options::uniform(2, 1e-8, 1e-10);
        bad.error_components = Some(3);
        assert!(Dopri5::new(2, bad).unwrap_err().is_input());
    }

    #[test]
    fn options_are_validated() {
        let bad = |o: Dopri5Options| match Dopri5::new(2, o) {
            Err(Error::Input(e)) => e.field,
            other => panic!("expected input error, got {other:?}"),
        };
        assert_eq!(bad(Dopri5Options::uniform(2, 0.0, 1.0)), "rtol");
        assert_eq!(bad(Dopri5Options::uniform(2, 0.2, 1.0)), "rtol");
        assert_eq!(bad(Dopri5Options::uniform(3, 1e-6, 1.0)), "atol");
        assert_eq!(bad(Dopri5Options::new(1e-6, vec![1.0, -1.0])), "atol[1]");
        let mut o = Dopri5Options::uniform(2, 1e-6, 1.0);
        o.h_max = 0.0;
        assert_eq!(bad(o.clone()), "h_max");
        o.h_max = 1.0;
        o.h_init = Some(f64::NAN);
        assert_eq!(bad(o.clone()), "h_init");
        o.h_init = None;
        o.max_steps = 0;
        assert_eq!(bad(o), "max_steps");
    }
}
