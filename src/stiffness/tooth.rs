//! Potential-energy compliance of one spur tooth (Chen & Shao 2013 Eqs. 8–12; docs/stiffness.md).
//!
//! The tooth is a non-uniform cantilever on its centreline. Coordinates: x along the centreline
//! from the gear centre, h the half-thickness of the section at x. A section is located through
//! the roll parameter φ = tan α of the involute point where it meets the flank:
//! r = R_b √(1+φ²), ψ = ψ0 ∓ (φ − atan φ) (external: minus, internal: plus),
//! x = r cos ψ, h = r sin ψ. Integrals over x are computed as ∫ f(x(φ)) x'(φ) dφ with composite
//! Gauss–Legendre quadrature — smooth in φ, where they are not in r near the base circle.
//!
//! With the contact force F along the line of action at angle β to the normal of the centreline
//! (external β = α_c − ψ(r_c) = tan α_c − α2, Tian's α1; internal β = α_c + ψ_r(r_c)), the bending
//! moment at a section a distance d = |x − x_c| from the load is M = F (d cos β − h_c sin β).
//! Per unit face width (all terms scale with 1/W), with t = section thickness (2h healthy):
//! - bending   c_b = ∫ (d cos β − h_c sin β)² · 12/t³ dx / E          (Eq. 8)
//! - shear     c_s = ∫ 1.2 cos²β / (G t) dx,  G = E/(2(1+ν))          (Eq. 9)
//! - axial     c_a = ∫ sin²β / (E t) dx                                (Eq. 10)
//!
//! Writing M/F = a0 + a1 ξ with ξ = x − x_root, these reduce to four section moments
//! J0 = ∫12/t³, J1 = ∫12ξ/t³, J2 = ∫12ξ²/t³, JA = ∫1/t over the loaded span; the crack module
//! reuses that split so a crack only needs the moments over its own region.
//!
//! Root circle below the base circle (external, Z ≲ 41 at 20°): between R_f and R_b the tooth is a
//! straight segment of constant half-thickness h_b = R_b sin α2 from x_f = √(R_f² − h_b²) to
//! x_b = R_b cos α2 (docs/stiffness.md). Root above the base circle: only the involute above R_f.
//! Internal (ring) teeth are involute from their tip R_a to their root R_f > R_b and widen
//! toward the root; the load acts on the tip side, so the span is [x_c, x_root].

use std::f64::consts::PI;

use crate::geometry::{GearGeometry, GearKind};
use crate::units::inv;

use super::quad::{gl16, integrate};

/// Number of 16-point Gauss panels over an involute span.
const PANELS: usize = 3;

/// Compliance of one tooth per unit face width (m²/N, i.e. divide by W to get m/N).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Compliance {
    /// Bending, Eq. 8.
    pub bending: f64,
    /// Shear, Eq. 9.
    pub shear: f64,
    /// Axial compression, Eq. 10.
    pub axial: f64,
}

impl Compliance {
    /// Sum of the three terms.
    pub fn total(&self) -> f64 {
        self.bending + self.shear + self.axial
    }
}

/// Section moments over a span (per unit width): J0 = ∫12/t³ dx, J1 = ∫12ξ/t³ dx,
/// J2 = ∫12ξ²/t³ dx, JA = ∫ 1/t dx, ξ = x − x_root.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Moments {
    /// ∫ 12/t³ dx.
    pub j0: f64,
    /// ∫ 12 ξ/t³ dx.
    pub j1: f64,
    /// ∫ 12 ξ²/t³ dx.
    pub j2: f64,
    /// ∫ 1/t dx.
    pub ja: f64,
}

impl Moments {
    fn add(&mut self, o: &Moments, s: f64) {
        self.j0 += s * o.j0;
        self.j1 += s * o.j1;
        self.j2 += s * o.j2;
        self.ja += s * o.ja;
    }
}

/// The load of a contact at roll φ_c, as seen by the tooth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Load {
    /// Roll parameter of the contact point.
    pub roll: f64,
    /// Centreline coordinate of the contact point (m).
    pub x_c: f64,
    /// Half-thickness at the contact point h_c (m).
    pub h_c: f64,
    /// Load angle β to the normal of the centreline (rad).
    pub beta: f64,
    /// M/F = a0 + a1 ξ (m).
    pub a0: f64,
    /// M/F slope.
    pub a1: f64,
    /// Centreline coordinate where the load line crosses the centreline (m).
    pub x_cross: f64,
}

/// Geometry and material of one tooth, ready for compliance integrals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToothModel {
    /// The gear.
    pub gear: GearGeometry,
    /// Young's modulus E (Pa).
    pub youngs_modulus: f64,
    /// Shear modulus G = E/(2(1+ν)) (Pa).
    pub shear_modulus: f64,
    /// ψ0: α2 = π/(2Z) + inv α0 (external) or π/(2Z) − inv α0 (internal).
    psi0: f64,
    /// −1 external (ψ decreases with φ), +1 internal.
    sign: f64,
    /// Roll parameter where the involute part of the cantilever starts at the root side:
    /// 0 (base circle) when the root is below the base circle, roll(R_f) otherwise.
    phi_root: f64,
    /// Roll parameter of the tip.
    phi_tip: f64,
    /// Straight root segment (x_f, x_b, h_b) when R_f < R_b (external only).
    straight: Option<(f64, f64, f64)>,
    /// Centreline coordinate of the cantilever root x_root (m).
    x_root: f64,
    /// Half-thickness at the root h_root (m).
    h_root: f64,
}

impl ToothModel {
    /// Tooth of `gear` with Young's modulus `e` (Pa) and Poisson ratio `nu`.
    pub fn new(gear: &GearGeometry, e: f64, nu: f64) -> Self {
        let z = PI / (2.0 * gear.teeth as f64);
        let (psi0, sign) = match gear.kind {
            GearKind::External => (z + inv(gear.pressure_angle), -1.0),
            GearKind::Internal => (z - inv(gear.pressure_angle), 1.0),
        };
        let mut t = Self {
            gear: *gear,
            youngs_modulus: e,
            shear_modulus: e / (2.0 * (1.0 + nu)),
            psi0,
            sign,
            phi_root: 0.0,
            phi_tip: gear.roll_at(gear.tip_radius),
            straight: None,
            x_root: 0.0,
            h_root: 0.0,
        };
        let rb = gear.base_radius;
        if gear.kind == GearKind::External && gear.root_radius < rb {
            let hb = rb * psi0.sin();
            let xb = rb * psi0.cos();
            let xf = (gear.root_radius.powi(2) - hb * hb).max(0.0).sqrt();
            t.straight = Some((xf, xb, hb));
            t.x_root = xf;
            t.h_root = hb;
        } else {
            t.phi_root = gear.roll_at(gear.root_radius);
            let (x, h, _) = t.point(t.phi_root);
            t.x_root = x;
            t.h_root = h;
        }
        t
    }

    /// Section at roll φ: (x, h, dx/dφ).
    #[inline]
    pub fn point(&self, phi: f64) -> (f64, f64, f64) {
        let rb = self.gear.base_radius;
        let q = (1.0 + phi * phi).sqrt();
        let r = rb * q;
        let psi = self.psi0 + self.sign * (phi - phi.atan());
        let (s, c) = psi.sin_cos();
        let dr = rb * phi / q;
        let dpsi = self.sign * phi * phi / (1.0 + phi * phi);
        (r * c, r * s, dr * c - r * s * dpsi)
    }

    /// Half-thickness of the tooth at its root (m): R_b sin α2 on the straight segment, else the
    /// involute half-thickness at R_f. A root crack must satisfy q sin α_c < this.
    pub fn root_half_thickness(&self) -> f64 {
        self.h_root
    }

    /// Centreline coordinate of the cantilever root (m).
    pub fn x_root(&self) -> f64 {
        self.x_root
    }

    /// Roll parameter where the involute part of the cantilever begins (root side).
    pub fn phi_root(&self) -> f64 {
        self.phi_root
    }

    /// Roll parameter of the tooth tip.
    pub fn phi_tip(&self) -> f64 {
        self.phi_tip
    }

    /// Straight root segment (x_f, x_b, h_b) if the root circle lies below the base circle.
    pub fn straight_segment(&self) -> Option<(f64, f64, f64)> {
        self.straight
    }

    /// Half tooth angle at the root circle θ_f (rad), for the fillet-foundation term.
    pub fn root_half_angle(&self) -> f64 {
        match self.straight {
            Some((_, _, hb)) => (hb / self.gear.root_radius).asin(),
            None => self.gear.half_tooth_angle(self.gear.root_radius),
        }
    }

    /// Load geometry of a contact at roll parameter φ_c.
    pub fn load(&self, phi_c: f64) -> Load {
        let (x_c, h_c, _) = self.point(phi_c);
        let alpha_c = phi_c.atan();
        let psi = self.psi0 + self.sign * (phi_c - alpha_c);
        let beta = alpha_c + self.sign * psi;
        let (sb, cb) = beta.sin_cos();
        // M/F = σ (x − x_c) cos β − h_c sin β with σ = −1 external (root below the load),
        // +1 internal; in ξ = x − x_root: a0 + a1 ξ.
        let sigma = self.sign;
        let a1 = sigma * cb;
        let a0 = sigma * (self.x_root - x_c) * cb - h_c * sb;
        let x_cross = x_c + sigma * h_c * sb / cb;
        Load {
            roll: phi_c,
            x_c,
            h_c,
            beta,
            a0,
            a1,
            x_cross,
        }
    }

    /// Compliance per unit width from section moments and a load (Eqs. 8–10).
    #[inline]
    pub fn combine(&self, m: &Moments, l: &Load) -> Compliance {
        let (sb, cb) = l.beta.sin_cos();
        Compliance {
            bending: (l.a0 * l.a0 * m.j0 + 2.0 * l.a0 * l.a1 * m.j1 + l.a1 * l.a1 * m.j2)
                / self.youngs_modulus,
            shear: 1.2 * cb * cb * m.ja / self.shear_modulus,
            axial: sb * sb * m.ja / self.youngs_modulus,
        }
    }

    /// Moments of the straight root segment, thickness t (m) over ξ ∈ [0, x_b − x_f].
    fn straight_moments(&self, t: f64) -> Moments {
        match self.straight {
            None => Moments::default(),
            Some((xf, xb, _)) => {
                let l = xb - xf;
                let k = 12.0 / (t * t * t);
                Moments {
                    j0: k * l,
                    j1: k * l * l / 2.0,
                    j2: k * l * l * l / 3.0,
                    ja: l / t,
                }
            }
        }
    }

    /// Moments over the involute roll span [pa, pb] (pa < pb) with thickness t(h) = `thick(h)`.
    pub fn involute_moments(&self, pa: f64, pb: f64, thick: impl Fn(f64) -> f64) -> Moments {
        if pb <= pa {
            return Moments::default();
        }
        let (gx, gw) = gl16();
        let width = (pb - pa) / PANELS as f64;
        let mut m = Moments::default();
        for p in 0..PANELS {
            let mid = pa + (p as f64 + 0.5) * width;
            for (xi, wi) in gx.iter().zip(gw) {
                let phi = mid + 0.5 * width * xi;
                let (x, h, dx) = self.point(phi);
                let t = thick(h);
                let w = wi * 0.5 * width * dx.abs();
                let xi_ = x - self.x_root;
                let k = 12.0 / (t * t * t);
                m.j0 += w * k;
                m.j1 += w * k * xi_;
                m.j2 += w * k * xi_ * xi_;
                m.ja += w / t;
            }
        }
        m
    }

    /// Healthy section moments of the loaded span for a contact at roll φ_c.
    pub fn healthy_moments(&self, phi_c: f64) -> Moments {
        match self.gear.kind {
            GearKind::External => {
                let mut m = self.involute_moments(self.phi_root, phi_c, |h| 2.0 * h);
                if let Some((_, _, hb)) = self.straight {
                    m.add(&self.straight_moments(2.0 * hb), 1.0);
                }
                m
            }
            GearKind::Internal => self.involute_moments(phi_c, self.phi_root, |h| 2.0 * h),
        }
    }

    /// Healthy tooth compliance per unit width at contact roll φ_c: general numerical
    /// integration along the centreline (external and internal teeth).
    pub fn compliance(&self, phi_c: f64) -> Compliance {
        self.combine(&self.healthy_moments(phi_c), &self.load(phi_c))
    }

    /// Roll parameter above which the involute half-thickness drops to `hq` (external teeth),
    /// clamped to the tip: the top of the cracked region (Tian's assumption).
    pub fn roll_of_half_thickness(&self, hq: f64) -> f64 {
        let (lo, hi) = (self.phi_root, self.phi_tip);
        if self.point(hi).1 >= hq {
            return hi;
        }
        if self.point(lo).1 <= hq {
            return lo;
        }
        let (mut a, mut b) = (lo, hi);
        for _ in 0..80 {
            let m = 0.5 * (a + b);
            if self.point(m).1 > hq {
                a = m;
            } else {
                b = m;
            }
        }
        0.5 * (a + b)
    }

    /// Change of the section moments caused by a crack whose bottom sits at half-thickness
    /// `hq` (Tian: sections with h > h_q have t = h + h_q instead of 2h), over the span from the
    /// root up to roll `phi_top` (external teeth). Returns the moment change.
    pub fn crack_moment_change(&self, hq: f64, phi_top: f64) -> Moments {
        self.crack_moment_change_to(hq, phi_top.min(self.roll_of_half_thickness(hq)))
    }

    /// As [`ToothModel::crack_moment_change`] with the top of the cracked involute span `top`
    /// given (it must not exceed `roll_of_half_thickness(hq)`).
    pub fn crack_moment_change_to(&self, hq: f64, top: f64) -> Moments {
        let mut m = Moments::default();
        if let Some((_, _, hb)) = self.straight {
            if hb > hq {
                m.add(&self.straight_moments(hb + hq), 1.0);
                m.add(&self.straight_moments(2.0 * hb), -1.0);
            }
        }
        if top > self.phi_root {
            m.add(&self.involute_crack_difference(self.phi_root, top, hq), 1.0);
        }
        m
    }

    /// Cracked minus healthy moments over the involute roll span [pa, pb] in one pass
    /// (thickness h + min(h_q, h) against 2h).
    fn involute_crack_difference(&self, pa: f64, pb: f64, hq: f64) -> Moments {
        let (gx, gw) = gl16();
        let width = (pb - pa) / PANELS as f64;
        let mut m = Moments::default();
        for p in 0..PANELS {
            let mid = pa + (p as f64 + 0.5) * width;
            for (xi, wi) in gx.iter().zip(gw) {
                let (x, h, dx) = self.point(mid + 0.5 * width * xi);
                let tc = h + hq.min(h);
                let th = 2.0 * h;
                let w = wi * 0.5 * width * dx.abs();
                let e = x - self.x_root;
                let k = 12.0 * (1.0 / (tc * tc * tc) - 1.0 / (th * th * th));
                m.j0 += w * k;
                m.j1 += w * k * e;
                m.j2 += w * k * e * e;
                m.ja += w * (1.0 / tc - 1.0 / th);
            }
        }
        m
    }

    /// Cracked tooth compliance per unit width at contact roll φ_c for a crack bottom at
    /// half-thickness `hq` (direct evaluation; reference for the fast slice path).
    pub fn compliance_cracked(&self, phi_c: f64, hq: f64) -> Compliance {
        let mut m = self.healthy_moments(phi_c);
        m.add(&self.crack_moment_change(hq, phi_c), 1.0);
        self.combine(&m, &self.load(phi_c))
    }

    /// Tian's closed α-form (Tian 2004; Wu, Zuo & Parey 2008; paper Eqs. 8–10 in α) for an
    /// external tooth, per unit width, at contact roll φ_c; α1 = φ_c − α2 (= tan α_c − α2):
    /// - c_b = ∫ 3{1 + cos α1[(α2 − α) sin α − cos α]}² (α2 − α) cos α / (2E[sin α + (α2 − α) cos α]³) dα
    /// - c_s = ∫ 1.2(1 + ν)(α2 − α) cos α cos²α1 / (E[sin α + (α2 − α) cos α]) dα
    /// - c_a = ∫ (α2 − α) cos α sin²α1 / (2E[sin α + (α2 − α) cos α]) dα
    ///
    /// over α from −α1 (contact) to α2 − φ_root (α2 at the base circle), plus the straight root
    /// segment below the base circle, whose closed-form contribution is common to the general
    /// method.
    pub fn compliance_tian(&self, phi_c: f64) -> Compliance {
        assert_eq!(self.gear.kind, GearKind::External);
        let a2 = self.psi0;
        let a1 = phi_c - a2;
        let e = self.youngs_modulus;
        let nu = e / (2.0 * self.shear_modulus) - 1.0;
        let (s1, c1) = a1.sin_cos();
        let lo = -a1;
        let hi = a2 - self.phi_root;
        let bending = integrate(lo, hi, PANELS, |a| {
            let (s, c) = a.sin_cos();
            let num = 1.0 + c1 * ((a2 - a) * s - c);
            let den = s + (a2 - a) * c;
            3.0 * num * num * (a2 - a) * c / (2.0 * e * den * den * den)
        });
        let shear = integrate(lo, hi, PANELS, |a| {
            let (s, c) = a.sin_cos();
            1.2 * (1.0 + nu) * (a2 - a) * c * c1 * c1 / (e * (s + (a2 - a) * c))
        });
        let axial = integrate(lo, hi, PANELS, |a| {
            let (s, c) = a.sin_cos();
            (a2 - a) * c * s1 * s1 / (2.0 * e * (s + (a2 - a) * c))
        });
        let mut out = Compliance {
            bending,
            shear,
            axial,
        };
        if let Some((_, _, hb)) = self.straight {
            let st = self.combine(&self.straight_moments(2.0 * hb), &self.load(phi_c));
            out.bending += st.bending;
            out.shear += st.shear;
            out.axial += st.axial;
        }
        out
    }
}

/// Hertzian contact compliance per unit width, 4(1 − ν²)/(π E) (paper Eq. 11, so that
/// 1/k_h = 4(1 − ν²)/(π E W)); independent of the contact position (Yang & Lin 1987 as used by
/// Tian and Chen & Shao).
pub fn hertz_compliance_per_width(e: f64, nu: f64) -> f64 {
    4.0 * (1.0 - nu * nu) / (PI * e)
}

/// Sainsot, Velex & Duverger (2004) coefficients (A, B, C, D, E, F) for L*, M*, P*, Q*
/// (docs/stiffness.md, paper Eq. 12).
const SAINSOT: [[f64; 6]; 4] = [
    [-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045],
    [60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086],
    [-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236],
    [
        -6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904,
    ],
];

/// Validity ranges of the Sainsot fit, as quoted in docs/stiffness.md.
const SAINSOT_RANGE: [(&str, f64, f64); 4] = [
    ("L*", 6.82, 6.94),
    ("M*", 1.08, 3.29),
    ("P*", 2.56, 13.47),
    ("Q*", 0.141, 0.62),
];

/// The fillet-foundation (body) model of one gear: Sainsot, Velex & Duverger (2004), Eq. 12.
///
/// 1/k_f = cos²β/(W E) · [L*(u_f/S_f)² + M*(u_f/S_f) + P*(1 + Q* tan²β)], with
/// X*(h_f, θ_f) = A/θ_f² + B h_f² + C h_f/θ_f + D/θ_f + E h_f + F, h_f = R_f/r_int (external:
/// root radius over bore radius; internal: rim outer radius over root radius, our mirror-image
/// choice for the ring), θ_f the half tooth angle at the root circle, S_f = 2 R_f θ_f, u_f the
/// distance from the root circle to where the load line crosses the tooth centreline.
#[derive(Debug, Clone, PartialEq)]
pub struct Foundation {
    /// L*, M*, P*, Q*.
    pub coefficients: [f64; 4],
    /// h_f.
    pub h_f: f64,
    /// θ_f (rad).
    pub theta_f: f64,
    /// S_f (m).
    pub s_f: f64,
    /// Root radius R_f (m).
    pub root_radius: f64,
    /// External or internal.
    pub kind: GearKind,
    /// E (Pa).
    pub youngs_modulus: f64,
    /// Fit-range warnings (empty when inside the fitted range).
    pub warnings: Vec<String>,
}

impl Foundation {
    /// Foundation of `tooth` with inner radius `r_int` (bore of an external gear; outer rim
    /// radius of the ring). `name` labels warnings.
    pub fn new(tooth: &ToothModel, r_int: f64, name: &str) -> Self {
        let rf = tooth.gear.root_radius;
        let h_f = match tooth.gear.kind {
            GearKind::External => rf / r_int,
            GearKind::Internal => r_int / rf,
        };
        let th = tooth.root_half_angle();
        let mut coefficients = [0.0; 4];
        let mut warnings = Vec::new();
        for (k, c) in SAINSOT.iter().enumerate() {
            let v = c[0] / (th * th)
                + c[1] * h_f * h_f
                + c[2] * h_f / th
                + c[3] / th
                + c[4] * h_f
                + c[5];
            coefficients[k] = v;
            let (n, lo, hi) = SAINSOT_RANGE[k];
            if !(lo..=hi).contains(&v) {
                warnings.push(format!(
                    "{name}: Sainsot fillet-foundation coefficient {n} = {v:.4} lies outside its fitted \
                     range [{lo}, {hi}] (h_f = {h_f:.3}, θ_f = {:.2}°); the foundation term is extrapolated",
                    th.to_degrees()
                ));
            }
        }
        Self {
            coefficients,
            h_f,
            theta_f: th,
            s_f: 2.0 * rf * th,
            root_radius: rf,
            kind: tooth.gear.kind,
            youngs_modulus: tooth.youngs_modulus,
            warnings,
        }
    }

    /// Foundation compliance per unit width (m²/N) for a load (Eq. 12).
    #[inline]
    pub fn compliance(&self, l: &Load) -> f64 {
        let [lc, mc, pc, qc] = self.coefficients;
        let u = match self.kind {
            GearKind::External => l.x_cross - self.root_radius,
            GearKind::Internal => self.root_radius - l.x_cross,
        };
        let us = u / self.s_f;
        let (sb, cb) = l.beta.sin_cos();
        let tb = sb / cb;
        cb * cb / self.youngs_modulus * (lc * us * us + mc * us + pc * (1.0 + qc * tb * tb))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Independent brute-force integration over the radius r with the profile taken from
    /// `GearGeometry::half_tooth_angle` (not from `ToothModel::point`), composite Simpson with
    /// a numerical dx/dr: checks the φ-parameterised general integration for both tooth kinds.
    fn brute(t: &ToothModel, phi_c: f64) -> f64 {
        let g = t.gear;
        let rc = g.radius_at_roll(phi_c);
        let l = t.load(phi_c);
        let (sb, cb) = l.beta.sin_cos();
        let (r0, r1) = match g.kind {
            GearKind::External => (g.base_radius.max(g.root_radius), rc),
            GearKind::Internal => (rc, g.root_radius),
        };
        let xy = |r: f64| {
            let p = g.half_tooth_angle(r);
            (r * p.cos(), r * p.sin())
        };
        let n = 20_000;
        let dr = (r1 - r0) / n as f64;
        let mut sum = 0.0;
        for i in 0..=n {
            // Stay just inside [R_b, ...] for the derivative near the base circle.
            let r = (r0 + i as f64 * dr).clamp(r0 + 1e-12, r1);
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let e = 1e-9;
            let (x, h) = xy(r);
            let dxdr = ((xy((r + e).min(r1 + e)).0) - xy((r - e).max(g.base_radius)).0)
                / ((r + e).min(r1 + e) - (r - e).max(g.base_radius));
            let m = (x - l.x_c).abs() * cb - l.h_c * sb;
            let tt = 2.0 * h;
            let f = m * m * 12.0 / (tt * tt * tt) / t.youngs_modulus
                + (1.2 * cb * cb / t.shear_modulus + sb * sb / t.youngs_modulus) / tt;
            sum += w * f * dxdr.abs();
        }
        let mut c = sum * dr / 3.0;
        if let Some((_, _, hb)) = t.straight {
            c += t.combine(&t.straight_moments(2.0 * hb), &l).total();
        }
        c
    }

    #[test]
    fn general_integration_matches_brute_force() {
        let e = 2.068e11;
        for (kind, z) in [
            (GearKind::External, 30),
            (GearKind::External, 60),
            (GearKind::Internal, 70),
        ] {
            let g = GearGeometry::new(kind, z, 1.7e-3, 20f64.to_radians(), 1.0, 1.25);
            let t = ToothModel::new(&g, e, 0.3);
            let (lo, hi) = match kind {
                GearKind::External => (t.phi_root().max(0.05), t.phi_tip()),
                GearKind::Internal => (t.phi_tip(), t.phi_root()),
            };
            for k in 1..5 {
                let phi = lo + (hi - lo) * k as f64 / 5.0;
                let a = t.compliance(phi).total();
                let b = brute(&t, phi);
                assert!(
                    (a - b).abs() / b < 1e-5,
                    "{kind:?} Z={z} φ={phi}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn crack_reduces_sections_and_tian_sign_conventions_hold() {
        let g = GearGeometry::new(
            GearKind::External,
            30,
            1.7e-3,
            20f64.to_radians(),
            1.0,
            1.25,
        );
        let t = ToothModel::new(&g, 2.068e11, 0.3);
        let phi = 0.5;
        let h = t.compliance(phi).total();
        let mut last = h;
        for q in [0.2e-3, 0.6e-3, 1.0e-3, 1.4e-3] {
            let hq = t.root_half_thickness() - q * 60f64.to_radians().sin();
            let c = t.compliance_cracked(phi, hq).total();
            assert!(c > last, "deeper crack must be more compliant");
            last = c;
        }
        // Tian's α1 = tan α_c − α2 is the load angle β.
        let l = t.load(phi);
        assert!((l.beta - (phi - g.half_angle_at_base())).abs() < 1e-12);
        // The load line crosses the centreline at R_b / cos β (docs/stiffness.md, u_f).
        assert!((l.x_cross - g.base_radius / l.beta.cos()).abs() < 1e-12);
    }
}
