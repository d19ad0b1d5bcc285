//! Dataset recipes (TOML): what to sample, how many runs, how to cut and split them.
//!
//! Sections: `[gearbox]` (the nominal gearbox, [`GearboxSection`]), `[units]` (unit-to-unit
//! spread), `[faults]`, `[operating]`, `[sensors]` (passed through to the sensor stage),
//! `[signal]`, `[dataset]`, `[splits]`. Unknown keys are refused everywhere except inside
//! `[sensors]`, which the sensor stage validates. Every key has a documented default except
//! `[gearbox]` and `[dataset].runs`/`samples`.
//!
//! Sampling ([`Recipe::sample_run`]): run `r` draws from its own ChaCha8 stream
//! ([`crate::sampling::run_rng`]) in this fixed order: noise seed, healthy?, location, planet,
//! tooth, q0, wc, q2, angle, speed profile, speed, torque, ramp delta, speed fluctuation
//! amplitude and frequency, torque fluctuation amplitude and frequency. Every draw is made even
//! when unused (a healthy run still draws crack sizes), so changing the healthy fraction never
//! shifts the operating conditions of a run. The gearbox unit of run `r` is `r mod units.count`
//! (balanced), and unit `u`'s spread factors come from stream `UNIT_STREAM_BASE + u`.

use std::path::Path;
use std::sync::Arc;

use rand::Rng;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::config::string_choice;
use crate::config::{
    Crack, CrackSite, Fault, Gearbox, GearboxSection, IntegratorKind, Operating, OperatingSection,
    Simulation, SimulationSection, SpeedProfileKind,
};
use crate::dataset::balance::BalancePlan;
use crate::dataset::schema::{LabelSchema, SeverityClass};
use crate::error::{check_range, Error, InputError, Result};
use crate::sampling::{
    choose_weighted, run_rng, stream_rng, Dist, SEVERITY_STREAM_BASE, UNIT_STREAM_BASE,
};
use crate::stiffness;

fn zero() -> f64 {
    0.0
}
fn default_units() -> usize {
    1
}
fn default_truncate() -> f64 {
    2.0
}

/// `[units]`: physical gearbox units and their spread around the nominal `[gearbox]`.
///
/// Unit `u` multiplies the transmission-error amplitude, each bearing stiffness (sun, ring,
/// planet, carrier, independently) and the damping ratio by `1 + rel_sd · z`, z ~ N(0, 1)
/// truncated to ±`truncate_sd`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitsSection {
    /// Number of units. Default 1.
    #[serde(default = "default_units")]
    pub count: usize,
    /// Relative sd of the transmission-error amplitude. Default 0.
    #[serde(default = "zero")]
    pub transmission_error_rel_sd: f64,
    /// Relative sd of each bearing stiffness. Default 0.
    #[serde(default = "zero")]
    pub bearing_stiffness_rel_sd: f64,
    /// Relative sd of the damping ratio. Default 0.
    #[serde(default = "zero")]
    pub damping_ratio_rel_sd: f64,
    /// Manufacturing errors: sd of each planet pin's tangential and radial position error
    /// (µm), added to the gearbox's own. Default 0.
    #[serde(default = "zero")]
    pub planet_position_error_sd_um: f64,
    /// Manufacturing errors: scale of the sun run-out (µm): amplitude sd·|z| added to the
    /// gearbox's own, direction uniform. Default 0.
    #[serde(default = "zero")]
    pub sun_runout_sd_um: f64,
    /// Truncation of z in standard deviations. Default 2.
    #[serde(default = "default_truncate")]
    pub truncate_sd: f64,
}

impl Default for UnitsSection {
    fn default() -> Self {
        Self {
            count: 1,
            transmission_error_rel_sd: 0.0,
            bearing_stiffness_rel_sd: 0.0,
            damping_ratio_rel_sd: 0.0,
            planet_position_error_sd_um: 0.0,
            sun_runout_sd_um: 0.0,
            truncate_sd: 2.0,
        }
    }
}

/// Relative weights of the fault locations (of faulted runs). Without the table: sun 1,
/// planet 1. A table weighs only what it names, as `faults.severity_classes` does: a key it
/// leaves out is 0, so `{ planet = 1.0 }` means planet cracks only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocationWeights {
    /// Sun tooth. 0 when the table leaves it out.
    #[serde(default = "zero")]
    pub sun: f64,
    /// Planet tooth (all planets together; see `faults.planet_weights`). 0 when the table
    /// leaves it out.
    #[serde(default = "zero")]
    pub planet: f64,
    /// Ring tooth. Must be 0: ring cracks are not modelled. Default 0.
    #[serde(default = "zero")]
    pub ring: f64,
}

impl Default for LocationWeights {
    fn default() -> Self {
        Self {
            sun: 1.0,
            planet: 1.0,
            ring: 0.0,
        }
    }
}

/// Which tooth of the faulted gear is cracked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ToothRule {
    /// Uniform over the gear's teeth (default).
    #[default]
    Uniform,
    /// Always tooth 0 (the paper's single cracked tooth).
    Zero,
}

string_choice!(ToothRule, "faults.tooth_index", {
    "uniform" => ToothRule::Uniform,
    "zero" => ToothRule::Zero,
});

fn default_healthy() -> f64 {
    0.25
}
fn default_q0() -> Dist {
    Dist::Uniform { min: 0.1, max: 1.5 }
}
fn default_wc() -> Dist {
    Dist::Choice {
        values: vec![0.5, 1.0],
        weights: None,
    }
}
fn default_angle() -> Dist {
    Dist::fixed(60.0)
}

/// `[faults]`: fault prevalence, location and crack-size distributions.
///
/// Crack sizes follow Chen & Shao (2013) Eqs. 18–19: when a drawn `wc_ratio` is below 1, q2 is
/// set to 0 (Eq. 18 has no q2); otherwise q2 is the drawn value, which must not exceed q0 (see
/// `q2_rule`). A drawn crack that would go through its tooth is refused by
/// [`Recipe::sample_run`] with the recipe fields and the run named; `generate` draws every run
/// before it simulates any.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultsSection {
    /// Fraction of healthy runs in [0, 1]. Default 0.25.
    #[serde(default = "default_healthy")]
    pub healthy_fraction: f64,
    /// Location weights. Default (no table) sun 1, planet 1, ring 0.
    #[serde(default)]
    pub location_weights: LocationWeights,
    /// Relative weights of the planets for planet faults, one per planet. Default equal.
    #[serde(default)]
    pub planet_weights: Option<Vec<f64>>,
    /// Tooth index rule: "uniform" (default) or "zero".
    #[serde(default)]
    pub tooth_index: ToothRule,
    /// Crack depth q0 (mm), every value in (0, 100]. Default uniform [0.1, 1.5].
    #[serde(default = "default_q0")]
    pub q0_mm: Dist,
    /// Cracked width fraction Wc/W, every value in (0, 1]. Default choice [0.5, 1.0].
    #[serde(default = "default_wc")]
    pub wc_ratio: Dist,
    /// Depth at x = 0 when Wc = W (mm), in [0, 100], at most q0 (Eq. 19). Default 0.
    #[serde(default = "zero_dist")]
    pub q2_mm: Dist,
    /// What to do when a q2_mm draw can exceed the q0_mm draw of the same run: `"refuse"`
    /// (default: the recipe is refused unless every q2_mm value is ≤ every q0_mm value) or
    /// `"clip_to_q0"` (q2 = min(q2 draw, q0), stored as clipped in `/labels/q2_mm`).
    #[serde(default)]
    pub q2_rule: Q2Rule,
    /// Crack inclination (deg), in [0, 89]. Default 60 (Table 1).
    #[serde(default = "default_angle")]
    pub angle_deg: Dist,
    /// Severity by design: target weights of the severity classes among the faulted runs
    /// ([`SeverityWeights`]). Default none: the crack distributions alone set the classes.
    #[serde(default)]
    pub severity_classes: Option<SeverityWeights>,
    /// How runs get their class: `"independent"` (default: each run draws healthy, location
    /// and severity class from its own stream, shares hold in expectation) or `"exact"` (a
    /// plan fixed before the runs makes the class counts exact overall, per unit and per
    /// speed stratum: [`crate::dataset::balance`]).
    #[serde(default)]
    pub balance: Balance,
}

/// `faults.balance`: independent draws per run, or an exact plan
/// ([`crate::dataset::balance::BalancePlan`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Balance {
    /// Each run draws its class independently (default).
    #[default]
    Independent,
    /// Class counts exact by a seeded plan.
    Exact,
}

/// `faults.severity_classes`: relative weights of `incipient`, `moderate` and `severe`
/// (labels/schema.toml bins) among the faulted runs; a class left out weighs 0.
///
/// Method (rejection through the stiffness tables): a faulted run draws its target class from
/// these weights (its own random stream, so a recipe without the table draws exactly as
/// before), keeps its fault location and tooth, and keeps its crack (q0_mm, wc_ratio, q2_mm,
/// angle_deg) if its severity s = 1 − K_min,cracked/K_min,healthy falls in the class's bin;
/// otherwise it redraws the four crack parameters from their distributions until one does, at
/// most [`SEVERITY_MAX_DRAWS`] times (then the recipe is refused, naming the class and the
/// run). A draw whose crack would go through its tooth counts as rejected too (without
/// `severity_classes` such a draw refuses the recipe). The result is the crack distributions conditioned on the class, mixed with the
/// target weights, so each faulted run's class is the target class exactly and the class
/// shares over the runs are the weights in expectation. Each draw costs one stiffness table of
/// the new crack (≈ 3 ms).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SeverityWeights {
    /// Weight of `incipient` (≥ 0). Default 0.
    #[serde(default)]
    pub incipient: f64,
    /// Weight of `moderate` (≥ 0). Default 0.
    #[serde(default)]
    pub moderate: f64,
    /// Weight of `severe` (≥ 0). Default 0.
    #[serde(default)]
    pub severe: f64,
}

/// Most crack draws per run for [`SeverityWeights`] (a class that takes more is refused: its
/// probability under the crack distributions is below ≈ 1/100).
pub const SEVERITY_MAX_DRAWS: usize = 500;

/// `faults.q2_rule`: how a q2 draw above q0 is handled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Q2Rule {
    /// Refuse a recipe whose q2_mm can exceed its q0_mm (default).
    #[default]
    Refuse,
    /// Clip q2 to the run's q0.
    ClipToQ0,
}

string_choice!(Q2Rule, "faults.q2_rule", {
    "refuse" => Q2Rule::Refuse,
    "clip_to_q0" => Q2Rule::ClipToQ0,
});

fn zero_dist() -> Dist {
    Dist::fixed(0.0)
}

impl Default for FaultsSection {
    fn default() -> Self {
        Self {
            healthy_fraction: default_healthy(),
            location_weights: LocationWeights::default(),
            planet_weights: None,
            tooth_index: ToothRule::Uniform,
            q0_mm: default_q0(),
            wc_ratio: default_wc(),
            q2_mm: zero_dist(),
            q2_rule: Q2Rule::Refuse,
            angle_deg: default_angle(),
            severity_classes: None,
            balance: Balance::Independent,
        }
    }
}

/// Relative weights of the speed profiles. Without the table: constant speed only. A table
/// weighs only what it names: a key it leaves out is 0, so `{ ramp = 1.0 }` means ramps only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileWeights {
    /// Constant speed. 0 when the table leaves it out.
    #[serde(default = "zero")]
    pub constant: f64,
    /// Linear ramp from speed_rpm to speed_rpm + ramp_delta_rpm. 0 when left out.
    #[serde(default = "zero")]
    pub ramp: f64,
    /// Sinusoidal fluctuation. 0 when left out.
    #[serde(default = "zero")]
    pub sinusoidal: f64,
}

impl Default for ProfileWeights {
    fn default() -> Self {
        Self {
            constant: 1.0,
            ramp: 0.0,
            sinusoidal: 0.0,
        }
    }
}

fn d1000() -> Dist {
    Dist::fixed(1000.0)
}
fn d300() -> Dist {
    Dist::fixed(300.0)
}

/// `[operating]`: distributions of the operating condition (sun input).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatingDists {
    /// Sun speed (rpm), in [1, 30000]. Default 1000.
    #[serde(default = "d1000")]
    pub speed_rpm: Dist,
    /// Mean sun torque (N·m), in [0, 1e6]. Default 300.
    #[serde(default = "d300")]
    pub torque_nm: Dist,
    /// Weights of the speed profiles. Default (no table) constant only.
    #[serde(default)]
    pub speed_profile_weights: ProfileWeights,
    /// Ramp: end speed minus start speed (rpm). Default 0.
    #[serde(default = "zero_dist")]
    pub ramp_delta_rpm: Dist,
    /// Sinusoidal: fluctuation amplitude (rpm), at most half the smallest speed. Default 0.
    #[serde(default = "zero_dist")]
    pub speed_fluctuation_rpm: Dist,
    /// Sinusoidal: fluctuation frequency (Hz), in [0, 1000]. Default 0.
    #[serde(default = "zero_dist")]
    pub speed_fluctuation_hz: Dist,
    /// Torque fluctuation amplitude (N·m), at most the smallest torque. Default 0.
    #[serde(default = "zero_dist")]
    pub torque_fluctuation_nm: Dist,
    /// Torque fluctuation frequency (Hz), in [0, 5000]. Default 0.
    #[serde(default = "zero_dist")]
    pub torque_fluctuation_hz: Dist,
}

impl Default for OperatingDists {
    fn default() -> Self {
        Self {
            speed_rpm: d1000(),
            torque_nm: d300(),
            speed_profile_weights: ProfileWeights::default(),
            ramp_delta_rpm: zero_dist(),
            speed_fluctuation_rpm: zero_dist(),
            speed_fluctuation_hz: zero_dist(),
            torque_fluctuation_nm: zero_dist(),
            torque_fluctuation_hz: zero_dist(),
        }
    }
}

fn default_fs() -> f64 {
    20_000.0
}
fn default_len() -> usize {
    20_000
}
fn default_settle() -> f64 {
    crate::config::default_settle()
}
/// The integrator tolerance of `[simulation]` configs, [`crate::config::default_rtol`] (its
/// doc gives the accuracy study behind the value).
fn default_rtol() -> f64 {
    crate::config::default_rtol()
}

/// `[signal]`: sampling, window cutting and integration settings.
///
/// One run is simulated for `((windows_per_run − 1)·hop + window_length)/sampling_rate_hz`
/// seconds after `settle_s`, and cut into `windows_per_run` windows (the samples of the dataset).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SignalSection {
    /// Output sampling rate (Hz), in [100, 1e6]. Default 20000.
    #[serde(default = "default_fs")]
    pub sampling_rate_hz: f64,
    /// Samples per window, in [64, 10^7] (64 = `features::MIN_SAMPLES`). Default 20000 (1 s at
    /// 20 kHz). The run must also fit in memory: `gearsynth generate` refuses a recipe whose
    /// peak-memory estimate ([`Recipe::peak_memory_bytes`]) exceeds the available memory.
    #[serde(default = "default_len")]
    pub window_length: usize,
    /// Windows cut from each run, in [1, 10^5]. Default 1.
    #[serde(default = "default_units")]
    pub windows_per_run: usize,
    /// Start-to-start distance of windows (samples), in [1, 10^7]. Default window_length.
    #[serde(default)]
    pub window_hop: Option<usize>,
    /// Settling interval simulated and discarded (s), in [0, 60]. Default 0.05
    /// (`config::default_settle`).
    #[serde(default = "default_settle")]
    pub settle_s: f64,
    /// Integrator relative tolerance, in [1e-12, 1e-2]. Default 3e-5 (`config::default_rtol`).
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    /// Time integrator, `"exponential"` (default) or `"dopri5"` (adaptive, at `rtol`)
    /// (`config::IntegratorKind`).
    #[serde(default)]
    pub integrator: IntegratorKind,
}

impl Default for SignalSection {
    fn default() -> Self {
        Self {
            sampling_rate_hz: default_fs(),
            window_length: default_len(),
            windows_per_run: 1,
            window_hop: None,
            settle_s: default_settle(),
            rtol: default_rtol(),
            integrator: IntegratorKind::default(),
        }
    }
}

fn default_name() -> String {
    "gearsynth-dataset".into()
}
fn default_license() -> String {
    "CC-BY-4.0".into()
}
fn default_citation() -> String {
    "Generated with gearsynth; model of Z. Chen and Y. Shao (2013), J. Vib. Acoust. 135(3), 031004."
        .into()
}

/// `[dataset]`: size, seed and provenance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetSection {
    /// Dataset name. Default "gearsynth-dataset".
    #[serde(default = "default_name")]
    pub name: String,
    /// Number of runs, in [1, 10^9]. Give `runs` or `samples`.
    #[serde(default)]
    pub runs: Option<u64>,
    /// Number of samples (= runs × windows_per_run; must be a multiple of windows_per_run).
    #[serde(default)]
    pub samples: Option<u64>,
    /// Master seed. Default 0.
    #[serde(default)]
    pub seed: u64,
    /// License of the generated data (root attribute). Default "CC-BY-4.0".
    #[serde(default = "default_license")]
    pub license: String,
    /// How to cite the data (root attribute).
    #[serde(default = "default_citation")]
    pub citation: String,
    /// Free text stored as a root attribute. Default "".
    #[serde(default)]
    pub description: String,
    /// Known limitations of this dataset, one sentence each, for its card
    /// (`gearsynth inspect --card`; read from the stored recipe). Default none.
    #[serde(default)]
    pub limitations: Vec<String>,
}

/// Split strategies (the README's "Splits").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// Stratified by fault_component, grouped by run.
    Stratified,
    /// Test = runs whose speed falls in the held-out speed bins.
    HeldOutSpeed,
    /// Test = runs of the held-out gearbox units.
    HeldOutUnit,
    /// Train on severe faults, validate on moderate, test on incipient (healthy runs split with the recipe fractions).
    SevereToIncipient,
}

impl Strategy {
    /// Group name under /splits.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Stratified => "stratified",
            Strategy::HeldOutSpeed => "held_out_speed",
            Strategy::HeldOutUnit => "held_out_unit",
            Strategy::SevereToIncipient => "severe_to_incipient",
        }
    }

    /// Every strategy.
    pub const ALL: [Strategy; 4] = [
        Strategy::Stratified,
        Strategy::HeldOutSpeed,
        Strategy::HeldOutUnit,
        Strategy::SevereToIncipient,
    ];
}

fn default_train() -> f64 {
    0.7
}
fn default_val() -> f64 {
    0.15
}
fn default_strategies() -> Vec<Strategy> {
    Strategy::ALL.to_vec()
}
fn default_bins() -> usize {
    4
}

/// `[baseline]`: how the healthy baseline recording differs from the run's condition.
///
/// Every run's baseline comparisons (the `severity` features) and its SNR reference come from
/// its healthy twin: the same unit, by default at exactly the run's speed profile and load. A
/// rig's baseline was recorded at the same *nominal* condition, some time before: its speed and
/// load differ a little. With these fields each run's twin runs at speed × (1 + σ_s z_s) and
/// mean torque × (1 + σ_t z_t) (a speed or torque fluctuation keeps its amplitude), z standard
/// normal truncated at ±3, drawn per run from a stream of its own (so the other labels and
/// draws of the recipe do not change).
///
/// `profile = "steady"` records the baseline the way a rig usually does, at a steady condition:
/// the run's mean sun speed over the record (the middle of a ramp, the centre of a sinusoidal
/// fluctuation) and its mean torque, without ramp or fluctuations (the spread, if any, on top).
/// Such a twin is periodic in the mesh cycle, so it comes from one period of its steady state
/// ([`crate::periodic`]) instead of a second full simulation, whatever the run's own profile,
/// and it is recorded once: one record of one window, which every window of the run is
/// compared with ([`crate::pipeline::twin_record`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct BaselineSection {
    /// The twin's speed and torque profile: the run's own (`"run"`, default) or steady at the
    /// run's means (`"steady"`).
    #[serde(default)]
    pub profile: BaselineProfile,
    /// Relative standard deviation σ_s of the twin's speed (ramp ends and fluctuation centre
    /// alike), in [0, 0.05]. Default 0 (the run's exact speed).
    #[serde(default)]
    pub speed_rel_sd: f64,
    /// Relative standard deviation σ_t of the twin's torque, in [0, 0.2]. Default 0.
    #[serde(default)]
    pub torque_rel_sd: f64,
}

/// `[baseline] profile`: the speed and torque profile of the healthy twin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BaselineProfile {
    /// The run's own profile (ramp, fluctuations and all).
    #[default]
    Run,
    /// Constant speed and torque at the run's means, one window long.
    Steady,
}

string_choice!(BaselineProfile, "baseline.profile", {
    "run" => BaselineProfile::Run,
    "steady" => BaselineProfile::Steady,
});

impl BaselineSection {
    /// True when the twin is the run's exact condition.
    pub fn is_exact(&self) -> bool {
        self.profile == BaselineProfile::Run && !self.has_spread()
    }

    /// True when σ_s or σ_t is not 0.
    fn has_spread(&self) -> bool {
        self.speed_rel_sd != 0.0 || self.torque_rel_sd != 0.0
    }

    /// The twin's `[operating]` section for a run at `op`: steady at its means with
    /// `profile = "steady"` (speed over the record: the middle of a ramp, the centre of a
    /// sinusoidal fluctuation; torque: the mean), then speed × r_s and torque × r_t.
    pub fn twin_section(&self, op: &OperatingSection, (rs, rt): (f64, f64)) -> OperatingSection {
        let base = match self.profile {
            BaselineProfile::Run => op.clone(),
            BaselineProfile::Steady => OperatingSection {
                speed_rpm: match op.speed_profile {
                    SpeedProfileKind::Ramp => {
                        0.5 * (op.speed_rpm + op.speed_end_rpm.unwrap_or(op.speed_rpm))
                    }
                    _ => op.speed_rpm,
                },
                torque_nm: op.torque_nm,
                ..OperatingSection::default()
            },
        };
        OperatingSection {
            speed_rpm: base.speed_rpm * rs,
            speed_end_rpm: base.speed_end_rpm.map(|v| v * rs),
            torque_nm: base.torque_nm * rt,
            ..base
        }
    }

    /// (speed ratio, torque ratio) of run `run`'s twin: exactly (1, 1) when both σ are 0.
    pub fn ratios(&self, seed: u64, run: u64) -> (f64, f64) {
        if !self.has_spread() {
            return (1.0, 1.0);
        }
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
            seed ^ 0xBA5E_11AE_D41F_7000 ^ run.wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        let mut z = || loop {
            let v: f64 = rng.sample(rand_distr::StandardNormal);
            if v.abs() <= 3.0 {
                return v;
            }
        };
        let (zs, zt) = (z(), z());
        (1.0 + self.speed_rel_sd * zs, 1.0 + self.torque_rel_sd * zt)
    }
}

/// `[splits]`: fractions and strategies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SplitsSection {
    /// Train fraction. Default 0.7.
    #[serde(default = "default_train")]
    pub train: f64,
    /// Validation fraction. Default 0.15.
    #[serde(default = "default_val")]
    pub val: f64,
    /// Test fraction. Default 0.15. train + val + test must be 1.
    #[serde(default = "default_val")]
    pub test: f64,
    /// Strategies to build. Default all four.
    #[serde(default = "default_strategies")]
    pub strategies: Vec<Strategy>,
    /// held_out_speed: number of equal-width speed bins over the support of operating.speed_rpm,
    /// in [2, 100]. Default 4.
    #[serde(default = "default_bins")]
    pub speed_bins: usize,
    /// held_out_speed: bins (0-based) held out for test. Default the highest bin.
    #[serde(default)]
    pub test_speed_bins: Option<Vec<usize>>,
    /// held_out_unit: units held out for test. Default the last unit.
    #[serde(default)]
    pub test_units: Option<Vec<usize>>,
}

impl Default for SplitsSection {
    fn default() -> Self {
        Self {
            train: default_train(),
            val: default_val(),
            test: default_val(),
            strategies: default_strategies(),
            speed_bins: default_bins(),
            test_speed_bins: None,
            test_units: None,
        }
    }
}

/// A recipe file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecipeFile {
    /// `[gearbox]`: the nominal gearbox (the key names of a config).
    pub gearbox: GearboxSection,
    /// `[units]`.
    #[serde(default)]
    pub units: UnitsSection,
    /// `[faults]`.
    #[serde(default)]
    pub faults: FaultsSection,
    /// `[operating]`.
    #[serde(default)]
    pub operating: OperatingDists,
    /// `[sensors]`: handed unchanged to the sensor stage (`SensorConfig`), which validates it.
    #[serde(default = "empty_table")]
    pub sensors: toml::Value,
    /// `[signal]`.
    #[serde(default)]
    pub signal: SignalSection,
    /// `[dataset]`.
    pub dataset: DatasetSection,
    /// `[splits]`.
    #[serde(default)]
    pub splits: SplitsSection,
    /// `[baseline]`.
    #[serde(default)]
    pub baseline: BaselineSection,
}

fn empty_table() -> toml::Value {
    toml::Value::Table(Default::default())
}

/// Spread factors of one gearbox unit (multiply the nominal values).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UnitFactors {
    /// Transmission-error amplitude factor.
    pub transmission_error: f64,
    /// Bearing stiffness factors: sun, ring, planet, carrier.
    pub bearing: [f64; 4],
    /// Damping-ratio factor.
    pub damping_ratio: f64,
    /// Added planet pin position errors (tangential, radial) (µm), planets 1..N then zeros.
    pub planet_position_error_um: [[f64; 2]; MAX_PLANETS],
    /// Added sun run-out (µm) and its direction (deg), as a vector sum with the gearbox's own.
    pub sun_runout_um: f64,
    /// Direction of the added sun run-out (deg).
    pub sun_runout_phase_deg: f64,
}

/// Largest planet count of a gearbox (`gearbox.planets`).
pub const MAX_PLANETS: usize = 12;

/// A validated recipe.
#[derive(Debug, Clone)]
pub struct Recipe {
    /// Where it came from (for messages).
    pub source_name: String,
    /// The text exactly as given (stored in /recipe).
    pub text: String,
    /// SHA-256 of `text`, hex.
    pub sha256: String,
    /// The parsed sections.
    pub file: RecipeFile,
    /// The nominal gearbox, SI.
    pub gearbox: Gearbox,
    /// Number of runs.
    pub runs: u64,
    /// Window start-to-start distance (samples).
    pub window_hop: usize,
    /// Simulation settings of every run.
    pub simulation: Simulation,
    /// Unit factors, one per unit.
    pub units: Vec<UnitFactors>,
    /// The exact-balance plan when `faults.balance = "exact"`.
    pub balance: Option<Arc<BalancePlan>>,
}

/// Fixed part of the peak-memory estimate [`Recipe::peak_memory_bytes`] (bytes): the process,
/// stiffness tables and writer. Measured 18 MB (`/usr/bin/time -v`, 1 thread), rounded up.
pub const PEAK_MEMORY_BASE_BYTES: f64 = 32e6;

/// Bytes per output sample and degree of freedom of one run in flight, for the estimate
/// [`Recipe::peak_memory_bytes`]. Measured on 2026-12-16 (gearsynth 0.2.0, chen2013 gearbox,
/// 21 DOF, faulted runs with their healthy twin, 4× oversampling, 1 thread): peak RSS 85, 285 and
/// 553 MB for runs of 20 000, 80 000 and 160 000 samples, a slope of 3.35 kB per sample, i.e.
/// 160 B per DOF-sample; 200 B leaves 25% margin.
pub const PEAK_BYTES_PER_DOF_SAMPLE: f64 = 200.0;

/// One simulated run: a gearbox unit, a fault, an operating condition and a noise seed.
#[derive(Debug, Clone)]
pub struct RunCase {
    /// Global run index.
    pub run_id: u64,
    /// Gearbox unit.
    pub unit_id: usize,
    /// That unit's spread factors.
    pub unit: UnitFactors,
    /// Seed for the run's measurement noise (sensor stage).
    pub noise_seed: u64,
    /// The unit's gearbox section (nominal × factors) — what the physics uses.
    pub gearbox_section: GearboxSection,
    /// The same, SI.
    pub gearbox: Gearbox,
    /// The fault, `None` when healthy.
    pub fault: Option<Fault>,
    /// Crack as sampled, edge units (mm, ratio, mm, deg); zeros when healthy.
    pub crack_mm_deg: [f64; 4],
    /// The operating condition as sampled.
    pub operating_section: OperatingSection,
    /// The same, validated.
    pub operating: Operating,
    /// Simulation settings (duration covers every window).
    pub simulation: Simulation,
    /// Samples per window.
    pub window_length: usize,
    /// Windows of the run.
    pub windows_per_run: usize,
    /// Window start-to-start distance (samples).
    pub window_hop: usize,
    /// The `[sensors]` table, for `SensorConfig`.
    pub sensors: toml::Value,
    /// The healthy twin's condition (`[baseline]`): `operating` itself unless the recipe
    /// gives the baseline a spread or a steady profile.
    pub baseline_operating: Operating,
    /// (speed, torque) of the twin over the run's (with `profile = "steady"`, over the run's
    /// means): (1, 1) without a `[baseline]` spread.
    pub baseline_ratios: (f64, f64),
    /// `[baseline] profile`.
    pub baseline_profile: BaselineProfile,
}

impl RunCase {
    /// `fault_component` label value (index into the schema's class names).
    pub fn fault_component(&self) -> i32 {
        match self.fault.as_ref().map(|f| f.site) {
            None => 0,
            Some(CrackSite::Sun { .. }) => 1,
            Some(CrackSite::Planet { .. }) => 2,
        }
    }

    /// 0-based planet index, −1 when the fault is not on a planet.
    pub fn planet_index(&self) -> i32 {
        match self.fault.as_ref().map(|f| f.site) {
            Some(CrackSite::Planet { planet, .. }) => planet as i32,
            _ => -1,
        }
    }

    /// Cracked tooth, −1 when healthy.
    pub fn tooth_index(&self) -> i32 {
        match self.fault.as_ref().map(|f| f.site) {
            Some(CrackSite::Planet { tooth, .. }) | Some(CrackSite::Sun { tooth }) => tooth as i32,
            None => -1,
        }
    }
}

impl Recipe {
    /// Read, parse and validate a recipe file.
    pub fn load(path: &Path) -> Result<Self> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            Error::Input(InputError::new(
                "RECIPE",
                format!("cannot read {source}: {e}"),
            ))
        })?;
        Self::parse(&text, &source)
    }

    /// Parse and validate the recipe stored in a dataset file (`/recipe`, for `merge` and
    /// `inspect --verify`). Recipes written before `faults.q2_rule` existed clipped q2 to q0,
    /// so a stored recipe without that key is read with `q2_rule = "clip_to_q0"`.
    pub fn parse_stored(text: &str, source: &str) -> Result<Self> {
        let mut file: RecipeFile = toml::from_str(text)
            .map_err(|e| crate::error::toml_error(&e, text, source, "recipe"))?;
        let has_rule = toml::from_str::<toml::Table>(text)
            .ok()
            .and_then(|t| t.get("faults").and_then(|f| f.get("q2_rule")).cloned())
            .is_some();
        if !has_rule {
            file.faults.q2_rule = Q2Rule::ClipToQ0;
        }
        Self::validate(file, text, source).map_err(|e| e.in_file(source))
    }

    /// Parse and validate recipe text; `source` names the file in errors.
    pub fn parse(text: &str, source: &str) -> Result<Self> {
        let file: RecipeFile = toml::from_str(text)
            .map_err(|e| crate::error::toml_error(&e, text, source, "recipe"))?;
        Self::validate(file, text, source).map_err(|e| e.in_file(source))
    }

    /// The same recipe with `dataset.seed = seed`: its text re-serialised with that one value
    /// changed (comments and layout are not kept) and validated again, so that the unit
    /// spread drawn from the seed follows. This is the file that `generate` with a seed
    /// override writes, and the stream that the Python package's `Stream(recipe, seed)` yields.
    pub fn with_seed(&self, seed: u64) -> Result<Self> {
        let seed_i = i64::try_from(seed).map_err(|_| {
            Error::input(
                "dataset.seed",
                format!("must be in [0, {}], got {seed}", i64::MAX),
            )
        })?;
        let mut table: toml::Table = toml::from_str(&self.text)
            .map_err(|e| crate::error::toml_error(&e, &self.text, &self.source_name, "recipe"))?;
        let dataset = table
            .entry("dataset")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        match dataset.as_table_mut() {
            Some(d) => {
                d.insert("seed".into(), toml::Value::Integer(seed_i));
            }
            None => return Err(Error::input("dataset", "must be a table")),
        }
        let text = toml::to_string(&table)
            .map_err(|e| Error::input("dataset.seed", format!("cannot re-serialise: {e}")))?;
        Self::parse(&text, &self.source_name)
    }

    fn validate(file: RecipeFile, text: &str, source: &str) -> Result<Self> {
        let gearbox = Gearbox::from_section(&file.gearbox)?;
        // [units]
        let u = &file.units;
        if !(1..=100_000).contains(&u.count) {
            return Err(Error::input(
                "units.count",
                format!("must be an integer in [1, 100000], got {}", u.count),
            ));
        }
        check_range("units.truncate_sd", u.truncate_sd, 0.0, 6.0, "")?;
        for (name, sd) in [
            ("planet_position_error_sd_um", u.planet_position_error_sd_um),
            ("sun_runout_sd_um", u.sun_runout_sd_um),
        ] {
            check_range(
                &format!("units.{name}"),
                sd,
                0.0,
                50.0,
                "µm (ISO 1328 / AGMA 2015 position and run-out tolerances are 5–50 µm)",
            )?;
        }
        for (name, sd) in [
            ("transmission_error_rel_sd", u.transmission_error_rel_sd),
            ("bearing_stiffness_rel_sd", u.bearing_stiffness_rel_sd),
            ("damping_ratio_rel_sd", u.damping_ratio_rel_sd),
        ] {
            let hi = 0.9 / u.truncate_sd.max(1e-9);
            check_range(
                &format!("units.{name}"),
                sd,
                0.0,
                hi.min(1.0),
                "(rel_sd · truncate_sd must stay below 0.9 so factors stay positive)",
            )?;
        }
        // [faults]
        let f = &file.faults;
        check_range("faults.healthy_fraction", f.healthy_fraction, 0.0, 1.0, "")?;
        let w = &f.location_weights;
        for (name, v) in [("sun", w.sun), ("planet", w.planet), ("ring", w.ring)] {
            check_range(&format!("faults.location_weights.{name}"), v, 0.0, 1e9, "")?;
        }
        if w.ring > 0.0 {
            return Err(Error::input(
                "faults.location_weights.ring",
                format!(
                    "must be 0: ring-tooth cracks are not modelled (Chen & Shao 2013 crack sun and planet teeth), got {}",
                    w.ring
                ),
            ));
        }
        if f.healthy_fraction < 1.0 && w.sun + w.planet <= 0.0 {
            return Err(Error::input(
                "faults.location_weights",
                "sun + planet must be > 0 when healthy_fraction < 1",
            ));
        }
        if let Some(sw) = &f.severity_classes {
            for (name, v) in [
                ("incipient", sw.incipient),
                ("moderate", sw.moderate),
                ("severe", sw.severe),
            ] {
                check_range(&format!("faults.severity_classes.{name}"), v, 0.0, 1e9, "")?;
            }
            if sw.incipient + sw.moderate + sw.severe <= 0.0 {
                return Err(Error::input(
                    "faults.severity_classes",
                    "at least one of incipient, moderate, severe must have a weight > 0",
                ));
            }
        }
        if let Some(pw) = &f.planet_weights {
            if pw.len() != gearbox.planets {
                return Err(Error::input(
                    "faults.planet_weights",
                    format!(
                        "must list one weight per planet (gearbox.planets = {}), got {}",
                        gearbox.planets,
                        pw.len()
                    ),
                ));
            }
            if pw.iter().any(|x| !(x.is_finite() && *x >= 0.0)) || pw.iter().sum::<f64>() <= 0.0 {
                return Err(Error::input(
                    "faults.planet_weights",
                    "weights must be >= 0 with a positive sum",
                ));
            }
        }
        f.q0_mm.validate("faults.q0_mm", 0.0, 100.0, "mm")?;
        if f.q0_mm.support().0 <= 0.0 {
            return Err(Error::input(
                "faults.q0_mm",
                "every value must be > 0 mm (a zero-depth crack is a healthy tooth: use faults.healthy_fraction)",
            ));
        }
        f.wc_ratio.validate("faults.wc_ratio", 0.0, 1.0, "")?;
        if f.wc_ratio.support().0 <= 0.0 {
            return Err(Error::input(
                "faults.wc_ratio",
                "every value must be in (0, 1] (wc_ratio = 0 is a healthy tooth)",
            ));
        }
        f.q2_mm.validate("faults.q2_mm", 0.0, 100.0, "mm")?;
        f.angle_deg.validate("faults.angle_deg", 0.0, 89.0, "deg")?;
        // q2 is used only when Wc = W (Eq. 19), and there 0 ≤ q2 ≤ q0.
        let (q0_lo, _) = f.q0_mm.support();
        let (_, q2_hi) = f.q2_mm.support();
        if f.q2_rule == Q2Rule::Refuse && f.wc_ratio.support().1 >= 1.0 && q2_hi > q0_lo {
            return Err(Error::input(
                "faults.q2_mm",
                format!(
                    "can exceed faults.q0_mm (q2 up to {q2_hi} mm, q0 from {q0_lo} mm) but Eq. 19 \
                     needs q2 ≤ q0: keep q2_mm ≤ {q0_lo} mm, or set faults.q2_rule = \"clip_to_q0\" \
                     to clip each draw to its run's q0"
                ),
            ));
        }

        // [operating]
        let o = &file.operating;
        o.speed_rpm
            .validate("operating.speed_rpm", 1.0, 30_000.0, "rpm")?;
        o.torque_nm
            .validate("operating.torque_nm", 0.0, 1e6, "N·m")?;
        let pw = &o.speed_profile_weights;
        for (name, v) in [
            ("constant", pw.constant),
            ("ramp", pw.ramp),
            ("sinusoidal", pw.sinusoidal),
        ] {
            check_range(
                &format!("operating.speed_profile_weights.{name}"),
                v,
                0.0,
                1e9,
                "",
            )?;
        }
        if pw.constant + pw.ramp + pw.sinusoidal <= 0.0 {
            return Err(Error::input(
                "operating.speed_profile_weights",
                "need a positive sum",
            ));
        }
        let (smin, smax) = o.speed_rpm.support();
        o.ramp_delta_rpm.validate(
            "operating.ramp_delta_rpm",
            1.0 - smin,
            30_000.0 - smax,
            "rpm (end speed must stay in [1, 30000] rpm)",
        )?;
        o.speed_fluctuation_rpm.validate(
            "operating.speed_fluctuation_rpm",
            0.0,
            0.5 * smin,
            "rpm (at most half the smallest speed_rpm)",
        )?;
        o.speed_fluctuation_hz
            .validate("operating.speed_fluctuation_hz", 0.0, 1000.0, "Hz")?;
        if pw.sinusoidal > 0.0
            && (o.speed_fluctuation_rpm.support().0 <= 0.0
                || o.speed_fluctuation_hz.support().0 <= 0.0)
        {
            return Err(Error::input(
                "operating.speed_fluctuation_rpm",
                "sinusoidal profiles (speed_profile_weights.sinusoidal > 0) need speed_fluctuation_rpm and speed_fluctuation_hz > 0 for every draw",
            ));
        }
        o.torque_fluctuation_nm.validate(
            "operating.torque_fluctuation_nm",
            0.0,
            o.torque_nm.support().0,
            "N·m (at most the smallest torque_nm)",
        )?;
        o.torque_fluctuation_hz
            .validate("operating.torque_fluctuation_hz", 0.0, 5000.0, "Hz")?;
        // [signal]
        let s = &file.signal;
        let int_range = |field: &str, v: usize, lo: usize, hi: usize| -> Result<()> {
            if v < lo || v > hi {
                Err(Error::input(
                    field,
                    format!("must be an integer in [{lo}, {hi}], got {v}"),
                ))
            } else {
                Ok(())
            }
        };
        int_range(
            "signal.window_length",
            s.window_length,
            crate::features::MIN_SAMPLES,
            10_000_000,
        )?;
        int_range("signal.windows_per_run", s.windows_per_run, 1, 100_000)?;
        let hop = s.window_hop.unwrap_or(s.window_length);
        int_range("signal.window_hop", hop, 1, 10_000_000)?;
        let total = (s.windows_per_run - 1) as f64 * hop as f64 + s.window_length as f64;
        check_range(
            "signal.sampling_rate_hz",
            s.sampling_rate_hz,
            100.0,
            1e6,
            "Hz",
        )?;
        let simulation = Simulation::from_section(&SimulationSection {
            sampling_rate_hz: s.sampling_rate_hz,
            duration_s: total / s.sampling_rate_hz,
            settle_s: s.settle_s,
            rtol: s.rtol,
            integrator: s.integrator,
        })
        .map_err(|e| match e {
            Error::Input(mut ie) => {
                ie.field = ie.field.replace("simulation.", "signal.");
                if ie.field == "signal.duration_s" {
                    ie.field = "signal.window_length".into();
                    ie.problem = format!(
                        "a run ((windows_per_run − 1)·window_hop + window_length samples) must last [0.001, 3600] s, got {} s",
                        total / s.sampling_rate_hz
                    );
                }
                Error::Input(ie)
            }
            other => other,
        })?;
        // Every spectral feature must lie below Nyquist at the fastest speed a run can reach.
        let fastest =
            smax + if pw.ramp > 0.0 {
                o.ramp_delta_rpm.support().1.max(0.0)
            } else {
                0.0
            } + if pw.sinusoidal > 0.0 {
                o.speed_fluctuation_rpm.support().1
            } else {
                0.0
            };
        // [baseline]
        let b = &file.baseline;
        check_range("baseline.speed_rel_sd", b.speed_rel_sd, 0.0, 0.05, "")?;
        check_range("baseline.torque_rel_sd", b.torque_rel_sd, 0.0, 0.2, "")?;
        // The twin may run up to 3 σ_s faster; its features must stay below Nyquist too.
        let fastest = fastest * (1.0 + 3.0 * b.speed_rel_sd);
        check_nyquist(&gearbox, fastest, s.sampling_rate_hz)?;
        // [dataset]
        let d = &file.dataset;
        let runs = match (d.runs, d.samples) {
            (Some(r), None) => r,
            (None, Some(n)) => {
                if n % s.windows_per_run as u64 != 0 {
                    return Err(Error::input(
                        "dataset.samples",
                        format!(
                            "must be a multiple of signal.windows_per_run = {}, got {n}",
                            s.windows_per_run
                        ),
                    ));
                }
                n / s.windows_per_run as u64
            }
            (Some(_), Some(_)) => {
                return Err(Error::input(
                    "dataset.samples",
                    "give either dataset.runs or dataset.samples, not both",
                ))
            }
            (None, None) => {
                return Err(Error::input(
                    "dataset.runs",
                    "is required (or dataset.samples): number of runs in [1, 1000000000]",
                ))
            }
        };
        if !(1..=1_000_000_000).contains(&runs) {
            return Err(Error::input(
                "dataset.runs",
                format!("must be in [1, 1000000000], got {runs}"),
            ));
        }
        // [splits]
        let sp = &file.splits;
        for (name, v) in [("train", sp.train), ("val", sp.val), ("test", sp.test)] {
            check_range(&format!("splits.{name}"), v, 0.0, 1.0, "")?;
        }
        if (sp.train + sp.val + sp.test - 1.0).abs() > 1e-9 {
            return Err(Error::input(
                "splits.test",
                format!(
                    "train + val + test must be 1, got {} + {} + {} = {}",
                    sp.train,
                    sp.val,
                    sp.test,
                    sp.train + sp.val + sp.test
                ),
            ));
        }
        int_range("splits.speed_bins", sp.speed_bins, 2, 100)?;
        if let Some(b) = &sp.test_speed_bins {
            if let Some(&x) = b.iter().find(|&&x| x >= sp.speed_bins) {
                return Err(Error::input(
                    "splits.test_speed_bins",
                    format!("bins must be in [0, {}], got {x}", sp.speed_bins - 1),
                ));
            }
        }
        if let Some(t) = &sp.test_units {
            if let Some(&x) = t.iter().find(|&&x| x >= u.count) {
                return Err(Error::input(
                    "splits.test_units",
                    format!("units must be in [0, {}], got {x}", u.count - 1),
                ));
            }
        }
        let units = (0..u.count as u64)
            .map(|k| {
                let mut rng = stream_rng(d.seed, UNIT_STREAM_BASE + k);
                let mut z = |sd: f64| 1.0 + sd * truncated_std_normal(&mut rng, u.truncate_sd);
                UnitFactors {
                    transmission_error: z(u.transmission_error_rel_sd),
                    bearing: [
                        z(u.bearing_stiffness_rel_sd),
                        z(u.bearing_stiffness_rel_sd),
                        z(u.bearing_stiffness_rel_sd),
                        z(u.bearing_stiffness_rel_sd),
                    ],
                    damping_ratio: z(u.damping_ratio_rel_sd),
                    // Drawn after the factors above, and only when asked for, so recipes
                    // without manufacturing errors keep their units.
                    planet_position_error_um: {
                        let mut e = [[0.0; 2]; MAX_PLANETS];
                        if u.planet_position_error_sd_um > 0.0 {
                            for v in e.iter_mut().take(gearbox.planets) {
                                for c in v.iter_mut() {
                                    *c = u.planet_position_error_sd_um
                                        * truncated_std_normal(&mut rng, u.truncate_sd);
                                }
                            }
                        }
                        e
                    },
                    sun_runout_um: if u.sun_runout_sd_um > 0.0 {
                        u.sun_runout_sd_um * truncated_std_normal(&mut rng, u.truncate_sd).abs()
                    } else {
                        0.0
                    },
                    sun_runout_phase_deg: if u.sun_runout_sd_um > 0.0 {
                        360.0 * rng.gen::<f64>()
                    } else {
                        0.0
                    },
                }
            })
            .collect::<Vec<_>>();
        let mut hasher = Sha256::new();
        hasher.update(text.as_bytes());
        let sha256 = hasher
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        let balance = (file.faults.balance == Balance::Exact).then(|| {
            let f = &file.faults;
            Arc::new(BalancePlan::new(
                file.dataset.seed,
                runs,
                units.len(),
                f.healthy_fraction,
                [f.location_weights.sun, f.location_weights.planet],
                f.severity_classes
                    .map(|w| [w.incipient, w.moderate, w.severe]),
            ))
        });
        let recipe = Recipe {
            source_name: source.to_string(),
            text: text.to_string(),
            sha256,
            gearbox,
            runs,
            window_hop: hop,
            simulation,
            units,
            balance,
            file,
        };
        // Every unit gearbox must itself be valid (e.g. damping × factor ≤ 0.5).
        for k in 0..recipe.units.len() {
            recipe.unit_gearbox(k).map_err(|e| match e {
                Error::Input(mut ie) => {
                    ie.problem =
                        format!("{} (gearbox unit {k} after the [units] spread)", ie.problem);
                    Error::Input(ie)
                }
                other => other,
            })?;
        }
        Ok(recipe)
    }

    /// The gearbox section of unit `k` (nominal × spread factors) and its SI form.
    pub fn unit_gearbox(&self, k: usize) -> Result<(GearboxSection, Gearbox)> {
        let f = self.units[k];
        let mut g = self.file.gearbox.clone();
        g.transmission_error_um *= f.transmission_error;
        g.sun.bearing_n_per_m *= f.bearing[0];
        g.ring.bearing_n_per_m *= f.bearing[1];
        g.planet.bearing_n_per_m *= f.bearing[2];
        g.carrier.bearing_n_per_m *= f.bearing[3];
        g.damping_ratio *= f.damping_ratio;
        let np = g.planets.min(MAX_PLANETS);
        if f.planet_position_error_um[..np]
            .iter()
            .any(|e| e[0] != 0.0 || e[1] != 0.0)
        {
            let add = |base: &Option<Vec<f64>>, c: usize| -> Vec<f64> {
                (0..np)
                    .map(|p| {
                        base.as_ref().and_then(|b| b.get(p)).copied().unwrap_or(0.0)
                            + f.planet_position_error_um[p][c]
                    })
                    .collect()
            };
            g.planet_tangential_error_um = Some(add(&g.planet_tangential_error_um, 0));
            g.planet_radial_error_um = Some(add(&g.planet_radial_error_um, 1));
        }
        if f.sun_runout_um > 0.0 {
            // Vector sum of the gearbox's own eccentricity and the unit's.
            let (b, bp) = (g.sun_runout_um, g.sun_runout_phase_deg.to_radians());
            let (a, ap) = (f.sun_runout_um, f.sun_runout_phase_deg.to_radians());
            let (x, y) = (b * bp.cos() + a * ap.cos(), b * bp.sin() + a * ap.sin());
            g.sun_runout_um = x.hypot(y);
            g.sun_runout_phase_deg = y.atan2(x).to_degrees();
        }
        let si = Gearbox::from_section(&g)?;
        Ok((g, si))
    }

    /// Output-rate samples one run simulates: settle_s·f_s + (windows_per_run − 1)·hop +
    /// window_length.
    pub fn run_samples(&self) -> u64 {
        let s = &self.file.signal;
        (s.settle_s * s.sampling_rate_hz).ceil() as u64
            + (s.windows_per_run as u64 - 1) * self.window_hop as u64
            + s.window_length as u64
    }

    /// Estimated peak memory (bytes) of `generate` with `threads` workers on this recipe:
    /// M = M0 + T · n_run · n_dof · b, with n_run = [`Recipe::run_samples`], n_dof = 3(N + 3),
    /// T = min(threads, runs) and M0 = [`PEAK_MEMORY_BASE_BYTES`], b =
    /// [`PEAK_BYTES_PER_DOF_SAMPLE`]. Each worker holds one run's band-limited simulation (and,
    /// for a faulted run, its healthy twin), which grows with the run length and the number of
    /// degrees of freedom; the buffered runs waiting for the writer (f32 windows) are small
    /// beside it.
    pub fn peak_memory_bytes(&self, threads: usize) -> f64 {
        let t = (threads as u64).min(self.runs).max(1) as f64;
        let n_dof = 3.0 * (self.gearbox.planets as f64 + 3.0);
        PEAK_MEMORY_BASE_BYTES + t * self.run_samples() as f64 * n_dof * PEAK_BYTES_PER_DOF_SAMPLE
    }

    /// Samples per run.
    pub fn windows_per_run(&self) -> usize {
        self.file.signal.windows_per_run
    }

    /// Severity by design ([`SeverityWeights`]): a crack of faulted run `run` that lands in
    /// class `target` (`None`: drawn from `weights` on the run's severity stream), starting
    /// from `first` (q0, Wc/W, q2, angle) and redrawing with `draw` from that stream. Sets
    /// `fault.crack` and returns the parameters.
    #[allow(clippy::too_many_arguments)]
    fn crack_in_class(
        &self,
        run: u64,
        weights: &SeverityWeights,
        target: Option<SeverityClass>,
        gearbox: &Gearbox,
        fault: &mut Fault,
        first: [f64; 4],
        draw: &dyn Fn(&mut rand_chacha::ChaCha8Rng) -> [f64; 4],
    ) -> Result<[f64; 4]> {
        let mut rng = stream_rng(self.file.dataset.seed, SEVERITY_STREAM_BASE + run);
        let classes = [
            SeverityClass::Incipient,
            SeverityClass::Moderate,
            SeverityClass::Severe,
        ];
        let target = match target {
            Some(t) => t,
            None => {
                classes[choose_weighted(
                    &mut rng,
                    &[weights.incipient, weights.moderate, weights.severe],
                )]
            }
        };
        let bins = LabelSchema::builtin().severity_classes;
        let healthy = stiffness::fault_tables(gearbox, None)?;
        let mut params = first;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut through = 0;
        for _ in 0..SEVERITY_MAX_DRAWS {
            // A crack through its tooth is a rejected draw here, like one of the wrong class.
            if check_crack_on_tooth(gearbox, fault).is_ok() {
                let tables = stiffness::fault_tables(gearbox, Some(fault))?;
                let s = crate::pipeline::severity(&healthy, &tables, Some(fault));
                if bins.classify(true, s) == target {
                    return Ok(params);
                }
                (lo, hi) = (lo.min(s), hi.max(s));
            } else {
                through += 1;
            }
            params = draw(&mut rng);
            let [q0, wc, q2, angle] = params;
            fault.crack = Crack::from_mm_deg("faults", q0, wc, q2, angle)?;
        }
        let schema = LabelSchema::builtin();
        let name = &schema.class_names("severity_class")[target as usize];
        Err(Error::input(
            "faults.severity_classes",
            format!(
                "no crack of class {name} (severity bins: incipient < {}, severe ≥ {}) in \
                 {SEVERITY_MAX_DRAWS} draws of faults.q0_mm, wc_ratio, q2_mm and angle_deg at \
                 this run's fault location (severities drawn: {lo:.4}..{hi:.4}; {through} \
                 draws went through the tooth): widen those distributions or give {name} \
                 weight 0",
                bins.incipient_below, bins.severe_from
            ),
        ))
    }

    /// Draw run `run` (deterministic in the master seed and `run` only).
    pub fn sample_run(&self, run: u64) -> Result<RunCase> {
        let mut rng = run_rng(self.file.dataset.seed, run);
        let f = &self.file.faults;
        let o = &self.file.operating;
        // Runs past dataset.runs belong to further blocks of R runs, each balanced like the
        // first ([`BalancePlan::block`]); (plan, index of the run in its block).
        let block_plan;
        let balance = match &self.balance {
            Some(p) if run >= p.runs() => {
                block_plan = p.block(run / p.runs());
                Some((&block_plan, run % p.runs()))
            }
            Some(p) => Some((p.as_ref(), run)),
            None => None,
        };
        let plan = balance.map(|(p, i)| p.cell(i));
        let noise_seed: u64 = rng.gen();
        let mut healthy = rng.gen::<f64>() < f.healthy_fraction;
        let lw = &f.location_weights;
        let location_w = if lw.sun + lw.planet > 0.0 {
            [lw.sun, lw.planet]
        } else {
            [1.0, 1.0] // every run is healthy; the draw is made but unused
        };
        let mut location = choose_weighted(&mut rng, &location_w);
        if let Some(cell) = plan {
            healthy = cell.location.is_none();
            location = cell.location.unwrap_or(location);
        }
        let planets = self.gearbox.planets;
        let planet = choose_weighted(
            &mut rng,
            f.planet_weights.as_deref().unwrap_or(&vec![1.0; planets]),
        );
        let teeth = if location == 0 {
            self.gearbox.sun.teeth
        } else {
            self.gearbox.planet.teeth
        };
        let tooth_draw = rng.gen_range(0..teeth);
        let tooth = match f.tooth_index {
            ToothRule::Uniform => tooth_draw,
            ToothRule::Zero => 0,
        };
        let draw_crack = |rng: &mut rand_chacha::ChaCha8Rng| {
            let q0 = f.q0_mm.sample(rng);
            let wc = f.wc_ratio.sample(rng);
            let q2_draw = f.q2_mm.sample(rng);
            let q2 = if wc < 1.0 { 0.0 } else { q2_draw.min(q0) };
            let angle = f.angle_deg.sample(rng);
            [q0, wc, q2, angle]
        };
        let mut crack_mm_deg = draw_crack(&mut rng);
        let pw = &o.speed_profile_weights;
        let profile = [
            SpeedProfileKind::Constant,
            SpeedProfileKind::Ramp,
            SpeedProfileKind::Sinusoidal,
        ][choose_weighted(&mut rng, &[pw.constant, pw.ramp, pw.sinusoidal])];
        let speed = match balance {
            Some((p, i)) => {
                let u = p.speed_probability(i, &mut rng);
                o.speed_rpm
                    .quantile(u)
                    .unwrap_or_else(|| o.speed_rpm.sample(&mut rng))
            }
            None => o.speed_rpm.sample(&mut rng),
        };
        let torque = o.torque_nm.sample(&mut rng);
        let ramp = o.ramp_delta_rpm.sample(&mut rng);
        let sfa = o.speed_fluctuation_rpm.sample(&mut rng);
        let sff = o.speed_fluctuation_hz.sample(&mut rng);
        let tfa = o.torque_fluctuation_nm.sample(&mut rng);
        let tff = o.torque_fluctuation_hz.sample(&mut rng);

        let ctx = |e: Error| match e {
            Error::Input(mut ie) => {
                ie.problem = format!("{} (sampled in run {run})", ie.problem);
                Error::Input(ie.in_file(&self.source_name))
            }
            other => other,
        };
        let fault = if healthy {
            None
        } else {
            let site = if location == 0 {
                CrackSite::Sun { tooth }
            } else {
                CrackSite::Planet { planet, tooth }
            };
            let [q0, wc, q2, angle] = crack_mm_deg;
            let crack = Crack::from_mm_deg("faults", q0, wc, q2, angle).map_err(ctx)?;
            Some(Fault {
                site,
                crack,
                name: None,
            })
        };
        let operating_section = OperatingSection {
            speed_rpm: speed,
            torque_nm: torque,
            speed_profile: profile,
            speed_end_rpm: (profile == SpeedProfileKind::Ramp).then_some(speed + ramp),
            speed_fluctuation_rpm: if profile == SpeedProfileKind::Sinusoidal {
                sfa
            } else {
                0.0
            },
            speed_fluctuation_hz: if profile == SpeedProfileKind::Sinusoidal {
                sff
            } else {
                0.0
            },
            torque_fluctuation_nm: tfa,
            torque_fluctuation_hz: tff,
        };
        let operating = Operating::from_section(&operating_section).map_err(ctx)?;
        let unit_id = (run % self.units.len() as u64) as usize;
        let (gearbox_section, gearbox) = self.unit_gearbox(unit_id).map_err(ctx)?;
        let mut fault = fault;
        if let Some(flt) = fault.as_mut() {
            // With severity by design a crack through its tooth is redrawn (crack_in_class);
            // without it the recipe is refused, naming the draw.
            if f.severity_classes.is_none() {
                check_crack_on_tooth(&gearbox, flt).map_err(ctx)?;
            }
            if let Some(sw) = &f.severity_classes {
                crack_mm_deg = self
                    .crack_in_class(
                        run,
                        sw,
                        plan.and_then(|c| c.severity),
                        &gearbox,
                        flt,
                        crack_mm_deg,
                        &draw_crack,
                    )
                    .map_err(ctx)?;
            }
        }
        let baseline_ratios = self.file.baseline.ratios(self.file.dataset.seed, run);
        let baseline_operating = if self.file.baseline.is_exact() {
            operating
        } else {
            let b = self
                .file
                .baseline
                .twin_section(&operating_section, baseline_ratios);
            Operating::from_section(&b).map_err(|e| {
                ctx(match e {
                    Error::Input(mut ie) => {
                        ie.problem = format!("{} (the healthy baseline's, [baseline])", ie.problem);
                        Error::Input(ie)
                    }
                    other => other,
                })
            })?
        };
        let s = &self.file.signal;
        Ok(RunCase {
            run_id: run,
            unit_id,
            unit: self.units[unit_id],
            noise_seed,
            gearbox_section,
            gearbox,
            crack_mm_deg: if healthy { [0.0; 4] } else { crack_mm_deg },
            fault,
            operating_section,
            operating,
            simulation: self.simulation,
            window_length: s.window_length,
            windows_per_run: s.windows_per_run,
            window_hop: self.window_hop,
            sensors: self.file.sensors.clone(),
            baseline_operating,
            baseline_ratios,
            baseline_profile: self.file.baseline.profile,
        })
    }
}

/// Refuse a recipe whose fastest speed `fastest_rpm` puts a spectral feature above the Nyquist
/// frequency f_s/2 ([`FeatureConfig::highest_frequency_hz`], default feature settings as the
/// pipeline uses them); the message gives the highest valid speed, speed · (f_s/2)/f_max.
fn check_nyquist(gearbox: &Gearbox, fastest_rpm: f64, fs: f64) -> Result<()> {
    let features = crate::features::FeatureConfig::default();
    let f_max = features.highest_frequency_hz(
        &gearbox.kinematics(fastest_rpm),
        gearbox.ring.teeth,
        gearbox.planets,
    );
    let nyquist = 0.5 * fs;
    if f_max > nyquist {
        let highest = (fastest_rpm * nyquist / f_max).floor();
        return Err(Error::input(
            "operating.speed_rpm",
            format!(
                "runs reach {fastest_rpm} rpm (speed_rpm plus ramp and fluctuation), where the \
                 features read spectrum lines up to {f_max:.0} Hz, above the Nyquist frequency \
                 {nyquist} Hz of signal.sampling_rate_hz = {fs}: the highest valid speed is \
                 {highest} rpm (or raise sampling_rate_hz to at least {:.0} Hz)",
                (2.0 * f_max).ceil()
            ),
        ));
    }
    Ok(())
}

/// Refuse a sampled crack that goes through its tooth (q0 sin α_c ≥ h_root, Chen & Shao 2013
/// Fig. 3; `stiffness::crack::validate_crack`), naming the recipe fields `faults.q0_mm` /
/// `faults.angle_deg` and the drawn values.
fn check_crack_on_tooth(gearbox: &Gearbox, fault: &Fault) -> Result<()> {
    use crate::stiffness::{crack::validate_crack, mesh_model, CrackedGear, MeshKind};
    let gear = match fault.site {
        CrackSite::Sun { .. } => CrackedGear::Sun,
        CrackSite::Planet { .. } => CrackedGear::Planet,
    };
    let model = mesh_model(gearbox, MeshKind::SunPlanet)?;
    let Some(tooth) = model.cracked_tooth_model(gear) else {
        return Ok(());
    };
    validate_crack(tooth, &fault.crack, "faults.").map_err(|e| match e {
        Error::Input(mut ie) => {
            ie.problem = format!(
                "{}; drawn q0_mm = {:.4}, angle_deg = {:.2}: narrow faults.q0_mm or faults.angle_deg",
                ie.problem,
                fault.crack.q0 * 1e3,
                fault.crack.angle.to_degrees()
            );
            Error::Input(ie)
        }
        other => other,
    })
}

/// z ~ N(0, 1) truncated to [−t, t] (t = 0 gives 0).
fn truncated_std_normal<R: Rng + ?Sized>(rng: &mut R, t: f64) -> f64 {
    if t <= 0.0 {
        return 0.0;
    }
    Dist::Normal {
        mean: 0.0,
        sd: 1.0,
        min: -t,
        max: t,
    }
    .sample(rng)
}

/// A complete, commented recipe (a small quick-start dataset): every section with its keys.
/// `datasets/quickstart.toml` can start from it.
pub const EXAMPLE_RECIPE: &str = r#"# gearsynth recipe: a small quick-start dataset.
[gearbox]                      # the nominal gearbox (Chen & Shao 2013, Table 2)
planets = 4
module_mm = 1.7
face_width_mm = 25.0
generation_pressure_angle_deg = 20.0
mesh_pressure_angle_deg = 21.34
sun     = { teeth = 30, mass_kg = 0.46,  inertia_over_r2_kg = 0.272, bearing_n_per_m = 1e8, torsional_n_per_m = 0.0 }
ring    = { teeth = 70, mass_kg = 0.588, inertia_over_r2_kg = 0.759, bearing_n_per_m = 1e8, torsional_n_per_m = 1e9 }
planet  = { teeth = 20, mass_kg = 0.177, inertia_over_r2_kg = 0.1,   bearing_n_per_m = 1e8 }
carrier = {             mass_kg = 3.0,   inertia_over_r2_kg = 1.5,   bearing_n_per_m = 1e8, torsional_n_per_m = 0.0 }

[units]                        # physical gearbox units (run r uses unit r mod count)
count = 4
transmission_error_rel_sd = 0.10   # factor 1 + sd·z, z ~ N(0,1) truncated to ±truncate_sd
bearing_stiffness_rel_sd = 0.05
damping_ratio_rel_sd = 0.10
truncate_sd = 2.0

[faults]
healthy_fraction = 0.25
location_weights = { sun = 1.0, planet = 1.0, ring = 0.0 }   # ring cracks are not modelled
tooth_index = "uniform"        # or "zero"
q0_mm = { type = "uniform", min = 0.1, max = 1.5 }
wc_ratio = { type = "choice", values = [0.5, 1.0] }
q2_mm = { type = "uniform", min = 0.0, max = 1.0 }           # 0 when wc_ratio < 1
q2_rule = "clip_to_q0"         # each q2 draw clipped to its run's q0 (default "refuse")
angle_deg = 60.0

[operating]
speed_rpm = { type = "uniform", min = 600.0, max = 1800.0 }
torque_nm = { type = "uniform", min = 150.0, max = 450.0 }
speed_profile_weights = { constant = 1.0, ramp = 0.0, sinusoidal = 0.0 }

[sensors]                      # handed to the sensor stage (SensorConfig)

[signal]
sampling_rate_hz = 20000.0
window_length = 4096
windows_per_run = 4
settle_s = 0.1

[dataset]
name = "gearsynth-quickstart"
runs = 40
seed = 1
license = "CC-BY-4.0"

[splits]
train = 0.7
val = 0.15
test = 0.15
strategies = ["stratified", "held_out_speed", "held_out_unit", "severe_to_incipient"]
speed_bins = 4
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn example_recipe_is_valid_and_samples() {
        let r = Recipe::parse(EXAMPLE_RECIPE, "example").unwrap();
        assert_eq!(r.runs, 40);
        assert_eq!(r.units.len(), 4);
        let c = r.sample_run(3).unwrap();
        assert_eq!(c.windows_per_run, 4);
        assert!((c.simulation.duration_s - 4.0 * 4096.0 / 20000.0).abs() < 1e-12);
    }
}
