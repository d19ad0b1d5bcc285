//! Mesh stiffness: potential-energy tooth compliance, root crack, angle-dependent tables
//! (Chen & Shao 2013 Sec. 2.2, Eqs. 8–21; docs/stiffness.md, docs/phasing.md).
//!
//! One tooth pair in contact at roll position τ (mesh cycles since the pair entered contact):
//!
//! 1/k(τ) = 1/k_h + Σ_{gear 1,2} (1/k_b + 1/k_s + 1/k_a + 1/k_f)      (Eq. 13; Eq. 16 with a crack)
//!
//! and the mesh stiffness at mesh-cycle coordinate h is the sum over the pairs in contact
//! (`MeshGeometry::pairs_in_contact`). Tables follow the brief's convention: pair j (tooth j of
//! the table's indexed gear) enters contact at h = j, so a cracked tooth t lowers K on
//! [t, t + ε) modulo the tooth count Z of the cracked gear, which is the table's period.
//!
//! Modelling choices (documented here, used everywhere):
//! - Working pressure angle of the contact path α_w = α0 (standard centre distance); see
//!   [`crate::geometry`].
//! - The sun drives the planets; in the carrier frame the planets drive the ring. Each mesh uses
//!   one flank of the planet teeth; the flanks are symmetric, so one tooth model serves both.
//! - Fillet-foundation (Sainsot et al. 2004, Eq. 12) for the sun and the planets with their bore
//!   radii. The ring follows the paper ("neglecting the deformation of the ring gear rim"): no
//!   foundation term unless `gearbox.ring_rim_radius_mm` is given, in which case the same fit is
//!   used mirror-wise with h_f = R_rim/R_f. The potential-energy ring–planet stiffness reaches the
//!   Table 3 value k_rp = 7.283e8 N/m without the ring term (the planet bore is the knob), so the
//!   Chen & Shao preset leaves the rim rigid; see [`BoreRadii::of`] and `datasets/chen2013.toml`.
//! - A crack on a sun tooth weakens the sun–planet mesh of every planet; a crack on a planet
//!   tooth weakens that planet's sun–planet mesh and, only with
//!   `gearbox.planet_crack_on_ring_mesh = true`, also its ring–planet mesh (default false, as in
//!   the paper). A crack leaves Hertz and foundation terms healthy.
//! - `gearbox.mesh_stiffness_n_per_m` replaces the whole model by constant tables (a crack is
//!   then ignored).
//!
//! Speed: the healthy tooth and foundation compliances along the contact path are integrated
//! once per gearbox and stored as Chebyshev interpolants of τ; a crack recomputes only the
//! cracked tooth over its contact interval (slice method, see [`crack`]). Tables are cached per
//! (gearbox geometry × mesh × crack) in a process-wide map, cracked ones at most
//! [`CRACKED_CACHE_LIMIT`] at a time (a dataset draws a new crack for nearly every run).

pub mod crack;
pub mod quad;
pub mod table;
pub mod tooth;

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

pub use crate::geometry::MeshKind;
pub use table::MeshTable;

use crate::config::{Crack, CrackSite, Fault, Gearbox};
use crate::error::{Error, Result};
use crate::geometry::{GearGeometry, MeshGeometry};
use crack::CrackedTooth;
use quad::Cheb;
use tooth::{hertz_compliance_per_width, Foundation, ToothModel};

/// Which gear of a mesh carries the crack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CrackedGear {
    /// A sun tooth (sun–planet mesh).
    Sun,
    /// A planet tooth (sun–planet mesh; ring–planet mesh when enabled).
    Planet,
}

/// Cells per mesh cycle of the tables (piecewise cubic, refined automatically near jumps).
pub const CELLS_PER_CYCLE: u32 = 32;

/// Chebyshev nodes of the healthy compliance interpolants along the contact path.
const CHEB_NODES: usize = 28;

/// Bore radius of the sun, bore of the planets and outer rim radius of the ring used by the
/// fillet-foundation terms (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoreRadii {
    /// Sun bore radius (m).
    pub sun: f64,
    /// Planet bore radius (m).
    pub planet: f64,
    /// Ring rim outer radius (m); `None` = rigid rim, no ring foundation term (the paper).
    pub ring_rim: Option<f64>,
}

/// Default sun bore as a fraction of its root radius.
pub const DEFAULT_SUN_BORE_FRACTION: f64 = 0.379;
/// Default planet bore as a fraction of its root radius.
pub const DEFAULT_PLANET_BORE_FRACTION: f64 = 0.379;

impl BoreRadii {
    /// Radii of a gearbox: the configured `sun_bore_radius_mm`, `planet_bore_radius_mm`,
    /// `ring_rim_radius_mm`, or when absent the default rule: bores at
    /// [`DEFAULT_SUN_BORE_FRACTION`] / [`DEFAULT_PLANET_BORE_FRACTION`] of the root radius (the
    /// fractions that calibrate the Chen & Shao gearbox to Table 3) and a rigid ring rim.
    pub fn of(gb: &Gearbox) -> Result<Self> {
        let s = GearGeometry::sun(gb);
        let p = GearGeometry::planet(gb);
        let r = GearGeometry::ring(gb);
        let b = Self {
            sun: gb
                .sun_bore_radius
                .unwrap_or(DEFAULT_SUN_BORE_FRACTION * s.root_radius),
            planet: gb
                .planet_bore_radius
                .unwrap_or(DEFAULT_PLANET_BORE_FRACTION * p.root_radius),
            ring_rim: gb.ring_rim_radius,
        };
        for (field, v, lo, hi) in [
            ("gearbox.sun_bore_radius_mm", b.sun, 0.0, s.root_radius),
            (
                "gearbox.planet_bore_radius_mm",
                b.planet,
                0.0,
                p.root_radius,
            ),
        ] {
            if !(v > lo && v < hi) {
                return Err(Error::input(
                    field,
                    format!(
                        "must be in (0, {:.4}) mm (below the root radius), got {:.4} mm",
                        hi * 1e3,
                        v * 1e3
                    ),
                ));
            }
        }
        if b.ring_rim.is_some_and(|v| v.is_nan() || v <= r.root_radius) {
            return Err(Error::input(
                "gearbox.ring_rim_radius_mm",
                format!(
                    "must exceed the ring root radius {:.4} mm, got {:.4} mm",
                    r.root_radius * 1e3,
                    b.ring_rim.unwrap_or(0.0) * 1e3
                ),
            ));
        }
        Ok(b)
    }
}

/// The potential-energy model of one mesh of a gearbox, with the healthy compliances along the
/// contact path precomputed.
#[derive(Debug, Clone)]
pub struct MeshModel {
    /// Contact path.
    pub geometry: MeshGeometry,
    /// Tooth of the central gear (sun or ring).
    pub central: ToothModel,
    /// Planet tooth.
    pub planet: ToothModel,
    /// Foundation of the central gear (`None`: rigid ring rim).
    pub central_foundation: Option<Foundation>,
    /// Foundation of the planet.
    pub planet_foundation: Foundation,
    /// Face width W (m).
    pub face_width: f64,
    /// Hertz compliance per unit width (m²/N).
    pub hertz: f64,
    cc: Cheb,
    cp: Cheb,
    fc: Cheb,
    fp: Cheb,
    healthy_mean: f64,
    warnings: Vec<String>,
}

impl MeshModel {
    /// Build the model of mesh `kind` (uncached; see [`mesh_model`] for the cached one).
    pub fn new(gb: &Gearbox, kind: MeshKind) -> Result<Self> {
        let geometry = MeshGeometry::new(gb, kind)?;
        let bores = BoreRadii::of(gb)?;
        let (e, nu) = (gb.youngs_modulus, gb.poisson_ratio);
        let central = ToothModel::new(&geometry.central, e, nu);
        let planet = ToothModel::new(&geometry.planet, e, nu);
        let central_foundation = match kind {
            MeshKind::SunPlanet => Some(Foundation::new(&central, bores.sun, "sun")),
            MeshKind::RingPlanet => bores.ring_rim.map(|r| Foundation::new(&central, r, "ring")),
        };
        let planet_foundation = Foundation::new(&planet, bores.planet, "planet");
        let eps = geometry.contact_ratio;
        let g = geometry;
        let cc = Cheb::new(0.0, eps, CHEB_NODES, |t| {
            central.compliance(g.contact(t).roll_central).total()
        });
        let cp = Cheb::new(0.0, eps, CHEB_NODES, |t| {
            planet.compliance(g.contact(t).roll_planet).total()
        });
        let fc = Cheb::new(0.0, eps, CHEB_NODES, |t| {
            central_foundation.as_ref().map_or(0.0, |f| {
                f.compliance(&central.load(g.contact(t).roll_central))
            })
        });
        let fp = Cheb::new(0.0, eps, CHEB_NODES, |t| {
            planet_foundation.compliance(&planet.load(g.contact(t).roll_planet))
        });
        let mut warnings = central_foundation
            .as_ref()
            .map(|f| f.warnings.clone())
            .unwrap_or_default();
        warnings.extend(planet_foundation.warnings.iter().cloned());
        let mut m = Self {
            geometry,
            central,
            planet,
            central_foundation,
            planet_foundation,
            face_width: gb.face_width,
            hertz: hertz_compliance_per_width(e, nu),
            cc,
            cp,
            fc,
            fp,
            healthy_mean: 0.0,
            warnings,
        };
        m.healthy_mean = m.healthy_table()?.mean();
        Ok(m)
    }

    /// Mean of the healthy mesh stiffness over a mesh cycle (N/m).
    pub fn healthy_mean(&self) -> f64 {
        self.healthy_mean
    }

    /// Warnings of the model (Sainsot fit used outside its range), as data.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Contact ratio ε.
    pub fn contact_ratio(&self) -> f64 {
        self.geometry.contact_ratio
    }

    /// Compliance terms of a healthy pair at τ, per unit width (m²/N):
    /// (Hertz, central tooth b+s+a, central foundation, planet tooth b+s+a, planet foundation).
    pub fn pair_terms(&self, tau: f64) -> [f64; 5] {
        [
            self.hertz,
            self.cc.eval(tau),
            self.fc.eval(tau),
            self.cp.eval(tau),
            self.fp.eval(tau),
        ]
    }

    /// Healthy single-pair stiffness at τ ∈ [0, ε) (N/m), Eq. 13, from the interpolants.
    #[inline]
    pub fn pair_stiffness(&self, tau: f64) -> f64 {
        let c = self.hertz
            + self.cc.eval(tau)
            + self.fc.eval(tau)
            + self.cp.eval(tau)
            + self.fp.eval(tau);
        self.face_width / c
    }

    /// Healthy single-pair stiffness at τ by direct integration (no interpolation), N/m.
    pub fn pair_stiffness_direct(&self, tau: f64) -> f64 {
        let c = self.geometry.contact(tau);
        let lc = self.central.load(c.roll_central);
        let lp = self.planet.load(c.roll_planet);
        let comp = self.hertz
            + self.central.compliance(c.roll_central).total()
            + self
                .central_foundation
                .as_ref()
                .map_or(0.0, |f| f.compliance(&lc))
            + self.planet.compliance(c.roll_planet).total()
            + self.planet_foundation.compliance(&lp);
        self.face_width / comp
    }

    /// Cracked single-pair stiffness at τ (N/m), Eq. 16: the cracked tooth's bending, shear and
    /// axial compliance from the slice integral, everything else healthy.
    pub fn cracked_pair_stiffness(&self, tau: f64, gear: CrackedGear, ct: &CrackedTooth) -> f64 {
        let c = self.geometry.contact(tau);
        let w = self.face_width;
        let mut comp = (self.hertz + self.fc.eval(tau) + self.fp.eval(tau)) / w;
        match gear {
            CrackedGear::Sun => {
                let l = self.central.load(c.roll_central);
                comp += ct.compliance(&l, self.cc.eval(tau)) + self.cp.eval(tau) / w;
            }
            CrackedGear::Planet => {
                let l = self.planet.load(c.roll_planet);
                comp += ct.compliance(&l, self.cp.eval(tau)) + self.cc.eval(tau) / w;
            }
        }
        1.0 / comp
    }

    /// Healthy mesh stiffness at h (N/m): sum over the pairs in contact.
    pub fn healthy_stiffness(&self, h: f64) -> f64 {
        self.geometry
            .pairs_in_contact(h)
            .map(|(_, tau)| self.pair_stiffness(tau))
            .sum()
    }

    /// Healthy table, period 1 cycle.
    pub fn healthy_table(&self) -> Result<MeshTable> {
        MeshTable::from_fn(1, CELLS_PER_CYCLE, &self.geometry.jumps(1), |h| {
            self.healthy_stiffness(h)
        })
    }

    /// The tooth model of the cracked gear in this mesh, or `None` if it is not part of it.
    pub fn cracked_tooth_model(&self, gear: CrackedGear) -> Option<&ToothModel> {
        match (self.geometry.kind, gear) {
            (MeshKind::SunPlanet, CrackedGear::Sun) => Some(&self.central),
            (_, CrackedGear::Planet) => Some(&self.planet),
            (MeshKind::RingPlanet, CrackedGear::Sun) => None,
        }
    }

    /// Table with tooth `tooth` of `gear` cracked (uncached). Period Z of the cracked gear;
    /// `field` prefixes error field names (e.g. `cracks.crack2.D.`). A gear that is not part of
    /// this mesh (a sun crack on the ring–planet mesh) gives the healthy table.
    pub fn cracked_table(
        &self,
        gear: CrackedGear,
        tooth: u32,
        crack: &Crack,
        field: &str,
    ) -> Result<MeshTable> {
        let Some(tm) = self.cracked_tooth_model(gear) else {
            return self.healthy_table();
        };
        let z = tm.gear.teeth;
        if tooth >= z {
            return Err(Error::input(
                format!("{field}tooth"),
                format!("tooth index must be in [0, {}], got {tooth}", z - 1),
            ));
        }
        let ct = CrackedTooth::new(tm, self.face_width, crack, field)?;
        let healthy_mean = self.healthy_mean;
        let zi = z as i64;
        let t = tooth as i64;
        let table = MeshTable::from_fn(z, CELLS_PER_CYCLE, &self.geometry.jumps(z), |h| {
            self.geometry
                .pairs_in_contact(h)
                .map(|(j, tau)| {
                    if j.rem_euclid(zi) == t {
                        self.cracked_pair_stiffness(tau, gear, &ct)
                    } else {
                        self.pair_stiffness(tau)
                    }
                })
                .sum()
        })?;
        Ok(table.with_healthy_mean(healthy_mean))
    }
}

// ---------------------------------------------------------------------------------------------
// Cache
// ---------------------------------------------------------------------------------------------

/// Bit patterns of every gearbox parameter the potential-energy model depends on.
fn geometry_key(gb: &Gearbox) -> Vec<u64> {
    let opt = |x: Option<f64>| x.map(f64::to_bits).unwrap_or(u64::MAX);
    vec![
        gb.module.to_bits(),
        gb.face_width.to_bits(),
        gb.generation_pressure_angle.to_bits(),
        gb.youngs_modulus.to_bits(),
        gb.poisson_ratio.to_bits(),
        gb.addendum_coefficient.to_bits(),
        gb.dedendum_coefficient.to_bits(),
        gb.sun.teeth as u64,
        gb.ring.teeth as u64,
        gb.planet.teeth as u64,
        opt(gb.sun_bore_radius),
        opt(gb.planet_bore_radius),
        opt(gb.ring_rim_radius),
    ]
}

type ModelKey = (Vec<u64>, MeshKind);
type TableKey = (Vec<u64>, MeshKind, Option<(CrackedGear, u32, [u64; 4])>);

const CACHE_LIMIT: usize = 512;

/// Cracked tables kept in the table cache at most; past it they are dropped (healthy ones
/// stay). A cracked table is ≈ 70–140 kB (20–30 mesh cycles of cubic cells), and a recipe draws
/// a new crack for almost every run, so with the general limit the cache grew by ≈ 75 kB a run
/// up to ≈ 40 MB (benchmark-v1 on one thread: peak 91.5 MB for 16 runs, 109.4 MB for 256).
/// A few dozen still serve recipes that repeat a handful of cracks.
pub const CRACKED_CACHE_LIMIT: usize = 32;

fn model_cache() -> &'static Mutex<HashMap<ModelKey, Arc<MeshModel>>> {
    static C: OnceLock<Mutex<HashMap<ModelKey, Arc<MeshModel>>>> = OnceLock::new();
    C.get_or_init(|| Mutex::new(HashMap::new()))
}

fn table_cache() -> &'static Mutex<HashMap<TableKey, Arc<MeshTable>>> {
    static C: OnceLock<Mutex<HashMap<TableKey, Arc<MeshTable>>>> = OnceLock::new();
    C.get_or_init(|| Mutex::new(HashMap::new()))
}

/// The (cached) potential-energy model of a mesh.
pub fn mesh_model(gb: &Gearbox, kind: MeshKind) -> Result<Arc<MeshModel>> {
    let key = (geometry_key(gb), kind);
    if let Some(m) = model_cache().lock().map_err(poisoned)?.get(&key) {
        return Ok(m.clone());
    }
    let m = Arc::new(MeshModel::new(gb, kind)?);
    let mut c = model_cache().lock().map_err(poisoned)?;
    if c.len() >= CACHE_LIMIT {
        c.clear();
    }
    c.insert(key, m.clone());
    Ok(m)
}

fn poisoned<T>(_: T) -> Error {
    Error::Numerical("stiffness cache lock poisoned".into())
}

fn crack_bits(c: &Crack) -> [u64; 4] {
    [
        c.q0.to_bits(),
        c.wc_ratio.to_bits(),
        c.q2.to_bits(),
        c.angle.to_bits(),
    ]
}

fn cached_table(
    gb: &Gearbox,
    mesh: MeshKind,
    crack: Option<(CrackedGear, u32, &Crack)>,
    field: &str,
) -> Result<Arc<MeshTable>> {
    if let Some(o) = gb.mesh_stiffness_override {
        let k = match mesh {
            MeshKind::SunPlanet => o.sun_planet,
            MeshKind::RingPlanet => o.ring_planet,
        };
        return Ok(Arc::new(MeshTable::constant(k)?));
    }
    // A null crack (Table 1 case A) is the healthy mesh; so is a crack on a gear absent from it.
    let crack = crack.filter(|(g, _, c)| {
        !(c.is_null() || (mesh == MeshKind::RingPlanet && *g == CrackedGear::Sun))
    });
    let key: TableKey = (
        geometry_key(gb),
        mesh,
        crack.map(|(g, t, c)| (g, t, crack_bits(c))),
    );
    if let Some(t) = table_cache().lock().map_err(poisoned)?.get(&key) {
        return Ok(t.clone());
    }
    let model = mesh_model(gb, mesh)?;
    let table = Arc::new(match crack {
        None => model.healthy_table()?,
        Some((g, t, c)) => model.cracked_table(g, t, c, field)?,
    });
    let mut cache = table_cache().lock().map_err(poisoned)?;
    if key.2.is_some() && cache.keys().filter(|k| k.2.is_some()).count() >= CRACKED_CACHE_LIMIT {
        cache.retain(|k, _| k.2.is_none());
    }
    if cache.len() >= CACHE_LIMIT {
        cache.clear();
    }
    cache.insert(key, table.clone());
    Ok(table)
}

// ---------------------------------------------------------------------------------------------
// Public API (brief contract)
// ---------------------------------------------------------------------------------------------

/// Mesh-stiffness table K(h) of one mesh (N/m over mesh cycles h).
///
/// Period 1 when healthy, Z_s for a sun crack, Z_p for a planet crack; pair j (tooth j of the
/// indexed gear: the sun for a sun crack, the planet otherwise) enters contact at h = j. The
/// override `gearbox.mesh_stiffness_n_per_m` gives constant tables. A sun crack on the
/// ring–planet mesh and a null crack give the healthy table. Cached per gearbox × crack.
pub fn mesh_table(
    gb: &Gearbox,
    mesh: MeshKind,
    crack: Option<(CrackedGear, u32, &Crack)>,
) -> Result<MeshTable> {
    Ok((*cached_table(gb, mesh, crack, "crack.")?).clone())
}

/// Contact ratio ε of a mesh (standard centre distance, α_w = α0). Returns NaN for a gearbox
/// whose mesh cannot be built (use [`crate::geometry::contact_ratio`] for the error).
pub fn contact_ratio(gb: &Gearbox, mesh: MeshKind) -> f64 {
    crate::geometry::contact_ratio(gb, mesh).unwrap_or(f64::NAN)
}

/// Stiffness tables of every mesh of the stage for one fault: one table per planet, in planet
/// order; healthy tables are one `Arc` reused.
#[derive(Debug, Clone)]
pub struct FaultTables {
    /// Sun–planet mesh of planets 1..N.
    pub sun_planet: Vec<Arc<MeshTable>>,
    /// Ring–planet mesh of planets 1..N.
    pub ring_planet: Vec<Arc<MeshTable>>,
}

impl FaultTables {
    /// Healthy mean stiffnesses (k_sp, k_rp) in N/m, for the modal analysis (unchanged by a
    /// fault).
    pub fn healthy_means(&self) -> (f64, f64) {
        (
            self.sun_planet[0].healthy_mean(),
            self.ring_planet[0].healthy_mean(),
        )
    }
}

/// Field prefix of a fault in error messages: `cracks.<group>.<case>.` for a named case,
/// `--fault ` otherwise.
fn fault_field(f: &Fault) -> String {
    match &f.name {
        Some(n) => {
            let (g, c) = n.split_once('.').unwrap_or((n.as_str(), ""));
            let c = if c.len() == 2 { &c[..1] } else { c };
            format!("cracks.{g}.{c}.")
        }
        None => "--fault ".to_string(),
    }
}

/// Tables of all meshes for a fault (`None` = healthy). Cached per gearbox × crack.
///
/// Sun crack on tooth t: every sun–planet table is the same cracked table (period Z_s);
/// planet k crack: planet k's sun–planet table (period Z_p) and, with
/// `planet_crack_on_ring_mesh`, its ring–planet table. A crack through the tooth is an
/// `Error::Input` naming the field and the allowed maximum depth.
pub fn fault_tables(gb: &Gearbox, fault: Option<&Fault>) -> Result<FaultTables> {
    let n = gb.planets;
    let hs = cached_table(gb, MeshKind::SunPlanet, None, "")?;
    let hr = cached_table(gb, MeshKind::RingPlanet, None, "")?;
    let mut sun_planet = vec![hs.clone(); n];
    let mut ring_planet = vec![hr.clone(); n];
    if let Some(f) = fault {
        let field = fault_field(f);
        match f.site {
            CrackSite::Sun { tooth } => {
                let t = cached_table(
                    gb,
                    MeshKind::SunPlanet,
                    Some((CrackedGear::Sun, tooth, &f.crack)),
                    &field,
                )?;
                sun_planet = vec![t; n];
            }
            CrackSite::Planet { planet, tooth } => {
                if planet >= n {
                    return Err(Error::input(
                        "--fault",
                        format!("planet index must be in [1, {n}], got {}", planet + 1),
                    ));
                }
                sun_planet[planet] = cached_table(
                    gb,
                    MeshKind::SunPlanet,
                    Some((CrackedGear::Planet, tooth, &f.crack)),
                    &field,
                )?;
                if gb.planet_crack_on_ring_mesh {
                    ring_planet[planet] = cached_table(
                        gb,
                        MeshKind::RingPlanet,
                        Some((CrackedGear::Planet, tooth, &f.crack)),
                        &field,
                    )?;
                }
            }
        }
    }
    Ok(FaultTables {
        sun_planet,
        ring_planet,
    })
}

/// Warnings of the potential-energy model of a gearbox (both meshes), as data.
pub fn stiffness_warnings(gb: &Gearbox) -> Result<Vec<String>> {
    if gb.mesh_stiffness_override.is_some() {
        return Ok(Vec::new());
    }
    let mut w = mesh_model(gb, MeshKind::SunPlanet)?.warnings().to_vec();
    for s in mesh_model(gb, MeshKind::RingPlanet)?.warnings() {
        if !w.contains(s) {
            w.push(s.clone());
        }
    }
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// However many different cracks are asked for, the table cache holds at most
    /// [`CRACKED_CACHE_LIMIT`] cracked tables, and keeps the healthy one it already had.
    #[test]
    fn cracked_tables_do_not_pile_up_in_the_cache() {
        let gb = crate::config::ConfigFile::chen2013().gearbox().unwrap();
        let healthy = cached_table(&gb, MeshKind::SunPlanet, None, "").unwrap();
        let cracked = || {
            table_cache()
                .lock()
                .unwrap()
                .keys()
                .filter(|k| k.2.is_some())
                .count()
        };
        for i in 0..CRACKED_CACHE_LIMIT + 8 {
            let c = Crack::from_mm_deg("crack", 0.5 + 0.01 * i as f64, 1.0, 0.2, 45.0).unwrap();
            cached_table(
                &gb,
                MeshKind::SunPlanet,
                Some((CrackedGear::Sun, 0, &c)),
                "",
            )
            .unwrap();
            assert!(
                cracked() <= CRACKED_CACHE_LIMIT,
                "{} cracked tables",
                cracked()
            );
        }
        let again = cached_table(&gb, MeshKind::SunPlanet, None, "").unwrap();
        assert!(
            Arc::ptr_eq(&healthy, &again),
            "the healthy table was dropped"
        );
    }
}
