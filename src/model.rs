//! Lumped planetary model (Lin & Parker 1999; Chen & Shao 2013 Eq. 3) and its modal analysis.
//!
//! Rotating carrier frame, 3 DOF per member (docs/phasing.md): carrier, ring, sun, planets 1..N,
//! each `x, y, u = r θ` (planets: radial ζ_n, tangential η_n, u_n), r the base radius of a gear
//! and the planet-centre radius r_c for the carrier. 3(N + 3) DOF in all.
//!
//! M q̈ + (C + Ω_c G) q̇ + [K_b + K_m(t) − Ω_c² K_Ω] q = T + F(t)
//!
//! Every spring of the model is a rank-one term k v vᵀ with a sparse vector v ([`Spring`]):
//! - sun–planet n (line of action, Chen & Shao Eq. 1):
//!   δ = −sin ψ_sn x_s + cos ψ_sn y_s + u_s − sin α_s ζ_n − cos α_s η_n + u_n, ψ_sn = ψ_n − α_s;
//! - ring–planet n (Eq. 2):
//!   δ = −sin ψ_rn x_r + cos ψ_rn y_r + u_r + sin α_r ζ_n − cos α_r η_n − u_n, ψ_rn = ψ_n + α_r;
//! - planet bearing n, radial: x_c cos ψ_n + y_c sin ψ_n − ζ_n; tangential:
//!   −x_c sin ψ_n + y_c cos ψ_n + u_c − η_n (stiffness k_p each).
//!
//! Summing k v vᵀ over these reproduces the block matrices K_c1..3, K_r1..3, K_s1..3 of
//! Lin & Parker (docs/phasing.md); `tests/model_invariants.rs` checks it against
//! [`PlanetaryModel::block_formula_km`], which is written from the block formulas.
//!
//! Sign conventions (used by [`mesh_phasing`]): angles positive anticlockwise (the paper), the
//! sun is driven anticlockwise (a positive sun torque compresses every sun–planet mesh, δ > 0),
//! planet angles ψ_n are measured anticlockwise from the carrier x axis.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use serde::Serialize;

use crate::config::Gearbox;
use crate::error::{Error, Result};
use crate::units::inv;

/// A sparse vector with at most 6 entries: a spring's deflection is δ = v·q and its
/// contribution to the stiffness matrix k v vᵀ. Unused slots have index 0 and value 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spring {
    /// DOF indices.
    pub idx: [usize; 6],
    /// Entries.
    pub val: [f64; 6],
}

impl Spring {
    fn new(entries: &[(usize, f64)]) -> Self {
        let mut s = Spring {
            idx: [0; 6],
            val: [0.0; 6],
        };
        for (k, &(i, v)) in entries.iter().enumerate() {
            s.idx[k] = i;
            s.val[k] = v;
        }
        s
    }

    /// δ = v·q.
    #[inline(always)]
    pub fn dot(&self, q: &[f64]) -> f64 {
        let mut d = 0.0;
        for k in 0..6 {
            d += self.val[k] * q[self.idx[k]];
        }
        d
    }

    /// out += s v.
    #[inline(always)]
    pub fn axpy(&self, s: f64, out: &mut [f64]) {
        for k in 0..6 {
            out[self.idx[k]] += s * self.val[k];
        }
    }

    /// Dense copy of v (length `n`).
    pub fn dense(&self, n: usize) -> DVector<f64> {
        let mut v = DVector::zeros(n);
        for k in 0..6 {
            v[self.idx[k]] += self.val[k];
        }
        v
    }

    /// K += k v vᵀ.
    pub fn add_outer(&self, k: f64, m: &mut DMatrix<f64>) {
        for a in 0..6 {
            for b in 0..6 {
                m[(self.idx[a], self.idx[b])] += k * self.val[a] * self.val[b];
            }
        }
    }
}

/// Which side of a planet a mesh is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum MeshSide {
    /// Sun–planet mesh.
    SunPlanet,
    /// Ring–planet mesh.
    RingPlanet,
}

/// One gear mesh of the model.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// `sun-planetN` or `ring-planetN`.
    pub name: String,
    /// Planet index (0-based).
    pub planet: usize,
    /// Sun or ring side.
    pub side: MeshSide,
    /// Line-of-action vector v_j (δ_j = v_j·q).
    pub v: Spring,
}

/// Member indices in the DOF order.
pub const CARRIER: usize = 0;
/// Ring member index.
pub const RING: usize = 1;
/// Sun member index.
pub const SUN: usize = 2;

/// DOF index of member `member` (0 carrier, 1 ring, 2 sun, 3 + n planet n), component `c`
/// (0 x/ζ, 1 y/η, 2 u).
#[inline]
pub fn dof(member: usize, c: usize) -> usize {
    3 * member + c
}

/// The assembled lumped model of one gearbox at given mean mesh stiffnesses.
#[derive(Debug, Clone)]
pub struct PlanetaryModel {
    /// Number of planets N.
    pub planets: usize,
    /// Number of DOF 3(N + 3).
    pub ndof: usize,
    /// DOF names (`carrier.x` … `planetN.u`).
    pub dof_names: Vec<String>,
    /// Planet angles ψ_n (rad).
    pub planet_angles: Vec<f64>,
    /// Diagonal of M: m, m, I/r² per member (kg).
    pub mass: Vec<f64>,
    /// Radius r of u = r θ per member (m): carrier r_c, ring/sun/planets base radii.
    pub radius: Vec<f64>,
    /// Diagonal of K_b: central bearings and torsional springs (N/m); zero on planets.
    pub support: Vec<f64>,
    /// Planet bearing springs (radial, tangential per planet), stiffness `k_p` each.
    pub bearings: Vec<Spring>,
    /// Planet bearing stiffness k_p (N/m).
    pub k_p: f64,
    /// Meshes: sun–planet 1..N, then ring–planet 1..N.
    pub meshes: Vec<Mesh>,
    /// Mean mesh stiffness per mesh (N/m), same order as `meshes`.
    pub mesh_k_mean: Vec<f64>,
    /// Diagonal of K_Ω: m on x/y (ζ/η), 0 on u (kg).
    pub centripetal: Vec<f64>,
    /// Gyroscopic pairs (i_x, i_y, 2m): (G q̇)_x = −2m ẏ, (G q̇)_y = 2m ẋ.
    pub gyro: Vec<(usize, usize, f64)>,
    /// Line-of-action angles α_s = α_r (rad).
    pub alpha: f64,
}

impl PlanetaryModel {
    /// Assemble the model for `gb` with mean mesh stiffnesses `k_sp`, `k_rp` (N/m).
    ///
    /// Masses and inertias from the gearbox (Chen & Shao Table 2), u = r θ with r the base
    /// radius (r_c for the carrier); α_s = α_r = `gb.mesh_pressure_angle`.
    pub fn new(gb: &Gearbox, k_sp: f64, k_rp: f64) -> Result<Self> {
        for (f, k) in [("k_sp", k_sp), ("k_rp", k_rp)] {
            if !(k.is_finite() && k > 0.0) {
                return Err(Error::input(
                    format!("mean mesh stiffness {f}"),
                    format!("must be finite and > 0 N/m, got {k}"),
                ));
            }
        }
        let n = gb.planets;
        let ndof = 3 * (n + 3);
        let mut dof_names = Vec::with_capacity(ndof);
        for name in ["carrier", "ring", "sun"] {
            for c in ["x", "y", "u"] {
                dof_names.push(format!("{name}.{c}"));
            }
        }
        for p in 0..n {
            for c in ["zeta", "eta", "u"] {
                dof_names.push(format!("planet{}.{c}", p + 1));
            }
        }
        let members = [gb.carrier, gb.ring, gb.sun];
        let mut mass = vec![0.0; ndof];
        let mut support = vec![0.0; ndof];
        let mut centripetal = vec![0.0; ndof];
        let mut gyro = Vec::with_capacity(n + 3);
        let mut radius = vec![0.0; n + 3];
        radius[CARRIER] = gb.carrier_radius();
        radius[RING] = gb.base_radius(gb.ring.teeth);
        radius[SUN] = gb.base_radius(gb.sun.teeth);
        for (m, mem) in members.iter().enumerate() {
            mass[dof(m, 0)] = mem.mass;
            mass[dof(m, 1)] = mem.mass;
            mass[dof(m, 2)] = mem.inertia_over_r2;
            support[dof(m, 0)] = mem.bearing;
            support[dof(m, 1)] = mem.bearing;
            support[dof(m, 2)] = mem.torsional;
        }
        for p in 0..n {
            let m = 3 + p;
            radius[m] = gb.base_radius(gb.planet.teeth);
            mass[dof(m, 0)] = gb.planet.mass;
            mass[dof(m, 1)] = gb.planet.mass;
            mass[dof(m, 2)] = gb.planet.inertia_over_r2;
        }
        for m in 0..n + 3 {
            centripetal[dof(m, 0)] = mass[dof(m, 0)];
            centripetal[dof(m, 1)] = mass[dof(m, 1)];
            gyro.push((dof(m, 0), dof(m, 1), 2.0 * mass[dof(m, 0)]));
        }
        let a = gb.mesh_pressure_angle;
        let (sa, ca) = a.sin_cos();
        let mut bearings = Vec::with_capacity(2 * n);
        let mut sun_meshes = Vec::with_capacity(n);
        let mut ring_meshes = Vec::with_capacity(n);
        for (p, &psi) in gb.planet_angles.iter().enumerate() {
            let m = 3 + p;
            let (sp, cp) = psi.sin_cos();
            bearings.push(Spring::new(&[
                (dof(CARRIER, 0), cp),
                (dof(CARRIER, 1), sp),
                (dof(m, 0), -1.0),
            ]));
            bearings.push(Spring::new(&[
                (dof(CARRIER, 0), -sp),
                (dof(CARRIER, 1), cp),
                (dof(CARRIER, 2), 1.0),
                (dof(m, 1), -1.0),
            ]));
            let (ss, cs) = (psi - a).sin_cos();
            sun_meshes.push(Mesh {
                name: format!("sun-planet{}", p + 1),
                planet: p,
                side: MeshSide::SunPlanet,
                v: Spring::new(&[
                    (dof(SUN, 0), -ss),
                    (dof(SUN, 1), cs),
                    (dof(SUN, 2), 1.0),
                    (dof(m, 0), -sa),
                    (dof(m, 1), -ca),
                    (dof(m, 2), 1.0),
                ]),
            });
            let (sr, cr) = (psi + a).sin_cos();
            ring_meshes.push(Mesh {
                name: format!("ring-planet{}", p + 1),
                planet: p,
                side: MeshSide::RingPlanet,
                v: Spring::new(&[
                    (dof(RING, 0), -sr),
                    (dof(RING, 1), cr),
                    (dof(RING, 2), 1.0),
                    (dof(m, 0), sa),
                    (dof(m, 1), -ca),
                    (dof(m, 2), -1.0),
                ]),
            });
        }
        let mut meshes = sun_meshes;
        meshes.extend(ring_meshes);
        let mesh_k_mean = (0..2 * n)
            .map(|j| if j < n { k_sp } else { k_rp })
            .collect();
        Ok(Self {
            planets: n,
            ndof,
            dof_names,
            planet_angles: gb.planet_angles.clone(),
            mass,
            radius,
            support,
            bearings,
            k_p: gb.planet.bearing,
            meshes,
            mesh_k_mean,
            centripetal,
            gyro,
            alpha: a,
        })
    }

    /// Mesh names in model order.
    pub fn mesh_names(&self) -> Vec<String> {
        self.meshes.iter().map(|m| m.name.clone()).collect()
    }

    /// M = diag(m_j, m_j, I_j/r_j²) (kg).
    pub fn mass_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_diagonal(&DVector::from_vec(self.mass.clone()))
    }

    /// G: per member [[0, −2m, 0], [2m, 0, 0], [0, 0, 0]] (kg); antisymmetric.
    pub fn gyroscopic_matrix(&self) -> DMatrix<f64> {
        let mut g = DMatrix::zeros(self.ndof, self.ndof);
        for &(ix, iy, m2) in &self.gyro {
            g[(ix, iy)] = -m2;
            g[(iy, ix)] = m2;
        }
        g
    }

    /// K_Ω = diag(m, m, 0) per member (kg).
    pub fn centripetal_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_diagonal(&DVector::from_vec(self.centripetal.clone()))
    }

    /// K_b = diag(k_x, k_y, k_u) of carrier, ring, sun (N/m).
    pub fn support_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_diagonal(&DVector::from_vec(self.support.clone()))
    }

    /// K_m for mesh stiffnesses `k` (one per mesh, model order) from the rank-one springs:
    /// K_m = Σ_bearings k_p v vᵀ + Σ_meshes k_j v_j v_jᵀ (N/m).
    pub fn mesh_matrix(&self, k: &[f64]) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(self.ndof, self.ndof);
        for b in &self.bearings {
            b.add_outer(self.k_p, &mut m);
        }
        for (mesh, &kj) in self.meshes.iter().zip(k) {
            mesh.v.add_outer(kj, &mut m);
        }
        m
    }

    /// K_m written directly from the block formulas of Lin & Parker (1999) as listed in
    /// docs/phasing.md (K_c1..3, K_r1..3, K_s1..3); `k` = per-mesh stiffnesses (model order).
    /// Used to check the rank-one assembly.
    pub fn block_formula_km(&self, k: &[f64]) -> DMatrix<f64> {
        let n = self.planets;
        let mut m = DMatrix::zeros(self.ndof, self.ndof);
        let a = self.alpha;
        let (sa, ca) = a.sin_cos();
        let kp = self.k_p;
        let mut add = |r0: usize, c0: usize, b: [[f64; 3]; 3], sym: bool| {
            for i in 0..3 {
                for j in 0..3 {
                    m[(3 * r0 + i, 3 * c0 + j)] += b[i][j];
                    if sym {
                        m[(3 * c0 + j, 3 * r0 + i)] += b[i][j];
                    }
                }
            }
        };
        for p in 0..n {
            let psi = self.planet_angles[p];
            let pm = 3 + p;
            let (s, c) = psi.sin_cos();
            let kc1 = [[kp, 0.0, -kp * s], [0.0, kp, kp * c], [-kp * s, kp * c, kp]];
            let kc2 = [
                [-kp * c, kp * s, 0.0],
                [-kp * s, -kp * c, 0.0],
                [0.0, -kp, 0.0],
            ];
            let kc3 = [[kp, 0.0, 0.0], [0.0, kp, 0.0], [0.0, 0.0, 0.0]];
            let kr = k[n + p];
            let (s, c) = (psi + a).sin_cos();
            let kr1 = [
                [kr * s * s, -kr * s * c, -kr * s],
                [-kr * s * c, kr * c * c, kr * c],
                [-kr * s, kr * c, kr],
            ];
            let kr2 = [
                [-kr * s * sa, kr * s * ca, kr * s],
                [kr * c * sa, -kr * c * ca, -kr * c],
                [kr * sa, -kr * ca, -kr],
            ];
            let kr3 = [
                [kr * sa * sa, -kr * sa * ca, -kr * sa],
                [-kr * sa * ca, kr * ca * ca, kr * ca],
                [-kr * sa, kr * ca, kr],
            ];
            let ks = k[p];
            let (s, c) = (psi - a).sin_cos();
            let ks1 = [
                [ks * s * s, -ks * s * c, -ks * s],
                [-ks * s * c, ks * c * c, ks * c],
                [-ks * s, ks * c, ks],
            ];
            let ks2 = [
                [ks * s * sa, ks * s * ca, -ks * s],
                [-ks * c * sa, -ks * c * ca, ks * c],
                [-ks * sa, -ks * ca, ks],
            ];
            let ks3 = [
                [ks * sa * sa, ks * sa * ca, -ks * sa],
                [ks * sa * ca, ks * ca * ca, -ks * ca],
                [-ks * sa, -ks * ca, ks],
            ];
            add(CARRIER, CARRIER, kc1, false);
            add(RING, RING, kr1, false);
            add(SUN, SUN, ks1, false);
            add(pm, pm, kc3, false);
            add(pm, pm, kr3, false);
            add(pm, pm, ks3, false);
            add(CARRIER, pm, kc2, true);
            add(RING, pm, kr2, true);
            add(SUN, pm, ks2, true);
        }
        m
    }

    /// K_b + K_m at the mean mesh stiffnesses (N/m): the stiffness of the modal problem
    /// (Chen & Shao Eq. 4; gyroscopic and centripetal terms neglected there).
    pub fn mean_stiffness_matrix(&self) -> DMatrix<f64> {
        self.support_matrix() + self.mesh_matrix(&self.mesh_k_mean)
    }

    /// Total mass-weighted participation of DOF selected by `sel` in mode `phi` (mass-normalised).
    fn energy(&self, phi: &[f64], sel: impl Fn(usize) -> bool) -> f64 {
        (0..self.ndof)
            .filter(|&i| sel(i))
            .map(|i| self.mass[i] * phi[i] * phi[i])
            .sum()
    }
}

/// Mode families of Lin & Parker (1999).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ModeKind {
    /// Central members rotate only, all planets move identically; single.
    Rotational,
    /// Central members translate only; double.
    Translational,
    /// Central members at rest; multiplicity N − 3.
    Planet,
    /// The 0 Hz rotation of sun, carrier and planets with the ring held (k_su = k_cu = 0).
    RigidBody,
}

impl ModeKind {
    /// Name used by `gearsynth modes --json`: the rigid-body mode is reported as
    /// "rotational" at 0 Hz.
    pub fn json_name(self) -> &'static str {
        match self {
            ModeKind::Rotational | ModeKind::RigidBody => "rotational",
            ModeKind::Translational => "translational",
            ModeKind::Planet => "planet",
        }
    }
}

/// One distinct natural frequency.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mode {
    /// Natural frequency (Hz); 0 for the rigid-body mode.
    pub freq_hz: f64,
    /// Family.
    pub kind: ModeKind,
    /// Multiplicity (number of independent shapes at this frequency).
    pub multiplicity: usize,
    /// One mass-normalised shape (φᵀ M φ = 1) of this frequency, model DOF order.
    pub shape: Vec<f64>,
}

/// Full modal basis of the mean-stiffness system (K_b + K̄_m, M).
#[derive(Debug, Clone)]
pub struct ModalBasis {
    /// ω_i (rad/s), ascending; rigid-body modes exactly 0.
    pub omega: Vec<f64>,
    /// Mass-normalised shapes, column i for ω_i (Φᵀ M Φ = I).
    pub phi: DMatrix<f64>,
    /// Number of rigid-body modes (the first columns).
    pub rigid: usize,
}

/// Relative eigenvalue below which a mode counts as rigid-body (λ/λ_max).
const RIGID_TOL: f64 = 1e-10;

/// Solve the generalised symmetric eigenproblem (K_b + K̄_m) φ = ω² M φ.
///
/// M is diagonal, so the problem becomes the standard one for A = M^{-1/2} K M^{-1/2},
/// nondimensionalised by its largest diagonal entry and solved with nalgebra's symmetric
/// eigen-solver. Residuals ‖Kφ − ω²Mφ‖ / (‖K‖ ‖φ‖) above 1e-9 are an `Error::Numerical`.
pub fn modal_basis(model: &PlanetaryModel) -> Result<ModalBasis> {
    let k = model.mean_stiffness_matrix();
    let n = model.ndof;
    let s: Vec<f64> = model.mass.iter().map(|m| 1.0 / m.sqrt()).collect();
    let mut a = DMatrix::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            a[(i, j)] = s[i] * k[(i, j)] * s[j];
        }
    }
    let scale = (0..n).map(|i| a[(i, i)]).fold(0.0, f64::max);
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::Numerical(
            "modal analysis: stiffness matrix has no positive diagonal".into(),
        ));
    }
    a /= scale;
    let eig = SymmetricEigen::new(a);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let lmax = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
    let mut omega = Vec::with_capacity(n);
    let mut phi = DMatrix::zeros(n, n);
    let mut rigid = 0;
    let knorm = k.norm();
    for (col, &i) in order.iter().enumerate() {
        let lam = eig.eigenvalues[i];
        if lam < -1e-8 * lmax {
            return Err(Error::Numerical(format!(
                "modal analysis: negative eigenvalue {lam:e} (relative) — stiffness not positive semi-definite"
            )));
        }
        let rigid_mode = lam < RIGID_TOL * lmax;
        if rigid_mode {
            rigid += 1;
        }
        let w2 = if rigid_mode { 0.0 } else { lam * scale };
        omega.push(w2.sqrt());
        for r in 0..n {
            phi[(r, col)] = s[r] * eig.eigenvectors[(r, i)];
        }
        // Residual check.
        let v = phi.column(col).into_owned();
        let mut res = &k * &v;
        for r in 0..n {
            res[r] -= w2 * model.mass[r] * v[r];
        }
        let rel = res.norm() / (knorm * v.norm());
        if rel.is_nan() || rel >= 1e-9 {
            return Err(Error::Numerical(format!(
                "modal analysis: residual {rel:e} of mode {col} exceeds 1e-9"
            )));
        }
    }
    // Rigid modes sit first in ascending order.
    Ok(ModalBasis { omega, phi, rigid })
}

/// Natural frequencies and mode families (Lin & Parker 1999) of the mean-stiffness model.
///
/// Frequencies within a relative 1e-6 are grouped into one [`Mode`] with its multiplicity. A
/// group is classified by the mass-weighted participation of the central members summed over
/// its shapes (invariant under any basis of the group): central members at rest → planet mode;
/// central rotations u_c = u_r = u_s = 0 → translational; central translations zero →
/// rotational; ω = 0 → rigid body. For unequally spaced planets (Lin & Parker 2000) modes are
/// not pure: the kind then names the dominant central motion (planet if it is below 1e-6).
pub fn modes(model: &PlanetaryModel) -> Result<Vec<Mode>> {
    let basis = modal_basis(model)?;
    let n = model.ndof;
    let mut out: Vec<Mode> = Vec::new();
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n
            && (basis.omega[j] - basis.omega[i]).abs() <= 1e-6 * basis.omega[i].max(1e-300)
            && (i >= basis.rigid && j >= basis.rigid)
        {
            j += 1;
        }
        if i < basis.rigid {
            j = i + 1;
        }
        let mult = j - i;
        let (mut e_t, mut e_r) = (0.0, 0.0);
        for c in i..j {
            let v: Vec<f64> = basis.phi.column(c).iter().cloned().collect();
            e_t += model.energy(&v, |d| d < 9 && d % 3 != 2);
            e_r += model.energy(&v, |d| d < 9 && d % 3 == 2);
        }
        e_t /= mult as f64;
        e_r /= mult as f64;
        let tol = 1e-6;
        let kind = if i < basis.rigid {
            ModeKind::RigidBody
        } else if e_t + e_r < tol {
            ModeKind::Planet
        } else if e_r < tol {
            ModeKind::Translational
        } else if e_t < tol || e_r >= e_t {
            ModeKind::Rotational
        } else {
            ModeKind::Translational
        };
        out.push(Mode {
            freq_hz: basis.omega[i] / (2.0 * std::f64::consts::PI),
            kind,
            multiplicity: mult,
            shape: basis.phi.column(i).iter().cloned().collect(),
        });
        i = j;
    }
    Ok(out)
}

/// Mean mesh stiffnesses (k_sp, k_rp) for the modal analysis of `gb`: the config override when
/// given, else the healthy means of the potential-energy tables.
pub fn mean_mesh_stiffness(gb: &Gearbox) -> Result<(f64, f64)> {
    if let Some(o) = gb.mesh_stiffness_override {
        return Ok((o.sun_planet, o.ring_planet));
    }
    mean_from_tables(gb)
}

fn mean_from_tables(gb: &Gearbox) -> Result<(f64, f64)> {
    Ok(crate::stiffness::fault_tables(gb, None)?.healthy_means())
}

// ---------------------------------------------------------------------------------------------
// Mesh phasing
// ---------------------------------------------------------------------------------------------

/// Mesh phases of every mesh (Parker & Lin 2004; docs/phasing.md), integer parts included.
///
/// Mesh-cycle coordinate of the sun–planet mesh of planet n:
///   h_sp,n = Z_s (θ_s − θ_c)/2π + γ_sp,n,  γ_sp,n = −Z_s ψ_n / 2π,
/// and of its ring–planet mesh h_rp,n = h_sp,n + γ_sr.
///
/// Derivation and conventions. The sun turns anticlockwise relative to the carrier; sun teeth are
/// numbered in the order they reach a mesh, and the origin of θ_s − θ_c is the instant sun
/// tooth 0 enters contact with a planet at ψ = 0. Tooth j therefore enters contact with the
/// planet at ψ_n when θ_s − θ_c = ψ_n + 2πj/Z_s, i.e. at h_sp,n = j, which is the convention of
/// every [`crate::stiffness::MeshTable`] ("the pair of tooth j enters contact at h = j"): keeping
/// the integer part −Z_s ψ_n/2π (not just its fraction) makes a cracked sun tooth meet planet n
/// exactly when it reaches ψ_n. Planet teeth are numbered per planet in the order they enter the
/// sun mesh (tooth j at h_sp,n ≡ j mod Z_p).
///
/// γ_sr: a planet tooth entering the sun mesh (at the planet's tip, contact-path start
/// s_p = √(R_ap² − R_bp²) from the planet's tangent point) must turn through
/// Δφ = π − 2α_w − 2ρ + (√(R_ap² − R_bp²) + s'_start)/R_bp before its other flank enters the
/// ring mesh (at s'_start = √(R_ar² − R_br²) − a sin α_w from the planet's ring-side tangent
/// point), where ρ = π/(2Z_p) + inv α0 is the half tooth angle at the base circle, a = r_c and
/// α_w the working pressure angle (cos α_w = (R_bs + R_bp)/a, = α0 for standard gears; the
/// lumped model's α_s = α_r = 21.34° of Table 2 is a separate parameter and not used here).
/// With Δ = Z_p Δφ/2π mesh cycles, γ_sr = −Δ (mod Z_p), so that the ring–planet pair of planet
/// tooth j also enters contact at h_rp,n ≡ j (mod Z_p).
///
/// Ring phases across planets: h_rp,n − h_rp,1 = −Z_s (ψ_n − ψ_1)/2π, which equals the ring-side
/// value +Z_r (ψ_n − ψ_1)/2π modulo 1 exactly when the planet can be assembled,
/// (Z_s + Z_r)(ψ_n − ψ_1)/2π ∈ ℤ; other planet angles are refused.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeshPhasing {
    /// γ_sp,n per planet (mesh cycles, integer part included).
    pub gamma_sp: Vec<f64>,
    /// γ_sr (mesh cycles, in [0, Z_p)).
    pub gamma_sr: f64,
}

impl MeshPhasing {
    /// Offset of mesh j (model order: sun–planet 1..N, ring–planet 1..N): h_j = h + offset.
    pub fn offset(&self, j: usize) -> f64 {
        let n = self.gamma_sp.len();
        if j < n {
            self.gamma_sp[j]
        } else {
            self.gamma_sp[j - n] + self.gamma_sr
        }
    }

    /// All 2N offsets in model order.
    pub fn offsets(&self) -> Vec<f64> {
        (0..2 * self.gamma_sp.len())
            .map(|j| self.offset(j))
            .collect()
    }
}

/// Mesh phases of `gb` (see [`MeshPhasing`]).
pub fn mesh_phasing(gb: &Gearbox) -> Result<MeshPhasing> {
    let two_pi = 2.0 * std::f64::consts::PI;
    let zs = gb.sun.teeth as f64;
    let zr = gb.ring.teeth as f64;
    let zp = gb.planet.teeth as f64;
    let psi1 = gb.planet_angles[0];
    for (i, &psi) in gb.planet_angles.iter().enumerate() {
        let k = (zs + zr) * (psi - psi1) / two_pi;
        if (k - k.round()).abs() > 1e-6 {
            let step = 360.0 / (zs + zr);
            return Err(Error::input(
                "gearbox.planet_angles_deg",
                format!(
                    "planet {} at {:.4}° cannot be assembled: (Z_s + Z_r)(ψ_n − ψ_1)/360° must be an \
                     integer, i.e. angles ψ_1 + k·{step:.4}°",
                    i + 1,
                    psi.to_degrees()
                ),
            ));
        }
    }
    let gamma_sp = gb
        .planet_angles
        .iter()
        .map(|&psi| -zs * psi / two_pi)
        .collect();
    let m = gb.module;
    let a0 = gb.generation_pressure_angle;
    let rbs = gb.base_radius(gb.sun.teeth);
    let rbp = gb.base_radius(gb.planet.teeth);
    let rbr = gb.base_radius(gb.ring.teeth);
    let a = gb.carrier_radius();
    let cos_w = ((rbs + rbp) / a).clamp(-1.0, 1.0);
    let aw = cos_w.acos();
    let rap = gb.pitch_radius(gb.planet.teeth) + gb.addendum_coefficient * m;
    let rar = gb.pitch_radius(gb.ring.teeth) - gb.addendum_coefficient * m;
    let s_tip = (rap * rap - rbp * rbp).max(0.0).sqrt();
    let s_ring_start = ((rar * rar - rbr * rbr).max(0.0).sqrt() - a * aw.sin()).max(0.0);
    let rho = std::f64::consts::PI / (2.0 * zp) + inv(a0);
    let dphi = std::f64::consts::PI - 2.0 * aw - 2.0 * rho + (s_tip + s_ring_start) / rbp;
    let delta = (zp * dphi / two_pi).rem_euclid(zp);
    let gamma_sr = (-delta).rem_euclid(zp);
    Ok(MeshPhasing { gamma_sp, gamma_sr })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ConfigFile;

    pub(crate) fn chen() -> Gearbox {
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
    fn table3_with_calibrated_means() {
        let gb = chen();
        let m = PlanetaryModel::new(&gb, 3.936e8, 7.283e8).unwrap();
        let modes = modes(&m).unwrap();
        let f: Vec<f64> = modes.iter().map(|m| m.freq_hz).collect();
        assert_eq!(modes.len(), 15, "{f:?}");
        assert_eq!(modes[0].kind, ModeKind::RigidBody);
    }

    #[test]
    fn phasing_paper_set() {
        let gb = chen();
        let p = mesh_phasing(&gb).unwrap();
        assert_eq!(p.gamma_sp.len(), 4);
        assert!((p.gamma_sp[1] + 7.5).abs() < 1e-12);
        assert!((0.0..20.0).contains(&p.gamma_sr));
        // Δ ≈ 9.14 cycles for Z_p = 20, m = 1.7 mm, 20°.
        assert!((p.gamma_sr - (20.0 - 9.14)).abs() < 0.05, "{}", p.gamma_sr);
    }
}
