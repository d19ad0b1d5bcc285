//! Amplitude spectra, the amplitude-picking rule, and the envelope (Hilbert) spectrum.
//!
//! Scaling: single-sided, Hann-windowed, amplitude-correct, so a unit-amplitude sine gives
//! amplitude 1 at its bin: A_k = 2 |Σ_j w_j x_j e^{−2πijk/n}| / Σ_j w_j with the periodic
//! (DFT-even) Hann window w_j = ½ − ½ cos(2πj/n), Σ w = n/2 (DC and the Nyquist bin are not
//! doubled). The windowed spectrum is obtained from the unwindowed one by the exact three-tap
//! convolution Y_k = ½X_k − ¼X_{k−1} − ¼X_{k+1}, so one FFT serves both the amplitude spectrum and
//! the Hilbert transform.
//!
//! Picking rule ([`pick_hann`]): the amplitude "at f" is the largest of the three bins nearest to
//! f/Δf (Δf = 1/T), corrected for the Hann scalloping loss by two-bin interpolation (Grandke
//! 1983): with α = (larger neighbour)/(peak bin), the tone's offset is δ = (2α − 1)/(α + 1) bins
//! and the amplitude is A_peak / W(δ), W(δ) = sin(πδ) / (πδ (1 − δ²)). For a record holding an
//! integer number of periods of the tone (δ = 0, α = ½) this is the exact bin; otherwise it is
//! exact for a single isolated tone. Components closer than about two bins (2/T) are not
//! resolved: a tone within one bin of f is reported as the amplitude at f.
//! Reference: Grandke, T. (1983) "Interpolation algorithms for discrete Fourier transforms of
//! weighted signals", IEEE Trans. Instrum. Meas. 32(2), 350–355; Harris (1978).

use std::f64::consts::PI;

use realfft::num_complex::Complex;

/// A single-sided amplitude spectrum (see the module doc for the scaling).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AmplitudeSpectrum {
    /// Bin spacing Δf = 1/T (Hz, or orders for an angle-domain spectrum).
    pub df: f64,
    /// Amplitude per bin, bins 0..=n/2.
    pub amp: Vec<f64>,
}

impl AmplitudeSpectrum {
    /// Amplitude at frequency `f` by the picking rule of [`pick_hann`]; NaN outside [0, Nyquist].
    pub fn amplitude_at(&self, f: f64) -> f64 {
        pick_hann(&self.amp, f / self.df)
    }

    /// Frequency of bin k (Hz).
    pub fn frequency(&self, k: usize) -> f64 {
        k as f64 * self.df
    }

    /// Index of the largest bin in `[f_lo, f_hi]` (Hz), if any bin lies there.
    pub fn argmax_in(&self, f_lo: f64, f_hi: f64) -> Option<usize> {
        let lo = (f_lo / self.df).ceil().max(0.0) as usize;
        let hi = ((f_hi / self.df).floor() as usize).min(self.amp.len().saturating_sub(1));
        (lo..=hi).max_by(|&a, &b| self.amp[a].total_cmp(&self.amp[b]))
    }
}

/// Amplitude at fractional bin `kf` of a Hann amplitude spectrum: the largest of the bins
/// round(kf) − 1 ..= round(kf) + 1, divided by the Hann response W(δ) at the offset δ found from the
/// larger neighbour (module doc). NaN when kf is outside the spectrum.
pub fn pick_hann(amp: &[f64], kf: f64) -> f64 {
    if amp.is_empty() || !kf.is_finite() || kf < -0.5 || kf > amp.len() as f64 - 0.5 {
        return f64::NAN;
    }
    let last = amp.len() - 1;
    let kc = (kf.round() as usize).min(last);
    let lo = kc.saturating_sub(1);
    let hi = (kc + 1).min(last);
    let mut k = lo;
    for j in lo..=hi {
        if amp[j] > amp[k] {
            k = j;
        }
    }
    let a = amp[k];
    if a <= 0.0 {
        return 0.0;
    }
    let left = if k > 0 { amp[k - 1] } else { 0.0 };
    let right = if k < last { amp[k + 1] } else { 0.0 };
    let alpha = (left.max(right) / a).min(1.0);
    let delta = ((2.0 * alpha - 1.0) / (alpha + 1.0)).clamp(0.0, 0.5);
    a / hann_response(delta)
}

/// Normalised magnitude response of the Hann window at an offset of δ bins,
/// W(δ) = sin(πδ) / (πδ (1 − δ²)), W(0) = 1.
pub fn hann_response(delta: f64) -> f64 {
    if delta.abs() < 1e-9 {
        1.0
    } else if (delta.abs() - 1.0).abs() < 1e-9 {
        0.5
    } else {
        (PI * delta).sin() / (PI * delta * (1.0 - delta * delta))
    }
}

/// Modulus |c| = sqrt(re² + im²) without `hypot`'s overflow guard (libm `hypot` is several
/// times slower; the guard only matters for |c| > 1e154, far beyond any physical amplitude).
#[inline]
pub fn modulus(c: Complex<f64>) -> f64 {
    (c.re * c.re + c.im * c.im).sqrt()
}

/// Fill `amp` (length n/2 + 1) with the Hann amplitude spectrum of a length-`n` record from its
/// unwindowed real FFT `x` (bins 0..=n/2), via Y_k = ½X_k − ¼X_{k−1} − ¼X_{k+1} (periodic Hann,
/// Hermitian extension at the ends).
pub fn hann_amplitude_from_fft(x: &[Complex<f64>], n: usize, amp: &mut [f64]) {
    let m = x.len();
    debug_assert_eq!(m, n / 2 + 1);
    debug_assert_eq!(amp.len(), m);
    let at = |k: isize| -> Complex<f64> {
        if k < 0 {
            x[(-k) as usize].conj()
        } else if (k as usize) < m {
            x[k as usize]
        } else {
            // X_{n−k} = conj(X_k)
            x[n - k as usize].conj()
        }
    };
    let scale = 4.0 / n as f64; // 2 / Σw with Σw = n/2
    let edge_bin = |k: usize| {
        let ki = k as isize;
        let y = x[k] * 0.5 - (at(ki - 1) + at(ki + 1)) * 0.25;
        let edge = k == 0 || (n % 2 == 0 && k == m - 1);
        modulus(y) * if edge { scale * 0.5 } else { scale }
    };
    if m < 3 {
        for (k, a) in amp.iter_mut().enumerate() {
            *a = edge_bin(k);
        }
        return;
    }
    amp[0] = edge_bin(0);
    amp[m - 1] = edge_bin(m - 1);
    // Interior bins: both neighbours are stored bins.
    for (a, w) in amp[1..m - 1].iter_mut().zip(x.windows(3)) {
        let y = w[1] * 0.5 - (w[0] + w[2]) * 0.25;
        *a = modulus(y) * scale;
    }
}

/// Periodic Hann window of length n: w_j = ½ − ½ cos(2πj/n).
pub fn hann_periodic(n: usize) -> Vec<f64> {
    (0..n)
        .map(|j| 0.5 - 0.5 * (2.0 * PI * j as f64 / n as f64).cos())
        .collect()
}

/// Length of the demodulated envelope grid for a record of n samples whose band holds
/// `band_bins` FFT bins and whose envelope spectrum must reach bin `max_bin`: the smallest power of
/// two ≥ max(4·band_bins, 4·max_bin, 64), capped at the next power of two ≥ n.
pub fn envelope_grid_len(n: usize, band_bins: usize, max_bin: usize) -> usize {
    let need = (4 * band_bins).max(4 * max_bin).max(64);
    need.next_power_of_two().min(n.next_power_of_two().max(64))
}

/// Band [f_lo, f_hi] (Hz, exclusive) of the envelope analysis around the mesh frequency:
/// f_m (1 ± b), clipped to (0, Nyquist).
pub fn envelope_band(f_m: f64, half_width_ratio: f64, fs: f64) -> (f64, f64) {
    let lo = (f_m * (1.0 - half_width_ratio)).max(0.0);
    let hi = (f_m * (1.0 + half_width_ratio)).min(0.5 * fs);
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hann_response_at_half_bin_is_scalloping_loss() {
        // 1.42 dB scalloping loss of the Hann window (Harris 1978, Table 1).
        let db = -20.0 * hann_response(0.5).log10();
        assert!((db - 1.42).abs() < 0.01, "{db}");
    }

    #[test]
    fn pick_on_synthetic_hann_lines() {
        // Hann lines of a unit tone at offset δ: A_k = |W(k − k0 − δ)|.
        for &d in &[0.0, 0.1, 0.3, 0.5] {
            let amp: Vec<f64> = (0..20)
                .map(|k| {
                    let u = k as f64 - 10.0 - d;
                    hann_response(u.abs()).abs()
                })
                .collect();
            let a = pick_hann(&amp, 10.0 + d);
            assert!((a - 1.0).abs() < 1e-9, "δ={d}: {a}");
        }
    }
}
