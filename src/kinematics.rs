//! Rigid-body kinematics of a planetary stage with the ring fixed, sun input and carrier output.
//!
//! Reference: Chen & Shao (2013) Eqs. 5–7; docs/kinematics.md. All frequencies in Hz.

/// Characteristic frequencies of a planetary stage at one sun speed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Kinematics {
    /// Sun rotation frequency f_s (Hz, fixed frame).
    pub f_s: f64,
    /// Carrier rotation frequency f_c = f_s Z_s / (Z_s + Z_r) (Hz).
    pub f_c: f64,
    /// Mesh frequency f_m = Z_r f_c = Z_s (f_s − f_c) (Hz, Eq. 5).
    pub f_m: f64,
    /// Sun rotation relative to the carrier, f_e = f_s − f_c (Hz).
    pub f_e: f64,
    /// Sun local-fault frequency f_ds = N (f_s − f_c) (Hz, Eq. 6).
    pub f_ds: f64,
    /// Planet local-fault frequency f_dp = f_m / Z_p (Hz, Eq. 7; planet spin relative to carrier).
    pub f_dp: f64,
    /// Ring local-fault frequency N f_c (Hz).
    pub f_dr: f64,
    /// Planet spin relative to the carrier, f_p − f_c = f_m / Z_p (Hz); the planet turns opposite
    /// to the carrier in the carrier frame.
    pub f_p_rel: f64,
}

impl Kinematics {
    /// Frequencies for tooth counts (Z_s, Z_r, Z_p), N planets and sun speed `f_s` in Hz.
    ///
    /// f_c = f_s Z_s/(Z_s+Z_r); f_m = Z_r f_c; f_e = f_s − f_c; f_ds = N f_e; f_dp = f_m/Z_p.
    pub fn new(z_s: u32, z_r: u32, z_p: u32, planets: usize, f_s: f64) -> Self {
        let (zs, zr, zp) = (z_s as f64, z_r as f64, z_p as f64);
        let f_c = f_s * zs / (zs + zr);
        let f_m = zr * f_c;
        let f_e = f_s - f_c;
        Self {
            f_s,
            f_c,
            f_m,
            f_e,
            f_ds: planets as f64 * f_e,
            f_dp: f_m / zp,
            f_dr: planets as f64 * f_c,
            f_p_rel: f_m / zp,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Chen & Shao (2013) Sec. 4.1: 1000 rpm on the sun, Z = 30/70/20, N = 4 gives
    /// f_m = 350 Hz, f_e = 11.67 Hz, f_ds = 46.67 Hz (0.0214 s), f_dp = 17.5 Hz (0.0571 s).
    #[test]
    fn paper_frequencies() {
        let k = Kinematics::new(30, 70, 20, 4, 1000.0 / 60.0);
        assert!((k.f_m - 350.0).abs() < 1e-9);
        assert!((k.f_e - 11.6667).abs() < 1e-3);
        assert!((1.0 / k.f_ds - 0.0214).abs() < 5e-5);
        assert!((1.0 / k.f_dp - 0.0571).abs() < 5e-5);
        assert!((k.f_m - 30.0 * k.f_e).abs() < 1e-9);
    }
}
