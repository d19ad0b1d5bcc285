//! The physics sample source: per run, stiffness → simulate → sensor → features.
//!
//! This is what `gearsynth generate` runs for every [`RunCase`] of a recipe. It is pure
//! computation (no I/O): the dataset writer consumes the [`RunOutput`]s.
//!
//! Per run:
//! 1. mesh-stiffness tables of the unit's gearbox for its fault ([`stiffness::fault_tables`],
//!    cached per gearbox × crack), and the healthy ones for the severity label;
//! 2. one simulation covering every window, band-limited before decimation to the output
//!    rate ([`antialias::simulate`]: 4× oversampled integration output, linear-phase FIR); at
//!    constant speed and torque from one period of lcm(Z_s, Z_p) mesh cycles of its steady
//!    state instead ([`periodic`], the same period for every label);
//! 3. the sensor model with the run's noise seed ([`sensor::measure`]);
//! 4. the healthy reference of the relative-severity and NA4/NB4 features (docs/features.md,
//!    Chen & Shao 2013 Eq. 25): the healthy run of the same unit and operating condition,
//!    measured with an independent noise seed ([`baseline_noise_seed`]) — like a baseline
//!    recording of the same machine when it was healthy. At constant speed and torque the
//!    healthy twin is periodic in the mesh cycle and comes, for every run whatever its label,
//!    from one period of its steady state ([`periodic`]: settling plus one mesh period instead
//!    of the whole record; its periodicity residual is stored as
//!    `meta/baseline_periodic_residual`, −1 where the twin was not periodic).
//!    Otherwise (ramps, fluctuations, a periodicity check that fails) a faulted run's twin is a
//!    second full simulation and a healthy run is measured again. A recipe's `[baseline]`
//!    table runs the twin at a slightly different speed and load, or (`profile = "steady"`)
//!    at a steady condition, the run's mean speed and torque without ramp or fluctuations, as
//!    rigs record a reference; such a twin is periodic whatever the run's profile
//!    ([`crate::dataset::recipe::BaselineSection`]), and is one record of one window that
//!    every window of the run is compared with ([`twin_record`]). A healthy run's twin is then a
//!    simulation of its own too. (With the run's own noise seed a healthy run would be its
//!    own baseline, R = 0 to rounding, and any R ≠ 0 would reveal the fault label: an
//!    oracle, not a feature.)
//! 5. the windows and their features, with one [`FeatureEngine`] per thread.
//!
//! Severity label: 1 − K_min,cracked / K_min,healthy of the faulted mesh (0 when healthy), the
//! loss of minimum mesh stiffness, in [0, 1].

use std::cell::RefCell;

use crate::antialias::{self, AntiAlias};
use crate::config::{CrackSite, Fault, Operating, Simulation, SpeedProfileKind};
use crate::dataset::recipe::{BaselineProfile, Recipe, RunCase};
use crate::dataset::source::{RunOutput, SampleSource, Window};
use crate::error::{Error, Result};
use crate::features::{Baseline, FeatureConfig, FeatureEngine, FeatureGroup, FeatureInput};
use crate::periodic::{self, Periodic};
use crate::sensor::{self, Measurement, SensorConfig};
use crate::signals::SimResult;
use crate::stiffness::{self, FaultTables};

thread_local! {
    static ENGINE: RefCell<Option<FeatureEngine>> = const { RefCell::new(None) };
}

/// The physics pipeline as a [`SampleSource`].
#[derive(Debug, Clone)]
pub struct PhysicsSource {
    sensors: SensorConfig,
    features: FeatureConfig,
}

impl PhysicsSource {
    /// Build the source for a recipe: validates the sensor table once.
    pub fn new(recipe: &Recipe) -> Result<Self> {
        let sensors = SensorConfig::from_value(&recipe.file.sensors)
            .map_err(|e| e.in_file(recipe.source_name.clone()))?;
        let features = FeatureConfig::default();
        features.validate()?;
        Ok(Self { sensors, features })
    }

    /// Simulate the run's gearbox with `tables` at `op` over `simulation` (the run's condition
    /// and record, or its twin's).
    fn simulate(
        &self,
        case: &RunCase,
        tables: &FaultTables,
        op: &Operating,
        simulation: &Simulation,
    ) -> Result<SimResult> {
        let outputs = sensor::required_outputs(&self.sensors, case.gearbox.planets);
        let sim = antialias::simulate_outputs(
            &case.gearbox,
            tables,
            op,
            simulation,
            &AntiAlias::default(),
            Some(&outputs),
        )
        .map_err(|e| in_run(e, &format!("run {}", case.run_id)))?;
        Ok(sim)
    }

    /// A simulation of the run's gearbox with `tables` at `op` over `simulation` from one
    /// period of `cycles` mesh cycles (`None`: the run's own period) of its steady state, and
    /// its periodicity residual, or `None` where that does not hold
    /// ([`periodic::simulate_periodic`]).
    fn periodic(
        &self,
        case: &RunCase,
        tables: &FaultTables,
        op: &Operating,
        simulation: &Simulation,
        cycles: Option<u64>,
        what: &str,
    ) -> Result<Option<(SimResult, f64)>> {
        let outputs = sensor::required_outputs(&self.sensors, case.gearbox.planets);
        let r = periodic::simulate_periodic(
            &case.gearbox,
            tables,
            op,
            simulation,
            &AntiAlias::default(),
            Some(&outputs),
            cycles,
        )
        .map_err(|e| in_run(e, &format!("run {}{what}", case.run_id)))?;
        Ok(match r {
            Periodic::Accepted { sim, residual } => Some((*sim, residual)),
            Periodic::NotApplicable | Periodic::Rejected { .. } => None,
        })
    }

    /// Measure a run; `twin_clean_rms` is the healthy twin's clean channel RMS that the
    /// SNR refers to (None for the twin itself: its own).
    fn measure(
        &self,
        case: &RunCase,
        sim: &SimResult,
        seed: u64,
        twin_clean_rms: Option<&[f64]>,
    ) -> Result<(Measurement, sensor::SensorReport)> {
        sensor::measure_referenced(sim, &case.gearbox, &self.sensors, seed, twin_clean_rms)
    }

    /// Features of the first `windows` windows of `sim` at `op` over `simulation`.
    #[allow(clippy::too_many_arguments)]
    fn window_features(
        &self,
        case: &RunCase,
        op: &Operating,
        simulation: &Simulation,
        windows: usize,
        sim: &SimResult,
        meas: &Measurement,
        baselines: Option<&[Baseline]>,
        as_baseline: bool,
    ) -> Result<Vec<WindowFeatures>> {
        let len = case.window_length;
        // Angle-domain features read the rigid-body angles, as a tachometer gives them
        // ([`crate::simulate::nominal_angles`]), never the vibrating shaft angle.
        let (carrier_angle, sun_angle) = crate::simulate::nominal_angles(
            &case.gearbox,
            op,
            simulation,
            sim.t0,
            sim.sampling_rate_hz,
            sim.len(),
        )?;
        let mut out = Vec::with_capacity(windows);
        ENGINE.with(|cell| -> Result<()> {
            let mut slot = cell.borrow_mut();
            if slot
                .as_ref()
                .map(|e| e.config() != &self.features)
                .unwrap_or(true)
            {
                *slot = Some(FeatureEngine::new(self.features.clone())?);
            }
            let engine = slot.as_mut().expect("engine just built");
            let mut chans: Vec<Vec<f32>> = vec![Vec::with_capacity(len); meas.channels.len()];
            for w in 0..windows {
                let start = w * case.window_hop;
                let end = start + len;
                if end > meas.channels[0].len() || end > sim.len() {
                    return Err(Error::Numerical(format!(
                        "run {}: window {w} ends at sample {end} beyond the simulated {}",
                        case.run_id,
                        sim.len()
                    )));
                }
                for (dst, src) in chans.iter_mut().zip(&meas.channels) {
                    dst.clear();
                    dst.extend_from_slice(&src[start..end]);
                }
                let input = FeatureInput {
                    sampling_rate_hz: meas.sampling_rate_hz,
                    channel_names: &meas.channel_names,
                    units: &meas.units,
                    channels: &chans,
                    carrier_angle: &carrier_angle[start..end],
                    sun_angle: &sun_angle[start..end],
                    planets: case.gearbox.planets,
                    sensor_angles: &meas.sensor_angles,
                    sun_teeth: case.gearbox.sun.teeth,
                    ring_teeth: case.gearbox.ring.teeth,
                    planet_teeth: case.gearbox.planet.teeth,
                };
                // The twin's features serve only as the baseline.
                let (groups, baseline) = if as_baseline {
                    (Vec::new(), Some(engine.compute_baseline(&input)?))
                } else {
                    // One baseline per window, or one reference for all (steady profile).
                    let b = baselines.map(|b| if b.len() == 1 { &b[0] } else { &b[w] });
                    (engine.compute(&input, b)?, None)
                };
                out.push(WindowFeatures {
                    groups,
                    start,
                    baseline,
                });
            }
            Ok(())
        })?;
        Ok(out)
    }
}

/// The features of one window of a run, its first sample, and (for the healthy twin) the
/// [`Baseline`] that the run's own window is compared with.
struct WindowFeatures {
    groups: Vec<FeatureGroup>,
    start: usize,
    baseline: Option<Baseline>,
}

/// A numerical failure prefixed with the run it happened in (other errors unchanged).
fn in_run(e: Error, run: &str) -> Error {
    match e {
        Error::Numerical(m) => Error::Numerical(format!("{run}: {m}")),
        other => other,
    }
}

/// The physics pipeline (stiffness → simulate → sensor → features) as a [`SampleSource`].
pub fn physics_source(recipe: &Recipe) -> Result<Box<dyn SampleSource>> {
    Ok(Box::new(PhysicsSource::new(recipe)?))
}

/// The healthy twin's simulation settings and the number of its windows that the baselines
/// come from: with `[baseline] profile = "steady"` a record of one window (settling, then
/// `window_length` samples), else the run's own record and windows.
pub fn twin_record(case: &RunCase) -> (Simulation, usize) {
    match case.baseline_profile {
        BaselineProfile::Steady => (
            Simulation {
                duration_s: case.window_length as f64 / case.simulation.sampling_rate_hz,
                ..case.simulation
            },
            1,
        ),
        BaselineProfile::Run => (case.simulation, case.windows_per_run),
    }
}

/// Noise seed of a run's healthy baseline measurement: a fixed bijection of the run's seed
/// (xor with the 64-bit golden-ratio constant), so it is reproducible and never equal to it.
pub fn baseline_noise_seed(noise_seed: u64) -> u64 {
    noise_seed ^ 0x9E37_79B9_7F4A_7C15
}

/// Loss of minimum mesh stiffness of the faulted mesh, 1 − K_min,cracked/K_min,healthy ∈ [0, 1].
pub fn severity(healthy: &FaultTables, faulted: &FaultTables, fault: Option<&Fault>) -> f64 {
    let Some(f) = fault else { return 0.0 };
    let n = match f.site {
        CrackSite::Sun { .. } => 0,
        CrackSite::Planet { planet, .. } => planet,
    };
    let k0 = healthy.sun_planet[n].min();
    let k1 = faulted.sun_planet[n].min();
    (1.0 - k1 / k0).clamp(0.0, 1.0)
}

impl SampleSource for PhysicsSource {
    /// Simulated seconds, settling included, of the full simulations the run needs: the run
    /// and, when faulted (or its twin's condition differs), its healthy twin; a run at
    /// constant speed and torque comes from one period of its steady state (both of them,
    /// [`periodic`]) and counts 0.4 of that (quickstart recipe, gearsynth 0.11.0: 0.38 s of
    /// CPU per run at constant speed, 0.90 s at varying speed, with their twins).
    fn relative_cost(&self, case: &RunCase) -> f64 {
        let cost = |op: &Operating, sim: &Simulation| {
            let periodic =
                op.speed_profile == SpeedProfileKind::Constant && op.torque_fluctuation_nm == 0.0;
            (sim.settle_s + sim.duration_s) * if periodic { 0.4 } else { 1.0 }
        };
        let twin = if case.fault.is_some() || case.baseline_operating != case.operating {
            cost(&case.baseline_operating, &twin_record(case).0)
        } else {
            0.0
        };
        cost(&case.operating, &case.simulation) + twin
    }

    fn run(&self, case: &RunCase) -> Result<RunOutput> {
        let healthy = stiffness::fault_tables(&case.gearbox, None)?;
        let tables = stiffness::fault_tables(&case.gearbox, case.fault.as_ref())?;
        let severity = severity(&healthy, &tables, case.fault.as_ref());
        // At constant speed and torque the run comes from one period of its steady state, of
        // lcm(Z_s, Z_p) mesh cycles whatever its label ([`periodic`]), else in full.
        // Its periodicity residual is not stored: on a gearbox with N = 4 the translations that
        // symmetry keeps at rest make it ≈ 8e-10 for every healthy run and ≈ 3e-12 for every
        // cracked one (benchmark-v2 easy tier), a label oracle with no physical meaning.
        let sim = match self.periodic(
            case,
            &tables,
            &case.operating,
            &case.simulation,
            Some(periodic::record_cycles(&case.gearbox)),
            "",
        )? {
            Some((s, _)) => s,
            None => self.simulate(case, &tables, &case.operating, &case.simulation)?,
        };
        // The healthy twin (same unit and condition): the Eq. 25 / NA4 baseline, measured with
        // independent noise, and the reference power of the SNR, so that the noise level of a
        // sample does not depend on its label.
        // Where the healthy run is periodic in the mesh cycle (constant speed and torque) the
        // twin comes from its periodic steady state ([`periodic`]), for every run whatever its
        // label, so that the baseline is made the same way for healthy and faulted runs.
        let base_seed = baseline_noise_seed(case.noise_seed);
        // A steady reference is one record of one window, compared with each of the run's
        // windows: at a steady condition the windows of a longer record would only repeat it
        // with other noise, and a rig takes its reference once. Otherwise the twin covers the
        // run's record and window w is compared with the twin's window w.
        let (twin_simulation, twin_windows) = twin_record(case);
        let hsim_owned;
        let mut baseline_residual = -1.0;
        let hsim = match self.periodic(
            case,
            &healthy,
            &case.baseline_operating,
            &twin_simulation,
            None,
            " (healthy twin)",
        )? {
            Some((twin, residual)) => {
                baseline_residual = residual;
                hsim_owned = twin;
                &hsim_owned
            }
            // A healthy run is its own twin's simulation only when the twin shares its exact
            // condition (no `[baseline]` spread).
            None if case.fault.is_some() || case.baseline_operating != case.operating => {
                hsim_owned =
                    self.simulate(case, &healthy, &case.baseline_operating, &twin_simulation)?;
                &hsim_owned
            }
            None => &sim,
        };
        let (hmeas, hreport) = self.measure(case, hsim, base_seed, None)?;
        let (meas, _) = self.measure(case, &sim, case.noise_seed, Some(&hreport.clean_rms))?;
        let baselines: Vec<Baseline> = self
            .window_features(
                case,
                &case.baseline_operating,
                &twin_simulation,
                twin_windows,
                hsim,
                &hmeas,
                None,
                true,
            )?
            .into_iter()
            .filter_map(|w| w.baseline)
            .collect();
        let feats = self.window_features(
            case,
            &case.operating,
            &case.simulation,
            case.windows_per_run,
            &sim,
            &meas,
            Some(&baselines),
            false,
        )?;
        let len = case.window_length;
        let windows = feats
            .into_iter()
            .map(|WindowFeatures { groups, start, .. }| {
                let mut vibration = Vec::with_capacity(meas.channels.len() * len);
                for ch in &meas.channels {
                    vibration.extend_from_slice(&ch[start..start + len]);
                }
                Window {
                    vibration,
                    tach: meas.tach.as_ref().map(|t| t[start..start + len].to_vec()),
                    features: groups,
                    meta: vec![],
                }
            })
            .collect();
        let k = sim.kinematics;
        let mut meta = vec![
            ("f_s_hz".to_string(), k.f_s),
            ("f_c_hz".to_string(), k.f_c),
            ("f_m_hz".to_string(), k.f_m),
            ("f_e_hz".to_string(), k.f_e),
            ("f_ds_hz".to_string(), k.f_ds),
            ("f_dp_hz".to_string(), k.f_dp),
            ("integrator_steps".to_string(), sim.stats.steps as f64),
            (
                "integrator_rhs_evals".to_string(),
                sim.stats.rhs_evals as f64,
            ),
            ("baseline_periodic_residual".to_string(), baseline_residual),
        ];
        let steady = case.baseline_profile == BaselineProfile::Steady;
        if steady || case.baseline_operating != case.operating {
            let (rs, rt) = case.baseline_ratios;
            meta.push(("baseline_speed_ratio".to_string(), rs));
            meta.push(("baseline_torque_ratio".to_string(), rt));
        }
        if steady {
            let b = &case.baseline_operating;
            meta.push(("baseline_speed_rpm".to_string(), b.speed_rpm));
            meta.push(("baseline_torque_nm".to_string(), b.torque_nm));
        }
        for (name, snr) in meas.channel_names.iter().zip(&meas.snr_db) {
            meta.push((format!("snr_db_{name}"), *snr));
        }
        Ok(RunOutput {
            channel_names: meas.channel_names.clone(),
            channel_units: meas.units.clone(),
            tach_unit: meas.tach.as_ref().map(|_| "V".to_string()),
            sampling_rate_hz: meas.sampling_rate_hz,
            severity,
            meta,
            windows,
        })
    }
}
