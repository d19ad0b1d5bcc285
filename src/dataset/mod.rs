//! Datasets: recipes, sampling of runs, the label schema, the streaming HDF5 writer, splits,
//! merging of shards and inspection (the README's "The dataset file", "Labels", "Splits",
//! "Reproducibility"). The only module besides the CLI that touches files.
//!
//! The physics enters through one boundary, [`source::SampleSource`]: given a
//! [`recipe::RunCase`] it returns the run's windows. Everything here is tested against a
//! deterministic synthetic source (in the tests); `crate::pipeline::physics_source` is the place
//! where the real pipeline is wired.

pub mod balance;
pub mod card;
pub mod column;
pub mod generate;
pub mod h5;
pub mod inspect;
pub mod merge;
pub mod recipe;
pub mod schema;
pub mod source;
pub mod splits;
pub mod writer;

pub use generate::{generate, produce_run, GenerateOptions, GenerateSummary};
pub use recipe::{Recipe, RunCase, Strategy};
pub use schema::LabelSchema;
pub use source::{FeatureRow, RunOutput, SampleSource, Window};
pub use writer::{DatasetWriter, RunRecord, Shard};
