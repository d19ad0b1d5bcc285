//! Random impairments: white and 1/f (pink) noise, slow drift.
//!
//! All randomness comes from the caller's `ChaCha8Rng` (rand_chacha), so one seed gives
//! bit-identical records on every platform and thread count.

use std::cell::RefCell;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use realfft::RealFftPlanner;

thread_local! {
    /// One FFT planner per thread: it keeps the plans of the lengths it has made, so a dataset
    /// plans each record length once per thread instead of once per channel and run (the
    /// twiddle factors of an 82 000-point plan are ≈ 17 M instructions; 0.7 % of
    /// benchmark-v1's). A plan computes the same transform whoever made it.
    static PLANNER: RefCell<RealFftPlanner<f64>> = RefCell::new(RealFftPlanner::new());
}

/// Fill `out` with independent standard normal samples N(0, 1).
pub fn white(rng: &mut ChaCha8Rng, out: &mut [f64]) {
    for v in out.iter_mut() {
        *v = rng.sample::<f64, _>(StandardNormal);
    }
}

/// Fill `out` with unit-variance pink (1/f) noise by FFT shaping.
///
/// Gaussian white noise is transformed (realfft), bin k ≥ 1 is multiplied by 1/√k so the power
/// spectral density falls as 1/f from the record's lowest frequency 1/T up to Nyquist, the DC
/// bin is zeroed, and the inverse transform is scaled to unit sample variance (the variance of
/// a 1/f process over a finite record depends on the record length, so it is normalised
/// empirically; the shape, not the level, is what this function provides). Reference: Timmer &
/// König (1995), "On generating power law noise", Astron. Astrophys. 300, 707 (spectral
/// shaping of Gaussian white noise; here with deterministic amplitudes rather than random
/// ones, which keeps the Gaussian marginal of the input).
pub fn pink(rng: &mut ChaCha8Rng, out: &mut [f64]) {
    let n = out.len();
    if n < 2 {
        out.iter_mut().for_each(|v| *v = 0.0);
        return;
    }
    white(rng, out);
    let (fwd, inv) = PLANNER.with(|p| {
        let mut planner = p.borrow_mut();
        (planner.plan_fft_forward(n), planner.plan_fft_inverse(n))
    });
    let mut spec = fwd.make_output_vec();
    let mut input = out.to_vec();
    fwd.process(&mut input, &mut spec)
        .expect("realfft forward: buffer sizes come from the plan");
    spec[0] = 0.0.into();
    for (k, c) in spec.iter_mut().enumerate().skip(1) {
        *c *= 1.0 / (k as f64).sqrt();
    }
    // The Nyquist bin (even n) and the DC bin must be real for the inverse transform.
    if n % 2 == 0 {
        let last = spec.len() - 1;
        spec[last].im = 0.0;
    }
    inv.process(&mut spec, out)
        .expect("realfft inverse: buffer sizes come from the plan");
    let mean = out.iter().sum::<f64>() / n as f64;
    let var = out.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64;
    let scale = if var > 0.0 { 1.0 / var.sqrt() } else { 0.0 };
    for v in out.iter_mut() {
        *v = (*v - mean) * scale;
    }
}

/// Random-walk drift: d_0 = 0, d_{i+1} = d_i + σ_step ξ_i with σ_step = a / √f_s, so the
/// standard deviation after 1 s is `a` (units of the channel per √s).
pub fn random_walk(rng: &mut ChaCha8Rng, amplitude: f64, fs_hz: f64, out: &mut [f64]) {
    let step = amplitude / fs_hz.sqrt();
    let mut d = 0.0;
    for v in out.iter_mut() {
        *v = d;
        d += step * rng.sample::<f64, _>(StandardNormal);
    }
}

/// Sinusoidal drift a sin(2π f t + φ), φ uniform in [0, 2π) from `rng`, t = i / f_s.
pub fn sinusoid(rng: &mut ChaCha8Rng, amplitude: f64, f_hz: f64, fs_hz: f64, out: &mut [f64]) {
    let phi: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let w = std::f64::consts::TAU * f_hz / fs_hz;
    for (i, v) in out.iter_mut().enumerate() {
        *v = amplitude * (w * i as f64 + phi).sin();
    }
}
