//! Involute spur-gear geometry of the planetary stage: tooth radii, contact paths along the
//! lines of action, contact ratios, tooth pairs in contact, assembly checks.
//!
//! Conventions (docs/stiffness.md):
//! - Standard teeth of module m, generation pressure angle α0, addendum h_a* m and dedendum
//!   (h_a* + c*) m taken from [`Gearbox`] (defaults 1 and 1.25). Pitch radius R_p = mZ/2, base
//!   radius R_b = R_p cos α0. External: tip R_a = R_p + h_a* m, root R_f = R_p − (h_a*+c*) m.
//!   Internal (ring): tip R_a = R_p − h_a* m, root R_f = R_p + (h_a*+c*) m.
//! - **Working pressure angle of the contact path.** The gears are unshifted and mounted at the
//!   standard centre distance a = m(Z_s + Z_p)/2 = m(Z_r − Z_p)/2, so the working pressure angle
//!   of both tooth contacts is α_w = α0 (20° for Chen & Shao 2013). The 21.34° of the paper's
//!   Table 2 (`Gearbox::mesh_pressure_angle`) is only the direction of the mesh springs in the
//!   lumped model and is *not* used here (docs/stiffness.md).
//! - Contact is parameterised by the roll distance s along the line of action, measured from the
//!   tangent point on the base circle of each gear; the roll parameter of a gear is φ = s/R_b =
//!   tan α_c (α_c the pressure angle at the contact radius r = R_b √(1 + φ²)).
//! - Sun–planet (external pair, sun driving): s_sun runs from a sin α_w − √(R_ap² − R_bp²) (planet
//!   tip) to √(R_as² − R_bs²) (sun tip); s_planet = a sin α_w − s_sun.
//! - Ring–planet (internal pair, planet driving the fixed ring in the carrier frame): s_p runs
//!   from √(R_ar² − R_br²) − a sin α_w (ring tip) to √(R_ap² − R_bp²) (planet tip);
//!   s_ring = s_p + a sin α_w.
//! - Mesh-cycle coordinate h (brief contract): pair j (tooth j of the indexed gear) enters at
//!   h = j and leaves at h = j + ε; its roll position inside the path is τ = h − j ∈ [0, ε),
//!   s = s_start + τ p_b with base pitch p_b = 2πR_b/Z = π m cos α0.

use crate::config::Gearbox;
use crate::error::{Error, Result};
use crate::units::inv;
use std::f64::consts::PI;

/// External (sun, planet) or internal (ring) teeth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GearKind {
    /// Teeth on the outside of the blank.
    External,
    /// Teeth on the inside of a rim (ring gear).
    Internal,
}

/// The two kinds of mesh in a planetary stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MeshKind {
    /// Sun–planet (external pair).
    SunPlanet,
    /// Ring–planet (internal pair).
    RingPlanet,
}

impl MeshKind {
    /// Short name used in messages, CSV and JSON ("sun-planet" / "ring-planet").
    pub fn name(self) -> &'static str {
        match self {
            MeshKind::SunPlanet => "sun-planet",
            MeshKind::RingPlanet => "ring-planet",
        }
    }
}

/// Geometry of one standard involute spur gear (SI: m, rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GearGeometry {
    /// External or internal teeth.
    pub kind: GearKind,
    /// Number of teeth Z.
    pub teeth: u32,
    /// Module m (m).
    pub module: f64,
    /// Generation pressure angle α0 (rad).
    pub pressure_angle: f64,
    /// Pitch radius R_p = mZ/2 (m).
    pub pitch_radius: f64,
    /// Base radius R_b = R_p cos α0 (m).
    pub base_radius: f64,
    /// Tip (addendum) radius (m): R_p + h_a* m external, R_p − h_a* m internal.
    pub tip_radius: f64,
    /// Root (dedendum) radius (m): R_p − (h_a*+c*) m external, R_p + (h_a*+c*) m internal.
    pub root_radius: f64,
    /// Base pitch p_b = 2πR_b/Z (m).
    pub base_pitch: f64,
}

impl GearGeometry {
    /// A standard gear. `addendum` = h_a*, `dedendum` = h_a* + c* (coefficients of m).
    pub fn new(
        kind: GearKind,
        teeth: u32,
        module: f64,
        pressure_angle: f64,
        addendum: f64,
        dedendum: f64,
    ) -> Self {
        let rp = module * teeth as f64 / 2.0;
        let rb = rp * pressure_angle.cos();
        let (ra, rf) = match kind {
            GearKind::External => (rp + addendum * module, rp - dedendum * module),
            GearKind::Internal => (rp - addendum * module, rp + dedendum * module),
        };
        Self {
            kind,
            teeth,
            module,
            pressure_angle,
            pitch_radius: rp,
            base_radius: rb,
            tip_radius: ra,
            root_radius: rf,
            base_pitch: 2.0 * PI * rb / teeth as f64,
        }
    }

    /// The sun of a gearbox.
    pub fn sun(gb: &Gearbox) -> Self {
        Self::of(gb, GearKind::External, gb.sun.teeth)
    }

    /// A planet of a gearbox.
    pub fn planet(gb: &Gearbox) -> Self {
        Self::of(gb, GearKind::External, gb.planet.teeth)
    }

    /// The ring of a gearbox.
    pub fn ring(gb: &Gearbox) -> Self {
        Self::of(gb, GearKind::Internal, gb.ring.teeth)
    }

    fn of(gb: &Gearbox, kind: GearKind, teeth: u32) -> Self {
        Self::new(
            kind,
            teeth,
            gb.module,
            gb.generation_pressure_angle,
            gb.addendum_coefficient,
            gb.dedendum_coefficient,
        )
    }

    /// Half tooth angle at the base circle of an external tooth, α2 = π/(2Z) + inv α0 (rad)
    /// (Tian 2004; docs/stiffness.md). For an internal tooth this is the half *space* angle.
    pub fn half_angle_at_base(&self) -> f64 {
        PI / (2.0 * self.teeth as f64) + inv(self.pressure_angle)
    }

    /// Half tooth angle ψ(r) at radius r ≥ R_b (rad), measured from the tooth centreline:
    /// external ψ = π/(2Z) + inv α0 − inv α(r); internal ψ_r = π/(2Z) − inv α0 + inv α(r),
    /// with α(r) = arccos(R_b/r).
    pub fn half_tooth_angle(&self, r: f64) -> f64 {
        let a = (self.base_radius / r).clamp(-1.0, 1.0).acos();
        let z = PI / (2.0 * self.teeth as f64);
        match self.kind {
            GearKind::External => z + inv(self.pressure_angle) - inv(a),
            GearKind::Internal => z - inv(self.pressure_angle) + inv(a),
        }
    }

    /// Roll parameter φ = tan α(r) = √(r²/R_b² − 1) of radius r (0 below the base circle).
    pub fn roll_at(&self, r: f64) -> f64 {
        ((r / self.base_radius).powi(2) - 1.0).max(0.0).sqrt()
    }

    /// Radius of roll parameter φ: R_b √(1 + φ²).
    pub fn radius_at_roll(&self, phi: f64) -> f64 {
        self.base_radius * (1.0 + phi * phi).sqrt()
    }
}

/// Contact of one tooth pair at roll position τ (mesh cycles since the pair entered contact).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    /// Roll parameter φ = s/R_b on the central gear (sun or ring).
    pub roll_central: f64,
    /// Roll parameter on the planet.
    pub roll_planet: f64,
    /// Contact radius on the central gear (m).
    pub radius_central: f64,
    /// Contact radius on the planet (m).
    pub radius_planet: f64,
}

/// Contact path of one mesh (sun–planet or ring–planet) along its line of action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshGeometry {
    /// Which mesh.
    pub kind: MeshKind,
    /// Sun (SunPlanet) or ring (RingPlanet).
    pub central: GearGeometry,
    /// The planet.
    pub planet: GearGeometry,
    /// Centre distance a (m): m(Z_s+Z_p)/2, or m(Z_r−Z_p)/2 for the internal pair.
    pub centre_distance: f64,
    /// Working pressure angle α_w of the contact path (rad); α0 at the standard centre distance.
    pub working_pressure_angle: f64,
    /// Roll distance on the *driving* gear's line of action at which contact starts (m):
    /// s_sun for the sun–planet mesh, s_planet for the ring–planet mesh.
    pub path_start: f64,
    /// Roll distance at which contact ends (m), same measure as `path_start`.
    pub path_end: f64,
    /// Roll distance of the pitch point, same measure (m).
    pub pitch_point: f64,
    /// Base pitch p_b (m) (equal on both gears).
    pub base_pitch: f64,
    /// Contact ratio ε = (path_end − path_start)/p_b.
    pub contact_ratio: f64,
}

impl MeshGeometry {
    /// Build and check the contact path of mesh `kind` of a gearbox.
    ///
    /// Errors (`Error::Input`) when the geometry cannot mesh: contact ratio below 1, contact
    /// below a base circle (involute interference), or an internal tip inside its base circle.
    pub fn new(gb: &Gearbox, kind: MeshKind) -> Result<Self> {
        let planet = GearGeometry::planet(gb);
        let aw = gb.generation_pressure_angle;
        let g = match kind {
            MeshKind::SunPlanet => {
                let sun = GearGeometry::sun(gb);
                let a = sun.pitch_radius + planet.pitch_radius;
                let asin = a * aw.sin();
                let start = asin - tip_roll(&planet);
                let end = tip_roll(&sun);
                Self {
                    kind,
                    central: sun,
                    planet,
                    centre_distance: a,
                    working_pressure_angle: aw,
                    path_start: start,
                    path_end: end,
                    pitch_point: sun.base_radius * aw.tan(),
                    base_pitch: sun.base_pitch,
                    contact_ratio: (end - start) / sun.base_pitch,
                }
            }
            MeshKind::RingPlanet => {
                let ring = GearGeometry::ring(gb);
                if ring.tip_radius <= ring.base_radius {
                    return Err(Error::input(
                        "gearbox.ring.teeth",
                        format!(
                            "ring tip radius {:.3} mm lies inside its base circle {:.3} mm: no involute \
                             flank at the tip; use more ring teeth or a larger pressure angle",
                            ring.tip_radius * 1e3,
                            ring.base_radius * 1e3
                        ),
                    ));
                }
                let a = ring.pitch_radius - planet.pitch_radius;
                let asin = a * aw.sin();
                let start = tip_roll(&ring) - asin;
                let end = tip_roll(&planet);
                Self {
                    kind,
                    central: ring,
                    planet,
                    centre_distance: a,
                    working_pressure_angle: aw,
                    path_start: start,
                    path_end: end,
                    pitch_point: planet.base_radius * aw.tan(),
                    base_pitch: planet.base_pitch,
                    contact_ratio: (end - start) / planet.base_pitch,
                }
            }
        };
        g.check()?;
        Ok(g)
    }

    fn check(&self) -> Result<()> {
        let field = match self.kind {
            MeshKind::SunPlanet => "gearbox.sun.teeth",
            MeshKind::RingPlanet => "gearbox.ring.teeth",
        };
        if self.contact_ratio.is_nan() || self.contact_ratio < 1.0 {
            return Err(Error::input(
                field,
                format!(
                    "{} contact ratio {:.3} is below 1: the teeth cannot transmit continuous motion",
                    self.kind.name(),
                    self.contact_ratio
                ),
            ));
        }
        for (tau, which) in [(0.0, "start"), (self.contact_ratio, "end")] {
            let c = self.contact(tau);
            if c.roll_central < -1e-12 || c.roll_planet < -1e-12 {
                return Err(Error::input(
                    field,
                    format!(
                        "{} contact at the {which} of the path falls below a base circle \
                         (involute interference); increase the tooth numbers",
                        self.kind.name()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Contact point of a pair at roll position τ ∈ [0, ε] mesh cycles after it entered.
    #[inline]
    pub fn contact(&self, tau: f64) -> ContactPoint {
        let s = self.path_start + tau * self.base_pitch;
        let asin = self.centre_distance * self.working_pressure_angle.sin();
        let (sc, sp) = match self.kind {
            MeshKind::SunPlanet => (s, asin - s),
            MeshKind::RingPlanet => (s + asin, s),
        };
        let rc = self.central.base_radius;
        let rp = self.planet.base_radius;
        let (phc, php) = (sc / rc, sp / rp);
        ContactPoint {
            roll_central: phc,
            roll_planet: php,
            radius_central: rc * (1.0 + phc * phc).sqrt(),
            radius_planet: rp * (1.0 + php * php).sqrt(),
        }
    }

    /// Roll position τ (mesh cycles after entry) at which a pair passes the pitch point.
    pub fn pitch_point_tau(&self) -> f64 {
        (self.pitch_point - self.path_start) / self.base_pitch
    }

    /// Tooth pairs in contact at mesh-cycle coordinate h: every j with 0 ≤ h − j < ε, as
    /// (j, τ = h − j). Between 1 and ⌈ε⌉ pairs; at most 4 are returned (ε < 4 always holds
    /// for spur gears).
    pub fn pairs_in_contact(&self, h: f64) -> impl Iterator<Item = (i64, f64)> {
        let eps = self.contact_ratio;
        let j_max = h.floor() as i64;
        let j_min = (h - eps).floor() as i64 + 1;
        (j_min..=j_max).map(move |j| (j, h - j as f64))
    }

    /// Number of pairs in contact at h.
    pub fn pairs_count(&self, h: f64) -> usize {
        self.pairs_in_contact(h).count()
    }

    /// The positions in [0, period) where the number of pairs changes: entries at j and exits
    /// at j + ε (mod period), j = 0..period.
    pub fn jumps(&self, period_cycles: u32) -> Vec<f64> {
        let p = period_cycles as f64;
        let mut v = Vec::with_capacity(2 * period_cycles as usize);
        for j in 0..period_cycles {
            v.push(j as f64);
            let e = j as f64 + self.contact_ratio;
            v.push(e - p * (e / p).floor());
        }
        v.sort_by(|a, b| a.total_cmp(b));
        v
    }
}

fn tip_roll(g: &GearGeometry) -> f64 {
    (g.tip_radius * g.tip_radius - g.base_radius * g.base_radius)
        .max(0.0)
        .sqrt()
}

/// Contact ratio ε of a mesh (standard centre distance, α_w = α0).
pub fn contact_ratio(gb: &Gearbox, kind: MeshKind) -> Result<f64> {
    Ok(MeshGeometry::new(gb, kind)?.contact_ratio)
}

/// Tip clearance of neighbouring planets: planets i and i+1 (cyclically) at carrier angles
/// ψ_i, ψ_{i+1} sit on the carrier circle of radius r_c = m (Z_s + Z_p)/2, so their centres are
/// 2 r_c sin(Δψ/2) apart, and their tip circles (radius R_a,p = r_p + h_a m) clear each other
/// only when 2 r_c sin(Δψ/2) > 2 R_a,p, i.e. Δψ > 2 asin(R_a,p / r_c). Lengths in m, angles in
/// rad (the adjacency condition of planetary stages). An error names `gearbox.planets`
/// (equal spacing) or `gearbox.planet_angles_deg` (given angles) and the smallest gap allowed.
pub fn check_planet_clearance(gb: &Gearbox) -> Result<()> {
    let n = gb.planets;
    if n < 2 {
        return Ok(());
    }
    let rc = gb.carrier_radius();
    let ra = GearGeometry::planet(gb).tip_radius;
    let min_gap = if ra < rc { 2.0 * (ra / rc).asin() } else { PI };
    for i in 0..n {
        let a = gb.planet_angles[i];
        let b = if i + 1 < n {
            gb.planet_angles[i + 1]
        } else {
            gb.planet_angles[0] + 2.0 * PI
        };
        let gap = b - a;
        let spacing = 2.0 * rc * (gap / 2.0).sin();
        if spacing <= 2.0 * ra {
            let max_planets = (2.0 * PI / min_gap).ceil() as usize - 1;
            let (field, what) = if gb.equally_spaced {
                (
                    "gearbox.planets",
                    format!(
                        "{n} equally spaced planets overlap: at most {max_planets} fit this gearbox"
                    ),
                )
            } else {
                (
                    "gearbox.planet_angles_deg",
                    format!(
                        "planets {} and {} are {:.2}° apart and overlap",
                        i + 1,
                        (i + 1) % n + 1,
                        gap.to_degrees()
                    ),
                )
            };
            return Err(Error::input(
                field,
                format!(
                    "{what} (centre spacing {:.2} mm ≤ planet tip diameter {:.2} mm); neighbouring \
                     planets need at least {:.2}° between them",
                    spacing * 1e3,
                    2.0 * ra * 1e3,
                    min_gap.to_degrees()
                ),
            ));
        }
    }
    Ok(())
}

/// Assembly checks of the stage: coaxial tooth numbers (Z_r = Z_s + 2Z_p at standard centre
/// distance), equal-spacing condition (Z_s + Z_r)/N integer when spaced equally, tip clearance
/// between neighbouring planets (2 r_c sin(Δψ/2) > 2 R_a,p for the smallest angular gap Δψ), and
/// both meshes buildable (contact ratio ≥ 1, no interference).
pub fn check_assembly(gb: &Gearbox) -> Result<()> {
    let (zs, zr, zp) = (gb.sun.teeth, gb.ring.teeth, gb.planet.teeth);
    if zr != zs + 2 * zp {
        return Err(Error::input(
            "gearbox.ring.teeth",
            format!(
                "must equal sun.teeth + 2·planet.teeth = {} for coaxial standard gears, got {zr}",
                zs + 2 * zp
            ),
        ));
    }
    let n = gb.planets;
    if gb.equally_spaced && (zs + zr) % n as u32 != 0 {
        return Err(Error::input(
            "gearbox.planets",
            format!("equal spacing needs (Z_s + Z_r)/N integer; ({zs} + {zr})/{n} is not"),
        ));
    }
    check_planet_clearance(gb)?;
    MeshGeometry::new(gb, MeshKind::SunPlanet)?;
    MeshGeometry::new(gb, MeshKind::RingPlanet)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ConfigFile;

    fn chen() -> Gearbox {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/datasets/chen2013.toml"
        ))
        .unwrap();
        ConfigFile::parse(&text, "chen2013.toml")
            .unwrap()
            .gearbox()
            .unwrap()
    }

    #[test]
    fn radii_of_table2() {
        let gb = chen();
        let s = GearGeometry::sun(&gb);
        let r = GearGeometry::ring(&gb);
        let p = GearGeometry::planet(&gb);
        // Table 2 base radii 0.024, 0.056, 0.016 m (rounded).
        assert!((s.base_radius - 0.024).abs() < 1e-4);
        assert!((r.base_radius - 0.056).abs() < 1e-4);
        assert!((p.base_radius - 0.016).abs() < 1e-4);
        assert!((s.tip_radius - 0.0272).abs() < 1e-12);
        assert!((s.root_radius - 0.023375).abs() < 1e-12);
        assert!((r.tip_radius - 0.0578).abs() < 1e-12);
        assert!((r.root_radius - 0.061625).abs() < 1e-12);
        // Half tooth angle: continuous, ψ(R_b) = α2 for external teeth.
        assert!((s.half_tooth_angle(s.base_radius) - s.half_angle_at_base()).abs() < 1e-12);
        // Internal tooth widens toward its root.
        assert!(r.half_tooth_angle(r.root_radius) > r.half_tooth_angle(r.tip_radius));
        // At the pitch circle a tooth is half a circular pitch thick: ψ(R_p) = π/(2Z).
        for g in [s, r, p] {
            let z = PI / (2.0 * g.teeth as f64);
            assert!((g.half_tooth_angle(g.pitch_radius) - z).abs() < 1e-12);
        }
    }

    #[test]
    fn contact_paths_and_ratios() {
        let gb = chen();
        let sp = MeshGeometry::new(&gb, MeshKind::SunPlanet).unwrap();
        let rp = MeshGeometry::new(&gb, MeshKind::RingPlanet).unwrap();
        // Hand computation (m = 1.7 mm, 20°): ε_sp ≈ 1.605, ε_rp ≈ 1.914.
        assert!(
            (sp.contact_ratio - 1.605).abs() < 2e-3,
            "{}",
            sp.contact_ratio
        );
        assert!(
            (rp.contact_ratio - 1.914).abs() < 2e-3,
            "{}",
            rp.contact_ratio
        );
        // The path ends at the tips and passes the pitch point.
        let c0 = sp.contact(0.0);
        let c1 = sp.contact(sp.contact_ratio);
        assert!((c0.radius_planet - sp.planet.tip_radius).abs() < 1e-12);
        assert!((c1.radius_central - sp.central.tip_radius).abs() < 1e-12);
        let t = sp.pitch_point_tau();
        assert!(t > 0.0 && t < sp.contact_ratio);
        let cp = sp.contact(t);
        assert!((cp.radius_central - sp.central.pitch_radius).abs() < 1e-12);
        assert!((cp.radius_planet - sp.planet.pitch_radius).abs() < 1e-12);
        let r0 = rp.contact(0.0);
        let r1 = rp.contact(rp.contact_ratio);
        assert!((r0.radius_central - rp.central.tip_radius).abs() < 1e-12);
        assert!((r1.radius_planet - rp.planet.tip_radius).abs() < 1e-12);
        let cp = rp.contact(rp.pitch_point_tau());
        assert!((cp.radius_central - rp.central.pitch_radius).abs() < 1e-12);
        assert!((cp.radius_planet - rp.planet.pitch_radius).abs() < 1e-12);
    }

    #[test]
    fn pairs_follow_the_entry_convention() {
        let gb = chen();
        let sp = MeshGeometry::new(&gb, MeshKind::SunPlanet).unwrap();
        let e = sp.contact_ratio;
        // Double contact on [j, j − 1 + ε), single on [j − 1 + ε, j + 1).
        let v: Vec<_> = sp.pairs_in_contact(3.2).collect();
        assert_eq!(v.len(), 2);
        assert_eq!(v[0].0, 2);
        assert_eq!(v[1].0, 3);
        assert!((v[1].1 - 0.2).abs() < 1e-12);
        assert_eq!(sp.pairs_count(3.0 + (e - 1.0) + 1e-9), 1);
        assert_eq!(sp.pairs_count(3.0 + (e - 1.0) - 1e-9), 2);
        for i in 0..1000 {
            let h = -5.0 + 10.0 * i as f64 / 1000.0;
            let n = sp.pairs_count(h);
            assert!((1..=2).contains(&n));
        }
        let j = sp.jumps(1);
        assert_eq!(j.len(), 2);
        assert!((j[1] - (e - 1.0)).abs() < 1e-12);
    }

    #[test]
    fn assembly_checks() {
        let gb = chen();
        check_assembly(&gb).unwrap();
        let mut bad = gb.clone();
        bad.planets = 7;
        bad.planet_angles = (0..7).map(|i| 2.0 * PI * i as f64 / 7.0).collect();
        bad.equally_spaced = false;
        let e = check_assembly(&bad).unwrap_err();
        assert!(e.is_input());
        // Given angles (not equally spaced): the error names them and the pair that overlaps.
        assert!(
            e.to_string().contains("gearbox.planet_angles_deg")
                && e.to_string().contains("planets 1 and 2"),
            "{e}"
        );
        bad.equally_spaced = true;
        let e = check_assembly(&bad).unwrap_err();
        assert!(e.to_string().contains("gearbox.planets"), "{e}");
    }
}
