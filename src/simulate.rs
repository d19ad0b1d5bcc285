//! Time simulation of the lumped planetary model with angle-dependent mesh stiffness
//! (Chen & Shao 2013 Eq. 3 with Eqs. 20–21; docs/phasing.md).
//!
//! State y = [q, q̇] of the elastic motion in the rotating carrier frame:
//!
//! M q̈ = T(t) + Σ_j k_j(h_j) e_j v_j − K_b q − Σ_bearings k_p (v·q) v − Σ_j k_j(h_j)(v_j·q) v_j
//!        + Ω_c² K_Ω q − C q̇ − Ω_c G q̇,
//!
//! then the rigid-body component is projected out (below). Ingredients:
//! - **Mesh coordinate.** h_j = h_nom(t) + h_vib(q) + γ_j, h_nom = Z_s(θ_s − θ_c)/2π from the
//!   nominal kinematics (speed profile), h_vib = Z_s (u_s/r_s − u_c/r_c)/2π the vibratory
//!   rotation (Eq. 20b), γ_j of [`crate::model::mesh_phasing`]; the ring mesh uses the same
//!   h + γ_sr (contract of the brief).
//! - **Jumps.** Where the number of tooth pairs changes, K jumps. The jump instants are taken
//!   from the nominal kinematics plus the *static* windup h_vib(q_static): the smooth piece of
//!   the table is chosen by h_ref = h_nom + h_vib,static + γ_j, and the table is evaluated at the
//!   true h_j clamped into that piece. The RHS is then smooth between the breakpoints given to
//!   the integrator (every jump of every mesh), so steps land on them and nothing is rejected
//!   for a jump. The neglected effect is the shift of a jump instant by the *dynamic* part of
//!   h_vib (≈1e-4 mesh cycles, < 1 µs at 350 Hz), and under a torque fluctuation by its slow
//!   part too: the wind-up follows the torque, 0.158 µs per N·m at 1000 rpm on the paper's
//!   gearbox (1.7 % of a mesh cycle per 300 N·m, `examples/superposition.rs`), so ±30 N·m would
//!   move the jumps by ±4.7 µs (±1.7e-3 cycles) about the mean torque's instants.
//! - **Transmission error** F = K_e(t) E(t) (paper Sec. 2.1, 4.1): e_j = e₀ cos(2π h_j), the
//!   mesh deflection is δ_j = v_j·q − e_j and the dynamic mesh force k_j δ_j.
//! - **Manufacturing errors** (optional; Inalpolat & Kahraman, J. Sound Vib. 329 (2010)
//!   371–393, who model them the same way, as displacement excitations along the lines of
//!   action): a planet pin displaced by Δ = (ρ radial, ε tangential) from its nominal position
//!   on the carrier, with the planet's ζ, η measured from the actual pin, and a sun whose pitch
//!   circle is eccentric by E about its bearing, at the angle φ = θ_s − θ_c + β in the carrier
//!   frame, each shift mesh j's deflection by v_j·Δq. They enter as e_j += −v_j·Δq:
//!   e_pos,j = −(v_j,ζp ρ_p + v_j,ηp ε_p), constant, and e_run,j = −E (v_j,xs cos φ +
//!   v_j,ys sin φ), at the sun's rotation relative to the carrier f_s − f_c. Unequal load
//!   sharing follows from the first (the static deflection includes Σ_j k̄_j e_pos,j v_j), a
//!   once-per-sun-revolution modulation of the sun meshes from the second. The neglected term
//!   is the centripetal force m Ω² Δ on a displaced pin (≈ 2e-3 N at 1000 rpm and 10 µm).
//! - **Damping**: modal, C = M Φ diag(2ζω) Φᵀ M over the elastic modes of the mean-stiffness
//!   system (mass-normalised Φ; none on the rigid-body mode).
//! - **Loads**: T_s(t)/r_s on u_s, balanced by the carrier (the generalised force on u_c that
//!   makes the load orthogonal to the rigid-body mode φ₀).
//! - **Rigid body.** With k_su = k_cu = 0 the system has one 0 Hz mode φ₀ (sun, carrier and
//!   planets turning with the ring held). Its motion is the nominal rotation of the speed
//!   profile, so it is removed: every acceleration is projected M-orthogonally,
//!   q̈ ← q̈ − φ₀ (φ₀ᵀ M q̈), and the initial state is M-orthogonal to φ₀. Without this the
//!   centripetal term −Ω_c² K_Ω (which does not vanish on φ₀) would make φ₀ drift.
//! - **Start** from the static deflection under mean stiffness and mean torque (q̇ = 0);
//!   integrate and discard `settle_s`.
//!
//! - **Outputs** are point samples of the continuous (dense-output) solution on the uniform
//!   grid, accelerations from the RHS at the interpolated state. There is no anti-alias
//!   filter here: the elastic modes reach 21 kHz, so at 20 kHz the high-mode ringing that every
//!   stiffness jump excites aliases into the band. Worse, accelerations and mesh forces jump at
//!   every contact change (spectrum ∝ 1/f), so their point samples alias at any rate.
//!   Band-limited outputs come from [`crate::antialias::simulate`], which uses
//!   [`simulate_fine`]; the literature tests use point samples at 49 kHz only for
//!   displacements and for cracked − healthy differences.
//! - **Tolerances** (DOPRI5): per-component atol = rtol × (|q_static,i| floored at 10% of the
//!   largest static deflection and at the transmission-error amplitude), × ω_max for
//!   velocities. The step count is set by the accuracy of the 11–21 kHz ringing that every
//!   stiffness jump excites, not by stability; the default rtol and its accuracy on the
//!   band-limited outputs are documented at [`crate::config::default_rtol`].
//!
//! The right-hand side does not allocate: all buffers live in [`PlanetarySystem`].

use std::sync::Arc;

use crate::config::{Gearbox, IntegratorKind, Operating, Simulation, SpeedProfileKind};
use crate::error::{Error, Result};
use crate::expint::{ContactSystem, ExpIntegrator, ModalModel};
use crate::integrate::{Breakpoints, Dopri5, Dopri5Options, Integrator, OdeSystem, OutputGrid};
use crate::model::{dof, mesh_phasing, modal_basis, Spring, CARRIER, RING, SUN};
use crate::profile::{carrier_ratio, SpeedProfile, TorqueProfile};
use crate::signals::{OutputSet, SimResult};
use crate::stiffness::{FaultTables, MeshTable};
use crate::trig::{self, sin_cos_cycles};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// Nominal (rigid-body) motion from the speed and torque profiles of [`crate::profile`].
///
/// Times are integration times t ≥ 0 (settling included). A ramp is held at `speed_rpm` during
/// the settling interval and runs from `speed_rpm` to `speed_end_rpm` over the recorded
/// duration, so the recorded window spans exactly the labelled speeds: profile time
/// τ = t − settle_s, and θ_s(t) = θ(τ) − θ(−settle_s) so that θ_s(0) = 0.
#[derive(Debug, Clone)]
pub struct Nominal {
    prof: SpeedProfile,
    torque: TorqueProfile,
    shift: f64,
    theta0: f64,
    /// Z_s/(Z_s + Z_r).
    ratio_c: f64,
}

/// Rigid-body (nominal) carrier and sun angles θ_c(t_i), θ_s(t_i) (rad, fixed frame) on the
/// output grid t_i = `t0` + i/`fs`, i < `n`: the angles of the speed profile alone
/// ([`Nominal`]: θ_s(t) = θ(t − shift) − θ(−shift), θ_c = θ_s Z_s/(Z_s + Z_r)), without the
/// torsional vibration that [`SimResult`]'s angles add (q_θ/r of the sun and carrier).
///
/// This is the angle a tachometer of a few pulses per revolution resolves: it follows the
/// speed profile (ramps, fluctuations) but not the micro-radian vibration at mesh frequency.
/// Features in the angle domain use it, so that no feature reads the crack from the exact
/// shaft angle, which no rig measures (with the vibrating angle, the windowed-average coverage
/// differed between healthy and cracked runs in the 7th digit, enough for a linear classifier).
pub fn nominal_angles(
    gb: &Gearbox,
    op: &Operating,
    sim: &Simulation,
    t0: f64,
    fs: f64,
    n: usize,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let nom = Nominal::new(gb, op, sim)?;
    let t = |i: usize| t0 + i as f64 / fs;
    Ok((
        (0..n).map(|i| nom.theta_c(t(i))).collect(),
        (0..n).map(|i| nom.theta_s(t(i))).collect(),
    ))
}

impl Nominal {
    fn new(gb: &Gearbox, op: &Operating, sim: &Simulation) -> Result<Self> {
        let prof = SpeedProfile::from_operating(op, sim.duration_s)?;
        let shift = if op.speed_profile == SpeedProfileKind::Ramp {
            sim.settle_s
        } else {
            0.0
        };
        Ok(Self {
            prof,
            torque: TorqueProfile::from_operating(op)?,
            shift,
            theta0: prof.sun_angle(-shift),
            ratio_c: carrier_ratio(gb.sun.teeth, gb.ring.teeth),
        })
    }
    /// θ_s(t) (rad), θ_s(0) = 0.
    #[inline]
    fn theta_s(&self, t: f64) -> f64 {
        self.prof.sun_angle(t - self.shift) - self.theta0
    }
    /// θ_c(t) (rad).
    #[inline]
    fn theta_c(&self, t: f64) -> f64 {
        self.theta_s(t) * self.ratio_c
    }
    /// θ_s − θ_c (rad).
    #[inline]
    fn rel(&self, t: f64) -> f64 {
        self.theta_s(t) * (1.0 - self.ratio_c)
    }
    /// Carrier speed Ω_c (rad/s).
    #[inline]
    fn omega_c(&self, t: f64) -> f64 {
        self.prof.sun_speed(t - self.shift) * self.ratio_c
    }
    /// Sun torque T_s(t) (N·m).
    #[inline]
    fn torque(&self, t: f64) -> f64 {
        if self.torque.amplitude_nm == 0.0 {
            self.torque.mean_nm
        } else {
            self.torque.torque(t)
        }
    }
    /// Time at which θ_s − θ_c reaches `phi` (rad).
    fn time_at_rel(&self, phi: f64) -> f64 {
        self.prof
            .time_at_sun_angle(phi / (1.0 - self.ratio_c) + self.theta0)
            + self.shift
    }
    /// Next kink of the speed profile after t (ramp start/end), if any.
    fn next_kink_after(&self, t: f64) -> Option<f64> {
        self.prof
            .next_kink_after(t - self.shift)
            .map(|k| k + self.shift)
            .filter(|&k| k > t)
    }
}

/// Smooth piece [lo, hi) of `table` containing h (unwrapped mesh cycles); ±∞ without jumps.
fn segment(table: &MeshTable, h: f64) -> (f64, f64) {
    let tr = table.transitions();
    if tr.is_empty() {
        return (f64::NEG_INFINITY, f64::INFINITY);
    }
    let p = table.period_cycles() as f64;
    let base = p * (h / p).floor();
    let x = h - base;
    let idx = tr.partition_point(|&t| t <= x);
    let lo = if idx == 0 {
        base - p + tr[tr.len() - 1]
    } else {
        base + tr[idx - 1]
    };
    let hi = if idx < tr.len() {
        base + tr[idx]
    } else {
        base + p + tr[0]
    };
    (lo, hi)
}

/// Whether the running CPU supports AVX2 (always false off x86-64).
fn cpu_has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// a −= D v for a dense column-major D whose columns are padded with zeros to `NP` ≥ a.len():
/// the accumulator lives in a fixed-size array (registers) across all columns. Same arithmetic,
/// element by element, as the plain loop.
#[inline(always)]
fn damp_fixed<const NP: usize>(a: &mut [f64], d: &[f64], v: &[f64]) {
    let n = a.len();
    let mut acc = [0.0; NP];
    acc[..n].copy_from_slice(a);
    for (col, &vk) in d.chunks_exact(NP).zip(v) {
        let col: &[f64; NP] = col.try_into().expect("chunk of NP");
        for i in 0..NP {
            acc[i] -= col[i] * vk;
        }
    }
    a.copy_from_slice(&acc[..n]);
}

/// acc −= D v for a dense column-major D with `N` columns padded with zeros to `S` ≥ N rows,
/// in 4-wide lanes with the accumulator held in registers across all columns (same arithmetic,
/// element by element, as the plain loop).
#[inline(always)]
fn damp_padded<const N: usize, const S: usize>(acc: &mut [f64; S], d: &[f64], v: &[f64; N]) {
    let mut lanes = [[0.0f64; 4]; 8];
    let nl = S / 4;
    for (l, lane) in lanes[..nl].iter_mut().enumerate() {
        lane.copy_from_slice(&acc[4 * l..4 * l + 4]);
    }
    for (col, &vk) in d.chunks_exact(S).take(N).zip(v) {
        let col: &[f64; S] = col.try_into().expect("chunk of S");
        for (l, lane) in lanes[..nl].iter_mut().enumerate() {
            for k in 0..4 {
                lane[k] -= col[4 * l + k] * vk;
            }
        }
    }
    for (l, lane) in lanes[..nl].iter().enumerate() {
        acc[4 * l..4 * l + 4].copy_from_slice(lane);
    }
}

/// Σ aᵢbᵢ in four interleaved partial sums (lane k takes i ≡ k mod 4), combined as
/// (s₀ + s₁) + (s₂ + s₃): a quarter of the dependency chain of the sequential sum. Both RHS
/// forms use it, so they round alike.
#[inline(always)]
fn dot_lanes(a: &[f64], b: &[f64]) -> f64 {
    let mut s = [0.0f64; 4];
    let b = &b[..a.len()];
    let (ac, bc) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ar, br) = (ac.remainder(), bc.remainder());
    for (x, y) in ac.zip(bc) {
        for k in 0..4 {
            s[k] += x[k] * y[k];
        }
    }
    for (k, (x, y)) in ar.iter().zip(br).enumerate() {
        s[k] += x * y;
    }
    (s[0] + s[1]) + (s[2] + s[3])
}

/// Margin (mesh cycles) that keeps a clamped lookup strictly inside its smooth piece.
const PIECE_MARGIN: f64 = 1e-9;

/// A rank-one spring k v vᵀ whose vector v lives on one central member's 3-block (`c`) and one
/// planet's 3-block (`p`): δ = c·q_central + p·q_planet. Every spring of the model has this
/// shape (planet bearings: carrier–planet; meshes: sun– or ring–planet), so the time loop works
/// on contiguous 3-blocks instead of gathering 6 indexed entries.
#[derive(Debug, Clone, Copy, Default)]
struct BlockSpring {
    c: [f64; 3],
    p: [f64; 3],
}

impl BlockSpring {
    /// Split `s` into its `central` member block and planet `planet` block; any entry outside
    /// them is an error (the model layout changed).
    fn from_spring(s: &Spring, central: usize, planet: usize) -> Result<Self> {
        let mut b = Self::default();
        for (&i, &v) in s.idx.iter().zip(&s.val) {
            if v == 0.0 {
                continue;
            }
            if (dof(central, 0)..=dof(central, 2)).contains(&i) {
                b.c[i - dof(central, 0)] += v;
            } else if (dof(3 + planet, 0)..=dof(3 + planet, 2)).contains(&i) {
                b.p[i - dof(3 + planet, 0)] += v;
            } else {
                return Err(Error::Numerical(format!(
                    "simulate: spring of planet {} has an entry on DOF {i} outside its member blocks",
                    planet + 1
                )));
            }
        }
        Ok(b)
    }

    /// δ = c·q_c + p·q_p.
    #[inline(always)]
    fn dot(&self, qc: &[f64; 3], qp: &[f64; 3]) -> f64 {
        // Pairwise sums: a 3-deep instead of a 6-deep dependency chain.
        (self.c[0] * qc[0] + self.c[1] * qc[1])
            + (self.c[2] * qc[2] + self.p[0] * qp[0])
            + (self.p[1] * qp[1] + self.p[2] * qp[2])
    }

    /// f_c += s c, f_p += s p.
    #[inline(always)]
    fn axpy(&self, s: f64, fc: &mut [f64; 3], fp: &mut [f64; 3]) {
        for k in 0..3 {
            fc[k] += s * self.c[k];
            fp[k] += s * self.p[k];
        }
    }
}

/// The springs of one planet: bearing radial and tangential (carrier block), sun mesh, ring mesh.
#[derive(Debug, Clone, Copy, Default)]
struct PlanetSprings {
    radial: BlockSpring,
    tangential: BlockSpring,
    sun: BlockSpring,
    ring: BlockSpring,
}

#[inline(always)]
fn block(q: &[f64], member: usize) -> [f64; 3] {
    let b = &q[dof(member, 0)..dof(member, 0) + 3];
    [b[0], b[1], b[2]]
}

/// The first-order system y' = f(t, y) of the planetary model (see the module doc).
#[derive(Debug, Clone)]
pub struct PlanetarySystem {
    n: usize,
    minv: Vec<f64>,
    support: Vec<f64>,
    centripetal: Vec<f64>,
    gyro: Vec<(usize, usize, f64)>,
    bearings: Vec<Spring>,
    k_p: f64,
    meshes: Vec<Spring>,
    tables: Vec<Arc<MeshTable>>,
    offsets: Vec<f64>,
    cos_off: Vec<f64>,
    sin_off: Vec<f64>,
    seg: Vec<(f64, f64)>,
    /// Per mesh: number of contact classes c (pieces i and i + c alike), the frozen stiffness
    /// of each class and the own class of odd pieces (exponential integrator,
    /// [`frozen_classes`]).
    classes: Vec<(usize, Vec<f64>, Vec<usize>)>,
    /// The reduced modal model of the exponential integrator.
    modal: Arc<ModalModel>,
    /// Dense C, row-major (symmetric).
    damping: Vec<f64>,
    load: Vec<f64>,
    /// Rigid-body mode φ₀ and M φ₀ (φ₀ mass-normalised), if any.
    phi0: Option<(Vec<f64>, Vec<f64>)>,
    nominal: Nominal,
    e0: f64,
    /// Manufacturing errors as mesh displacement excitations (module doc): e_add,j = e_pos,j +
    /// a_j cos φ + b_j sin φ (m), φ = θ_s − θ_c + β the nominal direction of the sun's
    /// eccentricity; refreshed per evaluation by [`PlanetarySystem::fill_errors`], all zero
    /// (and never refreshed) without errors.
    e_add: Vec<f64>,
    e_pos: Vec<f64>,
    runout_ab: Vec<(f64, f64)>,
    runout_phase: f64,
    hvib_sun: f64,
    hvib_car: f64,
    hvib_static: f64,
    zs_over_2pi: f64,
    /// Per-planet springs in block form (time loop).
    planet_springs: Vec<PlanetSprings>,
    /// Acceleration per N·m of sun torque, M⁻¹ T (m/s² per N·m).
    load_acc: Vec<f64>,
    /// K_b,ii / m_i (1/s²).
    support_acc: Vec<f64>,
    /// K_Ω,ii / m_i (1 on x/y, 0 on u).
    centripetal_acc: Vec<f64>,
    /// M⁻¹ C, column-major (column k = M⁻¹ C e_k, zero-padded to `damping_stride`) (1/s).
    damping_acc: Vec<f64>,
    /// Column stride of `damping_acc`: n rounded up to a multiple of 4.
    damping_stride: usize,
    /// (i_x, i_y, 2m/m_x, 2m/m_y): (M⁻¹ G q̇)_x = −g_x ẏ, (M⁻¹ G q̇)_y = g_y ẋ.
    gyro_acc: Vec<(usize, usize, f64, f64)>,
    /// Force accumulator of the springs (N), length n.
    force: Vec<f64>,
    /// Use the AVX2 build of the RHS (x86-64 CPU feature detected at construction).
    avx2: bool,
    /// Use the fixed-size RHS for 3–6 planets (on by default; the tests switch it off to
    /// compare with the run-time sized form).
    fixed: bool,
    /// Carry one quadrature state per mesh after [q, q̇]: the mesh impulse J_j = ∫ F_j dt
    /// (N·s), J_j' = k_j δ_j (the anti-aliased mesh force is the second derivative of its
    /// integral K, below).
    impulse: bool,
    /// When not empty (and `impulse` is on), carry more quadrature states after the impulses:
    /// one per DOF, the displacement integral Q_d = ∫ (q_d − q_ref,d) dt (m·s) with q_ref these
    /// values (the initial displacement), then one per mesh, the impulse integral
    /// K_j = ∫ (J_j − F_ref,j t) dt (N·s²) with F_ref = `force_ref`. Their band-limited third
    /// and second derivatives are the anti-aliased acceleration and mesh force
    /// ([`crate::antialias`]).
    integral_ref: Vec<f64>,
    force_ref: Vec<f64>,
    /// Stiffness and deflection of each mesh at the last RHS call.
    k_last: Vec<f64>,
    d_last: Vec<f64>,
    rhs_calls: u64,
}

impl PlanetarySystem {
    /// Mesh coordinate h_nom(t) + h_vib,static common to all meshes before their offsets.
    #[inline]
    fn h_ref(&self, t: f64) -> f64 {
        self.nominal.rel(t) * self.zs_over_2pi + self.hvib_static
    }

    /// Next breakpoint (a stiffness jump of any mesh) strictly after t, in s.
    pub fn next_break(&self, t: f64) -> Option<f64> {
        let mut h = self.h_ref(t);
        for _ in 0..4 {
            let mut best = f64::INFINITY;
            for (j, tab) in self.tables.iter().enumerate() {
                if let Some(x) = tab.next_transition_after(h + self.offsets[j]) {
                    best = best.min(x - self.offsets[j]);
                }
            }
            if !best.is_finite() {
                return self.nominal.next_kink_after(t);
            }
            let tb = self
                .nominal
                .time_at_rel((best - self.hvib_static) / self.zs_over_2pi);
            if tb > t {
                return Some(match self.nominal.next_kink_after(t) {
                    Some(k) if k < tb => k,
                    _ => tb,
                });
            }
            h = best + 1e-9;
        }
        None
    }

    /// Number of RHS evaluations so far.
    pub fn rhs_calls(&self) -> u64 {
        self.rhs_calls
    }

    /// State dimension: 2 n, plus one mesh impulse per mesh when enabled, plus one
    /// displacement integral per DOF when those are enabled too.
    pub fn state_dim(&self) -> usize {
        if !self.impulse {
            return 2 * self.n;
        }
        2 * self.n + self.meshes.len() + self.integral_ref.len() + self.force_ref.len()
    }

    /// The quadrature rates from the last evaluation (when enabled): the mesh impulses
    /// J_j' = k_j δ_j into `dydt[2n..2n + nm]`, the displacement integrals
    /// Q_d' = q_d − q_ref,d after them and the impulse integrals K_j' = J_j − F_ref,j t last.
    #[inline(always)]
    fn write_quadrature_rates(&self, t: f64, y: &[f64], dydt: &mut [f64]) {
        if self.impulse {
            let (n, nm) = (self.n, self.meshes.len());
            let out = &mut dydt[2 * n..2 * n + nm];
            for ((o, k), d) in out.iter_mut().zip(&self.k_last).zip(&self.d_last) {
                *o = k * d;
            }
            let nq = self.integral_ref.len();
            let out = &mut dydt[2 * n + nm..2 * n + nm + nq];
            for ((o, q), r) in out.iter_mut().zip(&y[..nq]).zip(&self.integral_ref) {
                *o = q - r;
            }
            let nk = self.force_ref.len();
            let at = 2 * n + nm + nq;
            let out = &mut dydt[at..at + nk];
            for ((o, j), f) in out
                .iter_mut()
                .zip(&y[2 * n..2 * n + nk])
                .zip(&self.force_ref)
            {
                *o = j - f * t;
            }
        }
    }
}

/// The time- and rotation-dependent scalars of one RHS evaluation.
struct Drive {
    /// Carrier speed Ω_c (rad/s) and Ω_c².
    om: f64,
    om2: f64,
    /// Sun torque (N·m).
    torque: f64,
    /// Mesh coordinate h_nom + h_vib(q) and the reference h_nom + h_vib,static (mesh cycles).
    h_true: f64,
    h_ref: f64,
    /// sin, cos of 2π h_true (transmission-error phase).
    s2: f64,
    c2: f64,
}

impl PlanetarySystem {
    /// [`Drive`] at time t and displacement q (module doc: mesh coordinate, Eq. 20b).
    #[inline(always)]
    fn drive(&self, t: f64, q: &[f64]) -> Drive {
        let om = self.nominal.omega_c(t);
        let hn = self.nominal.rel(t) * self.zs_over_2pi;
        let hvib = self.zs_over_2pi
            * (self.hvib_sun * q[dof(SUN, 2)] - self.hvib_car * q[dof(CARRIER, 2)]);
        let h_true = hn + hvib;
        let (s2, c2) = sin_cos_cycles(h_true);
        Drive {
            om,
            om2: om * om,
            torque: self.nominal.torque(t),
            h_true,
            h_ref: hn + self.hvib_static,
            s2,
            c2,
        }
    }

    /// The manufacturing-error excitations e_add,j at t (field doc); nothing to do without
    /// run-out (the constant part is set once).
    #[inline(always)]
    fn fill_errors(&mut self, t: f64) {
        if self.runout_ab.is_empty() {
            return;
        }
        let (s, c) = trig::sin_cos(self.nominal.rel(t) + self.runout_phase);
        for ((e, p), (a, b)) in self.e_add.iter_mut().zip(&self.e_pos).zip(&self.runout_ab) {
            *e = p + a * c + b * s;
        }
    }

    /// Only the mesh stiffnesses of an RHS evaluation at (t, q), into `k_last` (same lookups,
    /// same numbers); for outputs that need nothing else.
    fn mesh_stiffness_at(&mut self, t: f64, q: &[f64]) {
        let d = self.drive(t, q);
        for j in 0..self.k_last.len() {
            self.k_last[j] = self.mesh_k(j, d.h_ref, d.h_true);
        }
    }

    /// Stiffness of mesh j at the true coordinate `h_true + offset_j`, clamped into the smooth
    /// piece selected by `h_ref + offset_j` (module doc).
    #[inline(always)]
    fn mesh_k(&mut self, j: usize, h_ref: f64, h_true: f64) -> f64 {
        let off = self.offsets[j];
        let hr = h_ref + off;
        let (lo, hi) = self.seg[j];
        if !(hr >= lo && hr < hi) {
            self.seg[j] = segment(&self.tables[j], hr);
        }
        let (lo, hi) = self.seg[j];
        let hl = (h_true + off).clamp(lo + PIECE_MARGIN, hi - PIECE_MARGIN);
        self.tables[j].eval(hl)
    }

    /// The right-hand side written directly from the generic sparse springs (6 indexed entries
    /// each), dense C and the final M⁻¹ scaling: the reference the block-form [`OdeSystem::rhs`]
    /// is tested against (and slower: ≈2× on chen2013).
    pub fn rhs_reference(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        let n = self.n;
        let (q, v) = y.split_at(n);
        let (dq, f) = dydt.split_at_mut(n);
        dq.copy_from_slice(v);
        let om = self.nominal.omega_c(t);
        let om2 = om * om;
        let torque = self.nominal.torque(t);
        for ((((fi, l), c), k), qi) in f
            .iter_mut()
            .zip(&self.load)
            .zip(&self.centripetal)
            .zip(&self.support)
            .zip(q)
        {
            *fi = l * torque + (om2 * c - k) * qi;
        }
        for b in &self.bearings {
            let d = b.dot(q);
            b.axpy(-self.k_p * d, f);
        }
        // Mesh coordinates.
        let hn = self.nominal.rel(t) * self.zs_over_2pi;
        let hvib = self.zs_over_2pi
            * (self.hvib_sun * q[dof(SUN, 2)] - self.hvib_car * q[dof(CARRIER, 2)]);
        let h_true = hn + hvib;
        let h_ref = hn + self.hvib_static;
        let (s2, c2) = sin_cos_cycles(h_true);
        self.fill_errors(t);
        for j in 0..self.meshes.len() {
            let off = self.offsets[j];
            let hr = h_ref + off;
            let (lo, hi) = self.seg[j];
            if !(hr >= lo && hr < hi) {
                self.seg[j] = segment(&self.tables[j], hr);
            }
            let (lo, hi) = self.seg[j];
            let hl = (h_true + off).clamp(lo + PIECE_MARGIN, hi - PIECE_MARGIN);
            let k = self.tables[j].eval(hl);
            let e = self.e0 * (c2 * self.cos_off[j] - s2 * self.sin_off[j]) + self.e_add[j];
            let mesh = &self.meshes[j];
            let d = mesh.dot(q) - e;
            mesh.axpy(-k * d, f);
            self.k_last[j] = k;
            self.d_last[j] = d;
        }
        // Modal damping (dense, symmetric: column k = row k).
        for (col, &vk) in self.damping.chunks_exact(n).zip(v.iter()) {
            for (fi, c) in f.iter_mut().zip(col) {
                *fi -= c * vk;
            }
        }
        // Gyroscopic −Ω G q̇: (G q̇)_x = −2m ẏ, (G q̇)_y = 2m ẋ.
        for &(ix, iy, m2) in &self.gyro {
            f[ix] += om * m2 * v[iy];
            f[iy] -= om * m2 * v[ix];
        }
        for (fi, mi) in f.iter_mut().zip(&self.minv) {
            *fi *= mi;
        }
        if let Some((phi, mphi)) = &self.phi0 {
            let a: f64 = mphi.iter().zip(f.iter()).map(|(m, x)| m * x).sum();
            for (fi, p) in f.iter_mut().zip(phi) {
                *fi -= a * p;
            }
        }
        self.write_quadrature_rates(t, y, dydt);
    }
}

impl OdeSystem for PlanetarySystem {
    fn dim(&self) -> usize {
        self.state_dim()
    }

    /// Block form of the module-doc equation (see `PlanetarySystem::rhs_block`); on x86-64
    /// CPUs with AVX2 the same code is compiled for 4-wide vectors (chosen once at
    /// construction). Strict IEEE arithmetic in both (no FMA contraction), so both give the
    /// same numbers.
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only when the CPU reports AVX2 (see `prepare`).
            unsafe { self.rhs_avx2(t, y, dydt) };
            self.write_quadrature_rates(t, y, dydt);
            return;
        }
        self.rhs_dispatch(t, y, dydt);
        self.write_quadrature_rates(t, y, dydt);
    }
}

impl PlanetarySystem {
    /// [`PlanetarySystem::rhs_block`] compiled with AVX2 enabled.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn rhs_avx2(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        self.rhs_dispatch(t, y, dydt)
    }

    /// The fixed-size build [`PlanetarySystem::rhs_fixed`] for 3–6 planets, the run-time sized
    /// [`PlanetarySystem::rhs_block`] otherwise (or when `fixed` is off, for the tests).
    #[inline(always)]
    fn rhs_dispatch(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        if self.fixed {
            match self.planet_springs.len() {
                3 => return self.rhs_fixed::<3, 18, 20>(t, y, dydt),
                4 => return self.rhs_fixed::<4, 21, 24>(t, y, dydt),
                5 => return self.rhs_fixed::<5, 24, 24>(t, y, dydt),
                6 => return self.rhs_fixed::<6, 27, 28>(t, y, dydt),
                _ => {}
            }
        }
        self.rhs_block(t, y, dydt)
    }

    /// [`PlanetarySystem::rhs_block`] for a compile-time number of planets `NP`, `N` = 3(NP + 3)
    /// DOFs and damping column stride `S` (N rounded up to a multiple of 4): the same terms in
    /// the same order (identical numbers), but every per-DOF loop has a constant trip count and
    /// the accelerations are accumulated in one stack array, so the compiler unrolls the loops,
    /// keeps the damping accumulator in registers and calls no `memmove`.
    #[inline(always)]
    fn rhs_fixed<const NP: usize, const N: usize, const S: usize>(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &mut [f64],
    ) {
        debug_assert!(N == self.n && S == self.damping_stride && NP == self.planet_springs.len());
        self.rhs_calls += 1;
        let q: &[f64; N] = y[..N].try_into().expect("state of 2N");
        let v: &[f64; N] = y[N..2 * N].try_into().expect("state of 2N");
        let (dq, a_out) = dydt.split_at_mut(N);
        let dq: &mut [f64; N] = dq.try_into().expect("derivative of 2N");
        let a_out: &mut [f64; N] = (&mut a_out[..N]).try_into().expect("derivative of 2N");
        *dq = *v;
        let Drive {
            om,
            om2,
            torque,
            h_true,
            h_ref,
            s2,
            c2,
        } = self.drive(t, q);
        self.fill_errors(t);
        // Plain loops rather than `std::array::from_fn`, whose closure is compiled apart from
        // this function and so without its instruction set (the table's `floor` became a libm
        // call there).
        let (mut ks, mut kr) = ([0.0; NP], [0.0; NP]);
        for (p, k) in ks.iter_mut().enumerate() {
            *k = self.mesh_k(p, h_ref, h_true);
        }
        for (p, k) in kr.iter_mut().enumerate() {
            *k = self.mesh_k(NP + p, h_ref, h_true);
        }
        let qc = block(q, CARRIER);
        let qr = block(q, RING);
        let qs = block(q, SUN);
        let mut f = [0.0; N];
        let (mut fc, mut fr, mut fs) = ([0.0; 3], [0.0; 3], [0.0; 3]);
        let kp = self.k_p;
        let e0 = self.e0;
        let springs: &[PlanetSprings; NP] = self.planet_springs[..NP].try_into().expect("NP");
        let cos_off = &self.cos_off[..2 * NP];
        let sin_off = &self.sin_off[..2 * NP];
        let e_add = &self.e_add[..2 * NP];
        let k_last = &mut self.k_last[..2 * NP];
        let d_last = &mut self.d_last[..2 * NP];
        for p in 0..NP {
            let ps = &springs[p];
            let qp = block(q, 3 + p);
            let mut fp = [0.0; 3];
            let d = ps.radial.dot(&qc, &qp);
            ps.radial.axpy(-kp * d, &mut fc, &mut fp);
            let d = ps.tangential.dot(&qc, &qp);
            ps.tangential.axpy(-kp * d, &mut fc, &mut fp);
            let e = e0 * (c2 * cos_off[p] - s2 * sin_off[p]) + e_add[p];
            let d = ps.sun.dot(&qs, &qp) - e;
            ps.sun.axpy(-ks[p] * d, &mut fs, &mut fp);
            k_last[p] = ks[p];
            d_last[p] = d;
            let e = e0 * (c2 * cos_off[NP + p] - s2 * sin_off[NP + p]) + e_add[NP + p];
            let d = ps.ring.dot(&qr, &qp) - e;
            ps.ring.axpy(-kr[p] * d, &mut fr, &mut fp);
            k_last[NP + p] = kr[p];
            d_last[NP + p] = d;
            f[dof(3 + p, 0)..dof(3 + p, 0) + 3].copy_from_slice(&fp);
        }
        f[dof(CARRIER, 0)..dof(CARRIER, 0) + 3].copy_from_slice(&fc);
        f[dof(RING, 0)..dof(RING, 0) + 3].copy_from_slice(&fr);
        f[dof(SUN, 0)..dof(SUN, 0) + 3].copy_from_slice(&fs);
        // Diagonal terms and M⁻¹, into the padded accumulator.
        let minv: &[f64; N] = self.minv[..N].try_into().expect("N");
        let load: &[f64; N] = self.load_acc[..N].try_into().expect("N");
        let cen: &[f64; N] = self.centripetal_acc[..N].try_into().expect("N");
        let sup: &[f64; N] = self.support_acc[..N].try_into().expect("N");
        let mut acc = [0.0; S];
        for i in 0..N {
            acc[i] = minv[i] * f[i] + load[i] * torque + (om2 * cen[i] - sup[i]) * q[i];
        }
        // Modal damping −M⁻¹C q̇ (dense, column-major, columns padded to S with zeros).
        damp_padded::<N, S>(&mut acc, &self.damping_acc, v);
        // Gyroscopic −Ω M⁻¹G q̇.
        for &(ix, iy, gx, gy) in &self.gyro_acc {
            acc[ix] += om * gx * v[iy];
            acc[iy] -= om * gy * v[ix];
        }
        if let Some((phi, mphi)) = &self.phi0 {
            let phi: &[f64; N] = phi[..N].try_into().expect("N");
            let mphi: &[f64; N] = mphi[..N].try_into().expect("N");
            let s = dot_lanes(mphi, &acc[..N]);
            for i in 0..N {
                acc[i] -= s * phi[i];
            }
        }
        a_out.copy_from_slice(&acc[..N]);
    }

    /// Block form of the module-doc equation, accelerations directly:
    /// q̈ = M⁻¹(T + Σ springs) + (Ω_c² K_Ω − K_b) M⁻¹ q − M⁻¹C q̇ − Ω_c M⁻¹G q̇, then the
    /// rigid-body projection. Same terms as
    /// [`PlanetarySystem::rhs_reference`] (tested equal to rounding).
    #[inline(always)]
    fn rhs_block(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        self.rhs_calls += 1;
        let n = self.n;
        let np = self.planet_springs.len();
        let (q, v) = y.split_at(n);
        let (dq, a) = dydt.split_at_mut(n);
        let (q, v, a) = (&q[..n], &v[..n], &mut a[..n]);
        dq.copy_from_slice(v);
        let Drive {
            om,
            om2,
            torque,
            h_true,
            h_ref,
            s2,
            c2,
        } = self.drive(t, q);
        self.fill_errors(t);
        // Mesh stiffnesses first (independent table lookups), then the springs planet by
        // planet on 3-blocks, borrowing the spring data in place (no copies).
        for j in 0..2 * np {
            let k = self.mesh_k(j, h_ref, h_true);
            self.k_last[j] = k;
        }
        let qc = block(q, CARRIER);
        let qr = block(q, RING);
        let qs = block(q, SUN);
        let (mut fc, mut fr, mut fs) = ([0.0; 3], [0.0; 3], [0.0; 3]);
        let kp = self.k_p;
        let e0 = self.e0;
        let (k_last, d_last) = (&self.k_last[..2 * np], &mut self.d_last[..2 * np]);
        let (cos_off, sin_off) = (&self.cos_off[..2 * np], &self.sin_off[..2 * np]);
        let e_add = &self.e_add[..2 * np];
        for (p, ps) in self.planet_springs.iter().enumerate() {
            let qp = block(q, 3 + p);
            let mut fp = [0.0; 3];
            let d = ps.radial.dot(&qc, &qp);
            ps.radial.axpy(-kp * d, &mut fc, &mut fp);
            let d = ps.tangential.dot(&qc, &qp);
            ps.tangential.axpy(-kp * d, &mut fc, &mut fp);
            let j = p;
            let e = e0 * (c2 * cos_off[j] - s2 * sin_off[j]) + e_add[j];
            let d = ps.sun.dot(&qs, &qp) - e;
            ps.sun.axpy(-k_last[j] * d, &mut fs, &mut fp);
            d_last[j] = d;
            let j = np + p;
            let e = e0 * (c2 * cos_off[j] - s2 * sin_off[j]) + e_add[j];
            let d = ps.ring.dot(&qr, &qp) - e;
            ps.ring.axpy(-k_last[j] * d, &mut fr, &mut fp);
            d_last[j] = d;
            self.force[dof(3 + p, 0)..dof(3 + p, 0) + 3].copy_from_slice(&fp);
        }
        self.force[dof(CARRIER, 0)..dof(CARRIER, 0) + 3].copy_from_slice(&fc);
        self.force[dof(RING, 0)..dof(RING, 0) + 3].copy_from_slice(&fr);
        self.force[dof(SUN, 0)..dof(SUN, 0) + 3].copy_from_slice(&fs);
        // Diagonal terms and M⁻¹.
        for (((((ai, &f), &mi), &l), (&c, &k)), &qi) in a
            .iter_mut()
            .zip(&self.force[..n])
            .zip(&self.minv[..n])
            .zip(&self.load_acc[..n])
            .zip(self.centripetal_acc[..n].iter().zip(&self.support_acc[..n]))
            .zip(q)
        {
            *ai = mi * f + l * torque + (om2 * c - k) * qi;
        }
        // Modal damping −M⁻¹C q̇ (dense, column-major, columns padded to `damping_stride`).
        match self.damping_stride {
            20 => damp_fixed::<20>(a, &self.damping_acc, v),
            24 => damp_fixed::<24>(a, &self.damping_acc, v),
            28 => damp_fixed::<28>(a, &self.damping_acc, v),
            32 => damp_fixed::<32>(a, &self.damping_acc, v),
            stride => {
                for (col, &vk) in self.damping_acc.chunks_exact(stride).zip(v) {
                    for (ai, &c) in a.iter_mut().zip(col) {
                        *ai -= c * vk;
                    }
                }
            }
        }
        // Gyroscopic −Ω M⁻¹G q̇.
        for &(ix, iy, gx, gy) in &self.gyro_acc {
            a[ix] += om * gx * v[iy];
            a[iy] -= om * gy * v[ix];
        }
        if let Some((phi, mphi)) = &self.phi0 {
            let s = dot_lanes(mphi, a);
            for (ai, p) in a.iter_mut().zip(phi) {
                *ai -= s * p;
            }
        }
    }
}

/// A prepared simulation: the system, its initial state and tolerances.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The ODE system.
    pub system: PlanetarySystem,
    /// Initial state [q_static, 0].
    pub y0: Vec<f64>,
    /// Absolute tolerances per state component.
    pub atol: Vec<f64>,
    /// Static deflection under mean stiffness and mean torque (m).
    pub q_static: Vec<f64>,
    /// DOF names.
    pub dof_names: Vec<String>,
    /// Mesh names.
    pub mesh_names: Vec<String>,
    /// Planet angles ψ_n.
    pub planet_angles: Vec<f64>,
    /// r_s, r_c.
    radii: (f64, f64),
}

/// Build the system for one run: `sun_planet[n]`, `ring_planet[n]` are the stiffness tables of
/// planet n's meshes (mesh-cycle convention of [`MeshTable`]).
pub fn prepare(
    gb: &Gearbox,
    sun_planet: &[Arc<MeshTable>],
    ring_planet: &[Arc<MeshTable>],
    op: &Operating,
    sim: &Simulation,
) -> Result<Prepared> {
    let np = gb.planets;
    if sun_planet.len() != np || ring_planet.len() != np {
        return Err(Error::input(
            "tables",
            format!(
                "need one sun–planet and one ring–planet table per planet ({np}), got {} and {}",
                sun_planet.len(),
                ring_planet.len()
            ),
        ));
    }
    // Modal basis, damping and static deflection from the healthy-mean system (a crack does not
    // change the modes used for damping).
    let ksp = sun_planet.iter().map(|t| t.healthy_mean()).sum::<f64>() / np as f64;
    let krp = ring_planet.iter().map(|t| t.healthy_mean()).sum::<f64>() / np as f64;
    let model = crate::model::PlanetaryModel::new(gb, ksp, krp)?;
    let basis = modal_basis(&model)?;
    let n = model.ndof;
    if basis.rigid > 1 {
        return Err(Error::input(
            "gearbox.*.torsional_n_per_m",
            format!(
                "the model has {} rigid-body modes; hold the ring (ring.torsional_n_per_m > 0) or \
                 the carrier so that at most one remains",
                basis.rigid
            ),
        ));
    }
    let phasing = mesh_phasing(gb)?;
    let offsets = phasing.offsets();
    let nominal = Nominal::new(gb, op, sim)?;
    let r_s = model.radius[SUN];
    let r_c = model.radius[CARRIER];
    // Load per N·m of sun torque, balanced on the carrier (or the ring) against φ₀.
    let mut load = vec![0.0; n];
    load[dof(SUN, 2)] = 1.0 / r_s;
    let phi0 = if basis.rigid == 1 {
        let phi: Vec<f64> = basis.phi.column(0).iter().cloned().collect();
        let peak = phi.iter().map(|x| x.abs()).fold(0.0, f64::max);
        let bal = if phi[dof(CARRIER, 2)].abs() > 1e-6 * peak {
            dof(CARRIER, 2)
        } else {
            dof(RING, 2)
        };
        load[bal] = -phi[dof(SUN, 2)] * load[dof(SUN, 2)] / phi[bal];
        let mphi: Vec<f64> = phi.iter().zip(&model.mass).map(|(p, m)| p * m).collect();
        Some((phi, mphi))
    } else {
        None
    };
    // Manufacturing errors as mesh displacement excitations: a pin displaced by Δ (planet
    // coordinates taken from the actual pin) or an eccentric sun (sun coordinates at its
    // bearing) shifts mesh j's deflection by v_j·Δq, so e_add,j = −v_j·Δq.
    let mesh_v: Vec<Vec<f64>> = model
        .meshes
        .iter()
        .map(|m| m.v.dense(n).iter().cloned().collect())
        .collect();
    let mut dq_pin = vec![0.0; n];
    for (p, e) in gb.planet_position_error.iter().enumerate() {
        dq_pin[dof(3 + p, 0)] = e[1]; // radial, ζ
        dq_pin[dof(3 + p, 1)] = e[0]; // tangential, η
    }
    let e_pos: Vec<f64> = mesh_v
        .iter()
        .map(|v| -v.iter().zip(&dq_pin).map(|(a, b)| a * b).sum::<f64>())
        .collect();
    let runout_ab: Vec<(f64, f64)> = if gb.sun_runout != 0.0 {
        mesh_v
            .iter()
            .map(|v| {
                (
                    -gb.sun_runout * v[dof(SUN, 0)],
                    -gb.sun_runout * v[dof(SUN, 1)],
                )
            })
            .collect()
    } else {
        Vec::new()
    };
    // Their mean static load Σ_j k̄_j e_pos,j v_j (the run-out averages out).
    let mut err_load = vec![0.0; n];
    for (j, v) in mesh_v.iter().enumerate() {
        let kbar = if j < np { ksp } else { krp };
        for (l, vi) in err_load.iter_mut().zip(v) {
            *l += kbar * e_pos[j] * vi;
        }
    }
    // Static deflection over the elastic modes.
    let mut q_static = vec![0.0; n];
    for i in basis.rigid..n {
        let col = basis.phi.column(i);
        let gi: f64 = (0..n)
            .map(|r| col[r] * (load[r] * op.torque_nm + err_load[r]))
            .sum();
        let c = gi / (basis.omega[i] * basis.omega[i]);
        for r in 0..n {
            q_static[r] += c * col[r];
        }
    }
    // Modal damping.
    let zeta = gb.damping_ratio;
    let mut damping = vec![0.0; n * n];
    for i in basis.rigid..n {
        let col = basis.phi.column(i);
        let c = 2.0 * zeta * basis.omega[i];
        for a in 0..n {
            let ma = model.mass[a] * col[a] * c;
            for b in 0..n {
                damping[a * n + b] += ma * col[b] * model.mass[b];
            }
        }
    }
    let zs_over_2pi = gb.sun.teeth as f64 / TWO_PI;
    let hvib_static = zs_over_2pi * (q_static[dof(SUN, 2)] / r_s - q_static[dof(CARRIER, 2)] / r_c);
    let tables: Vec<Arc<MeshTable>> = sun_planet.iter().chain(ring_planet).cloned().collect();
    let nm = tables.len();
    let minv: Vec<f64> = model.mass.iter().map(|m| 1.0 / m).collect();
    let mut planet_springs = Vec::with_capacity(np);
    for p in 0..np {
        planet_springs.push(PlanetSprings {
            radial: BlockSpring::from_spring(&model.bearings[2 * p], CARRIER, p)?,
            tangential: BlockSpring::from_spring(&model.bearings[2 * p + 1], CARRIER, p)?,
            sun: BlockSpring::from_spring(&model.meshes[p].v, SUN, p)?,
            ring: BlockSpring::from_spring(&model.meshes[np + p].v, RING, p)?,
        });
    }
    // Columns padded to a multiple of 4 (one AVX vector) with zeros.
    let damping_stride = n.div_ceil(4) * 4;
    let mut damping_acc = vec![0.0; damping_stride * n];
    for k in 0..n {
        for i in 0..n {
            damping_acc[k * damping_stride + i] = damping[i * n + k] * minv[i];
        }
    }
    let classes: Vec<(usize, Vec<f64>, Vec<usize>)> =
        tables.iter().map(|t| frozen_classes(t)).collect();
    let modal = modal_model(
        &model,
        &basis,
        &load,
        (ksp, krp),
        zeta,
        &nominal,
        (r_s, r_c),
        zs_over_2pi,
    )?;
    let system = PlanetarySystem {
        planet_springs,
        load_acc: load.iter().zip(&minv).map(|(l, m)| l * m).collect(),
        support_acc: model
            .support
            .iter()
            .zip(&minv)
            .map(|(k, m)| k * m)
            .collect(),
        centripetal_acc: model
            .centripetal
            .iter()
            .zip(&minv)
            .map(|(c, m)| c * m)
            .collect(),
        damping_acc,
        damping_stride,
        gyro_acc: model
            .gyro
            .iter()
            .map(|&(ix, iy, m2)| (ix, iy, m2 * minv[ix], m2 * minv[iy]))
            .collect(),
        force: vec![0.0; n],
        avx2: cpu_has_avx2(),
        fixed: true,
        impulse: false,
        integral_ref: Vec::new(),
        force_ref: Vec::new(),
        n,
        minv,
        support: model.support.clone(),
        centripetal: model.centripetal.clone(),
        gyro: model.gyro.clone(),
        bearings: model.bearings.clone(),
        k_p: model.k_p,
        meshes: model.meshes.iter().map(|m| m.v).collect(),
        cos_off: offsets.iter().map(|o| (TWO_PI * o).cos()).collect(),
        sin_off: offsets.iter().map(|o| (TWO_PI * o).sin()).collect(),
        offsets,
        seg: vec![(f64::NAN, f64::NAN); nm],
        tables,
        damping,
        load,
        phi0,
        nominal,
        e0: gb.transmission_error,
        e_add: e_pos.clone(),
        e_pos,
        runout_ab,
        runout_phase: gb.sun_runout_phase,
        hvib_sun: 1.0 / r_s,
        hvib_car: 1.0 / r_c,
        hvib_static,
        zs_over_2pi,
        k_last: vec![0.0; nm],
        d_last: vec![0.0; nm],
        rhs_calls: 0,
        classes,
        modal: Arc::new(modal),
    };
    // Tolerances: displacement scale per DOF from the static deflection (floored at 10 % of the
    // largest and at the transmission-error amplitude), velocity scale = that × ω_max (the top mode:
    // displacement and velocity errors of the stiffest mode are then weighted alike).
    let qmax = q_static
        .iter()
        .map(|x| x.abs())
        .fold(gb.transmission_error, f64::max)
        .max(1e-9);
    let w1 = basis.omega[n - 1].max(1.0);
    let mut atol = vec![0.0; 2 * n];
    for i in 0..n {
        let d = q_static[i].abs().max(0.1 * qmax);
        atol[i] = d;
        atol[n + i] = d * w1;
    }
    let mut y0 = vec![0.0; 2 * n];
    y0[..n].copy_from_slice(&q_static);
    Ok(Prepared {
        system,
        y0,
        atol,
        q_static,
        dof_names: model.dof_names.clone(),
        mesh_names: model.mesh_names(),
        planet_angles: gb.planet_angles.clone(),
        radii: (r_s, r_c),
    })
}

/// Simulate one run with explicit per-planet tables (see [`prepare`]).
pub fn simulate_with_tables(
    gb: &Gearbox,
    sun_planet: &[Arc<MeshTable>],
    ring_planet: &[Arc<MeshTable>],
    op: &Operating,
    sim: &Simulation,
) -> Result<SimResult> {
    let prep = prepare(gb, sun_planet, ring_planet, op, sim)?;
    run(prep, gb, op, sim, None).map(|(r, _)| r)
}

/// The band-limited path's run: [`simulate`] on a fine (oversampled) grid that also returns,
/// as quadrature states of the same integration (outside DOPRI5's error control, so the steps
/// are those of [`simulate`]), the integrals from which [`crate::antialias`] and
/// [`crate::periodic`] derive every band-limited series: for every DOF with a wanted
/// displacement, velocity or acceleration Q_d(t) = ∫₀ᵗ (q_d − q_d(0)) dt (m·s), and for every
/// mesh K_j(t) = ∫₀ᵗ (J_j − F_ref,j s) ds (N·s²) of the mesh impulse J_j = ∫₀ᵗ F_j dt (N·s)
/// ([`FineRun`]). The acceleration and the mesh force jump at every contact change; Q is C³
/// and K C² there, so their samples fold far less of the contact-change spectrum into the
/// band than point samples of q or of the force would. The impulses J are states (K' = J)
/// but are not returned.
///
/// Because this path exists for callers that derive every series themselves, the returned
/// `SimResult` holds point displacements of the sun and carrier rotations only (for the
/// angles), no velocities, accelerations or forces; `mesh_stiffness` holds the samples
/// `stiffness.first + m·stiffness.stride` of the grid only (m = 0, 1, …; the ones a
/// decimating caller keeps), each the same number as in [`simulate`]. Evaluating the stiffness
/// at every sample of the oversampled grid, only to discard three of four, cost 1.7 % of the
/// instructions of a band-limited run (callgrind, `gearsynth simulate` of chen2013 for 0.2 s:
/// 753 M → 740 M; the files are identical).
///
/// `outputs` (all when `None`) names the band-limited series the caller will derive: only the
/// DOFs they need carry a Q_d, and the integrator is told so
/// ([`crate::integrate::Integrator::select_outputs`],
/// [`crate::integrate::Integrator::select_integrals`]).
pub fn simulate_fine(
    gb: &Gearbox,
    tables: &FaultTables,
    op: &Operating,
    sim: &Simulation,
    stiffness: StiffnessSamples,
    outputs: Option<&OutputSet>,
) -> Result<FineRun> {
    let every = StiffnessSamples::EVERY;
    simulate_fine_sampled(gb, tables, op, sim, stiffness, every, outputs)
}

/// [`simulate_fine`] with the carrier and sun angles, like the stiffness, only at the samples
/// `angles.first + m·angles.stride` of the grid (m = 0, 1, …; `carrier_angle` and `sun_angle`
/// of the returned `SimResult` hold those, so its `len()` counts them): each the same number as
/// at that sample of a full record. A decimating caller keeps one sample in R; computing the
/// angles at the other R − 1 (the speed profile's closed form, with a sine under a sinusoidal
/// speed) cost 0.5 % of benchmark-v1's instructions (callgrind, `runs = 4`, one thread:
/// 2.8927e10 → 2.8780e10; the files are identical). The length of the oversampled record is
/// that of its integral series.
pub fn simulate_fine_sampled(
    gb: &Gearbox,
    tables: &FaultTables,
    op: &Operating,
    sim: &Simulation,
    stiffness: StiffnessSamples,
    angles: StiffnessSamples,
    outputs: Option<&OutputSet>,
) -> Result<FineRun> {
    let prep = prepare(gb, &tables.sun_planet, &tables.ring_planet, op, sim)?;
    let band = Band {
        stiffness,
        angles,
        outputs,
    };
    let (sim, fine) = run(prep, gb, op, sim, Some(band))?;
    let fine = fine.unwrap_or_default();
    Ok(FineRun {
        sim,
        integral: fine.integral,
        impulse_integral: fine.impulse_integral,
        force_ref: fine.force_ref,
        integral_ref: fine.integral_ref,
    })
}

/// What [`simulate_fine`] returns.
#[derive(Debug, Clone)]
pub struct FineRun {
    /// The run on the oversampled grid (see [`simulate_fine`] for what it holds).
    pub sim: SimResult,
    /// Displacement integrals Q_d (m·s) per DOF in `dof_names` order: filled for the DOFs
    /// with a wanted series, empty otherwise.
    pub integral: Vec<Vec<f64>>,
    /// Impulse integrals K_j = ∫₀ᵗ (J_j − F_ref,j s) ds (N·s²) per mesh in `mesh_names` order
    /// (F_ref the mesh forces of the initial state): filled for the meshes with a wanted force
    /// series, empty otherwise.
    pub impulse_integral: Vec<Vec<f64>>,
    /// F_ref (N) per mesh: K_j'' = F_j − F_ref,j.
    pub force_ref: Vec<f64>,
    /// q(0) (m or rad·m) per DOF: Q_d' = q_d − q_d(0).
    pub integral_ref: Vec<f64>,
}

/// The quadrature series of a band-limited [`run`].
#[derive(Debug, Clone, Default)]
struct Fine {
    integral: Vec<Vec<f64>>,
    impulse_integral: Vec<Vec<f64>>,
    force_ref: Vec<f64>,
    integral_ref: Vec<f64>,
}

/// The band-limited path's requests to [`run`].
#[derive(Debug, Clone, Copy)]
struct Band<'a> {
    stiffness: StiffnessSamples,
    angles: StiffnessSamples,
    outputs: Option<&'a OutputSet>,
}

/// Which output samples of [`simulate_fine`] get a mesh-stiffness value (and, in
/// [`simulate_fine_sampled`], an angle): `first`, `first + stride`, `first + 2·stride`, …
/// (none when `first` is past the last sample).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StiffnessSamples {
    /// First sample.
    pub first: usize,
    /// Distance between samples (≥ 1).
    pub stride: usize,
}

impl StiffnessSamples {
    /// Every sample.
    pub const EVERY: Self = Self {
        first: 0,
        stride: 1,
    };

    /// The position m of grid sample i among the selected ones, if it is one of them
    /// (stride ≥ 1).
    #[inline]
    fn index(self, i: usize) -> Option<usize> {
        (i >= self.first && (i - self.first) % self.stride == 0)
            .then(|| (i - self.first) / self.stride)
    }

    /// How many of `n` grid samples are selected (stride ≥ 1).
    fn count(self, n: usize) -> usize {
        if self.first < n {
            (n - 1 - self.first) / self.stride + 1
        } else {
            0
        }
    }
}

/// Simulate one run (contract of the brief): `tables` from [`crate::stiffness::fault_tables`].
///
/// State, model and numerics as in the module doc; output on the uniform grid of `sim` after
/// `sim.settle_s`. Errors: `Error::Input` for inconsistent inputs, `Error::Numerical` naming
/// the case when the integration fails or diverges.
pub fn simulate(
    gb: &Gearbox,
    tables: &FaultTables,
    op: &Operating,
    sim: &Simulation,
) -> Result<SimResult> {
    simulate_with_tables(gb, &tables.sun_planet, &tables.ring_planet, op, sim)
}

/// [`simulate`] with the tables of `fault` (`None` = healthy) built (and cached) on the way.
pub fn simulate_fault(
    gb: &Gearbox,
    fault: Option<&crate::config::Fault>,
    op: &Operating,
    sim: &Simulation,
) -> Result<SimResult> {
    let tables = crate::stiffness::fault_tables(gb, fault)?;
    simulate(gb, &tables, op, sim)
}

/// Contact classes of one mesh table for the exponential integrator: pieces i and i + c of the
/// period are alike (c = jumps per mesh cycle, 2 for a contact ratio between 1 and 2: the double-
/// and the single-pair zone), and the frozen stiffness of a class is the median over its
/// pieces of the stiffness at the piece midpoint (N/m), the healthy value when a crack changes
/// a few teeth only. A piece more than 1 % off its class (a cracked tooth in contact) is a class
/// of its own, frozen at its own midpoint value (third element: the own class of each piece, or
/// `usize::MAX`). A table without jumps has one class, its mean over 64 points.
pub fn frozen_classes(table: &MeshTable) -> (usize, Vec<f64>, Vec<usize>) {
    let tr = table.transitions();
    let p = table.period_cycles() as f64;
    if tr.is_empty() {
        let v = (0..64)
            .map(|i| table.eval((i as f64 + 0.5) / 64.0 * p))
            .sum::<f64>()
            / 64.0;
        return (1, vec![v], Vec::new());
    }
    let np = tr.len();
    let per = table.period_cycles() as usize;
    let c = if np % per == 0 { np / per } else { np };
    let mut vals = vec![Vec::new(); c];
    for i in 0..np {
        let lo = tr[i];
        let hi = if i + 1 < np { tr[i + 1] } else { tr[0] + p };
        vals[i % c].push(table.eval(0.5 * (lo + hi)));
    }
    let mut med: Vec<f64> = vals
        .iter()
        .map(|v| {
            let mut v = v.clone();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        })
        .collect();
    // A piece more than 1 % off its class (a cracked tooth in contact) is a class of its own,
    // frozen at its own midpoint: the implicit input then carries only the within-piece
    // variation (a large frozen deviation costs accuracy: measured 2 % in-band on Crack2 H).
    let mut own = vec![usize::MAX; np];
    for i in 0..np {
        let lo = tr[i];
        let hi = if i + 1 < np { tr[i + 1] } else { tr[0] + p };
        let v = table.eval(0.5 * (lo + hi));
        if (v - med[i % c]).abs() > 0.01 * med[i % c] {
            own[i] = med.len();
            med.push(v);
        }
    }
    (c, med, own)
}

/// The reduced modal model of the exponential integrator ([`crate::expint`] module doc): the
/// elastic modes Φ of the mean-stiffness system (mass-normalised), ω, modal damping 2ζω,
/// mesh vectors w_j = Φᵀ v_j, Φᵀ(load), Ĝ = ΦᵀGΦ, K̂_Ω = ΦᵀK_ΩΦ and the h_vib row
/// Z_s/2π (Φ_sun,u/r_s − Φ_carrier,u/r_c). The reference speed Ω_r is the middle of the carrier
/// speed range of the profile.
#[allow(clippy::too_many_arguments)]
fn modal_model(
    model: &crate::model::PlanetaryModel,
    basis: &crate::model::ModalBasis,
    load: &[f64],
    (ksp, krp): (f64, f64),
    zeta: f64,
    nominal: &Nominal,
    (r_s, r_c): (f64, f64),
    zs_over_2pi: f64,
) -> Result<ModalModel> {
    let n = model.ndof;
    let r0 = basis.rigid;
    let m = n - r0;
    let nm = model.meshes.len();
    let phi: Vec<f64> = (0..n)
        .flat_map(|d| (0..m).map(move |k| (d, k)))
        .map(|(d, k)| basis.phi[(d, r0 + k)])
        .collect();
    let proj = |v: &[f64]| -> Vec<f64> {
        (0..m)
            .map(|k| (0..n).map(|d| phi[d * m + k] * v[d]).sum())
            .collect()
    };
    let mut w = Vec::with_capacity(nm * m);
    for mesh in &model.meshes {
        let v: Vec<f64> = mesh.v.dense(n).iter().cloned().collect();
        w.extend(proj(&v));
    }
    let g = model.gyroscopic_matrix();
    let mut gyro = vec![0.0; m * m];
    let mut centripetal = vec![0.0; m * m];
    for i in 0..m {
        for k in 0..m {
            let (mut sg, mut sc) = (0.0, 0.0);
            for a in 0..n {
                let pa = phi[a * m + i];
                sc += pa * model.centripetal[a] * phi[a * m + k];
                for b in 0..n {
                    let gab = g[(a, b)];
                    if gab != 0.0 {
                        sg += pa * gab * phi[b * m + k];
                    }
                }
            }
            gyro[i * m + k] = sg;
            centripetal[i * m + k] = sc;
        }
    }
    let hvib = (0..m)
        .map(|k| {
            zs_over_2pi * (phi[dof(SUN, 2) * m + k] / r_s - phi[dof(CARRIER, 2) * m + k] / r_c)
        })
        .collect();
    let omega: Vec<f64> = basis.omega[r0..].to_vec();
    let (wmin, wmax) = nominal.prof.speed_bounds();
    let omega_ref = 0.5 * (wmin + wmax) * nominal.ratio_c;
    let constant_speed = nominal.prof.kind() == SpeedProfileKind::Constant || wmin == wmax;
    if !phi.iter().all(|v| v.is_finite()) {
        return Err(Error::Numerical("simulate: non-finite modal basis".into()));
    }
    let load = proj(load);
    Ok(ModalModel {
        ndof: n,
        modes: m,
        meshes: nm,
        phi,
        mass: model.mass.clone(),
        damping: omega.iter().map(|w| 2.0 * zeta * w).collect(),
        omega,
        w,
        k_mean: (0..nm)
            .map(|j| if j < nm / 2 { ksp } else { krp })
            .collect(),
        load,
        gyro,
        centripetal,
        pairs: model
            .gyro
            .iter()
            .map(|&(x, y, _)| (x, y, model.centripetal[x]))
            .collect(),
        hvib,
        omega_ref,
        constant_speed,
    })
}

impl Breakpoints for PlanetarySystem {
    fn next_break(&self, t: f64) -> Option<f64> {
        PlanetarySystem::next_break(self, t)
    }
}

impl ContactSystem for PlanetarySystem {
    fn modal(&self) -> &ModalModel {
        &self.modal
    }

    fn next_break(&self, t: f64) -> Option<f64> {
        PlanetarySystem::next_break(self, t)
    }

    /// Pieces by the reference coordinate h_ref(t) + γ_j (as the DOPRI5 right-hand side);
    /// class = piece index mod c ([`frozen_classes`]).
    fn select_contact(&mut self, t: f64, key: &mut [u16], k_frozen: &mut [f64]) {
        let h0 = self.h_ref(t);
        for j in 0..self.tables.len() {
            let hr = h0 + self.offsets[j];
            let tab = &self.tables[j];
            self.seg[j] = segment(tab, hr);
            let (c, ref vals, ref own) = self.classes[j];
            let tr = tab.transitions();
            let class = if tr.is_empty() {
                0
            } else {
                let p = tab.period_cycles() as f64;
                let x = hr - p * (hr / p).floor();
                let idx = tr.partition_point(|&v| v <= x);
                let piece = if idx == 0 { tr.len() - 1 } else { idx - 1 };
                if own[piece] != usize::MAX {
                    own[piece]
                } else {
                    piece % c
                }
            };
            key[j] = class as u16;
            k_frozen[j] = vals[class];
        }
    }

    /// k_j on the selected piece at the true coordinate h_nom + h_vib + γ_j (clamped into the
    /// piece, as `PlanetarySystem::mesh_k`) and e_j = e₀ cos 2π(h_true + γ_j). Inlined into
    /// the integrator's loop, so that it is compiled with the loop's instruction set (the
    /// table's `floor` is then one instruction instead of a libm call).
    #[inline(always)]
    fn mesh_state(&mut self, t: f64, h_vib: f64, k: &mut [f64], e: &mut [f64]) {
        let h_true = self.nominal.rel(t) * self.zs_over_2pi + h_vib;
        let (s2, c2) = sin_cos_cycles(h_true);
        self.fill_errors(t);
        for (((k, tab), &(lo, hi)), off) in k
            .iter_mut()
            .zip(&self.tables)
            .zip(&self.seg)
            .zip(&self.offsets)
        {
            let hl = (h_true + off).clamp(lo + PIECE_MARGIN, hi - PIECE_MARGIN);
            *k = tab.eval(hl);
        }
        // A loop of its own, so that it is a vector loop (the one above branches per mesh).
        let nm = e.len();
        let (cos_off, sin_off, e_add) =
            (&self.cos_off[..nm], &self.sin_off[..nm], &self.e_add[..nm]);
        for j in 0..nm {
            e[j] = self.e0 * (c2 * cos_off[j] - s2 * sin_off[j]) + e_add[j];
        }
    }

    fn omega_c(&self, t: f64) -> f64 {
        self.nominal.omega_c(t)
    }

    fn torque(&self, t: f64) -> f64 {
        self.nominal.torque(t)
    }
}

fn case_name(gb: &Gearbox, op: &Operating, sys: &PlanetarySystem) -> String {
    let periods: Vec<String> = sys
        .tables
        .iter()
        .map(|t| t.period_cycles().to_string())
        .collect();
    format!(
        "{} planets, {} rpm, {} N·m, table periods [{}]",
        gb.planets,
        op.speed_rpm,
        op.torque_nm,
        periods.join(",")
    )
}

/// Integrate a prepared run. With `band` (the band-limited path, [`simulate_fine`]), the mesh
/// impulses and the integrals Q and K are integrated too and the integrals returned after the
/// run, no point velocities, accelerations or forces are evaluated, and the mesh stiffness is
/// sampled only where it says.
fn run(
    prep: Prepared,
    gb: &Gearbox,
    op: &Operating,
    sim: &Simulation,
    band: Option<Band>,
) -> Result<(SimResult, Option<Fine>)> {
    let every = StiffnessSamples::EVERY;
    let k_samples = band.map_or(every, |b| b.stiffness);
    let a_samples = band.map_or(every, |b| b.angles);
    let impulse = band.is_some();
    let Prepared {
        mut system,
        y0,
        atol,
        q_static,
        dof_names,
        mesh_names,
        planet_angles,
        radii,
    } = prep;
    let n = system.n;
    let nm = system.meshes.len();
    let dt = 1.0 / sim.sampling_rate_hz;
    let ns = ((sim.duration_s * sim.sampling_rate_hz).round() as usize).max(1);
    let grid = OutputGrid {
        t_first: sim.settle_s,
        dt,
        n: ns,
    };
    let t_end = sim.settle_s + (ns - 1) as f64 * dt;
    let mut atol: Vec<f64> = atol.iter().map(|a| a * sim.rtol).collect();
    let mut y0 = y0;
    // The output probe evaluates [q, q̇] only.
    let mut probe = system.clone();
    probe.impulse = false;
    if impulse {
        // Mesh impulses and the integrals Q and K start at 0 and stay outside the error
        // control (any positive atol).
        system.impulse = true;
        system.integral_ref = y0[..n].to_vec();
        // The mesh forces of the initial state as the reference of K (any constant would do;
        // one close to the mean keeps K, and its rounding, small).
        let mut dy = vec![0.0; 2 * n];
        probe.rhs(0.0, &y0[..2 * n], &mut dy);
        system.force_ref = probe
            .k_last
            .iter()
            .zip(&probe.d_last)
            .map(|(k, d)| k * d)
            .collect();
        let len = system.state_dim();
        y0.resize(len, 0.0);
        atol.resize(len, 1.0);
    }
    let dim = system.state_dim();
    let mut opts = Dopri5Options::new(sim.rtol, atol);
    opts.error_components = Some(2 * n);
    opts.max_steps =
        (2_000_000.0 * (t_end + 0.01) * (op.speed_rpm / 1000.0).max(1.0)) as u64 + 10_000;
    let mut integrator: Box<dyn Integrator<PlanetarySystem>> = match sim.integrator {
        IntegratorKind::Dopri5 => Box::new(Dopri5::new(dim, opts)?),
        IntegratorKind::Exponential => Box::new(ExpIntegrator::new()),
    };
    // DOFs whose displacement is kept: all, or on the band-limited path, where every series of
    // a DOF comes from its Q, only the two rotations of the angles.
    let masks = band
        .and_then(|b| b.outputs)
        .map(|o| o.masks(&dof_names, &mesh_names));
    let wanted = |family: usize, d: usize| masks.as_ref().is_none_or(|m| m[family][d]);
    let any = |d: usize| wanted(0, d) || wanted(1, d) || wanted(2, d);
    let integ: Vec<bool> = (0..n).map(|d| impulse && any(d)).collect();
    let rotation = |d: usize| d == dof(SUN, 2) || d == dof(CARRIER, 2);
    let keep: Vec<bool> = if impulse {
        (0..n).map(rotation).collect()
    } else {
        vec![true; n]
    };
    integrator.select_outputs(&keep, !impulse);
    // The impulse integrals K of the meshes whose force is wanted (the force is K'' + F_ref).
    let integ_mesh: Vec<bool> = (0..nm).map(|j| impulse && wanted(3, j)).collect();
    integrator.select_integrals(&integ, &integ_mesh, &system.force_ref);
    let series = |on: bool| if on { vec![0.0; ns] } else { Vec::new() };
    let mut displacement: Vec<Vec<f64>> = keep.iter().map(|&k| series(k)).collect();
    let mut velocity: Vec<Vec<f64>> = (0..n).map(|_| series(!impulse)).collect();
    // The band-limited path (impulse) derives accelerations and forces itself: skip the
    // RHS per output sample that would only fill point samples it discards.
    let point = |rows: usize| {
        if impulse {
            Vec::new()
        } else {
            vec![vec![0.0; ns]; rows]
        }
    };
    let mut acceleration = point(n);
    let mut mesh_force = point(nm);
    if k_samples.stride == 0 {
        return Err(Error::input("stiffness.stride", "must be at least 1"));
    }
    if a_samples.stride == 0 {
        return Err(Error::input("angles.stride", "must be at least 1"));
    }
    let n_k = k_samples.count(ns);
    let mut mesh_stiffness = vec![vec![0.0; n_k]; nm];
    let n_a = a_samples.count(ns);
    let mut carrier_angle = vec![0.0; n_a];
    let mut sun_angle = vec![0.0; n_a];
    let mut integral: Vec<Vec<f64>> = integ.iter().map(|&k| series(k)).collect();
    let mut impulse_integral: Vec<Vec<f64>> = if impulse {
        integ_mesh.iter().map(|&k| series(k)).collect()
    } else {
        Vec::new()
    };
    let mut dy = vec![0.0; 2 * n];
    let (r_s, r_c) = radii;
    let name = case_name(gb, op, &system);
    // The series copied from the reported state at every grid point, each with its index in
    // that state: one store per series and point, not a lookup through the DOF and mesh lists
    // and the nested vectors (−1.6 % of the dataset path's instructions, the same bits).
    let mut copies: Vec<(&mut [f64], usize)> = Vec::new();
    for (d, series) in displacement
        .iter_mut()
        .enumerate()
        .filter(|(d, _)| keep[*d])
    {
        copies.push((&mut series[..], d));
    }
    let integ_base = if impulse { 2 * n + nm } else { 0 };
    for (d, series) in integral.iter_mut().enumerate().filter(|(d, _)| integ[*d]) {
        copies.push((&mut series[..], integ_base + d));
    }
    for (j, series) in impulse_integral
        .iter_mut()
        .enumerate()
        .filter(|(j, _)| integ_mesh[*j])
    {
        copies.push((&mut series[..], integ_base + n + j));
    }
    let stats = integrator
        .integrate_grid(&mut system, 0.0, &y0, t_end, grid, &mut |i, t, y| {
            for (series, at) in copies.iter_mut() {
                series[i] = y[*at];
            }
            if !impulse {
                for d in 0..n {
                    velocity[d][i] = y[n + d];
                }
            }
            let k_here = k_samples.index(i);
            if impulse {
                if k_here.is_some() {
                    probe.mesh_stiffness_at(t, &y[..n]);
                }
            } else {
                probe.rhs(t, y, &mut dy);
                for d in 0..n {
                    acceleration[d][i] = dy[n + d];
                }
                for ((f, k), d) in mesh_force.iter_mut().zip(&probe.k_last).zip(&probe.d_last) {
                    f[i] = k * d;
                }
            }
            if let Some(m) = k_here {
                for (s, k) in mesh_stiffness.iter_mut().zip(&probe.k_last) {
                    s[m] = *k;
                }
            }
            if let Some(m) = a_samples.index(i) {
                carrier_angle[m] = probe.nominal.theta_c(t) + y[dof(CARRIER, 2)] / r_c;
                sun_angle[m] = probe.nominal.theta_s(t) + y[dof(SUN, 2)] / r_s;
            }
        })
        .map_err(|e| match e {
            Error::Numerical(m) => Error::Numerical(format!("simulate ({name}): {m}")),
            other => other,
        })?;
    // Divergence guard: the response of a stable run stays within a few static deflections.
    let qmax = q_static
        .iter()
        .map(|x| x.abs())
        .fold(gb.transmission_error, f64::max)
        .max(1e-9);
    for (d, series) in displacement.iter().enumerate() {
        // A branch-free scan first (vectorised); the offending value only on failure.
        let lim = 1e4 * qmax;
        if !series
            .iter()
            .fold(false, |b, x| b | (x.is_nan() || x.abs() >= lim))
        {
            continue;
        }
        if let Some(x) = series.iter().find(|x| x.is_nan() || x.abs() >= lim) {
            return Err(Error::Numerical(format!(
                "simulate ({name}): {} reached {x:e} m (static scale {qmax:e} m): diverging",
                dof_names[d]
            )));
        }
    }
    // The integrals are not bounded by the static scale (they grow with a mean offset), but a
    // diverging or NaN state reaches them too.
    for (d, series) in integral.iter().enumerate() {
        if let Some(x) = series.iter().find(|x| !x.is_finite()) {
            return Err(Error::Numerical(format!(
                "simulate ({name}): the displacement integral of {} reached {x:e}: diverging",
                dof_names[d]
            )));
        }
    }
    for (j, series) in impulse_integral.iter().enumerate() {
        if let Some(x) = series.iter().find(|x| !x.is_finite()) {
            return Err(Error::Numerical(format!(
                "simulate ({name}): the impulse integral of {} reached {x:e}: diverging",
                mesh_names[j]
            )));
        }
    }
    let result = SimResult {
        sampling_rate_hz: sim.sampling_rate_hz,
        t0: sim.settle_s,
        dof_names,
        displacement,
        velocity,
        acceleration,
        mesh_names,
        mesh_force,
        mesh_stiffness,
        carrier_angle,
        sun_angle,
        planet_angles,
        kinematics: gb.kinematics(op.speed_rpm),
        stats,
    };
    Ok((
        result,
        impulse.then_some(Fine {
            integral,
            impulse_integral,
            force_ref: system.force_ref.clone(),
            integral_ref: system.integral_ref.clone(),
        }),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ConfigFile;

    fn chen() -> ConfigFile {
        ConfigFile::chen2013()
    }

    fn square(k_hi: f64, k_lo: f64, eps: f64) -> Arc<MeshTable> {
        Arc::new(
            MeshTable::from_fn(1, 16, &[0.0, eps - 1.0], move |h| {
                let x = h - h.floor();
                if x < eps - 1.0 {
                    k_hi
                } else {
                    k_lo
                }
            })
            .unwrap(),
        )
    }

    #[test]
    fn runs_constant_and_square() {
        let c = chen();
        let gb = c.gearbox().unwrap();
        let op = c.operating().unwrap();
        let mut sim = c.simulation().unwrap();
        sim.duration_s = 0.02;
        sim.settle_s = 0.02;
        let sp: Vec<_> = (0..4).map(|_| square(4.6e8, 3.2e8, 1.6)).collect();
        let rp: Vec<_> = (0..4).map(|_| square(8.0e8, 4.5e8, 1.9)).collect();
        let r = simulate_with_tables(&gb, &sp, &rp, &op, &sim).unwrap();
        assert_eq!(r.len(), 400);
        assert!(r.stats.steps > 0 && r.stats.rejected < r.stats.steps / 10);
        // A ramp profile runs too, and the recorded window spans the labelled speeds.
        let mut op2 = op;
        op2.speed_profile = SpeedProfileKind::Ramp;
        op2.speed_end_rpm = 1500.0;
        let r2 = simulate_with_tables(&gb, &sp, &rp, &op2, &sim).unwrap();
        let n = r2.len();
        let w_first = (r2.sun_angle[1] - r2.sun_angle[0]) * sim.sampling_rate_hz;
        let w_last = (r2.sun_angle[n - 1] - r2.sun_angle[n - 2]) * sim.sampling_rate_hz;
        assert!((w_first * 60.0 / TWO_PI - 1000.0).abs() < 30.0, "{w_first}");
        assert!((w_last * 60.0 / TWO_PI - 1500.0).abs() < 30.0, "{w_last}");
    }

    /// The block-form RHS equals the generic sparse-spring reference to rounding, with jumping
    /// tables, transmission error, sinusoidal speed and torque fluctuation all active.
    /// A deterministic test state near y0 = [q_static, 0]: q_i + dq·w_i, v_i = dv·w_i with
    /// w_i = sin((a i + b trial) c).
    fn perturbed_state(
        y0: &[f64],
        trial: usize,
        (a, b, c): (usize, usize, f64),
        (dq, dv): (f64, f64),
    ) -> Vec<f64> {
        let n = y0.len() / 2;
        (0..y0.len())
            .map(|i| {
                let w = ((i * a + trial * b) as f64 * c).sin();
                if i < n {
                    y0[i] + dq * w
                } else {
                    dv * w
                }
            })
            .collect()
    }

    #[test]
    fn block_rhs_matches_reference() {
        let c = chen();
        let gb = c.gearbox().unwrap();
        let mut op = c.operating().unwrap();
        op.speed_profile = SpeedProfileKind::Sinusoidal;
        op.speed_fluctuation_rpm = 50.0;
        op.speed_fluctuation_hz = 3.0;
        op.torque_fluctuation_nm = 40.0;
        op.torque_fluctuation_hz = 7.0;
        let sim = c.simulation().unwrap();
        let sp: Vec<_> = (0..4).map(|_| square(4.6e8, 3.2e8, 1.6)).collect();
        let rp: Vec<_> = (0..4).map(|_| square(8.0e8, 4.5e8, 1.9)).collect();
        let prep = prepare(&gb, &sp, &rp, &op, &sim).unwrap();
        let (mut fast, mut slow) = (prep.system.clone(), prep.system.clone());
        let dim = fast.state_dim();
        let (mut d1, mut d2) = (vec![0.0; dim], vec![0.0; dim]);
        for trial in 0..50 {
            let t = 0.0123 + 7.7e-5 * trial as f64;
            let y = perturbed_state(&prep.y0, trial, (31, 17, 0.731), (2e-6, 0.05));
            fast.rhs(t, &y, &mut d1);
            slow.rhs_reference(t, &y, &mut d2);
            let scale = d2.iter().map(|x| x.abs()).fold(0.0, f64::max);
            for i in 0..dim {
                assert!(
                    (d1[i] - d2[i]).abs() <= 1e-12 * scale,
                    "trial {trial} component {i}: {} vs {}",
                    d1[i],
                    d2[i]
                );
            }
            assert_eq!(fast.k_last, slow.k_last);
            // The AVX2 and the baseline builds of the block RHS agree bit for bit.
            let mut base = fast.clone();
            base.avx2 = false;
            let mut d3 = vec![0.0; dim];
            base.rhs(t, &y, &mut d3);
            assert_eq!(d1, d3);
            // The fixed-size and the run-time sized block forms agree bit for bit.
            let mut sized = fast.clone();
            sized.fixed = false;
            sized.rhs(t, &y, &mut d3);
            assert_eq!(d1, d3);
            for j in 0..8 {
                assert!((fast.d_last[j] - slow.d_last[j]).abs() <= 1e-15);
            }
        }
    }

    #[test]
    fn fixed_rhs_matches_sized_rhs_for_3_to_6_planets() {
        let c = chen();
        let op = c.operating().unwrap();
        let sim = c.simulation().unwrap();
        for np in 3..=6 {
            let mut cfg = chen();
            cfg.gearbox.planets = np;
            if np % 3 == 0 {
                cfg.gearbox.planet.teeth = 21;
                cfg.gearbox.ring.teeth = 72;
            }
            let gb = cfg.gearbox().unwrap();
            let sp: Vec<_> = (0..np).map(|_| square(4.6e8, 3.2e8, 1.6)).collect();
            let rp: Vec<_> = (0..np).map(|_| square(8.0e8, 4.5e8, 1.9)).collect();
            let prep = prepare(&gb, &sp, &rp, &op, &sim).unwrap();
            let mut fixed = prep.system.clone();
            let mut sized = prep.system.clone();
            sized.fixed = false;
            let dim = fixed.state_dim();
            assert_eq!(dim, 6 * (np + 3));
            let (mut d1, mut d2) = (vec![0.0; dim], vec![0.0; dim]);
            for trial in 0..20 {
                let t = 0.004 + 3.1e-5 * trial as f64;
                let y = perturbed_state(&prep.y0, trial, (13, 7, 0.917), (1e-6, 0.03));
                fixed.rhs(t, &y, &mut d1);
                sized.rhs(t, &y, &mut d2);
                assert_eq!(d1, d2, "N = {np}, trial {trial}");
                assert_eq!(fixed.k_last, sized.k_last);
                assert_eq!(fixed.d_last, sized.d_last);
            }
        }
    }
}
