//! `[sensors]`: what is measured and how (TOML keys, defaults, validation).
//!
//! Every key has a default, so an empty `[sensors]` table (or `SensorConfig::default()`) is a
//! complete sensor: one radial accelerometer at 0° on the ring housing; the structural path
//! (ring-body motion, thin-ring flexural modes driven by the moving ring–planet mesh forces,
//! housing mount mode driven by the sun and carrier bearing reactions, 2 % modal damping);
//! band 10 Hz – 0.4 f_s, white noise at 30 dB SNR referred to the healthy twin, 24-bit ADC
//! auto-ranged with 4× headroom, no drift, one tach pulse per carrier revolution. The paper's
//! planet-1 radial virtual channel and the 0.2.0 windowed flat paths are off.
//!
//! Every key with its default (`lowpass_hz`, `width_deg`, `effective_mass_kg` and
//! `full_scale_m_s2` default to "absent", resolved as documented on the field):
//!
//! ```toml
//! [sensors]
//! accelerometers = [{ name = "acc1", angle_deg = 0.0, axis = "radial", gain = 1.0 }]
//! ring_gain = 1.0                 # ring body, fixed-frame projection (not windowed)
//! structure = { ring_mesh_gain = 1.0, bearing_gain = 1.0, max_order = 12, damping_ratio = 0.02 }
//! #   rim_thickness_mm absent: from ring_rim_radius_mm, else 1.2 × tooth height;
//! #   ring_modes = [{ order = 2, frequency_hz = 790.0, modal_mass_kg = 0.37 }, ...] overrides
//! #   the thin-ring modes; bearing_modes = [{ frequency_hz = 2075.0, modal_mass_kg = 0.588 }]
//! carrier_gain = 0.0              # legacy (0.2.0) terms from here to `window`
//! planet_acceleration_gain = 0.0  # windowed planet (ζ̈, η̈) projected on the sensor axis
//! ring_mesh_force_gain = 0.0      # windowed (F_rn − mean)/m_eff
//! sun_mesh_force_gain = 0.0
//! # effective_mass_kg = 0.588     # absent: the ring mass
//! frame_rotation_terms = true
//! planet1_radial_virtual = false     # the paper's rotating-frame channel: not measurable
//! virtual_quantity = "acceleration"   # or "velocity", "displacement"
//! virtual_impairments = true
//! window = { kind = "hann", kappa = 4.0 }   # width_deg absent: 360/N; kind "exponential"
//! housing = { direct_gain = 1.0, resonances = [] }
//! #   e.g. resonances = [{ frequency_hz = 3500.0, damping_ratio = 0.02, gain = 2.0 }]
//! band = { highpass_hz = 10.0, highpass_order = 2, lowpass_order = 4 }  # lowpass_hz: 0.4 f_s
//! noise = { mode = "snr", snr_db = 30.0, reference = "healthy_twin",
//!           density_m_s2_per_rthz = 1e-3, pink_fraction = 0.0 }
//! adc = { enabled = true, bits = 24, auto_headroom = 4.0 }   # full_scale_m_s2 absent: auto
//! drift = { kind = "none", amplitude_m_s2 = 0.01, frequency_hz = 0.5 }
//! tach = { enabled = true, carrier_pulses_per_rev = 1, sun_pulses_per_rev = 0, jitter_s = 0.0,
//!          duty_cycle = 0.5, high_level_v = 5.0 }
//! ```

use serde::{Deserialize, Serialize};

use crate::error::{check_range, Error, Result};

/// Sensing axis of an accelerometer on the housing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// Radial (outward normal of the housing at the mount angle). Default.
    #[default]
    Radial,
    /// Tangential (direction of increasing angle at the mount).
    Tangential,
}

/// One accelerometer fixed on the ring housing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Accelerometer {
    /// Channel name; default `acc<k>` with k from 1 in list order.
    #[serde(default)]
    pub name: Option<String>,
    /// Mount angle θ_k in the fixed frame (deg, counted like the carrier angle), [−360, 360].
    /// Default 0.
    #[serde(default)]
    pub angle_deg: f64,
    /// Sensing axis, `radial` (default) or `tangential`.
    #[serde(default)]
    pub axis: Axis,
    /// Sensitivity multiplier (dimensionless, 1 = ideal), [1e-6, 1e6]. Default 1.
    #[serde(default = "one")]
    pub gain: f64,
}

impl Default for Accelerometer {
    fn default() -> Self {
        Self {
            name: None,
            angle_deg: 0.0,
            axis: Axis::Radial,
            gain: 1.0,
        }
    }
}

/// Shape of the planet-pass transmission window w(Δ), Δ = θ_k − (ψ_n + θ_c) wrapped to (−π, π].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum WindowKind {
    /// Hann: w = ½(1 + cos(2πΔ/L)) for |Δ| < L/2, else 0 (L = `width_deg`). Default.
    #[default]
    Hann,
    /// Exponential (von Mises): w = exp(κ (cos Δ − 1)), κ = `kappa`.
    Exponential,
}

/// The planet-pass window (McFadden & Smith 1985; Inalpolat & Kahraman 2009).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindowConfig {
    /// `hann` (default) or `exponential`.
    #[serde(default)]
    pub kind: WindowKind,
    /// Hann full support L (deg), (0, 360]; default 360/N, so the N windows touch without
    /// overlapping and the summed weight dips to 0 between planets.
    #[serde(default)]
    pub width_deg: Option<f64>,
    /// Exponential concentration κ, (0, 1000]; default 4 (w falls to e⁻⁸ at the far side, to ½
    /// at Δ ≈ ±34°).
    #[serde(default = "default_kappa")]
    pub kappa: f64,
}

impl Default for WindowConfig {
    fn default() -> Self {
        Self {
            kind: WindowKind::Hann,
            width_deg: None,
            kappa: default_kappa(),
        }
    }
}

/// One housing resonance (structural mode between the ring and the sensor).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Resonance {
    /// Natural frequency f_r (Hz), (0, 1e6], and below Nyquist of the simulation.
    pub frequency_hz: f64,
    /// Damping ratio ζ, [1e-4, 1]. Default 0.02.
    #[serde(default = "default_res_zeta")]
    pub damping_ratio: f64,
    /// Peak gain at f_r (dimensionless), [0, 1e6]. Default 1.
    #[serde(default = "one")]
    pub gain: f64,
}

/// The housing path: y = g_d x + Σ_i g_i BP_i(x), BP_i the resonance of [`Resonance`] i
/// (see [`super::filter::Biquad::resonance`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HousingConfig {
    /// Gain g_d of the direct (broadband, frequency-independent) path, [0, 1e6]. Default 1.
    #[serde(default = "one")]
    pub direct_gain: f64,
    /// Resonances, at most 32. Default none (a transparent housing).
    #[serde(default)]
    pub resonances: Vec<Resonance>,
}

impl Default for HousingConfig {
    fn default() -> Self {
        Self {
            direct_gain: 1.0,
            resonances: Vec::new(),
        }
    }
}

/// One user-given structural mode (e.g. from an FE model or an impact test).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeConfig {
    /// Ring mode order n for `structure.ring_modes`, an integer in [2, 64]; ignored (may be
    /// absent) for `structure.bearing_modes`.
    #[serde(default)]
    pub order: Option<u32>,
    /// Natural frequency f_j (Hz), (0, 1e6], below Nyquist of the simulation.
    pub frequency_hz: f64,
    /// Modal mass m_j (kg), (0, 1e6].
    pub modal_mass_kg: f64,
    /// Modal damping ratio ζ_j, [1e-4, 1]. Default: `structure.damping_ratio`.
    #[serde(default)]
    pub damping_ratio: Option<f64>,
}

/// The structural transmission path from the gearbox forces to the housing accelerometers
/// (see [`super::path`]): ring flexural modes driven by the moving ring–planet mesh forces, and
/// the housing's rigid-body modes driven by the sun and carrier bearing reactions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StructureConfig {
    /// Gain of the ring-mode path of the ring–planet mesh forces, [0, 1e6]. Default 1.
    #[serde(default = "one")]
    pub ring_mesh_gain: f64,
    /// Gain of the bearing-reaction path (sun and carrier bearings), [0, 1e6]. Default 1.
    #[serde(default = "one")]
    pub bearing_gain: f64,
    /// Ring modes given explicitly (each with its `order`), at most 64; absent: thin-ring
    /// theory for orders 2..=`max_order` below 0.45 f_s.
    #[serde(default)]
    pub ring_modes: Option<Vec<ModeConfig>>,
    /// Highest thin-ring order, an integer in [2, 64]. Default 12.
    #[serde(default = "default_max_order")]
    pub max_order: u32,
    /// Rim thickness of the thin-ring model (mm), (0, 1e3]; absent: R_rim − R_f when the gearbox
    /// gives `ring_rim_radius_mm`, else 1.2 × the tooth height (backup ratio 1.2, see
    /// [`super::path::ThinRing`]).
    #[serde(default)]
    pub rim_thickness_mm: Option<f64>,
    /// Modal damping ratio of the structural modes, [1e-4, 1]. Default 0.02 (bolted steel
    /// housings measure about 0.01–0.05).
    #[serde(default = "default_res_zeta")]
    pub damping_ratio: f64,
    /// Rigid-body modes of the housing for the bearing reactions, at most 64; absent: one mode,
    /// the ring on its mount, f = √(k_ring/m_ring)/2π with modal mass m_ring.
    #[serde(default)]
    pub bearing_modes: Option<Vec<ModeConfig>>,
}

impl Default for StructureConfig {
    fn default() -> Self {
        Self {
            ring_mesh_gain: 1.0,
            bearing_gain: 1.0,
            ring_modes: None,
            max_order: default_max_order(),
            rim_thickness_mm: None,
            damping_ratio: default_res_zeta(),
            bearing_modes: None,
        }
    }
}

impl StructureConfig {
    /// Check every field against its allowed range (`sensors.structure.<field>`).
    pub fn validate(&self) -> Result<()> {
        let f = |s: &str| format!("sensors.structure.{s}");
        if !(2..=64).contains(&self.max_order) {
            return Err(Error::input(
                f("max_order"),
                format!("must be an integer in [2, 64], got {}", self.max_order),
            ));
        }
        if let Some(t) = self.rim_thickness_mm {
            if !(t.is_finite() && t > 0.0 && t <= 1e3) {
                return Err(Error::input(
                    f("rim_thickness_mm"),
                    format!("must be in (0, 1000] mm, got {t}"),
                ));
            }
        }
        check_range(&f("damping_ratio"), self.damping_ratio, 1e-4, 1.0, "")?;
        for (key, list, ring) in [
            ("ring_modes", &self.ring_modes, true),
            ("bearing_modes", &self.bearing_modes, false),
        ] {
            let Some(list) = list else { continue };
            if list.len() > 64 {
                return Err(Error::input(
                    f(key),
                    format!("at most 64 modes, got {}", list.len()),
                ));
            }
            for (i, m) in list.iter().enumerate() {
                let p = format!("{key}[{i}]");
                if ring {
                    match m.order {
                        Some(n) if (2..=64).contains(&n) => {}
                        other => {
                            return Err(Error::input(
                                f(&format!("{p}.order")),
                                format!(
                                    "a ring mode needs its order n, an integer in [2, 64], got {}",
                                    other.map_or("none".to_string(), |n| n.to_string())
                                ),
                            ))
                        }
                    }
                }
                if !(m.frequency_hz.is_finite() && m.frequency_hz > 0.0 && m.frequency_hz <= 1e6) {
                    return Err(Error::input(
                        f(&format!("{p}.frequency_hz")),
                        format!("must be in (0, 1e6] Hz, got {}", m.frequency_hz),
                    ));
                }
                if !(m.modal_mass_kg.is_finite() && m.modal_mass_kg > 0.0 && m.modal_mass_kg <= 1e6)
                {
                    return Err(Error::input(
                        f(&format!("{p}.modal_mass_kg")),
                        format!("must be in (0, 1e6] kg, got {}", m.modal_mass_kg),
                    ));
                }
                if let Some(z) = m.damping_ratio {
                    check_range(&f(&format!("{p}.damping_ratio")), z, 1e-4, 1.0, "")?;
                }
            }
        }
        Ok(())
    }
}

fn default_max_order() -> u32 {
    12
}

/// Sensor band limits: Butterworth high-pass and low-pass (bilinear, prewarped at the corner).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BandConfig {
    /// High-pass corner (Hz), [0, 1e5]; 0 disables it. Default 10 (accelerometer/ICP coupling).
    #[serde(default = "default_hp")]
    pub highpass_hz: f64,
    /// High-pass order, even, in [2, 8]. Default 2 (−12 dB/octave below the corner).
    #[serde(default = "two")]
    pub highpass_order: u32,
    /// Low-pass (anti-alias) corner (Hz), (0, 1e6] and below f_s/2 of the simulation; absent
    /// means 0.4 f_s. `lowpass_hz = 0` disables it.
    #[serde(default)]
    pub lowpass_hz: Option<f64>,
    /// Low-pass order, even, in [2, 8]. Default 4 (−24 dB/octave above the corner).
    #[serde(default = "four")]
    pub lowpass_order: u32,
}

impl Default for BandConfig {
    fn default() -> Self {
        Self {
            highpass_hz: default_hp(),
            highpass_order: 2,
            lowpass_hz: None,
            lowpass_order: 4,
        }
    }
}

/// How the additive noise level is set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum NoiseMode {
    /// Noise variance = var(clean channel) / 10^(snr_db/10). Default.
    #[default]
    Snr,
    /// Noise variance = D² f_s/2, D = `density_m_s2_per_rthz` (one-sided density, m/s²/√Hz,
    /// flat up to Nyquist; 1 g/√Hz = 9.80665 m/s²/√Hz).
    Density,
    /// No noise.
    None,
}

/// Additive noise at the ADC input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    /// `snr` (default), `density` or `none`.
    #[serde(default)]
    pub mode: NoiseMode,
    /// Signal-to-noise ratio (dB) for `mode = "snr"`, [−40, 200]. Default 30.
    #[serde(default = "default_snr")]
    pub snr_db: f64,
    /// Noise density (m/s²/√Hz) for `mode = "density"`, (0, 1e3]. Default 1e-3 (≈ 100 µg/√Hz).
    #[serde(default = "default_density")]
    pub density_m_s2_per_rthz: f64,
    /// Fraction of the noise power that is pink (1/f), [0, 1]; the rest is white. Default 0.
    #[serde(default)]
    pub pink_fraction: f64,
    /// Which clean power `mode = "snr"` refers to: `healthy_twin` (default; in a dataset the
    /// healthy run of the same unit and operating condition, so the noise level of a sample
    /// does not depend on its label) or `self` (the channel's own clean power). Where no twin
    /// is given (`simulate`), `healthy_twin` falls back to the channel itself.
    #[serde(default)]
    pub reference: NoiseReference,
}

/// Reference power of `noise.mode = "snr"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum NoiseReference {
    /// The healthy twin's clean channel power (default).
    #[default]
    HealthyTwin,
    /// The channel's own clean power (gearsynth 0.2.0: a cracked channel got more noise).
    #[serde(rename = "self")]
    SelfPower,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            mode: NoiseMode::Snr,
            snr_db: default_snr(),
            density_m_s2_per_rthz: default_density(),
            pink_fraction: 0.0,
            reference: NoiseReference::HealthyTwin,
        }
    }
}

/// Analog-to-digital converter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdcConfig {
    /// Quantise and clip. Default true.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Resolution (bits), [2, 32]. Default 24. Quantisation step = range / 2^bits with range
    /// = 2 × full scale.
    #[serde(default = "default_bits")]
    pub bits: u32,
    /// Full scale ±FS (m/s²), (0, 1e7]. Absent: auto-ranged per channel to `auto_headroom` ×
    /// the clean channel's peak (a DAQ range picked for the machine, not per sample).
    #[serde(default)]
    pub full_scale_m_s2: Option<f64>,
    /// Headroom factor for auto-ranging, [1, 1e3]. Default 4 (12 dB above the clean peak).
    #[serde(default = "default_headroom")]
    pub auto_headroom: f64,
}

impl Default for AdcConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            bits: default_bits(),
            full_scale_m_s2: None,
            auto_headroom: default_headroom(),
        }
    }
}

/// Slow drift added at the ADC input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DriftKind {
    /// No drift. Default.
    #[default]
    None,
    /// Gaussian random walk, standard deviation `amplitude_m_s2` after 1 s.
    RandomWalk,
    /// `amplitude_m_s2` · sin(2π `frequency_hz` t + φ), φ random.
    Sinusoid,
}

/// Drift settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriftConfig {
    /// `none` (default), `random_walk` or `sinusoid`.
    #[serde(default)]
    pub kind: DriftKind,
    /// Amplitude (m/s², random walk: m/s² per √s), [0, 1e6]. Default 0.01.
    #[serde(default = "default_drift_amp")]
    pub amplitude_m_s2: f64,
    /// Sinusoid frequency (Hz), (0, 1e3]. Default 0.5.
    #[serde(default = "default_drift_f")]
    pub frequency_hz: f64,
}

impl Default for DriftConfig {
    fn default() -> Self {
        Self {
            kind: DriftKind::None,
            amplitude_m_s2: default_drift_amp(),
            frequency_hz: default_drift_f(),
        }
    }
}

/// Tachometer channel (volts, TTL-like).
///
/// The channel is `high_level_v · (c(t) + ½ s(t))` with c, s the 0/1 carrier and sun trains, so
/// carrier pulses read `high_level_v`, sun pulses half of it and coincident pulses 1.5×.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TachConfig {
    /// Produce the tach channel. Default true.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Pulses per carrier revolution, [0, 10000]. Default 1.
    #[serde(default = "one_u32")]
    pub carrier_pulses_per_rev: u32,
    /// Pulses per sun revolution, [0, 10000]. Default 0 (none).
    #[serde(default)]
    pub sun_pulses_per_rev: u32,
    /// Edge timing jitter standard deviation (s), [0, 1e-3]. Default 0.
    #[serde(default)]
    pub jitter_s: f64,
    /// High fraction of each pulse period (of shaft angle), [0.01, 0.99]. Default 0.5.
    #[serde(default = "half")]
    pub duty_cycle: f64,
    /// High level (V), (0, 100]. Default 5.
    #[serde(default = "default_ttl")]
    pub high_level_v: f64,
}

impl Default for TachConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            carrier_pulses_per_rev: 1,
            sun_pulses_per_rev: 0,
            jitter_s: 0.0,
            duty_cycle: 0.5,
            high_level_v: default_ttl(),
        }
    }
}

/// Quantity of the virtual planet-1 radial channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum VirtualQuantity {
    /// ζ̈_1 (m/s²). Default.
    #[default]
    Acceleration,
    /// ζ̇_1 (m/s).
    Velocity,
    /// ζ_1 (m).
    Displacement,
}

impl VirtualQuantity {
    /// SI unit string.
    pub fn unit(self) -> &'static str {
        match self {
            VirtualQuantity::Acceleration => "m/s^2",
            VirtualQuantity::Velocity => "m/s",
            VirtualQuantity::Displacement => "m",
        }
    }
}

/// `[sensors]`: accelerometers, transmission paths, impairments, tach, virtual channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Accelerometers on the ring housing, at most 64. Default: one radial at 0°.
    #[serde(default = "default_accels")]
    pub accelerometers: Vec<Accelerometer>,
    /// Planet-pass window.
    #[serde(default)]
    pub window: WindowConfig,
    /// Gain of the ring-body path (ring x, y — and u on a tangential axis — in the fixed
    /// frame), [0, 1e6]. Default 1.
    #[serde(default = "one")]
    pub ring_gain: f64,
    /// Gain of the carrier-body path (carrier x, y, u, as for the ring), [0, 1e6]. Default 0.
    #[serde(default)]
    pub carrier_gain: f64,
    /// Gain of the windowed planet-acceleration path (planet ζ̈, η̈ projected on the sensor
    /// axis), [0, 1e6]. Default 0.
    #[serde(default)]
    pub planet_acceleration_gain: f64,
    /// Gain of the windowed ring–planet mesh-force path F̃_rn/m_eff (the flat path of
    /// gearsynth 0.2.0, superseded by [`StructureConfig`]), [0, 1e6]. Default 0.
    #[serde(default)]
    pub ring_mesh_force_gain: f64,
    /// Gain of the windowed sun–planet mesh-force path F̃_sn/m_eff, [0, 1e6]. Default 0.
    #[serde(default)]
    pub sun_mesh_force_gain: f64,
    /// Effective mass m_eff (kg) turning mesh forces into accelerations, (0, 1e6]; absent means
    /// the ring mass of the gearbox.
    #[serde(default)]
    pub effective_mass_kg: Option<f64>,
    /// Include the frame-rotation terms 2Ω J q̇ + Ω̇ J q − Ω² q when turning rotating-frame
    /// accelerations into fixed-frame ones. Default true.
    #[serde(default = "yes")]
    pub frame_rotation_terms: bool,
    /// Structural transmission path (ring modes, bearing reactions).
    #[serde(default)]
    pub structure: StructureConfig,
    /// Extra housing shaping applied to the summed channel (direct gain and normalised
    /// resonances; transparent by default).
    #[serde(default)]
    pub housing: HousingConfig,
    /// Band limits.
    #[serde(default)]
    pub band: BandConfig,
    /// Additive noise.
    #[serde(default)]
    pub noise: NoiseConfig,
    /// ADC.
    #[serde(default)]
    pub adc: AdcConfig,
    /// Drift.
    #[serde(default)]
    pub drift: DriftConfig,
    /// Tachometer.
    #[serde(default)]
    pub tach: TachConfig,
    /// Append the paper's rotating-frame planet-1 radial signal as channel
    /// `planet1_radial_virtual`. It is **not measurable on a rig** (a sensor riding on the planet
    /// in the rotating frame) and is there to reproduce Chen & Shao (2013); datasets mark it
    /// with `measurable = 0`. Default false.
    #[serde(default)]
    pub planet1_radial_virtual: bool,
    /// Quantity of the virtual channel. Default `acceleration`.
    #[serde(default)]
    pub virtual_quantity: VirtualQuantity,
    /// Pass the virtual channel through the band limits, noise, drift and ADC like a real
    /// channel (true, default: no pristine channel next to noisy ones in a dataset) or leave
    /// it exactly as simulated (false; its `snr_db` is then +∞).
    #[serde(default = "yes")]
    pub virtual_impairments: bool,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            accelerometers: default_accels(),
            window: WindowConfig::default(),
            ring_gain: 1.0,
            carrier_gain: 0.0,
            planet_acceleration_gain: 0.0,
            ring_mesh_force_gain: 0.0,
            sun_mesh_force_gain: 0.0,
            effective_mass_kg: None,
            frame_rotation_terms: true,
            structure: StructureConfig::default(),
            housing: HousingConfig::default(),
            band: BandConfig::default(),
            noise: NoiseConfig::default(),
            adc: AdcConfig::default(),
            drift: DriftConfig::default(),
            tach: TachConfig::default(),
            planet1_radial_virtual: false,
            virtual_quantity: VirtualQuantity::Acceleration,
            virtual_impairments: true,
        }
    }
}

const MAX_GAIN: f64 = 1e6;

impl SensorConfig {
    /// Parse a `[sensors]` table from TOML text (the table's body).
    pub fn from_toml(text: &str) -> Result<Self> {
        let cfg: SensorConfig = toml::from_str(text)
            .map_err(|e| Error::input("sensors", e.message().replace('\n', " ")))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Deserialize and validate a `[sensors]` table given as a TOML value (errors name
    /// `sensors.<field>`).
    pub fn from_value(value: &toml::Value) -> Result<Self> {
        let cfg = SensorConfig::deserialize(value.clone()).map_err(|e| {
            Error::input(
                "sensors",
                crate::error::type_names_in_words(e.to_string().replace('\n', " ").trim()),
            )
        })?;
        cfg.validate().map_err(|e| match e {
            Error::Input(mut ie) => {
                if !ie.field.starts_with("sensors") {
                    ie.field = format!("sensors.{}", ie.field);
                }
                Error::Input(ie)
            }
            other => other,
        })?;
        check_channel_names(&cfg.channel_names())?;
        Ok(cfg)
    }

    /// Validate every value that does not depend on the simulation; the sampling-rate dependent
    /// checks (corners and resonances below Nyquist) run in [`super::measure`].
    /// Errors are [`Error::Input`] naming `sensors.<field>` and the allowed range.
    pub fn validate(&self) -> Result<()> {
        let f = |s: &str| format!("sensors.{s}");
        if self.accelerometers.len() > 64 {
            return Err(Error::input(
                f("accelerometers"),
                format!(
                    "at most 64 accelerometers, got {}",
                    self.accelerometers.len()
                ),
            ));
        }
        if self.accelerometers.is_empty() && !self.planet1_radial_virtual {
            return Err(Error::input(
                f("accelerometers"),
                "needs at least one accelerometer (or planet1_radial_virtual = true)",
            ));
        }
        let mut names: Vec<String> = Vec::new();
        for (i, a) in self.accelerometers.iter().enumerate() {
            let p = format!("accelerometers[{i}]");
            check_range(
                &f(&format!("{p}.angle_deg")),
                a.angle_deg,
                -360.0,
                360.0,
                "deg",
            )?;
            check_range(&f(&format!("{p}.gain")), a.gain, 1e-6, MAX_GAIN, "")?;
            let name = a.name.clone().unwrap_or_else(|| format!("acc{}", i + 1));
            if name.is_empty() || name == "planet1_radial_virtual" || names.contains(&name) {
                return Err(Error::input(
                    f(&format!("{p}.name")),
                    format!(
                        "must be a non-empty name unique among the channels and not \
                         `planet1_radial_virtual`, got `{name}`"
                    ),
                ));
            }
            names.push(name);
        }
        if let Some(w) = self.window.width_deg {
            if !(w.is_finite() && w > 0.0 && w <= 360.0) {
                return Err(Error::input(
                    f("window.width_deg"),
                    format!("must be in (0, 360] deg, got {w}"),
                ));
            }
        }
        if !(self.window.kappa.is_finite() && self.window.kappa > 0.0 && self.window.kappa <= 1e3) {
            return Err(Error::input(
                f("window.kappa"),
                format!("must be in (0, 1000], got {}", self.window.kappa),
            ));
        }
        for (name, v) in [
            ("ring_gain", self.ring_gain),
            ("carrier_gain", self.carrier_gain),
            ("planet_acceleration_gain", self.planet_acceleration_gain),
            ("ring_mesh_force_gain", self.ring_mesh_force_gain),
            ("sun_mesh_force_gain", self.sun_mesh_force_gain),
            ("housing.direct_gain", self.housing.direct_gain),
            ("structure.ring_mesh_gain", self.structure.ring_mesh_gain),
            ("structure.bearing_gain", self.structure.bearing_gain),
        ] {
            check_range(&f(name), v, 0.0, MAX_GAIN, "")?;
        }
        if let Some(m) = self.effective_mass_kg {
            if !(m.is_finite() && m > 0.0 && m <= 1e6) {
                return Err(Error::input(
                    f("effective_mass_kg"),
                    format!("must be in (0, 1e6] kg, got {m}"),
                ));
            }
        }
        if self.housing.resonances.len() > 32 {
            return Err(Error::input(
                f("housing.resonances"),
                format!(
                    "at most 32 resonances, got {}",
                    self.housing.resonances.len()
                ),
            ));
        }
        for (i, r) in self.housing.resonances.iter().enumerate() {
            let p = format!("housing.resonances[{i}]");
            if !(r.frequency_hz.is_finite() && r.frequency_hz > 0.0 && r.frequency_hz <= 1e6) {
                return Err(Error::input(
                    f(&format!("{p}.frequency_hz")),
                    format!("must be in (0, 1e6] Hz, got {}", r.frequency_hz),
                ));
            }
            check_range(
                &f(&format!("{p}.damping_ratio")),
                r.damping_ratio,
                1e-4,
                1.0,
                "",
            )?;
            check_range(&f(&format!("{p}.gain")), r.gain, 0.0, MAX_GAIN, "")?;
        }
        self.structure.validate()?;
        check_range(
            &f("band.highpass_hz"),
            self.band.highpass_hz,
            0.0,
            1e5,
            "Hz",
        )?;
        for (name, o) in [
            ("band.highpass_order", self.band.highpass_order),
            ("band.lowpass_order", self.band.lowpass_order),
        ] {
            if !(2..=8).contains(&o) || o % 2 != 0 {
                return Err(Error::input(
                    f(name),
                    format!("must be an even integer in [2, 8], got {o}"),
                ));
            }
        }
        if let Some(lp) = self.band.lowpass_hz {
            check_range(&f("band.lowpass_hz"), lp, 0.0, 1e6, "Hz")?;
            if lp > 0.0 && self.band.highpass_hz > 0.0 && lp <= self.band.highpass_hz {
                return Err(Error::input(
                    f("band.lowpass_hz"),
                    format!(
                        "must be above band.highpass_hz = {} Hz, got {lp}",
                        self.band.highpass_hz
                    ),
                ));
            }
        }
        check_range(&f("noise.snr_db"), self.noise.snr_db, -40.0, 200.0, "dB")?;
        let d = self.noise.density_m_s2_per_rthz;
        if !(d.is_finite() && d > 0.0 && d <= 1e3) {
            return Err(Error::input(
                f("noise.density_m_s2_per_rthz"),
                format!("must be in (0, 1000] m/s^2/sqrt(Hz), got {d}"),
            ));
        }
        check_range(
            &f("noise.pink_fraction"),
            self.noise.pink_fraction,
            0.0,
            1.0,
            "",
        )?;
        if !(2..=32).contains(&self.adc.bits) {
            return Err(Error::input(
                f("adc.bits"),
                format!("must be an integer in [2, 32], got {}", self.adc.bits),
            ));
        }
        if let Some(fs) = self.adc.full_scale_m_s2 {
            if !(fs.is_finite() && fs > 0.0 && fs <= 1e7) {
                return Err(Error::input(
                    f("adc.full_scale_m_s2"),
                    format!("must be in (0, 1e7] m/s^2, got {fs}"),
                ));
            }
        }
        check_range(
            &f("adc.auto_headroom"),
            self.adc.auto_headroom,
            1.0,
            1e3,
            "",
        )?;
        check_range(
            &f("drift.amplitude_m_s2"),
            self.drift.amplitude_m_s2,
            0.0,
            1e6,
            "m/s^2",
        )?;
        let df = self.drift.frequency_hz;
        if !(df.is_finite() && df > 0.0 && df <= 1e3) {
            return Err(Error::input(
                f("drift.frequency_hz"),
                format!("must be in (0, 1000] Hz, got {df}"),
            ));
        }
        for (name, v) in [
            (
                "tach.carrier_pulses_per_rev",
                self.tach.carrier_pulses_per_rev,
            ),
            ("tach.sun_pulses_per_rev", self.tach.sun_pulses_per_rev),
        ] {
            if v > 10_000 {
                return Err(Error::input(
                    f(name),
                    format!("must be an integer in [0, 10000], got {v}"),
                ));
            }
        }
        if self.tach.enabled
            && self.tach.carrier_pulses_per_rev == 0
            && self.tach.sun_pulses_per_rev == 0
        {
            return Err(Error::input(
                f("tach.carrier_pulses_per_rev"),
                "with tach.enabled, carrier_pulses_per_rev + sun_pulses_per_rev must be at least 1",
            ));
        }
        check_range(&f("tach.jitter_s"), self.tach.jitter_s, 0.0, 1e-3, "s")?;
        check_range(&f("tach.duty_cycle"), self.tach.duty_cycle, 0.01, 0.99, "")?;
        let v = self.tach.high_level_v;
        if !(v.is_finite() && v > 0.0 && v <= 100.0) {
            return Err(Error::input(
                f("tach.high_level_v"),
                format!("must be in (0, 100] V, got {v}"),
            ));
        }
        Ok(())
    }

    /// Channel names in output order: the accelerometers, then `planet1_radial_virtual`.
    pub fn channel_names(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .accelerometers
            .iter()
            .enumerate()
            .map(|(i, a)| a.name.clone().unwrap_or_else(|| format!("acc{}", i + 1)))
            .collect();
        if self.planet1_radial_virtual {
            v.push("planet1_radial_virtual".to_string());
        }
        v
    }
}

fn one() -> f64 {
    1.0
}
fn one_u32() -> u32 {
    1
}
fn two() -> u32 {
    2
}
fn four() -> u32 {
    4
}
fn half() -> f64 {
    0.5
}
fn yes() -> bool {
    true
}
fn default_kappa() -> f64 {
    4.0
}
fn default_res_zeta() -> f64 {
    0.02
}
fn default_hp() -> f64 {
    10.0
}
fn default_snr() -> f64 {
    30.0
}
fn default_density() -> f64 {
    1e-3
}
fn default_bits() -> u32 {
    24
}
fn default_headroom() -> f64 {
    4.0
}
fn default_drift_amp() -> f64 {
    0.01
}
fn default_drift_f() -> f64 {
    0.5
}
fn default_ttl() -> f64 {
    5.0
}
fn default_accels() -> Vec<Accelerometer> {
    vec![Accelerometer::default()]
}

/// Longest channel name accepted.
pub const MAX_CHANNEL_NAME: usize = 64;

/// Channel names become parts of HDF5 paths (`/meta/snr_db_<name>`, `/sensors/<name>`) and of
/// feature names (`<channel>.<feature>`): each must start with an ASCII letter, hold only ASCII
/// letters, digits, `_` and `-`, be at most [`MAX_CHANNEL_NAME`] characters long, and differ
/// from every other channel name (ignoring case, as some file systems and tools do).
/// `names` are in [`SensorConfig::channel_names`] order (the accelerometers first).
pub fn check_channel_names(names: &[String]) -> Result<()> {
    for (i, name) in names.iter().enumerate() {
        let field = format!("sensors.accelerometers[{i}].name");
        let ok_chars = name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        let starts = name.chars().next().is_some_and(|c| c.is_ascii_alphabetic());
        if !ok_chars || !starts || name.len() > MAX_CHANNEL_NAME {
            return Err(Error::input(
                field,
                format!(
                    "must start with a letter and hold only letters, digits, '_' and '-' (at most \
                     {MAX_CHANNEL_NAME} characters), got `{name}`"
                ),
            ));
        }
        if let Some(j) = names[..i].iter().position(|o| o.eq_ignore_ascii_case(name)) {
            // The virtual channel comes last and is always valid: name the accelerometer.
            let field = if name == "planet1_radial_virtual" {
                format!("sensors.accelerometers[{j}].name")
            } else {
                field
            };
            return Err(Error::input(
                field,
                format!(
                    "`{name}` and `{}` name two channels (channel names must differ, ignoring case)",
                    names[j]
                ),
            ));
        }
    }
    Ok(())
}
