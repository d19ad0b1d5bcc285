//! `gearsynth simulate --config F [--fault SPEC] [--duration S] --out F.h5 [--plot F.png] [--json]`
//!
//! Simulates one run of the lumped model and writes its time series to HDF5:
//!
//! ```text
//! /                       attrs: generator, config, fault, speed_rpm, torque_nm, mesh_frequency_hz
//! /signals/displacement   f32 [n_dof, n]  (m)     attrs: units, sampling_rate_hz, t0_s, dof_names
//! /signals/velocity       f32 [n_dof, n]  (m/s)   same attrs
//! /signals/acceleration   f32 [n_dof, n]  (m/s²)  same attrs
//! /signals/mesh_force     f32 [n_mesh, n] (N)     attrs: units, sampling_rate_hz, t0_s, mesh_names
//! /signals/mesh_stiffness f32 [n_mesh, n] (N/m)   same attrs
//! /signals/sun_angle      f64 [n] (rad, fixed frame), /signals/carrier_angle f64 [n]
//! ```
//!
//! The file is written under a temporary name and renamed at the end; on any error nothing is
//! left behind. `--json` prints a summary (statistics of planet-1 radial acceleration, mesh
//! frequency, integrator counters); `--plot` draws planet-1 radial vibration over the first
//! revolution of the sun relative to the carrier (Chen & Shao Figs. 8–9 style), its spectrum
//! and the sun-centre orbit over the whole record (Figs. 10, 12).

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::config::ConfigFile;
use crate::dataset::h5::{attr_num, attr_str, attr_strs};
use crate::error::{check_range, Error, Result};
use crate::outfile::write_atomic;
use crate::signals::SimResult;

/// Arguments of `gearsynth simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// Config file (TOML).
    #[arg(long)]
    pub config: PathBuf,
    /// Fault spec: healthy, sun:Q0,WC,Q2,ANGLE, planetK:…, or a named case (sun:crack2.Ds).
    #[arg(long, default_value = "healthy")]
    pub fault: String,
    /// Recorded duration (s), overriding `[simulation] duration_s`.
    #[arg(long)]
    pub duration: Option<f64>,
    /// HDF5 output file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// PNG plot: planet-1 radial vibration, spectrum, sun-centre orbit.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print a JSON summary.
    #[arg(long)]
    pub json: bool,
    /// Oversampling of the integration output before the anti-alias filter and decimation
    /// (1..=16; 1 gives raw point samples of the continuous solution, which alias the 11–21 kHz
    /// modes at a 20 kHz rate). See `gearsynth::antialias`.
    #[arg(long, default_value_t = crate::antialias::DEFAULT_OVERSAMPLING)]
    pub oversampling: usize,
    /// Time integrator, overriding `[simulation] integrator`: exponential (the default,
    /// `gearsynth::expint`) or dopri5 (the adaptive reference, at `rtol`).
    #[arg(long)]
    pub integrator: Option<String>,
    /// Also run the fixed-sensor model (the config's `[sensors]` table, defaults otherwise) and
    /// compute every feature as a dataset does (the healthy twin, measured with independent
    /// noise, is the SNR reference and the Eq. 25 / NA4 baseline): channels and features go to
    /// --out (/sensors, /features) and to the --json summary.
    #[arg(long)]
    pub sensors: bool,
    /// Seed of the sensor noise (with --sensors).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// PNG plot of the first fixed-sensor channel, its spectrum in carrier orders and a zoom on
    /// the mesh order (implies --sensors).
    #[arg(long)]
    pub sensor_plot: Option<PathBuf>,
    /// Replace existing output files (never the config itself).
    #[arg(long)]
    pub force: bool,
}

/// Time statistics of Chen & Shao (2013) Eqs. 22–24.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TimeStats {
    /// RMS with the mean removed (Eq. 22).
    pub rms: f64,
    /// Kurtosis, non-excess (Eq. 23; 3 for a Gaussian).
    pub kurtosis: f64,
    /// Crest factor max|x − x̄| / RMS (Eq. 24).
    pub crest_factor: f64,
}

/// RMS, kurtosis and crest factor of `x` (Eqs. 22–24, mean removed, non-excess kurtosis).
pub fn time_stats(x: &[f64]) -> TimeStats {
    let n = x.len().max(1) as f64;
    let mean = x.iter().sum::<f64>() / n;
    let (mut m2, mut m4, mut peak) = (0.0, 0.0, 0.0f64);
    for &v in x {
        let d = v - mean;
        m2 += d * d;
        m4 += d * d * d * d;
        peak = peak.max(d.abs());
    }
    m2 /= n;
    m4 /= n;
    let rms = m2.sqrt();
    TimeStats {
        rms,
        kurtosis: if m2 > 0.0 { m4 / (m2 * m2) } else { 0.0 },
        crest_factor: if rms > 0.0 { peak / rms } else { 0.0 },
    }
}

#[derive(Serialize)]
struct Summary<'a> {
    fault: &'a str,
    samples: usize,
    sampling_rate_hz: f64,
    duration_s: f64,
    mesh_frequency_hz: f64,
    planet1_radial_acceleration: TimeStats,
    planet1_radial_displacement: TimeStats,
    integrator: crate::signals::IntegrationStats,
    rhs_evals_per_simulated_s: f64,
    wall_time_s: f64,
    out: Option<String>,
    /// Sensor channels and features (with --sensors).
    #[serde(skip_serializing_if = "Option::is_none")]
    sensors: Option<super::sensor_out::SensorSummary>,
}

/// What `simulate` computes, given a loaded config: the request of the CLI and of the Python
/// package alike (both validate the same fields with the same messages).
#[derive(Debug, Clone)]
pub struct SimulateRequest {
    /// Fault spec (`healthy`, `sun:Q0,WC,Q2,ANGLE`, `planetK:…` or a named case).
    pub fault: String,
    /// Recorded duration (s), overriding `[simulation] duration_s`.
    pub duration: Option<f64>,
    /// Oversampling before the anti-alias filter (1..=16).
    pub oversampling: usize,
    /// Integrator name, overriding `[simulation] integrator`.
    pub integrator: Option<String>,
    /// Also run the fixed-sensor model and every feature.
    pub sensors: bool,
    /// Seed of the sensor noise.
    pub seed: u64,
}

impl Default for SimulateRequest {
    fn default() -> Self {
        Self {
            fault: "healthy".into(),
            duration: None,
            oversampling: crate::antialias::DEFAULT_OVERSAMPLING,
            integrator: None,
            sensors: false,
            seed: 0,
        }
    }
}

/// A validated [`SimulateRequest`], ready to run: every input error is raised by
/// [`SimulateRequest::prepare`], before any simulation.
pub struct PreparedSimulation {
    /// The request.
    pub request: SimulateRequest,
    /// Where the config came from (for messages and the file's `config` attribute).
    pub source: String,
    /// Gearbox, SI.
    pub gearbox: crate::config::Gearbox,
    /// Operating condition.
    pub operating: crate::config::Operating,
    /// Simulation settings (duration and integrator overrides applied).
    pub simulation: crate::config::Simulation,
    /// The fault (`None` when healthy).
    pub fault: Option<crate::config::Fault>,
    /// Sensor settings (with `sensors`).
    pub sensor_config: Option<crate::sensor::SensorConfig>,
    aa: crate::antialias::AntiAlias,
}

/// The result of [`PreparedSimulation::run`].
pub struct Simulated {
    /// The band-limited run.
    pub res: SimResult,
    /// Sensor channels and features (with `sensors`).
    pub sensed: Option<super::sensor_out::SensorRun>,
    /// Wall time of the simulation (s).
    pub wall_time_s: f64,
}

impl SimulateRequest {
    /// Validate the request against the config `cfg` (read from `source`).
    pub fn prepare(&self, cfg: &ConfigFile, source: &str) -> Result<PreparedSimulation> {
        let gb = cfg.gearbox().map_err(|e| e.in_file(source))?;
        let op = cfg.operating().map_err(|e| e.in_file(source))?;
        let mut sim = cfg.simulation().map_err(|e| e.in_file(source))?;
        if let Some(d) = self.duration {
            check_range("--duration", d, 1e-3, 3600.0, "s")?;
            sim.duration_s = d;
        }
        if let Some(name) = &self.integrator {
            sim.integrator = crate::config::IntegratorKind::parse(name, "--integrator")?;
        }
        let fault = cfg.fault(&self.fault).map_err(|e| e.in_file(source))?;
        let sensor_config = if self.sensors {
            Some(
                super::sensor_out::sensor_config(cfg.sensors.as_ref())
                    .map_err(|e| e.in_file(source))?,
            )
        } else {
            None
        };
        let aa = crate::antialias::AntiAlias::with_oversampling(self.oversampling);
        aa.validate().map_err(|_| {
            Error::input(
                "--oversampling",
                format!("must be an integer in [1, 16], got {}", self.oversampling),
            )
        })?;
        Ok(PreparedSimulation {
            request: self.clone(),
            source: source.to_string(),
            gearbox: gb,
            operating: op,
            simulation: sim,
            fault,
            sensor_config,
            aa,
        })
    }
}

impl PreparedSimulation {
    /// Simulate, and with sensors measure and compute the features. The sensors also measure
    /// the healthy twin (same gearbox and operating point), as a dataset does: the SNR refers
    /// to it, the features take it as their baseline, and with a fault the sensor plot draws
    /// it beside.
    pub fn run(&self) -> Result<Simulated> {
        let start = std::time::Instant::now();
        let (gb, op, sim, aa) = (&self.gearbox, &self.operating, &self.simulation, &self.aa);
        let tables = crate::stiffness::fault_tables(gb, self.fault.as_ref())?;
        let res = crate::antialias::simulate(gb, &tables, op, sim, aa)?;
        let wall_time_s = start.elapsed().as_secs_f64();
        let sensed = match &self.sensor_config {
            Some(c) => {
                // The healthy twin as a dataset makes it: from its periodic steady state where
                // that holds (constant speed and torque, healthy and faulted runs alike), else
                // a full simulation for a faulted run and the run itself for a healthy one.
                let healthy = crate::stiffness::fault_tables(gb, None)?;
                let periodic = match crate::periodic::simulate_periodic(
                    gb, &healthy, op, sim, aa, None, None,
                )? {
                    crate::periodic::Periodic::Accepted { sim, .. } => Some(*sim),
                    _ => None,
                };
                let twin = match (periodic, &self.fault) {
                    (Some(p), _) => Some(p),
                    (None, Some(_)) => Some(crate::antialias::simulate(gb, &healthy, op, sim, aa)?),
                    (None, None) => None,
                };
                Some(super::sensor_out::measure(
                    &res,
                    gb,
                    c,
                    self.request.seed,
                    twin.as_ref(),
                    self.fault.is_some(),
                    (op, sim),
                )?)
            }
            None => None,
        };
        Ok(Simulated {
            res,
            sensed,
            wall_time_s,
        })
    }

    /// Write the run (and its sensors and features) to a new HDF5 file at `path` (the layout
    /// of the module doc).
    pub fn write_h5(&self, path: &Path, out: &Simulated) -> Result<()> {
        write_h5(
            path,
            &out.res,
            &self.request.fault,
            &self.source,
            &self.operating,
        )?;
        if let Some(s) = &out.sensed {
            let f = hdf5::File::append(path)?;
            s.write_h5(&f)?;
            f.flush()?;
        }
        Ok(())
    }
}

/// Run `gearsynth simulate`.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let src = args.config.display().to_string();
    let cfg = ConfigFile::load(&args.config)?;
    let request = SimulateRequest {
        fault: args.fault.clone(),
        duration: args.duration,
        oversampling: args.oversampling,
        integrator: args.integrator.clone(),
        sensors: args.sensors || args.sensor_plot.is_some(),
        seed: args.seed,
    };
    let prepared = request.prepare(&cfg, &src)?;
    if args.out.is_none() && !args.json && args.plot.is_none() && args.sensor_plot.is_none() {
        return Err(Error::input(
            "--out",
            "is required (or ask for --json / --plot / --sensor-plot)",
        ));
    }
    let mut outputs = Vec::new();
    for (flag, p, ext) in [
        ("--out", args.out.as_ref(), "h5"),
        ("--plot", args.plot.as_ref(), "png"),
        ("--sensor-plot", args.sensor_plot.as_ref(), "png"),
    ] {
        if let Some(p) = p {
            if flag != "--out" && p.extension().and_then(|e| e.to_str()) != Some(ext) {
                return Err(Error::input(flag, format!("must name a .{ext} file")));
            }
            outputs.push(crate::outfile::Output { flag, path: p });
        }
    }
    // Like `generate`: never over the config, an existing file only with --force, a missing
    // folder created, an unwritable one refused before the simulation.
    crate::outfile::check_outputs(&outputs, &[&args.config], args.force)?;
    let out = prepared.run()?;
    let (res, sensed, gb) = (&out.res, &out.sensed, &prepared.gearbox);
    if let Some(path) = &args.out {
        write_atomic("--out", path, |tmp| prepared.write_h5(tmp, &out))?;
    }
    if let Some(p) = &args.plot {
        write_atomic("--plot", p, |tmp| plot(tmp, res, &args.fault))?;
    }
    if let (Some(p), Some(s)) = (&args.sensor_plot, sensed) {
        write_atomic("--sensor-plot", p, |tmp| s.plot(tmp, res, gb, &args.fault))?;
    }
    if args.json {
        let zeta = res.dof("planet1.zeta").unwrap_or(9);
        let s = Summary {
            fault: &args.fault,
            samples: res.len(),
            sampling_rate_hz: res.sampling_rate_hz,
            duration_s: res.len() as f64 / res.sampling_rate_hz,
            mesh_frequency_hz: res.kinematics.f_m,
            planet1_radial_acceleration: time_stats(&res.acceleration[zeta]),
            planet1_radial_displacement: time_stats(&res.displacement[zeta]),
            integrator: res.stats,
            rhs_evals_per_simulated_s: res.stats.rhs_evals as f64
                / (res.t0 + res.len() as f64 / res.sampling_rate_hz),
            wall_time_s: out.wall_time_s,
            out: args.out.as_ref().map(|p| p.display().to_string()),
            sensors: sensed.as_ref().map(|s| s.summary()),
        };
        println!("{}", serde_json::to_string_pretty(&s).expect("summary"));
    }
    Ok(())
}

fn write_h5(
    path: &Path,
    r: &SimResult,
    fault: &str,
    config: &str,
    op: &crate::config::Operating,
) -> Result<()> {
    let f = hdf5::File::create(path)?;
    attr_str(
        &f,
        "generator",
        &format!("gearsynth {}", env!("CARGO_PKG_VERSION")),
    )?;
    attr_str(&f, "config", config)?;
    attr_str(&f, "fault", fault)?;
    attr_num(&f, "speed_rpm", op.speed_rpm)?;
    attr_num(&f, "torque_nm", op.torque_nm)?;
    attr_num(&f, "mesh_frequency_hz", r.kinematics.f_m)?;
    attr_str(
        &f,
        "frame",
        "rotating carrier frame (Lin & Parker 1999); u = r·theta on the base radius",
    )?;
    let g = f.create_group("signals")?;
    let n = r.len();
    let write2 = |name: &str,
                  rows: &[Vec<f64>],
                  units: &str,
                  names_attr: &str,
                  names: &[String]|
     -> Result<()> {
        let mut flat = Vec::with_capacity(rows.len() * n);
        for row in rows {
            flat.extend(row.iter().map(|&v| v as f32));
        }
        let arr = ndarray::Array2::from_shape_vec((rows.len(), n), flat)
            .map_err(|e| Error::Hdf5(e.to_string()))?;
        let d = g
            .new_dataset_builder()
            .with_data(&arr)
            .chunk((1, n.clamp(1, 65536)))
            .deflate(4)
            .create(name)?;
        attr_str(&d, "units", units)?;
        attr_num(&d, "sampling_rate_hz", r.sampling_rate_hz)?;
        attr_num(&d, "t0_s", r.t0)?;
        attr_strs(&d, names_attr, names)?;
        Ok(())
    };
    write2(
        "displacement",
        &r.displacement,
        "m",
        "dof_names",
        &r.dof_names,
    )?;
    write2("velocity", &r.velocity, "m/s", "dof_names", &r.dof_names)?;
    write2(
        "acceleration",
        &r.acceleration,
        "m/s^2",
        "dof_names",
        &r.dof_names,
    )?;
    write2(
        "mesh_force",
        &r.mesh_force,
        "N",
        "mesh_names",
        &r.mesh_names,
    )?;
    write2(
        "mesh_stiffness",
        &r.mesh_stiffness,
        "N/m",
        "mesh_names",
        &r.mesh_names,
    )?;
    for (name, v) in [
        ("sun_angle", &r.sun_angle),
        ("carrier_angle", &r.carrier_angle),
    ] {
        let d = g
            .new_dataset_builder()
            .with_data(v.as_slice())
            .create(name)?;
        attr_str(&d, "units", "rad")?;
        attr_num(&d, "sampling_rate_hz", r.sampling_rate_hz)?;
    }
    // Flush explicitly: dropping the file would swallow a failed write (a full disk left a
    // truncated file and exit 0).
    f.flush()?;
    Ok(())
}

fn plot(path: &Path, r: &SimResult, fault: &str) -> Result<()> {
    use plotters::prelude::*;
    let perr = |e: &dyn std::fmt::Display| Error::Io(std::io::Error::other(e.to_string()));
    let zeta = r.dof("planet1.zeta").unwrap_or(9);
    let xs = r.dof("sun.x").unwrap_or(6);
    let ys = r.dof("sun.y").unwrap_or(7);
    let x = &r.displacement[zeta];
    // Sun angle relative to the carrier ("equivalent coordinate system" of the paper), degrees,
    // measured from the instant sun tooth 0 meets planet 1 (whole turns removed at the start).
    let turn0 = ((r.sun_angle[0] - r.carrier_angle[0]) / std::f64::consts::TAU).floor();
    let rel: Vec<f64> = r
        .sun_angle
        .iter()
        .zip(&r.carrier_angle)
        .map(|(s, c)| (s - c - turn0 * std::f64::consts::TAU).to_degrees())
        .collect();
    let um = |v: f64| v * 1e6;
    // Spectrum (Hann window) of the radial displacement.
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<f64> = x
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos();
            (v - mean) * w
        })
        .collect();
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(n);
    let mut spec = fft.make_output_vec();
    fft.process(&mut buf, &mut spec).map_err(|e| perr(&e))?;
    let df = r.sampling_rate_hz / n as f64;
    let fmax = (6.0 * r.kinematics.f_m).min(r.sampling_rate_hz / 2.0);
    let amp: Vec<(f64, f64)> = spec
        .iter()
        .enumerate()
        .map(|(k, c)| (k as f64 * df, um(4.0 * c.norm() / n as f64)))
        .take_while(|(f, _)| *f <= fmax)
        .collect();
    let root = BitMapBackend::new(path, (1400, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(&e))?;
    let (top, bottom) = root.split_vertically(450);
    let (bl, br) = bottom.split_horizontally(900);
    // The time trace shows one revolution of the sun relative to the carrier (Z_s mesh cycles,
    // the period of a sun-tooth fault, as in the paper's Figs. 8–9); a whole record of hundreds
    // of mesh cycles would draw a solid band. The spectrum and the orbit use the whole record.
    let shown = rel
        .iter()
        .position(|&a| a - rel[0] > 360.0)
        .unwrap_or(rel.len())
        .max(2)
        .min(rel.len());
    let (rel, x_shown) = (&rel[..shown], &x[..shown]);
    let (ymin, ymax) = x_shown
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(um(v)), b.max(um(v)))
        });
    let pad = 0.05 * (ymax - ymin).max(1e-9);
    let mut c = ChartBuilder::on(&top)
        .caption(
            format!(
                "planet 1 radial displacement — {fault} (first {:.0}° of θ_s − θ_c)",
                rel[rel.len() - 1] - rel[0]
            ),
            ("sans-serif", 22),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(
            rel[0]..*rel.last().unwrap_or(&1.0),
            (ymin - pad)..(ymax + pad),
        )
        .map_err(|e| perr(&e))?;
    c.configure_mesh()
        .x_desc("sun angle relative to carrier θ_s − θ_c (deg; 0 = sun tooth 0 at planet 1)")
        .y_desc("ζ₁ (µm)")
        .draw()
        .map_err(|e| perr(&e))?;
    c.draw_series(LineSeries::new(
        rel.iter().zip(x_shown).map(|(&a, &v)| (a, um(v))),
        &BLUE,
    ))
    .map_err(|e| perr(&e))?;
    let amax = amp.iter().skip(1).map(|p| p.1).fold(1e-12, f64::max);
    let mut c = ChartBuilder::on(&bl)
        .caption("spectrum of ζ₁ (Hann)", ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..fmax, 0.0..amax * 1.05)
        .map_err(|e| perr(&e))?;
    c.configure_mesh()
        .x_desc("frequency (Hz)")
        .y_desc("amplitude (µm)")
        .draw()
        .map_err(|e| perr(&e))?;
    c.draw_series(LineSeries::new(amp.iter().skip(1).cloned(), &RED))
        .map_err(|e| perr(&e))?;
    let ox: Vec<f64> = r.displacement[xs].iter().map(|&v| um(v)).collect();
    let oy: Vec<f64> = r.displacement[ys].iter().map(|&v| um(v)).collect();
    let lim = ox.iter().chain(&oy).fold(1e-6, |a: f64, &v| a.max(v.abs())) * 1.1;
    let mut c = ChartBuilder::on(&br)
        .caption("sun-centre orbit", ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(-lim..lim, -lim..lim)
        .map_err(|e| perr(&e))?;
    c.configure_mesh()
        .x_desc("x_s (µm)")
        .y_desc("y_s (µm)")
        .draw()
        .map_err(|e| perr(&e))?;
    c.draw_series(LineSeries::new(ox.into_iter().zip(oy), &BLACK))
        .map_err(|e| perr(&e))?;
    root.present().map_err(|e| perr(&e))?;
    Ok(())
}
