//! Sine and cosine for the time loops: inline, branch-free and the same code on every CPU build.
//!
//! The simulation evaluates a sine or cosine at every integration step (the transmission-error
//! phase, a torque or speed fluctuation) and the sensor model one per planet and output sample
//! (the planets' angles). libm's `sin` cost ≈ 94 instructions a call there and its `sincos`
//! ≈ 140 (callgrind, benchmark-v1). Measured against libm on benchmark-v1 (callgrind, 4 runs,
//! one thread) this series gains little where only a sine is needed and most where libm's
//! `sincos` was called: ≈ −0.6 % of the run's instructions in all (derived: −1.6 % together
//! with the Neumann change of the same commit, whose own share on the dataset path is −1.3 %).
//! Its one firm advantage is that it is the same code everywhere, where libm's last bit
//! depends on the C library.
//!
//! Since gearsynth 0.15 [`sin_cos_cycles`] reads a 256-entry table of the series' own values
//! and corrects by the angle-addition formulas with short series of the remainder (≤ π/256 rad),
//! about half the operations of the series alone: −0.8 % of the dataset path's instructions at
//! constant speed (`sim_profile 2 … band constant` minus `1 …`, 6.417e8 → 6.368e8), where the
//! transmission error's phase is the one sine a step; more where a torque or speed fluctuation
//! adds its own (every run of benchmark-v1).
//!
//! Accuracy: ≈ 1e-15 absolute against libm for arguments in cycles (test below, also at
//! ±1234 cycles). [`sin_cos`] takes radians through one multiplication by 1/2π, which adds a
//! phase error of at most |x| · 2.2e-16 rad (the rounding of 1/2π and of the product; 2.2e-12 rad at
//! 10⁴ rad, 40 s of the sun at 2400 rpm), far below the float32 precision of every stored series.

/// 2π.
const TWO_PI: f64 = 2.0 * std::f64::consts::PI;
/// 1/(2π).
const INV_TWO_PI: f64 = 0.5 * std::f64::consts::FRAC_1_PI;

/// (sin 2πx, cos 2πx) for any real x (cycles), to ≈ 1e-15 absolute.
///
/// Reduction to the nearest 1/256 cycle, x = k/256 + d with |d| ≤ 1/512 (exact for
/// |x| < 2⁴⁴: k/256 and x are multiples of the ulp of x), then the angle-addition formulas
/// from a table of (sin, cos)(2πk/256) (the series alone, evaluated at compile time) with
/// short series of β = 2πd, |β| ≤ π/256: sin β to β⁷ and cos β to β⁶ (truncation below
/// 2e-20). About half the operations of the series alone (gearsynth 0.15; a 4 KiB table).
#[inline(always)]
pub fn sin_cos_cycles(x: f64) -> (f64, f64) {
    let k = round_near(x * TABLE_LEN as f64);
    let d = x - k * (1.0 / TABLE_LEN as f64);
    // (k as i64: saturating, and any index is in range after the mask.)
    let [s0, c0] = TABLE[(k as i64 & (TABLE_LEN as i64 - 1)) as usize];
    let b = TWO_PI * d;
    let b2 = b * b;
    let sb = b * (1.0 - b2 * (1.0 / 6.0) * (1.0 - b2 * (1.0 / 20.0) * (1.0 - b2 * (1.0 / 42.0))));
    let cb = 1.0 - b2 * (1.0 / 2.0) * (1.0 - b2 * (1.0 / 12.0) * (1.0 - b2 * (1.0 / 30.0)));
    (s0 * cb + c0 * sb, c0 * cb - s0 * sb)
}

/// Entries of the table of [`sin_cos_cycles`]: (sin, cos) of 2πk/256.
const TABLE_LEN: usize = 256;
static TABLE: [[f64; 2]; TABLE_LEN] = table();

const fn table() -> [[f64; 2]; TABLE_LEN] {
    let mut t = [[0.0; 2]; TABLE_LEN];
    let mut k = 0;
    while k < TABLE_LEN {
        let (s, c) = series_cycles(k as f64 / TABLE_LEN as f64);
        t[k] = [s, c];
        k += 1;
    }
    t
}

/// (sin 2πx, cos 2πx) for any real x (cycles), to ≈ 1e-15 absolute, by series alone (the
/// table of [`sin_cos_cycles`] is built from it, and its test holds the two together).
///
/// Reduction: r = x − round(x) ∈ [−½, ½], then quarter turns n = round(4r) and
/// θ = 2π(r − n/4) ∈ [−π/4, π/4]; sin θ and cos θ from their Taylor series to θ¹⁵ and θ¹⁴
/// (truncation < (π/4)¹⁶/16! ≈ 4e-16); the quarter turns rotate (sin, cos) exactly.
const fn series_cycles(x: f64) -> (f64, f64) {
    let r = x - round_near(x);
    let nq = round_near(4.0 * r);
    let th = TWO_PI * (r - 0.25 * nq);
    let t2 = th * th;
    // Horner in θ²: sin θ = θ (1 − θ²/3! (1 − θ²/(4·5) (1 − …))), cos likewise.
    let s = th
        * (1.0
            - t2 * (1.0 / 6.0)
                * (1.0
                    - t2 * (1.0 / 20.0)
                        * (1.0
                            - t2 * (1.0 / 42.0)
                                * (1.0
                                    - t2 * (1.0 / 72.0)
                                        * (1.0
                                            - t2 * (1.0 / 110.0)
                                                * (1.0
                                                    - t2 * (1.0 / 156.0)
                                                        * (1.0 - t2 * (1.0 / 210.0))))))));
    let c = 1.0
        - t2 * (1.0 / 2.0)
            * (1.0
                - t2 * (1.0 / 12.0)
                    * (1.0
                        - t2 * (1.0 / 30.0)
                            * (1.0
                                - t2 * (1.0 / 56.0)
                                    * (1.0
                                        - t2 * (1.0 / 90.0)
                                            * (1.0
                                                - t2 * (1.0 / 132.0)
                                                    * (1.0 - t2 * (1.0 / 182.0)))))));
    // nq ∈ {−2, −1, 0, 1, 2}: rotate by nq quarter turns.
    match (nq as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// x rounded to the nearest integer (ties to even) by adding and subtracting 1.5 · 2⁵²,
/// which the floating-point addition rounds exactly there: two additions, where `f64::round`
/// is a library call on CPUs without SSE4.1 (the portable x86-64 build). |x| ≥ 2⁵¹ is an
/// integer already and returned as is.
#[inline(always)]
const fn round_near(x: f64) -> f64 {
    const SHIFT: f64 = 6_755_399_441_055_744.0; // 1.5 · 2⁵²
    if x.abs() < 2_251_799_813_685_248.0 {
        (x + SHIFT) - SHIFT
    } else {
        x
    }
}

/// sin 2πx for any real x (cycles): [`sin_cos_cycles`]'s sine.
#[inline(always)]
pub fn sin_cycles(x: f64) -> f64 {
    sin_cos_cycles(x).0
}

/// (sin x, cos x) for x in radians: [`sin_cos_cycles`] of x/2π (module doc for the accuracy).
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    sin_cos_cycles(x * INV_TWO_PI)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_to_nearest() {
        for (x, want) in [
            (0.0, 0.0),
            (0.49, 0.0),
            (0.51, 1.0),
            (-0.51, -1.0),
            (2.5, 2.0),
            (3.5, 4.0),
            (-1234.4, -1234.0),
            (1e15 + 0.75, 1e15 + 1.0),
            (1e17, 1e17),
            (-3e300, -3e300),
        ] {
            assert_eq!(round_near(x), want, "{x}");
        }
    }

    /// The table path against the series alone over many turns, and the table entries
    /// themselves (the series at k/256, as built).
    #[test]
    fn table_path_matches_the_series() {
        let mut worst = 0.0f64;
        for i in 0..400_001 {
            let x = -1234.5 + i as f64 * 0.006_172_839_45;
            let (s, c) = sin_cos_cycles(x);
            let (s0, c0) = series_cycles(x);
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        }
        assert!(worst < 2e-15, "worst difference {worst:e}");
        for (k, e) in TABLE.iter().enumerate() {
            let (s, c) = series_cycles(k as f64 / TABLE_LEN as f64);
            assert_eq!(*e, [s, c]);
            assert_eq!(sin_cos_cycles(k as f64 / TABLE_LEN as f64), (s, c));
        }
    }

    #[test]
    fn cycles_match_libm() {
        let mut worst = 0.0f64;
        for i in 0..200_001 {
            let x = -1234.5 + i as f64 * 0.012_345_678_9;
            let (s, c) = sin_cos_cycles(x);
            let (s0, c0) = (TWO_PI * (x - x.floor())).sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
            assert_eq!(sin_cycles(x), s);
        }
        assert!(worst < 5e-15, "worst error {worst:e}");
    }

    /// Radians: within 1e-15 + |x| · 2.2e-16 of libm (the 1/2π product's rounding), over the
    /// angles a run reaches (10⁴ rad: 2400 rpm for 40 s), exact quarter turns included.
    #[test]
    fn radians_match_libm() {
        let mut worst = 0.0f64;
        for i in 0..200_001 {
            let x = -1.0e4 + i as f64 * 0.100_000_123_4;
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            let tol = 1e-15 + x.abs() * 2.2e-16;
            worst = worst.max(((s - s0).abs()).max((c - c0).abs()) / tol);
        }
        for k in -8..=8 {
            let x = k as f64 * std::f64::consts::FRAC_PI_2;
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert!((s - s0).abs() < 1e-15 && (c - c0).abs() < 1e-15, "k = {k}");
        }
        assert!(worst <= 1.0, "worst error {worst} of its tolerance");
    }
}
