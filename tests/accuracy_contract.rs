//! Accuracy contract of the time integration, judged on what users get: the band-limited
//! accelerations of every DOF and the band-limited mesh forces of every mesh (every channel
//! the sensor model can use), from `antialias::simulate` with the default integrator settings,
//! against the same pipeline with DOPRI5 at rtol 1e-9.
//!
//! Contract, per channel (f_s = 20 kHz output):
//! - **waveform**: RMS of the difference below 0.4 f_s over the RMS of the reference there
//!   (Hann-windowed spectra, power summed over the bins below 0.4 f_s) ≤ 0.5 %;
//! - **mesh lines**: every mesh harmonic k·f_m (f_m of the mean speed, k f_m < 0.4 f_s) whose
//!   reference amplitude is above 5 % of the largest one is within 1 % of the reference
//!   (amplitude = largest Hann-spectrum bin within ±1 bin of k f_m).
//!
//! Channels whose in-band RMS is below 1e-6 of the largest channel of their kind (accelerations
//! or forces) carry no signal (e.g. a DOF the symmetry keeps at rest) and are skipped.
//!
//! Cases: chen2013 healthy at 1000 rpm / 300 N·m, Crack2 H on a sun tooth and on a planet-1
//! tooth, a +200 rpm and a −200 rpm ramp, a sinusoidal speed fluctuation (±50 rpm, 5 Hz), a
//! torque fluctuation (±60 N·m, 10 Hz), and N = 3 and N = 5 planets. Records are short
//! (0.05 s settling, 0.2 s recorded) so that the test runs in seconds with the test profile;
//! the worst errors of each case are printed (`-- --nocapture`).
//!
//! What this contract cannot see: both sides integrate on the same 80 kHz grid, so harmonics
//! near it fold onto the band identically in the reference. Against the alias-free periodic
//! form (`tests/periodic_baseline.rs`) that fold is within 0.5 % of each series' in-band RMS
//! with four planets, yet 4.7 % of a housing accelerometer's RMS (7.7 % of its 6–8 kHz part),
//! because the ring modes and the housing path lift the bands where it lies (README,
//! "Constant-speed runs from one period").

mod dataset_support;
use dataset_support::set_planets;
use gearsynth::antialias::{self, AntiAlias};
use gearsynth::config::{
    ConfigFile, Gearbox, IntegratorKind, Operating, Simulation, SpeedProfileKind,
};
use gearsynth::signals::SimResult;
use gearsynth::stiffness::{fault_tables, FaultTables};
use realfft::RealFftPlanner;

const FS: f64 = 20_000.0;
const SETTLE_S: f64 = 0.05;
const RECORD_S: f64 = 0.2;
const REF_RTOL: f64 = 1e-9;
const WAVE_LIMIT: f64 = 5e-3;
const LINE_LIMIT: f64 = 1e-2;

fn chen() -> ConfigFile {
    ConfigFile::chen2013()
}

/// One case: gearbox, operating point, tables and a name.
struct Case {
    name: &'static str,
    gb: Gearbox,
    op: Operating,
    tables: FaultTables,
}

fn cases() -> Vec<Case> {
    let c = chen();
    let gb = c.gearbox().unwrap();
    let op = c.operating().unwrap();
    let healthy = fault_tables(&gb, None).unwrap();
    let mut out = Vec::new();
    let mk = |name, gb: &Gearbox, op: Operating, tables: &FaultTables| Case {
        name,
        gb: gb.clone(),
        op,
        tables: tables.clone(),
    };
    out.push(mk("healthy", &gb, op, &healthy));
    for (name, spec) in [
        ("sun crack2.H", "sun:crack2.H"),
        ("planet1 crack2.H", "planet1:crack2.H"),
    ] {
        let fault = c.fault(spec).unwrap();
        let t = fault_tables(&gb, fault.as_ref()).unwrap();
        out.push(mk(name, &gb, op, &t));
    }
    for (name, end) in [("ramp +200 rpm", 1200.0), ("ramp -200 rpm", 800.0)] {
        let mut o = op;
        o.speed_profile = SpeedProfileKind::Ramp;
        o.speed_end_rpm = end;
        out.push(mk(name, &gb, o, &healthy));
    }
    let mut o = op;
    o.speed_profile = SpeedProfileKind::Sinusoidal;
    o.speed_fluctuation_rpm = 50.0;
    o.speed_fluctuation_hz = 5.0;
    out.push(mk("sinusoidal speed ±50 rpm 5 Hz", &gb, o, &healthy));
    let mut o = op;
    o.torque_fluctuation_nm = 60.0;
    o.torque_fluctuation_hz = 10.0;
    out.push(mk("torque ±60 N·m 10 Hz", &gb, o, &healthy));
    for (name, np) in [("N = 3 planets", 3), ("N = 5 planets", 5)] {
        let mut cfg = chen();
        set_planets(&mut cfg, np);
        let g = cfg.gearbox().unwrap();
        let t = fault_tables(&g, None).unwrap();
        out.push(mk(name, &g, op, &t));
    }
    out
}

/// The test's record with the default integrator settings.
fn default_simulation() -> Simulation {
    let mut s = chen().simulation().unwrap();
    s.sampling_rate_hz = FS;
    s.duration_s = RECORD_S;
    s.settle_s = SETTLE_S;
    s
}

/// The same record with DOPRI5 at `rtol`.
fn simulation(rtol: f64) -> Simulation {
    let mut s = default_simulation();
    s.rtol = rtol;
    s.integrator = IntegratorKind::Dopri5;
    s
}

fn run(case: &Case, sim: &Simulation) -> SimResult {
    antialias::simulate(&case.gb, &case.tables, &case.op, sim, &AntiAlias::default())
        .unwrap_or_else(|e| panic!("{}: {e}", case.name))
}

/// Single-sided Hann amplitude spectrum (a unit sine reads ≈ 1).
fn spectrum(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut buf: Vec<f64> = x
        .iter()
        .enumerate()
        .map(|(i, v)| v * (0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos()))
        .collect();
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let mut out = fft.make_output_vec();
    fft.process(&mut buf, &mut out).unwrap();
    out.iter().map(|c| 4.0 * c.norm() / n as f64).collect()
}

/// Worst errors of one channel: (waveform error, worst line error, in-band RMS of the reference).
fn channel_errors(x: &[f64], r: &[f64], f_m: f64) -> (f64, f64, f64) {
    let n = r.len();
    let df = FS / n as f64;
    let m = ((0.4 * FS / df) as usize).min(n / 2);
    let d: Vec<f64> = x.iter().zip(r).map(|(a, b)| a - b).collect();
    let (sd, sr, sx) = (spectrum(&d), spectrum(r), spectrum(x));
    let pe: f64 = sd[..m].iter().map(|v| v * v).sum();
    let pr: f64 = sr[..m].iter().map(|v| v * v).sum();
    let wave = if pr > 0.0 { (pe / pr).sqrt() } else { 0.0 };
    let peak = |s: &[f64], f: f64| {
        let i = (f / df).round() as usize;
        s[i.saturating_sub(1)..(i + 2).min(s.len())]
            .iter()
            .cloned()
            .fold(0.0, f64::max)
    };
    let lines: Vec<(f64, f64)> = (1..)
        .map(|k| k as f64 * f_m)
        .take_while(|&f| f < 0.4 * FS)
        .map(|f| (peak(&sr, f), peak(&sx, f)))
        .collect();
    let largest = lines.iter().map(|l| l.0).fold(0.0, f64::max);
    let line = lines
        .iter()
        .filter(|l| l.0 > 0.05 * largest)
        .map(|(a, b)| (b - a).abs() / a)
        .fold(0.0, f64::max);
    (wave, line, pr.sqrt())
}

/// Worst (waveform, line) error over every acceleration and mesh-force channel of a run.
fn worst(x: &SimResult, r: &SimResult, op: &Operating, gb: &Gearbox) -> (f64, f64, String) {
    // Mean sun speed of the record from the exact angles.
    let n = r.len();
    let f_s =
        (r.sun_angle[n - 1] - r.sun_angle[0]) / (2.0 * std::f64::consts::PI) * FS / (n - 1) as f64;
    let f_m = f_s * (gb.sun.teeth * gb.ring.teeth) as f64 / (gb.sun.teeth + gb.ring.teeth) as f64;
    let _ = op;
    let mut out = (0.0f64, 0.0f64, String::new());
    for (kind, xs, rs, names) in [
        ("acc", &x.acceleration, &r.acceleration, &r.dof_names),
        ("force", &x.mesh_force, &r.mesh_force, &r.mesh_names),
    ] {
        let errs: Vec<_> = xs
            .iter()
            .zip(rs.iter())
            .map(|(a, b)| channel_errors(a, b, f_m))
            .collect();
        let top = errs.iter().map(|e| e.2).fold(0.0, f64::max);
        for ((w, l, p), name) in errs.iter().zip(names.iter()) {
            if *p < 1e-6 * top {
                continue;
            }
            if *w > out.0 || *l > out.1 {
                out.2 = format!("{kind} {name}");
            }
            out.0 = out.0.max(*w);
            out.1 = out.1.max(*l);
        }
    }
    out
}

fn check(sim: &Simulation, label: &str) -> Vec<(String, f64, f64)> {
    let reference = simulation(REF_RTOL);
    let mut rows = Vec::new();
    for case in cases() {
        let r = run(&case, &reference);
        let x = run(&case, sim);
        let (w, l, name) = worst(&x, &r, &case.op, &case.gb);
        println!(
            "{label}, {:<32} waveform {:.2e}  lines {:.2e}  (worst channel {name}; steps {} vs {})",
            case.name, w, l, x.stats.steps, r.stats.steps
        );
        rows.push((case.name.to_string(), w, l));
    }
    rows
}

fn assert_contract(rows: Vec<(String, f64, f64)>) {
    for (name, w, l) in rows {
        assert!(
            w <= WAVE_LIMIT,
            "{name}: in-band waveform error {w:.3e} > {WAVE_LIMIT}"
        );
        assert!(
            l <= LINE_LIMIT,
            "{name}: mesh-line error {l:.3e} > {LINE_LIMIT}"
        );
    }
}

/// The default settings (the exponential integrator) meet the contract in every case.
#[test]
fn default_integration_meets_the_accuracy_contract() {
    let sim = default_simulation();
    assert_eq!(sim.integrator, IntegratorKind::Exponential);
    assert_contract(check(&sim, "default (exponential)"));
}

/// DOPRI5 at its default tolerance (`integrator = "dopri5"`, the reference integrator)
/// meets the contract too.
#[test]
fn dopri5_at_the_default_rtol_meets_the_accuracy_contract() {
    let mut sim = default_simulation();
    sim.integrator = IntegratorKind::Dopri5;
    assert_contract(check(&sim, "dopri5"));
}

/// The measure can fail: a loose DOPRI5 tolerance (rtol 1e-2) breaks it.
#[test]
fn a_loose_tolerance_fails_the_contract() {
    let case = &cases()[1];
    let r = run(case, &simulation(REF_RTOL));
    let x = run(case, &simulation(1e-2));
    let (w, l, _) = worst(&x, &r, &case.op, &case.gb);
    assert!(
        w > WAVE_LIMIT || l > LINE_LIMIT,
        "rtol 1e-2 passed: waveform {w:.3e}, lines {l:.3e}"
    );
}

/// The study behind `config::default_rtol`: the contract measures for DOPRI5 at several
/// tolerances. Run: `cargo test --release --test accuracy_contract -- --ignored --nocapture`.
#[test]
#[ignore = "accuracy study, ~1 min in release"]
fn dopri5_tolerance_study() {
    for rtol in [1e-6, 1e-5, 3e-5, 1e-4, 3e-4] {
        check(&simulation(rtol), &format!("rtol {rtol:.0e}"));
    }
}

/// The study behind the default settling interval: every run starts from the static
/// deflection, and the start transient decays with the modal damping. A healthy run at
/// constant speed is periodic in the mesh cycle once it has settled, so the transient left at
/// time t is the change over one mesh period, max |x(t + T_m) − x(t)| over one period, relative
/// to the RMS of x (band-limited planet-1 radial acceleration and ring–planet-1 force). At
/// 1142.857 rpm (f_m = 400 Hz, T_m = 50 samples at 20 kHz), for the damping ratio of the paper
/// (0.05) and a low one (0.03), at 600 N·m and 150 N·m.
/// Run: `cargo test --release --test accuracy_contract -- --ignored --nocapture settling`.
#[test]
#[ignore = "settling study, ~10 s in release"]
fn settling_study() {
    let c = chen();
    let mut sim = simulation(1e-7);
    sim.settle_s = 0.005;
    sim.duration_s = 0.2;
    for zeta in [0.05, 0.03] {
        for torque in [300.0, 150.0] {
            let mut cfg = chen();
            cfg.gearbox.damping_ratio = zeta;
            let gb = cfg.gearbox().unwrap();
            let mut op = c.operating().unwrap();
            op.speed_rpm = 400.0 / 70.0 / 0.3 * 60.0;
            op.torque_nm = torque;
            let tables = fault_tables(&gb, None).unwrap();
            let case = Case {
                name: "settling",
                gb,
                op,
                tables,
            };
            let r = run(&case, &sim);
            let p = 50;
            let mut line = format!("zeta {zeta}, {torque} N·m:");
            for (kind, x) in [
                (
                    "acc planet1.zeta",
                    &r.acceleration[r.dof("planet1.zeta").unwrap()],
                ),
                ("force ring-planet1", &r.mesh_force[5]),
            ] {
                let n = x.len();
                let rms = (x[n / 2..].iter().map(|v| v * v).sum::<f64>() / (n / 2) as f64).sqrt();
                line.push_str(&format!(" {kind}:"));
                for t in [0.01, 0.02, 0.03, 0.04, 0.05, 0.075, 0.1] {
                    let i0 = ((t - sim.settle_s) * FS).round() as usize;
                    let d = (i0..i0 + p)
                        .map(|i| (x[i + p] - x[i]).abs())
                        .fold(0.0, f64::max);
                    line.push_str(&format!(" t={t} {:.1e}", d / rms));
                }
            }
            println!("{line}");
        }
    }
}
