//! Operating profiles of a run: sun speed ω_s(t), sun angle θ_s(t), carrier and relative
//! rotation, the input torque T_s(t), and the breakpoint times at which mesh-stiffness
//! transitions occur.
//!
//! Kinematics (docs/kinematics.md, Chen & Shao 2013 Eq. 5; ring fixed, sun input, carrier output):
//!
//! ```text
//! ω_c = ρ ω_s,  ρ = Z_s / (Z_s + Z_r)          carrier speed (rad/s)
//! φ   = θ_s − θ_c = (1 − ρ) θ_s                 sun angle relative to the carrier (rad)
//! h   = Z_s φ / 2π                              mesh-cycle coordinate (cycles; + γ per mesh)
//! ```
//!
//! so dh/dt = Z_s (ω_s − ω_c) / 2π = f_m(t), the instantaneous mesh frequency. These are the
//! **nominal** (rigid-body) rotations; the vibratory rotation u/r is not included (the model
//! decides whether its stiffness lookup adds it, see the integrator report).
//!
//! All angles start at 0 at t = 0. Times in s, angles in rad, speeds in rad/s (rpm only in the
//! constructors), torques in N·m.

use std::f64::consts::PI;

use crate::config::{Gearbox, Operating, SpeedProfileKind};
use crate::error::{Error, Result};
use crate::stiffness::MeshTable;
use crate::trig::{sin_cos_cycles, sin_cycles};

/// rpm → rad/s.
const RPM: f64 = 2.0 * PI / 60.0;

/// Sun speed profile ω_s(t) with closed-form angle θ_s(t) = ∫₀ᵗ ω_s dτ.
///
/// - constant: ω_s = ω₀, θ_s = ω₀ t;
/// - ramp over [0, T]: ω_s = ω₀ + α t with α = (ω₁ − ω₀)/T, θ_s = ω₀ t + α t²/2; held at ω₁
///   after T (θ_s = θ_s(T) + ω₁ (t − T)) and at ω₀ before 0;
/// - sinusoidal: ω_s = ω₀ + A sin(2π f t), θ_s = ω₀ t + (A / 2πf)(1 − cos 2πf t).
///
/// The speed is strictly positive for all t (refused otherwise), so θ_s is strictly increasing
/// and [`SpeedProfile::time_at_sun_angle`] is well defined.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedProfile {
    kind: SpeedProfileKind,
    /// ω₀ (rad/s): the constant speed, the ramp start, the sinusoid's mean.
    omega0: f64,
    /// ω₁ (rad/s): ramp end speed (= ω₀ otherwise).
    omega1: f64,
    /// Ramp duration T (s); +∞ when not a ramp.
    ramp_duration: f64,
    /// α (rad/s²): ramp acceleration.
    alpha: f64,
    /// A (rad/s): sinusoid amplitude.
    amp: f64,
    /// 2πf (rad/s): sinusoid angular frequency.
    big_omega: f64,
    /// f (Hz): sinusoid frequency, the argument of [`crate::trig`]'s functions in cycles.
    freq_hz: f64,
}

fn speed_rpm(field: &str, rpm: f64) -> Result<f64> {
    if rpm.is_finite() && rpm > 0.0 {
        Ok(rpm * RPM)
    } else {
        Err(Error::input(
            field,
            format!("the sun speed must stay > 0 rpm, got {rpm}"),
        ))
    }
}

impl SpeedProfile {
    /// Constant sun speed (rpm > 0).
    pub fn constant(rpm: f64) -> Result<Self> {
        let w = speed_rpm("operating.speed_rpm", rpm)?;
        Ok(Self {
            kind: SpeedProfileKind::Constant,
            omega0: w,
            omega1: w,
            ramp_duration: f64::INFINITY,
            alpha: 0.0,
            amp: 0.0,
            big_omega: 0.0,
            freq_hz: 0.0,
        })
    }

    /// Linear ramp from `rpm_start` to `rpm_end` (both > 0) over `duration_s` > 0.
    pub fn ramp(rpm_start: f64, rpm_end: f64, duration_s: f64) -> Result<Self> {
        let w0 = speed_rpm("operating.speed_rpm", rpm_start)?;
        let w1 = speed_rpm("operating.speed_end_rpm", rpm_end)?;
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(Error::input(
                "duration_s",
                format!("a ramp needs a finite duration > 0 s, got {duration_s}"),
            ));
        }
        Ok(Self {
            kind: SpeedProfileKind::Ramp,
            omega0: w0,
            omega1: w1,
            ramp_duration: duration_s,
            alpha: (w1 - w0) / duration_s,
            amp: 0.0,
            big_omega: 0.0,
            freq_hz: 0.0,
        })
    }

    /// `rpm + amp_rpm · sin(2π freq_hz t)`; needs rpm − |amp_rpm| > 0, freq_hz ≥ 0 finite.
    pub fn sinusoidal(rpm: f64, amp_rpm: f64, freq_hz: f64) -> Result<Self> {
        let w0 = speed_rpm("operating.speed_rpm", rpm)?;
        if !(amp_rpm.is_finite() && amp_rpm >= 0.0 && amp_rpm < rpm) {
            return Err(Error::input(
                "operating.speed_fluctuation_rpm",
                format!(
                    "must be in [0, speed_rpm = {rpm}) rpm so that the speed stays > 0, got {amp_rpm}"
                ),
            ));
        }
        if !(freq_hz.is_finite() && freq_hz >= 0.0) {
            return Err(Error::input(
                "operating.speed_fluctuation_hz",
                format!("must be finite and ≥ 0 Hz, got {freq_hz}"),
            ));
        }
        let (amp, big_omega) = if freq_hz == 0.0 {
            (0.0, 0.0) // sin(0) = 0: a constant speed
        } else {
            (amp_rpm * RPM, 2.0 * PI * freq_hz)
        };
        Ok(Self {
            kind: SpeedProfileKind::Sinusoidal,
            omega0: w0,
            omega1: w0,
            ramp_duration: f64::INFINITY,
            alpha: 0.0,
            amp,
            big_omega,
            freq_hz,
        })
    }

    /// The profile of an operating condition; `duration_s` is the ramp duration (the time over
    /// which the speed goes from `speed_rpm` to `speed_end_rpm`), ignored by the other kinds.
    pub fn from_operating(op: &Operating, duration_s: f64) -> Result<Self> {
        match op.speed_profile {
            SpeedProfileKind::Constant => Self::constant(op.speed_rpm),
            SpeedProfileKind::Ramp => Self::ramp(op.speed_rpm, op.speed_end_rpm, duration_s),
            SpeedProfileKind::Sinusoidal => Self::sinusoidal(
                op.speed_rpm,
                op.speed_fluctuation_rpm,
                op.speed_fluctuation_hz,
            ),
        }
    }

    /// Profile kind.
    pub fn kind(&self) -> SpeedProfileKind {
        self.kind
    }

    /// Sun speed ω_s(t) (rad/s).
    #[inline]
    pub fn sun_speed(&self, t: f64) -> f64 {
        match self.kind {
            SpeedProfileKind::Constant => self.omega0,
            SpeedProfileKind::Ramp => {
                if t <= 0.0 {
                    self.omega0
                } else if t >= self.ramp_duration {
                    self.omega1
                } else {
                    self.omega0 + self.alpha * t
                }
            }
            SpeedProfileKind::Sinusoidal => self.omega0 + self.amp * sin_cycles(self.freq_hz * t),
        }
    }

    /// Sun angular acceleration dω_s/dt (rad/s²); for a ramp the right derivative at 0 and T.
    #[inline]
    pub fn sun_acceleration(&self, t: f64) -> f64 {
        match self.kind {
            SpeedProfileKind::Constant => 0.0,
            SpeedProfileKind::Ramp => {
                if (0.0..self.ramp_duration).contains(&t) {
                    self.alpha
                } else {
                    0.0
                }
            }
            SpeedProfileKind::Sinusoidal => {
                self.amp * self.big_omega * sin_cos_cycles(self.freq_hz * t).1
            }
        }
    }

    /// Sun angle θ_s(t) = ∫₀ᵗ ω_s dτ (rad), closed form (type doc).
    #[inline]
    pub fn sun_angle(&self, t: f64) -> f64 {
        match self.kind {
            SpeedProfileKind::Constant => self.omega0 * t,
            SpeedProfileKind::Ramp => {
                if t <= 0.0 {
                    self.omega0 * t
                } else if t >= self.ramp_duration {
                    let tr = self.ramp_duration;
                    0.5 * (self.omega0 + self.omega1) * tr + self.omega1 * (t - tr)
                } else {
                    t * (self.omega0 + 0.5 * self.alpha * t)
                }
            }
            SpeedProfileKind::Sinusoidal => {
                if self.big_omega == 0.0 {
                    self.omega0 * t
                } else {
                    // 1 − cos x = 2 sin²(x/2), without cancellation for small x.
                    let s = sin_cycles(0.5 * self.freq_hz * t);
                    self.omega0 * t + self.amp / self.big_omega * 2.0 * s * s
                }
            }
        }
    }

    /// Smallest and largest sun speed over all t (rad/s); the smallest is > 0.
    pub fn speed_bounds(&self) -> (f64, f64) {
        match self.kind {
            SpeedProfileKind::Ramp => (self.omega0.min(self.omega1), self.omega0.max(self.omega1)),
            _ => (self.omega0 - self.amp, self.omega0 + self.amp),
        }
    }

    /// Times where ω_s(t) has a kink (ramp start and end), the first strictly after t.
    /// ω̇ jumps there, so a model with inertial terms in ω̇ should use them as breakpoints.
    pub fn next_kink_after(&self, t: f64) -> Option<f64> {
        match self.kind {
            SpeedProfileKind::Ramp if self.alpha != 0.0 => {
                if t < 0.0 {
                    Some(0.0)
                } else if t < self.ramp_duration {
                    Some(self.ramp_duration)
                } else {
                    None
                }
            }
            _ => None,
        }
    }

    /// The time t with θ_s(t) = θ (rad): the inverse of the strictly increasing sun angle.
    ///
    /// Closed form for a constant speed; otherwise Newton's method on g(t) = θ_s(t) − θ with
    /// g' = ω_s > 0, safeguarded by bisection on the bracket [θ/ω_max, θ/ω_min] (θ_s lies
    /// between ω_min t and ω_max t). Converges to a few ulps of t.
    pub fn time_at_sun_angle(&self, theta: f64) -> f64 {
        if self.kind == SpeedProfileKind::Constant || self.speed_bounds().0 == self.speed_bounds().1
        {
            return theta / self.omega0;
        }
        let (wmin, wmax) = self.speed_bounds();
        let (a, b) = (theta / wmin, theta / wmax);
        let (mut lo, mut hi) = (a.min(b), a.max(b));
        // Start from the mean-speed guess.
        let mut t = (theta / self.omega0.max(0.5 * (wmin + wmax))).clamp(lo, hi);
        for _ in 0..200 {
            let g = self.sun_angle(t) - theta;
            if g == 0.0 {
                return t;
            }
            if g > 0.0 {
                hi = t;
            } else {
                lo = t;
            }
            let newton = t - g / self.sun_speed(t);
            let next = if newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            let tol = 2.0 * f64::EPSILON * next.abs().max(f64::MIN_POSITIVE);
            if (next - t).abs() <= tol || hi - lo <= tol {
                return next;
            }
            t = next;
        }
        t
    }

    /// Carrier speed ω_c = ω_s Z_s/(Z_s + Z_r) (rad/s). Tooth counts ≥ 1.
    #[inline]
    pub fn carrier_speed(&self, t: f64, z_sun: u32, z_ring: u32) -> f64 {
        carrier_ratio(z_sun, z_ring) * self.sun_speed(t)
    }

    /// Carrier angle θ_c = θ_s Z_s/(Z_s + Z_r) (rad).
    #[inline]
    pub fn carrier_angle(&self, t: f64, z_sun: u32, z_ring: u32) -> f64 {
        carrier_ratio(z_sun, z_ring) * self.sun_angle(t)
    }

    /// Sun angle relative to the carrier φ = θ_s − θ_c = θ_s Z_r/(Z_s + Z_r) (rad).
    #[inline]
    pub fn sun_relative_angle(&self, t: f64, z_sun: u32, z_ring: u32) -> f64 {
        (1.0 - carrier_ratio(z_sun, z_ring)) * self.sun_angle(t)
    }

    /// Relative speed ω_s − ω_c = ω_s Z_r/(Z_s + Z_r) (rad/s).
    #[inline]
    pub fn sun_relative_speed(&self, t: f64, z_sun: u32, z_ring: u32) -> f64 {
        (1.0 - carrier_ratio(z_sun, z_ring)) * self.sun_speed(t)
    }

    /// The time at which the relative angle φ(t) = θ_s − θ_c reaches `phi` (rad); monotone in
    /// `phi` (see [`SpeedProfile::time_at_sun_angle`]).
    pub fn time_at_sun_relative_angle(&self, phi: f64, z_sun: u32, z_ring: u32) -> f64 {
        self.time_at_sun_angle(phi / (1.0 - carrier_ratio(z_sun, z_ring)))
    }
}

/// Carrier-to-sun speed ratio ρ = Z_s/(Z_s + Z_r) with the ring fixed (Eq. 5).
#[inline]
pub fn carrier_ratio(z_sun: u32, z_ring: u32) -> f64 {
    z_sun as f64 / (z_sun as f64 + z_ring as f64)
}

/// Input torque on the sun T_s(t) = T₀ + A sin(2π f t) (N·m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueProfile {
    /// Mean torque T₀ (N·m).
    pub mean_nm: f64,
    /// Fluctuation amplitude A (N·m), ≥ 0.
    pub amplitude_nm: f64,
    /// Fluctuation frequency f (Hz), ≥ 0.
    pub freq_hz: f64,
}

impl TorqueProfile {
    /// Validated profile: finite T₀, 0 ≤ A, 0 ≤ f (all finite).
    pub fn new(mean_nm: f64, amplitude_nm: f64, freq_hz: f64) -> Result<Self> {
        if !mean_nm.is_finite() {
            return Err(Error::input(
                "operating.torque_nm",
                format!("must be finite, got {mean_nm}"),
            ));
        }
        if !(amplitude_nm.is_finite() && amplitude_nm >= 0.0) {
            return Err(Error::input(
                "operating.torque_fluctuation_nm",
                format!("must be finite and ≥ 0 N·m, got {amplitude_nm}"),
            ));
        }
        if !(freq_hz.is_finite() && freq_hz >= 0.0) {
            return Err(Error::input(
                "operating.torque_fluctuation_hz",
                format!("must be finite and ≥ 0 Hz, got {freq_hz}"),
            ));
        }
        Ok(Self {
            mean_nm,
            amplitude_nm,
            freq_hz,
        })
    }

    /// The torque profile of an operating condition.
    pub fn from_operating(op: &Operating) -> Result<Self> {
        Self::new(
            op.torque_nm,
            op.torque_fluctuation_nm,
            op.torque_fluctuation_hz,
        )
    }

    /// T_s(t) (N·m).
    #[inline]
    pub fn torque(&self, t: f64) -> f64 {
        self.mean_nm + self.amplitude_nm * sin_cycles(self.freq_hz * t)
    }
}

/// The nominal mesh-cycle clock of a sun-driven stage: h(t) = Z_s φ(t)/2π (cycles), with
/// φ = θ_s − θ_c (module doc). Mesh n sees h + γ_n.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshClock {
    profile: SpeedProfile,
    z_sun: u32,
    z_ring: u32,
    /// Z_s (1 − ρ) / 2π: cycles per radian of sun rotation.
    cycles_per_sun_rad: f64,
}

impl MeshClock {
    /// Clock for tooth counts Z_s, Z_r ≥ 1.
    pub fn new(profile: SpeedProfile, z_sun: u32, z_ring: u32) -> Result<Self> {
        if z_sun == 0 {
            return Err(Error::input("gearbox.sun.teeth", "must be ≥ 1, got 0"));
        }
        if z_ring == 0 {
            return Err(Error::input("gearbox.ring.teeth", "must be ≥ 1, got 0"));
        }
        Ok(Self {
            profile,
            z_sun,
            z_ring,
            cycles_per_sun_rad: z_sun as f64 * (1.0 - carrier_ratio(z_sun, z_ring)) / (2.0 * PI),
        })
    }

    /// Clock with the gearbox's sun and ring tooth counts.
    pub fn from_gearbox(profile: SpeedProfile, gb: &Gearbox) -> Result<Self> {
        Self::new(profile, gb.sun.teeth, gb.ring.teeth)
    }

    /// The speed profile.
    pub fn profile(&self) -> &SpeedProfile {
        &self.profile
    }

    /// (Z_s, Z_r).
    pub fn teeth(&self) -> (u32, u32) {
        (self.z_sun, self.z_ring)
    }

    /// h(t) = Z_s (θ_s − θ_c)/2π (mesh cycles).
    #[inline]
    pub fn mesh_cycles(&self, t: f64) -> f64 {
        self.cycles_per_sun_rad * self.profile.sun_angle(t)
    }

    /// Instantaneous mesh frequency f_m(t) = dh/dt = Z_s (ω_s − ω_c)/2π (Hz).
    #[inline]
    pub fn mesh_frequency(&self, t: f64) -> f64 {
        self.cycles_per_sun_rad * self.profile.sun_speed(t)
    }

    /// The time at which h(t) = `cycles` (inverse of [`MeshClock::mesh_cycles`]).
    pub fn time_at_mesh_cycles(&self, cycles: f64) -> f64 {
        self.profile
            .time_at_sun_angle(cycles / self.cycles_per_sun_rad)
    }

    /// Next breakpoint after t for one mesh with phase `offset` (cycles), given that mesh's
    /// "next transition after h" function (e.g. `|h| table.next_transition_after(h)`).
    /// Transitions within a rounding tolerance of h(t) count as passed. `None` when there are
    /// no transitions.
    pub fn next_break_with(
        &self,
        t: f64,
        offset: f64,
        next_transition_after: impl Fn(f64) -> Option<f64>,
    ) -> Option<f64> {
        let h = self.mesh_cycles(t);
        let mut x = h + offset + cycle_tol(h + offset);
        for _ in 0..8 {
            let hb = next_transition_after(x)? - offset;
            let tb = self.time_at_mesh_cycles(hb);
            if tb > t {
                return Some(tb);
            }
            x = hb + offset + cycle_tol(hb + offset);
        }
        None
    }
}

/// Transitions closer than this (cycles) to the current position count as reached: far above
/// the rounding of h, far below any physical distance between contact changes.
#[inline]
fn cycle_tol(h: f64) -> f64 {
    (64.0 * f64::EPSILON * h.abs()).max(1e-10)
}

/// One set of transition positions: `positions` in [0, period) (cycles, sorted), repeated with
/// `period`, seen by a mesh whose coordinate is h + `offset`.
#[derive(Debug, Clone, PartialEq)]
struct TransitionSet {
    offset: f64,
    period: f64,
    positions: Vec<f64>,
}

impl TransitionSet {
    /// First transition position strictly greater than x (unwrapped).
    #[inline]
    fn next_after(&self, x: f64) -> f64 {
        let base = self.period * (x / self.period).floor();
        let local = x - base;
        let idx = self.positions.partition_point(|&p| p <= local);
        if idx < self.positions.len() {
            base + self.positions[idx]
        } else {
            base + self.period + self.positions[0]
        }
    }
}

/// Breakpoint generator for the integrator: the union, over all meshes, of the times at which
/// a mesh-stiffness transition is crossed under the nominal rotation, plus the kinks of the
/// speed profile. Use as `next_break = |t| bp.next_after(t)`; queries do not allocate.
///
/// The times are exact for a stiffness lookup at the nominal mesh position h(t) + γ. A model
/// that adds the vibratory rotation (u_s/r_s − u_c/r_c) Z_s/2π to the lookup position moves
/// each jump by that many cycles (≈ 1.6·10⁻³ cycle, ~5 µs at 350 Hz, for the paper's static
/// deflection of ~8 µm at 300 N·m), so steps would land next to the jumps rather than on them.
/// The static part is a constant shift that can be folded into the offsets γ.
#[derive(Debug, Clone, PartialEq)]
pub struct Breakpoints {
    clock: MeshClock,
    sets: Vec<TransitionSet>,
    include_profile_kinks: bool,
}

impl Breakpoints {
    /// No meshes yet; speed-profile kinks included.
    pub fn new(clock: MeshClock) -> Self {
        Self {
            clock,
            sets: Vec::new(),
            include_profile_kinks: true,
        }
    }

    /// Leave out the kinks of the speed profile (ramp start/end).
    pub fn without_profile_kinks(mut self) -> Self {
        self.include_profile_kinks = false;
        self
    }

    /// The clock.
    pub fn clock(&self) -> &MeshClock {
        &self.clock
    }

    /// Add a mesh whose coordinate is h + `offset_cycles`, with transitions at `positions`
    /// (cycles, each in [0, period_cycles)) repeating every `period_cycles`. An empty set
    /// (constant stiffness) adds nothing.
    pub fn add(&mut self, offset_cycles: f64, period_cycles: f64, positions: &[f64]) -> Result<()> {
        if !offset_cycles.is_finite() {
            return Err(Error::input(
                "breakpoints.offset",
                format!("must be finite, got {offset_cycles}"),
            ));
        }
        if !(period_cycles.is_finite() && period_cycles > 0.0) {
            return Err(Error::input(
                "breakpoints.period",
                format!("must be finite and > 0 cycles, got {period_cycles}"),
            ));
        }
        if let Some(p) = positions
            .iter()
            .find(|p| !(p.is_finite() && **p >= 0.0 && **p < period_cycles))
        {
            return Err(Error::input(
                "breakpoints.positions",
                format!("must lie in [0, {period_cycles}) cycles, got {p}"),
            ));
        }
        if positions.is_empty() {
            return Ok(());
        }
        let mut pos = positions.to_vec();
        pos.sort_by(|a, b| a.total_cmp(b));
        pos.dedup();
        self.sets.push(TransitionSet {
            offset: offset_cycles,
            period: period_cycles,
            positions: pos,
        });
        Ok(())
    }

    /// Add a mesh that reads `table` at h + `offset_cycles`.
    pub fn add_table(&mut self, table: &MeshTable, offset_cycles: f64) -> Result<()> {
        self.add(
            offset_cycles,
            table.period_cycles() as f64,
            table.transitions(),
        )
    }

    /// Number of meshes with transitions.
    pub fn len(&self) -> usize {
        self.sets.len()
    }

    /// True when no mesh has transitions.
    pub fn is_empty(&self) -> bool {
        self.sets.is_empty()
    }

    /// The next transition in the clock coordinate h strictly after `h` + tolerance (cycles),
    /// over all meshes; `None` without meshes.
    pub fn next_cycles_after(&self, h: f64) -> Option<f64> {
        let mut best = f64::INFINITY;
        for s in &self.sets {
            let x = h + s.offset;
            let hb = s.next_after(x + cycle_tol(x)) - s.offset;
            best = best.min(hb);
        }
        best.is_finite().then_some(best)
    }

    /// The next breakpoint time strictly after t (s), or `None` when there is none.
    pub fn next_after(&self, t: f64) -> Option<f64> {
        let kink = if self.include_profile_kinks {
            self.clock.profile.next_kink_after(t)
        } else {
            None
        };
        let mut h = self.clock.mesh_cycles(t);
        let mut mesh = None;
        for _ in 0..8 {
            match self.next_cycles_after(h) {
                None => break,
                Some(hb) => {
                    let tb = self.clock.time_at_mesh_cycles(hb);
                    if tb > t {
                        mesh = Some(tb);
                        break;
                    }
                    h = hb;
                }
            }
        }
        match (mesh, kink) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_profile_closed_forms() {
        let p = SpeedProfile::constant(1000.0).unwrap();
        let w = 1000.0 * 2.0 * PI / 60.0;
        assert!((p.sun_speed(0.3) - w).abs() < 1e-12);
        assert!((p.sun_angle(0.3) - 0.3 * w).abs() < 1e-12);
        // Paper set: Z_s = 30, Z_r = 70 → f_m = 350 Hz at 1000 rpm.
        let c = MeshClock::new(p, 30, 70).unwrap();
        assert!((c.mesh_frequency(0.0) - 350.0).abs() < 1e-9);
        assert!((c.mesh_cycles(1.0) - 350.0).abs() < 1e-9);
    }
}
