//! Tests of the DOPRI5 integrator (`gearsynth::integrate`) and of the speed/torque profiles
//! (`gearsynth::profile`) against analytic solutions, an independent fixed-step RK4 and
//! numerical quadrature. Tolerances are stated at each assertion.

use gearsynth::integrate::{Dopri5, Dopri5Options, OdeSystem, OutputGrid};
use gearsynth::Error;
use std::f64::consts::PI;

// ------------------------------------------------------------------------------------------
// Test systems
// ------------------------------------------------------------------------------------------

/// x'' + 2ζω x' + ω² x = F cos(Ω t), state (x, v).
struct Oscillator {
    omega: f64,
    zeta: f64,
    force: f64,
    big_omega: f64,
}

impl OdeSystem for Oscillator {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = y[1];
        d[1] = -2.0 * self.zeta * self.omega * y[1] - self.omega * self.omega * y[0]
            + self.force * (self.big_omega * t).cos();
    }
}

impl Oscillator {
    /// Exact (x, v) for x(0) = x0, v(0) = v0 (underdamped, ζ < 1).
    fn exact(&self, t: f64, x0: f64, v0: f64) -> (f64, f64) {
        let (w, z, wf) = (self.omega, self.zeta, self.big_omega);
        // Particular solution X cos(Ωt) + Y sin(Ωt).
        let den = (w * w - wf * wf).powi(2) + (2.0 * z * w * wf).powi(2);
        let px = self.force * (w * w - wf * wf) / den;
        let py = self.force * 2.0 * z * w * wf / den;
        let xp = px * (wf * t).cos() + py * (wf * t).sin();
        let vp = -px * wf * (wf * t).sin() + py * wf * (wf * t).cos();
        // Homogeneous part from the remaining initial conditions.
        let a = x0 - px;
        let b0 = v0 - py * wf;
        let wd = w * (1.0 - z * z).sqrt();
        let s = z * w;
        let bb = (b0 + s * a) / wd;
        let e = (-s * t).exp();
        let (c, sn) = ((wd * t).cos(), (wd * t).sin());
        let xh = e * (a * c + bb * sn);
        let vh = e * (-s * (a * c + bb * sn) + (-a * wd * sn + bb * wd * c));
        (xh + xp, vh + vp)
    }
}

/// Mesh-like 2-DOF system: m1 x1'' = −k1 x1 − c1 x1' − k(t)(x1 − x2),
/// m2 x2'' = −k2 x2 − k(t)(x2 − x1) + F. The coupling k(t) = Σ_n κ_n(t/T + γ_n) sums four
/// "meshes" with phases γ_n, each piecewise constant like a spur mesh of contact ratio 1.6:
/// κ = K_HI/4 (two pairs) on [j, j + 0.6), K_LO/4 (one pair) on [j + 0.6, j + 1). So k(t) jumps
/// 8 times per 2.857 ms mesh cycle (2800 jumps/s); top natural frequency ≈ 3.6 kHz.
struct JumpSystem {
    calls: Vec<f64>,
    record: bool,
}

const T_MESH: f64 = 1.0 / 350.0;
const EPS_C: f64 = 1.6;
const PHASES: [f64; 4] = [0.0, 0.27, 0.51, 0.76];
const K_LO: f64 = 2.0e8;
const K_HI: f64 = 3.2e8;
const M1: f64 = 1.0;
const M2: f64 = 2.0;
const K1: f64 = 5.0e7;
const K2: f64 = 1.0e8;
const FORCE: f64 = 2.0e3;

impl JumpSystem {
    fn new() -> Self {
        Self {
            calls: Vec::new(),
            record: false,
        }
    }
    /// Right-continuous coupling stiffness (N/m).
    fn k(t: f64) -> f64 {
        PHASES
            .iter()
            .map(|g| {
                let h = t / T_MESH + g;
                if h - h.floor() < EPS_C - 1.0 {
                    0.25 * K_HI
                } else {
                    0.25 * K_LO
                }
            })
            .sum()
    }
    /// The next jump time strictly after t (s).
    fn next_break(t: f64) -> Option<f64> {
        let mut best = f64::INFINITY;
        for g in PHASES {
            let j = (t / T_MESH + g).floor();
            for cand in [j, j + EPS_C - 1.0, j + 1.0, j + EPS_C, j + 2.0] {
                let tb = (cand - g) * T_MESH;
                if tb > t {
                    best = best.min(tb);
                    break;
                }
            }
        }
        Some(best)
    }
    fn c1() -> f64 {
        // ~5 % damping of the fast mode.
        2.0 * 0.05 * (K_HI / M1).sqrt() * M1
    }
    fn f_with(k: f64, y: &[f64], d: &mut [f64]) {
        let (x1, x2, v1, v2) = (y[0], y[1], y[2], y[3]);
        d[0] = v1;
        d[1] = v2;
        d[2] = (-K1 * x1 - Self::c1() * v1 - k * (x1 - x2)) / M1;
        d[3] = (-K2 * x2 - k * (x2 - x1) + FORCE) / M2;
    }
}

impl OdeSystem for JumpSystem {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
        if self.record {
            self.calls.push(t);
        }
        Self::f_with(Self::k(t), y, d);
    }
}

/// Classic RK4 with a fixed step, each smooth segment split into equal sub-steps; the stiffness
/// of a segment is read once at its midpoint, so the reference never depends on which side of
/// a jump a rounded time falls (an independent reference for `JumpSystem`).
fn rk4_jump_reference(t_end: f64, max_h: f64, y0: [f64; 4], out_times: &[f64]) -> Vec<[f64; 4]> {
    let mut t = 0.0;
    let mut y = y0;
    let mut res = Vec::with_capacity(out_times.len());
    let mut oi = 0;
    while oi < out_times.len() && out_times[oi] <= 0.0 {
        res.push(y);
        oi += 1;
    }
    while t < t_end {
        let seg_end = JumpSystem::next_break(t).unwrap().min(t_end);
        // Also stop at output times so that outputs are exact RK4 nodes.
        let stop = if oi < out_times.len() {
            seg_end.min(out_times[oi])
        } else {
            seg_end
        };
        let k = JumpSystem::k(0.5 * (t + stop));
        let f = |y: &[f64; 4]| {
            let mut d = [0.0; 4];
            JumpSystem::f_with(k, y, &mut d);
            d
        };
        let len = stop - t;
        let m = (len / max_h).ceil().max(1.0) as usize;
        let h = len / m as f64;
        for _ in 0..m {
            let k1 = f(&y);
            let mut yt = [0.0; 4];
            for i in 0..4 {
                yt[i] = y[i] + 0.5 * h * k1[i];
            }
            let k2 = f(&yt);
            for i in 0..4 {
                yt[i] = y[i] + 0.5 * h * k2[i];
            }
            let k3 = f(&yt);
            for i in 0..4 {
                yt[i] = y[i] + h * k3[i];
            }
            let k4 = f(&yt);
            for i in 0..4 {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        t = stop;
        while oi < out_times.len() && out_times[oi] <= t {
            res.push(y);
            oi += 1;
        }
    }
    res
}

/// Run DOPRI5 on `JumpSystem` from rest; returns (outputs, stats).
fn run_jump(
    rtol: f64,
    land: bool,
    t_end: f64,
    grid: OutputGrid,
) -> (Vec<[f64; 4]>, gearsynth::signals::IntegrationStats) {
    let x_scale = 1e-5; // m
    let v_scale = x_scale * 2.0 * PI * 3600.0;
    let atol = vec![
        rtol * x_scale,
        rtol * x_scale,
        rtol * v_scale,
        rtol * v_scale,
    ];
    let mut d = Dopri5::new(4, Dopri5Options::new(rtol, atol)).unwrap();
    let mut sys = JumpSystem::new();
    let mut res = vec![[0.0; 4]; grid.n];
    let st = d
        .integrate(
            &mut sys,
            0.0,
            &[0.0; 4],
            t_end,
            grid,
            |t| {
                if land {
                    JumpSystem::next_break(t)
                } else {
                    None
                }
            },
            |i, _t, y| res[i].copy_from_slice(y),
        )
        .unwrap();
    (res, st)
}

// ------------------------------------------------------------------------------------------
// Integrator tests
// ------------------------------------------------------------------------------------------

#[test]
fn free_damped_oscillator_matches_analytic() {
    let mut sys = Oscillator {
        omega: 2.0 * PI * 100.0,
        zeta: 0.05,
        force: 0.0,
        big_omega: 0.0,
    };
    let rtol = 1e-9;
    let (x0, v0) = (1e-3, 0.2);
    let opts = Dopri5Options::new(rtol, vec![1e-3 * rtol, 1e-3 * sys.omega * rtol]);
    let mut d = Dopri5::new(2, opts).unwrap();
    let grid = OutputGrid {
        t_first: 0.0,
        dt: 1e-4,
        n: 2001,
    };
    let mut max_rel: f64 = 0.0;
    let st = d
        .integrate(
            &mut sys,
            0.0,
            &[x0, v0],
            0.2,
            grid,
            |_| None,
            |_, t, y| {
                let (x, _) = Oscillator {
                    omega: 2.0 * PI * 100.0,
                    zeta: 0.05,
                    force: 0.0,
                    big_omega: 0.0,
                }
                .exact(t, x0, v0);
                max_rel = max_rel.max((y[0] - x).abs() / 1e-3);
            },
        )
        .unwrap();
    println!("free oscillator: max |x − x_exact|/x0 = {max_rel:.2e}, {st:?}");
    // 20 periods at rtol 1e-9: global error within 100·rtol of the initial amplitude.
    assert!(max_rel < 1e-7, "error {max_rel}");
}

#[test]
fn forced_damped_oscillator_matches_analytic() {
    let mk = || Oscillator {
        omega: 2.0 * PI * 200.0,
        zeta: 0.05,
        force: 50.0,
        big_omega: 2.0 * PI * 170.0,
    };
    let mut sys = mk();
    let exact = mk();
    let rtol = 1e-8;
    let xs = 1e-4;
    let opts = Dopri5Options::new(rtol, vec![xs * rtol, xs * sys.omega * rtol]);
    let mut d = Dopri5::new(2, opts).unwrap();
    let grid = OutputGrid {
        t_first: 0.0,
        dt: 5e-5,
        n: 6001,
    };
    let mut max_x: f64 = 0.0;
    let mut max_err: f64 = 0.0;
    d.integrate(
        &mut sys,
        0.0,
        &[0.0, 0.0],
        0.3,
        grid,
        |_| None,
        |_, t, y| {
            let (x, _) = exact.exact(t, 0.0, 0.0);
            max_x = max_x.max(x.abs());
            max_err = max_err.max((y[0] - x).abs());
        },
    )
    .unwrap();
    println!("forced oscillator: max |x| = {max_x:.3e}, max error = {max_err:.2e}");
    // Global error within 1e-6 of the response amplitude (100·rtol).
    assert!(
        max_err < 1e-6 * max_x,
        "error {max_err} vs amplitude {max_x}"
    );
}

#[test]
fn undamped_oscillator_conserves_energy_over_many_periods() {
    let w = 2.0 * PI * 50.0;
    let mut sys = Oscillator {
        omega: w,
        zeta: 0.0,
        force: 0.0,
        big_omega: 0.0,
    };
    let rtol = 1e-11;
    let opts = Dopri5Options::new(rtol, vec![rtol, w * rtol]);
    let mut d = Dopri5::new(2, opts).unwrap();
    let energy = |y: &[f64]| 0.5 * y[1] * y[1] + 0.5 * w * w * y[0] * y[0];
    let e0 = energy(&[1.0, 0.0]);
    let periods = 1000.0;
    let t_end = periods / 50.0;
    let grid = OutputGrid {
        t_first: 0.0,
        dt: t_end / 1000.0,
        n: 1001,
    };
    let mut max_drift: f64 = 0.0;
    let st = d
        .integrate(
            &mut sys,
            0.0,
            &[1.0, 0.0],
            t_end,
            grid,
            |_| None,
            |_, _, y| {
                max_drift = max_drift.max((energy(y) - e0).abs() / e0);
            },
        )
        .unwrap();
    let x_end = d.state()[0];
    println!("energy: max relative drift over 1000 periods = {max_drift:.2e}, {st:?}");
    // 1000 periods (246k steps) at rtol 1e-11: relative energy drift below 1e-7, end phase error tiny.
    assert!(max_drift < 1e-7, "drift {max_drift}");
    assert!((x_end - (w * t_end).cos()).abs() < 1e-6);
}

#[test]
fn dense_output_is_accurate_between_steps() {
    // Many output points per step: the interpolant, not the step ends, is being tested.
    let w = 2.0 * PI * 10.0;
    let mut sys = Oscillator {
        omega: w,
        zeta: 0.0,
        force: 0.0,
        big_omega: 0.0,
    };
    for rtol in [1e-5, 1e-8] {
        let opts = Dopri5Options::new(rtol, vec![rtol, w * rtol]);
        let mut d = Dopri5::new(2, opts).unwrap();
        let grid = OutputGrid {
            t_first: 0.0,
            dt: 1e-5,
            n: 50_001,
        };
        let mut max_err: f64 = 0.0;
        let mut max_verr: f64 = 0.0;
        let st = d
            .integrate(
                &mut sys,
                0.0,
                &[1.0, 0.0],
                0.5,
                grid,
                |_| None,
                |_, t, y| {
                    max_err = max_err.max((y[0] - (w * t).cos()).abs());
                    max_verr = max_verr.max((y[1] + w * (w * t).sin()).abs() / w);
                },
            )
            .unwrap();
        println!(
            "dense rtol {rtol:e}: {} steps for {} points, max |x err| = {max_err:.2e}, |v err|/ω = {max_verr:.2e}",
            st.steps, grid.n
        );
        assert!(grid.n as u64 > 100 * st.steps, "too few points per step");
        // The order-4 interpolant keeps the error of the same order as the step-end error.
        assert!(max_err < 50.0 * rtol, "x err {max_err} at rtol {rtol}");
        assert!(max_verr < 50.0 * rtol, "v err {max_verr} at rtol {rtol}");
    }
}

#[test]
fn breakpoints_tight_vs_loose_vs_rk4_reference() {
    let t_end = 0.02;
    let grid = OutputGrid {
        t_first: 0.0,
        dt: 5e-5,
        n: 401,
    };
    let times: Vec<f64> = (0..grid.n).map(|i| grid.time(i)).collect();
    let (tight, st_t) = run_jump(1e-12, true, t_end, grid);
    let (loose, st_l) = run_jump(1e-6, true, t_end, grid);
    let rk4 = rk4_jump_reference(t_end, 2e-7, [0.0; 4], &times);
    assert_eq!(rk4.len(), grid.n);
    let scale = tight.iter().map(|y| y[1].abs()).fold(0.0, f64::max);
    let mut e_rk4: f64 = 0.0;
    let mut e_loose: f64 = 0.0;
    for i in 0..grid.n {
        for c in 0..2 {
            e_rk4 = e_rk4.max((tight[i][c] - rk4[i][c]).abs());
            e_loose = e_loose.max((tight[i][c] - loose[i][c]).abs());
        }
    }
    println!(
        "jump system: |x| ≤ {scale:.3e} m; tight vs RK4 {e_rk4:.2e} m, tight vs rtol 1e-6 {e_loose:.2e} m; \
         tight {st_t:?}, loose {st_l:?}"
    );
    // RK4 at h ≤ 0.2 µs (global error ~ (hω)⁴ ~ 1e-9 relative) agrees with rtol 1e-12 DOPRI5.
    assert!(e_rk4 < 1e-8 * scale, "tight vs RK4: {e_rk4}");
    // rtol 1e-6 agrees with the reference to within 1e-4 of the amplitude (100·rtol).
    assert!(e_loose < 1e-4 * scale, "loose vs tight: {e_loose}");
}

#[test]
fn landing_on_breakpoints_cuts_work() {
    let t_end = 0.05;
    let grid = OutputGrid {
        t_first: 0.0,
        dt: 5e-5,
        n: 1001,
    };
    let (reference, _) = run_jump(1e-12, true, t_end, grid);
    let scale = reference.iter().map(|y| y[1].abs()).fold(0.0, f64::max);
    for rtol in [1e-5, 1e-7] {
        let (with, st_w) = run_jump(rtol, true, t_end, grid);
        let (without, st_n) = run_jump(rtol, false, t_end, grid);
        let err = |r: &Vec<[f64; 4]>| {
            r.iter()
                .zip(&reference)
                .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
                .fold(0.0, f64::max)
                / scale
        };
        let (ew, en) = (err(&with), err(&without));
        println!(
            "rtol {rtol:e}: landing   {st_w:?}, rel. error {ew:.2e}\n\
             rtol {rtol:e}: blind     {st_n:?}, rel. error {en:.2e}\n\
             → rhs evals ×{:.2}, rejected {} vs {}",
            st_n.rhs_evals as f64 / st_w.rhs_evals as f64,
            st_w.rejected,
            st_n.rejected
        );
        // 140 jumps in 50 ms: stepping blindly costs several rejections per jump.
        assert!(
            st_n.rejected >= 20 * st_w.rejected.max(5),
            "rejected: landing {} vs blind {}",
            st_w.rejected,
            st_n.rejected
        );
        assert!(
            st_n.rhs_evals as f64 >= 1.4 * st_w.rhs_evals as f64,
            "rhs evals: landing {} vs blind {}",
            st_w.rhs_evals,
            st_n.rhs_evals
        );
        // And landing is accurate (100·rtol of the amplitude) and more accurate than blind.
        assert!(
            ew < 100.0 * rtol && ew < en,
            "landing error {ew}, blind {en}"
        );
    }
}

#[test]
fn rhs_is_never_sampled_on_a_breakpoint_but_right_next_to_it() {
    let mut sys = JumpSystem::new();
    sys.record = true;
    let rtol = 1e-7;
    let mut d = Dopri5::new(4, Dopri5Options::uniform(4, rtol, 1e-12)).unwrap();
    let t_end = 0.01;
    d.integrate(
        &mut sys,
        0.0,
        &[0.0; 4],
        t_end,
        OutputGrid {
            t_first: 0.0,
            dt: 0.0,
            n: 0,
        },
        JumpSystem::next_break,
        |_, _, _| {},
    )
    .unwrap();
    let mut t = 0.0;
    let mut nbreaks = 0;
    while let Some(tb) = JumpSystem::next_break(t) {
        if tb >= t_end {
            break;
        }
        nbreaks += 1;
        // Some evaluation just left and just right of tb (landing + restart), none on it, and
        // every sample reads the stiffness of its own segment.
        let left = sys.calls.iter().any(|&c| c < tb && tb - c < 1e-11);
        let right = sys.calls.iter().any(|&c| c > tb && c - tb < 1e-11);
        let on = sys.calls.contains(&tb);
        assert!(
            left && right && !on,
            "break {tb}: left {left} right {right} on {on}"
        );
        t = tb;
    }
    assert!(nbreaks >= 6);
    assert_eq!(d.time(), t_end);
}

#[test]
fn nan_rhs_is_a_numerical_error() {
    struct Bad;
    impl OdeSystem for Bad {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
            d[0] = if t > 0.5 { f64::NAN } else { -y[0] };
        }
    }
    let mut d = Dopri5::new(1, Dopri5Options::uniform(1, 1e-6, 1e-9)).unwrap();
    let grid = OutputGrid {
        t_first: 0.0,
        dt: 0.1,
        n: 11,
    };
    let r = d.integrate(&mut Bad, 0.0, &[1.0], 1.0, grid, |_| None, |_, _, _| {});
    match r {
        Err(Error::Numerical(m)) => {
            println!("{m}");
            assert!(m.contains("t = ") && m.contains("non-finite"), "{m}");
            // The failure is located near t = 0.5.
            assert!(
                d.time() > 0.4 && d.time() <= 0.5 + 1e-9,
                "stopped at {}",
                d.time()
            );
        }
        other => panic!("expected Numerical, got {other:?}"),
    }
    // NaN already at t0.
    struct AllNan;
    impl OdeSystem for AllNan {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, _y: &[f64], d: &mut [f64]) {
            d[0] = f64::NAN;
        }
    }
    let r = d.integrate(&mut AllNan, 0.0, &[1.0], 1.0, grid, |_| None, |_, _, _| {});
    assert!(matches!(r, Err(Error::Numerical(_))));
}

#[test]
fn max_steps_is_a_numerical_error() {
    let mut sys = Oscillator {
        omega: 2.0 * PI * 1000.0,
        zeta: 0.0,
        force: 0.0,
        big_omega: 0.0,
    };
    let mut opts = Dopri5Options::uniform(2, 1e-8, 1e-12);
    opts.max_steps = 50;
    let mut d = Dopri5::new(2, opts).unwrap();
    let grid = OutputGrid {
        t_first: 0.0,
        dt: 0.0,
        n: 0,
    };
    match d.integrate(
        &mut sys,
        0.0,
        &[1.0, 0.0],
        1.0,
        grid,
        |_| None,
        |_, _, _| {},
    ) {
        Err(Error::Numerical(m)) => {
            println!("{m}");
            assert!(m.contains("max_steps = 50") && m.contains("t = "), "{m}");
        }
        other => panic!("expected Numerical, got {other:?}"),
    }
}

#[test]
fn step_size_underflow_is_a_numerical_error() {
    // y' = y² blows up at t = 1: the step size collapses before the state overflows.
    struct Blowup;
    impl OdeSystem for Blowup {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
            d[0] = y[0] * y[0];
        }
    }
    let mut d = Dopri5::new(1, Dopri5Options::uniform(1, 1e-8, 1e-8)).unwrap();
    let grid = OutputGrid {
        t_first: 0.0,
        dt: 0.0,
        n: 0,
    };
    match d.integrate(&mut Blowup, 0.0, &[1.0], 2.0, grid, |_| None, |_, _, _| {}) {
        Err(Error::Numerical(m)) => {
            println!("{m}");
            assert!(m.contains("t = "), "{m}");
            assert!(
                d.time() > 0.99 && d.time() < 1.0 + 1e-6,
                "stopped at {}",
                d.time()
            );
        }
        other => panic!("expected Numerical, got {other:?}"),
    }
}

#[test]
fn bad_call_arguments_are_input_errors() {
    let mut sys = Oscillator {
        omega: 1.0,
        zeta: 0.0,
        force: 0.0,
        big_omega: 0.0,
    };
    let mut d = Dopri5::new(2, Dopri5Options::uniform(2, 1e-6, 1e-9)).unwrap();
    let g = |t_first, dt, n| OutputGrid { t_first, dt, n };
    let field = |r: gearsynth::Result<_>| match r {
        Err(Error::Input(e)) => e.field,
        other => panic!("expected input error, got {other:?}"),
    };
    assert_eq!(
        field(d.integrate(
            &mut sys,
            0.0,
            &[1.0],
            1.0,
            g(0.0, 0.1, 2),
            |_| None,
            |_, _, _| {}
        )),
        "y0"
    );
    assert_eq!(
        field(d.integrate(
            &mut sys,
            0.0,
            &[1.0, 0.0],
            -1.0,
            g(0.0, 0.1, 2),
            |_| None,
            |_, _, _| {}
        )),
        "t_end"
    );
    assert_eq!(
        field(d.integrate(
            &mut sys,
            0.0,
            &[1.0, 0.0],
            1.0,
            g(0.0, 0.1, 12),
            |_| None,
            |_, _, _| {}
        )),
        "grid.n"
    );
    assert_eq!(
        field(d.integrate(
            &mut sys,
            0.0,
            &[1.0, 0.0],
            1.0,
            g(-0.5, 0.1, 2),
            |_| None,
            |_, _, _| {}
        )),
        "grid.t_first"
    );
    assert_eq!(
        field(d.integrate(
            &mut sys,
            0.0,
            &[1.0, 0.0],
            1.0,
            g(0.0, 0.1, 2),
            Some,
            |_, _, _| {}
        )),
        "next_break"
    );
}

#[test]
fn grid_covers_both_ends_exactly_and_buffers_are_reused() {
    // Output at t0 and at t_end; a second call on the same integrator gives identical results.
    let mut sys = Oscillator {
        omega: 2.0 * PI,
        zeta: 0.1,
        force: 1.0,
        big_omega: 3.0,
    };
    let mut d = Dopri5::new(2, Dopri5Options::uniform(2, 1e-9, 1e-12)).unwrap();
    let grid = OutputGrid {
        t_first: 0.0,
        dt: 0.1,
        n: 31,
    };
    let mut a = Vec::new();
    let s1 = d
        .integrate(
            &mut sys,
            0.0,
            &[1.0, 0.0],
            3.0,
            grid,
            |_| None,
            |i, t, y| a.push((i, t, y[0])),
        )
        .unwrap();
    let end1 = d.state().to_vec();
    let mut b = Vec::new();
    let s2 = d
        .integrate(
            &mut sys,
            0.0,
            &[1.0, 0.0],
            3.0,
            grid,
            |_| None,
            |i, t, y| b.push((i, t, y[0])),
        )
        .unwrap();
    assert_eq!(a, b);
    assert_eq!(s1, s2);
    assert_eq!(a.len(), 31);
    assert_eq!(a[0].2, 1.0);
    assert_eq!(a[30].2, end1[0]);
}

// ------------------------------------------------------------------------------------------
// Profiles
// ------------------------------------------------------------------------------------------

use gearsynth::config::{Operating, SpeedProfileKind};
use gearsynth::profile::{carrier_ratio, Breakpoints, MeshClock, SpeedProfile, TorqueProfile};
use gearsynth::stiffness::MeshTable;

const RPM: f64 = 2.0 * PI / 60.0;

fn profiles() -> Vec<(&'static str, SpeedProfile)> {
    vec![
        ("constant", SpeedProfile::constant(1000.0).unwrap()),
        ("ramp up", SpeedProfile::ramp(1000.0, 3000.0, 0.4).unwrap()),
        (
            "ramp down",
            SpeedProfile::ramp(3000.0, 600.0, 0.25).unwrap(),
        ),
        (
            "sinusoidal",
            SpeedProfile::sinusoidal(1500.0, 400.0, 7.0).unwrap(),
        ),
    ]
}

/// ∫₀ᵗ ω dτ by composite 5-point Gauss–Legendre on m panels.
fn quad(p: &SpeedProfile, t: f64, m: usize) -> f64 {
    let x = [
        0.0,
        -0.538_469_310_105_683_1,
        0.538_469_310_105_683_1,
        -0.906_179_845_938_664,
        0.906_179_845_938_664,
    ];
    let w = [
        0.568_888_888_888_888_9,
        0.478_628_670_499_366_5,
        0.478_628_670_499_366_5,
        0.236_926_885_056_189_1,
        0.236_926_885_056_189_1,
    ];
    let hh = t / m as f64;
    let mut s = 0.0;
    for k in 0..m {
        let c = (k as f64 + 0.5) * hh;
        for j in 0..5 {
            s += w[j] * 0.5 * hh * p.sun_speed(c + 0.5 * hh * x[j]);
        }
    }
    s
}

#[test]
fn sun_angle_matches_quadrature_of_speed() {
    for (name, p) in profiles() {
        let mut worst: f64 = 0.0;
        for i in 1..=40 {
            let t = 0.6 * i as f64 / 40.0;
            // Panels aligned with the ramp end for the ramps (kink at T): use many panels.
            let q = quad(&p, t, 4000);
            let a = p.sun_angle(t);
            worst = worst.max((a - q).abs() / q.abs());
        }
        println!("{name}: max |θ − ∫ω|/θ = {worst:.2e}");
        // Gauss–Legendre with 4000 panels is exact to ~1e-13 on smooth pieces; a ramp kink
        // inside one panel costs at most (Δω·h²)/θ ~ 1e-9.
        assert!(worst < 1e-8, "{name}: {worst}");
    }
}

#[test]
fn ramp_and_sinusoid_values() {
    let r = SpeedProfile::ramp(1000.0, 3000.0, 0.4).unwrap();
    assert!((r.sun_speed(0.0) - 1000.0 * RPM).abs() < 1e-9);
    assert!((r.sun_speed(0.2) - 2000.0 * RPM).abs() < 1e-9);
    assert!((r.sun_speed(0.4) - 3000.0 * RPM).abs() < 1e-9);
    assert!((r.sun_speed(1.0) - 3000.0 * RPM).abs() < 1e-9);
    assert!((r.sun_acceleration(0.1) - 2000.0 * RPM / 0.4).abs() < 1e-9);
    assert_eq!(r.sun_acceleration(0.5), 0.0);
    // θ(T) = mean speed × T; after T linear at ω₁.
    assert!((r.sun_angle(0.4) - 2000.0 * RPM * 0.4).abs() < 1e-9);
    assert!((r.sun_angle(0.5) - (2000.0 * RPM * 0.4 + 3000.0 * RPM * 0.1)).abs() < 1e-9);
    assert_eq!(r.next_kink_after(0.1), Some(0.4));
    assert_eq!(r.next_kink_after(0.4), None);

    let s = SpeedProfile::sinusoidal(1500.0, 400.0, 5.0).unwrap();
    assert!((s.sun_speed(0.0) - 1500.0 * RPM).abs() < 1e-9);
    assert!((s.sun_speed(0.05) - 1900.0 * RPM).abs() < 1e-9); // quarter period
    assert!((s.sun_speed(0.15) - 1100.0 * RPM).abs() < 1e-9);
    // Over a whole period the fluctuation integrates to zero.
    assert!((s.sun_angle(0.2) - 1500.0 * RPM * 0.2).abs() < 1e-9);
    // Half period: ω₀ T/2 + 2A/Ω.
    let expect = 1500.0 * RPM * 0.1 + 2.0 * 400.0 * RPM / (2.0 * PI * 5.0);
    assert!((s.sun_angle(0.1) - expect).abs() < 1e-9);
    let (lo, hi) = s.speed_bounds();
    assert!((lo - 1100.0 * RPM).abs() < 1e-9 && (hi - 1900.0 * RPM).abs() < 1e-9);

    // Carrier and relative rotation for the paper's 30/70 set.
    let c = SpeedProfile::constant(1000.0).unwrap();
    assert!((carrier_ratio(30, 70) - 0.3).abs() < 1e-15);
    assert!((c.carrier_speed(0.1, 30, 70) - 300.0 * RPM).abs() < 1e-9);
    assert!((c.sun_relative_speed(0.1, 30, 70) - 700.0 * RPM).abs() < 1e-9);
    assert!((c.sun_relative_angle(0.3, 30, 70) - 700.0 * RPM * 0.3).abs() < 1e-9);
    assert!((c.carrier_angle(0.3, 30, 70) - 300.0 * RPM * 0.3).abs() < 1e-9);

    let tq = TorqueProfile::new(300.0, 30.0, 10.0).unwrap();
    assert!((tq.torque(0.025) - 330.0).abs() < 1e-9);
    assert!((tq.torque(0.075) - 270.0).abs() < 1e-9);
}

#[test]
fn angle_inversion_round_trips_and_is_monotone() {
    for (name, p) in profiles() {
        let mut prev = f64::NEG_INFINITY;
        let mut worst: f64 = 0.0;
        for i in 0..=2000 {
            let t = -0.05 + 0.7 * i as f64 / 2000.0;
            let th = p.sun_angle(t);
            let back = p.time_at_sun_angle(th);
            worst = worst.max((back - t).abs());
            // Relative angle inversion with the paper's tooth counts.
            let phi = p.sun_relative_angle(t, 30, 70);
            let back2 = p.time_at_sun_relative_angle(phi, 30, 70);
            worst = worst.max((back2 - t).abs());
            assert!(back >= prev, "{name}: not monotone at t = {t}");
            prev = back;
        }
        println!("{name}: max |t(θ(t)) − t| = {worst:.2e} s");
        // A few ulps of t (≤ 0.65 s).
        assert!(worst < 1e-14, "{name}: {worst}");
    }
}

#[test]
fn profiles_refuse_non_positive_speeds() {
    let field = |r: gearsynth::Result<SpeedProfile>| match r {
        Err(Error::Input(e)) => e.field,
        other => panic!("expected input error, got {other:?}"),
    };
    assert_eq!(field(SpeedProfile::constant(0.0)), "operating.speed_rpm");
    assert_eq!(field(SpeedProfile::constant(-5.0)), "operating.speed_rpm");
    assert_eq!(
        field(SpeedProfile::ramp(1000.0, 0.0, 1.0)),
        "operating.speed_end_rpm"
    );
    assert_eq!(field(SpeedProfile::ramp(1000.0, 2000.0, 0.0)), "duration_s");
    assert_eq!(
        field(SpeedProfile::sinusoidal(1000.0, 1000.0, 5.0)),
        "operating.speed_fluctuation_rpm"
    );
    let mut op = Operating::chen2013();
    op.speed_profile = SpeedProfileKind::Sinusoidal;
    op.speed_fluctuation_rpm = 1200.0;
    op.speed_fluctuation_hz = 3.0;
    assert_eq!(
        field(SpeedProfile::from_operating(&op, 1.0)),
        "operating.speed_fluctuation_rpm"
    );
    // The config's operating point works and is constant at 1000 rpm.
    let p = SpeedProfile::from_operating(&Operating::chen2013(), 1.0).unwrap();
    assert_eq!(p.kind(), SpeedProfileKind::Constant);
    assert!((p.sun_speed(0.7) - 1000.0 * RPM).abs() < 1e-9);
    let mut ramp = Operating::chen2013();
    ramp.speed_profile = SpeedProfileKind::Ramp;
    ramp.speed_end_rpm = 2000.0;
    let p = SpeedProfile::from_operating(&ramp, 0.5).unwrap();
    assert!((p.sun_speed(0.5) - 2000.0 * RPM).abs() < 1e-9);
    assert!(TorqueProfile::new(300.0, -1.0, 2.0).is_err());
}

/// Contact-ratio-1.6 mesh table with a gentle variation inside each segment.
fn test_table() -> MeshTable {
    MeshTable::from_fn(1, 32, &[0.0, EPS_C - 1.0], |h| {
        let f = h - h.floor();
        let base = if f < EPS_C - 1.0 { K_HI } else { K_LO };
        0.25 * base * (1.0 + 0.05 * (2.0 * PI * h).cos())
    })
    .unwrap()
}

#[test]
fn breakpoints_are_the_mesh_transitions_in_order() {
    let table = test_table();
    let prof = SpeedProfile::ramp(1000.0, 3000.0, 0.05).unwrap();
    let clock = MeshClock::new(prof, 30, 70).unwrap();
    let mut bp = Breakpoints::new(clock);
    for g in PHASES {
        bp.add_table(&table, g).unwrap();
    }
    assert_eq!(bp.len(), 4);
    // Walk the breakpoints over 0.06 s (past the ramp end at 0.05 s).
    let mut t = 0.0;
    let mut list = Vec::new();
    while let Some(tb) = bp.next_after(t) {
        if tb > 0.06 {
            break;
        }
        assert!(tb > t);
        list.push(tb);
        t = tb;
    }
    // Count: h(0.06) cycles × 8 transitions per cycle, + the ramp end.
    let hend = clock.mesh_cycles(0.06);
    let expected_mesh: usize = PHASES
        .iter()
        .map(|g| {
            // transitions at j and j + 0.6 in h + g, for h in (0, hend]
            let count = |pos: f64| ((hend + g - pos).floor() - (g - pos).floor()) as usize;
            count(0.0) + count(EPS_C - 1.0)
        })
        .sum();
    assert_eq!(list.len(), expected_mesh + 1, "h_end = {hend}");
    assert!(list.contains(&0.05), "ramp end missing");
    // Each breakpoint is a transition of some mesh: h(t_b) + γ within 1e-11 of j or j + 0.6.
    for &tb in &list {
        if tb == 0.05 {
            continue;
        }
        let h = clock.mesh_cycles(tb);
        let d = PHASES
            .iter()
            .flat_map(|g| [0.0, EPS_C - 1.0].map(|p| h + g - p))
            .map(|x| (x - x.round()).abs())
            .fold(f64::INFINITY, f64::min);
        assert!(d < 1e-11, "t_b = {tb}: {d} cycles from a transition");
    }
    // Between consecutive breakpoints the stiffness of each mesh is continuous: sample the
    // midpoints of the gaps against just-inside values (no transition was skipped).
    for w in list.windows(2) {
        let (a, b) = (w[0], w[1]);
        for g in PHASES {
            let k_lo = table.eval(clock.mesh_cycles(a + 1e-6 * (b - a)) + g);
            let k_hi = table.eval(clock.mesh_cycles(b - 1e-6 * (b - a)) + g);
            // Within a segment the only variation is the 5 % cosine over < 1/8 cycle.
            assert!((k_hi / k_lo - 1.0).abs() < 0.05, "jump inside ({a}, {b})");
        }
    }
}

/// The 2-DOF system of `JumpSystem` with its coupling read from a `MeshTable` at the nominal
/// mesh position of a ramp-up: the way the planetary model will use the integrator.
struct TableSystem {
    table: MeshTable,
    clock: MeshClock,
}

impl OdeSystem for TableSystem {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
        let h = self.clock.mesh_cycles(t);
        let k: f64 = PHASES.iter().map(|g| self.table.eval(h + g)).sum();
        JumpSystem::f_with(k, y, d);
    }
}

#[test]
fn ramp_driven_table_system_lands_on_profile_breakpoints() {
    let prof = SpeedProfile::ramp(1000.0, 3000.0, 0.05).unwrap();
    let clock = MeshClock::new(prof, 30, 70).unwrap();
    let table = test_table();
    let mut bp = Breakpoints::new(clock);
    for g in PHASES {
        bp.add_table(&table, g).unwrap();
    }
    let t_end = 0.05;
    let grid = OutputGrid {
        t_first: 0.0,
        dt: 5e-5,
        n: 1001,
    };
    let run = |rtol: f64, land: bool| {
        let xs = 1e-5;
        let vs = xs * 2.0 * PI * 3600.0;
        let opts = Dopri5Options::new(rtol, vec![rtol * xs, rtol * xs, rtol * vs, rtol * vs]);
        let mut d = Dopri5::new(4, opts).unwrap();
        let mut sys = TableSystem {
            table: table.clone(),
            clock,
        };
        let mut res = vec![[0.0; 4]; grid.n];
        let st = d
            .integrate(
                &mut sys,
                0.0,
                &[0.0; 4],
                t_end,
                grid,
                |t| if land { bp.next_after(t) } else { None },
                |i, _, y| res[i].copy_from_slice(y),
            )
            .unwrap();
        (res, st)
    };
    let nbreaks = {
        let mut t = 0.0;
        let mut n = 0;
        while let Some(tb) = bp.next_after(t) {
            if tb >= t_end {
                break;
            }
            n += 1;
            t = tb;
        }
        n
    };
    let (reference, st_ref) = run(1e-11, true);
    let scale = reference.iter().map(|y| y[1].abs()).fold(0.0, f64::max);
    let (land, st_land) = run(1e-6, true);
    let (blind, st_blind) = run(1e-6, false);
    let err = |r: &Vec<[f64; 4]>| {
        r.iter()
            .zip(&reference)
            .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
            .fold(0.0, f64::max)
            / scale
    };
    println!(
        "ramp 1000→3000 rpm, {nbreaks} breakpoints in {t_end} s:\n  reference {st_ref:?}\n  \
         landing {st_land:?} err {:.2e}\n  blind   {st_blind:?} err {:.2e}",
        err(&land),
        err(&blind)
    );
    // Rejections after landing stay rare (< 5 % of breakpoints): the stages never read the
    // wrong side of a jump, even though the table, the clock and the inversion round
    // independently.
    assert!(
        (st_land.rejected as f64) < 0.05 * nbreaks as f64,
        "{} rejections for {nbreaks} breakpoints",
        st_land.rejected
    );
    assert!(st_blind.rejected > 10 * st_land.rejected.max(10));
    assert!(st_blind.rhs_evals as f64 > 1.4 * st_land.rhs_evals as f64);
    assert!(err(&land) < 1e-4, "landing error {}", err(&land));
}

#[test]
fn single_mesh_helper_agrees_with_breakpoints_under_fluctuating_speed() {
    let table = test_table();
    let prof = SpeedProfile::sinusoidal(1000.0, 300.0, 20.0).unwrap();
    let clock = MeshClock::new(prof, 30, 70).unwrap();
    let g = 0.37;
    let mut bp = Breakpoints::new(clock);
    bp.add_table(&table, g).unwrap();
    let mut t = 0.0;
    let mut n = 0;
    while let Some(tb) = bp.next_after(t) {
        if tb > 0.1 {
            break;
        }
        let tb2 = clock
            .next_break_with(t, g, |h| table.next_transition_after(h))
            .unwrap();
        assert_eq!(tb, tb2, "after t = {t}");
        // The mesh really sits on a transition there (1e-11 cycles).
        let x = clock.mesh_cycles(tb) + g;
        let d = [0.0, EPS_C - 1.0]
            .map(|p| ((x - p) - (x - p).round()).abs())
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        assert!(d < 1e-11, "t_b = {tb}: {d} cycles off");
        n += 1;
        t = tb;
    }
    // 2 transitions per cycle over h(0.1 s) cycles (±1 for the end points).
    let expected = 2.0 * clock.mesh_cycles(0.1);
    assert!((n as f64 - expected).abs() <= 2.0, "{n} vs {expected}");
    // A constant table has no breakpoints.
    let mut none = Breakpoints::new(clock).without_profile_kinks();
    none.add_table(&MeshTable::constant(1e8).unwrap(), 0.0)
        .unwrap();
    assert!(none.is_empty() && none.next_after(0.0).is_none());
}

#[test]
fn continuation_from_the_final_state_matches_one_run() {
    // Two calls [0, 0.15] + [0.15, 0.3] with h_init = the last proposal agree with one call
    // [0, 0.3] to the tolerance level.
    let mk = || Oscillator {
        omega: 2.0 * PI * 30.0,
        zeta: 0.02,
        force: 3.0,
        big_omega: 2.0 * PI * 11.0,
    };
    let rtol = 1e-9;
    let opts = Dopri5Options::new(rtol, vec![1e-3 * rtol, 0.2 * rtol]);
    let none = OutputGrid {
        t_first: 0.0,
        dt: 0.0,
        n: 0,
    };
    let mut d = Dopri5::new(2, opts.clone()).unwrap();
    d.integrate(
        &mut mk(),
        0.0,
        &[1e-3, 0.0],
        0.3,
        none,
        |_| None,
        |_, _, _| {},
    )
    .unwrap();
    let one = d.state().to_vec();
    d.integrate(
        &mut mk(),
        0.0,
        &[1e-3, 0.0],
        0.15,
        none,
        |_| None,
        |_, _, _| {},
    )
    .unwrap();
    let mid = d.state().to_vec();
    let mut o2 = opts;
    o2.h_init = Some(d.last_step_proposal());
    let mut d2 = Dopri5::new(2, o2).unwrap();
    d2.integrate(&mut mk(), 0.15, &mid, 0.3, none, |_| None, |_, _, _| {})
        .unwrap();
    let two = d2.state();
    let exact = mk().exact(0.3, 1e-3, 0.0);
    assert!((one[0] - exact.0).abs() < 1e-9, "{} vs {}", one[0], exact.0);
    assert!((two[0] - exact.0).abs() < 1e-9, "{} vs {}", two[0], exact.0);
}
