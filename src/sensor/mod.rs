//! What a fixed sensor measures: accelerometers on the ring housing, a tachometer, and (off by
//! default, not measurable on a rig) the paper's rotating-frame planet-1 radial signal as a
//! virtual channel.
//!
//! # Signal model (docs/housing-sensor.md)
//!
//! An accelerometer at fixed-frame angle θ_k on the ring housing, with unit axis e (radial
//! e_r = (cos θ_k, sin θ_k) or tangential e_t = (−sin θ_k, cos θ_k)), reads
//!
//! x_k(t) = G_k [ g_ring e·a_ring(t)                                   (ring body)
//!          + Σ_n (cos nθ_k A_c,n(t) + sin nθ_k A_s,n(t))               (ring flexural modes)
//!          + e·B(t)                                                     (bearing reactions)
//!          + legacy windowed terms (0.2.0; all gains 0 by default) ],
//!
//! - **Ring body**: the ring centre's acceleration in the fixed frame. The model's x, y are
//!   rotating-frame coordinates q = (x, y), so with R(θ_c) the rotation by the carrier angle and
//!   J = [[0, −1], [1, 0]], P = R q ⇒ P̈ = R (q̈ + 2Ω J q̇ + Ω̇ J q − Ω² q), Ω = θ̇_c, Ω̇ = θ̈_c,
//!   and e·P̈ = cos(θ_k − θ_c) A_x + sin(θ_k − θ_c) A_y (radial) with A = q̈ + 2ΩJq̇ + Ω̇Jq − Ω²q
//!   (`frame_rotation_terms`, default on; Ω and Ω̇ from central differences of θ_c). On a
//!   tangential axis the ring's rotational vibration ü is added.
//! - **Ring flexural modes** A_c,n, A_s,n of order n ≥ 2, driven by the ring–planet mesh forces
//!   of every planet at their moving contact angles ψ_n + θ_c(t) ([`structure`], equations in
//!   [`path`]): the time-varying path from a mesh to the sensor comes from the ring's mode
//!   shapes, so the planet-pass modulation is derived, not imposed.
//! - **Bearing reactions** B: the sun and carrier bearing forces k_b q (fixed frame) on the
//!   housing through its mount mode(s) ([`structure`]).
//! - **Sun–planet meshes** reach the housing only through the bodies of the lumped model (the
//!   planet into its ring mesh, pins and carrier into the carrier bearings, the sun into its
//!   bearings), so they are in the three sources above and not added a second time.
//! - **Legacy terms** (gearsynth 0.2.0, off by default): carrier body (`carrier_gain`) and,
//!   windowed by the planet-pass window w(Δ_n), Δ_n = θ_k − (ψ_n + θ_c) wrapped to (−π, π]
//!   (McFadden & Smith 1985), the planet accelerations (`planet_acceleration_gain`) and the
//!   dynamic mesh forces F̃ = F − mean(F) over an effective mass (`ring_mesh_force_gain`,
//!   `sun_mesh_force_gain`, `effective_mass_kg`, default the ring mass). Window w: Hann of full
//!   support L (default 2π/N), w = ½(1 + cos(2πΔ/L)) for |Δ| < L/2, or w = exp(κ(cos Δ − 1)).
//!
//! Then, per channel, in this order:
//! 1. housing path y = g_d x + Σ_i g_i BP_i(x), BP_i a resonance at f_i with damping ζ_i and peak
//!    gain g_i ([`filter::Biquad::resonance`], bilinear transform prewarped at f_i);
//! 2. band limits: Butterworth high-pass (default 10 Hz, order 2) then low-pass (default 0.4 f_s,
//!    order 4), bilinear prewarped at the corner, both below Nyquist — this is the *clean*
//!    channel c;
//! 3. additive noise ν (white Gaussian plus an optional pink fraction): σ² = var(c_ref)/10^(SNR/10)
//!    (`noise.mode = "snr"`; c_ref the healthy twin's clean channel when one is given to
//!    [`measure_referenced`] and `noise.reference = "healthy_twin"`, else c itself) or σ² = D² f_s/2 (`"density"`, D in channel units per √Hz,
//!    one-sided, flat to Nyquist); the noise is added at the ADC input, after the band limits,
//!    so its white part is flat to Nyquist (electronic noise of the acquisition chain);
//! 4. drift (none, random walk or low-frequency sinusoid);
//! 5. ADC: clip to ±FS and quantise to step 2FS/2^bits (mid-tread, codes in
//!    [−2^(b−1), 2^(b−1) − 1]); clipped samples are counted in [`SensorReport::clipped`].
//!
//! `Measurement::snr_db[ch]` is the *realised* ratio 10 log10(var(c)/var(out − c)): everything
//! the chain added (noise, drift, quantisation, clipping) counts as noise.
//!
//! # Units
//!
//! m/s² inside and in the accelerometer channels; the virtual channel is m/s², m/s or m
//! (`virtual_quantity`); the tach channel is in volts. `Measurement::units` lists each channel.
//!
//! # Reproducibility
//!
//! All randomness comes from `ChaCha8Rng::seed_from_u64(seed)` (rand_chacha); channel `ch`
//! uses stream `ch + 1` and the tach stream 0, so the same seed gives bit-identical output and
//! adding a channel leaves the noise of the others unchanged.

pub mod config;
pub mod filter;
pub mod noise;
pub mod path;
pub mod structure;
pub mod tach;

use std::f64::consts::{PI, TAU};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

pub use config::{
    Accelerometer, AdcConfig, Axis, BandConfig, DriftConfig, DriftKind, HousingConfig, ModeConfig,
    NoiseConfig, NoiseMode, NoiseReference, Resonance, SensorConfig, StructureConfig, TachConfig,
    VirtualQuantity, WindowConfig, WindowKind,
};
use filter::{Biquad, Cascade};
use structure::{StructuralResponse, StructureInputs};

use crate::config::Gearbox;
use crate::error::{Error, Result};
use crate::signals::{OutputSet, SimResult};
use crate::trig;

/// What the sensors recorded for one simulated run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measurement {
    /// Sampling rate (Hz), that of the simulation output.
    pub sampling_rate_hz: f64,
    /// Channel names: accelerometers (`acc1`, … or as configured), then
    /// `planet1_radial_virtual` when enabled.
    pub channel_names: Vec<String>,
    /// Unit of each channel (`m/s^2`, or `m/s`/`m` for a virtual velocity/displacement).
    pub units: Vec<String>,
    /// Samples `[channel][sample]`.
    pub channels: Vec<Vec<f32>>,
    /// Fixed-frame mount angle θ_k of each channel (rad), `None` for the virtual channel (it
    /// rides on planet 1): what the windowed (McFadden) averages of the features need.
    pub sensor_angles: Vec<Option<f64>>,
    /// Tachometer channel (V): `high_level_v` × (carrier train + ½ sun train), or None.
    pub tach: Option<Vec<f32>>,
    /// Realised SNR per channel (dB), 10 log10(var(clean)/var(output − clean)); +∞ for a
    /// channel without impairments, NaN when the clean channel and the impairments are both 0.
    pub snr_db: Vec<f64>,
}

/// Diagnostics of one [`measure_with_report`] call.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorReport {
    /// Clipped samples per channel (ADC saturation).
    pub clipped: Vec<usize>,
    /// ADC full scale ±FS per channel (channel units); NaN when the ADC is disabled or the
    /// channel has no impairments.
    pub full_scale: Vec<f64>,
    /// Quantisation step 2FS/2^bits per channel; NaN as for `full_scale`.
    pub quantisation_step: Vec<f64>,
    /// RMS (mean removed) of the clean channel.
    pub clean_rms: Vec<f64>,
    /// Standard deviation of the added noise σ (before drift and ADC).
    pub noise_sigma: Vec<f64>,
    /// Rising edges of the carrier tach train inside the record.
    pub carrier_pulses: usize,
    /// Rising edges of the sun tach train inside the record.
    pub sun_pulses: usize,
}

/// Planet-pass window w(Δ) for `delta` (rad, any value; wrapped to (−π, π]).
///
/// Hann: ½(1 + cos(2πΔ/L)) for |Δ| < L/2, else 0 (L = `width` rad). Exponential:
/// exp(κ(cos Δ − 1)).
#[inline]
pub fn window_weight(kind: WindowKind, width: f64, kappa: f64, delta: f64) -> f64 {
    match kind {
        WindowKind::Hann => {
            let d = wrap_pi(delta);
            if d.abs() < 0.5 * width {
                0.5 * (1.0 + (TAU * d / width).cos())
            } else {
                0.0
            }
        }
        WindowKind::Exponential => (kappa * (delta.cos() - 1.0)).exp(),
    }
}

/// Chebyshev polynomial T_m(x) = cos(m arccos x) by the three-term recursion.
#[inline]
fn chebyshev(m: u32, x: f64) -> f64 {
    let (mut t0, mut t1) = (1.0, x);
    if m == 0 {
        return 1.0;
    }
    for _ in 1..m {
        let t2 = 2.0 * x * t1 - t0;
        t0 = t1;
        t1 = t2;
    }
    t1
}

/// Round to nearest (ties to even) for |x| < 2^51, without a libm call: adding and
/// subtracting 1.5·2^52 leaves the integer part under the default rounding mode.
#[inline]
fn round_fast(x: f64) -> f64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 · 2^52
    (x + MAGIC) - MAGIC
}

/// Wrap an angle to (−π, π].
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    let r = a - TAU * (a / TAU).round();
    if r <= -PI {
        r + TAU
    } else {
        r
    }
}

/// Measure a simulated run: see the module documentation for the signal model.
///
/// `cfg` is validated (Error::Input naming `sensors.<field>`), and so are the values that depend
/// on the simulation (corners and resonances below f_s/2) and the shape of `sim` (required DOFs
/// and meshes present, all series of equal length).
pub fn measure(
    sim: &SimResult,
    gb: &Gearbox,
    cfg: &SensorConfig,
    seed: u64,
) -> Result<Measurement> {
    measure_with_report(sim, gb, cfg, seed).map(|(m, _)| m)
}

/// Indices of the series the sensor model reads.
struct Dofs {
    ring: [usize; 3],
    carrier: [usize; 3],
    sun: [usize; 2],
    planets: Vec<[usize; 2]>,
    ring_mesh: Vec<usize>,
    sun_mesh: Vec<usize>,
    virtual_zeta: usize,
}

fn find_dofs(sim: &SimResult, n_planets: usize) -> Result<Dofs> {
    let dof = |name: &str| {
        sim.dof(name).ok_or_else(|| {
            Error::input(
                "sim.dof_names",
                format!("the simulation result has no DOF `{name}`"),
            )
        })
    };
    let mesh = |name: &str| {
        sim.mesh_names
            .iter()
            .position(|m| m == name)
            .ok_or_else(|| {
                Error::input(
                    "sim.mesh_names",
                    format!("the simulation result has no mesh `{name}`"),
                )
            })
    };
    let mut planets = Vec::with_capacity(n_planets);
    let mut ring_mesh = Vec::with_capacity(n_planets);
    let mut sun_mesh = Vec::with_capacity(n_planets);
    for p in 1..=n_planets {
        planets.push([
            dof(&format!("planet{p}.zeta"))?,
            dof(&format!("planet{p}.eta"))?,
        ]);
        ring_mesh.push(mesh(&format!("ring-planet{p}"))?);
        sun_mesh.push(mesh(&format!("sun-planet{p}"))?);
    }
    Ok(Dofs {
        ring: [dof("ring.x")?, dof("ring.y")?, dof("ring.u")?],
        carrier: [dof("carrier.x")?, dof("carrier.y")?, dof("carrier.u")?],
        sun: [dof("sun.x")?, dof("sun.y")?],
        virtual_zeta: planets[0][0],
        planets,
        ring_mesh,
        sun_mesh,
    })
}

/// The series [`measure_referenced`] reads for this configuration (a four-planet gearbox with
/// the default sensors: 6 displacements, 2 velocities, 3 accelerations and 4 mesh forces).
pub fn required_outputs(cfg: &SensorConfig, n_planets: usize) -> OutputSet {
    let mut o = OutputSet::default();
    let body = |o: &mut OutputSet, m: &str| {
        let (x, y, u) = (format!("{m}.x"), format!("{m}.y"), format!("{m}.u"));
        OutputSet::add(&mut o.acceleration, &[&x, &y, &u]);
        if cfg.frame_rotation_terms {
            OutputSet::add(&mut o.displacement, &[&x, &y]);
            OutputSet::add(&mut o.velocity, &[&x, &y]);
        }
    };
    if cfg.ring_gain > 0.0 {
        body(&mut o, "ring");
    }
    if cfg.carrier_gain > 0.0 {
        body(&mut o, "carrier");
    }
    let st = &cfg.structure;
    if st.ring_mesh_gain > 0.0 || st.bearing_gain > 0.0 {
        for p in 1..=n_planets {
            OutputSet::add(&mut o.mesh_force, &[&format!("ring-planet{p}")]);
        }
        OutputSet::add(
            &mut o.displacement,
            &["sun.x", "sun.y", "carrier.x", "carrier.y"],
        );
    }
    for p in 1..=n_planets {
        let (z, e) = (format!("planet{p}.zeta"), format!("planet{p}.eta"));
        if cfg.planet_acceleration_gain > 0.0 {
            OutputSet::add(&mut o.acceleration, &[&z, &e]);
            if cfg.frame_rotation_terms {
                OutputSet::add(&mut o.displacement, &[&z, &e]);
                OutputSet::add(&mut o.velocity, &[&z, &e]);
            }
        }
        if cfg.ring_mesh_force_gain > 0.0 || cfg.sun_mesh_force_gain > 0.0 {
            OutputSet::add(
                &mut o.mesh_force,
                &[&format!("ring-planet{p}"), &format!("sun-planet{p}")],
            );
        }
    }
    if cfg.planet1_radial_virtual {
        let list = match cfg.virtual_quantity {
            VirtualQuantity::Acceleration => &mut o.acceleration,
            VirtualQuantity::Velocity => &mut o.velocity,
            VirtualQuantity::Displacement => &mut o.displacement,
        };
        OutputSet::add(list, &["planet1.zeta"]);
    }
    o
}

/// Every series the configuration reads must be present (a simulation may leave the others
/// empty, [`OutputSet`]).
fn check_required(sim: &SimResult, cfg: &SensorConfig, n_planets: usize) -> Result<()> {
    let need = required_outputs(cfg, n_planets);
    let n = sim.len();
    for (field, set, names, want) in [
        (
            "sim.displacement",
            &sim.displacement,
            &sim.dof_names,
            &need.displacement,
        ),
        (
            "sim.velocity",
            &sim.velocity,
            &sim.dof_names,
            &need.velocity,
        ),
        (
            "sim.acceleration",
            &sim.acceleration,
            &sim.dof_names,
            &need.acceleration,
        ),
        (
            "sim.mesh_force",
            &sim.mesh_force,
            &sim.mesh_names,
            &need.mesh_force,
        ),
    ] {
        for w in want {
            let ok = names
                .iter()
                .position(|m| m == w)
                .is_some_and(|i| set[i].len() == n);
            if !ok {
                return Err(Error::input(
                    field,
                    format!(
                        "series `{w}` is needed by the sensor configuration but was not produced"
                    ),
                ));
            }
        }
    }
    Ok(())
}

fn check_shapes(sim: &SimResult, n_planets: usize) -> Result<usize> {
    let n = sim.len();
    if n < 4 {
        return Err(Error::input(
            "sim.carrier_angle",
            format!("needs at least 4 samples, got {n}"),
        ));
    }
    if !(sim.sampling_rate_hz.is_finite() && sim.sampling_rate_hz > 0.0) {
        return Err(Error::input(
            "sim.sampling_rate_hz",
            format!("must be > 0, got {}", sim.sampling_rate_hz),
        ));
    }
    if sim.planet_angles.len() != n_planets {
        return Err(Error::input(
            "sim.planet_angles",
            format!(
                "has {} angles but the gearbox has {n_planets} planets",
                sim.planet_angles.len()
            ),
        ));
    }
    let bad = |field: &str, len: usize| {
        Error::input(
            field,
            format!("series of length {len}, expected {n} (carrier_angle)"),
        )
    };
    if sim.sun_angle.len() != n {
        return Err(bad("sim.sun_angle", sim.sun_angle.len()));
    }
    for (field, set) in [
        ("sim.displacement", &sim.displacement),
        ("sim.velocity", &sim.velocity),
        ("sim.acceleration", &sim.acceleration),
    ] {
        if set.len() != sim.dof_names.len() {
            return Err(Error::input(
                field,
                format!(
                    "has {} DOF series for {} DOF names",
                    set.len(),
                    sim.dof_names.len()
                ),
            ));
        }
        // A series may be empty: not produced ([`OutputSet`]); [`check_required`] checks the
        // ones the configuration reads.
        if let Some(s) = set.iter().find(|s| !s.is_empty() && s.len() != n) {
            return Err(bad(field, s.len()));
        }
    }
    if sim.mesh_force.len() != sim.mesh_names.len() {
        return Err(Error::input(
            "sim.mesh_force",
            format!(
                "has {} series for {} mesh names",
                sim.mesh_force.len(),
                sim.mesh_names.len()
            ),
        ));
    }
    if let Some(s) = sim
        .mesh_force
        .iter()
        .find(|s| !s.is_empty() && s.len() != n)
    {
        return Err(bad("sim.mesh_force", s.len()));
    }
    Ok(n)
}

/// Carrier speed Ω and angular acceleration Ω̇ by central differences of θ_c (one-sided at the
/// ends).
fn carrier_rates(theta: &[f64], fs: f64) -> (Vec<f64>, Vec<f64>) {
    let n = theta.len();
    let mut w = vec![0.0; n];
    let mut wd = vec![0.0; n];
    for i in 1..n - 1 {
        w[i] = (theta[i + 1] - theta[i - 1]) * 0.5 * fs;
        wd[i] = (theta[i + 1] - 2.0 * theta[i] + theta[i - 1]) * fs * fs;
    }
    w[0] = (theta[1] - theta[0]) * fs;
    w[n - 1] = (theta[n - 1] - theta[n - 2]) * fs;
    wd[0] = wd[1];
    wd[n - 1] = wd[n - 2];
    (w, wd)
}

/// Fixed-frame acceleration of a member's (x, y) vibration, expressed in the carrier frame:
/// A = q̈ + 2Ω J q̇ + Ω̇ J q − Ω² q (J q = (−y, x)); plain q̈ when `frame` is false.
fn body_accel(
    sim: &SimResult,
    ix: usize,
    iy: usize,
    rates: Option<&(Vec<f64>, Vec<f64>)>,
) -> (Vec<f64>, Vec<f64>) {
    let (ax, ay) = (&sim.acceleration[ix], &sim.acceleration[iy]);
    match rates {
        None => (ax.clone(), ay.clone()),
        Some((w, wd)) => {
            let (x, y) = (&sim.displacement[ix], &sim.displacement[iy]);
            let (vx, vy) = (&sim.velocity[ix], &sim.velocity[iy]);
            let n = ax.len();
            let mut outx = Vec::with_capacity(n);
            let mut outy = Vec::with_capacity(n);
            for i in 0..n {
                let (o, od) = (w[i], wd[i]);
                outx.push(ax[i] - 2.0 * o * vy[i] - od * y[i] - o * o * x[i]);
                outy.push(ay[i] + 2.0 * o * vx[i] + od * x[i] - o * o * y[i]);
            }
            (outx, outy)
        }
    }
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn variance(x: &[f64]) -> f64 {
    let m = mean(x);
    x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64
}

/// Impairment settings resolved for one channel.
struct Chain<'a> {
    cfg: &'a SensorConfig,
    fs: f64,
    highpass: Option<Cascade>,
    lowpass: Option<Cascade>,
}

/// Per-channel outcome of the impairment chain.
struct ChannelOut {
    samples: Vec<f32>,
    snr_db: f64,
    clipped: usize,
    full_scale: f64,
    step: f64,
    clean_rms: f64,
    sigma: f64,
}

impl Chain<'_> {
    /// Band limits in place (the housing path has already run).
    fn band(&self, x: &mut [f64]) {
        if let Some(hp) = &self.highpass {
            hp.clone().apply(x);
        }
        if let Some(lp) = &self.lowpass {
            lp.clone().apply(x);
        }
    }

    /// Noise, drift, ADC on the clean channel `clean`; `scratch`, `extra` are work buffers of
    /// the same length.
    fn impair(
        &self,
        clean: &[f64],
        reference_var: Option<f64>,
        rng: &mut ChaCha8Rng,
        out: &mut [f64],
        extra: &mut [f64],
    ) -> ChannelOut {
        let n = clean.len();
        let cfg = self.cfg;
        let var_c = variance(clean);
        let var_ref = match cfg.noise.reference {
            NoiseReference::HealthyTwin => reference_var.unwrap_or(var_c),
            NoiseReference::SelfPower => var_c,
        };
        let sigma = match cfg.noise.mode {
            NoiseMode::None => 0.0,
            NoiseMode::Snr => (var_ref / 10f64.powf(cfg.noise.snr_db / 10.0)).sqrt(),
            NoiseMode::Density => cfg.noise.density_m_s2_per_rthz * (0.5 * self.fs).sqrt(),
        };
        out.copy_from_slice(clean);
        if sigma > 0.0 {
            let p = cfg.noise.pink_fraction;
            if p < 1.0 {
                noise::white(rng, extra);
                let g = sigma * (1.0 - p).sqrt();
                for (o, e) in out.iter_mut().zip(extra.iter()) {
                    *o += g * e;
                }
            }
            if p > 0.0 {
                noise::pink(rng, extra);
                let g = sigma * p.sqrt();
                for (o, e) in out.iter_mut().zip(extra.iter()) {
                    *o += g * e;
                }
            }
        }
        match cfg.drift.kind {
            DriftKind::None => {}
            DriftKind::RandomWalk => {
                noise::random_walk(rng, cfg.drift.amplitude_m_s2, self.fs, extra);
                out.iter_mut().zip(extra.iter()).for_each(|(o, e)| *o += e);
            }
            DriftKind::Sinusoid => {
                noise::sinusoid(
                    rng,
                    cfg.drift.amplitude_m_s2,
                    cfg.drift.frequency_hz,
                    self.fs,
                    extra,
                );
                out.iter_mut().zip(extra.iter()).for_each(|(o, e)| *o += e);
            }
        }
        let (mut clipped, mut full_scale, mut step) = (0usize, f64::NAN, f64::NAN);
        if cfg.adc.enabled {
            let fs_adc = match cfg.adc.full_scale_m_s2 {
                Some(v) => v,
                None => {
                    let peak_c = clean.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    let peak = if peak_c > 0.0 {
                        peak_c
                    } else {
                        out.iter().fold(0.0f64, |m, v| m.max(v.abs()))
                    };
                    if peak > 0.0 {
                        cfg.adc.auto_headroom * peak
                    } else {
                        1.0
                    }
                }
            };
            let levels = 2f64.powi(cfg.adc.bits as i32);
            let q = 2.0 * fs_adc / levels;
            let (lo, hi) = (-levels / 2.0, levels / 2.0 - 1.0);
            for v in out.iter_mut() {
                let x = *v / q;
                // x ≥ hi + ½ rounds above the top code: clipped (likewise at the bottom).
                let c = if x >= hi + 0.5 {
                    clipped += 1;
                    hi
                } else if x < lo - 0.5 {
                    clipped += 1;
                    lo
                } else {
                    round_fast(x)
                };
                *v = c * q;
            }
            full_scale = fs_adc;
            step = q;
        }
        let samples: Vec<f32> = out.iter().map(|&v| v as f32).collect();
        // Realised impairment: what the chain added, as stored (after the f32 cast).
        for i in 0..n {
            extra[i] = samples[i] as f64 - clean[i];
        }
        let var_e = variance(extra);
        let snr_db = 10.0 * (var_c / var_e).log10();
        ChannelOut {
            samples,
            snr_db,
            clipped,
            full_scale,
            step,
            clean_rms: var_c.sqrt(),
            sigma,
        }
    }
}

/// [`measure`], plus diagnostics (clipping counts, ADC ranges, noise levels, tach pulses).
/// The SNR refers to the run's own clean channels (no healthy twin given).
pub fn measure_with_report(
    sim: &SimResult,
    gb: &Gearbox,
    cfg: &SensorConfig,
    seed: u64,
) -> Result<(Measurement, SensorReport)> {
    measure_referenced(sim, gb, cfg, seed, None)
}

/// [`measure_with_report`] with the noise of `noise.mode = "snr"` set from a healthy twin's
/// clean channel RMS (`twin_clean_rms`, one per channel as in [`SensorReport::clean_rms`] of
/// the twin's measurement) when `noise.reference = "healthy_twin"`: the noise level of a
/// sample is then that of its unit and operating condition, whatever its label.
pub fn measure_referenced(
    sim: &SimResult,
    gb: &Gearbox,
    cfg: &SensorConfig,
    seed: u64,
    twin_clean_rms: Option<&[f64]>,
) -> Result<(Measurement, SensorReport)> {
    cfg.validate()?;
    if let Some(r) = twin_clean_rms {
        let want = cfg.channel_names().len();
        if r.len() != want {
            return Err(Error::input(
                "twin_clean_rms",
                format!("needs one value per channel ({want}), got {}", r.len()),
            ));
        }
    }
    let ref_var = |k: usize| twin_clean_rms.map(|r| r[k] * r[k]);
    let np = gb.planets;
    let n = check_shapes(sim, np)?;
    let fs = sim.sampling_rate_hz;
    let nyq = 0.5 * fs;
    // Sampling-rate dependent checks.
    for (i, r) in cfg.housing.resonances.iter().enumerate() {
        if r.frequency_hz >= nyq {
            return Err(Error::input(
                format!("sensors.housing.resonances[{i}].frequency_hz"),
                format!(
                    "must be below Nyquist {nyq} Hz of the {fs} Hz simulation, got {}",
                    r.frequency_hz
                ),
            ));
        }
    }
    if cfg.band.highpass_hz >= nyq {
        return Err(Error::input(
            "sensors.band.highpass_hz",
            format!(
                "must be below Nyquist {nyq} Hz, got {}",
                cfg.band.highpass_hz
            ),
        ));
    }
    let lp_hz = cfg.band.lowpass_hz.unwrap_or(0.4 * fs);
    if lp_hz >= nyq {
        return Err(Error::input(
            "sensors.band.lowpass_hz",
            format!("must be below Nyquist {nyq} Hz of the {fs} Hz simulation, got {lp_hz}"),
        ));
    }
    if lp_hz > 0.0 && cfg.band.highpass_hz > 0.0 && lp_hz <= cfg.band.highpass_hz {
        return Err(Error::input(
            "sensors.band.lowpass_hz",
            format!(
                "0.4 f_s = {lp_hz} Hz must be above band.highpass_hz = {} Hz",
                cfg.band.highpass_hz
            ),
        ));
    }
    let dofs = find_dofs(sim, np)?;
    check_required(sim, cfg, np)?;

    let rates = cfg
        .frame_rotation_terms
        .then(|| carrier_rates(&sim.carrier_angle, fs));
    let chain = Chain {
        cfg,
        fs,
        highpass: (cfg.band.highpass_hz > 0.0).then(|| {
            Cascade::butterworth_highpass(cfg.band.highpass_order, cfg.band.highpass_hz, fs)
        }),
        lowpass: (lp_hz > 0.0)
            .then(|| Cascade::butterworth_lowpass(cfg.band.lowpass_order, lp_hz, fs)),
    };

    // --- sources shared by all accelerometers ---------------------------------------------
    let st = &cfg.structure;
    let structural = if st.ring_mesh_gain > 0.0 || st.bearing_gain > 0.0 {
        let inputs = StructureInputs {
            ring_mesh_force: dofs
                .ring_mesh
                .iter()
                .map(|&j| sim.mesh_force[j].as_slice())
                .collect(),
            sun_xy: [
                &sim.displacement[dofs.sun[0]],
                &sim.displacement[dofs.sun[1]],
            ],
            carrier_xy: [
                &sim.displacement[dofs.carrier[0]],
                &sim.displacement[dofs.carrier[1]],
            ],
        };
        Some(StructuralResponse::compute(sim, gb, st, &inputs)?)
    } else {
        None
    };
    let ring = (cfg.ring_gain > 0.0).then(|| {
        let (ax, ay) = body_accel(sim, dofs.ring[0], dofs.ring[1], rates.as_ref());
        (ax, ay, &sim.acceleration[dofs.ring[2]])
    });
    let carrier = (cfg.carrier_gain > 0.0).then(|| {
        let (ax, ay) = body_accel(sim, dofs.carrier[0], dofs.carrier[1], rates.as_ref());
        (ax, ay, &sim.acceleration[dofs.carrier[2]])
    });
    let planet_acc: Vec<(Vec<f64>, Vec<f64>)> = if cfg.planet_acceleration_gain > 0.0 {
        dofs.planets
            .iter()
            .map(|&[iz, ie]| body_accel(sim, iz, ie, rates.as_ref()))
            .collect()
    } else {
        Vec::new()
    };
    let m_eff = cfg.effective_mass_kg.unwrap_or(gb.ring.mass);
    let force_on = cfg.ring_mesh_force_gain > 0.0 || cfg.sun_mesh_force_gain > 0.0;
    let planet_force: Vec<Vec<f64>> = if force_on {
        (0..np)
            .map(|p| {
                let fr = &sim.mesh_force[dofs.ring_mesh[p]];
                let fsn = &sim.mesh_force[dofs.sun_mesh[p]];
                let (mr, ms) = (mean(fr), mean(fsn));
                let (gr, gs) = (
                    cfg.ring_mesh_force_gain / m_eff,
                    cfg.sun_mesh_force_gain / m_eff,
                );
                fr.iter()
                    .zip(fsn)
                    .map(|(a, b)| gr * (a - mr) + gs * (b - ms))
                    .collect()
            })
            .collect()
    } else {
        Vec::new()
    };
    let width = cfg
        .window
        .width_deg
        .map(f64::to_radians)
        .unwrap_or(TAU / np as f64);
    let (wkind, kappa) = (cfg.window.kind, cfg.window.kappa);
    // Hann of width 2π/m with integer m (the default m = N): evaluated without trigonometry.
    let hann_order = {
        let m = TAU / width;
        ((m - m.round()).abs() < 1e-12 && m.round() >= 1.0).then_some(m.round() as u32)
    };
    let cos_half_width = (0.5 * width).cos();

    let names = cfg.channel_names();
    let n_ch = names.len();
    let mut channels = Vec::with_capacity(n_ch);
    let mut units = Vec::with_capacity(n_ch);
    let mut report = SensorReport {
        clipped: Vec::with_capacity(n_ch),
        full_scale: Vec::with_capacity(n_ch),
        quantisation_step: Vec::with_capacity(n_ch),
        clean_rms: Vec::with_capacity(n_ch),
        noise_sigma: Vec::with_capacity(n_ch),
        carrier_pulses: 0,
        sun_pulses: 0,
    };
    let mut snr = Vec::with_capacity(n_ch);
    let mut push = |out: ChannelOut, unit: &str, channels: &mut Vec<Vec<f32>>| {
        channels.push(out.samples);
        units.push(unit.to_string());
        snr.push(out.snr_db);
        report.clipped.push(out.clipped);
        report.full_scale.push(out.full_scale);
        report.quantisation_step.push(out.step);
        report.clean_rms.push(out.clean_rms);
        report.noise_sigma.push(out.sigma);
    };

    let mut x = vec![0.0; n];
    let mut acc = vec![0.0; n];
    let mut buf = vec![0.0; n];
    let mut out = vec![0.0; n];
    let mut extra = vec![0.0; n];
    let resonances: Vec<Biquad> = cfg
        .housing
        .resonances
        .iter()
        .map(|r| Biquad::resonance(r.frequency_hz, r.damping_ratio, r.gain, fs))
        .collect();

    // cos θ_c, sin θ_c once; per sensor and planet, angle-addition gives cos/sin of θ_k − θ_c
    // and of Δ_n = θ_k − ψ_n − θ_c without further trigonometry in the sample loop.
    let (sin_c, cos_c): (Vec<f64>, Vec<f64>) =
        sim.carrier_angle.iter().map(|&c| trig::sin_cos(c)).unzip();
    let planets_on = !planet_acc.is_empty() || !planet_force.is_empty();
    let mut cp = vec![0.0; np];
    let mut sp = vec![0.0; np];

    for (k, a) in cfg.accelerometers.iter().enumerate() {
        let th = a.angle_deg.to_radians();
        let (cth, sth) = (th.cos(), th.sin());
        for p in 0..np {
            let d = th - sim.planet_angles[p];
            cp[p] = d.cos();
            sp[p] = d.sin();
        }
        let tangential = a.axis == Axis::Tangential;
        for i in 0..n {
            let (cc, sc) = (cos_c[i], sin_c[i]);
            // cos/sin(θ_k − θ_c)
            let cd = cth * cc + sth * sc;
            let sd = sth * cc - cth * sc;
            let project = |ax: f64, ay: f64| {
                if tangential {
                    -sd * ax + cd * ay
                } else {
                    cd * ax + sd * ay
                }
            };
            let mut v = 0.0;
            if let Some((ax, ay, au)) = &ring {
                let mut r = project(ax[i], ay[i]);
                if tangential {
                    r += au[i];
                }
                v += cfg.ring_gain * r;
            }
            if let Some((ax, ay, au)) = &carrier {
                let mut r = project(ax[i], ay[i]);
                if tangential {
                    r += au[i];
                }
                v += cfg.carrier_gain * r;
            }
            if planets_on {
                for p in 0..np {
                    // cos/sin Δ_n
                    let cdn = cp[p] * cc + sp[p] * sc;
                    let sdn = sp[p] * cc - cp[p] * sc;
                    let w = match (wkind, hann_order) {
                        (WindowKind::Exponential, _) => (kappa * (cdn - 1.0)).exp(),
                        // |Δ| < L/2 ⇔ cos Δ > cos(L/2); cos(2πΔ/L) = T_m(cos Δ) for L = 2π/m.
                        (WindowKind::Hann, Some(m)) => {
                            if cdn > cos_half_width {
                                0.5 * (1.0 + chebyshev(m, cdn))
                            } else {
                                0.0
                            }
                        }
                        (WindowKind::Hann, None) => window_weight(
                            wkind,
                            width,
                            kappa,
                            th - sim.planet_angles[p] - sim.carrier_angle[i],
                        ),
                    };
                    if w == 0.0 {
                        continue;
                    }
                    let mut s = 0.0;
                    if let Some((az, ae)) = planet_acc.get(p) {
                        s += cfg.planet_acceleration_gain
                            * if tangential {
                                -sdn * az[i] + cdn * ae[i]
                            } else {
                                cdn * az[i] + sdn * ae[i]
                            };
                    }
                    if let Some(f) = planet_force.get(p) {
                        s += f[i];
                    }
                    v += w * s;
                }
            }
            x[i] = a.gain * v;
        }
        if let Some(s) = &structural {
            s.add_at(th, a.axis, a.gain, &mut x);
        }
        // Housing path.
        let gd = cfg.housing.direct_gain;
        for (o, xi) in acc.iter_mut().zip(&x) {
            *o = gd * xi;
        }
        for bq in &resonances {
            let mut bq = *bq;
            for (o, xi) in acc.iter_mut().zip(&x) {
                *o += bq.step(*xi);
            }
        }
        chain.band(&mut acc);
        if let Some(i) = acc.iter().position(|v| !v.is_finite()) {
            return Err(Error::Numerical(format!(
                "sensor channel `{}`: non-finite value at sample {i} (check the simulation)",
                names[k]
            )));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(k as u64 + 1);
        let res = chain.impair(&acc, ref_var(k), &mut rng, &mut out, &mut extra);
        push(res, "m/s^2", &mut channels);
    }

    if cfg.planet1_radial_virtual {
        let src = match cfg.virtual_quantity {
            VirtualQuantity::Acceleration => &sim.acceleration[dofs.virtual_zeta],
            VirtualQuantity::Velocity => &sim.velocity[dofs.virtual_zeta],
            VirtualQuantity::Displacement => &sim.displacement[dofs.virtual_zeta],
        };
        let unit = cfg.virtual_quantity.unit();
        if cfg.virtual_impairments {
            buf.copy_from_slice(src);
            chain.band(&mut buf);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(cfg.accelerometers.len() as u64 + 1);
            let k = cfg.accelerometers.len();
            let res = chain.impair(&buf, ref_var(k), &mut rng, &mut out, &mut extra);
            push(res, unit, &mut channels);
        } else {
            let samples: Vec<f32> = src.iter().map(|&v| v as f32).collect();
            let var_c = variance(src);
            push(
                ChannelOut {
                    samples,
                    snr_db: f64::INFINITY,
                    clipped: 0,
                    full_scale: f64::NAN,
                    step: f64::NAN,
                    clean_rms: var_c.sqrt(),
                    sigma: 0.0,
                },
                unit,
                &mut channels,
            );
        }
    }

    let tach = if cfg.tach.enabled {
        let t = &cfg.tach;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(0);
        let mut v = vec![0.0f32; n];
        let jitter = t.jitter_s * fs;
        let hi = t.high_level_v as f32;
        report.carrier_pulses = tach::add_pulse_train(
            &sim.carrier_angle,
            t.carrier_pulses_per_rev,
            t.duty_cycle,
            jitter,
            hi,
            &mut rng,
            &mut v,
        );
        report.sun_pulses = tach::add_pulse_train(
            &sim.sun_angle,
            t.sun_pulses_per_rev,
            t.duty_cycle,
            jitter,
            0.5 * hi,
            &mut rng,
            &mut v,
        );
        Some(v)
    } else {
        None
    };

    Ok((
        Measurement {
            sampling_rate_hz: fs,
            sensor_angles: cfg
                .accelerometers
                .iter()
                .map(|a| Some(a.angle_deg.to_radians()))
                .chain(cfg.planet1_radial_virtual.then_some(None))
                .take(names.len())
                .collect(),
            channel_names: names,
            units,
            channels,
            tach,
            snr_db: snr,
        },
        report,
    ))
}
