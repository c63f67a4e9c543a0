//! The runner of skidlab. One run goes resolve → build → run: [`spec::resolve`] turns a scenario
//! and the command-line overrides into a [`RunSpec`] (plain, checked data), [`build`] turns a
//! `RunSpec` into blocks (plant, controller, sensor, observers), and [`runner`] runs the
//! plant × controller matrix through the simulator loop and writes the outputs. The `skidlab`
//! binary is a thin clap layer over this library; integration tests use it directly.

pub mod bench;
pub mod bounds;
pub mod build;
pub mod compare;
pub mod drive;
pub mod error;
pub mod ground;
pub mod output;
pub mod params;
pub mod progress;
pub mod project;
pub mod runner;
pub mod spec;
pub mod sweep;
pub mod testbed;
pub mod validate;

pub use error::Failure;
pub use runner::{MatrixOutputs, RunRecord, RunReport, run_matrix};
pub use skidlab_core::PlantKind as Plant;
pub use spec::{Overrides, RunSpec, resolve};
pub use testbed::Testbed;
