//! Runs at constant speed and torque from one period of their steady state.
//!
//! At constant speed and torque the lumped model is a linear system whose coefficients and
//! inputs are periodic: every mesh stiffness is a function of the mesh phase with the period of
//! its table (one mesh cycle healthy, Z mesh cycles with a crack on a gear of Z teeth: the
//! cracked tooth meets the same mesh again after one revolution relative to the carrier), every
//! transmission error repeats each mesh cycle, planet position errors are constant, and a sun
//! run-out turns once per revolution of the sun relative to the carrier (Z_s mesh cycles). After
//! the settling transient has decayed the response is periodic with P = L / f_m for any L that
//! is a multiple of all these periods, and so is every band-limited output of
//! [`antialias::simulate`], whose filters are time-invariant.
//!
//! [`simulate_periodic`] therefore integrates the settling interval and **one period** P, on a
//! fine grid of N points per period chosen commensurate with it (N the smallest even 2ᵃ3ᵇ5ᶜ
//! with N ≥ P · R f_s, so its spacing is at most that of the oversampled grid of
//! [`antialias::simulate`]; the integrator takes the same steps of at most
//! [`crate::expint::MAX_STEP_S`] as there, three per two fine spacings, so N even makes a
//! period a whole number of steps). Like a full run it reads no point samples of the
//! state: the integrator carries the integrals Q_d = ∫ (q_d − q_d(0)) dt of the DOFs and
//! K_j = ∫ (J_j − F_ref,j t) dt of the mesh impulses J_j = ∫ F_j dt (see [`antialias`]), and
//! their differences over each fine interval of length h = P/N are **box means**,
//! b_i = (Q(t_{i+1}) − Q(t_i))/h, the mean of q − q(0) over the interval (of J − F_ref t for
//! K). The box means of q − q(0) are periodic; those of J − F_ref t carry a linear trend
//! (F̄_j − F_ref,j)(t_i + h/2), F̄_j the mean force, which is measured over the period, removed
//! and added back as a constant force. Their transform over one period (one real FFT) gives
//! the Fourier coefficients of the box-averaged series, which are those of x itself times the
//! box response
//!
//! ```text
//! B(f) = e^{iπ f h} sin(π f h)/(π f h),   X_k = B(f_k)⁻¹ · (1/N) Σ_i b_i e^{−2πi k i/N},  f_k = k/P
//! ```
//!
//! (k = 0 … N/2; B has no zero below f = 1/h). A harmonic above N/(2P) folds onto harmonic
//! f_a with the weight B(f)/B(f_a) ≈ f_a/f instead of 1, so, with the derivatives below, an
//! image reaches an acceleration weighted by (f_a/f)³ and a force by (f_a/f)², as in a full
//! run. An anti-alias chain —
//! the low-pass FIR t_j of the series' family on the grid of spacing Δ = 1/(R f_s) (the
//! low-pass, or the low-pass followed by the first or second derivative stencil,
//! `antialias::output_taps`) centred on the output instant, decimation — acts on each
//! harmonic as its frequency response (a full run applies the same responses in the band, to
//! derivatives of the integrals, see [`antialias`]):
//!
//! ```text
//! y(t) = Σ_k X_k H(f_k) e^{2πi f_k (t − t_s)},   H(f) = Σ_j t_j e^{2πi f (j − c) Δ}
//! ```
//!
//! (c the centre tap). y is tabulated over one period by an inverse real FFT on 2N points and
//! read at the output instants t_n = t_s + n / f_s by four-point Lagrange interpolation
//! (relative error at most (2π f P/(2N))⁴ · 9/384 ≈ 2e-4 at 8 kHz; a table twice as dense
//! changes no printed digit of `examples/fold_at_sensor.rs`). The displacement adds q(0) back,
//! the force F_ref + F̄ − F_ref (the derivative filters pass constants as zero). Angles,
//! which are point samples and not filtered, are their nominal ramp 2π f t plus a periodic
//! part read from the fine grid by the same interpolation.
//!
//! This is exact up to the interpolation above and the weakened images of the commensurate
//! grid, which fold onto harmonics of 1/P, i.e. onto the mesh lines and their sidebands, not
//! between them. Against the full simulation (whose own images fold between the mesh lines)
//! the worst series differs by ≤ 6.2e-4 relative RMS in band with four planets, and by
//! 0.37–0.53 % on the sun–planet forces of three and five planets, whose sun meshes are in
//! phase (`tests/periodic_baseline.rs`); at a housing accelerometer by 0.23 % of its RMS, the
//! same as a full run at R = 4 differs from the form on a twice finer grid (0.21 %, 0.03 % at
//! R = 8; `examples/fold_at_sensor.rs`). Up to gearsynth 0.9.0 this form differentiated point
//! samples of q and J on a grid twice as fine, and differed from the full run by 1.1e-3
//! (four planets), 0.8–1.1 % (three and five) and 0.65 % at the accelerometer.
//!
//! **Where it holds** is checked on every run, not assumed: the fine record runs N/32 points
//! (at least 8) past the period, and the RMS difference x(t + P) − x(t) of the box means of
//! every computed displacement over them, relative to the series' standard deviation over the period (floored at
//! 1e-6 of the largest displacement series, for series that vanish by symmetry), must stay
//! below [`RESIDUAL_TOL`]: an undecayed transient or an input that is not P-periodic shows there.
//! Otherwise the caller gets [`Periodic::Rejected`] and simulates in full. Ramps, speed and
//! torque fluctuations are never periodic and are [`Periodic::NotApplicable`], as is a period
//! that saves too little (settle + P > [`MAX_SHARE`] of settle + record).
//!
//! The dataset pipeline uses it for both simulations of a constant-speed run, with periods that
//! do not depend on the run's label: the run itself with L = lcm(Z_s, Z_p) ([`record_cycles`],
//! a multiple of every crack's period and of the run-out's) and its always-healthy twin with
//! the healthy period ([`period_cycles`]: 1, or Z_s with a run-out). A healthy and a faulted run
//! are thus computed the same way, and their numerical floors cannot tell their labels apart.
//!
//! The result has no `mesh_stiffness` series (point samples of a jump function cannot be moved
//! by a fraction of a sample); nothing downstream of the pipeline reads them.

use std::f64::consts::PI;

use realfft::RealFftPlanner;
use rustfft::num_complex::Complex;

use crate::antialias::{self, AntiAlias};
use crate::config::{Gearbox, Operating, Simulation, SpeedProfileKind};
use crate::error::{Error, Result};
use crate::signals::{OutputSet, SimResult};
use crate::simulate::{self, StiffnessSamples};
use crate::stiffness::FaultTables;

/// Largest accepted periodicity residual (relative RMS of x(t + P) − x(t), worst displacement).
pub const RESIDUAL_TOL: f64 = 1e-3;

/// The periodic form is used only where settle + P is at most this share of settle + record.
pub const MAX_SHARE: f64 = 0.75;

/// Largest number of fine points per period (memory: a few series of this length at a time).
pub const MAX_POINTS: usize = 1 << 22;

/// Fine points per period over points of the oversampled grid of a full run. 1: the same
/// spacing (to the rounding up to 2ᵃ3ᵇ5ᶜ points), so the same steps and the same weight of the
/// grid's images as a full run (module doc). Measured 2026-12-20 (`examples/sim_profile.rs
/// periodic`, callgrind): 2 costs 8.7 % more instructions (6.17e8 against 5.68e8 for the
/// chen2013 run) and lowers the form's own floor at a housing accelerometer from 0.19 % to
/// 0.03 % of the RMS, below what any full run at R = 4 has (0.21 %).
const FINE_FACTOR: usize = 1;

/// Table points per fine point of the period (the interpolation table is this many times
/// denser than the fine grid).
const TABLE_OVERSAMPLING: usize = 2;

/// Mesh cycles after which a run at constant speed and torque repeats (module doc): the least
/// common multiple of its mesh tables' periods, with Z_s for a sun run-out. `None` at varying
/// speed or torque.
pub fn period_cycles(gb: &Gearbox, tables: &FaultTables, op: &Operating) -> Option<u64> {
    if op.speed_profile != SpeedProfileKind::Constant || op.torque_fluctuation_nm != 0.0 {
        return None;
    }
    let mut l = 1u64;
    for t in tables.sun_planet.iter().chain(&tables.ring_planet) {
        l = lcm(l, u64::from(t.period_cycles()));
    }
    if gb.sun_runout != 0.0 {
        l = lcm(l, u64::from(gb.sun.teeth));
    }
    Some(l)
}

/// The period (mesh cycles) of any run of the gearbox whatever its fault: lcm(Z_s, Z_p), a
/// multiple of a sun crack's period (Z_s), a planet crack's (Z_p), the run-out's (Z_s) and the
/// healthy one (1).
pub fn record_cycles(gb: &Gearbox) -> u64 {
    lcm(u64::from(gb.sun.teeth), u64::from(gb.planet.teeth))
}

fn lcm(a: u64, b: u64) -> u64 {
    fn gcd(a: u64, b: u64) -> u64 {
        if b == 0 {
            a
        } else {
            gcd(b, a % b)
        }
    }
    a / gcd(a, b) * b
}

/// Smallest 2ᵃ3ᵇ5ᶜ ≥ n (FFT-friendly sizes).
fn smooth_at_least(n: usize) -> usize {
    let mut m = n.max(1);
    loop {
        let mut r = m;
        for p in [2, 3, 5] {
            while r % p == 0 {
                r /= p;
            }
        }
        if r == 1 {
            return m;
        }
        m += 1;
    }
}

/// What [`simulate_periodic`] found.
#[derive(Debug, Clone)]
pub enum Periodic {
    /// Not periodic with the requested period, or too short a record for a saving: simulate
    /// in full.
    NotApplicable,
    /// Periodic in principle, but the periodicity residual exceeds [`RESIDUAL_TOL`].
    Rejected {
        /// Worst periodicity residual.
        residual: f64,
    },
    /// The run rebuilt from one period of its steady state.
    Accepted {
        /// The band-limited run over the full record (no `mesh_stiffness`).
        sim: Box<SimResult>,
        /// Worst periodicity residual.
        residual: f64,
    },
}

/// A band-limited run from one period of `cycles` mesh cycles of its steady state (module
/// doc), with the series of `outputs` (all when `None`, as [`antialias::simulate_outputs`]).
/// `cycles` (`None`: the run's own [`period_cycles`]) must be a multiple of [`period_cycles`],
/// else the run is not applicable.
pub fn simulate_periodic(
    gb: &Gearbox,
    tables: &FaultTables,
    op: &Operating,
    sim: &Simulation,
    aa: &AntiAlias,
    outputs: Option<&OutputSet>,
    cycles: Option<u64>,
) -> Result<Periodic> {
    aa.validate()?;
    let Some(base) = period_cycles(gb, tables, op) else {
        return Ok(Periodic::NotApplicable);
    };
    let cycles = cycles.unwrap_or(base);
    if cycles == 0 || cycles % base != 0 || aa.oversampling < 2 {
        return Ok(Periodic::NotApplicable);
    }
    let fs = sim.sampling_rate_hz;
    let f_in = fs * aa.oversampling as f64;
    let n_full = ((sim.duration_s * fs).round() as usize).max(1);
    let kin = gb.kinematics(op.speed_rpm);
    let period = cycles as f64 / kin.f_m;
    if sim.settle_s + period > MAX_SHARE * (sim.settle_s + sim.duration_s) {
        return Ok(Periodic::NotApplicable);
    }
    // An even count: the exponential integrator takes 1.5 steps per fine spacing here
    // (`expint::MAX_STEP_S`), so an odd one would shift its step lattice by half a step from
    // one period to the next, and the discrete solution would repeat only to its error.
    let np = 2 * smooth_at_least(((FINE_FACTOR as f64 * period * f_in) / 2.0).ceil() as usize);
    if np > MAX_POINTS {
        return Ok(Periodic::NotApplicable);
    }
    let extra = (np / 32).max(8);
    let rate = np as f64 / period;
    let fine_sim = Simulation {
        sampling_rate_hz: rate,
        duration_s: (np + extra) as f64 / rate,
        ..*sim
    };
    let simulate::FineRun {
        sim: fine,
        integral,
        impulse_integral,
        force_ref,
        integral_ref,
    } = simulate::simulate_fine(
        gb,
        tables,
        op,
        &fine_sim,
        StiffnessSamples {
            first: 0,
            stride: np + extra,
        },
        outputs,
    )?;
    if fine.len() < np + extra {
        return Err(Error::Numerical(format!(
            "periodic run: simulation returned {} samples, {} needed",
            fine.len(),
            np + extra
        )));
    }
    // Box means of q − q(0) over every fine interval: b_i = (Q_{i+1} − Q_i)/h (module doc).
    let box_means = |x: &[f64]| -> Vec<f64> {
        if x.is_empty() {
            Vec::new()
        } else {
            x.windows(2).map(|w| (w[1] - w[0]) * rate).collect()
        }
    };
    let means: Vec<Vec<f64>> = integral.iter().map(|x| box_means(x)).collect();
    // Periodicity residual over the box means of the DOFs that were computed (the last fine
    // interval of the record has none: the comparison spans extra − 1 of them) and over the
    // point samples of the displacements the run carries (the sun and carrier rotations, for
    // the angles): a transient that showed only there would otherwise go unseen.
    let series: Vec<&[f64]> = means
        .iter()
        .chain(fine.displacement.iter())
        .map(|x| x.as_slice())
        .collect();
    let worst = periodicity_residual(&series, np, extra - 1);
    if worst.is_nan() || worst > RESIDUAL_TOL {
        return Ok(Periodic::Rejected { residual: worst });
    }
    let chain = Chain::new(aa, fs, period, np, n_full);
    let masks = outputs.map(|o| o.masks(&fine.dof_names, &fine.mesh_names));
    let want = |family: usize, i: usize| masks.as_ref().is_none_or(|m| m[family][i]);
    let n_dof = fine.dof_names.len();
    let mut displacement = vec![Vec::new(); n_dof];
    let mut velocity = vec![Vec::new(); n_dof];
    let mut acceleration = vec![Vec::new(); n_dof];
    for (i, b) in means.iter().enumerate() {
        let wanted = [want(0, i), want(1, i), want(2, i)];
        if b.is_empty() || !wanted.iter().any(|&w| w) {
            continue;
        }
        let spec = chain.spectrum_of_means(&b[..np]);
        for (family, out) in [&mut displacement, &mut velocity, &mut acceleration]
            .into_iter()
            .enumerate()
        {
            if wanted[family] {
                let offset = if family == 0 { integral_ref[i] } else { 0.0 };
                out[i] = chain.output(&spec, family, offset);
            }
        }
    }
    let mut mesh_force = vec![Vec::new(); fine.mesh_names.len()];
    for (j, kx) in impulse_integral.iter().enumerate() {
        if !want(3, j) || kx.len() < np + 2 {
            continue;
        }
        // Box means of J − F_ref t: a linear trend (F̄ − F_ref)(t_i + h/2), a constant and the
        // box means of the periodic part of J.
        let b = box_means(kx);
        let slope = (b[np] - b[0]) / period;
        let p: Vec<f64> = (0..np).map(|i| b[i] - slope * i as f64 / rate).collect();
        mesh_force[j] = chain.output(&chain.spectrum_of_means(&p), 1, slope + force_ref[j]);
    }
    // Angles: nominal ramp plus a periodic part, interpolated on the fine grid.
    let angle = |a: &[f64], f: f64| -> Vec<f64> {
        let w = 2.0 * PI * f / rate;
        let p: Vec<f64> = (0..np).map(|i| a[i] - w * i as f64).collect();
        (0..n_full)
            .map(|n| lagrange4(&p, chain.phase(n) * np as f64) + 2.0 * PI * f * n as f64 / fs)
            .collect()
    };
    let carrier_angle = angle(&fine.carrier_angle, kin.f_c);
    let sun_angle = angle(&fine.sun_angle, kin.f_s);
    Ok(Periodic::Accepted {
        sim: Box::new(SimResult {
            sampling_rate_hz: fs,
            t0: fine.t0,
            dof_names: fine.dof_names,
            displacement,
            velocity,
            acceleration,
            mesh_names: fine.mesh_names,
            mesh_force,
            mesh_stiffness: Vec::new(),
            carrier_angle,
            sun_angle,
            planet_angles: fine.planet_angles,
            kinematics: fine.kinematics,
            stats: fine.stats,
        }),
        residual: worst,
    })
}

/// The anti-alias chain of one run in the frequency domain (module doc): the responses of
/// its three filters at the harmonics of 1/P and the transforms of the period and the table.
struct Chain {
    np: usize,
    /// Periods per output sample, 1/(f_s P).
    periods_per_sample: f64,
    /// H(f_k) of the low-pass, d/dt and d²/dt² filters, k = 0..=N/2.
    response: [Vec<Complex<f64>>; 3],
    /// 1/B(f_k) of the box mean over one fine interval h = P/N (module doc),
    /// B(f) = e^{iπ f h} sin(π f h)/(π f h), k = 0..=N/2.
    inverse_box: Vec<Complex<f64>>,
    forward: std::sync::Arc<dyn realfft::RealToComplex<f64>>,
    inverse: std::sync::Arc<dyn realfft::ComplexToReal<f64>>,
    /// The [`lagrange4`] stencil of every output instant on the table (node ⌊pos⌋ and its four
    /// weights), the same for every series of the run: computed once instead of per series.
    stencils: Vec<(usize, [f64; 4])>,
}

impl Chain {
    fn new(aa: &AntiAlias, fs: f64, period: f64, np: usize, n_out: usize) -> Self {
        let f_in = fs * aa.oversampling as f64;
        let taps = antialias::output_taps(aa, fs);
        let c = taps[0].len() / 2;
        let bins = np / 2 + 1;
        // Every filter is symmetric (low-pass, d²/dt²: H real) or antisymmetric (d/dt: H
        // imaginary) about its centre: H = t_c + Σ_m (t_{c+m} e^{iθm} + t_{c−m} e^{−iθm}).
        let mut response: [Vec<Complex<f64>>; 3] = std::array::from_fn(|_| vec![]);
        for r in &mut response {
            r.reserve(bins);
        }
        for k in 0..bins {
            if k as f64 / period > 0.5 * f_in {
                // No images: the continuous chain that the FIR stands for passes nothing
                // above half the oversampled rate (module doc).
                for r in &mut response {
                    r.push(Complex::new(0.0, 0.0));
                }
                continue;
            }
            let theta = 2.0 * PI * k as f64 / (period * f_in);
            let rot = Complex::new(theta.cos(), theta.sin());
            let mut w = Complex::new(1.0, 0.0);
            let mut acc = [Complex::new(0.0, 0.0); 3];
            for (a, t) in acc.iter_mut().zip(&taps) {
                *a = Complex::new(t[c], 0.0);
            }
            for m in 1..=c {
                w *= rot;
                for (a, t) in acc.iter_mut().zip(&taps) {
                    let (p, q) = (t[c + m], t[c - m]);
                    *a += Complex::new((p + q) * w.re, (p - q) * w.im);
                }
            }
            for (r, a) in response.iter_mut().zip(acc) {
                r.push(a);
            }
        }
        let inverse_box = (0..bins)
            .map(|k| {
                let x = PI * k as f64 / np as f64;
                let sinc = if k == 0 { 1.0 } else { x.sin() / x };
                Complex::new(x.cos(), -x.sin()) / sinc
            })
            .collect();
        let table_len = TABLE_OVERSAMPLING * np;
        let mut planner = RealFftPlanner::<f64>::new();
        let mut chain = Self {
            np,
            periods_per_sample: 1.0 / (fs * period),
            response,
            inverse_box,
            forward: planner.plan_fft_forward(np),
            inverse: planner.plan_fft_inverse(table_len),
            stencils: Vec::new(),
        };
        let l = table_len as f64;
        chain.stencils = (0..n_out)
            .map(|n| lagrange_stencil(chain.phase(n) * l))
            .collect();
        chain
    }

    /// Phase of output sample n in the period, in [0, 1).
    fn phase(&self, n: usize) -> f64 {
        (self.periods_per_sample * n as f64).fract()
    }

    /// Fourier coefficients X_k (k = 0..=N/2) of one period of N fine samples.
    fn spectrum(&self, x: &[f64]) -> Vec<Complex<f64>> {
        let mut input = x.to_vec();
        let mut spec = self.forward.make_output_vec();
        self.forward
            .process(&mut input, &mut spec)
            .expect("realfft forward: buffer sizes come from the plan");
        let s = 1.0 / self.np as f64;
        for v in &mut spec {
            *v *= s;
        }
        spec
    }

    /// Fourier coefficients X_k (k = 0..=N/2) of the series whose box means over the N fine
    /// intervals of one period are `means`: their transform divided by the box response.
    fn spectrum_of_means(&self, means: &[f64]) -> Vec<Complex<f64>> {
        let mut spec = self.spectrum(means);
        for (v, b) in spec.iter_mut().zip(&self.inverse_box) {
            *v *= b;
        }
        spec
    }

    /// The output series of filter `family` (0 low-pass, 1 d/dt, 2 d²/dt²) of the series with
    /// coefficients `spec`, plus `offset`, at the record's output instants.
    fn output(&self, spec: &[Complex<f64>], family: usize, offset: f64) -> Vec<f64> {
        let mut full = self.inverse.make_input_vec();
        for (k, (x, h)) in spec.iter().zip(&self.response[family]).enumerate() {
            full[k] = x * h;
            if 2 * k == self.np {
                // The Nyquist bin of the period is shared by ± N/2.
                full[k] *= 0.5;
            }
        }
        // A real inverse transform needs real DC (and last) bins.
        full[0].im = 0.0;
        let last = full.len() - 1;
        full[last].im = 0.0;
        let mut table = self.inverse.make_output_vec();
        self.inverse
            .process(&mut full, &mut table)
            .expect("realfft inverse: buffer sizes come from the plan");
        self.stencils
            .iter()
            .map(|&(i, w)| offset + lagrange_apply(&table, i, w))
            .collect()
    }
}

/// A periodic table read at fractional index `pos` ∈ [0, len): four-point Lagrange
/// interpolation on nodes −1, 0, 1, 2 around ⌊pos⌋, indices taken modulo the length.
#[inline]
fn lagrange4(table: &[f64], pos: f64) -> f64 {
    let (i, w) = lagrange_stencil(pos);
    lagrange_apply(table, i, w)
}

/// The node ⌊pos⌋ and the weights of nodes −1, 0, 1, 2 of [`lagrange4`] at `pos` (s = pos −
/// ⌊pos⌋): −s(s − 1)(s − 2)/6, (s + 1)(s − 1)(s − 2)/2, (s + 1)s(s − 2)/2 (subtracted) and
/// (s + 1)s(s − 1)/6.
#[inline]
fn lagrange_stencil(pos: f64) -> (usize, [f64; 4]) {
    let i = pos.floor() as usize;
    let s = pos - i as f64;
    (
        i,
        [
            -s * (s - 1.0) * (s - 2.0) / 6.0,
            (s + 1.0) * (s - 1.0) * (s - 2.0) / 2.0,
            (s + 1.0) * s * (s - 2.0) / 2.0,
            (s + 1.0) * s * (s - 1.0) / 6.0,
        ],
    )
}

/// [`lagrange4`] from its stencil ([`lagrange_stencil`]).
#[inline]
fn lagrange_apply(table: &[f64], i: usize, w: [f64; 4]) -> f64 {
    let l = table.len();
    let (ym, y0, y1, y2) = if i >= 1 && i + 2 < l {
        // Away from the ends the nodes are contiguous.
        (table[i - 1], table[i], table[i + 1], table[i + 2])
    } else {
        let at = |j: isize| table[(i as isize + j).rem_euclid(l as isize) as usize];
        (at(-1), at(0), at(1), at(2))
    };
    w[0] * ym + w[1] * y0 - w[2] * y1 + w[3] * y2
}

/// Periodicity residual of a run over one period of np samples: for every series with at
/// least np + span samples, RMS over i < span of x_{np+i} − x_i relative to the series' own
/// standard deviation over the period (floored at 1e-6 of the largest, so that a series the
/// symmetry keeps at rest does not dominate); the worst of them. Series too short (not
/// computed) are skipped.
fn periodicity_residual(series: &[&[f64]], np: usize, span: usize) -> f64 {
    let series: Vec<&[f64]> = series
        .iter()
        .copied()
        .filter(|x| span > 0 && x.len() >= np + span)
        .collect();
    let scale = series.iter().map(|x| sd(&x[..np])).fold(0.0, f64::max);
    let mut worst = 0.0f64;
    for x in &series {
        let d2: f64 = (0..span).map(|i| (x[np + i] - x[i]).powi(2)).sum();
        let rel = (d2 / span as f64).sqrt() / sd(&x[..np]).max(1e-6 * scale).max(f64::MIN_POSITIVE);
        worst = worst.max(rel);
    }
    worst
}

/// Standard deviation of a series.
fn sd(x: &[f64]) -> f64 {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_transient_in_any_carried_series_fails_the_periodicity_check() {
        let (np, span) = (400, 30);
        let wave = |i: usize| (2.0 * std::f64::consts::PI * 3.0 * i as f64 / np as f64).sin();
        let periodic: Vec<f64> = (0..np + span + 1).map(wave).collect();
        // The same wave with a slowly decaying transient on top: not periodic.
        let transient: Vec<f64> = (0..np + span + 1)
            .map(|i| wave(i) + 0.1 * (-(i as f64) / 2000.0).exp())
            .collect();
        let at_rest = vec![1e-20; np + span + 1];
        let not_computed: Vec<f64> = Vec::new();
        let ok = periodicity_residual(&[&periodic, &at_rest, &not_computed], np, span);
        assert!(ok < 1e-12, "periodic series: residual {ok:e}");
        // A displacement series (the angles' rotations) alone carrying the transient is seen.
        let bad = periodicity_residual(&[&periodic, &not_computed, &transient], np, span);
        assert!(bad > RESIDUAL_TOL, "transient: residual {bad:e}");
        assert_eq!(periodicity_residual(&[&not_computed], np, span), 0.0);
    }

    #[test]
    fn sizes_and_periods() {
        assert_eq!(smooth_at_least(1), 1);
        assert_eq!(smooth_at_least(7), 8);
        assert_eq!(smooth_at_least(13_721), 13_824);
        assert_eq!(lcm(30, 20), 60);
        assert_eq!(lcm(1, 30), 30);
    }

    #[test]
    fn lagrange_is_exact_for_cubics_and_wraps() {
        let t: Vec<f64> = (0..16)
            .map(|i| (i as f64).powi(3) - 2.0 * i as f64)
            .collect();
        let f = |x: f64| x.powi(3) - 2.0 * x;
        for pos in [1.0, 3.25, 7.5, 12.9] {
            assert!((lagrange4(&t, pos) - f(pos)).abs() < 1e-9);
        }
        let c: Vec<f64> = (0..64)
            .map(|i| (2.0 * PI * i as f64 / 64.0).cos())
            .collect();
        let e = lagrange4(&c, 63.5) - (2.0 * PI * 63.5 / 64.0).cos();
        assert!(e.abs() < 1e-5, "{e}");
    }

    #[test]
    fn the_chain_reproduces_filtered_harmonics() {
        // One period of a series with harmonics below and above the output Nyquist frequency:
        // the low-pass output must equal the harmonics times the filter's gain, and the
        // derivative the analytic derivative in the pass band.
        let aa = AntiAlias::default();
        let (fs, period) = (20_000.0f64, 0.05f64);
        let np = smooth_at_least((period * fs * 4.0).ceil() as usize);
        let n_out = 3000;
        let chain = Chain::new(&aa, fs, period, np, n_out);
        let f1 = 3.0 / period; // 60 Hz
        let f2 = 150.0 / period; // 3 kHz
        let x: Vec<f64> = (0..np)
            .map(|i| {
                let t = i as f64 * period / np as f64;
                0.7 + (2.0 * PI * f1 * t).sin() + 0.1 * (2.0 * PI * f2 * t + 0.3).cos()
            })
            .collect();
        let spec = chain.spectrum(&x);
        let y = chain.output(&spec, 0, 0.0);
        let dy = chain.output(&spec, 1, 0.0);
        let g2 = aa.magnitude(f2, fs);
        for n in (0..n_out).step_by(37) {
            let t = n as f64 / fs;
            let want = 0.7
                + aa.magnitude(f1, fs) * (2.0 * PI * f1 * t).sin()
                + 0.1 * g2 * (2.0 * PI * f2 * t + 0.3).cos();
            assert!((y[n] - want).abs() < 1e-6, "n = {n}: {} vs {want}", y[n]);
            let dwant = 2.0 * PI * f1 * aa.magnitude(f1, fs) * (2.0 * PI * f1 * t).cos()
                - 0.1 * g2 * 2.0 * PI * f2 * (2.0 * PI * f2 * t + 0.3).sin();
            assert!(
                (dy[n] - dwant).abs() < 1e-3 * 2.0 * PI * f2 * 0.1,
                "n = {n}"
            );
        }
    }

    #[test]
    fn box_means_give_the_point_series() {
        // Box means over each fine interval of a periodic series, from the differences of its
        // exact integral, must give the same output as its point samples: the division by the
        // box response undoes the half-interval delay and the sinc attenuation exactly.
        let aa = AntiAlias::default();
        let (fs, period) = (20_000.0f64, 0.05f64);
        let np = smooth_at_least((period * fs * 2.0).ceil() as usize);
        let chain = Chain::new(&aa, fs, period, np, 2000);
        let h = period / np as f64;
        let w = [2.0 * PI * 7.0 / period, 2.0 * PI * 130.0 / period]; // 140 Hz, 2.6 kHz
        let x = |t: f64| 0.3 + (w[0] * t + 0.2).sin() + 0.2 * (w[1] * t).cos();
        let integral =
            |t: f64| 0.3 * t - (w[0] * t + 0.2).cos() / w[0] + 0.2 * (w[1] * t).sin() / w[1];
        let points: Vec<f64> = (0..np).map(|i| x(i as f64 * h)).collect();
        let means: Vec<f64> = (0..np)
            .map(|i| (integral((i + 1) as f64 * h) - integral(i as f64 * h)) / h)
            .collect();
        let (a, b) = (chain.spectrum(&points), chain.spectrum_of_means(&means));
        for family in 0..3 {
            let (ya, yb) = (chain.output(&a, family, 0.0), chain.output(&b, family, 0.0));
            let scale = ya.iter().map(|v| v.abs()).fold(0.0, f64::max);
            for (p, q) in ya.iter().zip(&yb) {
                assert!((p - q).abs() < 1e-9 * scale, "family {family}: {p} vs {q}");
            }
        }
    }
}
