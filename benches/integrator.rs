//! Criterion benchmark of the DOPRI5 integrator on a system the size of the planetary model.
//!
//! 21 DOF (42 states) mass-normalised linear system q̈ + B q̇ + A q = f(t) with dense 21×21
//! A = Φ diag(ω²) Φᵀ and B = Φ diag(2ζω) Φᵀ, Φ a random orthogonal matrix (seeded), natural
//! frequencies spread like Chen & Shao's Table 3 up to 21 kHz, ζ = 0.05, a static load plus a
//! 350 Hz "mesh" force. 0.1 s with output at 20 kHz (2001 samples), rtol 1e-6.
//!
//! Variants: `dense` (O(n²) RHS, like the model), `modal` (the same spectrum decoupled: O(n)
//! RHS, nearly the same steps, so its time per step is the integrator's own cost),
//! `mesh_landing` / `mesh_blind` (the dense system plus 8 rank-one "mesh" springs
//! k_j(t) v_j v_jᵀ (k̄ = 0.05 ω_top² each) whose stiffness jumps twice per 350 Hz mesh cycle, as in the planetary model,
//! integrated with and without landing on the breakpoints from `profile::Breakpoints`), and
//! `rhs_42_states/*` (one RHS call, to subtract). Each integration group reports throughput in
//! accepted steps, so criterion's "elem/s" is steps per second.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gearsynth::integrate::{Dopri5, Dopri5Options, OdeSystem, OutputGrid};
use gearsynth::profile::{Breakpoints, MeshClock, SpeedProfile};
use gearsynth::stiffness::MeshTable;
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::hint::black_box;

const NDOF: usize = 21;
const ZETA: f64 = 0.05;
/// Natural frequencies (Hz): Table 3 of Chen & Shao (2013) with the doubles, 21 values.
const FREQS: [f64; NDOF] = [
    1.0, 1115.0, 1115.0, 2003.0, 2003.0, 2878.0, 2878.0, 3112.0, 3642.0, 3714.0, 3951.0, 3951.0,
    5255.0, 11485.0, 13273.0, 13273.0, 16278.0, 18115.0, 19701.0, 19701.0, 21005.0,
];

struct Dense {
    a: Vec<f64>, // row-major 21×21
    b: Vec<f64>,
    f0: Vec<f64>,
    f1: Vec<f64>,
}

impl OdeSystem for Dense {
    fn dim(&self) -> usize {
        2 * NDOF
    }
    fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
        let (x, v) = y.split_at(NDOF);
        let (dx, dv) = d.split_at_mut(NDOF);
        dx.copy_from_slice(v);
        let s = (2.0 * PI * 350.0 * t).sin();
        for (i, dvi) in dv.iter_mut().enumerate() {
            let ra = &self.a[i * NDOF..(i + 1) * NDOF];
            let rb = &self.b[i * NDOF..(i + 1) * NDOF];
            let mut acc = self.f0[i] + self.f1[i] * s;
            for j in 0..NDOF {
                acc -= ra[j] * x[j] + rb[j] * v[j];
            }
            *dvi = acc;
        }
    }
}

/// Contact ratio of the mesh-like springs.
const EPS_C: f64 = 1.6;
/// Mesh phases (cycles): 4 sun–planet meshes, 4 ring–planet meshes 0.3 cycle later
/// (Z_s = 30, Z_r = 70, 4 equally spaced planets: γ = 0, ½, 0, ½).
const PHASES: [f64; 8] = [0.0, 0.5, 0.0, 0.5, 0.3, 0.8, 0.3, 0.8];

/// `Dense` plus 8 mesh springs: A(t) = A + Σ_j k_j(t) v_j v_jᵀ (positive definite) with k_j read from a
/// contact-ratio-1.6 table (1.15 k̄ with two pairs, 0.775 k̄ with one) at h(t) + γ_j.
struct Meshed {
    base: Dense,
    table: MeshTable,
    clock: MeshClock,
    /// Sparse 6-entry vectors: (index, value).
    v: Vec<[(usize, f64); 6]>,
    vx: Vec<f64>,
}

impl OdeSystem for Meshed {
    fn dim(&self) -> usize {
        2 * NDOF
    }
    fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
        self.base.rhs(t, y, d);
        let h = self.clock.mesh_cycles(t);
        for (j, vj) in self.v.iter().enumerate() {
            let dk = self.table.eval(h + PHASES[j]);
            let mut proj = 0.0;
            for &(i, c) in vj {
                proj += c * y[i];
            }
            self.vx[j] = dk * proj;
        }
        for (j, vj) in self.v.iter().enumerate() {
            for &(i, c) in vj {
                d[NDOF + i] -= c * self.vx[j];
            }
        }
    }
}

fn meshed(base: Dense, rng: &mut ChaCha8Rng) -> (Meshed, Breakpoints) {
    let w_top = 2.0 * PI * FREQS[NDOF - 1];
    let kbar = 0.05 * w_top * w_top;
    let (a, b) = (1.15 * kbar, 0.775 * kbar);
    let table = MeshTable::from_fn(1, 16, &[0.0, EPS_C - 1.0], |h| {
        if h - h.floor() < EPS_C - 1.0 {
            a
        } else {
            b
        }
    })
    .unwrap();
    let clock = MeshClock::new(SpeedProfile::constant(1000.0).unwrap(), 30, 70).unwrap();
    let mut bp = Breakpoints::new(clock);
    for g in PHASES {
        bp.add_table(&table, g).unwrap();
    }
    let v = (0..PHASES.len())
        .map(|_| {
            let mut e = [(0usize, 0.0f64); 6];
            let mut norm = 0.0;
            for (k, slot) in e.iter_mut().enumerate() {
                let c: f64 = rng.gen_range(-1.0..1.0);
                *slot = ((k * 7 + rng.gen_range(0..NDOF)) % NDOF, c);
                norm += c * c;
            }
            for slot in &mut e {
                slot.1 /= norm.sqrt();
            }
            e
        })
        .collect();
    (
        Meshed {
            base,
            table,
            clock,
            v,
            vx: vec![0.0; PHASES.len()],
        },
        bp,
    )
}

struct Modal {
    w2: Vec<f64>,
    c: Vec<f64>,
    g0: Vec<f64>,
    g1: Vec<f64>,
}

impl OdeSystem for Modal {
    fn dim(&self) -> usize {
        2 * NDOF
    }
    fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
        let s = (2.0 * PI * 350.0 * t).sin();
        for i in 0..NDOF {
            d[i] = y[NDOF + i];
            d[NDOF + i] = self.g0[i] + self.g1[i] * s - self.w2[i] * y[i] - self.c[i] * y[NDOF + i];
        }
    }
}

fn systems(rng: &mut ChaCha8Rng) -> (Dense, Modal) {
    let r = DMatrix::from_fn(NDOF, NDOF, |_, _| rng.gen_range(-1.0..1.0));
    let phi = r.qr().q();
    let w: Vec<f64> = FREQS.iter().map(|f| 2.0 * PI * f).collect();
    let lam = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        NDOF,
        w.iter().map(|w| w * w),
    ));
    let dmp = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        NDOF,
        w.iter().map(|w| 2.0 * ZETA * w),
    ));
    let a = &phi * lam * phi.transpose();
    let b = &phi * dmp * phi.transpose();
    // Loads: static ~ 1e-5 m deflection in the low modes, 10 % fluctuation.
    let f0: Vec<f64> = (0..NDOF)
        .map(|i| 1e-5 * w[3] * w[3] * (1.0 + 0.1 * i as f64))
        .collect();
    let f1: Vec<f64> = f0.iter().map(|f| 0.1 * f).collect();
    let to_modal = |f: &[f64]| -> Vec<f64> {
        (0..NDOF)
            .map(|k| (0..NDOF).map(|i| phi[(i, k)] * f[i]).sum())
            .collect()
    };
    let modal = Modal {
        w2: w.iter().map(|w| w * w).collect(),
        c: w.iter().map(|w| 2.0 * ZETA * w).collect(),
        g0: to_modal(&f0),
        g1: to_modal(&f1),
    };
    let row_major = |m: &DMatrix<f64>| {
        let mut v = vec![0.0; NDOF * NDOF];
        for i in 0..NDOF {
            for j in 0..NDOF {
                v[i * NDOF + j] = m[(i, j)];
            }
        }
        v
    };
    let dense = Dense {
        a: row_major(&a),
        b: row_major(&b),
        f0,
        f1,
    };
    (dense, modal)
}

fn opts() -> Dopri5Options {
    let xs = 1e-5;
    let vs = xs * 2.0 * PI * 2000.0;
    let rtol = 1e-6;
    let mut atol = vec![rtol * xs; NDOF];
    atol.extend(std::iter::repeat_n(rtol * vs, NDOF));
    Dopri5Options::new(rtol, atol)
}

const GRID: OutputGrid = OutputGrid {
    t_first: 0.0,
    dt: 1.0 / 20_000.0,
    n: 2001,
};

fn run<S: OdeSystem>(
    d: &mut Dopri5,
    sys: &mut S,
    bp: Option<&Breakpoints>,
    sink: &mut [f64],
) -> gearsynth::signals::IntegrationStats {
    let y0 = [0.0; 2 * NDOF];
    d.integrate(
        sys,
        0.0,
        &y0,
        0.1,
        GRID,
        |t| bp.and_then(|b| b.next_after(t)),
        |i, _, y| sink[i] = y[NDOF - 1],
    )
    .expect("integration")
}

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(2013);
    let (mut dense, mut modal) = systems(&mut rng);
    let (mut mesh, bp) = meshed(systems(&mut ChaCha8Rng::seed_from_u64(2013)).0, &mut rng);
    let mut d = Dopri5::new(2 * NDOF, opts()).unwrap();
    let mut sink = vec![0.0; GRID.n];
    let st_dense = run(&mut d, &mut dense, None, &mut sink);
    let st_modal = run(&mut d, &mut modal, None, &mut sink);
    let st_land = run(&mut d, &mut mesh, Some(&bp), &mut sink);
    let st_blind = run(&mut d, &mut mesh, None, &mut sink);
    let nbreaks = {
        let (mut t, mut n) = (0.0, 0);
        while let Some(tb) = bp.next_after(t).filter(|&tb| tb < 0.1) {
            n += 1;
            t = tb;
        }
        n
    };
    println!("dense 42-state system, 0.1 s: {st_dense:?}");
    println!("modal 42-state system, 0.1 s: {st_modal:?}");
    println!("meshed, landing on {nbreaks} breakpoints, 0.1 s: {st_land:?}");
    println!("meshed, blind, 0.1 s: {st_blind:?}");

    let mut g = c.benchmark_group("dopri5_42_states_0.1s");
    g.sample_size(20);
    g.throughput(Throughput::Elements(st_dense.steps));
    g.bench_function("dense", |b| {
        b.iter(|| black_box(run(&mut d, &mut dense, None, &mut sink)))
    });
    g.throughput(Throughput::Elements(st_modal.steps));
    g.bench_function("modal", |b| {
        b.iter(|| black_box(run(&mut d, &mut modal, None, &mut sink)))
    });
    g.throughput(Throughput::Elements(st_land.steps));
    g.bench_function("mesh_landing", |b| {
        b.iter(|| black_box(run(&mut d, &mut mesh, Some(&bp), &mut sink)))
    });
    g.throughput(Throughput::Elements(st_blind.steps));
    g.bench_function("mesh_blind", |b| {
        b.iter(|| black_box(run(&mut d, &mut mesh, None, &mut sink)))
    });
    g.finish();

    let y: Vec<f64> = (0..2 * NDOF).map(|i| 1e-6 * i as f64).collect();
    let mut dy = vec![0.0; 2 * NDOF];
    let mut g = c.benchmark_group("rhs_42_states");
    g.bench_function("dense", |b| {
        b.iter(|| {
            dense.rhs(black_box(0.01), black_box(&y), &mut dy);
            black_box(dy[30])
        })
    });
    g.bench_function("mesh", |b| {
        b.iter(|| {
            mesh.rhs(black_box(0.01), black_box(&y), &mut dy);
            black_box(dy[30])
        })
    });
    g.bench_function("modal", |b| {
        b.iter(|| {
            modal.rhs(black_box(0.01), black_box(&y), &mut dy);
            black_box(dy[30])
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
