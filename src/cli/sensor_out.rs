//! `gearsynth simulate --sensors`: run the fixed-sensor model and the features on a simulated
//! run, and write, plot and summarise them (I/O side of the CLI; the stages themselves are
//! `sensor::measure` and `features::compute`).

use std::collections::BTreeMap;
use std::path::Path;

use plotters::prelude::*;
use serde::Serialize;

use crate::config::{Gearbox, Operating, Simulation};
use crate::dataset::h5::{attr_num, attr_nums, attr_str, attr_strs};
use crate::error::{Error, Result};
use crate::features::{self, FeatureEngine, FeatureGroup};
use crate::sensor::{self, Measurement, SensorConfig};
use crate::signals::SimResult;

/// Sensor channels and their features for one run.
pub struct SensorRun {
    /// What the sensors recorded.
    pub measurement: Measurement,
    /// Feature groups of the whole record (one row).
    pub features: Vec<FeatureGroup>,
    /// The healthy twin's measurement (same gearbox and operating point, independent noise),
    /// when the run is faulted: the reference of the SNR and the comparison of the plot.
    pub twin: Option<Measurement>,
}

/// The angles the features read: `res`'s grid with the rigid-body carrier and sun angles of
/// the speed profile ([`crate::simulate::nominal_angles`]) and no series.
fn tach_angles(
    res: &SimResult,
    gb: &Gearbox,
    op: &Operating,
    sim: &Simulation,
) -> Result<SimResult> {
    let (carrier_angle, sun_angle) =
        crate::simulate::nominal_angles(gb, op, sim, res.t0, res.sampling_rate_hz, res.len())?;
    Ok(SimResult {
        sampling_rate_hz: res.sampling_rate_hz,
        t0: res.t0,
        dof_names: Vec::new(),
        displacement: Vec::new(),
        velocity: Vec::new(),
        acceleration: Vec::new(),
        mesh_names: Vec::new(),
        mesh_force: Vec::new(),
        mesh_stiffness: Vec::new(),
        carrier_angle,
        sun_angle,
        planet_angles: res.planet_angles.clone(),
        kinematics: res.kinematics,
        stats: res.stats,
    })
}

/// Measure `res` with `cfg` (noise seed `seed`) and compute every feature of the record, the
/// way a dataset does for a run: the healthy reference (`twin`, the healthy twin of the run,
/// periodic or full as [`crate::pipeline`] makes it; `res` itself when `None`) is measured
/// with an independent noise seed ([`crate::pipeline::baseline_noise_seed`]); its clean power
/// is the SNR's reference and its features are the baseline of the Eq. 25 relative severities
/// and of NA4/NB4 (without it the relative severities would be NaN and NA4 self-normalised,
/// unlike a dataset's). With `keep_twin` the twin's measurement is kept for the sensor plot.
pub fn measure(
    res: &SimResult,
    gb: &Gearbox,
    cfg: &SensorConfig,
    seed: u64,
    twin: Option<&SimResult>,
    keep_twin: bool,
    (op, sim): (&Operating, &Simulation),
) -> Result<SensorRun> {
    let base_sim = twin.unwrap_or(res);
    let (base_m, base_r) = sensor::measure_with_report(
        base_sim,
        gb,
        cfg,
        crate::pipeline::baseline_noise_seed(seed),
    )?;
    let (measurement, _) = sensor::measure_referenced(res, gb, cfg, seed, Some(&base_r.clean_rms))?;
    // Features read the rigid-body angles, as a dataset's do (a tachometer's angle, not the
    // vibrating shaft angle of the simulation).
    let tach = tach_angles(res, gb, op, sim)?;
    let baseline = features::baseline(&base_m, &tach, gb)?;
    let features = features::compute(&measurement, &tach, gb, Some(&baseline))?;
    Ok(SensorRun {
        measurement,
        features,
        twin: keep_twin.then_some(base_m),
    })
}

/// JSON summary: per channel RMS, kurtosis, crest factor and realised SNR, and every feature as
/// `group → name → value`.
#[derive(Debug, Serialize)]
pub struct SensorSummary {
    /// Per channel.
    pub channels: BTreeMap<String, ChannelSummary>,
    /// Feature values by group and name (NaN written as null).
    pub features: BTreeMap<String, BTreeMap<String, Option<f32>>>,
}

/// Per-channel statistics.
#[derive(Debug, Serialize)]
pub struct ChannelSummary {
    /// Unit.
    pub unit: String,
    /// RMS (mean removed), Chen & Shao (2013) Eq. 22.
    pub rms: f64,
    /// Kurtosis (non-excess), Eq. 23.
    pub kurtosis: f64,
    /// Crest factor max|x − x̄|/RMS, Eq. 24.
    pub crest_factor: f64,
    /// Realised SNR (dB).
    pub snr_db: f64,
}

impl SensorRun {
    /// The JSON summary.
    pub fn summary(&self) -> SensorSummary {
        let m = &self.measurement;
        let channels = m
            .channel_names
            .iter()
            .enumerate()
            .map(|(c, name)| {
                let x: Vec<f64> = m.channels[c].iter().map(|&v| v as f64).collect();
                let t = super::simulate::time_stats(&x);
                (
                    name.clone(),
                    ChannelSummary {
                        unit: m.units[c].clone(),
                        rms: t.rms,
                        kurtosis: t.kurtosis,
                        crest_factor: t.crest_factor,
                        snr_db: m.snr_db[c],
                    },
                )
            })
            .collect();
        let features = self
            .features
            .iter()
            .map(|g| {
                (
                    g.name.clone(),
                    g.names
                        .iter()
                        .zip(&g.values)
                        .map(|(n, &v)| (n.clone(), v.is_finite().then_some(v)))
                        .collect(),
                )
            })
            .collect();
        SensorSummary { channels, features }
    }

    /// Append `/sensors/vibration` [n_channels, n] (attrs channels, units, snr_db,
    /// sampling_rate_hz), `/sensors/tach` and `/features/<group>` [1, n_features] (attrs names,
    /// units, formula, reference) to an open simulate output file.
    pub fn write_h5(&self, f: &hdf5::File) -> Result<()> {
        let m = &self.measurement;
        let g = f.create_group("sensors")?;
        let n = m.channels.first().map_or(0, |c| c.len());
        let flat: Vec<f32> = m.channels.iter().flatten().copied().collect();
        let ds = g
            .new_dataset::<f32>()
            .shape((m.channels.len(), n))
            .create("vibration")?;
        ds.write_raw(&flat)?;
        attr_strs(&ds, "channels", &m.channel_names)?;
        attr_strs(&ds, "units", &m.units)?;
        attr_nums(&ds, "snr_db", &m.snr_db)?;
        attr_num(&ds, "sampling_rate_hz", m.sampling_rate_hz)?;
        if let Some(t) = &m.tach {
            let ds = g.new_dataset::<f32>().shape(t.len()).create("tach")?;
            ds.write_raw(t)?;
            attr_str(&ds, "units", "V")?;
        }
        let fg = f.create_group("features")?;
        for grp in &self.features {
            let ds = fg
                .new_dataset::<f32>()
                .shape((1, grp.values.len()))
                .create(grp.name.as_str())?;
            ds.write_raw(&grp.values)?;
            attr_strs(&ds, "names", &grp.names)?;
            attr_strs(&ds, "units", &grp.units)?;
            attr_strs(&ds, "formula", &grp.formulas)?;
            attr_strs(&ds, "reference", &grp.references)?;
        }
        Ok(())
    }

    /// PNG: the first fixed-sensor channel over carrier revolutions (the planet-pass modulation:
    /// N bursts per carrier revolution), its spectrum in carrier orders, and a zoom on the
    /// mesh order Z_r where equal spacing leaves orders Z_r ± k with (k ≡ −Z_r mod N)
    /// (docs/sensor-path.md: 68 and 72 for the paper's set, not 70).
    pub fn plot(&self, path: &Path, res: &SimResult, gb: &Gearbox, fault: &str) -> Result<()> {
        let perr = |e: &dyn std::fmt::Display| Error::Io(std::io::Error::other(e.to_string()));
        let m = &self.measurement;
        let x = &m.channels[0];
        let name = &m.channel_names[0];
        let unit = &m.units[0];
        let n = x.len();
        let fs = m.sampling_rate_hz;
        let c0 = res.carrier_angle[0];
        let revs: Vec<f64> = res.carrier_angle[..n]
            .iter()
            .map(|a| (a - c0) / std::f64::consts::TAU)
            .collect();
        let mut engine = FeatureEngine::new(Default::default())?;
        let twin = self.twin.as_ref().map(|t| &t.channels[0]);
        let f_c = res.kinematics.f_c;
        let f_m = res.kinematics.f_m;
        let f_ds = res.kinematics.f_ds;
        let zr = gb.ring.teeth as f64;
        // Spectrum in carrier orders, up to 3.5 Z_r.
        let order_max = (3.5 * zr).min(0.5 * fs / f_c);
        let orders = |x: &[f32], e: &mut FeatureEngine| -> Vec<(f64, f64)> {
            let spec = e.amplitude_spectrum(x, fs);
            (1..spec.amp.len())
                .map(|k| (spec.frequency(k) / f_c, spec.amp[k]))
                .take_while(|(o, _)| *o <= order_max)
                .collect()
        };
        // Envelope spectrum of the structural band [3 f_m, 0.4 f_s] (the `envhf` features), up
        // to 4 f_ds.
        let envelope = |x: &[f32], e: &mut FeatureEngine| -> Vec<(f64, f64)> {
            let spec = e.structural_envelope_spectrum(x, fs, f_m);
            (1..spec.amp.len())
                .map(|k| (spec.frequency(k), spec.amp[k]))
                .take_while(|(f, _)| *f <= 4.5 * f_ds)
                .collect()
        };
        let pts = orders(x, &mut engine);
        let pts_h = twin.map(|t| orders(t, &mut engine));
        let env = envelope(x, &mut engine);
        let env_h = twin.map(|t| envelope(t, &mut engine));
        // Time axis: a readable window of about 3 sun-fault periods (or the whole record).
        let show = ((3.2 / f_ds * fs) as usize).clamp(16, n);
        let revs = &revs[..show];
        let root = BitMapBackend::new(path, (1400, 1000)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| perr(&e))?;
        let (top, bottom) = root.split_vertically(450);
        let (bl, br) = bottom.split_horizontally(800);
        let (lo, hi) = x[..show]
            .iter()
            .chain(twin.map_or(&[][..], |t| &t[..show]))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v as f64), b.max(v as f64))
            });
        let pad = 0.05 * (hi - lo).max(1e-12);
        let legend = if twin.is_some() {
            " (blue; minus the healthy twin: red)"
        } else {
            ""
        };
        let mut c = ChartBuilder::on(&top)
            .caption(
                format!(
                    "fixed sensor {name} — {fault}{legend}, {} planets, f_ds = {f_ds:.2} Hz",
                    gb.planets
                ),
                ("sans-serif", 22),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(
                revs[0]..*revs.last().unwrap_or(&1.0),
                (lo - pad)..(hi + pad),
            )
            .map_err(|e| perr(&e))?;
        c.configure_mesh()
            .x_desc("carrier revolutions")
            .y_desc(format!("{name} ({unit})"))
            .draw()
            .map_err(|e| perr(&e))?;
        c.draw_series(LineSeries::new(
            revs.iter().zip(x).map(|(&r, &v)| (r, v as f64)),
            &BLUE,
        ))
        .map_err(|e| perr(&e))?;
        if let Some(t) = twin {
            c.draw_series(LineSeries::new(
                revs.iter()
                    .zip(x.iter().zip(t))
                    .map(|(&r, (&a, &b))| (r, a as f64 - b as f64)),
                &RED,
            ))
            .map_err(|e| perr(&e))?;
        }
        for (area, data, healthy, title, xdesc) in [
            (
                &bl,
                &pts,
                &pts_h,
                "amplitude spectrum (Hann) in carrier orders; healthy twin grey".to_string(),
                "order of the carrier rotation f / f_c",
            ),
            (
                &br,
                &env,
                &env_h,
                format!("envelope spectrum of [3 f_m, 0.4 f_s]; f_ds = {f_ds:.2} Hz"),
                "frequency (Hz)",
            ),
        ] {
            let (o0, o1) = (
                data.first().map_or(0.0, |p| p.0),
                data.last().map_or(1.0, |p| p.0),
            );
            // dB re the largest line of either record, floor −100 dB
            let amax = data
                .iter()
                .chain(healthy.iter().flatten())
                .map(|p| p.1)
                .fold(1e-30, f64::max);
            let db = |v: f64| (20.0 * (v.max(1e-300) / amax).log10()).max(-100.0);
            let mut c = ChartBuilder::on(area)
                .caption(title, ("sans-serif", 20))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(70)
                .build_cartesian_2d(o0..o1, -100.0..3.0)
                .map_err(|e| perr(&e))?;
            c.configure_mesh()
                .x_desc(xdesc)
                .y_desc(format!("dB re {amax:.3e} {unit}"))
                .draw()
                .map_err(|e| perr(&e))?;
            // the run in red, the healthy twin drawn over it in grey: red shows where the
            // crack adds
            c.draw_series(LineSeries::new(data.iter().map(|&(f, v)| (f, db(v))), &RED))
                .map_err(|e| perr(&e))?;
            if let Some(h) = healthy {
                c.draw_series(LineSeries::new(
                    h.iter().map(|&(f, v)| (f, db(v))),
                    &RGBColor(120, 120, 120),
                ))
                .map_err(|e| perr(&e))?;
            }
        }
        root.present().map_err(|e| perr(&e))?;
        Ok(())
    }
}

/// The sensor configuration of a config file's optional `[sensors]` table (defaults when
/// absent); errors name `sensors.<field>`.
pub fn sensor_config(value: Option<&toml::Value>) -> Result<SensorConfig> {
    match value {
        Some(v) => SensorConfig::from_value(v),
        None => Ok(SensorConfig::default()),
    }
}
