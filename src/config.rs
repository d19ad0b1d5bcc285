//! Typed configuration: the TOML sections (mm, degrees, rpm at the edge), their validation, and
//! the SI structures the physics uses.
//!
//! Key names are those of `datasets/chen2013.toml`. Unknown keys are refused. Every
//! validation error names the file, the dotted field and the allowed range.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{check_positive, check_range, Error, InputError, Result};
use crate::kinematics::Kinematics;
use crate::units::{deg, rpm_to_hz, MM, UM};

/// `Deserialize` for a unit enum written as one of a few strings: anything else is refused with
/// a message that names the key and every allowed value (`faults.q2_rule must be `refuse` or
/// `clip_to_q0`, got `clip``), to which the TOML reader adds the line and column. serde's
/// derived message (`unknown variant`) named the values but not the key.
/// Also gives the type `Serialize`, `NAMES`, `from_name` and `name`, so that these names are
/// written once.
macro_rules! string_choice {
    ($ty:ty, $key:literal, { $($name:literal => $variant:path),+ $(,)? }) => {
        impl $ty {
            /// The names this type is written as (in configs, recipes, labels and on the
            /// command line).
            pub const NAMES: &'static [&'static str] = &[$($name),+];

            /// The name this value is written as.
            pub fn name(self) -> &'static str {
                match self {
                    $($variant => $name,)+
                }
            }

            /// The value written as `name`, if any.
            pub fn from_name(name: &str) -> Option<Self> {
                match name {
                    $($name => Some($variant),)+
                    _ => None,
                }
            }
        }

        impl serde::Serialize for $ty {
            fn serialize<S: serde::Serializer>(
                &self,
                s: S,
            ) -> std::result::Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> serde::Deserialize<'de> for $ty {
            fn deserialize<D: serde::Deserializer<'de>>(
                d: D,
            ) -> std::result::Result<Self, D::Error> {
                let v = String::deserialize(d)?;
                <$ty>::from_name(&v).ok_or_else(|| {
                    serde::de::Error::custom(format!(
                        "{} must be {}, got `{v}`",
                        $key,
                        $crate::config::one_of(<$ty>::NAMES)
                    ))
                })
            }
        }
    };
}
pub(crate) use string_choice;

/// "`a`", "`a` or `b`", "`a`, `b` or `c`": the allowed values of a key, for messages.
pub(crate) fn one_of(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
    match quoted.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    }
}

// ---------------------------------------------------------------------------------------------
// TOML sections (edge units)
// ---------------------------------------------------------------------------------------------

/// The text of `datasets/chen2013.toml`, the paper's case ([`ConfigFile::chen2013`]).
pub const CHEN2013_TOML: &str = include_str!("../datasets/chen2013.toml");
/// A central member (sun or ring) as written in a config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CentralSection {
    /// Number of teeth.
    pub teeth: u32,
    /// Mass (kg).
    pub mass_kg: f64,
    /// Rotary inertia over base radius squared, I/r_b² (kg).
    pub inertia_over_r2_kg: f64,
    /// Translational bearing stiffness, both directions (N/m).
    pub bearing_n_per_m: f64,
    /// Torsional stiffness on u = r_b θ (N/m); 0 leaves the rotation free.
    #[serde(default)]
    pub torsional_n_per_m: f64,
}

/// The planets (all identical) as written in a config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanetSection {
    /// Number of teeth.
    pub teeth: u32,
    /// Mass (kg).
    pub mass_kg: f64,
    /// I/r_b² (kg).
    pub inertia_over_r2_kg: f64,
    /// Planet bearing stiffness k_p, radial and tangential (N/m).
    pub bearing_n_per_m: f64,
}

/// The carrier as written in a config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CarrierSection {
    /// Mass (kg).
    pub mass_kg: f64,
    /// I/r_c² with r_c the planet-centre radius (kg).
    pub inertia_over_r2_kg: f64,
    /// Translational bearing stiffness (N/m).
    pub bearing_n_per_m: f64,
    /// Torsional stiffness on u_c (N/m).
    #[serde(default)]
    pub torsional_n_per_m: f64,
}

/// Fixed mean mesh stiffnesses that replace the potential-energy model (modal studies).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshStiffnessOverride {
    /// Sun–planet mesh stiffness (N/m).
    pub sun_planet: f64,
    /// Ring–planet mesh stiffness (N/m).
    pub ring_planet: f64,
}

fn default_generation_angle() -> f64 {
    20.0
}
fn default_addendum() -> f64 {
    1.0
}
fn default_dedendum() -> f64 {
    1.25
}
fn default_damping() -> f64 {
    0.05
}
fn default_te() -> f64 {
    10.0
}
fn default_e() -> f64 {
    2.068e11
}
fn default_nu() -> f64 {
    0.3
}

/// `[gearbox]`: geometry, inertias, bearings, material, damping and transmission error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearboxSection {
    /// Number of planets N.
    pub planets: usize,
    /// Planet angles ψ_n in the carrier frame (deg); equal spacing 360°/N when absent.
    #[serde(default)]
    pub planet_angles_deg: Option<Vec<f64>>,
    /// Module (mm).
    pub module_mm: f64,
    /// Face width W (mm).
    pub face_width_mm: f64,
    /// Pressure angle of tooth generation α0 (deg); sets the involute and base radii. Default 20.
    #[serde(default = "default_generation_angle")]
    pub generation_pressure_angle_deg: f64,
    /// Line-of-action angle of the lumped model α_s = α_r (deg). Defaults to the generation angle.
    #[serde(default)]
    pub mesh_pressure_angle_deg: Option<f64>,
    /// Young's modulus E (Pa). Default 2.068e11 (steel).
    #[serde(default = "default_e")]
    pub youngs_modulus_pa: f64,
    /// Poisson ratio ν. Default 0.3.
    #[serde(default = "default_nu")]
    pub poisson_ratio: f64,
    /// Addendum coefficient h_a*. Default 1.
    #[serde(default = "default_addendum")]
    pub addendum_coefficient: f64,
    /// Dedendum coefficient h_a* + c*. Default 1.25.
    #[serde(default = "default_dedendum")]
    pub dedendum_coefficient: f64,
    /// Sun.
    pub sun: CentralSection,
    /// Ring.
    pub ring: CentralSection,
    /// Planets.
    pub planet: PlanetSection,
    /// Carrier.
    pub carrier: CarrierSection,
    /// Optional fixed mean mesh stiffnesses instead of the potential-energy model.
    #[serde(default)]
    pub mesh_stiffness_n_per_m: Option<MeshStiffnessOverride>,
    /// Sun bore radius for the fillet-foundation term (mm); see `stiffness` for the default.
    #[serde(default)]
    pub sun_bore_radius_mm: Option<f64>,
    /// Planet bore radius for the fillet-foundation term (mm); see `stiffness` for the default.
    #[serde(default)]
    pub planet_bore_radius_mm: Option<f64>,
    /// Ring rim outer radius for the ring-tooth foundation term (mm); see `stiffness`.
    #[serde(default)]
    pub ring_rim_radius_mm: Option<f64>,
    /// Modal damping ratio ζ applied to every elastic mode. Default 0.05 (paper).
    #[serde(default = "default_damping")]
    pub damping_ratio: f64,
    /// Amplitude of the unloaded transmission error e(t) at f_m (µm). Default 10 (paper).
    #[serde(default = "default_te")]
    pub transmission_error_um: f64,
    /// Also apply a planet-tooth crack to that planet's ring–planet mesh (its other flank).
    /// Default false: the paper weakens only the sun–planet mesh.
    #[serde(default)]
    pub planet_crack_on_ring_mesh: bool,
    /// Manufacturing error: tangential position error of each planet pin on the carrier (µm,
    /// positive along the planet's tangential coordinate η), planet 1 first. Default none.
    #[serde(default)]
    pub planet_tangential_error_um: Option<Vec<f64>>,
    /// Manufacturing error: radial position error of each planet pin (µm, positive outward
    /// along ζ), planet 1 first. Default none.
    #[serde(default)]
    pub planet_radial_error_um: Option<Vec<f64>>,
    /// Manufacturing error: sun run-out, the eccentricity of the sun's pitch circle about its
    /// axis (µm). Default 0.
    #[serde(default)]
    pub sun_runout_um: f64,
    /// Direction of the sun's eccentricity at t = 0 in the carrier frame, from the x axis
    /// (deg). Default 0.
    #[serde(default)]
    pub sun_runout_phase_deg: f64,
}

/// Speed-profile kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SpeedProfileKind {
    /// Constant sun speed `speed_rpm`.
    #[default]
    Constant,
    /// Linear ramp from `speed_rpm` to `speed_end_rpm` over the simulated duration.
    Ramp,
    /// `speed_rpm + speed_fluctuation_rpm · sin(2π speed_fluctuation_hz t)`.
    Sinusoidal,
}

string_choice!(SpeedProfileKind, "operating.speed_profile", {
    "constant" => SpeedProfileKind::Constant,
    "ramp" => SpeedProfileKind::Ramp,
    "sinusoidal" => SpeedProfileKind::Sinusoidal,
});

fn default_speed() -> f64 {
    1000.0
}
fn default_torque() -> f64 {
    300.0
}

/// `[operating]`: the operating condition of one run (sun input).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatingSection {
    /// Sun speed (rpm), the start speed of a ramp. Default 1000 (paper).
    #[serde(default = "default_speed")]
    pub speed_rpm: f64,
    /// Mean input torque on the sun (N·m). Default 300 (paper).
    #[serde(default = "default_torque")]
    pub torque_nm: f64,
    /// Speed profile. Default constant.
    #[serde(default)]
    pub speed_profile: SpeedProfileKind,
    /// End speed of a ramp (rpm).
    #[serde(default)]
    pub speed_end_rpm: Option<f64>,
    /// Amplitude of a sinusoidal speed fluctuation (rpm).
    #[serde(default)]
    pub speed_fluctuation_rpm: f64,
    /// Frequency of a sinusoidal speed fluctuation (Hz).
    #[serde(default)]
    pub speed_fluctuation_hz: f64,
    /// Amplitude of a sinusoidal torque fluctuation (N·m).
    #[serde(default)]
    pub torque_fluctuation_nm: f64,
    /// Frequency of the torque fluctuation (Hz).
    #[serde(default)]
    pub torque_fluctuation_hz: f64,
}

impl Default for OperatingSection {
    fn default() -> Self {
        Self {
            speed_rpm: default_speed(),
            torque_nm: default_torque(),
            speed_profile: SpeedProfileKind::Constant,
            speed_end_rpm: None,
            speed_fluctuation_rpm: 0.0,
            speed_fluctuation_hz: 0.0,
            torque_fluctuation_nm: 0.0,
            torque_fluctuation_hz: 0.0,
        }
    }
}

fn default_fs() -> f64 {
    20_000.0
}
fn default_duration() -> f64 {
    1.0
}
/// Default settling interval (s): 0.05.
///
/// Every run starts from the static deflection under the mean load; the start transient decays
/// with the modal damping. Measured on the band-limited outputs (test
/// `accuracy_contract::settling_study`, healthy chen2013 at f_m = 400 Hz, 150 and 300 N·m): the
/// change over one mesh period, relative to the RMS, of planet-1 radial acceleration is
/// 7.6e-10 at 0.02 s and ≤ 5e-12 (rounding) from 0.03 s on with the paper's damping ratio 0.05;
/// with 0.03 it is 1.1e-8 at 0.03 s and ≤ 5e-12 from 0.05 s on. 0.05 s therefore leaves no
/// measurable transient for damping ratios down to ≈ 0.03 (the decay rate scales with the
/// damping ratio: lower ones need proportionally longer).
pub fn default_settle() -> f64 {
    0.05
}
/// Default relative tolerance of the DOPRI5 time integration (`integrator = "dopri5"`; the
/// default exponential integrator has a fixed step and no tolerance): 3e-5.
///
/// Chosen on what users get, the band-limited accelerations of every DOF and the band-limited
/// mesh forces of every mesh (`antialias::simulate`, 4× oversampling), against the same outputs
/// with rtol 1e-9, over the nine cases of the accuracy contract (`tests/accuracy_contract.rs`:
/// chen2013 healthy, Crack2 H on a sun and on a planet-1 tooth, ±200 rpm ramps, a sinusoidal
/// speed fluctuation, a torque fluctuation, N = 3 and N = 5; 0.05 s settled, 0.2 s recorded;
/// test `dopri5_tolerance_study`, 2026-12-16). Worst case over all channels and cases:
///
/// | rtol | steps per simulated s | waveform error < 0.4 f_s | worst mesh line (> 5 % of largest) |
/// |------|-----------------------|--------------------------|------------------------------------|
/// | 1e-6 | 164 k                 | 2.9e-5                   | 1.6e-4                             |
/// | 1e-5 | 107 k                 | 2.6e-4                   | 2.6e-3                             |
/// | 3e-5 | 89 k                  | 6.8e-4                   | 6.4e-3                             |
/// | 1e-4 | 74 k                  | 2.5e-3                   | 1.4e-2 (fails: sun crack, sun.y)   |
/// | 3e-4 | 64 k                  | 7.8e-3                   | 4.1e-2                             |
///
/// The contract is a waveform error ≤ 0.5 % and every mesh line within 1 %; 3e-5 is the
/// loosest tolerance measured that meets it with margin (1.6× on the lines), for 1.2× fewer steps
/// than 1e-5. (An earlier study on aliased point samples, whose error is dominated by the
/// 13–21 kHz ringing that the anti-alias filter removes, had asked for 1e-5.)
pub fn default_rtol() -> f64 {
    3e-5
}

/// Time integrator of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IntegratorKind {
    /// Adaptive Dormand–Prince 5(4) at `rtol` ([`crate::integrate`]): the reference, with an
    /// error estimate; `rtol` applies to it only.
    Dopri5,
    /// Exponential integrator, exact per contact state, fixed step of at most 1/120 000 s
    /// ([`crate::expint`]): the default. Meets the accuracy contract of
    /// `tests/accuracy_contract.rs` with 2.0× fewer instructions than DOPRI5 at its default
    /// tolerance on the band-limited dataset path (callgrind, `sim_profile 1 MODE band
    /// constant`, gearsynth 0.12.0: 1.139e9 against 2.332e9).
    #[default]
    Exponential,
}

// `[simulation] integrator` in configs, `[signal] integrator` in recipes.
string_choice!(IntegratorKind, "integrator", {
    "exponential" => IntegratorKind::Exponential,
    "dopri5" => IntegratorKind::Dopri5,
});

impl IntegratorKind {
    /// Parse a name (`exponential` or `dopri5`); `Error::Input` naming `field` otherwise.
    pub fn parse(name: &str, field: &str) -> Result<Self> {
        Self::from_name(name).ok_or_else(|| {
            Error::input(
                field,
                format!("must be {}, got `{name}`", one_of(Self::NAMES)),
            )
        })
    }
}

/// `[simulation]`: output sampling and integrator settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    /// Output sampling rate (Hz). Default 20 000.
    #[serde(default = "default_fs")]
    pub sampling_rate_hz: f64,
    /// Recorded duration after settling (s). Default 1.
    #[serde(default = "default_duration")]
    pub duration_s: f64,
    /// Settling interval integrated and discarded before recording (s). Default 0.05
    /// (evidence at `default_settle`).
    #[serde(default = "default_settle")]
    pub settle_s: f64,
    /// Relative tolerance of the adaptive integrator. Default 3e-5 (evidence at `default_rtol`).
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    /// Time integrator: `"exponential"` (default, fixed step, exact per contact state) or
    /// `"dopri5"` (adaptive, at `rtol`; the reference).
    #[serde(default)]
    pub integrator: IntegratorKind,
}

impl Default for SimulationSection {
    fn default() -> Self {
        Self {
            sampling_rate_hz: default_fs(),
            duration_s: default_duration(),
            settle_s: default_settle(),
            rtol: default_rtol(),
            integrator: IntegratorKind::default(),
        }
    }
}

/// One crack as written in a config: Crack(q0, Wc/W, q2, α_c) of Chen & Shao (2013) Table 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrackSection {
    /// Crack depth at the x = W end of the face (mm).
    pub q0_mm: f64,
    /// Cracked fraction of the face width Wc/W.
    pub wc_ratio: f64,
    /// Crack depth at x = 0 when Wc = W (mm).
    pub q2_mm: f64,
    /// Inclination to the tooth centreline (deg).
    pub angle_deg: f64,
}

/// A whole config file (`datasets/chen2013.toml` and the `[gearbox]` part of recipes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigFile {
    /// `[gearbox]`.
    pub gearbox: GearboxSection,
    /// `[operating]`.
    #[serde(default)]
    pub operating: OperatingSection,
    /// `[simulation]`.
    #[serde(default)]
    pub simulation: SimulationSection,
    /// Named crack groups, e.g. `[cracks.crack2]` with cases `A`, `B`, `C`, `D`, `H`.
    #[serde(default)]
    pub cracks: BTreeMap<String, BTreeMap<String, CrackSection>>,
    /// Optional `[sensors]` table for `simulate --sensors` (the sensor stage's keys and
    /// defaults: `sensor::SensorConfig`); validated by the sensor stage.
    #[serde(default)]
    pub sensors: Option<toml::Value>,
}

// ---------------------------------------------------------------------------------------------
// SI structures
// ---------------------------------------------------------------------------------------------

/// One member of the lumped model, SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Member {
    /// Number of teeth (0 for the carrier).
    pub teeth: u32,
    /// Mass m (kg).
    pub mass: f64,
    /// I/r² (kg).
    pub inertia_over_r2: f64,
    /// Translational bearing stiffness (N/m); for the planet, k_p.
    pub bearing: f64,
    /// Torsional stiffness on u (N/m).
    pub torsional: f64,
}

/// The gearbox in SI units, validated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gearbox {
    /// Number of planets N.
    pub planets: usize,
    /// Planet angles ψ_n in the carrier frame (rad), ψ_1 first.
    pub planet_angles: Vec<f64>,
    /// True when the planets are equally spaced.
    pub equally_spaced: bool,
    /// Module (m).
    pub module: f64,
    /// Face width W (m).
    pub face_width: f64,
    /// Tooth generation pressure angle α0 (rad).
    pub generation_pressure_angle: f64,
    /// Line-of-action angle of the lumped model α_s = α_r (rad).
    pub mesh_pressure_angle: f64,
    /// Young's modulus (Pa).
    pub youngs_modulus: f64,
    /// Poisson ratio.
    pub poisson_ratio: f64,
    /// Addendum coefficient.
    pub addendum_coefficient: f64,
    /// Dedendum coefficient.
    pub dedendum_coefficient: f64,
    /// Sun.
    pub sun: Member,
    /// Ring.
    pub ring: Member,
    /// Planet.
    pub planet: Member,
    /// Carrier (teeth = 0, bearing/torsional as given).
    pub carrier: Member,
    /// Fixed mean mesh stiffnesses, when given.
    pub mesh_stiffness_override: Option<MeshStiffnessOverride>,
    /// Sun bore radius (m), if given.
    pub sun_bore_radius: Option<f64>,
    /// Planet bore radius (m), if given.
    pub planet_bore_radius: Option<f64>,
    /// Ring rim outer radius (m), if given.
    pub ring_rim_radius: Option<f64>,
    /// Modal damping ratio ζ.
    pub damping_ratio: f64,
    /// Transmission-error amplitude (m).
    pub transmission_error: f64,
    /// Apply a planet crack also to its ring–planet mesh.
    pub planet_crack_on_ring_mesh: bool,
    /// Planet pin position errors (tangential along η, radial along ζ) (m), per planet.
    pub planet_position_error: Vec<[f64; 2]>,
    /// Sun run-out: eccentricity of the sun's pitch circle (m).
    pub sun_runout: f64,
    /// Direction of the sun's eccentricity at t = 0 in the carrier frame (rad).
    pub sun_runout_phase: f64,
}

impl Gearbox {
    /// True when any manufacturing error (planet pin position errors, sun run-out) is set.
    pub fn has_manufacturing_errors(&self) -> bool {
        self.sun_runout != 0.0
            || self
                .planet_position_error
                .iter()
                .any(|e| e[0] != 0.0 || e[1] != 0.0)
    }

    /// Pitch radius mZ/2 (m).
    pub fn pitch_radius(&self, teeth: u32) -> f64 {
        self.module * teeth as f64 / 2.0
    }

    /// Base radius R_b = (mZ/2) cos α0 (m) — the radius r_j of u_j = r_j θ_j for gears.
    pub fn base_radius(&self, teeth: u32) -> f64 {
        self.pitch_radius(teeth) * self.generation_pressure_angle.cos()
    }

    /// Radius of the planet centres (carrier arm) r_c = m (Z_s + Z_p)/2 (m).
    pub fn carrier_radius(&self) -> f64 {
        self.module * (self.sun.teeth + self.planet.teeth) as f64 / 2.0
    }

    /// Characteristic frequencies at a sun speed in rpm.
    pub fn kinematics(&self, sun_rpm: f64) -> Kinematics {
        Kinematics::new(
            self.sun.teeth,
            self.ring.teeth,
            self.planet.teeth,
            self.planets,
            rpm_to_hz(sun_rpm),
        )
    }

    /// Validate a `[gearbox]` section and convert it to SI.
    pub fn from_section(s: &GearboxSection) -> Result<Self> {
        let f = |name: &str| format!("gearbox.{name}");
        if !(1..=12).contains(&s.planets) {
            return Err(Error::input(
                f("planets"),
                format!("must be an integer in [1, 12], got {}", s.planets),
            ));
        }
        check_range(&f("module_mm"), s.module_mm, 0.1, 50.0, "mm")?;
        check_range(&f("face_width_mm"), s.face_width_mm, 0.5, 2000.0, "mm")?;
        check_range(
            &f("generation_pressure_angle_deg"),
            s.generation_pressure_angle_deg,
            10.0,
            35.0,
            "deg",
        )?;
        let mesh_angle = s
            .mesh_pressure_angle_deg
            .unwrap_or(s.generation_pressure_angle_deg);
        check_range(&f("mesh_pressure_angle_deg"), mesh_angle, 10.0, 35.0, "deg")?;
        check_range(
            &f("youngs_modulus_pa"),
            s.youngs_modulus_pa,
            1e9,
            1e13,
            "Pa",
        )?;
        check_range(&f("poisson_ratio"), s.poisson_ratio, 0.0, 0.49, "")?;
        check_range(
            &f("addendum_coefficient"),
            s.addendum_coefficient,
            0.5,
            1.5,
            "",
        )?;
        check_range(
            &f("dedendum_coefficient"),
            s.dedendum_coefficient,
            s.addendum_coefficient + 0.05,
            2.0,
            "(must exceed addendum_coefficient)",
        )?;
        for (name, teeth, lo, hi) in [
            ("sun.teeth", s.sun.teeth, 12, 500),
            ("planet.teeth", s.planet.teeth, 12, 500),
            ("ring.teeth", s.ring.teeth, 36, 1500),
        ] {
            if teeth < lo || teeth > hi {
                return Err(Error::input(
                    f(name),
                    format!("must be an integer in [{lo}, {hi}], got {teeth}"),
                ));
            }
        }
        if s.ring.teeth != s.sun.teeth + 2 * s.planet.teeth {
            return Err(Error::input(
                f("ring.teeth"),
                format!(
                    "must equal sun.teeth + 2·planet.teeth = {} for standard (unshifted) gears, got {}",
                    s.sun.teeth + 2 * s.planet.teeth,
                    s.ring.teeth
                ),
            ));
        }
        let member = |name: &str, m: f64, i: f64, kb: f64, kt: f64| -> Result<()> {
            check_positive(&f(&format!("{name}.mass_kg")), m, 1e5, "kg")?;
            check_positive(&f(&format!("{name}.inertia_over_r2_kg")), i, 1e5, "kg")?;
            check_range(&f(&format!("{name}.bearing_n_per_m")), kb, 0.0, 1e13, "N/m")?;
            check_range(
                &f(&format!("{name}.torsional_n_per_m")),
                kt,
                0.0,
                1e13,
                "N/m",
            )
        };
        member(
            "sun",
            s.sun.mass_kg,
            s.sun.inertia_over_r2_kg,
            s.sun.bearing_n_per_m,
            s.sun.torsional_n_per_m,
        )?;
        member(
            "ring",
            s.ring.mass_kg,
            s.ring.inertia_over_r2_kg,
            s.ring.bearing_n_per_m,
            s.ring.torsional_n_per_m,
        )?;
        member(
            "carrier",
            s.carrier.mass_kg,
            s.carrier.inertia_over_r2_kg,
            s.carrier.bearing_n_per_m,
            s.carrier.torsional_n_per_m,
        )?;
        check_positive(&f("planet.mass_kg"), s.planet.mass_kg, 1e5, "kg")?;
        check_positive(
            &f("planet.inertia_over_r2_kg"),
            s.planet.inertia_over_r2_kg,
            1e5,
            "kg",
        )?;
        check_positive(
            &f("planet.bearing_n_per_m"),
            s.planet.bearing_n_per_m,
            1e13,
            "N/m",
        )?;
        if let Some(o) = &s.mesh_stiffness_n_per_m {
            check_positive(
                &f("mesh_stiffness_n_per_m.sun_planet"),
                o.sun_planet,
                1e13,
                "N/m",
            )?;
            check_positive(
                &f("mesh_stiffness_n_per_m.ring_planet"),
                o.ring_planet,
                1e13,
                "N/m",
            )?;
        }
        check_range(&f("damping_ratio"), s.damping_ratio, 0.0, 0.5, "")?;
        check_range(
            &f("transmission_error_um"),
            s.transmission_error_um,
            0.0,
            1000.0,
            "µm",
        )?;
        let n = s.planets;
        // Manufacturing errors: |error| ≤ 200 µm (ISO 1328 / AGMA 2015 tolerances of ground and
        // hobbed gears are 5–50 µm; larger values are no longer small against the tooth).
        let per_planet = |name: &str, v: &Option<Vec<f64>>| -> Result<Vec<f64>> {
            match v {
                None => Ok(vec![0.0; n]),
                Some(v) => {
                    if v.len() != n {
                        return Err(Error::input(
                            f(name),
                            format!("needs one value per planet ({n}), got {}", v.len()),
                        ));
                    }
                    for (i, x) in v.iter().enumerate() {
                        check_range(&format!("gearbox.{name}[{i}]"), *x, -200.0, 200.0, "µm")?;
                    }
                    Ok(v.iter().map(|x| x * UM).collect())
                }
            }
        };
        let tangential = per_planet("planet_tangential_error_um", &s.planet_tangential_error_um)?;
        let radial = per_planet("planet_radial_error_um", &s.planet_radial_error_um)?;
        let planet_position_error: Vec<[f64; 2]> = tangential
            .iter()
            .zip(&radial)
            .map(|(t, r)| [*t, *r])
            .collect();
        check_range(&f("sun_runout_um"), s.sun_runout_um, 0.0, 200.0, "µm")?;
        check_range(
            &f("sun_runout_phase_deg"),
            s.sun_runout_phase_deg,
            -360.0,
            360.0,
            "deg",
        )?;
        let (planet_angles, equally_spaced) = match &s.planet_angles_deg {
            None => {
                let sum = s.sun.teeth + s.ring.teeth;
                if sum % n as u32 != 0 {
                    return Err(Error::input(
                        f("planets"),
                        format!(
                            "equal spacing needs (sun.teeth + ring.teeth)/planets to be an integer; \
                             ({} + {})/{} is not (allowed planet counts: {}); or give planet_angles_deg",
                            s.sun.teeth,
                            s.ring.teeth,
                            n,
                            (1..=12u32)
                                .filter(|k| sum % k == 0)
                                .map(|k| k.to_string())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    ));
                }
                (
                    (0..n)
                        .map(|i| 2.0 * std::f64::consts::PI * i as f64 / n as f64)
                        .collect(),
                    true,
                )
            }
            Some(a) => {
                if a.len() != n {
                    return Err(Error::input(
                        f("planet_angles_deg"),
                        format!("must list exactly planets = {n} angles, got {}", a.len()),
                    ));
                }
                for (i, &x) in a.iter().enumerate() {
                    check_range(
                        &f(&format!("planet_angles_deg[{i}]")),
                        x,
                        0.0,
                        359.999,
                        "deg",
                    )?;
                    if i > 0 && x <= a[i - 1] {
                        return Err(Error::input(
                            f("planet_angles_deg"),
                            "must be strictly increasing",
                        ));
                    }
                }
                let eq = a
                    .iter()
                    .enumerate()
                    .all(|(i, &x)| (x - a[0] - 360.0 * i as f64 / n as f64).abs() < 1e-9);
                (a.iter().map(|&x| deg(x)).collect(), eq)
            }
        };
        for (name, v) in [
            ("sun_bore_radius_mm", s.sun_bore_radius_mm),
            ("planet_bore_radius_mm", s.planet_bore_radius_mm),
            ("ring_rim_radius_mm", s.ring_rim_radius_mm),
        ] {
            if let Some(v) = v {
                check_positive(&f(name), v, 1e4, "mm")?;
            }
        }
        let mm = |x: Option<f64>| x.map(|v| v * MM);
        let gb = Self {
            planets: n,
            planet_angles,
            equally_spaced,
            module: s.module_mm * MM,
            face_width: s.face_width_mm * MM,
            generation_pressure_angle: deg(s.generation_pressure_angle_deg),
            mesh_pressure_angle: deg(mesh_angle),
            youngs_modulus: s.youngs_modulus_pa,
            poisson_ratio: s.poisson_ratio,
            addendum_coefficient: s.addendum_coefficient,
            dedendum_coefficient: s.dedendum_coefficient,
            sun: Member {
                teeth: s.sun.teeth,
                mass: s.sun.mass_kg,
                inertia_over_r2: s.sun.inertia_over_r2_kg,
                bearing: s.sun.bearing_n_per_m,
                torsional: s.sun.torsional_n_per_m,
            },
            ring: Member {
                teeth: s.ring.teeth,
                mass: s.ring.mass_kg,
                inertia_over_r2: s.ring.inertia_over_r2_kg,
                bearing: s.ring.bearing_n_per_m,
                torsional: s.ring.torsional_n_per_m,
            },
            planet: Member {
                teeth: s.planet.teeth,
                mass: s.planet.mass_kg,
                inertia_over_r2: s.planet.inertia_over_r2_kg,
                bearing: s.planet.bearing_n_per_m,
                torsional: 0.0,
            },
            carrier: Member {
                teeth: 0,
                mass: s.carrier.mass_kg,
                inertia_over_r2: s.carrier.inertia_over_r2_kg,
                bearing: s.carrier.bearing_n_per_m,
                torsional: s.carrier.torsional_n_per_m,
            },
            mesh_stiffness_override: s.mesh_stiffness_n_per_m,
            sun_bore_radius: mm(s.sun_bore_radius_mm),
            planet_bore_radius: mm(s.planet_bore_radius_mm),
            ring_rim_radius: mm(s.ring_rim_radius_mm),
            damping_ratio: s.damping_ratio,
            transmission_error: s.transmission_error_um * UM,
            planet_crack_on_ring_mesh: s.planet_crack_on_ring_mesh,
            planet_position_error,
            sun_runout: s.sun_runout_um * UM,
            sun_runout_phase: s.sun_runout_phase_deg.to_radians(),
        };
        // Planets that physically overlap are no gearbox.
        crate::geometry::check_planet_clearance(&gb)?;
        Ok(gb)
    }
}

/// Validated operating condition, SI (rad/s and N·m on the sun).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Operating {
    /// Sun speed at t = 0 (rpm, kept in rpm for labels).
    pub speed_rpm: f64,
    /// Mean sun torque (N·m).
    pub torque_nm: f64,
    /// Speed profile kind.
    pub speed_profile: SpeedProfileKind,
    /// Ramp end speed (rpm); equals `speed_rpm` unless the profile is a ramp.
    pub speed_end_rpm: f64,
    /// Sinusoidal speed fluctuation amplitude (rpm).
    pub speed_fluctuation_rpm: f64,
    /// Sinusoidal speed fluctuation frequency (Hz).
    pub speed_fluctuation_hz: f64,
    /// Torque fluctuation amplitude (N·m).
    pub torque_fluctuation_nm: f64,
    /// Torque fluctuation frequency (Hz).
    pub torque_fluctuation_hz: f64,
}

impl Operating {
    /// Validate an `[operating]` section.
    pub fn from_section(s: &OperatingSection) -> Result<Self> {
        let f = |name: &str| format!("operating.{name}");
        check_range(&f("speed_rpm"), s.speed_rpm, 1.0, 30_000.0, "rpm")?;
        check_range(&f("torque_nm"), s.torque_nm, 0.0, 1e6, "N·m")?;
        let end = match s.speed_profile {
            SpeedProfileKind::Ramp => {
                let e = s.speed_end_rpm.ok_or_else(|| {
                    Error::input(
                        f("speed_end_rpm"),
                        "is required when speed_profile = \"ramp\"",
                    )
                })?;
                check_range(&f("speed_end_rpm"), e, 1.0, 30_000.0, "rpm")?;
                e
            }
            _ => s.speed_rpm,
        };
        check_range(
            &f("speed_fluctuation_rpm"),
            s.speed_fluctuation_rpm,
            0.0,
            0.5 * s.speed_rpm,
            "rpm (at most half of speed_rpm)",
        )?;
        check_range(
            &f("speed_fluctuation_hz"),
            s.speed_fluctuation_hz,
            0.0,
            1000.0,
            "Hz",
        )?;
        if s.speed_profile == SpeedProfileKind::Sinusoidal
            && (s.speed_fluctuation_rpm == 0.0 || s.speed_fluctuation_hz == 0.0)
        {
            return Err(Error::input(
                f("speed_profile"),
                "\"sinusoidal\" needs speed_fluctuation_rpm > 0 and speed_fluctuation_hz > 0",
            ));
        }
        check_range(
            &f("torque_fluctuation_nm"),
            s.torque_fluctuation_nm,
            0.0,
            s.torque_nm.max(0.0),
            "N·m (at most torque_nm)",
        )?;
        check_range(
            &f("torque_fluctuation_hz"),
            s.torque_fluctuation_hz,
            0.0,
            5000.0,
            "Hz",
        )?;
        Ok(Self {
            speed_rpm: s.speed_rpm,
            torque_nm: s.torque_nm,
            speed_profile: s.speed_profile,
            speed_end_rpm: end,
            speed_fluctuation_rpm: if s.speed_profile == SpeedProfileKind::Sinusoidal {
                s.speed_fluctuation_rpm
            } else {
                0.0
            },
            speed_fluctuation_hz: s.speed_fluctuation_hz,
            torque_fluctuation_nm: s.torque_fluctuation_nm,
            torque_fluctuation_hz: s.torque_fluctuation_hz,
        })
    }

    /// The paper's operating point: 1000 rpm, 300 N·m, constant.
    pub fn chen2013() -> Self {
        Self::from_section(&OperatingSection::default()).expect("default operating is valid")
    }
}

/// Validated simulation settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Simulation {
    /// Output sampling rate (Hz).
    pub sampling_rate_hz: f64,
    /// Recorded duration (s).
    pub duration_s: f64,
    /// Discarded settling interval (s).
    pub settle_s: f64,
    /// Integrator relative tolerance (DOPRI5 only).
    pub rtol: f64,
    /// Time integrator.
    pub integrator: IntegratorKind,
}

impl Simulation {
    /// Validate a `[simulation]` section.
    pub fn from_section(s: &SimulationSection) -> Result<Self> {
        let f = |name: &str| format!("simulation.{name}");
        check_range(&f("sampling_rate_hz"), s.sampling_rate_hz, 100.0, 1e6, "Hz")?;
        check_range(&f("duration_s"), s.duration_s, 1e-3, 3600.0, "s")?;
        check_range(&f("settle_s"), s.settle_s, 0.0, 60.0, "s")?;
        check_range(&f("rtol"), s.rtol, 1e-12, 1e-2, "")?;
        Ok(Self {
            sampling_rate_hz: s.sampling_rate_hz,
            duration_s: s.duration_s,
            settle_s: s.settle_s,
            rtol: s.rtol,
            integrator: s.integrator,
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Cracks and fault specs
// ---------------------------------------------------------------------------------------------

/// A root crack, SI: Crack(q0, Wc/W, q2, α_c) of Chen & Shao (2013) Sec. 2.2, Eqs. 18–19.
///
/// Depth profile along the width x ∈ [0, W]:
/// - Wc < W (then q2 = 0): q(x) = q0 √((x + Wc − W)/Wc) on [W − Wc, W], 0 elsewhere (Eq. 18);
/// - Wc = W: q(x) = √((q0² − q2²) x/W + q2²) (Eq. 19).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Crack {
    /// Depth at x = W (m).
    pub q0: f64,
    /// Cracked width fraction Wc/W ∈ [0, 1].
    pub wc_ratio: f64,
    /// Depth at x = 0 when Wc = W (m), 0 ≤ q2 ≤ q0.
    pub q2: f64,
    /// Inclination to the tooth centreline α_c (rad).
    pub angle: f64,
}

impl Crack {
    /// Validate a crack given in edge units (mm, ratio, mm, deg). `field` prefixes messages.
    ///
    /// Checks that need the tooth geometry (crack through the tooth) are made by the stiffness
    /// module when the crack is placed on a gear.
    pub fn from_mm_deg(
        field: &str,
        q0_mm: f64,
        wc: f64,
        q2_mm: f64,
        angle_deg: f64,
    ) -> Result<Self> {
        check_range(&format!("{field}.q0_mm"), q0_mm, 0.0, 100.0, "mm")?;
        check_range(&format!("{field}.wc_ratio"), wc, 0.0, 1.0, "")?;
        check_range(
            &format!("{field}.q2_mm"),
            q2_mm,
            0.0,
            q0_mm,
            "mm (0 ≤ q2 ≤ q0)",
        )?;
        check_range(&format!("{field}.angle_deg"), angle_deg, 0.0, 89.0, "deg")?;
        if wc < 1.0 && q2_mm > 0.0 {
            return Err(Error::input(
                format!("{field}.q2_mm"),
                format!(
                    "must be 0 when wc_ratio < 1 (Eq. 18 of Chen & Shao 2013), got {q2_mm} with wc_ratio = {wc}"
                ),
            ));
        }
        Ok(Self {
            q0: q0_mm * MM,
            wc_ratio: wc,
            q2: q2_mm * MM,
            angle: deg(angle_deg),
        })
    }

    /// True when the crack has no extent (Table 1 case A): it leaves the tooth healthy.
    pub fn is_null(&self) -> bool {
        self.q0 == 0.0 || self.wc_ratio == 0.0
    }

    /// Crack depth q(x) along the crack at position x ∈ [0, W] across the face (m), Eqs. 18–19.
    pub fn depth_at(&self, x: f64, face_width: f64) -> f64 {
        if self.is_null() {
            return 0.0;
        }
        if self.wc_ratio < 1.0 {
            let wc = self.wc_ratio * face_width;
            let start = face_width - wc;
            if x <= start {
                0.0
            } else {
                self.q0 * ((x - start) / wc).clamp(0.0, 1.0).sqrt()
            }
        } else {
            let xi = (x / face_width).clamp(0.0, 1.0);
            ((self.q0 * self.q0 - self.q2 * self.q2) * xi + self.q2 * self.q2).sqrt()
        }
    }

    /// Maximum depth over the face (m): q0 (depth grows toward x = W in both forms).
    pub fn max_depth(&self) -> f64 {
        if self.is_null() {
            0.0
        } else {
            self.q0
        }
    }
}

/// Which tooth carries the crack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum CrackSite {
    /// A sun tooth (index 0..Z_s).
    Sun {
        /// Tooth index on the sun.
        tooth: u32,
    },
    /// A tooth of planet `planet` (0-based; `planet1` in specs is index 0).
    Planet {
        /// Planet index, 0-based.
        planet: usize,
        /// Tooth index on that planet.
        tooth: u32,
    },
}

/// A localized fault: a crack on one tooth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fault {
    /// Where.
    pub site: CrackSite,
    /// The crack.
    pub crack: Crack,
    /// The config name it came from, e.g. `crack2.Ds`.
    pub name: Option<String>,
}

impl ConfigFile {
    /// Parse a config from TOML text; `source` names the file in errors.
    pub fn parse(text: &str, source: &str) -> Result<Self> {
        toml::from_str::<ConfigFile>(text)
            .map_err(|e| crate::error::toml_error(&e, text, source, "config"))
    }

    /// Read and parse a config file.
    pub fn load(path: &Path) -> Result<Self> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            Error::Input(InputError::new(
                "--config",
                format!("cannot read {source}: {e}"),
            ))
        })?;
        Self::from_text(&text, &source)
    }

    /// The shipped config of Chen & Shao (2013) (`datasets/chen2013.toml`: the Table 2
    /// gearbox, the paper's operating point and its named cracks), parsed but not validated,
    /// for tests, benchmarks and examples that start from the paper's case.
    pub fn chen2013() -> Self {
        Self::parse(CHEN2013_TOML, "datasets/chen2013.toml")
            .expect("datasets/chen2013.toml parses (tests/config.rs checks it)")
    }

    /// Parse and validate config text read from `source` (a name for messages).
    pub fn from_text(text: &str, source: &str) -> Result<Self> {
        let cfg = Self::parse(text, source)?;
        cfg.validate().map_err(|e| e.in_file(source))?;
        Ok(cfg)
    }

    /// Validate every section (gearbox, operating, simulation, crack catalogue).
    pub fn validate(&self) -> Result<()> {
        Gearbox::from_section(&self.gearbox)?;
        Operating::from_section(&self.operating)?;
        Simulation::from_section(&self.simulation)?;
        if let Some(v) = &self.sensors {
            crate::sensor::SensorConfig::from_value(v)?;
        }
        for (group, cases) in &self.cracks {
            for (case, c) in cases {
                Crack::from_mm_deg(
                    &format!("cracks.{group}.{case}"),
                    c.q0_mm,
                    c.wc_ratio,
                    c.q2_mm,
                    c.angle_deg,
                )?;
            }
        }
        Ok(())
    }

    /// The SI gearbox.
    pub fn gearbox(&self) -> Result<Gearbox> {
        Gearbox::from_section(&self.gearbox)
    }

    /// The operating condition.
    pub fn operating(&self) -> Result<Operating> {
        Operating::from_section(&self.operating)
    }

    /// The simulation settings.
    pub fn simulation(&self) -> Result<Simulation> {
        Simulation::from_section(&self.simulation)
    }

    /// Resolve a fault spec (the README's "Commands"): `healthy`, `sun:Q0,WC,Q2,ANGLE`,
    /// `planetK:Q0,WC,Q2,ANGLE` (mm, ratio, mm, deg; K from 1) or a named case `sun:crack2.Ds`,
    /// `planet1:crack2.Dp` (the trailing s/p must match the location; `crack2.D` is also accepted).
    /// A tooth index other than 0 is written `sun#5:…` or `planet2#7:…`.
    /// Returns `None` for a healthy gearbox.
    pub fn fault(&self, spec: &str) -> Result<Option<Fault>> {
        parse_fault(spec, self)
    }
}

fn parse_fault(spec: &str, cfg: &ConfigFile) -> Result<Option<Fault>> {
    let spec = spec.trim();
    let field = "--fault";
    let usage =
        "expected healthy, sun:Q0,WC,Q2,ANGLE, planetK:Q0,WC,Q2,ANGLE (mm, ratio, mm, deg) \
                 or a named case such as sun:crack2.Ds";
    if spec.eq_ignore_ascii_case("healthy") {
        return Ok(None);
    }
    let (loc, rest) = spec
        .split_once(':')
        .ok_or_else(|| Error::input(field, format!("'{spec}': {usage}")))?;
    let (loc_name, tooth) = match loc.split_once('#') {
        Some((l, t)) => (
            l,
            t.parse::<u32>().map_err(|_| {
                Error::input(
                    field,
                    format!("tooth index '{t}' in '{spec}' is not a whole number"),
                )
            })?,
        ),
        None => (loc, 0),
    };
    let planets = cfg.gearbox.planets;
    let (site, suffix) = if loc_name == "sun" {
        if tooth >= cfg.gearbox.sun.teeth {
            return Err(Error::input(
                field,
                format!(
                    "sun tooth index must be in [0, {}], got {tooth}",
                    cfg.gearbox.sun.teeth - 1
                ),
            ));
        }
        (CrackSite::Sun { tooth }, 's')
    } else if let Some(k) = loc_name.strip_prefix("planet") {
        let k: usize = k.parse().map_err(|_| {
            Error::input(
                field,
                format!("'{loc_name}': planet number must follow 'planet', e.g. planet1"),
            )
        })?;
        if k < 1 || k > planets {
            return Err(Error::input(
                field,
                format!("planet number must be in [1, {planets}], got {k}"),
            ));
        }
        if tooth >= cfg.gearbox.planet.teeth {
            return Err(Error::input(
                field,
                format!(
                    "planet tooth index must be in [0, {}], got {tooth}",
                    cfg.gearbox.planet.teeth - 1
                ),
            ));
        }
        (
            CrackSite::Planet {
                planet: k - 1,
                tooth,
            },
            'p',
        )
    } else {
        return Err(Error::input(
            field,
            format!("location '{loc_name}' must be sun or planetK (K in 1..{planets}); {usage}"),
        ));
    };
    let rest = rest.trim();
    if rest.contains(',') {
        let v: Vec<f64> = rest
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| {
                Error::input(field, format!("'{rest}': four numbers expected; {usage}"))
            })?;
        if v.len() != 4 {
            return Err(Error::input(
                field,
                format!(
                    "'{rest}': four numbers Q0,WC,Q2,ANGLE expected, got {}",
                    v.len()
                ),
            ));
        }
        let crack = Crack::from_mm_deg(field, v[0], v[1], v[2], v[3])?;
        return Ok(Some(Fault {
            site,
            crack,
            name: None,
        }));
    }
    let (group, case) = rest
        .split_once('.')
        .ok_or_else(|| Error::input(field, format!("'{rest}': {usage}")))?;
    let mut case_name = case.to_string();
    if case.len() == 2 {
        let last = case.chars().last().unwrap_or(' ');
        if last == 's' || last == 'p' {
            if last != suffix {
                return Err(Error::input(
                    field,
                    format!(
                        "case '{case}' is a {} case but the location is '{loc_name}'",
                        if last == 's' { "sun" } else { "planet" }
                    ),
                ));
            }
            case_name = case[..1].to_string();
        }
    }
    let cases = cfg.cracks.get(group).ok_or_else(|| {
        Error::input(
            field,
            format!(
                "no crack group '{group}' in the config (available: {})",
                cfg.cracks.keys().cloned().collect::<Vec<_>>().join(", ")
            ),
        )
    })?;
    let c = cases.get(&case_name).ok_or_else(|| {
        Error::input(
            field,
            format!(
                "no case '{case_name}' in crack group '{group}' (available: {})",
                cases.keys().cloned().collect::<Vec<_>>().join(", ")
            ),
        )
    })?;
    let crack = Crack::from_mm_deg(
        &format!("cracks.{group}.{case_name}"),
        c.q0_mm,
        c.wc_ratio,
        c.q2_mm,
        c.angle_deg,
    )?;
    Ok(Some(Fault {
        site,
        crack,
        name: Some(format!("{group}.{case_name}{suffix}")),
    }))
}
