//! How much of a housing accelerometer's signal is the integration grid's fold: the chen2013
//! gearbox at constant speed, healthy or with a cracked sun tooth, simulated in full at
//! oversampling R = 4 (the default) and R = 8, and from one period of its steady state
//! (`periodic`, whose images fold onto the mesh lines, not between them), then read by the two
//! radial ring accelerometers of the benchmark-v2 recipes without noise.
//!
//! The fold puts a full run's harmonics near R·f_s onto (k + frac(R f_s / f_m)) f_m; at
//! 1000 rpm (f_m = 350 Hz) and R = 4 that is (k + 0.43) f_m and (k + 0.57) f_m, with their
//! carrier-order sidebands. Printed per case and channel: the RMS of the difference to the
//! periodic form over the periodic form's RMS, overall and in 2–4 kHz and 6–8 kHz, and the
//! energy within ±0.12 f_m of the fold frequencies over that within ±0.12 f_m of the mesh
//! harmonics, in 2–8.5 kHz (Hann window).
//!
//! Measured at 1000 rpm, healthy, R = 4: with gearsynth 0.8.0 (forces from point samples of the
//! mesh impulse, accelerations from point samples of the displacement) difference 2.6 %, 2.2 %
//! in 2–4 kHz, 7.7 % in 6–8 kHz, fold energy 2.9e-3; with 0.9.0 (full runs from the integrals
//! Q and K, `antialias` module doc) 0.65 %, 0.55 %, 1.95 % and 2e-5, the periodic form's own
//! floor (it still took point samples of q and J), the same 0.62 % at R = 8; with 0.10.0 (the
//! periodic form from box means of Q and K) 0.23 %, 0.10 %, 0.70 % and 2e-5, 0.19 % at R = 8.
//! Sun Crack2 H the same 0.23 %, 2400 rpm 0.20 %, 600 rpm 0.21 %.
//!
//! `cargo run --release --example fold_at_sensor [rpm] [fault]`, e.g. `1000 sun:crack2.H`.

use gearsynth::antialias::{self, AntiAlias};
use gearsynth::config::ConfigFile;
use gearsynth::kinematics::Kinematics;
use gearsynth::periodic::{self, Periodic};
use gearsynth::sensor::{self, SensorConfig};
use gearsynth::signals::SimResult;
use gearsynth::stiffness::fault_tables;
use realfft::RealFftPlanner;

const SENSORS: &str = r#"
accelerometers = [
  { name = "acc_ring_0deg", angle_deg = 0.0, axis = "radial" },
  { name = "acc_ring_90deg", angle_deg = 90.0, axis = "radial" },
]
noise = { mode = "snr", snr_db = 200.0, reference = "self" }
"#;

/// Power spectrum |X(f)|² of the Hann-windowed series and its bin width (Hz).
fn spectrum(x: &[f32], fs: f64) -> (Vec<f64>, f64) {
    let n = x.len();
    let mut buf: Vec<f64> = x
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let w = 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n as f64).cos();
            f64::from(*v) * w
        })
        .collect();
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let mut spec = fft.make_output_vec();
    fft.process(&mut buf, &mut spec).expect("fft");
    (spec.iter().map(|c| c.norm_sqr()).collect(), fs / n as f64)
}

/// RMS of `a − b` over the RMS of `b`, for the bins in [lo, hi) Hz (Parseval on plain FFTs).
fn rel_diff(a: &[f32], b: &[f32], fs: f64, lo: f64, hi: f64) -> f64 {
    let n = a.len();
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let spec = |x: &[f64]| {
        let mut buf = x.to_vec();
        let mut s = fft.make_output_vec();
        fft.process(&mut buf, &mut s).expect("fft");
        s
    };
    let d: Vec<f64> = a.iter().zip(b).map(|(p, q)| f64::from(p - q)).collect();
    let r: Vec<f64> = b.iter().map(|q| f64::from(*q)).collect();
    let (sd, sr) = (spec(&d), spec(&r));
    let df = fs / n as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for (k, (p, q)) in sd.iter().zip(&sr).enumerate() {
        let f = k as f64 * df;
        if f >= lo && f < hi && k > 0 {
            num += p.norm_sqr();
            den += q.norm_sqr();
        }
    }
    (num / den).sqrt()
}

/// Fold-line energy over mesh-line energy in 2–8.5 kHz.
fn fold_ratio(x: &[f32], fs: f64, f_m: f64, fold_frac: f64) -> f64 {
    let (p, df) = spectrum(x, fs);
    let (mut fold, mut mesh) = (0.0, 0.0);
    for (k, v) in p.iter().enumerate() {
        let f = k as f64 * df;
        if !(2000.0..8500.0).contains(&f) {
            continue;
        }
        let o = (f / f_m).fract();
        if !(0.12..=0.88).contains(&o) {
            mesh += v;
        } else if (o - fold_frac).abs() < 0.12 || (o - (1.0 - fold_frac)).abs() < 0.12 {
            fold += v;
        }
    }
    fold / mesh
}

fn main() -> gearsynth::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let rpm: f64 = args.get(1).map_or(1000.0, |s| s.parse().expect("rpm"));
    let fault = args.get(2).map_or("healthy", String::as_str);
    let cfg = ConfigFile::chen2013();
    let gb = cfg.gearbox()?;
    let mut op = cfg.operating()?;
    op.speed_rpm = rpm;
    op.speed_end_rpm = rpm;
    let mut sim = cfg.simulation()?;
    sim.duration_s = 16384.0 / sim.sampling_rate_hz;
    sim.settle_s = 0.1;
    let f = cfg.fault(fault)?;
    let tables = fault_tables(&gb, f.as_ref())?;
    let sensors = SensorConfig::from_value(&toml::from_str(SENSORS).expect("sensor table"))?;
    let outputs = sensor::required_outputs(&sensors, gb.planets);
    let fs = sim.sampling_rate_hz;
    let f_m = Kinematics::new(
        gb.sun.teeth,
        gb.ring.teeth,
        gb.planet.teeth,
        gb.planets,
        rpm / 60.0,
    )
    .f_m;
    let measure = |s: &SimResult| -> gearsynth::Result<Vec<Vec<f32>>> {
        Ok(sensor::measure(s, &gb, &sensors, 1)?.channels)
    };
    let reference = match periodic::simulate_periodic(
        &gb,
        &tables,
        &op,
        &sim,
        &AntiAlias::default(),
        Some(&outputs),
        Some(periodic::record_cycles(&gb)),
    )? {
        Periodic::Accepted { sim, .. } => measure(&sim)?,
        _ => panic!("not periodic: choose a constant-speed case"),
    };
    println!("{fault} at {rpm} rpm, f_m = {f_m:.2} Hz; one-period form as reference (its images on the mesh lines)");
    for (i, name) in ["acc_ring_0deg", "acc_ring_90deg"].iter().enumerate() {
        let frac = (4.0 * fs / f_m).fract();
        println!(
            "  periodic  {name}: fold/mesh energy 2–8.5 kHz {:.5}",
            fold_ratio(&reference[i], fs, f_m, frac)
        );
    }
    for r in [4usize, 8] {
        let aa = AntiAlias {
            oversampling: r,
            half_taps: 12 * r,
            ..AntiAlias::default()
        };
        let full = measure(&antialias::simulate_outputs(
            &gb,
            &tables,
            &op,
            &sim,
            &aa,
            Some(&outputs),
        )?)?;
        let frac = (r as f64 * fs / f_m).fract();
        for (i, name) in ["acc_ring_0deg", "acc_ring_90deg"].iter().enumerate() {
            println!(
                "  full R={r}  {name}: difference {:.4} overall, {:.4} in 2–4 kHz, {:.4} in 6–8 kHz; \
                 fold/mesh energy 2–8.5 kHz {:.5} (fold at {:.2} f_m)",
                rel_diff(&full[i], &reference[i], fs, 0.0, fs / 2.0),
                rel_diff(&full[i], &reference[i], fs, 2000.0, 4000.0),
                rel_diff(&full[i], &reference[i], fs, 6000.0, 8000.0),
                fold_ratio(&full[i], fs, f_m, frac),
                frac.min(1.0 - frac),
            );
        }
    }
    Ok(())
}
