//! Exponential integrator for the lumped planetary model, exact per contact state.
//!
//! The model (see [`crate::simulate`]) is linear in the state between contact changes except for
//! the within-segment variation of the mesh stiffnesses, the transmission error and, under
//! variable speed, the gyroscopic and centripetal terms. In the mass-normalised elastic modal
//! coordinates η of the mean-stiffness system (q = Φ η; the rigid-body mode, which
//! `simulate` projects out, is simply absent) it reads
//!
//! ```text
//! η̈ + (D + Ω_r Ĝ) η̇ + (Λ + Σ_j (k̂_j − k̄_j) w_j w_jᵀ − Ω_r² K̂_Ω) η = f(t, η, η̇)
//! f = ĝ T(t) + Σ_j w_j u_j − (Ω − Ω_r) Ĝ η̇ + (Ω² − Ω_r²) K̂_Ω η
//! u_j = −(k_j(t) − k̂_j) w_jᵀη + k_j(t) e_j(t)
//! ```
//!
//! with Λ = diag(ω_i²), D = diag(2ζω_i), w_j = Φᵀ v_j the mesh vectors, Ĝ = ΦᵀGΦ,
//! K̂_Ω = ΦᵀK_ΩΦ, ĝ = Φᵀ(load per N·m), k̄_j the mean stiffness of the modal basis, k̂_j the
//! **frozen stiffness** of mesh j in the current contact state (a constant per contact class,
//! see [`ContactSystem::select_contact`]) and Ω_r a fixed reference carrier speed.
//!
//! **Per contact state** (the set of smooth stiffness pieces of all meshes) the left-hand side
//! is a constant linear system y' = A y, y = (η, η̇). A is diagonalised once,
//! A = V diag(λ) V⁻¹ (all modes are under-damped, so λ come in conjugate pairs and the state is
//! y = 2 Re(V₊ z) with one complex coordinate z_i per pair), and propagated exactly. The input
//! f is taken linear in time over each step (exponential time differencing of order 2,
//! Cox & Matthews 2002; Hochbruck & Ostermann, "Exponential integrators", Acta Numerica 19
//! (2010) 209–286, Sec. 2.2):
//!
//! ```text
//! z(t + τ) = e^{τλ} z + τ φ₁(τλ) g(t) + τ φ₂(τλ) (g(t + τ) − g(t)),   g = L₊ [0; f]
//! φ₁(x) = (eˣ − 1)/x,  φ₂(x) = (eˣ − 1 − x)/x²,  φ₃(x) = (eˣ − 1 − x − x²/2)/x³
//! ```
//!
//! The mesh part of g(t + τ) depends on the new state through the mesh deflections: it is
//! solved implicitly, an nm × nm linear system in the nm mesh deflections δ_j = w_jᵀη
//! (nm = 2N meshes). The speed terms are small (Ω h ≈ 10⁻⁴) and taken explicitly, linearly
//! extrapolated from the two previous steps. The mesh impulses J_j = ∫ k_j (w_jᵀη − e_j) dt
//! (whose derivative `antialias` turns into the band-limited mesh force) are integrated with
//! the same exactness: ∫ z = τ φ₁ z + τ² φ₂ g(t) + τ² φ₃ (g(t + τ) − g(t)).
//!
//! Steps are fixed, of the output spacing divided into pieces of at most [`MAX_STEP_S`]; a
//! contact change (a breakpoint of the system) splits a step, and after it the modal
//! coordinates are rotated into the new state's basis, z ← L₊,new · 2 Re(V₊,old z). Contact
//! states recur (the healthy mesh cycle has 8 for the paper's gearbox), so each is
//! diagonalised once per run and cached; the frozen stiffness of a mesh depends only on the
//! class of its piece (number of tooth pairs in contact), not on the tooth, so a cracked tooth
//! adds no states: its deviation is part of the implicit mesh input.
//!
//! There is no error estimate: accuracy is checked against DOPRI5 at rtol 1e-9 in
//! `tests/accuracy_contract.rs`. Per step the method does not allocate (contact states are
//! built, and allocate, only when first met).
//!
//! **Status (measured 2026-12-17, nine cases of the accuracy contract, worst channel).** With
//! the quadratic input form ([`StepCoef`]) at [`MAX_STEP_S`] = 1/160 000 s the method meets the
//! contract everywhere: waveform ≤ 7.9e-4, mesh lines ≤ 3.7e-3 (N = 5; healthy 3.3e-4 /
//! 1.3e-3, against 5.5e-4 / 2.3e-3 with the linear form). At 1/80 000 s it does not (sun
//! Crack2 H lines 1.9e-2, N = 5 1.3e-2): the ringing of k_j(t) δ_j after each contact change
//! is not polynomial over a step. Cost, counted with `valgrind --tool=callgrind` (deterministic;
//! wall time on the shared machine is not) on `simulate --config datasets/chen2013.toml
//! --duration 0.2`: 1.17e9 instructions against 0.77e9 for DOPRI5 at its default rtol, so
//! DOPRI5 stays the default. The regular step is ≈ 11 000 instructions for ≈ 3 000 flops; the
//! diagonalisation of the 12 contact states met is ≈ 19 M instructions each.

// Index loops over several parallel arrays are the clearest form of this numerical code.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Complex, DMatrix};

use crate::error::{Error, Result};
use crate::integrate::{Integrator, OutputGrid};
use crate::signals::IntegrationStats;

type C64 = Complex<f64>;

/// Largest step (s): 1/160 000 s, half the 4× oversampled grid of a 20 kHz output. Output
/// spacings are divided into equal steps of at most this length.
pub const MAX_STEP_S: f64 = 1.0 / 160_000.0;

/// The reduced (elastic modal) linear model of [`ContactSystem`], see the module doc.
/// Matrices are row-major.
#[derive(Debug, Clone)]
pub struct ModalModel {
    /// Physical DOFs n.
    pub ndof: usize,
    /// Elastic modes m (n minus the rigid-body modes).
    pub modes: usize,
    /// Meshes nm.
    pub meshes: usize,
    /// Φ (n × m), mass-normalised elastic mode shapes: q = Φ η.
    pub phi: Vec<f64>,
    /// Diagonal of M (kg), for η = Φᵀ M q.
    pub mass: Vec<f64>,
    /// ω_i (rad/s) of the mean-stiffness system.
    pub omega: Vec<f64>,
    /// Modal damping 2 ζ ω_i (1/s).
    pub damping: Vec<f64>,
    /// Mesh vectors w_j = Φᵀ v_j (nm × m).
    pub w: Vec<f64>,
    /// Mean mesh stiffness k̄_j of the modal basis (N/m).
    pub k_mean: Vec<f64>,
    /// ĝ = Φᵀ (load per N·m of sun torque) (1/kg^½ per N·m… in modal units).
    pub load: Vec<f64>,
    /// Ĝ = Φᵀ G Φ (m × m), antisymmetric.
    pub gyro: Vec<f64>,
    /// K̂_Ω = Φᵀ K_Ω Φ (m × m), symmetric.
    pub centripetal: Vec<f64>,
    /// h_vib = Σ_i hvib_i η_i: vibratory mesh coordinate (mesh cycles).
    pub hvib: Vec<f64>,
    /// Reference carrier speed Ω_r (rad/s) of the frozen gyroscopic and centripetal terms.
    pub omega_ref: f64,
    /// True when Ω(t) = Ω_r for all t (constant speed): the speed terms vanish.
    pub constant_speed: bool,
}

/// A system the exponential integrator can step: the reduced linear model plus the
/// time-dependent scalars of the mesh input.
pub trait ContactSystem {
    /// The reduced linear model.
    fn modal(&self) -> &ModalModel;
    /// Next contact change (or speed-profile kink) strictly after t, if any.
    fn next_break(&self, t: f64) -> Option<f64>;
    /// Select the smooth stiffness piece of every mesh at time t (strictly inside a segment)
    /// for the following [`ContactSystem::mesh_state`] calls; write each mesh's contact class
    /// into `key` and its frozen stiffness k̂_j (N/m) into `k_frozen`. Two segments with equal
    /// keys must have equal frozen stiffnesses.
    fn select_contact(&mut self, t: f64, key: &mut [u16], k_frozen: &mut [f64]);
    /// Mesh stiffness k_j (N/m, on the selected pieces) and transmission error e_j (m) at time
    /// t for the vibratory mesh coordinate `h_vib` (mesh cycles).
    fn mesh_state(&mut self, t: f64, h_vib: f64, k: &mut [f64], e: &mut [f64]);
    /// Carrier speed Ω_c(t) (rad/s).
    fn omega_c(&self, t: f64) -> f64;
    /// Sun torque T(t) (N·m).
    fn torque(&self, t: f64) -> f64;
}

/// φ₀..φ₄ of a complex argument (module doc; φ₄(x) = (eˣ − 1 − x − x²/2 − x³/6)/x⁴): Taylor
/// series below |x| = 0.5, closed forms above (relative error ≈ 1e-14 both).
fn phis(x: C64) -> [C64; 5] {
    let one = C64::new(1.0, 0.0);
    if x.norm() < 0.5 {
        // φ_k(x) = Σ_i xⁱ/(i + k)!, 18 terms.
        let mut out = [C64::new(0.0, 0.0); 5];
        for (k, o) in out.iter_mut().enumerate() {
            let mut term = one;
            for i in 1..=k {
                term /= i as f64;
            }
            let mut sum = term;
            for i in 1..18 {
                term = term * x / (i + k) as f64;
                sum += term;
            }
            *o = sum;
        }
        out
    } else {
        let e = x.exp();
        let p1 = (e - one) / x;
        let p2 = (p1 - one) / x;
        let p3 = (p2 - one * 0.5) / x;
        let p4 = (p3 - one / 6.0) / x;
        [e, p1, p2, p3, p4]
    }
}

/// View complex numbers as interleaved (re, im) pairs. `num_complex::Complex<f64>` is
/// `#[repr(C)]` and documented as layout-compatible with `[f64; 2]`.
#[inline(always)]
fn flat(z: &[C64]) -> &[f64] {
    // SAFETY: Complex<f64> is repr(C) { re, im } (num-complex guarantees the layout of [T; 2]),
    // so a slice of n of them is a slice of 2n f64 with the same alignment.
    unsafe { std::slice::from_raw_parts(z.as_ptr().cast::<f64>(), 2 * z.len()) }
}

/// Mutable form of [`flat`].
#[inline(always)]
fn flat_mut(z: &mut [C64]) -> &mut [f64] {
    // SAFETY: as in `flat`.
    unsafe { std::slice::from_raw_parts_mut(z.as_mut_ptr().cast::<f64>(), 2 * z.len()) }
}

/// Σ aᵢ bᵢ with four independent partial sums (the compiler keeps the order of a single
/// floating-point sum, so one accumulator would be latency-bound).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let (ac, ar) = a.split_at(a.len() - a.len() % 4);
    let (bc, br) = b.split_at(ac.len());
    let mut acc = [0.0f64; 4];
    for (x, y) in ac.chunks_exact(4).zip(bc.chunks_exact(4)) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ar.iter().zip(br) {
        s += x * y;
    }
    s
}

/// Rows of complex vectors c stored so that Re(c · z) is one real [`dot`] with `flat(z)`:
/// each entry as (Re c, −Im c).
fn re_rows(c: &[C64]) -> Vec<f64> {
    c.iter().flat_map(|v| [v.re, -v.im]).collect()
}

/// Step coefficients of one step length τ, per mode, and the implicit mesh matrix.
///
/// The input g over the step is the polynomial through g(t) = g₀, g(t + τ) = g₁ and, for the
/// quadratic (third-order) form, g(t − τ) = g₋ (previous step of the same length in the same
/// contact state). With ∫₀^τ e^{(τ−s)λ} sᵏ ds = k! τ^{k+1} φ_{k+1}(τλ):
///
/// ```text
/// linear:    z₁ = e z₀ + τ(φ₁ − φ₂) g₀ + τ φ₂ g₁
///            ∫z = τφ₁ z₀ + τ²(φ₂ − φ₃) g₀ + τ² φ₃ g₁,          ∫u ≈ τ (u₀ + u₁)/2
/// quadratic: z₁ = e z₀ + τ(φ₁ − 2φ₃) g₀ + τ(φ₂/2 + φ₃) g₁ + τ(φ₃ − φ₂/2) g₋
///            ∫z = τφ₁ z₀ + τ²(φ₂ − 2φ₄) g₀ + τ²(φ₃/2 + φ₄) g₁ + τ²(φ₄ − φ₃/2) g₋
///            ∫u ≈ τ (5 u₁ + 8 u₀ − u₋)/12
/// ```
///
/// (for λ → 0 the quadratic weights are the Adams–Moulton ones, 8/12, 5/12, −1/12).
#[derive(Debug, Clone, Default)]
struct StepCoef {
    tau: f64,
    e: Vec<C64>,
    /// Weights of g₀, g₁, g₋ in z₁.
    a0: Vec<C64>,
    a1: Vec<C64>,
    am: Vec<C64>,
    /// Weights of z₀, g₀, g₁, g₋ in ∫z.
    j0: Vec<C64>,
    jg0: Vec<C64>,
    jg1: Vec<C64>,
    jgm: Vec<C64>,
    /// Weights of u₀, u₁, u₋ in ∫u.
    w0: f64,
    w1: f64,
    wm: f64,
    /// Whether g₋ enters (quadratic form).
    quadratic: bool,
    /// G = Re(C_z diag(a₁) B_m), nm × nm: δ(t + τ) = δ* + G u(t + τ).
    g: Vec<f64>,
}

impl StepCoef {
    fn sized(m: usize, nm: usize) -> Self {
        let z = vec![C64::new(0.0, 0.0); m];
        Self {
            tau: f64::NAN,
            e: z.clone(),
            a0: z.clone(),
            a1: z.clone(),
            am: z.clone(),
            j0: z.clone(),
            jg0: z.clone(),
            jg1: z.clone(),
            jgm: z,
            g: vec![0.0; nm * nm],
            ..Self::default()
        }
    }

    /// Fill for step τ and contact state `c`, linear or quadratic input (no allocation).
    #[inline(always)]
    fn fill(&mut self, tau: f64, c: &Contact, nm: usize, quadratic: bool) {
        self.tau = tau;
        self.quadratic = quadratic;
        let m = c.lam.len();
        let t2 = tau * tau;
        let zero = C64::new(0.0, 0.0);
        for i in 0..m {
            let [p0, p1, p2, p3, p4] = phis(c.lam[i] * tau);
            self.e[i] = p0;
            self.j0[i] = p1 * tau;
            if quadratic {
                self.a0[i] = (p1 - p3 * 2.0) * tau;
                self.a1[i] = (p2 * 0.5 + p3) * tau;
                self.am[i] = (p3 - p2 * 0.5) * tau;
                self.jg0[i] = (p2 - p4 * 2.0) * t2;
                self.jg1[i] = (p3 * 0.5 + p4) * t2;
                self.jgm[i] = (p4 - p3 * 0.5) * t2;
            } else {
                self.a0[i] = (p1 - p2) * tau;
                self.a1[i] = p2 * tau;
                self.am[i] = zero;
                self.jg0[i] = (p2 - p3) * t2;
                self.jg1[i] = p3 * t2;
                self.jgm[i] = zero;
            }
        }
        (self.w0, self.w1, self.wm) = if quadratic {
            (tau * 8.0 / 12.0, tau * 5.0 / 12.0, -tau / 12.0)
        } else {
            (0.5 * tau, 0.5 * tau, 0.0)
        };
        let a1 = flat(&self.a1);
        for (g, p) in self.g.iter_mut().zip(c.pg.chunks_exact(2 * m)) {
            *g = dot(p, a1);
        }
        debug_assert_eq!(self.g.len(), nm * nm);
    }
}

/// One diagonalised contact state.
#[derive(Debug, Clone)]
struct Contact {
    key: Vec<u16>,
    k_frozen: Vec<f64>,
    lam: Vec<C64>,
    /// L₊ (m × 2m): z = L₊ y.
    l: Vec<C64>,
    /// 2 V₊ (2m × m): y = Re(vy z).
    vy: Vec<C64>,
    /// L₊,η̇ ĝ (m).
    bt: Vec<C64>,
    /// L₊,η̇ (m × m), for the speed terms.
    lv: Vec<C64>,
    /// Output rows for real dot products with `flat(z)` ([`re_rows`]):
    /// C_z = 2 W V₊,η (nm × m), δ = Re(C_z z); ch = 2 hvibᵀ V₊,η (m), h_vib = Re(ch · z);
    /// oq, ov = 2 Φ V₊,η and 2 Φ V₊,η̇ (n × m), q = Re(oq z), q̇ = Re(ov z).
    czr: Vec<f64>,
    chr: Vec<f64>,
    oqr: Vec<f64>,
    ovr: Vec<f64>,
    /// B_m = L₊,η̇ Wᵀ (m × nm) by mesh column, interleaved (nm × 2m): flat(B_m u) = Σ_j u_j bmc_j.
    bmc: Vec<f64>,
    /// P_ab,i = C_z,ai B_m,ib as [`re_rows`] (nm² rows of 2m): G_ab = dot(P_ab, flat(a₁)).
    pg: Vec<f64>,
    /// Coefficients of the regular step, linear and quadratic input.
    reg: StepCoef,
    quad: StepCoef,
}

/// Diagonalise the frozen system of one contact state (module doc).
fn build_contact(md: &ModalModel, key: &[u16], kf: &[f64], h: f64) -> Result<Contact> {
    let (m, nm, n) = (md.modes, md.meshes, md.ndof);
    let wr = md.omega_ref;
    let mut a = DMatrix::<f64>::zeros(2 * m, 2 * m);
    for i in 0..m {
        a[(i, m + i)] = 1.0;
        a[(m + i, m + i)] = -md.damping[i];
        a[(m + i, i)] = -md.omega[i] * md.omega[i];
        for k in 0..m {
            a[(m + i, m + k)] -= wr * md.gyro[i * m + k];
            a[(m + i, k)] += wr * wr * md.centripetal[i * m + k];
        }
    }
    for j in 0..nm {
        let dk = kf[j] - md.k_mean[j];
        let w = &md.w[j * m..(j + 1) * m];
        for i in 0..m {
            for k in 0..m {
                a[(m + i, k)] -= dk * w[i] * w[k];
            }
        }
    }
    let fail = |why: String| {
        Error::Numerical(format!(
            "exponential integrator: contact state {key:?}: {why}; use integrator = \"dopri5\""
        ))
    };
    let ev = a.complex_eigenvalues();
    let mut lam: Vec<C64> = ev.iter().cloned().filter(|l| l.im > 0.0).collect();
    if lam.len() != m || ev.iter().any(|l| !(l.re.is_finite() && l.im.is_finite())) {
        return Err(fail(format!(
            "expected {m} under-damped mode pairs, found {} (of {} eigenvalues)",
            lam.len(),
            2 * m
        )));
    }
    lam.sort_by(|x, y| x.im.total_cmp(&y.im));
    // Right eigenvectors by inverse iteration at the computed eigenvalues.
    let ac: DMatrix<C64> = a.map(|x| C64::new(x, 0.0));
    let anorm = a.norm();
    let mut vfull = DMatrix::<C64>::zeros(2 * m, 2 * m);
    // A repeated eigenvalue (e.g. the planet modes of N ≥ 5 equally spaced planets) has an
    // eigenspace, not a vector: the members of a cluster (relative distance < 1e-7) are made
    // orthogonal to the ones found before them.
    let mut found: Vec<nalgebra::DVector<C64>> = Vec::with_capacity(m);
    for (c, &l) in lam.iter().enumerate() {
        let shift = l * (1.0 + 1e-11);
        let mut mtx = ac.clone();
        for i in 0..2 * m {
            mtx[(i, i)] -= shift;
        }
        let lu = mtx.lu();
        let cluster: Vec<usize> = (0..c)
            .filter(|&p| (lam[p] - l).norm() < 1e-7 * l.norm())
            .collect();
        let mut x = nalgebra::DVector::<C64>::from_fn(2 * m, |i, _| {
            let a = (i * (c + 3)) as f64;
            C64::new(1.0 + 0.1 * (0.7 * a).sin(), 0.3 * (1.3 * a).cos())
        });
        for _ in 0..3 {
            x = lu
                .solve(&x)
                .ok_or_else(|| fail("singular shifted matrix".into()))?;
            for &p in &cluster {
                let v = &found[p];
                let proj = v.dotc(&x);
                x -= v * proj;
            }
            let s = x.norm();
            x /= C64::new(s, 0.0);
        }
        let res = (&ac * &x - &x * l).norm() / anorm;
        let limit = if cluster.is_empty() { 1e-9 } else { 1e-6 };
        if res.is_nan() || res >= limit {
            return Err(fail(format!("eigenvector residual {res:e} at λ = {l}")));
        }
        for i in 0..2 * m {
            vfull[(i, c)] = x[i];
            vfull[(i, m + c)] = x[i].conj();
        }
        found.push(x);
    }
    let vinv = vfull
        .clone()
        .try_inverse()
        .ok_or_else(|| fail("eigenvector matrix is singular".into()))?;
    let id_err = (&vinv * &vfull - DMatrix::<C64>::identity(2 * m, 2 * m))
        .iter()
        .map(|c| c.norm())
        .fold(0.0, f64::max);
    if id_err.is_nan() || id_err >= 1e-7 {
        return Err(fail(format!(
            "eigenvector matrix is ill-conditioned (‖V⁻¹V − I‖ = {id_err:e})"
        )));
    }
    let l: Vec<C64> = (0..m)
        .flat_map(|i| (0..2 * m).map(move |k| (i, k)))
        .map(|(i, k)| vinv[(i, k)])
        .collect();
    let vy: Vec<C64> = (0..2 * m)
        .flat_map(|r| (0..m).map(move |c| (r, c)))
        .map(|(r, c)| vfull[(r, c)] * 2.0)
        .collect();
    let lv: Vec<C64> = (0..m)
        .flat_map(|i| (0..m).map(move |k| (i, k)))
        .map(|(i, k)| vinv[(i, m + k)])
        .collect();
    let mut bm = vec![C64::new(0.0, 0.0); m * nm];
    let mut bt = vec![C64::new(0.0, 0.0); m];
    for i in 0..m {
        for k in 0..m {
            let lik = lv[i * m + k];
            for j in 0..nm {
                bm[i * nm + j] += lik * md.w[j * m + k];
            }
            bt[i] += lik * md.load[k];
        }
    }
    let mut cz = vec![C64::new(0.0, 0.0); nm * m];
    let mut ch = vec![C64::new(0.0, 0.0); m];
    for c in 0..m {
        for k in 0..m {
            let v = vy[k * m + c];
            for j in 0..nm {
                cz[j * m + c] += v * md.w[j * m + k];
            }
            ch[c] += v * md.hvib[k];
        }
    }
    let mut oq = vec![C64::new(0.0, 0.0); n * m];
    let mut ov = vec![C64::new(0.0, 0.0); n * m];
    for d in 0..n {
        for c in 0..m {
            let (mut sq, mut sv) = (C64::new(0.0, 0.0), C64::new(0.0, 0.0));
            for k in 0..m {
                let p = md.phi[d * m + k];
                sq += vy[k * m + c] * p;
                sv += vy[(m + k) * m + c] * p;
            }
            oq[d * m + c] = sq;
            ov[d * m + c] = sv;
        }
    }
    let bmc: Vec<f64> = (0..nm)
        .flat_map(|j| (0..m).map(move |i| (i, j)))
        .flat_map(|(i, j)| [bm[i * nm + j].re, bm[i * nm + j].im])
        .collect();
    let mut c = Contact {
        key: key.to_vec(),
        k_frozen: kf.to_vec(),
        lam,
        l,
        vy,
        bt,
        lv,
        czr: re_rows(&cz),
        chr: re_rows(&ch),
        oqr: re_rows(&oq),
        ovr: re_rows(&ov),
        bmc,
        pg: (0..nm * nm)
            .flat_map(|ab| (0..m).map(move |i| (ab / nm, ab % nm, i)))
            .flat_map(|(a, b, i)| {
                let p = cz[a * m + i] * bm[i * nm + b];
                [p.re, -p.im]
            })
            .collect(),
        reg: StepCoef::sized(m, nm),
        quad: StepCoef::sized(m, nm),
    };
    let mut reg = StepCoef::sized(m, nm);
    reg.fill(h, &c, nm, false);
    let mut quad = StepCoef::sized(m, nm);
    quad.fill(h, &c, nm, true);
    c.reg = reg;
    c.quad = quad;
    Ok(c)
}

/// Solve the dense n × n system A x = b in place (partial pivoting; A is destroyed, x in b).
/// Returns false when a pivot vanishes. The mesh counts of 3 to 6 planets (6, 8, 10, 12) get
/// fixed-size copies that the compiler unrolls.
#[inline(always)]
fn solve_dense(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    match n {
        6 => solve_fixed::<6, 36>(a, b),
        8 => solve_fixed::<8, 64>(a, b),
        10 => solve_fixed::<10, 100>(a, b),
        12 => solve_fixed::<12, 144>(a, b),
        _ => solve_general(a, b, n),
    }
}

/// Gaussian elimination with partial pivoting on a stack copy of compile-time size N (the
/// same operations in the same order as [`solve_general`], so the same result; NN = N²).
#[inline(always)]
fn solve_fixed<const N: usize, const NN: usize>(a: &mut [f64], b: &mut [f64]) -> bool {
    let mut m = [[0.0f64; N]; N];
    for (row, src) in m.iter_mut().zip(a[..NN].chunks_exact(N)) {
        row.copy_from_slice(src);
    }
    let mut x = [0.0f64; N];
    x.copy_from_slice(&b[..N]);
    for col in 0..N {
        let mut piv = col;
        for r in col + 1..N {
            if m[r][col].abs() > m[piv][col].abs() {
                piv = r;
            }
        }
        if m[piv][col] == 0.0 || !m[piv][col].is_finite() {
            return false;
        }
        if piv != col {
            m.swap(col, piv);
            x.swap(col, piv);
        }
        let inv = 1.0 / m[col][col];
        let pivot_row = m[col];
        for r in col + 1..N {
            let f = m[r][col] * inv;
            for k in col..N {
                m[r][k] -= f * pivot_row[k];
            }
            x[r] -= f * x[col];
        }
    }
    for col in (0..N).rev() {
        let mut s = x[col];
        for k in col + 1..N {
            s -= m[col][k] * x[k];
        }
        x[col] = s / m[col][col];
    }
    b[..N].copy_from_slice(&x);
    true
}

/// Gaussian elimination with partial pivoting on an n × n row-major matrix.
fn solve_general(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    for col in 0..n {
        let mut piv = col;
        for r in col + 1..n {
            if a[r * n + col].abs() > a[piv * n + col].abs() {
                piv = r;
            }
        }
        if a[piv * n + col] == 0.0 || !a[piv * n + col].is_finite() {
            return false;
        }
        if piv != col {
            for k in 0..n {
                a.swap(col * n + k, piv * n + k);
            }
            b.swap(col, piv);
        }
        let inv = 1.0 / a[col * n + col];
        for r in col + 1..n {
            let f = a[r * n + col] * inv;
            for k in col..n {
                a[r * n + k] -= f * a[col * n + k];
            }
            b[r] -= f * b[col];
        }
    }
    for col in (0..n).rev() {
        let mut s = b[col];
        for k in col + 1..n {
            s -= a[col * n + k] * b[k];
        }
        b[col] = s / a[col * n + col];
    }
    true
}

/// The exponential integrator with its work buffers and contact-state cache.
#[derive(Debug, Clone, Default)]
pub struct ExpIntegrator {
    states: Vec<Contact>,
    cur: usize,
    z: Vec<C64>,
    zs: Vec<C64>,
    g0: Vec<C64>,
    gm: Vec<C64>,
    gk: Vec<C64>,
    bu: Vec<C64>,
    iz: Vec<C64>,
    u0: Vec<f64>,
    u1: Vec<f64>,
    um: Vec<f64>,
    k: Vec<f64>,
    e: Vec<f64>,
    s: Vec<f64>,
    dk: Vec<f64>,
    delta: Vec<f64>,
    amat: Vec<f64>,
    y: Vec<f64>,
    r: Vec<f64>,
    r_prev: Vec<f64>,
    r_ext: Vec<f64>,
    impulse: Vec<f64>,
    with_impulse: bool,
    yout: Vec<f64>,
    key: Vec<u16>,
    kf: Vec<f64>,
    scratch: StepCoef,
    /// The previous step had the regular length and lies in the current contact state, so
    /// g₋ and u₋ are valid and the quadratic input form applies.
    hist: bool,
    /// Contact states diagonalised in the last call.
    pub contact_states: usize,
}

impl ExpIntegrator {
    /// A new integrator (buffers are sized on the first call).
    pub fn new() -> Self {
        Self::default()
    }

    fn size(&mut self, md: &ModalModel) {
        let (m, nm, n) = (md.modes, md.meshes, md.ndof);
        let zc = || vec![C64::new(0.0, 0.0); m];
        self.z = zc();
        self.zs = zc();
        self.g0 = zc();
        self.gm = zc();
        self.gk = zc();
        self.bu = zc();
        self.iz = zc();
        for v in [
            &mut self.u0,
            &mut self.u1,
            &mut self.um,
            &mut self.k,
            &mut self.e,
            &mut self.s,
            &mut self.dk,
            &mut self.delta,
            &mut self.impulse,
            &mut self.kf,
        ] {
            *v = vec![0.0; nm];
        }
        self.amat = vec![0.0; nm * nm];
        self.y = vec![0.0; 2 * m];
        self.r = vec![0.0; m];
        self.r_prev = vec![0.0; m];
        self.r_ext = vec![0.0; m];
        self.yout = vec![0.0; 2 * n + nm];
        self.key = vec![0; nm];
        self.scratch = StepCoef::sized(m, nm);
        self.states.clear();
    }

    /// Enter the contact state of the segment after t (y holds the state (η, η̇) at t):
    /// rotate the modal coordinates and recompute the input at t on the new pieces.
    fn enter<S: ContactSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        t_next_break: Option<f64>,
        h: f64,
    ) -> Result<()> {
        let t_mid = match t_next_break {
            Some(b) => 0.5 * (t + b),
            None => t + 0.5 * h,
        };
        sys.select_contact(t_mid, &mut self.key, &mut self.kf);
        let md = sys.modal();
        let idx = match self.states.iter().position(|c| c.key == self.key) {
            Some(i) => i,
            None => {
                self.states.push(build_contact(md, &self.key, &self.kf, h)?);
                self.states.len() - 1
            }
        };
        self.cur = idx;
        self.hist = false;
        let c = &self.states[idx];
        let m = md.modes;
        for i in 0..m {
            let row = &c.l[i * 2 * m..(i + 1) * 2 * m];
            let mut s = C64::new(0.0, 0.0);
            for (l, y) in row.iter().zip(&self.y) {
                s += l * y;
            }
            self.z[i] = s;
        }
        self.input_at(sys, t);
        Ok(())
    }

    /// u(t) and g(t) of the current state from z (and r from y) at t.
    fn input_at<S: ContactSystem + ?Sized>(&mut self, sys: &mut S, t: f64) {
        let (m, nm, constant) = {
            let md = sys.modal();
            (md.modes, md.meshes, md.constant_speed)
        };
        let c = &self.states[self.cur];
        let zf = flat(&self.z);
        let hv = dot(&c.chr, zf);
        let torque = sys.torque(t);
        sys.mesh_state(t, hv, &mut self.k, &mut self.e);
        for j in 0..nm {
            let d = dot(&c.czr[2 * j * m..2 * (j + 1) * m], zf);
            self.u0[j] = -(self.k[j] - c.k_frozen[j]) * d + self.k[j] * self.e[j];
        }
        for i in 0..m {
            let mut g = c.bt[i] * torque;
            if !constant {
                for k in 0..m {
                    g += c.lv[i * m + k] * self.r[k];
                }
            }
            self.g0[i] = g;
        }
        let g0 = flat_mut(&mut self.g0);
        for j in 0..nm {
            let u = self.u0[j];
            for (g, b) in g0.iter_mut().zip(&c.bmc[2 * j * m..2 * (j + 1) * m]) {
                *g += b * u;
            }
        }
    }

    /// Speed terms r = −(Ω − Ω_r) Ĝ η̇ + (Ω² − Ω_r²) K̂_Ω η at t from y, into `self.r`.
    fn speed_terms(&mut self, md: &ModalModel, om: f64) {
        let m = md.modes;
        let (eta, deta) = self.y.split_at(m);
        let dw = om - md.omega_ref;
        let dw2 = om * om - md.omega_ref * md.omega_ref;
        for i in 0..m {
            let mut s = 0.0;
            for k in 0..m {
                s += -dw * md.gyro[i * m + k] * deta[k] + dw2 * md.centripetal[i * m + k] * eta[k];
            }
            self.r[i] = s;
        }
    }

    /// y = Re(vy z) of the current state.
    fn state_y(&mut self) {
        let c = &self.states[self.cur];
        let m = self.z.len();
        for r in 0..2 * m {
            self.y[r] = c.vy[r * m..(r + 1) * m]
                .iter()
                .zip(&self.z)
                .map(|(a, b)| (a * b).re)
                .sum();
        }
    }

    /// One step of length τ to t1 (module doc). `regular` uses the cached coefficients of the
    /// state, quadratic in the input when the previous step allows it ([`StepCoef`]).
    #[inline(always)]
    fn step<S: ContactSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t1: f64,
        tau: f64,
        regular: bool,
        tau_prev: f64,
    ) -> Result<()> {
        let (m, nm, constant) = {
            let md = sys.modal();
            (md.modes, md.meshes, md.constant_speed)
        };
        if !regular {
            let c = &self.states[self.cur];
            self.scratch.fill(tau, c, nm, false);
        }
        // Disjoint borrows of the work buffers, as slices of their exact lengths (no bounds
        // checks or reloads of the vector headers in the loops below).
        let Self {
            states,
            cur,
            z,
            zs,
            g0,
            gm,
            gk,
            bu,
            iz,
            u0,
            u1,
            um,
            k,
            e,
            s,
            dk,
            delta,
            amat,
            r,
            r_prev,
            r_ext,
            impulse,
            with_impulse,
            scratch,
            hist,
            ..
        } = self;
        let c = &states[*cur];
        let co = match (regular, *hist) {
            (true, true) => &c.quad,
            (true, false) => &c.reg,
            _ => &*scratch,
        };
        let torque = sys.torque(t1);
        if !constant {
            // r(t1) extrapolated linearly from the two previous steps.
            let a = if tau_prev > 0.0 { tau / tau_prev } else { 0.0 };
            for i in 0..m {
                r_ext[i] = r[i] + a * (r[i] - r_prev[i]);
            }
        }
        let (ce, ca0, ca1, cam) = (&co.e[..m], &co.a0[..m], &co.a1[..m], &co.am[..m]);
        let (z, zs, g0, gm, gk) = (
            &mut z[..m],
            &mut zs[..m],
            &mut g0[..m],
            &mut gm[..m],
            &mut gk[..m],
        );
        let bt = &c.bt[..m];
        for i in 0..m {
            let mut g = bt[i] * torque;
            if !constant {
                for (l, rv) in c.lv[i * m..(i + 1) * m].iter().zip(r_ext.iter()) {
                    g += l * rv;
                }
            }
            gk[i] = g;
            let mut zi = ce[i] * z[i] + ca0[i] * g0[i] + ca1[i] * g;
            if co.quadratic {
                zi += cam[i] * gm[i];
            }
            zs[i] = zi;
        }
        let zsf = flat(zs);
        let hv = dot(&c.chr, zsf);
        let (k, e) = (&mut k[..nm], &mut e[..nm]);
        sys.mesh_state(t1, hv, k, e);
        let (dk, s) = (&mut dk[..nm], &mut s[..nm]);
        for j in 0..nm {
            dk[j] = k[j] - c.k_frozen[j];
            s[j] = k[j] * e[j];
        }
        // (I + G diag(dk)) δ = δ* + G s.
        let (delta, amat) = (&mut delta[..nm], &mut amat[..nm * nm]);
        for (a, (grow, arow)) in
            co.g.chunks_exact(nm)
                .zip(amat.chunks_exact_mut(nm))
                .enumerate()
        {
            let mut d = dot(&c.czr[2 * a * m..2 * (a + 1) * m], zsf);
            for b in 0..nm {
                d += grow[b] * s[b];
                arow[b] = grow[b] * dk[b];
            }
            arow[a] += 1.0;
            delta[a] = d;
        }
        if !solve_dense(amat, delta, nm) {
            return Err(Error::Numerical(format!(
                "exponential integrator: singular mesh system at t = {t1:.9e} s"
            )));
        }
        let u1s = &mut u1[..nm];
        for j in 0..nm {
            u1s[j] = s[j] - dk[j] * delta[j];
        }
        if !u1s.iter().all(|v| v.is_finite()) {
            return Err(Error::Numerical(format!(
                "exponential integrator: non-finite (NaN/inf) mesh force at t = {t1:.9e} s"
            )));
        }
        let bu = &mut bu[..m];
        {
            let buf = flat_mut(bu);
            buf.fill(0.0);
            for (u, col) in u1s.iter().zip(c.bmc.chunks_exact(2 * m)) {
                for (b, w) in buf.iter_mut().zip(col) {
                    *b += w * u;
                }
            }
        }
        let iz = &mut iz[..m];
        if *with_impulse {
            let (j0, jg0, jg1, jgm) = (&co.j0[..m], &co.jg0[..m], &co.jg1[..m], &co.jgm[..m]);
            for i in 0..m {
                let g1 = gk[i] + bu[i];
                let mut v = j0[i] * z[i] + jg0[i] * g0[i] + jg1[i] * g1;
                if co.quadratic {
                    v += jgm[i] * gm[i];
                }
                iz[i] = v;
            }
        }
        for i in 0..m {
            let g1 = gk[i] + bu[i];
            z[i] = zs[i] + ca1[i] * bu[i];
            gm[i] = g0[i];
            g0[i] = g1;
        }
        if *with_impulse {
            // Impulses: ∫F_j = k̂_j Re(C_z ∫z) − ∫u_j.
            let izf = flat(iz);
            let (u0, um) = (&u0[..nm], &um[..nm]);
            for (j, (imp, row)) in impulse[..nm]
                .iter_mut()
                .zip(c.czr.chunks_exact(2 * m))
                .enumerate()
            {
                *imp += c.k_frozen[j] * dot(row, izf)
                    - (co.w0 * u0[j] + co.w1 * u1s[j] + co.wm * um[j]);
            }
        }
        *hist = regular;
        // u₋ ← u₀, u₀ ← u₁.
        std::mem::swap(um, u0);
        std::mem::swap(u0, u1);
        if !constant {
            // Replace the extrapolated speed terms in g(t1) by the actual ones.
            self.state_y();
            let om = sys.omega_c(t1);
            std::mem::swap(&mut self.r_prev, &mut self.r);
            self.speed_terms(sys.modal(), om);
            let c = &self.states[self.cur];
            for i in 0..m {
                let mut g = C64::new(0.0, 0.0);
                for k in 0..m {
                    g += c.lv[i * m + k] * (self.r[k] - self.r_ext[k]);
                }
                self.g0[i] += g;
            }
        }
        Ok(())
    }

    /// Report the grid point i at t: [q, q̇(, J)] to `out`.
    #[inline(always)]
    fn emit(
        &mut self,
        out: &mut dyn FnMut(usize, f64, &[f64]),
        i: usize,
        t: f64,
        (n, nm): (usize, usize),
    ) {
        self.output(n, nm);
        let len = if self.with_impulse { 2 * n + nm } else { 2 * n };
        out(i, t, &self.yout[..len]);
    }

    /// Write the output state [q, q̇, J] at the current z.
    #[inline(always)]
    fn output(&mut self, n: usize, nm: usize) {
        let c = &self.states[self.cur];
        let m = self.z.len();
        let zf = flat(&self.z);
        for d in 0..n {
            self.yout[d] = dot(&c.oqr[2 * d * m..2 * (d + 1) * m], zf);
            self.yout[n + d] = dot(&c.ovr[2 * d * m..2 * (d + 1) * m], zf);
        }
        self.yout[2 * n..2 * n + nm].copy_from_slice(&self.impulse);
    }
}

impl<S: ContactSystem + ?Sized> Integrator<S> for ExpIntegrator {
    /// Integrate from (t0, y0) to t_end, y0 = [q, q̇] or [q, q̇, J] (J, the mesh impulses, are
    /// then integrated and reported too; q must be M-orthogonal to the rigid-body mode),
    /// reporting [q, q̇(, J)] at every grid point. Steps end on the grid (divided into pieces
    /// of at most [`MAX_STEP_S`]) and on every breakpoint of the system.
    fn integrate_grid(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        grid: OutputGrid,
        out: &mut dyn FnMut(usize, f64, &[f64]),
    ) -> Result<IntegrationStats> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU reports AVX2.
            return unsafe { self.grid_avx2(sys, t0, y0, t_end, grid, out) };
        }
        self.grid_body(sys, t0, y0, t_end, grid, out)
    }
}

impl ExpIntegrator {
    /// [`ExpIntegrator::grid_body`] compiled for AVX2 (without FMA, so that results are
    /// bit-identical to the generic build).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn grid_avx2<S: ContactSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        grid: OutputGrid,
        out: &mut dyn FnMut(usize, f64, &[f64]),
    ) -> Result<IntegrationStats> {
        self.grid_body(sys, t0, y0, t_end, grid, out)
    }

    /// The integration loop of [`Integrator::integrate_grid`].
    #[inline(always)]
    fn grid_body<S: ContactSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        grid: OutputGrid,
        out: &mut dyn FnMut(usize, f64, &[f64]),
    ) -> Result<IntegrationStats> {
        let md = sys.modal().clone();
        let (n, m, nm) = (md.ndof, md.modes, md.meshes);
        let with_impulse = match y0.len() {
            l if l == 2 * n => false,
            l if l == 2 * n + nm => true,
            l => {
                return Err(Error::input(
                    "y0",
                    format!("must have {} or {} entries, got {l}", 2 * n, 2 * n + nm),
                ))
            }
        };
        if t_end < t0 || !t0.is_finite() || !t_end.is_finite() {
            return Err(Error::input(
                "t_end",
                format!("must be finite and ≥ t0 = {t0}, got {t_end}"),
            ));
        }
        if grid.n > 0 && (grid.t_first < t0 - 1e-12 || grid.t_last() > t_end + 1e-9) {
            return Err(Error::input(
                "grid",
                format!("must lie in [{t0}, {t_end}] s"),
            ));
        }
        self.size(&md);
        self.with_impulse = with_impulse;
        // η = Φᵀ M q, η̇ = Φᵀ M q̇.
        for i in 0..m {
            let (mut a, mut b) = (0.0, 0.0);
            for d in 0..n {
                let p = md.phi[d * m + i] * md.mass[d];
                a += p * y0[d];
                b += p * y0[n + d];
            }
            self.y[i] = a;
            self.y[m + i] = b;
        }
        if with_impulse {
            self.impulse.copy_from_slice(&y0[2 * n..]);
        }
        let dt = if grid.n > 1 { grid.dt } else { MAX_STEP_S };
        let sub = ((dt / MAX_STEP_S) * (1.0 - 1e-9)).ceil().max(1.0) as i64;
        let hs = dt / sub as f64;
        let tol = 1e-7 * hs;
        let mut t = t0;
        if !md.constant_speed {
            self.speed_terms(&md, sys.omega_c(t));
            self.r_prev.copy_from_slice(&self.r);
        }
        let mut tb = sys.next_break(t);
        self.enter(sys, t, tb, hs)?;
        let mut stats = IntegrationStats::default();
        let mut next_out = 0usize;
        if grid.n > 0 && (grid.t_first - t).abs() <= tol {
            self.emit(out, 0, grid.time(0), (n, nm));
            next_out = 1;
        }
        let max_steps = (((t_end - t0) / hs) * 4.0) as u64 + 1_000_000;
        let mut tau_prev = 0.0;
        while t < t_end - tol {
            // Next point of the step lattice t_first + k·hs after t.
            let kn = ((t - grid.t_first) / hs + 1e-7).floor() as i64 + 1;
            let mut t1 = (grid.t_first + kn as f64 * hs).min(t_end);
            let mut on_lattice = true;
            let mut landing = false;
            if let Some(b) = tb {
                if b <= t + tol {
                    // A breakpoint at the current time: enter the next state without stepping.
                    self.state_y();
                    tb = sys.next_break(b.max(t));
                    self.enter(sys, t, tb, hs)?;
                    continue;
                }
                if b < t1 - tol {
                    t1 = b;
                    on_lattice = false;
                    landing = true;
                } else if b <= t1 + tol {
                    landing = true;
                }
            }
            let tau = t1 - t;
            let regular = (tau - hs).abs() <= 1e-9 * hs;
            self.step(sys, t1, tau, regular, tau_prev)?;
            tau_prev = tau;
            stats.steps += 1;
            stats.rhs_evals += 1;
            if stats.steps > max_steps {
                return Err(Error::Numerical(format!(
                    "exponential integrator: more than {max_steps} steps by t = {t1:.6e} s"
                )));
            }
            t = t1;
            if on_lattice && kn % sub == 0 && kn >= 0 {
                let i = (kn / sub) as usize;
                if i == next_out && i < grid.n {
                    self.emit(out, i, grid.time(i), (n, nm));
                    next_out += 1;
                }
            }
            if landing {
                self.state_y();
                tb = sys.next_break(t);
                self.enter(sys, t, tb, hs)?;
            }
        }
        while next_out < grid.n {
            self.emit(out, next_out, grid.time(next_out), (n, nm));
            next_out += 1;
        }
        self.contact_states = self.states.len();
        Ok(stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phi_functions_match_their_definitions() {
        for &(re, im) in &[
            (0.3, 0.1),
            (-0.02, 1.6),
            (-1.2, 0.4),
            (1e-6, 1e-5),
            (-0.45, 0.2),
        ] {
            let x = C64::new(re, im);
            let [p0, p1, p2, p3, p4] = phis(x);
            let one = C64::new(1.0, 0.0);
            // φ_{k+1} = (φ_k − 1/k!)/x, evaluated where it does not cancel (|x| ≥ 0.1).
            if x.norm() > 0.1 {
                assert!((p0 - x.exp()).norm() < 1e-14);
                assert!((p1 - (p0 - one) / x).norm() < 1e-13);
                assert!((p2 - (p1 - one) / x).norm() < 1e-12);
                assert!((p3 - (p2 - one * 0.5) / x).norm() < 1e-11);
                assert!((p4 - (p3 - one / 6.0) / x).norm() < 1e-10);
            } else {
                assert!((p1 - one).norm() < 1e-4 && (p2 - one * 0.5).norm() < 1e-4);
                assert!((p3 - one / 6.0).norm() < 1e-4);
                assert!((p4 - one / 24.0).norm() < 1e-4);
            }
        }
    }

    #[test]
    fn dense_solve_solves() {
        let mut a = vec![0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let a0 = a.clone();
        let mut b = vec![3.0, 2.0, 4.0];
        let b0 = b.clone();
        assert!(solve_dense(&mut a, &mut b, 3));
        for r in 0..3 {
            let s: f64 = (0..3).map(|k| a0[r * 3 + k] * b[k]).sum();
            assert!((s - b0[r]).abs() < 1e-12);
        }
        // The fixed-size copies (n = 6, 8, 10, 12), with a zero leading pivot.
        for n in [6usize, 8, 10, 12] {
            let a0: Vec<f64> = (0..n * n)
                .map(|i| {
                    if i == 0 {
                        0.0
                    } else {
                        ((i * 7 % 11) as f64 - 5.0) / 3.0 + if i % (n + 1) == 0 { 4.0 } else { 0.0 }
                    }
                })
                .collect();
            let b0: Vec<f64> = (0..n).map(|i| i as f64 - 2.5).collect();
            let (mut a, mut b) = (a0.clone(), b0.clone());
            assert!(solve_dense(&mut a, &mut b, n));
            for r in 0..n {
                let s: f64 = (0..n).map(|k| a0[r * n + k] * b[k]).sum();
                assert!(
                    (s - b0[r]).abs() < 1e-10,
                    "n = {n}, row {r}: {s} vs {}",
                    b0[r]
                );
            }
        }
    }
}
