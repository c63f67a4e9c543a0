//! The runner of skidlab: turns a scenario into blocks (plants, sensor, controllers), runs the
//! plant × controller matrix through the simulator loop, and writes the outputs. The `skidlab`
//! binary is a thin clap layer over this library; integration tests use it directly.

pub mod bench;
pub mod bounds;
pub mod compare;
pub mod drive;
pub mod error;
pub mod output;
pub mod runner;
pub mod setup;
pub mod sweep;
pub mod validate;

pub use error::Failure;
pub use runner::{RunRecord, RunReport, run_matrix};
pub use setup::{Overrides, Setup};
