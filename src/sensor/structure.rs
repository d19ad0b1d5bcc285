//! Sources of the housing vibration and their structural paths, composed once per run and
//! shared by every accelerometer (the formulas are in [`super::path`]).
//!
//! Sources (all from the simulated run, fixed frame):
//! - **ring–planet mesh forces** F_rn(t) of every planet, acting on the ring at the planet's
//!   fixed-frame angle φ_n(t) = ψ_n + θ_c(t). On the ring the compressive mesh force points
//!   along the line of action: in the Lin–Parker coordinates the ring's share of the mesh
//!   deflection is v = (−sin ψ_rn, cos ψ_rn), ψ_rn = ψ_n + α_r, so the force on the ring is
//!   −F v = F (sin α_r e_r − cos α_r e_t): radial F_r = F sin α_r (outward, the separating
//!   force of an internal mesh) and tangential F_t = −F cos α_r (e_r, e_t the radial and
//!   tangential unit vectors at φ_n). Through the ring's flexural modes.
//! - **sun–planet mesh forces**: they act between the sun and a planet, neither of which is the
//!   housing, and reach it through three modelled bodies: through the planet into its ring mesh
//!   (part of F_rn), through the planet pin and carrier into the carrier bearings, and through
//!   the sun into its bearings. The lumped model carries all three, so the sun mesh is not
//!   added a second time; its attenuation is what the model computes (for the chen2013
//!   gearbox, a Crack2 H sun crack adds 5.7 N RMS to the sun mesh and 4.7 N RMS to the ring
//!   meshes; see the README's sensor section).
//! - **bearing reactions** k_s q_s and k_c q_c of the sun and carrier bearings (q the
//!   member's x, y deflection rotated into the fixed frame by θ_c), acting on the housing at
//!   its centre. Through the housing's rigid-body modes.
//! - **the ring's own motion** (its rigid-body acceleration in the fixed frame) is added by
//!   the caller (`ring_gain`), as in gearsynth 0.2.0.

use super::config::{Axis, ModeConfig, StructureConfig};
use super::path::{filter_warm, warmup_len, Mode, ThinRing};
use crate::config::Gearbox;
use crate::error::{Error, Result};
use crate::signals::SimResult;
use crate::trig;

/// Ring modes of the path: the user's list, or thin-ring theory for orders 2..=max_order with
/// f_n < 0.45 f_s (higher modes act only through their stiffness line ω²/(M_n ω_n²), < 4 % of
/// their resonant peak at the top of the band for ζ = 0.02, and are left out).
pub fn ring_modes(gb: &Gearbox, cfg: &StructureConfig, fs_hz: f64) -> Result<Vec<Mode>> {
    let f_max = 0.45 * fs_hz;
    match &cfg.ring_modes {
        Some(list) => user_modes(list, cfg, fs_hz, "ring_modes"),
        None => {
            let ring = ThinRing::of(gb, cfg.rim_thickness_mm.map(|t| t * 1e-3))?;
            Ok((2..=cfg.max_order)
                .map(|n| ring.mode(n, cfg.damping_ratio))
                .filter(|m| m.frequency_hz < f_max)
                .collect())
        }
    }
}

/// Housing rigid-body modes of the bearing path: the user's list, or the ring on its mount,
/// f_b = √(k_ring/m_ring)/2π with modal mass m_ring.
pub fn bearing_modes(gb: &Gearbox, cfg: &StructureConfig, fs_hz: f64) -> Result<Vec<Mode>> {
    match &cfg.bearing_modes {
        Some(list) => user_modes(list, cfg, fs_hz, "bearing_modes"),
        None => {
            let f = (gb.ring.bearing / gb.ring.mass).sqrt() / std::f64::consts::TAU;
            if f >= 0.45 * fs_hz {
                return Err(Error::input(
                    "sensors.structure.bearing_modes",
                    format!(
                        "the default housing mount mode √(k_ring/m_ring)/2π = {f:.0} Hz is above \
                         0.45 f_s = {:.0} Hz; give bearing_modes explicitly",
                        0.45 * fs_hz
                    ),
                ));
            }
            Ok(vec![Mode {
                order: 0,
                frequency_hz: f,
                modal_mass_kg: gb.ring.mass,
                damping_ratio: cfg.damping_ratio,
            }])
        }
    }
}

fn user_modes(
    list: &[ModeConfig],
    cfg: &StructureConfig,
    fs_hz: f64,
    key: &str,
) -> Result<Vec<Mode>> {
    list.iter()
        .enumerate()
        .map(|(i, m)| {
            if m.frequency_hz >= 0.45 * fs_hz {
                return Err(Error::input(
                    format!("sensors.structure.{key}[{i}].frequency_hz"),
                    format!(
                        "must be below 0.45 f_s = {} Hz of the simulation, got {}",
                        0.45 * fs_hz,
                        m.frequency_hz
                    ),
                ));
            }
            Ok(Mode {
                order: m.order.unwrap_or(0),
                frequency_hz: m.frequency_hz,
                modal_mass_kg: m.modal_mass_kg,
                damping_ratio: m.damping_ratio.unwrap_or(cfg.damping_ratio),
            })
        })
        .collect()
}

/// Series the structural path reads from a run.
pub struct StructureInputs<'a> {
    /// Ring–planet mesh force of each planet (N), `[planet][sample]`.
    pub ring_mesh_force: Vec<&'a [f64]>,
    /// Sun (x, y) and carrier (x, y) deflections, rotating frame (m).
    pub sun_xy: [&'a [f64]; 2],
    /// Carrier (x, y) deflection, rotating frame (m).
    pub carrier_xy: [&'a [f64]; 2],
}

/// Modal accelerations of the structure for one run.
pub struct StructuralResponse {
    /// Per ring mode: order n and the modal accelerations (A_c, A_s) (m/s²).
    ring: Vec<(u32, Vec<f64>, Vec<f64>)>,
    /// Bearing path: fixed-frame housing acceleration (B_x, B_y) (m/s²), summed over modes.
    bearing: Option<[Vec<f64>; 2]>,
}

impl StructuralResponse {
    /// Drive the ring modes with the moving ring–planet mesh forces and the housing modes with
    /// the bearing reactions (module docs; equations in [`super::path`]).
    pub fn compute(
        sim: &SimResult,
        gb: &Gearbox,
        cfg: &StructureConfig,
        inputs: &StructureInputs<'_>,
    ) -> Result<Self> {
        let fs = sim.sampling_rate_hz;
        let n = sim.len();
        let mut ring = Vec::new();
        if cfg.ring_mesh_gain > 0.0 {
            let modes = ring_modes(gb, cfg, fs)?;
            let warm = warmup_len(&modes, fs, n);
            let (sa, ca) = gb.mesh_pressure_angle.sin_cos();
            // Generalised forces Q_c,n, Q_s,n of every mode: e^{iφ_n} of each planet from one
            // sin/cos of θ_c per sample (since 0.15; one per planet and sample before, 1.0 % of
            // benchmark-v1's instructions), the orders n by complex powers e^{inφ} (modes
            // sorted by order). Blocks of
            // samples, so that the power recurrence and the sums run as vector loops over the
            // samples of a block (each sample sees the same operations in the same order as a
            // loop over modes per sample would give it, so the same bits).
            let mut order_of: Vec<usize> = (0..modes.len()).collect();
            order_of.sort_by_key(|&j| modes[j].order);
            let mut qc = vec![vec![0.0; n]; modes.len()];
            let mut qs = vec![vec![0.0; n]; modes.len()];
            // sin and cos of φ_n = ψ_n + θ_c: those of θ_c rotated by the planet's fixed ψ_n.
            let rot: Vec<(f64, f64)> = sim.planet_angles.iter().map(|p| p.sin_cos()).collect();
            const BLOCK: usize = 256;
            let mut b = [[0.0; BLOCK]; 8];
            for start in (0..n).step_by(BLOCK) {
                let len = BLOCK.min(n - start);
                let [c1, s1, fr, ft, c, s, sc, cc] = &mut b;
                let (sc, cc) = (&mut sc[..len], &mut cc[..len]);
                let angle = &sim.carrier_angle[start..start + len];
                for l in 0..len {
                    (sc[l], cc[l]) = trig::sin_cos(angle[l]);
                }
                for (f, &(sp, cp)) in inputs.ring_mesh_force.iter().zip(&rot) {
                    let (c1, s1, fr, ft) = (
                        &mut c1[..len],
                        &mut s1[..len],
                        &mut fr[..len],
                        &mut ft[..len],
                    );
                    let (c, s) = (&mut c[..len], &mut s[..len]);
                    let force = &f[start..start + len];
                    for l in 0..len {
                        s1[l] = sc[l] * cp + cc[l] * sp;
                        c1[l] = cc[l] * cp - sc[l] * sp;
                        fr[l] = force[l] * sa;
                        ft[l] = -force[l] * ca;
                        (c[l], s[l]) = (1.0, 0.0);
                    }
                    let mut k = 0u32;
                    for &j in &order_of {
                        while k < modes[j].order {
                            for l in 0..len {
                                (c[l], s[l]) =
                                    (c[l] * c1[l] - s[l] * s1[l], s[l] * c1[l] + c[l] * s1[l]);
                            }
                            k += 1;
                        }
                        let kf = k as f64;
                        let qcj = &mut qc[j][start..start + len];
                        let qsj = &mut qs[j][start..start + len];
                        for l in 0..len {
                            let ft_n = ft[l] / kf;
                            qcj[l] += fr[l] * c[l] - ft_n * s[l];
                            qsj[l] += fr[l] * s[l] + ft_n * c[l];
                        }
                    }
                }
            }
            for (j, m) in modes.iter().enumerate() {
                let mut ac = vec![0.0; n];
                let mut as_ = vec![0.0; n];
                let bq = m.biquad(fs);
                filter_warm(bq, &qc[j], warm, &mut ac);
                filter_warm(bq, &qs[j], warm, &mut as_);
                let g = cfg.ring_mesh_gain;
                ac.iter_mut().for_each(|v| *v *= g);
                as_.iter_mut().for_each(|v| *v *= g);
                ring.push((m.order, ac, as_));
            }
        }
        let bearing = if cfg.bearing_gain > 0.0 {
            let modes = bearing_modes(gb, cfg, fs)?;
            let warm = warmup_len(&modes, fs, n);
            let mut fx = vec![0.0; n];
            let mut fy = vec![0.0; n];
            // Both bearings turn with the carrier: one sin/cos per sample for the two.
            let bearings = [
                (gb.sun.bearing, inputs.sun_xy),
                (gb.carrier.bearing, inputs.carrier_xy),
            ];
            for i in 0..n {
                let (s, c) = trig::sin_cos(sim.carrier_angle[i]);
                for &(k, [x, y]) in &bearings {
                    fx[i] += k * (c * x[i] - s * y[i]);
                    fy[i] += k * (s * x[i] + c * y[i]);
                }
            }
            let mut bx = vec![0.0; n];
            let mut by = vec![0.0; n];
            let mut tmp = vec![0.0; n];
            for m in &modes {
                let bq = m.biquad(fs);
                for (src, dst) in [(&fx, &mut bx), (&fy, &mut by)] {
                    filter_warm(bq, src, warm, &mut tmp);
                    dst.iter_mut()
                        .zip(&tmp)
                        .for_each(|(d, t)| *d += cfg.bearing_gain * t);
                }
            }
            Some([bx, by])
        } else {
            None
        };
        Ok(Self { ring, bearing })
    }

    /// Add the structure's acceleration at a sensor at fixed-frame angle `theta` (rad) on
    /// `axis` to `out`: radial Σ_n (cos nθ A_c,n + sin nθ A_s,n) + cos θ B_x + sin θ B_y;
    /// tangential Σ_n (−sin nθ A_c,n + cos nθ A_s,n)/n − sin θ B_x + cos θ B_y.
    pub fn add_at(&self, theta: f64, axis: Axis, gain: f64, out: &mut [f64]) {
        for (order, ac, as_) in &self.ring {
            let nf = *order as f64;
            let (s, c) = (nf * theta).sin_cos();
            let (wc, ws) = match axis {
                Axis::Radial => (c, s),
                Axis::Tangential => (-s / nf, c / nf),
            };
            for ((o, a), b) in out.iter_mut().zip(ac).zip(as_) {
                *o += gain * (wc * a + ws * b);
            }
        }
        if let Some([bx, by]) = &self.bearing {
            let (s, c) = theta.sin_cos();
            let (wx, wy) = match axis {
                Axis::Radial => (c, s),
                Axis::Tangential => (-s, c),
            };
            for ((o, a), b) in out.iter_mut().zip(bx).zip(by) {
                *o += gain * (wx * a + wy * b);
            }
        }
    }
}
