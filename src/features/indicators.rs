//! Gear condition indicators on a time-synchronous average (docs/features.md).
//!
//! References: Stewart (1977) FM0/FM4; Zakrajsek, Townsend & Decker (1994) NA4, NB4;
//! Martin (1989) M6A, M8A; Lebold, McClintic, Campbell, Byington & Maynard (2000) review;
//! Večeř, Kreidl & Šmíd (2005) ER and definitions used here.
//!
//! From the TSA x (P points per revolution, order spectrum X_o by a real FFT):
//! - y = regular signal: x restricted to the regular orders ([`super::tsa::order_sets`]),
//!   d = x − y (difference signal), r = x minus the mesh orders only (residual);
//! - FM0 = PP(x) / Σ_{o ∈ mesh} A_o, A_o = 2|X_o|/P the order amplitude;
//! - FM4 = m4(d)/m2(d)², M6A = m6(d)/m2(d)³, M8A = m8(d)/m2(d)⁴, with m_k the k-th central moment
//!   (1/P) Σ (d − d̄)^k — identical to N Σ(d − d̄)⁴ / [Σ(d − d̄)²]² etc.;
//! - NA4 = m4(r) / m2_0(r)², m2_0 the variance of the healthy-baseline residual of the same
//!   channel and domain (the Zakrajsek "mean variance of the runs so far" with the healthy run as
//!   reference); without a baseline m2_0 = m2(r), so NA4 is the kurtosis of r;
//! - NB4 = m4(e)/m2_0(e)², e = |analytic signal of x band-passed to the orders (Z/2, 3Z/2)|
//!   around the mesh order Z, baseline as for NA4;
//! - ER = RMS(d)/RMS(y) (energy ratio), RMS with the mean removed.

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};

use super::spectrum::modulus;
use super::tsa::OrderSets;

/// Names of the angle-domain indicators, in the order of [`AngleIndicators::to_array`].
pub const INDICATOR_NAMES: [&str; 9] = [
    "fm0",
    "fm4",
    "m6a",
    "m8a",
    "na4",
    "nb4",
    "er",
    "residual_variance",
    "envelope_variance",
];

/// Formulas of the indicators (same order as [`INDICATOR_NAMES`]).
pub const INDICATOR_FORMULAS: [&str; 9] = [
    "FM0 = PP(x) / Σ_{o∈mesh} A_o (x = TSA, A_o = 2|X_o|/P)",
    "FM4 = P Σ(d−d̄)⁴ / [Σ(d−d̄)²]², d = x − y (y = regular orders)",
    "M6A = P² Σ(d−d̄)⁶ / [Σ(d−d̄)²]³",
    "M8A = P³ Σ(d−d̄)⁸ / [Σ(d−d̄)²]⁴",
    "NA4 = m4(r) / m2_0(r)², r = x − mesh orders, m2_0 = healthy-baseline variance of r (own if no baseline)",
    "NB4 = m4(e) / m2_0(e)², e = envelope of x band-passed to orders (Z/2, 3Z/2), m2_0 as NA4",
    "ER = RMS(d) / RMS(y)",
    "m2(r) = (1/P) Σ (r − r̄)² (the NA4 reference a healthy run provides)",
    "m2(e) = (1/P) Σ (e − ē)² (the NB4 reference a healthy run provides)",
];

/// Reference of the indicators.
pub const INDICATOR_REFERENCE: &str = "Stewart 1977 (FM0, FM4); Martin 1989 (M6A, M8A); Zakrajsek, Townsend & Decker 1994 (NA4, NB4); Vecer, Kreidl & Smid 2005 (ER); Lebold et al. 2000; planetary regular orders: McFadden & Smith 1985, docs/sensor-path.md, docs/features.md";

/// Condition indicators of one TSA.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngleIndicators {
    /// FM0.
    pub fm0: f64,
    /// FM4 (kurtosis of d).
    pub fm4: f64,
    /// M6A.
    pub m6a: f64,
    /// M8A.
    pub m8a: f64,
    /// NA4.
    pub na4: f64,
    /// NB4.
    pub nb4: f64,
    /// Energy ratio.
    pub er: f64,
    /// Variance of the residual r (NA4 reference).
    pub residual_variance: f64,
    /// Variance of the envelope e (NB4 reference).
    pub envelope_variance: f64,
}

impl AngleIndicators {
    /// All NaN (no whole revolution in the record).
    pub const NAN: Self = Self {
        fm0: f64::NAN,
        fm4: f64::NAN,
        m6a: f64::NAN,
        m8a: f64::NAN,
        na4: f64::NAN,
        nb4: f64::NAN,
        er: f64::NAN,
        residual_variance: f64::NAN,
        envelope_variance: f64::NAN,
    };

    /// Values in the order of [`INDICATOR_NAMES`].
    pub fn to_array(&self) -> [f64; 9] {
        [
            self.fm0,
            self.fm4,
            self.m6a,
            self.m8a,
            self.na4,
            self.nb4,
            self.er,
            self.residual_variance,
            self.envelope_variance,
        ]
    }
}

/// Central moments (mean, m2, m3, m4, m6, m8) with m_k = (1/n) Σ (x − x̄)^k (two passes; the
/// sums run on four independent lanes so they vectorise).
pub fn central_moments(x: &[f64]) -> (f64, f64, f64, f64, f64, f64) {
    const L: usize = 4;
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let mut acc = [[0.0f64; L]; 5];
    let mut add = |k: usize, v: f64| {
        let d = v - mean;
        let d2 = d * d;
        let d4 = d2 * d2;
        acc[0][k] += d2;
        acc[1][k] += d2 * d;
        acc[2][k] += d4;
        acc[3][k] += d4 * d2;
        acc[4][k] += d4 * d4;
    };
    let chunks = x.chunks_exact(L);
    let tail = chunks.remainder();
    for c in chunks {
        for (k, &v) in c.iter().enumerate() {
            add(k, v);
        }
    }
    for (k, &v) in tail.iter().enumerate() {
        add(k, v);
    }
    let m = |j: usize| acc[j].iter().sum::<f64>() / n;
    (mean, m(0), m(1), m(2), m(3), m(4))
}

fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 && b.is_finite() {
        a / b
    } else {
        f64::NAN
    }
}

/// Reusable FFT plans and buffers for [`IndicatorEngine::analyze`] (no allocation once the sizes
/// have been seen).
pub struct IndicatorEngine {
    real: RealFftPlanner<f64>,
    cplx: FftPlanner<f64>,
    spec: Vec<Complex<f64>>,
    work: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
    rbuf: Vec<f64>,
    d: Vec<f64>,
    r: Vec<f64>,
    env: Vec<Complex<f64>>,
    envr: Vec<f64>,
    mask_mesh: Vec<bool>,
    mask_reg: Vec<bool>,
}

impl Default for IndicatorEngine {
    fn default() -> Self {
        Self::new()
    }
}

impl IndicatorEngine {
    /// Empty engine; plans are made on first use of each size and cached.
    pub fn new() -> Self {
        Self {
            real: RealFftPlanner::new(),
            cplx: FftPlanner::new(),
            spec: Vec::new(),
            work: Vec::new(),
            scratch: Vec::new(),
            rbuf: Vec::new(),
            d: Vec::new(),
            r: Vec::new(),
            env: Vec::new(),
            envr: Vec::new(),
            mask_mesh: Vec::new(),
            mask_reg: Vec::new(),
        }
    }

    fn inverse_masked(
        inv: &Arc<dyn ComplexToReal<f64>>,
        spec: &[Complex<f64>],
        keep: impl Fn(usize) -> bool,
        work: &mut Vec<Complex<f64>>,
        scratch: &mut Vec<Complex<f64>>,
        out: &mut [f64],
    ) {
        work.clear();
        work.extend(
            spec.iter()
                .enumerate()
                .map(|(o, &v)| if keep(o) { v } else { Complex::new(0.0, 0.0) }),
        );
        let p = out.len();
        work[0].im = 0.0;
        if p % 2 == 0 {
            let last = work.len() - 1;
            work[last].im = 0.0;
        }
        scratch.resize(inv.get_scratch_len(), Complex::new(0.0, 0.0));
        inv.process_with_scratch(work, out, scratch)
            .expect("inverse FFT sizes match");
        let s = 1.0 / p as f64;
        out.iter_mut().for_each(|v| *v *= s);
    }

    /// Indicators of the TSA `x` (P points per revolution) with mesh order `z` and order sets
    /// `sets`; `reference = Some((m2_0(r), m2_0(e)))` from a healthy baseline (NA4/NB4).
    pub fn analyze(
        &mut self,
        x: &[f64],
        z: usize,
        sets: &OrderSets,
        reference: Option<(f64, f64)>,
    ) -> AngleIndicators {
        let p = x.len();
        if p < 8 || x.iter().any(|v| !v.is_finite()) {
            return AngleIndicators::NAN;
        }
        let fwd: Arc<dyn RealToComplex<f64>> = self.real.plan_fft_forward(p);
        let inv: Arc<dyn ComplexToReal<f64>> = self.real.plan_fft_inverse(p);
        let m = p / 2 + 1;
        self.rbuf.clear();
        self.rbuf.extend_from_slice(x);
        self.spec.resize(m, Complex::new(0.0, 0.0));
        self.scratch
            .resize(fwd.get_scratch_len(), Complex::new(0.0, 0.0));
        fwd.process_with_scratch(&mut self.rbuf, &mut self.spec, &mut self.scratch)
            .expect("forward FFT sizes match");

        self.mask_mesh.clear();
        self.mask_mesh.resize(m, false);
        self.mask_reg.clear();
        self.mask_reg.resize(m, false);
        for &o in sets.mesh.iter().filter(|&&o| o < m) {
            self.mask_mesh[o] = true;
        }
        for &o in sets.regular.iter().filter(|&&o| o < m) {
            self.mask_reg[o] = true;
        }

        // FM0
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &v in x {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        let amp_scale = 2.0 / p as f64;
        let mesh_sum: f64 = (0..m)
            .filter(|&o| self.mask_mesh[o])
            .map(|o| modulus(self.spec[o]) * amp_scale)
            .sum();
        let fm0 = ratio(hi - lo, mesh_sum);

        // d = x − y (drop the regular orders), r = x − mesh orders
        self.d.resize(p, 0.0);
        self.r.resize(p, 0.0);
        let reg = &self.mask_reg;
        Self::inverse_masked(
            &inv,
            &self.spec,
            |o| !reg[o],
            &mut self.work,
            &mut self.scratch,
            &mut self.d,
        );
        let mesh = &self.mask_mesh;
        Self::inverse_masked(
            &inv,
            &self.spec,
            |o| !mesh[o],
            &mut self.work,
            &mut self.scratch,
            &mut self.r,
        );
        let (_, d2, _, d4, d6, d8) = central_moments(&self.d);
        let fm4 = ratio(d4, d2 * d2);
        let m6a = ratio(d6, d2 * d2 * d2);
        let m8a = ratio(d8, (d2 * d2) * (d2 * d2));
        let (_, r2, _, r4, _, _) = central_moments(&self.r);
        // y = x − d
        let mut y_mean = 0.0;
        for (xi, di) in x.iter().zip(&self.d) {
            y_mean += xi - di;
        }
        y_mean /= p as f64;
        let mut y2 = 0.0;
        for (xi, di) in x.iter().zip(&self.d) {
            let v = xi - di - y_mean;
            y2 += v * v;
        }
        y2 /= p as f64;
        let er = ratio(d2.sqrt(), y2.sqrt());

        // Envelope of x band-passed to orders (Z/2, 3Z/2), demodulated to a grid of E points.
        let o_lo = z / 2 + 1;
        let o_hi = ((3 * z).div_ceil(2)).saturating_sub(1).min(m - 1);
        let (e2, e4) = if z >= 2 && o_hi >= o_lo {
            let band = o_hi - o_lo + 1;
            let e = (8 * band)
                .next_power_of_two()
                .clamp(64, p.next_power_of_two().max(64));
            self.env.clear();
            self.env.resize(e, Complex::new(0.0, 0.0));
            for o in o_lo..=o_hi {
                let k = (o as isize - z as isize).rem_euclid(e as isize) as usize;
                self.env[k] = self.spec[o] * (2.0 / p as f64);
            }
            let ifft: Arc<dyn Fft<f64>> = self.cplx.plan_fft_inverse(e);
            self.scratch
                .resize(ifft.get_inplace_scratch_len(), Complex::new(0.0, 0.0));
            ifft.process_with_scratch(&mut self.env, &mut self.scratch);
            self.envr.clear();
            self.envr.extend(self.env.iter().map(|&c| modulus(c)));
            let (_, e2, _, e4, _, _) = central_moments(&self.envr);
            (e2, e4)
        } else {
            (f64::NAN, f64::NAN)
        };
        let (r_ref, e_ref) = reference.unwrap_or((r2, e2));
        AngleIndicators {
            fm0,
            fm4,
            m6a,
            m8a,
            na4: ratio(r4, r_ref * r_ref),
            nb4: ratio(e4, e_ref * e_ref),
            er,
            residual_variance: r2,
            envelope_variance: e2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_of_square_wave() {
        let x: Vec<f64> = (0..100)
            .map(|i| if i % 2 == 0 { 2.0 } else { 0.0 })
            .collect();
        let (m, m2, m3, m4, m6, m8) = central_moments(&x);
        assert_eq!((m, m2, m3, m4, m6, m8), (1.0, 1.0, 0.0, 1.0, 1.0, 1.0));
    }
}
