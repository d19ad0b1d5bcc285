//! # gearsynth
//!
//! Labelled synthetic vibration datasets of planetary gearboxes with tooth root cracks.
//!
//! Model of record: Z. Chen and Y. Shao (2013), "Dynamic Features of a Planetary Gear System With
//! Tooth Crack Under Different Sizes and Inclination Angles", J. Vib. Acoust. 135(3), 031004:
//! potential-energy mesh stiffness with a root crack whose depth varies along the face width,
//! coupled into the lumped 3(N+3)-DOF planetary model of Lin & Parker (1999) in the rotating
//! carrier frame.
//!
//! Pipeline (each stage a module with typed inputs/outputs and no I/O):
//! [`config`] → [`geometry`] → [`stiffness`] → [`model`] → [`integrate`]/[`simulate`] →
//! [`sensor`] → [`features`] → [`dataset`] (the only writer, with the CLI).
//!
//! Units: SI inside (m, kg, s, N, rad); mm, degrees, rpm and µm only at the edges (configs,
//! command line, labels documented with their units).

pub mod antialias;
pub mod cli;
pub mod config;
pub mod dataset;
pub mod error;
pub mod expint;
pub mod features;
pub mod geometry;
pub mod integrate;
pub mod kinematics;
pub mod model;
pub mod outfile;
pub mod periodic;
pub mod pipeline;
pub mod profile;
pub mod sampling;
pub mod sensor;
pub mod signals;
pub mod simulate;
pub mod stiffness;
pub mod trig;
pub mod units;

pub use error::{Error, InputError, Result};
