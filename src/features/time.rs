//! Time-domain statistics of one channel (Chen & Shao 2013, Eqs. 22–25).
//!
//! Conventions (all stored with the features): every statistic except the mean is taken on the
//! mean-removed record x − x̄; the kurtosis is the non-excess one (a Gaussian gives 3); the peak is
//! max |x − x̄| (a zero-to-peak value, not peak-to-peak), so a sine has crest factor √2.

/// Names of the time statistics, in the order of [`TimeStats::to_array`].
pub const TIME_STAT_NAMES: [&str; 10] = [
    "mean",
    "rms",
    "peak",
    "peak_to_peak",
    "crest_factor",
    "kurtosis",
    "skewness",
    "shape_factor",
    "impulse_factor",
    "clearance_factor",
];

/// Formulas of the time statistics (same order as [`TIME_STAT_NAMES`]); x̃ = x − x̄, E = mean over
/// the n samples.
pub const TIME_STAT_FORMULAS: [&str; 10] = [
    "x̄ = (1/n) Σ x_i (Eq. 22b)",
    "RMS = sqrt(E[x̃²]), x̃ = x − x̄ (Eq. 22a, mean removed)",
    "peak = max |x̃|",
    "PP = max x − min x",
    "CF = peak / RMS (Eq. 24, peak = max |x̃|)",
    "Kur = E[x̃⁴] / E[x̃²]² (Eq. 23, non-excess: Gaussian = 3)",
    "Skew = E[x̃³] / E[x̃²]^1.5",
    "SF = RMS / E[|x̃|]",
    "IF = peak / E[|x̃|]",
    "CLF = peak / E[sqrt|x̃|]²",
];

/// Reference of the time statistics.
pub const TIME_STAT_REFERENCE: &str =
    "Chen & Shao 2013, J. Vib. Acoust. 135:031004, Eqs. 22-24; Lebold et al. 2000 (shape, impulse, clearance factors)";

/// The statistics that get an Eq. 25 relative severity (the mean and the skewness are left out:
/// their healthy value is near zero, so (X − X0)/X0 is ill-conditioned).
pub const SEVERITY_STATS: [usize; 8] = [1, 2, 3, 4, 5, 7, 8, 9];

/// The ten time statistics of one record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeStats {
    /// x̄ (Eq. 22b).
    pub mean: f64,
    /// RMS of x − x̄ (Eq. 22a).
    pub rms: f64,
    /// max |x − x̄|.
    pub peak: f64,
    /// max x − min x.
    pub peak_to_peak: f64,
    /// peak / RMS (Eq. 24).
    pub crest_factor: f64,
    /// E[x̃⁴]/E[x̃²]² (Eq. 23, non-excess).
    pub kurtosis: f64,
    /// E[x̃³]/E[x̃²]^1.5.
    pub skewness: f64,
    /// RMS / E|x̃|.
    pub shape_factor: f64,
    /// peak / E|x̃|.
    pub impulse_factor: f64,
    /// peak / (E sqrt|x̃|)².
    pub clearance_factor: f64,
}

impl TimeStats {
    /// Values in the order of [`TIME_STAT_NAMES`].
    pub fn to_array(&self) -> [f64; 10] {
        [
            self.mean,
            self.rms,
            self.peak,
            self.peak_to_peak,
            self.crest_factor,
            self.kurtosis,
            self.skewness,
            self.shape_factor,
            self.impulse_factor,
            self.clearance_factor,
        ]
    }
}

/// Time statistics of a record (two passes, f64 accumulation; no allocation).
///
/// An empty record gives NaN everywhere; a constant one gives RMS = 0 and NaN ratios.
pub fn time_stats(x: &[f32]) -> TimeStats {
    let n = x.len() as f64;
    if x.is_empty() {
        let nan = f64::NAN;
        return TimeStats {
            mean: nan,
            rms: nan,
            peak: nan,
            peak_to_peak: nan,
            crest_factor: nan,
            kurtosis: nan,
            skewness: nan,
            shape_factor: nan,
            impulse_factor: nan,
            clearance_factor: nan,
        };
    }
    let (mut sum, mut lo, mut hi) = (0.0f64, f64::INFINITY, f64::NEG_INFINITY);
    for &v in x {
        let v = v as f64;
        sum += v;
        lo = lo.min(v);
        hi = hi.max(v);
    }
    let mean = sum / n;
    let (mut m2, mut m3, mut m4, mut mabs, mut msqrt) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &v in x {
        let d = v as f64 - mean;
        let d2 = d * d;
        m2 += d2;
        m3 += d2 * d;
        m4 += d2 * d2;
        let a = d.abs();
        mabs += a;
        msqrt += a.sqrt();
    }
    m2 /= n;
    m3 /= n;
    m4 /= n;
    mabs /= n;
    msqrt /= n;
    let rms = m2.sqrt();
    let peak = (hi - mean).max(mean - lo);
    let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::NAN };
    TimeStats {
        mean,
        rms,
        peak,
        peak_to_peak: hi - lo,
        crest_factor: ratio(peak, rms),
        kurtosis: ratio(m4, m2 * m2),
        skewness: ratio(m3, m2 * rms),
        shape_factor: ratio(rms, mabs),
        impulse_factor: ratio(peak, mabs),
        clearance_factor: ratio(peak, msqrt * msqrt),
    }
}

/// Relative severity of Chen & Shao (2013) Eq. 25, as a fraction: R = (X − X0) / X0, where X0 is
/// the same indicator of the healthy baseline (the paper multiplies by 100 %). NaN when X0 = 0.
pub fn relative_severity(x: f64, x0: f64) -> f64 {
    if x0 != 0.0 && x0.is_finite() {
        (x - x0) / x0
    } else {
        f64::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_wave_statistics() {
        // ±1 square wave: every factor is 1, kurtosis 1.
        let x: Vec<f32> = (0..1000).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
        let s = time_stats(&x);
        assert!(s.mean.abs() < 1e-12);
        for v in [s.rms, s.peak, s.crest_factor, s.kurtosis, s.shape_factor, s.impulse_factor] {
            assert!((v - 1.0).abs() < 1e-12, "{v}");
        }
        assert!((s.peak_to_peak - 2.0).abs() < 1e-12);
        assert!((s.clearance_factor - 1.0).abs() < 1e-12);
        assert!(s.skewness.abs() < 1e-12);
    }

    #[test]
    fn severity() {
        assert!((relative_severity(1.5, 1.0) - 0.5).abs() < 1e-15);
        assert!(relative_severity(1.0, 0.0).is_nan());
    }
}
