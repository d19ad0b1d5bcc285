//! Structural transmission path from the gearbox's internal forces to a housing accelerometer:
//! modal accelerances of the ring/housing structure.
//!
//! # Single mode
//!
//! A structural mode j of natural frequency ω_j, modal mass m_j and damping ratio ζ_j, driven by
//! a generalised force Q(t) (N), responds with the modal acceleration
//!
//! A_j(s) = H_j(s) Q(s),   H_j(s) = (1/m_j) · s² / (s² + 2ζ_j ω_j s + ω_j²)   (m/s² per N),
//!
//! the accelerance of one mode (Ewins, *Modal Testing*, 2nd ed., §2.3; the modal sum
//! H(ω) = Σ_j φ_j(x_s) φ_j(x_f) (1/m_j) (−ω²)/(ω_j² − ω² + 2iζ_j ω_j ω) with mass-normalised
//! shapes φ). Below resonance it is stiffness-controlled, |H| ≈ ω²/(m_j ω_j²); at resonance
//! |H| = 1/(2ζ_j m_j); far above, the mass line |H| → 1/m_j. Discrete time: pole–zero matching
//! ([`Biquad::accelerance`]): exact poles, so the resonance and the free decay are exact.
//!
//! # Ring flexural modes (moving mesh loads)
//!
//! The ring gear (or the housing shell it is part of) is a thin circular ring of mean radius R,
//! rim thickness t, face width W and mass per unit length μ. Its in-plane inextensional bending
//! modes of order n ≥ 2 have radial shape w = cos n(θ − θ₀), tangential v = −sin n(θ − θ₀)/n
//! and natural frequency (Hoppe 1871; Blevins, *Formulas for Natural Frequency and Mode Shape*,
//! Table 9-2; Soedel, *Vibrations of Shells and Plates*, 3rd ed., §5.4)
//!
//! ω_n² = (E I / (μ R⁴)) · n² (n² − 1)² / (n² + 1),   I = W t³/12,
//!
//! with modal mass M_n = μ R π (1 + 1/n²) for each of the two degenerate shapes (cos and sin).
//! μ = m_ring / (2π R) takes the configured ring mass, teeth included: the teeth add mass but
//! hardly any bending stiffness. The rim thickness t defaults to the backup ratio
//! m_B = t/h_t = 1.2 of the tooth height h_t, the thinnest rim that the rating standards
//! accept without a rim-thickness derating (AGMA 2001-D04 §15 and ISO 6336-3 Y_B = 1 for
//! m_B ≥ 1.2); a ring bolted into a stiff housing behaves as a thicker rim (give
//! `rim_thickness_mm`, or measured `ring_modes`). A point load with radial component F_r and tangential F_t at
//! the fixed-frame angle φ(t) has the generalised forces
//!
//! Q_c,n = F_r cos nφ − (F_t/n) sin nφ,   Q_s,n = F_r sin nφ + (F_t/n) cos nφ,
//!
//! and a sensor at θ_k reads the radial acceleration Σ_n cos nθ_k A_c,n + sin nθ_k A_s,n
//! (tangential: Σ_n (−sin nθ_k A_c,n + cos nθ_k A_s,n)/n). Because the load angle φ(t) turns
//! with the carrier, the transfer from a mesh force to the sensor varies in time: this *is* the
//! planet-pass modulation, derived here from the ring's mode shapes instead of being imposed
//! as a window. The ring's flexibility is coupled one way (the gear dynamics see a rigid ring,
//! as in Chen & Shao 2013; Wu & Parker 2008 give the two-way elastic-ring model).
//!
//! # Bearing reactions (central forces)
//!
//! The sun and carrier bearings sit in the housing: their reaction forces k_b q (fixed frame)
//! act on it at its centre, where the ring's n ≥ 2 shapes have no net work; they drive the
//! housing's rigid-body modes. Default: one mode per direction, the ring on its supports,
//! ω_b² = k_ring/m_ring with modal mass m_ring (the ring mount of the lumped model), or
//! user-given modes (FE, impact test).

use std::f64::consts::PI;

use super::filter::Biquad;
use crate::config::Gearbox;
use crate::error::{Error, Result};
use crate::geometry::GearGeometry;

/// One structural mode as seen from a force input: natural frequency, modal mass, damping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// Ring mode order n (≥ 2), or 0 for a rigid-body (bearing-path) mode.
    pub order: u32,
    /// Natural frequency f_j (Hz).
    pub frequency_hz: f64,
    /// Modal mass m_j (kg).
    pub modal_mass_kg: f64,
    /// Modal damping ratio ζ_j.
    pub damping_ratio: f64,
}

impl Mode {
    /// Continuous accelerance H_j(iω) = (1/m_j)(−ω²)/(ω_j² − ω² + 2iζ_jω_jω) at `f_hz`, as
    /// (re, im) in m/s² per N (Ewins 2000, §2.3).
    pub fn accelerance(&self, f_hz: f64) -> (f64, f64) {
        let (w, wj) = (2.0 * PI * f_hz, 2.0 * PI * self.frequency_hz);
        let (dr, di) = (wj * wj - w * w, 2.0 * self.damping_ratio * wj * w);
        let num = -w * w / self.modal_mass_kg;
        let den = dr * dr + di * di;
        (num * dr / den, -num * di / den)
    }

    /// The discrete section of this mode at sampling rate `fs_hz`.
    pub fn biquad(&self, fs_hz: f64) -> Biquad {
        Biquad::accelerance(
            self.frequency_hz,
            self.damping_ratio,
            self.modal_mass_kg,
            fs_hz,
        )
    }
}

/// Default backup ratio m_B = rim thickness / tooth height (AGMA 2001-D04; ISO 6336-3).
pub const BACKUP_RATIO: f64 = 1.2;

/// Geometry and material of the thin-ring model of the ring gear.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThinRing {
    /// Mean radius of the rim R (m).
    pub mean_radius_m: f64,
    /// Rim thickness t (m).
    pub rim_thickness_m: f64,
    /// Mass per unit length μ (kg/m), teeth included.
    pub mass_per_length: f64,
    /// Bending stiffness E I = E W t³/12 (N·m²).
    pub bending_stiffness: f64,
}

impl ThinRing {
    /// The ring of `gb`: rim from the root circle R_f outward. Thickness t = `rim_thickness`
    /// when given, else R_rim − R_f when the gearbox gives the rim radius, else the backup
    /// ratio rule t = 1.2 h_t, h_t = (h_a* + h_f*) m (AGMA 2001-D04; ISO 6336-3). Mean radius
    /// R = R_f + t/2. Errors name `sensors.structure.rim_thickness_mm` when t is not in
    /// (0, R_f).
    pub fn of(gb: &Gearbox, rim_thickness: Option<f64>) -> Result<Self> {
        let ring = GearGeometry::ring(gb);
        let rf = ring.root_radius;
        let w = gb.face_width;
        let tooth_h = (gb.addendum_coefficient + gb.dedendum_coefficient) * gb.module;
        let t = match (rim_thickness, gb.ring_rim_radius) {
            (Some(t), _) => t,
            (None, Some(r_rim)) => r_rim - rf,
            (None, None) => BACKUP_RATIO * tooth_h,
        };
        if !(t.is_finite() && t > 0.0 && t < rf) {
            return Err(Error::input(
                "sensors.structure.rim_thickness_mm",
                format!(
                    "the ring rim thickness must be in (0, {:.3}) mm (the root radius), got {:.4} mm",
                    rf * 1e3,
                    t * 1e3
                ),
            ));
        }
        let r = rf + 0.5 * t;
        Ok(Self {
            mean_radius_m: r,
            rim_thickness_m: t,
            mass_per_length: gb.ring.mass / (2.0 * PI * r),
            bending_stiffness: gb.youngs_modulus * w * t.powi(3) / 12.0,
        })
    }

    /// Inextensional bending mode of order n ≥ 2: ω_n² = (EI/(μR⁴)) n²(n²−1)²/(n²+1) and
    /// M_n = μRπ(1 + 1/n²) (Hoppe 1871; Soedel §5.4).
    pub fn mode(&self, n: u32, damping_ratio: f64) -> Mode {
        let nf = n as f64;
        let r4 = self.mean_radius_m.powi(4);
        let w2 = self.bending_stiffness / (self.mass_per_length * r4)
            * nf
            * nf
            * (nf * nf - 1.0).powi(2)
            / (nf * nf + 1.0);
        Mode {
            order: n,
            frequency_hz: w2.sqrt() / (2.0 * PI),
            modal_mass_kg: self.mass_per_length * self.mean_radius_m * PI * (1.0 + 1.0 / (nf * nf)),
            damping_ratio,
        }
    }
}

/// Number of warm-up samples that bring a mode's filter to its steady state: eight decay
/// times 1/(ζω) of the slowest mode, at most `n − 1`.
pub fn warmup_len(modes: &[Mode], fs_hz: f64, n: usize) -> usize {
    let tau = modes
        .iter()
        .map(|m| 1.0 / (m.damping_ratio * 2.0 * PI * m.frequency_hz))
        .fold(0.0, f64::max);
    ((8.0 * tau * fs_hz).ceil() as usize).min(n.saturating_sub(1))
}

/// Filter `x` through `bq` into `out`, starting from the state reached by running the section
/// over the time-reversed first `warmup` samples `x[warmup], …, x[1]` (an even extension of the
/// record, as in zero-phase filtering pads): the start-up transient of a lightly damped mode is
/// then that of a small slope discontinuity instead of a step from rest.
pub fn filter_warm(mut bq: Biquad, x: &[f64], warmup: usize, out: &mut [f64]) {
    bq.reset();
    for i in (1..=warmup.min(x.len().saturating_sub(1))).rev() {
        bq.step(x[i]);
    }
    for (o, &v) in out.iter_mut().zip(x) {
        *o = bq.step(v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warm_filter_of_a_steady_sine_has_no_start_transient() {
        let fs = 20_000.0;
        let m = Mode {
            order: 0,
            frequency_hz: 800.0,
            modal_mass_kg: 1.0,
            damping_ratio: 0.02,
        };
        let f = 350.0;
        let n = 8000;
        let x: Vec<f64> = (0..n)
            .map(|i| (2.0 * PI * f * i as f64 / fs).cos())
            .collect();
        let mut cold = vec![0.0; n];
        let mut warm = vec![0.0; n];
        filter_warm(m.biquad(fs), &x, 0, &mut cold);
        filter_warm(m.biquad(fs), &x, warmup_len(&[m], fs, n), &mut warm);
        // reference: the steady state (filter run over a long prefix of the same sine)
        let pre = 4000;
        let xl: Vec<f64> = (0..n + pre)
            .map(|i| (2.0 * PI * f * (i as f64 - pre as f64) / fs).cos())
            .collect();
        let mut refl = vec![0.0; n + pre];
        filter_warm(m.biquad(fs), &xl, 0, &mut refl);
        let err = |y: &[f64]| {
            (0..400)
                .map(|i| (y[i] - refl[pre + i]).abs())
                .fold(0.0, f64::max)
        };
        let amp = refl[pre..].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(err(&cold) > 0.3 * amp, "cold start must show the transient");
        assert!(
            err(&warm) < 0.05 * amp,
            "warm start error {}",
            err(&warm) / amp
        );
    }
}
