//! Discrete-time second-order sections (biquads) for the housing path and the sensor band limits.
//!
//! Every filter here is designed in continuous time and mapped to discrete time with the
//! bilinear transform s = K (1 − z⁻¹)/(1 + z⁻¹), K = ω₀ / tan(ω₀ T/2), i.e. *prewarped* at the
//! filter's characteristic frequency ω₀ = 2π f₀ (T = 1/f_s). Consequences, by construction:
//! - the bilinear transform maps the left half s-plane into the unit disc, so an analog-stable
//!   section (ζ > 0, Q > 0) gives a digital section with both poles strictly inside |z| = 1;
//! - the analog response at ω₀ appears at exactly f₀ in the digital response (the corner of a
//!   Butterworth section, the peak of a resonance); away from f₀ frequencies are warped by
//!   ω_a = K tan(ω_d T/2), which compresses the response toward Nyquist (a low-pass gains extra
//!   attenuation near f_s/2, a resonance's half-power bandwidth shrinks slightly near Nyquist).
//!
//! Reference: Oppenheim & Schafer, *Discrete-Time Signal Processing* (3rd ed.), §7.1.2 (bilinear
//! transformation, prewarping); Butterworth pole placement Q_k = 1/(2 cos((2k−1)π/(2n))).
//! Impulse invariance was not used: it aliases the response of the low-pass/high-pass sections
//! and does not place a resonance peak exactly at f₀.

use std::f64::consts::PI;

/// One second-order section H(z) = (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²), run in direct
/// form II transposed with f64 state (two state variables, no allocation per sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    /// Numerator coefficients b0, b1, b2.
    pub b: [f64; 3],
    /// Denominator coefficients a1, a2 (a0 normalised to 1).
    pub a: [f64; 2],
    s1: f64,
    s2: f64,
}

impl Biquad {
    /// A section from normalised coefficients (a0 = 1), with zero state.
    pub fn new(b: [f64; 3], a: [f64; 2]) -> Self {
        Self {
            b,
            a,
            s1: 0.0,
            s2: 0.0,
        }
    }

    /// From unnormalised coefficients (b0, b1, b2) / (a0, a1, a2).
    fn from_raw(b: [f64; 3], a: [f64; 3]) -> Self {
        let a0 = a[0];
        Self::new([b[0] / a0, b[1] / a0, b[2] / a0], [a[1] / a0, a[2] / a0])
    }

    /// Resonance (normalised band-pass) of peak gain `gain` at `f0_hz` with damping ratio `zeta`:
    ///
    /// H(s) = gain · 2ζω₀ s / (s² + 2ζω₀ s + ω₀²),   |H(jω₀)| = gain, ∠H(jω₀) = 0,
    ///
    /// the single-mode term of a modal accelerance normalised to its peak (the housing transfer
    /// of one structural mode). Bilinear with prewarping at f₀ (k = tan(π f₀/f_s)):
    /// b = g·2ζk·(1, 0, −1)/a0, a = (1 + 2ζk + k², 2(k² − 1), 1 − 2ζk + k²)/a0.
    pub fn resonance(f0_hz: f64, zeta: f64, gain: f64, fs_hz: f64) -> Self {
        let k = (PI * f0_hz / fs_hz).tan();
        let c = 2.0 * zeta * k;
        Self::from_raw(
            [gain * c, 0.0, -gain * c],
            [1.0 + c + k * k, 2.0 * (k * k - 1.0), 1.0 - c + k * k],
        )
    }

    /// Accelerance of one structural mode, force (N) in, acceleration (m/s²) out:
    ///
    /// H(s) = (1/m) · s² / (s² + 2ζω₀ s + ω₀²),   |H(jω₀)| = 1/(2ζm), H(0) = 0, H(∞) = 1/m
    ///
    /// (Ewins, *Modal Testing*, §2.3), discretised by **pole–zero matching** rather than the
    /// bilinear transform of the other sections: poles z = exp(s_p T) exactly (so the free decay
    /// has the mode's damped frequency ω₀√(1−ζ²) and rate ζω₀), a double zero at z = 1 (the s²
    /// of the accelerance, exact to second order at low frequency) and the gain that makes
    /// |H(e^{jω₀T})| = 1/(2ζm). With f_s = 20 kHz and ζ = 0.02 the magnitude stays within 0.1 %
    /// of H(jω) below f₀ for f₀ = 2 kHz, 1.1 % for 3.9 kHz and 9 % for 6.3 kHz, where the
    /// bilinear transform prewarped at f₀ errs by 7 %, 24 % and 58 % on the stiffness line
    /// (Franklin, Powell & Workman, *Digital Control of Dynamic Systems*, §6.3.2).
    /// b = g (1, −2, 1), a = (−2r cos ω_d T, r²), r = exp(−ζω₀T), ω_d = ω₀√(1−ζ²).
    pub fn accelerance(f0_hz: f64, zeta: f64, modal_mass_kg: f64, fs_hz: f64) -> Self {
        let t = 1.0 / fs_hz;
        let w0 = 2.0 * PI * f0_hz;
        let wd = w0 * (1.0 - zeta * zeta).max(0.0).sqrt();
        let r = (-zeta * w0 * t).exp();
        let unit = Self::new([1.0, -2.0, 1.0], [-2.0 * r * (wd * t).cos(), r * r]);
        let g = 1.0 / (2.0 * zeta * modal_mass_kg) / unit.magnitude(f0_hz, fs_hz);
        Self::new([g, -2.0 * g, g], unit.a)
    }

    /// Second-order low-pass H(s) = ω_c² / (s² + (ω_c/Q) s + ω_c²), bilinear prewarped at f_c.
    pub fn lowpass(fc_hz: f64, q: f64, fs_hz: f64) -> Self {
        let k = (PI * fc_hz / fs_hz).tan();
        let k2 = k * k;
        Self::from_raw(
            [k2, 2.0 * k2, k2],
            [1.0 + k / q + k2, 2.0 * (k2 - 1.0), 1.0 - k / q + k2],
        )
    }

    /// Second-order high-pass H(s) = s² / (s² + (ω_c/Q) s + ω_c²), bilinear prewarped at f_c.
    pub fn highpass(fc_hz: f64, q: f64, fs_hz: f64) -> Self {
        let k = (PI * fc_hz / fs_hz).tan();
        let k2 = k * k;
        Self::from_raw(
            [1.0, -2.0, 1.0],
            [1.0 + k / q + k2, 2.0 * (k2 - 1.0), 1.0 - k / q + k2],
        )
    }

    /// Filter one sample (direct form II transposed).
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.s1;
        self.s1 = self.b[1] * x - self.a[0] * y + self.s2;
        self.s2 = self.b[2] * x - self.a[1] * y;
        y
    }

    /// Clear the state.
    pub fn reset(&mut self) {
        self.s1 = 0.0;
        self.s2 = 0.0;
    }

    /// Complex response H(e^{jωT}) at `f_hz` as (re, im).
    pub fn response(&self, f_hz: f64, fs_hz: f64) -> (f64, f64) {
        let w = 2.0 * PI * f_hz / fs_hz;
        // z^-1 = e^{-jw}
        let (c1, s1) = (w.cos(), -w.sin());
        let (c2, s2) = ((2.0 * w).cos(), -(2.0 * w).sin());
        let nr = self.b[0] + self.b[1] * c1 + self.b[2] * c2;
        let ni = self.b[1] * s1 + self.b[2] * s2;
        let dr = 1.0 + self.a[0] * c1 + self.a[1] * c2;
        let di = self.a[0] * s1 + self.a[1] * s2;
        let den = dr * dr + di * di;
        ((nr * dr + ni * di) / den, (ni * dr - nr * di) / den)
    }

    /// Magnitude |H(e^{jωT})| at `f_hz`.
    pub fn magnitude(&self, f_hz: f64, fs_hz: f64) -> f64 {
        let (re, im) = self.response(f_hz, fs_hz);
        re.hypot(im)
    }

    /// Largest pole modulus (< 1 for a stable section).
    pub fn pole_radius(&self) -> f64 {
        // z² + a1 z + a2 = 0
        let (a1, a2) = (self.a[0], self.a[1]);
        let disc = a1 * a1 - 4.0 * a2;
        if disc >= 0.0 {
            let r = disc.sqrt();
            ((-a1 + r) / 2.0).abs().max(((-a1 - r) / 2.0).abs())
        } else {
            a2.abs().sqrt()
        }
    }
}

/// Q factors of the second-order sections of an even-order-`n` Butterworth filter:
/// Q_k = 1 / (2 cos((2k − 1)π / (2n))), k = 1..n/2.
pub fn butterworth_qs(order: u32) -> Vec<f64> {
    let n = order as f64;
    (1..=order / 2)
        .map(|k| 1.0 / (2.0 * ((2.0 * k as f64 - 1.0) * PI / (2.0 * n)).cos()))
        .collect()
}

/// A cascade of biquads (series connection).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Cascade {
    /// The sections, applied in order.
    pub sections: Vec<Biquad>,
}

impl Cascade {
    /// Butterworth low-pass of even `order` with corner `fc_hz` (−3.01 dB at f_c exactly).
    pub fn butterworth_lowpass(order: u32, fc_hz: f64, fs_hz: f64) -> Self {
        Self {
            sections: butterworth_qs(order)
                .into_iter()
                .map(|q| Biquad::lowpass(fc_hz, q, fs_hz))
                .collect(),
        }
    }

    /// Butterworth high-pass of even `order` with corner `fc_hz` (−3.01 dB at f_c exactly).
    pub fn butterworth_highpass(order: u32, fc_hz: f64, fs_hz: f64) -> Self {
        Self {
            sections: butterworth_qs(order)
                .into_iter()
                .map(|q| Biquad::highpass(fc_hz, q, fs_hz))
                .collect(),
        }
    }

    /// Filter `x` in place (state starts at zero).
    pub fn apply(&mut self, x: &mut [f64]) {
        for s in &mut self.sections {
            s.reset();
            for v in x.iter_mut() {
                *v = s.step(*v);
            }
        }
    }

    /// Magnitude of the cascade at `f_hz`.
    pub fn magnitude(&self, f_hz: f64, fs_hz: f64) -> f64 {
        self.sections
            .iter()
            .map(|s| s.magnitude(f_hz, fs_hz))
            .product()
    }
}
