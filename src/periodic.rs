//! Healthy baselines from the periodic steady state (cheaper healthy twins).
//!
//! At constant speed and torque a healthy gearbox is a linear system with coefficients periodic
//! in the mesh cycle: every mesh stiffness and every transmission error is a function of the
//! mesh phase, and all meshes share the mesh period T_m = 1/f_m (Eq. 5). Its settled response is
//! then T_m-periodic, and so is every band-limited output of [`antialias::simulate`] (the FIR is
//! time-invariant). A faulted run of a dataset needs its healthy twin over the whole record
//! (the Eq. 25 / NA4 baseline and the SNR reference); instead of a second full simulation the
//! twin is simulated over the same settling interval and [`FIT_PERIODS`] mesh periods, and each
//! output series x is written as a function of the mesh phase φ_n = frac(n f_m / f_s):
//!
//! ```text
//! x_n = X(φ_n),   X(φ) = a₀ + Σ_{k=1..K} (a_k cos 2πkφ + b_k sin 2πkφ)
//! ```
//!
//! fitted by least squares over the fit interval (minimum norm, through the pseudo-inverse).
//! X is the FIR-filtered continuous output, so K reaches the stop band of the anti-alias filter
//! (harmonics up to 1.25× the frequency where |H| falls below 1e-3, ≈ 13 kHz at f_s = 20 kHz),
//! beyond the output Nyquist frequency: the decimated record holds those harmonics as aliases
//! at frequencies that are not mesh harmonics (on chen2013 the 29th, 10 150 Hz, appears at
//! 9 850 Hz with 0.4 % of the planet acceleration's power), and in the phase domain they stay
//! apart. X is evaluated over the full record through a table of one mesh period (inverse FFT
//! on ≥ 64 (K + 1) points) and four-point Lagrange interpolation (relative error ≈ 2e-6 at the
//! highest harmonic, (2πK/L)⁴/24 · 9/16). Angles are their nominal ramp 2π f t plus a periodic
//! part; they are point samples, not filtered, so their vibratory part above the fitted
//! harmonics is lost (chen2013: ≤ 4e-5 rad, 2e-4 of a sun tooth pitch).
//!
//! **Where it holds** is measured on every run, not assumed: the reconstruction error on the
//! fit interval, RMS of (x − x̂) over the standard deviation of x (floored at 1e-6 of the
//! largest in its family, for series that vanish by symmetry), is computed for every
//! displacement, velocity, acceleration and mesh-force series, and when the worst exceeds
//! [`RESIDUAL_TOL`] (an unsettled transient, a non-periodic input) the caller gets `None` and
//! simulates in full. Ramps, speed and torque fluctuations and cracked tables (period Z mesh
//! cycles) and a sun run-out are never periodic in T_m and are always simulated in full. Measured on the
//! paper's case (chen2013, 1000 rpm, 1 s) against the full twin: see
//! `tests/periodic_baseline.rs`.
//!
//! The periodic twin has no `mesh_stiffness` series (point samples of a jump function cannot be
//! moved by a fraction of a sample); nothing downstream of the pipeline's twin reads them.

use std::f64::consts::PI;

use nalgebra::{DMatrix, DVector};
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

use crate::antialias::{self, AntiAlias};
use crate::config::{Gearbox, Operating, Simulation, SpeedProfileKind};
use crate::error::Result;
use crate::signals::{OutputSet, SimResult};
use crate::stiffness::FaultTables;

/// Mesh periods simulated after the settling interval for the harmonic fit.
pub const FIT_PERIODS: f64 = 16.0;

/// Largest fit size (unknowns 2K + 1); slower runs (more harmonics below the anti-alias stop
/// band) are simulated in full.
pub const MAX_UNKNOWNS: usize = 301;

/// Largest accepted reconstruction error on the fit interval (relative RMS, worst series).
pub const RESIDUAL_TOL: f64 = 1e-2;

/// True when the run is periodic in the mesh cycle: constant speed, constant torque, every
/// mesh table of period one mesh cycle (healthy), and no sun run-out (which turns once per sun
/// revolution relative to the carrier; planet position errors are constant and keep it).
pub fn mesh_periodic(gb: &Gearbox, tables: &FaultTables, op: &Operating) -> bool {
    gb.sun_runout == 0.0
        && op.speed_profile == SpeedProfileKind::Constant
        && op.torque_fluctuation_nm == 0.0
        && tables
            .sun_planet
            .iter()
            .chain(&tables.ring_planet)
            .all(|t| t.period_cycles() == 1)
}

/// What [`simulate_periodic`] found.
#[derive(Debug, Clone)]
pub enum Periodic {
    /// Not periodic in the mesh cycle, or too short a record for a saving: simulate in full.
    NotApplicable,
    /// Periodic in principle, but the worst relative fit residual exceeds [`RESIDUAL_TOL`].
    Rejected {
        /// Worst relative fit residual.
        residual: f64,
    },
    /// The run rebuilt from its periodic steady state.
    Accepted {
        /// The band-limited run over the full record (no `mesh_stiffness`).
        sim: Box<SimResult>,
        /// Worst relative fit residual.
        residual: f64,
    },
}

/// A band-limited run from its periodic steady state (module doc), with the series of
/// `outputs` (all when `None`, [`antialias::simulate_outputs`]).
pub fn simulate_periodic(
    gb: &Gearbox,
    tables: &FaultTables,
    op: &Operating,
    sim: &Simulation,
    aa: &AntiAlias,
    outputs: Option<&OutputSet>,
) -> Result<Periodic> {
    if !mesh_periodic(gb, tables, op) {
        return Ok(Periodic::NotApplicable);
    }
    let fs = sim.sampling_rate_hz;
    let n_full = ((sim.duration_s * fs).round() as usize).max(1);
    let kin = gb.kinematics(op.speed_rpm);
    let fm = kin.f_m;
    let n_fit = (FIT_PERIODS * fs / fm).ceil() as usize;
    if 2 * n_fit > n_full {
        return Ok(Periodic::NotApplicable);
    }
    let short = Simulation {
        duration_s: n_fit as f64 / fs,
        ..*sim
    };
    // The fit interval is short: all series are filtered and checked, whatever `outputs` asks
    // for, so that whether the twin is accepted does not depend on the sensor configuration.
    let fit = antialias::simulate(gb, tables, op, &short, aa)?;
    if fit.len() != n_fit {
        return Ok(Periodic::NotApplicable);
    }
    // Harmonics up to where the anti-alias FIR has reached its stop band; above f_s/2 they
    // alias at the output rate, and the fit in the mesh-phase domain keeps them apart.
    let f_in = fs * aa.oversampling as f64;
    let mut f_lim = aa.cutoff_fraction * fs;
    while f_lim < 0.5 * f_in && aa.magnitude(f_lim, fs) > 1e-3 {
        f_lim += 0.01 * fs;
    }
    let k_max = ((1.25 * f_lim).min(0.5 * f_in) / fm).floor() as usize;
    let Some(model) = HarmonicModel::new(fm, fs, n_fit, k_max) else {
        return Ok(Periodic::NotApplicable);
    };
    let masks = outputs.map(|o| o.masks(&fit.dof_names, &fit.mesh_names));
    let mut worst = 0.0f64;
    // Residuals relative to the series' own variation, floored at 1e-6 of the largest of its
    // family (a series that is zero by symmetry has only rounding noise); wanted series are
    // evaluated over the full record, the others left empty.
    let mut extend = |series: &[Vec<f64>], family: usize| -> Vec<Vec<f64>> {
        let scale = series.iter().map(|x| sd(x)).fold(0.0, f64::max);
        series
            .iter()
            .enumerate()
            .map(|(i, x)| {
                let (table, r) = model.fit(x);
                let rel = r / sd(x).max(1e-6 * scale).max(f64::MIN_POSITIVE);
                worst = worst.max(rel);
                if masks.as_ref().is_none_or(|m| m[family][i]) {
                    (0..n_full).map(|n| model.eval(&table, n)).collect()
                } else {
                    Vec::new()
                }
            })
            .collect()
    };
    let displacement = extend(&fit.displacement, 0);
    let velocity = extend(&fit.velocity, 1);
    let acceleration = extend(&fit.acceleration, 2);
    let mesh_force = extend(&fit.mesh_force, 3);
    if worst.is_nan() || worst > RESIDUAL_TOL {
        return Ok(Periodic::Rejected { residual: worst });
    }
    // Angles: nominal ramp (slope 2π f) plus a periodic part.
    let angle = |a: &[f64], f: f64| -> Vec<f64> {
        let w = 2.0 * PI * f / fs;
        let p: Vec<f64> = a
            .iter()
            .enumerate()
            .map(|(n, v)| v - w * n as f64)
            .collect();
        let (y, _) = model.extend(&p, n_full);
        y.iter()
            .enumerate()
            .map(|(n, v)| v + w * n as f64)
            .collect()
    };
    let carrier_angle = angle(&fit.carrier_angle, kin.f_c);
    let sun_angle = angle(&fit.sun_angle, kin.f_s);
    Ok(Periodic::Accepted {
        sim: Box::new(SimResult {
            sampling_rate_hz: fs,
            t0: fit.t0,
            dof_names: fit.dof_names,
            displacement,
            velocity,
            acceleration,
            mesh_names: fit.mesh_names,
            mesh_force,
            mesh_stiffness: Vec::new(),
            carrier_angle,
            sun_angle,
            planet_angles: fit.planet_angles,
            kinematics: fit.kinematics,
            stats: fit.stats,
        }),
        residual: worst,
    })
}

/// The fit and evaluation operators of one run (shared by all its series).
struct HarmonicModel {
    /// Least-squares fit operator (2K + 1) × n_fit: [a₀, a₁, b₁, …] = P x.
    pinv: DMatrix<f64>,
    /// Harmonics 0..=k_max.
    k_max: usize,
    /// Mesh cycles per output sample, f_m / f_s.
    cycles_per_sample: f64,
    /// Table points per mesh period.
    table_len: usize,
    fft: std::sync::Arc<dyn rustfft::Fft<f64>>,
}

impl HarmonicModel {
    /// `k_max` harmonics fitted on `n_fit` samples at f_m / f_s mesh cycles per sample; `None`
    /// when the system is too large for the fit to save time.
    fn new(fm: f64, fs: f64, n_fit: usize, k_max: usize) -> Option<Self> {
        let cols = 2 * k_max + 1;
        if cols > MAX_UNKNOWNS || n_fit < 2 * cols {
            return None;
        }
        let cps = fm / fs;
        let a = DMatrix::from_fn(n_fit, cols, |n, c| {
            if c == 0 {
                return 1.0;
            }
            let k = c.div_ceil(2);
            let ph = 2.0 * PI * ((k as f64 * cps * n as f64) % 1.0);
            if c % 2 == 1 {
                ph.cos()
            } else {
                ph.sin()
            }
        });
        // Pseudo-inverse: harmonics that alias onto each other at f_s (a rational f_m / f_s
        // with a small denominator) are not separable; the minimum-norm fit still reproduces
        // every sample, since later samples repeat the same phases.
        let pinv = a.svd(true, true).pseudo_inverse(1e-9 * n_fit as f64).ok()?;
        let table_len = (64 * (k_max + 1)).next_power_of_two();
        let fft = FftPlanner::new().plan_fft_inverse(table_len);
        Some(Self {
            pinv,
            k_max,
            cycles_per_sample: cps,
            table_len,
            fft,
        })
    }

    /// Fit x (the n_fit samples of the fit interval): the table of X over one mesh period and
    /// the RMS fit residual on the fit interval.
    fn fit(&self, x: &[f64]) -> (Vec<f64>, f64) {
        let l = self.table_len;
        let coef = &self.pinv * DVector::from_column_slice(x);
        let mut spec = vec![Complex::new(0.0, 0.0); l];
        spec[0] = Complex::new(coef[0], 0.0);
        for k in 1..=self.k_max {
            // a cos θ + b sin θ = Re((a − i b) e^{iθ}).
            spec[k] = Complex::new(coef[2 * k - 1], -coef[2 * k]);
        }
        self.fft.process(&mut spec);
        let table: Vec<f64> = spec.iter().map(|c| c.re).collect();
        let e2: f64 = x
            .iter()
            .enumerate()
            .map(|(n, &v)| (v - self.eval(&table, n)).powi(2))
            .sum();
        (table, (e2 / x.len() as f64).sqrt())
    }

    /// X(φ_n) from its table, four-point Lagrange interpolation on nodes −1, 0, 1, 2.
    #[inline]
    fn eval(&self, table: &[f64], n: usize) -> f64 {
        let l = self.table_len;
        let pos = (self.cycles_per_sample * n as f64).fract() * l as f64;
        let i = pos.floor() as usize;
        let s = pos - i as f64;
        let at = |j: isize| table[(i as isize + j).rem_euclid(l as isize) as usize];
        let (ym, y0, y1, y2) = (at(-1), at(0), at(1), at(2));
        -s * (s - 1.0) * (s - 2.0) / 6.0 * ym + (s + 1.0) * (s - 1.0) * (s - 2.0) / 2.0 * y0
            - (s + 1.0) * s * (s - 2.0) / 2.0 * y1
            + (s + 1.0) * s * (s - 1.0) / 6.0 * y2
    }

    /// Fit x and evaluate the series at n = 0..n_out; also the RMS fit residual.
    fn extend(&self, x: &[f64], n_out: usize) -> (Vec<f64>, f64) {
        let (table, r) = self.fit(x);
        ((0..n_out).map(|n| self.eval(&table, n)).collect(), r)
    }
}

/// Standard deviation of a series.
fn sd(x: &[f64]) -> f64 {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(fm: f64, fs: f64, k_max: usize) -> (HarmonicModel, usize) {
        let n_fit = (FIT_PERIODS * fs / fm).ceil() as usize;
        (HarmonicModel::new(fm, fs, n_fit, k_max).unwrap(), n_fit)
    }

    #[test]
    fn harmonic_series_is_fitted_and_extended_exactly_with_aliased_harmonics() {
        let (fm, fs) = (351.3, 20_000.0);
        let (m, n_fit) = model(fm, fs, 40);
        // Harmonic 31 (10.9 kHz) lies above the output Nyquist frequency.
        let f = |n: usize| {
            let t = n as f64 / fs;
            1.5 + (2.0 * PI * fm * t).sin() + 0.3 * (2.0 * PI * 7.0 * fm * t + 0.4).cos()
                - 0.01 * (2.0 * PI * 25.0 * fm * t).sin()
                + 0.02 * (2.0 * PI * 31.0 * fm * t).cos()
        };
        let x: Vec<f64> = (0..n_fit).map(f).collect();
        let (y, r) = m.extend(&x, 20_000);
        assert!(r < 1e-6, "fit residual {r}");
        let err = (0..20_000).map(|n| (y[n] - f(n)).abs()).fold(0.0, f64::max);
        assert!(err < 1e-5, "max extension error {err}");
    }

    #[test]
    fn a_decaying_transient_is_reported_as_residual() {
        let (fm, fs) = (351.3, 20_000.0);
        let (m, n_fit) = model(fm, fs, 40);
        let x: Vec<f64> = (0..n_fit)
            .map(|n| {
                let t = n as f64 / fs;
                (2.0 * PI * fm * t).sin() + 0.05 * (-t / 0.02).exp() * (2.0 * PI * 913.0 * t).sin()
            })
            .collect();
        let (_, r) = m.extend(&x, 100);
        assert!(
            r / sd(&x) > RESIDUAL_TOL,
            "residual {r} should flag the transient"
        );
    }
}
