//! Root crack with depth varying along the face width: the slice method of Chen & Shao (2011,
//! 2013 Sec. 2.2.2, Eqs. 14–19).
//!
//! The tooth is cut into thin slices dx across the face; slice x carries a constant crack depth
//! q(x) (`Crack::depth_at`, Eqs. 18–19). Following Tian's assumption the crack bottom sits at
//! half-thickness h_q = h_root − q sin α_c from the centreline, and every section with h > h_q has
//! thickness t = h + h_q (area (h + h_q)W, I = (h + h_q)³W/12); others are healthy. Only bending,
//! shear and axial compliance change. Each slice has stiffness per unit width
//! K_p(x) = 1/(c_b(x) + c_s(x) + c_a(x)) (Eq. 14) and the tooth stiffness is K_t = ∫₀ᵂ K_p dx
//! (Eq. 15); Hertz and the fillet-foundation stay healthy (Eq. 16).
//!
//! Quadrature across the width: the profiles q(x) have a square-root behaviour where the crack
//! starts, so the cracked part [W − W_c, W] is mapped by x = W − W_c + W_c u², which makes
//! q(u) smooth (Eq. 18: q = q0 u; Eq. 19 with q2 = 0: q = q0 u), and integrated with 16
//! Gauss points; the uncracked part contributes (W − W_c)/c₀ exactly.
//!
//! Speed: the moment change of each slice's crack region (a function of q only) is computed
//! once per crack; a contact position then costs one O(1) combination per slice. When the
//! contact point lies inside the cracked region (deep cracks reach up the flank) the span is
//! clipped at the contact; those clipped moments are smooth cumulative integrals of the contact
//! roll and are interpolated per slice (Chebyshev, 24 nodes on [φ_root, φ_top], 1e-7 relative
//! against direct integration, see tests/stiffness_invariants.rs).

use crate::config::Crack;
use crate::error::{Error, Result};

use super::quad::{gl16, Cheb};
use super::tooth::{Compliance, Load, Moments, ToothModel};

/// One width slice of a cracked tooth.
#[derive(Debug, Clone, PartialEq)]
struct Slice {
    /// Quadrature weight (m of face width).
    weight: f64,
    /// Crack-bottom half-thickness h_q (m).
    hq: f64,
    /// Top of the cracked region (roll parameter).
    phi_top: f64,
    /// Moment change over the whole cracked region.
    dm: Moments,
    /// Moment change (J0, J1, J2, JA) up to a contact at roll φ < `phi_top`, interpolated in φ on
    /// [φ_root, φ_top] (smooth cumulative integrals), for contacts inside the cracked region.
    partial: Option<Box<[Cheb; 4]>>,
}

/// Chebyshev nodes of the partial crack-moment interpolants.
const PARTIAL_NODES: usize = 24;

/// A cracked tooth prepared for fast evaluation along the contact path.
#[derive(Debug, Clone, PartialEq)]
pub struct CrackedTooth {
    tooth: ToothModel,
    face_width: f64,
    /// Width of the uncracked part of the face (m).
    healthy_width: f64,
    slices: Vec<Slice>,
}

/// Check a crack against the tooth it sits on; `field` prefixes the field names in errors
/// (e.g. `cracks.crack2.D.` or `--fault `).
pub fn validate_crack(tooth: &ToothModel, crack: &Crack, field: &str) -> Result<()> {
    let f = |n: &str| format!("{field}{n}");
    let ok = |v: f64| v.is_finite() && v >= 0.0;
    if !ok(crack.q0) || !ok(crack.q2) || crack.q2 > crack.q0 {
        return Err(Error::input(
            f("q0_mm"),
            format!(
                "crack depths must be finite with 0 ≤ q2 ≤ q0, got q0 = {} mm, q2 = {} mm",
                crack.q0 * 1e3,
                crack.q2 * 1e3
            ),
        ));
    }
    if !(0.0..=1.0).contains(&crack.wc_ratio) {
        return Err(Error::input(
            f("wc_ratio"),
            format!("must be in [0, 1], got {}", crack.wc_ratio),
        ));
    }
    if !(crack.angle.is_finite() && crack.angle >= 0.0 && crack.angle < 89.5f64.to_radians()) {
        return Err(Error::input(
            f("angle_deg"),
            format!("must be in [0, 89] deg, got {}", crack.angle.to_degrees()),
        ));
    }
    let hr = tooth.root_half_thickness();
    let s = crack.angle.sin();
    if crack.max_depth() * s >= hr {
        return Err(Error::input(
            f("q0_mm"),
            format!(
                "the crack goes through the tooth: q0·sin(α_c) = {:.4} mm reaches the root half-thickness \
                 {:.4} mm of the {}-tooth gear; at angle_deg = {:.2} the depth must be below {:.4} mm",
                crack.max_depth() * s * 1e3,
                hr * 1e3,
                tooth.gear.teeth,
                crack.angle.to_degrees(),
                hr / s * 1e3
            ),
        ));
    }
    Ok(())
}

impl CrackedTooth {
    /// Prepare `crack` on `tooth` (face width W in m). Validates the crack first.
    pub fn new(tooth: &ToothModel, face_width: f64, crack: &Crack, field: &str) -> Result<Self> {
        validate_crack(tooth, crack, field)?;
        let w = face_width;
        let (gx, gw) = gl16();
        let mut slices = Vec::with_capacity(16);
        let (start, span) = if crack.is_null() {
            (w, 0.0)
        } else if crack.wc_ratio < 1.0 {
            let wc = crack.wc_ratio * w;
            (w - wc, wc)
        } else {
            (0.0, w)
        };
        if span > 0.0 {
            let hr = tooth.root_half_thickness();
            let s = crack.angle.sin();
            for (xi, wi) in gx.iter().zip(gw) {
                let u = 0.5 * (xi + 1.0);
                let x = start + span * u * u;
                let q = crack.depth_at(x, w);
                let hq = hr - q * s;
                let phi_top = tooth.roll_of_half_thickness(hq);
                let dm = tooth.crack_moment_change_to(hq, phi_top);
                let lo = tooth.phi_root();
                let partial = (phi_top > lo).then(|| {
                    let mut v = [[0.0; PARTIAL_NODES]; 4];
                    for k in 0..PARTIAL_NODES {
                        let m = tooth
                            .crack_moment_change_to(hq, Cheb::node(lo, phi_top, PARTIAL_NODES, k));
                        for (row, val) in v.iter_mut().zip([m.j0, m.j1, m.j2, m.ja]) {
                            row[k] = val;
                        }
                    }
                    Box::new(v.map(|fx| Cheb::from_values(lo, phi_top, &fx)))
                });
                // dx = 2 span u du, du = dξ/2.
                slices.push(Slice {
                    weight: 0.5 * wi * 2.0 * span * u,
                    hq,
                    phi_top,
                    dm,
                    partial,
                });
            }
        }
        Ok(Self {
            tooth: *tooth,
            face_width: w,
            healthy_width: start,
            slices,
        })
    }

    /// Tooth compliance (m/N) at a contact with load `l`, given the healthy compliance per unit
    /// width `c0` at that contact (bending + shear + axial, m²/N).
    pub fn compliance(&self, l: &Load, c0: f64) -> f64 {
        let mut k = self.healthy_width / c0;
        for s in &self.slices {
            let c = match &s.partial {
                Some(p) if l.roll < s.phi_top => {
                    let r = l.roll.max(self.tooth.phi_root());
                    let dm = Moments {
                        j0: p[0].eval(r),
                        j1: p[1].eval(r),
                        j2: p[2].eval(r),
                        ja: p[3].eval(r),
                    };
                    c0 + self.tooth.combine(&dm, l).total()
                }
                _ => c0 + self.tooth.combine(&s.dm, l).total(),
            };
            k += s.weight / c;
        }
        1.0 / k
    }

    /// Direct (slow) evaluation of the same quantity, for tests: healthy compliance recomputed.
    pub fn compliance_direct(&self, phi_c: f64) -> f64 {
        let c0 = self.tooth.compliance(phi_c).total();
        let mut k = self.healthy_width / c0;
        for s in &self.slices {
            let c: Compliance = self.tooth.compliance_cracked(phi_c, s.hq);
            k += s.weight / c.total();
        }
        1.0 / k
    }

    /// The face width (m).
    pub fn face_width(&self) -> f64 {
        self.face_width
    }
}
