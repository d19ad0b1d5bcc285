//! The boundary between the dataset machinery and the physics: a [`SampleSource`] turns one
//! [`RunCase`] into its windows (signals, tach, features and the physics-derived labels).
//!
//! The writer, splits, merge, inspect and the CLI only see this trait. The physics source
//! (stiffness → simulate → sensor → features) is wired in `crate::pipeline::physics_source`
//! (the dataset layer does not depend on the physics: the layers point one way).

use crate::dataset::recipe::RunCase;
use crate::error::Result;

/// One feature group of one window: the row of `/features/<name>` for that sample (name,
/// names, units, formulas, references and the values of this window), exactly the features
/// stage's [`FeatureGroup`](crate::features::FeatureGroup).
pub use crate::features::FeatureGroup as FeatureRow;

/// One window (one dataset sample) of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// Signals, channel-major: `channels[c * length + k]`, `n_channels × length` values.
    pub vibration: Vec<f32>,
    /// Optional tach channel (`length` values).
    pub tach: Option<Vec<f32>>,
    /// Feature rows (same groups, in the same order, for every window of every run).
    pub features: Vec<FeatureRow>,
    /// Extra per-window metadata (name, value), stored in `/meta/<name>` (same names every run).
    pub meta: Vec<(String, f64)>,
}

/// The windows of one run and what the physics learned about it.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// Channel names.
    pub channel_names: Vec<String>,
    /// Channel units (e.g. "m/s^2").
    pub channel_units: Vec<String>,
    /// Unit of the tach channel (when present).
    pub tach_unit: Option<String>,
    /// Sampling rate of the signals (Hz).
    pub sampling_rate_hz: f64,
    /// Severity of the run's fault in [0, 1]: 1 − K_min,cracked / K_min,healthy of the faulted
    /// mesh (0 when healthy).
    pub severity: f64,
    /// Per-run metadata (name, value) for /meta, e.g. SNR per channel, f_m (same names every run).
    pub meta: Vec<(String, f64)>,
    /// `windows_per_run` windows of `window_length` samples each.
    pub windows: Vec<Window>,
}

/// Produces the windows of a run. Must be deterministic in the case (its seeds included) so
/// that a dataset is identical for any thread count and shard layout.
pub trait SampleSource: Sync {
    /// Simulate and measure one run.
    fn run(&self, case: &RunCase) -> Result<RunOutput>;

    /// Rough cost of [`SampleSource::run`] for `case`, in any unit common to all runs: only
    /// the order in which [`crate::dataset::generate()`] starts runs depends on it (costliest
    /// first within each group of runs it may hold at once, so that no long run starts last),
    /// never their content. All runs cost the same unless a source says otherwise.
    fn relative_cost(&self, _case: &RunCase) -> f64 {
        1.0
    }
}
