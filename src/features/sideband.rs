//! Mesh-harmonic and sideband measures on an amplitude spectrum.
//!
//! All amplitudes are picked with [`AmplitudeSpectrum::amplitude_at`] (Hann, amplitude-correct,
//! see the spectrum module). Sideband families (docs/kinematics.md, docs/features.md): sun-fault modulation at
//! f_e = f_s − f_c (Chen & Shao 2013 Sec. 4.2: sun-crack sidebands are spaced by f_e, not f_ds),
//! planet-fault modulation at f_dp = f_m/Z_p (Eq. 7) and planet-pass/carrier modulation at f_c.

use super::spectrum::AmplitudeSpectrum;

/// Amplitude of mesh harmonic k, A(k f_m).
pub fn mesh_harmonic(spec: &AmplitudeSpectrum, f_m: f64, k: usize) -> f64 {
    spec.amplitude_at(k as f64 * f_m)
}

/// Amplitudes (lower, upper) of the n-th sideband pair of harmonic k:
/// A(k f_m − n f), A(k f_m + n f).
pub fn sideband_pair(spec: &AmplitudeSpectrum, f_m: f64, k: usize, f: f64, n: usize) -> (f64, f64) {
    let c = k as f64 * f_m;
    let o = n as f64 * f;
    (spec.amplitude_at(c - o), spec.amplitude_at(c + o))
}

/// Sideband level factor (Lebold et al. 2000): SLF = (A(f_m − f) + A(f_m + f)) / σ_x, σ_x the
/// standard deviation (mean-removed RMS) of the time record.
pub fn sideband_level_factor(spec: &AmplitudeSpectrum, f_m: f64, f: f64, sigma_x: f64) -> f64 {
    let (lo, hi) = sideband_pair(spec, f_m, 1, f, 1);
    if sigma_x > 0.0 {
        (lo + hi) / sigma_x
    } else {
        f64::NAN
    }
}

/// Sideband index (Lebold et al. 2000): SI = (A(f_m − f) + A(f_m + f)) / 2.
pub fn sideband_index(spec: &AmplitudeSpectrum, f_m: f64, f: f64) -> f64 {
    let (lo, hi) = sideband_pair(spec, f_m, 1, f, 1);
    0.5 * (lo + hi)
}

/// Sideband energy ratio: SER = Σ_{k=1..K} Σ_{n=1..n_max} [A²(k f_m − n f) + A²(k f_m + n f)]
/// / Σ_{k=1..K} A²(k f_m) (Hanson et al. 2007 use n_max = 6 around the mesh harmonics).
/// Harmonics whose upper sideband lies above Nyquist are skipped; NaN if none remains or the
/// mesh-harmonic energy is zero.
pub fn sideband_energy_ratio(
    spec: &AmplitudeSpectrum,
    f_m: f64,
    harmonics: usize,
    f: f64,
    n_max: usize,
) -> f64 {
    let nyq = spec.df * (spec.amp.len().saturating_sub(1)) as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for k in 1..=harmonics {
        if k as f64 * f_m + n_max as f64 * f > nyq {
            break;
        }
        den += mesh_harmonic(spec, f_m, k).powi(2);
        for n in 1..=n_max {
            let (lo, hi) = sideband_pair(spec, f_m, k, f, n);
            num += lo * lo + hi * hi;
        }
    }
    if den > 0.0 {
        num / den
    } else {
        f64::NAN
    }
}

/// Nearest carrier orders that survive the planet-pass cancellation around mesh harmonic k
/// (docs/sensor-path.md, McFadden & Smith 1985): with N equally spaced planets the healthy fixed-sensor
/// signal only holds carrier orders o ≡ 0 (mod N). Returns (largest such o ≤ k Z_r, smallest
/// such o ≥ k Z_r); both equal k Z_r when k Z_r ≡ 0 (mod N). For Z_r = 70, N = 4: (68, 72).
pub fn surviving_orders_around(k: usize, z_r: u32, planets: usize) -> (usize, usize) {
    let c = k * z_r as usize;
    let n = planets.max(1);
    let lo = c - c % n;
    let hi = if c % n == 0 { c } else { lo + n };
    (lo, hi)
}

/// Amplitude at carrier order `order` (frequency order × f_c).
pub fn carrier_order_amplitude(spec: &AmplitudeSpectrum, order: f64, f_c: f64) -> f64 {
    spec.amplitude_at(order * f_c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn surviving_orders_paper_set() {
        assert_eq!(surviving_orders_around(1, 70, 4), (68, 72));
        assert_eq!(surviving_orders_around(2, 70, 4), (140, 140));
        assert_eq!(surviving_orders_around(1, 72, 3), (72, 72));
        assert_eq!(surviving_orders_around(1, 70, 1), (70, 70));
    }
}
