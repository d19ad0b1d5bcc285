//! Time-synchronous averaging (TSA) on known angles.
//!
//! The pipeline passes the rigid-body sun and carrier angles θ_s(t), θ_c(t) of the speed profile
//! at every sample (`crate::simulate::nominal_angles`: what a tachometer resolves, not the
//! vibrating shaft angle), so no order tracking is needed: each channel is resampled onto a uniform grid of the
//! relevant angle φ and averaged over whole revolutions (Braun 1975; McFadden 1987):
//!
//! x̄(φ_j) = (1/R) Σ_{r=0}^{R−1} x(t(φ_0 + 2π r + 2π j/P)),  j = 0..P−1.
//!
//! Angles ([`Domain`]): sun relative to the carrier φ = θ_s − θ_c (sun faults; mesh order Z_s),
//! planet spin relative to the carrier φ = (Z_s/Z_p)(θ_s − θ_c) (planet faults; mesh order Z_p,
//! the sense of rotation is dropped), and the carrier φ = θ_c (planet-pass; mesh order Z_r).
//!
//! Grid: P points per revolution, by default the smallest 2^a·3^b ≥ max(64, samples per
//! revolution), so the angle grid is at least as fine as the time grid (no aliasing of the
//! band-limited record into the orders); R = ⌊(φ(t_{n−2}) − φ(t_1)) / 2π⌋ whole revolutions,
//! starting at φ_0 = φ(t_1). The time t(φ) is found by inverting the Catmull-Rom (Keys a = −½)
//! cubic through the angle samples with up to two Newton steps, and the channel is read at t(φ) with
//! the same cubic. The resampling positions and weights are built once per domain and record and
//! reused for every channel.

use std::f64::consts::PI;

use crate::trig;

/// The angle a TSA is synchronous with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Domain {
    /// θ_s − θ_c: sun relative to the carrier (sun faults, mesh order Z_s).
    SunRelative,
    /// (Z_s/Z_p)(θ_s − θ_c): planet spin relative to the carrier (planet faults, mesh order Z_p).
    PlanetSpin,
    /// θ_c: the carrier (planet-pass modulation, mesh order Z_r).
    Carrier,
}

impl Domain {
    /// All domains, in feature order.
    pub const ALL: [Domain; 3] = [Domain::SunRelative, Domain::PlanetSpin, Domain::Carrier];

    /// Short name used in feature names.
    pub fn name(self) -> &'static str {
        match self {
            Domain::SunRelative => "sun",
            Domain::PlanetSpin => "planet",
            Domain::Carrier => "carrier",
        }
    }

    /// Mesh order (teeth per revolution of this angle).
    pub fn mesh_order(self, z_s: u32, z_r: u32, z_p: u32) -> usize {
        match self {
            Domain::SunRelative => z_s as usize,
            Domain::PlanetSpin => z_p as usize,
            Domain::Carrier => z_r as usize,
        }
    }
}

/// Smallest 2^a·3^b ≥ max(64, n).
pub fn smooth_size_at_least(n: f64) -> usize {
    let target = n.max(64.0).ceil() as usize;
    let mut best = usize::MAX;
    let mut p3 = 1usize;
    while p3 < 2 * target {
        let mut v = p3;
        while v < target {
            v *= 2;
        }
        best = best.min(v);
        p3 *= 3;
    }
    best
}

/// Resampling plan of one record onto a uniform angle grid (positions and cubic weights).
#[derive(Debug, Clone, Default)]
pub struct AngleResampler {
    points_per_rev: usize,
    revolutions: usize,
    idx: Vec<u32>,
    /// Keys weights per grid point, stored as f32 (the channels are f32; the weights' rounding
    /// error, ~6e-8 relative, is below the data's own) to halve the plan's memory traffic.
    w: Vec<[f32; 4]>,
    /// The (sign-normalised) angle record, reused between builds.
    phi: Vec<f64>,
    /// +1 when the angle record increases, −1 when it decreases (the grid runs along −φ).
    sense: f64,
}

#[inline]
fn keys(t: f64) -> [f64; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ]
}

impl AngleResampler {
    /// An empty plan (no allocation until [`build`](Self::build)).
    pub fn new() -> Self {
        Self::default()
    }

    /// Points per revolution P of the current plan.
    pub fn points_per_rev(&self) -> usize {
        self.points_per_rev
    }

    /// +1 when the plan's angle record increases, −1 when it decreases.
    pub fn sense(&self) -> f64 {
        if self.sense == 0.0 {
            1.0
        } else {
            self.sense
        }
    }

    /// Whole revolutions R of the current plan (0 when the record is shorter than one).
    pub fn revolutions(&self) -> usize {
        self.revolutions
    }

    /// Build the plan for `n` samples of the angle `angle(i)` (rad; monotonic, either sense).
    /// `points_per_rev = None` picks the default grid (module doc). Reuses its buffers.
    ///
    /// On each sample interval [i, i+1] the Catmull-Rom cubic through φ_{i−1..i+2} is written
    /// as φ(t) = c0 + c1 t + c2 t² + c3 t³ (t ∈ [0, 1]), with c0 = φ_i, c1 = (φ_{i+1} − φ_{i−1})/2,
    /// c2 = φ_{i−1} − 5φ_i/2 + 2φ_{i+1} − φ_{i+2}/2, c3 = (−φ_{i−1} + 3φ_i − 3φ_{i+1} + φ_{i+2})/2
    /// (the same cubic as the Keys weights), so the (at most two) Newton steps per grid point
    /// cost a few flops; the coefficients change only when the grid point moves to the next interval.
    pub fn build(&mut self, n: usize, angle: impl Fn(usize) -> f64, points_per_rev: Option<usize>) {
        self.idx.clear();
        self.w.clear();
        self.revolutions = 0;
        self.points_per_rev = points_per_rev.unwrap_or(64);
        if n < 5 {
            return;
        }
        let s = if angle(n - 1) >= angle(0) { 1.0 } else { -1.0 };
        self.sense = s;
        self.phi.clear();
        self.phi.extend((0..n).map(|i| s * angle(i)));
        let a = &self.phi[..];
        let phi0 = a[1];
        let span = a[n - 2] - phi0;
        if !(span.is_finite() && span > 0.0) {
            return;
        }
        let revs = (span / (2.0 * PI) + 1e-9).floor() as usize;
        let ppr = points_per_rev
            .unwrap_or_else(|| smooth_size_at_least((n - 3) as f64 * 2.0 * PI / span));
        self.points_per_rev = ppr;
        self.revolutions = revs;
        if revs == 0 {
            return;
        }
        let total = revs * ppr;
        self.idx.reserve(total);
        self.w.reserve(total);
        let dphi = 2.0 * PI / ppr as f64;
        let coeffs = |i: usize| {
            let (p0, p1, p2, p3) = (a[i - 1], a[i], a[i + 1], a[i + 2]);
            [
                p1,
                0.5 * (p2 - p0),
                p0 - 2.5 * p1 + 2.0 * p2 - 0.5 * p3,
                0.5 * (-p0 + 3.0 * p1 - 3.0 * p2 + p3),
            ]
        };
        let mut i = 1usize;
        let mut c = coeffs(i);
        let mut next = a[i + 1];
        for j in 0..total {
            let phi = phi0 + dphi * j as f64;
            if next <= phi && i < n - 3 {
                while i < n - 3 && a[i + 1] <= phi {
                    i += 1;
                }
                c = coeffs(i);
                next = a[i + 1];
            }
            let step = next - c[0];
            let mut t = if step > 0.0 {
                ((phi - c[0]) / step).clamp(0.0, 1.0)
            } else {
                0.0
            };
            // At most two Newton steps, each only while the angle residual exceeds 1e-10 of
            // the interval (at constant speed the linear guess is already the root).
            let tol = 1e-10 * step.abs();
            for _ in 0..2 {
                let f = ((c[3] * t + c[2]) * t + c[1]) * t + c[0] - phi;
                if f.abs() <= tol {
                    break;
                }
                let df = (3.0 * c[3] * t + 2.0 * c[2]) * t + c[1];
                if df > 0.0 {
                    t = (t - f / df).clamp(0.0, 1.0);
                }
            }
            self.idx.push((i - 1) as u32);
            let k = keys(t);
            self.w
                .push([k[0] as f32, k[1] as f32, k[2] as f32, k[3] as f32]);
        }
    }

    /// Average `x` (same length as the angle record) into `out` (length P). Returns false and
    /// fills NaN when the plan holds no whole revolution.
    pub fn average(&self, x: &[f32], out: &mut [f64]) -> bool {
        let p = self.points_per_rev;
        assert_eq!(out.len(), p, "TSA output length must be P");
        if self.revolutions == 0 {
            out.iter_mut().for_each(|v| *v = f64::NAN);
            return false;
        }
        out.iter_mut().for_each(|v| *v = 0.0);
        for r in 0..self.revolutions {
            let idx = &self.idx[r * p..(r + 1) * p];
            let w = &self.w[r * p..(r + 1) * p];
            for ((o, &i0), w) in out.iter_mut().zip(idx).zip(w) {
                let s = &x[i0 as usize..i0 as usize + 4];
                *o += (w[0] * s[0] + w[1] * s[1] + w[2] * s[2] + w[3] * s[3]) as f64;
            }
        }
        let inv = 1.0 / self.revolutions as f64;
        out.iter_mut().for_each(|v| *v *= inv);
        true
    }
    /// Average every channel of `xs` (each the length of the angle record) in one pass over the
    /// plan, into `out` (resized to `xs.len() × P`, channel c at `out[c P .. (c + 1) P]`): the
    /// same values as [`average`](Self::average) per channel, with the plan read once instead
    /// of once per channel. The sums run point-major in `scratch` (contiguous writes) and are
    /// transposed at the end. Returns false and fills NaN when the plan holds no whole
    /// revolution.
    pub fn average_all<T: AsRef<[f32]>>(
        &self,
        xs: &[T],
        out: &mut Vec<f64>,
        scratch: &mut Vec<f64>,
    ) -> bool {
        let p = self.points_per_rev;
        let nch = xs.len();
        out.clear();
        if self.revolutions == 0 || nch == 0 {
            out.resize(nch * p, f64::NAN);
            return false;
        }
        scratch.clear();
        scratch.resize(nch * p, 0.0);
        for r in 0..self.revolutions {
            let idx = &self.idx[r * p..(r + 1) * p];
            let w = &self.w[r * p..(r + 1) * p];
            for ((row, &i0), w) in scratch.chunks_exact_mut(nch).zip(idx).zip(w) {
                let i0 = i0 as usize;
                for (o, x) in row.iter_mut().zip(xs) {
                    let s = &x.as_ref()[i0..i0 + 4];
                    *o += (w[0] * s[0] + w[1] * s[1] + w[2] * s[2] + w[3] * s[3]) as f64;
                }
            }
        }
        let inv = 1.0 / self.revolutions as f64;
        out.resize(nch * p, 0.0);
        for (j, row) in scratch.chunks_exact(nch).enumerate() {
            for (c, &v) in row.iter().enumerate() {
                out[c * p + j] = v * inv;
            }
        }
        true
    }
}

/// McFadden's windowed sun average from one fixed transducer (McFadden, J. Sound Vib. 144
/// (1991) 163–172; window choice McFadden, Mech. Syst. Signal Process. 8 (1994) 179–191;
/// review Samuel & Pines, J. Sound Vib. 282 (2005) 475–508).
///
/// A sensor at θ_k hears mostly the planet passing it. Planet n (at ψ_n = 2πn/N on the
/// carrier) is weighted by a Hann window of its distance from the sensor,
/// w_n(t) = ½ (1 + cos(N Δ_n / 2)) for |Δ_n| < 2π/N, Δ_n = wrap(θ_c + ψ_n − θ_k), which for
/// equally spaced planets sums to one over n; the sample is credited to the sun tooth in mesh
/// with that planet, at the sun coordinate β = (θ_s − θ_c) − ψ_n. So
///
/// ```text
/// x̄(β_j) = Σ_n TSA[w_n x](β_j + ψ_n) / Σ_n TSA[w_n](β_j + ψ_n)
/// ```
///
/// with TSA the plain sun-domain average of `resampler` (built on θ_s − θ_c) and the shift by
/// ψ_n done in the order domain (exact for the band-limited average). A sun-tooth pattern then
/// appears once, at its tooth, instead of N times at 1/N of its amplitude as in the plain sun
/// TSA. Returns the coverage min_j D(β_j) / mean_j D(β_j) (D the denominator; low where few
/// passes saw a tooth), or `None` when the plan holds no whole revolution; `out` gets P values.
pub fn windowed_sun_average(
    resampler: &AngleResampler,
    win: &PlanetWindows,
    planner: &mut realfft::RealFftPlanner<f64>,
    out: &mut Vec<f64>,
) -> Option<f64> {
    windowed_average(resampler, win, None, planner, out)
}

/// McFadden's windowed average of one planet (McFadden 1991): the record weighted by that
/// planet's window w_n (as in [`windowed_sun_average`]) and averaged over the planet's spin
/// with `resampler` (built on (Z_s/Z_p)(θ_s − θ_c)):
/// `x̄_n(γ) = TSA[w_n x](γ) / TSA[w_n](γ)`. A planet-tooth fault of planet n shows in its own
/// average and is diluted in the others'. Same coverage and return value.
pub fn windowed_planet_average(
    resampler: &AngleResampler,
    win: &PlanetWindows,
    planet: usize,
    planner: &mut realfft::RealFftPlanner<f64>,
    out: &mut Vec<f64>,
) -> Option<f64> {
    if planet >= win.w.len() {
        out.clear();
        return None;
    }
    windowed_average(resampler, win, Some(planet), planner, out)
}

/// The planet windows w_n(t) of one sensor and the weighted record w_n x, made once per channel
/// and shared by the sun and planet averages.
#[derive(Debug, Clone, Default)]
pub struct PlanetWindows {
    w: Vec<Vec<f32>>,
    wx: Vec<Vec<f32>>,
}

impl PlanetWindows {
    /// Windows of `planets` equally spaced planets for a sensor at `sensor_angle` (rad, fixed
    /// frame) over the record `x` with carrier angle `carrier_angle` (same length).
    pub fn new(x: &[f32], carrier_angle: &[f64], sensor_angle: f64, planets: usize) -> Self {
        if planets == 0 || x.len() != carrier_angle.len() {
            return Self::default();
        }
        let n = planets as f64;
        let half = 2.0 * PI / n;
        // cos(N Δ_n / 2) = (−1)^n cos(N (θ_c − θ_k) / 2) for even N (ψ_n = 2πn/N, and the 2π
        // wraps of Δ_n change N Δ_n / 2 by multiples of 2π): one cosine per sample.
        let even = planets % 2 == 0;
        // Per sample, what every planet's window shares: wrap(θ_c − θ_k) and (for even N)
        // the one cosine; then one pass per planet (−23 % of this function's instructions
        // against a pass over the samples with an inner loop over the planets, −0.5 % of
        // benchmark-v1's; the same bits).
        let (d0, base_cos): (Vec<f64>, Vec<f64>) = carrier_angle
            .iter()
            .map(|&c| {
                // wrap(θ_c − θ_k) ∈ [−π, π); Δ_n = that + ψ_n, wrapped by subtraction.
                let d0 = rem_euclid_tau(c - sensor_angle + PI) - PI;
                let base_cos = if even {
                    trig::sin_cos(0.5 * n * (c - sensor_angle)).1
                } else {
                    0.0
                };
                (d0, base_cos)
            })
            .unzip();
        let mut w = Vec::with_capacity(planets);
        let mut wx = Vec::with_capacity(planets);
        for k in 0..planets {
            let psi = 2.0 * PI * k as f64 / n;
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            let (wk, wxk): (Vec<f32>, Vec<f32>) = d0
                .iter()
                .zip(&base_cos)
                .zip(x)
                .map(|((&d0, &base_cos), &xi)| {
                    let mut d = d0 + psi;
                    while d >= PI {
                        d -= 2.0 * PI;
                    }
                    let v = if d.abs() >= half {
                        0.0
                    } else if even {
                        0.5 * (1.0 + sign * base_cos)
                    } else {
                        0.5 * (1.0 + trig::sin_cos(0.5 * n * d).1)
                    };
                    (v as f32, (v * xi as f64) as f32)
                })
                .unzip();
            w.push(wk);
            wx.push(wxk);
        }
        Self { w, wx }
    }
}

/// `a.rem_euclid(2π)`, bit for bit, without the bit-by-bit `fmod` of the Rust runtime (the
/// planet windows take one a sample and channel: −19 % of `PlanetWindows::new`, −0.3 % of
/// benchmark-v1's instructions).
///
/// For |a| < 2²⁶ · 2π: the quotient q = trunc(a / 2π) (corrected by one where the division
/// rounded across an integer), then r = (a − q τ_hi) − q τ_lo with 2π = τ_hi + τ_lo split into
/// 26 and 27 significant bits, so that both products are exact, a − q τ_hi is exact (Sterbenz)
/// and the last subtraction rounds the exactly representable remainder to itself: the value
/// of `%`, then `rem_euclid`'s own correction r + 2π for r < 0. Anything else takes `%`.
fn rem_euclid_tau(a: f64) -> f64 {
    const TAU: f64 = 2.0 * PI;
    // Veltkamp's split of 2π: TAU_HI carries its leading 26 bits, TAU_LO = 2π − TAU_HI exactly.
    const TAU_HI: f64 = {
        let c = 134_217_729.0 * TAU;
        c - (c - TAU)
    };
    const TAU_LO: f64 = TAU - TAU_HI;
    let x = a.abs();
    // (Also NaN and ±∞.)
    if x.is_nan() || x >= 67_108_864.0 * TAU {
        return a.rem_euclid(TAU);
    }
    let rem = |q: f64| (x - q * TAU_HI) - q * TAU_LO;
    let mut q = (x / TAU).trunc();
    let mut r = rem(q);
    if r < 0.0 {
        q -= 1.0;
        r = rem(q);
    } else if r >= TAU {
        q += 1.0;
        r = rem(q);
    }
    // fmod keeps the sign of a (−0.0 for a negative multiple of 2π).
    let r = if a.is_sign_negative() { -r } else { r };
    if r < 0.0 {
        r + TAU
    } else {
        r
    }
}

/// The windowed averages: all planets shifted onto the sun coordinate (`only = None`), or one
/// planet unshifted.
fn windowed_average(
    resampler: &AngleResampler,
    win: &PlanetWindows,
    only: Option<usize>,
    planner: &mut realfft::RealFftPlanner<f64>,
    out: &mut Vec<f64>,
) -> Option<f64> {
    let p = resampler.points_per_rev();
    out.clear();
    out.resize(p, f64::NAN);
    let planets = win.w.len();
    if resampler.revolutions() == 0 || planets == 0 {
        return None;
    }
    let n = planets as f64;
    let fwd = planner.plan_fft_forward(p);
    let inv = planner.plan_fft_inverse(p);
    let mut spec = fwd.make_output_vec();
    let (mut num, mut den) = (vec![0.0; p], vec![0.0; p]);
    let (mut a, mut b) = (vec![0.0; p], vec![0.0; p]);
    let (mut ab, mut scratch) = (Vec::with_capacity(2 * p), Vec::with_capacity(2 * p));
    // The sense of θ_s − θ_c on the plan's grid (the resampler averages in increasing angle).
    let sense = resampler.sense();
    for k in 0..planets {
        if only.is_some_and(|o| o != k) {
            continue;
        }
        let psi = 2.0 * PI * k as f64 / n;
        // Both averages in one pass over the plan (the same values as two `average` calls).
        resampler.average_all(&[&win.wx[k][..], &win.w[k][..]], &mut ab, &mut scratch);
        a.copy_from_slice(&ab[..p]);
        b.copy_from_slice(&ab[p..]);
        // g[j] = f[j + s], s = ψ_n P / 2π grid steps along the plan's sense (none for one
        // planet's own average).
        let shift = if only.is_some() {
            0.0
        } else {
            sense * psi / (2.0 * PI) * p as f64
        };
        for (buf, acc) in [(&mut a, &mut num), (&mut b, &mut den)] {
            if shift != 0.0 {
                fwd.process(buf, &mut spec).ok()?;
                for (o, c) in spec.iter_mut().enumerate() {
                    let ph = 2.0 * PI * o as f64 * shift / p as f64;
                    *c *= rustfft::num_complex::Complex::from_polar(1.0 / p as f64, ph);
                }
                // Real input: the DC and Nyquist bins must stay real.
                spec[0].im = 0.0;
                if p % 2 == 0 {
                    let last = spec.len() - 1;
                    spec[last].im = 0.0;
                }
                inv.process(&mut spec, buf).ok()?;
            }
            for (s, v) in acc.iter_mut().zip(buf.iter()) {
                *s += v;
            }
        }
    }
    let mean_den = den.iter().sum::<f64>() / p as f64;
    let min_den = den.iter().cloned().fold(f64::INFINITY, f64::min);
    if mean_den.is_nan() || mean_den <= 0.0 {
        return Some(0.0);
    }
    for ((o, nu), de) in out.iter_mut().zip(&num).zip(&den) {
        *o = if *de > 1e-3 * mean_den {
            nu / de
        } else {
            f64::NAN
        };
    }
    Some((min_den / mean_den).max(0.0))
}

/// Convenience: TSA of `x` on `angle` (same length), returning (average, revolutions).
/// Allocates; the feature engine uses [`AngleResampler`] directly.
pub fn tsa(x: &[f32], angle: &[f64], points_per_rev: Option<usize>) -> (Vec<f64>, usize) {
    let mut r = AngleResampler::new();
    r.build(angle.len(), |i| angle[i], points_per_rev);
    let mut out = vec![0.0; r.points_per_rev()];
    r.average(x, &mut out);
    (out, r.revolutions())
}

/// Orders of a TSA spectrum that make up the mesh part and the regular part of the signal.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OrderSets {
    /// Mesh orders (removed to form the residual r).
    pub mesh: Vec<usize>,
    /// Regular orders (removed to form the difference signal d = x − y).
    pub regular: Vec<usize>,
}

/// Mesh and regular order sets of a domain, up to `max_order` (inclusive), harmonics m = 1, 2, …
///
/// - Sun-relative and planet-spin domains (Stewart 1977; Zakrajsek et al. 1994): mesh orders
///   m Z, regular orders m Z and m Z ± 1 (the first sidebands).
/// - Carrier domain, N equally spaced planets (docs/sensor-path.md, McFadden & Smith 1985): a fixed
///   sensor sees the mesh only at the surviving carrier orders o ≡ 0 (mod N) around m Z_r (for
///   Z_r = 70, N = 4: 68 and 72, not 70). Mesh orders: m Z_r and the surviving o with
///   |o − m Z_r| ≤ N/2; regular: those, m Z_r ± 1, and the surviving o with |o − m Z_r| ≤ N. With
///   N = 1 this reduces to the fixed-axis definition.
pub fn order_sets(
    domain: Domain,
    z_s: u32,
    z_r: u32,
    z_p: u32,
    planets: usize,
    max_order: usize,
) -> OrderSets {
    let z = domain.mesh_order(z_s, z_r, z_p);
    let mut sets = OrderSets::default();
    if z == 0 {
        return sets;
    }
    let n = if domain == Domain::Carrier {
        planets.max(1)
    } else {
        1
    };
    let mut m = 1;
    while m * z <= max_order {
        let c = m * z;
        let lo = c.saturating_sub(n);
        for o in lo..=(c + n).min(max_order) {
            let d = o.abs_diff(c);
            let surviving = o % n == 0;
            let is_mesh = o == c || (surviving && 2 * d <= n);
            let is_regular = is_mesh || d == 1 || (surviving && d <= n);
            if o == 0 {
                continue;
            }
            if is_mesh {
                sets.mesh.push(o);
            }
            if is_regular {
                sets.regular.push(o);
            }
        }
        m += 1;
    }
    sets.mesh.dedup();
    sets.regular.dedup();
    sets
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smooth_sizes() {
        assert_eq!(smooth_size_at_least(10.0), 64);
        assert_eq!(smooth_size_at_least(1714.3), 1728);
        assert_eq!(smooth_size_at_least(4000.0), 4096);
        assert_eq!(smooth_size_at_least(1143.0), 1152);
    }

    #[test]
    fn carrier_sets_paper() {
        let s = order_sets(Domain::Carrier, 30, 70, 20, 4, 100);
        assert_eq!(s.mesh, vec![68, 70, 72]);
        assert_eq!(s.regular, vec![68, 69, 70, 71, 72]);
        let s = order_sets(Domain::SunRelative, 30, 70, 20, 4, 70);
        assert_eq!(s.mesh, vec![30, 60]);
        assert_eq!(s.regular, vec![29, 30, 31, 59, 60, 61]);
        let s = order_sets(Domain::Carrier, 30, 72, 21, 3, 80);
        assert_eq!(s.mesh, vec![72]);
        assert_eq!(s.regular, vec![69, 71, 72, 73, 75]);
    }

    #[test]
    fn tsa_constant_speed_exact() {
        // 10 revolutions at 1000 samples per revolution of a 3rd-order cosine.
        let n = 10_003;
        let ang: Vec<f64> = (0..n).map(|i| 2.0 * PI * i as f64 / 1000.0).collect();
        let x: Vec<f32> = ang.iter().map(|a| (3.0 * a).cos() as f32).collect();
        let (avg, revs) = tsa(&x, &ang, Some(250));
        assert_eq!(revs, 10);
        for (j, v) in avg.iter().enumerate() {
            let phi = ang[1] + 2.0 * PI * j as f64 / 250.0;
            assert!((v - (3.0 * phi).cos()).abs() < 1e-5);
        }
    }

    #[test]
    fn rem_euclid_tau_is_rem_euclid() {
        let tau = 2.0 * PI;
        let mut xs = vec![
            0.0,
            -0.0,
            PI,
            -PI,
            tau,
            -tau,
            3.0 * tau,
            -3.0 * tau,
            1e-300,
            -1e-300,
            1e8,
            -1e8,
            4.2e8,
            1e300,
            f64::INFINITY,
            f64::NAN,
        ];
        for k in 1..2000 {
            let m = k as f64 * tau;
            for d in [-1e-12, -1e-15, 0.0, 1e-15, 1e-12] {
                xs.push(m + d);
                xs.push(-(m + d));
                xs.push(f64::from_bits(m.to_bits() + 1));
                xs.push(f64::from_bits(m.to_bits() - 1));
            }
        }
        let mut u = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..200_000 {
            u ^= u << 13;
            u ^= u >> 7;
            u ^= u << 17;
            let x = (u >> 11) as f64 / (1u64 << 53) as f64;
            xs.push((x - 0.3) * 3e3);
            xs.push((x - 0.5) * 8e8);
        }
        for &x in &xs {
            let (a, b) = (rem_euclid_tau(x), x.rem_euclid(tau));
            assert!(a.to_bits() == b.to_bits(), "x = {x:e}: {a:e} against {b:e}");
        }
    }

    #[test]
    fn windowed_sun_average_puts_a_sun_tooth_pattern_at_its_tooth_once() {
        // 1000 rpm on the paper's 30/70 stage: f_c = 5 Hz, sun relative to carrier 11.67 Hz;
        // N = 4 planets, a sensor at 30°, 2 s at 20 kHz. The signal is what the windowed
        // average assumes: each planet's mesh, heard through its own window, carries a
        // pattern g of the sun tooth in mesh (a narrow pulse at β0 = 1.0 rad).
        let (fs, fc, fe, np) = (20_000.0, 5.0, 35.0 / 3.0, 4usize);
        let theta_k = 30f64.to_radians();
        let n = 40_000;
        let ca: Vec<f64> = (0..n).map(|i| 2.0 * PI * fc * i as f64 / fs).collect();
        let alpha: Vec<f64> = (0..n).map(|i| 2.0 * PI * fe * i as f64 / fs).collect();
        let wrap = |a: f64| (a + PI).rem_euclid(2.0 * PI) - PI;
        let g = |b: f64| (-(wrap(b - 1.0) / 0.08).powi(2)).exp();
        let w = |c: f64, psi: f64| {
            let d = wrap(c + psi - theta_k);
            if d.abs() < 2.0 * PI / np as f64 {
                0.5 * (1.0 + (0.5 * np as f64 * d).cos())
            } else {
                0.0
            }
        };
        let x: Vec<f32> = (0..n)
            .map(|i| {
                (0..np)
                    .map(|k| {
                        let psi = 2.0 * PI * k as f64 / np as f64;
                        w(ca[i], psi) * g(alpha[i] - psi)
                    })
                    .sum::<f64>() as f32
            })
            .collect();
        let mut r = AngleResampler::new();
        r.build(n, |i| alpha[i], Some(512));
        let mut plain = vec![0.0; 512];
        assert!(r.average(&x, &mut plain));
        let mut win = Vec::new();
        let mut planner = realfft::RealFftPlanner::new();
        let windows = PlanetWindows::new(&x, &ca, theta_k, np);
        let cov = windowed_sun_average(&r, &windows, &mut planner, &mut win).unwrap();
        assert!(cov > 0.1, "coverage {cov}");
        let peak = |v: &[f64]| {
            v.iter()
                .enumerate()
                .fold((0, f64::MIN), |b, (j, &y)| if y > b.1 { (j, y) } else { b })
        };
        let (jw, pw) = peak(&win);
        let (_, pp) = peak(&plain);
        // Grid point j is at β = α(t_1) + 2πj/P.
        let beta = wrap(alpha[1] + 2.0 * PI * jw as f64 / 512.0);
        assert!((beta - 1.0).abs() < 0.03, "windowed peak at β = {beta}");
        // Measured: 0.76 against 0.27 (neighbouring windows overlap, so a pulse is diluted by
        // the next planet's pass, not by all N as in the plain average).
        assert!(
            pw > 0.6 && pw > 2.5 * pp,
            "windowed peak {pw}, plain sun TSA peak {pp}"
        );
    }

    #[test]
    fn windowed_planet_average_recovers_the_pattern_of_the_planet_heard() {
        // A planet-spin pattern h(γ) heard only while planet 1 (index 0) is inside its window:
        // its own windowed average is h (TSA[w h 1] = h TSA[w] on the spin angle), while the
        // opposite planet's window never overlaps it.
        let (fs, fc, fp, np) = (20_000.0, 5.0, 17.5, 4usize);
        let theta_k = 0.3;
        let n = 40_000;
        let ca: Vec<f64> = (0..n).map(|i| 2.0 * PI * fc * i as f64 / fs).collect();
        let gamma: Vec<f64> = (0..n).map(|i| 2.0 * PI * fp * i as f64 / fs).collect();
        let wrap = |a: f64| (a + PI).rem_euclid(2.0 * PI) - PI;
        let h = |g: f64| (-(wrap(g - 2.0) / 0.1).powi(2)).exp();
        let x: Vec<f32> = (0..n)
            .map(|i| {
                let inside = wrap(ca[i] - theta_k).abs() < 2.0 * PI / np as f64;
                if inside {
                    h(gamma[i]) as f32
                } else {
                    0.0
                }
            })
            .collect();
        let mut r = AngleResampler::new();
        r.build(n, |i| gamma[i], Some(512));
        let mut planner = realfft::RealFftPlanner::new();
        let mut own = Vec::new();
        let windows = PlanetWindows::new(&x, &ca, theta_k, np);
        let cov = windowed_planet_average(&r, &windows, 0, &mut planner, &mut own).unwrap();
        assert!(cov > 0.1, "coverage {cov}");
        let mut opposite = Vec::new();
        windowed_planet_average(&r, &windows, 2, &mut planner, &mut opposite).unwrap();
        for (j, (&o, &q)) in own.iter().zip(&opposite).enumerate() {
            let g = gamma[1] + 2.0 * PI * j as f64 / 512.0;
            assert!(
                (o - h(g)).abs() < 0.02,
                "planet 1 average at {j}: {o} vs {}",
                h(g)
            );
            assert!(q.abs() < 0.02, "opposite planet's average at {j}: {q}");
        }
        assert!(windowed_planet_average(&r, &windows, 4, &mut planner, &mut own).is_none());
    }
}
