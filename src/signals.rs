//! The data a simulation hands to the sensor model, the features and the writers.
//!
//! Pure data, no I/O. Coordinates follow the lumped model (docs/phasing.md): per member x, y, u in
//! the rotating carrier frame (planets: radial ζ, tangential η, u), u = r θ on the base radius.

use serde::Serialize;

use crate::kinematics::Kinematics;

/// Counters of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct IntegrationStats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Right-hand-side evaluations (the exponential integrator: one mesh-input evaluation per
    /// step).
    pub rhs_evals: u64,
    /// Contact states diagonalised (exponential integrator; 0 for DOPRI5).
    pub contact_states: u64,
}

/// Uniformly sampled output of one simulated run (after the settling interval).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimResult {
    /// Output sampling rate (Hz).
    pub sampling_rate_hz: f64,
    /// Time of sample 0 (s), measured from the start of integration (settling included).
    pub t0: f64,
    /// Degree-of-freedom names in model order, e.g. `carrier.x`, `sun.u`, `planet1.zeta`.
    pub dof_names: Vec<String>,
    /// Displacement per DOF (m), `[dof][sample]`, relative to the rigid-body motion.
    pub displacement: Vec<Vec<f64>>,
    /// Velocity per DOF (m/s), `[dof][sample]`.
    pub velocity: Vec<Vec<f64>>,
    /// Acceleration per DOF (m/s²), `[dof][sample]`, in the rotating frame coordinates.
    pub acceleration: Vec<Vec<f64>>,
    /// Mesh names, e.g. `sun-planet1`, `ring-planet1`.
    pub mesh_names: Vec<String>,
    /// Dynamic mesh force along each line of action (N), `[mesh][sample]`.
    pub mesh_force: Vec<Vec<f64>>,
    /// Mesh stiffness seen by each mesh (N/m), `[mesh][sample]`.
    pub mesh_stiffness: Vec<Vec<f64>>,
    /// Carrier angle in the fixed frame θ_c(t) (rad), nominal plus vibratory, per sample.
    pub carrier_angle: Vec<f64>,
    /// Sun angle in the fixed frame θ_s(t) (rad), per sample.
    pub sun_angle: Vec<f64>,
    /// Planet angles ψ_n in the carrier frame (rad).
    pub planet_angles: Vec<f64>,
    /// Characteristic frequencies at the run's initial sun speed.
    pub kinematics: Kinematics,
    /// Integrator counters.
    pub stats: IntegrationStats,
}

impl SimResult {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.carrier_angle.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.carrier_angle.is_empty()
    }

    /// Index of a DOF by name.
    pub fn dof(&self, name: &str) -> Option<usize> {
        self.dof_names.iter().position(|n| n == name)
    }

    /// Sample times (s) from t0.
    pub fn times(&self) -> Vec<f64> {
        (0..self.len())
            .map(|i| self.t0 + i as f64 / self.sampling_rate_hz)
            .collect()
    }
}

/// The series of a [`SimResult`] a consumer reads, by DOF and mesh name. The band-limited
/// simulation ([`crate::antialias::simulate_outputs`]) filters only these and leaves every other
/// series empty: the sensor model reads 15 of the 71 series of a four-planet gearbox.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct OutputSet {
    /// DOFs whose displacement is needed.
    pub displacement: Vec<String>,
    /// DOFs whose velocity is needed.
    pub velocity: Vec<String>,
    /// DOFs whose acceleration is needed.
    pub acceleration: Vec<String>,
    /// Meshes whose force is needed.
    pub mesh_force: Vec<String>,
    /// Whether the mesh-stiffness point samples are needed (the sensor model does not read
    /// them; each costs one evaluation of every mesh's stiffness at the reported state).
    pub mesh_stiffness: bool,
}

impl OutputSet {
    /// Add names to a list, once each.
    pub fn add(list: &mut Vec<String>, names: &[&str]) {
        for n in names {
            if !list.iter().any(|m| m == n) {
                list.push((*n).to_string());
            }
        }
    }

    /// Per-index masks for the given DOF and mesh names: (displacement, velocity, acceleration,
    /// mesh force).
    pub fn masks(&self, dof_names: &[String], mesh_names: &[String]) -> [Vec<bool>; 4] {
        let mask = |names: &[String], want: &[String]| -> Vec<bool> {
            names.iter().map(|n| want.contains(n)).collect()
        };
        [
            mask(dof_names, &self.displacement),
            mask(dof_names, &self.velocity),
            mask(dof_names, &self.acceleration),
            mask(mesh_names, &self.mesh_force),
        ]
    }
}
