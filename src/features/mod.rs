//! Features that classifiers train on: time statistics, spectra and sidebands, envelope spectra
//! and angle-domain condition indicators, each carried as data with its name, unit, formula and
//! reference ([`FeatureGroup`]), so the dataset writer can store them as HDF5 attributes.
//!
//! Pure computation, no I/O. One [`FeatureEngine`] holds the FFT plans and work buffers and is
//! reused over the samples of a dataset (one engine per thread); [`compute_parts`] is the
//! one-shot convenience.
//!
//! Groups, in this order (per channel `ch`, names `ch.feature`):
//!
//! | group | features | module |
//! |---|---|---|
//! | `time` | mean, RMS, peak, peak-to-peak, crest, kurtosis, skewness, shape, impulse, clearance | [`time`] |
//! | `severity` | Eq. 25 relative severity (X − X0)/X0 of 8 time statistics (NaN without baseline) | [`time`] |
//! | `spectrum` | A(k f_m), k = 1..K, the nearest surviving planet-pass orders around k Z_r, octave band RMS 125 Hz–8 kHz | [`spectrum`], [`sideband`] |
//! | `sidebands` | A(k f_m ± n f) for f ∈ {f_e, f_dp, f_c}, SLF, sideband index, SER | [`sideband`] |
//! | `envelope` | envelope spectrum at f_ds, f_dp, f_e, f_c and their 2×, of the band f_m(1 ± b) (`env`) and of the structural band [3 f_m, 0.4 f_s] (`envhf`) | [`spectrum`] |
//! | `angle` | TSA grid per domain; FM0, FM4, M6A, M8A, NA4, NB4, ER per channel and domain | [`tsa`], [`indicators`] |
//!
//! Frequencies: the characteristic frequencies are those of the record's **mean** sun speed,
//! measured from the input angles (f_s = Δθ_s / 2πT; the pipeline passes the rigid-body angles), so ramps and fluctuations use their average;
//! the angle-domain features are exact for any speed profile.
//!
//! Entry points: [`compute`] (the pipeline contract: a sensor [`Measurement`] plus the
//! [`SimResult`] that produced it, on a per-thread cached engine), [`compute_with`] (an explicit
//! engine), [`compute_parts`] (plain slices) and [`FeatureEngine::compute`] (a [`FeatureInput`]
//! with the angles already on the channel grid).

pub mod indicators;
pub mod sideband;
pub mod spectrum;
pub mod time;
pub mod tsa;

use std::borrow::Cow;
use std::cell::RefCell;
use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};
use serde::{Deserialize, Serialize};

use crate::config::Gearbox;
use crate::error::{check_range, Error, Result};
use crate::kinematics::Kinematics;
use crate::sensor::Measurement;
use crate::signals::SimResult;

use indicators::{AngleIndicators, IndicatorEngine, INDICATOR_FORMULAS, INDICATOR_NAMES};
use sideband::{
    carrier_order_amplitude, mesh_harmonic, sideband_energy_ratio, sideband_index,
    sideband_level_factor, sideband_pair, surviving_orders_around,
};
use spectrum::{
    envelope_band, envelope_grid_len, hann_amplitude_from_fft, modulus, AmplitudeSpectrum,
};
use time::{
    relative_severity, time_stats, SEVERITY_STATS, TIME_STAT_FORMULAS, TIME_STAT_NAMES,
    TIME_STAT_REFERENCE,
};
use tsa::{order_sets, AngleResampler, Domain};

/// One group of features of one sample: parallel vectors of metadata and one row of values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeatureGroup {
    /// Group name (HDF5 dataset `/features/<name>`).
    pub name: String,
    /// Feature names, `channel.feature` or `domain.feature`.
    pub names: Vec<String>,
    /// Units per feature ("1" for dimensionless).
    pub units: Vec<String>,
    /// Formula per feature, with its convention.
    pub formulas: Vec<String>,
    /// Reference per feature.
    pub references: Vec<String>,
    /// One row of values (this sample), same length as `names`.
    pub values: Vec<f32>,
}

impl FeatureGroup {
    fn empty(name: &str) -> Self {
        Self {
            name: name.to_string(),
            names: Vec::new(),
            units: Vec::new(),
            formulas: Vec::new(),
            references: Vec::new(),
            values: Vec::new(),
        }
    }

    /// Value of a feature by name.
    pub fn get(&self, name: &str) -> Option<f32> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.values[i])
    }
}

/// Find a group by name.
pub fn group<'a>(groups: &'a [FeatureGroup], name: &str) -> Option<&'a FeatureGroup> {
    groups.iter().find(|g| g.name == name)
}

/// Settings of the feature computation (serde; every field has a default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FeatureConfig {
    /// Mesh harmonics K for A(k f_m), k = 1..K, and the SER sums. Default 5; [1, 40].
    pub mesh_harmonics: usize,
    /// Harmonics around which individual sidebands are reported. Default 3; [1, 40].
    pub sideband_harmonics: usize,
    /// Sideband orders n = 1..n_max reported individually. Default 3; [1, 10].
    pub sideband_orders: usize,
    /// Sideband orders summed by the SER. Default 6 (Hanson et al. 2007); [1, 20].
    pub ser_orders: usize,
    /// Envelope band half-width b as a fraction of f_m: band f_m (1 ± b). Default 0.5; [0.05, 0.95].
    pub envelope_half_band: f64,
    /// TSA points per revolution P; None = smallest 2^a 3^b ≥ samples per revolution.
    pub tsa_points_per_rev: Option<usize>,
    /// Lower edge of the structural envelope band `envhf`, in mesh orders: the band is
    /// [o f_m, 0.4 f_s]. Default 3 (above the first mesh harmonics that dominate the housing
    /// channel); [1, 40].
    pub envelope_hf_from_mesh_orders: f64,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        Self {
            mesh_harmonics: 5,
            sideband_harmonics: 3,
            sideband_orders: 3,
            ser_orders: 6,
            envelope_half_band: 0.5,
            tsa_points_per_rev: None,
            envelope_hf_from_mesh_orders: 3.0,
        }
    }
}

/// Fewest samples per channel [`compute`] accepts (the spectra, envelope and TSA need at least
/// this many).
pub const MIN_SAMPLES: usize = 64;

impl FeatureConfig {
    /// Highest frequency (Hz) that a spectral feature reads at the kinematics `kin` of a stage
    /// with `ring_teeth` ring teeth and `planets` planets:
    ///
    /// f_max = max( K f_m,                                  mesh harmonics A(k f_m), k ≤ K
    ///              o_K f_c,                                 planet-pass order o_K ≥ K Z_r
    ///              K_sb f_m + n_sb f_max,fam,               individual sidebands
    ///              f_m + n_ser f_max,fam,                   first SER harmonic
    ///              f_m (1 + b) )                            envelope band
    ///
    /// with f_max,fam = max(f_e, f_dp, f_c) the sideband families, K = `mesh_harmonics`,
    /// K_sb = `sideband_harmonics`, n_sb = `sideband_orders`, n_ser = `ser_orders`, b =
    /// `envelope_half_band` (module doc; Chen & Shao 2013 Eqs. 5–7 for the frequencies). A
    /// spectral feature is NaN above Nyquist, so every feature is defined iff f_max ≤ f_s/2.
    /// Every term is proportional to the speed, so the highest valid speed is
    /// speed · (f_s/2) / f_max.
    pub fn highest_frequency_hz(&self, kin: &Kinematics, ring_teeth: u32, planets: usize) -> f64 {
        let fam = kin.f_e.max(kin.f_dp).max(kin.f_c);
        let k = self.mesh_harmonics;
        let (_, o_hi) = surviving_orders_around(k, ring_teeth, planets);
        [
            k as f64 * kin.f_m,
            o_hi as f64 * kin.f_c,
            self.sideband_harmonics as f64 * kin.f_m + self.sideband_orders as f64 * fam,
            kin.f_m + self.ser_orders as f64 * fam,
            kin.f_m * (1.0 + self.envelope_half_band),
        ]
        .into_iter()
        .fold(0.0, f64::max)
    }

    /// Check every field against its allowed range.
    pub fn validate(&self) -> Result<()> {
        let int = |field: &str, v: usize, lo: usize, hi: usize| {
            if (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(Error::input(
                    format!("features.{field}"),
                    format!("must be an integer in [{lo}, {hi}], got {v}"),
                ))
            }
        };
        int("mesh_harmonics", self.mesh_harmonics, 1, 40)?;
        int("sideband_harmonics", self.sideband_harmonics, 1, 40)?;
        int("sideband_orders", self.sideband_orders, 1, 10)?;
        int("ser_orders", self.ser_orders, 1, 20)?;
        check_range(
            "features.envelope_half_band",
            self.envelope_half_band,
            0.05,
            0.95,
            "",
        )?;
        check_range(
            "features.envelope_hf_from_mesh_orders",
            self.envelope_hf_from_mesh_orders,
            1.0,
            40.0,
            "",
        )?;
        if let Some(p) = self.tsa_points_per_rev {
            int("tsa_points_per_rev", p, 16, 1 << 16)?;
        }
        Ok(())
    }
}

/// Everything the features need from one sample, on plain slices.
#[derive(Debug, Clone, Copy)]
pub struct FeatureInput<'a> {
    /// Sampling rate of the channels (Hz).
    pub sampling_rate_hz: f64,
    /// Channel names (feature-name prefixes).
    pub channel_names: &'a [String],
    /// Channel units (e.g. `m/s^2`).
    pub units: &'a [String],
    /// Channels `[ch][sample]`, all of the same length n.
    pub channels: &'a [Vec<f32>],
    /// Carrier angle θ_c (rad, fixed frame) at each of the n samples. The pipeline passes the
    /// rigid-body angle of the speed profile (`crate::simulate::nominal_angles`), which a
    /// tachometer resolves; the vibrating shaft angle would leak the label.
    pub carrier_angle: &'a [f64],
    /// Sun angle θ_s (rad, fixed frame) at each of the n samples (rigid-body, as above).
    pub sun_angle: &'a [f64],
    /// Number of planets N (equally spaced).
    pub planets: usize,
    /// Fixed-frame mount angle θ_k (rad) of each channel, `None` where it has none (the
    /// virtual channel); empty when unknown. The windowed sun average needs it.
    pub sensor_angles: &'a [Option<f64>],
    /// Sun teeth Z_s.
    pub sun_teeth: u32,
    /// Ring teeth Z_r.
    pub ring_teeth: u32,
    /// Planet teeth Z_p.
    pub planet_teeth: u32,
}

impl FeatureInput<'_> {
    /// Number of samples per channel.
    pub fn len(&self) -> usize {
        self.channels.first().map_or(0, |c| c.len())
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Characteristic frequencies of the mean sun speed f_s = |θ_s(end) − θ_s(0)| / (2π T).
    pub fn kinematics(&self) -> Kinematics {
        let n = self.sun_angle.len();
        let t = (n.saturating_sub(1)) as f64 / self.sampling_rate_hz;
        let f_s = if n >= 2 {
            (self.sun_angle[n - 1] - self.sun_angle[0]).abs() / (2.0 * std::f64::consts::PI * t)
        } else {
            f64::NAN
        };
        Kinematics::new(
            self.sun_teeth,
            self.ring_teeth,
            self.planet_teeth,
            self.planets,
            f_s,
        )
    }

    /// Validate shapes and values (`Error::Input` naming the field).
    pub fn validate(&self) -> Result<()> {
        check_range("sampling_rate_hz", self.sampling_rate_hz, 1.0, 1e7, "Hz")?;
        let nch = self.channels.len();
        if !self.sensor_angles.is_empty() && self.sensor_angles.len() != nch {
            return Err(Error::input(
                "sensor_angles",
                format!(
                    "needs one entry per channel ({nch}) or none, got {}",
                    self.sensor_angles.len()
                ),
            ));
        }
        if nch == 0 {
            return Err(Error::input("channels", "must hold at least one channel"));
        }
        if self.channel_names.len() != nch || self.units.len() != nch {
            return Err(Error::input(
                "channel_names",
                format!(
                    "need one name and one unit per channel ({nch}), got {} names and {} units",
                    self.channel_names.len(),
                    self.units.len()
                ),
            ));
        }
        let n = self.len();
        if n < MIN_SAMPLES {
            return Err(Error::input(
                "channels",
                format!("need at least {MIN_SAMPLES} samples per channel, got {n}"),
            ));
        }
        if let Some((i, c)) = self.channels.iter().enumerate().find(|(_, c)| c.len() != n) {
            return Err(Error::input(
                format!("channels[{i}]"),
                format!("all channels must have {n} samples, got {}", c.len()),
            ));
        }
        if self.carrier_angle.len() != n || self.sun_angle.len() != n {
            return Err(Error::input(
                "carrier_angle",
                format!(
                    "angles must have one value per sample ({n}), got {} (carrier) and {} (sun)",
                    self.carrier_angle.len(),
                    self.sun_angle.len()
                ),
            ));
        }
        if self.planets == 0
            || self.sun_teeth == 0
            || self.ring_teeth == 0
            || self.planet_teeth == 0
        {
            return Err(Error::input(
                "planets",
                "planets and tooth counts must be positive",
            ));
        }
        if self
            .carrier_angle
            .iter()
            .chain(self.sun_angle)
            .any(|v| !v.is_finite())
        {
            return Err(Error::input("carrier_angle", "angles must be finite"));
        }
        Ok(())
    }
}

/// The healthy reference of Eq. 25 and of NA4/NB4: the features of the healthy run of the same
/// unit and operating condition (the dataset pipeline measures it with an independent noise
/// seed, `pipeline::baseline_noise_seed`), computed without a baseline by the same engine
/// configuration and channel set.
#[derive(Debug, Clone, PartialEq)]
pub struct Baseline {
    time: FeatureGroup,
    spectrum: FeatureGroup,
    angle: FeatureGroup,
    /// McFadden's windowed averages of the healthy run (sun, then planet 1…N, per channel;
    /// empty where none was formed), for the `baseline_difference` features; empty when made
    /// by [`Baseline::new`].
    averages: Vec<Vec<f64>>,
}

impl Baseline {
    /// Keep the `time`, `spectrum` and `angle` groups of the healthy run's features.
    pub fn new(groups: &[FeatureGroup]) -> Result<Self> {
        let get = |name: &str| {
            group(groups, name).cloned().ok_or_else(|| {
                Error::input(
                    "baseline",
                    format!("the healthy features must contain the group '{name}'"),
                )
            })
        };
        Ok(Self {
            time: get("time")?,
            spectrum: get("spectrum")?,
            angle: get("angle")?,
            averages: Vec::new(),
        })
    }

    /// The healthy `time` group.
    pub fn time(&self) -> &FeatureGroup {
        &self.time
    }

    /// The healthy `spectrum` group.
    pub fn spectrum(&self) -> &FeatureGroup {
        &self.spectrum
    }

    /// The healthy `angle` group.
    pub fn angle(&self) -> &FeatureGroup {
        &self.angle
    }
}

const REF_SPECTRUM: &str = "Hann amplitude spectrum, picking rule of gearsynth::features::spectrum (Grandke 1983); Chen & Shao 2013 Sec. 4.2";
const REF_PLANET_PASS: &str = "McFadden & Smith 1985, J. Sound Vib. 101(1); docs/sensor-path.md";
const REF_SIDEBAND: &str =
    "Lebold et al. 2000 (SLF, sideband index); Hanson et al. 2007 (SER); Chen & Shao 2013 Sec. 4.2";
const REF_ENVELOPE: &str =
    "Envelope (Hilbert via FFT, band f_m(1±b)); McFadden & Smith 1984; Randall 2011 Ch. 5";
const REF_ENVELOPE_HF: &str = "High-frequency resonance demodulation (envelope of the band of the structural resonances); McFadden & Smith 1984, Tribology Int. 17(1); Randall 2011 Ch. 5.5";
const REF_BAND: &str = "Octave band RMS (IEC 61260 octave centres) from the Hann amplitude spectrum; Randall 2011 Ch. 3";
/// Octave band centres (Hz) of the band-energy features.
const OCTAVE_CENTRES_HZ: [u32; 7] = [125, 250, 500, 1000, 2000, 4000, 8000];

/// RMS in [lo, min(hi, nyquist)] Hz from a Hann amplitude spectrum: √(Σ A_k²/2 / ENBW),
/// ENBW = 1.5 bins; NaN when the band starts at or above `nyquist`.
fn band_rms(spec: &AmplitudeSpectrum, lo: f64, hi: f64, nyquist: f64) -> f64 {
    if lo >= nyquist {
        return f64::NAN;
    }
    let hi = hi.min(nyquist);
    let k_lo = (lo / spec.df).ceil() as usize;
    let k_hi = ((hi / spec.df).floor() as usize).min(spec.amp.len().saturating_sub(1));
    if k_hi < k_lo {
        return 0.0;
    }
    let p: f64 = spec.amp[k_lo..=k_hi].iter().map(|a| 0.5 * a * a).sum();
    (p / 1.5).sqrt()
}

/// Structural envelope band [o f_m, 0.4 f_s] (Hz).
fn structural_band(f_m: f64, orders: f64, fs: f64) -> (f64, f64) {
    (orders * f_m, 0.4 * fs)
}

const REF_SEVERITY: &str = "Chen & Shao 2013, J. Vib. Acoust. 135:031004, Eq. 25";
const REF_BASELINE_DIFFERENCE: &str = "McFadden 1991/1994 windowed signal average compared with the same average of a healthy baseline (baseline as for NA4: Zakrajsek, Townsend & Decker 1994)";
const REF_SEVERITY_BAND: &str = "Chen & Shao 2013 Eq. 25 applied to a baseline-referenced quantity (healthy baseline as for NA4: Zakrajsek, Townsend & Decker 1994)";

struct Meta {
    name: String,
    unit: String,
    formula: String,
    reference: &'static str,
}

fn meta(name: String, unit: &str, formula: String, reference: &'static str) -> Meta {
    Meta {
        name,
        unit: unit.to_string(),
        formula,
        reference,
    }
}

/// Output rows; when `naming`, the metadata closures run and fill names/units/formulas/refs.
struct Out {
    naming: bool,
    groups: Vec<FeatureGroup>,
}

impl Out {
    #[inline]
    fn push(&mut self, g: usize, v: f64, m: impl FnOnce() -> Meta) {
        let grp = &mut self.groups[g];
        grp.values.push(v as f32);
        if self.naming {
            let m = m();
            grp.names.push(m.name);
            grp.units.push(m.unit);
            grp.formulas.push(m.formula);
            grp.references.push(m.reference.to_string());
        }
    }
}

const G_TIME: usize = 0;
const G_SEV: usize = 1;
const G_SPEC: usize = 2;
const G_SB: usize = 3;
const G_ENV: usize = 4;
const G_ANGLE: usize = 5;

/// Below this coverage the windowed sun average's indicators are NaN (teeth seen by too few
/// planet passes).
pub const MIN_WINDOWED_COVERAGE: f64 = 0.1;

const REF_MCFADDEN: &str = "McFadden, J. Sound Vib. 144 (1991) 163–172; McFadden, Mech. Syst. \
                            Signal Process. 8 (1994) 179–191; Samuel & Pines, J. Sound Vib. 282 (2005) 475–508";
const GROUP_NAMES: [&str; 6] = [
    "time",
    "severity",
    "spectrum",
    "sidebands",
    "envelope",
    "angle",
];

#[derive(Debug, Clone, PartialEq)]
struct TemplateKey {
    names: Vec<String>,
    units: Vec<String>,
    teeth: (u32, u32, u32),
    planets: usize,
}

/// Reusable feature computer: FFT plans, windows and work buffers made once and reused, so a
/// call allocates only its output (after the first call at a given record length).
pub struct FeatureEngine {
    config: FeatureConfig,
    real: RealFftPlanner<f64>,
    cplx: FftPlanner<f64>,
    rbuf: Vec<f64>,
    spec: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
    amp: AmplitudeSpectrum,
    env: Vec<Complex<f64>>,
    envr: Vec<f64>,
    env_spec: Vec<Complex<f64>>,
    env_amp: AmplitudeSpectrum,
    resamplers: [AngleResampler; 3],
    tsa_bufs: [Vec<f64>; 3],
    tsa_scratch: Vec<f64>,
    win_buf: Vec<f64>,
    /// The windowed averages of the last [`FeatureEngine::compute`] (sun, then planet 1…N, per
    /// channel; empty where none was formed), kept for [`FeatureEngine::baseline`].
    averages: Vec<Vec<f64>>,
    indicators: IndicatorEngine,
    template: Option<(TemplateKey, Vec<FeatureGroup>)>,
    /// Within [`FeatureEngine::compute_baseline`]: skip what a [`Baseline`] does not keep.
    baseline_only: bool,
}

impl std::fmt::Debug for FeatureEngine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FeatureEngine")
            .field("config", &self.config)
            .finish_non_exhaustive()
    }
}

impl FeatureEngine {
    /// A new engine with a validated configuration.
    pub fn new(config: FeatureConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            real: RealFftPlanner::new(),
            cplx: FftPlanner::new(),
            rbuf: Vec::new(),
            spec: Vec::new(),
            scratch: Vec::new(),
            amp: AmplitudeSpectrum::default(),
            env: Vec::new(),
            envr: Vec::new(),
            env_spec: Vec::new(),
            env_amp: AmplitudeSpectrum::default(),
            resamplers: Default::default(),
            tsa_bufs: Default::default(),
            tsa_scratch: Vec::new(),
            win_buf: Vec::new(),
            averages: Vec::new(),
            indicators: IndicatorEngine::new(),
            template: None,
            baseline_only: false,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &FeatureConfig {
        &self.config
    }

    /// The [`Baseline`] of a healthy sample whose features `groups` this engine has just
    /// computed (without a baseline): its `time`, `spectrum` and `angle` groups and its windowed
    /// averages, which the `baseline_difference` features compare against.
    pub fn baseline(&self, groups: &[FeatureGroup]) -> Result<Baseline> {
        self.baseline_of(groups)
    }

    /// The [`Baseline`] of a healthy sample, as `baseline(&compute(input, None)?)` gives it, but
    /// without computing the envelope spectra (two FFTs a channel), which no baseline keeps:
    /// the `envelope` group of the intermediate features is NaN. The dataset pipeline computes
    /// every run's healthy twin this way.
    pub fn compute_baseline(&mut self, input: &FeatureInput) -> Result<Baseline> {
        self.baseline_only = true;
        let groups = self.compute(input, None);
        self.baseline_only = false;
        self.baseline_of(&groups?)
    }

    fn baseline_of(&self, groups: &[FeatureGroup]) -> Result<Baseline> {
        let mut b = Baseline::new(groups)?;
        b.averages = self.averages.clone();
        Ok(b)
    }

    /// Hann amplitude spectrum of one channel (mean removed), left in `self.amp`; the raw FFT of
    /// the mean-removed record is left in `self.spec`.
    fn channel_spectrum(&mut self, x: &[f32], mean: f64, fs: f64) {
        let n = x.len();
        let fwd: Arc<dyn RealToComplex<f64>> = self.real.plan_fft_forward(n);
        self.rbuf.clear();
        self.rbuf.extend(x.iter().map(|&v| v as f64 - mean));
        self.spec.resize(n / 2 + 1, Complex::new(0.0, 0.0));
        self.scratch
            .resize(fwd.get_scratch_len(), Complex::new(0.0, 0.0));
        fwd.process_with_scratch(&mut self.rbuf, &mut self.spec, &mut self.scratch)
            .expect("FFT sizes match");
        self.amp.df = fs / n as f64;
        self.amp.amp.resize(n / 2 + 1, 0.0);
        hann_amplitude_from_fft(&self.spec, n, &mut self.amp.amp);
    }

    /// Envelope amplitude spectrum of the band (f_lo, f_hi) around f_m, from `self.spec`, left in
    /// `self.env_amp` (Δf = 1/T). The band is shifted to base band and synthesised on a grid of
    /// M ≪ n points (the envelope |z| does not depend on the shift).
    fn envelope_spectrum_from_spec(
        &mut self,
        n: usize,
        fs: f64,
        (f_lo, f_hi): (f64, f64),
        max_freq: f64,
    ) {
        let df = fs / n as f64;
        let f_m = 0.5 * (f_lo + f_hi);
        let k_lo = (f_lo / df).floor() as usize + 1;
        let k_hi = ((f_hi / df).ceil() as usize).saturating_sub(1).min(n / 2);
        let band = (k_hi + 1).saturating_sub(k_lo);
        let m = envelope_grid_len(n, band.max(1), (max_freq / df).ceil() as usize + 2);
        self.env.clear();
        self.env.resize(m, Complex::new(0.0, 0.0));
        let k0 = (f_m / df).round() as isize;
        let scale = 2.0 / n as f64;
        if band > 0 && band < m {
            for k in k_lo..=k_hi {
                let j = (k as isize - k0).rem_euclid(m as isize) as usize;
                self.env[j] = self.spec[k] * scale;
            }
        }
        let ifft: Arc<dyn Fft<f64>> = self.cplx.plan_fft_inverse(m);
        self.scratch
            .resize(ifft.get_inplace_scratch_len(), Complex::new(0.0, 0.0));
        ifft.process_with_scratch(&mut self.env, &mut self.scratch);
        self.envr.clear();
        self.envr.extend(self.env.iter().map(|&c| modulus(c)));
        let mean = self.envr.iter().sum::<f64>() / m as f64;
        self.envr.iter_mut().for_each(|v| *v -= mean);
        let fwd: Arc<dyn RealToComplex<f64>> = self.real.plan_fft_forward(m);
        self.env_spec.resize(m / 2 + 1, Complex::new(0.0, 0.0));
        self.scratch
            .resize(fwd.get_scratch_len(), Complex::new(0.0, 0.0));
        fwd.process_with_scratch(&mut self.envr, &mut self.env_spec, &mut self.scratch)
            .expect("FFT sizes match");
        self.env_amp.df = df;
        self.env_amp.amp.resize(m / 2 + 1, 0.0);
        hann_amplitude_from_fft(&self.env_spec, m, &mut self.env_amp.amp);
    }

    /// Envelope amplitude spectrum (Δf = fs/n) of `x` in the band f_m (1 ± b): a standalone entry
    /// point for tests and plots; returns a copy.
    pub fn envelope_spectrum(&mut self, x: &[f32], fs: f64, f_m: f64) -> AmplitudeSpectrum {
        let mean = x.iter().map(|&v| v as f64).sum::<f64>() / x.len() as f64;
        self.channel_spectrum(x, mean, fs);
        let band = envelope_band(f_m, self.config.envelope_half_band, fs);
        self.envelope_spectrum_from_spec(x.len(), fs, band, 0.25 * fs);
        self.env_amp.clone()
    }

    /// Envelope amplitude spectrum of `x` in the structural band [o f_m, 0.4 f_s] of the
    /// `envhf` features (o = `envelope_hf_from_mesh_orders`); returns a copy.
    pub fn structural_envelope_spectrum(
        &mut self,
        x: &[f32],
        fs: f64,
        f_m: f64,
    ) -> AmplitudeSpectrum {
        let mean = x.iter().map(|&v| v as f64).sum::<f64>() / x.len() as f64;
        self.channel_spectrum(x, mean, fs);
        let band = structural_band(f_m, self.config.envelope_hf_from_mesh_orders, fs);
        self.envelope_spectrum_from_spec(x.len(), fs, band, 0.25 * fs);
        self.env_amp.clone()
    }

    /// Hann amplitude spectrum of `x` (mean removed); returns a copy.
    pub fn amplitude_spectrum(&mut self, x: &[f32], fs: f64) -> AmplitudeSpectrum {
        let mean = x.iter().map(|&v| v as f64).sum::<f64>() / x.len() as f64;
        self.channel_spectrum(x, mean, fs);
        self.amp.clone()
    }

    /// All feature groups of one sample. `baseline` (the healthy run's features, see
    /// [`Baseline`]) enables Eq. 25 and the baseline-normalised NA4/NB4.
    pub fn compute(
        &mut self,
        input: &FeatureInput,
        baseline: Option<&Baseline>,
    ) -> Result<Vec<FeatureGroup>> {
        input.validate()?;
        let n = input.len();
        let fs = input.sampling_rate_hz;
        let kin = input.kinematics();
        if !(kin.f_s.is_finite() && kin.f_s > 0.0) {
            return Err(Error::input(
                "sun_angle",
                "the sun must turn during the record (mean speed > 0)",
            ));
        }
        let (zs, zr, zp, np) = (
            input.sun_teeth,
            input.ring_teeth,
            input.planet_teeth,
            input.planets,
        );
        let same_layout = |k: &TemplateKey| {
            k.names == input.channel_names
                && k.units == input.units
                && k.teeth == (zs, zr, zp)
                && k.planets == np
        };
        let mut out = match &self.template {
            Some((k, groups)) if same_layout(k) => Out {
                naming: false,
                groups: groups.clone(),
            },
            _ => Out {
                naming: true,
                groups: GROUP_NAMES.iter().map(|g| FeatureGroup::empty(g)).collect(),
            },
        };
        for g in &mut out.groups {
            g.values.reserve(g.names.len());
        }

        // Angle-domain plans, common to every channel.
        let ratio_p = zs as f64 / zp as f64;
        let (ca, sa) = (input.carrier_angle, input.sun_angle);
        let ppr = self.config.tsa_points_per_rev;
        self.resamplers[0].build(n, |i| sa[i] - ca[i], ppr);
        self.resamplers[1].build(n, |i| ratio_p * (sa[i] - ca[i]), ppr);
        self.resamplers[2].build(n, |i| ca[i], ppr);
        for (d, dom) in Domain::ALL.iter().enumerate() {
            let r = &self.resamplers[d];
            let dn = dom.name();
            out.push(G_ANGLE, r.points_per_rev() as f64, || {
                meta(
                    format!("{dn}.points_per_rev"),
                    "1",
                    "P = smallest 2^a 3^b ≥ samples per revolution (or as configured)".into(),
                    "gearsynth::features::tsa",
                )
            });
            out.push(G_ANGLE, r.revolutions() as f64, || {
                meta(
                    format!("{dn}.revolutions"),
                    "1",
                    "R = whole revolutions averaged".into(),
                    "gearsynth::features::tsa",
                )
            });
        }
        let sets: Vec<_> = Domain::ALL
            .iter()
            .zip(&self.resamplers)
            .map(|(&d, r)| {
                order_sets(
                    d,
                    zs,
                    zr,
                    zp,
                    np,
                    (r.points_per_rev() / 2).saturating_sub(1),
                )
            })
            .collect();

        let baseline_idx = match baseline {
            Some(b) => Some(self.check_baseline(b, &out, input)?),
            None => None,
        };

        let cfg = self.config.clone();
        let f_m = kin.f_m;
        let families = [
            ("fe", kin.f_e, "f_e"),
            ("fdp", kin.f_dp, "f_dp"),
            ("fc", kin.f_c, "f_c"),
        ];
        let env_targets = [
            ("f_ds", kin.f_ds),
            ("2f_ds", 2.0 * kin.f_ds),
            ("f_dp", kin.f_dp),
            ("2f_dp", 2.0 * kin.f_dp),
            ("f_e", kin.f_e),
            ("2f_e", 2.0 * kin.f_e),
            ("f_c", kin.f_c),
            ("2f_c", 2.0 * kin.f_c),
        ];
        let env_max = env_targets.iter().map(|t| t.1).fold(0.0, f64::max);

        let kinds = 1 + np;
        self.averages
            .resize_with(input.channels.len() * kinds, Vec::new);
        self.averages.truncate(input.channels.len() * kinds);

        // TSAs of every channel, one pass over each domain's plan.
        let mut tsa_ok = [false; 3];
        for (d, ok) in tsa_ok.iter_mut().enumerate() {
            *ok = self.resamplers[d].average_all(
                input.channels,
                &mut self.tsa_bufs[d],
                &mut self.tsa_scratch,
            );
        }

        for (c, x) in input.channels.iter().enumerate() {
            let ch = input.channel_names[c].as_str();
            let unit = input.units[c].as_str();
            // --- time statistics (Eqs. 22–24)
            let ts = time_stats(x);
            if !ts.mean.is_finite() || !ts.peak_to_peak.is_finite() {
                return Err(Error::input(
                    format!("channels[{c}]"),
                    "samples must be finite",
                ));
            }
            let tv = ts.to_array();
            for (s, &v) in tv.iter().enumerate() {
                let dimensional = s <= 3;
                out.push(G_TIME, v, || {
                    meta(
                        format!("{ch}.{}", TIME_STAT_NAMES[s]),
                        if dimensional { unit } else { "1" },
                        TIME_STAT_FORMULAS[s].into(),
                        TIME_STAT_REFERENCE,
                    )
                });
            }
            // --- Eq. 25
            for &s in &SEVERITY_STATS {
                let r = match (&baseline_idx, baseline) {
                    (Some(_), Some(b)) => relative_severity(
                        tv[s],
                        b.time.values[c * TIME_STAT_NAMES.len() + s] as f64,
                    ),
                    _ => f64::NAN,
                };
                out.push(G_SEV, r, || {
                    meta(
                        format!("{ch}.{}.relative_severity", TIME_STAT_NAMES[s]),
                        "1",
                        format!(
                            "R = (X − X0)/X0, X = {} of this sample, X0 = same of the healthy baseline (Eq. 25 as a fraction; ×100 for %); NaN without baseline",
                            TIME_STAT_NAMES[s]
                        ),
                        REF_SEVERITY,
                    )
                });
            }

            // --- spectrum
            self.channel_spectrum(x, ts.mean, fs);
            let spec = &self.amp;
            for k in 1..=cfg.mesh_harmonics {
                out.push(G_SPEC, mesh_harmonic(spec, f_m, k), || {
                    meta(
                        format!("{ch}.mesh_h{k}"),
                        unit,
                        format!("A({k} f_m), Hann amplitude spectrum, NaN above Nyquist"),
                        REF_SPECTRUM,
                    )
                });
            }
            for k in 1..=cfg.mesh_harmonics {
                let (lo, hi) = surviving_orders_around(k, zr, np);
                let a_lo = carrier_order_amplitude(spec, lo as f64, kin.f_c);
                let a_hi = carrier_order_amplitude(spec, hi as f64, kin.f_c);
                out.push(G_SPEC, a_lo, || {
                    meta(
                        format!("{ch}.planet_pass_lo_h{k}"),
                        unit,
                        format!("A({lo} f_c): largest carrier order o ≤ {k}·Z_r with o ≡ 0 (mod N={np})"),
                        REF_PLANET_PASS,
                    )
                });
                out.push(G_SPEC, a_hi, || {
                    meta(
                        format!("{ch}.planet_pass_hi_h{k}"),
                        unit,
                        format!("A({hi} f_c): smallest carrier order o ≥ {k}·Z_r with o ≡ 0 (mod N={np})"),
                        REF_PLANET_PASS,
                    )
                });
            }
            // --- sidebands
            for &(fam, f, fname) in &families {
                for k in 1..=cfg.sideband_harmonics {
                    for nn in 1..=cfg.sideband_orders {
                        let (lo, hi) = sideband_pair(spec, f_m, k, f, nn);
                        out.push(G_SB, lo, || {
                            meta(
                                format!("{ch}.h{k}.{fam}.lower{nn}"),
                                unit,
                                format!("A({k} f_m − {nn} {fname})"),
                                REF_SIDEBAND,
                            )
                        });
                        out.push(G_SB, hi, || {
                            meta(
                                format!("{ch}.h{k}.{fam}.upper{nn}"),
                                unit,
                                format!("A({k} f_m + {nn} {fname})"),
                                REF_SIDEBAND,
                            )
                        });
                    }
                }
                out.push(G_SB, sideband_level_factor(spec, f_m, f, ts.rms), || {
                    meta(
                        format!("{ch}.{fam}.slf"),
                        "1",
                        format!("SLF = (A(f_m − {fname}) + A(f_m + {fname})) / σ_x"),
                        REF_SIDEBAND,
                    )
                });
                out.push(G_SB, sideband_index(spec, f_m, f), || {
                    meta(
                        format!("{ch}.{fam}.sideband_index"),
                        unit,
                        format!("SI = (A(f_m − {fname}) + A(f_m + {fname})) / 2"),
                        REF_SIDEBAND,
                    )
                });
                let ser = sideband_energy_ratio(spec, f_m, cfg.mesh_harmonics, f, cfg.ser_orders);
                let (kh, ns) = (cfg.mesh_harmonics, cfg.ser_orders);
                out.push(G_SB, ser, || {
                    meta(
                        format!("{ch}.{fam}.ser"),
                        "1",
                        format!("SER = Σ_{{k≤{kh}}} Σ_{{n≤{ns}}} [A²(k f_m − n {fname}) + A²(k f_m + n {fname})] / Σ_{{k≤{kh}}} A²(k f_m)"),
                        REF_SIDEBAND,
                    )
                });
            }

            // --- band energies (octaves): where the structural path puts the crack
            let mut bands_now = [f64::NAN; OCTAVE_CENTRES_HZ.len()];
            for (o_idx, &fc) in OCTAVE_CENTRES_HZ.iter().enumerate() {
                let fcf = fc as f64;
                let (lo, hi) = (
                    fcf / std::f64::consts::SQRT_2,
                    fcf * std::f64::consts::SQRT_2,
                );
                let band = band_rms(&self.amp, lo, hi, 0.5 * fs);
                bands_now[o_idx] = band;
                out.push(G_SPEC, band, || {
                    meta(
                        format!("{ch}.band_rms.oct{fc}"),
                        unit,
                        format!("RMS in the octave [{lo:.1}, {hi:.1}] Hz (cut at Nyquist) = √(Σ_k A_k²/2 / 1.5) over the Hann amplitude spectrum (1.5 = Hann ENBW in bins); NaN when the octave starts above Nyquist"),
                        REF_BAND,
                    )
                });
            }

            // --- Eq. 25 applied to the octave bands: the change of each band's RMS against the
            // healthy baseline of the same unit and operating condition
            for (o, &fc) in OCTAVE_CENTRES_HZ.iter().enumerate() {
                let r = match &baseline_idx {
                    Some(idx) => {
                        relative_severity(bands_now[o], idx.bands[c * OCTAVE_CENTRES_HZ.len() + o])
                    }
                    None => f64::NAN,
                };
                out.push(G_SEV, r, || {
                    meta(
                        format!("{ch}.band_rms.oct{fc}.relative_severity"),
                        "1",
                        format!(
                            "R = (X − X0)/X0, X = band_rms.oct{fc} of this sample, X0 = same of the healthy baseline (Eq. 25 applied to an octave band); NaN without baseline or above Nyquist"
                        ),
                        REF_SEVERITY_BAND,
                    )
                });
            }

            // --- envelope: around f_m, then the structural band
            // (Not for a baseline, which keeps no envelope feature: NaN there.)
            let env_ok = !self.baseline_only;
            let band = envelope_band(f_m, cfg.envelope_half_band, fs);
            if env_ok {
                self.envelope_spectrum_from_spec(n, fs, band, env_max);
            }
            let b = cfg.envelope_half_band;
            for &(tname, f) in &env_targets {
                let v = if env_ok {
                    self.env_amp.amplitude_at(f)
                } else {
                    f64::NAN
                };
                out.push(G_ENV, v, || {
                    meta(
                        format!("{ch}.env.{tname}"),
                        unit,
                        format!("A_env({tname}): Hann amplitude spectrum of |x_a|, x_a = analytic signal of x band-passed to f_m(1 ± {b})"),
                        REF_ENVELOPE,
                    )
                });
            }
            let hf = structural_band(f_m, cfg.envelope_hf_from_mesh_orders, fs);
            let hf_ok = hf.1 > hf.0 && env_ok;
            if hf_ok {
                self.envelope_spectrum_from_spec(n, fs, hf, env_max);
            }
            let o = cfg.envelope_hf_from_mesh_orders;
            for &(tname, f) in &env_targets {
                let v = if hf_ok {
                    self.env_amp.amplitude_at(f)
                } else {
                    f64::NAN
                };
                out.push(G_ENV, v, || {
                    meta(
                        format!("{ch}.envhf.{tname}"),
                        unit,
                        format!("A_env({tname}) of x band-passed to [{o} f_m, 0.4 f_s] (the housing resonances that crack impulses ring; NaN when empty): Hann amplitude spectrum of |x_a|"),
                        REF_ENVELOPE_HF,
                    )
                });
            }

            // --- angle domain
            for (d, dom) in Domain::ALL.iter().enumerate() {
                let p = self.resamplers[d].points_per_rev();
                let ind = if tsa_ok[d] {
                    let reference = baseline_idx.as_ref().map(|idx| idx.angle[c * 3 + d]);
                    self.indicators.analyze(
                        &self.tsa_bufs[d][c * p..(c + 1) * p],
                        dom.mesh_order(zs, zr, zp),
                        &sets[d],
                        reference,
                    )
                } else {
                    AngleIndicators::NAN
                };
                let dn = dom.name();
                let r = match &baseline_idx {
                    Some(idx) => relative_severity(ind.residual_variance, idx.angle[c * 3 + d].0),
                    None => f64::NAN,
                };
                out.push(G_SEV, r, || {
                    meta(
                        format!("{ch}.{dn}.residual_variance.relative_severity"),
                        "1",
                        format!(
                            "R = (m2(r) − m2_0(r))/m2_0(r), r = residual of the TSA over the {dn} angle, m2_0 = same of the healthy baseline (Eq. 25 applied to the NA4 reference variance); NaN without baseline"
                        ),
                        REF_SEVERITY_BAND,
                    )
                });
                for (i, &v) in ind.to_array().iter().enumerate() {
                    out.push(G_ANGLE, v, || Meta {
                        name: format!("{ch}.{dn}.{}", INDICATOR_NAMES[i]),
                        unit: indicator_unit(i, unit),
                        formula: format!("{} [TSA over the {dn} angle]", INDICATOR_FORMULAS[i]),
                        reference: indicators::INDICATOR_REFERENCE,
                    });
                }
            }

            // --- McFadden's windowed sun average (channels with a fixed mount angle)
            let windows = input
                .sensor_angles
                .get(c)
                .copied()
                .flatten()
                .map(|theta_k| tsa::PlanetWindows::new(x, input.carrier_angle, theta_k, np));
            let sun_order = Domain::SunRelative.mesh_order(zs, zr, zp);
            let (wind, coverage) = match &windows {
                Some(win) if tsa_ok[0] => self.windowed_indicators(win, None, sun_order, &sets[0]),
                _ => (AngleIndicators::NAN, f64::NAN),
            };
            self.keep_average(c * kinds, coverage);
            self.push_windowed(&mut out, ch, unit, "sun_windowed", wind, coverage);
            let d = self.baseline_difference(c * kinds, baseline);
            push_baseline_difference(&mut out, ch, "sun_windowed", d);
            // --- McFadden's windowed average of each planet
            let planet_order = Domain::PlanetSpin.mesh_order(zs, zr, zp);
            for k in 0..np {
                let (wind, coverage) = match &windows {
                    Some(win) if tsa_ok[1] => {
                        self.windowed_indicators(win, Some(k), planet_order, &sets[1])
                    }
                    _ => (AngleIndicators::NAN, f64::NAN),
                };
                let dn = format!("planet{}_windowed", k + 1);
                self.keep_average(c * kinds + 1 + k, coverage);
                self.push_windowed(&mut out, ch, unit, &dn, wind, coverage);
                let d = self.baseline_difference(c * kinds + 1 + k, baseline);
                push_baseline_difference(&mut out, ch, &dn, d);
            }
        }

        if out.naming {
            let template: Vec<FeatureGroup> = out
                .groups
                .iter()
                .map(|g| FeatureGroup {
                    values: Vec::new(),
                    ..g.clone()
                })
                .collect();
            let key = TemplateKey {
                names: input.channel_names.to_vec(),
                units: input.units.to_vec(),
                teeth: (zs, zr, zp),
                planets: np,
            };
            self.template = Some((key, template));
        }
        debug_assert!(out.groups.iter().all(|g| g.values.len() == g.names.len()));
        Ok(out.groups)
    }

    /// Indicators and coverage of a windowed average: the sun's (`planet = None`, on the sun
    /// plan) or one planet's (on the planet plan); NaN indicators below
    /// [`MIN_WINDOWED_COVERAGE`], NaN coverage without a whole revolution.
    fn windowed_indicators(
        &mut self,
        win: &tsa::PlanetWindows,
        planet: Option<usize>,
        mesh_order: usize,
        sets: &tsa::OrderSets,
    ) -> (AngleIndicators, f64) {
        let cov = match planet {
            None => tsa::windowed_sun_average(
                &self.resamplers[0],
                win,
                &mut self.real,
                &mut self.win_buf,
            ),
            Some(k) => tsa::windowed_planet_average(
                &self.resamplers[1],
                win,
                k,
                &mut self.real,
                &mut self.win_buf,
            ),
        };
        match cov {
            Some(cov) if cov >= MIN_WINDOWED_COVERAGE => (
                self.indicators
                    .analyze(&self.win_buf, mesh_order, sets, None),
                cov,
            ),
            Some(cov) => (AngleIndicators::NAN, cov),
            None => (AngleIndicators::NAN, f64::NAN),
        }
    }

    /// Keep the windowed average just formed in `win_buf` as average `slot` (for
    /// [`FeatureEngine::baseline`]); an average below [`MIN_WINDOWED_COVERAGE`] or without a
    /// whole revolution is kept as empty.
    fn keep_average(&mut self, slot: usize, coverage: f64) {
        let dst = &mut self.averages[slot];
        dst.clear();
        if coverage >= MIN_WINDOWED_COVERAGE {
            dst.extend_from_slice(&self.win_buf);
        }
    }

    /// D = RMS(a − a₀) / RMS(a₀ − mean a₀) of average `slot` against the baseline's same
    /// average (a, a₀ on the same angle grid: the baseline is the same unit at the same
    /// operating condition, so both runs share the rigid-body angles); NaN without a baseline
    /// average of the same length.
    fn baseline_difference(&self, slot: usize, baseline: Option<&Baseline>) -> f64 {
        let a = &self.averages[slot];
        let Some(a0) = baseline.and_then(|b| b.averages.get(slot)) else {
            return f64::NAN;
        };
        if a.is_empty() || a.len() != a0.len() {
            return f64::NAN;
        }
        let n = a0.len() as f64;
        let mean0 = a0.iter().sum::<f64>() / n;
        let (mut num, mut den) = (0.0, 0.0);
        for (x, x0) in a.iter().zip(a0) {
            num += (x - x0) * (x - x0);
            den += (x0 - mean0) * (x0 - mean0);
        }
        if den > 0.0 {
            (num / den).sqrt()
        } else {
            f64::NAN
        }
    }

    /// Push a windowed average's coverage and indicators (`<ch>.<dn>.*`).
    fn push_windowed(
        &self,
        out: &mut Out,
        ch: &str,
        unit: &str,
        dn: &str,
        wind: AngleIndicators,
        coverage: f64,
    ) {
        out.push(G_ANGLE, coverage, || Meta {
            name: format!("{ch}.{dn}.coverage"),
            unit: "1".to_string(),
            formula: "min_j D_j / mean_j D_j, D the window-weight average (TSA of the planet \
                      windows): how evenly the planet passes covered the average's angle \
                      (indicators NaN below 0.1; NaN for a channel without a mount angle)"
                .to_string(),
            reference: REF_MCFADDEN,
        });
        for (i, &v) in wind.to_array().iter().enumerate() {
            out.push(G_ANGLE, v, || Meta {
                name: format!("{ch}.{dn}.{}", INDICATOR_NAMES[i]),
                unit: indicator_unit(i, unit),
                formula: format!(
                    "{} [McFadden windowed average ({dn}): Hann windows of width 4π/N around \
                     each planet pass; self-normalised, no baseline]",
                    INDICATOR_FORMULAS[i]
                ),
                reference: REF_MCFADDEN,
            });
        }
    }

    /// Check that a baseline matches this sample's layout; return its (m2_0(r), m2_0(e)) per
    /// channel × domain and its octave band RMS per channel × octave.
    fn check_baseline(
        &mut self,
        b: &Baseline,
        out: &Out,
        input: &FeatureInput,
    ) -> Result<BaselineRefs> {
        let nch = input.channels.len();
        let time_ok = b.time.values.len() == nch * TIME_STAT_NAMES.len()
            && (0..nch).all(|c| {
                b.time.names[c * TIME_STAT_NAMES.len()]
                    == format!("{}.{}", input.channel_names[c], TIME_STAT_NAMES[0])
            });
        if !time_ok {
            return Err(Error::input(
                "baseline",
                "the healthy features were computed for a different channel set",
            ));
        }
        let _ = out;
        let mut idx = Vec::with_capacity(nch * 3);
        for ch in input.channel_names {
            for dom in Domain::ALL {
                let dn = dom.name();
                let r = b.angle.get(&format!("{ch}.{dn}.residual_variance"));
                let e = b.angle.get(&format!("{ch}.{dn}.envelope_variance"));
                match (r, e) {
                    (Some(r), Some(e)) => idx.push((r as f64, e as f64)),
                    _ => {
                        return Err(Error::input(
                            "baseline",
                            format!(
                                "the healthy features lack {ch}.{dn} residual/envelope variances"
                            ),
                        ))
                    }
                }
            }
        }
        let mut bands = Vec::with_capacity(nch * OCTAVE_CENTRES_HZ.len());
        for ch in input.channel_names {
            for fc in OCTAVE_CENTRES_HZ {
                let name = format!("{ch}.band_rms.oct{fc}");
                match b.spectrum.get(&name) {
                    Some(v) => bands.push(v as f64),
                    None => {
                        return Err(Error::input(
                            "baseline",
                            format!("the healthy features lack {name}"),
                        ))
                    }
                }
            }
        }
        Ok(BaselineRefs { angle: idx, bands })
    }
}

/// Push `<ch>.<dn>.baseline_difference` into the `severity` group.
fn push_baseline_difference(out: &mut Out, ch: &str, dn: &str, d: f64) {
    out.push(G_SEV, d, || {
        meta(
            format!("{ch}.{dn}.baseline_difference"),
            "1",
            format!(
                "D = RMS(a − a0) / RMS(a0 − mean a0), a = McFadden windowed average ({dn}) of this sample, a0 = same of the healthy baseline on the same angle grid; NaN without baseline or below coverage 0.1"
            ),
            REF_BASELINE_DIFFERENCE,
        )
    });
}

/// What a sample reads from its [`Baseline`]: (m2_0(r), m2_0(e)) per channel × angle domain
/// (NA4, NB4) and the octave band RMS per channel × octave (their Eq. 25 change).
struct BaselineRefs {
    angle: Vec<(f64, f64)>,
    bands: Vec<f64>,
}

/// Carrier and sun angles on the channel grid, borrowed or interpolated.
type AnglePair<'a> = (Cow<'a, [f64]>, Cow<'a, [f64]>);

/// Angles of a simulation on the channel time grid (sample i at t = i / fs from the start of
/// the simulation output), by linear interpolation; borrowed when the grids coincide.
fn aligned_angles(sim: &SimResult, fs: f64, n: usize) -> Result<AnglePair<'_>> {
    let m = sim.len();
    if sim.carrier_angle.len() != m || sim.sun_angle.len() != m {
        return Err(Error::input(
            "sim.carrier_angle",
            format!(
                "the simulation must hold one carrier and one sun angle per sample ({m}), got {} and {}",
                sim.carrier_angle.len(),
                sim.sun_angle.len()
            ),
        ));
    }
    if (fs - sim.sampling_rate_hz).abs() <= 1e-9 * fs && n <= m {
        return Ok((
            Cow::Borrowed(&sim.carrier_angle[..n]),
            Cow::Borrowed(&sim.sun_angle[..n]),
        ));
    }
    let ratio = sim.sampling_rate_hz / fs;
    let last = (n.saturating_sub(1)) as f64 * ratio;
    if m < 2 || last > (m - 1) as f64 + 1e-9 {
        return Err(Error::input(
            "channels",
            format!(
                "{n} samples at {fs} Hz outlast the simulation ({m} samples at {} Hz)",
                sim.sampling_rate_hz
            ),
        ));
    }
    let interp = |a: &[f64], t: f64| {
        let i = (t.floor() as usize).min(m - 2);
        let f = t - i as f64;
        a[i] + f * (a[i + 1] - a[i])
    };
    let ca = (0..n)
        .map(|i| interp(&sim.carrier_angle, i as f64 * ratio))
        .collect();
    let sa = (0..n)
        .map(|i| interp(&sim.sun_angle, i as f64 * ratio))
        .collect();
    Ok((Cow::Owned(ca), Cow::Owned(sa)))
}

/// Features from sensor channels given as slices plus the simulation that produced them
/// (angles, sampled on the channel grid or interpolated onto it) and its gearbox (teeth,
/// Unit of angle-domain indicator `i` (order of `INDICATOR_NAMES`) of a channel in `unit`: the
/// residual and envelope variances (7, 8) are in unit², the other indicators are ratios.
fn indicator_unit(i: usize, unit: &str) -> String {
    if i >= 7 {
        format!("({unit})^2")
    } else {
        "1".to_string()
    }
}

/// planets), on a given engine.
#[allow(clippy::too_many_arguments)]
pub fn compute_parts_with(
    engine: &mut FeatureEngine,
    sampling_rate_hz: f64,
    channel_names: &[String],
    units: &[String],
    channels: &[Vec<f32>],
    sensor_angles: &[Option<f64>],
    sim: &SimResult,
    gb: &Gearbox,
    baseline: Option<&Baseline>,
) -> Result<Vec<FeatureGroup>> {
    let parts = Parts {
        sampling_rate_hz,
        channel_names,
        units,
        channels,
        sensor_angles,
    };
    with_input(&parts, sim, gb, |input| engine.compute(input, baseline))
}

/// The sensor side of a [`FeatureInput`]: a measurement's rate, names, units, channels and
/// sensor angles.
struct Parts<'a> {
    sampling_rate_hz: f64,
    channel_names: &'a [String],
    units: &'a [String],
    channels: &'a [Vec<f32>],
    sensor_angles: &'a [Option<f64>],
}

impl<'a> Parts<'a> {
    fn of(meas: &'a Measurement) -> Self {
        Self {
            sampling_rate_hz: meas.sampling_rate_hz,
            channel_names: &meas.channel_names,
            units: &meas.units,
            channels: &meas.channels,
            sensor_angles: &meas.sensor_angles,
        }
    }
}

/// Run `f` on the [`FeatureInput`] of `parts`, with the carrier and sun angles of `sim` on the
/// measurement's samples and the teeth and planets of `gb`.
fn with_input<T>(
    parts: &Parts<'_>,
    sim: &SimResult,
    gb: &Gearbox,
    f: impl FnOnce(&FeatureInput) -> Result<T>,
) -> Result<T> {
    check_range("sampling_rate_hz", parts.sampling_rate_hz, 1.0, 1e7, "Hz")?;
    let n = parts.channels.first().map_or(0, |c| c.len());
    let (ca, sa) = aligned_angles(sim, parts.sampling_rate_hz, n)?;
    let input = FeatureInput {
        sampling_rate_hz: parts.sampling_rate_hz,
        channel_names: parts.channel_names,
        units: parts.units,
        channels: parts.channels,
        carrier_angle: &ca,
        sun_angle: &sa,
        planets: gb.planets,
        sensor_angles: parts.sensor_angles,
        sun_teeth: gb.sun.teeth,
        ring_teeth: gb.ring.teeth,
        planet_teeth: gb.planet.teeth,
    };
    f(&input)
}

/// One-shot feature computation from plain slices (see [`compute_parts_with`]) on a fresh
/// engine with the default configuration.
pub fn compute_parts(
    sampling_rate_hz: f64,
    channel_names: &[String],
    units: &[String],
    channels: &[Vec<f32>],
    sim: &SimResult,
    gb: &Gearbox,
    baseline: Option<&Baseline>,
) -> Result<Vec<FeatureGroup>> {
    let mut engine = FeatureEngine::new(FeatureConfig::default())?;
    compute_parts_with(
        &mut engine,
        sampling_rate_hz,
        channel_names,
        units,
        channels,
        &[],
        sim,
        gb,
        baseline,
    )
}

/// All feature groups of one measured sample on a given engine (see [`compute`]).
pub fn compute_with(
    engine: &mut FeatureEngine,
    meas: &Measurement,
    sim: &SimResult,
    gb: &Gearbox,
    baseline: Option<&Baseline>,
) -> Result<Vec<FeatureGroup>> {
    with_input(&Parts::of(meas), sim, gb, |input| {
        engine.compute(input, baseline)
    })
}

thread_local! {
    static ENGINE: RefCell<Option<FeatureEngine>> = const { RefCell::new(None) };
}

/// All feature groups of one measured sample (the pipeline contract): the sensor channels of
/// `meas`, synchronised with the exact carrier and sun angles of `sim` (sample i of the
/// measurement at t = i / f_s of the simulation output; interpolated when the rates differ),
/// the teeth and planets of `gb`, and the optional healthy [`Baseline`] (Eq. 25, NA4, NB4).
/// The tachometer channel is not used: the model's angles are exact.
///
/// Uses one [`FeatureEngine`] with the default [`FeatureConfig`] per thread, kept between
/// calls, so FFT plans, work buffers and the feature schema are made once per thread and
/// record layout (rayon workers each get their own). Groups: `time`, `severity`, `spectrum`,
/// `sidebands`, `envelope`, `angle` (module doc); each holds one row for this sample.
pub fn compute(
    meas: &Measurement,
    sim: &SimResult,
    gb: &Gearbox,
    baseline: Option<&Baseline>,
) -> Result<Vec<FeatureGroup>> {
    with_engine(|engine| compute_with(engine, meas, sim, gb, baseline))
}

/// The healthy [`Baseline`] of a measured healthy sample (its features computed without a
/// baseline, and its windowed averages), on the same engine as [`compute`]; by
/// [`FeatureEngine::compute_baseline`], so without the envelope spectra that no baseline keeps
/// (the same baseline as from the full features).
pub fn baseline(meas: &Measurement, sim: &SimResult, gb: &Gearbox) -> Result<Baseline> {
    with_engine(|engine| {
        with_input(&Parts::of(meas), sim, gb, |input| {
            engine.compute_baseline(input)
        })
    })
}

/// Run `f` on this thread's default-configured engine.
fn with_engine<T>(f: impl FnOnce(&mut FeatureEngine) -> Result<T>) -> Result<T> {
    ENGINE.with(|cell| {
        let mut slot = cell.borrow_mut();
        let engine = match slot.as_mut() {
            Some(e) => e,
            None => slot.insert(FeatureEngine::new(FeatureConfig::default())?),
        };
        f(engine)
    })
}
