//! Band-limited simulation output: integrate onto an oversampled grid, low-pass, decimate.
//!
//! The integrator's dense output gives point samples of the continuous solution. The lumped
//! model has modes up to ~21 kHz (Chen & Shao 2013 Table 3) and every contact change makes them
//! ring, so point samples at a 20 kHz output rate alias that ringing into the band (21 005 Hz
//! appears at 1 005 Hz, 19 701 Hz at 299 Hz). A real acquisition chain removes it before the
//! ADC. This module does the same: the model is sampled at R·f_s (R = `oversampling`), each
//! signal is filtered by a linear-phase FIR low-pass and every R-th sample is kept.
//!
//! FIR: windowed sinc (Kaiser window, β = 5.65, ≈ 60 dB stop-band; Kaiser 1974) of
//! `2·half + 1` taps, h_j = (2 f_c/f_in) sinc(2 f_c j/f_in) w_j, normalised to unit DC gain,
//! cut-off f_c = `cutoff_fraction`·f_s (default 0.45 f_s: −6 dB at 9 kHz for f_s = 20 kHz,
//! pass band to ≈ 0.4 f_s). Only the kept outputs are computed (polyphase in effect):
//! `y[k] = Σ_j h_j x[kR + half − j]` on a fine record padded by `half` samples on each side, so
//! the output is exactly time-aligned with the point samples (zero phase) and free of edge
//! transients. Angles and mesh stiffnesses are states, not measured signals: they are picked,
//! not filtered.
//!
//! No filtered series is a point sample of itself. A mesh stiffness jumps at every contact
//! change, so every acceleration and mesh force jumps there too and their spectra fall only as
//! 1/f: point samples, even on the oversampled grid, fold the far mesh harmonics onto the band
//! and onto the mesh harmonics themselves (chen2013, planet-1 radial acceleration: 23% of the
//! power below 8 kHz off the mesh-harmonic grid, the 2nd mesh harmonic 40× too large). The
//! integrator therefore carries integrals as quadrature states
//! ([`simulate::simulate_fine`]): per DOF the displacement integral
//! Q = ∫(q − q₀) dt (spectrum ∝ 1/f⁴ where the acceleration jumps) and per mesh the impulse
//! integral K = ∫(J − F_ref t) dt with J = ∫F dt (∝ 1/f³). The band-limited displacement,
//! velocity and acceleration are the first, second and third derivative of the band-limited
//! Q (plus q₀ for the displacement), the band-limited mesh force the second derivative of the
//! band-limited K (plus F_ref): the low-pass followed by eighth-order central differences on
//! the fine grid, one FIR each (`derivative_taps`, `second_derivative_taps`,
//! `third_derivative_taps`). Content of the continuous signal at f near a multiple of the
//! fine rate that the grid folds onto f_a in the band arrives weighted by (f_a/f)² (force) or
//! (f_a/f)³ (acceleration) relative to the signal it stands for, instead of 1 for a point
//! sample of it.
//!
//! Measured (`examples/fold_at_sensor.rs`: chen2013 at 1000 rpm, housing accelerometer of the
//! benchmark-v2 recipes without noise, full run against the one-period form of
//! [`crate::periodic`], whose images fold onto the mesh lines instead): with the force from J
//! and the acceleration from q (gearsynth ≤ 0.8) the 80 kHz grid's fold lines at
//! (k + 0.43) f_m and (k + 0.57) f_m were 2.6% of the accelerometer's RMS at R = 4 (7.7% in
//! 6–8 kHz; fold-line over mesh-line energy in 2–8.5 kHz 2.9e-3); from K and Q, 0.65% (1.95%
//! in 6–8 kHz; 2e-5) with 0.9, when the periodic form still differentiated point samples, and
//! 0.23% (0.70%) since 0.10, when it takes box means of the same integrals (0.19% at R = 8,
//! 0.21% at R = 4 against a periodic form on a grid twice as fine).
//!
//! The padding shortens the settling interval by `half`/(R f_s) (at most a few ms) and
//! lengthens the integrated duration by 2·`half`/(R f_s); a speed ramp defined over the
//! duration is stretched by the same ratio (≤ 0.5% for a 1 s record).

use std::f64::consts::PI;

use crate::config::{Gearbox, Operating, Simulation};
use crate::error::{Error, Result};
use crate::signals::{OutputSet, SimResult};
use crate::simulate;
use crate::stiffness::FaultTables;

/// Default oversampling factor R of the integration output: 4, an 80 kHz grid for a 20 kHz
/// output, three exponential-integrator steps of [`crate::expint::MAX_STEP_S`] per two grid
/// spacings.
pub const DEFAULT_OVERSAMPLING: usize = 4;

/// Anti-aliasing settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AntiAlias {
    /// Oversampling factor R of the integration output (1 disables anti-aliasing), 1..=16.
    pub oversampling: usize,
    /// FIR half length in fine samples (taps = 2·half + 1), 8..=512.
    pub half_taps: usize,
    /// −6 dB cut-off as a fraction of the output rate, (0, 0.5).
    pub cutoff_fraction: f64,
}

impl Default for AntiAlias {
    /// R = 4, 97 taps, f_c = 0.45 f_s: the 11.5–21 kHz modes of the paper's set are attenuated
    /// by ≈ 30 dB (11.5 kHz) to ≥ 60 dB (≥ 13 kHz) before decimation to 20 kHz.
    fn default() -> Self {
        Self {
            oversampling: DEFAULT_OVERSAMPLING,
            half_taps: 12 * DEFAULT_OVERSAMPLING,
            cutoff_fraction: 0.45,
        }
    }
}

impl AntiAlias {
    /// The default filter for oversampling factor `r`: the FIR length grows with r
    /// (`half_taps` = 12 r, at most 512) so that its transition band keeps the same width in Hz
    /// (≈ 3 kHz) as the default at r = 4. With a fixed 97 taps, r = 16 widens it to ≈ 12 kHz
    /// and lets the 10–13 kHz content alias back (0.5% of the in-band power off the mesh
    /// harmonics of a healthy run, against 0.07% at r = 4).
    pub fn with_oversampling(r: usize) -> Self {
        Self {
            oversampling: r,
            half_taps: (12 * r).clamp(8, 512),
            ..Self::default()
        }
    }

    /// Validate the settings (`Error::Input` naming the field and range).
    pub fn validate(&self) -> Result<()> {
        if !(1..=16).contains(&self.oversampling) {
            return Err(Error::input(
                "antialias.oversampling",
                format!("must be an integer in [1, 16], got {}", self.oversampling),
            ));
        }
        if !(8..=512).contains(&self.half_taps) {
            return Err(Error::input(
                "antialias.half_taps",
                format!("must be an integer in [8, 512], got {}", self.half_taps),
            ));
        }
        if !(self.cutoff_fraction > 0.0 && self.cutoff_fraction < 0.5) {
            return Err(Error::input(
                "antialias.cutoff_fraction",
                format!("must be in (0, 0.5), got {}", self.cutoff_fraction),
            ));
        }
        Ok(())
    }

    /// FIR taps h_{−half..=half} (index 0 ↔ j = −half) of the Kaiser-windowed sinc low-pass at
    /// f_c/f_in = `cutoff_fraction`/R, normalised to Σh = 1.
    pub fn taps(&self) -> Vec<f64> {
        let half = self.half_taps as isize;
        let fc = self.cutoff_fraction / self.oversampling as f64; // cycles per fine sample
        let beta = 5.65;
        let i0b = bessel_i0(beta);
        let mut h: Vec<f64> = (-half..=half)
            .map(|j| {
                let x = j as f64;
                let sinc = if j == 0 {
                    2.0 * fc
                } else {
                    (2.0 * PI * fc * x).sin() / (PI * x)
                };
                let r = x / half as f64;
                sinc * bessel_i0(beta * (1.0 - r * r).max(0.0).sqrt()) / i0b
            })
            .collect();
        let s: f64 = h.iter().sum();
        for v in &mut h {
            *v /= s;
        }
        h
    }

    /// Magnitude response |H(f)| of the FIR at frequency `f_hz` for an output rate `fs_hz`.
    pub fn magnitude(&self, f_hz: f64, fs_hz: f64) -> f64 {
        let f_in = fs_hz * self.oversampling as f64;
        let h = self.taps();
        let half = self.half_taps as f64;
        // Zero-phase: H(f) = Σ h_j cos(2π f (j − half)/f_in).
        h.iter()
            .enumerate()
            .map(|(i, &v)| v * (2.0 * PI * f_hz * (i as f64 - half) / f_in).cos())
            .sum::<f64>()
            .abs()
    }
}

/// Half length of the fine-grid differentiator [`DIFF8`].
const DIFF_HALF: usize = 4;

/// Eighth-order central first derivative on a unit grid: f'(0) ≈ Σ_k c_k f(k), k = −4..4,
/// c_{−k} = −c_k (Fornberg 1988). Its response is iω·(1 + O((ωΔ)⁸)); at the −6 dB edge of the
/// default filter (9 kHz on an 80 kHz grid, ωΔ = 0.71) the relative error is ≈ 1e-4.
const DIFF8: [f64; 2 * DIFF_HALF + 1] = [
    1.0 / 280.0,
    -4.0 / 105.0,
    1.0 / 5.0,
    -4.0 / 5.0,
    0.0,
    4.0 / 5.0,
    -1.0 / 5.0,
    4.0 / 105.0,
    -1.0 / 280.0,
];

/// Eighth-order central second derivative on a unit grid: f''(0) ≈ Σ_k c_k f(k), k = −4..4
/// (Fornberg 1988); response −ω²(1 + O((ωΔ)⁸)).
const DIFF8_2: [f64; 2 * DIFF_HALF + 1] = [
    -1.0 / 560.0,
    8.0 / 315.0,
    -1.0 / 5.0,
    8.0 / 5.0,
    -205.0 / 72.0,
    8.0 / 5.0,
    -1.0 / 5.0,
    8.0 / 315.0,
    -1.0 / 560.0,
];

/// Taps of "low-pass h, then apply the difference stencil c times `scale`" in the
/// orientation of [`fir_decimate`] (y[c] = Σ_m g_m x[c − half_g + m]): the low-pass
/// L[c] = Σ_i h_i x[c − half + i] followed by scale·Σ_k c_k L[c + k], so
/// g_{i+k+4} = scale Σ h_i c_k. Length len(h) + 8.
fn stencil_taps(h: &[f64], c: &[f64; 2 * DIFF_HALF + 1], scale: f64) -> Vec<f64> {
    let mut g = vec![0.0; h.len() + c.len() - 1];
    for (i, &hi) in h.iter().enumerate() {
        for (j, &cj) in c.iter().enumerate() {
            g[i + j] += hi * cj * scale;
        }
    }
    g
}

/// Low-pass, then d/dt ([`DIFF8`] × f_in): unit 1/s.
fn derivative_taps(h: &[f64], f_in: f64) -> Vec<f64> {
    stencil_taps(h, &DIFF8, f_in)
}

/// Low-pass, then d²/dt² ([`DIFF8_2`] × f_in²): unit 1/s².
fn second_derivative_taps(h: &[f64], f_in: f64) -> Vec<f64> {
    stencil_taps(h, &DIFF8_2, f_in * f_in)
}

/// Low-pass, then d³/dt³ as [`DIFF8`] after [`DIFF8_2`] (× f_in³): unit 1/s³. Length
/// len(h) + 16; response −iω³ (1 + O((ωΔ)⁸)) times the low-pass.
fn third_derivative_taps(h: &[f64], f_in: f64) -> Vec<f64> {
    let g2 = second_derivative_taps(h, f_in);
    stencil_taps(&g2, &DIFF8, f_in)
}

/// The three output filters of a run sampled at R·`fs_hz` (R = `aa.oversampling`) as
/// [`crate::periodic`] applies them, in the frequency domain, to the Fourier coefficients of q
/// and J that it recovers from box means of Q and K, each centred (odd length, tap `len/2` at
/// zero delay): the low-pass (displacements), the low-pass then d/dt (velocities, mesh forces
/// from impulses; 1/s) and the low-pass then d²/dt² (accelerations; 1/s²). In the band they equal the filters [`simulate_outputs`] applies
/// to Q and K (which differ only in how far images are weighted).
pub(crate) fn output_taps(aa: &AntiAlias, fs_hz: f64) -> [Vec<f64>; 3] {
    let f_in = fs_hz * aa.oversampling as f64;
    let h = aa.taps();
    let g = derivative_taps(&h, f_in);
    let g2 = second_derivative_taps(&h, f_in);
    let pad = |v: Vec<f64>| -> Vec<f64> {
        // The low-pass is 8 taps shorter than the differentiated filters: pad it with zeros
        // so that all three share one centre.
        let mut out = vec![0.0; DIFF_HALF];
        out.extend(v);
        out.extend(std::iter::repeat_n(0.0, DIFF_HALF));
        out
    };
    [pad(h), g, g2]
}

/// Modified Bessel function of the first kind, order 0 (power series; |x| ≤ 20 here).
fn bessel_i0(x: f64) -> f64 {
    let (mut sum, mut term, y) = (1.0, 1.0, 0.25 * x * x);
    for k in 1..60 {
        term *= y / (k * k) as f64;
        sum += term;
        if term < 1e-17 * sum {
            break;
        }
    }
    sum
}

/// Decimate one fine signal: y[k] = Σ_j h_j x[c_k − half + j], c_k = start + k R, for k < n
/// (half = len(h)/2).
///
/// Each output is summed over j in order, from −0.0, by fused multiply-adds
/// s ← h_j x_i + s (one rounding a tap; [`fused_sum`] is the plain loop of it, and the result
/// is the same to the bit on every CPU: hardware FMA and the library's `fma` both round the
/// exact h x + s once). [`FIR_LANES`] consecutive outputs are
/// summed side by side, so that their additions, which do not depend on each other, overlap
/// instead of waiting for one accumulator (the plain loop is bound by the latency of one
/// floating-point addition per tap). The samples that tap j of those outputs read are R apart
/// in x, so x is first split into its R phases x_p[i] = x[i R + p], in which they are
/// neighbours: the lanes then load and multiply-add as one vector (with AVX2 and FMA where the
/// CPU has them; elsewhere `f64::mul_add`, the same bits, slower without hardware FMA).
/// On benchmark-v1 (callgrind, 4 runs) this took the filter from 2.82e9 to 1.37e9 instructions,
/// from 7.4 % of the run to 3.8 %; the fused form (gearsynth 0.15; separate multiply and add
/// before) one vector instruction a tap and 32 outputs instead of two.
fn fir_decimate(x: &[f64], h: &[f64], r: usize, start: usize, n: usize) -> Vec<f64> {
    let half = h.len() / 2;
    assert!(r >= 1, "fir_decimate: decimation factor 0");
    assert!(start >= half, "fir_decimate: start {start} < half {half}");
    if n > 0 {
        assert!(
            start + (n - 1) * r + half < x.len(),
            "fir_decimate: {n} outputs need {} samples, got {}",
            start + (n - 1) * r + half + 1,
            x.len()
        );
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU supports AVX2 and FMA (checked above).
        return unsafe { fir_decimate_avx2(x, h, r, start, n) };
    }
    fir_decimate_body(x, h, r, start, n)
}

/// Σ_j a_j b_j from −0.0 by fused multiply-adds in order: the plain loop of [`fir_decimate`].
#[inline(always)]
fn fused_sum(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(-0.0, |s, (x, y)| x.mul_add(*y, s))
}

/// [`fir_decimate_body`] compiled with AVX2 and FMA (the same operations in the same order).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn fir_decimate_avx2(x: &[f64], h: &[f64], r: usize, start: usize, n: usize) -> Vec<f64> {
    fir_decimate_body(x, h, r, start, n)
}

/// The body of [`fir_decimate`] (bounds checked by the caller).
#[inline(always)]
fn fir_decimate_body(x: &[f64], h: &[f64], r: usize, start: usize, n: usize) -> Vec<f64> {
    let half = h.len() / 2;
    // x index of tap 0 of output 0.
    let s0 = start - half;
    // The phases of x: phase p holds x[p], x[p + R], x[p + 2R], …
    // (Per phase from the whole chunks of R, then the partial last chunk: `skip(p).step_by(R)`
    // did the same for 0.4 % more of the dataset path's instructions.)
    let chunks = x.chunks_exact(r);
    let tail = chunks.remainder();
    let phases: Vec<Vec<f64>> = (0..r)
        .map(|p| {
            let mut ph = Vec::with_capacity(x.len() / r + 1);
            ph.extend(chunks.clone().map(|c| c[p]));
            ph.extend(tail.get(p).copied());
            ph
        })
        .collect();
    // Tap j of output k reads x[s0 + kR + j] = phase (s0 + j) mod R at k + (s0 + j) div R.
    let taps: Vec<(&[f64], usize, f64)> = h
        .iter()
        .enumerate()
        .map(|(j, &hj)| (phases[(s0 + j) % r].as_slice(), (s0 + j) / r, hj))
        .collect();
    let mut y = Vec::with_capacity(n);
    let blocks = n / FIR_LANES;
    for b in 0..blocks {
        let k0 = b * FIR_LANES;
        // −0.0, the neutral element that `Iterator::sum` of f64 starts from.
        let mut acc = [-0.0f64; FIR_LANES];
        for &(ph, off, hj) in &taps {
            let v = &ph[k0 + off..k0 + off + FIR_LANES];
            for l in 0..FIR_LANES {
                acc[l] = v[l].mul_add(hj, acc[l]);
            }
        }
        y.extend_from_slice(&acc);
    }
    for k in blocks * FIR_LANES..n {
        let c = start + k * r;
        y.push(fused_sum(&x[c - half..=c + half], h));
    }
    y
}

/// Outputs of [`fir_decimate`] summed side by side: 48, twelve AVX2 registers of accumulators,
/// so that the per-tap work of the loop (the tap, its phase and offset) is shared by 48 outputs
/// (8 in gearsynth 0.12.0, whose lanes read samples R apart; 32 until 0.15.0's fused form,
/// whose taps are one instruction per register: 48 took the filter's instructions from
/// 8.90e7 to 8.04e7 a simulated second, `sim_profile 2 … band constant` minus `1 …`, −0.7 %
/// of the dataset path; the same bits, each output's sum keeps its order).
const FIR_LANES: usize = 48;

/// Simulate one run with band-limited output (see the module doc): the same contract as
/// [`simulate::simulate`], but every displacement, velocity, acceleration and mesh-force signal
/// is anti-aliased before decimation to `sim.sampling_rate_hz`.
pub fn simulate(
    gb: &Gearbox,
    tables: &FaultTables,
    op: &Operating,
    sim: &Simulation,
    aa: &AntiAlias,
) -> Result<SimResult> {
    simulate_outputs(gb, tables, op, sim, aa, None)
}

/// [`simulate()`], filtering only the series of `outputs` (all when `None`) and leaving the other
/// displacement, velocity, acceleration and mesh-force series empty. The angles are always
/// there, the mesh stiffnesses when `outputs` is `None` or asks for them
/// ([`OutputSet::mesh_stiffness`]; otherwise `mesh_stiffness` is empty: on benchmark-v1 their
/// evaluation was ≈ 1.5 % of a run). The sensor model needs 15 of 71 series of a four-planet
/// gearbox ([`crate::sensor::required_outputs`]); the filters are ≈ 10 % of a run's cost when
/// all are produced.
pub fn simulate_outputs(
    gb: &Gearbox,
    tables: &FaultTables,
    op: &Operating,
    sim: &Simulation,
    aa: &AntiAlias,
    outputs: Option<&OutputSet>,
) -> Result<SimResult> {
    aa.validate()?;
    if aa.oversampling == 1 {
        return simulate::simulate(gb, tables, op, sim);
    }
    let r = aa.oversampling;
    let fs = sim.sampling_rate_hz;
    let f_in = fs * r as f64;
    let n_out = ((sim.duration_s * fs).round() as usize).max(1);
    // Margin each side of the kept samples: the low-pass plus the differentiators (the third
    // derivative of the displacement integrals is the longest filter).
    let margin = aa.half_taps + 2 * DIFF_HALF;
    // Left padding: as much of the margin as the settling interval allows.
    let left = margin.min((sim.settle_s * f_in).floor() as usize);
    let n_fine = left + (n_out - 1) * r + margin + 1;
    let fine_sim = Simulation {
        sampling_rate_hz: f_in,
        duration_s: n_fine as f64 / f_in,
        settle_s: sim.settle_s - left as f64 / f_in,
        rtol: sim.rtol,
        integrator: sim.integrator,
    };
    // The stiffness is kept as point samples at the output instants only (`pick` below), and
    // not at all when the caller does not read it (a first sample past the end).
    let with_stiffness = outputs.is_none_or(|o| o.mesh_stiffness);
    let simulate::FineRun {
        sim: fine,
        integral,
        impulse_integral,
        force_ref,
        integral_ref,
    } = simulate::simulate_fine_sampled(
        gb,
        tables,
        op,
        &fine_sim,
        simulate::StiffnessSamples {
            first: if with_stiffness { left } else { usize::MAX },
            stride: r,
        },
        // The angles, point samples, only where they are kept.
        simulate::StiffnessSamples {
            first: left,
            stride: r,
        },
        outputs,
    )?;
    // Every filtered series (the integrals) spans the oversampled record.
    let fine_len = integral
        .iter()
        .chain(&impulse_integral)
        .map(Vec::len)
        .find(|&l| l > 0)
        .unwrap_or(n_fine);
    if fine_len < n_fine || fine.len() < n_out {
        return Err(Error::Numerical(format!(
            "anti-aliasing: simulation returned {fine_len} samples and {} angles, {n_fine} and \
             {n_out} needed",
            fine.len()
        )));
    }
    let h = aa.taps();
    let g = derivative_taps(&h, f_in);
    // A left pad shorter than the margin (little or no settling) is completed by holding the
    // first sample; with the default settle_s this never happens.
    let extra = margin - left;
    // (Every filtered series is an integral, Q or K: it is continued by the parabola through
    // its first three samples, i.e. with its second derivative held.)
    let filt_with = |x: &[f64], taps: &[f64]| -> Vec<f64> {
        if extra == 0 {
            fir_decimate(x, taps, r, left, n_out)
        } else {
            let (d1, d2) = if x.len() > 2 {
                (x[1] - x[0], x[2] - 2.0 * x[1] + x[0])
            } else {
                (0.0, 0.0)
            };
            let mut padded: Vec<f64> = (0..extra)
                .map(|i| {
                    let k = (extra - i) as f64;
                    x[0] - k * d1 + 0.5 * k * (k + 1.0) * d2
                })
                .collect();
            padded.extend_from_slice(x);
            fir_decimate(&padded, taps, r, margin, n_out)
        }
    };
    // The angles of output k are sample k of the angle series (grid sample left + k·r).
    let pick = |x: &[f64]| -> Vec<f64> { x[..n_out].to_vec() };
    let masks = outputs.map(|o| o.masks(&fine.dof_names, &fine.mesh_names));
    let want = |family: usize, i: usize| masks.as_ref().is_none_or(|m| m[family][i]);
    // Filter the wanted series of one family with `taps`; the others stay empty.
    let filt = |v: &[Vec<f64>], family: usize, taps: &[f64]| -> Vec<Vec<f64>> {
        v.iter()
            .enumerate()
            .map(|(i, x)| {
                if want(family, i) {
                    filt_with(x, taps)
                } else {
                    Vec::new()
                }
            })
            .collect()
    };
    // Every series is a derivative of an integral (module doc): displacement, velocity and
    // acceleration the first, second and third of Q, the mesh force the second of K.
    let g2 = second_derivative_taps(&h, f_in);
    let g3 = third_derivative_taps(&h, f_in);
    // The displacement and the force are the derivatives of Q and K plus their references.
    let offset = |v: Vec<Vec<f64>>, refs: &[f64]| -> Vec<Vec<f64>> {
        v.into_iter()
            .zip(refs)
            .map(|(mut x, r)| {
                x.iter_mut().for_each(|v| *v += r);
                x
            })
            .collect()
    };

    Ok(SimResult {
        sampling_rate_hz: fs,
        t0: fine.t0 + left as f64 / f_in,
        dof_names: fine.dof_names.clone(),
        displacement: offset(filt(&integral, 0, &g), &integral_ref),
        velocity: filt(&integral, 1, &g2),
        acceleration: filt(&integral, 2, &g3),
        mesh_names: fine.mesh_names.clone(),
        mesh_force: offset(filt(&impulse_integral, 3, &g2), &force_ref),
        mesh_stiffness: if with_stiffness {
            fine.mesh_stiffness.iter().map(|x| pick(x)).collect()
        } else {
            Vec::new()
        },
        carrier_angle: pick(&fine.carrier_angle),
        sun_angle: pick(&fine.sun_angle),
        planet_angles: fine.planet_angles.clone(),
        kinematics: fine.kinematics,
        stats: fine.stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The side-by-side sums give the plain per-output fused sums to the bit, for every remainder of
    /// the output count.
    #[test]
    fn fir_decimate_is_the_plain_sum_to_the_bit() {
        let h = AntiAlias::default().taps();
        let x: Vec<f64> = (0..2000)
            .map(|i| ((i as f64 * 0.37).sin() * 1e3 + (i as f64 * 1.91).cos()) * 1e-6)
            .collect();
        let half = h.len() / 2;
        // Every oversampling factor and phase of the start, every remainder of the output count,
        // the vector path (with AVX2 where the CPU has it) and the portable one.
        for (r, start) in [
            (4, half),
            (4, half + 3),
            (1, half),
            (3, half + 1),
            (8, half + 5),
        ] {
            for n in [0, 1, 7, 8, 9, 120, 131] {
                for (path, y) in [
                    ("dispatched", fir_decimate(&x, &h, r, start, n)),
                    ("portable", fir_decimate_body(&x, &h, r, start, n)),
                ] {
                    assert_eq!(y.len(), n);
                    for (k, v) in y.iter().enumerate() {
                        let c = start + r * k;
                        let plain = x[c - half..=c + half]
                            .iter()
                            .zip(&h)
                            .fold(-0.0, |s, (a, b)| a.mul_add(*b, s));
                        assert_eq!(
                            v.to_bits(),
                            plain.to_bits(),
                            "{path}: r = {r}, start = {start}, n = {n}, k = {k}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn fir_passes_the_band_and_stops_the_high_modes() {
        let aa = AntiAlias::default();
        let fs = 20_000.0;
        assert!((aa.magnitude(0.0, fs) - 1.0).abs() < 1e-12);
        // Pass band: mesh harmonics up to 0.35 f_s within 0.1 dB.
        for f in [350.0, 1400.0, 3500.0, 7000.0] {
            let m = aa.magnitude(f, fs);
            assert!((m - 1.0).abs() < 0.012, "{f} Hz: {m}");
        }
        // The paper's modes above 13 kHz (Table 3) at least 55 dB down.
        for f in [13_273.0, 16_278.0, 18_115.0, 19_701.0, 21_005.0, 30_000.0] {
            let m = aa.magnitude(f, fs);
            assert!(m < 10f64.powf(-55.0 / 20.0), "{f} Hz: {m}");
        }
        assert!(aa.magnitude(11_485.0, fs) < 0.1);
    }

    #[test]
    fn decimation_is_time_aligned_and_removes_aliases() {
        // 1 kHz in band plus 19.7 kHz ringing sampled at 80 kHz: after decimation to 20 kHz the
        // 1 kHz tone is kept in phase and the 300 Hz alias is gone.
        let aa = AntiAlias::default();
        let (fs, r) = (20_000.0, 4);
        let f_in = fs * r as f64;
        let n_out = 2000;
        let n_fine = aa.half_taps + (n_out - 1) * r + aa.half_taps + 1;
        let x: Vec<f64> = (0..n_fine)
            .map(|i| {
                let t = (i as f64 - aa.half_taps as f64) / f_in;
                (2.0 * PI * 1000.0 * t).sin() + 0.5 * (2.0 * PI * 19_701.0 * t).sin()
            })
            .collect();
        let y = fir_decimate(&x, &aa.taps(), r, aa.half_taps, n_out);
        let mut err: f64 = 0.0;
        for (k, v) in y.iter().enumerate() {
            let t = k as f64 / fs;
            err = err.max((v - (2.0 * PI * 1000.0 * t).sin()).abs());
        }
        assert!(err < 2e-3, "max deviation from the in-band tone {err}");
    }

    /// With an output set that does not ask for them, the mesh stiffnesses are left out and
    /// every other series keeps its bits; asked for, they are there at every output sample.
    /// The chen2013 case for `duration_s` after 0.01 s of settling, with `fault` (a named case
    /// or None): its gearbox, condition, simulation settings and stiffness tables.
    fn short_chen2013(
        duration_s: f64,
        fault: Option<&str>,
    ) -> (Gearbox, Operating, Simulation, FaultTables) {
        let cfg = crate::config::ConfigFile::chen2013();
        let gb = cfg.gearbox().unwrap();
        let op = cfg.operating().unwrap();
        let mut sim = cfg.simulation().unwrap();
        sim.duration_s = duration_s;
        sim.settle_s = 0.01;
        let fault = fault.and_then(|f| cfg.fault(f).unwrap());
        let tables = crate::stiffness::fault_tables(&gb, fault.as_ref()).unwrap();
        (gb, op, sim, tables)
    }

    #[test]
    fn mesh_stiffness_samples_only_on_request() {
        let (gb, op, sim, tables) = short_chen2013(0.01, None);
        let aa = AntiAlias::default();
        let mut outputs = crate::sensor::required_outputs(&Default::default(), gb.planets);
        assert!(!outputs.mesh_stiffness);
        let without = simulate_outputs(&gb, &tables, &op, &sim, &aa, Some(&outputs)).unwrap();
        outputs.mesh_stiffness = true;
        let with = simulate_outputs(&gb, &tables, &op, &sim, &aa, Some(&outputs)).unwrap();
        assert!(without.mesh_stiffness.is_empty());
        assert_eq!(with.mesh_stiffness.len(), 2 * gb.planets);
        for k in &with.mesh_stiffness {
            assert_eq!(k.len(), with.len());
            assert!(
                k.iter().all(|v| v.is_finite() && *v > 1e8),
                "stiffness samples {k:?}"
            );
        }
        let all = |r: &SimResult| -> Vec<f64> {
            [&r.displacement, &r.velocity, &r.acceleration, &r.mesh_force]
                .into_iter()
                .flatten()
                .flatten()
                .chain(&r.carrier_angle)
                .chain(&r.sun_angle)
                .copied()
                .collect()
        };
        let (a, b) = (all(&without), all(&with));
        assert_eq!(a.len(), b.len());
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    }

    /// Angles computed only at the kept samples are the full record's angles there, to the
    /// bit, and the integrals (what the filters read) do not move.
    #[test]
    fn angles_only_at_the_kept_samples() {
        let (gb, op, sim, tables) = short_chen2013(0.01, Some("sun:crack2.H"));
        let every = simulate::StiffnessSamples::EVERY;
        let kept = simulate::StiffnessSamples {
            first: 7,
            stride: 4,
        };
        let full = simulate::simulate_fine(&gb, &tables, &op, &sim, every, None).unwrap();
        let part =
            simulate::simulate_fine_sampled(&gb, &tables, &op, &sim, every, kept, None).unwrap();
        let n = full.sim.len();
        assert_eq!(part.sim.len(), (n - 1 - 7) / 4 + 1);
        for (m, (c, s)) in part
            .sim
            .carrier_angle
            .iter()
            .zip(&part.sim.sun_angle)
            .enumerate()
        {
            assert_eq!(
                c.to_bits(),
                full.sim.carrier_angle[7 + 4 * m].to_bits(),
                "{m}"
            );
            assert_eq!(s.to_bits(), full.sim.sun_angle[7 + 4 * m].to_bits(), "{m}");
        }
        let bits = |r: &simulate::FineRun| -> Vec<u64> {
            r.integral
                .iter()
                .chain(&r.impulse_integral)
                .flatten()
                .map(|v| v.to_bits())
                .collect()
        };
        assert_eq!(bits(&part), bits(&full));
        let stride0 = simulate::StiffnessSamples {
            first: 0,
            stride: 0,
        };
        assert!(
            simulate::simulate_fine_sampled(&gb, &tables, &op, &sim, every, stride0, None).is_err()
        );
    }

    /// The housing sensors read the ring-planet mesh forces only: the integrator then carries
    /// the impulse integrals of those meshes alone, and every series they read has the bits
    /// it has with all outputs computed (sun Crack2 H, so that the contact states are many).
    #[test]
    fn mesh_force_series_only_where_read() {
        let (gb, op, sim, tables) = short_chen2013(0.02, Some("sun:crack2.H"));
        let aa = AntiAlias::default();
        let outputs = crate::sensor::required_outputs(&Default::default(), gb.planets);
        let read = simulate_outputs(&gb, &tables, &op, &sim, &aa, Some(&outputs)).unwrap();
        let full = simulate_outputs(&gb, &tables, &op, &sim, &aa, None).unwrap();
        let ring = |name: &str| name.starts_with("ring-planet");
        let mut ring_meshes = 0;
        for (j, name) in read.mesh_names.iter().enumerate() {
            if ring(name) {
                ring_meshes += 1;
                let (a, b) = (&read.mesh_force[j], &full.mesh_force[j]);
                assert_eq!(a.len(), read.len(), "{name}");
                assert!(
                    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{name}: the force differs from the full run's"
                );
            } else {
                assert!(read.mesh_force[j].is_empty(), "{name} was not asked for");
                assert_eq!(full.mesh_force[j].len(), full.len());
            }
        }
        assert_eq!(ring_meshes, gb.planets);
        for (d, name) in read.dof_names.iter().enumerate() {
            let (a, b) = (&read.acceleration[d], &full.acceleration[d]);
            if !a.is_empty() {
                assert!(
                    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{name}: the acceleration differs from the full run's"
                );
            }
        }
    }

    #[test]
    fn derivative_taps_differentiate_in_band_and_stop_the_rest() {
        // d/dt of sin(2π f t) is 2π f cos(2π f t), d²/dt² is −(2π f)² sin(2π f t) and d³/dt³
        // −(2π f)³ cos(2π f t) in the band; above the cut-off the composite filters stop like
        // the low-pass.
        let aa = AntiAlias::default();
        let (fs, r) = (20_000.0, 4);
        let f_in = fs * r as f64;
        let h = aa.taps();
        let g = derivative_taps(&h, f_in);
        let g2 = second_derivative_taps(&h, f_in);
        let g3 = third_derivative_taps(&h, f_in);
        assert_eq!(g2.len(), g.len());
        assert_eq!(g.len() / 2, aa.half_taps + DIFF_HALF);
        let half = g3.len() / 2;
        assert_eq!(half, aa.half_taps + 2 * DIFF_HALF);
        let n_out = 400;
        let n_fine = 2 * half + (n_out - 1) * r + 1;
        for (f, gain) in [(350.0, 1.0), (3500.0, 1.0), (7000.0, 1.0), (19_701.0, 0.0)] {
            let w = 2.0 * PI * f;
            let x: Vec<f64> = (0..n_fine)
                .map(|i| (w * (i as f64 - half as f64) / f_in).sin())
                .collect();
            let y = fir_decimate(&x, &g, r, half, n_out);
            let y2 = fir_decimate(&x, &g2, r, half, n_out);
            let y3 = fir_decimate(&x, &g3, r, half, n_out);
            let (mut err, mut err2, mut err3): (f64, f64, f64) = (0.0, 0.0, 0.0);
            for (k, ((v, v2), v3)) in y.iter().zip(&y2).zip(&y3).enumerate() {
                let t = k as f64 / fs;
                let (s, c) = (w * t).sin_cos();
                err = err.max((v - gain * w * c).abs());
                err2 = err2.max((v2 + gain * w * w * s).abs());
                err3 = err3.max((v3 + gain * w * w * w * c).abs());
            }
            // The low-pass's own pass-band ripple (≤ 1.2% at 7 kHz) sets the in-band bound.
            let tol = if gain > 0.0 { 0.012 } else { 2e-3 };
            assert!(err <= tol * w, "{f} Hz: d/dt max error {err:e}");
            assert!(err2 <= tol * w * w, "{f} Hz: d²/dt² max error {err2:e}");
            assert!(err3 <= tol * w * w * w, "{f} Hz: d³/dt³ max error {err3:e}");
        }
    }

    #[test]
    fn bad_settings_are_refused() {
        for aa in [
            AntiAlias {
                oversampling: 0,
                ..Default::default()
            },
            AntiAlias {
                half_taps: 2,
                ..Default::default()
            },
            AntiAlias {
                cutoff_fraction: 0.6,
                ..Default::default()
            },
        ] {
            assert!(aa.validate().unwrap_err().is_input());
        }
    }
}
